"""Measure core-against-Blender parity on the small parity scenes (docs/blender-parity.md).

    python scripts/blender_parity.py [--engines cycles,eevee] [--out out/parity]   (runs this module)

For each engine x shading mode x light type x fog on/off: build phong_tools.blender_scenes.parity_scene,
extract it, render it with the core (default settings: 1 sample at pixel centres, the shading
plan) and with Blender through the Phong node setup (render_setup's deterministic settings),
and compare with phong_core.compare (CIEDE2000 over pixels covered in both; coverage
mismatches apart). Each case is compared twice: 'raw' (the core as is) and 'explained' (the
core scene with the rounding Blender applies reproduced: precision.emulate; for EEVEE also its
half-float render target). Writes parity.json and parity.md into --out and prints the table.

    python scripts/blender_parity.py --library out/lib     (a batch output: scripts/batch.py)

explains a batch over the bundled scenes instead: for every run it renders the core again with
Blender's rounding reproduced (precision.emulate; EEVEE: its half-float target too) and compares
with the batch's Blender image over the pixels where both show the same surface (the batch's
surface-id render against the emulated core's visible polygons). Writes library.json and
library.md into the batch folder: per run, the batch's own numbers (as is) next to these.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from phong_core.files import write_text

MODES = ("phong", "gouraud", "flat")


def run_case(kind: str, fog: bool, mode: str, engine: str, out_dir: Path | None = None, width=96, height=72) -> dict:
    """Build, render both ways, compare. Returns the statistics and the images."""
    import phong_core  # noqa: PLC0415
    from phong_compare import pipeline, precision  # noqa: PLC0415
    from phong_core.compare import compare  # noqa: PLC0415

    from . import blender_scenes as bs  # noqa: PLC0415

    scene = bs.parity_scene(kind, fog, width, height)
    core_scene, _ = pipeline.extract(scene, shading=mode)
    core = phong_core.render(core_scene).rgba
    explained_scene = precision.emulate(core_scene, engine, mode)  # this Blender's conventions
    explained = precision.render_target(phong_core.render(explained_scene).rgba, engine)
    path = (out_dir or Path("out/parity")) / f"{engine.lower()}_{mode}_{kind}_{'fog' if fog else 'nofog'}.exr"
    with pipeline.phong_setup(scene, core_scene, mode) as report:
        blender, seconds = pipeline.render(scene, engine, path)
    raw_c, exp_c = compare(core, blender, core_scene.color_space), compare(explained, blender, core_scene.color_space)
    both = (explained[..., 3] > 0.999) & (blender[..., 3] > 0.999)
    diff = np.abs(explained[..., :3] - blender[..., :3])
    rel = diff / np.maximum(np.abs(explained[..., :3]), 1e-6)
    # Cycles' float32 hit points are bounded, not reproduced (precision.HIT_POINT_ULPS): the
    # relative check counts what lies beyond that bound (grazing pixels amplify it)
    rel_beyond = rel
    if engine.upper() == "CYCLES" and mode == "phong":
        bound = precision.hit_point_bound(explained_scene, lambda s: phong_core.render(s).rgba)
        rel_beyond = np.maximum(diff - bound, 0.0) / np.maximum(np.abs(explained[..., :3]), 1e-6)
    return {
        "engine": engine.lower(), "mode": mode, "light": kind, "fog": fog,
        "raw": _stats(raw_c), "explained": _stats(exp_c),
        "explained_max_rel": float(rel_beyond[both].max()) if both.any() else 0.0,
        "explained_max_rel_unbounded": float(rel[both].max()) if both.any() else 0.0,
        "blender_version": _version(),
        "blender_seconds": seconds, "nodes": sum(report.node_groups.values()),
        "images": {"core": core, "explained": explained, "blender": blender},
    }


def _version() -> str:
    import bpy  # noqa: PLC0415

    return bpy.app.version_string


def _stats(c) -> dict:
    return {"max_abs": c.max_abs_linear, "de_max": c.delta_e2000["max"], "de_p99": c.delta_e2000["p99"],
            "de_mean": c.delta_e2000["mean"], "coverage_mismatch": c.coverage_mismatch_pixels,
            "pixels": c.pixels_compared}


def table(rows) -> str:
    lines = ["| engine | mode | light | fog | raw max abs | raw max ΔE | raw p99 ΔE | raw coverage px | "
             "explained max abs | explained max ΔE | explained coverage px |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a, e = r["raw"], r["explained"]
        lines.append(f"| {r['engine']} | {r['mode']} | {r['light']} | {'on' if r['fog'] else 'off'} | "
                     f"{a['max_abs']:.2g} | {a['de_max']:.3g} | {a['de_p99']:.3g} | {a['coverage_mismatch']} | "
                     f"{e['max_abs']:.2g} | {e['de_max']:.3g} | {e['coverage_mismatch']} |")
    return "\n".join(lines)


def explain_run(scene_dir: Path, worker: dict, scene, run: dict) -> dict:
    """One batch run explained: the core with Blender's rounding against the batch's Blender image."""
    from phong_compare import precision  # noqa: PLC0415
    from phong_core.compare import compare, same_surface  # noqa: PLC0415
    from phong_core.imageio import read_image  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    engine, mode = run["engine"], run["shading"]
    version = worker.get("blender_version")  # the batch's Blender, not necessarily this one
    blender = read_image(scene_dir / f"{engine}-{mode}" / "blender.exr")
    res = Renderer(precision.emulate(scene, engine, mode, version=version)).render(shading=mode)
    rgba = precision.render_target(res.rgba, engine, version)
    same = None
    ids_path = scene_dir / f"{engine}-surface.npz"
    numbers = (worker.get("surface_ids") or {}).get("objects")
    if ids_path.exists() and numbers is not None:
        with np.load(ids_path) as f:
            same = same_surface(f["ids"], numbers, res.surface)
    c = compare(rgba, blender, scene.color_space, same_surface=same)
    return {"max": c.delta_e2000["max"], "p99": c.delta_e2000["p99"], "max_abs": c.max_abs_linear,
            "visibility_mismatch_pixels": c.visibility_mismatch_pixels,
            "coverage_mismatch_pixels": c.coverage_mismatch_pixels}


def explain_library(folder: Path) -> list[dict]:
    from phong_core import load_scene  # noqa: PLC0415

    report = json.loads((folder / "report.json").read_text())
    rows = []
    for sc in report["scenes"]:
        d = folder / "scenes" / sc["scene"]
        if sc["status"] != "ok" or not (d / "scene.json").exists():
            continue
        scene = load_scene(d / "scene.json")
        worker = json.loads((d / "worker.json").read_text())
        for run in sc["runs"]:
            if run.get("status") != "ok":
                continue
            de, de_all = run["delta_e2000"], run.get("delta_e2000_all") or run["delta_e2000"]
            row = {"scene": sc["scene"], "engine": run["engine"], "shading": run["shading"],
                   "as_is": {"max": de["max"], "p99": de["p99"], "max_all": de_all["max"],
                             "visibility_mismatch_pixels": run.get("visibility_mismatch_pixels"),
                             "coverage_mismatch_pixels": run["coverage_mismatch_pixels"],
                             "pixels_compared": run["pixels_compared"]},
                   "explained": explain_run(d, worker, scene, run)}
            rows.append(row)
            print(library_table([row]).splitlines()[-1], flush=True)
    return rows


def library_table(rows) -> str:
    lines = ["| scene | engine | mode | compared px | visibility px | coverage px | max ΔE all covered | "
             "max ΔE same surface | p99 | explained: max ΔE | p99 | max abs |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a, e = r["as_is"], r["explained"]
        lines.append(f"| {r['scene']} | {r['engine']} | {r['shading']} | {a['pixels_compared']} | "
                     f"{a['visibility_mismatch_pixels']} | {a['coverage_mismatch_pixels']} | {a['max_all']:.3g} | "
                     f"{a['max']:.3g} | {a['p99']:.2g} | {e['max']:.3g} | {e['p99']:.2g} | {e['max_abs']:.2g} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engines", default="cycles,eevee")
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--out", default="out/parity")
    ap.add_argument("--library", metavar="DIR", help="explain a batch output folder (scripts/batch.py --out DIR)")
    args = ap.parse_args(argv)
    import bpy  # noqa: PLC0415

    if args.library:
        folder = Path(args.library)
        if not (folder / "report.json").exists():
            print(f"error: {folder} has no report.json (run scripts/batch.py --out {folder} first)", file=sys.stderr)
            return 2
        rows = explain_library(folder)
        write_text(folder / "library.json", json.dumps(rows, indent=1))
        write_text(folder / "library.md", library_table(rows) + "\n")
        print(library_table(rows))
        return 0

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.perf_counter()
    for engine in args.engines.split(","):
        for mode in args.modes.split(","):
            for kind in ("point", "directional", "spot"):
                for fog in (False, True):
                    r = run_case(kind, fog, mode, engine.upper(), out)
                    r.pop("images")
                    rows.append(r)
                    print(table([r]).splitlines()[-1], flush=True)
    doc = {"blender": bpy.app.version_string, "seconds": time.perf_counter() - t0, "cases": rows}
    write_text(out / "parity.json", json.dumps(doc, indent=1))
    write_text(out / "parity.md", f"Blender {bpy.app.version_string}\n\n" + table(rows) + "\n")
    print(table(rows))
    for engine in sorted({r["engine"] for r in rows}):
        sub = [r for r in rows if r["engine"] == engine]
        for key in ("raw", "explained"):
            print(f"{engine} {key}: max abs {max(r[key]['max_abs'] for r in sub):.3g}, max ΔE {max(r[key]['de_max'] for r in sub):.3g}, "
                  f"max p99 ΔE {max(r[key]['de_p99'] for r in sub):.3g}, max coverage mismatch {max(r[key]['coverage_mismatch'] for r in sub)} px")
        print(f"{engine} explained max relative: {max(r['explained_max_rel'] for r in sub):.3g}")
    return 0
