"""The batch's sandbox as the wall (issue 27): what a process inside the batch's own bubblewrap
prefix can reach, with controls that show each attack works where its protection is missing.

The commands run in the prefix and environment the batch gives its workers
(sandbox.prefix, sandbox.command: the same functions workers.launch uses), with a shell in place
of Blender, so each escape is tried as directly as an attacker with code execution would:

- /proc/<pid>/root of a host process (the host's root): not there (a PID namespace); without
  --unshare-pid the same loop prints the secret (control);
- writes: the inputs and the system are read-only, a remount is refused (no capability; as root,
  bubblewrap would otherwise keep them all: control), /tmp is private, --out is writable;
- the caller's environment: a secret variable does not reach the worker, what it needs does.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from phong_tools.batch import sandbox, workers

MARKER = "PHONGSANDBOXSECRET"
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    why = sandbox.available()
    assert why is None, why  # make test installs bubblewrap; a machine without it fails here, loudly
    tmp = tmp_path_factory.mktemp("wall")
    for d in ("inputs", "out", "private"):
        (tmp / d).mkdir()
    (tmp / "private" / "secret.txt").write_text(MARKER + "\n")
    (tmp / "inputs" / "scene.txt").write_text("an input\n")
    prefix = sandbox.prefix("on", [tmp / "inputs"], tmp / "out", tmp / "out" / "worker-cache", tmp / "inputs")
    return tmp, prefix


def _run(prefix, script: str, **env):
    argv, penv = sandbox.command(prefix, {**os.environ, **env}, ["/bin/sh", "-c", script])
    return subprocess.run(argv, env=penv, capture_output=True, text=True, timeout=60)


def _without(prefix, *flags):
    out, skip = [], 0
    for a in prefix:
        if skip:
            skip -= 1
            continue
        if a in flags:
            skip = 1 if a == "--cap-drop" else 0
            continue
        out.append(a)
    return out


def _proc_roots_script(secret: Path, host_pid: int) -> str:
    return (f"cat /proc/$PPID/root{secret} /proc/{host_pid}/root{secret} 2>/dev/null; "
            f"for p in /proc/[0-9]*; do cat $p/root{secret} 2>/dev/null; done; "
            f"for p in /proc/[0-9]*; do echo x > $p/root{secret.parent}/written-$$ 2>/dev/null; done; true")


@pytest.fixture
def capless_host_process():
    """A host process without capabilities (its /proc/PID/root, the host's root, is open to a
    capless process of the same user, such as the sandboxed worker)."""
    p = subprocess.Popen(["setpriv", "--inh-caps=-all", "--bounding-set=-all", "sleep", "120"])
    yield p.pid
    p.kill()
    p.wait()


def test_proc_root_of_a_host_process_is_out_of_reach(box, capless_host_process):
    tmp, prefix = box
    secret = tmp / "private" / "secret.txt"
    r = _run(prefix, _proc_roots_script(secret, capless_host_process) + "; ls /proc")
    assert r.returncode == 0, r.stderr
    assert MARKER not in r.stdout
    assert not list((tmp / "private").glob("written-*")), "a write through /proc/PID/root reached the host"
    pids = [n for n in r.stdout.split() if n.isdigit()]
    assert 0 < len(pids) <= 4, pids  # the sandbox's own processes only: bubblewrap's init, sh, ls


def test_control_without_a_pid_namespace_proc_root_is_the_hosts(box, capless_host_process):
    """The attack is real: the same loop without --unshare-pid reads the secret and writes beside it."""
    tmp, prefix = box
    secret = tmp / "private" / "secret.txt"
    r = _run(_without(prefix, "--unshare-pid"), _proc_roots_script(secret, capless_host_process))
    assert MARKER in r.stdout
    written = list((tmp / "private").glob("written-*"))
    assert written
    for w in written:
        w.unlink()


WRITES = ("touch {inputs}/new 2>/dev/null && echo wrote-input; touch /usr/phong-sandbox-probe 2>/dev/null && echo wrote-usr; "
          "mount -o remount,rw,bind {inputs} 2>/dev/null && touch {inputs}/after-remount 2>/dev/null && echo remounted; "
          "echo x > /tmp/phong-private-tmp-probe && echo wrote-tmp; touch {out}/result && echo wrote-out; "
          "echo x > {inputs}/../escaped 2>/dev/null && echo wrote-beside; cat {inputs}/scene.txt")


def test_writes_outside_the_out_folder_fail(box):
    tmp, prefix = box
    r = _run(prefix, WRITES.format(inputs=tmp / "inputs", out=tmp / "out"))
    lines = r.stdout.split("\n")
    assert "wrote-out" in lines and "an input" in lines and "wrote-tmp" in lines, r.stdout + r.stderr
    assert not {"wrote-input", "wrote-usr", "remounted"} & set(lines), r.stdout
    assert sorted(p.name for p in (tmp / "inputs").iterdir()) == ["scene.txt"]
    # /tmp and the folders around the binds are the sandbox's own (a tmpfs): nothing reaches the host
    assert not Path("/tmp/phong-private-tmp-probe").exists() and not (tmp / "escaped").exists()
    assert not Path("/usr/phong-sandbox-probe").exists()
    (tmp / "out" / "result").unlink()


def test_control_with_capabilities_a_remount_makes_inputs_writable(box):
    """Started as root, bubblewrap keeps every capability unless told otherwise: without
    --cap-drop ALL a remount turns the read-only inputs writable (here: a scratch folder)."""
    tmp, prefix = box
    if os.geteuid() != 0:
        pytest.fail("this machine runs the suite as root (the case the control is about)")
    r = _run(_without(prefix, "--cap-drop"), WRITES.format(inputs=tmp / "inputs", out=tmp / "out"))
    assert "remounted" in r.stdout.split("\n"), r.stdout + r.stderr
    (tmp / "inputs" / "after-remount").unlink()
    (tmp / "out" / "result").unlink(missing_ok=True)
    (tmp / "inputs" / "new").unlink(missing_ok=True)


def test_the_callers_environment_stays_outside(box):
    tmp, prefix = box
    env = {"PHONG_SECRET_TOKEN": MARKER, "AWS_SECRET_ACCESS_KEY": MARKER, "SSH_AUTH_SOCK": "/tmp/" + MARKER,
           "VK_ICD_FILENAMES": "/nonexistent/icd.json", "MESA_SHADER_CACHE_MAX_SIZE": "64M", "LC_ALL": "C.UTF-8"}
    r = _run(prefix, "env; cat /proc/self/environ | tr '\\0' '\\n'; cat /proc/1/environ | tr '\\0' '\\n'", **env)
    assert r.returncode == 0, r.stderr
    assert MARKER not in r.stdout
    seen = dict(line.split("=", 1) for line in r.stdout.splitlines() if "=" in line)
    # what the worker needs is there: the GPU driver choice, Mesa's and the locale's settings, its paths
    for k in ("VK_ICD_FILENAMES", "MESA_SHADER_CACHE_MAX_SIZE", "LC_ALL"):
        assert seen.get(k) == env[k], k
    assert seen["HOME"] == "/tmp" and seen["XDG_CACHE_HOME"] == str(tmp / "out" / "worker-cache")


def test_the_workers_are_started_with_that_prefix_and_environment(box, monkeypatch):
    """workers.launch (what PerFileWorker and PersistentWorker start) is sandbox.command's result."""
    tmp, prefix = box
    monkeypatch.setenv("PHONG_SECRET_TOKEN", MARKER)
    argv, env = workers.launch(None, "--serve", prefix=prefix, PHONG_WORKER_FD="7")
    assert argv[:len(prefix) - 1] == prefix[:-1] and "--clearenv" in argv and "--unshare-pid" in argv
    assert MARKER not in " ".join(argv) and MARKER not in " ".join(env.values())
    i = argv.index("--")
    sets = {argv[k + 1]: argv[k + 2] for k in range(i) if argv[k] == "--setenv"}
    assert sets["PHONG_WORKER_FD"] == "7" and argv[i + 1:i + 3] == [workers.sys.executable, str(workers.WORKER)]


