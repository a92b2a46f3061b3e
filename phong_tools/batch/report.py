"""The batch report: report.json, report.csv, index.html (html.py) and the speed-against-error plot.

``build_report`` turns per-scene results (jobs.py) into the report document; ``ReportWriter``
writes every file scene by scene, each swapped in whole when the last scene is in (``write_all``
for a document in memory); ``summary`` is the one-screen text printed at the end (worst
scenes first); ``merge`` combines the outputs of several shards.
"""

from __future__ import annotations

import array
import contextlib
import csv
import heapq
import io
import json
import os
import platform
import shutil
import stat
import sys
import tempfile
import time
from pathlib import Path

from phong_core.files import atomic_path, write_bytes
from phong_core.paths import printable

from .html import largest_share, page_rows, page_section, row_json, scene_badness, worst, write_html_page  # noqa: F401 - largest_share is part of this module's API
from .ladder_report import Answer
from .jobs import ENGINES, SHADINGS, inside, safe_name

CSV_FIELDS = ("scene", "status", "engine", "shading", "against", "delta_e2000_mean", "delta_e2000_p95", "delta_e2000_p99",
              "delta_e2000_p999", "delta_e2000_max", "above_jnd", "coverage_mismatch", "visibility_mismatch",
              "delta_e2000_max_all", "pixels_compared",
              "delta_e_itp_max", "max_abs_linear", "psnr", "delta_e_hyab_mean", "delta_e_hyab_p95", "flip_mean",
              "flip_p95", "fitted_delta_e2000_mean", "fitted_delta_e2000_p95", "fitted_delta_e_hyab_p95", "fitted_flip_p95",
              "fit", "noise_floor_max", "core_seconds", "blender_seconds", "error", "blend", "not_comparable", "unmodelled")
TIMING_KEYS = ("seconds", "core_seconds", "blender_seconds", "resumed", "generated", "extract_seconds", "core_stats")


def _atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (phong_core.files)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, data.encode() if isinstance(data, str) else data)


def total_split(scenes) -> dict:
    """The time split (jobs.time_split) summed over scenes, in its order."""
    total: dict = {}
    for s in scenes:
        for k, v in (s.get("time_split") or {}).items():
            total[k] = total.get(k, 0.0) + v
    return total


def build_report(scenes: list[dict], settings: dict, code: str, shard: str = "1/1", seconds: float = 0.0) -> dict:
    clean = [dict(s) for s in scenes]
    return {
        "time_split": total_split(clean),
        "format": "phong-batch-report", "version": 1,
        "generated": time.strftime("%Y-%m-%d %H:%M:%S"),
        "machine": f"{platform.node()} ({platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()})",
        "settings": settings, "code_version": code, "shard": shard, "seconds": seconds,
        "scenes": sorted(clean, key=lambda s: s["scene"]),
    }


def csv_rows(report: dict):
    for s in report["scenes"]:
        yield from scene_csv_rows(s)


def scene_csv_rows(s: dict):
    """The report.csv rows of one scene (one per run; a failed file is one row)."""
    runs = s["runs"] or [{}]
    for r in runs:
        de = r.get("delta_e2000") or {}
        yield {
            "scene": s["scene"], "status": r.get("status", s["status"]), "engine": r.get("engine", "all" if not s["runs"] else ""),
            "shading": r.get("shading", "all" if not s["runs"] else ""),
            "against": r.get("against", "nodes" if s["runs"] else "all"),
            **{f"delta_e2000_{k}": de.get(k, "") for k in ("mean", "p95", "p99", "p999", "max")},
            "above_jnd": r.get("above_jnd", ""), "coverage_mismatch": r.get("coverage_mismatch", ""),
            "visibility_mismatch": r.get("visibility_mismatch", ""),
            "delta_e2000_max_all": (r.get("delta_e2000_all") or {}).get("max", ""),
            "pixels_compared": r.get("pixels_compared", ""),
            "delta_e_itp_max": (r.get("delta_e_itp") or {}).get("max", ""),
            "max_abs_linear": r.get("max_abs_linear", ""), "psnr": (r.get("oiio") or {}).get("PSNR", ""),
            "delta_e_hyab_mean": (r.get("delta_e_hyab") or {}).get("mean", ""),
            "delta_e_hyab_p95": (r.get("delta_e_hyab") or {}).get("p95", ""),
            "flip_mean": (r.get("flip") or {}).get("mean", ""), "flip_p95": (r.get("flip") or {}).get("p95", ""),
            **{f"fitted_{k}_{q}": ((r.get("fitted") or {}).get(k) or {}).get(q, "")
               for k, q in (("delta_e2000", "mean"), ("delta_e2000", "p95"), ("delta_e_hyab", "p95"), ("flip", "p95"))},
            "fit": (r.get("fit") or {}).get("status", ""),
            "noise_floor_max": (r.get("noise_floor") or {}).get("max", ""),
            "core_seconds": r.get("core_seconds", ""), "blender_seconds": r.get("blender_seconds", ""),
            "error": r.get("error") or (s.get("error") if not s["runs"] else "") or "", "blend": s["blend"],
            "not_comparable": r.get("not_comparable") or "",
            "unmodelled": "; ".join(f"{f['label']} ({f['name']})" for f in r.get("features") or []
                                    if f.get("state") == "in picture"),
        }


