"""Barycentric coordinates of visible samples in their source faces, and the hit points.

Three ways, chosen by the interpolation mode and the camera:

- ``eye_ray_barycentrics`` (perspective rays from the eye): the ray-plane hit expressed in
  the face plane's dual basis; three dot products per sample;
- ``ray_barycentrics`` (any ray, e.g. orthographic): Moller-Trumbore (T. Moller, B. Trumbore,
  "Fast, Minimum Storage Ray/Triangle Intersection", J. Graphics Tools 2(1), 1997);
- ``screen_barycentrics`` ('screen' interpolation): the affine barycentrics of the sample in
  its (clipped) raster triangle, the course's scanline interpolation, mapped back to the
  source face through the clipped corners' barycentrics.

Both ray forms work in camera-relative coordinates and float64 (see ``ray_barycentrics``),
which is what Cycles does and is exact whether or not the face was clipped. Every result
goes through ``clamp_barycentrics``: a sample centre just outside its unsnapped triangle
gets the nearest point of the triangle. Arrays are channels-first: (3, N).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .shading import BandFaces, FaceData, take, visible_faces

if TYPE_CHECKING:
    from .visibility import VisibleSet


def cross(a, b):
    """a x b of channels-first vectors (3, N), as a tuple of three (N,) rows."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def clamp_barycentrics(b: np.ndarray) -> np.ndarray:
    """Project barycentrics (3, N) that sum to 1 onto the triangle (in place where needed):
    negative ones (a pixel centre just outside its unsnapped triangle) are clipped to 0 and
    the rest renormalized; non-finite ones become the centroid."""
    bad = np.flatnonzero(~(b >= 0.0).all(axis=0))  # NaN fails >= too
    if bad.size:
        sub = b[:, bad]
        sub = np.maximum(np.where(np.isfinite(sub).all(axis=0), sub, 1.0 / 3.0), 0.0)
        total = sub.sum(axis=0)
        b[:, bad] = sub / np.where(total > 0, total, 1.0)
    return b


