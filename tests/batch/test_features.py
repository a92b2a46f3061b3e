"""The batch's per-run list of what the core does not model (phong_tools/batch/features.py):
pixels from surface ids counted independently here, and runs called not comparable."""

from __future__ import annotations

import numpy as np

from phong_tools.batch import features


def _worker(tmp_path, ids):
    np.savez_compressed(tmp_path / "cycles-surface.npz", ids=ids)
    return {"width": ids.shape[1], "height": ids.shape[0], "mesh_names": ["Box", "Fog", "Rock (instance 3 from Emitter)"],
            "surface_ids": {"objects": [1, 2, 3]},
            "features": [
                {"kind": "texture", "name": "material 'Stone'", "detail": "d", "objects": ["Rock"], "scope": "objects",
                 "runs": {"nodes": "no effect", "isolated": "in picture", "as-is": "in picture"}},
                {"kind": "object_volume", "name": "object 'Fog'", "detail": "d", "objects": ["Fog"], "scope": "objects",
                 "runs": {"nodes": "switched off", "isolated": "switched off", "as-is": "in picture"}},
                {"kind": "depth_of_field", "name": "camera 'Camera'", "detail": "d", "objects": None, "scope": "image",
                 "runs": {"nodes": "switched off", "isolated": "switched off", "as-is": "in picture"}},
                {"kind": "area_light", "name": "light 'Area'", "detail": "d", "objects": None, "scope": "lighting",
                 "runs": {"nodes": "no effect", "isolated": "in picture", "as-is": "in picture"}}]}


def test_pixels_and_states(tmp_path):
    ids = np.full((4, 5, 2), -1, dtype=np.int32)
    ids[0, :, 0] = 1  # Box: 5 px
    ids[1:3, :3, 0] = 3  # Rock's instance: 6 px
    ids[3, :2, 0] = 2  # Fog: 2 px
    w = _worker(tmp_path, ids)
    iso = {e["kind"]: e for e in features.run_features(tmp_path, w, "cycles", "isolated")}
    assert iso["texture"]["pixels"] == 6 and iso["texture"]["fraction"] == 6 / 20
    assert iso["object_volume"]["state"] == "switched off" and iso["object_volume"]["pixels"] == 2
    assert iso["depth_of_field"]["pixels"] == 20 and iso["area_light"]["pixels"] is None
    nodes = {e["kind"]: e["state"] for e in features.run_features(tmp_path, w, "cycles", "nodes")}
    assert nodes == {"texture": "no effect", "object_volume": "switched off", "depth_of_field": "switched off",
                     "area_light": "no effect"}


def test_not_comparable(tmp_path):
    ids = np.full((4, 5, 2), -1, dtype=np.int32)
    ids[:, :4, 0] = 3  # the textured rock covers 16 of 20 pixels
    w = _worker(tmp_path, ids)
    lit = np.full((4, 5, 4), 0.2, dtype=np.float32)
    black = np.zeros((4, 5, 4), dtype=np.float32)
    iso = features.run_features(tmp_path, w, "cycles", "isolated")
    assert "covers 80%" in features.not_comparable(iso, lit, lit, 1, "isolated")
    assert "is black" in features.not_comparable(iso, black, black, 1, "isolated")
    as_is = features.run_features(tmp_path, w, "cycles", "as-is")
    assert "depth of field" in features.not_comparable(as_is, lit, lit, 1, "as-is")
    # nothing of it in the nodes run's picture: comparable, unless every surface is black on
    # both sides (nothing lit: the shading was not compared)
    nodes = features.run_features(tmp_path, w, "cycles", "nodes")
    assert features.not_comparable(nodes, lit, lit, 0, "nodes") is None
    black_surfaces = black.copy()
    black_surfaces[..., 3] = 1.0
    reason = features.not_comparable(nodes, black_surfaces, black_surfaces, 0, "nodes")
    assert "every surface is black in both" in reason
    assert features.not_comparable(nodes, black, black, 0, "nodes") is None  # no surface: coverage decides
    # a native run whose only light is an area light
    ids[:] = -1
    ids[0, 0, 0] = 3
    w = _worker(tmp_path, ids)
    iso = features.run_features(tmp_path, w, "cycles", "isolated")
    assert "only lights" in features.not_comparable(iso, lit, black + 0.01, 0, "isolated")
    assert features.not_comparable(iso, lit, lit, 1, "isolated") is None


def test_a_run_with_no_pixel_covered_in_both_images_is_not_comparable(tmp_path):
    """A public scene whose core image and Blender's covered disjoint pixels (a fog box drawn on
    one side only): not one pixel was compared, and the run was reported with a ΔE2000 of 0."""
    w = _worker(tmp_path, np.full((4, 5, 2), -1, dtype=np.int32))
    lit = np.full((4, 5, 4), 0.2, dtype=np.float32)
    for config in ("nodes", "isolated", "as-is"):
        entries = features.run_features(tmp_path, w, "cycles", config)
        assert "nothing was compared" in features.not_comparable(entries, lit, lit, 1, config, pixels_compared=0)
        assert features.not_comparable([], lit, lit, 1, config, pixels_compared=0)
        assert features.not_comparable([], lit, lit, 1, config, pixels_compared=3) is None


def test_a_run_whose_surfaces_are_all_black_on_both_sides_is_not_comparable(tmp_path):
    """Two public files (a Bevy baked-lighting demo lit only by its sky texture, a tetra3d example
    with no light): every surface black in Blender's image and the core's, in every run, each
    reported as a match (ΔE2000 0). Black on one side only is a difference, and stays compared."""
    w = _worker(tmp_path, np.full((4, 5, 2), -1, dtype=np.int32))
    black = np.zeros((4, 5, 4), dtype=np.float32)
    black[..., 3] = 1.0
    black[0, 0, 3] = 0.0
    black[0, 0, :3] = 0.3  # the core's background colour where no surface is: not a surface
    lit = black.copy()
    lit[1, 1, :3] = 0.2
    for config in ("nodes", "isolated", "as-is"):
        entries = features.run_features(tmp_path, w, "cycles", config)
        assert "every surface is black in both" in features.not_comparable(entries, black, black, 0, config)
        for one_side in (features.not_comparable(entries, black, lit, 1, config),
                         features.not_comparable(entries, lit, black, 1, config)):
            assert one_side is None or "black in both" not in one_side  # (as-is: its depth of field)