def write_csv(path: Path, report: dict) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS)
    w.writeheader()
    for row in csv_rows(report):
        w.writerow({k: printable(v) if isinstance(v, str) else v for k, v in row.items()})
    _atomic(path, buf.getvalue())


def write_plot(path: Path, points) -> bool:
    """Core time against ΔE2000 (p99 filled, mean hollow) per run; Blender times for reference.
    ``points``: a PlotPoints, (shading, engine, core seconds, p99, mean, Blender seconds) per
    parity run, or a report (its parity runs). The points stay in one numpy array per group:
    thousands of runs plot in memory of a few dozen bytes each."""
    if isinstance(points, dict):
        points = [(r["shading"], r["engine"], r["core_seconds"], r["delta_e2000"]["p99"], r["delta_e2000"]["mean"],
                   r.get("blender_seconds") or 0.0) for s in points["scenes"] for r in s["runs"]
                  if r.get("delta_e2000") and r.get("against", "nodes") == "nodes"]
    if not isinstance(points, PlotPoints):
        pp = PlotPoints()
        for p in points:
            pp.add(*p)
        points = pp
    if not points:
        return False
    import matplotlib  # noqa: PLC0415
    import numpy as np  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    colors = {"flat": "#d95f02", "gouraud": "#7570b3", "phong": "#1b9e77"}
    markers = {"cycles": "o", "eevee": "s"}
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=110)
    floor = 1e-4
    t_min, b_min, b_max = np.inf, np.inf, -np.inf
    for (shading, engine), a in points.groups.items():  # one scatter call per (shading, engine)
        v = np.frombuffer(a, dtype=np.float64).reshape(-1, 4)  # core s, p99, mean, Blender s
        c, m = colors.get(shading, "k"), markers.get(engine, "^")
        # markers of a Line2D (drawn as one path), not scatter's collection: a few bytes a point
        ax.plot(v[:, 0], np.maximum(v[:, 1], floor), linestyle="none", color=c, marker=m, markersize=6,
                label=f"{shading} vs {engine}", alpha=0.85)
        ax.plot(v[:, 0], np.maximum(v[:, 2], floor), linestyle="none", color=c, marker=m, markersize=6,
                markerfacecolor="none", markeredgewidth=0.8, alpha=0.6)
        t_min, b_min, b_max = min(t_min, v[:, 0].min()), min(b_min, v[:, 3].min()), max(b_max, v[:, 3].max())
    ax.axvspan(b_min, b_max, color="0.85", zorder=0, label="Blender render times")
    ax.axhline(1.0, color="0.4", ls="--", lw=0.8)
    ax.text(ax.get_xlim()[0] if ax.get_xlim()[0] > 0 else t_min, 1.05,
            " just-noticeable difference (ΔE = 1)", fontsize=7, color="0.3")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("core render time (s)")
    ax.set_ylabel("ΔE2000 vs Blender (filled: p99, hollow: mean)")
    ax.set_title("Speed against error, per scene and run")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    _atomic(path, buf.getvalue())
    return True


