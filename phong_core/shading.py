"""Shading modes (slide 4): where the illumination equation is evaluated.

    flat     once per face: at the centroid with the face normal (default; Blender's face
             domain), or at the provoking (last) vertex with its normal (``flat='provoking'``,
             OpenGL's glShadeModel(GL_FLAT)).
    gouraud  at the three corners with the corner normals; colours interpolated (slide 4.1.1).
    phong    normals and positions interpolated, the normal renormalized, lit per pixel (4.1.2).

A mode is a function of the render's ``ShadingSetup`` (faces, materials, lights, options)
and one chunk of ``Samples`` (the visible samples with their face, barycentrics, ray and hit
point) returning the lit colour (3, N) before fog; the registry ``SHADING_MODES`` maps names
to them. Two-sided lighting flips the normal of back faces toward the viewer.

Everything here is in camera-relative world space ("rel": world minus the eye, the same axes
as world, so directions are world directions) and the working dtype, channels-first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import numpy as np

from .lighting import MaterialArrays, PreparedLight, dot, illuminate, normalize


def take(a: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Columns ``index`` of a channels-first (C, F) array: ``a[:, index]``, through np.take,
    which is about 4x faster for the (3, N) gathers of the hot path (numpy 2.x, measured)."""
    return np.take(a, index, axis=1)


def channels_first(a: np.ndarray, dtype) -> np.ndarray:
    """(N, 3) rows -> (3, N) contiguous ``dtype`` channels (one strided pass per channel)."""
    out = np.empty((3, a.shape[0]), dtype=dtype)
    for k in range(3):
        out[k] = a[:, k]
    return out


class FaceData:
    """Per-face arrays (3, nf) in the working dtype for the faces ``faces`` of the flattened
    geometry (the distinct faces of one band of samples, which index them by their position in
    ``faces``): positions camera-relative (world minus the eye, subtracted in float64, then
    rounded), directions world. Each is gathered from the float64 geometry on first use, so a
    stage pays only for what it reads and only for the faces it shows."""

    def __init__(self, geometry, faces: np.ndarray, eye: np.ndarray, dtype):
        self.geometry, self.faces, self.eye, self.dtype = geometry, faces, eye, dtype
        self.count = int(faces.size)
        self._derived: dict = {}

    def derived(self, name: str, make: Callable):
        """A table made from these faces alone (the ray-plane table), by ``make()`` on first use."""
        if name not in self._derived:
            self._derived[name] = make()
        return self._derived[name]

    CHUNK = 8192  # faces per step of the corner tables: the float64 rows they come from stay in cache

    def _corner_tables(self, rows_of) -> tuple:
        """Three (3, nf) tables, one per corner, from ``rows_of(faces) -> (n, 3, 3)`` float64
        rows (face, corner, xyz), in cache-sized steps of faces."""
        out = tuple(np.empty((3, self.count), dtype=self.dtype) for _ in range(3))
        for s in range(0, self.count, self.CHUNK):
            rows = rows_of(self.faces[s:s + self.CHUNK])
            for i in range(3):
                for k in range(3):
                    out[i][k, s:s + self.CHUNK] = rows[:, i, k]
        return out

    @cached_property
    def p_rel(self) -> tuple:
        """Three (3, nf) corner positions."""
        g = self.geometry
        return self._corner_tables(lambda f: g.positions.take(g.triangles.take(f, axis=0), axis=0) - self.eye)

    @cached_property
    def n_world(self) -> tuple:
        """Three (3, nf) corner normals (unit)."""
        return self._corner_tables(self.geometry.corner_normals_of)

    @cached_property
    def n_blend(self) -> tuple:
        """Three (3, nf) corner normals per-pixel Phong blends (Geometry.corner_blend_normals_of):
        ``n_world`` unless a mesh has weighted normals."""
        if not any(self.geometry.weighted):
            return self.n_world
        return self._corner_tables(self.geometry.corner_blend_normals_of)

    @cached_property
    def ng_world(self) -> np.ndarray:
        """(3, nf) unit geometric normal."""
        return channels_first(self.geometry.face_normal.take(self.faces, axis=0), self.dtype)

    @cached_property
    def center_rel(self) -> np.ndarray:
        """(3, nf) flat-shading point."""
        return channels_first(self.geometry.face_center_of(self.faces) - self.eye, self.dtype)

    @cached_property
    def flat_n_world(self) -> np.ndarray:
        """(3, nf) flat-shading normal."""
        return channels_first(self.geometry.face_flat_normal_of(self.faces), self.dtype)

    @cached_property
    def material(self) -> np.ndarray:
        """(nf,) material index."""
        return self.geometry.material_index.take(self.faces)

    @cached_property
    def vertex(self) -> np.ndarray:
        """(3, nf) vertex (flattened geometry) of each corner."""
        return np.ascontiguousarray(self.geometry.triangles.take(self.faces, axis=0).T)


