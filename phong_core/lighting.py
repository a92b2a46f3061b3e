"""The illumination equation of the course (slides 3.1-3.2, 4.2) and of OpenGL (glspec21 2.14.1).

    I = Ke + Ia * Ka + sum_l  att_l * spot_l * ( Ia_l * Ka                              (ambient)
                                              + Id_l * Kd * max(N.L, 0)                (diffuse, Lambert)
                                              + Is_l * Ks * max(R.V, 0)^n [N.L > 0] )  (specular)

per R, G, B channel, with R = 2 (N.L) N - L the mirror of L about N (the course's Phong
specular) or, with ``specular='blinn'``, N.H and H = normalize(L + V) (what OpenGL computes).
att = 1 / (kc + kl d + kq d^2) for point and spot lights, 1 for directional ones;
spot = 1 when the cutoff is 180, else (-L.S)^e inside the cone and 0 outside (glspec21 eq. 2.5).

Arrays are channels-first on this hot path: vectors and colours are (3, N), so a dot product
is three contiguous multiply-adds instead of a strided reduction. Every input is finite and
every output is finite: directions of zero length fall back to a documented choice, the
specular base is clamped to [0, 1] before the power (0^0 = 1, no NaN for fractional n), and
the attenuation denominator is floored at ``ATT_FLOOR``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .scene import Light

ATT_FLOOR = 1e-20  # smallest attenuation denominator: a light on the surface stays finite
TINY = 1e-30


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def normalize(v, fallback=None, n2=None):
    """Unit vectors (3, N); where the length is ~0, ``fallback`` (3, N) or (3, 1), else 0.
    ``n2``: dot(v, v) when the caller has it already."""
    n2 = dot(v, v) if n2 is None else n2
    ok = n2 > TINY
    inv = 1.0 / np.sqrt(np.where(ok, n2, 1.0))
    out = v * inv
    if fallback is not None and not ok.all():
        out = np.where(ok, out, fallback)
    elif not ok.all():
        out = np.where(ok, out, 0.0)
    return out


@dataclass(frozen=True)
class PreparedLight:
    """A light in camera-relative world space, colours as (3, 1) columns of the working dtype."""

    kind: str
    p_rel: np.ndarray  # (3, 1) position, camera-relative
    to_light_world: np.ndarray  # (3, 1) unit, directional lights: -direction
    spot_dir_world: np.ndarray  # (3, 1) unit spot axis S
    cos_cutoff: float
    exponent: float
    kc: float
    kl: float
    kq: float
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    name: str = ""
    # which terms to evaluate (plan.py); all True evaluates the full equation
    use_ambient: bool = True
    use_diffuse: bool = True
    use_specular: bool = True
    attenuated: bool = True
    spotted: bool = True


def prepare_light(light: Light, eye: np.ndarray, dtype, plan=None) -> PreparedLight:
    """``plan``: the light's plan.LightPlan (terms to evaluate), or None for every term."""
    col = lambda v: np.asarray(v, dtype=np.float64).reshape(3, 1).astype(dtype)
    d = np.asarray(light.direction, dtype=np.float64)
    n = np.linalg.norm(d)
    d = d / n if n > 0 else np.array([0.0, 0.0, -1.0])  # a zero direction: straight down
    cutoff = float(light.spot_cutoff) if light.type == "spot" else 180.0
    return PreparedLight(
        kind=light.type,
        p_rel=col(np.asarray(light.position, dtype=np.float64) - eye),
        to_light_world=col(-d),
        spot_dir_world=col(d),
        cos_cutoff=-2.0 if cutoff == 180.0 else math.cos(math.radians(cutoff)),
        exponent=float(light.spot_exponent),
        kc=float(light.constant_attenuation),
        kl=float(light.linear_attenuation),
        kq=float(light.quadratic_attenuation),
        ambient=col(light.ambient),
        diffuse=col(light.diffuse),
        specular=col(light.specular),
        name=light.name,
        use_ambient=True if plan is None else plan.ambient,
        use_diffuse=True if plan is None else plan.diffuse,
        use_specular=True if plan is None else plan.specular,
        attenuated=light.type != "directional" and (True if plan is None else plan.attenuation),
        spotted=light.type == "spot" and cutoff != 180.0 and (True if plan is None else plan.spot),
    )


