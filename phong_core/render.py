"""The renderer: the pipeline's stages glued together, one band of rows at a time.

    transform -> clip      visibility.py (camera.py, clip.py)
    rasterize -> depth     raster.py
    interpolate            barycentrics.py
    light                  shading.py (lighting.py)
    fog                    fog.py
    encode                 here: float32 RGBA, alpha = coverage (imageio.py writes files)

Deferred: visibility is resolved first (one winning face per sample: ``visibility.visible_set``
then ``raster.rasterize``), then every visible sample is shaded once. Barycentrics of a
sample in its face come from intersecting the sample's camera ray with the face
(barycentrics.py, in camera-relative coordinates), which is what Cycles does and is exact
whether or not the face was clipped; the 'screen' interpolation instead uses the affine
barycentrics of the (clipped) raster triangle, the course's scanline interpolation.

Supersampling with ``spp = n*n`` renders an (n W) x (n H) grid of sample centres (a regular
stratified pattern) and averages each n x n block (box filter). Large sample grids are
processed in bands of rows so memory stays bounded: each band rasterizes its rows, gathers
its distinct faces into small tables in the working dtype (``shading.FaceData``) and shades
its samples in cache-sized chunks; bands run on all cores, and the set-up (``Renderer``) and
a render's start overlap two stages on a second thread. How the work is split never changes
a bit of the image (tests/core/test_render.py).
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from . import barycentrics as bary_mod
from . import fogcull as fogcull_mod
from . import geometry as geometry_mod
from . import jit as jit_mod
from . import raster as raster_mod
from . import shadows as shadows_mod
from .camera import CameraModel
from .fog import apply_fog
from .lighting import prepare_light
from .plan import make_plan
from .scene import PRECISIONS, SHADING_MODES, Material, Scene, Shading
from .shading import SHADING_MODES as MODE_FUNCS
from .shading import BandFaces, FaceData, MaterialTable, Samples, ShadingSetup, take, visible_faces
from .visibility import HiddenFaces, VisibleSet, visible_set

BAND_SAMPLES = 1 << 22  # samples per band (bounds the depth buffer and shading arrays)
BANDS_PER_THREAD = 4  # bands of 1/8 of a 2-thread image: a quarter of its per-band memory at a time, few per-band costs
SHADE_CHUNK = 1 << 14  # samples shaded per vectorized step: the temporaries stay in the L2 cache
_F32_MAX = float(np.finfo(np.float32).max)


@dataclass(frozen=True)
class RenderSettings:
    """Per-render overrides of the scene's own settings (None = keep the scene's)."""

    shading: str | None = None
    specular: str | None = None
    viewer: str | None = None
    interpolation: str | None = None
    flat: str | None = None
    spp: int = 1
    precision: str = "auto"  # 'auto': the shading plan's choice (plan.choose_precision)
    plan: str = "minimal"  # 'minimal': model only what the scene needs (plan.py); 'full': every term
    fog_cull: bool = True  # the minimal plan's fog culling (plan.fog_cull); False: shade every mesh (its reference)
    resolution: tuple[int, int] | None = None
    threads: int = 0  # 0 = one per CPU (at most 8)
    bands_per_thread: int = 0  # 0 = BANDS_PER_THREAD; 1: one band per thread (each band costs its set-up: small images)
    progress: object = None  # callable(done_fraction) or None
    cancel: object = None  # callable() -> bool, asked before each band: True stops the render (RenderCancelled)
    backend: str = "numpy"  # 'numpy' (the reference), 'numba' (compiled loops, phong_core/jit) or 'auto'
    shadows: bool = False  # hard shadows (shadows.py): off, the course's model has none

    def validate(self) -> None:
        if not (isinstance(self.bands_per_thread, int) and self.bands_per_thread >= 0):
            raise ValueError(f"bands_per_thread {self.bands_per_thread!r} must be an integer >= 0")
        if self.shading is not None and self.shading not in SHADING_MODES:
            raise ValueError(f"shading {self.shading!r} is not one of {list(SHADING_MODES)}")
        n = math.isqrt(self.spp) if isinstance(self.spp, int) and self.spp > 0 else 0
        if n * n != self.spp or self.spp > 256:
            raise ValueError(f"spp {self.spp!r} must be a perfect square from 1 to 256 (1, 4, 9, 16, ...)")
        if self.precision not in PRECISIONS + ("auto",):
            raise ValueError(f"precision {self.precision!r} is not one of {list(PRECISIONS) + ['auto']}")
        if self.plan not in ("minimal", "full"):
            raise ValueError(f"plan {self.plan!r} is not 'minimal' or 'full'")
        if not isinstance(self.shadows, bool):
            raise ValueError(f"shadows {self.shadows!r} must be True or False")
        if self.backend not in jit_mod.BACKENDS:
            raise ValueError(f"backend {self.backend!r} is not one of {list(jit_mod.BACKENDS)}")
        if self.resolution is not None:
            w, h = self.resolution
            if not (1 <= w <= 65536 and 1 <= h <= 65536):
                raise ValueError(f"resolution {w}x{h} must be between 1x1 and 65536x65536")


class RenderCancelled(Exception):
    """``RenderSettings.cancel`` answered True: the render stopped before its remaining bands."""


@dataclass
class RenderResult:
    rgba: np.ndarray  # (H, W, 4) float32, linear working space, alpha = coverage
    seconds: float
    stats: dict = field(default_factory=dict)
    plan: object = None  # the plan.ShadingPlan used
    face: np.ndarray | None = None  # (H, W) int64 visible face (flattened geometry) per pixel; -1 empty;
    # -2 (fogcull.FOGGED) fog-culled, face not known; None if spp > 1
    face_surfaces: np.ndarray | None = None  # (F, 2) int64 mesh index and polygon index of each face

    @property
    def surface(self) -> np.ndarray | None:
        """(H, W, 2) int64 (mesh index, polygon index) each pixel shows; -1 where empty, -2 where
        fog-culled (not known); None if spp > 1. Built on first use (the batch's visibility mask),
        not on every render."""
        if self.face is None or self.face_surfaces is None:
            return None
        cached = self.__dict__.get("_surface")
        if cached is None:
            fs = self.face_surfaces
            cached = np.where((self.face >= 0)[..., None], fs[np.maximum(self.face, 0)], np.minimum(self.face, -1)[..., None])
            self.__dict__["_surface"] = cached
        return cached

    @property
    def alpha(self) -> np.ndarray:
        return self.rgba[..., 3]


def worker_threads(n: int) -> int:
    """``n`` where positive, else one per core this process may use, at most 8."""
    if n > 0:
        return n
    return max(1, min(8, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1))


class Renderer:
    """Renders one scene; keeps the flattened geometry (and what is cached on it) between renders.

    ``hidden_faces`` finds the far side of closed meshes, which the visibility stage skips;
    None rasterizes every face (the reference the tests compare it with)."""

    def __init__(self, scene: Scene, backend: str = "numpy"):
        """Flatten the scene and, side by side on a second thread, find its closed meshes and
        the default plan: what every render needs whatever the eye. ``backend`` (as
        ``RenderSettings.backend``) finds the closed meshes: the compiled pass where it resolves
        to numba (the same answers, jit/topology.py), numpy's sort otherwise; each render still
        chooses its own backend."""
        t0 = time.perf_counter()
        self.scene = scene
        self.hidden_faces: HiddenFaces | None = HiddenFaces(scene, backend=jit_mod.resolve(backend))
        with _SideThread() as side:
            topology = side.submit(self._prepare_topology)
            self.geometry = geometry_mod.build(scene)
            topology.result()
        self.hidden_faces.geometry = self.geometry
        self.setup_seconds = time.perf_counter() - t0  # what a first render adds to its own seconds

    def with_scene(self, scene: Scene) -> "Renderer":
        """A renderer of ``scene`` sharing this one's set-up (the flattened geometry, the closed
        meshes, the Gouraud corners, the band tables) when ``scene`` has the same geometry: the
        same meshes in the same order, each with the same position, triangle and normal arrays
        (the same objects, as ``dataclasses.replace`` keeps them) and equal material indices.
        Between two frames of a viewport where only the camera, a light, a material or a setting
        changed, that is all of the set-up; otherwise this is ``Renderer(scene)``."""
        old = self.scene.meshes
        same = len(scene.meshes) == len(old) and all(
            a.positions is b.positions and a.triangles is b.triangles and a.corner_normals is b.corner_normals
            and (a.polygon_index is b.polygon_index) and np.array_equal(a.material_index, b.material_index)
            for a, b in zip(scene.meshes, old))
        if not same:
            return Renderer(scene, self.hidden_faces.backend if self.hidden_faces is not None else "numpy")
        other = object.__new__(Renderer)
        other.__dict__.update({k: v for k, v in self.__dict__.items()
                               if k not in ("_plan_cache", "_visible_cache", "_texture_set")})
        other.scene = scene
        other.setup_seconds = 0.0
        return other

    def _prepare_topology(self) -> None:
        self.hidden_faces.closed_meshes()
        self._plan(self.scene, RenderSettings())

    # ------------------------------------------------------------------ set-up
    def effective(self, settings: RenderSettings) -> tuple[Scene, Shading]:
        scene = self.scene
        if settings.resolution is not None:
            w, h = settings.resolution
            scene = replace(scene, render=replace(scene.render, resolution_x=w, resolution_y=h,
                                                  resolution_percentage=100))
        changes = {k: getattr(settings, k) for k in ("specular", "viewer", "interpolation", "flat")
                   if getattr(settings, k) is not None}
        if settings.shading is not None:
            changes["mode"] = settings.shading
        return scene, replace(scene.shading, **changes)

    def render(self, settings: RenderSettings | None = None, **overrides) -> RenderResult:
        settings = replace(settings or RenderSettings(), **overrides)
        settings.validate()
        t0 = time.perf_counter()
        backend = jit_mod.resolve(settings.backend)
        stats: dict = {}
        compiled_rays = False
        if settings.shadows and backend == "numba":  # the compiled shading loops cast no shadow rays:
            backend, compiled_rays = "numpy", True  # numpy shades, a compiled loop traverses the BVH
            stats["backend_note"] = ("shadows: shaded by the numpy backend (the numba shading kernels cast no shadow "
                                     "rays), shadow rays traversed by the compiled loop (the same answers)")
        scene, shading = self.effective(settings)
        backend_note = None
        if backend == "numba" and scene.has_textures:  # the compiled kernels sample no textures
            backend, backend_note = "numpy", "textured materials: rendered by the numpy reference"
        n = math.isqrt(settings.spp)
        W, H = scene.render.width, scene.render.height
        cam = CameraModel.from_scene(scene.camera, scene.render, W * n, H * n)
        plan = self._plan(scene, settings)
        precision = plan.precision if settings.precision == "auto" else settings.precision
        dtype = np.dtype(precision).type
        stats.update({"triangles": self.geometry.face_count, "spp": settings.spp, "precision": precision,
                      "lights": len(scene.lights), "lights_evaluated": len(plan.active_lights)})
        shadow_rays = None
        if settings.shadows:  # the BVH once per renderer (set-up, timed apart), then shadow rays per sample
            built = "_bvh" not in self.__dict__
            bvh = self.bvh()
            stats["bvh_seconds"] = bvh.seconds if built else 0.0
            stats["bvh_nodes"] = int(bvh.lo.shape[0])
            shadow_rays = shadows_mod.ShadowRays(bvh, cam.eye, dtype, compiled=compiled_rays)
        # the image first: it outlives the stages' temporaries, which then reuse one another's memory
        out = np.empty((H, W, 4), dtype=np.float32)
        face = np.empty((H, W), dtype=np.int64) if n == 1 else None  # visible face per pixel (bands fill it)
        with _SideThread(settings.threads) as side:  # the faces in the working dtype, beside the visibility stage
            shading_setup = side.submit(self._shading_setup, scene, shading, cam, dtype, plan, shadow_rays)
            visible = self._visible(scene, settings, shading, cam, plan)
            setup = shading_setup.result()
        fogged = None  # fog culling: the culled meshes leave the depth test and the shading (fogcull.py)
        if plan.fog_culled:
            visible, fogged = fogcull_mod.split(visible, self.geometry, scene, plan, cam, shading.clamp_vertex_colors,
                                                  self._fog_topology())
            if n == 1:
                fogged = fogcull_mod.with_face_ids(fogged)
            stats["fog_culled_meshes"] = len(plan.fog_culled)
            stats["fog_culled_triangles"] = 0 if fogged is None else fogged.triangles
        if visible.hidden_count is not None:
            stats["hidden_faces_skipped"] = visible.hidden_count
        stats["clipped"] = visible.clipped_count
        stats["raster_triangles"] = visible.raster.count
        nthreads = worker_threads(settings.threads)
        rows = max(1, BAND_SAMPLES // (W * n * n))
        if nthreads > 1 and H >= 16 * nthreads:
            per_thread = settings.bands_per_thread or BANDS_PER_THREAD
            rows = min(rows, -(-H // (per_thread * nthreads)))  # several bands per thread balance the load
        bands = [(r, min(H, r + rows)) for r in range(0, H, rows)]
        self._forget_other_views(cam.eye, dtype)
        done = [0, 0]  # bands finished, samples covered
        kernels = None
        if backend == "numba":  # the compiled loops: their tables once per render (phong_core/jit/backend.py)
            from .jit.backend import BandKernels  # noqa: PLC0415 - imports numba
            kernels = BandKernels(self, scene, shading, cam, visible, setup, write_face=n == 1)
        stats["backend"] = backend
        if backend_note:
            stats["backend_note"] = backend_note

        cancelled = []

        def band(b):
            if cancelled or (settings.cancel is not None and settings.cancel()):
                cancelled.append(b)
                return
            r0, r1 = b
            if kernels is not None:
                ids = kernels.rasterize(W * n, r0 * n, r1 * n)
            else:
                ids = raster_mod.rasterize(visible.raster, W * n, H * n, visible.far_key, r0 * n, r1 * n)
            if n > 1:
                rgba = np.empty(((r1 - r0) * n, W * n, 4), dtype=np.float32)
                if kernels is not None:
                    ncov = kernels.shade(ids, r0 * n, rgba)
                else:
                    ncov = self._shade_band(scene, shading, cam, visible, ids, r0 * n, setup, rgba)
                if fogged is not None:
                    ncov += fogged.fill(rgba, ids, r0 * n)
                out[r0:r1] = rgba.reshape(r1 - r0, n, W, n, 4).mean(axis=(1, 3), dtype=np.float64)
            elif kernels is not None:
                ncov = kernels.shade(ids, r0, out[r0:r1], face[r0:r1])
                if fogged is not None:
                    ncov += fogged.fill(out[r0:r1], ids, r0, face[r0:r1])
            else:  # shade straight into the output, and record each pixel's face
                ncov = self._shade_band(scene, shading, cam, visible, ids, r0, setup, out[r0:r1], face[r0:r1])
                if fogged is not None:
                    ncov += fogged.fill(out[r0:r1], ids, r0, face[r0:r1])
            done[0] += 1
            done[1] += ncov
            if settings.progress is not None:
                settings.progress(done[0] / len(bands))

        if nthreads > 1 and len(bands) > 1:
            with ThreadPoolExecutor(min(nthreads, len(bands))) as ex:
                list(ex.map(band, bands))
        else:
            for b in bands:
                band(b)
        if cancelled:
            raise RenderCancelled(f"render cancelled with {len(bands) - done[0]} of {len(bands)} bands to go")
        stats["samples_covered"] = done[1]
        stats["bands"] = len(bands)
        if shadow_rays is not None:
            stats["shadow_rays"] = shadow_rays.rays
        return RenderResult(rgba=out, seconds=time.perf_counter() - t0, stats=stats, plan=plan, face=face,
                            face_surfaces=self._face_surfaces() if face is not None else None)

    def _visible(self, scene: Scene, settings: RenderSettings, shading: Shading, cam: CameraModel, plan) -> VisibleSet:
        """The visibility stage's result (visibility.visible_set): what a view's renders share
        whatever the shading mode, so the last view's is kept and a second mode of it (the
        batch renders flat, Gouraud and Phong of one scene) skips the stage. Its key is what the
        stage reads: the camera and the image (the scene's own objects, held by the entry so
        their ids stay theirs, the resolution, spp), culling, interpolation and the plan."""
        key = (id(scene.camera), id(scene.render), settings.resolution, settings.spp, shading.backface_culling,
               shading.interpolation == "screen", settings.plan, settings.fog_cull, id(plan))
        kept = self.__dict__.get("_visible_cache")
        if kept is not None and kept[0] == key and kept[1] is self.scene:
            return kept[3]
        visible = visible_set(self.geometry, cam, shading.backface_culling, self.hidden_faces,
                              raster_xy=shading.interpolation == "screen",
                              outline=fogcull_mod.outline_mask(self.geometry, plan, cam))
        self._visible_cache = (key, self.scene, (scene.camera, scene.render, plan), visible)
        return visible

    def bvh(self) -> "shadows_mod.BVH":
        """The BVH of the scene's triangles (shadows.build), made on first use: only renders
        with shadows pay for it; ``BVH.seconds`` is its build time."""
        if "_bvh" not in self.__dict__:
            self._bvh = shadows_mod.build(self.geometry)
        return self._bvh

    def _plan(self, scene: Scene, settings: RenderSettings):
        """The shading plan of ``scene`` (this renderer's, at ``settings.resolution``), cached:
        it looks at every vertex for the bounding boxes."""
        key = (settings.plan, settings.resolution, id(self.scene), settings.fog_cull)
        plans = self.__dict__.setdefault("_plan_cache", {})
        if key not in plans:  # (the entry holds the scene, so its id stays its own)
            plans[key] = (self.scene, make_plan(scene, full=settings.plan == "full", fog_culling=settings.fog_cull))
        return plans[key][1]

    def _fog_topology(self) -> "fogcull_mod.Topology":
        """The fog-culled meshes' edges (fogcull.Topology), kept with the geometry."""
        if "_fog_topology_cache" not in self.__dict__:
            self._fog_topology_cache = fogcull_mod.Topology(self.geometry)
        return self._fog_topology_cache

    def _face_surfaces(self) -> np.ndarray:
        """(F, 2) int64: each face's mesh index and polygon index in that mesh (its
        ``polygon_index``, or the triangle index without one). Cached: topology only."""
        fs = self.__dict__.get("_face_surface_cache")
        if fs is None:
            parts = [np.asarray(m.polygon_index, dtype=np.int64) if m.polygon_index is not None
                     else np.arange(m.triangle_count, dtype=np.int64) for m in self.scene.meshes]
            poly = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
            fs = np.stack([self.geometry.mesh_of_face, poly], axis=1)
            self._face_surface_cache = fs
        return fs

    # ------------------------------------------------------------------ shading set-up
    def _materials(self, dtype, toon: bool = False) -> MaterialTable:
        mats = self.scene.materials or (Material(),)  # no materials: the default material
        col = lambda attr: np.array([getattr(m, attr) for m in mats], dtype=np.float64).T.astype(dtype)
        edges = step = None
        if toon:  # (K - 1, M) edges, +inf past each material's own K - 1 (shading.MaterialTable)
            k_max = max(m.toon_bands for m in mats)
            edges = np.array([[m.toon_edges[i] if i < m.toon_bands - 1 else np.inf for m in mats]
                              for i in range(k_max - 1)], dtype=dtype)
            step = np.array([1.0 / (m.toon_bands - 1) for m in mats], dtype=dtype)
        return MaterialTable(col("ambient"), col("diffuse"), col("specular"), col("emission"),
                             np.array([m.shininess for m in mats], dtype=dtype), edges, step)

    def _shading_setup(self, scene: Scene, shading: Shading, cam: CameraModel, dtype, plan,
                       shadow_rays=None) -> ShadingSetup:
        """Lights, materials and options of one render; the faces come per band (``_shade_band``)."""
        return ShadingSetup(
            dtype=dtype, faces=None,
            lights=tuple(prepare_light(scene.lights[p.index], cam.eye, dtype, p) for p in plan.active_lights),
            emission=plan.emission, ambient=plan.global_ambient, int_exponent=plan.integer_exponent,
            global_ambient=np.asarray(scene.ambient, dtype=dtype).reshape(3, 1),
            materials=self._materials(dtype, shading.toon), toon=shading.toon,
            specular=shading.specular, viewer=shading.viewer,
            two_sided=shading.two_sided, flat=shading.flat, clamp=shading.clamp_vertex_colors,
            separate_specular=shading.separate_specular, attenuation_cutoff=shading.attenuation_cutoff,
            facing=shading.facing, zero_shininess=shading.zero_shininess,
            perspective=cam.perspective, forward=cam.forward.reshape(3, 1).astype(dtype),
            textures=self._textures() if scene.has_textures else None,
            shadows=shadow_rays,
        )

    def _textures(self):
        """The scene's textures and corner UVs (texture.TextureSet), kept with the geometry."""
        if "_texture_set" not in self.__dict__:
            from .texture import TextureSet  # noqa: PLC0415

            self._texture_set = TextureSet(self.scene)
        return self._texture_set

    def _band_faces(self, key: tuple, faces: np.ndarray, cam: CameraModel, setup: ShadingSetup) -> FaceData:
        """The face tables of one band (``FaceData``: the faces in the working dtype, and what is
        derived from them alone, such as the ray-plane table). They depend on the geometry, the
        eye and the dtype only, so a view rendered again can reuse them; they are kept from a
        view's second render on, so a single render (the CLI's) keeps none and its peak memory
        does not grow. ``key``: (eye, dtype, the band's place); the faces must match."""
        tables = self.__dict__.setdefault("_band_table_cache", {})
        seen = tables.get(key)
        if seen is not None and np.array_equal(seen[0], faces):
            if seen[1] is None:  # a second render of this view: keep its tables from now on
                seen[1] = FaceData(self.geometry, faces, cam.eye, setup.dtype)
            return seen[1]
        tables[key] = [faces, None]  # first sighting: remember which faces, keep no table
        return FaceData(self.geometry, faces, cam.eye, setup.dtype)

    def _forget_other_views(self, eye, dtype) -> None:
        """Drop the kept band tables of another eye or dtype (before the bands start)."""
        tables = self.__dict__.get("_band_table_cache", {})
        for k in [k for k in tables if k[:2] != (tuple(eye), np.dtype(dtype).str)]:
            del tables[k]

    # ------------------------------------------------------------------ interpolate -> light -> fog -> encode
    def _shade_band(self, scene: Scene, shading: Shading, cam: CameraModel, visible: VisibleSet, ids: np.ndarray,
                    row0: int, setup: ShadingSetup, out: np.ndarray, face: np.ndarray | None = None) -> int:
        """Shade the samples of one band of rows into ``out`` ((rows, W, 4) float32) and, when
        given, each covered sample's source face into ``face`` ((rows, W)); returns the
        number of covered samples. ``ids`` are the rasterizer's triangles (positions in
        ``visible.raster``) per sample, rows [row0, row0 + rows) of the sample grid. Samples
        are addressed by their flat index in the band (one flatnonzero, 1-D gathers and
        scatters: several times cheaper than 2-D ones)."""
        rows, W = ids.shape
        flat_out = out.reshape(rows * W, 4)
        flat_out[:] = np.append(np.asarray(scene.background, dtype=np.float32), np.float32(0.0))  # one pass
        flat_ids = ids.reshape(-1)
        sample_all = np.flatnonzero(flat_ids >= 0)
        raster_id_all = visible.raster.index[flat_ids[sample_all]]
        face_all = visible.source_face[raster_id_all]
        if face is not None:
            flat_face = face.reshape(-1)
            flat_face.fill(-1)
            flat_face[sample_all] = face_all
        nsamples = sample_all.size
        mode = MODE_FUNCS[shading.mode]
        # The band's distinct faces, in the working dtype, indexed by their position among them
        # (``slot``): per-face work once per band, whatever the chunks, on tables that stay small.
        faces, slot_all = visible_faces(face_all, self.geometry.face_count)
        key = (tuple(cam.eye), np.dtype(setup.dtype).str, row0, rows, W)
        setup = replace(setup, faces=self._band_faces(key, faces, cam, setup))
        band = BandFaces(np.arange(faces.size))
        for s in range(0, nsamples, SHADE_CHUNK):
            e = min(nsamples, s + SHADE_CHUNK)
            sample, raster_id = sample_all[s:e], raster_id_all[s:e]
            face_id = slot = slot_all[s:e]  # faces by their position in setup.faces
            if shading.mode == "flat" and scene.fog.mode == "off":
                # one colour per face and no per-pixel distance: nothing to interpolate
                c = mode(setup, Samples(face=face_id, band=band, slot=slot))
                c = np.clip(c, 0.0, 1.0) if shading.clamp_vertex_colors else c  # as below
                self._write(flat_out, sample, c)
                continue
            py, px = np.divmod(sample, W)
            x, y = px + 0.5, py + (row0 + 0.5)  # raster coordinates of the sample centres
            o_rel, d_rel = cam.rays_from_raster(x, y, setup.dtype)
            if shading.interpolation == "screen":
                bary = bary_mod.screen_barycentrics(visible, raster_id, x, y, setup.dtype)
                p_rel = sum(take(setup.faces.p_rel[i], face_id) * bary[i] for i in range(3))
            elif o_rel is not None:
                bary, p_rel = bary_mod.ray_barycentrics(o_rel, d_rel, setup.faces, face_id)
            else:
                bary, p_rel = bary_mod.eye_ray_barycentrics(d_rel, setup.faces, face_id, band, slot)
            c = mode(setup, Samples(face=face_id, bary=bary, d_rel=d_rel, p_rel=p_rel, band=band, slot=slot))
            if scene.fog.mode != "off":
                c = apply_fog(scene.fog, c, _fog_distance(scene.fog, p_rel, setup.forward))
            c = np.clip(c, 0.0, 1.0) if shading.clamp_vertex_colors else c  # GL: fixed-point pixel write
            self._write(flat_out, sample, c)
        return nsamples

    @classmethod
    def _write(cls, flat_out, sample, c):
        """Scatter colours (3, N) to the samples ``sample`` of a (S, 4) output, after the check,
        with alpha 1 (covered): whole 16-byte rows, one scatter."""
        cls._checked(c)
        rgba = np.empty((c.shape[1], 4), dtype=np.float32)
        for k in range(3):
            rgba[:, k] = c[k]
        rgba[:, 3] = 1.0
        flat_out[sample] = rgba

    @staticmethod
    def _checked(c: np.ndarray) -> np.ndarray:
        """``c`` if every value fits the float32 output; a clear error otherwise."""
        peak = np.abs(c).max(initial=0.0)  # NaN propagates
        if not peak <= _F32_MAX:
            if np.isnan(peak):  # every input is finite, so this would be a bug
                raise FloatingPointError("NaN colour produced; please report the scene")
            raise ValueError("the lit colour overflows float32 (beyond 3.4e38): lights and materials too "
                             "intense for this geometry (kc = kl = kq = 0 gives an attenuation of 1e20)")
        return c


class _SideThread:
    """``submit(fn, *args)`` runs ``fn`` on one more thread while the caller goes on (inline
    when the process has one CPU); the block waits for it on exit. Each stage of the set-up and
    of a render's start is numpy work that releases the GIL, so two of them overlap."""

    def __init__(self, threads: int = 0):
        self.threads = threads  # as RenderSettings.threads: 0 = by the CPUs, 1 = none

    def __enter__(self):
        self.pool = ThreadPoolExecutor(1, thread_name_prefix="phong-side") if worker_threads(self.threads) > 1 else None
        return self

    def submit(self, fn, *args) -> Future:
        if self.pool is not None:
            return self.pool.submit(fn, *args)
        done: Future = Future()
        done.set_result(fn(*args))
        return done

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.shutdown(wait=True)
        return False


def _fog_distance(fog, p_rel, forward):
    """The fog's z (fog.py) of points ``p_rel`` (3, N): |z_eye| = |p . forward|, or |p|."""
    if fog.distance == "depth":
        f = forward
        return np.abs(p_rel[0] * f[0] + p_rel[1] * f[1] + p_rel[2] * f[2])
    return np.sqrt(p_rel[0] * p_rel[0] + p_rel[1] * p_rel[1] + p_rel[2] * p_rel[2])


def render(scene: Scene, settings: RenderSettings | None = None, **overrides) -> RenderResult:
    """Render ``scene``; keyword overrides as in ``RenderSettings`` (shading='gouraud', spp=4, ...)."""
    settings = replace(settings or RenderSettings(), **overrides)
    return Renderer(scene, settings.backend).render(settings)
