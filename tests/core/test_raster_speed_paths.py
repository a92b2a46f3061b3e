"""raster.rasterize's fast paths (cell accept / reject, per-cell float64 evaluation, the
sort-free depth buffer) give exactly the ids of a plain per-tile reference.

The reference below is the straightforward algorithm the module docstring describes, written
independently of raster's tiling, cells and DepthBuffer: per triangle, tiles at the box origin
(boxes over 16 pixels: 16 x 16 tiles from the origin), E = (e0 + A*one*dx) + B*one*dy in
float64 with e0 = float(E at the tile's first centre) + bias, a centre is covered when all
three E > 0, key = ((E0 k0 + E1 k1) + E2 k2) / area2, fragments with key > far_key are
dropped, and each pixel shows the smallest key, ties to the highest triangle index (a
lexicographic sort, no z-buffer). The scenes include triangles with coordinates near the 2^27
fixed-point limit, where |E| passes 2^53 and float64 rounds, and many exact depth ties.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import raster

from tests.core.test_raster import coverage_count

TILE = 16


def reference_fragments(tri, row0, row1, width):
    """(pix, key, id) of every covered centre in rows [row0, row1), pix = (y - row0) * width + x."""
    one = 1 << tri.bits
    half = one >> 1
    out = []
    for i in range(tri.count):
        x0, x1, y0, y1 = (int(v) for v in tri.bbox[:, i])
        y0, y1 = max(y0, row0), min(y1, row1 - 1)
        if x0 > x1 or y0 > y1:
            continue
        w, h = x1 - x0 + 1, y1 - y0 + 1
        step = TILE if (w > TILE or h > TILE) else max(w, h)
        for oy in range(y0, y1 + 1, step):
            for ox in range(x0, x1 + 1, step):
                py, px = np.mgrid[oy:min(oy + step, y1 + 1), ox:min(ox + step, x1 + 1)]
                dx, dy = (px - ox).ravel(), (py - oy).ravel()
                E = []
                for e in range(3):
                    A, B, C = (np.int64(v[e, i]) for v in (tri.A, tri.B, tri.C))
                    I0 = A * ((2 * ox + 1) * half) + B * ((2 * oy + 1) * half) + C  # exact int64
                    e0 = np.float64(I0) + tri.bias[e, i]
                    E.append((e0 + np.float64(A * one) * dx) + np.float64(B * one) * dy)
                cov = (E[0] > 0) & (E[1] > 0) & (E[2] > 0)
                k = tri.key[:, i]
                key = (E[0] * k[0] + E[1] * k[1] + E[2] * k[2]) / tri.area2[i]
                inside = (px.ravel() < width) & (py.ravel() < row1)
                sel = cov & inside
                out.append((((py.ravel() - row0) * width + px.ravel())[sel], key[sel], np.full(sel.sum(), i)))
    if not out:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64)
    return tuple(np.concatenate(c) for c in zip(*out))


def reference_ids(tri, width, height, far_key=np.inf, row0=0, row1=None):
    row1 = height if row1 is None else row1
    pix, key, ids = reference_fragments(tri, row0, row1, width)
    ok = key <= far_key
    pix, key, ids = pix[ok], key[ok], ids[ok]
    out = np.full((row1 - row0) * width, -1, dtype=np.int64)
    order = np.lexsort((-ids, key, pix))  # by pixel, then nearest, then highest index
    pix, ids = pix[order], ids[order]
    first = np.r_[True, pix[1:] != pix[:-1]]
    out[pix[first]] = ids[first]
    return out.reshape(row1 - row0, width)


def random_triangles(rng, width, height, count, bits, huge=0.0, grid=None, planes=0):
    """Mixed small / medium / guard-band-sized triangles and exact duplicates.

    ``grid``: snap vertices to that many pixels (0.5: edges through pixel centres, where the
    tie rule decides). ``planes``: vertex keys from that many shared planes (overlapping
    coplanar triangles: winners decided by the last bits of the key); else random keys, 40%
    of the triangles at a constant depth."""
    c = rng.uniform(-0.2, 1.2, (count, 1, 2)) * [width, height]
    size = np.where(rng.random((count, 1, 1)) < 0.5, rng.uniform(0.3, 4, (count, 1, 1)),
                    rng.uniform(4, 50, (count, 1, 1)))
    xy = c + rng.normal(0, 1, (count, 3, 2)) * size
    nh = int(count * huge)
    if nh:  # vertices up to ~0.95 * 2^27 fixed-point units from the image: |E| up to 2^55
        reach = 0.95 * (1 << 27) / (1 << bits)
        xy[:nh] = rng.uniform(-reach, reach, (nh, 3, 2)) + [width / 2, height / 2]
    if grid:
        xy = np.round(xy / grid) * grid
    dup = rng.integers(0, count, count // 8)
    xy[rng.integers(0, count, dup.size)] = xy[dup]
    X = np.rint(xy[..., 0].T * (1 << bits)).astype(np.int64)
    Y = np.rint(xy[..., 1].T * (1 << bits)).astype(np.int64)
    if planes:
        p = rng.uniform(-1e-3, 1e-3, (planes, 3)) + [0, 0, -0.5]
        which = rng.integers(0, planes, count)
        x, y = X / (1 << bits), Y / (1 << bits)
        key = p[which, 0] * x + p[which, 1] * y + p[which, 2]
    else:
        key = rng.uniform(-1.0, 0.0, (3, count))
        flat = rng.random(count) < 0.4
        key[:, flat] = np.round(key[0, flat], 1)  # constant keys: exact depth ties between triangles
    return X, Y, key


CASES = [  # (seed, width, height, count, bits, huge fraction, far_key, grid, planes)
    (0, 70, 50, 300, 8, 0.0, np.inf, None, 0),
    (1, 64, 64, 200, 16, 0.1, np.inf, None, 0),
    (2, 41, 97, 250, 12, 0.05, -0.4, None, 0),
    (3, 33, 20, 120, 16, 0.3, np.inf, None, 0),
    (4, 120, 30, 400, 4, 0.02, -0.2, None, 0),
    (5, 64, 48, 300, 8, 0.0, np.inf, 0.5, 0),
    (6, 64, 48, 300, 16, 0.1, np.inf, 0.5, 2),
    (7, 48, 48, 300, 16, 0.3, np.inf, None, 1),
    (9, 64, 64, 60, 16, 1.0, np.inf, None, 1),  # z-fighting of huge coplanar triangles: |E| > 2^53
]


@pytest.mark.parametrize("seed,width,height,count,bits,huge,far_key,grid,planes", CASES)
def test_rasterize_matches_reference(seed, width, height, count, bits, huge, far_key, grid, planes):
    rng = np.random.default_rng(seed)
    X, Y, key = random_triangles(rng, width, height, count, bits, huge, grid, planes)
    tri = raster.setup(X, Y, key, np.arange(count), width, height, bits)
    bands = [(0, height), (0, height // 3), (height // 3, height), (height // 2, height // 2 + 1)]
    for row0, row1 in bands:
        got = raster.rasterize(tri, width, height, far_key, row0, row1)
        want = reference_ids(tri, width, height, far_key, row0, row1)
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, want, err_msg=f"rows {row0}-{row1}")


@pytest.mark.parametrize("seed,width,height,count,bits,huge,far_key,grid,planes", CASES[:3] + CASES[5:7])
def test_coverage_count_matches_reference(seed, width, height, count, bits, huge, far_key, grid, planes):
    rng = np.random.default_rng(seed)
    X, Y, key = random_triangles(rng, width, height, count, bits, huge, grid, planes)
    tri = raster.setup(X, Y, key, np.arange(count), width, height, bits)
    pix, _, _ = reference_fragments(tri, 0, height, width)
    want = np.bincount(pix, minlength=width * height).reshape(height, width)
    np.testing.assert_array_equal(coverage_count(tri, width, height), want)


def test_fragments_blocks_are_disjoint_and_exact():
    """Every covered (triangle, centre) pair exactly once, accepted cells included."""
    rng = np.random.default_rng(7)
    width, height = 80, 80
    X, Y, key = random_triangles(rng, width, height, 60, 16, huge=0.2, grid=0.5)
    tri = raster.setup(X, Y, key, np.arange(60), width, height, 16)
    stride = width + raster.TILE
    got = []
    for kx, ky, t, ox, oy in raster.tiles(tri, 0, height):
        for pix, tf, k in raster.fragments(tri, kx, ky, t, ox, oy, stride, 0, np.inf):
            y, x = np.divmod(pix, stride)
            inside = (x < width) & (y < height)
            got.append(np.stack([tf[inside], y[inside] * width + x[inside]], axis=1))
    got = np.concatenate(got)
    assert len(np.unique(got, axis=0)) == len(got), "a fragment was produced twice"
    pix, _, ids = reference_fragments(tri, 0, height, width)
    want = np.stack([ids, pix], axis=1)
    np.testing.assert_array_equal(np.unique(got, axis=0), np.unique(want, axis=0))


def test_depth_buffer_is_order_independent_with_ties_to_higher_id():
    rng = np.random.default_rng(3)
    n = 5000
    pix = rng.integers(0, 200, n)
    key = np.round(rng.uniform(0, 1, n), 1)  # many exact ties
    key[rng.random(n) < 0.05] = -0.0  # -0.0 ties with 0.0
    key[rng.random(n) < 0.05] = 0.0
    ids = rng.permutation(n)
    order = np.lexsort((-ids, key, pix))
    first = np.r_[True, pix[order][1:] != pix[order][:-1]]
    want = np.full(200, -1)
    want[pix[order][first]] = ids[order][first]
    for parts in (1, 3, 17):
        zb = raster.DepthBuffer(200, 0, 1)
        perm = rng.permutation(n)
        for chunk in np.array_split(perm, parts):
            zb.insert(pix[chunk], key[chunk], ids[chunk])
        np.testing.assert_array_equal(zb.ids()[0], want)
