"""The batch tool's inputs from strangers (issue 16): a shard's report.json and folders read by
``merge``, a linked ``--out/scenes`` under the stale-temp cleanup, bad options, a full disk.

No Blender here: shard folders are written by the tests as a batch would leave them, and
``merge`` runs as a real process where its exit code and message are the point."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from phong_tools.batch import cli as batch_cli
from phong_tools.batch import report as batch_report
from phong_tools.batch.jobs import safe_name

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"
SETTINGS = {"engines": ["cycles"], "shadings": ["phong"], "resolution": None, "scale": None, "blender": "module"}


def scene_doc(name: str, images=None) -> dict:
    run = {"engine": "cycles", "shading": "phong", "against": "nodes", "status": "error", "error": "x"}
    if images is not None:
        run["images"] = images
    return {"scene": name, "blend": f"{name}.blend", "status": "error", "error": "x", "runs": [run]}


def shard(d: Path, scenes: list[dict], code="abc", settings=SETTINGS, drop=()) -> Path:
    """A shard folder as the batch leaves it: report.json and scenes/NAME/ with one file."""
    (d / "scenes").mkdir(parents=True)
    rep = {"format": "phong-batch-report", "version": 1, "settings": settings, "code_version": code,
           "shard": "1/1", "seconds": 0.0, "scenes": scenes}
    for k in drop:
        rep.pop(k)
    (d / "report.json").write_text(json.dumps(rep))
    for s in scenes:
        if isinstance(s.get("scene"), str) and safe_name(s["scene"]) == s["scene"]:
            (d / "scenes" / s["scene"]).mkdir()
            (d / "scenes" / s["scene"] / "result.json").write_text("{}")
    return d


def merge(*args):
    p = subprocess.run([sys.executable, str(BATCH), "merge", *map(str, args)], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    return p.returncode, [line for line in p.stderr.splitlines() if line.strip()]


def one_error(lines, expected):
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert expected in lines[0], f"\n{lines[0]}\nshould contain\n{expected}"


@pytest.fixture()
def victim(tmp_path):
    v = tmp_path / "victim"
    v.mkdir()
    (v / "precious.txt").write_text("keep me")
    (v / ".a.999999999.tmpx").mkdir()  # looks like a stale temporary folder of the batch
    return v


def assert_intact(victim: Path):
    assert (victim / "precious.txt").read_text() == "keep me"
    assert (victim / ".a.999999999.tmpx").is_dir()


# ----------------------------------------------------------------------------- 2. merge trusts names
def test_merge_refuses_a_name_that_escapes_out(tmp_path, victim):
    """Issue 16.2: a scene named '../../victim' in a shard's report made merge delete and
    replace a folder outside --out. Names are checked as the batch makes them."""
    src = shard(tmp_path / "s1", [scene_doc("a")])
    doc = json.loads((src / "report.json").read_text())
    doc["scenes"].append(scene_doc("../../victim"))
    (src / "report.json").write_text(json.dumps(doc))
    (tmp_path / "s1" / "victim").mkdir()  # what src/scenes/../../victim would copy from
    code, lines = merge(src, "--out", tmp_path / "x" / "out")
    assert code == 2
    one_error(lines, f"{src / 'report.json'}: scenes[1].scene '../../victim' is not a name the batch gives")
    assert_intact(victim)
    assert not (tmp_path / "x" / "out" / "report.json").exists()


@pytest.mark.parametrize("name", ["..", ".hidden", "a/b", "x" * 81, "", 7])
def test_merge_refuses_other_names(tmp_path, name):
    src = shard(tmp_path / "s1", [scene_doc("a"), {**scene_doc("b"), "scene": name}])
    code, lines = merge(src, "--out", tmp_path / "out")
    assert code == 2
    expected = "scenes[1].scene should be a str" if not isinstance(name, str) else \
        f"scenes[1].scene {name!r} is not a name the batch gives"
    one_error(lines, expected)


@pytest.mark.parametrize("path", ["../../../etc/passwd", "scenes/b/x.png", "scenes/a/../../x.png",
                                  "/etc/passwd.png", "scenes/a/.x.png", "javascript:alert(1)"])
def test_merge_refuses_image_paths_outside_the_scene(tmp_path, path):
    src = shard(tmp_path / "s1", [scene_doc("a", images={"core": path})])
    code, lines = merge(src, "--out", tmp_path / "out")
    assert code == 2
    one_error(lines, f"scenes[0].runs[0].images.core: {path!r} is not an image path inside scenes/a/")


def test_merge_refuses_symbolic_links_in_a_shard(tmp_path, victim):
    """A shard folder whose scene folder, or a file in it, links elsewhere: copying would read
    outside the shard (or write through the link later). Refused, nothing copied."""
    src = shard(tmp_path / "s1", [scene_doc("a"), scene_doc("b")])
    (src / "scenes" / "a" / "core.png").symlink_to(victim / "precious.txt")
    code, lines = merge(src, "--out", tmp_path / "out")
    assert code == 2
    one_error(lines, f"{src / 'scenes' / 'a' / 'core.png'} is not a plain file or folder (a symbolic link?): refused")
    os.unlink(src / "scenes" / "a" / "core.png")
    os.rename(src / "scenes" / "b", tmp_path / "b_elsewhere")
    (src / "scenes" / "b").symlink_to(victim)
    code, lines = merge(src, "--out", tmp_path / "out")
    assert code == 2
    one_error(lines, f"{src / 'scenes' / 'b'} is not a plain folder (a symbolic link?): refused")
    assert_intact(victim)


def test_merge_refuses_a_linked_scenes_folder_in_out(tmp_path, victim):
    src = shard(tmp_path / "s1", [scene_doc("a")])
    out = tmp_path / "out"
    out.mkdir()
    (out / "scenes").symlink_to(victim)
    code, lines = merge(src, "--out", out)
    assert code == 2
    one_error(lines, f"{out / 'scenes'} is a symbolic link: merge writes only inside --out")
    assert_intact(victim)


def test_merge_of_good_shards(tmp_path):
    """The positive case: two shards, one report, each scene folder copied; no hidden folder left."""
    a = shard(tmp_path / "s1", [scene_doc("a")])
    b = shard(tmp_path / "s2", [scene_doc("b")])
    out = tmp_path / "out"
    code, lines = merge(a, b, "--out", out)
    assert code == 1, lines  # the scenes have status error
    rep = json.loads((out / "report.json").read_text())
    assert [s["scene"] for s in rep["scenes"]] == ["a", "b"]
    assert (out / "scenes" / "a" / "result.json").exists() and (out / "scenes" / "b" / "result.json").exists()
    assert not [p for p in (out / "scenes").iterdir() if p.name.startswith(".")]
    code, _ = merge(a, b, "--out", out)  # again: the folders are swapped in whole
    assert code == 1 and not [p for p in (out / "scenes").iterdir() if p.name.startswith(".")]


# ----------------------------------------------------------------------------- 8. merge of different code
def test_merge_refuses_different_code_versions(tmp_path):
    """Issue 16.8: merge ignored different code versions."""
    a = shard(tmp_path / "s1", [scene_doc("a")], code="abc")
    b = shard(tmp_path / "s2", [scene_doc("b")], code="def")
    code, lines = merge(a, b, "--out", tmp_path / "out")
    assert code == 2
    one_error(lines, f"{b} was run with code version def, {a} with abc: rerun one so that the results compare")


def test_merge_refuses_a_scene_in_two_shards_ignoring_case(tmp_path):
    a = shard(tmp_path / "s1", [scene_doc("Scene")])
    b = shard(tmp_path / "s2", [scene_doc("scene")])
    code, lines = merge(a, b, "--out", tmp_path / "out")
    assert code == 2
    one_error(lines, f"scene 'scene' is in more than one shard ({a} and {b})")


# ----------------------------------------------------------------------------- 9. one error line
@pytest.mark.parametrize("drop,expected", [("code_version", "code_version is missing"),
                                           ("scenes", "scenes is missing"), ("settings", "settings is missing")])
def test_merge_of_a_report_missing_keys(tmp_path, drop, expected):
    """Issue 16.9: merge of a report.json missing keys raised KeyError."""
    a = shard(tmp_path / "s1", [scene_doc("a")], drop=[drop])
    code, lines = merge(a, "--out", tmp_path / "out")
    assert code == 2
    one_error(lines, f"{a / 'report.json'}: {expected}")


@pytest.mark.parametrize("content,expected", [
    ("[1, 2]", "report.json: the report is not an object"),
    ('{"settings": {}, "code_version": "a", "scenes": [{"scene": "a", "status": "ok", "runs": [{"engine": "x", '
     '"shading": "phong"}]}]}', "scenes[0].runs[0]: engine 'x' / shading 'phong' is not one the batch runs"),
    ('{"settings": {}, "code_version": "a", "scenes": [{"scene": "a", "status": "maybe", "runs": []}]}',
     "scenes[0].status 'maybe' is not 'ok' or 'error'"),
    ("{not json", "not a readable report"),
])
def test_merge_of_malformed_reports(tmp_path, content, expected):
    a = tmp_path / "s1"
    a.mkdir()
    (a / "report.json").write_text(content)
    code, lines = merge(a, "--out", tmp_path / "out")
    assert code == 2
    one_error(lines, expected)


def test_out_that_is_a_file(tmp_path):
    """Issue 16.9: --out naming an existing file raised FileExistsError (batch and merge)."""
    f = tmp_path / "afile"
    f.write_text("x")
    a = shard(tmp_path / "s1", [scene_doc("a")])
    code, lines = merge(a, "--out", f)
    assert code == 2
    one_error(lines, f"--out {str(f)!r} exists and is not a folder")
    p = subprocess.run([sys.executable, str(BATCH), str(tmp_path), "--out", str(f)], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    assert p.returncode == 2 and f"error: --out {str(f)!r} exists and is not a folder" in p.stderr
    assert f.read_text() == "x"


def test_full_disk_while_writing_the_report(tmp_path, monkeypatch, capsys):
    """Issue 16.9: ENOSPC while writing the report was a traceback. One line, exit 3, and no
    report file left (the others, already complete under their temporary names, are removed).
    The report is written to /dev/full, where the kernel answers every write with ENOSPC."""
    a = shard(tmp_path / "s1", [scene_doc("a")])
    out = tmp_path / "out"
    real = batch_report.atomic_path

    @contextlib.contextmanager
    def full(path):
        if Path(path).name != "report.json":
            with real(path) as tmp:
                yield tmp
        else:
            yield "/dev/full"

    monkeypatch.setattr(batch_report, "atomic_path", full)
    code = batch_cli.run_merge([str(a), "--out", str(out)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 3
    one_error(err, f"cannot write the report in {out}: {out / 'report.json'} No space left on device")
    assert sorted(p.name for p in out.iterdir()) == ["scenes"]


def test_an_interrupted_copy_leaves_no_temporary_folder(tmp_path, monkeypatch):
    """Ctrl-C or SIGTERM (raised as an exception) in the middle of merge's copy: the hidden
    temporary folder is removed, the scene folder already there is left whole."""
    a = shard(tmp_path / "s1", [scene_doc("a")])
    out = tmp_path / "out"
    (out / "scenes" / "a").mkdir(parents=True)
    (out / "scenes" / "a" / "old.json").write_text("{}")

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch_report.shutil, "copytree", interrupted)
    with pytest.raises(KeyboardInterrupt):
        batch_report.merge([a], out)
    assert [p.name for p in (out / "scenes").iterdir()] == ["a"]
    assert (out / "scenes" / "a" / "old.json").exists()


# ----------------------------------------------------------------------------- 3. the stale-temp cleanup
def test_stale_cleanup_never_follows_symbolic_links(tmp_path, victim):
    """Issue 16.3: the cleanup followed a linked --out/scenes and deleted hidden folders that
    looked stale at the link's target. Neither a linked folder nor a linked entry is followed;
    a real stale folder is still removed."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "scenes").symlink_to(victim)
    batch_cli.clean_stale(out / "scenes")
    assert_intact(victim)
    os.unlink(out / "scenes")
    (out / "scenes").mkdir()
    (out / "scenes" / ".b.999999999.tmpy").symlink_to(victim)
    (out / "scenes" / ".c.999999999.tmpz").mkdir()
    batch_cli.clean_stale(out / "scenes")
    assert_intact(victim)
    assert (out / "scenes" / ".b.999999999.tmpy").is_symlink()
    assert not (out / "scenes" / ".c.999999999.tmpz").exists()


