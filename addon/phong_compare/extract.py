"""Extraction: a Blender scene -> a core scene (``phong_core.Scene``), exactly as Blender renders it.

API (pipeline.py calls it: ``pipeline.extract`` and ``pipeline.extract_file``):

    extract_scene(bl_scene, depsgraph=None, *, shading=None, mesh_cache=None, viewport=False) -> (Scene, skipped)
    ExtractionError                       one-line message naming the problem (a ValueError)
    MeshCache                             mesh records kept between extractions (the render
                                          engine's viewport: an object is read again only when
                                          it changed)

``skipped`` is a list of (name, reason) for everything left out of the core scene or only
approximated: objects hidden or disabled in renders, not meshes, without faces, outside the
view, invisible to camera rays; disabled lights and light portals; area lights, which are
rendered as a grid of spot lights (``_area_light``: an approximation, named in the list; the
Phong node setup only ever uses the extracted lights, so both sides still agree); materials
mapped with a fallback.

What is read (docs/blender-mapping.md has the full table):
- Geometry from the evaluated depsgraph. With ``depsgraph=None`` the scene is evaluated the
  way a render evaluates it (a render-mode depsgraph, obtained from a one-shot RenderEngine:
  hide_render, render modifier levels, render-only objects); pass a depsgraph to use it as is
  (e.g. the viewport one: what the viewport shows). Blender's own loop triangles and corner
  normals (``Mesh.corner_normals`` in 4.1+, ``calc_normals_split`` loop normals in 3.x) are
  used, never recomputed; ``polygon_index`` records each triangle's polygon (n-gons).
- World transforms, negative scale included: positions p_world = M p, normals by the inverse
  transpose of M, and the winding reversed when det(M) < 0 so triangles stay CCW from the front.
- The scene camera (perspective or orthographic: lens, sensor, fit, shift, clip, ortho scale),
  resolution with percentage, pixel aspect.
- Materials actually used by the extracted faces; Phong values from the ``phong`` property
  group (``schema.read_id``: raw ID properties, so the add-on need not be registered), or the
  default mapping (mapping.py) where ``use_phong`` is False.
- Image Texture nodes on Base Color, a Diffuse BSDF's Color or an emission colour: textures of the
  core scene (``_image_texture``: pixels read with OpenImageIO in the image's colour space; a
  missing image magenta, as Blender draws it) and the render UV map per corner (``Mesh.uvs``).
- Lights enabled in renders; ``use_phong`` values or the mapping from power and colour; area
  lights as a grid of spot lights (``_area_light``).
- World colour (global ambient and background), fog and shading options from the scene's
  ``phong`` group, and the file's working colour space (``bpy.data.colorspace.working_space``
  in Blender 5, 'Linear Rec.709' before).

Runs in Blender 3.4 (Debian, Python 3.11) to 5.x; needs numpy only.
"""

from __future__ import annotations

import math
from dataclasses import replace

import bpy
import numpy as np

from . import mapping, schema, unmodelled
from .core import module as core_module
from .core import pc

scenefile = core_module("scenefile")
texture_mod = core_module("texture")
camera_mod = core_module("camera")

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}
NO_MATERIAL = "(no material)"


class ExtractionError(ValueError):
    """The scene cannot be extracted; the message is one line naming the problem."""


# ----------------------------------------------------------------------------- public API
def extract_scene(bl_scene, depsgraph=None, *, shading=None, mapping_only=False, mesh_cache=None,
                  viewport=False, engine=None, shader_textures=True):
    """Extract ``bl_scene`` into a core Scene. Returns (scene, skipped).

    ``mapping_only``: ignore the Phong properties of materials and lights (``use_phong``) and
    take the default mapping from Blender's own data everywhere: the Phong model that stands
    for what Blender itself renders (the native comparison).
    ``shading``: None (the scene's ``phong.shading.mode``), a mode name ('flat', 'gouraud',
    'phong'), a dict of ``phong_core.Shading`` fields, or a ``Shading``.
    ``mesh_cache``: a ``MeshCache``; object instances whose world matrix it has seen and that
    were not ``forget``-ed since are not read from Blender again.
    ``viewport``: for a 3D View's own view (``depsgraph`` required): no mesh is left out for
    lying outside the scene camera's view, and a scene without a camera gets a placeholder
    one (the caller puts the view's camera in its place).
    ``engine``: 'cycles' or 'eevee', the engine the core image is compared with: its sRGB
    textures are sampled as that engine does (phong_core.texture.for_engine; ``shader_textures``
    False where Geometry Nodes read them, as the Gouraud and flat node setups do); None keeps
    Cycles' order.
    """
    if engine is not None:
        from phong_core import texture as texture_core  # noqa: PLC0415

        scene, skipped = extract_scene(bl_scene, depsgraph, shading=shading, mapping_only=mapping_only,
                                       mesh_cache=mesh_cache, viewport=viewport)
        scene = texture_core.for_engine(scene, engine, shader_textures)
        if _is_eevee(engine) and shader_textures:
            skipped = skipped + eevee_texture_notes(scene)
        return scene, skipped
    if bl_scene is None:
        raise ExtractionError("no scene to extract")
    if viewport:
        if depsgraph is None:
            raise ExtractionError("a viewport extraction needs the viewport's depsgraph")
        return _extract(bl_scene, depsgraph, shading, mapping_only, mesh_cache, viewport=True)
    cam_ob = bl_scene.camera
    if cam_ob is None:
        raise ExtractionError(f"scene '{bl_scene.name}' has no active camera: add one and make it active")
    if cam_ob.type != "CAMERA":
        raise ExtractionError(f"scene '{bl_scene.name}': the active camera '{cam_ob.name}' is a {cam_ob.type}, not a camera")
    if depsgraph is not None:
        return _extract(bl_scene, depsgraph, shading, mapping_only, mesh_cache)
    return _with_render_depsgraph(bl_scene, lambda dg: _extract(bl_scene, dg, shading, mapping_only, mesh_cache))


def _is_eevee(engine: str) -> bool:
    return str(engine).strip().upper() in ("EEVEE", "BLENDER_EEVEE", "BLENDER_EEVEE_NEXT")


