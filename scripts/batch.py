"""Batch comparison of .blend scenes: the core against Blender (phong_tools.batch.cli).

    python scripts/batch.py [PATHS...] --out DIR [options]              (bpy module as Blender)
    blender -b -P scripts/batch.py -- [PATHS...] --out DIR [options]    (a real Blender)
    python scripts/batch.py merge DIR... --out DIR                      (combine shard outputs)
"""

import os, runpy  # noqa: E401 - the project's bootstrap (scripts/blender_bootstrap.py)
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

from phong_tools.batch.cli import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())
