"""The ladder's area_grid rung (addon/phong_compare/ladder.py): Blender's soft area light replaced
by the core's grid of point lights, so that step has a measured cost of its own.

- the rung renders the core's grid: Cycles' render of the rung against the core's render of the
  same scene (default mapping, a Lambert plane under a square area light) at the parity
  thresholds of the other lights (test_blender_parity.py's);
- the step it measures is the grid's error: Blender's area light (the file as saved, converged)
  over the grid (the rung alone), pixel by pixel, against the closed form of both irradiances
  (a uniform Lambertian rectangle seen from a point of a parallel plane; the sum over the grid's
  points);
- the scene is given back (no object left over, the area light shown again); a file without area
  lights skips the rung with its reason, and the point-lights rung says where area lights go.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs
from tests.blender.test_blender_area_lights import _lambert, _plane_under
from tests.blender.test_blender_parity import CYCLES_AS_IS

bpy = bs.bpy
pytestmark = pytest.mark.blender


def _modules():
    from phong_compare import extract, ladder, mapping  # noqa: PLC0415

    return extract, ladder, mapping


def _load(path):
    with np.load(path) as f:
        return f["rgba"]


def _covered(*images):
    return np.logical_and.reduce([im[..., 3] > 0.999 for im in images])


def test_area_grid_rung_is_the_cores_grid_at_parity(tmp_path):
    import phong_core  # noqa: PLC0415
    from phong_core.compare import compare  # noqa: PLC0415

    extract, ladder, _ = _modules()
    sc = _plane_under("SQUARE", 1.0, 1.0)  # 1.5 above the plane: a 3 x 3 grid
    sc.render.engine = "CYCLES"
    sc.cycles.samples = 8
    panel = bpy.data.objects["Panel"]
    names = {ob.name for ob in bpy.data.objects}
    out = ladder.render_ladder(sc, "CYCLES", tmp_path / "ladder", samples=8, only={"isolated", "area_grid"})
    by = {r["key"]: r for r in out["rungs"]}
    assert by["area_grid"]["status"] == "rendered"
    core_scene, _ = extract.extract_scene(sc, mapping_only=True)
    grid_lights = [light for light in core_scene.lights if extract.AREA_GRID in light.name]
    assert by["area_grid"]["grid"] == [{"light": "Panel", "points": len(grid_lights),
                                        "note": by["area_grid"]["grid"][0]["note"]}]
    assert len(grid_lights) == 9 and "3 x 3" in by["area_grid"]["grid"][0]["note"]
    # the scene given back: no grid light left, the area light rendered again
    assert {ob.name for ob in bpy.data.objects} == names and not panel.hide_render
    assert not any(light.name.startswith("Panel.") for light in bpy.data.lights)

    grid = _load(by["area_grid"]["files"]["seed0"])
    core = phong_core.render(core_scene).rgba
    cov = _covered(grid, core)
    assert cov.sum() > 0.5 * cov.size
    a, b = grid[..., :3][cov], core[..., :3][cov]
    rel = float((np.abs(a - b).max(-1) / np.maximum(b.max(-1), 1e-3)).max())
    de = compare(grid, core, "Linear Rec.709").delta_e2000
    print(f"area_grid rung vs core: max |diff| / value {rel:.2e}, dE2000 p99 {de['p99']:.4f} max {de['max']:.4f}")
    assert rel < CYCLES_AS_IS["max_abs"]  # the parity limit, taken relative to the value (up to 6 here)
    assert de["max"] < CYCLES_AS_IS["de_max"] and de["p99"] < CYCLES_AS_IS["de_p99"]
    # the grid's own noise floor: tiny lights, one sample per light, are as exact as point lights
    seed1 = _load(by["area_grid"]["files"]["seed1"])
    assert compare(grid, seed1, "Linear Rec.709").delta_e2000["max"] < 0.02
    # and the rung differs from the isolating render of the true area light (the step is there)
    iso = _load(by["isolated"]["files"]["seed0"])
    assert compare(iso, grid, "Linear Rec.709").delta_e2000["mean"] > 0.05


def _rect_factor(x, y, x0, x1, y0, y1, h):
    """Form factor from a point (x, y) of a plane to a parallel rectangle [x0, x1] x [y0, y1] at
    height h (uniform Lambertian emitter): the corner formula, odd in each argument, summed with
    signs (inclusion and exclusion)."""
    def f(X, Y):
        a, b = np.sqrt(1 + X * X), np.sqrt(1 + Y * Y)
        return (X / a * np.arctan(Y / a) + Y / b * np.arctan(X / b)) / (2 * math.pi)

    X0, X1, Y0, Y1 = (x0 - x) / h, (x1 - x) / h, (y0 - y) / h, (y1 - y) / h
    return f(X1, Y1) - f(X0, Y1) - f(X1, Y0) + f(X0, Y0)


def _surface_points(sc, width, height):
    """World points on the plane z = 0 seen by each pixel centre (NaN where the ray misses it)."""
    cam = sc.camera
    frame = [cam.matrix_world @ v for v in cam.data.view_frame(scene=sc)]  # tr, br, bl, tl
    tr, br, bl, tl = (np.array(v) for v in frame)
    origin = np.array(cam.matrix_world.translation)
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height  # row 0 at the top
    top = tl[None] + u[:, None] * (tr - tl)[None]
    bottom = bl[None] + u[:, None] * (br - bl)[None]
    pts = top[None] + v[:, None, None] * (bottom - top)[None]  # (H, W, 3)
    d = pts - origin
    t = -origin[2] / d[..., 2]
    hit = origin + t[..., None] * d
    hit[t <= 0] = np.nan
    return hit


def test_area_grid_step_is_the_grids_error_in_closed_form(tmp_path, monkeypatch):
    """A square light of side 2 facing down 1 above a Lambert plane, its grid held at 2 x 2 (the
    core's extraction asked for it through mapping.area_grid_side): the step is large here (the
    closed form: the area light 0.87 to 1.11 times the grid). Blender's area light (the file as saved, 512 samples, direct
    light only: nothing else to see) over the grid (the rung alone) equals the closed-form ratio
    of the two irradiances, pixel by pixel."""
    extract, ladder, mapping = _modules()
    monkeypatch.setattr(mapping, "area_grid_side", lambda *a, **k: 2)
    sc = bs.reset()
    w, h = 64, 36
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = w, h, 100
    sc.render.engine = "CYCLES"
    sc.cycles.samples = 512
    sc.cycles.max_bounces = 0
    sc.cycles.pixel_filter_type, sc.cycles.filter_width = "BOX", 0.01  # one point per pixel centre
    bs.camera(sc, location=(0.0, -4.0, 3.0), target=(0.0, 0.0, 0.0), lens=30)
    bs.plane("Ground", 8.0, (0.0, 0.0, 0.0), mat=_lambert((0.8, 0.8, 0.8)))
    side, height = 2.0, 1.0
    bs.light(sc, "area", "Panel", location=(0.0, 0.0, height), target=(0.0, 0.0, 0.0), shape="SQUARE", size=side,
             energy=100.0)
    out = ladder.render_ladder(sc, "CYCLES", tmp_path / "ladder", samples=512, only={"area_grid"})
    by = {r["key"]: r for r in out["rungs"]}
    assert by["area_grid"]["grid"][0]["points"] == 4
    area, grid = _load(by["as_saved"]["files"]["seed0"]), _load(by["area_grid"]["files"]["alone"])

    hit = _surface_points(sc, w, h)
    x, y = hit[..., 0], hit[..., 1]
    s = side / 2
    e_area = _rect_factor(x, y, -s, s, -s, s, height) / (side * side)  # pi L F, L = P / (pi A), P = 1
    e_grid = np.zeros_like(x)
    for px in (-s / 2, s / 2):
        for py in (-s / 2, s / 2):
            r2 = (x - px) ** 2 + (y - py) ** 2 + height ** 2
            e_grid += 0.25 / math.pi * height * height / (r2 * r2)  # (P / n) / pi cos cos / r^2
    # pixels on the plane away from its rim (where a pixel would straddle the edge)
    keep = _covered(area, grid) & np.isfinite(x) & (np.abs(x) < 3.5) & (np.abs(y) < 3.5)
    keep &= grid[..., 1] > 0.05 * grid[..., 1].max()
    got = area[..., 1][keep] / grid[..., 1][keep]
    want = (e_area / e_grid)[keep]
    err = np.abs(got / want - 1.0)
    print(f"area / grid: closed form {want.min():.3f}..{want.max():.3f}, Blender over closed form: "
          f"mean |err| {err.mean():.4f}, p95 {np.quantile(err, 0.95):.4f} over {keep.sum()} pixels")
    assert want.min() < 0.9 and want.max() > 1.1  # the grid is far from the light here: a real step
    assert err.mean() < 0.01 and np.quantile(err, 0.95) < 0.03  # measured: mean 0.0024, p95 0.0068


def test_rung_skipped_without_area_lights_and_point_lights_says_where_they_go():
    _, ladder, _ = _modules()
    sc = bs.reset()
    bs.camera(sc)
    bs.plane(mat=_lambert((0.5, 0.5, 0.5)))
    bs.light(sc, "point", shadow_soft_size=0.0)
    assert ladder.skip_reason(sc, "CYCLES", "area_grid") == "the file has no area light"
    assert ladder.area_grid_plan(sc) == ([], "the file has no area light")
    bs.light(sc, "area", "Panel", location=(0.0, 0.0, 2.0), size=1.0)
    assert ladder.skip_reason(sc, "CYCLES", "area_grid") is None
    why = ladder.skip_reason(sc, "CYCLES", "point_lights")
    assert "point already" in why and "Panel" in why and "area_grid" in why
    plan, why = ladder.area_grid_plan(sc)
    assert why is None and [item["object"].name for item in plan] == ["Panel"]
    bpy.data.objects["Panel"].data.cycles.is_portal = True  # a portal emits nothing: nothing to replace
    plan, why = ladder.area_grid_plan(sc)
    assert plan == [] and "portal" in why
