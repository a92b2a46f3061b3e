"""Where Blender's renderers round what the core computes exactly (measured; no bpy here).

docs/blender-parity.md gives the evidence (scripts/blender_precision_probe.py reruns it on any
Blender). Each effect is reproduced here on the core's side, so a parity test can show that,
once it is applied, core and Blender agree at float32 precision, i.e. that nothing else differs.
What each Blender version does is a ``Conventions`` record in ``MEASURED`` (``conventions``
picks one for a version; ``emulate`` and ``render_target`` apply it):

- Cycles' one sample per pixel (BOX filter, width <= 0.1) does not go through the pixel centre
  but 2^-11 pixel to the right of it and 2^-11 pixel above it (Blender's image y points up):
  exactly 2^-11 in 5.3.0, 2^-11 - 2^-22 right and 2^-11 - 2^-21 up in 3.4.1, 4.2.23 and 4.5.18.
  ``cycles_sample_shift`` moves the core's camera (its shift) so that its pixel centres land there.
- Cycles 5.3.0 (not 5.0.1, 4.5.18, 4.2.23 or 3.4.1) stores vertex and corner normals
  octahedrally encoded in 2 x 16-bit integers (Cigolle et al. 2014, "A Survey of Efficient
  Representations for Independent Unit Vectors", JCGT 3(2), the 'oct' encoding; Cycles'
  ``packed_normal``), so the
  Geometry node's Normal is the barycentric blend of *quantized* corner normals: up to ~5e-5
  per component. ``octahedral_roundtrip`` is that encoding and decoding.
- Cycles shades a flat (not smooth) face with each triangle's geometric normal, not with the
  mesh's corner normals (which are the polygon's normal): the same thing for planar polygons,
  not for a non-planar n-gon, whose triangles Cycles shades apart (``cycles_flat_triangles``).
  EEVEE and geometry nodes use the corner normals.
- EEVEE uploads the normals of smooth faces as 10-bit signed normalized integers, truncated
  toward zero (int(511 x) / 511): up to 2e-3 per component (``snorm10_truncate``; flat faces
  are shaded with their exact normal, in Cycles too); its render target is
  half float with truncation toward zero (``half_truncate``): a relative error below 2^-10.
  EEVEE's float attributes are float32 (measured), and it samples the exact pixel centres.
  The same in 4.2.23, 4.5.18 and 5.3.0 (EEVEE Next and its successor; 3.4's legacy EEVEE is
  not measured: Debian's Blender has no EGL, so no EEVEE in ``blender -b``).
- EEVEE's sRGB textures are decoded by the GPU before filtering (phong_core.texture
  ``srgb_decode_first``, a property of the engine, not rounding); Mesa's llvmpipe decodes an
  8-bit sRGB texel with a cubic polynomial, not the sRGB curve (its lp_bld_format_srgb.c:
  b / (12.6 * 255) up to byte 15, else 0.3012 x^3 + 0.6935 x^2 + 0.0030 x + 0.0023, x = b / 255;
  measured 2.6-2.8 half-float steps under the exact curve at bytes 51 and 204):
  ``llvmpipe_srgb_decode``, applied by ``emulate(..., gpu="llvmpipe")``. EEVEE keeps a float
  image as a half-float texture (RGBA16F, rounded to nearest: measured 0.603827 read back as
  0.604004), decoded from sRGB by Blender on the CPU (the exact curve); ``eevee_textures``.
- Cycles' hit point is a float32 world-space intersection, off the exact one by a few float32
  spacings, which at grazing incidence grow as 1 / cos: bounded (``hit_point_bound``), not
  reproduced. Far from the origin the spacing itself is large; phong_tools.oracles.parity shows that
  part by re-rendering Blender with the scene moved to the camera.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace

import numpy as np

CYCLES_SAMPLE_OFFSET_PX = 2.0 ** -11  # right and up of the pixel centre (5.3)


@dataclass(frozen=True)
class Conventions:
    """How one Blender version rounds, as phong_tools/oracles/precision_probe.py measured it."""

    measured_on: str                 # the release the probe ran on
    cycles_sample_offset_px: tuple   # (right, up) of the pixel centre
    cycles_packed_normals: bool      # Cycles' 2 x 16-bit octahedral normals
    eevee_snorm10_normals: bool      # EEVEE's 10-bit truncated smooth normals
    eevee_half_target: bool          # EEVEE's half-float render target, toward zero


# Keyed by (major, minor): the first version the record holds for. Between two keys a version
# takes the older one's record (5.0 and 5.1 take 4.5's: 5.0.1 kept float normals, 5.1 and 5.2
# are unmeasured).
MEASURED = {
    # 3.4's EEVEE is unmeasured (no EEVEE without a display in Debian's build): taken as 4.2's
    (3, 4): Conventions("3.4.1", (2.0 ** -11 - 2.0 ** -22, 2.0 ** -11 - 2.0 ** -21), False, True, True),
    (4, 2): Conventions("4.2.23", (2.0 ** -11 - 2.0 ** -22, 2.0 ** -11 - 2.0 ** -21), False, True, True),
    (4, 5): Conventions("4.5.18", (2.0 ** -11 - 2.0 ** -22, 2.0 ** -11 - 2.0 ** -21), False, True, True),
    (5, 3): Conventions("5.3.0", (2.0 ** -11, 2.0 ** -11), True, True, True),
}


def blender_version(version=None) -> tuple:
    """``version`` as a tuple of ints ((3, 4, 1), "3.4.1", "4.5.18 LTS"), or the running
    Blender's (bpy.app.version) when None; the newest measured one outside Blender."""
    if version is None:
        bpy = sys.modules.get("bpy")  # never imported here: only read when Blender runs us
        app = getattr(bpy, "app", None)
        version = tuple(app.version) if app is not None else max(MEASURED)
    if isinstance(version, str):
        version = tuple(int(x) for x in version.split()[0].split(".") if x.isdigit())
    return tuple(int(x) for x in version)


