"""Rasterization: exact fixed-point coverage and a z-buffer, vectorized over triangles.

Vertices are snapped to a grid of 2^-S pixel (S adapts to the image so every edge function
is an integer below 2^57, see ``subpixel_bits``). An edge function E(p) = A x + B y + C is
then exact, so two triangles sharing an edge compute exactly opposite values and the fill
rule decides every pixel centre the same way from both sides: a centre on an edge belongs to
the triangle that the point p + (eps, eps^2) falls into (equivalently: A > 0, or A == 0 and
B > 0). That rule is a fixed infinitesimal perturbation, so it also covers the pixel at a
shared vertex exactly once, whatever the fan around it.

The hot loop evaluates edge functions on small tiles of candidate pixels with broadcasting
(no Python loop per triangle): each triangle's pixel bounding box picks a tile shape
(kx, ky) from ``LEVELS``; boxes larger than 16 pixels are cut into 16 x 16 tiles. Inside a
tile the arithmetic is float64 on integer values; it is exact wherever the result is small
enough to matter for the sign (|E| < 2^53), and sign-correct elsewhere. Large tiles are
first classified in 4 x 4 cells with exact int64 bounds of E (a cell outside an edge is
dropped, one inside all three needs no per-pixel test; ``fragments`` explains why this
agrees exactly with the per-pixel float64 test), and the float64 values of the remaining
pixels are computed with the same operations as for the whole tile, so the cells change
the speed, not a single bit of E or of the depth key.

Depth: each raster vertex carries a key that is affine in raster space (-1/w for perspective,
view depth for orthographic); smaller is nearer. Ties in depth go to the higher triangle
index, so the result does not depend on the order in which tiles are processed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEVELS = np.array([1, 2, 3, 4, 6, 8, 12, 16])
TILE = 16
CHUNK = 1 << 16  # candidate pixels per vectorized step: bounds memory, temporaries stay in cache
SUB = 4  # side of the cells that tiles are classified in (trivial accept / reject)
COORD_BITS = 27  # |fixed-point coordinate| < 2^27 keeps A*x + B*y + C below 2^57


def subpixel_bits(width: int, height: int, guard: float) -> int:
    """Fractional bits S so that raster coordinates inside the guard band fit in 2^27."""
    extent = 0.5 * (guard + 1.0) * max(width, height) + 1.0  # |raster coordinate| bound
    s = COORD_BITS - int(np.ceil(np.log2(extent)))
    if s < 4:
        raise ValueError(f"image {width}x{height} is too large for exact rasterization")
    return min(s, 16)


@dataclass(frozen=True)
class RasterTriangles:
    """Triangles in raster space, oriented so that their signed area is positive.

    Per-vertex and per-edge arrays are (3, T): row e is vertex e or the edge opposite it. The
    snapped corners themselves are not kept: the edge functions and depth keys are all that
    coverage and depth need."""

    key: np.ndarray  # (3, T) float64 depth key per vertex (smaller = nearer)
    A: np.ndarray  # (3, T) int64 edge coefficients: E_e = A x + B y + C, edge e opposite vertex e
    B: np.ndarray
    C: np.ndarray
    bias: np.ndarray  # (3, T) float64: 0.5 where a centre exactly on edge e belongs here, else 0
    area2: np.ndarray  # (T,) float64 twice the area in fixed-point units (> 0)
    bbox: np.ndarray  # (4, T) int64 inclusive pixel box x0, x1, y0, y1 (clamped to the image)
    index: np.ndarray  # (T,) int64 caller's id of each triangle
    swapped: np.ndarray  # (T,) bool: vertices 1 and 2 were exchanged to orient the triangle
    front: np.ndarray  # (T,) bool: counter-clockwise in NDC (OpenGL's GL_CCW front face)
    bits: int

    @property
    def count(self) -> int:
        return int(self.index.shape[0])


def snap(v: np.ndarray, bits: int) -> np.ndarray:
    """Raster coordinates -> fixed point (round to nearest 2^-bits pixel)."""
    return np.rint(v * float(1 << bits)).astype(np.int64)


def _area(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Twice the signed area of snapped triangles X, Y (3, T), exact in int64."""
    return (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])


