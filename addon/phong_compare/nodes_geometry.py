"""Geometry nodes of the Phong setup: the equation per corner (Gouraud) or per face (flat).

One node group per object, run by a Geometry Nodes modifier at the end of its stack:

    [Group Input] => [Store Named Attribute FLOAT_COLOR 'phong_color', CORNER | FACE] => [Group Output]
    (clamped colours with a separate specular colour: 'phong_color' and 'phong_specular', added
    and clamped per pixel by the shader, as GL adds the secondary colour after interpolation)
    value: [Phong equation](P, N, V, Ka..n)  evaluated in the store's domain:
    # [Self Object -> Object Info Transform]=M;  P = [Transform Point](Position, M)
    # N = [Normalize]([Transform Direction](n, [Transpose]([Invert](M))))   (normals: inverse transpose)
    #     n: Gouraud [Normal] on the corner domain (Blender's corner normals, custom ones included;
    #        4.2: corner_normal);
    #        flat the polygon's Newell normal (below)
    # Newell normal: [Evaluate on CORNER]((p - c) x (p_next - c)) summed per face, c = the face centre,
    #     p_next = [Position at [Vertex of Corner]([Offset Corner in Face](Index, 1))]
    # two-sided: [Evaluate on FACE]([Newell normal . (face centre - eye)] > 0) => N x (1 - 2 back)
    # V = [Normalize](eye - P), eye = [Active Camera -> Object Info Location]; infinite viewer or
    #     orthographic camera: the camera's +Z axis
    # per light: [Object Info (light) Location]=position, [Transform Direction (0,0,1)]=+Z axis
    # Ka, Kd, Ks, Ke, n: [Index Switch] on [Material Index] over the object's material slots

On the corner domain Position is the corner's vertex and Normal is Blender's corner normal, so
the colour at each corner is the core's Gouraud colour; on the face domain Position is the
polygon centre, and the normal is the polygon's Newell normal computed from the positions, the
core's flat (centroid) colour (not the Normal input on the face domain: with custom normals,
Blender 5.3 gives there the mean of the face's custom corner normals). The shader reads the
attribute and Blender interpolates it (corner) or holds it (face). Object Info nodes
make the modifier depend on the light and camera objects: moving one re-evaluates it.

Needs Blender 4.2+ (matrix sockets, Index Switch, Active Camera); Blender 3.4 only builds
per-pixel Phong.
"""

from __future__ import annotations

import bpy

from . import nodes_equation as eq
from .nodes_equation import Graph, is_socket
from .nodes_shader import ATTRIBUTE, SPECULAR_ATTRIBUTE, layout, new_interface_socket, tag

MIN_VERSION = (4, 2, 0)


def supported() -> bool:
    return bpy.app.version >= MIN_VERSION


def _object_frame(g: Graph, ob):
    """Object Info of ``ob`` in world space: (transform, location) sockets."""
    info = g.new("GeometryNodeObjectInfo")
    info.transform_space = "ORIGINAL"
    info.inputs["Object"].default_value = ob
    return info.outputs["Transform"], info.outputs["Location"]


def _z_axis(g: Graph, transform):
    td = g.new("FunctionNodeTransformDirection")
    td.inputs["Direction"].default_value = (0.0, 0.0, 1.0)
    g.feed(td.inputs["Transform"], transform)
    return g.normalize(td.outputs["Direction"])


SLOTS = "phong_compare_slots"  # on a live group: the core material name of each slot


def _switch(g: Graph, index, values, data_type, name: str | None = None):
    """[Index Switch](material index) over per-slot constants (folded when all equal, unless
    ``name``: a live setup keeps the switch, named so ``write_slot_values`` finds it)."""
    if name is None and all(v == values[0] for v in values):
        return values[0]
    node = g.new("GeometryNodeIndexSwitch")
    if name is not None:
        node.name = name
    node.data_type = data_type
    items = node.index_switch_items
    while len(items) < len(values):
        items.new()
    while len(items) > len(values):
        items.remove(items[len(items) - 1])
    g.feed(node.inputs["Index"], index)
    for i, v in enumerate(values):
        g.feed(node.inputs[str(i)], v)
    return node.outputs[0]


