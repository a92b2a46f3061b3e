"""Shading modes (slide 4): where the illumination equation is evaluated.

    flat     once per face: at the centroid with the face normal (default; Blender's face
             domain), or at the provoking (last) vertex with its normal (``flat='provoking'``,
             OpenGL's glShadeModel(GL_FLAT)).
    gouraud  at the three corners with the corner normals; colours interpolated (slide 4.1.1).
    phong    normals and positions interpolated, the normal renormalized, lit per pixel (4.1.2).

A mode is a function of a ``ShadeContext`` (the visible pixels with their face, barycentrics
and view rays) returning the lit colour (3, N) before fog; the registry ``SHADING_MODES``
maps names to them. Two-sided lighting flips the normal of back faces toward the viewer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .lighting import MaterialArrays, dot, illuminate, normalize


def take(a: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Columns ``index`` of a channels-first (C, F) array: ``a[:, index]``, through np.take,
    which is about 4x faster for the (3, N) gathers of the hot path (numpy 2.x, measured)."""
    return np.take(a, index, axis=1)


@dataclass
class ShadeContext:
    """Everything a mode needs, in camera-relative world space and the working dtype."""

    dtype: type
    src: np.ndarray  # (N,) visible source face per pixel
    bary: np.ndarray  # (3, N) barycentrics of the pixel in its source face
    ray_d: np.ndarray  # (3, N) ray direction (eye -> pixel), any length: used for facing tests
    faces: "FaceData"
    lights: list
    global_ambient: np.ndarray
    materials: "MaterialTable"
    specular: str
    viewer: str
    two_sided: bool
    flat: str
    clamp: bool
    separate_specular: bool
    attenuation_cutoff: float
    perspective: bool
    forward: np.ndarray  # (3, 1) camera view direction
    P: np.ndarray | None = None  # (3, N) interpolated position of each pixel (camera-relative)
    emission: bool = True  # evaluate the emission term (plan)
    ambient: bool = True  # evaluate the global ambient term (plan)
    int_exponent: int | None = None  # the materials' integer shininess (plan): repeated squaring


@dataclass
class FaceData:
    """Per-face arrays (3, F) in the working dtype, camera-relative."""

    v: tuple  # three (3, F) corner positions
    n: tuple  # three (3, F) corner normals (unit)
    ng: np.ndarray  # (3, F) unit geometric normal
    center: np.ndarray  # (3, F) flat-shading point
    flat_n: np.ndarray  # (3, F) flat-shading normal
    material: np.ndarray  # (F,) material index
    corner_id: np.ndarray | None = None  # (3, F) id shared by corners that light identically
    n_corner_ids: int = 0