# ----------------------------------------------------------------------------- 8. options
@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf"])
def test_timeout_must_be_a_positive_number(tmp_path, value, capsys):
    """Issue 16.8: --timeout 0, -5, nan and inf were accepted (then every scene failed)."""
    with pytest.raises(SystemExit) as e:
        batch_cli.parse_args([str(tmp_path), "--out", str(tmp_path / "o"), "--timeout", value])
    assert e.value.code == 2
    assert f"error: --timeout {float(value)} must be a positive number of seconds" in capsys.readouterr().err


def test_batch_resolution_is_bounded(tmp_path, capsys):
    """Issue 16.5: --resolution 16000x16000 in the batch passed 8 GB."""
    with pytest.raises(SystemExit) as e:
        batch_cli.parse_args([str(tmp_path), "--out", str(tmp_path / "o"), "--resolution", "16000x16000"])
    assert e.value.code == 2
    assert ("error: --resolution: 16000x16000 pixels: 256,000,000 is above the limit of 67,108,864 "
            "(raise it with --max-samples)") in capsys.readouterr().err
    args = batch_cli.parse_args([str(tmp_path), "--out", str(tmp_path / "o"), "--resolution", "16000x16000",
                                 "--max-samples", "3e8", "--max-triangles", "1e7"])
    assert args.limits.samples == 300_000_000 and args.limits.triangles == 10_000_000
