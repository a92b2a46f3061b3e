"""The batch report: report.json, report.csv, index.html (html.py) and the speed-against-error plot.

``build_report`` turns per-scene results (jobs.py) into the report document; ``write_all``
writes every file atomically; ``summary`` is the one-screen text printed at the end (worst
scenes first); ``merge`` combines the outputs of several shards.
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import shutil
import stat
import tempfile
import time
from pathlib import Path

from phong_core.files import write_bytes

from .html import scene_badness, worst, write_html
from .jobs import ENGINES, SHADINGS, inside, safe_name

CSV_FIELDS = ("scene", "status", "engine", "shading", "against", "delta_e2000_mean", "delta_e2000_p95", "delta_e2000_p99",
              "delta_e2000_p999", "delta_e2000_max", "above_jnd", "coverage_mismatch", "visibility_mismatch",
              "delta_e2000_max_all", "pixels_compared",
              "delta_e_itp_max", "max_abs_linear", "psnr", "delta_e_hyab_mean", "delta_e_hyab_p95", "flip_mean",
              "flip_p95", "fitted_delta_e2000_mean", "fitted_delta_e2000_p95", "fitted_delta_e_hyab_p95", "fitted_flip_p95",
              "noise_floor_max", "core_seconds", "blender_seconds", "error", "blend")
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
        runs = s["runs"] or [{}]
        for r in runs:
            de = r.get("delta_e2000") or {}
            yield {
                "scene": s["scene"], "status": r.get("status", s["status"]), "engine": r.get("engine", ""),
                "shading": r.get("shading", ""), "against": r.get("against", "nodes" if s["runs"] else ""),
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
                "noise_floor_max": (r.get("noise_floor") or {}).get("max", ""),
                "core_seconds": r.get("core_seconds", ""), "blender_seconds": r.get("blender_seconds", ""),
                "error": r.get("error") or (s.get("error") if not s["runs"] else "") or "", "blend": s["blend"],
            }


def write_csv(path: Path, report: dict) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS)
    w.writeheader()
    for row in csv_rows(report):
        w.writerow(row)
    _atomic(path, buf.getvalue())


def write_plot(path: Path, report: dict) -> bool:
    """Core time against ΔE2000 (p99 filled, mean hollow) per run; Blender times for reference."""
    runs = [(s["scene"], r) for s in report["scenes"] for r in s["runs"]
            if r.get("delta_e2000") and r.get("against", "nodes") == "nodes"]
    if not runs:
        return False
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    colors = {"flat": "#d95f02", "gouraud": "#7570b3", "phong": "#1b9e77"}
    markers = {"cycles": "o", "eevee": "s"}
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=110)
    floor = 1e-4
    groups: dict = {}
    for _, r in runs:  # one scatter call per (shading, engine): thousands of runs plot at once
        groups.setdefault((r["shading"], r["engine"]), []).append(r)
    for (shading, engine), rs in groups.items():
        c, m = colors.get(shading, "k"), markers.get(engine, "^")
        t = [r["core_seconds"] for r in rs]
        ax.scatter(t, [max(r["delta_e2000"]["p99"], floor) for r in rs], color=c, marker=m,
                   label=f"{shading} vs {engine}", alpha=0.85)
        ax.scatter(t, [max(r["delta_e2000"]["mean"], floor) for r in rs], facecolors="none", edgecolors=c,
                   marker=m, alpha=0.6, linewidths=0.8)
    bt = [r["blender_seconds"] for _, r in runs]
    ax.axvspan(min(bt), max(bt), color="0.85", zorder=0, label="Blender render times")
    ax.axhline(1.0, color="0.4", ls="--", lw=0.8)
    ax.text(ax.get_xlim()[0] if ax.get_xlim()[0] > 0 else min(r["core_seconds"] for _, r in runs), 1.05,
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
    _atomic(out / "report.json", json.dumps(report, indent=1))
    write_csv(out / "report.csv", report)
    plot = write_plot(out / "speed_error.png", report)
    write_html(out / "index.html", report, plot)


def summary(report: dict, out: Path) -> str:
    scenes = sorted(report["scenes"], key=lambda s: -scene_badness(s))
    lines = [f"{'scene':28s} {'status':6s} {'worst run':18s} {'mean':>7s} {'p99':>7s} {'max':>7s} {'>JND':>7s} {'cover':>7s} "
             f"{'visib':>7s}"]
    for s in scenes[:20]:
        if s["status"] != "ok" and not any(r.get("delta_e2000") for r in s["runs"]):
            lines.append(f"{s['scene'][:28]:28s} ERROR  {(s.get('error') or '')[:70]}")
            continue
        runs = [r for r in s["runs"] if r.get("delta_e2000")]
        r = max(runs, key=worst)
        de = r["delta_e2000"]
        label = f"{r['engine']}/{r['shading']}" + ("/native" if r.get("against") == "native" else "")
        lines.append(f"{s['scene'][:28]:28s} {s['status']:6s} {label:18s} "
                     f"{de['mean']:7.3f} {de['p99']:7.3f} {de['max']:7.3f} {100 * r['above_jnd']:6.2f}% "
                     f"{100 * r['coverage_mismatch']:6.3f}% {100 * r.get('visibility_mismatch', 0.0):6.3f}%")
    if len(scenes) > 20:
        lines.append(f"... and {len(scenes) - 20} more in the report")
    n_err = sum(s["status"] != "ok" for s in scenes)
    split = report.get("time_split") or {}
    if any(split.values()):
        lines.append("time (s, summed over files): " + ", ".join(f"{k.replace('_', ' ')} {v:.1f}"
                                                                 for k, v in split.items() if v)
                     + f"; {report.get('seconds', 0.0):.1f} s wall")
    lines.append(f"{len(scenes)} scenes, {n_err} with errors. Report: {out / 'index.html'} "
                 f"(also report.json, report.csv)")
    return "\n".join(lines)


def merge(dirs: list[Path], out: Path) -> dict:
    """One report from several shard folders; scene folders are copied into ``out``.

    A shard's report.json is input like any other file: every scene name must be one the
    batch could have given (jobs.safe_name), every image path must lie in that scene's
    folder, the shards must share their settings and code version, and a scene folder is
    copied only if it holds plain files and folders (no symbolic link, which would read or
    write outside). Each folder is copied to a temporary name and swapped in whole, as the
    batch does, so an interrupted merge leaves complete scene folders only."""
    scenes, seen, first = {}, {}, None
    for d in dirs:
        rep = _shard_report(d)
        if first is None:
            first = (d, rep)
        else:
            d0, rep0 = first
            if rep["settings"] != rep0["settings"]:
                raise ValueError(f"{d} was run with different settings ({rep['settings']} vs {rep0['settings']} "
                                 f"in {d0})")
            if rep["code_version"] != rep0["code_version"]:
                raise ValueError(f"{d} was run with code version {rep['code_version']}, {d0} with "
                                 f"{rep0['code_version']}: rerun one so that the results compare")
        for s in rep["scenes"]:
            name = s["scene"]
            if name.lower() in seen:  # the batch keeps names unique ignoring case (jobs.assign_names)
                raise ValueError(f"scene {name!r} is in more than one shard ({seen[name.lower()]} and {d})")
            seen[name.lower()] = d
            scenes[name] = (d, s)
    settings, code = first[1]["settings"], first[1]["code_version"]
    out.mkdir(parents=True, exist_ok=True)
    scenes_out = out / "scenes"
    if scenes_out.is_symlink():
        raise ValueError(f"{scenes_out} is a symbolic link: merge writes only inside --out")
    scenes_out.mkdir(exist_ok=True)
    for name, (d, s) in scenes.items():
        src = d / "scenes" / name
        if not os.path.lexists(src):
            continue  # a scene that failed early has no folder
        _plain_tree(src)
        dst = inside(out, scenes_out / name)
        if src.resolve() == dst:
            continue  # merging into one of the shards: already in place
        _copy_in(src, dst, name)
    return build_report([s for _, s in scenes.values()], settings, code, shard=f"merged {len(dirs)}")


REPORT_KEYS = {"settings": dict, "code_version": str, "scenes": list}
SCENE_KEYS = {"scene": str, "status": str, "runs": list}
RUN_KEYS = {"engine": str, "shading": str}


def _shard_report(d: Path) -> dict:
    """A shard's report.json, checked: the keys merge and the report use, with their types."""
    p = d / "report.json"
    if not p.is_file():
        raise ValueError(f"{d} has no report.json (not a batch output folder?)")
    try:
        rep = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:
        raise ValueError(f"{p}: not a readable report ({e})") from None

    def need(doc, keys: dict, where: str):
        if not isinstance(doc, dict):
            raise ValueError(f"{p}: {where} is not an object")
        for k, t in keys.items():
            if not isinstance(doc.get(k), t):
                problem = "is missing" if k not in doc else f"should be {'an' if t is object else 'a'} {t.__name__}"
                raise ValueError(f"{p}: {where}{'.' if where else ''}{k} {problem}")

    need(rep, REPORT_KEYS, "")
    if rep.get("format", "phong-batch-report") != "phong-batch-report":
        raise ValueError(f"{p}: format {rep.get('format')!r} is not a batch report")
    for i, s in enumerate(rep["scenes"]):
        need(s, SCENE_KEYS, f"scenes[{i}]")
        name = s["scene"]
        if safe_name(name) != name:
            raise ValueError(f"{p}: scenes[{i}].scene {name!r} is not a name the batch gives (letters, digits, "
                             f"'.', '_', '-'; not hidden, at most 80 characters)")
        if s["status"] not in ("ok", "error"):
            raise ValueError(f"{p}: scenes[{i}].status {s['status']!r} is not 'ok' or 'error'")
        for j, r in enumerate(s["runs"]):
            need(r, RUN_KEYS, f"scenes[{i}].runs[{j}]")
            if r["engine"] not in ENGINES or r["shading"] not in SHADINGS:
                raise ValueError(f"{p}: scenes[{i}].runs[{j}]: engine {r['engine']!r} / shading {r['shading']!r} "
                                 f"is not one the batch runs")
            _check_images(r.get("images"), name, f"{p}: scenes[{i}].runs[{j}].images")
        gap = s.get("native_engine_gap")
        if isinstance(gap, dict):
            _check_images(gap.get("images"), name, f"{p}: scenes[{i}].native_engine_gap.images")
    return rep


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
