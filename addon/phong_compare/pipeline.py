"""The Blender side of a comparison, one stage per function: the only place that drives Blender.

The add-on's operators, the batch worker (scripts/blender_worker.py), the benchmark and the
tests all go through these functions, so a .blend is opened, sized, extracted, set up, rendered
and given back in one way everywhere:

    open_blend(path, scene=None) -> bl_scene      open with scripts disabled (no auto-run Python,
                                                  no driver expressions); one-line errors
    set_size(bl_scene, resolution=None, scale=None)
                                                  the render size (one rounding rule)
    extract(bl_scene, *, shading=None, depsgraph=None, mesh_cache=None, viewport=False) -> (core_scene, skipped)
                                                  the core scene as a render evaluates it (extract.py)
    extract_file(path, *, scene=None, shading=None) -> (core_scene, skipped)
                                                  open_blend, then extract; named after the file
    build_nodes(bl_scene, core_scene, mode, plan=None) -> BuildReport
                                                  the Phong node setup (nodes.py)
    render(bl_scene, engine, out_path, *, spp=1) -> (rgba, seconds)
                                                  one deterministic render (render_setup.py)
    render_native(bl_scene, engine, out_path, *, as_is=False, seed=0, shadows=False) -> (rgba, seconds, passes)
                                                  the file's own materials and lights, isolated
                                                  to the course's model or as saved
    restore(bl_scene) -> RestoreReport            the original materials back, generated data gone
    phong_setup(bl_scene, core_scene, mode)       context manager: build, then restore on exit
                                                  unless the user had built the nodes before
    render_phong(bl_scene, core_scene, mode, engine, out_path, *, spp=1) -> (rgba, seconds)
                                                  build, render, restore
    surface_ids(bl_scene, core_scene, engine, out_path) -> (ids (H, W, 2), objects)
                                                  which object and polygon each pixel shows
    mode_setup(bl_scene, core_scene, modes, *, surface=False) -> ModeSetup
                                                  context manager: one setup for every mode
                                                  (and the surface ids), restored on exit
    render_modes(bl_scene, setup, engine, out_path) -> ModeRender
                                                  one render of it: each mode's image (and the
                                                  surface ids) from its passes
    run_task(task) -> dict                        a batch worker's whole job for one .blend

render, render_native and native_lights live in renders.py (the fit's probe renders use them
too; the fit is one stage of run_task, so the renders sit below both); they are re-exported here.

``engine`` is 'cycles' or 'eevee' in any case. Every stage works in Blender 3.4 to 5.x and
needs numpy only (Gouraud, flat and surface ids need 4.2+, said in one line where refused).
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import bpy
import numpy as np

from . import external
from . import extract as extract_mod
from . import framing
from . import nodes as nodes_mod
from . import render_setup, unmodelled
from .renders import native_lights, render, render_native  # noqa: F401 - part of this module's API
from .core import module as core_module

ExtractionError = extract_mod.ExtractionError
OPEN_MARKER = "phong open marker"  # open_blend: the session's own text, not one of the file's


def save_npz(path, level: int | None = None, **arrays) -> None:
    """The arrays as an .npz (phong_core.files.save_npz: zlib level 1 by default, 0 stored)."""
    files = core_module("files")
    files.save_npz(path, files.NPZ_LEVEL if level is None else level, **arrays)


# ----------------------------------------------------------------------------- open and size
def open_blend(path, scene: str | None = None, *, allowed=None, notes=None):
    """Open ``path`` with Python scripts disabled and return its scene (the active one, or the
    one named ``scene``). The current session's data is replaced; the file is never saved.

    ``allowed``: folders the file may read from (external.py: libraries, images, caches, import
    nodes ...; Blender's own installation always), checked before Blender evaluates anything (a
    pre-scan that links the file's datablocks) and again on Blender's own list after opening;
    every existing file elsewhere, non-regular file or path from a link is refused at once, in
    one ExternalFileError naming each. Missing files are not refused (nothing reads them): with
    ``notes`` (a list) given, a (datablock, reason) note per missing file is appended to it.
    None: no check (the user's own files, in the add-on)."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ExtractionError(f"{path}: no such .blend file")
    if allowed is not None:
        try:
            listed = external.prescan(external.paths.opened(path))
        except (OSError, RuntimeError):
            listed = None  # Blender cannot read it as a library: the open below says why, in its words
        if listed is not None:
            external.check(listed, allowed, path)
    # a datablock of the session being replaced: still there after the open only if Blender kept
    # the old session (the file not read), gone once the file's data has replaced it
    marker = bpy.data.texts.new(OPEN_MARKER)
    try:
        # where a link leads (the file the kernel reads): '//' paths are beside it, and are judged
        # against the folders allowed for the path as named (external.allowed_folders)
        bpy.ops.wm.open_mainfile(filepath=external.paths.opened(path), load_ui=False, use_scripts=False)
    except RuntimeError as e:
        if bpy.data.texts.get(OPEN_MARKER) is not None:  # not read: the session is the old one
            bpy.data.texts.remove(marker)
            raise ExtractionError(f"{path}: cannot open: {_blender_message(e, path)}") from None
        # read, with an error Blender reports and mends while reading (a shape key whose owner
        # is gone: "it will be deleted"); Blender's own window opens the file the same way
        if notes is not None:
            notes.append((f"file '{os.path.basename(path)}'", "Blender reported on opening it (and opened it): "
                          + _blender_message(e)))
    if allowed is not None:
        checked = external.check(external.after_open(bpy.data.filepath), allowed, path)
        if notes is not None:
            notes.extend(checked.notes())
    if scene is None:
        bl_scene = bpy.context.scene
        if bl_scene is None:
            raise ExtractionError(f"{path}: the file has no scene")
        return bl_scene
    bl_scene = bpy.data.scenes.get(scene)
    if bl_scene is None:
        raise ExtractionError(f"{path}: no scene named '{scene}' (scenes: {', '.join(s.name for s in bpy.data.scenes)})")
    return bl_scene


def _blender_message(e: Exception, path: str | None = None) -> str:
    msg = str(e).strip().splitlines()[-1] if str(e).strip() else "unreadable"
    msg = msg.removeprefix("Error: ").strip()
    saved = blend_version(path) if path else None
    if saved is not None and saved > tuple(bpy.app.version[:2]):
        mine = ".".join(map(str, bpy.app.version[:2]))
        return (f"saved by Blender {saved[0]}.{saved[1]}, newer than this Blender {mine}, which cannot read it: "
                f"open it with Blender {saved[0]}.{saved[1]} or newer")
    if saved is None and "not a blend file" in msg and path and Path(path).read_bytes()[:4] == b"\x28\xb5\x2f\xfd":
        mine = ".".join(map(str, bpy.app.version[:2]))
        return msg + f" (or a compressed file saved by a Blender newer than this one, {mine}, which cannot read it)"
    return msg


def blend_version(path) -> tuple[int, int] | None:
    """(major, minor) of the Blender that saved ``path``, from its header ('BLENDER-v304' before
    Blender 5, 'BLENDER17-01v0503' after; zstd- or gzip-compressed files decompressed as far as
    the header when this Python can), or None."""
    import gzip  # noqa: PLC0415
    import re  # noqa: PLC0415

    try:
        with open(path, "rb") as f:
            head = f.read(64)
            if head[:4] == b"\x28\xb5\x2f\xfd":
                try:
                    import zstandard  # noqa: PLC0415 - absent from Blender 3.4's Python: header unknown
                except ImportError:
                    return None
                f.seek(0)
                head = zstandard.ZstdDecompressor().stream_reader(f).read(64)
            elif head[:2] == b"\x1f\x8b":
                f.seek(0)
                head = gzip.GzipFile(fileobj=f).read(64)
    except (OSError, EOFError, ValueError):
        return None
    m = re.match(rb"BLENDER(?:[_-][vV](\d)(\d\d)|\d\d-\d\d[vV](\d\d)(\d\d))", head)
    if m is None:
        return None
    major, minor = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
    return int(major), int(minor)


def localize(bl_scene) -> list[str]:
    """Make the scene's linked objects, their data and materials local to this session (a batch
    worker never saves the file), so the node setups can be built on them; returns their names.
    Blender refuses to edit linked data: without this, building (or restoring) fails."""
    made = []
    for ob in list(bl_scene.objects):
        for block in (ob, getattr(ob, "data", None), *(s.material for s in ob.material_slots)):
            if block is not None and getattr(block, "library", None) is not None:
                block.make_local()
                made.append(block.name)
    return made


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
def extract(bl_scene, *, shading=None, depsgraph=None, mapping_only=False, mesh_cache=None, viewport=False,
            engine=None, shader_textures=True):
    """(core scene, skipped) of ``bl_scene`` (extract.extract_scene; ``mapping_only``: the
    default mapping from Blender's own materials and lights, Phong properties ignored;
    ``mesh_cache``, ``viewport``: the render engine's viewport, which re-reads only the objects
    that changed and renders the 3D View's own view; ``engine``, ``shader_textures``: the
    textures sampled as that engine's shaders sample them, phong_core.texture.for_engine)."""
    return extract_mod.extract_scene(bl_scene, depsgraph, shading=shading, mapping_only=mapping_only,
                                     mesh_cache=mesh_cache, viewport=viewport, engine=engine,
                                     shader_textures=shader_textures)


def extract_file(path, *, scene=None, shading=None, allowed=None, notes=None, frame_camera=None):
    """Open ``path`` (scripts disabled; ``allowed``, ``notes``: see open_blend) and extract a scene;
    ``frame_camera`` True or False: framing.camera_for_run (a scene with no camera framed, its note
    joining ``notes``, or refused with the hint to pass --frame-camera); None: extract as it is;
    the core scene is named after the file ('file' or 'file:scene' when the file has several scenes)."""
    bl_scene = open_blend(path, scene, allowed=allowed, notes=notes)
    if frame_camera is not None:
        framed = framing.camera_for_run(bl_scene, frame_camera)
        if framed is not None and notes is not None:
            notes.append(framed)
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


# ----------------------------------------------------------------------------- every mode in one render
@dataclass
class ModeSetup:
    """What ``mode_setup`` built: ``primary``, the mode in the combined pass; ``aov``: the
    further modes and the surface ids as AOVs (nodes_aov.AovReport, with the modes that could
    not be built and why); ``build``: the node setup's BuildReport."""
    primary: str
    aov: object
    build: object
    errors: dict = field(default_factory=dict)  # mode -> why it has no image


@dataclass
class ModeRender:
    images: dict  # mode -> (H, W, 4) float32 RGBA, what a render of that mode alone gives
    surface: tuple | None  # ((H, W, 2) int32 ids, objects) when the setup has the surface ids
    seconds: float


@contextlib.contextmanager
def mode_setup(bl_scene, core_scene, modes, *, surface: bool = False, plan=None):
    """The Phong node setup of every mode of ``modes`` in one: per-pixel Phong (or the first
    mode without it) in the combined pass, each other mode, and with ``surface`` the surface
    ids, as AOVs (nodes_aov.py). The materials and AOVs are given back on exit."""
    from . import nodes_aov  # noqa: PLC0415

    modes = list(dict.fromkeys(modes))
    primary = "phong" if "phong" in modes else modes[0]
    was_active = nodes_active(bl_scene)
    try:
        build = build_nodes(bl_scene, core_scene, primary, plan)
        aov = nodes_aov.add_mode_aovs(bl_scene, core_scene, [m for m in modes if m != primary], plan=plan,
                                      surface=surface)
        yield ModeSetup(primary=primary, aov=aov, build=build, errors=dict(aov.errors))
    finally:
        nodes_aov.remove_aovs(bl_scene)
        restore(bl_scene)
        if was_active:
            build_nodes(bl_scene, core_scene)


def render_modes(bl_scene, setup: ModeSetup, engine, out_path) -> ModeRender:
    """One deterministic render of a ``mode_setup``: every built mode's RGBA image (an AOV's
    colour with the combined pass's coverage) and the surface ids. ``out_path``: the
    multilayer EXR, kept."""
    from . import nodes_aov  # noqa: PLC0415

    names = [nodes_aov.aov_name(m) for m in setup.aov.modes]
    if setup.aov.surface:
        names.append(nodes_aov.aov_name("surface"))
    with render_setup.deterministic_settings(bl_scene, engine):
        if names:
            passes, seconds = render_setup.render_passes(bl_scene, engine, out_path, names)
        else:  # one mode, no surface ids (Blender 3.4): the plain render
            rgba, seconds = render_setup.render_blender(bl_scene, engine, out_path)
            passes = {"combined": rgba}
    combined = passes["combined"]
    alpha = combined[..., 3:4]
    images = {setup.primary: combined}
    for m in setup.aov.modes:
        images[m] = np.concatenate([passes[nodes_aov.aov_name(m)], alpha], axis=-1)
    surface = None
    if setup.aov.surface:
        ids = render_setup.decode_surface_ids(np.concatenate([passes[nodes_aov.aov_name("surface")], alpha], axis=-1))
        surface = (ids, list(setup.aov.surface_objects))
    return ModeRender(images=images, surface=surface, seconds=seconds)


# ----------------------------------------------------------------------------- one batch task
def run_task(task: dict) -> dict:
    """The Blender half of one batch task (scripts/blender_worker.py documents ``task``).

    Opens the .blend (scripts disabled), sizes it, extracts the core scene into
    ``out/scene.json``; against the Phong node setup (``task["against"]`` has "nodes", the
    default) writes ``<engine>-<shading>/blender.npz`` for every run, every shading mode (and the
    surface ids) from one render per engine (``mode_setup``; ``task["render_per_mode"]``: one
    build and render per mode, as before); against Blender's own
    shading ("native") extracts the default mapping into ``out/native/scene.json`` and renders
    ``<engine>-native/blender.npz`` (and ``blender-seed1.npz``, the same render with another seed:
    the noise floor; not for EEVEE's isolating configuration, which has no seed and renders one
    image) per engine, with the fitted Phong parameters of its materials in
    ``<engine>-native/fits.json``; ``<engine>-surface.npz`` per engine. Returns what worker.json
    holds: timings, the skipped list and each run's error (a failed run does not stop the others)."""
    save_scene = core_module("scenefile").save_scene
    out = Path(task["out"])
    t0 = time.perf_counter()
    allowed = None
    if task.get("guard", True):  # the folder the user named (a linked .blend is opened where it points)
        allowed = external.allowed_folders(task.get("named") or task["blend"], task.get("allow_dirs", []))
    open_notes: list = []
    bl_scene = open_blend(task["blend"], allowed=allowed, notes=open_notes)
    # the files it reads (checked by open_blend when guarded): their hashes, and the files it names
    # that are missing, join the --resume key
    reads = external.check(external.after_open(bpy.data.filepath), allowed or [os.sep], task["blend"])
    local = localize(bl_scene)
    set_size(bl_scene, task.get("resolution"), task.get("scale"))
    # no active camera: refused, or with --frame-camera one framing the visible objects, added in
    # memory after sizing (its distance depends on the aspect) and before anything reads scene.camera
    framed = framing.camera_for_run(bl_scene, bool(task.get("frame_camera")))
    if framed is not None:
        open_notes.insert(0, framed)
    t_open = time.perf_counter()
    core_scene, skipped = extract(bl_scene)
    if "eevee" in [str(e).lower() for e in task.get("engines", ())]:  # EEVEE's filtering, named (extract.py)
        skipped = skipped + [(n, f"EEVEE: {why}") for n, why in extract_mod.eevee_texture_notes(core_scene)]
    if "cycles" in [str(e).lower() for e in task.get("engines", ())] and \
            "phong" in task.get("shadings", ()):
        from . import precision  # noqa: PLC0415 - Cycles' flat non-planar polygons, named
        skipped = skipped + list(precision.cycles_flat_triangle_notes(core_scene))
    features = unmodelled.scan(bl_scene)  # what Blender draws that the core does not model
    skipped = skipped + [(f["name"], f"{unmodelled.KINDS[f['kind']]}: {f['detail']}") for f in features]
    if not core_scene.meshes:
        raise ValueError("nothing to render: " + ("; ".join(f"{n}: {r}" for n, r in skipped[:6]) or "no mesh objects"))
    save_scene(core_scene, out / "scene")
    notes = [*open_notes, *[n for n in reads.notes() if n not in open_notes], *skipped]
    result = {"ok": True, "error": None, "blender_version": bpy.app.version_string,
              "color_space": core_scene.color_space, "scene_name": bl_scene.name,
              "skipped": [list(s) for s in notes], "extract_seconds": time.perf_counter() - t0,
              "features": features, "mesh_names": [m.name for m in core_scene.meshes],
              "width": core_scene.render.width, "height": core_scene.render.height,
              "triangles": core_scene.triangle_count, "lights": len(core_scene.lights), "runs": [],
              "dependencies": external.dependencies(reads), "localized": local,
              "missing_files": [f"{who}: {note}" for who, note in reads.notes()],
              # what the worker found missing, with the folders it allowed: the batch checks these
              # again outside its sandbox (a file outside is hidden in it, so it looks missing here)
              "missing": [{"owner": m.owner, "path": m.path} for m in reads.missing if not m.linked],
              "allowed": reads.folders if allowed is not None else None}
    timings = result["timings"] = {"file_open": t_open - t0, "extraction": time.perf_counter() - t_open}
    against = task.get("against") or ["nodes"]
    if "nodes" in against:
        _node_runs(bl_scene, core_scene, task, out, result)
    if "native" in against:
        t = time.perf_counter()
        result["native"] = _native_runs(bl_scene, task, out)
        timings["native"] = time.perf_counter() - t
    if task.get("ladder"):
        t = time.perf_counter()
        result["ladder"] = _ladder_runs(bl_scene, task, out, result.get("native"))
        timings["ladder"] = time.perf_counter() - t
    t = time.perf_counter()
    _surface_ids(bl_scene, core_scene, task, out, result)
    timings["surface_ids"] = time.perf_counter() - t
    result["seconds"] = time.perf_counter() - t0
    return result


def _node_runs(bl_scene, core_scene, task, out: Path, result: dict) -> None:
    """Every run against the node setup: one render per engine for all the shading modes (and
    the surface ids), or with ``task["render_per_mode"]`` one build and render per mode."""
    if task.get("render_per_mode"):
        return _node_runs_per_mode(bl_scene, core_scene, task, out, result)
    modes, engines = list(task["shadings"]), list(task["engines"])
    t = time.perf_counter()
    with contextlib.ExitStack() as stack:
        try:
            setup = stack.enter_context(mode_setup(bl_scene, core_scene, modes, surface=True))
        except Exception:  # noqa: BLE001 - e.g. the combined pass's mode refused: each mode on its own says why
            return _node_runs_per_mode(bl_scene, core_scene, task, out, result)
        built = [m for m in modes if m not in setup.errors]
        build = (time.perf_counter() - t) / max(1, len(built) * len(engines))  # one setup serves every run
        _note_build(result, list(setup.build.notes) + list(setup.aov.notes))
        surfaces = result.setdefault("surface_ids", {"objects": None, "engines": {}})
        for engine in engines:
            entries = []
            for shading in modes:
                entry = {"engine": engine, "shading": shading, "build_seconds": build}
                if shading in setup.errors:
                    entry.update(ok=False, error=f"building the {shading} node setup failed: {setup.errors[shading]}")
                else:
                    entries.append(entry)
                result["runs"].append(entry)
            if not entries:
                continue
            try:
                done = render_modes(bl_scene, setup, engine, out / f"{engine}-modes.exr")
                (out / f"{engine}-modes.exr").unlink()
            except Exception as e:  # noqa: BLE001 - this engine's runs fail, the rest go on
                for entry in entries:
                    entry.update(ok=False, error=f"{engine} render failed: {type(e).__name__}: {e}")
                continue
            for entry in entries:
                run_dir = out / f"{engine}-{entry['shading']}"
                run_dir.mkdir(exist_ok=True)
                # read once by the batch and removed (blender.exr stays): stored, not compressed
                save_npz(run_dir / "blender.npz", 0, rgba=done.images[entry["shading"]])
                # the one render's time, shared by the runs it serves
                entry.update(ok=True, error=None, blender_seconds=float(done.seconds) / len(entries),
                             renders_shared=len(entries))
            if done.surface is not None:
                save_npz(out / f"{engine}-surface.npz", ids=done.surface[0])
                surfaces["objects"] = done.surface[1]
                surfaces["engines"][engine] = {"ok": True, "error": None, "from_render": True}


def _note_build(result: dict, notes) -> None:
    """The node setup's notes ("<datablock>: what it leaves out") join the file's notes, once."""
    skipped = result.setdefault("skipped", [])
    for note in notes:
        name, _, why = str(note).partition(": ")
        entry = [name, f"node setup: {why}"] if why else ["node setup", name]
        if entry not in skipped:
            skipped.append(entry)


def _node_runs_per_mode(bl_scene, core_scene, task, out: Path, result: dict) -> None:
    for shading in task["shadings"]:
        t = time.perf_counter()
        try:
            _note_build(result, build_nodes(bl_scene, core_scene, mode=shading).notes)
        except Exception as e:  # noqa: BLE001 - the run fails, the others go on
            for engine in task["engines"]:
                result["runs"].append({"engine": engine, "shading": shading, "ok": False,
                                       "error": f"building the {shading} node setup failed: {e}"})
            continue
        build = (time.perf_counter() - t) / len(task["engines"])  # one setup serves every engine
        for engine in task["engines"]:
            run_dir = out / f"{engine}-{shading}"
            run_dir.mkdir(exist_ok=True)
            entry = {"engine": engine, "shading": shading, "build_seconds": build}
            try:
                _, seconds = render(bl_scene, engine, run_dir / "blender.exr")
                if not (run_dir / "blender.exr").exists():
                    raise RuntimeError("the Blender render wrote no image")
                entry.update(ok=True, error=None, blender_seconds=float(seconds))
            except Exception as e:  # noqa: BLE001
                entry.update(ok=False, error=f"{engine} render failed: {type(e).__name__}: {e}")
            result["runs"].append(entry)
    restore(bl_scene)


def native_core_scene(bl_scene, as_is: bool = False):
    """The core scene standing for Blender's own rendering: the default mapping everywhere,
    and neither the scene's Phong fog nor its toon bands (Blender's own materials have
    neither: they exist only in the Phong node setups); in the isolating configuration without
    the world's light (Blender renders none), so no global ambient term either."""
    core_scene, skipped = extract(bl_scene, mapping_only=True)
    core_scene = replace(core_scene, fog=replace(core_scene.fog, mode="off"),
                         shading=replace(core_scene.shading, toon=False))
    if not as_is:
        core_scene = replace(core_scene, ambient=(0.0, 0.0, 0.0))
    return core_scene, skipped


def _native_runs(bl_scene, task, out: Path) -> dict:
    import json  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    as_is = bool(task.get("native_as_is"))
    shadows = bool(task.get("native_shadows")) and not as_is  # hard shadows kept (the core renders --shadows)
    save_scene = core_module("scenefile").save_scene
    info = {"config": "as-is" if as_is else "isolated", "shadows": shadows, "engines": {}}
    core_scene, _ = native_core_scene(bl_scene, as_is)
    save_scene(core_scene, out / "native" / "scene")
    for engine in task["engines"]:
        run_dir = out / f"{engine}-native"
        run_dir.mkdir(exist_ok=True)
        entry = info["engines"][engine] = {"ok": False, "error": None}
        try:
            rgba, seconds, passes = render_native(bl_scene, engine, run_dir / "render.exr", as_is=as_is, seed=0,
                                                  shadows=shadows)
            save_npz(run_dir / "blender.npz", rgba=rgba)
            seconds_again = 0.0
            if render_setup.engine_id(engine) == "CYCLES" or as_is:
                # the noise floor's second render: Cycles with another seed; EEVEE has no seed, and
                # its isolating configuration renders the same image twice (tests/blender/
                # test_blender_native_floor.py), so it is rendered once there and its floor is 0
                again, seconds_again, _ = render_native(bl_scene, engine, run_dir / "render.exr", as_is=as_is,
                                                        seed=1, shadows=shadows)
                save_npz(run_dir / "blender-seed1.npz", rgba=again)
            for p in run_dir.glob("render*.exr"):
                p.unlink()
            entry.update(ok=True, blender_seconds=float(seconds), floor_seconds=float(seconds_again), passes=passes)
        except Exception as e:  # noqa: BLE001 - this engine's native runs fail, the rest go on
            entry["error"] = f"{engine} native render failed: {type(e).__name__}: {e}"
            continue
        try:
            from . import probes  # noqa: PLC0415 - the probe renders of the fit

            t = time.perf_counter()
            fits = probes.fit_scene_materials(bl_scene, core_scene, engine, core_scene.shading.specular,
                                              cache_dir=task.get("fit_cache"), ranges=task.get("fit") or "opengl",
                                              other_models=False)  # a batch uses the scene's model only
            core_module("files").write_text(run_dir / "fits.json", json.dumps(fits, indent=1))
            entry["fit_seconds"] = time.perf_counter() - t
        except Exception as e:  # noqa: BLE001 - the default mapping's comparison goes on without it
            entry["fit_error"] = f"fitting Phong parameters failed: {type(e).__name__}: {e}"
    return info


def _ladder_runs(bl_scene, task, out: Path, native: dict | None) -> dict:
    """The ladder's Blender rungs per engine (ladder.py) into ``<engine>-ladder/``, in this one
    process and scene load; the isolating rung reuses the native run's two renders."""
    from . import ladder  # noqa: PLC0415

    info = {"engines": {}}
    for engine in task["engines"]:
        native_dir = out / f"{engine}-native"
        isolated = None
        if (native or {}).get("engines", {}).get(engine, {}).get("ok"):
            isolated = (native_dir / "blender.npz", native_dir / "blender-seed1.npz")
            if not isolated[1].exists():  # EEVEE's isolating configuration: one image (no seed)
                isolated = (isolated[0], None)
        try:
            done = ladder.render_ladder(bl_scene, engine, out / f"{engine}-ladder",
                                        samples=int(task.get("ladder_samples") or ladder.SAMPLES), isolated=isolated,
                                        alone=bool(task.get("ladder_alone", True)))
            for r in done["rungs"]:  # paths relative to the scene folder (the batch moves it)
                r["files"] = {k: os.path.relpath(v, out) for k, v in r["files"].items()}
            info["engines"][engine] = {"ok": True, "error": None, **done}
        except Exception as e:  # noqa: BLE001 - this engine's ladder fails, the rest go on
            info["engines"][engine] = {"ok": False, "error": f"{engine} ladder failed: {type(e).__name__}: {e}"}
    return info


def _surface_ids(bl_scene, core_scene, task, out: Path, result: dict) -> None:
    """Which surface each pixel shows (the batch counts pixels showing different surfaces apart)."""
    import numpy as np  # noqa: PLC0415

    surfaces = result.setdefault("surface_ids", {"objects": None, "engines": {}})
    for engine in task["engines"]:
        if (surfaces["engines"].get(engine) or {}).get("ok"):
            continue  # an AOV of the node runs' render already
        try:
            ids, objects = surface_ids(bl_scene, core_scene, engine, out / f"{engine}-surface.exr")
            save_npz(out / f"{engine}-surface.npz", ids=ids)
            (out / f"{engine}-surface.exr").unlink()
            surfaces["objects"] = objects
            surfaces["engines"][engine] = {"ok": True, "error": None}
        except Exception as e:  # noqa: BLE001 - the comparison goes on without it
            surfaces["engines"][engine] = {"ok": False, "error": f"{type(e).__name__}: {e}"}
            if "Blender 4.2" in str(e):  # not this version: no other engine will do better
                surfaces["error"] = f"{type(e).__name__}: {e}"
                break
    restore(bl_scene)
