"""Property-based tests (hypothesis) of the rasterizer and the lighting.

- Random triangles: coverage equals the exact rational point-in-triangle test with the fill
  rule p + (eps, eps^2) (tests/test_raster.covers_exact).
- Random planar triangulations (Delaunay of random points): every pixel centre inside the
  convex hull covered exactly once, none outside (centres within 1e-9 of the hull edge may
  go either way); the same through the whole pipeline (transform, clipping, snapping) for a
  random triangulated patch placed in 3D in front of, across or behind the near plane.
- Random lights and materials on a sphere and a ground quad: every output finite, alpha 0 or
  1, and each colour channel within the bounds the equation implies,
  Ke + Ia Ka <= I <= Ke + Ia Ka + sum_l att_max_l (Ia_l Ka + Id_l Kd + Is_l Ks),
  att_max_l = 1 / max(kc + kl d_l + kq d_l^2, 1e-20) with d_l the light's distance to the
  nearest surface (phong_tools.oracles.reference.equation_bounds).

Reproducible: derandomized, no example database, bounded example counts.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay

from phong_core.builders import camera_look_at, uv_sphere
from phong_core.scene import Light, Material, Render, Scene, Shading
from phong_tools.oracles.reference import equation_bounds
from phong_tools.oracles.simple_scenes import mesh
from phong_tools.oracles.stability import EPS32, render_checked

from tests.core.test_raster import coverage_count, covers_exact, tri_setup
from tests.stability.test_stability_geometry import pipeline_coverage, ray_triangle_hits

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

FAST = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
SLOWER = settings(FAST, max_examples=60)

GRID = 1 / 64  # vertices on a 2^-6 grid: exactly representable, exact rational reference


def grid_coord(lo, hi):
    return st.integers(int(lo / GRID), int(hi / GRID)).map(lambda k: k * GRID)


point = st.tuples(grid_coord(-3, 15), grid_coord(-3, 15))


@pytest.mark.slow
@FAST
@given(st.lists(st.tuples(point, point, point), min_size=1, max_size=4))
def test_random_triangles_match_the_exact_fill_rule(tris):
    """Any triangles (degenerate, slivers, sub-pixel, partly off-image): coverage equals the
    exact rational reference pixel by pixel."""
    W = H = 12
    got = coverage_count(tri_setup(tris, W, H), W, H)
    want = np.zeros((H, W), dtype=int)
    from fractions import Fraction

    for j in range(H):
        for i in range(W):
            p = (Fraction(2 * i + 1, 2), Fraction(2 * j + 1, 2))
            want[j, i] = sum(covers_exact(t, *p) for t in tris)
    np.testing.assert_array_equal(got, want)


def _hull_margin(pts, cx, cy):
    """Signed distance-like margin of points to the convex hull of pts (> 0 inside)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(pts)
    eq = hull.equations  # a x + b y + c <= 0 inside, (a, b) unit
    return -(np.stack([cx, cy], -1) @ eq[:, :2].T + eq[:, 2]).max(axis=-1)


@FAST
@given(st.lists(point, min_size=3, max_size=40, unique=True), st.integers(0, 3))
def test_random_triangulations_cover_each_centre_once(pts, rotate):
    """Delaunay triangulations of random grid points (shared edges and vertices everywhere,
    many on pixel centres): the convex hull's interior exactly once, nothing outside."""
    P = np.array(pts, dtype=float)
    if np.linalg.matrix_rank(P - P[0]) < 2:
        return  # collinear points have no triangulation
    tri = Delaunay(P)
    T = np.roll(tri.simplices, rotate % 3, axis=1)  # which vertex comes first does not matter
    tris = [[tuple(P[a]), tuple(P[b]), tuple(P[c])] for a, b, c in T]
    W = H = 12
    got = coverage_count(tri_setup(tris, W, H), W, H)
    cx, cy = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    margin = _hull_margin(P, cx, cy)
    assert got.max() <= 1, f"{int((got > 1).sum())} centres covered twice"
    np.testing.assert_array_equal(got[margin > 1e-9], 1)
    np.testing.assert_array_equal(got[margin < -1e-9], 0)


