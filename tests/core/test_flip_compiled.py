"""The compiled FLIP (phong_core/jit/flip.py, compare.flip_map(backend="numba")) against NVIDIA's
flip_evaluator, the reference: the same error map (both are float32 and the separated filters add
in the same order, so what is left is the rounding of exp / pow / sqrt) within 1e-4 per pixel, mean
within 1e-5; up to 1e-3 only where the colour term is within rounding of 0 (a near-black pixel
beside black: L* one float32 step apart, 7.6e-6, which FLIP's exponents 0.7 and 1 - feature raise
to ~4e-4, while the reference rounds both to the same L*: there the larger of the two values is
below 2e-3, checked) on
noise, edges, flat fields, extreme colours, images smaller than the filters, other viewing
distances and the core's own renders; and the per-image cache gives the same values as
recomputing and never mixes two images up."""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import compare, jit

pytestmark = pytest.mark.skipif(not jit.available(), reason=f"numba does not load: {jit.status()}")

TOL = 1e-4
TOL_NEAR_ZERO = 1e-3  # where the colour term is within rounding of 0 (module docstring)


def _assert_close(got, ref, what):
    d = np.abs(got - ref)
    assert d.mean() <= 1e-5, (what, float(d.mean()))
    assert d.max() <= TOL_NEAR_ZERO, (what, float(d.max()))
    loose = d > TOL
    assert (np.maximum(got, ref)[loose] < 2e-3).all(), (what, float(np.maximum(got, ref)[loose].max()))
flip_evaluator = pytest.importorskip("flip_evaluator")


def _reference(a, b, ppd=67.0):
    err, _, _ = flip_evaluator.evaluate(np.ascontiguousarray(a, dtype=np.float32),
                                        np.ascontiguousarray(b, dtype=np.float32), "LDR", inputsRGB=True,
                                        applyMagma=False, computeMeanError=False, parameters={"ppd": float(ppd)})
    return np.asarray(err, dtype=np.float64).reshape(a.shape[:2])


def _compiled(a, b, ppd=67.0):
    from phong_core.jit import flip as jflip  # noqa: PLC0415

    return np.asarray(jflip.flip_from_features(jflip.image_features(a, ppd), jflip.image_features(b, ppd)),
                      dtype=np.float64)


def _cases():
    rng = np.random.default_rng(7)
    h, w = 45, 80
    yy, xx = np.mgrid[0:h, 0:w]
    grad = np.stack([xx / w, yy / h, np.full_like(xx, 0.5, dtype=float)], axis=-1)
    block = grad.copy()
    block[10:30, 20:50] = (1.0, 0.0, 0.0)
    noise = rng.random((h, w, 3))
    noisy = np.clip(noise + rng.normal(0.0, 0.05, noise.shape), 0.0, 1.0)
    black, white = np.zeros((h, w, 3)), np.ones((h, w, 3))
    checker = ((xx // 4 + yy // 4) % 2)[..., None] * np.ones(3)
    line = black.copy()
    line[:, w // 2] = 1.0
    dot = black.copy()
    dot[h // 2, w // 2] = 1.0
    return {"noise": (noise, noisy), "edge": (grad, block), "same": (grad, grad), "black-white": (black, white),
            "primaries": (np.broadcast_to((0.0, 1.0, 0.0), (h, w, 3)), np.broadcast_to((0.0, 0.0, 1.0), (h, w, 3))),
            "checker-shift": (checker, np.roll(checker, 1, axis=1)), "line-dot": (line, dot),
            "tiny": (noise[:3, :5], noisy[:3, :5]), "one-pixel": (noise[:1, :1], black[:1, :1]),
            "tall": (noise[:, :2], noisy[:, :2])}


@pytest.mark.parametrize("case", sorted(_cases()))
def test_equal_to_flip_evaluator(case):
    a, b = (np.asarray(x, dtype=np.float32) for x in _cases()[case])
    ref = _reference(a, b)
    got = _compiled(a, b)
    assert got.shape == ref.shape
    _assert_close(got, ref, case)
    if case == "same":
        assert ref.max() == 0.0 and got.max() == 0.0
    if case == "primaries":  # green against blue: FLIP's largest colour error, so 1
        assert np.allclose(ref, 1.0, atol=1e-5) and np.allclose(got, 1.0, atol=1e-5)


@pytest.mark.parametrize("ppd", [8.0, 30.0, 120.0])
@pytest.mark.parametrize("case", ["edge", "checker-shift", "line-dot", "noise"])
def test_other_viewing_distances(ppd, case):
    a, b = (np.asarray(x, dtype=np.float32) for x in _cases()[case])
    _assert_close(_compiled(a, b, ppd), _reference(a, b, ppd), (case, ppd))


def test_the_cores_renders_through_flip_map(tmp_path):
    """flip_map as the batch calls it (linear RGBA, composited over a background): the core's
    Phong and flat renders of a bundled scene's extraction, numba against the reference."""
    from phong_core.render import Renderer  # noqa: PLC0415
    from phong_tools.scenes.example import course_scene  # noqa: PLC0415

    r = Renderer(course_scene("phong", width=96, height=54))
    phong = r.render(shading="phong", backend="numpy").rgba
    flat = r.render(shading="flat", backend="numpy").rgba
    bg = (0.05, 0.05, 0.08)
    ref = compare.flip_map(phong, flat, "Linear Rec.709", bg, backend="numpy")
    got = compare.flip_map(phong, flat, "Linear Rec.709", bg, backend="numba")
    assert ref.max() > 0.05  # flat and Phong differ visibly
    _assert_close(got, ref, "renders")


def test_cache_is_keyed_by_the_pixels():
    a, b = (np.asarray(x, dtype=np.float64) for x in _cases()["noise"])
    rgba = lambda x: np.concatenate([x, np.ones(x.shape[:2] + (1,))], axis=-1)  # noqa: E731
    first = compare.flip_map(rgba(a), rgba(b), backend="numba")
    again = compare.flip_map(rgba(a), rgba(b), backend="numba")  # both halves from the cache
    assert np.array_equal(first, again)
    b2 = b.copy()
    b2[20, 40] = 1.0 - b2[20, 40]  # one pixel differs: another image, not the cached one
    other = compare.flip_map(rgba(a), rgba(b2), backend="numba")
    _assert_close(other, compare.flip_map(rgba(a), rgba(b2), backend="numpy"), "one pixel changed")
    assert not np.array_equal(other, first)
    swapped = compare.flip_map(rgba(b), rgba(a), backend="numba")  # the reference is the first image
    _assert_close(swapped, compare.flip_map(rgba(b), rgba(a), backend="numpy"), "swapped")


def test_compare_statistics_equal_with_either_backend():
    a, b = (np.asarray(x, dtype=np.float64) for x in _cases()["edge"])
    rgba = lambda x: np.concatenate([x, np.ones(x.shape[:2] + (1,))], axis=-1)  # noqa: E731
    ref = compare.compare(rgba(a), rgba(b), metrics=("flip",), backend="numpy").flip
    got = compare.compare(rgba(a), rgba(b), metrics=("flip",), backend="numba").flip
    for k in ref:
        assert abs(ref[k] - got[k]) <= TOL, (k, ref[k], got[k])


def test_unknown_backend_is_refused():
    img = np.zeros((4, 4, 4))
    with pytest.raises(ValueError, match="backend 'cuda'"):
        compare.flip_map(img, img, backend="cuda")
