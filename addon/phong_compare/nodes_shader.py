"""Shader node trees of the Phong setup: per-pixel lighting, fog, and the Emission output.

Per-pixel Phong is a node group evaluated at every shading point:

    [Geometry] Position, Normal, Incoming (, Backfacing) => [Phong equation] => Color
    # [Geometry Normal] => (one-sided: [x (1 - 2 Backfacing)]) = N   (Blender already flips N
    #   toward the viewer on back faces, as the core's two-sided lighting does)
    # [Geometry Incoming] = V (local viewer), or [Camera +Z (drivers)] = V (infinite viewer)
    # per light: [Combine XYZ <- drivers on the light's matrix_world] = position, +Z axis

Light positions and axes are Combine XYZ nodes whose inputs carry drivers reading the light
object's ``matrix_world`` (plain variable drivers, no Python expression, so they also run with
auto-run scripts disabled): moving or turning a light changes the next render without a rebuild.

Fog (when the scene has fog) is a second group, shared by every mode:

    # [Camera Data View Z Depth | View Distance]=z => [f(z) clamped to 0..1] => [Cfog + f (C - Cfog)]

and each material is  [Phong group(Ka, Kd, Ks, Ke, n) | Attribute 'phong_color'] => [Fog] =>
[Emission, strength 1] => [Material Output].
"""

from __future__ import annotations

from . import nodes_equation as eq
from .nodes_equation import Graph
from .nodes_tree import TAG, layout, new_interface_socket, set_interface_range, tag  # noqa: F401 - this module's API

GROUP_PREFIX = "PhongCompare"
ATTRIBUTE = "phong_color"  # written by the geometry nodes (Gouraud, flat), read here
SPECULAR_ATTRIBUTE = "phong_specular"  # the separate specular colour, when it is kept apart


def group_io(g: Graph):
    gin = g.new("NodeGroupInput")
    gout = g.new("NodeGroupOutput")
    return gin, gout


# ----------------------------------------------------------------------------- drivers
def driven_vector(g: Graph, ob, column: int, label: str):
    """A Combine XYZ whose inputs follow column ``column`` of ``ob.matrix_world`` (3 =
    location, 2 = the +Z axis, unnormalized). Returns its output socket."""
    node = g.new("ShaderNodeCombineXYZ", label)
    node.name = label
    for i in range(3):
        fcurve = node.inputs[i].driver_add("default_value")
        drv = fcurve.driver
        drv.type = "AVERAGE"  # one variable, no expression: evaluated without Python
        var = drv.variables.new()
        var.name = "v"
        var.type = "SINGLE_PROP"
        var.targets[0].id_type = "OBJECT"
        var.targets[0].id = ob
        # RNA indexes matrix_world column first: [column][row]
        var.targets[0].data_path = f"matrix_world[{column}][{i}]"
        node.inputs[i].default_value = ob.matrix_world[i][column]
    return node.outputs[0]


def light_sockets_live(g: Graph, light, ob):
    """(position, z_axis) of a light: driven by ``ob`` when given, constants otherwise."""
    if ob is None:
        return tuple(light.position), tuple(-x for x in light.direction)
    pos = driven_vector(g, ob, 3, f"{light.name} position") if light.type != "directional" else None
    z = None
    if light.type != "point":
        z = g.normalize(driven_vector(g, ob, 2, f"{light.name} +Z"))
    return pos, z


# ----------------------------------------------------------------------------- per-pixel group
def build_phong_group(name: str, core_scene, plan, light_objects, camera_ob, *, specular: bool):
    """The per-pixel Phong node group (inputs Ka, Kd, Ks, Ke, n; output Color)."""
    import bpy  # noqa: PLC0415

    tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
    g = Graph(tree)
    for sock in ("Ka", "Kd", "Ks", "Ke"):
        set_interface_range(new_interface_socket(tree, sock, "INPUT", "NodeSocketVector"))
    set_interface_range(new_interface_socket(tree, "n", "INPUT", "NodeSocketFloat"), 0.0)
    toon_count = toon_edge_count(core_scene)
    for sock in toon_sockets(toon_count):
        set_interface_range(new_interface_socket(tree, sock, "INPUT", "NodeSocketFloat"))
    new_interface_socket(tree, "Color", "OUTPUT", "NodeSocketVector")
    gin, gout = group_io(g)
    geo = g.new("ShaderNodeNewGeometry")
    P, N = geo.outputs["Position"], geo.outputs["Normal"]
    sh = core_scene.shading
    if not sh.two_sided:
        # [Normal] x [1 - 2 Backfacing]: undo Blender's flip toward the viewer
        N = g.scale(N, g.math("MULTIPLY_ADD", geo.outputs["Backfacing"], -2.0, 1.0))
    if sh.viewer == "infinite" and core_scene.camera.type == "perspective":
        V = g.normalize(driven_vector(g, camera_ob, 2, "camera +Z")) if camera_ob is not None else \
            tuple(core_scene.camera.world_from_camera_rotation[:, 2])
    else:
        V = geo.outputs["Incoming"]  # toward the eye; the camera's +Z for orthographic cameras
    mat = eq.MaterialInputs(ambient=gin.outputs["Ka"], diffuse=gin.outputs["Kd"], specular=gin.outputs["Ks"],
                            emission=gin.outputs["Ke"], shininess=gin.outputs["n"], has_specular=specular,
                            toon_edges=tuple(gin.outputs[k] for k in toon_sockets(toon_count)[:-1]),
                            toon_step=gin.outputs[TOON_STEP] if toon_count else 1.0)
    lights = []
    for i, light in enumerate(core_scene.lights):
        entry = plan.lights[i]
        if not entry.include:
            continue
        pos, z = light_sockets_live(g, light, light_objects.get(i))
        lights.append(eq.light_inputs(light, entry, pos, z))
    opts = eq.EquationOptions(global_ambient=tuple(core_scene.ambient), specular_model=sh.specular,
                              clamp=sh.clamp_vertex_colors, separate_specular=sh.separate_specular,
                              attenuation_cutoff=sh.attenuation_cutoff, toon=sh.toon)
    colour = eq.phong_equation(g, P, N, V, mat, lights, opts)
    g.feed(gout.inputs["Color"], colour)
    tag(tree)
    layout(tree)
    return tree


