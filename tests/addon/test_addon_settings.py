"""One source of truth for every setting, on every bundled scene (bpy module, no window).

Each file of blend_scenes/ is opened with the add-on registered, so its load_post handler
(migrate.py) moves the flat keys of add-on 0.1 (``shading_mode`` in 07, 08, 09, 26; ``fog_*`` in
18-20; ``two_sided`` in 27) into ``scene.phong.shading`` / ``scene.phong.fog``. The panels are then drawn into a
recording layout (every ``prop`` / ``prop_enum`` they call, with the value it shows), and the
values shown must equal

- what the scene generator (phong_tools/scenes/) meant the file to hold: its ``Stage.phong``
  call, recorded with a stand-in stage, the rest the schema's defaults;
- the core scene Compare renders (comparison.extract_scene) and the engine's F12
  (pipeline.extract): the same records, read by the extraction.

tests/addon/test_addon_blender34.py checks the same in Debian's Blender 3.4 (``blender -b``).
"""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import pytest

bpy = pytest.importorskip("bpy")

from phong_tools.scenes.registry import SCENES  # noqa: E402
from tests.support.helpers import registered_addon  # noqa: E402

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "blend_scenes"
LEGACY = {"07_shading_spheres", "08_shading_suzanne", "09_gouraud_missed_highlight", "26_hard_ngons_concave",
          "18_fog_linear", "19_fog_exp", "20_fog_exp2", "27_hard_open_mesh_inside"}


@pytest.fixture(scope="module")
def addon():
    with registered_addon() as phong_compare:
        yield phong_compare
    bpy.ops.wm.read_homefile(use_empty=True)


def generator_settings(spec) -> dict:
    """The scene settings the generator gives ``spec`` (its Stage.phong call)."""
    stage = mock.MagicMock()
    spec.build(stage)
    calls = [c.kwargs for c in stage.phong.call_args_list]
    return calls[0] if calls else {}


def _core(value):
    return value.lower() if isinstance(value, str) else tuple(value) if hasattr(value, "__len__") else value


def _close(a, b) -> bool:
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(float(a) - float(b)) <= 1e-6 * max(1.0, abs(float(b)))
    return a == b


def check_scene(spec, seen: dict, offered_modes: set) -> None:
    """``seen``: settings_child.observe of the bundled file of ``spec`` (values the core's)."""
    from phong_compare import schema  # noqa: PLC0415

    assert "error" not in seen, seen
    assert seen["legacy_left"] == [], seen["legacy_left"]
    assert bool(seen["note"]) == (spec.name in LEGACY), seen["note"]
    shown, meant, checked = seen["shown"], generator_settings(spec), 0
    for kind in ("shading", "fog"):
        want = {**schema.defaults(kind), **meant.get(kind, {})}
        for name, _fs in schema.fields(kind):
            path = f"phong.{kind}.{name}"
            if path not in shown:
                continue  # not drawn for this mode (fog start with exp fog, the flat convention)
            value = shown[path]
            assert _close(value, _core(want[name])), (path, value, want[name])
            for used in ("compare", "engine"):
                assert _close(value, seen[used][kind][name]), (used, path, value, seen[used][kind][name])
            checked += 1
    assert "phong.shading.mode" in shown and "phong.fog.mode" in shown
    assert checked >= 8, shown
    offered = shown.get("phong.shading.mode:offered")
    got = {k.lower() for k, on in offered.items() if on} if offered else {"flat", "gouraud", "phong"}
    assert got == offered_modes, offered
    if "phong.shading.flat:offered" in shown:  # Blender's faces are polygons: no provoking vertex
        assert shown["phong.shading.flat:offered"] == {"CENTROID": True, "PROVOKING": False}


@pytest.mark.parametrize("spec", SCENES, ids=lambda s: s.name)
def test_panel_shows_what_compare_and_the_engine_use(addon, spec):
    from tests.support import settings_child  # noqa: PLC0415

    check_scene(spec, settings_child.observe(str(LIBRARY / f"{spec.name}.blend")), {"flat", "gouraud", "phong"})


def test_an_old_file_is_migrated_once_and_saved_in_the_new_layout(addon, tmp_path):
    from phong_compare import migrate, schema  # noqa: PLC0415

    bpy.ops.wm.open_mainfile(filepath=str(LIBRARY / "18_fog_linear.blend"))
    scene = bpy.context.scene
    note = scene.phong.migration_note
    assert "fog_start -> Fog Start (3.0)" in note and "fog_mode -> Fog (Linear)" in note, note
    assert migrate.migrate_all() == []  # nothing old is left to move
    saved = tmp_path / "fog.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(saved))
    bpy.ops.wm.open_mainfile(filepath=str(saved))
    scene = bpy.context.scene
    assert scene.phong.fog.mode == "LINEAR" and scene.phong.fog.end == pytest.approx(30.0)
    assert not any(k in schema.stored(scene) for k in schema.LEGACY_SCENE_NAMES)
    bpy.ops.phong.dismiss_note()
    assert scene.phong.migration_note == ""


