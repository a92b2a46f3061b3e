"""Run by tests/addon/test_blender_engine.py in its own bpy process: ``python tests/support/engine_child.py draw OUT.json``.

``draw``: the render engine's viewport session renders a small scene and draws it three times
into a gpu.types.GPUOffScreen after gpu.init() (the bpy module's background GPU context), then
reads the framebuffer back and writes how far it is from the core's image (clamped to [0, 1]:
the offscreen target holds 8-bit values) with the frame times.

``depth``: the session's depth written into an offscreen depth buffer, and a square drawn with
depth testing behind, through and in front of the core's surfaces (``depth`` below)."""

from __future__ import annotations

import json
import sys

import numpy as np


def draw(out: str) -> None:
    import bpy
    import gpu
    from mathutils import Matrix

    import phong_compare
    from phong_compare import engine
    from phong_tools.oracles import blender_scenes as bs

    gpu.init()
    phong_compare.register()
    scene = bs.reset()
    bs.camera(scene, location=(0.0, -5.0, 1.0), target=(0.0, 0.0, 0.0))
    bs.uv_sphere("Sphere", 32, 16, (0.0, 0.0, 0.0), 1.0,
                 mat=bs.material("Red", dict(ambient=(0.1, 0.0, 0.0), diffuse=(0.8, 0.2, 0.1),
                                             specular=(0.5, 0.5, 0.5), emission=(0.0, 0.0, 0.0), shininess=20.0)))
    bs.light(scene, "point", location=(2.0, -3.0, 3.0),
             phong=dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0)))
    w, h = 128, 96
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = scene.camera.evaluated_get(depsgraph)
    session = engine.ViewportSession()
    session.sync(depsgraph)
    offscreen = gpu.types.GPUOffScreen(w, h)
    for i in range(3):
        view = Matrix.Rotation(0.05 * i, 4, "Y") @ cam.matrix_world.inverted()
        session.frame(w, h, view, cam.calc_matrix_camera(depsgraph, x=w, y=h))
        with offscreen.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0))
            with gpu.matrix.push_pop():  # the region's pixel space, as view_draw has it
                gpu.matrix.load_matrix(Matrix.Identity(4))
                gpu.matrix.load_projection_matrix(Matrix.Identity(4))
                gpu.matrix.translate((-1.0, -1.0))
                gpu.matrix.scale((2.0 / w, 2.0 / h))
                gpu.state.blend_set("ALPHA_PREMULT")
                session.draw(transparent=False)
                gpu.state.blend_set("NONE")
            buf = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        session.drawn(0.0)
    buf.dimensions = w * h * 4
    drawn = np.array(buf, dtype=np.float32).reshape(h, w, 4)[::-1]  # framebuffer rows from the bottom
    expected = np.clip(session.rgba, 0.0, 1.0)
    expected[..., 3] = 1.0
    result = {"max_abs": float(np.abs(drawn - expected).max()), "covered": int((session.rgba[..., 3] == 1).sum()),
              "frames": len(session.times.frames), "draw_ms": 0.0}
    with open(out, "w") as f:
        json.dump(result, f)


def _quad_at(eye, forward, right, up, distance, half=50.0):
    """Two triangles of a square facing the camera at view depth ``distance``, 2 * half wide."""
    c = eye + forward * distance
    corners = [c + (sx * right + sy * up) * half for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return [tuple(corners[i]) for i in (0, 1, 2, 0, 2, 3)]


def depth(out: str) -> None:
    """The viewport session's depth (ViewportSession.draw_depth) under overlays: the core renders
    two spheres, its depth goes into an offscreen framebuffer's depth buffer, then a red square
    facing the camera is drawn with depth testing (as Blender's overlays are) at three view
    depths: behind both spheres, at the median depth of the seen surface points, in front of
    both; and once more behind them with no depth written (the control). Records, per pixel,
    whether red shows, beside the core's own view depth (engine.view_depth) and coverage."""
    import bpy
    import gpu
    from gpu_extras.batch import batch_for_shader
    from mathutils import Matrix

    import phong_compare
    from phong_compare import engine
    from phong_tools.oracles import blender_scenes as bs

    gpu.init()
    phong_compare.register()
    scene = bs.reset()
    bs.camera(scene, location=(0.5, -6.0, 1.5), target=(0.0, 0.0, 0.0))
    red = dict(ambient=(0.1, 0.0, 0.0), diffuse=(0.8, 0.2, 0.1), specular=(0.5, 0.5, 0.5),
               emission=(0.0, 0.0, 0.0), shininess=20.0)
    bs.uv_sphere("Near", 32, 16, (-0.6, -1.0, 0.0), 0.9, mat=bs.material("Red", red))
    bs.uv_sphere("Far", 32, 16, (0.9, 1.0, 0.2), 1.2, mat=bs.material("Red2", red))
    bs.light(scene, "point", location=(2.0, -3.0, 3.0),
             phong=dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0)))
    w, h = 160, 90
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = scene.camera.evaluated_get(depsgraph)
    view, window = cam.matrix_world.inverted(), cam.calc_matrix_camera(depsgraph, x=w, y=h)
    session = engine.ViewportSession()
    session.sync(depsgraph)
    session.frame(w, h, view, window)
    core_depth = engine.view_depth(session.scene, session.renderer, session.face)
    covered = session.face >= 0
    world = cam.matrix_world
    eye = np.array(world.translation)
    forward = -np.array(world.col[2][:3])
    right, up = np.array(world.col[0][:3]), np.array(world.col[1][:3])
    seen = core_depth[covered]
    depths = {"behind": float(seen.max()) + 1.0, "median": float(np.median(seen)), "front": float(seen.min()) - 0.5}
    try:
        shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    except (ValueError, KeyError):
        shader = gpu.shader.from_builtin("3D_UNIFORM_COLOR")
    offscreen = gpu.types.GPUOffScreen(w, h)
    shown = {}
    for name, d, with_depth in [(k, v, True) for k, v in depths.items()] + [("control", depths["behind"], False)]:
        with offscreen.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
            drew = session.draw_depth() if with_depth else False
            with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
                gpu.matrix.load_matrix(view)
                gpu.matrix.load_projection_matrix(window)
                gpu.state.depth_test_set("LESS_EQUAL")
                gpu.state.depth_mask_set(False)
                batch = batch_for_shader(shader, "TRIS", {"pos": _quad_at(eye, forward, right, up, d)})
                shader.bind()
                shader.uniform_float("color", (1.0, 0.0, 0.0, 1.0))
                batch.draw(shader)
                gpu.state.depth_test_set("NONE")
            buf = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
        buf.dimensions = w * h * 4
        rgba = np.array(buf, dtype=np.float32).reshape(h, w, 4)[::-1]
        shown[name] = {"distance": d, "drew_depth": bool(drew), "red": (rgba[..., 0] > 0.5).tolist()}
    fast, exact = session.window_depth(), session.window_depth(exact=True)
    result = {"size": [w, h], "covered": covered.tolist(), "core_depth": core_depth.tolist(), "shown": shown,
              "depth_ms": 1000.0 * session.depth_seconds,
              "plane_vs_point_max": float(np.abs(fast - exact)[covered[::-1]].max())}
    with open(out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    {"draw": draw, "depth": depth}[sys.argv[1]](*sys.argv[2:])
