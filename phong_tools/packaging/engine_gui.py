"""The render engine in Blender's real UI (run inside a Blender with a display, e.g. Debian's 3.4
under xvfb-run): the viewport's Rendered mode orbiting a scene, F12, and screenshots.

    xvfb-run -a -s "-screen 0 1280x800x24" blender --factory-startup -p 0 0 W H \\
        -P scripts/engine_gui.py -- OUT_DIR [--blend FILE] [--frames 100] [--size 640x360]

(``phong_tools.bench.engine --gui`` starts it that way; ``--screenshot PNG`` instead takes one
screenshot of the default layout with the 3D View in Rendered shading from the scene camera and
the Render tab showing the engine: the README's picture.) Steps, one per timer tick so Blender's
event loop draws in between: open FILE (scripts disabled, the UI kept), the engine chosen, the
largest 3D View maximized (no header, no side regions: its window region is the whole Blender
window, W x H) in Rendered shading; then ``--frames`` redraws orbiting the view around the
scene, each a synchronous window redraw (``wm.redraw_timer`` DRAW_WIN_SWAP: the engine's
view_draw, overlays, buffer swap; coarse frames while the view moves, the divisor of each in
"factors"); then the view stops and the script waits, asking for no redraw, until the engine's
own refinement timer has drawn the full frame ("refined_after_s"); a screenshot of the viewport; F12 into OUT_DIR/f12.exr.
Writes OUT_DIR/scene.json (the extracted scene F12 rendered) and OUT_DIR/gui.json: Blender's version, the region size, the engine's frame times
(viewport.FrameTimes: update, render, draw per frame), the wall time of each whole redraw,
the F12 seconds, the reads of the mesh cache, errors.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import traceback


def main(argv: list[str]) -> None:
    import bpy

    out = argv[0]
    opts = dict(zip(argv[1::2], argv[2::2]))
    blend = os.path.abspath(opts["--blend"]) if "--blend" in opts else None
    frames = int(opts.get("--frames", 100))
    size = tuple(int(v) for v in opts.get("--size", "640x360").split("x"))
    shot = opts.get("--screenshot")  # only a screenshot of the window as laid out by default, into this PNG
    os.makedirs(out, exist_ok=True)
    state = {"errors": [], "blender": bpy.app.version_string, "frames": frames, "redraw_s": []}
    import phong_compare  # noqa: PLC0415

    phong_compare.register()
    from phong_compare import engine  # noqa: PLC0415

    steps = []

    def finish():
        with open(os.path.join(out, "gui.json"), "w") as f:
            json.dump(state, f, indent=1)
        sys.modules.pop("__mp_main__", None)  # Blender 3.4 quits cleanly then (docs/addon.md)
        bpy.ops.wm.quit_blender()

    def tick():
        try:
            if not steps:
                finish()
                return None
            again = steps[0]()
            if not again:
                steps.pop(0)
            return 0.05
        except Exception:  # noqa: BLE001 - recorded, then quit
            state["errors"].append(traceback.format_exc())
            finish()
            return None

    def view3d():
        win = bpy.context.window_manager.windows[0]
        areas = [a for a in win.screen.areas if a.type == "VIEW_3D"]
        area = max(areas, key=lambda a: a.width * a.height)
        region = next(r for r in area.regions if r.type == "WINDOW")
        return win, area, region

    def open_scene():
        if blend:
            bpy.ops.wm.open_mainfile(filepath=blend, load_ui=False, use_scripts=False)
        scene = bpy.context.scene
        scene.render.engine = engine.ENGINE_ID
        scene.view_settings.view_transform = "Standard"  # the core's PNGs are plain sRGB
        scene.view_settings.look = "None"

    hide = ["show_region_toolbar", "show_region_ui", "show_region_header"]

    def hide_regions():
        """The 3D View's side regions and header hidden, one per tick (all at once crashes 3.4)."""
        if not hide:
            return False
        win, area, region = view3d()
        setattr(area.spaces.active, hide.pop(0), False)
        return True

    def close_others():
        """One area closed per tick until the 3D View and the one below it remain."""
        win, area, region = view3d()
        others = [a for a in win.screen.areas if a != area]
        below = [a for a in others if a.y < area.y and a.x <= area.x + 1]
        extra = [a for a in others if a not in below[:1]]
        if not extra:
            return False
        with bpy.context.temp_override(window=win, area=extra[0]):
            bpy.ops.screen.area_close()
        return True

    def fit_region():
        """Move the edge between the 3D View and the area below until the region is the size."""
        win, area, region = view3d()
        want = size[1]
        if region.height == want or fit_region.tries > 8:
            return False
        fit_region.tries += 1
        try:
            with bpy.context.temp_override(window=win, area=area):
                bpy.ops.screen.area_move(x=area.x + area.width // 2, y=area.y, delta=region.height - want)
        except RuntimeError:  # no edge below the 3D View to move (it fills the window): the size as it is
            return False
        return True

    fit_region.tries = 0

    def rendered():
        win, area, region = view3d()
        space = area.spaces.active
        space.shading.type = "RENDERED"
        space.overlay.show_overlays = True
        space.lens = 100.0  # a 3D View's lens is zoomed by 2 (Blender's viewport convention): the camera's 50 mm view
        rv3d = space.region_3d
        rv3d.view_perspective = "PERSP"
        rv3d.view_location = (0.0, 0.0, 0.0)
        cam = bpy.context.scene.camera
        rv3d.view_distance = cam.matrix_world.translation.length if cam is not None else 7.2
        state["region"] = [region.width, region.height]

    orbit = {"i": 0}

    def orbit_step():
        from mathutils import Euler  # noqa: PLC0415

        win, area, region = view3d()
        rv3d = area.spaces.active.region_3d
        i = orbit["i"]
        rv3d.view_rotation = Euler((math.radians(78.0), 0.0, 2.0 * math.pi * i / frames), "XYZ").to_quaternion()
        t = time.perf_counter()
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
        state["redraw_s"].append(time.perf_counter() - t)
        state.setdefault("factors", []).append(max(engine.SESSIONS, key=lambda s: len(s.times.frames)).factor
                                               if engine.SESSIONS else None)
        orbit["i"] += 1
        if orbit["i"] >= frames:
            settle.start = time.perf_counter()
            return False
        return True

    def settle():
        """The view stopped: wait (no redraw asked here) until the engine's own timer has brought
        the full-resolution frame, as a user sees it a moment after letting go; at most 5 s."""
        sessions = list(engine.SESSIONS)
        waited = time.perf_counter() - settle.start
        pending = any(s.refine_pending for s in sessions)
        if pending and waited < 5.0:
            return True
        state["refined_after_s"] = waited if not pending else None
        return False

    settle.start = 0.0

    def collect():
        sessions = list(engine.SESSIONS)
        state["sessions"] = len(sessions)
        if sessions:
            s = max(sessions, key=lambda s: len(s.times.frames))
            state["frame_times"] = s.times.frames
            state["summary"] = s.times.summary()
            state["mesh_reads"] = s.cache.reads
            state["syncs"] = s.syncs
            state["image_size"] = list(s.rgba.shape[:2]) if s.rgba is not None else None
            state["factor"], state["refine_pending"] = s.factor, s.refine_pending
            # the core's depth written for the overlays (ViewportSession.draw_depth)
            state["depth_drawn"], state["depth_ms"] = s.depth_texture is not None, 1000.0 * s.depth_seconds
            state["covered"] = int((s.rgba[..., 3] > 0).sum()) if s.rgba is not None else 0

    def screenshot():
        win, area, region = view3d()
        path = os.path.join(out, "viewport.png")
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
            bpy.ops.screen.screenshot(filepath=path)
        state["screenshot"] = path

    def f12():
        scene = bpy.context.scene
        scene.render.filepath = os.path.join(out, "f12.exr")
        scene.render.image_settings.file_format = "OPEN_EXR"
        scene.render.image_settings.color_depth = "32"
        t = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        state["f12_seconds"] = time.perf_counter() - t
        state["f12_written"] = os.path.exists(scene.render.filepath)
        from phong_compare import pipeline  # noqa: PLC0415
        from phong_core.scenefile import save_scene  # noqa: PLC0415

        save_scene(pipeline.extract(scene)[0], os.path.join(out, "scene"))  # what F12 rendered, for the test

    def scene_view():
        """The 3D View seen from the scene camera (a user view, so the overlays and the whole
        region show), the Properties editor on the Render tab (the engine's name), one redraw."""
        win, area, region = view3d()
        space = area.spaces.active
        space.shading.type = "RENDERED"
        space.overlay.show_floor = False
        space.overlay.show_axis_x = space.overlay.show_axis_y = False
        space.overlay.show_extras = False  # the camera and the light objects
        for ob in bpy.context.scene.objects:
            ob.select_set(False)
        rv3d = space.region_3d
        rv3d.view_perspective = "PERSP"
        rv3d.view_matrix = bpy.context.scene.camera.matrix_world.inverted()
        for a in win.screen.areas:
            if a.type == "PROPERTIES":
                a.spaces.active.context = "RENDER"
        state["region"] = [region.width, region.height]

    def window_shot():
        win, area, region = view3d()
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=2)
            bpy.ops.screen.screenshot(filepath=shot)
        state["screenshot"] = shot
        collect()

    if shot:
        steps += [open_scene, scene_view, window_shot]
    else:
        steps += [open_scene, hide_regions, close_others, fit_region, rendered, orbit_step, settle, collect, screenshot,
                  f12]
    bpy.app.timers.register(tick, first_interval=1.0, persistent=True)  # survives the file load


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
