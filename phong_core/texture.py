"""Image textures on the colour inputs: per-pixel Kd, Ka, Ke from an image at the surface's UV.

A material's ``diffuse_texture`` / ``ambient_texture`` / ``emission_texture`` names a texture of
``Scene.textures``; where set, the coefficient at a point is the material's colour times the
texture's colour at the point's UV (the material's colour is then the factor: Principled's
1 - Metallic, an emission strength). UVs are per corner (``Mesh.uvs``) and interpolated with the
sample's barycentrics, which the renderer computes perspective-correct (the ray-face
intersection), so textures are perspective-correct as in OpenGL and Blender. Gouraud lights each
corner with the coefficients at the corner's own UV; flat (centroid) lights a polygon at its
centre with them at the mean UV of its corners (``TextureSet.polygon_uv``, Blender's face-domain
average), flat at the provoking vertex at that vertex's UV.

Sampling follows Blender's Image Texture node (Cycles' image lookup):
- pixel (i, j) of a W x H image covers u in [i / W, (i + 1) / W), row j counted from the bottom
  (v = 0 is the image's bottom row);
- Closest: the pixel under (u W, v H); Linear: bilinear between the four pixel centres around
  (u W - 1/2, v H - 1/2); Cubic: the uniform cubic B-spline over the 4 x 4 pixels around it,
  weights (1 - t)^3 / 6, (3 t^3 - 6 t^2 + 4) / 6, (-3 t^3 + 3 t^2 + 3 t + 1) / 6, t^3 / 6
  (an approximating spline: it smooths, it does not pass through the pixel values);
- extension: REPEAT wraps pixel indices, EXTEND clamps them to the edge, MIRROR reflects them,
  CLIP reads 0 for pixels beyond the edge, so Linear and Cubic fade to 0 over the half pixel
  (Linear) or pixel and a half (Cubic) outside [0, 1]^2 rather than cutting there, as Cycles does
  (measured: a hard cut at [0, 1] differs from Cycles by up to 0.069 there, this by 1.5e-4 as is);
- ``pixels`` hold the colours in the scene's working space (the extraction converts them from
  the image's colour space); with ``srgb_encoded`` they are the image's sRGB-encoded values,
  interpolated as such and decoded after the lookup (8-bit sRGB images, as Cycles keeps them),
  or, with ``srgb_decode_first``, decoded pixel by pixel and then interpolated: a GPU's sRGB
  texture format (EEVEE uploads 8-bit sRGB images as SRGB8_A8, whose texels the GPU decodes
  before it filters them; measured in tests/blender/test_blender_textures_eevee.py).
  ``for_engine`` sets that order for the engine a core image is compared with.
"""

from __future__ import annotations

import numpy as np

INTERPOLATIONS = ("Closest", "Linear", "Cubic")
EXTENSIONS = ("REPEAT", "EXTEND", "CLIP", "MIRROR")
MISSING_COLOUR = (1.0, 0.0, 1.0)  # Blender draws a missing image magenta


def srgb_to_linear(c):
    """The sRGB transfer function (IEC 61966-2-1), applied per channel; negative values give 0,
    as Cycles decodes them (an interpolated image's Cubic or CLIP taps)."""
    c = np.asarray(c)
    return np.where(c <= 0.04045, np.maximum(c, 0.0) / 12.92, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    """The sRGB encoding (IEC 61966-2-1), the inverse of ``srgb_to_linear``, per channel."""
    c = np.asarray(c)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.maximum(c, 0.0031308) ** (1.0 / 2.4) - 0.055)


def _wrap(i, n, extension):
    if extension == "REPEAT":
        return np.mod(i, n), None
    if extension == "EXTEND":
        return np.clip(i, 0, n - 1), None
    if extension == "MIRROR":
        period = np.mod(i, 2 * n)
        return np.where(period < n, period, 2 * n - 1 - period), None
    inside = (i >= 0) & (i < n)  # CLIP
    return np.clip(i, 0, n - 1), inside


