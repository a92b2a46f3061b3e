"""Visibility set-up: transform -> outcodes -> clip -> snap -> raster triangles.

``visible_set`` takes the scene's flattened geometry through the camera and hands the
rasterizer one batch of ``RasterTriangles`` (raster.py), recording for each raster triangle
the source face it came from, its unsnapped raster corners (for screen-space barycentrics)
and, for triangles made by the clipper, the barycentrics of its corners in the source face.

Vertices are classified by outcodes (the Cohen-Sutherland bits of Foley et al., Computer
Graphics: Principles and Practice, 2nd ed., 3.12.3, extended to the near and far planes and
the guard band). A triangle all of whose corners lie outside one viewport, near or far
plane is rejected; one with every corner inside the near plane and the guard band is
accepted as is; only the rest go through the clipper (clip.py). Accepted triangles come
first in the raster batch, clipped ones after them.

``HiddenFaces`` skips the far side of closed meshes seen from outside, which no ray can
reach before a face turned toward it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import clip as clip_mod
from . import geometry as geometry_mod
from . import raster as raster_mod
from .camera import CameraModel
from .geometry import Geometry
from .raster import RasterTriangles
from .scene import Scene

GUARD = 3.0  # guard band half-width in NDC units: raster coordinates stay within +-1 image

# Outcode bits of a vertex: near plane, guard band (4 sides), viewport (4 sides), far plane.
NEAR_BIT = 0
GUARD_BITS = (1, 2, 3, 4)  # x <= g w, x >= -g w, y <= g w, y >= -g w violated (clip.plane_distances order)
VIEW_BITS = (5, 6, 7, 8)  # the same sides of the viewport (g = 1)
FAR_BIT = 9
REJECT = 0b1111100001  # every corner outside the same one of these planes: nothing to draw
CLIP = 0b0000011111  # some corner outside one of these: the clipper decides


@dataclass(frozen=True)
class VisibleSet:
    """What the rasterizer draws, and how each raster triangle maps back to the scene.

    Raster triangles [0, accepted_count) are source faces taken whole, the rest come from
    the clipper; ``raster.index`` numbers them before raster set-up dropped degenerate or
    culled ones, and that number indexes the arrays below."""

    raster: RasterTriangles  # the oriented, boxed triangles (index = position in the arrays below)
    far_key: float  # depth key of the far plane: fragments beyond it are dropped
    source_face: np.ndarray  # (R,) int64 face (flattened geometry) of each raster triangle
    raster_xy: np.ndarray | None  # (3, R, 2) float64 unsnapped raster corners, for 'screen' barycentrics (or None)
    clipped_bary: np.ndarray  # (R - accepted_count, 3, 3): per clipped triangle, its corners' barycentrics in the source face
    accepted_count: int  # raster triangles taken whole from a source face
    clipped_count: int  # source faces that went through the clipper
    hidden_count: int | None  # faces skipped as hidden (None: no closed mesh looked at)
    vertex_xy: tuple | None = None  # (X, Y) (V,) int64 snapped raster position of each vertex (``outline`` given);
    # valid for the vertices of the accepted faces (the others reach the rasterizer through the clipper)
    outline_faces: np.ndarray | None = None  # (K,) int64 faces of ``outline`` accepted whole: not in ``raster``
    outline_swapped: np.ndarray | None = None  # (K,) bool: raster set-up would exchange their vertices 1 and 2


def depth_key(cam: CameraModel, p_clip: np.ndarray) -> np.ndarray:
    """The rasterizer's depth key (affine in raster space, smaller = nearer): -1/w for
    perspective, the view depth -z_view for orthographic."""
    return -1.0 / p_clip[..., 3] if cam.perspective else -p_clip[..., 2]


def outcodes(cam: CameraModel, p_clip: np.ndarray) -> np.ndarray:
    """(V,) int32 outcode bits of clip-space vertices ``p_clip`` (V, 4)."""
    return clip_outcodes(cam, *(np.ascontiguousarray(p_clip[:, k]) for k in range(4)))


def clip_outcodes(cam: CameraModel, x, y, z, w) -> np.ndarray:
    """``outcodes`` of clip coordinates given as (V,) columns: the signs of
    ``clip.plane_distances`` (near, then the guard band and the viewport: g w -+ x, g w -+ y)
    and the far plane, computed column by column without building the (V, 5) tables."""
    code = ((-z - cam.near) < 0).astype(np.int32) << NEAR_BIT
    code |= ((-z) > cam.far).astype(np.int32) << FAR_BIT
    for g, bits in ((GUARD, GUARD_BITS), (1.0, VIEW_BITS)):
        gw = g * w
        for d, k in zip((gw - x, gw + x, gw - y, gw + y), bits):
            code |= (d < 0).astype(np.int32) << k
    return code


def _clip_columns(cam: CameraModel, p_view: np.ndarray):
    """``cam.clip_from_view`` as four contiguous (V,) columns x, y, z_view, w (the same
    operations as the (V, 4) form, which is strided to read)."""
    x, y, z = (np.ascontiguousarray(p_view[:, k]) for k in range(3))
    w = -z if cam.perspective else np.ones_like(z)
    x_clip, y_clip = cam.ndc_from_plane(x, y, w)
    return x_clip, y_clip, z, w


def _joined(parts: list, axis: int = 0) -> np.ndarray:
    return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=axis)


BLAS_ROWS = 16384  # rows per matrix product: below OpenBLAS's threading threshold (m n k < 2^18)


def rows_times(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``a @ m`` for (N, 3) rows ``a`` and a (3, 3) or (3,) ``m``, in steps of BLAS_ROWS rows.

    The same products, bit for bit (each row is one dot product per column whatever the
    split), but OpenBLAS then stays on the calling thread: threaded, it waited up to 150 ms
    per call for a busy core on a shared 2-core machine, against 3 ms."""
    if a.shape[0] <= BLAS_ROWS:
        return a @ m
    out = np.empty(a.shape[:1] + m.shape[1:], dtype=np.result_type(a, m))
    for s in range(0, a.shape[0], BLAS_ROWS):
        np.matmul(a[s:s + BLAS_ROWS], m, out=out[s:s + BLAS_ROWS])
    return out


