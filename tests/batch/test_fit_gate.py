"""The native run's fit gate (phong_tools.batch.native.compare_runs) without Blender.

"Blender's image" is the core's own render of a scene with known materials, so the best fit is
known: a fit that gives those materials back renders the scene exactly and must be kept; a fit
that moves them away must be rejected, the default mapping staying, with the note naming both
scene means; when one material's fit helps and the other's does not, only the first is used.
The scene means are recomputed here from the saved per-pixel heat maps (not the report's
numbers), and the verdict must follow them.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from phong_core import Renderer
from phong_core.builders import camera_look_at, uv_sphere
from phong_core.scene import Light, Material, Render, Scene, Shading
from phong_core.scenefile import save_scene
from phong_tools.batch import native
from phong_tools.batch.report import FitTally, summary

TRUE = (Material(name="Red", ambient=(0.6, 0.1, 0.1), diffuse=(0.6, 0.1, 0.1), specular=(0.5, 0.5, 0.5), shininess=40.0),
        Material(name="Blue", ambient=(0.1, 0.2, 0.7), diffuse=(0.1, 0.2, 0.7), specular=(0.2, 0.2, 0.2), shininess=10.0))
DEFAULT = (replace(TRUE[0], diffuse=(0.8, 0.2, 0.2), ambient=(0.8, 0.2, 0.2), specular=(0.2, 0.2, 0.2), shininess=10.0),
           replace(TRUE[1], diffuse=(0.2, 0.3, 0.9), ambient=(0.2, 0.3, 0.9), specular=(0.1, 0.1, 0.1), shininess=5.0))


def scene(materials):
    cam = camera_look_at((0.0, -6.0, 1.0), (0.0, 0.0, 0.0), lens=50.0, clip_start=0.1, clip_end=50.0)
    meshes = (uv_sphere(1.0, 32, 16, center=(-1.1, 0.0, 0.0), material=0),
              uv_sphere(1.0, 32, 16, center=(1.1, 0.0, 0.0), material=1))
    return Scene(camera=cam, render=Render(96, 54), meshes=meshes, materials=tuple(materials),
                 lights=(Light(type="directional", direction=(-0.3, 0.8, -0.5)),), ambient=(0.0, 0.0, 0.0),
                 shading=Shading(mode="phong"))


def entry(m: Material, **kw) -> dict:
    return {"ambient": list(m.ambient), "diffuse": list(m.diffuse), "specular": list(m.specular),
            "emission": list(m.emission), "shininess": m.shininess, "specular_model": "phong", "ranges": "opengl",
            "degenerate": None, **kw}


def run(tmp_path, fits):
    save_scene(scene(DEFAULT), tmp_path / "native" / "scene")
    blender = Renderer(scene(TRUE)).render(shading="phong").rgba
    run_dir = tmp_path / "cycles-native"
    run_dir.mkdir()
    np.savez_compressed(run_dir / "blender.npz", rgba=blender)
    np.savez_compressed(run_dir / "blender-seed1.npz", rgba=blender)
    (run_dir / "fits.json").write_text(json.dumps(fits))
    worker = {"native": {"config": "isolated", "engines": {"cycles": {"ok": True, "blender_seconds": 0.1}}}}
    runs, _gap = native.compare_runs(tmp_path, worker, "gate", ["phong"])
    assert len(runs) == 1 and runs[0]["status"] == "ok"
    r = runs[0]
    heat = np.load(run_dir / "phong" / "heat.npz")["delta_e2000"]
    heat_fitted = np.load(run_dir / "phong" / "heat_fitted.npz")["delta_e2000"]
    return r, float(np.nanmean(heat)), float(np.nanmean(heat_fitted))


def test_a_fit_that_renders_the_scene_closer_is_kept(tmp_path):
    r, default_mean, fitted_mean = run(tmp_path, {"Red": entry(TRUE[0]), "Blue": entry(TRUE[1])})
    assert fitted_mean < 1e-3 < default_mean
    assert r["fit"]["status"] == "kept" and r["fit"]["materials"] == ["Blue", "Red"]
    assert r["fit"]["fitted_mean"] == pytest.approx(fitted_mean, abs=1e-5)
    assert r["fit"]["default_mean"] == pytest.approx(default_mean, rel=1e-5)
    assert r["fit"]["note"].startswith("fit kept: scene ΔE2000 mean ")
    assert all(m["used"] for m in r["fitted"]["materials"].values())


def test_a_fit_that_renders_it_worse_is_rejected(tmp_path):
    worse = [replace(d, diffuse=(0.05, 0.05, 0.05), specular=(1.0, 1.0, 1.0), shininess=2.0) for d in DEFAULT]
    r, default_mean, fitted_mean = run(tmp_path, {m.name: entry(m) for m in worse})
    assert fitted_mean > default_mean
    v = r["fit"]
    assert v["status"] == "rejected" and v["materials"] == []
    assert v["note"] == f"fit rejected: scene ΔE2000 mean {v['fitted_mean']:.4g} vs {v['default_mean']:.4g} (default mapping)"
    assert not any(m["used"] for m in r["fitted"]["materials"].values())
    tally = FitTally()
    tally.add({"scene": "gate", "runs": [r]})
    assert "rejected in 1" in tally.text()[0] and v["note"] in tally.text()[1]


def test_only_the_materials_whose_fit_helps_are_used(tmp_path):
    bad_blue = replace(DEFAULT[1], diffuse=(0.9, 0.9, 0.0), ambient=(0.9, 0.9, 0.0))
    r, default_mean, fitted_mean = run(tmp_path, {"Red": entry(TRUE[0]), "Blue": entry(bad_blue)})
    assert r["fit"]["status"] == "kept" and r["fit"]["materials"] == ["Red"]
    assert fitted_mean < default_mean
    assert r["fitted"]["materials"]["Red"]["used"] and not r["fitted"]["materials"]["Blue"]["used"]
    # the fitted image is the scene with Red fitted and Blue as the default mapping
    half = Renderer(scene((TRUE[0], DEFAULT[1]))).render(shading="phong").rgba
    from phong_core import compare

    sc = scene(DEFAULT)
    want = compare.compare(half, Renderer(scene(TRUE)).render(shading="phong").rgba, sc.color_space,
                           background=sc.background).summary()["delta_e2000"]["mean"]
    assert r["fit"]["fitted_mean"] == pytest.approx(want, rel=1e-6)
    assert (tmp_path / "cycles-native" / "phong" / "core_fitted.png").exists()


def test_degenerate_fits_never_enter(tmp_path):
    fits = {"Red": entry(TRUE[0], degenerate="Kd (0, 0, 0) drops the diffuse term"),
            "Blue": entry(TRUE[1], degenerate="Kd (0, 0, 0) drops the diffuse term")}
    save_scene(scene(DEFAULT), tmp_path / "native" / "scene")
    run_dir = tmp_path / "cycles-native"
    run_dir.mkdir()
    blender = Renderer(scene(TRUE)).render(shading="phong").rgba
    for name in ("blender.npz", "blender-seed1.npz"):
        np.savez_compressed(run_dir / name, rgba=blender)
    (run_dir / "fits.json").write_text(json.dumps(fits))
    worker = {"native": {"config": "isolated", "engines": {"cycles": {"ok": True}}}}
    (r,), _ = native.compare_runs(tmp_path, worker, "gate", ["phong"])
    assert r["fitted"] is None and r["fit"]["status"] == "error"
    assert "degenerate" in r["fit_error"] and "degenerate" in r["fit"]["note"]


def test_the_summary_counts_the_verdicts():
    scenes = [{"scene": "a", "status": "ok", "runs": [
        {"engine": "cycles", "shading": "phong", "against": "native", "delta_e2000": {"mean": 1, "p99": 1, "max": 1},
         "above_jnd": 0.0, "coverage_mismatch": 0.0, "fit": native.fit_verdict(1.0, 2.0, ["M"])},
        {"engine": "eevee", "shading": "phong", "against": "native", "delta_e2000": {"mean": 1, "p99": 1, "max": 1},
         "above_jnd": 0.0, "coverage_mismatch": 0.0, "fit": native.fit_verdict(1.0, 0.5, ["M"])}]}]
    text = summary({"scenes": scenes, "time_split": {}, "seconds": 1.0}, __import__("pathlib").Path("out"))
    assert "kept in 1 of 2, rejected in 1" in text
    assert "a cycles/phong: fit rejected: scene ΔE2000 mean 2 vs 1 (default mapping)" in text
    # a not comparable run's fit says nothing (public files black on both sides listed "fit
    # rejected: scene ΔE2000 mean 0 vs 0"): left out of the counts and the lines, and counted apart
    black = {"engine": "cycles", "shading": "flat", "against": "native", "delta_e2000": {"mean": 0, "p99": 0, "max": 0},
             "above_jnd": 0.0, "coverage_mismatch": 0.0, "fit": native.fit_verdict(0.0, 0.0, ["M"]),
             "not_comparable": "every surface is black in both images"}
    scenes.append({"scene": "b", "status": "ok", "runs": [black]})
    text = summary({"scenes": scenes, "time_split": {}, "seconds": 1.0}, __import__("pathlib").Path("out"))
    assert "kept in 1 of 2, rejected in 1" in text and "1 not comparable runs left out" in text
    assert "b cycles/flat" not in text


def test_the_batch_takes_the_fit_ranges_with_native_runs_only(tmp_path, capsys):
    from phong_tools.batch.cli import parse_args, settings_of

    args = parse_args(["--out", str(tmp_path / "o"), "--against", "native", "--fit", "free"])
    assert args.fit == "free" and settings_of(args)["fit"] == "free"
    assert settings_of(parse_args(["--out", str(tmp_path / "o"), "--against", "native"]))["fit"] == "opengl"
    assert "fit" not in settings_of(parse_args(["--out", str(tmp_path / "o")]))  # parity keys as they were
    for bad in (["--fit", "free"], ["--against", "native", "--fit", "loose"]):
        with pytest.raises(SystemExit):
            parse_args(["--out", str(tmp_path / "o"), *bad])
        assert "--fit" in capsys.readouterr().err
