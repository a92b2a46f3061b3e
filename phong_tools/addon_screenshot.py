"""Screenshot of the add-on in Blender's UI for docs/addon.md (what an artist sees after Compare).

    .venv/bin/python scripts/addon_screenshot.py [--out docs/img/addon-compare.png] [--blender blender]

Needs a Blender with a UI (Debian's /usr/bin/blender 3.4) and a display: it runs under
``xvfb-run`` (Debian package ``xvfb``). The steps are the artist's:

1. ``blender -b``: install the legacy zip (built now by scripts/build_addon.py unless --zip)
   into a temporary user folder, enable it, save the preferences, make a small scene and save
   it as a .blend;
2. ``xvfb-run blender scene.blend``: lay the screen out as three Image Editors (the 3D View
   split in three) and a wider Properties editor on the Render tab, press Compare
   (phong.compare), show Core | Blender | ΔE in the three editors, scroll the Render
   properties to the Phong panel and save a screenshot (bpy.ops.screen.screenshot).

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

ROOT = Path(__file__).resolve().parents[1]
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


def prepare(zip_path: str, blend: str) -> None:
    import bpy

    bpy.ops.preferences.addon_install(filepath=zip_path)
    bpy.ops.preferences.addon_enable(module="phong_compare")
    bpy.context.preferences.view.show_splash = False
    bpy.ops.wm.save_userpref()
    make_scene(blend)


def _override(window, area):
    region = next(r for r in area.regions if r.type == "WINDOW")
    return dict(window=window, screen=window.screen, area=area, region=region)


def shoot(out: str, status_file: str) -> None:
    """Timers: press Compare, lay out, scroll, screenshot, quit (the UI must draw in between)."""
    import bpy

    from phong_core.files import write_text  # noqa: PLC0415

    state = {"step": 0}

    def fail(msg):
        write_text(status_file, msg)
        sys.modules.pop("__mp_main__", None)  # Blender 3.x -P + multiprocessing: see tests/addon_blender_child.py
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
        shoot(args[1], args[2])


# ============================================================================= outside Blender
def outside_main(argv=None) -> int:
    import argparse
    import os
    import shutil
    import subprocess
    import tempfile

    from phong_core.files import atomic_path
    from phong_tools.addon_build import BuildError, build

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "addon-compare.png"))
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
    zip_path = args.zip
    if zip_path is None:  # always from the current sources: a stale dist/ zip would mislead
        try:
            zip_path = str(build(ROOT / "dist", None, None, extension=False)[0])
        except BuildError as e:
            return die(f"building the add-on (phong_tools.addon_build) failed: {e}")
    out = Path(args.out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    w, h = args.size.split("x")
    with tempfile.TemporaryDirectory(prefix="addon_screenshot_") as tmp:
        env = {**os.environ, "BLENDER_USER_SCRIPTS": f"{tmp}/scripts", "BLENDER_USER_CONFIG": f"{tmp}/config",
               "BLENDER_USER_DATAFILES": f"{tmp}/datafiles", "BLENDER_USER_RESOURCES": f"{tmp}/user"}
        blend, status, shot = f"{tmp}/scene.blend", f"{tmp}/status.txt", f"{tmp}/shot.png"
        me = str(SCRIPT)
        r = subprocess.run([blender, "-b", "--factory-startup", "--python-exit-code", "1", "-P", me, "--",
                            "prepare", zip_path, blend], env=env, capture_output=True, text=True, timeout=300)
        if r.returncode != 0 or not os.path.isfile(blend):
            return die(f"preparing the scene failed: {(r.stdout + r.stderr).strip().splitlines()[-1:]}")
        r = subprocess.run(["xvfb-run", "-a", "-s", f"-screen 0 {w}x{h}x24", blender, blend,
                            "--window-geometry", "0", "0", w, h, "-P", me, "--", "shoot", shot, status],
                           env=env, capture_output=True, text=True, timeout=600)
        msg = Path(status).read_text(encoding="utf-8") if os.path.isfile(status) else "no status (Blender crashed?)"
        if msg != "ok" or not os.path.isfile(shot):
            return die(f"screenshot failed: {msg}; {(r.stdout + r.stderr).strip().splitlines()[-3:]}")
        with atomic_path(out) as tmp_out:
            shutil.copyfile(shot, tmp_out)
    print(out)
    return 0

