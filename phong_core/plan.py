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

Without a plan (``full=True``, ``--plan full``) every term of every light is evaluated and
the precision is float64.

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

    @property
    def active_lights(self) -> tuple[LightPlan, ...]:
        return tuple(l for l in self.lights if l.active)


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


def make_plan(scene: Scene, cull_bound: float = LINEAR_BOUND, full: bool = False) -> ShadingPlan:
    """The plan for ``scene``; ``full=True`` is the baseline without a plan: every term of every
    light, no culling, and float64 (the precision a renderer must take when it does not look
    at the scene's extent)."""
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
