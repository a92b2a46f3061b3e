"""What Blender draws that the core does not model (unmodelled.py): a scene built here with one
of each feature is scanned, each feature named with its kind and objects; the deterministic
render switches off depth of field and a volume-only object, the isolating one mutes a volume
inside a surface, and as saved keeps them (render_setup.py)."""

from __future__ import annotations

import bpy as _bpy  # noqa: F401 - the bpy module (tests/conftest.py chose its GPU backend)
import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs

bpy = bs.bpy
extract, _, render_setup, _ = bs.pipeline()
from phong_compare import unmodelled  # noqa: E402 - after bs.pipeline() put the add-on on the path

pytestmark = pytest.mark.blender


def _material(name, build):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    tree = mat.node_tree
    bsdf = next(n for n in tree.nodes if n.type == "BSDF_PRINCIPLED")
    out = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL")
    build(tree, bsdf, out)
    return mat


def _mesh(name, mat=None, location=(0, 0, 0)):
    bpy.ops.mesh.primitive_cube_add(location=location)
    ob = bpy.context.active_object
    ob.name = name
    if mat is not None:
        ob.data.materials.append(mat)
    return ob


def _scene():
    sc = bs.reset()
    cam_data = bpy.data.cameras.new("Cam")
    cam_data.dof.use_dof = True
    cam = bpy.data.objects.new("Cam", cam_data)
    sc.collection.objects.link(cam)
    sc.camera = cam

    def textured(tree, bsdf, out):
        tex = tree.nodes.new("ShaderNodeTexChecker")
        tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])

    def foggy(tree, bsdf, out):
        vol = tree.nodes.new("ShaderNodeVolumePrincipled")
        tree.links.new(vol.outputs[0], out.inputs["Volume"])
        for lk in list(out.inputs["Surface"].links):
            tree.links.remove(lk)

    def glass_with_fog(tree, bsdf, out):
        bsdf.inputs["Transmission Weight" if "Transmission Weight" in bsdf.inputs else "Transmission"].default_value = 1.0
        vol = tree.nodes.new("ShaderNodeVolumeAbsorption")
        tree.links.new(vol.outputs[0], out.inputs["Volume"])

    _mesh("Checkered", _material("Checker", textured))
    fog = _mesh("Fog", _material("Fog", foggy), (3, 0, 0))
    glass = _mesh("Glass", _material("Glass", glass_with_fog), (-3, 0, 0))
    area = bpy.data.lights.new("Area", "AREA")
    sc.collection.objects.link(bpy.data.objects.new("Area", area))
    sc.view_settings.exposure = 1.0
    return sc, cam, fog, glass


def test_each_feature_is_named_with_its_objects():
    sc, cam, fog, glass = _scene()
    found = {(f["kind"], f["name"]): f for f in unmodelled.scan(sc)}
    kinds = {k for k, _ in found}
    assert {"depth_of_field", "texture", "object_volume", "transmission", "area_light", "view_transform"} <= kinds
    assert found[("texture", "material 'Checker'")]["objects"] == ["Checkered"]
    assert found[("object_volume", "object 'Fog'")]["runs"] == {"nodes": "switched off", "isolated": "switched off",
                                                                "as-is": "in picture"}
    assert found[("object_volume", "material 'Glass'")]["runs"]["isolated"] == "switched off"
    assert found[("transmission", "material 'Glass'")]["objects"] == ["Glass"]
    assert unmodelled.volume_only(fog) and not unmodelled.volume_only(glass)


def test_the_renders_switch_off_what_they_can():
    sc, cam, fog, glass = _scene()
    vol_link = glass.active_material.node_tree.nodes["Material Output"].inputs["Volume"].links[0]
    with render_setup.deterministic_settings(sc, "CYCLES"):
        assert not cam.data.dof.use_dof and fog.hide_render
        assert not vol_link.is_muted  # the Phong node setup replaces the materials anyway
    assert cam.data.dof.use_dof and not fog.hide_render  # given back
    with render_setup.applied(sc, render_setup.native_settings_list(sc, "CYCLES")):
        assert not cam.data.dof.use_dof and fog.hide_render and vol_link.is_muted
    assert not vol_link.is_muted
    with render_setup.applied(sc, render_setup.native_settings_list(sc, "CYCLES", as_is=True)):
        assert cam.data.dof.use_dof and not fog.hide_render and not vol_link.is_muted


