"""The batch worker process: task files in, worker.json files out (scripts/blender_worker.py).

Two ways to run, under the bpy module or a real Blender:

    blender_worker.py TASK.json      one task, then exit (``--worker-per-file``)
    blender_worker.py --serve        a persistent worker: task paths, one per line, on stdin

The Blender work itself is ``phong_compare.pipeline.run_task``; this module reads the task,
turns any failure into the scene's one-line error and writes worker.json atomically.

A persistent worker handles file after file in one process, so Blender starts once and EEVEE
compiles its shaders once: for each task it sends Blender's own output to the task's folder
(``blender.log``), runs it, resets Blender to an empty file (nothing of one file reaches the
next) and reports on the file descriptor named by ``PHONG_WORKER_FD``, one JSON line per
event: ``{"ready": ...}`` once started, then ``{"done": TASK, "rss": bytes}`` per task (the
batch recycles a worker above its memory bound or after K files). On stdin's end it exits.
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback
from pathlib import Path

from phong_core.files import write_text


def _args() -> list[str]:
    argv = sys.argv
    return argv[argv.index("--") + 1:] if "--" in argv else argv[1:]


def run(task_path: str) -> int:
    """Run one task file; 0 when worker.json was written (even if runs failed)."""
    task = json.loads(Path(task_path).read_text())
    out = Path(task["out"])
    if not out.is_dir():  # the batch made it; if it is gone, so is the batch
        print(f"error: output folder {out} does not exist", file=sys.stderr)
        return 1
    try:
        from phong_compare import pipeline  # noqa: PLC0415 - needs Blender

        result = pipeline.run_task(task)
    except Exception as e:  # noqa: BLE001 - reported as the scene's error
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        result = {"ok": False, "error": f"{type(e).__name__}: {msg}", "traceback": traceback.format_exc()}
    write_text(out / "worker.json", json.dumps(result, indent=1))
    return 0


def resident_bytes() -> int:
    """The process's resident memory now (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


class _Redirect:
    """Point this process's stdout and stderr (the C level too: Blender prints there) at a file."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self.saved = os.dup(1), os.dup(2)
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
        return self

    def __exit__(self, *exc):
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(self.saved[0], 1)
        os.dup2(self.saved[1], 2)
        for fd in self.saved:
            os.close(fd)
        return False


def reset_blender() -> None:
    """An empty file: no datablock, setting or handler of one task survives into the next."""
    import bpy  # noqa: PLC0415

    bpy.ops.wm.read_factory_settings(use_empty=True)


def serve(channel_fd: int) -> int:
    channel = os.fdopen(channel_fd, "w", buffering=1)
    t0 = time.perf_counter()
    import bpy  # noqa: F401, PLC0415 - Blender's start-up is the cost this worker pays once

    import phong_compare.pipeline  # noqa: F401, PLC0415

    channel.write(json.dumps({"ready": time.perf_counter() - t0, "pid": os.getpid()}) + "\n")
    for line in sys.stdin:
        task_path = line.strip()
        if not task_path:
            break
        log = Path(task_path).with_name("blender.log")
        with _Redirect(log):
            code = run(task_path)
            try:
                reset_blender()
            except Exception:  # noqa: BLE001 - a worker that cannot reset is retired
                traceback.print_exc()
                code = 3
        channel.write(json.dumps({"done": task_path, "code": code, "rss": resident_bytes()}) + "\n")
        if code == 3:
            break
    channel.close()
    return 0


def main() -> None:
    args = _args()
    if args == ["--serve"]:
        fd = os.environ.get("PHONG_WORKER_FD")
        if not fd or not fd.isdigit():
            print("error: --serve needs PHONG_WORKER_FD (the batch starts persistent workers itself)", file=sys.stderr)
            code = 2
        else:
            code = serve(int(fd))
    elif len(args) == 1 and not args[0].startswith("-"):
        code = run(args[0])
    else:
        print("usage: blender_worker.py TASK.json | --serve", file=sys.stderr)
        code = 2
    sys.stdout.flush()
    sys.stderr.flush()
    # Leave without the interpreter's teardown: inside a real Blender sys.exit() would not end
    # the process, and with the bpy module the teardown has crashed (SIGSEGV) after all the work
    # was written. The status must be ours.
    os._exit(code)
