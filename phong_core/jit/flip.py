"""LDR-FLIP (Andersson, Nilsson, Akenine-Möller, Oskarsson, Åström and Fairchild, "FLIP: A
Difference Evaluator for Alternating Images", Proc. ACM Comput. Graph. Interact. Tech. 3(2), 2020)
as compiled loops (numba), split so that each image is filtered once however many images it is
compared with.

FLIP compares two images through two pipelines. Each image alone is (1) taken from sRGB to linear
RGB, to CIE XYZ and to the opponent space YCxCz (D65 white), (2) filtered per channel with the
contrast sensitivity functions of the paper (a Gaussian each for the achromatic and red-green
channels, a sum of two for blue-yellow: equation 2 and its table of a_i, b_i), (3) taken back to
linear RGB, clamped to [0, 1], to CIE L*a*b* and Hunt-adjusted (a*, b* scaled by 0.01 L*); and (4)
its normalised luminance filtered with the first and second derivatives of a Gaussian of standard
deviation 0.5 * 0.082 * ppd (edges and points, positive and negative weights each normalised to 1),
giving the edge and point magnitudes. Only then are the two images met, per pixel: the HyAB
distance of their Hunt-adjusted colours, raised to q_c = 0.7 and remapped at p_c = 0.4, p_t = 0.95
against the distance of green to blue; the feature difference max(|Δedge|, |Δpoint|) / sqrt(2)
raised to q_f = 0.5; FLIP = colour^(1 - feature). Steps (1)-(4) are ``image_features`` (one image,
five channels), the meeting is ``flip_from_features``.

The filters are separated as FLIP's authors separate them in their own CPU and CUDA code (the
sum of two Gaussians through square-root weights, "separatedConvolutions.pdf" in their
repository), with the image's border pixels repeated, and the arithmetic is float32 as theirs:
so the error map equals NVIDIA's ``flip_evaluator`` (the reference; tests/core/test_flip_compiled.py)
within float32 rounding. Serial loops, for the reason phong_core/jit/metrics.py gives.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

F = np.float32
PI = F(3.14159265358979)
QC, QF, PC, PT, GW = F(0.7), F(0.5), F(0.4), F(0.95), F(0.082)
# contrast sensitivity: achromatic, red-green, blue-yellow (a1, b1, a2, b2 per channel)
A1 = np.array([1.0, 1.0, 34.1], dtype=F)
B1 = np.array([0.0047, 0.0053, 0.04], dtype=F)
A2 = np.array([0.0, 0.0, 13.5], dtype=F)
B2 = np.array([1.0e-5, 1.0e-5, 0.025], dtype=F)
WHITE = np.array([0.950428545, 1.0, 1.088900371], dtype=F)  # D65
INV_WHITE = np.array([1.052156925, 1.0, 0.918357670], dtype=F)
# linear sRGB <-> XYZ (D65), as the FLIP paper's implementation gives them
RGB_TO_XYZ = np.array([[10135552.0 / 24577794.0, 8788810.0 / 24577794.0, 4435075.0 / 24577794.0],
                       [2613072.0 / 12288897.0, 8788810.0 / 12288897.0, 887015.0 / 12288897.0],
                       [1425312.0 / 73733382.0, 8788810.0 / 73733382.0, 70074185.0 / 73733382.0]], dtype=F)
XYZ_TO_RGB = np.array([[3.241003275, -1.537398934, -0.498615861],
                       [-0.969224334, 1.875930071, 0.041554224],
                       [0.055639423, -0.204011202, 1.057148933]], dtype=F)


@functools.lru_cache(maxsize=8)  # per viewing distance: every image of a batch has the same
def spatial_filters(ppd: float) -> tuple[np.ndarray, np.ndarray]:
    """(ycx, cz): (2r+1, 2) float32 1D weights. ycx[:, 0], ycx[:, 1]: the achromatic and red-green
    Gaussians, each summing to 1; cz[:, 0], cz[:, 1]: the square-root weights of blue-yellow's two
    Gaussians, scaled so that the 2D filter sum_k cz_k(x) cz_k(y) sums to 1. r from the largest
    scale parameter: ceil(3 sqrt(b_max / (2 pi^2)) ppd)."""
    ppd = F(ppd)
    pi_sq = F(PI * PI)
    b_max = max(B1.max(), B2.max())
    r = int(math.ceil(F(3.0) * np.sqrt(F(b_max / (F(2.0) * pi_sq))) * ppd))
    x = (np.arange(-r, r + 1).astype(F) * (F(1.0) / ppd)).astype(F)
    x2 = (x * x).astype(F)

    def gauss(a, b):
        return (F(a) * np.sqrt(F(PI / F(b))) * np.exp(-pi_sq * x2 / F(b))).astype(F)

    def gauss_sqrt(a, b):
        return (np.sqrt(F(a) * np.sqrt(F(PI / F(b)))) * np.exp(-pi_sq * x2 / F(b))).astype(F)

    ycx = np.stack([gauss(A1[0], B1[0]), gauss(A1[1], B1[1])], axis=1)
    cz = np.stack([gauss_sqrt(A1[2], B1[2]), gauss_sqrt(A2[2], B2[2])], axis=1)
    ycx = (ycx / _seq_sum(ycx)).astype(F)
    s = _seq_sum(cz)
    cz = (cz * (F(1.0) / np.sqrt(s[0] * s[0] + s[1] * s[1]))).astype(F)
    return np.ascontiguousarray(ycx), np.ascontiguousarray(cz)


@functools.lru_cache(maxsize=8)
def feature_filter(ppd: float) -> np.ndarray:
    """(2r+1, 3) float32: the Gaussian (summing to 1), its first and its second derivative (positive
    weights summing to 1, negative to -1), sd = 0.5 * 0.082 * ppd, r = ceil(3 sd)."""
    sd = F(F(0.5) * GW * F(ppd))
    r = int(math.ceil(F(3.0) * sd))
    xx = np.arange(-r, r + 1).astype(F)
    g = np.exp(-(xx * xx) / (F(2.0) * sd * sd)).astype(F)
    dg = (-xx * g).astype(F)
    ddg = ((xx * xx / (sd * sd) - F(1.0)) * g).astype(F)
    out = np.empty((xx.size, 3), dtype=F)
    out[:, 0] = g / _seq_sum(g[:, None])[0]
    for k, d in ((1, dg), (2, ddg)):
        pos = _seq_sum(np.where(d > 0, d, F(0.0))[:, None])[0]
        neg = _seq_sum(np.where(d > 0, F(0.0), -d)[:, None])[0]
        out[:, k] = np.where(d > 0, d / pos, d / neg)
    return out


def _seq_sum(a: np.ndarray) -> np.ndarray:
    """Column sums of a float32 (n, k) array added in order, as a loop accumulates them."""
    s = np.zeros(a.shape[1], dtype=F)
    for row in np.asarray(a, dtype=F):
        s = (s + row).astype(F)
    return s


@njit(nogil=True, cache=True, inline="always")
def _srgb_to_linear(c):
    if c <= np.float32(0.04045):
        return c / np.float32(12.92)
    return ((c + np.float32(0.055)) / np.float32(1.055)) ** np.float32(2.4)


@njit(nogil=True, cache=True, inline="always")
def _lab_f(t):
    delta = np.float32(6.0) / np.float32(29.0)
    cube = delta * (delta * delta)
    if t > cube:
        return t ** (np.float32(1.0) / np.float32(3.0))
    return np.float32(1.0) / (np.float32(3.0) * (delta * delta)) * t + np.float32(4.0) / np.float32(29.0)


@njit(nogil=True, cache=True)
def _features(srgb, linear, ycx_w, cz_w, feat_w, rgb_to_xyz, xyz_to_rgb, white, inv_white, out):
    """out (h, w, 5) float32: Hunt-adjusted L*, a*, b* of the filtered image, edge and point
    magnitudes. ``srgb`` (h, w, 3) float32 in [0, 1], sRGB-encoded, or linear if ``linear``."""
    h, w = srgb.shape[0], srgb.shape[1]
    ycxcz = np.empty((h, w, 3), dtype=np.float32)
    one = np.float32(1.0)
    zero = np.float32(0.0)
    for y in range(h):
        for x in range(w):
            r = srgb[y, x, 0]
            g = srgb[y, x, 1]
            b = srgb[y, x, 2]
            if not linear:
                r = _srgb_to_linear(r)
                g = _srgb_to_linear(g)
                b = _srgb_to_linear(b)
            r = min(max(r, zero), one)  # LDR-FLIP clamps its linear input to [0, 1]
            g = min(max(g, zero), one)
            b = min(max(b, zero), one)
            X = (rgb_to_xyz[0, 0] * r + rgb_to_xyz[0, 1] * g + rgb_to_xyz[0, 2] * b) * inv_white[0]
            Y = (rgb_to_xyz[1, 0] * r + rgb_to_xyz[1, 1] * g + rgb_to_xyz[1, 2] * b) * inv_white[1]
            Z = (rgb_to_xyz[2, 0] * r + rgb_to_xyz[2, 1] * g + rgb_to_xyz[2, 2] * b) * inv_white[2]
            ycxcz[y, x, 0] = np.float32(116.0) * Y - np.float32(16.0)
            ycxcz[y, x, 1] = np.float32(500.0) * (X - Y)
            ycxcz[y, x, 2] = np.float32(200.0) * (Y - Z)
    # colour: filter along x, then along y (border pixels repeated)
    half = ycx_w.shape[0] // 2
    tmp = np.empty((h, w, 4), dtype=np.float32)  # Y, Cx, Cz part 1, Cz part 2
    for y in range(h):
        for x in range(w):
            s0 = zero
            s1 = zero
            s2 = zero
            s3 = zero
            for i in range(-half, half + 1):
                xx = min(max(0, x + i), w - 1)
                s0 += ycx_w[i + half, 0] * ycxcz[y, xx, 0]
                s1 += ycx_w[i + half, 1] * ycxcz[y, xx, 1]
                s2 += cz_w[i + half, 0] * ycxcz[y, xx, 2]
                s3 += cz_w[i + half, 1] * ycxcz[y, xx, 2]
            tmp[y, x, 0] = s0
            tmp[y, x, 1] = s1
            tmp[y, x, 2] = s2
            tmp[y, x, 3] = s3
    for y in range(h):
        for x in range(w):
            s0 = zero
            s1 = zero
            s2 = zero
            s3 = zero
            for i in range(-half, half + 1):
                yy = min(max(0, y + i), h - 1)
                s0 += ycx_w[i + half, 0] * tmp[yy, x, 0]
                s1 += ycx_w[i + half, 1] * tmp[yy, x, 1]
                s2 += cz_w[i + half, 0] * tmp[yy, x, 2]
                s3 += cz_w[i + half, 1] * tmp[yy, x, 3]
            cz = s2 + s3
            Yn = (s0 + np.float32(16.0)) / np.float32(116.0)
            X = (Yn + s1 / np.float32(500.0)) * white[0]
            Y = Yn * white[1]
            Z = (Yn - cz / np.float32(200.0)) * white[2]
            r = xyz_to_rgb[0, 0] * X + xyz_to_rgb[0, 1] * Y + xyz_to_rgb[0, 2] * Z
            g = xyz_to_rgb[1, 0] * X + xyz_to_rgb[1, 1] * Y + xyz_to_rgb[1, 2] * Z
            b = xyz_to_rgb[2, 0] * X + xyz_to_rgb[2, 1] * Y + xyz_to_rgb[2, 2] * Z
            r = min(max(r, zero), one)
            g = min(max(g, zero), one)
            b = min(max(b, zero), one)
            fx = _lab_f((rgb_to_xyz[0, 0] * r + rgb_to_xyz[0, 1] * g + rgb_to_xyz[0, 2] * b) * inv_white[0])
            fy = _lab_f((rgb_to_xyz[1, 0] * r + rgb_to_xyz[1, 1] * g + rgb_to_xyz[1, 2] * b) * inv_white[1])
            fz = _lab_f((rgb_to_xyz[2, 0] * r + rgb_to_xyz[2, 1] * g + rgb_to_xyz[2, 2] * b) * inv_white[2])
            L = np.float32(116.0) * fy - np.float32(16.0)
            out[y, x, 0] = L
            out[y, x, 1] = np.float32(0.01) * L * (np.float32(500.0) * (fx - fy))
            out[y, x, 2] = np.float32(0.01) * L * (np.float32(200.0) * (fy - fz))
    # features: derivatives along x with the Gaussian along y, and the other way round
    half = feat_w.shape[0] // 2
    inv116 = np.float32(1.0) / np.float32(116.0)
    s16 = np.float32(16.0) / np.float32(116.0)
    for y in range(h):
        for x in range(w):
            d = zero
            dd = zero
            gs = zero
            for i in range(-half, half + 1):
                xx = min(max(0, x + i), w - 1)
                v = ycxcz[y, xx, 0] * inv116 + s16
                d += feat_w[i + half, 1] * v
                dd += feat_w[i + half, 2] * v
                gs += feat_w[i + half, 0] * v
            tmp[y, x, 0] = d
            tmp[y, x, 1] = dd
            tmp[y, x, 2] = gs
    for y in range(h):
        for x in range(w):
            dx = zero
            ddx = zero
            dy = zero
            ddy = zero
            for i in range(-half, half + 1):
                yy = min(max(0, y + i), h - 1)
                dx += feat_w[i + half, 0] * tmp[yy, x, 0]
                ddx += feat_w[i + half, 0] * tmp[yy, x, 1]
                dy += feat_w[i + half, 1] * tmp[yy, x, 2]
                ddy += feat_w[i + half, 2] * tmp[yy, x, 2]
            out[y, x, 3] = math.sqrt(dx * dx + dy * dy)
            out[y, x, 4] = math.sqrt(ddx * ddx + ddy * ddy)


@njit(nogil=True, cache=True)
def _meet(ref, test, cmax, pccmax, qc, qf, pt, out):
    h, w = ref.shape[0], ref.shape[1]
    norm = np.float32(1.0) / np.float32(math.sqrt(2.0))
    one = np.float32(1.0)
    for y in range(h):
        for x in range(w):
            dl = abs(ref[y, x, 0] - test[y, x, 0])
            da = ref[y, x, 1] - test[y, x, 1]
            db = ref[y, x, 2] - test[y, x, 2]
            c = (dl + np.float32(math.sqrt(da * da + db * db))) ** qc
            if c < pccmax:
                c *= pt / pccmax
            else:
                c = pt + ((c - pccmax) / (cmax - pccmax)) * (one - pt)
            fe = abs(ref[y, x, 3] - test[y, x, 3])
            fp = abs(ref[y, x, 4] - test[y, x, 4])
            f = (norm * max(fe, fp)) ** qf
            out[y, x] = c ** (one - f)


def _hunt_lab(rgb):
    xyz = (RGB_TO_XYZ.astype(np.float64) @ np.asarray(rgb, dtype=np.float64)) * INV_WHITE
    d = 6.0 / 29.0
    f = np.where(xyz > d ** 3, np.cbrt(xyz), xyz / (3 * d * d) + 4.0 / 29.0)
    L = 116.0 * f[1] - 16.0
    return np.array([L, 0.01 * L * 500.0 * (f[0] - f[1]), 0.01 * L * 200.0 * (f[1] - f[2])])


def _cmax() -> float:
    """The HyAB distance of green to blue, Hunt-adjusted, raised to q_c: FLIP's largest colour error."""
    g, b = _hunt_lab((0.0, 1.0, 0.0)), _hunt_lab((0.0, 0.0, 1.0))
    return float(abs(g[0] - b[0]) + math.hypot(g[1] - b[1], g[2] - b[2])) ** float(QC)


