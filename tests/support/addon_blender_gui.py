"""The add-on child's steps that need a UI (xvfb-run): gui_show, gui_panels, gui_fit, gui_live,
gui_undo, gui_cancel, gui_ladder. Not a module: addon_blender_child.py executes this file in its own
namespace (its scene helpers, operator runner, STEPS and the kind of add-on installed are the
names used here), exactly as if it stood at the end of that file. Blender runs the child as a
``-P`` script and frees that script's namespace when the script ends, while these steps run later
from its timers: a separate module holding the child outlived it, and Blender 3.4 crashed.
Same rules as the child: Python 3.11, no pytest, each step records what it observes.
"""
# ruff: noqa: F821 - the names come from addon_blender_child.py's namespace

import os
import sys
import traceback

import bpy


def editor_view(area):
    """Where an Image Editor shows its image: region size and the image's corners in it."""
    region = next(rg for rg in area.regions if rg.type == "WINDOW")
    lo = region.view2d.view_to_region(0.0, 0.0, clip=False)
    hi = region.view2d.view_to_region(1.0, 1.0, clip=False)
    image = area.spaces.active.image
    return {"image": image.name if image else None, "image_size": list(image.size) if image else None,
            "region": [region.width, region.height], "corners": [list(lo), list(hi)]}


def step_gui_show(r, a):
    """With a window (xvfb-run): Compare shows the heat map in an Image Editor, making one
    when the screen has none, fitted to it; Show Image and Flip switch it."""
    window = bpy.context.window_manager.windows[0]
    screen = window.screen
    make_scene(bpy.context.scene, 320, 240)
    r["areas_before"] = sorted(area.type for area in screen.areas)
    with bpy.context.temp_override(window=window, screen=screen):
        run_op(r, "gui_compare", bpy.ops.phong.compare)
    yield 1.0  # the new editor is laid out and fitted on the next redraws
    editors = [area for area in screen.areas if area.type == "IMAGE_EDITOR"]
    r["areas_after"] = sorted(area.type for area in screen.areas)
    r["editor_images"] = [area.spaces.active.image.name if area.spaces.active.image else None for area in editors]
    r["editor_view"] = [editor_view(area) for area in editors]
    with bpy.context.temp_override(window=window, screen=screen):
        run_op(r, "gui_show_core", bpy.ops.phong.show_image, image="CORE")
    r["editor_images_after_show"] = [area.spaces.active.image.name if area.spaces.active.image else None
                                     for area in screen.areas if area.type == "IMAGE_EDITOR"]
    with bpy.context.temp_override(window=window, screen=screen):
        run_op(r, "gui_flip", bpy.ops.phong.flip_image)
        r["editor_images_after_flip"] = [area.spaces.active.image.name for area in screen.areas if area.type == "IMAGE_EDITOR"]
        run_op(r, "gui_flip_again", bpy.ops.phong.flip_image)
        r["editor_images_after_flip_again"] = [area.spaces.active.image.name for area in screen.areas
                                               if area.type == "IMAGE_EDITOR"]


def xdotool(*args):
    """Run xdotool on the virtual display (the X server xvfb-run gave Blender)."""
    import subprocess
    return subprocess.run(["xdotool", *[str(x) for x in args]], capture_output=True, text=True, timeout=20)


def open_sidebar_tab(window, view, drawn):
    """Show the 3D View's sidebar and click its tabs, top to bottom, until ``drawn()`` is true
    (Blender 3.4 has no Python access to the active sidebar tab). Yields waits; the position
    clicked ends up in the returned list."""
    view.spaces.active.show_region_ui = True
    yield 0.5
    ui = next(rg for rg in view.regions if rg.type == "UI")
    top = window.height - (ui.y + ui.height)  # X counts rows from the top, Blender from the bottom
    for x in (ui.x + ui.width - 10, ui.x + 10):  # the tab strip: right edge (3.x), else the left
        for y in range(top + 10, top + min(ui.height, 500), 14):
            xdotool("mousemove", x, y, "click", "1")
            yield 0.25
            if drawn():
                return


def text_px(text):
    """Width of ``text`` in the UI font at the UI scale (measured here, not by the add-on)."""
    import blf
    scale = bpy.context.preferences.system.ui_scale
    if bpy.app.version < (4, 0, 0):
        blf.size(0, 11 * scale, 72)
    else:
        blf.size(0, 11 * scale)
    return blf.dimensions(0, text)[0]


