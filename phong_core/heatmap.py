"""ΔE heat maps: per-pixel differences as colours (no bpy, no matplotlib).

The one colouring of a difference image, used by the batch's heat.png (compare.write_heatmap
frames it with a colour bar) and by the add-on's 'Phong ΔE2000' image. The colour map is
matplotlib's 'inferno' (van der Walt and Smith, 2015, CC0), sampled here at 17 evenly spaced
points and interpolated linearly (within 7/255 of matplotlib's 256-entry table). The scale runs
from 0 to the larger of 1 JND and the 99.9th percentile of the compared pixels that are not
marked, so a perfect match reads 'below 1' and a few visibility mismatches do not flatten the
rest. Pixels not compared (NaN: uncovered in either image) are mid grey; marked pixels
(visibility mismatches: the two renderers show different surfaces) are cyan.
"""

from __future__ import annotations

import numpy as np

from .colour import srgb_decode

JND = 1.0
# inferno at t = 0, 1/16, ..., 1, sRGB-encoded (matplotlib.colormaps['inferno']).
INFERNO_SRGB = np.array([
    (0.0015, 0.0005, 0.0139), (0.0423, 0.0281, 0.1411), (0.1293, 0.0473, 0.2908),
    (0.2383, 0.0366, 0.3964), (0.3415, 0.0623, 0.4294), (0.4412, 0.0993, 0.4316),
    (0.5409, 0.1347, 0.4151), (0.6401, 0.1714, 0.3811), (0.7357, 0.2159, 0.3302),
    (0.8224, 0.2752, 0.2661), (0.8943, 0.3534, 0.1936), (0.9470, 0.4492, 0.1153),
    (0.9784, 0.5579, 0.0349), (0.9879, 0.6753, 0.0653), (0.9746, 0.7977, 0.2063),
    (0.9476, 0.9174, 0.4107), (0.9884, 0.9984, 0.6449),
])
NOT_COMPARED_SRGB = (0.5, 0.5, 0.5)
MARKED_SRGB = (0.0, 0.9, 1.0)


def scale_max(heat: np.ndarray, marks: np.ndarray | None = None) -> float:
    """Top of the colour scale: max(1 JND, 99.9th percentile of the compared, unmarked pixels)."""
    keep = np.isfinite(heat) if marks is None else np.isfinite(heat) & ~np.asarray(marks, dtype=bool)
    finite = heat[keep]
    return max(JND, float(np.percentile(finite, 99.9))) if finite.size else JND


def inferno_srgb(t: np.ndarray) -> np.ndarray:
    """(...,) values in [0, 1] (clamped) -> (..., 3) sRGB-encoded colours."""
    # piecewise linear between the table's 17 points (np.interp's values), all channels at once
    u = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0) * (len(INFERNO_SRGB) - 1)
    i = np.minimum(u.astype(np.intp), len(INFERNO_SRGB) - 2)
    frac = (u - i)[..., None]
    return INFERNO_SRGB[i] * (1.0 - frac) + INFERNO_SRGB[i + 1] * frac


def _colours(heat: np.ndarray, vmax: float | None, marks: np.ndarray | None):
    """(vmax, pixels coloured by the map (H, W) bool, their sRGB colours (n, 3), marks (H, W)
    bool or None): the map's colours computed for the compared, unmarked pixels only (a render
    compares a fraction of its pixels; the others take one of two fixed colours)."""
    heat = np.asarray(heat, dtype=np.float64)
    if heat.ndim != 2:
        raise ValueError(f"heat map must be (H, W), got shape {heat.shape}")
    if marks is not None and np.shape(marks) != heat.shape:
        raise ValueError(f"marks have shape {np.shape(marks)}, the heat map {heat.shape}")
    vmax = scale_max(heat, marks) if vmax is None else float(vmax)
    if not vmax > 0.0:
        raise ValueError(f"heat-map scale must be positive, got {vmax!r}")
    marks = None if marks is None else np.asarray(marks, dtype=bool)
    coloured = np.isfinite(heat) if marks is None else np.isfinite(heat) & ~marks
    return vmax, coloured, inferno_srgb(heat[coloured] / vmax), marks


def heat_srgb(heat: np.ndarray, vmax: float | None = None, marks: np.ndarray | None = None):
    """(H, W) ΔE (NaN = not compared) -> ((H, W, 3) sRGB-encoded colours in [0, 1], vmax)."""
    vmax, coloured, colours, marks = _colours(heat, vmax, marks)
    srgb = np.empty(np.shape(heat) + (3,))
    srgb[...] = NOT_COMPARED_SRGB
    srgb[coloured] = colours
    if marks is not None:
        srgb[marks] = MARKED_SRGB
    return srgb, vmax


def heat_rgba(heat: np.ndarray, vmax: float | None = None, marks: np.ndarray | None = None):
    """(H, W) ΔE -> ((H, W, 4) float32 scene-linear RGBA, vmax): the sRGB decode of the colours,
    so that a float image shown with the display transform only (Blender's Image with
    use_view_as_render off) shows exactly the heat-map colours. The two fixed colours are
    decoded once, the map's colours per compared pixel (the same values as decoding every
    pixel: tests/core/test_heatmap.py)."""
    vmax, coloured, colours, marks = _colours(heat, vmax, marks)
    rgba = np.ones(np.shape(heat) + (4,), dtype=np.float32)
    rgba[..., :3] = srgb_decode(np.asarray(NOT_COMPARED_SRGB, dtype=np.float64))
    rgba[coloured, :3] = srgb_decode(colours)
    if marks is not None:
        rgba[marks, :3] = srgb_decode(np.asarray(MARKED_SRGB, dtype=np.float64))
    return rgba, vmax


def _code8(srgb) -> np.ndarray:
    return np.clip(np.rint(np.asarray(srgb, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)


def heat_srgb8(heat: np.ndarray, vmax: float | None = None, marks: np.ndarray | None = None):
    """((H, W, 3) uint8 8-bit code values, vmax): heat_srgb's colours rounded to 8 bits (the same
    values as rounding its whole image; the map's colours are computed and rounded for the
    compared pixels only, the two fixed colours once)."""
    vmax, coloured, colours, marks = _colours(heat, vmax, marks)
    code = np.empty(np.shape(heat) + (3,), dtype=np.uint8)
    code[...] = _code8(NOT_COMPARED_SRGB)
    code[coloured] = _code8(colours)
    if marks is not None:
        code[marks] = _code8(MARKED_SRGB)
    return code, vmax
