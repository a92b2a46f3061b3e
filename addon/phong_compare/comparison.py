"""The add-on's comparison as a sequence of stages, for the Compare and Render operators.

    extract_scene(bl_scene, native=False) -> (core_scene, skipped, seconds)
    core_image(core_scene) -> Work                    the core render in a worker thread, in bands
    blender_image(bl_scene, engine, core_scene) -> (rgba, seconds, BuildReport)
    blender_image_and_surfaces(bl_scene, engine, core_scene, core_surface)
        -> (rgba, seconds, BuildReport, same_surface or None, note)   one render for both
    native_image(bl_scene, engine) -> (rgba, seconds)  Blender's own shading, isolated
    surfaces(bl_scene, core_scene, engine, core_surface) -> (same_surface or None, note)
    compare_steps(bl_scene, engine, native=False, use_existing=False)
        generator of ops_common.Checkpoint / Work steps; returns a ``Result``

``compare_steps`` is the whole Compare: extract, core render (numpy in a worker thread, its
progress band by band), the Blender render (one blocking ``bpy.ops.render.render``) with the
surface ids as an AOV of it (Blender 4.2+: which polygon Blender shows per pixel; against
Blender's own shading a render of its own, pipeline.surface_ids; the time split's "surfaces"
is then what the step took beside the render call), then CIEDE2000 over the pixels showing the same surface in both (phong_core.compare, as the
batch does) and the heat map (both in a worker thread). Between stages it yields, so a modal
operator redraws the progress and sees Esc (ops_compare.py); ``ops_common.Steps.run`` runs
it at once. The images, statistics and notes are stored only at the end: a cancelled Compare
leaves the previous results as they were. A scene that had the live Phong node setup (Build)
gets it back after the Blender renders, which build the core's own plan as the batch does.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass, field, replace

import bpy
import numpy as np

from . import core, images, live, notes, pipeline, stats
from .core import pc
from .ops_common import Checkpoint, UserError, Work, scene_error


def check_scene(bl_scene) -> None:
    problem = scene_error(bl_scene)
    if problem:
        raise UserError(problem)


def extract_scene(bl_scene, native: bool = False):
    """(core scene, skipped, seconds) as a render evaluates ``bl_scene``; ``native``: the
    default mapping of Blender's own materials and lights, without the world's light."""
    check_scene(bl_scene)
    t0 = time.perf_counter()
    try:
        if native:
            core_scene, skipped = pipeline.extract(bl_scene, shading="phong", mapping_only=True)
            core_scene = replace(core_scene, ambient=(0.0, 0.0, 0.0))
        else:
            core_scene, skipped = pipeline.extract(bl_scene)
    except pipeline.ExtractionError as e:
        raise UserError(str(e)) from None
    if not core_scene.meshes:
        why = "; ".join(f"{n} ({r})" for n, r in skipped[:5]) or "no mesh objects"
        raise UserError(f"nothing for the core to render in scene '{bl_scene.name}': {why}")
    return core_scene, skipped, time.perf_counter() - t0


def _backend(bl_scene) -> str:
    from .engine import core_backend  # noqa: PLC0415

    return core_backend(bl_scene)[0]


def metrics_backend(bl_scene) -> str:
    """How Compare computes the per-pixel CIEDE2000 and ΔE ITP: with the compiled loop
    (phong_core/jit/metrics.py, 'numba') where the scene's Core Backend renders with numba,
    else with colour-science ('numpy', the reference; Blender's own Python has no numba). The
    compiled loop's values equal colour-science's to a few ulp (tests/core/test_compare_compiled.py;
    ΔE ITP within 1e-9; the panel's figures are the same, tests/addon/test_compare_metrics.py); its compile lands
    where the core's kernels compile, at the first render of a numba backend (numba's cache
    after that)."""
    return "numba" if _backend(bl_scene) == "numba" else "numpy"


def core_image(core_scene, span=(0.0, 1.0), backend: str = "numpy") -> Work:
    """The core render (one sample per pixel centre) as worker-thread work; its result is the
    RenderResult, with ``seconds`` including the renderer's set-up. ``backend``: the core's
    (engine.core_backend of the scene)."""

    def work(report):
        t0 = time.perf_counter()
        result = pc.Renderer(core_scene, backend).render(spp=1, progress=report, backend=backend)
        _ = result.surface  # built here, off the main thread
        result.seconds = time.perf_counter() - t0
        return result

    return Work(work, span, "core render")


def as_user_error(fn, *args, **kw):
    """The pipeline's one-line refusals (unsupported mode, bad scene: ValueErrors) as UserError."""
    try:
        return fn(*args, **kw)
    except ValueError as e:
        raise UserError(str(e)) from None


def world_background(rgba, bl_scene):
    """Blender's image with the world colour where nothing is covered (alpha 0), as the core's
    image has it: the renders are made with a transparent film (alpha = coverage), which leaves
    RGB 0 there, so the Image Editor showed Blender's background darker than the core's. Pixels
    with any coverage are not touched, and uncovered ones are never compared."""
    from .extract import _world  # noqa: PLC0415

    rgba = np.array(rgba, dtype=np.float32, copy=True)
    empty = rgba[..., 3] == 0.0
    rgba[empty, :3] = np.asarray(_world(bl_scene.world)[0], dtype=np.float32)
    return rgba


def blender_image(bl_scene, engine: str, core_scene=None):
    """Blender's image of the Phong node setup: (rgba, seconds, build report). The setup is the
    core's own plan for this render; the scene's materials are given back afterwards (the live
    setup rebuilt if the scene had it)."""
    check_scene(bl_scene)
    had_live = live.is_live(bl_scene)

    def run():
        with pipeline.phong_setup(bl_scene, core_scene) as report:
            with tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
                rgba, seconds = pipeline.render(bl_scene, engine, os.path.join(tmp, "blender.exr"))
        return world_background(rgba, bl_scene), seconds, report

    try:
        return as_user_error(run)
    finally:
        if had_live:
            live.build(bl_scene, core_scene)


def blender_image_and_surfaces(bl_scene, engine: str, core_scene, core_surface):
    """Blender's image of the Phong node setup and which surface each pixel shows, from one
    render: the setup's colour in the combined pass, the surface ids in an AOV of the same
    samples (pipeline.mode_setup and render_modes, as the batch renders every mode;
    tests/blender/test_blender_single_render.py checks that one render gives the separate
    renders' values). Returns (rgba, seconds, build report, same_surface or None, note). Where
    that render cannot be made (an AOV this scene's setup refuses) the two renders are made
    apart, as ``blender_image`` and ``surfaces``."""
    check_scene(bl_scene)
    if bpy.app.version < (4, 2, 0) or core_surface is None:  # no surface ids: the plain render
        rgba, seconds, report = blender_image(bl_scene, engine, core_scene)
        return (rgba, seconds, report, None, f"surface ids need Blender 4.2+ (this is {bpy.app.version_string})"
                if core_surface is not None else "the core image has no surface ids")
    had_live = live.is_live(bl_scene)
    try:
        with pipeline.mode_setup(bl_scene, core_scene, [core_scene.shading.mode], surface=True) as setup:
            if not setup.aov.surface:
                raise RuntimeError(setup.aov.surface_error or "no surface-id AOV")
            with tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
                out = pipeline.render_modes(bl_scene, setup, engine, os.path.join(tmp, "blender.exr"))
            report = setup.build
    except (ValueError, RuntimeError):
        out = None
    finally:
        if had_live:
            live.build(bl_scene, core_scene)
    if out is None:  # the two renders apart
        rgba, seconds, report = blender_image(bl_scene, engine, core_scene)
        same, note = surfaces(bl_scene, core_scene, engine, core_surface, core_scene)
        return rgba, seconds, report, same, note
    ids, objects = out.surface
    same = core.module("compare").same_surface(ids, objects, core_surface)
    if same is None:
        return world_background(out.images[setup.primary], bl_scene), out.seconds, report, None, \
            "the surface-id image has another size"
    return world_background(out.images[setup.primary], bl_scene), out.seconds, report, same, ""


def native_image(bl_scene, engine: str):
    """Blender's own rendering of the file (its materials and lights, direct light only, no
    shadows, no world light: pipeline.render_native). Returns (rgba, seconds)."""
    check_scene(bl_scene)
    with tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
        rgba, seconds, _passes = as_user_error(pipeline.render_native, bl_scene, engine, os.path.join(tmp, "native.exr"))
    return world_background(rgba, bl_scene), seconds


def surfaces(bl_scene, core_scene, engine: str, core_surface, live_scene=None):
    """(same_surface (H, W) bool or None, note): Blender's surface-id render against the core's
    visible polygons; None with the reason where Blender cannot tell (before 4.2). A live setup
    the scene had is rebuilt afterwards from ``live_scene`` (None: extracted again)."""
    if bpy.app.version < (4, 2, 0):
        return None, f"surface ids need Blender 4.2+ (this is {bpy.app.version_string})"
    if core_surface is None:
        return None, "the core image has no surface ids"
    had_live = live.is_live(bl_scene)
    try:
        with tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
            ids, objects = pipeline.surface_ids(bl_scene, core_scene, engine, os.path.join(tmp, "surface.exr"))
    except (ValueError, RuntimeError) as e:
        return None, f"the surface-id render failed: {e}"
    finally:
        if had_live:
            live.build(bl_scene, live_scene)
    same = core.module("compare").same_surface(ids, objects, core_surface)
    if same is None:
        return None, "the surface-id image has another size"
    return same, ""


@dataclass
class Result:
    """What a finished Compare hands the operator."""

    comparison: object
    values: dict  # stats.RESULT_FIELDS
    native: bool
    heat_name: str = images.HEAT
    notes: list = field(default_factory=list)


def _notes(bl_scene, core_scene, skipped, report=None) -> list:
    return notes.classify(skipped, notes.gather(bl_scene, core_scene), lights=[l.name for l in core_scene.lights],
                          build_notes=report.notes if report else (),
                          lights_fixed=report.lights_fixed if report else ())


def compare_steps(bl_scene, engine: str, native: bool = False, use_existing: bool = False):
    """The stages of Compare (see the module docstring); returns a Result."""
    started = time.perf_counter()
    try:  # first, so a missing colour-science is said before two renders, not after
        core.import_colour()  # already imported by core.warm_up when the add-on was enabled
    except ImportError as e:
        raise UserError(str(e)) from None
    timings, skipped, report, core_scene, same, note = {}, [], None, None, None, ""
    timings["start"] = time.perf_counter() - started
    if use_existing:
        yield Checkpoint(0.0, "reading the images")
        got = {n: bpy.data.images.get(n) for n in (images.CORE, images.BLENDER)}
        missing = [n for n, im in got.items() if im is None]
        if missing:
            raise UserError(f"no image {', '.join(repr(m) for m in missing)} yet: render it first, "
                            "or compare without 'Use Existing Images'")
        a, b = images.pixels(got[images.CORE]), images.pixels(got[images.BLENDER])
        color_space = _working_space()
        mode = bl_scene.phong.shading.mode.lower()
        note = "the stored images were compared as they are"
    else:
        yield Checkpoint(0.0, "extracting the scene")
        core_scene, skipped, timings["extract"] = extract_scene(bl_scene, native)
        result = yield core_image(core_scene, (0.05, 0.45), _backend(bl_scene))
        a, timings["core"] = result.rgba, result.seconds
        core_exr = images.Encoding(a)  # its packed file, written while Blender renders
        yield Checkpoint(0.45, f"{engine.title()} render" + (" of Blender's own shading" if native else
                                                              " (and which polygon each pixel shows)"))
        if native:
            b, timings["blender"] = native_image(bl_scene, engine)
            yield Checkpoint(0.75, "surface ids (which polygon each pixel shows)")
            t0 = time.perf_counter()
            same, note = surfaces(bl_scene, core_scene, engine, result.surface, None)
            timings["surfaces"] = time.perf_counter() - t0
        else:  # one render: the surface ids are an AOV of it (their time is in the Blender render's)
            t0 = time.perf_counter()
            b, timings["blender"], report, same, note = blender_image_and_surfaces(bl_scene, engine, core_scene,
                                                                                 result.surface)
            timings["surfaces"] = time.perf_counter() - t0 - timings["blender"]
        blender_exr = images.Encoding(b)  # written while the comparison runs
        color_space, mode = core_scene.color_space, core_scene.shading.mode
        if native:  # Blender's own shaders against the core's Phong model of the mapped values
            mode = f"own shading vs core {mode}"
    if a.shape != b.shape:
        raise UserError(f"the images differ in size ({a.shape[1]}x{a.shape[0]} core, "
                        f"{b.shape[1]}x{b.shape[0]} Blender): render both again")

    metrics = metrics_backend(bl_scene)

    def measure(report_progress):
        t0 = time.perf_counter()
        comparison = core.module("compare").compare(a, b, color_space, same_surface=same, backend=metrics)
        report_progress(0.8)
        heat, vmax = core.module("heatmap").heat_rgba(comparison.heat, marks=comparison.visibility)
        seconds = time.perf_counter() - t0
        return comparison, heat, vmax, seconds, images.encode_exr(heat)

    comparison, heat, vmax, timings["compare"], heat_exr = yield Work(measure, (0.85, 0.95), "CIEDE2000 comparison")
    yield Checkpoint(0.95, "storing the images")
    t0 = time.perf_counter()
    if not use_existing:
        images.store(images.CORE, a, color_space, exr=core_exr.result())
        images.store(images.BLENDER, b, color_space, exr=blender_exr.result())
    images.store(images.HEAT, heat, "Linear Rec.709", exr=heat_exr)  # the colour map is sRGB/Rec.709
    timings["store"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - started
    values = stats.values_from_comparison(
        comparison.summary(), engine=engine, shading_mode=mode, size=(a.shape[1], a.shape[0]), timings=timings,
        heat_scale=vmax, skipped=skipped, surface_note=note)
    found = _notes(bl_scene, core_scene, skipped, report) if core_scene is not None else []
    return Result(comparison=comparison, values=values, native=native and not use_existing, notes=found)


def _working_space() -> str:
    from .extract import ExtractionError, working_space  # noqa: PLC0415
    try:
        return working_space()
    except ExtractionError as e:
        raise UserError(str(e)) from None


def store_result(bl_scene, values: dict) -> None:
    result = bl_scene.phong.result
    for name, _kind, _label in stats.RESULT_FIELDS:
        setattr(result, name, values[name])


def store_notes(bl_scene, found, source: str) -> None:
    """The per-object notes into ``scene.phong.notes`` (the panels' list)."""
    coll = bl_scene.phong.notes
    coll.clear()
    for n in found:
        item = coll.add()
        item.name, item.status, item.text = n.name, n.status, n.text
    bl_scene.phong.notes_index = 0
    bl_scene.phong.notes_source = source