# what EEVEE's shaders do with a filtered image that the core does not (measured on Mesa's
# llvmpipe, tests/blender/test_blender_textures_eevee.py)
EEVEE_FILTER_NOTE = ("EEVEE samples a Linear or Cubic image through its GPU's mipmapped anisotropic sampler, "
                     "the core at full resolution as Cycles does: the same where the image is magnified on a GPU "
                     "whose anisotropic filter is bilinear there; Mesa's llvmpipe filters with an elliptical "
                     "Gaussian (EWA) a texel wide or more (measured up to 0.10 off), and minified images read "
                     "coarser mipmaps on any GPU: an approximation")


def eevee_texture_notes(scene) -> list[tuple[str, str]]:
    """The notes of ``scene``'s textures that EEVEE filters otherwise than the core."""
    return [(t.source or t.name, EEVEE_FILTER_NOTE) for t in scene.textures
            if t.interpolation != "Closest" and t.pixels.shape[0] * t.pixels.shape[1] > 1]


class MeshCache:
    """Mesh records of the object instances of successive extractions, by (object, instance
    label, world matrix): an instance is read from Blender (``Object.to_mesh``) only when its
    matrix is new or its object was ``forget``-ed (its geometry changed). The records keep their
    arrays, so a renderer can tell unchanged meshes by identity (phong_core Renderer.with_scene).
    Records not used by the last extraction are dropped at the start of the next one."""

    def __init__(self):
        self.records: dict = {}
        self.used: set = set()
        self.reads = 0  # instances read from Blender, in all

    def begin(self) -> None:
        self.records = {k: v for k, v in self.records.items() if k in self.used}
        self.used = set()

    def get(self, ob, M, label, shared=False):
        key = (ob.original.name, label, M.tobytes(), shared)
        self.used.add(key)
        if key not in self.records:
            self.records[key] = _mesh(ob, M, label, shared)
            self.reads += 1
        return self.records[key]

    def forget(self, names) -> None:
        """Read the instances of the objects ``names`` again next time."""
        names = set(names)
        self.records = {k: v for k, v in self.records.items() if k[0] not in names}


# ----------------------------------------------------------------------------- render depsgraph
class _Grab:
    """Result channel between the one-shot RenderEngine and the caller."""

    fn = None
    result = None
    error = None
    calls = 0


class PHONG_RE_extract(bpy.types.RenderEngine):
    """A RenderEngine that renders nothing: Blender hands it the render-mode depsgraph."""

    bl_idname = "PHONG_COMPARE_EXTRACT"
    bl_label = "Phong Compare extraction"
    bl_use_postprocess = False
    bl_use_preview = False

    def render(self, depsgraph):
        _Grab.calls += 1
        if _Grab.calls > 1:  # one view layer / view is enough
            return
        try:
            _Grab.result = _Grab.fn(depsgraph)
        except BaseException as e:  # noqa: BLE001 - Blender would swallow it: carry it out
            _Grab.error = e


def _with_render_depsgraph(bl_scene, fn):
    """Call ``fn(depsgraph)`` with the depsgraph Blender builds for a render of ``bl_scene``.

    Side effect: Blender's 'Render Result' image becomes this (empty) render."""
    if _Grab.fn is not None:
        raise ExtractionError("extract_scene is already running (called from inside an extraction?)")
    bpy.utils.register_class(PHONG_RE_extract)
    r = bl_scene.render
    saved = {"engine": r.engine, "use_compositing": r.use_compositing, "use_sequencer": r.use_sequencer,
             "use_single_layer": r.use_single_layer}
    _Grab.fn, _Grab.result, _Grab.error, _Grab.calls = fn, None, None, 0
    try:
        r.engine = PHONG_RE_extract.bl_idname
        r.use_compositing = False
        r.use_sequencer = False
        r.use_single_layer = True
        layer = bpy.context.view_layer.name if bpy.context.scene == bl_scene else bl_scene.view_layers[0].name
        bpy.ops.render.render(write_still=False, scene=bl_scene.name, layer=layer)
    finally:
        for k, v in saved.items():
            setattr(r, k, v)
        bpy.utils.unregister_class(PHONG_RE_extract)
        fn_error, result, calls = _Grab.error, _Grab.result, _Grab.calls
        _Grab.fn = _Grab.result = _Grab.error = None
    if fn_error is not None:
        raise fn_error
    if calls == 0:
        raise ExtractionError(f"scene '{bl_scene.name}': Blender did not evaluate it for rendering "
                              "(is every view layer disabled for rendering?)")
    return result


