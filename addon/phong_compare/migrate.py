"""Settings stored by older versions of the add-on, moved to where the panels show them.

Add-on 0.1 kept the scene's shading and fog settings flat in ``scene.phong`` (``shading_mode``,
``fog_mode``, ``fog_start``, ... : ``schema.LEGACY_SCENE_NAMES``). Extraction reads them
(``schema.read``), but the panels draw ``scene.phong.shading`` and ``scene.phong.fog``, which
such a file does not hold: the sidebar showed Shading "Phong" while Compare rendered Gouraud.
So when a file opens (a ``load_post`` handler, and once for the file open when the add-on is
enabled), every flat key is written into its nested field through the registered properties
and removed; where a file holds both, the nested value (what extraction reads) is kept and the
flat key dropped. What moved is kept in ``scene.phong.migration_note``, which the sidebar shows
until the user dismisses it (phong.dismiss_note), and printed on the console. Saving the file
keeps the new layout; a file that had nothing old is not touched (nor marked modified).

``plan(group)`` is the pure part (no bpy): what to move in one stored group.
"""

from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from . import schema


def plan(group) -> list[tuple[str, str, str, object, bool]]:
    """(old key, nested group, field, value, kept) for every flat add-on 0.1 key in ``group`` (a
    stored scene ``phong`` group, mapping-like); ``kept``: the nested field already holds a value
    (it wins, as extraction reads it), so the old one is only removed."""
    if group is None:
        return []
    out = []
    for old, (where, field) in schema.LEGACY_SCENE_NAMES.items():
        if old not in group:
            continue
        nested = group[where] if where in group else None
        kept = nested is not None and field in nested
        value = schema.read_field(where, field, group[old], f"scene phong.{old}")
        out.append((old, where, field, value, kept))
    return out


def _rna_value(value):
    return value.upper() if isinstance(value, str) else value


def migrate_scene(scene) -> list[str]:
    """Move ``scene``'s flat keys into the nested groups; returns one phrase per moved key."""
    group = schema.stored(scene)
    moves = plan(group)
    said = []
    for old, where, field, value, kept in moves:
        target = getattr(scene.phong, where)
        if not kept:
            setattr(target, field, _rna_value(value))
        shown = schema.ui_label(where, field, dict(schema.fields(where))[field])
        shown = shown if shown == where.title() else f"{where.title()} {shown}"
        now = getattr(target, field)
        now = now.title() if isinstance(now, str) else (tuple(round(x, 4) for x in now) if hasattr(now, "__len__")
                                                         else round(now, 4) if isinstance(now, float) else now)
        said.append(f"{old} -> {shown} ({now})" + (" (the newer value kept)" if kept else ""))
        group = schema.stored(scene)  # writing through RNA may have replaced the group's wrapper
        if old in group:
            del group[old]
    return said


def migrate_all() -> list[str]:
    """Migrate every scene of the open file; returns the note lines (empty: nothing was old)."""
    lines = []
    for scene in bpy.data.scenes:
        if not hasattr(scene, "phong"):
            return lines
        said = migrate_scene(scene)
        if said:
            note = ("Settings saved by add-on 0.1 moved (save the file to keep them): " + "; ".join(said))
            scene.phong.migration_note = note
            lines.append(f"{scene.name}: {note}")
    for line in lines:
        print(f"Phong Compare: {line}")
    return lines


@persistent
def on_load(_dummy=None, *_args):
    try:
        migrate_all()
    except Exception as e:  # noqa: BLE001 - a handler must never stop a file from opening
        print(f"Phong Compare: could not move the old settings: {type(e).__name__}: {e}")


def _on_enable():
    on_load()
    return None  # a one-shot timer


class PHONG_OT_dismiss_note(bpy.types.Operator):
    """Hide the note about settings moved from an older version of the add-on"""

    bl_idname = "phong.dismiss_note"
    bl_label = "Dismiss"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        context.scene.phong.migration_note = ""
        return {"FINISHED"}


classes = (PHONG_OT_dismiss_note,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    if on_load not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(on_load)
    # enabled with a file open (the data is not writable during register): right afterwards
    bpy.app.timers.register(_on_enable, first_interval=0.0)


def unregister():
    if on_load in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(on_load)
    if bpy.app.timers.is_registered(_on_enable):
        bpy.app.timers.unregister(_on_enable)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
