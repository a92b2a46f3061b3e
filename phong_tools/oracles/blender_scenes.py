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
AREA_LIGHTS = {"area_square": ("SQUARE", 2.0, 2.0), "area_rectangle": ("RECTANGLE", 3.0, 1.0),
               "area_disk": ("DISK", 2.5, 2.5), "area_ellipse": ("ELLIPSE", 1.0, 3.0)}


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
    elif kind.startswith("area"):  # area_square, area_rectangle, area_disk, area_ellipse: the default mapping
        shape, size, size_y = AREA_LIGHTS[kind]
        light(scene, "area", location=(2.5, -3.0, 4.0), target=(0.0, 0.0, 0.0), shape=shape, size=size,
              size_y=size_y, energy=600.0, color=(1.0, 0.95, 0.9))
    else:
        light(scene, "spot", location=(-1.0, -4.0, 4.5), target=(0.0, 0.0, -0.5), spot_size=math.radians(50.0),
              spot_blend=0.0,
              phong=dict(ambient=(0.02, 0.02, 0.02), diffuse=(1.2, 1.1, 1.0), specular=(1.0, 1.0, 1.0),
                         constant_attenuation=1.0, linear_attenuation=0.0, quadratic_attenuation=0.02,
                         spot_exponent=8.0))
    fog_mode, fog_distance = FOG_FOR_LIGHT.get(kind, ("linear", "euclidean")) if fog else ("off", "depth")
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


# ----------------------------------------------------------------------------- instances
INSTANCE_KINDS = ("collection", "nested", "gn_points", "linked", "single")  # and each "<kind>_skewed"


def _lit_stage(scene, width, height):
    """Camera, ground, a point light and the scene's Phong settings shared by the instance scenes."""
    scene.render.resolution_x, scene.render.resolution_y = width, height
    camera(scene)
    grey = material("Grey", dict(ambient=(0.05, 0.05, 0.05), diffuse=(0.6, 0.6, 0.55), specular=(0.0, 0.0, 0.0),
                                 emission=(0.0, 0.0, 0.0), shininess=1.0))
    plane("Ground", 8.0, (0.0, 0.0, -1.0), mat=grey)
    light(scene, "point", location=(3.0, -4.0, 4.0),
          phong=dict(ambient=(0.05, 0.05, 0.05), diffuse=(1.0, 0.95, 0.9), specular=(1.0, 1.0, 1.0),
                     constant_attenuation=1.0, linear_attenuation=0.05, quadratic_attenuation=0.01))
    set_scene_phong(scene, use_world_ambient=False, ambient=(0.2, 0.2, 0.2))
    red = material("Red", dict(ambient=(0.1, 0.02, 0.02), diffuse=(0.8, 0.2, 0.1), specular=(0.5, 0.5, 0.5),
                               emission=(0.0, 0.0, 0.0), shininess=20.0))
    blue = material("Blue", dict(ambient=(0.0, 0.0, 0.05), diffuse=(0.1, 0.3, 0.8), specular=(0.3, 0.3, 0.3),
                                 emission=(0.02, 0.0, 0.0), shininess=5.0))
    return red, blue


def _collection(name, objects):
    coll = bpy.data.collections.new(name)
    for ob in objects:
        for c in list(ob.users_collection):
            c.objects.unlink(ob)
        coll.objects.link(ob)
    return coll


def _instancer(scene, name, coll, location, rotation=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0), parent_coll=None):
    ob = bpy.data.objects.new(name, None)
    ob.instance_type = "COLLECTION"
    ob.instance_collection = coll
    ob.location, ob.rotation_euler, ob.scale = location, rotation, scale
    (parent_coll or scene.collection).objects.link(ob)
    return ob


