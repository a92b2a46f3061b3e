"""Toon shading: core against Blender, bands pixel by pixel (phong_tools.toon_parity).

    python scripts/toon_parity.py [--engines cycles,eevee] [--modes phong,gouraud,flat] [--out out/toon_parity]
"""

import sys

from phong_tools.toon_parity import main

if __name__ == "__main__":
    sys.exit(main())