TOON_STEP = "Toon Step"


def toon_edge_count(core_scene) -> int:
    """Band edges the setup evaluates: the largest K - 1 of the scene's materials (0 without toon)."""
    if not core_scene.shading.toon:
        return 0
    return max((m.toon_bands for m in core_scene.materials), default=2) - 1


def toon_sockets(count: int) -> tuple:
    """The toon inputs of the per-pixel group: its ``count`` edges, then the step 1 / (K - 1)."""
    return tuple(f"Toon Edge {i + 1}" for i in range(count)) + ((TOON_STEP,) if count else ())


def _write_toon_inputs(node, get) -> None:
    """The toon inputs of a Phong group node (when it has them) from a material's values."""
    if TOON_STEP not in node.inputs:
        return
    try:
        bands, edges = int(get("toon_bands")), get("toon_edges")
    except (KeyError, AttributeError):
        return
    count = sum(1 for s in node.inputs if s.name.startswith("Toon Edge "))
    for i, e in enumerate(eq.toon_edge_values(bands, edges, count)):
        node.inputs[f"Toon Edge {i + 1}"].default_value = e
    node.inputs[TOON_STEP].default_value = 1.0 / (bands - 1)


# ----------------------------------------------------------------------------- fog group
def build_fog_group(name: str, fog):
    """[Color] => fogged [Color] (phong_core/fog.py; glspec21 section 3.10)."""
    import bpy  # noqa: PLC0415

    tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
    g = Graph(tree)
    set_interface_range(new_interface_socket(tree, "Color", "INPUT", "NodeSocketVector"))
    new_interface_socket(tree, "Color", "OUTPUT", "NodeSocketVector")
    gin, gout = group_io(g)
    cam = g.new("ShaderNodeCameraData")
    z = cam.outputs["View Z Depth" if fog.distance == "depth" else "View Distance"]
    if fog.mode == "linear":
        # [(end - z) / (end - start)] clamped;  start == end: the step z < end
        if fog.end == fog.start:
            f = g.math("LESS_THAN", z, fog.end)
        else:
            f = g.math("MULTIPLY", g.math("SUBTRACT", fog.end, z), 1.0 / (fog.end - fog.start), clamp=True)
    elif fog.mode == "exp":
        # [exp(-density z)]
        f = g.math("EXPONENT", g.math("MULTIPLY", z, -fog.density), clamp=True)
    else:
        # [exp(-(density z)^2)]
        dz = g.math("MULTIPLY", z, fog.density)
        f = g.math("EXPONENT", g.math("MULTIPLY", g.math("MULTIPLY", dz, dz), -1.0), clamp=True)
    c_fog = tuple(fog.color)
    # [Cfog] + [f] x ([C] - [Cfog])
    colour = g.add(c_fog, g.scale(g.sub(gin.outputs["Color"], c_fog), f))
    g.feed(gout.inputs["Color"], colour)
    tag(tree)
    layout(tree)
    return tree


# ----------------------------------------------------------------------------- materials
def build_material_tree(mat, source, fog_group):
    """Fill ``mat``'s node tree: ``source`` is ('group', group, values), ('attribute',) or
    ('attribute', 'split') (primary and secondary colours, added and clamped here)."""
    tree = mat.node_tree
    tree.nodes.clear()
    g = Graph(tree)
    _emission_output(tree, g, material_colour(g, source, fog_group))


