"""Hard shadows (phong_core/shadows.py, ``RenderSettings.shadows``).

Closed forms: a square occluder above a floor casts, under a point light, the occluder's central
projection from the light (computed here from the pixel's floor point: the segment to the light
crosses the occluder's plane inside the square), under a sun its parallel projection, under a
spot the same inside the spot's cone only. The BVH is checked against brute force (every
triangle, and a second ray / triangle test, Moeller-Trumbore, written here) on seeded random
soups; then the numerically hard cases, and shadows off = the image without them, bit for bit.

The test scenes light the floor with the diffuse term alone (no ambient, emission or specular),
so a pixel is 0 exactly where it is in shadow (or faces away) and positive where it is lit.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from phong_core import Renderer, builders, shadows
from phong_core.camera import CameraModel
from phong_core.render import RenderSettings
from phong_core.scene import Light, Material, Mesh, Render, Scene, Shading

W, H = 96, 72
A, HGT = 1.0, 1.0  # the occluder: the square [-A, A]^2 at height HGT above the floor z = 0
MARGIN = 0.02  # floor points this close (world units, at scale 1) to a shadow's outline or a cone's edge are not judged


def _scene(light: Light, scale=1.0, shift=(0.0, 0.0, 0.0), mode="phong", floor_cells=(1, 1), occluder=True):
    s, c = float(scale), np.asarray(shift, dtype=np.float64)
    mat = Material(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(0.0, 0.0, 0.0), shininess=1.0)
    floor = builders.grid((10 * s, 10 * s), floor_cells, center=c, name="Floor")
    meshes = (floor,)
    if occluder:
        meshes += (builders.grid((2 * A * s, 2 * A * s), (1, 1), center=c + (0.0, 0.0, HGT * s), name="Occluder"),)
    cam = builders.camera_look_at(c + s * np.array([0.5, -4.0, 9.0]), c, lens=30.0,
                                  clip_start=0.1 * s, clip_end=100.0 * s)
    light = replace(light, position=tuple(c + s * np.asarray(light.position)), diffuse=(1.0, 1.0, 1.0),
                    specular=(0.0, 0.0, 0.0))
    return Scene(camera=cam, render=Render(W, H), meshes=meshes, materials=(mat,), lights=(light,),
                 ambient=(0.0, 0.0, 0.0), shading=Shading(mode=mode), name="shadow-test")


def _floor_points(scene):
    """(H, W, 3) world point of the floor (z = shift z) on each pixel's camera ray, in float64."""
    cam = CameraModel.from_scene(scene.camera, scene.render, W, H)
    py, px = np.mgrid[0:H, 0:W]
    o, d = cam.rays_from_raster(px.ravel() + 0.5, py.ravel() + 0.5, np.float64)
    o = np.zeros_like(d) if o is None else o
    z0 = scene.meshes[0].positions[0, 2] - cam.eye[2]
    t = (z0 - o[2]) / d[2]
    return (cam.eye[:, None] + o + t * d).T.reshape(H, W, 3)


def _occluder_crossing(X, to_light, reach):
    """Where the ray X + u to_light (0 < u < reach) crosses the occluder's plane z = HGT, and whether it does."""
    u = (HGT - X[..., 2]) / to_light[..., 2]
    return X + u[..., None] * to_light, (u > 0) & (u < reach)


def _judge(scene, result, expect_shadow, judged):
    """The floor pixels (mesh 0) that are judged: dark exactly where expected."""
    floor = (result.surface[..., 0] == 0) & judged
    dark = result.rgba[..., :3].max(-1) == 0.0
    assert floor.sum() > 500, "too few floor pixels to judge"
    assert expect_shadow[floor].sum() > 50 and (~expect_shadow[floor]).sum() > 50, "the case shows no shadow edge"
    wrong = floor & (dark != expect_shadow)
    assert not wrong.any(), f"{int(wrong.sum())} floor pixels disagree with the closed form (of {int(floor.sum())})"


