"""phong_core.fit and phong_core.ciede2000 without Blender.

Synthetic probe samples (a sphere seen along +Z by an orthographic camera, lit by suns from
several directions) are made here from the course's equation written out independently; the
fit must recover the Kd, Ks, n and Ke they were made from. The 2-unknown NNLS is checked
against scipy's NNLS, the numpy CIEDE2000 against colour-science and Sharma et al.'s table.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from phong_core import ciede2000, fit

V = np.array([0.0, 0.0, 1.0])


def sphere_normals(n_side=96):
    """Unit normals of the visible hemisphere, one per pixel of an n_side^2 image."""
    u = (np.arange(n_side) + 0.5) / n_side * 2.0 - 1.0
    x, y = np.meshgrid(u, -u)
    rho2 = x * x + y * y
    keep = rho2 < 0.98
    z = np.sqrt(1.0 - rho2[keep])
    return np.stack([x[keep], y[keep], z], axis=-1)


def sun(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


SUNS = (sun(20, 40), sun(45, 160), sun(65, 280), sun(80, 100))


def synthetic(kd, ks, n, model, ke=(0.0, 0.0, 0.0), irradiance=(0.8, 0.75, 0.7), suns=SUNS):
    """Samples and their radiance by the course's equation (slides 3.1-3.2), written out here."""
    N = sphere_normals()
    parts = []
    for k, L in enumerate(suns):
        ndl = N @ L
        R = 2.0 * ndl[:, None] * N - L
        rdv = R @ V
        H = (L + V) / np.linalg.norm(L + V)
        ndh = N @ H
        base = rdv if model == "phong" else ndh
        spec = np.where(ndl > 0, np.maximum(base, 0.0) ** n, 0.0)
        E = np.broadcast_to(np.asarray(irradiance, float), (len(N), 3))
        obs = (np.asarray(ke) + E * np.asarray(kd) * np.maximum(ndl, 0)[:, None]
               + E * np.asarray(ks) * spec[:, None])
        parts.append(fit.Samples(ndl, rdv, ndh, E, obs, n_dot_v=N @ V, light=np.full(len(N), k)))
    return fit.Samples.concatenate(parts)


@pytest.mark.parametrize("model", ["phong", "blinn"])
@pytest.mark.parametrize("kd,ks,n", [
    ((0.8, 0.3, 0.1), (0.5, 0.5, 0.5), 20.0),
    ((0.1, 0.2, 0.6), (1.5, 1.2, 0.9), 250.0),
    ((0.5, 0.5, 0.5), (0.05, 0.05, 0.05), 3.0),
    ((0.0, 0.0, 0.0), (0.9, 0.6, 0.2), 60.0),  # a metal: no diffuse
])
def test_recovers_known_parameters(model, kd, ks, n):
    s = synthetic(kd, ks, n, model)
    got = fit.fit_phong(s, model)
    assert got.shininess == pytest.approx(n, rel=2e-3)
    np.testing.assert_allclose(got.diffuse, kd, atol=2e-4)
    np.testing.assert_allclose(got.specular, ks, rtol=3e-3, atol=2e-4)
    assert got.emission == (0.0, 0.0, 0.0)
    assert got.specular_model == model


def test_emission_is_the_unlit_radiance():
    s = synthetic((0.4, 0.4, 0.4), (0.3, 0.3, 0.3), 40.0, "phong", ke=(0.02, 0.0, 0.05))
    got = fit.fit_phong(s)
    np.testing.assert_allclose(got.emission, (0.02, 0.0, 0.05), atol=1e-12)
    np.testing.assert_allclose(got.diffuse, (0.4, 0.4, 0.4), atol=2e-4)
    assert got.shininess == pytest.approx(40.0, rel=2e-3)
    given = fit.fit_phong(s, emission=(0.02, 0.0, 0.05))
    assert given.shininess == pytest.approx(40.0, rel=2e-3)


def test_lambert_fits_no_specular():
    s = synthetic((0.8, 0.5, 0.2), (0.0, 0.0, 0.0), 1.0, "phong")
    got = fit.fit_phong(s)
    np.testing.assert_allclose(got.diffuse, (0.8, 0.5, 0.2), atol=1e-9)
    np.testing.assert_allclose(got.specular, 0.0, atol=1e-9)


