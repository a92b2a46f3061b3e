"""--frame-camera: a file whose scene has no active camera is refused by default (with the hint to
pass the option) and, with it, compared from a camera added in memory that frames its visible
objects; the notes say so. A file with a camera is unchanged by the option. Checked through the
batch (report.json, the HTML page, the core render) and scripts/extract_scene.py, the framing
judged by projecting the extracted meshes through the extracted camera with a pinhole written
here, and by the core image's coverage."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.support.helpers import batch_report, make_blends, run_batch

ROOT = Path(__file__).resolve().parents[2]
EXTRACT = ROOT / "scripts" / "extract_scene.py"
W, H = 64, 36

MAKE = r'''
import bpy, math, sys
out = sys.argv[-1]
def base():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 36, 100
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, location=(-1.5, 0.0, 0.0))
    bpy.ops.object.shade_smooth(); bpy.context.object.name = "Sphere"
    bpy.ops.mesh.primitive_cube_add(size=1.5, location=(1.6, 0.8, 0.4)); bpy.context.object.name = "Cube"
    l = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT")); sc.collection.objects.link(l)
    l.location = (3, -4, 5); l.data.energy = 1500.0
    return sc
def save(name):
    bpy.ops.wm.save_as_mainfile(filepath=f"{out}/{name}.blend", compress=True)
base(); save("nocam")
sc = base()
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); sc.collection.objects.link(cam)
cam.location = (0.5, -9, 2.5); cam.rotation_euler = [math.radians(a) for a in (78, 0, 3)]; sc.camera = cam
save("withcam")
'''
ARGS = ["--engines", "cycles", "--shading", "phong", "--resolution", f"{W}x{H}"]


def _extract(blend: Path, out: Path, *extra):
    return subprocess.run([sys.executable, str(EXTRACT), str(blend), "-o", str(out), *extra], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


def _scene(stem: Path):
    from phong_core.scenefile import load_scene  # noqa: PLC0415

    return load_scene(stem)


def _pixels(scene, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (x right, y down, from the image's top-left corner) and view depths of
    world points through a perspective camera with sensor fit AUTO and square pixels."""
    cam = scene.camera
    M = np.asarray(cam.world_from_camera, dtype=np.float64)
    R = M[:3, :3] / np.linalg.norm(M[:3, :3], axis=0)
    local = (positions - M[:3, 3]) @ R  # camera coordinates: looking along -Z, +Y up
    depth = -local[:, 2]
    w, h = scene.render.width, scene.render.height
    f = cam.lens / cam.sensor_width * max(w, h)  # pixels per unit of X/depth (the sensor on the longer side)
    x = w / 2 + f * local[:, 0] / depth
    y = h / 2 - f * local[:, 1] / depth
    return np.stack([x, y], axis=1), depth


@pytest.fixture(scope="module")
def blends(tmp_path_factory):
    return make_blends(tmp_path_factory.mktemp("frame_blends"), MAKE)


@pytest.fixture(scope="module")
def framed(blends, tmp_path_factory):
    """One batch with --frame-camera over both files."""
    out = tmp_path_factory.mktemp("framed")
    before = {p.name: p.read_bytes() for p in blends.glob("*.blend")}
    _, rep = batch_report([blends, "--out", out, "--frame-camera", *ARGS], out)
    assert {p.name: p.read_bytes() for p in blends.glob("*.blend")} == before, "the files must never be saved"
    return out, {s["scene"]: s for s in rep["scenes"]}


def test_refused_without_the_option_with_the_hint(blends, tmp_path):
    one = tmp_path / "in"
    one.mkdir()
    shutil.copy(blends / "nocam.blend", one)
    out = tmp_path / "out"
    p = run_batch([one, "--out", out, *ARGS])
    assert p.returncode == 1, p.stderr[-2000:]  # as for every refused file
    s = json.loads((out / "report.json").read_text())["scenes"][0]
    assert s["status"] == "error" and not s["runs"]
    assert "scene 'Scene' has no active camera" in s["error"] and "--frame-camera" in s["error"], s["error"]