def button_widths(panels_mod, regions):
    """For each button of the panels' rows: [text, region, needed px, px its row gives it]."""
    scale = bpy.context.preferences.system.ui_scale
    out = []
    for where, (width, reserved) in regions.items():
        usable = width - reserved * scale
        for rows in panels_mod.ROWS.values():
            for row in rows:
                for _op, text, icon in row:
                    needed = text_px(text) + ((20 if icon else 0) + 16) * scale  # icon, 8 px margins
                    out.append([text, where, round(needed, 1), round(usable / len(row), 1)])
        # the Shading choice (panels.draw_choice, where this Blender cannot do every mode): one
        # button a line beside its label
        if getattr(panels_mod, "unavailable", lambda p: {})("mode"):
            share = usable * (1.0 - panels_mod.CHOICE_SPLIT)
            for item in bpy.types.Scene.bl_rna.properties["phong"].fixed_type.properties["shading"].fixed_type \
                    .properties["mode"].enum_items:
                out.append([item.name, where, round(text_px(item.name) + 16 * scale, 1), round(share, 1)])
    return out


def step_gui_panels(r, a):
    """With a window: draw the Properties editor on the Material, Light data (point and spot)
    and Render tabs and the 3D View's sidebar on its Phong tab; count each Phong panel's draw
    calls, keep any exception, and measure the buttons' labels against the regions' widths."""
    window = bpy.context.window_manager.windows[0]
    screen = window.screen
    window.scene = bpy.data.scenes.new("Panels")  # the startup scene stays as the editors know it
    panels_mod = sys.modules[module_name(a["kind"])].panels
    counts, failures, originals = {}, [], {}
    def counting(name, draw):
        # exactly (self, context): Blender 3.4 crashes calling a draw with extra (default) arguments
        def wrapped(self, context):
            counts[name] = counts.get(name, 0) + 1
            try:
                draw(self, context)
            except Exception:
                failures.append(f"{name}: {traceback.format_exc()}")
                raise
        return wrapped

    for cls in panels_mod.classes:
        if not issubclass(cls, bpy.types.Panel):
            continue
        originals[cls] = cls.draw
        cls.draw = counting(cls.__name__, cls.draw)
    scene = window.scene
    sphere, _plane = make_scene(scene)
    spot = bpy.data.objects.new("Spot", bpy.data.lights.new("Spot", "SPOT"))
    scene.collection.objects.link(spot)
    lamp = bpy.data.objects["Lamp"]
    props = max((ar for ar in screen.areas if ar.type == "PROPERTIES"), key=lambda ar: ar.height)
    with bpy.context.temp_override(window=window, screen=screen):
        run_op(r, "gui_panels_build", bpy.ops.phong.build_nodes)  # the copy's panel, the notes list
    for tab, ob in (("MATERIAL", sphere), ("DATA", lamp), ("DATA", spot), ("RENDER", sphere)):
        bpy.context.view_layer.objects.active = ob
        with bpy.context.temp_override(window=window, screen=screen):
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)  # tabs follow the active object
        props.spaces.active.context = tab
        with bpy.context.temp_override(window=window, screen=screen):
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=2)  # DRAW_WIN alone re-blits
        yield 0.2
    view = max((ar for ar in screen.areas if ar.type == "VIEW_3D"), key=lambda ar: ar.width * ar.height)
    yield from open_sidebar_tab(window, view, lambda: counts.get("PHONG_PT_sidebar", 0) > 0)
    yield 0.5
    ui = next(rg for rg in view.regions if rg.type == "UI")
    props_region = next(rg for rg in props.regions if rg.type == "WINDOW")
    r["regions"] = {"properties": props_region.width, "sidebar": ui.width}
    # reserved: what the layout does not get (measured on screenshots of Blender 3.4: panel
    # margins and scroll bar, ~30 px; in the sidebar also its tab strip, ~46 px in all)
    r["button_widths"] = button_widths(panels_mod, {"properties": (props_region.width, 30),
                                                    "sidebar": (ui.width, 46)})
    for cls, draw in originals.items():
        cls.draw = draw
    r["panel_draws"] = counts
    r["panel_failures"] = failures


