"""Instances realized in extraction and set up in the Phong node setup (extract.py reads the
evaluated depsgraph's object_instances with their world matrices; nodes.py swaps the materials
Geometry Nodes set on instances, nodes_geometry.build_material_swap_group).

Scenes (phong_tools.oracles.blender_scenes.instance_scene): collection instances with rotations,
non-uniform and mirrored scales; instances of instances (a collection holding a collection
instance, instanced twice); Geometry Nodes instances on points, instanced again; and
glTF-Blender-IO's public 22_simple_GN.blend (from the real-world corpus, where it is present).
Each reaches parity with Blender (Cycles) at the thresholds of test_blender_parity.py, like any mesh.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs
from phong_tools.oracles.parity import run_case
from tests.blender.test_blender_parity import CYCLES_AS_IS, CYCLES_EXPLAINED, _check, _save

bpy = bs.bpy
extract, nodes, render_setup, precision = bs.pipeline()

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]
# glTF-Blender-IO's tests/scenes/22_simple_GN.blend (Apache-2.0; corpus/SOURCES.md gives the
# commit): a cube whose Geometry Nodes instance a cone and an ico sphere on its points, each with
# the material a Set Material node inside a node group gives it. Third-party data is not kept in
# git: the file is looked for where the real-world corpus is (corpus/, or PHONG_CORPUS).
GLTF_GN = "gltf-blender-io/22_simple_GN.blend"


def _corpus_file(rel: str) -> Path:
    for base in (os.environ.get("PHONG_CORPUS"), ROOT / "corpus"):
        if base and (Path(base) / rel).is_file():
            return Path(base) / rel
    pytest.skip(f"the public file {rel} is not here (corpus/SOURCES.md says where it comes from; put it in "
                f"corpus/ or set PHONG_CORPUS); the bpy-built instance scenes run without it")


def _gltf_gn(width=96, height=72):
    path = _corpus_file(GLTF_GN)
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = width, height, 100
    return scene


def test_instances_are_the_depsgraph_instances_with_their_matrices():
    scene = bs.instance_scene("nested")
    dg = bpy.context.evaluated_depsgraph_get()
    expected = {}
    for inst in dg.object_instances:
        if inst.object.type == "MESH" and inst.is_instance:
            me = inst.object.to_mesh()
            co = np.array([v.co for v in me.vertices], dtype=np.float64)
            inst.object.to_mesh_clear()
            M = np.array(inst.matrix_world, dtype=np.float64)
            expected.setdefault(inst.object.original.name, []).append(co @ M[:3, :3].T + M[:3, 3])
    core_scene, _ = extract.extract_scene(scene)
    got = {}
    for m in core_scene.meshes:
        if " (instance " in m.name:
            got.setdefault(m.name.split(" (instance ")[0], []).append(m.positions)
    assert sorted(got) == sorted(expected) == ["InnerCube", "OuterBall"]
    for name in expected:  # two instances of each, an instance of an instance among them
        assert len(got[name]) == len(expected[name]) == 2
        for a, b in zip(sorted(got[name], key=lambda p: tuple(p.mean(0))), sorted(expected[name], key=lambda p: tuple(p.mean(0)))):
            assert np.allclose(a, b, atol=1e-6)
    # the inner cube of OuterB: OuterB x InnerInOuter x the cube's own matrix, composed here
    outer_b, inner = bpy.data.objects["OuterB"], bpy.data.objects["InnerInOuter"]
    cube = bpy.data.objects["InnerCube"]
    M = np.array(outer_b.matrix_world) @ np.array(inner.matrix_world) @ np.array(cube.matrix_world)
    centre = M[:3, :3] @ np.zeros(3) + M[:3, 3]
    assert any(np.allclose(p.mean(axis=0), centre, atol=1e-5) for p in got["InnerCube"])


def test_geometry_nodes_instances_keep_their_set_material():
    scene = bs.instance_scene("gn_points")
    core_scene, skipped = extract.extract_scene(scene)
    inst = [m for m in core_scene.meshes if "(instance " in m.name]
    assert len(inst) == 6  # 3 on a row x 2 rows
    names = [core_scene.materials[int(m.material_index[0])].name for m in inst]
    assert set(names) == {"Red"}
    centres = np.array([m.positions.mean(axis=0) for m in inst])
    assert len({tuple(np.round(c, 6)) for c in centres}) == 6


CASES = [("collection", "phong"), ("nested", "phong"), ("gn_points", "phong"), ("gltf_gn", "phong"),
         ("gn_points", "gouraud"), ("gn_points", "flat"), ("gltf_gn", "flat")]
# 22_simple_GN: one pixel where an instance's edge meets another's, which Cycles' 2^-11 px sample
# offset puts on the other surface (the explained render agrees there to float32 rounding)
EDGE_PIXELS = {"gltf_gn": 2, "nested": 2}
# Cycles shades a mesh several objects instance in object space (the explanation reproduces the
# rounding of meshes baked into world space): the explained p99 reaches 0.0018 on the collection
# scenes (max |diff| 5.2e-5, within the untextured limit); Geometry Nodes instances are realized
EXPLAINED_P99 = {"collection": 0.003, "nested": 0.003}


@pytest.mark.parametrize("kind,mode", CASES)
def test_instances_reach_parity_cycles(kind, mode, tmp_path):
    build = _gltf_gn if kind == "gltf_gn" else (lambda: bs.instance_scene(kind))
    case = run_case(kind, False, mode, "CYCLES", tmp_path, build=build)
    raw_limits = CYCLES_AS_IS
    if kind in EDGE_PIXELS:  # the raw maxima come from the edge pixels, counted instead
        im = case["images"]
        both = (im["core"][..., 3] > 0.999) & (im["blender"][..., 3] > 0.999)
        off = int((np.abs(im["core"][..., :3] - im["blender"][..., :3]).max(-1)[both] > CYCLES_AS_IS["max_abs"]).sum())
        assert off <= EDGE_PIXELS[kind], f"{off} pixels beyond {CYCLES_AS_IS['max_abs']}"
        raw_limits = {k: v for k, v in CYCLES_AS_IS.items() if k not in ("max_abs", "de_max")}
    explained_limits = dict(CYCLES_EXPLAINED, de_p99=EXPLAINED_P99.get(kind, CYCLES_EXPLAINED["de_p99"]))
    problems = _check(case, "raw", raw_limits) + _check(case, "explained", explained_limits)
    print(f"{kind} {mode}: {case['raw']['pixels']} px, raw max abs {case['raw']['max_abs']:.2g} ΔE max "
          f"{case['raw']['de_max']:.3g} p99 {case['raw']['de_p99']:.3g}; explained max abs "
          f"{case['explained']['max_abs']:.2g} ΔE max {case['explained']['de_max']:.3g}")
    assert sum(1 for m in case["core_scene"].meshes if "(instance " in m.name) >= 2
    assert case["raw"]["pixels"] > 500
    assert not problems, _save(case, problems)


def test_collection_instances_in_gouraud_are_named_as_lit_at_their_source(tmp_path):
    """Gouraud and flat light each object once in its own modifier, where the object stands, so a
    collection instance elsewhere is not lit where it is shown: the build says so."""
    from phong_compare import pipeline

    scene = bs.instance_scene("collection")
    core_scene, _ = pipeline.extract(scene, shading="gouraud")
    with pipeline.phong_setup(scene, core_scene, "gouraud") as report:
        pass
    assert any(n.startswith("PropsA: its collection instances are lit where their source objects stand")
               for n in report.notes)


def _set_material_object(scene):
    """A cube with no material slot whose own Geometry Nodes give it a material (as files made
    with node-based add-ons have): the slots do not reach that material."""
    mat = bs.material("Painted")
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (0.2, 0.5, 0.9, 1.0)
    tree = bpy.data.node_groups.new("Paint", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    gin, gout = tree.nodes.new("NodeGroupInput"), tree.nodes.new("NodeGroupOutput")
    setm = tree.nodes.new("GeometryNodeSetMaterial")
    setm.inputs["Material"].default_value = mat
    tree.links.new(gin.outputs[0], setm.inputs["Geometry"])
    tree.links.new(setm.outputs["Geometry"], gout.inputs[0])
    bpy.ops.mesh.primitive_cube_add(size=1.2, location=(1.8, 0.5, 0.6))
    ob = bpy.context.active_object
    ob.name = "PaintedCube"
    ob.modifiers.new("Paint", "NODES").node_group = tree
    assert len(ob.material_slots) == 0
    return scene


@pytest.mark.parametrize("kind", ["gn_points", "set_material"])
def test_one_render_lights_what_geometry_nodes_make(kind, tmp_path):
    """The single-render setup (every mode from one render, nodes_aov.py) on objects whose own
    Geometry Nodes make instances or set the material: each mode's image is the separate setup's
    (which realizes and reads the evaluated mesh's materials). They were left unlit (black) in
    the further modes: a public file with a node-made molecule was 8.2 ΔE2000 apart in flat."""
    from phong_compare import pipeline  # noqa: PLC0415

    scene = bs.instance_scene("gn_points")
    if kind == "set_material":
        _set_material_object(scene)
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 64, 48, 100
    core_scene, _ = pipeline.extract(scene)
    modes = ("flat", "gouraud", "phong")
    separate = {m: pipeline.render_phong(scene, core_scene, m, "CYCLES", tmp_path / f"{m}.exr")[0] for m in modes}
    with pipeline.mode_setup(scene, core_scene, modes, surface=True) as setup:
        assert setup.errors == {}
        single = pipeline.render_modes(scene, setup, "CYCLES", tmp_path / "modes.exr")
    assert not [m for ob in scene.objects for m in ob.modifiers if m.name.startswith("PhongCompare")]
    for m in modes:
        a, b = separate[m], single.images[m]
        assert np.array_equal(a[..., 3], b[..., 3]), m
        lit = a[..., 3] > 0.999
        assert a[..., :3][lit].max() > 0.05, m  # the separate render is lit
        # the realized geometry in the combined pass (phong) may round differently from instances
        tol = 0.0 if m != "phong" else 1e-5
        diff = np.abs(a[..., :3] - b[..., :3]).max()
        assert diff <= tol, f"{kind} {m}: the single render differs from the separate one by {diff:.3g}"


def test_what_the_further_modes_leave_unlit_is_named_in_the_files_notes(tmp_path):
    """A beveled curve (a CURVE object: its evaluated mesh gets no geometry nodes) is unlit in
    Blender's Gouraud and flat setups while the core lights it; the batch's run of the file names
    it in the file's notes instead of leaving a parity gap unexplained (a public file's curve
    instances were 1.76 ΔE2000 apart with no word)."""
    from phong_compare import pipeline  # noqa: PLC0415

    scene = bs.instance_scene("gn_points")
    curve = bpy.data.curves.new("Ring", "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = 0.15
    spline = curve.splines.new("POLY")
    spline.points.add(3)
    for k, p in enumerate(spline.points):
        p.co = (math.cos(k * 1.6) - 1.5, math.sin(k * 1.6), 0.5, 1.0)
    spline.use_cyclic_u = True
    ring = bpy.data.objects.new("Ring", curve)
    scene.collection.objects.link(ring)
    blend = tmp_path / "ring.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    out = tmp_path / "out"
    out.mkdir()
    task = {"blend": str(blend), "named": str(blend), "out": str(out), "engines": ["cycles"],
            "shadings": ["flat", "gouraud", "phong"], "resolution": [48, 36], "against": ["nodes"],
            "guard": False, "allow_dirs": []}
    result = pipeline.run_task(task)
    notes = [n for n in result["skipped"] if n[0] == "Ring" and n[1].startswith("node setup: ")]
    assert len(notes) == 2 and {("flat" in n[1], "gouraud" in n[1]) for n in notes} == {(True, False), (False, True)}
    assert all("CURVE object gets no geometry nodes" in n[1] for n in notes), notes


# Smooth meshes under a non-uniform scale. Cycles keeps a mesh that several instances (or
# objects) share in object space, interpolates its normals there and maps the blend by the
# inverse transpose; a mesh used once is mapped into world space first, normal by normal. The
# extraction gives a shared mesh's mapped normals their lengths (Mesh.weighted_normals), whose
# blend is the map of the blend. Measured before: the collection scene with an instance scaled
# (1, 1.3, 0.8) max ΔE 2.0, p99 0.23, also explained; the nested one with (0.8, 0.8, 1.1) 1.1.
SKEWED = ["collection_skewed", "nested_skewed", "linked_skewed", "single_skewed"]


def test_only_shared_meshes_under_a_non_uniform_scale_get_weighted_normals():
    for kind, want in (("linked_skewed", {"BallA": True, "BallB": True}), ("single_skewed", {"BallA": False}),
                       ("linked", {"BallA": False, "BallB": False})):
        core_scene, _ = extract.extract_scene(bs.instance_scene(kind))
        got = {m.name: m.weighted_normals for m in core_scene.meshes if m.name.startswith("Ball")}
        assert got == want, (kind, got)
        for m in core_scene.meshes:
            lengths = np.linalg.norm(m.corner_normals, axis=2)
            assert m.weighted_normals or np.allclose(lengths, 1.0)  # unit unless weighted
    core_scene, _ = extract.extract_scene(bs.instance_scene("collection_skewed"))
    spheres = [m for m in core_scene.meshes if m.name.startswith("PropSphere")]
    assert len(spheres) == 2 and any(m.weighted_normals for m in spheres)


@pytest.mark.parametrize("kind", SKEWED)
def test_smooth_instances_with_a_non_uniform_scale_reach_parity_cycles(kind, tmp_path):
    case = run_case(kind, False, "phong", "CYCLES", tmp_path, build=lambda: bs.instance_scene(kind))
    # The explanation packs a shared mesh's normals octahedrally in world space, where Cycles packs
    # them in object space and maps the rounded normal: nearly, not exactly, the same rounding.
    # Measured explained: max ΔE 0.00504 (collection), p99 0.00165 (linked), 0.00111 (single: the
    # skewed ellipsoid of a mesh used once); raw max abs 0.00122 (linked: the larger, brighter
    # ellipsoids under Cycles' 2^-11 px sample offset, 0.0048 ΔE p99 ... within the as-is p99).
    explained_limits = dict(CYCLES_EXPLAINED, de_max=0.0075, de_p99=0.003)
    raw_limits = dict(CYCLES_AS_IS, max_abs=2e-3) if kind == "linked_skewed" else CYCLES_AS_IS
    if kind.removesuffix("_skewed") in EDGE_PIXELS:
        raw_limits = {k: v for k, v in CYCLES_AS_IS.items() if k not in ("max_abs", "de_max")}
    problems = _check(case, "raw", raw_limits) + _check(case, "explained", explained_limits)
    print(f"{kind}: {case['raw']['pixels']} px, raw max abs {case['raw']['max_abs']:.2g} ΔE max "
          f"{case['raw']['de_max']:.3g} p99 {case['raw']['de_p99']:.3g}; explained max abs "
          f"{case['explained']['max_abs']:.2g} ΔE max {case['explained']['de_max']:.3g}")
    assert case["raw"]["pixels"] > 500
    assert not problems, _save(case, problems)
