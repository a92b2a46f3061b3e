"""The renderer's bookkeeping: how it splits the work never changes a bit of the image.

Bands, shading chunks, threads, what is cached between renders (the plan, the face data,
per-band face tables) are ways of doing the same arithmetic: every split must give the
same rgba and face ids as the plainest one (one band, one chunk, one thread, fresh renderer).
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from phong_core import Renderer
from phong_core.builders import benchmark_scene, many_lights_scene

render_mod = importlib.import_module("phong_core.render")


@pytest.fixture(scope="module")
def scenes():
    return {"spheres": benchmark_scene(48, 24, 160, 90), "lights": many_lights_scene(96, 96)}


def plain(scene, monkeypatch, **kw):
    """One band, one chunk, one thread, a fresh renderer."""
    with monkeypatch.context() as m:
        m.setattr(render_mod, "SHADE_CHUNK", 1 << 30)
        m.setattr(render_mod, "BAND_SAMPLES", 1 << 30)
        return Renderer(scene).render(threads=1, **kw)


@pytest.mark.parametrize("name", ["spheres", "lights"])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_splits_and_caches_change_no_bit(scenes, name, shading, monkeypatch):
    scene = scenes[name]
    want = plain(scene, monkeypatch, shading=shading)
    r = Renderer(scene)
    for chunk, band, threads in ((1 << 14, 1 << 22, 2), (97, 1000, 2), (1 << 30, 1 << 30, 1), (1000, 4096, 1)):
        with monkeypatch.context() as m:
            m.setattr(render_mod, "SHADE_CHUNK", chunk)
            m.setattr(render_mod, "BAND_SAMPLES", band)
            for _ in range(2):  # first and warm renders of one renderer
                got = r.render(shading=shading, threads=threads)
                assert np.array_equal(got.rgba, want.rgba), (chunk, band, threads)
                assert np.array_equal(got.face, want.face), (chunk, band, threads)


def test_the_plan_cache_follows_the_settings(scenes):
    r = Renderer(scenes["lights"])
    a = r.render(plan="full")
    b = r.render(plan="minimal")
    c = r.render(plan="minimal", resolution=(48, 48))
    assert a.stats["lights_evaluated"] == len(scenes["lights"].lights) > b.stats["lights_evaluated"]
    assert c.rgba.shape == (48, 48, 4)
    assert np.array_equal(c.rgba, Renderer(scenes["lights"]).render(resolution=(48, 48)).rgba)


def test_setup_seconds_are_recorded(scenes):
    r = Renderer(scenes["spheres"])
    assert 0 < r.setup_seconds < 60


def test_kept_band_tables_follow_the_view(scenes):
    """A view rendered again reuses its band tables; another precision or camera does not."""
    from dataclasses import replace

    scene = scenes["spheres"]
    r = Renderer(scene)
    fresh = lambda sc, **kw: Renderer(sc).render(threads=2, **kw).rgba
    for kw in ({}, {}, {}, {"precision": "float64"}, {"precision": "float64"}, {}, {"shading": "gouraud"},
               {"shading": "gouraud"}, {"shading": "flat"}):
        assert np.array_equal(r.render(threads=2, **kw).rgba, fresh(scene, **kw)), kw
    moved = replace(scene, camera=replace(scene.camera, world_from_camera=scene.camera.world_from_camera.copy()))
    moved.camera.world_from_camera[0, 3] += 0.05
    r.scene = moved  # the same geometry seen from elsewhere
    for _ in range(3):
        assert np.array_equal(r.render(threads=2).rgba, fresh(moved))


def test_gouraud_lights_each_distinct_corner_once_with_the_colours_of_every_corner(monkeypatch):
    """Gouraud groups the corners that light identically (same vertex, normal, material,
    facing) and lights each group once: the image is bit for bit that of lighting every corner,
    on a mesh with sharp and smooth corners, two materials and faces seen from behind."""
    from dataclasses import replace

    import phong_core.shading as shading_mod
    from phong_core.builders import uv_sphere
    from phong_core.scene import Light, Material, Scene

    def every_corner(setup, faces):  # the plain form: each corner of each face lit on its own
        fd, nf = setup.faces, faces.size
        back = shading_mod._backfacing_faces(setup, faces) if setup.two_sided else np.zeros(nf, dtype=bool)
        P = np.concatenate([shading_mod.take(fd.p_rel[i], faces) for i in range(3)], axis=1)
        N = np.concatenate([shading_mod.take(fd.n_world[i], faces) for i in range(3)], axis=1)
        N = np.where(np.tile(back, 3), -N, N)
        mat = shading_mod._mat_index(setup, faces)
        lit = shading_mod._light(setup, P, N, None if mat is None else np.tile(mat, 3))
        return np.arange(3 * nf).reshape(3, nf), lit

    sphere = uv_sphere(1.0, 24, 12, smooth=True)
    n = sphere.corner_normals.copy()
    n[::3] = sphere.positions[sphere.triangles[::3]] * np.array([1.0, 1.0, 0.5])  # sharp, unnormalized corners
    half = sphere.triangle_count // 2 + 7  # an open half sphere: some faces are seen from behind
    mesh = replace(sphere, triangles=sphere.triangles[:half], corner_normals=n[:half],
                   material_index=np.arange(half) % 2)
    base = benchmark_scene(8, 4, 96, 72)
    scene = Scene(camera=base.camera, render=base.render, meshes=(mesh,),
                  materials=(Material(diffuse=(0.8, 0.3, 0.2), specular=(0.5, 0.5, 0.5), shininess=12.0),
                             Material(diffuse=(0.2, 0.6, 0.8), specular=(0.2, 0.2, 0.2), shininess=40.0)),
                  lights=(Light(type="point", position=(2.0, -5.0, 3.0)),), ambient=(0.1, 0.1, 0.1))
    for precision in ("float32", "float64"):
        got = Renderer(scene).render(shading="gouraud", precision=precision, threads=1)
        with monkeypatch.context() as m:
            m.setattr(shading_mod, "_gouraud_corners", every_corner)
            want = Renderer(scene).render(shading="gouraud", precision=precision, threads=1)
        assert got.rgba.tobytes() == want.rgba.tobytes(), precision
        assert (got.rgba[..., 3] > 0).sum() > 300