def step_gui_fit(r, a):
    """With a window: Fit Phong to Blender, then Edit > Undo gives the material its values back."""
    os.environ["XDG_CACHE_HOME"] = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "cache")
    window = bpy.context.window_manager.windows[0]
    scene = window.scene
    sphere, _plane = make_scene(scene)
    mat = principled("Fit Me", (0.2, 0.5, 0.8), roughness=0.5)
    sphere.material_slots[0].material = mat
    bpy.context.view_layer.objects.active = sphere
    scene.phong.engine = "CYCLES"

    def state():
        m = bpy.data.materials["Fit Me"]  # undo replaces the datablocks: look the material up again
        return {"use_phong": bool(m.phong.use_phong), "diffuse": [round(v, 6) for v in m.phong.diffuse],
                "shininess": float(m.phong.shininess)}

    with bpy.context.temp_override(window=window, screen=window.screen):
        bpy.ops.ed.undo_push(message="scene made")
        r["gui_fit_before"] = state()
        with bpy.context.temp_override(material=mat):
            # as from a button: EXEC_DEFAULT with an undo push (a script's call pushes none)
            run_op(r, "gui_fit", lambda: bpy.ops.phong.fit_material("EXEC_DEFAULT", True))
        r["gui_fit_after"] = state()
        run_op(r, "gui_undo", bpy.ops.ed.undo)
    r["gui_fit_undone"] = state()


def screenshot_area(window, area, path):
    """The area's pixels as drawn now (bpy.ops.screen.screenshot_area), (H, W, 4) floats."""
    import numpy as np
    if os.path.exists(path):
        os.remove(path)
    with bpy.context.temp_override(window=window, screen=window.screen, area=area):
        bpy.ops.screen.screenshot_area(filepath=path)
    img = bpy.data.images.load(path)
    w, h = img.size
    px = np.empty(w * h * img.channels, dtype=np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, -1)


def settled(window, area, path, timeout=60.0):
    """Screenshots of ``area`` until two in a row agree (the viewport finished drawing)."""
    import time
    import numpy as np
    t0, last = time.time(), None
    while True:
        yield 0.75
        shot = screenshot_area(window, area, path)
        if last is not None and shot.shape == last.shape and np.abs(shot - last).max() < 1e-6:
            settled.last = shot
            return
        if time.time() - t0 > timeout:
            settled.last = shot
            return
        last = shot


def step_gui_live(r, a):
    """With a window: Build, then the 3D View in Material Preview (EEVEE) and Rendered (Cycles);
    edit the original material's shininess and specular colour (no new Build): the viewport's
    pixels must change. Each screenshot is taken once the viewport has settled."""
    import numpy as np
    window = bpy.context.window_manager.windows[0]
    scene = window.scene
    sphere, _plane = make_scene(scene, 320, 240)
    bpy.context.view_layer.objects.active = sphere
    screen = window.screen
    view = max((ar for ar in screen.areas if ar.type == "VIEW_3D"), key=lambda ar: ar.width * ar.height)
    space = view.spaces.active
    space.region_3d.view_perspective = "CAMERA"
    space.overlay.show_overlays = False
    with bpy.context.temp_override(window=window, screen=screen, area=view):
        run_op(r, "gui_live_build", lambda: bpy.ops.phong.build_nodes("EXEC_DEFAULT", True))
    out = r["gui_live"] = {}
    shots = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "shots")
    os.makedirs(shots, exist_ok=True)
    scene.cycles.preview_samples = 1
    scene.cycles.device = "CPU"
    scene.eevee.taa_samples = 1  # Material Preview settles on its first frame (16 accumulated as saved)
    for shading, engine in (("MATERIAL", "BLENDER_EEVEE"), ("RENDERED", "CYCLES")):
        red = bpy.data.materials["Red"]
        red.phong.shininess, red.phong.specular = 20.0, (0.5, 0.5, 0.5)
        scene.render.engine = engine
        space.shading.type = shading
        path = os.path.join(shots, f"{shading}.png")
        yield from settled(window, view, path)
        before = settled.last
        red.phong.shininess, red.phong.specular = 3.0, (1.0, 1.0, 1.0)  # through the property: update callback
        yield from settled(window, view, path)
        after = settled.last
        changed = np.abs(after[..., :3] - before[..., :3]).max(axis=-1) > 2.0 / 255.0
        out[shading] = {"engine": engine, "changed_pixels": int(changed.sum()), "pixels": int(changed.size),
                        "max_change": float(np.abs(after - before).max()),
                        "slot": sphere.material_slots[0].material.name}
        np.save(os.path.join(shots, f"{shading}_before.npy"), before)
        np.save(os.path.join(shots, f"{shading}_after.npy"), after)
    space.shading.type = "SOLID"