# ----------------------------------------------------------------------------- light kinds
# Each returns (L, factor): L (3, N) or (3, 1) unit vector from the point toward the light,
# factor (N,) attenuation * spot effect, or None for 1.

def _point(lt: PreparedLight, P, N):
    Lv = lt.p_rel - P
    d2 = dot(Lv, Lv)
    L = normalize(Lv, fallback=N, n2=d2)  # light exactly at the point: take the normal
    if not lt.attenuated:
        return L, None
    d = np.sqrt(d2)
    den = lt.kc + lt.kl * d + lt.kq * d2
    return L, 1.0 / np.maximum(den, ATT_FLOOR)


def _spot(lt: PreparedLight, P, N):
    L, att = _point(lt, P, N)
    if not lt.spotted:  # cutoff 180: uniform
        return L, att
    c = -dot(L, lt.spot_dir_world)  # cosine between the spot axis and the direction to the point
    inside = c >= lt.cos_cutoff
    if lt.exponent == 0.0:
        spot = inside.astype(P.dtype)
    else:
        spot = np.where(inside, np.power(np.clip(c, 0.0, 1.0), P.dtype.type(lt.exponent)), 0.0).astype(P.dtype)
    return L, spot if att is None else att * spot


def _directional(lt: PreparedLight, P, N):
    return lt.to_light_world, None


LIGHT_KINDS = {"point": _point, "spot": _spot, "directional": _directional}


def mesa_attenuated(lt: PreparedLight) -> bool:
    """Whether Mesa's fixed-function vertex program gives this light an att * spot factor: a
    spot cut-off other than 180, or a positional light whose (kc, kl, kq) is not (1, 0, 0)
    (compared in float32, as GL stores them). With GL_SHININESS 0 that program evaluates the
    specular factor of such a light as (N.L)^(N.L), of the others as 1 (src/mesa/main/
    ffvertex_prog.c, build_lighting: the zero-shininess program feeds N.L to the LIT opcode
    as both base and exponent; see docs/course-vs-opengl.md)."""
    if lt.kind == "spot" and lt.cos_cutoff != -2.0:
        return True
    return lt.kind != "directional" and tuple(np.float32((lt.kc, lt.kl, lt.kq))) != (1.0, 0.0, 0.0)


