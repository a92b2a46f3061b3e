"""The ladder, Blender's side: the file as saved, then one approximation removed per rung, down to
the isolating configuration (render_setup.native_settings_list) with the file's own materials.

The rungs and their order are phong_core.ladder.RUNGS (the core's rungs follow there); here each
Blender rung is a list of (owner, attribute, value) triples, applied on top of the previous rungs'
(the chain) or alone on top of the file as saved (order dependence):

    as_saved       the file's own settings; only the output (linear EXR, coverage in alpha, the
                   batch's size) and colour management are set (native_settings_list(as_is)),
                   and Cycles' samples capped at ``samples`` (the ladder's cost stays bounded)
    no_camera      no depth of field, no motion blur
    point_sampled  the pixel filter a box of 0.01 px (Cycles; EEVEE: filter size 0): every sample
                   through the pixel centre, as the core samples, no antialiasing of edges (of
                   objects, of a spot light's cone, of a shadow)
    direct_only    Cycles: max bounces 0; EEVEE: no ambient occlusion, screen-space
                   reflections, ray tracing or fast GI
    no_shadows     no object casts a shadow, no light casts one
    point_lights   point and spot radius 0, sun angle 0; area lights stay Blender's area lights
                   (as the isolating render keeps them) until ``area_grid``
    no_world       no world light on surfaces (the course's ambient term is the core's)
    isolated       the isolating configuration itself (exact: one sample per light, summed;
                   emission lighting nothing else, volumes muted): what is left over is the
                   noise of the samples and those last switches. With area lights (Cycles) their
                   passes are rendered at the ladder's samples instead (``render_isolated``): an
                   area light is sampled over its area, noisy at one sample
    area_grid      the isolating configuration with every area light replaced by the grid of
                   point lights the core lights with (extract._area_light: the same points, from
                   mapping.area_grid_budget, and each point's direction): each point a Blender
                   area light of negligible size (a one-sided cosine emitter, the core's spot of
                   cut-off 90 degrees and exponent 1) with an equal share of the light's power,
                   spread 180 degrees (the core does not model spread); skipped without area lights

API (pipeline.run_task and the add-on's ladder operator call it):

    rung_triples(bl_scene, engine, key) -> list      the triples of that rung alone
    chain_triples(bl_scene, engine, key, *, samples, seed, alone=False) -> list
                                                     what a render of that rung applies
    skip_reason(bl_scene, engine, key) -> str | None a rung that changes nothing for this file
    cannot_render(bl_scene, engine) -> str | None    why this Blender cannot render the file as saved
    area_grid_plan(bl_scene) -> (plan, why)          each area light's grid of points as the core has it
    area_grid_lights(bl_scene, plan)                 a context: the area lights replaced by their grids
    render_ladder(bl_scene, engine, out_dir, *, samples, isolated=None, alone=True, settings=()) -> dict
                                                     every Blender rung rendered (two seeds), or
                                                     skipped with its reason
    render_ladder_steps(...)                         the same as a generator, one render per step
                                                     (the add-on's Run Ladder shows its progress)

Runs in Blender 3.4 to 5.x; every setting is given back afterwards (render_setup.applied).
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import bpy
import numpy as np

from . import render_setup, renders, unmodelled
from .core import module as core_module

SAMPLES = 16  # the default cap on the file's own Cycles samples in the ladder's Blender rungs
GRID_POINT_SIZE = 1e-3  # a grid point's size, a fraction of its area light's: a point to 1e-6 of its light
NATIVE_RUNGS = ("isolated", "area_grid")  # rendered by renders.render_native, not from triples


def blender_rungs() -> list[str]:
    return [r.key for r in core_module("ladder").RUNGS if r.side == "blender"]


def _lights(bl_scene):
    return [ob for ob in bl_scene.objects if ob.type == "LIGHT" and not ob.hide_render]


def rung_triples(bl_scene, engine: str, key: str) -> list:
    """(owner, attribute, value) triples that remove this rung's approximation alone."""
    engine = render_setup.engine_id(engine)
    out: list = []
    if key == "as_saved":
        return out
    if key == "no_camera":
        cam = bl_scene.camera
        if cam is not None and cam.type == "CAMERA" and getattr(cam.data, "dof", None) is not None:
            out.append((cam.data.dof, "use_dof", False))
        out.append((bl_scene.render, "use_motion_blur", False))
        if engine != "CYCLES":
            out.append((bl_scene.eevee, "use_motion_blur", False))
        return out
    if key == "point_sampled":
        if engine == "CYCLES":
            c = bl_scene.cycles
            return [(c, "pixel_filter_type", "BOX"), (c, "filter_width", 0.01), (c, "use_pixel_jitter", False)]
        return [(bl_scene.render, "filter_size", 0.0)]
    if key == "direct_only":
        if engine == "CYCLES":
            return [(bl_scene.cycles, "max_bounces", 0)]
        e = bl_scene.eevee
        return [(e, a, False) for a in ("use_gtao", "use_ssr", "use_raytracing", "use_fast_gi")]
    if key == "no_shadows":
        for ob in bl_scene.objects:
            if hasattr(ob, "visible_shadow"):
                out.append((ob, "visible_shadow", False))
            if ob.type == "LIGHT":
                out.append((ob.data, "use_shadow", False))
                cycles = getattr(ob.data, "cycles", None)
                if cycles is not None:
                    out.append((cycles, "cast_shadow", False))  # Blender 3.x's Cycles switch
        if engine != "CYCLES":
            out += [(bl_scene.eevee, "use_shadows", False), (bl_scene.eevee, "use_soft_shadows", False)]
        return out
    if key == "point_lights":
        for ob in _lights(bl_scene):
            out += _point_light(ob)
        return out
    if key == "no_world":
        return [(bl_scene, "world", None)]
    if key in NATIVE_RUNGS:  # rendered by renders.render_native, not by triples
        return out
    raise ValueError(f"unknown Blender rung {key!r}; rungs: {', '.join(blender_rungs())}")


