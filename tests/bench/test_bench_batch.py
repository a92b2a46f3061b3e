"""The batch-throughput bench (phong_tools/bench/batch.py) in a tiny configuration: its output's
structure, the cross-configuration check that finds a differing ΔE, and its bad input. No timing
is asserted."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest

from phong_tools.bench.batch import CONFIGS, compare_numbers, split_check
from phong_tools.batch.jobs import SPLIT

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "scripts" / "bench_batch.py"


def _bench(*args, timeout=600):
    return subprocess.run([sys.executable, str(BENCH), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench_batch")
    p = _bench("--only", "small", "--small-count", 3, "--jobs", 1, "--repeat", 1, "--out", out)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return out, json.loads((out / "bench_batch.json").read_text()), p.stdout


@pytest.mark.slow
@pytest.mark.blender
def test_tiny_bench_output(tiny):
    out, doc, stdout = tiny
    assert "demo" not in doc and doc["only"] == "small" and doc["jobs"] == 1
    assert doc["machine"]["cores"] >= 1 and doc["machine"]["cpu"] and doc["blender_version"] != "unknown"
    assert len(doc["load_before"]) == 3 and len(doc["load_after"]) == 3
    small = doc["small"]
    assert small["small_count"] == 3 and small["repeat"] == 1 and len(sorted(out.glob("small_scenes/*.blend"))) == 3
    # alternated: persistent, then per-file
    assert [r["config"] for r in small["runs"]] == list(CONFIGS)
    for r in small["runs"]:
        assert r["exit_code"] == 0 and r["scenes"] == r["scenes_ok"] == 3 and r["runs"] == r["runs_ok"] == 9
        assert r["wall_seconds"] > 0 and r["cpu_seconds"] > 0 and r["peak_rss_bytes"] > 0
        assert list(r["time_split"]) == list(SPLIT) and r["split_problems"] == []
        assert r["workers"]["mode"] == r["config"]
        assert (out / "small" / f"{r['config']}-1" / "batch" / "report.json").exists()
    assert [r["workers"]["started"] for r in small["runs"]] == [1, 3]
    assert small["same_numbers"] is True and small["checks"][0]["differences"] == 0 and small["compared_runs"] == 9
    s = small["summary"]
    for key in ("time_ratio", "throughput_ratio", "cpu_ratio", "target", "target_met", "split_saved"):
        assert key in s
    assert s["time_ratio"] == pytest.approx(1.0 / s["throughput_ratio"])
    for config in CONFIGS:
        assert list(s["configs"][config]["time_split_mean"]) == list(SPLIT)
    md = (out / "results.md").read_text()
    assert "| small generated scenes | 3 (9) | 1 |" in md and "Blender start" in md and "the same numbers" in md
    assert md.strip() in stdout


@pytest.mark.slow
@pytest.mark.blender
def test_the_check_finds_one_differing_delta_e(tiny):
    out, doc, _ = tiny
    a = json.loads((out / "small" / "persistent-1" / "batch" / "report.json").read_text())
    b = json.loads((out / "small" / "per-file-1" / "batch" / "report.json").read_text())
    assert compare_numbers(a, b) == []
    changed = copy.deepcopy(b)
    run = changed["scenes"][1]["runs"][2]
    run["delta_e2000"]["mean"] += 1e-6
    diffs = compare_numbers(a, changed)
    assert len(diffs) == 1 and "small_001" in diffs[0] and "delta_e2000.mean" in diffs[0], diffs
    # within the tolerance, and timings, are not differences
    close = copy.deepcopy(b)
    close["scenes"][0]["runs"][0]["delta_e2000"]["mean"] += 1e-12
    close["scenes"][0]["runs"][0]["core_seconds"] += 5.0
    close["scenes"][0]["time_split"]["blender_start"] += 5.0
    assert compare_numbers(a, close) == []
    # a run missing from one report
    fewer = copy.deepcopy(b)
    del fewer["scenes"][0]["runs"][0]
    assert any("only in the first" in d for d in compare_numbers(a, fewer))
    assert compare_numbers({"scenes": []}, {"scenes": []}) != []  # nothing to compare is not "the same"
    broken = copy.deepcopy(b)
    del broken["scenes"][0]["time_split"]
    assert split_check(b) == [] and split_check(broken) != []


@pytest.mark.parametrize("args, message", [
    (["--scenes", "/nonexistent/scenes"], "scenes folder /nonexistent/scenes does not exist"),
    (["--only", "small", "--small-count", "0"], "--small-count 0"),
    (["--only", "small", "--repeat", "0"], "--repeat 0"),
    (["--only", "small", "--jobs", "0"], "--jobs 0"),
    (["--only", "small", "--small-count", "many"], "invalid int value"),
    (["--only", "everything"], "invalid choice"),
])
def test_bad_input_is_one_error_line(args, message, tmp_path):
    p = _bench(*args, "--out", tmp_path / "out", timeout=60)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], p.stderr
    assert not (tmp_path / "out").exists()


def test_out_that_is_a_file(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    p = _bench("--only", "small", "--out", f, timeout=60)
    assert p.returncode == 2 and p.stderr.strip().splitlines() == [f"error: --out {f} exists and is not a folder"]


def test_publish_replaces_only_its_section(tmp_path):
    """--publish writes the tables between the README's batch-bench markers, keeps the rest
    byte for byte, and refuses a README without exactly one pair (nothing written)."""
    from phong_tools.bench.batch import END, START, publish

    readme = tmp_path / "README.md"
    readme.write_text(f"# t\nbefore\n{START}\nold table\n{END}\nafter\n")
    publish("| new | table |\n", readme)
    assert readme.read_text() == f"# t\nbefore\n{START}\n| new | table |\n{END}\nafter\n"
    # one batch's block replaces that block only
    from phong_tools.bench.batch import block_marker

    publish({"small": "small 1", "demo": "demo 1"}, readme)
    publish({"demo": "demo 2"}, readme)
    assert readme.read_text() == (f"# t\nbefore\n{START}\n{block_marker('small')}\nsmall 1\n\n"
                                  f"{block_marker('demo')}\ndemo 2\n{END}\nafter\n")
    publish({"small": "small 2"}, readme)
    assert "small 2" in readme.read_text() and "demo 2" in readme.read_text() and "small 1" not in readme.read_text()
    broken = f"# t\n{START}\nno end\n"
    readme.write_text(broken)
    with pytest.raises(SystemExit, match="batch-bench"):
        publish("x", readme)
    assert readme.read_text() == broken


def test_recheck_compares_the_saved_reports_again(tmp_path):
    """--recheck makes the report checks of an earlier run again from the report.json files it
    left (its timings kept); a run without bench_batch.json is refused by name."""
    import json

    from phong_tools.bench.batch import recheck

    def report(shininess, cached):
        fit = {"shininess": shininess, "cached": cached}
        run = {"engine": "cycles", "shading": "flat", "against": "native", "status": "ok",
               "delta_e2000": {"max": 1.0}, "fitted": {"materials": {"Ground": fit}}}
        return {"scenes": [{"scene": "s", "status": "ok", "runs": [run]}]}

    runs = [{"config": "persistent", "round": 1, "runs": 1, "wall_seconds": 5.0},
            {"config": "per-file", "round": 1, "runs": 1, "wall_seconds": 9.0}]
    (tmp_path / "bench_batch.json").write_text(json.dumps({"demo": {"runs": runs, "checks": [], "same_numbers": False}}))
    for m, shininess, cached in ((runs[0], 5.1, False), (runs[1], 5.1, True)):
        d = tmp_path / "demo" / f"{m['config']}-{m['round']}" / "batch"
        d.mkdir(parents=True)
        (d / "report.json").write_text(json.dumps(report(shininess, cached)))
    doc = recheck(tmp_path)
    assert doc["demo"]["same_numbers"] and doc["demo"]["runs"][1]["wall_seconds"] == 9.0
    (tmp_path / "demo" / "per-file-1" / "batch" / "report.json").write_text(json.dumps(report(5.2, True)))
    doc = recheck(tmp_path, ["demo"])
    assert not doc["demo"]["same_numbers"] and doc["demo"]["checks"][0]["differences"] == 1
    with pytest.raises(SystemExit, match="no earlier run"):
        recheck(tmp_path / "nowhere")


@pytest.mark.slow
@pytest.mark.blender
def test_baseline_runs_the_code_of_a_revision(tmp_path):
    """--baseline REV: this checkout against REV's code (git archive), alternated; the baseline's
    batch runs the exported scripts/batch.py. Against HEAD itself the numbers are the same."""
    p = _bench("--only", "small", "--small-count", 2, "--jobs", 1, "--repeat", 1, "--baseline", "HEAD",
               "--out", tmp_path)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    doc = json.loads((tmp_path / "bench_batch.json").read_text())
    small = doc["small"]
    assert doc["baseline"] == "HEAD" and [r["config"] for r in small["runs"]] == ["this code", "baseline"]
    this, base = small["runs"]
    assert str(tmp_path / "baseline-src" / "scripts" / "batch.py") in base["command"]
    assert str(ROOT / "scripts" / "batch.py") in this["command"]
    assert (tmp_path / "baseline-src" / "phong_core" / "render.py").is_file()
    assert all(r["workers"]["mode"] == "persistent" and r["exit_code"] == 0 for r in small["runs"])
    assert small["same_numbers"] is True and small["compared_runs"] == 6
    assert small["summary"]["target"] == "this code throughput >= 2 x baseline"
    md = (tmp_path / "results.md").read_text()
    assert "| this code: wall s | baseline: wall s |" in md and "The baseline is the code of `HEAD`" in md
    bad = _bench("--only", "small", "--small-count", 1, "--baseline", "no-such-revision", "--out", tmp_path / "bad")
    assert bad.returncode == 2 and "--baseline no-such-revision" in bad.stderr