def _square_inside(Q, scale=1.0):
    """(inside the occluder's square, far enough from its outline to be judged)."""
    e = np.maximum(np.abs(Q[..., 0]), np.abs(Q[..., 1])) - A * scale
    return e < 0, np.abs(e) > MARGIN * scale


POINT = Light(type="point", name="Lamp", position=(2.5, 1.0, 4.0))
SUN = Light(type="directional", name="Sun", direction=(-0.45, -0.2, -1.0))


def _point_shadowed(X, Lp):
    Q, crosses = _occluder_crossing(X, Lp - X, 1.0)
    inside, far = _square_inside(Q)
    return crosses & inside, far


def test_point_light_shadow_is_the_central_projection():
    scene = _scene(POINT)
    res = Renderer(scene).render(shadows=True)
    shadowed, far = _point_shadowed(_floor_points(scene), np.asarray(scene.lights[0].position))
    _judge(scene, res, shadowed, far)
    assert res.stats["shadow_rays"] > 0 and res.stats["bvh_nodes"] >= 1


@pytest.mark.parametrize("mode", ["gouraud", "flat"])
def test_gouraud_tests_the_vertices_and_flat_the_centroid(mode):
    # a fine floor grid: Gouraud's corners / flat's centroids are the points tested, so a face
    # whose corners are all in shadow is dark, one whose corners are all lit is the unshadowed
    # colour bit for bit (between: blended); flat: dark or unshadowed by its centroid
    scene = _scene(POINT, mode=mode, floor_cells=(40, 40))
    r = Renderer(scene)
    res, plain = r.render(shadows=True), r.render()
    floor_mesh = scene.meshes[0]
    Lp = np.asarray(scene.lights[0].position)
    face = res.surface[..., 1]
    on_floor = res.surface[..., 0] == 0
    tri = floor_mesh.triangles[np.where(on_floor, face, 0)]
    if mode == "gouraud":
        sh, far = _point_shadowed(floor_mesh.positions, Lp)
        corner_sh, corner_far = sh[tri], far[tri]
        judged = on_floor & corner_far.all(-1)
        all_dark, all_lit = judged & corner_sh.all(-1), judged & ~corner_sh.any(-1)
    else:
        centre = floor_mesh.positions[tri].mean(axis=-2)
        sh, far = _point_shadowed(centre, Lp)
        all_dark, all_lit = on_floor & far & sh, on_floor & far & ~sh
    assert all_dark.sum() > 50 and all_lit.sum() > 50
    assert (res.rgba[..., :3][all_dark] == 0).all()
    assert np.array_equal(res.rgba[all_lit], plain.rgba[all_lit])
    assert (plain.rgba[..., :3][all_dark] > 0).all()  # lit without shadows: the test can fail


def test_point_light_shadow_outline_is_the_projected_square():
    # the central projection forward: the occluder's corners seen from the light land on the floor at
    # L + (c - L) Lz / (Lz - HGT); the shadow is the square they span (the light is above the occluder)
    Lp = np.asarray(POINT.position)
    k = Lp[2] / (Lp[2] - HGT)
    lo, hi = Lp[:2] + (np.array([-A, -A]) - Lp[:2]) * k, Lp[:2] + (np.array([A, A]) - Lp[:2]) * k
    scene = _scene(POINT)
    res = Renderer(scene).render(shadows=True)
    X = _floor_points(scene)
    inside = (X[..., 0] > lo[0]) & (X[..., 0] < hi[0]) & (X[..., 1] > lo[1]) & (X[..., 1] < hi[1])
    edge = np.minimum(np.abs(X[..., :2] - lo).min(-1), np.abs(X[..., :2] - hi).min(-1))
    _judge(scene, res, inside, edge > MARGIN * k)


