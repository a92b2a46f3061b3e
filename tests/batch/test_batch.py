"""The batch tool as a user runs it: report contents, errors that do not stop the batch,
atomic outputs and --resume after SIGKILL, shards and merge, names that cannot escape --out,
the HTML page in a real headless Chromium, and a run through a real `blender -b`."""

from __future__ import annotations

import csv
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"
TIMING = {"seconds", "core_seconds", "blender_seconds", "resumed", "generated", "core_stats", "heat_scale",
          "shard"}

MAKE = r'''
import bpy, math, sys
out = sys.argv[-1]
def base(name):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x, sc.render.resolution_y = 48, 36
    return sc
def camera(sc, loc=(0, -6, 1.0), rot=(80, 0, 0)):
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); sc.collection.objects.link(cam)
    cam.location = loc; cam.rotation_euler = [math.radians(a) for a in rot]; sc.camera = cam
def light(sc, kind="POINT", loc=(3, -3, 4), energy=800.0):
    l = bpy.data.objects.new("L", bpy.data.lights.new("L", kind)); sc.collection.objects.link(l)
    l.location = loc; l.data.energy = energy if kind != "SUN" else 3.0
def save(name):
    bpy.ops.wm.save_as_mainfile(filepath=f"{out}/{name}.blend", compress=True)

sc = base("a"); bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12); bpy.ops.object.shade_smooth()
camera(sc); light(sc); save("a_sphere")
sc = base("b"); bpy.ops.mesh.primitive_cube_add(size=1.5); camera(sc, (3, -5, 3), (60, 0, 30)); light(sc, "SUN"); save("b_cube")
sc = base("c"); camera(sc); light(sc); save("c_nomesh")
sc = base("d"); bpy.ops.mesh.primitive_uv_sphere_add(); light(sc); save("d_nocamera")
sc = base("e"); sc.name = "../../escape"; bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2)
bpy.context.object.name = "../../../evil"; camera(sc); light(sc); save("e weird ..name")
'''