def write_all(out: Path, report: dict) -> None:
    """Every report file of ``report`` (a document with all its scenes in memory)."""
    header = {k: v for k, v in report.items() if k != "scenes"}
    with ReportWriter(out, header) as w:
        for scene in sorted(report["scenes"], key=lambda sc: sc["scene"]):
            w.add(scene)


class PlotPoints:
    """The speed plot's points, four doubles per parity run in one array per (shading, engine):
    32 bytes a run where a tuple of Python floats takes some 200."""

    def __init__(self):
        self.groups: dict = {}

    def add(self, shading, engine, *values) -> None:
        self.groups.setdefault((shading, engine), array.array("d")).extend(values)

    def __bool__(self) -> bool:
        return bool(self.groups)

    def __iter__(self):
        for (shading, engine), a in self.groups.items():
            for i in range(0, len(a), 4):
                yield (shading, engine, *a[i:i + 4])


class ReportWriter:
    """report.json, report.jsonl, report.csv, index.html and the speed plot, written one scene at
    a time in memory bounded by one scene (plus 32 bytes per run for the plot), so that a
    merge of many shards never holds every scene. Use as a context manager; ``add`` scenes in
    name order; ``header`` holds the report's keys but the scenes (``time_split`` is summed here).

    report.jsonl is the same report one JSON object per line: the header, one line per scene,
    and a last line ``{"end": {...}}`` with what is known only at the end (the time split)."""

    def __init__(self, out: Path, header: dict):
        self.out, self.header = Path(out), dict(header)
        self.split: dict = {}
        self.count = self.errors = 0
        self.points = PlotPoints()
        self.worst: list = []  # (badness, name, one-line summary) of the 20 worst scenes
        self.fits = FitTally()
        self.answer = Answer()
        self._stack = contextlib.ExitStack()

    def __enter__(self):
        out, st = self.out, self._stack
        out.mkdir(parents=True, exist_ok=True)
        def opened(name):
            f = _Named(open(st.enter_context(atomic_path(out / name)), "w", encoding="utf-8"), out / name)
            st.callback(f.close)  # closed (its last write flushed) before the rename above
            return f

        self.json = opened("report.json")
        self.jsonl = opened("report.jsonl")
        self.csv_file = opened("report.csv")
        self.csv = csv.DictWriter(self.csv_file, fieldnames=CSV_FIELDS)
        self.csv.writeheader()
        self.rows = st.enter_context(tempfile.TemporaryFile("w+", encoding="utf-8", dir=out))
        self.sections = st.enter_context(tempfile.TemporaryFile("w+", encoding="utf-8", dir=out))
        head = {k: v for k, v in self.header.items() if k not in ("time_split",)}
        self.json.write("{\n" + "".join(f" {json.dumps(k)}: {json.dumps(v)},\n" for k, v in head.items()) + ' "scenes": [')
        self.jsonl.write(json.dumps(head) + "\n")
        return self

    def add(self, scene: dict) -> None:
        out = scene_outputs(scene)
        self.json.write(("," if self.count else "") + "\n" + out["json"])  # one line per scene: indent
        # would take Python's pure-Python encoder, several times slower
        self.jsonl.write(out["json"] + "\n")
        for row in out["csv"]:
            self.csv.writerow(row)
        for row in out["rows"]:
            self.rows.write(("," if self.rows.tell() else "") + row)
        self.sections.write(("," if self.sections.tell() else "") + out["section"])
        for k, v in out["split"]:
            self.split[k] = self.split.get(k, 0.0) + v
        for point in out["points"]:
            self.points.add(*point)
        self.count += 1
        self.errors += scene["status"] != "ok"
        self.fits.add(scene)
        self.answer.add(scene)
        heapq.heappush(self.worst, (out["badness"], scene["scene"], out["summary"]))
        if len(self.worst) > 20:
            heapq.heappop(self.worst)

    def __exit__(self, kind, exc, tb):
        if kind is not None:  # every temporary file removed, nothing renamed
            return self._stack.__exit__(kind, exc, tb)
        try:
            self.header["time_split"] = self.split
            tail = {k: v for k, v in self.header.items() if k == "time_split"}
            self.json.write("\n ],\n" + ",\n".join(f" {json.dumps(k)}: {json.dumps(v)}" for k, v in tail.items())
                            + "\n}\n")
            self.jsonl.write(json.dumps({"end": tail}) + "\n")
            for f in (self.json, self.jsonl, self.csv_file):  # a full disk is found here, before
                f.flush()  # the page is written and any file renamed into place
            st, out = self._stack, self.out
            plot = bool(self.points) and write_plot(Path(st.enter_context(atomic_path(out / "speed_error.png"))),
                                                    self.points)
            write_html_page(Path(st.enter_context(atomic_path(out / "index.html"))), self.header, self.count,
                            self.errors, self.rows, self.sections, plot, answer=self.answer.html())
        except BaseException:
            if not self._stack.__exit__(*sys.exc_info()):
                raise
            return False
        return self._stack.__exit__(None, None, None)


