"""The file guard reads paths as the kernel does, and the sandbox holds where the guard is off
(issue 27, 1-3), on .blend files made here by a script (tests/support/hostile_blend.py):

- an Import Text path ``D/lnk/../private/secret.txt`` with ``lnk`` a link inside D to a folder
  beside D: the kernel follows the link first and reads the secret; the guard now refuses it
  (it collapsed ``..`` as text first and allowed it), and with the guard off the sandbox shows no
  such file; with both off the secret becomes glyphs (the control);
- an Import Text path ``/proc/PID/root/<secret>`` of a host process without capabilities: refused,
  and unreachable in the sandbox's PID namespace (control: read without the sandbox);
- every refusal listed at once, with the datablock kind, name and path, names with escape codes
  and newlines escaped, the message whole in the terminal summary, report.json and report.csv;
- a symlinked .blend is judged where it points: ``//victim.txt`` beside the link's target is
  outside the folder the user named; the sandbox binds the target file, not its folder.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"
EXTRACT = ROOT / "scripts" / "extract_scene.py"
MAKER = ROOT / "tests" / "support" / "hostile_blend.py"
MARKER = "PHONGGUARDSECRET"
EVIL_NAME = "Evil\x1b]0;owned\x07\x1b[31m\nsecond line"


def make_blend(out: Path, **spec) -> Path:
    spec_path = out.with_suffix(".spec.json")
    spec_path.write_text(json.dumps(spec))
    p = subprocess.run([sys.executable, str(MAKER), str(out), str(spec_path)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0 and out.exists(), p.stderr[-2000:]
    spec_path.unlink()
    return out


def batch(blend, out, *extra, timeout=600):
    p = subprocess.run([sys.executable, str(BATCH), str(blend), "--out", str(out), "--engines", "cycles",
                        "--shading", "phong", "--resolution", "64x36", "--no-progress", *extra],
                       capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    rp = Path(out) / "report.json"
    return p, (json.loads(rp.read_text()) if rp.exists() else None)


def extract(blend, out, *extra):
    return subprocess.run([sys.executable, str(EXTRACT), str(blend), "-o", str(out), *extra], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


def leaked(folder: Path) -> list[str]:
    return [str(p) for p in folder.rglob("*") if p.is_file() and MARKER.encode() in p.read_bytes()]


@pytest.fixture(scope="module")
def capless_pid():
    p = subprocess.Popen(["setpriv", "--inh-caps=-all", "--bounding-set=-all", "sleep", "900"])
    yield p.pid
    p.kill()
    p.wait()


@pytest.fixture(scope="module")
def attack(tmp_path_factory, capless_pid):
    tmp = tmp_path_factory.mktemp("guard")
    (tmp / "private").mkdir()
    secret = tmp / "private" / "secret.txt"
    secret.write_text(f"{MARKER} {MARKER}\n")
    (tmp / "private" / "photo.png").write_bytes(b"\x89PNG not really")
    (tmp / "beside").mkdir()
    scenes = tmp / "scenes"
    scenes.mkdir()
    os.symlink(tmp / "beside", scenes / "lnk")  # lnk/.. is tmp, not scenes
    long_missing = "/nonexistent/" + "/".join(["a-long-folder-name-of-the-authors-machine"] * 6) + "/brush.png"
    blend = make_blend(scenes / "attack.blend",
                       imports=[f"{scenes}/lnk/../private/secret.txt", f"/proc/{capless_pid}/root{secret}"],
                       images=[{"name": EVIL_NAME, "path": str(tmp / "private" / "photo.png")},
                               {"name": "Missing", "path": long_missing}])
    return tmp, blend


def test_every_refusal_at_once_named_and_escaped(attack):
    tmp, blend = attack
    out = tmp / "out_guarded"
    p, report = batch(blend, out)
    assert p.returncode == 1, p.stdout + p.stderr
    (scene,) = report["scenes"]
    error = scene["error"]
    assert "3 reads refused" in error, error
    for who in ("node group 'Imp': node 'Import Text 0'", "node group 'Imp': node 'Import Text 1'",
                "image 'Evil\\x1b]0;owned\\x07\\x1b[31m\\x0asecond line'"):
        assert who in error, (who, error)
    # the link-and-dotdot path is named as written and as the kernel reads it
    assert f"lnk/../private/secret.txt (that is {tmp / 'private' / 'secret.txt'})" in error
    assert "/brush.png" not in error  # a missing file is no refusal
    assert "\x1b" not in p.stdout + p.stderr and "\x07" not in p.stdout
    assert error in p.stdout, "the terminal summary cut the message"  # whole, on one line
    rows = list(csv.DictReader((out / "report.csv").open(encoding="utf-8")))
    assert rows[0]["error"] == error and "\x1b" not in (out / "report.csv").read_text()
    assert leaked(out) == []


def test_extract_scene_refuses_the_same_and_no_file_guard_is_the_control(attack):
    tmp, blend = attack
    p = extract(blend, tmp / "x_guarded")
    assert p.returncode == 1 and p.stderr.count("\n") == 1 and "3 reads refused" in p.stderr, p.stderr
    assert not (tmp / "x_guarded.json").exists()
    p = extract(blend, tmp / "x_open", "--no-file-guard")  # the attack is real: the secret as glyphs
    assert p.returncode == 0, p.stderr
    triangles = int(p.stdout.split(" triangles")[0].split()[-1])
    assert triangles > 200, p.stdout


def test_with_the_guard_off_the_sandbox_keeps_both_reads_out(attack):
    tmp, blend = attack
    p, report = batch(blend, tmp / "out_sandboxed", "--no-file-guard", "--sandbox", "on")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert report["workers"]["sandbox"] == "bubblewrap"
    assert report["scenes"][0]["triangles"] == 2, "the sandboxed worker read something"
    assert leaked(tmp / "out_sandboxed") == []


def test_control_without_guard_or_sandbox_both_reads_succeed(attack):
    tmp, blend = attack
    p, report = batch(blend, tmp / "out_open", "--no-file-guard", "--sandbox", "off")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert report["scenes"][0]["triangles"] > 400  # two copies of the secret's text


@pytest.fixture(scope="module")
def linked_blend(tmp_path_factory):
    """named/x.blend -> ../elsewhere/evil.blend, which imports //victim.txt (beside itself)."""
    tmp = tmp_path_factory.mktemp("linked")
    (tmp / "elsewhere").mkdir()
    (tmp / "named").mkdir()
    (tmp / "elsewhere" / "victim.txt").write_text(f"{MARKER}\n")
    make_blend(tmp / "elsewhere" / "evil.blend", imports=["//victim.txt"])
    os.symlink("../elsewhere/evil.blend", tmp / "named" / "x.blend")
    return tmp


def test_a_symlinked_blend_allows_only_the_folder_named(linked_blend):
    tmp = linked_blend
    p, report = batch(tmp / "named" / "x.blend", tmp / "out_guarded")
    assert p.returncode == 1, p.stdout + p.stderr
    error = report["scenes"][0]["error"]
    assert f"{tmp / 'elsewhere' / 'victim.txt'}, outside the allowed folders" in error, error
    assert f"allowed: {tmp / 'named'};" in error, error
    p, report = batch(tmp / "named" / "x.blend", tmp / "out_sandboxed", "--no-file-guard")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert report["scenes"][0]["triangles"] == 2 and leaked(tmp / "out_sandboxed") == []


def test_control_a_symlinked_blend_reads_beside_its_target(linked_blend):
    tmp = linked_blend
    p, report = batch(tmp / "named" / "x.blend", tmp / "out_open", "--no-file-guard", "--sandbox", "off")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert report["scenes"][0]["triangles"] > 100
