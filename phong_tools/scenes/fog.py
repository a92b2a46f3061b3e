"""Course figures of fog (slide 4.3): one row of cubes receding in depth under linear, exponential
and squared exponential fog.

    18_fog_linear  19_fog_exp  20_fog_exp2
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
