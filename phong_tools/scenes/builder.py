"""The scene builder: an empty Blender file turned into one scene, and saved.

    Stage             one scene being built: cameras, lights, Phong and plain materials, meshes,
                      Geometry Nodes objects (``st.sphere``, ``st.grid``, ``st.light``, ...)
    gn_uv_sphere, gn_grid, gn_fan
                      Geometry Nodes graphs generating big meshes at evaluation time
    grey, look_rotation
    build_scene       build a SceneSpec from nothing and save it compressed as <name>.blend
    generate          build_scene for several scenes, one console line each
    ensure_addon, blender_version

Each scene is built from nothing (``read_factory_settings(use_empty=True)``), so a run is
deterministic and can be repeated. Phong parameters are set through the registered add-on
(``mat.phong.diffuse = ...``, addon/phong_compare) by ``_set_phong``, the one place that knows
the add-on's property groups, so they are stored the way the add-on stores them in the Blender
version that saves the file, and read back with ``schema.read_id`` before saving. The
``plain_*`` scenes set no Phong property at all and go through the default mapping
(docs/blender-mapping.md).

Big meshes are not stored: the benchmark's spheres and the tiny/sliver test meshes are Geometry
Nodes modifiers (UV Sphere / Grid / Mesh Circle nodes) evaluated when the file is extracted or
rendered, so the files stay small. ``bpy`` is imported only when a scene is built.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from phong_core.files import atomic_path

from .layout import ROW_SCALE
from .registry import SceneSpec


def _bpy():
    import bpy  # noqa: PLC0415 - only the build step needs Blender
    return bpy


def blender_version() -> tuple[int, int, int]:
    return tuple(_bpy().app.version)


def ensure_addon() -> None:
    """Register the add-on from the checkout (addon/phong_compare) once per process."""
    bpy = _bpy()
    if hasattr(bpy.types.Material, "phong"):
        return
    import phong_compare  # noqa: PLC0415

    phong_compare.register()


def _schema():
    from phong_compare import schema  # noqa: PLC0415
    return schema


def _set_phong(id_block, kind: str, values: dict) -> None:
    """Set Phong fields on ``id_block.phong`` (the registered group; the scene's ``shading`` and
    ``fog`` are nested dicts, the core's records) and check they read back through
    ``schema.read_id`` (what extraction sees, add-on or not)."""
    schema = _schema()
    _assign(id_block.phong, kind, values, schema)
    _compare(schema.read_id(id_block, kind), values, f"{id_block.name}: phong", kind, schema)


def _assign(group, kind, values, schema):
    fields = dict(schema.fields(kind))
    nested = schema.NESTED.get(kind, {})
    for name, v in values.items():
        if name in nested:
            _assign(getattr(group, name), nested[name], v, schema)
            continue
        if name not in fields:
            raise KeyError(f"{kind} phong has no field {name!r}")
        kind_ = fields[name].kind
        setattr(group, name, v.upper() if kind_ == "choice" else tuple(float(c) for c in v) if kind_ == "rgb" else v)


def _compare(got, values, where, kind, schema):
    fields = dict(schema.fields(kind))
    nested = schema.NESTED.get(kind, {})
    for name, want in values.items():
        if name in nested:
            _compare(got[name], want, f"{where}.{name}", nested[name], schema)
            continue
        g, k = got[name], fields[name].kind
        if k in ("rgb", "numbers"):
            want = tuple(float(c) for c in want)
            same = len(g) == len(want) and all(abs(a - b) <= 1e-6 * max(1.0, abs(b)) for a, b in zip(g, want))
        elif k == "number":
            same = abs(g - want) <= 1e-6 * max(1.0, abs(want))
        else:
            same = g == want
        if not same:
            raise RuntimeError(f"{where}.{name} reads back as {g!r}, set {want!r}")


def grey(v) -> tuple[float, float, float]:
    return (float(v),) * 3 if not isinstance(v, (tuple, list)) else tuple(float(c) for c in v)


def look_rotation(direction, up_axis="Y"):
    """Euler rotation turning an object's -Z toward ``direction`` (cameras, lights)."""
    from mathutils import Vector  # noqa: PLC0415

    return Vector(direction).to_track_quat("-Z", up_axis).to_euler()


class Stage:
    """One scene being built: an empty file, then cameras, lights, materials and objects."""

    def __init__(self, spec: SceneSpec):
        bpy = _bpy()
        bpy.ops.wm.read_factory_settings(use_empty=True)
        ensure_addon()
        self.bpy = bpy
        self.spec = spec
        sc = self.sc = bpy.context.scene
        sc.name = spec.name
        r = sc.render
        r.resolution_x, r.resolution_y = spec.resolution
        r.resolution_percentage = 100
        r.engine = "CYCLES"
        self.meshes: dict = {}
        self.world((0.0, 0.0, 0.0))

    # ---------------------------------------------------------------- scene-wide settings
    def world(self, colour, strength=1.0):
        w = self.sc.world or self.bpy.data.worlds.new("World")
        self.sc.world = w
        w.color = grey(colour)
        if w.node_tree is None:
            w.use_nodes = True
        bg = next(n for n in w.node_tree.nodes if n.type == "BACKGROUND")
        bg.inputs["Color"].default_value = (*grey(colour), 1.0)
        bg.inputs["Strength"].default_value = float(strength)
        return w

    def phong(self, **values):
        """Scene phong settings; 'ambient' (a number or RGB) also turns world ambient off."""
        if "ambient" in values:
            values["ambient"] = grey(values["ambient"])
            values.setdefault("use_world_ambient", False)
        _set_phong(self.sc, "scene", values)

    # ---------------------------------------------------------------- cameras
    def _camera(self, name, location, rotation):
        bpy = self.bpy
        cam = bpy.data.objects.new(name, bpy.data.cameras.new(name))
        self.sc.collection.objects.link(cam)
        cam.location = location
        cam.rotation_euler = rotation
        self.sc.camera = cam
        cam.data.sensor_width = 36.0
        cam.data.sensor_fit = "AUTO"
        return cam

    def perspective(self, eye, target, lens=50.0, clip=(0.1, 100.0)):
        d = [t - e for t, e in zip(target, eye)]
        cam = self._camera("Camera", eye, look_rotation(d))
        cam.data.type = "PERSP"
        cam.data.lens = lens
        cam.data.clip_start, cam.data.clip_end = clip
        return cam

    def ortho_front(self, scale=ROW_SCALE, distance=10.0):
        """The row camera: at (0, -distance, 0) looking along +Y."""
        cam = self._camera("Camera", (0.0, -distance, 0.0), (math.pi / 2, 0.0, 0.0))
        cam.data.type = "ORTHO"
        cam.data.ortho_scale = scale
        cam.data.clip_start, cam.data.clip_end = 0.1, 100.0
        return cam

    def ortho_top(self, scale, height=10.0):
        cam = self._camera("Camera", (0.0, 0.0, height), (0.0, 0.0, 0.0))
        cam.data.type = "ORTHO"
        cam.data.ortho_scale = scale
        cam.data.clip_start, cam.data.clip_end = 0.1, 100.0
        return cam

    # ---------------------------------------------------------------- lights
    def light(self, kind, name, location=(0.0, 0.0, 0.0), *, direction=None, target=None, phong=None,
              energy=None, colour=(1.0, 1.0, 1.0), spot_deg=None, spot_blend=0.0):
        """A light. ``kind`` point|directional|spot (Blender POINT, SUN, SPOT); it shines along
        ``direction`` (the way light travels, Blender's -Z) or toward ``target``. ``phong``: the
        OpenGL parameters (use_phong is set), or None for a plain Blender light. ``spot_deg`` is
        the GL cutoff (half of Blender's spot_size)."""
        bpy = self.bpy
        data = bpy.data.lights.new(name, {"point": "POINT", "directional": "SUN", "spot": "SPOT"}[kind])
        ob = bpy.data.objects.new(name, data)
        self.sc.collection.objects.link(ob)
        ob.location = location
        if target is not None:
            direction = [t - p for t, p in zip(target, location)]
        if direction is not None:
            ob.rotation_euler = look_rotation(direction)
        if kind == "spot":
            data.spot_size = math.radians(2.0 * (spot_deg if spot_deg is not None else 22.5))
            data.spot_blend = spot_blend
        if hasattr(data, "shadow_soft_size"):
            data.shadow_soft_size = 0.0
        if phong is not None:
            vals = {"use_phong": True}
            for k, v in phong.items():
                vals[k] = grey(v) if k in ("ambient", "diffuse", "specular") else v
            _set_phong(data, "light", vals)
            d = vals.get("diffuse", (1.0, 1.0, 1.0))
            peak = max(max(d), 1e-6)
            data.color = tuple(c / peak for c in d)  # the viewport/Blender look follows Isd
            data.energy = energy if energy is not None else (3.0 * peak if kind == "directional" else 1000.0 * peak)
        else:
            data.color = grey(colour)
            data.energy = energy if energy is not None else (3.0 if kind == "directional" else 1000.0)
        return ob

    # ---------------------------------------------------------------- materials
    def material(self, name, ka=0.0, kd=0.8, ks=0.0, n=20.0, ke=0.0):
        """A Phong material (use_phong True) whose Blender look (Principled base colour) is Kd."""
        mat = self._new_material(name, kd)
        _set_phong(mat, "material", {"use_phong": True, "ambient": grey(ka), "diffuse": grey(kd),
                                     "specular": grey(ks), "emission": grey(ke), "shininess": float(n)})
        return mat

    def toon(self, mat, bands: int, edges) -> None:
        """Toon bands of a material (used where the scene's shading has toon on)."""
        _set_phong(mat, "material", {"toon_bands": int(bands), "toon_edges": tuple(float(e) for e in edges)})

    def _new_material(self, name, base):
        mat = self.bpy.data.materials.new(name)
        mat.diffuse_color = (*grey(base), 1.0)
        if mat.node_tree is None:  # Blender < 5: no node tree until use_nodes
            mat.use_nodes = True
        bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
        if bsdf is not None:
            bsdf.inputs["Base Color"].default_value = (*grey(base), 1.0)
        return mat

    def principled(self, name, base, metallic=0.0, roughness=0.5):
        """A plain Blender material: Principled BSDF, no Phong properties."""
        mat = self._new_material(name, base)
        bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
        bsdf.inputs["Metallic"].default_value = float(metallic)
        bsdf.inputs["Roughness"].default_value = float(roughness)
        return mat

    def shader_material(self, name, kind, colour, strength=1.0):
        """A plain material whose surface is a Diffuse BSDF or an Emission shader."""
        mat = self._new_material(name, colour)
        tree = mat.node_tree
        for n in list(tree.nodes):
            if n.type == "BSDF_PRINCIPLED":
                tree.nodes.remove(n)
        out = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL")
        node = tree.nodes.new("ShaderNodeBsdfDiffuse" if kind == "diffuse" else "ShaderNodeEmission")
        node.inputs["Color"].default_value = (*grey(colour), 1.0)
        if kind == "emission":
            node.inputs["Strength"].default_value = float(strength)
        tree.links.new(node.outputs[0], out.inputs["Surface"])
        return mat

    # ---------------------------------------------------------------- meshes
    def mesh(self, key, make):
        """A mesh datablock shared by every object that asks for the same ``key``."""
        if key not in self.meshes:
            self.meshes[key] = make()
        return self.meshes[key]

    def _bmesh_mesh(self, name, fill, smooth):
        import bmesh  # noqa: PLC0415

        bm = bmesh.new()
        fill(bm, bmesh)
        for f in bm.faces:
            f.smooth = smooth
        me = self.bpy.data.meshes.new(name)
        bm.to_mesh(me)
        bm.free()
        me.update()
        return me

    def cube_mesh(self, size=1.0):
        return self.mesh(("cube", size), lambda: self._bmesh_mesh(
            "Cube", lambda bm, b: b.ops.create_cube(bm, size=size), False))

    def cone_mesh(self, segments=32, r1=1.0, r2=0.0, depth=2.0, caps=True, smooth=True):
        def make():
            return self._bmesh_mesh("Cone" if caps else "Tube", lambda bm, b: b.ops.create_cone(
                bm, cap_ends=caps, cap_tris=False, segments=segments, radius1=r1, radius2=r2, depth=depth), smooth)
        return self.mesh(("cone", segments, r1, r2, depth, caps, smooth), make)

    def pydata_mesh(self, name, verts, faces, smooth=False):
        me = self.bpy.data.meshes.new(name)
        me.from_pydata([tuple(map(float, v)) for v in verts], [], [tuple(f) for f in faces])
        me.polygons.foreach_set("use_smooth", [smooth] * len(me.polygons))
        me.update()
        return me

    def obj(self, name, mesh, material, location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)):
        """An object using ``mesh``; its material is linked to the object, so objects can
        share one mesh and still differ in material."""
        bpy = self.bpy
        ob = bpy.data.objects.new(name, mesh)
        self.sc.collection.objects.link(ob)
        ob.location, ob.rotation_euler, ob.scale = location, rotation, scale
        if len(mesh.materials) == 0:
            mesh.materials.append(material)
        slot = ob.material_slots[0]
        slot.link = "OBJECT"
        slot.material = material
        return ob

    def geometry_nodes(self, name, build):
        """A Geometry Nodes group with one Geometry output; ``build(tree)`` returns the socket."""
        tree = self.bpy.data.node_groups.new(name, "GeometryNodeTree")
        if hasattr(tree, "interface"):  # Blender 4.0+
            tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
        else:
            tree.outputs.new("NodeSocketGeometry", "Geometry")
        out = tree.nodes.new("NodeGroupOutput")
        tree.links.new(build(tree), out.inputs[0])
        return tree

    def gn_obj(self, name, tree, material, location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)):
        """An object whose mesh is made at evaluation time by the node group ``tree``."""
        me = self.bpy.data.meshes.new(f"{name}_base")  # empty: nothing big is stored
        ob = self.obj(name, me, material, location, rotation, scale)
        mod = ob.modifiers.new("Generate", "NODES")
        mod.node_group = tree
        return ob

    def node_group(self, key, name, build):
        """A Geometry Nodes group shared by every object that asks for the same ``key``."""
        if key not in self.meshes:
            self.meshes[key] = self.geometry_nodes(name, build)
        return self.meshes[key]

    def sphere(self, name, material, location=(0.0, 0.0, 0.0), segments=64, rings=32, radius=1.0,
               scale=(1.0, 1.0, 1.0)):
        """A smooth UV sphere (Blender's topology) generated by Geometry Nodes."""
        tree = self.node_group(("gn-sphere", segments, rings, radius), f"UVSphere{segments}x{rings}",
                               lambda t: gn_uv_sphere(t, segments, rings, radius))
        return self.gn_obj(name, tree, material, location, scale=scale)

    def grid(self, name, material, size_x, size_y, cells_x, cells_y, location=(0.0, 0.0, 0.0)):
        """A flat grid in the XY plane (normal +Z), generated by Geometry Nodes."""
        tree = self.node_group(("gn-grid", size_x, size_y, cells_x, cells_y), f"Grid{cells_x}x{cells_y}",
                               lambda t: gn_grid(t, size_x, size_y, cells_x + 1, cells_y + 1))
        return self.gn_obj(name, tree, material, location)

    def monkey(self, name, material, location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), size=2.0, smooth=True):
        bpy = self.bpy
        bpy.ops.mesh.primitive_monkey_add(size=size, location=location, rotation=rotation)
        ob = bpy.context.object
        ob.name = ob.data.name = name
        ob.data.polygons.foreach_set("use_smooth", [smooth] * len(ob.data.polygons))
        ob.data.update()
        ob.data.materials.append(material)
        return ob


