"""`make demo`: the project's main job on the bundled scenes.

Runs the batch comparison (scripts/batch.py) over blend_scenes/ with the bpy module as the
embedded Blender (Cycles and EEVEE, every shading mode, one Blender process per CPU) and
prints where the report is. Without scenes in blend_scenes/ it renders the core's built-in
example scene in each shading mode instead.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from phong_core.cli import prog  # the name --help shows (phong demo or the script)

ROOT = Path(__file__).resolve().parents[1]


def core_only(out: Path) -> int:
    """The README's course scene (phong_tools.scenes.example) in each shading mode, EXR and PNG."""
    from phong_core import render  # noqa: PLC0415
    from phong_core.imageio import write_exr, write_png  # noqa: PLC0415
    from phong_tools.scenes.example import course_scene  # noqa: PLC0415

    out.mkdir(parents=True, exist_ok=True)
    for mode in ("flat", "gouraud", "phong"):
        r = render(course_scene(mode), spp=4)
        write_exr(out / f"course_{mode}.exr", r.rgba)
        write_png(out / f"course_{mode}.png", r.rgba)
        print(f"{mode:8s} {r.seconds:6.2f} s  -> {out / f'course_{mode}.png'}")
    print(f"core renders are in {out}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=prog("scripts/demo.py"), description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "demo")
    ap.add_argument("--engines", default="cycles,eevee",
                    help="the batch's engines (default cycles,eevee; --engines cycles: the demo without EEVEE)")
    args = ap.parse_args(argv)
    blends = sorted((ROOT / "blend_scenes").glob("*.blend"))
    batch = ROOT / "scripts" / "batch.py"
    if blends and batch.exists():
        jobs = str(max(1, min(4, len(os.sched_getaffinity(0)))))
        return subprocess.call([sys.executable, str(batch), str(ROOT / "blend_scenes"), "--out", str(args.out),
                                "--engines", args.engines, "--against", "nodes,native", "--jobs", jobs])
    return core_only(args.out)
