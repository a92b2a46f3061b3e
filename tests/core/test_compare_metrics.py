"""The large-difference metrics of phong_core.compare: ΔE HyAB against its formula written out
here from CIE L*a*b* (CIE 15:2004) computed independently, FLIP on images whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import compare


def _lab(rgb):
    """Rec.709 linear -> CIE L*a*b* (D65), written out: the sRGB matrix of IEC 61966-2-1."""
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = np.asarray(rgb, float) @ m.T
    white = np.array([0.95047, 1.0, 1.08883])
    t = xyz / white
    f = np.where(t > (6 / 29) ** 3, np.cbrt(t), t / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], axis=-1)


def test_hyab_is_abs_dl_plus_chroma_distance():
    rng = np.random.default_rng(3)
    a, b = rng.random((500, 3)), rng.random((500, 3))
    la, lb = _lab(a), _lab(b)
    want = np.abs(la[:, 0] - lb[:, 0]) + np.hypot(la[:, 1] - lb[:, 1], la[:, 2] - lb[:, 2])
    np.testing.assert_allclose(compare.delta_e_hyab(a, b), want, rtol=2e-3, atol=2e-3)  # 4-digit matrix above


def test_flip_is_zero_for_equal_images_and_large_for_black_against_white():
    img = np.ones((32, 32, 4))
    img[..., :3] = 0.3
    assert np.abs(compare.flip_map(img, img)).max() == 0.0
    black = img.copy()
    black[..., :3] = 0.0
    white = img.copy()
    white[..., :3] = 1.0
    assert compare.flip_map(black, white).min() > 0.9


def test_compare_reports_the_metrics_over_the_compared_pixels_only():
    a = np.ones((20, 30, 4))
    a[..., :3] = 0.5
    b = a.copy()
    b[5:10, 5:10, :3] = 0.7
    b[0, :, 3] = 0.0  # a row not covered in b: left out of every statistic
    c = compare.compare(a, b, metrics=("hyab", "flip"))
    assert c.pixels_compared == 20 * 30 - 30
    assert np.isnan(c.heat_hyab[0]).all() and np.isnan(c.heat_flip[0]).all()
    assert c.delta_e_hyab["max"] == pytest.approx(float(np.nanmax(c.heat_hyab)))
    assert c.flip["max"] == pytest.approx(float(np.nanmax(c.heat_flip)))
    assert "delta_e_hyab" not in compare.compare(a, b).summary()
    with pytest.raises(ValueError, match="unknown metric"):
        compare.compare(a, b, metrics=("psnr",))


def test_a_render_as_float32_is_compared_as_its_float64_copy():
    """compare() reads a render's float32 pixels as they are (only the alpha planes and the
    compared pixels made float64): every figure and the heat map are those of comparing a
    float64 copy of the two images, bit for bit (coverage thresholds at 0.5 and 0.999 included:
    alphas at, just below and just above them)."""
    rng = np.random.default_rng(7)
    h, w = 60, 80
    a = rng.random((h, w, 4)).astype(np.float32) * np.float32(1.4)
    b = np.clip(a + rng.normal(0.0, 0.03, a.shape).astype(np.float32), 0.0, None)
    edges = np.array([0.5, np.nextafter(np.float32(0.5), 0), 0.999, np.nextafter(np.float32(0.999), 0),
                      np.nextafter(np.float32(0.999), 2), 1.0, 0.0], dtype=np.float32)
    a[..., 3] = rng.choice(edges, (h, w))
    b[..., 3] = rng.choice(edges, (h, w))
    same = rng.random((h, w)) > 0.1
    for kw in ({}, {"same_surface": same}, {"metrics": ("hyab",)}):
        got = compare.compare(a, b, "Linear Rec.709", backend="numpy", **kw)
        want = compare.compare(a.astype(np.float64), b.astype(np.float64), "Linear Rec.709", backend="numpy", **kw)
        assert got.summary() == want.summary()
        assert np.array_equal(got.heat, want.heat, equal_nan=True)
        assert got.pixels_compared > 0 and got.coverage_mismatch_pixels > 0
