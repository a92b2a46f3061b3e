"""The pipeline: transform -> clip -> rasterize -> resolve depth -> interpolate -> light -> fog.

Deferred: visibility is resolved first (one winning face per sample), then every visible
sample is shaded once. Barycentrics of a sample in its face come from intersecting the
sample's camera ray with the face (Moller-Trumbore in camera-relative coordinates), which is
what Cycles does and is exact whether or not the face was clipped; the 'screen'
interpolation instead uses the affine barycentrics of the (clipped) raster triangle, the
course's scanline interpolation.

Supersampling with ``spp = n*n`` renders an (n W) x (n H) grid of sample centres (a regular
stratified pattern) and averages each n x n block (box filter). Large sample grids are
processed in bands of rows so memory stays bounded.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from . import clip as clip_mod
from . import geometry as geometry_mod
from . import raster as raster_mod
from .camera import CameraModel
from .fog import apply_fog
from .lighting import prepare_light
from .plan import make_plan
from .scene import PRECISIONS, SHADING_MODES, Scene, Shading
from .shading import SHADING_MODES as MODE_FUNCS
from .shading import FaceData, MaterialTable, ShadeContext, take, visible_faces

GUARD = 3.0  # guard band half-width in NDC units: raster coordinates stay within +-1 image
BAND_SAMPLES = 1 << 22  # samples per band (bounds the depth buffer and shading arrays)
SHADE_CHUNK = 1 << 17  # samples shaded per vectorized step (small enough for the temporaries to stay in cache)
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
    resolution: tuple[int, int] | None = None
    threads: int = 0  # 0 = one per CPU (at most 8)
    progress: object = None  # callable(done_fraction) or None

    def validate(self) -> None:
        if self.shading is not None and self.shading not in SHADING_MODES:
            raise ValueError(f"shading {self.shading!r} is not one of {list(SHADING_MODES)}")
        n = math.isqrt(self.spp) if isinstance(self.spp, int) and self.spp > 0 else 0
        if n * n != self.spp or self.spp > 256:
            raise ValueError(f"spp {self.spp!r} must be a perfect square from 1 to 256 (1, 4, 9, 16, ...)")
        if self.precision not in PRECISIONS + ("auto",):
            raise ValueError(f"precision {self.precision!r} is not one of {list(PRECISIONS) + ['auto']}")
        if self.plan not in ("minimal", "full"):
            raise ValueError(f"plan {self.plan!r} is not 'minimal' or 'full'")
        if self.resolution is not None:
            w, h = self.resolution
            if not (1 <= w <= 65536 and 1 <= h <= 65536):
                raise ValueError(f"resolution {w}x{h} must be between 1x1 and 65536x65536")


@dataclass
class RenderResult:
    rgba: np.ndarray  # (H, W, 4) float32, linear working space, alpha = coverage
    seconds: float
    stats: dict = field(default_factory=dict)
    plan: object = None  # the plan.ShadingPlan used
    face: np.ndarray | None = None  # (H, W) int64 visible face (flattened geometry) per pixel; -1 empty; None if spp > 1
    face_surfaces: np.ndarray | None = None  # (F, 2) int64 mesh index and polygon index of each face

    @property
    def surface(self) -> np.ndarray | None:
        """(H, W, 2) int64 (mesh index, polygon index) each pixel shows; -1 where empty; None
        if spp > 1. Built on first use (the batch's visibility mask), not on every render."""
        if self.face is None or self.face_surfaces is None:
            return None
        cached = self.__dict__.get("_surface")
        if cached is None:
            fs = self.face_surfaces
            cached = np.where((self.face >= 0)[..., None], fs[np.maximum(self.face, 0)], -1)
            self.__dict__["_surface"] = cached
        return cached

    @property
    def rgb(self) -> np.ndarray:
        return self.rgba[..., :3]

    @property
    def alpha(self) -> np.ndarray:
        return self.rgba[..., 3]


def _threads(n: int) -> int:
    if n > 0:
        return n
    return max(1, min(8, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1))


class Renderer:
    """Renders one scene; keeps the flattened geometry between renders."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.geometry = geometry_mod.build(scene)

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
        scene, shading = self.effective(settings)
        n = math.isqrt(settings.spp)
        W, H = scene.render.width, scene.render.height
        cam = CameraModel.from_scene(scene.camera, scene.render, W * n, H * n)
        plan = make_plan(scene, full=settings.plan == "full")
        precision = plan.precision if settings.precision == "auto" else settings.precision
        dtype = np.dtype(precision).type
        stats: dict = {"triangles": self.geometry.face_count, "spp": settings.spp, "precision": precision,
                       "lights": len(scene.lights), "lights_evaluated": len(plan.active_lights)}
        vis = self._visibility(cam, shading, stats)
        ctx_common = self._context(scene, shading, cam, dtype, plan)
        out = np.empty((H, W, 4), dtype=np.float32)
        face = np.empty((H, W), dtype=np.int64) if n == 1 else None  # visible face per pixel (bands fill it)
        nthreads = _threads(settings.threads)
        rows = max(1, BAND_SAMPLES // (W * n * n))
        if nthreads > 1 and H >= 16 * nthreads:
            rows = min(rows, -(-H // (2 * nthreads)))  # two bands per thread balance the load
        bands = [(r, min(H, r + rows)) for r in range(0, H, rows)]
        done = [0, 0]  # bands finished, samples covered

        def band(b):
            r0, r1 = b
            ids = raster_mod.rasterize(vis["rt"], W * n, H * n, vis["far_key"], r0 * n, r1 * n)
            if n > 1:
                rgba = np.empty(((r1 - r0) * n, W * n, 4), dtype=np.float32)
                ncov = self._shade_band(scene, shading, cam, vis, ids, r0 * n, ctx_common, rgba)
                out[r0:r1] = rgba.reshape(r1 - r0, n, W, n, 4).mean(axis=(1, 3), dtype=np.float64)
            else:  # shade straight into the output, and record each pixel's face
                ncov = self._shade_band(scene, shading, cam, vis, ids, r0, ctx_common, out[r0:r1], face[r0:r1])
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
        stats["samples_covered"] = done[1]
        stats["bands"] = len(bands)
        return RenderResult(rgba=out, seconds=time.perf_counter() - t0, stats=stats, plan=plan, face=face,
                            face_surfaces=self._face_surfaces() if face is not None else None)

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

    # ------------------------------------------------------------------ visibility
    def _visibility(self, cam: CameraModel, shading: Shading, stats: dict):
        g = self.geometry
        W, H = cam.width, cam.height
        p_rel = cam.rel_from_world(g.positions)
        clip_v = cam.clip_from_view(cam.view_from_rel(p_rel))  # (V, 4)
        # Outcodes: bit 0 near, bits 1-4 guard band, bits 5-8 viewport, bit 9 far.
        d_guard = clip_mod.plane_distances(clip_v, cam.near, GUARD)  # (V, 5)
        d_view = clip_mod.plane_distances(clip_v, cam.near, 1.0)[:, 1:]  # (V, 4)
        bit = lambda cond, k: cond.astype(np.int32) << k
        oc = bit(d_guard[:, 0] < 0, 0) | bit(-clip_v[:, 2] > cam.far, 9)
        for k in range(4):
            oc |= bit(d_guard[:, 1 + k] < 0, 1 + k) | bit(d_view[:, k] < 0, 5 + k)
        tT = g.triangles_t
        o0, o1, o2 = oc[tT[0]], oc[tT[1]], oc[tT[2]]
        REJECT, CLIP = 0b1111100001, 0b0000011111
        rejected = (o0 & o1 & o2 & REJECT) != 0
        hidden = self._hidden_faces(cam, -clip_v[:, 2])
        if hidden is not None:
            stats["hidden_faces_skipped"] = int(hidden.sum())
            rejected |= hidden
        needs_clip = ((o0 | o1 | o2) & CLIP != 0) & ~rejected
        acc = np.flatnonzero(~rejected & ~needs_clip)
        clp = np.flatnonzero(needs_clip)
        stats["clipped"] = int(clp.size)

        # Per-vertex raster positions (only vertices inside the guard band and near plane are
        # used directly; the others reach the rasterizer through the clipper).
        bits = raster_mod.subpixel_bits(W, H, GUARD)
        good = (oc & CLIP) == 0
        w = np.where(good, clip_v[:, 3], 1.0)
        rx, ry = cam.raster_from_ndc(np.where(good, clip_v[:, 0], 0.0) / w, np.where(good, clip_v[:, 1], 0.0) / w)
        Xv, Yv = raster_mod.snap(rx, bits), raster_mod.snap(ry, bits)
        kv = self._key(cam, np.where(good[:, None], clip_v, 1.0))
        ta = tT[:, acc]
        X_parts, Y_parts, key_parts, src_parts = [Xv[ta]], [Yv[ta]], [kv[ta]], [acc]
        xy_parts = [np.stack([rx[ta], ry[ta]], axis=-1)]  # (3, A, 2) unsnapped, for 'screen' mode
        bary_clipped = np.zeros((0, 3, 3))
        if clp.size:
            rec = np.zeros((clp.size, 3, clip_mod.NCH))
            rec[:, :, :4] = clip_v[g.triangles[clp]]
            rec[:, :, 4:] = np.eye(3)
            poly, count = clip_mod.clip_polygons(rec, cam.near, GUARD)
            ctri, owner = clip_mod.fan_triangulate(poly, count)
            cv = np.moveaxis(ctri[..., :4], 1, 0)  # (3, N, 4)
            cx, cy = cam.raster_from_ndc(cv[..., 0] / cv[..., 3], cv[..., 1] / cv[..., 3])
            X_parts.append(raster_mod.snap(cx, bits))
            Y_parts.append(raster_mod.snap(cy, bits))
            key_parts.append(self._key(cam, cv))
            xy_parts.append(np.stack([cx, cy], axis=-1))
            src_parts.append(clp[owner])
            bary_clipped = ctri[..., 4:]
        src = np.concatenate(src_parts)
        cull = "back" if shading.backface_culling else "none"
        rt = raster_mod.setup(np.concatenate(X_parts, axis=1), np.concatenate(Y_parts, axis=1),
                              np.concatenate(key_parts, axis=1), np.arange(src.size), W, H, bits, cull=cull)
        stats["raster_triangles"] = rt.count
        return {
            "rt": rt,
            "far_key": -1.0 / cam.far if cam.perspective else cam.far,
            "src": src,
            "xy": np.concatenate(xy_parts, axis=1),  # (3, R, 2) unsnapped raster coordinates
            "bary_clipped": bary_clipped,
            "n_acc": acc.size,
        }

    def _closed_meshes(self) -> list[tuple[int, int, int]]:
        """(first face, end face, orientation) of each closed mesh (cached: topology only)."""
        if not hasattr(self, "_closed_cache"):
            out, f0 = [], 0
            for m in self.scene.meshes:
                f1 = f0 + m.triangle_count
                o = geometry_mod.closed_orientation(np.asarray(m.positions), np.asarray(m.triangles))
                if o:
                    out.append((f0, f1, o))
                f0 = f1
            self._closed_cache = out
        return self._closed_cache

    def _hidden_faces(self, cam: CameraModel, depth_v: np.ndarray):
        """Faces that cannot be visible: the far side of a closed mesh seen from outside.

        For a closed, consistently wound mesh entirely beyond the near plane, with the eye
        outside it (winding number ~0; orthographic rays all start outside then), every ray
        meets a face turned toward it before any face turned away: the latter are hidden
        whatever else is in the scene. Skipping them halves the rasterization of closed
        meshes and changes no pixel. Returns a (F,) mask or None.
        """
        closed = self._closed_meshes()
        if not closed:
            return None
        g = self.geometry
        hidden = np.zeros(g.face_count, dtype=bool)
        for f0, f1, orient in closed:
            t = g.triangles[f0:f1]
            vmin = int(t.min())
            vmax = int(t.max()) + 1
            if depth_v[vmin:vmax].min() <= cam.near:
                continue  # the near plane may cut it open
            if cam.perspective:
                key = (f0, tuple(cam.eye))
                cache = self.__dict__.setdefault("_winding_cache", {})
                if key not in cache:
                    cache[key] = geometry_mod.winding_number(g.positions, t, cam.eye)
                if abs(cache[key]) > 0.25:
                    continue  # the eye is inside
                # n.(v0 - eye) as n.v0 - n.eye: n.v0 is cached per mesh, n.eye is one matrix-vector
                # product (the float64 rounding, ~1e-16 of |v0|, only matters for faces seen
                # exactly edge-on, which cover no pixel)
                away = (self._face_plane_offsets(f0, f1) - g.face_normal[f0:f1] @ cam.eye) * orient > 0
            else:
                away = (g.face_normal[f0:f1] @ cam.forward) * orient > 0
            hidden[f0:f1] = away
        return hidden

    def _face_plane_offsets(self, f0: int, f1: int) -> np.ndarray:
        """n.v0 of faces [f0, f1) (their planes' offsets), cached: geometry only."""
        cache = self.__dict__.setdefault("_plane_offset_cache", {})
        if (f0, f1) not in cache:
            g = self.geometry
            n, v0 = g.face_normal[f0:f1], g.positions[g.triangles[f0:f1, 0]]
            cache[(f0, f1)] = n[:, 0] * v0[:, 0] + n[:, 1] * v0[:, 1] + n[:, 2] * v0[:, 2]
        return cache[(f0, f1)]

    @staticmethod
    def _key(cam: CameraModel, cv: np.ndarray) -> np.ndarray:
        return -1.0 / cv[..., 3] if cam.perspective else -cv[..., 2]

    # ------------------------------------------------------------------ shading
    def _face_data(self, cam: CameraModel, dtype) -> FaceData:
        key = (tuple(cam.eye), np.dtype(dtype).str)
        cached = getattr(self, "_faces_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        g = self.geometry
        p_rel = cam.rel_from_world(g.positions)
        t = g.triangles
        soa = lambda a: np.ascontiguousarray(a.T, dtype=dtype)
        fd = FaceData(
            v=tuple(soa(p_rel[t[:, i]]) for i in range(3)),
            n=tuple(soa(g.corner_normals[:, i]) for i in range(3)),
            ng=soa(g.face_normal),
            center=soa(g.face_center - cam.eye),
            flat_n=soa(g.face_flat_normal),
            material=g.material_index,
        )
        self._faces_cache = (key, fd)
        return fd

    def _corner_ids(self):
        """Distinct corners for Gouraud (geometry.corner_ids), computed once per renderer."""
        if not hasattr(self, "_corner_cache"):
            g = self.geometry
            self._corner_cache = geometry_mod.corner_ids(g.triangles, g.corner_normals, g.material_index)
        return self._corner_cache

    def _materials(self, dtype) -> MaterialTable:
        mats = self.scene.materials or ()
        if not mats:
            from .scene import Material
            mats = (Material(),)
        col = lambda attr: np.array([getattr(m, attr) for m in mats], dtype=np.float64).T.astype(dtype)
        return MaterialTable(col("ambient"), col("diffuse"), col("specular"), col("emission"),
                             np.array([m.shininess for m in mats], dtype=dtype))

    def _context(self, scene: Scene, shading: Shading, cam: CameraModel, dtype, plan) -> dict:
        fd = self._face_data(cam, dtype)
        if shading.mode == "gouraud":
            ids, n = self._corner_ids()
            fd = replace(fd, corner_id=ids, n_corner_ids=n)
        return dict(
            dtype=dtype, faces=fd,
            lights=[prepare_light(scene.lights[p.index], cam.eye, dtype, p) for p in plan.active_lights],
            emission=plan.emission, ambient=plan.global_ambient, int_exponent=plan.integer_exponent,
            global_ambient=np.asarray(scene.ambient, dtype=dtype).reshape(3, 1),
            materials=self._materials(dtype), specular=shading.specular, viewer=shading.viewer,
            two_sided=shading.two_sided, flat=shading.flat, clamp=shading.clamp_vertex_colors,
            separate_specular=shading.separate_specular, attenuation_cutoff=shading.attenuation_cutoff,
            perspective=cam.perspective, forward=cam.forward.reshape(3, 1).astype(dtype),
        )

    def _shade_band(self, scene, shading, cam, vis, ids, row0, ctx_common, out, face=None):
        """Shade the samples of one band of rows into ``out`` ((rows, W, 4) float32) and, when
        given, each covered sample's source face into ``face`` ((rows, W)); returns the
        number of covered samples. Samples are addressed by their flat index in the band
        (one flatnonzero, 1-D gathers and scatters: several times cheaper than 2-D ones)."""
        rows, W = ids.shape
        flat_out = out.reshape(rows * W, 4)
        flat_out[:, :3] = np.asarray(scene.background, dtype=np.float32)
        flat_out[:, 3] = 0.0
        flat_ids = ids.reshape(-1)
        lin_all = np.flatnonzero(flat_ids >= 0)
        rid_all = vis["rt"].index[flat_ids[lin_all]]
        src_all = vis["src"][rid_all]
        if face is not None:
            flat_face = face.reshape(-1)
            flat_face.fill(-1)
            flat_face[lin_all] = src_all
        npix = lin_all.size
        fd = ctx_common["faces"]
        mode = MODE_FUNCS[shading.mode]
        for s in range(0, npix, SHADE_CHUNK):
            e = min(npix, s + SHADE_CHUNK)
            lin, rid, src = lin_all[s:e], rid_all[s:e], src_all[s:e]
            if shading.mode == "flat" and scene.fog.mode == "off":
                # one colour per face and no per-pixel distance: nothing to interpolate
                ctx = ShadeContext(src=src, bary=None, ray_d=None, P=None, **ctx_common)
                c = mode(ctx)
                c = np.clip(c, 0.0, 1.0) if shading.clamp_vertex_colors else c  # as below
                self._write(flat_out, lin, c)
                continue
            py, px = np.divmod(lin, W)
            x, y = px + 0.5, py + (row0 + 0.5)
            o, d = cam.ray_arrays(x, y, ctx_common["dtype"])
            if shading.interpolation == "screen":
                bary = _screen_bary(vis, rid, x, y, ctx_common["dtype"])
                P = sum(take(fd.v[i], src) * bary[i] for i in range(3))
            else:
                bary, P = _ray_barycentrics(o, d, fd, src) if o is not None else _eye_ray_barycentrics(d, fd, src)
            ctx = ShadeContext(src=src, bary=bary, ray_d=d, P=P, **ctx_common)
            c = mode(ctx)
            if scene.fog.mode != "off":
                if scene.fog.distance == "depth":
                    f = ctx.forward
                    z = np.abs(P[0] * f[0] + P[1] * f[1] + P[2] * f[2])
                else:
                    z = np.sqrt(P[0] * P[0] + P[1] * P[1] + P[2] * P[2])
                c = apply_fog(scene.fog, c, z)
            c = np.clip(c, 0.0, 1.0) if shading.clamp_vertex_colors else c  # GL: fixed-point pixel write
            self._write(flat_out, lin, c)
        flat_out[lin_all, 3] = 1.0
        return npix

    @classmethod
    def _write(cls, flat_out, lin, c):
        """Scatter colours (3, N) to the samples ``lin`` of a (S, 4) output, after the check."""
        cls._checked(c)
        for k in range(3):
            flat_out[lin, k] = c[k]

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



def _screen_bary(vis, rid, x, y, dtype):
    """Affine barycentrics of raster points in their raster triangle, mapped to the source face."""
    xy = np.take(vis["xy"], rid, axis=1)  # (3, N, 2) unsnapped raster coordinates
    x0, y0 = xy[0, :, 0], xy[0, :, 1]
    x1, y1 = xy[1, :, 0], xy[1, :, 1]
    x2, y2 = xy[2, :, 0], xy[2, :, 1]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = ((x - x0) * (y2 - y0) - (x2 - x0) * (y - y0)) / area
        l2 = ((x1 - x0) * (y - y0) - (x - x0) * (y1 - y0)) / area
    lam = _clamp_bary(np.stack([1.0 - l1 - l2, l1, l2]))
    clipped = rid >= vis["n_acc"]
    if clipped.any():
        B = vis["bary_clipped"][rid[clipped] - vis["n_acc"]]  # (k, 3 raster verts, 3 source bary)
        lam[:, clipped] = np.einsum("vk,kvb->bk", lam[:, clipped], B)
    return lam.astype(dtype)


def _clamp_bary(b: np.ndarray) -> np.ndarray:
    """Project barycentrics (3, N) that sum to 1 onto the triangle (in place where needed):
    negative ones (a pixel centre just outside its unsnapped triangle) are clipped to 0 and
    the rest renormalized; non-finite ones become the centroid."""
    bad = np.flatnonzero(~(b >= 0.0).all(axis=0))  # NaN fails >= too
    if bad.size:
        sub = b[:, bad]
        sub = np.maximum(np.where(np.isfinite(sub).all(axis=0), sub, 1.0 / 3.0), 0.0)
        total = sub.sum(axis=0)
        b[:, bad] = sub / np.where(total > 0, total, 1.0)
    return b


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _ray_barycentrics(o, d, fd: FaceData, src):
    """Moller-Trumbore: barycentrics (3, N) of ray (o, d) hits in faces ``src``.

    ``o`` is None for rays from the eye (the origin of camera-relative space); ``d`` need not
    be normalized (the barycentrics do not depend on its length). The arithmetic is float64
    whatever the working dtype: in float32 the barycentrics of slivers and of faces seen at
    grazing angles, and the position rebuilt from a huge face's far vertices, err by far more
    than 2^-24 (7.9e-4 on the benchmark, 0.17 on a 1e6 plane under the camera; see
    tests/test_stability_precision.py).
    """
    dtype = d.dtype
    v0 = take(fd.v[0], src).astype(np.float64)
    e1 = take(fd.v[1], src) - v0
    e2 = take(fd.v[2], src) - v0
    d = d.astype(np.float64, copy=False)
    o = None if o is None else o.astype(np.float64, copy=False)
    pvec = _cross(d, e2)
    det = e1[0] * pvec[0] + e1[1] * pvec[1] + e1[2] * pvec[2]
    tvec = -v0 if o is None else o - v0
    qvec = _cross(tvec, e1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / det
        u = (tvec[0] * pvec[0] + tvec[1] * pvec[1] + tvec[2] * pvec[2]) * inv
        v = (d[0] * qvec[0] + d[1] * qvec[1] + d[2] * qvec[2]) * inv
    b = _clamp_bary(np.stack([1.0 - u - v, u, v]))
    return b.astype(dtype, copy=False), (v0 + b[1] * e1 + b[2] * e2).astype(dtype, copy=False)


def _eye_ray_barycentrics(d, fd: FaceData, src):
    """Barycentrics and hit points of rays from the eye (perspective), in float64.

    Per visible face, once: the normal n = e1 x e2, the dual basis g1 = (e2 x n) / |n|^2 and
    g2 = (n x e1) / |n|^2 of the face's plane (X - v0 = b1 e1 + b2 e2 gives b1 = (X - v0).g1,
    b2 = (X - v0).g2), and v0.n, v0.g1, v0.g2. Per pixel the ray X = t d meets the plane at
    t = v0.n / d.n, so b1 = t d.g1 - v0.g1 and b2 = t d.g2 - v0.g2: three dot products instead
    of Moller-Trumbore's two cross products per pixel, and the hit point t d is the exact
    ray-plane point (no rebuilding from the face's vertices).
    """
    dtype = d.dtype
    faces, slot = visible_faces(src, fd.ng.shape[1])
    v0 = fd.v[0][:, faces].astype(np.float64)
    e1 = fd.v[1][:, faces] - v0
    e2 = fd.v[2][:, faces] - v0
    n = np.stack(_cross(e1, e2))
    nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = np.where(nn > 0, 1.0 / nn, np.nan)  # a degenerate face: NaN, then the centroid
        g1 = np.stack(_cross(e2, n)) * inv
        g2 = np.stack(_cross(n, e1)) * inv
    dot3 = lambda a, b: a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    s0, k1, k2 = dot3(v0, n), dot3(v0, g1), dot3(v0, g2)
    d_work = d
    d = d.astype(np.float64, copy=False)
    # one gather of the 12 per-face values per pixel (np.take along axis 1 is ~4x faster than a[:, idx])
    per_face = np.take(np.concatenate([n, g1, g2, np.stack([s0, k1, k2])]), slot, axis=1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = per_face[9] / dot3(d, per_face[0:3])
        b = np.empty((3, t.size))
        b[1] = t * dot3(d, per_face[3:6]) - per_face[10]
        b[2] = t * dot3(d, per_face[6:9]) - per_face[11]
        np.subtract(1.0 - b[1], b[2], out=b[0])
        # the hit point in the working dtype: t rounded once, then one product per coordinate
        P = t.astype(dtype, copy=False) * d_work
    b = _clamp_bary(b)
    bad = ~np.isfinite(P[0] + P[1] + P[2])  # any inf or NaN coordinate makes the sum non-finite
    if bad.any():  # the ray runs along the face's plane: take the point the barycentrics give
        P[:, bad] = (v0[:, slot[bad]] + b[1, bad] * e1[:, slot[bad]] + b[2, bad] * e2[:, slot[bad]])
    return b.astype(dtype, copy=False), P


def render(scene: Scene, settings: RenderSettings | None = None, **overrides) -> RenderResult:
    """Render ``scene``; keyword overrides as in ``RenderSettings`` (shading='gouraud', spp=4, ...)."""
    return Renderer(scene).render(settings, **overrides)
