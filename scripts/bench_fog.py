"""Fog culling's benchmark: the foggy scene with many objects, culled against unculled (phong_tools.bench.fog).

    python scripts/bench_fog.py [--resolution 320x180,1280x720] [--repeats 9] [--processes 5] [--json FILE]
"""

from phong_tools.bench.fog import run

if __name__ == "__main__":
    run()
