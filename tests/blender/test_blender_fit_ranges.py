"""The fit's ranges and its degenerate case against Blender's own renders (bpy 5.3, Cycles).

A default cube with a light, after Build: its slot holds the generated copy 'Material [Phong]',
whose nodes follow the scene's lights, not the probe's. Probed as it is, with Ke estimated from
the unlit side (the fit before the constraints), the copy gives the degenerate fit the
real-world files showed (Ke standing in for the diffuse term); fitted as the user's material
(its original, a Principled BSDF whose default mapping Kd 0.8 is Blender's Lambert lobe) it is
not degenerate. The bundled principled scene, whose metals fit Ks ~10 without bounds, stays
within OpenGL's ranges by default and leaves them with the free fit. The add-on's operator
after Build writes the original's values, and the built setup follows them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs

bpy = bs.bpy
from phong_compare import pipeline, probes  # noqa: E402

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]


def cube_with_light():
    scene = bs.reset()
    bs.camera(scene)
    mat = bs.material("Material", base_colour=(0.8, 0.8, 0.8))
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    cube = bpy.context.active_object
    cube.data.materials.append(mat)
    bs.light(scene, "point", energy=1000.0)
    return scene, mat


def within_opengl(entry):
    colours = [v for k in ("ambient", "diffuse", "specular", "emission") for v in entry[k]]
    return min(colours) >= 0.0 and max(colours) <= 1.0 and 0.0 <= entry["shininess"] <= 128.0


def test_the_phong_copy_is_fitted_as_the_users_material():
    scene, mat = cube_with_light()
    pipeline.build_nodes(scene)
    copy = next(m for m in bpy.data.materials if m.get("phong_compare_generated"))
    assert copy.get("phong_compare_original") == mat
    # the copy probed as it is, Ke from its unlit side: the degenerate fit
    with probes.ProbeScene([copy]) as probe:
        samples = probe.probe(probes.FIT_LIGHTS, "CYCLES")[0]
    old = probes.fit.fit_phong(samples, "phong", **probes.FIT_OPTIONS, **probes.fit.RANGES["free"])
    default = probes.default_material(mat, "phong")
    assert probes.fit.degenerate(old, default) is not None, old
    # asked for the copy, the fit probes the original
    got = probes.fit_materials([copy], "CYCLES", ("phong",), cache_dir=False)
    assert set(got) == {copy.name_full, mat.name_full}
    entry = got[copy.name_full]["phong"]
    assert entry == got[mat.name_full]["phong"]
    assert entry["degenerate"] is None and within_opengl(entry)
    # Blender's Lambert lobe of base colour 0.8 with its Fresnel loss: Kd a little below 0.8
    assert 0.65 < min(entry["diffuse"]) <= max(entry["diffuse"]) < 0.8
    assert entry["emission"] == [0.0, 0.0, 0.0]
    assert entry["error"]["fitted"]["mean"] < entry["error"]["default"]["mean"]
    pipeline.restore(scene)


def test_bundled_metals_stay_in_opengls_ranges_unless_free(tmp_path, capsys):
    """`phong fit FILE.blend` (phong_tools.fit) on the bundled principled scene, both ranges."""
    from phong_tools import fit as fit_cli

    blend = ROOT / "blend_scenes" / "29_plain_principled.blend"
    got = {}
    for ranges in ("opengl", "free"):
        out = tmp_path / f"{ranges}.json"
        args = [str(blend), "--out", str(out)] + (["--fit", "free"] if ranges == "free" else [])
        assert fit_cli.main(args) == 0
        got[ranges] = json.loads(out.read_text())
        printed = capsys.readouterr().out
        assert all(f"{name}: Ka (" in printed for name in got[ranges]) and "Ke (" in printed
    bounded, free = got["opengl"], got["free"]
    assert set(bounded) == set(free) and len(bounded) >= 4
    for name, entry in bounded.items():
        assert within_opengl(entry), (name, entry)
        assert entry["ranges"] == "opengl" and entry["degenerate"] is None
    # the metals' highlights are brighter than white: the free fit leaves the ranges there
    assert max(max(e["specular"]) for e in free.values()) > 1.5
    assert not all(within_opengl(e) for e in free.values())
    # bounded, the fit is still no worse than the default mapping on its probe
    for name, entry in bounded.items():
        assert entry["error"]["fitted"]["mean"] <= entry["error"]["default"]["mean"] + 1e-9, (name, entry["error"])
    bs.reset()


def test_fit_after_build_writes_what_the_panel_shows(tmp_path):
    """The built extension in a child bpy: the default cube, Build, Fit on the slot's copy."""
    from tests.support.addon_support import bpy_child, build

    out = tmp_path / "dist"
    r = build(out)
    assert r.returncode == 0, r.stderr
    zip_path = next(out.glob("phong_compare-*[0-9].zip"))
    res = bpy_child(zip_path, "extension", "install,fit_built", tmp_path)
    assert res["errors"] == [], "\n".join(res["errors"]) + res["_log"]
    f = res["fit_built"]
    assert f["build"] == ["FINISHED"] and f["slot"] == "Material [Phong]"
    assert f["result"] == ["FINISHED"], f
    before, after = f["before"], f["after"]
    assert before["use_phong"] is False and after["use_phong"] is True
    assert 0.65 < min(after["diffuse"]) < 0.8 and after["emission"] == [0.0, 0.0, 0.0]  # not degenerate
    assert max(after["specular"]) <= 1.0 and after["shininess"] <= 128.0
    assert f["copy_after"] == f["copy_before"]  # the copy's own values are never the ones written
    # the built setup follows the original's new values (live.py)
    for sock, key in f["inputs"]:
        np.testing.assert_allclose(f["nodes_after"][sock], after[key], rtol=1e-6, err_msg=sock)
    assert f["nodes_after"] != f["nodes_before"]
    # the message says what changed: before (the default mapping it rendered with) -> after
    kd_before = "(" + ", ".join(f"{v:.3g}" for v in (0.8, 0.8, 0.8)) + ")"
    assert f"Kd {kd_before} -> (" in f["message"] and "opengl ranges" in f["message"]
    assert f["free_result"] == ["FINISHED"] and "free ranges" in f["free_message"]