def material_colour(g: Graph, source, fog_group, attributes=(ATTRIBUTE, SPECULAR_ATTRIBUTE)):
    """The socket of a material's lit (and fogged) colour, built in ``g`` (see
    build_material_tree for ``source``); ``attributes``: the names the 'attribute' sources read,
    (colour, separate specular colour): the geometry nodes' (nodes_geometry ``attributes``)."""
    if source[0] == "group":
        _, group, values = source[:3]
        node = g.new("ShaderNodeGroup")
        node.node_tree = group
        node.name = MATERIAL_NODE  # write_material_values finds it by name
        _write_group_inputs(node, values)
        for sock, texture in (source[3] if len(source) > 3 else {}).items():
            # [Image Texture (the same image, interpolation, extension; the render UV map)] x factor => Ka / Kd / Ke
            g.feed(node.inputs[sock], g.vmath("MULTIPLY", image_texture(g, texture), tuple(node.inputs[sock].default_value)))
        colour = node.outputs["Color"]
    else:
        # [Attribute 'phong_color'] (interpolated by Blender: corners for Gouraud, faces for flat)
        def attribute(name):
            attr = g.new("ShaderNodeAttribute")
            attr.attribute_type = "GEOMETRY"
            attr.attribute_name = name
            return attr.outputs["Vector"]

        colour = attribute(attributes[0])
        if len(source) > 1 and source[1] == "split":
            # [phong_color] + [phong_specular] => [clamp 0..1]
            colour = g.clamp01(g.add(colour, attribute(attributes[1])))
    if fog_group is not None:
        fog = g.new("ShaderNodeGroup")
        fog.node_tree = fog_group
        g.feed(fog.inputs["Color"], colour)
        colour = fog.outputs["Color"]
    return colour


MATERIAL_NODE = "Phong"  # the material's Phong group node (per-pixel setups)
INPUTS = (("Ka", "ambient"), ("Kd", "diffuse"), ("Ks", "specular"), ("Ke", "emission"), ("n", "shininess"))


def image_texture(g: Graph, texture):
    """An Image Texture node sampling the image of core ``texture`` (texture.py) as the core
    does: its Blender image (``texture.source``; none: Blender draws it magenta, as the core's
    one magenta pixel), interpolation and extension, flat projection, the default (render) UV
    map. Returns its Color output. The nodes of one texture are shared within a material."""
    import bpy  # noqa: PLC0415

    cache = g.__dict__.setdefault("_image_nodes", {})
    if texture.name in cache:
        return cache[texture.name]
    node = g.new("ShaderNodeTexImage")
    node.image = bpy.data.images.get(texture.source) if texture.source else None
    node.interpolation = texture.interpolation
    node.extension = texture.extension
    node.projection = "FLAT"
    cache[texture.name] = node.outputs["Color"]
    return cache[texture.name]


def _write_group_inputs(node, values) -> None:
    """Ka, Kd, Ks, Ke, n of a Phong group node from ``values`` (a mapping or a core Material)."""
    get = values.__getitem__ if isinstance(values, dict) else lambda k: getattr(values, k)
    for sock, key in INPUTS:
        v = get(key)
        node.inputs[sock].default_value = float(v) if key == "shininess" else tuple(float(x) for x in v)
    _write_toon_inputs(node, get)


def write_material_values(mat, values) -> int:
    """Write a material's Phong values into its generated per-pixel material ``mat`` (the live
    setup follows its original's properties, live.py). Returns 1 if written, 0 if ``mat`` has no
    Phong group node (Gouraud / flat: the values are in the object's geometry nodes)."""
    node = mat.node_tree.nodes.get(MATERIAL_NODE) if mat.node_tree is not None else None
    if node is None or node.type != "GROUP":
        return 0
    _write_group_inputs(node, values)
    return 1


def _emission_output(tree, g, colour) -> None:
    """[colour] + [min(Is Camera Ray, 0)] => [Emission, strength 1] => [Material Output (active,
    all engines)]; lay out.

    The added zero is one Cycles cannot fold: a material whose Ka, Kd, Ks and Ke are all 0 has a
    constant black colour, and Cycles drops an Emission of constant black; with an AOV Output in
    the same material (the one-render setup's further modes and surface ids) such a surface then
    wrote alpha 0, and its pixels left the coverage (a public calibration plate's black squares,
    19% of the picture). Adding 0 leaves every colour as it is; only camera rays are traced."""
    emission = g.new("ShaderNodeEmission")
    path = g.new("ShaderNodeLightPath")
    zero = g.math("MINIMUM", path.outputs["Is Camera Ray"], 0.0)
    g.feed(emission.inputs["Color"], g.vmath("ADD", colour, zero))
    emission.inputs["Strength"].default_value = 1.0
    out = g.new("ShaderNodeOutputMaterial")
    out.target = "ALL"
    tree.links.new(emission.outputs[0], out.inputs["Surface"])
    out.is_active_output = True
    layout(tree)


def build_surface_id_tree(mat, attribute: str):
    """[Attribute ``attribute``] => [Emission, strength 1]: the surface-id render's material
    (an Emission of strength 1 writes its colour exactly, render_setup.render_surface_ids)."""
    tree = mat.node_tree
    tree.nodes.clear()
    g = Graph(tree)
    attr = g.new("ShaderNodeAttribute")
    attr.attribute_type = "GEOMETRY"
    attr.attribute_name = attribute
    _emission_output(tree, g, attr.outputs["Vector"])
