"""Rasterization: the fill rule covers shared edges and vertices exactly once; clipping.

Expected coverage comes from independent point-in-polygon tests done in exact rational
arithmetic (fractions.Fraction) with the same tie-breaking convention stated in raster.py:
a pixel centre on an edge belongs to the side that p + (eps, eps^2) falls on.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from phong_core import raster, render
from phong_core.scene import Light, Material, Shading
from phong_tools.oracles.simple_scenes import down_camera, scene

BITS = 8


def tri_setup(tris_xy, width, height, bits=BITS):
    """(T, 3, 2) raster coordinates (exactly representable) -> RasterTriangles."""
    xy = np.asarray(tris_xy, dtype=np.float64)
    X = raster.snap(xy[..., 0].T, bits)
    Y = raster.snap(xy[..., 1].T, bits)
    key = np.zeros((3, xy.shape[0]))
    return raster.setup(X, Y, key, np.arange(xy.shape[0]), width, height, bits)


def coverage_count(tri: raster.RasterTriangles, width: int, height: int) -> np.ndarray:
    """How many triangles cover each pixel centre, ignoring depth: every fragment that
    raster.tiles / raster.fragments produce, counted per pixel."""
    stride = width + raster.TILE
    count = np.zeros((height + raster.TILE) * stride, dtype=np.int64)
    for kx, ky, t, ox, oy in raster.tiles(tri, 0, height):
        for pix, _, _ in raster.fragments(tri, kx, ky, t, ox, oy, stride, 0, None):
            np.add.at(count, pix, 1)
    return count.reshape(height + raster.TILE, stride)[:height, :width]


def covers_exact(tri, px, py) -> bool:
    """Is the pixel centre (px, py) inside triangle ``tri`` after the (eps, eps^2) perturbation?"""
    (x0, y0), (x1, y1), (x2, y2) = [(Fraction(a), Fraction(b)) for a, b in tri]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if area == 0:
        return False
    sign = 1 if area > 0 else -1
    for (ax, ay), (bx, by) in (((x1, y1), (x2, y2)), ((x2, y2), (x0, y0)), ((x0, y0), (x1, y1))):
        e = ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) * sign
        de_dx = -(by - ay) * sign  # derivative of e along +x, then along +y
        de_dy = (bx - ax) * sign
        if e < 0 or (e == 0 and (de_dx < 0 or (de_dx == 0 and de_dy <= 0))):
            return False
    return True


def expected_count(tris, width, height):
    out = np.zeros((height, width), dtype=int)
    for j in range(height):
        for i in range(width):
            p = (Fraction(2 * i + 1, 2), Fraction(2 * j + 1, 2))
            out[j, i] = sum(covers_exact(t, *p) for t in tris)
    return out


def fan(center, radius, k, rotation=0.0, snap=1 / 16):
    """Triangles around ``center`` covering a k-gon, vertices snapped to 1/16 pixel."""
    ang = rotation + 2 * np.pi * np.arange(k) / k
    ring = np.stack([center[0] + radius * np.cos(ang), center[1] + radius * np.sin(ang)], axis=1)
    ring = np.round(ring / snap) * snap
    c = np.round(np.asarray(center) / snap) * snap
    return [[tuple(c), tuple(ring[i]), tuple(ring[(i + 1) % k])] for i in range(k)]


@pytest.mark.parametrize("center,k,rot", [
    ((8.5, 8.5), 7, 0.0),  # the shared vertex exactly on a pixel centre
    ((8.0, 8.0), 6, 0.0),  # on a pixel corner, edges along pixel-centre rows and columns
    ((8.25, 7.75), 9, 0.3),
    ((8.5, 8.0), 4, np.pi / 4),  # axis-aligned edges through pixel centres
])
def test_fan_covers_each_pixel_once(center, k, rot):
    tris = fan(center, 6.0, k, rot)
    got = coverage_count(tri_setup(tris, 17, 17), 17, 17)
    want = expected_count(tris, 17, 17)
    assert want.max() == 1, "the fan itself must not overlap"
    np.testing.assert_array_equal(got, want)
    # the shared vertex's pixel: covered exactly once when it is a pixel centre
    if center == (8.5, 8.5):
        assert got[8, 8] == 1


def test_grid_of_quads_covers_rectangle_exactly_once():
    """A 5 x 4 grid of quads on half-pixel lines: coverage is the half-open rectangle."""
    x0, y0, step = 2.5, 1.5, 3.0
    tris = []
    for gy in range(4):
        for gx in range(5):
            a = (x0 + gx * step, y0 + gy * step)
            b = (a[0] + step, a[1])
            c = (a[0] + step, a[1] + step)
            d = (a[0], a[1] + step)
            tris += [[a, b, c], [a, c, d]] if (gx + gy) % 2 else [[a, b, d], [b, c, d]]
    got = coverage_count(tri_setup(tris, 20, 16), 20, 16)
    cx = np.arange(20) + 0.5
    cy = np.arange(16) + 0.5
    inside_x = (cx >= x0) & (cx < x0 + 5 * step)  # p + (eps, eps^2): left and top edges inclusive
    inside_y = (cy >= y0) & (cy < y0 + 4 * step)
    np.testing.assert_array_equal(got, np.outer(inside_y, inside_x).astype(int))


def test_random_triangulations_are_watertight():
    """Random point sets fan-triangulated around their centroid: every centre once."""
    rng = np.random.default_rng(7)
    for trial in range(20):
        k = int(rng.integers(3, 12))
        c = rng.uniform(6, 10, size=2)
        ang = np.sort(rng.uniform(0, 2 * np.pi, size=k))
        r = rng.uniform(2, 6, size=k)
        ring = np.round((c + np.stack([r * np.cos(ang), r * np.sin(ang)], 1)) * 64) / 64
        cc = np.round(c * 64) / 64
        tris = [[tuple(cc), tuple(ring[i]), tuple(ring[(i + 1) % k])] for i in range(k)]
        if any(_cross(t) <= 0 for t in tris):  # a reflex step would fold the fan; skip that sample
            continue
        got = coverage_count(tri_setup(tris, 17, 17), 17, 17)
        np.testing.assert_array_equal(got, expected_count(tris, 17, 17), err_msg=f"trial {trial}")


def _cross(t):
    (x0, y0), (x1, y1), (x2, y2) = t
    return (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)


def test_large_triangle_tiles_cover_exactly():
    """A triangle larger than a tile (16 px) is cut into tiles; coverage still exact."""
    tris = [[(0.3, 0.7), (70.1, 5.2), (20.6, 50.9)], [(0.3, 0.7), (20.6, 50.9), (-3.0, 40.0)]]
    got = coverage_count(tri_setup(tris, 72, 56), 72, 56)
    np.testing.assert_array_equal(got, expected_count(tris, 72, 56))


def test_depth_resolves_to_nearest_and_ties_deterministically():
    # two overlapping squares at different keys: the nearer wins everywhere they overlap
    sq = lambda x0, x1: [[(x0, 1.0), (x1, 1.0), (x1, 7.0)], [(x0, 1.0), (x1, 7.0), (x0, 7.0)]]
    xy = np.asarray(sq(1.0, 6.0) + sq(3.0, 8.0), dtype=float)
    X, Y = raster.snap(xy[..., 0].T, BITS), raster.snap(xy[..., 1].T, BITS)
    key = np.array([[0.5] * 3, [0.5] * 3, [0.2] * 3, [0.2] * 3]).T
    rt = raster.setup(X, Y, key, np.arange(4), 10, 8, BITS)
    ids = raster.rasterize(rt, 10, 8)
    assert (ids[2:6, 3:6] >= 2).all()  # overlap: the second square (key 0.2) is in front
    assert (ids[2:6, 1:3] <= 1).all() and (ids[2:6, 1:3] >= 0).all()
    # equal keys: the higher triangle index wins, whatever the processing order
    key[:] = 0.3
    rt = raster.setup(X, Y, key, np.arange(4), 10, 8, BITS)
    assert (raster.rasterize(rt, 10, 8)[2:6, 3:6] >= 2).all()


def _ground_scene(cam, size=200.0, width=64, height=48):
    from phong_tools.oracles.simple_scenes import quad

    emit = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=(1.0, 0.5, 0.25))
    return scene([quad(half=size)], [emit], [], cam, width, height)


def test_ground_plane_under_and_behind_the_camera():
    """A huge ground plane below a camera looking at the horizon: it passes under and behind
    the eye, so triangles cross the near plane. A pixel must be covered exactly when its ray
    hits the plane between the near and far clipping planes (ray-plane test in the test)."""
    from phong_core.builders import camera_look_at

    eye = np.array([0.0, 0.0, 1.0])
    cam = camera_look_at(eye, (0.0, 10.0, 0.8), clip_start=0.5, clip_end=150.0)
    sc = _ground_scene(cam)
    img = render(sc).rgba
    # expected from rays: the camera basis built here from the look-at definition
    fwd = np.array([0.0, 10.0, -0.2]); fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0, 0, 1.0]); right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    W, H = 64, 48
    half = 18.0 / 50.0
    px = (np.arange(W) + 0.5 - W / 2) / (W / 2) * half
    py = (H / 2 - np.arange(H) - 0.5) / (W / 2) * half
    dirs = fwd + px[None, :, None] * right + py[:, None, None] * up  # depth-1 rays
    t = -eye[2] / dirs[..., 2]  # view depth of the hit (dirs have unit forward component)
    hit = (dirs[..., 2] < 0) & (t >= 0.5) & (t <= 150.0)
    hitpt = eye + t[..., None] * dirs
    hit &= (np.abs(hitpt[..., 0]) <= 200) & (np.abs(hitpt[..., 1]) <= 200)
    covered = img[..., 3] == 1
    assert hit.sum() > 100 and (~hit).sum() > 100
    mismatch = covered != hit
    # only pixels whose ray meets the plane within float rounding of a clip boundary may differ
    assert mismatch.sum() <= 2, f"{mismatch.sum()} pixels differ from the ray-plane coverage"
    np.testing.assert_allclose(img[covered][:, :3], np.broadcast_to([1.0, 0.5, 0.25], (int(covered.sum()), 3)), rtol=1e-6)


def test_near_plane_cuts_geometry_in_view():
    """Looking down at a plane 1 unit away with clip_start 1.5: nothing is drawn; with 0.5 all."""
    emit = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=(1, 1, 1))
    from phong_tools.oracles.simple_scenes import quad

    for near, expect in ((1.5, 0.0), (0.5, 1.0), (1.0 - 1e-9, 1.0)):
        sc = scene([quad(half=5.0)], [emit], [], down_camera(1.0, clip_start=near), 16, 16)
        assert render(sc).rgba[..., 3].mean() == expect, near


def test_tilted_plane_crossing_the_near_plane():
    """A plane tilted so the near plane cuts it mid-image: covered iff hit depth >= near."""
    from phong_tools.oracles.simple_scenes import quad
    from phong_core.scene import Mesh

    q = quad(half=20.0)
    # rotate the quad 60 degrees about X and lift it so it passes through the near plane
    a = np.radians(60.0)
    R = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    P = q.positions @ R.T + [0, 0, 0.0]
    mesh = Mesh("tilt", P, q.triangles, np.broadcast_to(R @ [0, 0, 1.0], (2, 3, 3)).copy(), q.material_index)
    emit = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=(1, 1, 1))
    cam = down_camera(2.0, clip_start=1.9)
    sc = scene([mesh], [emit], [], cam, 40, 40)
    img = render(sc).rgba
    from phong_tools.oracles.reference import pinhole_rays

    d = pinhole_rays(40, 40)
    n = R @ [0, 0, 1.0]
    eye = np.array([0, 0, 2.0])
    t = -(eye @ n) / (d @ n)
    depth = t * -d[..., 2]
    hit = (t > 0) & (depth >= 1.9)
    covered = img[..., 3] == 1
    assert hit.any() and (~hit).any()
    assert (covered != hit).sum() <= 1
