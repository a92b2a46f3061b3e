"""The deterministic Blender render (REFERENCE.md, "Deterministic Cycles"), and rendering with it.

API (pipeline.py calls it; everything else goes through pipeline.render):

    deterministic_settings(bl_scene, engine, spp=1)
                                               context manager: applies the settings below,
                                               restores every value it changed on exit
    render_blender(bl_scene, engine, out_path) -> (rgba float32 (H, W, 4), seconds)
    render_surface_ids(bl_scene, engine, out_path) -> (H, W, 2) int32 (object number, polygon)
    decode_surface_ids(rgba) -> (H, W, 2) int32
    engine_id(engine) -> Blender's identifier  'CYCLES' | 'EEVEE' (any Blender spelling)

Cycles: CPU, 1 sample, adaptive sampling and denoising off, pixel filter BOX of width 0.01
(the one sample goes through the pixel centre), max_bounces 0, fixed seed (not animated), light
threshold 0 (Cycles otherwise drops light samples below 0.01 at random),
film exposure 1, no sample clamping, no motion blur. EEVEE: 1 TAA render sample, filter size 0
(hard pixel-centre sampling), no bloom, AO, SSR, motion blur, shadows or ray tracing where the
version has them. Both: view transform 'Standard', look 'None', exposure 0, gamma 1, no curve
mapping, no white balance, dither 0, film_transparent (alpha = coverage), no compositing,
sequencer, border, Freestyle or multiview, OpenEXR RGBA 32-bit float (scene-linear). What the
core does not model and a render can leave out is left out: no depth of field, objects that
are only a volume hidden, the world's volume muted (unmodelled.py names them in the notes).

Settings a Blender version does not have are left alone (Blender 3.4 to 5.x are handled).
``render_blender`` must run inside ``deterministic_settings`` (it enters it itself when the
caller has not), writes the EXR atomically to ``out_path`` and reads it back with Blender's
image loader (no OpenImageIO needed), top row first like the core's images.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time

import bpy
import numpy as np

_ACTIVE: set = set()  # scenes (by pointer) currently inside deterministic_settings


def engine_id(engine: str) -> str:
    """Blender's render engine identifier for 'CYCLES' or 'EEVEE' (or any Blender spelling)."""
    e = str(engine).upper()
    if e == "CYCLES":
        return "CYCLES"
    if e in ("EEVEE", "BLENDER_EEVEE", "BLENDER_EEVEE_NEXT"):
        items = {i.identifier for i in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items}
        # 4.2 to 4.4 call the new EEVEE 'BLENDER_EEVEE_NEXT'; 3.x and 5.x call theirs 'BLENDER_EEVEE'
        return "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in items else "BLENDER_EEVEE"
    raise ValueError(f"engine {engine!r} is not CYCLES or EEVEE")


