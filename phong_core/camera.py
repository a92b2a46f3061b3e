"""Camera model with Blender's conventions: look-at frames, the view plane, projection, rays.

The view plane follows Cycles' ``blender_camera_viewplane`` (intern/cycles/blender/camera.cpp)
and Blender's ``BKE_camera_params_compute_viewplane``: the sensor (or ``ortho_scale``) spans the
fitted axis (the larger one for AUTO, using ``sensor_width``; HORIZONTAL uses ``sensor_width``,
VERTICAL ``sensor_height``), the other axis follows the image aspect including the pixel
aspect, and ``shift_x`` / ``shift_y`` move the plane by that many fitted-axis widths.

Spaces (pbrt's naming: ``a_from_b`` maps b to a):
  world      Blender world space.
  rel        world minus the eye (camera-relative world; keeps float32 exact far from origin).
  view       camera space: +X right, +Y up, looking along -Z (OpenGL/Blender camera).
  plane      the view plane: (u, v) = (x_view, y_view) / -z_view (perspective: the plane at
             distance 1) or (x_view, y_view) (orthographic).
  clip       homogeneous clip space (x, y, z_view, w): x_ndc = x_clip / w, w = -z_view
             (perspective) or 1.
  ndc        normalized device coordinates: the view plane's extent maps to [-1, 1]^2, +y up.
  raster     pixels, origin at the image's top-left corner, +y down; pixel (i, j) has its
             centre at (i + 0.5, j + 0.5). Row 0 is the top row, as in Blender's EXR output.

One chain maps between the last four, each step a small function (``ndc_from_plane``,
``raster_from_ndc``) with its inverse (``ndc_from_raster``, ``plane_from_ndc``); projection
is ``clip_from_view`` (``ndc_from_plane`` before the division by w, which clipping needs),
and rays are the inverse chain ``plane_from_raster`` lifted to view space
(``rays_from_raster``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Camera, Render

LOOK_AT_PARALLEL = 1e-9  # |up x view direction| below this fraction of |up|: no camera frame


class LookAtError(ValueError):
    """A look-at that defines no camera frame. ``argument`` names the input at fault ('eye',
    'target' or 'up'); ``reason`` says what is wrong with it ("is parallel to the view
    direction"), so a caller can report it under its own field names."""

    def __init__(self, argument: str, reason: str):
        super().__init__(f"look_at: {argument} {reason}")
        self.argument = argument
        self.reason = reason


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """``world_from_camera`` (4, 4) of a camera at ``eye`` looking at ``target``, ``up`` upward.

    The camera looks along its local -Z with +Y up (Blender's and OpenGL's cameras), so its
    axes in world space are Z = -f, X = up x Z / |up x Z|, Y = Z x X with f the unit direction
    from ``eye`` to ``target``: gluLookAt's frame (s = f x up, u = s x f, glu/src/libutil/
    project.c) written as camera axes, and the inverse of gluLookAt's matrix. Raises
    ``LookAtError`` (a ValueError) when ``target`` equals ``eye``, when ``up`` is zero or
    parallel to the view direction, or when an input is not three finite numbers.

    >>> look_at((0.0, -5.0, 0.0), (0.0, 0.0, 0.0))[:3, 2]  # +Z of the camera points back at the eye
    array([-0., -1., -0.])
    """
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    for name, v in (("eye", eye), ("target", target), ("up", up)):
        if v.shape != (3,) or not np.isfinite(v).all():
            raise LookAtError(name, f"must be three finite numbers, got {v.tolist()!r}")
    fwd = target - eye
    if np.linalg.norm(fwd) == 0:
        raise LookAtError("target", "equals the camera position")
    z = -fwd / np.linalg.norm(fwd)
    x = np.cross(up, z)
    norm_up = np.linalg.norm(up)
    if norm_up == 0:
        raise LookAtError("up", "is zero")
    if np.linalg.norm(x) < LOOK_AT_PARALLEL * norm_up:
        raise LookAtError("up", "is parallel to the view direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m


@dataclass(frozen=True)
class ViewPlane:
    """Extents of the view plane in view units: at distance 1 (perspective) or absolute."""

    left: float
    right: float
    bottom: float
    top: float

    @property
    def cx(self) -> float:
        return 0.5 * (self.left + self.right)

    @property
    def cy(self) -> float:
        return 0.5 * (self.bottom + self.top)

    @property
    def hx(self) -> float:
        return 0.5 * (self.right - self.left)

    @property
    def hy(self) -> float:
        return 0.5 * (self.top - self.bottom)


def view_plane(camera: Camera, width: int, height: int, pixel_aspect_x: float = 1.0,
               pixel_aspect_y: float = 1.0) -> ViewPlane:
    """Cycles' view plane for an image of ``width`` x ``height`` pixels."""
    xratio = width * pixel_aspect_x
    yratio = height * pixel_aspect_y
    if camera.sensor_fit == "AUTO":
        horizontal = xratio >= yratio
        sensor = camera.sensor_width
    elif camera.sensor_fit == "HORIZONTAL":
        horizontal, sensor = True, camera.sensor_width
    else:
        horizontal, sensor = False, camera.sensor_height
    # Half extent of the fitted axis: the sensor seen through the lens at unit distance,
    # or half the orthographic scale.
    if camera.type == "orthographic":
        half_fit = 0.5 * camera.ortho_scale
    else:
        half_fit = 0.5 * sensor / camera.lens
    if horizontal:
        hx, hy = half_fit, half_fit * yratio / xratio
    else:
        hx, hy = half_fit * xratio / yratio, half_fit
    dx = 2.0 * half_fit * camera.shift_x  # shift is in units of the fitted axis' full size
    dy = 2.0 * half_fit * camera.shift_y
    return ViewPlane(left=-hx + dx, right=hx + dx, bottom=-hy + dy, top=hy + dy)


@dataclass(frozen=True)
class CameraModel:
    """A camera bound to an image size: everything the pipeline needs to project and cast."""

    camera: Camera
    width: int
    height: int
    plane: ViewPlane
    world_from_view: np.ndarray  # (3, 3) rotation, columns = camera axes in world space
    eye: np.ndarray  # (3,) float64, world space

    @classmethod
    def from_scene(cls, camera: Camera, render: Render, width: int | None = None,
                   height: int | None = None) -> "CameraModel":
        w = render.width if width is None else width
        h = render.height if height is None else height
        # The view plane depends on the aspect only, so a supersampled image (w*n, h*n) keeps it.
        plane = view_plane(camera, render.width, render.height, render.pixel_aspect_x, render.pixel_aspect_y)
        return cls(camera, w, h, plane, camera.world_from_camera_rotation, camera.eye.copy())

    @property
    def perspective(self) -> bool:
        return self.camera.type != "orthographic"

    @property
    def near(self) -> float:
        return self.camera.clip_start

    @property
    def far(self) -> float:
        return self.camera.clip_end

    @property
    def forward(self) -> np.ndarray:
        """World-space unit vector the camera looks along (its -Z axis)."""
        return -self.world_from_view[:, 2]

    # ------------------------------------------------------------------ world -> rel -> view -> clip
    def rel_from_world(self, p_world: np.ndarray) -> np.ndarray:
        """Camera-relative world coordinates, subtracted in float64."""
        return np.asarray(p_world, dtype=np.float64) - self.eye

    def view_from_rel(self, p_rel: np.ndarray) -> np.ndarray:
        return p_rel @ self.world_from_view  # row vectors: (R^T p)^T = p^T R

    def clip_from_view(self, p_view: np.ndarray) -> np.ndarray:
        """(..., 3) view -> (..., 4) clip (x, y, z_view, w): ``ndc_from_plane`` of the homogeneous
        point (x_view, y_view, w), i.e. before the division by w, where clipping is linear."""
        x, y, z = p_view[..., 0], p_view[..., 1], p_view[..., 2]
        w = -z if self.perspective else np.ones_like(z)
        x_clip, y_clip = self.ndc_from_plane(x, y, w)
        return np.stack([x_clip, y_clip, z, w], axis=-1)

    # ------------------------------------------------------------------ plane <-> ndc <-> raster
    def ndc_from_plane(self, u, v, w=1.0):
        """View-plane points -> NDC: x_ndc = (u - cx) / hx, y_ndc = (v - cy) / hy. Given a
        homogeneous point (u w, v w, w) it returns (x_ndc w, y_ndc w), the clip coordinates."""
        pl = self.plane
        return (u - pl.cx * w) / pl.hx, (v - pl.cy * w) / pl.hy

    def plane_from_ndc(self, x_ndc, y_ndc):
        """The inverse of ``ndc_from_plane``: u = cx + hx x_ndc, v = cy + hy y_ndc."""
        pl = self.plane
        return pl.cx + pl.hx * x_ndc, pl.cy + pl.hy * y_ndc

    @staticmethod
    def ndc_from_clip(x_clip, y_clip, w):
        """The perspective division."""
        return x_clip / w, y_clip / w

    def raster_from_ndc(self, x_ndc, y_ndc):
        """NDC -> raster (OpenGL's viewport transform, glspec21 2.11.1, with +y down)."""
        return (x_ndc + 1.0) * (0.5 * self.width), (1.0 - y_ndc) * (0.5 * self.height)

    def ndc_from_raster(self, px, py):
        """The inverse of ``raster_from_ndc``."""
        return 2.0 * px / self.width - 1.0, 1.0 - 2.0 * py / self.height

    def plane_from_raster(self, px, py):
        """``plane_from_ndc(ndc_from_raster(px, py))``, folded into one multiply-add per axis:
        the chain at raster (0, 0) plus px, py times its slopes (the plane's size per pixel)."""
        u0, v0 = self.plane_from_ndc(*self.ndc_from_raster(0.0, 0.0))  # the image's top-left corner
        du = self.plane.hx * 2.0 / self.width  # hx * d(x_ndc)/d(px); hx * 2 is exact
        dv = self.plane.hy * 2.0 / self.height
        return u0 + px * du, v0 - py * dv

    # ------------------------------------------------------------------ rays
    def rays_from_raster(self, px: np.ndarray, py: np.ndarray, dtype=np.float32):
        """Rays through raster points (px, py) (pixel centres are i + 0.5): (o_rel, d_rel),
        channels-first (3, N) arrays in camera-relative world space and ``dtype``.

        The view-plane point (u, v) = ``plane_from_raster(px, py)`` lifted to view space:
        perspective rays start at the eye (``o_rel`` is None: the origin of camera-relative
        space) along d_view = (u, v, -1), NOT normalized, which is all a ray-triangle
        intersection and a facing test need; orthographic rays start on the camera plane at
        (u, v, 0) along the unit forward axis, as in Cycles.
        """
        u, v = self.plane_from_raster(px, py)
        R = self.world_from_view.astype(dtype)
        u, v = u.astype(dtype), v.astype(dtype)
        if self.perspective:
            d_rel = np.stack([R[i, 0] * u + R[i, 1] * v - R[i, 2] for i in range(3)])
            return None, d_rel
        o_rel = np.stack([R[i, 0] * u + R[i, 1] * v for i in range(3)])
        d_rel = np.broadcast_to(self.forward.astype(dtype).reshape(3, 1), o_rel.shape)
        return o_rel, d_rel
