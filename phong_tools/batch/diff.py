"""Compare two batch reports number for number (``scripts/compare_reports.py A B``).

Two report.json files describe the same comparison when they hold the same scenes, the same
runs (engine, shading, and the mode of comparison) and the same statistics: every number under
a run's statistics (ΔE2000, ΔE ITP, coverage and visibility mismatches, pixel counts, the linear
and OpenImageIO differences) agrees within ``tol`` (absolute), every string and count exactly.
Timings, dates, paths and code versions are not statistics and are left out (``IGNORED``).

Used to show that a restructuring changed no result, and that two ways of running the batch
(persistent workers or one process per file) give the same report.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from phong_core.cli import prog  # the name --help shows (phong <command> or the script)

# keys whose values legitimately differ between two runs of the same comparison
IGNORED = {"seconds", "core_seconds", "blender_seconds", "extract_seconds", "generated", "machine", "code_version",
           "key", "resumed", "blend", "images", "timings", "worker_crashes_retried", "crashes", "core_stats",
           "shard", "settings", "blender_version", "time_split", "build_seconds", "compare_seconds", "fit_seconds",
           "floor_seconds", "workers", "dependencies", "localized",
           "cached"}  # a fit read from the fit cache or made in this batch: provenance, like "resumed"


def run_key(run: dict) -> tuple:
    return (run.get("engine"), run.get("shading"), run.get("against", "nodes"))


def differences(a, b, tol: float, path: str = "") -> list[str]:
    """Where two JSON values differ (beyond ``tol`` for numbers), as 'path: a != b' lines."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k in IGNORED:
                continue
            p = f"{path}.{k}" if path else k
            if k not in a or k not in b:
                out.append(f"{p}: only in {'the second' if k not in a else 'the first'} report")
                continue
            out += differences(a[k], b[k], tol, p)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} entries != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, tol, f"{path}[{i}]")]
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool) and not isinstance(b, bool):
        if a == b or (math.isnan(a) and math.isnan(b)):  # equal infinities included
            return []
        return [] if abs(a - b) <= tol else [f"{path}: {a!r} != {b!r} (differs by {abs(a - b):.3g})"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def compare_reports(a: dict, b: dict, tol: float = 1e-9) -> list[str]:
    """Differences between two reports' scenes and runs (matched by name and run key)."""
    out = []
    sa = {s["scene"]: s for s in a["scenes"]}
    sb = {s["scene"]: s for s in b["scenes"]}
    for name in sorted(set(sa) ^ set(sb)):
        out.append(f"{name}: only in {'the first' if name in sa else 'the second'} report")
    for name in sorted(set(sa) & set(sb)):
        x, y = sa[name], sb[name]
        ra = {run_key(r): r for r in x.get("runs", [])}
        rb = {run_key(r): r for r in y.get("runs", [])}
        for k in sorted(set(ra) ^ set(rb), key=str):
            out.append(f"{name} {'/'.join(map(str, k))}: only in {'the first' if k in ra else 'the second'} report")
        for k in sorted(set(ra) & set(rb), key=str):
            out += differences(ra[k], rb[k], tol, f"{name} {'/'.join(map(str, k))}")
        rest_a = {k: v for k, v in x.items() if k != "runs"}
        rest_b = {k: v for k, v in y.items() if k != "runs"}
        out += differences(rest_a, rest_b, tol, name)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=prog("scripts/compare_reports.py"), description=__doc__.split("\n\n")[0])
    ap.add_argument("first", type=Path, help="a report.json (or the batch folder holding it)")
    ap.add_argument("second", type=Path)
    ap.add_argument("--tol", type=float, default=1e-9, help="absolute tolerance for numbers (default 1e-9)")
    args = ap.parse_args(argv)
    docs = []
    for p in (args.first, args.second):
        p = p / "report.json" if p.is_dir() else p
        try:
            docs.append(json.loads(p.read_text()))
        except (OSError, json.JSONDecodeError) as e:
            print(f"error: cannot read {p}: {e}", file=sys.stderr)
            return 2
    diffs = compare_reports(*docs, tol=args.tol)
    runs = sum(len(s.get("runs", [])) for s in docs[0]["scenes"])
    if diffs:
        print("\n".join(diffs[:200]))
        print(f"{len(diffs)} differences ({len(docs[0]['scenes'])} scenes, {runs} runs in the first report)")
        return 1
    print(f"the same: {len(docs[0]['scenes'])} scenes, {runs} runs, every statistic within {args.tol:g}")
    return 0
