"""Batch throughput: persistent Blender workers against one Blender process per file (issue 17).

    python scripts/bench_batch.py [--out out/bench_batch] [--only demo|small] [--repeat N]
                                  [--small-count 100] [--jobs N] [--scenes blend_scenes]

(this module is what scripts/bench_batch.py runs)

Two batches, each run as whole batch processes started cold (``python scripts/batch.py ...`` in
a subprocess: wall time by perf_counter around it, CPU time and peak RSS of the process and the
Blender workers it waited for from os.wait4), the two configurations alternated in one run of
this script (persistent, per-file, persistent, per-file, ... for --repeat rounds) so that the
machine's load, shared with other work, falls on both alike; what is reported are the ratios
measured in that run, beside the load average before and after every batch:

``--baseline REV``: the two configurations are this checkout and the code of git revision REV
(exported with git archive), both with persistent workers, alternated the same way; target: this
code's throughput at least 2x the baseline's; ``--publish`` writes its own section of
docs/batch.md. The two codes need not give the same numbers to 1e-9 (EEVEE writes an AOV at float
and a separate render's combined pass at half precision): the differences are listed, as always.

1. demo: the batch ``make demo`` runs (phong_tools/demo.py: the scenes of blend_scenes/, Cycles
   and EEVEE, every shading mode, against the node setup and Blender's native shading, --jobs
   min(4, CPUs)), persistent workers (the default) against --worker-per-file. Target: the
   persistent batch in at most half the time. Default 1 round (each batch takes minutes).
2. small: --small-count small generated scenes (a mesh or two, one light, one or two Phong
   materials, 96x72, varied by a seed; built once per run with the bpy module by
   phong_tools.scenes.builder into <out>/small_scenes/), Cycles only, flat, Gouraud and Phong,
   against the node setup only, the same --jobs for both. Target: persistent throughput (scenes
   per second) at least 3x the per-file one.

For each batch the time split of both report.json files (``time_split``: Blender start, file
open, extraction, node build, Blender render, surface ids, fit, core render, comparison; summed
over scenes, so worker-seconds, not wall time) is given side by side, and every report is
compared number for number with the batch's first one (phong_tools.batch.diff: every statistic
of every run, ΔE2000 included, within 1e-9; timings left out): a difference fails the bench
(exit 1) and is listed. Each batch writes into a folder of its own, emptied first (no --resume,
no fit cache carried over). Before the first batch an untimed process imports bpy (Blender's
version, and the files it loads in the page cache).

Outputs in --out: bench_batch.json (everything), results.md (the tables, also printed), and per
batch demo/<config>-<round>/ and small/<config>-<round>/ (the batch's own output and batch.log).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from phong_core.files import write_text

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"
CONFIGS = {"persistent": [], "per-file": ["--worker-per-file"]}  # in the order they alternate
SOURCES: dict = {}  # config -> the checkout whose scripts/batch.py it runs (--baseline); else this one
SMALL_ARGS = ["--engines", "cycles", "--shading", "flat,gouraud,phong", "--against", "nodes"]
SMALL_RES = (96, 72)
TOL = 1e-9
TARGETS = {"demo": ("time", 0.5), "small": ("throughput", 3.0)}  # persistent/per-file time <= 0.5; throughput >= 3
BASELINE_TARGET = ("throughput", 2.0)  # --baseline: this code's throughput >= 2 x the baseline's


def use_baseline(rev: str, out: Path) -> Path:
    """Compare this checkout with the code of git revision ``rev`` instead of the two worker
    configurations: ``rev`` exported (git archive) into <out>/baseline-src, both run with
    persistent workers, alternated like the two configurations. Returns the export."""
    src = out / "baseline-src"
    if src.exists():
        shutil.rmtree(src)
    src.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev], capture_output=True)
    if archive.returncode != 0:
        raise UsageError(f"--baseline {rev}: {archive.stderr.decode().strip() or 'git archive failed'}")
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive.stdout, check=True)
    CONFIGS.clear()
    CONFIGS.update({"this code": [], "baseline": []})
    SOURCES["baseline"] = src
    for kind in TARGETS:
        TARGETS[kind] = BASELINE_TARGET
    return src


def pair() -> tuple[str, str]:
    """The two configurations compared: (the measured one, the one it is measured against)."""
    a, b = CONFIGS
    return a, b


class UsageError(Exception):
    pass


# ----------------------------------------------------------------------------- the two batches
def demo_jobs() -> int:
    """``make demo``'s --jobs (phong_tools/demo.py): one Blender process per CPU, at most 4."""
    return max(1, min(4, len(os.sched_getaffinity(0))))


