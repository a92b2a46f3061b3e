"""The render engine "Phong (course)" in the bpy module: F12 writes the core's image and the view
depth, the viewport renders the 3D View's own view, re-reads only the objects that changed, and
draws its image with the gpu module; Blender's material, light and world panels are shown.

F12 is pressed through bpy.ops.render.render (a multilayer EXR is read back with OpenImageIO);
the viewport's view_update / view_draw are driven through engine.ViewportSession with the
matrices a 3D View in camera view would have (camera.calc_matrix_camera) and the depsgraphs of
depsgraph_update_post (what view_update receives); drawing runs in a child process with
gpu.init() and an offscreen framebuffer (tests/support/engine_child.py), so no GPU context leaks into
the other tests. The GUI itself is tested under Xvfb in tests/addon/test_engine_ui.py.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from phong_core.render import Renderer  # noqa: E402
from phong_tools.oracles import blender_scenes as bs  # noqa: E402

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture()
def addon():
    import phong_compare  # noqa: PLC0415
    from phong_compare import engine  # noqa: PLC0415

    mine = not hasattr(bpy.types.Material, "phong")
    if mine:
        phong_compare.register()
    elif not hasattr(bpy.types, engine.PHONG_RE_course.__name__):
        engine.register()
    yield engine
    if mine:
        phong_compare.unregister()


def _scene(width=96, height=64):
    """A sphere over a ground plane, seen from above at height 6 by a camera looking down -Z."""
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    cam = bs.camera(scene, location=(0.3, -0.2, 6.0), target=(0.3, -0.2, 0.0))
    cam.rotation_euler = (0.0, 0.0, 0.0)  # straight down, image x = world x
    red = bs.material("Red", dict(ambient=(0.1, 0.0, 0.0), diffuse=(0.8, 0.2, 0.1), specular=(0.5, 0.5, 0.5),
                                  emission=(0.0, 0.0, 0.0), shininess=20.0))
    grey = bs.material("Grey", dict(ambient=(0.05, 0.05, 0.05), diffuse=(0.6, 0.6, 0.6), specular=(0.0, 0.0, 0.0),
                                    emission=(0.0, 0.0, 0.0), shininess=1.0))
    bs.uv_sphere("Sphere", 32, 16, (0.0, 0.0, 1.0), 1.0, mat=red)
    bs.plane("Ground", 30.0, (0.0, 0.0, 0.0), mat=grey)
    bs.light(scene, "point", location=(2.0, -3.0, 5.0),
             phong=dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0)))
    bpy.context.view_layer.update()
    return scene


def _f12(scene, path: Path):
    scene.render.engine = "PHONG_COURSE"
    bpy.context.view_layer.use_pass_z = True
    scene.render.filepath = str(path)
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):
        settings.media_type = "MULTI_LAYER_IMAGE"
    else:
        settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"
    if hasattr(settings, "use_exr_interleave"):  # Blender 5 writes multi-part files; one part reads simply
        settings.use_exr_interleave = True
    bpy.ops.render.render(write_still=True)
    import OpenImageIO as oiio  # noqa: PLC0415 - shipped with bpy

    inp = oiio.ImageInput.open(str(path))
    names = list(inp.spec().channelnames)
    px = inp.read_image(format="float")
    inp.close()
    pick = lambda *c: px[..., [names.index(f"{bpy.context.view_layer.name}.{x}") for x in c]]
    return pick("Combined.R", "Combined.G", "Combined.B", "Combined.A"), pick("Depth.Z")[..., 0]


def test_f12_writes_the_core_image_and_the_view_depth(addon, tmp_path):
    from phong_compare import pipeline  # noqa: PLC0415

    scene = _scene()
    rgba, depth = _f12(scene, tmp_path / "f12.exr")
    core_scene, _ = pipeline.extract(scene)
    expected = Renderer(core_scene).render()
    np.testing.assert_array_equal(rgba[..., :3], expected.rgba[..., :3])
    assert (rgba[..., 3] == 1.0).all()  # opaque: the world colour behind, as Cycles without Film > Transparent
    # depth: the ground (z = 0) lies 6 below the camera everywhere; the sphere (top at z = 2) nearer
    sphere = expected.surface[..., 0] == 0
    ground = expected.surface[..., 0] == 1
    assert ground.sum() > 1000 and sphere.sum() > 500
    np.testing.assert_allclose(depth[ground], 6.0, rtol=1e-6)
    assert depth[sphere].min() == pytest.approx(4.0, abs=0.02) and depth[sphere].max() < 6.0


def test_f12_transparent_film_keeps_the_coverage(addon, tmp_path):
    scene = _scene()
    bpy.data.objects.remove(bpy.data.objects["Ground"])
    scene.render.film_transparent = True
    rgba, depth = _f12(scene, tmp_path / "f12.exr")
    assert set(np.unique(rgba[..., 3])) == {0.0, 1.0}
    assert (depth[rgba[..., 3] == 0] == 1e10).all()


def test_f12_reports_progress_and_stops_on_cancel(addon, tmp_path, monkeypatch):
    """Esc during F12 makes RenderEngine.test_break answer True: the engine hands the core
    test_break as RenderSettings.cancel (asked before every band; the core's own test is
    tests/core/test_render_reuse.py) and update_progress as its progress callback; a cancelled render
    leaves the Render Result empty. The core's render is wrapped here to see what it is given."""
    render_module = sys.modules["phong_core.render"]  # the module the engine calls (phong_core.render is a function)
    real = render_module.Renderer.render
    seen = {}

    def spy(self, settings=None, **overrides):
        seen["cancel"] = settings.cancel()  # Blender's test_break: False, nobody pressed Esc
        settings.progress(0.5)  # Blender's update_progress accepts the fraction
        seen["calls"] = seen.get("calls", 0) + 1
        if seen.get("cancel_now"):
            raise render_module.RenderCancelled("cancelled by the test")
        return real(self, settings, **overrides)

    monkeypatch.setattr(render_module.Renderer, "render", spy)
    scene = _scene()
    rgba, _ = _f12(scene, tmp_path / "f12.exr")
    assert seen == {"cancel": False, "calls": 1} and rgba[..., :3].max() > 0.1
    seen["cancel_now"] = True
    rgba, _ = _f12(scene, tmp_path / "cancelled.exr")
    assert seen["calls"] == 2 and rgba.max() == 0.0  # nothing written into the Render Result