def conventions(version=None) -> Conventions:
    """The conventions of Blender ``version`` (see ``blender_version``)."""
    key = blender_version(version)[:2]
    older = [k for k in MEASURED if k <= key]
    return MEASURED[max(older)] if older else MEASURED[min(MEASURED)]


def octahedral_roundtrip(n: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) through Cycles' 2 x 16-bit octahedral encoding and back (float32)."""
    f = np.float32
    n = np.asarray(n, dtype=f)
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    inv_l1 = f(1.0) / (np.abs(x) + np.abs(y) + np.abs(z) + f(1e-6))
    u, v = x * inv_l1, y * inv_l1
    # lower hemisphere: fold the octahedron's bottom half over its diagonals
    fu = (f(1.0) - np.abs(v)) * np.copysign(f(1.0), u)
    fv = (f(1.0) - np.abs(u)) * np.copysign(f(1.0), v)
    lower = z < 0
    u, v = np.where(lower, fu, u), np.where(lower, fv, v)
    top = 65535
    half = f(top / 2.0)
    qu = np.clip(u * half + (half + f(0.5)), 0, top).astype(np.uint32).astype(f)  # round to nearest
    qv = np.clip(v * half + (half + f(0.5)), 0, top).astype(np.uint32).astype(f)
    step = f(2.0 / top)
    du, dv = qu * step - f(1.0), qv * step - f(1.0)
    dz = f(1.0) - np.abs(du) - np.abs(dv)
    t = np.maximum(-dz, f(0.0))
    du = du + np.copysign(t, -du)
    dv = dv + np.copysign(t, -dv)
    out = np.stack([du, dv, dz], axis=-1)
    return (out / np.linalg.norm(out, axis=-1, keepdims=True)).astype(np.float64)


def snorm10_truncate(n: np.ndarray) -> np.ndarray:
    """EEVEE's normal upload: int(511 x) / 511 per component (10-bit, toward zero)."""
    return np.trunc(np.asarray(n, dtype=np.float64) * 511.0) / 511.0


def half_truncate(x: np.ndarray) -> np.ndarray:
    """float32 -> the nearest float16 toward zero -> float32 (EEVEE's render target)."""
    a = np.ascontiguousarray(x, dtype=np.float32)
    with np.errstate(over="ignore"):
        h = a.astype(np.float16)  # round to nearest even (inf beyond 65504, stepped back below)
    hf = h.astype(np.float32)
    # where rounding went away from zero, step one half-float ulp back toward zero
    away = np.abs(hf) > np.abs(a)
    bits = h.view(np.uint16).copy()
    bits[away] -= 1  # magnitudes are ordered like their bit patterns (sign bit apart)
    return np.where(np.isfinite(a), bits.view(np.float16).astype(np.float32), a)


