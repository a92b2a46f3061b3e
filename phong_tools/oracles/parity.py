"""Measure core-against-Blender parity on the small parity scenes (docs/blender-parity.md).

    python scripts/blender_parity.py [--engines cycles,eevee] [--out out/parity]   (runs this module)

For each engine x shading mode x light type x fog on/off: build phong_tools.oracles.blender_scenes.parity_scene,
extract it, render it with the core (default settings: 1 sample at pixel centres, the shading
plan) and with Blender through the Phong node setup (render_setup's deterministic settings),
and compare with phong_core.compare (CIEDE2000 over pixels covered in both; coverage
mismatches apart). Each case is compared twice: 'raw' (the core as is) and 'explained' (the
core scene with the rounding Blender applies reproduced: precision.emulate; for EEVEE also its
half-float render target). Writes parity.json and parity.md into --out and prints the table.

    python scripts/blender_parity.py --library out/lib     (a batch output: scripts/batch.py)

explains a batch over the bundled scenes instead: for every run it renders the core again with
the batch's Blender version's rounding reproduced (precision.emulate; EEVEE: its half-float target
too) and compares with the batch's Blender image over the pixels where both show the same surface
(the batch's surface-id render against the emulated core's visible polygons). A scene far from
the origin (``far_from_origin``: float32 spacing above 2^-11 px) is labelled, and re-rendered by
the batch's Blender (this one, or the batch's --blender executable) with the scene moved to the
camera (``explain_at_camera``): what is left there is what float32 world coordinates did not
cause. Run it with the project's Python (.venv): the comparison needs colour-science, which
Debian's Blender 3.4 lacks; a 3.4 batch is explained from .venv, 3.4 re-rendering at the camera.
Writes library.json and library.md into the batch folder: per run, the batch's own numbers
(as is) next to these.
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
# far_from_origin and FAR_SPACING_PX live with the batch, which labels its runs with them.
from phong_tools.batch.comparing import FAR_SPACING_PX, far_from_origin  # noqa: E402,F401


def run_case(kind: str, fog: bool, mode: str, engine: str, out_dir: Path | None = None, width=96, height=72,
             build=None) -> dict:
    """Build, render both ways, compare. Returns the statistics and the images. ``build``: a
    function () -> bpy Scene to use instead of the parity scene of ``kind`` (``kind`` then only
    names the case)."""
    import phong_core  # noqa: PLC0415
    from phong_compare import pipeline, precision  # noqa: PLC0415
    from phong_core.compare import compare  # noqa: PLC0415

    from . import blender_scenes as bs  # noqa: PLC0415

    scene = bs.parity_scene(kind, fog, width, height) if build is None else build()
    core_scene, _ = pipeline.extract(scene, shading=mode, engine=engine, shader_textures=mode == "phong")
    core = phong_core.render(core_scene).rgba
    path = (out_dir or Path("out/parity")) / f"{engine.lower()}_{mode}_{kind}_{'fog' if fog else 'nofog'}.exr"
    with pipeline.phong_setup(scene, core_scene, mode) as report:
        blender, seconds = pipeline.render(scene, engine, path)
    # this Blender's conventions (and its GPU's, known once it has rendered)
    explained_scene = precision.emulate(core_scene, engine, mode, gpu=precision.gpu_name())
    explained = precision.render_target(phong_core.render(explained_scene).rgba, engine)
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
        "images": {"core": core, "explained": explained, "blender": blender}, "core_scene": core_scene,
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
    from phong_core.imageio import read_image  # noqa: PLC0415

    engine = run["engine"]
    blender = read_image(scene_dir / f"{engine}-{run['shading']}" / "blender.exr")
    ids = None
    ids_path = scene_dir / f"{engine}-surface.npz"
    numbers = (worker.get("surface_ids") or {}).get("objects")
    if ids_path.exists() and numbers is not None:
        with np.load(ids_path) as f:
            ids = (f["ids"], numbers)
    return _explained(scene, engine, run["shading"], worker.get("blender_version"), blender, ids)


def _explained(scene, engine: str, mode: str, version, blender, ids=None) -> dict:
    """The core with Blender ``version``'s rounding (precision.emulate) against ``blender``, over
    the pixels showing the same surface when ``ids`` = (surface ids, object numbers) is given."""
    from phong_compare import precision  # noqa: PLC0415
    from phong_core.compare import compare, same_surface  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    res = Renderer(precision.emulate(scene, engine, mode, version=version)).render(shading=mode)
    rgba = precision.render_target(res.rgba, engine, version)
    same = same_surface(ids[0], ids[1], res.surface) if ids is not None else None
    c = compare(rgba, blender, scene.color_space, same_surface=same)
    return {"max": c.delta_e2000["max"], "p99": c.delta_e2000["p99"], "max_abs": c.max_abs_linear,
            "visibility_mismatch_pixels": c.visibility_mismatch_pixels,
            "coverage_mismatch_pixels": c.coverage_mismatch_pixels}


def recentre(bl_scene) -> tuple:
    """Move the whole Blender scene so that its camera sits at the world origin: every object
    without a parent by minus the camera's world position (exact in float32 for objects near the
    camera). The core scene extracted afterwards is the same up to float64 rounding (the core
    works relative to the camera); Blender's float32 world coordinates become small. Returns the
    offset."""
    import bpy  # noqa: PLC0415

    offset = bl_scene.camera.matrix_world.translation.copy()
    for ob in bl_scene.objects:
        if ob.parent is None:
            ob.location = ob.location - offset
    bpy.context.view_layer.update()
    return tuple(float(x) for x in offset)


def render_at_camera(blend, engines, modes, out_dir: Path, resolution=None, scale=None) -> dict:
    """Blender's half of the far-from-origin explanation, in this Blender (needs numpy only, so
    Debian's 3.4 runs it too: ``--render-at-camera``): ``blend`` extracted (before.json), moved to
    the camera (``recentre``), extracted again (scene.json) and rendered per engine and mode
    (<engine>-<mode>.exr), with surface ids (<engine>-surface.npz, 4.2+). Writes and returns
    at_camera.json's content."""
    import bpy  # noqa: PLC0415

    from phong_compare import pipeline  # noqa: PLC0415
    from phong_core.scenefile import save_scene  # noqa: PLC0415

    out_dir.mkdir(parents=True, exist_ok=True)
    bl_scene = pipeline.open_blend(blend)
    pipeline.set_size(bl_scene, resolution, scale)
    before, _ = pipeline.extract(bl_scene)
    save_scene(before, out_dir / "before")
    offset = recentre(bl_scene)
    scene, _ = pipeline.extract(bl_scene)
    save_scene(scene, out_dir / "scene")
    doc = {"blender": bpy.app.version_string, "offset": offset, "objects": None, "runs": {}}
    for engine in engines:
        if bpy.app.version >= (4, 2, 0):
            ids, doc["objects"] = pipeline.surface_ids(bl_scene, scene, engine, out_dir / f"{engine}-surface.exr")
            np.savez_compressed(out_dir / f"{engine}-surface.npz", ids=ids)
        for mode in modes:
            try:
                with pipeline.phong_setup(bl_scene, scene, mode):
                    pipeline.render(bl_scene, engine, out_dir / f"{engine}-{mode}.exr")
                doc["runs"][f"{engine}/{mode}"] = {"ok": True}
            except Exception as e:  # noqa: BLE001 - e.g. Gouraud in 3.4: the other runs go on
                doc["runs"][f"{engine}/{mode}"] = {"ok": False, "error": f"{type(e).__name__}: {e}"}
    write_text(out_dir / "at_camera.json", json.dumps(doc, indent=1))
    return doc


