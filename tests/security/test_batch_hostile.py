"""Files from strangers on the Blender side (issue 16): a .blend that reads files without any
Python. Each hostile file is made here by a script; controls show each attack works where its
protection is missing.

- A Geometry Nodes "Import Text" node reading a file outside the .blend's folder: refused with
  one error row naming the node (first layer, the worker's guard); with the guard switched off,
  the sandbox (bubblewrap) still keeps the file's contents out of every output; with neither,
  the text becomes geometry (the control).
- An import node reading a FIFO: refused at once, not a hang until --timeout.
- Linked library data works (made local in the worker, which never saves), and a changed
  library makes --resume render the scene again.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"
MARKER = "PHONGSECRETWORDS"

MAKE = r'''
import bpy, math, sys
kind, out, target = sys.argv[-3:]
def base():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x, sc.render.resolution_y = 64, 48
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); sc.collection.objects.link(cam)
    cam.location = (0, 0, 8); sc.camera = cam
    l = bpy.data.objects.new("L", bpy.data.lights.new("L", "SUN")); sc.collection.objects.link(l)
    return sc
if kind == "import":
    sc = base()
    bpy.ops.mesh.primitive_plane_add(size=6)
    ob = bpy.context.object
    g = bpy.data.node_groups.new("Imp", "GeometryNodeTree")
    if hasattr(g, "interface"):
        g.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
        g.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    gi, go = g.nodes.new("NodeGroupInput"), g.nodes.new("NodeGroupOutput")
    imp = g.nodes.new("GeometryNodeImportText")
    imp.inputs["Path"].default_value = target
    s2c = g.nodes.new("GeometryNodeStringToCurves"); s2c.inputs["Size"].default_value = 0.5
    real = g.nodes.new("GeometryNodeRealizeInstances"); fill = g.nodes.new("GeometryNodeFillCurve")
    join = g.nodes.new("GeometryNodeJoinGeometry")
    g.links.new(imp.outputs[0], s2c.inputs["String"]); g.links.new(s2c.outputs["Curve Instances"], real.inputs[0])
    g.links.new(real.outputs[0], fill.inputs[0]); g.links.new(fill.outputs[0], join.inputs[0])
    g.links.new(gi.outputs[0], join.inputs[0]); g.links.new(join.outputs[0], go.inputs[0])
    ob.modifiers.new("GN", "NODES").node_group = g
    bpy.ops.wm.save_as_mainfile(filepath=out)
elif kind == "library":
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8)
    m = bpy.data.materials.new("LibMat"); m.use_nodes = True
    m.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (float(target), 0.3, 0.2, 1)
    bpy.context.object.data.materials.append(m); bpy.context.object.name = "LibSphere"
    bpy.ops.wm.save_as_mainfile(filepath=out)
elif kind == "linking":
    sc = base()
    with bpy.data.libraries.load(target, link=True, relative=True) as (src, dst):
        dst.objects = ["LibSphere"]
    for ob in dst.objects:
        sc.collection.objects.link(ob)
    bpy.ops.wm.save_as_mainfile(filepath=out, relative_remap=True)
'''


def _make(tmp, kind, out, target):
    script = tmp / "make_hostile.py"
    script.write_text(MAKE)
    p = subprocess.run([sys.executable, str(script), kind, str(out), str(target)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0 and Path(out).exists(), p.stderr[-2000:]


def _batch(blend, out, *extra, timeout=600):
    p = subprocess.run([sys.executable, str(BATCH), str(blend), "--out", str(out), "--engines", "cycles",
                        "--shading", "phong", "--no-progress", *extra], capture_output=True, text=True,
                       timeout=timeout, cwd=ROOT)
    report = json.loads((Path(out) / "report.json").read_text()) if (Path(out) / "report.json").exists() else None
    return p, report


def _leaked(folder: Path) -> list[str]:
    """Output files holding the secret's words (as text anywhere, e.g. a log, a scene file)."""
    return [str(p) for p in folder.rglob("*") if p.is_file() and MARKER.encode() in p.read_bytes()]


@pytest.fixture(scope="module")
def attack(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hostile")
    (tmp / "private").mkdir()
    secret = tmp / "private" / "secret.txt"
    secret.write_text(f"{MARKER}\nroot:x:0:0\n")
    (tmp / "scenes").mkdir()
    blend = tmp / "scenes" / "reads_outside.blend"
    _make(tmp, "import", blend, secret)
    return tmp, blend


def test_an_import_node_reading_outside_is_refused(attack):
    tmp, blend = attack
    p, report = _batch(blend, tmp / "out_guarded")
    assert p.returncode == 1, p.stdout + p.stderr
    (scene,) = report["scenes"]
    assert scene["status"] == "error"
    assert "node 'Import Text' reads" in scene["error"] and "outside" in scene["error"], scene["error"]
    assert "refused" in scene["error"] and "--allow-dir" in scene["error"]
    assert _leaked(tmp / "out_guarded") == []


def test_with_the_guard_off_the_sandbox_keeps_the_file_out(attack):
    tmp, blend = attack
    p, report = _batch(blend, tmp / "out_sandboxed", "--no-file-guard", "--sandbox", "on")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert report["workers"]["sandbox"] == "bubblewrap" and report["workers"]["file_guard"].startswith("off")
    (scene,) = report["scenes"]
    assert scene["triangles"] == 2, "the sandboxed import read something"  # the plane alone
    assert _leaked(tmp / "out_sandboxed") == []


def test_control_without_guard_or_sandbox_the_text_becomes_geometry(attack):
    """The attack is real: with both protections off the secret's text is extracted as glyphs."""
    tmp, blend = attack
    p, report = _batch(blend, tmp / "out_open", "--no-file-guard", "--sandbox", "off")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert report["scenes"][0]["triangles"] > 100


def test_an_import_node_reading_a_fifo_is_refused_not_a_hang(tmp_path):
    """Saved while the path is a regular file, then the file is replaced by a FIFO: opening the
    .blend would block Blender on it (Blender evaluates the import while opening)."""
    (tmp_path / "scenes").mkdir()
    pipe = tmp_path / "scenes" / "pipe"
    pipe.write_text("plain text while the file is made\n")
    blend = tmp_path / "scenes" / "fifo.blend"
    _make(tmp_path, "import", blend, pipe)
    pipe.unlink()
    os.mkfifo(pipe)
    p, report = _batch(blend, tmp_path / "out", "--timeout", "300", timeout=120)
    assert p.returncode == 1, p.stdout + p.stderr
    error = report["scenes"][0]["error"]
    assert "node 'Import Text' reads" in error and "not a regular file" in error, error


def test_linked_libraries_work_and_their_changes_invalidate_resume(tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    lib = scenes / "lib.blend"
    _make(tmp_path, "library", lib, "0.8")
    main = scenes / "main.blend"
    _make(tmp_path, "linking", main, lib)
    out = tmp_path / "out"
    p, report = _batch(main, out)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    (scene,) = report["scenes"]
    assert scene["status"] == "ok" and scene["runs"][0]["status"] == "ok", scene
    assert "LibSphere" in scene["localized"] and str(lib.resolve()) in scene["dependencies"]
    p, again = _batch(main, out, "--resume")
    assert again["scenes"][0].get("resumed") is True  # nothing changed: reused
    _make(tmp_path, "library", lib, "0.2")  # the library changes, the .blend does not
    p, third = _batch(main, out, "--resume")
    assert p.returncode == 0 and not third["scenes"][0].get("resumed"), "a stale result was reused"