def gn_uv_sphere(tree, segments, rings, radius=1.0):
    """[UV Sphere] => [Set Shade Smooth]"""
    sph = tree.nodes.new("GeometryNodeMeshUVSphere")
    sph.inputs["Segments"].default_value = segments
    sph.inputs["Rings"].default_value = rings
    sph.inputs["Radius"].default_value = radius
    smooth = tree.nodes.new("GeometryNodeSetShadeSmooth")
    tree.links.new(sph.outputs["Mesh"], smooth.inputs["Geometry"])
    return smooth.outputs["Geometry"]


def gn_grid(tree, size_x, size_y, verts_x, verts_y):
    """[Grid] (XY plane, normal +Z)"""
    g = tree.nodes.new("GeometryNodeMeshGrid")
    g.inputs["Size X"].default_value = size_x
    g.inputs["Size Y"].default_value = size_y
    g.inputs["Vertices X"].default_value = verts_x
    g.inputs["Vertices Y"].default_value = verts_y
    return g.outputs["Mesh"]


def gn_fan(tree, vertices, radius):
    """[Mesh Circle, fill Triangle Fan] (XY plane, normal +Z): ``vertices`` slivers."""
    c = tree.nodes.new("GeometryNodeMeshCircle")
    c.fill_type = "TRIANGLE_FAN"
    c.inputs["Vertices"].default_value = vertices
    c.inputs["Radius"].default_value = radius
    return c.outputs["Mesh"]