@pytest.mark.slow
@SLOWER
@given(st.integers(0, 2 ** 32 - 1), st.floats(-4.0, 1.5) | st.floats(2.4, 3.6), st.floats(-1.2, 1.2),
       st.floats(0.2, 3.0))
def test_random_patch_through_the_pipeline(seed, depth, tilt, scale):
    """A random triangulated patch (Delaunay of 30 random points) placed in 3D at a random
    depth and tilt in front of a camera, possibly crossing the near plane or passing behind
    the eye: after the renderer's own clipping and snapping, at most one raster triangle per
    centre, and exactly one wherever the float64 ray-triangle test hits a face clearly (hit
    barycentrics and depth at least 1e-7 away from the face's edges and the clip planes)."""
    rng = np.random.default_rng(seed)
    uv = rng.uniform(-1.0, 1.0, (30, 2)) * scale * 3
    T = Delaunay(uv).simplices
    c, s = np.cos(tilt), np.sin(tilt)
    P = np.stack([uv[:, 0], uv[:, 1] * c, uv[:, 1] * s + depth], axis=1)
    m = mesh(P, T)
    cam = camera_look_at((0.1, 0.05, 3.0), (0.0, 0.0, -10.0), up=(0.0, 1.0, 0.0), clip_start=0.4, clip_end=50.0)
    mat = Material(emission=(1.0, 1.0, 1.0), diffuse=(0, 0, 0), specular=(0, 0, 0))
    sc = Scene(camera=cam, render=Render(32, 24), meshes=(m,), materials=(mat,))
    cov = pipeline_coverage(sc)
    from phong_core.camera import CameraModel

    model = CameraModel.from_scene(cam, sc.render)
    hits = ray_triangle_hits(model, P[T], 32, 24, cam.clip_start, cam.clip_end)
    clear_hit = ray_triangle_hits(model, _shrunk(P[T], 1e-7), 32, 24, cam.clip_start * (1 + 1e-7), cam.clip_end)
    near_miss = ray_triangle_hits(model, _shrunk(P[T], -1e-7), 32, 24, cam.clip_start * (1 - 1e-7), cam.clip_end)
    event("patch visible" if hits.any() else "patch not visible")
    event("patch crosses the near plane" if (P[:, 2] > 3.0 - cam.clip_start).any() and hits.any() else "in front")
    assert cov.max() <= 1
    assert (cov[clear_hit > 0] == 1).all(), "a clear hit is not covered"
    assert (cov[near_miss == 0] == 0).all(), "a clear miss is covered"
    img = render_checked(sc, precision="float32")
    np.testing.assert_array_equal(img[..., 3], cov.astype(np.float32))


def _shrunk(tris, eps):
    """Triangles shrunk toward their centroids by a relative eps (a strictly-inside test)."""
    c = tris.mean(axis=1, keepdims=True)
    return c + (tris - c) * (1 - eps)


# ----------------------------------------------------------------------------- lighting
colour = st.tuples(*[st.floats(0.0, 2.0)] * 3)
position = st.tuples(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0), st.floats(-1.0, 5.0))
direction = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).filter(
    lambda v: sum(x * x for x in v) > 1e-6)
attenuation = st.sampled_from([0.0, 1.0]) | st.floats(0.0, 2.0)
cutoff = st.sampled_from([0.0, 90.0, 180.0]) | st.floats(0.0, 90.0)


@st.composite
def lights(draw):
    kind = draw(st.sampled_from(["point", "directional", "spot"]))
    kw = dict(type=kind, ambient=draw(colour), diffuse=draw(colour), specular=draw(colour))
    if kind != "directional":
        kw.update(position=draw(position), constant_attenuation=draw(attenuation),
                  linear_attenuation=draw(attenuation), quadratic_attenuation=draw(attenuation))
    if kind != "point":
        kw["direction"] = draw(direction)
    if kind == "spot":
        kw.update(spot_cutoff=draw(cutoff), spot_exponent=draw(st.sampled_from([0.0, 128.0, 1e4]) | st.floats(0, 300)))
    return Light(**kw)


