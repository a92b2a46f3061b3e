"""geometry.build against the plain formulas it replaced, bit for bit, on random meshes.

The reference below is the straightforward form (np.unique over the (polygon, vertex) pairs,
np.add.at, a normalization reduced along the last axis); the module computes the same
quantities with one sort of integer keys, bincount and cache-sized passes. Every array must be
identical, so renders do not move by a bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import geometry
from phong_core.builders import camera_look_at
from phong_core.scene import Material, Mesh, Scene

CAMERA = camera_look_at((0.0, -5.0, 0.0), (0.0, 0.0, 0.0))


def reference_normalize(v, fallback=None):
    scale = np.abs(v).max(axis=-1, keepdims=True) if v.size else np.zeros(v.shape[:-1] + (1,))
    ok = (scale > 0) & np.isfinite(scale)
    w = np.divide(v, scale, out=np.zeros_like(v), where=ok)
    n = np.sqrt(np.sum(w * w, axis=-1, keepdims=True))
    out = np.divide(w, n, out=np.zeros_like(v), where=ok)
    return out if fallback is None else np.where(ok, out, fallback)


def reference_build(meshes):
    P = np.concatenate([m.positions for m in meshes])
    offsets = np.cumsum([0] + [m.positions.shape[0] for m in meshes])
    T = np.concatenate([m.triangles + o for m, o in zip(meshes, offsets)])
    poly, p_off = [], 0
    for m in meshes:
        f = m.triangle_count
        if m.polygon_index is not None:
            poly.append(m.polygon_index + p_off)
            p_off += int(m.polygon_index.max()) + 1 if f else 0
        else:
            poly.append(np.arange(f) + p_off)
            p_off += f
    polygon = np.concatenate(poly)
    v0, v1, v2 = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    area = np.cross(v1 - v0, v2 - v0)
    ng = reference_normalize(area)
    N = reference_normalize(np.concatenate([m.corner_normals for m in meshes]), fallback=ng[:, None, :])
    center, flat_n = (v0 + v1 + v2) / 3.0, ng
    if any(m.polygon_index is not None for m in meshes):
        npoly = int(polygon.max()) + 1
        pv = np.unique(np.stack([np.repeat(polygon, 3), T.ravel()], axis=1), axis=0)
        sums = np.zeros((npoly, 3))
        np.add.at(sums, pv[:, 0], P[pv[:, 1]])
        counts = np.bincount(pv[:, 0], minlength=npoly).astype(np.float64)
        c = sums / np.maximum(counts, 1.0)[:, None]
        nsum = np.zeros((npoly, 3))
        np.add.at(nsum, polygon, area)
        normal = reference_normalize(nsum)
        center = c[polygon]
        flat_n = np.where(np.linalg.norm(normal[polygon], axis=1, keepdims=True) > 0, normal[polygon], ng)
    return P, T, N, ng, center, flat_n


def random_mesh(rng, polygons: str) -> Mesh:
    """A random soup: shared vertices, repeated-vertex (degenerate) triangles, zero and
    unnormalized corner normals, coordinates over many magnitudes; n-gons with polygon numbers
    that are grouped, shuffled or sparse."""
    nv = int(rng.integers(3, 200))
    f = int(rng.integers(1, 400))
    P = rng.standard_normal((nv, 3)) * 10.0 ** rng.uniform(-3, 5)
    P[rng.random(nv) < 0.05] *= 1e-150
    T = rng.integers(0, nv, (f, 3))
    N = rng.standard_normal((f, 3, 3)) * 10.0 ** rng.uniform(-200, 200, (f, 3, 1))
    N[rng.random((f, 3)) < 0.1] = 0.0
    poly = None
    if polygons == "grouped":
        poly = np.sort(rng.integers(0, max(1, f // 3), f))
    elif polygons == "shuffled":
        poly = rng.integers(0, max(1, f // 2), f)
    elif polygons == "sparse":
        poly = rng.integers(0, 10 * f, f) * 7
    return Mesh("m", P, T, N, np.zeros(f, dtype=np.int64), poly)


@pytest.mark.parametrize("seed", range(40))
def test_build_matches_the_reference_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    kinds = rng.choice(["none", "grouped", "shuffled", "sparse"], size=int(rng.integers(1, 4)))
    meshes = tuple(random_mesh(rng, k) for k in kinds)
    scene = Scene(camera=CAMERA, meshes=meshes, materials=(Material(),))
    g = geometry.build(scene)
    P, T, N, ng, center, flat_n = reference_build(meshes)
    for name, got, want in (("positions", g.positions, P), ("triangles", g.triangles, T),
                            ("corner_normals", g.corner_normals, N), ("face_normal", g.face_normal, ng),
                            ("face_center", g.face_center, center), ("face_flat_normal", g.face_flat_normal, flat_n)):
        assert got.shape == want.shape and got.dtype == want.dtype, name
        assert np.array_equal(got, want), f"{name}: max difference {np.abs(got - want).max()} ({list(kinds)})"
    assert np.array_equal(g.mesh_of_face, np.repeat(np.arange(len(meshes)), [m.triangle_count for m in meshes]))
    some = np.sort(np.random.default_rng(seed).choice(T.shape[0], size=min(5, T.shape[0]), replace=False))[::-1]
    assert np.array_equal(g.corner_normals_of(some), N[some])  # in any order


def test_normalize_rows_matches_the_reference():
    rng = np.random.default_rng(7)
    v = rng.standard_normal((50_000, 3)) * np.exp(rng.uniform(-700, 700, (50_000, 1)))
    v[::97] = 0.0
    v[3::97, 1] = np.inf
    v[5::97, 2] = np.nan
    v[7::97] = 5e-324
    fallback = rng.standard_normal((50_000, 3))
    with np.errstate(over="ignore", invalid="ignore"):
        want = reference_normalize(v, fallback)
    assert np.array_equal(geometry.normalize_rows(v, fallback), want)
    assert np.array_equal(geometry.normalize_rows(v.reshape(-1, 2, 3)), reference_normalize(v.reshape(-1, 2, 3)))
    assert geometry.normalize_rows(np.zeros((0, 3))).shape == (0, 3)


def test_polygon_centre_is_the_mean_of_distinct_vertices():
    # a square as a fan of two triangles, with its first vertex in both: the centre is the
    # mean of the 4 distinct vertices, not of the 6 corners
    P = np.array([[0.0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]])
    T = np.array([[0, 1, 2], [0, 2, 3]])
    N = np.tile([0.0, 0, 1], (2, 3, 1))
    mesh = Mesh("quad", P, T, N, np.zeros(2, dtype=np.int64), np.array([5, 5]))
    g = geometry.build(Scene(camera=CAMERA, meshes=(mesh,), materials=(Material(),)))
    assert np.array_equal(g.face_center, [[1.0, 1, 0], [1, 1, 0]])
    assert np.array_equal(g.face_flat_normal, [[0.0, 0, 1], [0, 0, 1]])


def reference_closed_orientation(positions, triangles):
    """The search-based form: every directed edge once, its reverse found by binary search."""
    t = np.asarray(triangles, dtype=np.int64)
    if t.shape[0] < 4:
        return 0
    nv = int(positions.shape[0])
    a, b = t.ravel(), t[:, [1, 2, 0]].ravel()
    if np.any(a == b):
        return 0
    key = np.sort(a * nv + b)
    if np.any(key[1:] == key[:-1]):
        return 0
    rev = b * nv + a
    pos = np.searchsorted(key, rev)
    if np.any(pos >= key.size) or np.any(key[np.minimum(pos, key.size - 1)] != rev):
        return 0
    p = positions - positions.mean(axis=0)
    vol = np.einsum("ij,ij->i", p[t[:, 0]], np.cross(p[t[:, 1]], p[t[:, 2]]))
    # components by breadth-first search over the vertex graph, independent of the module's
    parent = np.arange(nv)
    adj = [[] for _ in range(nv)]
    for x, y in zip(a.tolist(), b.tolist()):
        adj[x].append(y)
        adj[y].append(x)
    seen = np.zeros(nv, dtype=bool)
    for v in range(nv):
        if not seen[v]:
            stack, seen[v] = [v], True
            while stack:
                u = stack.pop()
                parent[u] = v
                for w in adj[u]:
                    if not seen[w]:
                        seen[w] = True
                        stack.append(w)
    comp = parent[t[:, 0]]
    per_comp = np.bincount(comp, weights=vol)[np.unique(comp)]
    if (per_comp > 0).all():
        return 1
    return -1 if (per_comp < 0).all() else 0


def closed_cases():
    from phong_core.builders import uv_sphere

    s = uv_sphere(1.0, 12, 6)
    P, T = s.positions, s.triangles
    far = uv_sphere(0.5, 8, 4, center=(3.0, 0.0, 0.0))
    P2 = np.concatenate([P, far.positions])
    T2 = far.triangles + P.shape[0]
    rng = np.random.default_rng(3)
    yield "sphere", P, T
    yield "inverted", P, T[:, ::-1]
    yield "hole", P, T[:-2]
    yield "doubled face", P, np.concatenate([T, T[:1]])
    yield "two outward", P2, np.concatenate([T, T2])
    yield "outward and inward", P2, np.concatenate([T, T2[:, ::-1]])
    yield "one face flipped", P, np.concatenate([T[:-1], T[-1:, ::-1]])
    yield "repeated vertex", P, np.concatenate([T[:-1], [[T[-1, 0], T[-1, 0], T[-1, 1]]]])
    yield "shuffled", P, T[rng.permutation(T.shape[0])][:, [1, 2, 0]]
    yield "odd count", P, T[:-1]
    yield "unused vertices", np.concatenate([P, rng.standard_normal((5, 3))]), T
    yield "tetrahedron", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]), np.array(
        [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    yield "flat double-sided sheet", np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]), np.array(
        [[0, 1, 2], [0, 2, 3], [0, 2, 1], [0, 3, 2]])
    for k in range(30):  # random soups on few vertices: some closed by chance, most not
        nv = int(rng.integers(4, 7))
        yield f"soup {k}", rng.standard_normal((nv, 3)), rng.integers(0, nv, (int(rng.integers(4, 9)) * 2, 3))


@pytest.mark.parametrize("name,P,T", list(closed_cases()), ids=[c[0] for c in closed_cases()])
def test_closed_orientation_matches_the_reference(name, P, T):
    assert geometry.closed_orientation(P, T) == reference_closed_orientation(P, T)


def reference_corner_ids(triangles, corner_normals, material_index):
    """All corners at once, corner-major: each vertex's first corner is its representative."""
    f = triangles.shape[0]
    v = np.ascontiguousarray(triangles.T).ravel()
    n = np.ascontiguousarray(np.moveaxis(corner_normals, 1, 0)).reshape(-1, 3)
    m = np.tile(np.asarray(material_index, dtype=np.int64), 3)
    nv = int(v.max()) + 1 if v.size else 0
    first = np.full(nv, v.size, dtype=np.int64)
    np.minimum.at(first, v, np.arange(v.size))
    rep = first[v]
    same = (n == n[rep]).all(axis=1) & (m == m[rep])
    ids = v.copy()
    odd = np.flatnonzero(~same)
    ids[odd] = nv + np.arange(odd.size)
    return ids.reshape(3, f), nv + odd.size


@pytest.mark.parametrize("seed", range(12))
def test_corner_ids_match_the_reference(seed):
    rng = np.random.default_rng(seed)
    nv, f = int(rng.integers(3, 60)), int(rng.integers(1, 200))
    T = rng.integers(0, nv, (f, 3))
    # normals shared per vertex (smooth), with some corners different (sharp) and signed zeros
    per_vertex = np.round(rng.standard_normal((nv, 3)), 1)
    N = per_vertex[T].copy()
    sharp = rng.random((f, 3)) < 0.3
    N[sharp] = np.round(rng.standard_normal((int(sharp.sum()), 3)), 1)
    N[rng.random((f, 3)) < 0.05] = -0.0
    mat = rng.integers(0, 3, f) if seed % 2 else np.zeros(f, dtype=np.int64)
    got, n = geometry.corner_ids(T, N, mat)
    want, n_want = reference_corner_ids(T, N, mat)
    assert n == n_want and np.array_equal(got, want)
