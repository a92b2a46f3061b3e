"""The Blender side of a comparison, one stage per function: the only place that drives Blender.

The add-on's operators, the batch worker (scripts/blender_worker.py), the benchmark and the
tests all go through these functions, so a .blend is opened, sized, extracted, set up, rendered
and given back in one way everywhere:

    open_blend(path, scene=None) -> bl_scene      open with scripts disabled (no auto-run Python,
                                                  no driver expressions); one-line errors
    set_size(bl_scene, resolution=None, scale=None)
                                                  the render size (one rounding rule)
    extract(bl_scene, *, shading=None, depsgraph=None) -> (core_scene, skipped)
                                                  the core scene as a render evaluates it (extract.py)
    extract_file(path, *, scene=None, shading=None) -> (core_scene, skipped)
                                                  open_blend, then extract; named after the file
    build_nodes(bl_scene, core_scene, mode, plan=None) -> BuildReport
                                                  the Phong node setup (nodes.py)
    render(bl_scene, engine, out_path, *, spp=1) -> (rgba, seconds)
                                                  one deterministic render (render_setup.py)
    restore(bl_scene) -> RestoreReport            the original materials back, generated data gone
    phong_setup(bl_scene, core_scene, mode)       context manager: build, then restore on exit
                                                  unless the user had built the nodes before
    render_phong(bl_scene, core_scene, mode, engine, out_path, *, spp=1) -> (rgba, seconds)
                                                  build, render, restore
    surface_ids(bl_scene, core_scene, engine, out_path) -> (ids (H, W, 2), objects)
                                                  which object and polygon each pixel shows
    run_task(task) -> dict                        a batch worker's whole job for one .blend

``engine`` is 'cycles' or 'eevee' in any case. Every stage works in Blender 3.4 to 5.x and
needs numpy only (Gouraud, flat and surface ids need 4.2+, said in one line where refused).
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import replace
from pathlib import Path

import bpy

from . import extract as extract_mod
from . import nodes as nodes_mod
from . import render_setup
from .core import module as core_module

ExtractionError = extract_mod.ExtractionError


# ----------------------------------------------------------------------------- open and size
def open_blend(path, scene: str | None = None):
    """Open ``path`` with Python scripts disabled and return its scene (the active one, or the
    one named ``scene``). The current session's data is replaced; the file is never saved."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ExtractionError(f"{path}: no such .blend file")
    try:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path), load_ui=False, use_scripts=False)
    except RuntimeError as e:
        msg = str(e).strip().splitlines()[-1] if str(e).strip() else "unreadable"
        raise ExtractionError(f"{path}: cannot open: {msg.removeprefix('Error: ').strip()}") from None
    if scene is None:
        bl_scene = bpy.context.scene
        if bl_scene is None:
            raise ExtractionError(f"{path}: the file has no scene")
        return bl_scene
    bl_scene = bpy.data.scenes.get(scene)
    if bl_scene is None:
        raise ExtractionError(f"{path}: no scene named '{scene}' (scenes: {', '.join(s.name for s in bpy.data.scenes)})")
    return bl_scene


def scaled_size(resolution_x: int, resolution_y: int, percentage: int, scale: float) -> tuple[int, int]:
    """The image size of a render scaled by ``scale``: round(resolution * percentage / 100 * scale)."""
    pct = percentage * float(scale)
    return round(resolution_x * pct / 100), round(resolution_y * pct / 100)


