"""The compiled per-pixel differences (phong_core/jit/metrics.py) against colour-science, the
reference (phong_core.compare with backend 'numpy'): CIEDE2000, HyAB and ΔE ITP of the same
pixels, in every working space, on renders' values and on the hard cases of the formulas
(achromatic colours, hues either side of 0/360 degrees, mean hues past 180 degrees apart, values
far above white, black); and the comparisons' statistics either way.

Bounds, relative above one ΔE unit and absolute below it: CIEDE2000 and HyAB within 1e-11 (the
Lab values, 0-100, agree to a few ulp, ~1e-14, and a difference inherits that absolute error; the
matrix products may round the last bit differently), ΔE ITP within 1e-9 (PQ's steep power near
black and its factor 720 amplify the same last-bit differences; measured: 1.2e-10)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from phong_core import colour as colour_mod
from phong_core import compare as cmp
from phong_core import jit

pytestmark = pytest.mark.skipif(not jit.available(), reason=f"numba: {jit.status()}")

RNG = np.random.default_rng(2026)


def _close(got, want, rel):
    scale = np.maximum(np.abs(want), 1.0)  # relative above one ΔE unit, absolute below it
    assert np.all(np.isfinite(got) == np.isfinite(want))
    ok = np.isfinite(want)
    err = np.abs(got[ok] - want[ok]) / scale[ok]
    assert err.max(initial=0.0) <= rel, (err.max(), np.argmax(err))


def _pairs(n=4000):
    a = RNG.random((n, 3)) * RNG.choice([0.01, 0.3, 1.0, 4.0, 40.0], size=(n, 1))
    b = np.clip(a + RNG.normal(0.0, 0.02, (n, 3)) * RNG.choice([0.0, 0.1, 1.0, 10.0], size=(n, 1)), 0.0, None)
    grey = RNG.random((200, 1)) * 2.0
    a = np.concatenate([a, np.repeat(grey, 3, 1), np.zeros((5, 3)), np.eye(3)])
    b = np.concatenate([b, np.repeat(grey * 1.01, 3, 1), np.zeros((5, 3)), np.eye(3)[::-1]])
    return a, b


@pytest.mark.parametrize("space", sorted(colour_mod.WORKING_SPACES))
def test_the_matrices_are_colour_sciences(space):
    x = RNG.random((50, 3))
    assert np.allclose(x @ colour_mod.xyz_d65_matrix(space).T, colour_mod.rgb_to_xyz(x, space), rtol=0, atol=2e-15)
    for target in colour_mod.WORKING_SPACES:
        assert np.allclose(x @ colour_mod.rgb_matrix(space, target).T, colour_mod.rgb_to_rgb(x, space, target),
                           rtol=0, atol=2e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        white = colour_mod._colour().xy_to_XYZ(colour_mod._d65())
    assert np.allclose(colour_mod.xy_to_xyz(colour_mod.D65_XY), white, rtol=0, atol=1e-15)


@pytest.mark.parametrize("space", sorted(colour_mod.WORKING_SPACES))
def test_pixel_differences_equal_colour_science(space):
    a, b = _pairs()
    want = cmp.pixel_differences(a, b, space, backend="numpy")
    got = cmp.pixel_differences(a, b, space, backend="numba")
    for g, w, rel in zip(got, want, (1e-11, 1e-11, 1e-9)):
        _close(g, w, rel)
    assert got[0].max() > 20 and (got[0] == 0).sum() >= 5  # large differences and identical pixels both met


def _lab_cases():
    """Lab pairs that take every branch of CIEDE2000: a' = b = 0 (hue 0), C'1 C'2 = 0, hue
    differences within / past +-180 degrees, mean hues with sums below / above 360, and Sharma et
    al.'s own kind of pairs (close colours, both signs of a and b)."""
    rows = [
        ((50, 0, 0), (50, 0, 0)), ((50, 0, 0), (60, 0, 0)), ((50, 0, 0), (50, 10, 0)), ((50, 0, 0), (50, 0, -10)),
        ((50, 2.5, 0), (50, 0, -2.5)), ((50, 10, 1), (50, 10, -1)), ((50, -10, 1), (50, -10, -1)),
        ((60, 5, 80), (60, -5, -80)), ((60, 80, 5), (60, 80, -5)), ((30, -70, 5), (30, -70, -5)),
        ((50, 2.6772, -79.7751), (50, 0, -82.7485)), ((50, -1.3802, -84.2814), (50, 0, -82.7485)),
        ((50, 0, 0), (50, -1, 2)), ((50, 2.49, -0.001), (50, -2.49, 0.0009)), ((60.2574, -34.0099, 36.2677),
                                                                              (60.4626, -34.1751, 39.4387)),
    ]
    a = np.array([r[0] for r in rows], dtype=np.float64)
    b = np.array([r[1] for r in rows], dtype=np.float64)
    n = 3000
    ra = np.column_stack([RNG.random(n) * 100, RNG.normal(0, 60, n), RNG.normal(0, 60, n)])
    rb = ra + RNG.normal(0, 1, (n, 3)) * RNG.choice([0.01, 1.0, 30.0], size=(n, 1))
    return np.concatenate([a, ra, a[:, [0, 2, 1]]]), np.concatenate([b, rb, b[:, [0, 2, 1]]])


