"""Extraction and rendering through a real ``blender`` executable (Debian's 3.4.1 here; any on
PATH or named by $BLENDER), and scripts/extract_scene.py with the bpy module.

Skipped, with the reason, when no Blender executable is found: install Debian's Blender
(apt-get install blender python3-numpy) or set BLENDER=/path/to/blender. CI installs it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from pathlib import Path

from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

ROOT = Path(__file__).resolve().parents[2]
EXTRACT = ROOT / "scripts" / "extract_scene.py"
CHILD = ROOT / "tests" / "support" / "blender_child.py"
BLENDER = bs.blender_executable()

pytestmark = [pytest.mark.blender, pytest.mark.slow]
needs_blender = pytest.mark.skipif(BLENDER is None, reason=bs.HOW_TO_GET_BLENDER)


def run(cmd, timeout=240):
    env = dict(os.environ, PYTHONNOUSERSITE="1")
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, env=env)


def blender(*args):
    return run([BLENDER, "-b", "--factory-startup", *args])


def child(*args):
    r = blender("--disable-autoexec", "-P", CHILD, "--", *args)
    lines = [l for l in r.stdout.splitlines() if l.startswith("RESULT ")]
    return r, (json.loads(lines[-1][7:]) if lines else None)


@pytest.fixture(scope="module")
def blend34(tmp_path_factory):
    """The parity scene saved by the real Blender (so every version here can open it)."""
    if BLENDER is None:
        pytest.skip(bs.HOW_TO_GET_BLENDER)
    d = tmp_path_factory.mktemp("blend34")
    markers = d / "markers"
    markers.mkdir()
    path = d / "scene.blend"
    r, res = child("make", path, markers)
    assert r.returncode == 0 and res, r.stderr[-2000:]
    for m in markers.iterdir():  # making it may not run the stored scripts either
        m.unlink()
    return path, markers, res["blender"]


@needs_blender
def test_real_blender_extraction_matches_the_bpy_module(blend34, tmp_path):
    import phong_core

    path, markers, version = blend34
    r = blender("--disable-autoexec", path, "-P", EXTRACT, "--", "-o", tmp_path / "real")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "wrote" in r.stdout
    assert sorted(m.name for m in markers.iterdir()) == [], "a script stored in the .blend ran"
    r2 = run([sys.executable, EXTRACT, path, "-o", tmp_path / "module"])
    assert r2.returncode == 0, r2.stderr[-2000:]
    assert sorted(m.name for m in markers.iterdir()) == []
    a = phong_core.load_scene(tmp_path / "real.json")
    b = phong_core.load_scene(tmp_path / "module.json")
    assert [m.name for m in a.meshes] == [m.name for m in b.meshes]
    for ma, mb in zip(a.meshes, b.meshes):
        assert np.array_equal(ma.triangles, mb.triangles), ma.name
        assert np.allclose(ma.positions, mb.positions, atol=1e-6), ma.name
        # 3.4 and 5.3 compute smooth vertex normals the same way up to float rounding
        assert np.allclose(ma.corner_normals, mb.corner_normals, atol=1e-5), ma.name
        assert np.array_equal(ma.material_index, mb.material_index)
        assert np.array_equal(ma.polygon_index, mb.polygon_index)
    assert a.materials == b.materials and a.lights == b.lights and a.fog == b.fog
    assert np.allclose(a.camera.world_from_camera, b.camera.world_from_camera, atol=1e-6)
    assert (a.render, a.ambient, a.color_space) == (b.render, b.ambient, b.color_space)


@needs_blender
def test_scripts_would_run_with_autoexec_enabled(blend34, tmp_path):
    """Control for the test above: with auto-run allowed (-y) Blender does run them."""
    path, markers, _ = blend34
    r = blender("-y", path, "-P", EXTRACT, "--", "-o", tmp_path / "unsafe")
    assert r.returncode == 0, r.stderr[-2000:]
    ran = sorted(m.name for m in markers.iterdir())
    for m in markers.iterdir():
        m.unlink()
    assert "text_block_ran" in ran


@needs_blender
def test_real_blender_renders_per_pixel_phong_like_the_core(blend34, tmp_path):
    import phong_core

    from phong_compare import precision

    path, _, version = blend34
    out = tmp_path / "phong34.exr"
    r, res = child("render", path, "phong", out)
    assert r.returncode == 0 and res, r.stderr[-3000:]
    assert res["lights_live"] == ["Lamp"]
    blender_img = phong_core.read_image(out)
    assert blender_img.shape == (72, 96, 4)
    rr = run([sys.executable, EXTRACT, path, "-o", tmp_path / "s", "--shading", "phong"])
    assert rr.returncode == 0, rr.stderr[-2000:]
    core_scene = phong_core.load_scene(tmp_path / "s.json")
    # this Blender's conventions (3.4: float normals, the sample offset 2^-11 - 2^-22 px right)
    core = phong_core.render(precision.emulate(core_scene, "CYCLES", "phong", version=version)).rgba
    both = (core[..., 3] > 0.999) & (blender_img[..., 3] > 0.999)
    err = float(np.abs(core[..., :3] - blender_img[..., :3])[both].max())
    mismatch = int(((core[..., 3] > 0.5) != (blender_img[..., 3] > 0.5)).sum())
    raw = float(np.abs(phong_core.render(core_scene).rgba[..., :3] - blender_img[..., :3])[both].max())
    print(f"Blender {version} per-pixel Phong: max |diff| {err:.3g} with the sample offset reproduced, {raw:.3g} as is")
    if err > 6e-5 or mismatch:
        d = save_failure("blender34_phong", core, blender_img, both)
        pytest.fail(f"Blender {version}: max |diff| {err:.3g}, coverage mismatch {mismatch}; images {d}")


@pytest.fixture(scope="module")
def parity_cases(tmp_path_factory):
    """tests/blender/test_blender_parity.py's per-pixel Phong cases rendered by the real Blender (one
    process): the extracted core scene and Cycles' image of each."""
    if BLENDER is None:
        pytest.skip(bs.HOW_TO_GET_BLENDER)
    d = tmp_path_factory.mktemp("parity_real")
    r, res = child("parity", d)
    assert r.returncode == 0 and res, r.stderr[-3000:]
    return d, res


