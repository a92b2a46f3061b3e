"""The add-on's bpy-free logic: statistics, progress, the schema, the core import.

Loaded without the package __init__ (which needs bpy), see addon_support.load_pure.
Expected values come from matplotlib's own colour map, the sRGB formula, numpy percentiles and
phong_core.compare's output fields, never from the functions under test.
"""

from __future__ import annotations

import sys
import threading
import time
from unittest import mock

import numpy as np
import pytest

from tests.addon_support import load_pure

stats = load_pure("stats")
ops_common = load_pure("ops_common")
core = load_pure("core")
schema = load_pure("schema")


# ----------------------------------------------------------------------------- statistics
def _comparison():
    from phong_core import compare

    a = np.ones((4, 5, 4), dtype=np.float32)
    a[..., :3] = np.linspace(0.1, 0.9, 20).reshape(4, 5, 1)
    b = a.copy()
    b[..., 1] *= 0.9
    b[3, 4, 3] = 0.0
    return compare.compare(a, b)


def test_values_cover_every_result_field_and_copy_the_comparison():
    c = _comparison()
    s = c.summary()
    v = stats.values_from_comparison(s, engine="CYCLES", shading_mode="phong", size=(5, 4),
                                     timings={"core": 0.5, "blender": 1.5}, heat_scale=2.0,
                                     skipped=[("Text", "not a mesh")])
    assert set(v) == {name for name, _, _ in stats.RESULT_FIELDS}
    assert v["delta_e_max"] == s["delta_e2000"]["max"] and v["delta_e_p99"] == s["delta_e2000"]["p99"]
    assert v["coverage_mismatch_pixels"] == 1 and v["pixels_compared"] == 19
    assert v["above_jnd"] == pytest.approx(float((c.heat[np.isfinite(c.heat)] > 1.0).mean()))
    assert v["seconds_extract"] == 0.0 and v["seconds_blender"] == 1.5
    assert v["skipped"] == "1 skipped: Text (not a mesh)"
    for name, kind, _ in stats.RESULT_FIELDS:
        assert isinstance(v[name], {"bool": bool, "int": int, "float": float, "string": str}[kind]), name


def test_panel_rows_state_the_numbers():
    c = _comparison()
    v = stats.values_from_comparison(c.summary(), engine="CYCLES", shading_mode="gouraud", size=(5, 4),
                                     timings={}, heat_scale=1.0)
    rows = dict(stats.panel_rows(v))
    assert rows["Coverage mismatch"] == "1 px (5 %)"
    assert rows["Pixels compared"] == "19 of 20 (5x4)"
    assert rows["Engine, shading"] == "Cycles, gouraud"
    assert "Skipped" not in rows
    assert stats.panel_rows({**v, "valid": False}) == []


def test_number_format_keeps_small_values_readable():
    assert stats._num(0.000123) == "1.23e-04"
    assert stats._num(0.4567) == "0.457"
    assert stats._num(0.0) == "0"


def test_skipped_text_truncates_and_unknown_timing_is_an_error():
    items = [(f"Ob{i}", "hidden") for i in range(5)]
    assert stats.skipped_text(items, limit=2) == "5 skipped: Ob0 (hidden), Ob1 (hidden), +3 more"
    with pytest.raises(ValueError, match="unknown timing"):
        stats.values_from_comparison(_comparison().summary(), engine="E", shading_mode="phong", size=(1, 1),
                                     timings={"render": 1.0}, heat_scale=1.0)


# ----------------------------------------------------------------------------- schema
def test_every_enum_has_one_label_per_item():
    for kind in schema.RECORDS:
        for name, fs in schema.fields(kind):
            if fs.kind == "choice":
                assert len(schema.enum_labels(fs)) == len(fs.choices), (kind, name)
                assert schema.default(fs) in fs.choices, (kind, name)
    assert schema.label("two_sided") == "Two Sided"


def test_the_addon_fields_are_the_core_records_fields():
    """Same names, kinds and defaults as the core's records (the add-on has no schema of its own)."""
    import dataclasses

    import phong_core.scene as records

    for kind, record in (("material", records.Material), ("light", records.Light), ("scene", records.Scene),
                         ("shading", records.Shading), ("fog", records.Fog)):
        own = {name for name, _ in schema.ADDON_FIELDS.get(kind, ())}
        core_fields = {f.name: f for f in dataclasses.fields(record)}
        for name, fs in schema.fields(kind):
            if name in own:
                continue
            assert name in core_fields, f"{kind}.{name} is not a field of {record.__name__}"
            assert schema.default(fs) == core_fields[name].default, (kind, name)


class _Group(dict):
    """An ID property group as Blender returns it: a mapping (enums stored as ints)."""


