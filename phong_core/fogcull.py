"""Fog culling in the renderer (slide 4.3: fog limits the view distance, so fewer objects to draw).

The shading plan (plan.py, ``fog_cull``) names the meshes the fog hides to within half an 8-bit
code value. Here their raster triangles leave the depth buffer and the shading: only their
coverage is computed, and the samples they cover where no other surface was drawn take the
fog colour. A sample where an unculled surface won the depth test keeps it, even where a
culled mesh might lie in front: that surface is then further along the ray than a culled
point, so at least as deep in the fog, and its shaded value is within the plan's bound too.

Coverage without rasterizing the triangles. The rasterizer gives a sample centre p to a
triangle when the point q = p + (eps, eps^2) lies inside it (raster.py). Orient every drawn
triangle positively (the rasterizer's ``swapped``): its boundary then winds once around the
points inside it and not at all around the others, so the number of drawn triangles covering
q is the winding number of q about the sum of their boundaries. In that sum an edge shared by
two triangles cancels when they run it in opposite directions (neighbours facing the same
way); what is left is the outline: for a closed mesh its silhouette (run twice where both of
its sides are drawn), for an open one its border and silhouette. The winding number at the samples of a row is a running sum
over the outline's crossings of that row (a crossing counts for the samples left of it), all
in the snapped integer coordinates the rasterizer uses, so with q's infinitesimal offsets a
crossing at height y_c counts when lo <= y_c < hi and for the centres x_c < x_cross: exactly
the rasterizer's coverage, at a cost in the outline's edges and the image's rows instead of
the triangles' pixels. The faces it covers skip the raster set-up too (``visible_set(outline=
outline_mask(...))``: only their orientation is decided, as raster set-up would). Triangles that
came out of the clipper (no shared vertices) or that may reach past the far plane are covered by
the rasterizer's own fragments instead.

Surface ids: a sample given the fog colour has face ``FOGGED`` (-2): the core knows that a
fog-culled mesh covers it, not which face. So has a sample whose unculled surface lies at
least as far as the nearest culled mesh (it may be behind one); nearer ones keep their face.
Readers treat -2 as "surface unknown": ``compare.same_surface`` counts such a pixel as the
same surface wherever Blender shows one, so it is compared as the pixel it is (its colour is
within the plan's bound of the unculled render's) and is never a visibility mismatch; where
Blender shows its background it is one. The batch's per-material statistics (native.py) leave
it out (no material is known), and the add-on's Depth pass gives it the background's depth.
With spp > 1 there are no face ids. Off: ``RenderSettings(fog_cull=False)``, ``--no-fog-cull``,
or ``--plan full``; without fog, or with nothing culled, the render is the same bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from . import raster as raster_mod

FOGGED = -2  # RenderResult.face where a fog-culled mesh covers the sample and its face is not known
NEAR_MARGIN = 1e-6  # relative: a surface nearer than the nearest culled point by this keeps its face id
FAR_MARGIN = 1e-9  # relative: a mesh whose view depth stays below far (1 - this) cannot reach past the far plane


def _subset(tri: raster_mod.RasterTriangles, sel: np.ndarray) -> raster_mod.RasterTriangles:
    """The raster triangles ``sel`` of ``tri`` (every per-triangle array, along its last axis)."""
    n = tri.count
    changes = {}
    for f in fields(tri):
        a = getattr(tri, f.name)
        if isinstance(a, np.ndarray) and a.ndim >= 1 and a.shape[-1] == n:
            changes[f.name] = a.take(sel, axis=-1)
    return replace(tri, **changes)


@dataclass
class FogCulled:
    """The fog-culled part of one render: its coverage per band of sample rows (``fill``)."""

    colour: np.ndarray  # (4,) float32 RGBA written to the covered samples (the fog colour, alpha 1)
    width: int  # samples per row
    # the outline: (E,) int64 lower and upper end points (y0 < y1), the first and last sample row
    # it crosses, and its signed multiplicity (float64) as a winding number step
    x0: np.ndarray
    y0: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    j0: np.ndarray
    j1: np.ndarray
    weight: np.ndarray
    bits: int
    loose: raster_mod.RasterTriangles | None  # culled triangles covered by the rasterizer's fragments
    far_key: float
    near: float  # fog distance of the nearest culled point: surfaces nearer than that keep their face
    fog: object
    cam: object
    geometry: object
    triangles: int  # culled raster triangles
    nearer: np.ndarray | None = None  # (F,) bool: the face lies wholly nearer than ``near`` (``_nearer_faces``)

    def coverage(self, row0: int, row1: int) -> np.ndarray:
        """(rows, width) bool: samples of rows [row0, row1) that a culled triangle covers."""
        rows, W = row1 - row0, self.width
        cover = np.zeros((rows, W), dtype=bool)
        live = np.flatnonzero((self.j0 < row1) & (self.j1 >= row0))
        if live.size:
            ja = np.maximum(self.j0.take(live), row0)
            n = np.minimum(self.j1.take(live), row1 - 1) - ja + 1
            e = np.repeat(live, n)
            j = np.repeat(ja, n) + (np.arange(e.size) - np.repeat(np.cumsum(n) - n, n))
            one = 1 << self.bits
            half = one >> 1
            x0, y0 = self.x0.take(e), self.y0.take(e)
            dy = self.y1.take(e) - y0
            yc = (2 * j + 1) * half
            # x_cross = x0 + dx (yc - y0) / dy = N / dy; the centres (2i + 1) half < N / dy, i >= 0, number
            # floor((q + 1) / 2) with q = floor((N - 1) / (half dy)) (all exact in int64: |N| < 2^57)
            num = x0 * dy + (self.x1.take(e) - x0) * (yc - y0)
            q = (num - 1) // (half * dy)
            k = np.clip((q + 1) // 2, 0, W)
            w = self.weight.take(e)
            base = (j - row0) * (W + 1)
            steps = np.bincount(np.concatenate([base, base + k]), weights=np.concatenate([w, -w]),
                                minlength=rows * (W + 1))
            wn = np.cumsum(steps.reshape(rows, W + 1), axis=1)  # small integers: exact in float64
            cover |= wn[:, :W] != 0
        if self.loose is not None and self.loose.count:
            stride = W + raster_mod.TILE
            buf = np.zeros((rows + raster_mod.TILE) * stride, dtype=bool)
            for kx, ky, t, ox, oy in raster_mod.tiles(self.loose, row0, row1):
                for pix, _tf, _key in raster_mod.fragments(self.loose, kx, ky, t, ox, oy, stride, row0, self.far_key):
                    buf[pix] = True
            cover |= buf.reshape(-1, stride)[:rows, :W]
        return cover

    def fill(self, out: np.ndarray, ids: np.ndarray, row0: int, face: np.ndarray | None = None) -> int:
        """Give the fog colour to the samples of ``out`` ((rows, W, 4), rows from ``row0``) that a
        culled mesh covers and nothing else was drawn on (``ids`` < 0); mark ``face`` there and
        where the drawn surface may lie behind a culled mesh. Returns the samples it covered."""
        rows = ids.shape[0]
        cover = self.coverage(row0, row0 + rows)
        new = np.flatnonzero(cover & (ids < 0))
        pixel = np.dtype((np.void, 16))  # an RGBA float32 sample as one item: one 16-byte scatter
        out.reshape(-1, 4).view(pixel).reshape(-1)[new] = self.colour.view(pixel)[0]
        if face is not None:
            face.reshape(-1)[new] = FOGGED
            both = np.flatnonzero(cover & (ids >= 0))
            flat = face.reshape(-1)
            if both.size and self.nearer is not None:  # faces wholly nearer than every culled point keep their id
                both = both[~self.nearer.take(flat.take(both))]
            if both.size:
                deep = ~(self._fog_distance(flat.take(both), both, row0) < self.near * (1.0 - NEAR_MARGIN))  # NaN: deep
                flat[both[deep]] = FOGGED
        return int(new.size)

    def _fog_distance(self, f: np.ndarray, sample: np.ndarray, row0: int) -> np.ndarray:
        """Fog distance (float64) of each sample's hit on the plane of its face ``f``."""
        g, cam = self.geometry, self.cam
        py, px = np.divmod(sample, self.width)
        o_rel, d_rel = cam.rays_from_raster(px + 0.5, py + (row0 + 0.5), np.float64)
        n = g.face_normal.take(f, axis=0).T
        v0 = (g.positions.take(g.triangles[:, 0].take(f), axis=0) - cam.eye).T
        origin = np.zeros_like(v0) if o_rel is None else o_rel
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (n * (v0 - origin)).sum(0) / (n * d_rel).sum(0)
        hit = origin + d_rel * t
        if self.fog.distance == "depth":
            return np.abs(cam.forward @ hit)
        return np.sqrt((hit * hit).sum(0))


