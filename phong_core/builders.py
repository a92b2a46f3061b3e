"""Procedural meshes and scenes (no Blender): UV spheres, grids, the benchmark scene.

The UV sphere has Blender's topology (``bpy.ops.mesh.primitive_uv_sphere_add``): ``segments``
meridians, ``rings`` bands, triangle fans at the poles and quads (split along one diagonal)
elsewhere. Smooth corner normals are the exact sphere normals, so the mesh converges to the
analytic sphere as it is refined; flat meshes use the face normal at every corner.
"""

from __future__ import annotations

import numpy as np

from .camera import look_at
from .geometry import normalize_rows
from .scene import Camera, Light, Material, Mesh, Render, Scene, Shading


def uv_sphere(radius=1.0, segments=32, rings=16, center=(0.0, 0.0, 0.0), smooth=True, material=0,
              name="Sphere") -> Mesh:
    c = np.asarray(center, dtype=np.float64)
    theta = np.pi * np.arange(1, rings) / rings  # polar angle of the inner rings
    phi = 2 * np.pi * np.arange(segments) / segments
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring = np.stack([st * np.cos(phi), st * np.sin(phi), np.broadcast_to(ct, (rings - 1, segments))], axis=-1)
    unit = np.concatenate([[[0.0, 0.0, 1.0]], ring.reshape(-1, 3), [[0.0, 0.0, -1.0]]])
    top, bottom = 0, unit.shape[0] - 1
    idx = lambda r, s: 1 + r * segments + (s % segments)  # ring r (0..rings-2), segment s
    s = np.arange(segments)
    tris = [np.stack([np.full(segments, top), idx(0, s), idx(0, s + 1)], axis=1)]
    for r in range(rings - 2):
        a, b, c2, d = idx(r, s), idx(r + 1, s), idx(r + 1, s + 1), idx(r, s + 1)
        tris.append(np.stack([a, b, c2], axis=1))
        tris.append(np.stack([a, c2, d], axis=1))
    tris.append(np.stack([idx(rings - 2, s), np.full(segments, bottom), idx(rings - 2, s + 1)], axis=1))
    T = np.concatenate(tris).astype(np.int64)
    P = unit * radius + c
    return _mesh(name, P, T, unit if smooth else None, material)


def grid(size=(2.0, 2.0), cells=(1, 1), center=(0.0, 0.0, 0.0), material=0, name="Grid",
         axes=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))) -> Mesh:
    """A flat grid of quads (two triangles each) spanning ``size`` along ``axes`` (normal = a x b)."""
    nx, ny = cells
    ax, ay = (np.asarray(a, dtype=np.float64) for a in axes)
    u = (np.arange(nx + 1) / nx - 0.5) * size[0]
    v = (np.arange(ny + 1) / ny - 0.5) * size[1]
    P = (np.asarray(center, dtype=np.float64) + u[None, :, None] * ax + v[:, None, None] * ay).reshape(-1, 3)
    i = lambda x, y: y * (nx + 1) + x
    x, y = np.meshgrid(np.arange(nx), np.arange(ny))
    x, y = x.ravel(), y.ravel()
    T = np.concatenate([np.stack([i(x, y), i(x + 1, y), i(x + 1, y + 1)], 1),
                        np.stack([i(x, y), i(x + 1, y + 1), i(x, y + 1)], 1)]).astype(np.int64)
    return _mesh(name, P, T, None, material)


def _mesh(name, P, T, vertex_normals, material) -> Mesh:
    if vertex_normals is None:
        ng = normalize_rows(np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]]))
        corner = np.repeat(ng[:, None, :], 3, axis=1)
    else:
        corner = np.asarray(vertex_normals)[T]
    return Mesh(name=name, positions=P, triangles=T, corner_normals=corner,
                material_index=np.full(T.shape[0], material, dtype=np.int64))


def camera_look_at(eye, target, up=(0.0, 0.0, 1.0), **kw) -> Camera:
    """A camera at ``eye`` looking at ``target`` (``camera.look_at``); ``kw``: the other Camera fields."""
    return Camera(world_from_camera=look_at(eye, target, up), **kw)


def benchmark_scene(segments=512, rings=256, width=1920, height=1080, shading="phong") -> Scene:
    """Three smooth UV spheres, one point light (the core issue's benchmark)."""
    mat = Material(name="Bench", ambient=(0.05, 0.05, 0.05), diffuse=(0.8, 0.2, 0.1),
                   specular=(0.5, 0.5, 0.5), shininess=20.0)
    spheres = tuple(uv_sphere(1.0, segments, rings, c, name=f"Sphere{i}")
                    for i, c in enumerate([(-1.2, 0, 0), (1.2, 0, 0), (0, 0, 1.5)]))
    cam = camera_look_at((0.0, -7.0, 0.5), (0.0, 0.0, 0.5), lens=50.0, sensor_width=36.0)
    light = Light(type="point", name="Lamp", position=(3.0, -4.0, 3.0))
    return Scene(camera=cam, render=Render(width, height), meshes=spheres, materials=(mat,),
                 lights=(light,), ambient=(1.0, 1.0, 1.0), shading=Shading(mode=shading), name="benchmark")


def many_lights_scene(width=96, height=96, near=4, far=12) -> Scene:
    """A sphere seen from above with ``near`` lights around it and ``far`` lights 800 units away
    behind quadratic attenuation, which cannot change a pixel: the shading plan's test case."""
    mat = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.6, 0.5, 0.4), specular=(0.4, 0.4, 0.4), shininess=16.0)
    lights = [Light(type="point", name=f"near{i}", position=(3 * np.cos(a), 3 * np.sin(a), 2.0),
                    diffuse=(0.5, 0.5, 0.5), specular=(0.5, 0.5, 0.5))
              for i, a in enumerate(np.linspace(0, 2 * np.pi, near, endpoint=False))]
    lights += [Light(type="point", name=f"far{i}", position=(800 * np.cos(a), 800 * np.sin(a), 50.0),
                     diffuse=(1, 1, 1), specular=(1, 1, 1), quadratic_attenuation=1.0, constant_attenuation=0.0)
               for i, a in enumerate(np.linspace(0, 2 * np.pi, far, endpoint=False))]
    m = np.eye(4)
    m[:3, 3] = (0.0, 0.0, 4.0)  # looking straight down -Z
    return Scene(camera=Camera(world_from_camera=m), render=Render(width, height),
                 meshes=(uv_sphere(1.0, 48, 24),), materials=(mat,), lights=tuple(lights), ambient=(0.2, 0.2, 0.2),
                 name="many_lights")