def scene_outputs(scene: dict) -> dict:
    """Everything ReportWriter writes of one scene, computed before any of it is written (merge
    computes it for each shard's scene while checking: a crafted report is refused in one line
    instead of failing halfway through the report with a traceback)."""
    split = [(str(k), float(v)) for k, v in (scene.get("time_split") or {}).items()]
    points = [(r["shading"], r["engine"], float(r["core_seconds"]), float(r["delta_e2000"]["p99"]),
               float(r["delta_e2000"]["mean"]), float(r.get("blender_seconds") or 0.0))
              for r in scene["runs"] if r.get("delta_e2000") and r.get("against", "nodes") == "nodes"]
    return {"json": json.dumps(scene),
            "csv": [{k: printable(v) if isinstance(v, str) else v for k, v in row.items()}
                    for row in scene_csv_rows(scene)],
            "rows": [row_json(row) for row in page_rows(scene)], "section": row_json(page_section(scene)),
            "split": split, "points": points, "badness": scene_badness(scene), "summary": summary_line(scene)}


class _Named:
    """A text file being written under a temporary name whose write errors (a full disk: ENOSPC,
    often raised only when the buffer is flushed) name the file it will become."""

    def __init__(self, f, name: Path):
        self.f, self.name = f, name

    def _call(self, fn, *a):
        try:
            return fn(*a)
        except OSError as e:
            if e.filename is None:
                raise OSError(e.errno, e.strerror or str(e), str(self.name)) from e
            raise

    def write(self, text: str) -> int:
        return self._call(self.f.write, text)

    def close(self) -> None:
        self._call(self.f.close)

    def flush(self) -> None:
        self._call(self.f.flush)
        self._call(os.fsync, self.f.fileno())

    def __getattr__(self, attr):  # what csv.DictWriter needs beside write
        return getattr(self.f, attr)


def read_jsonl(path: Path):
    """(header, scenes iterator, end) of a report.jsonl; the scenes are read as they are iterated."""
    f = open(path, encoding="utf-8")
    header = json.loads(f.readline())

    def scenes():
        with f:
            for line in f:
                doc = json.loads(line)
                if isinstance(doc, dict) and "end" in doc and "scene" not in doc:
                    return
                yield doc

    return header, scenes()


def summary_line(s: dict) -> str:
    if s["status"] != "ok" and not any(r.get("delta_e2000") for r in s["runs"]):
        # the whole message, never cut (a path cut in the middle names nothing); escaped: one line
        return f"{s['scene'][:28]:28s} ERROR  {printable(s.get('error') or '')}"
    runs = [r for r in s["runs"] if r.get("delta_e2000") and not r.get("not_comparable")]
    if not runs:
        r = next((r for r in s["runs"] if r.get("not_comparable")), None)
        why = r["not_comparable"] if r is not None else "no run compared"
        return f"{s['scene'][:28]:28s} {s['status']:6s} not comparable: {printable(why)}"
    r = max(runs, key=worst)
    de = r["delta_e2000"]
    label = f"{r['engine']}/{r['shading']}" + ("/native" if r.get("against") == "native" else "")
    return (f"{s['scene'][:28]:28s} {s['status']:6s} {label:18s} "
            f"{de['mean']:7.3f} {de['p99']:7.3f} {de['max']:7.3f} {100 * r['above_jnd']:6.2f}% "
            f"{100 * r['coverage_mismatch']:6.3f}% {100 * r.get('visibility_mismatch', 0.0):6.3f}%")


