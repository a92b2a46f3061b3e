"""The compiled shadow-ray traversal (numba): ``occluded`` of phong_core/shadows.py as one
scalar loop per ray, depth first with a stack, stopping at the first hit.

The answers are the numpy traversal's: the same BVH, the same conservative slab test (tmax
widened by 1 + 2 gamma_3, NaN slabs taken as the whole line) and the watertight ray / triangle
test with the same float64 operations in the same order (no fastmath, so LLVM contracts no
multiply-add into an FMA). A ray is occluded when some triangle of its leaves passes that test;
which boxes a conservative test enters decides nothing, and the triangle test's arithmetic is
the reference's, so the booleans are equal (tests/core/test_shadows.py checks it). Like
kernels.py, this module calls nothing compiled elsewhere: numba's cache entry for it is keyed by
its own source.
"""

from __future__ import annotations

import numpy as np
from numba import njit

JIT = dict(nogil=True, cache=True, error_model="numpy")


@njit(**JIT)
def _hit(v0, v1, v2, t, o0, o1, o2, kx, ky, kz, sx, sy, sz, tmax):
    # the three sheared, translated corners (shadows._hits)
    a0, a1, a2 = v0[t, 0] - o0, v0[t, 1] - o1, v0[t, 2] - o2
    b0, b1, b2 = v1[t, 0] - o0, v1[t, 1] - o1, v1[t, 2] - o2
    c0, c1, c2 = v2[t, 0] - o0, v2[t, 1] - o1, v2[t, 2] - o2
    a = (a0, a1, a2)
    b = (b0, b1, b2)
    c = (c0, c1, c2)
    az_, bz_, cz_ = a[kz], b[kz], c[kz]
    ax = a[kx] - sx * az_
    ay = a[ky] - sy * az_
    az = sz * az_
    bx = b[kx] - sx * bz_
    by = b[ky] - sy * bz_
    bz = sz * bz_
    cx = c[kx] - sx * cz_
    cy = c[ky] - sy * cz_
    cz = sz * cz_
    u = cx * by - cy * bx
    v = ax * cy - ay * cx
    w = bx * ay - by * ax
    if (u < 0 or v < 0 or w < 0) and (u > 0 or v > 0 or w > 0):
        return False
    det = u + v + w
    if det == 0:
        return False
    t_scaled = u * az + v * bz + w * cz
    sign = -1.0 if det < 0 else 1.0
    t_s = t_scaled * sign
    det_a = det * sign
    return t_s > 0 and t_s < tmax * det_a


@njit(**JIT)
def occluded(lo, hi, filled, order, v0, v1, v2, leaves, depth, leaf_size, widen, o, d, tmax, skip, out):
    """out[i] = whether ray i (o[i] + t d[i], 0 < t < tmax[i]) crosses a triangle other than skip[i]."""
    n = o.shape[0]
    stack = np.empty(2 * depth + 2, dtype=np.int64)
    first_leaf = leaves - 1
    for i in range(n):
        o0, o1, o2 = o[i, 0], o[i, 1], o[i, 2]
        d0, d1, d2 = d[i, 0], d[i, 1], d[i, 2]
        # the ray's frame (shadows._ray_frame): kz the first largest |d|, kx and ky swapped where d[kz] < 0
        e0, e1, e2 = abs(d0), abs(d1), abs(d2)
        kz = 0
        if e1 > e0:
            kz = 1
        if e2 > (e1 if kz == 1 else e0):
            kz = 2
        kx = (kz + 1) % 3
        ky = (kx + 1) % 3
        dd = (d0, d1, d2)
        dz = dd[kz]
        if dz < 0:
            kx, ky = ky, kx
        sx = dd[kx] / dz
        sy = dd[ky] / dz
        sz = 1.0 / dz
        i0, i1, i2 = 1.0 / d0, 1.0 / d1, 1.0 / d2
        tm = tmax[i]
        sk = skip[i]
        hit = False
        top = 0
        stack[0] = 0
        top = 1
        while top > 0 and not hit:
            top -= 1
            node = stack[top]
            if not filled[node]:
                continue
            near = 0.0
            far = tm
            for k in range(3):
                ok = o0 if k == 0 else (o1 if k == 1 else o2)
                ik = i0 if k == 0 else (i1 if k == 1 else i2)
                t0 = (lo[node, k] - ok) * ik
                t1 = (hi[node, k] - ok) * ik
                if t0 != t0 or t1 != t1:
                    t_in, t_out = -np.inf, np.inf
                else:
                    t_in, t_out = min(t0, t1), max(t0, t1)
                near = max(near, t_in)
                far = min(far, t_out * widen)
            if not near <= far:
                continue
            if node >= first_leaf:
                base = (node - first_leaf) * leaf_size
                for j in range(leaf_size):
                    t = order[base + j]
                    if t >= 0 and t != sk and _hit(v0, v1, v2, t, o0, o1, o2, kx, ky, kz, sx, sy, sz, tm):
                        hit = True
                        break
            else:
                stack[top] = 2 * node + 2
                stack[top + 1] = 2 * node + 1
                top += 2
        out[i] = hit
