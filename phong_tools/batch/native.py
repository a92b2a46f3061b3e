"""The batch's comparison against Blender's own shading (``--against native``).

The worker (phong_compare.pipeline.run_task) renders the file's own materials and lights,
untouched, in each engine (``<engine>-native/blender.npz``; again with another seed,
``blender-seed1.npz``, except in EEVEE's isolating configuration, which has no seed), extracts
the default mapping (``native/scene.json``) and fits Phong parameters to each material
(``<engine>-native/fits.json``). Here the core renders that scene in
each shading mode twice, with the default mapping and with the fitted parameters, and each is
compared with Blender's image in CIEDE2000, ΔE HyAB and FLIP (the differences are large:
CIEDE2000 is meant for small ones). Per engine the noise floor (the two seeds against each
other, pixels away from edges) says how much of a difference Blender's own noise could explain;
with both engines, EEVEE's native image against Cycles' shows the engines' own gap.

A fit is kept only where it renders the scene closer: per run (engine x shading) the fitted
core render is compared with Blender's image as the default mapping's is, and the fit stands
only if its scene ΔE2000 mean is below the default mapping's. When some materials' own
pixels got closer and others did not, the scene with only the former fitted is tried as well,
and the better of the two is the fit's. Otherwise the default mapping stays and the run says
so: ``fit`` = {"status": "kept" | "rejected" | "error", "note": "fit rejected: scene ΔE2000
mean X vs Y (default mapping)", "default_mean", "fitted_mean", "materials": the materials whose
fit is used}. Degenerate fits (probes.fit_samples) never enter.

Run entries (report.json): ``against: "native"``, ``native_config`` ("isolated" or "as-is"),
the default mapping's statistics at the top level (``delta_e2000``, ``delta_e_hyab``, ``flip``,
...), the fit's under ``fitted`` (the better candidate, kept or not) with every material's
fitted parameters under ``fitted.materials`` (Ka, Kd, Ks, n, Ke, the model, the ranges, "used"),
the verdict under ``fit``, and ``noise_floor``.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import features as features_mod
from .comparing import fan_out, same_surface, save_heat

METRICS = ("hyab", "flip")
FLOOR_LIMIT = 0.01  # the isolating configuration's noise floor must stay below this (max ΔE2000)


def edge_pixels(ids: np.ndarray | None, alpha: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels next to an edge, where a 3 x 3 neighbourhood holds another object,
    or both covered and uncovered pixels (an object's outline), as Blender's surface ids say
    (or the coverage alone without them)."""
    covered = alpha >= 0.5
    keys = covered.astype(np.int64) if ids is None else np.where(covered, ids[..., 0].astype(np.int64) + 1, 0)
    pad = np.pad(keys, 1, mode="edge")
    h, w = keys.shape
    edge = np.zeros_like(covered)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            edge |= pad[dy:dy + h, dx:dx + w] != keys
    return edge


SAME_IMAGE = ("EEVEE has no seed: its isolating configuration renders the same image every time, "
              "so its noise floor is 0 and the second render is not made")


def noise_floor(a: np.ndarray, b: np.ndarray | None, ids, color_space: str) -> dict:
    """ΔE2000 between two renders that differ only in their seed, over pixels covered in both and
    away from edges: the largest difference Blender's own sampling noise makes. ``b`` None: the
    engine renders one image for these settings (EEVEE's isolating configuration), floor 0 by
    construction, said in ``basis``."""
    from phong_core.compare import pixel_differences  # noqa: PLC0415

    keep = (a[..., 3] >= 0.999) & ~edge_pixels(ids, a[..., 3])
    if b is None:
        return {"max": 0.0, "mean": 0.0, "pixels": int(keep.sum()), "basis": SAME_IMAGE}
    keep &= b[..., 3] >= 0.999
    if not keep.any():
        return {"max": 0.0, "mean": 0.0, "pixels": 0}
    de = pixel_differences(a[keep][:, :3], b[keep][:, :3], color_space)[0]  # CIEDE2000, compiled where it loads
    return {"max": float(de.max()), "mean": float(de.mean()), "pixels": int(keep.sum())}


def usable_fits(fits: dict) -> dict:
    """The fits that may enter a scene: not degenerate (probes.fit_samples)."""
    return {k: f for k, f in fits.items() if isinstance(f, dict) and not f.get("degenerate")}