def test_framed_file_renders_at_parity_with_the_note(framed):
    out, by = framed
    s = by["nocam"]
    assert s["status"] == "ok" and s["error"] is None, s
    notes = [n for n in s["skipped"] if "--frame-camera" in n[1]]
    assert len(notes) == 1, s["skipped"]
    who, why = notes[0]
    assert who == "camera 'Framed camera (--frame-camera)'"
    assert "has no camera" in why and "default camera direction" in why and "'Sphere'" in why and "'Cube'" in why
    (run,) = s["runs"]
    de = run["delta_e2000"]
    assert de["max"] < 1.0, run  # the same model on both sides: below one JND (as tests/batch/test_batch.py)
    assert run["pixels_compared"] > 100 and 0 <= run["coverage_mismatch"] < 0.01, run
    page = (out / "index.html").read_text()
    assert "Framed camera (--frame-camera)" in page and "default camera direction" in page
    # the file with a camera carries no such note
    assert by["withcam"]["status"] == "ok" and not [n for n in by["withcam"]["skipped"] if "--frame-camera" in n[1]]


def test_both_objects_fully_in_frame(framed):
    out, _ = framed
    scene = _scene(out / "scenes" / "nocam" / "scene")
    assert (scene.render.width, scene.render.height) == (W, H)
    assert sorted(m.name for m in scene.meshes) == ["Cube", "Sphere"]
    for m in scene.meshes:
        xy, depth = _pixels(scene, np.asarray(m.positions, dtype=np.float64))
        assert (depth > scene.camera.clip_start).all() and (depth < scene.camera.clip_end).all(), m.name
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        # no pixel of the border row or column is reached (their centres lie half a pixel in)
        assert lo[0] > 1 and lo[1] > 1 and hi[0] < W - 1 and hi[1] < H - 1, (m.name, lo, hi)
        assert (hi - lo).min() > 3, (m.name, lo, hi)  # several pixels across: it covers pixels
    import OpenImageIO as oiio  # noqa: PLC0415

    img = oiio.ImageBuf(str(out / "scenes" / "nocam" / "cycles-phong" / "core.exr"))
    px = img.get_pixels(oiio.FLOAT)
    assert px.shape[:2] == (H, W) and px.shape[2] == 4
    covered = px[..., 3] > 0
    assert covered.sum() > 100
    border = np.concatenate([covered[0], covered[-1], covered[:, 0], covered[:, -1]])
    assert not border.any()


def test_a_file_with_a_camera_is_unchanged(framed, blends, tmp_path):
    out, _ = framed
    r = _extract(blends / "withcam.blend", tmp_path / "plain")
    assert r.returncode == 0, r.stderr[-2000:]
    r = _extract(blends / "withcam.blend", tmp_path / "opt", "--frame-camera")
    assert r.returncode == 0 and "--frame-camera" not in r.stdout, r.stdout + r.stderr[-2000:]
    plain = json.loads((tmp_path / "plain.json").read_text())["camera"]
    assert json.loads((tmp_path / "opt.json").read_text())["camera"] == plain
    assert json.loads((out / "scenes" / "withcam" / "scene.json").read_text())["camera"] == plain
    assert np.asarray(plain["matrix_world"])[:3, 3] == pytest.approx([0.5, -9.0, 2.5], abs=1e-5)  # the file's own