def step_gui_undo(r, a):
    """With a window, as a user: Compare (the button: invoke, modal, one undo step), edit the
    shininess, Ctrl+Z: the three images keep their pixels and the statistics stay; Ctrl+Z again
    takes the Compare back (no images), Ctrl+Shift+Z brings them back exactly."""
    import numpy as np
    window = bpy.context.window_manager.windows[0]
    make_scene(window.scene, 160, 120)
    screen = window.screen
    view = max((ar for ar in screen.areas if ar.type == "VIEW_3D"), key=lambda ar: ar.width * ar.height)
    names = ("Phong Core", "Phong Blender", "Phong ΔE2000")
    with bpy.context.temp_override(window=window, screen=screen, area=view):
        bpy.ops.ed.undo_push(message="scene made")
        run_op(r, "gui_undo_compare", lambda: bpy.ops.phong.compare("INVOKE_DEFAULT"))
    yield from wait_for_job(a)
    yield 0.5
    before = {n: image_array(n) for n in names}
    stats_before = result_dict(bpy.context.scene)
    with bpy.context.temp_override(window=window, screen=screen, area=view):
        bpy.data.materials["Red"].phong.shininess = 7.0
        bpy.ops.ed.undo_push(message="Shininess")
        run_op(r, "gui_undo_edit", bpy.ops.ed.undo)
    yield 0.5

    def state():
        return {"shininess": float(bpy.data.materials["Red"].phong.shininess),
                "images": {n: (None if image_array(n) is None else float(np.abs(image_array(n) - before[n]).max()))
                           for n in names},
                "black": {n: (None if image_array(n) is None else bool(np.abs(image_array(n)[..., :3]).max() == 0.0))
                          for n in names},
                "stats_equal": result_dict(bpy.context.scene) == stats_before,
                "valid": bool(bpy.context.scene.phong.result.valid)}

    r["gui_undo_after_edit"] = state()
    with bpy.context.temp_override(window=window, screen=screen, area=view):
        run_op(r, "gui_undo_compare_undone", bpy.ops.ed.undo)
    yield 0.5
    r["gui_undo_after_compare_undone"] = {"images": sorted(n for n in names if bpy.data.images.get(n) is not None),
                                          "valid": bool(bpy.context.scene.phong.result.valid)}
    with bpy.context.temp_override(window=window, screen=screen, area=view):
        run_op(r, "gui_redo", bpy.ops.ed.redo)
    yield 0.5
    r["gui_undo_after_redo"] = state()


def wait_for_job(a, timeout=240.0, seen=None, on_tick=None):
    """Wait while a Compare runs (the add-on's Progress.current), keeping its status lines."""
    import time
    progress = addon(a).ops_common.Progress
    t0 = time.time()
    yield 0.2
    while progress.current is not None and time.time() - t0 < timeout:
        if seen is not None:
            line = progress.current.line()
            if not seen or seen[-1] != line:
                seen.append(line)
        if on_tick is not None:
            on_tick(progress.current)
        yield 0.1


def step_gui_cancel(r, a):
    """With a window: a small Compare, then a large one started as from the button; Esc (a real
    key press on the virtual display) during its core render cancels it: the first Compare's
    statistics and images stay. The status lines seen on the way are kept."""
    import time
    window = bpy.context.window_manager.windows[0]
    scene = window.scene
    make_scene(scene, 96, 72)
    screen = window.screen
    view = max((ar for ar in screen.areas if ar.type == "VIEW_3D"), key=lambda ar: ar.width * ar.height)
    with bpy.context.temp_override(window=window, screen=screen, area=view):
        run_op(r, "gui_cancel_first", lambda: bpy.ops.phong.compare("INVOKE_DEFAULT"))
    first_lines = []
    yield from wait_for_job(a, seen=first_lines)
    r["gui_cancel_first_lines"] = first_lines
    stats_before = result_dict(scene)
    core_before = image_array("Phong Core")
    scene.render.resolution_x, scene.render.resolution_y = 2400, 1800  # a core render of seconds
    win_x, win_y = view.x + view.width // 2, window.height - (view.y + view.height // 2)
    xdotool("mousemove", win_x, win_y)
    sent = {}

    def press_esc(current):
        if "esc" not in sent and current.text == "core render" and current.fraction > 0.1:
            sent["esc"] = time.time()
            sent["at"] = current.line()
            sent["xdotool"] = xdotool("key", "Escape").returncode

    with bpy.context.temp_override(window=window, screen=screen, area=view):
        run_op(r, "gui_cancel_invoke", lambda: bpy.ops.phong.compare("INVOKE_DEFAULT"))
    lines = []
    yield from wait_for_job(a, seen=lines, on_tick=press_esc)
    r["gui_cancel"] = {"lines": lines, "esc_at": sent.get("at"), "xdotool": sent.get("xdotool"),
                       "seconds_to_cancel": (time.time() - sent["esc"]) if "esc" in sent else None,
                       "running_after": addon(a).ops_common.Progress.current is not None,
                       "stats_kept": result_dict(scene) == stats_before,
                       "core_image_kept": image_array("Phong Core").shape == core_before.shape
                       and bool((image_array("Phong Core") == core_before).all())}


