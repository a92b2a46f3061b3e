"""Bad scene files through the command line: one clear line naming the field, a non-zero exit
code, and nothing written (no image, no temporary file).

Cases of the issue: missing fields, wrong types, wrong shapes or dtypes, NaN or Inf values
(JSON and arrays), indices out of range, negative or absurd sizes (a declared 10^12
triangles, 10^12 pixels, magnitudes beyond the renderer's range), pickled arrays, a
truncated .npz. tests/core/test_scenefile.py checks a first set at the API level; here every case
goes through ``python -m phong_core render`` (in-process ``cli.main`` for speed, and two
through a real subprocess for the process exit status).
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from phong_core import builders, cli, save_scene
from phong_core.scene import Light

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture()
def scene_files(tmp_path):
    from dataclasses import replace

    sc = builders.benchmark_scene(8, 4, 16, 12)
    sc = replace(sc, lights=sc.lights + (Light(type="spot", position=(1, -3, 2), direction=(0, 1, -0.5),
                                               spot_cutoff=30.0),))
    path = save_scene(sc, tmp_path / "in" / "s")
    return path, path.with_suffix(".npz")


def _set(doc, dotted, value):
    keys = [int(k) if k.isdigit() else k for k in dotted.split(".")]
    for k in keys[:-1]:
        doc = doc[k]
    if value is DELETE:
        del doc[keys[-1]]
    else:
        doc[keys[-1]] = value


class _Delete:
    def __repr__(self):
        return "DELETE"


DELETE = _Delete()

JSON_CASES = [
    # (dotted path, new value, expected field in the message, fragment)
    ("camera", DELETE, "camera", "missing (required)"),
    ("format", DELETE, "format", "not a phong scene file"),
    ("lights.0.type", DELETE, "lights[0].type", "missing (required)"),
    ("meshes.0.key", DELETE, "meshes[0].key", "missing (required)"),
    ("camera.lens", "50", "camera.lens", "expected a number, got the string '50'"),
    ("render.resolution_x", 16.5, "render.resolution_x", "is not an integer"),
    ("shading.two_sided", 1, "shading.two_sided", "expected true or false"),
    ("materials.0.diffuse", [0.1, 0.2], "materials[0].diffuse", "expected 3 numbers, got 2"),
    ("materials", {"a": 1}, "materials", "expected a list"),
    ("lights.0", [1, 2, 3], "lights[0]", "expected an object"),
    ("camera.matrix_world", [[1, 0, 0], [0, 1, 0]], "camera.matrix_world", "expected 4 rows of 4 numbers"),
    ("materials.0.shininess", float("nan"), "materials[0].shininess", "nan is not finite"),
    ("lights.0.position", [0, float("inf"), 0], "lights[0].position[1]", "inf is not finite"),
    ("camera.matrix_world.0.3", float("-inf"), "camera.matrix_world[0][3]", "-inf is not finite"),
    ("render.resolution_x", -16, "render.resolution_x", "must be >= 1"),
    ("render.resolution_y", 10 ** 12, "render.resolution_y", "must be <= 65536"),
    ("render.resolution_percentage", 0, "render.resolution_percentage", "must be >= 1"),
    ("camera.lens", -50.0, "camera.lens", "must be > 0"),
    ("camera.lens", 1e-300, "camera.lens", "is too small"),
    ("camera.clip_start", 0.0, "camera.clip_start", "must be > 0"),
    ("render.pixel_aspect_y", 1e-320, "render.pixel_aspect_y", "is too small"),
    ("camera.shift_x", 1e30, "camera.shift_x", "is too large"),
    ("camera.matrix_world.1.3", 1e39, "camera.matrix_world[1][3]", "is too large"),
    ("lights.0.position", [1e300, 0, 0], "lights[0].position[0]", "is too large"),
    ("lights.0.diffuse", [1e39, 1, 1], "lights[0].diffuse[0]", "is too large"),
    ("materials.0.specular", [0.5, -0.5, 0.5], "materials[0].specular[1]", "is negative"),
    ("lights.0.quadratic_attenuation", -1.0, "lights[0].quadratic_attenuation", "must be >= 0"),
    ("lights.1.spot_cutoff", 95.0, "lights[1].spot_cutoff", "95 is outside [0, 90] and is not 180"),
    ("lights.1.direction", [0, 0, 0], "lights[1].direction", "is the zero vector"),
    ("lights.0", {"type": "directional", "direction": [0.0, 0.0, 0.0]}, "lights[0].direction", "is the zero vector"),
    ("camera.up", [0, 0, 0], "camera.up", "is the zero vector"),
    ("materials", [], "materials", "needs at least one material"),
    ("arrays", "missing.npz", "arrays", "does not exist"),
    ("arrays", "/etc/passwd", "arrays", "must be a file name beside the scene"),
]


def run_cli(scene, out):
    """cli.main in-process: (exit code, captured stderr lines)."""
    import contextlib

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli.main(["render", str(scene), "-o", str(out), "-q"])
        except SystemExit as e:  # argparse
            code = e.code
    return code, [l for l in err.getvalue().splitlines() if l.strip()]


def assert_refused(scene, out_dir, field, fragment):
    out = out_dir / "out.exr"
    code, lines = run_cli(scene, out)
    assert code == cli.EXIT_BAD_INPUT, (code, lines)
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert f"{field}: " in lines[0] and fragment in lines[0], lines[0]
    assert list(out_dir.iterdir()) == [], f"something was written: {list(out_dir.iterdir())}"


@pytest.mark.parametrize("dotted,value,field,fragment", JSON_CASES, ids=[f"{c[0]}={c[1]!r}"[:60] for c in JSON_CASES])
def test_bad_json_values(scene_files, tmp_path, dotted, value, field, fragment):
    path, npz = scene_files
    doc = json.loads(path.read_text())
    if dotted == "camera.up":  # the look-at form of the camera
        doc["camera"] = {"position": [0, -7, 0.5], "look_at": [0, 0, 0.5], "up": value}
    else:
        _set(doc, dotted, value)
    bad = path.with_name("bad.json")
    bad.write_text(json.dumps(doc))
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    assert_refused(bad, out_dir, field, fragment)


def _rewrite(npz: Path, arrays: dict, raw: dict | None = None):
    with zipfile.ZipFile(npz, "w") as z:
        for k, v in arrays.items():
            b = io.BytesIO()
            np.save(b, v, allow_pickle=True)
            z.writestr(k + ".npy", b.getvalue())
        for k, v in (raw or {}).items():
            z.writestr(k, v)


def _declared(v: np.ndarray, shape) -> bytes:
    header = np.lib.format.header_data_from_array_1_0(v)
    header["shape"] = shape
    b = io.BytesIO()
    np.lib.format.write_array_header_1_0(b, header)
    return b.getvalue() + v.tobytes()


ARRAY_CASES = [
    # (key, replacement or callable(arrays) -> raw members, field, fragment)
    ("m0.positions", "drop", "meshes[0].positions", "is missing"),
    ("m0.positions", np.zeros((4, 2)), "meshes[0].positions", "shape (4, 2) should be (N, 3)"),
    ("m0.positions", np.zeros(12), "meshes[0].positions", "shape (12,) should be (N, 3)"),
    ("m0.positions", np.zeros((4, 3), dtype=np.int32), "meshes[0].positions", "dtype int32 should be a float type"),
    ("m0.positions", np.zeros((4, 3), dtype="U2"), "meshes[0].positions", "should be a float type"),
    ("m0.triangles", np.zeros((1, 3), dtype=np.float64), "meshes[0].triangles", "should be an integer type"),
    ("m0.triangles", np.array([[0, 1, -1]]), "meshes[0].triangles", "outside [0,"),
    ("m0.triangles", np.array([[0, 1, 2 ** 40]]), "meshes[0].triangles", "outside [0,"),
    ("m0.material_index", "count", "meshes[0].material_index", "entries but the mesh has"),
    ("m0.material_index", "negative", "meshes[0].material_index", "uses material -1"),
    ("m0.corner_normals", "nan", "meshes[0].corner_normals", "non-finite value at index (0, 1, 2)"),
    ("m0.positions", "inf", "meshes[0].positions", "non-finite value at index (3, 0)"),
    ("m0.positions", "huge", "meshes[0].positions", "is too large"),
    ("m0.material_index", "pickle", "meshes[0].material_index", "Python objects (pickled data is refused)"),
    ("m0.triangles", "declare", "meshes[0].triangles", "declares shape (1000000000000, 3)"),
    ("m0.triangles", "garbage-header", "meshes[0].triangles", "unreadable header"),
]


@pytest.mark.parametrize("key,change,field,fragment", ARRAY_CASES, ids=[f"{c[0]}-{c[1] if isinstance(c[1], str) else c[1].dtype}"
                                                                         for c in ARRAY_CASES])
def test_bad_arrays(scene_files, tmp_path, key, change, field, fragment):
    path, npz = scene_files
    arrays = dict(np.load(npz))
    raw = {}
    if isinstance(change, np.ndarray):
        arrays[key] = change
    elif change == "drop":
        del arrays[key]
    elif change == "count":
        arrays[key] = arrays[key][:-1]
    elif change == "negative":
        arrays[key] = arrays[key].copy()
        arrays[key][5] = -1
    elif change in ("nan", "inf", "huge"):
        a = arrays[key].copy()
        a[(0, 1, 2) if a.ndim == 3 else (3, 0)] = {"nan": np.nan, "inf": np.inf, "huge": 1e20}[change]
        arrays[key] = a
    elif change == "pickle":
        arrays[key] = np.array([{"x": 1}] * len(arrays[key]), dtype=object)
    elif change == "declare":
        raw[key + ".npy"] = _declared(arrays.pop(key), (10 ** 12, 3))
    elif change == "garbage-header":
        arrays.pop(key)
        raw[key + ".npy"] = b"\x93NUMPY\x01\x00\x10\x00{'descr': <f8, }\n" + bytes(40)
    _rewrite(npz, arrays, raw)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    assert_refused(path, out_dir, field, fragment)


@pytest.mark.parametrize("cut", [0.0, 0.1, 0.5, 0.9, 0.999])
def test_truncated_npz(scene_files, tmp_path, cut):
    """The .npz cut at several points (the zip directory is at the end: any cut loses it)."""
    path, npz = scene_files
    data = npz.read_bytes()
    npz.write_bytes(data[: int(len(data) * cut)])
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    assert_refused(path, out_dir, "arrays", "is not a readable .npz file")


def test_npz_with_a_corrupt_member(scene_files, tmp_path):
    """A zip whose directory is intact but one member's compressed bytes are damaged."""
    path, npz = scene_files
    arrays = dict(np.load(npz))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    data = bytearray(buf.getvalue())
    with zipfile.ZipFile(io.BytesIO(bytes(data))) as z:
        info = z.getinfo("m0.positions.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    for i in range(start + 4, start + min(info.compress_size, 40)):
        data[i] ^= 0x5A
    npz.write_bytes(bytes(data))
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    assert_refused(path, out_dir, "meshes[0].positions", "m0.positions")


@pytest.mark.parametrize("content,fragment", [
    (b"", "is not valid JSON"),
    (b"{\"format\": \"phong-scene\", \"version\": 1, \"camera\": {", "is not valid JSON"),
    (b"\xff\xfe\x00garbage", "cannot read"),
    (b"[1, 2, 3]", "expected an object"),
    (b"{\"format\": \"phong-scene\", \"version\": 1e400}", "is not finite"),
])
def test_unreadable_json(tmp_path, content, fragment):
    p = tmp_path / "in" / "s.json"
    p.parent.mkdir()
    p.write_bytes(content)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    code, lines = run_cli(p, out_dir / "o.png")
    assert code == cli.EXIT_BAD_INPUT and len(lines) == 1 and fragment in lines[0], lines
    assert list(out_dir.iterdir()) == []


def test_process_exit_status_and_single_line(scene_files, tmp_path):
    """The same through a real process: exit status 2, one 'error:' line, nothing written."""
    path, npz = scene_files
    doc = json.loads(path.read_text())
    doc["lights"][0]["position"] = [0, float("nan"), 0]
    bad = path.with_name("bad.json")
    bad.write_text(json.dumps(doc))
    npz.write_bytes(npz.read_bytes()[:100])
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for scene, fragment in ((bad, "lights[0].position[1]: nan is not finite"), (path, "arrays: ")):
        p = subprocess.run([sys.executable, "-m", "phong_core", "render", str(scene), "-o", str(out_dir / "x.exr")],
                           capture_output=True, text=True, env=env, timeout=120)
        assert p.returncode == 2, p.stderr
        lines = [l for l in p.stderr.splitlines() if l.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], p.stderr
        assert list(out_dir.iterdir()) == []


@pytest.mark.parametrize("precision", ["auto", "float32", "float64"])
def test_colour_overflow_is_a_clear_error(tmp_path, precision):
    """Four lights with kc = kl = kq = 0 (attenuation 1e20 everywhere) and colours at the
    loader's limit 1e9: Id Kd att = 1e38 per light, 4e38 in all, beyond float32's 3.4e38.
    Regression: float32 raised FloatingPointError (a traceback, 'please report'), float64
    wrote Inf into the image. Now: exit 2, one line naming the overflow, nothing written."""
    from phong_core.scene import Material
    from phong_tools.oracles.simple_scenes import down_camera, quad, scene

    lights = [Light(type="point", position=(0.0, 0.0, 1.0), diffuse=(1e9,) * 3, specular=(0, 0, 0),
                    constant_attenuation=0.0, linear_attenuation=0.0, quadratic_attenuation=0.0)] * 4
    sc = scene([quad()], [Material(diffuse=(1e9,) * 3, specular=(0, 0, 0))], lights, down_camera(5.0), 17, 17)
    path = save_scene(sc, tmp_path / "in" / "over")
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    import contextlib

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["render", str(path), "-o", str(out_dir / "o.exr"), "--precision", precision])
    lines = [l for l in err.getvalue().splitlines() if l.strip()]
    assert code == cli.EXIT_BAD_INPUT, lines
    assert len(lines) == 1 and "overflows float32" in lines[0], lines
    assert list(out_dir.iterdir()) == []