def _point_light(ob) -> list:
    """A light as a point: what the isolating configuration sets (radius 0, sun angle 0). Area
    lights keep their size, as the isolating render keeps them: the ``area_grid`` rung replaces
    each by the core's grid of point lights (``area_grid_lights``)."""
    light = ob.data
    if light.type in ("POINT", "SPOT"):
        return [(light, "shadow_soft_size", 0.0)]
    if light.type == "SUN":
        return [(light, "angle", 0.0)]
    return []


def _as_saved(bl_scene, engine: str, samples: int, seed: int) -> list:
    out = render_setup.native_settings_list(bl_scene, engine, as_is=True, seed=seed)
    if engine == "CYCLES":
        out.append((bl_scene.cycles, "samples", max(1, min(int(bl_scene.cycles.samples), int(samples)))))
    else:
        e = bl_scene.eevee
        out.append((e, "taa_render_samples", max(1, min(int(e.taa_render_samples), int(samples)))))
    return out


def chain_triples(bl_scene, engine: str, key: str, *, samples: int = SAMPLES, seed: int = 0,
                  alone: bool = False) -> list:
    """Everything a render of rung ``key`` applies: the file as saved (samples capped), then each
    rung's triples up to ``key`` in order (``alone``: only ``key``'s)."""
    engine = render_setup.engine_id(engine)
    keys = blender_rungs()
    if key not in keys or key in NATIVE_RUNGS:
        raise ValueError(f"rung {key!r} is not rendered from triples; rungs: "
                         f"{', '.join(k for k in keys if k not in NATIVE_RUNGS)}")
    out = _as_saved(bl_scene, engine, samples, seed)
    for k in ([key] if alone else keys[:keys.index(key) + 1]):
        out += rung_triples(bl_scene, engine, k)
    if engine == "CYCLES":
        out.append((bl_scene.cycles, "seed", int(seed)))  # after anything that might have set it
    return out


