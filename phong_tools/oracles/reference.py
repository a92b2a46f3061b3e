"""Independent float64 references: what a render should be, written without phong_core's
camera, raster, lighting or shading code (tests/test_stability_*.py, tests/core/test_properties.py,
and the robustness and convergence studies compare renders against these).

Defines:
- ``equation``: the illumination equation in float64 with (..., 3) arrays, written from the
  course's slides and the GL specification, with the two documented edge conventions the
  equation itself leaves open: the attenuation denominator is floored at ``ATT_FLOOR`` and a
  light exactly at the surface point lights it along the normal;
- ``equation_bounds``: the a-priori per-channel bounds the equation implies;
- ``pinhole_rays`` and ``down_plane_hits``: the textbook pinhole camera's pixel-centre rays and
  their hits on the plane z = 0 seen from straight above;
- ``barycentric_2d``: barycentric coordinates of points in a triangle.
"""

from __future__ import annotations

import numpy as np

from phong_core.scene import Material

ATT_FLOOR = 1e-20  # documented in phong_core/lighting.py: att = 1 / max(kc + kl d + kq d^2, 1e-20)


def pinhole_rays(width, height, lens=50.0, sensor=36.0):
    """Directions (H, W, 3) through pixel centres of a camera looking down -Z (sensor fits the
    wider axis, no shift): the textbook pinhole, written independently of phong_core.camera."""
    px = np.arange(width) + 0.5
    py = np.arange(height) + 0.5
    scale = sensor / lens / max(width, height)  # view-plane units per pixel at distance 1
    X, Y = np.meshgrid((px - width / 2) * scale, (height / 2 - py) * scale)
    d = np.stack([X, Y, -np.ones_like(X)], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def equation(P, N, eye, mat: Material, lights, ambient, specular="phong", viewer_dir=None):
    """I = Ke + Ia Ka + sum att spot (Ia_l Ka + Id_l Kd max(N.L, 0) + Is_l Ks clamp(base)^n [N.L > 0]).

    float64, (..., 3) arrays, N unit. ``viewer_dir`` (3,) replaces V for an infinite viewer."""
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64) + np.zeros_like(P)
    V = _unit(np.asarray(eye, float) - P) if viewer_dir is None else np.zeros_like(P) + _unit(viewer_dir)
    I = np.asarray(mat.emission, float) + np.asarray(ambient, float) * np.asarray(mat.ambient, float) + np.zeros_like(P)
    for l in lights:
        if l.type == "directional":
            L = np.zeros_like(P) - _unit(l.direction)
            f = np.ones(P.shape[:-1])
        else:
            D = np.asarray(l.position, float) - P
            d = np.linalg.norm(D, axis=-1)
            with np.errstate(invalid="ignore", divide="ignore"):
                L = np.where((d > 0)[..., None], D / d[..., None], N)  # light at the point: along N
            f = 1.0 / np.maximum(l.constant_attenuation + l.linear_attenuation * d + l.quadratic_attenuation * d * d,
                                 ATT_FLOOR)
            if l.type == "spot" and l.spot_cutoff != 180.0:
                c = np.sum(-L * _unit(l.direction), axis=-1)
                inside = c >= np.cos(np.radians(l.spot_cutoff))
                f = f * np.where(inside, np.clip(c, 0.0, 1.0) ** l.spot_exponent, 0.0)
        ndl = np.sum(N * L, axis=-1)
        if specular == "phong":
            base = np.sum((2.0 * ndl[..., None] * N - L) * V, axis=-1)
        else:
            base = np.sum(N * _unit(L + V), axis=-1)
        s = np.where(ndl > 0, np.clip(base, 0.0, 1.0) ** mat.shininess, 0.0)
        I = I + f[..., None] * (np.asarray(l.ambient) * mat.ambient
                                + np.asarray(l.diffuse) * mat.diffuse * np.maximum(ndl, 0.0)[..., None]
                                + np.asarray(l.specular) * mat.specular * s[..., None])
    return I


def equation_bounds(materials, lights, ambient, dmin=None):
    """Per-channel (lower, upper) bounds of I over every point, normal and view (3,) each.

    lower = min over materials of Ke + Ia Ka (every other term is >= 0);
    upper = max over materials of Ke + Ia Ka + sum_l att_max spot_max (Ia_l Ka + Id_l Kd + Is_l Ks)
    with N.L <= 1, clamp(base)^n <= 1, spot <= 1 and att_max = 1 / max(kc + kl dmin + kq dmin^2,
    ATT_FLOOR), dmin = the smallest light-to-surface distance (0 when unknown)."""
    lo = np.full(3, np.inf)
    hi = np.zeros(3)
    for k, m in enumerate(materials):
        base = np.asarray(m.emission, float) + np.asarray(ambient, float) * m.ambient
        top = base.copy()
        for i, l in enumerate(lights):
            att = 1.0
            if l.type != "directional":
                d = 0.0 if dmin is None else float(np.atleast_1d(dmin)[min(i, np.size(dmin) - 1)])
                att = 1.0 / max(l.constant_attenuation + l.linear_attenuation * d + l.quadratic_attenuation * d * d,
                                ATT_FLOOR)
            top = top + att * (np.asarray(l.ambient) * m.ambient + np.asarray(l.diffuse) * m.diffuse
                               + np.asarray(l.specular) * m.specular)
        lo = np.minimum(lo, base)
        hi = np.maximum(hi, top)
    return lo, hi


def down_plane_hits(width, height, h, lens=50.0, sensor=36.0):
    """Hit points (H, W, 3) on z = 0 of pixel-centre rays from a camera at (0, 0, h) looking
    down -Z (the textbook pinhole, ``pinhole_rays``)."""
    d = pinhole_rays(width, height, lens, sensor)
    t = h / -d[..., 2]
    return np.array([0.0, 0.0, h]) + t[..., None] * d


def barycentric_2d(P, a, b, c):
    """Barycentrics (..., 3) of points P (..., >=2) in triangle (a, b, c) using x, y only."""
    P = np.asarray(P, float)[..., :2]
    a, b, c = (np.asarray(v, float)[:2] for v in (a, b, c))
    T = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
    uv = np.linalg.solve(T, (P - a).reshape(-1, 2).T).T.reshape(P.shape[:-1] + (2,))
    return np.concatenate([1.0 - uv.sum(-1, keepdims=True), uv], axis=-1)

