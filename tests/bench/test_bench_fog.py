"""Fog culling's benchmark (phong_tools.bench.fog) on a tiny setting: it runs, its table and figures
say what they measured, and the culled image stays within the bound of the unculled one."""

from __future__ import annotations

import json

from phong_tools.bench.fog import fog_many_objects, main
from phong_tools.scenes import fog as layout


def test_the_twin_has_the_library_scenes_layout():
    sc = fog_many_objects(64, 36, 8, 4)
    names = [m.name for m in sc.meshes]
    assert len(names) == len(layout.CULL_NEAR) + len(layout.CULL_FAR) == 32
    assert sc.fog.mode == layout.CULL_FOG["mode"] and sc.fog.density == layout.CULL_FOG["density"]


def test_bench_runs_on_a_tiny_setting(tmp_path, capsys):
    out = tmp_path / "fog.json"
    assert main(["--resolution", "64x36", "--repeats", "1", "--processes", "0", "--threads", "1",
                 "--segments", "8", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| 64x36 | in process, median of 1 |" in table and "16 of 32" in table
    row = json.loads(out.read_text())["rows"][0]["in_process"]
    assert row["culled_meshes"] == 16 and row["speedup"] > 0
    assert row["max_abs_linear"] <= row["bound"] + 2.0 ** -22 and row["max_de2000"] <= 0.5