def test_coloured_light_and_specular_irradiance():
    """Kd and Ks in the core's units: the light's colour and Is != Id stay in the samples."""
    base = synthetic((0.5, 0.4, 0.3), (0.7, 0.7, 0.7), 30.0, "blinn", irradiance=(1.0, 0.5, 0.25))
    Es = base.irradiance * np.array([0.5, 0.5, 0.5])
    spec_part = base.observed - base.irradiance * np.array([0.5, 0.4, 0.3]) * np.maximum(base.n_dot_l, 0)[:, None]
    obs = base.observed - spec_part + spec_part * 0.5  # the specular light at half strength
    s = fit.Samples(base.n_dot_l, base.r_dot_v, base.n_dot_h, base.irradiance, obs, specular_irradiance=Es)
    got = fit.fit_phong(s, "blinn")
    np.testing.assert_allclose(got.diffuse, (0.5, 0.4, 0.3), atol=2e-4)
    np.testing.assert_allclose(got.specular, (0.7, 0.7, 0.7), rtol=3e-3)


def test_predict_and_error_of_the_exact_fit():
    s = synthetic((0.6, 0.2, 0.2), (0.4, 0.4, 0.4), 15.0, "phong")
    exact = fit.predict(s, (0.6, 0.2, 0.2), (0.4, 0.4, 0.4), 15.0, "phong")
    np.testing.assert_allclose(exact, s.observed, atol=1e-12)
    st = fit.error_stats(s, exact)
    assert st["max"] < 1e-6 and st["samples"] == int((s.n_dot_l > 0).sum())
    worse = fit.error_stats(s, fit.predict(s, (0.6, 0.2, 0.2), (0.4, 0.4, 0.4), 30.0, "phong"))
    assert worse["max"] > 1.0 and worse["mean"] <= worse["p95"] <= worse["max"]


def test_perceptual_weights_keep_the_dark_side():
    """A lobe Phong cannot follow exactly (a Gaussian in angle plus a long tail): the
    perceptual fit has a smaller p95 ΔE than plain least squares, which spends its freedom
    on the bright peak."""
    N = sphere_normals()
    parts = []
    for L in SUNS:
        ndl = N @ L
        H = (L + V) / np.linalg.norm(L + V)
        ndh = np.clip(N @ H, -1, 1)
        ang = np.arccos(ndh)
        lobe = 8.0 * np.exp(-(ang / 0.12) ** 2) + 0.3 / (1.0 + (ang / 0.25) ** 2)
        obs = np.repeat(0.8 * (0.6 * np.maximum(ndl, 0) + np.where(ndl > 0, lobe, 0))[:, None], 3, axis=1)
        R = 2.0 * ndl[:, None] * N - L
        parts.append(fit.Samples(ndl, R @ V, ndh, np.full((len(N), 3), 0.8), obs))
    s = fit.Samples.concatenate(parts)
    got = fit.fit_phong(s, "blinn")
    perceptual = fit.error_stats(s, fit.predict(s, got.diffuse, got.specular, got.shininess, "blinn"))
    kd, ks, _ = fit.fit_diffuse_specular(s, "blinn", got.shininess, weights="linear")
    linear = fit.error_stats(s, fit.predict(s, kd, ks, got.shininess, "blinn"))
    assert perceptual["p95"] < linear["p95"], (perceptual, linear)


def test_nnls2_matches_scipy():
    from scipy.optimize import nnls

    rng = np.random.default_rng(7)
    for _ in range(300):
        m = rng.integers(3, 12)
        A = rng.normal(size=(m, 2)) * rng.uniform(0.01, 10, size=2)
        if rng.random() < 0.2:
            A[:, 1] = A[:, 0] * rng.uniform(-2, 2)  # collinear columns
        y = rng.normal(size=m)
        want, _ = nnls(A, y)
        a, b = A[:, 0], A[:, 1]
        xa, xb, res = fit.nnls2(a @ a, a @ b, b @ b, a @ y, b @ y, y @ y)
        got = np.array([xa, xb])
        assert np.linalg.norm(A @ got - y) <= np.linalg.norm(A @ want - y) + 1e-9
        assert res == pytest.approx(np.linalg.norm(A @ got - y) ** 2, abs=1e-9)
        assert (got >= 0).all()


