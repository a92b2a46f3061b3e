"""The ladder on the open scene (Render tab > Phong Comparison > What Each Approximation Costs).

Run Ladder renders the scene as saved and then without one approximation after another
(run_on_scene; the rungs and the share are phong_core.ladder's), at a fraction of its
size, and keeps the table in the scene (``scene["phong_ladder"]``, JSON text, saved with the
file) for the panel: per rung the step's mean ΔE2000, its share of the gap, and why a rung was
skipped. The scene's settings are all given back.

From the UI the operator is modal (ops_common.JobOperator, as Compare): one Blender render per
timer tick, the core's rungs in a worker thread; the status bar and the panel show "rung k of
N: its label" and the percentage; Esc cancels between renders (the scene as it was, the previous
table kept). From a script or in background mode it runs at once (``run_on_scene``).
"""

from __future__ import annotations

import json

import bpy
from bpy.props import FloatProperty, IntProperty

from .core import module as core_module
from .ops_common import Checkpoint, JobOperator, Steps, UserError, Work, running_refusal, scene_error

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


JOBS = {"seed0": "", "seed1": " (second seed: the noise floor)", "alone": " (alone on the file as saved)"}
# the job's progress: the Blender renders take nearly all of it
SPANS = {"extract": 0.0, "blender": (0.02, 0.86), "surface": 0.86, "core": (0.88, 0.97), "stats": (0.97, 1.0)}


def rung_text(key: str, job: str = "seed0") -> str:
    """The status line of a rung: 'rung k of N: its label' (N counts every rung of the ladder)."""
    specs = core_module("ladder").RUNGS
    k = next(i for i, spec in enumerate(specs) if spec.key == key)
    return f"rung {k + 1} of {len(specs)}: {specs[k].label}{JOBS.get(job, '')}"


def ladder_steps(bl_scene, engine="CYCLES", *, scale: float = 0.25, samples: int = 16, out_dir=None):
    """The whole ladder of the open scene as a job of ops_common steps: Blender's rungs one render
    per step (ladder.render_ladder_steps), the core's Phong, Gouraud and flat of the default
    mapping in a worker thread, and the statistics (phong_core.ladder.chain_stats), at ``scale``
    times the scene's size. The fitted rung is skipped (the batch's ``--ladder`` fits; here Fit
    Phong to Blender is per material). Between steps every setting of the scene is as it was
    (the ladder's own are applied around each render only); closed early (cancelled) or failing,
    the generator leaves nothing behind, its temporary folder included (``out_dir`` None).
    Returns the statistics with "seconds" (the time between steps not counted)."""
    import shutil  # noqa: PLC0415
    import tempfile  # noqa: PLC0415
    import time  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    from . import ladder, pipeline, render_setup  # noqa: PLC0415

    core_ladder = core_module("ladder")
    Renderer = core_module("render").Renderer
    match = core_module("compare").same_surface
    t0 = time.perf_counter()
    waited = 0.0
    r = bl_scene.render
    w, h = pipeline.scaled_size(r.resolution_x, r.resolution_y, r.resolution_percentage, scale)
    if w < 1 or h < 1:
        raise UserError(f"scale {scale} leaves a {w}x{h} image of scene '{bl_scene.name}'")
    size = [(r, "resolution_x", w), (r, "resolution_y", h), (r, "resolution_percentage", 100)]
    problem = ladder.cannot_render(bl_scene, engine)
    if problem:
        raise UserError(problem)
    made = out_dir is None
    tmp = Path(tempfile.mkdtemp(prefix="phong_ladder_", dir=bpy.app.tempdir or None) if made else out_dir)
    try:
        t_wait = time.perf_counter()
        yield Checkpoint(SPANS["extract"], "extracting the scene")
        waited += time.perf_counter() - t_wait
        with render_setup.applied(bl_scene, size):
            core_scene, _ = pipeline.native_core_scene(bl_scene)
        lo, hi = SPANS["blender"]
        renders = ladder.render_ladder_steps(bl_scene, engine, tmp, samples=samples, settings=size)
        try:
            while True:
                done, total, key, job = next(renders)
                t_wait = time.perf_counter()
                yield Checkpoint(lo + (hi - lo) * done / max(total, 1), rung_text(key, job))
                waited += time.perf_counter() - t_wait
        except StopIteration as stop:
            blender = stop.value
        finally:
            renders.close()  # cancelled between renders: the scene is as it was already
        t_wait = time.perf_counter()
        yield Checkpoint(SPANS["surface"], "surface ids (which polygon each pixel shows)")
        waited += time.perf_counter() - t_wait
        ids, objects = None, None
        try:
            with render_setup.applied(bl_scene, size):
                ids, objects = pipeline.surface_ids(bl_scene, core_scene, engine, tmp / "surface.exr")
        except Exception:  # noqa: BLE001 - before Blender 4.2: every covered pixel is compared
            ids = None
        rungs = []
        for entry in blender["rungs"]:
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
    finally:
        if made:
            shutil.rmtree(tmp, ignore_errors=True)
    specs = [spec for spec in core_ladder.RUNGS if spec.side == "core"]
    renderer = None
    lo, hi = SPANS["core"]
    for n, spec in enumerate(specs):
        if spec.fitted:
            rungs.append({"key": spec.key, "image": None, "reason": "not fitted here: the batch's --ladder fits "
                          "every material (in the add-on, Fit Phong to Blender fits one)"})
            continue

        def render(report, spec=spec):  # numpy only: a worker thread
            nonlocal renderer
            if renderer is None:
                renderer = Renderer(core_scene)
            res = renderer.render(shading=spec.shading, progress=report)
            return res.rgba, (match(ids, objects, res.surface) if ids is not None else None)

        span = (lo + (hi - lo) * n / len(specs), lo + (hi - lo) * (n + 1) / len(specs))
        rgba, same = yield Work(render, span, rung_text(spec.key))
        rungs.append({"key": spec.key, "image": rgba, "same": same, "reason": None})
    stats = yield Work(lambda report: core_ladder.chain_stats(rungs, core_scene.color_space), SPANS["stats"],
                       "the statistics (ΔE2000 between the rungs)")
    stats.update(engine=render_setup.engine_id(engine), size=[w, h], samples=int(samples),
                 seconds=time.perf_counter() - t0 - waited, blender_seconds=blender["seconds"])
    return stats


