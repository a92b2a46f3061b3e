"""The add-on's preferences: the file guard for the open file, as the batch and extract_scene.py have it.

``Check Files a Scene Reads`` (off by default: the add-on works on the file you opened yourself)
makes Compare first check every file the open .blend reads besides itself (external.py: libraries,
images, caches, import nodes ...) against the file's own folder, ``Allowed Folders`` (any path
prefixes, separated by ';', existing here or not; the batch's and extract_scene.py's
``--allow-dir``) and Blender's own installation. Every existing file elsewhere is refused at once
in one message naming each datablock; a file that does not exist is only a warning.
"""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, StringProperty

from . import external
from .ops_common import UserError


class PHONG_AddonPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    file_guard: BoolProperty(
        name="Check Files a Scene Reads",
        description="Before Compare, refuse a scene that reads an existing file outside its own folder, the allowed "
                    "folders and Blender's installation (the batch's and extract_scene.py's file guard)",
        default=False,
    )
    allow_dirs: StringProperty(
        name="Allowed Folders",
        description="Folders (any path prefixes, separated by ';') the open file may read from besides its own",
        default="",
        subtype="NONE",
    )

    def draw(self, context):
        col = self.layout.column()
        col.prop(self, "file_guard")
        row = col.row()
        row.enabled = self.file_guard
        row.prop(self, "allow_dirs")


def settings(context) -> tuple[bool, list[str]]:
    """(file guard on, allowed folders) from the preferences (off, none when not enabled as an add-on)."""
    addon = context.preferences.addons.get(__package__)
    prefs = getattr(addon, "preferences", None)
    if prefs is None:
        return False, []
    return bool(prefs.file_guard), [d.strip() for d in prefs.allow_dirs.split(";") if d.strip()]


def check_open_file(guard: bool, allow_dirs) -> list[str]:
    """With ``guard``, the open file's reads checked (UserError naming every refusal); the notes
    of the files it names that are missing."""
    if not guard:
        return []
    blend = bpy.data.filepath
    allowed = external.allowed_folders(blend, allow_dirs) if blend else [external.paths.folder(d) for d in allow_dirs]
    try:
        listed = list(external.listed_paths(blend or None)) + external.blend_paths()
        checked = external.check(listed, allowed, blend or "the unsaved file")
    except external.ExternalFileError as e:
        raise UserError(str(e).replace("--allow-dir DIR allows another folder",
                                       "the preference Allowed Folders allows another folder")) from None
    return [f"{who}: {note}" for who, note in checked.notes()]


classes = (PHONG_AddonPreferences,)
