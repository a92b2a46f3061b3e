import os, runpy
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

# Core-against-Blender parity on the small parity scenes, or explain a batch output
# (phong_tools.oracles.parity).
#
#     python scripts/blender_parity.py [--engines cycles,eevee] [--out out/parity]
#     python scripts/blender_parity.py --library out/lib
#     blender -b -P scripts/blender_parity.py -- --render-at-camera X.blend --out DIR   (parity --library runs it)
#
# A real Blender runs this file with -P, so it starts with the project's bootstrap
# (blender_bootstrap.py) and holds nothing else.

import sys  # noqa: E402 - after the bootstrap

from phong_tools.oracles.parity import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
