"""Hard shadows (``RenderSettings.shadows``): exact shadow rays against the scene's triangles.

The course's model has no shadows, so this is off by default and a render without it is the
same image bit for bit. With it, each light's diffuse and specular terms at a shaded point are
multiplied by the light's visibility V in {0, 1} there (ambient and emission stay):

    I = Ke + Ia Ka + sum_l att_l spot_l (Ia_l Ka + V_l (Id_l Kd max(N.L, 0) + Is_l Ks (R.V)^n [N.L > 0]))

V_l = 0 when a triangle of the scene (any mesh, either side: triangles are two-sided to
shadow rays, as in Cycles) crosses the shadow ray: for point and spot lights the open segment
from the point to the light's position, for a directional (sun) light the ray from the point
along the direction to the light, to infinity. docs/model.md, "Shadows", has the equations.

The parts:

* ``build(geometry)`` -- a bounding volume hierarchy over the world-space triangles, made in
  numpy without a loop over triangles: a linear BVH (Lauterbach et al., "Fast BVH Construction
  on GPUs", Eurographics 2009): triangles sorted by the 63-bit Morton code of their centroid,
  ``LEAF`` consecutive triangles per leaf, a complete binary tree over the leaves in heap order
  (node i has children 2i + 1 and 2i + 2) whose boxes come bottom-up, one level at a time.
  Equal-count splits of the Morton order are spatial median splits of a quantized grid. The
  boxes are min / max of the float64 vertices, so they bound their triangles exactly.
* ``occluded(bvh, origin, direction, tmax, skip)`` -- any-hit traversal, all rays at once,
  breadth first (one numpy pass per tree level over the (ray, node) pairs whose box the ray
  crosses). Ray / box: the slab test with tmax widened by 1 + 2 gamma_3 (Ize, "Robust BVH Ray
  Traversal", JCGT 2(2), 2013), so rounding never drops a box the ray crosses. Ray / triangle:
  the watertight test of Woop, Benthin and Wald ("Watertight Ray/Triangle Intersection", JCGT
  2(1), 2013) in float64: a ray through an edge or a vertex shared by two triangles hits at least
  one of them (the edge functions of a shared edge are computed from the same sheared vertices
  in both, so they are exact negations of one another), so light never leaks through a mesh's
  seams; a degenerate triangle (det 0) is never hit; a ray in a triangle's plane never hits it.
* ``offset_origin`` -- self-intersection: the shadow ray starts off the surface, moved along
  the face's geometric normal, to the side the light is on, by a distance that scales with the
  point's magnitude, in the spirit of Waechter and Binder ("A Fast and Robust Method for
  Avoiding Self-Intersection", Ray Tracing Gems, 2019, ch. 6), who move each coordinate by a
  fixed number of ulps of itself: here ``OFFSET_ULPS`` times the point's error scale, the
  working dtype's ulp at its largest camera-relative coordinate (the point and its face's
  corners are computed camera-relative in that dtype) plus float64's at its largest world
  coordinate (the BVH's triangles are world float64). The camera-relative term keeps a float32
  render far from the origin from moving its points by world float32 ulps (0.9 units at 3e4).
  The point's own triangle is also skipped by its index, as Cycles' shadow rays skip the
  primitive they start from (its self-primitive test), so the offset needs only cover the
  neighbours and the rounding of the point.

Shading modes (shading.py): Phong tests each pixel's point; Gouraud tests each lit corner
(the vertex, offset along the geometric normal of the face that lights it), so a shadow edge is
interpolated across the faces as the corner colours are, the per-vertex lighting model's
answer; flat tests the face's shading point (centroid or, with ``flat='provoking'``, the last
vertex) once per face. Two-sided lighting flips the shading normal only; the ray still starts
on the light's side of the face's plane, and a light behind the face's plane (but in front of
its shading normal, the terminator of a smooth low-poly mesh) is seen through the mesh itself
and usually shadowed by it, as in Cycles without its shadow-terminator offsets.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

LEAF = 4  # triangles per leaf
OFFSET_ULPS = 256.0  # Waechter and Binder's int_scale: ulps of the point's magnitude
_GAMMA3 = 3 * 2.0 ** -53 / (1 - 3 * 2.0 ** -53)  # Pharr et al., PBRT 3rd ed., 3.9.1
_BOX_WIDEN = 1 + 2 * _GAMMA3
_EPS64 = float(np.finfo(np.float64).eps)
RAY_CHUNK = 1 << 14  # rays traversed together: bounds the (ray, node) pair arrays


@dataclass(frozen=True)
class BVH:
    """A complete binary tree in heap order: ``lo`` / ``hi`` (nodes, 3) float64 boxes, the
    leaves the last ``leaves`` nodes; leaf j holds triangles ``order[j LEAF:(j + 1) LEAF]``
    (-1: padding). ``v0, v1, v2`` (F, 3) float64 world vertices by face index."""

    lo: np.ndarray
    hi: np.ndarray
    order: np.ndarray
    leaves: int
    depth: int
    v0: np.ndarray
    v1: np.ndarray
    v2: np.ndarray
    filled: np.ndarray  # (nodes,) bool: the node holds a triangle (padding subtrees: False)
    seconds: float = 0.0

    @property
    def lo_c(self) -> np.ndarray:
        """(3, nodes) the boxes' lower corners, channels first (made once)."""
        return self._channels()[0]

    @property
    def hi_c(self) -> np.ndarray:
        return self._channels()[1]

    def _channels(self):
        c = self.__dict__.get("_c")
        if c is None:
            c = (np.ascontiguousarray(self.lo.T), np.ascontiguousarray(self.hi.T))
            object.__setattr__(self, "_c", c)
        return c

    @property
    def triangles(self) -> int:
        return int(self.v0.shape[0])