def compare_at_camera(out_dir: Path, version) -> dict:
    """The core's half: each re-render at the camera against the core with ``version``'s rounding
    (over the pixels showing the same surface where ids exist). {"engine/mode": statistics or
    {"error"}, "offset", "blender", "core_shift": the core's own largest change from the move}."""
    import phong_core  # noqa: PLC0415
    from phong_core.imageio import read_image  # noqa: PLC0415

    doc = json.loads((out_dir / "at_camera.json").read_text())
    scene = phong_core.load_scene(out_dir / "scene.json")
    a, b = phong_core.render(phong_core.load_scene(out_dir / "before.json")).rgba, phong_core.render(scene).rgba
    both = (a[..., 3] > 0.999) & (b[..., 3] > 0.999)
    out = {"offset": doc["offset"], "blender": doc["blender"],
           "core_shift": float(np.abs(a - b)[..., :3][both].max()) if both.any() else 0.0}
    for key, run in doc["runs"].items():
        if not run["ok"]:
            out[key] = {"error": run["error"]}
            continue
        engine, mode = key.split("/")
        ids = None
        if (out_dir / f"{engine}-surface.npz").exists() and doc["objects"] is not None:
            with np.load(out_dir / f"{engine}-surface.npz") as f:
                ids = (f["ids"], doc["objects"])
        out[key] = _explained(scene, engine, mode, version, read_image(out_dir / f"{engine}-{mode}.exr"), ids)
    return out


