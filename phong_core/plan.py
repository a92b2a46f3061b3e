"""The shading plan: model only what a scene needs.

Built from the scene alone, before rendering, and used by both sides (the core's lighting
and the Blender node builder), so both model the same terms:

- terms whose coefficients are zero are skipped: no specular for a light whose specular
  colour times every visible material's Ks is zero (likewise diffuse and ambient), no
  global ambient or emission term when zero, no fog when off, no attenuation arithmetic for
  directional lights or for kc = 1, kl = kq = 0, no spot test for point lights or a 180°
  cut-off;
- lights whose largest possible contribution over the visible geometry is below a bound are
  culled. The bound is half an 8-bit display code value: the sRGB encoding's steepest slope
  is 12.92 (its linear segment), so a linear error below 0.5 / 255 / 12.92 = 1.52e-4 moves no
  pixel by more than half a code value. A light's largest contribution at any visible point
  is att_max * spot_max * max over materials of (Ia Ka + Id Kd + Is Ks) (N.L <= 1, the
  specular factor <= 1), with att_max from the nearest point of the visible meshes' bounding
  boxes and spot_max = 0 when every box lies outside the cone. Culled bounds are summed, so
  the total error allowed stays below the bound;
- the specular power: when every visible material has the same integer shininess n
  (0 <= n <= 1024, the course's exponents), x^n is evaluated by repeated squaring (at most
  2 log2(n) multiplications) instead of a general pow. Each squaring doubles the relative
  error, so the result is within about n/2 ulps of x^n: the same order as what pow inherits
  from the rounding of its base (a relative error e in x is n e in x^n);
- the precision: float32 when the visible geometry's camera-relative coordinates are small
  enough that float32 rounding stays far below the errors above (see ``choose_precision``).

- fog culling (slide 4.3: fog limits the view distance, so fewer objects to draw): a visible
  mesh whose every point is so deep in the fog that it cannot change a pixel by the bound is
  not shaded; the samples it covers take the fog colour (``fog_cull``, fogcull.py).

Without a plan (``full=True``, ``--plan full``) every term of every light is evaluated, the
precision is float64 and nothing is fog-culled.

``explain(plan)`` renders the plan as text (``python -m phong_core render --explain``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .scene import Material, Scene

SRGB_MAX_SLOPE = 12.92
HALF_CODE_VALUE = 0.5 / 255.0
LINEAR_BOUND = HALF_CODE_VALUE / SRGB_MAX_SLOPE  # 1.52e-4
MAX_INT_EXPONENT = 1024  # integer shininess up to this is evaluated by repeated squaring


@dataclass(frozen=True)
class LightPlan:
    index: int
    name: str
    kind: str
    ambient: bool
    diffuse: bool
    specular: bool
    attenuation: bool
    spot: bool
    culled: bool
    bound: float  # largest possible linear contribution at a visible point
    reason: str = ""

    @property
    def active(self) -> bool:
        return not self.culled and (self.ambient or self.diffuse or self.specular)


@dataclass(frozen=True)
class FogCulledMesh:
    index: int
    name: str
    nearest: float  # the fog distance of the nearest point of its bounding box
    factor: float  # the largest fog factor f over its box (at ``nearest``)
    error: float  # factor * scale: the most its pixels can change when they take the fog colour
    depth_max: float  # the view depth of its box's farthest corner (whether it can reach the far plane)


@dataclass(frozen=True)
class FogCull:
    """Fog culling (``fog_cull``): which meshes, from what distance, within what error."""

    meshes: tuple[FogCulledMesh, ...]
    scale: float  # max over channels of max(largest lit colour, fog colour): W below
    distance: float  # the cull distance: f(d) * scale <= bound from here on (closed form, ``cull_distance``)
    near: float  # the nearest fog distance of any culled mesh (inf: none culled)
    error: float  # the largest error of a culled mesh's pixel (max of ``meshes[i].error``)
    bound: float
    reason: str  # why nothing is culled, or what is


@dataclass(frozen=True)
class ShadingPlan:
    lights: tuple[LightPlan, ...]
    emission: bool
    global_ambient: bool
    fog: bool
    precision: str
    precision_reason: str
    cull_bound: float
    culled_error: float  # sum of the culled lights' bounds: the largest error culling allows
    visible_meshes: tuple[int, ...] = field(default_factory=tuple)
    full: bool = False
    integer_exponent: int | None = None  # every visible material's shininess, when one integer <= MAX_INT_EXPONENT

    fog_cull: FogCull | None = None  # the fog culling (None: fog off, full plan, or not asked for)

    @property
    def active_lights(self) -> tuple[LightPlan, ...]:
        return tuple(l for l in self.lights if l.active)

    @property
    def fog_culled(self) -> tuple[int, ...]:
        """Indices of the fog-culled meshes (empty without fog culling)."""
        return () if self.fog_cull is None else tuple(m.index for m in self.fog_cull.meshes)


def _bounds(scene: Scene):
    """Axis-aligned boxes (lo, hi) of each mesh, and which meshes are in the view frustum."""
    from .camera import CameraModel  # noqa: PLC0415

    cam = CameraModel.from_scene(scene.camera, scene.render)
    boxes, visible = [], []
    for i, m in enumerate(scene.meshes):
        if m.triangle_count == 0:
            boxes.append(None)
            continue
        p = np.asarray(m.positions)  # every vertex (a superset of the used ones: still a bound)
        lo, hi = p.min(axis=0), p.max(axis=0)
        boxes.append((lo, hi))
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        p_clip = cam.clip_from_view(cam.view_from_rel(cam.rel_from_world(corners)))
        x, y, z, w = p_clip[:, 0], p_clip[:, 1], p_clip[:, 2], p_clip[:, 3]
        outside = ((x > w).all() or (x < -w).all() or (y > w).all() or (y < -w).all()
                   or (-z < cam.near).all() or (-z > cam.far).all())
        if not outside:
            visible.append(i)
    return cam, boxes, visible


def _box_distance(p, lo, hi) -> float:
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - p, p - hi))))


def _cone_misses_box(light, lo, hi) -> bool:
    """True when every point of the box is outside the spot's cone (conservative test)."""
    p = np.asarray(light.position, dtype=float)
    s = np.asarray(light.direction, dtype=float)
    s = s / np.linalg.norm(s)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    if light.spot_cutoff <= 90.0 and float(((corners - p) @ s).max()) <= 0.0:
        return True  # the whole box is behind the spot's plane (the cone is at most a half-space)
    center = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    v = center - p
    dist = float(np.linalg.norm(v))
    if dist <= radius:
        return False
    # the box lies in the cone of half-angle asin(radius / dist) around v
    spread = math.asin(min(1.0, radius / dist))
    angle = math.acos(max(-1.0, min(1.0, float(np.dot(v / dist, s)))))
    return angle - spread > math.radians(light.spot_cutoff)


