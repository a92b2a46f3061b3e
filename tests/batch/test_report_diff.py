"""phong_tools.batch.diff: what two reports of the same comparison may differ in (timings,
provenance such as a fit read from the cache) and what they may not (any statistic or fitted
value beyond the tolerance)."""

from __future__ import annotations

import copy

from phong_tools.batch.diff import compare_reports


def _report():
    fit = {"diffuse": [0.5, 0.5, 0.5], "shininess": 5.109927611, "cached": False,
           "error": {"fitted": {"max": 3.6489, "mean": 0.24}}}
    run = {"engine": "cycles", "shading": "flat", "against": "native", "status": "ok", "seconds": 1.0,
           "delta_e2000": {"mean": 0.2401, "max": 3.1}, "fitted": {"materials": {"Ground": fit}}}
    return {"format": "phong-batch-report", "version": 1, "generated": "2026-12-17 23:16",
            "scenes": [{"scene": "23_hard_grazing_light", "status": "ok", "seconds": 9.0, "runs": [run]}]}


def test_provenance_and_timings_are_not_results():
    a, b = _report(), _report()
    run = b["scenes"][0]["runs"][0]
    run["fitted"]["materials"]["Ground"]["cached"] = True  # read from the cache in that batch
    run["seconds"] = 2.5
    b["generated"] = "2026-12-18 00:00"
    assert compare_reports(a, b) == []


def test_a_fitted_value_or_statistic_that_moved_is_a_difference():
    a = _report()
    b = copy.deepcopy(a)
    b["scenes"][0]["runs"][0]["fitted"]["materials"]["Ground"]["shininess"] += 1e-6
    b["scenes"][0]["runs"][0]["delta_e2000"]["max"] += 1e-4
    got = compare_reports(a, b)
    assert len(got) == 2 and any("Ground.shininess" in d for d in got) and any("delta_e2000.max" in d for d in got)
