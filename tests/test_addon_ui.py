"""The add-on with Blender's UI (Debian's Blender 3.4 on a virtual display, xvfb-run).

Compare must put the heat map in an Image Editor, splitting one off the 3D View when the screen
has none, and Show Image must switch that editor. Background-mode tests cannot see this (no
screen). Skipped, with how to enable it, without a Blender executable or xvfb-run.
"""

from __future__ import annotations

import shutil

import pytest

from tests.addon_support import HOW_TO_GET_BLENDER, blender_executable, built_zips, real_blender_gui_child  # noqa: F401

pytestmark = [pytest.mark.slow]


@pytest.fixture(scope="module")
def blender_with_display():
    exe = blender_executable()
    if exe is None:
        pytest.skip(f"no Blender executable on PATH or in $BLENDER: {HOW_TO_GET_BLENDER}")
    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run not found: apt-get install xvfb (Blender's UI needs a display)")
    return exe


def test_compare_shows_the_heat_map_in_a_new_image_editor(blender_with_display, built_zips, tmp_path):
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_show", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["background"] is False
    assert "IMAGE_EDITOR" not in r["areas_before"]
    assert r["gui_compare"] == ["FINISHED"], r["gui_compare"]
    assert r["areas_after"].count("IMAGE_EDITOR") == 1
    assert r["areas_after"].count("VIEW_3D") == r["areas_before"].count("VIEW_3D"), "the 3D View was replaced, not split"
    assert len(r["areas_after"]) == len(r["areas_before"]) + 1
    assert r["editor_images"] == ["Phong ΔE2000"]
    assert r["gui_show_core"] == ["FINISHED"] and r["editor_images_after_show"] == ["Phong Core"]


def test_panels_draw_on_their_tabs(blender_with_display, built_zips, tmp_path):
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_panels", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["panel_failures"] == [], "\n".join(r["panel_failures"])
    draws = r["panel_draws"]
    # Fog is closed by default (not drawn); the others are open on their tab
    for panel in ("PHONG_PT_material", "PHONG_PT_light", "PHONG_PT_render", "PHONG_PT_render_model",
                  "PHONG_PT_render_statistics"):
        assert draws.get(panel, 0) > 0, f"{panel} was never drawn: {draws}"


def test_fit_phong_to_blender_is_undone_by_undo(blender_with_display, built_zips, tmp_path):
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_fit", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["gui_fit"] == ["FINISHED"], r["gui_fit"]
    before, after, undone = r["gui_fit_before"], r["gui_fit_after"], r["gui_fit_undone"]
    assert not before["use_phong"] and after["use_phong"] and after["diffuse"] != before["diffuse"]
    assert r["gui_undo"] == ["FINISHED"] and undone == before
