"""Operators that compare the core and Blender images and show the three images.

Compare renders both images (ops_render.py), compares them with phong_core.compare (CIEDE2000
over pixels covered in both, coverage mismatches apart; with ``native``, "against Blender's own
shading", the Blender image is the file's own materials and lights, pipeline.render_native, and
the core renders their default mapping without the world's light), stores the images 'Phong Core',
'Phong Blender' and 'Phong ΔE2000' (heat map, phong_core.heatmap), keeps the statistics in
``scene.phong.result`` for the render panel and shows the heat map in an Image Editor.
"""

from __future__ import annotations

import time

import bpy
from bpy.props import BoolProperty, EnumProperty

from . import core, images, stats
from .ops_common import Progress, UserError, execute_safely
from .ops_render import working_space, render_blender, render_core, render_native


def store_result(scene, values: dict) -> None:
    result = scene.phong.result
    for name, _kind, _label in stats.RESULT_FIELDS:
        setattr(result, name, values[name])


class PHONG_OT_compare(bpy.types.Operator):
    """Render the core and Blender images, compare them in CIEDE2000 and show the ΔE heat map; \
the statistics appear in the Phong panel of the Render properties"""

    bl_idname = "phong.compare"
    bl_label = "Compare"
    bl_options = {"REGISTER"}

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

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        return execute_safely(self, lambda: self._run(context))

    def _run(self, context):
        scene = context.scene
        timings, skipped = {}, []
        try:  # first, so a missing colour-science is said before two renders, not after
            core.import_colour()
        except ImportError as e:
            raise UserError(str(e)) from None
        scene.phong.result.valid = False  # until this comparison's numbers are in
        with Progress(context, "Phong compare") as progress:
            if self.use_existing:
                got = {n: bpy.data.images.get(n) for n in (images.CORE, images.BLENDER)}
                missing = [n for n, im in got.items() if im is None]
                if missing:
                    raise UserError(f"no image {', '.join(repr(m) for m in missing)} yet: render it first, "
                                    "or compare without 'Use Existing Images'")
                a, b = images.pixels(got[images.CORE]), images.pixels(got[images.BLENDER])
                color_space = working_space(scene)
                mode = scene.phong.shading.mode.lower()
            else:
                a, core_scene, skipped, t = render_core(context, progress, (0.0, 0.4), native=self.native)
                timings.update(t)
                images.store(images.CORE, a, core_scene.color_space)
                if self.native:
                    b, timings["blender"] = render_native(context, progress, (0.4, 0.85))
                else:
                    b, timings["blender"] = render_blender(context, progress, (0.4, 0.85), core_scene)
                images.store(images.BLENDER, b, core_scene.color_space)
                color_space = core_scene.color_space
                mode = core_scene.shading.mode
            if a.shape != b.shape:
                raise UserError(f"the images differ in size ({a.shape[1]}x{a.shape[0]} core, "
                                f"{b.shape[1]}x{b.shape[0]} Blender): render both again")
            progress.update(0.85, "CIEDE2000 comparison")
            t0 = time.perf_counter()
            comparison = core.module("compare").compare(a, b, color_space)
            heat, vmax = core.module("heatmap").heat_rgba(comparison.heat, marks=comparison.visibility)
            timings["compare"] = time.perf_counter() - t0
            heat_image = images.store(images.HEAT, heat, "Linear Rec.709")  # the colour map is sRGB/Rec.709
            values = stats.values_from_comparison(
                comparison.summary(), engine=scene.phong.engine, shading_mode=mode,
                size=(a.shape[1], a.shape[0]), timings=timings, heat_scale=vmax, skipped=skipped)
            store_result(scene, values)
            shown = images.show(context, heat_image)
        de = comparison.delta_e2000
        against = "against Blender's own shading: " if self.native and not self.use_existing else ""
        return (f"{against}ΔE2000 mean {de['mean']:.3g}, p99 {de['p99']:.3g}, max {de['max']:.3g}; "
                f"{100 * comparison.above_jnd:.3g} % above 1 JND; "
                f"{comparison.coverage_mismatch_pixels} coverage mismatch px; {shown}")


class PHONG_OT_show_image(bpy.types.Operator):
    """Show one of the comparison images in the Image Editor"""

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
            return images.show(context, image)
        return execute_safely(self, run)


classes = (PHONG_OT_compare, PHONG_OT_show_image)
