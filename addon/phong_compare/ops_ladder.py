"""The ladder on the open scene (Render tab > Phong Comparison > What Each Approximation Costs).

Run Ladder renders the scene as saved and then without one approximation after another
(run_on_scene; the rungs and the share are phong_core.ladder's), at a fraction of its
size, and keeps the table in the scene (``scene["phong_ladder"]``, JSON text, saved with the
file) for the panel: per rung the step's mean ΔE2000, its share of the gap, and why a rung was
skipped. The scene's settings are all given back.
"""

from __future__ import annotations

import json

import bpy
from bpy.props import FloatProperty, IntProperty

from .ops_common import execute_safely

KEY = "phong_ladder"


def stored(scene) -> dict | None:
    text = scene.get(KEY)
    if not text:
        return None
    try:
        return json.loads(text)
    except ValueError:
        return None


def compact(stats: dict) -> dict:
    """What the panel shows of the ladder's statistics (no images)."""
    rungs = []
    for r in stats["rungs"]:
        prev = (r.get("vs_previous") or {}).get("delta_e2000") or {}
        rungs.append({"key": r["key"], "label": r["label"], "status": r["status"], "reason": r.get("reason"),
                      "step": prev.get("mean"), "d": r["d"], "share": r.get("share"),
                      "within_noise": r.get("within_noise"), "floor": (r.get("noise_floor") or {}).get("mean")})
    return {"rungs": rungs, "total": stats["total"], "engine": stats.get("engine"), "size": stats.get("size"),
            "samples": stats.get("samples"), "seconds": stats.get("seconds")}


def rows(data: dict) -> list[str]:
    """The panel's lines, one per rung."""
    out = []
    for k, r in enumerate(data["rungs"]):
        if r["status"] == "skipped":
            out.append(f"{k}. {r['label']}: skipped ({r['reason']})")
        elif k == 0:
            out.append(f"{k}. {r['label']}: noise floor ΔE {r['floor']:.2f}")
        else:
            share = "" if r["share"] is None else f", {100 * r['share']:.0f}% of the gap"
            noise = " (within the noise)" if r["within_noise"] else ""
            out.append(f"{k}. {r['label']}: step ΔE {r['step']:.2f}{share}{noise}")
    return out


def run_on_scene(bl_scene, engine="CYCLES", *, scale: float = 0.25, samples: int = 16, out_dir=None) -> dict:
    """The whole ladder of the open scene, in this Blender: Blender's rungs (ladder.render_ladder), the
    core's Phong, Gouraud and flat of the default mapping, and the statistics
    (phong_core.ladder.chain_stats), at ``scale`` times the scene's size. The fitted rung is
    skipped (the batch's ``--ladder`` fits; here Fit Phong to Blender is per material). Nothing
    of the scene changes (every setting given back). Returns the statistics with "seconds"."""
    import tempfile  # noqa: PLC0415
    import time  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    from .core import module as core_module  # noqa: PLC0415

    from . import ladder, pipeline, render_setup  # noqa: PLC0415

    core_ladder = core_module("ladder")
    Renderer = core_module("render").Renderer
    match = core_module("compare").same_surface
    t0 = time.perf_counter()
    r = bl_scene.render
    w, h = pipeline.scaled_size(r.resolution_x, r.resolution_y, r.resolution_percentage, scale)
    if w < 1 or h < 1:
        raise ValueError(f"scale {scale} leaves a {w}x{h} image")
    size = [(r, "resolution_x", w), (r, "resolution_y", h), (r, "resolution_percentage", 100)]
    tmp = Path(out_dir or tempfile.mkdtemp(prefix="phong_ladder_", dir=bpy.app.tempdir or None))
    with render_setup.applied(bl_scene, size):
        core_scene, _ = pipeline.native_core_scene(bl_scene)
        done = ladder.render_ladder(bl_scene, engine, tmp, samples=samples)
        ids = None
        try:
            ids, objects = pipeline.surface_ids(bl_scene, core_scene, engine, tmp / "surface.exr")
        except Exception:  # noqa: BLE001 - before Blender 4.2: every covered pixel is compared
            ids = None
    rungs = []
    for entry in done["rungs"]:
        item = {"key": entry["key"], "reason": entry["reason"], "image": None}
        if entry["status"] == "rendered":
            with np.load(entry["files"]["seed0"]) as f:
                item["image"] = f["rgba"]
            if "seed1" in entry["files"]:  # EEVEE, deterministic: one render per rung
                with np.load(entry["files"]["seed1"]) as f:
                    item["seed1"] = f["rgba"]
            if "alone" in entry["files"]:
                with np.load(entry["files"]["alone"]) as f:
                    item["alone"] = f["rgba"]
        rungs.append(item)
    renderer = Renderer(core_scene)
    for spec in core_ladder.RUNGS:
        if spec.side != "core":
            continue
        if spec.fitted:
            rungs.append({"key": spec.key, "image": None, "reason": "not fitted here: the batch's --ladder fits "
                          "every material (in the add-on, Fit Phong to Blender fits one)"})
            continue
        res = renderer.render(shading=spec.shading)
        same = match(ids, objects, res.surface) if ids is not None else None
        rungs.append({"key": spec.key, "image": res.rgba, "same": same, "reason": None})
    stats = core_ladder.chain_stats(rungs, core_scene.color_space)
    stats.update(engine=render_setup.engine_id(engine), size=[w, h], samples=int(samples),
                 seconds=time.perf_counter() - t0, blender_seconds=done["seconds"])
    return stats


class PHONG_OT_ladder(bpy.types.Operator):
    """Render the scene as saved, then without one approximation after another (camera effects, antialiasing, \
indirect light, shadows, soft lights, world light), then the core's Phong, Gouraud and flat; show what each step \
costs"""

    bl_idname = "phong.ladder"
    bl_label = "Run Ladder"
    bl_options = {"REGISTER"}

    scale: FloatProperty(name="Scale", description="Render at this fraction of the scene's size", default=0.25,
                         min=0.01, max=1.0)
    samples: IntProperty(name="Samples", description="At most this many of the file's own samples per rung",
                         default=16, min=1, max=4096)

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.scene.camera is not None

    def execute(self, context):
        def run():
            scene = context.scene
            stats = run_on_scene(scene, scene.phong.engine, scale=self.scale, samples=self.samples)
            data = compact(stats)
            scene[KEY] = json.dumps(data)
            top = max((r for r in data["rungs"][1:] if r["share"] is not None), key=lambda r: r["share"], default=None)
            return (f"ladder: gap {data['total']:.3g} (mean ΔE2000 to the file as saved)"
                    + (f"; costliest step: {top['label']} ({100 * top['share']:.0f}%)" if top else ""))
        return execute_safely(self, run)


classes = (PHONG_OT_ladder,)
