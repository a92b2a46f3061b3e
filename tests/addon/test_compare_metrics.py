"""Compare's per-pixel metrics by the compiled loop (comparison.metrics_backend: where the scene's
Core Backend renders with numba) report what colour-science reports (bpy module): on the default
cube and bundled scenes, a whole Compare (its renders, surfaces and comparison) run once per
metrics backend gives the same stored statistics (compare_split.same_statistics: a relative
1e-12; ΔE ITP 1e-9, absolute below one unit, the bound tests/core/test_compare_compiled.py states:
measured 5e-12 on the default cube's maximum of 7.4e-4), and the panel's rows to the character. Where numba does not load, Compare keeps colour-science (said, not skipped)."""

from __future__ import annotations

from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

from tests.support.helpers import registered_addon  # noqa: E402

pytestmark = pytest.mark.blender
LIBRARY = Path(__file__).resolve().parents[2] / "blend_scenes"


@pytest.fixture(scope="module")
def addon():
    with registered_addon() as phong_compare:
        yield phong_compare
    bpy.ops.wm.read_homefile(use_empty=True)


def _open(case):
    from phong_compare import pipeline  # noqa: PLC0415

    if case == "default cube":
        bpy.ops.wm.read_homefile(use_empty=False)
        scene = bpy.context.scene
    else:
        scene = pipeline.open_blend(LIBRARY / f"{case}.blend")
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 160, 90, 100
    scene.cycles.samples = 8
    scene.phong.backend = "AUTO"
    return scene


@pytest.mark.parametrize("case", ["default cube", "11_light_point", "18_fog_linear", "29_plain_principled"])
def test_compiled_metrics_report_what_colour_science_reports(addon, case, monkeypatch):
    from phong_compare import comparison, stats  # noqa: PLC0415
    from phong_compare.ops_common import Steps  # noqa: PLC0415
    from phong_core import jit  # noqa: PLC0415
    from phong_tools.bench.compare_split import same_statistics  # noqa: PLC0415

    scene = _open(case)
    if not jit.available():
        assert comparison.metrics_backend(scene) == "numpy", jit.status()
        pytest.skip(f"numba does not load here ({jit.status()}): Compare uses colour-science, checked above")
    assert comparison.metrics_backend(scene) == "numba"
    got = {}
    for backend in ("numpy", "numba"):
        monkeypatch.setattr(comparison, "metrics_backend", lambda _s, b=backend: b)
        result = Steps(comparison.compare_steps(scene, scene.phong.engine)).run()
        comparison.store_result(scene, result.values)
        got[backend] = {**result.values, "_rows": stats.panel_rows(scene.phong.result)}
    assert got["numpy"]["pixels_compared"] > 1000
    assert got["numpy"]["delta_e_max"] > 0.0  # a comparison with differences to agree on
    assert same_statistics(got["numpy"], got["numba"]) == []
    assert got["numpy"]["_rows"] == got["numba"]["_rows"]
