"""Probe renders: Blender's own shading of materials on spheres, as samples for the Phong fit.

A probe is a temporary scene of the current file (the user's scenes and data are left as they
were; everything made here is removed afterwards): one smooth UV sphere of radius 1 per
material in a grid (one mesh, the materials linked per object), seen by an orthographic camera
along -Z, so V = +Z everywhere; one light per render, through ``renders.render_native`` (the
isolating configuration: direct light only, no shadows, no world). Each pixel's normal and
surface point are those of the mesh triangle its sample ray meets (the corner normals blended
barycentrically, as Blender shades smooth faces), with the engine's own rounding reproduced
(``engine_rounding``: Cycles' 2^-11 px sample offset and packed normals, EEVEE's 10-bit
normals; precision.py). Each covered pixel of sphere k in a render lit by light l gives one
sample for ``phong_core.fit``: N.L, R.V, N.H, the light's factor in the core's units (the
default mapping, mapping.py: Id = E / pi for a sun, P / (4 pi^2 d^2) for a point light) and the
radiance Blender rendered.

    ProbeLight(kind, direction=..., location=..., strength=..., colour=..., spot_size=..., target=...)
    FIT_LIGHTS                    the four suns a fit renders
    ProbeScene(materials, *, radius_px=48, segments=256, columns=None)   (None: no material)
        with ProbeScene([...]) as probe:          context manager; removes everything on exit
            probe.scene                           the temporary bpy Scene
            probe.render(light, engine, out_dir) -> rgba
            probe.samples(rgba, light, index=0, engine) -> [fit.Samples per sphere]
            probe.covered(rgba, engine) -> (sphere index, flat pixel index) of those samples
            probe.probe(lights, engine) -> [fit.Samples per sphere, all lights]
    fit_materials(materials, engine, models=('phong', 'blinn'), *, cache_dir=None, radius_px=48,
                  timings=None, ranges='opengl') -> {material key: {model: entry}}
    fit_scene_materials(bl_scene, core_scene, engine, specular_model, cache_dir=None, ranges='opengl',
                        other_models=True)
        -> {core material name: entry}      core_scene: an extraction of bl_scene (its materials
                                            are looked up by name_full; '(no material)': None)
    entry = {"ambient", "diffuse", "specular", "emission", "shininess", "specular_model", "ranges",
             "degenerate": None or why the fit was not used (the values are then the default mapping's),
             "error": {"default": {mean, p95, max, samples}, "fitted": {...}},
             "lit_samples": int, "cached": bool}
             ΔE2000 over the probe's lit pixels: "default" the default mapping, "fitted" the fit
    default_material(mat, model) -> dict    the default mapping's values (extract.py)
    fit_samples(samples, model, default_values, color_space, ranges='opengl') -> entry (uncached)
    fit_options(default_values, ranges='opengl') -> the keyword arguments of fit.fit_phong
    material_signature(mat) -> dict     what the cache key hashes: the material's node inputs
    signature_digest(signature) -> str
    probe_plan(materials) -> (signatures, digests, members)   one sphere per distinct signature,
                                        in the probe's canonical order (by digest)
    cache_key(mat, engine, model, signature=None, probe_set=None) -> str
    default_cache_dir()                 $XDG_CACHE_HOME/phong_compare or ~/.cache/phong_compare

Cache: one JSON file (``fits.json`` in the cache folder) keyed by a SHA-256 of the material's
node inputs (every node's type, settings and unlinked input values, the links, node groups
recursively), the Blender version, the working colour space, the engine, the model, the
probe's version and the digests of every material the probe held (``fit_materials`` says why:
the same set of materials gives the same fits whatever was fitted before); a missing or corrupt
file is an empty cache (never an error), written atomically. ``cache_dir=False``: no cache.

Runs in Blender 3.4 to 5.x (numpy only).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np

from . import extract as extract_mod
from . import mapping, render_setup, renders
from .core import module as core_module

fit = core_module("fit")

PROBE_VERSION = 5  # bump when the probe's geometry, lights or sampling change (invalidates caches)
FIT_VERSION = 2  # bump when the fit's constraints change (2: ranges, the material's own Ke, the Kd prior)
NAME = "Phong Probe"
SUN_STRENGTH = 0.8 * math.pi  # irradiance (W/m^2) giving a white Lambert surface facing the sun radiance 0.8
CACHE_FILE = "fits.json"
# the fit leaves out the terminator band N.L <= 0.02: EEVEE softens the terminator (its lights
# reach slightly past N.L = 0), which the course's max(N.L, 0) cannot follow
FIT_OPTIONS = {"terminator": 0.02}
RANGES = tuple(fit.RANGES)  # 'opengl' (the default: colours in [0, 1], n in [0, 128]) and 'free'


def default_cache_dir() -> Path:
    """Where fits are cached when no folder is given: $XDG_CACHE_HOME/phong_compare (or
    ~/.cache/phong_compare)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "phong_compare"


# ----------------------------------------------------------------------------- lights
@dataclass(frozen=True)
class ProbeLight:
    """One light of a probe render, in world space (the camera looks along -Z, +Y up).

    sun: ``direction`` toward the light, ``strength`` in W/m^2; point and spot: ``location``
    and ``strength`` in W; spot: aimed at ``target``, full cone ``spot_size`` (radians), hard
    edge (blend 0, which the default mapping reproduces exactly)."""

    kind: str
    direction: tuple = (0.0, 0.0, 1.0)
    location: tuple = (0.0, 0.0, 10.0)
    strength: float = SUN_STRENGTH
    colour: tuple = (1.0, 1.0, 1.0)
    spot_size: float = math.radians(60.0)
    target: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in ("sun", "point", "spot"):
            raise ValueError(f"probe light kind {self.kind!r} is not sun, point or spot")