def test_extract_scene_frames_the_camera_less_file(framed, blends, tmp_path):
    out, _ = framed
    r = _extract(blends / "nocam.blend", tmp_path / "none")
    assert r.returncode == 1 and not (tmp_path / "none.json").exists()
    assert r.stderr.strip().splitlines()[-1] == ("error: scene 'Scene' has no active camera: add one and make it "
                                                 "active, or pass --frame-camera to frame the visible objects")
    r = _extract(blends / "nocam.blend", tmp_path / "framed", "--frame-camera")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "note: camera 'Framed camera (--frame-camera)': the file has no camera" in r.stdout
    cam = json.loads((tmp_path / "framed.json").read_text())["camera"]
    # the framed camera: the batch's at the same size (64x36, the file's own), a 50 mm lens on a
    # 36 mm sensor fitted AUTO, looking from the default camera's direction at the objects
    assert cam == json.loads((out / "scenes" / "nocam" / "scene.json").read_text())["camera"]
    assert (cam["type"], cam["lens"], cam["sensor_width"], cam["sensor_fit"]) == ("perspective", 50.0, 36.0, "AUTO")
    scene = _scene(tmp_path / "framed")
    pts = np.concatenate([np.asarray(m.positions, dtype=np.float64) for m in scene.meshes])
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    M = np.asarray(cam["matrix_world"])
    back = M[:3, 2] / np.linalg.norm(M[:3, 2])  # the camera looks along its -Z
    default = np.array([7.3589, -6.9258, 4.9583])
    assert back == pytest.approx(default / np.linalg.norm(default), abs=1e-4)
    to_eye = M[:3, 3] - centre
    assert np.cross(to_eye / np.linalg.norm(to_eye), back) == pytest.approx(np.zeros(3), abs=1e-4)


def test_the_option_is_part_of_the_resume_key(framed, blends):
    """--resume must not reuse the framed result for a batch without the option (nor the
    reverse); without it the settings, and so the keys of earlier batches, are as they were."""
    from phong_tools.batch.cli import parse_args, settings_of  # noqa: PLC0415
    from phong_tools.batch.jobs import SceneJob, code_version  # noqa: PLC0415

    out, _ = framed
    plain = parse_args(["--out", str(out), *ARGS])
    with_option = parse_args(["--out", str(out), "--frame-camera", *ARGS])
    assert "frame_camera" not in settings_of(plain) and settings_of(with_option)["frame_camera"] is True
    code = code_version()
    jobs = [SceneJob(blends / "nocam.blend", "nocam", a, settings_of(a), code) for a in (plain, with_option)]
    key_plain, key_option = (j.key() for j in jobs)
    assert key_plain != key_option
    assert jobs[1].cached(key_option) is not None  # the framed result, reusable by the same batch
    assert jobs[0].cached(key_plain) is None  # not by one without the option


# the camera-less file again with a cube disabled in renders far away, and a file with a light only
HIDDEN = MAKE.split("base(); save(")[0] + '''
base()
bpy.ops.mesh.primitive_cube_add(size=2, location=(40, 0, 0)); bpy.context.object.hide_render = True
save("nocam_hidden")
bpy.ops.wm.read_factory_settings(use_empty=True)
l = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT")); bpy.context.scene.collection.objects.link(l)
save("nocam_nothing")
'''


def test_hidden_objects_are_not_framed_and_nothing_visible_is_refused(blends, tmp_path):
    (tmp_path / "more").mkdir()
    d = make_blends(tmp_path / "more", HIDDEN)
    r = _extract(blends / "nocam.blend", tmp_path / "plain", "--frame-camera")
    assert r.returncode == 0, r.stderr[-2000:]
    r = _extract(d / "nocam_hidden.blend", tmp_path / "hidden", "--frame-camera")
    assert r.returncode == 0, r.stderr[-2000:]
    # a cube disabled in renders 40 units away: not framed (the camera as without it), not named
    assert "'Cube.001'" not in r.stdout and "'Sphere', 'Cube')" in r.stdout, r.stdout
    assert json.loads((tmp_path / "hidden.json").read_text())["camera"] == \
        json.loads((tmp_path / "plain.json").read_text())["camera"]
    r = _extract(d / "nocam_nothing.blend", tmp_path / "nothing", "--frame-camera")
    assert r.returncode == 1 and not (tmp_path / "nothing.json").exists()
    assert r.stderr.strip().splitlines()[-1] == ("error: scene 'Scene' has no active camera: add one and make it "
                                                 "active (--frame-camera found no visible object to frame)")
