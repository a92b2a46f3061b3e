"""docs/batch.md's cluster examples, run for real: the Slurm array job on a one-node Slurm (Debian's
slurm-wlm and munge) that this test configures, starts and stops, and the GNU parallel example
with local job slots. Each run's shards are merged and the result compared with a single batch
number for number. The scripts are read from docs/batch.md (between its example markers), so the
documentation is what is tested; only the folders (and for parallel the ssh hosts) change."""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from phong_tools.batch.diff import compare_reports
from tests.support.helpers import make_blends

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "docs" / "batch.md").read_text()
NEEDS = "install them with `apt-get install slurm-wlm munge parallel` (make test does, as root)"

MAKE = r'''
import bpy, math, sys
out = sys.argv[-1]
for k, (kind, seg) in enumerate((("POINT", 16), ("SUN", 24), ("SPOT", 32))):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x, sc.render.resolution_y = 48, 36
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam")); sc.collection.objects.link(cam)
    cam.location = (0, -6, 1.0); cam.rotation_euler = [math.radians(a) for a in (80, 0, 0)]; sc.camera = cam
    l = bpy.data.objects.new("L", bpy.data.lights.new("L", kind)); sc.collection.objects.link(l)
    l.location = (2, -3, 4); l.data.energy = 800.0 if kind != "SUN" else 3.0; l.rotation_euler = (0.6, 0, 0.3)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=seg, ring_count=seg // 2); bpy.ops.object.shade_smooth()
    bpy.ops.wm.save_as_mainfile(filepath=f"{out}/scene{k}.blend", compress=True)
'''


def _example(name: str) -> str:
    m = re.search(rf"<!-- {name}-example:start -->\s*```sh\n(.*?)```\s*<!-- {name}-example:end -->", README, re.S)
    assert m, f"docs/batch.md has no {name} example between its markers"
    return m.group(1)


# The examples split the files into 8 shards; here 4 over the 3 scenes (one shard empty, as 5 of
# the 8 were): each shard is a batch process of its own, half of the two tests' 65 s at 8.
SHARDS = 4


def _localize(text: str, scenes: Path, out: Path) -> str:
    assert "/8" in text and ("--array=1-8" in text or "seq 1 8" in text), "the example's 8 shards changed"
    text = text.replace("--array=1-8", f"--array=1-{SHARDS}").replace("/8", f"/{SHARDS}")
    text = text.replace("seq 1 8", f"seq 1 {SHARDS}")
    return text.replace("/shared/scenes", str(scenes)).replace("/shared/out", str(out))


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    d = tmp_path_factory.mktemp("cluster_scenes")
    return make_blends(d, MAKE)


