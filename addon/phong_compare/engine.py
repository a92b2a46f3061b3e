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
                               draw_texture_2d between bind/unbind_display_space_shader; no bgl)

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
    if jit_mod.available():
        return "numba", ""
    return "numpy", jit_mod.status()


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
        renderer = render_mod.Renderer(core_scene)
        self.update_stats("", f"Phong (course): rendering {core_scene.render.width} x {core_scene.render.height}")
        try:
            result = renderer.render(render_mod.RenderSettings(progress=self.update_progress, cancel=self.test_break,
                                                               backend=core_backend(scene)[0]))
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
        self.session.frame(region.width, region.height, rv3d.view_matrix, rv3d.window_matrix)
        t = time.perf_counter()
        import gpu  # noqa: PLC0415 - the viewport only

        gpu.state.blend_set("ALPHA_PREMULT")
        self.bind_display_space_shader(scene)
        self.session.draw(scene.render.film_transparent)
        self.unbind_display_space_shader()
        gpu.state.blend_set("NONE")
        self.session.drawn(time.perf_counter() - t)
        if self.session.error:
            self.update_stats("", f"Phong (course): {self.session.error}")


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

    def frame(self, width: int, height: int, view_matrix, window_matrix) -> bool:
        """Render the view if it, the region size or the scene changed since the last image."""
        t0 = time.perf_counter()
        width, height = max(1, int(width)), max(1, int(height))
        view = np.array(view_matrix, dtype=np.float64)
        window = np.array(window_matrix, dtype=np.float64)
        key = (self.version, width, height, view.tobytes(), window.tobytes())
        if key == self.key:
            self._frame = None
            return False
        self.key = key
        if self.base is None:  # nothing to render (the error is in the status bar): draw nothing
            self.rgba = None
            self._frame = (self._update + time.perf_counter() - t0, 0.0)
            self._update = 0.0
            return True
        camera = viewport.camera_from_view(view, window, width, height)
        scene = replace(self.base, camera=camera,
                        render=pc.Render(resolution_x=width, resolution_y=height, resolution_percentage=100))
        self.renderer = render_mod.Renderer(scene) if self.renderer is None else self.renderer.with_scene(scene)
        t1 = time.perf_counter()
        self.rgba = self.renderer.render(render_mod.RenderSettings(threads=self.threads, bands_per_thread=1,
                                                                   backend=self.backend)).rgba
        t2 = time.perf_counter()
        self._frame = (self._update + (t1 - t0), t2 - t1)
        self._update = 0.0
        return True

    def draw(self, transparent: bool) -> None:
        """Draw the last image over the region (gpu module: texture, then the template's quad)."""
        import gpu  # noqa: PLC0415
        from gpu_extras.presets import draw_texture_2d  # noqa: PLC0415

        if self.rgba is None:
            return
        h, w = self.rgba.shape[:2]
        if self.texture is None or self.texture_key != (self.key, transparent):
            pixels = viewport.display_pixels(self.rgba, transparent)
            buffer = gpu.types.Buffer("FLOAT", pixels.size, pixels.reshape(-1))
            # float32 as the core's image: no conversion on upload (1 ms less than RGBA16F at 640 x 360)
            self.texture = gpu.types.GPUTexture((w, h), format="RGBA32F", data=buffer)
            self.texture_key = (self.key, transparent)
        draw_texture_2d(self.texture, (0, 0), w, h)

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


def view_depth(core_scene, renderer, face: np.ndarray | None) -> np.ndarray | None:
    """(H, W) view depth (distance along the camera's axis) of the surface each pixel centre
    shows: the pixel's camera ray intersected with the plane of its face; BACKGROUND_DEPTH where
    no surface is seen. ``face``: the render's visible face per pixel (None: no depth)."""
    if face is None:
        return None
    h, w = face.shape
    depth = np.full((h, w), BACKGROUND_DEPTH, dtype=np.float32)
    seen = np.flatnonzero(face.reshape(-1) >= 0)
    if seen.size == 0:
        return depth
    cam = camera_mod.CameraModel.from_scene(core_scene.camera, core_scene.render, w, h)
    f = face.reshape(-1).take(seen)
    py, px = np.divmod(seen, w)
    o_rel, d_rel = cam.rays_from_raster(px + 0.5, py + 0.5, np.float64)
    g = renderer.geometry
    n = g.face_normal.take(f, axis=0).T  # (3, N)
    v0 = (g.positions.take(g.triangles[:, 0].take(f), axis=0) - cam.eye).T
    origin = np.zeros_like(v0) if o_rel is None else o_rel
    denom = (n * d_rel).sum(0)
    t = np.divide((n * (v0 - origin)).sum(0), denom, out=np.zeros_like(denom), where=denom != 0)
    hit = origin + d_rel * t
    depth.reshape(-1)[seen] = hit.T @ cam.forward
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
