"""The Phong fit against Blender's own renders (probes.py, bpy 5.3, Cycles).

Materials whose best Phong parameters are known: a Diffuse BSDF is the course's diffuse term
exactly (Kd = its colour, Ks = 0), and a material whose node tree is the project's own Phong
node setup (pipeline.build_nodes on the probe scene, from known Phong values) renders the
course's equation itself, so the fit must give those values back (within 2 %). The probe
leaves the file as it was, the cache is used and survives corruption, and the add-on's
operator (in a child Blender with the built extension) fits, writes and declares itself
undoable.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs

bpy = bs.bpy
from phong_compare import pipeline, probes  # noqa: E402

pytestmark = pytest.mark.blender


def _diffuse(name, colour):
    mat = bs.material(name)
    tree = mat.node_tree
    tree.nodes.clear()
    d = tree.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (*colour, 1.0)
    d.inputs["Roughness"].default_value = 0.0  # Lambert
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(d.outputs[0], out.inputs["Surface"])
    return mat


def _principled(name, colour, roughness, level=0.5, metallic=0.0):
    mat = bs.material(name, base_colour=colour)
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Specular IOR Level"].default_value = level
    bsdf.inputs["Metallic"].default_value = metallic
    return mat


def _snapshot():
    """Every datablock of the file by collection, plus each material's and scene's state."""
    out = {}
    for attr in dir(bpy.data):
        coll = getattr(bpy.data, attr, None)
        if isinstance(coll, bpy.types.bpy_prop_collection) and attr not in ("window_managers", "workspaces", "screens"):
            out[attr] = sorted((b.name_full, b.users) for b in coll if hasattr(b, "name_full"))
    out["material_trees"] = {m.name: probes.material_signature(m) for m in bpy.data.materials}
    out["scenes"] = {s.name: (s.render.engine, s.render.resolution_x, s.render.resolution_y, s.camera.name if s.camera else None,
                              s.view_settings.view_transform, [o.name for o in s.objects])
                     for s in bpy.data.scenes}
    out["window_scene"] = bpy.context.scene.name
    return out


def test_diffuse_bsdf_fits_its_colour_and_no_specular():
    bs.reset()
    colour = (0.8, 0.5, 0.2)
    mat = _diffuse("Lambert", colour)
    got = probes.fit_materials([mat], "CYCLES", ("phong", "blinn"), cache_dir=False)["Lambert"]
    for model, entry in got.items():
        np.testing.assert_allclose(entry["diffuse"], colour, rtol=1e-3, err_msg=model)
        assert max(entry["specular"]) < 1e-3, (model, entry["specular"])
        assert max(entry["emission"]) < 1e-5
        # the default mapping is exact here, and the probe's pixel geometry is Cycles' own (its
        # sample offset and packed normals reproduced): far below a JND everywhere, as the fit
        assert entry["error"]["default"]["max"] < 0.01 and entry["error"]["fitted"]["max"] < 0.01, entry["error"]
        assert entry["cached"] is False


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_phong_node_setup_rendered_natively_recovers_its_values(model):
    """The project's Phong node setup as the 'native' material: an Emission shader evaluating
    the course's equation, with the probe's own sun (followed by drivers) and V = Incoming."""
    bs.reset()
    known = {"ambient": (0.0, 0.0, 0.0), "diffuse": (0.6, 0.3, 0.15), "specular": (0.5, 0.45, 0.4),
             "emission": (0.0, 0.0, 0.0), "shininess": 35.0}
    mat = bs.material("Known", phong=known)
    with probes.ProbeScene([mat]) as probe:
        bs.set_scene_phong(probe.scene, use_world_ambient=False, ambient=(0.0, 0.0, 0.0), shading={"specular": model})
        report = pipeline.build_nodes(probe.scene)
        assert report.materials == ["Known [Phong]"] and report.lights_live == [f"{probes.NAME} sun"]
        samples = probe.probe(probes.FIT_LIGHTS, "CYCLES")[0]
        pipeline.restore(probe.scene)
    fitted = probes.fit.fit_phong(samples, model)
    np.testing.assert_allclose(fitted.diffuse, known["diffuse"], rtol=0.02)
    np.testing.assert_allclose(fitted.specular, known["specular"], rtol=0.02)
    assert fitted.shininess == pytest.approx(known["shininess"], rel=0.02)
    np.testing.assert_allclose(fitted.emission, 0.0, atol=1e-4)


def test_probes_leave_the_file_as_it_was(tmp_path, monkeypatch):
    scene = bs.reset()
    bs.camera(scene)
    red = _principled("Red", (0.8, 0.2, 0.1), 0.4)
    bs.uv_sphere("Sphere", 24, 12, mat=red)
    bs.light(scene, "point", energy=500.0)
    scene.render.engine = "BLENDER_EEVEE"
    before = _snapshot()
    probes.fit_materials([red, None], "CYCLES", cache_dir=tmp_path)
    assert _snapshot() == before
    # a probe that fails half-way (its render raises) cleans up as well
    def boom(*args, **kwargs):
        raise RuntimeError("render failed")
    monkeypatch.setattr(probes.renders, "render_native", boom)
    with pytest.raises(RuntimeError, match="render failed"):
        probes.fit_materials([red], "CYCLES", cache_dir=False)
    assert _snapshot() == before


def test_scene_materials_fit_and_cache(tmp_path):
    scene = bs.reset()
    bs.camera(scene)
    mats = [_principled("Rough", (0.2, 0.5, 0.8), 0.7), _principled("Metal", (0.9, 0.6, 0.2), 0.5, metallic=1.0)]
    bs.uv_sphere("A", 24, 12, location=(-1.2, 0.0, 0.0), mat=mats[0])
    bs.uv_sphere("B", 24, 12, location=(1.2, 0.0, 0.0), mat=mats[1])
    bs.uv_sphere("C", 24, 12, location=(0.0, 0.0, 1.5))  # no material
    bs.light(scene, "directional", energy=2.0)
    core_scene, _ = pipeline.extract(scene, mapping_only=True)
    got = probes.fit_scene_materials(scene, core_scene, "CYCLES", "blinn", cache_dir=tmp_path)
    assert set(got) == {"Rough", "Metal", "(no material)"}
    for name, entry in got.items():
        assert entry["specular_model"] == "blinn" and not entry["cached"]
        assert set(entry) >= {"ambient", "diffuse", "specular", "emission", "shininess", "error"}
        # the fit is the least-squares optimum on its probe: never worse than the mapping in the mean
        assert entry["error"]["fitted"]["mean"] <= entry["error"]["default"]["mean"] + 1e-9, (name, entry["error"])
    assert got["Rough"]["error"]["fitted"]["p95"] < 1.0
    again = probes.fit_scene_materials(scene, core_scene, "CYCLES", "blinn", cache_dir=tmp_path)
    assert all(e["cached"] for e in again.values())
    assert {k: {f: v for f, v in e.items() if f != "cached"} for k, e in again.items()} == \
        {k: {f: v for f, v in e.items() if f != "cached"} for k, e in got.items()}
    # the other model came from the same probe
    phong = probes.fit_scene_materials(scene, core_scene, "CYCLES", "phong", cache_dir=tmp_path)
    assert all(e["cached"] for e in phong.values())
    # a changed input is a new key; a corrupt cache file is an empty cache
    def keys():
        mats_now = [bpy.data.materials.get(m.name) for m in core_scene.materials]
        _, _, members = probes.probe_plan(mats_now)
        return {probes.cache_key(m, "CYCLES", "blinn", probe_set=list(members)) for m in mats_now}
    stored = set(json.loads((tmp_path / probes.CACHE_FILE).read_text())["fits"])
    assert keys() <= stored
    mats[0].node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.6
    assert not keys() & stored  # every material's key names the probe's set, so all are new
    (tmp_path / probes.CACHE_FILE).write_text("{not json")
    fresh = probes.fit_scene_materials(scene, core_scene, "CYCLES", "blinn", cache_dir=tmp_path)
    assert not any(e["cached"] for e in fresh.values())
    assert json.loads((tmp_path / probes.CACHE_FILE).read_text())["fits"]


def test_fit_operator_in_the_extension(tmp_path):
    """The built extension in a child bpy: Fit Phong to Blender writes the fitted values into
    the material's Phong properties, declares UNDO, and reports both ΔE."""
    from tests.support.addon_support import bpy_child, build

    out = tmp_path / "dist"
    r = build(out)
    assert r.returncode == 0, r.stderr
    zip_path = next(out.glob("phong_compare-*[0-9].zip"))
    res = bpy_child(zip_path, "extension", "install,fit", tmp_path)
    assert res["errors"] == [], "\n".join(res["errors"]) + res["_log"]
    fit = res["fit"]
    assert fit["result"] == ["FINISHED"], fit
    assert "UNDO" in fit["bl_options"] and "REGISTER" in fit["bl_options"]
    assert fit["before"]["use_phong"] is False and fit["after"]["use_phong"] is True
    assert fit["after"]["shininess"] > 0 and fit["after"]["diffuse"] != fit["before"]["diffuse"]
    assert fit["seconds"] < 10.0
    assert fit["cached_result"] == ["FINISHED"] and fit["cached_seconds"] < 0.5
    assert fit["probe_left"] == []
    assert fit["no_material"][0] == "ERROR" or fit["no_material"] == ["CANCELLED"]


