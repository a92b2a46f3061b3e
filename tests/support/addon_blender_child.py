"""Runs inside Blender for tests/test_addon_*.py: installs the built add-on, uses it, reports.

Run as ``python tests/support/addon_blender_child.py ARGS`` (the bpy module) or
``blender -b --factory-startup --python-exit-code 1 -P tests/support/addon_blender_child.py -- ARGS``
(a real Blender, e.g. Debian's 3.4 with Python 3.11: so no pytest and nothing newer than 3.11
here). The user folders must point at a temporary directory (the caller sets
BLENDER_USER_RESOURCES, or BLENDER_USER_SCRIPTS/CONFIG for Blender 3.x).

ARGS: --zip ZIP --kind extension|legacy --steps a,b,... --out RESULT.json [--images DIR]
[--backend NUMPY|AUTO|NUMBA] (the scenes' Core Backend, NUMPY by default)
Each step records what it observed in the JSON (never what it expected: the test decides).
Steps: install, classes, no_images, operators, bad_states, fit, default_cube, live, notes,
persist, disable, enable, uninstall; with a UI (xvfb-run): gui_show, gui_panels, gui_fit,
gui_live, gui_undo, gui_cancel, gui_ladder, gui_walk (--scenes DIR, --shots a,b). A step may be a generator: with a UI it yields the seconds to
wait (the UI draws, timers and modal operators run in between); in background mode it runs
through.
"""

import json
import os
import sys
import traceback

import bpy

PKG = "phong_compare"


def argv():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    out = {}
    for i in range(0, len(args), 2):
        out[args[i].lstrip("-")] = args[i + 1]
    return out


def module_name(kind):
    return "bl_ext.user_default." + PKG if kind == "extension" else PKG


def phong_types():
    return sorted(n for n in dir(bpy.types) if n.startswith("PHONG_"))


def properties_present():
    return {t.__name__: hasattr(t, "phong") for t in (bpy.types.Material, bpy.types.Light, bpy.types.Scene)}


def files_under(root):
    found = []
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            found.append(os.path.relpath(os.path.join(dirpath, f), root))
    return sorted(found)


def addon_dir(kind):
    if kind == "extension":
        return os.path.join(bpy.utils.user_resource("EXTENSIONS"), "user_default", PKG)
    return os.path.join(bpy.utils.user_resource("SCRIPTS"), "addons", PKG)


def wheel_site_packages():
    if kind_global == "extension":
        local = os.path.join(bpy.utils.user_resource("EXTENSIONS"), ".local")
        return files_under(local)
    return []


# ----------------------------------------------------------------------------- steps
def step_install(r, a):
    if a["kind"] == "extension":
        repos = [repo.module for repo in bpy.context.preferences.extensions.repos]
        r["repos"] = repos
        r["install"] = sorted(bpy.ops.extensions.package_install_files(
            filepath=a["zip"], repo="user_default", enable_on_install=True))
    else:
        try:
            r["install"] = sorted(bpy.ops.preferences.addon_install(filepath=a["zip"]))
        except RuntimeError as e:
            # Blender 4.2's addon_install ends with context.area.tag_redraw(), after installing
            # the files (like 3.x's addon_remove below); in background mode there is no area
            if "tag_redraw" not in str(e) or not os.path.isdir(addon_dir(a["kind"])):
                raise
            r["install"] = ["FINISHED"]
            r["install_note"] = "addon_install raised on context.area.tag_redraw() (no area in background)"
        r["enable_op"] = sorted(bpy.ops.preferences.addon_enable(module=PKG))
    r["installed_files"] = files_under(addon_dir(a["kind"]))
    r["wheel_files"] = len(wheel_site_packages())
    step_classes(r, a, "after_install")


CLASS_REFS = {}  # name -> class, kept across disable so is_registered can still be asked


def pointer_types():
    out = {}
    for t in (bpy.types.Material, bpy.types.Light, bpy.types.Scene):
        prop = t.bl_rna.properties.get("phong")
        out[t.__name__] = prop.fixed_type.identifier if prop is not None else None
    return out


