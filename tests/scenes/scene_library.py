"""The scene library's test support: the extraction child, generation, and a cached core render
of the extracted scenes (tests/scenes/conftest.py gives the session's ``library`` fixture)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np

from phong_core.render import Renderer
from phong_tools.scenes import SCENES
from phong_tools.scenes.layout import ROW_RES, ROW_SCALE

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "blend_scenes"
MAKE = ROOT / "scripts" / "make_scenes.py"

NAMES = [s.name for s in SCENES]
SPECS = {s.name: s for s in SCENES}
HOW_TO_GET_BLENDER = ("install Debian's Blender 3.4 (apt-get install blender python3-numpy) or set "
                      "BLENDER=/path/to/blender-3.4")

# The child: open each .blend with scripts disabled, extract, save the core scene and facts.
CHILD = r'''
import json, os, sys
argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
root, out, blends = argv[0], argv[1], argv[2:]
import runpy
runpy.run_path(os.path.join(root, "scripts", "blender_bootstrap.py"))  # the project's one bootstrap
import bpy
from phong_compare import schema
from phong_compare.pipeline import extract_file
from phong_core.scenefile import save_scene
facts = {}
for path in blends:
    stem = os.path.splitext(os.path.basename(path))[0]
    try:
        scene, skipped = extract_file(path)
    except Exception as e:
        facts[stem] = {"error": f"{type(e).__name__}: {e}"}
        continue
    save_scene(scene, os.path.join(out, stem, "scene"))
    ids = {}
    for kind, coll in (("material", bpy.data.materials), ("light", bpy.data.lights), ("scene", bpy.data.scenes)):
        for idb in coll:
            ids[f"{kind}:{idb.name}"] = {"stored": schema.stored(idb) is not None, "values": schema.read_id(idb, kind)}
    objects = {}
    for ob in bpy.data.objects:
        objects[ob.name] = {"type": ob.type, "modifiers": [m.type for m in ob.modifiers],
                            "node_groups": [m.node_group.name for m in ob.modifiers if m.type == "NODES" and m.node_group],
                            "stored_vertices": len(ob.data.vertices) if ob.type == "MESH" else None}
    facts[stem] = {"skipped": [list(s) for s in skipped], "file_version": list(bpy.data.version),
                   "blender": list(bpy.app.version), "ids": ids, "objects": objects}
with open(os.path.join(out, "facts.json"), "w") as f:
    json.dump(facts, f)
sys.stdout.flush()
if getattr(bpy.app, "binary_path", ""):
    os._exit(0)
'''


def _child_env() -> dict:
    env = dict(os.environ)
    for k in ("OCIO", "MATERIALX_SEARCH_PATH", "PXR_MTLX_STDLIB_SEARCH_PATHS"):
        if "bpy" in env.get(k, ""):
            env.pop(k)
    return env


def extract_all(blends, out: Path, blender: str | None = None, timeout=600) -> dict:
    """Extract every file in a child process; returns {stem: facts} (scenes under out/<stem>/)."""
    out.mkdir(parents=True, exist_ok=True)
    child = out / "extract_child.py"
    child.write_text(CHILD)
    args = [str(ROOT), str(out), *map(str, blends)]
    if blender:
        cmd = [blender, "-b", "--factory-startup", "--python-exit-code", "1", "-P", str(child), "--", *args]
    else:
        cmd = [sys.executable, str(child), *args]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=out, env=_child_env())
    facts_path = out / "facts.json"
    assert r.returncode == 0 and facts_path.exists(), f"extraction child failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    facts = json.loads(facts_path.read_text())
    errors = {k: v["error"] for k, v in facts.items() if "error" in v}
    assert not errors, f"files that do not extract: {errors}"
    return facts


def generate(out: Path, *extra, timeout=600):
    r = subprocess.run([sys.executable, str(MAKE), "--out", str(out), "--no-thumbs", *extra], capture_output=True,
                       text=True, timeout=timeout, cwd=ROOT, env=_child_env())
    assert r.returncode == 0, f"make_scenes.py failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


def blender34() -> str | None:
    exe = os.environ.get("BLENDER") or shutil.which("blender")
    return exe if exe and os.path.exists(exe) else None



# ----------------------------------------------------------------------------- core renders of the extracted scenes
@lru_cache(maxsize=64)
def _render(path_key, shading, resolution, spp, plan, extra):
    scene = _SCENES[path_key]
    for k, v in extra:
        scene = scene.with_shading(**{k: v})
    res = Renderer(scene).render(shading=shading, resolution=resolution, spp=spp, plan=plan)
    rgba = res.rgba.astype(np.float64)
    assert np.isfinite(rgba).all(), f"{path_key}: non-finite pixels"
    return rgba


_SCENES: dict = {}


def render(library, name, shading=None, resolution=None, spp=1, plan="minimal", **shading_changes):
    _SCENES.setdefault(name, library[name][0])
    return _render(name, shading, resolution, spp, plan, tuple(sorted(shading_changes.items())))


def covered(img):
    return img[..., 3] >= 1.0


# ----------------------------------------------------------------------------- row scenes
PX = ROW_RES[0] / ROW_SCALE  # 32 pixels per unit


def row_window(img, x, half=28):
    """The square of pixels around the object at world x of a row scene (centre row 90)."""
    c = int(round((x + ROW_SCALE / 2) * PX))
    r = ROW_RES[1] // 2
    return img[r - half:r + half, c - half:c + half]


def row_windows(img, xs):
    wins = [row_window(img, x) for x in xs]
    both = np.logical_and.reduce([covered(w) for w in wins])
    return [w[..., :3] for w in wins], both


def _unique(pixels):
    return len(np.unique(pixels.round(7), axis=0))