class FitTally:
    """The native runs' fit verdicts (native.fit_verdict) for the terminal summary: counts, and
    the first lines of the rejected ones."""

    SHOWN = 12

    def __init__(self):
        self.counts = {"kept": 0, "rejected": 0, "error": 0}
        self.lines: list = []
        self.not_comparable = 0  # native runs left out: not comparable, so their fit says nothing

    def add(self, scene: dict) -> None:
        for r in scene.get("runs") or []:
            verdict = r.get("fit")
            if r.get("against") != "native" or not isinstance(verdict, dict):
                continue
            if r.get("not_comparable"):  # nothing to fit against (a black picture, no pixel compared ...)
                self.not_comparable += 1
                continue
            status = verdict.get("status")
            self.counts[status] = self.counts.get(status, 0) + 1
            if status != "kept" and len(self.lines) < self.SHOWN:
                self.lines.append(f"  {scene['scene'][:28]} {r['engine']}/{r['shading']}: {verdict.get('note')}")

    def text(self) -> list:
        total = sum(self.counts.values())
        if not total:
            return [f"fitted Phong (native runs): {self.not_comparable} not comparable runs, no fit judged"] \
                if self.not_comparable else []
        c = self.counts
        head = (f"fitted Phong (native runs): kept in {c['kept']} of {total}, rejected in {c['rejected']} "
                f"(the default mapping renders the scene closer)" + (f", no fit in {c['error']}" if c["error"] else "")
                + (f"; {self.not_comparable} not comparable runs left out" if self.not_comparable else ""))
        more = c["rejected"] + c["error"] - len(self.lines)
        return [head, *self.lines] + ([f"  ... and {more} more in the report"] if more > 0 else [])


def summary(report, out: Path) -> str:
    """The one-screen text printed at the end: the 20 worst scenes, the time split, where the report is.
    ``report``: the report document, or the ReportWriter that wrote it."""
    if isinstance(report, ReportWriter):
        worst_lines = [line for _, _, line in sorted(report.worst, reverse=True)]
        count, n_err, split, seconds = report.count, report.errors, report.split, report.header.get("seconds", 0.0)
        fits, answer = report.fits, report.answer
    else:
        scenes = sorted(report["scenes"], key=lambda s: -scene_badness(s))
        worst_lines = [summary_line(s) for s in scenes[:20]]
        count, n_err = len(scenes), sum(s["status"] != "ok" for s in scenes)
        split, seconds = report.get("time_split") or {}, report.get("seconds", 0.0)
        fits, answer = FitTally(), Answer()
        for s in report["scenes"]:
            fits.add(s)
            answer.add(s)
    lines = [f"{'scene':28s} {'status':6s} {'worst run':18s} {'mean':>7s} {'p99':>7s} {'max':>7s} {'>JND':>7s} {'cover':>7s} "
             f"{'visib':>7s}"] + worst_lines
    if count > 20:
        lines.append(f"... and {count - 20} more in the report")
    lines += fits.text()
    if any(split.values()):
        lines.append("time (s, summed over files): " + ", ".join(f"{k.replace('_', ' ')} {v:.1f}"
                                                                 for k, v in split.items() if v)
                     + f"; {seconds:.1f} s wall")
        part, v, frac = largest_share(split)
        lines.append(f"largest share: {part.replace('_', ' ')}, {v:.1f} s ({100 * frac:.0f}% of the time summed over files)")
    answer_lines = answer.text()
    if answer_lines:
        lines += ["The answer:"] + [f"  {t}" for t in answer_lines]
    lines.append(f"{count} scenes, {n_err} with errors. Report: {out / 'index.html'} "
                 f"(also report.json, report.csv)")
    return "\n".join(lines)