def explain_at_camera(blend, engines, modes, version, out_dir: Path, resolution=None, scale=None,
                      blender_exe=None) -> dict:
    """The far-from-origin explanation: ``blend`` re-rendered with its scene moved to the camera,
    by this Blender or by ``blender_exe`` (a Blender executable, ``-b -P``), then compared with
    the core (``render_at_camera``, ``compare_at_camera``)."""
    if blender_exe is None:
        render_at_camera(blend, engines, modes, out_dir, resolution, scale)
    else:
        import subprocess  # noqa: PLC0415

        script = Path(__file__).resolve().parents[2] / "scripts" / "blender_parity.py"
        cmd = [blender_exe, "-b", "--factory-startup", "-P", str(script), "--", "--render-at-camera", str(blend),
               "--out", str(out_dir), "--engines", ",".join(engines), "--modes", ",".join(modes)]
        if resolution:
            cmd += ["--resolution", f"{resolution[0]}x{resolution[1]}"]
        if scale:
            cmd += ["--scale", str(scale)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, env=_foreign_blender_env())
        if r.returncode != 0 or not (out_dir / "at_camera.json").exists():
            return {"skipped": f"{blender_exe} failed ({r.returncode}): {(r.stderr or r.stdout).strip()[-300:]}"}
    return compare_at_camera(out_dir, version)


def _foreign_blender_env() -> dict:
    """This process's environment without what the imported bpy module put there (OCIO names
    bpy's colour configuration, which another Blender cannot read: Debian's 3.4 aborts)."""
    import os  # noqa: PLC0415

    return {k: v for k, v in os.environ.items() if not (k == "OCIO" and ("bpy" in v or "blender" in v.lower()))}


def _blender_for(version, report: dict):
    """How to run Blender ``version`` (the batch's): None for this process's Blender, the batch's
    --blender executable when that is the version, else False."""
    import bpy  # noqa: PLC0415

    wanted = str(version).split()[0]
    if wanted == bpy.app.version_string.split()[0]:
        return None
    exe = (report.get("settings") or {}).get("blender")  # the batch records the executable's name
    if exe and exe != "module":
        import shutil  # noqa: PLC0415
        import subprocess  # noqa: PLC0415

        exe = shutil.which(exe) or exe

        try:
            r = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60, env=_foreign_blender_env())
        except OSError:
            return False
        if r.stdout.split()[1:2] == [wanted]:
            return exe
    return False