# ----------------------------------------------------------------------------- the extraction
def _extract(bl_scene, depsgraph, shading, mapping_only=False, mesh_cache=None, viewport=False):
    skipped: list[tuple[str, str]] = []
    settings = schema.read_id(bl_scene, "scene")
    if viewport and (bl_scene.camera is None or bl_scene.camera.type != "CAMERA"):
        camera = pc.Camera(world_from_camera=np.eye(4))  # a placeholder: the view gives the camera
    else:
        camera = _camera(bl_scene.camera, bl_scene.camera.evaluated_get(depsgraph))
    render = _render(bl_scene.render)
    cam_model = camera_mod.CameraModel.from_scene(camera, render)
    shading_rec = _shading(settings, shading)
    world_rgb, world_notes = _world(bl_scene.world)
    skipped += world_notes

    meshes, mat_keys, lights, areas = [], [], [], []
    mat_index: dict = {}
    seen_names = set()
    any_geometry = False
    render_mode = getattr(depsgraph, "mode", "RENDER") == "RENDER"
    if mesh_cache is not None:
        mesh_cache.begin()
    # Cycles keeps a mesh that several instances use in object space and interpolates its
    # normals there (it transforms a mesh used once into world space first): count the users
    users: dict = {}
    for inst in depsgraph.object_instances:
        if inst.object.type in GEOMETRY_TYPES:
            users[_geometry_key(inst.object)] = users.get(_geometry_key(inst.object), 0) + 1
    for k, inst in enumerate(depsgraph.object_instances):
        ob = inst.object
        orig = ob.original
        label = _instance_label(inst, k)
        seen_names.add(orig.name)
        if not render_mode and _hidden_in_render(orig):
            skipped.append((label, "disabled in renders (hide_render)"))
            continue
        if ob.type == "LIGHT" and ob.data.type == "AREA":
            areas.append((ob, np.array(inst.matrix_world, dtype=np.float64), label))  # after the meshes
            continue
        if ob.type == "LIGHT":
            light, why = _light(ob, np.array(inst.matrix_world, dtype=np.float64), label, settings, mapping_only)
            if light is None:
                skipped.append((label, why))
            else:
                lights.append(light)
            continue
        if ob.type == "CAMERA":
            if orig != bl_scene.camera:
                skipped.append((label, "a camera that is not the scene camera"))
            continue
        if ob.type not in GEOMETRY_TYPES:
            skipped.append((label, f"not a mesh ({ob.type})"))
            continue
        if not getattr(ob, "visible_camera", True):
            skipped.append((label, "invisible to camera rays (Object Properties > Visibility > Camera)"))
            continue
        if unmodelled.volume_only(orig):  # the renders hide it (render_setup); the core has no volumes
            skipped.append((label, "a volume and no surface: the core draws surfaces only (hidden in the "
                                   "deterministic and isolating renders)"))
            continue
        M = np.array(inst.matrix_world, dtype=np.float64)
        shared = users.get(_geometry_key(ob), 0) > 1
        got = _mesh(ob, M, label, shared) if mesh_cache is None else mesh_cache.get(ob, M, label, shared)
        if got is None:
            skipped.append((label, "no faces"))
            continue
        any_geometry = True
        mesh_rec, slot_mats, why = got
        if mesh_rec is None:
            skipped.append((label, why))
            continue
        if not viewport and _outside_view(cam_model, mesh_rec.positions):
            skipped.append((label, "outside the camera view"))
            continue
        # Material slots -> scene material indices (only those used by some face).
        local = mesh_rec.material_index
        used = np.flatnonzero(np.bincount(local))  # np.unique's sort, for indices >= 0: O(F)
        remap = np.zeros(max(int(used.max()) + 1, 1), dtype=np.int64)
        for s in used:
            mat = slot_mats[s] if s < len(slot_mats) else None
            key = mat.original.name_full if mat is not None else None
            if key not in mat_index:
                mat_index[key] = len(mat_keys)
                mat_keys.append(mat)
            remap[s] = mat_index[key]
        meshes.append(replace(mesh_rec, material_index=remap[local]))

    # area lights: their grids follow each light's size as the meshes see it, within one budget
    wanted = [_area_grid_wanted(ob, M, label, meshes) for ob, M, label in areas]
    grids = iter(mapping.area_grid_budget([w for w in wanted if w is not None]))
    for (ob, M, label), want in zip(areas, wanted):
        grid, why = _area_light(ob, M, label, settings, mapping_only, want, None if want is None else next(grids))
        lights += grid
        if why:
            skipped.append((label, why))
    for ob in bl_scene.objects:
        if ob.name not in seen_names and ob.type != "CAMERA":
            skipped.append((ob.name, _why_not_evaluated(ob, render_mode)))
    if not any_geometry:
        reasons = "; ".join(f"{n}: {r}" for n, r in skipped[:4])
        raise ExtractionError(f"scene '{bl_scene.name}' has nothing to render: no render-visible object with faces"
                              + (f" ({reasons})" if reasons else ""))

    materials, textures = [], {}
    for mat in mat_keys:
        rec, notes = _material(mat, shading_rec.specular, mapping_only, textures)
        materials.append(rec)
        skipped += notes
    if not any(m.textured for m in materials):
        meshes = [replace(m, uvs=None) if m.uvs is not None else m for m in meshes]  # no texture reads them
    ambient = world_rgb if settings["use_world_ambient"] else settings["ambient"]
    fog = pc.Fog(**settings["fog"])
    scene = pc.Scene(camera=camera, render=render, meshes=tuple(meshes), materials=tuple(materials),
                     lights=tuple(lights), textures=tuple(textures.values()), ambient=tuple(ambient),
                     background=tuple(world_rgb), fog=fog, shading=shading_rec, defaults=settings["defaults"], color_space=working_space(),
                     name=bl_scene.name)
    return _validated(scene), skipped


def _validated(scene):
    """The extracted scene checked with the scene-file reader's rules (phong_core.scenefile)."""
    try:
        return scenefile.validate_scene(scene)
    except scenefile.SceneError as e:
        raise ExtractionError(f"extracted scene is invalid: {e}") from None


def working_space() -> str:
    """The file's scene-linear working space (Blender 5: per file; before: Linear Rec.709)."""
    cs = getattr(bpy.data, "colorspace", None)
    name = getattr(cs, "working_space", None) or "Linear Rec.709"
    if name not in scenefile.COLOR_SPACES:
        raise ExtractionError(f"working colour space '{name}' is not supported (supported: {', '.join(scenefile.COLOR_SPACES)})")
    return name


# ----------------------------------------------------------------------------- visibility
def _instance_label(inst, k) -> str:
    name = inst.object.original.name
    if inst.is_instance and inst.parent is not None:
        return f"{name} (instance {k} from {inst.parent.original.name})"
    return name


def _hidden_in_render(ob) -> bool:
    if ob.hide_render:
        return True
    cols = list(ob.users_collection)
    return bool(cols) and all(c.hide_render for c in cols)


def _why_not_evaluated(ob, render_mode) -> str:
    if ob.hide_render:
        return "disabled in renders (hide_render)"
    cols = list(ob.users_collection)
    if cols and all(c.hide_render for c in cols):
        return "in a collection disabled in renders"
    if not render_mode and ob.hide_viewport:
        return "hidden in the viewport (the viewport depsgraph was given)"
    return "not in the rendered view layer (excluded collection?)"


def _outside_view(cam, positions) -> bool:
    """True when every vertex lies beyond one of the six frustum planes (conservative).

    Each plane's outside is a half-space, convex, so the corners of the vertices' bounding box
    decide first: all eight beyond one plane puts every vertex there; all eight inside every
    plane puts every vertex inside. Only a box across a plane needs the vertices themselves."""
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    beyond = _beyond_planes(cam, corners)
    if any(b.all() for b in beyond):
        return True
    if not any(b.any() for b in beyond):
        return False
    return any(b.all() for b in _beyond_planes(cam, positions))


