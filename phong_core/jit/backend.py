"""The compiled backend's side of one render: the tables its loops read, and the band calls.

``BandKernels(renderer, scene, shading, cam, visible, setup)`` is made once per render, after
the visibility stage (numpy, shared with the reference), and gathers what the loops read:

- the distinct faces the raster triangles come from, in the working dtype (``FaceData``,
  the same gathers as the reference's band tables), indexed by their slot;
- per face, what the reference computes per band from those faces alone: the ray-plane
  table (perspective rays), the lit colour of a flat face, the lit colours of a Gouraud
  face's corners (the reference lights each distinct corner once; a corner's colour depends
  only on the values the lighting reads, so lighting every corner gives the same colours);
- lights, materials and options as small arrays.

``rasterize(row0, row1)`` and ``shade(ids, row0, out, face)`` then do one band each, with the
GIL released, on the renderer's threads. The images are the reference's; tests/core/
test_backend_numba.py checks that on every bundled scene and stability case.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..lighting import ATT_FLOOR, TINY, mesa_attenuated
from ..shading import FaceData, _backfacing_faces
from . import loaded as _kernels_of

_F32_MAX = float(np.finfo(np.float32).max)
_EXP_ARG_MAX = 1e4  # fog.py's
_KIND = {"point": 0, "spot": 1, "directional": 2}
_MODE = {"flat": 0, "gouraud": 1, "phong": 2}
_FOG = {"off": 0, "linear": 1, "exp": 2, "exp2": 3}
PARALLEL_ROWS = 32768  # faces from which the face table is gathered by a parallel loop


def _c(a, dtype=None):
    return np.ascontiguousarray(a, dtype=dtype)


class BandKernels:
    def __init__(self, renderer, scene, shading, cam, visible, setup, write_face: bool):
        k = _kernels_of()
        self.k = k
        dtype = np.dtype(setup.dtype)
        self.dtype = dtype
        tri = visible.raster
        self.tri = tri
        self.raster_args = (_c(tri.A), _c(tri.B), _c(tri.C), _c(tri.bias), _c(tri.key), _c(tri.area2), _c(tri.bbox),
                            int(tri.bits))
        self.far_key = float(visible.far_key)
        geometry = renderer.geometry
        F = geometry.face_count
        used = visible.source_face.take(tri.index) if tri.count else np.zeros(0, dtype=np.int64)
        seen = np.zeros(F, dtype=bool)
        seen[used] = True
        faces = np.flatnonzero(seen)
        slot_of_face = np.full(F, -1, dtype=np.int64)
        slot_of_face[faces] = np.arange(faces.size)
        nf = faces.size
        fd = FaceData(geometry, faces, cam.eye, setup.dtype)
        self.mode = shading.mode
        fog = scene.fog
        needs_points = not (shading.mode == "flat" and fog.mode == "off")
        screen = shading.interpolation == "screen"
        # one row per face: P0, P1, P2, N0, N1, N2, NG (kernels.shade_band), gathered from the
        # float64 geometry by a compiled pass (kernels.face_table: FaceData's p_rel, n_world and
        # ng_world, the same values, without their per-corner temporaries)
        want_p = needs_points or shading.mode != "flat"
        want_n = shading.mode != "flat"  # Phong interpolates them; Gouraud lights its corners with them
        FT = np.zeros((nf, 21), dtype=dtype)
        if nf and (want_p or want_n):
            first = np.cumsum([0] + [nrm.shape[0] for nrm in geometry.source_normals])
            bounds = np.searchsorted(faces, first)
            eye = np.ascontiguousarray(cam.eye, dtype=np.float64)
            for i, nrm in enumerate(geometry.source_normals):
                lo, hi = int(bounds[i]), int(bounds[i + 1])
                if hi > lo:
                    table = k.face_table if hi - lo >= PARALLEL_ROWS else k.face_table_serial
                    table(faces, lo, hi, int(first[i]), geometry.positions, geometry.triangles,
                                 _c(nrm, np.float64), geometry.face_normal, eye, want_p, want_n, FT)
        if shading.mode == "phong" and nf and any(geometry.weighted):
            # a shared mesh under a non-uniform scale: per-pixel Phong blends its weighted
            # normals (FaceData.n_blend), not the unit ones the compiled table gathers
            for i in range(3):
                FT[:, 9 + 3 * i:12 + 3 * i] = fd.n_blend[i].T
        ER = k.eye_ray_table(FT) if (needs_points and cam.perspective and not screen and nf) else np.zeros((0, 12))
        one_material = setup.materials.shininess.shape[0] == 1
        MATF = np.zeros(nf, dtype=np.int64) if one_material else _c(fd.material, np.int64)
        m = setup.materials
        MC = _c(np.concatenate([m.ambient, m.diffuse, m.specular, m.emission], axis=0).T, dtype)
        MS = _c(m.shininess, dtype)
        TE = _c(m.toon_edges.T, dtype) if m.toon_edges is not None else np.zeros((MS.size, 0), dtype=dtype)
        TS = _c(m.toon_step, dtype) if m.toon_step is not None else np.zeros(MS.size, dtype=dtype)
        lights = setup.lights
        LF = np.zeros((len(lights), k.LF_SIZE), dtype=dtype)
        LC = np.zeros((len(lights), 9), dtype=dtype)
        LI = np.zeros((len(lights), 8), dtype=np.int64)
        for i, lt in enumerate(lights):
            LF[i, 0:3], LF[i, 3:6], LF[i, 6:9] = lt.p_rel.ravel(), lt.to_light_world.ravel(), lt.spot_dir_world.ravel()
            LF[i, 9:14] = (lt.cos_cutoff, lt.exponent, lt.kc, lt.kl, lt.kq)  # rounded to the dtype, as numpy's weak scalars
            LC[i, 0:3], LC[i, 3:6], LC[i, 6:9] = lt.ambient.ravel(), lt.diffuse.ravel(), lt.specular.ravel()
            LI[i] = (_KIND[lt.kind], lt.use_ambient, lt.use_diffuse, lt.use_specular, lt.attenuated, lt.spotted,
                     mesa_attenuated(lt), lt.exponent == 0.0)
        K = np.zeros(k.K_SIZE, dtype=dtype)
        K[:] = (0.0, 1.0, 2.0, TINY, ATT_FLOOR, setup.attenuation_cutoff)
        OPT = np.zeros(k.O_SIZE, dtype=np.int64)
        OPT[k.O_EMISSION] = setup.emission
        OPT[k.O_AMBIENT] = setup.ambient
        OPT[k.O_INT_EXP] = -1 if setup.int_exponent is None else int(setup.int_exponent)
        OPT[k.O_BLINN] = setup.specular != "phong"
        OPT[k.O_LOCAL_VIEW] = setup.viewer == "local"
        OPT[k.O_PERSPECTIVE] = bool(setup.perspective)
        OPT[k.O_SPLIT] = bool(setup.separate_specular and setup.clamp)
        OPT[k.O_CLAMP] = bool(setup.clamp)
        OPT[k.O_TOON] = bool(setup.toon)
        OPT[k.O_MESA] = setup.zero_shininess == "mesa"
        OPT[k.O_CUTOFF] = setup.attenuation_cutoff > 0.0
        OPT[k.O_TWO_SIDED] = bool(setup.two_sided)
        OPT[k.O_MODE] = _MODE[shading.mode]
        OPT[k.O_INTERP_SCREEN] = screen
        OPT[k.O_FOG] = _FOG[fog.mode]
        OPT[k.O_FOG_DEPTH] = fog.distance == "depth"
        OPT[k.O_WRITE_FACE] = write_face
        OPT[k.O_ONE_SHININESS] = one_material
        GA = _c(setup.global_ambient.ravel(), dtype)
        FWD = _c(setup.forward.ravel(), dtype)
        light_args = (MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, FWD)
        # per-face colours: flat faces (nf, 3), or Gouraud corners (nf, 9: corner i at 3 i)
        fsetup = replace(setup, faces=fd)
        if shading.mode == "flat":
            if setup.flat == "provoking":
                P, N = fd.p_rel[2], fd.n_world[2]
            else:
                P, N = fd.center_rel, fd.flat_n_world
            flip = _backfacing_faces(fsetup, np.arange(nf)) if setup.two_sided else np.zeros(nf, dtype=bool)
            CP, CS = self._light(_c(P.T), _c(N.T), flip, MATF, light_args, nf)
        elif shading.mode == "gouraud":
            back = _backfacing_faces(fsetup, np.arange(nf)) if setup.two_sided else np.zeros(nf, dtype=bool)
            P = _c(np.concatenate([FT[:, 0:3], FT[:, 3:6], FT[:, 6:9]]))  # corner-major rows: corner i of slot s at i nf + s
            N = _c(np.concatenate([FT[:, 9:12], FT[:, 12:15], FT[:, 15:18]]))
            CP, CS = self._light(P, N, np.tile(back, 3), np.tile(MATF, 3), light_args, 3 * nf)
            CP, CS = (_c(x.reshape(3, nf, 3).transpose(1, 0, 2).reshape(nf, 9)) for x in (CP, CS))
        else:
            CP = CS = np.zeros((0, 3), dtype=dtype)
        self.fd = fd
        if fog.mode == "off":
            fogp = np.zeros(5)
        else:
            fogp = np.array([fog.start, fog.end, fog.density,
                             1.0 / (fog.end - fog.start) if fog.end != fog.start else 0.0,
                             _EXP_ARG_MAX / fog.density if fog.density != 0.0 else 0.0])
        u0, v0 = cam.plane_from_ndc(*cam.ndc_from_raster(0.0, 0.0))  # camera.plane_from_raster's terms
        camp = np.array([u0, cam.plane.hx * 2.0 / cam.width, v0, cam.plane.hy * 2.0 / cam.height])
        R = _c(cam.world_from_view, dtype)
        RXY = _c(visible.raster_xy) if (screen and visible.raster_xy is not None) else np.zeros((3, 0, 2))
        CB = _c(visible.clipped_bary, np.float64) if screen else np.zeros((0, 3, 3))
        self.shade_args = (_c(tri.index, np.int64), _c(visible.source_face, np.int64), slot_of_face,
                           camp, R, FWD, FT, MATF, ER, RXY, CB,
                           int(visible.accepted_count), CP, CS, MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, fogp,
                           _c(np.asarray(fog.color, dtype=np.float64), dtype),
                           _c(np.asarray(scene.background, dtype=np.float32)))

    def _light(self, P, N, flip, mat, light_args, n):
        MC, MS, TE, TS, GA, LF, LC, LI, OPT, K, FWD = light_args
        out_p = np.empty((n, 3), dtype=self.dtype)
        out_s = np.zeros((n, 3), dtype=self.dtype)
        if n:
            self.k.light_faces(P, N, _c(flip, np.bool_), _c(mat, np.int64), MC, MS, TE, TS, GA, LF, LC, LI, OPT, K,
                               FWD, out_p, out_s)
        return out_p, out_s

    def rasterize(self, width: int, row0: int, row1: int) -> np.ndarray:
        """raster.rasterize of rows [row0, row1): (rows, width) int64, -1 where empty."""
        return self.k.rasterize(*self.raster_args, width, row0, row1, self.far_key)

    def shade(self, ids: np.ndarray, row0: int, out: np.ndarray, face: np.ndarray | None = None) -> int:
        """Shade the band ``ids`` (rows from ``row0`` of the sample grid) into ``out`` ((rows, W, 4)
        float32, contiguous rows) and ``face``; returns the covered samples (Renderer._shade_band)."""
        args = list(self.shade_args)
        face_out = face if face is not None else np.empty((0, 0), dtype=np.int64)
        ncov, peak, nan = self.k.shade_band(ids, args[0], args[1], args[2], row0, *args[3:], out, face_out)
        if nan:
            raise FloatingPointError("NaN colour produced; please report the scene")
        if not peak <= _F32_MAX:
            raise ValueError("the lit colour overflows float32 (beyond 3.4e38): lights and materials too "
                             "intense for this geometry (kc = kl = kq = 0 gives an attenuation of 1e20)")
        return int(ncov)