def _weights(t, interpolation):
    if interpolation == "Linear":
        return (1.0 - t, t)
    t2, t3 = t * t, t * t * t
    return ((1.0 - t) ** 3 / 6.0, (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0, (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t3 / 6.0)


def sample(pixels: np.ndarray, u, v, interpolation: str = "Linear", extension: str = "REPEAT",
           srgb_encoded: bool = False, srgb_decode_first: bool = False) -> np.ndarray:
    """The colour (3, N) of the image ``pixels`` ((H, W, C) float, row 0 at the bottom, C >= 3)
    at texture coordinates ``u``, ``v`` ((N,) each), as Blender's Image Texture node samples it.
    ``srgb_encoded``: the pixels are sRGB-encoded, decoded after the interpolation (Cycles) or,
    with ``srgb_decode_first``, before it (a GPU's sRGB texture, EEVEE)."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    H, W = pixels.shape[:2]
    img = pixels[..., :3]
    if srgb_encoded and srgb_decode_first:
        img = srgb_to_linear(np.asarray(img, dtype=np.float64))
        srgb_encoded = False
    if interpolation == "Closest":
        x, y = np.floor(u * W).astype(np.int64), np.floor(v * H).astype(np.int64)
        ix, okx = _wrap(x, W, extension)
        iy, oky = _wrap(y, H, extension)
        out = img[iy, ix].astype(np.float64)
        if extension == "CLIP":
            out *= (okx & oky)[:, None]
    else:
        x, y = u * W - 0.5, v * H - 0.5
        fx, fy = np.floor(x), np.floor(y)
        tx, ty = x - fx, y - fy
        wx, wy = _weights(tx, interpolation), _weights(ty, interpolation)
        first = 0 if interpolation == "Linear" else -1
        x0, y0 = fx.astype(np.int64) + first, fy.astype(np.int64) + first
        out = np.zeros((u.shape[0], 3))
        for b, wyb in enumerate(wy):
            iy, oky = _wrap(y0 + b, H, extension)
            for a, wxa in enumerate(wx):
                ix, okx = _wrap(x0 + a, W, extension)
                w = wxa * wyb
                if extension == "CLIP":
                    w = w * (okx & oky)
                out += img[iy, ix] * w[:, None]
    if srgb_encoded:
        out = srgb_to_linear(out)
    return out.T


def for_engine(scene, engine: str, shader_textures: bool = True):
    """``scene`` with its sRGB-encoded textures sampled as ``engine`` samples them: 'cycles'
    decodes after the interpolation, 'eevee' decodes each pixel before it (its GPU's sRGB
    texture). ``shader_textures`` False: the textures are read by Geometry Nodes on the CPU
    (the Gouraud and flat node setups), which decode after the interpolation in either engine.
    The scene itself when nothing changes."""
    from dataclasses import replace  # noqa: PLC0415

    first = engine.strip().upper() in ("EEVEE", "BLENDER_EEVEE", "BLENDER_EEVEE_NEXT") and shader_textures
    if not any(t.srgb_encoded and t.srgb_decode_first != first for t in scene.textures):
        return scene
    return replace(scene, textures=type(scene.textures)(
        replace(t, srgb_decode_first=first) if t.srgb_encoded else t for t in scene.textures))


def gpu_decoded(scene) -> bool:
    """Whether how an engine decodes sRGB textures changes ``scene``'s image (it has an
    sRGB-encoded texture that is filtered: Linear or Cubic)."""
    return any(t.srgb_encoded and t.interpolation != "Closest" and t.pixels.shape[0] * t.pixels.shape[1] > 1
               for t in scene.textures)


class TextureSet:
    """The textures of a scene as the shading stage uses them: per material the texture of each
    textured coefficient, and the corner UVs of the flattened faces."""

    KINDS = ("ambient", "diffuse", "emission")

    def __init__(self, scene):
        names = {t.name: i for i, t in enumerate(scene.textures)}
        self.textures = scene.textures
        mats = scene.materials or ()
        self.index = {k: np.array([names.get(getattr(m, f"{k}_texture") or "", -1) for m in mats] or [-1],
                                  dtype=np.int64) for k in self.KINDS}
        parts = []
        for m in scene.meshes:
            uv = m.uvs if m.uvs is not None else np.zeros((m.triangle_count, 3, 2))
            parts.append(np.asarray(uv, dtype=np.float64).reshape(m.triangle_count, 3, 2))
        self.corner_uvs = np.concatenate(parts) if parts else np.zeros((0, 3, 2))
        self._decoded: dict[int, np.ndarray] = {}

    def _pixels(self, t: int):
        """(pixels, decode after the lookup?) of texture ``t``; a texture decoded before the
        lookup is decoded once."""
        tex = self.textures[t]
        if not (tex.srgb_encoded and tex.srgb_decode_first):
            return tex.pixels, tex.srgb_encoded
        if t not in self._decoded:
            self._decoded[t] = srgb_to_linear(np.asarray(tex.pixels[..., :3], dtype=np.float64))
        return self._decoded[t], False

    def uv(self, faces: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """(2, N) UV of points with barycentrics ``bary`` (3, N) in the (global) ``faces``."""
        c = self.corner_uvs.take(faces, axis=0)  # (N, 3, 2)
        return (c * np.asarray(bary, dtype=np.float64).T[:, :, None]).sum(axis=1).T

    def polygon_uv(self, geometry, faces: np.ndarray) -> np.ndarray:
        """(2, n) UV of flat shading for the (global) ``faces``: the mean UV of each one's
        polygon's distinct corners (geometry.face_polygon), as Blender's face domain averages
        a corner attribute, where the flat-shading point is the polygon's centre; a triangle's
        mean UV without polygons. Per polygon, made once."""
        if geometry.face_polygon is None:
            return self.uv(faces, np.full((3, faces.shape[0]), 1.0 / 3.0))
        if getattr(self, "_polygon_uv", None) is None:
            poly = geometry.face_polygon
            npoly = int(poly.max()) + 1 if poly.size else 0
            corners = self.corner_uvs.reshape(-1, 2)  # corner k of face f at 3 f + k
            key = (poly[:, None] * geometry.positions.shape[0] + geometry.triangles).ravel()
            _, first = np.unique(key, return_index=True)  # a polygon's corner: one vertex, one UV
            owner = poly.repeat(3)[first]
            count = np.maximum(np.bincount(owner, minlength=npoly), 1).astype(np.float64)
            self._polygon_uv = np.stack([np.bincount(owner, weights=corners[first, k], minlength=npoly) / count
                                         for k in range(2)])
        return self._polygon_uv[:, geometry.face_polygon.take(faces)]

    def apply(self, mat, mat_index, faces, bary, uv=None):
        """``mat`` (lighting.MaterialArrays) with its textured colours multiplied per point
        (at the points' barycentrics ``bary`` in ``faces``, or at the given (2, N) ``uv``)."""
        from dataclasses import replace  # noqa: PLC0415

        n = faces.shape[0]
        changes = {}
        for kind in self.KINDS:
            idx = self.index[kind]
            if not (idx >= 0).any():
                continue
            per_point = idx[mat_index] if mat_index is not None else np.full(n, idx[0])
            if not (per_point >= 0).any():
                continue
            if uv is None:
                uv = self.uv(faces, bary)
            base = getattr(mat, kind)
            col = np.array(np.broadcast_to(base, (3, n)), dtype=base.dtype)
            for t in np.unique(per_point[per_point >= 0]):
                sel = per_point == t
                tex = self.textures[int(t)]
                pixels, encoded = self._pixels(int(t))
                col[:, sel] *= sample(pixels, uv[0, sel], uv[1, sel], tex.interpolation, tex.extension,
                                      encoded).astype(base.dtype)
            changes[kind] = col
        return replace(mat, **changes) if changes else mat
