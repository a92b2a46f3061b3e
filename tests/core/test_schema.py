"""docs/scene.schema.json agrees with the loader: what one accepts the other accepts."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jsonschema
import pytest

from phong_core import builders
from phong_core.scenefile import SceneError, scene_from_dict, scene_to_dict

SCHEMA = json.loads((Path(__file__).resolve().parents[2] / "docs" / "scene.schema.json").read_text())
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)


def saved_doc():
    doc, arrays = scene_to_dict(builders.benchmark_scene(8, 4, 16, 12), "s.npz")
    return doc, arrays


def test_schema_is_valid_draft_2020_12():
    jsonschema.Draft202012Validator.check_schema(SCHEMA)


def test_written_scenes_validate():
    doc, arrays = saved_doc()
    VALIDATOR.validate(doc)
    scene_from_dict(doc, arrays_override=arrays)  # and the loader takes it too


MUTATIONS = [
    lambda d: d["lights"].append({"type": "spot", "position": [0, 0, 0], "direction": [0, 0, -1], "spot_cutoff": 120}),
    lambda d: d["materials"][0].update(shininess=-1),
    lambda d: d["materials"][0].update(difuse=[1, 1, 1]),
    lambda d: d["materials"][0].update(diffuse=[1, 1]),
    lambda d: d["materials"][0].update(diffuse=[1, "a", 1]),
    lambda d: d["materials"][0].update(diffuse=[1, 2e9, 1]),
    lambda d: d["camera"].update(lens=0),
    lambda d: d["camera"].update(lens=1e-13),
    lambda d: d["render"].update(resolution_x=10 ** 12),
    lambda d: d["shading"].update(mode="gourand"),
    lambda d: d.update(version=7),
    lambda d: d.pop("camera"),
    lambda d: d["lights"][0].pop("position"),
    lambda d: d["lights"][0].update(type="area"),
    lambda d: d["fog"].update(density=-2),
    lambda d: d["lights"][0].update(position=[0, 0, 1e16]),
    lambda d: d.update(arrays="../elsewhere.npz"),
    lambda d: d.update(color_space="sRGB"),
]


@pytest.mark.parametrize("k", range(len(MUTATIONS)))
def test_both_reject(k):
    doc, arrays = saved_doc()
    bad = copy.deepcopy(doc)
    MUTATIONS[k](bad)
    assert not VALIDATOR.is_valid(bad), "the schema accepts what the loader refuses"
    with pytest.raises(SceneError):
        scene_from_dict(bad, arrays_override=None if k == len(MUTATIONS) - 2 else arrays)


def test_committed_schema_is_generated_from_the_records():
    """docs/scene.schema.json is what the records' field metadata generate (regenerate it with
    `python -m phong_core schema -o docs/scene.schema.json`)."""
    from phong_core.scenefile import json_schema_text

    committed = (Path(__file__).resolve().parents[2] / "docs" / "scene.schema.json").read_text()
    assert committed == json_schema_text(), "docs/scene.schema.json is stale: run python -m phong_core schema -o docs/scene.schema.json"


# In-memory scenes (what the Blender extraction builds) are checked by validate_scene with the
# reader's rules: each bad value below is refused by both, naming the same field.
def _bad_scenes():
    import dataclasses

    import numpy as np

    from phong_core.scene import Light

    sc = builders.benchmark_scene(8, 4, 16, 12)
    r = dataclasses.replace
    spot = Light(type="spot", position=(0, 0, 3), direction=(0, 0, -1), spot_cutoff=120.0)
    mesh = sc.meshes[0]
    return [
        ("lights[1].spot_cutoff", r(sc, lights=sc.lights + (spot,))),
        ("lights[0].type", r(sc, lights=(r(sc.lights[0], type="area"),))),
        ("lights[0].diffuse[1]", r(sc, lights=(r(sc.lights[0], diffuse=(1.0, -1.0, 1.0)),))),
        ("lights[0].position[2]", r(sc, lights=(r(sc.lights[0], position=(0.0, 0.0, 1e16)),))),
        ("materials[0].shininess", r(sc, materials=(r(sc.materials[0], shininess=-1.0),))),
        ("materials[0].diffuse[0]", r(sc, materials=(r(sc.materials[0], diffuse=(float("nan"), 1.0, 1.0)),))),
        ("camera.lens", r(sc, camera=r(sc.camera, lens=0.0))),
        ("camera.clip_end", r(sc, camera=r(sc.camera, clip_end=0.05))),
        ("render.resolution_x", r(sc, render=r(sc.render, resolution_x=0))),
        ("shading.mode", r(sc, shading=r(sc.shading, mode="gourand"))),
        ("fog.density", r(sc, fog=r(sc.fog, density=-2.0))),
        ("color_space", r(sc, color_space="sRGB")),
        ("meshes[0].triangles", r(sc, meshes=(r(mesh, triangles=mesh.triangles + 10 ** 6),) + sc.meshes[1:])),
        ("meshes[0].corner_normals", r(sc, meshes=(r(mesh, corner_normals=np.full_like(mesh.corner_normals, np.inf)),)
                                      + sc.meshes[1:])),
        ("meshes[0].material_index", r(sc, meshes=(r(mesh, material_index=mesh.material_index + 1),) + sc.meshes[1:])),
    ]


@pytest.mark.parametrize("field,bad", _bad_scenes(), ids=[f for f, _ in _bad_scenes()])
def test_validate_scene_refuses_what_the_reader_refuses(field, bad):
    from phong_core.scenefile import validate_scene

    with pytest.raises(SceneError) as in_memory:
        validate_scene(bad)
    assert in_memory.value.field == field, str(in_memory.value)
    doc, arrays = scene_to_dict(bad, "s.npz")
    with pytest.raises(SceneError) as from_file:
        scene_from_dict(doc, arrays_override=arrays)
    assert from_file.value.field == field, str(from_file.value)


def test_validate_scene_keeps_a_valid_scene():
    from phong_core.scenefile import validate_scene

    sc = builders.benchmark_scene(8, 4, 16, 12)
    assert validate_scene(sc) is sc
