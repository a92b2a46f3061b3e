"""The viewport's depth for Blender's overlays (engine.ViewportSession.draw_depth), in the bpy
module with gpu.init() and an offscreen framebuffer (a child process: tests/support/engine_child.py
``depth``).

Blender draws its overlays (grid, axes, outlines) after the engine's view_draw, depth-tested
against the viewport's depth buffer; the engine writes the core's depth there. Checked per
pixel against the core's own view depth (engine.view_depth): a red square facing the camera,
drawn with depth testing as the overlays are, is hidden exactly where the core sees a surface
nearer than the square and shows everywhere else; with no depth written it shows everywhere.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("bpy")
pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("depth") / "depth.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "addon")])}
    proc = subprocess.run([sys.executable, str(ROOT / "tests" / "support" / "engine_child.py"), "depth", str(out)],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    r = json.loads(out.read_text())
    r["covered"], r["core_depth"] = np.array(r["covered"]), np.array(r["core_depth"])
    for v in r["shown"].values():
        v["red"] = np.array(v["red"])
    return r


def test_a_line_behind_the_objects_is_hidden_where_they_cover_and_shows_elsewhere(drawn):
    behind = drawn["shown"]["behind"]
    covered = drawn["covered"]
    assert behind["drew_depth"] and covered.sum() > 1000 and (~covered).sum() > 1000
    assert not behind["red"][covered].any(), f"{int(behind['red'][covered].sum())} covered pixels show the square"
    assert behind["red"][~covered].all(), f"{int((~behind['red'][~covered]).sum())} uncovered pixels hide it"


def test_through_the_objects_each_pixel_follows_the_cores_depth(drawn):
    """The square at the median view depth of the seen surfaces: about half the covered pixels
    are nearer (the square hidden), half farther (it shows); every pixel at least 1 mm from the
    square agrees with the core's depth."""
    mid = drawn["shown"]["median"]
    covered, depth, d = drawn["covered"], drawn["core_depth"], mid["distance"]
    clear = covered & (np.abs(depth - d) > 1e-3)
    nearer = clear & (depth < d)
    farther = clear & (depth > d)
    assert nearer.sum() > 300 and farther.sum() > 300
    assert not mid["red"][nearer].any(), f"{int(mid['red'][nearer].sum())} pixels nearer than the square show it"
    assert mid["red"][farther].all(), f"{int((~mid['red'][farther]).sum())} pixels farther than the square hide it"
    assert mid["red"][~covered].all()


def test_the_depth_from_face_planes_is_the_depth_of_each_pixels_surface_point(drawn):
    """What is drawn comes from each pixel's face plane (viewport.face_depth); the reference
    intersects each pixel centre's ray with that plane and projects the point."""
    assert drawn["plane_vs_point_max"] < 1e-5, drawn["plane_vs_point_max"]


def test_in_front_it_shows_everywhere_and_without_depth_nothing_hides_it(drawn):
    assert drawn["shown"]["front"]["red"].all()
    control = drawn["shown"]["control"]
    assert not control["drew_depth"] and control["red"].all()
