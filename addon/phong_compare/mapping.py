"""The default mapping from Blender's own data to the course's Phong parameters (no bpy here).

Used for materials and lights whose ``phong.use_phong`` is False (or that have no Phong
properties at all). docs/blender-mapping.md states the mapping, its sources and how close it
is to Cycles; tests/blender/test_blender_mapping.py measures it against real Cycles renders.

Lights (Cycles units, radius 0; REFERENCE.md "Light units"):
  point  radiant intensity I = P / (4 pi) W/sr per unit colour. A Lambert surface of albedo
         rho then has radiance L = rho / pi * I * cos(theta) / d^2, so with the course's
         Id * Kd * cos(theta) * att, Kd = rho and att = 1 / (kc + kl d + kq d^2):
         Id = P * colour / (4 pi^2), kc = kl = 0, kq = 1.
  sun    strength E is irradiance (W/m^2) on a surface facing the sun: L = rho / pi * E cos(theta),
         so Id = E * colour / pi (no attenuation: a directional light).
  spot   the point-light intensity inside the cone (same Id, kq = 1); GL cutoff = spot_size / 2;
         Cycles' soft edge (smoothstep over spot_blend) has no GL equivalent: approximated by a
         spot exponent that halves the intensity where Cycles' smoothstep reaches 1/2
         (``spot_exponent_from_blend``), and 0 (a hard edge, exact) when spot_blend is 0.
  Is = Id (the same light reflects specularly), Ia = 0 (Blender lights have no ambient part).

Materials (Principled BSDF; Blender 4.x/5.x input names, 3.x names in brackets):
  Kd = base colour * (1 - metallic)                                 (Lambert albedo)
  Ka = Kd           (a uniform world of radiance Lw gives a convex Lambert surface rho * Lw)
  F0 = mix(0.08 * specular_level * tint [0.08 * specular], base colour, metallic)
                                             (Principled's dielectric F0 at IOR 1.5 is 0.04
                                              for the default level 0.5)
  n  = 2 / alpha^2 - 2 with alpha = roughness^2 for N.H (Walter et al. 2007, eq. 30: the
       Phong exponent equivalent to a Beckmann width alpha); n / 4 for the course's R.V
       (the angle between R and V is twice the angle between N and H near the peak)
  Ks = F0 * (n_blinn + 2) / 8  (peak of a normalized Blinn-Phong microfacet lobe
       (n + 2) / (2 pi) * F0 / (4 cos theta_o) at normal incidence, times pi because Is
       carries the 1/pi of the diffuse mapping)
  Ke = emission colour * emission strength
World: global ambient = background = world colour * strength.
"""

from __future__ import annotations

import math

ROUGHNESS_MIN = 1e-3  # alpha = 1e-6 would give n = 2e12: the exponent is capped instead
SHININESS_MAX = 1.0e4
DEFAULT_SURFACE_ALBEDO = 0.8  # Blender's surface for faces without a material: diffuse grey 0.8


def point_intensity(power_w: float, colour) -> tuple[float, float, float]:
    """Id of a point or spot light of ``power_w`` watts: P * colour / (4 pi^2) (with kq = 1)."""
    k = float(power_w) / (4.0 * math.pi * math.pi)
    return tuple(k * float(c) for c in colour)


def sun_intensity(strength: float, colour) -> tuple[float, float, float]:
    """Id of a sun of irradiance ``strength`` W/m^2: E * colour / pi."""
    k = float(strength) / math.pi
    return tuple(k * float(c) for c in colour)


def spot_cutoff(spot_size_rad: float) -> float:
    """GL_SPOT_CUTOFF in degrees from Blender's full cone angle (radians): half of it, <= 90."""
    return min(90.0, math.degrees(float(spot_size_rad)) / 2.0)


def spot_exponent_from_blend(spot_size_rad: float, spot_blend: float) -> float:
    """A GL spot exponent approximating Cycles' soft spot edge.

    Cycles scales a spot by smoothstep(0, 1, (c - cos_half) / (blend * (1 - cos_half))) with c
    the cosine between the spot axis and the direction to the point (intern/cycles/kernel/
    light/spot.h, ``spot_attenuation``). The GL factor c^e cannot reproduce a smoothstep; this
    picks e so that c^e = 1/2 where the smoothstep is 1/2, i.e. at
    c_half = cos_half + blend * (1 - cos_half) / 2. Exact (0) for blend = 0.
    """
    blend = float(spot_blend)
    if blend <= 0.0:
        return 0.0
    cos_half = math.cos(min(math.pi, float(spot_size_rad)) / 2.0)
    c_half = cos_half + 0.5 * min(blend, 1.0) * (1.0 - cos_half)
    if c_half >= 1.0:
        return 0.0
    return math.log(0.5) / math.log(c_half)