def demo_args(jobs: int) -> list[str]:
    """The batch arguments of ``make demo`` (phong_tools/demo.py main) after the scenes and --out."""
    return ["--engines", "cycles,eevee", "--against", "nodes,native", "--jobs", str(jobs)]


def small_args(jobs: int) -> list[str]:
    return [*SMALL_ARGS, "--jobs", str(jobs)]


def _small_spec(k: int, seed: int):
    """Small scene k: one or two objects (sphere, cube, cone), one light (point, directional or
    spot), Phong materials, a perspective camera; its variations drawn from (seed, k)."""
    from ..scenes.registry import SceneSpec  # noqa: PLC0415

    rng = random.Random(f"bench-batch-{seed}-{k}")

    def colour():
        return tuple(round(rng.uniform(0.15, 0.9), 3) for _ in range(3))

    def build(st):
        import math  # noqa: PLC0415

        from ..scenes.layout import white_light  # noqa: PLC0415

        az = rng.uniform(-0.6, 0.6)
        eye = (5.5 * math.sin(az), -5.5 * math.cos(az), rng.uniform(1.5, 3.0))
        st.perspective(eye, (0.0, 0.0, 0.0), lens=rng.uniform(30.0, 40.0))
        st.world((0.02, 0.02, 0.02))
        st.phong(ambient=round(rng.uniform(0.05, 0.4), 3))
        count = rng.choice((1, 2))
        for i in range(count):
            kd = colour()
            mat = st.material(f"Mat{i}", ka=kd, kd=kd, ks=round(rng.uniform(0.0, 0.8), 3),
                              n=rng.choice((5.0, 20.0, 60.0, 200.0)))
            x = 0.0 if count == 1 else (-1.3 if i == 0 else 1.3)
            loc = (x + rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0.0)
            shape = rng.choice(("sphere", "cube", "cone"))
            if shape == "sphere":
                st.sphere(f"Sphere{i}", mat, loc, segments=rng.choice((12, 16, 24)), rings=rng.choice((6, 8, 12)),
                          radius=1.0)
            elif shape == "cube":
                st.obj(f"Cube{i}", st.cube_mesh(1.4), mat, loc,
                       (rng.uniform(0.0, 0.6), 0.0, rng.uniform(0.0, math.pi / 2)))
            else:
                st.obj(f"Cone{i}", st.cone_mesh(rng.choice((12, 24)), 1.0, 0.0, 2.0, smooth=rng.random() < 0.5),
                       mat, loc, (rng.uniform(-0.3, 0.3), 0.0, 0.0))
        kind = rng.choice(("point", "directional", "spot"))
        where = (rng.uniform(-4.0, 4.0), rng.uniform(-5.0, -2.0), rng.uniform(3.0, 6.0))
        if kind == "point":
            st.light("point", "Point", where, phong=white_light())
        elif kind == "directional":
            st.light("directional", "Sun", where, target=(0.0, 0.0, 0.0), phong=white_light())
        else:
            st.light("spot", "Spot", where, target=(0.0, 0.0, 0.0), spot_deg=rng.uniform(25.0, 45.0),
                     phong=white_light(spot_exponent=round(rng.uniform(0.0, 8.0), 2)))

    return SceneSpec(f"small_{k:03d}", f"Small scene {k}", "batch throughput bench",
                     "a small generated scene", build, resolution=SMALL_RES)


def generate_small(out_dir: str, count: int, seed: int = 0) -> None:
    """Build the small scenes into ``out_dir`` (needs the bpy module: run in a process of its own)."""
    from ..scenes.builder import build_scene  # noqa: PLC0415

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.blend"):
        old.unlink()
    t0 = time.perf_counter()
    for k in range(count):
        build_scene(_small_spec(k, seed), out)
    print(f"{count} small scenes in {out} ({time.perf_counter() - t0:.1f} s)", flush=True)