CMAX = F(_cmax())


def image_features(srgb: np.ndarray, ppd: float = 67.0, linear: bool = False) -> np.ndarray:
    """(h, w, 5) float32: one display image's half of FLIP (``srgb``: (h, w, 3) in [0, 1],
    sRGB-encoded as FLIP takes an LDR image; ``linear``: the linear Rec.709 values instead, which
    FLIP's first step would decode the encoded ones back to, so the encoding is skipped)."""
    srgb = np.ascontiguousarray(srgb, dtype=F)
    ycx, cz = spatial_filters(float(ppd))  # the cached weights, read only by the kernel
    out = np.empty(srgb.shape[:2] + (5,), dtype=F)
    _features(srgb, bool(linear), ycx, cz, feature_filter(float(ppd)), RGB_TO_XYZ, XYZ_TO_RGB, WHITE, INV_WHITE, out)
    return out


def flip_from_features(ref: np.ndarray, test: np.ndarray) -> np.ndarray:
    """(h, w) float32 FLIP error of ``test`` against ``ref`` (both ``image_features``)."""
    if ref.shape != test.shape:
        raise ValueError(f"feature maps differ in shape: {ref.shape} vs {test.shape}")
    out = np.empty(ref.shape[:2], dtype=F)
    _meet(ref, test, CMAX, F(PC * CMAX), QC, QF, PT, out)
    return out
