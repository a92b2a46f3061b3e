"""The batch's ladder on a file with an area light (--ladder): the area_grid rung, Blender's area
light replaced by the core's grid of point lights, is rendered and reported with its grid; its
step is the comparison of its image with the isolating render's; and the core's Phong rung, on a
Lambert plane where the default mapping is exact, is Blender's render of the same grid at the
parity thresholds (tests/blender/test_blender_parity.py's).

A small file is made here: a Lambert (Diffuse BSDF) plane under a square area light, no world.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from phong_core.compare import compare
from tests.support.helpers import batch_report, make_blends

ROOT = Path(__file__).resolve().parents[2]
CYCLES_AS_IS = {"de_max": 0.15, "de_p99": 0.02}  # tests/blender/test_blender_parity.py (not imported: no bpy here)

MAKE = r'''
import bpy, math, sys
out = sys.argv[-1]
bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.engine = "CYCLES"; sc.cycles.samples = 8
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); sc.collection.objects.link(cam)
cam.location = (0, -7, 5.0); cam.rotation_euler = [math.radians(a) for a in (55, 0, 0)]; sc.camera = cam
l = bpy.data.objects.new("Panel", bpy.data.lights.new("Panel", "AREA")); sc.collection.objects.link(l)
l.location = (0.5, 0.0, 1.5); l.data.energy = 200.0; l.data.size = 1.0
m = bpy.data.materials.new("Ground"); m.use_nodes = True
nt = m.node_tree; nt.nodes.remove(nt.nodes["Principled BSDF"]); d = nt.nodes.new("ShaderNodeBsdfDiffuse")
d.inputs["Color"].default_value = (0.8, 0.8, 0.8, 1); d.inputs["Roughness"].default_value = 0.0
nt.links.new(d.outputs[0], nt.nodes["Material Output"].inputs["Surface"])
bpy.ops.mesh.primitive_plane_add(size=8, location=(0, 0, 0))
bpy.context.object.data.materials.append(m)
bpy.ops.wm.save_as_mainfile(filepath=f"{out}/panel.blend", compress=True)
'''


def _load(path):
    with np.load(path) as f:
        return f["rgba"]


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    d = make_blends(tmp_path_factory.mktemp("panel-blend"), MAKE)
    out = tmp_path_factory.mktemp("panel-ladder")
    shutil.copyfile(d / "panel.blend", out / "panel.blend")  # beside the report: the next test runs it again
    p, report = batch_report([d / "panel.blend", "--out", out, "--engines", "cycles", "--resolution", "64x36",
                              "--shading", "phong", "--ladder", "--ladder-samples", "8"], out)
    return out, p.stdout, report


def test_area_grid_rung_is_rendered_with_its_grid_and_measured_against_the_isolating_render(batch):
    out, _, report = batch
    (scene,) = report["scenes"]
    lad = scene["ladder"]["cycles"]
    assert lad["status"] == "ok"
    by = {r["key"]: r for r in lad["rungs"]}
    grid = by["area_grid"]
    assert grid["status"] == "rendered" and grid["label"] == "area lights as the core's grid of point lights"
    assert [g["light"] for g in grid["grid"]] == ["Panel"] and "3 x 3" in grid["grid"][0]["note"]
    assert grid["grid"][0]["points"] == 9
    # the point-lights rung has nothing to do here and says where the area light goes
    assert by["point_lights"]["status"] == "skipped" and "area_grid" in by["point_lights"]["reason"]
    folder = out / "scenes" / "panel"
    # the isolating rung of a file with area lights is rendered at the ladder's samples (not the
    # native run's one-sample render): its own image is what the grid rung is measured against
    assert "samples" in str(by["isolated"]), sorted(by["isolated"])
    img, iso = _load(folder / "cycles-ladder" / "area_grid.npz"), _load(folder / "cycles-ladder" / "isolated.npz")
    cs = scene["color_space"]
    assert grid["vs_previous"]["delta_e2000"]["mean"] == pytest.approx(compare(img, iso, cs).delta_e2000["mean"])
    seed1 = _load(folder / "cycles-ladder" / "area_grid-seed1.npz")
    assert grid["noise_floor"]["mean"] == pytest.approx(compare(img, seed1, cs).delta_e2000["mean"])
    assert grid["vs_previous"]["delta_e2000"]["mean"] > 0  # the step is there (an area light is not its grid)


def test_the_cores_phong_rung_is_blenders_render_of_the_same_grid(batch):
    from phong_core import load_scene  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    out, _, report = batch
    folder = out / "scenes" / "panel"
    scene = load_scene(folder / "native" / "scene.json")
    core = Renderer(scene).render(shading="phong").rgba
    img = _load(folder / "cycles-ladder" / "area_grid.npz")
    de = compare(img, core, scene.color_space).delta_e2000
    assert de["max"] < CYCLES_AS_IS["de_max"] and de["p99"] < CYCLES_AS_IS["de_p99"], de
    # the core's rung after it: the BRDF step of a Lambert plane is about nothing
    by = {r["key"]: r for r in report["scenes"][0]["ladder"]["cycles"]["rungs"]}
    step = by["core_phong"]["vs_previous"] if by["core_fitted"]["status"] == "skipped" else by["core_fitted"]["vs_previous"]
    assert step["delta_e2000"]["max"] < CYCLES_AS_IS["de_max"]


def test_the_page_names_the_grid_in_the_rungs_note(batch):
    out, _, _ = batch
    page = (out / "index.html").read_text()
    assert "Panel: area light (square) approximated by a grid of 3 x 3 point lights" in page


def test_ladder_no_alone_renders_the_chain_only(batch, tmp_path):
    out, _, report = batch
    o = tmp_path / "chain-only"
    _, chain = batch_report([out / "panel.blend", "--out", o, "--engines", "cycles",
                             "--resolution", "64x36", "--shading", "phong", "--ladder", "--ladder-samples", "8",
                             "--ladder-no-alone"], o)
    assert chain["settings"]["ladder_alone"] is False and "ladder_alone" not in report["settings"]
    rungs = chain["scenes"][0]["ladder"]["cycles"]["rungs"]
    assert all(r.get("alone") is None and r.get("alone_share") is None for r in rungs)
    assert not list((o / "scenes" / "panel" / "cycles-ladder").glob("*-alone.npz"))
    with_alone = {r["key"]: r for r in report["scenes"][0]["ladder"]["cycles"]["rungs"]}
    assert with_alone["area_grid"]["alone"] is not None  # the full ladder has them
    # the chain is the same renders: the same steps
    for r in rungs:
        if r["status"] == "rendered" and r["key"] != "as_saved":
            assert r["vs_previous"]["delta_e2000"]["mean"] == pytest.approx(
                with_alone[r["key"]]["vs_previous"]["delta_e2000"]["mean"])