# ----------------------------------------------------------------------------- measuring
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def loadavg() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def _die_with_parent() -> None:
    """preexec_fn: the batch gets SIGKILL if the bench dies (Linux), so no batch runs on unseen."""
    try:
        import ctypes  # noqa: PLC0415

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
    except (OSError, AttributeError):
        pass


def timed_process(cmd: list[str], log: Path, env: dict | None = None) -> dict:
    """Run ``cmd`` to its end: wall seconds (perf_counter), CPU seconds and peak RSS (os.wait4:
    the process and the children it waited for), exit status, load average before and after."""
    before = loadavg()
    with open(log, "wb") as f:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=ROOT, env=env,
                             preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        try:
            _, status, ru = os.wait4(p.pid, 0)
        except BaseException:
            p.kill()
            p.wait()
            raise
        wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    return {"wall_seconds": wall, "cpu_seconds": ru.ru_utime + ru.ru_stime, "user_seconds": ru.ru_utime,
            "system_seconds": ru.ru_stime, "peak_rss_bytes": ru.ru_maxrss * 1024, "exit_code": p.returncode,
            "load_before": before, "load_after": loadavg()}


def warm_up(paths: list[Path], log: Path) -> str:
    """Untimed: import bpy in a fresh process (its version; bpy's files in the page cache) and
    read the input files once."""
    for folder in paths:
        for blend in sorted(folder.rglob("*.blend")):
            blend.read_bytes()
    p = subprocess.run([sys.executable, "-c", "import bpy; print(bpy.app.version_string)"], capture_output=True,
                       text=True, cwd=ROOT, timeout=600)
    log.write_text(p.stdout + p.stderr)
    lines = p.stdout.strip().splitlines()
    return lines[-1].strip() if p.returncode == 0 and lines else "unknown"


def compare_numbers(a: dict, b: dict, tol: float = TOL) -> list[str]:
    """Where two batch reports differ in their results: the same scenes, statuses and runs, and
    every statistic of every run (ΔE2000, ΔE ITP, mismatch counts, ...) within ``tol``; timings,
    paths and dates left out (phong_tools.batch.diff). An empty list: the same numbers."""
    from ..batch.diff import compare_reports  # noqa: PLC0415

    out = []
    for name, doc in (("first", a), ("second", b)):
        if not doc.get("scenes") or not any(s.get("runs") for s in doc["scenes"]):
            out.append(f"the {name} report has no runs to compare")
    return out + compare_reports(a, b, tol=tol)


def split_check(report: dict) -> list[str]:
    """Scenes or runs of an ok scene without a complete time split (a batch bug if any)."""
    from ..batch.jobs import SPLIT  # noqa: PLC0415

    out = []
    if list(report.get("time_split") or {}) != list(SPLIT):
        out.append(f"report: time_split keys {list(report.get('time_split') or {})}")
    for s in report.get("scenes", []):
        if s.get("status") != "ok":
            continue
        if list(s.get("time_split") or {}) != list(SPLIT):
            out.append(f"{s['scene']}: time_split keys {list(s.get('time_split') or {})}")
        for r in s.get("runs", []):
            if r.get("status") == "ok" and list(r.get("time_split") or {}) != list(SPLIT):
                out.append(f"{s['scene']} {r.get('engine')}/{r.get('shading')}/{r.get('against', 'nodes')}: "
                           f"time_split keys {list(r.get('time_split') or {})}")
    return out