def corner_normal(g: Graph, normals_domain: str = "CORNER"):
    """Blender's corner normals as a field on the corner domain. The Normal node gives them there
    from 4.3 on (it has ``legacy_corner_normals``); 4.2's gives the face normal on corners, so it
    reads the vertex normal (Normal on points) of a mesh whose normals live on points (smooth,
    no sharp edges, no custom normals), the face normal of one whose normals live on faces, and
    refuses a mesh whose normals live on corners (``normals_domain``: Mesh.normals_domain)."""
    node = g.new("GeometryNodeInputNormal")
    if "legacy_corner_normals" in node.bl_rna.properties or normals_domain == "FACE":
        return node.outputs["Normal"]
    if normals_domain != "POINT":
        raise RuntimeError(f"Gouraud shading of a mesh with split normals (sharp edges, flat and smooth faces "
                           f"mixed, custom normals) needs Blender 4.3+: {bpy.app.version_string}'s Normal node gives "
                           f"face normals on corners. Per-pixel Phong and flat work here.")
    on_points = g.new("GeometryNodeFieldOnDomain")
    on_points.domain = "POINT"
    on_points.data_type = "FLOAT_VECTOR"
    g.feed(on_points.inputs[0], node.outputs["Normal"])
    return on_points.outputs[0]


def evaluated_normals_domain(ob) -> str:
    """Where the normals of ``ob``'s evaluated mesh live: 'POINT', 'FACE' or 'CORNER' (4.1+)."""
    data = ob.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    return getattr(data, "normals_domain", "CORNER")


def newell_normal(g: Graph):
    """The polygon's Newell normal (object space, unnormalized) as a field for the face domain:
    the sum over its corners of (p - c) x (p_next - c), c the face centre (M. Newell; the vector
    area, twice the polygon's area, whatever the triangulation). Blender's own face normal, and
    phong_core/geometry.py's flat normal, but from positions only: custom normals do not enter."""
    pos = g.new("GeometryNodeInputPosition").outputs["Position"]
    nxt = g.new("GeometryNodeOffsetCornerInFace")
    g.feed(nxt.inputs["Corner Index"], g.new("GeometryNodeInputIndex").outputs["Index"])
    nxt.inputs["Offset"].default_value = 1
    vert = g.new("GeometryNodeVertexOfCorner")
    g.feed(vert.inputs["Corner Index"], nxt.outputs["Corner Index"])
    p_next = g.new("GeometryNodeFieldAtIndex")
    p_next.domain, p_next.data_type = "POINT", "FLOAT_VECTOR"
    g.feed(p_next.inputs["Index"], vert.outputs["Vertex Index"])
    g.feed(p_next.inputs["Value"], pos)
    centre = g.new("GeometryNodeFieldOnDomain")  # evaluated per corner: its face's centre
    centre.domain, centre.data_type = "FACE", "FLOAT_VECTOR"
    g.feed(centre.inputs["Value"], pos)
    c = centre.outputs["Value"]
    term = g.vmath("CROSS_PRODUCT", g.sub(pos, c), g.sub(p_next.outputs["Value"], c))
    total = g.new("GeometryNodeFieldOnDomain")  # per face: the mean over its corners
    total.domain, total.data_type = "CORNER", "FLOAT_VECTOR"
    g.feed(total.inputs["Value"], term)
    return total.outputs["Value"]


def render_uv_map(ob) -> str | None:
    """The name of the render UV map of ``ob``'s evaluated mesh (what the extraction reads), or None."""
    data = ob.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    layers = getattr(data, "uv_layers", None)
    layer = next((u for u in layers if u.active_render), None) if layers is not None and len(layers) else None
    return None if layer is None else layer.name


def textures_built(mode: str, texture) -> bool:
    """Whether the ``mode`` geometry group samples core ``texture`` as the core does
    (``texture_colour``): Gouraud per corner at the corner's UV, flat per polygon at the mean UV
    of its corners (the face domain's average; the core's flat point is the polygon's centre,
    phong_core/texture.py polygon_uv). Except CLIP with Closest or with an 8-bit sRGB image,
    which the Geometry Nodes Image Texture samples otherwise (measured, bpy 5.3, at 400 random
    UVs: Closest up to the full texel value off inside [0, 1], Linear on sRGB bytes 0.24 near the
    edges; every other case within 1e-6 of phong_core/texture.py), and 8-bit sRGB images before
    Blender SRGB_BYTES_ENCODED; and a float image in sRGB, whose float buffer Blender holds
    decoded (the core interpolates its encoded values, as Cycles' shaders do)."""
    clip_differs = texture.extension == "CLIP" and (texture.interpolation == "Closest" or texture.srgb_encoded)
    float_srgb = texture.srgb_encoded and getattr(texture, "float_image", False)
    return (mode in ("gouraud", "flat") and not clip_differs and not float_srgb
            and (not texture.srgb_encoded or bpy.app.version >= SRGB_BYTES_ENCODED))


