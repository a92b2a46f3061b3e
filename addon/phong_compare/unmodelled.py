"""What Blender draws in a file that the course's model (the core) does not: named, never ignored.

API (pipeline.run_task calls it; render_setup reads ``volume_only`` and ``volume_links``):

    scan(bl_scene) -> list[dict]      one entry per feature and datablock:
        kind      a key of KINDS ('texture', 'object_volume', ...)
        name      the datablock: "material 'Rock'", "camera 'Camera'", "world 'World'"
        detail    one line: what it is and what the comparison does with it
        objects   names of the objects whose pixels it changes (None: not tied to objects)
        scope     'objects' | 'image' (the whole picture) | 'lighting' (lit pixels, not known
                  before rendering) | 'background' | 'unknown' (hair, halos: where they land is
                  not known) | 'none' (converted, drawn as Blender evaluates it)
        runs      {'nodes': STATE, 'isolated': STATE, 'as-is': STATE} with STATE one of
                  'in picture' (Blender's image shows it, the core's does not), 'switched off'
                  (the render configuration removes it) or 'no effect' (not in that render)
    volume_only(ob) -> bool           an object that is a volume and nothing else (a Volume
                                      object, or a mesh whose materials have only a volume)
    volume_links(bl_scene, world=True) -> list of NodeLinks into Volume outputs

``nodes`` is the Phong node setup's render (Blender draws the core's equation: materials and
world light are replaced, so only what changes geometry, the camera or the image remains),
``isolated`` the native render's isolating configuration (render_setup.native_settings_list),
``as-is`` the native render as saved. The batch counts each feature's pixels from the surface
ids (objects) and calls a run "not comparable" where features it shows dominate the picture.

Runs in Blender 3.4 to 5.x; reads only (nothing is changed).
"""

from __future__ import annotations

import os

import bpy

KINDS = {
    "depth_of_field": "depth of field",
    "motion_blur": "motion blur",
    "object_volume": "object volume",
    "world_volume": "world volume",
    "light_nodes": "light node tree / IES",
    "area_light": "area light",
    "emission_lighting": "emission lighting other surfaces",
    "transparency": "transparency / alpha blending",
    "transmission": "transmission",
    "subsurface": "subsurface scattering",
    "normal_map": "normal / bump map",
    "displacement": "displacement",
    "texture": "texture",
    "vertex_colours": "vertex colours",
    "missing_image": "missing image",
    "hdri_world": "HDRI / textured world",
    "particles": "particles and hair",
    "curves_text": "curves and text",
    "grease_pencil": "grease pencil",
    "compositor": "compositor",
    "view_transform": "view transform / look / exposure",
    "shader": "shader the mapping does not cover",
    "holdout": "holdout / shadow catcher",
    "backface_culling": "back-face culling",
}

IN, OFF, NONE = "in picture", "switched off", "no effect"
_MATERIAL = {"nodes": NONE, "isolated": IN, "as-is": IN}  # a material's own look: native renders only
_EVERYWHERE = {"nodes": IN, "isolated": IN, "as-is": IN}
_AS_IS = {"nodes": OFF, "isolated": OFF, "as-is": IN}  # what both the deterministic and the isolating configuration remove
_NEVER = {"nodes": OFF, "isolated": OFF, "as-is": OFF}  # output settings: every render is taken before them

TEXTURE_NODES = {"TEX_IMAGE", "TEX_ENVIRONMENT", "TEX_NOISE", "TEX_VORONOI", "TEX_WAVE", "TEX_MUSGRAVE", "TEX_GRADIENT",
                 "TEX_MAGIC", "TEX_CHECKER", "TEX_BRICK", "TEX_SKY", "TEX_POINTDENSITY", "TEX_IES", "TEX_WHITE_NOISE",
                 "TEX_GABOR"}
