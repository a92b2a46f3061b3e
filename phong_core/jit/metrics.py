"""The comparison's per-pixel colour differences as one compiled loop (numba): CIE Lab,
CIEDE2000, HyAB and ΔE ITP of each pixel pair in a single pass, no per-pixel intermediate
arrays. Serial: the batch compares several scenes at once from its threads, and a serial loop
needs no threading layer (numba's fallback layer refuses concurrent parallel launches).

The reference is colour-science (phong_core/compare.py without a backend: ``colour.delta_E``
and its conversions); tests/core/test_compare_compiled.py requires the values here to equal it
within a stated bound. The formulas, each from its standard:

- linear RGB -> CIE XYZ: the working space's normalised primary matrix (SMPTE RP 177-1993), with
  the Bradford transform (Lam 1985; the von Kries scaling of the cone responses) where the space's
  white is not D65 (ACEScg), composed into one matrix by ``phong_core.compare_matrices``;
- CIE XYZ -> L*a*b* (CIE 15:2004, D65 white): f(t) = t^(1/3) above (24/116)^3, else
  (841/108) t + 16/116; L* = 116 f(Y) - 16, a* = 500 (f(X) - f(Y)), b* = 200 (f(Y) - f(Z));
- CIEDE2000 as Sharma, Wu and Dalal give it ("The CIEDE2000 color-difference formula:
  implementation notes, supplementary test data, and mathematical observations", Color Research
  & Application 30(1), 2005), with k_L = k_C = k_H = 1 and their conventions for hues of achromatic
  colours (h' = 0 when a' = b = 0; Δh' = 0 and h̄' = h'_1 + h'_2 when C'_1 C'_2 = 0);
- HyAB (Abasi, Amani Tehran and Fairchild, "Distance metrics for very large color
  differences", Color Research & Application 45(2), 2020): |ΔL*| + sqrt(Δa*^2 + Δb*^2);
- ΔE ITP (ITU-R BT.2124-0): linear Rec.2020 clipped at 0, times the reference white in cd/m^2,
  to LMS (BT.2100-2 table 6, /4096), the PQ inverse EOTF of SMPTE ST 2084 (L_p = 10000 cd/m^2),
  to ICtCp; 720 sqrt(ΔI^2 + (ΔCt / 2)^2 + ΔCp^2).

Each operation is the one colour-science's vectorized code makes, in its order where that is
plain (x^7 and x^(1/3) through pow, squares as products), so the values agree to a few ulp;
matrix-vector products are sums of three products here and einsum's there, which may round
the last bit differently.

This module imports numba; phong_core/compare.py imports it only where numba loads.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_DEG = math.pi / 180.0
_RAD = 180.0 / math.pi
_LAB_E = (24.0 / 116.0) ** 3
_LAB_K = 841.0 / 108.0
_25_7 = 6103515625.0  # 25^7
_PQ_M1 = 2610.0 / 4096.0 * (1.0 / 4.0)
_PQ_M2 = 2523.0 / 4096.0 * 128.0
_PQ_C1 = 3424.0 / 4096.0
_PQ_C2 = 2413.0 / 4096.0 * 32.0
_PQ_C3 = 2392.0 / 4096.0 * 32.0


@njit(nogil=True, cache=True, error_model="numpy", inline="always")
def _f_lab(t):
    return t ** (1.0 / 3.0) if t > _LAB_E else _LAB_K * t + 16.0 / 116.0


@njit(nogil=True, cache=True, error_model="numpy", inline="always")
def _pq(y):
    yp = (y / 10000.0) ** _PQ_M1
    return ((_PQ_C1 + _PQ_C2 * yp) / (_PQ_C3 * yp + 1.0)) ** _PQ_M2


@njit(nogil=True, cache=True, error_model="numpy", inline="always")
def _lab(rgb, i, m, white):
    r, g, b = rgb[i, 0], rgb[i, 1], rgb[i, 2]
    x = m[0, 0] * r + m[0, 1] * g + m[0, 2] * b
    y = m[1, 0] * r + m[1, 1] * g + m[1, 2] * b
    z = m[2, 0] * r + m[2, 1] * g + m[2, 2] * b
    fx, fy, fz = _f_lab(x / white[0]), _f_lab(y / white[1]), _f_lab(z / white[2])
    return 116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)


@njit(nogil=True, cache=True, error_model="numpy", inline="always")
def _ictcp(rgb, i, m2020, nits, lms, pq_to_ictcp):
    r, g, b = rgb[i, 0], rgb[i, 1], rgb[i, 2]
    r2 = max(m2020[0, 0] * r + m2020[0, 1] * g + m2020[0, 2] * b, 0.0) * nits
    g2 = max(m2020[1, 0] * r + m2020[1, 1] * g + m2020[1, 2] * b, 0.0) * nits
    b2 = max(m2020[2, 0] * r + m2020[2, 1] * g + m2020[2, 2] * b, 0.0) * nits
    lp = _pq(lms[0, 0] * r2 + lms[0, 1] * g2 + lms[0, 2] * b2)
    mp = _pq(lms[1, 0] * r2 + lms[1, 1] * g2 + lms[1, 2] * b2)
    sp = _pq(lms[2, 0] * r2 + lms[2, 1] * g2 + lms[2, 2] * b2)
    return (pq_to_ictcp[0, 0] * lp + pq_to_ictcp[0, 1] * mp + pq_to_ictcp[0, 2] * sp,
            pq_to_ictcp[1, 0] * lp + pq_to_ictcp[1, 1] * mp + pq_to_ictcp[1, 2] * sp,
            pq_to_ictcp[2, 0] * lp + pq_to_ictcp[2, 1] * mp + pq_to_ictcp[2, 2] * sp)


@njit(nogil=True, cache=True, error_model="numpy", inline="always")
def _hue(b, ap):
    if b == 0.0 and ap == 0.0:
        return 0.0
    return (math.atan2(b, ap) * _RAD) % 360.0


@njit(nogil=True, cache=True, error_model="numpy", inline="always")
def _ciede2000(L1, a1, b1, L2, a2, b2):
    C1 = math.hypot(a1, b1)
    C2 = math.hypot(a2, b2)
    Cbar = (C1 + C2) / 2.0
    Cbar7 = Cbar ** 7.0
    G = 0.5 * (1.0 - math.sqrt(Cbar7 / (Cbar7 + _25_7)))
    ap1 = (1.0 + G) * a1
    ap2 = (1.0 + G) * a2
    Cp1 = math.hypot(ap1, b1)
    Cp2 = math.hypot(ap2, b2)
    hp1 = _hue(b1, ap1)
    hp2 = _hue(b2, ap2)
    dL = L2 - L1
    dC = Cp2 - Cp1
    dh_raw = hp2 - hp1
    prod = Cp1 * Cp2
    if prod == 0.0:
        dh = 0.0
    elif abs(dh_raw) <= 180.0:
        dh = dh_raw
    elif dh_raw > 180.0:
        dh = dh_raw - 360.0
    elif dh_raw < -180.0:
        dh = dh_raw + 360.0
    else:  # NaN: numpy.select's default
        dh = 0.0
    dH = 2.0 * math.sqrt(prod) * math.sin((dh / 2.0) * _DEG)
    Lbar = (L1 + L2) / 2.0
    Cbarp = (Cp1 + Cp2) / 2.0
    ahs = abs(hp1 - hp2)
    hsum = hp1 + hp2
    if prod == 0.0:
        hbar = hsum
    elif ahs <= 180.0:
        hbar = hsum / 2.0
    elif ahs > 180.0 and hsum < 360.0:
        hbar = (hsum + 360.0) / 2.0
    elif ahs > 180.0 and hsum >= 360.0:
        hbar = (hsum - 360.0) / 2.0
    else:
        hbar = 0.0
    T = (1.0 - 0.17 * math.cos((hbar - 30.0) * _DEG) + 0.24 * math.cos((2.0 * hbar) * _DEG)
         + 0.32 * math.cos((3.0 * hbar + 6.0) * _DEG) - 0.20 * math.cos((4.0 * hbar - 63.0) * _DEG))
    q = (hbar - 275.0) / 25.0
    dtheta = 30.0 * math.exp(-(q * q))
    Cbarp7 = Cbarp ** 7.0
    RC = 2.0 * math.sqrt(Cbarp7 / (Cbarp7 + _25_7))
    Lb = Lbar - 50.0
    Lb2 = Lb * Lb
    SL = 1.0 + ((0.015 * Lb2) / math.sqrt(20.0 + Lb2))
    SC = 1.0 + 0.045 * Cbarp
    SH = 1.0 + 0.015 * Cbarp * T
    RT = -math.sin((2.0 * dtheta) * _DEG) * RC
    tl, tc, th = dL / SL, dC / SC, dH / SH
    return math.sqrt(tl * tl + tc * tc + th * th + RT * tc * th)


@njit(nogil=True, cache=True, error_model="numpy")
def pair_metrics(rgb_a, rgb_b, m_xyz, white, m_2020, nits, lms, pq_to_ictcp, out):
    """Per pixel i of the (n, 3) float64 linear RGB arrays: out[i] = (CIEDE2000, HyAB, ΔE ITP)."""
    n = rgb_a.shape[0]
    for i in range(n):
        L1, a1, b1 = _lab(rgb_a, i, m_xyz, white)
        L2, a2, b2 = _lab(rgb_b, i, m_xyz, white)
        out[i, 0] = _ciede2000(L1, a1, b1, L2, a2, b2)
        out[i, 1] = abs(L2 - L1) + math.hypot(a2 - a1, b2 - b1)
        I1, T1, P1 = _ictcp(rgb_a, i, m_2020, nits, lms, pq_to_ictcp)
        I2, T2, P2 = _ictcp(rgb_b, i, m_2020, nits, lms, pq_to_ictcp)
        dI = I2 - I1
        dT = 0.5 * T2 - 0.5 * T1
        dP = P2 - P1
        out[i, 2] = 720.0 * math.sqrt(dI * dI + dT * dT + dP * dP)


@njit(nogil=True, cache=True, error_model="numpy")
def ciede2000_lab(lab_a, lab_b, out):
    """CIEDE2000 of each pair of (n, 3) CIE Lab rows (the tests reach every branch of the
    formula with it, from Lab values a render would rarely give)."""
    for i in range(lab_a.shape[0]):
        out[i] = _ciede2000(lab_a[i, 0], lab_a[i, 1], lab_a[i, 2], lab_b[i, 0], lab_b[i, 1], lab_b[i, 2])
