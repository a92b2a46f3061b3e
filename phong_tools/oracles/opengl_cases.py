"""The fixed-function programs the OpenGL model is checked on, and issue 8's criterion.

Each case is a fixed-function program (glLight / glMaterial / glLightModel / glFog /
glShadeModel as records, ``phong_core.opengl.GLProgram``) that Mesa draws
(phong_tools.oracles.gl_mesa) and the core renders as ``opengl.to_scene(program)``; with it, the
``ablation``: the core scene with the feature the case exercises changed (rendered so, the core
must fail the criterion). tests/oracles/test_opengl_mesa.py checks every case;
phong_tools.studies.opengl_figures draws the figures and tables of docs/course-vs-opengl.md from them.

The criterion (``judge``), over the pixels both renderers cover: at least 99.5 % within 1/255
per channel, none beyond 3/255. Flat cases compare only where both chose the same triangle
(``core_triangle_ids`` against ``gl_mesa.render_triangle_ids``).

Defines ``W``, ``H``, ``TOL``, ``TOL_MAX``, ``FRACTION``, the program pieces (``VIEW``, ``PROJ``,
``MATS``, ``SHININESS_0``, ``POINT``, ``SPOT``, ``SUN``, ``BRIGHT``, ``TOP_LIGHT``, ``NEAR_VIEW``, ``LOW_VIEW``,
``world_light``, ``program``),
``Case`` and ``CASES``, the ablations (``shading``, ``fog``, ``lights``, ``course_defaults``,
``no_scene_colour``, ``spot_on_ambient_off``), ``core_triangle_ids``, ``Verdict`` and ``judge``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from phong_core import builders, render
from phong_core import opengl as glm
from phong_core.scene import Material, Scene

W, H = 240, 180  # every case's image
TOL, TOL_MAX, FRACTION = 1.0 / 255.0, 3.0 / 255.0, 0.995  # issue 8: 99.5 % within TOL, none beyond TOL_MAX


# ----------------------------------------------------------------------------- scenes
VIEW = glm.look_at((0.6, -5.0, 2.6), (0.0, 0.0, -0.4), (0.0, 0.0, 1.0))
PROJ = glm.perspective(40.0, W / H, 0.5, 50.0)
MATS = (
    glm.GLMaterial(ambient=(0.25, 0.1, 0.1), diffuse=(0.8, 0.3, 0.2), specular=(0.6, 0.6, 0.6), shininess=30.0),
    glm.GLMaterial(ambient=(0.1, 0.12, 0.1), diffuse=(0.4, 0.6, 0.4), specular=(0.3, 0.3, 0.3), shininess=8.0),
    glm.GLMaterial(diffuse=(0.2, 0.3, 0.9), specular=(1.0, 1.0, 1.0), shininess=100.0, emission=(0.05, 0.0, 0.05)),
)


def _spheres_and_ground():
    return (builders.uv_sphere(1.0, 24, 12, (0.0, 0.0, 0.0), material=0),
            builders.grid((8.0, 8.0), (10, 10), (0.0, 0.0, -1.0), material=1),
            builders.uv_sphere(0.5, 16, 8, (1.6, 0.8, -0.5), material=2))


def _bowl():
    """The lower half of a UV sphere, open at the top: from above its inside shows back faces."""
    s = builders.uv_sphere(1.2, 24, 12, (0.0, 0.0, 0.0), material=0)
    keep = s.positions[s.triangles].mean(axis=1)[:, 2] < 0.0
    return replace(s, name="Bowl", triangles=s.triangles[keep], corner_normals=s.corner_normals[keep],
                   material_index=s.material_index[keep])


def _bumpy_quads(open_top: bool = True):
    """A 24 x 12 UV sphere whose vertices are moved radially at random (seeded) by up to 12 %, so
    its quads (two triangles each, ``polygon_index``) are not planar, opened at the top like
    ``_bowl``: seen from a low eye, near its silhouettes a triangle can face the eye while its
    quad's plane does not (two-sided lighting decides per triangle in GL, per polygon in Blender)."""
    s = builders.uv_sphere(1.2, 24, 12, (0.0, 0.0, 0.0), material=0)
    seg, rings = 24, 12
    quads = seg + np.arange((rings - 2) * seg).reshape(rings - 2, 1, seg)  # ring r, segment j: two triangles
    poly = np.concatenate([np.arange(seg), np.broadcast_to(quads, (rings - 2, 2, seg)).ravel(),
                           seg + (rings - 2) * seg + np.arange(seg)])  # the builder's triangle order
    rng = np.random.default_rng(15)
    P = s.positions * (1.0 + rng.uniform(-0.12, 0.12, (s.positions.shape[0], 1)))
    keep = P[s.triangles].mean(axis=1)[:, 2] < 0.0 if open_top else np.ones(s.triangle_count, dtype=bool)
    return replace(s, name="BumpyBowl", positions=P, triangles=s.triangles[keep], corner_normals=s.corner_normals[keep],
                   material_index=s.material_index[keep], polygon_index=poly[keep])


