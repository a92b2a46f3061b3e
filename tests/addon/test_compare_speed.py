"""What makes Compare fast without changing what it reports (addon/phong_compare/comparison.py,
images.py, render_setup.py), with the bpy module: the Blender image and the surface ids from one
render equal the two renders made apart; the packed images written by OpenImageIO in a worker
thread read back as the pixels given (new and reused images, after saving and reopening); the
surface-id decoding equals its formula written out here."""

from __future__ import annotations

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from phong_tools.oracles import blender_scenes as bs  # noqa: E402
from tests.support.helpers import registered_addon  # noqa: E402

pytestmark = pytest.mark.blender


@pytest.fixture()
def addon():
    sc = bs.reset()  # a factory reset first: it would unregister the add-on
    with registered_addon():
        yield sc


def _scene(sc):
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 96, 64, 100
    bs.camera(sc, location=(0.0, -6.0, 2.5), target=(0.0, 0.0, 0.0))
    bs.uv_sphere(mat=bs.material("Red", phong={"diffuse": [0.8, 0.2, 0.1], "specular": [0.5, 0.5, 0.5],
                                               "shininess": 20.0}))
    bs.plane(mat=bs.material("Grey", base_colour=(0.6, 0.6, 0.6)))
    bs.light(sc, "point", name="Point", energy=500.0)
    sc.phong.engine = "CYCLES"
    return sc


def test_one_render_gives_the_two_renders_image_and_surfaces(addon, monkeypatch):
    from phong_compare import comparison, render_setup  # noqa: PLC0415

    sc = _scene(addon)
    slots = {ob.name: [s.material.name for s in ob.material_slots] for ob in sc.objects if ob.material_slots}
    core_scene, _, _ = comparison.extract_scene(sc)
    core = comparison.core_image(core_scene).fn(lambda f: None)
    calls, real = [], render_setup._render_to
    monkeypatch.setattr(render_setup, "_render_to", lambda *a, **k: calls.append(1) or real(*a, **k))
    rgba, _s, report, same, note = comparison.blender_image_and_surfaces(sc, "CYCLES", core_scene, core.surface)
    assert len(calls) == 1, "the image and the surface ids were not one render"
    monkeypatch.undo()
    assert {ob.name: [s.material.name for s in ob.material_slots] for ob in sc.objects if ob.material_slots} == slots
    apart, _s2, report2 = comparison.blender_image(sc, "CYCLES", core_scene)
    same_apart, note_apart = comparison.surfaces(sc, core_scene, "CYCLES", core.surface)
    assert note == note_apart == "" and report.notes == report2.notes
    assert np.array_equal(rgba, apart) and rgba[..., 3].sum() > 100
    assert np.array_equal(same, same_apart) and same.sum() > 100


def _reference_ids(rgba):
    """The surface ids' decoding written out: channels (object, polygon // B, polygon % B) + 0.5."""
    from phong_compare.nodes_geometry import SURFACE_BASE as B  # noqa: PLC0415

    x = np.asarray(rgba, dtype=np.float64)
    d = np.floor(x[..., :3]).astype(np.int64)
    ids = np.stack([d[..., 0], d[..., 1] * B + d[..., 2]], axis=-1)
    ids[(d < 0).any(-1) | (d[..., 1:] >= B).any(-1)] = 0
    ids[x[..., 3] < 0.5] = -1
    return ids.astype(np.int32)


def test_surface_ids_decode_as_their_formula(addon):
    from phong_compare import render_setup  # noqa: PLC0415
    from phong_compare.nodes_geometry import SURFACE_BASE as B  # noqa: PLC0415

    rng = np.random.default_rng(5)
    x = (rng.random((40, 70, 4)) * np.array([6, 1.5 * B, 1.3 * B, 1]) - np.array([1, 3, 3, 0])).astype(np.float32)
    x[::3, ::2, :3] = np.floor(x[::3, ::2, :3]) + 0.5  # what the renders hold: integers + 0.5
    for dtype in (np.float32, np.float64):
        got = render_setup.decode_surface_ids(x.astype(dtype))
        assert got.dtype == np.int32 and np.array_equal(got, _reference_ids(x.astype(dtype)))
    assert (got == -1).any() and (got == 0).any() and (got > 0).any()


def test_images_packed_from_openimageio_read_back_exactly(addon, tmp_path):
    pytest.importorskip("OpenImageIO")
    from phong_compare import images  # noqa: PLC0415

    rng = np.random.default_rng(3)
    first = rng.random((36, 64, 4)).astype(np.float32) * np.float32(1.7)  # above 1, as renders are
    first[..., 3] = (rng.random((36, 64)) > 0.3).astype(np.float32)
    first[0, 0] = (0.7, 0.2, 0.1, 0.0)  # a colour under alpha 0 (the world's, where nothing is covered)
    second = first[..., ::-1].copy()
    second[..., 3] = first[..., 3]
    data = images.Encoding(first).result()
    assert data and data[:4] == b"\x76\x2f\x31\x01"  # an OpenEXR file
    image = images.store("Phong Core", first, exr=data)
    assert image.packed_file is not None and image.source == "FILE"
    assert np.array_equal(images.pixels(image), first)
    again = images.store("Phong Core", second, exr=images.encode_exr(second))  # a second Compare: reused
    assert again == image and np.array_equal(images.pixels(again), second)
    path = tmp_path / "packed.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=str(path))
    reopened = bpy.data.images["Phong Core"]
    assert reopened.packed_file is not None and np.array_equal(images.pixels(reopened), second)