# ----------------------------------------------------------------------------- area lights -> the core's grid
def area_grid_plan(bl_scene) -> tuple[list, str | None]:
    """Each emitting area light with the grid of point lights the core lights with in its place,
    read from the core's own extraction of the scene (extract.extract_scene, the default
    mapping: the same grid points, the same directions, the same budget of grid points for all
    the scene's area lights): ([{"object", "points": [(position, direction)], "note"}], None), or
    ([], why) when there is none to replace (no area light; area lights that come from instances
    have no switch of their own to turn the original off)."""
    from . import extract  # noqa: PLC0415

    areas = [ob for ob in _lights(bl_scene) if ob.data.type == "AREA"]
    if not areas:
        return [], "the file has no area light"
    core_scene, skipped = extract.extract_scene(bl_scene, shading="phong", mapping_only=True)
    points: dict = {}
    for light in core_scene.lights:
        if extract.AREA_GRID not in light.name:
            continue
        label = light.name.split(extract.AREA_GRID, 1)[0]
        points.setdefault(label, []).append((tuple(light.position), tuple(light.direction)))
    by_name = {ob.name: ob for ob in areas}
    if any(label not in by_name for label in points):
        return [], "its area lights come from instances (no switch of their own turns them off)"
    notes = dict(skipped)
    plan = [{"object": by_name[label], "points": pts, "note": notes.get(label, "")} for label, pts in points.items()]
    if not plan:
        why = "; ".join(f"{ob.name}: {notes.get(ob.name, 'not extracted')}" for ob in areas)
        return [], f"no area light emits ({why})"
    return plan, None


@contextlib.contextmanager
def area_grid_lights(bl_scene, plan):
    """Within: every area light of ``plan`` switched off (hide_render) and replaced by its grid,
    one Blender area light per point (a copy of the light's data: colour, temperature, exposure,
    diffuse and specular factors, shadow switches; its power split equally over the points;
    square, ``GRID_POINT_SIZE`` of the light's size, spread 180 degrees), facing the point's
    direction, with the light's light linking. Removed afterwards, the originals given back."""
    from mathutils import Matrix, Vector  # noqa: PLC0415

    from . import render_setup  # noqa: PLC0415

    made_obs, made_data = [], []
    try:
        for item in plan:
            src = item["object"]
            data = src.data
            size = max(float(data.size), float(getattr(data, "size_y", 0.0)) if data.shape in ("RECTANGLE", "ELLIPSE")
                       else 0.0)
            scale = max(src.matrix_world.to_scale()) if size else 1.0
            n = len(item["points"])
            for k, (position, direction) in enumerate(item["points"]):
                light = data.copy()
                made_data.append(light)
                light.energy = float(data.energy) / n
                light.shape = "SQUARE"
                light.size = max(1e-6, GRID_POINT_SIZE * size * scale)
                if hasattr(light, "spread"):
                    light.spread = 3.141592653589793
                ob = bpy.data.objects.new(f"{src.name} grid {k + 1} of {n}", light)
                made_obs.append(ob)
                rot = Vector(direction).to_track_quat("-Z", "Y").to_matrix().to_4x4()
                ob.matrix_world = Matrix.Translation(Vector(position)) @ rot
                linking, src_linking = getattr(ob, "light_linking", None), getattr(src, "light_linking", None)
                if linking is not None and src_linking is not None:
                    for attr in ("receiver_collection", "blocker_collection"):
                        setattr(linking, attr, getattr(src_linking, attr))
                bl_scene.collection.objects.link(ob)
        with render_setup.applied(bl_scene, [(item["object"], "hide_render", True) for item in plan]):
            yield made_obs
    finally:
        for ob in made_obs:
            bpy.data.objects.remove(ob)
        for light in made_data:
            bpy.data.lights.remove(light)


def render_isolated(bl_scene, engine, out_path, *, seed: int = 0, samples: int = SAMPLES):
    """The isolating configuration as renders.render_native renders it (one pass per light), each
    area light's pass at ``samples`` samples instead of one (an area light is sampled over its
    area: noisy at one sample; a point light's pass stays exact at one). Returns (rgba, seconds)."""
    rgba, seconds, _ = renders.render_native(bl_scene, engine, out_path, seed=seed, area_samples=samples)
    return rgba, seconds