def _kept(area: np.ndarray, front: np.ndarray, cull: str) -> np.ndarray:
    keep = area != 0
    if cull == "back":
        keep &= front
    elif cull == "front":
        keep &= ~front
    return keep


def orientation(X: np.ndarray, Y: np.ndarray, cull: str = "none") -> tuple[np.ndarray, np.ndarray]:
    """(keep, swapped) (T,) bool of snapped triangles X, Y (3, T), as ``setup`` decides them:
    which it keeps (not degenerate, not culled) and which it orients by exchanging vertices 1
    and 2 (fog culling's outline, which needs no edge functions)."""
    area = _area(X, Y)
    front = area < 0
    return _kept(area, front, cull), front


def setup(X: np.ndarray, Y: np.ndarray, key: np.ndarray, index: np.ndarray, width: int, height: int,
          bits: int, cull: str = "none", own: bool = False) -> RasterTriangles:
    """Orient and box snapped triangles: X, Y (3, T) fixed point, key (3, T).

    ``cull``: 'none', 'back' (drop clockwise-in-NDC triangles) or 'front'. Degenerate
    triangles (zero area after snapping) cover no pixel centre and are dropped. ``own=True``:
    X, Y and key are the caller's fresh arrays, dropped triangles are squeezed out and
    vertices exchanged in place (no (3, T) copies; the records then hold views of them).
    """
    one = 1 << bits
    area = _area(X, Y)
    front = area < 0  # raster y points down, so CCW in NDC is negative here
    keep = _kept(area, front, cull)
    if not keep.all():
        sel = np.flatnonzero(keep)
        index, area, front = index[sel], area[sel], front[sel]
        if own:  # the corners only serve the set-up below: squeezed in place (views); the keys, kept, compact
            for a in (X, Y):
                for e in range(3):
                    a[e, :sel.size] = a[e].take(sel)
            X, Y, key = X[:, :sel.size], Y[:, :sel.size], key.take(sel, axis=1)
        else:
            X, Y, key = X.take(sel, axis=1), Y.take(sel, axis=1), key.take(sel, axis=1)
            own = True
    swapped = front
    if swapped.any():  # exchange vertices 1 and 2 of negatively oriented triangles
        if own:
            for a in (X, Y, key):
                row1 = a[1].copy()
                np.copyto(a[1], a[2], where=swapped)
                np.copyto(a[2], row1, where=swapped)
        else:
            X = np.stack([X[0], np.where(swapped, X[2], X[1]), np.where(swapped, X[1], X[2])])
            Y = np.stack([Y[0], np.where(swapped, Y[2], Y[1]), np.where(swapped, Y[1], Y[2])])
            key = np.stack([key[0], np.where(swapped, key[2], key[1]), np.where(swapped, key[1], key[2])])
    area = np.abs(area)
    # Edge e goes from vertex a = e+1 to vertex b = e+2; E_e(p) > 0 inside. A row at a time
    # (with millions of triangles every fresh (3, T) temporary costs page faults); the
    # integers are exact, so -(A xa + B ya) is the same whatever the order.
    A, B, C = np.empty_like(X), np.empty_like(X), np.empty_like(X)
    for e in range(3):
        a, b = (e + 1) % 3, (e + 2) % 3
        np.subtract(Y[a], Y[b], out=A[e])  # ya - yb
        np.subtract(X[b], X[a], out=B[e])  # xb - xa
        np.multiply(A[e], X[a], out=C[e])
        C[e] += B[e] * Y[a]
        np.negative(C[e], out=C[e])
    bias = np.where((A > 0) | ((A == 0) & (B > 0)), 0.5, 0.0)
    half = one >> 1
    # pixel i is a candidate when i + 0.5 lies in [min, max]
    bbox = np.stack([
        np.maximum(-((half - X.min(axis=0)) // one), 0),  # ceil((min - half) / one)
        np.minimum((X.max(axis=0) - half) // one, width - 1),
        np.maximum(-((half - Y.min(axis=0)) // one), 0),
        np.minimum((Y.max(axis=0) - half) // one, height - 1),
    ])
    return RasterTriangles(key=key.astype(np.float64, copy=False), A=A, B=B, C=C, bias=bias,
                           area2=area.astype(np.float64), bbox=bbox, index=index, swapped=swapped,
                           front=front, bits=bits)


_LEVEL_OF = np.searchsorted(LEVELS, np.arange(TILE + 1))  # box side n -> smallest level >= n
_CLASS_OF = (_LEVEL_OF[:, None] * len(LEVELS) + _LEVEL_OF).astype(np.uint8).ravel()  # [w * 17 + h]


def tiles(tri: RasterTriangles, row0: int, row1: int):
    """Tiles covering each triangle's box within rows [row0, row1).

    Yields (kx, ky, t, ox, oy): triangles t (into ``tri``) and tile origins, grouped by tile
    shape. Boxes over TILE pixels on a side become TILE x TILE tiles.
    """
    b = tri.bbox
    y0 = np.maximum(b[2], row0)
    y1 = np.minimum(b[3], row1 - 1)
    t = np.flatnonzero((b[0] <= b[1]) & (y0 <= y1))
    x0, y0 = b[0].take(t), y0.take(t)
    w = b[1].take(t) - x0 + 1
    h = y1.take(t) - y0 + 1
    small = (w <= TILE) & (h <= TILE)
    s = np.flatnonzero(small)
    cls = _CLASS_OF.take(w.take(s) * (TILE + 1) + h.take(s))
    count = np.bincount(cls, minlength=len(LEVELS) ** 2)
    s = s.take(np.argsort(cls, kind="stable"))  # small boxes grouped by class (radix sort)
    ts, ox, oy = t.take(s), x0.take(s), y0.take(s)
    big = np.flatnonzero(~small)
    if big.size:  # TILE x TILE tiles, appended to the last class
        tb, bx0, by0 = t.take(big), x0.take(big), y0.take(big)
        ntx = (w.take(big) + TILE - 1) // TILE
        nty = (h.take(big) + TILE - 1) // TILE
        n = ntx * nty
        rep = np.repeat(np.arange(tb.size), n)
        local = np.arange(rep.size) - np.repeat(np.cumsum(n) - n, n)
        ty, tx = np.divmod(local, ntx.take(rep))
        ts = np.concatenate([ts, tb.take(rep)])
        ox = np.concatenate([ox, bx0.take(rep) + tx * TILE])
        oy = np.concatenate([oy, by0.take(rep) + ty * TILE])
        count[-1] += rep.size
    hi = 0
    for c in np.flatnonzero(count):
        lo, hi = hi, hi + int(count[c])
        kx, ky = int(LEVELS[c // len(LEVELS)]), int(LEVELS[c % len(LEVELS)])
        cw, ch = _cell_shape(kx, ky)
        cells = (kx // cw) * (ky // ch)
        # CHUNK candidate pixels per step, or CHUNK cells where tiles are classified in cells
        # (fragments() then cuts the surviving cells into steps of CHUNK pixels).
        step = max(1, CHUNK // (cells if cells > 1 else kx * ky))
        for s in range(lo, hi, step):
            e = min(hi, s + step)
            yield kx, ky, ts[s:e], ox[s:e], oy[s:e]


_TEMPLATE_CACHE: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _template(w: int, h: int, stride: int):
    """Offsets inside a w x h cell: x (w, 1), y (h, 1) and buffer offsets (h, w, 1)."""
    tpl = _TEMPLATE_CACHE.get((w, h, stride))
    if tpl is None:
        dx, dy = np.arange(w, dtype=np.int64), np.arange(h, dtype=np.int64)
        tpl = (dx[:, None], dy[:, None], (dy[:, None] * stride + dx)[:, :, None])
        _TEMPLATE_CACHE[(w, h, stride)] = tpl
    return tpl


def _cell_shape(kx: int, ky: int) -> tuple[int, int]:
    """Cells (classified as a whole) that a kx x ky tile is cut into: SUB x SUB where it divides."""
    return (SUB if kx % SUB == 0 else kx), (SUB if ky % SUB == 0 else ky)


def fragments(tri: RasterTriangles, kx: int, ky: int, t: np.ndarray, ox: np.ndarray, oy: np.ndarray,
              stride: int, row0: int = 0, far_key: float | None = np.inf):
    """Covered pixel centres of one tile group: yields blocks (pix, tf, key).

    ``pix = (py - row0) * stride + px`` is the buffer index of each fragment, ``tf`` its
    triangle (into ``tri``) and ``key`` its depth key; fragments with key > far_key are left
    out (``far_key=None``: no depth, key is None). The order within and across blocks is
    unspecified; every covered (triangle, pixel centre) pair appears exactly once.

    Tile sides that are multiples of SUB are cut into SUB-pixel cells (``_cell_shape``).
    When that makes more than one cell, each cell is classified from the exact int64
    extremes of the three edge functions over its pixel centres (found at the cell's corner
    pixels): outside one edge -> dropped; inside all three -> all its pixels are fragments,
    no per-pixel test; otherwise each pixel is tested. Other tiles are tested pixel by pixel.

    Why the classification agrees exactly with the per-pixel float64 test ``E > 0``
    (E = (e0 + A*one*dx) + B*one*dy, e0 = float(I0) + bias, I0 the exact integer E at the
    tile's first pixel centre): |A|, |B| < 2^28 and one <= 2^16, so the steps A*one*dx and
    B*one*dy (dx, dy < 16) are exact integers below 2^48. If |I0| < 2^51 every intermediate
    is a multiple of 1/2 below 2^52, so the float E equals I0 + steps + bias exactly. If
    |I0| >= 2^51 the true value exceeds 2^50 in magnitude while the four roundings (each at
    most half an ulp of a number below 2^58, i.e. <= 32) cannot reach it, so the sign is
    right. Hence ``E > 0`` <=> the exact integer E_int >= thr (thr = 0 where the bias
    makes a centre on the edge inside, else 1), and the extremes of E_int over a cell decide
    all of its pixels.
    """
    one = 1 << tri.bits
    half = one >> 1
    # Per tile and edge (3, n): exact E at the tile's first pixel centre, the same as float64
    # with the tie bias, and the exact steps per pixel. take() is much faster than A[:, t].
    A, B = tri.A.take(t, axis=1), tri.B.take(t, axis=1)
    I0 = A * ((2 * ox + 1) * half) + B * ((2 * oy + 1) * half) + tri.C.take(t, axis=1)
    bias = tri.bias.take(t, axis=1)
    e0 = I0.astype(np.float64) + bias
    A1, B1 = A * one, B * one
    base = (oy - row0) * stride + ox
    cw, ch = _cell_shape(kx, ky)
    mx, my = kx // cw, ky // ch
    if mx * my == 1:
        yield _cells(tri, True, cw, ch, t, e0, A1, B1, 0, 0, base, stride, far_key)
        return
    # slack = E_int - thr at each cell's first pixel (my, mx, n); the cell is outside edge e
    # when even its largest slack is negative, inside when its smallest one is >= 0.
    cx = (np.arange(mx, dtype=np.int64) * cw)[:, None]
    cy = (np.arange(my, dtype=np.int64) * ch)[:, None, None]
    slack0 = I0 - (bias == 0)
    rise = np.maximum(A1, 0) * (cw - 1) + np.maximum(B1, 0) * (ch - 1)  # max - first, (3, n)
    fall = np.minimum(A1, 0) * (cw - 1) + np.minimum(B1, 0) * (ch - 1)  # min - first (<= 0)
    reject = accept = None
    for e in range(3):
        s = (slack0[e] + A1[e] * cx) + B1[e] * cy
        r, a = s < -rise[e], s >= -fall[e]
        reject = r if reject is None else reject | r
        accept = a if accept is None else accept & a
    n = t.size
    step = max(1, CHUNK // (cw * ch))
    for test, cells in ((False, np.flatnonzero(accept)), (True, np.flatnonzero(~(reject | accept)))):
        for s in range(0, cells.size, step):
            sel = cells[s:s + step]
            q = sel // n  # cell q = iy * mx + ix of tile j
            j = sel - q * n
            iy = q // mx
            offx, offy = (q - iy * mx) * cw, iy * ch
            yield _cells(tri, test, cw, ch, t.take(j), e0.take(j, axis=1), A1.take(j, axis=1),
                         B1.take(j, axis=1), offx, offy, base.take(j) + offy * stride + offx, stride,
                         far_key)


def _cells(tri, test, cw, ch, tj, e0, A1, B1, offx, offy, base, stride, far_key):
    """Fragments (pix, tf, key) of m cells of cw x ch pixels at offset (offx, offy) in their
    tile; e0, A1, B1 (3, m) are the tile's edge data, ``base`` the cells' first pixel index.

    The float64 edge values use exactly the operations of the per-tile formula
    E = (e0 + A*one*dx) + B*one*dy (dx, dy from the tile's first pixel; both products are
    exact), so E and the depth key do not depend on how the tile is cut. The layout
    (ch, cw, m) keeps the long axis innermost, and e0 + A*one*dx depends on x only.
    """
    dx, dy, off = _template(cw, ch, stride)
    E = []
    for e in range(3):
        R = e0[e] + A1[e].astype(np.float64) * (offx + dx)  # (cw, m)
        E.append(R[None] + (B1[e].astype(np.float64) * (offy + dy))[:, None])  # (ch, cw, m)
    if test:
        mask = E[0] > 0
        mask &= E[1] > 0
        mask &= E[2] > 0
        sel = np.flatnonzero(mask)
        m = tj.size
        q = sel // m  # pixel q = y * cw + x of cell c
        c = sel - q * m
        pix = base.take(c) + off.ravel().take(q)
        tf = tj.take(c)
        if far_key is None:
            return pix, tf, None
        E = [x.ravel().take(sel) for x in E]
        k = tri.key.take(tj, axis=1).take(c, axis=1)
        area2 = tri.area2.take(tj).take(c)
    else:
        pix = (base + off).ravel()
        tf = np.broadcast_to(tj, (ch, cw, tj.size)).ravel()
        if far_key is None:
            return pix, tf, None
        k = tri.key.take(tj, axis=1)
        area2 = tri.area2.take(tj)
    key = E[0] * k[0]  # the reference key: ((E0 k0 + E1 k1) + E2 k2) / area2
    key += E[1] * k[1]
    key += E[2] * k[2]
    key /= area2
    key = key.ravel()
    ok = key <= far_key  # also drops NaN
    if not ok.all():
        sel = np.flatnonzero(ok)
        pix, tf, key = pix.take(sel), tf.take(sel), key.take(sel)
    return pix, tf, key


class DepthBuffer:
    """Nearest-key z-buffer for rows [row0, row1) with a TILE-pixel margin right and below.

    Per pixel it keeps the smallest key and, among the fragments with exactly that key, the
    highest id, whatever the order and grouping of the inserts. An untouched pixel holds key
    NaN: ``fmin`` ignores it and ``new < NaN`` is false, so a first fragment needs no reset."""

    def __init__(self, width: int, row0: int, row1: int):
        self.width, self.row0, self.row1 = width, row0, row1
        self.stride = width + TILE
        n = (row1 - row0 + TILE) * self.stride
        self.key = np.full(n, np.nan)
        self.id = np.full(n, -1, dtype=np.int64)

    def insert(self, pix, key, ids):
        """Fragments at buffer indices ``pix`` ((py - row0) * stride + px); keys not NaN."""
        old = self.key.take(pix)
        np.fmin.at(self.key, pix, key)
        new = self.key.take(pix)
        drop = np.flatnonzero(new < old)  # a nearer fragment arrived: forget the previous winner
        if drop.size:
            self.id[pix.take(drop)] = -1
        win = key == new
        if not win.all():
            sel = np.flatnonzero(win)
            pix, ids = pix.take(sel), ids.take(sel)
        np.maximum.at(self.id, pix, ids)

    def ids(self) -> np.ndarray:
        """(rows, width) winning triangle ids, -1 where nothing was drawn."""
        return self.id.reshape(-1, self.stride)[: self.row1 - self.row0, : self.width]


def rasterize(tri: RasterTriangles, width: int, height: int, far_key: float = np.inf,
              row0: int = 0, row1: int | None = None, progress=None) -> np.ndarray:
    """Visible triangle (position in ``tri``) per pixel of rows [row0, row1); -1 = empty."""
    row1 = height if row1 is None else row1
    zb = DepthBuffer(width, row0, row1)
    for kx, ky, t, ox, oy in tiles(tri, row0, row1):
        for pix, tf, key in fragments(tri, kx, ky, t, ox, oy, zb.stride, row0, far_key):
            zb.insert(pix, key, tf)
        if progress is not None:
            progress(t.size)
    return zb.ids()

