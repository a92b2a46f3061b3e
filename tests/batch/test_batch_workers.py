"""Persistent Blender workers (the batch's default) against one process per file: the same
report number for number, a worker killed mid-file replaced without losing the file, workers
retired after K files, and where the time went."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from phong_tools.batch.diff import compare_reports
from phong_tools.batch.jobs import SPLIT
from tests.support.helpers import default_sigint

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"
SCENES = [ROOT / "blend_scenes" / n for n in ("07_shading_spheres.blend", "13_light_spot.blend", "18_fog_linear.blend")]
ARGS = ["--engines", "cycles", "--shading", "flat,phong", "--scale", "0.5", "--no-progress", "--jobs", "1"]


def _batch(out, *extra, timeout=900):
    p = subprocess.run([sys.executable, str(BATCH), *map(str, SCENES), "--out", str(out), *ARGS, *extra],
                       capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return json.loads((out / "report.json").read_text())


@pytest.fixture(scope="module")
def per_file(tmp_path_factory):
    return _batch(tmp_path_factory.mktemp("per_file"), "--worker-per-file")


@pytest.mark.slow
def test_persistent_workers_give_the_per_file_report(per_file, tmp_path):
    persistent = _batch(tmp_path)
    # make test installs bubblewrap (scripts/system_deps.sh): the workers run in its sandbox
    assert persistent["workers"].pop("gpu_backend").startswith("opengl")  # this machine: lavapipe or none
    assert persistent["workers"] == {"mode": "persistent", "slots": 1, "started": 1, "file_guard": "on",
                                     "sandbox": "bubblewrap"}
    assert per_file["workers"]["mode"] == "per-file" and per_file["workers"]["started"] == 3
    assert compare_reports(per_file, persistent) == []
    for scene in persistent["scenes"]:
        split = scene["time_split"]
        assert list(split) == list(SPLIT)
        for k in SPLIT:  # the runs' parts add up to the scene's
            assert sum(r["time_split"][k] for r in scene["runs"]) == pytest.approx(split[k])
        assert split["blender_render"] > 0 and split["core_render"] > 0 and split["comparison"] > 0
    # Blender started once, for the first file
    starts = sorted(s["time_split"]["blender_start"] for s in persistent["scenes"])
    assert starts[0] == 0.0 and starts[1] == 0.0 and starts[2] > 0.0
    assert list(persistent["time_split"]) == list(SPLIT)


@pytest.mark.slow
def test_workers_are_retired_after_k_files(per_file, tmp_path):
    recycled = _batch(tmp_path, "--worker-files", "1")
    assert recycled["workers"]["started"] == 3
    assert compare_reports(per_file, recycled) == []


def _serving_workers(batch_pid):
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            ppid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if b"--serve" in cmd and ppid == batch_pid:
            out.append(int(pid))
    return out


@pytest.mark.slow
def test_a_worker_killed_mid_file_is_replaced(per_file, tmp_path):
    """SIGKILL the persistent worker while it works on the first file: that file is retried in a
    fresh worker, the others follow, and the report is the clean one."""
    p = subprocess.Popen([sys.executable, str(BATCH), *map(str, SCENES), "--out", str(tmp_path), *ARGS],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    killed = None
    deadline = time.monotonic() + 300
    while killed is None and time.monotonic() < deadline and p.poll() is None:
        scenes = tmp_path / "scenes"
        # a file handed to the worker and not answered yet (no worker.json): killed then, the
        # worker dies mid-file; a folder whose answer is written only waits for the batch
        busy = scenes.is_dir() and any(d.name.startswith(".") and (d / "task.json").exists()
                                       and not (d / "worker.json").exists() for d in scenes.iterdir())
        workers = _serving_workers(p.pid)
        if busy and workers:  # at once: a small file takes about a second in a warm worker
            os.kill(workers[0], 9)
            killed = workers[0]
        time.sleep(0.05)
    out, err = p.communicate(timeout=900)
    assert killed is not None, "no worker was seen working"
    assert p.returncode == 0, out[-2000:] + err[-2000:]
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["workers"]["started"] == 2
    assert sum(s["worker_crashes_retried"] for s in report["scenes"]) == 1
    assert compare_reports(per_file, report) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(2, 130), (15, 143)])
def test_an_interrupted_batch_stops_at_once_and_leaves_no_temporary(tmp_path, sig, code):
    """SIGINT or SIGTERM while the first file renders: the batch ends within seconds (not after
    the queued files), with one error line, no temporary scene folder, and --resume finishes."""
    p = subprocess.Popen([sys.executable, str(BATCH), *map(str, SCENES), "--out", str(tmp_path), *ARGS],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                         preexec_fn=default_sigint)  # SIGINT may be ignored where the suite was started
    deadline = time.monotonic() + 300
    scenes = tmp_path / "scenes"
    while time.monotonic() < deadline and p.poll() is None:
        if scenes.is_dir() and any(d.name.startswith(".") and (d / "task.json").exists() for d in scenes.iterdir()):
            break
        time.sleep(0.2)
    time.sleep(1.0)
    t = time.monotonic()
    p.send_signal(sig)
    out, err = p.communicate(timeout=120)
    assert time.monotonic() - t < 30, "the batch went on after the signal"
    assert p.returncode == code, (p.returncode, err[-2000:])
    assert err.strip().splitlines()[-1].startswith("error: "), err[-2000:]
    assert not [d for d in scenes.iterdir() if d.name.startswith(".")], "a temporary folder was left"
    assert not _serving_workers(p.pid)
    again = _batch(tmp_path, "--resume")
    assert len(again["scenes"]) == 3 and all(s["status"] == "ok" for s in again["scenes"])


def test_a_crash_inside_the_sandbox_counts_as_a_crash():
    """bubblewrap reports a child killed by a signal as 128 + the signal (SIGABRT: 134, as EEVEE's
    GL driver aborts): retried like a negative status; the worker's own failure (exit 1) is not."""
    from phong_tools.batch.sandbox import available
    from phong_tools.batch.workers import crashed

    why = available()  # None: bubblewrap runs here
    assert why is None, why
    box = ["bwrap", "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc", "sh", "-c"]
    aborted = subprocess.run([*box, "kill -ABRT $$"]).returncode
    failed = subprocess.run([*box, "exit 1"]).returncode
    killed = subprocess.run(["sh", "-c", "kill -KILL $$"]).returncode
    assert (aborted, failed, killed) == (134, 1, -9)
    assert crashed(aborted) and crashed(killed) and not crashed(failed) and not crashed(0)
    assert not crashed(None)  # still alive (a persistent worker between files)
