"""What each approximation costs: the ladder's rungs and its statistics (numpy; no Blender).

A ladder is a chain of images of one scene, from Blender's render of the file as saved down to
the course's model in its crudest form, each rung removing one approximation from the previous:

    RUNGS (in order; ``side`` says who renders it)
    as_saved        blender  the file as saved (Cycles' samples capped)
    no_camera       blender  no depth of field, no motion blur
    point_sampled   blender  every sample through the pixel centre (no pixel filter: the core's
                             one point per pixel, no antialiasing)
    direct_only     blender  direct light only (no indirect light)
    no_shadows      blender  no shadows
    point_lights    blender  point lights (point and spot radius 0, sun angle 0; area lights
                             stay Blender's area lights here, see area_grid)
    no_world        blender  no world light (the course's ambient term stands for it)
    isolated        blender  the isolating configuration with the file's own materials
    area_grid       blender  the isolating configuration with each area light replaced by the
                             core's grid of point lights (the same grid, one-sided cosine
                             emitters of an equal share of the power: Blender area lights of
                             negligible size), so Blender's soft area light -> the course's point
                             lights is a step of its own; skipped without area lights
    core_fitted     core     Phong with parameters fitted to each material, per pixel
    core_phong      core     Phong with the default mapping, per pixel
    core_gouraud    core     Gouraud (the default mapping)
    core_flat       core     flat (the default mapping)

``SIDE_RUNGS`` are rungs that compare with one rung of the chain without being in it: today
``core_shadows`` (the core's Phong with hard shadows, ``RenderSettings(shadows=True)``, against
Blender's ``direct_only``, which still has its shadows): the batch renders it and reports its
ΔE2000 against that rung; a core without the setting lists it as skipped with the reason.

Statistics (``chain_stats``): for each rung, ΔE2000 (mean, p95, max) and ΔE HyAB (mean, p95, max)
against the previous rung and against the file as saved, the noise floor (the same rung rendered
with two seeds: ΔE2000 mean, p95, max between them; 0 for the core, which is deterministic), and
the step's share of the gap:

    d_k     = mean ΔE2000 of rung k against the file as saved (d_0 = 0)
    share_k = (d_k - d_(k-1)) / d_N         (N the last rung rendered)

so the shares sum to 1 exactly (a telescoping sum); a step that brings the image back toward
the file as saved has a negative share. ΔE is not additive: each approximation removed *alone*
from the file as saved (``alone_k`` = mean ΔE2000 of that image against the file as saved,
``alone_share_k`` = alone_k / d_N) shows how much the order matters. A step is ``within_noise``
when its mean ΔE2000 against the previous rung is at most ``NOISE_MARGIN`` times the larger of
the two rungs' noise-floor means (two noisy renders of one configuration differ by about the
floor; the margin covers the scatter of a mean over a few thousand pixels). A skipped rung (one
that changes nothing for the file) repeats the previous rung's image: its step is 0.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

NOISE_MARGIN = 1.25


@dataclass(frozen=True)
class Rung:
    key: str
    label: str  # what the rung's image is
    removes: str  # the approximation this step removes ("" for the first rung)
    side: str  # "blender" | "core"
    shading: str | None = None  # core rungs: the core's shading mode
    fitted: bool = False  # core rungs: the fitted Phong parameters
    core_settings: tuple = ()  # core rungs: extra RenderSettings (name, value) pairs
    against: str | None = None  # side rungs: the chain rung they are compared with
    short: str = ""  # the step's name in charts


RUNGS = (
    Rung("as_saved", "the file as saved", "", "blender"),
    Rung("no_camera", "no camera effects", "depth of field, motion blur", "blender", short="camera effects"),
    Rung("point_sampled", "one sample position per pixel", "antialiasing (the pixel filter)", "blender",
         short="antialiasing"),
    Rung("direct_only", "direct light only", "indirect light", "blender", short="indirect light"),
    Rung("no_shadows", "no shadows", "shadows", "blender", short="shadows"),
    Rung("point_lights", "point lights (area lights kept)", "soft lights (point and spot radius, sun angle; "
         "area lights stay until area_grid)", "blender", short="soft lights"),
    Rung("no_world", "no world light", "world light", "blender", short="world light"),
    Rung("isolated", "the isolating configuration", "the rest of the isolating configuration "
         "(emission lighting others, volumes, sampling noise)", "blender", short="emission, volumes, noise"),
    Rung("area_grid", "area lights as the core's grid of point lights",
         "Blender's soft area light (-> the core's grid of point lights)", "blender", short="area light -> grid"),
    Rung("core_fitted", "Phong, fitted parameters (core)", "the BRDF (Blender's materials -> fitted Phong)", "core",
         shading="phong", fitted=True, short="BRDF -> fitted Phong"),
    Rung("core_phong", "Phong, default mapping (core)", "the fit (fitted -> default mapping)", "core",
         shading="phong", short="fit -> default mapping"),
    Rung("core_gouraud", "Gouraud (core)", "per-pixel lighting (Phong -> Gouraud)", "core", shading="gouraud", short="per pixel -> Gouraud"),
    Rung("core_flat", "flat (core)", "interpolation (Gouraud -> flat)", "core", shading="flat", short="Gouraud -> flat"),
)
SIDE_RUNGS = (
    Rung("core_shadows", "Phong with shadows (core)", "", "core", shading="phong",
         core_settings=(("shadows", True),), against="direct_only"),
)
KEYS = tuple(r.key for r in RUNGS)
BY_KEY = {r.key: r for r in (*RUNGS, *SIDE_RUNGS)}


def core_supports(rung: Rung) -> str | None:
    """Why the core cannot render ``rung`` (a RenderSettings field it lacks), or None."""
    from .render import RenderSettings  # noqa: PLC0415

    have = {f.name for f in fields(RenderSettings)}
    missing = [name for name, _ in rung.core_settings if name not in have]
    return f"the core has no {', '.join(missing)} yet (RenderSettings)" if missing else None


def _metrics(a: np.ndarray, b: np.ndarray, color_space: str, same) -> dict:
    from .compare import compare  # noqa: PLC0415

    c = compare(a, b, color_space, same_surface=same, metrics=("hyab",))
    pick = ("mean", "p95", "max")
    return {"delta_e2000": {k: c.delta_e2000[k] for k in pick}, "delta_e_hyab": {k: c.delta_e_hyab[k] for k in pick},
            "pixels": c.pixels_compared}


def noise(a: np.ndarray, b: np.ndarray | None, color_space: str) -> dict:
    """ΔE2000 (mean, p95, max) between two seeds of one rung; zeros for a deterministic one (None)."""
    if b is None:
        return {"mean": 0.0, "p95": 0.0, "max": 0.0, "deterministic": True}
    return {**_metrics(a, b, color_space, None)["delta_e2000"], "deterministic": False}


def shares(d: list[float]) -> list[float | None]:
    """share_k = (d_k - d_(k-1)) / d_N from the means against the file as saved (d_0 = 0)."""
    if not d:
        return []
    total = d[-1]
    if not total:
        return [None] * len(d)
    return [0.0] + [(d[k] - d[k - 1]) / total for k in range(1, len(d))]


def chain_stats(rungs: list[dict], color_space: str) -> dict:
    """The ladder's statistics. ``rungs``: in order, each {"key", "image": (H, W, 4) or None when
    skipped, "seed1": image or None (deterministic), "alone": image or None, "same": (H, W) bool
    or None (pixels showing the same surface as the Blender rungs: core rungs), "reason"}.

    Returns {"rungs": [per rung: key, label, removes, status, reason, vs_previous, vs_as_saved,
    noise_floor, within_noise, share, alone, alone_share], "total": d_N, "share_sum"}."""
    if not rungs or rungs[0].get("image") is None:
        raise ValueError("a ladder needs its first rung, the file as saved")
    base = rungs[0]["image"]
    out, d = [], []
    prev, prev_floor, prev_same = None, None, None
    for r in rungs:
        spec = BY_KEY[r["key"]]
        entry = {"key": spec.key, "label": spec.label, "removes": spec.removes, "short": spec.short, "side": spec.side,
                 "status": "skipped" if r.get("image") is None else "rendered", "reason": r.get("reason")}
        if r.get("image") is None:
            entry.update(vs_previous=None, vs_as_saved=None, noise_floor=prev_floor, within_noise=True, alone=None)
            d.append(d[-1] if d else 0.0)
            out.append(entry)
            continue
        img, same = r["image"], r.get("same")
        floor = noise(img, r.get("seed1"), color_space)
        entry["noise_floor"] = floor
        mask_base = same  # core rungs against Blender's: only pixels showing the same surface
        entry["vs_as_saved"] = _metrics(img, base, color_space, mask_base)
        if prev is None:
            entry["vs_previous"] = None
            entry["within_noise"] = None
        else:
            mask_prev = same if (same is not None and prev_same is None) else None
            entry["vs_previous"] = _metrics(img, prev, color_space, mask_prev)
            limit = NOISE_MARGIN * max(floor["mean"], prev_floor["mean"] if prev_floor else 0.0)
            entry["within_noise"] = bool(entry["vs_previous"]["delta_e2000"]["mean"] <= limit)
        entry["alone"] = _metrics(r["alone"], base, color_space, None) if r.get("alone") is not None else None
        d.append(entry["vs_as_saved"]["delta_e2000"]["mean"] if prev is not None else 0.0)
        prev, prev_floor, prev_same = img, floor, same
        out.append(entry)
    sh = shares(d)
    total = d[-1]
    for entry, s, dk in zip(out, sh, d):
        entry["share"] = s
        entry["d"] = dk
        a = entry.get("alone")
        entry["alone_share"] = (a["delta_e2000"]["mean"] / total) if (a and total) else None
    return {"rungs": out, "total": total, "share_sum": float(sum(s for s in sh if s is not None)) if total else None,
            "share_definition": "share_k = (d_k - d_(k-1)) / d_N, d_k the mean ΔE2000 of rung k against the file as "
                                "saved"}


def costliest(stats: dict) -> dict | None:
    """The step with the largest share (ties: the first), or None without a gap."""
    steps = [r for r in stats["rungs"][1:] if r.get("share") is not None and r["status"] == "rendered"]
    return max(steps, key=lambda r: r["share"]) if steps else None