@needs_blender
@pytest.mark.parametrize("light,fog", [(k, f) for k in bs.LIGHT_TYPES for f in (False, True)])
def test_real_blender_parity_cases(parity_cases, light, fog):
    """The parity cases in the real Blender hold test_blender_parity's thresholds, as is and with
    this version's rounding reproduced (precision.emulate with its version)."""
    import phong_core
    from phong_core.compare import compare

    from phong_compare import precision
    from tests.blender.test_blender_parity import CYCLES_AS_IS, CYCLES_EXPLAINED, CYCLES_EXPLAINED_REL

    d, res = parity_cases
    name = f"{light}_{'fog' if fog else 'nofog'}"
    scene = phong_core.load_scene(d / f"{name}.json")
    blender_img = phong_core.read_image(d / f"{name}.exr")
    explained_scene = precision.emulate(scene, "CYCLES", "phong", version=res["blender"])
    core, explained = phong_core.render(scene).rgba, phong_core.render(explained_scene).rgba
    got = {}
    for key, img in (("as is", core), ("explained", explained)):
        c = compare(img, blender_img, scene.color_space)
        got[key] = {"max_abs": c.max_abs_linear, "de_max": c.delta_e2000["max"], "de_p99": c.delta_e2000["p99"],
                    "coverage_mismatch": c.coverage_mismatch_pixels}
    both = (explained[..., 3] > 0.999) & (blender_img[..., 3] > 0.999)
    bound = precision.hit_point_bound(explained_scene, lambda s: phong_core.render(s).rgba)
    beyond = np.maximum(np.abs(explained[..., :3] - blender_img[..., :3]) - bound, 0.0)
    rel = float((beyond / np.maximum(np.abs(explained[..., :3]), 1e-6))[both].max())
    print(f"\nBlender {res['blender']} {name}: {got}, relative beyond the hit-point bound {rel:.3g}")
    problems = [f"{key} {k} {got[key][k]:.3g} > {v}" for key, limits in (("as is", CYCLES_AS_IS), ("explained", CYCLES_EXPLAINED))
                for k, v in limits.items() if got[key][k] > v]
    if rel > CYCLES_EXPLAINED_REL:
        problems.append(f"explained relative difference {rel:.3g} > {CYCLES_EXPLAINED_REL}")
    if problems:
        out = save_failure(f"real_blender_parity_{name}", explained, blender_img, both)
        pytest.fail(f"Blender {res['blender']} {name}: {'; '.join(problems)}; images {out}")


