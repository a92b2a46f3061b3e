"""Course figures of the light sources (slide 4.2): point, directional and spot lights, the spot's
cutoff and exponent, coloured lights and more than OpenGL's 8.

    11_light_point  12_light_directional  13_light_spot  14_spot_cutoff_sweep
    15_spot_exponent_sweep  16_coloured_lights  17_many_lights

The spot sweeps are "top" scenes (layout.py) of ``TOP_RES`` pixels.
"""

from __future__ import annotations

import math

from .builder import Stage
from .layout import white_light
from .registry import scene


def light_stage(st: Stage):
    """Ground, sphere and cube seen in perspective (the light-type scenes)."""
    st.perspective((0.0, -9.0, 5.0), (0.0, 0.5, 0.4), lens=40.0)
    st.world((0.03, 0.03, 0.04))
    st.phong(ambient=0.1)
    ground = st.material("Ground", ka=0.6, kd=0.6, ks=0.0)
    st.grid("Ground", ground, 12.0, 12.0, 48, 48)
    st.sphere("Sphere", st.material("Red", ka=(0.8, 0.3, 0.2), kd=(0.8, 0.3, 0.2), ks=0.5, n=30), (-0.8, 0.5, 1.0),
              48, 24, 1.0)
    st.obj("Cube", st.cube_mesh(1.2), st.material("Blue", ka=(0.2, 0.4, 0.8), kd=(0.2, 0.4, 0.8), ks=0.3, n=10),
           (1.8, -0.2, 0.6), (0.0, 0.0, math.radians(30)))


@scene("11_light_point", "Point light", "4.2 1) Ponctuelle: GL_POSITION (x, y, z, 1)",
       "Light from one point: the ground is brightest below it and darkens with the angle of incidence.")
def _light_point(st: Stage):
    light_stage(st)
    st.light("point", "Point", (-1.5, -2.0, 1.6), phong=white_light())


LIGHT_DIRECTIONAL = (-1.0, 1.0, -1.0)  # travels along -(1, -1, 1): from (x, y, z, 0) = (1, -1, 1, 0)


@scene("12_light_directional", "Directional light", "4.2 2) Source directionnelle: GL_POSITION (x, y, z, 0)",
       "Light from a direction, (1, -1, 1, 0): every point of the flat ground gets the same N.L, so it "
       "is one colour.")
def _light_directional(st: Stage):
    light_stage(st)
    st.light("directional", "Sun", (0.0, 0.0, 6.0), direction=LIGHT_DIRECTIONAL, phong=white_light())


@scene("13_light_spot", "Spot light", "4.2 3) Spot: GL_SPOT_CUTOFF 45, GL_SPOT_EXPONENT 1",
       "A spot with the slides' cutoff 45 degrees and exponent 1, aimed past the sphere: outside the cone "
       "only the ambient term remains.")
def _light_spot(st: Stage):
    light_stage(st)
    st.light("spot", "Spot", (-1.5, -3.0, 2.5), target=(0.0, 0.5, 0.0), spot_deg=45.0,
             phong=white_light(spot_exponent=1.0))


SPOT_HEIGHT = 2.0
SPOT_CUTOFFS = (10.0, 20.0, 30.0, 45.0)
# Spot feet off the ground grid's vertices (0.25 apart): no vertex lies exactly on a cone's edge,
# where a Gouraud vertex colour would depend on the last bit of cos >= cos(cutoff).
SPOT_Y = 0.07
SPOT_CUTOFF_X = (-7.47, -2.47, 2.53, 7.53)
SPOT_EXPONENTS = (0.0, 2.0, 8.0, 32.0, 128.0)
SPOT_EXPONENT_X = (-7.97, -3.97, 0.03, 4.03, 8.03)
SPOT_EXPONENT_CUTOFF = 40.0
TOP_SCALE = 20.0  # 320 px wide: 16 px per unit
TOP_RES = (320, 80)


def spot_stage(st: Stage):
    st.ortho_top(TOP_SCALE)
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=0.05)
    st.grid("Ground", st.material("White", ka=1.0, kd=1.0, ks=0.0), 20.0, 5.0, 80, 20)


@scene("14_spot_cutoff_sweep", "Spot cutoff sweep", "4.2 3) Spot: angle (GL_SPOT_CUTOFF)",
       "Four spots 2 units above the ground, pointing straight down, with cutoffs 10, 20, 30 and 45 "
       "degrees (top view): lit disks of radius 2 tan(cutoff).", resolution=TOP_RES)
