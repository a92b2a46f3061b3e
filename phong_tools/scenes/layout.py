"""Conventions several scenes share (tests/scenes/test_scenes.py relies on them).

- "row" scenes: orthographic camera at (0, -10, 0) looking along +Y (image right = +X, image
  up = +Z), ortho scale ``ROW_SCALE`` 10, ``ROW_RES`` 320x180, so 32 pixels per unit and
  spheres 2 units apart are exactly 64 pixels apart; objects sit in the plane y = 0
  (``ROW5_X``, ``ROW4_X``: the x of five or four objects; ``sphere_row``).
- "top" scenes: orthographic camera at (0, 0, 10) looking down -Z (image up = +Y).
- Perspective cameras use a 36 mm sensor (fit AUTO) and the lens given.
- ``white_light()``: the Phong parameters of a white light (Isa 0, Isd = Iss = 1).
"""

from __future__ import annotations

import math

ROW_RES = (320, 180)
ROW_SCALE = 10.0  # ortho scale of the row camera: 32 px per unit at 320 px wide
FACE_CAMERA = (math.pi / 2, 0.0, 0.0)  # rotates a +Z-facing flat mesh to face the row camera (-Y)

ROW5_X = (-4.0, -2.0, 0.0, 2.0, 4.0)
ROW4_X = (-3.0, -1.0, 1.0, 3.0)
ROW_LIGHT_DIR = (1.0, 1.0, -1.0)  # travels right, away and down: lit from the upper left, front


def sphere_row(st, materials, xs, radius=0.8):
    """One sphere per material at the x positions ``xs`` (``st``: a builder.Stage); this module
    imports nothing of the package, so the registry and the builder both build on it."""
    return [st.sphere(f"Sphere_{m.name}", m, (x, 0.0, 0.0), 64, 32, radius) for m, x in zip(materials, xs)]


def white_light(**extra):
    return {"ambient": 0.0, "diffuse": 1.0, "specular": 1.0, **extra}
