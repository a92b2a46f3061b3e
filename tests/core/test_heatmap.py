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


def test_written_heat_map_holds_the_pixels_and_a_colour_bar(tmp_path):
    """heat.png: the map's pixels one for one (8-bit rounding of heat_srgb: inferno's table,
    grey where not compared, cyan where marked) inside a white border, a colour bar at its right
    whose colours run from inferno(0) at the bottom to inferno(1) at the top."""
    from phong_core.compare import write_heatmap
    from phong_core.imageio import read_image

    y, x = np.mgrid[0:90, 0:120]
    heat = x / 40.0
    heat[:5, :5] = np.nan
    marks = (x == 100)
    vmax = write_heatmap(tmp_path / "heat.png", heat, marks=marks)
    assert vmax == pytest.approx(max(1.0, np.percentile(heat[np.isfinite(heat) & ~marks], 99.9)))
    png = np.rint(read_image(tmp_path / "heat.png")[..., :3] * 255.0).astype(int)
    pad = 6
    block = png[pad:pad + 90, pad:pad + 120]
    t = np.clip(np.where(np.isfinite(heat), heat, 0.0) / vmax, 0.0, 1.0)
    want = np.rint(np.stack([np.interp(t, np.linspace(0, 1, 17), heatmap.INFERNO_SRGB[:, c]) for c in range(3)], -1) * 255)
    want[:5, :5] = np.rint(np.array(heatmap.NOT_COMPARED_SRGB) * 255)
    want[marks] = np.rint(np.array(heatmap.MARKED_SRGB) * 255)
    assert np.abs(block - want).max() <= 1
    assert (png[:pad] == 255).all() and (png[:, :pad] == 255).all()  # the border
    bar = png[pad:pad + 90, pad + 120:].astype(float)
    # inferno's ends: near-black purple (0, 0, 4) at 0 and pale yellow (252, 255, 164) at 1
    dark = (bar.sum(-1) < 40) & (bar[..., 2] > bar[..., 0])  # purple-black, not the black outline
    yellow = (bar[..., 0] > 200) & (bar[..., 1] > 200) & (bar[..., 2] < 180)
    rows_dark, rows_yellow = np.flatnonzero(dark.any(1)), np.flatnonzero(yellow.any(1))
    assert rows_dark.size and rows_yellow.size and rows_yellow.max() < rows_dark.min()  # 1 at the top


def test_heat_rgba_is_the_decode_of_every_pixel_of_heat_srgb():
    """heat_rgba colours the compared pixels and decodes the two fixed colours once: the same
    float32 values, bit for bit, as decoding heat_srgb's whole image pixel by pixel."""
    from phong_core.colour import srgb_decode

    rng = np.random.default_rng(11)
    heat = rng.gamma(1.5, 2.0, (90, 160))
    heat[rng.random(heat.shape) < 0.4] = np.nan
    heat[:3] = 0.0
    marks = rng.random(heat.shape) < 0.05
    for kw in ({}, {"marks": marks}, {"marks": marks, "vmax": 3.0}):
        srgb, vmax = heatmap.heat_srgb(heat, **kw)
        want = np.ones(heat.shape + (4,), dtype=np.float32)
        want[..., :3] = srgb_decode(srgb)
        got, got_vmax = heatmap.heat_rgba(heat, **kw)
        assert got_vmax == vmax and got.dtype == np.float32 and np.array_equal(got, want)


@pytest.mark.parametrize("h, title, vmax", [(54, "ΔE2000", 57.3), (180, "ΔE2000", 1.0), (180, "ΔE HyAB", 3.7),
                                            (360, "ΔE HyAB", 250.0), (1080, "FLIP", 1.0), (90, "ΔE2000", 12300.0)])
def test_colour_bar_is_matplotlibs(h, title, vmax):
    """The colour bar placed by numpy (compare._colour_bar) against the matplotlib colour bar it
    replaces, drawn here as it was (a 90-pixel wide figure as tall as the map, at least 60, the
    bar at [0.06, margin, 0.16, 1 - 2 margin]): the same size, the same colours in the bar (within
    a few 8-bit codes: the same 256-entry table), the same ticks with the same labels, each tick
    within 1.5 pixels of matplotlib's, and its text as dark pixels right of the bar."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.figure import Figure

    from phong_core import compare

    bh = max(h, 60)
    fig = Figure(figsize=(90 / 100, bh / 100), dpi=100, facecolor="white")
    FigureCanvasAgg(fig)
    margin = min(0.08, 10.0 / bh)
    cax = fig.add_axes([0.06, margin, 0.16, 1.0 - 2 * margin])
    mappable = ScalarMappable(norm=Normalize(0.0, vmax), cmap=ListedColormap(heatmap.inferno_srgb(np.linspace(0, 1, 256))))
    fig.colorbar(mappable, cax=cax).set_label(title)
    fig.canvas.draw()
    want = np.array(fig.canvas.buffer_rgba())[..., :3].astype(int)
    ticks = [(v, t.get_text()) for v, t in zip(cax.get_yticks(), cax.get_yticklabels()) if -1e-9 <= v <= vmax * (1 + 1e-9)]
    want_rows = [bh - cax.transData.transform((0.0, v))[1] for v, _ in ticks]

    got = compare._colour_bar(h, title, vmax).astype(int)
    assert got.shape == want.shape == (bh, compare.BAR_WIDTH, 3)
    inner = (slice(12, bh - 12), slice(8, 17))  # inside the bar, away from its frame
    assert np.abs(got[inner] - want[inner]).max() <= 4
    values, labels, offset = compare.bar_ticks(vmax, bh - 2 * round(margin * bh))
    assert [(float(v), s) for v, s in zip(values, labels)] == [(float(v), s) for v, s in ticks] and offset == ""
    bottom, top = bh - round(margin * bh), round(margin * bh)
    for v, row in zip(values, want_rows):
        got_row = round(bottom - v / vmax * (bottom - top + 1))
        assert abs(got_row - row) <= 1.5, (v, got_row, row)
        assert (got[got_row, 20:25].sum(-1) < 100).all()  # the tick mark, black
        assert (got[max(got_row - 3, 0):got_row + 4, 28:60].sum(-1) < 384).any()  # its label beside it
    assert (got[bh // 2 - 15:bh // 2 + 15, 45:].sum(-1) < 384).any()  # the title