def view_from_rel(cam: CameraModel, p_rel: np.ndarray) -> np.ndarray:
    """``cam.view_from_rel`` through ``rows_times``."""
    return rows_times(p_rel, cam.world_from_view)


def visible_set(geometry: Geometry, cam: CameraModel, backface_culling: bool = False,
                hidden_faces: "HiddenFaces | None" = None, raster_xy: bool = True,
                outline: np.ndarray | None = None) -> VisibleSet:
    """Transform, classify, clip and snap every face of ``geometry``; see the module docstring.
    ``raster_xy=False`` leaves out the unsnapped raster corners (only 'screen' interpolation
    reads them). ``outline`` (F,) bool: faces whose coverage fog culling takes from their
    outline (fogcull.py): those accepted whole skip the raster set-up and come back as
    ``outline_faces`` (the ones raster set-up would keep: not degenerate, not culled), with the
    snapped vertex positions; those the clipper takes stay in ``raster``."""
    g = geometry
    W, H = cam.width, cam.height
    p_rel = cam.rel_from_world(g.positions)
    x_clip, y_clip, z_view, w_clip = _clip_columns(cam, view_from_rel(cam, p_rel))  # clip space, (V,) each
    del p_rel
    code = clip_outcodes(cam, x_clip, y_clip, z_view, w_clip)
    corner_vertex = [np.ascontiguousarray(g.triangles[:, e]) for e in range(3)]  # the vertex of each corner
    code0, code1, code2 = (code.take(corner_vertex[e]) for e in range(3))
    rejected = (code0 & code1 & code2 & REJECT) != 0
    hidden = None if hidden_faces is None else hidden_faces.mask(cam, -z_view)
    if hidden is not None:
        rejected |= hidden
    needs_clip = ((code0 | code1 | code2) & CLIP != 0) & ~rejected
    del code0, code1, code2
    accepted = np.flatnonzero(~rejected & ~needs_clip)
    to_clip = np.flatnonzero(needs_clip)
    outline_faces = None
    if outline is not None:
        on = outline.take(accepted)
        outline_faces, accepted = accepted[on], accepted[~on]
    del rejected, needs_clip

    # Per-vertex raster positions (only vertices inside the guard band and near plane are
    # used directly; the others reach the rasterizer through the clipper).
    bits = raster_mod.subpixel_bits(W, H, GUARD)
    inside = (code & CLIP) == 0
    w = np.where(inside, w_clip, 1.0)
    x_raster, y_raster = cam.raster_from_ndc(*cam.ndc_from_clip(np.where(inside, x_clip, 0.0),
                                                                 np.where(inside, y_clip, 0.0), w))
    X_vertex, Y_vertex = raster_mod.snap(x_raster, bits), raster_mod.snap(y_raster, bits)
    key_vertex = -1.0 / w if cam.perspective else -np.where(inside, z_view, 1.0)  # depth_key of the inside vertices
    del w, inside
    # (3, A) corners of the accepted faces, a corner row at a time
    X_a, Y_a = np.empty((3, accepted.size), np.int64), np.empty((3, accepted.size), np.int64)
    key_a = np.empty((3, accepted.size))
    xy_parts = [np.empty((3, accepted.size, 2))] if raster_xy else []  # unsnapped
    for e in range(3):
        corner = corner_vertex[e].take(accepted)
        X_vertex.take(corner, out=X_a[e])
        Y_vertex.take(corner, out=Y_a[e])
        key_vertex.take(corner, out=key_a[e])
        if raster_xy:
            xy_parts[0][e] = np.stack([x_raster.take(corner), y_raster.take(corner)], axis=-1)
    X_parts, Y_parts, key_parts, face_parts = [X_a], [Y_a], [key_a], [accepted]
    kept_xy = outline_swapped = None
    if outline_faces is not None:
        kept_xy = (X_vertex, Y_vertex)
        Xo = np.stack([X_vertex.take(corner_vertex[e].take(outline_faces)) for e in range(3)])
        Yo = np.stack([Y_vertex.take(corner_vertex[e].take(outline_faces)) for e in range(3)])
        keep, outline_swapped = raster_mod.orientation(Xo, Yo, "back" if backface_culling else "none")
        outline_faces, outline_swapped = outline_faces[keep], outline_swapped[keep]
        del Xo, Yo
    del X_a, Y_a, key_a, corner_vertex
    del X_vertex, Y_vertex, key_vertex, x_raster, y_raster
    clipped_bary = np.zeros((0, 3, 3))
    if to_clip.size:
        records = np.zeros((to_clip.size, 3, clip_mod.NCH))
        corner_of = g.triangles[to_clip]
        for k, column in enumerate((x_clip, y_clip, z_view, w_clip)):
            records[:, :, k] = column[corner_of]
        records[:, :, 4:] = np.eye(3)  # each corner's barycentrics in its own face
        poly, count = clip_mod.clip_polygons(records, cam.near, GUARD)
        clipped, owner = clip_mod.fan_triangulate(poly, count)
        c_clip = np.moveaxis(clipped[..., :4], 1, 0)  # (3, N, 4)
        cx, cy = cam.raster_from_ndc(*cam.ndc_from_clip(c_clip[..., 0], c_clip[..., 1], c_clip[..., 3]))
        X_parts.append(raster_mod.snap(cx, bits))
        Y_parts.append(raster_mod.snap(cy, bits))
        key_parts.append(depth_key(cam, c_clip))
        if raster_xy:
            xy_parts.append(np.stack([cx, cy], axis=-1))
        face_parts.append(to_clip[owner])
        clipped_bary = clipped[..., 4:]
    source_face = _joined(face_parts)
    cull = "back" if backface_culling else "none"
    X, Y, key = _joined(X_parts, 1), _joined(Y_parts, 1), _joined(key_parts, 1)
    del X_parts, Y_parts, key_parts
    raster = raster_mod.setup(X, Y, key, np.arange(source_face.size), W, H, bits, cull=cull, own=True)
    return VisibleSet(
        raster=raster,
        far_key=-1.0 / cam.far if cam.perspective else cam.far,
        source_face=source_face,
        raster_xy=_joined(xy_parts, 1) if raster_xy else None,
        clipped_bary=clipped_bary,
        accepted_count=int(accepted.size),
        clipped_count=int(to_clip.size),
        hidden_count=None if hidden is None else int(hidden.sum()),
        vertex_xy=kept_xy,
        outline_faces=outline_faces,
        outline_swapped=outline_swapped,
    )