COLOUR_ATTRIBUTE_NODES = {"VERTEX_COLOR", "ATTRIBUTE"}
SHADERS_MAPPED = {"BSDF_PRINCIPLED", "BSDF_DIFFUSE", "EMISSION"}
GEOMETRY_CONVERTED = {"CURVE", "FONT", "SURFACE", "META"}
# the objects whose holdout and shadow-catcher flags change the picture: those drawn as surfaces
# (files saved by 2.9x-3.x bring lights flagged as shadow catchers, which changes nothing)
HOLDOUT_TYPES = {"MESH", *GEOMETRY_CONVERTED}


def _feature(kind, name, detail, runs, objects=None, scope="objects"):
    return {"kind": kind, "name": name, "detail": detail, "objects": sorted(objects) if objects else None,
            "scope": scope, "runs": dict(runs)}


def _uses_nodes(block) -> bool:
    if bpy.app.version >= (5, 0, 0):
        return getattr(block, "node_tree", None) is not None
    return bool(getattr(block, "use_nodes", False)) and getattr(block, "node_tree", None) is not None


def _outputs(tree, kind):
    outs = [n for n in tree.nodes if n.type == kind]
    active = [n for n in outs if getattr(n, "is_active_output", False)]
    return active or outs[:1]


def _upstream(socket, seen=None):
    """Every node feeding ``socket`` (through groups' insides too), muted links left out."""
    seen = set() if seen is None else seen
    found = []
    stack = [socket]
    while stack:
        s = stack.pop()
        for link in getattr(s, "links", ()):
            if not link.is_valid or getattr(link, "is_muted", False):
                continue
            node = link.from_node
            if node.as_pointer() in seen:
                continue
            seen.add(node.as_pointer())
            found.append(node)
            stack.extend(node.inputs)
            tree = getattr(node, "node_tree", None)
            if node.type == "GROUP" and tree is not None:
                for out in (n for n in tree.nodes if n.type == "GROUP_OUTPUT"):
                    stack.extend(out.inputs)
    return found


def _socket_value(node, *names):
    for n in names:
        s = node.inputs.get(n)
        if s is not None:
            return s
    return None


def _nonzero(socket) -> bool:
    if socket is None:
        return False
    if socket.is_linked:  # a value from outside a group is not known here: textures upstream are named anyway
        return any(lk.from_node.type != "GROUP_INPUT" for lk in socket.links)
    v = socket.default_value
    try:
        return any(float(c) > 0.0 for c in v[:3])
    except TypeError:
        return float(v) > 0.0


def volume_only(ob) -> bool:
    """A Volume object, or a mesh whose every material has a volume and no surface."""
    if ob.type == "VOLUME":
        return True
    if ob.type != "MESH":
        return False
    mats = [s.material for s in ob.material_slots if s.material is not None]
    if not mats:
        return False
    for mat in mats:
        if not _uses_nodes(mat):
            return False
        outs = _outputs(mat.node_tree, "OUTPUT_MATERIAL")
        if not outs:
            return False
        o = outs[0]
        if o.inputs["Surface"].is_linked or not o.inputs["Volume"].is_linked:
            return False
    return True


def volume_links(bl_scene, world: bool = True) -> list:
    """The links into the Volume sockets of the scene's materials' (and world's) outputs."""
    links = []
    trees = []
    for mat in {s.material for ob in bl_scene.objects for s in getattr(ob, "material_slots", ()) if s.material}:
        if _uses_nodes(mat):
            trees.append((mat.node_tree, "OUTPUT_MATERIAL"))
    if world and bl_scene.world is not None and _uses_nodes(bl_scene.world):
        trees.append((bl_scene.world.node_tree, "OUTPUT_WORLD"))
    for tree, kind in trees:
        for out in _outputs(tree, kind):
            sock = out.inputs.get("Volume")
            if sock is not None:
                links += [lk for lk in sock.links if not getattr(lk, "is_muted", False)]
    return links


def _image_missing(img) -> bool:
    if img is None or img.packed_file is not None or img.source not in ("FILE", "SEQUENCE", "TILED"):
        return False
    path = bpy.path.abspath(img.filepath, library=img.library)
    if img.source == "TILED" and "<UDIM>" in path:
        return False  # tiles: not checked one by one
    return not os.path.isfile(path)


