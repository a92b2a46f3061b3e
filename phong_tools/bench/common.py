"""What the core's benchmarks share (speed.py and backends.py): the repository root, the CPU
pressure line that says how loaded the machine was, the timing of warm renders, and the launcher
that times a whole process."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def cpu_pressure() -> str:
    """The machine's CPU contention now: load average and (Linux PSI) the share of the last
    minute some task waited for a CPU; '' where not available."""
    parts = []
    try:
        parts.append("load average " + " ".join(Path("/proc/loadavg").read_text().split()[:3]))
        some = Path("/proc/pressure/cpu").read_text().splitlines()[0].split()
        parts.append(f"CPU pressure {dict(kv.split('=') for kv in some[1:])['avg60']}% (some, 60 s)")
    except (OSError, KeyError, IndexError, ValueError):
        pass
    return ", ".join(parts)


def median_seconds(fn, runs: int = 3) -> float:
    """Median wall time of ``runs`` calls of ``fn()`` after one warm-up call (imports, numba's
    cache, the file cache)."""
    fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def timed(renderer, runs: int, **kw):
    """Median wall time of ``runs`` renders of a phong_core Renderer after one warm-up; returns (median, all, last result)."""
    res = renderer.render(**kw)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        res = renderer.render(**kw)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, res


_LAUNCHER = ("import os, subprocess, sys, time\n"
             "t = time.perf_counter()\n"
             "p = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL)\n"
             "_, status, usage = os.wait4(p.pid, 0)\n"
             "print(time.perf_counter() - t, usage.ru_maxrss, usage.ru_utime + usage.ru_stime, "
             "os.waitstatus_to_exitcode(status))\n")