# ----------------------------------------------------------------------------- what a file needs
def _geometry(bl_scene):
    return [ob for ob in bl_scene.objects if ob.type not in ("LIGHT", "CAMERA", "EMPTY", "LIGHT_PROBE", "SPEAKER")
            and not ob.hide_render and not unmodelled.volume_only(ob)]


def _one_convex_object(bl_scene) -> bool:
    """Whether the scene's geometry is a single closed convex mesh, or a single flat one (no
    surface then sees another surface, or another part of itself: no shadows on it, no indirect
    light). False when unsure."""
    objs = _geometry(bl_scene)
    if len(objs) != 1 or objs[0].type != "MESH":
        return False
    if bl_scene.as_pointer() != bpy.context.scene.as_pointer():
        return False
    ob = objs[0].evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = ob.to_mesh()
    try:
        n_v, n_f = len(mesh.vertices), len(mesh.polygons)
        if n_v < 4 or n_f < 4 or n_v * n_f > 1_000_000:
            return False
        v = np.empty(n_v * 3)
        mesh.vertices.foreach_get("co", v)
        c, nrm = np.empty(n_f * 3), np.empty(n_f * 3)
        mesh.polygons.foreach_get("center", c)
        mesh.polygons.foreach_get("normal", nrm)
        edges_open = _open_edges(mesh)
    finally:
        ob.to_mesh_clear()
    v, c, nrm = v.reshape(-1, 3), c.reshape(-1, 3), nrm.reshape(-1, 3)
    size = float(np.ptp(v, axis=0).max()) or 1.0
    # convex: every vertex on the inner side of every face's plane (object space: an affine map keeps it)
    side = np.einsum("fk,fvk->fv", nrm, v[None] - c[:, None])
    if edges_open:  # an open surface shows its back faces too: only a flat one never sees itself
        return bool(np.abs(side).max() <= 1e-5 * size)
    return bool(side.max() <= 1e-5 * size)


def _open_edges(mesh) -> bool:
    counts: dict = {}
    for p in mesh.polygons:
        vs = list(p.vertices)
        for a, b in zip(vs, vs[1:] + vs[:1]):
            e = (a, b) if a < b else (b, a)
            counts[e] = counts.get(e, 0) + 1
    return any(n != 2 for n in counts.values())


def _world_lights(world) -> bool:
    """Whether the world sends light onto surfaces (False: none, or black, or strength 0)."""
    if world is None:
        return False
    if not unmodelled._uses_nodes(world):
        return any(float(x) > 0.0 for x in world.color[:3])
    outs = unmodelled._outputs(world.node_tree, "OUTPUT_WORLD")
    if not outs:
        return False
    surf = outs[0].inputs.get("Surface")
    if surf is None or not surf.is_linked:
        return False
    node = surf.links[0].from_node
    if node.type != "BACKGROUND":
        return True  # a mix, an emission, a group: not known from here
    color, strength = node.inputs.get("Color"), node.inputs.get("Strength")
    if strength is not None and not strength.is_linked and float(strength.default_value) == 0.0:
        return False
    return color is None or color.is_linked or any(float(x) > 0.0 for x in color.default_value[:3])