def settings_dump(scene):
    """What the ladder switches, as plain values: the scene's render (its image settings
    included), Cycles and colour settings, the world, each object's, light's and camera's
    settings (every readable RNA value of those structs, one level of nested structs)."""
    def rna(struct, depth=1):
        out = {}
        for prop in struct.bl_rna.properties:
            name = prop.identifier
            if name in ("rna_type", "linear_colorspace_settings") or prop.type == "COLLECTION":
                continue  # the colour space of linear files: derived by Blender from the format
            try:
                value = getattr(struct, name)
            except Exception:
                continue
            if prop.type == "POINTER":
                if value is None or isinstance(value, bpy.types.ID):
                    out[name] = getattr(value, "name", None)
                elif depth > 0:
                    out[name] = rna(value, depth - 1)
            elif prop.type in ("INT", "FLOAT", "BOOLEAN") and prop.array_length:
                out[name] = [round(v, 6) if isinstance(v, float) else v for v in value]
            else:
                out[name] = round(value, 6) if isinstance(value, float) else value
        return out

    out = {"render": rna(scene.render), "cycles": rna(scene.cycles), "view": rna(scene.view_settings),
           "world": scene.world.name if scene.world else None}
    for ob in scene.objects:
        out[f"object {ob.name}"] = rna(ob, 0)
        if ob.type in ("LIGHT", "CAMERA"):
            out[f"data {ob.name}"] = rna(ob.data, 1)
    return out


def dump_diff(a, b, path=""):
    if not isinstance(a, dict) or not isinstance(b, dict):
        return [] if a == b else [f"{path}: {a!r} -> {b!r}"]
    return [d for k in sorted(set(a) | set(b)) for d in dump_diff(a.get(k), b.get(k), f"{path}.{k}")]