def test_where_a_file_holds_both_the_nested_value_wins(addon):
    from phong_compare import migrate, schema  # noqa: PLC0415

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.phong.shading.mode = "FLAT"
    group = schema.stored(scene)
    group["shading_mode"] = 1  # gouraud, flat: an older value left beside the newer one
    assert schema.read_id(scene, "scene")["shading"]["mode"] == "flat"  # what extraction reads
    said = migrate.migrate_scene(scene)
    assert said == ["shading_mode -> Shading (Flat) (the newer value kept)"]
    assert scene.phong.shading.mode == "FLAT" and "shading_mode" not in schema.stored(scene)


def test_ticking_use_phong_keeps_the_mapped_values(addon):
    from phong_compare import extract, live  # noqa: PLC0415

    bpy.ops.wm.open_mainfile(filepath=str(LIBRARY / "29_plain_principled.blend"))
    mat = next(m for m in bpy.data.materials if m.users and m.node_tree is not None)
    mapped = live.material_values(mat)  # what the panel shows while unticked
    mat.phong.use_phong = True
    ticked = extract._material(mat, "phong")[0]
    for name in live.COEFFICIENTS:
        assert _close(_core(getattr(ticked, name)), _core(getattr(mapped, name))), name
    # values set by hand are kept when the box is unticked and ticked again
    mat.phong.shininess = 7.0
    mat.phong.use_phong = False
    mat.phong.use_phong = True
    assert mat.phong.shininess == pytest.approx(7.0)


def _descriptions():
    """(where, label, description as Blender holds it) of every Phong property and operator."""
    import phong_compare  # noqa: PLC0415

    scene = bpy.context.scene
    groups = [scene.phong, scene.phong.shading, scene.phong.fog]
    groups += [bpy.data.materials.new("Tooltip").phong, bpy.data.lights.new("Tooltip", "SPOT").phong]
    for g in groups:
        for p in g.bl_rna.properties:
            if p.identifier not in {"rna_type", "name"}:
                yield f"{g.bl_rna.identifier}.{p.identifier}", p.name, p.description
    for module in phong_compare.MODULES:
        for cls in getattr(module, "classes", ()):
            if issubclass(cls, bpy.types.Operator):
                ns, name = cls.bl_idname.split(".")
                yield cls.bl_idname, cls.bl_label, getattr(getattr(bpy.ops, ns), name).get_rna_type().description


def test_every_tooltip_is_whole_and_names_its_symbol(addon):
    import inspect  # noqa: PLC0415
    import re  # noqa: PLC0415

    import phong_compare  # noqa: PLC0415
    from phong_compare import schema  # noqa: PLC0415

    bpy.ops.wm.read_homefile(use_empty=True)
    seen = list(_descriptions())
    assert len(seen) > 40
    for where, label, text in seen:
        assert len(text.encode()) <= schema.DESCRIPTION_MAX, (where, len(text.encode()), text)
        if where.startswith("PHONG_PG_") and not where.startswith("PHONG_PG_scene.") or "(" in label:
            assert len(text) >= 20, (where, text)  # 'Kl.' was all kl said
        symbol = re.search(r"\((\w+)\)$", label)
        if symbol:  # 'Linear (kl)': the tooltip starts with the symbol and says its role
            assert text.startswith(f"{symbol.group(1)}:"), (where, text)
    # the operators' tooltips are their docstrings as written, not cut
    for module in phong_compare.MODULES:
        for cls in getattr(module, "classes", ()):
            if issubclass(cls, bpy.types.Operator):
                ns, name = cls.bl_idname.split(".")
                held = getattr(getattr(bpy.ops, ns), name).get_rna_type().description
                assert held == " ".join(inspect.cleandoc(cls.__doc__).split()), cls.bl_idname


def test_blender_image_background_is_the_world_colour_as_in_the_core_image(addon):
    """Render Core Image and Render Blender Image on a bundled scene (160x90): where neither
    covers a pixel, both hold the world colour the extraction reads (Blender's film is
    transparent for the comparison, which left RGB 0 there: a darker background)."""
    import numpy as np  # noqa: PLC0415

    from phong_compare import extract, images  # noqa: PLC0415

    bpy.ops.wm.open_mainfile(filepath=str(LIBRARY / "11_light_point.blend"))
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 160, 90, 100
    world = np.asarray(extract._world(scene.world)[0], dtype=np.float32)
    assert world.max() > 0  # a scene whose background is not black
    assert bpy.ops.phong.render_core() == {"FINISHED"} and bpy.ops.phong.render_blender() == {"FINISHED"}
    core, blender = (images.pixels(bpy.data.images[n]) for n in (images.CORE, images.BLENDER))
    empty = (core[..., 3] == 0) & (blender[..., 3] == 0)
    assert empty.sum() > 100
    assert np.abs(core[empty][:, :3] - world).max() < 1e-6
    assert np.abs(blender[empty][:, :3] - world).max() < 1e-6
