"""The batch written faster reports the same numbers as the code before that work.

What changed in how the batch writes its outputs: the heat maps' colour bars are placed by numpy
(no matplotlib figure drawn per scale), PNGs and .npz files are written at zlib level 1 (the
node runs' Blender image, read once and removed, stored), and a native run's fit fits the
scene's own specular model only. None of it may change a reported number. Three bundled scenes
(several materials; a fit the batch rejects; coloured lights), Cycles, against the node setup
and Blender's own shading, at 96 x 54, run by this checkout and by the code of BASELINE (the
tree before these changes, exported with git archive, run with its own modules), in this test:

- the two report.json files agree number for number (phong_tools.batch.diff, tolerance 0: every
  statistic, the fitted parameters and verdicts, heat-map scales; timings and provenance aside);
- every array of every .npz either batch kept (the per-pixel ΔE2000 maps, Blender's native
  renders and their second seed, the surface ids, the extracted scenes) is equal bit for bit;
- every heat map PNG shows the same pixels (the map left of its colour bar, one image pixel per
  PNG pixel), and so do the core's and Blender's PNGs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BASELINE = "85116b1"  # the tree before the heat maps, PNG / .npz writes and fits were made cheaper
SCENES = ("07_shading_spheres", "10_vertex_normals_mean_vs_angle", "16_coloured_lights")
W, H = 96, 54
PAD = 6  # the heat map's white border (phong_core.compare.write_heatmap), its bar at least 60 pixels tall
TOP = PAD + (max(H, 60) - H) // 2
ARGS = ["--engines", "cycles", "--against", "nodes,native", "--resolution", f"{W}x{H}", "--jobs", "1", "--no-progress"]

pytestmark = [pytest.mark.blender, pytest.mark.slow]


def _batch(src: Path, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), str(src / "addon")])}
    blends = [str(ROOT / "blend_scenes" / f"{name}.blend") for name in SCENES]
    p = subprocess.run([sys.executable, str(src / "scripts" / "batch.py"), *blends, "--out", str(out), *ARGS],
                       capture_output=True, text=True, timeout=900, cwd=src, env=env)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return json.loads((out / "report.json").read_text())


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    base = tmp_path_factory.mktemp("baseline")
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", BASELINE], capture_output=True)
    assert archive.returncode == 0, f"git archive {BASELINE}: {archive.stderr.decode()[-500:]}"
    src = base / "src"
    src.mkdir()
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive.stdout, check=True)
    old_out, new_out = base / "old", base / "new"
    return (_batch(src, old_out), old_out), (_batch(ROOT, new_out), new_out)


def test_reports_agree_number_for_number(both):
    from phong_tools.batch.diff import compare_reports

    (old, _), (new, _) = both
    assert [s["status"] for s in new["scenes"]] == ["ok"] * len(SCENES)
    runs = [r for s in new["scenes"] for r in s["runs"]]
    assert sum(r.get("against") == "native" for r in runs) == 3 * len(SCENES)
    assert any((r.get("fit") or {}).get("status") == "kept" for r in runs)  # fits are compared, not absent
    assert compare_reports(old, new, tol=0.0) == []


def _files(out: Path, suffix: str) -> set:
    return {p.relative_to(out) for p in (out / "scenes").rglob(f"*{suffix}")}


def test_kept_arrays_are_equal_bit_for_bit(both):
    (_, old_out), (_, new_out) = both
    names = _files(old_out, ".npz")
    assert names == _files(new_out, ".npz") and len(names) >= 9 * len(SCENES)
    for rel in sorted(names):
        with np.load(old_out / rel) as a, np.load(new_out / rel) as b:
            assert sorted(a.files) == sorted(b.files), rel
            for k in a.files:
                assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=True), (rel, k)


def test_pngs_show_the_same_pixels(both):
    from phong_core.imageio import read_image

    (_, old_out), (_, new_out) = both
    names = _files(old_out, ".png")
    assert names == _files(new_out, ".png")
    heat = [rel for rel in names if rel.name.startswith("heat")]
    assert len(heat) >= 3 * 2 * 3 * len(SCENES)  # ΔE2000, HyAB and FLIP of the default and fitted runs
    for rel in sorted(names):
        a, b = (np.rint(read_image(d / rel)[..., :3] * 255.0).astype(np.uint8) for d in (old_out, new_out))
        assert a.shape == b.shape, rel
        if rel.name.startswith("heat"):  # the map itself; its colour bar is tested in tests/core/test_heatmap.py
            a, b = a[TOP:TOP + H, PAD:PAD + W], b[TOP:TOP + H, PAD:PAD + W]
        assert np.array_equal(a, b), rel
