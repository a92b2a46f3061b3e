"""The pytest plugin takes the batch's file policy (issue 22): ``--phong-allow-dir`` (any path
prefix) and ``--phong-no-file-guard``, as ``--allow-dir`` / ``--no-file-guard`` of the batch. A
file reading an existing file outside its folder fails with the refusal naming the datablock; a
missing file it names is not refused."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.security.test_guard_paths import make_blend


def _pytest(project: Path, *args):
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:randomly", "--phong-scenes", "course",
                           "--phong-shading", "phong", "-p", "no:cacheprovider",
                           "--phong-cache", str(project / "cache"), *args],
                          cwd=project, capture_output=True, text=True, timeout=900)


@pytest.mark.slow
def test_plugin_file_guard_options(tmp_path):
    (tmp_path / "private").mkdir()
    photo = tmp_path / "private" / "photo.png"
    photo.write_bytes(b"not really a PNG")
    (tmp_path / "course").mkdir()
    make_blend(tmp_path / "course" / "plane.blend",
               images=[{"name": "Outside", "path": str(photo)}, {"name": "Wood", "path": "/nonexistent/wood.png"}])
    r = _pytest(tmp_path)
    assert r.returncode == 1 and "1 failed" in r.stdout, r.stdout[-3000:]
    assert f"image 'Outside' reads {photo}, outside the allowed folders" in r.stdout, r.stdout[-3000:]
    r = _pytest(tmp_path, "--phong-allow-dir", str(tmp_path / "private"), "--phong-allow-dir", "/nonexistent/x")
    assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-3000:]
    r = _pytest(tmp_path, "--phong-no-file-guard", "--phong-cache", str(tmp_path / "cache2"))
    assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-3000:]
