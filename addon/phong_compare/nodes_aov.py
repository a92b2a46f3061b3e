"""Every shading mode in one render: AOV outputs added to a built Phong node setup.

API (pipeline.render_modes calls it):

    add_mode_aovs(bl_scene, core_scene, modes, *, plan=None, surface=False) -> AovReport
    remove_aovs(bl_scene) -> int          the view layer's AOVs added here, gone again
    aov_name(mode) -> str                 the AOV a mode (or 'surface') is written to

``nodes.build_phong_nodes`` builds one mode, whose colour goes to the Emission shader and so to
the render's combined pass. ``add_mode_aovs`` then adds, for each further mode of ``modes``
(Gouraud, flat: Blender 4.2+), a Geometry Nodes modifier per object (nodes_geometry, storing the
mode's own attributes 'phong_color_<mode>' and 'phong_specular_<mode>') and, in every generated
material, the mode's colour (nodes_shader.material_colour: the attribute read, the split
specular added and clamped, the fog) into an AOV Output node; ``surface``: the surface-id
modifiers of nodes.build_surface_id_nodes and their attribute into one more AOV. The view layer
gets a COLOR AOV of each name. One render then yields every mode (render_setup.render_passes):
the combined pass for the built mode, an AOV for each other one, with the combined pass's alpha
(coverage: the same rays hit the same surfaces in every mode).

The node setups are the separate renders' own (the same groups, the same equation, the same
colour socket feeding an AOV instead of the Emission), so the values are the same:
tests/blender/test_blender_single_render.py compares them with separate renders on every
bundled scene. ``nodes.restore_original_materials`` removes the added modifiers, groups and
materials like the rest of the setup; ``remove_aovs`` the view layer's AOVs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import bpy

from . import nodes as nodes_mod
from . import nodes_geometry, nodes_shader
from .nodes_equation import Graph

AOV_PREFIX = "phong_compare_"
AOV_TAG = "phong_compare_aovs"  # on the view layer: the AOV names added here


def aov_name(mode: str) -> str:
    return AOV_PREFIX + mode


def mode_attributes(mode: str) -> tuple[str, str]:
    """The attributes a further mode's geometry nodes store (colour, separate specular)."""
    return f"{nodes_shader.ATTRIBUTE}_{mode}", f"{nodes_shader.SPECULAR_ATTRIBUTE}_{mode}"


@dataclass
class AovReport:
    modes: list = field(default_factory=list)  # the modes added as AOVs
    errors: dict = field(default_factory=dict)  # mode -> why it could not be built (its runs fail)
    surface: bool = False  # the surface ids are an AOV of the render
    surface_objects: list = field(default_factory=list)  # per core mesh: its object's number (0: none)
    surface_error: str | None = None
    notes: list = field(default_factory=list)  # "<datablock>: what a mode's setup leaves out", as BuildReport's


def _generated_slots(ob, core_index):
    """(slot, core material index) of each slot of ``ob`` holding a generated material."""
    from .extract import material_key  # noqa: PLC0415

    out = []
    for slot in ob.material_slots:
        mat = slot.material
        if mat is None or not mat.get(nodes_shader.TAG):
            out.append((slot, None))
            continue
        key = material_key(mat.get(nodes_mod.ORIGINAL))
        out.append((slot, core_index.get(key)))
    return out


def _fog_group(materials, core_scene, plan):
    """The setup's fog group (found in its materials), or None without fog."""
    if not plan.fog:
        return None
    prefix = f"{nodes_shader.GROUP_PREFIX} Fog"
    for mat in materials:
        for node in mat.node_tree.nodes:
            if node.type == "GROUP" and node.node_tree is not None and node.node_tree.name.startswith(prefix):
                return node.node_tree
    return nodes_shader.build_fog_group(prefix, core_scene.fog)


def _add_aov_node(mat, colour_source, name: str, fog_group=None) -> None:
    """An AOV Output ``name`` in ``mat`` fed by ``colour_source`` (nodes_shader.material_colour's
    source, or a ('surface',) attribute read)."""
    g = Graph(mat.node_tree)
    if colour_source[0] == "surface":
        attr = g.new("ShaderNodeAttribute")
        attr.attribute_type = "GEOMETRY"
        attr.attribute_name = nodes_geometry.SURFACE_ATTRIBUTE
        colour = attr.outputs["Vector"]
    else:
        colour = nodes_shader.material_colour(g, colour_source, fog_group, attributes=colour_source[-1])
    node = g.new("ShaderNodeOutputAOV")
    node.name = node.label = name
    if hasattr(node, "aov_name"):
        node.aov_name = name
    else:  # Blender 2.9x / 3.x spelling
        node.name = name
    g.feed(node.inputs["Color"], colour)