def instance_scene(kind: str, width=96, height=72):
    """Instances the extraction realizes: 'collection' (a collection of a smooth sphere and a
    non-uniformly scaled cube instanced twice with rotations, a uniform and a mirrored scale),
    'linked' (one smooth sphere mesh used by two objects), 'single' (a sphere object alone), and
    each '<kind>_skewed', where a smooth instance (or object) has a non-uniform scale
    (Mesh.weighted_normals, docs/blender-parity.md section 9), 'nested' (instances of
    instances: a collection holding an instance of another collection, instanced itself), and
    'gn_points' (Geometry Nodes: ico spheres with Set Material instanced on the points of a line,
    rotated and scaled, and those instances instanced again on a second line)."""
    scene = reset()
    red, blue = _lit_stage(scene, width, height)
    skewed = kind.endswith("_skewed")  # smooth instances with a non-uniform scale (Mesh.weighted_normals)
    kind = kind.removesuffix("_skewed")
    if kind in ("linked", "single"):  # a smooth sphere's mesh used by two objects, or by one
        a = uv_sphere("BallA", 16, 8, (-0.9, 0.0, 0.0), 0.6, mat=red)
        a.scale = (1.0, 1.4, 0.7) if skewed else (1.1, 1.1, 1.1)
        if kind == "linked":
            b = bpy.data.objects.new("BallB", a.data)
            scene.collection.objects.link(b)
            b.location, b.rotation_euler = (0.9, -0.5, 0.1), (0.3, 0.0, 0.5)
            b.scale = (0.8, 0.8, 1.2) if skewed else (0.9, 0.9, 0.9)
        return scene
    if kind == "collection":
        sphere = uv_sphere("PropSphere", 16, 8, (0.0, 0.0, 0.0), 0.5, mat=red)
        bpy.ops.mesh.primitive_cube_add(size=0.6, location=(0.9, 0.0, 0.0))
        cube = bpy.context.object
        cube.name = "PropCube"
        cube.data.materials.append(blue)
        cube.scale = (1.0, 1.5, 0.7)  # flat faces: a non-uniform scale keeps their normals' directions exact
        props = _collection("Props", [sphere, cube])
        _instancer(scene, "PropsA", props, (-1.2, 0.2, -0.3), (0.0, 0.0, 0.4), (1.0, 1.3, 0.8) if skewed else (1.2, 1.2, 1.2))
        _instancer(scene, "PropsB", props, (0.6, -0.8, -0.2), (0.3, 0.0, -0.6), (-0.9, 0.9, 0.9))
    elif kind == "nested":
        bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0.0, 0.0, 0.3))
        cube = bpy.context.object
        cube.name = "InnerCube"
        cube.data.materials.append(blue)
        inner = _collection("Inner", [cube])
        ball = uv_sphere("OuterBall", 16, 8, (0.0, 0.0, 0.0), 0.45, mat=red)
        outer = _collection("Outer", [ball])
        _instancer(scene, "InnerInOuter", inner, (0.8, 0.0, 0.0), (0.0, 0.5, 0.3), (1.2, 1.0, 1.0), parent_coll=outer)
        _instancer(scene, "OuterA", outer, (-1.0, 0.0, -0.4), (0.0, 0.0, 0.7))
        _instancer(scene, "OuterB", outer, (0.9, -1.0, -0.5), (0.0, 0.0, -0.4), (0.8, 0.8, 1.1) if skewed else (0.85, 0.85, 0.85))
    elif kind == "gn_points":
        bpy.ops.mesh.primitive_plane_add(size=0.2, location=(-1.2, 0.0, -0.4))
        host = bpy.context.object
        host.name = "Scatter"
        host.data.materials.append(blue)
        host.modifiers.new("Scatter", "NODES").node_group = _scatter_tree(red)
    else:
        raise ValueError(f"instance scene {kind!r} is not one of {', '.join(INSTANCE_KINDS)}")
    return scene


def _scatter_tree(mat):
    """Ico spheres (Set Material ``mat``) on the 3 points of a line, rotated and scaled, then that
    row instanced on 2 points of another line (instances of instances)."""
    tree = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    if hasattr(tree, "is_modifier"):
        tree.is_modifier = True
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    n = tree.nodes
    gin, gout = n.new("NodeGroupInput"), n.new("NodeGroupOutput")
    ico = n.new("GeometryNodeMeshIcoSphere")
    ico.inputs["Radius"].default_value = 0.3
    ico.inputs["Subdivisions"].default_value = 2
    setmat = n.new("GeometryNodeSetMaterial")
    setmat.inputs["Material"].default_value = mat
    tree.links.new(ico.outputs["Mesh"], setmat.inputs["Geometry"])

    def line(count, offset):
        ln = n.new("GeometryNodeMeshLine")
        ln.inputs["Count"].default_value = count
        ln.inputs["Offset"].default_value = offset
        pts = n.new("GeometryNodeMeshToPoints")
        tree.links.new(ln.outputs["Mesh"], pts.inputs["Mesh"])
        return pts.outputs["Points"]

    row = n.new("GeometryNodeInstanceOnPoints")
    tree.links.new(line(3, (0.8, 0.0, 0.0)), row.inputs["Points"])
    tree.links.new(setmat.outputs["Geometry"], row.inputs["Instance"])
    row.inputs["Rotation"].default_value = (0.3, 0.0, 0.5)
    row.inputs["Scale"].default_value = (1.0, 1.0, 1.4)
    rows = n.new("GeometryNodeInstanceOnPoints")
    tree.links.new(line(2, (0.4, -1.0, 0.3)), rows.inputs["Points"])
    tree.links.new(row.outputs["Instances"], rows.inputs["Instance"])
    rows.inputs["Scale"].default_value = (0.9, 0.9, 0.9)
    join = n.new("GeometryNodeJoinGeometry")
    tree.links.new(rows.outputs["Instances"], join.inputs["Geometry"])
    tree.links.new(gin.outputs[0], join.inputs["Geometry"])
    tree.links.new(join.outputs["Geometry"], gout.inputs[0])
    return tree


