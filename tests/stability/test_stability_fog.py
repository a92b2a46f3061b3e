"""Fog at its limits: linear with start == end, exp / exp2 with density 0 and very large.

An emissive quad makes the lit colour a known constant C, so the image is the fog blend
f C + (1 - f) C_fog with f from the closed form (glspec21 section 3.10), at eye depth |z|
(the quad parallel to the image: every pixel at depth 5 exactly) or on a tilted quad whose
per-pixel depth is computed here from the ray-plane intersection.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core.scene import Fog, Material
from phong_tools.oracles.reference import pinhole_rays
from phong_tools.oracles.simple_scenes import down_camera, mesh, quad, scene
from phong_tools.oracles.stability import MODES, PRECISIONS, render_checked

C = np.array([0.9, 0.5, 0.1])
C_FOG = np.array([0.2, 0.3, 0.4])
EMIT = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=tuple(C))
W = H = 24

# numpy floating-point warnings anywhere (overflow, invalid) fail these tests
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def flat_scene(fog, z=0.0):
    """Quad parallel to the image at eye depth 5 - z, larger than the view, plus background."""
    return scene([quad(z=z, half=10.0)], [EMIT], [], down_camera(5.0), W, H, fog=fog, background=(0.05, 0.06, 0.07))


def tilted_scene(fog):
    """A plane through (0, 0, 0) tilted 40 degrees about X: depth varies from ~3.5 to ~7."""
    a = np.radians(40.0)
    n = np.array([0.0, -np.sin(a), np.cos(a)])
    u = np.array([1.0, 0.0, 0.0])
    v = np.cross(n, u)
    P = np.array([-u - v, u - v, u + v, -u + v]) * 20.0
    return scene([mesh(P, [[0, 1, 2], [0, 2, 3]], N=np.broadcast_to(n, (2, 3, 3)).copy())], [EMIT], [],
                 down_camera(5.0), W, H, fog=fog), n


def tilted_depth(n):
    d = pinhole_rays(W, H)
    eye = np.array([0.0, 0.0, 5.0])
    t = -(eye @ n) / (d @ n)
    return t * -d[..., 2]  # view depth |z_eye| of the hit


def expect(f):
    f = np.asarray(f, float)[..., None]
    return f * C + (1 - f) * C_FOG


def each_render(sc):
    for mode in MODES:
        for prec in PRECISIONS:
            yield (mode, prec), render_checked(sc, f"{mode}/{prec}", shading=mode, precision=prec)


@pytest.mark.parametrize("edge", [3.0, 5.0, 7.0])
def test_linear_start_equals_end_is_a_step(edge):
    """start == end: f = 1 nearer than end, 0 from end on (documented in fog.py; the
    formula's 0/0). The quad is at depth 5 exactly: edge 5 puts every pixel on the step."""
    fog = Fog(mode="linear", start=edge, end=edge, color=tuple(C_FOG))
    f = 1.0 if 5.0 < edge else 0.0
    for key, img in each_render(flat_scene(fog)):
        np.testing.assert_allclose(img[..., :3], np.broadcast_to(expect(f), (H, W, 3)), rtol=1e-6, err_msg=str(key))


def test_linear_start_equals_end_on_a_tilted_plane():
    """The step crosses the image where the depth reaches 5; pixels within 1e-6 of it skipped."""
    sc, n = tilted_scene(Fog(mode="linear", start=5.0, end=5.0, color=tuple(C_FOG)))
    z = tilted_depth(n)
    ok = np.abs(z - 5.0) > 1e-6
    assert (z < 4.9).any() and (z > 5.1).any()
    for key, img in each_render(sc):
        assert (img[..., 3] == 1).all()
        np.testing.assert_allclose(img[..., :3][ok], expect((z < 5.0).astype(float))[ok], rtol=1e-6, err_msg=str(key))


@pytest.mark.parametrize("mode", ["exp", "exp2"])
def test_density_zero_is_no_fog(mode):
    """density 0: f = exp(0) = 1 exactly, the image equals the one without fog (to the
    rounding of C_fog + 1 (C - C_fog))."""
    plain = dict(each_render(flat_scene(Fog(mode="off"))))
    for key, img in each_render(flat_scene(Fog(mode=mode, density=0.0, color=tuple(C_FOG)))):
        np.testing.assert_allclose(img, plain[key], rtol=3e-7, atol=0, err_msg=str(key))


@pytest.mark.parametrize("mode", ["exp", "exp2"])
@pytest.mark.parametrize("density", [50.0, 1e10, 1e38, 1e300])
def test_very_large_density_is_all_fog(mode, density):
    """density up to 1e300 (beyond float32's range): f underflows to exactly 0, the image is
    the fog colour, no overflow to Inf or NaN; background pixels stay background."""
    sc = flat_scene(Fog(mode=mode, density=density, color=tuple(C_FOG)))
    for key, img in each_render(sc):
        np.testing.assert_allclose(img[..., :3], np.broadcast_to(C_FOG, (H, W, 3)), rtol=1e-6, err_msg=str(key))
    # a small quad: the background around it gets no fog
    small = scene([quad(half=0.5)], [EMIT], [], down_camera(5.0), W, H, background=(0.05, 0.06, 0.07),
                  fog=Fog(mode=mode, density=density, color=tuple(C_FOG)))
    for key, img in each_render(small):
        bg = img[..., 3] == 0
        assert bg.any() and (img[..., 3] == 1).any()
        np.testing.assert_allclose(img[bg][:, :3], np.broadcast_to([0.05, 0.06, 0.07], (int(bg.sum()), 3)), rtol=1e-6)


@pytest.mark.parametrize("mode", ["exp", "exp2"])
def test_moderate_density_on_a_tilted_plane(mode):
    """exp / exp2 with depth varying over the image: the closed form per pixel."""
    density = 0.3
    sc, n = tilted_scene(Fog(mode=mode, density=density, color=tuple(C_FOG)))
    z = tilted_depth(n)
    f = np.exp(-density * z) if mode == "exp" else np.exp(-(density * z) ** 2)
    for key, img in each_render(sc):
        np.testing.assert_allclose(img[..., :3], expect(f), rtol=2e-6, atol=2e-7, err_msg=str(key))


@pytest.mark.parametrize("start,end", [(-1e30, 1e30), (9.0, 2.0), (5.0, 5.0 + 1e-9)])
def test_linear_extreme_ranges(start, end):
    """A range of 2e30 (f = 1/2 at depth 5 to 1e-29), a reversed range (start > end: fog thins
    with distance, as the formula says) and a 1e-9 wide range: finite, the closed form."""
    fog = Fog(mode="linear", start=start, end=end, color=tuple(C_FOG))
    f = np.clip((end - 5.0) / (end - start), 0.0, 1.0)
    for key, img in each_render(flat_scene(fog)):
        np.testing.assert_allclose(img[..., :3], np.broadcast_to(expect(f), (H, W, 3)), rtol=1e-6, err_msg=str(key))