# why a texture ``textures_built`` refuses is left out of the Gouraud and flat setups (their notes)
TEXTURES_LEFT_OUT = ("CLIP with Closest or an 8-bit sRGB image, an 8-bit sRGB image before Blender 5.3, or a float "
                     "image in sRGB, which the Geometry Nodes Image Texture samples otherwise")


# The Geometry Nodes Image Texture returns an 8-bit sRGB image's values encoded (as the core
# interpolates them) in 5.3; 4.2 and 4.5 return them decoded before the interpolation (measured:
# 0.17 off the core's per-corner colour with Linear). Versions between are not measured: left out.
SRGB_BYTES_ENCODED = (5, 3, 0)


def srgb_decode(g: Graph, colour):
    """The sRGB transfer function per channel (phong_core/texture.py srgb_to_linear):
    c / 12.92 where c <= 0.04045, ((c + 0.055) / 1.055)^2.4 elsewhere."""
    sep = g.new("ShaderNodeSeparateXYZ")
    g.feed(sep.inputs[0], colour)
    out = g.new("ShaderNodeCombineXYZ")
    for i in range(3):
        c = sep.outputs[i]
        low = g.math("GREATER_THAN", c, 0.04045)  # 1 on the power branch
        curve = g.math("POWER", g.math("DIVIDE", g.math("ADD", g.math("MAXIMUM", c, 0.04045), 0.055), 1.055), 2.4)
        linear = g.math("DIVIDE", c, 12.92)
        # [low] x curve + (1 - [low]) x linear: one branch is multiplied by exactly 0
        g.feed(out.inputs[i], g.math("ADD", g.math("MULTIPLY", curve, low),
                                     g.math("MULTIPLY", linear, g.math("SUBTRACT", 1.0, low))))
    return out.outputs[0]


def texture_colour(g: Graph, texture, uv_map: str):
    """The colour of core ``texture`` (texture.py) at the UV map ``uv_map`` on the evaluated
    domain (the corner's own UV for Gouraud, the mean of the face's corners for flat): the Geometry Nodes Image Texture of its Blender
    image, interpolation and extension, which returns 8-bit sRGB images encoded, as the core
    interpolates them (decoded after the lookup here). No image, or one whose file is missing:
    the core's one magenta pixel, a constant. Shared within the tree."""
    cache = g.__dict__.setdefault("_texture_colours", {})
    if texture.name in cache:
        return cache[texture.name]
    image = bpy.data.images.get(texture.source) if texture.source else None
    if image is None or tuple(image.size) == (0, 0):  # no image, or its file missing: the core's magenta pixel
        colour = tuple(float(x) for x in texture.pixels[0, 0, :3])
        if texture.srgb_encoded:
            colour = tuple(x / 12.92 if x <= 0.04045 else ((x + 0.055) / 1.055) ** 2.4 for x in colour)
    else:
        uv = g.new("GeometryNodeInputNamedAttribute")
        uv.data_type = "FLOAT_VECTOR"
        uv.inputs["Name"].default_value = uv_map
        node = g.new("GeometryNodeImageTexture", f"{texture.name}")
        node.interpolation = texture.interpolation
        node.extension = texture.extension
        node.inputs["Image"].default_value = image
        g.feed(node.inputs["Vector"], uv.outputs["Attribute"])
        colour = node.outputs["Color"]
        if texture.srgb_encoded:
            colour = srgb_decode(g, colour)
    cache[texture.name] = colour
    return colour


def _modifier_group(name: str):
    """A new geometry node group usable as a modifier: Geometry in, Geometry out."""
    tree = bpy.data.node_groups.new(name, "GeometryNodeTree")
    if hasattr(tree, "is_modifier"):
        tree.is_modifier = True
    g = Graph(tree)
    new_interface_socket(tree, "Geometry", "INPUT", "NodeSocketGeometry")
    new_interface_socket(tree, "Geometry", "OUTPUT", "NodeSocketGeometry")
    return tree, g, g.new("NodeGroupInput"), g.new("NodeGroupOutput")