def _spot_cutoff(st: Stage):
    spot_stage(st)
    for c, x in zip(SPOT_CUTOFFS, SPOT_CUTOFF_X):
        st.light("spot", f"Spot{c:g}", (x, SPOT_Y, SPOT_HEIGHT), direction=(0.0, 0.0, -1.0), spot_deg=c,
                 phong=white_light(spot_exponent=0.0))


@scene("15_spot_exponent_sweep", "Spot exponent sweep", "4.2 3) Spot: puissance (GL_SPOT_EXPONENT)",
       "Five spots with cutoff 40 degrees and exponents 0, 2, 8, 32, 128: the light concentrates toward "
       "the axis, I = Kd (cos)^(e+1) on the ground below.", resolution=TOP_RES)
def _spot_exponent(st: Stage):
    spot_stage(st)
    for e, x in zip(SPOT_EXPONENTS, SPOT_EXPONENT_X):
        st.light("spot", f"Exp{e:g}", (x, SPOT_Y, SPOT_HEIGHT), direction=(0.0, 0.0, -1.0), spot_deg=SPOT_EXPONENT_CUTOFF,
                 phong=white_light(spot_exponent=e))


COLOURED_SPOTS = (("Red", (1.0, 0.0, 0.0), 90.0), ("Green", (0.0, 1.0, 0.0), 210.0), ("Blue", (0.0, 0.0, 1.0), 330.0))
COLOURED_HEIGHT = 5.0
COLOURED_OFFSET = 1.3
COLOURED_CUTOFF = 25.0


@scene("16_coloured_lights", "Coloured lights", "3.2 Calcul de la couleur: R, V, B séparément",
       "Red, green and blue spots on a white ground and sphere: the colours add per channel (yellow, "
       "cyan, magenta where two overlap, white where all three do).")
def _coloured(st: Stage):
    st.perspective((0.0, -7.0, 6.0), (0.0, 0.0, 0.3), lens=40.0)
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=0.05)
    white = st.material("White", ka=0.9, kd=0.9, ks=0.0)
    st.grid("Ground", white, 14.0, 10.0, 56, 40)
    st.sphere("Sphere", st.material("Shiny", ka=0.9, kd=0.9, ks=0.6, n=40), (2.6, 1.2, 0.6), 48, 24, 0.6)
    for name, rgb, deg in COLOURED_SPOTS:
        a = math.radians(deg)
        x, y = COLOURED_OFFSET * math.cos(a), COLOURED_OFFSET * math.sin(a)
        st.light("spot", name, (x, y, COLOURED_HEIGHT), direction=(0.0, 0.0, -1.0), spot_deg=COLOURED_CUTOFF,
                 phong={"diffuse": rgb, "specular": rgb})


MANY_LIGHTS = 12


def _hue(h):
    """HSV (h, 1, 1) -> RGB."""
    k = [(n + h * 6.0) % 6.0 for n in (5.0, 3.0, 1.0)]
    return tuple(1.0 - max(0.0, min(kk, 4.0 - kk, 1.0)) for kk in k)


@scene("17_many_lights", "More than 8 lights", "4.2 Note: GL_MAX_LIGHTS (au minimum 8)",
       f"{MANY_LIGHTS} coloured point lights in a ring: OpenGL guarantees only 8 (GL_MAX_LIGHTS); the "
       "course's sum over lights has no limit.")
def _many_lights(st: Stage):
    st.perspective((0.0, -8.0, 6.0), (0.0, 0.0, 0.5), lens=35.0)
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=0.05)
    st.grid("Ground", st.material("Ground", ka=0.8, kd=0.8, ks=0.0), 14.0, 14.0, 56, 56)
    st.sphere("Sphere", st.material("Sphere", ka=0.8, kd=0.8, ks=0.5, n=50), (0.0, 0.0, 1.2), 64, 32, 1.2)
    for k in range(MANY_LIGHTS):
        a = 2.0 * math.pi * k / MANY_LIGHTS
        rgb = tuple(0.22 * c for c in _hue(k / MANY_LIGHTS))
        st.light("point", f"Light{k:02d}", (4.0 * math.cos(a), 4.0 * math.sin(a), 1.5),
                 phong={"diffuse": rgb, "specular": rgb})