def test_read_fills_defaults_and_reads_nested_and_legacy_groups():
    assert schema.read(None, "material")["diffuse"] == (1.0, 1.0, 1.0)  # the course's default Kd
    nested = _Group(shading=_Group(mode=1), fog=_Group(start=3.0, mode=2))  # gouraud; exp
    got = schema.read(nested, "scene")
    assert got["shading"]["mode"] == "gouraud" and got["fog"]["mode"] == "exp" and got["fog"]["start"] == 3.0
    assert got["fog"]["end"] == 1.0 and got["use_world_ambient"] is True
    legacy = _Group(shading_mode=0, fog_mode=1, fog_start=2.5, fog_end=9.0, flat_convention=1)  # add-on 0.1
    got = schema.read(legacy, "scene")
    assert got["shading"]["mode"] == "flat" and got["shading"]["flat"] == "provoking"
    assert got["fog"] == {**schema.defaults("fog"), "mode": "linear", "start": 2.5, "end": 9.0}
    with pytest.raises(ValueError, match="not one of"):
        schema.read(_Group(shading=_Group(mode=7)), "scene")


# ----------------------------------------------------------------------------- progress
class FakeWindowManager:
    def __init__(self):
        self.calls = []

    def progress_begin(self, lo, hi):
        self.calls.append(("begin", lo, hi))

    def progress_update(self, v):
        self.calls.append(("update", v))

    def progress_end(self):
        self.calls.append(("end",))


class FakeWorkspace:
    def __init__(self):
        self.texts = []

    def status_text_set(self, text):
        self.texts.append(text)


class FakeContext:
    def __init__(self):
        self.window_manager = FakeWindowManager()
        self.workspace = FakeWorkspace()


def test_progress_run_reports_from_a_worker_thread_into_its_span():
    ctx = FakeContext()
    seen_threads = []

    def work(report):
        seen_threads.append(threading.current_thread())
        for f in (0.25, 0.5, 1.0):
            report(f)
            time.sleep(0.08)
        return 42

    with ops_common.Progress(ctx, "Test") as p:
        assert p.run(work, (0.2, 0.6), "working") == 42
    calls = ctx.window_manager.calls
    assert calls[0] == ("begin", 0, 1000) and calls[-1] == ("end",)
    values = [c[1] for c in calls if c[0] == "update"]
    assert values == sorted(values), "progress went backwards"
    assert values[0] == 200 and values[-1] == 600 and any(200 < v < 600 for v in values)
    assert seen_threads[0] is not threading.main_thread()
    assert ctx.workspace.texts[-1] is None and "Test: working" in ctx.workspace.texts


def test_progress_run_reraises_in_the_caller_and_ends():
    ctx = FakeContext()

    def work(report):
        raise ZeroDivisionError("boom")

    with pytest.raises(ZeroDivisionError, match="boom"):
        with ops_common.Progress(ctx, "Test") as p:
            p.run(work, (0.0, 1.0), "x")
    assert ctx.window_manager.calls[-1] == ("end",)


class FakeOperator:
    bl_label = "Fake"

    def __init__(self):
        self.reports = []

    def report(self, kind, text):
        self.reports.append((sorted(kind), text))


def test_execute_safely_reports_user_errors_and_bugs_differently(capsys):
    op = FakeOperator()
    assert ops_common.execute_safely(op, lambda: "done") == {"FINISHED"}
    assert ops_common.execute_safely(op, lambda: (_ for _ in ()).throw(ops_common.UserError("no camera"))) == {"CANCELLED"}
    assert ops_common.execute_safely(op, lambda: 1 / 0) == {"CANCELLED"}
    assert op.reports[0] == (["INFO"], "done")
    assert op.reports[1] == (["ERROR"], "no camera")
    assert op.reports[2][0] == ["ERROR"] and op.reports[2][1].startswith("Fake failed: ZeroDivisionError")
    assert "Traceback" in capsys.readouterr().err


# ----------------------------------------------------------------------------- core import
def test_checkout_layout_uses_the_repository_core():
    import phong_core

    assert core.layout() == "checkout"
    assert core.pc is phong_core
    assert core.module("compare") is sys.modules["phong_core.compare"]


def test_scrub_removes_only_colour_science_mocks(monkeypatch):
    monkeypatch.setitem(sys.modules, "mpl_toolkits.phong_test_mock", mock.MagicMock())
    monkeypatch.setitem(sys.modules, "phong_test_unrelated_mock", mock.MagicMock())
    removed = core.scrub_colour_mocks()
    assert "mpl_toolkits.phong_test_mock" in removed and "mpl_toolkits.phong_test_mock" not in sys.modules
    assert "phong_test_unrelated_mock" in sys.modules
    assert all(not isinstance(m, mock.NonCallableMock) for n, m in sys.modules.items()
               if n.split(".")[0] in core.MOCKED_BY_COLOUR)
