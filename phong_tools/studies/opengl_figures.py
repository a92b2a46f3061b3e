"""Figures and numbers of docs/course-vs-opengl.md: each difference between the course's
model and OpenGL's, on the cases tests/oracles/test_opengl_mesa.py checks (phong_tools.oracles.opengl_cases).

For each difference it renders the test case's program three ways: the core with the
course's reading of that one feature, the core in the OpenGL model, and Mesa's real
fixed-function OpenGL (llvmpipe through OSMesa, phong_tools.oracles.gl_mesa); a fourth panel shows
|course - Mesa|, amplified. It writes docs/img/course-vs-opengl/<name>.png and prints the
markdown table of the document (issue 8's criterion for both core renders against Mesa).

    .venv/bin/python scripts/make_course_vs_opengl_figures.py [--out docs/img/course-vs-opengl]

Needs OSMesa (apt-get install libosmesa6) and matplotlib; takes a few seconds.

Defines ``Figure``, ``FIGURES``, ``figure`` (one figure), ``case_table`` and ``main``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from phong_core import opengl as glm
from phong_core import render
from phong_core.colour import display_8bit
from phong_core.files import atomic_path
from phong_tools.oracles import gl_mesa
from phong_tools.oracles.opengl_cases import (CASES, core_triangle_ids, course_defaults, fog, judge, no_scene_colour, shading,
                                      spot_on_ambient_off)

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Figure:
    name: str
    title: str
    case: str  # a key of phong_tools.oracles.opengl_cases.CASES
    course: Callable  # (scene, program) -> the scene with the course's reading of the feature
    course_label: str
    gl_label: str
    test: str


FIGURES = [
    Figure("specular", "Specular term: R.V (course) or N.H (OpenGL)", "point", shading(specular="phong"),
           "course: max(R.V,0)^n", "OpenGL: max(N.H,0)^n", "test_core_matches_mesa[point]"),
    Figure("viewer", "Viewer: true eye direction (course) or (0,0,1) in eye space (OpenGL default)",
           "local_viewer_off", shading(viewer="local"), "course: local viewer", "OpenGL: infinite viewer",
           "test_core_matches_mesa[local_viewer_off], [local_viewer_on]"),
    Figure("clamp", "Clamping: none in the course, per vertex before interpolation in OpenGL", "vertex_clamp",
           shading(clamp_vertex_colors=False), "course: no clamp (display clips per pixel)",
           "OpenGL: clamp per vertex", "test_core_matches_mesa[vertex_clamp]"),
    Figure("interpolation", "Interpolation: along scanlines (course) or perspective-correct (OpenGL)",
           "near_plane_clipping", shading(interpolation="screen"), "course: screen-linear",
           "OpenGL: perspective-correct", "test_core_matches_mesa[near_plane_clipping]"),
    Figure("flat", "Flat shading: one colour per face (centroid) or the provoking vertex's (GL_FLAT)", "flat",
           shading(flat="centroid"), "course: face centre, face normal", "OpenGL: last vertex",
           "test_core_matches_mesa[flat], [flat_spot_fog], [two_side_flat]"),
    Figure("spot_ambient", "Spot and attenuation factors also scale the light's ambient term (OpenGL)",
           "spot_ambient", spot_on_ambient_off, "ambient outside the cone too", "OpenGL: att*spot*(ambient+...)",
           "test_core_matches_mesa[spot_ambient], [spot], [spot_no_exponent]"),
    Figure("scene_colour", "Scene colour: OpenGL adds emission + global ambient x Ka", "scene_colour",
           no_scene_colour, "course: sum over lights only", "OpenGL: Ke + Acs*Ka + sum",
           "test_core_matches_mesa[scene_colour]"),
    Figure("fog", "Fog distance: Euclidean (the slides' 'distance') or |z_eye| (Mesa)", "fog_exp",
           fog(distance="euclidean"), "Euclidean distance", "OpenGL (Mesa): |z_eye|",
           "test_core_matches_mesa[fog_linear], [fog_exp], [fog_exp2]"),
    Figure("defaults", "Defaults: the slides' material and light defaults or the specification's", "defaults",
           course_defaults, "slides' defaults", "glspec21 defaults", "test_core_matches_mesa[defaults], "
           "[defaults_light1_and_shininess0], [defaults_fog_mode]"),
    Figure("two_sided", "Back faces: flipped normal (course model, Blender) or front normal (GL default TWO_SIDE off)",
           "two_side_off", shading(two_sided=True), "core default: N flipped", "OpenGL: TWO_SIDE off",
           "test_core_matches_mesa[two_side_off], [two_side_on], [two_side_flat]"),
    Figure("separate_specular", "GL_SEPARATE_SPECULAR_COLOR: specular clamped and added after interpolation",
           "separate_specular", shading(separate_specular=False), "single colour", "separate specular",
           "test_core_matches_mesa[separate_specular], [separate_specular_fog]"),
    Figure("many_lights", "Twelve lights: one sum in the model, two additive passes of 8 in Mesa",
           "twelve_lights_unclamped", lambda s, p: _first_lights(s, 8), "only GL_MAX_LIGHTS = 8", "all 12 lights",
           "test_core_matches_mesa[twelve_lights_unclamped], [twelve_lights_clamped_model], [eight_lights]"),
    Figure("zero_shininess", "Shininess 0 under a spot: (cos)^0 = 1 (course, glspec21) or (N.L)^(N.L) (Mesa)",
           "shininess0_spot", shading(zero_shininess="spec"), "course, glspec21: 0^0 = 1", "Mesa: (N.L)^(N.L)",
           "test_core_matches_mesa[shininess0_spot], [shininess0_point_attenuated], "
           "[shininess0_two_side_separate_local]"),
]


def _first_lights(scene, n):
    from dataclasses import replace  # noqa: PLC0415

    return replace(scene, lights=scene.lights[:n])


def _scene_for(case):
    scene = glm.to_scene(case.prog)
    if not case.clamp and not case.check_bound:
        scene = scene.with_shading(clamp_vertex_colors=False)
    return scene


def figure(fig: Figure, out: Path) -> dict:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    case = CASES[fig.case]
    scene = _scene_for(case)
    mesa = gl_mesa.render_program(case.prog, clamp=case.clamp)
    gl_core = render(scene, precision="float64").rgba
    course = render(fig.course(scene, case.prog), precision="float64").rgba
    same = None
    if scene.shading.mode == "flat":  # compare on pixels where both rasterizers drew the same triangle
        same = gl_mesa.render_triangle_ids(case.prog) == core_triangle_ids(scene)
    v_gl, v_course = judge(gl_core, mesa, same), judge(course, mesa, same)
    both = (course[..., 3] > 0.5) & (mesa[..., 3] > 0.5)  # as the criterion: pixels both cover
    diff = np.where(both, np.abs(course[..., :3] - mesa[..., :3]).max(axis=-1), 0.0)
    gain = 1.0 / max(float(diff.max()), 1e-6)
    panels = [(display_8bit(course[..., :3]), fig.course_label + " (core)"),
              (display_8bit(gl_core[..., :3]), fig.gl_label + " (core)"),
              (display_8bit(mesa[..., :3]), "Mesa llvmpipe, real OpenGL"),
              (np.clip(diff * gain, 0, 1), f"|left - Mesa|, max {diff.max() * 255:.1f}/255 = white")]
    h, w = mesa.shape[:2]
    f, axes = plt.subplots(1, 4, figsize=(4 * w / 100, h / 100 + 0.45), dpi=100)
    for ax, (img, label) in zip(axes, panels):
        ax.imshow(img, cmap="magma" if img.ndim == 2 else None, vmin=0, vmax=1 if img.ndim == 2 else None,
                  interpolation="nearest")
        ax.set_title(label, fontsize=6.5)
        ax.set_axis_off()
    f.subplots_adjust(left=0.005, right=0.995, bottom=0.005, top=1 - 0.3 / (h / 100 + 0.45), wspace=0.03)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / f"{fig.name}.png") as tmp:
        f.savefig(tmp, dpi=100)
    plt.close(f)
    return dict(gl=v_gl, course=v_course)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "course-vs-opengl")
    args = ap.parse_args(argv)
    print(f"Mesa: {gl_mesa.renderer_string()}", file=sys.stderr)
    rows = ["| difference | OpenGL model vs Mesa | course reading vs Mesa | test |", "|---|---|---|---|"]
    for fig in FIGURES:
        r = figure(fig, args.out)
        g, c = r["gl"].stats, r["course"].stats
        rows.append(f"| [{fig.name}](#{fig.name.replace('_', '-')}) | {100 * g['within_1']:.2f}% within 1/255, "
                    f"max {g['max_diff_255']:.3f}/255 | {100 * c['within_1']:.2f}% within 1/255, "
                    f"max {c['max_diff_255']:.1f}/255 | `{fig.test}` |")
        print(f"{fig.name}: OpenGL model {r['gl'].text}; course {r['course'].text}", file=sys.stderr)
    print("\n".join(rows))
    print()
    print(case_table())
    return 0


def case_table() -> str:
    """Every case (phong_tools.oracles.opengl_cases.CASES): the core (OpenGL model) against Mesa."""
    rows = ["| case | pixels compared | within 1/255 | beyond 3/255 | max diff | coverage mismatch | "
            "triangle mismatch (of which beyond 3/255) |", "|---|---|---|---|---|---|---|"]
    for name, case in CASES.items():
        scene = _scene_for(case)
        mesa = gl_mesa.render_program(case.prog, clamp=case.clamp)
        core = render(scene, precision="float64").rgba
        same = None
        if scene.shading.mode == "flat":
            same = gl_mesa.render_triangle_ids(case.prog) == core_triangle_ids(scene)
        st = judge(core, mesa, same).stats
        tri = "-" if same is None else f"{st['triangle_mismatch']} ({st['beyond_3_all']})"
        rows.append(f"| `{name}` | {st['compared']} | {100 * st['within_1']:.3f}% | {st['beyond_3']} | "
                    f"{st['max_diff_255']:.3f}/255 | {st['coverage_mismatch']} | {tri} |")
    return "\n".join(rows)