@pytest.mark.parametrize("make,message", [
    (lambda s: s.subset(s.n_dot_l <= 0), "lit"),
    (lambda s: fit.Samples(np.full(50, 0.5), np.full(50, 0.3), np.full(50, 0.9), np.ones((50, 3)),
                           np.ones((50, 3))), "same N.L"),
    (lambda s: fit.Samples(s.n_dot_l, s.r_dot_v, s.n_dot_h, s.irradiance, np.where(s.observed > 0.5, np.nan, 0)),
     "non-finite"),
    (lambda s: fit.Samples(s.n_dot_l, s.r_dot_v[:10], s.n_dot_h, s.irradiance, s.observed), "r_dot_v has 10"),
    (lambda s: fit.Samples(s.n_dot_l, s.r_dot_v, s.n_dot_h, -s.irradiance, s.observed), "negative"),
    (lambda s: fit.Samples(s.n_dot_l, s.r_dot_v, s.n_dot_h, s.irradiance[:, :2], s.observed), "(N, 3)"),
])
def test_degenerate_inputs_are_clear_errors(make, message):
    s = synthetic((0.5, 0.5, 0.5), (0.5, 0.5, 0.5), 10.0, "phong")
    with pytest.raises(fit.FitError, match=message.replace("(", r"\(").replace(")", r"\)")):
        fit.fit_phong(make(s))


def test_bad_model_and_range():
    s = synthetic((0.5, 0.5, 0.5), (0.5, 0.5, 0.5), 10.0, "phong")
    with pytest.raises(fit.FitError, match="specular model"):
        fit.fit_phong(s, "cook-torrance")
    with pytest.raises(fit.FitError, match="n_range"):
        fit.fit_phong(s, n_range=(10.0, 1.0))


