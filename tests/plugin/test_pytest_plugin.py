"""The pytest plugin as a user's project meets it (phong_tools/plugin/pytest_plugin.py, entry point
pytest11): a temporary project with its own pyproject.toml and a folder of .blend files runs
pytest in a subprocess. Collected ids, a pass, a planted failure with its message and saved
images, -k, xdist, junit, the cache on a second run, and the fixture with a marker."""

from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = ("07_shading_spheres", "11_light_point", "13_light_spot")

PYPROJECT = '''
[tool.phong_compare.limits]
"course/**" = { p99 = 0.05 }
"course/13_*.blend" = { max = 1e-9 }   # planted: no render is that close
'''

HAND_WRITTEN = '''
import pytest

def test_fixture_returns_the_run(phong_compare):
    stats = phong_compare("course/07_shading_spheres.blend", engine="cycles", shading="phong")
    assert stats["against"] == "nodes" and stats["delta_e2000"]["p99"] < 0.05
    assert stats["pixels_compared"] > 1000

@pytest.mark.phong(max=1e-9)
def test_marker_limits_fail(phong_compare):
    phong_compare("course/11_light_point.blend", engine="cycles", shading="phong")
'''


def _pytest(project: Path, *args, timeout=900):
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:randomly", *args], cwd=project,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    p = tmp_path_factory.mktemp("user_project")
    (p / "course").mkdir()
    for name in SCENES:
        shutil.copy(ROOT / "blend_scenes" / f"{name}.blend", p / "course")
    (p / "pyproject.toml").write_text(PYPROJECT)
    (p / "test_shaders.py").write_text(HAND_WRITTEN)
    return p


@pytest.mark.slow
def test_collected_ids(project):
    r = _pytest(project, "--phong-scenes", "course", "--phong-shading", "flat,phong", "--collect-only", "-q")
    ids = sorted(line.strip() for line in r.stdout.splitlines() if "::" in line)
    assert ids == sorted(f"course/{n}.blend::cycles-{m}" for n in SCENES for m in ("flat", "phong")), r.stdout


@pytest.mark.slow
def test_pass_planted_failure_images_junit_and_cache(project):
    junit = project / "junit.xml"
    r = _pytest(project, "--phong-scenes", "course", "--phong-shading", "flat,phong", f"--junitxml={junit}")
    assert r.returncode == 1, r.stdout[-3000:]
    assert "4 passed" in r.stdout and "2 failed" in r.stdout, r.stdout[-3000:]
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("course/13_light_spot.blend::cycles-phong:")]
    assert "max = " in line and "> 1e-09" in line and "px above)" in line and "images in " in line, line
    folder = Path(line.split("images in ")[1])
    assert folder.is_dir() and {"core.png", "blender.png", "heat.png"} <= {p.name for p in folder.iterdir()}
    cases = ET.parse(junit).getroot().iter("testcase")
    failed = sorted(c.get("name") for c in cases if c.find("failure") is not None)
    assert failed == ["cycles-flat", "cycles-phong"], failed
    # a second run of the unchanged scenes reuses the cached results: nothing is rendered again
    cache = project / ".pytest_cache" / "d" / "phong_compare" / "scenes"
    stamps = {p: p.stat().st_mtime_ns for p in cache.glob("*/result.json")}
    assert len(stamps) == len(SCENES)
    again = _pytest(project, "--phong-scenes", "course", "--phong-shading", "flat,phong")
    assert "4 passed" in again.stdout and "2 failed" in again.stdout
    assert {p: p.stat().st_mtime_ns for p in cache.glob("*/result.json")} == stamps


@pytest.mark.slow
def test_k_selection_and_xdist(project):
    r = _pytest(project, "--phong-scenes", "course", "--phong-shading", "flat,phong", "-k", "07 and phong",
                "-n", "2", "-p", "xdist", "--phong-cache", str(project / "other_cache"))
    assert r.returncode == 0, r.stdout[-3000:]
    assert "2 workers [1 item]" in r.stdout and "1 passed" in r.stdout, r.stdout[-2000:]  # -k kept 1 of 6


@pytest.mark.slow
def test_fixture_and_marker(project):
    r = _pytest(project, "test_shaders.py")
    assert "1 passed" in r.stdout and "1 failed" in r.stdout, r.stdout[-3000:]
    assert "test_marker_limits_fail" in r.stdout and "max = " in r.stdout and "> 1e-09" in r.stdout


def test_bad_options_are_usage_errors(project):
    r = _pytest(project, "--phong-scenes", "nowhere", timeout=120)
    assert r.returncode == 4 and "--phong-scenes nowhere: not a folder" in r.stderr, r.stderr
    r = _pytest(project, "--phong-scenes", "course", "--phong-engines", "cycles,renderman", timeout=120)
    assert r.returncode == 4 and "--phong-engines" in r.stderr, r.stderr
    r = _pytest(project, "--phong-scenes", "course", "--phong-shadows", timeout=120)  # nodes only: no shadows there
    assert r.returncode == 4 and "--phong-shadows needs --phong-against native" in r.stderr, r.stderr