@dataclass(frozen=True)
class MaterialTable:
    """Material coefficients as (3, M) colours and (M,) shininess, working dtype."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray
    toon_edges: np.ndarray | None = None  # (E, M) toon band edges, +inf past each material's K - 1
    toon_step: np.ndarray | None = None  # (M,) 1 / (K - 1)

    def at(self, index: np.ndarray | None) -> MaterialArrays:
        """Coefficients per point; with one material, (3, 1) columns that broadcast."""
        toon = self.toon_edges is not None
        if index is None or self.shininess.shape[0] == 1:
            return MaterialArrays(self.ambient[:, :1], self.diffuse[:, :1], self.specular[:, :1],
                                  self.emission[:, :1], self.shininess[0],
                                  self.toon_edges[:, :1] if toon else None, self.toon_step[0] if toon else None)
        return MaterialArrays(take(self.ambient, index), take(self.diffuse, index), take(self.specular, index),
                              take(self.emission, index), self.shininess[index],
                              take(self.toon_edges, index) if toon else None, self.toon_step[index] if toon else None)


@dataclass(frozen=True)
class ShadingSetup:
    """What every sample of one render is shaded with: the scene's faces, materials and
    lights in the working dtype, the shading options, and the plan's choices."""

    dtype: type
    faces: FaceData | None  # the faces of the band being shaded (the renderer sets them per band)
    lights: tuple[PreparedLight, ...]  # the plan's active lights
    global_ambient: np.ndarray  # (3, 1) the scene's ambient light Ia
    materials: MaterialTable
    specular: str  # 'phong' (R.V) or 'blinn' (N.H)
    viewer: str  # 'local' or 'infinite'
    two_sided: bool
    flat: str  # 'centroid' or 'provoking'
    clamp: bool  # clamp lit colours to [0, 1] (OpenGL's per-vertex clamp)
    separate_specular: bool
    attenuation_cutoff: float
    perspective: bool
    forward: np.ndarray  # (3, 1) camera view direction, world
    emission: bool = True  # evaluate the emission term (plan)
    ambient: bool = True  # evaluate the global ambient term (plan)
    int_exponent: int | None = None  # the materials' integer shininess (plan): repeated squaring
    facing: str = "polygon"  # 'polygon' or 'triangle': the plane of the back-face test (flat, Gouraud)
    zero_shininess: str = "spec"  # 'spec' (0^0 = 1) or 'mesa' (lighting.mesa_attenuated)
    toon: bool = False  # quantize N.L and the specular factor into the materials' bands (lighting.toon_levels)
    textures: object = None  # texture.TextureSet of a scene with textures (per-point Ka, Kd, Ke), else None
    shadows: object = None  # shadows.ShadowRays (hard shadows), or None: no shadows (the course's model)


@dataclass
class BandFaces:
    """The distinct faces of one band of samples, found once for all the band's chunks, and
    what the stages derive per face (lit colours, ray-plane tables), cached by name, so a
    face is set up once per band however many chunks its pixels fall in."""

    faces: np.ndarray  # (nf,) the distinct faces, ascending
    cache: dict = field(default_factory=dict)

    def get(self, name: str, make: Callable):
        """The per-face quantity ``name``, made by ``make(faces)`` on first use."""
        if name not in self.cache:
            self.cache[name] = make(self.faces)
        return self.cache[name]


@dataclass(frozen=True)
class Samples:
    """One chunk of visible samples. Flat shading without fog needs ``face`` only."""

    face: np.ndarray  # (N,) source face of each sample
    bary: np.ndarray | None = None  # (3, N) barycentrics of the sample in its face
    d_rel: np.ndarray | None = None  # (3, N) ray direction (eye -> sample), any length: for facing tests
    p_rel: np.ndarray | None = None  # (3, N) the sample's point on its face
    band: BandFaces | None = None  # the band's distinct faces; None: the chunk's own
    slot: np.ndarray | None = None  # (N,) position of each sample's face in ``band.faces``

    def faces_and_slot(self, face_count: int):
        """(distinct faces, each sample's position among them): the band's, or the chunk's."""
        if self.band is not None:
            return self.band, self.slot
        faces, slot = visible_faces(self.face, face_count)
        return BandFaces(faces), slot


def _view_vectors(setup: ShadingSetup, P):
    if setup.viewer == "local" and setup.perspective:
        return normalize(-P, fallback=-setup.forward)
    return np.broadcast_to(-setup.forward, P.shape)