@pytest.mark.parametrize("camera", ["perspective", "orthographic"])
def test_sun_shadow_is_the_parallel_projection(camera):
    scene = _scene(SUN)
    if camera == "orthographic":
        scene = replace(scene, camera=replace(scene.camera, type="orthographic", ortho_scale=9.0))
    res = Renderer(scene).render(shadows=True)
    X = _floor_points(scene)
    to_light = np.broadcast_to(-np.asarray(SUN.direction), X.shape)
    Q, crosses = _occluder_crossing(X, to_light, np.inf)
    inside, far = _square_inside(Q)
    # forward: the square moved along the light by HGT (d_x, d_y) / -d_z, the same size
    d = np.asarray(SUN.direction)
    shift = HGT * d[:2] / -d[2]
    lo, hi = -A + shift, A + shift
    fwd = (X[..., 0] > lo[0]) & (X[..., 0] < hi[0]) & (X[..., 1] > lo[1]) & (X[..., 1] < hi[1])
    assert np.array_equal(fwd[far], (crosses & inside)[far])
    _judge(scene, res, crosses & inside, far)


def test_spot_light_cone_and_shadow_together():
    cutoff = 35.0
    spot = Light(type="spot", name="Spot", position=(1.5, 0.5, 4.0), direction=(-0.35, -0.1, -1.0),
                 spot_cutoff=cutoff)
    scene = _scene(spot)
    res = Renderer(scene).render(shadows=True)
    X = _floor_points(scene)
    Lp = np.asarray(scene.lights[0].position)
    Q, crosses = _occluder_crossing(X, Lp - X, 1.0)
    inside, far = _square_inside(Q)
    axis = np.asarray(spot.direction) / np.linalg.norm(spot.direction)
    v = X - Lp
    cos = (v @ axis) / np.linalg.norm(v, axis=-1)
    angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    in_cone = angle <= cutoff
    dark_expected = (crosses & inside) | ~in_cone
    judged = far & (np.abs(angle - cutoff) > 0.3)
    floor = (res.surface[..., 0] == 0) & judged
    lit_shadowed = floor & in_cone & crosses & inside  # in the cone and shadowed: both parts present
    assert lit_shadowed.sum() > 30 and (floor & ~in_cone).sum() > 30 and (floor & in_cone & ~(crosses & inside)).sum() > 30
    _judge(scene, res, dark_expected, judged)


@pytest.mark.parametrize("scale,shift", [(1e6, (0.0, 0.0, 0.0)), (1e-6, (0.0, 0.0, 0.0)), (1.0, (3e4, -2e4, 1e3)),
                                         (1e-3, (5.0, 5.0, 0.0))])
def test_shadow_is_the_same_at_huge_and_tiny_scales_and_far_from_the_origin(scale, shift):
    base = Renderer(_scene(POINT)).render(shadows=True)
    scene = _scene(POINT, scale=scale, shift=shift)
    res = Renderer(scene).render(shadows=True)
    X = (_floor_points(scene) - np.asarray(shift)) / scale  # back to the unit scene's floor
    Q, crosses = _occluder_crossing(X, np.asarray(POINT.position) - X, 1.0)
    inside, far = _square_inside(Q)
    _judge(scene, res, crosses & inside, far)
    same = far & (base.surface[..., 0] == 0) & (res.surface[..., 0] == 0)
    assert np.array_equal(base.rgba[..., 0][same] == 0, res.rgba[..., 0][same] == 0)


# ----------------------------------------------------------------------------- off = the course's image
def test_shadows_off_is_the_image_without_them_bit_for_bit(monkeypatch):
    scene = builders.benchmark_scene(32, 16, 80, 45)
    r = Renderer(scene)
    off = r.render()
    assert "_bvh" not in r.__dict__ and "bvh_seconds" not in off.stats and "shadow_rays" not in off.stats
    for mode in ("phong", "gouraud", "flat"):
        off = r.render(shading=mode)
        assert np.array_equal(off.rgba, r.render(RenderSettings(shading=mode, shadows=False)).rgba)
        # every light seen everywhere: the shadow path's arithmetic is the plain one
        monkeypatch.setattr(shadows.ShadowRays, "visible", lambda self, lt, P, ng, faces, need=None:
                            np.ones(np.shape(P)[1], dtype=bool))
        assert np.array_equal(off.rgba, r.render(shading=mode, shadows=True).rgba)
        monkeypatch.undo()


