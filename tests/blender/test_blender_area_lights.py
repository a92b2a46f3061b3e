"""Area lights as a grid of point lights (extract._area_light, mapping.area_grid; docs/blender-mapping.md).

- closed forms: the grid's cells and its share of the power;
- extraction: every grid point is the light's matrix applied to its cell centre, the points
  share the power (P colour / pi^2 in all), disks and ellipses stay inside their outline, and the
  grid grows with the light's size as the scene sees it;
- parity: the Phong node setup builds the same lights, so core and Blender (Cycles) agree at the
  thresholds of the other lights (test_blender_parity.py's);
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
from phong_compare import mapping  # noqa: E402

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
