"""The scene registry: every scene of the library, and the decorator that registers one.

    SceneSpec   one scene: its file name, README text, build function and per-scene settings
    SCENES      every registered scene, ordered by name (the file stems start with a number)
    scene(...)  decorator: ``@scene("07_shading_spheres", title, course, shows, modes=True)``

A scene's settings (thumbnails of the three shading modes, its README group, its resolution)
are arguments of the decorator that registers it, so they sit beside its definition.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .layout import ROW_RES

# group -> its section title in blend_scenes/README.md
GROUPS = {"course": "Course figures", "hard": "Hard cases", "plain": "Plain Blender scenes (default mapping)",
          "benchmark": "Benchmark", "npr": "Non-photorealistic rendering (the course's introduction)",
          "fog_culling": "Fog culling (the course: fog limits the view distance, fewer objects to draw)"}


@dataclass(frozen=True)
class SceneSpec:
    name: str  # file stem
    title: str
    course: str  # which part of the course (slide section) it reproduces, or the hard case
    shows: str  # one or two sentences for the README
    build: Callable  # function(Stage)
    modes: bool = False  # thumbnails of flat, Gouraud and Phong shading
    group: str = "course"
    resolution: tuple[int, int] = ROW_RES  # render resolution stored in the file, pixels


SCENES: list[SceneSpec] = []


def scene(name, title, course, shows, *, modes=False, group="course", resolution=ROW_RES):
    """Register the decorated function ``build(stage)`` as the scene ``name``."""
    if group not in GROUPS:
        raise ValueError(f"scene {name!r}: unknown group {group!r} (known: {', '.join(GROUPS)})")

    def register(build):
        if any(s.name == name for s in SCENES):
            raise ValueError(f"scene {name!r} is registered twice")
        SCENES.append(SceneSpec(name, title, course, shows, build, modes, group, tuple(resolution)))
        SCENES.sort(key=lambda s: s.name)
        return build
    return register
