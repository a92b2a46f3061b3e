"""The add-on's help text, shown inside Blender (the sidebar's Help panel and tooltips).

No bpy. Each section is a title and paragraphs; ``wrap`` breaks a paragraph into lines for a
panel of a given width (Blender's labels do not wrap). An installed add-on has no docs/
folder, so nothing here points at files.
"""

from __future__ import annotations

import textwrap

SECTIONS = (
    ("What it does", (
        "Renders the scene twice with the textbook Phong model: once with the course's own renderer "
        "(phong_core) and once with Blender (Cycles or EEVEE), set up with the same equation as nodes, "
        "and measures the difference per pixel in CIEDE2000 (1 = a just-noticeable difference).",
    )),
    ("Workflow", (
        "1. Build Phong Nodes: each material is replaced in its slots by a copy '<name> [Phong]' "
        "that computes the Phong equation; the viewport (Material Preview, Rendered) then shows it.",
        "2. Edit the Phong values in the Material tab (Phong panel): the viewport follows at once, "
        "no new Build needed. The generated copy's panel edits its original's values.",
        "3. Compare: renders both images and shows the ΔE heat map. Esc cancels. Core, Blender and "
        "ΔE switch the Image Editor; Flip toggles core and Blender.",
        "4. Restore Originals puts the original materials back.",
    )),
    ("Where the values come from", (
        "Material with its Phong box ticked: Ka, Kd, Ks, Ke and n as set.",
        "Unticked (the default mapping from the Principled BSDF): Kd = Base Color x (1 - Metallic), "
        "Ka = Kd, n from Roughness (2 / roughness^4 - 2 for N.H, a quarter of it for R.V), "
        "Ks from Specular and IOR at that n, Ke = Emission x Strength. Diffuse BSDF: Kd = colour, "
        "Ks = 0. Other shaders: the viewport colour. A textured input uses its unlinked value "
        "(listed as approximated).",
        "Lights unticked: intensity from power and colour (point: P c / 4 pi^2 with 1/d^2 "
        "attenuation; sun: strength c / pi). Area lights are not part of the model and are skipped.",
        "The world colour is the global ambient unless the Lighting Model says otherwise.",
    )),
    ("Reading the statistics", (
        "ΔE2000 is measured over pixels covered in both images and showing the same surface "
        "(Blender 4.2+ tells surfaces apart with an extra id render). Pixels where the two show "
        "different surfaces (edges, contacts) are counted as visibility mismatches, pixels covered "
        "in one image only as coverage mismatches; neither enters the ΔE figures. In Blender 3.4 "
        "surfaces cannot be told apart: the figures then cover every pixel covered in both.",
        "Above 1 JND: the share of compared pixels with ΔE2000 > 1. The heat map runs from black "
        "(no visible difference) to pale yellow at its scale; cyan marks visibility mismatches, "
        "grey the background.",
    )),
    ("Per object", (
        "The Objects list says how each object is rendered: exactly (both sides evaluate its Phong "
        "values), approximated (something replaced, e.g. a texture by its unlinked value) or skipped "
        "(and why: hidden in renders, an area light, invisible to camera rays).",
    )),
    ("Limits", (
        "Gouraud and flat shading in Blender need Blender 4.2+ (Geometry Nodes); per-pixel Phong "
        "works from 3.4. Light and lighting-model settings apply on the next Build or Compare; "
        "material values apply at once. The result images are packed into the .blend file, so they "
        "survive Undo and reopening.",
    )),
)


def wrap(text: str, width_px: float, measure=None, char_px: float = 6.2) -> list[str]:
    """Lines of ``text`` for a panel ``width_px`` wide (Blender's labels are clipped, not
    wrapped). ``measure(text) -> pixels`` (the UI font's, blf) breaks greedily at spaces; without
    it, ``char_px`` is taken as the average character width."""
    if measure is None:
        columns = max(12, int(width_px / max(char_px, 1.0)))
        return textwrap.wrap(text, columns) or [""]
    lines, line = [], ""
    for word in text.split():
        trial = f"{line} {word}" if line else word
        if line and measure(trial) > width_px:
            lines.append(line)
            line = word
        else:
            line = trial
    return lines + [line] if line else lines or [""]


def tooltip(section: str) -> str:
    """One section's text as a single paragraph (for descriptions)."""
    for title, paragraphs in SECTIONS:
        if title == section:
            return " ".join(paragraphs)
    raise KeyError(section)
