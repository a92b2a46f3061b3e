"""Extract a .blend scene into a core scene file (SCENE.json + SCENE.npz): phong_tools.extract.

    python scripts/extract_scene.py IN.blend -o SCENE [--scene NAME] [--shading MODE]
    blender -b --disable-autoexec IN.blend -P scripts/extract_scene.py -- -o SCENE
"""

import os, runpy  # noqa: E401 - the project's bootstrap (scripts/blender_bootstrap.py)
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

from phong_tools.extract import run  # noqa: E402

if __name__ == "__main__":
    run()