def run_one(kind: str, config: str, rnd: int, scenes: Path, args_for_batch: list[str], out: Path) -> tuple[dict, dict]:
    """One cold batch process; its measurement and its report.json (None if it wrote none)."""
    folder = out / kind / f"{config}-{rnd}"
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    batch_out = folder / "batch"
    src = SOURCES.get(config)
    cmd = [sys.executable, str((src or ROOT) / "scripts" / "batch.py"), str(scenes), "--out", str(batch_out),
           *args_for_batch, *CONFIGS[config]]
    print(f"[{time.strftime('%H:%M:%S')}] {kind} {config} round {rnd}: load {loadavg()} ...", flush=True)
    env = None
    if src is not None:  # the baseline's own modules, not this checkout's (nor an installed copy)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), str(src / "addon")])}
    m = timed_process(cmd, folder / "batch.log", env=env)
    m.update(config=config, round=rnd, command=[Path(c).name if c == sys.executable else c for c in cmd[1:]])
    report = None
    try:
        report = json.loads((batch_out / "report.json").read_text())
    except (OSError, ValueError) as e:
        m["report_error"] = str(e)
    if report is not None:
        scenes_ = report.get("scenes", [])
        m.update(report_seconds=report.get("seconds"), time_split=report.get("time_split"),
                 workers=report.get("workers"), scenes=len(scenes_),
                 scenes_ok=sum(1 for s in scenes_ if s.get("status") == "ok"),
                 runs=sum(len(s.get("runs", [])) for s in scenes_),
                 runs_ok=sum(1 for s in scenes_ for r in s.get("runs", []) if r.get("status") == "ok"),
                 split_problems=split_check(report))
    print(f"           {m['wall_seconds']:8.1f} s wall, {m['cpu_seconds']:8.1f} s CPU, exit {m['exit_code']}, "
          f"{m.get('scenes_ok', 0)}/{m.get('scenes', 0)} scenes ok, load after {m['load_after']}", flush=True)
    return m, report


def bench(kind: str, scenes: Path, batch_args: list[str], repeat: int, out: Path) -> dict:
    """--repeat rounds of the two configurations alternated; timings, ratios, splits, the check."""
    runs, reports = [], []
    for rnd in range(1, repeat + 1):
        for config in CONFIGS:
            m, rep = run_one(kind, config, rnd, scenes, batch_args, out)
            runs.append(m)
            reports.append((m, rep))
    doc = {"scenes_dir": str(scenes), "batch_args": batch_args, "repeat": repeat, "runs": runs,
           **report_checks(reports)}
    doc["summary"] = summarize(kind, runs)
    return doc


def report_checks(reports: list[tuple[dict, dict | None]]) -> dict:
    """Every report against the first: {"checks", "same_numbers", "compared_runs"}."""
    first_m, first = reports[0]
    checks = []
    for m, rep in reports[1:]:
        diffs = ([f"{m['config']} round {m['round']}: no report.json"] if rep is None or first is None
                 else compare_numbers(first, rep))
        checks.append({"against": f"{first_m['config']}-{first_m['round']}", "report": f"{m['config']}-{m['round']}",
                       "differences": len(diffs), "first_differences": diffs[:50]})
    return {"checks": checks, "same_numbers": all(c["differences"] == 0 for c in checks),
            "compared_runs": first_m.get("runs", 0)}


def recheck(out: Path, kinds=None) -> dict:
    """The bench_batch.json of an earlier run in ``out`` with its report checks made again from
    the report.json files it left (after a change to what counts as a difference); the timings
    are that run's."""
    try:
        doc = json.loads((out / "bench_batch.json").read_text())
    except (OSError, ValueError) as e:
        raise SystemExit(f"error: --recheck: no earlier run in {out} ({e})") from None
    for kind in kinds or [k for k in KINDS if doc.get(k)]:
        if not doc.get(kind):
            raise SystemExit(f"error: --recheck: {out / 'bench_batch.json'} has no {kind} batch")
        reports = []
        for m in doc[kind]["runs"]:
            path = out / kind / f"{m['config']}-{m['round']}" / "batch" / "report.json"
            try:
                reports.append((m, json.loads(path.read_text())))
            except (OSError, ValueError):
                reports.append((m, None))
        doc[kind].update(report_checks(reports))
    doc["rechecked"] = time.strftime("%Y-%m-%d %H:%M")
    return doc


