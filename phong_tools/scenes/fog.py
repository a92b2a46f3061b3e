"""Course figures of fog (slide 4.3): one row of cubes receding in depth under linear, exponential
and squared exponential fog; and fog culling (fog limits the view distance, so fewer objects to
draw): many objects, half of them wholly in the fog.

    18_fog_linear  19_fog_exp  20_fog_exp2  34_fog_many_objects
"""

from __future__ import annotations

from .builder import Stage
from .layout import white_light
from .registry import scene


FOG_EYE = (0.0, -2.0, 1.0)
FOG_DEPTHS = (3.5, 6.5, 10.5, 15.5, 21.5, 29.5)  # eye-space depth |z| of each cube's front face
FOG_SLOPES = (-0.42, -0.2, -0.03, 0.12, 0.25, 0.37)  # x / depth of each cube's centre: none hides another
FOG_CUBE_Y = tuple(FOG_EYE[1] + d + 0.5 for d in FOG_DEPTHS)
FOG_CUBE_X = tuple(s * d for s, d in zip(FOG_SLOPES, FOG_DEPTHS))
FOG_COLOUR = (0.55, 0.6, 0.7)
FOG_BACKGROUND = (0.02, 0.02, 0.05)
FOG_LIGHT = (-0.5, 1.0, -0.8)  # travels away from the camera and down
FOG_KD = (0.85, 0.45, 0.2)
FOG_AMBIENT = 0.15
FOG_SETTINGS = {"linear": {"start": 3.0, "end": 30.0}, "exp": {"density": 0.08}, "exp2": {"density": 0.06}}


def fog_stage(st: Stage, mode):
    eye = FOG_EYE
    st.perspective(eye, (eye[0], eye[1] + 10.0, eye[2]), lens=30.0)
    st.world(FOG_BACKGROUND)
    st.phong(ambient=FOG_AMBIENT, fog={"mode": mode, "color": FOG_COLOUR, "distance": "depth", **FOG_SETTINGS[mode]})
    st.grid("Ground", st.material("Ground", ka=0.35, kd=0.35, ks=0.0), 30.0, 40.0, 30, 40,
            (0.0, 19.0, 0.0))
    mat = st.material("Orange", ka=FOG_KD, kd=FOG_KD, ks=0.0)
    for k, (x, y) in enumerate(zip(FOG_CUBE_X, FOG_CUBE_Y)):
        st.obj(f"Cube{k}", st.cube_mesh(1.0), mat, (x, y, 0.5))
    st.light("directional", "Sun", (0.0, 0.0, 6.0), direction=FOG_LIGHT, phong=white_light())


@scene("18_fog_linear", "Linear fog", "4.3.2 Brouillard: atténuation linéaire (GL_LINEAR)",
       "f = (end - z) / (end - start), start 3, end 30: cubes receding in depth fade linearly into a "
       "blue-grey fog; the background stays dark (only surfaces get fog).")
def _fog_linear(st: Stage):
    fog_stage(st, "linear")


@scene("19_fog_exp", "Exponential fog", "4.3.1 Brouillard: atténuation exponentielle (GL_EXP)",
       "f = exp(-d z), density 0.08, on the same row of cubes.")
def _fog_exp(st: Stage):
    fog_stage(st, "exp")


@scene("20_fog_exp2", "Squared exponential fog", "4.3.1 Brouillard: GL_EXP2",
       "f = exp(-(d z)^2), density 0.06: clear near the camera, then a faster fade.")
def _fog_exp2(st: Stage):
    fog_stage(st, "exp2")


# 34_fog_many_objects: 16 small spheres near the eye and 16 large domes beyond
# the exp2 fog's cull distance (about 20 here: f * W falls below half a code value, plan.py),
# which cover most of the image behind the spheres. Plain numbers, so the benchmark's core twin
# of the scene (phong_tools.bench.fog.fog_many_objects) is built from the same layout.
CULL_EYE = (0.0, -2.0, 1.2)
CULL_TARGET = (0.0, 10.0, 2.0)
CULL_LENS = 30.0
CULL_FOG = {"mode": "exp2", "density": 0.15, "color": FOG_COLOUR, "distance": "depth"}
CULL_SEGMENTS, CULL_RINGS = 32, 16
CULL_NEAR_RADIUS = 0.3
CULL_NEAR = tuple((u * 0.6 * d, CULL_EYE[1] + d, CULL_EYE[2] + v * 0.3375 * d)  # u, v: where in the view
                  for k in range(16)
                  for d, u, v in [(3.5 + 0.4 * k, -0.75 + 0.5 * (k % 4) + 0.12 * (k // 4 % 2) - 0.06,
                                   -0.62 + 0.36 * (k // 4) + 0.08 * (k % 2))])  # depth d from 3.5 to 9.5
CULL_FAR_RADIUS = 3.8  # domes: large spheres filling the view behind the near ones
CULL_FAR = tuple((-14.7 + 4.2 * (k % 8) + 2.1 * (k // 8), 25.0 + 4.0 * (k // 8), -0.5 + 8.0 * (k // 8))
                 for k in range(16))  # two rows of 8, centres 27 and 31 ahead (nearest points from 22.8)
CULL_KD = ((0.85, 0.45, 0.2), (0.2, 0.4, 0.85))  # the near spheres, alternating
CULL_DOME_KD = 0.6


@scene("34_fog_many_objects", "Fog culling: many objects, half of them wholly in the fog",
       "4.3 Brouillard: le brouillard limite la distance de vue, moins d'objets à afficher",
       "16 small spheres near the eye and 16 large domes 23 to 35 units away under exp2 fog (density 0.15): "
       "the domes lie beyond the distance where the fog factor times the brightest colour falls below "
       "half an 8-bit code value, so the core's plan culls them and gives their pixels the fog colour "
       "(docs/fog-culling.md); they cover most of the image.", group="fog_culling")
def _fog_many_objects(st: Stage):
    st.perspective(CULL_EYE, CULL_TARGET, lens=CULL_LENS)
    st.world(FOG_BACKGROUND)
    st.phong(ambient=FOG_AMBIENT, fog=dict(CULL_FOG))
    near = [st.material(f"Near{i}", ka=kd, kd=kd, ks=0.4, n=30) for i, kd in enumerate(CULL_KD)]
    dome = st.material("Dome", ka=CULL_DOME_KD, kd=CULL_DOME_KD, ks=0.2, n=10)
    for k, c in enumerate(CULL_NEAR):
        st.sphere(f"Near{k:02d}", near[k % 2], c, CULL_SEGMENTS, CULL_RINGS, CULL_NEAR_RADIUS)
    for k, c in enumerate(CULL_FAR):
        st.sphere(f"Dome{k:02d}", dome, c, CULL_SEGMENTS, CULL_RINGS, CULL_FAR_RADIUS)
    st.light("directional", "Sun", (0.0, 0.0, 6.0), direction=FOG_LIGHT, phong=white_light())
