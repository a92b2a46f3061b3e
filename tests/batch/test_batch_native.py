"""The batch against Blender's own shading (--against native): runs, noise floor, metrics, report.

A small file is made here: a Lambert sphere (Diffuse BSDF), for which the default mapping is the
closed form of what Cycles computes, and a Principled sphere, for which Phong is only an
approximation, under a point light and a sun, with a grey world. The file's Phong settings turn
fog and toon shading on, which only the Phong node setups have.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from tests.support.helpers import batch_report, make_blends, run_batch

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"

MAKE = r'''
import bpy, math, sys
out = sys.argv[-1]
bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.resolution_x, sc.render.resolution_y = 96, 72
sc.cycles.samples = 16  # "as saved": few samples, so the as-is render is noisy
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); sc.collection.objects.link(cam)
cam.location = (0, -6, 1.0); cam.rotation_euler = [math.radians(a) for a in (80, 0, 0)]; sc.camera = cam
for i, (kind, loc, e) in enumerate((("POINT", (3, -3, 4), 900.0), ("SUN", (0, 0, 5), 2.5))):
    l = bpy.data.objects.new(f"L{i}", bpy.data.lights.new(f"L{i}", kind)); sc.collection.objects.link(l)
    l.location = loc; l.data.energy = e; l.rotation_euler = (math.radians(40), 0, math.radians(-30))
bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, location=(-1.1, 0, 0)); bpy.ops.object.shade_smooth()
m = bpy.data.materials.new("Lambert"); m.use_nodes = True
nt = m.node_tree; nt.nodes.remove(nt.nodes["Principled BSDF"]); d = nt.nodes.new("ShaderNodeBsdfDiffuse")
d.inputs["Color"].default_value = (0.8, 0.5, 0.2, 1); nt.links.new(d.outputs[0], nt.nodes["Material Output"].inputs["Surface"])
bpy.context.object.data.materials.append(m)
bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, location=(1.1, 0, 0)); bpy.ops.object.shade_smooth()
p = bpy.data.materials.new("Glossy"); p.use_nodes = True
p.node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.4
bpy.context.object.data.materials.append(p)
# an emissive cube beside the Lambert sphere: the course's Ke is its own colour only, so in the
# isolating configuration it must light nothing (Cycles would, and sample it as a light: noise)
bpy.ops.mesh.primitive_cube_add(size=0.6, location=(-2.4, 0.3, 0.2))
e = bpy.data.materials.new("Glow"); e.use_nodes = True
nt = e.node_tree; nt.nodes.remove(nt.nodes["Principled BSDF"]); g = nt.nodes.new("ShaderNodeEmission")
g.inputs["Color"].default_value = (1.0, 0.9, 0.7, 1); g.inputs["Strength"].default_value = 4.0
nt.links.new(g.outputs[0], nt.nodes["Material Output"].inputs["Surface"])
bpy.context.object.data.materials.append(e)
w = bpy.data.worlds.new("W"); sc.world = w; w.use_nodes = True
w.node_tree.nodes["Background"].inputs["Color"].default_value = (0.1, 0.1, 0.1, 1)
# the scene's Phong fog and toon bands (the add-on's settings): Blender's own materials have
# neither, so the native comparison must leave both out (the Lambert check below sees them)
import phong_compare; phong_compare.register()
sc.phong.fog.mode = "LINEAR"; sc.phong.fog.start = 3.0; sc.phong.fog.end = 9.0
sc.phong.fog.color = (0.3, 0.5, 0.7); sc.phong.shading.toon = True
bpy.ops.wm.save_as_mainfile(filepath=f"{out}/spheres.blend", compress=True)
'''



@pytest.fixture(scope="module")
def blend(tmp_path_factory):
    d = tmp_path_factory.mktemp("native")
    make_blends(d, MAKE)
    return d / "spheres.blend"


@pytest.fixture(scope="module")
def isolated(blend, tmp_path_factory):
    out = tmp_path_factory.mktemp("isolated")
    _, report = batch_report([blend, "--out", out, "--engines", "cycles,eevee", "--against", "nodes,native",
                              "--shading", "phong"], out)
    return out, report


@pytest.mark.slow
def test_native_runs_beside_the_parity_runs(isolated):
    out, report = isolated
    (scene,) = report["scenes"]
    got = sorted((r["engine"], r["shading"], r["against"], r["status"]) for r in scene["runs"])
    assert got == [("cycles", "phong", "native", "ok"), ("cycles", "phong", "nodes", "ok"),
                   ("eevee", "phong", "native", "ok"), ("eevee", "phong", "nodes", "ok")]
    assert scene["native_config"] == "isolated"
    for r in scene["runs"]:
        for image in r["images"].values():
            assert (out / image).is_file(), image


@pytest.mark.slow
def test_the_isolated_reference_is_deterministic(isolated):
    """Two renders with different seeds agree to max ΔE2000 <= 0.01 away from edges (Cycles: one
    render per light, summed), in every native run; EEVEE (no seed, the same image every time:
    tests/blender/test_blender_native_floor.py) is rendered once and its floor says so."""
    engines = set()
    for r in isolated[1]["scenes"][0]["runs"]:
        if r["against"] == "native":
            floor = r["noise_floor"]
            engines.add(r["engine"])
            assert floor["pixels"] > 2000, floor
            assert floor["max"] <= 0.01, (r["engine"], floor)
            assert "floor_note" not in r
            if r["engine"] == "eevee":
                assert floor["max"] == 0.0 and "no seed" in floor["basis"], floor
            else:
                assert "basis" not in floor, floor  # measured from two seeds
    assert engines == {"cycles", "eevee"}


@pytest.mark.slow
def test_lambert_default_mapping_is_what_cycles_renders(isolated):
    """A Diffuse BSDF lit by a point light and a sun (no world light in the isolating
    configuration): the default mapping against Cycles' own image, max ΔE2000 <= 0.04 (the
    issue's no-regression bound), with an emissive cube beside it that lights nothing there
    (Ke is the surface's own colour); the Principled sphere differs visibly (Phong approximates it)."""
    (cycles,) = [r for r in isolated[1]["scenes"][0]["runs"] if r["against"] == "native" and r["engine"] == "cycles"]
    lam, glossy = cycles["per_material"]["Lambert"], cycles["per_material"]["Glossy"]
    assert lam["pixels"] > 1000 and lam["max"] <= 0.04, lam
    assert glossy["mean"] > 0.3, glossy


@pytest.mark.slow
def test_large_difference_metrics_and_the_engines_gap(isolated):
    out, report = isolated
    scene = report["scenes"][0]
    for r in scene["runs"]:
        if r["against"] != "native":
            assert "delta_e_hyab" not in r and "flip" not in r
            continue
        hyab, flip = r["delta_e_hyab"], r["flip"]
        assert 0 < hyab["mean"] <= hyab["p95"] <= hyab["max"], hyab
        assert 0 < flip["mean"] <= flip["max"] <= 1.0, flip
    gap = scene["native_engine_gap"]
    assert gap["reference"] == "cycles" and gap["test"] == "eevee" and gap["delta_e2000"]["max"] > 0
    rows = list(csv.DictReader((out / "report.csv").open()))
    assert {row["against"] for row in rows} == {"nodes", "native"}
    assert all(row["flip_p95"] for row in rows if row["against"] == "native")
    page = (out / "index.html").read_text()  # the page draws its sections from the data it carries
    data = json.loads(page.split('<script id="report-data" type="application/json">')[1].split("</script>")[0])
    (section,) = data["scenes"]
    assert section["native_engine_gap"]["delta_e2000"] == gap["delta_e2000"]
    assert {r["against"] for r in section["runs"]} == {"nodes", "native"}
    assert "Against Blender\\'s own shading" in page and "EEVEE native against Cycles native" in page


@pytest.mark.slow
def test_as_saved_renders_the_whole_gap_and_says_so(blend, tmp_path):
    _, report = batch_report([blend, "--out", tmp_path, "--engines", "cycles", "--against", "native",
                              "--native-as-is", "--shading", "phong"], tmp_path)
    (scene,) = report["scenes"]
    assert scene["native_config"] == "as-is"
    (run,) = scene["runs"]
    assert run["against"] == "native" and run["native_config"] == "as-is"
    assert run["noise_floor"]["max"] > 0.01  # 16 samples of shadows and world light: noisy, and reported
    with np.load(tmp_path / "scenes" / "spheres" / "cycles-native" / "blender.npz") as f:
        assert f["rgba"].shape == (72, 96, 4)


@pytest.mark.parametrize("args, message", [
    (["--against", "nodes,foo"], "--against"),
    (["--native-as-is"], "--native-as-is needs --against native"),
    (["--engines", "cycles,cycles"], "given twice"),
    (["--against", "native,native"], "given twice"),
])
def test_bad_against_arguments(tmp_path, args, message):
    p = run_batch([ROOT / "blend_scenes" / "01_ambient_only.blend", "--out", tmp_path, *args], timeout=60)
    assert p.returncode == 2 and message in p.stderr, p.stderr
    assert not (tmp_path / "report.json").exists()