# ----------------------------------------------------------------------------- the equation
@dataclass(frozen=True)
class MaterialArrays:
    """Per-point material coefficients: (3, N) or (3, 1) colours, (N,) or scalar shininess."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray
    toon_edges: np.ndarray | None = None  # (E, N) or (E, 1) band edges (toon shading), +inf past K - 1
    toon_step: np.ndarray | float | None = None  # (N,) or scalar 1 / (K - 1)


def toon_levels(x, edges, step):
    """Toon (cel) shading's quantization of x in [0, 1] into K bands (docs/addon.md, "Toon"):

        q(x) = b(x) / (K - 1),   b(x) = sum_i [x > e_i]   (i = 1 .. K - 1)

    the number of band edges below x, a sum of step functions (the Blender node setup builds
    the same sum with Math nodes: comparisons and additions, no Color Ramp table). x is
    clamped to [0, 1] first; ``edges`` (E, N) or (E, 1) hold +inf past a material's K - 1, so
    one loop serves materials with different K. The edges need not be sorted: the count of
    edges below x is the band index of the sorted ones."""
    x = np.clip(x, 0.0, 1.0)
    b = np.zeros(np.shape(x), dtype=x.dtype)
    for e in edges:
        b += x > e
    return b * step


def int_power(x, n: int):
    """x ** n for an integer n >= 0 by repeated squaring (0 ** 0 = 1, as np.power): at most
    2 log2(n) multiplications; within about n/2 ulps of x^n (each squaring doubles the
    relative error), the order pow inherits from the rounding of x itself."""
    result = None
    while n:
        if n & 1:
            result = x if result is None else result * x
        n >>= 1
        if n:
            x = x * x
    return np.ones_like(x) if result is None else result


def illuminate(P, N, V, mat: MaterialArrays, lights, global_ambient, specular_model="phong",
               attenuation_cutoff=0.0, split=False, emission=True, ambient=True, int_exponent=None,
               zero_shininess="spec", toon=False, shadow=None):
    """Evaluate the equation at points P (3, N) with unit normals N and unit view vectors V.

    ``emission`` / ``ambient`` (global) and each light's ``use_*`` flags say which terms to
    evaluate (the shading plan); skipped terms are zero by construction. ``int_exponent``:
    the materials' common integer shininess (the plan's), evaluated by repeated squaring. Returns the colour
    (3, N); with ``split=True`` returns (primary, secondary) where the secondary colour is the
    specular sum (GL_SEPARATE_SPECULAR_COLOR). ``zero_shininess``: 'spec' (0^0 = 1) or 'mesa'
    ((N.L)^(N.L) for lights that are ``mesa_attenuated``, where the shininess is 0).
    ``toon``: max(N.L, 0) and the specular factor max(R.V, 0)^n [N.L > 0] are quantized into
    the material's bands (``toon_levels``; ``mat.toon_edges``, ``mat.toon_step``) before the
    colours, attenuation and spot factor multiply them.
    ``shadow``: None (no shadows: the course's model), or ``shadow(light, need) -> (N,) bool``,
    the light's visibility at the points (shadows.py; ``need``: where the answer matters, or
    None): where False, the light's diffuse and specular terms are zero; its ambient term stays.
    """
    dtype = P.dtype
    npts = P.shape[1]
    primary = np.zeros((3, npts), dtype=dtype)
    if emission:
        primary += mat.emission
    if ambient:
        primary += np.asarray(global_ambient, dtype=dtype).reshape(3, 1) * mat.ambient
    secondary = np.zeros((3, npts), dtype=dtype) if split else primary
    nv = dot(N, V) if specular_model == "phong" and any(lt.use_specular for lt in lights) else None
    n_exp = mat.shininess
    for lt in lights:
        if not (lt.use_ambient or lt.use_diffuse or lt.use_specular):
            continue
        L, factor = LIGHT_KINDS[lt.kind](lt, P, N)
        if factor is not None and attenuation_cutoff > 0.0:
            factor = np.where(factor < attenuation_cutoff, 0.0, factor).astype(dtype, copy=False)
        ndl = dot(N, L)
        seen = None
        if shadow is not None and (lt.use_diffuse or lt.use_specular):
            need = None if toon else ndl > 0  # both terms are 0 where N.L <= 0: no ray there
            if factor is not None:
                need = factor > 0 if need is None else need & (factor > 0)
            seen = shadow(lt, need)
        term = None
        if lt.use_diffuse:
            lambert = toon_levels(ndl, mat.toon_edges, mat.toon_step) if toon else np.maximum(ndl, 0.0)
            if seen is not None:
                lambert = np.where(seen, lambert, 0.0).astype(dtype, copy=False)
            term = lt.diffuse * mat.diffuse * lambert
        if lt.use_ambient:
            term = lt.ambient * mat.ambient + (0.0 if term is None else term)
        if term is not None:
            if factor is not None:
                term = term * factor
            primary += term
        if lt.use_specular:
            lit = ndl > 0
            if specular_model == "phong":
                base = 2.0 * ndl * nv - dot(L, V)  # R.V with R = 2 (N.L) N - L
            else:
                base = dot(N, normalize(L + V, fallback=N))
            base = np.clip(base, 0.0, 1.0)
            powered = np.power(base, n_exp) if int_exponent is None else int_power(base, int_exponent)
            if zero_shininess == "mesa" and mesa_attenuated(lt) and np.any(n_exp == 0):
                x = np.clip(ndl, 0.0, 1.0)
                powered = np.where(n_exp == 0, np.power(x, x), powered)
            s = np.where(lit, powered, 0.0).astype(dtype, copy=False)
            if toon:
                s = toon_levels(s, mat.toon_edges, mat.toon_step).astype(dtype, copy=False)
            if seen is not None:
                s = np.where(seen, s, 0.0).astype(dtype, copy=False)
            if factor is not None:
                s *= factor
            secondary += (lt.specular * mat.specular) * s
    if split:
        return primary, secondary
    return primary
