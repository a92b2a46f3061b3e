"""The pytest plugin's ``phong_ladder`` fixture in a user's project (a subprocess pytest run on a
bundled scene): the ladder it returns is the batch's, rung by rung."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

HAND_WRITTEN = '''
import json
from pathlib import Path

from phong_core import ladder as L


def test_ladder(phong_ladder):
    lad = phong_ladder("course/30_plain_sun_spot.blend", engine="cycles")
    assert [r["key"] for r in lad["rungs"]] == list(L.KEYS)
    assert abs(sum(r["share"] for r in lad["rungs"]) - 1.0) < 1e-9
    skipped = {r["key"]: r["reason"] for r in lad["rungs"] if r["status"] == "skipped"}
    assert "depth of field" in skipped["no_camera"]
    Path("ladder.json").write_text(json.dumps(lad))
'''


def test_the_ladder_fixture_returns_the_files_ladder(tmp_path):
    (tmp_path / "course").mkdir()
    shrink = ("import bpy, sys; bpy.ops.wm.open_mainfile(filepath=sys.argv[1]); r = bpy.context.scene.render; "
              "r.resolution_x, r.resolution_y, r.resolution_percentage = 64, 36, 100; "
              "bpy.ops.wm.save_as_mainfile(filepath=sys.argv[2])")  # small: the test costs seconds
    p = subprocess.run([sys.executable, "-c", shrink, str(ROOT / "blend_scenes" / "30_plain_sun_spot.blend"),
                        str(tmp_path / "course" / "30_plain_sun_spot.blend")], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    (tmp_path / "test_ladder.py").write_text(HAND_WRITTEN)
    (tmp_path / "pyproject.toml").write_text("")
    r = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:randomly", "-q", "test_ladder.py"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    import json  # noqa: PLC0415

    lad = json.loads((tmp_path / "ladder.json").read_text())
    assert lad["samples"] == 16 and lad["total"] > 0
    assert lad["rungs"][-1]["key"] == "core_flat" and lad["rungs"][-1]["noise_floor"]["deterministic"]
