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


@dataclass(frozen=True)
class LightShape:
    """What the equation builds for one light: the decisions ``light_terms`` takes from its
    values (which terms, attenuation and cone are there), none of the values themselves. Lights
    of one shape in one tree share a light group (``light_group``)."""

    kind: str
    att: tuple  # (): none; ('const',): 1 / kc folded; ('poly', kc != 0, kl != 0, kq != 0, kq == 1)
    spot: str  # '': no cone; 'inside': exponent 0; 'cone'
    diffuse: bool
    ambient: bool
    specular: bool


def light_shape(lt: LightInputs, mat: MaterialInputs) -> LightShape:
    if lt.kind == "directional" or (lt.kc == 1.0 and lt.kl == 0.0 and lt.kq == 0.0):
        att = ()
    elif not lt.kl and not lt.kq:
        att = ("const",)
    else:
        att = ("poly", bool(lt.kc), bool(lt.kl), bool(lt.kq), lt.kq == 1.0)
    spot = "" if lt.kind != "spot" or lt.cos_cutoff <= -1.0 else ("inside" if lt.exponent == 0.0 else "cone")
    return LightShape(kind=lt.kind, att=att, spot=spot, diffuse=bool(lt.use_diffuse and any(_vec(lt.diffuse))),
                      ambient=bool(lt.use_ambient), specular=bool(lt.use_specular and mat.has_specular))


def constant_attenuation(lt: LightInputs) -> float:
    """att of a light with kl = kq = 0: 1 / max(kc, 1e-20), folded (GL divides by kc = 0; the core floors it)."""
    return 1.0 / max(float(lt.kc) if lt.kc else 0.0, 1e-20)


def attenuation(g: Graph, lt: LightInputs, Lv, label: str, shape: LightShape | None = None):
    """att = 1 / max(kc + kl d + kq d^2, 1e-20) (glspec21 eq. 2.4), or None when it is 1.
    ``shape``: the decisions (``light_shape``; when ``lt`` holds sockets, those of its values)."""
    # [Lpos - P] => [Dot Lv.Lv]=d^2 (, [Length]=d) => [kc + kl d + kq d^2] => [1 / max(., 1e-20)]
    att = (shape or light_shape(lt, MaterialInputs(0, 0, 0, 0, 0))).att
    if not att:
        return None
    if att[0] == "const":
        return lt.kc if is_socket(lt.kc) else constant_attenuation(lt)  # a light group's input holds it folded
    _, has_kc, has_kl, has_kq, kq_one = att
    den = (lt.kc if is_socket(lt.kc) else float(lt.kc)) if has_kc else None
    if has_kq:
        d2 = g.dot(Lv, Lv)
        q = d2 if kq_one else g.math("MULTIPLY", d2, lt.kq)
        den = q if den is None else g.math("ADD", q, den)
    if has_kl:
        d = g.vmath("LENGTH", Lv)
        term = g.math("MULTIPLY", d, lt.kl)
        den = term if den is None else g.math("ADD", term, den)
    return g.math("DIVIDE", 1.0, g.math("MAXIMUM", den, 1e-20), label=f"{label} attenuation")


def spot_effect(g: Graph, lt: LightInputs, L, label: str, shape: LightShape | None = None):
    """(-L.S)^e inside the cone, 0 outside (glspec21 eq. 2.5), or None for no cone."""
    # [L . Z_light]=c => [1 - (c < cos cutoff)] x [clamp(c)^e]
    spot = (shape or light_shape(lt, MaterialInputs(0, 0, 0, 0, 0))).spot
    if not spot:
        return None
    c = g.dot(L, lt.z_axis)  # -L.S with S = -Z_light
    # inside when c >= cos cutoff, the edge included (GL: the spot factor is 0 when c < cos cutoff)
    inside = g.math("SUBTRACT", 1.0, g.math("LESS_THAN", c, lt.cos_cutoff), label=f"{label} inside cone")
    if spot == "inside":
        return inside
    cone = g.math("POWER", g.math("MAXIMUM", c, 0.0), lt.exponent, label=f"{label} spot exponent")
    return g.math("MULTIPLY", inside, cone)


