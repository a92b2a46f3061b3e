"""Image datablocks for the core, Blender and ΔE images, and showing them in an Image Editor.

Pixels go in and out with ``Image.pixels.foreach_set/foreach_get`` (no OpenImageIO needed in
Blender 3.4). The core's arrays have row 0 at the top; Blender images have row 0 at the bottom,
so rows are flipped both ways. The images are float, scene-linear in the scene's working colour
space, and shown with the display transform only (``use_view_as_render`` off), i.e. the sRGB
'Standard' encoding whatever view transform the scene uses for its renders.

The images are packed into the .blend (``pack``: 32-bit float OpenEXR with ZIP compression,
alpha 'Channel Packed' so the colour of uncovered pixels survives: exact, tested) and kept with
a fake user: a generated image's pixels live only in memory, so Undo (which reloads data
blocks from its memory file) and reopening the file used to bring them back black. Packed,
both keep them. A 1920x1080 comparison of the default cube adds 1 MB per image to the file
(0.3 s each to compress); uncompressed it would be 33 MB.

``show`` puts an image in an Image Editor (splitting one off the largest 3D View when the
screen has none) and fits it to the editor (View > Frame All Fit), ``flip`` toggles the editor
between the core and the Blender image.
"""

from __future__ import annotations

import os
import tempfile

import bpy
import numpy as np

CORE, BLENDER, HEAT = "Phong Core", "Phong Blender", "Phong ΔE2000"
NAMES = {"CORE": CORE, "BLENDER": BLENDER, "HEAT": HEAT}
KEYS = {v: k for k, v in NAMES.items()}
LINEAR_FALLBACKS = ("Linear Rec.709", "Linear")  # 4.0+ name, then 3.x name


def _set_colorspace(image, names) -> str:
    for name in names:
        try:
            image.colorspace_settings.name = name
            return name
        except TypeError:  # not a colour space of this Blender's OCIO config
            continue
    return image.colorspace_settings.name


def encode_exr(rgba: np.ndarray) -> bytes | None:
    """The packed file of ``store``, made without Blender: (H, W, 4) top-row-first pixels as a
    ZIP-compressed 32-bit float RGBA OpenEXR, written by OpenImageIO (numpy and OpenImageIO
    only: a worker thread may call it while Blender renders). None where OpenImageIO is missing
    (Blender 3.4's Python) or fails: ``store`` then writes the file with Blender."""
    try:
        import OpenImageIO as oiio  # noqa: PLC0415
    except ImportError:
        return None
    rgba = np.ascontiguousarray(rgba, dtype=np.float32)
    if rgba.ndim != 3 or rgba.shape[2] != 4:
        return None
    h, w = rgba.shape[:2]
    with tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
        path = os.path.join(tmp, "image.exr")
        spec = oiio.ImageSpec(w, h, 4, "float")
        spec.channelnames = ("R", "G", "B", "A")
        spec.attribute("compression", "zip")
        out = oiio.ImageOutput.create(path)
        if out is None or not out.open(path, spec):
            return None
        ok = out.write_image(rgba)
        out.close()
        if not ok:
            return None
        with open(path, "rb") as f:
            return f.read()


class Encoding:
    """``encode_exr(rgba)`` in a daemon thread from now on; ``result()`` waits for its bytes
    (None: ``store`` packs the Blender way). Dropping it unread is fine (a cancelled Compare)."""

    def __init__(self, rgba: np.ndarray):
        import threading  # noqa: PLC0415

        self._box = {}
        self._thread = threading.Thread(target=self._run, args=(rgba,), name="phong-exr", daemon=True)
        self._thread.start()

    def _run(self, rgba):
        try:
            self._box["data"] = encode_exr(rgba)
        except Exception:  # noqa: BLE001 - store falls back to Blender's own writer
            self._box["data"] = None

    def result(self) -> bytes | None:
        self._thread.join()
        return self._box.get("data")


def store(name: str, rgba: np.ndarray, color_space: str = "Linear Rec.709", exr: bytes | None = None):
    """Create or overwrite the float Image ``name`` with (H, W, 4) top-row-first pixels.

    ``exr``: those pixels' packed file already made (``encode_exr``, in a worker thread): the
    image is packed from it and reads its pixels from it, as from Blender's own (the same
    values: tests/addon/test_compare_speed.py); the pixels are then not copied in twice."""
    rgba = np.asarray(rgba, dtype=np.float32)
    if rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"expected (H, W, 4) RGBA pixels, got shape {rgba.shape}")
    h, w = rgba.shape[:2]
    image = bpy.data.images.get(name)
    if image is not None and (tuple(image.size) != (w, h) or not image.is_float
                              or image.source not in {"GENERATED", "FILE"} or image.filepath_raw):
        bpy.data.images.remove(image)
        image = None
    if image is None:
        image = bpy.data.images.new(name, w, h, alpha=True, float_buffer=True)
    _set_colorspace(image, (color_space, *LINEAR_FALLBACKS))
    image.use_view_as_render = False
    image.alpha_mode = "CHANNEL_PACKED"  # RGB and alpha apart: the EXR keeps uncovered pixels' colour
    if exr and image.source != "FILE":  # a new image: its pixels are read from the packed file
        image.pack(data=exr, data_len=len(exr))  # inside the .blend: survives Undo and reopening
        image.source = "FILE"
    elif exr:  # the previous Compare's: its buffer gets the pixels, the new file replaces the old
        image.pixels.foreach_set(np.ascontiguousarray(rgba[::-1]).ravel())
        image.update()
        image.pack(data=exr, data_len=len(exr))
    else:
        image.pixels.foreach_set(np.ascontiguousarray(rgba[::-1]).ravel())
        image.update()
        pack(image)  # inside the .blend: survives Undo and reopening
    image.use_fake_user = True
    return image


