"""Camera: framing against Blender's own projection (bpy_extras.object_utils.world_to_camera_view),
the look-at frame against its definition, and the raster <-> NDC <-> view-plane chain.

For random cameras (sensor fit, shift, pixel aspect, resolution percentage, orthographic) and
random points in view, the core must put each point on the same raster position as Blender.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core.camera import CameraModel, LookAtError, look_at
from phong_core.scene import Camera, Render


def _blender():
    bpy = pytest.importorskip("bpy", reason="bpy is part of the locked environment; run `make test`")
    from bpy_extras.object_utils import world_to_camera_view  # noqa: PLC0415
    from mathutils import Euler, Vector  # noqa: PLC0415

    return bpy, world_to_camera_view, Euler, Vector


CASES = [
    dict(type="PERSP", fit="AUTO", res=(64, 48), shift=(0.0, 0.0)),
    dict(type="PERSP", fit="AUTO", res=(48, 64), shift=(0.1, -0.2)),
    dict(type="PERSP", fit="HORIZONTAL", res=(40, 70), shift=(-0.3, 0.05), sensor=(32.0, 18.0)),
    dict(type="PERSP", fit="VERTICAL", res=(80, 45), shift=(0.2, 0.3), sensor=(36.0, 20.25)),
    dict(type="PERSP", fit="AUTO", res=(64, 48), shift=(0.0, 0.0), aspect=(2.0, 1.0), pct=50),
    dict(type="PERSP", fit="VERTICAL", res=(64, 48), shift=(0.1, 0.1), aspect=(1.0, 1.7)),
    dict(type="ORTHO", fit="AUTO", res=(64, 48), shift=(0.1, 0.2), scale=5.0),
    dict(type="ORTHO", fit="VERTICAL", res=(50, 80), shift=(-0.1, 0.0), scale=3.0, aspect=(1.3, 1.0)),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c['type']}-{c['fit']}-{c['res'][0]}x{c['res'][1]}")
def test_points_land_where_blender_puts_them(case):
    bpy, world_to_camera_view, Euler, Vector = _blender()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    cam_data = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    rng = np.random.default_rng(hash(str(case)) % 2 ** 32)
    cam.location = Vector(rng.uniform(-3, 3, 3).tolist())
    cam.rotation_euler = Euler(rng.uniform(-np.pi, np.pi, 3).tolist())
    cam_data.type = case["type"]
    cam_data.sensor_fit = case["fit"]
    sw, sh = case.get("sensor", (36.0, 24.0))
    cam_data.sensor_width, cam_data.sensor_height = sw, sh
    cam_data.lens = float(rng.uniform(20, 90))
    cam_data.shift_x, cam_data.shift_y = case["shift"]
    cam_data.ortho_scale = case.get("scale", 7.0)
    r = scene.render
    r.resolution_x, r.resolution_y = case["res"]
    r.resolution_percentage = case.get("pct", 100)
    r.pixel_aspect_x, r.pixel_aspect_y = case.get("aspect", (1.0, 1.0))
    bpy.context.view_layer.update()

    core_cam = Camera(world_from_camera=np.array(cam.matrix_world), type="orthographic" if case["type"] == "ORTHO" else "perspective",
                      lens=cam_data.lens, ortho_scale=cam_data.ortho_scale, sensor_width=sw, sensor_height=sh,
                      sensor_fit=case["fit"], shift_x=cam_data.shift_x, shift_y=cam_data.shift_y,
                      clip_start=cam_data.clip_start, clip_end=cam_data.clip_end)
    render = Render(r.resolution_x, r.resolution_y, r.resolution_percentage, r.pixel_aspect_x, r.pixel_aspect_y)
    model = CameraModel.from_scene(core_cam, render)
    W, H = render.width, render.height

    # random points in front of the camera, spread over (and a bit beyond) the frame
    R = np.array(cam.matrix_world)[:3, :3]
    R /= np.linalg.norm(R, axis=0)
    depth = rng.uniform(1.0, 20.0, 50)
    spread = depth * 0.5 if case["type"] == "PERSP" else np.full(50, 3.0)
    pv = np.stack([rng.uniform(-1, 1, 50) * spread, rng.uniform(-1, 1, 50) * spread, -depth], axis=1)
    pw = pv @ R.T + np.array(cam.location)

    got = []
    for p in pw:
        clip = model.clip_from_view(model.view_from_rel(model.rel_from_world(p[None])))[0]
        got.append(model.raster_from_ndc(clip[0] / clip[3], clip[1] / clip[3]))
    got = np.array(got, dtype=float)
    want = []
    for p in pw:
        v = world_to_camera_view(scene, cam, Vector(p.tolist()))
        want.append((v.x * W, (1.0 - v.y) * H))
    want = np.array(want)
    np.testing.assert_allclose(got, want, atol=2e-3 * max(W, H) / 64, rtol=0)


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_rays_pass_through_pixel_centres(kind):
    """The ray of pixel (i, j) reprojects to raster (i + 0.5, j + 0.5), at any distance."""
    cam = Camera(world_from_camera=look_at((0.3, -2.0, 1.0), (0.0, 0.0, 0.0)), type=kind, lens=35.0,
                 ortho_scale=4.0, shift_x=0.1, shift_y=-0.05, sensor_fit="AUTO")
    model = CameraModel.from_scene(cam, Render(30, 20))
    px, py = np.meshgrid(np.arange(30) + 0.5, np.arange(20) + 0.5)
    o_rel, d_rel = model.rays_from_raster(px.ravel(), py.ravel(), np.float64)
    assert (o_rel is None) == (kind == "perspective")
    for t in (0.8, 3.7):
        p_rel = (0.0 if o_rel is None else o_rel) + t * d_rel  # (3, N)
        clip = model.clip_from_view(model.view_from_rel(p_rel.T))
        x, y = model.raster_from_ndc(*model.ndc_from_clip(clip[:, 0], clip[:, 1], clip[:, 3]))
        np.testing.assert_allclose(x, px.ravel(), atol=1e-9)
        np.testing.assert_allclose(y, py.ravel(), atol=1e-9)


def test_raster_ndc_plane_chain_inverts():
    """Each step of the chain and its inverse compose to the identity (to rounding), and the
    folded plane_from_raster is the composition plane_from_ndc(ndc_from_raster(.))."""
    cam = Camera(world_from_camera=np.eye(4), lens=40.0, shift_x=-0.2, shift_y=0.15, sensor_fit="VERTICAL")
    model = CameraModel.from_scene(cam, Render(64, 36, pixel_aspect_x=1.3))
    rng = np.random.default_rng(3)
    px, py = rng.uniform(-64, 128, 500), rng.uniform(-36, 72, 500)
    np.testing.assert_allclose(model.raster_from_ndc(*model.ndc_from_raster(px, py)), (px, py), atol=1e-12)
    u, v = model.plane_from_raster(px, py)
    np.testing.assert_allclose((u, v), model.plane_from_ndc(*model.ndc_from_raster(px, py)), atol=1e-14)
    np.testing.assert_allclose(model.ndc_from_plane(u, v), model.ndc_from_raster(px, py), atol=1e-12)
    # the view plane's corners are the image's corners: (left, top) at raster (0, 0)
    pl = model.plane
    np.testing.assert_allclose(model.plane_from_raster(0.0, 0.0), (pl.left, pl.top), atol=1e-15)
    np.testing.assert_allclose(model.plane_from_raster(64.0, 36.0), (pl.right, pl.bottom), atol=1e-15)


def test_look_at_frame():
    """world_from_camera: orthonormal and right-handed, the eye at the origin of the camera,
    the target on its -Z axis, up in the upper half of its Y-Z plane."""
    eye, target, up = np.array([1.0, -4.0, 2.0]), np.array([0.2, 0.3, -0.1]), np.array([0.1, 0.2, 1.0])
    m = look_at(eye, target, up)
    R = m[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_array_equal(m[:3, 3], eye)
    np.testing.assert_array_equal(m[3], [0, 0, 0, 1])
    t_cam = R.T @ (target - eye)  # the target in camera coordinates
    np.testing.assert_allclose(t_cam[:2], 0.0, atol=1e-14)
    assert t_cam[2] == pytest.approx(-np.linalg.norm(target - eye))
    u_cam = R.T @ up
    assert abs(u_cam[0]) < 1e-15 and u_cam[1] > 0


@pytest.mark.parametrize("args,argument,text", [
    (((0, 0, 1), (0, 0, 1)), "target", "equals the camera position"),
    (((0, 0, 1), (0, 0, 0)), "up", "parallel"),  # looking straight down with +Z up
    (((0, 0, 0), (1, 0, 0), (0, 0, 0)), "up", "zero"),
    (((0, 0, np.nan), (1, 0, 0)), "eye", "finite"),
    (((0, 0, 0), (1, 0)), "target", "three finite numbers"),
])
def test_look_at_rejects_degenerate_input(args, argument, text):
    with pytest.raises(ValueError, match=text) as info:
        look_at(*args)
    assert isinstance(info.value, LookAtError) and info.value.argument == argument
