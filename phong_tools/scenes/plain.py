"""Plain Blender scenes: no Phong property at all, so they go through the default mapping
(docs/blender-mapping.md): Principled, Diffuse and Emission shaders, sun, spot and point lights
in watts, a world colour.

    29_plain_principled  30_plain_sun_spot  31_plain_diffuse_emission
"""

from __future__ import annotations

import math

from .builder import Stage
from .registry import scene


@scene("29_plain_principled", "Plain Blender: Principled BSDF and a point light", "default mapping",
       "No Phong properties: Principled materials (plastic, gold, glossy, rough), a 1000 W point light and "
       "a grey world are mapped to Phong parameters (docs/blender-mapping.md).", group="plain")
def _plain_principled(st: Stage):
    st.perspective((0.0, -8.0, 3.0), (0.0, 0.0, 0.6), lens=45.0)
    st.world((0.05, 0.05, 0.05))
    st.grid("Ground", st.principled("Ground", (0.5, 0.5, 0.5), roughness=0.8), 12.0, 8.0, 24, 16)
    for k, (name, base, metal, rough) in enumerate((("Plastic", (0.8, 0.1, 0.1), 0.0, 0.4),
                                                     ("Gold", (1.0, 0.77, 0.34), 1.0, 0.3),
                                                     ("Glossy", (0.1, 0.25, 0.8), 0.0, 0.15),
                                                     ("Rough", (0.8, 0.8, 0.8), 0.0, 0.9))):
        st.sphere(name, st.principled(name, base, metal, rough), (-2.7 + 1.8 * k, 0.0, 0.7), 48, 24, 0.7)
    st.light("point", "Point", (2.0, -3.0, 4.0), energy=1000.0)


@scene("30_plain_sun_spot", "Plain Blender: sun and spot lights", "default mapping",
       "No Phong properties: a 3 W/m^2 sun and a 1500 W spot (40-degree cone, blend 0.2) on Principled objects "
       "under a blue-grey world.", group="plain")
def _plain_sun_spot(st: Stage):
    st.perspective((0.0, -8.0, 4.0), (0.0, 0.0, 0.5), lens=40.0)
    st.world((0.08, 0.09, 0.12))
    st.grid("Ground", st.principled("Ground", (0.6, 0.6, 0.55), roughness=0.7), 12.0, 10.0, 24, 20)
    st.obj("Cube", st.cube_mesh(1.2), st.principled("Clay", (0.7, 0.4, 0.25), roughness=0.6), (-1.8, 0.5, 0.6),
           (0.0, 0.0, math.radians(25)))
    st.obj("Cone", st.cone_mesh(32, 0.7, 0.0, 1.6), st.principled("Teal", (0.1, 0.6, 0.55), roughness=0.35),
           (0.2, 1.0, 0.8))
    st.sphere("Sphere", st.principled("Steel", (0.6, 0.6, 0.65), 1.0, 0.25), (2.0, 0.0, 0.7), 48, 24, 0.7)
    st.light("directional", "Sun", (0.0, 0.0, 6.0), direction=(0.4, 0.6, -1.0), energy=3.0, colour=(1.0, 0.95, 0.85))
    st.light("spot", "Spot", (-3.0, -3.0, 5.0), target=(-1.0, 0.5, 0.0), spot_deg=20.0, spot_blend=0.2, energy=1500.0)


@scene("31_plain_diffuse_emission", "Plain Blender: Diffuse, Emission, no material", "default mapping",
       "No Phong properties: a Diffuse BSDF sphere, an emissive sphere (strength 2), an object without a "
       "material (Blender's grey 0.8 diffuse), a world at strength 0.5.", group="plain")
def _plain_misc(st: Stage):
    st.perspective((0.0, -7.0, 2.5), (0.0, 0.0, 0.4), lens=45.0)
    st.world((0.2, 0.2, 0.25), strength=0.5)
    st.sphere("Diffuse", st.shader_material("Diffuse", "diffuse", (0.2, 0.7, 0.3)), (-2.0, 0.0, 0.8), 48, 24, 0.8)
    st.sphere("Emission", st.shader_material("Glow", "emission", (1.0, 0.6, 0.2), strength=2.0), (0.0, 0.5, 0.8),
              48, 24, 0.8)
    bare = st.bpy.data.objects.new("NoMaterial", st.cube_mesh(1.3))
    st.sc.collection.objects.link(bare)
    bare.location = (2.0, 0.0, 0.65)
    bare.rotation_euler = (0.0, 0.0, math.radians(20))
    st.light("point", "Point", (1.0, -4.0, 4.0), energy=800.0)