def _view_layer_aov(bl_scene, name: str) -> None:
    for layer in bl_scene.view_layers:
        if name not in {a.name for a in layer.aovs}:
            aov = layer.aovs.add()
            aov.name, aov.type = name, "COLOR"
            layer[AOV_TAG] = list(layer.get(AOV_TAG, ())) + [name]


def remove_aovs(bl_scene) -> int:
    """Remove the view layers' AOVs ``add_mode_aovs`` added; returns how many."""
    removed = 0
    for layer in bl_scene.view_layers:
        names = set(layer.get(AOV_TAG, ()))
        for aov in [a for a in layer.aovs if a.name in names]:
            layer.aovs.remove(aov)
            removed += 1
        if AOV_TAG in layer:
            del layer[AOV_TAG]
    return removed


def add_mode_aovs(bl_scene, core_scene, modes, *, plan=None, surface: bool = False) -> AovReport:
    """Add ``modes`` (other than the built one) and, ``surface``, the surface ids as AOVs of
    the Phong node setup built on ``bl_scene`` (nodes.build_phong_nodes, with the same
    ``core_scene`` and ``plan``). A mode that cannot be built here is in ``errors``."""
    plan = nodes_mod.as_plan(plan, core_scene)
    report = AovReport()
    core_index = {m.name: i for i, m in enumerate(core_scene.materials)}
    objects, unlit = [], []
    for mesh in core_scene.meshes:
        ob = nodes_mod._source_object(mesh.name)
        if ob is not None and ob not in objects and ob.type == "MESH":
            objects.append(ob)
        elif ob is not None and ob.type != "MESH" and ob not in unlit:
            unlit.append(ob)
    report.notes += [note for mode in modes if mode != "phong" for note in _mode_notes(core_scene, mode, unlit)]
    materials = list({slot.material for ob in objects for slot, i in _generated_slots(ob, core_index)
                      if i is not None})
    light_objects = {}
    for i, light in enumerate(core_scene.lights):
        ob = bpy.data.objects.get(light.name)
        if ob is not None and ob.type == "LIGHT":
            light_objects[i] = ob
    fog_group = None
    further = any(m != "phong" for m in modes)  # a mode lit by geometry nodes (Gouraud, flat)
    swapped = _realize_swapped(objects, core_scene) if further else {}
    if swapped:  # the generated materials the swap puts on their evaluated meshes get the AOV outputs too
        dg = bpy.context.evaluated_depsgraph_get()
        for name in swapped:
            data = bpy.data.objects[name].evaluated_get(dg).data
            for m in getattr(data, "materials", ()):
                m = getattr(m, "original", m)
                if m is not None and m.get(nodes_shader.TAG) and m not in materials:
                    materials.append(m)
    # read from the evaluated meshes before any modifier is added here: each read after one is
    # added evaluates the scene again (0.24 s an object on a file with 57 grid lights)
    domains = {ob.name: nodes_geometry.evaluated_normals_domain(ob) for ob in objects} if further else {}
    uv_maps = {ob.name: nodes_geometry.render_uv_map(ob) for ob in objects} if further else {}
    for mode in modes:
        try:
            nodes_mod._check_supported(core_scene, mode)
            if mode == "phong":
                raise ValueError("per-pixel Phong is the combined pass of the built setup, not an AOV")
        except ValueError as e:
            report.errors[mode] = str(e)
            continue
        attributes = mode_attributes(mode)
        groups_before = set(bpy.data.node_groups)
        added = []
        shared: dict = {}  # nodes_geometry.group_key -> the group objects alike share
        try:
            for ob in objects:
                if ob.name in swapped:  # its own Geometry Nodes set the materials: the evaluated mesh's
                    values = swapped[ob.name] = swapped[ob.name] or nodes_mod._realized_slots(
                        ob, core_scene, core_index, plan)
                else:
                    values = [(core_scene.materials[i], plan.material_specular[i]) if i is not None else None
                              for _, i in _generated_slots(ob, core_index)]
                filler = next((v for v in values if v is not None), None)
                if filler is None:
                    continue
                slots = [v or filler for v in values]
                key = nodes_geometry.group_key(mode, slots, domains[ob.name], uv_maps[ob.name])
                group = shared.get(key)
                if group is None:
                    group = shared[key] = nodes_geometry.build_geometry_group(
                        f"{nodes_shader.GROUP_PREFIX} {mode.title()} AOV {ob.name}", core_scene, plan, mode,
                        slots, light_objects, bl_scene.camera, domains[ob.name], attributes=attributes,
                        uv_map=uv_maps[ob.name])
                mod = ob.modifiers.new(nodes_mod.MODIFIER, "NODES")
                mod.node_group = group
                added.append((ob, mod))
        except Exception as e:  # noqa: BLE001 - this mode fails, the others go on
            for ob, mod in added:
                ob.modifiers.remove(mod)
            for g in set(bpy.data.node_groups) - groups_before:
                bpy.data.node_groups.remove(g)
            report.errors[mode] = f"{type(e).__name__}: {e}"
            continue
        if fog_group is None:
            fog_group = _fog_group(materials, core_scene, plan)
        split = core_scene.shading.clamp_vertex_colors and core_scene.shading.separate_specular
        source = ("attribute", "split", attributes) if split else ("attribute", attributes)
        for mat in materials:
            _add_aov_node(mat, source, aov_name(mode), fog_group)
        _view_layer_aov(bl_scene, aov_name(mode))
        report.modes.append(mode)
    if surface:
        _add_surface(bl_scene, core_scene, objects, materials, report)
    return report


