"""Resource bounds for scenes from strangers: what a small file may make the core allocate.

A scene file is small; what it describes need not be: a 2 MB .npz can hold 100 million zeros, a
JSON list can name one array 40,000 times, a resolution can ask for 65536 x 65536 pixels. Each
bound below is checked before the memory it guards is allocated (the .npz from each array's
header, shape x itemsize, before reading it; the JSON from its size before reading and its
nesting depth before parsing), and refused with one line naming the limit, the value and the
option that raises it. docs/robustness.md lists them.

    Limits()                             the defaults (DEFAULTS)
    Limits(triangles=10**7)              one raised (CLI: --max-triangles 10000000)
    check_render(triangles, vertices, width, height, spp, limits)   before a render
    estimate_peak_bytes(...)             the render's peak memory, checked against MemAvailable

Counts are of what the renderer holds: an array used by several meshes counts once per use
(each mesh is flattened into its own copy), every array element at least 8 bytes (the loader
converts to float64 / int64).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["Limits", "LimitError", "DEFAULTS", "OPTIONS", "check_render", "estimate_peak_bytes",
           "available_memory", "size_text"]


@dataclass(frozen=True)
class Limits:
    """Upper bounds on what one scene may ask for (each a positive integer)."""

    array_bytes: int = 1 << 30       # decompressed .npz arrays, as float64 / int64, summed over uses
    triangles: int = 4_000_000       # all meshes (2.5M triangles render in ~2.3 GB)
    vertices: int = 12_000_000       # all meshes (3 per triangle: a triangle soup)
    meshes: int = 100_000            # entries of 'meshes' (each costs Python bookkeeping)
    samples: int = 1 << 26           # image pixels times samples per pixel (8192 x 8192 at 1 spp)
    json_bytes: int = 16 << 20       # the scene .json file (a scene's parameters: ~1 KB per object)
    json_depth: int = 64             # nesting of JSON lists and objects (a scene needs 4)
    memory: int | None = None        # bytes a render may need by estimate; None: MemAvailable

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "memory" and v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"limit {f.name} must be a positive integer, got {v!r}")


DEFAULTS = Limits()

# the command-line option that raises each limit (phong_core.cli, scripts/batch.py)
OPTIONS = {"array_bytes": "--max-array-bytes", "triangles": "--max-triangles", "vertices": "--max-vertices",
           "meshes": "--max-meshes", "samples": "--max-samples", "json_bytes": "--max-json-bytes",
           "json_depth": "--max-json-depth", "memory": "--max-memory"}


class LimitError(ValueError):
    """A request beyond one of the ``Limits``; the message names the limit and its option."""

    def __init__(self, what: str, value, limit: str, limits: Limits, unit: str = ""):
        bound = getattr(limits, limit)
        self.limit = limit
        text = size_text if unit == "bytes" else _count
        super().__init__(f"{what}: {text(value)} is above the limit of {text(bound)} "
                         f"(raise it with {OPTIONS[limit]})")


def _count(n) -> str:
    return f"{n:,}"


def size_text(n: int) -> str:
    """Bytes for a message: '1,073,741,824 bytes (1 GiB)'."""
    units = (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10))
    for name, scale in units:
        if n >= scale:
            return f"{n:,} bytes ({n / scale:.3g} {name})"
    return f"{n:,} bytes"


# ----------------------------------------------------------------------------- the render
# Peak memory of a render, from peak RSS measured on the benchmark spheres (builders.benchmark_scene,
# retain_freed_memory on, the renderer of commit 7156110): 3.1M triangles with 1.6M vertices took
# 1.12 GB (Phong) and 1.53 GB (Gouraud, its corner tables) including the loaded scene; 4000 x 4000
# pixels at 1 spp 0.66 GB (16M pixels); 1000 x 1000 at 16 spp 0.43 GB (one band of 4M samples).
# The constants round each up, so the estimate errs high (by 2-50% on those cases).
BYTES_PER_TRIANGLE = 500     # the scene's arrays (112) and the renderer's face tables
BYTES_PER_VERTEX = 64        # positions, camera-relative copies
BYTES_PER_PIXEL = 32         # the RGBA float32 image and the visible face per pixel
BYTES_PER_BAND_SAMPLE = 96   # depth, ids and shading temporaries of one band of samples
BAND_SAMPLES = 1 << 22       # render.BAND_SAMPLES: samples processed at a time
BASE_BYTES = 96 << 20        # Python, numpy and the libraries


def estimate_peak_bytes(triangles: int, vertices: int, width: int, height: int, spp: int = 1) -> int:
    """The render's peak memory by estimate (bytes), from the counts alone."""
    pixels = width * height
    band = min(pixels * spp, BAND_SAMPLES)
    return (BASE_BYTES + BYTES_PER_TRIANGLE * triangles + BYTES_PER_VERTEX * vertices
            + BYTES_PER_PIXEL * pixels + BYTES_PER_BAND_SAMPLE * band)


def available_memory(meminfo: str = "/proc/meminfo") -> int | None:
    """MemAvailable in bytes (Linux), or None where it cannot be read."""
    try:
        with open(meminfo) as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_render(triangles: int, vertices: int, width: int, height: int, spp: int = 1,
                 limits: Limits = DEFAULTS) -> int:
    """Refuse (LimitError) a render beyond ``limits`` or beyond the memory available; returns
    the peak-memory estimate in bytes."""
    samples = width * height * spp
    if samples > limits.samples:
        what = f"{width}x{height} pixels" + (f" x {spp} samples" if spp > 1 else "")
        raise LimitError(what, samples, "samples", limits)
    if triangles > limits.triangles:
        raise LimitError("triangles", triangles, "triangles", limits)
    if vertices > limits.vertices:
        raise LimitError("vertices", vertices, "vertices", limits)
    need = estimate_peak_bytes(triangles, vertices, width, height, spp)
    if limits.memory is not None:
        if need > limits.memory:
            raise LimitError("the render's estimated peak memory", need, "memory", limits, unit="bytes")
    else:
        avail = available_memory()
        if avail is not None and need > avail:
            raise ValueError(f"the render's estimated peak memory {size_text(need)} is above the memory "
                             f"available ({size_text(avail)}, MemAvailable); --max-memory BYTES sets the "
                             f"bound instead")
    return need


def parse_count(text: str) -> int:
    """A command-line limit: '4000000', '4_000_000', '1e7', or with a binary suffix '2G', '512M', '64K'."""
    s = text.strip().replace("_", "")
    scale = 1
    if s[-1:].upper() in ("K", "M", "G", "T"):
        scale = 1 << (10 * ("KMGT".index(s[-1].upper()) + 1))
        s = s[:-1]
    try:
        v = float(s) if any(c in s for c in ".eE") else int(s)
    except ValueError:
        raise ValueError(f"{text!r} is not a count (for example 4000000, 1e7 or 2G)") from None
    if not math.isfinite(v) or v * scale < 1 or v * scale != int(v * scale):
        raise ValueError(f"{text!r} must be a positive whole number")
    return int(v * scale)