def _beyond_planes(cam, positions):
    """Per frustum plane, which of ``positions`` lie beyond it."""
    clip = cam.clip_from_view(cam.view_from_rel(cam.rel_from_world(positions)))
    x, y, z, w = clip[:, 0], clip[:, 1], clip[:, 2], clip[:, 3]
    depth = -z
    return (x < -w, x > w, y < -w, y > w, depth < cam.near, depth > cam.far)


# ----------------------------------------------------------------------------- camera, render
def _camera(cam_ob, cam_eval):
    """Camera record; ``cam_ob`` the original object (for names), ``cam_eval`` the evaluated one."""
    data = cam_eval.data
    name = cam_ob.name
    if data.type == "PANO":
        raise ExtractionError(f"camera '{name}' is panoramic: only perspective and orthographic cameras are supported")
    M = np.array(cam_eval.matrix_world, dtype=np.float64)
    if not np.isfinite(M).all():
        raise ExtractionError(f"camera '{name}' has a non-finite transform")
    if abs(np.linalg.det(M[:3, :3])) < 1e-12:
        raise ExtractionError(f"camera '{name}' has a degenerate transform (zero scale)")
    lens = float(data.lens)
    if data.type == "PERSP" and not (math.isfinite(lens) and lens > 0.0):
        raise ExtractionError(f"camera '{name}' has focal length {lens:g} mm: it must be positive")
    for attr in ("sensor_width", "sensor_height", "clip_start", "clip_end", "ortho_scale"):
        v = float(getattr(data, attr))
        if not (math.isfinite(v) and v > 0.0):
            raise ExtractionError(f"camera '{name}' has {attr} {v:g}: it must be positive")
    if data.clip_end <= data.clip_start:
        raise ExtractionError(f"camera '{name}': clip end {data.clip_end:g} is not beyond clip start {data.clip_start:g}")
    return pc.Camera(
        world_from_camera=M,
        type="orthographic" if data.type == "ORTHO" else "perspective",
        lens=lens if lens > 0 else 50.0,
        ortho_scale=float(data.ortho_scale),
        sensor_width=float(data.sensor_width),
        sensor_height=float(data.sensor_height),
        sensor_fit=data.sensor_fit,
        shift_x=float(data.shift_x),
        shift_y=float(data.shift_y),
        clip_start=float(data.clip_start),
        clip_end=float(data.clip_end),
    )


def _render(r):
    return pc.Render(resolution_x=int(r.resolution_x), resolution_y=int(r.resolution_y),
                     resolution_percentage=int(r.resolution_percentage),
                     pixel_aspect_x=float(r.pixel_aspect_x), pixel_aspect_y=float(r.pixel_aspect_y))


def _shading(settings, override):
    rec = pc.Shading(**settings["shading"])
    if override is None:
        return rec
    if isinstance(override, str):
        if override not in ("flat", "gouraud", "phong"):
            raise ExtractionError(f"shading {override!r} is not one of flat, gouraud, phong")
        return replace(rec, mode=override)
    if isinstance(override, dict):
        return replace(rec, **override)
    if isinstance(override, pc.Shading):
        return override
    raise ExtractionError(f"shading must be a mode name, a dict or a Shading, not {type(override).__name__}")


# ----------------------------------------------------------------------------- world
def _world(world):
    """(rgb, notes): the world's background radiance (colour x strength) as Cycles sees it."""
    if world is None:
        return (0.0, 0.0, 0.0), []
    notes = []
    tree = world.node_tree if _uses_nodes(world) else None
    if tree is not None:
        out = _active_output(tree, "OUTPUT_WORLD")
        node = _linked_node(out.inputs["Surface"]) if out is not None else None
        if node is None:
            return (0.0, 0.0, 0.0), []  # nothing connected: a black world
        if node.type == "BACKGROUND":
            col, strength = node.inputs["Color"], node.inputs["Strength"]
            if col.is_linked or strength.is_linked:
                notes.append((f"world '{world.name}'", "background colour or strength is linked (texture?): its unlinked value is used"))
            s = float(strength.default_value)
            return tuple(max(0.0, float(c) * s) for c in col.default_value[:3]), notes
        notes.append((f"world '{world.name}'", f"surface is a {node.type} node, not Background: the world colour is used"))
    return tuple(max(0.0, float(c)) for c in world.color[:3]), notes


def _uses_nodes(id_block) -> bool:
    """Blender 5 always renders materials and worlds with their node tree (use_nodes is deprecated)."""
    if bpy.app.version >= (5, 0, 0):
        return id_block.node_tree is not None
    return bool(id_block.use_nodes)


def _active_output(tree, kind):
    outs = [n for n in tree.nodes if n.type == kind]
    for n in outs:
        if getattr(n, "is_active_output", False) and getattr(n, "target", "ALL") in ("ALL", "CYCLES"):
            return n
    return outs[0] if outs else None


def _linked_node(socket):
    """The node feeding ``socket``, through reroutes; None if unlinked."""
    while socket.is_linked:
        link = socket.links[0]
        if not link.is_valid or getattr(link, "is_muted", False):
            return None
        node = link.from_node
        if node.type == "REROUTE":
            socket = node.inputs[0]
            continue
        return node
    return None


# ----------------------------------------------------------------------------- meshes
def _geometry_key(ob):
    """What Cycles shares between instances: the evaluated object's geometry data."""
    data = getattr(ob, "data", None)
    return data.as_pointer() if data is not None else ob.as_pointer()


