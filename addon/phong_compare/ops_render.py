"""Operators that render the scene twice: with the core (phong_core) and with Blender.

Render Core Image: extract the scene as a render evaluates it (extract.py), render it with
phong_core at one sample per pixel centre, store the result in the Image 'Phong Core'.
Render Blender Image: build the Phong node setup (nodes.py) from the current parameters,
render with the deterministic settings (render_setup.py: Cycles CPU 1 sample box 0.01, or
EEVEE 1 TAA sample) into 'Phong Blender', then give back the user's render settings and, if
the scene had them, its original materials. Compare (ops_compare.py) runs both.
"""

from __future__ import annotations

import os
import tempfile
import time

import bpy

from . import images
from .core import pc
from .ops_common import Progress, UserError, execute_safely, scene_error


def check_scene(scene) -> None:
    problem = scene_error(scene)
    if problem:
        raise UserError(problem)


def render_core(context, progress: Progress, span=(0.0, 1.0), native: bool = False):
    """Extract and render with the core. Returns (rgba, core_scene, skipped, timings).

    ``native``: the scene as the default mapping sees Blender's own materials and lights
    (Phong properties ignored, per-pixel shading), without the world's light (ambient 0), as
    the isolating native render (``render_native``) has none."""
    from dataclasses import replace

    from . import pipeline  # loaded on use (the pipeline imports the node builders)
    scene = context.scene
    check_scene(scene)
    lo, hi = span
    progress.update(lo, "extracting the scene")
    t0 = time.perf_counter()
    try:  # evaluated as a render evaluates it (render visibility, render levels)
        if native:
            core_scene, skipped = pipeline.extract(scene, shading="phong", mapping_only=True)
            core_scene = replace(core_scene, ambient=(0.0, 0.0, 0.0))
        else:
            core_scene, skipped = pipeline.extract(scene)
    except pipeline.ExtractionError as e:
        raise UserError(str(e)) from None
    t_extract = time.perf_counter() - t0
    if not core_scene.meshes:
        why = "; ".join(f"{n} ({r})" for n, r in skipped[:5]) or "no mesh objects"
        raise UserError(f"nothing for the core to render in scene '{scene.name}': {why}")
    t0 = time.perf_counter()
    result = progress.run(lambda report: pc.Renderer(core_scene).render(spp=1, progress=report),
                          (lo + 0.1 * (hi - lo), hi), "core render")
    return result.rgba, core_scene, skipped, {"extract": t_extract, "core": time.perf_counter() - t0}


def render_blender(context, progress: Progress, span=(0.0, 1.0), core_scene=None):
    """Render with Blender's own engine, deterministic settings. Returns (rgba, seconds).

    The Phong nodes are built for the render from the current parameters (from ``core_scene``
    when given, so both images come from one extraction). If the scene had its original
    materials before, they are restored afterwards: the render leaves the scene as it was.
    """
    from . import pipeline
    from .ops_materials import as_user_error
    scene = context.scene
    check_scene(scene)
    engine = scene.phong.engine
    progress.update(span[0], "building the Phong nodes")
    with as_user_error(), pipeline.phong_setup(scene, core_scene):
        progress.update(span[0] + 0.1 * (span[1] - span[0]), f"{engine.title()} render")
        with tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
            rgba, seconds = pipeline.render(scene, engine, os.path.join(tmp, "blender.exr"))
    progress.update(span[1])
    return rgba, seconds


class PHONG_OT_render_core(bpy.types.Operator):
    """Render the scene with the textbook Phong renderer (phong_core) into the image 'Phong Core'"""

    bl_idname = "phong.render_core"
    bl_label = "Render Core Image"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        def run():
            with Progress(context, "Phong core render") as progress:
                rgba, core_scene, skipped, t = render_core(context, progress)
                image = images.store(images.CORE, rgba, core_scene.color_space)
                shown = images.show(context, image)
            h, w = rgba.shape[:2]
            note = f"; {len(skipped)} object(s) skipped" if skipped else ""
            return f"Core image {w}x{h} in {t['core']:.2f} s (extraction {t['extract']:.2f} s){note}; {shown}"
        return execute_safely(self, run)


class PHONG_OT_render_blender(bpy.types.Operator):
    """Render the scene with Blender's Phong node setup (Cycles or EEVEE, deterministic one-sample \
settings) into the image 'Phong Blender'; your render settings and materials are restored afterwards"""

    bl_idname = "phong.render_blender"
    bl_label = "Render Blender Image"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        def run():
            scene = context.scene
            with Progress(context, "Phong Blender render") as progress:
                rgba, seconds = render_blender(context, progress)
                image = images.store(images.BLENDER, rgba, working_space(scene))
                shown = images.show(context, image)
            h, w = rgba.shape[:2]
            return f"Blender image ({scene.phong.engine.title()}) {w}x{h} in {seconds:.2f} s; {shown}"
        return execute_safely(self, run)


def render_native(context, progress: Progress, span=(0.0, 1.0)):
    """Blender's own rendering of the scene (its materials and lights, isolated to direct light
    without shadows or world: pipeline.render_native). Returns (rgba, seconds)."""
    from . import pipeline
    from .ops_materials import as_user_error
    scene = context.scene
    check_scene(scene)
    engine = scene.phong.engine
    progress.update(span[0], f"{engine.title()} render of Blender's own shading")
    with as_user_error(), tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
        rgba, seconds, _passes = pipeline.render_native(scene, engine, os.path.join(tmp, "native.exr"))
    progress.update(span[1])
    return rgba, seconds


def working_space(scene) -> str:
    """The blend file's linear working space, as the extraction reads it."""
    from .extract import ExtractionError
    from .extract import working_space as file_working_space
    try:
        return file_working_space()
    except ExtractionError as e:
        raise UserError(str(e)) from None


classes = (PHONG_OT_render_core, PHONG_OT_render_blender)
