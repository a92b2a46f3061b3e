"""The render engine's speed: viewport frames orbiting a scene, F12 against the CLI (phong_tools.bench.engine).

    python scripts/engine_bench.py [--frames 100] [--size 640x360] [--gui] [--f12] [--publish]
"""

import sys

from phong_tools.bench.engine import main

if __name__ == "__main__":
    sys.exit(main())