def sun_from_view(theta_deg: float, phi_deg: float, strength: float = SUN_STRENGTH) -> ProbeLight:
    """A sun at ``theta_deg`` from the view direction (+Z), azimuth ``phi_deg`` from +X."""
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return ProbeLight("sun", direction=(math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)),
                      strength=strength)


# highlights near the centre, mid-way and toward the rim; each render leaves some of the
# sphere unlit (the emission estimate) and azimuths differ so no direction repeats
FIT_LIGHTS = (sun_from_view(20.0, 40.0), sun_from_view(45.0, 160.0), sun_from_view(65.0, 280.0),
              sun_from_view(80.0, 100.0))


# ----------------------------------------------------------------------------- the probe scene
def uv_sphere(name: str, segments: int, rings: int):
    """A smooth UV sphere mesh of radius 1 with its poles on +-Y (on the silhouette, seen along -Z)."""
    lon = np.arange(segments) * (2.0 * np.pi / segments)
    lat = np.pi / 2.0 - np.arange(1, rings) * (np.pi / rings)
    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    ring = np.stack([cl * np.cos(lon)[None], np.broadcast_to(sl, (rings - 1, segments)),
                     cl * np.sin(lon)[None]], axis=-1).reshape(-1, 3)
    verts = np.concatenate([ring, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]])
    top, bottom = len(ring), len(ring) + 1
    idx = np.arange(len(ring)).reshape(rings - 1, segments)
    nxt = np.roll(idx, -1, axis=1)
    quads = np.stack([idx[:-1], nxt[:-1], nxt[1:], idx[1:]], axis=-1).reshape(-1)  # outward, CCW
    fan_top = np.stack([np.full(segments, top), nxt[0], idx[0]], axis=-1).reshape(-1)
    fan_bottom = np.stack([np.full(segments, bottom), idx[-1], nxt[-1]], axis=-1).reshape(-1)
    loops = np.concatenate([fan_top, quads, fan_bottom]).astype(np.int32)
    sizes = np.concatenate([np.full(segments, 3), np.full(segments * (rings - 2), 4), np.full(segments, 3)])
    # UVs (longitude, latitude), so textured materials show their texture: u per loop from its
    # segment column (the column after the last one is u = 1, not 0: no seam across a face)
    col = np.arange(segments)
    v_ring = 1.0 - np.arange(1, rings) / rings
    u_top = np.stack([col + 0.5, col + 1.0, col], axis=-1) / segments
    v_top = np.stack([np.ones(segments), np.full(segments, v_ring[0]), np.full(segments, v_ring[0])], axis=-1)
    cq = np.broadcast_to(col, (rings - 2, segments))
    u_quad = np.stack([cq, cq + 1.0, cq + 1.0, cq], axis=-1) / segments
    vq0, vq1 = np.broadcast_to(v_ring[:-1, None], cq.shape), np.broadcast_to(v_ring[1:, None], cq.shape)
    v_quad = np.stack([vq0, vq0, vq1, vq1], axis=-1)
    u_bot = np.stack([col + 0.5, col, col + 1.0], axis=-1) / segments
    v_bot = np.stack([np.zeros(segments), np.full(segments, v_ring[-1]), np.full(segments, v_ring[-1])], axis=-1)
    uv = np.stack([np.concatenate([u_top.ravel(), u_quad.ravel(), u_bot.ravel()]),
                   np.concatenate([v_top.ravel(), v_quad.ravel(), v_bot.ravel()])], axis=-1)
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    me.loops.add(len(loops))
    me.loops.foreach_set("vertex_index", loops)
    me.polygons.add(len(sizes))
    me.polygons.foreach_set("loop_start", np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int32))
    if bpy.app.version < (4, 0, 0):
        me.polygons.foreach_set("loop_total", sizes.astype(np.int32))
    me.uv_layers.new(name="UVMap").data.foreach_set("uv", uv.astype(np.float32).ravel())
    me.update()
    if hasattr(me, "shade_smooth"):
        me.shade_smooth()
    else:
        me.polygons.foreach_set("use_smooth", np.ones(len(sizes), dtype=bool))
    return me


def _mesh_arrays(me):
    """(positions (V, 3), triangles (T, 3) vertex indices, corner normals (T, 3, 3)) as Blender
    holds them (loop triangles, corner normals; 3.x: split normals)."""
    if hasattr(me, "calc_loop_triangles"):
        me.calc_loop_triangles()
    co = np.empty(len(me.vertices) * 3, dtype=np.float32)
    me.vertices.foreach_get("co", co)
    nt = len(me.loop_triangles)
    tri_v = np.empty(nt * 3, dtype=np.int32)
    me.loop_triangles.foreach_get("vertices", tri_v)
    tri_l = np.empty(nt * 3, dtype=np.int32)
    me.loop_triangles.foreach_get("loops", tri_l)
    cn = np.empty(len(me.loops) * 3, dtype=np.float32)
    if hasattr(me, "corner_normals"):
        me.corner_normals.foreach_get("vector", cn)
    else:  # Blender < 4.1
        me.calc_normals_split()
        me.loops.foreach_get("normal", cn)
    cn = cn.reshape(-1, 3).astype(np.float64)
    return co.reshape(-1, 3).astype(np.float64), tri_v.reshape(nt, 3), cn[tri_l.reshape(nt, 3)]


