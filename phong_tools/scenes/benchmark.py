"""The speed benchmark scene (core issue, section 8): three UV spheres of 512 x 256, 1920 x 1080.

    32_benchmark
"""

from __future__ import annotations

import math

from .builder import Stage, gn_uv_sphere
from .layout import white_light
from .registry import scene


BENCH_CENTRES = ((-1.2, 0.0, 0.0), (1.2, 0.0, 0.0), (0.0, 0.0, 1.5))
BENCH_TRIANGLES = 3 * (2 * 512 + 2 * 512 * 254)  # 783,360


@scene("32_benchmark", "The benchmark scene (core issue, section 8)", "speed benchmark",
       "Three smooth UV spheres of 512 x 256 (783,360 triangles, made at evaluation time by a Geometry "
       "Nodes modifier), one point light, 1920 x 1080.", group="benchmark", resolution=(1920, 1080))
def _benchmark(st: Stage):
    cam = st.perspective((0.0, -7.0, 0.5), (0.0, 0.0, 0.5), lens=50.0)
    cam.rotation_euler = (math.pi / 2, 0.0, 0.0)  # exactly along +Y
    st.world((0.0, 0.0, 0.0))
    st.phong(ambient=1.0)
    mat = st.material("Bench", ka=0.05, kd=(0.8, 0.2, 0.1), ks=0.5, n=20)
    tree = st.geometry_nodes("UVSphere512x256", lambda t: gn_uv_sphere(t, 512, 256, 1.0))
    for k, c in enumerate(BENCH_CENTRES):
        st.gn_obj(f"Sphere{k}", tree, mat, c)
    st.light("point", "Lamp", (3.0, -4.0, 3.0), phong=white_light())
