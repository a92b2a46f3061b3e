"""What the render engine needs from the core renderer: a renderer reused between viewport frames
(``Renderer.with_scene``) renders exactly what a new one renders, and a render can be cancelled
between bands (``RenderSettings.cancel``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from phong_core.builders import uv_sphere
from phong_core.camera import look_at
from phong_core.render import RenderCancelled, Renderer, RenderSettings
from phong_core.scene import Camera, Light, Material, Render, Scene, Shading


def _scene():
    meshes = (uv_sphere(1.0, 32, 16, (-1.1, 0.0, 0.0), material=0, name="a"),
              uv_sphere(0.8, 24, 12, (1.1, 0.3, 0.0), material=1, name="b"))
    mats = (Material(name="red", diffuse=(0.8, 0.2, 0.1), specular=(0.5, 0.5, 0.5), shininess=20.0),
            Material(name="blue", diffuse=(0.1, 0.3, 0.8), specular=(0.2, 0.2, 0.2), shininess=8.0))
    light = Light(type="point", position=(3.0, -4.0, 4.0))
    cam = Camera(world_from_camera=look_at((0.0, -7.0, 2.0), (0.0, 0.0, 0.0)))
    return Scene(camera=cam, render=Render(96, 64), meshes=meshes, materials=mats, lights=(light,))


def _orbit(scene, angle):
    c, s = np.cos(angle), np.sin(angle)
    eye = (7.0 * s, -7.0 * c, 2.0)
    return replace(scene, camera=replace(scene.camera, world_from_camera=look_at(eye, (0.0, 0.0, 0.0))))


@pytest.mark.parametrize("mode", ["phong", "gouraud", "flat"])
def test_with_scene_renders_what_a_new_renderer_renders(mode):
    scene = _scene().with_shading(mode=mode)
    first = Renderer(scene)
    first.render()
    for k, change in enumerate((lambda s: _orbit(s, 0.7),
                                lambda s: replace(_orbit(s, 2.0), lights=(Light(type="directional", direction=(1, 1, -1)),)),
                                lambda s: replace(s, materials=(replace(s.materials[0], diffuse=(0.2, 0.9, 0.2)),
                                                                s.materials[1])),
                                lambda s: s.with_shading(toon=True))):
        other = change(scene)
        reused = first.with_scene(other)
        assert reused.geometry is first.geometry and reused.hidden_faces is first.hidden_faces, k
        expected = Renderer(other).render()
        got = reused.render()
        np.testing.assert_array_equal(got.rgba, expected.rgba)
        np.testing.assert_array_equal(got.face, expected.face)
        first = reused  # frame after frame, as the viewport does


def test_with_scene_rebuilds_for_other_geometry():
    scene = _scene()
    first = Renderer(scene)
    moved = replace(scene, meshes=(replace(scene.meshes[0], positions=scene.meshes[0].positions + 0.1),
                                   scene.meshes[1]))
    assert first.with_scene(moved).geometry is not first.geometry
    remapped = replace(scene, meshes=(replace(scene.meshes[0], material_index=scene.meshes[0].material_index + 1),
                                      scene.meshes[1]))
    assert first.with_scene(remapped).geometry is not first.geometry
    fewer = replace(scene, meshes=scene.meshes[:1])
    r = first.with_scene(fewer)
    assert r.geometry is not first.geometry
    np.testing.assert_array_equal(r.render().rgba, Renderer(fewer).render().rgba)
    # the same arrays in a new Mesh record (dataclasses.replace) share the set-up
    same = replace(scene, meshes=tuple(replace(m, name=m.name + "'") for m in scene.meshes))
    assert first.with_scene(same).geometry is first.geometry


def test_cancel_stops_before_the_remaining_bands(threads=2):
    scene = replace(_scene(), render=Render(320, 256))
    r = Renderer(scene)
    calls, finished = [], []

    def cancel():
        calls.append(1)
        return len(finished) >= 1  # after the first band

    with pytest.raises(RenderCancelled, match="bands to go"):
        r.render(RenderSettings(threads=threads, cancel=cancel, progress=finished.append))
    bands = r.render(threads=threads).stats["bands"]
    assert bands >= 4
    assert len(finished) < bands
    # a cancel that never answers True changes nothing
    np.testing.assert_array_equal(r.render(RenderSettings(threads=threads, cancel=lambda: False)).rgba,
                                  r.render(threads=threads).rgba)


def test_cancel_before_the_first_band():
    r = Renderer(_scene())
    seen = []
    with pytest.raises(RenderCancelled, match="1 of 1 bands to go"):
        r.render(RenderSettings(threads=1, cancel=lambda: True, progress=seen.append))
    assert seen == []


def test_bands_per_thread_changes_the_bands_not_the_image():
    scene = replace(_scene(), render=Render(200, 160))
    r = Renderer(scene)
    default = r.render(threads=2)
    one = r.render(threads=2, bands_per_thread=1)
    assert one.stats["bands"] == 2 and default.stats["bands"] > 2
    np.testing.assert_array_equal(one.rgba, default.rgba)
    with pytest.raises(ValueError, match="bands_per_thread"):
        r.render(bands_per_thread=-1)
