"""The two default sets: the course's slides and the OpenGL 2.1 specification.

They disagree on the material (slide 4.3 gives ambient <0,0,0,1>, diffuse <1,1,1,1>, specular
<1,1,1,1>; glspec21 table 6.8 gives ambient (0.2,0.2,0.2,1), diffuse (0.8,0.8,0.8,1), specular
(0,0,0,1)) and on the lights after GL_LIGHT0 (slide 4.2 gives every light diffuse and specular
<1,1,1,1>; the specification gives (1,1,1,1) to GL_LIGHT0 only and (0,0,0,1) to the others).
Where the slides say nothing (shininess, emission, global ambient, attenuation, spot and fog
parameters) the course set takes the specification's value, since the slides present their
model as "the one OpenGL uses". docs/scene-format.md has the same table.

The values themselves live on the records' fields (scene.py, ``FieldSpec.default``); this
module gathers them per set.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

from .fields import REQUIRED, specs
from .scene import DEFAULT_SETS as SET_NAMES
from .scene import Fog, Light, Material, Scene


@dataclass(frozen=True)
class DefaultSet:
    name: str
    source: str
    material: MappingProxyType
    light0: MappingProxyType  # GL_LIGHT0
    light_other: MappingProxyType  # GL_LIGHT1 and after
    scene: MappingProxyType


SOURCES = {
    "course": "slides 4.2 and 4.3 (Gesquiere, Synthese d'images: Illumination)",
    "opengl": "OpenGL 2.1 specification, tables 2.10 and 6.8-6.10",
}


def _values(record, name: str, other_light: bool = False, skip=("name", "type", "position", "direction")) -> dict:
    return {k: fs.default_for(name, other_light) for k, fs in specs(record).items()
            if k not in skip and fs.default is not REQUIRED and fs.kind not in ("array", "matrix")}


def _build(name: str) -> DefaultSet:
    scene = {k: v for k, v in _values(Scene, name).items() if k in ("ambient", "background")}
    scene["fog"] = _values(Fog, name)
    return DefaultSet(
        name=name,
        source=SOURCES[name],
        material=MappingProxyType(_values(Material, name)),
        light0=MappingProxyType(_values(Light, name)),
        light_other=MappingProxyType(_values(Light, name, other_light=True)),
        scene=MappingProxyType(scene),
    )


DEFAULT_SETS: dict[str, DefaultSet] = {n: _build(n) for n in SET_NAMES}


def get(name: str) -> DefaultSet:
    try:
        return DEFAULT_SETS[name]
    except KeyError:
        raise ValueError(f"unknown default set {name!r}; choose one of {sorted(DEFAULT_SETS)}") from None


def light_defaults(name: str, index: int) -> MappingProxyType:
    s = get(name)
    return s.light0 if index == 0 else s.light_other
