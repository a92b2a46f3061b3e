"""CIE L*a*b* and CIEDE2000 in numpy alone: the colour difference of phong_core.fit.

phong_core.compare measures images with colour-science; the Phong fit (``fit.py``) runs inside
Blender's own Python, often many times per button press, where importing colour-science takes
seconds. This module computes the same quantities from their definitions, each checked against
colour-science in tests/core/test_fit.py:

    xyz_from_rgb_matrix(color_space) -> (3, 3)   linear working-space RGB -> CIE XYZ (D65, Y = 1)
    lab_from_rgb(rgb, color_space) -> (..., 3)   CIE 1976 L*a*b* relative to D65
    delta_e2000(lab_1, lab_2) -> (...)           CIEDE2000 with kL = kC = kH = 1
    delta_e2000_rgb(rgb_1, rgb_2, color_space) -> (...)

References
----------
- SMPTE RP 177-1993, Derivation of Basic Television Color Equations (the normalized primary
  matrix from the primaries' and the white's chromaticities).
- Lam, K. M. (1985), the Bradford chromatic adaptation transform, as given in CIE 160:2004.
- CIE 15:2004, Colorimetry, section 8.2.1 (CIE 1976 L*a*b*).
- Sharma, G., Wu, W., Dalal, E. N. (2005), "The CIEDE2000 color-difference formula:
  implementation notes, supplementary test data, and mathematical observations", Color
  Research & Application 30(1), 21-30: equations (1) to (22).
"""

from __future__ import annotations

import functools

import numpy as np

from .colour import CHROMATICITIES

D65_XY = (0.3127, 0.3290)
# Bradford cone-response matrix (CIE 160:2004)
BRADFORD = np.array([[0.8951, 0.2664, -0.1614],
                     [-0.7502, 1.7135, 0.0367],
                     [0.0389, -0.0685, 1.0296]])
EPSILON = (6.0 / 29.0) ** 3  # CIE 15:2004: the L* function's linear segment below this
KAPPA = (29.0 / 3.0) ** 3


def _xyz_of_xy(x: float, y: float) -> np.ndarray:
    return np.array([x / y, 1.0, (1.0 - x - y) / y])


@functools.lru_cache(maxsize=None)
def _matrix(color_space: str) -> np.ndarray:
    if color_space not in CHROMATICITIES:
        raise ValueError(f"unknown working colour space {color_space!r}; known: {sorted(CHROMATICITIES)}")
    rx, ry, gx, gy, bx, by, wx, wy = CHROMATICITIES[color_space]
    primaries = np.stack([_xyz_of_xy(rx, ry), _xyz_of_xy(gx, gy), _xyz_of_xy(bx, by)], axis=1)
    white = _xyz_of_xy(wx, wy)
    npm = primaries * np.linalg.solve(primaries, white)[None, :]  # SMPTE RP 177: P diag(P^-1 W)
    if (wx, wy) == D65_XY:
        return npm
    # Bradford adaptation of the space's white to D65: B^-1 diag(rho_D65 / rho_white) B
    cone_src, cone_dst = BRADFORD @ white, BRADFORD @ _xyz_of_xy(*D65_XY)
    adapt = np.linalg.solve(BRADFORD, np.diag(cone_dst / cone_src) @ BRADFORD)
    return adapt @ npm


def xyz_from_rgb_matrix(color_space: str = "Linear Rec.709") -> np.ndarray:
    """(3, 3) matrix taking linear RGB of ``color_space`` to CIE XYZ under D65 (white Y = 1)."""
    return _matrix(color_space).copy()


def lab_from_xyz(xyz: np.ndarray) -> np.ndarray:
    """CIE 1976 L*a*b* of (..., 3) XYZ relative to the D65 white (CIE 15:2004, 8.2.1)."""
    t = np.asarray(xyz, dtype=np.float64) / _xyz_of_xy(*D65_XY)
    f = np.where(t > EPSILON, np.cbrt(np.maximum(t, EPSILON)), (KAPPA * t + 16.0) / 116.0)
    return np.stack([116.0 * f[..., 1] - 16.0, 500.0 * (f[..., 0] - f[..., 1]), 200.0 * (f[..., 1] - f[..., 2])],
                    axis=-1)


