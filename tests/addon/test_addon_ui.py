"""The add-on with Blender's UI (Debian's Blender 3.4 on a virtual display, xvfb-run).

What background-mode tests cannot see (no screen, no event loop): Compare puts the heat map in
an Image Editor fitted to it, splitting one off the 3D View when the screen has none; Show
Image and Flip switch it; every panel draws on its tab, the sidebar's Phong tab included, and
no button label is cut at the default widths; a shininess edit changes the viewport's pixels
(Material Preview and Rendered) without a Build; Undo keeps the result images; Compare started
as from its button shows its progress in the status bar and stops on a real Esc key press
(xdotool). Skipped, with how to enable it, without a Blender executable, xvfb-run or xdotool.
"""

from __future__ import annotations

import pytest

from tests.support.addon_support import blender_with_display, built_zips, real_blender_gui_child  # noqa: F401

pytestmark = [pytest.mark.slow]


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
    # fitted: the whole image inside the editor, filling it in one direction (not 1:1 on a corner)
    view = r["editor_view"][0]
    (x0, y0), (x1, y1) = view["corners"]
    w, h = view["region"]
    assert 0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h, view
    assert max((x1 - x0) / w, (y1 - y0) / h) > 0.85, view
    # Flip toggles core and Blender
    assert r["gui_flip"] == ["FINISHED"] and r["editor_images_after_flip"] == ["Phong Blender"]
    assert r["editor_images_after_flip_again"] == ["Phong Core"]


def test_panels_draw_on_their_tabs(blender_with_display, built_zips, tmp_path):
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_panels", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["panel_failures"] == [], "\n".join(r["panel_failures"])
    draws = r["panel_draws"]
    # Fog, Objects, Help are closed by default (not drawn); the others are open on their tab
    for panel in ("PHONG_PT_material", "PHONG_PT_light", "PHONG_PT_render", "PHONG_PT_render_model",
                  "PHONG_PT_render_statistics", "PHONG_PT_sidebar", "PHONG_PT_sidebar_statistics",
                  "PHONG_PT_sidebar_notes"):
        assert draws.get(panel, 0) > 0, f"{panel} was never drawn: {draws}"
    # every button label fits its share of the row at the default widths ("Restore Original M...")
    cut = [b for b in r["button_widths"] if b[2] > b[3]]
    assert cut == [], f"labels cut (text, region, needed px, available px): {cut}; regions {r['regions']}"


def test_fit_phong_to_blender_is_undone_by_undo(blender_with_display, built_zips, tmp_path):
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_fit", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["gui_fit"] == ["FINISHED"], r["gui_fit"]
    before, after, undone = r["gui_fit_before"], r["gui_fit_after"], r["gui_fit_undone"]
    assert not before["use_phong"] and after["use_phong"] and after["diffuse"] != before["diffuse"]
    assert r["gui_undo"] == ["FINISHED"] and undone == before


def test_viewport_follows_a_shininess_edit_without_a_build(blender_with_display, built_zips, tmp_path):
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_live", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["gui_live_build"] == ["FINISHED"]
    for shading in ("MATERIAL", "RENDERED"):  # EEVEE's Material Preview, Cycles' Rendered view
        got = r["gui_live"][shading]
        assert got["slot"] == "Red [Phong]", "the edit rebuilt the setup"
        # the sphere's highlight: a few hundred pixels of the 3D View change visibly
        assert got["changed_pixels"] > 200 and got["max_change"] > 0.2, got


def test_undo_keeps_the_result_images(blender_with_display, built_zips, tmp_path):
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_undo", tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["gui_undo_compare"] == ["RUNNING_MODAL"] and r["gui_undo_edit"] == ["FINISHED"]
    edit = r["gui_undo_after_edit"]  # Ctrl+Z of an edit made after Compare
    assert edit["shininess"] == 20.0, "the edit was not undone"
    assert edit["images"] == {"Phong Core": 0.0, "Phong Blender": 0.0, "Phong ΔE2000": 0.0}, edit
    assert not any(edit["black"].values()) and edit["stats_equal"] and edit["valid"]
    # Ctrl+Z of the Compare itself takes images and statistics back; Ctrl+Shift+Z restores both
    assert r["gui_undo_after_compare_undone"] == {"images": [], "valid": False}
    redo = r["gui_undo_after_redo"]
    assert redo["images"] == {"Phong Core": 0.0, "Phong Blender": 0.0, "Phong ΔE2000": 0.0} and redo["valid"]