def _one_material():
    return tuple(replace(m, material_index=np.zeros_like(m.material_index)) for m in _spheres_and_ground())


def world_light(**kw) -> glm.GLLight:
    """A light whose GL_POSITION / GL_SPOT_DIRECTION are given after gluLookAt (world coordinates)."""
    return glm.GLLight(modelview=VIEW, **kw)


POINT = world_light(position=(2.0, -2.0, 3.0, 1.0), ambient=(0.1, 0.1, 0.1), diffuse=(1.0, 0.9, 0.8),
                    specular=(1.0, 1.0, 1.0), linear_attenuation=0.05, quadratic_attenuation=0.02)


def program(**kw) -> glm.GLProgram:
    base = dict(view=VIEW, projection=PROJ, width=W, height=H, meshes=_spheres_and_ground(), materials=MATS,
                lights=(POINT,))
    base.update(kw)
    return glm.GLProgram(**base)


@dataclass
class Case:
    prog: glm.GLProgram
    ablation: Callable[[Scene, glm.GLProgram], Scene]  # the core scene with the exercised feature changed
    clamp: bool = True  # False: both renderers unclamped (multi-pass Mesa)
    check_bound: bool = False  # assert no per-vertex clamping can occur (closed-form bound <= 1)


def shading(**kw):
    """Ablation: change the core's Shading."""
    return lambda s, prog: s.with_shading(**kw)


def fog(**kw):
    return lambda s, prog: replace(s, fog=replace(s.fog, **kw))


def lights(**kw):
    """Ablation: change every light of one type ('spot' lights by default)."""
    kind = kw.pop("type", "spot")
    return lambda s, prog: replace(s, lights=tuple(replace(l, **kw) if l.type == kind else l for l in s.lights))


def course_defaults(s: Scene, prog: glm.GLProgram) -> Scene:
    """Ablation: the parameters the program leaves unset take the slides' defaults."""
    return glm.to_scene(prog, defaults="course")


def no_scene_colour(s: Scene, prog: glm.GLProgram) -> Scene:
    """Ablation: the slides' equation, without emission and global ambient."""
    return replace(s, ambient=(0.0, 0.0, 0.0), materials=tuple(replace(m, emission=(0, 0, 0)) for m in s.materials))


def spot_on_ambient_off(s: Scene, prog: glm.GLProgram) -> Scene:
    """The course's reading: the spot cone limits diffuse and specular but not the light's ambient."""
    extra = tuple(replace(l, type="point", diffuse=(0, 0, 0), specular=(0, 0, 0), spot_cutoff=180.0)
                  for l in s.lights if l.type == "spot")
    dimmed = tuple(replace(l, ambient=(0, 0, 0)) if l.type == "spot" else l for l in s.lights)
    return replace(s, lights=dimmed + extra)


def _twelve_lights(scale: float) -> tuple:
    rng = np.random.default_rng(8)
    out = []
    for i in range(12):
        a = 2 * np.pi * i / 12
        col = tuple(float(x) for x in scale * rng.uniform(0.3, 1.0, 3))
        kind = i % 3
        if kind == 0:
            out.append(world_light(position=(3.5 * np.cos(a), 3.5 * np.sin(a), 2.0, 1.0), diffuse=col, specular=col,
                                   ambient=tuple(0.3 * c for c in col), linear_attenuation=0.1))
        elif kind == 1:
            out.append(world_light(position=(np.cos(a), np.sin(a), 1.5, 0.0), diffuse=col, specular=col))
        else:
            p = np.array([3.0 * np.cos(a), 3.0 * np.sin(a), 3.0])
            out.append(world_light(position=(*p, 1.0), spot_direction=tuple(-p), spot_cutoff=35.0, spot_exponent=4.0,
                                   diffuse=col, specular=col, ambient=tuple(0.3 * c for c in col)))
    return tuple(out)


