"""The core's example scene, built without Blender: the README's three spheres (what `make demo`
renders when there are no .blend scenes, and what the README's shading figures show)."""

from __future__ import annotations

from phong_core.builders import camera_look_at, uv_sphere
from phong_core.scene import Light, Material, Render, Scene, Shading


def course_scene(mode: str, width=480, height=200) -> Scene:
    """The README's scene: the three spheres under one point light (also what `make demo`
    renders when there are no .blend scenes)."""
    mat = Material(name="Clay", ambient=(0.08, 0.08, 0.08), diffuse=(0.8, 0.25, 0.1), specular=(0.6, 0.6, 0.6),
                   shininess=40.0)
    spheres = (uv_sphere(1.0, 12, 6, (-2.4, 0, 0), name="low"), uv_sphere(1.0, 24, 12, (0, 0, 0), name="mid"),
               uv_sphere(1.0, 64, 32, (2.4, 0, 0), name="high"))
    cam = camera_look_at((0.0, -10.0, 1.2), (0.0, 0.0, 0.0), lens=50.0)
    light = Light(type="point", name="Key", position=(-3.0, -5.0, 5.0))
    return Scene(camera=cam, render=Render(width, height), meshes=spheres, materials=(mat,), lights=(light,),
                 ambient=(1.0, 1.0, 1.0), background=(0.02, 0.02, 0.03), shading=Shading(mode=mode), name="course")