def test_nothing_to_cast_a_shadow_changes_no_bit():
    scene = _scene(POINT, occluder=False)
    r = Renderer(scene)
    for mode in ("phong", "gouraud", "flat"):
        assert np.array_equal(r.render(shading=mode).rgba, r.render(shading=mode, shadows=True).rgba)


def test_ambient_and_emission_stay_in_the_shadow():
    scene = _scene(POINT)
    scene = replace(scene, materials=(replace(scene.materials[0], ambient=(0.2, 0.2, 0.2), emission=(0.0, 0.1, 0.0)),),
                    lights=(replace(scene.lights[0], ambient=(0.5, 0.5, 0.5)),), ambient=(0.1, 0.1, 0.1))
    res = Renderer(scene).render(shadows=True, precision="float64")
    X = _floor_points(scene)
    Q, crosses = _occluder_crossing(X, np.asarray(scene.lights[0].position) - X, 1.0)
    inside, far = _square_inside(Q)
    shadowed = far & crosses & inside & (res.surface[..., 0] == 0)
    assert shadowed.sum() > 50
    # Ke + Ia Ka + att Isa Ka, att = 1 (kc = 1)
    want = np.array([0.0 + 0.1 * 0.2 + 0.5 * 0.2, 0.1 + 0.1 * 0.2 + 0.5 * 0.2, 0.1 * 0.2 + 0.5 * 0.2])
    np.testing.assert_allclose(res.rgba[..., :3][shadowed], np.broadcast_to(want, (int(shadowed.sum()), 3)), rtol=1e-6)


def test_settings_and_backends():
    with pytest.raises(ValueError, match="shadows"):
        RenderSettings(shadows="yes").validate()
    scene = _scene(POINT)
    r = Renderer(scene)
    want = r.render(shadows=True)
    from phong_core import jit

    if not jit.available():
        pytest.skip(f"numba not importable here: {jit.status()}")  # the numpy half ran above
    got = r.render(shadows=True, backend="numba")
    assert got.stats["backend"] == "numpy" and "numpy backend" in got.stats["backend_note"]
    assert "compiled loop" in got.stats["backend_note"]
    assert np.array_equal(want.rgba, got.rgba)
    for mode in ("gouraud", "flat"):  # and in every mode, at both precisions
        for precision in ("float32", "float64"):
            assert np.array_equal(r.render(shadows=True, shading=mode, precision=precision).rgba,
                                  r.render(shadows=True, shading=mode, precision=precision, backend="numba").rgba)
    bench = builders.benchmark_scene(48, 24, 160, 90)  # self-shadowing spheres: terminators, grazing rays
    rb = Renderer(bench)
    assert np.array_equal(rb.render(shadows=True).rgba, rb.render(shadows=True, backend="numba").rgba)
    assert want.stats["bvh_seconds"] > 0 and got.stats["bvh_seconds"] == 0.0  # built once per renderer


# ----------------------------------------------------------------------------- the BVH against brute force
class _Soup:
    def __init__(self, v0, v1, v2):
        P = np.concatenate([v0, v1, v2])
        n = v0.shape[0]
        self.positions = P
        self.triangles = np.stack([np.arange(n), np.arange(n) + n, np.arange(n) + 2 * n], axis=1)


