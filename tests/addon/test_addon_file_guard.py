"""The add-on's preference for the file guard (issue 22, the file policy): the same policy as the
batch's and extract_scene.py's ``--allow-dir`` / ``--no-file-guard``, on the file open in Blender.

Off by default (no check: the add-on works on your own file). On, Compare refuses before
rendering a file that reads an existing file outside its folder, naming every datablock; with
the folder among Allowed Folders (any path prefixes, ';'-separated) it proceeds, and a file the
.blend names that does not exist is a warning, not a refusal.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from tests.security.test_guard_paths import make_blend

ROOT = Path(__file__).resolve().parents[2]
CHILD = ROOT / "tests" / "support" / "addon_guard_child.py"


def test_the_preference_refuses_reads_outside_and_notes_missing_files(tmp_path):
    (tmp_path / "private").mkdir()
    (tmp_path / "private" / "photo.png").write_bytes(b"not really a PNG")
    (tmp_path / "scenes").mkdir()
    blend = make_blend(tmp_path / "scenes" / "a.blend",
                       images=[{"name": "Outside", "path": str(tmp_path / "private" / "photo.png")},
                               {"name": "Wood", "path": "/nonexistent/Downloads/wood.png"}])
    p = subprocess.run([sys.executable, str(CHILD), str(ROOT / "addon"), str(blend),
                        f"/nonexistent/elsewhere; {tmp_path / 'private'}"], capture_output=True, text=True, timeout=300)
    lines = [line for line in p.stdout.splitlines() if line.startswith("RESULT ")]
    assert p.returncode == 0 and lines, p.stdout[-2000:] + p.stderr[-2000:]
    out = json.loads(lines[0][len("RESULT "):])
    assert out["off"] == []  # off by default: nothing checked
    error = out.get("compare_error", "")
    assert f"1 read refused: image 'Outside' reads {tmp_path / 'private' / 'photo.png'}, outside" in error, out
    assert "Allowed Folders" in error and "Wood" not in error
    assert out["notes"] == ["image 'Wood': reads /nonexistent/Downloads/wood.png, which does not exist here: "
                            "nothing is read (Blender draws it as a missing file)"]