def step_classes(r, a, tag="classes"):
    mod = sys.modules.get(module_name(a["kind"]))
    for sub in getattr(mod, "MODULES", ()):
        for cls in getattr(sub, "classes", ()):
            CLASS_REFS[cls.__name__] = cls
    r[tag] = {
        "enabled": module_name(a["kind"]) in bpy.context.preferences.addons.keys(),
        "types": phong_types(),
        "registered": sorted(n for n, c in CLASS_REFS.items() if c.is_registered),
        "known": sorted(CLASS_REFS),
        "pointers": pointer_types(),
        "properties": properties_present(),
        "core_module": getattr(getattr(mod, "core", None), "pc", None).__name__ if mod and hasattr(mod, "core") else None,
        "layout": mod.core.layout() if mod and hasattr(mod, "core") else None,
    }


def step_disable(r, a):
    r["disable_op"] = sorted(bpy.ops.preferences.addon_disable(module=module_name(a["kind"])))
    step_classes(r, a, "after_disable")


def step_enable(r, a):
    r["enable_again_op"] = sorted(bpy.ops.preferences.addon_enable(module=module_name(a["kind"])))
    step_classes(r, a, "after_enable")


def step_uninstall(r, a):
    if a["kind"] == "extension":
        index = [repo.module for repo in bpy.context.preferences.extensions.repos].index("user_default")
        r["uninstall_op"] = sorted(bpy.ops.extensions.package_uninstall(repo_index=index, pkg_id=PKG))
    else:
        try:
            r["uninstall_op"] = sorted(bpy.ops.preferences.addon_remove(module=PKG))
        except RuntimeError as e:
            # Blender 3.x's addon_remove ends with context.area.tag_redraw(), after removing the
            # files; in background mode there is no area. The files are checked below.
            if "tag_redraw" not in str(e):
                raise
            r["uninstall_op"] = ["FINISHED"]
            r["uninstall_note"] = "addon_remove raised on context.area.tag_redraw() (no area in background)"
    r["left_files"] = files_under(addon_dir(a["kind"])) if os.path.exists(addon_dir(a["kind"])) else []
    r["addon_dir_exists"] = os.path.exists(addon_dir(a["kind"]))
    r["wheel_files_left"] = wheel_site_packages()
    step_classes(r, a, "after_uninstall")


# ----------------------------------------------------------------------------- a small scene
MADE = {"Sphere", "Plane", "Red", "Grey", "Lamp", "Sun", "Camera"}


def clear_scene(scene):
    """Remove the scene's objects and the data a previous make_scene made, so names stay
    unsuffixed. Only unused blocks of make_scene's names go: with a UI, removing data an
    editor still shows (the startup Cube) makes Blender 3.4 crash on the next redraw."""
    for ob in list(scene.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.materials, bpy.data.lights, bpy.data.cameras):
        for block in list(coll):
            if block.name in MADE and block.users == 0:
                coll.remove(block)


