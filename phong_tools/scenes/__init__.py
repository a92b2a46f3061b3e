"""The scene library blend_scenes/: the course's figures and the hard cases as .blend files.

    registry.py    SceneSpec, SCENES and the ``@scene(...)`` decorator (per-scene settings)
    layout.py      conventions several scenes share (the row and top cameras, white_light)
    builder.py     Stage (an empty Blender file turned into one scene), Geometry Nodes helpers,
                   build_scene / generate (save compressed .blend files); the one place that sets
                   Phong properties on Blender data (``_set_phong``)
    course.py      course figures 01-10: reflection terms, their sum, the GL example, shading modes
    lights.py      course figures 11-17: point, directional, spot lights, coloured and many lights
    fog.py         course figures 18-20: linear, exp and exp2 fog; 34: fog culling, many objects
    hard.py        hard cases 21-28
    plain.py       plain Blender scenes 29-31 (no Phong property: the default mapping)
    benchmark.py   the speed benchmark scene 32
    npr.py         course figure 33: toon (cel) shading, the course's non-photorealistic remark
    publish.py     content_hash, thumbnails, blend_scenes/README.md and thumbs/facts.json
    example.py     the core's example scene (three spheres, no Blender): `make demo` without scenes
    cli.py         the command line of scripts/make_scenes.py (``main(argv)``)

Importing the package registers every scene (``SCENES``) without importing ``bpy``: Blender is
needed only to build a scene (builder.py) or extract a saved one (publish.py).
"""

from .registry import SCENES, SceneSpec, scene

from . import benchmark, course, fog, hard, lights, npr, plain  # noqa: F401 - importing registers their scenes

__all__ = ["SCENES", "SceneSpec", "scene"]