def choose_precision(scene: Scene, cam=None, visible=None, boxes=None) -> tuple[str, str]:
    """float32 unless a light sits close to geometry that is far from the camera.

    Coordinates are made camera-relative in float64 before the cast, so a visible point at
    camera-relative distance r is rounded by about r * 2^-24. The direction to the eye then
    errs by about 2^-24 whatever r is; the direction to a positional light at distance d errs
    by r * 2^-24 / d. With r the largest visible camera-relative coordinate and d the smallest
    light-to-geometry distance, float32 is chosen while r * 2^-24 / d < 1e-5 (a direction
    error that changes N.L by far less than LINEAR_BOUND); otherwise float64.
    """
    if cam is None:
        cam, boxes, visible = _bounds(scene)
    r = 0.0
    for i in visible:
        lo, hi = boxes[i]
        for c in (lo, hi):
            r = max(r, float(np.abs(np.asarray(c) - cam.eye).max()))
    if r == 0.0:
        return "float32", "nothing visible"
    d = min((_box_distance(np.asarray(l.position, float), *boxes[i])
             for l in scene.lights if l.type != "directional" for i in visible), default=math.inf)
    if math.isinf(d):
        return "float32", f"no positional light; largest camera-relative coordinate {r:.3g}"
    rel = r * 2.0 ** -24 / max(d, 1e-30)
    verdict = "<" if rel < 1e-5 else ">="
    why = (f"largest camera-relative coordinate {r:.3g}, nearest light-to-geometry distance {d:.3g}: "
           f"float32 direction error {rel:.1e} {verdict} 1e-5")
    return ("float32" if rel < 1e-5 else "float64"), why