def skip_reason(bl_scene, engine: str, key: str) -> str | None:
    """Why rung ``key`` changes nothing for this file (it is then not rendered), or None."""
    engine = render_setup.engine_id(engine)
    if key == "no_camera":
        cam = bl_scene.camera
        dof = cam is not None and cam.type == "CAMERA" and getattr(cam.data, "dof", None) is not None \
            and cam.data.dof.use_dof
        if not dof and not bl_scene.render.use_motion_blur:
            return "the file has no depth of field and no motion blur"
    elif key == "point_sampled":
        c = bl_scene.cycles
        if engine == "CYCLES" and c.pixel_filter_type == "BOX" and c.filter_width <= 0.01:
            return "the file's pixel filter is a box of 0.01 px already (one point per pixel)"
        if engine != "CYCLES" and bl_scene.render.filter_size == 0.0:
            return "the file's filter size is 0 already (one point per pixel)"
    elif key == "direct_only":
        if engine == "CYCLES" and bl_scene.cycles.max_bounces == 0:
            return "the file renders direct light only (Cycles max bounces 0)"
        if engine != "CYCLES" and not any(getattr(bl_scene.eevee, a, False)
                                          for a in ("use_gtao", "use_ssr", "use_raytracing", "use_fast_gi")):
            return "EEVEE's ambient occlusion, reflections, ray tracing and fast GI are off in the file"
        if _one_convex_object(bl_scene) and not _see_through(bl_scene):
            return "one convex or flat object: no light reaches it by way of another surface"
    elif key == "no_shadows":
        lights_cast = any(getattr(ob.data, "use_shadow", True) for ob in _lights(bl_scene))
        if not _geometry(bl_scene) or not any(getattr(ob, "visible_shadow", True) for ob in _geometry(bl_scene)):
            return "no object casts a shadow"
        if not lights_cast and not _world_lights(bl_scene.world):
            return "no light casts a shadow and the world sends no light"
        if _one_convex_object(bl_scene):
            return "one convex or flat object: it casts no shadow on itself"
    elif key == "point_lights":
        soft = [ob.name for ob in _lights(bl_scene) if _point_light(ob)
                and any(float(getattr(o, a)) != v for o, a, v in _point_light(ob))]
        if not soft:
            areas = [ob.name for ob in _lights(bl_scene) if ob.data.type == "AREA"]
            return "every point, spot and sun light is a point already (radius 0, sun angle 0)" + (
                f"; its area lights ({', '.join(areas[:3])}{', ...' if len(areas) > 3 else ''}) are replaced by "
                "the core's grid at the area_grid rung" if areas else "")
    elif key == "area_grid":
        if not any(ob.data.type == "AREA" for ob in _lights(bl_scene)):
            return "the file has no area light"
    elif key == "no_world":
        if bl_scene.world is None:
            return "the file has no world"
        if not _world_lights(bl_scene.world):
            return f"world '{bl_scene.world.name}' sends no light (black or strength 0)"
    return None


def cannot_render(bl_scene, engine: str) -> str | None:
    """Why this Blender cannot render the file as saved (the ladder's first rung), or None:
    Cycles' denoising on in a build with no denoiser (Debian's Blender 3.4 has no
    OpenImageDenoise: its render fails with "Build without OpenImageDenoiser")."""
    if render_setup.engine_id(engine) != "CYCLES":
        return None
    c = bl_scene.cycles
    if getattr(c, "use_denoising", False) and not getattr(c, "denoiser", "x"):
        return (f"scene '{bl_scene.name}': Cycles denoising is on (Render > Sampling > Render > Denoise) and this "
                f"Blender {bpy.app.version_string} has no denoiser: the file as saved cannot be rendered here; "
                "turn Denoise off for the ladder")
    return None


def _see_through(bl_scene) -> bool:
    kinds = {f["kind"] for f in unmodelled.scan(bl_scene)}
    return bool(kinds & {"transparency", "transmission", "subsurface", "object_volume", "world_volume"})


# ----------------------------------------------------------------------------- render
def render_ladder(bl_scene, engine, out_dir, *, samples: int = SAMPLES, isolated=None, alone: bool = True,
                  seeds=(0, 1), only=None, settings=()) -> dict:
    """Render every Blender rung of ``bl_scene`` with ``engine`` into ``out_dir``: per rung
    ``<key>.npz`` and ``<key>-seed1.npz`` (rgba; the noise floor; EEVEE: only for the file as
    saved when its two seeds give one image, its rungs are then deterministic), and with ``alone``
    ``<key>-alone.npz`` (that approximation alone removed from the file as saved). A rung that
    changes nothing for the file is skipped with its reason. ``isolated``: the isolating
    configuration's two renders already made (paths of two .npz; the second None where the
    engine renders one image for it), else rendered here. ``only``:
    the rungs to render (the others skipped, "not asked for"; the file as saved always).
    ``settings``: (owner, attribute, value) triples in force for every render and every check
    (the add-on's smaller size), given back after each.

    Returns {"rungs": [{"key", "status": "rendered" | "skipped", "reason", "seconds",
    "files": {...}}], "samples", "seconds"}; the area_grid rung also lists its "grid" (per area
    light its name, the number of points and the extraction's note naming the grid). ``render_ladder_steps`` is the same one render at
    a time."""
    steps = render_ladder_steps(bl_scene, engine, out_dir, samples=samples, isolated=isolated, alone=alone,
                                seeds=seeds, only=only, settings=settings)
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value