def group_key(mode: str, slot_materials, normals_domain: str, uv_map: str | None):
    """What a (not live) geometry group of ``build_geometry_group`` depends on besides the scene:
    the mode, each slot's core material (by identity) and specular flag, the normals' domain and
    the UV map. Objects alike share one group: it reads its object's transform from the Self
    Object node, so nothing in it is the object's own (Blender's cost of a node grows with the
    nodes of its tree: a group per object made 57 grid lights cost 0.8 s an object)."""
    return (mode, tuple((id(m), bool(s)) for m, s in slot_materials), normals_domain, uv_map)


def build_geometry_group(name: str, core_scene, plan, mode: str, slot_materials, light_objects, camera_ob,
                         normals_domain: str = "CORNER", live: bool = False,
                         attributes=(ATTRIBUTE, SPECULAR_ATTRIBUTE), uv_map: str | None = None):
    """The per-object geometry node group. ``slot_materials``: per slot, (core Material, has_specular);
    ``normals_domain``: the object's (``evaluated_normals_domain``), for ``corner_normal``;
    ``live``: the material values stay in named Index Switch nodes (never folded into the
    equation's constants), so ``write_slot_values`` can change them without a rebuild;
    ``attributes``: the names it stores (colour, separate specular colour), which the material
    reads (nodes_shader.material_colour; the single-render setup gives each mode its own);
    ``uv_map``: the object's render UV map (``render_uv_map``), which textured slots sample
    (``textures_built``), each coefficient the texture times its factor, as the core."""
    if not supported():
        raise RuntimeError(f"{mode} shading in Blender needs Blender {'.'.join(map(str, MIN_VERSION))}+ "
                           f"(geometry nodes with matrices); this is {bpy.app.version_string}. Per-pixel Phong works here.")
    tree, g, gin, gout = _modifier_group(name)
    domain = "CORNER" if mode == "gouraud" else "FACE"

    # world_from_object and the normal matrix (inverse transpose)
    self_info = g.new("GeometryNodeObjectInfo")
    self_info.transform_space = "ORIGINAL"
    g.feed(self_info.inputs["Object"], g.new("GeometryNodeSelfObject").outputs[0])
    M = self_info.outputs["Transform"]
    inv = g.new("FunctionNodeInvertMatrix")
    g.feed(inv.inputs["Matrix"], M)
    nmat = g.new("FunctionNodeTransposeMatrix")
    g.feed(nmat.inputs["Matrix"], inv.outputs["Matrix"])

    def world_point(p):
        tp = g.new("FunctionNodeTransformPoint")
        g.feed(tp.inputs["Vector"], p)
        g.feed(tp.inputs["Transform"], M)
        return tp.outputs["Vector"]

    def world_normal(n):
        td = g.new("FunctionNodeTransformDirection")
        g.feed(td.inputs["Direction"], n)
        g.feed(td.inputs["Transform"], nmat.outputs["Matrix"])
        return g.normalize(td.outputs["Direction"])

    P = world_point(g.new("GeometryNodeInputPosition").outputs["Position"])
    sh = core_scene.shading
    N_face = world_normal(newell_normal(g)) if mode == "flat" or sh.two_sided else None
    N = world_normal(corner_normal(g, normals_domain)) if mode == "gouraud" else N_face
    cam = core_scene.camera
    perspective = cam.type == "perspective"
    if camera_ob is not None:
        cam_info = g.new("GeometryNodeObjectInfo")
        cam_info.transform_space = "ORIGINAL"
        g.feed(cam_info.inputs["Object"], g.new("GeometryNodeInputActiveCamera").outputs[0])
        eye, cam_z = cam_info.outputs["Location"], _z_axis(g, cam_info.outputs["Transform"])
    else:
        eye, cam_z = tuple(cam.eye), tuple(cam.world_from_camera_rotation[:, 2])
    if sh.two_sided:
        # back face: its plane is seen from behind (phong_core/shading.py _backfacing_faces)
        # (the field P evaluated on the face domain is the polygon centre)
        forward = g.scale(cam_z, -1.0) if is_socket(cam_z) else tuple(-x for x in cam_z)
        face_dir = g.sub(P, eye) if perspective else forward
        back = g.math("GREATER_THAN", g.dot(N_face, face_dir), 0.0)
        on_face = g.new("GeometryNodeFieldOnDomain")
        on_face.domain = "FACE"
        on_face.data_type = "FLOAT"
        g.feed(on_face.inputs[0], back)
        N = g.scale(N, g.math("MULTIPLY_ADD", on_face.outputs[0], -2.0, 1.0))
    if sh.viewer == "local" and perspective:
        V = g.normalize(g.sub(eye, P))
    else:
        V = cam_z

    index = g.new("GeometryNodeInputMaterialIndex").outputs[0]
    mats = [m for m, _ in slot_materials]
    has_spec = any(s for _, s in slot_materials)
    label = (lambda key: f"Phong {key}") if live else (lambda key: None)
    textures = {t.name: t for t in core_scene.textures}

    def coefficient(m, kind):
        """A slot's Ka / Kd / Ke: its colour, or [texture at the UV] x its colour where textured."""
        name = getattr(m, f"{kind}_texture")
        value = tuple(getattr(m, kind))
        if not name or uv_map is None or not textures_built(mode, textures[name]):
            return value
        return g.vmath("MULTIPLY", texture_colour(g, textures[name], uv_map), value)

    mat = eq.MaterialInputs(
        ambient=_switch(g, index, [coefficient(m, "ambient") for m in mats], "VECTOR", label("ambient")),
        diffuse=_switch(g, index, [coefficient(m, "diffuse") for m in mats], "VECTOR", label("diffuse")),
        specular=_switch(g, index, [tuple(m.specular) if s else (0.0, 0.0, 0.0) for m, s in slot_materials], "VECTOR",
                         label("specular")),
        emission=_switch(g, index, [coefficient(m, "emission") for m in mats], "VECTOR", label("emission")),
        shininess=_switch(g, index, [float(m.shininess) for m in mats], "FLOAT", label("shininess")),
        has_specular=has_spec,
    )
    if core_scene.shading.toon:  # the slots' band edges and steps (eq.toon_levels)
        count = max(m.toon_bands for m in mats) - 1
        edges = [eq.toon_edge_values(m.toon_bands, m.toon_edges, count) for m in mats]
        mat.toon_edges = tuple(_switch(g, index, [e[i] for e in edges], "FLOAT") for i in range(count))
        mat.toon_step = _switch(g, index, [1.0 / (m.toon_bands - 1) for m in mats], "FLOAT")
    if live:
        tree[SLOTS] = [m.name for m in mats]
    lights = []
    for i, light in enumerate(core_scene.lights):
        entry = plan.lights[i]
        if not entry.include:
            continue
        ob = light_objects.get(i)
        if ob is not None:
            transform, location = _object_frame(g, ob)
            pos = location if light.type != "directional" else None
            z = _z_axis(g, transform) if light.type != "point" else None
        else:
            pos, z = tuple(light.position), tuple(-x for x in light.direction)
        lights.append(eq.light_inputs(light, entry, pos, z))
    opts = eq.EquationOptions(global_ambient=tuple(core_scene.ambient), specular_model=sh.specular,
                              clamp=sh.clamp_vertex_colors, separate_specular=sh.separate_specular,
                              attenuation_cutoff=sh.attenuation_cutoff, toon=sh.toon)
    split = sh.clamp_vertex_colors and sh.separate_specular
    colour = eq.phong_equation(g, P, N, V, mat, lights, opts, split=split)
    stores = [(attributes[0], colour[0] if split else colour)] + ([(attributes[1], colour[1])] if split else [])
    geometry = gin.outputs[0]
    for attr_name, value in stores:
        store = g.new("GeometryNodeStoreNamedAttribute")
        store.data_type = "FLOAT_COLOR"
        store.domain = domain
        store.inputs["Name"].default_value = attr_name
        tree.links.new(geometry, store.inputs["Geometry"])
        g.feed(store.inputs["Value"], value)
        geometry = store.outputs["Geometry"]
    tree.links.new(geometry, gout.inputs[0])
    tag(tree)
    layout(tree)
    return tree


