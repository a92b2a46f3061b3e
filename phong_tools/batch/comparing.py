"""The compare helpers the batch's two kinds of run share (jobs.py against the Phong node setup,
native.py against Blender's own shading): which pixels show the same surface in both images,
the heat map a check counts pixels in, the float32 label of scenes far from the origin, and how
a file's comparisons share the batch's pool (``fan_out``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# A scene is "far from the origin" when the spacing of float32 at its largest world coordinate
# exceeds this fraction of a pixel at its nearest geometry: Blender's float32 world-space hit
# points then move by more than Cycles' sample offset (2^-11 px), which the emulation reproduces.
FAR_SPACING_PX = 2.0 ** -11


def fan_out(pool, fn, items) -> list:
    """[fn(item) for item in items] in the items' order, through ``pool`` (the batch's comparison
    pool, a thread pool as wide as --jobs; None: one after the other): the comparisons' compiled
    loops, numpy and OpenImageIO release the GIL, so a file's runs compare side by side."""
    items = list(items)
    if pool is None or len(items) < 2:
        return [fn(x) for x in items]
    return list(pool.map(fn, items))


def far_from_origin(scene) -> dict:
    """How far float32 world coordinates are from exact for ``scene`` (a core scene; numpy only).
    For every vertex in view depth (between the clip distances): the spacing of float32 at its
    world coordinates or the camera's, whichever are larger, in pixels at its depth; the largest
    of these (``spacing_px``, with the largest world coordinate and its spacing), and ``far`` when
    it exceeds ``FAR_SPACING_PX``. The core works relative to the camera and does not see it;
    Blender's renderers do."""
    from phong_core.camera import view_plane  # noqa: PLC0415 - the core loads on use

    cam, r = scene.camera, scene.render
    eye = np.asarray(cam.eye, dtype=np.float64)
    rot = np.asarray(cam.world_from_camera, dtype=np.float64)[:3, :3]
    plane = view_plane(cam, r.width, r.height, r.pixel_aspect_x, r.pixel_aspect_y)
    unit_pixel = (plane.right - plane.left) / r.width  # at depth 1, or absolute (orthographic)
    largest, worst = float(np.abs(eye).max()), 0.0
    for m in scene.meshes:
        p = np.asarray(m.positions, dtype=np.float64)
        depth = -((p - eye) @ rot)[:, 2]  # the camera looks down its -Z
        seen = (depth >= cam.clip_start) & (depth <= cam.clip_end)
        if not seen.any():
            continue
        big = np.maximum(np.abs(p[seen]).max(axis=1), np.abs(eye).max())
        largest = max(largest, float(big.max()))
        pixel = unit_pixel * (1.0 if cam.type == "orthographic" else depth[seen])
        worst = max(worst, float((np.spacing(big.astype(np.float32)) / pixel).max()))
    return {"largest_coordinate": largest, "float32_spacing": float(np.spacing(np.float32(largest))),
            "spacing_px": worst, "far": bool(worst > FAR_SPACING_PX)}


def save_heat(path: Path, cmp) -> None:
    """The run's per-pixel ΔE2000 over the pixels its statistics cover (NaN elsewhere: not
    compared, or a visibility mismatch), float32: what a check counts pixels above a limit in."""
    heat = np.where(cmp.visibility, np.nan, cmp.heat).astype(np.float32)
    from phong_core.files import save_npz  # noqa: PLC0415

    save_npz(path, delta_e2000=heat)


def same_surface(tmp: Path, worker: dict, engine: str, core_surface):
    """(H, W) bool from the worker's surface-id render (``<engine>-surface.npz``) against the
    core's visible polygons (phong_core.compare.same_surface); None when either is missing."""
    from phong_core.compare import same_surface as match  # noqa: PLC0415

    info = worker.get("surface_ids") or {}
    path = tmp / f"{engine}-surface.npz"
    if core_surface is None or info.get("objects") is None or not path.exists():
        return None
    with np.load(path) as f:
        ids = f["ids"]
    return match(ids, info["objects"], core_surface)