def _run(args, timeout=600, **kw):
    return subprocess.run([sys.executable, str(BATCH), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, **kw)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def blends(tmp_path_factory):
    d = tmp_path_factory.mktemp("blends")
    script = d / "make.py"
    script.write_text(MAKE)
    p = subprocess.run([sys.executable, str(script), str(d)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    script.unlink()
    assert (d / "e weird ..name.blend").exists()
    good = (d / "a_sphere.blend").read_bytes()
    (d / "f_truncated.blend").write_bytes(good[: len(good) // 3])
    (d / "g_corrupt.blend").write_bytes(b"BLENDER-v304" + os.urandom(500))
    return d


ARGS = ["--engines", "cycles", "--shading", "flat,phong", "--no-progress"]


@pytest.fixture(scope="module")
def full_run(blends, tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    before = {p.name: _sha(p) for p in blends.glob("*.blend")}
    p = _run([blends, "--out", out, "--jobs", "2", *ARGS])
    after = {p.name: _sha(p) for p in blends.glob("*.blend")}
    return out, p, before, after


def _strip(doc):
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if k not in TIMING}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


def test_report_contents_and_errors(full_run, blends):
    out, p, before, after = full_run
    assert p.returncode == 1, p.stderr[-2000:]  # some scenes fail: non-zero at the end
    assert before == after, "input .blend files must never be modified"
    rep = json.loads((out / "report.json").read_text())
    by = {s["scene"]: s for s in rep["scenes"]}
    assert set(by) == {"a_sphere", "b_cube", "c_nomesh", "d_nocamera", "e_weird_..name", "f_truncated", "g_corrupt"}
    for name in ("a_sphere", "b_cube", "e_weird_..name"):
        s = by[name]
        assert s["status"] == "ok" and s["error"] is None, s
        assert {(r["engine"], r["shading"]) for r in s["runs"]} == {("cycles", "flat"), ("cycles", "phong")}
        for r in s["runs"]:
            de = r["delta_e2000"]
            assert set(de) == {"mean", "p95", "p99", "p999", "max"}
            assert de["mean"] <= de["p95"] <= de["p99"] <= de["p999"] <= de["max"]
            assert de["max"] < 1.0, (name, r)  # the same model on both sides: below one JND
            assert r["pixels_compared"] > 100 and 0 <= r["coverage_mismatch"] < 0.01
            assert r["core_seconds"] > 0 and r["blender_seconds"] > 0
            run_dir = out / "scenes" / name / f"cycles-{r['shading']}"
            for f in ("core.exr", "blender.exr", "core.png", "blender.png", "heat.png"):
                assert (run_dir / f).stat().st_size > 0
    messages = {n: by[n]["error"] for n in ("c_nomesh", "d_nocamera", "f_truncated", "g_corrupt")}
    assert all(by[n]["status"] == "error" for n in messages)
    assert "camera" in messages["d_nocamera"].lower()
    assert "mesh" in messages["c_nomesh"].lower() or "nothing to render" in messages["c_nomesh"].lower()
    for n in ("f_truncated", "g_corrupt"):
        assert "failed" in messages[n].lower() or "read" in messages[n].lower(), messages[n]
    rows = list(csv.DictReader((out / "report.csv").open()))
    assert len(rows) == 3 * 2 + 4
    assert "error" in p.stdout.lower() and "index.html" in p.stdout
    # nothing half-written or temporary left behind
    assert not [q for q in out.rglob("*") if q.name.startswith(".")]


def test_names_cannot_escape_out(full_run, blends):
    out, *_ = full_run
    root = out.resolve()
    for q in list(out.rglob("*")):
        assert root in q.resolve().parents
    assert not (blends.parent / "escape").exists() and not (blends.parent / "evil").exists()


def test_resume_after_sigkill_gives_the_same_report(full_run, blends, tmp_path):
    out_full = full_run[0]
    out = tmp_path / "killed"
    p = subprocess.Popen([sys.executable, str(BATCH), str(blends), "--out", str(out), "--jobs", "1", *ARGS],
                         cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    first = out / "scenes" / "a_sphere" / "result.json"
    t0 = time.time()
    while not first.exists() and time.time() - t0 < 300 and p.poll() is None:
        time.sleep(0.05)
    assert first.exists(), "the first scene never finished"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    assert not (out / "report.json").exists()
    key_before = json.loads(first.read_text())["key"]
    r = _run([blends, "--out", out, "--jobs", "1", "--resume", *ARGS])
    assert r.returncode == 1
    resumed = json.loads((out / "report.json").read_text())
    a_sphere = [s for s in resumed["scenes"] if s["scene"] == "a_sphere"][0]
    assert a_sphere.get("resumed"), f"not reused: key {key_before} -> {a_sphere['key']} (code or input changed?)"
    full = json.loads((out_full / "report.json").read_text())
    a, b = _strip(resumed), _strip(full)
    # error messages carry file paths; compare everything else, and the ΔE statistics exactly
    assert [s["scene"] for s in a["scenes"]] == [s["scene"] for s in b["scenes"]]
    for sa, sb in zip(a["scenes"], b["scenes"]):
        assert sa["status"] == sb["status"]
        assert [(r["engine"], r["shading"], r.get("delta_e2000"), r.get("pixels_compared")) for r in sa["runs"]] == \
               [(r["engine"], r["shading"], r.get("delta_e2000"), r.get("pixels_compared")) for r in sb["runs"]]
    assert not [q for q in out.rglob("*") if q.name.startswith(".")], "stale temporary folders were not cleaned"


def test_shards_and_merge(full_run, blends, tmp_path):
    outs = []
    for i in (1, 2):
        o = tmp_path / f"shard{i}"
        r = _run([blends, "--out", o, "--shard", f"{i}/2", *ARGS])
        assert r.returncode in (0, 1), r.stderr[-1500:]
        outs.append(o)
    names = [{s["scene"] for s in json.loads((o / "report.json").read_text())["scenes"]} for o in outs]
    assert names[0].isdisjoint(names[1]) and len(names[0]) + len(names[1]) == 7
    merged = tmp_path / "merged"
    r = subprocess.run([sys.executable, str(BATCH), "merge", *map(str, outs), "--out", str(merged)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 1
    m = _strip(json.loads((merged / "report.json").read_text()))
    f = _strip(json.loads((full_run[0] / "report.json").read_text()))
    assert [(s["scene"], s["status"]) for s in m["scenes"]] == [(s["scene"], s["status"]) for s in f["scenes"]]
    assert (merged / "scenes" / "a_sphere" / "cycles-phong" / "heat.png").exists()


def test_bad_arguments(tmp_path):
    r = _run([tmp_path / "nothing-here", "--out", tmp_path / "o"])
    assert r.returncode == 2 and "does not exist" in r.stderr
    r = _run([tmp_path, "--out", tmp_path / "o", "--engines", "renderman"])
    assert r.returncode == 2 and "renderman" in r.stderr
    r = _run([tmp_path, "--out", tmp_path / "o", "--shard", "3/2"])
    assert r.returncode == 2 and "shard" in r.stderr


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_html_report_in_headless_chromium(full_run, tmp_path):
    if CHROMIUM is None:
        pytest.fail("chromium is not installed: apt-get install chromium (.ci/run does)")
    out = full_run[0]
    shot = tmp_path / "shot.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
           "--window-size=1200,2000", "--virtual-time-budget=3000", f"--screenshot={shot}",
           (out / "index.html").resolve().as_uri()]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    console = [l for l in p.stderr.splitlines() if ":CONSOLE" in l]
    assert not console, "console messages: " + "\n".join(console)
    assert shot.exists(), p.stderr[-2000:]
    from phong_core.imageio import read_image

    img = read_image(shot)[..., :3]
    core = read_image(out / "scenes" / "a_sphere" / "cycles-phong" / "core.png")[..., :3]
    # the page shows the renders: colours of the rendered sphere appear in the screenshot
    sphere = core[core.max(axis=-1) > 0.2]
    q = lambda a: set(map(tuple, np.round(a * 255).astype(int).reshape(-1, 3)))
    assert len(q(sphere) & q(img)) > 0.5 * len(q(sphere)), "the rendered images are not on the page"


BLENDER = os.environ.get("BLENDER") or shutil.which("blender")


def blender_env() -> dict:
    """This process's environment without OCIO: importing bpy (other tests) points it at bpy
    5.3's colour config, which another Blender cannot read."""
    return {k: v for k, v in os.environ.items() if k != "OCIO"}


def test_real_blender_executable(blends, tmp_path):
    if BLENDER is None:
        pytest.skip("no `blender` on PATH: apt-get install blender python3-numpy, or set BLENDER=/path/to/blender")
    one = tmp_path / "in"
    one.mkdir()
    script = tmp_path / "make.py"
    script.write_text(MAKE.split("sc = base(\"b\")")[0])  # the sphere scene only, saved by this Blender
    p = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-exit-code", "1", "-P", str(script), "--",
                        str(one)], capture_output=True, text=True, timeout=300, env=blender_env())
    assert p.returncode == 0 and (one / "a_sphere.blend").exists(), (p.stdout + p.stderr)[-2000:]
    out = tmp_path / "out"
    p = subprocess.run([BLENDER, "-b", "--factory-startup", "-P", str(BATCH), "--", str(one), "--out", str(out),
                        "--engines", "cycles", "--shading", "phong", "--no-progress"],
                       capture_output=True, text=True, timeout=600, cwd=ROOT, env=blender_env())
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    rep = json.loads((out / "report.json").read_text())
    s = rep["scenes"][0]
    assert s["status"] == "ok" and s["blender_version"].startswith(("3.", "4.", "5."))
    assert not s["blender_version"].startswith("5.3")  # really the executable, not the bpy module
    assert s["runs"][0]["delta_e2000"]["max"] < 1.0
