"""The settings the Phong panels show, and those Compare and the engine use, per bundled scene.

Imported by tests/addon/test_addon_settings.py (bpy module, in the test's process) and run as a
script by a real Blender (Debian's 3.4, Python 3.11: nothing newer here) for
tests/addon/test_addon_blender34.py:

    blender -b --factory-startup --python-exit-code 1 -P tests/support/settings_child.py -- OUT.json FILE...

The add-on is imported from this checkout (addon/ and the repository root on sys.path) and
registered; each FILE is opened (the add-on's load_post handler runs, as in the GUI); the panels
are drawn into a ``Recorder`` (every ``prop`` / ``prop_enum`` they call, with the value shown and,
for buttons of one enum item, whether the button is enabled); the scene is extracted as Compare
(comparison.extract_scene) and the engine's F12 (pipeline.extract) do. The JSON holds what was
observed, never what was expected.
"""

import json
import os
import runpy
import sys
from unittest import mock

import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Recorder:
    """A stand-in for a UILayout: every property drawn, with its data path and value."""

    def __init__(self, shown, parent_enabled=True):
        self.shown, self.parent_enabled = shown, parent_enabled
        self.enabled, self.active = True, True

    def _child(self, *_a, **_k):
        return Recorder(self.shown, self.parent_enabled and self.enabled)

    row = column = split = box = _child

    def prop(self, data, name, **_kw):
        self.shown[f"{data.path_from_id()}.{name}"] = plain(getattr(data, name))

    def prop_enum(self, data, name, value, **_kw):
        path = f"{data.path_from_id()}.{name}"
        self.shown[path] = plain(getattr(data, name))
        self.shown.setdefault(f"{path}:offered", {})[value] = self.parent_enabled and self.enabled

    def label(self, **_kw):
        pass

    def operator(self, *_a, **_kw):
        return mock.MagicMock()

    def separator(self, *_a, **_kw):
        pass

    def template_list(self, *_a, **_kw):
        pass


class Drawing:
    """A real UILayout that records as ``Recorder`` does: each ``prop`` / ``prop_enum`` the panel
    calls, with the value it draws and whether an enum button is enabled (its layout and every
    layout above it), then draws it into Blender's layout. With Blender's UI the panels' draw
    functions get one of these (tests/support/addon_blender_walk.py), so the values recorded are
    those of the panel on screen."""

    NESTED = ("row", "column", "split", "box", "column_flow", "grid_flow")

    def __init__(self, shown, layout, parents=()):
        self.__dict__.update(shown=shown, _layout=layout, _parents=parents)

    def __getattr__(self, name):
        attr = getattr(self._layout, name)
        if name in self.NESTED:
            return lambda *a, **k: Drawing(self.shown, attr(*a, **k), (*self._parents, self._layout))
        return attr

    def __setattr__(self, name, value):
        setattr(self._layout, name, value)

    def prop(self, data, name, **kw):
        self.shown[f"{data.path_from_id()}.{name}"] = plain(getattr(data, name))
        return self._layout.prop(data, name, **kw)

    def prop_enum(self, data, name, value, **kw):
        path = f"{data.path_from_id()}.{name}"
        self.shown[path] = plain(getattr(data, name))
        self.shown.setdefault(f"{path}:offered", {})[value] = all(lay.enabled for lay in (*self._parents, self._layout))
        return self._layout.prop_enum(data, name, value, **kw)


def plain(value):
    """A JSON value: enum items as the core's lower-case names, vectors as lists."""
    if isinstance(value, str):
        return value.lower()
    if hasattr(value, "__len__"):
        return [float(v) for v in value]
    return value


def record(value):
    """A core record's fields as JSON values."""
    import dataclasses

    return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}


def drawn_settings(scene):
    """{data path: value} of every property the Lighting Model, Fog and workflow panels draw."""
    from phong_compare import panels

    shown = {}
    context = mock.MagicMock(scene=scene, region=None, preferences=bpy.context.preferences)
    for draw in (panels.draw_workflow, panels.draw_model, panels.draw_fog):
        draw(Recorder(shown), context)
    return shown


def observe(path):
    """What one bundled file shows and renders with, after opening it."""
    from phong_compare import comparison, pipeline, schema

    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    stored = schema.stored(scene)
    compare_scene = comparison.extract_scene(scene)[0]
    engine_scene = pipeline.extract(scene)[0]
    return {
        "legacy_left": sorted(k for k in (stored.keys() if stored is not None else ()) if k in schema.LEGACY_SCENE_NAMES),
        "note": scene.phong.migration_note,
        "shown": drawn_settings(scene),
        "compare": {k: record(getattr(compare_scene, k)) for k in ("shading", "fog")},
        "engine": {k: record(getattr(engine_scene, k)) for k in ("shading", "fog")},
    }


def main():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    out, files = args[0], args[1:]
    # the checkout importable in a Blender executable: the project's one bootstrap
    runpy.run_path(os.path.join(ROOT, "scripts", "blender_bootstrap.py"))
    import phong_compare

    phong_compare.register()
    report = {"blender": list(bpy.app.version), "files": {}}
    for path in files:
        try:
            report["files"][os.path.basename(path)] = observe(path)
        except Exception as e:  # noqa: BLE001 - reported, the test fails on it
            report["files"][os.path.basename(path)] = {"error": f"{type(e).__name__}: {e}"}
    with open(out, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
