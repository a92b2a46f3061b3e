"""``phong fit FILE.blend``: fit the course's Phong parameters to a .blend's own materials.

Each material of the file is rendered by Blender on a probe sphere (the add-on's Fit Phong to
Blender: phong_compare.probes, the isolating configuration) and Ka, Kd, Ks, n (and Ke) are fitted
to those renders. Prints one line per material (the fitted values, the probe's ΔE2000 of the
default mapping and of the fit) and writes them as JSON with ``--out``. Needs the bpy module
(or ``blender -b --python scripts/...``); the file is opened with scripts disabled and its
references to other files checked as the batch does.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from phong_core.cli import prog


FIELDS = (("ambient", "Ka"), ("diffuse", "Kd"), ("specular", "Ks"), ("shininess", "n"), ("emission", "Ke"))


def _fmt(v) -> str:
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(f"{float(x):.3g}" for x in v) + ")"
    return f"{float(v):.4g}" if isinstance(v, (int, float)) else str(v)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=prog("phong fit"), description=__doc__.split("\n\n")[0])
    ap.add_argument("blend", help="the .blend file")
    ap.add_argument("--engine", choices=("cycles", "eevee"), default="cycles", help="the engine fitted to")
    ap.add_argument("--scene", help="scene name (default: the file's active scene)")
    ap.add_argument("--fit", choices=("opengl", "free"), default="opengl",
                    help="the ranges: opengl (default: Ka, Kd, Ks, Ke in [0, 1], n in [0, 128]) or free "
                         "(non-negative, n up to 1e5)")
    ap.add_argument("--out", help="write the fitted values as JSON here")
    ap.add_argument("--allow-dir", action="append", default=[], metavar="DIR",
                    help="a folder the .blend may read from besides its own")
    ap.add_argument("--no-file-guard", action="store_true", help="do not check the files the .blend reads")
    args = ap.parse_args(argv)
    try:
        import bpy  # noqa: F401, PLC0415
    except ImportError:
        print("error: phong fit needs the bpy module (pip install bpy, Python 3.13) or a Blender", file=sys.stderr)
        return 2
    from phong_compare import pipeline, probes  # noqa: PLC0415
    from phong_compare.core import module  # noqa: PLC0415

    allowed = None if args.no_file_guard else [os.path.dirname(os.path.abspath(args.blend)), *args.allow_dir]
    try:
        bl_scene = pipeline.open_blend(args.blend, args.scene, allowed=allowed)
        core_scene, _skipped = pipeline.extract(bl_scene, mapping_only=True)
        if not core_scene.materials:
            raise pipeline.ExtractionError(f"{args.blend}: no material to fit")
        fits = probes.fit_scene_materials(bl_scene, core_scene, args.engine, core_scene.shading.specular,
                                          ranges=args.fit)
    except (pipeline.ExtractionError, pipeline.external.ExternalFileError, OSError, ValueError, RuntimeError) as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 1
    for name, entry in fits.items():
        shown = ", ".join(f"{label} {_fmt(entry[key])}" for key, label in FIELDS if key in entry)
        err = entry.get("error") or {}
        e_text = ""
        if "p95" in (err.get("default") or {}) and "p95" in (err.get("fitted") or {}):
            e_text = f"; probe ΔE2000 p95 {err['default']['p95']:.3g} (default mapping) -> {err['fitted']['p95']:.3g}"
        if entry.get("degenerate"):
            e_text += f"; the fit is degenerate ({entry['degenerate']}): the default mapping's values"
        print(f"{name}: {shown}{e_text}")
    if args.out:
        module("files").write_text(args.out, json.dumps(fits, indent=1))
        print(f"wrote {args.out}")
    return 0
