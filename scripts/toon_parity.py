"""Toon shading: core against Blender, bands pixel by pixel (phong_tools.oracles.toon_parity).

    python scripts/toon_parity.py [--engines cycles,eevee] [--modes phong,gouraud,flat] [--out out/toon_parity]
    blender -b --factory-startup --python-exit-code 1 -P scripts/toon_parity.py -- --engines cycles --modes phong
"""

import os, runpy  # noqa: E401 - the project's bootstrap (scripts/blender_bootstrap.py)
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bootstrap.py"))

import sys  # noqa: E402

from phong_tools.oracles.toon_parity import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