def _mesh(ob, M, label, shared=False):
    """(Mesh record or None, slot materials, reason) for an evaluated geometry object; None if no faces."""
    me = ob.to_mesh()
    if me is None:  # a curve without splines, an empty text, a metaball without elements: no mesh at all
        return None
    try:
        if len(me.polygons) == 0:
            return None
        if hasattr(me, "calc_loop_triangles"):
            me.calc_loop_triangles()
        if not hasattr(me, "corner_normals"):  # Blender < 4.1: split normals on demand
            me.calc_normals_split()
        nv, nl, nt = len(me.vertices), len(me.loops), len(me.loop_triangles)
        if nt == 0:
            return None
        co = np.empty(nv * 3, dtype=np.float32)
        me.vertices.foreach_get("co", co)
        tri_v = np.empty(nt * 3, dtype=np.int32)
        me.loop_triangles.foreach_get("vertices", tri_v)
        tri_l = np.empty(nt * 3, dtype=np.int32)
        me.loop_triangles.foreach_get("loops", tri_l)
        poly = np.empty(nt, dtype=np.int32)
        me.loop_triangles.foreach_get("polygon_index", poly)
        mi = np.empty(nt, dtype=np.int32)
        me.loop_triangles.foreach_get("material_index", mi)
        cn = np.empty(nl * 3, dtype=np.float32)
        if hasattr(me, "corner_normals"):
            me.corner_normals.foreach_get("vector", cn)
        else:
            me.loops.foreach_get("normal", cn)
            src = _renderer_mesh_3x(ob, me)
            if src is not None:
                _renderer_vertex_normals_3x(src, me, cn)
                if len(src.loop_triangles) == nt:  # the renderer's split of each polygon
                    for rec, name in ((tri_v, "vertices"), (tri_l, "loops"), (poly, "polygon_index"),
                                      (mi, "material_index")):
                        src.loop_triangles.foreach_get(name, rec)
        uv = None
        layer = next((u for u in me.uv_layers if u.active_render), None) if len(me.uv_layers) else None
        if layer is not None:  # the render UV map: an Image Texture's default coordinates
            uv = np.empty(nl * 2, dtype=np.float32)
            layer.data.foreach_get("uv", uv)
        slot_mats = [_user_material(s.material) for s in ob.material_slots] or \
            [_user_material(m) for m in me.materials]
    finally:
        ob.to_mesh_clear()
    co = co.reshape(nv, 3).astype(np.float64)
    bad = ~np.isfinite(co).all(axis=1)
    if bad.any():
        raise ExtractionError(f"object '{label}' has non-finite vertex coordinates (vertex {int(np.argmax(bad))} of {nv})")
    if not np.isfinite(M).all():
        raise ExtractionError(f"object '{label}' has a non-finite transform")
    R, t = M[:3, :3], M[:3, 3]
    det = np.linalg.det(R)
    if abs(det) < 1e-30:
        return (None, slot_mats, "zero scale (degenerate transform): nothing to render")
    positions = co @ R.T + t
    # Normals map by the inverse transpose (Cycles' transform_direction_transposed_inverse).
    world_from_object_normal = np.linalg.inv(R).T
    cn = cn.reshape(nl, 3).astype(np.float64) @ world_from_object_normal.T
    # A mesh several instances share stays in object space in Cycles: it interpolates the unit
    # object-space normals and maps the blend. Under a non-uniform scale that is another
    # direction than blending the mapped unit normals: the mapped normals keep their lengths
    # (Mesh.weighted_normals), whose blend is the map of the blend.
    gram = R.T @ R
    weighted = shared and np.abs(gram - np.eye(3) * (np.trace(gram) / 3.0)).max() > 1e-5 * np.trace(gram)  # float32 matrices
    if not weighted:
        length = np.linalg.norm(cn, axis=1, keepdims=True)
        cn = np.divide(cn, length, out=np.zeros_like(cn), where=length > 0)
    tri_v = tri_v.reshape(nt, 3).astype(np.int64)
    tri_l = tri_l.reshape(nt, 3)
    if det < 0:  # a mirror reverses the winding: swap two corners to keep CCW-from-the-front
        tri_v = tri_v[:, [0, 2, 1]]
        tri_l = tri_l[:, [0, 2, 1]]
    nslots = max(len(slot_mats), 1)
    mi = np.clip(mi.astype(np.int64), 0, nslots - 1)  # Blender clamps indices to the last slot
    uvs = uv.reshape(nl, 2).astype(np.float64)[tri_l] if uv is not None else None
    rec = pc.Mesh(name=label, positions=positions, triangles=tri_v, corner_normals=cn[tri_l],
                  material_index=mi, polygon_index=poly.astype(np.int64), uvs=uvs, weighted_normals=bool(weighted))
    return rec, slot_mats, ""


def _renderer_mesh_3x(ob, me):
    """Blender < 4.1: the evaluated mesh itself, which Cycles 3.x renders, when ``me`` (its
    ``to_mesh()`` copy) has its topology; None where Cycles renders a copy too (auto smooth, edit
    mode) or ``ob`` has no mesh data. The copy recomputes what the evaluated mesh had cached
    (docs/blender-parity.md, "Blender 3.4"): vertex normals (angle-weighted, dropping the exact
    ones Geometry Nodes' UV Sphere sets: 0.037 apart on a 10 x 5 sphere) and the split of
    non-planar quads (two quads of Suzanne's chin split along the other diagonal)."""
    src = getattr(ob, "data", None)
    if (src is None or not hasattr(src, "loop_triangles") or getattr(src, "use_auto_smooth", False)
            or getattr(src, "is_editmode", False) or len(src.vertices) != len(me.vertices)
            or len(src.loops) != len(me.loops) or len(src.polygons) != len(me.polygons)):
        return None
    return src


def _renderer_vertex_normals_3x(src, me, cn):
    """Smooth corners get ``src``'s vertex normals (``_renderer_mesh_3x``), as Cycles 3.x reads
    them; flat corners keep their polygon's normal."""
    nv, nl = len(me.vertices), len(me.loops)
    vn = np.empty(nv * 3, dtype=np.float32)
    src.vertices.foreach_get("normal", vn)
    corner_vertex = np.empty(nl, dtype=np.int32)
    me.loops.foreach_get("vertex_index", corner_vertex)
    smooth = np.empty(len(me.polygons), dtype=bool)
    me.polygons.foreach_get("use_smooth", smooth)
    loop_start = np.empty(len(me.polygons), dtype=np.int32)
    me.polygons.foreach_get("loop_start", loop_start)
    loop_total = np.empty(len(me.polygons), dtype=np.int32)
    me.polygons.foreach_get("loop_total", loop_total)
    smooth_corner = np.zeros(nl, dtype=bool)
    smooth_corner[np.repeat(loop_start, loop_total) + _ranks(loop_total)] = np.repeat(smooth, loop_total)
    out = cn.reshape(nl, 3)
    out[smooth_corner] = vn.reshape(nv, 3)[corner_vertex[smooth_corner]]


def _ranks(counts):
    """0, 1, ..., c - 1 for each count in ``counts``, concatenated."""
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(int(counts.sum())) - starts


