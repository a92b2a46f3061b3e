"""float32 against float64: the scenes tests/stability/test_stability_precision.py checks and
phong_tools.studies.robustness measures (geometry far from the origin, a camera far from the
geometry, huge faces, slivers).

The renderer makes every position camera-relative in float64 before casting to the working
precision (phong_core/camera.py), so float32 shading should depend on distances from the
camera only. The relative error is |c32 - c64| / max(|c64|, 1/255) over covered pixels and
channels (``rel_error``).

Defines ``MAT``, ``OFFSETS``, ``sphere_scene``, ``huge_plane``, ``sliver_fan``, ``rel_error``
and ``precision_error``.
"""

from __future__ import annotations

import numpy as np

from phong_core.builders import camera_look_at, uv_sphere
from phong_core.scene import Light, Material, Render, Scene, Shading
from phong_tools.oracles.simple_scenes import mesh
from phong_tools.oracles.stability import render_checked

MAT = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.7, 0.5, 0.3), specular=(0.6, 0.6, 0.6), shininess=30.0)
OFFSETS = [(1e5, 0.0, 0.0), (1e5, 1e5, 1e5), (-3e5, 2e5, 1e5), (1e6, -1e6, 1e6)]  # sphere centres


def rel_error(a, b):
    """Largest |a - b| / max(|b|, 1/255) over pixels covered in both images (RGB)."""
    cov = (a[..., 3] == 1) & (b[..., 3] == 1)
    d = np.abs(a[..., :3].astype(np.float64) - b[..., :3])[cov]
    return float((d / np.maximum(np.abs(b[..., :3][cov]), 1.0 / 255.0)).max()) if d.size else 0.0


def sphere_scene(offset, mode="phong", res=64, camera_distance=4.0, lens=50.0):
    """A lit 48 x 24 UV sphere centred at ``offset``, the camera and the light beside it."""
    o = np.asarray(offset, dtype=np.float64)
    cam = camera_look_at(o + camera_distance * np.array([0.0, -0.97, 0.243]), o, lens=lens,
                         clip_start=0.1 * camera_distance / 4, clip_end=10 * camera_distance)
    light = Light(type="point", position=tuple(o + [2.0, -1.5, 3.0]), quadratic_attenuation=0.02)
    return Scene(camera=cam, render=Render(res, res), meshes=(uv_sphere(1.0, 48, 24, center=o),), materials=(MAT,),
                 lights=(light,), ambient=(0.3, 0.3, 0.3), shading=Shading(mode=mode))


def precision_error(sc, **kw):
    """(rel_error of float32 against float64, the float32 image, the float64 image); both
    checked (phong_tools.oracles.stability.render_checked) and with the same coverage."""
    a = render_checked(sc, precision="float32", plan="full", **kw)
    b = render_checked(sc, precision="float64", plan="full", **kw)
    if not (a[..., 3] == b[..., 3]).all():
        raise AssertionError("coverage must not depend on the precision")
    return rel_error(a, b), a, b


def huge_plane(size, tilt):
    """Two triangles 2 size wide, tilted by ``tilt`` about X, 1 unit under the camera."""
    c, s = np.cos(tilt), np.sin(tilt)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    P = np.array([[-size, -size, 0], [size, -size, 0], [size, size, 0], [-size, size, 0]], float) @ R.T
    P += [0.123, 0.456, 0.0]  # vertices that float32 does not represent exactly
    m = mesh(P, [[0, 1, 2], [0, 2, 3]], N=np.broadcast_to(R[:, 2], (2, 3, 3)).copy())
    light = Light(type="directional", direction=(0.3, -1.0, -0.5))
    mat = Material(ambient=(0.1,) * 3, diffuse=(0.5,) * 3, specular=(0.5,) * 3, shininess=50.0)
    cam = camera_look_at((0.0, 0.0, 1.0), (0.0, 5.0, 0.0), clip_start=0.01, clip_end=1e7)
    return Scene(camera=cam, render=Render(64, 48), meshes=(m,), materials=(mat,), lights=(light,))


def sliver_fan(k, half=2.0):
    """A square split into k slivers fanning from one corner (aspect ratio up to ~k)."""
    t = np.linspace(0.0, 1.0, k + 1)
    edge = np.concatenate([np.stack([np.full(k, half), -half + 2 * half * t[:-1]], 1),
                           np.stack([half - 2 * half * t, np.full(k + 1, half)], 1)])
    P = np.concatenate([[[-half, -half]], edge])
    P = np.concatenate([P, np.zeros((len(P), 1))], axis=1)
    T = np.stack([np.zeros(len(P) - 2, int), np.arange(1, len(P) - 1), np.arange(2, len(P))], 1)
    return mesh(P, T)
