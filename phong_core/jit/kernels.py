"""The compiled backend's loops (numba): rasterization, interpolation, lighting and fog of
one band of samples, written as scalar loops over its pixels with no per-sample arrays.

Every loop repeats the numpy reference's arithmetic operation for operation, in the same
order and the same dtype (raster.py, barycentrics.py, shading.py, lighting.py, fog.py), so
the images are the reference's. Numba types a Python float literal as float64, so the
working-dtype constants come in an array ``K`` of that dtype (``K_*`` below) and values are
rounded to it by storing them in a scratch array of that dtype (``sc``): a float32 render
stays float32 arithmetic exactly where the reference's is. No fastmath: LLVM then contracts
no multiply-add into an FMA, which would change roundings. ``error_model='numpy'``: a
division by zero gives inf / NaN as numpy's does (the reference handles those values).

This module imports numba; phong_core/jit/__init__.py imports it only when the backend is
asked for, so the core runs without numba (the numpy backend).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

JIT = dict(nogil=True, cache=True, error_model="numpy")
# helpers are inlined into the loops (numba IR inlining): a call that takes arrays would
# otherwise count references on each of them, an atomic operation per array and call
INLINE = dict(JIT, inline="always")

# constants of the working dtype, in the array K
K_ZERO, K_ONE, K_TWO, K_TINY, K_ATT_FLOOR, K_ATT_CUTOFF = range(6)
K_SIZE = 6
# per-light integer flags LI[l, :]
LI_KIND, LI_AMB, LI_DIF, LI_SPEC, LI_ATT, LI_SPOT, LI_MESA, LI_EXP0 = range(8)
KIND_POINT, KIND_SPOT, KIND_DIRECTIONAL = 0, 1, 2
# per-light values LF[l, :] (working dtype)
LF_P, LF_TO, LF_S, LF_COS, LF_EXP, LF_KC, LF_KL, LF_KQ = 0, 3, 6, 9, 10, 11, 12, 13
LF_SIZE = 14
# render options OPT[:]
(O_EMISSION, O_AMBIENT, O_INT_EXP, O_BLINN, O_LOCAL_VIEW, O_PERSPECTIVE, O_SPLIT, O_CLAMP, O_TOON,
 O_MESA, O_CUTOFF, O_TWO_SIDED, O_MODE, O_INTERP_SCREEN, O_FOG, O_FOG_DEPTH, O_WRITE_FACE, O_ONE_SHININESS) = range(18)
O_SIZE = 18
MODE_FLAT, MODE_GOURAUD, MODE_PHONG = 0, 1, 2
FOG_OFF, FOG_LINEAR, FOG_EXP, FOG_EXP2 = 0, 1, 2, 3
F32_MAX = np.float64(np.finfo(np.float32).max)


# ----------------------------------------------------------------------------- raster
@njit(**JIT)
def rasterize(A, B, C, bias, key, area2, bbox, bits, width, row0, row1, far_key):
    """raster.rasterize: the visible triangle (position in the arrays) per pixel of rows
    [row0, row1), -1 where empty; (rows, width) int64.

    Each triangle's box within the rows is cut into tiles as raster.tiles cuts it (one tile
    at the box's first pixel when it is at most TILE pixels on a side, else TILE x TILE tiles
    from there), and each pixel's edge values are the reference's float64 operations from
    its tile's origin, E = (e0 + (A one) dx) + (B one) dy, with e0 = np.float64(I0) + bias and I0
    the exact integer at the origin: the same E, the same coverage, the same depth key
    ((E0 k0 + E1 k1) + E2 k2) / area2. The depth test keeps the smallest key and, among equal
    keys, the highest triangle, as raster.DepthBuffer does, so the order does not matter."""
    tile = 16
    one = np.int64(1) << bits
    half = one >> 1
    rows = row1 - row0
    zkey = np.full(rows * width, np.nan)
    zid = np.full(rows * width, -1, dtype=np.int64)
    T = area2.shape[0]
    for t in range(T):
        x0 = bbox[0, t]
        x1 = bbox[1, t]
        y0 = max(bbox[2, t], row0)
        y1 = min(bbox[3, t], row1 - 1)
        if x0 > x1 or y0 > y1:
            continue
        w = x1 - x0 + 1
        h = y1 - y0 + 1
        step_x = w if (w <= tile and h <= tile) else tile
        step_y = h if (w <= tile and h <= tile) else tile
        a0, a1, a2 = A[0, t], A[1, t], A[2, t]
        b0, b1, b2 = B[0, t], B[1, t], B[2, t]
        A10, A11, A12 = np.float64(a0 * one), np.float64(a1 * one), np.float64(a2 * one)
        B10, B11, B12 = np.float64(b0 * one), np.float64(b1 * one), np.float64(b2 * one)
        k0, k1, k2 = key[0, t], key[1, t], key[2, t]
        ar = area2[t]
        for oy in range(y0, y1 + 1, step_y):
            for ox in range(x0, x1 + 1, step_x):
                cx = (2 * ox + 1) * half
                cy = (2 * oy + 1) * half
                e00 = np.float64(a0 * cx + b0 * cy + C[0, t]) + bias[0, t]
                e01 = np.float64(a1 * cx + b1 * cy + C[1, t]) + bias[1, t]
                e02 = np.float64(a2 * cx + b2 * cy + C[2, t]) + bias[2, t]
                for py in range(oy, min(oy + step_y, y1 + 1)):
                    fy = np.float64(py - oy)
                    base = (py - row0) * width
                    for px in range(ox, min(ox + step_x, x1 + 1)):
                        fx = np.float64(px - ox)
                        E0 = (e00 + A10 * fx) + B10 * fy
                        if not E0 > 0:
                            continue
                        E1 = (e01 + A11 * fx) + B11 * fy
                        if not E1 > 0:
                            continue
                        E2 = (e02 + A12 * fx) + B12 * fy
                        if not E2 > 0:
                            continue
                        kk = E0 * k0
                        kk += E1 * k1
                        kk += E2 * k2
                        kk /= ar
                        if not kk <= far_key:
                            continue
                        i = base + px
                        cur = zkey[i]
                        if cur != cur or kk < cur:
                            zkey[i] = kk
                            zid[i] = t
                        elif kk == cur and t > zid[i]:
                            zid[i] = t
    return zid.reshape(rows, width)


# ----------------------------------------------------------------------------- lighting
@njit(**INLINE)
def _clip01(x, K):
    z, o = K[K_ZERO], K[K_ONE]
    x = x if x >= z else z  # np.maximum(x, 0): x where x >= 0
    return x if x <= o else o


@njit(**INLINE)
def _toon(x, m, TE, TS, K):
    """lighting.toon_levels of one value, for material m."""
    x = _clip01(x, K)
    b = K[K_ZERO]
    for e in range(TE.shape[1]):
        if x > TE[m, e]:
            b = b + K[K_ONE]
        else:
            b = b + K[K_ZERO]
    return b * TS[m]


@njit(**INLINE)
def _scalar_power(x, e, K):
    """np.power(x, e) for an array x and a scalar e, as numpy computes it: its fast paths
    give x * x for e = 2, sqrt(x) for e = 0.5 and 1 / x for e = -1 (numpy's own, which can
    differ from pow by an ulp), pow otherwise."""
    if e == K[K_TWO]:
        return x * x
    if e == K[K_ONE] / K[K_TWO]:
        return math.sqrt(x)
    if e == -K[K_ONE]:
        return K[K_ONE] / x
    return x ** e


@njit(**INLINE)
def _int_power(x, n, K):
    result = x
    have = False
    while n:
        if n & 1:
            if have:
                result = result * x
            else:
                result = x
                have = True
        n >>= 1
        if n:
            x = x * x
    return result if have else K[K_ONE]


@njit(**INLINE)
def illuminate(P, N, V, m, MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, prim, sec):
    """lighting.illuminate at one point P with unit normal N and view vector V (3, working
    dtype), material m: the primary colour into ``prim`` and the specular sum into ``sec``
    (split, OPT[O_SPLIT]), or everything into ``prim`` (``sec`` untouched), in the
    reference's order of additions."""
    z = K[K_ZERO]
    split = OPT[O_SPLIT] != 0
    toon = OPT[O_TOON] != 0
    for k in range(3):
        p = z
        if OPT[O_EMISSION]:
            p = p + MC[m, 9 + k]
        if OPT[O_AMBIENT]:
            p = p + GA[k] * MC[m, k]
        prim[k] = p
        if split:
            sec[k] = z
    blinn = OPT[O_BLINN] != 0
    nv = (N[0] * V[0] + N[1] * V[1]) + N[2] * V[2]
    n_exp = MS[m]
    iexp = OPT[O_INT_EXP]
    for li in range(LI.shape[0]):
        use_amb, use_dif, use_spec = LI[li, LI_AMB] != 0, LI[li, LI_DIF] != 0, LI[li, LI_SPEC] != 0
        if not (use_amb or use_dif or use_spec):
            continue
        kind = LI[li, LI_KIND]
        has_factor = False
        factor = K[K_ONE]
        if kind == KIND_DIRECTIONAL:
            L0, L1, L2 = LF[li, LF_TO], LF[li, LF_TO + 1], LF[li, LF_TO + 2]
        else:
            v0 = LF[li, LF_P] - P[0]
            v1 = LF[li, LF_P + 1] - P[1]
            v2 = LF[li, LF_P + 2] - P[2]
            d2 = (v0 * v0 + v1 * v1) + v2 * v2
            if d2 > K[K_TINY]:
                inv = K[K_ONE] / math.sqrt(d2)
                L0, L1, L2 = v0 * inv, v1 * inv, v2 * inv
            else:  # light exactly at the point: the normal
                L0, L1, L2 = N[0], N[1], N[2]
            if LI[li, LI_ATT]:
                d = math.sqrt(d2)
                den = (LF[li, LF_KC] + LF[li, LF_KL] * d) + LF[li, LF_KQ] * d2
                den = den if den >= K[K_ATT_FLOOR] else K[K_ATT_FLOOR]
                factor = K[K_ONE] / den
                has_factor = True
            if kind == KIND_SPOT and LI[li, LI_SPOT]:
                c = -((L0 * LF[li, LF_S] + L1 * LF[li, LF_S + 1]) + L2 * LF[li, LF_S + 2])
                inside = c >= LF[li, LF_COS]
                if LI[li, LI_EXP0]:
                    spot = K[K_ONE] if inside else z
                else:
                    spot = _scalar_power(_clip01(c, K), LF[li, LF_EXP], K) if inside else z
                factor = factor * spot if has_factor else spot
                has_factor = True
        if has_factor and OPT[O_CUTOFF]:
            factor = z if factor < K[K_ATT_CUTOFF] else factor
        ndl = (N[0] * L0 + N[1] * L1) + N[2] * L2
        lambert = z
        if use_dif:
            if toon:
                lambert = _toon(ndl, m, TE, TS, K)
            else:
                lambert = ndl if ndl >= z else z
        if use_dif or use_amb:
            for k in range(3):
                if use_dif:
                    term = (LC[li, 3 + k] * MC[m, 3 + k]) * lambert
                    if use_amb:
                        term = LC[li, k] * MC[m, k] + term
                else:
                    term = LC[li, k] * MC[m, k] + z
                if has_factor:
                    term = term * factor
                prim[k] = prim[k] + term
        if use_spec:
            if not blinn:
                base = (K[K_TWO] * ndl) * nv - ((L0 * V[0] + L1 * V[1]) + L2 * V[2])
            else:
                h0, h1, h2 = L0 + V[0], L1 + V[1], L2 + V[2]
                hh = (h0 * h0 + h1 * h1) + h2 * h2
                if hh > K[K_TINY]:
                    inv = K[K_ONE] / math.sqrt(hh)
                    h0, h1, h2 = h0 * inv, h1 * inv, h2 * inv
                else:
                    h0, h1, h2 = N[0], N[1], N[2]
                base = (N[0] * h0 + N[1] * h1) + N[2] * h2
            base = _clip01(base, K)
            if iexp >= 0:
                powered = _int_power(base, iexp, K)
            elif OPT[O_ONE_SHININESS]:  # one material: numpy's exponent is a scalar
                powered = _scalar_power(base, n_exp, K)
            else:
                powered = base ** n_exp
            if OPT[O_MESA] and LI[li, LI_MESA] and n_exp == 0:
                x = _clip01(ndl, K)
                powered = x ** x
            s = powered if ndl > 0 else z
            if toon:
                s = _toon(s, m, TE, TS, K)
            if has_factor:
                s = s * factor
            for k in range(3):
                add = (LC[li, 6 + k] * MC[m, 6 + k]) * s
                if split:
                    sec[k] = sec[k] + add
                else:
                    prim[k] = prim[k] + add