FOG_DISTANCE_MARGIN = 2.0 ** -20  # relative: the renderer's fog distance of a point rounds by ~2^-24 in float32


def fog_fades(fog) -> bool:
    """Whether the fog factor f decreases with distance from 1 (fog culling needs a fog that fades:
    linear with start <= end, exp and exp2 with a density > 0)."""
    if fog.mode == "linear":
        return fog.start <= fog.end
    return fog.mode in ("exp", "exp2") and fog.density > 0.0


def cull_distance(fog, scale: float, bound: float = LINEAR_BOUND) -> float:
    """The fog distance d from which f(d) * scale <= bound (f non-increasing: ``fog_fades``),
    in closed form: linear end - (end - start) bound / scale (the end itself for start == end);
    exp ln(scale / bound) / density; exp2 sqrt(ln(scale / bound)) / density. 0 when scale <= bound
    (any f <= 1 will do); inf when the fog does not fade."""
    if not fog_fades(fog):
        return math.inf
    if scale <= bound:
        return 0.0
    if fog.mode == "linear":
        return fog.end if fog.end == fog.start else fog.end - (fog.end - fog.start) * bound / scale
    arg = math.log(scale / bound)  # density d = arg (exp) or (d d)^2 = arg (exp2)
    return (arg if fog.mode == "exp" else math.sqrt(arg)) / fog.density


