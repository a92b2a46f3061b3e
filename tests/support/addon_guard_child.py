"""Child script (the project's Python with bpy): the add-on's file guard preference on an open file.

    python addon_guard_child.py ADDON_PARENT BLEND ALLOW_DIRS

Enables the add-on from ADDON_PARENT, opens BLEND, switches the preference on and runs Compare
(refused before rendering when the file reads outside), then sets Allowed Folders to ALLOW_DIRS
and checks again; prints one JSON line "RESULT {...}".
"""

import json
import sys

addon_parent, blend, allow_dirs = sys.argv[-3:]
sys.path.append(addon_parent)

import bpy  # noqa: E402, I001 - first: it makes Blender's own modules (addon_utils) importable
import addon_utils  # noqa: E402

bpy.ops.wm.open_mainfile(filepath=blend)
addon_utils.enable("phong_compare", default_set=True, handle_error=None)
from phong_compare import preferences  # noqa: E402

prefs = bpy.context.preferences.addons["phong_compare"].preferences
out = {"off": preferences.check_open_file(*preferences.settings(bpy.context))}
prefs.file_guard = True
try:
    out["compare"] = sorted(bpy.ops.phong.compare())
except RuntimeError as e:  # the operator's ERROR report, as bpy.ops raises it in the background
    out["compare_error"] = str(e)
prefs.allow_dirs = allow_dirs
out["notes"] = preferences.check_open_file(*preferences.settings(bpy.context))
print("RESULT " + json.dumps(out))
