"""The render engine in Blender's real UI: Debian's Blender 3.4 under xvfb-run (phong_tools.packaging.engine_gui).

The 3D View (its region sized to 640 x 360) in Rendered shading with the engine orbits the
course's sphere scene: every redraw draws the core's image of that view (gpu module), coarse
while the view moves and at full resolution a moment after it stops, the meshes are read once
for the whole orbit, F12 writes the core's image. Skipped, with how to
enable it, without a Blender executable or xvfb-run.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from phong_core import load_scene
from phong_core.render import Renderer
from phong_tools.oracles.blender_scenes import HOW_TO_GET_BLENDER, blender_executable
from tests.support.addon_support import foreign_blender_env
from phong_core.imageio import read_image

pytestmark = [pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def gui_run(tmp_path_factory):
    exe = blender_executable()
    if exe is None:
        pytest.skip(f"no Blender executable on PATH or in $BLENDER: {HOW_TO_GET_BLENDER}")
    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run not found: apt-get install xvfb (Blender's UI needs a display)")
    out = tmp_path_factory.mktemp("engine_gui")
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", exe, "--factory-startup", "-p", "0", "0", "640", "480",
           "-P", str(ROOT / "scripts" / "engine_gui.py"), "--", str(out),
           "--blend", str(ROOT / "blend_scenes" / "07_shading_spheres.blend"), "--frames", "20", "--size", "640x360"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=foreign_blender_env())
    path = out / "gui.json"
    assert path.exists(), f"exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    r = json.loads(path.read_text())
    assert r["errors"] == [], "\n".join(r["errors"])
    return out, r


def test_viewport_renders_every_redraw_of_the_orbit(gui_run):
    _, r = gui_run
    assert r["region"] == [640, 360]
    assert r["sessions"] == 1
    assert len(r["frame_times"]) >= 20  # one frame per redraw of a new view (and the first)
    # while the view moves, frames may be coarse (progressive refinement); once it stops, the
    # engine's own timer brings the full-resolution frame within a moment, no redraw asked
    assert len(r["factors"]) == 20 and all(f in (1, 2, 3, 4, 6, 8) for f in r["factors"])
    assert r["refined_after_s"] is not None and r["refined_after_s"] < 2.0, r.get("refined_after_s")
    assert r["factor"] == 1 and not r["refine_pending"]
    assert r["image_size"] == [360, 640] and r["covered"] > 10000
    assert r["depth_drawn"], "the core's depth was not written for the overlays"
    assert r["mesh_reads"] == 2, "the orbit read a mesh again"  # the two spheres, once
    assert r["syncs"] <= 3
    for update, render, draw in r["frame_times"]:
        assert update >= 0 and render > 0 and draw > 0


def test_screenshot_shows_the_core_image(gui_run):
    out, r = gui_run
    png = read_image(out / "viewport.png")
    red = (png[..., 0] > png[..., 1] + 0.15) & (png[..., 0] > 0.3)  # the red spheres, in sRGB
    assert red.sum() > 5000


def test_f12_in_the_ui_writes_the_core_image(gui_run):
    out, r = gui_run
    assert r["f12_written"]
    expected = Renderer(load_scene(out / "scene.json")).render().rgba
    got = read_image(out / "f12.exr")
    np.testing.assert_array_equal(got[..., :3], expected[..., :3])
