"""The study of docs/phong-vs-blender.md: the course's Phong model fitted to Blender's own shading.

    .venv/bin/python scripts/phong_vs_blender.py [--engines cycles,eevee] [--radius-px 48] [--quick]

A grid of Principled BSDF materials (roughness 0.1 to 1.0, Specular IOR Level 0 / 0.5 / 1,
metallic 0 / 1, four base colours: 240 materials) on probe spheres (addon/phong_compare/
probes.py: one temporary scene, one sphere per material, an orthographic camera), rendered by
Blender itself in the isolating configuration (pipeline.render_native) under the four suns of a
fit (probes.FIT_LIGHTS) and, held out, one point light and one spot light. Per material and
specular model (the course's R.V and Blinn's N.H): the default mapping's and the fitted
parameters' CIEDE2000 against Blender (mean, p95, max over lit probe pixels, per light kind);
the fitted n against roughness with a closed form fitted to it, compared with Walter et al.
2007 and with Blender's OBJ/MTL and FBX importers; the near-silhouette ring and the diffuse
energy the specular layer takes, measured apart. Writes the document, its pictures under
docs/img/phong-vs-blender/ and materials.csv; every number comes from this run.

Needs the bpy module (the project's venv) and matplotlib.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import io
import math
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "phong-vs-blender.md"
IMG = ROOT / "docs" / "img" / "phong-vs-blender"
RESULTS = ROOT / "out" / "phong-vs-blender" / "results.pkl"  # the last run, for --replot

ROUGHNESS = tuple(round(0.1 * i, 1) for i in range(1, 11))
LEVELS = (0.0, 0.5, 1.0)
METALLIC = (0.0, 1.0)
COLOURS = {"grey": (0.8, 0.8, 0.8), "red": (0.8, 0.15, 0.1), "green": (0.2, 0.6, 0.15), "blue": (0.1, 0.2, 0.8)}
MODELS = ("phong", "blinn")
MODEL_LABEL = {"phong": "R·V", "blinn": "N·H"}
ENGINE_LABEL = {"cycles": "Cycles", "eevee": "EEVEE"}


def label(engine: str) -> str:
    return ENGINE_LABEL.get(str(engine).lower(), str(engine))
CLASSES = ("lambert", "dielectric 0.5", "dielectric 1", "metal")
RING, CENTRE = 0.3, 0.7  # N.V below: the near-silhouette ring; above: the centre
SPEC_SHARE_MIN = 0.02  # a fit's n counts for the closed form when its specular term carries this much
PICTURE_COLOUR = "red"
HEAT_SCALE = 10.0  # the heat maps' common top (ΔE2000)


def material_class(metal: float, level: float) -> str:
    if metal >= 0.5:
        return "metal"
    return "lambert" if level == 0.0 else f"dielectric {level:g}"


def grid_specs(quick: bool = False) -> list[dict]:
    """The materials, in probe-grid order: one row per (metallic, level, colour), roughness across."""
    colours = ("red",) if quick else tuple(COLOURS)
    return [{"metallic": m, "level": lv, "colour": c, "roughness": r, "class": material_class(m, lv)}
            for m in METALLIC for lv in LEVELS for c in colours for r in ROUGHNESS]


def spec_name(sp: dict) -> str:
    return f"{sp['class']} {sp['colour']} r{sp['roughness']:.1f}" + (f" L{sp['level']:g}" if sp["class"] == "metal" else "")


# ----------------------------------------------------------------------------- conventions
def walter_n(roughness, model):
    """Walter et al. 2007, section 5.2: Blinn-Phong exponent 2 / alpha^2 - 2 of a Beckmann lobe of
    width alpha, alpha = roughness^2 (Cycles); a quarter for R.V (the default mapping)."""
    r = np.maximum(np.asarray(roughness, dtype=np.float64), 1e-3)
    n = np.maximum(2.0 / r ** 4 - 2.0, 0.0)
    return n if model == "blinn" else n / 4.0


def obj_n(roughness, model=None):
    """Blender's OBJ/MTL importer: roughness = 1 - sqrt(Ns / 1000), i.e. Ns = 1000 (1 - r)^2."""
    return 1000.0 * (1.0 - np.asarray(roughness, dtype=np.float64)) ** 2


def fbx_n(roughness, model=None):
    """Blender's FBX importer: roughness = 1 - sqrt(shininess) / 10, i.e. shininess = 100 (1 - r)^2."""
    return 100.0 * (1.0 - np.asarray(roughness, dtype=np.float64)) ** 2


def closed_form_n(roughness, a: float, b: float):
    """The study's closed form n = a (r^-b - 1): Walter's shape (a = 2, b = 4 for N.H), n(1) = 0."""
    r = np.maximum(np.asarray(roughness, dtype=np.float64), 1e-3)
    return a * (r ** -b - 1.0)


def fit_closed_form(r, n, weight=None):
    """(a, b) of ``closed_form_n`` by weighted least squares in ln n: b by a search, a in closed
    form. ``weight``: each point's share (default equal)."""
    r, ln_n = np.asarray(r, dtype=np.float64), np.log(np.asarray(n, dtype=np.float64))
    w = np.ones_like(r) if weight is None else np.asarray(weight, dtype=np.float64)
    w = w / w.sum()

    def best_a(b):
        g = np.log(r ** -b - 1.0)
        ln_a = float(np.sum(w * (ln_n - g)))
        return ln_a, float(np.sum(w * (ln_n - g - ln_a) ** 2))

    bs = np.linspace(0.5, 8.0, 151)
    k = int(np.argmin([best_a(b)[1] for b in bs]))
    lo, hi = bs[max(k - 1, 0)], bs[min(k + 1, len(bs) - 1)]
    for _ in range(60):  # golden-section refinement
        m1, m2 = hi - 0.618 * (hi - lo), lo + 0.618 * (hi - lo)
        if best_a(m1)[1] <= best_a(m2)[1]:
            hi = m2
        else:
            lo = m1
    b = 0.5 * (lo + hi)
    return math.exp(best_a(b)[0]), b