def _user_material(mat):
    """The user's material behind a slot: while the Phong node setup is built (nodes.py), slots
    hold generated copies that point back at the original (None: faces had no material)."""
    if mat is not None and mat.get("phong_compare_generated"):
        return mat.get("phong_compare_original")
    return mat


# ----------------------------------------------------------------------------- lights
def _light(ob, M, label, scene_settings, mapping_only=False):
    """(Light or None, reason)."""
    data = ob.data
    kind = {"POINT": "point", "SUN": "directional", "SPOT": "spot"}.get(data.type)
    if kind is None:
        return None, f"{data.type.lower()} light: the Phong model has point, directional and spot lights only"
    if not np.isfinite(M).all():
        raise ExtractionError(f"light '{label}' has a non-finite transform")
    z = M[:3, 2]
    nz = np.linalg.norm(z)
    if nz == 0.0:
        return None, "zero scale: no direction"
    direction = tuple(float(v) for v in -z / nz)  # Blender lights shine along their local -Z
    position = tuple(float(v) for v in M[:3, 3])
    p = schema.read_id(data, "light")
    kw = {}
    if kind == "spot":
        kw["spot_cutoff"] = mapping.spot_cutoff(data.spot_size)
    if p["use_phong"] and not mapping_only:
        kw.update(ambient=p["ambient"], diffuse=p["diffuse"], specular=p["specular"])
        if kind != "directional":
            kw.update(constant_attenuation=p["constant_attenuation"], linear_attenuation=p["linear_attenuation"],
                      quadratic_attenuation=p["quadratic_attenuation"])
        if kind == "spot":
            kw["spot_exponent"] = p["spot_exponent"]
    else:
        power = float(data.energy) * 2.0 ** float(getattr(data, "exposure", 0.0))
        colour = np.array(data.color[:3], dtype=np.float64)
        if getattr(data, "use_temperature", False):
            colour = colour * np.array(data.temperature_color[:3], dtype=np.float64)
        if kind == "directional":
            i_d = mapping.sun_intensity(power, colour)
        else:
            i_d = mapping.point_intensity(power, colour)
            kw.update(constant_attenuation=0.0, linear_attenuation=0.0, quadratic_attenuation=1.0)
        fd = float(getattr(data, "diffuse_factor", 1.0))
        fs = float(getattr(data, "specular_factor", 1.0))
        kw.update(ambient=(0.0, 0.0, 0.0), diffuse=tuple(max(0.0, fd * c) for c in i_d),
                  specular=tuple(max(0.0, fs * c) for c in i_d))
        if kind == "spot":
            kw["spot_exponent"] = mapping.spot_exponent_from_blend(data.spot_size, data.spot_blend)
    return pc.Light(type=kind, name=label, position=position, direction=direction, **kw), ""


AREA_GRID = " (area grid "  # the label of a grid point: 'Panel (area grid 3 of 16)'


def _area_emits(ob, M, label):
    """Why an area light emits nothing (None when it does)."""
    if not np.isfinite(M).all():
        raise ExtractionError(f"light '{label}' has a non-finite transform")
    if getattr(getattr(ob.data, "cycles", None), "is_portal", False):
        return "a light portal (an area light that emits nothing in Cycles)"
    if np.linalg.norm(M[:3, 2]) == 0.0:
        return "zero scale: no direction"
    return None


def _area_size(data):
    size_x = float(data.size)
    return size_x, (float(data.size_y) if data.shape in ("RECTANGLE", "ELLIPSE") else size_x)


def _area_grid_wanted(ob, M, label, meshes):
    """(nu, nv): the grid an area light gets for its own size as the meshes see it
    (``mapping.area_grid_side``), before the scene's budget; None when it emits nothing."""
    if _area_emits(ob, M, label) is not None:
        return None
    size_x, size_y = _area_size(ob.data)
    distance = _distance_to_meshes(M[:3, 3], meshes)
    nu = mapping.area_grid_side(np.linalg.norm(M[:3, 0] * size_x), distance)
    nv = mapping.area_grid_side(np.linalg.norm(M[:3, 1] * size_y), distance)
    if ob.data.shape in ("SQUARE", "DISK"):
        nu = nv = max(nu, nv)
    return nu, nv


def _area_light(ob, M, label, scene_settings, mapping_only, wanted, grid):
    """(lights, note) for an area light: a grid of spot lights of cut-off 90 degrees and
    exponent 1 (a one-sided Lambert emitter, Cycles' area light), at the centres of equal cells
    of its square, rectangle, disk or ellipse (``mapping.area_grid``), each with an equal share of
    its power (``mapping.area_intensity``). ``wanted``: the grid its size as the nearest extracted
    geometry sees it asks for (``_area_grid_wanted``); ``grid``: the one it gets within the
    scene's budget of grid points (``mapping.area_grid_budget``). An approximation of the true
    area light (docs/blender-mapping.md measures how close); the note says so, with the grid."""
    why = _area_emits(ob, M, label)
    if why is not None:
        return [], why
    data = ob.data
    z = M[:3, 2]
    nz = np.linalg.norm(z)
    shape = data.shape
    size_x, size_y = _area_size(data)
    centre = M[:3, 3]
    nu, nv = grid
    local = mapping.area_grid(shape, size_x, size_y, nu, nv)
    count = len(local)
    direction = tuple(float(v) for v in -z / nz)
    p = schema.read_id(data, "light")
    kw = dict(spot_cutoff=90.0, spot_exponent=1.0)
    if p["use_phong"] and not mapping_only:  # the light's values, shared by its points
        kw.update(ambient=tuple(c / count for c in p["ambient"]), diffuse=tuple(c / count for c in p["diffuse"]),
                  specular=tuple(c / count for c in p["specular"]), constant_attenuation=p["constant_attenuation"],
                  linear_attenuation=p["linear_attenuation"], quadratic_attenuation=p["quadratic_attenuation"])
    else:
        power = float(data.energy) * 2.0 ** float(getattr(data, "exposure", 0.0))
        colour = np.array(data.color[:3], dtype=np.float64)
        if getattr(data, "use_temperature", False):
            colour = colour * np.array(data.temperature_color[:3], dtype=np.float64)
        i_d = mapping.area_intensity(power, colour, count)
        fd = float(getattr(data, "diffuse_factor", 1.0))
        fs = float(getattr(data, "specular_factor", 1.0))
        kw.update(ambient=(0.0, 0.0, 0.0), diffuse=tuple(max(0.0, fd * c) for c in i_d),
                  specular=tuple(max(0.0, fs * c) for c in i_d), constant_attenuation=0.0,
                  linear_attenuation=0.0, quadratic_attenuation=1.0)
    lights = []
    for k, (x, y) in enumerate(local):
        position = M[:3, :3] @ np.array([x, y, 0.0]) + centre
        lights.append(pc.Light(type="spot", name=f"{label}{AREA_GRID}{k + 1} of {count})",
                               position=tuple(float(v) for v in position), direction=direction, **kw))
    note = (f"area light ({shape.lower()}) approximated by a grid of {nu} x {nv} point lights"
            if count > 1 or shape != "SQUARE" else "area light approximated by one point light at its centre")
    note += " (one-sided, cosine falloff)"
    if tuple(grid) != tuple(wanted):
        note += (f"; {wanted[0]} x {wanted[1]} for its size, fewer within the scene's budget of "
                 f"{mapping.AREA_POINT_BUDGET} grid points for all its area lights")
    spread = float(getattr(data, "spread", math.pi))
    if spread < math.pi - 1e-6:
        note += f"; its spread {math.degrees(spread):.0f} degrees is not modelled (180 degrees)"
    return lights, note


