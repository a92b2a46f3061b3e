"""The scene library, continued from test_scenes.py: the light, fog, hard-case, plain and
benchmark scenes each show what blend_scenes/README.md says (closed forms written out here; the
same rules as test_scenes.py's docstring: nothing calls the core's camera, lighting or fog
code to compute an expectation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phong_core.builders import benchmark_scene
from phong_core.render import Renderer
from phong_tools.scenes.benchmark import BENCH_CENTRES, BENCH_TRIANGLES
from phong_tools.scenes.fog import (CULL_FAR, CULL_FOG, FOG_AMBIENT, FOG_COLOUR, FOG_CUBE_X, FOG_DEPTHS, FOG_EYE,
                                    FOG_KD, FOG_LIGHT, FOG_SETTINGS)
from phong_tools.scenes.hard import (FAR_OFFSET, GRAZING_DEG, GRAZING_KA, GRAZING_KD, GRAZING_WARM, NEAR_CLIP,
                                     NEAR_EYE_HEIGHT, NEAR_LENS, NEAR_PITCH_DEG, TINY, ngon_shapes)
from phong_tools.scenes.layout import ROW4_X, ROW_RES, ROW_SCALE
from phong_tools.scenes.lights import (MANY_LIGHTS, SPOT_CUTOFFS, SPOT_CUTOFF_X, SPOT_EXPONENTS, SPOT_EXPONENT_CUTOFF,
                                       SPOT_EXPONENT_X, SPOT_HEIGHT, SPOT_Y, TOP_RES, TOP_SCALE)
from tests.scenes.scene_library import PX, _unique, covered, render, row_window, row_windows
from tests.support.helpers import assert_image_close, save_failure


# ----------------------------------------------------------------------------- lights
def _ground(img):
    """Pixels of the grey ground (R = G = B; the other objects are coloured)."""
    cov = covered(img)
    rgb = img[..., :3]
    return cov & (np.abs(rgb[..., 0] - rgb[..., 1]) < 1e-6) & (np.abs(rgb[..., 1] - rgb[..., 2]) < 1e-6)


def test_directional_light_gives_a_uniform_ground(library):
    img = render(library, "12_light_directional")
    g = _ground(img)
    expected = 0.6 * 0.1 + 0.6 * (1 / math.sqrt(3))  # Ka Ia + Kd N.L with L = (1, -1, 1) / sqrt 3
    assert g.mean() > 0.3
    assert np.allclose(img[g][:, 0], expected, atol=2e-5), (img[g][:, 0].min(), img[g][:, 0].max(), expected)


def test_point_light_ground_peaks_below_the_light(library):
    img = render(library, "11_light_point")
    v = img[_ground(img)][:, 0]
    assert v.max() == pytest.approx(0.6 * 0.1 + 0.6 * 1.0, abs=0.01), "N.L = 1 right below the light"
    assert v.min() < 0.35


def test_spot_light_leaves_only_ambient_outside_the_cone(library):
    img = render(library, "13_light_spot")
    v = img[_ground(img)][:, 0]
    assert (np.abs(v - 0.06) < 1e-6).mean() > 0.05 and v.max() > 0.3


def _top_world(width, height):
    """World (x, y) of the pixel centres of the top view (16 px per unit at 320 px)."""
    px = width / TOP_SCALE
    x = (np.arange(width) + 0.5) / px - TOP_SCALE / 2
    y = (height / 2 - (np.arange(height) + 0.5)) / px
    return np.meshgrid(x, y)


def _spot_expectation(width, height, xs, cutoffs, exponents, margin_px=1.0):
    """Ka Ia + Kd (cos)^(e+1) under spots pointing down from height h; mask away from cone edges."""
    X, Y = _top_world(width, height)
    h = SPOT_HEIGHT
    expected = np.full(X.shape, 0.05 * 1.0)
    keep = np.ones(X.shape, bool)
    px = width / TOP_SCALE
    for xs_, c, e in zip(xs, cutoffs, exponents):
        r = np.hypot(X - xs_, Y - SPOT_Y)
        cos = h / np.hypot(r, h)  # = -L.S (spot axis straight down) = N.L (ground normal up)
        inside = cos >= math.cos(math.radians(c))
        expected = expected + np.where(inside, cos ** (e + 1), 0.0)
        keep &= np.abs(r - h * math.tan(math.radians(c))) > margin_px / px
    return expected, keep


def test_spot_cutoff_sweep_disk_areas_and_values(library):
    w, h = TOP_RES[0] * 2, TOP_RES[1] * 2
    img = render(library, "14_spot_cutoff_sweep", resolution=(w, h))
    expected, keep = _spot_expectation(w, h, SPOT_CUTOFF_X, SPOT_CUTOFFS, [0.0] * 4)
    assert_image_close("test_scenes/spot-cutoff", img, np.repeat(expected[..., None], 3, -1), keep & covered(img),
                       atol=1e-5)
    px = w / TOP_SCALE
    X, _ = _top_world(w, h)
    for x, c in zip(SPOT_CUTOFF_X, SPOT_CUTOFFS):
        lit = (img[..., 0] > 0.05 + 1e-3) & (np.abs(X - x) < 2.5)
        area = math.pi * (SPOT_HEIGHT * math.tan(math.radians(c)) * px) ** 2
        assert abs(lit.sum() - area) < 0.03 * area + 10, f"cutoff {c}: {lit.sum()} lit pixels, disk area {area:.0f}"


def test_spot_exponent_sweep_closed_form(library):
    w, h = TOP_RES
    img = render(library, "15_spot_exponent_sweep")
    n = len(SPOT_EXPONENTS)
    expected, keep = _spot_expectation(w, h, SPOT_EXPONENT_X, [SPOT_EXPONENT_CUTOFF] * n, SPOT_EXPONENTS)
    assert_image_close("test_scenes/spot-exponent", img, np.repeat(expected[..., None], 3, -1), keep & covered(img),
                       atol=1e-5)


def test_coloured_lights_add_per_channel(library):
    img = render(library, "16_coloured_lights")
    rgb, cov = img[..., :3], covered(img)
    dark = 0.9 * 0.05  # Ka Ia
    for ch in range(3):
        others = [k for k in range(3) if k != ch]
        only = cov & (rgb[..., ch] > dark + 0.2) & np.all(np.abs(rgb[..., others] - dark) < 1e-6, axis=-1)
        assert only.sum() > 100, f"channel {ch}: no region lit by its light alone"
    white = cov & np.all(rgb > 0.3, axis=-1) & (rgb.max(-1) - rgb.min(-1) < 0.05)
    assert white.sum() > 20, "where the three spots overlap, R + G + B make white"


def test_more_than_eight_lights_add_up(library):
    from dataclasses import replace

    scene = library["17_many_lights"][0]
    assert len(scene.lights) == MANY_LIGHTS > 8
    assert all(max(lt.diffuse) > 0 for lt in scene.lights)

    def with_lights(lights):
        return Renderer(replace(scene, lights=tuple(lights))).render(plan="full").rgba.astype(np.float64)

    full = with_lights(scene.lights)
    first8, rest, none = with_lights(scene.lights[:8]), with_lights(scene.lights[8:]), with_lights(())
    cov = covered(full)
    # The sum over lights (course 3.2): I(all) = I(first 8) + I(last 4) - I(no light).
    assert_image_close("test_scenes/many-lights", full, first8 + rest - none, cov, atol=1e-5)
    assert np.abs(full - first8)[cov].max() > 0.05, "lights 9 to 12 contribute visibly"


# ----------------------------------------------------------------------------- fog
@pytest.mark.parametrize("mode", ["linear", "exp", "exp2"])
def test_fog_row_fades_toward_the_fog_colour(library, mode):
    name = {"linear": "18_fog_linear", "exp": "19_fog_exp", "exp2": "20_fog_exp2"}[mode]
    img = render(library, name)
    settings = FOG_SETTINGS[mode]
    W, H = ROW_RES
    focal = 30.0 / 36.0 * W  # lens / sensor width, in pixels
    fog = np.array(FOG_COLOUR)
    to_light = -np.array(FOG_LIGHT) / np.linalg.norm(FOG_LIGHT)
    c0 = np.array(FOG_KD) * FOG_AMBIENT + np.array(FOG_KD) * max(to_light.dot((0.0, -1.0, 0.0)), 0.0)
    dists = []
    for x, z in zip(FOG_CUBE_X, FOG_DEPTHS):  # z = eye-space depth of the cube's front face
        col = int(W / 2 + x / z * focal)
        row = int(H / 2 - (0.5 - FOG_EYE[2]) / z * focal)
        if mode == "linear":
            f = (settings["end"] - z) / (settings["end"] - settings["start"])
        elif mode == "exp":
            f = math.exp(-settings["density"] * z)
        else:
            f = math.exp(-(settings["density"] * z) ** 2)
        f = min(max(f, 0.0), 1.0)
        expected = f * c0 + (1 - f) * fog  # C = f C + (1 - f) C_fog
        got = img[row, col, :3]
        assert np.allclose(got, expected, atol=1e-4), f"{mode}: cube at depth {z}: {got} vs {expected}"
        dists.append(np.linalg.norm(got - fog))
    assert all(a > b for a, b in zip(dists, dists[1:])), f"{mode}: distance to the fog colour by depth: {dists}"
    assert not np.allclose(fog, library[name][0].background), "fog colour differs from the background"


def test_fog_many_objects_culls_the_domes_within_half_a_code_value(library):
    """34: the plan culls the 16 domes and nothing else, from the exp2 cull distance computed here
    (f(d) W = half an 8-bit code value); the culled render stays within that of the unculled one."""
    sc = library["34_fog_many_objects"][0]
    half = 0.5 / 255.0 / 12.92
    res = Renderer(sc).render()
    fc = res.plan.fog_cull
    assert sorted(m.name for m in fc.meshes) == [f"Dome{k:02d}" for k in range(len(CULL_FAR))]
    assert len(fc.meshes) == len(sc.meshes) // 2
    assert sc.fog.mode == CULL_FOG["mode"] and sc.fog.density == pytest.approx(CULL_FOG["density"], rel=1e-6)
    assert fc.distance == pytest.approx(math.sqrt(math.log(fc.scale / half)) / sc.fog.density, rel=1e-12)
    assert all(m.nearest > fc.distance for m in fc.meshes)
    full = Renderer(sc).render(fog_cull=False)
    assert np.abs(res.rgba - full.rgba).max() <= half
    assert (res.face == -2).mean() > 0.4, "the culled domes cover much of the image"
    np.testing.assert_array_equal(res.rgba[res.face != -2], full.rgba[res.face != -2])


# ----------------------------------------------------------------------------- hard cases
def test_ground_through_the_near_plane(library):
    img = render(library, "21_hard_near_plane")
    W, H = ROW_RES
    p = math.radians(NEAR_PITCH_DEG)
    v = (H / 2 - (np.arange(H) + 0.5)) / W * (36.0 / NEAR_LENS)  # view-plane y at depth 1
    dz = -math.sin(p) + v * math.cos(p)  # world z of the ray (forward component 1)
    with np.errstate(divide="ignore"):
        depth = np.where(dz < 0, NEAR_EYE_HEIGHT / -dz, np.inf)  # where the ray meets z = 0
    reach = depth * (math.cos(p) + v * math.sin(p))  # distance along +Y of that point
    cov = covered(img)[:, :100]  # left of the sphere
    inside = (depth > 1.1 * NEAR_CLIP) & (reach < 90.0)
    cut = depth < 0.9 * NEAR_CLIP
    assert cut.sum() >= 5 and inside.sum() >= 50, "the near plane cuts the ground inside the view"
    assert cov[inside].all(), f"rows beyond the near plane must be covered: {np.where(inside & ~cov.all(1))[0]}"
    assert not cov[cut].any(), f"rows nearer than clip start must be cut: {np.where(cut & cov.any(1))[0]}"
    assert not cov[np.isinf(depth)].any(), "no ground above the horizon"


def test_far_from_origin_renders_as_at_the_origin(library):
    from dataclasses import replace

    scene = library["22_hard_far_from_origin"][0]
    o = np.array(FAR_OFFSET)
    assert np.linalg.norm(o) == pytest.approx(1e5)
    assert all(np.linalg.norm(m.positions.mean(0)) > 0.99e5 for m in scene.meshes)
    m = np.array(scene.camera.world_from_camera, dtype=np.float64)
    m[:3, 3] -= o
    home = replace(scene, meshes=tuple(replace(mh, positions=mh.positions - o) for mh in scene.meshes),
                   lights=tuple(replace(lt, position=tuple(np.array(lt.position) - o)) for lt in scene.lights),
                   camera=replace(scene.camera, world_from_camera=m))
    for shading in ("flat", "gouraud", "phong"):
        far = render(library, "22_hard_far_from_origin", shading)
        near = Renderer(home).render(shading=shading).rgba.astype(np.float64)
        assert (covered(far) != covered(near)).sum() <= 2, f"{shading}: coverage changes with the offset"
        assert_image_close(f"test_scenes/far-{shading}", far, near, covered(far) & covered(near), atol=1e-3)


def test_grazing_light_on_the_ground(library):
    img = render(library, "23_hard_grazing_light")
    cos = math.cos(math.radians(GRAZING_DEG))
    expected = GRAZING_KA * 1.0 + GRAZING_KD * cos * np.array(GRAZING_WARM)  # the 90 degree light adds 0
    cov = covered(img)
    ground = cov & np.all(np.abs(img[..., :3] - expected) < 2e-5, axis=-1)
    assert ground.sum() > 0.3 * cov.sum(), f"ground pixels at Ka Ia + Kd cos(89.5) Id: {ground.sum()} of {cov.sum()}"


def test_shininess_zero_and_ten_thousand(library):
    (ref, n0, n128, n1e4), both = row_windows(render(library, "24_hard_shininess_extremes"), ROW4_X)
    d = ref - 0.1  # the diffuse part (Ka Ia = 0.1)
    lit, unlit = both & (d.min(-1) > 1e-4), both & (np.abs(d).max(-1) < 1e-6)
    assert lit.sum() > 500 and unlit.sum() > 100
    # n = 0: (cos alpha)^0 = 1 wherever N.L > 0, so the whole lit half gets + Ks Iss = 0.5.
    assert_image_close("test_scenes/n0-lit", n0 - ref, np.full_like(ref, 0.5), lit, atol=1e-5)
    assert_image_close("test_scenes/n0-unlit", n0 - ref, np.zeros_like(ref), unlit, atol=1e-6)
    for w in (n128, n1e4):
        assert np.all(w[both] - ref[both] >= -1e-6) and np.all(w[both] - ref[both] <= 0.5 + 1e-6)
    assert ((n1e4 - ref)[both] > 0.01).sum() < ((n128 - ref)[both] > 0.01).sum()


def test_mirrored_objects(library):
    img = render(library, "25_hard_mirrored")
    (a, b), both = row_windows(img, (-3.0, -1.0))
    assert (covered(row_window(img, -3.0)) != covered(row_window(img, -1.0))).sum() <= 2
    assert_image_close("test_scenes/mirrored-sphere", b, a, both, atol=1e-5)
    axis = int((2.5 + ROW_SCALE / 2) * PX)  # the mirror plane x = 2.5 falls on a pixel boundary
    left = covered(img)[:, axis - 64:axis]
    right = covered(img)[:, axis:axis + 64]
    assert left.sum() > 300
    assert (left != right[:, ::-1]).sum() <= 4, "the mirrored L covers the mirror image of the L"


def _inside_polygon(x, z, pts):
    """Crossing-number test of points (x, z) against a closed polygon (even-odd rule)."""
    inside = np.zeros(x.shape, bool)
    for (x0, z0), (x1, z1) in zip(pts, pts[1:] + pts[:1]):
        crosses = (z0 > z) != (z1 > z)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (z - z0) * (x1 - x0) / (z1 - z0)
        inside ^= crosses & (x < xc)
    return inside


def test_ngons_and_concave_polygons(library):
    """Coverage is exactly the pixel centres inside each polygon; flat shading lights each once."""
    flat = render(library, "26_hard_ngons_concave", "flat")
    cov = covered(flat)
    W, H = ROW_RES
    X, Z = np.meshgrid((np.arange(W) + 0.5) / PX - ROW_SCALE / 2, (H / 2 - (np.arange(H) + 0.5)) / PX)
    union = np.zeros(cov.shape, bool)
    for name, (cx, outline, _ys) in ngon_shapes().items():
        pts = [(cx + x, z) for x, z in outline]
        inside = _inside_polygon(X, Z, pts)
        union |= inside
        assert inside.sum() > 300, name
        assert cov[inside].all(), f"{name}: {(~cov & inside).sum()} pixel centres inside the polygon are not covered"
        assert _unique(flat[inside][:, :3]) == 1, f"{name}: flat shading lights a polygon once"
    assert not cov[~union].any(), f"{(cov & ~union).sum()} covered pixels outside every polygon"


def test_open_meshes_show_lit_back_faces(library):
    two = render(library, "27_hard_open_mesh_inside")
    culled = render(library, "27_hard_open_mesh_inside", backface_culling=True)
    one = render(library, "27_hard_open_mesh_inside", two_sided=False)
    back = covered(two) & (~covered(culled) | np.any(np.abs(two - culled)[..., :3] > 1e-6, axis=-1))
    assert back.sum() > 0.1 * covered(two).sum(), "the inner surfaces (back faces) are visible"
    # Light from above: flipped toward the viewer the inner normals face the light.
    assert two[back][:, :3].mean() > one[back][:, :3].mean() + 0.1
    assert (np.abs(two - one)[back][:, :3].max(-1) > 1e-3).mean() > 0.9


def test_tiny_and_sliver_triangles_cover_without_cracks(library):
    img = render(library, "28_hard_tiny_sliver")
    scene = library["28_hard_tiny_sliver"][0]
    assert scene.triangle_count > 80_000
    W, H = ROW_RES
    X, Z = np.meshgrid((np.arange(W) + 0.5) / PX - ROW_SCALE / 2, (H / 2 - (np.arange(H) + 0.5)) / PX)
    t = TINY
    inside = np.zeros((H, W), bool)
    outside = np.ones((H, W), bool)
    m = 1.0 / PX  # one pixel
    r = np.hypot(X - t["fan"]["x"], Z)
    inside |= r < t["fan"]["radius"] - m
    outside &= r > t["fan"]["radius"] + m
    for key, (sx, sz) in (("grid", (t["grid"]["size"],) * 2), ("strip", t["strip"]["size"])):
        dx, dz = np.abs(X - t[key]["x"]), np.abs(Z)
        inside |= (dx < sx / 2 - m) & (dz < sz / 2 - m)
        outside &= (dx > sx / 2 + m) | (dz > sz / 2 + m)
    cov = covered(img)
    if not cov[inside].all() or cov[outside].any():
        save_failure("test_scenes/tiny-sliver", np.repeat(cov[..., None], 3, -1).astype(float),
                     np.repeat(inside[..., None], 3, -1).astype(float))
    assert cov[inside].all(), f"{(~cov & inside).sum()} uncovered pixels inside the shapes (cracks)"
    assert not cov[outside].any()
    to_light = -np.array((0.3, 1.0, -0.4)) / np.linalg.norm((0.3, 1.0, -0.4))
    expected = 0.2 * 1.0 + 0.6 * to_light.dot((0.0, -1.0, 0.0))
    assert np.allclose(img[cov][:, :3], expected, atol=2e-5), (img[cov][:, :3].min(), img[cov][:, :3].max(), expected)


# ----------------------------------------------------------------------------- plain scenes
def _mat(scene, name):
    return next(m for m in scene.materials if m.name == name)


def _light(scene, name):
    return next(lt for lt in scene.lights if lt.name == name)


def test_plain_scenes_use_the_default_mapping(library):
    """REFERENCE.md 'Light units': point Id = P / (4 pi^2) with kq = 1, sun Id = E / pi, world = ambient;
    docs/blender-mapping.md: Kd = Ka = base colour x (1 - metallic)."""
    s = library["29_plain_principled"][0]
    for name, base, metal in (("Plastic", (0.8, 0.1, 0.1), 0), ("Gold", (1.0, 0.77, 0.34), 1),
                              ("Glossy", (0.1, 0.25, 0.8), 0), ("Rough", (0.8, 0.8, 0.8), 0),
                              ("Ground", (0.5, 0.5, 0.5), 0)):
        m = _mat(s, name)
        assert np.allclose(m.diffuse, np.array(base) * (1 - metal), atol=1e-6) and m.ambient == m.diffuse, name
        assert max(m.specular) > 0, name
    assert _mat(s, "Glossy").shininess > _mat(s, "Plastic").shininess > _mat(s, "Rough").shininess
    pt = _light(s, "Point")
    assert pt.diffuse == pytest.approx((1000 / (4 * math.pi ** 2),) * 3)
    assert (pt.constant_attenuation, pt.linear_attenuation, pt.quadratic_attenuation) == (0, 0, 1)
    assert s.ambient == pytest.approx((0.05,) * 3) and s.background == pytest.approx((0.05,) * 3)

    s = library["30_plain_sun_spot"][0]
    assert _light(s, "Sun").diffuse == pytest.approx(tuple(3.0 / math.pi * c for c in (1.0, 0.95, 0.85)), rel=1e-6)
    spot = _light(s, "Spot")
    assert spot.type == "spot" and spot.spot_cutoff == pytest.approx(20.0, abs=1e-4) and spot.spot_exponent > 0
    assert spot.diffuse == pytest.approx((1500 / (4 * math.pi ** 2),) * 3)
    assert s.ambient == pytest.approx((0.08, 0.09, 0.12))

    s = library["31_plain_diffuse_emission"][0]
    assert _mat(s, "Diffuse").diffuse == pytest.approx((0.2, 0.7, 0.3)) and max(_mat(s, "Diffuse").specular) == 0
    assert _mat(s, "Glow").emission == pytest.approx((2.0, 1.2, 0.4)) and max(_mat(s, "Glow").diffuse) == 0
    assert _mat(s, "(no material)").diffuse == pytest.approx((0.8,) * 3)
    assert s.ambient == pytest.approx((0.1, 0.1, 0.125))


# ----------------------------------------------------------------------------- benchmark
@pytest.mark.slow
def test_benchmark_scene_is_the_core_issue_definition(library):
    scene, facts = library["32_benchmark"]
    assert scene.triangle_count == 783_360 == BENCH_TRIANGLES
    for k in range(3):
        ob = facts["objects"][f"Sphere{k}"]
        assert ob["stored_vertices"] == 0 and ob["modifiers"] == ["NODES"], "spheres are generated, not stored"
    m = np.array(scene.camera.world_from_camera)
    assert np.allclose(m[:3, 3], (0, -7, 0.5)) and np.allclose(-m[:3, 2], (0, 1, 0), atol=1e-6)
    assert (scene.camera.lens, scene.camera.sensor_width, scene.render.width, scene.render.height) == (50, 36, 1920, 1080)
    (light,) = scene.lights
    assert light.type == "point" and np.allclose(light.position, (3, -4, 3))
    (mat,) = scene.materials
    assert np.allclose(mat.diffuse, (0.8, 0.2, 0.1)) and np.allclose(mat.specular, 0.5)
    assert mat.shininess == 20 and np.allclose(mat.ambient, 0.05) and np.allclose(scene.ambient, 1.0)
    centres = sorted(tuple(np.round(mh.positions.mean(0), 6)) for mh in scene.meshes)
    assert np.allclose(centres, sorted(BENCH_CENTRES), atol=1e-6)
    # Against the core's own benchmark builder (an independent sphere): the same picture.
    res = (480, 270)
    got = render(library, "32_benchmark", resolution=res)
    ref = Renderer(benchmark_scene(width=res[0], height=res[1])).render().rgba.astype(np.float64)
    assert (covered(got) != covered(ref)).mean() < 0.002
    assert_image_close("test_scenes/benchmark", got, ref, covered(got) & covered(ref), atol=0.01)
