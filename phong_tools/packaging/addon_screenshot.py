"""Screenshots of the add-on in Blender's UI for the README and docs/addon.md.

    .venv/bin/python scripts/addon_screenshot.py [--shot compare|sidebar|all] [--out-dir docs/img]
                                                 [--blender blender] [--zip LEGACY.zip]

Needs a Blender with a UI (Debian's /usr/bin/blender 3.4) and a display: it runs under
``xvfb-run`` (Debian package ``xvfb``), and clicks the sidebar's tab with ``xdotool`` (Blender
3.4 has no Python access to the active sidebar tab). The steps are the artist's:

1. ``blender -b``: install the legacy zip (built now by scripts/build_addon.py unless --zip)
   into a temporary user folder, enable it, save the preferences, make a small scene and save
   it as a .blend;
2. ``xvfb-run blender scene.blend``, one run per shot:
   - ``compare`` (addon-compare.png): the screen laid out as three Image Editors (the 3D View
     split in three) and a wider Properties editor on the Render tab; press Compare, show
     Core | Blender | ΔE in the three editors, scroll the Render properties to the Phong
     panel;
   - ``sidebar`` (addon-sidebar.png): the 3D View in Material Preview through the camera with
     its sidebar on the Phong tab, an Image Editor beside it; press Build Phong Nodes and
     Compare (as from the button: the modal operator), open the Objects list;
   and save a screenshot (bpy.ops.screen.screenshot).

Nothing outside the temporary folder, dist/ and ``--out`` is written. Exit 1 with one line on
failure.

Both halves live here: ``outside_main`` (the driver, run by the project's Python) and
``blender_main`` (the two steps above, run by that Blender through scripts/addon_screenshot.py,
whose bootstrap makes the checkout importable; Blender 3.4's own Python, so nothing here may
need a newer one at import time).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "addon_screenshot.py"  # what Blender runs with -P

# Blender runs scripts/addon_screenshot.py with `-P ... -- prepare|shoot ...`; anything else is the
# outside driver (which must not import bpy: the venv's bpy module has no UI).
IN_BLENDER = "--" in sys.argv and sys.argv[sys.argv.index("--") + 1:][:1] in (["prepare"], ["shoot"])


# ============================================================================= inside Blender
def make_scene(path: str) -> None:
    """A smooth sphere with Phong values on a plane with a Principled material (mapped), a point
    light with Phong values and a sun (mapped), one camera; 480x320."""
    import bpy

    scene = bpy.context.scene
    for ob in list(scene.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=1.0, location=(0, 0, 1))
    sphere = bpy.context.active_object
    bpy.ops.object.shade_smooth()
    bpy.ops.mesh.primitive_plane_add(size=8.0)
    plane = bpy.context.active_object
    red = bpy.data.materials.new("Red")
    red.phong.use_phong = True
    red.phong.ambient, red.phong.diffuse = (0.05, 0.02, 0.01), (0.8, 0.2, 0.1)
    red.phong.specular, red.phong.shininess = (0.6, 0.6, 0.6), 30.0
    red.diffuse_color = (0.8, 0.2, 0.1, 1.0)
    sphere.data.materials.append(red)
    grey = bpy.data.materials.new("Floor")
    grey.use_nodes = True
    bsdf = next(n for n in grey.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (0.5, 0.55, 0.6, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.5
    plane.data.materials.append(grey)
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    lamp.data.phong.use_phong = True
    lamp.data.phong.quadratic_attenuation = 0.0
    lamp.location = (3.0, -3.0, 4.0)
    scene.collection.objects.link(lamp)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 1.5
    sun.rotation_euler = (0.7, -0.3, 0.0)
    scene.collection.objects.link(sun)
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location, cam.rotation_euler = (0.0, -6.5, 2.6), (1.22, 0.0, 0.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 480, 320, 100
    bpy.context.view_layer.objects.active = sphere
    sphere.select_set(True)
    scene.phong.use_world_ambient = False
    scene.phong.ambient = (0.1, 0.1, 0.1)
    bpy.ops.wm.save_as_mainfile(filepath=path)


def add_texture(path: str) -> None:
    """The floor's base colour from a checker texture (an approximation the Objects list names),
    and a small collection instanced beside the sphere (rendered exactly)."""
    import bpy

    floor = bpy.data.materials["Floor"]
    bsdf = next(n for n in floor.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    checker = floor.node_tree.nodes.new("ShaderNodeTexChecker")
    floor.node_tree.links.new(checker.outputs["Color"], bsdf.inputs["Base Color"])
    scene = bpy.context.scene
    props = bpy.data.collections.new("Props")
    scene.collection.children.link(props)
    bpy.ops.mesh.primitive_ico_sphere_add(radius=0.35, subdivisions=3, location=(0, 0, 0.35))
    ico = bpy.context.active_object
    ico.data.materials.append(bpy.data.materials["Red"])
    for c in list(ico.users_collection):
        c.objects.unlink(ico)
    props.objects.link(ico)
    bpy.context.view_layer.layer_collection.children[props.name].exclude = True
    empty = bpy.data.objects.new("Props Instance", None)
    empty.instance_type, empty.instance_collection = "COLLECTION", props
    empty.location = (1.7, -0.6, 0.0)
    scene.collection.objects.link(empty)
    area = bpy.data.objects.new("Area", bpy.data.lights.new("Area", "AREA"))
    area.location = (-3.0, -2.0, 4.0)
    scene.collection.objects.link(area)
    bpy.context.view_layer.objects.active = bpy.data.objects["Sphere"]
    bpy.ops.wm.save_as_mainfile(filepath=path)


def prepare(zip_path: str, blend: str) -> None:
    import bpy

    bpy.ops.preferences.addon_install(filepath=zip_path)
    bpy.ops.preferences.addon_enable(module="phong_compare")
    bpy.context.preferences.view.show_splash = False
    bpy.context.preferences.system.use_region_overlap = False  # the camera frame fits beside the sidebar
    bpy.ops.wm.save_userpref()
    make_scene(blend)
    add_texture(blend.replace(".blend", "-sidebar.blend"))


def _override(window, area):
    region = next(r for r in area.regions if r.type == "WINDOW")
    return dict(window=window, screen=window.screen, area=area, region=region)


def _xdotool(*args) -> int:
    import subprocess
    return subprocess.run(["xdotool", *[str(a) for a in args]], capture_output=True, timeout=20).returncode


def shoot_sidebar(out: str, status_file: str) -> None:
    """Timers: Material Preview through the camera, the sidebar on the Phong tab, an Image Editor
    beside the 3D View, Build, Compare (modal, as the button), screenshot, quit."""
    import bpy

    from phong_core.files import write_text  # noqa: PLC0415

    panels = sys.modules["phong_compare"].panels
    drawn = {"n": 0}
    draw = panels.PHONG_PT_sidebar.draw

    def counting(self, context):
        drawn["n"] += 1
        draw(self, context)

    panels.PHONG_PT_sidebar.draw = counting
    # a modal operator's reports reach only the window's list, not the console: keep why
    # Compare ended without results, for the failure message
    compare_op = sys.modules["phong_compare"].ops_compare.PHONG_OT_compare
    ended = []
    modal_method = compare_op.modal

    def modal(self, context, event):
        result = modal_method(self, context, event)
        if result != {"RUNNING_MODAL"} and self._steps is not None and self._steps.error is not None:
            ended.append(f"{type(self._steps.error).__name__}: {self._steps.error}")
        return result

    compare_op.modal = modal

    def fail(msg):
        panels.PHONG_PT_sidebar.draw = draw
        compare_op.modal = modal_method
        write_text(status_file, msg)
        sys.modules.pop("__mp_main__", None)
        bpy.ops.wm.quit_blender()

    def win():
        return bpy.context.window_manager.windows[0]

    def view():
        return max((a for a in win().screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height)

    def steps():
        w = win()
        # [3D View 60 % | Image Editor 40 %]
        with bpy.context.temp_override(**_override(w, view())):
            bpy.ops.screen.area_split(direction="VERTICAL", factor=0.6)
        yield 0.5
        v = min((a for a in w.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.x)
        max((a for a in w.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.x).type = "IMAGE_EDITOR"
        space = v.spaces.active
        space.region_3d.view_perspective = "CAMERA"
        space.shading.type = "MATERIAL"
        space.overlay.show_overlays = False
        space.show_region_toolbar = False
        space.show_region_ui = True
        yield 1.0
        with bpy.context.temp_override(**_override(w, v)):
            bpy.ops.view3d.view_center_camera()
        ui = next(r for r in v.regions if r.type == "UI")
        top = w.height - (ui.y + ui.height)
        for x in (ui.x + ui.width - 10, ui.x + 10):  # click the tabs until the Phong tab draws
            for y in range(top + 10, top + min(ui.height, 500), 14):
                before = drawn["n"]
                _xdotool("mousemove", x, y, "click", "1")
                yield 0.3
                if drawn["n"] > before and drawn["n"] > 1:
                    break
            else:
                continue
            break
        if drawn["n"] == 0:
            raise RuntimeError("the sidebar's Phong tab was not found")
        _xdotool("mousemove", v.x + 40, w.height - (v.y + v.height // 2))
        yield 0.5
        with bpy.context.temp_override(**_override(w, v)):
            bpy.ops.view3d.view_center_camera()
            if "FINISHED" not in bpy.ops.phong.build_nodes("EXEC_DEFAULT", True):
                raise RuntimeError("Build Phong Nodes failed")
            bpy.ops.phong.compare("INVOKE_DEFAULT")
        progress = sys.modules["phong_compare"].ops_common.Progress
        yield 1.0
        while progress.current is not None:
            yield 0.5
        if not bpy.context.scene.phong.result.valid:
            raise RuntimeError(f"Compare left no statistics ({ended[-1] if ended else 'no error recorded'})")
        scene = bpy.context.scene
        scene.phong.notes_index = next((i for i, n in enumerate(scene.phong.notes) if n.status == "APPROXIMATED"), 0)
        yield 6.0  # EEVEE compiles the Phong materials for Material Preview
        with bpy.context.temp_override(window=w, screen=w.screen, area=w.screen.areas[0]):
            bpy.ops.screen.screenshot(filepath=out)
        fail("ok")

    it = steps()

    def tick():
        try:
            return next(it)
        except StopIteration:
            return None
        except Exception as e:  # noqa: BLE001 - reported to the caller through the status file
            import traceback
            traceback.print_exc()
            fail(f"{type(e).__name__}: {e}")
            return None

    bpy.app.timers.register(tick, first_interval=2.0)


def shoot(out: str, status_file: str) -> None:
    """Timers: press Compare, lay out, scroll, screenshot, quit (the UI must draw in between)."""
    import bpy

    from phong_core.files import write_text  # noqa: PLC0415

    state = {"step": 0}

    def fail(msg):
        write_text(status_file, msg)
        sys.modules.pop("__mp_main__", None)  # Blender 3.x -P + multiprocessing: see tests/support/addon_blender_child.py
        bpy.ops.wm.quit_blender()

    def tick():
        try:
            return steps[state["step"]]()
        except Exception as e:  # noqa: BLE001 - reported to the caller through the status file
            import traceback
            traceback.print_exc()
            fail(f"step {state['step']}: {type(e).__name__}: {e}")
            return None

    def split_widest_view(factor):
        """Split the widest 3D View vertically at ``factor`` (one split per UI redraw)."""
        def step():
            win = bpy.context.window_manager.windows[0]
            area = max((a for a in win.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width)
            with bpy.context.temp_override(**_override(win, area)):
                bpy.ops.screen.area_split(direction="VERTICAL", factor=factor)
            state["step"] += 1
            return 0.5
        return step

    def assign_types():
        """Rightmost new area: a wide Properties editor (Render tab, set once drawn); the three
        others: Image Editors. The original Properties editor shows the Material tab."""
        win = bpy.context.window_manager.windows[0]
        views = sorted((a for a in win.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.x)
        if len(views) != 4:
            raise RuntimeError(f"expected 4 split 3D Views, got {len(views)}")
        next(a for a in win.screen.areas if a.type == "PROPERTIES").spaces.active.context = "MATERIAL"
        views[-1].type = "PROPERTIES"
        for area in views[:3]:
            area.type = "IMAGE_EDITOR"
        state["step"] += 1
        return 0.5

    def press_compare():
        win = bpy.context.window_manager.windows[0]
        wide = max((a for a in win.screen.areas if a.type == "PROPERTIES"), key=lambda a: a.width)
        wide.spaces.active.context = "RENDER"
        editor = next(a for a in win.screen.areas if a.type == "IMAGE_EDITOR")
        with bpy.context.temp_override(**_override(win, editor)):
            result = bpy.ops.phong.compare()
        if "FINISHED" not in result:
            raise RuntimeError(f"phong.compare returned {result}")
        editors = sorted((a for a in win.screen.areas if a.type == "IMAGE_EDITOR"), key=lambda a: a.x)
        for area, name in zip(editors, ("Phong Core", "Phong Blender", "Phong ΔE2000")):
            area.spaces.active.image = bpy.data.images[name]
            with bpy.context.temp_override(**_override(win, area)):
                bpy.ops.image.view_all(fit_view=True)
        state["step"] += 1
        return 1.0

    def scroll():
        win = bpy.context.window_manager.windows[0]
        for props in (a for a in win.screen.areas if a.type == "PROPERTIES"):
            with bpy.context.temp_override(**_override(win, props)):
                for _ in range(60):
                    bpy.ops.view2d.scroll_down(deltax=0, deltay=60)
        state["step"] += 1
        return 1.0

    def screenshot():
        win = bpy.context.window_manager.windows[0]
        with bpy.context.temp_override(window=win, screen=win.screen, area=win.screen.areas[0]):
            bpy.ops.screen.screenshot(filepath=out)
        fail("ok")
        return None

    # 3D View -> [70 % | 30 %] -> [1/3 | 2/3 | 30 %] -> [1/3 | 1/3 | 1/3 | 30 %] of 70 %
    steps = [split_widest_view(0.70), split_widest_view(1.0 / 3.0), split_widest_view(0.5), assign_types,
             press_compare, scroll, screenshot]
    bpy.app.timers.register(tick, first_interval=2.0)  # each step returns the delay to the next


def blender_main() -> None:
    args = sys.argv[sys.argv.index("--") + 1:]
    if args[0] == "prepare":
        prepare(args[1], args[2])
        sys.modules.pop("__mp_main__", None)
    elif args[0] == "shoot":
        (shoot_sidebar if len(args) > 3 and args[3] == "sidebar" else shoot)(args[1], args[2])


# ============================================================================= outside Blender
def outside_main(argv=None) -> int:
    import argparse
    import os
    import shutil
    import subprocess
    import tempfile

    from phong_core.files import atomic_path
    from phong_tools.packaging.addon_build import BuildError, build

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out-dir", default=str(ROOT / "docs" / "img"),
                    help="folder of addon-compare.png and addon-sidebar.png (default docs/img)")
    ap.add_argument("--shot", choices=("compare", "sidebar", "all"), default="all")
    ap.add_argument("--blender", default=os.environ.get("BLENDER", "blender"))
    ap.add_argument("--zip", help="legacy zip to install (default: build dist/phong_compare-*-legacy.zip now)")
    ap.add_argument("--size", default="1600x1000", help="screen size (default 1600x1000)")
    args = ap.parse_args(argv)

    def die(msg):
        print(f"addon_screenshot: error: {msg}", file=sys.stderr)
        return 1

    blender = shutil.which(args.blender)
    if blender is None:
        return die(f"no Blender executable {args.blender!r}: apt-get install blender python3-numpy, or --blender PATH")
    if shutil.which("xvfb-run") is None:
        return die("xvfb-run not found: apt-get install xvfb (Blender's UI needs a display)")
    if args.shot != "compare" and shutil.which("xdotool") is None:
        return die("xdotool not found: apt-get install xdotool (it clicks the sidebar's Phong tab)")
    zip_path = args.zip
    if zip_path is None:  # always from the current sources: a stale dist/ zip would mislead
        try:
            zip_path = str(build(ROOT / "dist", None, None, extension=False)[0])
        except BuildError as e:
            return die(f"building the add-on (phong_tools.packaging.addon_build) failed: {e}")
    out_dir = Path(args.out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    shots = ("compare", "sidebar") if args.shot == "all" else (args.shot,)
    w, h = args.size.split("x")
    with tempfile.TemporaryDirectory(prefix="addon_screenshot_") as tmp:
        # without PYTHONPATH (the checkout's addon/ on it, as the project's tools are often run):
        # Blender must import the add-on the zip installed, with its bundled colour-science, not
        # the checkout's phong_compare, which has none (Compare then stops at once: the failure
        # "Compare left no statistics"); the scripts' bootstrap makes the checkout importable
        base = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        env = {**base, "BLENDER_USER_SCRIPTS": f"{tmp}/scripts", "BLENDER_USER_CONFIG": f"{tmp}/config",
               "BLENDER_USER_DATAFILES": f"{tmp}/datafiles", "BLENDER_USER_RESOURCES": f"{tmp}/user"}
        blend, status, shot = f"{tmp}/scene.blend", f"{tmp}/status.txt", f"{tmp}/shot.png"
        me = str(SCRIPT)
        r = subprocess.run([blender, "-b", "--factory-startup", "--python-exit-code", "1", "-P", me, "--",
                            "prepare", zip_path, blend], env=env, capture_output=True, text=True, timeout=300)
        if r.returncode != 0 or not os.path.isfile(blend):
            return die(f"preparing the scene failed: {(r.stdout + r.stderr).strip().splitlines()[-1:]}")
        for kind in shots:
            scene_file = blend if kind == "compare" else blend.replace(".blend", "-sidebar.blend")
            if os.path.isfile(status):
                os.remove(status)
            sw, sh = (w, h) if kind == "compare" else (w, str(int(h) + 100))  # room for the sidebar's lists
            r = subprocess.run(["xvfb-run", "-a", "-s", f"-screen 0 {sw}x{sh}x24", blender, scene_file,
                                "--window-geometry", "0", "0", sw, sh, "-P", me, "--", "shoot", shot, status, kind],
                               env=env, capture_output=True, text=True, timeout=600)
            msg = Path(status).read_text(encoding="utf-8") if os.path.isfile(status) else "no status (Blender crashed?)"
            if msg != "ok" or not os.path.isfile(shot):
                return die(f"{kind} screenshot failed: {msg}; {(r.stdout + r.stderr).strip().splitlines()[-3:]}")
            out = out_dir / f"addon-{kind}.png"
            with atomic_path(out) as tmp_out:
                shutil.copyfile(shot, tmp_out)
            os.remove(shot)
            print(out)
    return 0