def light_terms(g: Graph, P, N, V, nv, mat: MaterialInputs, lt: LightInputs, opts: EquationOptions,
                shape: LightShape):
    """(term, spec) of one light: its ambient + diffuse term and its specular term, each None
    when absent. ``shape`` makes every decision, so ``lt`` and ``mat`` may hold sockets where
    the inline equation has constants (a light group's inputs) and the nodes stay the same."""
    label = lt.name
    # point/spot: [Lpos] - [P] => [Normalize] = L;  sun: L = +Z of the light
    if shape.kind == "directional":
        L, factor = lt.z_axis, None
    else:
        Lv = g.sub(lt.position, P)
        L = g.normalize(Lv)
        factor = attenuation(g, lt, Lv, label, shape)
        spot = spot_effect(g, lt, L, label, shape)
        if spot is not None:
            factor = g.fmul(factor, spot)
        if factor is not None and opts.attenuation_cutoff > 0.0 and (shape.spot or shape.att[:1] == ("poly",)):
            # Mesa: a light whose attenuation is below the cutoff is skipped (a folded constant
            # attenuation is the plan's to cull)
            keep = g.math("GREATER_THAN", factor, opts.attenuation_cutoff)
            factor = g.math("MULTIPLY", factor, keep)
    # [N . L] => [max 0] => [x Id Kd]  (+ [Ia_l Ka])  => [x att spot]
    ndl = g.dot(N, L)
    term = None
    if shape.diffuse:
        lambert = (toon_levels(g, ndl, mat.toon_edges, mat.toon_step, f"{label} N.L") if opts.toon
                   else g.math("MAXIMUM", ndl, 0.0, label=f"{label} N.L"))
        term = g.scale(g.mul(lt.diffuse, mat.diffuse), lambert)
    if shape.ambient:
        term = g.add(term, g.mul(lt.ambient, mat.ambient))
    if factor is not None and term is not None:
        term = g.scale(term, factor)
    spec = None
    if shape.specular:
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
    return term, spec


# Lights of one shape from which a shared light group replaces a copy of their nodes per light
GROUP_MIN_LIGHTS = 3
LIGHT_GROUP_KEY = "phong_compare_light_group"  # on a light group: what it was built for


def phong_equation(g: Graph, P, N, V, mat: MaterialInputs, lights, opts: EquationOptions, split: bool = False):
    """Build the equation; returns the colour (socket). P, N, V: world-space sockets, N and V unit.

    ``split``: with clamped colours and a separate specular colour, return the two clamped
    colours (primary, secondary) instead: Gouraud interpolates them apart and adds them per
    pixel (GL_SEPARATE_SPECULAR_COLOR; phong_core/shading.py).

    Point and spot lights that share their shape (``light_shape``) with at least
    GROUP_MIN_LIGHTS - 1 others (an area light's grid) are one node group each, built once
    (``light_group``) with the light's values as inputs, in place of a copy of every node per
    light: the same nodes, in the same order, so the same values; Blender's cost of adding a node
    grows with the nodes already in its tree, so copies cost quadratic time."""
    # [Ke] + [Ia x Ka]
    primary = g.add(mat.emission, g.mul(opts.global_ambient, mat.ambient))
    secondary = None
    shapes = [light_shape(lt, mat) for lt in lights]
    nv = g.dot(N, V) if any(s.specular for s in shapes) and opts.specular_model == "phong" else None
    counts: dict = {}
    for s in shapes:
        counts[s] = counts.get(s, 0) + 1
    for lt, shape in zip(lights, shapes):
        if shape.kind != "directional" and counts[shape] >= GROUP_MIN_LIGHTS and (shape.diffuse or shape.ambient
                                                                               or shape.specular):
            primary, secondary = light_group_node(g, shape, lt, P, N, V, nv, mat, opts, primary, secondary)
            continue
        term, spec = light_terms(g, P, N, V, nv, mat, lt, opts, shape)
        primary = g.add(primary, term)
        if spec is not None:
            secondary = g.add(secondary, spec)
    if opts.clamp and opts.separate_specular and split:
        return g.clamp01(primary), (g.clamp01(secondary) if secondary is not None else (0.0, 0.0, 0.0))
    if opts.clamp and opts.separate_specular and secondary is not None:
        return g.clamp01(g.add(g.clamp01(primary), g.clamp01(secondary)))
    colour = g.add(primary, secondary)
    if opts.clamp:
        colour = g.clamp01(colour)
    return colour


