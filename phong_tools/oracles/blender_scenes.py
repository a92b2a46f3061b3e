"""Small Blender scenes built with bpy: the parity scenes and the test fixtures (tests/test_blender_*.py,
phong_tools/oracles/parity.py).

Every value is set through bpy directly (objects, lights, cameras, and the ``phong`` ID
properties as plain custom properties, i.e. as a .blend saved without the add-on has them),
so the tests check extraction and the node setup against what Blender itself holds.
"""

from __future__ import annotations

import math
import os

import numpy as np

import bpy

LIGHT_TYPES = ("point", "directional", "spot")
FOG_FOR_LIGHT = {"point": ("linear", "depth"), "directional": ("exp", "euclidean"), "spot": ("exp2", "depth")}


def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def pipeline():
    """The add-on's stage modules (extract, nodes, render_setup, precision), for tests of the stages."""
    from phong_compare import extract, nodes, precision, render_setup  # noqa: PLC0415
    return extract, nodes, render_setup, precision


def material(name, phong=None, base_colour=None):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True  # Blender < 5: no node tree until use_nodes
    if base_colour is not None:
        bsdf = mat.node_tree.nodes.get("Principled BSDF")
        bsdf.inputs["Base Color"].default_value = tuple(base_colour) + (1.0,)
    if phong is not None:
        mat["phong"] = dict(use_phong=True, **phong)
    return mat


def camera(scene, location=(0.0, -6.0, 2.5), target=(0.0, 0.0, 0.3), lens=50.0, name="Camera"):
    cam = bpy.data.objects.new(name, bpy.data.cameras.new(name))
    scene.collection.objects.link(cam)
    cam.data.lens = lens
    look_at(cam, location, target)
    scene.camera = cam
    return cam


def look_at(ob, location, target):
    from mathutils import Vector  # noqa: PLC0415

    ob.location = location
    d = Vector(target) - Vector(location)
    ob.rotation_euler = d.to_track_quat("-Z", "Y").to_euler()


def light(scene, kind, name="Lamp", location=(3.0, -4.0, 4.0), target=(0.0, 0.0, 0.0), phong=None, **data):
    bl_type = {"point": "POINT", "directional": "SUN", "spot": "SPOT", "area": "AREA"}[kind]
    ob = bpy.data.objects.new(name, bpy.data.lights.new(name, bl_type))
    scene.collection.objects.link(ob)
    look_at(ob, location, target)
    for k, v in data.items():
        setattr(ob.data, k, v)
    if phong is not None:
        ob.data["phong"] = dict(use_phong=True, **phong)
    return ob


def uv_sphere(name="Sphere", segments=32, rings=16, location=(0.0, 0.0, 0.0), radius=1.0, smooth=True, mat=None):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=radius, location=location)
    ob = bpy.context.object
    ob.name = name
    if smooth:
        for p in ob.data.polygons:
            p.use_smooth = True
    if mat is not None:
        ob.data.materials.append(mat)
    return ob


def plane(name="Ground", size=8.0, location=(0.0, 0.0, -1.0), rotation=(0.0, 0.0, 0.0), mat=None):
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=rotation)
    ob = bpy.context.object
    ob.name = name
    if mat is not None:
        ob.data.materials.append(mat)
    return ob


def ngon(name="Ngon", vertices=6, radius=0.6, location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), mat=None):
    bpy.ops.mesh.primitive_circle_add(vertices=vertices, radius=radius, fill_type="NGON", location=location,
                                      rotation=rotation)
    ob = bpy.context.object
    ob.name = name
    if mat is not None:
        ob.data.materials.append(mat)
    return ob


def set_scene_phong(scene, **values):
    """The scene's ``phong`` group as raw ID properties (the core's names; ``shading`` and ``fog``
    are nested groups, as the add-on stores them)."""
    scene["phong"] = values


