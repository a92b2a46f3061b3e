"""Non-photorealistic rendering, the course's remark in its introduction ("cell shading"):
toon shading with the Phong terms quantized into bands.

    33_toon_shading
"""

from __future__ import annotations

import math

from .builder import Stage
from .layout import white_light
from .registry import scene


def toon(st: Stage, mat, bands: int, edges) -> None:
    """Give ``mat`` K = ``bands`` toon bands at ``edges`` (the rest of the seven at 1: unused)."""
    st.toon(mat, bands, tuple(edges) + (1.0,) * (7 - len(edges)))


@scene("33_toon_shading", "Toon (cel) shading: the Phong terms in bands",
       "Introduction: rendu non photoréaliste (cell shading)",
       "Suzanne and two spheres with toon shading on: max(N.L, 0) and the specular factor each take K "
       "levels (K = 2, 3 and 4 here, at uneven band edges), so the shading falls into flat bands with "
       "a hard-edged highlight; the node setups evaluate the same bands with Math nodes.", group="npr")
def _toon_shading(st: Stage):
    st.perspective((0.0, -7.5, 1.6), (0.0, 0.0, 0.1), lens=50.0)
    st.world((0.03, 0.03, 0.04))
    st.phong(ambient=0.2, shading={"mode": "phong", "toon": True})
    two = st.material("TwoBands", ka=(0.15, 0.3, 0.6), kd=(0.15, 0.3, 0.6), ks=0.5, n=30)
    three = st.material("ThreeBands", ka=(0.8, 0.55, 0.15), kd=(0.8, 0.55, 0.15), ks=0.6, n=40)
    four = st.material("FourBands", ka=(0.7, 0.2, 0.15), kd=(0.7, 0.2, 0.15), ks=0.7, n=60)
    toon(st, two, 2, (0.4,))
    toon(st, three, 3, (0.2, 0.6))
    toon(st, four, 4, (0.1, 0.4, 0.75))
    st.sphere("SphereK2", two, (-2.3, 0.0, 0.0), 64, 32, 0.9)
    st.monkey("SuzanneK3", three, (0.0, 0.0, 0.1), rotation=(0.0, 0.0, math.radians(-15)), size=1.8)
    st.sphere("SphereK4", four, (2.3, 0.0, 0.0), 64, 32, 0.9)
    st.light("point", "Key", (-3.0, -5.0, 4.0), phong=white_light())
