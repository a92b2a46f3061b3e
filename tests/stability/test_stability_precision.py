"""float32 against float64: geometry far from the origin, huge faces, slivers.

The renderer makes every position camera-relative in float64 before casting to the working
precision (camera.py), so float32 shading should depend on distances from the camera only,
never on the distance from the world origin. Property: float32 stays within 1e-4 relative
(the issue's bound) of float64 for geometry 1e5 and more units from the origin; the measured
bound is in docs/robustness.md (scripts/robustness.py prints it). The relative error is
|c32 - c64| / max(|c64|, 1/255) over covered pixels and channels (the scenes and the error:
phong_tools.oracles.stability_precision).
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import render
from phong_core.scene import Light, Material
from phong_tools.oracles.simple_scenes import down_camera, mesh, scene
from phong_tools.oracles.stability import MODES, render_checked
from phong_tools.oracles.stability_precision import OFFSETS, huge_plane, precision_error, sliver_fan, sphere_scene

from tests.support.helpers import save_failure

# numpy floating-point warnings anywhere (overflow, invalid) fail these tests
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


@pytest.mark.parametrize("offset", OFFSETS, ids=lambda o: "x".join(f"{v:g}" for v in o))
@pytest.mark.parametrize("mode", MODES)
def test_far_from_the_origin_float32_within_1e4_of_float64(offset, mode):
    """A lit sphere 1e5 - 1.7e6 units from the origin with the camera and light beside it:
    float32 within 1e-4 relative of float64, and the image the same as at the origin (the
    renderer never sees the offset) to float64 rounding of the translated positions."""
    sc = sphere_scene(offset, mode)
    err, a, b = precision_error(sc)
    if err > 1e-4:
        save_failure(f"far-{mode}-{offset}", a, b)
    assert err <= 1e-4, f"float32 vs float64 relative error {err:.3g} at {offset}"
    at_origin = render_checked(sphere_scene((0.0, 0.0, 0.0), mode), precision="float64", plan="full")
    assert (at_origin[..., 3] == b[..., 3]).all()
    # positions at |x| ~ 1e6 carry 1e6 * 2^-53 = 1.1e-10 of rounding: colours move by far less than 1e-6
    np.testing.assert_allclose(b, at_origin, atol=1e-6)
    assert render(sc).stats["precision"] == "float32"  # 'auto' keeps float32 here


def test_camera_far_from_the_geometry_switches_to_float64():
    """Camera 1e5 units from a sphere (a 1e6 mm lens frames it) with the light 3 units away
    from the sphere: camera-relative coordinates are ~1e5, so a float32 position errs by ~6e-3,
    i.e. 2e-3 of the light distance. 'auto' must choose float64 and then equal it."""
    sc = sphere_scene((0.0, 0.0, 0.0), "phong", camera_distance=1e5, lens=50.0 * 1e5 / 4.0)
    err32, a, b = precision_error(sc)
    auto = render(sc, plan="full")
    assert auto.stats["precision"] == "float64", auto.plan.precision_reason
    np.testing.assert_array_equal(auto.rgba, b)
    assert b[..., 3].sum() > 1000  # the sphere fills the frame
    assert err32 > 1e-4  # why: float32 really is not enough here


@pytest.mark.parametrize("size", [1e3, 1e5, 1e6])
@pytest.mark.parametrize("tilt", [0.0, 0.3])
@pytest.mark.parametrize("mode", MODES)
def test_huge_face_near_the_camera(size, tilt, mode):
    """Two triangles 2e3 - 2e6 units wide, the camera 1 unit above them: the shaded points
    are ~1 unit away while the vertices are ~size away. Regression: float32 Moller-Trumbore
    rebuilt those points with an error of 2^-24 * size (0.17 for 1e6); now float32 stays
    within 2e-5 relative of float64 whatever the size."""
    err, a, b = precision_error(huge_plane(size, tilt), shading=mode)
    assert b[..., 3].mean() > 0.3
    assert err <= 2e-5, f"float32 vs float64 relative error {err:.3g}"


@pytest.mark.parametrize("k", [50, 5000])
@pytest.mark.parametrize("interpolation", ["perspective", "screen"])
def test_sliver_fan(k, interpolation):
    """A lit square made of k slivers (aspect ratio up to ~3500 for k = 5000) against the
    same square as two triangles. Regression: float32 barycentrics of slivers erred by
    2^-24 * aspect (8.7e-4 for k = 5000); now both precisions match the two-triangle square
    to 5e-5 (2.2e-5 measured)."""
    light = Light(type="point", position=(0.4, 0.3, 1.5))
    mat = Material(ambient=(0.1,) * 3, diffuse=(0.6, 0.5, 0.4), specular=(0.5,) * 3, shininess=40.0)
    two = mesh([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]], [[0, 1, 2], [0, 2, 3]])
    ref = render_checked(scene([two], [mat], [light], down_camera(5.0), 64, 64, ambient=(0.2,) * 3),
                         precision="float64", plan="full", interpolation="perspective")
    sc = scene([sliver_fan(k)], [mat], [light], down_camera(5.0), 64, 64, ambient=(0.2,) * 3)
    for prec in ("float32", "float64"):
        img = render_checked(sc, precision=prec, plan="full", interpolation=interpolation)
        assert (img[..., 3] == ref[..., 3]).all(), "the fan must cover exactly the square's pixels"
        err = float(np.abs(img[..., :3] - ref[..., :3]).max())
        assert err <= 5e-5, f"{prec}: {err:.3g} against the two-triangle square"