def test_fit_report_names_both_errors():
    from phong_compare import ops_fit

    mat = bs.material("Shown")
    entry = {"ambient": [0.5, 0.4, 0.3], "diffuse": [0.5, 0.4, 0.3], "specular": [0.2, 0.2, 0.2], "shininess": 12.3,
             "emission": [0.0, 0.0, 0.1], "specular_model": "phong", "ranges": "opengl",
             "error": {"default": {"mean": 1.2, "p95": 2.5, "max": 4.0}, "fitted": {"mean": 0.4, "p95": 0.9, "max": 2.0}}}
    text = ops_fit.describe_fit(mat, entry, "CYCLES")
    assert "p95 2.5 -> 0.9" in text and "mean 1.2 -> 0.4" in text and "opengl ranges (phong)" in text
    assert "Kd (0.5, 0.4, 0.3)" in text and "n 12.3" in text and "Ke (0, 0, 0.1)" in text
    # with the values before: each changed value as before -> after, an unchanged one once
    before = {"ambient": (0.5, 0.4, 0.3), "diffuse": (0.8, 0.8, 0.8), "specular": (0.2, 0.2, 0.2), "shininess": 7.5,
              "emission": (0.0, 0.0, 0.0)}
    text = ops_fit.describe_fit(mat, entry, "CYCLES", before)
    assert "Kd (0.8, 0.8, 0.8) -> (0.5, 0.4, 0.3)" in text and "n 7.5 -> 12.3" in text
    assert "Ka (0.5, 0.4, 0.3)," in text and "Ks (0.2, 0.2, 0.2)," in text and "Ke (0, 0, 0) -> (0, 0, 0.1)" in text


