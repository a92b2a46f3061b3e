"""A scene's shading modes from one set-up: the Renderer keeps the last view's visibility stage
(Renderer._visible), so the batch's flat, Gouraud and Phong renders of one scene run it once.
Every image must be the one a fresh Renderer per mode gives, bit for bit, and a changed view
(camera, resolution, culling, interpolation) must not reuse it."""

from __future__ import annotations

from dataclasses import replace

import importlib

import numpy as np
import pytest

from phong_core.render import Renderer
from phong_tools.scenes.example import course_scene
from tests.core.test_fog_cull import foggy

render_mod = importlib.import_module("phong_core.render")
MODES = ("flat", "gouraud", "phong")


@pytest.fixture
def counted(monkeypatch):
    calls = []
    real = render_mod.visible_set

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(render_mod, "visible_set", counting)
    return calls


@pytest.mark.parametrize("scene", [course_scene("phong", 96, 40), foggy(1, w=64, h=48),
                                   foggy(2, mode="linear", ortho=True, clamp=True, w=48, h=36)],
                         ids=["course", "fog-exp2", "fog-linear-ortho"])
def test_modes_share_the_visibility_stage_and_give_the_same_images(scene, counted):
    fresh = {m: Renderer(scene).render(shading=m) for m in MODES}
    assert len(counted) == len(MODES)  # a fresh renderer runs the stage each time
    counted.clear()
    shared = Renderer(scene)
    for m in MODES:
        res = shared.render(shading=m)
        np.testing.assert_array_equal(res.rgba, fresh[m].rgba, err_msg=m)
        np.testing.assert_array_equal(res.face, fresh[m].face, err_msg=m)
    assert len(counted) == 1  # once for the three modes


def test_another_view_runs_the_stage_again(counted):
    scene = course_scene("phong", 80, 36)
    shared = Renderer(scene)
    shared.render(shading="phong")
    m = np.array(scene.camera.world_from_camera, dtype=np.float64)
    m[:3, 3] += (0.3, 0.0, 0.2)
    moved = replace(scene, camera=replace(scene.camera, world_from_camera=m))
    views = [(dict(shading="flat", resolution=(40, 18)), scene), (dict(shading="flat", spp=4), scene),
             (dict(shading="gouraud", interpolation="screen"), scene), (dict(shading="phong"), moved)]
    for overrides, sc in views:
        counted.clear()
        r = shared if sc is scene else shared.with_scene(sc)
        got = r.render(**overrides)
        assert len(counted) == 1, overrides
        np.testing.assert_array_equal(got.rgba, Renderer(sc).render(**overrides).rgba, err_msg=str(overrides))