SPOT = world_light(position=(1.5, -1.5, 3.0, 1.0), spot_direction=(-1.2, 1.5, -3.5), spot_cutoff=28.0,
                   spot_exponent=6.0, ambient=(0.3, 0.3, 0.3), diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0),
                   constant_attenuation=0.6, quadratic_attenuation=0.03)
SUN = world_light(position=(-1.0, -2.0, 2.0, 0.0), diffuse=(0.9, 0.9, 1.0), specular=(1.0, 1.0, 1.0),
                  ambient=(0.2, 0.2, 0.2))
BRIGHT = world_light(position=(1.0, -3.0, 3.0, 1.0), diffuse=(2.5, 2.2, 2.0), specular=(1.5, 1.5, 1.5))

NEAR_VIEW = glm.look_at((0.3, -3.0, -0.45), (0.0, 0.0, -0.7), (0.0, 0.0, 1.0))  # low: the ground crosses near
LOW_VIEW = glm.look_at((0.3, -4.0, 1.2), (0.0, 0.0, -0.2), (0.0, 0.0, 1.0))  # the bowl's rim nearly edge-on
TOP_LIGHT = world_light(position=(0.5, -1.0, 4.0, 1.0), specular=(1, 1, 1))
SHININESS_0 = tuple(replace(m, shininess=0.0) for m in MATS)

