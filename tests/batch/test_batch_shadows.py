"""The batch's --shadows (--against native): Blender's isolating renders keep their shadow rays and
the core renders the native scene with hard shadows (phong_core/shadows.py).

A small file is made here: a Lambert (Diffuse BSDF) sphere above a Lambert ground under a point
light of radius 0, so the default mapping is exact and the sphere's shadow on the ground is in
both images; the same batch without --shadows has it in neither.
"""

from __future__ import annotations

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
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); sc.collection.objects.link(cam)
cam.location = (0, -7, 4.0); cam.rotation_euler = [math.radians(a) for a in (60, 0, 0)]; sc.camera = cam
l = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT")); sc.collection.objects.link(l)
l.location = (2.0, 1.0, 5.0); l.data.energy = 2000.0; l.data.shadow_soft_size = 0.0
def lambert(name, colour):
    m = bpy.data.materials.new(name); m.use_nodes = True
    nt = m.node_tree; nt.nodes.remove(nt.nodes["Principled BSDF"]); d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = colour + (1,); d.inputs["Roughness"].default_value = 0.0
    nt.links.new(d.outputs[0], nt.nodes["Material Output"].inputs["Surface"])
    return m
bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, location=(0, 0, 1.5)); bpy.ops.object.shade_smooth()
bpy.context.object.data.materials.append(lambert("Ball", (0.8, 0.5, 0.2)))
bpy.ops.mesh.primitive_plane_add(size=12, location=(0, 0, 0))
bpy.context.object.data.materials.append(lambert("Ground", (0.7, 0.7, 0.7)))
bpy.ops.wm.save_as_mainfile(filepath=f"{out}/shadow.blend", compress=True)
'''



@pytest.fixture(scope="module")
def batches(tmp_path_factory):
    d = tmp_path_factory.mktemp("shadow-blend")
    make_blends(d, MAKE)
    out = {}
    for flag in ((), ("--shadows",)):
        o = tmp_path_factory.mktemp("shadow-batch")
        _, report = batch_report([d / "shadow.blend", "--out", o, "--engines", "cycles", "--against", "native",
                                  "--shading", "phong", *flag], o)
        out[bool(flag)] = (o, report)
    return out


@pytest.mark.slow
def test_batch_shadows_on_both_sides_of_the_native_comparison(batches):
    from phong_core.imageio import read_image

    images = {}
    for shadows, (out, report) in batches.items():
        (scene,) = report["scenes"]
        (run,) = scene["runs"]
        assert run["against"] == "native" and run["status"] == "ok"
        assert run.get("native_shadows", False) is shadows
        lam = run["per_material"]["Ground"]
        assert lam["pixels"] > 1000 and lam["max"] <= 0.04, (shadows, lam)  # the mapping is exact, shadows or not
        with np.load(out / "scenes" / "shadow" / "cycles-native" / "blender.npz") as f:
            blender = f["rgba"]
        core = read_image(out / "scenes" / "shadow" / "cycles-native" / "phong" / "core.png")
        images[shadows] = blender, core
    # the sphere's shadow on the ground: darker pixels in both of the shadowed images
    for i in (0, 1):
        a, b = images[False][i][..., :3].astype(float), images[True][i][..., :3].astype(float)
        darker = (a.max(-1) - b.max(-1)) > (0.05 if i == 0 else 0.05 * a.max())
        assert darker.sum() > 100, ("Blender" if i == 0 else "core", int(darker.sum()))


@pytest.mark.parametrize("args", [["--shadows"], ["--against", "native", "--native-as-is", "--shadows"]])
def test_shadows_needs_the_isolating_native_comparison(tmp_path, args):
    p = run_batch([ROOT / "blend_scenes" / "01_ambient_only.blend", "--out", tmp_path, *args], timeout=60)
    assert p.returncode == 2 and "--shadows needs --against native" in p.stderr, p.stderr
    assert not (tmp_path / "report.json").exists()
