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

from tests.support.addon_support import load_pure

stats = load_pure("stats")
ops_common = load_pure("ops_common")
core = load_pure("core")
schema = load_pure("schema")
notes = load_pure("notes")
help_text = load_pure("help")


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
    assert rows["Covered in one"] == "1 px (5 %)"
    assert rows["Covered in both"] == "19 of 20 px"  # no surfaces given: every pixel covered in both
    assert rows["Engine"] == "Cycles, gouraud"
    assert "Skipped" not in rows
    assert stats.panel_rows({**v, "valid": False}) == []


def test_same_surface_statistics_are_the_ones_shown_and_the_rest_is_counted_apart():
    """As the batch report: ΔE over pixels showing the same surface, other-surface pixels and
    the all-pixels figures apart; without surfaces, the all-pixels figures with the reason."""
    from phong_core import compare

    a = np.ones((4, 5, 4), dtype=np.float32)
    a[..., :3] = 0.5
    b = a.copy()
    b[0, 0, :3] = (0.9, 0.1, 0.1)  # another surface in Blender: a large ΔE
    b[1, 1, 1] = 0.502  # a shading difference on the same surface
    same = np.ones((4, 5), dtype=bool)
    same[0, 0] = False
    c = compare.compare(a, b, same_surface=same)
    v = stats.values_from_comparison(c.summary(), engine="CYCLES", shading_mode="phong", size=(5, 4), timings={},
                                     heat_scale=1.0)
    de = c.heat
    assert v["same_surface"] and v["surface_note"] == ""
    assert v["delta_e_max"] == pytest.approx(float(de[1, 1])) and v["delta_e_max"] < 1.0
    assert v["delta_e_max_all"] == pytest.approx(float(de[0, 0])) and v["delta_e_max_all"] > 10.0
    assert v["visibility_mismatch_pixels"] == 1 and v["pixels_compared"] == 19
    assert v["above_jnd_all"] == pytest.approx(1 / 20) and v["above_jnd"] == 0.0
    rows = dict(stats.panel_rows(v))
    assert rows["Same surface"] == "19 of 20 px" and rows["Other surface"] == "1 px (5 %)"
    assert rows["ΔE2000 max"] == stats._num(float(de[1, 1]))
    assert "same surface" in stats.panel_notice(v)

    plain = compare.compare(a, b)
    w = stats.values_from_comparison(plain.summary(), engine="CYCLES", shading_mode="phong", size=(5, 4), timings={},
                                     heat_scale=1.0, surface_note="surface ids need Blender 4.2+ (this is 3.4.1)")
    assert not w["same_surface"] and w["delta_e_max"] == pytest.approx(float(de[0, 0]))
    assert w["delta_e_max_all"] == w["delta_e_max"] and w["visibility_mismatch_pixels"] == 0
    rows = dict(stats.panel_rows(w))
    assert "Covered in both" in rows and "Other surface" not in rows
    assert stats.panel_notice(w) == "ΔE over all pixels covered in both: surface ids need Blender 4.2+ (this is 3.4.1)"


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
    texts = ctx.workspace.texts
    assert texts[-1] is None and "Test: working 20 %" in texts and "Test: working 60 %" in texts
    assert ops_common.Progress.current is None


def test_progress_run_reraises_in_the_caller_and_ends():
    ctx = FakeContext()

    def work(report):
        raise ZeroDivisionError("boom")

    with pytest.raises(ZeroDivisionError, match="boom"):
        with ops_common.Progress(ctx, "Test") as p:
            p.run(work, (0.0, 1.0), "x")
    assert ctx.window_manager.calls[-1] == ("end",)


def _job(log):
    """A job as the Compare's: a checkpoint, worker-thread work, another checkpoint, a result."""
    try:
        log.append("start")
        yield ops_common.Checkpoint(0.0, "first")
        got = yield ops_common.Work(_count_to(log), (0.1, 0.9), "work")
        log.append(("got", got))
        yield ops_common.Checkpoint(0.9, "last")
        return got * 2
    finally:
        log.append("finally")


def _count_to(log, n=5, pause=0.05):
    def work(report):
        for i in range(n):
            report(i / n)
            time.sleep(pause)
            log.append(i)
        report(1.0)
        return 21
    return work


def test_steps_run_a_job_in_stages_with_work_off_the_main_thread():
    log, ctx = [], FakeContext()
    with ops_common.Progress(ctx, "Job", hint="Esc cancels") as p:
        assert ops_common.Progress.current is p
        assert ops_common.Steps(_job(log), p).run() == 42
    assert log == ["start", 0, 1, 2, 3, 4, ("got", 21), "finally"]
    lines = [t for t in ctx.workspace.texts if t]
    assert lines[1] == "Job: first 0 % (Esc cancels)" and "Job: last 90 % (Esc cancels)" in lines
    assert any(line.startswith("Job: work ") and not line.startswith("Job: work 10 %") for line in lines[2:-1])


def test_steps_tick_one_stage_at_a_time_and_cancel_stops_the_work_and_runs_finally():
    log, ctx = [], FakeContext()
    p = ops_common.Progress(ctx, "Job").begin()
    steps = ops_common.Steps(_job(log), p)
    assert steps.tick() and log == ["start"] and p.text == "first"  # one checkpoint per tick
    assert steps.tick() and p.text == "work"  # the work started in its thread
    while not log[1:]:
        time.sleep(0.01)
    steps.cancel()
    assert steps.done and isinstance(steps.error, ops_common.Cancelled) and log[-1] == "finally"
    assert not steps.tick()
    time.sleep(0.2)  # the thread's next report raised Cancelled: it stopped counting
    assert [x for x in log if isinstance(x, int)] in ([0], [0, 1])
    p.end()
    assert ops_common.Progress.current is None


