"""Hard cases of the illumination equation: extreme exponents, bad normals, lights on the
surface, degenerate attenuation, spot limits, grazing light and grazing view.

Each test states its property. The reference is the equation evaluated in float64 by
phong_tools.oracles.reference.equation (independent of phong_core.lighting) at the exact ray-plane
hits of a camera looking straight down at the plane z = 0, or a closed form (the scenes:
phong_tools.oracles.stability_lighting). float64 renders must
match to 1e-6 relative; float32 renders within the bound stated in each test (the measured
values are in docs/robustness.md, produced by scripts/robustness.py). Every render of every
case is checked for NaN and Inf in all three shading modes.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from phong_core import render
from phong_core.scene import Light, Material
from phong_tools.oracles.reference import barycentric_2d, equation, equation_bounds
from phong_tools.oracles.simple_scenes import down_camera, quad, scene
from phong_tools.oracles.stability import EPS32, MODES, PRECISIONS, assert_within_bounds, render_checked
from phong_tools.oracles.stability_lighting import (EYE, H_CAM, LIGHT, MAT, RES, UP, grazing_view_case, hits, plane_scene,
                                            spot)

from tests.support.helpers import assert_image_close

# numpy floating-point warnings anywhere (overflow, invalid) fail these tests
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def render_phong(sc, precision, **kw):
    return render_checked(sc, precision=precision, plan="full", shading="phong", **kw)


def check_all_modes_finite(sc, lo_hi=None, **kw):
    """Every mode and precision: finite, covered everywhere, inside the equation's bounds
    (``lo_hi``: (lo, hi), or a dict precision -> (lo, hi))."""
    for mode in MODES:
        for prec in PRECISIONS:
            img = render_checked(sc, f"{mode}/{prec}", shading=mode, precision=prec, **kw)
            assert (img[..., 3] == 1).all()
            if lo_hi is not None:
                b = lo_hi[prec] if isinstance(lo_hi, dict) else lo_hi
                assert_within_bounds(img, *b, name=f"{mode}/{prec}")


# ----------------------------------------------------------------------------- shininess
@pytest.mark.parametrize("n", [0.0, 0.5, 2.5, 1e4, 1e6])
@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_shininess_extremes(n, specular):
    """n = 0 gives 0^0 = 1 where N.L > 0; fractional n; n = 1e4 and 1e6 underflow to 0 away
    from the highlight without NaN. The light is straight above the image centre, so the
    mirror direction hits the centre pixel: there (R.V)^n = 1 exactly for every n.
    float32: (R.V)^n has relative error about n * (error of R.V), bounded here by
    n * 16 * 2^-24 * Ks * Is (0.95 at n = 1e6: float32 cannot resolve a 1e6 exponent)."""
    light = Light(type="point", position=(0.0, 0.0, 1.0), diffuse=(0.8, 0.8, 0.8), specular=(1.0, 1.0, 1.0))
    mat = replace(MAT, shininess=n)
    sc = plane_scene([light], mat, specular=specular)
    P = hits()
    ref = equation(P, UP, EYE, mat, [light], (0.2, 0.2, 0.2), specular)
    check_all_modes_finite(sc, equation_bounds([mat], [light], (0.2, 0.2, 0.2)), specular=specular)
    img64 = render_phong(sc, "float64", specular=specular)
    assert_image_close(f"shininess-{n}-{specular}-f64", img64, ref, img64[..., 3] == 1, atol=1e-7, rtol=1e-6)
    c = RES // 2
    spec_peak = ref[c, c] - equation(P[c, c], UP, EYE, replace(mat, specular=(0, 0, 0)), [light], (0.2,) * 3)
    np.testing.assert_allclose(spec_peak, 0.5, rtol=1e-12)  # Ks * Is * (R.V)^n with R.V = 1 at the centre
    img32 = render_phong(sc, "float32", specular=specular)
    err32 = float(np.abs(img32[..., :3] - ref).max())
    bound = 2e-6 + min(1.0, n * 16 * EPS32) * 0.5
    assert err32 <= bound, f"float32 error {err32:.3g} > {bound:.3g} for n = {n}"


def test_negative_r_dot_v_with_fractional_exponent():
    """Where N.L > 0 but R.V < 0, clamp(R.V, 0, 1)^2.5 = 0: no NaN from a negative base."""
    light = Light(type="directional", direction=(-1.0, 0.0, -0.1), diffuse=(0, 0, 0), specular=(1, 1, 1))
    mat = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0.7, 0.7, 0.7), shininess=2.5)
    sc = plane_scene([light], mat, ambient=(0, 0, 0))
    P = hits()
    L = -np.array(light.direction) / np.linalg.norm(light.direction)
    V = (np.array(EYE) - P) / np.linalg.norm(np.array(EYE) - P, axis=-1, keepdims=True)
    rv = np.sum((2 * L[2] * UP - L) * V, axis=-1)  # R = 2 (N.L) N - L
    assert L[2] > 0 and (rv < -0.05).sum() > 50 and (rv > 0.05).sum() > 50  # both signs in view
    ref = equation(P, UP, EYE, mat, [light], (0, 0, 0))
    for prec in PRECISIONS:
        img = render_phong(sc, prec)
        assert (img[..., :3][rv < 0] == 0.0).all(), "specular must be exactly 0 where R.V < 0"
        assert_image_close(f"negative-rv-{prec}", img, ref, rv > 0, atol=1e-6, rtol=1e-5)


# ----------------------------------------------------------------------------- normals
def _tilted_normals(rng, count):
    """Random unit normals in the upper hemisphere, away from the +Z geometric normal."""
    v = rng.normal(size=(count, 3))
    v[:, 2] = np.abs(v[:, 2]) + 0.3
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _reference_two_triangles(m, P, mat, lights, ambient, mode):
    """Flat, Gouraud or Phong on the two triangles of ``m`` (both in z = 0, seen from above):
    the plane is parallel to the image, so perspective-correct barycentrics are the 2D ones."""
    out = np.zeros(P.shape)
    face = np.zeros(P.shape[:-1], dtype=int) - 1
    V = m.positions
    for f, (i, j, k) in enumerate(m.triangles):
        b = barycentric_2d(P, V[i], V[j], V[k])
        inside = (b >= 0).all(-1)
        n = m.corner_normals[f]
        n = np.where(np.linalg.norm(n, axis=-1, keepdims=True) > 0, n, UP)  # zero corner: geometric normal
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        if mode == "phong":
            N = b @ n
            with np.errstate(invalid="ignore"):  # a zero blend (normals that cancel) is masked out
                N /= np.linalg.norm(N, axis=-1, keepdims=True)
            c = equation(P, N, EYE, mat, lights, ambient)
        elif mode == "gouraud":
            c = b @ equation(V[[i, j, k]], n, EYE, mat, lights, ambient)
        else:
            c = equation(V[[i, j, k]].mean(0), UP, EYE, mat, lights, ambient) + np.zeros(P.shape)
        out = np.where(inside[..., None], c, out)
        face = np.where(inside, f, face)
    b0 = barycentric_2d(P, *V[m.triangles[0]])
    edge = np.abs(b0).min(-1) < 1e-9  # on the shared diagonal: either triangle may win
    return out, ~edge


@pytest.mark.parametrize("mode", MODES)
def test_zero_corner_normals_fall_back_to_the_geometric_normal(mode):
    """A zero-length corner normal is replaced by the face's geometric normal (geometry.py);
    the other corners keep their (tilted) normals."""
    rng = np.random.default_rng(1)
    q = quad(half=3.0)
    N = _tilted_normals(rng, 6).reshape(2, 3, 3)
    N[0, 1] = 0.0
    N[1, :] = 0.0  # a whole face without normals
    m = replace(q, corner_normals=N)
    sc = scene([m], [MAT], [LIGHT], down_camera(H_CAM), RES, RES, ambient=(0.2, 0.2, 0.2))
    ref, ok = _reference_two_triangles(m, hits(), MAT, [LIGHT], (0.2, 0.2, 0.2), mode)
    for prec, tol in (("float64", 1e-7), ("float32", 2e-5)):
        img = render_checked(sc, precision=prec, plan="full", shading=mode)
        assert_image_close(f"zero-normals-{mode}-{prec}", img, ref, ok, atol=tol, rtol=1e-6)


@pytest.mark.parametrize("mode", MODES)
def test_unnormalized_normals_are_scale_invariant(mode):
    """Corner normals scaled by 1e-200 .. 1e200 (still finite, unnormalized) render exactly
    like the unit normals: only their direction counts."""
    rng = np.random.default_rng(2)
    q = quad(half=3.0)
    unit = _tilted_normals(rng, 6).reshape(2, 3, 3)
    scales = np.array([[1e-200, 1e-20, 3.7], [1e20, 1e200, 1e-150]])[..., None]
    sc_unit = scene([replace(q, corner_normals=unit)], [MAT], [LIGHT], down_camera(H_CAM), RES, RES)
    sc_scaled = scene([replace(q, corner_normals=unit * scales)], [MAT], [LIGHT], down_camera(H_CAM), RES, RES)
    for prec in PRECISIONS:
        a = render_checked(sc_unit, precision=prec, plan="full", shading=mode)
        b = render_checked(sc_scaled, precision=prec, plan="full", shading=mode)
        np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-7, err_msg=f"{mode}/{prec}")


@pytest.mark.parametrize("delta", [1e-3, 1e-6, 0.0])
def test_interpolated_normals_that_nearly_cancel(delta):
    """Left corners have normal (-1, 0, delta), right corners (1, 0, delta): the Phong-
    interpolated normal shrinks to length ~delta along the middle column and turns through
    90 degrees across it. Property: finite and within the equation's bounds everywhere, in every
    mode and precision; float64 equal to the reference wherever the interpolated normal is
    longer than 1e-3 (where its direction is well defined). For delta = 0 the middle column
    has a zero normal: the geometric normal is used there."""
    q = quad(half=3.0)
    left = np.array([-1.0, 0.0, delta])
    right = np.array([1.0, 0.0, delta])
    corner = {0: left, 1: right, 2: right, 3: left}  # quad vertices: (-,-), (+,-), (+,+), (-,+)
    N = np.array([[corner[int(v)] for v in tri] for tri in q.triangles])
    m = replace(q, corner_normals=N)
    sc = scene([m], [MAT], [LIGHT], down_camera(H_CAM), RES, RES, ambient=(0.2, 0.2, 0.2))
    check_all_modes_finite(sc, equation_bounds([MAT], [LIGHT], (0.2, 0.2, 0.2)), plan="full")
    P = hits()
    ref, ok = _reference_two_triangles(m, P, MAT, [LIGHT], (0.2, 0.2, 0.2), "phong")
    blend_len = np.hypot(P[..., 0] / 3.0, delta / np.linalg.norm(left))  # |b . n| on the quad, exactly
    ok &= blend_len > 1e-3
    assert (~ok).sum() < 2 * RES  # excluded: the middle column and the shared diagonal at most
    img = render_phong(sc, "float64")
    assert_image_close(f"cancel-normals-{delta}", img, ref, ok, atol=1e-7, rtol=1e-6)


# ----------------------------------------------------------------------------- point lights
ATTENUATIONS = {"kc": (1.0, 0.0, 0.0), "kl": (0.0, 1.0, 0.0), "kq": (0.0, 0.0, 1.0), "none": (0.0, 0.0, 0.0)}


@pytest.mark.parametrize("height", [0.0, 1e-12, 1e-6, 1e-3])
@pytest.mark.parametrize("att", sorted(ATTENUATIONS))
def test_point_light_on_or_near_the_surface(height, att):
    """A point light at height h above the plane, over the centre pixel (d -> 0), with
    kc = 1, kl only, kq only, or kc = kl = kq = 0 (att = 1/max(0, 1e-20): the documented floor).
    Property: finite and within the bounds the equation implies with d >= h everywhere (float32
    resolves camera-relative positions to 2^-24 |p| only, so its bound takes d >= h - 8 * 2^-24 * 5);
    float64 equal to the reference wherever the light is at least 1e-3 away from the surface
    point (the centre pixel's value with h = 0 depends on rounding of a zero-length light
    vector: the light is at the point, where the equation is undefined). The default
    precision ('auto') must pick float64 for a light this close to the surface."""
    kc, kl, kq = ATTENUATIONS[att]
    light = Light(type="point", position=(0.0, 0.0, height), ambient=(0.05, 0.05, 0.05),
                  constant_attenuation=kc, linear_attenuation=kl, quadratic_attenuation=kq)
    sc = plane_scene([light])
    lo, hi = equation_bounds([MAT], [light], (0.2, 0.2, 0.2), dmin=height)
    bounds32 = equation_bounds([MAT], [light], (0.2, 0.2, 0.2), dmin=max(0.0, height - 8 * EPS32 * H_CAM))
    check_all_modes_finite(sc, {"float64": (lo, hi), "float32": bounds32}, plan="full")
    auto = render(sc)
    assert auto.stats["precision"] == "float64", auto.plan.precision_reason
    assert_within_bounds(auto.rgba, lo, hi, name="auto")
    P = hits()
    d = np.linalg.norm(P - light.position, axis=-1)
    ref = equation(P, UP, EYE, MAT, [light], (0.2, 0.2, 0.2))
    img = render_phong(sc, "float64")
    ok = d >= 1e-3
    if att == "none":
        # den = 0 everywhere: att = 1e20 and N.L = h / d; h = 0 gives (1e20 x rounding) on
        # the plane, so compare only with the light above it
        ok &= height > 0
        assert_image_close(f"light-{height}-{att}", img, ref, ok, atol=0, rtol=1e-6)
    else:
        assert_image_close(f"light-{height}-{att}", img, ref, ok, atol=1e-7 * hi.max(), rtol=1e-6)
    if height >= 1e-6 and att == "kc":  # the light just above the centre: full diffuse there
        c = RES // 2
        np.testing.assert_allclose(img[c, c, :3], ref[c, c], rtol=1e-6)


def test_directional_light_with_a_zero_vector_points_down():
    """Light(direction=(0, 0, 0)) from the API takes the documented fallback 'straight down'
    (the scene loader refuses it: tests/security/test_bad_input_scenefile.py)."""
    zero = Light(type="directional", direction=(0.0, 0.0, 0.0), diffuse=(0.7, 0.7, 0.7))
    down = replace(zero, direction=(0.0, 0.0, -1.0))
    for prec in PRECISIONS:
        a = render_phong(plane_scene([zero]), prec)
        b = render_phong(plane_scene([down]), prec)
        np.testing.assert_array_equal(a, b)
    ref = equation(hits(), UP, EYE, MAT, [down], (0.2, 0.2, 0.2))
    assert_image_close("zero-direction", a, ref, a[..., 3] == 1, atol=1e-7, rtol=1e-6)


# ----------------------------------------------------------------------------- spots
@pytest.mark.parametrize("exponent", [0.0, 128.0, 1e6])
def test_spot_cutoff_zero_lights_the_axis_only(exponent):
    """Cut-off 0: the cone is the axis. Every pixel off the axis gets no light from the spot
    (not even its ambient term, which the spot factor scales); the on-axis centre pixel is
    either lit fully (spot factor 1^e = 1) or not, as float rounding of cos = 1 decides."""
    light = spot(0.0, exponent)
    sc = plane_scene([light])
    check_all_modes_finite(sc, equation_bounds([MAT], [light], (0.2, 0.2, 0.2), dmin=1.0), plan="full")
    P = hits()
    dark = equation(P, UP, EYE, MAT, [], (0.2, 0.2, 0.2))
    lit = equation(P, UP, EYE, MAT, [replace(light, spot_cutoff=180.0)], (0.2, 0.2, 0.2))
    c = RES // 2
    for prec in PRECISIONS:
        img = render_phong(sc, prec)
        off_axis = np.ones((RES, RES), dtype=bool)
        off_axis[c, c] = False
        np.testing.assert_allclose(img[..., :3][off_axis], dark[off_axis], rtol=1e-6)
        centre = img[c, c, :3]
        assert np.allclose(centre, dark[c, c], rtol=1e-6) or np.allclose(centre, lit[c, c], rtol=1e-5), centre


@pytest.mark.parametrize("exponent", [0.0, 129.0, 1e4])
def test_spot_cutoff_ninety_is_a_half_space(exponent):
    """Cut-off 90 with the spot lying on the plane pointing +X: lit for x > 0, dark for x < 0
    (pixels whose cone cosine is within 1e-9 of 0 are ambiguous and skipped)."""
    light = spot(90.0, exponent, position=(0.0, 0.0, 0.5), direction=(1.0, 0.0, 0.0))
    sc = plane_scene([light])
    check_all_modes_finite(sc, equation_bounds([MAT], [light], (0.2, 0.2, 0.2), dmin=0.5), plan="full")
    P = hits()
    ref = equation(P, UP, EYE, MAT, [light], (0.2, 0.2, 0.2))
    cosang = (P[..., 0] - 0.0) / np.linalg.norm(P - light.position, axis=-1)
    ok = np.abs(cosang) > 1e-9
    assert (cosang > 0.1).any() and (cosang < -0.1).any()
    img = render_phong(sc, "float64")
    assert_image_close(f"spot90-{exponent}-f64", img, ref, ok, atol=1e-7, rtol=1e-6)
    img32 = render_phong(sc, "float32")
    # c^e in float32: relative error about e * (error of c); the cone test itself is exact here
    bound = 1e-5 + min(1.0, exponent * 8 * EPS32)
    assert np.abs(img32[..., :3] - ref)[ok].max() <= bound


@pytest.mark.parametrize("exponent", [0.0, 200.0, 1e6])
@pytest.mark.parametrize("prec", PRECISIONS)
def test_spot_cutoff_180_is_a_point_light(exponent, prec):
    """Cut-off 180: the spot factor is 1 whatever the exponent: identical to a point light."""
    s = spot(180.0, exponent)
    p = Light(type="point", position=s.position, ambient=s.ambient, diffuse=s.diffuse, specular=s.specular)
    for mode in MODES:
        a = render_checked(plane_scene([s]), precision=prec, shading=mode)
        b = render_checked(plane_scene([p]), precision=prec, shading=mode)
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("exponent", [0.0, 128.0, 500.0, 1e6])
def test_spot_exponent_zero_and_beyond_128(exponent):
    """Exponent 0: a hard-edged cone of uniform light; above OpenGL's 128 the falloff keeps
    following c^e and underflows to exactly 0 off the axis, never NaN."""
    light = spot(40.0, exponent, position=(0.2, -0.1, 1.5))
    sc = plane_scene([light])
    check_all_modes_finite(sc, equation_bounds([MAT], [light], (0.2, 0.2, 0.2), dmin=1.5), plan="full")
    P = hits()
    ref = equation(P, UP, EYE, MAT, [light], (0.2, 0.2, 0.2))
    L = (P - light.position) / np.linalg.norm(P - light.position, axis=-1, keepdims=True)
    ok = np.abs(L @ np.array([0.0, 0.0, -1.0]) - np.cos(np.radians(40.0))) > 1e-9
    img = render_phong(sc, "float64")
    assert_image_close(f"spot-exp-{exponent}", img, ref, ok, atol=1e-7, rtol=1e-6)
    if exponent == 0.0:
        lit = equation(P, UP, EYE, MAT, [replace(light, spot_cutoff=180.0)], (0.2,) * 3)
        inside = (L @ np.array([0.0, 0.0, -1.0])) > np.cos(np.radians(40.0)) + 1e-9
        np.testing.assert_allclose(img[..., :3][inside], lit[inside], rtol=1e-6)


# ----------------------------------------------------------------------------- grazing
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("prec", PRECISIONS)
def test_grazing_incidence(sign, prec):
    """A directional light with N.L = +-1e-7 on a plane with exact normals: diffuse is
    Kd Id 1e-7 or exactly 0; with n = 0 the specular is the step 0^0 = 1 where N.L > 0 and
    0 otherwise (the equation's own discontinuity, resolved at the right side of 0)."""
    nl = sign * 1e-7
    to_light = np.array([np.sqrt(1.0 - nl * nl), 0.0, nl])
    light = Light(type="directional", direction=tuple(-to_light), diffuse=(1, 1, 1), specular=(1, 1, 1))
    dif = Material(ambient=(0, 0, 0), diffuse=(0.8, 0.8, 0.8), specular=(0, 0, 0))
    spec = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0.6, 0.6, 0.6), shininess=0.0)
    for mode in MODES:
        a = render_checked(plane_scene([light], dif, ambient=(0, 0, 0)), precision=prec, shading=mode)[..., :3]
        b = render_checked(plane_scene([light], spec, ambient=(0, 0, 0)), precision=prec, shading=mode)[..., :3]
        if sign > 0:
            np.testing.assert_allclose(a, 0.8e-7, rtol=1e-6)
            np.testing.assert_allclose(b, 0.6, rtol=1e-6)
        else:
            assert (a == 0).all() and (b == 0).all()


@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_grazing_view(specular):
    """The camera 0.02 above a large plane, looking along it with a 500 mm lens pitched so
    that a pixel row sits 1e-4 rad below the horizon: rays meet the plane at N.V down to 1e-4.
    Reference: exact ray-plane hits and the float64 equation.
    float32: the hit point along a grazing ray is ill-conditioned (relative error ~ 2^-24 / N.V),
    and the colour depends on it only through L and V, so the bound is 1e-4 absolute."""
    sc, ref, hit, nv = grazing_view_case(specular)
    assert 0.9e-4 < nv[hit].min() < 1.1e-4
    for prec, atol in (("float64", 1e-7), ("float32", 1e-4)):
        img = render_checked(sc, precision=prec, plan="full")
        cov = img[..., 3] == 1
        assert (cov != hit).sum() <= 2
        assert_image_close(f"grazing-view-{specular}-{prec}", img, ref, cov & hit, atol=atol, rtol=1e-6)
