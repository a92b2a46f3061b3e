"""Generate the scene library blend_scenes/: one compressed .blend per scene, thumbnails, README.

    python scripts/make_scenes.py --blender /usr/bin/blender   files saved by that Blender (3.4:
                                                               they then open in 3.4 and 5.x)
    python scripts/make_scenes.py                              files saved by the bpy module (5.3)
    blender -b --factory-startup -P scripts/make_scenes.py -- [options]
    options: --out DIR (default blend_scenes)  --only NAME[,NAME...]  --no-thumbs
             --thumbs-only (re-extract the files in DIR: thumbnails and README)  --list

Files are saved into a staging folder inside --out first; each replaces the file in --out only
when its extracted content changed (publish.py). --no-thumbs saves straight into --out, with
the bpy module or with the --blender executable. Thumbnails need the project's Python (numpy,
OpenImageIO, the bpy module): inside a real Blender the script saves the .blend files and then
runs that step with $PHONG_PYTHON or .venv/bin/python.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from phong_core.cli import prog  # the name --help shows (phong <command> or the script)
from .builder import blender_version, generate
from .publish import thumbs_and_readme
from .registry import SCENES

ROOT = Path(__file__).resolve().parents[2]  # the checkout
ENTRY = ROOT / "scripts" / "make_scenes.py"  # what a real Blender runs with -P
DEFAULT_OUT = ROOT / "blend_scenes"


def parse_args(argv):
    ap = argparse.ArgumentParser(prog=prog("scripts/make_scenes.py"), description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default blend_scenes/)")
    ap.add_argument("--only", default="", help="comma list of scene names (default: all)")
    ap.add_argument("--blender", default=None, help="save the files with this Blender executable (e.g. 3.4)")
    ap.add_argument("--no-thumbs", action="store_true", help="only the .blend files")
    ap.add_argument("--thumbs-only", action="store_true", help="only thumbnails and README from existing files")
    ap.add_argument("--list", action="store_true", help="list the scenes and exit")
    ap.add_argument("--staged", default=None, help=argparse.SUPPRESS)  # internal: files to publish
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    known = {s.name: s for s in SCENES}
    unknown = [n for n in names if n not in known]
    if unknown:
        ap.error(f"unknown scene {unknown[0]!r} (known: {', '.join(known)})")
    args.specs = [known[n] for n in names] if names else list(SCENES)
    if args.no_thumbs and args.thumbs_only:
        ap.error("--no-thumbs and --thumbs-only exclude each other")
    if args.blender and not (Path(args.blender).exists() or shutil.which(args.blender)):
        ap.error(f"--blender {args.blender!r} not found")
    return args


def in_real_blender() -> bool:
    """True inside a Blender executable, False under the bpy module or without bpy."""
    try:
        import bpy  # noqa: PLC0415
    except ImportError:
        return False
    return bool(getattr(bpy.app, "binary_path", ""))


def _child_env() -> dict:
    """This environment without what the bpy module set for itself (its OCIO config and
    MaterialX paths would break another Blender's start)."""
    env = dict(os.environ)
    for k in ("OCIO", "MATERIALX_SEARCH_PATH", "PXR_MTLX_STDLIB_SEARCH_PATHS"):
        if "bpy" in env.get(k, ""):
            env.pop(k)
    return env


def _project_python() -> str:
    return os.environ.get("PHONG_PYTHON") or str(ROOT / ".venv" / "bin" / "python")


def save_files(args, folder: Path, only: list[str]) -> int:
    """Save the .blend files of ``args.specs`` into ``folder``: with the --blender executable
    (a child running this entry point with --no-thumbs) or with the bpy of this process."""
    if not args.blender:
        print(f"saving with Blender {'.'.join(map(str, blender_version()))}", flush=True)
        generate(args.specs, folder)
        return 0
    cmd = [args.blender, "-b", "--factory-startup", "--python-exit-code", "1", "-P", str(ENTRY),
           "--", "--out", str(folder), "--no-thumbs", *only]
    print(f"saving with {args.blender}", flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True, env=_child_env())
    print("\n".join(ln for ln in r.stdout.splitlines() if ln.startswith(("  ", "saving", "error"))))
    if r.returncode != 0:
        err = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()][-3:]
        print(f"error: {args.blender} failed (status {r.returncode}): {' | '.join(err)}", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line; ``argv`` None: this process's arguments (after ``--`` in a real Blender)."""
    real = in_real_blender()
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if (real and "--" in sys.argv) else ([] if real else sys.argv[1:])
    args = parse_args(argv)
    if args.list:
        for s in SCENES:
            print(f"{s.name:34s} {s.title}")
        return 0
    out = Path(args.out).resolve()
    only = ["--only", ",".join(s.name for s in args.specs)] if len(args.specs) != len(SCENES) else []
    if args.thumbs_only:
        thumbs_and_readme(args.specs, out, Path(args.staged) if args.staged else None)
        return 0
    if args.no_thumbs:  # straight into --out (the --blender child, tests)
        return save_files(args, out, only)
    out.mkdir(parents=True, exist_ok=True)
    staged = Path(tempfile.mkdtemp(prefix=".staging-", dir=out))
    try:
        code = save_files(args, staged, only)
        if code != 0:
            return code
        if not real:
            thumbs_and_readme(args.specs, out, staged)
            return 0
        # Inside a real Blender: thumbnails need the project's Python (OpenImageIO, the bpy module).
        py = _project_python()
        if not Path(py).exists():
            for spec in args.specs:  # finished files, renamed within --out
                os.replace(staged / f"{spec.name}.blend", out / f"{spec.name}.blend")
            print(f"note: no project Python at {py}: run `python scripts/make_scenes.py --thumbs-only` "
                  "for thumbnails and README", file=sys.stderr)
            return 0
        return subprocess.run([py, str(ENTRY), "--out", str(out), "--thumbs-only",
                               "--staged", str(staged), *only], env=_child_env()).returncode
    finally:
        shutil.rmtree(staged, ignore_errors=True)


def run(argv: list[str] | None = None) -> None:
    """``main``, then leave the process with its status: an error message of a SystemExit goes to
    stderr with status 1; a real Blender is left with ``os._exit`` (it would otherwise go on, or
    crash on quit)."""
    try:
        code = main(argv)
    except SystemExit as e:
        if isinstance(e.code, str):
            print(e.code, file=sys.stderr)
            code = 1
        else:
            code = e.code or 0
    sys.stdout.flush()
    sys.stderr.flush()
    if in_real_blender():
        os._exit(code)
    raise SystemExit(code)
