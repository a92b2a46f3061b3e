"""The batch worker process: one task file in, worker.json out (scripts/blender_worker.py).

The Blender work itself is ``phong_compare.pipeline.run_task``; this module reads the task,
turns any failure into the scene's one-line error, writes worker.json atomically and leaves
with its own status (inside a real Blender, ``os._exit``: Blender would otherwise go on).
"""

from __future__ import annotations

import json
import os
import sys
import traceback
from pathlib import Path

from phong_core.files import write_text


def _args() -> list[str]:
    argv = sys.argv
    return argv[argv.index("--") + 1:] if "--" in argv else argv[1:]


def run(args: list[str]) -> int:
    if len(args) != 1:
        print("usage: blender_worker.py TASK.json", file=sys.stderr)
        return 2
    task = json.loads(Path(args[0]).read_text())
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


def main() -> None:
    code = run(_args())
    sys.stdout.flush()
    sys.stderr.flush()
    if "bpy" in sys.modules and getattr(sys.modules["bpy"].app, "binary_path", ""):
        os._exit(code)  # inside a real Blender: leave with our status
    raise SystemExit(code)