CASES = {
    # every light type, Gouraud (GL_SMOOTH)
    "point": Case(program(), ablation=shading(specular="phong")),
    "directional": Case(program(lights=(SUN,)), ablation=shading(viewer="local")),
    "spot": Case(program(lights=(SPOT,)), ablation=lights(spot_exponent=0.0)),
    "spot_ambient": Case(program(lights=(SPOT,), light_model=glm.GLLightModel(ambient=(0, 0, 0))),
                         ablation=spot_on_ambient_off),
    "spot_no_exponent": Case(program(lights=(replace(SPOT, spot_exponent=0.0, spot_cutoff=20.0),)),
                             ablation=lights(spot_cutoff=180.0)),
    # GL keeps the spot factor of a directional light (constant over the scene)
    "directional_spot_cutoff": Case(program(lights=(replace(SUN, spot_direction=(0.9, 1.6, -2.0), spot_cutoff=30.0,
                                                            spot_exponent=20.0), POINT)),
                                    ablation=shading(specular="phong")),
    "point_and_sun_eye_space": Case(program(lights=(glm.GLLight(position=(0.0, 1.0, 1.0, 0.0), diffuse=(0.5, 0.4, 0.3)),
                                                    POINT)),
                                    ablation=shading(specular="phong")),
    # scene colour = emission + global ambient x Ka (the slides' equation has neither term)
    "scene_colour": Case(program(light_model=glm.GLLightModel(ambient=(0.35, 0.3, 0.3)),
                                 materials=(replace(MATS[0], emission=(0.1, 0.0, 0.15)),) + MATS[1:]),
                         ablation=no_scene_colour),
    # every fog mode (on |z_eye|)
    "fog_linear": Case(program(fog=glm.GLFog(mode="linear", start=3.0, end=9.0, color=(0.5, 0.6, 0.7)),
                               clear_color=(0.5, 0.6, 0.7)), ablation=fog(distance="euclidean")),
    "fog_exp": Case(program(fog=glm.GLFog(mode="exp", density=0.15, color=(0.7, 0.7, 0.75))),
                    ablation=fog(distance="euclidean")),
    "fog_exp2": Case(program(fog=glm.GLFog(mode="exp2", density=0.14, color=(0.6, 0.5, 0.4))),
                     ablation=fog(distance="euclidean")),
    # glShadeModel(GL_FLAT): the provoking (last) vertex
    "flat": Case(program(shade_model="flat"), ablation=shading(flat="centroid")),
    "flat_spot_fog": Case(program(shade_model="flat", lights=(SPOT, SUN),
                                  fog=glm.GLFog(mode="exp", density=0.1, color=(0.3, 0.3, 0.3))),
                          ablation=shading(flat="centroid")),
    # glLightModel
    "local_viewer_on": Case(program(light_model=glm.GLLightModel(local_viewer=True)), ablation=shading(viewer="infinite")),
    "local_viewer_off": Case(program(light_model=glm.GLLightModel(local_viewer=False)), ablation=shading(viewer="local")),
    "two_side_on": Case(program(meshes=(_bowl(),), light_model=glm.GLLightModel(two_side=True), lights=(TOP_LIGHT,)),
                        ablation=shading(two_sided=False)),
    "two_side_off": Case(program(meshes=(_bowl(),), light_model=glm.GLLightModel(two_side=False), lights=(TOP_LIGHT,)),
                         ablation=shading(two_sided=True)),
    "two_side_flat": Case(program(meshes=(_bowl(),), shade_model="flat", light_model=glm.GLLightModel(two_side=True),
                                  lights=(TOP_LIGHT,)),
                          ablation=shading(two_sided=False)),
    # non-planar quads nearly edge-on: GL decides front or back per triangle, not per source polygon
    "two_side_nonplanar_quads": Case(program(meshes=(_bumpy_quads(),), view=LOW_VIEW, lights=(TOP_LIGHT,),
                                             light_model=glm.GLLightModel(two_side=True)),
                                     ablation=shading(facing="polygon")),
    "two_side_nonplanar_quads_flat": Case(program(meshes=(_bumpy_quads(),), view=LOW_VIEW, lights=(TOP_LIGHT,),
                                                  shade_model="flat", light_model=glm.GLLightModel(two_side=True)),
                                          ablation=shading(facing="polygon")),
    "separate_specular": Case(program(light_model=glm.GLLightModel(color_control="separate"), lights=(BRIGHT, POINT)),
                              ablation=shading(separate_specular=False)),
    "separate_specular_fog": Case(program(light_model=glm.GLLightModel(color_control="separate"), lights=(BRIGHT, POINT),
                                          fog=glm.GLFog(mode="linear", start=2.0, end=10.0, color=(0.2, 0.3, 0.4))),
                                  ablation=shading(separate_specular=False)),
    "vertex_clamp": Case(program(lights=(BRIGHT, POINT)), ablation=shading(clamp_vertex_colors=False)),
    # the specification's defaults: nothing set but glEnable(GL_LIGHT0) (and GL_LIGHT1 with a position)
    "defaults": Case(program(meshes=_one_material(), materials=(glm.GLMaterial(),), lights=(glm.GLLight(),)),
                     ablation=course_defaults),
    "defaults_light1_and_shininess0": Case(
        program(materials=(glm.GLMaterial(specular=(0.5, 0.5, 0.5)), glm.GLMaterial(diffuse=(0.2, 0.9, 0.2)),
                           glm.GLMaterial()),
                lights=(glm.GLLight(position=(0.3, 0.2, 1.0, 0.0)), world_light(position=(0.0, -3.0, 1.0, 1.0)))),
        ablation=course_defaults),
    "defaults_fog_mode": Case(program(fog=glm.GLFog(density=0.2)), ablation=fog(mode="exp2")),
    # GL_SHININESS 0 under a spot or an attenuated point light: Mesa's (N.L)^(N.L), not 0^0 = 1
    "shininess0_spot": Case(program(materials=SHININESS_0, lights=(SPOT,)), ablation=shading(zero_shininess="spec")),
    "shininess0_point_attenuated": Case(program(materials=(SHININESS_0[0], MATS[1], SHININESS_0[2]), lights=(POINT,)),
                                        ablation=shading(zero_shininess="spec")),
    "shininess0_two_side_separate_local": Case(
        program(meshes=(_bowl(),), materials=SHININESS_0,
                light_model=glm.GLLightModel(two_side=True, color_control="separate", local_viewer=True),
                lights=(replace(TOP_LIGHT, linear_attenuation=0.2),)),
        ablation=shading(zero_shininess="spec")),
    "ortho": Case(program(projection=glm.ortho(-3.2, 2.8, -2.25, 2.25, 1.0, 20.0)), ablation=shading(specular="phong")),
    "off_centre_frustum": Case(program(projection=glm.frustum(-0.15, 0.25, -0.12, 0.18, 0.5, 30.0)),
                               ablation=shading(specular="phong")),
    # the near plane cuts the ground: GL interpolates colours at the clipped vertices
    "near_plane_clipping": Case(program(view=NEAR_VIEW, projection=glm.perspective(70.0, W / H, 0.6, 30.0),
                                        lights=(glm.GLLight(position=(0.4, -2.2, -0.75, 1.0), diffuse=(1, 1, 1),
                                                            specular=(1, 1, 1), quadratic_attenuation=0.5,
                                                            modelview=NEAR_VIEW),)),
                                ablation=shading(interpolation="screen")),
    # all eight GL_LIGHTi in one pass
    "eight_lights": Case(program(lights=_twelve_lights(0.35)[:8]), ablation=shading(specular="phong")),
    # more than GL_MAX_LIGHTS: two additive passes in Mesa
    "twelve_lights_unclamped": Case(program(lights=_twelve_lights(0.3)), clamp=False,
                                    ablation=shading(specular="phong")),
    "twelve_lights_clamped_model": Case(program(lights=_twelve_lights(0.045), light_model=glm.GLLightModel(ambient=(0.1,) * 3)),
                                        clamp=False, check_bound=True, ablation=shading(viewer="local")),
}