def _moller_trumbore(o, d, tmax, v0, v1, v2):
    """(rays, tris) bool hits with 0 < t < tmax, and (rays, tris) the smallest distance of the crossing
    to an edge in barycentric units, |t| margins: a second, independent test for the clear cases."""
    e1, e2 = v1 - v0, v2 - v0
    p = np.cross(d[:, None, :], e2[None])
    det = (e1[None] * p).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = o[:, None, :] - v0[None]
        u = (s * p).sum(-1) * inv
        q = np.cross(s, e1[None])
        v = (d[:, None, :] * q).sum(-1) * inv
        t = (e2[None] * q).sum(-1) * inv
    hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < tmax[:, None]) & (det != 0)
    edge = np.minimum(np.minimum(np.abs(u), np.abs(v)), np.abs(1 - u - v))
    tm = np.minimum(np.abs(t), np.abs(tmax[:, None] - t))
    return hit, edge, tm


@pytest.mark.parametrize("seed", range(4))
def test_bvh_traversal_matches_brute_force_on_random_soups(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 400))
    centre = rng.uniform(-5, 5, (n, 3))
    size = np.exp(rng.uniform(-4, 0.5, (n, 1)))
    v0, v1, v2 = (centre + size * rng.normal(size=(n, 3)) for _ in range(3))
    bvh = shadows.build(_Soup(v0, v1, v2))
    m = 3000
    o = rng.uniform(-6, 6, (m, 3))
    d = rng.normal(size=(m, 3))
    tmax = np.where(rng.random(m) < 0.5, np.inf, rng.uniform(0.1, 3, m))
    skip = rng.integers(-1, n, m)
    got = shadows.occluded(bvh, o, d, tmax, skip)
    # brute force 1: the same watertight test over every (ray, triangle) pair, no BVH
    ray, tri = np.repeat(np.arange(m), n), np.tile(np.arange(n), m)
    frame = shadows._ray_frame(d)
    h = shadows._hits(bvh, o, frame, tmax, ray, tri) & (tri != skip[ray])
    want = np.zeros(m, dtype=bool)
    want[ray[h]] = True
    assert np.array_equal(got, want)
    assert 0.05 < want.mean() < 0.95
    from phong_core import jit

    if jit.available():  # the compiled traversal (jit/shadow_kernels.py): the same answers
        assert np.array_equal(shadows.occluded(bvh, o, d, tmax, skip, compiled=True), want)
    # brute force 2: Moeller-Trumbore, where the crossing is clear of edges and ends
    mt, edge, tm = _moller_trumbore(o, d, tmax, v0, v1, v2)
    mt &= np.arange(n)[None] != skip[:, None]
    near = ((edge < 1e-9) | (tm < 1e-9)) & (np.abs(edge) < 1e9)
    clear = ~near.any(axis=1)
    assert clear.mean() > 0.99
    assert np.array_equal(got[clear], mt.any(axis=1)[clear])


def test_bvh_boxes_bound_their_triangles_and_the_build_is_linear_in_order():
    rng = np.random.default_rng(7)
    v0, v1, v2 = (rng.normal(size=(1000, 3)) for _ in range(3))
    bvh = shadows.build(_Soup(v0, v1, v2))
    assert sorted(bvh.order[bvh.order >= 0].tolist()) == list(range(1000))
    for leaf in range(bvh.leaves):
        tris = bvh.order[leaf * shadows.LEAF:(leaf + 1) * shadows.LEAF]
        tris = tris[tris >= 0]
        node = bvh.leaves - 1 + leaf
        while True:  # every ancestor's box holds the leaf's triangles
            for v in (v0, v1, v2):
                assert (v[tris] >= bvh.lo[node]).all() and (v[tris] <= bvh.hi[node]).all()
            if node == 0:
                break
            node = (node - 1) // 2


# ----------------------------------------------------------------------------- hard cases
def _quad(z=0.0):
    """The unit square [0, 1]^2 at height z as two triangles sharing the diagonal (0,0)-(1,1)."""
    a, b, c, d = (np.array(p, dtype=np.float64) for p in ((0, 0, z), (1, 0, z), (1, 1, z), (0, 1, z)))
    return np.stack([a, a]), np.stack([b, c]), np.stack([c, d])