@pytest.fixture(scope="module")
def single(scenes, tmp_path_factory):
    out = tmp_path_factory.mktemp("single")
    p = subprocess.run([sys.executable, "scripts/batch.py", str(scenes), "--out", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return json.loads((out / "report.json").read_text())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _require(*programs):
    missing = [p for p in programs if shutil.which(p) is None and not Path("/usr/sbin", p).exists()]
    assert not missing, f"{', '.join(missing)} not found: {NEEDS}"


class OneNodeSlurm:
    """munged, slurmctld and slurmd of a private one-node cluster under ``folder``: own munge key
    and socket, own ports, own state; nothing of the machine's own configuration is touched."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.procs: list[subprocess.Popen] = []
        self.conf = folder / "slurm.conf"
        self.env = {**os.environ, "SLURM_CONF": str(self.conf)}

    def start(self):
        f, host = self.folder, socket.gethostname()
        for sub in ("state", "spool", "munge"):
            (f / sub).mkdir()
        key = f / "munge" / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o600)
        sock = f / "munge" / "munge.socket"
        subprocess.run(["munged", "--force", f"--socket={sock}", f"--key-file={key}", f"--pid-file={f / 'munge.pid'}",
                        f"--log-file={f / 'munged.log'}", f"--seed-file={f / 'munge' / 'seed'}"], check=True, timeout=30)
        self.conf.write_text("\n".join([
            "ClusterName=phongtest", f"SlurmctldHost={host}", "AuthType=auth/munge", f"AuthInfo=socket={sock}",
            f"SlurmctldPort={_free_port()}", f"SlurmdPort={_free_port()}", "MpiDefault=none",
            "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none", "SelectType=select/cons_tres",
            "SelectTypeParameters=CR_Core", "ReturnToService=2", "SlurmUser=root", "SlurmdUser=root",
            f"StateSaveLocation={f / 'state'}", f"SlurmdSpoolDir={f / 'spool'}",
            f"SlurmctldPidFile={f / 'slurmctld.pid'}", f"SlurmdPidFile={f / 'slurmd.pid'}",
            f"SlurmctldLogFile={f / 'slurmctld.log'}", f"SlurmdLogFile={f / 'slurmd.log'}",
            "JobCompType=jobcomp/none", "JobAcctGatherType=jobacct_gather/none",
            "AccountingStorageType=accounting_storage/none",
            f"NodeName={host} CPUs={os.cpu_count()} RealMemory=4000 State=UNKNOWN",
            "PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP", ""]))
        for daemon in ("slurmctld", "slurmd"):
            self.procs.append(subprocess.Popen([daemon, "-D", "-f", str(self.conf)], env=self.env,
                                               stdout=subprocess.DEVNULL, stderr=open(f / f"{daemon}.err", "wb")))
            time.sleep(1.0)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            p = subprocess.run(["sinfo", "-h", "-o", "%T"], env=self.env, capture_output=True, text=True, timeout=30)
            if p.returncode == 0 and p.stdout.strip() == "idle":
                return self
            time.sleep(1.0)
        raise AssertionError(f"the one-node Slurm did not come up: {self.logs()}")

    def logs(self) -> str:
        return " | ".join(p.read_text()[-800:] for p in sorted(self.folder.glob("*.log")) + sorted(self.folder.glob("*.err")))

    def stop(self):
        for p in reversed(self.procs):
            p.terminate()
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        pid = self.folder / "munge.pid"
        if pid.exists():
            try:
                os.kill(int(pid.read_text()), 15)
            except (ProcessLookupError, ValueError):
                pass


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    assert os.geteuid() == 0, "starting a private Slurm needs root (CI runs as root)"
    _require("munged", "slurmctld", "slurmd", "sbatch", "sinfo")
    cluster = OneNodeSlurm(tmp_path_factory.mktemp("slurm")).start()
    yield cluster
    cluster.stop()


def _merge(text: str, out: Path) -> None:
    """The example's merge line, run (commented out in the Slurm script: 'afterwards')."""
    (line,) = [ln.strip().lstrip("#").strip().removeprefix("afterwards:").strip() for ln in text.splitlines()
               if " merge " in ln]
    p = subprocess.run(["bash", "-c", line], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert (out / "all" / "report.json").exists()


@pytest.mark.slow
def test_the_readme_slurm_array_job(slurm, scenes, single, tmp_path):
    script = _localize(_example("slurm"), scenes, tmp_path)
    (tmp_path / "job.sh").write_text(script)
    p = subprocess.run(["sbatch", "--wait", f"--output={tmp_path}/slurm-%A_%a.out", str(tmp_path / "job.sh")],
                       env=slurm.env, capture_output=True, text=True, timeout=1200, cwd=ROOT)
    logs = " | ".join(q.read_text()[-500:] for q in sorted(tmp_path.glob("slurm-*.out")))
    assert p.returncode == 0, p.stdout + p.stderr + logs + slurm.logs()
    shards = sorted(tmp_path.glob("shard*"))
    assert len(shards) == SHARDS and all((s / "report.json").exists() for s in shards), logs
    _merge(script, tmp_path)
    merged = json.loads((tmp_path / "all" / "report.json").read_text())
    assert len(merged["scenes"]) == 3
    assert compare_reports(single, merged) == []


@pytest.mark.slow
def test_the_readme_gnu_parallel_example(scenes, single, tmp_path):
    _require("parallel")
    text = _example("parallel")
    assert "-S host1,host2,host3,host4 --workdir /shared/phong" in text
    script = _localize(text.replace("-S host1,host2,host3,host4 --workdir /shared/phong", "-j 2"), scenes, tmp_path)
    run_line = script.split("\n.venv/bin/python scripts/batch.py merge")[0]
    p = subprocess.run(["bash", "-c", run_line], capture_output=True, text=True, timeout=1200, cwd=ROOT)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert len(list(tmp_path.glob("shard*"))) == SHARDS
    _merge(script, tmp_path)
    merged = json.loads((tmp_path / "all" / "report.json").read_text())
    assert compare_reports(single, merged) == []