# ----------------------------------------------------------------------------- light groups
_ONE = (1.0, 1.0, 1.0)


def _group_inputs(shape: LightShape, mat: MaterialInputs, opts: EquationOptions):
    """The inputs of a light group of ``shape``: (name, 'VECTOR' | 'FLOAT') in order."""
    vec, flt = "VECTOR", "FLOAT"
    out = []
    if shape.diffuse or shape.ambient:
        out.append(("Primary", vec))
    if shape.specular:
        out.append(("Secondary", vec))
    out += [("P", vec), ("N", vec)]
    if shape.specular:
        out.append(("V", vec))
        if opts.specular_model == "phong":
            out.append(("N.V", flt))
    out.append(("Position", vec))
    if shape.spot:
        out += [("Z", vec), ("Cos Cutoff", flt)] + ([("Exponent", flt)] if shape.spot == "cone" else [])
    if shape.att[:1] == ("const",):
        out.append(("Attenuation", flt))
    elif shape.att:
        _, has_kc, has_kl, has_kq, kq_one = shape.att
        out += [(k, flt) for k, on in (("kc", has_kc), ("kl", has_kl), ("kq", has_kq and not kq_one)) if on]
    for key, on, sock in (("Ambient", shape.ambient, "Ka"), ("Diffuse", shape.diffuse, "Kd"),
                          ("Specular", shape.specular, "Ks")):
        if on:
            out.append((key, vec))  # the light's colour, times the material's when that is a constant
            if is_socket(getattr(mat, {"Ka": "ambient", "Kd": "diffuse", "Ks": "specular"}[sock])):
                out.append((sock, vec))
    if shape.specular and is_socket(mat.shininess):
        out.append(("n", flt))
    if opts.toon:
        out += [(f"Toon Edge {i + 1}", flt) for i, e in enumerate(mat.toon_edges) if is_socket(e)]
        if is_socket(mat.toon_step):
            out.append(("Toon Step", flt))
    return out


def _group_key(tree_type, shape, mat, opts, inputs) -> str:
    """What a light group depends on besides its inputs: the material constants it holds."""
    def const(v):
        return None if is_socket(v) else (_vec(v) if isinstance(v, (tuple, list)) else float(v))
    baked = (const(mat.shininess), tuple(const(e) for e in mat.toon_edges), const(mat.toon_step))
    return repr((tree_type, shape, opts.specular_model, opts.toon, opts.attenuation_cutoff, baked,
                 tuple(n for n, _ in inputs)))


