"""merge on report.json files of any shape (issue 27, 6): a property test (hypothesis).

A shard's report.json is input from anyone. Whatever it holds, ``scripts/batch.py merge`` ends
with exit 0 or 1 and a complete report, or exit 2 and one ``error:`` line, never a traceback; a
refused merge writes no report. The documents start from the shape the batch writes and have
any of their values (header, scene, run, statistics) replaced by JSON of any kind, names of any
code points included (control characters, lone surrogates of non-UTF-8 file names). Shard
folders holding a symbolic link (``scenes/`` itself, report.json) are refused.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from phong_tools.batch import cli as batch_cli

SETTINGS = {"engines": ["cycles"], "shadings": ["phong"], "resolution": None, "scale": None, "blender": "module"}

json_leaf = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 70, 2 ** 70), st.floats(allow_nan=True),
                      st.text(max_size=12))
json_value = st.recursive(json_leaf, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                             st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                          max_leaves=8)
names = st.one_of(st.sampled_from(["a", "b", "Scene.1", "x-y_z"]), st.text(max_size=10))


def good_run(**kw):
    de = {"mean": 0.1, "p95": 0.2, "p99": 0.3, "p999": 0.4, "max": 0.5}
    run = {"engine": "cycles", "shading": "phong", "against": "nodes", "status": "ok", "error": None,
           "delta_e2000": de, "above_jnd": 0.0, "coverage_mismatch": 0.0, "visibility_mismatch": 0.0,
           "core_seconds": 0.1, "blender_seconds": 0.2, "pixels_compared": 10,
           "images": {k: f"scenes/a/cycles-phong/{k}.png" for k in ("core", "blender", "heat")}}
    run.update(kw)
    return run


@st.composite
def mutated(draw, doc: dict, keys_extra=()):
    doc = dict(doc)
    for k in draw(st.lists(st.sampled_from(sorted(doc) + list(keys_extra)), max_size=3, unique=True)):
        if draw(st.booleans()):
            doc.pop(k, None)
        else:
            doc[k] = draw(json_value)
    return doc


@st.composite
def scene_docs(draw):
    name = draw(names)
    runs = [draw(mutated(good_run(), ("noise_floor", "fitted", "delta_e_hyab", "flip")))
            for _ in range(draw(st.integers(0, 2)))]
    for r in runs:
        if isinstance(r.get("images"), dict) and draw(st.booleans()):
            r["images"] = {k: v.replace("scenes/a/", f"scenes/{name}/") if isinstance(v, str) else v
                           for k, v in r["images"].items()}
    scene = {"scene": name, "blend": draw(st.text(max_size=10)), "status": draw(st.sampled_from(["ok", "error"])),
             "error": draw(st.one_of(st.none(), st.text(max_size=20))), "runs": runs,
             "time_split": {"blender_render": 1.0}, "skipped": [], "seconds": 1.0}
    return draw(mutated(scene, ("native_engine_gap", "resumed", "triangles", "width")))


@st.composite
def reports(draw):
    rep = {"format": "phong-batch-report", "version": 1, "settings": SETTINGS, "code_version": "abc",
           "shard": "1/1", "seconds": 0.0, "machine": "m", "scenes": draw(st.lists(scene_docs(), max_size=3))}
    return draw(mutated(rep))


def _merge(*argv) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = batch_cli.run_merge([str(a) for a in argv])
    return code, err.getvalue()


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(doc=reports(), raw=st.booleans())
def test_merge_never_ends_in_a_traceback(doc, raw):
    with tempfile.TemporaryDirectory() as tmp:
        shard, out = Path(tmp) / "s1", Path(tmp) / "out"
        (shard / "scenes").mkdir(parents=True)
        text = json.dumps(doc)
        if raw:  # non-UTF-8 bytes and control characters in the file itself
            text = text.replace("abc", "a\x1b[2J\u2028c")
        (shard / "report.json").write_text(text, encoding="utf-8", errors="surrogateescape")
        for sc in doc.get("scenes") if isinstance(doc.get("scenes"), list) else []:
            name = sc.get("scene") if isinstance(sc, dict) else None
            if isinstance(name, str) and name and "/" not in name and name not in (".", "..") and "\0" not in name:
                with contextlib.suppress(OSError, UnicodeError):
                    (shard / "scenes" / name).mkdir()
        code, err = _merge(shard, "--out", out)
        lines = err.strip().splitlines()
        if code == 2:
            assert len(lines) == 1 and lines[0].startswith("error: "), err
            assert "\x1b" not in err
            assert not (out / "report.json").exists()
        else:
            assert code in (0, 1) and not lines, err
            merged = json.loads((out / "report.json").read_text())
            assert len(merged["scenes"]) == len(doc["scenes"])


def test_merge_refuses_a_linked_scenes_folder_or_report(tmp_path):
    """issue 27.4: merge followed a shard's symbolic link ``scenes`` and copied what it points to."""
    victim = tmp_path / "victim"
    (victim / "a").mkdir(parents=True)
    (victim / "a" / "secret.txt").write_text("private")
    shard = tmp_path / "s1"
    shard.mkdir()
    doc = {"format": "phong-batch-report", "version": 1, "settings": SETTINGS, "code_version": "abc",
           "scenes": [{"scene": "a", "blend": "a.blend", "status": "error", "error": "x", "runs": []}]}
    (shard / "report.json").write_text(json.dumps(doc))
    os.symlink(victim, shard / "scenes")
    code, err = _merge(shard, "--out", tmp_path / "out")
    assert code == 2 and f"{shard / 'scenes'} is a symbolic link" in err, err
    assert not (tmp_path / "out" / "scenes" / "a").exists()
    os.unlink(shard / "scenes")
    (shard / "scenes").mkdir()
    (shard / "elsewhere.json").write_text(json.dumps(doc))
    (shard / "report.json").unlink()
    os.symlink(shard / "elsewhere.json", shard / "report.json")
    code, err = _merge(shard, "--out", tmp_path / "out")
    assert code == 2 and f"{shard / 'report.json'} is a symbolic link" in err, err
