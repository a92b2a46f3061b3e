"""Operators that compare the core and Blender images and show them.

Compare runs comparison.compare_steps: from the UI as a modal operator driven by a timer, one
stage per tick (the core render and the CIEDE2000 comparison in a worker thread, so the cursor
counter, the status bar and the Phong panels show the progress), Esc cancelling between stages
or during the core render (the previous results stay); from a script (EXEC) all at once. At
the end: the images 'Phong Core', 'Phong Blender', 'Phong ΔE2000' (packed into the .blend),
the statistics in ``scene.phong.result``, the per-object notes in ``scene.phong.notes``, and the
heat map in an Image Editor fitted to it. Undoable as one step.

Show Image switches an Image Editor between the three images; Flip toggles core and Blender.
"""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty

from . import images
from .ops_common import Cancelled, Progress, Steps, UserError, execute_safely

TICK = 0.05  # seconds between the modal operator's timer events


def describe(result, shown: str) -> str:
    c = result.comparison
    de = c.delta_e2000
    against = "against Blender's own shading: " if result.native else ""
    where = "same-surface " if result.values["same_surface"] else "all covered pixels: "
    other = f", {c.visibility_mismatch_pixels} other-surface px" if result.values["same_surface"] else ""
    return (f"{against}{where}ΔE2000 mean {de['mean']:.3g}, p99 {de['p99']:.3g}, max {de['max']:.3g}; "
            f"{100 * c.above_jnd:.3g} % above 1 JND; {c.coverage_mismatch_pixels} coverage mismatch px{other}; {shown}")


class PHONG_OT_compare(bpy.types.Operator):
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

    _steps = None
    _timer = None
    _progress = None

    @classmethod
    def poll(cls, context):
        if context.scene is None:
            return False
        if Progress.current is not None:
            cls.poll_message_set("a comparison is running (Esc cancels it)")
            return False
        return True

    def _start(self, context):
        from . import comparison  # noqa: PLC0415 - loaded on use (the pipeline)
        scene = context.scene
        self._progress = Progress(context, "Phong compare", hint="Esc cancels" if not bpy.app.background else "")
        self._steps = Steps(comparison.compare_steps(scene, scene.phong.engine, self.native, self.use_existing),
                            self._progress)

    def _finish(self, context):
        """Store the finished job's results and say what they are (raises its error)."""
        from . import comparison  # noqa: PLC0415
        if self._steps.error is not None:
            raise self._steps.error
        result = self._steps.result
        scene = context.scene
        comparison.store_result(scene, result.values)
        if result.notes:
            comparison.store_notes(scene, result.notes, "Compare")
        shown = images.show(context, bpy.data.images[result.heat_name])
        return describe(result, shown)

    def _guard(self, context) -> None:
        """The file guard of the add-on's preferences (preferences.py): refusals raise UserError."""
        from . import preferences  # noqa: PLC0415
        for note in preferences.check_open_file(*preferences.settings(context)):
            self.report({"WARNING"}, note)

    def execute(self, context):
        def run():
            self._guard(context)
            self._start(context)
            with self._progress:
                try:
                    self._steps.run()
                except BaseException:
                    self._steps.cancel()
                    raise
                return self._finish(context)
        return execute_safely(self, run)

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        if execute_safely(self, lambda: self._guard(context)) != {"FINISHED"}:
            return {"CANCELLED"}
        self._start(context)
        self._progress.begin()
        wm = context.window_manager
        self._timer = wm.event_timer_add(TICK, window=context.window)
        wm.modal_handler_add(self)
        self._redraw(context)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        self._progress.end()
        self._redraw(context)

    @staticmethod
    def _redraw(context):
        for area in context.screen.areas if context.screen else ():
            if area.type in {"VIEW_3D", "PROPERTIES", "IMAGE_EDITOR", "STATUSBAR"}:
                area.tag_redraw()

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._steps.cancel()
            self._end(context)
            self.report({"WARNING"}, "Compare cancelled: the previous results are kept")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"RUNNING_MODAL"}  # the scene stays as the comparison sees it until it ends
        try:
            running = self._steps.tick()
        except BaseException as e:  # noqa: BLE001 - Steps keeps errors; this is a bug in the driver
            self._steps.error = e
            running = False
        self._redraw(context)
        if running:
            return {"RUNNING_MODAL"}
        self._end(context)
        if isinstance(self._steps.error, Cancelled):
            return {"CANCELLED"}
        return execute_safely(self, lambda: self._finish(context))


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
