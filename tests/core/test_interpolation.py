"""Perspective-correct against screen-space (the course's scanline) interpolation.

A quad tilted away from a straight-down camera, Gouraud-shaded with different colours at its
corners: screen-space interpolation must be affine in pixel coordinates inside each triangle,
with the affine map computed here from the projected corners; perspective-correct
interpolation must follow the 1/w weighting instead, computed here from the ray-plane hit.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import render
from phong_core.scene import Material, Mesh, Shading
from phong_tools.oracles.reference import pinhole_rays
from phong_tools.oracles.simple_scenes import down_camera, scene

from tests.support.helpers import phong_reference

W = H = 40
H_CAM = 4.0
MAT = Material(ambient=(0, 0, 0), diffuse=(0.9, 0.8, 0.7), specular=(0, 0, 0))


def tilted():
    # corners at different heights: z from 0 (near edge) down to -3 (far edge)
    P = np.array([[-1.5, -1.5, 0.0], [1.5, -1.5, 0.0], [1.5, 1.5, -3.0], [-1.5, 1.5, -3.0]])
    T = np.array([[0, 1, 2], [0, 2, 3]])
    n = np.cross(P[1] - P[0], P[2] - P[0])
    n /= np.linalg.norm(n)
    return Mesh("tilt", P, T, np.broadcast_to(n, (2, 3, 3)).copy(), np.zeros(2, int)), P, n


def corner_colors(P, n, light):
    return phong_reference(P, np.broadcast_to(n, P.shape), (0, 0, H_CAM), MAT, [light], (0, 0, 0))


def project(P):
    """Raster coordinates of world points for the down camera (independent pinhole)."""
    scale = 36.0 / 50.0 / W
    d = P - np.array([0, 0, H_CAM])
    x = d[:, 0] / -d[:, 2] / scale + W / 2
    y = H / 2 - d[:, 1] / -d[:, 2] / scale
    return np.stack([x, y], axis=1)


def bary2d(p, a, b, c):
    m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
    uv = np.linalg.solve(m, (p - a).T).T
    return np.stack([1 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], axis=1)


@pytest.mark.parametrize("interp", ["screen", "perspective"])
def test_gouraud_interpolation(interp):
    from phong_core.scene import Light

    light = Light(type="point", position=(-2.0, -2.0, 1.0), diffuse=(1, 1, 1), specular=(0, 0, 0))
    mesh, P, n = tilted()
    sc = scene([mesh], [MAT], [light], down_camera(H_CAM), W, H,
               shading=Shading(mode="gouraud", interpolation=interp), ambient=(0, 0, 0))
    img = render(sc, precision="float64").rgba
    C = corner_colors(P, n, light)
    px, py = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    pix = np.stack([px.ravel(), py.ravel()], axis=1)
    covered = img[..., 3].ravel() == 1
    assert covered.sum() > 200
    expected = np.zeros((W * H, 3))
    inside_any = np.zeros(W * H, bool)
    if interp == "screen":
        S = project(P)
        for tri in ([0, 1, 2], [0, 2, 3]):
            b = bary2d(pix, *S[tri])
            inside = (b > 1e-9).all(axis=1)
            expected[inside] = b[inside] @ C[tri]
            inside_any |= inside
    else:
        d = pinhole_rays(W, H).reshape(-1, 3)
        eye = np.array([0, 0, H_CAM])
        t = ((P[0] - eye) @ n) / (d @ n)
        X = eye + t[:, None] * d
        for tri in ([0, 1, 2], [0, 2, 3]):
            a, bb, c = P[tri]
            m = np.stack([bb - a, c - a], axis=1)
            uv = np.linalg.lstsq(m, (X - a).T, rcond=None)[0].T
            b = np.stack([1 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], axis=1)
            inside = (b > 1e-9).all(axis=1)
            expected[inside] = b[inside] @ C[tri]
            inside_any |= inside
    mask = inside_any & covered
    np.testing.assert_allclose(img[..., :3].reshape(-1, 3)[mask], expected[mask], rtol=1e-6, atol=1e-6)


def test_the_two_interpolations_differ_on_a_tilted_quad():
    from phong_core.scene import Light

    light = Light(type="point", position=(-2.0, -2.0, 1.0), diffuse=(1, 1, 1), specular=(0, 0, 0))
    mesh, P, n = tilted()
    base = scene([mesh], [MAT], [light], down_camera(H_CAM), W, H, ambient=(0, 0, 0), shading=Shading(mode="gouraud"))
    a = render(base.with_shading(interpolation="screen")).rgba
    b = render(base.with_shading(interpolation="perspective")).rgba
    assert np.abs(a - b).max() > 0.01
