"""The add-on child's walk-through step with a UI (xvfb-run): gui_walk, the panel's buttons in
their order on every bundled scene, one Blender process for all of them. Not a module:
addon_blender_child.py executes this file in its own namespace after addon_blender_gui.py (whose
helpers, ``open_sidebar_tab`` and ``wait_for_job``, are used here), as that file says why.

Per file of ``--scenes`` (a folder of .blend files), as a student meets it: open it (the UI kept,
the add-on's load_post handler migrating old keys), the sidebar's Phong tab drawn, Build Phong
Nodes, Compare (from its button: invoke, modal), Fit Phong to Blender on the selected object's
material (the Material tab drawn after it), Render Core Image, then Render Engine > Phong
(course) with the 3D View in Rendered shading. The panels' draw functions are given a
``settings_child.Drawing``: the real layout, recording every property the panel on screen draws
with its value. Every extraction Compare and Render Core Image make (comparison.extract_scene)
and the engine's viewport scene (its session's last sync) are kept as plain records. The child
records what it saw; tests/addon/test_addon_walkthrough.py decides.
"""
# ruff: noqa: F821 - the names come from addon_blender_child.py's namespace

import os

import bpy

WALK_SIZE = (64, 36)  # Compare's, Fit's probes' and the core image's size: the test's cost