@njit(**INLINE)
def _view(P, FWD, OPT, K, V):
    """shading._view_vectors at P: normalize(-P, fallback=-forward), or -forward."""
    if OPT[O_LOCAL_VIEW] and OPT[O_PERSPECTIVE]:
        a0, a1, a2 = -P[0], -P[1], -P[2]
        n2 = (a0 * a0 + a1 * a1) + a2 * a2
        if n2 > K[K_TINY]:
            inv = K[K_ONE] / math.sqrt(n2)
            V[0], V[1], V[2] = a0 * inv, a1 * inv, a2 * inv
            return
    V[0], V[1], V[2] = -FWD[0], -FWD[1], -FWD[2]


@njit(**INLINE)
def _lit(P, N, m, MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, FWD, V, prim, sec):
    """shading._light at one point: the colour in prim (and sec when split), clamped as
    configured (both parts when split, the sum otherwise)."""
    _view(P, FWD, OPT, K, V)
    illuminate(P, N, V, m, MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, prim, sec)
    if OPT[O_SPLIT]:
        for k in range(3):
            prim[k] = _clip01(prim[k], K)
            sec[k] = _clip01(sec[k], K)
    elif OPT[O_CLAMP]:
        for k in range(3):
            prim[k] = _clip01(prim[k], K)