def test_ciede2000_takes_colour_sciences_every_branch():
    from phong_core.jit import metrics

    a, b = _lab_cases()
    out = np.empty(len(a))
    metrics.ciede2000_lab(a, b, out)
    _close(out, cmp._delta_e2000_lab(a, b), 1e-11)


def test_comparison_statistics_are_the_same_either_way():
    H, W = 36, 64
    a = np.concatenate([RNG.random((H, W, 3)) * 1.5, np.ones((H, W, 1))], axis=2)
    b = np.clip(a + RNG.normal(0, 0.05, a.shape), 0, None)
    b[..., 3] = 1.0
    b[:4, :, 3] = 0.0  # coverage mismatches stay out of the statistics either way
    same = np.ones((H, W), dtype=bool)
    same[10:12] = False
    ref = cmp.compare(a, b, same_surface=same, metrics=("hyab",), backend="numpy").summary()
    got = cmp.compare(a, b, same_surface=same, metrics=("hyab",), backend="numba").summary()
    assert got.keys() == ref.keys()
    for key in ("delta_e2000", "delta_e_hyab", "delta_e_itp", "delta_e2000_all"):
        for stat, v in ref[key].items():
            assert got[key][stat] == pytest.approx(v, rel=1e-9, abs=1e-12), (key, stat)
    for key in ("above_jnd", "coverage_mismatch_pixels", "pixels_compared", "visibility_mismatch_pixels"):
        assert got[key] == ref[key], key


def test_no_covered_pixel_and_a_bad_backend():
    a = np.zeros((4, 4, 4))
    for backend in ("numpy", "numba"):
        c = cmp.compare(a, a, backend=backend)
        assert c.pixels_compared == 0 and c.delta_e2000["max"] == 0.0
    with pytest.raises(ValueError, match="backend 'cuda' is not one of"):
        cmp.compare(a, a, backend="cuda")


@pytest.mark.parametrize("threads", [2, 3, 8])
def test_the_threaded_pass_gives_every_pixel_the_serial_passs_values(threads):
    """From PARALLEL_PIXELS pixels on the compiled loop runs over contiguous slices on several
    threads: each pixel's three values are bitwise those of one serial pass (n not a multiple
    of the slice count, so the last slice is shorter)."""
    rng = np.random.default_rng(11)
    n = cmp.PARALLEL_PIXELS * 2 + 7
    a = rng.random((n, 3)) * 2.0
    b = a * rng.uniform(0.9, 1.1, (n, 1))
    b[::97] = 0.0  # black against colour, and the achromatic branches
    serial = cmp.pixel_differences(a, b, "ACEScg", backend="numba", threads=1)
    got = cmp.pixel_differences(a, b, "ACEScg", backend="numba", threads=threads)
    for s, g in zip(serial, got):
        assert s.shape == g.shape == (n,) and np.array_equal(s, g)
