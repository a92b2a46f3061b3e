"""Hard geometry for the rasterizer and the pipeline: degenerate triangles, slivers, sub-pixel
triangles, huge triangles, triangles crossing or on the near plane or behind the camera,
shared edges and vertices, closed meshes with mixed orientation.

Expected coverage comes from closed forms (a polygon whose pixel-centre coverage is known),
from exact rational point-in-triangle tests (tests/test_raster.expected_count, fill rule
p + (eps, eps^2)), or from float64 ray-triangle intersections written here. Every render is
checked for NaN and Inf in every shading mode.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from phong_core import Renderer, render
from phong_core.builders import camera_look_at, uv_sphere
from phong_core.camera import CameraModel
from phong_core.visibility import visible_set
from phong_core.scene import Light, Material, Mesh, Render, Scene
from phong_tools.oracles.simple_scenes import down_camera, mesh, quad, scene
from phong_tools.oracles.stability import MODES, PRECISIONS, render_checked

from tests.core.test_raster import coverage_count, expected_count, tri_setup

MAT = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.6, 0.5, 0.4), specular=(0.4, 0.4, 0.4), shininess=12.0)
LIGHT = Light(type="point", position=(0.5, -0.4, 3.0), ambient=(0.05, 0.05, 0.05))
EMIT = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=(0.9, 0.6, 0.3))

# numpy floating-point warnings anywhere (overflow, invalid) fail these tests
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def all_modes(sc, **kw):
    """{(mode, precision): rgba} for every mode and precision, each checked finite."""
    return {(m, p): render_checked(sc, f"{m}/{p}", shading=m, precision=p, **kw) for m in MODES for p in PRECISIONS}


def pipeline_coverage(sc) -> np.ndarray:
    """How many raster triangles cover each pixel centre after the renderer's own transform,
    clipping and snapping (ignoring depth): the pipeline's fill-rule coverage."""
    r = Renderer(sc)
    cam = CameraModel.from_scene(sc.camera, sc.render)
    visible = visible_set(r.geometry, cam, sc.shading.backface_culling, r.hidden_faces)
    return coverage_count(visible.raster, sc.render.width, sc.render.height)


