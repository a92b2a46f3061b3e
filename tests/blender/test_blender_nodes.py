"""The Phong node setup (nodes*.py): non-destructive, live, minimal, and right for the options
the parity matrix does not vary (one-sided lighting, Blinn, infinite viewer, clamping,
orthographic camera). Images are compared with the core render of a fresh extraction, with
Cycles' rounding reproduced (precision.emulate), so a wrong setup shows as a large error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

bpy = bs.bpy
extract, nodes, render_setup, precision = bs.pipeline()

pytestmark = pytest.mark.blender

EXPLAINED_MAX_ABS = 6e-5  # as in test_blender_parity.py (Cycles, explained)


def _compare_with_core(scene, mode, name, tmp_path, core_scene=None):
    import phong_core

    if core_scene is None:
        nodes.restore_original_materials(scene)
        core_scene, _ = extract.extract_scene(scene, shading=mode)
        nodes.build_phong_nodes(scene, core_scene, mode=mode)
    blender, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / f"{name}.exr")
    core = phong_core.render(precision.emulate(core_scene, "CYCLES", mode)).rgba
    both = (core[..., 3] > 0.999) & (blender[..., 3] > 0.999)
    mismatch = int(((core[..., 3] > 0.5) != (blender[..., 3] > 0.5)).sum())
    err = float(np.abs(core[..., :3] - blender[..., :3])[both].max())
    return core, blender, both, err, mismatch


def _assert_close(name, core, blender, both, err, mismatch, limit=EXPLAINED_MAX_ABS):
    if err > limit or mismatch:
        d = save_failure(name, core, blender, both)
        pytest.fail(f"{name}: max |diff| {err:.3g} (limit {limit}), coverage mismatch {mismatch} px; images {d}")


# ----------------------------------------------------------------------------- non-destructive
def _fingerprint():
    """Everything the build may touch, read back through bpy."""
    def tree(t):
        if t is None:
            return None
        return (sorted((n.name, n.bl_idname, tuple((s.name, repr(getattr(s, "default_value", None))) for s in n.inputs))
                       for n in t.nodes),
                sorted((l.from_node.name, l.from_socket.identifier, l.to_node.name, l.to_socket.identifier)
                       for l in t.links))
    return {
        "materials": sorted((m.name, m.users, tree(m.node_tree)) for m in bpy.data.materials),
        "groups": sorted(g.name for g in bpy.data.node_groups),
        "objects": sorted((o.name, tuple((s.link, s.material.name if s.material else None) for s in o.material_slots),
                           tuple((md.name, md.type) for md in o.modifiers), tuple(o.keys()))
                          for o in bpy.data.objects),
        "meshes": sorted((me.name, tuple(m.name if m else None for m in me.materials)) for me in bpy.data.meshes),
    }


def _user_scene():
    scene = bs.parity_scene("point", fog=True)
    # an object with no material, a slot linked to the object, a mesh shared by two objects
    bs.uv_sphere("Bare", 12, 6, (1.8, 1.0, 0.6), 0.4)
    shared = bpy.data.objects["Sphere"].copy()
    shared.name = "SharedMesh"
    shared.location = (-2.0, 2.0, 1.0)
    scene.collection.objects.link(shared)
    cube = bpy.data.objects["MirroredCube"]
    cube.material_slots[0].link = "OBJECT"
    cube.material_slots[0].material = bpy.data.materials["Red"]
    # a user tree with more than the default nodes
    red = bpy.data.materials["Red"]
    tex = red.node_tree.nodes.new("ShaderNodeTexNoise")
    red.node_tree.links.new(tex.outputs[0], red.node_tree.nodes["Principled BSDF"].inputs["Roughness"])
    return scene


@pytest.mark.parametrize("mode", ("phong", "gouraud", "flat"))
def test_build_then_restore_puts_everything_back(mode):
    scene = _user_scene()
    before = _fingerprint()
    originals = {m.name: m for m in bpy.data.materials}
    report = nodes.build_phong_nodes(scene, mode=mode)
    assert report.mode == mode and report.materials and "Bare" in report.objects
    for ob in scene.objects:
        for slot in ob.material_slots:
            if slot.material is not None:
                assert slot.material.get("phong_compare_generated"), f"{ob.name}: slot kept {slot.material.name}"
    for m in originals.values():
        assert m.users >= 1, f"{m.name} would be lost on save"  # referenced by its generated copy
    # the user's trees are untouched while the Phong setup is active
    assert len(bpy.data.materials["Red"].node_tree.nodes) == len(before_tree_nodes(before, "Red"))
    if mode != "phong":
        assert all(any(md.name == nodes.MODIFIER for md in bpy.data.objects[n].modifiers) for n in report.objects)
    again = nodes.build_phong_nodes(scene, mode=mode)  # rebuilding restores first: no pile-up
    assert sorted(again.materials) == sorted(report.materials)
    assert len([m for m in bpy.data.materials if m.get("phong_compare_generated")]) == len(report.materials)
    rep = nodes.restore_original_materials(scene)
    assert rep.slots_restored > 0 and rep.slots_removed == 1
    assert _fingerprint() == before
    assert nodes.restore_original_materials(scene).slots_restored == 0  # idempotent


def before_tree_nodes(fp, name):
    return next(t for n, _, t in fp["materials"] if n == name)[0]


# ----------------------------------------------------------------------------- live updates
@pytest.mark.parametrize("mode", ("phong", "gouraud"))
def test_moving_the_light_and_camera_changes_the_next_render(mode, tmp_path):
    scene = bs.parity_scene("spot", fog=False)
    core_scene, _ = extract.extract_scene(scene, shading=mode)
    nodes.build_phong_nodes(scene, core_scene, mode=mode)
    first, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / "first.exr")
    lamp = bpy.data.objects["Lamp"]
    bs.look_at(lamp, (1.5, -3.5, 3.5), (0.5, 0.0, -0.8))
    if mode == "gouraud":
        bs.look_at(scene.camera, (0.5, -6.5, 3.0), (0.0, 0.0, 0.2))
    bpy.context.view_layer.update()
    # no rebuild: render again, then compare with the core's render of the moved scene
    moved_core, _ = extract.extract_scene(scene, shading=mode)
    assert moved_core.lights[0].position != core_scene.lights[0].position
    core, blender, both, err, mismatch = _compare_with_core(scene, mode, f"live_{mode}", tmp_path, moved_core)
    changed = np.abs(blender[..., :3] - first[..., :3]).max()
    assert changed > 0.05, "the render did not change after moving the light"
    _assert_close(f"live_{mode}", core, blender, both, err, mismatch)


# ----------------------------------------------------------------------------- only what is needed
def _generated_nodes():
    trees = [g for g in bpy.data.node_groups if g.get("phong_compare_generated")]
    trees += [m.node_tree for m in bpy.data.materials if m.get("phong_compare_generated")]
    return [(n.bl_idname, getattr(n, "operation", "")) for t in trees for n in t.nodes]


def test_plan_builds_only_needed_nodes():
    scene = bs.parity_scene("point", fog=False)
    nodes.build_phong_nodes(scene, mode="phong")
    ids = _generated_nodes()
    assert ("ShaderNodeCameraData", "") not in ids  # no fog, no fog nodes
    powers = sum(1 for i in ids if i == ("ShaderNodeMath", "POWER"))
    assert powers == 1  # one light, one specular term (Grey has Ks = 0: its group has none)
    groups = {g.name for g in bpy.data.node_groups if g.get("phong_compare_generated")}
    assert groups == {"PhongCompare Phong", "PhongCompare Phong (no specular)"}
    # no specular light at all: no POWER node anywhere
    nodes.restore_original_materials(scene)
    bpy.data.objects["Lamp"].data["phong"]["specular"] = (0.0, 0.0, 0.0)
    nodes.build_phong_nodes(scene, mode="phong")
    assert ("ShaderNodeMath", "POWER") not in _generated_nodes()
    # fog on: one fog group reading View Z Depth
    nodes.restore_original_materials(scene)
    scene["phong"]["fog"]["mode"] = "exp"
    nodes.build_phong_nodes(scene, mode="gouraud")
    fog = bpy.data.node_groups["PhongCompare Fog"]
    cam = next(n for n in fog.nodes if n.bl_idname == "ShaderNodeCameraData")
    assert cam.outputs["View Z Depth"].is_linked and not cam.outputs["View Distance"].is_linked
    # a light the core's plan culls (negligible) gets no nodes either
    nodes.restore_original_materials(scene)
    scene["phong"]["fog"]["mode"] = "off"
    bs.light(scene, "point", "Faint", location=(0.0, 0.0, 50.0),
             phong=dict(diffuse=(1e-6, 1e-6, 1e-6), specular=(0.0, 0.0, 0.0)))
    report = nodes.build_phong_nodes(scene, mode="phong")
    labels = {n.label for g in bpy.data.node_groups if g.get("phong_compare_generated") for n in g.nodes}
    assert not any(l.startswith("Faint") for l in labels) and "Faint" in report.lights_live


# ----------------------------------------------------------------------------- options
OPTION_CASES = {
    "one_sided": dict(shading=dict(two_sided=False)),
    "blinn_infinite_viewer": dict(shading=dict(specular="blinn", viewer="infinite")),
}


@pytest.mark.parametrize("mode", ("phong", "gouraud", "flat"))
@pytest.mark.parametrize("option", list(OPTION_CASES))
def test_shading_options_match_the_core(option, mode, tmp_path):
    scene = bs.parity_scene("point", fog=False)
    scene["phong"].update(OPTION_CASES[option])
    core, blender, both, err, mismatch = _compare_with_core(scene, mode, f"{option}_{mode}", tmp_path)
    _assert_close(f"option_{option}_{mode}", core, blender, both, err, mismatch)


@pytest.mark.parametrize("mode", ("phong", "gouraud"))
def test_clamped_colours_and_separate_specular(mode, tmp_path):
    from dataclasses import replace

    scene = bs.parity_scene("point", fog=False)
    bpy.data.objects["Lamp"].data["phong"]["diffuse"] = (3.0, 3.0, 3.0)  # saturate
    core_scene, _ = extract.extract_scene(scene, shading=mode)
    core_scene = core_scene.with_shading(clamp_vertex_colors=True, separate_specular=True)
    nodes.build_phong_nodes(scene, core_scene, mode=mode)
    core, blender, both, err, mismatch = _compare_with_core(scene, mode, f"clamp_{mode}", tmp_path, core_scene)
    assert blender[..., :3][both].max() <= 1.0 + 1e-6
    assert (blender[..., :3][both] > 0.999).any()  # something saturated
    _assert_close(f"clamp_{mode}", core, blender, both, err, mismatch)


def test_orthographic_camera(tmp_path):
    scene = bs.parity_scene("directional", fog=True)
    scene.camera.data.type = "ORTHO"
    scene.camera.data.ortho_scale = 6.0
    for mode in ("phong", "gouraud"):
        core, blender, both, err, mismatch = _compare_with_core(scene, mode, f"ortho_{mode}", tmp_path)
        _assert_close(f"ortho_{mode}", core, blender, both, err, mismatch)


def test_unsupported_options_are_refused_clearly():
    scene = bs.parity_scene("point", fog=False)
    core_scene, _ = extract.extract_scene(scene)
    with pytest.raises(ValueError, match="provoking vertex"):
        nodes.build_phong_nodes(scene, core_scene.with_shading(flat="provoking"), mode="flat")
    with pytest.raises(ValueError, match="screen-space"):
        nodes.build_phong_nodes(scene, core_scene.with_shading(interpolation="screen"), mode="phong")
    with pytest.raises(ValueError, match="not one of"):
        nodes.build_phong_nodes(scene, core_scene, mode="toon")
    assert not [m for m in bpy.data.materials if m.get("phong_compare_generated")]
