"""phong_core.colour: what the render path computes without colour-science (the chromaticities
of the OpenEXR header, the sRGB transfer function) against colour-science itself, and the
working-space conversions against the colourspaces' own matrices."""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import colour as cm


@pytest.mark.parametrize("name", sorted(cm.WORKING_SPACES))
def test_chromaticity_table_is_colour_sciences(name):
    import colour

    cs = colour.RGB_COLOURSPACES[cm.WORKING_SPACES[name][0]]
    want = np.concatenate([np.asarray(cs.primaries, dtype=float).ravel(), np.asarray(cs.whitepoint, dtype=float)])
    np.testing.assert_allclose(cm.chromaticities(name), want, atol=1e-12)


def test_srgb_curve_is_colour_sciences():
    import colour

    x = np.concatenate([np.linspace(0.0, 1.0, 4001), [0.0031308, 1e-9]])
    np.testing.assert_allclose(cm.srgb_encode(x), colour.models.eotf_inverse_sRGB(x), atol=1e-15)
    # decoding: IEC 61966-2-1 switches at 0.04045, colour-science at the encoded 0.0031308
    # (0.04044994); between the two the branches differ by 2.3e-9 (the standard's rounding)
    away = np.abs(x - 0.04045) > 1e-6
    np.testing.assert_allclose(cm.srgb_decode(x[away]), colour.models.eotf_sRGB(x[away]), atol=1e-15)
    np.testing.assert_allclose(cm.srgb_decode(x), colour.models.eotf_sRGB(x), atol=3e-9)


def test_xyz_of_white_and_primaries():
    """Rec.709 white is D65 with Y = 1; each primary's xy is the table's."""
    white = cm.rgb_to_xyz(np.ones(3), "Linear Rec.709")
    np.testing.assert_allclose(white[1], 1.0, atol=1e-12)
    np.testing.assert_allclose(white[:2] / white.sum(), (0.3127, 0.3290), atol=1e-4)
    for k, name in enumerate(("red", "green", "blue")):
        e = np.zeros(3)
        e[k] = 1.0
        xyz = cm.rgb_to_xyz(e, "Linear Rec.709")
        np.testing.assert_allclose(xyz[:2] / xyz.sum(), cm.CHROMATICITIES["Linear Rec.709"][2 * k:2 * k + 2],
                                   atol=1e-12, err_msg=name)


def test_writing_an_exr_does_not_import_colour_science(tmp_path):
    """The render path (render, write EXR and PNG) never imports colour-science or matplotlib."""
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from phong_core import builders, render, write_image\n"
            "r = render(builders.benchmark_scene(16, 8, 32, 18))\n"
            f"write_image({str(tmp_path / 'a.exr')!r}, r.rgba)\n"
            f"write_image({str(tmp_path / 'a.png')!r}, r.rgba)\n"
            "print(sorted(m for m in ('colour', 'matplotlib') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", out.stdout
