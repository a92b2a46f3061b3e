"""The render engine's bpy-free viewport logic (addon/phong_compare/viewport.py).

A 3D View's projection is built here from a core camera's view plane with the OpenGL formulas
(glFrustum / glOrtho, written out in the test), and camera_from_view must give back a camera
with the same view plane, clip range and frame: the same rays through every pixel.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core.camera import CameraModel, look_at
from phong_core.scene import Camera, Render
from tests.support.addon_support import load_pure

viewport = load_pure("viewport")


def frustum(l, r, b, t, n, f):
    """glFrustum (glspec21 2.11.1)."""
    return np.array([[2 * n / (r - l), 0, (r + l) / (r - l), 0],
                     [0, 2 * n / (t - b), (t + b) / (t - b), 0],
                     [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                     [0, 0, -1, 0]])


def ortho(l, r, b, t, n, f):
    """glOrtho."""
    return np.array([[2 / (r - l), 0, 0, -(r + l) / (r - l)],
                     [0, 2 / (t - b), 0, -(t + b) / (t - b)],
                     [0, 0, -2 / (f - n), -(f + n) / (f - n)],
                     [0, 0, 0, 1]])


def _view(camera: Camera, w: int, h: int):
    """(view matrix, window matrix) of a 3D View showing what ``camera`` shows at w x h."""
    m = CameraModel.from_scene(camera, Render(w, h))
    pl, n, f = m.plane, camera.clip_start, camera.clip_end
    if camera.type == "perspective":
        window = frustum(pl.left * n, pl.right * n, pl.bottom * n, pl.top * n, n, f)
    else:
        window = ortho(pl.left, pl.right, pl.bottom, pl.top, n, f)
    return np.linalg.inv(camera.world_from_camera), window


CAMERAS = [
    Camera(world_from_camera=look_at((1.0, -6.0, 2.0), (0.0, 0.0, 0.3)), lens=35.0),
    Camera(world_from_camera=look_at((1.0, -6.0, 2.0), (0.0, 0.0, 0.3)), lens=80.0, shift_x=0.1, shift_y=-0.05,
           sensor_fit="VERTICAL", sensor_height=20.0, clip_start=0.5, clip_end=40.0),
    Camera(world_from_camera=look_at((-3.0, 4.0, 5.0), (0.0, 0.0, 0.0)), type="orthographic", ortho_scale=5.0,
           shift_x=-0.2, clip_start=1.0, clip_end=30.0),
]


@pytest.mark.parametrize("camera", CAMERAS, ids=["perspective", "shifted", "orthographic"])
@pytest.mark.parametrize("size", [(640, 360), (300, 500)])
def test_camera_from_view_has_the_views_frustum(camera, size):
    w, h = size
    view, window = _view(camera, w, h)
    got = viewport.camera_from_view(view, window, w, h)
    a, b = CameraModel.from_scene(camera, Render(w, h)), CameraModel.from_scene(got, Render(w, h))
    for side in ("left", "right", "bottom", "top"):
        assert getattr(b.plane, side) == pytest.approx(getattr(a.plane, side), rel=1e-12, abs=1e-12)
    assert got.clip_start == pytest.approx(camera.clip_start, rel=1e-9)
    assert got.clip_end == pytest.approx(camera.clip_end, rel=1e-9)
    assert got.type == camera.type
    np.testing.assert_allclose(got.world_from_camera, camera.world_from_camera, atol=1e-12)
    px, py = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    oa, da = a.rays_from_raster(px.ravel(), py.ravel(), np.float64)
    ob, db = b.rays_from_raster(px.ravel(), py.ravel(), np.float64)
    np.testing.assert_allclose(db, da, atol=1e-12)
    if oa is not None:
        np.testing.assert_allclose(ob, oa, atol=1e-12)


def test_orthographic_view_with_its_near_plane_behind_the_eye():
    """Blender centres an orthographic view's depth range on the view: near < 0. The camera moves
    back along its axis, the rays keep their directions and offsets across the image."""
    eye = np.array([0.0, -5.0, 1.0])
    world_from_camera = look_at(eye, (0.0, 0.0, 1.0))
    view = np.linalg.inv(world_from_camera)
    window = ortho(-3.0, 3.0, -1.6875, 1.6875, -50.0, 50.0)
    got = viewport.camera_from_view(view, window, 640, 360)
    assert got.clip_start > 0 and got.clip_end - got.clip_start == pytest.approx(100.0)
    back = got.eye - eye
    forward = -world_from_camera[:3, 2]
    np.testing.assert_allclose(back, -forward * (got.clip_start + 50.0), atol=1e-9)
    assert got.ortho_scale == pytest.approx(6.0)


def test_display_pixels_flip_and_alpha():
    rgba = np.zeros((2, 3, 4), dtype=np.float32)
    rgba[0, 0] = (0.5, 0.25, 0.125, 1.0)  # top-left covered
    rgba[1, 2, :3] = (0.1, 0.2, 0.3)  # bottom-right: background colour, alpha 0
    opaque = viewport.display_pixels(rgba, transparent=False)
    assert opaque.flags.c_contiguous and opaque.dtype == np.float32
    np.testing.assert_array_equal(opaque[1, 0], (0.5, 0.25, 0.125, 1.0))  # row 0 is the bottom now
    np.testing.assert_array_equal(opaque[0, 2], np.float32((0.1, 0.2, 0.3, 1.0)))
    clear = viewport.display_pixels(rgba, transparent=True)
    np.testing.assert_array_equal(clear[0, 2], (0.0, 0.0, 0.0, 0.0))
    np.testing.assert_array_equal(clear[1, 0], (0.5, 0.25, 0.125, 1.0))


def test_frame_times_summary():
    t = viewport.FrameTimes()
    for i in range(20):
        t.add(0.001, 0.030 + 0.001 * i, 0.002)
    s = t.summary()
    totals = [0.033 + 0.001 * i for i in range(20)]
    assert s["frames"] == 20
    assert s["frame"]["median_ms"] == pytest.approx(1000 * np.median(totals))
    assert s["frame"]["p95_ms"] == pytest.approx(1000 * np.percentile(totals, 95))
    assert s["update"]["median_ms"] == pytest.approx(1.0)


def test_coarse_factor_fits_the_frame_budget():
    assert viewport.coarse_factor(None) == 1 and viewport.coarse_factor(0.04, 0.05) == 1
    for full in (0.06, 0.2, 0.5, 1.0, 1.6):
        f = viewport.coarse_factor(full, 0.05)
        assert full / (f * f) <= 0.05  # fits
        smaller = [g for g in viewport.FACTORS if g < f]
        assert not smaller or full / (smaller[-1] ** 2) > 0.05  # and is the least that fits
    assert viewport.coarse_factor(100.0, 0.05) == viewport.FACTORS[-1]


def test_frame_rate_counts_the_last_second():
    rate = viewport.FrameRate()
    assert rate.fps() is None
    for i in range(31):
        rate.add(10.0 + i / 20.0)  # 20 frames per second for 1.5 s
    assert rate.fps() == pytest.approx(20.0)
    assert rate.stamps[0] >= 11.5 - 1.0


def test_refine_waits_longer_than_the_orbits_steps():
    """The full frame waits REFINE_AFTER of stillness, or 1.5 x the median interval between the
    recent view changes when they come slower (a slow window redraw): else the refinement's timer
    fires between every two steps and each step renders a full frame after its coarse one."""
    assert viewport.refine_wait([]) == viewport.REFINE_AFTER
    assert viewport.refine_wait([0.03, 0.05, 0.04]) == viewport.REFINE_AFTER  # a fast orbit
    assert viewport.refine_wait([0.6, 0.5, 0.7]) == pytest.approx(1.5 * 0.6)
    # changes further apart than one interaction do not count; the wait has a ceiling
    assert viewport.refine_wait([5.0, 30.0]) == viewport.REFINE_AFTER
    assert viewport.refine_wait([0.9, 0.95, 1.0]) == viewport.REFINE_MAX
    for gaps in ([0.2], [0.1, 0.4, 0.3], [0.8] * 5):
        assert viewport.refine_wait(gaps) > max(g for g in gaps) * 1.0 or viewport.refine_wait(gaps) == viewport.REFINE_MAX
