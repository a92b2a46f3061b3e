"""The illumination equation against closed forms, per pixel, for every light kind.

A camera looks straight down at a large quad in z = 0, so each pixel's surface point is the
textbook ray-plane intersection and the expected colour is the course's equation evaluated
in float64 by tests/helpers.phong_reference (written from the slides, not from the core).
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import render
from phong_core.scene import Fog, Light, Material, Shading
from phong_core.scenefile import scene_from_dict
from phong_tools.oracles.reference import pinhole_rays
from phong_tools.oracles.simple_scenes import down_camera, quad, scene

from tests.support.helpers import assert_image_close, phong_reference

H_CAM = 5.0
W = H = 48
MAT = Material(ambient=(0.1, 0.2, 0.3), diffuse=(0.5, 0.4, 0.3), specular=(0.3, 0.35, 0.4),
               emission=(0.01, 0.02, 0.03), shininess=10.0)


def plane_points(width=W, height=H, h=H_CAM):
    d = pinhole_rays(width, height)
    t = h / -d[..., 2]
    P = np.array([0.0, 0.0, h]) + t[..., None] * d
    return P


def render_quad(lights, mode="phong", mat=MAT, ambient=(0.2, 0.2, 0.2), **shading):
    sc = scene([quad(half=10.0)], [mat], lights, down_camera(H_CAM), W, H, ambient=ambient,
               shading=Shading(mode=mode, **shading))
    return render(sc, precision="float64").rgba


LIGHTS = {
    "directional": Light(type="directional", direction=(1.0, 0.5, -2.0), ambient=(0.1, 0.1, 0.1),
                         diffuse=(0.9, 0.8, 0.7), specular=(1.0, 1.0, 1.0)),
    "point": Light(type="point", position=(0.3, -0.2, 2.0), diffuse=(1.0, 0.9, 0.8), specular=(0.8, 0.8, 1.0),
                   ambient=(0.05, 0.05, 0.05), constant_attenuation=0.5, linear_attenuation=0.2,
                   quadratic_attenuation=0.1),
    "spot": Light(type="spot", position=(0.1, 0.2, 1.5), direction=(0.0, 0.0, -1.0), spot_cutoff=30.0,
                  spot_exponent=8.0, diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0), ambient=(0.2, 0.1, 0.0)),
}


@pytest.mark.parametrize("kind", sorted(LIGHTS))
@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_phong_per_pixel_matches_closed_form(kind, specular):
    light = LIGHTS[kind]
    img = render_quad([light], specular=specular)
    P = plane_points()
    N = np.broadcast_to([0.0, 0.0, 1.0], P.shape)
    expected = phong_reference(P, N, (0, 0, H_CAM), MAT, [light], (0.2, 0.2, 0.2), specular)
    mask = img[..., 3] == 1
    assert mask.all()
    if kind == "spot":  # pixels whose cone test sits on the boundary in float64 are ambiguous
        c = np.sum((P - light.position) / np.linalg.norm(P - light.position, axis=-1, keepdims=True)
                   * np.array(light.direction), axis=-1)
        mask &= np.abs(c - np.cos(np.radians(30.0))) > 1e-9
        assert (c < np.cos(np.radians(30.0))).any() and (c > np.cos(np.radians(30.0))).any()
    assert_image_close(f"lighting-{kind}-{specular}", img, expected, mask, atol=1e-7, rtol=1e-6)


def test_point_light_attenuation_directly_below():
    """d = 2, N.L = 1: diffuse = Kd * Id / (kc + 2 kl + 4 kq); nothing else but ambient."""
    light = Light(type="point", position=(0.0, 0.0, 2.0), diffuse=(1.0, 1.0, 1.0), specular=(0, 0, 0),
                  constant_attenuation=0.5, linear_attenuation=0.2, quadratic_attenuation=0.1)
    mat = Material(ambient=(0, 0, 0), diffuse=(0.6, 0.6, 0.6), specular=(0, 0, 0), shininess=1.0)
    # an even image size puts no pixel centre at x = 0: use an odd one
    sc = scene([quad(half=10.0)], [mat], [light], down_camera(H_CAM), 49, 49, ambient=(0, 0, 0))
    img = render(sc, precision="float64").rgba
    assert img[24, 24, :3] == pytest.approx([0.6 / 1.3] * 3, rel=1e-6)


def test_spot_cutoff_and_exponent_at_known_angles():
    """Spot straight down from height 1.5: at horizontal distance r the angle is atan(r / 1.5)."""
    light = Light(type="spot", position=(0.0, 0.0, 1.5), direction=(0, 0, -1), spot_cutoff=40.0,
                  spot_exponent=5.0, diffuse=(1, 1, 1), specular=(0, 0, 0))
    mat = Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0))
    img = render_quad([light], mat=mat, ambient=(0, 0, 0))
    P = plane_points()
    r = np.hypot(P[..., 0], P[..., 1])
    angle = np.degrees(np.arctan2(r, 1.5))
    cosang = np.cos(np.radians(angle))
    d2 = r * r + 2.25
    expected = np.where(angle < 40.0, cosang ** 5 * (1.5 / np.sqrt(d2)), 0.0)  # spot * N.L
    ok = np.abs(angle - 40.0) > 1e-6
    assert (angle > 40.5).any() and (angle < 39.5).any()
    np.testing.assert_allclose(img[..., 0][ok], expected[ok], rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("mode,params,f", [
    ("linear", dict(start=2.0, end=9.0), (9.0 - H_CAM) / 7.0),
    ("exp", dict(density=0.15), np.exp(-0.15 * H_CAM)),
    ("exp2", dict(density=0.15), np.exp(-(0.15 * H_CAM) ** 2)),
    ("linear", dict(start=1.0, end=3.0), 0.0),  # beyond the end: all fog
    ("linear", dict(start=6.0, end=8.0), 1.0),  # before the start: no fog
])
def test_fog_at_known_depth(mode, params, f):
    """The quad is parallel to the image: every pixel has eye depth |z| = 5 exactly."""
    emit = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=(0.9, 0.5, 0.1))
    fog = Fog(mode=mode, color=(0.2, 0.3, 0.4), **params)
    sc = scene([quad(half=10.0)], [emit], [], down_camera(H_CAM), W, H, fog=fog)
    img = render(sc, precision="float64").rgba[..., :3]
    expected = f * np.array([0.9, 0.5, 0.1]) + (1 - f) * np.array([0.2, 0.3, 0.4])
    np.testing.assert_allclose(img.reshape(-1, 3), np.broadcast_to(expected, (W * H, 3)), rtol=1e-6, atol=1e-7)


def test_fog_euclidean_distance():
    emit = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=(1.0, 1.0, 1.0))
    fog = Fog(mode="exp", density=0.2, color=(0.0, 0.0, 0.0), distance="euclidean")
    sc = scene([quad(half=10.0)], [emit], [], down_camera(H_CAM), W, H, fog=fog)
    img = render(sc, precision="float64").rgba[..., 0]
    dist = np.linalg.norm(plane_points() - [0, 0, H_CAM], axis=-1)
    np.testing.assert_allclose(img, np.exp(-0.2 * dist), rtol=1e-6)
    assert dist.max() - dist.min() > 0.5  # the distance really varies across the image


def test_infinite_viewer_uses_the_camera_axis():
    light = LIGHTS["point"]
    img = render_quad([light], viewer="infinite")
    P = plane_points()
    N = np.broadcast_to([0.0, 0.0, 1.0], P.shape)
    far_eye = np.array([0.0, 0.0, 1e12])  # an eye at infinity along +Z: V = (0, 0, 1)
    expected = phong_reference(P, N, far_eye, MAT, [light], (0.2, 0.2, 0.2))
    assert_image_close("lighting-infinite-viewer", img, expected, img[..., 3] == 1, atol=1e-7, rtol=1e-6)
    local = render_quad([light])
    assert np.abs(local - img).max() > 1e-3  # the viewer setting matters here


def test_gouraud_interpolates_corner_colours():
    """Gouraud on the quad under a point light: the colours of the 4 corners, interpolated.

    The quad is parallel to the image plane, so perspective-correct interpolation is the plain
    barycentric blend of the hit point within its triangle."""
    light = LIGHTS["point"]
    half = 1.5
    sc = scene([quad(half=half)], [MAT], [light], down_camera(H_CAM), W, H, ambient=(0.2, 0.2, 0.2),
               shading=Shading(mode="gouraud"))
    img = render(sc, precision="float64").rgba
    corners = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
    C = phong_reference(corners, np.broadcast_to([0, 0, 1.0], (4, 3)), (0, 0, H_CAM), MAT, [light], (0.2, 0.2, 0.2))
    P = plane_points()
    u, v = (P[..., 0] + half) / (2 * half), (P[..., 1] + half) / (2 * half)  # quad coordinates in [0, 1]
    lower = u >= v  # triangle (0, 1, 2) holds the points below the diagonal
    # triangle (0,1,2): P = c0 + u (c1 - c0) + v (c2 - c1); triangle (0,2,3): P = c0 + u (c2 - c3) + v (c3 - c0)
    exp_lower = (1 - u)[..., None] * C[0] + (u - v)[..., None] * C[1] + v[..., None] * C[2]
    exp_upper = (1 - v)[..., None] * C[0] + u[..., None] * C[2] + (v - u)[..., None] * C[3]
    expected = np.where(lower[..., None], exp_lower, exp_upper)
    inside = (np.abs(P[..., 0]) < half - 1e-9) & (np.abs(P[..., 1]) < half - 1e-9)
    assert (img[..., 3] == 1)[inside].all() and (img[..., 3] == 0)[np.abs(P[..., 0]) > half + 1e-9].all()
    assert_image_close("gouraud-corners", img, expected, inside & (np.abs(u - v) > 1e-9), atol=1e-7, rtol=1e-6)


@pytest.mark.parametrize("convention", ["centroid", "provoking"])
def test_flat_lights_each_face_once(convention):
    light = LIGHTS["point"]
    half = 1.5
    sc = scene([quad(half=half)], [MAT], [light], down_camera(H_CAM), W, H, ambient=(0.2, 0.2, 0.2),
               shading=Shading(mode="flat", flat=convention))
    img = render(sc, precision="float64").rgba
    c = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
    if convention == "centroid":
        pts = np.array([c[[0, 1, 2]].mean(0), c[[0, 2, 3]].mean(0)])
    else:  # the last vertex of each triangle: (0, 1, 2) -> 2, (0, 2, 3) -> 3
        pts = c[[2, 3]]
    face = phong_reference(pts, np.broadcast_to([0, 0, 1.0], (2, 3)), (0, 0, H_CAM), MAT, [light], (0.2, 0.2, 0.2))
    P = plane_points()
    u, v = P[..., 0], P[..., 1]
    inside = (np.abs(u) < half - 1e-9) & (np.abs(v) < half - 1e-9) & (np.abs(u - v) > 1e-9)
    expected = np.where((u >= v)[..., None], face[0], face[1])
    assert_image_close(f"flat-{convention}", img, expected, inside, atol=1e-7, rtol=1e-6)


@pytest.mark.parametrize("two_sided", [True, False])
def test_back_faces(two_sided):
    """A quad whose normal points away from the camera (seen from behind)."""
    light = Light(type="directional", direction=(0.0, 0.0, -1.0), diffuse=(1, 1, 1), specular=(0, 0, 0))
    mat = Material(ambient=(0, 0, 0), diffuse=(0.7, 0.7, 0.7), specular=(0, 0, 0))
    sc = scene([quad(half=10.0, normal_up=False)], [mat], [light], down_camera(H_CAM), 16, 16, ambient=(0, 0, 0),
               shading=Shading(two_sided=two_sided))
    img = render(sc, precision="float64").rgba
    assert (img[..., 3] == 1).all()
    # two-sided: N flipped toward the viewer (+Z), N.L = 1; one-sided: N = -Z, N.L = -1 -> black
    np.testing.assert_allclose(img[..., 0], 0.7 if two_sided else 0.0, atol=1e-7)
    culled = render(sc.with_shading(backface_culling=True)).rgba
    assert (culled[..., 3] == 0).all()


def _defaults_doc(dset):
    return {
        "format": "phong-scene", "version": 1, "defaults": dset,
        "camera": {"position": [0, 0, H_CAM], "look_at": [0, 0, 0], "up": [0, 1, 0]},
        "render": {"resolution_x": 9, "resolution_y": 9},
        "ambient": [0.0, 0.0, 0.0],
        "materials": [{}],
        "lights": [{"type": "directional", "direction": [0, 0, -1]},
                   {"type": "directional", "direction": [0, 0, -1]}],
        "meshes": [{"name": "q", "key": "q"}],
    }


@pytest.mark.parametrize("dset,expected", [
    # course slides: Kd = 1, Ks = 1, every light diffuse 1: two lights, N.L = 1 -> 2 Kd; shininess 0
    # makes the specular (R.V)^0 = 1 -> + 2 Ks; ambient Ka = 0
    ("course", 2 * 1.0 + 2 * 1.0),
    # OpenGL spec: Kd = 0.8, Ks = 0, LIGHT0 diffuse 1, LIGHT1 diffuse 0 -> 0.8
    ("opengl", 0.8),
])
def test_default_sets(dset, expected):
    q = quad(half=10.0)
    arrays = {"q.positions": q.positions, "q.triangles": q.triangles, "q.corner_normals": q.corner_normals,
              "q.material_index": q.material_index}
    sc = scene_from_dict(_defaults_doc(dset), arrays_override=arrays)
    img = render(sc, precision="float64").rgba
    np.testing.assert_allclose(img[..., :3], expected, rtol=1e-6)


def test_shininess_zero_gives_full_specular_where_lit_only():
    """0^0 = 1 where N.L > 0 (slide formula with n = 0), and no specular where N.L <= 0."""
    mat = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0.5, 0.5, 0.5), shininess=0.0)
    lit = Light(type="directional", direction=(0, 0, -1), diffuse=(0, 0, 0), specular=(1, 1, 1))
    unlit = Light(type="directional", direction=(0, 0, 1), diffuse=(0, 0, 0), specular=(1, 1, 1))
    np.testing.assert_allclose(render_quad([lit], mat=mat, ambient=(0, 0, 0))[..., :3], 0.5)
    np.testing.assert_allclose(render_quad([unlit], mat=mat, ambient=(0, 0, 0))[..., :3], 0.0)