def test_rays_through_a_shared_edge_or_vertex_never_leak():
    # a 2 x 2 grid of quads on [-1, 1]^2: its inner edges (x = 0, y = 0 and the cells' diagonals)
    # and its centre vertex (six triangles) are shared; a ray aimed at one of their points
    # (rounded, so a hair to one side) must hit a triangle
    rng = np.random.default_rng(3)
    g = builders.grid((2.0, 2.0), (2, 2))
    soup = _Soup(*(g.positions[g.triangles[:, i]] for i in range(3)))
    bvh = shadows.build(soup)
    m = 20000
    s = rng.uniform(-1, 1, m)
    u = np.abs(s)
    target = np.zeros((m, 3))
    kind = rng.integers(0, 4, m)
    target[kind == 0, 0] = s[kind == 0]  # the edge y = 0
    target[kind == 1, 1] = s[kind == 1]  # the edge x = 0
    diag = kind == 2  # the cells' diagonals from the centre (whichever way the grid splits them)
    cell = rng.integers(0, 4, m)
    corner = g.positions[[0, 2, 6, 8]][cell]  # the outer corners
    target[diag] = (corner[diag] * u[diag, None])  # on the segment centre -> corner
    target[:, 2] = 0.0
    o = target + rng.normal(size=(m, 3)) * np.array([1.0, 1.0, 0.0]) + np.array([0, 0, 1.0]) * rng.uniform(0.5, 3, (m, 1))
    o[::2, 2] *= -1  # from below as well: triangles are two-sided to shadow rays
    d = target - o
    on_edges = np.zeros(m, dtype=bool)
    for t in range(g.triangles.shape[0]):  # which targets lie on an edge of the grid's triangulation (kind 2 may not)
        tri = g.positions[g.triangles[t]]
        for i in range(3):
            a_, b_ = tri[i, :2], tri[(i + 1) % 3, :2]
            e = b_ - a_
            cr = e[0] * (target[:, 1] - a_[1]) - e[1] * (target[:, 0] - a_[0])
            on_edges |= np.abs(cr) < 1e-12
    assert on_edges.mean() > 0.6  # most targets are on shared edges (the centre vertex among them: s ~ 0)
    inner = np.abs(target[:, :2]).max(axis=1) < 1 - 1e-9  # not the outer boundary
    assert shadows.occluded(bvh, o, d * 2.0, np.ones(m))[inner].all()  # the segment o -> o + 2 (target - o) crosses
    assert shadows.occluded(bvh, o, d, np.full(m, np.inf))[inner].all()
    from phong_core import jit

    if jit.available():
        assert np.array_equal(shadows.occluded(bvh, o, d, np.full(m, np.inf), compiled=True),
                              shadows.occluded(bvh, o, d, np.full(m, np.inf)))
    centre = np.array([0.0, 0.0, 1.0]) + rng.normal(size=(1000, 3)) * np.array([0.5, 0.5, 0.0])
    assert shadows.occluded(bvh, centre, -centre, np.full(1000, 1.5)).all()  # through the centre vertex
    # and a fan: every ray through the apex of a UV sphere's pole hits it
    sphere = builders.uv_sphere(1.0, 17, 9)
    g = _Soup(*(sphere.positions[sphere.triangles[:, i]] for i in range(3)))
    bvh = shadows.build(g)
    o = np.array([0.0, 0.0, 3.0]) + rng.normal(size=(1000, 3)) * np.array([0.3, 0.3, 0.0])
    assert shadows.occluded(bvh, o, np.array([0.0, 0.0, 1.0]) - o, np.full(1000, 1.5)).all()


