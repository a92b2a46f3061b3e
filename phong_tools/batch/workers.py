"""Blender worker processes for the batch: persistent (the default) or one per file.

``PersistentWorker`` keeps one Blender process (scripts/blender_worker.py --serve) for file after
file: it sends a task path on the worker's stdin and waits, with the batch's --timeout, for the
worker's line on a pipe of their own (the worker's stdout and stderr are Blender's chatter, kept
in each task's blender.log). A worker that dies (a signal: EEVEE on a software GL driver now and
then) or runs out of time is killed and replaced for the next attempt or file; after
``max_files`` tasks, or above ``max_rss`` bytes resident, it is retired and a fresh one starts.
``PerFileWorker`` starts a new process per file (--worker-per-file), as the batch did before.

Both return a ``Outcome`` per task: whether worker.json was written, the exit status or signal,
the tail of the output, and the seconds Blender took to start (``start_seconds``: charged to the
task that waited for it; 0 when a running worker took the task).
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from phong_core.paths import printable

from . import sandbox

ROOT = Path(__file__).resolve().parents[2]


def _load_gpu_backend():
    """addon/phong_compare/gpu_backend.py by its path: the package's __init__ imports bpy."""
    import importlib.util  # noqa: PLC0415

    spec = importlib.util.spec_from_file_location("phong_gpu_backend", ROOT / "addon" / "phong_compare" / "gpu_backend.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


gpu_backend = _load_gpu_backend()  # the backend choice for the workers (no bpy)

WORKER = ROOT / "scripts" / "blender_worker.py"


@dataclass
class Outcome:
    written: bool  # worker.json exists
    returncode: int | None  # None: the worker is still alive (persistent); < 0: killed by a signal
    tail: str  # the last lines Blender printed (for the error message)
    start_seconds: float = 0.0
    timed_out: bool = False


def crashed(returncode: int | None) -> bool:
    """Whether a worker's exit status means it died of a signal (a crash worth retrying, e.g. in
    EEVEE's GL driver): negative from subprocess, or 128 + the signal's number where a sandbox
    (bubblewrap) or a shell stands between the batch and Blender. The worker's own failures exit
    with 1."""
    return returncode is not None and (returncode < 0 or returncode > 128)


def worker_env(backend: str | None = None, **extra) -> dict:
    """The environment for a worker: without an OCIO variable pointing into another Blender's data
    (bpy sets one when imported; a different Blender cannot read it); ``backend`` ('opengl' or
    'vulkan'): the GPU backend it gets (phong_compare/gpu_backend.py; None: this process's);
    ``extra`` added."""
    env = dict(os.environ) if backend is None else gpu_backend.env_for(backend)
    env.update(extra)
    if "bpy" in env.get("OCIO", "") or "blender" in env.get("OCIO", "").lower():
        env.pop("OCIO")
    return env


def worker_command(blender: str | None, *args: str, prefix=None) -> list[str]:
    """The worker's command line; ``prefix``: a sandbox's (sandbox.prefix) in front of it."""
    return launch(blender, *args, prefix=prefix)[0]


def launch(blender: str | None, *args: str, prefix=None, backend: str | None = None,
           **extra_env) -> tuple[list[str], dict]:
    """(argv, env) that start a worker: in the sandbox ``prefix`` (sandbox.command: the environment
    cleared inside, only what the worker needs set) or as it is (prefix None)."""
    if blender:
        cmd = [blender, "-b", "--factory-startup", "--disable-autoexec", "--python-exit-code", "1",
               "-P", str(WORKER), "--", *args]
    else:
        cmd = [sys.executable, str(WORKER), *args]
    return sandbox.command(prefix, worker_env(backend, **extra_env), cmd)


def _die_with_parent() -> None:
    """preexec_fn: the worker gets SIGKILL if the batch dies (Linux prctl PR_SET_PDEATHSIG), so a
    killed batch leaves no orphan still writing into its temporary folder."""
    try:
        import ctypes  # noqa: PLC0415

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
    except (OSError, AttributeError):
        pass


def _preexec():
    return _die_with_parent if sys.platform.startswith("linux") else None


def _tail(path: Path, lines: int = 3) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()[-lines:]
    except OSError:
        return ""
    return printable(" | ".join(text))


class PerFileWorker:
    """A new Blender process for each task."""

    def __init__(self, blender: str | None, timeout: float, prefix=None, backend: str = "auto"):
        self.blender, self.timeout, self.prefix = blender, timeout, prefix
        self.backend, self.backend_reason = gpu_backend.choose(backend)
        self.started = 0  # processes started
        self.proc: subprocess.Popen | None = None

    def run(self, task_path: Path) -> Outcome:
        log = task_path.with_name("blender.log")
        self.started += 1
        t0 = time.perf_counter()
        with open(log, "ab") as out:
            argv, env = launch(self.blender, str(task_path), prefix=self.prefix, backend=self.backend)
            self.proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, cwd=ROOT, env=env,
                                         preexec_fn=_preexec())
            try:
                returncode = self.proc.wait(timeout=self.timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                return Outcome(False, None, _tail(log), timed_out=True)
            finally:
                if self.proc.poll() is not None:
                    self.proc = None
        wall = time.perf_counter() - t0
        written = task_path.with_name("worker.json").exists()
        start = 0.0
        if written:  # the process's own time outside run_task: start-up and teardown
            try:
                inner = json.loads(task_path.with_name("worker.json").read_text()).get("seconds") or 0.0
                start = max(0.0, wall - float(inner))
            except (OSError, ValueError):
                pass
        return Outcome(written, returncode, _tail(log), start_seconds=start)

    def close(self) -> None:
        pass

    def fall_back_to_opengl(self) -> bool:
        """After a crash on Vulkan: the next process runs on OpenGL (True if that is a change)."""
        if self.backend == "opengl":
            return False
        self.backend, self.backend_reason = "opengl", "opengl (after a crash on Vulkan)"
        return True

    def kill(self) -> None:
        """Kill the running process, if any (the batch is interrupted)."""
        proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.kill()


class PersistentWorker:
    """One long-lived Blender process handling task after task."""

    def __init__(self, blender: str | None, timeout: float, max_files: int = 25, max_rss: int = 6 << 30,
                 prefix=None, backend: str = "auto"):
        self.blender, self.timeout, self.max_files, self.max_rss = blender, timeout, max_files, max_rss
        self.backend, self.backend_reason = gpu_backend.choose(backend)
        self.prefix = prefix
        self.proc: subprocess.Popen | None = None
        self.channel = None
        self.files = 0
        self.started = 0  # processes started (1 + restarts and recycles)
        self.log = None

    # ------------------------------------------------------------------ process
    def _start(self, log: Path) -> float:
        r, w = os.pipe()
        argv, env = launch(self.blender, "--serve", prefix=self.prefix, backend=self.backend, PHONG_WORKER_FD=str(w))
        self.log = open(log, "ab")
        t0 = time.perf_counter()
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE,
                                     stdout=self.log,
                                     stderr=subprocess.STDOUT, cwd=ROOT, env=env, pass_fds=(w,),
                                     preexec_fn=_preexec())
        os.close(w)
        self.channel = os.fdopen(r, "rb", buffering=0)
        self.files = 0
        self.started += 1
        msg = self._read(self.timeout)
        if msg is None or "ready" not in msg:
            self._kill()
            raise RuntimeError("the Blender worker did not start" + (f": {_tail(log)}" if _tail(log) else ""))
        return time.perf_counter() - t0

    def _read(self, timeout: float):
        """The worker's next JSON line, or None when it died or ``timeout`` passed ('timeout')."""
        buf = b""
        deadline = time.monotonic() + timeout
        while not buf.endswith(b"\n"):
            left = deadline - time.monotonic()
            if left <= 0:
                return "timeout"
            ready, _, _ = select.select([self.channel], [], [], min(left, 1.0))
            if not ready:
                continue
            chunk = self.channel.read(65536)
            if not chunk:
                return None  # the worker's end of the pipe closed: it died
            buf += chunk
        return json.loads(buf.decode())

    def _kill(self) -> int | None:
        code = None
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGKILL)
            code = self.proc.wait()
        for f in (self.channel, self.log):
            if f is not None:
                f.close()
        self.proc = self.channel = self.log = None
        return code

    def fall_back_to_opengl(self) -> bool:
        """After a crash on Vulkan: the next process runs on OpenGL (True if that is a change)."""
        if self.backend == "opengl":
            return False
        self._kill()
        self.backend, self.backend_reason = "opengl", "opengl (after a crash on Vulkan)"
        return True

    def kill(self) -> None:
        """Kill the process now (the batch is interrupted); the task it was on ends as a crash."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()

    def close(self) -> None:
        """Let the worker leave (end of its stdin), or kill it."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                pass
        self._kill()

    # ------------------------------------------------------------------ tasks
    def run(self, task_path: Path) -> Outcome:
        log = task_path.with_name("blender.log")
        start = 0.0
        if self.proc is None or self.proc.poll() is not None:
            self._kill()
            try:
                start = self._start(log)
            except RuntimeError as e:
                return Outcome(False, -1, str(e))
        try:
            self.proc.stdin.write((str(task_path) + "\n").encode())
            self.proc.stdin.flush()
        except OSError:
            code = self._kill()
            return Outcome(False, code, _tail(log), start_seconds=start)
        msg = self._read(self.timeout)
        if msg == "timeout":
            self._kill()
            return Outcome(False, None, _tail(log), start_seconds=start, timed_out=True)
        if msg is None:  # died during the task
            code = self._kill()
            return Outcome(task_path.with_name("worker.json").exists(), code if code is not None else -1,
                           _tail(log), start_seconds=start)
        self.files += 1
        if msg.get("code") == 3 or self.files >= self.max_files or msg.get("rss", 0) > self.max_rss:
            self.close()  # recycled: the next task starts a fresh process
        written = task_path.with_name("worker.json").exists()
        return Outcome(written, 0 if written else msg.get("code", 1), _tail(log), start_seconds=start)
