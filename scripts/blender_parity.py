"""Core-against-Blender parity on the small parity scenes, or explain a batch output (phong_tools.parity).

    python scripts/blender_parity.py [--engines cycles,eevee] [--out out/parity]
    python scripts/blender_parity.py --library out/lib
"""

import sys

from phong_tools.parity import main

if __name__ == "__main__":
    sys.exit(main())