def _settings_child():
    """tests/support/settings_child.py (the recorders), loaded by path: the repository is not on
    this Blender's sys.path (the child imports the add-on it installed)."""
    import importlib.util
    path = os.path.join(os.path.dirname(os.path.abspath(_GUI)), "settings_child.py")
    spec = importlib.util.spec_from_file_location("walk_settings_child", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class _Shim:
    """A panel whose ``layout`` is a recording one (the class's other attributes as they are)."""

    def __init__(self, panel, layout):
        self._panel, self.layout = panel, layout

    def __getattr__(self, name):
        return getattr(self._panel, name)


def core_records(sc, core_scene):
    """The settings a core scene renders with: shading, fog, and each material's coefficients."""
    keys = ("name", "ambient", "diffuse", "specular", "emission", "shininess")
    return {"shading": sc.record(core_scene.shading), "fog": sc.record(core_scene.fog),
            "materials": [{k: sc.plain(getattr(m, k)) if k != "name" else m.name for k in keys}
                          for m in core_scene.materials]}


def drawn(area, kind, done, tries=20):
    """Tag one region of ``area`` for a redraw and let Blender's event loop draw it (what a user
    sees: only tagged regions are drawn again, a whole window's forced redraw costs 0.5-1 s under
    llvmpipe here), until ``done()``; yields the waits."""
    region = next(rg for rg in area.regions if rg.type == kind)
    for _ in range(tries):
        region.tag_redraw()
        yield 0.0
        if done():
            return


REFUSED = "can't modify blend data in this state"
JOB_KINDS = ("RENDER", "RENDER_PREVIEW", "OBJECT_BAKE", "COMPOSITE", "SHADER_COMPILATION")


def running_jobs():
    return [kind for kind in JOB_KINDS if bpy.app.is_job_running(kind)]


def run_op_when_writable(entry, key, op, override, tries=600):
    """``run_op``, again after a tick while Blender refuses it for the state ("can't modify blend
    data in this state (drawing/rendering)"). Blender 3.4 holds one flag for every thread: while
    a Python callback that may not write runs on any thread (Cycles' render() for a material
    preview or a slot's icon, in its job's thread), an operator called from Python on the main
    thread, a timer's as here, is refused; a click on the button is not (the operator is called
    from C and its execute() may write). Each refusal is kept in the entry with the jobs Blender
    had running (``<key>_refused``), for the test's message. Yields the waits."""
    for _ in range(tries):
        with bpy.context.temp_override(**override):  # not across a yield: Blender runs in between
            run_op(entry, key, op)
        got = entry[key]
        if not (got[:1] == ["ERROR"] and REFUSED in got[-1]):
            return
        entry.setdefault(f"{key}_refused", []).append(running_jobs())
        yield 0.05


def write_when_allowed(entry, write, key="writes_refused", tries=600):
    """Call ``write()`` (data writes from this timer), again after a tick while Blender refuses
    them ("Writing to ID classes in this context is not allowed", the same flag as
    ``run_op_when_writable``'s), each refusal kept in ``entry[key]``. Yields the waits; the last
    refusal is raised."""
    for i in range(tries):
        try:
            write()
            return
        except AttributeError as e:
            if "not allowed" not in str(e) or i == tries - 1:
                raise
            entry.setdefault(key, []).append(f"{e} (jobs running: {running_jobs()})")
            yield 0.05


def fit_target(scene):
    """The object a student selects to fit: the active one when it is a mesh with a material,
    else the first such mesh by name."""
    active = bpy.context.view_layer.objects.active
    meshes = sorted((ob for ob in scene.objects if ob.type == "MESH" and ob.active_material is not None
                     and not ob.hide_render), key=lambda ob: ob.name)
    if active is not None and active in meshes:
        return active
    return meshes[0] if meshes else None


def step_gui_walk(r, a):
    import glob
    import time
    sc = _settings_child()
    import importlib
    mod = addon(a)
    comparison = importlib.import_module(f"{mod.__name__}.comparison")  # loaded on use by the operators
    panels, engine = mod.panels, mod.engine
    skip = set(filter(None, a.get("skip", "").split(",")))
    files = [f for f in sorted(glob.glob(os.path.join(a["scenes"], "*.blend")))
             if os.path.splitext(os.path.basename(f))[0] not in skip]
    progress = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "walk-progress.json")
    shots_for = set(filter(None, a.get("shots", "").split(",")))
    shots = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "shots")
    os.makedirs(shots, exist_ok=True)
    out = r["walk"] = {}
    do = set(a.get("walk_steps", "build,compare,fit,core,engine").split(","))
    # Fit's cache of probe fits in the test's folder: fresh for each run (a material met again,
    # the same node inputs, is fitted once, as for a student)
    os.environ["XDG_CACHE_HOME"] = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "cache")
    now = {"shown": None, "materials": None, "tag": None, "extracted": None}

    def recording(draw):
        def drawn(layout, context, *args, **kw):
            if now["shown"] is not None and context.area is not None and context.area.type == "VIEW_3D":
                layout = sc.Drawing(now["shown"], layout)
            return draw(layout, context, *args, **kw)
        return drawn

    originals = {n: getattr(panels, n) for n in ("draw_workflow", "draw_model", "draw_fog")}
    for n, draw in originals.items():
        setattr(panels, n, recording(draw))
    # the sidebar's Lighting Model and Fog open (closed by default; 3.4 has no Python access to a
    # panel's open state): registered again without DEFAULT_CLOSED
    for cls in (panels.PHONG_PT_sidebar_model, panels.PHONG_PT_sidebar_fog):
        bpy.utils.unregister_class(cls)
        cls.bl_options = set()
        bpy.utils.register_class(cls)
    material_draw = panels.PHONG_PT_material.draw

    def material_drawn(self, context):
        if now["materials"] is None:
            return material_draw(self, context)
        source = panels.source_material(context.material)
        shown = now["materials"].setdefault(source.name if source is not None else None, {})
        return material_draw(_Shim(self, sc.Drawing(shown, self.layout)), context)

    panels.PHONG_PT_material.draw = material_drawn
    extract_scene = comparison.extract_scene

    def extracting(*args, **kw):
        got = extract_scene(*args, **kw)
        if now["extracted"] is not None:
            now["extracted"].setdefault(now["tag"], core_records(sc, got[0]))
        return got

    comparison.extract_scene = extracting
    opened_tab = False
    try:
        for path in files:
            name = os.path.splitext(os.path.basename(path))[0]
            # what is done so far and the scene under way, for the test to say where a crash was
            with open(progress, "w", encoding="utf-8") as f:
                json.dump({"walk": out, "current": name}, f, default=str)
            entry = out[name] = {"seconds": {}}
            t0 = t = time.perf_counter()

            def lap(what):
                nonlocal t
                entry["seconds"][what] = round(time.perf_counter() - t, 3)
                t = time.perf_counter()

            bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
            yield 0.05
            window = bpy.context.window_manager.windows[0]
            screen, scene = window.screen, window.scene

            def walk_size(render=scene.render):
                render.resolution_x, render.resolution_y = WALK_SIZE
                render.resolution_percentage = 100

            yield from write_when_allowed(entry, walk_size)
            view = max((ar for ar in screen.areas if ar.type == "VIEW_3D"), key=lambda ar: ar.width * ar.height)
            view.spaces.active.shading.type = "SOLID"
            stored = mod.schema.stored(scene)
            entry["legacy_left"] = sorted(k for k in (stored.keys() if stored is not None else ())
                                          if k in mod.schema.LEGACY_SCENE_NAMES)
            entry["note"] = scene.phong.migration_note
            now["shown"] = shown = {}
            if not opened_tab:  # the sidebar's Phong tab, clicked once: the UI is kept from file to file
                yield from open_sidebar_tab(window, view, lambda: "phong.shading.mode" in shown)
                opened_tab = True
            yield from drawn(view, "UI", lambda: "phong.fog.mode" in shown)
            entry["shown"], now["shown"] = shown, None
            lap("open")
            now["extracted"] = entry["extracted"] = {}
            now["tag"] = "build"
            in_view = dict(window=window, screen=screen, area=view)
            if "build" in do:
                yield from run_op_when_writable(entry, "build", lambda: bpy.ops.phong.build_nodes("EXEC_DEFAULT", True),
                                                in_view)
            lap("build")
            now["tag"] = "compare"
            if "compare" in do:
                yield from run_op_when_writable(entry, "compare", lambda: bpy.ops.phong.compare("INVOKE_DEFAULT"), in_view)
            if entry.get("compare") == ["RUNNING_MODAL"]:
                yield from wait_for_job(a)
            result = scene.phong.result
            entry["compare_valid"] = bool(result.valid)
            lap("compare")
            # Fit on the selected object's material, the Material tab showing it
            ob = fit_target(scene)
            entry["fit_object"] = ob.name if ob is not None else None
            props = max((ar for ar in screen.areas if ar.type == "PROPERTIES"), key=lambda ar: ar.height)
            if ob is not None and "fit" in do:
                for other in scene.objects:
                    other.select_set(other == ob)
                yield from write_when_allowed(entry, lambda: setattr(bpy.context.view_layer.objects, "active", ob))
                yield 0.0  # the Properties editor's tabs follow the active object on the next refresh
                props.spaces.active.context = "MATERIAL"
                mat = ob.active_material
                entry["fit_material"] = mat.name
                yield from run_op_when_writable(entry, "fit", lambda: bpy.ops.phong.fit_material("EXEC_DEFAULT", True),
                                                dict(window=window, screen=screen, area=props, material=mat))
                source = panels.source_material(mat)
                entry["fit_message"] = source.get("phong_compare_fit") if source is not None else None
                now["materials"] = {}
                yield from drawn(props, "WINDOW", lambda: bool(now["materials"]))
                entry["material_panel"], now["materials"] = now["materials"], None
            lap("fit")
            now["tag"] = "core"
            if "core" in do:
                yield from run_op_when_writable(entry, "render_core",
                                                lambda: bpy.ops.phong.render_core("EXEC_DEFAULT", True), in_view)
            lap("render_core")
            # each material as its Phong panel reads it (the source's values, or its mapping)
            specular = scene.phong.shading.specular
            entry["materials"] = {}
            for m in bpy.data.materials:
                src = mod.live.original(m)
                if src is None or not m.users:
                    continue
                v = mod.live.material_values(src, specular)
                entry["materials"][m.name] = {"source": src.name, "use_phong": bool(src.phong.use_phong),
                                              **{k: sc.plain(getattr(v, k)) for k in mod.live.COEFFICIENTS}}
            now["extracted"] = None
            # Render Engine > Phong (course), the 3D View in Rendered shading
            # ids, not the sessions: a reference held here past its engine would free the session's
            # GPU textures later, from a timer, outside Blender's drawing
            before = {id(s) for s in engine.SESSIONS}
            try:
                yield from write_when_allowed(entry, lambda: setattr(scene.render, "engine", engine.ENGINE_ID),
                                              key="engine_refused")
            except AttributeError as e:
                entry.setdefault("engine_refused", []).append(str(e))
            if scene.render.engine != engine.ENGINE_ID:  # said in the report, the walk goes on
                entry["engine"], entry["engine_error"] = None, "; ".join(dict.fromkeys(entry["engine_refused"]))
                continue
            view.spaces.active.region_3d.view_perspective = "CAMERA"  # Numpad 0: the view that renders
            view.spaces.active.shading.type = "RENDERED"
            t_engine = time.perf_counter()
            session, fresh = None, []
            while "engine" in do and time.perf_counter() - t_engine < 10.0:
                yield 0.05  # Blender draws the view (the engine's view_draw), its timer the refined frame
                fresh = [s for s in engine.SESSIONS if id(s) not in before and s.base is not None]
                session = max(fresh, key=lambda s: s.syncs) if fresh else None
                if session is not None and session.rgba is not None and not session.refine_pending:
                    break
            entry["engine_error"] = None if session is None else session.error
            entry["engine"] = core_records(sc, session.base) if session is not None else None
            entry["engine_covered"] = int((session.rgba[..., 3] > 0).sum()) if session is not None and \
                session.rgba is not None else 0
            del session, fresh
            if name in shots_for:
                png = os.path.join(shots, f"{name}.png")
                with bpy.context.temp_override(window=window, screen=screen):
                    bpy.ops.screen.screenshot(filepath=png)
                entry["screenshot"] = png
            view.spaces.active.shading.type = "SOLID"
            lap("engine")
            entry["seconds"]["total"] = round(time.perf_counter() - t0, 3)
    finally:
        for n, draw in originals.items():
            setattr(panels, n, draw)
        panels.PHONG_PT_material.draw = material_draw
        comparison.extract_scene = extract_scene


STEPS.update({"gui_walk": step_gui_walk})