def write_slot_values(tree, key: str, values) -> int:
    """Write the Phong values of core material ``key`` into a live geometry group's Index Switch
    inputs (every slot holding it). ``values``: a core Material. Returns the slots written."""
    slots = list(tree.get(SLOTS, ()))
    written = 0
    for i, slot_key in enumerate(slots):
        if slot_key != key:
            continue
        for field in ("ambient", "diffuse", "specular", "emission", "shininess"):
            node = tree.nodes.get(f"Phong {field}")
            if node is None:
                continue
            v = getattr(values, field)
            node.inputs[str(i)].default_value = float(v) if field == "shininess" else tuple(float(x) for x in v)
        written += 1
    return written


# ----------------------------------------------------------------------------- surface ids
SURFACE_ATTRIBUTE = "phong_surface_id"  # FLOAT_COLOR on faces: which surface a pixel shows
SURFACE_BASE = 1024  # digits per channel: exact in EEVEE's half-float target with the + 0.5 below


def build_surface_id_group(name: str, object_number: int):
    """Geometry nodes writing each face's identity for the surface-id render (render_setup):

        [Index (face)] => (object, index // 1024, index % 1024) + 0.5 => [Store 'phong_surface_id', FACE]

    Digits below 1024, offset by one half, survive EEVEE's half-float render target (spacing
    <= 0.5 there, rounding toward zero) and interpolation rounding: floor() recovers them."""
    if not supported():
        raise RuntimeError(f"the surface-id render needs Blender {'.'.join(map(str, MIN_VERSION))}+")
    if not 0 < object_number < SURFACE_BASE:
        raise ValueError(f"object number {object_number} outside 1..{SURFACE_BASE - 1}")
    tree, g, gin, gout = _modifier_group(name)
    index = g.new("GeometryNodeInputIndex").outputs["Index"]
    high = g.math("FLOOR", g.math("DIVIDE", index, float(SURFACE_BASE)))
    low = g.math("FLOORED_MODULO", index, float(SURFACE_BASE))
    xyz = g.new("ShaderNodeCombineXYZ")
    xyz.inputs["X"].default_value = object_number + 0.5
    g.feed(xyz.inputs["Y"], g.math("ADD", high, 0.5))
    g.feed(xyz.inputs["Z"], g.math("ADD", low, 0.5))
    store = g.new("GeometryNodeStoreNamedAttribute")
    store.data_type = "FLOAT_COLOR"
    store.domain = "FACE"
    store.inputs["Name"].default_value = SURFACE_ATTRIBUTE
    tree.links.new(gin.outputs[0], store.inputs["Geometry"])
    g.feed(store.inputs["Value"], xyz.outputs["Vector"])
    tree.links.new(store.outputs["Geometry"], gout.inputs[0])
    tag(tree)
    layout(tree)
    return tree