def _settings(bl_scene, engine: str, spp: int = 1):
    """(owner, attribute, value) triples, applied in order. ``spp`` > 1 (Cycles): that many
    samples, box filter of one pixel (each pixel's average, like the core's n x n grid)."""
    r = bl_scene.render
    vs = bl_scene.view_settings
    img = r.image_settings
    out = [
        (r, "engine", engine),
        (vs, "view_transform", "Standard"),
        (vs, "look", "None"),
        (vs, "exposure", 0.0),
        (vs, "gamma", 1.0),
        (vs, "use_curve_mapping", False),
        (vs, "use_white_balance", False),
        (r, "dither_intensity", 0.0),
        (r, "film_transparent", True),
        (r, "use_compositing", False),
        (r, "use_sequencer", False),
        (r, "use_border", False),
        (r, "use_crop_to_border", False),
        (r, "use_freestyle", False),
        (r, "use_multiview", False),
        (r, "use_motion_blur", False),
        (r, "use_file_extension", True),
        (r, "use_single_layer", True),
        *([(img, "media_type", "IMAGE")] if hasattr(img, "media_type") else []),  # 5.x: a file saved for
        # video output ('VIDEO') offers no image format ("Cannot write a single file with an animation format")
        (img, "file_format", "OPEN_EXR"),
        (img, "color_mode", "RGBA"),
        (img, "color_depth", "32"),
        (img, "exr_codec", "ZIP"),
        (img, "use_preview", False),
        (img, "color_management", "FOLLOW_SCENE"),
    ]
    if engine == "CYCLES":
        c = bl_scene.cycles
        out += [
            (c, "device", "CPU"),
            (c, "samples", int(spp)),
            (c, "use_adaptive_sampling", False),
            (c, "use_denoising", False),
            (c, "pixel_filter_type", "BOX"),
            (c, "filter_width", 0.01 if spp == 1 else 1.0),
            (c, "max_bounces", 0),
            (c, "seed", 0),
            (c, "use_animated_seed", False),
            (c, "film_exposure", 1.0),
            (c, "light_sampling_threshold", 0.0),  # no random termination of weak light samples
            (c, "sample_clamp_direct", 0.0),
            (c, "sample_clamp_indirect", 0.0),
            (c, "use_pixel_jitter", False),  # 5.x: no jitter of the pixel sample position
            (c, "use_layer_samples", "IGNORE"),
            (c, "film_transparent_glass", False),
            # SVM, not Open Shading Language: under OSL Cycles writes no AOV outputs (a public
            # file saved with OSL on gave every further mode and the surface ids as zeros); the
            # node setup and the file's built-in nodes shade alike under either. As saved keeps
            # the file's choice (its script nodes need OSL); unmodelled.scan names them.
            (c, "shading_system", False),
        ]
    else:
        e = bl_scene.eevee
        out += [
            (e, "taa_render_samples", 1),
            (r, "filter_size", 0.0),
            (e, "use_gtao", False),
            (e, "use_ssr", False),
            (e, "use_motion_blur", False),
            (e, "use_volumetric_lights", False),
            (e, "use_soft_shadows", False),
            (e, "use_shadows", False),
            (e, "use_raytracing", False),
            (e, "use_fast_gi", False),
            (e, "use_overscan", False),
        ]
        if bpy.app.version < (4, 2, 0):  # 4.2's EEVEE has no bloom, and writing its leftover
            out.append((e, "use_bloom", False))  # use_bloom clears 8 other EEVEE flags
    out += _unmodelled_off(bl_scene)
    return out


def _unmodelled_off(bl_scene):
    """What the core does not model and a render can leave out (unmodelled.py names each):
    the camera's depth of field, objects that are only a volume (hidden), holdouts and shadow
    catchers (switched off) and the world's volume (its link muted). "As saved" keeps them (none
    of these is in _OUTPUT_ONLY)."""
    from . import unmodelled  # noqa: PLC0415

    out = []
    cam = bl_scene.camera
    if cam is not None and cam.type == "CAMERA" and getattr(cam.data, "dof", None) is not None:
        out.append((cam.data.dof, "use_dof", False))
    out += [(ob, "hide_render", True) for ob in bl_scene.objects if unmodelled.volume_only(ob) and not ob.hide_render]
    # a holdout is a hole in the picture where the core draws a surface; a Cycles shadow catcher
    # draws only the shadows it catches
    out += [(ob, attr, False) for ob in bl_scene.objects if ob.type in unmodelled.HOLDOUT_TYPES
            for attr in ("is_holdout", "is_shadow_catcher") if getattr(ob, attr, False)]
    world = bl_scene.world
    if world is not None and world.node_tree is not None:
        out += [(lk, "is_muted", True) for lk in unmodelled.volume_links(bl_scene, world=True)
                if lk.id_data == world.node_tree]
    return out


@contextlib.contextmanager
def deterministic_settings(bl_scene, engine, spp: int = 1):
    """Apply the deterministic render configuration to ``bl_scene``; restore it afterwards.

    Yields the list of (owner, attribute) pairs that were set (for reports and tests)."""
    engine = engine_id(engine)
    if int(spp) < 1 or (int(spp) > 1 and engine != "CYCLES"):
        raise ValueError(f"spp {spp}: more than one sample is a Cycles setting (EEVEE renders 1)")
    with applied(bl_scene, _settings(bl_scene, engine, spp)) as saved:
        yield saved


