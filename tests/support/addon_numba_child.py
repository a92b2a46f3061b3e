"""Runs in the bpy module for tests/addon/test_addon_numba.py: installs the built extension and
reports where numba and llvmlite load from, and what the add-on makes of them.

    python tests/support/addon_numba_child.py --zip ZIP --out RESULT.json [--warm 1]

The caller points BLENDER_USER_RESOURCES at a temporary folder. This Python's own numba and
llvmlite (the project's venv has them) are hidden before anything imports them: a finder first
in ``sys.meta_path`` looks those two names up on ``sys.path`` without the interpreter's
site-packages, so only the wheels the extension installed can satisfy them. ``--warm 1`` also
runs the add-on's background warm-up job to the end on the new install (numba's cache empty:
the first run after install) and reports its seconds and the progress it showed.
Records what it observed, never what it expected.
"""

import importlib.abc
import importlib.machinery
import json
import os
import site
import sys
import time
import traceback

HIDDEN = {"numba", "llvmlite"}
OWN_SITE = {os.path.realpath(p) for p in site.getsitepackages()}


class _HideOwn(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if path is not None or fullname not in HIDDEN:
            return None
        paths = [p for p in sys.path if os.path.realpath(p or ".") not in OWN_SITE]
        spec = importlib.machinery.PathFinder.find_spec(fullname, paths)
        if spec is None:
            raise ModuleNotFoundError(f"No module named {fullname!r} (this Python's own copy hidden)", name=fullname)
        return spec


sys.meta_path.insert(0, _HideOwn())

import bpy  # noqa: E402

PKG = "phong_compare"


def argv():
    args = sys.argv[1:]
    return {args[i].lstrip("-"): args[i + 1] for i in range(0, len(args), 2)}


def main():
    a = argv()
    r = {"errors": [], "python": list(sys.version_info[:2])}
    try:
        r["install"] = sorted(bpy.ops.extensions.package_install_files(
            filepath=a["zip"], repo="user_default", enable_on_install=True))
        addon = sys.modules[f"bl_ext.user_default.{PKG}"]
        r["extensions_dir"] = os.path.realpath(bpy.utils.user_resource("EXTENSIONS"))
        jit = sys.modules[f"bl_ext.user_default.{PKG}.phong_core.jit"] if (
            f"bl_ext.user_default.{PKG}.phong_core.jit" in sys.modules) else None
        from importlib import import_module  # noqa: PLC0415

        jit = jit or import_module(f"bl_ext.user_default.{PKG}.phong_core.jit")
        r["available"], r["status"] = jit.available(), jit.status()
        if r["available"]:
            import llvmlite  # noqa: PLC0415
            import numba  # noqa: PLC0415

            r["numba_file"] = os.path.realpath(numba.__file__)
            r["llvmlite_file"] = os.path.realpath(llvmlite.__file__)
            r["numba_version"], r["llvmlite_version"] = numba.__version__, llvmlite.__version__
            r["njit"] = numba.njit(lambda x: x * 2 + 1)(20)  # LLVM compiles and runs here
        scene = bpy.context.scene
        scene.phong.backend = "AUTO"
        r["core_backend"] = list(import_module(f"bl_ext.user_default.{PKG}.engine").core_backend(scene))
        if a.get("warm") == "1" and r["available"]:
            job = addon.jit_warmup
            seen = []
            t0 = time.perf_counter()
            r["started"] = job.start(poll=False)
            while job.STATE["running"]:
                line = job.progress_line()
                if not seen or seen[-1][1] != line:
                    seen.append([round(time.perf_counter() - t0, 2), line])
                time.sleep(0.05)
            r["warm_seconds"] = round(time.perf_counter() - t0, 2)
            r["warm_state"] = dict(job.STATE)
            r["progress_seen"] = seen
            r["core_backend_after"] = list(import_module(f"bl_ext.user_default.{PKG}.engine").core_backend(scene))
    except Exception:
        r["errors"].append(traceback.format_exc())
    with open(a["out"], "w", encoding="utf-8") as f:
        json.dump(r, f, indent=1, default=str)
    sys.stdout.flush()
    os._exit(0)  # the bpy module's exit handlers are not what is tested (see addon_blender_child.py)


main()