def test_steps_hand_a_work_error_back_into_the_job():
    def job():
        try:
            yield ops_common.Work(lambda report: 1 / 0, (0.0, 1.0), "boom")
        except ZeroDivisionError:
            return "handled"

    with ops_common.Progress(FakeContext(), "Job") as p:
        assert ops_common.Steps(job(), p).run() == "handled"
        with pytest.raises(TypeError, match="Checkpoint or a Work"):
            ops_common.Steps((x for x in [42]), p).run()


# ----------------------------------------------------------------------------- notes
def _facts(**kw):
    base = dict(instancers={"Props Instance": "Props"},
                mesh_materials={"Sphere": ["Red"], "Plane": ["Grey"], "Cube (instance 5 from Props Instance)": ["Grey"],
                                "Cone (instance 6 from Props Instance)": ["Red"]},
                mapped_materials={"Grey"}, mapped_lights={"Sun"})
    base.update(kw)
    return notes.SceneFacts(**base)


def test_notes_classify_every_object_exact_approximated_skipped_or_nothing():
    skipped = [("Props Instance", "not a mesh (EMPTY)"), ("Marker", "not a mesh (EMPTY)"),
               ("Hidden", "disabled in renders (hide_render)"),
               ("Panel Light", "area light (square) approximated by a grid of 2 x 2 point lights (one-sided, cosine falloff)"),
               ("Portal", "a light portal (an area light that emits nothing in Cycles)"),
               ("material 'Grey'", "input 'Base Color' of Principled BSDF is linked (texture?): its unlinked value is used"),
               ("world 'World'", "background colour or strength is linked (texture?): its unlinked value is used"),
               ("Far", "outside the camera view")]
    grid = [f"Panel Light (area grid {k} of 4)" for k in range(1, 5)]
    got = {n.name: n for n in notes.classify(skipped, _facts(), lights=["Lamp", "Sun"] + grid, lights_fixed=grid)}
    assert got["Sphere"].status == notes.EXACT and "Phong values" in got["Sphere"].text
    assert got["Plane"].status == notes.APPROXIMATED and "unlinked value" in got["Plane"].text
    # a collection instance renders: not 'skipped' (issue 14.5); its textured instance makes it approximated
    assert got["Props Instance"].status == notes.APPROXIMATED and "Grey" in got["Props Instance"].text
    assert got["Hidden"].status == notes.SKIPPED and "hide_render" in got["Hidden"].text
    # an area light renders as a grid of point lights: approximated, one note for the light, not one per point
    assert got["Panel Light"].status == notes.APPROXIMATED and "grid of 2 x 2" in got["Panel Light"].text
    assert not any("area grid" in name for name in got)
    assert got["Portal"].status == notes.SKIPPED and "portal" in got["Portal"].text
    assert got["Marker"].status == notes.IGNORED and got["Far"].status == notes.IGNORED
    assert got["World 'World'"].status == notes.APPROXIMATED
    assert got["Lamp"].status == notes.EXACT and "OpenGL" in got["Lamp"].text
    assert got["Sun"].status == notes.EXACT and "power and colour" in got["Sun"].text
    order = [n.status for n in notes.classify(skipped, _facts(), lights=["Lamp", "Sun"])]
    assert order == sorted(order, key=notes.STATUSES.index), "worst first"
    assert notes.summary(got.values()) == "3 exact, 4 approximated, 2 skipped"  # Hidden and Portal skipped


def test_notes_instances_and_build_problems():
    facts = _facts(mesh_materials={"Cube (instance 5 from Props Instance)": ["Red"],
                                   "Cube (instance 6 from Props Instance)": ["Red"], "Text": ["Red"]})
    got = {n.name: n for n in notes.classify([("Props Instance", "not a mesh (EMPTY)")], facts,
                                             lights=["Lamp (instance 9 from Rig)"],
                                             build_notes=["Text: a FONT object gets no geometry nodes; only meshes "
                                                          "are lit per corner/face"],
                                             lights_fixed=["Lamp (instance 9 from Rig)"])}
    assert got["Props Instance"].status == notes.EXACT and "2 object(s) rendered (Cube)" in got["Props Instance"].text
    assert got["Text"].status == notes.SKIPPED and "geometry nodes" in got["Text"].text
    assert got["Rig"].status == notes.APPROXIMATED and "instanced light" in got["Rig"].text


# ----------------------------------------------------------------------------- help text
def test_help_and_ui_strings_point_at_no_file():
    """An installed add-on has no docs/ folder: the UI's texts (help, labels, tooltips and
    property descriptions) never send the user to one."""
    import ast
    import re

    from tests.support.addon_support import ADDON

    texts = [p for _title, paragraphs in help_text.SECTIONS for p in paragraphs]
    for name in ("panels.py", "ops_compare.py", "ops_materials.py", "ops_render.py", "ops_fit.py", "properties.py"):
        tree = ast.parse((ADDON / name).read_text(encoding="utf-8"))
        module_doc = ast.get_docstring(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value != module_doc:
                texts.append(node.value)
    for kind in schema.RECORDS:
        texts += [fs.doc for _name, fs in schema.fields(kind) if fs.doc]
    offending = [t for t in texts if re.search(r"docs/|\.md\b|README", t)]
    assert offending == []


def test_help_wraps_to_the_panel_width():
    text = help_text.SECTIONS[0][1][0]
    lines = help_text.wrap(text, 200.0, measure=lambda t: 6.0 * len(t))
    assert " ".join(lines) == " ".join(text.split()) and all(6.0 * len(line) <= 200.0 for line in lines)
    assert len(help_text.wrap(text, 200.0)) > 3 and help_text.wrap("", 100.0) == [""]
    assert "CIEDE2000" in help_text.tooltip("What it does")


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