def run_on_scene(bl_scene, engine="CYCLES", *, scale: float = 0.25, samples: int = 16, out_dir=None) -> dict:
    """``ladder_steps`` all at once, in this thread (scripts, background mode). Nothing of the
    scene changes (every setting given back). Returns the statistics with "seconds"."""
    return Steps(ladder_steps(bl_scene, engine, scale=scale, samples=samples, out_dir=out_dir)).run()


def store(scene, stats: dict) -> str:
    """The table into the scene (``scene[KEY]``); returns the operator's report line."""
    data = compact(stats)
    scene[KEY] = json.dumps(data)
    top = max((r for r in data["rungs"][1:] if r["share"] is not None), key=lambda r: r["share"], default=None)
    return (f"ladder: gap {data['total']:.3g} (mean ΔE2000 to the file as saved)"
            + (f"; costliest step: {top['label']} ({100 * top['share']:.0f}%)" if top else ""))


class PHONG_OT_ladder(JobOperator, bpy.types.Operator):
    """Render the scene as saved, then without one approximation after another (camera effects, antialiasing, \
indirect light, shadows, soft lights, world light), then the core's Phong, Gouraud and flat; show what each step \
costs. Esc cancels"""

    bl_idname = "phong.ladder"
    bl_label = "Run Ladder"
    bl_options = {"REGISTER"}

    scale: FloatProperty(name="Scale", description="Render at this fraction of the scene's size", default=0.25,
                         min=0.01, max=1.0)
    samples: IntProperty(name="Samples", description="At most this many of the file's own samples per rung",
                         default=16, min=1, max=4096)

    job_title = "Phong ladder"
    cancelled_message = "Run Ladder cancelled: the scene is as it was, the previous table is kept"

    @classmethod
    def poll(cls, context):
        if context.scene is None or context.scene.camera is None:
            return False
        return running_refusal(cls)

    def job_check(self, context) -> None:
        from . import ladder  # noqa: PLC0415

        scene = context.scene
        problem = scene_error(scene) or ladder.cannot_render(scene, scene.phong.engine)
        if problem:
            raise UserError(problem)

    def job_steps(self, context):
        scene = context.scene
        return ladder_steps(scene, scene.phong.engine, scale=self.scale, samples=self.samples)

    def job_finish(self, context, result) -> str:
        return store(context.scene, result)


classes = (PHONG_OT_ladder,)
