"""Run by tests/addon/test_blender_engine.py in its own bpy process: ``python tests/support/engine_child.py draw OUT.json``.

``draw``: the render engine's viewport session renders a small scene and draws it three times
into a gpu.types.GPUOffScreen after gpu.init() (the bpy module's background GPU context), then
reads the framebuffer back and writes how far it is from the core's image (clamped to [0, 1]:
the offscreen target holds 8-bit values) with the frame times."""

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


if __name__ == "__main__":
    {"draw": draw}[sys.argv[1]](*sys.argv[2:])