def _spread_bits(x: np.ndarray) -> np.ndarray:
    """The 21 low bits of ``x`` (uint64) moved to every third bit (Morton interleave)."""
    x = x & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def morton_codes(points: np.ndarray) -> np.ndarray:
    """(n,) uint64 63-bit Morton codes of (n, 3) points quantized to 2^21 cells per axis of
    their bounding box."""
    if points.shape[0] == 0:
        return np.zeros(0, dtype=np.uint64)
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        q = np.clip((points - lo) / span * 2097151.0, 0.0, 2097151.0)
    q = np.nan_to_num(q).astype(np.uint64)
    return _spread_bits(q[:, 0]) | (_spread_bits(q[:, 1]) << np.uint64(1)) | (_spread_bits(q[:, 2]) << np.uint64(2))


def build(geometry) -> BVH:
    """The BVH of ``geometry``'s triangles (phong_core.geometry.Geometry, world float64)."""
    t0 = time.perf_counter()
    P, T = geometry.positions, geometry.triangles
    v0, v1, v2 = P.take(T[:, 0], axis=0), P.take(T[:, 1], axis=0), P.take(T[:, 2], axis=0)
    F = T.shape[0]
    tlo = np.minimum(np.minimum(v0, v1), v2)
    thi = np.maximum(np.maximum(v0, v1), v2)
    with np.errstate(over="ignore", invalid="ignore"):
        centre = 0.5 * tlo + 0.5 * thi
    order = np.argsort(morton_codes(centre), kind="stable")
    leaves = 1
    while leaves * LEAF < F:
        leaves *= 2
    depth = leaves.bit_length() - 1
    slots = np.full(leaves * LEAF, -1, dtype=np.int64)
    slots[:F] = order
    # leaf boxes: min / max over each leaf's triangles (padding: an empty box, +inf / -inf)
    pad_lo = np.vstack([tlo, np.full((1, 3), np.inf)])
    pad_hi = np.vstack([thi, np.full((1, 3), -np.inf)])
    lo_leaf = pad_lo.take(slots, axis=0).reshape(leaves, LEAF, 3).min(axis=1)
    hi_leaf = pad_hi.take(slots, axis=0).reshape(leaves, LEAF, 3).max(axis=1)
    nodes = 2 * leaves - 1
    lo = np.empty((nodes, 3))
    hi = np.empty((nodes, 3))
    lo[leaves - 1:], hi[leaves - 1:] = lo_leaf, hi_leaf
    first = leaves - 1
    while first > 0:  # one level up: nodes [first/2 .. first) from their children
        parent = (first - 1) // 2
        lo[parent:first] = np.minimum(lo[2 * parent + 1:2 * first:2], lo[2 * parent + 2:2 * first + 1:2])
        hi[parent:first] = np.maximum(hi[2 * parent + 1:2 * first:2], hi[2 * parent + 2:2 * first + 1:2])
        first = parent
    filled = (lo <= hi).all(axis=1)
    bvh = BVH(lo, hi, slots, leaves, depth, v0, v1, v2, filled)
    bvh.lo_c  # noqa: B018 - the channels-first boxes, part of the build
    object.__setattr__(bvh, "seconds", time.perf_counter() - t0)
    return bvh