def test_grazing_and_in_plane_rays():
    v0, v1, v2 = _quad(z=0.0)
    bvh = shadows.build(_Soup(v0, v1, v2))
    # in the plane: no crossing (a zero-area crossing, documented), no NaN trouble
    o = np.array([[-1.0, 0.3, 0.0], [0.5, 0.5, 0.0], [-1.0, -1.0, 0.0]])
    d = np.array([[1.0, 0.0, 0.0], [1.0, 0.2, 0.0], [1.0, 1.0, 0.0]])
    assert not shadows.occluded(bvh, o, d, np.full(3, np.inf)).any()
    # grazing: nearly parallel, crossing well inside
    eps = np.array([1e-3, 1e-6, 1e-9, 1e-12])
    o = np.stack([np.full(4, -10.0), np.full(4, 0.5), 10.5 * eps], axis=1)
    d = np.stack([np.ones(4), np.zeros(4), -eps], axis=1)
    assert shadows.occluded(bvh, o, d, np.full(4, np.inf)).all()  # crosses z = 0 at x = 0.5
    assert not shadows.occluded(bvh, o, d, np.full(4, 10.0)).any()  # stops at x = 0, short of it


def test_degenerate_triangles_never_occlude():
    p = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [0.0, 0.0, 0.0]])
    v0 = np.stack([p[0], p[0], p[1]])  # collinear, a point, two equal vertices
    v1 = np.stack([p[1], p[0], p[1]])
    v2 = np.stack([p[2], p[3], np.array([0.0, 1.0, 0.0])])
    bvh = shadows.build(_Soup(v0, v1, v2))
    rng = np.random.default_rng(1)
    o = rng.normal(size=(5000, 3)) * 3
    target = p[1] + rng.normal(size=(5000, 3)) * 1e-12
    assert not shadows.occluded(bvh, o, (target - o) * 2, np.ones(5000)).any()
    # in a render: a degenerate face in the occluder changes nothing
    scene = _scene(POINT)
    occ = scene.meshes[1]
    bad = Mesh(name="Degenerate", positions=np.array([[0.0, 0.0, 0.5], [0.5, 0.5, 0.5], [1.0, 1.0, 0.5]]),
               triangles=np.array([[0, 1, 2]]), corner_normals=np.zeros((1, 3, 3)), material_index=np.zeros(1, np.int64))
    a = Renderer(scene).render(shadows=True)
    b = Renderer(replace(scene, meshes=(scene.meshes[0], occ, bad))).render(shadows=True)
    assert np.array_equal(a.rgba, b.rgba)


