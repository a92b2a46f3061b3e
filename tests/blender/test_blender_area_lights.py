"""Area lights as a grid of point lights (extract._area_light, mapping.area_grid; docs/blender-mapping.md).

- closed forms: the grid's cells and its share of the power;
- extraction: every grid point is the light's matrix applied to its cell centre, the points
  share the power (P colour / pi^2 in all), disks and ellipses stay inside their outline, and the
  grid grows with the light's size as the scene sees it;
- the scene's budget of grid points: several near area lights share it, each grid scaled down;
- parity: the Phong node setup builds the same lights, so core and Blender (Cycles) agree at the
  thresholds of the other lights (test_blender_parity.py's), a near light's 8 x 8 grid included,
  whose Build stays small (one light node group instance per grid point, nodes_equation) and
  renders exactly as the setup that copies every node per light;
- against Cycles' own area light (a Lambert plane under square, disk and rectangle lights): the
  grid is an approximation, measured here and in docs/blender-mapping.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs
from phong_tools.oracles.parity import run_case
from tests.blender.test_blender_parity import CYCLES_AS_IS, CYCLES_EXPLAINED, _check, _save

bpy = bs.bpy
extract, nodes, render_setup, precision = bs.pipeline()
from phong_compare import mapping, nodes_equation, pipeline  # noqa: E402

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]


# ----------------------------------------------------------------------------- closed forms
def test_grid_cells_are_equal_and_centred():
    sq = np.array(mapping.area_grid("SQUARE", 2.0, 9.0, 2, 2))  # size_y ignored for a square
    assert sorted(map(tuple, sq)) == [(-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5)]
    rect = np.array(mapping.area_grid("RECTANGLE", 3.0, 1.0, 3, 1))
    assert np.allclose(rect, [(-1.0, 0.0), (0.0, 0.0), (1.0, 0.0)])
    disk = np.array(mapping.area_grid("DISK", 2.0, 2.0, 4, 4))
    assert np.all(np.hypot(disk[:, 0], disk[:, 1]) < 1.0) and np.allclose(disk.mean(axis=0), 0.0, atol=1e-12)
    # the concentric map keeps areas: a cell's centre lies at the radius that halves its ring's area
    # for the inner ring of a 2 x 2 grid: the 4 points at r = 1/2 of the unit-radius disk
    assert np.allclose(np.hypot(*np.array(mapping.area_grid("DISK", 2.0, 2.0, 2, 2)).T), 0.5)
    ell = np.array(mapping.area_grid("ELLIPSE", 1.0, 3.0, 2, 4))
    assert np.all((ell[:, 0] / 0.5) ** 2 + (ell[:, 1] / 1.5) ** 2 < 1.0)


def test_grid_side_follows_the_angle_the_light_subtends():
    assert mapping.area_grid_side(0.1, 4.0) == 1
    assert mapping.area_grid_side(2.0, 4.0) == 2  # 2 / (4 x 0.25)
    assert mapping.area_grid_side(2.0, 1.0) == 8  # 8 cells of 0.25 rad
    assert mapping.area_grid_side(50.0, 1.0) == mapping.AREA_MAX_SIDE
    assert mapping.area_grid_side(1.0, 0.0) == mapping.AREA_MAX_SIDE  # touching the scene


def test_points_share_the_power():
    # the flux P of a Lambert emitter: intensity P cos / pi, over n points, and the 1 / pi of Kd
    one = mapping.area_intensity(100.0, (1.0, 0.5, 0.0), 1)
    assert one == pytest.approx((100 / math.pi ** 2, 50 / math.pi ** 2, 0.0))
    assert mapping.area_intensity(100.0, (1.0, 0.5, 0.0), 16)[0] * 16 == pytest.approx(one[0])


def test_budget_scales_every_grid_by_one_factor():
    assert mapping.area_grid_budget([(8, 8)], 64) == [(8, 8)]  # within the budget: the light's own grid
    assert mapping.area_grid_budget([(3, 2), (1, 1)], 7) == [(3, 2), (1, 1)]
    # four 8 x 8 grids in 64 points: sqrt(64 / 256) = 1/2 of every side
    assert mapping.area_grid_budget([(8, 8)] * 4, 64) == [(4, 4)] * 4
    # two 8 x 8 grids in 64: the largest s with 2 s^2 <= 64 is 5
    assert mapping.area_grid_budget([(8, 8), (8, 8)], 64) == [(5, 5), (5, 5)]
    # an 8 x 2 rectangle and a 4 x 4 square in 16: the factor 7/8 gives 7 x 1 and 3 x 3 (16 points);
    # every larger one, up to 1, the full 8 x 2 and 4 x 4 (32)
    assert mapping.area_grid_budget([(8, 2), (4, 4)], 16) == [(7, 1), (3, 3)]
    # more lights than the budget: one point each, never none
    assert mapping.area_grid_budget([(2, 2)] * 5, 3) == [(1, 1)] * 5


# ----------------------------------------------------------------------------- extraction
@pytest.mark.parametrize("shape,size,size_y", [("SQUARE", 2.0, 2.0), ("RECTANGLE", 3.0, 1.0), ("DISK", 2.5, 2.5),
                                               ("ELLIPSE", 1.0, 3.0)])
def test_extracted_grid_is_the_light_transformed(shape, size, size_y):
    from mathutils import Matrix

    scene = bs.reset()
    bs.camera(scene)
    bs.plane("Ground", 4.0, (0.0, 0.0, 0.0))
    lamp = bs.light(scene, "area", "Panel", location=(0.5, -1.0, 2.0), target=(0.0, 0.3, 0.0), shape=shape,
                    size=size, size_y=size_y, energy=250.0, color=(1.0, 0.5, 0.25))
    lamp.scale = (1.5, 0.5, 1.0)
    bpy.context.view_layer.update()
    M = np.array(lamp.matrix_world)
    core_scene, skipped = extract.extract_scene(scene)
    lights = core_scene.lights
    n = len(lights)
    assert n > 1 and all(lt.type == "spot" and lt.spot_cutoff == 90.0 and lt.spot_exponent == 1.0 for lt in lights)
    assert [lt.name for lt in lights] == [f"Panel (area grid {k} of {n})" for k in range(1, n + 1)]
    assert "approximated by a grid" in dict(skipped)["Panel"]
    # local positions back from the world ones, with Blender's own inverse matrix
    inv = np.array(Matrix(M.tolist()).inverted())
    local = np.array([inv[:3, :3] @ lt.position + inv[:3, 3] for lt in lights])
    assert np.allclose(local[:, 2], 0.0, atol=1e-6)  # mathutils works in float32
    sx, sy = (size, size) if shape in ("SQUARE", "DISK") else (size, size_y)
    if shape in ("DISK", "ELLIPSE"):
        assert np.all((local[:, 0] / (sx / 2)) ** 2 + (local[:, 1] / (sy / 2)) ** 2 < 1.0)
    else:
        assert np.all(np.abs(local[:, 0]) < sx / 2) and np.all(np.abs(local[:, 1]) < sy / 2)
    assert np.allclose(local[:, :2].mean(axis=0), 0.0, atol=1e-6)
    z = M[:3, 2] / np.linalg.norm(M[:3, 2])
    assert all(np.allclose(lt.direction, -z) for lt in lights)
    total = np.sum([lt.diffuse for lt in lights], axis=0)
    assert total == pytest.approx(250.0 * np.array([1.0, 0.5, 0.25]) / math.pi ** 2)
    # further from the scene: fewer points
    lamp.location = (0.5, -1.0, 40.0)
    far, _ = extract.extract_scene(scene)
    assert len(far.lights) < n


def test_phong_values_are_shared_and_portals_skipped():
    scene = bs.reset()
    bs.camera(scene)
    bs.plane("Ground", 4.0, (0.0, 0.0, 0.0))
    bs.light(scene, "area", "Panel", location=(0.0, 0.0, 1.0), size=2.0,
             phong=dict(ambient=(0.1, 0.1, 0.1), diffuse=(0.8, 0.8, 0.8), specular=(1.0, 1.0, 1.0),
                        constant_attenuation=1.0, linear_attenuation=0.5, quadratic_attenuation=0.0))
    portal = bs.light(scene, "area", "Portal", location=(0.0, 0.0, 3.0))
    portal.data.cycles.is_portal = True
    core_scene, skipped = extract.extract_scene(scene)
    n = len(core_scene.lights)
    assert n > 1 and all(lt.name.startswith("Panel ") for lt in core_scene.lights)
    assert np.sum([lt.diffuse for lt in core_scene.lights], axis=0) == pytest.approx([0.8] * 3)
    assert np.sum([lt.ambient for lt in core_scene.lights], axis=0) == pytest.approx([0.1] * 3)
    assert {(lt.constant_attenuation, lt.linear_attenuation) for lt in core_scene.lights} == {(1.0, 0.5)}
    assert "portal" in dict(skipped)["Portal"]


def test_near_area_lights_share_the_budget():
    scene = bs.reset()
    bs.camera(scene)
    bs.plane("Ground", 4.0, (0.0, 0.0, 0.0))
    panels = [(-1.0, -1.0, 300.0), (1.0, -1.0, 100.0), (-1.0, 1.0, 100.0), (1.0, 1.0, 100.0)]
    for k, (x, y, watts) in enumerate(panels):
        bs.light(scene, "area", f"Panel{k}", location=(x, y, 0.3), target=(x, y, 0.0), size=2.0, energy=watts)
    core_scene, skipped = extract.extract_scene(scene)
    notes = dict(skipped)
    per_light = {f"Panel{k}": [lt for lt in core_scene.lights if lt.name.startswith(f"Panel{k} ")] for k in range(4)}
    # each wants 8 x 8 (2 / (0.3 x 0.25) cells per side, at most 8); four share the 64 points: 4 x 4 each
    assert [len(v) for v in per_light.values()] == [16] * 4 and len(core_scene.lights) <= mapping.AREA_POINT_BUDGET
    for k, (_, _, watts) in enumerate(panels):
        note = notes[f"Panel{k}"]
        assert "grid of 4 x 4 point lights" in note and "8 x 8 for its size" in note and "budget of 64" in note
        # the light's power is shared among the points it gets: P / pi^2 in all
        assert np.sum([lt.diffuse for lt in per_light[f"Panel{k}"]], axis=0) == pytest.approx([watts / math.pi ** 2] * 3)
    # one near light alone keeps its 8 x 8 grid, and its note names no budget
    for k in range(1, 4):
        bpy.data.objects.remove(bpy.data.objects[f"Panel{k}"])
    core_scene, skipped = extract.extract_scene(scene)
    assert len(core_scene.lights) == 64 and "budget" not in dict(skipped)["Panel0"]


# ----------------------------------------------------------------------------- parity with the node setup
@pytest.mark.parametrize("mode,kind", [("phong", k) for k in bs.AREA_LIGHTS] + [("gouraud", "area_disk"),
                                                                               ("flat", "area_rectangle")])
def test_area_light_parity_cycles(mode, kind, tmp_path):
    case = run_case(kind, False, mode, "CYCLES", tmp_path)
    problems = _check(case, "raw", CYCLES_AS_IS) + _check(case, "explained", CYCLES_EXPLAINED)
    print(f"{kind} {mode}: raw max abs {case['raw']['max_abs']:.2g} ΔE max {case['raw']['de_max']:.3g} "
          f"p99 {case['raw']['de_p99']:.3g}; explained max abs {case['explained']['max_abs']:.2g} "
          f"ΔE max {case['explained']['de_max']:.3g}")
    assert case["raw"]["pixels"] > 2000
    assert not problems, _save(case, problems)


def _near_panel():
    """The parity scene under a 3 x 3 square light 1.6 above the origin: 8 x 8 grid points.
    60 W keeps the values in the range of the other parity scenes (at most about 1.5)."""
    scene = bs.parity_scene("area_square", False, 96, 72)
    lamp = bpy.data.objects["Lamp"]
    bs.look_at(lamp, (0.0, -0.5, 1.6), (0.0, 0.0, 0.0))
    lamp.data.size, lamp.data.energy = 3.0, 60.0
    return scene


@pytest.mark.parametrize("mode", ["phong", "gouraud"])
def test_near_area_light_builds_small_and_keeps_parity(mode, tmp_path):
    import time

    scene = _near_panel()
    core_scene, _ = pipeline.extract(scene, shading=mode)
    n = len(core_scene.lights)
    assert n == 64
    t = time.perf_counter()
    report = nodes.build_phong_nodes(scene, core_scene, mode=mode, live=mode == "phong")  # live: the Build button
    seconds = time.perf_counter() - t
    light_groups = {g.name: len(g.nodes) for g in bpy.data.node_groups if g.get(nodes_equation.LIGHT_GROUP_KEY)}
    trees = {k: v for k, v in report.node_groups.items() if k not in light_groups}
    print(f"{mode}: {n} grid points, build {seconds:.2f} s, {sum(report.node_groups.values())} nodes: {report.node_groups}")
    # a copy of the equation per light was 30 to 40 nodes per light and tree (3275 nodes per-pixel,
    # 7553 Gouraud on this scene, 44 s and 130 s); now one group node per light and tree
    assert light_groups and all(v <= 40 for v in light_groups.values())
    assert all(v <= n + 80 for v in trees.values()), trees
    instances = [nd for g in bpy.data.node_groups if g.name in trees for nd in g.nodes
                 if nd.type == "GROUP" and nd.node_tree.name in light_groups]
    assert len(instances) == n * len(trees)
    assert seconds < 20.0  # 0.5 s per-pixel, 1.5 s Gouraud when measured, alone on the machine
    nodes.restore_original_materials(scene)
    assert not any(g.get(nodes_equation.LIGHT_GROUP_KEY) for g in bpy.data.node_groups)
    # and the same thresholds as every other light against the core
    case = run_case("area_near", False, mode, "CYCLES", tmp_path, build=_near_panel)
    problems = _check(case, "raw", CYCLES_AS_IS) + _check(case, "explained", CYCLES_EXPLAINED)
    print(f"near {mode}: raw max abs {case['raw']['max_abs']:.2g} ΔE max {case['raw']['de_max']:.3g}; "
          f"explained max abs {case['explained']['max_abs']:.2g} ΔE max {case['explained']['de_max']:.3g}")
    assert case["raw"]["pixels"] > 2000
    assert not problems, _save(case, problems)


@pytest.mark.parametrize("mode", ["phong", "flat"])
def test_light_groups_render_as_the_copied_nodes(mode, tmp_path, monkeypatch):
    """The same setup with a copy of the equation per light (no light groups) and with the
    light groups: Cycles renders the same pixels, bit for bit."""
    scene = bs.parity_scene("area_disk", False, 64, 48)
    core_scene, _ = pipeline.extract(scene, shading=mode)
    assert len(core_scene.lights) >= nodes_equation.GROUP_MIN_LIGHTS
    images, counts = [], []
    for min_lights in (10 ** 9, nodes_equation.GROUP_MIN_LIGHTS):
        monkeypatch.setattr(nodes_equation, "GROUP_MIN_LIGHTS", min_lights)
        with pipeline.phong_setup(scene, core_scene, mode) as report:
            images.append(pipeline.render(scene, "CYCLES", tmp_path / f"{mode}_{min_lights}.exr")[0])
        counts.append(sum(report.node_groups.values()))
    print(f"{mode}: {len(core_scene.lights)} lights, {counts[0]} nodes copied, {counts[1]} with light groups")
    assert counts[1] < counts[0] / 2
    assert images[0][..., 3].min() < 0.5 < images[0][..., 3].max()  # the scene is in view
    assert np.array_equal(images[0], images[1])


@pytest.mark.parametrize("mode", ["flat", "gouraud"])
def test_objects_alike_share_one_geometry_group(mode, tmp_path, monkeypatch):
    """Objects with the same slots, normals domain and UV map share one geometry group (it reads
    its object's transform from Self Object): the same pixels, bit for bit, as a group per
    object, one group per kind of object (a file with 13 objects under 57 grid lights: 8 groups,
    its setup 27 -> 11 s)."""
    from phong_compare import nodes_geometry  # noqa: PLC0415

    scene = bs.parity_scene("area_disk", False, 64, 48)
    core_scene, _ = pipeline.extract(scene, shading=mode)
    meshes = [ob for ob in scene.objects if ob.type == "MESH"]
    alike = {(tuple(s.material.name for s in ob.material_slots), nodes_geometry.evaluated_normals_domain(ob),
              nodes_geometry.render_uv_map(ob)) for ob in meshes}
    assert len(alike) < len(meshes)  # the scene has objects alike (the same material on flat meshes)
    images, groups = [], []
    for share in (False, True):
        if not share:
            monkeypatch.setattr(nodes_geometry, "group_key", lambda *a: object())
        else:
            monkeypatch.undo()
        with pipeline.phong_setup(scene, core_scene, mode):
            images.append(pipeline.render(scene, "CYCLES", tmp_path / f"{mode}_{share}.exr")[0])
            groups.append({m.node_group.name for ob in meshes for m in ob.modifiers
                           if m.type == "NODES" and m.node_group is not None
                           and m.node_group.name.startswith(f"PhongCompare {mode.title()}")})
    assert len(groups[0]) == len(meshes) and len(groups[1]) == len(alike), groups
    assert images[0][..., 3].min() < 0.5 < images[0][..., 3].max()  # the scene is in view
    assert np.array_equal(images[0], images[1])


# ----------------------------------------------------------------------------- against Cycles' area light
W, H = 64, 48


def _lambert(colour):
    mat = bs.material("Lambert")
    tree = mat.node_tree
    tree.nodes.clear()
    d = tree.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = tuple(colour) + (1.0,)
    d.inputs["Roughness"].default_value = 0.0
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(d.outputs[0], out.inputs["Surface"])
    return mat


def _plane_under(shape, size, size_y):
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = W, H
    bs.camera(scene, location=(0.0, -7.0, 5.0), target=(0.0, 0.0, 0.0), lens=35)
    bs.plane("Ground", 8.0, (0.0, 0.0, 0.0), mat=_lambert((0.8, 0.8, 0.8)))
    bs.light(scene, "area", "Panel", location=(0.5, 0.0, 1.5), target=(0.5, 0.3, 0.0), shape=shape, size=size,
             size_y=size_y, energy=200.0)
    return scene


def _relative(core, cyc):
    cov = (core[..., 3] > 0.999) & (cyc[..., 3] > 0.999)
    a, b = core[..., :3][cov], cyc[..., :3][cov]
    return np.abs(a - b).max(-1) / np.maximum(b.max(-1), 1e-6), a.sum() / b.sum()


@pytest.mark.parametrize("shape,size", [("SQUARE", 2.0), ("DISK", 1.0), ("RECTANGLE", 3.0)])
def test_grid_is_close_to_cycles_area_light(shape, size, monkeypatch):
    """A Lambert plane 1.5 below the light, Cycles direct light only (256 samples; no shadow can
    fall). Measured (docs/blender-mapping.md, 2048 samples): the grid within 0.5-1.1% mean and
    2.5% max of Cycles, a single point at the centre 3-46% mean. Limits about 2x above."""
    import phong_core

    scene = _plane_under(shape, size, size / 3)
    core_scene, _ = extract.extract_scene(scene)
    core = phong_core.render(core_scene).rgba
    with render_setup.deterministic_settings(scene, "CYCLES"):
        scene.cycles.samples = 256
        cyc = render_setup.render_blender(scene, "CYCLES", ROOT / "out" / "test-blender" / f"area_{shape}.exr")[0]
    rel, ratio = _relative(core, cyc)
    monkeypatch.setattr(mapping, "area_grid_side", lambda *a, **k: 1)
    one, _ = _relative(phong_core.render(extract.extract_scene(scene)[0]).rgba, cyc)
    print(f"{shape} {size}: {len(core_scene.lights)} points, total ratio {ratio:.4f}, |diff| / value mean "
          f"{rel.mean():.4f} max {rel.max():.4f}; one point: mean {one.mean():.4f} max {one.max():.4f}")
    assert abs(ratio - 1.0) < 3e-3  # the power convention: P / (pi A) radiance, one-sided
    assert rel.mean() < 0.02 and rel.max() < 0.05
    assert one.mean() > 3 * rel.mean()  # the grid is what brings it close