def principled(name, rgb, roughness=0.4):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    bsdf = next(n for n in m.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    return m


def make_scene(scene, width=64, height=48):
    """A smooth UV sphere on a plane, a point light (Phong values) and a sun, one camera."""
    clear_scene(scene)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, radius=1.0, location=(0, 0, 1))
    sphere = bpy.context.active_object
    bpy.ops.object.shade_smooth()
    bpy.ops.mesh.primitive_plane_add(size=6.0, location=(0, 0, 0))
    plane = bpy.context.active_object
    red = principled("Red", (0.8, 0.2, 0.1))
    red.phong.use_phong = True
    red.phong.diffuse = (0.8, 0.2, 0.1)
    red.phong.specular = (0.5, 0.5, 0.5)
    red.phong.shininess = 20.0
    red.phong.ambient = (0.05, 0.05, 0.05)
    sphere.data.materials.append(red)
    plane.data.materials.append(principled("Grey", (0.6, 0.6, 0.6)))
    point = bpy.data.lights.new("Lamp", "POINT")
    point.phong.use_phong = True
    point.phong.diffuse = (1.0, 1.0, 1.0)
    point.phong.specular = (1.0, 1.0, 1.0)
    lamp = bpy.data.objects.new("Lamp", point)
    lamp.location = (3.0, -4.0, 5.0)
    scene.collection.objects.link(lamp)
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = 2.0
    sun_ob = bpy.data.objects.new("Sun", sun)
    sun_ob.rotation_euler = (0.6, 0.2, 0.0)
    scene.collection.objects.link(sun_ob)
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location = (0.0, -7.0, 3.0)
    cam.rotation_euler = (1.2, 0.0, 0.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    return sphere, plane


def image_array(name):
    import numpy as np
    img = bpy.data.images.get(name)
    if img is None:
        return None
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    return px.reshape(h, w, 4)[::-1]


def slot_state(ob):
    """The material in the object's first slot: name, node types, generated Phong materials left."""
    mat = ob.material_slots[0].material
    return {"material": mat.name if mat else None,
            "nodes": sorted(n.bl_idname for n in mat.node_tree.nodes) if mat and mat.node_tree else [],
            "phong_materials": sorted(m.name for m in bpy.data.materials if m.name.endswith("[Phong]")),
            "phong_groups": sorted(g.name for g in bpy.data.node_groups if g.name.startswith("PhongCompare"))}


def run_op(r, key, op, **kw):
    try:
        r[key] = sorted(op(**kw))
    except RuntimeError as e:  # operator reported an error
        r[key] = ["ERROR", str(e).strip()]


def step_operators(r, a):
    import numpy as np
    scene = bpy.context.scene
    _sphere, plane = make_scene(scene)
    r["nodes_before"] = slot_state(plane)
    run_op(r, "build_nodes", bpy.ops.phong.build_nodes)
    r["nodes_built"] = slot_state(plane)
    run_op(r, "restore", bpy.ops.phong.restore_materials)
    r["nodes_restored"] = slot_state(plane)
    run_op(r, "restore_again", bpy.ops.phong.restore_materials)  # nothing to restore: poll fails
    run_op(r, "render_core", bpy.ops.phong.render_core)
    core = image_array("Phong Core")
    r["core_image"] = None if core is None else {"shape": list(core.shape), "covered": int((core[..., 3] > 0.5).sum())}
    steps = a.get("ops", "core,blender,compare").split(",")
    if "blender" in steps:
        scene.render.engine = "CYCLES"
        scene.cycles.samples = 37
        scene.view_settings.view_transform = "Filmic" if bpy.app.version < (4, 0, 0) else "AgX"
        before = (scene.render.engine, scene.cycles.samples, scene.view_settings.view_transform)
        scene.phong.engine = "CYCLES"
        run_op(r, "render_blender", bpy.ops.phong.render_blender)
        after = (scene.render.engine, scene.cycles.samples, scene.view_settings.view_transform)
        r["settings_before"], r["settings_after"] = list(before), list(after)
        r["nodes_after_blender"] = slot_state(plane)
        blender = image_array("Phong Blender")
        r["blender_image"] = None if blender is None else {"shape": list(blender.shape)}
    if "compare" in steps:
        run_op(r, "compare", bpy.ops.phong.compare)
        res = scene.phong.result
        r["result"] = {name: getattr(res, name) for name in res.bl_rna.properties.keys() if name not in {"rna_type", "name"}}
        r["images"] = sorted(i.name for i in bpy.data.images if i.name.startswith("Phong"))
        r["nodes_after_compare"] = slot_state(plane)
        if a.get("images"):
            os.makedirs(a["images"], exist_ok=True)
            for key, name in (("core", "Phong Core"), ("blender", "Phong Blender"), ("heat", "Phong ΔE2000")):
                arr = image_array(name)
                if arr is not None:
                    np.save(os.path.join(a["images"], key + ".npy"), arr)
    # The light panel's derived cutoff
    spot = bpy.data.lights.new("Spot", "SPOT")
    spot.spot_size = 1.1
    r["spot"] = {"spot_size": spot.spot_size, "cutoff": spot.phong.spot_cutoff}


def step_bad_states(r, a):
    no_cam = bpy.data.scenes.new("NoCamera")
    bpy.context.window.scene = no_cam if bpy.context.window else None
    with bpy.context.temp_override(scene=no_cam):
        run_op(r, "no_camera", bpy.ops.phong.render_core)
    only_cam = bpy.data.scenes.new("OnlyCamera")
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    only_cam.collection.objects.link(cam)
    only_cam.camera = cam
    with bpy.context.temp_override(scene=only_cam):
        run_op(r, "no_mesh", bpy.ops.phong.render_core)


def step_no_images(r, a):
    """Compare with 'Use Existing Images' before any image exists."""
    make_scene(bpy.context.scene)
    run_op(r, "use_existing_without_images", bpy.ops.phong.compare, use_existing=True)


def step_fit(r, a):
    """Fit Phong to Blender on a Principled material: the values before and after, the
    operator's options, the time of the first fit (probe renders) and of a cached one."""
    import time
    os.environ["XDG_CACHE_HOME"] = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "cache")
    scene = bpy.context.scene
    sphere, _plane = make_scene(scene)
    mat = principled("Fit Me", (0.2, 0.5, 0.8), roughness=0.5)
    sphere.material_slots[0].material = mat

    def state():
        p = mat.phong
        return {"use_phong": bool(p.use_phong), "diffuse": [round(v, 6) for v in p.diffuse],
                "specular": [round(v, 6) for v in p.specular], "shininess": float(p.shininess)}

    out = r["fit"] = {"before": state(),
                      "bl_options": sorted(bpy.types.PHONG_OT_fit_material.bl_options)}
    scene.phong.engine = "CYCLES"
    with bpy.context.temp_override(material=mat, object=sphere):
        t0 = time.perf_counter()
        run_op(out, "result", bpy.ops.phong.fit_material)
        out["seconds"] = time.perf_counter() - t0
        out["after"] = state()
        t0 = time.perf_counter()
        run_op(out, "cached_result", bpy.ops.phong.fit_material)
        out["cached_seconds"] = time.perf_counter() - t0
    with bpy.context.temp_override(material=None):
        run_op(out, "no_material", bpy.ops.phong.fit_material)
    out["probe_left"] = sorted(s.name for s in bpy.data.scenes if s.name.startswith("Phong Probe"))