def _jobs(key: str, deterministic: bool, alone: bool, seeds) -> list:
    """(name, seed, alone, file name) of each render of a rung made from triples."""
    jobs = [("seed0", seeds[0], False, f"{key}.npz")]
    if not deterministic:
        jobs.append(("seed1", seeds[1], False, f"{key}-seed1.npz"))
    if alone and key != "as_saved":
        jobs.append(("alone", seeds[0], True, f"{key}-alone.npz"))
    return jobs


def render_ladder_steps(bl_scene, engine, out_dir, *, samples: int = SAMPLES, isolated=None, alone: bool = True,
                        seeds=(0, 1), only=None, settings=()):
    """``render_ladder`` as a generator: before each render it yields ``(done, total, key, job)``
    (renders made so far, renders planned, the rung, "seed0" | "seed1" | "alone"), with every
    setting of the scene as it was (the renders' own settings are applied around each render
    and given back at once; closing the generator there leaves the scene untouched). Its return
    value is ``render_ladder``'s."""
    engine_name = render_setup.engine_id(engine)
    problem = cannot_render(bl_scene, engine_name)
    if problem:
        raise ValueError(problem)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    rungs = []
    exr = out_dir / "render.exr"
    deterministic, info = False, {}
    keys = blender_rungs()
    with render_setup.applied(bl_scene, settings):
        reasons = {key: None if key in ("as_saved", "isolated") else skip_reason(bl_scene, engine_name, key)
                   for key in keys}
        for key in keys:
            if only is not None and key not in only and key != "as_saved":
                reasons[key] = "not asked for"
        plan = []
        if not reasons.get("area_grid"):
            try:
                plan, reasons["area_grid"] = area_grid_plan(bl_scene)
            except Exception as e:  # noqa: BLE001 - an extraction error: the rung is skipped with it
                reasons["area_grid"] = f"the core's extraction of the scene failed: {e}"
    grid_seeds = seeds if engine_name == "CYCLES" else seeds[:1]  # EEVEE's isolating render has no seed

    def planned():
        n = 0
        for key in keys:
            if reasons[key]:
                continue
            if key == "isolated":
                n += 0 if isolated is not None and not (plan and engine_name == "CYCLES") else len(seeds)
            elif key == "area_grid":
                n += len(grid_seeds) + bool(alone)
            else:
                n += len(_jobs(key, deterministic, alone, seeds))
        return n

    done = 0
    try:
        for key in keys:
            images: dict = {}
            entry = {"key": key, "status": "rendered", "reason": None, "seconds": 0.0, "files": {}}
            if reasons[key]:
                entry.update(status="skipped", reason=reasons[key])
                rungs.append(entry)
                continue
            t = time.perf_counter()
            if key == "isolated" and plan and engine_name == "CYCLES":
                # an area light is not exact at one sample per light (the native run's render):
                # rendered here at the ladder's samples, so the area_grid step stands above the noise
                for s, name in zip(seeds, ("seed0", "seed1")):
                    t_wait = time.perf_counter()
                    yield done, planned(), key, name
                    waited = time.perf_counter() - t_wait
                    t, t_all = t + waited, t_all + waited
                    with render_setup.applied(bl_scene, settings):
                        rgba, _ = render_isolated(bl_scene, engine_name, exr, seed=s, samples=samples)
                    done += 1
                    path = out_dir / (f"{key}.npz" if name == "seed0" else f"{key}-seed1.npz")
                    np.savez_compressed(path, rgba=rgba)
                    entry["files"][name] = str(path)
                entry["note"] = (f"each area light's pass at {int(samples)} samples, not the native run's one sample: "
                                 "an area light is sampled over its area, noisy at one sample")
            elif key == "isolated":
                if isolated is not None:
                    entry["files"] = {"seed0": str(isolated[0])}
                    if isolated[1] is not None:  # None: the engine renders one image for it (EEVEE)
                        entry["files"]["seed1"] = str(isolated[1])
                    entry["reused"] = "the native run's renders"
                else:
                    for s, name in zip(seeds, ("seed0", "seed1")):
                        t_wait = time.perf_counter()
                        yield done, planned(), key, name
                        waited = time.perf_counter() - t_wait  # the time between steps is not the rung's
                        t, t_all = t + waited, t_all + waited
                        with render_setup.applied(bl_scene, settings):
                            rgba, _, _ = renders.render_native(bl_scene, engine_name, exr, seed=s)
                        done += 1
                        path = out_dir / (f"{key}.npz" if name == "seed0" else f"{key}-seed1.npz")
                        np.savez_compressed(path, rgba=rgba)
                        entry["files"][name] = str(path)
            elif key == "area_grid":
                jobs = [(name, s, False, f"{key}.npz" if name == "seed0" else f"{key}-seed1.npz")
                        for s, name in zip(grid_seeds, ("seed0", "seed1"))]
                if alone:
                    jobs.append(("alone", seeds[0], True, f"{key}-alone.npz"))
                for name, seed, by_itself, fname in jobs:
                    t_wait = time.perf_counter()
                    yield done, planned(), key, name
                    waited = time.perf_counter() - t_wait
                    t, t_all = t + waited, t_all + waited
                    with render_setup.applied(bl_scene, settings), area_grid_lights(bl_scene, plan):
                        if by_itself:  # the file as saved with its area lights as the grid
                            with render_setup.applied(bl_scene, chain_triples(bl_scene, engine_name, "as_saved",
                                                                              samples=samples, seed=seed)):
                                rgba, _ = render_setup.render_blender(bl_scene, engine_name, exr)
                        else:
                            rgba, _, _ = renders.render_native(bl_scene, engine_name, exr, seed=seed)
                    done += 1
                    np.savez_compressed(out_dir / fname, rgba=rgba)
                    entry["files"][name] = str(out_dir / fname)
                entry["grid"] = [{"light": item["object"].name, "points": len(item["points"]), "note": item["note"]}
                                 for item in plan]
            else:
                for name, seed, by_itself, fname in _jobs(key, deterministic, alone, seeds):
                    t_wait = time.perf_counter()
                    yield done, planned(), key, name
                    waited = time.perf_counter() - t_wait
                    t, t_all = t + waited, t_all + waited
                    with render_setup.applied(bl_scene, settings):
                        triples = chain_triples(bl_scene, engine_name, key, samples=samples, seed=seed,
                                                alone=by_itself)
                        with render_setup.applied(bl_scene, triples):
                            rgba, _ = render_setup.render_blender(bl_scene, engine_name, exr)
                    done += 1
                    np.savez_compressed(out_dir / fname, rgba=rgba)
                    entry["files"][name] = str(out_dir / fname)
                    images[name] = rgba
                if key == "as_saved" and engine_name != "CYCLES" and np.array_equal(images["seed0"], images["seed1"]):
                    # EEVEE's samples follow a fixed pattern: two seeds give one image, so the rungs
                    # after it are rendered once (their noise floor is 0, as measured here)
                    deterministic = True
                    info["deterministic"] = "the two seeds of the file as saved give the same image"
            entry["seconds"] = time.perf_counter() - t
            rungs.append(entry)
    finally:
        for p in out_dir.glob("render*.exr"):
            p.unlink()
    return {"rungs": rungs, "samples": int(samples), "seconds": time.perf_counter() - t_all, **info}
