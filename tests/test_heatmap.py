"""The ΔE heat map's colours (phong_core.heatmap), against matplotlib's own colour map and the
sRGB formula written out here."""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import heatmap


def srgb_to_linear(v):
    """IEC 61966-2-1, written out here independently of phong_core.colour."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


# ----------------------------------------------------------------------------- heat map
def test_inferno_matches_matplotlib_within_7_of_255():
    import matplotlib

    t = np.linspace(0.0, 1.0, 2001)
    ref = matplotlib.colormaps["inferno"](t)[:, :3]
    got = heatmap.inferno_srgb(t)
    err = np.abs(got - ref).max() * 255
    assert err < 7.0, f"largest difference from matplotlib's inferno: {err:.2f}/255"


def test_heat_rgba_scale_grey_and_linear_encoding():
    heat = np.array([[0.0, 5.0], [10.0, np.nan]])
    rgba, vmax = heatmap.heat_rgba(heat)
    assert vmax == pytest.approx(np.percentile([0.0, 5.0, 10.0], 99.9))
    assert rgba.shape == (2, 2, 4) and rgba.dtype == np.float32
    np.testing.assert_allclose(rgba[..., 3], 1.0)
    np.testing.assert_allclose(rgba[1, 1, :3], srgb_to_linear([0.5, 0.5, 0.5]), rtol=1e-6)  # not compared
    np.testing.assert_allclose(rgba[0, 0, :3], srgb_to_linear(heatmap.INFERNO_SRGB[0]), rtol=1e-6)
    # 10 is just above the 99.9th percentile: clamped to the top colour
    np.testing.assert_allclose(rgba[1, 0, :3], srgb_to_linear(heatmap.INFERNO_SRGB[-1]), rtol=1e-6)


def test_heat_scale_never_below_one_jnd():
    assert heatmap.scale_max(np.full((3, 3), 0.01)) == 1.0
    assert heatmap.scale_max(np.full((3, 3), np.nan)) == 1.0


def test_heat_rgba_rejects_bad_input():
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        heatmap.heat_rgba(np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match="positive"):
        heatmap.heat_rgba(np.zeros((2, 2)), vmax=0.0)


def test_marked_pixels_are_cyan_and_left_out_of_the_scale():
    heat = np.array([[0.5, 50.0], [2.0, np.nan]])
    marks = np.array([[False, True], [False, False]])
    srgb, vmax = heatmap.heat_srgb(heat, marks=marks)
    assert vmax == pytest.approx(np.percentile([0.5, 2.0], 99.9))  # 50 (a visibility mismatch) is not in it
    np.testing.assert_allclose(srgb[0, 1], heatmap.MARKED_SRGB)
    np.testing.assert_allclose(srgb[1, 1], heatmap.NOT_COMPARED_SRGB)
