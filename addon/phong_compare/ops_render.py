"""Operators that render the scene once: with the core (phong_core) or with Blender.

Render Core Image: extract the scene as a render evaluates it, render it with phong_core at one
sample per pixel centre (comparison.core_image), store it in the Image 'Phong Core'.
Render Blender Image: build the Phong node setup from the current values, render with the
deterministic settings (render_setup.py: Cycles CPU 1 sample box 0.01, or EEVEE 1 TAA sample)
into 'Phong Blender', then give back the user's render settings and materials
(comparison.blender_image). Compare (ops_compare.py) runs both and more, step by step.
"""

from __future__ import annotations

import bpy

from . import images
from .ops_common import Progress, Steps, execute_safely, running_refusal


def _core_steps(scene):
    from . import comparison  # noqa: PLC0415 - loaded on use
    from .ops_common import Checkpoint  # noqa: PLC0415
    yield Checkpoint(0.0, "extracting the scene")
    core_scene, skipped, t_extract = comparison.extract_scene(scene)
    result = yield comparison.core_image(core_scene, (0.1, 1.0), comparison._backend(scene))
    return result, core_scene, skipped, t_extract


class PHONG_OT_render_core(bpy.types.Operator):
    """Render the scene with the textbook Phong renderer (phong_core) into the image 'Phong Core'"""

    bl_idname = "phong.render_core"
    bl_label = "Render Core Image"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and running_refusal(cls)

    def execute(self, context):
        def run():
            from . import comparison, notes  # noqa: PLC0415
            scene = context.scene
            with Progress(context, "Phong core render") as progress:
                result, core_scene, skipped, t_extract = Steps(_core_steps(scene), progress).run()
                image = images.store(images.CORE, result.rgba, core_scene.color_space)
                found = comparison._notes(scene, core_scene, skipped)
                comparison.store_notes(scene, found, "Render Core Image")
                shown = images.show(context, image)
            h, w = result.rgba.shape[:2]
            return (f"Core image {w}x{h} in {result.seconds:.2f} s (extraction {t_extract:.2f} s); "
                    f"objects: {notes.summary(found)}; {shown}")
        return execute_safely(self, run)


class PHONG_OT_render_blender(bpy.types.Operator):
    """Render the scene with Blender's Phong node setup (Cycles or EEVEE, deterministic one-sample \
settings) into the image 'Phong Blender'; your render settings and materials are restored afterwards"""

    bl_idname = "phong.render_blender"
    bl_label = "Render Blender Image"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and running_refusal(cls)

    def execute(self, context):
        def run():
            from . import comparison  # noqa: PLC0415
            scene = context.scene
            engine = scene.phong.engine
            with Progress(context, "Phong Blender render") as progress:
                progress.update(0.0, f"{engine.title()} render")
                rgba, seconds, _report = comparison.blender_image(scene, engine)
                image = images.store(images.BLENDER, rgba, comparison._working_space())
                shown = images.show(context, image)
            h, w = rgba.shape[:2]
            return f"Blender image ({engine.title()}) {w}x{h} in {seconds:.2f} s; {shown}"
        return execute_safely(self, run)


classes = (PHONG_OT_render_core, PHONG_OT_render_blender)