def _mode_notes(core_scene, mode: str, unlit) -> list[str]:
    """What the ``mode`` setup leaves out, named as the separate setups name it (nodes.py): objects
    that are not meshes (a curve or text object's evaluated mesh gets no geometry nodes, so
    Blender draws it unlit there while the core lights it), and textures the Geometry Nodes
    Image Texture does not sample as the core does (nodes_geometry.textures_built)."""
    notes = [nodes_mod.unlit_note(ob, mode) for ob in unlit]
    textures = {t.name: t for t in core_scene.textures}
    for m in core_scene.materials:
        left = sorted({t for t in (getattr(m, f"{k}_texture") for k in ("ambient", "diffuse", "emission"))
                       if t and not nodes_geometry.textures_built(mode, textures[t])})
        if left:
            notes.append(f"material '{m.name}': its textures ({', '.join(left)}) are not built for {mode} "
                         f"({nodes_geometry.TEXTURES_LEFT_OUT}); it uses the material's factors without them")
    return notes


def _realize_swapped(objects, core_scene) -> dict:
    """The objects whose own Geometry Nodes got the setup's material swap (nodes.py: instances, or
    materials set by the nodes, which the slots do not reach): {name: None}, their slots read
    later from the evaluated mesh (nodes._realized_slots). Those with instances get a Realize
    Instances modifier after the swap, as the separate Gouraud and flat setups realize them, so
    the modes' geometry groups light every instance's faces (the combined pass renders the same
    triangles realized)."""
    instanced = nodes_mod.instanced_objects(core_scene)
    out = {}
    for ob in objects:
        if not any(m.type == "NODES" and m.name == nodes_mod.MATERIALS_MODIFIER for m in ob.modifiers):
            continue
        out[ob.name] = None
        if ob.name in instanced:
            group = nodes_geometry.build_material_swap_group(
                f"{nodes_shader.GROUP_PREFIX} Realize {ob.name}", [], realize=True)
            ob.modifiers.new(nodes_mod.MODIFIER + " Realize", "NODES").node_group = group
    return out


def _add_surface(bl_scene, core_scene, objects, materials, report: AovReport) -> None:
    """The surface-id modifiers (numbers as nodes.build_surface_id_nodes gives them) and AOV."""
    if not nodes_geometry.supported():
        report.surface_error = f"the surface-id render needs Blender 4.2 or newer (this is {bpy.app.version_string})"
        return
    numbers = {}
    for mesh in core_scene.meshes:
        ob = nodes_mod._source_object(mesh.name)
        if ob is None or ob.type != "MESH":
            report.surface_objects.append(0)
            continue
        if ob.name not in numbers:
            numbers[ob.name] = len(numbers) + 1
            group = nodes_geometry.build_surface_id_group(f"{nodes_shader.GROUP_PREFIX} Surface ID {ob.name}",
                                                          numbers[ob.name])
            ob.modifiers.new(nodes_mod.MODIFIER, "NODES").node_group = group
        report.surface_objects.append(numbers[ob.name])
    for mat in materials:
        _add_aov_node(mat, ("surface",), aov_name("surface"))
    _view_layer_aov(bl_scene, aov_name("surface"))
    report.surface = True