def test_compare_shows_progress_and_esc_cancels_it(blender_with_display, built_zips, tmp_path):
    # the exit status is 1 after any Esc press (Blender's G.is_break), whatever the add-on does
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_cancel", tmp_path,
                               exit_codes=(0, 1))
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["gui_cancel_first"] == ["RUNNING_MODAL"] and r["gui_cancel_invoke"] == ["RUNNING_MODAL"]
    first = r["gui_cancel_first_lines"]  # the status-bar lines of a whole Compare, in order
    for stage in ("extracting the scene", "core render", "Cycles render", "CIEDE2000 comparison"):
        assert any(f"Phong compare: {stage}" in line for line in first), (stage, first)
    assert all(line.endswith("(Esc cancels)") for line in first)
    got = r["gui_cancel"]
    assert got["xdotool"] == 0 and got["esc_at"].startswith("Phong compare: core render")
    assert not got["running_after"] and got["seconds_to_cancel"] < 5.0, got
    assert got["stats_kept"] and got["core_image_kept"], "a cancelled Compare changed the previous results"
    percents = [int(line.split(" %")[0].rsplit(" ", 1)[1]) for line in got["lines"] if "core render" in line]
    assert len(percents) >= 2 and percents == sorted(percents), got["lines"]


def test_run_ladder_shows_each_rung_and_esc_cancels_it(blender_with_display, built_zips, tmp_path):
    """Run Ladder from its button in Blender 3.4's UI: modal, the status bar and its panel show
    "rung k of N: its label" and the percentage (screenshots under the test's folder, shots/),
    the scene's settings are as before at every tick and after; a second run cancelled by a
    real Esc keeps the first run's table and leaves the scene as it was. Cycles' denoising on
    in a Blender without a denoiser (Debian's 3.4) is refused at once, saying so."""
    r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_ladder", tmp_path,
                               exit_codes=(0, 1))  # 1: Esc was pressed in the session (see above)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["gui_ladder_invoke"] == ["RUNNING_MODAL"] and r["gui_ladder_cancel_invoke"] == ["RUNNING_MODAL"]
    if r["gui_ladder_denoising"] == [True, ""]:  # denoising on, no denoiser in this build: said at once
        refused = r["gui_ladder_denoise"]
        assert refused[0] == "ERROR" and "no denoiser" in refused[1], refused
    got = r["gui_ladder"]
    rungs = [line for line in got["lines"] if line.startswith("Phong ladder: rung ")]
    from phong_core.ladder import RUNGS  # noqa: PLC0415 - every rung of the ladder, in its order

    assert any(line.startswith(f"Phong ladder: rung 1 of {len(RUNGS)}: the file as saved") for line in rungs), r["_log"]
    assert len({line.split()[3] for line in rungs}) >= 4, rungs  # several rungs went by, one at a time
    ks = [int(line.split()[3]) for line in rungs]
    assert ks == sorted(ks) and all(line.endswith("(Esc cancels)") for line in got["lines"])
    percents = [int(line.split(" %")[0].rsplit(" ", 1)[1]) for line in got["lines"]]
    assert percents == sorted(percents) and percents[-1] >= 97, got["lines"]
    assert got["changed_between_steps"] == [] and got["after"] == [], (got["changed_between_steps"], got["after"])
    assert not got["running_after"] and got["table"] is not None and got["table"]["size"] == [80, 45]
    assert got["panel_draws"].get("while_running", 0) > 0, "the ladder's panel never drew while it ran"
    assert got["shots"] and all(code == 0 for _p, _t, code in got["shots"]), got["shots"]
    cancel = r["gui_ladder_cancel"]
    assert cancel["xdotool"] == 0 and ": rung " in cancel["esc_at"], cancel
    assert not cancel["running_after"] and cancel["seconds_to_cancel"] < 10.0, cancel
    assert cancel["table_kept"] and cancel["after"] == [] and cancel["changed_between_steps"] == [], cancel