# ----------------------------------------------------------------------------- textures
def write_test_image(path, width=8, height=6, float_image=False, seed=3):
    """A small image of random colours (OpenImageIO): 8-bit PNG, or a float EXR (linear values
    above 1 too). Returns the pixels as written, (H, W, 3), top row first."""
    import OpenImageIO as oiio  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    px = rng.random((height, width, 3)).astype(np.float32)
    if float_image:
        px *= 1.5
    else:
        px = np.round(px * 255.0) / 255.0
    spec = oiio.ImageSpec(width, height, 3, oiio.FLOAT if float_image else oiio.UINT8)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), spec)
    out.write_image(px)
    out.close()
    return px


def texture_scene(image_path, interpolation="Linear", extension="REPEAT", color_space="sRGB", socket="Base Color",
                  uv_range=(-0.4, 1.6), width=96, height=72):
    """A ground plane and a UV sphere whose material's ``socket`` (Principled 'Base Color' or
    'Emission Color', or 'Diffuse' for a Diffuse BSDF's Color) is an Image Texture of
    ``image_path`` (None: an Image Texture without image; a path that does not exist: a missing
    file), lit by the parity scene's point light. The plane's UVs span ``uv_range`` (the
    extension shows outside [0, 1]); the sphere has Blender's own UV seams."""
    scene = reset()
    scene.render.resolution_x, scene.render.resolution_y = width, height
    camera(scene)
    mat = bpy.data.materials.new("Textured")
    if mat.node_tree is None:
        mat.use_nodes = True
    tree = mat.node_tree
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.interpolation, tex.extension = interpolation, extension
    if image_path is not None:
        img = bpy.data.images.load(str(image_path), check_existing=False) if os.path.exists(image_path) else None
        if img is None:  # a missing file, as a moved texture leaves it
            img = bpy.data.images.new("Missing", 4, 4)
            img.source, img.filepath = "FILE", str(image_path)
        img.colorspace_settings.name = color_space
        tex.image = img
    if socket == "Diffuse":
        tree.nodes.remove(tree.nodes["Principled BSDF"])
        bsdf = tree.nodes.new("ShaderNodeBsdfDiffuse")
        bsdf.inputs["Roughness"].default_value = 0.0
        out = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL")
        tree.links.new(bsdf.outputs[0], out.inputs["Surface"])
        tree.links.new(tex.outputs["Color"], bsdf.inputs["Color"])
    else:
        bsdf = tree.nodes["Principled BSDF"]
        bsdf.inputs["Roughness"].default_value = 0.6
        if socket != "Base Color":
            bsdf.inputs["Emission Strength"].default_value = 0.3
        tree.links.new(tex.outputs["Color"], bsdf.inputs[socket])
    uv_sphere("Sphere", 24, 12, (-0.6, 0.3, 0.2), 0.9, mat=mat)
    ground = plane("Ground", 5.0, (0.0, 0.0, -1.0), mat=mat)
    lo, hi = uv_range
    uv = ground.data.uv_layers.active.data
    for loop in ground.data.loops:
        co = ground.data.vertices[loop.vertex_index].co
        uv[loop.index].uv = (lo + (hi - lo) * (co.x / 5.0 + 0.5), lo + (hi - lo) * (co.y / 5.0 + 0.5))
    light(scene, "point", location=(3.0, -4.0, 4.0), energy=800.0)
    set_scene_phong(scene, use_world_ambient=False, ambient=(0.1, 0.1, 0.1))
    return scene
