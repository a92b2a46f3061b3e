"""Shared by tests/test_addon_*.py: the built zips, the child Blender runs, expected class names.

The add-on is installed and used in child processes (tests/support/addon_blender_child.py) with user
folders in a temporary directory: installing add-ons changes process-wide Blender state that
other tests in the same pytest worker must not see, and Blender 3.4 is a separate program.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ADDON = ROOT / "addon" / "phong_compare"
CHILD = ROOT / "tests" / "support" / "addon_blender_child.py"
FAILURES = ROOT / "out" / "test-failures"
HOW_TO_GET_BLENDER = ("install Debian's Blender (apt-get install blender python3-numpy) or set "
                      "BLENDER=/path/to/blender")


def load_pure(name: str):
    """Import an add-on module that needs no bpy (heatmap, stats, schema, ops_common, ...)
    without running the package's __init__ (which imports bpy and registers classes)."""
    pkg_name = "phong_compare_pure"
    if pkg_name not in sys.modules:
        pkg = types.ModuleType(pkg_name)
        pkg.__path__ = [str(ADDON)]
        sys.modules[pkg_name] = pkg
    return importlib.import_module(f"{pkg_name}.{name}")


def expected_classes() -> dict[str, set[str]]:
    """Class names defined in the add-on's sources, read with ast (not from its ``classes``):
    {'types': operators, panels and lists (they appear in bpy.types), 'groups': PropertyGroups,
    'engines': render engines and the preferences (registered, not in bpy.types under their class name)}."""
    out = {"types": set(), "groups": set(), "engines": set()}
    for path in ADDON.glob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        listed = {e.id for n in tree.body if isinstance(n, ast.Assign) and isinstance(n.value, ast.Tuple)
                  and any(getattr(t, "id", None) == "classes" for t in n.targets)
                  for e in n.value.elts if isinstance(e, ast.Name)}  # the module's ``classes``
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef) and node.name.startswith(("PHONG_OT_", "PHONG_PT_", "PHONG_UL_")):
                out["types"].add(node.name)
            elif isinstance(node, ast.ClassDef) and node.name.startswith(("PHONG_RE_", "PHONG_AddonPreferences")) and node.name in listed:
                out["engines"].add(node.name)  # extract.py's one-shot engine is registered only while it runs
            elif (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "type" and node.args
                  and isinstance(node.args[0], ast.Constant) and str(node.args[0].value).startswith("PHONG_PG_")):
                out["groups"].add(node.args[0].value)
    return out


def build(out_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "build_addon.py"), "--out", str(out_dir), *extra],
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="session")
def built_zips(tmp_path_factory) -> dict[str, Path]:
    """Build both zips once per pytest worker (wheels come from pip's cache after the first)."""
    out = tmp_path_factory.mktemp("dist")
    r = build(out)
    assert r.returncode == 0, f"build_addon.py failed:\n{r.stdout}\n{r.stderr}"
    zips = {"extension": next(out.glob("phong_compare-*[0-9].zip")),
            "legacy": next(out.glob("phong_compare-*-legacy.zip"))}
    return zips


def foreign_blender_env() -> dict[str, str]:
    """This process's environment without what an imported bpy module put there (OCIO pointing
    at bpy's colour config makes Debian's Blender 3.4 abort; MaterialX paths), so a child
    Blender, of any version, starts as it would from a shell."""
    bpy_dir = str(Path(importlib.util.find_spec("bpy").origin).parent) if importlib.util.find_spec("bpy") else None
    return {k: v for k, v in os.environ.items() if not (bpy_dir and bpy_dir in v)}


