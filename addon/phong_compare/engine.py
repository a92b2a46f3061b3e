"""The render engine "Phong (course)": F12 and the viewport's Rendered mode, both by phong_core.

Blender's RenderEngine template (bpy.types.RenderEngine, "Simple Render Engine"), filled in:

    render(depsgraph)          F12: pipeline.extract with the render's depsgraph, the core renders
                               band by band (update_progress after each band; test_break before
                               each: Esc cancels), the Render Result gets the Combined pass and
                               the Depth pass (view depth of the surface each pixel shows)
    view_update(context, dg)   the viewport's scene is brought up to date: ``ViewportSession.sync``
                               re-reads only the objects whose geometry changed (a MeshCache); a
                               moved object is read again, a moved camera or light, a material
                               or a setting read no mesh
    view_draw(context, dg)     the 3D View's own view (viewport.camera_from_view) at the region's
                               size: rendered again only when the view, the size or the scene
                               changed, reusing the renderer's set-up (Renderer.with_scene), then
                               drawn with the gpu module (a float texture, the template's
                               draw_texture_2d between bind/unbind_display_space_shader; no bgl);
                               while the view moves, coarse frames first (progressive refinement,
                               viewport.coarse_factor) and the full frame once it is still; the
                               frame rate in the status bar (ViewportSession.status)

No Python thread is started here: the core renders inside each call (its numpy stages run on
the CPU's cores, as in the CLI) and the call returns with the image. Blender's own panels for
materials (slots, surface), lights and the world are shown for this engine (``PANELS``).

``ENGINE_ID`` is the engine's identifier (``scene.render.engine``).
"""

from __future__ import annotations

import time
import weakref
from dataclasses import replace

import bpy
import numpy as np

from . import extract as extract_mod
from . import pipeline, viewport
from .core import module as core_module
from .core import pc

render_mod = core_module("render")
camera_mod = core_module("camera")
jit_mod = core_module("jit")

ENGINE_ID = "PHONG_COURSE"
BACKGROUND_DEPTH = 1.0e10  # the Depth pass where no surface is seen (Cycles' value)
# Blender's panels shown for this engine, beyond those marked BLENDER_RENDER (the template's
# rule): the material slots and surface, the world's surface, the light's settings
PANELS = ("EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface", "EEVEE_WORLD_PT_surface")
EXCLUDED_PANELS = ("VIEWLAYER_PT_filter", "VIEWLAYER_PT_layer_passes")
SESSIONS: "weakref.WeakSet[ViewportSession]" = weakref.WeakSet()  # the viewports' sessions (benchmarks read their times)


def core_backend(scene) -> tuple[str, str]:
    """(backend the core renders with, why it is not the one asked for or ''), from the
    scene's Core Backend: numba for Auto and numba where numba loads, numpy otherwise; the
    reason is shown in the panel (panels.draw_model)."""
    asked = getattr(getattr(scene, "phong", None), "backend", "AUTO").lower()
    if asked == "numpy":
        return "numpy", ""
    if not jit_mod.available():
        return "numpy", jit_mod.status()
    from . import jit_warmup  # noqa: PLC0415 - registers after the engine

    if jit_warmup.STATE["running"]:  # a render now would wait for the compiler: the same image by numpy
        return "numpy", jit_warmup.progress_line().removeprefix("Phong: ") + " in the background"
    if jit_warmup.STATE["error"]:  # the loops did not compile here: numpy, and the reason
        return "numpy", jit_warmup.progress_line().removeprefix("Phong: ")
    return "numba", ""