def test_an_osl_script_node_is_named_and_the_renders_shade_with_svm():
    """A file saved with Cycles' Open Shading Language and a script node on a colour input: the
    scan names the script (the core cannot run it); the deterministic and isolating renders
    switch OSL off (Cycles writes no AOVs under it), as saved keeps it."""
    sc = bs.reset()

    def scripted(tree, bsdf, out):
        script = tree.nodes.new("ShaderNodeScript")
        script.name = "Wood.osl"
        script.mode = "INTERNAL"
        script.outputs.new("NodeSocketColor", "Out")  # the socket a compiled script declares
        tree.links.new(script.outputs["Out"], bsdf.inputs["Base Color"])

    _mesh("Carved", _material("Carved", scripted))
    sc.cycles.shading_system = True
    found = {(f["kind"], f["name"]): f for f in unmodelled.scan(sc)}
    shader = found[("shader", "material 'Carved'")]
    assert "Open Shading Language" in shader["detail"] and "Wood.osl" in shader["detail"]
    assert shader["objects"] == ["Carved"] and shader["runs"]["as-is"] == "in picture"
    for settings in (render_setup.native_settings_list(sc, "CYCLES"), None):
        with (render_setup.applied(sc, settings) if settings else render_setup.deterministic_settings(sc, "CYCLES")):
            assert sc.cycles.shading_system is False
        assert sc.cycles.shading_system is True
    with render_setup.applied(sc, render_setup.native_settings_list(sc, "CYCLES", as_is=True)):
        assert sc.cycles.shading_system is True


def _fog_in_front():
    """A red cube behind a volume-only cube that covers part of it, lit by a sun."""
    sc = bs.reset()
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 36, 100
    bs.camera(sc, location=(0.0, -6.0, 0.0), target=(0.0, 0.0, 0.0))
    bpy.ops.mesh.primitive_cube_add(location=(0, 2, 0), size=2.0)
    bpy.context.active_object.data.materials.append(bs.material("Red", base_colour=(0.8, 0.2, 0.1)))

    def foggy(tree, bsdf, out):
        vol = tree.nodes.new("ShaderNodeVolumePrincipled")
        tree.links.new(vol.outputs[0], out.inputs["Volume"])
        for lk in list(out.inputs["Surface"].links):
            tree.links.remove(lk)

    bpy.ops.mesh.primitive_cube_add(location=(0.8, 0, 0), size=1.5)
    fog = bpy.context.active_object
    fog.name = "Fog"
    fog.data.materials.append(_material("FogVolume", foggy))
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sc.collection.objects.link(sun)
    sun.rotation_euler = (0.6, 0.3, 0.0)
    return sc


@pytest.mark.parametrize("engine", ["CYCLES", "BLENDER_EEVEE"])
def test_a_volume_only_object_is_left_out_of_the_core_and_hidden_under_the_node_setup(engine, tmp_path):
    """A public course scene's fog box (a cube whose material has only a Volume): the core drew
    it as a black surface while Cycles' node-setup render hid it (15% of the pixels covered on
    one side only), and under EEVEE the node setup gave it a Phong surface, so it was no longer
    volume-only and stayed in Blender's picture too, hiding what stands behind it. The
    extraction leaves it out with a note, the node setup leaves its material alone, and the
    deterministic render hides it: both images show the red cube through where it stands."""
    from phong_tools.oracles.parity import run_case

    case = run_case("fog-box", False, "flat", engine, tmp_path, 64, 36, build=_fog_in_front)
    core_scene = case["core_scene"]
    assert [m.name for m in core_scene.meshes] == ["Cube"]
    assert_same_coverage_and_shading(case, more_than=200)
    assert bpy.data.objects["Fog"].active_material.name == "FogVolume"  # given back untouched


def assert_same_coverage_and_shading(case, more_than: int) -> None:
    """The core's and Blender's images of a parity case cover the same pixels, more than
    ``more_than`` of them, and shade them within 0.02."""
    core, blender = case["images"]["core"], case["images"]["blender"]
    covered_core, covered_blender = core[..., 3] > 0.5, blender[..., 3] > 0.5
    assert covered_core.sum() > more_than
    assert (covered_core != covered_blender).sum() == 0
    both = covered_core & covered_blender
    assert np.abs(core[both, :3] - blender[both, :3]).max() < 0.02


def _catcher_and_holdout():
    """A white cube marked shadow catcher, a black cube and a cube marked holdout, under a sun
    marked shadow catcher too (as the lights of public files saved by 2.9x-3.x come)."""
    sc = bs.reset()
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 36, 100
    bs.camera(sc, location=(0.0, -8.0, 0.0), target=(0.0, 0.0, 0.0))
    for name, x, colour in (("White", -2.2, (0.8, 0.8, 0.8)), ("Black", 0.0, (0.0, 0.0, 0.0)),
                            ("Hole", 2.2, (0.3, 0.5, 0.8))):
        bpy.ops.mesh.primitive_cube_add(location=(x, 0, 0), size=1.6)
        ob = bpy.context.active_object
        ob.name = name
        ob.data.materials.append(bs.material(name, base_colour=colour))
    bpy.data.objects["Hole"].is_holdout = True
    bpy.data.objects["White"].is_shadow_catcher = True
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sc.collection.objects.link(sun)
    sun.rotation_euler = (0.6, 0.3, 0.0)
    sun.is_shadow_catcher = True
    return sc