def test_a_wall_standing_on_the_floor_leaks_no_light_at_its_foot():
    # a point exactly on an occluder's plane: the floor at the wall's foot (x = 0) and the wall in the
    # plane x = 0 from z = 0 up; the sun at 45 degrees from +x: the shadow is -1 < x < 0, to the foot
    wall = builders.grid((6.0, 1.0), (1, 1), center=(0.0, 0.0, 0.5), name="Wall",
                         axes=((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))
    sun = Light(type="directional", name="Sun", direction=(-1.0, 0.0, -1.0), diffuse=(1, 1, 1), specular=(0, 0, 0))
    scene = _scene(sun, occluder=False)
    scene = replace(scene, meshes=(scene.meshes[0], wall), lights=(sun,))
    for precision in ("float32", "float64"):
        res = Renderer(scene).render(shadows=True, precision=precision)
        X = _floor_points(scene)
        floor = res.surface[..., 0] == 0
        dark = res.rgba[..., 0] == 0
        in_y = np.abs(X[..., 1]) < 3.0 - MARGIN
        shadow = floor & in_y & (X[..., 0] < 0) & (X[..., 0] > -1.0 + MARGIN)
        lit = floor & ((X[..., 0] > 0) | (X[..., 0] < -1.0 - MARGIN) | (np.abs(X[..., 1]) > 3.0 + MARGIN))
        assert shadow.sum() > 100 and lit.sum() > 100
        assert dark[shadow].all() and not dark[lit].any()
        assert np.isfinite(res.rgba).all()


def test_offset_scales_with_the_point_and_goes_to_the_light_side():
    p = np.array([[1e6, 0.0, 0.0], [1e-6, 0.0, 0.0], [0.0, 0.0, 0.0]])
    ng = np.array([[0.0, 0.0, 1.0]] * 3)
    toward = np.array([[0.0, 0.0, -1.0], [0.0, 0.3, 1.0], [1.0, 0.0, 0.0]])
    o = shadows.offset_origin(p, p, ng, toward, np.float32)
    eps32 = float(np.finfo(np.float32).eps)
    eps64 = float(np.finfo(np.float64).eps)
    assert o[0, 2] == pytest.approx(-shadows.OFFSET_ULPS * (eps32 + eps64) * 1e6)  # below: the light is below
    assert o[1, 2] == pytest.approx(shadows.OFFSET_ULPS * (eps32 + eps64) * 1e-6)
    assert 0 < o[2, 2] < 1e-250  # at the origin: a tiny floor, not zero
    assert np.array_equal(o[:, :2], p[:, :2])
    # far from the origin, near the camera: float32's ulps of the camera-relative point, float64's of the world one
    far = shadows.offset_origin(np.array([[3e4, 0.0, 0.0]]), np.array([[2.0, 0.0, 0.0]]), ng[:1], ng[:1], np.float32)
    assert far[0, 2] == pytest.approx(shadows.OFFSET_ULPS * (eps32 * 2.0 + eps64 * 3e4))
    # a degenerate face (no normal): along the light
    o = shadows.offset_origin(p[:1], p[:1], np.zeros((1, 3)), np.array([[0.0, 3.0, 4.0]]), np.float64)
    assert o[0, 1] > 0 and o[0, 2] > 0 and o[0, 1] / o[0, 2] == pytest.approx(0.75)


def test_cli_shadows_flag(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    from phong_core import load_scene, save_scene
    from phong_core.imageio import read_image

    root = Path(__file__).resolve().parents[2]
    path = save_scene(_scene(POINT), tmp_path / "s")
    env = dict(os.environ, PYTHONPATH=str(root))
    images = {}
    for flag in ((), ("--shadows",)):
        out = tmp_path / f"x{len(flag)}.exr"
        p = subprocess.run([sys.executable, "-m", "phong_core", "render", str(path), "-o", str(out), *flag],
                           capture_output=True, text=True, env=env, timeout=120)
        assert p.returncode == 0, p.stderr
        assert ("shadows: BVH" in p.stdout) == bool(flag)
        images[bool(flag)] = read_image(out)
    r = Renderer(load_scene(path))
    assert np.array_equal(images[False], r.render().rgba)
    assert np.array_equal(images[True], r.render(shadows=True).rgba)
    assert not np.array_equal(images[False], images[True])


def test_each_light_casts_its_own_shadow_and_supersampling_averages_them():
    # diffuse only, no ambient, no clamp: the image of two lights is the sum of each alone
    two = (POINT, replace(SUN, diffuse=(0.5, 0.5, 0.5), specular=(0.0, 0.0, 0.0)))
    scene = _scene(POINT)
    scene = replace(scene, lights=(scene.lights[0], two[1]))
    both = Renderer(scene).render(shadows=True, precision="float64").rgba
    alone = [Renderer(replace(scene, lights=(lt,))).render(shadows=True, precision="float64").rgba for lt in scene.lights]
    np.testing.assert_allclose(both[..., :3], alone[0][..., :3] + alone[1][..., :3], rtol=1e-6, atol=1e-7)
    assert not np.allclose(alone[0][..., :3], alone[1][..., :3])  # the two shadows differ
    # spp 4: the 2 x 2 box average of the samples a render at twice the resolution shades
    r = Renderer(scene)
    ss = r.render(shadows=True, spp=4).rgba
    fine = r.render(shadows=True, resolution=(2 * W, 2 * H)).rgba
    want = fine.reshape(H, 2, W, 2, 4).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)
    assert np.array_equal(ss, want)
