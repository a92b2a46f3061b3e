"""Per-pixel comparison of two renders in a calibrated colour space.

Both images are scene-linear RGB in the scene's working space. Each is converted to CIE XYZ
(D65, white Y = 1) with colour-science, then to CIE L*a*b* (D65), and CIEDE2000 is computed
per pixel (CIE 142-2001 via ``colour.delta_E(..., method='CIE 2000')``). A difference of 1 is
about the just-noticeable difference. For values above display white, where Lab is not
calibrated, ΔE ITP (ITU-R BT.2124) is also reported, with scene-linear 1.0 taken as 100 cd/m^2
(the SDR reference white of BT.2124's test conditions) and the PQ encoding of BT.2100.

Coverage (alpha) is compared apart from shading: a pixel counts as covered when its alpha is
at least 0.5; pixels covered in one image and not the other are "coverage mismatches", and
colour differences are measured only over pixels fully covered (alpha >= 0.999) in both.
Given which surface each image shows per pixel (``same_surface``: the core's visible polygon
against Blender's, scripts/batch.py), covered pixels where the two show different surfaces
(contacts, intersections, edges a sample lands on within rounding) are "visibility
mismatches", also counted apart: the ΔE statistics are then those of pixels showing the same
surface, i.e. shading differences; ``delta_e2000_all`` keeps the statistics over every pixel
covered in both.
OpenImageIO's own comparison of the linear RGB (mean, RMS, PSNR, largest error and where)
is included as a second, independent opinion.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import asdict, dataclass

import numpy as np

from . import colour as colour_mod

JND = 1.0
REFERENCE_WHITE_NITS = 100.0


@dataclass
class Comparison:
    delta_e2000: dict  # mean, p95, p99, p999, max over compared pixels
    above_jnd: float  # fraction of compared pixels with ΔE2000 > 1
    delta_e_itp: dict  # mean, p99, max
    coverage_mismatch: float  # fraction of all pixels
    coverage_mismatch_pixels: int
    pixels_compared: int
    oiio: dict  # meanerror, rms_error, PSNR, maxerror, maxx, maxy, maxc; {} without OpenImageIO
    max_abs_linear: float
    heat: np.ndarray  # (H, W) ΔE2000 over pixels covered in both, NaN elsewhere
    # pixels covered in both that show different surfaces (0 when no surfaces were given)
    visibility_mismatch: float = 0.0  # fraction of all pixels
    visibility_mismatch_pixels: int = 0
    delta_e2000_all: dict | None = None  # stats over every pixel covered in both (surfaces given)
    above_jnd_all: float | None = None
    visibility: np.ndarray | None = None  # (H, W) bool: the visibility mismatches
    # for large differences (metrics=("hyab", "flip")): ΔE HyAB and FLIP over the same pixels
    delta_e_hyab: dict | None = None  # mean, p95, p99, p999, max
    flip: dict | None = None  # mean, p95, p99, p999, max of the FLIP error in [0, 1]
    heat_hyab: np.ndarray | None = None  # (H, W), NaN where not compared
    heat_flip: np.ndarray | None = None

    def summary(self) -> dict:
        d = asdict(self)
        for k in ("heat", "visibility", "heat_hyab", "heat_flip"):
            d.pop(k)
        for k in ("delta_e_hyab", "flip"):
            if d[k] is None:
                d.pop(k)
        return d


def _colour():
    return colour_mod._colour()


def lab_from_rgb(rgb: np.ndarray, color_space: str) -> np.ndarray:
    colour = _colour()
    xyz = colour_mod.rgb_to_xyz(rgb, color_space)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return colour.XYZ_to_Lab(xyz, illuminant=colour_mod._d65())


def delta_e2000(rgb_a: np.ndarray, rgb_b: np.ndarray, color_space: str = "Linear Rec.709") -> np.ndarray:
    """Per-pixel CIEDE2000 between two linear RGB arrays (..., 3)."""
    colour = _colour()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return colour.delta_E(lab_from_rgb(rgb_a, color_space), lab_from_rgb(rgb_b, color_space), method="CIE 2000")


def _delta_e2000_lab(lab_a: np.ndarray, lab_b: np.ndarray) -> np.ndarray:
    colour = _colour()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return colour.delta_E(lab_a, lab_b, method="CIE 2000")


def _delta_e_hyab_lab(lab_a: np.ndarray, lab_b: np.ndarray) -> np.ndarray:
    """HyAB from CIE Lab: |ΔL*| + sqrt(Δa*^2 + Δb*^2) (what colour-science's "HyAB" computes;
    delta_e_hyab below goes through it, tests/core/test_compare_metrics.py checks both agree)."""
    d = lab_a - lab_b
    return np.abs(d[..., 0]) + np.hypot(d[..., 1], d[..., 2])


def delta_e_itp(rgb_a: np.ndarray, rgb_b: np.ndarray, color_space: str = "Linear Rec.709") -> np.ndarray:
    """Per-pixel ΔE ITP (BT.2124), scene-linear 1.0 = REFERENCE_WHITE_NITS."""
    colour = _colour()

    def ictcp(rgb):
        bt2020 = np.maximum(colour_mod.rgb_to_rgb(rgb, color_space, "Linear Rec.2020"), 0.0) * REFERENCE_WHITE_NITS
        return colour.RGB_to_ICtCp(bt2020, method="ITU-R BT.2100-2 PQ")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return colour.delta_E(ictcp(rgb_a), ictcp(rgb_b), method="ITP")


def delta_e_hyab(rgb_a: np.ndarray, rgb_b: np.ndarray, color_space: str = "Linear Rec.709") -> np.ndarray:
    """Per-pixel ΔE HyAB (Abasi, Amani Tehran and Fairchild 2020: |ΔL*| + sqrt(Δa*^2 + Δb*^2)),
    a distance meant for large colour differences, where CIEDE2000 is not."""
    colour = _colour()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return colour.delta_E(lab_from_rgb(rgb_a, color_space), lab_from_rgb(rgb_b, color_space), method="HyAB")


def flip_map(a_rgba: np.ndarray, b_rgba: np.ndarray, color_space: str = "Linear Rec.709",
             background=(0.0, 0.0, 0.0), pixels_per_degree: float = 67.0, backend: str = "auto") -> np.ndarray:
    """(H, W) FLIP error in [0, 1] (Andersson et al. 2020, "FLIP: A Difference Evaluator for
    Alternating Images", HPG; NVIDIA's ``flip-evaluator``) of the two renders as a display shows
    them: each composited over ``background``, in Rec.709, sRGB-encoded and clamped (LDR-FLIP,
    the 'Standard' view), 67 pixels per degree (FLIP's default: a 0.7 m wide 4K screen at 0.7 m).
    ``a`` is the reference.

    ``backend``: 'numpy' calls NVIDIA's ``flip_evaluator`` (the reference); 'numba' the compiled
    FLIP of phong_core/jit/flip.py, which filters each image once and keeps its half of the
    computation (``_flip_half``), so an image compared with several others (Blender's native
    image against every shading mode and fit, the core's against both engines) is filtered
    once: equal to the reference within 1e-4 per pixel, 1e-3 where the colour term is within
    rounding of 0 (tests/core/test_flip_compiled.py);
    'auto': numba where it loads."""
    if backend not in ("numpy", "numba", "auto"):
        raise ValueError(f"backend {backend!r} is not one of ['numpy', 'numba', 'auto']")

    def linear(rgba):  # composited, in Rec.709, clamped: what the display shows, before its encoding
        rgba = np.asarray(rgba, dtype=np.float64)
        rgb = rgba[..., :3] + (1.0 - np.clip(rgba[..., 3:4], 0.0, 1.0)) * np.asarray(background, dtype=np.float64)
        return np.clip(colour_mod.to_rec709(rgb, color_space), 0.0, 1.0)

    def display(rgba):
        return np.ascontiguousarray(colour_mod.srgb_encode(linear(rgba)), dtype=np.float32)

    if backend != "numpy" and _compiled_metrics() is not None:
        from .jit import flip as jflip  # noqa: PLC0415 - numba loads (checked above)

        # the linear values themselves: FLIP's first step decodes the sRGB encoding again
        ref = _flip_half(np.ascontiguousarray(linear(a_rgba), dtype=np.float32), pixels_per_degree)
        test = _flip_half(np.ascontiguousarray(linear(b_rgba), dtype=np.float32), pixels_per_degree)
        return np.asarray(jflip.flip_from_features(ref, test), dtype=np.float64)
    if backend == "numba":
        from . import jit  # noqa: PLC0415

        raise RuntimeError(f"backend 'numba': {jit.status()}")
    import flip_evaluator  # noqa: PLC0415 - optional, the batch's venv has it

    error, _, _ = flip_evaluator.evaluate(display(a_rgba), display(b_rgba), "LDR", inputsRGB=True, applyMagma=False,
                                          computeMeanError=False, parameters={"ppd": float(pixels_per_degree)})
    return np.asarray(error, dtype=np.float64).reshape(a_rgba.shape[:2])


_FLIP_HALVES: dict = {}  # (digest, shape, ppd) -> one display image's filtered half of FLIP
_FLIP_BYTES = 256 * 2**20  # at most this much kept (a 1080p image's half is 41 MB)
_FLIP_LOCK = threading.Lock()


def _flip_half(rgb: np.ndarray, ppd: float) -> np.ndarray:
    """phong_core.jit.flip.image_features of ``rgb`` (float32 linear Rec.709 in [0, 1]), computed
    once per distinct image (keyed by a digest of its pixels) while it is among the most recent
    ones."""
    import hashlib  # noqa: PLC0415

    from .jit import flip as jflip  # noqa: PLC0415

    key = (hashlib.blake2b(rgb.tobytes(), digest_size=20).digest(), rgb.shape, float(ppd))
    with _FLIP_LOCK:
        hit = _FLIP_HALVES.pop(key, None)
        if hit is not None:
            _FLIP_HALVES[key] = hit  # most recent last
            return hit
    half = jflip.image_features(rgb, ppd, linear=True)
    with _FLIP_LOCK:
        _FLIP_HALVES[key] = half
        while sum(v.nbytes for v in _FLIP_HALVES.values()) > _FLIP_BYTES and len(_FLIP_HALVES) > 1:
            _FLIP_HALVES.pop(next(iter(_FLIP_HALVES)))
    return half


def _stats(x: np.ndarray, keys=("mean", "p95", "p99", "p999", "max")) -> dict:
    if x.size == 0:
        return {k: 0.0 for k in keys}
    q = {"p95": 95.0, "p99": 99.0, "p999": 99.9}
    wanted = [k for k in keys if k in q]
    # one partition for every percentile (np.percentile of each alone sorts the data each time)
    values = dict(zip(wanted, np.percentile(x, [q[k] for k in wanted]))) if wanted else {}
    out = {}
    for k in keys:
        if k == "mean":
            out[k] = float(x.mean())
        elif k == "max":
            out[k] = float(x.max())
        else:
            out[k] = float(values[k])
    return out


def oiio_compare(a: np.ndarray, b: np.ndarray) -> dict:
    """OpenImageIO's ImageBufAlgo.compare of two (H, W, C) float images.

    Empty when OpenImageIO is not installed (Blender 3.4's Python has none): it is a second
    opinion, the CIEDE2000 statistics do not depend on it.
    """
    try:
        import OpenImageIO as oiio  # noqa: PLC0415
    except ImportError:
        return {}

    def buf(x):
        x = np.ascontiguousarray(x, dtype=np.float32)
        spec = oiio.ImageSpec(x.shape[1], x.shape[0], x.shape[2], "float")
        ib = oiio.ImageBuf(spec)
        ib.set_pixels(oiio.ROI(), x)
        return ib

    r = oiio.ImageBufAlgo.compare(buf(a), buf(b), 1.0 / 255.0, 1.0 / 255.0)
    return {"meanerror": float(r.meanerror), "rms_error": float(r.rms_error), "PSNR": float(r.PSNR),
            "maxerror": float(r.maxerror), "maxx": int(r.maxx), "maxy": int(r.maxy), "maxc": int(r.maxc),
            "nfail_1_255": int(r.nfail)}


METRICS = ("hyab", "flip")


def _compiled_metrics():
    """phong_core/jit/metrics.py, or None where numba does not load."""
    from . import jit  # noqa: PLC0415

    if not jit.available():
        return None
    from .jit import metrics as mod  # noqa: PLC0415 - numba is optional

    return mod


PARALLEL_PIXELS = 1 << 18  # from here the compiled loop runs on several threads (a 512x512 image)


def pixel_differences(rgb_a: np.ndarray, rgb_b: np.ndarray, color_space: str = "Linear Rec.709",
                      backend: str = "auto", threads: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(CIEDE2000, HyAB, ΔE ITP) of each pixel pair of the (n, 3) linear RGB arrays.

    ``backend``: 'numpy' computes with colour-science (the reference); 'numba' with the compiled
    loop of phong_core/jit/metrics.py (one pass, the same formulas; equal to the reference
    within a few ulp, tests/core/test_compare_compiled.py), which needs neither colour-science
    nor its import time; 'auto': numba where it loads. The compiled loop releases the GIL: from
    PARALLEL_PIXELS pixels on it runs over ``threads`` contiguous slices at once (0: one per
    core, at most 8), each pixel's values the same whatever the slicing."""
    if backend not in ("numpy", "numba", "auto"):
        raise ValueError(f"backend {backend!r} is not one of ['numpy', 'numba', 'auto']")
    rgb_a = np.ascontiguousarray(rgb_a, dtype=np.float64).reshape(-1, 3)
    rgb_b = np.ascontiguousarray(rgb_b, dtype=np.float64).reshape(-1, 3)
    mod = _compiled_metrics() if backend != "numpy" else None
    if backend == "numba" and mod is None:
        from . import jit  # noqa: PLC0415

        raise RuntimeError(f"backend 'numba': {jit.status()}")
    if mod is None:
        if not rgb_a.size:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        lab_a, lab_b = lab_from_rgb(rgb_a, color_space), lab_from_rgb(rgb_b, color_space)
        return (_delta_e2000_lab(lab_a, lab_b), _delta_e_hyab_lab(lab_a, lab_b),
                delta_e_itp(rgb_a, rgb_b, color_space))
    n = rgb_a.shape[0]
    out = np.empty((n, 3))
    constants = (colour_mod.xyz_d65_matrix(color_space), colour_mod.xy_to_xyz(colour_mod.D65_XY),
                 colour_mod.rgb_matrix(color_space, "Linear Rec.2020"), REFERENCE_WHITE_NITS,
                 ICTCP_RGB_TO_LMS, ICTCP_LMS_P_TO_ICTCP)
    from .render import worker_threads  # noqa: PLC0415 - the renderer's own count (render imports much)

    parts = max(1, min(worker_threads(threads), n // (PARALLEL_PIXELS // 2))) if n >= PARALLEL_PIXELS else 1
    if parts == 1:
        if n:
            mod.pair_metrics(rgb_a, rgb_b, *constants, out)
        return out[:, 0], out[:, 1], out[:, 2]
    from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415

    cuts = np.linspace(0, n, parts + 1).astype(np.int64)
    with ThreadPoolExecutor(parts, thread_name_prefix="phong-metrics") as pool:
        for f in [pool.submit(mod.pair_metrics, rgb_a[i:j], rgb_b[i:j], *constants, out[i:j])
                  for i, j in zip(cuts[:-1], cuts[1:])]:
            f.result()
    return out[:, 0], out[:, 1], out[:, 2]


# ITU-R BT.2100-2 table 6: linear Rec.2020 -> LMS and PQ-encoded LMS -> ICtCp
ICTCP_RGB_TO_LMS = np.array([[1688, 2146, 262], [683, 2951, 462], [99, 309, 3688]]) / 4096
ICTCP_LMS_P_TO_ICTCP = np.array([[2048, 2048, 0], [6610, -13613, 7003], [17933, -17390, -543]]) / 4096


def compare(a_rgba: np.ndarray, b_rgba: np.ndarray, color_space: str = "Linear Rec.709",
            same_surface: np.ndarray | None = None, metrics=(), background=(0.0, 0.0, 0.0),
            backend: str = "auto") -> Comparison:
    """Compare two (H, W, 4) linear renders (alpha = coverage).

    ``same_surface``: optional (H, W) bool, False where the two images show different surfaces;
    those pixels are counted as visibility mismatches and left out of the ΔE statistics.
    ``metrics``: also ``"hyab"`` (ΔE HyAB) and ``"flip"`` (FLIP, over the display image composited
    over ``background``), for differences too large for CIEDE2000, statistics over the same
    pixels. ``backend``: how the per-pixel differences (``pixel_differences``) and FLIP
    (``flip_map``) are computed."""
    unknown = set(metrics) - set(METRICS)
    if unknown:
        raise ValueError(f"unknown metric(s) {sorted(unknown)}; known: {list(METRICS)}")
    if a_rgba.shape != b_rgba.shape:
        raise ValueError(f"image sizes differ: {a_rgba.shape[1]}x{a_rgba.shape[0]} vs {b_rgba.shape[1]}x{b_rgba.shape[0]}")
    if a_rgba.ndim != 3 or a_rgba.shape[2] != 4:
        raise ValueError(f"expected (H, W, 4) RGBA images, got shape {a_rgba.shape}")
    # the images as given (a render's float32): only the alpha planes, and the pixels compared,
    # are made float64 (the values are those of a float64 copy of the whole image)
    a_in, b_in = np.asarray(a_rgba), np.asarray(b_rgba)
    if a_in.dtype not in (np.float32, np.float64) or b_in.dtype not in (np.float32, np.float64):
        a_in, b_in = a_in.astype(np.float64), b_in.astype(np.float64)
    alpha_a, alpha_b = a_in[..., 3].astype(np.float64), b_in[..., 3].astype(np.float64)
    cov_a, cov_b = alpha_a >= 0.5, alpha_b >= 0.5
    mismatch = cov_a != cov_b
    covered = (alpha_a >= 0.999) & (alpha_b >= 0.999)
    if same_surface is not None:
        same_surface = np.asarray(same_surface, dtype=bool)
        if same_surface.shape != covered.shape:
            raise ValueError(f"same_surface has shape {same_surface.shape}, the images {covered.shape}")
        visibility = covered & ~same_surface
    else:
        visibility = np.zeros_like(covered)
    both = covered & ~visibility
    # every per-pixel difference in one pass over the covered pixels (CIE Lab once per image)
    de_all, hyab_all, itp_all = pixel_differences(a_in[covered][:, :3], b_in[covered][:, :3], color_space,
                                                  backend)
    in_both = both[covered]  # the compared pixels among the covered ones, in the same order
    heat = np.full(a_in.shape[:2], np.nan)
    heat[covered] = de_all
    de = heat[both]
    ra, rb = a_in[both][:, :3].astype(np.float64), b_in[both][:, :3].astype(np.float64)
    itp = itp_all[in_both]
    extra = {}
    if same_surface is not None:
        extra = dict(delta_e2000_all=_stats(de_all), above_jnd_all=float((de_all > JND).mean()) if de_all.size else 0.0)
    if "hyab" in metrics:
        heat_hyab = np.full(a_in.shape[:2], np.nan)
        heat_hyab[both] = hyab_all[in_both]
        extra.update(delta_e_hyab=_stats(heat_hyab[both]), heat_hyab=heat_hyab)
    if "flip" in metrics:
        full = flip_map(a_in, b_in, color_space, background, backend=backend)
        heat_flip = np.where(both, full, np.nan)
        extra.update(flip=_stats(heat_flip[both]), heat_flip=heat_flip)
    return Comparison(
        delta_e2000=_stats(de),
        above_jnd=float((de > JND).mean()) if de.size else 0.0,
        delta_e_itp=_stats(itp, ("mean", "p99", "max")),
        coverage_mismatch=float(mismatch.mean()),
        coverage_mismatch_pixels=int(mismatch.sum()),
        pixels_compared=int(both.sum()),
        # float32, as OpenImageIO is given them (a float64 copy first rounds to the same values)
        oiio=oiio_compare(np.where(both[..., None], a_in[..., :3].astype(np.float32, copy=False), np.float32(0.0)),
                          np.where(both[..., None], b_in[..., :3].astype(np.float32, copy=False), np.float32(0.0))),
        max_abs_linear=float(np.abs(ra - rb).max()) if ra.size else 0.0,
        heat=heat,
        visibility_mismatch=float(visibility.mean()),
        visibility_mismatch_pixels=int(visibility.sum()),
        visibility=visibility,
        **extra,
    )


def warm_up() -> None:
    """Compile the comparison's loops (phong_core/jit/metrics.py, flip.py), or load them from
    numba's cache, on a 4 x 4 pair of images: the batch calls it in a thread of its own at its
    start, while its workers start Blender, so a first batch (an empty cache: ~8 s of compiling)
    does not hold its first comparisons waiting. Nothing where numba does not load."""
    if _compiled_metrics() is None:
        return
    a = np.zeros((4, 4, 4), dtype=np.float32)
    a[..., 3] = 1.0
    b = a.copy()
    b[..., 0] = 0.5
    compare(a, b, metrics=METRICS)


def same_surface(blender_ids: np.ndarray, objects, core_surface: np.ndarray) -> np.ndarray | None:
    """(H, W) bool: False where Blender shows another surface than the core.

    ``blender_ids`` (H, W, 2): object number and polygon index per pixel from Blender's
    surface-id render (-1 where empty, object 0 where Blender could not tell); ``objects``: the
    object number of each core mesh (0: none); ``core_surface`` (H, W, 2): the core's mesh
    index and polygon index per pixel (RenderResult.surface; -1 where empty, -2 where fog-culled).
    Pixels of objects that either side cannot identify count as the same surface; so do the
    core's fog-culled pixels (fogcull.FOGGED: a culled mesh covers them, which polygon is not
    known) where Blender shows a surface: they are compared as the pixels they are (Blender's
    background there is a visibility mismatch). None when the sizes differ."""
    ids = np.asarray(blender_ids)
    if ids.shape != core_surface.shape:
        return None
    number = np.asarray(list(objects) + [0], dtype=np.int64)  # per core mesh; index -1: none
    core_obj = np.where(core_surface[..., 0] >= 0, number[core_surface[..., 0]], -1)
    fogged = (core_surface[..., 0] == -2) & (ids[..., 0] != -1)  # -2: fogcull.FOGGED
    unknown = (ids[..., 0] == 0) | (core_obj == 0) | fogged
    return unknown | ((ids[..., 0] == core_obj) & (ids[..., 1] == core_surface[..., 1]))


def write_heatmap(path, heat: np.ndarray, vmax: float | None = None, title: str = "ΔE2000",
                  marks: np.ndarray | None = None) -> float:
    """A ΔE heat-map PNG: heatmap.heat_srgb's colours (grey: not compared, cyan: ``marks``, the
    visibility mismatches) one image pixel per PNG pixel, and to its right a colour bar from 0 to
    the scale's top with its ticks and ``title``. Returns the scale's top.

    Everything is placed by numpy: the bar's colours and frame, and its text, whose glyphs are
    rasterised by matplotlib's font renderer (FreeType, the font matplotlib uses; each label
    once) at the ticks matplotlib's locator and formatter choose for a colour bar of that
    height; no figure is drawn (drawing one for each map's own scale was ~40 ms a map)."""
    from .heatmap import heat_srgb8  # noqa: PLC0415
    from .imageio import write_png8  # noqa: PLC0415

    code, vmax = heat_srgb8(heat, vmax, marks)
    h, w = heat.shape
    bar = _colour_bar(h, title, vmax)  # (max(h, 60), BAR_WIDTH, 3) uint8 on white
    pad, bh, bw = 6, bar.shape[0], bar.shape[1]
    out = np.full((max(h, bh) + 2 * pad, pad + w + bw + pad, 3), 255, dtype=np.uint8)
    y = pad + (max(h, bh) - h) // 2
    out[y:y + h, pad:pad + w] = code
    y = pad + (max(h, bh) - bh) // 2
    out[y:y + bh, pad + w:pad + w + bw] = bar
    write_png8(path, out)
    return vmax


BAR_WIDTH = 90  # pixels: the colour bar's strip beside a heat map (the bar, its ticks, labels and title)
BAR_DPI = 100  # the text's size: matplotlib's default 10 pt at 100 dots per inch
_BAR_LOCK = threading.Lock()  # FreeType font objects are not shared between threads
_GLYPHS: dict = {}  # (text, rotated) -> (h, w) uint8 coverage
_BASES: dict = {}  # (bar height, title) -> (base strip (bh, BAR_WIDTH, 3) uint8, geometry)


def _text_mask(text: str, rotated: bool = False) -> np.ndarray:
    """(h, w) uint8 coverage of ``text`` in matplotlib's default font and size at BAR_DPI, as its
    Agg backend rasterises it (antialiased, its hinting); ``rotated``: turned a quarter turn
    anticlockwise (read bottom to top, as an axis label)."""
    key = (text, rotated)
    with _BAR_LOCK:
        hit = _GLYPHS.get(key)
        if hit is None:
            import matplotlib as mpl  # noqa: PLC0415
            from matplotlib.backends.backend_agg import get_hinting_flag  # noqa: PLC0415
            from matplotlib.font_manager import FontProperties, findfont, get_font  # noqa: PLC0415

            font = get_font(findfont(FontProperties()))
            font.clear()
            font.set_size(float(mpl.rcParams["font.size"]), BAR_DPI)
            font.set_text(text, 0.0, flags=get_hinting_flag())
            font.draw_glyphs_to_bitmap(antialiased=True)
            img = np.array(font.get_image(), dtype=np.uint8)
            ys, xs = np.nonzero(img)
            img = img[ys.min():ys.max() + 1, xs.min():xs.max() + 1] if ys.size else img[:1, :1]
            hit = np.ascontiguousarray(np.rot90(img)) if rotated else img
            if len(_GLYPHS) >= 512:
                _GLYPHS.clear()
            _GLYPHS[key] = hit
    return hit


def _stamp(strip: np.ndarray, mask: np.ndarray, top: int, left: int) -> int:
    """Black text of coverage ``mask`` over ``strip`` at (top, left), clipped to the strip;
    returns the column after its right edge."""
    h, w = mask.shape
    y0, x0 = max(top, 0), max(left, 0)
    y1, x1 = min(top + h, strip.shape[0]), min(left + w, strip.shape[1])
    if y1 > y0 and x1 > x0:
        cover = mask[y0 - top:y1 - top, x0 - left:x1 - left, None].astype(np.float64) / 255.0
        region = strip[y0:y1, x0:x1].astype(np.float64)
        strip[y0:y1, x0:x1] = np.rint(region * (1.0 - cover)).astype(np.uint8)
    return left + w


def _bar_base(bh: int, title: str):
    """The parts of a colour bar that do not depend on its scale: the strip with the colour
    gradient (inferno's 256 entries, 0 at the bottom) in a black frame, and its geometry."""
    key = (bh, title)
    with _BAR_LOCK:
        hit = _BASES.get(key)
    if hit is not None:
        return hit
    from .heatmap import inferno_srgb  # noqa: PLC0415

    margin = min(0.08, 10.0 / bh)  # the bar's place in its strip, as the matplotlib figure had it
    left, right = round(0.06 * BAR_WIDTH), round(0.22 * BAR_WIDTH)
    top = round(margin * bh)
    bottom = bh - top
    strip = np.full((bh, BAR_WIDTH, 3), 255, dtype=np.uint8)
    table = np.clip(np.rint(inferno_srgb(np.linspace(0.0, 1.0, 256)) * 255.0), 0, 255).astype(np.uint8)
    t = (bottom - 0.5 - np.arange(top, bottom)) / (bottom - top)  # each row's value over the scale
    strip[top:bottom, left:right] = table[np.clip((t * 256).astype(np.intp), 0, 255)][:, None]
    strip[top - 1, left - 1:right + 1] = strip[bottom, left - 1:right + 1] = 0  # the frame
    strip[top - 1:bottom + 1, left - 1] = strip[top - 1:bottom + 1, right] = 0
    hit = (strip, {"left": left, "right": right, "top": top, "bottom": bottom})
    with _BAR_LOCK:
        if len(_BASES) >= 16:
            _BASES.clear()
        _BASES[key] = hit
    return hit


def bar_ticks(vmax: float, length_px: int) -> tuple[np.ndarray, list[str], str]:
    """(tick values, their labels, the axis' offset text) of a colour bar from 0 to ``vmax``
    ``length_px`` pixels long at BAR_DPI: matplotlib's choice for a colour bar's axis (its
    AutoLocator: MaxNLocator with steps 1, 2, 2.5, 5, 10 and a tick per 2 label heights; its
    ScalarFormatter), made without drawing a figure."""
    import matplotlib as mpl  # noqa: PLC0415
    from matplotlib.ticker import MaxNLocator, ScalarFormatter  # noqa: PLC0415

    size = float(mpl.rcParams["ytick.labelsize"] if isinstance(mpl.rcParams["ytick.labelsize"], (int, float))
                 else mpl.rcParams["font.size"])
    nbins = int(np.clip(np.floor(length_px / BAR_DPI * 72.0 / (2.0 * size)), 1, 9))
    locator = MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10])
    locator.create_dummy_axis()
    locator.axis.set_view_interval(0.0, vmax)
    ticks = np.asarray(locator.tick_values(0.0, vmax), dtype=np.float64)
    tol = 1e-10 * vmax
    ticks = ticks[(ticks >= -tol) & (ticks <= vmax + tol)]
    fmt = ScalarFormatter()
    fmt.create_dummy_axis()
    fmt.axis.set_view_interval(0.0, vmax)
    fmt.axis.set_data_interval(0.0, vmax)
    labels = fmt.format_ticks(list(ticks))
    return ticks, labels, fmt.get_offset()


def _colour_bar(h: int, title: str, vmax: float) -> np.ndarray:
    """(max(h, 60), BAR_WIDTH, 3) uint8: a colour bar beside a heat map h pixels tall, 0 to
    ``vmax``, with its ticks, their labels and ``title`` (read bottom to top) at its right."""
    bh = max(h, 60)
    base, g = _bar_base(bh, title)
    strip = base.copy()
    left, right, top, bottom = g["left"], g["right"], g["top"], g["bottom"]
    tick_px = round(3.5 * BAR_DPI / 72.0)  # matplotlib's tick length and pad: 3.5 pt
    ticks, labels, offset = bar_ticks(vmax, bottom - top)
    text_right = right + 2 * tick_px
    for v, label in zip(ticks, labels):
        row = int(round(bottom - v / vmax * (bottom - top + 1)))
        row = min(max(row, top - 1), bottom)
        strip[row, right:right + tick_px] = 0
        mask = _text_mask(label)
        text_right = max(text_right, _stamp(strip, mask, row - mask.shape[0] // 2, right + 2 * tick_px))
    if offset:  # a common factor of the labels (e.g. 1e6), above the bar as matplotlib puts it
        mask = _text_mask(offset)
        _stamp(strip, mask, max(top - 1 - mask.shape[0] - 1, 0), left)
    mask = _text_mask(title, rotated=True)
    _stamp(strip, mask, (top + bottom) // 2 - mask.shape[0] // 2, text_right + round(4.0 * BAR_DPI / 72.0))
    return strip