# ----------------------------------------------------------------------------- lights
def held_out_lights(probe):
    """A point and a spot light over the grid (world units), both aimed so that every sphere is
    lit; strengths give a white Lambert surface facing the light radiance 0.8 at the grid centre."""
    from phong_compare import probes

    w, h = probe.width * probe.pixel_size, probe.height * probe.pixel_size
    height = 0.6 * max(w, h)
    point_at = np.array([0.25 * w, 0.2 * h, height])
    spot_at = np.array([-0.3 * w, -0.25 * h, 1.1 * height])
    corners = np.array([[sx * w / 2, sy * h / 2, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    axis = -spot_at / np.linalg.norm(spot_at)
    half = max(math.acos(float(np.dot(axis, (c - spot_at) / np.linalg.norm(c - spot_at)))) for c in corners)
    strength = [float(0.8 * np.dot(p, p) * 4.0 * math.pi ** 2) for p in (point_at, spot_at)]
    return (probes.ProbeLight("point", location=tuple(point_at), strength=strength[0]),
            probes.ProbeLight("spot", location=tuple(spot_at), target=(0.0, 0.0, 0.0), strength=strength[1],
                              spot_size=2.0 * half + math.radians(10.0)))


# ----------------------------------------------------------------------------- one engine
def _stats(de: np.ndarray) -> dict:
    if de.size == 0:
        return {"mean": float("nan"), "p95": float("nan"), "max": float("nan"), "samples": 0}
    return {"mean": float(de.mean()), "p95": float(np.percentile(de, 95.0)), "max": float(de.max()),
            "samples": int(de.size)}


def _luminance(rgb):
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def _spec_share(s, got, model):
    lit = s.n_dot_l > 0
    base = np.clip(s.base(model)[lit], 0.0, 1.0)
    spec = (s.specular_irradiance[lit] * np.asarray(got.specular)).sum(1) * base ** got.shininess
    diff = (s.irradiance[lit] * np.asarray(got.diffuse)).sum(1) * s.n_dot_l[lit]
    total = float(spec.sum() + diff.sum())
    return float(spec.sum()) / total if total > 0 else 0.0


CONVENTIONS = ("closed form", "Walter 2007", "OBJ/MTL", "FBX")
REFERENCE = "closed form (first engine)"


def convention_n(name: str, roughness: float, model: str, closed: dict, reference: dict | None = None) -> float:
    if name == "closed form":
        return float(closed_form_n(roughness, *closed[model]))
    if name == REFERENCE:
        return float(closed_form_n(roughness, *reference[model]))
    if name == "Walter 2007":
        return float(walter_n(roughness, model))
    return float(obj_n(roughness) if name == "OBJ/MTL" else fbx_n(roughness))


def closed_form_costs(s_half, fit_lights: int, row, closed, reference, color_space):
    """Mean and p95 ΔE2000 over ``s_half`` (every second sample of all six renders) with n from
    each convention, Kd and Ks fitted as the per-material fit is (on the suns' samples, by the
    same least squares); 'cost' is the mean's excess over the per-material fit's on the same
    samples."""
    from phong_compare import probes
    from phong_core import fit

    model, f = row["model"], row["fitted"]
    suns = s_half.subset(s_half.light < fit_lights)
    base = fit.error_stats(s_half, fit.predict(s_half, f["diffuse"], f["specular"], f["shininess"], model,
                                               f["emission"]), color_space)["mean"]
    out = {}
    for name in CONVENTIONS + ((REFERENCE,) if reference is not None else ()):
        n = max(convention_n(name, row["roughness"], model, closed, reference), 1e-3)
        kd, ks, _ = fit.fit_diffuse_specular(suns, model, n, **probes.fit_options(
            {"emission": f["emission"], "diffuse": row["default"]["diffuse"]}, row.get("ranges", "opengl")))
        st = fit.error_stats(s_half, fit.predict(s_half, kd, ks, n, model, f["emission"]), color_space)
        out[name] = {"n": n, "mean": st["mean"], "p95": st["p95"], "cost": st["mean"] - base}
    return out


ORACLE_MATERIALS = {(PICTURE_COLOUR, cls, r) for cls in ("dielectric 0.5", "dielectric 1", "metal") for r in (0.3, 0.5, 0.8)}


def oracle_p95(samples, row, color_space) -> dict:
    """The least p95 ΔE2000 any Phong parameters reach on ``samples`` (R.V; Nelder-Mead over Kd,
    Ks and ln n from the fit; scipy): how much of the gap is the objective and how much the model."""
    from scipy.optimize import minimize

    from phong_core import fit

    lit = samples.n_dot_l > 0
    f = row["fitted"]
    from phong_core import ciede2000

    def de(x):
        pred = fit.predict(samples, np.abs(x[:3]), np.abs(x[3:6]), math.exp(x[6]), row["model"], f["emission"])
        return ciede2000.delta_e2000_rgb(pred[lit], samples.observed[lit], color_space)

    x0 = np.r_[f["diffuse"], f["specular"], math.log(max(f["shininess"], 1e-3))]
    start = de(x0)
    res = minimize(lambda x: float(np.percentile(de(x), 95.0)), x0, method="Nelder-Mead",
                   options={"maxfev": 1000, "xatol": 1e-4, "fatol": 1e-4})
    best = de(res.x)
    return {"name": row["name"], "roughness": row["roughness"], "class": row["class"],
            "fit": {"mean": float(start.mean()), "p95": float(np.percentile(start, 95.0))},
            "least_p95": {"mean": float(best.mean()), "p95": float(np.percentile(best, 95.0)),
                          "n": float(math.exp(res.x[6]))}}


def run_engine(engine, specs, mats, args, log, oracle=None, reference=None):
    """Render the grid with ``engine``, fit every material, measure. Returns a dict of results.
    ``oracle``: a list to search the least reachable p95 of a few materials in (ORACLE_MATERIALS);
    ``reference``: another engine's closed form, whose cost here is measured too."""
    from phong_compare import extract, probes
    from phong_core import ciede2000, fit

    color_space = extract.working_space()
    timing = {}
    t0 = time.perf_counter()
    with probes.ProbeScene(mats, radius_px=args.radius_px, segments=args.segments, columns=len(ROUGHNESS)) as probe:
        point, spot = held_out_lights(probe)
        lights = [("sun", light) for light in probes.FIT_LIGHTS] + [("point", point), ("spot", spot)]
        parts = {"sun": [], "point": [], "spot": []}
        picture = None
        for index, (kind, light) in enumerate(lights):
            t = time.perf_counter()
            rgba = probe.render(light, engine)
            log(f"{engine}: {kind} light {index} rendered in {time.perf_counter() - t:.1f} s "
                f"({probe.width}x{probe.height})")
            parts[kind].append(probe.samples(rgba, light, index, engine))
            if kind == "point":
                picture = {"rgba": rgba, "covered": probe.covered(rgba, engine), "width": probe.width,
                           "height": probe.height, "cell": probe.cell_px}
        geometry = {"width": probe.width, "height": probe.height, "cell_px": probe.cell_px,
                    "segments": probe.segments, "radius_px": probe.radius_px}
    timing["render"] = time.perf_counter() - t0
    kinds = ("sun", "point", "spot")
    t0 = time.perf_counter()
    rows, kept, fit_seconds, fit_cpu, n_fit_samples = [], [], {m: [] for m in MODELS}, {m: [] for m in MODELS}, []
    pic_pred = {m: {} for m in ("default", "fitted")}
    ranges = getattr(args, "fit", "opengl")
    for k, (sp, mat) in enumerate(zip(specs, mats)):
        s_fit = fit.Samples.concatenate([p[k] for p in parts["sun"]])
        n_fit_samples.append(len(s_fit))
        s_all = fit.Samples.concatenate([s_fit] + [p[k] for kind in ("point", "spot") for p in parts[kind]])
        kind_of = np.where(s_all.light < len(probes.FIT_LIGHTS), 0, np.where(s_all.light == len(probes.FIT_LIGHTS), 1, 2))
        lit = s_all.n_dot_l > 0
        nv = s_all.n_dot_v
        for model in MODELS:
            default = probes.default_material(mat, model)
            t, c = time.perf_counter(), time.thread_time()
            got = fit.fit_phong(s_fit, model, **probes.fit_options(default, ranges))
            fit_seconds[model].append(time.perf_counter() - t)
            fit_cpu[model].append(time.thread_time() - c)
            preds = {"default": fit.predict(s_all, default["diffuse"], default["specular"], default["shininess"],
                                            model, default["emission"]),
                     "fitted": fit.predict(s_all, got.diffuse, got.specular, got.shininess, model, got.emission)}
            row = {**sp, "engine": engine, "model": model, "name": spec_name(sp), "ranges": ranges,
                   "fitted": {"diffuse": got.diffuse, "specular": got.specular, "shininess": got.shininess,
                              "emission": got.emission},
                   "default": {"diffuse": default["diffuse"], "specular": default["specular"],
                               "shininess": default["shininess"]},
                   "spec_share": _spec_share(s_fit, got, model)}
            for which, pred in preds.items():
                de = np.full(len(s_all), np.nan)
                de[lit] = ciede2000.delta_e2000_rgb(pred[lit], s_all.observed[lit], color_space)
                st = {"all": _stats(de[lit])}
                for i, kind in enumerate(kinds):
                    st[kind] = _stats(de[lit & (kind_of == i)])
                st["ring"] = _stats(de[lit & (nv < RING)])
                st["centre"] = _stats(de[lit & (nv > CENTRE)])
                st["inner"] = _stats(de[lit & (nv >= RING)])
                st["off_terminator"] = _stats(de[s_all.n_dot_l > probes.FIT_OPTIONS["terminator"]])
                row[which] = {**row[which], "error": st}
                if which == "fitted":
                    y_obs, y_fit = _luminance(s_all.observed), _luminance(pred)
                    ring, centre = lit & (nv < RING), lit & (nv > CENTRE)
                    row["brightness_ratio"] = {
                        "ring": float(y_obs[ring].sum() / max(y_fit[ring].sum(), 1e-12)),
                        "centre": float(y_obs[centre].sum() / max(y_fit[centre].sum(), 1e-12))}
                if sp["colour"] == PICTURE_COLOUR and model == "phong":
                    pic_pred[which][k] = pred[kind_of == 1]
            rows.append(row)
        kept.append(s_all.subset(slice(0, None, 2)))
        if sp["class"] == "lambert" or sp["level"] == 1.0 and sp["class"] != "metal":
            suns = s_all.light < len(probes.FIT_LIGHTS)  # the same N.L on every sphere: pixels align
            rows[-1]["_diffuse_samples"] = {"observed": s_all.observed[suns], "irradiance": s_all.irradiance[suns],
                                            "n_dot_v": nv[suns], "n_dot_l": s_all.n_dot_l[suns],
                                            "n_dot_h": s_all.n_dot_h[suns]}
        if oracle is not None and (sp["colour"], sp["class"], sp["roughness"]) in ORACLE_MATERIALS and sp["level"] in (0.5, 1.0):
            if not (sp["class"] == "metal" and sp["level"] != 0.5):
                oracle.append((k, sp, s_all.subset(slice(0, None, 3)), rows[-2]))
        if (k + 1) % 40 == 0:
            log(f"{engine}: {k + 1}/{len(specs)} materials fitted ({time.perf_counter() - t0:.0f} s)")
    if oracle is not None:
        t = time.perf_counter()
        result_oracle = [oracle_p95(s3, row, color_space) for _k, _sp, s3, row in oracle]
        log(f"{engine}: the least p95 of {len(oracle)} materials searched in {time.perf_counter() - t:.0f} s")
    else:
        result_oracle = []
    result = {"engine": engine, "rows": rows, "timing": timing, "geometry": geometry, "fit_seconds": fit_seconds,
              "oracle": result_oracle,
              "fit_cpu": fit_cpu, "fit_samples": int(np.median(n_fit_samples)),
              "lights": {"point": point, "spot": spot}, "color_space": color_space}
    closed = {}
    for model in MODELS:
        pts = [(r["roughness"], r["fitted"]["shininess"], r["spec_share"]) for r in rows
               if r["model"] == model and determined(r)]
        closed[model] = fit_closed_form(*zip(*pts))  # weighted by the specular share: where n matters
    for i, row in enumerate(rows):
        row["conventions"] = closed_form_costs(kept[i // len(MODELS)], len(probes.FIT_LIGHTS), row, closed,
                                               reference, color_space)
    kept.clear()
    result["closed_form"] = closed
    timing["fit"] = time.perf_counter() - t0
    result["picture"] = _picture_arrays(picture, specs, pic_pred)
    return result


def determined(row) -> bool:
    """Whether a fit's n means anything: a specular material whose fitted specular term carries
    at least SPEC_SHARE_MIN of the light, roughness 0.2 to 0.9 (0.1: the highlight spans about a
    pixel of the probe; 1.0: GGX at alpha 1 has no lobe to speak of)."""
    return (row["class"] != "lambert" and row["spec_share"] >= SPEC_SHARE_MIN and 0.15 < row["roughness"] < 0.95)


def _picture_arrays(picture, specs, pic_pred):
    """Crops of the point-light render, rows of PICTURE_COLOUR: Blender, default, fitted, ΔE."""
    if picture is None:
        return None
    from phong_core import ciede2000

    h, w, cell = picture["height"], picture["width"], picture["cell"]
    k_cov, flat = picture["covered"]
    native = np.asarray(picture["rgba"], dtype=np.float64)[..., :3].reshape(-1, 3)
    images = {"blender": native.reshape(h, w, 3)}
    for which in ("default", "fitted"):
        img = np.zeros((h * w, 3))
        for k, pred in pic_pred[which].items():
            img[flat[k_cov == k]] = pred
        images[which] = img.reshape(h, w, 3)
        heat = np.full(h * w, np.nan)
        sel = np.isin(k_cov, list(pic_pred[which]))
        heat[flat[sel]] = ciede2000.delta_e2000_rgb(img[flat[sel]], native[flat[sel]])
        images[f"heat_{which}"] = heat.reshape(h, w)
    wanted = [("lambert", 0.0), ("dielectric 0.5", 0.5), ("dielectric 1", 1.0), ("metal", 0.5)]
    rows = []
    for cls, level in wanted:
        for k, sp in enumerate(specs):
            if sp["class"] == cls and sp["level"] == level and sp["colour"] == PICTURE_COLOUR:
                rows.append(k // len(ROUGHNESS))
                break
    crops = {name: np.concatenate([img[r * cell:(r + 1) * cell] for r in rows], axis=0) for name, img in images.items()}
    crops["row_labels"] = [c for c, _ in wanted]
    return crops


# ----------------------------------------------------------------------------- pictures
def _half_size(img):
    h, w = img.shape[0] // 2 * 2, img.shape[1] // 2 * 2
    x = img[:h, :w]
    return 0.25 * (x[0::2, 0::2] + x[1::2, 0::2] + x[0::2, 1::2] + x[1::2, 1::2])


def write_pictures(result, out_dir: Path) -> list[str]:
    from phong_core.heatmap import heat_rgba
    from phong_core.imageio import write_png

    crops = result["picture"]
    if crops is None:
        return []
    names = []
    for name in ("blender", "default", "fitted"):
        path = out_dir / f"grid_{name}.png"
        write_png(path, _half_size(crops[name]), result["color_space"])
        names.append(path.name)
    for which in ("default", "fitted"):
        rgba, _ = heat_rgba(crops[f"heat_{which}"], vmax=HEAT_SCALE)
        path = out_dir / f"grid_heat_{which}.png"
        write_png(path, _half_size(rgba[..., :3]), "Linear Rec.709")
        names.append(path.name)
    return names


def _plt():
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def plot_shininess(results, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharex=True)
    r = np.linspace(0.1, 1.0, 200)
    markers = {"dielectric 0.5": "o", "dielectric 1": "s", "metal": "^"}
    colours = {"cycles": "tab:blue", "eevee": "tab:orange"}
    for ax, model in zip(axes, MODELS):
        for res in results.values():
            for cls, marker in markers.items():
                pts = [(row["roughness"], row["fitted"]["shininess"]) for row in res["rows"]
                       if row["model"] == model and row["class"] == cls and determined(row)]
                if pts:
                    x, y = zip(*pts)
                    ax.scatter(x, y, s=12, marker=marker, alpha=0.55, color=colours.get(res["engine"].lower(), "grey"),
                               label=f"{label(res['engine'])} {cls}")
        for res, style in zip(results.values(), ("k-", "k--")):
            a, b = res["closed_form"][model]
            ax.plot(r, closed_form_n(r, a, b), style, lw=2,
                    label=f"closed form, {label(res['engine'])}: {a:.3g} (r^-{b:.3g} - 1)")
        ax.plot(r, walter_n(r, model), "g--", label="Walter 2007 (default mapping)")
        ax.plot(r, obj_n(r), "m:", label="OBJ/MTL importer")
        ax.plot(r, fbx_n(r), "c-.", label="FBX importer")
        ax.set_yscale("log")
        ax.set_ylim(0.3, 3e4)
        ax.set_xlabel("Principled roughness")
        ax.set_ylabel(f"fitted n ({MODEL_LABEL[model]})")
        ax.set_title(f"{MODEL_LABEL[model]} ({model})")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_errors(results, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 4), sharey=True, squeeze=False)
    colours = {"lambert": "tab:grey", "dielectric 0.5": "tab:blue", "dielectric 1": "tab:green", "metal": "tab:red"}
    for ax, res in zip(axes[0], results.values()):
        for cls, col in colours.items():
            for which, style in (("default", "--"), ("fitted", "-")):
                y = [_median([row[which]["error"]["all"]["p95"] for row in res["rows"]
                              if row["model"] == "phong" and row["class"] == cls and row["roughness"] == r])
                     for r in ROUGHNESS]
                ax.plot(ROUGHNESS, np.maximum(y, 0.006), style, color=col, marker="o", ms=3,
                        label=f"{cls} ({which})" if res is list(results.values())[0] else None)
        ax.axhline(1.0, color="k", lw=0.8, alpha=0.5)
        ax.set_yscale("log")
        ax.set_ylim(0.005, 60)  # values below 0.006 drawn at 0.006
        ax.set_title(f"{label(res['engine'])}: median p95 ΔE2000 (R·V)")
        ax.set_xlabel("Principled roughness")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("p95 ΔE2000 over lit probe pixels")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_limits(results, diffuse, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    colours = {"dielectric 0.5": "tab:blue", "dielectric 1": "tab:green", "metal": "tab:red"}
    res = list(results.values())[0]
    for cls, col in colours.items():
        for region, style in (("ring", "-"), ("centre", "--")):
            y = [_median([row["fitted"]["error"][region]["p95"] for row in res["rows"]
                          if row["model"] == "phong" and row["class"] == cls and row["roughness"] == r])
                 for r in ROUGHNESS]
            axes[0].plot(ROUGHNESS, y, style, color=col, marker="o", ms=3, label=f"{cls}, {region}")
    axes[0].set_yscale("log")
    axes[0].set_title(f"{label(res['engine'])}, fitted R·V: p95 ΔE2000, N·V < {RING} vs > {CENTRE}")
    axes[0].set_xlabel("Principled roughness")
    axes[0].legend(fontsize=7)
    axes[0].grid(alpha=0.3)
    for r_key, prof in sorted(diffuse[res["engine"]]["profiles"].items()):
        axes[1].plot(prof["n_dot_v"], prof["ratio"], marker="o", ms=3, label=f"roughness {r_key}")
    axes[1].set_title("Specular IOR Level 1 / 0, diffuse-only pixels")
    axes[1].set_xlabel("N·V")
    axes[1].set_ylabel("radiance ratio (Phong: one constant)")
    axes[1].legend(fontsize=7)
    axes[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _median(x):
    x = [v for v in x if v == v]
    return float(np.median(x)) if x else float("nan")


# ----------------------------------------------------------------------------- the diffuse energy
def diffuse_energy(result) -> dict:
    """Specular IOR Level 1 against 0 (dielectrics, same colour and roughness): the fitted Kd
    ratio, and Blender's radiance ratio over pixels the specular lobe leaves alone (the level-1
    fit's specular term below 1 % of its diffuse term), by N.V."""
    rows = [r for r in result["rows"] if r["model"] == "blinn"]
    by_key = {(r["class"], r["colour"], r["roughness"]): r for r in rows}
    edges = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0001])
    kd_ratio, profiles = {}, {}
    for rough in ROUGHNESS:
        ratios, prof = [], []
        for colour in COLOURS:
            lo, hi = by_key.get(("lambert", colour, rough)), by_key.get(("dielectric 1", colour, rough))
            if lo is None or hi is None:
                continue
            ratios.append(_luminance(np.asarray(hi["fitted"]["diffuse"])) / _luminance(np.asarray(lo["fitted"]["diffuse"])))
            a, b = lo.get("_diffuse_samples"), hi.get("_diffuse_samples")
            if a is None or b is None or len(a["n_dot_l"]) != len(b["n_dot_l"]) or not np.allclose(a["n_dot_l"], b["n_dot_l"]):
                continue
            f = hi["fitted"]
            # pixels the level-1 fit's specular term leaves alone (below 1 % of its diffuse term)
            spec = _luminance(b["irradiance"] * np.asarray(f["specular"])) * np.clip(b["n_dot_h"], 0, 1) ** f["shininess"]
            diff = _luminance(b["irradiance"] * np.asarray(f["diffuse"])) * np.maximum(b["n_dot_l"], 0.0)
            y0, y1 = _luminance(a["observed"]), _luminance(b["observed"])
            sel = (b["n_dot_l"] > 0.05) & (y0 > 1e-4) & (spec < 0.01 * diff)
            prof.append((b["n_dot_v"][sel], (y1 / np.maximum(y0, 1e-12))[sel]))
        kd_ratio[rough] = _median(ratios)
        if prof and rough in (0.3, 0.5, 0.8):
            nv = np.concatenate([p[0] for p in prof])
            rt = np.concatenate([p[1] for p in prof])
            idx = np.digitize(nv, edges) - 1
            profiles[rough] = {"n_dot_v": [float(0.5 * (edges[i] + edges[i + 1])) for i in range(len(edges) - 1)
                                           if (idx == i).any()],
                               "ratio": [float(np.median(rt[idx == i])) for i in range(len(edges) - 1) if (idx == i).any()]}
    return {"kd_ratio": kd_ratio, "profiles": profiles}


# ----------------------------------------------------------------------------- targets
def targets(results, button) -> list[dict]:
    from phong_compare import probes

    out = []

    def add(what, figure, limit, ok, note=""):
        out.append({"what": what, "figure": figure, "limit": limit, "met": bool(ok), "note": note})

    for res in results.values():
        eng = label(res["engine"])
        for model in MODELS:
            rows = [r for r in res["rows"] if r["model"] == model and r["roughness"] >= 0.2]
            d = np.array([r["default"]["error"]["all"]["p95"] for r in rows])
            f = np.array([r["fitted"]["error"]["all"]["p95"] for r in rows])
            tie = np.abs(d - f) <= 0.01
            beats = f < d - 0.01
            add(f"{eng} {MODEL_LABEL[model]}: fitted beats the default mapping (p95), roughness >= 0.2",
                f"{100 * beats.mean():.1f} % strictly, {100 * (beats | tie).mean():.1f} % better or tied "
                f"(within 0.01; {int(tie.sum())} ties, the Lambert materials)", ">= 95 %",
                (beats | tie).mean() >= 0.95, "ties count: on a Lambert material both are exact")
            specular = np.array([r["class"] != "lambert" for r in rows])
            ratios = d / np.maximum(f, 1e-6)
            ratio = float(np.median(ratios[specular]))
            add(f"{eng} {MODEL_LABEL[model]}: median improvement (default p95 / fitted p95), roughness >= 0.2",
                f"{ratio:.2f}x over the {int(specular.sum())} specular materials (lambert excluded: nothing to "
                f"improve); {np.median(ratios):.2f}x over all {len(rows)}", ">= 2x", ratio >= 2.0)
            for lo, hi, limit in ((0.4, 1.01, 1.0), (0.2, 0.35, 2.0)):
                sel = [r for r in res["rows"] if r["model"] == model and lo <= r["roughness"] < hi]
                med_all = _median([r["fitted"]["error"]["all"]["p95"] for r in sel])
                med_inner = _median([r["fitted"]["error"]["inner"]["p95"] for r in sel])
                per_class = ", ".join(f"{c} {_median([r['fitted']['error']['all']['p95'] for r in sel if r['class'] == c]):.2f}"
                                      for c in CLASSES)
                band = "0.4-1.0" if lo == 0.4 else "0.2-0.3"
                add(f"{eng} {MODEL_LABEL[model]}: fitted median p95, roughness {band}",
                    f"{med_all:.2f} (all lit pixels; {per_class}); {med_inner:.2f} without the N·V < {RING} ring",
                    f"<= {limit:g}", med_all <= limit)
            sel = [r for r in res["rows"] if r["model"] == model and determined(r)]
            costs = [r["conventions"]["closed form"]["cost"] for r in sel]
            extra = ""
            if REFERENCE in sel[0]["conventions"]:
                ref = [r["conventions"][REFERENCE]["cost"] for r in sel]
                extra = f"; with the {label(list(results)[0])} closed form {np.mean(ref):.3f} mean"
            add(f"{eng} {MODEL_LABEL[model]}: its closed-form n costs (mean ΔE2000 over the per-material fits)",
                f"{np.mean(costs):.3f} mean, {np.max(costs):.3f} worst{extra}", "<= 0.3", np.mean(costs) <= 0.3)
        lam = [r for r in res["rows"] if r["class"] == "lambert" and r["model"] == "phong"]
        worst = max(r["default"]["error"]["all"]["max"] for r in lam)
        worst_p95 = max(r["default"]["error"]["all"]["p95"] for r in lam)
        worst_off = max(r["default"]["error"]["off_terminator"]["max"] for r in lam)
        add(f"{eng}: Lambert materials (level 0), default mapping against native, max ΔE2000 (probe)",
            f"{worst:.3f} max ({worst_off:.3f} with N·L > {probes.FIT_OPTIONS['terminator']:g}), {worst_p95:.3f} worst p95",
            "<= 0.04", worst <= 0.04, "the mapping is unchanged; docs/blender-mapping.md measures extracted scenes")
        for model in MODELS:
            secs = np.array(res["fit_seconds"][model]) * 1e3
            cpu = np.array(res["fit_cpu"][model]) * 1e3
            add(f"{eng} {MODEL_LABEL[model]}: fit time per material (probe renders done, {res['fit_samples']} samples)",
                f"{np.median(cpu):.1f} ms CPU median ({np.max(cpu):.1f} max); wall {np.median(secs):.1f} ms median",
                "<= 20 ms", np.median(cpu) <= 20.0, "CPU time of the fitting thread: other jobs shared the 2 cores")
    for eng, secs in button.items():
        add(f"Fit Phong to Blender, one material, {label(eng)} (probe renders included, no cache)",
            f"{secs['first']:.2f} s first, {secs['again']:.2f} s for a second material", "<= 2 s",
            secs["again"] <= 2.0, "first: Blender's kernels or shaders load")
    return out


def button_timing(engines, log) -> dict:
    """The Fit button's work for one fresh material (probes.fit_materials, no cache), twice."""
    import bpy

    from phong_compare import probes

    out = {}
    for engine in engines:
        secs = []
        for k in range(2):
            mat = bpy.data.materials.new(f"Button {engine} {k}")
            if mat.node_tree is None:
                mat.use_nodes = True
            mat.node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.45 + 0.1 * k
            t = time.perf_counter()
            probes.fit_materials([mat], engine, ("phong",), cache_dir=False)
            secs.append(time.perf_counter() - t)
            bpy.data.materials.remove(mat)
        out[engine] = {"first": secs[0], "again": secs[1]}
        log(f"button {engine}: {secs[0]:.2f} s, {secs[1]:.2f} s")
    return out


# ----------------------------------------------------------------------------- the document
def _fmt(x, digits=2):
    return "-" if x != x else f"{x:.{digits}f}"


def write_csv(results, path: Path) -> None:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["engine", "model", "class", "colour", "roughness", "specular_level", "metallic",
                "default_mean", "default_p95", "default_max", "fitted_mean", "fitted_p95", "fitted_max",
                "fitted_p95_sun", "fitted_p95_point", "fitted_p95_spot", "fitted_p95_ring", "fitted_p95_centre",
                "Kd_r", "Kd_g", "Kd_b", "Ks_r", "Ks_g", "Ks_b", "n", "Ke_r", "Ke_g", "Ke_b", "default_n",
                "spec_share", "closed_form_mean", "walter_mean", "obj_mean", "fbx_mean", "reference_closed_form_mean"])
    for res in results.values():
        for r in res["rows"]:
            d, f = r["default"]["error"], r["fitted"]["error"]
            c = r["conventions"]
            w.writerow([res["engine"], r["model"], r["class"], r["colour"], r["roughness"], r["level"], r["metallic"],
                        *(f"{d['all'][k]:.4f}" for k in ("mean", "p95", "max")),
                        *(f"{f['all'][k]:.4f}" for k in ("mean", "p95", "max")),
                        *(f"{f[k]['p95']:.4f}" for k in ("sun", "point", "spot", "ring", "centre")),
                        *(f"{v:.5f}" for v in r["fitted"]["diffuse"]), *(f"{v:.5f}" for v in r["fitted"]["specular"]),
                        f"{r['fitted']['shininess']:.4g}", *(f"{v:.5f}" for v in r["fitted"]["emission"]),
                        f"{r['default']['shininess']:.4g}", f"{r['spec_share']:.4f}",
                        *(f"{c[k]['mean']:.4f}" for k in CONVENTIONS),
                        f"{c[REFERENCE]['mean']:.4f}" if REFERENCE in c else ""])
    from phong_core.files import write_text
    write_text(path, buf.getvalue())


def _class_table(res, model, key="all") -> list[str]:
    lines = ["| class | " + " | ".join(f"{r:.1f}" for r in ROUGHNESS) + " |",
             "|---|" + "---:|" * len(ROUGHNESS)]
    for cls in CLASSES:
        cells = []
        for rough in ROUGHNESS:
            sel = [r for r in res["rows"] if r["model"] == model and r["class"] == cls and r["roughness"] == rough]
            if not sel:
                cells.append("")
                continue
            cells.append(f"{_median([r['default']['error'][key]['p95'] for r in sel]):.2f} → "
                         f"**{_median([r['fitted']['error'][key]['p95'] for r in sel]):.2f}**")
        lines.append(f"| {cls} | " + " | ".join(cells) + " |")
    return lines


def write_doc(results, diffuse, tgts, button, pictures, meta, path: Path) -> None:
    first = list(results.values())[0]
    g = first["geometry"]
    L = []
    add = L.append
    add("# Phong against Blender's own shading: fitted Phong parameters")
    add("")
    add("<!-- generated by scripts/phong_vs_blender.py (phong_tools/studies/fit_study.py): edit the script, not this page -->")
    add("")
    add(f"Measured by `python scripts/phong_vs_blender.py` on {meta['machine']}, {meta['blender']}, "
        f"{meta['date']}; the whole study took {meta['seconds'] / 60:.1f} min of wall time and "
        f"{meta['cpu_seconds'] / 60:.1f} min of CPU time on a machine other jobs shared (load average "
        f"{meta['load'][0]:.1f} at the start, {meta['load'][1]:.1f} at the end) "
        f"({', '.join(f'{label(e)}: renders {r['timing']['render']:.0f} s, fits and measures {r['timing']['fit']:.0f} s' for e, r in results.items())}).")
    add("")
    add("How close can the course's Phong model (Kd, Ks, n per material, Ke) get to what Blender renders with its "
        "own Principled BSDF, and what does the default mapping ([blender-mapping.md](blender-mapping.md)) cost "
        "against the best Phong parameters? For each material, Kd, Ks (per channel) and n are fitted to Blender's "
        "render of a probe sphere (`phong_core.fit`, `addon/phong_compare/probes.py`, the add-on's **Fit Phong to "
        "Blender** button); this page measures the fits over a grid of materials.")
    add("")
    add("## Set-up")
    add("")
    n_mat = len(first["rows"]) // len(MODELS)
    add(f"- **Materials**: {n_mat} Principled BSDF materials: roughness {ROUGHNESS[0]} to {ROUGHNESS[-1]} in steps of "
        f"0.1, Specular IOR Level 0 / 0.5 / 1, metallic 0 / 1, base colours "
        + ", ".join(f"{k} {v}" for k, v in COLOURS.items() if any(r['colour'] == k for r in first['rows']))
        + f"; other inputs at Blender's defaults ({meta['principled']}). "
        "Classes below: *lambert* (metallic 0, level 0), *dielectric 0.5*, *dielectric 1* (metallic 0), "
        "*metal* (metallic 1, the three levels together: Specular IOR Level changes a metal little: the largest "
        f"difference between a metal's three levels in fitted p95 is {_metal_level_spread(first):.3f}).")
    add(f"- **Probe**: one smooth UV sphere ({g['segments']} x {g['segments'] // 2}) per material, radius "
        f"{g['radius_px']} px, in a {g['width']} x {g['height']} image; an orthographic camera along -Z (V = +Z "
        "everywhere); each pixel's normal is the barycentric blend of the mesh's own corner normals at the pixel "
        "centre's ray, as Blender shades it. Blender renders the file's materials natively in the isolating "
        "configuration (`pipeline.render_native`: direct light only, no shadows, radius 0, no world).")
    sun_angles = ", ".join(f"{math.degrees(math.acos(max(-1.0, min(1.0, l.direction[2])))):.0f}°" for l in meta["fit_lights"])
    add(f"- **Lights**: the fit uses four suns at {sun_angles} from the view direction (irradiance 0.8π W/m², "
        "each its own render); held out, a point light and a spot light (hard edge) above the grid, each "
        "lighting every sphere from a different direction. Light factors in the core's units (Id = E/π for a "
        "sun, P/(4π²d²) for point and spot lights), so fitted Kd and Ks go straight into a core scene.")
    add(f"- **Error**: CIEDE2000 between the Phong prediction and Blender's pixel, over every lit probe pixel "
        f"(N·L > 0) of all six renders, per material: mean, p95, max. *Ring*: pixels with N·V < {RING} "
        f"(near the silhouette), *centre*: N·V > {CENTRE}.")
    ranges = meta.get("fit_ranges", "opengl")
    bounds = ("within OpenGL's ranges (Kd, Ks, Ke in [0, 1], n in [0.25, 128])" if ranges == "opengl"
              else "free (non-negative, n up to 1e5)")
    add("- **Fit**: per model (the course's R·V and Blinn's N·H), n searched in log n, Kd and Ks by bounded "
        f"least squares, {bounds}, with residuals weighted by the slope of the L* function (CIE 15:2004) and "
        "refined once at the fit (so the sum of squared lightness-function differences is minimized); Ke is the "
        "material's own emission and Kd is regularised toward the default mapping's (weight "
        f"{meta.get('prior_weight', 0.02):g} of the diffuse term's own sum of squares), as the add-on and the "
        "batch fit (phong_core.fit, \"Constraints\").")
    add("")
    add("## Targets")
    add("")
    add("| target | measured | limit | met |")
    add("|---|---|---|:-:|")
    for t in tgts:
        note = f" ({t['note']})" if t["note"] else ""
        add(f"| {t['what']} | {t['figure']}{note} | {t['limit']} | {'yes' if t['met'] else '**no**'} |")
    add("")
    add("## Default mapping against the fit")
    add("")
    add("Median over the colours (and, for metals, the three identical levels) of each material's p95 ΔE2000, "
        "default mapping → **fitted**, all lit pixels of the six renders:")
    for res in results.values():
        for model in MODELS:
            add("")
            add(f"**{label(res['engine'])}, {MODEL_LABEL[model]}** (roughness across):")
            add("")
            L.extend(_class_table(res, model))
    add("")
    add("![median p95 against roughness](img/phong-vs-blender/errors.png)")
    add("")
    add("Per light kind, fitted R·V, median p95 ΔE2000 over the materials with roughness ≥ 0.4 (the suns are the "
        "fit's own data, point and spot are held out):")
    add("")
    add("| engine | class | suns | point | spot |")
    add("|---|---|---:|---:|---:|")
    for res in results.values():
        for cls in CLASSES:
            sel = [r for r in res["rows"] if r["model"] == "phong" and r["class"] == cls and r["roughness"] >= 0.4]
            add(f"| {label(res['engine'])} | {cls} | "
                + " | ".join(_fmt(_median([r["fitted"]["error"][k]["p95"] for r in sel])) for k in ("sun", "point", "spot"))
                + " |")
    add("")
    if first.get("oracle"):
        add(f"Is it the objective or the model? For a few {PICTURE_COLOUR} materials, the least p95 that any Kd, Ks, n "
            f"reach ({label(first['engine'])}, R·V, every third lit pixel; Nelder-Mead on the p95 itself, from the fit):")
        add("")
        add("| material | fit: mean / p95 | least p95: mean / p95 | its n |")
        add("|---|---|---|---:|")
        for o in first["oracle"]:
            add(f"| {o['name']} | {o['fit']['mean']:.2f} / {o['fit']['p95']:.2f} | {o['least_p95']['mean']:.2f} / "
                f"**{o['least_p95']['p95']:.2f}** | {o['least_p95']['n']:.4g} |")
        add("")
        add("Minimizing the p95 itself lowers it little and raises the mean: what is left is the model's.")
        add("")
    add("### Pictures")
    add("")
    add(f"{label(first['engine'])}, the held-out point light, {PICTURE_COLOUR} base colour; rows: lambert, "
        "dielectric 0.5, dielectric 1, metal; roughness 0.1 to 1.0 across (half size, 'Standard' view). Heat maps: "
        f"ΔE2000 from 0 to {HEAT_SCALE:g} (inferno), R·V.")
    add("")
    labels = {"grid_blender.png": "Blender (native)", "grid_default.png": "Phong, default mapping",
              "grid_fitted.png": "Phong, fitted", "grid_heat_default.png": "ΔE2000, default mapping",
              "grid_heat_fitted.png": "ΔE2000, fitted"}
    for name in pictures:
        add(f"**{labels.get(name, name)}**")
        add("")
        add(f"![{labels.get(name, name)}](img/phong-vs-blender/{name})")
        add("")
    add("## Fitted n against roughness")
    add("")
    add(f"Each point is one material's fitted n (materials whose fitted specular term carries at least "
        f"{100 * SPEC_SHARE_MIN:g} % of the light, roughness 0.2 to 0.9: at 0.1 the highlight covers about a "
        "probe pixel, at 1.0 GGX has no lobe and the fit puts the specular into Kd). The closed form "
        "n = a (r^-b - 1), Walter's shape (a = 2, b = 4 for N·H), is fitted in log n to each engine's points, "
        "each weighted by its specular share (the fraction of the light its specular term carries: where n "
        "matters); "
        f"the {label(list(results)[0])} one is also measured on the other engine.")
    add("")
    add("![fitted n against roughness](img/phong-vs-blender/shininess.png)")
    add("")
    add("Median fitted n per roughness (over the materials with a determined n) and the conventions:")
    add("")
    for m in MODELS:
        add(f"**{MODEL_LABEL[m]}**")
        add("")
        add("| roughness | " + " | ".join(f"{label(res['engine'])} fitted | {label(res['engine'])} closed form"
                                          for res in results.values())
            + f" | Walter 2007{' / 4' if m == 'phong' else ''} | OBJ/MTL Ns | FBX shininess |")
        add("|---:|" + "---:|" * (2 * len(results) + 3))
        for rough in ROUGHNESS:
            cells = []
            for res in results.values():
                cells.append(_fmt(_median([r["fitted"]["shininess"] for r in res["rows"] if r["model"] == m
                                           and r["roughness"] == rough and determined(r)]), 1))
                cells.append(f"{closed_form_n(rough, *res['closed_form'][m]):.1f}")
            add(f"| {rough:.1f} | " + " | ".join(cells)
                + f" | {walter_n(rough, m):.1f} | {obj_n(rough):.1f} | {fbx_n(rough):.1f} |")
        add("")
    for res in results.values():
        for m in MODELS:
            a, b = res["closed_form"][m]
            add(f"- closed form, {label(res['engine'])}, {MODEL_LABEL[m]}: **n = {a:.4g} (r^-{b:.4g} - 1)**")
    add("- Walter et al. 2007 (*Microfacet Models for Refraction through Rough Surfaces*, EGSR, section 5.2): "
        "the Phong exponent of a Beckmann lobe of width α is 2/α² − 2; with Cycles' α = roughness² this is the "
        "default mapping's N·H exponent (a quarter of it for R·V).")
    add("- Blender's OBJ/MTL importer: roughness = 1 − sqrt(Ns/1000) with Ns clamped to [0, 1000], i.e. "
        "Ns = 1000 (1 − r)² (the C++ importer, `source/blender/io/wavefront_obj/importer/obj_import_mtl.cc`, "
        "`set_bsdf_socket_values`; the same formula in the Python add-on `io_scene_obj/import_obj.py` since its "
        "fix of T94516, blender-addons commit f26299ba, January 2022, whose exporter writes Ns = 1000 (1 − r)²).")
    add("- Blender's FBX importer: roughness = 1 − sqrt(shininess)/10, i.e. shininess = 100 (1 − r)² "
        "(`io_scene_fbx/import_fbx.py`, `blen_read_material`, since blender-addons commit b3257c11 of October 2018; "
        "the exporter `export_fbx_bin.py`, `fbx_data_material_elements`, writes "
        "shininess = (10 (1 − r))²). Both importers call the conversion empirical; neither says which specular "
        "base (R·V or N·H) the exponent is for, so it is compared with both.")
    add("")
    add("What each n convention costs: the mean over the materials with a determined n of the mean ΔE2000 with "
        "that n (Kd and Ks fitted to the suns by the same least squares, measured over all six renders, every "
        "second pixel) minus the per-material fit's on the same pixels:")
    add("")
    names = CONVENTIONS + (REFERENCE,)
    add("| engine | model | " + " | ".join(c.replace("first engine", f"{label(first['engine'])}") for c in names) + " |")
    add("|---|---|" + "---:|" * len(names))
    for res in results.values():
        for m in MODELS:
            sel = [r for r in res["rows"] if r["model"] == m and determined(r)]
            add(f"| {label(res['engine'])} | {MODEL_LABEL[m]} | "
                + " | ".join(f"{np.mean([r['conventions'][c]['cost'] for r in sel]):.3f}" if c in sel[0]["conventions"]
                             else "-" for c in names) + " |")
    add("")
    add("## Where Phong cannot follow")
    add("")
    add(f"**Fresnel at grazing angles.** Toward grazing angles Fresnel reflectance rises to 1: a microfacet "
        f"specular grows toward grazing view (with the 1/(4 N·V) of the microfacet model too), and a dielectric's "
        f"diffuse base, which gets what the specular layer does not reflect, loses light there; the course's "
        f"Kd·N·L + Ks·(R·V)ⁿ has no dependence on the viewing angle besides R·V. The fit's error, and Blender's "
        f"luminance over the fit's (above 1: Blender brighter), in the ring N·V < {RING} against the centre "
        f"N·V > {CENTRE}, median over materials (R·V):")
    add("")
    add("| engine | class | roughness | p95 ring | p95 centre | Blender / fit, ring | Blender / fit, centre |")
    add("|---|---|---|---:|---:|---:|---:|")
    for res in results.values():
        for cls in CLASSES[1:]:
            for band, (lo, hi) in (("0.2-0.3", (0.2, 0.35)), ("0.4-0.6", (0.35, 0.65)), ("0.7-1.0", (0.65, 1.01))):
                sel = [r for r in res["rows"] if r["model"] == "phong" and r["class"] == cls and lo <= r["roughness"] < hi]
                add(f"| {label(res['engine'])} | {cls} | {band} | "
                    f"{_fmt(_median([r['fitted']['error']['ring']['p95'] for r in sel]))} | "
                    f"{_fmt(_median([r['fitted']['error']['centre']['p95'] for r in sel]))} | "
                    f"{_fmt(_median([r['brightness_ratio']['ring'] for r in sel]), 3)} | "
                    f"{_fmt(_median([r['brightness_ratio']['centre'] for r in sel]), 3)} |")
    add("")
    add(f"The ring holds {_fmt(100 * _ring_share(first), 1)} % of the lit probe pixels. Without it (N·V ≥ {RING}), "
        "the fitted median p95 over materials with roughness ≥ 0.4 is "
        + "; ".join(f"{label(res['engine'])} {MODEL_LABEL[m]} {_median([r['fitted']['error']['inner']['p95'] for r in res['rows'] if r['model'] == m and r['roughness'] >= 0.4]):.2f}"
                    for res in results.values() for m in MODELS) + ".")
    add("")
    add("**The energy the specular layer takes from the diffuse.** Blender's Principled BSDF scales its diffuse base "
        "by what the dielectric specular layer does not reflect, which depends on the angles; Phong's Kd is one "
        "constant. Specular IOR Level 1 against 0 (same colour and roughness; blinn fits):")
    add("")
    add("| roughness | " + " | ".join(f"{r:.1f}" for r in ROUGHNESS) + " |")
    add("|---|" + "---:|" * len(ROUGHNESS))
    for res in results.values():
        kd = diffuse[res["engine"]]["kd_ratio"]
        add(f"| {label(res['engine'])}: fitted Kd, level 1 / level 0 | " + " | ".join(_fmt(kd.get(r, float('nan')), 3) for r in ROUGHNESS) + " |")
    add("")
    add("Blender's radiance ratio level 1 / level 0 over pixels outside the highlight (the level-1 fit's specular "
        "term below 1 % of its diffuse term, N·L > 0.05), median by N·V (Phong predicts one constant, the Kd ratio):")
    add("")
    for res in results.values():
        for rough, prof in sorted(diffuse[res["engine"]]["profiles"].items()):
            add(f"- {label(res['engine'])}, roughness {rough}: "
                + ", ".join(f"N·V {x:.1f}: {y:.3f}" for x, y in zip(prof["n_dot_v"], prof["ratio"])))
    add("")
    add("![ring against centre, and the diffuse ratio](img/phong-vs-blender/limits.png)")
    add("")
    add("## Every material")
    add("")
    add("All numbers per material, engine and model: [materials.csv](img/phong-vs-blender/materials.csv). The "
        "course's R·V model:")
    for res in results.values():
        add("")
        add(f"<details><summary>{label(res['engine'])}, R·V: {len(res['rows']) // len(MODELS)} materials</summary>")
        add("")
        add("| material | default mean / p95 / max | fitted mean / p95 / max | Kd | Ks | n |")
        add("|---|---|---|---|---|---:|")
        for r in res["rows"]:
            if r["model"] != "phong":
                continue
            d, f = r["default"]["error"]["all"], r["fitted"]["error"]["all"]
            add(f"| {r['name']} | {d['mean']:.2f} / {d['p95']:.2f} / {d['max']:.2f} | {f['mean']:.2f} / {f['p95']:.2f} / "
                f"{f['max']:.2f} | {', '.join(f'{v:.3f}' for v in r['fitted']['diffuse'])} | "
                f"{', '.join(f'{v:.3f}' for v in r['fitted']['specular'])} | {r['fitted']['shininess']:.4g} |")
        add("")
        add("</details>")
    add("")
    add("## Rerun")
    add("")
    add("    .venv/bin/python scripts/phong_vs_blender.py            # this page, its pictures and materials.csv")
    add("    .venv/bin/python scripts/phong_vs_blender.py --quick    # one base colour, for a quick look")
    add("    .venv/bin/python scripts/phong_vs_blender.py --replot   # the page again from the last run's results")
    add("")
    from phong_core.files import write_text
    write_text(path, "\n".join(L) + "\n")


def _metal_level_spread(res) -> float:
    groups = {}
    for r in res["rows"]:
        if r["class"] == "metal" and r["model"] == "phong":
            groups.setdefault((r["colour"], r["roughness"]), []).append(r["fitted"]["error"]["all"]["p95"])
    return max((max(v) - min(v) for v in groups.values()), default=float("nan"))


def _ring_share(res) -> float:
    rows = [r for r in res["rows"] if r["model"] == "phong"]
    ring = sum(r["fitted"]["error"]["ring"]["samples"] for r in rows)
    total = sum(r["fitted"]["error"]["all"]["samples"] for r in rows)
    return ring / max(total, 1)


# ----------------------------------------------------------------------------- main
def make_materials(specs):
    import bpy

    mats = []
    for k, sp in enumerate(specs):
        mat = bpy.data.materials.new(f"Grid {k:03d}")
        if mat.node_tree is None:
            mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = (*COLOURS[sp["colour"]], 1.0)
        bsdf.inputs["Roughness"].default_value = sp["roughness"]
        bsdf.inputs["Specular IOR Level"].default_value = sp["level"]
        bsdf.inputs["Metallic"].default_value = sp["metallic"]
        mats.append(mat)
    return mats


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engines", default="cycles,eevee", help="comma-separated: cycles, eevee (the first is the reference)")
    ap.add_argument("--radius-px", type=int, default=48, help="probe sphere radius in pixels")
    ap.add_argument("--segments", type=int, default=96, help="probe sphere meridians (rings: half)")
    ap.add_argument("--quick", action="store_true", help="one base colour (60 materials)")
    ap.add_argument("--fit", choices=("opengl", "free"), default="opengl",
                    help="the fit's ranges: opengl (default, as the add-on and the batch) or free")
    ap.add_argument("--doc", type=Path, default=DOC, help="the Markdown page to write")
    ap.add_argument("--img", type=Path, default=IMG, help="the folder of its pictures and materials.csv")
    ap.add_argument("--replot", action="store_true",
                    help=f"write the page and pictures again from the last run ({RESULTS.relative_to(ROOT)})")
    args = ap.parse_args(argv)
    t_start, cpu_start = time.perf_counter(), time.process_time()
    load_start = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")

    def log(msg):
        print(f"[{time.perf_counter() - t_start:6.1f} s] {msg}", flush=True)

    if args.replot:
        import pickle

        with open(RESULTS, "rb") as fh:
            saved = pickle.load(fh)
        write_outputs(saved["results"], saved["diffuse"], saved["button"], saved["meta"], args, log)
        return 0

    import bpy

    from phong_compare import probes
    from phong_tools.bench.speed import machine

    bpy.ops.wm.read_factory_settings(use_empty=True)
    engines = [e.strip().upper() for e in args.engines.split(",") if e.strip()]
    specs = grid_specs(args.quick)
    mats = make_materials(specs)
    results, reference = {}, None
    for engine in engines:
        res = run_engine(engine, specs, mats, args, log, oracle=[] if not results else None, reference=reference)
        reference = reference or res["closed_form"]
        results[engine.lower()] = res
        for r in res["rows"]:
            r["engine"] = engine.lower()
        res["engine"] = engine.lower()
    button = button_timing(engines, log)
    diffuse = {e: diffuse_energy(r) for e, r in results.items()}
    for res in results.values():
        for row in res["rows"]:
            row.pop("_diffuse_samples", None)
    bsdf = mats[0].node_tree.nodes["Principled BSDF"]
    meta = {"machine": machine(), "blender": f"bpy {bpy.app.version_string}",
            "date": datetime.date.today().isoformat(), "seconds": time.perf_counter() - t_start,
            "cpu_seconds": time.process_time() - cpu_start,
            "load": (load_start, os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")),
            "fit_lights": probes.FIT_LIGHTS, "fit_ranges": args.fit, "prior_weight": probes.fit.PRIOR_WEIGHT,
            "principled": f"IOR {bsdf.inputs['IOR'].default_value:g}, Specular Tint white, distribution "
                          f"{bsdf.distribution}, coat, sheen, subsurface and transmission 0"}
    import pickle

    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    with open(RESULTS, "wb") as fh:  # for --replot (the page's text without the renders)
        pickle.dump({"results": results, "diffuse": diffuse, "button": button, "meta": meta}, fh)
    write_outputs(results, diffuse, button, meta, args, log)
    return 0


def write_outputs(results, diffuse, button, meta, args, log) -> None:
    """The page, its pictures, plots and materials.csv from a run's results."""
    args.img.mkdir(parents=True, exist_ok=True)
    pictures = write_pictures(list(results.values())[0], args.img)
    plot_shininess(results, args.img / "shininess.png")
    plot_errors(results, args.img / "errors.png")
    plot_limits(results, diffuse, args.img / "limits.png")
    write_csv(results, args.img / "materials.csv")
    tgts = targets(results, button)
    tgts.append({"what": "the whole study (both engines, 6 renders each, every fit and measure)",
                 "figure": f"{meta['seconds'] / 60:.1f} min wall ({meta['cpu_seconds'] / 60:.1f} min CPU)",
                 "limit": "<= 15 min", "met": meta["seconds"] <= 900,
                 "note": f"load average {meta['load'][0]:.1f} at the start: other jobs shared the 2 cores"})
    write_doc(results, diffuse, tgts, button, pictures, meta, args.doc)
    log(f"wrote {args.doc} and {args.img}")
    for t in tgts:
        print(f"  {'MET ' if t['met'] else 'NOT '} {t['what']}: {t['figure']} (limit {t['limit']})")