def lab_from_rgb(rgb: np.ndarray, color_space: str = "Linear Rec.709") -> np.ndarray:
    """CIE L*a*b* (D65) of (..., 3) scene-linear RGB in ``color_space``."""
    return lab_from_xyz(np.asarray(rgb, dtype=np.float64) @ _matrix(color_space).T)


def delta_e2000(lab_1: np.ndarray, lab_2: np.ndarray) -> np.ndarray:
    """CIEDE2000 between (..., 3) L*a*b* arrays (Sharma et al. 2005, eqs. 1-22; kL = kC = kH = 1)."""
    L1, a1, b1 = np.moveaxis(np.asarray(lab_1, dtype=np.float64), -1, 0)
    L2, a2, b2 = np.moveaxis(np.asarray(lab_2, dtype=np.float64), -1, 0)
    C_bar = 0.5 * (np.hypot(a1, b1) + np.hypot(a2, b2))  # eq. 2-3
    G = 0.5 * (1.0 - np.sqrt(C_bar ** 7 / (C_bar ** 7 + 25.0 ** 7)))  # eq. 4
    a1_prime, a2_prime = (1.0 + G) * a1, (1.0 + G) * a2  # eq. 5
    C1_prime, C2_prime = np.hypot(a1_prime, b1), np.hypot(a2_prime, b2)  # eq. 6
    h1_prime = np.degrees(np.arctan2(b1, a1_prime)) % 360.0  # eq. 7 (0 where a' = b = 0)
    h2_prime = np.degrees(np.arctan2(b2, a2_prime)) % 360.0
    delta_L_prime = L2 - L1  # eq. 8
    delta_C_prime = C2_prime - C1_prime  # eq. 9
    chroma_product = C1_prime * C2_prime
    dh = h2_prime - h1_prime  # eq. 10
    dh = np.where(dh > 180.0, dh - 360.0, np.where(dh < -180.0, dh + 360.0, dh))
    dh = np.where(chroma_product == 0.0, 0.0, dh)
    delta_H_prime = 2.0 * np.sqrt(chroma_product) * np.sin(np.radians(dh) / 2.0)  # eq. 11
    L_bar_prime = 0.5 * (L1 + L2)  # eq. 12
    C_bar_prime = 0.5 * (C1_prime + C2_prime)  # eq. 13
    h_sum = h1_prime + h2_prime  # eq. 14
    h_bar_prime = np.where(np.abs(h1_prime - h2_prime) <= 180.0, 0.5 * h_sum,
                           np.where(h_sum < 360.0, 0.5 * (h_sum + 360.0), 0.5 * (h_sum - 360.0)))
    h_bar_prime = np.where(chroma_product == 0.0, h_sum, h_bar_prime)
    T = (1.0 - 0.17 * np.cos(np.radians(h_bar_prime - 30.0)) + 0.24 * np.cos(np.radians(2.0 * h_bar_prime))
         + 0.32 * np.cos(np.radians(3.0 * h_bar_prime + 6.0)) - 0.20 * np.cos(np.radians(4.0 * h_bar_prime - 63.0)))
    delta_theta = 30.0 * np.exp(-(((h_bar_prime - 275.0) / 25.0) ** 2))  # eq. 16
    R_C = 2.0 * np.sqrt(C_bar_prime ** 7 / (C_bar_prime ** 7 + 25.0 ** 7))  # eq. 17
    S_L = 1.0 + 0.015 * (L_bar_prime - 50.0) ** 2 / np.sqrt(20.0 + (L_bar_prime - 50.0) ** 2)  # eq. 18
    S_C = 1.0 + 0.045 * C_bar_prime  # eq. 19
    S_H = 1.0 + 0.015 * C_bar_prime * T  # eq. 20
    R_T = -np.sin(np.radians(2.0 * delta_theta)) * R_C  # eq. 21
    dL, dC, dH = delta_L_prime / S_L, delta_C_prime / S_C, delta_H_prime / S_H
    return np.sqrt(np.maximum(dL * dL + dC * dC + dH * dH + R_T * dC * dH, 0.0))  # eq. 22


def delta_e2000_rgb(rgb_1: np.ndarray, rgb_2: np.ndarray, color_space: str = "Linear Rec.709") -> np.ndarray:
    """Per-element CIEDE2000 between (..., 3) scene-linear RGB arrays of ``color_space``."""
    return delta_e2000(lab_from_rgb(rgb_1, color_space), lab_from_rgb(rgb_2, color_space))