# ----------------------------------------------------------------------------- comparison
def core_triangle_ids(scene: Scene) -> np.ndarray:
    """The core's visible triangle per pixel (-1 = none): every face its own material whose
    emission is its number, no lights, flat shading, nothing clamped."""
    F = scene.triangle_count
    mats = tuple(Material(name=f"id{i}", ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0),
                          emission=(float(i + 1), 0.0, 0.0)) for i in range(F))
    meshes, base = [], 0
    for m in scene.meshes:
        meshes.append(replace(m, material_index=np.arange(base, base + m.triangle_count)))
        base += m.triangle_count
    s = replace(scene, meshes=tuple(meshes), materials=mats, lights=(), ambient=(0.0, 0.0, 0.0),
                fog=replace(scene.fog, mode="off"))
    s = s.with_shading(mode="flat", clamp_vertex_colors=False, separate_specular=False)
    rgba = render(s, precision="float64").rgba
    return np.where(rgba[..., 3] > 0, np.rint(rgba[..., 0]).astype(np.int64) - 1, -1)


@dataclass
class Verdict:
    ok: bool
    text: str
    stats: dict


def judge(actual: np.ndarray, expected: np.ndarray, same_triangle: np.ndarray | None = None) -> Verdict:
    """Issue 8's criterion for the core image ``actual`` against Mesa's ``expected``."""
    cov_a, cov_e = actual[..., 3] > 0.5, expected[..., 3] > 0.5
    both = cov_a & cov_e
    mism = cov_a ^ cov_e
    mask = both if same_triangle is None else both & same_triangle
    d = np.abs(actual[..., :3].astype(np.float64) - expected[..., :3]).max(axis=-1)
    dm = d[mask]
    within = float((dm <= TOL).mean()) if dm.size else 0.0
    beyond = int((dm > TOL_MAX).sum())
    stats = dict(covered_both=int(both.sum()), compared=int(mask.sum()), within_1=within, beyond_3=beyond,
                 max_diff_255=float(dm.max() * 255) if dm.size else 0.0, coverage_mismatch=int(mism.sum()),
                 triangle_mismatch=0 if same_triangle is None else int((both & ~same_triangle).sum()),
                 beyond_3_all=int((d[both] > TOL_MAX).sum()))
    ok = dm.size > 0 and within >= FRACTION and beyond == 0
    text = (f"{stats['compared']} px compared: {100 * within:.3f}% within 1/255, {beyond} beyond 3/255, "
            f"max {stats['max_diff_255']:.3f}/255; coverage mismatch {stats['coverage_mismatch']}, "
            f"triangle mismatch {stats['triangle_mismatch']} ({stats['beyond_3_all']} beyond 3/255 counting them)")
    return Verdict(ok, text, stats)