def cycles_sample_shift(scene, dx_px: float = CYCLES_SAMPLE_OFFSET_PX, dy_up_px: float = CYCLES_SAMPLE_OFFSET_PX):
    """A copy of ``scene`` whose pixel centres are Cycles' sample positions.

    Blender's shift moves the view plane in units of the fitted axis' full extent; the plane's
    half extents (camera.view_plane) convert pixels to that unit."""
    from importlib import import_module  # noqa: PLC0415 - the core, wherever it was imported from

    camera_mod = import_module(type(scene).__module__.rsplit(".", 1)[0] + ".camera")
    r, cam = scene.render, scene.camera
    plane = camera_mod.view_plane(cam, r.width, r.height, r.pixel_aspect_x, r.pixel_aspect_y)
    fitted_full = 2.0 * (plane.hx if _horizontal(cam, r) else plane.hy)
    shift_x = cam.shift_x + dx_px * (2.0 * plane.hx / r.width) / fitted_full
    shift_y = cam.shift_y + dy_up_px * (2.0 * plane.hy / r.height) / fitted_full
    return replace(scene, camera=replace(cam, shift_x=shift_x, shift_y=shift_y))


def _horizontal(cam, r) -> bool:
    if cam.sensor_fit == "AUTO":
        return r.width * r.pixel_aspect_x >= r.height * r.pixel_aspect_y
    return cam.sensor_fit == "HORIZONTAL"


def _smooth_only(fn, n):
    n = np.asarray(n, dtype=np.float64)
    out = fn(n)
    flat = np.abs(n - n[:, :1]).max(axis=(1, 2)) < 1e-7  # three equal corner normals
    out[flat] = n[flat]
    return out


def octahedral_smooth_faces(n: np.ndarray) -> np.ndarray:
    """Corner normals (F, 3, 3) as Cycles shades them: octahedral on smooth triangles; flat
    triangles (three equal corner normals) use the geometric normal, which is never packed."""
    return _smooth_only(octahedral_roundtrip, n)


def snorm10_smooth_faces(n: np.ndarray) -> np.ndarray:
    """Corner normals as EEVEE shades them: 10-bit on smooth triangles, exact on flat ones."""
    return _smooth_only(snorm10_truncate, n)


def cycles_flat_triangles(scene):
    """A copy of ``scene`` in which every flat triangle (three equal corner normals) has its
    geometric normal (from the winding, like Cycles' Ng) as corner normals: how Cycles shades a
    flat-shaded polygon per pixel, triangle by triangle."""
    meshes = []
    for m in scene.meshes:
        n = np.asarray(m.corner_normals, dtype=np.float64)
        p = np.asarray(m.positions, dtype=np.float64)[np.asarray(m.triangles)]
        ng = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        length = np.linalg.norm(ng, axis=1, keepdims=True)
        flat = (np.abs(n - n[:, :1]).max(axis=(1, 2)) < 1e-7) & (length[:, 0] > 0)
        out = n.copy()
        out[flat] = (ng[flat] / length[flat])[:, None, :]
        meshes.append(replace(m, corner_normals=out))
    return replace(scene, meshes=tuple(meshes))


# the angle (radians) from which a flat triangle's own normal counts as apart from its polygon's
TILT_NOTE_RADIANS = 1e-3


def cycles_flat_triangle_notes(scene, tilt: float = TILT_NOTE_RADIANS) -> list[tuple[str, str]]:
    """(mesh, note) for each mesh of ``scene`` with flat (not smooth) faces whose triangles tilt
    more than ``tilt`` from their polygon's normal: Cycles shades those triangle by triangle
    (``cycles_flat_triangles``), the core, EEVEE and geometry nodes with the polygon's normal, so
    Cycles' per-pixel (Phong) runs differ there by what is Blender's convention, not the model."""
    notes = []
    for m in scene.meshes:
        n = np.asarray(m.corner_normals, dtype=np.float64)
        if n.size == 0:
            continue
        p = np.asarray(m.positions, dtype=np.float64)[np.asarray(m.triangles)]
        ng = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        length = np.linalg.norm(ng, axis=1)
        flat = (np.abs(n - n[:, :1]).max(axis=(1, 2)) < 1e-7) & (length > 0)
        if not flat.any():
            continue
        unit = n[flat, 0] / np.maximum(np.linalg.norm(n[flat, 0], axis=1, keepdims=True), 1e-30)
        cos = np.clip(np.einsum("ij,ij->i", unit, ng[flat] / length[flat, None]), -1.0, 1.0)
        angle = np.arccos(cos)
        apart = int((angle > tilt).sum())
        if apart:
            notes.append((m.name, f"Cycles shades {apart} of its {int(flat.sum())} flat triangles with their own "
                                  f"normal, up to {np.degrees(angle.max()):.3g} degrees from their non-planar "
                                  "polygon's (the core, EEVEE and geometry nodes use the polygon's): Cycles' per-pixel "
                                  "(phong) runs differ on those faces (docs/blender-parity.md, section 4)"))
    return notes


