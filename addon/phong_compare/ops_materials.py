"""Operators that switch the scene's materials to the Phong node setup and back.

The node builders live in nodes.py, reached through pipeline.py; these operators only call
the pipeline from the UI. Building is non-destructive: each used material is replaced in its slots by a
generated copy '<name> [Phong]' that remembers the original, and
``restore_original_materials(scene)`` puts the originals back and deletes the generated data.
"""

from __future__ import annotations

import contextlib

import bpy

from .ops_common import UserError, execute_safely, scene_error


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


def build(scene, core_scene=None):
    """Build the Phong node setup (pipeline.build_nodes) for the operators."""
    from . import pipeline  # loaded on use
    problem = scene_error(scene)
    if problem:
        raise UserError(problem)
    with as_user_error():
        return pipeline.build_nodes(scene, core_scene)


def describe_build(report) -> str:
    lights = len(report.lights_live) + len(report.lights_fixed)
    text = (f"Phong nodes built ({report.mode} shading): {len(report.materials)} material(s) on {len(report.objects)} object(s), "
            f"{lights} light(s) ({len(report.lights_live)} following their object)")
    return text + (f"; {len(report.notes)} note(s) in the console" if report.notes else "")


def describe_restore(report) -> str:
    return (f"Original materials restored: {report.slots_restored} slot(s), "
            f"{report.materials_removed} generated material(s) and {report.node_groups_removed} node group(s) removed")


class PHONG_OT_build_nodes(bpy.types.Operator):
    """Replace the node tree of each material the scene uses by the Phong equation (an Emission \
shader); the original trees are kept and can be restored"""

    bl_idname = "phong.build_nodes"
    bl_label = "Build Phong Nodes"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        def run():
            report = build(context.scene)
            for note in report.notes:
                print(f"Phong Compare: {note}")
            return describe_build(report)
        return execute_safely(self, run)


class PHONG_OT_restore_materials(bpy.types.Operator):
    """Give every material back the node tree it had before 'Build Phong Nodes'"""

    bl_idname = "phong.restore_materials"
    bl_label = "Restore Original Materials"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is None or not phong_nodes_active(context.scene):
            cls.poll_message_set("no Phong nodes to remove: the scene has its original materials")
            return False
        return True

    def execute(self, context):
        def run():
            from . import pipeline
            return describe_restore(pipeline.restore(context.scene))
        return execute_safely(self, run)


classes = (PHONG_OT_build_nodes, PHONG_OT_restore_materials)
