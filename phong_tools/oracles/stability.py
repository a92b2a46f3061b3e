"""What every stability case shares: the modes and precisions it runs in, float32's unit
roundoff, and renders checked for what must always hold (finite values, alpha 0 or 1, colours
inside the equation's a-priori bounds).

The cases themselves: phong_tools.oracles.stability_lighting (the illumination equation's hard cases)
and phong_tools.oracles.stability_precision (float32 against float64). tests/test_stability_*.py check
them; phong_tools.studies.robustness measures them for docs/robustness.md.

Defines ``MODES``, ``PRECISIONS``, ``EPS32``, ``render_checked`` and ``assert_within_bounds``.
"""

from __future__ import annotations

import numpy as np

from phong_core import render

MODES = ("flat", "gouraud", "phong")
PRECISIONS = ("float32", "float64")
EPS32 = 2.0 ** -24  # unit roundoff of float32


def render_checked(sc, name="", **kw) -> np.ndarray:
    """Render and check that every output value is finite and alpha is 0 or 1 (AssertionError
    otherwise)."""
    img = render(sc, **kw).rgba
    bad = ~np.isfinite(img)
    if bad.any():
        raise AssertionError(f"{name} {kw}: {int(bad.sum())} non-finite output values")
    if not np.isin(img[..., 3], (0.0, 1.0)).all():
        raise AssertionError(f"{name} {kw}: alpha not 0/1")
    return img


def assert_within_bounds(img, lo, hi, name="", rel=2e-6):
    """Covered pixels lie in [lo, hi] per channel, up to float32 rounding (rel); ``lo``, ``hi``
    from phong_tools.oracles.reference.equation_bounds."""
    cov = img[..., 3] == 1
    c = img[..., :3][cov].astype(np.float64)
    below = c < lo * (1 - rel) - 1e-30
    above = c > hi * (1 + rel) + 1e-30
    if below.any():
        raise AssertionError(f"{name}: {int(below.sum())} values below the bound {lo} (min {c.min(axis=0)})")
    if above.any():
        raise AssertionError(f"{name}: {int(above.sum())} values above the bound {hi} (max {c.max(axis=0)})")