def with_normals(scene, fn):
    """A copy of ``scene`` with ``fn`` applied to every mesh's corner normals; on a mesh with
    weighted normals (an object-space mesh in Cycles) to their directions, the lengths kept
    (the packing rounds the object-space normal, whose map is nearly the same rounding)."""
    def one(m):
        if not getattr(m, "weighted_normals", False):
            return replace(m, corner_normals=fn(m.corner_normals))
        n = np.asarray(m.corner_normals, dtype=np.float64)
        length = np.linalg.norm(n, axis=2, keepdims=True)
        unit = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        return replace(m, corner_normals=fn(unit) * length)
    return replace(scene, meshes=tuple(one(m) for m in scene.meshes))


# Cycles' hit point is its float32 world-space intersection: off the exact one by up to this many
# float32 spacings of the largest world coordinate (camera or hit point) over the cosine of the
# incidence angle, as if the triangle's plane were moved that far along its normal
# (precision_probe.hit_points, worst of a unit sphere and a parity scene: 1.98 in 3.4.1, 1.94 in
# 4.2.23, 2.33 in 4.5.18 and 5.3.0). Not reproduced (it is rounding inside Embree), only bounded:
# ``hit_point_bound``.
HIT_POINT_ULPS = 2.5


def planes_moved(scene, ulps: float):
    """A copy of ``scene`` whose triangles are each moved along their geometric normal by ``ulps``
    float32 spacings of their largest world coordinate (or the camera's, if larger). The triangles
    no longer share vertices (each has its own three); corner normals are kept."""
    eye = float(np.abs(np.asarray(scene.camera.eye, dtype=np.float64)).max())
    meshes = []
    for m in scene.meshes:
        tri = np.asarray(m.triangles)
        p = np.asarray(m.positions, dtype=np.float64)[tri]  # (F, 3, 3)
        ng = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        length = np.linalg.norm(ng, axis=1, keepdims=True)
        ng = np.divide(ng, length, out=np.zeros_like(ng), where=length > 0)
        big = np.maximum(np.abs(p).max(axis=(1, 2)), eye)
        step = ulps * np.spacing(big.astype(np.float32)).astype(np.float64)
        moved = (p + (step[:, None] * ng)[:, None, :]).reshape(-1, 3)
        meshes.append(replace(m, positions=moved, triangles=np.arange(len(moved)).reshape(-1, 3)))
    return replace(scene, meshes=tuple(meshes))


def hit_point_bound(scene, render, ulps: float = HIT_POINT_ULPS) -> np.ndarray:
    """How far each pixel's colour (H, W, 3) may move while Cycles' float32 hit point stays within
    ``ulps`` spacings of the exact plane (``HIT_POINT_ULPS``): the largest change of the core's
    render with every triangle's plane moved by +ulps or -ulps. ``render(scene) -> (H, W, 4)``
    is the core's render (this module does not import the core)."""
    base = np.asarray(render(scene), dtype=np.float64)
    bound = np.zeros(base.shape[:2] + (3,))
    for sign in (1.0, -1.0):
        moved = np.asarray(render(planes_moved(scene, sign * ulps)), dtype=np.float64)
        both = (base[..., 3] > 0.999) & (moved[..., 3] > 0.999)
        bound = np.where(both[..., None], np.maximum(bound, np.abs(moved[..., :3] - base[..., :3])), bound)
    return bound


