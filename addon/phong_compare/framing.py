"""A camera for a scene that has none (the batch's and scripts/extract_scene.py's --frame-camera).

Blender refuses to render a scene without an active camera, and so does the extraction: a view
the author never chose must not be made up silently. On request only, ``frame_scene`` adds a
camera to the opened scene, in memory (a run never saves the file), that frames the visible,
renderable geometry from Blender's default camera direction, and returns the note that says so,
so a report never presents this view as the author's.

The framing: the world-space bounding box of the geometry objects of the depsgraph Blender builds
for a render (each instance's evaluated ``bound_box`` corners times its world matrix; objects
disabled in renders are not in it), its bounding sphere (centre c, radius r), a perspective camera
(50 mm lens, 36 mm sensor, sensor fit AUTO) on the line from c along the direction of the default
scene's camera (at (7.3589, -6.9258, 4.9583), looking at the origin), looking at c, at the distance
d = MARGIN * r / sin(a), a the half-angle of the narrower field of view at the render's aspect:
the sphere, and so the box, lies inside the view. Clipping brackets the sphere:
start = max(1e-3, (d - r) / 2), end = 2 (d + r).
"""

from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

from . import extract as extract_mod

DEFAULT_CAMERA_LOCATION = (7.3589, -6.9258, 4.9583)  # the default scene's camera, looking at the origin
LENS_MM, SENSOR_MM = 50.0, 36.0
MARGIN = 1.1
CAMERA_NAME = "Framed camera (--frame-camera)"
OPTION = "--frame-camera"
NO_CAMERA_HINT = f"or pass {OPTION} to frame the visible objects"


class NoCameraError(extract_mod.ExtractionError):
    """The scene has no active camera (and none was to be added)."""


def no_camera_error(bl_scene) -> NoCameraError:
    return NoCameraError(f"scene '{bl_scene.name}' has no active camera: add one and make it active, {NO_CAMERA_HINT}")


def direction() -> np.ndarray:
    """The unit vector from what the default camera looks at towards the camera."""
    v = np.array(DEFAULT_CAMERA_LOCATION, dtype=np.float64)
    return v / np.linalg.norm(v)


def render_aspect(render) -> float:
    """Width over height of the rendered image, pixel aspect included."""
    w = render.resolution_x * render.resolution_percentage / 100.0 * render.pixel_aspect_x
    h = render.resolution_y * render.resolution_percentage / 100.0 * render.pixel_aspect_y
    return w / h


def narrow_half_angle(aspect: float) -> float:
    """The half-angle of the narrower field of view of a LENS_MM lens on a SENSOR_MM sensor
    fitted AUTO (the sensor spans the image's longer side)."""
    long_half = SENSOR_MM / 2.0 / LENS_MM
    return math.atan(long_half * min(aspect, 1.0 / aspect))


def placement(corners: np.ndarray, aspect: float) -> tuple[np.ndarray, float, float, float]:
    """(camera position, distance, clip start, clip end) framing the points ``corners`` (N, 3)."""
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    centre = (lo + hi) / 2.0
    r = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    d = MARGIN * r / math.sin(narrow_half_angle(aspect))
    return centre + d * direction(), d, max(1e-3, (d - r) * 0.5), (d + r) * 2.0


def _visible_corners(depsgraph) -> tuple[np.ndarray, list[str]]:
    corners, names = [], []
    for inst in depsgraph.object_instances:
        ob = inst.object
        if ob.type not in extract_mod.GEOMETRY_TYPES or not getattr(ob, "visible_camera", True):
            continue
        if extract_mod._hidden_in_render(ob.original):  # noqa: SLF001 - the extraction's own rule
            continue
        if ob.type == "MESH" and len(ob.data.vertices) == 0:
            continue  # no geometry: its bound box says nothing
        M = np.array(inst.matrix_world, dtype=np.float64)
        box = np.array([tuple(c) for c in ob.bound_box], dtype=np.float64)
        corners.append(box @ M[:3, :3].T + M[:3, 3])
        if ob.original.name not in names:
            names.append(ob.original.name)
    return (np.concatenate(corners) if corners else np.zeros((0, 3))), names


def frame_scene(bl_scene) -> tuple[str, str] | None:
    """Where ``bl_scene`` has no active camera, add one framing its visible geometry (in memory)
    and make it the scene camera; returns the (camera, note) the run's notes must carry, None
    where the scene has a camera (left as it is). Raises NoCameraError where no visible geometry
    object is there to frame."""
    if bl_scene.camera is not None:
        return None
    data = bpy.data.cameras.new(CAMERA_NAME)
    data.type, data.lens, data.sensor_width, data.sensor_fit = "PERSP", LENS_MM, SENSOR_MM, "AUTO"
    data.shift_x = data.shift_y = 0.0
    ob = bpy.data.objects.new(CAMERA_NAME, data)
    bl_scene.collection.objects.link(ob)
    bl_scene.camera = ob  # a render's depsgraph needs a camera: placed once the box is known
    try:
        corners, names = extract_mod._with_render_depsgraph(bl_scene, _visible_corners)  # noqa: SLF001
        if not names:
            raise NoCameraError(f"scene '{bl_scene.name}' has no active camera: add one and make it active "
                                f"({OPTION} found no visible object to frame)")
    except BaseException:
        bl_scene.camera = None
        bpy.data.objects.remove(ob)
        bpy.data.cameras.remove(data)
        raise
    eye, d, start, end = placement(corners, render_aspect(bl_scene.render))
    rot = Vector(tuple(-direction())).to_track_quat("-Z", "Y").to_matrix().to_4x4()
    ob.matrix_world = Matrix.Translation(Vector(tuple(eye))) @ rot
    data.clip_start, data.clip_end = start, end
    shown = ", ".join(f"'{n}'" for n in names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")
    return (f"camera '{ob.name}'",
            f"the file has no camera (scene '{bl_scene.name}'): {OPTION} added this one, in memory (the file is not "
            f"changed), framing the visible objects ({shown}) from Blender's default camera direction: "
            "a view the author did not choose")


def camera_for_run(bl_scene, frame: bool) -> tuple[str, str] | None:
    """The camera step of a run on an opened file: with ``frame``, ``frame_scene``; without,
    a scene with no active camera is refused with the hint to pass --frame-camera."""
    if frame:
        return frame_scene(bl_scene)
    if bl_scene.camera is None:
        raise no_camera_error(bl_scene)
    return None
