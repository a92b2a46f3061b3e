"""Operators that compare the core and Blender images and show them.

Compare runs comparison.compare_steps: from the UI as a modal operator driven by a timer, one
stage per tick (the core render and the CIEDE2000 comparison in a worker thread, so the cursor
counter, the status bar and the Phong panels show the progress), Esc cancelling between stages
or during the core render (the previous results stay); from a script (EXEC) all at once
(ops_common.JobOperator, which Run Ladder shares). At the end: the images 'Phong Core',
'Phong Blender', 'Phong ΔE2000' (packed into the .blend), the statistics in
``scene.phong.result``, the per-object notes in ``scene.phong.notes``, and the heat map in an
Image Editor fitted to it. Undoable as one step.

Show Image switches an Image Editor between the three images; Flip toggles core and Blender.
"""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty

from . import images
from .ops_common import JobOperator, UserError, execute_safely, running_refusal


def describe(result, shown: str) -> str:
    c = result.comparison
    de = c.delta_e2000
    against = "against Blender's own shading: " if result.native else ""
    where = "same-surface " if result.values["same_surface"] else "all covered pixels: "
    other = f", {c.visibility_mismatch_pixels} other-surface px" if result.values["same_surface"] else ""
    return (f"{against}{where}ΔE2000 mean {de['mean']:.3g}, p99 {de['p99']:.3g}, max {de['max']:.3g}; "
            f"{100 * c.above_jnd:.3g} % above 1 JND; {c.coverage_mismatch_pixels} coverage mismatch px{other}; {shown}")


class PHONG_OT_compare(JobOperator, bpy.types.Operator):
    """Render the core and Blender images, compare them in CIEDE2000 and show the ΔE heat map; \
the statistics appear in the Phong panels. Esc cancels"""

    bl_idname = "phong.compare"
    bl_label = "Compare"
    bl_options = {"REGISTER", "UNDO"}

    use_existing: BoolProperty(
        name="Use Existing Images",
        description="Compare the images 'Phong Core' and 'Phong Blender' already rendered instead of rendering both again",
        default=False,
    )
    native: BoolProperty(
        name="Against Blender's Own Shading",
        description="Compare with Blender's rendering of the file's own materials and lights (direct light only, no "
                    "shadows, no world light) instead of the Phong node setup; the core renders the default mapping "
                    "of those materials and lights, per pixel, without ambient light",
        default=False,
    )

    job_title = "Phong compare"
    cancelled_message = "Compare cancelled: the previous results are kept"

    @classmethod
    def poll(cls, context):
        if context.scene is None:
            return False
        return running_refusal(cls)

    def job_steps(self, context):
        from . import comparison  # noqa: PLC0415 - loaded on use (the pipeline)
        scene = context.scene
        return comparison.compare_steps(scene, scene.phong.engine, self.native, self.use_existing)

    def job_finish(self, context, result):
        """Store the finished job's results and say what they are."""
        from . import comparison  # noqa: PLC0415
        scene = context.scene
        comparison.store_result(scene, result.values)
        if result.notes:
            comparison.store_notes(scene, result.notes, "Compare")
        shown = images.show(context, bpy.data.images[result.heat_name])
        return describe(result, shown)

    def job_check(self, context) -> None:
        """The file guard of the add-on's preferences (preferences.py): refusals raise UserError."""
        from . import preferences  # noqa: PLC0415
        for note in preferences.check_open_file(*preferences.settings(context)):
            self.report({"WARNING"}, note)


class PHONG_OT_show_image(bpy.types.Operator):
    """Show one of the comparison images in the Image Editor, fitted to it"""

    bl_idname = "phong.show_image"
    bl_label = "Show Image"
    bl_options = {"REGISTER"}

    image: EnumProperty(
        name="Image",
        items=(("CORE", "Core", "The textbook renderer's image"),
               ("BLENDER", "Blender", "Blender's image"),
               ("HEAT", "ΔE", "CIEDE2000 heat map")),
        default="HEAT",
    )

    @classmethod
    def poll(cls, context):
        return any(bpy.data.images.get(n) is not None for n in images.NAMES.values())

    def execute(self, context):
        def run():
            image = bpy.data.images.get(images.NAMES[self.image])
            if image is None:
                raise UserError(f"no image '{images.NAMES[self.image]}' yet: run Compare first")
            area = images.target_editor(context)
            if area is not None and images.shown(area) is not None:  # keep the zoom while switching
                area.spaces.active.image = image
                area.tag_redraw()
                return f"'{image.name}' shown"
            return images.show(context, image)
        return execute_safely(self, run)


class PHONG_OT_flip_image(bpy.types.Operator):
    """Flip the Image Editor between the core and the Blender image (zoom and position kept)"""

    bl_idname = "phong.flip_image"
    bl_label = "Flip Core / Blender"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return bpy.data.images.get(images.CORE) is not None and bpy.data.images.get(images.BLENDER) is not None

    def execute(self, context):
        def run():
            try:
                return images.flip(context)
            except LookupError as e:
                raise UserError(str(e)) from None
        return execute_safely(self, run)


classes = (PHONG_OT_compare, PHONG_OT_show_image, PHONG_OT_flip_image)