def _backfacing_faces(setup: ShadingSetup, faces: np.ndarray) -> np.ndarray:
    """Back-facing test per face for flat and Gouraud shading: the plane a face is lit on is
    seen from one side. That plane is the polygon's (its centre and Newell normal, Blender's
    face domain) for the triangles of an n-gon, so every triangle of a polygon gets the same
    answer, even where a non-planar polygon's triangles tilt apart; a triangle's own otherwise.
    ``facing='triangle'`` tests each triangle's own plane, as OpenGL's window-space winding
    does (glspec21 2.14.1, eq. 2.6), whatever polygon it came from."""
    if setup.facing == "triangle":
        n, p = take(setup.faces.ng_world, faces), take(setup.faces.p_rel[0], faces)
    else:
        n, p = take(setup.faces.flat_n_world, faces), take(setup.faces.center_rel, faces)
    if setup.perspective:
        return dot(n, p) > 0
    return dot(n, setup.forward) > 0


def _light(setup: ShadingSetup, P, N, mat_index, slots=None, bary=None, uv=None):
    """Illuminate with clamping as configured. Returns (3, N) or (primary, secondary).
    ``slots``: the points' faces (positions in ``setup.faces``), which textured coefficients (with
    the points' barycentrics ``bary``) and the shadow rays need: each ray starts off its face's
    plane and skips that face (shadows.py)."""
    V = _view_vectors(setup, P)
    mat = setup.materials.at(mat_index)
    if setup.textures is not None and slots is not None and (bary is not None or uv is not None):
        mat = setup.textures.apply(mat, mat_index, setup.faces.faces.take(slots), bary, uv)
    shadow = None
    if setup.shadows is not None:
        ng, faces = take(setup.faces.ng_world, slots), setup.faces.faces.take(slots)
        shadow = lambda lt, need: setup.shadows.visible(lt, P, ng, faces, need)  # noqa: E731
    if setup.separate_specular and setup.clamp:
        prim, sec = illuminate(P, N, V, mat, setup.lights, setup.global_ambient, setup.specular,
                               setup.attenuation_cutoff, split=True, emission=setup.emission,
                               ambient=setup.ambient, int_exponent=setup.int_exponent,
                               zero_shininess=setup.zero_shininess, toon=setup.toon, shadow=shadow)
        return np.clip(prim, 0.0, 1.0), np.clip(sec, 0.0, 1.0)
    c = illuminate(P, N, V, mat, setup.lights, setup.global_ambient, setup.specular, setup.attenuation_cutoff,
                   emission=setup.emission, ambient=setup.ambient, int_exponent=setup.int_exponent,
                   zero_shininess=setup.zero_shininess, toon=setup.toon, shadow=shadow)
    return np.clip(c, 0.0, 1.0) if setup.clamp else c


def _combine(lit):
    """Add primary and secondary colours (GL's colour sum). The sum is not clamped here: Mesa
    adds it, applies fog, and clamps only when writing the fixed-point pixel, which render.py
    does after fog for clamped (OpenGL) shading (glspec21 3.9 would clamp before fog)."""
    if isinstance(lit, tuple):
        return lit[0] + lit[1]
    return lit


def _mat_index(setup: ShadingSetup, faces):
    return None if setup.materials.shininess.shape[0] == 1 else setup.faces.material[faces]


def shade_phong(setup: ShadingSetup, samples: Samples) -> np.ndarray:
    f, b = samples.face, samples.bary
    fd = setup.faces
    P = samples.p_rel if samples.p_rel is not None else sum(take(fd.p_rel[i], f) * b[i] for i in range(3))
    ng = take(fd.ng_world, f)
    N = normalize(take(fd.n_blend[0], f) * b[0] + take(fd.n_blend[1], f) * b[1] + take(fd.n_blend[2], f) * b[2],
                  fallback=ng)
    if setup.two_sided:
        back = dot(ng, samples.d_rel) > 0
        N = np.where(back, -N, N)
    return _combine(_light(setup, P, N, _mat_index(setup, f), f, b))


def visible_faces(face: np.ndarray, face_count: int):
    """Distinct faces among the samples' faces ``face`` and each sample's slot in that list."""
    seen = np.zeros(face_count, dtype=bool)
    seen[face] = True
    faces = np.flatnonzero(seen)
    slot = np.empty(face_count, dtype=np.int32 if faces.size < 2**31 else np.int64)
    slot[faces] = np.arange(faces.size)
    return faces, slot.take(face)


def shade_gouraud(setup: ShadingSetup, samples: Samples) -> np.ndarray:
    """Light each distinct corner of the visible faces once, interpolate per pixel.

    Corners are distinct by vertex, normal, material and the facing of their face (two-sided
    lighting flips the normal of back faces): ``_gouraud_corners``."""
    band, slot = samples.faces_and_slot(setup.faces.count)
    where, lit = band.get("gouraud", lambda faces: _gouraud_corners(setup, faces))
    b = samples.bary
    w0, w1, w2 = where[0][slot], where[1][slot], where[2][slot]

    def interp(c):
        return take(c, w0) * b[0] + take(c, w1) * b[1] + take(c, w2) * b[2]

    if isinstance(lit, tuple):
        return _combine((interp(lit[0]), interp(lit[1])))
    return interp(lit)


