"""Colour spaces: scene-linear working spaces, CIE XYZ, and the sRGB display encoding.

The renderer computes in the scene's linear working space (Blender's scene setting: Linear
Rec.709 by default; Blender 5 also offers Linear Rec.2020 and ACEScg). Conversions to CIE XYZ
and between working spaces are colour-science's (``colour.RGB_to_XYZ``, ``colour.RGB_to_RGB``;
ACEScg's white, ACES ~D60, is adapted to D65 with the Bradford transform), imported only when a
comparison needs them: ``import colour`` takes seconds (it loads its plotting module and
matplotlib), and rendering or writing an image never needs it.

What the render path needs is here without colour-science, each value checked against it in
tests/core/test_colour.py:

- ``CHROMATICITIES``: the primaries and white of each working space (ITU-R BT.709, BT.2020,
  ACES TB-2014-004), for the OpenEXR 'chromaticities' attribute;
- ``srgb_encode`` / ``srgb_decode``: the IEC 61966-2-1 sRGB transfer function. The PNG encoding
  is sRGB of the Rec.709 primaries, clamped to [0, 1], which is what Blender's 'Standard' view
  transform writes.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

# Blender working-space name -> (colour-science colourspace, colour interop id)
WORKING_SPACES = {
    "Linear Rec.709": ("ITU-R BT.709", "lin_rec709_scene"),
    "Linear Rec.2020": ("ITU-R BT.2020", "lin_rec2020_scene"),
    "ACEScg": ("ACEScg", "lin_ap1_scene"),
}
# red xy, green xy, blue xy, white xy (BT.709-6 table 1; BT.2020-2 table 4; ACES AP1 with the
# ACES white, TB-2014-004)
CHROMATICITIES = {
    "Linear Rec.709": (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290),
    "Linear Rec.2020": (0.708, 0.292, 0.170, 0.797, 0.131, 0.046, 0.3127, 0.3290),
    "ACEScg": (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767),
}
D65_NAME = ("CIE 1931 2 Degree Standard Observer", "D65")


@functools.cache
def _colour():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour  # noqa: PLC0415 - heavy import, only when a conversion is asked for
    return colour


def _check(name: str) -> str:
    if name not in WORKING_SPACES:
        raise ValueError(f"unknown working colour space {name!r}; known: {sorted(WORKING_SPACES)}")
    return name


def _space(name: str):
    return _colour().RGB_COLOURSPACES[WORKING_SPACES[_check(name)][0]]


def _d65():
    observer, illuminant = D65_NAME
    return _colour().CCS_ILLUMINANTS[observer][illuminant]


def rgb_to_xyz(rgb: np.ndarray, name: str) -> np.ndarray:
    """(..., 3) linear RGB in working space ``name`` -> (..., 3) CIE XYZ (D65, Y of white = 1)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _colour().RGB_to_XYZ(np.asarray(rgb, dtype=np.float64), _space(name), illuminant=_d65(),
                                    chromatic_adaptation_transform="Bradford")


def rgb_to_rgb(rgb: np.ndarray, source: str, target: str) -> np.ndarray:
    """(..., 3) linear RGB from working space ``source`` to ``target`` (Bradford adaptation)."""
    if source == target:
        return np.asarray(rgb, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _colour().RGB_to_RGB(np.asarray(rgb, dtype=np.float64), _space(source), _space(target),
                                    chromatic_adaptation_transform="Bradford")


def to_rec709(rgb: np.ndarray, name: str) -> np.ndarray:
    if _check(name) == "Linear Rec.709":
        return rgb
    dtype = np.asarray(rgb).dtype
    return rgb_to_rgb(rgb, name, "Linear Rec.709").astype(dtype, copy=False)


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB transfer function of values clamped to [0, 1]."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """The inverse of ``srgb_encode`` (IEC 61966-2-1) on [0, 1]."""
    x = np.asarray(encoded, dtype=np.float64)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4))


def display_8bit(rgb: np.ndarray, name: str = "Linear Rec.709") -> np.ndarray:
    """Linear working-space RGB -> 8-bit sRGB code values (Blender 'Standard' view)."""
    return np.rint(srgb_encode(to_rec709(rgb, name)) * 255.0).astype(np.uint8)


def chromaticities(name: str) -> tuple[float, ...]:
    """OpenEXR 'chromaticities' attribute: red, green, blue and white xy."""
    return CHROMATICITIES[_check(name)]


def interop_id(name: str) -> str:
    return WORKING_SPACES[_check(name)][1]


# ----------------------------------------------------------------------------- matrices without colour-science
# The compiled comparison (phong_core/jit/metrics.py) needs the working spaces' matrices and
# the Lab white and must not wait for ``import colour`` (seconds). They are derived here from the
# chromaticities above; tests/core/test_compare_compiled.py checks them against colour-science's.
D65_XY = (0.3127, 0.3290)  # CIE 1931 2 degree observer, as colour-science's CCS_ILLUMINANTS
BRADFORD = np.array([[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]])


def xy_to_xyz(xy) -> np.ndarray:
    x, y = xy
    return np.array([x / y, 1.0, (1.0 - x - y) / y])


def normalised_primary_matrix(name: str) -> np.ndarray:
    """RGB -> XYZ of working space ``name`` relative to its own white (SMPTE RP 177-1993: the
    primaries' XYZ columns scaled so that RGB (1, 1, 1) is the white with Y = 1)."""
    c = CHROMATICITIES[_check(name)]
    primaries = np.stack([xy_to_xyz(c[0:2]), xy_to_xyz(c[2:4]), xy_to_xyz(c[4:6])], axis=1)
    scale = np.linalg.solve(primaries, xy_to_xyz(c[6:8]))
    return primaries * scale


def bradford(source_xy, target_xy) -> np.ndarray:
    """XYZ -> XYZ chromatic adaptation from white ``source_xy`` to ``target_xy`` (Bradford:
    von Kries scaling of the cone responses of Lam's 1985 matrix)."""
    s, t = BRADFORD @ xy_to_xyz(source_xy), BRADFORD @ xy_to_xyz(target_xy)
    return np.linalg.inv(BRADFORD) @ np.diag(t / s) @ BRADFORD


@functools.cache
def xyz_d65_matrix(name: str) -> np.ndarray:
    """RGB of working space ``name`` -> CIE XYZ of D65 white (as ``rgb_to_xyz``)."""
    m = normalised_primary_matrix(name)
    white = CHROMATICITIES[name][6:8]
    if tuple(white) != D65_XY:
        m = bradford(white, D65_XY) @ m
    m.setflags(write=False)
    return m


@functools.cache
def rgb_matrix(source: str, target: str) -> np.ndarray:
    """RGB of working space ``source`` -> RGB of ``target`` (as ``rgb_to_rgb``)."""
    if _check(source) == _check(target):
        m = np.eye(3)
    else:
        m = xyz_d65_matrix(source)
        ws, wt = CHROMATICITIES[source][6:8], CHROMATICITIES[target][6:8]
        if ws != wt:  # adapt from the source's white to the target's (not through D65 twice)
            m = bradford(ws, wt) @ normalised_primary_matrix(source)
        m = np.linalg.inv(normalised_primary_matrix(target)) @ m
    m.setflags(write=False)
    return m