def toward(blender: np.ndarray, core: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """``blender`` with each colour channel moved toward ``core`` by at most ``bound``: what is left
    of a difference once the float32 hit point has been allowed for."""
    out = np.array(blender, dtype=np.float32, copy=True)
    d = out[..., :3] - core[..., :3]
    out[..., :3] = core[..., :3] + np.sign(d) * np.maximum(np.abs(d) - bound, 0.0)
    return out


def llvmpipe_srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """Mesa llvmpipe's decoding of 8-bit sRGB texels (values b / 255) to linear: its cubic
    approximation of the sRGB curve (module docstring)."""
    b = np.round(np.asarray(encoded, dtype=np.float64) * 255.0)
    x = b / 255.0
    poly = ((0.3012 * x + 0.6935) * x + 0.0030) * x + 0.0023
    return np.where(b <= 15.0, b / (12.6 * 255.0), poly).astype(np.float32).astype(np.float64)


def _half_nearest(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).astype(np.float16).astype(np.float64)


def eevee_textures(scene, gpu=None):
    """``scene``'s textures as EEVEE's GPU holds them: a float image as a half-float texture
    (RGBA16F, rounded to nearest; in sRGB decoded by Blender first, the exact curve), an 8-bit
    sRGB image decoded per texel by the GPU (``gpu`` 'llvmpipe': that driver's cubic,
    ``llvmpipe_srgb_decode``; otherwise the exact curve), then filtered as linear values."""
    from phong_core import texture as texture_core  # noqa: PLC0415

    out, changed = [], False
    for t in scene.textures:
        first = t.srgb_encoded and t.srgb_decode_first
        if t.float_image or first:
            px = np.array(t.pixels, dtype=np.float64, copy=True)
            if first:
                decode = llvmpipe_srgb_decode if (gpu == "llvmpipe" and not t.float_image) else texture_core.srgb_to_linear
                px[..., :3] = decode(px[..., :3])
            if t.float_image:
                px = _half_nearest(px)
            t = replace(t, pixels=px, srgb_encoded=t.srgb_encoded and not first, srgb_decode_first=False)
            changed = True
        out.append(t)
    return replace(scene, textures=type(scene.textures)(out)) if changed else scene


def gpu_name() -> str | None:
    """'llvmpipe' where the running Blender's GPU is Mesa's llvmpipe (or lavapipe), else None
    (outside Blender too)."""
    try:
        import gpu  # noqa: PLC0415

        return "llvmpipe" if "llvmpipe" in gpu.platform.renderer_get().lower() else None
    except Exception:  # noqa: BLE001 - no GPU module, no context: nothing known
        return None


def emulate(scene, engine: str, mode: str, packed_normals: bool | None = None, version=None, gpu=None):
    """The core scene as ``engine`` of Blender ``version`` sees it in shading ``mode`` (see the
    module docstring; ``version`` as for ``blender_version``: None is the running Blender).

    Normals only matter in per-pixel mode: Gouraud and flat read colours that geometry nodes
    computed from Blender's float corner normals. ``packed_normals`` overrides the version's
    Cycles normal packing (the probes compare both). ``gpu``: 'llvmpipe' reproduces that
    driver's sRGB texel decoding in EEVEE (``gpu_name`` tells the running one); EEVEE's
    half-float textures always (``eevee_textures``)."""
    c = conventions(version)
    if engine.upper() != "CYCLES":
        scene = eevee_textures(scene, gpu)
    if engine.upper() == "CYCLES":
        scene = cycles_sample_shift(scene, *c.cycles_sample_offset_px)
        if mode == "phong":
            scene = cycles_flat_triangles(scene)
        if mode == "phong" and (c.cycles_packed_normals if packed_normals is None else packed_normals):
            scene = with_normals(scene, octahedral_smooth_faces)
        return scene
    if mode == "phong" and c.eevee_snorm10_normals:
        scene = with_normals(scene, snorm10_smooth_faces)
    return scene


def render_target(rgba: np.ndarray, engine: str, version=None) -> np.ndarray:
    """The core's image (H, W, 4) as ``engine``'s render target stores it: EEVEE's half floats
    (colour channels, toward zero); Cycles writes float32 (unchanged)."""
    if engine.upper() == "CYCLES" or not conventions(version).eevee_half_target:
        return rgba
    out = np.array(rgba, dtype=np.float32, copy=True)
    out[..., :3] = half_truncate(out[..., :3])
    return out