def step_gui_ladder(r, a):
    """With a window, as a user: Run Ladder from its button (invoke: modal), the status bar and
    the panels show "rung k of N: its label" and the percentage, screenshots of the screen taken
    on the way (ImageMagick's ``import`` of the virtual display); the scene's settings checked
    at every tick against those before; then a second run cancelled by a real Esc key press
    (xdotool) after its second rung: the first run's table stays, the scene as it was."""
    import json
    import shutil
    import subprocess
    import time
    window = bpy.context.window_manager.windows[0]
    scene = window.scene
    make_scene(scene, 320, 180)
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 4
    scene.cycles.device = "CPU"
    scene.phong.engine = "CYCLES"
    screen = window.screen
    mod = addon(a)
    panels_mod, progress = mod.panels, mod.ops_common.Progress
    # the ladder's panel open (it is closed by default) and the Properties editor on the Render
    # tab, filling the window, so the screenshot shows the panel's progress box
    cls = panels_mod.PHONG_PT_render_ladder
    bpy.utils.unregister_class(cls)
    cls.bl_options = set()
    bpy.utils.register_class(cls)
    props = max((ar for ar in screen.areas if ar.type == "PROPERTIES"), key=lambda ar: ar.height)
    props.spaces.active.context = "RENDER"
    drawn = {}
    original = cls.draw

    def counting(self, context):
        drawn["ladder"] = drawn.get("ladder", 0) + 1
        if progress.current is not None:
            drawn["while_running"] = drawn.get("while_running", 0) + 1
        original(self, context)

    cls.draw = counting
    with bpy.context.temp_override(window=window, screen=screen, area=props):
        bpy.ops.screen.screen_full_area()
    yield 1.0
    screen = window.screen  # the full-area screen
    props = next(ar for ar in screen.areas if ar.type == "PROPERTIES")
    shots = os.path.join(os.path.dirname(os.path.abspath(a["out"])), "shots")
    os.makedirs(shots, exist_ok=True)
    before = settings_dump(scene)
    lines, changed, taken, seen_progress = [], [], [], []

    def on_tick(current):
        diff = dump_diff(before, settings_dump(scene))
        if diff:
            changed.append([current.line(), diff[:5]])
        seen_progress.append(current)
        if current.text.startswith("rung ") and len(taken) < 2 and (not taken or taken[-1][1] != current.text):
            path = os.path.join(shots, f"ladder-{len(taken)}.png")
            if shutil.which("import"):  # ImageMagick: the X display as it is
                code = subprocess.run(["import", "-window", "root", path], capture_output=True, timeout=30).returncode
            else:  # Blender's own: the window as last drawn
                with bpy.context.temp_override(window=window, screen=window.screen):
                    code = 0 if bpy.ops.screen.screenshot(filepath=path) == {"FINISHED"} else 1
            taken.append([path, current.text, code if os.path.exists(path) else -1])

    win_x, win_y = window.width // 2, window.height // 2
    xdotool("mousemove", win_x, win_y, "click", "--repeat", "40", "--delay", "20", "5")  # scrolled to the end
    yield 0.5
    r["gui_ladder_denoising"] = [bool(scene.cycles.use_denoising), scene.cycles.denoiser]
    if scene.cycles.use_denoising:  # the startup file's; Debian's 3.4 has no denoiser to render it with
        with bpy.context.temp_override(window=window, screen=screen, area=props):
            run_op(r, "gui_ladder_denoise", lambda: bpy.ops.phong.ladder("INVOKE_DEFAULT"))
        scene.cycles.use_denoising = False
    before = settings_dump(scene)
    with bpy.context.temp_override(window=window, screen=screen, area=props):
        run_op(r, "gui_ladder_invoke", lambda: bpy.ops.phong.ladder("INVOKE_DEFAULT", scale=0.25, samples=4))
    t0 = time.time()
    yield from wait_for_job(a, seen=lines, on_tick=on_tick)
    first_table = scene.get(mod.ops_ladder.KEY)
    # every status line the job showed (Progress.texts), not only those a tick here saw go by
    r["gui_ladder"] = {"lines": seen_progress[-1].texts if seen_progress else lines,
                       "changed_between_steps": changed, "shots": taken,
                       "seconds": round(time.time() - t0, 2), "running_after": progress.current is not None,
                       "table": json.loads(first_table) if first_table else None,
                       "after": dump_diff(before, settings_dump(scene)), "panel_draws": dict(drawn)}
    yield 0.5
    # the second run, cancelled by Esc once its second rung's line shows
    sent, lines2 = {}, []

    def press_esc(current):
        on_tick(current)
        rungs = {line.split(": rung ")[1].split()[0] for line in lines2 if ": rung " in line}
        if "esc" not in sent and current.text.startswith("rung ") and len(rungs) >= 2:
            sent["esc"] = time.time()
            sent["at"] = current.line()
            sent["xdotool"] = xdotool("key", "Escape").returncode

    changed.clear()
    seen_progress.clear()
    with bpy.context.temp_override(window=window, screen=screen, area=props):
        run_op(r, "gui_ladder_cancel_invoke", lambda: bpy.ops.phong.ladder("INVOKE_DEFAULT", scale=0.25, samples=4))
    yield from wait_for_job(a, seen=lines2, on_tick=press_esc)
    r["gui_ladder_cancel"] = {"lines": seen_progress[-1].texts if seen_progress else lines2,
                              "esc_at": sent.get("at"), "xdotool": sent.get("xdotool"),
                              "seconds_to_cancel": (time.time() - sent["esc"]) if "esc" in sent else None,
                              "running_after": progress.current is not None, "changed_between_steps": changed,
                              "table_kept": scene.get(mod.ops_ladder.KEY) == first_table,
                              "after": dump_diff(before, settings_dump(scene))}
    cls.draw = original
    with bpy.context.temp_override(window=window, screen=screen, area=props):
        bpy.ops.screen.back_to_previous()


STEPS.update({"gui_show": step_gui_show, "gui_live": step_gui_live, "gui_undo": step_gui_undo,
              "gui_cancel": step_gui_cancel, "gui_fit": step_gui_fit, "gui_panels": step_gui_panels,
              "gui_ladder": step_gui_ladder})