def _ray_frame(d: np.ndarray):
    """Woop et al.'s per-ray set-up: the axes (kx, ky, kz), kz the largest |d|, kx and ky
    swapped where d[kz] < 0 (winding kept), and the shear (Sx, Sy, Sz)."""
    kz = np.abs(d).argmax(axis=1)
    kx = (kz + 1) % 3
    ky = (kx + 1) % 3
    rows = np.arange(d.shape[0])
    dz = d[rows, kz]
    swap = dz < 0
    kx, ky = np.where(swap, ky, kx), np.where(swap, kx, ky)
    with np.errstate(divide="ignore", invalid="ignore"):
        sx, sy, sz = d[rows, kx] / dz, d[rows, ky] / dz, 1.0 / dz
    return kx, ky, kz, sx, sy, sz


def _hits(bvh: BVH, o, frame, tmax, ray, tri) -> np.ndarray:
    """Watertight ray / triangle test (Woop, Benthin and Wald 2013) of the pairs (ray, tri):
    (n,) bool, a hit with 0 < t < tmax."""
    kx, ky, kz, sx, sy, sz = (a.take(ray) for a in frame)
    orig = o.take(ray, axis=0)
    idx = np.arange(ray.size)
    out = []
    for v in (bvh.v0, bvh.v1, bvh.v2):
        a = v.take(tri, axis=0) - orig
        az = a[idx, kz]
        out.append((a[idx, kx] - sx * az, a[idx, ky] - sy * az, sz * az))
    (ax, ay, az), (bx, by, bz), (cx, cy, cz) = out
    u = cx * by - cy * bx
    v = ax * cy - ay * cx
    w = bx * ay - by * ax
    inside = ~(((u < 0) | (v < 0) | (w < 0)) & ((u > 0) | (v > 0) | (w > 0)))
    det = u + v + w
    t_scaled = u * az + v * bz + w * cz
    sign = np.where(det < 0, -1.0, 1.0)
    t_s, det_a = t_scaled * sign, det * sign
    with np.errstate(invalid="ignore", over="ignore"):
        in_range = (t_s > 0) & (t_s < tmax.take(ray) * det_a)
    return inside & (det != 0) & in_range


def occluded(bvh: BVH, origin: np.ndarray, direction: np.ndarray, tmax: np.ndarray,
             skip: np.ndarray | None = None, compiled: bool = False) -> np.ndarray:
    """(n,) bool: whether a triangle other than ``skip`` (n,) crosses the ray
    origin + t direction, 0 < t < tmax ((n, 3) float64, (n,) float64; tmax may be inf).
    ``compiled``: traverse with the compiled loop (jit/shadow_kernels.py, numba), which gives
    the same answers depth first with an early exit."""
    n = origin.shape[0]
    hit = np.zeros(n, dtype=bool)
    if n == 0 or bvh.triangles == 0:
        return hit
    if compiled:
        from . import jit  # noqa: PLC0415

        jit.loaded()  # numba with the project's threading layers, or a clear error
        from .jit import shadow_kernels  # noqa: PLC0415 - imports numba

        sk = np.full(n, -1, dtype=np.int64) if skip is None else np.ascontiguousarray(skip, dtype=np.int64)
        shadow_kernels.occluded(bvh.lo, bvh.hi, bvh.filled, bvh.order, bvh.v0, bvh.v1, bvh.v2, bvh.leaves, bvh.depth,
                                LEAF, _BOX_WIDEN, np.ascontiguousarray(origin, dtype=np.float64),
                                np.ascontiguousarray(direction, dtype=np.float64),
                                np.ascontiguousarray(tmax, dtype=np.float64), sk, hit)
        return hit
    for s in range(0, n, RAY_CHUNK):
        e = min(n, s + RAY_CHUNK)
        hit[s:e] = _occluded_chunk(bvh, origin[s:e], direction[s:e], tmax[s:e],
                                   None if skip is None else skip[s:e])
    return hit