class HiddenFaces:
    """Faces that cannot be visible: the far side of a closed mesh seen from outside.

    For a closed, consistently wound mesh entirely beyond the near plane, with the eye
    outside it (winding number ~0; orthographic rays all start outside then), every ray
    meets a face turned toward it before any face turned away: the latter are hidden
    whatever else is in the scene. Skipping them halves the rasterization of closed
    meshes and changes no pixel. Topology, winding numbers and plane offsets are cached,
    so one instance serves every render of a scene.
    """

    def __init__(self, scene: Scene, geometry: Geometry | None = None, backend: str = "numpy"):
        self.scene = scene
        self.backend = backend  # 'numba': the closed-mesh test by the compiled pass (jit/topology.py)
        self.geometry = geometry  # the scene's flattened geometry; the topology needs only the scene
        self._closed = None  # [(first face, end face, orientation)] of the closed meshes
        self._bounds: dict = {}  # first face -> (lo, hi) corners of the mesh's bounding box
        self._vertices: dict = {}  # first face -> range of the flattened vertices its faces use
        self._winding: dict = {}  # (first face, eye) -> winding number of the eye
        self._plane_offsets: dict = {}  # (first face, end face) -> n.v0 per face

    def closed_meshes(self) -> list[tuple[int, int, int]]:
        """(first face, end face, orientation) of each closed mesh."""
        if self._closed is None:
            out, f0, v0 = [], 0, 0
            for m in self.scene.meshes:
                f1 = f0 + m.triangle_count
                p, t = np.asarray(m.positions), np.asarray(m.triangles)
                if self.backend == "numba":  # the same answer without the reference's sort of the edges
                    from .jit import topology  # noqa: PLC0415 - numba is optional
                    o = int(topology.closed_orientation(np.ascontiguousarray(p, dtype=np.float64),
                                                        np.ascontiguousarray(t, dtype=np.int64)))
                else:
                    o = geometry_mod.closed_orientation(p, t)
                if o:
                    out.append((f0, f1, o))
                    self._bounds[f0] = (p.min(axis=0), p.max(axis=0))
                    self._vertices[f0] = (v0 + int(t.min()), v0 + int(t.max()) + 1)  # in the flattened geometry
                f0, v0 = f1, v0 + p.shape[0]
            self._closed = out
        return self._closed

    def eye_inside(self, f0: int, f1: int, eye: np.ndarray) -> bool:
        """Whether the eye is inside the closed mesh of faces [f0, f1): its winding number,
        which is exactly 0 outside the mesh's bounding box (no need to sum solid angles there)."""
        lo, hi = self._bounds[f0]
        if (eye < lo).any() or (eye > hi).any():
            return False
        key = (f0, tuple(eye))
        if key not in self._winding:
            g = self.geometry
            self._winding[key] = geometry_mod.winding_number(g.positions, g.triangles[f0:f1], eye)
        return abs(self._winding[key]) > 0.25

    def mask(self, cam: CameraModel, depth_v: np.ndarray) -> np.ndarray | None:
        """(F,) bool mask of hidden faces, or None when the scene has no closed mesh.
        ``depth_v``: (V,) view depth -z_view of every vertex."""
        closed = self.closed_meshes()
        if not closed:
            return None
        g = self.geometry
        hidden = np.zeros(g.face_count, dtype=bool)
        for f0, f1, orient in closed:
            vmin, vmax = self._vertices[f0]
            if depth_v[vmin:vmax].min() <= cam.near:
                continue  # the near plane may cut it open
            if cam.perspective:
                if self.eye_inside(f0, f1, cam.eye):
                    continue
                # n.(v0 - eye) as n.v0 - n.eye: n.v0 is cached per mesh, n.eye is one matrix-vector
                # product (the float64 rounding, ~1e-16 of |v0|, only matters for faces seen
                # exactly edge-on, which cover no pixel)
                away = (self.plane_offsets(f0, f1) - rows_times(g.face_normal[f0:f1], cam.eye)) * orient > 0
            else:
                away = rows_times(g.face_normal[f0:f1], cam.forward) * orient > 0
            hidden[f0:f1] = away
        return hidden

    def plane_offsets(self, f0: int, f1: int) -> np.ndarray:
        """n.v0 of faces [f0, f1) (their planes' offsets)."""
        if (f0, f1) not in self._plane_offsets:
            g = self.geometry
            n, v0 = g.face_normal[f0:f1], g.positions[g.triangles[f0:f1, 0]]
            self._plane_offsets[(f0, f1)] = n[:, 0] * v0[:, 0] + n[:, 1] * v0[:, 1] + n[:, 2] * v0[:, 2]
        return self._plane_offsets[(f0, f1)]