def ray_triangle_hits(cam_model, tris_world, width, height, near, far):
    """(H, W) number of triangles hit by each pixel-centre ray at view depth in [near, far]:
    float64 Moller-Trumbore written here, rays from the camera's own rays_from_raster."""
    px, py = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    o, d = cam_model.rays_from_raster(px.ravel(), py.ravel(), np.float64)
    d = np.ascontiguousarray(d.T)  # (N, 3); any length: the hit test and view depth do not depend on it
    o = np.zeros_like(d) if o is None else o.T
    fwd = cam_model.forward
    count = np.zeros(width * height, dtype=int)
    for v0, v1, v2 in tris_world:
        v0, v1, v2 = (np.asarray(v, float) - cam_model.eye for v in (v0, v1, v2))
        e1, e2 = v1 - v0, v2 - v0
        p = np.cross(d, e2)
        det = p @ e1
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = o - v0
            u = np.sum(tv * p, axis=1) * inv
            q = np.cross(tv, e1)
            v = np.sum(d * q, axis=1) * inv
            t = (q @ e2) * inv
        depth = t * (d @ fwd)
        hit = (np.abs(det) > 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (depth >= near) & (depth <= far)
        count += hit
    return count.reshape(height, width)


# ----------------------------------------------------------------------------- degenerate
DEGENERATE = {
    "zero-area": ([[0.3, 0.2, 0.0]] * 3),
    "collinear": [[-1.0, -1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
    "collinear-vertical": [[0.2, 0.1, 0.0], [0.2, 0.1, 1.0], [0.2, 0.1, 2.0]],
    "near-collinear": [[-1.0, -1.0, 0.0], [1.0, 1.0 + 1e-13, 0.0], [0.0, 0.0, 0.0]],
}


@pytest.mark.parametrize("kind", sorted(DEGENERATE))
def test_degenerate_triangles_cover_nothing_and_change_nothing(kind):
    """A zero-area, collinear or repeated-index triangle among the two triangles of a quad
    (on the shared diagonal): coverage and colours identical to the quad alone in every mode
    and precision, and alone it covers no pixel."""
    q = quad(half=1.5)
    extra = np.asarray(DEGENERATE[kind], float)
    P = np.concatenate([q.positions, extra])
    T = np.concatenate([q.triangles, [[4, 5, 6], [0, 2, 2], [1, 1, 1]]])  # plus repeated indices
    N = np.concatenate([q.corner_normals, np.zeros((3, 3, 3))])  # and zero normals on them
    m = Mesh("deg", P, T, N, np.zeros(len(T), np.int64))
    base = all_modes(scene([q], [MAT], [LIGHT], down_camera(5.0), 40, 40))
    with_deg = all_modes(scene([m], [MAT], [LIGHT], down_camera(5.0), 40, 40))
    for key in base:
        np.testing.assert_array_equal(with_deg[key], base[key], err_msg=str(key))
    alone = Mesh("deg", P, T[2:], N[2:], np.zeros(len(T) - 2, np.int64))
    for img in all_modes(scene([alone], [MAT], [LIGHT], down_camera(5.0), 40, 40)).values():
        assert (img[..., 3] == 0).all()


# ----------------------------------------------------------------------------- raster level
def test_sliver_fan_covers_a_square_exactly_once():
    """A square split into 400 slivers fanning from one corner (aspect ratio up to ~400),
    vertices on the 2^-8 grid: every pixel centre inside the square exactly once, none
    outside. The square's edges lie off pixel centres, so the expected coverage is closed."""
    x0, y0, s = 2.3, 1.7, 19.0
    k = 200
    t = np.arange(k + 1) / k
    far = [(x0 + s, y0 + s * ti) for ti in t[:-1]] + [(x0 + s - s * ti, y0 + s) for ti in t]
    far = [(np.round(x * 256) / 256, np.round(y * 256) / 256) for x, y in far]
    tris = [[(x0, y0), far[i], far[i + 1]] for i in range(len(far) - 1)]
    got = coverage_count(tri_setup(tris, 24, 24), 24, 24)
    c = np.arange(24) + 0.5
    inside = np.outer((c > y0) & (c < y0 + s), (c > x0) & (c < x0 + s)).astype(int)
    np.testing.assert_array_equal(got, inside)


def test_sub_pixel_triangles_tile_exactly_once():
    """A 60 x 60 grid of cells 0.3 pixel wide (7200 triangles, each far smaller than a
    pixel), on a grid that makes some centres fall exactly on edges and vertices: each centre
    in the half-open rectangle [x0, x1) x [y0, y1) once (the fill rule's inclusive left and top)."""
    x0, y0, step, n = 1.1, 0.8, 0.3, 60  # 0.3 is not a power of two: snapped to 2^-8 below
    xs = np.round((x0 + step * np.arange(n + 1)) * 256) / 256
    ys = np.round((y0 + step * np.arange(n + 1)) * 256) / 256
    tris = []
    for j in range(n):
        for i in range(n):
            a, b, c2, d = (xs[i], ys[j]), (xs[i + 1], ys[j]), (xs[i + 1], ys[j + 1]), (xs[i], ys[j + 1])
            tris += [[a, b, c2], [a, c2, d]] if (i + j) % 2 else [[a, b, d], [b, c2, d]]
    W = H = 21
    got = coverage_count(tri_setup(tris, W, H), W, H)
    cx = np.arange(W) + 0.5
    inside = np.outer((cx >= ys[0]) & (cx < ys[-1]), (cx >= xs[0]) & (cx < xs[-1])).astype(int)
    np.testing.assert_array_equal(got, inside)


def test_many_triangles_sharing_one_vertex_on_a_pixel_centre():
    """64 thin triangles around a vertex placed exactly on a pixel centre, and a fan whose
    edges pass through many pixel centres: exact rational reference, each centre once."""
    c = (8.5, 8.5)
    ang = 2 * np.pi * np.arange(64) / 64
    ring = [(np.round((c[0] + 7 * np.cos(a)) * 16) / 16, np.round((c[1] + 7 * np.sin(a)) * 16) / 16) for a in ang]
    tris = [[c, ring[i], ring[(i + 1) % 64]] for i in range(64)]
    got = coverage_count(tri_setup(tris, 17, 17), 17, 17)
    want = expected_count(tris, 17, 17)
    assert want.max() == 1 and got[8, 8] == 1
    np.testing.assert_array_equal(got, want)


# ----------------------------------------------------------------------------- pipeline
def ground_grid(n, size, z=0.0, jitter=0.0, seed=0):
    """An n x n grid of quads (2 n^2 triangles) in the plane z, optionally jittered in-plane."""
    u = np.linspace(-size, size, n + 1)
    X, Y = np.meshgrid(u, u)
    P = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], 1)
    if jitter:
        rng = np.random.default_rng(seed)
        inner = (np.abs(P[:, 0]) < size) & (np.abs(P[:, 1]) < size)
        P[inner, :2] += rng.uniform(-jitter, jitter, (int(inner.sum()), 2)) * (2 * size / n)
    i = lambda x, y: y * (n + 1) + x
    x, y = np.meshgrid(np.arange(n), np.arange(n))
    x, y = x.ravel(), y.ravel()
    T = np.concatenate([np.stack([i(x, y), i(x + 1, y), i(x + 1, y + 1)], 1),
                        np.stack([i(x, y), i(x + 1, y + 1), i(x, y + 1)], 1)])
    return mesh(P, T)


@pytest.mark.parametrize("case", ["under-and-behind", "huge-1e6", "jittered"])
def test_watertight_through_clipping(case):
    """A ground made of many triangles passing under and behind a low camera that looks at
    the horizon: triangles cross the near plane, the guard band and pass behind the eye; the
    shared edges are clipped from both sides. Property: after the pipeline's clipping and
    snapping every pixel centre is covered at most once, and exactly once where the float64
    ray hits the ground between the near and far planes (pixels whose ray passes within
    1e-9 of the boundary excepted: none here)."""
    n, size, jitter = {"under-and-behind": (24, 60.0, 0.0), "huge-1e6": (8, 1e6, 0.0), "jittered": (20, 40.0, 0.3)}[case]
    g = ground_grid(n, size, jitter=jitter, seed=3)
    cam = camera_look_at((0.3, -0.2, 1.0), (0.5, 30.0, 0.6), clip_start=0.5, clip_end=1e7 if size > 1e5 else 120.0)
    sc = scene([g], [EMIT], [], cam, 64, 48)
    cov = pipeline_coverage(sc)
    model = CameraModel.from_scene(cam, sc.render)
    tris = g.positions[g.triangles]
    hits = ray_triangle_hits(model, tris, 64, 48, cam.clip_start, cam.clip_end)
    assert cov.max() <= 1, f"{int((cov > 1).sum())} pixel centres covered twice"
    assert hits.sum() > 500 and (hits == 0).sum() > 300
    # a ray through a shared edge counts 2 in the float64 reference: any hit means covered
    np.testing.assert_array_equal(cov, (hits > 0).astype(int))
    for img in all_modes(sc).values():
        np.testing.assert_array_equal(img[..., 3], (hits > 0).astype(np.float32))


def test_triangle_with_a_vertex_behind_the_camera():
    """One vertex behind the eye (w < 0), two in front: clipped, never inverted; covered
    exactly where the float64 ray-triangle test hits at depth >= near."""
    cam = down_camera(5.0, clip_start=0.5)
    tri = np.array([[-2.0, -1.5, 0.0], [2.5, -1.0, 0.5], [0.3, 1.0, 8.0]])
    m = mesh(tri, [[0, 1, 2]], N=np.broadcast_to([0.0, -0.9701425, 0.2425356], (1, 3, 3)).copy())
    sc = scene([m], [MAT], [LIGHT], cam, 48, 48)
    want = ray_triangle_hits(CameraModel.from_scene(cam, sc.render), [tri], 48, 48, 0.5, 1000.0)
    assert want.sum() > 100 and (want == 0).sum() > 100
    for img in all_modes(sc).values():
        np.testing.assert_array_equal(img[..., 3], want.astype(np.float32))


def test_triangles_entirely_behind_the_camera_or_through_the_eye():
    """Behind the eye: nothing drawn. In a plane through the eye (seen edge-on): nothing drawn.
    A vertex exactly at the eye: finite, nothing drawn when the triangle is edge-on."""
    cam = down_camera(5.0)
    cases = {
        "behind": [[-1, -1, 6.0], [1, -1, 6.0], [0, 1, 7.0]],
        "plane-through-eye": [[-1, -1, 5.0], [1, -1, 5.0], [0, 1, 5.0]],
        "vertex-at-eye": [[0, 0, 5.0], [1, 0, 0.0], [0, 1, 0.0]],
        "vertical-through-axis": [[0, -1, 0.0], [0, 1, 0.0], [0, 0, 10.0]],
    }
    for name, tri in cases.items():
        sc = scene([mesh(tri, [[0, 1, 2]])], [MAT], [LIGHT], cam, 24, 24)
        for key, img in all_modes(sc).items():
            assert (img[..., 3] == 0).all(), (name, key)


@pytest.mark.parametrize("near,expected", [(0.5, 1.0), (0.5 + 2 ** -40, 0.0), (0.5 - 2 ** -40, 1.0)])
def test_triangle_exactly_on_the_near_plane(near, expected):
    """A quad at view depth exactly 0.5 (camera at z = 4, quad at z = 3.5: both exact in
    binary): with clip_start = 0.5 it is drawn (the near plane is closed, depth >= near), a
    hair beyond it is not, a hair before it is. Colours finite in every mode."""
    cam = down_camera(4.0, clip_start=near)
    sc = scene([quad(z=3.5, half=2.0)], [MAT], [LIGHT], cam, 16, 16)
    for key, img in all_modes(sc).items():
        assert (img[..., 3] == expected).all(), key


def test_triangle_crossing_the_near_plane_at_the_pixel_centres():
    """A quad tilted so the near plane cuts it: covered iff the float64 hit depth >= near
    (ray-triangle test on both triangles)."""
    a = np.radians(50.0)
    R = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    q = quad(half=6.0)
    P = q.positions @ R.T + [0.0, 0.0, 3.0]
    m = replace(q, positions=P, corner_normals=np.broadcast_to(R @ [0, 0, 1.0], (2, 3, 3)).copy())
    cam = down_camera(5.0, clip_start=1.7)
    sc = scene([m], [MAT], [LIGHT], cam, 40, 40)
    want = ray_triangle_hits(CameraModel.from_scene(cam, sc.render), P[q.triangles], 40, 40, 1.7, 1000.0)
    assert (want > 0).sum() > 200 and (want == 0).sum() > 200
    for img in all_modes(sc).values():
        np.testing.assert_array_equal(img[..., 3], (want > 0).astype(np.float32))


# ----------------------------------------------------------------------------- closed meshes
def test_closed_mesh_with_mixed_orientation():
    """One mesh holding an outward sphere and an inverted sphere (flipped winding and normals,
    as a user mesh with one part's normals flipped): the far-side skipping of closed meshes
    must not apply (the inverted part's near side is 'turned away'). Regression: it did, and
    the inverted sphere showed its inside (0.40 error). Reference: the same two spheres as
    two meshes, and the mesh made non-closed by one extra degenerate triangle."""
    a = uv_sphere(1.0, 24, 12, center=(-1.5, 0.0, 0.0))
    b = uv_sphere(0.8, 24, 12, center=(1.5, 0.0, 0.0))
    bt = b.triangles[:, ::-1].copy()
    bn = -b.corner_normals[:, ::-1]
    nv = len(a.positions)
    P = np.concatenate([a.positions, b.positions])
    T = np.concatenate([a.triangles, bt + nv])
    N = np.concatenate([a.corner_normals, bn])
    mixed = Mesh("mixed", P, T, N, np.zeros(len(T), np.int64))
    separate = [a, Mesh("b", b.positions, bt, bn, b.material_index)]
    opened = Mesh("open", P, np.concatenate([T, [[0, 0, 1]]]), np.concatenate([N, N[:1]]), np.zeros(len(T) + 1, np.int64))
    light = Light(type="point", position=(0.0, -2.0, 5.0))
    for mode in MODES:
        imgs = [render_checked(scene(ms, [MAT], [light], down_camera(6.0), 64, 32), precision="float64", shading=mode)
                for ms in ([mixed], separate, [opened])]
        np.testing.assert_array_equal(imgs[0], imgs[1], err_msg=mode)
        np.testing.assert_array_equal(imgs[0], imgs[2], err_msg=mode)


def test_scene_without_materials_uses_the_default_material():
    """Through the API a Scene may hold meshes and no materials: the renderer then uses the
    default Material() (render.py). Regression: the shading plan indexed the empty tuple
    (IndexError). Reference: the same scene with materials=(Material(),)."""
    base = scene([quad(half=1.5)], [Material()], [LIGHT], down_camera(5.0), 24, 24)
    bare = replace(base, materials=())
    want = all_modes(base)
    for key, img in all_modes(bare).items():
        np.testing.assert_array_equal(img, want[key], err_msg=str(key))
