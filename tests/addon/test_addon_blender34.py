"""The legacy zip in a real Blender (Debian 12's 3.4.1 with Python 3.11 and numpy 1.24).

`blender -b --factory-startup --python-exit-code 1 -P tests/support/addon_blender_child.py -- ...`
with the user scripts and config folders in a temporary directory: install the legacy zip
(bpy.ops.preferences.addon_install), enable it, render the core image on a small generated
scene, render with Cycles and compare, disable and remove it. Skipped, with the reason shown,
when no Blender executable is found (PATH or $BLENDER); CI installs Debian's blender.
"""

from __future__ import annotations

import pytest

from tests.support.addon_support import (HOW_TO_GET_BLENDER, blender_executable, built_zips,  # noqa: F401
                                 expected_classes, real_blender_child)

pytestmark = [pytest.mark.slow]


@pytest.fixture(scope="module")
def blender():
    exe = blender_executable()
    if exe is None:
        pytest.skip(f"no Blender executable on PATH or in $BLENDER: {HOW_TO_GET_BLENDER}")
    return exe


def test_legacy_zip_in_real_blender(blender, built_zips, tmp_path):
    r = real_blender_child(blender, built_zips["legacy"], "legacy",
                           "install,operators,bad_states,fit,disable,uninstall", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    if tuple(r["blender"][:2]) >= (4, 2):
        pytest.skip(f"$BLENDER is {r['blender']}: this test is for the legacy (3.4-4.1) path")
    expected = expected_classes()
    state = r["after_install"]
    assert r["install"] == ["FINISHED"] and r["enable_op"] == ["FINISHED"]
    assert state["enabled"] and set(state["types"]) == expected["types"]
    assert set(state["registered"]) == expected["types"] | expected["groups"] | expected["engines"]
    assert state["layout"] == "vendored" and state["core_module"] == "phong_compare.phong_core"

    # the core render operator, and the rest of the buttons
    assert r["render_core"] == ["FINISHED"], r["render_core"]
    core = r["core_image"]
    assert core["shape"] == [48, 64, 4] and core["covered"] > 0
    assert r["render_blender"] == ["FINISHED"], r["render_blender"]
    assert r["settings_after"] == r["settings_before"]
    assert r["compare"] == ["FINISHED"], r["compare"]
    res = r["result"]
    assert res["valid"] and res["pixels_compared"] > 0
    # Coverage is independent of shading: Cycles 3.4 and the core's rasterizer must cover the
    # same pixels of this scene but for a few on silhouettes.
    assert res["coverage_mismatch_pixels"] <= 0.01 * core["covered"], res
    assert r["images"] == ["Phong Blender", "Phong Core", "Phong ΔE2000"]
    assert r["nodes_built"]["material"] == "Grey [Phong]" and r["nodes_restored"]["material"] == "Grey"
    # Per-pixel Phong in Cycles 3.4 agrees with the core below one JND on this scene.
    assert res["delta_e_p99"] < 1.0, res
    assert r["no_camera"][0] == "ERROR" and "no active camera" in r["no_camera"][1]

    # Fit Phong to Blender: probe renders in Cycles 3.4, the values written, the probe removed
    fit = r["fit"]
    assert fit["result"] == ["FINISHED"], fit
    assert "UNDO" in fit["bl_options"]
    assert fit["before"]["use_phong"] is False and fit["after"]["use_phong"] is True
    assert fit["after"]["shininess"] > 0 and fit["after"]["diffuse"] != fit["before"]["diffuse"]
    assert fit["cached_result"] == ["FINISHED"] and fit["probe_left"] == []

    assert not r["after_disable"]["enabled"] and r["after_disable"]["types"] == []
    assert r["after_disable"]["registered"] == []
    assert r["after_disable"]["properties"] == {"Material": False, "Light": False, "Scene": False}
    assert r["uninstall_op"] == ["FINISHED"] and not r["addon_dir_exists"]


def test_bundled_scenes_panel_settings_in_blender34(blender, tmp_path):
    """Every bundled scene in Debian's Blender 3.4 (``blender -b``, the add-on from this checkout):
    the panels show what the generator meant and what Compare and the engine use; flat and
    Gouraud, which 3.4's Blender side cannot build, are greyed (tests/support/settings_child.py)."""
    import json
    import subprocess

    from tests.addon.test_addon_settings import LIBRARY, SCENES, check_scene
    from tests.support.addon_support import ROOT, foreign_blender_env

    out = tmp_path / "settings.json"
    files = [str(LIBRARY / f"{spec.name}.blend") for spec in SCENES]
    r = subprocess.run([blender, "-b", "--factory-startup", "--python-exit-code", "1", "-P",
                        str(ROOT / "tests" / "support" / "settings_child.py"), "--", str(out), *files],
                       capture_output=True, text=True, timeout=300, env=foreign_blender_env(), cwd=tmp_path)
    assert r.returncode == 0 and out.is_file(), r.stdout[-3000:] + r.stderr[-3000:]
    report = json.loads(out.read_text(encoding="utf-8"))
    if tuple(report["blender"][:2]) >= (4, 2):
        pytest.skip(f"$BLENDER is {report['blender']}: this test is for the legacy (3.4-4.1) path")
    for spec in SCENES:
        check_scene(spec, report["files"][f"{spec.name}.blend"], {"phong"})


def test_extension_zip_installs_as_a_legacy_addon_in_blender34(blender, built_zips, tmp_path):
    """The 4.2+ extension zip given to 3.4's legacy installer: one package folder (nothing
    scattered over the add-ons folder), enabled, and Compare runs with colour-science imported
    from the zip's wheels (core._WheelFinder)."""
    import os

    r = real_blender_child(blender, built_zips["extension"], "legacy", "install,operators", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    if tuple(r["blender"][:2]) >= (4, 2):
        pytest.skip(f"$BLENDER is {r['blender']}: this test is for the legacy (3.4-4.1) path")
    addons = tmp_path / "user" / "scripts" / "addons"
    assert sorted(os.listdir(addons)) == ["phong_compare"], sorted(os.listdir(addons))
    assert r["install"] == ["FINISHED"] and r["enable_op"] == ["FINISHED"]
    assert r["after_install"]["enabled"] and "blender_manifest.toml" in r["installed_files"]
    assert r["compare"] == ["FINISHED"], r["compare"]
    assert r["result"]["valid"] and r["result"]["pixels_compared"] > 0
    assert "fake_module" not in r["_log"]