# what "as saved" keeps of the deterministic configuration: the output (a linear float EXR with
# coverage in alpha, at the batch's size) and nothing that changes the picture itself
_OUTPUT_ONLY = {"engine", "view_transform", "look", "exposure", "gamma", "use_curve_mapping", "use_white_balance",
                "dither_intensity", "film_transparent", "use_compositing", "use_sequencer", "use_border",
                "use_crop_to_border", "use_multiview", "use_file_extension", "use_single_layer", "file_format",
                "color_mode", "color_depth", "exr_codec", "media_type", "use_preview", "color_management", "device", "seed",
                "use_animated_seed"}


def native_settings_list(bl_scene, engine: str, as_is: bool = False, seed: int = 0, shadows: bool = False):
    """(owner, attribute, value) triples of a render of the file's own materials and lights.

    Isolating (the default): the deterministic configuration, plus what takes a render down to
    the course's model: no shadows (every object invisible to shadow rays, every light casting
    none), emissive surfaces lighting nothing else (objects invisible to diffuse, glossy and
    transmission rays, materials' emission not sampled as a light), point and spot radius 0, sun angle 0, no world light on surfaces (a black world; the
    world stays out of the comparison, which covers surfaces only: film transparent), direct
    light only (Cycles max_bounces 0), EEVEE's light threshold at its smallest (lights are not
    cut off at an influence distance), no soft shadows and no back-face culling (EEVEE's; the core
    and Cycles draw faces seen from behind). ``as_is``: the file's own settings
    for everything that shapes the picture (samples, bounces, shadows, radii, world); only the
    output and its colour management are set. ``shadows`` (isolating only): the same, but with
    hard shadows kept, the core's ``--shadows`` model (phong_core/shadows.py): objects cast
    shadows, lights cast them from a point (radius 0, sun angle 0), and Cycles' shadow
    terminator offsets are 0 (its geometry offset, 0.1 by default, moves a smooth mesh's
    shadow rays off the flat triangles, which the core does not)."""
    engine = engine_id(engine)
    base = _settings(bl_scene, engine, 1)
    if as_is:
        out = [(o, a, v) for o, a, v in base if a in _OUTPUT_ONLY]
    else:
        out = list(base)
        for ob in bl_scene.objects:
            if shadows:
                out += [(ob, a, 0.0) for a in ("shadow_terminator_geometry_offset", "shadow_terminator_normal_offset",
                                                "shadow_terminator_shading_offset")]
                cyc = getattr(ob, "cycles", None)  # 3.x keeps them on the object's Cycles settings
                if cyc is not None and ob.type != "LIGHT":
                    out += [(cyc, a, 0.0) for a in ("shadow_terminator_geometry_offset", "shadow_terminator_offset")]
            elif hasattr(ob, "visible_shadow"):
                out.append((ob, "visible_shadow", False))
            if ob.type != "LIGHT":  # an emissive surface lights nothing else (the course's Ke is
                # its own colour only): unseen by the rays that would carry its light to others
                out += [(ob, a, False) for a in ("visible_diffuse", "visible_glossy", "visible_transmission")]
            if ob.type == "LIGHT":
                light = ob.data
                out += [(light, "use_shadow", bool(shadows)), (light, "shadow_soft_size", 0.0)]
                if light.type == "SUN":
                    out.append((light, "angle", 0.0))
                cycles = getattr(light, "cycles", None)
                if cycles is not None:
                    out.append((cycles, "cast_shadow", bool(shadows)))  # Blender 3.x's Cycles switch
        for mat in {slot.material for ob in bl_scene.objects for slot in getattr(ob, "material_slots", ())
                    if slot.material is not None}:
            cycles = getattr(mat, "cycles", None)  # and no light sampling of emissive meshes:
            if cycles is not None:  # Cycles would sample them as lights (noisy at 1 sample)
                out += [(cycles, "emission_sampling", "NONE"), (cycles, "sample_as_light", False)]  # 3.5+ / 3.4
            if getattr(mat, "use_backface_culling", False):  # EEVEE's only: the core and Cycles draw
                out.append((mat, "use_backface_culling", False))  # the faces seen from behind
        # a volume inside a surface (a volume-only object is hidden already): its link muted
        from . import unmodelled  # noqa: PLC0415

        out += [(lk, "is_muted", True) for lk in unmodelled.volume_links(bl_scene, world=False)]
        if engine != "CYCLES":
            out += [(bl_scene.eevee, "light_threshold", 1e-6), (bl_scene.eevee, "use_soft_shadows", False)]
    if engine == "CYCLES":
        out.append((bl_scene.cycles, "seed", int(seed)))
    return out


