"""The course's illumination equation as Blender nodes, shared by shader and geometry node trees.

    I = Ke + Ia Ka + sum_l att_l spot_l (Ia_l Ka + Id_l Kd max(N.L, 0) + Is_l Ks clamp(R.V, 0, 1)^n [N.L > 0])

(toon shading: max(N.L, 0) and the specular factor replaced by their bands, ``toon_levels``)

(phong_core/lighting.py; course slides 3.1-3.2 and 4.2; glspec21 section 2.14.1). The same
builder writes a shader node tree (per-pixel Phong: P, N, V from the Geometry node) and a
geometry node tree (Gouraud per corner, flat per face: P, N, V fields in world space), because
Math and Vector Math nodes exist in both. Every value is either a node socket or a Python
constant; constants are folded here so a scene gets only the nodes it needs.

``Graph`` wraps a node tree: ``g.vmath('ADD', a, b)`` returns the output socket of a new Vector
Math node fed by sockets or constants. ``phong_equation`` returns the colour socket.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import bpy

Value = object  # a NodeSocket, a float, or a 3-tuple of floats

_SCALAR_OUTPUT_OPS = {"DOT_PRODUCT", "LENGTH", "DISTANCE"}


def is_socket(v) -> bool:
    return isinstance(v, bpy.types.NodeSocket)


def _vec(v):
    return tuple(float(x) for x in v)


class Graph:
    """Node-creating helpers on one node tree (shader or geometry)."""

    def __init__(self, tree):
        self.tree = tree
        self.count = 0

    def new(self, bl_type: str, label: str | None = None, **props):
        node = self.tree.nodes.new(bl_type)
        for k, v in props.items():
            setattr(node, k, v)
        if label:
            node.label = label
        self.count += 1
        return node

    def feed(self, socket, value) -> None:
        if is_socket(value):
            self.tree.links.new(value, socket)
        elif isinstance(value, (tuple, list)):
            n = len(socket.default_value)
            socket.default_value = _vec(value)[:n] + (1.0,) * (n - len(value))
        else:
            socket.default_value = float(value)

    # -- vector maths (3-vectors and colours alike) -----------------------------------------
    def vmath(self, op: str, *args, label=None):
        node = self.new("ShaderNodeVectorMath", label, operation=op)
        for i, a in enumerate(args):
            self.feed(node.inputs[i], a)
        return node.outputs["Value" if op in _SCALAR_OUTPUT_OPS else "Vector"]

    def add(self, a, b):
        if a is None:
            return b
        if b is None:
            return a
        if not is_socket(a) and not is_socket(b):
            return tuple(x + y for x, y in zip(_vec(a), _vec(b)))
        if not is_socket(a) and not any(_vec(a)):
            return b
        if not is_socket(b) and not any(_vec(b)):
            return a
        return self.vmath("ADD", a, b)

    def sub(self, a, b):
        if not is_socket(a) and not is_socket(b):
            return tuple(x - y for x, y in zip(_vec(a), _vec(b)))
        return self.vmath("SUBTRACT", a, b)

    def mul(self, a, b):
        """Component-wise product of two colours."""
        if not is_socket(a) and not is_socket(b):
            return tuple(x * y for x, y in zip(_vec(a), _vec(b)))
        if not is_socket(a) and all(x == 1.0 for x in _vec(a)):
            return b
        if not is_socket(b) and all(x == 1.0 for x in _vec(b)):
            return a
        return self.vmath("MULTIPLY", a, b)

    def scale(self, v, s):
        """Vector times scalar."""
        if not is_socket(s) and float(s) == 1.0:
            return v
        if not is_socket(v) and not is_socket(s):
            return tuple(x * float(s) for x in _vec(v))
        node = self.new("ShaderNodeVectorMath", operation="SCALE")
        self.feed(node.inputs[0], v)
        self.feed(node.inputs["Scale"], s)
        return node.outputs["Vector"]

    def dot(self, a, b):
        return self.vmath("DOT_PRODUCT", a, b)

    def normalize(self, v):
        return self.vmath("NORMALIZE", v)

    def clamp01(self, v):
        """Component-wise clamp of a colour to [0, 1]."""
        return self.vmath("MINIMUM", self.vmath("MAXIMUM", v, (0.0, 0.0, 0.0)), (1.0, 1.0, 1.0))

    # -- scalar maths ------------------------------------------------------------------------
    def math(self, op: str, *args, clamp: bool = False, label=None):
        node = self.new("ShaderNodeMath", label, operation=op, use_clamp=clamp)
        for i, a in enumerate(args):
            self.feed(node.inputs[i], a)
        return node.outputs[0]

    def fmul(self, a, b):
        if a is None:
            return b
        if b is None:
            return a
        if not is_socket(a) and not is_socket(b):
            return float(a) * float(b)
        return self.math("MULTIPLY", a, b)


@dataclass
class MaterialInputs:
    """Ka, Kd, Ks, Ke (colours) and n: sockets or constants."""

    ambient: Value
    diffuse: Value
    specular: Value
    emission: Value
    shininess: Value
    has_specular: bool = True  # False: no specular nodes at all for this material
    toon_edges: tuple = ()  # toon shading: the band edges (Values; 2.0 past the material's K - 1)
    toon_step: Value = 1.0  # toon shading: 1 / (K - 1)


@dataclass
class LightInputs:
    """One light as the equation needs it. ``position`` and ``z_axis`` (the light's +Z axis in
    world space, unit: toward a sun, against a spot's direction) are sockets when they follow
    the light object live, constants otherwise."""

    name: str
    kind: str  # point | directional | spot
    position: Value
    z_axis: Value
    ambient: tuple
    diffuse: tuple
    specular: tuple
    kc: float = 1.0
    kl: float = 0.0
    kq: float = 0.0
    cos_cutoff: float = -2.0  # <= -1: no cone (cutoff 180)
    exponent: float = 0.0
    use_ambient: bool = False
    use_specular: bool = True
    use_diffuse: bool = True


@dataclass
class EquationOptions:
    global_ambient: tuple = (0.2, 0.2, 0.2)
    specular_model: str = "phong"  # phong (R.V) | blinn (N.H)
    clamp: bool = False  # clamp_vertex_colors
    separate_specular: bool = False
    attenuation_cutoff: float = 0.0
    toon: bool = False  # quantize N.L and the specular factor into the material's bands (toon_levels)


# Toon: an edge past a material's K - 1 bands; the clamped value never exceeds it
TOON_UNUSED_EDGE = 2.0


def toon_edge_values(bands: int, edges, count: int) -> tuple:
    """The ``count`` edges of a material with ``bands`` (K) and ``edges`` as the node setup takes
    them: its first K - 1 edges, then TOON_UNUSED_EDGE."""
    return tuple(float(edges[i]) if i < bands - 1 else TOON_UNUSED_EDGE for i in range(count))


def toon_levels(g: Graph, x, edges, step, label: str):
    """Toon shading's bands (phong_core/lighting.py toon_levels), floor-free:

        q(x) = step * sum_i [clamp(x, 0, 1) > e_i]        step = 1 / (K - 1)

    Comparisons and additions only, so Cycles and EEVEE evaluate the same float32 arithmetic
    as the core (a Color Ramp would be baked into a 256-entry table by Cycles)."""
    # [x] => [clamp 0..1] => [> e_1] + [> e_2] + ... => [x step]
    xc = g.math("MULTIPLY", x, 1.0, clamp=True, label=f"{label} clamped")
    count = None
    for i, e in enumerate(edges):
        above = g.math("GREATER_THAN", xc, e, label=f"{label} > edge {i + 1}")
        count = above if count is None else g.math("ADD", count, above)
    return g.fmul(count, step)


def attenuation(g: Graph, lt: LightInputs, Lv, label: str):
    """att = 1 / max(kc + kl d + kq d^2, 1e-20) (glspec21 eq. 2.4), or None when it is 1."""
    # [Lpos - P] => [Dot Lv.Lv]=d^2 (, [Length]=d) => [kc + kl d + kq d^2] => [1 / max(., 1e-20)]
    if lt.kind == "directional" or (lt.kc == 1.0 and lt.kl == 0.0 and lt.kq == 0.0):
        return None
    den = float(lt.kc) if lt.kc else None
    if lt.kq:
        d2 = g.dot(Lv, Lv)
        q = d2 if lt.kq == 1.0 else g.math("MULTIPLY", d2, lt.kq)
        den = q if den is None else g.math("ADD", q, den)
    if lt.kl:
        d = g.vmath("LENGTH", Lv)
        term = g.math("MULTIPLY", d, lt.kl)
        den = term if den is None else g.math("ADD", term, den)
    if den is None:  # kc = kl = kq = 0: GL divides by zero; the core floors the denominator
        den = 0.0
    if not is_socket(den):
        return 1.0 / max(den, 1e-20)
    return g.math("DIVIDE", 1.0, g.math("MAXIMUM", den, 1e-20), label=f"{label} attenuation")


def spot_effect(g: Graph, lt: LightInputs, L, label: str):
    """(-L.S)^e inside the cone, 0 outside (glspec21 eq. 2.5), or None for no cone."""
    # [L . Z_light]=c => [1 - (c < cos cutoff)] x [clamp(c)^e]
    if lt.kind != "spot" or lt.cos_cutoff <= -1.0:
        return None
    c = g.dot(L, lt.z_axis)  # -L.S with S = -Z_light
    # inside when c >= cos cutoff, the edge included (GL: the spot factor is 0 when c < cos cutoff)
    inside = g.math("SUBTRACT", 1.0, g.math("LESS_THAN", c, lt.cos_cutoff), label=f"{label} inside cone")
    if lt.exponent == 0.0:
        return inside
    cone = g.math("POWER", g.math("MAXIMUM", c, 0.0), lt.exponent, label=f"{label} spot exponent")
    return g.math("MULTIPLY", inside, cone)


def phong_equation(g: Graph, P, N, V, mat: MaterialInputs, lights, opts: EquationOptions, split: bool = False):
    """Build the equation; returns the colour (socket). P, N, V: world-space sockets, N and V unit.

    ``split``: with clamped colours and a separate specular colour, return the two clamped
    colours (primary, secondary) instead: Gouraud interpolates them apart and adds them per
    pixel (GL_SEPARATE_SPECULAR_COLOR; phong_core/shading.py)."""
    # [Ke] + [Ia x Ka]
    primary = g.add(mat.emission, g.mul(opts.global_ambient, mat.ambient))
    secondary = None
    specular_lights = [lt for lt in lights if lt.use_specular and mat.has_specular]
    nv = g.dot(N, V) if specular_lights and opts.specular_model == "phong" else None
    for lt in lights:
        label = lt.name
        # point/spot: [Lpos] - [P] => [Normalize] = L;  sun: L = +Z of the light
        if lt.kind == "directional":
            L, factor = lt.z_axis, None
        else:
            Lv = g.sub(lt.position, P)
            L = g.normalize(Lv)
            factor = attenuation(g, lt, Lv, label)
            spot = spot_effect(g, lt, L, label)
            if spot is not None:
                factor = g.fmul(factor, spot)
            if factor is not None and opts.attenuation_cutoff > 0.0 and is_socket(factor):
                # Mesa: a light whose attenuation is below the cutoff is skipped
                keep = g.math("GREATER_THAN", factor, opts.attenuation_cutoff)
                factor = g.math("MULTIPLY", factor, keep)
        # [N . L] => [max 0] => [x Id Kd]  (+ [Ia_l Ka])  => [x att spot]
        ndl = g.dot(N, L)
        term = None
        if lt.use_diffuse and any(lt.diffuse):
            lambert = (toon_levels(g, ndl, mat.toon_edges, mat.toon_step, f"{label} N.L") if opts.toon
                       else g.math("MAXIMUM", ndl, 0.0, label=f"{label} N.L"))
            term = g.scale(g.mul(lt.diffuse, mat.diffuse), lambert)
        if lt.use_ambient:
            term = g.add(term, g.mul(lt.ambient, mat.ambient))
        if factor is not None and term is not None:
            term = g.scale(term, factor)
        primary = g.add(primary, term)
        if lt in specular_lights:
            # phong: [2 (N.L)(N.V) - L.V] clamped => [^n] x [N.L > 0] => [x Is Ks]
            # blinn: [Normalize L + V]=H => [N . H] clamped => [^n] x [N.L > 0] => [x Is Ks]
            if opts.specular_model == "phong":
                t = g.math("MULTIPLY", ndl, nv)
                base = g.math("SUBTRACT", g.math("ADD", t, t), g.dot(L, V), clamp=True, label=f"{label} R.V")
            else:
                H = g.normalize(g.add(L, V))
                base = g.math("MULTIPLY", g.dot(N, H), 1.0, clamp=True, label=f"{label} N.H")
            s = g.math("POWER", base, mat.shininess, label=f"{label} ^n")
            s = g.math("MULTIPLY", s, g.math("GREATER_THAN", ndl, 0.0))
            if opts.toon:
                s = toon_levels(g, s, mat.toon_edges, mat.toon_step, f"{label} specular")
            if factor is not None:
                s = g.fmul(s, factor)
            spec = g.scale(g.mul(lt.specular, mat.specular), s)
            secondary = g.add(secondary, spec)
    if opts.clamp and opts.separate_specular and split:
        return g.clamp01(primary), (g.clamp01(secondary) if secondary is not None else (0.0, 0.0, 0.0))
    if opts.clamp and opts.separate_specular and secondary is not None:
        return g.clamp01(g.add(g.clamp01(primary), g.clamp01(secondary)))
    colour = g.add(primary, secondary)
    if opts.clamp:
        colour = g.clamp01(colour)
    return colour


def light_inputs(light, plan_entry, position, z_axis) -> LightInputs:
    """LightInputs of a core ``Light`` with the given position / axis values."""
    cutoff = float(light.spot_cutoff) if light.type == "spot" else 180.0
    return LightInputs(
        name=light.name, kind=light.type, position=position, z_axis=z_axis,
        ambient=tuple(light.ambient), diffuse=tuple(light.diffuse), specular=tuple(light.specular),
        kc=float(light.constant_attenuation), kl=float(light.linear_attenuation), kq=float(light.quadratic_attenuation),
        cos_cutoff=-2.0 if cutoff >= 180.0 else math.cos(math.radians(cutoff)),
        exponent=float(light.spot_exponent) if light.type == "spot" else 0.0,
        use_ambient=plan_entry.ambient, use_specular=plan_entry.specular,
        use_diffuse=getattr(plan_entry, "diffuse", True),
    )