def summarize(kind: str, runs: list[dict]) -> dict:
    from ..batch.jobs import SPLIT  # noqa: PLC0415

    per = {}
    for config in CONFIGS:
        rr = [r for r in runs if r["config"] == config]
        walls = [r["wall_seconds"] for r in rr]
        scenes = rr[0].get("scenes", 0)
        split = {k: statistics.fmean((r.get("time_split") or {}).get(k, 0.0) for r in rr) for k in SPLIT}
        per[config] = {"wall_seconds": walls, "wall_median": statistics.median(walls),
                       "cpu_median": statistics.median(r["cpu_seconds"] for r in rr),
                       "peak_rss_median": statistics.median(r["peak_rss_bytes"] for r in rr),
                       "scenes": scenes, "runs": rr[0].get("runs", 0),
                       "throughput_scenes_per_s": scenes / statistics.median(walls) if walls else None,
                       "workers_started": [(r.get("workers") or {}).get("started") for r in rr],
                       "time_split_mean": split}
    first, second = pair()
    a, b = per[first], per[second]
    # rounds pair adjacent batches (persistent then per-file): one ratio per round, and the total's
    pairs = [pa["wall_seconds"] / pb["wall_seconds"] for pa, pb in
             zip([r for r in runs if r["config"] == first], [r for r in runs if r["config"] == second])]
    time_ratio = sum(a["wall_seconds"]) / sum(b["wall_seconds"])
    what, limit = TARGETS[kind]
    if what == "time":
        met = time_ratio <= limit
        target = f"{first} time <= {limit:g} x {second}"
    else:
        met = 1.0 / time_ratio >= limit
        target = f"{first} throughput >= {limit:g} x {second}"
    saved = {k: b["time_split_mean"][k] - a["time_split_mean"][k] for k in SPLIT}
    return {"configs": per, "time_ratio": time_ratio, "time_ratio_per_round": pairs,
            "throughput_ratio": 1.0 / time_ratio, "cpu_ratio": a["cpu_median"] / b["cpu_median"],
            "split_saved": saved, "target": target, "target_met": met}


# ----------------------------------------------------------------------------- output
def _split_label(k: str) -> str:
    return k.replace("_", " ").capitalize()