def engine_rounding(engine):
    """(sample offset (right, down) in pixels, corner-normal rounding) of ``engine`` in this
    Blender, as precision.py measured them: Cycles' one sample sits 2^-11 px off the pixel
    centre and 5.3 packs normals into 2 x 16 bits; EEVEE sends 10-bit normals."""
    from . import precision  # noqa: PLC0415

    c = precision.conventions()
    if render_setup.engine_id(engine) == "CYCLES":
        dx, dy_up = c.cycles_sample_offset_px
        return (dx, -dy_up), (precision.octahedral_smooth_faces if c.cycles_packed_normals else None)
    return (0.0, 0.0), (precision.snorm10_smooth_faces if c.eevee_snorm10_normals else None)


def cell_geometry(me, radius_px: int, cell_px: int, offset=(0.0, 0.0), normals=None):
    """Which pixels of a cell the probe sphere covers, and its shading normal and surface point
    there, as the renderers see the mesh: each pixel centre's ray (along -Z) meets a front-facing
    triangle; N is the normalized barycentric blend of its corner normals (Blender's smooth
    shading), P the point on the flat triangle. ``offset``: the sample's shift from the pixel
    centre (right, down, pixels); ``normals``: the engine's rounding of the corner normals
    ((T, 3, 3) -> (T, 3, 3)). Returns (row, column, N (M, 3), P (M, 3)) with P relative to the
    sphere's centre (the cell's centre, a pixel corner)."""
    positions, tris, corner_normals = _mesh_arrays(me)
    if normals is not None:
        corner_normals = normals(corner_normals)
    half = cell_px / 2.0
    # raster coordinates of the vertices within the cell (x right, y down; pixel centres at +0.5)
    xy = np.stack([half + positions[:, 0] * radius_px, half - positions[:, 1] * radius_px], axis=-1)
    p0, p1, p2 = (xy[tris[:, i]] for i in range(3))
    area = (p1[:, 0] - p0[:, 0]) * (p2[:, 1] - p0[:, 1]) - (p1[:, 1] - p0[:, 1]) * (p2[:, 0] - p0[:, 0])
    front = area < 0.0  # counter-clockwise seen from +Z is clockwise in y-down raster space
    tris, corner_normals, p0, p1, p2, area = (x[front] for x in (tris, corner_normals, p0, p1, p2, area))
    lo = np.floor(np.minimum(np.minimum(p0, p1), p2) - 0.5).astype(np.int64) + 1
    hi = np.floor(np.maximum(np.maximum(p0, p1), p2) - 0.5).astype(np.int64)
    size = int(max(1, (hi - lo).max() + 1))
    off = np.arange(size)
    # every triangle against the pixel centres of its bounding box: (T, size, size) candidates
    shape = (len(lo), size, size)
    px = np.broadcast_to(lo[:, 0, None, None] + off[None, None, :], shape)
    py = np.broadcast_to(lo[:, 1, None, None] + off[None, :, None], shape)
    cx, cy = px + (0.5 + offset[0]), py + (0.5 + offset[1])

    def edge(a, b):  # twice the signed area of (a, b, pixel centre)
        return ((b[:, 0] - a[:, 0])[:, None, None] * (cy - a[:, 1, None, None])
                - (b[:, 1] - a[:, 1])[:, None, None] * (cx - a[:, 0, None, None]))

    w0, w1, w2 = edge(p1, p2), edge(p2, p0), edge(p0, p1)
    inside = (w0 <= 0) & (w1 <= 0) & (w2 <= 0) & (px <= hi[:, 0, None, None]) & (py <= hi[:, 1, None, None])
    inside &= (px >= 0) & (py >= 0) & (px < cell_px) & (py < cell_px)
    t, a, b = np.nonzero(inside)
    bary = np.stack([w0[t, a, b], w1[t, a, b], w2[t, a, b]], axis=-1) / area[t, None]
    pix = py[t, a, b] * cell_px + px[t, a, b]
    pix, first = np.unique(pix, return_index=True)  # a centre on a shared edge: one triangle
    t, bary = t[first], bary[first]
    N = np.einsum("mk,mkc->mc", bary, corner_normals[t])
    N /= np.linalg.norm(N, axis=-1, keepdims=True)
    P = np.einsum("mk,mkc->mc", bary, positions[tris[t]])
    return pix // cell_px, pix % cell_px, N, P


def linking_supported(engine) -> bool:
    """Whether ``engine`` links lights to receivers in this Blender (Object.light_linking: Cycles
    from 4.0, EEVEE from 4.2, whose light linking came with the new EEVEE)."""
    if "light_linking" not in bpy.types.Object.bl_rna.properties:
        return False
    return bpy.app.version >= ((4, 0, 0) if render_setup.engine_id(engine) == "CYCLES" else (4, 2, 0))


_CELLS: dict = {}  # (segments, radius_px, cell_px, engine, offset, rounding) -> cell_geometry