def run_child(cmd_prefix: list[str], env_dirs: dict[str, Path], args: dict[str, str], tmp: Path,
              timeout: float = 150.0, exit_codes=(0,)) -> dict:
    """Run the child script with the given Blender command; return its JSON report."""
    out = tmp / "result.json"
    # without PYTHONPATH (the checkout's addon/ on it, as the tests are run): the child must
    # import the add-on it installed, not the checkout's phong_compare
    env = {**{k: v for k, v in foreign_blender_env().items() if k != "PYTHONPATH"},
           **{k: str(v) for k, v in env_dirs.items()}}
    flat = [x for k, v in args.items() for x in (f"--{k}", str(v))]
    r = subprocess.run([*cmd_prefix, *flat, "--out", str(out)], capture_output=True, text=True,
                       timeout=timeout, env=env, cwd=tmp)
    if r.returncode not in exit_codes or not out.is_file():
        raise AssertionError(f"child Blender exited with {r.returncode}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    report = json.loads(out.read_text(encoding="utf-8"))
    report["_log"] = r.stdout[-4000:] + r.stderr[-4000:]
    return report


def bpy_child(built: Path, kind: str, steps: str, tmp: Path, **extra) -> dict:
    """The bpy module (this venv) as the child Blender, user folders under ``tmp``."""
    return run_child([sys.executable, str(CHILD)], {"BLENDER_USER_RESOURCES": tmp / "user"},
                     {"zip": built, "kind": kind, "steps": steps, **extra}, tmp)


def blender_executable() -> str | None:
    exe = os.environ.get("BLENDER") or shutil.which("blender")
    return exe if exe and os.path.exists(exe) else None


def real_blender_child(exe: str, built: Path, kind: str, steps: str, tmp: Path, **extra) -> dict:
    user = tmp / "user"
    env = {"BLENDER_USER_SCRIPTS": user / "scripts", "BLENDER_USER_CONFIG": user / "config",
           "BLENDER_USER_DATAFILES": user / "datafiles", "BLENDER_USER_RESOURCES": user}
    return run_child([exe, "-b", "--factory-startup", "--python-exit-code", "1", "-P", str(CHILD), "--"],
                     env, {"zip": built, "kind": kind, "steps": steps, **extra}, tmp)


def save_failure_images(name: str, images: dict) -> Path:
    """Write the images of a failed comparison as PNGs under out/test-failures/NAME/."""
    import numpy as np

    from phong_core import write_image

    d = FAILURES / name
    d.mkdir(parents=True, exist_ok=True)
    for key, rgba in images.items():
        if rgba is not None:
            write_image(d / f"{key}.png", np.asarray(rgba, dtype=np.float32))
    return d


@pytest.fixture(scope="module")
def blender_with_display() -> str:
    """Blender's executable, skipping (saying how to enable the test) without it, xvfb-run or
    xdotool: the tests that drive Blender's UI (tests/addon/test_addon_ui.py, test_addon_walkthrough.py)."""
    exe = blender_executable()
    if exe is None:
        pytest.skip(f"no Blender executable on PATH or in $BLENDER: {HOW_TO_GET_BLENDER}")
    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run not found: apt-get install xvfb (Blender's UI needs a display)")
    if shutil.which("xdotool") is None:
        pytest.skip("xdotool not found: apt-get install xdotool (clicks and key presses on the display)")
    return exe


def real_blender_gui_child(exe: str, built: Path, kind: str, steps: str, tmp: Path, size=(1280, 800),
                           timeout: float = 300.0, exit_codes=(0,), **extra) -> dict:
    """A real Blender with its UI on a virtual display (xvfb-run), user folders under ``tmp``.
    ``exit_codes``: Blender's UI exits with status 1 once Esc was pressed in the session (its
    exit status is the break flag G.is_break, which any Esc key press sets)."""
    user = tmp / "user"
    env = {"BLENDER_USER_SCRIPTS": user / "scripts", "BLENDER_USER_CONFIG": user / "config",
           "BLENDER_USER_DATAFILES": user / "datafiles", "BLENDER_USER_RESOURCES": user}
    w, h = (str(v) for v in size)
    # a .blend on the command line: no splash screen over the window
    blend = tmp / "empty.blend"
    made = subprocess.run([exe, "-b", "--factory-startup", "--python-expr",
                           f"import bpy; bpy.ops.wm.save_as_mainfile(filepath={str(blend)!r})"],
                          capture_output=True, text=True, timeout=120, env=foreign_blender_env())
    if made.returncode != 0:
        raise AssertionError(f"{exe} could not save an empty .blend ({made.returncode}): {made.stderr[-2000:]}")
    return run_child(["xvfb-run", "-a", "-s", f"-screen 0 {w}x{h}x24", exe, str(blend), "--factory-startup",
                      "--window-geometry", "0", "0", w, h, "--python-exit-code", "1", "-P", str(CHILD), "--"],
                     env, {"zip": built, "kind": kind, "steps": steps, **extra}, tmp, timeout=timeout, exit_codes=exit_codes)