def markdown(doc: dict) -> str:
    from ..batch.jobs import SPLIT  # noqa: PLC0415

    m = doc["machine"]
    lines = [f"Measured by `.venv/bin/python scripts/bench_batch.py` on {doc['date']}: {m['cpu']}, {m['cores']} cores "
             f"({m['os']}, Python {m['python']}), Blender {doc['blender_version']} (the bpy module); load average "
             f"{' '.join(map(str, doc['load_before']))} before, {' '.join(map(str, doc['load_after']))} after "
             "(other work shared the machine). Each batch is a whole `scripts/batch.py` process started cold; wall "
             "time around it, CPU from wait4 (the batch and its Blender workers); the two configurations alternated "
             f"({', '.join(CONFIGS)}, ...), ratios from this run."
             + (f" The baseline is the code of `{doc['baseline']}` (git archive), run the same way." if doc.get("baseline") else ""),
             ""]
    first, second = next(list(doc[k]["summary"]["configs"]) for k in ("demo", "small") if doc.get(k))
    titles = {"demo": "`make demo`'s batch", "small": "small generated scenes"}
    lines += [f"| batch | scenes (runs) | jobs | {first}: wall s | {second}: wall s | time ratio | "
              "throughput ratio | CPU ratio | target | met |", "|---|---|---|---|---|---|---|---|---|---|"]
    batches = [(kind, doc[kind], doc[kind]["summary"]) for kind in ("demo", "small") if doc.get(kind)]
    for kind, b, s in batches:
        a, p = s["configs"][first], s["configs"][second]
        lines.append(f"| {titles[kind]} | {a['scenes']} ({a['runs']}) | {b['jobs']} | "
                     f"{' / '.join(f'{w:.1f}' for w in a['wall_seconds'])} | "
                     f"{' / '.join(f'{w:.1f}' for w in p['wall_seconds'])} | {s['time_ratio']:.2f} | "
                     f"{s['throughput_ratio']:.2f}x | {s['cpu_ratio']:.2f} | {s['target']} | "
                     f"{'yes' if s['target_met'] else 'no'} |")
    lines.append("")
    for kind, b, s in batches:
        a, p = s["configs"][first], s["configs"][second]
        lines += [f"Where the time went, {titles[kind]} (`time_split` of report.json summed over scenes: "
                  f"worker-seconds over {b['jobs']} slots, mean of {b['repeat']} round(s)); Blender processes started: "
                  f"{first} {a['workers_started']}, {second} {p['workers_started']}:", "",
                  f"| part | {first} s | {second} s | saved s |", "|---|---|---|---|"]
        for k in SPLIT:
            lines.append(f"| {_split_label(k)} | {a['time_split_mean'][k]:.1f} | {p['time_split_mean'][k]:.1f} | "
                         f"{s['split_saved'][k]:.1f} |")
        lines.append(f"| total | {sum(a['time_split_mean'].values()):.1f} | {sum(p['time_split_mean'].values()):.1f} "
                     f"| {sum(s['split_saved'].values()):.1f} |")
        same = ("the same numbers" if b["same_numbers"] else "DIFFERENT NUMBERS")
        lines += ["", f"Reports: {same} in every report ({b['compared_runs']} runs each, every statistic within "
                      f"{TOL:g}; {len(b['checks'])} comparison(s) with the first report).", ""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- CLI
class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def parse_args(argv):
    ap = _Parser(prog="scripts/bench_batch.py", description=__doc__,
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench_batch",
                    help="output folder (default out/bench_batch)")
    ap.add_argument("--only", choices=("demo", "small"), help="run one of the two batches")
    ap.add_argument("--repeat", type=int, default=None, metavar="N",
                    help="rounds of the two configurations (default: 1 for demo, 3 for small)")
    ap.add_argument("--small-count", type=int, default=100, metavar="N", help="small scenes to generate (default 100)")
    ap.add_argument("--jobs", type=int, default=None, metavar="N",
                    help="--jobs of both batches (default: make demo's, one per CPU up to 4)")
    ap.add_argument("--scenes", type=Path, default=ROOT / "blend_scenes",
                    help="the demo's scenes (default blend_scenes/)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the small scenes (default 0)")
    ap.add_argument("--publish", action="store_true",
                    help="write the tables into docs/batch.md between its batch-bench markers")
    ap.add_argument("--baseline", metavar="REV",
                    help="measure this checkout against the code of git revision REV (both with persistent "
                         "workers, alternated) instead of persistent workers against --worker-per-file; "
                         "target: 2x the baseline's throughput")
    ap.add_argument("--recheck", action="store_true",
                    help="run no batch: compare the reports an earlier run left in --out again (its timings kept)")
    args = ap.parse_args(argv)
    if args.repeat is not None and args.repeat < 1:
        raise UsageError(f"--repeat {args.repeat}: must be at least 1")
    if args.small_count < 1 or args.small_count > 100000:
        raise UsageError(f"--small-count {args.small_count}: must be between 1 and 100000")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: must be at least 1")
    if args.only != "small" and not args.recheck:
        if not args.scenes.is_dir():
            raise UsageError(f"scenes folder {args.scenes} does not exist")
        if not any(args.scenes.rglob("*.blend")):
            raise UsageError(f"no .blend files in {args.scenes}")
    if os.path.lexists(args.out) and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a folder")
    args.jobs = args.jobs or demo_jobs()
    return args


START, END = "<!-- batch-bench:start -->", "<!-- batch-bench:end -->"


KINDS = ("small", "demo")  # the order of the blocks in docs/batch.md's section


def block_marker(kind: str) -> str:
    return f"<!-- batch-bench:{kind} -->"


BASELINE_START, BASELINE_END = "<!-- batch-bench-baseline:start -->", "<!-- batch-bench-baseline:end -->"


def publish(md, readme: Path | None = None, markers: tuple[str, str] | None = None) -> None:
    """The tables into docs/batch.md between START and END (the one section they own).

    ``md``: one text for the whole section, or {kind: text}: each batch's block replaces that
    block only (marked by ``block_marker(kind)``), so publishing one batch keeps the other's."""
    readme = readme or ROOT / "docs" / "batch.md"
    start, end = markers or (START, END)  # --baseline: its own section
    text = readme.read_text()
    if text.count(start) != 1 or text.count(end) != 1 or text.index(start) > text.index(end):
        raise SystemExit(f"error: {readme} has no {start} ... {end} section")
    head, rest = text.split(start, 1)
    body, tail = rest.split(end, 1)
    if isinstance(md, dict):
        blocks = {}
        for kind in KINDS:  # the blocks there are, each up to the next marker
            marker = block_marker(kind)
            if marker in body:
                after = body.split(marker, 1)[1]
                ends = [after.index(block_marker(k)) for k in KINDS if block_marker(k) in after]
                blocks[kind] = after[:min(ends)] if ends else after
        blocks.update(md)
        md = "\n\n".join(f"{block_marker(k)}\n{blocks[k].strip()}" for k in KINDS if k in blocks)
    write_text(readme, head + start + "\n" + md.strip() + "\n" + end + tail)
    print(f"published the tables to {readme}")


def main(argv=None) -> int:
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    kinds = [args.only] if args.only else ["demo", "small"]
    small_dir = out / "small_scenes"
    if args.recheck:
        doc = recheck(out, [args.only] if args.only else None)
        return _finish(args, out, doc, [k for k in ("demo", "small") if doc.get(k)])
    if args.baseline:
        try:
            use_baseline(args.baseline, out)
        except UsageError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    doc = {"date": time.strftime("%Y-%m-%d %H:%M"), "baseline": args.baseline, "machine": {
        "cpu": cpu_model(), "cores": len(os.sched_getaffinity(0)), "os": f"{platform.system()} {platform.machine()}",
        "python": platform.python_version()}, "load_before": loadavg(), "jobs": args.jobs, "only": args.only}
    print(f"machine: {doc['machine']['cpu']}, {doc['machine']['cores']} cores, load {doc['load_before']}", flush=True)
    try:
        if "small" in kinds:
            p = subprocess.run([sys.executable, "-c", "import sys; from phong_tools.bench.batch import generate_small; "
                                "generate_small(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))",
                                str(small_dir), str(args.small_count), str(args.seed)],
                               capture_output=True, text=True, cwd=ROOT)
            if p.returncode != 0:
                tail = (p.stderr.strip().splitlines() or p.stdout.strip().splitlines() or ["?"])[-1]
                print(f"error: generating the small scenes failed: {tail}", file=sys.stderr)
                return 1
            print(p.stdout.strip().splitlines()[-1], flush=True)
        doc["blender_version"] = warm_up([args.scenes] if "demo" in kinds else [small_dir], out / "warm_up.log")
        for kind in kinds:
            if kind == "demo":
                batch_args, scenes, repeat = demo_args(args.jobs), args.scenes.resolve(), args.repeat or 1
            else:
                batch_args, scenes, repeat = small_args(args.jobs), small_dir, args.repeat or 3
            doc[kind] = bench(kind, scenes, batch_args, repeat, out)
            doc[kind]["jobs"] = args.jobs
            if kind == "small":
                doc[kind]["small_count"], doc[kind]["seed"], doc[kind]["resolution"] = \
                    args.small_count, args.seed, list(SMALL_RES)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    doc["load_after"] = loadavg()
    return _finish(args, out, doc, kinds)


def _finish(args, out: Path, doc: dict, kinds: list[str]) -> int:
    """Write the results, publish them if asked, and say what failed (exit 1)."""
    write_text(out / "bench_batch.json", json.dumps(doc, indent=1))
    md = markdown(doc)
    write_text(out / "results.md", md + "\n")
    print()
    print(md)
    print(f"written: {out / 'bench_batch.json'}, {out / 'results.md'}")
    if args.publish:  # one block per batch: publishing one keeps the doc's other
        publish({kind: markdown({k: v for k, v in doc.items() if k not in KINDS or k == kind}) for kind in kinds},
                markers=(BASELINE_START, BASELINE_END) if doc.get("baseline") else None)
    failed = 0
    for kind in kinds:
        b = doc[kind]
        for c in b["checks"]:
            if c["differences"]:
                failed = 1
                print(f"error: {kind}: report {c['report']} differs from {c['against']} in {c['differences']} "
                      f"numbers:", file=sys.stderr)
                for d in c["first_differences"][:20]:
                    print(f"  {d}", file=sys.stderr)
        for r in b["runs"]:
            if r["exit_code"] != 0 or r.get("report_error"):
                failed = 1
                print(f"error: {kind} {r['config']} round {r['round']}: batch exit {r['exit_code']}"
                      f"{', ' + r['report_error'] if r.get('report_error') else ''} (see "
                      f"{out / kind / (r['config'] + '-' + str(r['round'])) / 'batch.log'})", file=sys.stderr)
            if r.get("split_problems"):
                failed = 1
                print(f"error: {kind} {r['config']} round {r['round']}: incomplete time split: "
                      f"{'; '.join(r['split_problems'][:5])}", file=sys.stderr)
    return failed