@dataclass
class MaterialTable:
    """Material coefficients as (3, M) colours and (M,) shininess, working dtype."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray

    def at(self, index: np.ndarray | None) -> MaterialArrays:
        """Coefficients per point; with one material, (3, 1) columns that broadcast."""
        if index is None or self.shininess.shape[0] == 1:
            return MaterialArrays(self.ambient[:, :1], self.diffuse[:, :1], self.specular[:, :1],
                                  self.emission[:, :1], self.shininess[0])
        return MaterialArrays(take(self.ambient, index), take(self.diffuse, index), take(self.specular, index),
                              take(self.emission, index), self.shininess[index])


def _view_vectors(ctx: ShadeContext, P):
    if ctx.viewer == "local" and ctx.perspective:
        return normalize(-P, fallback=-ctx.forward)
    return np.broadcast_to(-ctx.forward, P.shape)


def _backfacing_faces(ctx: ShadeContext, faces: np.ndarray) -> np.ndarray:
    """Back-facing test per face for flat and Gouraud shading: the plane a face is lit on is
    seen from one side. That plane is the polygon's (its centre and Newell normal, Blender's
    face domain) for the triangles of an n-gon, so every triangle of a polygon gets the same
    answer, even where a non-planar polygon's triangles tilt apart; a triangle's own otherwise."""
    n = take(ctx.faces.flat_n, faces)
    if ctx.perspective:
        return dot(n, take(ctx.faces.center, faces)) > 0
    return dot(n, ctx.forward) > 0


def _light(ctx: ShadeContext, P, N, mat_index):
    """Illuminate with clamping as configured. Returns (3, N) or (primary, secondary)."""
    V = _view_vectors(ctx, P)
    mat = ctx.materials.at(mat_index)
    if ctx.separate_specular and ctx.clamp:
        prim, sec = illuminate(P, N, V, mat, ctx.lights, ctx.global_ambient, ctx.specular,
                               ctx.attenuation_cutoff, split=True, emission=ctx.emission, ambient=ctx.ambient,
                               int_exponent=ctx.int_exponent)
        return np.clip(prim, 0.0, 1.0), np.clip(sec, 0.0, 1.0)
    c = illuminate(P, N, V, mat, ctx.lights, ctx.global_ambient, ctx.specular, ctx.attenuation_cutoff,
                   emission=ctx.emission, ambient=ctx.ambient, int_exponent=ctx.int_exponent)
    return np.clip(c, 0.0, 1.0) if ctx.clamp else c


def _combine(lit):
    """Add primary and secondary colours (GL's colour sum). The sum is not clamped here: Mesa
    adds it, applies fog, and clamps only when writing the fixed-point pixel, which render.py
    does after fog for clamped (OpenGL) shading (glspec21 3.9 would clamp before fog)."""
    if isinstance(lit, tuple):
        return lit[0] + lit[1]
    return lit


def _mat_index(ctx: ShadeContext, faces):
    return None if ctx.materials.shininess.shape[0] == 1 else ctx.faces.material[faces]


def shade_phong(ctx: ShadeContext) -> np.ndarray:
    f, b = ctx.src, ctx.bary
    fd = ctx.faces
    P = ctx.P if ctx.P is not None else sum(take(fd.v[i], f) * b[i] for i in range(3))
    ng = take(fd.ng, f)
    N = normalize(take(fd.n[0], f) * b[0] + take(fd.n[1], f) * b[1] + take(fd.n[2], f) * b[2], fallback=ng)
    if ctx.two_sided:
        back = dot(ng, ctx.ray_d) > 0
        N = np.where(back, -N, N)
    return _combine(_light(ctx, P, N, _mat_index(ctx, f)))


def visible_faces(src: np.ndarray, face_count: int):
    """Distinct faces among the pixels and each pixel's slot in that list."""
    seen = np.zeros(face_count, dtype=bool)
    seen[src] = True
    faces = np.flatnonzero(seen)
    slot = np.empty(face_count, dtype=np.int64)
    slot[faces] = np.arange(faces.size)
    return faces, slot[src]


def shade_gouraud(ctx: ShadeContext) -> np.ndarray:
    """Light each distinct corner of the visible faces once, interpolate per pixel.

    Corners are distinct by (vertex, normal, material) (``FaceData.corner_id``) and by the
    facing of their face (two-sided lighting flips the normal of back faces)."""
    fd = ctx.faces
    faces, slot = visible_faces(ctx.src, fd.ng.shape[1])
    nf = faces.size
    back = _backfacing_faces(ctx, faces) if ctx.two_sided else np.zeros(nf, dtype=bool)
    if fd.corner_id is not None:
        key = take(fd.corner_id, faces) * 2 + back  # (3, nf)
        seen = np.zeros(2 * fd.n_corner_ids, dtype=bool)
        seen[key.ravel()] = True
        keys = np.flatnonzero(seen)
        lut = np.empty(seen.size, dtype=np.int64)
        lut[keys] = np.arange(keys.size)
        # a representative corner (face, corner) for each distinct key
        rep = np.empty(keys.size, dtype=np.int64)
        rep[lut[key.ravel()]] = np.arange(3 * nf)
        corner, face_slot = np.divmod(rep, nf)
        where = lut[key]  # (3, nf) -> index into the lit list
    else:
        corner = np.repeat(np.arange(3), nf)
        face_slot = np.tile(np.arange(nf), 3)
        where = np.arange(3 * nf).reshape(3, nf)
    f = faces[face_slot]
    P = np.empty((3, f.size), dtype=ctx.dtype)
    N = np.empty((3, f.size), dtype=ctx.dtype)
    for i in range(3):
        sel = corner == i
        P[:, sel] = take(fd.v[i], f[sel])
        N[:, sel] = take(fd.n[i], f[sel])
    N = np.where(back[face_slot], -N, N)
    mi = _mat_index(ctx, f)
    lit = _light(ctx, P, N, mi)
    b = ctx.bary
    w0, w1, w2 = where[0][slot], where[1][slot], where[2][slot]

    def interp(c):
        return take(c, w0) * b[0] + take(c, w1) * b[1] + take(c, w2) * b[2]

    if isinstance(lit, tuple):
        return _combine((interp(lit[0]), interp(lit[1])))
    return interp(lit)


def shade_flat(ctx: ShadeContext) -> np.ndarray:
    fd = ctx.faces
    faces, slot = visible_faces(ctx.src, fd.ng.shape[1])
    if ctx.flat == "provoking":
        P, N = take(fd.v[2], faces), take(fd.n[2], faces)
    else:
        P, N = take(fd.center, faces), take(fd.flat_n, faces)
    if ctx.two_sided:
        N = np.where(_backfacing_faces(ctx, faces), -N, N)
    lit = _light(ctx, P, N, _mat_index(ctx, faces))
    if isinstance(lit, tuple):
        return _combine((take(lit[0], slot), take(lit[1], slot)))
    return take(lit, slot)


SHADING_MODES: dict[str, Callable[[ShadeContext], np.ndarray]] = {
    "flat": shade_flat,
    "gouraud": shade_gouraud,
    "phong": shade_phong,
}