def shininess_from_roughness(roughness: float, specular_model: str = "phong") -> float:
    """Phong exponent n from Principled roughness (alpha = roughness^2; Walter et al. 2007)."""
    r = max(float(roughness), ROUGHNESS_MIN)
    alpha = r * r
    n_blinn = max(0.0, 2.0 / (alpha * alpha) - 2.0)
    n = n_blinn if specular_model == "blinn" else n_blinn / 4.0
    return min(n, SHININESS_MAX)


def blinn_exponent_from_roughness(roughness: float) -> float:
    r = max(float(roughness), ROUGHNESS_MIN)
    alpha = r * r
    return min(max(0.0, 2.0 / (alpha * alpha) - 2.0), 4.0 * SHININESS_MAX)


def principled_f0(base_colour, metallic: float, specular_level: float, specular_tint=(1.0, 1.0, 1.0),
                  ior: float = 1.5, legacy: bool = False) -> tuple[float, float, float]:
    """Normal-incidence reflectance F0 of a Principled BSDF.

    Blender 4.x/5.x: dielectric F0 = ((ior - 1) / (ior + 1))^2 * 2 * level * tint;
    Blender 3.x: 0.08 * specular (its 'Specular' input; tint ignored). Metals: F0 = base colour.
    """
    if legacy:
        diel = [0.08 * float(specular_level)] * 3
    else:
        f = ((float(ior) - 1.0) / (float(ior) + 1.0)) ** 2
        diel = [f * 2.0 * float(specular_level) * float(t) for t in specular_tint]
    m = min(max(float(metallic), 0.0), 1.0)
    return tuple((1.0 - m) * d + m * float(b) for d, b in zip(diel, base_colour))


def principled_to_phong(base_colour, metallic=0.0, specular_level=0.5, specular_tint=(1.0, 1.0, 1.0),
                        roughness=0.5, ior=1.5, emission=(0.0, 0.0, 0.0), emission_strength=0.0,
                        legacy=False, specular_model="phong") -> dict:
    """Ka, Kd, Ks, Ke, n of the Phong material standing for a Principled BSDF (module docstring)."""
    m = min(max(float(metallic), 0.0), 1.0)
    kd = tuple((1.0 - m) * float(c) for c in base_colour)
    f0 = principled_f0(base_colour, m, specular_level, specular_tint, ior, legacy)
    n_blinn = blinn_exponent_from_roughness(roughness)
    ks = tuple(f * (n_blinn + 2.0) / 8.0 for f in f0)
    return {
        "ambient": kd,
        "diffuse": kd,
        "specular": ks,
        "emission": tuple(float(e) * float(emission_strength) for e in emission),
        "shininess": shininess_from_roughness(roughness, specular_model),
    }


def diffuse_to_phong(colour) -> dict:
    """A Diffuse BSDF (Lambert): Kd = Ka = colour, no specular."""
    kd = tuple(float(c) for c in colour)
    return {"ambient": kd, "diffuse": kd, "specular": (0.0, 0.0, 0.0), "emission": (0.0, 0.0, 0.0),
            "shininess": 0.0}


def emission_to_phong(colour, strength) -> dict:
    return {"ambient": (0.0, 0.0, 0.0), "diffuse": (0.0, 0.0, 0.0), "specular": (0.0, 0.0, 0.0),
            "emission": tuple(float(c) * float(strength) for c in colour), "shininess": 0.0}


def default_surface() -> dict:
    """Faces without a material: Blender renders them as a grey diffuse surface."""
    return diffuse_to_phong((DEFAULT_SURFACE_ALBEDO,) * 3)


# ----------------------------------------------------------------------------- area lights
AREA_SHAPES = ("SQUARE", "RECTANGLE", "DISK", "ELLIPSE")
AREA_CELL_ANGLE = 0.25  # largest angle (radians) one grid cell subtends from the nearest scene point
AREA_MAX_SIDE = 8  # at most 8 x 8 point lights per area light
# at most this many grid points for all of a scene's area lights together: each is a light of the
# core and of the node setup (a node group instance per point and tree), and of every render
AREA_POINT_BUDGET = 64


