"""Image files through OpenImageIO: linear float EXR and sRGB PNG, written atomically.

EXR: 32-bit float RGBA, scene-linear in the scene's working space, with the OpenEXR
'chromaticities' attribute and ``oiio:ColorSpace`` (colour interop id) set; alpha is the
pixel coverage and the colour is composited over the background (not premultiplied), which
``oiio:UnassociatedAlpha`` records. PNG: 8-bit sRGB-encoded RGB (alpha dropped: it is for
looking at), tagged sRGB. Both are written to a temporary file beside the target and renamed,
so an interrupted write never leaves a partial image under the final name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from . import colour as colour_mod
from .files import WriteError, atomic_path

FORMATS = (".exr", ".png")


class ImageWriteError(OSError):
    pass


def _atomic(path: Path, write) -> None:
    """``write(tmp)`` to a temporary file beside ``path``, renamed over it when complete
    (phong_core.files: removed on any exception, signals included; the umask's permissions)."""
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            write(tmp)
    except WriteError as e:
        raise ImageWriteError(str(e)) from None


def _write(tmp: str, spec: oiio.ImageSpec, pixels: np.ndarray) -> None:
    out = oiio.ImageOutput.create(tmp)
    if out is None:
        raise ImageWriteError(f"OpenImageIO cannot create {tmp!r}: {oiio.geterror()}")
    try:
        if not out.open(tmp, spec):
            raise ImageWriteError(f"cannot open {tmp!r} for writing: {out.geterror()}")
        if not out.write_image(pixels):
            raise ImageWriteError(f"cannot write {tmp!r}: {out.geterror()}")
    finally:
        out.close()


def write_exr(path, rgba: np.ndarray, color_space: str = "Linear Rec.709") -> None:
    """(H, W, 3 or 4) float linear image -> 32-bit float EXR."""
    a = np.ascontiguousarray(rgba, dtype=np.float32)
    h, w, c = a.shape
    spec = oiio.ImageSpec(w, h, c, "float")
    spec.channelnames = ("R", "G", "B", "A")[:c]
    if c == 4:
        spec.alpha_channel = 3
        spec.attribute("oiio:UnassociatedAlpha", 1)
    spec.attribute("compression", "zip")
    spec.attribute("oiio:ColorSpace", colour_mod.interop_id(color_space))
    spec.attribute("chromaticities", oiio.TypeDesc("float[8]"), colour_mod.chromaticities(color_space))
    _atomic(Path(path), lambda tmp: _write(tmp, spec, a))


def write_png(path, rgb_linear: np.ndarray, color_space: str = "Linear Rec.709") -> None:
    """(H, W, >=3) linear working-space image -> 8-bit sRGB PNG."""
    code = colour_mod.display_8bit(np.asarray(rgb_linear)[..., :3], color_space)
    write_png8(path, code)


# zlib level 1 and libpng's "up" filter alone: a 1920x1080 render's PNG in ~35 ms instead of
# ~220 ms at libpng's defaults (level 6, adaptive filters), 1.6x the bytes; the pixels are the same
PNG_COMPRESSION = {"png:compressionLevel": 1, "png:filter": 32}


def write_png8(path, code: np.ndarray) -> None:
    """(H, W, C) uint8 code values -> PNG, tagged sRGB (compressed for speed: PNG_COMPRESSION)."""
    code = np.ascontiguousarray(code, dtype=np.uint8)
    h, w, c = code.shape
    spec = oiio.ImageSpec(w, h, c, "uint8")
    spec.attribute("oiio:ColorSpace", "srgb_rec709_scene")
    for name, value in PNG_COMPRESSION.items():
        spec.attribute(name, value)
    _atomic(Path(path), lambda tmp: _write(tmp, spec, code))


def write_image(path, rgba: np.ndarray, color_space: str = "Linear Rec.709") -> None:
    ext = Path(path).suffix.lower()
    if ext == ".exr":
        write_exr(path, rgba, color_space)
    elif ext == ".png":
        write_png(path, rgba, color_space)
    else:
        raise ImageWriteError(f"cannot write {str(path)!r}: the extension must be one of {FORMATS}")


def read_image(path) -> np.ndarray:
    """Any image OpenImageIO reads -> (H, W, C) float32 (EXR stays linear, PNG stays encoded)."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OSError(f"cannot read image {str(path)!r}: {oiio.geterror()}")
    try:
        px = inp.read_image(oiio.FLOAT)
        if px is None:
            raise OSError(f"cannot read image {str(path)!r}: {inp.geterror()}")
        return np.asarray(px, dtype=np.float32)
    finally:
        inp.close()
