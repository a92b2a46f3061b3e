"""Speed against error: the core's cost of each approximation, and Blender for scale (phong_tools.bench.speed).

    python scripts/bench.py [--scenes blend_scenes] [--out out/bench] [--runs 5] [--quick] [--publish]
"""

from phong_tools.bench.speed import run

if __name__ == "__main__":
    run()
