"""Bad input on the Blender side, through ``python scripts/extract_scene.py IN.blend -o SCENE``.

The .blend files are made here with the bpy module in a child process: no camera, an empty
scene, a camera but nothing to render, a camera with focal length 0, an object with a NaN
vertex, a camera with a NaN location or an infinite one (which RNA stores as 3.4e38), a 4 x 4
image at 1% (0 x 0 pixels: Blender's "Image too small"), and corrupt files (random bytes, empty, a truncated
real .blend, a real header followed by garbage, a directory). Blender's RNA clamps a
camera's lens to >= 1 mm, so the zero focal length is written the way another tool would:
the saved (uncompressed) file is patched where the Camera block stores its lens, and the
child checks that Blender reads 0 back. Property for every case: exit status non-zero, one
'error:' line that names the problem, and nothing written (no .json, .npz or temporary).
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXTRACT = ROOT / "scripts" / "extract_scene.py"

pytest.importorskip("bpy", reason="bpy is part of the locked environment; run `make test`")
pytestmark = [pytest.mark.blender, pytest.mark.slow]

LENS_MARK = 61.23456  # a focal length no other float in the file shares

MAKE = r'''
import json, math, struct, sys
from pathlib import Path
import bpy

out = Path(sys.argv[1])
lens_mark = float(sys.argv[2])
report = {}

def fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene

def cube(name="Cube"):
    me = bpy.data.meshes.new(name)
    v = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    f = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    me.from_pydata(v, [], f)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob

def camera(lens=50.0):
    cd = bpy.data.cameras.new("Camera")
    cd.lens = lens
    ob = bpy.data.objects.new("Camera", cd)
    ob.location = (0.0, -8.0, 0.0)
    ob.rotation_euler = (math.pi / 2, 0.0, 0.0)
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.scene.camera = ob
    return ob

def light():
    ld = bpy.data.lights.new("Lamp", "POINT")
    ob = bpy.data.objects.new("Lamp", ld)
    ob.location = (3.0, -4.0, 3.0)
    bpy.context.scene.collection.objects.link(ob)

def save(name):
    bpy.ops.wm.save_as_mainfile(filepath=str(out / name), compress=False)

fresh(); cube(); light(); camera(); save("good.blend")
fresh(); cube(); light(); save("no_camera.blend")
fresh(); save("empty.blend")
fresh(); camera(); light(); save("camera_only.blend")
fresh(); ob = cube(); ob.data.vertices[5].co = (0.0, float("nan"), 1.0); light(); camera(); save("nan_vertex.blend")
fresh(); cube(); light(); cam = camera(); cam.location = (0.0, float("nan"), 0.0); save("nan_camera.blend")
fresh(); cube(); light(); cam = camera(); cam.location = (0.0, float("inf"), 0.0); save("inf_camera.blend")
report["inf_location_reads"] = cam.location[1]  # RNA clamps inf to the float32 maximum
fresh(); cube(); light(); camera(); r = bpy.context.scene.render
r.resolution_x = r.resolution_y = 4; r.resolution_percentage = 1; save("tiny_image.blend")  # 0 x 0 pixels

# focal length 0: RNA clamps to 1 mm, so patch the saved file's Camera block
fresh(); cube(); light(); cam = camera(lens_mark)
report["rna_clamps_lens_to"] = None
probe = bpy.data.cameras.new("probe"); probe.lens = 0.0; report["rna_clamps_lens_to"] = probe.lens
bpy.data.cameras.remove(probe)
save("zero_lens.blend")
raw = bytearray((out / "zero_lens.blend").read_bytes())
mark = struct.pack("<f", lens_mark)
report["lens_marks_found"] = raw.count(mark)
i = raw.find(mark)
raw[i:i + 4] = struct.pack("<f", 0.0)
(out / "zero_lens.blend").write_bytes(bytes(raw))
bpy.ops.wm.open_mainfile(filepath=str(out / "zero_lens.blend"), load_ui=False)
report["lens_read_back"] = bpy.data.cameras["Camera"].lens

good = (out / "good.blend").read_bytes()
(out / "truncated.blend").write_bytes(good[: len(good) // 2])
(out / "header_then_garbage.blend").write_bytes(good[:12] + bytes(range(256)) * 64)
(out / "random.blend").write_bytes(bytes((i * 7919 + 13) % 256 for i in range(20000)))
(out / "zero_bytes.blend").write_bytes(b"")
(out / "a_directory.blend").mkdir()
(out / "report.json").write_text(json.dumps(report))
'''


@pytest.fixture(scope="module")
def blends(tmp_path_factory):
    d = tmp_path_factory.mktemp("blends")
    script = d / "make.py"
    script.write_text(MAKE)
    r = subprocess.run([sys.executable, str(script), str(d), repr(LENS_MARK)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    report = json.loads((d / "report.json").read_text())
    return d, report


def extract(blend, out_dir):
    r = subprocess.run([sys.executable, str(EXTRACT), str(blend), "-o", str(out_dir / "scene")], capture_output=True,
                       text=True, timeout=300, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return r


CASES = [
    ("no_camera.blend", "has no active camera"),
    ("empty.blend", "has no active camera"),
    ("camera_only.blend", "has nothing to render"),
    ("zero_lens.blend", "camera 'Camera' has focal length 0 mm: it must be positive"),
    ("nan_vertex.blend", "object 'Cube' has non-finite vertex coordinates (vertex 5"),
    ("nan_camera.blend", "camera 'Camera' has a non-finite transform"),
    # RNA stores an infinite location as 3.4e38: the core's magnitude limit names it
    ("inf_camera.blend", "camera.matrix_world[1][3]: 3.40282e+38 is too large"),
    # issue 16.9: Blender's "Image too small" was a RuntimeError traceback
    ("tiny_image.blend", "Blender cannot render the scene: Image too small (its size, resolution x percentage, "
                         "rounds to 0 pixels)"),
    ("random.blend", "cannot open"),
    ("zero_bytes.blend", "cannot open"),
    ("truncated.blend", "cannot open"),
    ("header_then_garbage.blend", "cannot open"),
    ("a_directory.blend", "no such .blend file"),
    ("missing.blend", "no such .blend file"),
]


@pytest.mark.parametrize("name,fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_blend_is_refused_clearly(blends, tmp_path, name, fragment):
    d, report = blends
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    r = extract(d / name, out_dir)
    errors = [l for l in r.stderr.splitlines() if l.startswith("error:")]
    assert r.returncode != 0, r.stdout + r.stderr
    assert len(errors) == 1 and fragment in errors[0], r.stderr[-2000:]
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert list(out_dir.iterdir()) == [], f"written despite the error: {list(out_dir.iterdir())}"


def test_zero_focal_length_really_is_in_the_file(blends):
    """The patched file holds lens 0 (RNA would clamp a bpy assignment to 1 mm)."""
    d, report = blends
    assert report["rna_clamps_lens_to"] == 1.0
    assert report["lens_marks_found"] == 1
    assert report["lens_read_back"] == 0.0


def test_the_good_file_extracts(blends, tmp_path):
    """Control: the file the bad ones derive from extracts, so the refusals above are the
    bad parts' doing."""
    d, _ = blends
    r = extract(d / "good.blend", tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.json", "scene.npz"]