@contextlib.contextmanager
def applied(bl_scene, triples):
    """Set (owner, attribute, value) triples in order (skipping what this version lacks); give
    every old value back on exit. Yields the (owner, attribute) pairs that were set."""
    wanted = [(o, a, v) for o, a, v in triples if o is not None and hasattr(o, a)]
    # every old value is read before anything is set: setting one may change another
    # (switching the file format resets the colour depth)
    old_values = [getattr(o, a) for o, a, _ in wanted]
    saved = []
    try:
        for (owner, attr, value), old in zip(wanted, old_values):
            try:
                setattr(owner, attr, value)
            except (TypeError, ValueError, AttributeError):
                continue  # an enum item this version lacks: keep the user's value
            saved.append((owner, attr, old))
        _ACTIVE.add(bl_scene.as_pointer())
        yield [(o, a) for o, a, _ in saved]
    finally:
        _ACTIVE.discard(bl_scene.as_pointer())
        # reverse order, then once more in order: a value that depends on another (an image
        # format's colour depth on the format) is accepted once the other is back
        for pass_ in (reversed(saved), saved):
            for owner, attr, old in pass_:
                try:
                    if getattr(owner, attr) != old:
                        setattr(owner, attr, old)
                except (TypeError, ValueError, AttributeError):
                    pass


def render_blender(bl_scene, engine, out_path):
    """Render ``bl_scene`` with ``engine`` to the EXR ``out_path``. Returns (rgba, seconds).

    ``seconds`` times ``bpy.ops.render.render`` only (scene sync plus rendering)."""
    if bl_scene.as_pointer() not in _ACTIVE:
        with deterministic_settings(bl_scene, engine):
            return render_blender(bl_scene, engine, out_path)
    return _render_to(bl_scene, engine, out_path, read_exr)


def _render_to(bl_scene, engine, out_path, read):
    """One ``bpy.ops.render.render`` of ``bl_scene`` with ``engine`` into a temporary folder beside
    ``out_path`` (no '#' frame placeholders, no '//'), read with ``read(path)``, then moved to
    ``out_path``; the scene's output path is given back. Returns (what ``read`` returned, seconds
    of the render call alone)."""
    if bl_scene.camera is None:
        raise ValueError(f"scene '{bl_scene.name}' has no active camera")
    engine = engine_id(engine)
    if bl_scene.render.engine != engine:
        bl_scene.render.engine = engine
    out_path = os.path.abspath(os.fspath(out_path))
    os.makedirs(os.path.dirname(out_path), exist_ok=True)
    r = bl_scene.render
    saved_path = r.filepath
    tmpdir = tempfile.mkdtemp(prefix=".render_", dir=os.path.dirname(out_path))
    try:
        r.filepath = os.path.join(tmpdir, "render.exr")
        t0 = time.perf_counter()
        bpy.ops.render.render(write_still=True, scene=bl_scene.name)
        seconds = time.perf_counter() - t0
        written = r.filepath
        if not os.path.isfile(written):
            raise RuntimeError(f"Blender did not write {written} (render cancelled or failed; see the console)")
        result = read(written)
        os.replace(written, out_path)
    finally:
        r.filepath = saved_path
        shutil.rmtree(tmpdir, ignore_errors=True)
    return result, seconds