@needs_blender
@pytest.mark.parametrize("name", ["07_shading_spheres", "08_shading_suzanne"])
def test_real_blender_34_renders_the_evaluated_mesh(name, tmp_path):
    """Bundled scenes in the real Blender, per-pixel Phong. Blender 3.4's ``to_mesh()`` copy, which
    extraction reads, recomputes what the evaluated mesh had cached, and Cycles renders the
    evaluated mesh: 07's low-poly sphere comes from Geometry Nodes' UV Sphere, which sets exact
    sphere normals (the copy's angle-weighted ones are up to 0.037 away), and two non-planar quads
    of 08's Suzanne (its chin) are split along the other diagonal in the copy. The extraction now
    reads both from the evaluated mesh (extract._renderer_mesh_3x). Before: 07 max ΔE2000 4.26,
    4.3% of the pixels above 1, all on the low-poly sphere; 08 max 11.6 on 40 pixels; the bpy
    module (5.3) 0.034 and 0.17."""
    import phong_core
    from phong_core.compare import compare

    from phong_compare import precision
    from tests.blender.test_blender_parity import CYCLES_AS_IS

    blend = ROOT / "blend_scenes" / f"{name}.blend"
    out = tmp_path / "b.exr"
    r, res = child("render", blend, "phong", out)
    assert r.returncode == 0 and res, r.stderr[-3000:]
    e = blender("--disable-autoexec", blend, "-P", EXTRACT, "--", "-o", tmp_path / "s", "--shading", "phong")
    assert e.returncode == 0, e.stderr[-2000:]
    scene = phong_core.load_scene(tmp_path / "s.json")
    blender_img = phong_core.read_image(out)
    as_is = compare(phong_core.render(scene).rgba, blender_img, scene.color_space).delta_e2000
    explained = phong_core.render(precision.emulate(scene, "CYCLES", "phong", version=res["blender"])).rgba
    ex = compare(explained, blender_img, scene.color_space).delta_e2000
    note = ""
    if name == "07_shading_spheres":
        low = next(m for m in scene.meshes if m.name == "LowPoly")
        centre = np.asarray(low.positions, float).mean(axis=0)  # a closed UV sphere's vertices: its centre
        exact = np.asarray(low.positions, float)[np.asarray(low.triangles)] - centre
        exact /= np.linalg.norm(exact, axis=-1, keepdims=True)
        normal_error = float(np.abs(np.asarray(low.corner_normals) - exact).max())
        note = f"corner normals vs the exact sphere's {normal_error:.2g}; "
        assert normal_error < 1e-5, "the extracted normals are not the ones Cycles shades with"
    print(f"\nBlender {res['blender']} {name} phong: {note}as is max ΔE {as_is['max']:.3g} p99 {as_is['p99']:.3g}; "
          f"explained max {ex['max']:.3g} p99 {ex['p99']:.3g}")
    assert as_is["max"] < CYCLES_AS_IS["de_max"] and as_is["p99"] < CYCLES_AS_IS["de_p99"], as_is
    assert ex["max"] < 0.01, ex  # the bundled scenes' explained Cycles bound (docs/blender-parity.md)


@needs_blender
def test_real_blender_34_refuses_gouraud_clearly(blend34, tmp_path):
    path, _, version = blend34
    r, res = child("render", path, "gouraud", tmp_path / "g.exr")
    if tuple(int(x) for x in version.split(".")[:2]) >= (4, 2):
        assert r.returncode == 0, r.stderr[-2000:]
        return
    assert r.returncode == 1
    assert "needs Blender 4.2" in r.stderr and "per-pixel Phong works here" in r.stderr


