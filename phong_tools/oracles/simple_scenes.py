"""Scene records written out by hand: a mesh from arrays, a square, a camera looking straight
down, a Scene from lists. The small scenes of the tests and of the robustness study.

They build phong_core.scene records directly (no builders, no camera conventions to derive),
so a reference computed for them (phong_tools.oracles.reference) stays independent of the renderer.

Defines ``mesh``, ``quad``, ``down_camera`` and ``scene``.
"""

from __future__ import annotations

import numpy as np

from phong_core.scene import Camera, Mesh, Render, Scene


def mesh(P, T, N=None, material=0, name="m") -> Mesh:
    """A mesh from positions and triangles; corner normals default to +Z."""
    P = np.asarray(P, dtype=np.float64)
    T = np.asarray(T, dtype=np.int64).reshape(-1, 3)
    if N is None:
        N = np.broadcast_to([0.0, 0.0, 1.0], (T.shape[0], 3, 3)).copy()
    return Mesh(name, P, T, np.asarray(N, dtype=np.float64), np.full(T.shape[0], material, dtype=np.int64))


def quad(z=0.0, half=1.0, material=0, name="Quad", normal_up=True) -> Mesh:
    """A square in the plane z, +Z normal (two CCW triangles seen from above)."""
    P = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], dtype=float)
    T = np.array([[0, 1, 2], [0, 2, 3]])
    if not normal_up:
        T = T[:, ::-1].copy()
    n = np.array([0, 0, 1.0 if normal_up else -1.0])
    return Mesh(name=name, positions=P, triangles=T, corner_normals=np.broadcast_to(n, (2, 3, 3)).copy(),
                material_index=np.full(2, material))


def down_camera(height: float, lens=50.0, sensor=36.0, clip_start=0.1, clip_end=1000.0, x=0.0, y=0.0) -> Camera:
    """A camera at (x, y, height) looking straight down -Z, image +X right and +Y up."""
    world_from_camera = np.eye(4)
    world_from_camera[:3, 3] = (x, y, height)
    return Camera(world_from_camera=world_from_camera, lens=lens, sensor_width=sensor, clip_start=clip_start,
                  clip_end=clip_end)


def scene(meshes, materials, lights, camera, width=64, height=64, **kw) -> Scene:
    return Scene(camera=camera, render=Render(width, height), meshes=tuple(meshes), materials=tuple(materials),
                 lights=tuple(lights), **kw)