def read_exr(path) -> np.ndarray:
    """(H, W, 4) float32 of an RGBA EXR through Blender's image loader, row 0 = top."""
    img = bpy.data.images.load(os.fspath(path), check_existing=False)
    try:
        w, h = img.size
        if img.channels != 4:
            raise ValueError(f"{path}: expected RGBA, got {img.channels} channels")
        px = np.empty(w * h * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
    finally:
        bpy.data.images.remove(img)
    return np.ascontiguousarray(px.reshape(h, w, 4)[::-1])


def decode_surface_ids(rgba: np.ndarray) -> np.ndarray:
    """(H, W, 2) int32 (object number, polygon index) from a surface-id render (nodes.py
    ``build_surface_id_nodes``): channels (object, polygon // 1024, polygon % 1024) + 0.5;
    -1 where nothing was hit (alpha < 0.5)."""
    from .nodes_geometry import SURFACE_BASE  # noqa: PLC0415

    rgba = np.asarray(rgba)
    if rgba.dtype not in (np.float32, np.float64):
        rgba = rgba.astype(np.float64)
    # floor in the image's own precision (float32 to float64 is exact, floor too): no float64
    # copy of a 1080p image
    obj, hi, lo = (np.floor(rgba[..., k]).astype(np.int64) for k in range(3))
    bad = (obj < 0) | (hi < 0) | (lo < 0) | (hi >= SURFACE_BASE) | (lo >= SURFACE_BASE)
    empty = rgba[..., 3] < 0.5
    ids = np.empty(rgba.shape[:-1] + (2,), dtype=np.int32)
    hi *= SURFACE_BASE
    hi += lo
    ids[..., 0], ids[..., 1] = obj, hi
    ids[bad] = 0  # not an id (a surface without the id setup): unknown
    ids[empty] = -1
    return ids


def render_surface_ids(bl_scene, engine, out_path) -> np.ndarray:
    """Render the surface-id setup (``nodes.build_surface_id_nodes``, built by the caller) with
    the deterministic settings: which object and polygon each pixel shows, as Blender samples
    it (Cycles' ray, EEVEE's rasterizer). The EXR is kept at ``out_path``."""
    rgba, _ = render_blender(bl_scene, engine, out_path)
    return decode_surface_ids(rgba)


# ----------------------------------------------------------------------------- several passes
def _multilayer_settings(bl_scene):
    """(owner, attribute, value) triples writing every pass: an uncompressed multilayer EXR
    (Blender 5's ``media_type``, earlier versions' ``file_format``), 32-bit float."""
    img = bl_scene.render.image_settings
    out = [(img, "exr_codec", "NONE"), (img, "color_depth", "32")]
    if hasattr(img, "media_type"):
        return [(img, "media_type", "MULTI_LAYER_IMAGE"), (img, "file_format", "OPEN_EXR_MULTILAYER"), *out]
    return [(img, "file_format", "OPEN_EXR_MULTILAYER"), *out]


def render_passes(bl_scene, engine, out_path, passes=()) -> tuple[dict, float]:
    """Render ``bl_scene`` once with the deterministic settings (which must be in force, as for
    ``render_blender``) to the multilayer EXR ``out_path``; returns ({'combined': (H, W, 4),
    pass: (H, W, C) for each of ``passes`` (AOV names)}, seconds). A pass missing from the
    file is a RuntimeError naming it."""
    if bl_scene.as_pointer() not in _ACTIVE:
        with deterministic_settings(bl_scene, engine):
            return render_passes(bl_scene, engine, out_path, passes)
    try:
        with applied(bl_scene, _multilayer_settings(bl_scene)):
            channels, seconds = _render_multilayer(bl_scene, engine, out_path)
    finally:
        _ACTIVE.add(bl_scene.as_pointer())  # still inside the caller's deterministic_settings
    out = {"combined": _pass(channels, "Combined", "RGBA", out_path)}
    covered = int(np.count_nonzero(out["combined"][..., 3] > 0))
    for name in passes:
        out[name] = _pass(channels, name, "RGB", out_path)
        written = _written(channels, name)
        if covered and written is not None and not written.any():
            raise RuntimeError(f"{out_path}: the render wrote nothing to the AOV '{name}' though surfaces cover "
                               f"{covered} pixels ({engine_id(engine)}; Cycles writes no AOVs under the Open "
                               "Shading Language shading system)")
    return out, seconds


def _written(channels: dict, name: str):
    """Where the render wrote AOV ``name`` (its alpha, which Blender sets to 1 where a surface's
    AOV Output ran), or None when the pass has no alpha channel."""
    key = _channel(channels, name, "A")
    return None if key is None else channels[key] > 0


def _channel(channels: dict, name: str, letter: str):
    """The key of pass ``name``'s channel ``letter`` ('<layer>.<name>.<letter>'), or None."""
    return next((k for k in channels if k.endswith(f".{name}.{letter}") or k == f"{name}.{letter}"), None)


def _render_multilayer(bl_scene, engine, out_path):
    """One render written to the multilayer EXR ``out_path``: (its channels, seconds)."""
    return _render_to(bl_scene, engine, out_path, read_exr_channels)


def _pass(channels: dict, name: str, letters: str, path) -> np.ndarray:
    """(H, W, len(letters)) of pass ``name``: its channels '<layer>.<name>.<letter>'."""
    found = []
    for c in letters:
        key = _channel(channels, name, c)
        if key is None:
            raise RuntimeError(f"{path}: the render has no pass '{name}' (channel {c}; channels: "
                               f"{', '.join(sorted(channels)[:12])})")
        found.append(channels[key])
    return np.ascontiguousarray(np.stack(found, axis=-1), dtype=np.float32)


_EXR_TYPES = {0: np.dtype("<u4"), 1: np.dtype("<f2"), 2: np.dtype("<f4")}


def read_exr_channels(path) -> dict:
    """{channel name: (H, W) float32} of an uncompressed scanline OpenEXR file, single- or
    multi-part (what Blender writes as a multilayer EXR with the codec 'NONE'), row 0 = top.
    A part's channels are named '<part name>.<channel>' unless they already start with it.
    Anything else (compressed, tiled, deep, subsampled) is a ValueError naming the file."""
    import struct  # noqa: PLC0415

    data = memoryview(open(path, "rb").read())
    if bytes(data[:4]) != b"\x76\x2f\x31\x01":
        raise ValueError(f"{path}: not an OpenEXR file")
    flags = struct.unpack_from("<i", data, 4)[0]
    if flags & 0x200 or flags & 0x800:
        raise ValueError(f"{path}: tiled or deep OpenEXR is not read here")
    multipart = bool(flags & 0x1000)
    pos, headers = 8, []

    def cstring(p):
        end = bytes(data[p:p + 256]).index(b"\0")
        return bytes(data[p:p + end]).decode("latin-1"), p + end + 1

    while True:  # headers: attributes up to an empty name; multi-part: headers up to an empty one
        if multipart and data[pos] == 0:
            pos += 1
            break
        attrs = {}
        while True:
            name, pos = cstring(pos)
            if not name:
                break
            kind, pos = cstring(pos)
            size = struct.unpack_from("<i", data, pos)[0]
            attrs[name] = (kind, bytes(data[pos + 4:pos + 4 + size]))
            pos += 4 + size
        headers.append(attrs)
        if not multipart:
            break
    parts = []
    for attrs in headers:
        if attrs.get("compression", ("", b"\0"))[1][0] != 0:
            raise ValueError(f"{path}: compressed OpenEXR is not read here (write it with the codec 'NONE')")
        x0, y0, x1, y1 = struct.unpack("<4i", attrs["dataWindow"][1])
        chans, raw, p = [], attrs["channels"][1], 0
        while raw[p] != 0:
            end = raw.index(b"\0", p)
            cname = raw[p:end].decode("latin-1")
            ptype, _, xs, ys = struct.unpack_from("<iB3xii", raw, end + 1)
            if (xs, ys) != (1, 1):
                raise ValueError(f"{path}: subsampled channel {cname!r} is not read here")
            chans.append((cname, _EXR_TYPES[ptype]))
            p = end + 1 + 16
        part_name = attrs["name"][1].rstrip(b"\0").decode("latin-1") if "name" in attrs else ""
        parts.append((part_name, chans, x1 - x0 + 1, y1 - y0 + 1, y0))
    tables = []
    for _, _, _, h, _ in parts:  # one scanline per chunk without compression
        tables.append(np.frombuffer(data, dtype="<u8", count=h, offset=pos))
        pos += 8 * h
    out = {}
    for k, (part_name, chans, w, h, y0) in enumerate(parts):
        planes = {c: np.empty((h, w), dtype=np.float32) for c, _ in chans}
        for off in tables[k]:
            off = int(off) + (4 if multipart else 0)  # the chunk's part number
            y, _size = struct.unpack_from("<ii", data, off)
            p = off + 8
            for cname, dt in chans:
                planes[cname][y - y0] = np.frombuffer(data, dtype=dt, count=w, offset=p)
                p += w * dt.itemsize
        for cname, plane in planes.items():
            full = cname if not part_name or cname.startswith(part_name + ".") else f"{part_name}.{cname}"
            out[full] = plane
    return out