def build_scene(spec: SceneSpec, out_dir: Path) -> Path:
    """Build ``spec`` from an empty file and save it compressed as out_dir/<name>.blend."""
    bpy = _bpy()
    st = Stage(spec)
    spec.build(st)
    if st.sc.camera is None:
        raise RuntimeError(f"{spec.name}: no camera")
    if spec.group != "plain":
        _check_stored(st.sc)
    out_dir.mkdir(parents=True, exist_ok=True)
    final = out_dir / f"{spec.name}.blend"
    with atomic_path(final) as tmp:
        try:
            bpy.ops.wm.save_as_mainfile(filepath=tmp, compress=True, check_existing=False)
        finally:
            Path(tmp + "1").unlink(missing_ok=True)  # Blender's backup of the (empty) file it overwrote
    return final


def _check_stored(sc) -> None:
    """Every Phong material and light reads back through schema.read_id (no add-on needed)."""
    schema = _schema()
    if not schema.read_id(sc, "scene") or schema.stored(sc) is None:
        raise RuntimeError(f"{sc.name}: the scene's phong settings are not stored")
    for ob in sc.objects:
        if ob.type == "LIGHT" and not schema.read_id(ob.data, "light")["use_phong"]:
            raise RuntimeError(f"{sc.name}: light {ob.name} has no Phong parameters")
        for slot in getattr(ob, "material_slots", ()):
            if slot.material is not None and not schema.read_id(slot.material, "material")["use_phong"]:
                raise RuntimeError(f"{sc.name}: material {slot.material.name} has no Phong parameters")


def generate(specs, out_dir: Path) -> list[Path]:
    paths = []
    for spec in specs:
        t0 = time.perf_counter()
        try:
            paths.append(build_scene(spec, out_dir))
        except Exception as e:  # noqa: BLE001 - name the scene, keep the message on one line
            raise SystemExit(f"error: building scene {spec.name} failed: {type(e).__name__}: {e}") from None
        print(f"  {spec.name}.blend  {paths[-1].stat().st_size / 1024:.0f} KiB  {time.perf_counter() - t0:.2f} s",
              flush=True)
    return paths
