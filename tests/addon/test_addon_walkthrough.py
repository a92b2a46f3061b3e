"""The panel's buttons in their order on the bundled scenes, in Debian's Blender 3.4 UI (xvfb-run).

One Blender process walks through blend_scenes/ (SUITE_WALK; PHONG_WALK_ALL=1: every file) as a student would
(tests/support/addon_blender_walk.py): open the file, the sidebar's Phong tab, Build Phong Nodes,
Compare from its button, Fit Phong to Blender on the selected object's material, Render Core
Image, Render Engine > Phong (course) in Rendered shading; renders at 64x36. What the panels on
screen draw (their draw functions given a recording layout over the real one) must equal what
renders:

- the Lighting Model and Fog settings the sidebar draws when the file opens equal what the scene
  generator meant (phong_tools/scenes/), the extraction Compare used (Render Core Image's where
  this Blender refuses the file's shading mode) and the engine's viewport scene; the Shading
  choice offers only per-pixel Phong on 3.4 (test_addon_settings.check_scene, the same check as
  the GUI-less one on 5.x and ``blender -b`` 3.4);
- Build and Compare run, or, where the file's mode is one 3.4 cannot build (Gouraud, flat),
  both refuse with the reason the panel shows greyed;
- after Fit, the Material tab draws the fitted values, ticked, and they are the material's values
  in Render Core Image's extraction and in the engine's scene; every other material's too (its
  Phong values or its mapping, as the panel reads them); the fit is not the degenerate Kd 0;
- the engine's viewport renders (no error, surfaces covered); screenshots of three scenes.

Skipped, with how to enable it, without a Blender executable, xvfb-run or xdotool.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from tests.support.addon_support import blender_with_display, built_zips, real_blender_gui_child  # noqa: F401

pytestmark = [pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "blend_scenes"
SHOTS = ("07_shading_spheres", "18_fog_linear", "33_toon_shading")
ALL_SCENES = sorted(p.stem for p in LIBRARY.glob("*.blend"))
# The suite's walk: one scene of each kind the panel treats differently (the terms; the old flat
# keys migrated on open: shading in 07 and 26, fog in 18; Gouraud and flat refused on 3.4; plain
# Principled materials; toon), a sixth of the library and of the walk's 281 s on this 2-core
# machine. PHONG_WALK_ALL=1 walks every bundled scene (the check, measured: 104 tests
# passed), the lights, the spot, exp2 fog and the scene far from the origin among them.
SUITE_WALK = ("01_ambient_only", "07_shading_spheres", "18_fog_linear", "26_hard_ngons_concave", "29_plain_principled",
              "33_toon_shading")
SCENE_NAMES = ALL_SCENES if os.environ.get("PHONG_WALK_ALL") == "1" else [n for n in ALL_SCENES if n in SUITE_WALK]
COEFFICIENTS = ("ambient", "diffuse", "specular", "emission", "shininess")


@pytest.fixture(scope="module")
def walk(blender_with_display, built_zips, tmp_path_factory):
    """The walk-through's report: {"walk": {scene: what was seen}, "crashed": {scene: Blender's
    last output}}. Where Blender dies (a segfault) on a scene, the walk goes on in a new process
    from that scene once more (Blender 3.4's UI has segfaulted between two files about once in
    three walks here, on different scenes, not traced to the add-on), and where it dies on the
    same scene again from the next one, that scene's tests failing saying so."""
    walked, crashed, retried, r = {}, {}, {}, None
    skip = [n for n in ALL_SCENES if n not in SCENE_NAMES]  # not walked in this run
    for attempt in range(6):
        tmp = tmp_path_factory.mktemp("walk")
        try:
            r = real_blender_gui_child(blender_with_display, built_zips["legacy"], "legacy", "install,gui_walk", tmp,
                                       timeout=900, scenes=LIBRARY, shots=",".join(SHOTS), skip=",".join(skip))
        except AssertionError as e:
            progress = tmp / "walk-progress.json"
            if not progress.is_file():
                raise
            got = json.loads(progress.read_text(encoding="utf-8"))
            walked.update(got["walk"])
            skip += list(got["walk"])
            if got["current"] not in retried:  # once more in a new Blender: a crash that comes back is the test's
                retried[got["current"]] = str(e)[-300:]
                continue
            crashed[got["current"]] = str(e)[-1500:]
            skip.append(got["current"])
            continue
        assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
        walked.update(r["walk"])
        break
    refused = {name: {k: len(v) for k, v in e.items() if k.endswith("_refused")} for name, e in walked.items()}
    refused = {k: v for k, v in refused.items() if v}
    if refused:  # Blender refused a step while a thread ran a callback that may not write (the walk waited)
        print("walk-through: refused and waited for (ticks):", refused, "jobs seen:",
              sorted({str(j) for e in walked.values() for k, v in e.items() if k.endswith("_refused") for j in v})[:8])
    if retried:  # Blender 3.4's UI has segfaulted between two files about once in three walks (not traced)
        print("walk-through: Blender crashed and the scene was walked again in a new process: "
              + "; ".join(f"{k}: ...{v[-120:]}" for k, v in retried.items()))
    return {"walk": walked, "crashed": crashed, "retried": retried, "blender": r["blender"] if r else None}