# ----------------------------------------------------------------------------- CIEDE2000
# Sharma, Wu, Dalal (2005), table 1: pairs 1, 7, 17, 25 and 34
SHARMA = [
    ((50.0000, 2.6772, -79.7751), (50.0000, 0.0000, -82.7485), 2.0425),
    ((50.0000, 0.0000, 0.0000), (50.0000, -1.0000, 2.0000), 2.3669),
    ((50.0000, 2.5000, 0.0000), (73.0000, 25.0000, -18.0000), 27.1492),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ((2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082),
]


def test_ciede2000_sharma_table():
    for lab1, lab2, want in SHARMA:
        assert float(ciede2000.delta_e2000(np.array(lab1), np.array(lab2))) == pytest.approx(want, abs=1e-4)
        assert float(ciede2000.delta_e2000(np.array(lab2), np.array(lab1))) == pytest.approx(want, abs=1e-4)


@pytest.mark.parametrize("space", ["Linear Rec.709", "Linear Rec.2020", "ACEScg"])
def test_ciede2000_matches_colour_science(space):
    from phong_core.compare import delta_e2000, lab_from_rgb

    rng = np.random.default_rng(3)
    a = rng.uniform(0, 1.5, size=(2000, 3)) ** 2
    b = np.clip(a * rng.uniform(0.8, 1.2, size=a.shape) + rng.normal(0, 0.01, size=a.shape), 0, None)
    a[:5] = 0.0  # black, and grey pairs (zero chroma)
    b[:3] = 0.0
    a[5:10] = a[5:10, :1]
    b[5:10] = b[5:10, :1] * 1.1
    np.testing.assert_allclose(ciede2000.lab_from_rgb(a, space), lab_from_rgb(a, space), atol=2e-6)
    np.testing.assert_allclose(ciede2000.delta_e2000_rgb(a, b, space), delta_e2000(a, b, space), atol=1e-5)


# ----------------------------------------------------------------------------- ranges and degenerate fits
def test_box2_matches_scipy_bounded_least_squares():
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(11)
    for _ in range(300):
        m = rng.integers(3, 12)
        A = rng.normal(size=(m, 2)) * rng.uniform(0.01, 10, size=2)
        if rng.random() < 0.2:
            A[:, 1] = A[:, 0] * rng.uniform(-2, 2)  # collinear columns
        y = rng.normal(size=m) * 3.0
        hi = rng.uniform(0.05, 2.0, size=2)
        want = lsq_linear(A, y, bounds=([0.0, 0.0], hi), method="bvls").x
        a, b = A[:, 0], A[:, 1]
        xa, xb, res = fit.box2(a @ a, a @ b, b @ b, a @ y, b @ y, y @ y, hi[0], hi[1])
        got = np.array([xa, xb])
        assert (got >= 0).all() and (got <= hi + 1e-12).all()
        assert np.linalg.norm(A @ got - y) <= np.linalg.norm(A @ want - y) + 1e-9
        assert res == pytest.approx(np.linalg.norm(A @ got - y) ** 2, abs=1e-9)


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_opengl_ranges_bound_a_bright_highlight(model):
    """A highlight brighter than white (a metal: Ks 6, n 300) fitted within OpenGL's ranges:
    Ks and Kd at most 1, n at most 128; the free fit recovers the values it was made from."""
    s = synthetic((0.05, 0.05, 0.05), (6.0, 5.0, 3.0), 300.0, model)
    bounded = fit.fit_phong(s, model, emission=0.0, **fit.RANGES["opengl"])
    assert max(bounded.specular) <= 1.0 and max(bounded.diffuse) <= 1.0 and bounded.shininess <= 128.0
    assert max(bounded.specular) == pytest.approx(1.0)  # the bound is active: the highlight wants more
    free = fit.fit_phong(s, model, emission=0.0, **fit.RANGES["free"])
    np.testing.assert_allclose(free.specular, (6.0, 5.0, 3.0), rtol=1e-3)
    assert free.shininess == pytest.approx(300.0, rel=1e-3)


def test_stray_unlit_light_does_not_replace_the_diffuse_term():
    """A Lambert surface (Kd 0.8) whose unlit side also shows a constant 0.3 (light that does not
    follow the probe's, as a node setup driven by other lights): Ke estimated from the unlit side
    takes that 0.3 and the diffuse term shrinks; with the material's own Ke (0) and Kd prior the
    fit keeps a diffuse term and ``degenerate`` says nothing."""
    s = synthetic((0.8, 0.8, 0.8), (0.0, 0.0, 0.0), 10.0, "phong")
    lit = s.n_dot_l > 0
    stray = np.where(lit, 0.0, 0.3)[:, None] + np.where(lit, 0.3 * (1.0 - s.n_dot_l), 0.0)[:, None]
    s = fit.Samples(s.n_dot_l, s.r_dot_v, s.n_dot_h, s.irradiance, s.observed + stray)
    default = {"diffuse": (0.8, 0.8, 0.8), "specular": (0.1, 0.1, 0.1), "emission": (0.0, 0.0, 0.0)}
    estimated = fit.fit_phong(s)
    assert min(estimated.emission) > 0.25  # the estimate from the unlit side absorbs the stray light
    assert fit.degenerate(estimated, default) is not None
    own = fit.fit_phong(s, emission=default["emission"], prior=default["diffuse"], **fit.RANGES["opengl"])
    assert own.emission == (0.0, 0.0, 0.0)
    assert min(own.diffuse) > 0.3 and fit.degenerate(own, default) is None


def test_prior_pulls_only_where_the_data_do_not_decide():
    """Exact data: the Kd prior moves Kd by about mu / (1 + mu) of the gap to the prior (what it
    would be if the diffuse term shared nothing with the specular; Ks and n take up some of the
    shift, measured up to 1.1 times that): at most 1.5 times, far from the prior."""
    kd = (0.6, 0.3, 0.15)
    s = synthetic(kd, (0.4, 0.4, 0.4), 30.0, "phong")
    far = (0.1, 0.9, 0.9)
    got = fit.fit_phong(s, emission=0.0, prior=far, **fit.RANGES["opengl"])
    mu = fit.PRIOR_WEIGHT
    gap = np.abs(np.asarray(far) - np.asarray(kd))
    assert (np.abs(np.asarray(got.diffuse) - np.asarray(kd)) <= 1.5 * mu / (1.0 + mu) * gap).all()


@pytest.mark.parametrize("fitted,default,bad", [
    ({"diffuse": (0.0, 0.0, 0.0), "emission": (0.0,) * 3}, {"diffuse": (0.8, 0.8, 0.8), "emission": (0.0,) * 3}, "Kd"),
    ({"diffuse": (0.05, 0.0, 0.0), "emission": (0.0,) * 3}, {"diffuse": (0.8, 0.1, 0.1), "emission": (0.0,) * 3}, "Kd"),
    ({"diffuse": (0.09, 0.0, 0.0), "emission": (0.0,) * 3}, {"diffuse": (0.8, 0.1, 0.1), "emission": (0.0,) * 3}, None),
    ({"diffuse": (0.0, 0.0, 0.0), "emission": (0.0,) * 3}, {"diffuse": (0.01, 0.01, 0.01), "emission": (0.0,) * 3}, None),
    ({"diffuse": (0.5, 0.5, 0.5), "emission": (0.3, 0.3, 0.3)}, {"diffuse": (0.5, 0.5, 0.5), "emission": (0.0,) * 3}, "Ke"),
    ({"diffuse": (0.5, 0.5, 0.5), "emission": (0.3, 0.3, 0.3)}, {"diffuse": (0.5, 0.5, 0.5), "emission": (0.3,) * 3}, None),
])
def test_degenerate_names_the_term(fitted, default, bad):
    reason = fit.degenerate(fitted, default)
    assert (reason is None) if bad is None else reason.startswith(bad)
