"""The batch's ladder (``--ladder``): what each approximation costs, per file and engine.

The worker (phong_compare.pipeline.run_task, ladder.py there) renders Blender's rungs into
``<engine>-ladder/`` (two seeds each, and each approximation removed alone from the file as
saved), skipping those that change nothing for the file; the isolating rung is the native run's
render. Here the core renders its rungs (phong_core.ladder.RUNGS: fitted Phong, the default
mapping per pixel, Gouraud, flat) from the native scene (``native/scene.json``) and the fits
(``<engine>-native/fits.json``), and phong_core.ladder.chain_stats gives each rung's ΔE2000 and
HyAB against the previous rung and the file as saved, its noise floor and its share of the gap.

Scene entry ``ladder`` (report.json): {engine: {"status", "error", "rungs": [...], "side": [...],
"total", "share_sum", "share_definition", "samples", "blender_seconds", "core_seconds",
"native_seconds", "images": {key: png}}}; the area_grid rung's entry also has "grid": per area light
{"light", "points", "note"} (the grid that stood in for it); a rung Blender rendered otherwise than its
rule (the isolating rung of a file with area lights, at the ladder's samples) has "render_note".
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .comparing import same_surface
from .native import fitted_scene, usable_fits


def _load(path: Path):
    with np.load(path) as f:
        return f["rgba"]


def _fit_for(native_runs, engine: str, fits: dict):
    """(materials to fit, None) as the native Phong run's verdict kept them, or (None, why not)."""
    if not fits:
        return None, "no fitted parameters (no material could be fitted, or the fit failed)"
    run = next((r for r in native_runs or [] if r.get("engine") == engine and r.get("shading") == "phong"
                and r.get("status") == "ok"), None)
    if run is None:
        return set(fits), None  # no native Phong run to judge it: every usable fit
    verdict = run.get("fit") or {}
    if verdict.get("status") != "kept":
        return None, verdict.get("note") or "the fit was not kept"
    return set(verdict.get("materials") or ()), None


def compare_ladder(tmp: Path, worker: dict, scene_name: str, limits=None, backend: str = "numpy",
                   native_runs=None) -> dict:
    """The ladder of each engine (see the module's docstring). ``native_runs``: this scene's native
    runs (native.compare_runs): the fitted rung uses the fit as the Phong run's verdict kept it,
    and is skipped with the verdict's note where the fit was rejected."""
    import json  # noqa: PLC0415

    from phong_core import ladder as core_ladder  # noqa: PLC0415
    from phong_core import load_scene  # noqa: PLC0415
    from phong_core.imageio import write_png  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    info = worker["ladder"]
    scene = load_scene(tmp / "native" / "scene.json", limits)
    cs, bg = scene.color_space, np.asarray(scene.background, dtype=np.float32)
    default = Renderer(scene, backend)
    core_cache: dict = {}
    out: dict = {}
    for engine, e in info["engines"].items():
        if not e.get("ok"):
            out[engine] = {"status": "error", "error": e.get("error")}
            continue
        t0 = time.perf_counter()
        run_dir = tmp / f"{engine}-ladder"
        rungs, images = [], {}

        def show(key, rgba):
            write_png(run_dir / f"{key}.png", rgba[..., :3] + (1.0 - rgba[..., 3:4]) * bg, cs)
            images[key] = f"scenes/{scene_name}/{engine}-ladder/{key}.png"

        for r in e["rungs"]:
            files = r.get("files") or {}
            item = {"key": r["key"], "reason": r.get("reason"), "image": None}
            if r["status"] == "rendered":
                item["image"] = _load(tmp / files["seed0"])
                item["seed1"] = _load(tmp / files["seed1"]) if "seed1" in files else None
                item["alone"] = _load(tmp / files["alone"]) if "alone" in files else None
                show(r["key"], item["image"])
            rungs.append(item)
        fits = {}
        fits_path = tmp / f"{engine}-native" / "fits.json"
        if fits_path.exists():
            fits = usable_fits(json.loads(fits_path.read_text()))
        core_s = 0.0
        chosen, why_not = _fit_for(native_runs, engine, fits)
        for spec in core_ladder.RUNGS:
            if spec.side != "core":
                continue
            item = {"key": spec.key, "image": None, "reason": None}
            if spec.fitted and chosen is None:
                item["reason"] = why_not
                rungs.append(item)
                continue
            key = (spec.shading, spec.fitted, engine if spec.fitted else None)
            if key not in core_cache:
                renderer = Renderer(fitted_scene(scene, fits, chosen), backend) if spec.fitted else default
                res = renderer.render(shading=spec.shading, backend=backend)
                core_cache[key] = (res.rgba, res.surface, res.seconds)
            rgba, surface, seconds = core_cache[key]
            core_s += seconds
            item["image"] = rgba
            item["same"] = same_surface(tmp, worker, engine, surface)
            show(spec.key, rgba)
            rungs.append(item)
        stats = core_ladder.chain_stats(rungs, cs)
        side = []
        for spec in core_ladder.SIDE_RUNGS:  # beside the chain: the core with shadows against a rung that has them
            entry = {"key": spec.key, "label": spec.label, "against": spec.against}
            why = core_ladder.core_supports(spec)
            target = next((r for r in rungs if r["key"] == spec.against), None)
            if why is None and (target is None or target["image"] is None):
                why = f"Blender's rung '{spec.against}' was not rendered" + (
                    f" ({target['reason']})" if target is not None and target.get("reason") else "")
            if why:
                side.append({**entry, "status": "skipped", "reason": why})
                continue
            res = default.render(shading=spec.shading, backend=backend, **dict(spec.core_settings))
            core_s += res.seconds
            show(spec.key, res.rgba)
            got = core_ladder._metrics(target["image"], res.rgba, cs, same_surface(tmp, worker, engine, res.surface))
            side.append({**entry, "status": "ok", "reason": None, "vs_against": got, "image": images[spec.key]})
        native_e = (worker.get("native") or {}).get("engines", {}).get(engine, {})
        blender_s = sum(r.get("seconds", 0.0) for r in e["rungs"])
        out[engine] = {"status": "ok", "error": None, **stats, "side": side, "samples": e.get("samples"),
                       "blender_seconds": blender_s, "core_seconds": core_s,
                       "native_seconds": native_e.get("blender_seconds", 0.0) + native_e.get("floor_seconds", 0.0),
                       "compare_seconds": time.perf_counter() - t0 - core_s, "images": images}
        grids = {r["key"]: r["grid"] for r in e["rungs"] if r.get("grid")}
        notes = {r["key"]: r["note"] for r in e["rungs"] if r.get("note")}
        for entry in out[engine]["rungs"]:
            entry["image"] = images.get(entry["key"])
            if entry["key"] in grids:  # area_grid: each area light's grid, as the extraction names it
                entry["grid"] = grids[entry["key"]]
            if entry["key"] in notes:  # how Blender rendered it, where it differs from the rule
                entry["render_note"] = notes[entry["key"]]
    return out