def test_fits_do_not_depend_on_what_was_fitted_before(tmp_path):
    """A material's samples depend slightly on its place in the probe image (EEVEE: per-pixel
    differences up to 0.02, zero mean; Cycles: a few ulps): the same set of
    materials must give the same fits, number for number, whether the cache was empty, held
    one of them fitted alone before, or was filled with the materials given in another order
    (as scenes finishing in another order of a batch fill it)."""
    bs.reset()
    x = _principled("X", (0.8, 0.2, 0.1), 0.35)
    y = _principled("Y", (0.1, 0.5, 0.8), 0.6)

    def plain(fits):
        return {name: {m: {k: v for k, v in e.items() if k != "cached"} for m, e in entry.items()}
                for name, entry in fits.items()}

    fresh = probes.fit_materials([x, y], "CYCLES", ("phong",), cache_dir=tmp_path / "a")
    probes.fit_materials([x], "CYCLES", ("phong",), cache_dir=tmp_path / "b")  # X alone first
    after_x = probes.fit_materials([y, x], "CYCLES", ("phong",), cache_dir=tmp_path / "b")
    assert not any(e["cached"] for entry in after_x.values() for e in entry.values())
    assert plain(after_x) == plain(fresh)
    again = probes.fit_materials([y, x], "CYCLES", ("phong",), cache_dir=tmp_path / "b")
    assert all(e["cached"] for entry in again.values() for e in entry.values())
    assert plain(again) == plain(fresh)
    # the fit of X alone is another probe (X's own place): a measurable difference, which is why
    # the probe's set is part of the key
    alone = probes.fit_materials([x], "CYCLES", ("phong",), cache_dir=False)
    assert alone["X"]["phong"]["shininess"] != fresh["X"]["phong"]["shininess"]
    # two materials that render alike (other names, the same node inputs) are one sphere of the
    # probe and get one fit, whether fitted now or read from the cache
    twin = _principled("X twin", (0.8, 0.2, 0.1), 0.35)
    three = probes.fit_materials([x, y, twin], "CYCLES", ("phong",), cache_dir=tmp_path / "c")
    assert plain(three)["X twin"] == plain(three)["X"] == plain(fresh)["X"]
    cached = probes.fit_materials([twin, y, x], "CYCLES", ("phong",), cache_dir=tmp_path / "c")
    assert all(e["cached"] for entry in cached.values() for e in entry.values())
    assert plain(cached) == plain(three)