def _nearer_faces(geometry, fog, cam, near: float) -> np.ndarray:
    """(F,) bool: faces whose three corners lie nearer than ``near`` in the fog's distance. The
    distance (|z| or the distance to the eye) is convex, so every point of such a face is nearer
    too, and no culled point can lie in front of it: its samples keep their face id."""
    p = geometry.positions - cam.eye
    d = np.abs(p @ cam.forward) if fog.distance == "depth" else np.sqrt((p * p).sum(1))
    far = d.take(geometry.triangles).max(axis=1)
    return far < near * (1.0 - NEAR_MARGIN)


class Topology:
    """The edges of the fog-culled meshes, kept with the geometry (``Renderer``) and filled the
    first time a mesh is culled: per face and corner k the id of the edge from corner k to
    corner k + 1 and its sign (+1 when it runs from the lower vertex id to the higher), and each
    edge's two vertices, lower id first."""

    def __init__(self, geometry):
        self.geometry = geometry
        self.done: set[int] = set()
        self.edge = None  # (F, 3) int64 edge ids (valid for the meshes in ``done``)
        self.sign = None  # (F, 3) int8
        self.lo = np.zeros(0, np.int64)
        self.hi = np.zeros(0, np.int64)

    def add(self, meshes, offsets) -> None:
        g = self.geometry
        if self.edge is None:
            self.edge = np.zeros((g.face_count, 3), dtype=np.int64)
            self.sign = np.zeros((g.face_count, 3), dtype=np.int8)
        nv = np.int64(g.positions.shape[0])
        for m in meshes:
            if m in self.done:
                continue
            f0, f1 = int(offsets[m]), int(offsets[m + 1])
            a = g.triangles[f0:f1]
            b = a[:, [1, 2, 0]]
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            keys, inv = np.unique((lo * nv + hi).ravel(), return_inverse=True)
            self.edge[f0:f1] = inv.reshape(-1, 3) + self.lo.size
            self.sign[f0:f1] = np.where(a < b, 1, -1)
            self.lo = np.concatenate([self.lo, keys // nv])
            self.hi = np.concatenate([self.hi, keys % nv])
            self.done.add(m)

    def outline(self, faces: np.ndarray, swapped: np.ndarray):
        """(lo, hi, net): the edges left of the positively oriented triangles of ``faces`` (the
        rasterizer's ``swapped`` reverses all three) once the edges run both ways cancel: vertex
        ids and the net number of runs from lo to hi."""
        w = self.sign.take(faces, axis=0) * np.where(swapped, -1.0, 1.0)[:, None]
        net = np.bincount(self.edge.take(faces, axis=0).ravel(), weights=w.ravel(), minlength=self.lo.size)
        keep = np.flatnonzero(net != 0)
        return self.lo.take(keep), self.hi.take(keep), net.take(keep)


def outline_mask(geometry, plan, cam) -> np.ndarray | None:
    """(F,) bool: the faces whose coverage the outline gives (``visible_set(outline=...)``): those of
    the fog-culled meshes that cannot reach past the far plane; None without fog-culled meshes.
    A mesh that may reach the far plane has fragments dropped there, which only the
    rasterizer's own test reproduces: its triangles stay in the raster batch, as do the
    clipper's, and are covered by the rasterizer (``FogCulled.loose``)."""
    if not plan.fog_culled:
        return None
    ok = np.zeros(len(geometry.source_normals), dtype=bool)
    for cm in plan.fog_cull.meshes:
        ok[cm.index] = cm.depth_max < cam.far * (1.0 - FAR_MARGIN)
    return ok.take(geometry.mesh_of_face)


def split(visible, geometry, scene, plan, cam, clamp: bool, topology: Topology | None = None):
    """(the visible set without the fog-culled triangles, their ``FogCulled``), or (visible, None)
    when none of the plan's culled meshes drew a triangle. ``visible`` comes from
    ``visible_set(outline=outline_mask(...))``; ``topology``: the geometry's ``Topology``, kept
    between renders."""
    fc = plan.fog_cull
    counts = np.array([n.shape[0] for n in geometry.source_normals], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    culled_mesh = np.zeros(counts.size, dtype=bool)
    culled_mesh[list(plan.fog_culled)] = True
    tri = visible.raster
    is_culled = culled_mesh.take(geometry.mesh_of_face.take(visible.source_face.take(tri.index)))
    loose = np.flatnonzero(is_culled)  # clipped, or of a mesh that may reach the far plane
    faces = visible.outline_faces if visible.outline_faces is not None else np.zeros(0, np.int64)
    if loose.size == 0 and faces.size == 0:
        return visible, None
    kept = visible if loose.size == 0 else replace(visible, raster=_subset(tri, np.flatnonzero(~is_culled)))
    topology = Topology(geometry) if topology is None else topology
    topology.add(plan.fog_culled, offsets)
    lo, hi, m = topology.outline(faces, visible.outline_swapped)
    X, Y = visible.vertex_xy
    xa, ya, xb, yb = X.take(lo), Y.take(lo), X.take(hi), Y.take(hi)
    side = np.flatnonzero(ya != yb)  # horizontal edges cross no row
    xa, ya, xb, yb, m = xa.take(side), ya.take(side), xb.take(side), yb.take(side), m.take(side)
    up = ya < yb
    x0, y0 = np.where(up, xa, xb), np.where(up, ya, yb)
    x1, y1 = np.where(up, xb, xa), np.where(up, yb, ya)
    one = 1 << tri.bits
    half = one >> 1
    j0 = -((half - y0) // one)  # first row whose centre (2j + 1) half >= y0
    j1 = (y1 - 1 - half) // one  # last row whose centre < y1
    colour = np.append(np.asarray(scene.fog.color, dtype=np.float32), np.float32(1.0))
    if clamp:
        colour[:3] = np.clip(colour[:3], 0.0, 1.0)
    fogged = FogCulled(colour=colour, width=cam.width, x0=x0, y0=y0, x1=x1, y1=y1, j0=j0, j1=j1,
                       weight=np.where(up, m, -m), bits=tri.bits,
                       loose=_subset(tri, loose) if loose.size else None, far_key=visible.far_key,
                       near=fc.near, fog=scene.fog, cam=cam, geometry=geometry,
                       triangles=int(faces.size + loose.size))
    return kept, fogged


def with_face_ids(fogged: FogCulled | None) -> FogCulled | None:
    """``fogged`` ready to mark face ids (spp 1): the table of faces nearer than every culled point."""
    if fogged is not None and fogged.nearer is None:
        fogged.nearer = _nearer_faces(fogged.geometry, fogged.fog, fogged.cam, fogged.near)
    return fogged