# ----------------------------------------------------------------------------- scan
def scan(bl_scene) -> list[dict]:
    """Every feature of ``bl_scene`` that changes Blender's picture and that the core does not model."""
    out: list[dict] = []
    out += _camera_and_output(bl_scene)
    out += _world(bl_scene.world)
    objs = [ob for ob in bl_scene.objects if not ob.hide_render]
    out += _objects(objs)
    out += _materials(objs)
    return out


def _camera_and_output(sc) -> list[dict]:
    out = []
    cam = sc.camera
    if cam is not None and cam.type == "CAMERA" and getattr(cam.data, "dof", None) is not None and cam.data.dof.use_dof:
        d = cam.data.dof
        focus = f"focus object '{d.focus_object.name}'" if d.focus_object else f"focus distance {d.focus_distance:.3g}"
        out.append(_feature("depth_of_field", f"camera '{cam.name}'",
                            f"depth of field (f/{d.aperture_fstop:.3g}, {focus}): switched off in the deterministic "
                            "and isolating renders, kept as saved (--native-as-is)", _AS_IS, scope="image"))
    if sc.render.use_motion_blur:
        out.append(_feature("motion_blur", f"scene '{sc.name}'",
                            "motion blur: switched off in the deterministic and isolating renders, kept as saved",
                            _AS_IS, scope="image"))
    vs = sc.view_settings
    changed = []
    if vs.view_transform != "Standard":
        changed.append(f"view transform {vs.view_transform}")
    if vs.look not in ("None", ""):
        changed.append(f"look {vs.look}")
    if vs.exposure != 0.0:
        changed.append(f"exposure {vs.exposure:.3g}")
    if vs.gamma != 1.0:
        changed.append(f"gamma {vs.gamma:.3g}")
    if vs.use_curve_mapping:
        changed.append("curves")
    if changed:
        out.append(_feature("view_transform", f"scene '{sc.name}'",
                            ", ".join(changed) + ": every render is compared in scene-linear before the view "
                            "transform (set to Standard, exposure 0); the file's own display differs", _NEVER,
                            scope="image"))
    if bpy.app.version >= (5, 0, 0):
        tree = getattr(sc, "compositing_node_group", None)
    else:
        tree = sc.node_tree if sc.use_nodes else None
    if tree is not None and sc.render.use_compositing and any(n.type not in ("R_LAYERS", "COMPOSITE", "VIEWER", "REROUTE",
                                                                           "GROUP_OUTPUT", "FRAME")
                                                            for n in tree.nodes):
        kinds = sorted({n.type for n in tree.nodes} - {"R_LAYERS", "COMPOSITE", "VIEWER", "REROUTE", "GROUP_OUTPUT", "FRAME"})
        out.append(_feature("compositor", f"scene '{sc.name}'",
                            f"compositor ({', '.join(kinds[:6])}): switched off, the render before compositing "
                            "is compared", _NEVER, scope="image"))
    return out


def _world(world) -> list[dict]:
    if world is None or not _uses_nodes(world):
        return []
    out = []
    name = f"world '{world.name}'"
    for o in _outputs(world.node_tree, "OUTPUT_WORLD"):
        vol = o.inputs.get("Volume")
        if vol is not None and vol.is_linked:
            out.append(_feature("world_volume", name, "world volume (fog over the whole view): switched off in the "
                                "deterministic and isolating renders, kept as saved", _AS_IS, scope="image"))
        surf = o.inputs.get("Surface")
        if surf is not None and surf.is_linked:
            tex = sorted({n.type for n in _upstream(surf) if n.type in TEXTURE_NODES})
            if tex:
                out.append(_feature("hdri_world", name,
                                    f"world colour from {', '.join(tex)}: the core's ambient and background use its "
                                    "unlinked value; the isolating render has no world light, as saved lights surfaces "
                                    "with it", {"nodes": NONE, "isolated": OFF, "as-is": IN}, scope="lighting"))
    return out


