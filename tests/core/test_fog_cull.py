"""Fog culling (plan.fog_cull, fogcull.py): the cull distance in closed form, the coverage of the
culled meshes equal to the rasterizer's bit for bit, the error bound held, nothing changed
without culling, the plan's explanation, the CLI flag, and face id -2 in the statistics."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from phong_core import fogcull, save_scene
from phong_core import raster as raster_mod
from phong_core.builders import camera_look_at, grid, uv_sphere
from phong_core.camera import CameraModel
from phong_core.compare import compare, delta_e2000, same_surface
from phong_core.plan import cull_distance, explain, make_plan
from phong_core.render import Renderer
from phong_core.scene import Fog, Light, Material, Render, Scene, Shading
from phong_core.visibility import visible_set

ROOT = Path(__file__).resolve().parents[2]
HALF_CODE = 0.5 / 255.0 / 12.92  # half an 8-bit sRGB code value, in linear (the sRGB curve's slope at 0)
FOG_COLOUR = (0.5, 0.55, 0.6)
FOGS = {"linear": dict(start=3.0, end=18.0), "exp": dict(density=0.35), "exp2": dict(density=0.2)}
FAST = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def f_of(fog: Fog, d: float) -> float:
    """The fog factor of glspec21 3.10, written out here (not fog.py's)."""
    if fog.mode == "linear":
        return min(1.0, max(0.0, (fog.end - d) / (fog.end - fog.start)))
    x = fog.density * d
    return math.exp(-x) if fog.mode == "exp" else math.exp(-x * x)


def foggy(seed=0, mode="exp2", distance="depth", ortho=False, shading="phong", backface=False, clamp=False,
          far=1000.0, w=64, h=48, n=12, fog=None) -> Scene:
    """Spheres (closed, smooth or flat) and tilted squares (open) scattered from 1.5 to 40 units
    ahead, a ground crossing the whole depth range, two lights and a fog."""
    rng = np.random.default_rng(seed)
    meshes = []
    for i in range(n):
        d = rng.uniform(1.5, 40.0)
        c = (rng.uniform(-0.5, 0.5) * d, d, rng.uniform(-0.3, 0.3) * d)
        r = rng.uniform(0.3, 2.0)
        if i % 3 == 2:
            a = rng.uniform(0.0, 3.0)
            meshes.append(grid((2 * r, 2 * r), (2, 2), c, material=i % 2, name=f"P{i}",
                               axes=((1.0, 0.0, 0.0), (0.0, math.cos(a), math.sin(a)))))
        else:
            meshes.append(uv_sphere(r, 12, 6, c, smooth=bool(i % 2), material=i % 2, name=f"S{i}"))
    meshes.append(grid((200.0, 200.0), (4, 4), (0.0, 50.0, -3.0), name="Ground"))
    mats = (Material(name="a", ambient=(0.1, 0.1, 0.1), diffuse=(0.7, 0.4, 0.2), specular=(0.5, 0.5, 0.5),
                     shininess=20.0),
            Material(name="b", ambient=(0.05, 0.1, 0.05), diffuse=(0.2, 0.6, 0.3), specular=(0.2, 0.2, 0.2),
                     shininess=8.0, emission=(0.05, 0.0, 0.0)))
    lights = (Light(type="point", name="L", position=(3.0, -2.0, 5.0)),
              Light(type="directional", name="Sun", direction=(-1.0, 1.0, -2.0), diffuse=(0.5, 0.5, 0.5)))
    fog = fog or Fog(mode=mode, color=FOG_COLOUR, distance=distance, **FOGS[mode])
    cam = camera_look_at((0.0, -1.0, 0.5), (0.0, 10.0, 0.0), clip_start=0.1, clip_end=far,
                         type="orthographic" if ortho else "perspective", ortho_scale=30.0)
    sh = replace(Shading(), mode=shading, backface_culling=backface, clamp_vertex_colors=clamp)
    return Scene(camera=cam, render=Render(w, h), meshes=tuple(meshes), materials=mats, lights=lights,
                 ambient=(0.2, 0.2, 0.2), fog=fog, shading=sh, background=(0.02, 0.03, 0.04))


# ---------------------------------------------------------------------------------- the cull distance
@pytest.mark.parametrize("mode", ["linear", "exp", "exp2"])
@pytest.mark.parametrize("scale", [0.01, 0.3, 1.0, 2.5, 40.0])
def test_cull_distance_is_where_f_times_scale_reaches_the_bound(mode, scale):
    fog = Fog(mode=mode, start=2.0, end=30.0, density=0.15)
    d = cull_distance(fog, scale, HALF_CODE)
    assert f_of(fog, d) * scale == pytest.approx(HALF_CODE, rel=1e-9)
    assert f_of(fog, d * (1 + 1e-6)) * scale < HALF_CODE < f_of(fog, d * (1 - 1e-6)) * scale


def test_cull_distance_edge_cases():
    assert cull_distance(Fog(mode="exp", density=0.5), HALF_CODE / 2, HALF_CODE) == 0.0  # any f will do
    assert cull_distance(Fog(mode="linear", start=5.0, end=5.0), 1.0, HALF_CODE) == 5.0  # the step
    assert math.isinf(cull_distance(Fog(mode="linear", start=9.0, end=5.0), 1.0, HALF_CODE))  # grows with z
    assert math.isinf(cull_distance(Fog(mode="exp2", density=0.0), 1.0, HALF_CODE))  # f = 1 everywhere


# ---------------------------------------------------------------------------------- coverage
def culled_coverage(sc: Scene, spp: int = 1, rows: int = 7):
    """(the culled meshes' coverage by fogcull in bands of ``rows``, the rasterizer's coverage of
    the same raster triangles, the number of them given to the rasterizer as loose)."""
    r = Renderer(sc)
    n = math.isqrt(spp)
    cam = CameraModel.from_scene(sc.camera, sc.render, sc.render.width * n, sc.render.height * n)
    plan = make_plan(sc)
    bf = sc.shading.backface_culling
    vis = visible_set(r.geometry, cam, bf, r.hidden_faces, outline=fogcull.outline_mask(r.geometry, plan, cam))
    _kept, fogged = fogcull.split(vis, r.geometry, sc, plan, cam, False)
    every = visible_set(r.geometry, cam, bf, r.hidden_faces)  # the unculled raster triangles
    culled = np.zeros(len(sc.meshes), dtype=bool)
    culled[list(plan.fog_culled)] = True
    mine = np.flatnonzero(culled[r.geometry.mesh_of_face[every.source_face[every.raster.index]]])
    want = raster_mod.rasterize(fogcull._subset(every.raster, mine), cam.width, cam.height, every.far_key) >= 0
    if fogged is None:
        return np.zeros_like(want), want, 0
    got = np.concatenate([fogged.coverage(a, min(a + rows, cam.height)) for a in range(0, cam.height, rows)])
    return got, want, 0 if fogged.loose is None else fogged.loose.count


@FAST
@given(seed=st.integers(0, 10_000), ortho=st.booleans(), backface=st.booleans(), spp=st.sampled_from([1, 4]),
       far=st.sampled_from([30.0, 1000.0]), rows=st.integers(1, 40))
def test_coverage_is_the_rasterizers_bit_for_bit(seed, ortho, backface, spp, far, rows):
    """A culled mesh may cover no sample at all (seed 493, perspective, far 30: the only culled
    mesh falls between the pixel centres), so an empty coverage is a case, not a vacuous test;
    the test below and test_coverage_of_clipped_and_far_crossing_triangles have coverage."""
    sc = foggy(seed, ortho=ortho, backface=backface, far=far, w=80, h=60)
    got, want, _ = culled_coverage(sc, spp, rows)
    np.testing.assert_array_equal(got, want)


def test_coverage_has_samples_where_meshes_are_culled():
    """The cases the property test draws from do cull meshes that cover samples."""
    covered = 0
    for seed in range(6):
        sc = foggy(seed, w=80, h=60)
        if make_plan(sc).fog_culled:
            got, want, _ = culled_coverage(sc)
            np.testing.assert_array_equal(got, want)
            covered += int(want.sum())
    assert covered > 100


@pytest.mark.parametrize("ortho", [False, True])
def test_coverage_of_clipped_and_far_crossing_triangles(ortho):
    """A fog that hides everything (linear, end < 0): the ground crosses the near plane (clipped)
    and, with a far plane at 30, every mesh reaching past it is covered by the rasterizer."""
    sc = foggy(3, ortho=ortho, far=30.0, w=80, h=60, fog=Fog(mode="linear", start=-10.0, end=-5.0, color=FOG_COLOUR))
    plan = make_plan(sc)
    assert len(plan.fog_culled) == len(plan.visible_meshes)
    got, want, loose = culled_coverage(sc)
    assert loose > 0 and want.sum() > 100
    np.testing.assert_array_equal(got, want)


# ---------------------------------------------------------------------------------- the error bound
@FAST
@given(seed=st.integers(0, 10_000), mode=st.sampled_from(["linear", "exp", "exp2"]),
       distance=st.sampled_from(["depth", "euclidean"]), ortho=st.booleans(),
       shading=st.sampled_from(["flat", "gouraud", "phong"]), backface=st.booleans(), spp=st.sampled_from([1, 4]),
       clamp=st.booleans())
def test_culled_render_is_within_the_bound(seed, mode, distance, ortho, shading, backface, spp, clamp):
    sc = foggy(seed, mode, distance, ortho, shading, backface, clamp)
    r = Renderer(sc)
    culled, full = r.render(spp=spp), r.render(spp=spp, fog_cull=False)
    fc = culled.plan.fog_cull
    assert full.plan.fog_cull is None and fc.bound == pytest.approx(HALF_CODE, rel=1e-9)
    err = np.abs(culled.rgba.astype(np.float64) - full.rgba).max()
    assert err <= fc.error + 2.0 ** -22, (err, fc.error)  # float32 output: an ulp near 1
    assert fc.error < HALF_CODE
    de = delta_e2000(culled.rgba[..., :3].reshape(-1, 3), full.rgba[..., :3].reshape(-1, 3))
    assert de.max() <= 0.05
    if spp == 1:  # every pixel not marked FOGGED is the unculled render's, bit for bit, face too
        keep = culled.face != fogcull.FOGGED
        np.testing.assert_array_equal(culled.rgba[keep], full.rgba[keep])
        np.testing.assert_array_equal(culled.face[keep], full.face[keep])
        assert (full.face[~keep] >= 0).all()  # a fogged pixel shows a surface in the unculled render


def test_a_mesh_is_culled_only_beyond_the_cull_distance():
    sc = foggy(5, "exp")
    plan = make_plan(sc)
    fc = plan.fog_cull
    assert fc.meshes and len(fc.meshes) < len(plan.visible_meshes)
    for m in fc.meshes:
        assert m.nearest >= fc.distance * (1 - 1e-5)
        assert m.error == pytest.approx(f_of(sc.fog, m.nearest) * fc.scale, rel=1e-4)


# ---------------------------------------------------------------------------------- nothing changes without it
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_without_fog_or_culling_nothing_changes(shading):
    no_fog = replace(foggy(1, shading=shading), fog=Fog())
    r = Renderer(no_fog)
    a, b = r.render(), r.render(fog_cull=False)
    assert a.plan.fog_cull is None and "fog culling" not in explain(a.plan, no_fog)
    np.testing.assert_array_equal(a.rgba, b.rgba)
    np.testing.assert_array_equal(a.face, b.face)
    sc = foggy(1, shading=shading)
    r = Renderer(sc)
    full, full_off = r.render(plan="full"), r.render(plan="full", fog_cull=False)
    assert full.plan.fog_cull is None and "fog_culled_meshes" not in full.stats
    np.testing.assert_array_equal(full.rgba, full_off.rgba)
    thin = replace(sc, fog=Fog(mode="exp", density=0.01, color=FOG_COLOUR))  # cull distance ~ 900: nothing culled
    r = Renderer(thin)
    for spp in (1, 4):
        a, b = r.render(spp=spp), r.render(spp=spp, fog_cull=False)
        assert a.plan.fog_cull is not None and not a.plan.fog_culled and "fog_culled_meshes" not in a.stats
        np.testing.assert_array_equal(a.rgba, b.rgba)


# ---------------------------------------------------------------------------------- explain, CLI
def test_explain_lists_the_fog_culled_meshes():
    sc = foggy(5, "exp")
    plan = make_plan(sc)
    text = explain(plan, sc)
    assert "fog culling:" in text and "cull distance" in text
    for m in plan.fog_cull.meshes:
        assert f"mesh {m.index} {m.name!r}: fog-culled" in text
    assert "fog culling: off" in explain(make_plan(sc, fog_culling=False), sc)


def cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "phong_core", *map(str, args)], capture_output=True, text=True,
                       env=env, cwd=ROOT, timeout=120)
    return p.returncode, p.stdout, p.stderr


