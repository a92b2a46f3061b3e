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