def _objects(objs) -> list[dict]:
    out = []
    by_kind: dict = {}
    for ob in objs:
        flags = [what for attr, what in (("is_holdout", "a holdout (a hole in the picture)"),
                                         ("is_shadow_catcher", "a Cycles shadow catcher (only the shadows it catches "
                                                               "are drawn)"))
                 if getattr(ob, attr, False)] if ob.type in HOLDOUT_TYPES else []
        if flags:
            out.append(_feature("holdout", f"object '{ob.name}'", " and ".join(flags) + ": switched off in the "
                                "deterministic and isolating renders, kept as saved", _AS_IS, [ob.name]))
        if ob.type == "LIGHT":
            light = ob.data
            if light.type == "AREA":
                out.append(_feature("area_light", f"light '{ob.name}'",
                                    f"area light ({light.shape.lower()}, {light.energy:.3g} W): the course's model has "
                                    "point, directional and spot lights only; it lights Blender's native renders, not "
                                    "the core's", {"nodes": NONE, "isolated": IN, "as-is": IN}, scope="lighting"))
            if _uses_nodes(light) and _light_tree_matters(light.node_tree):
                ies = any(n.type == "TEX_IES" for n in light.node_tree.nodes)
                out.append(_feature("light_nodes", f"light '{ob.name}'",
                                    ("an IES profile" if ies else "a light node tree") + " shapes its emission: the core "
                                    "takes its power and colour only", {"nodes": NONE, "isolated": IN, "as-is": IN},
                                    scope="lighting"))
            continue
        if ob.type in ("GPENCIL", "GREASEPENCIL"):
            out.append(_feature("grease_pencil", f"object '{ob.name}'", "grease pencil strokes: Blender draws them, the "
                                "core does not", _EVERYWHERE, [ob.name]))
            continue
        if ob.type in ("CURVES", "POINTCLOUD"):
            out.append(_feature("particles", f"object '{ob.name}'", f"{ob.type.lower()} object (hair curves or points): "
                                "Blender draws it, the core does not", _EVERYWHERE, [ob.name], scope="unknown"))
            continue
        if ob.type in GEOMETRY_CONVERTED:
            by_kind.setdefault(ob.type, []).append(ob.name)
        if volume_only(ob):
            what = "a Volume object" if ob.type == "VOLUME" else "a mesh with a volume material and no surface"
            out.append(_feature("object_volume", f"object '{ob.name}'",
                                f"{what}: switched off (hidden) in the deterministic and isolating renders, kept as saved",
                                _AS_IS, [ob.name]))
        for ps in getattr(ob, "particle_systems", ()):
            st = ps.settings
            if st.render_type in ("NONE",):
                continue
            shown = any(m.type == "PARTICLE_SYSTEM" and m.particle_system == ps and m.show_render for m in ob.modifiers)
            if not shown:
                continue
            if st.render_type in ("OBJECT", "COLLECTION"):  # instances in the depsgraph: the core draws them
                out.append(_feature("particles", f"object '{ob.name}'",
                                    f"particles '{st.name}' ({st.count}) instance objects: drawn as the instances "
                                    "Blender evaluates", {"nodes": NONE, "isolated": NONE, "as-is": NONE}, [ob.name],
                                    scope="none"))
                continue
            if st.type == "HAIR" and st.render_type == "PATH":
                detail = f"hair '{st.name}' ({st.count} strands): Blender draws the strands, the core does not"
            else:
                detail = f"particles '{st.name}' ({st.count}, drawn as {st.render_type.lower()}): the core does not draw them"
            # where the strands or halos land is not known before rendering: their pixels are not counted
            out.append(_feature("particles", f"object '{ob.name}'", detail, _EVERYWHERE, [ob.name], scope="unknown"))
    for kind, names in by_kind.items():
        label = {"CURVE": "curve", "FONT": "text", "SURFACE": "NURBS surface", "META": "metaball"}[kind]
        out.append(_feature("curves_text", ", ".join(f"object '{n}'" for n in names[:4]) + (" ..." if len(names) > 4 else ""),
                            f"{len(names)} {label} object(s): drawn from the mesh Blender evaluates for them (bevel, "
                            "extrusion, outlines); their own curve or text settings are not modelled further",
                            {"nodes": NONE, "isolated": NONE, "as-is": NONE}, names, scope="none"))
    return out