@needs_blender
def test_real_blender_34_batch_keeps_per_pixel_phong_and_refuses_flat(blend34, tmp_path):
    """The batch's one render per engine (pipeline.mode_setup) on a Blender before 4.2 holds
    per-pixel Phong alone; flat fails with its one-line reason, as with a render per mode."""
    path, _, version = blend34
    env = {k: v for k, v in os.environ.items() if k != "OCIO"}  # bpy 5.3's colour config is not 3.4's
    r = subprocess.run([BLENDER, "-b", "--factory-startup", "-P", str(ROOT / "scripts" / "batch.py"), "--", str(path),
                        "--out", str(tmp_path / "out"), "--engines", "cycles", "--shading", "flat,phong",
                        "--no-progress"], capture_output=True, text=True, timeout=600, env=env, cwd=ROOT)
    assert (tmp_path / "out" / "report.json").is_file(), (r.stdout + r.stderr)[-3000:]
    runs = {x["shading"]: x for x in json.loads((tmp_path / "out" / "report.json").read_text())["scenes"][0]["runs"]}
    if tuple(int(x) for x in version.split(".")[:2]) >= (4, 2):
        assert r.returncode == 0 and all(x["status"] == "ok" for x in runs.values()), r.stderr[-2000:]
        return
    assert r.returncode == 1, (r.stdout + r.stderr)[-3000:]
    assert runs["phong"]["status"] == "ok" and runs["phong"]["delta_e2000"]["max"] < 1.0, runs["phong"]
    assert runs["flat"]["status"] == "error" and "needs Blender 4.2" in runs["flat"]["error"], runs["flat"]
    assert (tmp_path / "out" / "scenes" / "scene" / "cycles-phong" / "blender.exr").is_file()


@needs_blender
def test_real_blender_error_is_one_line_and_nothing_written(tmp_path):
    empty = tmp_path / "nocam.blend"
    r = blender("--python-expr", f"import bpy; bpy.ops.mesh.primitive_cube_add(); "
                                 f"bpy.data.objects.remove(bpy.data.objects['Camera']); "
                                 f"bpy.ops.wm.save_as_mainfile(filepath={str(empty)!r})")
    assert r.returncode == 0 and empty.is_file(), r.stderr[-2000:]
    r = blender("--disable-autoexec", empty, "-P", EXTRACT, "--", "-o", tmp_path / "out")
    assert r.returncode == 1
    errors = [l for l in r.stderr.splitlines() if l.startswith("error:")]
    assert errors == ["error: scene 'Scene' has no active camera: add one and make it active, "
                      "or pass --frame-camera to frame the visible objects"]
    assert not (tmp_path / "out.json").exists() and not (tmp_path / "out.npz").exists()


def test_bpy_module_cli_errors(tmp_path):
    r = run([sys.executable, EXTRACT, tmp_path / "missing.blend", "-o", tmp_path / "x"])
    assert r.returncode == 1 and r.stderr.strip().splitlines()[-1].startswith("error: ")
    assert "no such .blend file" in r.stderr
    assert not list(tmp_path.glob("x.*"))


def test_a_file_from_a_newer_blender_says_so(tmp_path):
    """Blender 3.4 reads no file saved by 5.x: the error says which Blender saved it."""
    import bpy  # noqa: F401 - the bpy module (5.3) saves the file

    if BLENDER is None:
        pytest.fail("no `blender` on PATH: apt-get install blender python3-numpy (make test does, as root)")
    blend = tmp_path / "new.blend"
    p = subprocess.run([sys.executable, "-c", "import bpy; bpy.ops.wm.read_factory_settings(use_empty=True); "
                        f"bpy.ops.wm.save_as_mainfile(filepath={str(blend)!r}, compress=False)"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and blend.exists(), p.stderr[-1000:]
    r = run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "1", "-P", EXTRACT, "--", blend, "-o",
             tmp_path / "s"])
    errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert r.returncode == 1 and len(errors) == 1, r.stderr[-2000:]
    assert "saved by Blender 5." in errors[0] and "newer than this Blender 3.4" in errors[0], errors[0]