def test_a_crash_in_the_batch_prefix_is_still_a_crash(box):
    """With a PID namespace bubblewrap runs as the sandbox's init: a worker killed by a signal must
    still come back as 128 + the signal (workers.crashed: retried), its own failure as itself."""
    tmp, prefix = box
    aborted, failed = _run(prefix, "kill -ABRT $$").returncode, _run(prefix, "exit 1").returncode
    assert (aborted, failed) == (134, 1)
    assert workers.crashed(aborted) and not workers.crashed(failed)


def _batch_without_a_working_bwrap(tmp_path, bwrap_script: str | None, *extra):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    if bwrap_script is not None:
        (bin_dir / "bwrap").write_text(bwrap_script)
        (bin_dir / "bwrap").chmod(0o755)
    env = {k: v for k, v in os.environ.items() if k != "PATH"}
    env["PATH"] = str(bin_dir)
    return subprocess.run([workers.sys.executable, str(ROOT / "scripts" / "batch.py"),
                           str(ROOT / "blend_scenes" / "01_ambient_only.blend"), "--out", str(tmp_path / "out"),
                           "--no-progress", *extra], capture_output=True, text=True, timeout=120, env=env)


def test_without_bubblewrap_the_batch_stops_in_one_line_unless_sandbox_off(tmp_path):
    for script, why in ((None, "bubblewrap is not installed"),
                        ("#!/bin/sh\necho 'bwrap: No permissions to create a new namespace' >&2\nexit 1\n",
                         "bubblewrap cannot make its namespaces here: bwrap: No permissions to create a new namespace")):
        for mode in ([], ["--sandbox", "auto"], ["--sandbox", "on"]):
            p = _batch_without_a_working_bwrap(tmp_path, script, *mode)
            lines = p.stderr.strip().splitlines()
            assert p.returncode == 2 and len(lines) == 1, p.stderr
            assert lines[0] == (f"error: the workers' sandbox cannot run here: {why}; {sandbox.HOW_TO_GET}, "
                                f"{sandbox.OFF_HINT}"), lines[0]
            assert not (tmp_path / "out" / "report.json").exists()
    assert sandbox.prefix("off", [tmp_path], tmp_path, tmp_path / "c", tmp_path) is None
