"""The command line: a good render, and each bad input's message, exit code and no output."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from phong_core import builders, save_scene
from phong_core.imageio import read_image

ROOT = Path(__file__).resolve().parents[2]


def run(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "phong_core", *map(str, args)], capture_output=True, text=True,
                       env=env, cwd=cwd or ROOT, timeout=120)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(scope="module")
def scene_path(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    return save_scene(builders.benchmark_scene(16, 8, 40, 30), d / "s")


def test_render_png_and_exr(scene_path, tmp_path):
    for ext in ("png", "exr"):
        out = tmp_path / f"x.{ext}"
        code, stdout, stderr = run("render", scene_path, "-o", out, "--shading", "gouraud", "--spp", "4")
        assert code == 0, stderr
        assert out.exists() and "wrote" in stdout
        img = read_image(out)
        assert img.shape[:2] == (30, 40)
        assert img[..., :3].max() > 0.1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.exr", "x.png"]


def test_resolution_override(scene_path, tmp_path):
    out = tmp_path / "r.exr"
    assert run("render", scene_path, "-o", out, "--resolution", "20x10")[0] == 0
    assert read_image(out).shape == (10, 20, 4)


def test_help_explains_every_option():
    code, out, _ = run("render", "--help")
    assert code == 0
    for opt in ("--shading", "--specular", "--viewer", "--interpolation", "--flat", "--spp", "--precision",
                "--resolution", "--model", "--plan", "--explain", "-o"):
        assert opt in out


@pytest.mark.parametrize("case,code,fragment", [
    ("missing", 2, "does not exist"),
    ("badjson", 2, "not valid JSON"),
    ("invalid", 2, "lights[0].spot_cutoff: 120 is outside [0, 90] and is not 180"),
    ("nodir", 3, "does not exist"),
    ("badext", 3, "extension must be .exr or .png"),
    ("spp", 2, "perfect square"),
    ("resolution", 2, "not WIDTHxHEIGHT"),
])
def test_bad_input(case, code, fragment, scene_path, tmp_path):
    scene = scene_path
    out = tmp_path / "out.png"
    extra = []
    if case == "missing":
        scene = tmp_path / "nope.json"
    elif case == "badjson":
        scene = tmp_path / "bad.json"
        scene.write_text("{not json")
    elif case == "invalid":
        doc = json.loads(scene_path.read_text())
        doc["lights"][0] = {"type": "spot", "position": [0, 0, 0], "direction": [0, 0, -1], "spot_cutoff": 120}
        doc["arrays"] = str(Path(doc["arrays"]).name)
        scene = scene_path.parent / "invalid.json"
        scene.write_text(json.dumps(doc))
    elif case == "nodir":
        out = tmp_path / "no" / "such" / "out.png"
    elif case == "badext":
        out = tmp_path / "out.jpg"
    elif case == "spp":
        extra = ["--spp", "5"]
    elif case == "resolution":
        extra = ["--resolution", "big"]
    rc, stdout, stderr = run("render", scene, "-o", out, *extra)
    assert rc == code, (rc, stderr)
    assert fragment in stderr
    lines = [l for l in stderr.strip().splitlines() if l.startswith("error:") or "error:" in l]
    assert len(lines) == 1, stderr
    assert not out.exists()
    assert not any(p.suffix in (".png", ".exr") or p.name.startswith(".out") for p in tmp_path.rglob("*"))


def test_unwritable_output_directory(scene_path, tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        if os.access(d, os.W_OK):  # root ignores permissions: use a path under a file instead
            target = tmp_path / "afile"
            target.write_text("x")
            out = target / "out.png"
        else:
            out = d / "out.png"
        rc, _, stderr = run("render", scene_path, "-o", out)
        assert rc == 3 and "error:" in stderr
        assert not out.exists()
    finally:
        d.chmod(0o700)


def test_validate_command(scene_path):
    rc, out, _ = run("validate", scene_path)
    assert rc == 0 and "triangles" in out


def test_python_api_returns_float_array(scene_path):
    import phong_core as pc

    result = pc.render(pc.load_scene(scene_path), shading="flat")
    assert result.rgba.dtype == np.float32 and result.rgba.shape == (30, 40, 4)
    assert set(np.unique(result.alpha)) <= {0.0, 1.0}


def test_scene_named_as_extraction_names_it(scene_path, tmp_path):
    """``extract_scene.py IN.blend -o S`` writes S.json and S.npz: S and S.json both name it."""
    stem = scene_path.with_suffix("")  # .../s, which does not exist itself
    assert not stem.exists()
    for name in (stem, scene_path):
        out = tmp_path / f"{Path(name).name}.exr"
        code, _, stderr = run("render", name, "-o", out, "-q")
        assert code == 0, stderr
        assert read_image(out).shape == (30, 40, 4)
        code, stdout, stderr = run("validate", name)
        assert code == 0 and "triangles" in stdout, stderr
    code, _, stderr = run("render", tmp_path / "nothing", "-o", tmp_path / "n.exr")
    assert code == 2 and "does not exist (nor" in stderr and "nothing.json" in stderr


def test_help_lists_the_resource_limits_with_their_defaults():
    """docs/robustness.md: every bound has an option that raises it, its default in the help."""
    from phong_core.limits import DEFAULTS, OPTIONS

    for command in ("render", "validate"):
        code, out, _ = run(command, "--help")
        assert code == 0
        for name, option in OPTIONS.items():
            if name == "memory":
                assert (option in out) == (command == "render")
                continue
            assert option in out and f"{getattr(DEFAULTS, name):,}" in out.replace("\n", " ").replace("  ", " ")
