"""Phong Compare: render a scene with the textbook Phong model and with Blender, and compare.

Installs as a Blender 4.2+ extension (blender_manifest.toml; ``bl_info`` is then ignored) or as
a legacy add-on in Blender 3.4 to 4.1 (``bl_info``). Only relative imports, so the package
works under any name (``bl_ext.user_default.phong_compare``, ``phong_compare``). The modules
register in the order below, and unregister in reverse:

- preferences: the file guard for the open file (Check Files a Scene Reads, Allowed Folders);
- properties: Material/Light/Scene ``phong`` PropertyGroups (from schema.py);
- migrate: settings of add-on 0.1 moved where the panels show them when a file opens;
- ops_materials: Build Phong Nodes, Restore Original Materials;
- ops_render: Render Core Image, Render Blender Image;
- ops_compare: Compare (modal, Esc cancels), Show Image, Flip Core / Blender;
- ops_fit: Fit Phong to Blender (the material's Phong values fitted to Blender's own shading);
- ops_ladder: Run Ladder, what each approximation costs on the open scene (ladder.py);
- panels: the 3D View sidebar's Phong tab, the Properties-editor panels, the Image Editor header.
- engine: the render engine "Phong (course)" (F12 and the viewport's Rendered mode by phong_core);
- jit_warmup: Compile Compiled Backend, and with a window the same job started on enable (numba's
  loops compiled on a thread with a progress line, so the first render does not wait for them).
"""

bl_info = {
    "name": "Phong Compare",
    "author": "phong-compare contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D View > Sidebar > Phong; Properties > Render, Material and Light tabs > Phong",
    "description": "Render with the textbook Phong model and with Blender, compare in CIEDE2000",
    "category": "Render",
}

import bpy  # noqa: E402

from . import engine, jit_warmup, migrate, ops_compare, ops_fit, ops_ladder, ops_materials, ops_render, panels, preferences, properties  # noqa: E402

MODULES = (preferences, properties, migrate, ops_materials, ops_render, ops_compare, ops_fit, ops_ladder, panels, engine, jit_warmup)


def _classes(module):
    return getattr(module, "classes", ())


def register():
    for module in MODULES:
        if hasattr(module, "register"):
            module.register()
        else:
            for cls in _classes(module):
                bpy.utils.register_class(cls)
    if not bpy.app.background:  # a window's Blender: its GPU backend is running and can be asked
        from . import gpu_backend  # noqa: PLC0415

        note = gpu_backend.in_blender_note()
        if note:
            print(f"Phong Compare: {note}")
        # the first Compare should not wait for colour-science's import (a timer)
        from .core import warm_up  # noqa: PLC0415

        warm_up()
        jit_warmup.start_with_ui()  # numba's loops compiled (or loaded) on a thread, with progress


def unregister():
    for module in reversed(MODULES):
        if hasattr(module, "unregister"):
            module.unregister()
        else:
            for cls in reversed(_classes(module)):
                bpy.utils.unregister_class(cls)
