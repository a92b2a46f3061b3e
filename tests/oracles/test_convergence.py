"""A tessellated sphere converges to the analytic sphere as the tessellation is refined.

The reference is an independent ray tracer written here: the exact ray-sphere intersection
per pixel centre, the exact normal, and the course's equation (tests/helpers.phong_reference).
The error is the mean absolute difference over pixels covered in both images.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import render
from phong_core.builders import uv_sphere
from phong_core.scene import Light, Material, Shading
from phong_tools.oracles.reference import pinhole_rays
from phong_tools.oracles.simple_scenes import down_camera, scene

from tests.support.helpers import phong_reference

W = H = 96
EYE = np.array([0.0, 0.0, 4.0])
MAT = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.7, 0.5, 0.3), specular=(0.6, 0.6, 0.6), shininess=30.0)
LIGHT = Light(type="point", position=(2.0, 1.5, 3.0))
AMBIENT = (0.3, 0.3, 0.3)


def analytic():
    d = pinhole_rays(W, H)
    # |EYE + t d|^2 = 1
    b = d @ EYE
    disc = b * b - (EYE @ EYE - 1.0)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    P = EYE + t[..., None] * d
    img = phong_reference(P, P, EYE, MAT, [LIGHT], AMBIENT)
    return img, hit


def sphere_error(mode, segments):
    sc = scene([uv_sphere(1.0, segments, segments // 2)], [MAT], [LIGHT], down_camera(EYE[2]), W, H,
               ambient=AMBIENT, shading=Shading(mode=mode))
    img = render(sc, precision="float64").rgba
    ref, hit = analytic()
    both = hit & (img[..., 3] == 1)
    return float(np.abs(img[..., :3] - ref)[both].mean())


@pytest.mark.parametrize("mode,min_ratio,finest", [
    ("phong", 2.5, 2e-3),
    ("gouraud", 2.2, 5e-3),
    ("flat", 1.6, 2e-2),
])
def test_error_falls_with_refinement(mode, min_ratio, finest):
    levels = [8, 16, 32, 64]
    err = [sphere_error(mode, s) for s in levels]
    ratios = [a / b for a, b in zip(err, err[1:])]
    order = np.polyfit(np.log(levels), np.log(err), 1)[0]
    assert all(r >= min_ratio for r in ratios), f"{mode}: errors {err}, ratios {ratios}, order {order:.2f}"
    assert err[-1] < finest, f"{mode}: finest error {err[-1]}"
