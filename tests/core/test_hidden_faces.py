"""Skipping the far side of closed meshes never changes a pixel, and is not done when unsafe."""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import Renderer
from phong_core.builders import camera_look_at, uv_sphere
from phong_core.geometry import closed_orientation, winding_number
from phong_core.scene import Light, Material, Mesh, Render, Scene

MAT = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.6, 0.4, 0.3), specular=(0.5, 0.5, 0.5), shininess=10.0)


def render_both(sc):
    r = Renderer(sc)
    a = r.render(precision="float64")
    r2 = Renderer(sc)
    r2.hidden_faces = None  # the reference: rasterize every face
    b = r2.render(precision="float64")
    return a, b


def scene_with(meshes, eye, target, near=0.1):
    cam = camera_look_at(eye, target, clip_start=near)
    return Scene(camera=cam, render=Render(64, 48), meshes=tuple(meshes), materials=(MAT,),
                 lights=(Light(type="point", position=(2.0, -3.0, 3.0)),), ambient=(0.3, 0.3, 0.3))


def inverted(m: Mesh) -> Mesh:
    return Mesh(m.name, m.positions, m.triangles[:, ::-1].copy(), -m.corner_normals[:, ::-1], m.material_index)


def test_topology_and_winding():
    s = uv_sphere(1.0, 16, 8)
    assert closed_orientation(s.positions, s.triangles) == 1
    assert closed_orientation(s.positions, s.triangles[:, ::-1]) == -1
    assert closed_orientation(s.positions, s.triangles[:-1]) == 0  # a hole
    assert winding_number(s.positions, s.triangles, (0, 0, 0)) == pytest.approx(1.0)
    assert winding_number(s.positions, s.triangles, (0, 0, 3)) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("case", ["outside", "inverted", "inside", "near_cuts", "two"])
def test_images_identical(case):
    s = uv_sphere(1.0, 24, 12)
    if case == "outside":
        sc = scene_with([s], (0, -5, 0.5), (0, 0, 0))
    elif case == "inverted":
        sc = scene_with([inverted(s)], (0, -5, 0.5), (0, 0, 0))
    elif case == "inside":  # a sky dome around the camera: its inner side is what we see
        sc = scene_with([uv_sphere(10.0, 24, 12)], (0, 0, 0), (0, 1, 0.2))
    elif case == "near_cuts":  # the near plane slices the sphere open: the inside shows
        sc = scene_with([s], (0, -1.6, 0), (0, 0, 0), near=1.0)
    else:
        sc = scene_with([s, uv_sphere(0.5, 16, 8, (0.8, -1.5, 0.3))], (0, -5, 0.5), (0, 0, 0))
    a, b = render_both(sc)
    np.testing.assert_array_equal(a.rgba, b.rgba)
    skipped = a.stats.get("hidden_faces_skipped", 0)
    if case in ("outside", "inverted", "two"):
        assert skipped > 0.3 * sc.triangle_count
    else:
        assert skipped == 0
    if case == "near_cuts":
        assert a.alpha.sum() > 0


def test_gouraud_distinct_corners_change_nothing():
    """Lighting each distinct (vertex, normal, material, facing) once equals lighting every corner."""
    from phong_core.builders import grid

    s = uv_sphere(1.0, 16, 8)
    cube_like = uv_sphere(0.6, 4, 2, (1.4, -0.5, 0.2), smooth=False)  # split normals at every corner
    floor = grid((6, 6), (3, 3), (0, 0, -1.2))
    mats = (MAT, Material(diffuse=(0.2, 0.7, 0.3), specular=(0.1, 0.1, 0.1), shininess=5.0))
    cube_like = Mesh(cube_like.name, cube_like.positions, cube_like.triangles, cube_like.corner_normals,
                     np.ones_like(cube_like.material_index))
    sc = Scene(camera=camera_look_at((0.5, -5, 1.0), (0, 0, 0)), render=Render(64, 48),
               meshes=(s, cube_like, inverted(floor)), materials=mats,
               lights=(Light(type="point", position=(2.0, -3.0, 3.0)),), ambient=(0.3, 0.3, 0.3))
    a = Renderer(sc).render(shading="gouraud", precision="float64").rgba
    r = Renderer(sc)
    f = r.geometry.face_count
    r._corner_cache = (np.arange(3 * f).reshape(3, f), 3 * f)  # every corner its own
    b = r.render(shading="gouraud", precision="float64").rgba
    np.testing.assert_array_equal(a, b)
    assert a[..., 3].sum() > 100