def pack(image) -> None:
    """Pack ``image``'s float pixels into the .blend as a ZIP-compressed 32-bit OpenEXR.

    Written by ``Image.save_render`` with the settings of a temporary scene (the user's output
    settings stay as they are), read back as bytes and packed; the image then reads its pixels
    from the packed file (source 'FILE'), so Undo and reopening find them. Where that fails,
    Blender's own packing (uncompressed EXR) is used."""
    settings_scene = bpy.data.scenes.new("Phong Compare EXR settings")
    try:
        s = settings_scene.render.image_settings
        s.file_format, s.color_depth, s.color_mode, s.exr_codec = "OPEN_EXR", "32", "RGBA", "ZIP"
        with tempfile.TemporaryDirectory(prefix="phong_compare_") as tmp:
            path = os.path.join(tmp, "image.exr")
            image.save_render(path, scene=settings_scene)
            with open(path, "rb") as f:
                data = f.read()
    except (RuntimeError, OSError):
        data = None
    finally:
        bpy.data.scenes.remove(settings_scene)
    if data is None:
        image.pack()  # uncompressed, still exact
        return
    image.pack(data=data, data_len=len(data))
    if image.source != "FILE":
        image.source = "FILE"  # read from the packed file from now on (a generated image would be blank)


def pixels(image) -> np.ndarray:
    """(H, W, 4) float32, row 0 at the top."""
    w, h = image.size
    buf = np.empty(w * h * image.channels, dtype=np.float32)
    image.pixels.foreach_get(buf)
    return buf.reshape(h, w, image.channels)[::-1].copy()


def _largest(areas):
    return max(areas, key=lambda a: a.width * a.height, default=None)


def _split_off_image_editor(context):
    """Split the largest 3D View (else the largest area) and turn the new half into an Image Editor."""
    window, screen = context.window, context.screen
    target = _largest([a for a in screen.areas if a.type == "VIEW_3D"]) or _largest(
        [a for a in screen.areas if a.type not in {"PROPERTIES", "OUTLINER", "STATUSBAR", "TOPBAR"}])
    if target is None:
        return None
    before = set(screen.areas[:])
    region = next((r for r in target.regions if r.type == "WINDOW"), None)
    with context.temp_override(window=window, screen=screen, area=target, region=region):
        bpy.ops.screen.area_split(direction="VERTICAL", factor=0.5)
    new = [a for a in screen.areas if a not in before]
    if not new:
        return None
    new[0].type = "IMAGE_EDITOR"
    return new[0]


def fit(window, area) -> bool:
    """Fit the image to the Image Editor ``area`` (View > Frame All Fit). False when the
    editor's region is not laid out yet (a new area has no size until it is drawn)."""
    region = next((r for r in area.regions if r.type == "WINDOW"), None)
    if region is None or region.width < 8 or region.height < 8 or area.spaces.active.image is None:
        return False
    with bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region):
        bpy.ops.image.view_all(fit_view=True)
    area.tag_redraw()
    return True


def _fit_later(window, area, tries: int = 20) -> None:
    """Fit once the new editor has drawn (a timer: the split area gets its size on redraw)."""
    left = [tries]

    def attempt():
        try:
            if fit(window, area):
                return None
        except (ReferenceError, RuntimeError):  # the area or window went away
            return None
        left[0] -= 1
        return 0.05 if left[0] > 0 else None

    bpy.app.timers.register(attempt, first_interval=0.05)


def image_editors(screen):
    return [a for a in screen.areas if a.type == "IMAGE_EDITOR"]


def shown(area) -> str | None:
    """'CORE', 'BLENDER' or 'HEAT' for the comparison image ``area`` shows, else None."""
    image = area.spaces.active.image
    return KEYS.get(image.name) if image is not None else None


def show(context, image, fit_view: bool = True) -> str:
    """Show ``image`` in an Image Editor of the current screen (splitting one off if needed).

    Returns what happened, for the operator's report. In background mode (no screen) the
    images exist in bpy.data and nothing is shown.
    """
    screen = getattr(context, "screen", None)
    if bpy.app.background or screen is None or getattr(context, "window", None) is None:
        return f"'{image.name}' created (background mode: no Image Editor)"
    area = _largest([a for a in screen.areas if a.type == "IMAGE_EDITOR"])
    made = False
    if area is None:
        area = _split_off_image_editor(context)
        made = area is not None
    if area is None:
        return (f"'{image.name}' created; no Image Editor in this workspace and none could be made: "
                "open one (Shading or Rendering workspace, or change an area's type) and pick the image")
    area.spaces.active.image = image
    area.tag_redraw()
    if fit_view and not fit(context.window, area):
        _fit_later(context.window, area)
    return f"'{image.name}' shown in {'a new' if made else 'the'} Image Editor"


def target_editor(context):
    """The Image Editor an image button acts on: the one the button is in, else the largest."""
    space = getattr(context, "space_data", None)
    if space is not None and space.type == "IMAGE_EDITOR":
        return context.area
    screen = getattr(context, "screen", None)
    return _largest(image_editors(screen)) if screen is not None else None


def flip(context) -> str:
    """Show the Blender image where the core image is shown, and the core image otherwise
    (the report page's flip), keeping the editor's zoom and position."""
    area = target_editor(context)
    now = shown(area) if area is not None else None
    key = "BLENDER" if now == "CORE" else "CORE"
    image = bpy.data.images.get(NAMES[key])
    if image is None:
        raise LookupError(f"no image '{NAMES[key]}' yet: run Compare first")
    if area is None:
        return show(context, image)
    area.spaces.active.image = image
    area.tag_redraw()
    return f"'{image.name}' shown"