def _close(a, b, tol=1e-6) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))))


def test_every_bundled_scene_was_walked_through(walk):
    assert walk["crashed"] == {}, "Blender crashed on: " + "\n\n".join(f"{k}: {v}" for k, v in walk["crashed"].items())
    assert sorted(walk["walk"]) == SCENE_NAMES
    assert walk["blender"][:2] == [3, 4]


def _entry(walk, name):
    assert name not in walk["crashed"], f"Blender crashed on {name}: {walk['crashed'][name]}"
    return walk["walk"][name]


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_the_panel_shows_what_renders(walk, name):
    from phong_tools.scenes.registry import SCENES  # noqa: PLC0415
    from tests.addon.test_addon_settings import check_scene  # noqa: PLC0415

    spec = next(s for s in SCENES if s.name == name)
    e = _entry(walk, name)
    extracted = e["extracted"]
    refused = "needs Blender 4.2" in " ".join(e["build"])
    if refused:  # the file's mode is greyed in the panel, with this reason, and both buttons say it
        mode = e["shown"]["phong.shading.mode"]
        assert mode in ("gouraud", "flat") and not e["shown"]["phong.shading.mode:offered"][mode.upper()], e["shown"]
        assert e["build"][0] == "ERROR" and f"{mode} shading needs Blender 4.2" in e["build"][1], e["build"]
        assert not e["compare_valid"], "Compare gave statistics of a mode this Blender cannot build"
    else:
        assert e["build"] == ["FINISHED"], e["build"]
        assert e["compare"] == ["RUNNING_MODAL"] and e["compare_valid"], e["compare"]
        assert "compare" in extracted
    assert "core" in extracted, "Render Core Image extracted nothing"
    for used in [k for k in ("compare", "core") if k in extracted]:
        seen = {"legacy_left": e["legacy_left"], "note": e["note"], "shown": e["shown"],
                "compare": extracted[used], "engine": e["engine"]}
        check_scene(spec, seen, {"phong"})


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_fit_and_the_materials_are_what_renders(walk, name):
    e = _entry(walk, name)
    assert e["fit"] == ["FINISHED"], (e["fit_object"], e["fit"])
    materials = e["materials"]  # each material as its Phong panel reads it, after Fit
    source = materials[e["fit_material"]]["source"]
    drawn = e["material_panel"][source]  # what the Material tab drew after Fit
    assert materials[source]["use_phong"], "Fit did not tick Use Phong"
    for k in COEFFICIENTS:
        assert _close(drawn[f"phong.{k}"], materials[source][k]), (k, drawn[f"phong.{k}"], materials[source][k])
    assert "fitted to" in (e["fit_message"] or ""), e["fit_message"]
    assert max(drawn["phong.diffuse"]) > 0.0 or max(drawn["phong.ambient"]) > 0.0, "the degenerate fit"
    for where in ("core", "engine"):
        records = e["extracted"]["core"]["materials"] if where == "core" else e["engine"]["materials"]
        assert records, where
        for rec in records:
            if rec["name"] not in materials:
                continue  # faces without a material: Blender's grey, no panel
            shown = materials[rec["name"]]
            for k in COEFFICIENTS:
                assert _close(rec[k], shown[k]), (where, rec["name"], k, rec[k], shown[k])
        assert any(rec["name"] in (source, e["fit_material"]) for rec in records), (where, source, records)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_the_engine_renders_the_scene_in_the_viewport(walk, name):
    e = _entry(walk, name)
    assert e["engine_error"] is None and e["engine"] is not None, e["engine_error"]
    assert e["engine_covered"] > 0


def test_screenshots_show_the_engine_in_the_viewport(walk):
    from phong_core.imageio import read_image  # noqa: PLC0415

    for name in SHOTS:
        png = read_image(_entry(walk, name)["screenshot"])
        # the window holds the sidebar, the Properties editor and the 3D View with the core's image
        assert png.shape[0] >= 600 and png.shape[1] >= 1000, png.shape
        assert np.ptp(png[..., :3]) > 0.3, name
