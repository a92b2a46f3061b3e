"""The render engine's viewport, the parts that need no Blender: the 3D View's camera as a core
camera, the image as the view draws it, and the frame times (engine.py uses them; plain pytest
tests them, tests/addon/test_engine_pure.py).

    camera_from_view(view_matrix, window_matrix, width, height) -> phong_core.Camera
    display_pixels(rgba, transparent) -> (H, W, 4) float32, bottom row first, premultiplied
    window_depth(points, view, window)   depth-buffer values of world points (overlays' depth)
    face_depth(face, normals, offsets, view, window)  the same per pixel from its face's plane
    FrameTimes                           update / render / draw seconds of each frame; median, p95
    coarse_factor(full_seconds, budget)  the resolution divisor of a frame drawn while the view moves
    FrameRate                            frames per second over the last second, for the status bar

A 3D View has no camera object: it has a view matrix (world -> view, Blender's
``RegionView3D.view_matrix``) and an OpenGL projection (``window_matrix``: the frustum at the
near plane for a perspective view, a box for an orthographic one). The core camera with the
same frustum fits its sensor horizontally: the frustum's width at unit distance is
sensor / lens (perspective) and its width is ortho_scale (orthographic), and its centre is the
lens shift in units of that width (phong_core/camera.py ``view_plane``, Cycles' convention).
The region's aspect gives the height, so the frustum's top and bottom come out right as long as
the projection has the region's aspect, which Blender's does.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

import numpy as np

from .core import pc

SENSOR = 36.0  # any width: the lens is chosen to match it
ORTHO_MARGIN = 1e-3  # an orthographic view's near plane moved to this fraction of its depth range


def camera_from_view(view_matrix, window_matrix, width: int, height: int):
    """The core camera (``phong_core.Camera``) seeing what a 3D View with these matrices shows
    in a ``width`` x ``height`` region.

    Perspective (P[3][2] = -1): r - l = 2 / P00 and (r + l) / 2 = P02 / P00 at unit distance,
    likewise t, b from P11, P12; near = P23 / (P22 - 1), far = P23 / (P22 + 1).
    Orthographic: r - l = 2 / P00, (r + l) / 2 = -P03 / P00, near = (P23 + 1) / P22,
    far = (P23 - 1) / P22. A viewport's orthographic near plane lies behind the eye (Blender
    centres the depth range on the view); the camera then moves back along its axis until the
    near plane is in front (the image of a parallel projection does not change)."""
    P = np.asarray(window_matrix, dtype=np.float64).reshape(4, 4)
    world_from_view = np.linalg.inv(np.asarray(view_matrix, dtype=np.float64).reshape(4, 4))
    perspective = P[3, 3] == 0.0
    width_1 = 2.0 / P[0, 0]  # the frustum's width (at unit distance when perspective)
    if perspective:
        cx, cy = P[0, 2] / P[0, 0], P[1, 2] / P[1, 1]
        near, far = P[2, 3] / (P[2, 2] - 1.0), P[2, 3] / (P[2, 2] + 1.0)
    else:
        cx, cy = -P[0, 3] / P[0, 0], -P[1, 3] / P[1, 1]
        near, far = (P[2, 3] + 1.0) / P[2, 2], (P[2, 3] - 1.0) / P[2, 2]
        if near <= 0.0:  # move the eye back along +Z (view space) until the near plane is ahead
            back = ORTHO_MARGIN * (far - near) - near
            world_from_view = world_from_view.copy()
            world_from_view[:3, 3] += world_from_view[:3, 2] * back
            near, far = near + back, far + back
    common = dict(world_from_camera=world_from_view, sensor_width=SENSOR, sensor_fit="HORIZONTAL",
                  shift_x=float(cx / width_1), shift_y=float(cy / width_1), clip_start=float(near),
                  clip_end=float(far))
    if perspective:
        return pc.Camera(type="perspective", lens=float(SENSOR / width_1), **common)
    return pc.Camera(type="orthographic", ortho_scale=width_1, **common)


def window_depth(points: np.ndarray, view_matrix, window_matrix) -> np.ndarray:
    """Depth-buffer values in [0, 1] of world points (3, N) seen through a 3D View: clip =
    window @ view @ (x, y, z, 1), NDC depth z_clip / w_clip mapped to [0, 1] (OpenGL's
    default depth range, which Blender's viewport keeps); clamped to [0, 1], float32."""
    P = np.asarray(window_matrix, dtype=np.float64).reshape(4, 4)
    V = np.asarray(view_matrix, dtype=np.float64).reshape(4, 4)
    M = P @ V
    pts = np.asarray(points, dtype=np.float64).reshape(3, -1)
    z = M[2, :3] @ pts + M[2, 3]
    w = M[3, :3] @ pts + M[3, 3]
    ndc = np.divide(z, w, out=np.ones_like(z), where=w != 0)
    return np.clip(0.5 * ndc + 0.5, 0.0, 1.0).astype(np.float32)


def face_depth(face: np.ndarray, normals: np.ndarray, offsets: np.ndarray, view_matrix, window_matrix) -> np.ndarray:
    """(H, W) float32 depth-buffer values of the image whose pixel (row 0 at the top) shows
    face ``face[y, x]`` (-1: none: the far plane, 1), the faces' world planes n . p = d given by
    ``normals`` (F, 3) and ``offsets`` (F,). A plane's points satisfy (n, -d) . (p, 1) = 0, so in
    clip space L . clip = 0 with L = (n, -d) M^-1 (M = window @ view): the NDC depth is affine
    in the NDC position, z = -(L0 x + L1 y + L3) / L2, for perspective and orthographic views
    alike (what a GPU's depth interpolation rests on). Per face four numbers, per pixel three
    products: a tenth of intersecting each pixel's ray (window_depth of surface_points)."""
    h, w = face.shape
    M = np.asarray(window_matrix, dtype=np.float64).reshape(4, 4) @ np.asarray(view_matrix, dtype=np.float64).reshape(4, 4)
    planes = np.concatenate([np.asarray(normals, dtype=np.float64), -np.asarray(offsets, dtype=np.float64)[:, None]], 1)
    L = planes @ np.linalg.inv(M)  # (F, 4)
    with np.errstate(divide="ignore", invalid="ignore"):
        coef = np.stack([-L[:, 0] / L[:, 2], -L[:, 1] / L[:, 2], -L[:, 3] / L[:, 2]], 1).astype(np.float32)
    out = np.ones((h, w), dtype=np.float32)
    flat = face.reshape(-1)
    seen = np.flatnonzero(flat >= 0)
    if seen.size == 0:
        return out
    c = coef[flat[seen]]
    py, px = np.divmod(seen, w)
    x = (px.astype(np.float32) + 0.5) * np.float32(2.0 / w) - 1.0
    y = 1.0 - (py.astype(np.float32) + 0.5) * np.float32(2.0 / h)
    z = c[:, 0] * x + c[:, 1] * y + c[:, 2]
    out.reshape(-1)[seen] = np.clip(np.nan_to_num(0.5 * z + 0.5, nan=1.0), 0.0, 1.0)
    return out


def display_pixels(rgba: np.ndarray, transparent: bool) -> np.ndarray:
    """The core's image (row 0 at the top, alpha = coverage, background colour where uncovered)
    as a texture holds it: row 0 at the bottom (OpenGL), premultiplied alpha. Opaque unless
    ``transparent`` (Render > Film > Transparent): then uncovered pixels are (0, 0, 0, 0)."""
    out = np.array(rgba[::-1], dtype=np.float32, order="C")
    if transparent:
        out[..., :3] *= out[..., 3:4]
    else:
        out[..., 3] = 1.0
    return out


@dataclass
class FrameTimes:
    """Seconds per viewport frame: update (depsgraph changes read since the last frame, the view's
    camera, the scene for it), render (the core) and draw (texture and quad)."""

    frames: list = field(default_factory=list)  # (update, render, draw) per frame

    def add(self, update: float, render: float, draw: float) -> None:
        self.frames.append((update, render, draw))

    def totals(self) -> list[float]:
        return [sum(f) for f in self.frames]

    def summary(self) -> dict:
        """Median and 95th percentile of each part and of the whole frame, in milliseconds."""
        if not self.frames:
            return {}
        parts = {"update": [f[0] for f in self.frames], "render": [f[1] for f in self.frames],
                 "draw": [f[2] for f in self.frames], "frame": self.totals()}
        return {k: {"median_ms": 1000 * statistics.median(v), "p95_ms": 1000 * percentile(v, 95)}
                for k, v in parts.items()} | {"frames": len(self.frames)}


# Progressive refinement: while the view changes, frames are rendered at 1/f of the region's
# width and height, the smallest f whose estimated render time fits FRAME_BUDGET (the full
# frame's time / f^2: the core's cost is per pixel), and drawn scaled up; REFINE_AFTER seconds
# after the last change the full-resolution frame follows.
FACTORS = (1, 2, 3, 4, 6, 8)
FRAME_BUDGET = 1.0 / 20.0
REFINE_AFTER = 0.15
REFINE_MAX = 1.0  # the longest wait for the full frame, however slow the view's changes come
INTERACTION_GAP = 1.0  # view changes further apart than this are not one orbit


def refine_wait(intervals) -> float:
    """Seconds of stillness before the full-resolution frame: REFINE_AFTER, or 1.5 x the median
    interval between the recent view changes when they come slower than that (a redraw of the
    whole window took 0.5-0.7 s in Blender 3.4 under Xvfb at 1400 x 800 on a loaded machine: the
    refinement's timer then fired between every two steps of an orbit, and each step rendered a
    full frame after its coarse one), at most REFINE_MAX."""
    recent = [t for t in intervals if 0.0 < t <= INTERACTION_GAP]
    if not recent:
        return REFINE_AFTER
    return min(REFINE_MAX, max(REFINE_AFTER, 1.5 * statistics.median(recent)))


def coarse_factor(full_seconds: float | None, budget: float = FRAME_BUDGET) -> int:
    """The divisor f of a frame while the view moves (1: the full frame fits the budget)."""
    if not full_seconds or full_seconds <= budget:
        return 1
    for f in FACTORS:
        if full_seconds / (f * f) <= budget:
            return f
    return FACTORS[-1]


@dataclass
class FrameRate:
    """Frames per second over the last ``window`` seconds of frame timestamps."""

    window: float = 1.0
    stamps: list = field(default_factory=list)

    def add(self, t: float) -> None:
        self.stamps.append(t)
        while self.stamps and self.stamps[0] < t - self.window:
            self.stamps.pop(0)

    def fps(self) -> float | None:
        if len(self.stamps) < 2 or self.stamps[-1] <= self.stamps[0]:
            return None
        return (len(self.stamps) - 1) / (self.stamps[-1] - self.stamps[0])


def percentile(values, q: float) -> float:
    """The q-th percentile, linear between order statistics (numpy's default)."""
    return float(np.percentile(np.asarray(values, dtype=np.float64), q))