def test_f12_with_nothing_to_render_reports_it(addon, tmp_path):
    scene = _scene()
    for name in ("Sphere", "Ground"):
        bpy.data.objects.remove(bpy.data.objects[name])
    with pytest.raises(RuntimeError, match="nothing to render"):  # the engine's report, one line
        _f12(scene, tmp_path / "empty.exr")  # Blender 5.3 crashed here when the engine left no Render Result


def _camera_view(scene, w, h):
    """(view, window) matrices of a 3D View in camera view of ``scene``'s camera at w x h."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = scene.camera.evaluated_get(depsgraph)
    return cam.matrix_world.inverted(), cam.calc_matrix_camera(depsgraph, x=w, y=h)


@pytest.mark.parametrize("kind", ["perspective", "orthographic", "shifted"])
def test_viewport_renders_the_views_camera(addon, kind):
    from phong_compare import pipeline  # noqa: PLC0415

    scene = _scene(120, 80)
    cam = scene.camera
    cam.location = (2.0, -5.0, 4.0)
    bs.look_at(cam, (2.0, -5.0, 4.0), (0.0, 0.0, 0.5))
    if kind == "orthographic":
        cam.data.type, cam.data.ortho_scale = "ORTHO", 6.0
    if kind == "shifted":
        cam.data.shift_x, cam.data.shift_y, cam.data.lens = 0.1, -0.05, 70.0
    bpy.context.view_layer.update()
    session = addon.ViewportSession()
    session.sync(bpy.context.evaluated_depsgraph_get())
    view, window = _camera_view(scene, 120, 80)
    assert session.frame(120, 80, view, window)
    core_scene, _ = pipeline.extract(scene)
    expected = Renderer(core_scene).render().rgba
    # Blender's matrices are float32: the view's camera agrees to about 1e-7, the image to 1e-5
    assert ((session.rgba[..., 3] == 1) == (expected[..., 3] == 1)).mean() > 0.999
    both = (session.rgba[..., 3] == 1) & (expected[..., 3] == 1)
    assert np.abs(session.rgba[both] - expected[both]).max() < 1e-4
    assert not session.frame(120, 80, view, window)  # nothing changed: no render


def test_viewport_rereads_only_the_objects_that_changed(addon):
    scene = _scene(64, 48)
    session = addon.ViewportSession()
    handler = lambda _scene, depsgraph: session.sync(depsgraph)  # what view_update receives
    session.sync(bpy.context.evaluated_depsgraph_get())
    assert session.cache.reads == 2  # the sphere and the ground
    bpy.app.handlers.depsgraph_update_post.append(handler)
    try:
        def step(change):
            syncs, reads = session.syncs, session.cache.reads
            change()
            bpy.context.view_layer.update()
            assert session.syncs > syncs, "no depsgraph update"
            return session.cache.reads - reads

        view, window = _camera_view(scene, 64, 48)
        session.frame(64, 48, view, window)
        before = session.rgba.copy()
        renderer = session.renderer
        assert step(lambda: setattr(scene.camera, "location", (0.5, -0.4, 7.0))) == 0
        assert step(lambda: setattr(bpy.data.objects["Lamp"], "location", (-2.0, 1.0, 4.0))) == 0
        red = bpy.data.materials["Red"]

        def recolour():
            red["phong"]["diffuse"] = (0.1, 0.8, 0.1)  # as a .blend without the add-on stores it
            red.update_tag()  # what an edit in the UI does

        assert step(recolour) == 0
        session.frame(64, 48, view, window)
        assert session.renderer.geometry is renderer.geometry  # the set-up is shared: no mesh changed
        assert not np.array_equal(session.rgba, before)
        assert step(lambda: setattr(bpy.data.objects["Sphere"], "location", (0.5, 0.0, 1.0))) == 1
        mesh = bpy.data.objects["Sphere"].data

        def edit():
            mesh.vertices[0].co.z += 0.3
            mesh.update()

        assert step(edit) == 1
        session.frame(64, 48, view, window)
        assert session.renderer.geometry is not renderer.geometry
        ground = bpy.data.objects["Ground"]
        assert step(lambda: ground.modifiers.new("Subdivide", "SUBSURF")) == 1  # a modifier: that object again
        assert session.base.triangle_count > 2 + 2 * 32 * 15
        assert step(lambda: bpy.data.objects.remove(bpy.data.objects["Sphere"])) == 0
        assert [m.name for m in session.base.meshes] == ["Ground"]
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(handler)


def test_viewport_without_anything_to_render_draws_nothing(addon):
    scene = _scene(32, 24)
    for name in ("Sphere", "Ground"):
        bpy.data.objects.remove(bpy.data.objects[name])
    session = addon.ViewportSession()
    session.sync(bpy.context.evaluated_depsgraph_get())
    assert session.base is None and "nothing to render" in session.error
    view, window = _camera_view(scene, 32, 24)
    assert session.frame(32, 24, view, window) and session.rgba is None


def test_blender_panels_are_shown_for_the_engine(addon):
    names = {"EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface", "DATA_PT_light",
             "DATA_PT_context_light", "WORLD_PT_context_world", "EEVEE_WORLD_PT_surface", "RENDER_PT_format"}
    panels = {p.__name__: p for p in bpy.types.Panel.__subclasses__() if p.__name__ in names}
    assert set(panels) == names
    for name, panel in panels.items():
        assert addon.ENGINE_ID in panel.COMPAT_ENGINES, name
    assert "PHONG_COURSE" in {getattr(e, "bl_idname", "") for e in bpy.types.RenderEngine.__subclasses__()}


def test_viewport_draws_its_image_with_the_gpu_module(tmp_path):
    """gpu.init() and an offscreen framebuffer in a child process: the drawn pixels are the
    core's image (8-bit framebuffer: within 1/255 of its sRGB-free linear values, clamped)."""
    out = tmp_path / "draw.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "addon")])}
    proc = subprocess.run([sys.executable, str(ROOT / "tests" / "support" / "engine_child.py"), "draw", str(out)],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    got = json.loads(out.read_text())
    assert got["max_abs"] <= 1.0 / 255 + 1e-6, got
    assert got["covered"] > 500 and got["frames"] == 3 and math.isfinite(got["draw_ms"])


def test_viewport_refines_progressively_while_the_view_moves(addon):
    """A change while the full frame would miss the frame budget is drawn at 1/f of the size
    first; the full frame follows once the view has been still for REFINE_AFTER seconds, and is
    the image a non-interactive frame renders."""
    from phong_compare import viewport  # noqa: PLC0415

    scene = _scene(120, 80)
    view, window = _camera_view(scene, 120, 80)
    still = addon.ViewportSession()
    still.sync(bpy.context.evaluated_depsgraph_get())
    assert still.frame(120, 80, view, window)
    session = addon.ViewportSession()
    session.sync(bpy.context.evaluated_depsgraph_get())
    session.full_seconds = 1.0  # as if the full frame took a second: f = 6 fits 1/20 s (1/36 s)
    assert session.frame(120, 80, view, window, interactive=True, now=100.0)
    assert session.factor == 6 and session.rgba.shape[:2] == (14, 20) and session.refine_pending
    coarse_cover = (session.rgba[..., 3] == 1).mean()
    assert abs(coarse_cover - (still.rgba[..., 3] == 1).mean()) < 0.08  # the same view, coarser
    assert not session.frame(120, 80, view, window, interactive=True, now=100.0 + viewport.REFINE_AFTER / 2)
    assert session.frame(120, 80, view, window, interactive=True, now=100.0 + 2 * viewport.REFINE_AFTER)
    assert session.factor == 1 and not session.refine_pending
    assert np.array_equal(session.rgba, still.rgba)
    assert not session.frame(120, 80, view, window, interactive=True, now=200.0)  # nothing owed
    assert "fps" in session.status() and "full resolution" in session.status()
