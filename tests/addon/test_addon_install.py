"""The built add-on in the bpy module (Blender 5.3): install, enable, use, disable, uninstall.

Each test runs tests/support/addon_blender_child.py in a child process whose Blender user folders
are a temporary directory (BLENDER_USER_RESOURCES), so nothing touches the real user setup
or the other tests' Blender state. Expected class names come from the sources (ast), the
comparison numbers are recomputed here with colour-science directly, and images of a failed
comparison are saved under out/test-failures/.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.support.addon_support import bpy_child, built_zips, expected_classes, save_failure_images  # noqa: F401

pytestmark = [pytest.mark.blender, pytest.mark.slow]

ID_TYPES = ("Material", "Light", "Scene")


def check_registered(state: dict, expected: dict) -> None:
    assert state["enabled"], "add-on not enabled"
    assert set(state["types"]) == expected["types"], "bpy.types differs from the classes in the sources"
    assert set(state["registered"]) == expected["types"] | expected["groups"] | expected["engines"]
    assert state["pointers"] == {t: f"PHONG_PG_{t.lower()}" for t in ID_TYPES}


def check_unregistered(state: dict) -> None:
    assert not state["enabled"]
    assert state["types"] == [], "classes left in bpy.types"
    assert state["registered"] == [], "classes still registered"
    assert state["properties"] == {t: False for t in ID_TYPES}, "phong properties left on ID types"


def delta_e_2000(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """CIEDE2000 straight from colour-science (not phong_core.compare): linear Rec.709, D65."""
    import colour

    lab = lambda rgb: colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb.astype(np.float64), "ITU-R BT.709"))
    return colour.delta_E(lab(a), lab(b), method="CIE 2000")


def test_extension_lifecycle_and_operators(built_zips, tmp_path):
    images = tmp_path / "images"
    r = bpy_child(built_zips["extension"], "extension", "install,no_images,operators,bad_states,disable,enable,uninstall",
                  tmp_path, images=images)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    expected = expected_classes()

    # install + enable: every class registered, the vendored core, the bundled wheels
    assert r["install"] == ["FINISHED"]
    check_registered(r["after_install"], expected)
    assert r["after_install"]["layout"] == "vendored"
    assert r["after_install"]["core_module"].endswith("phong_compare.phong_core")
    assert r["wheel_files"] > 0, "the manifest's wheels were not installed"

    # the operators on a small generated scene (background mode)
    before = r["nodes_before"]
    assert before == {"material": "Grey", "nodes": ["ShaderNodeBsdfPrincipled", "ShaderNodeOutputMaterial"],
                      "phong_materials": [], "phong_groups": []}
    assert r["build_nodes"] == ["FINISHED"], r["build_nodes"]
    built = r["nodes_built"]
    assert built["material"] == "Grey [Phong]" and "ShaderNodeEmission" in built["nodes"], built
    assert built["phong_materials"] == ["Grey [Phong]", "Red [Phong]"] and built["phong_groups"]
    assert r["restore"] == ["FINISHED"], r["restore"]
    assert r["nodes_restored"] == before, "restore did not give back the original materials"
    assert r["restore_again"][0] == "ERROR" and "poll" in r["restore_again"][1]
    assert r["render_core"] == ["FINISHED"], r["render_core"]
    assert r["core_image"]["shape"] == [48, 64, 4] and r["core_image"]["covered"] > 0
    assert r["render_blender"] == ["FINISHED"], r["render_blender"]
    assert r["blender_image"]["shape"] == [48, 64, 4]
    assert r["settings_after"] == r["settings_before"], "user render settings not restored"
    assert r["nodes_after_blender"] == r["nodes_before"], "Render Blender Image left the Phong nodes in place"
    assert r["compare"] == ["FINISHED"], r["compare"]
    assert r["images"] == ["Phong Blender", "Phong Core", "Phong ΔE2000"]
    assert r["nodes_after_compare"] == r["nodes_before"]

    core, blender, heat = (np.load(images / f"{k}.npy") for k in ("core", "blender", "heat"))
    res = r["result"]
    both = (core[..., 3] >= 0.999) & (blender[..., 3] >= 0.999)
    de = delta_e_2000(core[both][:, :3], blender[both][:, :3])
    try:
        assert res["valid"] and res["engine"] == "CYCLES" and (res["width"], res["height"]) == (64, 48)
        # bpy 5.3 tells surfaces apart: the ΔE figures are over the same-surface pixels, the
        # ones over every pixel covered in both (recomputed here) are kept beside them
        assert res["same_surface"] and res["surface_note"] == ""
        assert res["pixels_compared"] + res["visibility_mismatch_pixels"] == int(both.sum()) > 0
        assert res["coverage_mismatch_pixels"] == int(((core[..., 3] >= 0.5) != (blender[..., 3] >= 0.5)).sum())
        assert res["delta_e_max_all"] == pytest.approx(float(de.max()), rel=1e-4, abs=1e-5)
        assert res["delta_e_mean_all"] == pytest.approx(float(de.mean()), rel=1e-4, abs=1e-5)
        assert res["above_jnd_all"] == pytest.approx(float((de > 1.0).mean()), abs=1e-6)
        assert res["delta_e_max"] <= res["delta_e_max_all"]
        assert res["seconds_core"] > 0 and res["seconds_blender"] > 0 and res["seconds_compare"] > 0
        # Same Phong model on both sides: Cycles agrees well below one JND (the parity tests,
        # tests/test_blender_*.py, hold the measured thresholds; this is the button's sanity check).
        assert res["delta_e_p99"] < 1.0, f"core and Cycles disagree: p99 ΔE2000 {res['delta_e_p99']}"
    except AssertionError:
        d = save_failure_images("addon_compare", {"core": core, "blender": blender, "heat": heat})
        print(f"images saved in {d}")
        raise

    assert r["spot"]["cutoff"] == pytest.approx(r["spot"]["spot_size"] / 2.0)

    # bad states are reported, not crashed on
    assert r["no_camera"][0] == "ERROR" and "no active camera" in r["no_camera"][1]
    assert r["no_mesh"][0] == "ERROR" and "no render-visible mesh" in r["no_mesh"][1]
    assert r["use_existing_without_images"][0] == "ERROR" and "render it first" in r["use_existing_without_images"][1]

    # disable / enable again / uninstall
    assert r["disable_op"] == ["FINISHED"]
    check_unregistered(r["after_disable"])
    check_registered(r["after_enable"], expected)
    assert r["uninstall_op"] == ["FINISHED"]
    check_unregistered(r["after_uninstall"])
    assert not r["addon_dir_exists"] and r["left_files"] == []
    assert r["wheel_files_left"] == [], f"wheel files left behind: {r['wheel_files_left'][:5]}"


def test_legacy_zip_installs_in_blender_5_too(built_zips, tmp_path):
    r = bpy_child(built_zips["legacy"], "legacy", "install,disable,uninstall", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"])
    check_registered(r["after_install"], expected_classes())
    assert r["after_install"]["layout"] == "vendored"
    assert any(f.startswith("_vendor/colour/") for f in r["installed_files"])
    check_unregistered(r["after_disable"])
    assert r["uninstall_op"] == ["FINISHED"] and not r["addon_dir_exists"]


def test_statistics_live_values_notes_and_saved_results(built_zips, tmp_path):
    """Issue 14, headless in bpy 5.3: the panel's figures on the default cube are the
    same-surface ones; an edit of the original material's Phong values changes Cycles' and
    EEVEE's renders without a Build (per pixel and Gouraud) and they match the core's image of
    the new values; each object is classified; the results survive saving and reopening."""
    images = tmp_path / "images"
    r = bpy_child(built_zips["extension"], "extension", "install,default_cube,live,notes,persist", tmp_path,
                  images=images)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]

    # 1. the default cube: ΔE over pixels showing the same surface (recomputed from the images
    # and the surface ids), the other-surface pixels apart
    cube = r["default_cube"]
    assert cube["compare"] == ["FINISHED"] and cube["objects"] == ["Camera", "Cube", "Light"]
    res = cube["result"]
    core, blender, same = (np.load(images / f"cube_{k}.npy") for k in ("core", "blender", "same"))
    both = (core[..., 3] >= 0.999) & (blender[..., 3] >= 0.999)
    de_all = delta_e_2000(core[both][:, :3], blender[both][:, :3])
    de_same = delta_e_2000(core[both & same][:, :3], blender[both & same][:, :3])
    assert res["same_surface"] and res["visibility_mismatch_pixels"] == int((both & ~same).sum()) > 0
    assert res["pixels_compared"] == int((both & same).sum())
    assert res["delta_e_max"] == pytest.approx(float(de_same.max()), rel=1e-4, abs=1e-5)
    assert res["delta_e_max_all"] == pytest.approx(float(de_all.max()), rel=1e-4, abs=1e-5)
    assert res["delta_e_max"] < 0.1 < 1.0 < res["delta_e_max_all"], res  # the edge pixel is not a shading error
    assert [n[:2] for n in cube["notes"]] == [["Cube", "EXACT"], ["Light", "EXACT"]]

    # 2. live Phong values: Build once, then edit the original (the copy's panel edits it too)
    live = r["live"]
    for mode in ("PHONG", "GOURAUD"):
        entry = live[mode]
        assert live[f"{mode}_build"] == ["FINISHED"] and entry["copy"] == "Red [Phong]"
        assert entry["panel_edits"] == "Red" and entry["slot_still_copy"] == "Red [Phong]"  # no rebuild
        arrays = {k: np.load(images / f"live_{mode}_{k}.npy")
                  for k in ("before_CYCLES", "before_EEVEE", "before_core", "after_CYCLES", "after_EEVEE", "after_core")}
        for engine in ("CYCLES", "EEVEE"):
            before, after, core_after = arrays[f"before_{engine}"], arrays[f"after_{engine}"], arrays["after_core"]
            assert np.abs(after - before).max() > 0.2, f"{mode} {engine}: the edit did not change the render"
            covered = (after[..., 3] >= 0.999) & (core_after[..., 3] >= 0.999)
            de = delta_e_2000(after[covered][:, :3], core_after[covered][:, :3])
            try:
                assert np.percentile(de, 99) < 1.0, f"{mode} {engine}: render after the edit is not the new values"
            except AssertionError:
                d = save_failure_images(f"addon_live_{mode}_{engine}", {"before": before, "after": after,
                                                                        "core_after": core_after})
                print(f"images saved in {d}")
                raise
    assert live["PHONG"]["group_n"] == 4.0
    # unticking the Phong box switches the setup to the Principled BSDF's mapping at once
    assert live["PHONG"]["group_kd_unticked"] == pytest.approx(live["PHONG"]["mapped"], abs=1e-6)
    assert live["PHONG"]["mapped"] == pytest.approx([0.8, 0.2, 0.1], abs=1e-6)

    # 5. every object classified: rendered exactly, approximated (how), skipped (why)
    got = {name: (status, text) for name, status, text in r["notes"]}
    assert r["notes_build"] == ["FINISHED"] and r["notes_source"] == "Build"
    assert got["Props Instance"][0] == "EXACT" and "instanced" in got["Props Instance"][1]
    assert got["Plane"][0] == "APPROXIMATED" and "linked (texture?)" in got["Plane"][1]
    assert got["Sphere"] == ("EXACT", "its material's Phong values")
    assert got["Panel Light"][0] == "APPROXIMATED" and "area light" in got["Panel Light"][1]
    assert got["Hidden"][0] == "SKIPPED" and "hide_render" in got["Hidden"][1]
    assert got["Marker"][0] == "IGNORED" and got["Lamp"][0] == got["Sun"][0] == "EXACT"

    # 3. the images are packed into the file: reopened, every pixel is back
    p = r["persist"]
    assert r["persist_compare"] == ["FINISHED"] and r["persist_cleared"] == []
    assert p["packed"] == ["Phong Blender", "Phong Core", "Phong ΔE2000"]
    assert p["max_diff"] == {"Phong Core": 0.0, "Phong Blender": 0.0, "Phong ΔE2000": 0.0}
    assert p["stats_equal"] and p["valid"]