def _distance_to_meshes(point, meshes) -> float:
    """Distance from ``point`` to the box bounding every extracted mesh (0 inside it; inf without)."""
    if not meshes:
        return math.inf
    lo = np.min([m.positions.min(axis=0) for m in meshes], axis=0)
    hi = np.max([m.positions.max(axis=0) for m in meshes], axis=0)
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - point, point - hi))))


# ----------------------------------------------------------------------------- materials
def _material(mat, specular_model, mapping_only=False, textures=None):
    """(Material, notes) for a Blender material (None = faces without a material). ``textures``:
    the extraction's textures by name, which image textures on colour inputs join."""
    if mat is None:
        return pc.Material(name=NO_MATERIAL, **mapping.default_surface()), []
    p = schema.read_id(mat, "material")
    toon = {"toon_bands": p["toon_bands"], "toon_edges": p["toon_edges"]}  # bands are no coefficient: always the group's
    if p["use_phong"] and not mapping_only:
        return pc.Material(name=material_key(mat), ambient=p["ambient"], diffuse=p["diffuse"], specular=p["specular"],
                           emission=p["emission"], shininess=p["shininess"], **toon), []
    values, notes = _mapped_material(mat, specular_model, {} if textures is None else textures)
    return pc.Material(name=material_key(mat), **values, **toon), notes


def material_key(mat) -> str:
    """The core material name of a Blender material (None: faces without one)."""
    return NO_MATERIAL if mat is None else mat.original.name_full


def _mapped_material(mat, specular_model, textures):
    label = f"material '{mat.name}'"
    tree = mat.node_tree if _uses_nodes(mat) else None
    if tree is None:
        return mapping.diffuse_to_phong(mat.diffuse_color[:3]), [(label, "no node tree: mapped from its viewport colour as a Diffuse BSDF")]
    out = _active_output(tree, "OUTPUT_MATERIAL")
    node = _linked_node(out.inputs["Surface"]) if out is not None else None
    if node is None:
        return mapping.emission_to_phong((0, 0, 0), 0), [(label, "nothing connected to the Surface output: black")]
    notes = []
    textured = {}  # input name -> texture name (an Image Texture feeds it)

    def texture(*names):
        """The texture on the first of ``names`` the node has, or None (then ``value`` notes it)."""
        for n in names:
            sock = node.inputs.get(n)
            if sock is not None:
                name, why = _image_texture(sock, label, textures)
                if why:
                    notes.append((label, why))
                if name is not None:
                    textured[n] = name
                return name
        return None

    def value(*names):
        for n in names:
            s = node.inputs.get(n)
            if s is not None:
                if s.is_linked and n not in textured:
                    notes.append((label, f"input '{n}' of {node.name} is linked (texture?): its unlinked value is used"))
                v = s.default_value
                return tuple(v)[:3] if hasattr(v, "__len__") else float(v)
        return None

    if node.type == "BSDF_PRINCIPLED":
        base_tex, emission_tex = texture("Base Color"), texture("Emission Color", "Emission")
        legacy = node.inputs.get("Specular IOR Level") is None
        tint = value("Specular Tint")
        if not isinstance(tint, tuple):
            tint = (1.0, 1.0, 1.0)  # 3.x: a float blending toward the base colour, ignored
        emission = value("Emission Color", "Emission") or (0.0, 0.0, 0.0)
        strength = value("Emission Strength")
        values = mapping.principled_to_phong(
            base_colour=value("Base Color"), metallic=value("Metallic"),
            specular_level=value("Specular IOR Level", "Specular"), specular_tint=tint,
            roughness=value("Roughness"), ior=value("IOR") or 1.5, emission=emission,
            emission_strength=1.0 if strength is None else strength, legacy=legacy,
            specular_model=specular_model)
        if base_tex is not None:  # Kd = Ka = texture x (1 - metallic); F0 keeps the unlinked colour
            k = 1.0 - min(max(float(value("Metallic")), 0.0), 1.0)
            values.update(diffuse=(k,) * 3, ambient=(k,) * 3, diffuse_texture=base_tex, ambient_texture=base_tex)
        if emission_tex is not None:
            k = 1.0 if strength is None else float(strength)
            values.update(emission=(k,) * 3, emission_texture=emission_tex)
        return values, notes
    if node.type == "BSDF_DIFFUSE":
        tex = texture("Color")
        values = mapping.diffuse_to_phong(value("Color"))
        if tex is not None:
            values.update(diffuse=(1.0,) * 3, ambient=(1.0,) * 3, diffuse_texture=tex, ambient_texture=tex)
        return values, notes
    if node.type == "EMISSION":
        tex = texture("Color")
        values = mapping.emission_to_phong(value("Color"), value("Strength"))
        if tex is not None:
            values.update(emission=(float(value("Strength")),) * 3, emission_texture=tex)
        return values, notes
    notes.append((label, f"surface shader is a {node.type} node (only Principled, Diffuse and Emission are mapped): "
                         "its viewport colour is used as a Diffuse BSDF"))
    return mapping.diffuse_to_phong(mat.diffuse_color[:3]), notes


