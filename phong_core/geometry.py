"""Scene geometry flattened into one triangle soup, plus per-face quantities.

All meshes are concatenated (vertex indices offset), so the pipeline sees one (V, 3) vertex
array and one (F, 3) triangle array. Per-face data computed once per scene, in time linear in
the triangles (cache-sized passes, one sort of integer keys for the n-gons): the geometric
normal (from the winding, as Cycles' Ng), and for flat shading the lighting point and normal
of each face, which for an n-gon (``polygon_index``) is the polygon's centre (mean of its
vertices) and its Newell normal (the normalized sum of its triangles' area vectors), as
Blender's face domain gives them, kept per polygon. The corner normals stay the meshes' own
and are normalized for the faces a render shows (``Geometry.corner_normals_of``).

Also here: the topology of closed meshes (``closed_orientation``, ``winding_number``) and the
corners Gouraud can light once (``corner_ids``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Scene


@dataclass(frozen=True)
class Geometry:
    """The flattened scene. Per-face arrays are (F, ...); the flat-shading point and normal are
    kept per polygon when the meshes have n-gons (``face_polygon`` maps faces to them), and the
    corner normals stay the meshes' own: ``*_of(faces)`` gives them for the faces a render shows,
    the full (F, ...) properties for all of them."""

    positions: np.ndarray  # (V, 3) float64 world
    triangles: np.ndarray  # (F, 3) int64
    material_index: np.ndarray  # (F,) int64
    face_normal: np.ndarray  # (F, 3) float64 unit geometric normal (zero for degenerate)
    flat_center: np.ndarray  # (F or P, 3) float64 centroid, or polygon centre (per polygon)
    flat_normal: np.ndarray  # (F or P, 3) float64 normal of flat shading (per polygon: zero where none)
    face_polygon: np.ndarray | None = None  # (F,) int64 polygon of each face, or None: the above are per face
    source_normals: tuple = ()  # per mesh, its (F_i, 3, 3) float64 corner normals as given
    weighted: tuple = ()  # per mesh, Mesh.weighted_normals

    @property
    def face_count(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def mesh_of_face(self) -> np.ndarray:
        """(F,) int64 mesh index of each face."""
        counts = [n.shape[0] for n in self.source_normals]
        return np.repeat(np.arange(len(counts), dtype=np.int64), counts)

    @property
    def face_center(self) -> np.ndarray:
        """(F, 3) float64 flat-shading point of every face (``face_center_of``)."""
        return self.face_center_of(np.arange(self.face_count))

    @property
    def face_flat_normal(self) -> np.ndarray:
        """(F, 3) float64 flat-shading normal of every face (``face_flat_normal_of``)."""
        return self.face_flat_normal_of(np.arange(self.face_count))

    def face_center_of(self, faces: np.ndarray) -> np.ndarray:
        """(n, 3) flat-shading point of ``faces``: the centroid, or for an n-gon's triangles the
        polygon's centre (the mean of its distinct vertices)."""
        at = faces if self.face_polygon is None else self.face_polygon.take(faces)
        return self.flat_center.take(at, axis=0)

    def face_flat_normal_of(self, faces: np.ndarray) -> np.ndarray:
        """(n, 3) flat-shading normal of ``faces``: the geometric normal, or for an n-gon's
        triangles the polygon's Newell normal (the face's own where the polygon has none)."""
        if self.face_polygon is None:
            return self.flat_normal.take(faces, axis=0)
        n = self.flat_normal.take(self.face_polygon.take(faces), axis=0)
        none = ~n.any(axis=1)
        if none.any():
            n[none] = self.face_normal.take(np.asarray(faces)[none], axis=0)
        return n

    @property
    def corner_normals(self) -> np.ndarray:
        """(F, 3, 3) float64 unit corner normals (``corner_normals_of`` every face), made on each
        use: renders read only the faces they show, and 72 bytes a face are not kept."""
        return self.corner_normals_of(np.arange(self.face_count))

    def _given_normals(self, faces: np.ndarray, corner: int | None = None) -> np.ndarray:
        """The meshes' own corner normals of ``faces`` (ascending), not normalized: (n, 3, 3),
        or (n, 3) for one ``corner``."""
        out = np.empty((faces.size, 3, 3) if corner is None else (faces.size, 3))
        first = np.cumsum([0] + [n.shape[0] for n in self.source_normals])
        bounds = np.searchsorted(faces, first)
        for i, src in enumerate(self.source_normals):
            lo, hi = bounds[i], bounds[i + 1]
            if hi > lo:
                local = faces[lo:hi] - first[i]
                if corner is None:
                    out[lo:hi] = src.take(local, axis=0)
                else:  # rows of the (3 F_i, 3) view (np.take copies a strided source whole)
                    out[lo:hi] = src.reshape(-1, 3).take(3 * local + corner, axis=0)
        return out

    def corner_blend_normals_of(self, faces: np.ndarray) -> np.ndarray:
        """(n, 3, 3) the corner normals per-pixel Phong blends: unit (``corner_normals_of``),
        times each given normal's length on the faces of a mesh with ``weighted_normals``: the
        blend of M^-T n over the corners of an object-space mesh n, whose direction is the one
        Cycles finds by interpolating n and mapping the result."""
        out = self.corner_normals_of(faces)
        if not any(self.weighted):
            return out
        faces = np.asarray(faces, dtype=np.int64)
        weighted = np.repeat(np.asarray(self.weighted, dtype=bool), [n.shape[0] for n in self.source_normals])
        sel = weighted.take(faces)
        if sel.any():
            given = np.empty((faces.size, 3, 3))
            order = np.argsort(faces, kind="stable")
            given[order] = self._given_normals(faces[order])
            length = np.linalg.norm(given[sel], axis=2, keepdims=True)
            out[sel] *= np.where(length > 0, length, 1.0)
        return out

    def corner_normals_of(self, faces: np.ndarray, corner: int | None = None) -> np.ndarray:
        """(n, 3, 3) float64 unit corner normals of ``faces``, or (n, 3) those of one
        ``corner``: the meshes' own, normalized (``normalize_rows``); a corner without a
        direction takes its face's geometric normal."""
        faces = np.asarray(faces, dtype=np.int64)
        if faces.size > 1 and (faces[1:] < faces[:-1]).any():  # in any order: through the sorted ones
            order = np.argsort(faces, kind="stable")
            out = np.empty((faces.size,) + ((3, 3) if corner is None else (3,)))
            out[order] = self.corner_normals_of(faces[order], corner)
            return out
        k = 3 if corner is None else 1
        out = self._given_normals(faces, corner).reshape(faces.size, k, 3)
        rows = out.reshape(-1, 3)
        for s in range(0, rows.shape[0], 3 * CHUNK_ROWS):
            ok = _normalize3(rows[s:s + 3 * CHUNK_ROWS], rows[s:s + 3 * CHUNK_ROWS])
            if not ok.all():
                bad = s + np.flatnonzero(~ok)
                rows[bad] = self.face_normal[faces[bad // k]]
        return out if corner is None else out[:, 0]


CHUNK_ROWS = 8192  # rows per step of the per-face passes: their temporaries stay in the L2 cache


def normalize_rows(v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """Unit vectors along the last axis; rows of zero length take ``fallback``.

    Rows are divided by their largest component before the norm, so the direction of a
    finite vector survives whatever its length (1e200 would overflow the squares, 1e-200
    underflow them). Float64 vectors of 3 go through ``_normalize3`` in cache-sized steps:
    the same operations in the same order (the same bits), four times faster."""
    v = np.asarray(v)
    if v.shape[-1:] == (3,) and v.dtype == np.float64:
        flat = v.reshape(-1, 3)
        out = np.empty_like(flat)
        ok = np.empty(flat.shape[0], dtype=bool)
        for s in range(0, flat.shape[0], CHUNK_ROWS):
            ok[s:s + CHUNK_ROWS] = _normalize3(flat[s:s + CHUNK_ROWS], out[s:s + CHUNK_ROWS])
        out = out.reshape(v.shape)
        if fallback is not None and not ok.all():
            out = np.where(ok.reshape(v.shape[:-1] + (1,)), out, fallback)
        return out
    scale = np.abs(v).max(axis=-1, keepdims=True) if v.size else np.zeros(v.shape[:-1] + (1,))
    ok = (scale > 0) & np.isfinite(scale)
    w = np.divide(v, scale, out=np.zeros_like(v), where=ok)
    n = np.sqrt(np.sum(w * w, axis=-1, keepdims=True))  # in [1, sqrt(3)] where ok
    out = np.divide(w, n, out=np.zeros_like(v), where=ok)
    if fallback is not None:
        out = np.where(ok, out, fallback)
    return out


def _normalize3(v: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``normalize_rows`` of (n, 3) float64 rows into ``out`` (which may be ``v``); returns the
    (n,) mask of the rows that have a direction (the others become zero). The general form's
    operations column by column: s = max |v_i|, w = v / s, |w| = sqrt((w0^2 + w1^2) + w2^2)
    (the order np.sum adds three terms in), w / |w|."""
    scale = np.abs(v[:, 0])
    np.maximum(scale, np.abs(v[:, 1]), out=scale)
    np.maximum(scale, np.abs(v[:, 2]), out=scale)
    ok = scale > 0
    ok &= np.isfinite(scale)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # rows without a direction: zeroed below
        w = v / np.where(ok, scale, 1.0)[:, None]
        n = w[:, 0] * w[:, 0]
        n += w[:, 1] * w[:, 1]
        n += w[:, 2] * w[:, 2]
        np.sqrt(n, out=n)
        np.divide(w, n[:, None], out=out)
    if not ok.all():
        out[~ok] = 0.0
    return ok


def build(scene: Scene) -> Geometry:
    """The scene's meshes as one soup; linear in the triangle count (one sort for n-gons).

    The per-face passes (geometric normal, centroid) run in steps of ``CHUNK_ROWS`` faces, so
    their temporaries stay in cache. Corner normals stay the meshes' own until a render reads
    some (``Geometry.corner_normals_of``)."""
    meshes = scene.meshes
    if not meshes:
        z3 = np.zeros((0, 3))
        zi = np.zeros(0, dtype=np.int64)
        return Geometry(z3, np.zeros((0, 3), np.int64), zi, z3, z3, z3)
    counts = [m.triangle_count for m in meshes]
    v_off = np.cumsum([0] + [m.positions.shape[0] for m in meshes])
    P = np.concatenate([np.asarray(m.positions, dtype=np.float64) for m in meshes])
    T = np.concatenate([np.asarray(m.triangles, dtype=np.int64) + v_off[i] for i, m in enumerate(meshes)])
    M = np.concatenate([np.asarray(m.material_index, dtype=np.int64) for m in meshes])
    normals = tuple(np.ascontiguousarray(m.corner_normals, dtype=np.float64) for m in meshes)  # normalized on use
    F = T.shape[0]
    polygons = F > 0 and any(m.polygon_index is not None for m in meshes)
    ng = np.empty((F, 3))
    area_vec = np.empty((F, 3)) if polygons else None  # for the polygons' Newell normals
    center = None if polygons else np.empty((F, 3))
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite sums only from huge positions
        for s in range(0, F, CHUNK_ROWS):
            e = min(F, s + CHUNK_ROWS)
            t = T[s:e]
            v0, v1, v2 = P.take(t[:, 0], axis=0), P.take(t[:, 1], axis=0), P.take(t[:, 2], axis=0)
            a = _cross_rows(v1 - v0, v2 - v0)
            if area_vec is not None:
                area_vec[s:e] = a
            _normalize3(a, ng[s:e])
            if center is not None:
                v0 += v1
                v0 += v2
                center[s:e] = v0 / 3.0
    face_polygon = None
    if polygons:  # mesh by mesh: a polygon never spans two meshes, and the temporaries stay small
        centers, flat_ns, face_polygon = [], [], np.empty(F, dtype=np.int64)
        f0 = p0 = 0
        for m in meshes:
            f1 = f0 + m.triangle_count
            if f1 > f0:
                poly = (np.arange(f1 - f0, dtype=np.int64) if m.polygon_index is None
                        else np.asarray(m.polygon_index, dtype=np.int64))
                c, n, face_polygon[f0:f1] = _polygon_faces(P, T[f0:f1], poly, area_vec[f0:f1])
                face_polygon[f0:f1] += p0
                centers.append(c)
                flat_ns.append(n)
                p0 += c.shape[0]
            f0 = f1
        del area_vec
        center, flat_n = np.concatenate(centers), np.concatenate(flat_ns)
    else:
        flat_n = ng
    return Geometry(P, T, M, ng, center, flat_n, face_polygon, normals,
                    tuple(bool(getattr(m, "weighted_normals", False)) for m in meshes))


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of (n, 3) rows, with np.cross's operations (a1 b2 - a2 b1, ...)."""
    out = np.empty_like(a)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.multiply(a[:, j], b[:, k], out=out[:, i])
        out[:, i] -= a[:, k] * b[:, j]
    return out


def _polygon_faces(P, T, polygon, area_vec):
    """Per polygon, its centre (mean of its distinct vertices) and Newell normal (zero where the
    area vectors cancel), and each triangle's polygon in that numbering (compact: ``polygon``,
    renumbered in order when sparse).

    The distinct (polygon, vertex) pairs come from one sort of the corners' keys
    polygon * V + vertex (lexicographic order, as np.unique over the pairs gives them), and
    the sums are taken in that order, so the result does not depend on how the triangles of
    a polygon are ordered or fanned."""
    nv = P.shape[0]
    npoly = int(polygon.max()) + 1
    if npoly > polygon.size:  # sparse polygon numbers: renumber in order (the same sort order)
        _, polygon = np.unique(polygon, return_inverse=True)
        npoly = int(polygon.max()) + 1
    if npoly * nv < 2**62:
        key = (polygon[:, None] * nv + T).ravel()
        key.sort()
        first = np.empty(key.size, dtype=bool)
        first[0] = True
        np.not_equal(key[1:], key[:-1], out=first[1:])
        vertex = key[first]
        del key, first
        poly_of = vertex // nv
        vertex -= poly_of * nv
    else:  # keys would overflow int64
        pairs = np.stack([np.repeat(polygon, 3), T.ravel()])
        order = np.lexsort(pairs[::-1])
        pairs = pairs[:, order]
        first = np.ones(order.size, dtype=bool)
        first[1:] = (pairs[:, 1:] != pairs[:, :-1]).any(axis=0)
        poly_of, vertex = pairs[0, first], pairs[1, first]
    count = np.maximum(np.bincount(poly_of, minlength=npoly).astype(np.float64), 1.0)
    center = np.empty((npoly, 3))
    nsum = np.empty((npoly, 3))
    for k in range(3):  # bincount adds in input order, as np.add.at did
        center[:, k] = np.bincount(poly_of, weights=P[:, k].take(vertex), minlength=npoly) / count
        nsum[:, k] = np.bincount(polygon, weights=area_vec[:, k], minlength=npoly)
    del poly_of, vertex
    normal = np.empty_like(nsum)
    _normalize3(nsum, normal)
    return center, normal, polygon


def closed_orientation(positions: np.ndarray, triangles: np.ndarray) -> int:
    """+1 for a closed, consistently outward-oriented triangle mesh, -1 if inward, 0 otherwise.

    Closed here means every directed edge (a, b) appears exactly once and its reverse (b, a)
    exactly once too (a watertight, consistently wound 2-manifold); orientation is the sign
    of the enclosed volume (divergence theorem, about the centroid for precision), which must
    be the same for every connected component: a mesh holding an outward sphere and an
    inverted one (flipped normals on one part, common in user meshes) is neither (0).
    """
    t = np.asarray(triangles, dtype=np.int64)
    if t.shape[0] < 4 or t.shape[0] % 2:  # 3F directed edges pair up only when F is even
        return 0
    nv = int(positions.shape[0])
    a = t.ravel()
    b = t[:, [1, 2, 0]].ravel()
    if np.any(a == b):
        return 0
    # One sort of the undirected edges, the direction in the lowest bit: closed exactly when
    # they come in pairs (lo, hi, a < b), (lo, hi, a > b) with each (lo, hi) in one pair only,
    # i.e. every directed edge once and its reverse once.
    forward = a < b
    key = np.minimum(a, b) * nv
    key += np.maximum(a, b)
    key <<= 1
    key |= forward
    key.sort()
    even, odd = key[0::2], key[1::2]
    if (even & 1).any() or not np.array_equal(even + 1, odd):
        return 0
    p = positions - positions.mean(axis=0)
    vol = np.empty(t.shape[0])  # 6 x each face's signed volume against the centroid, in cache-sized steps
    for s in range(0, t.shape[0], CHUNK_ROWS):
        c = t[s:s + CHUNK_ROWS]
        vol[s:s + CHUNK_ROWS] = np.einsum("ij,ij->i", p.take(c[:, 0], axis=0),
                                          np.cross(p.take(c[:, 1], axis=0), p.take(c[:, 2], axis=0)))
    # each undirected edge once (a < b); the labels do not depend on which edges are given
    comp = _vertex_components(nv, a[forward], b[forward])[t[:, 0]]
    per_comp = np.bincount(comp, weights=vol)[np.bincount(comp) > 0]
    if (per_comp > 0).all():
        return 1
    return -1 if (per_comp < 0).all() else 0


def _vertex_components(nv: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Connected-component label (smallest vertex id) of each vertex, edges a[i] - b[i]:
    hooking of roots to the smaller root, then pointer jumping (O(log V) rounds)."""
    parent = np.arange(nv)
    ra, rb = a, b  # the roots of the ends: each vertex is its own at first
    while True:
        m = ra != rb
        if not m.any():
            return parent
        if not m.all():
            a, b, ra, rb = a[m], b[m], ra[m], rb[m]
        np.minimum.at(parent, np.maximum(ra, rb), np.minimum(ra, rb))
        while True:
            j = parent[parent]
            if (j == parent).all():
                break
            parent = j
        ra, rb = parent[a], parent[b]


def winding_number(positions: np.ndarray, triangles: np.ndarray, point) -> float:
    """Generalized winding number of ``point`` (sum of solid angles / 4 pi): ~1 inside a closed
    outward mesh, ~0 outside (Van Oosterom and Strackee's solid angle of a triangle)."""
    d = positions - np.asarray(point, dtype=np.float64)
    a, b, c = d[triangles[:, 0]], d[triangles[:, 1]], d[triangles[:, 2]]
    la, lb, lc = (np.sqrt(np.einsum("ij,ij->i", x, x)) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb
           + np.einsum("ij,ij->i", b, c) * la)
    return float(2.0 * np.arctan2(num, den).sum() / (4.0 * np.pi))


def corner_ids(triangles: np.ndarray, corner_normals: np.ndarray, material_index: np.ndarray) -> tuple[np.ndarray, int]:
    """An id per corner, shared by corners that light identically: same vertex, normal, material.

    Gouraud lights each id once instead of once per corner: on a smooth mesh that is one
    evaluation per vertex instead of six. Each vertex's first corner is its representative;
    corners equal to it (exact float equality of the normal) take the vertex's id, the others
    an id of their own. Returns ((3, F) ids, how many ids).
    """
    t = np.asarray(triangles, dtype=np.int64)
    f = t.shape[0]
    mat = np.asarray(material_index, dtype=np.int64)
    normals = np.ascontiguousarray(corner_normals, dtype=np.float64)
    rows = normals.reshape(-1, 3)  # row 3 face + corner
    nv = int(t.max()) + 1 if t.size else 0
    # corners numbered corner-major (corner 0 of every face, then 1, 2): each vertex's first
    first = np.full(nv, 3 * f, dtype=np.int64)
    for e in range(3):
        np.minimum.at(first, t[:, e], e * f + np.arange(f))
    ids = np.empty((3, f), dtype=np.int64)
    count = nv
    for e in range(3):  # a corner row at a time: (F, 3) temporaries, not (3 F, 3)
        rep_corner, rep_face = np.divmod(first.take(t[:, e]), f)
        same = (normals[:, e] == rows.take(3 * rep_face + rep_corner, axis=0)).all(axis=1)
        same &= mat == mat.take(rep_face)
        ids[e] = t[:, e]
        odd = np.flatnonzero(~same)
        ids[e, odd] = count + np.arange(odd.size)
        count += odd.size
    return ids, count