def test_cli_flag_turns_fog_culling_off(tmp_path):
    sc = foggy(5, "exp")
    path = save_scene(sc, tmp_path / "fog")
    names = [m.name for m in make_plan(sc).fog_cull.meshes]
    code, out, err = cli("render", path, "-o", tmp_path / "on.exr", "--explain")
    assert code == 0, err
    assert all(f"{n!r}: fog-culled" in out for n in names)
    code, out, err = cli("render", path, "-o", tmp_path / "off.exr", "--explain", "--no-fog-cull")
    assert code == 0, err
    assert "fog culling: off" in out and "fog-culled" not in out
    assert "--no-fog-cull" in cli("render", "--help")[1]


# ---------------------------------------------------------------------------------- face id -2
def test_fogged_pixels_count_as_the_same_surface_where_blender_shows_one():
    core = np.array([[[0, 4], [-2, -2]], [[-2, -2], [-1, -1]]])  # a polygon, fogged, fogged, empty
    blender = np.array([[[1, 4], [2, 7]], [[-1, -1], [-1, -1]]])  # object numbers (mesh 0 is object 1)
    same = same_surface(blender, [1, 2], core)
    assert same.tolist() == [[True, True], [False, True]]
    # an empty core pixel (-1) where Blender shows an object is not the same surface; a fogged one is
    assert not same_surface(blender, [1, 2], np.where(core == -2, -1, core))[0, 1]
    a = np.zeros((2, 2, 4), np.float32)
    a[..., 3] = 1.0
    a[1, 1] = 0.0
    b = a.copy()
    b[1, 0] = 0.0  # Blender's background where the core fogged a pixel: a coverage mismatch
    c = compare(a, b, same_surface=same)
    assert c.visibility_mismatch_pixels == 0 and c.coverage_mismatch_pixels == 1


def test_fogged_pixels_through_a_render():
    sc = foggy(5, "exp")
    res = Renderer(sc).render()
    surface = res.surface
    fogged = res.face == fogcull.FOGGED
    assert fogged.any() and (surface[fogged] == -2).all()
    ids = np.where(surface[..., :1] >= 0, surface + [1, 0], surface)  # Blender showing what the core shows
    ids[fogged] = [1, 0]  # and some object where the core fogged
    objects = list(range(1, len(sc.meshes) + 1))
    assert same_surface(ids, objects, surface).all()
