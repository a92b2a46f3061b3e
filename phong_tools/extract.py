"""Extract a .blend scene into a core scene file (SCENE.json + SCENE.npz): scripts/extract_scene.py.

With the bpy module (Python 3.13 venv):
    python scripts/extract_scene.py IN.blend -o SCENE [--scene NAME] [--shading MODE]
With a real Blender (e.g. Debian's 3.4.1; keep --disable-autoexec so no script stored in the
file runs):
    blender -b --disable-autoexec IN.blend -P scripts/extract_scene.py -- -o SCENE
    blender -b --disable-autoexec -P scripts/extract_scene.py -- IN.blend -o SCENE

IN.blend given as an argument is opened with scripts disabled (``phong_compare.pipeline.extract_file``); without it
the file Blender loaded is used. Prints what was skipped and why. On error: one line on
stderr, exit status 1, nothing written.
"""

from __future__ import annotations

import argparse
import os
import sys

from phong_core.cli import prog  # the name --help shows (phong <command> or the script)


def _in_blender() -> bool:
    """True inside a Blender executable (arguments for us come after '--')."""
    import bpy

    exe = os.path.basename(bpy.app.binary_path or "").lower()
    return exe.startswith("blender") and not exe.startswith("python")


def main(argv=None) -> int:
    import bpy

    inside = _in_blender()
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else ([] if inside else sys.argv[1:])
    ap = argparse.ArgumentParser(prog=prog("scripts/extract_scene.py"), description=__doc__.split("\n\n")[0])
    ap.add_argument("blend", nargs="?", help="the .blend file (default inside Blender: the loaded file)")
    ap.add_argument("-o", "--output", required=True, help="output scene path (writes OUTPUT.json and OUTPUT.npz)")
    ap.add_argument("--scene", help="scene name (default: the file's active scene)")
    ap.add_argument("--shading", choices=("flat", "gouraud", "phong"), help="override the scene's shading mode")
    ap.add_argument("--allow-dir", action="append", default=[], metavar="DIR",
                    help="a folder (any path prefix, existing here or not) IN.blend may read from besides the one it "
                         "was named in and Blender's own installation (libraries, images, import nodes); any other "
                         "existing file it reads is refused before Blender evaluates it, all of them listed at once; "
                         "a file it names that does not exist is a note")
    ap.add_argument("--no-file-guard", action="store_true",
                    help="let IN.blend read files anywhere (no check before Blender evaluates it): only for your own files")
    ap.add_argument("--frame-camera", action="store_true",
                    help="a scene with no active camera (refused by default, as Blender refuses to render it) gets "
                         "one, in memory (the file is not saved): a 50 mm perspective camera looking from Blender's "
                         "default camera direction at the visible objects' bounding box, fitting it in the view; "
                         "a note says so, with the camera's name. A scene with an active camera is unchanged")
    args = ap.parse_args(argv)
    for d in args.allow_dir:
        if not d.strip() or "\0" in d:
            ap.error(f"--allow-dir {d!r}: not a path")

    from phong_compare import pipeline
    from phong_compare.core import module

    ExtractionError = pipeline.ExtractionError
    scenefile = module("scenefile")
    printable = module("paths").printable
    notes: list = []
    try:
        if args.blend:
            allowed = None if args.no_file_guard else pipeline.external.allowed_folders(args.blend, args.allow_dir)
            scene, skipped = pipeline.extract_file(args.blend, scene=args.scene, shading=args.shading, allowed=allowed,
                                                   notes=notes, frame_camera=args.frame_camera)
        else:
            if not inside:
                raise ExtractionError("give the .blend file to extract")
            if not bpy.data.filepath:
                raise ExtractionError("no .blend file loaded: give one (blender -b IN.blend -P ... or after '--')")
            prefs = bpy.context.preferences.filepaths
            if getattr(prefs, "use_scripts_auto_execute", False) and "--disable-autoexec" not in sys.argv:
                print("warning: auto-run of Python scripts is enabled; pass --disable-autoexec so that "
                      "scripts stored in the .blend never run", file=sys.stderr)
            bl_scene = bpy.data.scenes.get(args.scene) if args.scene else bpy.context.scene
            if bl_scene is None:
                raise ExtractionError(f"no scene named '{args.scene}'")
            framed = pipeline.framing.camera_for_run(bl_scene, args.frame_camera)  # in memory: never saved
            if framed is not None:
                notes.append(framed)
            scene, skipped = pipeline.extract(bl_scene, shading=args.shading)
            from dataclasses import replace
            scene = replace(scene, name=os.path.splitext(os.path.basename(bpy.data.filepath))[0])
        path = scenefile.save_scene(scene, args.output)
    except (ExtractionError, pipeline.external.ExternalFileError, scenefile.SceneError, OSError) as e:
        print(f"error: {printable(e)}", file=sys.stderr)
        return 1
    except RuntimeError as e:  # an operator Blender refused (bpy raises RuntimeError "Error: ...")
        reason = " ".join(str(e).split()).removeprefix("Error:").strip()
        hint = " (its size, resolution x percentage, rounds to 0 pixels)" if "too small" in reason else ""
        print(f"error: {printable(args.blend or bpy.data.filepath)}: Blender cannot render the scene: {reason}{hint}",
              file=sys.stderr)
        return 1
    for name, reason in notes:
        print(f"note: {name}: {reason}")
    for name, reason in skipped:
        print(f"skipped: {printable(name)}: {printable(reason)}")
    tris = sum(m.triangle_count for m in scene.meshes)
    print(f"wrote {path}: {len(scene.meshes)} meshes, {tris} triangles, {len(scene.materials)} materials, "
          f"{len(scene.lights)} lights, {scene.render.width}x{scene.render.height}, {scene.color_space}")
    return 0


def run() -> None:
    """The script's exit: inside a Blender executable sys.exit() is ignored in a -P script, so
    a failure leaves through os._exit with its status."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    if code:
        os._exit(code)