def addon(a):
    return sys.modules[module_name(a["kind"])]


def save_arrays(a, prefix, arrays):
    import numpy as np
    os.makedirs(a["images"], exist_ok=True)
    for key, arr in arrays.items():
        if arr is not None:
            np.save(os.path.join(a["images"], f"{prefix}{key}.npy"), np.asarray(arr))


def result_dict(scene):
    res = scene.phong.result
    return {name: getattr(res, name) for name in res.bl_rna.properties.keys() if name not in {"rna_type", "name"}}


def notes_list(scene):
    return [[n.name, n.status, n.text] for n in scene.phong.notes]


def step_default_cube(r, a):
    """Blender's startup scene (the default cube) at 25 %: Compare, the images, and which pixels
    show the same surface in both (the pipeline's surface-id render against the core's)."""
    bpy.ops.wm.read_homefile(use_empty=False)
    scene = bpy.context.scene
    scene.render.resolution_percentage = 25
    scene.phong.engine = "CYCLES"
    out = r["default_cube"] = {"objects": sorted(o.name for o in scene.objects)}
    run_op(out, "compare", bpy.ops.phong.compare)
    out["result"] = result_dict(scene)
    out["notes"] = notes_list(scene)
    pkg = addon(a)
    os.makedirs(a["images"], exist_ok=True)
    core_scene, _ = pkg.pipeline.extract(scene)
    surface = pkg.core.pc.render(core_scene).surface
    ids, objects = pkg.pipeline.surface_ids(scene, core_scene, "CYCLES", os.path.join(a["images"], "surface.exr"))
    same = pkg.core.module("compare").same_surface(ids, objects, surface)
    save_arrays(a, "cube_", {"core": image_array("Phong Core"), "blender": image_array("Phong Blender"), "same": same})


