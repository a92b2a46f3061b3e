"""Run inside a real Blender (``blender -b --factory-startup -P tests/support/blender_child.py -- CMD ...``)
by tests/blender/test_blender_cli.py. Prints one JSON line prefixed 'RESULT ' and exits 0, or prints
'error: ...' and exits 1.

    make BLEND MARKER_DIR      the parity scene (point light, fog) plus a registered text block and
                               a Python driver that would write files into MARKER_DIR if run; saved
    render BLEND MODE OUT.exr  open BLEND with scripts disabled, build the Phong nodes, render Cycles
    parity OUT_DIR             the per-pixel Phong parity cases (tests/blender/test_blender_parity.py's
                               scenes, every light type, fog off and on): for each, the extracted
                               core scene (OUT_DIR/<case>.json) and Cycles' render (<case>.exr)
    eevee OUT_DIR              EEVEE's parity cases for a point and a spot light (per-pixel Phong,
                               no fog; phong_tools.oracles.parity.run_case): their statistics and the GPU
                               backend and renderer this process ran on; EEVEE's image and the
                               explained core's in OUT_DIR (<light>_blender.npy, <light>_explained.npy)
"""

import os, runpy  # noqa: E401 - the project's bootstrap (scripts/blender_bootstrap.py)
runpy.run_path(os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "scripts",
                            "blender_bootstrap.py"))

import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402


def make(blend, marker_dir):
    import bpy

    from phong_tools.oracles import blender_scenes as bs

    bs.parity_scene("point", fog=True)
    text = bpy.data.texts.new("autorun.py")
    text.write(f"open({os.path.join(marker_dir, 'text_block_ran')!r}, 'w').write('1')\n")
    text.use_module = True
    fc = bpy.data.objects["Sphere"].driver_add("location", 2)
    fc.driver.type = "SCRIPTED"
    fc.driver.expression = f"len(open({os.path.join(marker_dir, 'driver_ran')!r}, 'w').write('1')) * 0 + 0.2"
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    return {"blender": bpy.app.version_string}


def render(blend, mode, out):
    import bpy

    from phong_compare import pipeline

    core_scene, skipped = pipeline.extract_file(blend, shading=mode)
    with pipeline.phong_setup(bpy.context.scene, core_scene, mode) as report:
        rgba, seconds = pipeline.render(bpy.context.scene, "CYCLES", out)
    return {"blender": bpy.app.version_string, "seconds": seconds, "shape": list(rgba.shape),
            "groups": report.node_groups, "lights_live": report.lights_live}


def parity(out_dir):
    import bpy

    from phong_compare import pipeline
    from phong_core.scenefile import save_scene
    from phong_tools.oracles import blender_scenes as bs

    cases = []
    for kind in bs.LIGHT_TYPES:
        for fog in (False, True):
            name = f"{kind}_{'fog' if fog else 'nofog'}"
            scene = bs.parity_scene(kind, fog)
            core_scene, _ = pipeline.extract(scene, shading="phong")
            save_scene(core_scene, os.path.join(out_dir, name))
            with pipeline.phong_setup(scene, core_scene, "phong"):
                pipeline.render(scene, "CYCLES", os.path.join(out_dir, name + ".exr"))
            cases.append(name)
    return {"blender": bpy.app.version_string, "cases": cases}


def eevee(out_dir):
    import bpy
    import gpu
    import numpy as np

    from phong_tools.oracles.parity import run_case

    cases = {}
    for kind in ("point", "spot"):
        case = run_case(kind, False, "phong", "EEVEE", Path(out_dir))
        for name in ("explained", "blender"):
            np.save(os.path.join(out_dir, f"{kind}_{name}.npy"), case["images"][name])
        cases[kind] = {k: case[k] for k in ("engine", "mode", "light", "fog", "raw")}
    return {"blender": bpy.app.version_string, "backend": gpu.platform.backend_type_get(),
            "renderer": gpu.platform.renderer_get(), "cases": cases}


def main():
    args = sys.argv[sys.argv.index("--") + 1:]
    cmd, rest = args[0], args[1:]
    try:
        result = {"make": make, "render": render, "parity": parity, "eevee": eevee}[cmd](*rest)
    except Exception as e:  # noqa: BLE001 - one line for the test to read
        print(f"error: {e}", file=sys.stderr, flush=True)
        return 1
    print("RESULT " + json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