def _occluded_chunk(bvh, o, d, tmax, skip):
    n = o.shape[0]
    hit = np.zeros(n, dtype=bool)
    frame = _ray_frame(d)
    with np.errstate(divide="ignore"):
        inv = 1.0 / d
    oc, ic = o.T.copy(), inv.T.copy()  # channels first: 1-D gathers, no reductions over a short axis
    ray = np.arange(n)
    node = np.zeros(n, dtype=np.int64)
    for level in range(bvh.depth + 1):
        near = np.zeros(ray.size)
        far = tmax.take(ray)
        for k in range(3):
            ok, ik = oc[k].take(ray), ic[k].take(ray)
            with np.errstate(invalid="ignore"):  # (lo - o) * inf with lo == o: NaN (below)
                t0 = (bvh.lo_c[k].take(node) - ok) * ik
                t1 = (bvh.hi_c[k].take(node) - ok) * ik
            t_in, t_out = np.minimum(t0, t1), np.maximum(t0, t1)
            flat = np.isnan(t_in)  # a ray parallel to a slab, in its boundary plane: the whole line
            if flat.any():
                t_in[flat], t_out[flat] = -np.inf, np.inf
            np.maximum(near, t_in, out=near)
            np.minimum(far, t_out * _BOX_WIDEN, out=far)
        keep = (near <= far) & bvh.filled.take(node)
        ray, node = ray[keep], node[keep]
        if level < bvh.depth:
            ray = np.repeat(ray, 2)
            node = np.repeat(2 * node + 1, 2)
            node[1::2] += 1
    # leaves: (ray, triangle) pairs
    leaf = node - (bvh.leaves - 1)
    ray = np.repeat(ray, LEAF)
    tri = bvh.order.take((leaf[:, None] * LEAF + np.arange(LEAF)).ravel())
    ok = tri >= 0
    if skip is not None:
        ok &= tri != skip.take(ray)
    ray, tri = ray[ok], tri[ok]
    if ray.size:
        h = _hits(bvh, o, frame, tmax, ray, tri)
        hit[ray[h]] = True
    return hit


def offset_origin(p_world: np.ndarray, p_rel: np.ndarray, ng: np.ndarray, toward: np.ndarray, dtype) -> np.ndarray:
    """Shadow-ray origins (n, 3) float64: the points ``p_world`` moved along their face's unit
    geometric normal ``ng`` (n, 3), to the side of ``toward`` (n, 3, the direction to the
    light), by OFFSET_ULPS ulps of the point's error scale: the working ``dtype``'s at its
    largest camera-relative coordinate (where it was computed, and where its face's corners
    were rounded) plus float64's at its largest world coordinate (where the triangles are).
    A zero normal (a degenerate face): along ``toward``."""
    eps = float(np.finfo(dtype).eps)
    scale = eps * np.abs(p_rel).max(axis=1) + _EPS64 * np.abs(p_world).max(axis=1)
    dist = OFFSET_ULPS * np.maximum(scale, 1e-290)
    side = (ng * toward).sum(axis=1)
    n = np.where((side < 0)[:, None], -ng, ng)
    flat = ~(ng != 0).any(axis=1)
    if flat.any():
        t = toward[flat]
        n[flat] = t / np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
    return p_world + n * dist[:, None]


class ShadowRays:
    """The shadow test of one render: ``visible(light, P, ng, faces)`` -> (n,) bool for
    points P (3, n) camera-relative in the working dtype on faces ``faces`` (n,) (flattened
    geometry indices) of unit geometric normals ng (3, n)."""

    def __init__(self, bvh: BVH, eye: np.ndarray, dtype, compiled: bool = False):
        self.bvh, self.eye, self.dtype = bvh, np.asarray(eye, dtype=np.float64), dtype
        self.compiled = compiled  # traverse with the compiled loop (the same answers)
        self.rays = 0  # shadow rays cast (the bands add to it from their threads)
        self._lock = threading.Lock()

    def visible(self, light, P, ng, faces, need=None) -> np.ndarray:
        """``need`` (n,) bool or None: the points whose answer matters (the others, where the
        light's terms are zero anyway, get True without a ray)."""
        if need is not None and not need.all():
            out = np.ones(np.shape(P)[1], dtype=bool)
            sel = np.flatnonzero(need)
            if sel.size:
                ng_sel = ng[:, sel] if np.shape(ng)[1:] == np.shape(P)[1:] else ng
                out[sel] = self.visible(light, np.take(P, sel, axis=1), ng_sel,
                                        np.broadcast_to(faces, need.shape)[sel])
            return out
        p_rel = np.asarray(P, dtype=np.float64).T
        p_world = p_rel + self.eye
        ng64 = np.broadcast_to(np.asarray(ng, dtype=np.float64).T, p_rel.shape)
        n = p_rel.shape[0]
        if light.kind == "directional":
            toward = np.broadcast_to(light.to_light_world.astype(np.float64).T, (n, 3))
            o = offset_origin(p_world, p_rel, ng64, toward, self.dtype)
            d = np.ascontiguousarray(toward)
            tmax = np.full(n, np.inf)
        else:
            lp = light.p_rel.astype(np.float64).T + self.eye  # the light's world position
            toward = lp - p_world
            o = offset_origin(p_world, p_rel, ng64, toward, self.dtype)
            d = lp - o  # the segment from the moved origin to the light: 0 < t < 1
            tmax = np.ones(n)
        with self._lock:
            self.rays += n
        skip = np.broadcast_to(np.asarray(faces, dtype=np.int64), (n,))
        return ~occluded(self.bvh, o, d, tmax, skip, self.compiled)
