"""Operators that switch the scene's materials to the Phong node setup and back.

Build extracts the scene (pipeline.extract), builds the live setup (live.py: the node setup
then follows the original materials' Phong values as they are edited) and lists how each
object is rendered (notes.py, scene.phong.notes). Building is non-destructive: each used
material is replaced in its slots by a generated copy '<name> [Phong]' that remembers the
original, and Restore (pipeline.restore) puts the originals back and deletes the generated data.
"""

from __future__ import annotations

import contextlib

import bpy

from .ops_common import UserError, execute_safely, running_refusal


def phong_nodes_active(scene) -> bool:
    """Whether any material slot of the scene holds a generated Phong material."""
    from . import pipeline
    return pipeline.nodes_active(scene)


@contextlib.contextmanager
def as_user_error():
    """The pipeline's one-line refusals (unsupported mode, bad scene: ValueErrors) as UserError."""
    try:
        yield
    except ValueError as e:
        raise UserError(str(e)) from None


def build(scene):
    """Extract, build the live Phong node setup and store the notes; returns (report, notes)."""
    from . import comparison, live  # loaded on use (the node builders)
    core_scene, skipped, _seconds = comparison.extract_scene(scene)
    with as_user_error():
        report = live.build(scene, core_scene)
    found = comparison._notes(scene, core_scene, skipped, report)
    comparison.store_notes(scene, found, "Build")
    return report, found


def describe_build(report, found) -> str:
    from . import notes
    lights = len(report.lights_live) + len(report.lights_fixed)
    text = (f"Phong nodes built ({report.mode} shading): {len(report.materials)} material(s) on "
            f"{len(report.objects)} object(s), {lights} light(s); objects: {notes.summary(found)}")
    return text + (" (see the Objects list)" if any(n.status in (notes.SKIPPED, notes.APPROXIMATED) for n in found) else "")


def describe_restore(report) -> str:
    return (f"Original materials restored: {report.slots_restored} slot(s), "
            f"{report.materials_removed} generated material(s) and {report.node_groups_removed} node group(s) removed")


class PHONG_OT_build_nodes(bpy.types.Operator):
    """Give each material a copy computing the Phong equation (an Emission shader; Geometry Nodes \
for Gouraud and flat). The viewport then shows the Phong model and follows your edits of the \
Phong values. Restore Originals undoes it"""

    bl_idname = "phong.build_nodes"
    bl_label = "Build Phong Nodes"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and running_refusal(cls)

    def execute(self, context):
        def run():
            report, found = build(context.scene)
            return describe_build(report, found)
        return execute_safely(self, run)


class PHONG_OT_restore_materials(bpy.types.Operator):
    """Give every slot back its original material and delete the generated Phong materials and \
node groups"""

    bl_idname = "phong.restore_materials"
    bl_label = "Restore Originals"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is None or not phong_nodes_active(context.scene):
            cls.poll_message_set("no Phong nodes to remove: the scene has its original materials")
            return False
        return running_refusal(cls)

    def execute(self, context):
        def run():
            from . import pipeline
            return describe_restore(pipeline.restore(context.scene))
        return execute_safely(self, run)


classes = (PHONG_OT_build_nodes, PHONG_OT_restore_materials)
