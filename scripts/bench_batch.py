"""Batch throughput: persistent Blender workers against one process per file (phong_tools.bench.batch).

    python scripts/bench_batch.py [--out out/bench_batch] [--only demo|small] [--repeat N] [--small-count N] [--jobs N]
"""

from phong_tools.bench.batch import main

if __name__ == "__main__":
    raise SystemExit(main())