def merge(dirs: list[Path], out: Path):
    """Check the shard folders and copy their scene folders into ``out``; returns (header, scenes):
    the merged report's header and a function giving its scenes in name order, read from the
    shards again as they are consumed (a shard's report.jsonl line by line), so that merging
    many shards holds one scene at a time.

    A shard's report is input like any other file: every scene name must be one the batch could
    have given (jobs.safe_name), every image path must lie in that scene's folder, the shards must
    share their settings and code version, and a scene folder is copied only if it holds plain
    files and folders (no symbolic link, which would read or write outside). Each folder is copied
    to a temporary name and swapped in whole, as the batch does, so an interrupted merge leaves
    complete scene folders only."""
    seen, first = {}, None
    scenes_out = out / "scenes"
    if scenes_out.is_symlink():
        raise ValueError(f"{scenes_out} is a symbolic link: merge writes only inside --out")
    for d in dirs:  # first every shard is checked whole, one scene at a time; nothing is written yet
        header, scenes, where = _shard(d)
        if first is None:
            first = (d, header)
        else:
            d0, rep0 = first
            if header["settings"] != rep0["settings"]:
                raise ValueError(f"{d} was run with different settings ({header['settings']} vs {rep0['settings']} "
                                 f"in {d0})")
            if header["code_version"] != rep0["code_version"]:
                raise ValueError(f"{d} was run with code version {header['code_version']}, {d0} with "
                                 f"{rep0['code_version']}: rerun one so that the results compare")
        for i, sc in scenes:
            _check_scene(sc, i, where)
            try:
                out_of_scene = scene_outputs(sc)
                csv.DictWriter(io.StringIO(), fieldnames=CSV_FIELDS).writerows(out_of_scene["csv"])
                (out_of_scene["json"] + "".join(out_of_scene["rows"]) + out_of_scene["section"]).encode("utf-8")
            except (KeyError, TypeError, ValueError, AttributeError, IndexError, OverflowError, RecursionError,
                    UnicodeError) as e:
                raise ValueError(f"{printable(where)}: scenes[{i}] ({sc['scene']}) holds values the batch does not "
                                 f"write, which cannot be reported ({type(e).__name__}: {printable(e)})") from None
            name = sc["scene"]
            if name.lower() in seen:  # the batch keeps names unique ignoring case (jobs.assign_names)
                raise ValueError(f"scene {name!r} is in more than one shard ({seen[name.lower()][0]} and {d})")
            src = d / "scenes" / name
            if os.path.lexists(src):  # a scene that failed early has no folder
                _plain_tree(src)
            seen[name.lower()] = (d, name)
    out.mkdir(parents=True, exist_ok=True)
    scenes_out.mkdir(exist_ok=True)
    for d, name in seen.values():  # then the scene folders are copied in, each swapped in whole
        src = d / "scenes" / name
        if not os.path.lexists(src):
            continue
        dst = inside(out, scenes_out / name)
        if src.resolve() != dst:  # merging into one of the shards: already in place
            _copy_in(src, dst, name)
    header = {k: v for k, v in first[1].items() if k not in ("scenes", "time_split", "workers", "seconds")}
    header.update(generated=time.strftime("%Y-%m-%d %H:%M:%S"), shard=f"merged {len(dirs)}", seconds=0.0)

    def merged():
        return heapq.merge(*((sc for _, sc in _shard(d)[1]) for d in dirs), key=lambda sc: sc["scene"])

    return header, merged


REPORT_KEYS = {"settings": dict, "code_version": str}
SCENE_KEYS = {"scene": str, "status": str, "runs": list}
RUN_KEYS = {"engine": str, "shading": str}


def _shard(d: Path):
    """(header, (index, scene) pairs in name order, path for messages) of a shard folder: its
    report.jsonl read as it goes, or its report.json (a report written before report.jsonl). The
    index is the scene's place in the file, for messages."""
    lines, whole = d / "report.jsonl", d / "report.json"
    for p in (d / "scenes", lines, whole):  # a link would read (and copy into --out) what it points to
        if p.is_symlink():
            raise ValueError(f"{printable(p)} is a symbolic link: merge reads only what a shard folder holds")
    try:
        if lines.is_file():
            header, scenes = read_jsonl(lines)
            scenes, where = enumerate(scenes), lines
        elif whole.is_file():
            doc = json.loads(whole.read_text(encoding="utf-8"))
            _need(doc, {"scenes": list}, "", whole)
            header, where = doc, whole
            scenes = iter(sorted(enumerate(doc["scenes"]),
                                 key=lambda p: str(p[1].get("scene")) if isinstance(p[1], dict) else ""))
        else:
            raise ValueError(f"{d} has no report.json (not a batch output folder?)")
    except (OSError, UnicodeDecodeError, RecursionError, json.JSONDecodeError) as e:
        raise ValueError(f"{d}: not a readable report ({e})") from None
    _need(header, REPORT_KEYS, "", where)
    if header.get("format", "phong-batch-report") != "phong-batch-report":
        raise ValueError(f"{where}: format {header.get('format')!r} is not a batch report")

    def checked():
        try:
            yield from scenes
        except (OSError, UnicodeDecodeError, RecursionError, json.JSONDecodeError) as e:
            raise ValueError(f"{where}: not a readable report ({e})") from None

    return header, checked(), where


