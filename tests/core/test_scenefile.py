"""The scene file: round trip, defaults, and validation errors that name the field."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from phong_core import builders, load_scene, save_scene
from phong_core.scenefile import SceneError, scene_from_dict, scene_paths


@pytest.fixture()
def saved(tmp_path):
    sc = builders.benchmark_scene(16, 8, 40, 30)
    path = save_scene(sc, tmp_path / "bench")
    return sc, path


def test_round_trip(saved):
    sc, path = saved
    back = load_scene(path)
    assert back.camera.lens == sc.camera.lens and back.render.width == 40
    np.testing.assert_array_equal(back.camera.world_from_camera, sc.camera.world_from_camera)
    assert back.materials == sc.materials and back.lights == sc.lights and back.shading == sc.shading
    for a, b in zip(back.meshes, sc.meshes):
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.triangles, b.triangles)
        np.testing.assert_array_equal(a.corner_normals, b.corner_normals)


def test_scene_paths():
    assert [p.name for p in scene_paths("a/b")] == ["b.json", "b.npz"]
    assert [p.name for p in scene_paths("a/b.json")] == ["b.json", "b.npz"]


def _doc(saved):
    sc, path = saved
    return json.loads(path.read_text()), path


def _expect(doc, path, field, fragment):
    path.write_text(json.dumps(doc))
    with pytest.raises(SceneError) as e:
        load_scene(path)
    assert e.value.field == field, str(e.value)
    assert fragment in str(e.value)
    assert str(e.value).startswith(field)


@pytest.mark.parametrize("mutate,field,fragment", [
    (lambda d: d["lights"].append({"type": "spot", "position": [0, 0, 0], "direction": [0, 0, -1],
                                   "spot_cutoff": 120}), "lights[1].spot_cutoff", "120 is outside [0, 90] and is not 180"),
    (lambda d: d["materials"][0].update(shininess=-1), "materials[0].shininess", "must be >= 0"),
    (lambda d: d["materials"][0].update(difuse=[1, 1, 1]), "materials[0].difuse", "did you mean 'diffuse'"),
    (lambda d: d["materials"][0].update(diffuse=[1, 1]), "materials[0].diffuse", "expected 3 numbers"),
    (lambda d: d["materials"][0].update(diffuse=[1, "a", 1]), "materials[0].diffuse[1]", "expected a number"),
    (lambda d: d["camera"].update(lens=0), "camera.lens", "must be > 0"),
    (lambda d: d["camera"].update(clip_end=0.01), "camera.clip_end", "must be greater than clip_start"),
    (lambda d: d["render"].update(resolution_x=10 ** 12), "render.resolution_x", "must be <="),
    (lambda d: d["shading"].update(mode="gourand"), "shading.mode", "did you mean 'gouraud'"),
    (lambda d: d.update(version=7), "version", "not supported"),
    (lambda d: d.pop("camera"), "camera", "missing"),
    (lambda d: d["lights"][0].pop("position"), "lights[0].position", "missing"),
    (lambda d: d["lights"][0].update(type="area"), "lights[0].type", "not one of"),
    (lambda d: d["fog"].update(mode="exp", density=-2), "fog.density", "must be >= 0"),
    (lambda d: d.update(arrays="../elsewhere.npz"), "arrays", "beside the scene"),
])
def test_validation_names_the_field(saved, mutate, field, fragment):
    doc, path = _doc(saved)
    mutate(doc)
    _expect(doc, path, field, fragment)


def test_json_nan_is_refused(saved):
    doc, path = _doc(saved)
    text = json.dumps(doc).replace('"shininess": 20.0', '"shininess": NaN')
    path.write_text(text)
    with pytest.raises(SceneError, match=r"materials\[0\].shininess: nan is not finite"):
        load_scene(path)


def _rewrite_npz(npz, **changes):
    arrays = dict(np.load(npz))
    arrays.update(changes)
    np.savez(npz, **arrays)


@pytest.mark.parametrize("key,value,fragment", [
    ("m0.triangles", np.array([[0, 1, 10 ** 6]]), "outside"),
    ("m0.positions", np.full((5, 2), 1.0), "should be (N, 3)"),
    ("m0.positions", np.array([[0, 0, np.nan]] * 3), "non-finite"),
    ("m0.material_index", np.array([3]), "has 1 entries"),
    ("m0.triangles", np.array([[0.0, 1.0, 2.0]]), "should be an integer"),
])
def test_bad_arrays_name_the_field(saved, key, value, fragment):
    sc, path = saved
    npz = path.with_suffix(".npz")
    _rewrite_npz(npz, **{key: value})
    with pytest.raises(SceneError) as e:
        load_scene(path)
    assert e.value.field.startswith("meshes[0]."), str(e.value)
    assert fragment in str(e.value)


def test_pickled_array_is_refused(saved):
    sc, path = saved
    npz = path.with_suffix(".npz")
    arrays = dict(np.load(npz))
    arrays["m0.material_index"] = np.array([object()] * len(arrays["m0.material_index"]), dtype=object)
    np.savez(npz, **arrays)
    with pytest.raises(SceneError, match="Python objects"):
        load_scene(path)


def test_absurd_declared_size_fails_before_allocating(saved):
    """A header declaring 10^12 triangles with a few bytes of data: refused from the header."""
    sc, path = saved
    npz = path.with_suffix(".npz")
    arrays = dict(np.load(npz))
    with zipfile.ZipFile(npz, "w") as z:
        for k, v in arrays.items():
            if k == "m0.triangles":
                header = np.lib.format.header_data_from_array_1_0(v)
                header["shape"] = (10 ** 12, 3)
                import io

                buf = io.BytesIO()
                np.lib.format.write_array_header_1_0(buf, header)
                z.writestr(k + ".npy", buf.getvalue() + v.tobytes())
            else:
                buf = __import__("io").BytesIO()
                np.save(buf, v)
                z.writestr(k + ".npy", buf.getvalue())
    with pytest.raises(SceneError, match=r"declares shape \(1000000000000, 3\)"):
        load_scene(path)


def test_truncated_npz(saved):
    sc, path = saved
    npz = path.with_suffix(".npz")
    data = npz.read_bytes()
    npz.write_bytes(data[: len(data) // 2])
    with pytest.raises(SceneError, match="arrays"):
        load_scene(path)


def test_look_at_camera_and_defaults_from_json(tmp_path):
    doc = {"format": "phong-scene", "version": 1, "camera": {"position": [0, -5, 0], "look_at": [0, 0, 0]}}
    sc = scene_from_dict(doc)
    # looking along +Y: the camera's -Z axis is world +Y, +X stays +X
    np.testing.assert_allclose(sc.camera.world_from_camera_rotation[:, 2], [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(sc.camera.world_from_camera_rotation[:, 0], [1, 0, 0], atol=1e-15)
    assert sc.ambient == (0.2, 0.2, 0.2) and sc.fog.mode == "off" and sc.shading.mode == "phong"


def test_save_is_atomic_and_leaves_no_temporaries(tmp_path):
    sc = builders.benchmark_scene(8, 4, 10, 10)
    save_scene(sc, tmp_path / "a")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.npz"]


def test_load_scene_takes_the_name_without_json(tmp_path):
    from phong_core.scenefile import scene_file

    json_path = save_scene(builders.benchmark_scene(8, 4, 16, 12), tmp_path / "S")
    assert json_path == tmp_path / "S.json"
    a, b = load_scene(tmp_path / "S"), load_scene(json_path)
    assert a.triangle_count == b.triangle_count > 0
    assert scene_file(tmp_path / "S") == json_path and scene_file(json_path) == json_path
    assert scene_file(tmp_path / "other.txt") == tmp_path / "other.txt"  # a file of another name is itself