def ray_barycentrics(o_rel, d_rel, faces: FaceData, face, arithmetic=np.float64):
    """Moller-Trumbore: barycentrics (3, N) and hit points (3, N) of rays (o_rel, d_rel) in
    faces ``face`` (N,).

    ``o_rel`` is None for rays from the eye (the origin of camera-relative space); ``d_rel``
    need not be normalized (the barycentrics do not depend on its length). In the paper's
    symbols: E1 = V1 - V0, E2 = V2 - V0, P = D x E2, det = E1.P, T = O - V0, Q = T x E1,
    u = T.P / det, v = D.Q / det. The arithmetic is float64 whatever the working dtype: in
    float32 the barycentrics of slivers and of faces seen at grazing angles, and the position
    rebuilt from a huge face's far vertices, err by far more than 2^-24 (7.9e-4 on the
    benchmark, 0.17 on a 1e6 plane under the camera; see tests/stability/test_stability_precision.py).
    ``arithmetic`` = float32 is the renderer before that fix (phong_tools/studies/robustness.py measures it).
    """
    dtype = d_rel.dtype
    v0 = take(faces.p_rel[0], face).astype(arithmetic)
    e1 = take(faces.p_rel[1], face).astype(arithmetic, copy=False) - v0
    e2 = take(faces.p_rel[2], face).astype(arithmetic, copy=False) - v0
    d = d_rel.astype(arithmetic, copy=False)
    o = None if o_rel is None else o_rel.astype(arithmetic, copy=False)
    pvec = cross(d, e2)
    det = e1[0] * pvec[0] + e1[1] * pvec[1] + e1[2] * pvec[2]
    tvec = -v0 if o is None else o - v0
    qvec = cross(tvec, e1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / det
        u = (tvec[0] * pvec[0] + tvec[1] * pvec[1] + tvec[2] * pvec[2]) * inv
        v = (d[0] * qvec[0] + d[1] * qvec[1] + d[2] * qvec[2]) * inv
    b = clamp_barycentrics(np.stack([1.0 - u - v, u, v]))
    return b.astype(dtype, copy=False), (v0 + b[1] * e1 + b[2] * e2).astype(dtype, copy=False)


def eye_ray_barycentrics(d_rel, faces: FaceData, face, band: BandFaces | None = None, slot=None):
    """Barycentrics and hit points of rays from the eye (perspective), in float64.

    Per visible face, once (``eye_ray_table``; with ``band``, whose faces are all of
    ``faces``, and each sample's ``slot`` in it, once per band, kept on ``faces``): the normal n = e1 x e2, the dual basis g1 = (e2 x n) / |n|^2 and
    g2 = (n x e1) / |n|^2 of the face's plane (X - v0 = b1 e1 + b2 e2 gives b1 = (X - v0).g1,
    b2 = (X - v0).g2), and v0.n, v0.g1, v0.g2. Per pixel the ray X = t d meets the plane at
    t = v0.n / d.n, so b1 = t d.g1 - v0.g1 and b2 = t d.g2 - v0.g2: three dot products instead
    of Moller-Trumbore's two cross products per pixel, and the hit point t d is the exact
    ray-plane point (no rebuilding from the face's vertices).
    """
    dtype = d_rel.dtype
    if band is None:
        visible, slot = visible_faces(face, faces.count)
        table = eye_ray_table(faces, visible)
    else:
        table = faces.derived("eye_ray", lambda: eye_ray_table(faces, band.faces))
    d = d_rel.astype(np.float64, copy=False)
    # one gather of the 12 per-face values per pixel (np.take along axis 1 is ~4x faster than a[:, idx])
    per_face = np.take(table, slot, axis=1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = per_face[9] / dot(d, per_face[0:3])
        b = np.empty((3, t.size))
        b[1] = t * dot(d, per_face[3:6]) - per_face[10]
        b[2] = t * dot(d, per_face[6:9]) - per_face[11]
        np.subtract(1.0 - b[1], b[2], out=b[0])
        # the hit point in the working dtype: t rounded once, then one product per coordinate
        p_rel = t.astype(dtype, copy=False) * d_rel
    b = clamp_barycentrics(b)
    bad = ~np.isfinite(p_rel[0] + p_rel[1] + p_rel[2])  # any inf or NaN coordinate makes the sum non-finite
    if bad.any():  # the ray runs along the face's plane: take the point the barycentrics give
        v0, e1, e2 = _face_edges(faces, face[bad])
        p_rel[:, bad] = (v0 + b[1, bad] * e1 + b[2, bad] * e2)
    return b.astype(dtype, copy=False), p_rel


def _face_edges(faces: FaceData, face):
    """v0 and the edges e1 = v1 - v0, e2 = v2 - v0 of faces ``face``, (3, n) float64 each."""
    v0 = faces.p_rel[0][:, face].astype(np.float64)
    return v0, faces.p_rel[1][:, face] - v0, faces.p_rel[2][:, face] - v0


TABLE_CHUNK = 8192  # faces per step of eye_ray_table: its float64 temporaries stay in the L2 cache


def eye_ray_table(faces: FaceData, visible) -> np.ndarray:
    """(12, nf) float64 rows n, g1, g2 and (v0.n, v0.g1, v0.g2) of the faces ``visible``
    (distinct, ascending; ``eye_ray_barycentrics``); each column depends on its face alone,
    so the table is made in cache-sized steps of faces."""
    every = visible.size == faces.count  # every face of the table, in order: no gather
    out = np.empty((12, visible.size))
    for s in range(0, visible.size, TABLE_CHUNK):
        e = min(visible.size, s + TABLE_CHUNK)
        if every:
            v0 = faces.p_rel[0][:, s:e].astype(np.float64)
            v0, e1, e2 = v0, faces.p_rel[1][:, s:e] - v0, faces.p_rel[2][:, s:e] - v0
        else:
            v0, e1, e2 = _face_edges(faces, visible[s:e])
        n = np.stack(cross(e1, e2))
        nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = np.where(nn > 0, 1.0 / nn, np.nan)  # a degenerate face: NaN, then the centroid
            g1 = np.stack(cross(e2, n)) * inv
            g2 = np.stack(cross(n, e1)) * inv
        out[0:3, s:e], out[3:6, s:e], out[6:9, s:e] = n, g1, g2
        out[9, s:e], out[10, s:e], out[11, s:e] = dot(v0, n), dot(v0, g1), dot(v0, g2)
    return out


def screen_barycentrics(visible: "VisibleSet", raster_id, x, y, dtype):
    """Affine barycentrics (3, N) of raster points p = (x, y) in their raster triangles
    ``raster_id``, mapped to the source face (through the corners' barycentrics for clipped
    triangles). With the 2D cross product a x b = a_x b_y - a_y b_x (twice a signed area):
    l1 = (p - v0) x (v2 - v0) / A, l2 = (v1 - v0) x (p - v0) / A, l0 = 1 - l1 - l2,
    A = (v1 - v0) x (v2 - v0)."""
    xy = np.take(visible.raster_xy, raster_id, axis=1)  # (3, N, 2) unsnapped raster coordinates
    x0, y0 = xy[0, :, 0], xy[0, :, 1]
    x1, y1 = xy[1, :, 0], xy[1, :, 1]
    x2, y2 = xy[2, :, 0], xy[2, :, 1]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = ((x - x0) * (y2 - y0) - (x2 - x0) * (y - y0)) / area
        l2 = ((x1 - x0) * (y - y0) - (x - x0) * (y1 - y0)) / area
    lam = clamp_barycentrics(np.stack([1.0 - l1 - l2, l1, l2]))
    clipped = raster_id >= visible.accepted_count
    if clipped.any():
        B = visible.clipped_bary[raster_id[clipped] - visible.accepted_count]  # (k, 3 raster corners, 3 source bary)
        lam[:, clipped] = np.einsum("vk,kvb->bk", lam[:, clipped], B)
    return lam.astype(dtype)