def step_fit_built(r, a):
    """The default cube after Build: the slot holds 'Material [Phong]'; Fit Phong to Blender on it
    (as the Material tab offers it) fits and writes the original, and the built setup follows.
    Then the free fit (the operator's Free Fit)."""
    os.environ["XDG_CACHE_HOME"] = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "cache")
    bpy.ops.wm.read_homefile(use_empty=False)
    scene = bpy.context.scene
    scene.render.resolution_percentage = 10
    scene.phong.engine = "CYCLES"
    cube = bpy.data.objects["Cube"]
    out = r["fit_built"] = {}
    run_op(out, "build", bpy.ops.phong.build_nodes)
    copy = cube.material_slots[0].material
    original = bpy.data.materials["Material"]
    out["slot"] = copy.name

    def state(mat):
        p = mat.phong
        return {"use_phong": bool(p.use_phong), **{k: [float(v) for v in getattr(p, k)] for k in
                                                   ("ambient", "diffuse", "specular", "emission")},
                "shininess": float(p.shininess)}

    def node_values():
        node = copy.node_tree.nodes.get("Phong")
        if node is None:
            return None
        return {sock: (float(node.inputs[sock].default_value) if key == "shininess"
                       else [float(v) for v in node.inputs[sock].default_value])
                for sock, key in addon(a).nodes_shader.INPUTS}

    out["before"], out["copy_before"] = state(original), state(copy)
    out["nodes_before"] = node_values()
    for key, kw in (("result", {}), ("free_result", {"free_fit": True})):
        with bpy.context.temp_override(material=copy, object=cube):
            run_op(out, key, bpy.ops.phong.fit_material, **kw)
        tag = "" if key == "result" else "free_"
        out[tag + "after"], out[tag + "copy_after"] = state(original), state(copy)
        out[tag + "nodes_after"] = node_values()
        out[tag + "message"] = original.get("phong_compare_fit")
    out["inputs"] = [[sock, key] for sock, key in addon(a).nodes_shader.INPUTS]


def step_live(r, a):
    """Build, then edit the original material's Phong values without another Build: renders of
    the scene as it stands (Cycles, EEVEE; per pixel and, 4.2+, Gouraud) before and after, and
    the core's image of the edited values."""
    import numpy as np
    pkg = addon(a)
    scene = bpy.context.scene
    out = r["live"] = {}
    modes = ["PHONG"] + (["GOURAUD"] if bpy.app.version >= (4, 2, 0) else [])
    for mode in modes:
        sphere, _plane = make_scene(scene, 80, 60)
        scene.phong.shading.mode = mode
        red = bpy.data.materials["Red"]
        red.phong.diffuse = (0.3, 0.6, 0.2)  # unlike its Principled base colour (0.8, 0.2, 0.1)
        run_op(out, f"{mode}_build", bpy.ops.phong.build_nodes)
        copy = sphere.material_slots[0].material
        entry = out[mode] = {"copy": copy.name, "panel_edits": getattr(pkg.panels.source_material(copy), "name", None),
                             "copy_use_phong": bool(copy.phong.use_phong)}
        arrays = {}
        for tag in ("before", "after"):
            if tag == "after":  # as the Material tab's fields would: on the original's group
                red.phong.shininess = 4.0
                red.phong.specular = (0.9, 0.9, 0.9)
                entry["slot_still_copy"] = sphere.material_slots[0].material.name
            for engine in ("CYCLES", "EEVEE"):
                rgba, _ = pkg.pipeline.render(scene, engine, os.path.join(a["images"], f"live_{mode}_{engine}.exr"))
                arrays[f"{tag}_{engine}"] = rgba
            core_scene, _ = pkg.pipeline.extract(scene)
            arrays[f"{tag}_core"] = pkg.core.pc.render(core_scene).rgba
        if mode == "PHONG":
            node = copy.node_tree.nodes.get("Phong")
            entry["group_n"] = float(node.inputs["n"].default_value) if node else None
        red.phong.use_phong = False  # unticked: the Principled BSDF's mapping, at once
        entry["mapped"] = [float(x) for x in pkg.live.material_values(red, "phong").diffuse]
        if mode == "PHONG":
            entry["group_kd_unticked"] = [round(float(x), 6) for x in copy.node_tree.nodes["Phong"].inputs["Kd"].default_value]
        save_arrays(a, f"live_{mode}_", arrays)
        run_op(out, f"{mode}_restore", bpy.ops.phong.restore_materials)
    scene.phong.shading.mode = "PHONG"


