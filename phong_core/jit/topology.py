"""The compiled closed-mesh test (numba): ``geometry.closed_orientation`` without a sort of
the mesh's edges, for the renderer's set-up.

The numpy reference sorts the 3F directed edges' keys (O(E log E), 0.16 s of the 0.29 s set-up
on the 783k-triangle benchmark scene). Here the directed edges are bucketed by their first
vertex (a counting sort, O(E)), each bucket, a vertex's out-edges, is sorted on its own (a few
entries: the vertex's valence), and then:

- every directed edge appears once: no two equal neighbours in a sorted bucket;
- its reverse appears too: a is in the bucket of b, by binary search.

Both together are the reference's condition (each undirected edge exactly twice, once each
way): with no duplicates a pair has at most two directed edges, and with every reverse present
it has both. The orientation is then the sign of each connected component's enclosed volume
(the divergence theorem about the centroid, as the reference), components by union-find over
the undirected edges. The volumes are summed in another order than numpy's ``bincount``: the
sign differs only for a component whose volume is zero to rounding, which is not a closed solid
(a flat or self-cancelling mesh), and tests/core/test_topology_compiled.py checks the answers
equal on every bundled scene and on generated meshes. Like kernels.py, this module calls
nothing compiled elsewhere: numba's cache entry for it is keyed by its own source.
"""

from __future__ import annotations

import numpy as np
from numba import njit

JIT = dict(nogil=True, cache=True, error_model="numpy")


@njit(**JIT)
def _find(parent, x):
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:  # path compression
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@njit(**JIT)
def closed_orientation(positions, triangles):
    """+1 closed and outward, -1 closed and inward, 0 otherwise (geometry.closed_orientation).
    ``positions`` (V, 3) float64, ``triangles`` (F, 3) int64."""
    F = triangles.shape[0]
    nv = positions.shape[0]
    if F < 4 or F % 2:
        return 0
    # out-edges bucketed by their first vertex
    start = np.zeros(nv + 1, dtype=np.int64)
    for f in range(F):
        for k in range(3):
            a = triangles[f, k]
            b = triangles[f, (k + 1) % 3]
            if a == b:
                return 0
            start[a + 1] += 1
    for v in range(nv):
        start[v + 1] += start[v]
    fill = start[:nv].copy()
    dst = np.empty(3 * F, dtype=np.int64)
    for f in range(F):
        for k in range(3):
            a = triangles[f, k]
            dst[fill[a]] = triangles[f, (k + 1) % 3]
            fill[a] += 1
    for v in range(nv):
        s, e = start[v], start[v + 1]
        if e - s > 1:
            if e - s <= 32:  # a vertex's valence: an insertion sort in place
                for i in range(s + 1, e):
                    x = dst[i]
                    j = i - 1
                    while j >= s and dst[j] > x:
                        dst[j + 1] = dst[j]
                        j -= 1
                    dst[j + 1] = x
            else:  # a fan's apex, a pole
                dst[s:e] = np.sort(dst[s:e])
            for i in range(s + 1, e):
                if dst[i] == dst[i - 1]:
                    return 0  # a directed edge twice
    for a in range(nv):
        for i in range(start[a], start[a + 1]):
            b = dst[i]
            lo, hi = start[b], start[b + 1]
            while lo < hi:  # a in b's sorted out-edges
                mid = (lo + hi) >> 1
                if dst[mid] < a:
                    lo = mid + 1
                else:
                    hi = mid
            if lo == start[b + 1] or dst[lo] != a:
                return 0  # an edge without its reverse: open, or wound inconsistently
    # components (union-find over the edges) and each one's enclosed volume about the centroid
    parent = np.arange(nv)
    for a in range(nv):
        for i in range(start[a], start[a + 1]):
            if dst[i] < a:
                continue  # each undirected edge once: its reverse is there
            ra = _find(parent, a)
            rb = _find(parent, dst[i])
            if ra != rb:
                if ra < rb:
                    parent[rb] = ra
                else:
                    parent[ra] = rb
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    for v in range(nv):
        c0 += positions[v, 0]
        c1 += positions[v, 1]
        c2 += positions[v, 2]
    c0 /= nv
    c1 /= nv
    c2 /= nv
    vol = np.zeros(nv)
    used = np.zeros(nv, dtype=np.bool_)
    for f in range(F):
        i, j, k = triangles[f, 0], triangles[f, 1], triangles[f, 2]
        px, py, pz = positions[i, 0] - c0, positions[i, 1] - c1, positions[i, 2] - c2
        qx, qy, qz = positions[j, 0] - c0, positions[j, 1] - c1, positions[j, 2] - c2
        rx, ry, rz = positions[k, 0] - c0, positions[k, 1] - c1, positions[k, 2] - c2
        root = _find(parent, i)
        vol[root] += px * (qy * rz - qz * ry) + py * (qz * rx - qx * rz) + pz * (qx * ry - qy * rx)
        used[root] = True
    positive = 0
    negative = 0
    count = 0
    for v in range(nv):
        if used[v]:
            count += 1
            if vol[v] > 0:
                positive += 1
            elif vol[v] < 0:
                negative += 1
    if positive == count:
        return 1
    if negative == count:
        return -1
    return 0
