"""The shading plan: what it skips changes nothing; what it culls stays within its bound."""

from __future__ import annotations

import numpy as np

from phong_core import render
from phong_core.builders import many_lights_scene
from phong_core.compare import delta_e2000
from phong_core.plan import LINEAR_BOUND, explain, make_plan
from phong_core.scene import Light, Material
from phong_tools.oracles.simple_scenes import down_camera, quad, scene

MAT = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.6, 0.5, 0.4), specular=(0.4, 0.4, 0.4), shininess=16.0)


def sixteen_lights():
    """4 lights near a sphere, 12 far away behind heavy attenuation: the course's 'many lights'."""
    return many_lights_scene(96, 96)


def test_negligible_lights_are_culled_within_the_bound():
    sc = sixteen_lights()
    plan = make_plan(sc)
    culled = [l.name for l in plan.lights if l.culled]
    assert sorted(culled) == sorted(f"far{i}" for i in range(12))
    assert 0 < plan.culled_error < LINEAR_BOUND
    full = render(sc, plan="full", precision="float64").rgba
    minimal = render(sc, plan="minimal", precision="float64").rgba
    covered = full[..., 3] == 1
    err = np.abs(full[..., :3] - minimal[..., :3])[covered]
    assert err.max() <= plan.culled_error * (1 + 1e-6) + 1e-7
    de = delta_e2000(full[covered][:, :3], minimal[covered][:, :3])
    assert de.max() <= 0.5
    assert "culled" in explain(plan, sc)


def test_skipped_terms_change_nothing():
    """Ks = 0 (no specular), light ambient 0, directional light (no attenuation), spot 180."""
    mat = Material(ambient=(0.2, 0.1, 0.0), diffuse=(0.7, 0.6, 0.5), specular=(0, 0, 0), shininess=5.0)
    lights = [Light(type="directional", direction=(1, 1, -2), specular=(1, 1, 1)),
              Light(type="spot", position=(0.5, 0.5, 2.0), direction=(0, 0, -1), spot_cutoff=180.0,
                    spot_exponent=3.0, linear_attenuation=0.3)]
    sc = scene([quad(half=2.0)], [mat], lights, down_camera(5.0), 32, 32, ambient=(0.3, 0.3, 0.3))
    plan = make_plan(sc)
    assert not any(l.specular for l in plan.lights)
    assert not any(l.ambient for l in plan.lights)
    assert not plan.lights[0].attenuation and not plan.lights[1].spot and plan.lights[1].attenuation
    assert not plan.emission and plan.global_ambient
    for mode in ("flat", "gouraud", "phong"):
        sh = dict(shading=mode, precision="float64")
        np.testing.assert_allclose(render(sc, plan="minimal", **sh).rgba, render(sc, plan="full", **sh).rgba,
                                   rtol=1e-6, atol=1e-7)


def test_spot_pointing_away_is_culled():
    away = Light(type="spot", name="away", position=(0, 0, 2.0), direction=(0, 0, 1), spot_cutoff=20.0)
    sc = scene([quad(half=2.0)], [MAT], [away], down_camera(5.0), 16, 16)
    plan = make_plan(sc)
    assert plan.lights[0].culled and plan.lights[0].bound == 0.0 and "cone" in plan.lights[0].reason
    assert np.abs(render(sc, plan="full", precision="float32").rgba - render(sc).rgba).max() == 0.0


def test_precision_choice():
    # a light almost touching geometry that is far from the camera: float32 rounding matters
    sc = scene([quad(z=0.0, half=5000.0)], [MAT], [Light(type="point", position=(4000.0, 0.0, 0.01))],
               down_camera(10.0), 16, 16)
    assert make_plan(sc).precision == "float64"
    sc_dir = scene([quad(half=5000.0)], [MAT], [Light(type="directional", direction=(0, 0, -1))],
                   down_camera(10.0), 16, 16)
    assert make_plan(sc_dir).precision == "float32"


def test_full_plan_is_no_plan_and_float64():
    """--plan full is the baseline without a plan: every light and term, float64 under 'auto'."""
    sc = sixteen_lights()
    full = make_plan(sc, full=True)
    assert full.precision == "float64" and make_plan(sc).precision == "float32"
    assert all(l.active and l.ambient and l.diffuse and l.specular and l.attenuation for l in full.lights)
    res = render(sc, plan="full")
    assert res.stats["precision"] == "float64" and res.stats["lights_evaluated"] == 16
    assert "no precision choice" in explain(full, sc)


def test_integer_shininess_is_evaluated_by_repeated_squaring():
    from phong_core.lighting import int_power

    rng = np.random.default_rng(7)
    x = np.concatenate([[0.0, 1.0, 0.5, 1e-3], rng.random(2000)])
    for dtype in (np.float32, np.float64):
        xd = x.astype(dtype)
        for n in (0, 1, 2, 3, 5, 16, 20, 127, 1024):
            got = int_power(xd, n)
            assert got.dtype == dtype
            want = np.power(xd.astype(np.float64), float(n))  # float64 pow of the same inputs as the reference
            # squaring doubles the relative error each time: at most ~n/2 ulps (measured 234 at n = 1024)
            tol = (n / 2 + 2) * np.finfo(dtype).eps * want + np.finfo(dtype).tiny
            assert (np.abs(got - want) <= tol).all(), (dtype, n)
    assert int_power(np.zeros(3), 0).tolist() == [1.0, 1.0, 1.0]  # 0^0 = 1, as np.power


def test_plan_picks_the_integer_exponent_only_when_it_is_one_integer():
    assert make_plan(sixteen_lights()).integer_exponent == 16
    assert make_plan(sixteen_lights(), full=True).integer_exponent is None
    assert "repeated squaring" in explain(make_plan(sixteen_lights()), sixteen_lights())
    light = [Light(type="point", position=(0.5, 0.5, 2.0))]
    for shininess, want in ((5.5, None), (2000.0, None), (0.0, 0), (64.0, 64)):
        mat = Material(diffuse=(0.5, 0.5, 0.5), specular=(0.5, 0.5, 0.5), shininess=shininess)
        sc = scene([quad(half=2.0)], [mat], light, down_camera(5.0), 16, 16)
        assert make_plan(sc).integer_exponent == want, shininess
        np.testing.assert_allclose(render(sc, precision="float64").rgba,
                                   render(sc, plan="full", precision="float64").rgba, rtol=1e-12, atol=1e-15)