def light_group(tree_type: str, shape: LightShape, mat: MaterialInputs, opts: EquationOptions):
    """The node group (``tree_type``: ShaderNodeTree or GeometryNodeTree) of one light of
    ``shape``: Primary and Secondary in, the light's terms added to them out (``light_terms``
    on its inputs). Found again when built before for the same shape and constants."""
    from .nodes_tree import new_interface_socket, set_interface_range, tag, layout  # noqa: PLC0415

    inputs = _group_inputs(shape, mat, opts)
    key = _group_key(tree_type, shape, mat, opts, inputs)
    for tree in bpy.data.node_groups:
        if tree.get(LIGHT_GROUP_KEY) == key and tree.bl_idname == tree_type:
            return tree, inputs
    count = sum(1 for t in bpy.data.node_groups if t.get(LIGHT_GROUP_KEY) is not None)
    tree = bpy.data.node_groups.new(f"PhongCompare Light {count + 1} ({shape.kind})", tree_type)
    tree[LIGHT_GROUP_KEY] = key
    types = {"VECTOR": "NodeSocketVector", "FLOAT": "NodeSocketFloat"}
    for name, kind in inputs:
        set_interface_range(new_interface_socket(tree, name, "INPUT", types[kind]))
    outputs = [n for n in ("Primary", "Secondary") if n in dict(inputs)]
    for name in outputs:
        new_interface_socket(tree, name, "OUTPUT", "NodeSocketVector")
    gg = Graph(tree)
    gin, gout = gg.new("NodeGroupInput"), gg.new("NodeGroupOutput")
    sock = {name: gin.outputs[name] for name, _ in inputs}
    get = sock.get
    lt = LightInputs(name="light", kind=shape.kind, position=sock["Position"], z_axis=get("Z"),
                     ambient=get("Ambient", (0.0, 0.0, 0.0)), diffuse=get("Diffuse", (0.0, 0.0, 0.0)),
                     specular=get("Specular", (0.0, 0.0, 0.0)),
                     kc=get("Attenuation", get("kc", 0.0)), kl=get("kl", 0.0), kq=get("kq", 1.0),
                     cos_cutoff=get("Cos Cutoff", -2.0), exponent=get("Exponent", 0.0))
    m = MaterialInputs(ambient=get("Ka", _ONE), diffuse=get("Kd", _ONE), specular=get("Ks", _ONE), emission=None,
                       shininess=get("n", mat.shininess), has_specular=shape.specular,
                       toon_edges=tuple(get(f"Toon Edge {i + 1}", e) for i, e in enumerate(mat.toon_edges)),
                       toon_step=get("Toon Step", mat.toon_step))
    term, spec = light_terms(gg, sock["P"], sock["N"], get("V"), get("N.V"), m, lt, opts, shape)
    if "Primary" in outputs:
        gg.feed(gout.inputs["Primary"], gg.add(sock["Primary"], term))
    if "Secondary" in outputs:
        gg.feed(gout.inputs["Secondary"], gg.add(sock["Secondary"], spec))
    tag(tree)
    layout(tree)
    return tree, inputs


def light_group_node(g: Graph, shape, lt: LightInputs, P, N, V, nv, mat: MaterialInputs, opts, primary, secondary):
    """One light as an instance of its ``light_group``: returns (primary, secondary) with its terms added."""
    tree, inputs = light_group(g.tree.bl_idname, shape, mat, opts)
    node = g.new("ShaderNodeGroup" if g.tree.bl_idname == "ShaderNodeTree" else "GeometryNodeGroup", lt.name)
    node.node_tree = tree
    names = dict(inputs)
    values = {"Primary": primary, "Secondary": secondary if secondary is not None else (0.0, 0.0, 0.0),
              "P": P, "N": N, "V": V, "N.V": nv, "Position": lt.position, "Z": lt.z_axis,
              "Cos Cutoff": lt.cos_cutoff, "Exponent": lt.exponent, "kc": lt.kc, "kl": lt.kl, "kq": lt.kq,
              "n": mat.shininess, "Toon Step": mat.toon_step, "Ka": mat.ambient, "Kd": mat.diffuse,
              "Ks": mat.specular}
    if "Attenuation" in names:
        values["Attenuation"] = constant_attenuation(lt)
    for key, field in (("Ambient", "ambient"), ("Diffuse", "diffuse"), ("Specular", "specular")):
        mv = getattr(mat, field)
        # the material's constant is folded into the light's colour here, as the inline equation folds it
        values[key] = getattr(lt, field) if is_socket(mv) else g.mul(getattr(lt, field), mv)
    for i, e in enumerate(mat.toon_edges):
        values[f"Toon Edge {i + 1}"] = e
    for name in names:
        g.feed(node.inputs[name], values[name])
    return (node.outputs["Primary"] if "Primary" in names else primary,
            node.outputs["Secondary"] if "Secondary" in names else secondary)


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
