"""Compare's time split, colour-science against the compiled metrics, interleaved (phong_tools.bench.compare_split).

    python scripts/compare_bench.py [--runs 9] [--scene blend_scenes/07_shading_spheres.blend]
"""

import sys

from phong_tools.bench.compare_split import main

if __name__ == "__main__":
    sys.exit(main())
