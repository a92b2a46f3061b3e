"""phong_core.compare works without OpenImageIO (Blender 3.4's Python has none).

The add-on's Compare operator runs phong_core.compare inside Blender; in Debian's Blender 3.4
there is no OpenImageIO module. The CIEDE2000 numbers must not depend on it: they are checked
here against colour-science's own delta_E on the same Lab values, with OpenImageIO hidden.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from phong_core import compare


def _pair():
    rng = np.random.default_rng(7)
    a = np.ones((6, 5, 4), dtype=np.float32)
    a[..., :3] = rng.uniform(0.05, 0.9, (6, 5, 3))
    b = a.copy()
    b[..., 0] *= 1.1
    b[0, 0, 3] = 0.0  # one pixel uncovered in b: a coverage mismatch, not compared
    return a, b


def test_compare_without_openimageio_gives_the_same_delta_e(monkeypatch):
    import colour

    a, b = _pair()
    monkeypatch.setitem(sys.modules, "OpenImageIO", None)  # `import OpenImageIO` raises ImportError
    c = compare.compare(a, b)
    assert c.oiio == {}
    both = np.ones((6, 5), bool)
    both[0, 0] = False
    lab = lambda rgb: colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb.astype(np.float64), "ITU-R BT.709",
                                                          apply_cctf_decoding=False))
    expected = colour.delta_E(lab(a[both][:, :3]), lab(b[both][:, :3]), method="CIE 2000")
    assert c.pixels_compared == 29
    assert c.coverage_mismatch_pixels == 1
    assert c.delta_e2000["max"] == pytest.approx(expected.max(), rel=1e-6)
    assert c.delta_e2000["mean"] == pytest.approx(expected.mean(), rel=1e-6)


def test_compare_with_openimageio_fills_its_opinion():
    pytest.importorskip("OpenImageIO", reason="OpenImageIO is in requirements.lock; install it with make venv")
    a, b = _pair()
    c = compare.compare(a, b)
    both = np.ones((6, 5), bool)
    both[0, 0] = False
    assert c.oiio["maxerror"] == pytest.approx(float(np.abs(a[both][:, :3] - b[both][:, :3]).max()), rel=1e-5)
