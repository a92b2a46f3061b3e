"""The Phong node setup in Blender: build it for a scene, and take it away again.

API (pipeline.py calls it; operators, the batch and the tests go through the pipeline):

    build_phong_nodes(bl_scene, core_scene=None, *, mode=None, plan=None, live=False) -> BuildReport
    build_surface_id_nodes(bl_scene, core_scene) -> SurfaceIdReport
    restore_original_materials(bl_scene) -> RestoreReport
    NodePlan.from_scene(core_scene)       which nodes the scene needs

``core_scene`` is what ``extract.extract_scene(bl_scene)`` returns (extracted here when None):
it supplies the Phong coefficients, the lights and the shading options, so Blender evaluates
exactly the equation the core renders. ``mode`` ('phong', 'gouraud', 'flat'; default the scene's
shading mode) picks where the equation is evaluated:

- phong: a shader node group per pixel (nodes_shader.py), light positions driven live;
- gouraud / flat: a Geometry Nodes modifier per object writes the lit colour per corner / per
  face into the FLOAT_COLOR attribute 'phong_color' (nodes_geometry.py; Blender 4.2+), and the
  material reads it; Blender interpolates it. Lights and camera are Object Info nodes (live).

Every material is an Emission shader of strength 1, optionally fogged (Camera Data).

Non-destructive: each material the scene's faces use is replaced in its slots by a generated
copy '<name> [Phong]' whose ID property 'phong_compare_original' points at the original (which
is never modified, and stays referenced, so saving the file keeps it). Faces without a
material get a generated '(no material) [Phong]' (a slot is added when the object had none).
``restore_original_materials`` puts every slot back, removes the added slots, the modifiers
and every generated material and node group: the scene is then as before the build. Building
twice restores first. Generated data carries the ID property 'phong_compare_generated'.

``build_surface_id_nodes`` sets up, the same non-destructive way, the surface-id render
(render_setup.render_surface_ids): every face emits its object's number and its polygon index,
so a batch can tell pixels where Blender shows another surface than the core from shading
differences (Blender 4.2+).

``plan``: which lights, terms and fog to build. None = the core's own shading plan
(``phong_core.plan.make_plan``, what ``phong_core.render`` uses by default), so both sides model
the same terms: no fog nodes without fog, no specular nodes where Ks or the light's specular is
zero, no ambient or diffuse nodes where they are zero, no nodes for a culled light. A
``NodePlan``, or any plan whose ``lights[i]`` has active (or include), ambient, diffuse and
specular (the core's ``ShadingPlan``, e.g. ``make_plan(scene, full=True)``), is also accepted.

``live=True`` (the add-on's Build button, live.py): a setup that follows later edits of the
materials' Phong values without a rebuild. The plan is ``NodePlan.for_editing`` (every term of
every light, no culling: no later value can need a node that is missing), the generated
materials carry ``LIVE``, and the geometry groups keep each material value in a named node
(``nodes_geometry.write_slot_values``); per-pixel materials hold theirs as inputs of the
Phong group node already (``nodes_shader.write_material_values``). Zero terms then cost nodes
that add exact zeros, and culled lights add at most the plan's culling bound: the Compare
renders build the core's own plan, as the batch does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import bpy

from . import nodes_equation, nodes_geometry, nodes_shader
from .core import module as core_module
from .nodes_shader import GROUP_PREFIX, TAG

ORIGINAL = "phong_compare_original"
ADDED_SLOT = "phong_compare_added_slot"
MODIFIER = "PhongCompare"
MATERIALS_MODIFIER = MODIFIER + " Materials"  # the material swap after an object's own Geometry Nodes
SUFFIX = " [Phong]"
LIVE = "phong_compare_live"  # on generated materials of a live setup
MODES = ("phong", "gouraud", "flat")


# ----------------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class LightPlan:
    include: bool  # build any node for this light
    specular: bool  # its specular term (Is Ks != 0)
    ambient: bool  # its ambient term (Ia_l Ka != 0)
    diffuse: bool = True  # its diffuse term (Id Kd != 0)


@dataclass(frozen=True)
class NodePlan:
    lights: tuple  # LightPlan per core light, in order
    fog: bool
    material_specular: tuple  # per core material: needs specular nodes

    @classmethod
    def from_scene(cls, scene) -> "NodePlan":
        """The core's shading plan (phong_core/plan.py: zero terms skipped, negligible lights
        culled), so Blender models exactly the terms the core renders."""
        return cls.from_core_plan(core_module("plan").make_plan(scene), scene)

    @classmethod
    def for_editing(cls, scene) -> "NodePlan":
        """Every term of every light (the core's full plan): the setup stays right whatever
        values the materials get later (a zero Ks made non-zero, a dim light moved close)."""
        return cls.from_core_plan(core_module("plan").make_plan(scene, full=True), scene)

    @classmethod
    def from_core_plan(cls, plan, scene) -> "NodePlan":
        """Adapt any plan whose ``lights[i]`` has active/include, ambient, diffuse, specular."""
        lights = []
        for p in plan.lights:
            include = getattr(p, "active", None)
            if include is None:
                include = getattr(p, "include", True)
            lights.append(LightPlan(include=bool(include), specular=bool(getattr(p, "specular", True)),
                                    ambient=bool(getattr(p, "ambient", True)), diffuse=bool(getattr(p, "diffuse", True))))
        if len(lights) != len(scene.lights):
            raise ValueError(f"plan has {len(lights)} lights, the scene {len(scene.lights)}")
        any_is = any(lp.include and lp.specular for lp in lights)
        mat_spec = getattr(plan, "material_specular", None)
        if mat_spec is None:
            mat_spec = tuple(any(m.specular) and any_is for m in scene.materials)
        return cls(lights=tuple(lights), fog=bool(getattr(plan, "fog", scene.fog.mode != "off")),
                   material_specular=tuple(bool(x) for x in mat_spec))


def as_plan(plan, scene) -> NodePlan:
    if plan is None:
        return NodePlan.from_scene(scene)
    if isinstance(plan, NodePlan):
        return plan
    return NodePlan.from_core_plan(plan, scene)


# ----------------------------------------------------------------------------- reports
@dataclass
class BuildReport:
    mode: str
    materials: list = field(default_factory=list)  # generated material names
    objects: list = field(default_factory=list)  # objects whose slots (and modifiers) changed
    lights_live: list = field(default_factory=list)  # lights that follow their object
    lights_fixed: list = field(default_factory=list)  # lights built as constants (instances)
    node_groups: dict = field(default_factory=dict)  # group name -> node count
    notes: list = field(default_factory=list)


@dataclass
class RestoreReport:
    slots_restored: int = 0
    slots_removed: int = 0
    modifiers_removed: int = 0
    materials_removed: int = 0
    node_groups_removed: int = 0


# ----------------------------------------------------------------------------- build
def _source_object(mesh_name: str):
    """The Blender object of a core mesh (instances name their source: 'X (instance ...)')."""
    ob = bpy.data.objects.get(mesh_name)
    if ob is None and " (instance " in mesh_name:
        ob = bpy.data.objects.get(mesh_name.split(" (instance ")[0])
    return ob


def _check_supported(core_scene, mode):
    sh = core_scene.shading
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
    if sh.interpolation != "perspective":
        raise ValueError("screen-space (affine) interpolation has no Blender equivalent: use 'perspective'")
    if mode == "flat" and sh.flat != "centroid":
        raise ValueError("flat shading at the provoking vertex has no Blender equivalent (Blender's faces are "
                         "polygons, not GL triangles): use the 'centroid' convention")
    if sh.backface_culling:
        raise ValueError("back-face culling is not built in the Blender node setup")
    if mode != "phong" and not nodes_geometry.supported():
        raise ValueError(f"{mode} shading needs Blender 4.2 or newer (this is {bpy.app.version_string}); "
                         "per-pixel Phong works here")


def build_phong_nodes(bl_scene, core_scene=None, *, mode=None, plan=None, live=False) -> BuildReport:
    """Build the Phong node setup for ``bl_scene`` (see the module docstring)."""
    restore_original_materials(bl_scene)
    report = BuildReport(mode="")
    if core_scene is None:
        from .extract import extract_scene  # noqa: PLC0415
        core_scene, skipped = extract_scene(bl_scene)
        report.notes += [f"{n}: {r}" for n, r in skipped]
    mode = mode or core_scene.shading.mode
    report.mode = mode
    _check_supported(core_scene, mode)
    plan = NodePlan.for_editing(core_scene) if live and plan is None else as_plan(plan, core_scene)
    from .extract import NO_MATERIAL, material_key  # noqa: PLC0415

    core_index = {m.name: i for i, m in enumerate(core_scene.materials)}
    textures = {t.name: t for t in core_scene.textures}
    light_objects = {}
    for i, light in enumerate(core_scene.lights):
        ob = bpy.data.objects.get(light.name)
        if ob is not None and ob.type == "LIGHT":
            light_objects[i] = ob
            report.lights_live.append(light.name)
        elif plan.lights[i].include:
            report.lights_fixed.append(light.name)
    camera_ob = bl_scene.camera

    fog_group = None
    if plan.fog:
        fog_group = nodes_shader.build_fog_group(f"{GROUP_PREFIX} Fog", core_scene.fog)
    phong_groups = {}

    def phong_group(specular: bool):
        if specular not in phong_groups:
            name = f"{GROUP_PREFIX} Phong" + ("" if specular else " (no specular)")
            phong_groups[specular] = nodes_shader.build_phong_group(name, core_scene, plan, light_objects, camera_ob,
                                                                    specular=specular)
        return phong_groups[specular]

    generated = {}  # material key -> generated material

    def phong_material(orig, key):
        if key in generated:
            return generated[key]
        i = core_index[key]
        values = core_scene.materials[i]
        base = NO_MATERIAL if orig is None else orig.name
        mat = bpy.data.materials.new(base + SUFFIX)
        if mat.node_tree is None:
            mat.use_nodes = True  # Blender < 5: new materials may have no node tree
        if orig is not None:
            mat[ORIGINAL] = orig
            # Solid view and the viewport display keep the original's look (not the new grey)
            for attr in ("diffuse_color", "metallic", "roughness"):
                setattr(mat, attr, getattr(orig, attr))
        nodes_shader.tag(mat)
        if live:
            mat[LIVE] = 1
        if mode == "phong":
            group = phong_group(plan.material_specular[i])
            source = ("group", group, {k: getattr(values, k) for k in ("ambient", "diffuse", "specular", "emission",
                                                                        "shininess", "toon_bands", "toon_edges")},
                      {sock: textures[getattr(values, f"{kind}_texture")] for sock, kind in
                       (("Ka", "ambient"), ("Kd", "diffuse"), ("Ke", "emission")) if getattr(values, f"{kind}_texture")})
        elif core_scene.shading.clamp_vertex_colors and core_scene.shading.separate_specular:
            source = ("attribute", "split")
        else:
            source = ("attribute",)
        left_out = [t for t in (getattr(values, f"{k}_texture") for k in ("ambient", "diffuse", "emission"))
                    if t and not nodes_geometry.textures_built(mode, textures[t])]
        if mode != "phong" and left_out:
            report.notes.append(f"{base}: textures are not built for {mode} ({nodes_geometry.TEXTURES_LEFT_OUT}); "
                                "it uses the material's factors without them")
        nodes_shader.build_material_tree(mat, source, fog_group)
        generated[key] = mat
        report.materials.append(mat.name)
        return mat

    if mode != "phong":
        held = sorted({n.split(" from ", 1)[1][:-1] for n in (m.name for m in core_scene.meshes)
                       if " (instance " in n and " from " in n and n.split(" (instance ")[0] != n.split(" from ", 1)[1][:-1]})
        for parent in held:  # one modifier lights an object once, where the object itself stands
            report.notes.append(f"{parent}: its collection instances are lit where their source objects stand "
                                f"({mode} evaluates the equation in each source object's modifier): per-pixel Phong "
                                "lights them where they are")
    objects = []
    keys_of: dict = {}  # object name -> the core materials its meshes (instances included) use
    for mesh in core_scene.meshes:
        ob = _source_object(mesh.name)
        if ob is not None:
            used = {int(k) for k in set(mesh.material_index.tolist())}
            keys_of.setdefault(ob.name, set()).update(core_scene.materials[k].name for k in used)
        if ob is None or ob in objects:
            if ob is None:
                report.notes.append(f"{mesh.name}: no Blender object of that name; not set up")
            continue
        objects.append(ob)
    by_key = {material_key(m): m for m in bpy.data.materials if not _is_generated(m)}
    instanced = instanced_objects(core_scene)
    shared_groups: dict = {}  # nodes_geometry.group_key -> the geometry group objects alike share
    for ob in objects:
        if len(ob.material_slots) == 0 and ob.type == "MESH":
            ob.data.materials.append(None)
            ob[ADDED_SLOT] = 1
        slot_materials = []
        slot_keys = set()
        for slot in ob.material_slots:
            key = material_key(slot.material)
            slot_keys.add(key)
            if key not in core_index:
                slot_materials.append(None)  # no extracted face uses it
                continue
            i = core_index[key]
            slot_materials.append((core_scene.materials[i], plan.material_specular[i]))
            slot.material = phong_material(slot.material, key)
        if nodes_geometry.makes_geometry(ob) and (ob.name in instanced or not keys_of.get(ob.name, set()) <= slot_keys):
            # its own Geometry Nodes set materials the slots do not reach (instances on points,
            # Set Material): swap them for the generated ones on the evaluated geometry too. Not
            # where they only make a mesh that takes the object's own slots (a primitive): the
            # slots already hold the generated materials, and that mesh needs no realizing
            pairs = [(by_key.get(key), phong_material(by_key.get(key), key))
                     for key in sorted(keys_of.get(ob.name, ())) if key in by_key or key == NO_MATERIAL]
            realize = mode != "phong" and ob.type == "MESH"
            group = nodes_geometry.build_material_swap_group(f"{GROUP_PREFIX} Materials {ob.name}", pairs, realize)
            ob.modifiers.new(MATERIALS_MODIFIER, "NODES").node_group = group
            report.node_groups[group.name] = len(group.nodes)
            if realize:  # the lighting group indexes the realized mesh's materials
                slot_materials = _realized_slots(ob, core_scene, core_index, plan)
        if mode != "phong" and ob.type != "MESH":
            report.notes.append(unlit_note(ob, mode))
        elif mode != "phong":
            filler = next((s for s in slot_materials if s is not None), None)
            if filler is None:
                continue
            slots = [s or filler for s in slot_materials] or [filler]
            domain, uv_map = nodes_geometry.evaluated_normals_domain(ob), nodes_geometry.render_uv_map(ob)
            key = nodes_geometry.group_key(mode, slots, domain, uv_map)
            group = shared_groups.get(key) if not live else None
            if group is None:
                group = shared_groups[key] = nodes_geometry.build_geometry_group(
                    f"{GROUP_PREFIX} {mode.title()} {ob.name}", core_scene, plan, mode, slots, light_objects,
                    camera_ob, domain, live=live, uv_map=uv_map)
            mod = ob.modifiers.new(MODIFIER, "NODES")
            mod.node_group = group
            report.node_groups[group.name] = len(group.nodes)
        report.objects.append(ob.name)
    for g in list(phong_groups.values()) + ([fog_group] if fog_group else []):
        report.node_groups[g.name] = len(g.nodes)
    for g in bpy.data.node_groups:  # the light groups the equation shares between lights (nodes_equation)
        if g.get(nodes_equation.LIGHT_GROUP_KEY) is not None and _is_generated(g):
            report.node_groups[g.name] = len(g.nodes)
    return report


def instanced_objects(core_scene) -> set:
    """Names of the objects whose instances the core scene holds (meshes '<object> (instance ...)')."""
    return {m.name.split(" (instance ")[0] for m in core_scene.meshes if " (instance " in m.name}


def unlit_note(ob, mode: str) -> str:
    """The note of an object the ``mode`` (Gouraud, flat) setup cannot light: not a mesh."""
    return (f"{ob.name}: a {ob.type} object gets no geometry nodes; {mode} lights only meshes per corner/face "
            "in Blender (unlit there, lit by the core)")


def _realized_slots(ob, core_scene, core_index, plan):
    """(core Material, has_specular) per material of ``ob``'s evaluated (realized) mesh, or None
    where no extracted face uses it: the order its material indices refer to."""
    from .extract import NO_MATERIAL, material_key  # noqa: PLC0415

    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()
    out = []
    for mat in ob.evaluated_get(dg).data.materials:
        if mat is not None and _is_generated(mat):
            mat = mat.get(ORIGINAL)
        key = material_key(mat) if mat is not None else NO_MATERIAL
        i = core_index.get(key)
        out.append(None if i is None else (core_scene.materials[i], plan.material_specular[i]))
    return out


@dataclass
class SurfaceIdReport:
    objects: list = field(default_factory=list)  # per core mesh: its object's number (0: none)
    notes: list = field(default_factory=list)


def build_surface_id_nodes(bl_scene, core_scene) -> SurfaceIdReport:
    """Replace every material of the core scene's objects by an Emission of the face attribute
    ``nodes_geometry.SURFACE_ATTRIBUTE`` written by a Geometry Nodes modifier (object number
    from 1 in the order of ``core_scene.meshes``; instances share their object's number)."""
    restore_original_materials(bl_scene)
    if not nodes_geometry.supported():
        raise ValueError(f"the surface-id render needs Blender 4.2 or newer (this is {bpy.app.version_string})")
    report = SurfaceIdReport()
    numbers, generated = {}, {}
    for mesh in core_scene.meshes:
        ob = _source_object(mesh.name)
        if ob is None or ob.type != "MESH":
            report.objects.append(0)
            report.notes.append(f"{mesh.name}: no mesh object of that name: its pixels are not identified")
            continue
        if ob.name not in numbers:
            numbers[ob.name] = len(numbers) + 1
            if len(ob.material_slots) == 0:
                ob.data.materials.append(None)
                ob[ADDED_SLOT] = 1
            for slot in ob.material_slots:
                if _is_generated(slot.material):
                    continue  # a mesh shared with an object set up already
                key = slot.material.name_full if slot.material is not None else None
                if key not in generated:
                    mat = bpy.data.materials.new((slot.material.name if slot.material else "(no material)") + " [Phong ID]")
                    if mat.node_tree is None:
                        mat.use_nodes = True
                    if slot.material is not None:
                        mat[ORIGINAL] = slot.material
                    nodes_shader.tag(mat)
                    nodes_shader.build_surface_id_tree(mat, nodes_geometry.SURFACE_ATTRIBUTE)
                    generated[key] = mat
                slot.material = generated[key]
            group = nodes_geometry.build_surface_id_group(f"{GROUP_PREFIX} Surface ID {ob.name}", numbers[ob.name])
            ob.modifiers.new(MODIFIER, "NODES").node_group = group
        report.objects.append(numbers[ob.name])
    return report


# ----------------------------------------------------------------------------- restore
def _is_generated(id_block) -> bool:
    return id_block is not None and bool(id_block.get(TAG))


def _remove_last_slot(ob):
    """Remove the object's last material slot (Mesh.materials.pop leaves the object's slot)."""
    ob.active_material_index = len(ob.material_slots) - 1
    with bpy.context.temp_override(object=ob, active_object=ob):
        bpy.ops.object.material_slot_remove()


def restore_original_materials(bl_scene) -> RestoreReport:
    """Undo ``build_phong_nodes`` for ``bl_scene`` (a no-op when nothing was built)."""
    rep = RestoreReport()
    for ob in bl_scene.objects:
        for slot in ob.material_slots:
            if _is_generated(slot.material):
                slot.material = slot.material.get(ORIGINAL)
                rep.slots_restored += 1
        if ob.get(ADDED_SLOT):
            if len(ob.material_slots) > 0:
                _remove_last_slot(ob)
                rep.slots_removed += 1
            del ob[ADDED_SLOT]
        for mod in list(ob.modifiers):
            if mod.type == "NODES" and _is_generated(mod.node_group):
                ob.modifiers.remove(mod)
                rep.modifiers_removed += 1
    for mat in [m for m in bpy.data.materials if _is_generated(m)]:
        if mat.users == 0:
            bpy.data.materials.remove(mat)
            rep.materials_removed += 1
    for _ in range(2):  # groups used by other groups go on the second pass
        for group in [g for g in bpy.data.node_groups if _is_generated(g)]:
            if group.users == 0:
                bpy.data.node_groups.remove(group)
                rep.node_groups_removed += 1
    return rep