def step_notes(r, a):
    """Build on a scene with a collection instance, a textured material, an area light, an
    empty and an object hidden in renders: how each object is listed."""
    scene = bpy.context.scene
    sphere, plane = make_scene(scene)
    coll = bpy.data.collections.new("Props")
    bpy.context.scene.collection.children.link(coll)
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0, 0, 0))
    prop = bpy.context.active_object
    for c in list(prop.users_collection):
        c.objects.unlink(prop)
    coll.objects.link(prop)
    bpy.context.view_layer.layer_collection.children[coll.name].exclude = True
    inst = bpy.data.objects.new("Props Instance", None)
    inst.instance_type = "COLLECTION"
    inst.instance_collection = coll
    inst.location = (2.0, 0.0, 0.5)
    scene.collection.objects.link(inst)
    grey = plane.material_slots[0].material
    bsdf = next(n for n in grey.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    tex = grey.node_tree.nodes.new("ShaderNodeTexChecker")
    grey.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    area = bpy.data.objects.new("Panel Light", bpy.data.lights.new("Panel Light", "AREA"))
    # 2 above the scene's box (a 1 m square: a 2 x 2 grid of point lights); at the origin, inside
    # the box, it is the largest grid, 8 x 8, whose live Build took 58-82 s here before the light
    # groups (tests/blender/test_blender_area_lights.py times a near light's Build now)
    area.location = (0.0, -3.0, 4.0)
    scene.collection.objects.link(area)
    scene.collection.objects.link(bpy.data.objects.new("Marker", None))
    hidden = bpy.data.objects.new("Hidden", bpy.data.meshes.new("Hidden"))
    hidden.hide_render = True
    scene.collection.objects.link(hidden)
    run_op(r, "notes_build", bpy.ops.phong.build_nodes)
    r["notes"] = notes_list(scene)
    r["notes_source"] = scene.phong.notes_source
    run_op(r, "notes_restore", bpy.ops.phong.restore_materials)


def step_persist(r, a):
    """Compare, save the file, open it again: the images and the statistics are still there."""
    scene = bpy.context.scene
    make_scene(scene)
    run_op(r, "persist_compare", bpy.ops.phong.compare)
    names = ("Phong Core", "Phong Blender", "Phong ΔE2000")
    before = {n: image_array(n) for n in names}
    stats = result_dict(scene)
    path = os.path.join(a["images"], "saved.blend")
    os.makedirs(a["images"], exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    r["persist_cleared"] = sorted(i.name for i in bpy.data.images if i.name.startswith("Phong"))
    bpy.ops.wm.open_mainfile(filepath=path)
    after = {n: image_array(n) for n in names}
    r["persist"] = {"packed": sorted(i.name for i in bpy.data.images if i.packed_file is not None),
                    "max_diff": {n: (None if after[n] is None else float(abs(after[n] - before[n]).max())) for n in names},
                    "stats_equal": result_dict(bpy.context.scene) == stats, "valid": bpy.context.scene.phong.result.valid}


STEPS = {"install": step_install, "fit": step_fit, "no_images": step_no_images, "classes": step_classes, "operators": step_operators,
         "bad_states": step_bad_states, "disable": step_disable, "enable": step_enable,
         "uninstall": step_uninstall, "default_cube": step_default_cube, "live": step_live, "notes": step_notes,
         "persist": step_persist, "fit_built": step_fit_built}


# The GUI steps live in their own file beside this one, executed here as if they stood in this
# file (addon_blender_gui.py says why it is not imported as a module).
_GUI = os.path.join(os.path.dirname(os.path.abspath(__file__)), "addon_blender_gui.py")
for _path in (_GUI, os.path.join(os.path.dirname(_GUI), "addon_blender_walk.py")):
    with open(_path, encoding="utf-8") as _f:
        exec(compile(_f.read(), _path, "exec"))  # noqa: S102 - the project's own test files


def _core_backend(a):
    """The scenes' Core Backend for every step (--backend, NUMPY unless given): these steps
    test the add-on, not the backend (tests/core compares the two). The zip bundles numba for
    Linux x86_64, and Auto would then compile its kernels afresh in each child (the installed
    copy's cache is new: a minute here); tests/addon/test_addon_numba.py tests that numba."""
    want = a.get("backend", "NUMPY")

    def apply(*_args):
        for scene in bpy.data.scenes:
            if hasattr(scene, "phong"):
                scene.phong.backend = want
            # With a UI, Cycles renders the Material tab's preview and every slot's icon at the
            # viewport's samples (1024 as saved) on a job thread, a core of this machine for
            # seconds to minutes per file, and Blender 3.4 refuses writes from Python on the main
            # thread while that thread's callback runs (tests/support/addon_blender_walk.py,
            # run_op_when_writable). These steps test the add-on, not Blender's previews.
            if not bpy.app.background and hasattr(scene, "cycles"):
                scene.cycles.preview_samples = 4

    bpy.app.handlers.load_post.append(bpy.app.handlers.persistent(apply))  # kept when a step opens a file
    return apply


def run_all(a):
    """Every step in order; a step that is a generator yields the seconds to wait (the driver
    below, on a timer, with a UI) or runs through (background mode)."""
    backend = _core_backend(a)
    r = {"blender": list(bpy.app.version), "python": list(sys.version_info[:3]), "errors": [],
         "background": bpy.app.background}
    import time  # noqa: PLC0415

    r["step_seconds"] = {}  # wall seconds of each step (waits included), for a test that is slow
    for name in a["steps"].split(","):
        t0 = time.perf_counter()
        backend()  # the step's scene as it stands (a step that opens a file: the handler)
        try:
            steps = STEPS[name](r, a)
            if steps is not None:
                for wait in steps:
                    yield wait
        except Exception:  # recorded for the test to show, the remaining steps still run
            r["errors"].append(f"{name}: {traceback.format_exc()}")
        r["step_seconds"][name] = round(time.perf_counter() - t0, 3)
    if backend in bpy.app.handlers.load_post:  # a handler left registered hangs the bpy module 4.5 at exit
        bpy.app.handlers.load_post.remove(backend)
    with open(a["out"], "w", encoding="utf-8") as f:
        json.dump(r, f, indent=1, default=str)
    # Blender 3.x with -P: multiprocessing (imported by colour-science) aliases the script's
    # temporary __main__ as sys.modules['__mp_main__'], which is freed after the script;
    # addon_utils.disable_all() then segfaults on quit. Not the add-on's doing: drop the alias.
    if bpy.app.version < (4, 0, 0):
        sys.modules.pop("__mp_main__", None)
    # The bpy module 4.2 segfaults at process exit once an add-on with panels has been enabled,
    # even after disabling it: a static SpaceType destructor frees Python class data after the
    # interpreter is gone (PyGILState_Ensure with no interpreter, in bpy_class_free). The bpy
    # module 4.5 hangs at exit after these steps instead: its exit handlers wait on its own
    # worker threads (a GPU worker, the delayed-close thread; seen in gdb, the report already
    # written). Either way the report is written: leave without the exit handlers.
    if bpy.app.background and bpy.app.version[:2] in ((4, 2), (4, 5)) and not bpy.app.binary_path:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)


def main():
    global kind_global
    a = argv()
    kind_global = a["kind"]
    if bpy.app.background:
        for _ in run_all(a):
            pass
        return
    steps = run_all(a)

    def later():  # with a UI: once the window exists and has drawn, then after each wait
        try:
            return float(next(steps))
        except StopIteration:
            try:
                bpy.ops.wm.quit_blender()
            except RuntimeError:  # "can't modify blend data in this state (drawing/rendering)"
                later.refused = getattr(later, "refused", 0) + 1
                if later.refused < 40:
                    return 0.25  # the report is written: try again on a later tick
                sys.stdout.flush()
                os._exit(3)
            return None

    bpy.app.timers.register(later, first_interval=1.5, persistent=True)  # kept when a step opens a file


kind_global = None
main()