def fit_verdict(default_mean: float, fitted_mean: float | None, materials=(), error: str | None = None) -> dict:
    """The run's verdict on its fit: kept only when its scene ΔE2000 mean is below the default
    mapping's (a tie keeps the default)."""
    if fitted_mean is None:
        return {"status": "error", "note": f"no fit: {error or 'no fitted parameters'}", "default_mean": default_mean,
                "fitted_mean": None, "materials": []}
    kept = fitted_mean < default_mean
    word = "kept" if kept else "rejected"
    return {"status": word, "note": f"fit {word}: scene ΔE2000 mean {fitted_mean:.4g} vs {default_mean:.4g} "
                                    f"(default mapping)", "default_mean": default_mean, "fitted_mean": fitted_mean,
            "materials": sorted(materials) if kept else []}


def fitted_scene(scene, fits: dict, only=None):
    """``scene`` with each material's fitted Phong parameters (materials without a fit, or not
    in ``only`` when it is given, keep the default mapping)."""
    from phong_core.scene import Material  # noqa: PLC0415

    mats = []
    for m in scene.materials:
        f = fits.get(m.name)
        if f is None or (only is not None and m.name not in only):
            mats.append(m)
            continue
        mats.append(Material(name=m.name, ambient=tuple(f["ambient"]), diffuse=tuple(f["diffuse"]),
                             specular=tuple(f["specular"]), emission=tuple(f["emission"]),
                             shininess=float(f["shininess"])))
    return replace(scene, materials=tuple(mats))


def per_material(heat: np.ndarray, material: np.ndarray, names) -> dict:
    """ΔE statistics per material: ``heat`` (H, W) with NaN where not compared, ``material``
    (H, W) the core material index each pixel shows (-1 where none)."""
    out = {}
    for k, name in enumerate(names):
        v = heat[(material == k) & np.isfinite(heat)]
        if v.size:
            out[name] = {"mean": float(v.mean()), "p95": float(np.percentile(v, 95)), "max": float(v.max()),
                         "pixels": int(v.size)}
    return out


def _material_ids(renderer, result) -> np.ndarray:
    face = result.face
    mat = renderer.geometry.material_index
    return np.where(face >= 0, mat[np.maximum(face, 0)], -1)


def _load(path: Path):
    with np.load(path) as f:
        return f["rgba"]


def _stats_of(cmp) -> dict:
    s = cmp.summary()
    keys = ("delta_e2000", "above_jnd", "delta_e_itp", "delta_e_hyab", "flip", "coverage_mismatch",
            "coverage_mismatch_pixels", "visibility_mismatch", "visibility_mismatch_pixels", "delta_e2000_all",
            "above_jnd_all", "pixels_compared", "max_abs_linear")
    return {k: s[k] for k in keys if k in s}


def _heat_maps(compare, cmp, run_dir: Path, suffix: str = "") -> dict:
    scales = {f"heat{suffix}": compare.write_heatmap(run_dir / f"heat{suffix}.png", cmp.heat, marks=cmp.visibility)}
    scales[f"heat_hyab{suffix}"] = compare.write_heatmap(run_dir / f"heat_hyab{suffix}.png", cmp.heat_hyab,
                                                         title="ΔE HyAB", marks=cmp.visibility)
    scales[f"heat_flip{suffix}"] = compare.write_heatmap(run_dir / f"heat_flip{suffix}.png", cmp.heat_flip, vmax=1.0,
                                                         title="FLIP", marks=cmp.visibility)
    return scales


