"""The render engine in Blender's real UI: orbit in Rendered mode, screenshot, F12 (phong_tools.packaging.engine_gui).

    xvfb-run -a -s "-screen 0 1280x800x24" blender --factory-startup -p 0 0 640 360 \
        -P scripts/engine_gui.py -- OUT_DIR [--blend FILE] [--frames 100]
"""

import os, runpy  # noqa: E401 - the project's bootstrap (scripts/blender_bootstrap.py)
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

import sys  # noqa: E402

from phong_tools.packaging.engine_gui import main  # noqa: E402

main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