def _light_tree_matters(tree) -> bool:
    """Whether a light's node tree does more than an Emission of its own colour at strength 1."""
    outs = _outputs(tree, "OUTPUT_LIGHT")
    if not outs or not outs[0].inputs["Surface"].is_linked:
        return False
    nodes = _upstream(outs[0].inputs["Surface"])
    if len(nodes) != 1 or nodes[0].type != "EMISSION":
        return True
    em = nodes[0]
    strength = _socket_value(em, "Strength")
    colour = _socket_value(em, "Color")
    return bool((strength is not None and (strength.is_linked or abs(strength.default_value - 1.0) > 1e-6))
                or (colour is not None and (colour.is_linked or any(abs(c - 1.0) > 1e-6 for c in colour.default_value[:3]))))


def _materials(objs) -> list[dict]:
    users: dict = {}
    for ob in objs:
        if volume_only(ob) or ob.type not in ("MESH", *GEOMETRY_CONVERTED):
            continue
        for s in ob.material_slots:
            if s.material is not None:
                users.setdefault(s.material.name_full, (s.material, set()))[1].add(ob.name)
    out = []
    for key in sorted(users):
        mat, obs = users[key]
        out += _material(mat, obs)
    return out


def _material(mat, obs) -> list[dict]:
    name = f"material '{mat.name}'"
    out = []
    blend = getattr(mat, "surface_render_method", None)  # 4.2+: 'DITHERED' | 'BLENDED'
    legacy_blend = getattr(mat, "blend_method", "OPAQUE")
    if blend == "BLENDED" or (blend is None and legacy_blend in ("BLEND", "HASHED", "CLIP")):
        out.append(_feature("transparency", name, f"alpha blending ({blend or legacy_blend}) in EEVEE: the core draws "
                            "it opaque", _MATERIAL, obs))
    if getattr(mat, "use_backface_culling", False):
        out.append(_feature("backface_culling", name, "back-face culling: EEVEE leaves out the faces seen from "
                            "behind (Cycles and the core draw them): switched off in the isolating render, kept as "
                            "saved", {"nodes": NONE, "isolated": OFF, "as-is": IN}, obs))
    if not _uses_nodes(mat):
        return out
    tree = mat.node_tree
    outs = _outputs(tree, "OUTPUT_MATERIAL")
    if not outs:
        return out
    o = outs[0]
    disp = o.inputs.get("Displacement")
    if disp is not None and disp.is_linked:
        method = getattr(getattr(mat, "cycles", None), "displacement_method", None) or getattr(mat, "displacement_method", "BUMP")
        out.append(_feature("displacement", name, f"material displacement ({method.lower()}): "
                            + ("moves the surface in Cycles" if method != "BUMP" else "bumps the shading normal")
                            + "; the core uses the mesh as it is", _MATERIAL, obs))
    vol = o.inputs.get("Volume")
    if vol is not None and vol.is_linked and o.inputs["Surface"].is_linked:
        out.append(_feature("object_volume", name, "a volume inside a surface: switched off (its link muted) in the "
                            "isolating render, kept as saved", {"nodes": NONE, "isolated": OFF, "as-is": IN}, obs))
    surf = o.inputs["Surface"]
    if not surf.is_linked:
        return out
    nodes = _upstream(surf)
    types = {n.type for n in nodes}
    tex = sorted(types & TEXTURE_NODES)
    if tex:
        out.append(_feature("texture", name, f"textures ({', '.join(tex)}) feed the shader: the core takes the inputs' "
                            "unlinked values", _MATERIAL, obs))
    missing = sorted({n.image.name for n in nodes if n.type in ("TEX_IMAGE", "TEX_ENVIRONMENT")
                      and _image_missing(getattr(n, "image", None))})
    if missing:
        out.append(_feature("missing_image", name, f"image(s) {', '.join(repr(m) for m in missing)} not found: Blender "
                            "draws them magenta", _MATERIAL, obs))
    scripts = sorted(n.name for n in nodes if n.type == "SCRIPT")
    if scripts:
        out.append(_feature("shader", name, f"Open Shading Language script node(s) ({', '.join(scripts[:3])}): the core "
                            "cannot run them; the deterministic and isolating renders shade with SVM, where a script "
                            "node gives nothing, as saved keeps the file's shading system",
                            {"nodes": NONE, "isolated": OFF, "as-is": IN}, obs))
    if types & COLOUR_ATTRIBUTE_NODES:
        out.append(_feature("vertex_colours", name, "colour attributes (vertex colours) feed the shader: the core takes "
                            "the inputs' unlinked values", _MATERIAL, obs))
    if types & {"NORMAL_MAP", "BUMP"} or any(s.name == "Normal" and s.is_linked for n in nodes
                                              if n.type.startswith("BSDF") for s in n.inputs):
        out.append(_feature("normal_map", name, "a normal or bump map bends the shading normal: the core uses the "
                            "mesh's normals", _MATERIAL, obs))
    shaders = [n for n in nodes if n.type.startswith("BSDF") or n.type in ("EMISSION", "SUBSURFACE_SCATTERING",
                                                                          "HOLDOUT", "ADD_SHADER", "MIX_SHADER",
                                                                          "EEVEE_SPECULAR", "BACKGROUND")]
    transmission = [n for n in shaders if n.type in ("BSDF_GLASS", "BSDF_REFRACTION")
                    or (n.type == "BSDF_PRINCIPLED" and _nonzero(_socket_value(n, "Transmission Weight", "Transmission")))]
    if transmission:
        out.append(_feature("transmission", name, f"transmission ({transmission[0].name}): light through the surface; "
                            "the core draws it opaque", _MATERIAL, obs))
    sss = [n for n in shaders if n.type == "SUBSURFACE_SCATTERING"
           or (n.type == "BSDF_PRINCIPLED" and _nonzero(_socket_value(n, "Subsurface Weight", "Subsurface")))]
    if sss:
        out.append(_feature("subsurface", name, f"subsurface scattering ({sss[0].name}): the core has none", _MATERIAL, obs))
    alpha = [n for n in shaders if n.type in ("BSDF_TRANSPARENT", "HOLDOUT")
             or (n.type == "BSDF_PRINCIPLED" and (lambda s: s is not None and (s.is_linked or s.default_value < 1.0))(
                 _socket_value(n, "Alpha")))]
    if alpha and not any(f["kind"] == "transparency" for f in out):
        out.append(_feature("transparency", name, f"transparency ({alpha[0].name}): the core draws the surface opaque",
                            _MATERIAL, obs))
    emissive = [n for n in shaders if n.type == "EMISSION" and _nonzero(_socket_value(n, "Strength"))
                and _nonzero(_socket_value(n, "Color"))
                or (n.type == "BSDF_PRINCIPLED" and _nonzero(_socket_value(n, "Emission Strength"))
                    and _nonzero(_socket_value(n, "Emission Color", "Emission")))]
    if emissive:
        out.append(_feature("emission_lighting", name, "an emissive surface lights the others in Blender (the core's "
                            "emission lights nothing): switched off in the isolating render, kept as saved",
                            {"nodes": NONE, "isolated": OFF, "as-is": IN}, obs, scope="lighting"))
    unmapped = sorted({n.type for n in shaders} - SHADERS_MAPPED - {"BSDF_TRANSPARENT", "BSDF_GLASS", "BSDF_REFRACTION",
                                                                    "SUBSURFACE_SCATTERING"})
    if unmapped:
        out.append(_feature("shader", name, f"shader nodes {', '.join(unmapped)}: outside the mapping (Principled, "
                            "Diffuse, Emission)", _MATERIAL, obs))
    return out