class ProbeScene:
    """A temporary scene with one probe sphere per material (module docstring).

    ``materials``: Blender materials (None: a sphere without one, Blender's default surface).
    ``radius_px``: a sphere's radius in pixels; ``segments``: its meridians (rings = half).
    ``bands``: copies of the grid, one below the other, each lit by one light alone through light
    linking (``probe``: every light of a fit in one render, where ``linking_supported``)."""

    def __init__(self, materials, *, radius_px: int = 48, segments: int = 256, columns: int | None = None,
                 margin_px: int = 3, bands: int = 1):
        self.materials = list(materials)
        if not self.materials:
            raise ValueError("no materials to probe")
        self.bands = int(bands)
        if self.bands < 1:
            raise ValueError(f"bands must be at least 1, not {bands}")
        self.spheres = self.materials * self.bands  # band b holds spheres b * len(materials) ...
        self.radius_px = int(radius_px)
        self.segments = int(segments)
        count = len(self.materials)
        self.columns = int(columns) if columns else max(1, math.ceil(math.sqrt(count)))
        self.rows = math.ceil(count / self.columns) * self.bands  # each band starts on a new row
        self.cell_px = 2 * (self.radius_px + int(margin_px))
        self.width, self.height = self.columns * self.cell_px, self.rows * self.cell_px
        self._made = {"objects": [], "meshes": [], "lights": [], "cameras": [], "collections": []}
        self._images_before = {im.name for im in bpy.data.images}
        self._lights = {}
        self._band_lights = []
        self._geometry = {}
        self._tmp = None
        self.scene = None
        try:
            self._build()
        except BaseException:
            self.remove()
            raise

    # -- geometry of the grid: sphere k at column k % columns, row k // columns, radius 1
    @property
    def pixel_size(self) -> float:
        return 1.0 / self.radius_px

    def _cell(self, k: int) -> tuple[int, int]:
        """(column, row) of sphere ``k``: a band's grid starts on a row of its own."""
        band, m = divmod(k, len(self.materials))
        per_band = math.ceil(len(self.materials) / self.columns)
        return m % self.columns, band * per_band + m // self.columns

    def centre(self, k: int) -> tuple[float, float]:
        col, row = self._cell(k)
        p = self.pixel_size
        return (((col + 0.5) * self.cell_px - self.width / 2.0) * p,
                (self.height / 2.0 - (row + 0.5) * self.cell_px) * p)

    def _build(self):
        scene = self.scene = bpy.data.scenes.new(NAME)
        scene.render.resolution_x, scene.render.resolution_y = self.width, self.height
        scene.render.resolution_percentage = 100
        scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
        mesh = uv_sphere(NAME, self.segments, self.segments // 2)
        self._made["meshes"].append(mesh)
        mesh.materials.append(None)
        self._band_collections = []
        for b in range(self.bands if self.bands > 1 else 0):  # the receivers of band b's light
            coll = bpy.data.collections.new(f"{NAME} band {b}")
            self._made["collections"].append(coll)
            self._band_collections.append(coll)
        for k, mat in enumerate(self.spheres):
            ob = bpy.data.objects.new(f"{NAME} {k}", mesh)
            self._made["objects"].append(ob)
            scene.collection.objects.link(ob)
            if self._band_collections:
                self._band_collections[k // len(self.materials)].objects.link(ob)
            ob.location = (*self.centre(k), 0.0)
            slot = ob.material_slots[0]
            slot.link = "OBJECT"  # one mesh for every sphere, a material per object
            slot.material = mat
        cam_data = bpy.data.cameras.new(NAME)
        self._made["cameras"].append(cam_data)
        cam_data.type = "ORTHO"
        cam_data.ortho_scale = max(self.width, self.height) * self.pixel_size
        cam_data.sensor_fit = "AUTO"
        cam_data.shift_x = cam_data.shift_y = 0.0
        cam_data.clip_start, cam_data.clip_end = 0.1, 100.0
        cam = bpy.data.objects.new(NAME + " Camera", cam_data)
        self._made["objects"].append(cam)
        scene.collection.objects.link(cam)
        cam.location = (0.0, 0.0, 20.0)
        cam.rotation_euler = (0.0, 0.0, 0.0)  # looks along -Z, +Y up
        scene.camera = cam
        # the sun exists from the start, set up as the first fit light: a Phong node setup built
        # on the probe scene (the tests' "native" Phong material) follows it with the same Id
        self._set_light(FIT_LIGHTS[0])

    def _light_object(self, kind):
        if kind not in self._lights:
            data = bpy.data.lights.new(f"{NAME} {kind}", {"sun": "SUN", "point": "POINT", "spot": "SPOT"}[kind])
            self._made["lights"].append(data)
            ob = bpy.data.objects.new(f"{NAME} {kind}", data)
            self._made["objects"].append(ob)
            self.scene.collection.objects.link(ob)
            self._lights[kind] = ob
        return self._lights[kind]

    def _set_light(self, light: ProbeLight):
        ob = self._light_object(light.kind)
        for other in [*self._lights.values(), *self._band_lights]:
            other.hide_render = other is not ob
        self._configure(ob, light)

    def _configure(self, ob, light: ProbeLight):
        from mathutils import Vector  # noqa: PLC0415

        data = ob.data
        data.color = light.colour
        data.energy = float(light.strength)
        for attr, value in (("shadow_soft_size", 0.0), ("angle", 0.0), ("spot_blend", 0.0), ("exposure", 0.0),
                            ("use_temperature", False), ("diffuse_factor", 1.0), ("specular_factor", 1.0)):
            if hasattr(data, attr):
                setattr(data, attr, value)
        if light.kind == "sun":
            ob.location = (0.0, 0.0, 10.0)
            ob.rotation_mode = "QUATERNION"
            ob.rotation_quaternion = Vector(light.direction).normalized().to_track_quat("Z", "Y")
        else:
            ob.location = light.location
            ob.rotation_mode = "QUATERNION"
            aim = Vector(light.location) - Vector(light.target)  # the light's +Z, away from the target
            ob.rotation_quaternion = aim.normalized().to_track_quat("Z", "Y")
            if light.kind == "spot":
                data.spot_size = float(light.spot_size)
        self.scene.frame_set(self.scene.frame_current)  # drivers that follow the light see it moved

    def render_bands(self, lights, engine, out_dir=None) -> np.ndarray:
        """One render of the probe in which band b is lit by ``lights[b]`` alone (light linking:
        each light's receivers are its band's spheres). In the isolating configuration a sphere
        linked to one delta light is lit exactly at one sample, as in a render with that light
        alone (tests/blender/test_blender_probe_bands.py compares the two)."""
        if len(lights) != self.bands or self.bands < 2:
            raise ValueError(f"a probe of {self.bands} band(s) renders {self.bands} lights at once, not {len(lights)}")
        for ob in self._lights.values():
            ob.hide_render = True
        while len(self._band_lights) < self.bands:
            b = len(self._band_lights)
            kind = lights[b].kind
            data = bpy.data.lights.new(f"{NAME} band {b}", {"sun": "SUN", "point": "POINT", "spot": "SPOT"}[kind])
            self._made["lights"].append(data)
            ob = bpy.data.objects.new(f"{NAME} band {b}", data)
            self._made["objects"].append(ob)
            self.scene.collection.objects.link(ob)
            ob.light_linking.receiver_collection = self._band_collections[b]
            self._band_lights.append(ob)
        for ob, light in zip(self._band_lights, lights):
            if ob.data.type != light.kind.upper():
                raise ValueError(f"band light '{ob.name}' is a {ob.data.type.lower()}, not a {light.kind}")
            ob.hide_render = False
            self._configure(ob, light)
        out_dir = self._out_dir(out_dir)
        rgba, _seconds, _passes = renders.render_native(self.scene, engine, Path(out_dir) / "probe.exr",
                                                        separate_lights=False)
        Path(out_dir, "probe.exr").unlink(missing_ok=True)
        return rgba

    def _out_dir(self, out_dir):
        if out_dir is None:
            if self._tmp is None:
                self._tmp = tempfile.mkdtemp(prefix="phong_probe_")
            out_dir = self._tmp
        return out_dir

    def render(self, light: ProbeLight, engine, out_dir=None) -> np.ndarray:
        """Blender's native render of the probe lit by ``light`` alone: (H, W, 4) float32."""
        self._set_light(light)
        out_dir = self._out_dir(out_dir)
        rgba, _seconds, _passes = renders.render_native(self.scene, engine, Path(out_dir) / "probe.exr")
        for suffix in (".exr", ".base.exr"):
            Path(out_dir, "probe" + suffix).unlink(missing_ok=True)
        return rgba

    # -- samples
    def light_factor(self, light: ProbeLight, P):
        """(unit L (M, 3), factor (M, 3)) of ``light`` at world points ``P``: the core's Id * att
        * spot of the default mapping (mapping.py) for the light as the probe sets it up."""
        colour = np.asarray(light.colour, dtype=np.float64)
        if light.kind == "sun":
            L = np.asarray(light.direction, dtype=np.float64)
            L = np.broadcast_to(L / np.linalg.norm(L), P.shape)
            return L, np.broadcast_to(np.asarray(mapping.sun_intensity(light.strength, colour)), P.shape)
        D = np.asarray(light.location, dtype=np.float64) - P
        d = np.linalg.norm(D, axis=-1, keepdims=True)
        L = D / d
        factor = np.asarray(mapping.point_intensity(light.strength, colour))[None, :] / (d * d)
        if light.kind == "spot":
            S = np.asarray(light.target, dtype=np.float64) - np.asarray(light.location, dtype=np.float64)
            S /= np.linalg.norm(S)
            cutoff = math.radians(mapping.spot_cutoff(light.spot_size))
            factor = factor * ((-L @ S) >= math.cos(cutoff))[:, None]  # exponent 0: blend 0, a hard edge
        return L, factor

    def pixel_geometry(self, engine="CYCLES"):
        """Per covered pixel of every sphere: (sphere index, flat pixel index, N (M, 3), P (M, 3))
        as ``engine`` samples and rounds them (``engine_rounding``).

        Every sphere is the same mesh at the same place in its cell, so the geometry of one cell
        is found once per engine (``cell_geometry``) and repeated."""
        key = render_setup.engine_id(engine)
        if key not in self._geometry:
            offset, normals = engine_rounding(key)
            # every probe's sphere is the same mesh (uv_sphere of these segments): one cell's
            # geometry per process, size and engine, not per probe
            cell_key = (self.segments, self.radius_px, self.cell_px, key, tuple(offset), normals)
            if cell_key not in _CELLS:
                _CELLS[cell_key] = cell_geometry(self._made["meshes"][0], self.radius_px, self.cell_px, offset,
                                                 normals)
            cj, ci, N, P_rel = _CELLS[cell_key]
            count = len(self.spheres)
            k = np.repeat(np.arange(count), len(ci))
            col, row = np.array([self._cell(m) for m in range(count)], dtype=np.int64).reshape(-1, 2)[k].T
            flat = (row * self.cell_px + np.tile(cj, count)) * self.width + col * self.cell_px + np.tile(ci, count)
            centres = np.array([(*self.centre(m), 0.0) for m in range(count)])
            self._geometry[key] = (k, flat, np.tile(N, (count, 1)), centres[k] + np.tile(P_rel, (count, 1)))
        return self._geometry[key]

    def covered(self, rgba, engine="CYCLES"):
        """(sphere index, flat pixel index) of the samples ``samples(rgba, ...)`` returns, in
        their order: the probe pixels the render covers (alpha >= 0.999)."""
        k, flat, _N, _P = self.pixel_geometry(engine)
        keep = np.asarray(rgba, dtype=np.float64).reshape(-1, 4)[flat, 3] >= 0.999
        return k[keep], flat[keep]

    def samples(self, rgba, light: ProbeLight, index: int = 0, engine="CYCLES") -> list:
        """[fit.Samples] per sphere (of every band) from one ``engine`` render ``rgba`` lit by
        ``light`` (tagged ``index``)."""
        k, flat, N, P = self.pixel_geometry(engine)
        rgba = np.asarray(rgba, dtype=np.float64).reshape(-1, 4)
        covered = rgba[flat, 3] >= 0.999
        k, N, P, observed = k[covered], N[covered], P[covered], rgba[flat[covered], :3]
        L, factor = self.light_factor(light, P)
        V = np.array([0.0, 0.0, 1.0])
        ndl = np.einsum("ij,ij->i", N, L)
        r_dot_v = 2.0 * ndl * N[:, 2] - L[:, 2]  # R = 2 (N.L) N - L, dotted with V = +Z
        H = L + V
        H /= np.linalg.norm(H, axis=-1, keepdims=True)
        n_dot_h = np.einsum("ij,ij->i", N, H)
        bounds = np.searchsorted(k, np.arange(len(self.spheres) + 1))
        out = []
        for m in range(len(self.spheres)):
            s = slice(bounds[m], bounds[m + 1])
            out.append(fit.Samples(ndl[s], r_dot_v[s], n_dot_h[s], factor[s], observed[s], n_dot_v=N[s, 2],
                                   light=np.full(s.stop - s.start, index)))
        return out

    def probe(self, lights, engine, out_dir=None) -> list:
        """[fit.Samples] per material over every light of ``lights``: one render each, or, for a
        probe of as many bands as lights, one render for all (``render_bands``)."""
        if self.bands > 1:
            rgba, n = self.render_bands(lights, engine, out_dir), len(self.materials)
            per_light = [self.samples(rgba, light, index, engine)[index * n:(index + 1) * n]
                         for index, light in enumerate(lights)]
        else:
            per_light = [self.samples(self.render(light, engine, out_dir), light, index, engine)
                         for index, light in enumerate(lights)]
        return [fit.Samples.concatenate(parts) for parts in zip(*per_light)]

    # -- clean-up
    def remove(self):
        """Delete the probe scene and everything it made; the file is as before."""
        if self.scene is not None:
            bpy.data.scenes.remove(self.scene)
            self.scene = None
        for ob in self._made["objects"]:
            with contextlib.suppress(ReferenceError):
                bpy.data.objects.remove(ob)
        for kind, coll in (("meshes", bpy.data.meshes), ("lights", bpy.data.lights), ("cameras", bpy.data.cameras),
                           ("collections", bpy.data.collections)):
            for block in self._made[kind]:
                with contextlib.suppress(ReferenceError):
                    coll.remove(block)
        self._made = {k: [] for k in self._made}
        for im in list(bpy.data.images):  # the Render Result image a render made
            if im.name not in self._images_before and im.type == "RENDER_RESULT":
                bpy.data.images.remove(im)
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.remove()
        return False


# ----------------------------------------------------------------------------- cache keys
def _plain(value):
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if hasattr(value, "__len__") and not isinstance(value, str):
        try:
            return [_plain(v) for v in value]
        except TypeError:
            pass
    if isinstance(value, bpy.types.ID):
        return {"id": value.name_full, "path": getattr(value, "filepath", "")}
    return repr(value)


_BASE_PROPS = None


def _node_props(node) -> dict:
    global _BASE_PROPS
    if _BASE_PROPS is None:
        _BASE_PROPS = {p.identifier for p in bpy.types.ShaderNode.bl_rna.properties}
    out = {}
    for p in node.bl_rna.properties:
        if p.identifier in _BASE_PROPS or p.identifier in ("rna_type",):
            continue
        if p.type in ("BOOLEAN", "INT", "FLOAT", "ENUM", "STRING", "POINTER"):
            with contextlib.suppress(AttributeError, TypeError):
                out[p.identifier] = _plain(getattr(node, p.identifier))
    return out


def _tree_signature(tree, groups: dict) -> dict:
    nodes = []
    for node in sorted(tree.nodes, key=lambda n: n.name):
        entry = {"name": node.name, "type": node.bl_idname, "mute": bool(getattr(node, "mute", False)),
                 "props": _node_props(node),
                 "inputs": [[s.identifier, bool(s.is_linked),
                             _plain(s.default_value) if hasattr(s, "default_value") else None]
                            for s in node.inputs]}
        sub = getattr(node, "node_tree", None)
        if sub is not None and sub.name_full not in groups:
            groups[sub.name_full] = None  # placeholder against recursion
            groups[sub.name_full] = _tree_signature(sub, groups)
        nodes.append(entry)
    links = sorted([link.from_node.name, link.from_socket.identifier, link.to_node.name, link.to_socket.identifier,
                    bool(link.is_valid), bool(getattr(link, "is_muted", False))] for link in tree.links)
    return {"nodes": nodes, "links": links}


def material_signature(mat) -> dict:
    """What a material's rendering depends on, as plain data (the cache key hashes it)."""
    if mat is None:
        return {"material": None}
    uses_nodes = extract_mod._uses_nodes(mat)
    groups: dict = {}
    tree = _tree_signature(mat.node_tree, groups) if uses_nodes and mat.node_tree is not None else None
    return {"material": "nodes" if tree is not None else "no nodes", "tree": tree, "groups": groups,
            "diffuse_color": _plain(mat.diffuse_color), "roughness": float(getattr(mat, "roughness", 0.0)),
            "metallic": float(getattr(mat, "metallic", 0.0)),
            "specular_intensity": float(getattr(mat, "specular_intensity", 0.0))}


def signature_digest(signature) -> str:
    """A SHA-256 of a material signature (``material_signature``)."""
    return hashlib.sha256(json.dumps(signature, sort_keys=True).encode("utf-8")).hexdigest()


def cache_key(mat, engine, specular_model, signature=None, probe_set=None, ranges="opengl") -> str:
    """The cache key of ``mat``'s fit: its signature, Blender, the engine, the model, the probe's
    version, lights and colour space, and ``probe_set``: the signature digests of every material
    of the probe it was fitted on, in the probe's order (``probe_plan``; None: ``mat`` alone)."""
    signature = material_signature(mat) if signature is None else signature
    data = {"signature": signature,
            "blender": bpy.app.version_string, "engine": render_setup.engine_id(engine),
            "model": specular_model, "probe": PROBE_VERSION, "lights": [repr(li) for li in FIT_LIGHTS],
            "fit": FIT_VERSION, "ranges": ranges,
            "color_space": extract_mod.working_space(),
            "probe_set": list(probe_set) if probe_set is not None else [signature_digest(signature)]}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode("utf-8")).hexdigest()


def probe_plan(materials):
    """What a probe of ``materials`` holds: (signatures, digests, members). ``signatures`` and
    ``digests``: {material key: signature, its ``signature_digest``}; ``members``: {digest: the
    material whose sphere stands for it}, one per distinct signature (materials that render alike
    share a sphere), in the probe's canonical order: by digest (what a material renders, not its
    name), the first name standing for its twins. ``list(members)`` is the ``probe_set`` of the
    cache keys."""
    signatures = {_key_name(mat): material_signature(mat) for mat in materials}
    digests = {name: signature_digest(sig) for name, sig in signatures.items()}
    members = {}
    for mat in sorted(materials, key=lambda m: (digests[_key_name(m)], _key_name(m))):
        members.setdefault(digests[_key_name(mat)], mat)
    return signatures, digests, members


class FitCache:
    """The fits of earlier probes, one JSON file; unreadable means empty, never an error."""

    def __init__(self, cache_dir):
        self.path = None if cache_dir is False else Path(cache_dir or default_cache_dir()) / CACHE_FILE
        self.entries = {}
        if self.path is not None:
            try:
                data = json.loads(self.path.read_text(encoding="utf-8"))
                if isinstance(data, dict) and isinstance(data.get("fits"), dict):
                    self.entries = data["fits"]
            except (OSError, ValueError, UnicodeDecodeError):
                self.entries = {}
        self.dirty = False

    def get(self, key):
        entry = self.entries.get(key)
        return dict(entry) if isinstance(entry, dict) and "shininess" in entry else None

    def put(self, key, entry):
        self.entries[key] = entry
        self.dirty = True

    def save(self):
        if self.path is None or not self.dirty:
            return
        files = core_module("files")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            files.write_text(self.path, json.dumps({"version": 1, "fits": self.entries}, indent=0, sort_keys=True))
            self.dirty = False
        except (OSError, files.WriteError) as e:  # a cache that cannot be written is no cache
            print(f"Phong Compare: fit cache not written ({e})")


# ----------------------------------------------------------------------------- fitting
def default_material(mat, specular_model):
    """The default mapping's Phong values of ``mat`` (extract.py, mapping.py) as a dict."""
    from .core import pc  # noqa: PLC0415

    if mat is None:
        values = mapping.default_surface()
    else:
        rec = extract_mod._material(mat, specular_model, mapping_only=True)[0]
        values = {k: getattr(rec, k) for k in ("ambient", "diffuse", "specular", "emission", "shininess")}
    return {k: (tuple(float(x) for x in v) if isinstance(v, tuple) else float(v)) for k, v in values.items()
            if k in pc.Material.__dataclass_fields__}


def _predicted(samples, values, specular_model):
    return fit.predict(samples, values["diffuse"], values["specular"], values["shininess"], specular_model,
                       values["emission"])


def fit_options(default_values, ranges="opengl") -> dict:
    """The keyword arguments of phong_core.fit.fit_phong for a material whose default mapping is
    ``default_values``: its own Ke, its Kd as the prior, the ``ranges`` and FIT_OPTIONS."""
    if ranges not in fit.RANGES:
        raise ValueError(f"fit ranges {ranges!r} are not one of {', '.join(fit.RANGES)}")
    return {"emission": default_values["emission"], "prior": default_values["diffuse"], **fit.RANGES[ranges],
            **FIT_OPTIONS}


def fit_samples(samples, specular_model, default_values, color_space, ranges="opengl"):
    """One cache entry from a material's probe samples: the fit and both errors.

    ``ranges``: 'opengl' (Kd, Ks, Ke in [0, 1], n in [0.25, 128]) or 'free' (phong_core.fit.RANGES).
    Ke is the material's own emission and Kd is regularised toward the material's own
    (the default mapping's; phong_core.fit's "Constraints" say why). A fit that is still
    degenerate (``fit.degenerate``) is not used: the entry holds the default mapping's values,
    with the reason under "degenerate" (None otherwise)."""
    got = fit.fit_phong(samples, specular_model, **fit_options(default_values, ranges))
    fitted = got.material()
    reason = fit.degenerate(fitted, default_values)
    if reason is not None:
        fitted = dict(default_values)
    return {**{k: (list(v) if isinstance(v, tuple) else v) for k, v in fitted.items()},
            "specular_model": specular_model, "ranges": ranges, "degenerate": reason,
            "error": {"default": fit.error_stats(samples, _predicted(samples, default_values, specular_model),
                                                 color_space),
                      "fitted": fit.error_stats(samples, _predicted(samples, fitted, specular_model), color_space)},
            "lit_samples": got.lit_samples}


def _key_name(mat) -> str:
    return extract_mod.material_key(mat)


def fit_materials(materials, engine, models=("phong", "blinn"), *, cache_dir=None, radius_px: int = 48,
                  timings: dict | None = None, ranges: str = "opengl", other_models: bool = True) -> dict:
    """Fit every material of ``materials`` (None: faces without one) for each specular model.

    A generated copy '<name> [Phong]' (the Phong node setup that Build puts in the slots) is
    fitted as its original, the user's material: the copy's nodes follow the scene's lights,
    not the probe's, so a probe of the copy would fit light that does not come from the probe
    (the result is returned under the copy's key as well as the original's). ``ranges``:
    'opengl' (default) or 'free' (``fit_samples``).

    The materials share one probe scene (one render per light of FIT_LIGHTS), one sphere per
    distinct signature (materials that render alike get the same fit) in a canonical order
    (``probe_plan``), and a fit is cached with the whole probe in its key: a sphere's samples
    depend on its place in the probe image (EEVEE: per-pixel differences up to 0.02 at radiance
    ~1, zero mean; Cycles: a few ulps), and a cache filled probe by probe in whatever order scenes
    come would make the fits depend on that order. With the key, the same materials give the same
    fits in any batch, whatever ran before. Probes again, all together, unless every material's
    fit is in the cache; the 'default' error is that of the default mapping
    (``default_material``). Returns {material key: {model: entry}}. ``timings`` (a dict) receives
    'render', 'fit' and 'total' seconds. ``other_models``: the probe also fits and caches the
    specular models not asked for (the add-on: switching the model needs no new probe); False
    fits ``models`` only (the batch, which uses one model per scene: half the fitting), the same
    entries for them."""
    t_start = time.perf_counter()
    models = tuple(models)
    if ranges not in fit.RANGES:
        raise ValueError(f"fit ranges {ranges!r} are not one of {', '.join(fit.RANGES)}")
    asked = list(dict.fromkeys(materials))
    users = {_key_name(m): extract_mod._user_material(m) for m in asked}  # a generated copy: its original
    materials = list(dict.fromkeys(users.values()))  # one probe per material
    cache = FitCache(cache_dir)
    color_space = extract_mod.working_space()
    signatures, digests, reps = probe_plan(materials)
    probe_set = list(reps)

    def key(mat, model):
        return cache_key(mat, engine, model, signatures[_key_name(mat)], probe_set, ranges)

    entries = {d: {} for d in reps}
    hits = {(d, model): cache.get(key(rep, model)) for d, rep in reps.items() for model in models}
    t_render = t_fit = 0.0
    if all(hit is not None for hit in hits.values()):
        for (d, model), hit in hits.items():
            entries[d][model] = {**hit, "cached": True}
    else:
        t0 = time.perf_counter()
        bands = len(FIT_LIGHTS) if linking_supported(engine) else 1  # every light in one render
        with ProbeScene(list(reps.values()), radius_px=radius_px, bands=bands) as probe:
            per_material = probe.probe(FIT_LIGHTS, engine)
        t_render = time.perf_counter() - t0
        t0 = time.perf_counter()
        for (d, mat), samples in zip(reps.items(), per_material):
            for model in (("phong", "blinn") if other_models else models):  # one probe serves both models
                entry = fit_samples(samples, model, default_material(mat, model), color_space, ranges)
                cache.put(key(mat, model), entry)
                if model in models:
                    entries[d][model] = {**entry, "cached": False}
        t_fit = time.perf_counter() - t0
        cache.save()
    out = {name: {model: dict(e) for model, e in entries[digests[_key_name(user)]].items()}
           for name, user in users.items()}
    for name in signatures:
        out.setdefault(name, {model: dict(e) for model, e in entries[digests[name]].items()})
    if timings is not None:
        timings.update(render=t_render, fit=t_fit, total=time.perf_counter() - t_start)
    return out


def _blender_material(name: str):
    if name == extract_mod.NO_MATERIAL:
        return None
    for mat in bpy.data.materials:
        if mat.name_full == name:
            return mat
    raise KeyError(f"no Blender material '{name}'")


def fit_scene_materials(bl_scene, core_scene, engine, specular_model, cache_dir=None, ranges: str = "opengl",
                        other_models: bool = True) -> dict:
    """Fitted Phong values for every material of ``core_scene`` (an extraction of ``bl_scene``,
    e.g. ``pipeline.extract(bl_scene, mapping_only=True)``): {core material name: entry}.
    The 'default' error is that of the default mapping, measured on the same probe.
    ``ranges``: 'opengl' (default) or 'free' (``fit_samples``); ``other_models``: as in
    ``fit_materials``."""
    model = str(specular_model).lower()
    names = [m.name for m in core_scene.materials]
    fitted = fit_materials([_blender_material(n) for n in names], engine, (model,), cache_dir=cache_dir,
                           ranges=ranges, other_models=other_models)
    return {name: fitted[name][model] for name in names}