def test_holdout_and_shadow_catcher_are_named_and_switched_off():
    sc = _catcher_and_holdout()
    found = {f["name"]: f for f in unmodelled.scan(sc) if f["kind"] == "holdout"}
    # the sun's flag changes nothing (files saved by 2.9x-3.x bring lights flagged): not named
    assert sorted(found) == ["object 'Hole'", "object 'White'"]
    assert found["object 'Hole'"]["objects"] == ["Hole"] and "holdout" in found["object 'Hole'"]["detail"]
    assert found["object 'White'"]["runs"] == {"nodes": "switched off", "isolated": "switched off",
                                               "as-is": "in picture"}
    assert "shadow catcher" in found["object 'White'"]["detail"]
    hole, white = bpy.data.objects["Hole"], bpy.data.objects["White"]
    with render_setup.deterministic_settings(sc, "CYCLES"):
        assert not hole.is_holdout and not white.is_shadow_catcher
    assert hole.is_holdout and white.is_shadow_catcher  # given back
    with render_setup.applied(sc, render_setup.native_settings_list(sc, "CYCLES")):
        assert not hole.is_holdout and not white.is_shadow_catcher
    with render_setup.applied(sc, render_setup.native_settings_list(sc, "CYCLES", as_is=True)):
        assert hole.is_holdout and white.is_shadow_catcher


@pytest.mark.parametrize("engine", ["CYCLES", "BLENDER_EEVEE"])
def test_a_holdout_and_a_shadow_catcher_leave_the_node_setup_comparable(engine, tmp_path):
    """A holdout is a hole where the core draws a surface (both engines); a Cycles shadow
    catcher draws only the shadows it catches. The deterministic render switches both off:
    Blender's coverage is the core's, and the shading the same."""
    from phong_tools.oracles.parity import run_case

    case = run_case("catcher", False, "flat", engine, tmp_path, 64, 36, build=_catcher_and_holdout)
    assert_same_coverage_and_shading(case, more_than=300)


def test_backface_culling_is_named_and_switched_off_in_the_isolating_render(tmp_path):
    """A public tetra3d example: a room whose material has back-face culling, seen from outside
    with a light inside. EEVEE left out the wall facing away from the camera and showed the lit
    inside; Cycles and the core draw that wall's back (unlit): EEVEE's native runs were 39
    ΔE2000 mean apart with nothing named. Here: a plane seen from behind, lit from the front."""
    import phong_core
    from phong_compare import renders

    sc = bs.reset()
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 36, 100
    bs.camera(sc, location=(0.0, -6.0, 0.0), target=(0.0, 0.0, 0.0))
    bpy.ops.mesh.primitive_plane_add(size=3.0, rotation=(-1.5708, 0.0, 0.0))  # its normal: +y, away
    wall = bpy.context.active_object
    mat = bs.material("Culled")  # an Emission (EEVEE compiles it in seconds): coverage is what is tested
    tree = mat.node_tree
    tree.nodes.remove(tree.nodes["Principled BSDF"])
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(emission.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    mat.use_backface_culling = True
    wall.data.materials.append(mat)
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    sc.collection.objects.link(lamp)
    lamp.location = (0.0, 3.0, 0.0)
    found = [f for f in unmodelled.scan(sc) if f["kind"] == "backface_culling"]
    assert [(f["name"], f["objects"]) for f in found] == [("material 'Culled'", [wall.name])]
    assert found[0]["runs"] == {"nodes": "no effect", "isolated": "switched off", "as-is": "in picture"}
    core_scene, _ = extract.extract_scene(sc, mapping_only=True)
    core_cover = phong_core.render(core_scene).rgba[..., 3] > 0.5
    assert core_cover.sum() > 100
    saved, _, _ = renders.render_native(sc, "BLENDER_EEVEE", tmp_path / "saved.exr", as_is=True)
    isolated, _, _ = renders.render_native(sc, "BLENDER_EEVEE", tmp_path / "isolated.exr")
    assert not (saved[..., 3] > 0.5).any()  # EEVEE as saved: the wall is culled
    assert ((isolated[..., 3] > 0.5) != core_cover).sum() == 0  # isolating: drawn, as the core draws it
    assert mat.use_backface_culling  # given back