def area_grid_side(extent: float, distance: float, cell_angle: float = AREA_CELL_ANGLE,
                   max_side: int = AREA_MAX_SIDE) -> int:
    """Grid points along one side of an area light ``extent`` long (world units) seen from
    ``distance``: enough that each cell subtends at most ``cell_angle`` (its angular size,
    extent / distance, follows the light's solid angle), from 1 to ``max_side``. A light
    touching the scene (distance 0) gets ``max_side``."""
    extent = abs(float(extent))
    if extent == 0.0:
        return 1
    if not distance > 0.0:
        return max_side
    return max(1, min(max_side, math.ceil(extent / (float(distance) * cell_angle) - 1e-9)))


def area_grid_budget(sides, budget: int | None = None) -> list[tuple[int, int]]:
    """The (nu, nv) grids of a scene's area lights within ``budget`` points in all: ``sides``,
    each light's own (``area_grid_side`` per axis), when they fit; otherwise every side scaled by
    one factor (the largest that fits, each light keeping at least one point, a square grid
    square), so the lights keep their proportions. Both renderers use these grids."""
    budget = AREA_POINT_BUDGET if budget is None else int(budget)
    sides = [(max(1, int(nu)), max(1, int(nv))) for nu, nv in sides]
    if sum(nu * nv for nu, nv in sides) <= budget:
        return sides
    def scaled(f):
        return [(max(1, math.floor(nu * f + 1e-9)), max(1, math.floor(nv * f + 1e-9))) for nu, nv in sides]
    # the points grow with the factor, which changes them only at k / side: the largest that fits
    factors = sorted({k / s for side in sides for s in side for k in range(1, s + 1)}, reverse=True)
    return next((g for g in map(scaled, factors) if sum(nu * nv for nu, nv in g) <= budget), scaled(0.0))


def _concentric(a: float, b: float) -> tuple[float, float]:
    """Shirley and Chiu's concentric map of the square [-1, 1]^2 onto the unit disk: it keeps
    areas in proportion, so the cells of a uniform grid stay of equal area on the disk."""
    if a == 0.0 and b == 0.0:
        return 0.0, 0.0
    if abs(a) > abs(b):
        r, phi = a, (math.pi / 4.0) * (b / a)
    else:
        r, phi = b, math.pi / 2.0 - (math.pi / 4.0) * (a / b)
    return r * math.cos(phi), r * math.sin(phi)


def area_grid(shape: str, size_x: float, size_y: float, nu: int, nv: int) -> list[tuple[float, float]]:
    """Local (x, y) positions of the ``nu`` x ``nv`` point lights standing for an area light of
    ``shape`` (Blender's SQUARE, RECTANGLE: size_x by size_y, centred; DISK, ELLIPSE: diameters
    size_x, size_y): the centres of a uniform grid of equal cells, for disks and ellipses mapped
    onto the disk by the concentric map (equal areas, so every point carries the same share of
    the power). SQUARE and DISK use size_x for both axes (Blender ignores size_y there)."""
    if shape not in AREA_SHAPES:
        raise ValueError(f"area light shape {shape!r} is not one of {', '.join(AREA_SHAPES)}")
    if shape in ("SQUARE", "DISK"):
        size_y = size_x
    points = []
    for j in range(nv):
        for i in range(nu):
            a, b = 2.0 * (i + 0.5) / nu - 1.0, 2.0 * (j + 0.5) / nv - 1.0
            if shape in ("DISK", "ELLIPSE"):
                a, b = _concentric(a, b)
            points.append((0.5 * float(size_x) * a, 0.5 * float(size_y) * b))
    return points


def area_intensity(power_w: float, colour, count: int) -> tuple[float, float, float]:
    """Id of each of ``count`` point lights standing for an area light of ``power_w`` watts.

    Cycles' area light is a one-sided Lambert emitter of radiance P / (pi A) per unit colour
    (area A): its radiant intensity at angle theta from the normal is P cos(theta) / pi, the
    flux P. Split over ``count`` equal cells, each is a spot light with GL cut-off 90 degrees and
    exponent 1 (its factor max(cos theta, 0)) of intensity P / (count pi), which is, with the
    1 / pi of the diffuse mapping (``point_intensity``), Id = P colour / (count pi^2), kq = 1."""
    k = float(power_w) / (max(1, int(count)) * math.pi * math.pi)
    return tuple(k * float(c) for c in colour)