def compare_runs(tmp: Path, worker: dict, scene_name: str, shadings, limits=None,
                 backend: str = "numpy", pool=None) -> tuple[list[dict], dict | None]:
    """The native runs of one scene (engine x shading) and the engines' gap (None with one engine).
    ``pool``: the batch's comparison pool, where the runs' comparisons run side by side
    (comparing.fan_out: every engine and shading of the file, so a file compared while the other
    slots are idle, often the batch's last and largest, uses them even with one engine); None:
    one after the other. The values are those of one-after-the-other comparisons."""
    import threading  # noqa: PLC0415

    from phong_core import compare, load_scene  # noqa: PLC0415
    from phong_core.imageio import write_png  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    info = worker["native"]
    shadows = bool(info.get("shadows"))  # Blender's native renders kept hard shadows: the core casts them too
    from phong_core import texture as texture_mod  # noqa: PLC0415

    scene = load_scene(tmp / "native" / "scene.json", limits)
    cs, bg = scene.color_space, scene.background
    # the file's own materials sample their images in the engine's shaders: EEVEE decodes sRGB
    # texels before filtering (texture.for_engine), so a scene with such a filtered image gets
    # a core render per engine; otherwise both engines share one
    scenes = {"cycles": scene}
    if texture_mod.gpu_decoded(scene):
        scenes["eevee"] = texture_mod.for_engine(scene, "eevee")

    def variant(engine):
        return engine if engine in scenes else "cycles"

    core_default: dict = {}
    ok = {variant(engine) for engine, e in info["engines"].items() if e.get("ok")}
    for v in sorted(ok):  # the core's renders first, shared by the engines that sample alike
        default = Renderer(scenes[v], backend)
        for shading in shadings:
            res = default.render(shading=shading, backend=backend, shadows=shadows)
            core_default[(v, shading)] = (res.rgba, res.seconds, res.surface, _material_ids(default, res))
    names = [m.name for m in scene.materials]

    def prepare(item):
        """What an engine's runs share: Blender's native image, the noise floor, the fits, the
        fitted scenes' renderers (one per set of fitted materials, each used under its lock: a
        Renderer keeps the last view's visibility stage for the next mode)."""
        engine, e = item
        run_dir = tmp / f"{engine}-native"
        base = {"engine": engine, "against": "native", "native_config": info["config"]}
        if shadows:
            base["native_shadows"] = True
        if not e.get("ok"):
            return {"base": base, "error": e.get("error")}
        blender = _load(run_dir / "blender.npz")
        ids_path = tmp / f"{engine}-surface.npz"
        ids = np.load(ids_path)["ids"] if ids_path.exists() else None
        seed1 = run_dir / "blender-seed1.npz"
        floor = noise_floor(blender, _load(seed1) if seed1.exists() else None, ids, cs)
        fits, usable, fit_error = {}, {}, e.get("fit_error")
        if (run_dir / "fits.json").exists():
            fits = json.loads((run_dir / "fits.json").read_text())
            usable = usable_fits(fits)
            if not usable and fit_error is None:
                fit_error = "every material's fit is degenerate: " + "; ".join(
                    f"{k}: {f['degenerate']}" for k, f in fits.items() if isinstance(f, dict) and f.get("degenerate"))
        elif fit_error is None:
            fit_error = "no fitted parameters"
        shown = blender[..., :3] + (1.0 - blender[..., 3:4]) * np.asarray(bg, dtype=np.float32)
        write_png(run_dir / "blender.png", shown, cs)
        return {"base": base, "error": None, "engine": engine, "e": e, "run_dir": run_dir, "blender": blender,
                "floor": floor, "fits": fits, "usable": usable, "fit_error": fit_error,
                "renderers": {}, "lock": threading.Lock()}

    def one_run(item):
        """The entry of one native run (engine x shading)."""
        ctx, shading = item
        engine, e, run_dir, blender, floor = ctx["engine"], ctx["e"], ctx["run_dir"], ctx["blender"], ctx["floor"]
        fits, usable, fit_error = ctx["fits"], ctx["usable"], ctx["fit_error"]
        entry = {**ctx["base"], "shading": shading, "status": "ok", "error": None,
                 "blender_seconds": e.get("blender_seconds"), "passes": e.get("passes"), "noise_floor": floor}
        core, core_s, surface, material = core_default[(variant(engine), shading)]
        same = same_surface(tmp, worker, engine, surface)
        out_dir = run_dir / shading
        out_dir.mkdir(exist_ok=True)
        t_compare = time.perf_counter()
        cmp = compare.compare(core, blender, cs, same_surface=same, metrics=METRICS, background=bg)
        write_png(out_dir / "core.png", core, cs)
        scales = _heat_maps(compare, cmp, out_dir)
        save_heat(out_dir / "heat.npz", cmp)
        entry.update(core_seconds=core_s, heat_scale=scales["heat"], **_stats_of(cmp))
        entry["per_material"] = per_material(np.where(cmp.visibility, np.nan, cmp.heat), material, names)
        images = {"core": f"scenes/{scene_name}/{engine}-native/{shading}/core.png",
                  "blender": f"scenes/{scene_name}/{engine}-native/blender.png",
                  **{k: f"scenes/{scene_name}/{engine}-native/{shading}/{k}.png" for k in scales}}
        default_mean = float(entry["delta_e2000"]["mean"])
        if usable:
            def try_fit(only):
                key = frozenset(only)
                with ctx["lock"]:  # the engine's fitted renderers, shared by its shadings
                    if key not in ctx["renderers"]:
                        ctx["renderers"][key] = (Renderer(fitted_scene(scenes[variant(engine)], usable, key), backend), threading.Lock())
                    renderer, lock = ctx["renderers"][key]
                with lock:
                    res = renderer.render(shading=shading, backend=backend, shadows=shadows)
                c = compare.compare(res.rgba, blender, cs, same_surface=same, metrics=METRICS, background=bg)
                return key, res, c

            best = try_fit(usable)
            fitted_seconds = best[1].seconds
            pm_default = entry["per_material"]
            pm_fitted = per_material(np.where(best[2].visibility, np.nan, best[2].heat), material, names)
            better = {k for k in usable if k in pm_fitted and k in pm_default
                      and pm_fitted[k]["mean"] < pm_default[k]["mean"]}
            if better and better != set(usable):  # some materials' fits help, others do not
                other = try_fit(better)
                fitted_seconds += other[1].seconds
                if other[2].summary()["delta_e2000"]["mean"] < best[2].summary()["delta_e2000"]["mean"]:
                    best = other
            key, fitted, cmp_f = best
            write_png(out_dir / "core_fitted.png", fitted.rgba, cs)
            scales_f = _heat_maps(compare, cmp_f, out_dir, "_fitted")
            save_heat(out_dir / "heat_fitted.npz", cmp_f)
            entry["fit"] = fit_verdict(default_mean, float(cmp_f.summary()["delta_e2000"]["mean"]), key)
            shown = {k: {**f, "used": k in key and entry["fit"]["status"] == "kept"} for k, f in fits.items()}
            entry["fitted"] = {**_stats_of(cmp_f), "materials": shown, "core_seconds": fitted_seconds,
                               "fitted_materials": sorted(key),
                               "per_material": per_material(np.where(cmp_f.visibility, np.nan, cmp_f.heat),
                                                            material, names)}
            images["core_fitted"] = f"scenes/{scene_name}/{engine}-native/{shading}/core_fitted.png"
            images.update({k: f"scenes/{scene_name}/{engine}-native/{shading}/{k}.png" for k in scales_f})
        else:
            entry["fitted"] = None
            entry["fit_error"] = fit_error
            entry["fit"] = fit_verdict(default_mean, None, error=fit_error)
        if floor["max"] > FLOOR_LIMIT and info["config"] == "isolated":
            entry["floor_note"] = (f"the noise floor (max ΔE2000 {floor['max']:.3g} between two seeds) is above "
                                   f"{FLOOR_LIMIT}: Blender's own noise explains differences up to it")
        entry["images"] = images
        entry["features"] = features_mod.run_features(tmp, worker, engine, info["config"])
        reason = features_mod.not_comparable(entry["features"], blender, core, len(scene.lights), info["config"],
                                              pixels_compared=entry.get("pixels_compared"))
        if reason:
            entry["not_comparable"] = reason
        fitted_core = (entry.get("fitted") or {}).get("core_seconds", 0.0)
        entry["compare_seconds"] = time.perf_counter() - t_compare - fitted_core
        return entry

    def engine_gap(natives):
        """EEVEE's native image against Cycles'."""
        cmp = compare.compare(natives["cycles"], natives["eevee"], cs, metrics=METRICS, background=bg)
        gap_dir = tmp / "native-engine-gap"
        gap_dir.mkdir(exist_ok=True)
        scales = _heat_maps(compare, cmp, gap_dir)
        return {"reference": "cycles", "test": "eevee", **_stats_of(cmp), "heat_scale": scales["heat"],
                "images": {k: f"scenes/{scene_name}/native-engine-gap/{k}.png" for k in scales}}

    # the engines' shared parts, then every (engine, shading) run and the engines' gap, side by
    # side where the batch gives a pool; the runs in the order engine by engine, shading by shading
    contexts = fan_out(pool, prepare, list(info["engines"].items()))
    natives = {c["engine"]: c["blender"] for c in contexts if c["error"] is None}
    items = [(one_run, (c, s)) for c in contexts if c["error"] is None for s in shadings]
    if len(natives) == 2:
        items.append((engine_gap, natives))
    done = fan_out(pool, lambda item: item[0](item[1]), items)
    gap = done.pop() if len(natives) == 2 else None
    done = iter(done)
    runs = []
    for ctx in contexts:
        if ctx["error"] is not None:
            runs += [{**ctx["base"], "shading": s, "status": "error", "error": ctx["error"]} for s in shadings]
        else:
            runs += [next(done) for _ in shadings]
    return runs, gap
