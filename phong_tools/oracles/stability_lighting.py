"""The illumination equation's hard cases: the scenes tests/stability/test_stability_lighting.py checks
and phong_tools.studies.robustness measures (extreme exponents, bad normals, lights on the surface,
spot limits, grazing view).

Most cases light the plane z = 0 (a 6 x 6 square) seen by a camera straight above it, so
every pixel's exact hit point is known in closed form (``hits``); ``grazing_view_case``
builds its own camera and exact rays. References come from phong_tools.oracles.reference.equation.

Defines ``H_CAM``, ``RES``, ``EYE``, ``UP``, ``MAT``, ``LIGHT``, ``plane_scene``, ``hits``,
``spot`` and ``grazing_view_case``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from phong_core.builders import camera_look_at
from phong_core.scene import Light, Material, Shading
from phong_tools.oracles.reference import down_plane_hits, equation
from phong_tools.oracles.simple_scenes import down_camera, mesh, quad, scene

H_CAM = 5.0
RES = 33  # odd: the centre pixel's ray is exactly the camera axis, through (0, 0, 0)
EYE = (0.0, 0.0, H_CAM)
UP = np.array([0.0, 0.0, 1.0])
MAT = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.4, 0.5, 0.6), specular=(0.5, 0.5, 0.5), shininess=8.0)
LIGHT = Light(type="point", position=(0.4, -0.3, 1.2), ambient=(0.05, 0.05, 0.05), diffuse=(0.9, 0.9, 0.9),
              specular=(0.8, 0.8, 0.8), linear_attenuation=0.1)


def plane_scene(lights, mat=MAT, ambient=(0.2, 0.2, 0.2), res=RES, **shading):
    """The plane z = 0 under ``lights``, seen from (0, 0, H_CAM) straight down."""
    return scene([quad(half=3.0)], [mat], lights, down_camera(H_CAM), res, res, ambient=ambient,
                 shading=Shading(**shading))


def hits(res=RES):
    """The exact hit points (res, res, 3) of the plane scene's pixel-centre rays."""
    return down_plane_hits(res, res, H_CAM)


def spot(cutoff, exponent, position=(0.0, 0.0, 1.0), direction=(0.0, 0.0, -1.0)):
    return Light(type="spot", position=position, direction=direction, spot_cutoff=cutoff, spot_exponent=exponent,
                 ambient=(0.1, 0.1, 0.1), diffuse=(0.9, 0.9, 0.9), specular=(0.6, 0.6, 0.6))


def grazing_view_case(specular):
    """The grazing-view scene, its float64 reference, the rays' hit mask and N.V per pixel."""
    eye = np.array([0.0, 0.0, 0.02])
    W, H, lens = 48, 32, 500.0
    row_angle = 36.0 / lens / W  # radians per pixel at the centre
    pitch = 0.5 * row_angle - 1e-4  # row H/2 then looks 1e-4 rad below the horizon
    target = (0.0, 100.0, 0.02 + 100.0 * np.tan(pitch))
    cam = camera_look_at(eye, target, clip_start=0.01, clip_end=1e4, lens=lens)
    P4 = np.array([[-2e3, -2e3, 0], [2e3, -2e3, 0], [2e3, 2e3, 0], [-2e3, 2e3, 0]], float)
    m = mesh(P4, [[0, 1, 2], [0, 2, 3]])
    light = Light(type="point", position=(3.0, 40.0, 2.0), ambient=(0.05,) * 3, diffuse=(1, 1, 1), specular=(1, 1, 1),
                  quadratic_attenuation=0.001)
    mat = replace(MAT, shininess=20.0)
    sc = scene([m], [mat], [light], cam, W, H, ambient=(0.2, 0.2, 0.2), shading=Shading(specular=specular))
    # rays of this camera, built here from the look-at definition (36 mm sensor)
    fwd = np.array(target) - eye; fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0, 0, 1.0]); right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    s = 18.0 / lens / (W / 2)
    px = (np.arange(W) + 0.5 - W / 2) * s
    py = (H / 2 - np.arange(H) - 0.5) * s
    d = fwd + px[None, :, None] * right + py[:, None, None] * up
    with np.errstate(divide="ignore"):
        t = -eye[2] / d[..., 2]
    P = eye + t[..., None] * d
    hit = (d[..., 2] < 0) & (t <= 1e4) & (np.abs(P[..., 0]) < 2e3) & (np.abs(P[..., 1]) < 2e3)
    P = np.where(hit[..., None], P, 1.0)
    ref = equation(P, UP, eye, mat, [light], (0.2, 0.2, 0.2), specular)
    nv = np.sum((eye - P) / np.linalg.norm(eye - P, axis=-1, keepdims=True) * UP, axis=-1)
    return sc, ref, hit, nv