def _fog_span(fog, cam, lo, hi) -> tuple[float, float]:
    """The nearest fog distance over the box [lo, hi] (eye-space |z| for fog.distance 'depth',
    the distance to the eye for 'euclidean'), and the view depth of its farthest corner."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    rel = corners - cam.eye
    z = rel @ cam.forward
    a, b = float(z.min()), float(z.max())
    if fog.distance == "depth":
        return (0.0 if a <= 0.0 <= b else min(abs(a), abs(b))), b
    return _box_distance(cam.eye, lo, hi), b


def fog_cull(scene: Scene, cam, boxes, visible, lights, mats, bound: float = LINEAR_BOUND) -> FogCull | None:
    """The visible meshes the fog hides to within ``bound``; None when the fog is off.

    A pixel shows C' = f C + (1 - f) C_fog with the lit colour C in [0, C_max] per channel
    (C_max: the largest emission plus global ambient term over the visible materials plus the
    sum of every light's bound, culled ones included: what the unculled model can reach). With
    f <= F every such C', and the fog colour itself (f = 0), lie in one interval of width
    F * W per channel, W = max(C_max, C_fog) (C_fog >= 0 is inside it). A mesh is culled when
    F * W < bound for F the largest f over its bounding box (f is monotonic: at the box's
    nearest point); then each of its pixels, given the fog colour, is within F * W of the
    unculled image. Where an unculled surface lies behind a culled mesh (further along the
    ray, so at least as far in the fog: F bounds its f too) the renderer shades that surface
    instead (fogcull.py): also within F * W. This is a bound of its own, not added to the
    culled lights' (``culled_error``): a fog-culled pixel either takes the fog colour (no light
    is evaluated there) or is the interval case above, where C already includes the culled
    lights; every other pixel is shaded as without fog culling. So each pixel errs by at most
    the larger of the two, both below ``bound``."""
    fog = scene.fog
    if fog.mode == "off":
        return None
    c_fog = max(float(c) for c in fog.color)
    base = max((float(np.max(np.asarray(m.emission, float) + np.asarray(m.ambient, float)
                             * np.asarray(scene.ambient, float))) for m in mats), default=0.0)
    c_max = base + sum(l["bound"] for l in lights)
    scale = max(c_max, c_fog)
    dist = cull_distance(fog, scale, bound)
    if not fog_fades(fog):
        why = ("the linear fog grows toward far surfaces (end < start)" if fog.mode == "linear"
               else "density 0: the fog factor is 1 everywhere")
        return FogCull((), scale, dist, math.inf, 0.0, bound, f"nothing culled: {why}")
    from .fog import fog_factor  # noqa: PLC0415

    out = []
    for i in visible:
        near, depth_max = _fog_span(fog, cam, *boxes[i])
        f = float(fog_factor(fog, np.array([near * (1.0 - FOG_DISTANCE_MARGIN)]))[0])
        if f < 1.0 and f * scale < bound:
            out.append(FogCulledMesh(i, scene.meshes[i].name, near, f, f * scale, depth_max))
    near = min((m.nearest for m in out), default=math.inf)
    err = max((m.error for m in out), default=0.0)
    why = (f"{len(out)} of {len(visible)} visible meshes lie beyond the cull distance" if out
           else "no visible mesh lies wholly beyond the cull distance")
    return FogCull(tuple(out), scale, dist, near, err, bound, why)


def make_plan(scene: Scene, cull_bound: float = LINEAR_BOUND, full: bool = False,
              fog_culling: bool = True) -> ShadingPlan:
    """The plan for ``scene``; ``full=True`` is the baseline without a plan: every term of every
    light, no culling, and float64 (the precision a renderer must take when it does not look
    at the scene's extent). ``fog_culling=False``: the minimal plan without fog culling."""
    cam, boxes, visible = _bounds(scene)
    used_mats = sorted({int(k) for i in visible
                        for k in np.flatnonzero(np.bincount(scene.meshes[i].material_index, minlength=1))})
    table = scene.materials or (Material(),)  # no materials: the renderer's default material
    mats = [table[k] for k in used_mats]
    ka = np.array([m.ambient for m in mats]) if mats else np.zeros((0, 3))
    kd = np.array([m.diffuse for m in mats]) if mats else np.zeros((0, 3))
    ks = np.array([m.specular for m in mats]) if mats else np.zeros((0, 3))
    ke = np.array([m.emission for m in mats]) if mats else np.zeros((0, 3))

    lights = []
    for idx, l in enumerate(scene.lights):
        ia, idf, isp = (np.asarray(c, float) for c in (l.ambient, l.diffuse, l.specular))
        amb = bool(mats) and bool(np.any(ka * ia))
        dif = bool(mats) and bool(np.any(kd * idf))
        spe = bool(mats) and bool(np.any(ks * isp))
        positional = l.type != "directional"
        attenuated = positional and not (l.constant_attenuation == 1.0 and l.linear_attenuation == 0.0
                                         and l.quadratic_attenuation == 0.0)
        spot = l.type == "spot" and l.spot_cutoff != 180.0
        peak = float(np.max(ka * ia + kd * idf + ks * isp)) if mats else 0.0
        att_max, spot_max, reason = 1.0, 1.0, ""
        if positional and visible:
            d = min(_box_distance(np.asarray(l.position, float), *boxes[i]) for i in visible)
            den = l.constant_attenuation + l.linear_attenuation * d + l.quadratic_attenuation * d * d
            att_max = 1.0 / max(den, 1e-20)
            if spot and all(_cone_misses_box(l, *boxes[i]) for i in visible):
                spot_max, reason = 0.0, "every visible mesh is outside its cone"
        bound = peak * att_max * spot_max if visible else 0.0
        if not reason:
            reason = f"nearest visible geometry at distance {d:.3g}" if positional and visible else ""
        lights.append(dict(index=idx, name=l.name, kind=l.type, ambient=amb, diffuse=dif, specular=spe,
                           attenuation=attenuated, spot=spot, bound=bound, reason=reason))
    # cull the weakest lights while their summed bound stays below the allowed error
    culled_error = 0.0
    if not full:
        for d in sorted(lights, key=lambda d: d["bound"]):
            if culled_error + d["bound"] < cull_bound:
                culled_error += d["bound"]
                d["culled"] = True
    fogc = fog_cull(scene, cam, boxes, visible, lights, mats, cull_bound) if fog_culling and not full else None
    plans = tuple(LightPlan(culled=d.pop("culled", False), **d) for d in lights)
    if full:
        plans = tuple(LightPlan(index=p.index, name=p.name, kind=p.kind, ambient=True, diffuse=True, specular=True,
                                attenuation=p.kind != "directional", spot=p.kind == "spot", culled=False,
                                bound=p.bound, reason=p.reason) for p in plans)
    if full:  # nothing decided from the scene: the safe precision
        precision, why = "float64", "full plan: no precision choice, float64 everywhere"
    else:
        precision, why = choose_precision(scene, cam, visible, boxes)
    shininess = {float(m.shininess) for m in mats}
    n_int = None
    if not full and len(shininess) == 1:
        n = shininess.pop()
        if n.is_integer() and 0 <= n <= MAX_INT_EXPONENT:
            n_int = int(n)
    return ShadingPlan(
        integer_exponent=n_int,
        lights=plans,
        emission=full or bool(np.any(ke)),
        global_ambient=full or bool(np.any(ka * np.asarray(scene.ambient, float))),
        fog=scene.fog.mode != "off",
        precision=precision,
        precision_reason=why,
        cull_bound=cull_bound,
        culled_error=culled_error,
        visible_meshes=tuple(visible),
        full=full,
        fog_cull=fogc,
    )


def explain(plan: ShadingPlan, scene: Scene) -> str:
    lines = [f"shading plan for {scene.name!r} ({'full: every term' if plan.full else 'minimal'})"]
    lines.append(f"  visible meshes: {len(plan.visible_meshes)} of {len(scene.meshes)}")
    lines.append(f"  emission term: {'yes' if plan.emission else 'no (all Ke are zero)'}")
    lines.append(f"  global ambient term: {'yes' if plan.global_ambient else 'no (Ia * Ka is zero)'}")
    lines.append(f"  fog: {scene.fog.mode if plan.fog else 'off'}")
    lines.append(f"  precision: {plan.precision} ({plan.precision_reason})")
    if plan.integer_exponent is not None:
        n = plan.integer_exponent
        lines.append(f"  specular power: x^{n} by repeated squaring ({max(0, n.bit_length() - 1 + bin(n).count('1') - 1)} "
                     f"multiplications; every visible material has shininess {n})")
    else:
        lines.append("  specular power: general pow" + ("" if plan.full else
                     f" (the visible materials' shininess is not one integer <= {MAX_INT_EXPONENT})"))
    lines.append(f"  light culling bound: {plan.cull_bound:.3g} linear (half an 8-bit sRGB code value / 12.92); "
                 f"culled lights may change a pixel by at most {plan.culled_error:.3g}")
    fc = plan.fog_cull
    if fc is not None:
        lines.append(f"  fog culling: {fc.reason}; cull distance {fc.distance:.4g} ({scene.fog.distance}), where "
                     f"f * {fc.scale:.3g} (the largest lit or fog colour) reaches the bound {fc.bound:.3g}")
        if fc.meshes:
            lines.append(f"  fog-culled pixels take the fog colour and may change by at most {fc.error:.3g} "
                         "(a bound of its own: a pixel has either this error or the culled lights')")
        for m in fc.meshes:
            lines.append(f"  mesh {m.index} {m.name!r}: fog-culled, nearest point at {m.nearest:.4g}, "
                         f"f <= {m.factor:.3g}, changes a pixel by at most {m.error:.3g}")
    elif scene.fog.mode != "off" and not plan.full:
        lines.append("  fog culling: off")
    for l in plan.lights:
        if l.culled:
            lines.append(f"  light {l.index} {l.name!r} ({l.kind}): culled, contributes at most {l.bound:.3g}"
                         + (f" ({l.reason})" if l.reason else ""))
            continue
        terms = [t for t, on in (("ambient", l.ambient), ("diffuse", l.diffuse), ("specular", l.specular)) if on]
        extra = [t for t, on in (("attenuation", l.attenuation), ("spot cone", l.spot)) if on]
        lines.append(f"  light {l.index} {l.name!r} ({l.kind}): {', '.join(terms) or 'nothing'}"
                     + (f"; {', '.join(extra)}" if extra else "") + f"; contributes at most {l.bound:.3g}")
    return "\n".join(lines)
