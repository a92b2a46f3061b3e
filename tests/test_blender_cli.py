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

from phong_tools import blender_scenes as bs
from tests.helpers import save_failure

ROOT = Path(__file__).resolve().parents[1]
EXTRACT = ROOT / "scripts" / "extract_scene.py"
CHILD = ROOT / "tests" / "blender_child.py"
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
    # Blender 3.4 keeps float normals: only its 2^-11 px sample offset is reproduced
    core = phong_core.render(precision.cycles_sample_shift(core_scene)).rgba
    both = (core[..., 3] > 0.999) & (blender_img[..., 3] > 0.999)
    err = float(np.abs(core[..., :3] - blender_img[..., :3])[both].max())
    mismatch = int(((core[..., 3] > 0.5) != (blender_img[..., 3] > 0.5)).sum())
    raw = float(np.abs(phong_core.render(core_scene).rgba[..., :3] - blender_img[..., :3])[both].max())
    print(f"Blender {version} per-pixel Phong: max |diff| {err:.3g} with the sample offset reproduced, {raw:.3g} as is")
    if err > 6e-5 or mismatch:
        d = save_failure("blender34_phong", core, blender_img, both)
        pytest.fail(f"Blender {version}: max |diff| {err:.3g}, coverage mismatch {mismatch}; images {d}")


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
def test_real_blender_error_is_one_line_and_nothing_written(tmp_path):
    empty = tmp_path / "nocam.blend"
    r = blender("--python-expr", f"import bpy; bpy.ops.mesh.primitive_cube_add(); "
                                 f"bpy.data.objects.remove(bpy.data.objects['Camera']); "
                                 f"bpy.ops.wm.save_as_mainfile(filepath={str(empty)!r})")
    assert r.returncode == 0 and empty.is_file(), r.stderr[-2000:]
    r = blender("--disable-autoexec", empty, "-P", EXTRACT, "--", "-o", tmp_path / "out")
    assert r.returncode == 1
    errors = [l for l in r.stderr.splitlines() if l.startswith("error:")]
    assert errors == [f"error: scene 'Scene' has no active camera: add one and make it active"]
    assert not (tmp_path / "out.json").exists() and not (tmp_path / "out.npz").exists()


def test_bpy_module_cli_errors(tmp_path):
    r = run([sys.executable, EXTRACT, tmp_path / "missing.blend", "-o", tmp_path / "x"])
    assert r.returncode == 1 and r.stderr.strip().splitlines()[-1].startswith("error: ")
    assert "no such .blend file" in r.stderr
    assert not list(tmp_path.glob("x.*"))