@njit(nogil=True, cache=True, error_model="numpy", parallel=True)
def light_faces(P, N, FLIP, MAT, MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, FWD, out_p, out_s):
    """Lit colours of points P, normals N (n, 3) working dtype (flipped where FLIP), materials
    MAT (n,), into out_p, out_s (n, 3): the flat shading of faces and the Gouraud colours of
    corners. In chunks of points, each with its own scratch vectors."""
    n = P.shape[0]
    chunk = 4096
    for c in prange((n + chunk - 1) // chunk):
        p = np.empty(3, K.dtype)
        q = np.empty(3, K.dtype)
        v = np.empty(3, K.dtype)
        a = np.empty(3, K.dtype)
        b = np.zeros(3, K.dtype)
        for j in range(c * chunk, min(n, (c + 1) * chunk)):
            for k in range(3):
                p[k] = P[j, k]
                q[k] = -N[j, k] if FLIP[j] else N[j, k]
            _lit(p, q, MAT[j], MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, FWD, v, a, b)
            for k in range(3):
                out_p[j, k] = a[k]
                out_s[j, k] = b[k]


@njit(nogil=True, cache=True, error_model="numpy", parallel=True)
def eye_ray_table(FT):
    """barycentrics.eye_ray_table of every face of the table FT (``shade_band``): (nf, 12) float64,
    a row per face."""
    nf = FT.shape[0]
    out = np.empty((nf, 12))
    for j in prange(nf):
        v00, v01, v02 = np.float64(FT[j, 0]), np.float64(FT[j, 1]), np.float64(FT[j, 2])
        e10, e11, e12 = np.float64(FT[j, 3]) - v00, np.float64(FT[j, 4]) - v01, np.float64(FT[j, 5]) - v02
        e20, e21, e22 = np.float64(FT[j, 6]) - v00, np.float64(FT[j, 7]) - v01, np.float64(FT[j, 8]) - v02
        n0 = e11 * e22 - e12 * e21
        n1 = e12 * e20 - e10 * e22
        n2 = e10 * e21 - e11 * e20
        nn = (n0 * n0 + n1 * n1) + n2 * n2
        inv = 1.0 / nn if nn > 0 else np.nan
        g10 = (e21 * n2 - e22 * n1) * inv
        g11 = (e22 * n0 - e20 * n2) * inv
        g12 = (e20 * n1 - e21 * n0) * inv
        g20 = (n1 * e12 - n2 * e11) * inv
        g21 = (n2 * e10 - n0 * e12) * inv
        g22 = (n0 * e11 - n1 * e10) * inv
        out[j, 0], out[j, 1], out[j, 2] = n0, n1, n2
        out[j, 3], out[j, 4], out[j, 5] = g10, g11, g12
        out[j, 6], out[j, 7], out[j, 8] = g20, g21, g22
        out[j, 9] = (v00 * n0 + v01 * n1) + v02 * n2
        out[j, 10] = (v00 * g10 + v01 * g11) + v02 * g12
        out[j, 11] = (v00 * g20 + v01 * g21) + v02 * g22
    return out


@njit(**INLINE)
def _face_row(j, faces, first, positions, triangles, normals, face_normal, eye, want_p, want_n, FT):
    """Row j of the face table (``face_table``)."""
    f = faces[j]
    if want_p:
        for i in range(3):
            v = triangles[f, i]
            for k in range(3):
                FT[j, 3 * i + k] = positions[v, k] - eye[k]
    if want_n:
        local = f - first
        for i in range(3):
            n0, n1, n2 = normals[local, i, 0], normals[local, i, 1], normals[local, i, 2]
            a0, a1, a2 = abs(n0), abs(n1), abs(n2)
            ok = np.isfinite(a0) and np.isfinite(a1) and np.isfinite(a2)
            sc = a0 if a0 >= a1 else a1
            sc = sc if sc >= a2 else a2
            if ok and sc > 0.0:
                w0, w1, w2 = n0 / sc, n1 / sc, n2 / sc
                nn = w0 * w0
                nn += w1 * w1
                nn += w2 * w2
                nn = math.sqrt(nn)
                FT[j, 9 + 3 * i] = w0 / nn
                FT[j, 10 + 3 * i] = w1 / nn
                FT[j, 11 + 3 * i] = w2 / nn
            else:
                for k in range(3):
                    FT[j, 9 + 3 * i + k] = face_normal[f, k]
        for k in range(3):
            FT[j, 18 + k] = face_normal[f, k]


@njit(nogil=True, cache=True, error_model="numpy", parallel=True)
def face_table(faces, lo, hi, first, positions, triangles, normals, face_normal, eye, want_p, want_n, FT):
    """Rows lo..hi of the face table FT (``shade_band``; working dtype) for ``faces[lo:hi]``, the
    faces of one mesh whose own corner normals ``normals`` (F_i, 3, 3) start at face ``first``:
    the camera-relative corners (world minus the eye in float64, then rounded: FaceData.p_rel)
    when ``want_p``; the unit corner normals and the geometric normal (FaceData.n_world,
    .ng_world) when ``want_n``. A normal is normalized as geometry._normalize3 does it (s =
    max |n_i|, w = n / s, w / sqrt((w0^2 + w1^2) + w2^2)); one without a direction (zero or
    not finite) takes the face's geometric normal, as Geometry.corner_normals_of."""
    for j in prange(lo, hi):
        _face_row(j, faces, first, positions, triangles, normals, face_normal, eye, want_p, want_n, FT)


@njit(**JIT)
def face_table_serial(faces, lo, hi, first, positions, triangles, normals, face_normal, eye, want_p, want_n, FT):
    """``face_table`` on the calling thread: for a few faces (a viewport frame of a small scene)
    a parallel region costs more than the rows, the more so on a loaded machine."""
    for j in range(lo, hi):
        _face_row(j, faces, first, positions, triangles, normals, face_normal, eye, want_p, want_n, FT)


# ----------------------------------------------------------------------------- one band
@njit(**INLINE)
def _clamp_bary(b):
    """barycentrics.clamp_barycentrics of one (3,) float64 vector, in place."""
    if b[0] >= 0.0 and b[1] >= 0.0 and b[2] >= 0.0:
        return
    finite = np.isfinite(b[0]) and np.isfinite(b[1]) and np.isfinite(b[2])
    for k in range(3):
        x = b[k] if finite else 1.0 / 3.0
        b[k] = x if x >= 0.0 else 0.0
    total = (b[0] + b[1]) + b[2]
    if not total > 0:
        total = 1.0
    for k in range(3):
        b[k] = b[k] / total


@njit(**JIT)
def shade_band(ids, rindex, source_face, slot_of_face, row0, cam, R, FWD,
               FT, MATF, ER, RXY, CB, accepted,
               CP, CS, MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, fogp, fog_color, background,
               out, face_out):
    """Render.shade_band of one band of rows: ``ids`` (rows, W) are raster triangles per
    sample (-1 empty), rows [row0, row0 + rows) of the sample grid; colours into ``out``
    (rows, W, 4) float32, source faces into ``face_out`` (rows, W) when OPT[O_WRITE_FACE].

    Per face tables, a row per face (slot = slot_of_face[face]), so that a sample reads one or
    two cache lines: FT (nf, 21) the corners P0, P1, P2, the corner normals N0, N1, N2 and the
    geometric normal (3 each, working dtype); materials MATF (nf,); the ray-plane table ER
    (nf, 12); CP, CS: the lit colours of flat faces (nf, 3) or of Gouraud corners (nf, 9:
    corner i channel k at 3 i + k), primary and specular. cam = (u0, du, v0, dv) float64; R (3, 3) and
    FWD (3,) in the working dtype. Returns (covered samples, largest |colour|, NaN seen)."""
    rows, W = ids.shape
    mode = OPT[O_MODE]
    fog = OPT[O_FOG]
    sc = np.empty(8, K.dtype)  # rounding to the working dtype
    P = np.empty(3, K.dtype)
    Nn = np.empty(3, K.dtype)
    V = np.empty(3, K.dtype)
    prim = np.empty(3, K.dtype)
    sec = np.empty(3, K.dtype)
    c = np.empty(3, K.dtype)
    bt = np.empty(3, K.dtype)
    b = np.empty(3)
    d = np.empty(3, K.dtype)
    o = np.empty(3, K.dtype)
    bg0, bg1, bg2 = np.float32(background[0]), np.float32(background[1]), np.float32(background[2])
    ncov = 0
    peak = 0.0
    nan = False
    u0, du, v0, dv = cam[0], cam[1], cam[2], cam[3]
    persp = OPT[O_PERSPECTIVE] != 0
    for py in range(rows):
        for px in range(W):
            t = ids[py, px]
            if t < 0:
                out[py, px, 0] = bg0
                out[py, px, 1] = bg1
                out[py, px, 2] = bg2
                out[py, px, 3] = np.float32(0.0)
                if OPT[O_WRITE_FACE]:
                    face_out[py, px] = -1
                continue
            ncov += 1
            rid = rindex[t]
            f = source_face[rid]
            if OPT[O_WRITE_FACE]:
                face_out[py, px] = f
            s = slot_of_face[f]
            m = MATF[s]
            if mode == MODE_FLAT and fog == FOG_OFF:
                for k in range(3):
                    c[k] = CP[s, k] + CS[s, k] if OPT[O_SPLIT] else CP[s, k]
            else:
                x = px + 0.5
                y = py + (row0 + 0.5)
                sc[0] = u0 + x * du
                sc[1] = v0 - y * dv
                uu, vv = sc[0], sc[1]
                for k in range(3):
                    if persp:
                        d[k] = (R[k, 0] * uu + R[k, 1] * vv) - R[k, 2]
                    else:
                        o[k] = R[k, 0] * uu + R[k, 1] * vv
                        d[k] = FWD[k]
                if OPT[O_INTERP_SCREEN]:
                    x0, y0 = RXY[0, rid, 0], RXY[0, rid, 1]
                    x1, y1 = RXY[1, rid, 0], RXY[1, rid, 1]
                    x2, y2 = RXY[2, rid, 0], RXY[2, rid, 1]
                    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
                    l1 = ((x - x0) * (y2 - y0) - (x2 - x0) * (y - y0)) / area
                    l2 = ((x1 - x0) * (y - y0) - (x - x0) * (y1 - y0)) / area
                    b[0], b[1], b[2] = (1.0 - l1) - l2, l1, l2
                    _clamp_bary(b)
                    if rid >= accepted:
                        q = rid - accepted
                        c0 = (b[0] * CB[q, 0, 0] + b[1] * CB[q, 1, 0]) + b[2] * CB[q, 2, 0]
                        c1 = (b[0] * CB[q, 0, 1] + b[1] * CB[q, 1, 1]) + b[2] * CB[q, 2, 1]
                        c2 = (b[0] * CB[q, 0, 2] + b[1] * CB[q, 1, 2]) + b[2] * CB[q, 2, 2]
                        b[0], b[1], b[2] = c0, c1, c2
                    for k in range(3):
                        sc[k] = b[k]
                        bt[k] = sc[k]
                    for k in range(3):
                        P[k] = ((K[K_ZERO] + FT[s, k] * bt[0]) + FT[s, 3 + k] * bt[1]) + FT[s, 6 + k] * bt[2]
                elif persp:
                    d0, d1, d2 = np.float64(d[0]), np.float64(d[1]), np.float64(d[2])
                    tt = ER[s, 9] / ((d0 * ER[s, 0] + d1 * ER[s, 1]) + d2 * ER[s, 2])
                    b[1] = tt * ((d0 * ER[s, 3] + d1 * ER[s, 4]) + d2 * ER[s, 5]) - ER[s, 10]
                    b[2] = tt * ((d0 * ER[s, 6] + d1 * ER[s, 7]) + d2 * ER[s, 8]) - ER[s, 11]
                    b[0] = (1.0 - b[1]) - b[2]
                    sc[3] = tt
                    t32 = sc[3]
                    for k in range(3):
                        P[k] = t32 * d[k]
                    _clamp_bary(b)
                    if not np.isfinite((P[0] + P[1]) + P[2]):  # the ray along the plane
                        for k in range(3):
                            w0 = np.float64(FT[s, k])
                            sc[k] = (w0 + b[1] * (np.float64(FT[s, 3 + k]) - w0)) + b[2] * (np.float64(FT[s, 6 + k]) - w0)
                            P[k] = sc[k]
                    for k in range(3):
                        sc[k] = b[k]
                        bt[k] = sc[k]
                else:  # Moller-Trumbore in float64 (barycentrics.ray_barycentrics)
                    w00, w01, w02 = np.float64(FT[s, 0]), np.float64(FT[s, 1]), np.float64(FT[s, 2])
                    e10, e11, e12 = np.float64(FT[s, 3]) - w00, np.float64(FT[s, 4]) - w01, np.float64(FT[s, 5]) - w02
                    e20, e21, e22 = np.float64(FT[s, 6]) - w00, np.float64(FT[s, 7]) - w01, np.float64(FT[s, 8]) - w02
                    d0, d1, d2 = np.float64(d[0]), np.float64(d[1]), np.float64(d[2])
                    p0 = d1 * e22 - d2 * e21
                    p1 = d2 * e20 - d0 * e22
                    p2 = d0 * e21 - d1 * e20
                    det = (e10 * p0 + e11 * p1) + e12 * p2
                    t0, t1, t2 = np.float64(o[0]) - w00, np.float64(o[1]) - w01, np.float64(o[2]) - w02
                    q0 = t1 * e12 - t2 * e11
                    q1 = t2 * e10 - t0 * e12
                    q2 = t0 * e11 - t1 * e10
                    inv = 1.0 / det
                    uu_ = ((t0 * p0 + t1 * p1) + t2 * p2) * inv
                    vv_ = ((d0 * q0 + d1 * q1) + d2 * q2) * inv
                    b[0], b[1], b[2] = (1.0 - uu_) - vv_, uu_, vv_
                    _clamp_bary(b)
                    sc[0] = b[0]
                    sc[1] = b[1]
                    sc[2] = b[2]
                    bt[0], bt[1], bt[2] = sc[0], sc[1], sc[2]
                    sc[3] = (w00 + b[1] * e10) + b[2] * e20
                    sc[4] = (w01 + b[1] * e11) + b[2] * e21
                    sc[5] = (w02 + b[1] * e12) + b[2] * e22
                    P[0], P[1], P[2] = sc[3], sc[4], sc[5]
                if mode == MODE_PHONG:
                    for k in range(3):
                        Nn[k] = (FT[s, 9 + k] * bt[0] + FT[s, 12 + k] * bt[1]) + FT[s, 15 + k] * bt[2]
                    n2 = (Nn[0] * Nn[0] + Nn[1] * Nn[1]) + Nn[2] * Nn[2]
                    if n2 > K[K_TINY]:
                        inv32 = K[K_ONE] / math.sqrt(n2)
                        for k in range(3):
                            Nn[k] = Nn[k] * inv32
                    else:
                        for k in range(3):
                            Nn[k] = FT[s, 18 + k]
                    if OPT[O_TWO_SIDED]:
                        if ((FT[s, 18] * d[0] + FT[s, 19] * d[1]) + FT[s, 20] * d[2]) > 0:
                            for k in range(3):
                                Nn[k] = -Nn[k]
                    _lit(P, Nn, m, MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, FWD, V, prim, sec)
                    for k in range(3):
                        c[k] = prim[k] + sec[k] if OPT[O_SPLIT] else prim[k]
                elif mode == MODE_GOURAUD:
                    for k in range(3):
                        ip = (CP[s, k] * bt[0] + CP[s, 3 + k] * bt[1]) + CP[s, 6 + k] * bt[2]
                        if OPT[O_SPLIT]:
                            ip = ip + ((CS[s, k] * bt[0] + CS[s, 3 + k] * bt[1]) + CS[s, 6 + k] * bt[2])
                        c[k] = ip
                else:
                    for k in range(3):
                        c[k] = CP[s, k] + CS[s, k] if OPT[O_SPLIT] else CP[s, k]
                if fog != FOG_OFF:
                    if OPT[O_FOG_DEPTH]:
                        zz = abs((P[0] * FWD[0] + P[1] * FWD[1]) + P[2] * FWD[2])
                    else:
                        zz = math.sqrt((P[0] * P[0] + P[1] * P[1]) + P[2] * P[2])
                    z64 = np.float64(zz)
                    if fog == FOG_LINEAR:
                        if fogp[0] == fogp[1]:
                            ff = 1.0 if z64 < fogp[1] else 0.0
                        else:
                            ff = (fogp[1] - z64) * fogp[3]
                    else:
                        if fogp[2] == 0.0:
                            arg = 0.0
                        else:
                            arg = min(z64, fogp[4]) * fogp[2]
                        ff = math.exp(-arg) if fog == FOG_EXP else math.exp(-(arg * arg))
                    ff = ff if ff >= 0.0 else 0.0
                    ff = ff if ff <= 1.0 else 1.0
                    sc[6] = ff
                    f32 = sc[6]
                    for k in range(3):
                        c[k] = fog_color[k] + f32 * (c[k] - fog_color[k])
            if OPT[O_CLAMP]:
                for k in range(3):
                    c[k] = _clip01(c[k], K)
            for k in range(3):
                a = abs(c[k])
                if a != a:
                    nan = True
                elif a > peak:
                    peak = a
                out[py, px, k] = np.float32(c[k])
            out[py, px, 3] = np.float32(1.0)
    return ncov, peak, nan


@njit(nogil=True, cache=True)
def warm():
    """Nothing: importing this module and calling it loads the cached machine code."""
    return 0