def _gouraud_corners(setup: ShadingSetup, faces: np.ndarray):
    """The lit colours of the distinct corners of ``faces``, and (3, nf) where each face's
    corners are in that list.

    Corners light identically when they have the same vertex (so the same position), the
    same normal and material in the working dtype, and the same facing: each corner is
    compared with its vertex's first corner among these faces (corner-major order), those
    equal to it form one group, the others one each, and a group is lit once, at its last
    corner. Only the values the lighting reads decide, so the colours are those of lighting
    every corner."""
    fd = setup.faces
    nf = faces.size
    c = 3 * nf
    back = _backfacing_faces(setup, faces) if setup.two_sided else np.zeros(nf, dtype=bool)
    vertex = take(fd.vertex, faces).ravel()  # corner-major: corner i of face j at i nf + j
    normal = [np.concatenate([take(fd.n_world[i], faces)[k] for i in range(3)]) for k in range(3)]
    order = np.arange(c)
    first = np.full(int(vertex.max()) + 1 if c else 0, c, dtype=np.int64)
    np.minimum.at(first, vertex, order)
    rep = first.take(vertex)
    same = np.tile(back, 3)
    same = same == same.take(rep)
    for k in range(3):
        same &= normal[k] == normal[k].take(rep)
    material = _mat_index(setup, faces)
    if material is not None:
        m = np.tile(material, 3)
        same &= m == m.take(rep)
    if setup.textures is not None:  # a UV seam: the same vertex, another texel
        uv = setup.textures.corner_uvs.take(fd.faces.take(faces), axis=0)  # (nf, 3, 2)
        for k in range(2):
            c_uv = np.concatenate([uv[:, i, k] for i in range(3)])
            same &= c_uv == c_uv.take(rep)
    owner = np.where(same, rep, order)  # the group of each corner, by its first corner
    lead = np.flatnonzero(owner == order)
    last = np.zeros(c, dtype=np.int64)
    np.maximum.at(last, owner, order)  # each group's last corner lights it
    lut = np.empty(c, dtype=np.int64)
    lut[lead] = np.arange(lead.size)
    where = lut.take(owner).reshape(3, nf)
    corner, face_slot = np.divmod(last.take(lead), nf)
    f = faces[face_slot]
    P = np.empty((3, f.size), dtype=setup.dtype)
    N = np.empty((3, f.size), dtype=setup.dtype)
    for i in range(3):
        sel = corner == i
        P[:, sel] = take(fd.p_rel[i], f[sel])
        N[:, sel] = take(fd.n_world[i], f[sel])
    N = np.where(back[face_slot], -N, N)
    bary = np.zeros((3, f.size))
    bary[corner, np.arange(f.size)] = 1.0  # each corner's own UV
    return where, _light(setup, P, N, _mat_index(setup, f), f, bary)


def _flat_colours(setup: ShadingSetup, faces: np.ndarray):
    """The lit colour of each face of ``faces`` (3, nf), or (primary, secondary)."""
    fd = setup.faces
    if setup.flat == "provoking":
        P, N = take(fd.p_rel[2], faces), take(fd.n_world[2], faces)
    else:
        P, N = take(fd.center_rel, faces), take(fd.flat_n_world, faces)
    if setup.two_sided:
        N = np.where(_backfacing_faces(setup, faces), -N, N)
    if setup.flat == "provoking":
        corner = np.zeros((3, faces.size))
        corner[2] = 1.0  # the provoking vertex's UV
        return _light(setup, P, N, _mat_index(setup, faces), faces, corner)
    # centroid: the UV of the polygon's centre, the mean of its corners' (as Blender's face domain)
    uv = setup.textures.polygon_uv(fd.geometry, fd.faces.take(faces)) if setup.textures is not None else None
    return _light(setup, P, N, _mat_index(setup, faces), faces, uv=uv)


def shade_flat(setup: ShadingSetup, samples: Samples) -> np.ndarray:
    band, slot = samples.faces_and_slot(setup.faces.count)
    lit = band.get("flat", lambda faces: _flat_colours(setup, faces))
    if isinstance(lit, tuple):
        return _combine((take(lit[0], slot), take(lit[1], slot)))
    return take(lit, slot)


SHADING_MODES: dict[str, Callable[[ShadingSetup, Samples], np.ndarray]] = {
    "flat": shade_flat,
    "gouraud": shade_gouraud,
    "phong": shade_phong,
}
