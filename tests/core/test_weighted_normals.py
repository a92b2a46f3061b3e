"""Mesh.weighted_normals: per-pixel Phong blends the corner normals with their given lengths.

A mesh Cycles keeps in object space is interpolated there, n = sum b_i n_i with unit object-space
n_i, and mapped: M^-T n. The extraction gives such a mesh's corners M^-T n_i, unnormalized, so
the blend with their lengths is M^-T n exactly (linearity); checked here against that closed form
on a triangle under a non-uniform scale, and against the unit blend it replaces."""

from __future__ import annotations

import dataclasses

import numpy as np

import phong_core as pc
from phong_core.scene import Camera, Light, Material, Mesh, Render, Scene
from phong_core.scenefile import load_scene, look_at_matrix, save_scene, validate_scene

S = np.diag([1.0, 2.5, 0.4])  # the instance's non-uniform scale
N_OBJ = np.array([[0.0, 0.0, 1.0], [0.8, 0.0, 0.6], [0.0, 0.6, 0.8]])  # unit object-space corner normals


def _scene(weighted: bool):
    P = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]]) @ S.T
    n = N_OBJ @ np.linalg.inv(S)  # rows M^-T n_i (S symmetric)
    if not weighted:
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), emission=(0, 0, 0))
    cam = Camera(world_from_camera=look_at_matrix((0.0, 0.0, 4.0), (0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)), lens=35)
    light = Light(type="directional", direction=(0.0, 0.0, -1.0), diffuse=(1, 1, 1), specular=(0, 0, 0),
                  ambient=(0, 0, 0))
    mesh = Mesh(name="t", positions=P, triangles=np.array([[0, 1, 2]]), corner_normals=n[None],
                material_index=np.zeros(1, int), weighted_normals=weighted)
    return validate_scene(Scene(camera=cam, render=Render(48, 48), materials=(mat,), lights=(light,), meshes=(mesh,),
                                ambient=(0, 0, 0)))


def test_weighted_blend_is_the_map_of_the_object_space_blend(tmp_path):
    scene = _scene(True)
    res = pc.render(scene)
    img, cover = res.rgba, res.rgba[..., 3] > 0.999
    # each covered pixel's barycentrics from its camera ray meeting the plane z = 0 (the
    # triangle's plane), then N = normalize(S^-1 sum b_i n_i)
    from phong_core.camera import CameraModel  # noqa: PLC0415

    cam = CameraModel.from_scene(scene.camera, scene.render)
    py, px = np.mgrid[0:48, 0:48] + 0.5
    _, d = cam.rays_from_raster(px.ravel(), py.ravel(), np.float64)
    hit = cam.eye[:, None] + d * (-cam.eye[2] / d[2])
    P = scene.meshes[0].positions
    A = np.array([[P[0, 0], P[1, 0], P[2, 0]], [P[0, 1], P[1, 1], P[2, 1]], [1.0, 1.0, 1.0]])
    b = np.linalg.solve(A, np.vstack([hit[0], hit[1], np.ones_like(hit[0])]))
    n = np.linalg.inv(S) @ (N_OBJ.T @ b)
    want = (n / np.linalg.norm(n, axis=0))[2]  # N.L with L = +z
    inside = cover.ravel() & (b.min(axis=0) > 0.02)
    got = img.reshape(-1, 4)[inside, 0]
    assert inside.sum() > 100
    assert np.abs(got - want[inside]).max() < 2e-5
    unit = pc.render(_scene(False)).rgba.reshape(-1, 4)[inside, 0]
    assert np.abs(unit - want[inside]).max() > 1e-2  # the unit blend is another direction
    for mode in ("gouraud", "flat"):  # lit at corners or faces: unit normals either way
        assert np.array_equal(pc.render(scene, shading=mode).rgba, pc.render(_scene(False), shading=mode).rgba)
    save_scene(scene, tmp_path / "s")
    back = load_scene(tmp_path / "s.json")
    assert back.meshes[0].weighted_normals and np.array_equal(pc.render(back).rgba, img)
    assert not dataclasses.replace(scene.meshes[0], weighted_normals=False).weighted_normals