class PHONG_RE_course(bpy.types.RenderEngine):
    """The course's Phong model rendered by phong_core, for F12 and the viewport."""

    bl_idname = ENGINE_ID
    bl_label = "Phong (course)"
    bl_use_preview = False  # material previews light with area lights, which the model has not
    bl_use_shading_nodes_custom = False  # Blender's shader nodes: the default mapping reads them
    bl_use_postprocess = True

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.session = None  # ViewportSession, for a viewport engine

    # ------------------------------------------------------------------ F12
    def render(self, depsgraph):
        scene = depsgraph.scene
        self.update_stats("", "Phong (course): extracting")
        try:
            core_scene, _ = pipeline.extract(scene, depsgraph=depsgraph)
        except extract_mod.ExtractionError as e:
            self.report({"ERROR"}, str(e))
            self.empty_result(scene)
            return
        self.update_stats("", f"Phong (course): {core_scene.triangle_count:,} triangles, setting up")
        backend = core_backend(scene)[0]
        renderer = render_mod.Renderer(core_scene, backend)
        self.update_stats("", f"Phong (course): rendering {core_scene.render.width} x {core_scene.render.height}")
        try:
            result = renderer.render(render_mod.RenderSettings(progress=self.update_progress, cancel=self.test_break,
                                                               backend=backend))
        except render_mod.RenderCancelled:
            self.empty_result(scene)
            return
        self.write_result(result.rgba, lambda: view_depth(core_scene, renderer, result.face),
                          scene.render.film_transparent)

    def empty_result(self, scene) -> None:
        """A Render Result with no pixels written, for a render that stopped (cancelled, or nothing
        to render): Blender 5.3 crashes saving a still (write_still) of a render without one."""
        r = scene.render
        w, h = max(1, r.resolution_x * r.resolution_percentage // 100), max(1, r.resolution_y * r.resolution_percentage // 100)
        self.end_result(self.begin_result(0, 0, w, h))

    def write_result(self, rgba: np.ndarray, depth, transparent: bool) -> None:
        """The Render Result's passes (rows from the bottom, as Blender stores them); ``depth()``
        gives the Depth pass, computed only when the view layer has one (Passes > Data > Z)."""
        h, w = rgba.shape[:2]
        result = self.begin_result(0, 0, w, h)
        layer = result.layers[0]
        combined = np.array(rgba[::-1], dtype=np.float32, order="C")
        if not transparent:
            combined[..., 3] = 1.0  # the background colour is the world's, as Cycles renders it
        set_pass(layer.passes["Combined"], combined.reshape(-1, 4))
        depth_pass = next((p for p in layer.passes if p.name == "Depth"), None)
        z = depth() if depth_pass is not None else None
        if z is not None:
            set_pass(depth_pass, np.array(z[::-1], dtype=np.float32, order="C").reshape(-1, 1))
        self.end_result(result)

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", "COLOR")
        if getattr(renderlayer, "use_pass_z", False):
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", "VALUE")

    # ------------------------------------------------------------------ viewport
    def view_update(self, context, depsgraph):
        if self.session is None:
            self.session = ViewportSession()
        self.session.sync(depsgraph)

    def view_draw(self, context, depsgraph):
        if self.session is None:  # Blender draws before the first update only in odd cases
            self.session = ViewportSession()
            self.session.sync(depsgraph)
        region, rv3d = context.region, context.region_data
        scene = depsgraph.scene
        self.session.frame(region.width, region.height, rv3d.view_matrix, rv3d.window_matrix, interactive=True)
        if self.session.refine_pending:
            _refine_later(self)
        t = time.perf_counter()
        import gpu  # noqa: PLC0415 - the viewport only

        gpu.state.blend_set("ALPHA_PREMULT")
        self.bind_display_space_shader(scene)
        self.session.draw(scene.render.film_transparent)
        self.unbind_display_space_shader()
        gpu.state.blend_set("NONE")
        overlay = getattr(context.space_data, "overlay", None)
        if overlay is None or overlay.show_overlays:  # the depth is only for the overlays
            self.session.draw_depth()
        self.session.drawn(time.perf_counter() - t)
        if self.session.error:
            self.update_stats("", f"Phong (course): {self.session.error}")
        else:
            self.update_stats("", self.session.status())


_REFINING = set()  # ids of the engines a refinement redraw is registered for


def _refine_later(engine) -> None:
    """Ask for a redraw of ``engine``'s view its session's refine_after seconds from now (a timer: Blender
    draws the viewport only when something asks for it), when the full frame is rendered."""
    key = id(engine)
    if key in _REFINING:
        return
    _REFINING.add(key)

    def redraw():
        _REFINING.discard(key)
        try:
            engine.tag_redraw()
        except ReferenceError:  # the viewport closed or left Rendered mode
            pass
        return None

    wait = getattr(getattr(engine, "session", None), "refine_after", viewport.REFINE_AFTER)
    bpy.app.timers.register(redraw, first_interval=wait + 0.01)


class DepthShader:
    """Draws a depth texture (R32F, window depth in [0, 1]) into the bound framebuffer's depth
    buffer over the whole region: a full-screen triangle pair whose fragments write
    gl_FragDepth from the texel under them (nearest: a coarse frame's texel covers several
    pixels, and a blend of a surface's depth with the far plane's would be neither), colour
    writes off, depth test ALWAYS (with the test off, OpenGL writes no depth) and depth writes
    on; the previous state is put back."""

    VERTEX = """
void main()
{
  gl_Position = vec4(pos, 0.0, 1.0);
}
"""
    FRAGMENT = """
void main()
{
  ivec2 size = textureSize(depth_image, 0);
  ivec2 texel = clamp(ivec2(gl_FragCoord.xy * vec2(size) / region_size), ivec2(0), size - 1);
  gl_FragDepth = texelFetch(depth_image, texel, 0).r;
  fragColor = vec4(0.0);
}
"""

    def __init__(self):
        import gpu  # noqa: PLC0415
        from gpu_extras.batch import batch_for_shader  # noqa: PLC0415

        info = gpu.types.GPUShaderCreateInfo()
        info.vertex_in(0, "VEC2", "pos")
        info.push_constant("VEC2", "region_size")
        info.sampler(0, "FLOAT_2D", "depth_image")
        info.fragment_out(0, "VEC4", "fragColor")
        if hasattr(info, "depth_write"):  # Blender 4.2+: say the shader writes any depth
            info.depth_write("ANY")
        info.vertex_source(self.VERTEX)
        info.fragment_source(self.FRAGMENT)
        self.shader = gpu.shader.create_from_info(info)
        self.batch = batch_for_shader(self.shader, "TRIS", {"pos": ((-1, -1), (1, -1), (1, 1), (-1, -1), (1, 1), (-1, 1))})

    def draw(self, texture, region_size=None) -> None:
        import gpu  # noqa: PLC0415

        if region_size is None:
            viewport_box = gpu.state.viewport_get()
            region_size = (viewport_box[2], viewport_box[3])
        depth_test, depth_mask = gpu.state.depth_test_get(), gpu.state.depth_mask_get()
        gpu.state.color_mask_set(False, False, False, False)
        gpu.state.depth_test_set("ALWAYS")
        gpu.state.depth_mask_set(True)
        try:
            self.shader.bind()
            self.shader.uniform_float("region_size", tuple(float(v) for v in region_size))
            self.shader.uniform_sampler("depth_image", texture)
            self.batch.draw(self.shader)
        finally:
            gpu.state.color_mask_set(True, True, True, True)
            gpu.state.depth_mask_set(depth_mask)
            gpu.state.depth_test_set(depth_test)


_DEPTH_SHADER = []


def depth_shader() -> DepthShader:
    """The one DepthShader (compiled on first use, in the GPU context that draws)."""
    if not _DEPTH_SHADER:
        _DEPTH_SHADER.append(DepthShader())
    return _DEPTH_SHADER[0]


def set_pass(render_pass, pixels: np.ndarray) -> None:
    """A Render Result pass from (W * H, channels) float32 rows, through the buffer protocol
    (``foreach_set``: 0.05 s for 1920 x 1080 RGBA, where assigning ``rect`` converts every pixel
    as a Python sequence: 16 s). Blender 4+ takes the flat floats, 3.x the rows."""
    try:
        render_pass.rect.foreach_set(pixels.reshape(-1))
    except (TypeError, ValueError):
        render_pass.rect.foreach_set(pixels)


class ViewportSession:
    """What the viewport keeps between frames: the extracted scene (meshes cached per object
    instance), the renderer (its set-up shared from frame to frame), the last image and its
    texture, and the frame times (viewport.FrameTimes; the benchmark reads them).

    ``sync(depsgraph)`` after depsgraph changes; ``frame(w, h, view, window)`` renders when
    something changed (returns whether it did); ``draw(transparent)`` draws the last image into
    the bound framebuffer (pixel space of the region); ``drawn(seconds)`` closes the frame's
    times."""

    def __init__(self, threads: int = 1):
        """``threads``: the core's (RenderSettings.threads), each rendering one band of the frame
        (every band costs its own set-up: 640 x 360 in 8 bands took 78 ms of CPU, in 2 bands 47,
        in one 39, here). One by default: on this shared 2-core machine two threads gave no
        shorter frames (scripts/engine_bench.py --threads 1,2 measures both)."""
        SESSIONS.add(self)
        self.cache = extract_mod.MeshCache()
        self.threads = threads
        self.backend = "numpy"  # the core's backend (core_backend), read at each sync
        self.base = None  # the core scene of the last sync (its camera is replaced per frame)
        self.error: str | None = None
        self.renderer = None
        self.version = 0  # bumped by every sync
        self.key = None  # what the last image shows
        self.changed_at = 0.0  # when the key last changed (perf_counter)
        self.factor = 1  # the last image's resolution divisor (progressive refinement)
        self.refine_pending = False  # a coarse image is shown: the full frame is owed
        self.change_intervals: list[float] = []  # seconds between the last view changes
        self.refine_after = viewport.REFINE_AFTER  # the stillness the full frame waits for (refine_wait)
        self.full_seconds = None  # the full frame's render time (measured, or estimated)
        self.size = None  # the region's (width, height) of the last frame
        self.scene = None  # the core scene of the last image (its camera, for the depth)
        self.face = None  # the last image's visible face per pixel
        self.matrices = None  # (view, window) of the last image, for its depth in the viewport's terms
        self.depth_texture = None  # the last image's window depth (draw_depth), and what it shows
        self.depth_key = None
        self.depth_seconds = 0.0  # the last depth's computation and upload
        self.rate = viewport.FrameRate()
        self.rgba: np.ndarray | None = None
        self.texture = None
        self.texture_key = None
        self.times = viewport.FrameTimes()
        self.syncs = 0
        self._update = 0.0  # sync seconds not yet counted in a frame
        self._frame = None  # (update, render) of the frame being drawn

    def sync(self, depsgraph) -> None:
        t = time.perf_counter()
        self.cache.forget(geometry_changed(depsgraph.updates))
        self.backend = core_backend(depsgraph.scene)[0]
        try:
            self.base, _ = pipeline.extract(depsgraph.scene, depsgraph=depsgraph, mesh_cache=self.cache, viewport=True)
            self.error = None
        except extract_mod.ExtractionError as e:
            self.base, self.error = None, str(e)
        self.version += 1
        self.syncs += 1
        self._update += time.perf_counter() - t

    def frame(self, width: int, height: int, view_matrix, window_matrix, interactive: bool = False,
              now: float | None = None) -> bool:
        """Render the view if it, the region size or the scene changed since the last image.

        ``interactive`` (the 3D View): progressive refinement (viewport.coarse_factor): a change
        is first rendered at 1/f of the size when the full frame would not fit the frame budget,
        and ``refine_pending`` says the full frame is still owed; it is rendered by the first
        call ``refine_after`` seconds after the last change (viewport.refine_wait; the engine's timer asks
        for that redraw). ``now``: the clock (perf_counter seconds), for tests."""
        t0 = time.perf_counter() if now is None else now
        width, height = max(1, int(width)), max(1, int(height))
        view = np.array(view_matrix, dtype=np.float64)
        window = np.array(window_matrix, dtype=np.float64)
        key = (self.version, width, height, view.tobytes(), window.tobytes())
        if key == self.key:
            if not self.refine_pending or t0 - self.changed_at < self.refine_after:
                self._frame = None
                return False
            factor = 1
        else:
            if self.key is not None:
                self.change_intervals = [*self.change_intervals[-4:], t0 - self.changed_at]
                self.refine_after = viewport.refine_wait(self.change_intervals)
            self.key, self.changed_at = key, t0
            factor = viewport.coarse_factor(self.full_seconds) if interactive else 1
        self.factor = factor
        self.refine_pending = factor > 1
        self.size = (width, height)
        if self.base is None:  # nothing to render (the error is in the status bar): draw nothing
            self.rgba = None
            self.refine_pending = False
            self._frame = (self._update + time.perf_counter() - t0 if now is None else self._update, 0.0)
            self._update = 0.0
            return True
        t0 = time.perf_counter()
        w, h = -(-width // factor), -(-height // factor)
        camera = viewport.camera_from_view(view, window, w, h)
        scene = replace(self.base, camera=camera,
                        render=pc.Render(resolution_x=w, resolution_y=h, resolution_percentage=100))
        self.renderer = render_mod.Renderer(scene, self.backend) if self.renderer is None else self.renderer.with_scene(scene)
        self.scene = scene
        self.matrices = (view, window)
        t1 = time.perf_counter()
        result = self.renderer.render(render_mod.RenderSettings(threads=self.threads, bands_per_thread=1,
                                                                backend=self.backend))
        self.rgba, self.face = result.rgba, result.face
        t2 = time.perf_counter()
        # the full frame's render time, measured or (coarse) estimated from the per-pixel cost
        estimate = (t2 - t1) * factor * factor
        self.full_seconds = estimate if self.full_seconds is None or factor == 1 else (
            0.5 * self.full_seconds + 0.5 * estimate)
        self._frame = (self._update + (t1 - t0), t2 - t1)
        self._update = 0.0
        self.rate.add(t2)
        return True

    def draw(self, transparent: bool) -> None:
        """Draw the last image over the region (gpu module: texture, then the template's quad),
        a coarse one scaled up to the region's size."""
        import gpu  # noqa: PLC0415
        from gpu_extras.presets import draw_texture_2d  # noqa: PLC0415

        if self.rgba is None:
            return
        h, w = self.rgba.shape[:2]
        if self.texture is None or self.texture_key != (self.key, self.factor, transparent):
            pixels = viewport.display_pixels(self.rgba, transparent)
            buffer = gpu.types.Buffer("FLOAT", pixels.size, pixels.reshape(-1))
            # float32 as the core's image: no conversion on upload (1 ms less than RGBA16F at 640 x 360)
            self.texture = gpu.types.GPUTexture((w, h), format="RGBA32F", data=buffer)
            self.texture_key = (self.key, self.factor, transparent)
        width, height = self.size or (w, h)
        draw_texture_2d(self.texture, (0, 0), width, height)

    def window_depth(self, exact: bool = False) -> np.ndarray | None:
        """(H, W) float32 depth of the last image as the viewport's depth buffer holds it, bottom
        row first; 1 (the far plane) where no surface is seen; None without an image. From each
        pixel's face plane (viewport.face_depth), or with ``exact`` from the surface point each
        pixel centre sees (surface_points, viewport.window_depth: the reference, slower)."""
        if self.rgba is None or self.face is None or self.matrices is None:
            return None
        if exact:
            seen, points, _cam = surface_points(self.scene, self.renderer, self.face)
            out = np.ones(self.face.shape, dtype=np.float32)
            out.reshape(-1)[seen] = viewport.window_depth(points, *self.matrices)
        else:
            g = self.renderer.geometry
            normals = g.face_normal
            offsets = (normals * g.positions[g.triangles[:, 0]]).sum(1)
            out = viewport.face_depth(self.face, normals, offsets, *self.matrices)
        return np.ascontiguousarray(out[::-1])

    def draw_depth(self) -> bool:
        """Write the last image's depth into the bound framebuffer's depth buffer (colour
        untouched), so that what Blender draws after the engine (the overlays: grid, axes,
        outlines) is hidden behind the core's surfaces. Returns whether it drew."""
        import gpu  # noqa: PLC0415

        key = (self.key, self.factor)
        if self.depth_key != key:
            t = time.perf_counter()
            depth = self.window_depth()
            if depth is None:
                self.depth_texture, self.depth_key = None, key
                return False
            h, w = depth.shape
            buffer = gpu.types.Buffer("FLOAT", depth.size, depth.reshape(-1))
            self.depth_texture = gpu.types.GPUTexture((w, h), format="R32F", data=buffer)
            self.depth_key = key
            self.depth_seconds = time.perf_counter() - t
        if self.depth_texture is None:
            return False
        depth_shader().draw(self.depth_texture)
        return True

    def status(self) -> str:
        """The status bar's line: frame rate, the last frame's time, its resolution."""
        fps = self.rate.fps()
        frames = self.times.frames
        ms = 1000.0 * sum(frames[-1]) if frames else 0.0
        size = f"{self.size[0]} x {self.size[1]}" if self.size else ""
        part = f"1/{self.factor} resolution, refining" if self.factor > 1 else "full resolution"
        rate = f"{fps:.1f} fps, " if fps is not None else ""
        return f"Phong (course): {rate}{ms:.0f} ms per frame, {size}, {part}"

    def drawn(self, seconds: float) -> None:
        if self._frame is not None:
            self.times.add(self._frame[0], self._frame[1], seconds)
            self._frame = None


# IDs whose edits tag the objects using them as "geometry updated" although no vertex moved
# (Blender rebuilds its draw caches for new materials): their objects are not read again
_SHADING_IDS = ("Material", "NodeTree", "Light", "World", "Image", "Texture")


def geometry_changed(updates) -> set[str]:
    """Names of the objects whose evaluated geometry may have changed, from ``depsgraph.updates``:
    an object whose data (mesh, curve, ...) was updated in geometry; an object updated in
    geometry in a batch without material, node tree, light or world edits (a modifier, a
    geometry node input). A material edit alone tags its objects' geometry too, and is left out:
    the Phong values come from the material, the mesh stays."""
    updates = list(updates)
    shading = any(any(isinstance(u.id, getattr(bpy.types, t)) for t in _SHADING_IDS) for u in updates)
    data = {u.id.original.name for u in updates
            if u.is_updated_geometry and not isinstance(u.id, (bpy.types.Object, bpy.types.Scene))
            and not any(isinstance(u.id, getattr(bpy.types, t)) for t in _SHADING_IDS)}
    out = set()
    for u in updates:
        if isinstance(u.id, bpy.types.Object) and u.is_updated_geometry:
            ob = u.id.original
            if not shading or (ob.data is not None and ob.data.name in data):
                out.add(ob.name)
    return out


def surface_points(core_scene, renderer, face: np.ndarray):
    """(flat indices of the pixels that see a surface, (3, N) world points of those surfaces,
    the CameraModel): each seen pixel centre's camera ray intersected with the plane of its face
    (``face``: the render's visible face per pixel)."""
    h, w = face.shape
    seen = np.flatnonzero(face.reshape(-1) >= 0)
    cam = camera_mod.CameraModel.from_scene(core_scene.camera, core_scene.render, w, h)
    if seen.size == 0:
        return seen, np.zeros((3, 0)), cam
    f = face.reshape(-1).take(seen)
    py, px = np.divmod(seen, w)
    o_rel, d_rel = cam.rays_from_raster(px + 0.5, py + 0.5, np.float64)
    g = renderer.geometry
    n = g.face_normal.take(f, axis=0).T  # (3, N)
    v0 = (g.positions.take(g.triangles[:, 0].take(f), axis=0) - cam.eye).T
    origin = np.zeros_like(v0) if o_rel is None else o_rel
    denom = (n * d_rel).sum(0)
    t = np.divide((n * (v0 - origin)).sum(0), denom, out=np.zeros_like(denom), where=denom != 0)
    hit = origin + d_rel * t  # relative to the eye
    return seen, hit + np.asarray(cam.eye, dtype=np.float64).reshape(3, 1), cam


def view_depth(core_scene, renderer, face: np.ndarray | None) -> np.ndarray | None:
    """(H, W) view depth (distance along the camera's axis) of the surface each pixel centre
    shows (surface_points); BACKGROUND_DEPTH where no surface is seen. ``face``: the render's
    visible face per pixel (None: no depth)."""
    if face is None:
        return None
    depth = np.full(face.shape, BACKGROUND_DEPTH, dtype=np.float32)
    seen, points, cam = surface_points(core_scene, renderer, face)
    if seen.size:
        eye = np.asarray(cam.eye, dtype=np.float64).reshape(3, 1)
        depth.reshape(-1)[seen] = (points - eye).T @ cam.forward
    return depth


def _panels():
    """Blender's panels for this engine: the template's (COMPAT_ENGINES has BLENDER_RENDER,
    less EXCLUDED_PANELS) and PANELS, those this Blender has."""
    out = []
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if engines is None:
            continue
        if (("BLENDER_RENDER" in engines and panel.__name__ not in EXCLUDED_PANELS)
                or panel.__name__ in PANELS):
            out.append(panel)
    return out


classes = (PHONG_RE_course,)


def register():
    bpy.utils.register_class(PHONG_RE_course)
    for panel in _panels():
        panel.COMPAT_ENGINES.add(ENGINE_ID)


def unregister():
    for panel in _panels():
        panel.COMPAT_ENGINES.discard(ENGINE_ID)
    bpy.utils.unregister_class(PHONG_RE_course)