# ----------------------------------------------------------------------------- image textures
IMAGE_COLOR_SPACES = {"sRGB": "srgb", "Non-Color": "raw", "Raw": "raw", "Linear Rec.709": "linear",
                      "Linear": "linear", "Linear CIE-XYZ D65": None}


def _image_texture(socket, label, textures):
    """(texture name, note) for a colour input fed by an Image Texture node's Color output with
    flat projection (the texture joins ``textures``); (None, '') when the input is unlinked or fed
    by something else (``value`` then notes its unlinked value); (None, why) when the Image
    Texture is one the model cannot sample as Blender does."""
    node = _linked_node(socket)
    if node is None or node.type != "TEX_IMAGE":
        return None, ""
    link = socket.links[0]
    while link.from_node.type == "REROUTE":
        link = link.from_node.inputs[0].links[0]
    if link.from_socket.name != "Color":
        return None, f"input '{socket.name}' takes the {link.from_socket.name} output of {node.name}: its unlinked value is used"
    if node.projection != "FLAT":
        return None, f"{node.name}: {node.projection.lower()} projection is not modelled (flat only): the input's unlinked value is used"
    note = ""
    vec = node.inputs["Vector"]
    if vec.is_linked:
        src = _linked_node(vec)
        ok = src is not None and (src.type == "UVMAP" or (src.type == "TEX_COORD" and vec.links[0].from_socket.name == "UV"))
        if not ok:
            return None, (f"{node.name}: its Vector input is linked to a {src.type if src else 'muted link'} node "
                          "(only UV coordinates are modelled): the input's unlinked value is used")
        if src.type == "UVMAP" and src.uv_map:
            note = f"{node.name}: UV map '{src.uv_map}' named; the render UV map is used"
    interpolation = {"Smart": "Cubic"}.get(node.interpolation, node.interpolation)  # Cycles: Smart is Cubic
    image = node.image
    key = f"{image.name_full if image is not None else '(no image)'} [{interpolation}, {node.extension}]"
    if key not in textures:
        pixels, srgb_encoded, why = _image_pixels(image)
        if why:
            note = "; ".join(x for x in (note, f"{node.name}: {why}") if x)
        textures[key] = pc.Texture(name=key, pixels=pixels, interpolation=interpolation if pixels.shape[0] > 1 or pixels.shape[1] > 1 else "Closest",
                                   extension=node.extension, srgb_encoded=srgb_encoded,
                                   float_image=bool(image is not None and image.is_float),
                                   source=image.name_full if image is not None else "")
    return key, note


MISSING = np.array([[[1.0, 0.0, 1.0, 1.0]]])  # Blender draws a missing image magenta


def _image_pixels(image):
    """(pixels (H, W, 4) float64 bottom row first, sRGB-encoded?, note) of a Blender image: read
    with OpenImageIO from its file (Blender's own decoding where OpenImageIO is missing or the
    image is packed or generated); a missing image gives one magenta pixel, as Blender draws it."""
    if image is None:
        # measured (bpy 5.3, tests/blender/test_blender_textures.py): Cycles draws an Image Texture
        # node without an image magenta, EEVEE black (a missing file is magenta in both)
        return MISSING, False, "no image: drawn magenta, as Cycles does (EEVEE draws it black)"
    space = image.colorspace_settings.name
    kind = IMAGE_COLOR_SPACES.get(space)
    if kind is None and space != working_space():
        raise ExtractionError(f"image '{image.name}': colour space '{space}' is not supported (sRGB, Non-Color, "
                              "Linear Rec.709)")
    kind = kind or "linear"
    px = None
    path = bpy.path.abspath(image.filepath_raw or image.filepath) if image.source == "FILE" else ""
    if image.source == "FILE" and image.packed_file is None:
        import os  # noqa: PLC0415

        if not (path and os.path.isfile(path)):
            return MISSING, False, f"image file '{image.filepath}' is missing: drawn magenta, as Blender does"
        try:
            import OpenImageIO as oiio  # noqa: PLC0415
        except ImportError:
            oiio = None
        if oiio is not None:
            buf = oiio.ImageBuf(path)
            if buf.has_error:
                return MISSING, False, f"image file '{image.filepath}' cannot be read ({buf.geterror()}): drawn magenta"
            a = np.asarray(buf.get_pixels(oiio.FLOAT), dtype=np.float64)  # top row first
            if a.ndim == 2:
                a = a[..., None]
            c = a.shape[2]
            rgba = np.ones(a.shape[:2] + (4,))
            rgba[..., :3] = a[..., :1] if c < 3 else a[..., :3]
            if c in (2, 4):
                rgba[..., 3] = a[..., c - 1]
            px = rgba[::-1].copy()
            is_float = buf.spec().format.basetype in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE)
    read_by_blender = px is None
    if px is None:  # Blender's decoding: byte images as stored (sRGB-encoded), float ones linear
        if not image.has_data:
            image.reload()
        if not image.has_data or image.size[0] == 0:
            return MISSING, False, f"image '{image.name}' has no pixels: drawn magenta, as Blender does"
        w, h = image.size
        flat = np.empty(w * h * image.channels, dtype=np.float32)
        image.pixels.foreach_get(flat)
        a = flat.reshape(h, w, image.channels).astype(np.float64)
        px = np.ones((h, w, 4))
        px[..., :3] = a[..., :1] if image.channels < 3 else a[..., :3]
        if image.channels == 4:
            px[..., 3] = a[..., 3]
        is_float = image.is_float
    if kind == "srgb":
        # Cycles keeps every image in sRGB encoded, 8-bit or float alike (its compress_as_srgb),
        # interpolates the encoded values and decodes afterwards (negative ones to 0); EEVEE
        # decodes first (texture.for_engine). Blender's own float pixels are decoded already:
        # encoded again here (OpenImageIO gives the file's values as they are)
        if is_float and read_by_blender:
            px[..., :3] = texture_mod.linear_to_srgb(px[..., :3])
        return px, True, ""
    return px, False, ""