# ----------------------------------------------------------------------------- geometry nodes' own materials
def build_material_swap_group(name: str, pairs, realize: bool):
    """A modifier group that puts the generated materials on geometry its object's own Geometry
    Nodes made (instances on points, meshes with Set Material), which the object's material slots
    do not reach:

        [Group Input] => [Replace Material (original -> generated)] x pairs (=> [Realize Instances]) => [Group Output]

    Replace Material goes into instances (of instances) too. ``realize``: the instances become one
    mesh in the object's space (Gouraud and flat: the lighting group after it then works on it as
    on any mesh; the core scene keeps them as separate meshes, the same triangles)."""
    tree, g, gin, gout = _modifier_group(name)
    geometry = gin.outputs[0]
    for old, new in pairs:
        node = g.new("GeometryNodeReplaceMaterial")
        node.inputs["Old"].default_value = old
        node.inputs["New"].default_value = new
        tree.links.new(geometry, node.inputs["Geometry"])
        geometry = node.outputs["Geometry"]
    if realize:
        node = g.new("GeometryNodeRealizeInstances")
        tree.links.new(geometry, node.inputs["Geometry"])
        geometry = node.outputs["Geometry"]
    tree.links.new(geometry, gout.inputs[0])
    tag(tree)
    layout(tree)
    return tree


def makes_geometry(ob) -> bool:
    """True when ``ob`` has a Geometry Nodes modifier of its own (not the Phong setup's)."""
    return any(m.type == "NODES" and m.node_group is not None and not m.node_group.get("phong_compare_generated")
               for m in ob.modifiers)