def set_size(bl_scene, resolution=None, scale=None) -> tuple[int, int]:
    """Render at ``resolution`` (w, h), or at the scene's own size times ``scale``; the
    percentage becomes 100. Returns the image size."""
    r = bl_scene.render
    if resolution:
        r.resolution_x, r.resolution_y = int(resolution[0]), int(resolution[1])
        r.resolution_percentage = 100
    if scale:
        w, h = scaled_size(r.resolution_x, r.resolution_y, r.resolution_percentage, scale)
        if w < 1 or h < 1:
            raise ValueError(f"--scale {scale} leaves a {w}x{h} image")
        r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    return (r.resolution_x * r.resolution_percentage // 100, r.resolution_y * r.resolution_percentage // 100)


# ----------------------------------------------------------------------------- extract
def extract(bl_scene, *, shading=None, depsgraph=None):
    """(core scene, skipped) of ``bl_scene`` (extract.extract_scene)."""
    return extract_mod.extract_scene(bl_scene, depsgraph, shading=shading)


def extract_file(path, *, scene=None, shading=None):
    """Open ``path`` (scripts disabled) and extract a scene; the core scene is named after the
    file ('file' or 'file:scene' when the file has several scenes)."""
    bl_scene = open_blend(path, scene)
    core_scene, skipped = extract(bl_scene, shading=shading)
    stem = os.path.splitext(os.path.basename(os.fspath(path)))[0]
    name = stem if len(bpy.data.scenes) == 1 else f"{stem}:{bl_scene.name}"
    return replace(core_scene, name=name), skipped


# ----------------------------------------------------------------------------- node setups
def build_nodes(bl_scene, core_scene=None, mode=None, plan=None):
    return nodes_mod.build_phong_nodes(bl_scene, core_scene, mode=mode, plan=plan)


def restore(bl_scene):
    return nodes_mod.restore_original_materials(bl_scene)


def nodes_active(bl_scene) -> bool:
    """Whether any material slot of the scene holds a generated Phong material."""
    return any(slot.material is not None and slot.material.get(nodes_mod.TAG)
               for ob in bl_scene.objects for slot in ob.material_slots)


@contextlib.contextmanager
def phong_setup(bl_scene, core_scene=None, mode=None, plan=None):
    """Build the Phong node setup for the block; afterwards give the scene its original
    materials back, unless the user had built the setup before (then it is rebuilt and kept)."""
    was_active = nodes_active(bl_scene)
    try:
        yield build_nodes(bl_scene, core_scene, mode, plan)
    finally:
        if not was_active:
            restore(bl_scene)


# ----------------------------------------------------------------------------- render
def render(bl_scene, engine, out_path, *, spp: int = 1):
    """One deterministic render of the scene as it is (render_setup.py) into the EXR
    ``out_path``; the user's render settings are given back. Returns (rgba, seconds)."""
    with render_setup.deterministic_settings(bl_scene, engine, spp=spp):
        return render_setup.render_blender(bl_scene, engine, os.fspath(out_path))


def render_phong(bl_scene, core_scene, mode, engine, out_path, *, spp: int = 1, plan=None):
    """Build the Phong node setup, render it, give the materials back. Returns (rgba, seconds)."""
    with phong_setup(bl_scene, core_scene, mode, plan):
        return render(bl_scene, engine, out_path, spp=spp)


def surface_ids(bl_scene, core_scene, engine, out_path):
    """Which object and polygon each pixel shows, as ``engine`` samples it: ((H, W, 2) int32,
    the object number of each core mesh). The surface-id setup is removed again."""
    was_active = nodes_active(bl_scene)
    try:
        objects = nodes_mod.build_surface_id_nodes(bl_scene, core_scene).objects
        rgba, _ = render(bl_scene, engine, out_path)
        return render_setup.decode_surface_ids(rgba), objects
    finally:
        restore(bl_scene)
        if was_active:
            build_nodes(bl_scene, core_scene)


# ----------------------------------------------------------------------------- one batch task
def run_task(task: dict) -> dict:
    """The Blender half of one batch task (scripts/blender_worker.py documents ``task``).

    Opens the .blend (scripts disabled), sizes it, extracts the core scene into
    ``out/scene.json``, renders ``<engine>-<shading>/blender.exr`` for every run and
    ``<engine>-surface.npz`` per engine, and returns what worker.json holds: timings, the
    skipped list and each run's error (a failed run does not stop the others)."""
    import numpy as np  # noqa: PLC0415

    save_scene = core_module("scenefile").save_scene
    out = Path(task["out"])
    t0 = time.perf_counter()
    bl_scene = open_blend(task["blend"])
    set_size(bl_scene, task.get("resolution"), task.get("scale"))
    core_scene, skipped = extract(bl_scene)
    if not core_scene.meshes:
        raise ValueError("nothing to render: " + ("; ".join(f"{n}: {r}" for n, r in skipped[:6]) or "no mesh objects"))
    save_scene(core_scene, out / "scene")
    result = {"ok": True, "error": None, "blender_version": bpy.app.version_string,
              "color_space": core_scene.color_space, "scene_name": bl_scene.name,
              "skipped": [list(s) for s in skipped], "extract_seconds": time.perf_counter() - t0,
              "width": core_scene.render.width, "height": core_scene.render.height,
              "triangles": core_scene.triangle_count, "lights": len(core_scene.lights), "runs": []}
    for shading in task["shadings"]:
        try:
            build_nodes(bl_scene, core_scene, mode=shading)
        except Exception as e:  # noqa: BLE001 - the run fails, the others go on
            for engine in task["engines"]:
                result["runs"].append({"engine": engine, "shading": shading, "ok": False,
                                       "error": f"building the {shading} node setup failed: {e}"})
            continue
        for engine in task["engines"]:
            run_dir = out / f"{engine}-{shading}"
            run_dir.mkdir(exist_ok=True)
            entry = {"engine": engine, "shading": shading}
            try:
                _, seconds = render(bl_scene, engine, run_dir / "blender.exr")
                if not (run_dir / "blender.exr").exists():
                    raise RuntimeError("the Blender render wrote no image")
                entry.update(ok=True, error=None, blender_seconds=float(seconds))
            except Exception as e:  # noqa: BLE001
                entry.update(ok=False, error=f"{engine} render failed: {type(e).__name__}: {e}")
            result["runs"].append(entry)
    restore(bl_scene)
    # which surface each pixel shows (the batch counts pixels showing different surfaces apart)
    surfaces = result["surface_ids"] = {"objects": None, "engines": {}}
    for engine in task["engines"]:
        try:
            ids, objects = surface_ids(bl_scene, core_scene, engine, out / f"{engine}-surface.exr")
            np.savez_compressed(out / f"{engine}-surface.npz", ids=ids)
            (out / f"{engine}-surface.exr").unlink()
            surfaces["objects"] = objects
            surfaces["engines"][engine] = {"ok": True, "error": None}
        except Exception as e:  # noqa: BLE001 - the comparison goes on without it
            surfaces["engines"][engine] = {"ok": False, "error": f"{type(e).__name__}: {e}"}
            if "Blender 4.2" in str(e):  # not this version: no other engine will do better
                surfaces["error"] = f"{type(e).__name__}: {e}"
                break
    restore(bl_scene)
    result["seconds"] = time.perf_counter() - t0
    return result