# ----------------------------------------------------------------------------- parity scenes
def parity_scene(kind: str, fog: bool, width=96, height=72):
    """The small parity scene: a smooth sphere (Ks, ambient), a mirrored flat cube, a ground plane
    (no specular), a hexagon n-gon and a wall seen from behind, lit by one light of ``kind``."""
    scene = reset()
    scene.render.resolution_x, scene.render.resolution_y = width, height
    camera(scene)
    red = material("Red", dict(ambient=(0.1, 0.02, 0.02), diffuse=(0.8, 0.2, 0.1), specular=(0.5, 0.5, 0.5),
                               emission=(0.0, 0.0, 0.0), shininess=20.0))
    blue = material("Blue", dict(ambient=(0.0, 0.0, 0.05), diffuse=(0.1, 0.3, 0.8), specular=(0.3, 0.3, 0.3),
                                 emission=(0.02, 0.0, 0.0), shininess=5.0))
    grey = material("Grey", dict(ambient=(0.05, 0.05, 0.05), diffuse=(0.6, 0.6, 0.55), specular=(0.0, 0.0, 0.0),
                                 emission=(0.0, 0.0, 0.0), shininess=1.0))
    uv_sphere("Sphere", 32, 16, (-0.6, 0.3, 0.2), 0.9, mat=red)
    bpy.ops.mesh.primitive_cube_add(size=0.9, location=(1.3, -0.4, -0.5))
    cube = bpy.context.object
    cube.name = "MirroredCube"
    cube.scale = (-1.0, 1.0, 1.2)
    cube.rotation_euler = (0.0, 0.0, 0.5)
    cube.data.materials.append(blue)
    plane("Ground", 8.0, (0.0, 0.0, -1.0), mat=grey)
    ngon("Hexagon", 6, 0.5, (0.3, -1.6, -0.2), (math.radians(70), 0.0, 0.2), mat=blue)
    plane("Wall", 1.2, (-1.9, -0.6, 0.0), (math.radians(-80), 0.0, 0.4), mat=grey)  # its back faces the camera
    if kind == "point":
        light(scene, "point", location=(3.0, -4.0, 4.0),
              phong=dict(ambient=(0.05, 0.05, 0.05), diffuse=(1.0, 0.95, 0.9), specular=(1.0, 1.0, 1.0),
                         constant_attenuation=1.0, linear_attenuation=0.05, quadratic_attenuation=0.01))
    elif kind == "directional":
        light(scene, "directional", location=(2.0, -3.0, 5.0), target=(0.0, 0.0, 0.0),
              phong=dict(ambient=(0.0, 0.0, 0.0), diffuse=(0.9, 0.9, 1.0), specular=(0.8, 0.8, 0.8)))
    else:
        light(scene, "spot", location=(-1.0, -4.0, 4.5), target=(0.0, 0.0, -0.5), spot_size=math.radians(50.0),
              spot_blend=0.0,
              phong=dict(ambient=(0.02, 0.02, 0.02), diffuse=(1.2, 1.1, 1.0), specular=(1.0, 1.0, 1.0),
                         constant_attenuation=1.0, linear_attenuation=0.0, quadratic_attenuation=0.02,
                         spot_exponent=8.0))
    fog_mode, fog_distance = FOG_FOR_LIGHT[kind] if fog else ("off", "depth")
    set_scene_phong(scene, use_world_ambient=False, ambient=(0.2, 0.2, 0.2),
                    fog=dict(mode=fog_mode, start=4.0, end=10.0, density=0.12, color=(0.5, 0.6, 0.7),
                             distance=fog_distance))
    return scene


def blender_executable() -> str | None:
    exe = os.environ.get("BLENDER") or None
    if exe:
        return exe
    import shutil  # noqa: PLC0415

    return shutil.which("blender")


HOW_TO_GET_BLENDER = ("no 'blender' executable: install Debian's Blender (apt-get install blender "
                      "python3-numpy) or set BLENDER=/path/to/blender")


def max_abs(a, b, mask):
    return float(np.abs(np.asarray(a, float)[..., :3] - np.asarray(b, float)[..., :3])[mask].max()) if mask.any() else 0.0