def explain_library(folder: Path) -> list[dict]:
    from phong_core import load_scene  # noqa: PLC0415

    report = json.loads((folder / "report.json").read_text())
    rows = []
    for sc in report["scenes"]:
        d = folder / "scenes" / sc["scene"]
        if not (d / "scene.json").exists() or not (d / "worker.json").exists():
            continue  # the Blender side failed: nothing to explain (a failed run alone is skipped below)
        scene = load_scene(d / "scene.json")
        worker = json.loads((d / "worker.json").read_text())
        far = far_from_origin(scene)
        at_camera = None
        runs = [r for r in sc["runs"] if r.get("status") == "ok" and r.get("against", "nodes") == "nodes"]
        if far["far"] and runs:
            version = worker.get("blender_version")
            exe = _blender_for(version, report)
            if exe is False:
                at_camera = {"skipped": f"the batch ran Blender {version}: run blender_parity --library with it"}
            else:
                task = json.loads((d / "task.json").read_text()) if (d / "task.json").exists() else {}
                at_camera = explain_at_camera(task.get("blend") or sc["blend"], sorted({r["engine"] for r in runs}),
                                              [m for m in MODES if any(r["shading"] == m for r in runs)], version,
                                              folder / "at_camera" / sc["scene"], task.get("resolution"),
                                              task.get("scale"), blender_exe=exe)
        for run in runs:
            de, de_all = run["delta_e2000"], run.get("delta_e2000_all") or run["delta_e2000"]
            row = {"scene": sc["scene"], "engine": run["engine"], "shading": run["shading"],
                   "blender_version": worker.get("blender_version"),
                   "as_is": {"max": de["max"], "p99": de["p99"], "max_all": de_all["max"],
                             "visibility_mismatch_pixels": run.get("visibility_mismatch_pixels"),
                             "coverage_mismatch_pixels": run["coverage_mismatch_pixels"],
                             "pixels_compared": run["pixels_compared"]},
                   "explained": explain_run(d, worker, scene, run)}
            if far["far"]:
                row["far_from_origin"] = far
                if "skipped" in at_camera:
                    row["explained_at_camera"] = at_camera
                else:
                    row["explained_at_camera"] = at_camera.get(f"{run['engine']}/{run['shading']}", {"error": "not re-rendered"})
                    row["explained_at_camera"] = {**row["explained_at_camera"], "core_shift": at_camera["core_shift"],
                                                  "offset": at_camera["offset"]}
            rows.append(row)
            print(library_table([row]).splitlines()[-1], flush=True)
    return rows


def library_table(rows) -> str:
    """Markdown: per run, the batch's numbers (as is), the explained ones and, for a scene far from
    the origin (``far_from_origin``, labelled in the last column), those of its re-render at the
    camera (``explain_at_camera``)."""
    lines = ["| scene | engine | mode | compared px | visibility px | coverage px | max ΔE all covered | "
             "max ΔE same surface | p99 | explained: max ΔE | p99 | max abs | far from the origin: at the camera, explained max ΔE, p99 |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a, e = r["as_is"], r["explained"]
        far = ""
        if r.get("far_from_origin"):
            c = r.get("explained_at_camera") or {}
            spacing = f"float32 spacing {r['far_from_origin']['spacing_px']:.2g} px"
            far = (f"{spacing}: {c['max']:.3g}, {c['p99']:.2g}" if "max" in c
                   else f"{spacing}: {c.get('skipped') or c.get('error') or 'not re-rendered'}")
        lines.append(f"| {r['scene']} | {r['engine']} | {r['shading']} | {a['pixels_compared']} | "
                     f"{a['visibility_mismatch_pixels']} | {a['coverage_mismatch_pixels']} | {a['max_all']:.3g} | "
                     f"{a['max']:.3g} | {a['p99']:.2g} | {e['max']:.3g} | {e['p99']:.2g} | {e['max_abs']:.2g} | {far} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engines", default="cycles,eevee")
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--out", default="out/parity")
    ap.add_argument("--library", metavar="DIR", help="explain a batch output folder (scripts/batch.py --out DIR)")
    ap.add_argument("--render-at-camera", metavar="BLEND", help="render BLEND moved to the camera into --out "
                    "(the Blender half of the far-from-origin explanation; --library calls it)")
    ap.add_argument("--resolution", help="WxH for --render-at-camera (the batch's)")
    ap.add_argument("--scale", type=float, help="scale for --render-at-camera (the batch's)")
    if argv is None:  # a Blender executable passes the script's arguments after "--"
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    args = ap.parse_args(argv)
    import bpy  # noqa: PLC0415

    if args.render_at_camera:
        size = tuple(int(x) for x in args.resolution.split("x")) if args.resolution else None
        render_at_camera(args.render_at_camera, args.engines.split(","), args.modes.split(","), Path(args.out),
                         size, args.scale)
        return 0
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
                    r.pop("core_scene")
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
