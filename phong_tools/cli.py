"""``phong``: the project's one command line, a subcommand per job.

    phong render SCENE.json -o OUT.png    render a scene file with the core (no Blender)
    phong validate SCENE.json             check a scene file and print a summary
    phong schema                          print the scene file's JSON Schema
    phong extract IN.blend -o SCENE       a .blend's scene as the core's scene file (bpy)
    phong batch [PATHS] --out DIR         compare the core with Blender on .blend files, HTML report
    phong merge SHARD... --out DIR        combine the outputs of batch shards into one report
    phong diff A/report.json B/report.json   what changed between two reports
    phong fit IN.blend                    fit the course's Phong parameters to a file's materials (bpy)
    phong scenes [--only NAMES]           build the scene library blend_scenes/ (bpy)
    phong demo                            the batch on blend_scenes/ (what `make demo` runs)
    phong bench                           the core's speed benchmark (docs/benchmarks.md)
    phong addon                           build the add-on's zip files (dist/)

``phong COMMAND --help`` gives each one's options. The scripts in scripts/ run the same code
(``blender -b --python scripts/batch.py -- ...`` inside a real Blender). This is the front door
above the product and its rigs: the only module allowed to name both.
"""

from __future__ import annotations

import sys
from importlib import import_module

from phong_core import cli as core_cli

# command -> (module, function, the arguments put before the user's, one line of help)
COMMANDS = {
    "render": ("phong_core.cli", "main", ["render"], "render a scene file with the core (no Blender)"),
    "validate": ("phong_core.cli", "main", ["validate"], "check a scene file and print a summary"),
    "schema": ("phong_core.cli", "main", ["schema"], "print the scene file's JSON Schema"),
    "extract": ("phong_tools.extract", "main", [], "a .blend's scene as the core's scene file (bpy)"),
    "batch": ("phong_tools.batch.cli", "main", [], "compare the core with Blender on .blend files"),
    "merge": ("phong_tools.batch.cli", "main", ["merge"], "combine batch shard outputs into one report"),
    "diff": ("phong_tools.batch.diff", "main", [], "what changed between two batch reports"),
    "fit": ("phong_tools.fit", "main", [], "fit Phong parameters to a .blend's materials (bpy)"),
    "scenes": ("phong_tools.scenes.cli", "main", [], "build the scene library blend_scenes/ (bpy)"),
    "demo": ("phong_tools.demo", "main", [], "the batch on blend_scenes/ (make demo)"),
    "bench": ("phong_tools.bench.speed", "main", [], "the core's speed benchmark"),
    "addon": ("phong_tools.packaging.addon_build", "main", [], "build the add-on's zip files"),
}


def usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: phong COMMAND [options]   (phong COMMAND --help for its options)", "", "commands:"]
    lines += [f"  {name:<{width}}  {entry[3]}" for name, entry in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    if argv[0] == "--version":
        return core_cli.main(["--version"])
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"error: unknown command '{name}' (one of: {', '.join(COMMANDS)})", file=sys.stderr)
        return 2
    module, function, before, _help = COMMANDS[name]
    # phong_core's own subcommands keep their parser: its program name is "phong", so theirs
    # read "phong render"; every other entry point shows "phong NAME".
    core_cli.PROG.append("phong" if module == "phong_core.cli" else f"phong {name}")
    try:
        entry = getattr(import_module(module), function)
        return entry([*before, *rest])
    finally:
        core_cli.PROG.pop()


if __name__ == "__main__":
    raise SystemExit(main())