materials = st.builds(Material, ambient=colour, diffuse=colour, specular=colour, emission=colour,
                      shininess=st.sampled_from([0.0, 1e4, 1e6]) | st.floats(0.0, 200.0))

SPHERE = uv_sphere(1.0, 16, 8, center=(0.0, 0.0, 1.0))
GROUND = mesh([[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], [[0, 1, 2], [0, 2, 3]], material=1)


def surface_distance(p):
    """Distance from p to the nearest point of the sphere (centre (0,0,1), r 1) or the ground."""
    p = np.asarray(p, float)
    d_sphere = abs(np.linalg.norm(p - [0.0, 0.0, 1.0]) - 1.0)
    q = np.clip(p, [-3, -3, 0], [3, 3, 0])
    return min(d_sphere, float(np.linalg.norm(p - q)))


@SLOWER
@given(st.lists(lights(), min_size=1, max_size=3), materials, materials, colour,
       st.sampled_from(["flat", "gouraud", "phong"]), st.sampled_from(["phong", "blinn"]),
       st.sampled_from(["local", "infinite"]), st.booleans(), st.sampled_from(["float32", "float64"]))
def test_random_lights_and_materials_stay_finite_and_bounded(ls, m0, m1, ambient, mode, spec, viewer, two_sided, prec):
    cam = camera_look_at((0.5, -5.0, 3.0), (0.0, 0.0, 0.8), clip_start=0.1, clip_end=100.0)
    sc = Scene(camera=cam, render=Render(24, 20), meshes=(SPHERE, GROUND), materials=(m0, m1), lights=tuple(ls),
               ambient=ambient, background=(0.3, 0.2, 0.1),
               shading=Shading(mode=mode, specular=spec, viewer=viewer, two_sided=two_sided))
    img = render_checked(sc, precision=prec, plan="full")
    cov = img[..., 3] == 1
    assert cov.sum() > 100 and (~cov).sum() > 10
    np.testing.assert_array_equal(img[~cov][:, :3], np.broadcast_to(np.float32([0.3, 0.2, 0.1]), (int((~cov).sum()), 3)))
    # float32 sees positions to 2^-24 of their camera-relative size (<= 9 here)
    slack = 8 * EPS32 * 9.0 if prec == "float32" else 0.0
    dmin = [max(0.0, surface_distance(l.position) - slack) if l.type != "directional" else 0.0 for l in ls]
    lo, hi = equation_bounds([m0, m1], ls, ambient, dmin=dmin)
    c = img[..., :3][cov].astype(np.float64)
    tol = 1e-5 * (1 + hi)  # float32 rounding of sums of terms up to hi
    assert (c >= lo - tol).all(), f"below the lower bound {lo}: {c.min(axis=0)}"
    assert (c <= hi + tol).all(), f"above the upper bound {hi}: {c.max(axis=0)}"


@SLOWER
@given(st.lists(lights(), min_size=1, max_size=2), materials, st.sampled_from(["flat", "gouraud", "phong"]))
def test_clamped_vertex_colours_stay_in_unit_range(ls, m, mode):
    """OpenGL's per-vertex clamping: every output in [0, 1] whatever the intensities."""
    cam = camera_look_at((0.5, -5.0, 3.0), (0.0, 0.0, 0.8))
    sc = Scene(camera=cam, render=Render(16, 12), meshes=(SPHERE,), materials=(m,), lights=tuple(ls),
               shading=Shading(mode=mode, clamp_vertex_colors=True))
    for prec in ("float32", "float64"):
        img = render_checked(sc, precision=prec)
        assert img[..., :3].min() >= 0.0 and img[..., :3].max() <= 1.0