def _need(doc, keys: dict, where: str, p) -> None:
    if not isinstance(doc, dict):
        raise ValueError(f"{p}: {where or 'the report'} is not an object")
    for k, t in keys.items():
        if not isinstance(doc.get(k), t):
            problem = "is missing" if k not in doc else f"should be {'an' if t is object else 'a'} {t.__name__}"
            raise ValueError(f"{p}: {where}{'.' if where else ''}{k} {problem}")


def _check_scene(s, i: int, p) -> None:
    _need(s, SCENE_KEYS, f"scenes[{i}]", p)
    name = s["scene"]
    if safe_name(name) != name:
        raise ValueError(f"{p}: scenes[{i}].scene {name!r} is not a name the batch gives (letters, digits, "
                         f"'.', '_', '-'; not hidden, at most 80 characters)")
    if s["status"] not in ("ok", "error"):
        raise ValueError(f"{p}: scenes[{i}].status {s['status']!r} is not 'ok' or 'error'")
    for j, r in enumerate(s["runs"]):
        _need(r, RUN_KEYS, f"scenes[{i}].runs[{j}]", p)
        if r["engine"] not in ENGINES or r["shading"] not in SHADINGS:
            raise ValueError(f"{p}: scenes[{i}].runs[{j}]: engine {r['engine']!r} / shading {r['shading']!r} "
                             f"is not one the batch runs")
        _check_images(r.get("images"), name, f"{p}: scenes[{i}].runs[{j}].images")
    gap = s.get("native_engine_gap")
    if isinstance(gap, dict):
        _check_images(gap.get("images"), name, f"{p}: scenes[{i}].native_engine_gap.images")


def _check_images(images, name: str, where: str) -> None:
    """Image paths of a run: relative, inside scenes/NAME/, of safe components, ending .png."""
    if images is None:
        return
    if not isinstance(images, dict):
        raise ValueError(f"{where} is not an object")
    for k, v in images.items():
        parts = v.split("/") if isinstance(v, str) else []
        if (len(parts) < 3 or parts[:2] != ["scenes", name] or not v.endswith(".png")
                or any(safe_name(c) != c for c in parts[2:])):
            raise ValueError(f"{where}.{k}: {v!r} is not an image path inside scenes/{name}/")


def _plain_tree(src: Path) -> None:
    """Refuse a scene folder that is a symbolic link or holds anything but files and folders."""
    if src.is_symlink() or not src.is_dir():
        raise ValueError(f"{src} is not a plain folder (a symbolic link?): refused")
    for root, dirs, files in os.walk(src):
        for n in dirs + files:
            p = Path(root) / n
            mode = os.lstat(p).st_mode
            if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                raise ValueError(f"{p} is not a plain file or folder (a symbolic link?): refused")


def _copy_in(src: Path, dst: Path, name: str) -> None:
    """Copy ``src`` to a hidden temporary folder beside ``dst`` and swap it in (the names the
    batch's stale-temp cleanup knows: .NAME.PID.XXXX, .NAME.old-PID-N)."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.{os.getpid()}.", dir=dst.parent))
    old = None
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700; a scene folder is as mkdir makes it
        shutil.copytree(src, tmp, symlinks=True, dirs_exist_ok=True)
        if os.path.lexists(dst):
            old = dst.with_name(f".{name}.old-{os.getpid()}-0")
            os.replace(dst, old)
        os.replace(tmp, dst)
    finally:
        for t in (tmp, old):
            if t is not None and os.path.lexists(t):
                shutil.rmtree(t, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
