"""The OpenGL model (phong_core/opengl.py) against real fixed-function OpenGL: Mesa llvmpipe.

Each case is a fixed-function program (glLight / glMaterial / glLightModel / glFog /
glShadeModel as records, ``opengl.GLProgram``). Mesa draws it through OSMesa into a float
buffer (phong_tools.oracles.gl_mesa); the core renders ``opengl.to_scene(program)``. The programs
and the criterion are phong_tools.oracles.opengl_cases (``CASES``, ``judge``). Criterion of issue
8, over the pixels both cover: at least 99.5 % within 1/255 per channel, none beyond 3/255.
Coverage must agree too: few mismatches, all on silhouettes.

Flat shading gives each triangle one colour, so a pixel centre that the two rasterizers give
to different triangles (llvmpipe snaps vertices to 1/256 pixel, the core to 1/65536) differs
by the step between neighbouring faces. Flat cases therefore also draw triangle ids in both
renderers, apply the colour criterion to the pixels where both chose the same triangle, and
bound and report the others.

Every case also names a core setting that the case exercises (``ablation``): rendered with
that setting flipped, the core must fail the criterion, so the case shows that feature.
Failures write actual / expected / difference images under out/test-failures/.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from phong_core import builders, render, save_scene
from phong_core import opengl as glm
from phong_core.imageio import read_image
from phong_core.scene import Scene
from phong_tools.oracles import gl_mesa
from phong_tools.oracles.opengl_cases import CASES, SPOT, TOP_LIGHT, _bowl, core_triangle_ids, judge, program

from tests.support.helpers import save_failure
from tests.core.test_cli import run

MAX_COVERAGE_MISMATCH = 0.001  # of the pixels either renderer covers
MAX_TRIANGLE_MISMATCH = 0.002  # flat shading: pixels whose triangle differs, of those both cover


@pytest.fixture(scope="module", autouse=True)
def _mesa():
    """Fail (never skip) with the install hint when OSMesa is missing."""
    try:
        return gl_mesa.renderer_string()
    except gl_mesa.OSMesaUnavailable as e:
        pytest.fail(str(e), pytrace=False)


def _silhouette_only(cov_a: np.ndarray, cov_e: np.ndarray) -> bool:
    """Every pixel covered by one renderer only has an 8-neighbour that neither covers."""
    mism = cov_a ^ cov_e
    empty = np.pad(~cov_a & ~cov_e, 1, constant_values=True)
    near_empty = np.zeros_like(mism)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near_empty |= empty[1 + dy:1 + dy + mism.shape[0], 1 + dx:1 + dx + mism.shape[1]]
    return bool(np.all(near_empty[mism]))


def closed_form_bound(scene: Scene) -> float:
    """Largest colour any vertex can reach: Ke + Ka*Acs + sum_l (Ka*Ia + Kd*Id + Ks*Is) * max att,
    with att <= 1/kc and spot, N.L, (N.H)^s <= 1. Below 1, per-vertex clamping never acts."""
    worst = 0.0
    for m in scene.materials:
        total = np.asarray(m.emission) + np.asarray(m.ambient) * np.asarray(scene.ambient)
        for l in scene.lights:
            att = 1.0 if l.type == "directional" else 1.0 / l.constant_attenuation
            total = total + att * (np.asarray(m.ambient) * l.ambient + np.asarray(m.diffuse) * l.diffuse
                                   + np.asarray(m.specular) * l.specular)
        worst = max(worst, float(np.max(total)))
    return worst


@pytest.mark.parametrize("name", list(CASES))
def test_core_matches_mesa(name):
    case = CASES[name]
    prog = case.prog
    scene = glm.to_scene(prog)
    if not case.clamp:
        assert len([lt for lt in prog.lights if lt is not None]) > gl_mesa.MAX_LIGHTS or name.startswith("twelve")
        if case.check_bound:
            bound = closed_form_bound(scene)
            assert bound <= 1.0, f"{name}: vertex colours can reach {bound:.3f}, so clamping could act"
        else:
            scene = scene.with_shading(clamp_vertex_colors=False)
    expected = gl_mesa.render_program(prog, clamp=case.clamp)
    actual = render(scene, precision="float64").rgba
    same = None
    if scene.shading.mode == "flat":
        ids_gl = gl_mesa.render_triangle_ids(prog)
        ids_core = core_triangle_ids(scene)
        same = ids_gl == ids_core
        both = (expected[..., 3] > 0.5) & (actual[..., 3] > 0.5)
        n_diff = int((both & ~same).sum())
        assert n_diff <= MAX_TRIANGLE_MISMATCH * both.sum(), \
            f"{name}: {n_diff} of {int(both.sum())} pixels show different triangles in Mesa and the core"
    v = judge(actual, expected, same)
    print(f"{name}: {v.text}")
    if not v.ok:
        d = save_failure(f"opengl_mesa/{name}", actual, expected)
        pytest.fail(f"{name}: core vs Mesa: {v.text}; images in {d}", pytrace=False)
    cov_a, cov_e = actual[..., 3] > 0.5, expected[..., 3] > 0.5
    union = int((cov_a | cov_e).sum())
    assert v.stats["coverage_mismatch"] <= MAX_COVERAGE_MISMATCH * union, f"{name}: coverage differs: {v.text}"
    assert _silhouette_only(cov_a, cov_e), f"{name}: a pixel covered by one renderer only is not on a silhouette"

    # the case exercises its feature: with it changed, the core no longer matches
    ablated = case.ablation(scene, prog)
    va = judge(render(ablated, precision="float64").rgba, expected, same)
    assert not va.ok, f"{name}: the core still matches Mesa after the ablation: {va.text}"


def test_colour_sum_is_clamped_after_fog_as_mesa_does():
    """GL_SEPARATE_SPECULAR_COLOR with fog, closed form on a quad facing the camera.

    Lit with a directional light along the view axis (N.L = N.H = 1): primary = clamp(Kd Id),
    secondary = clamp(Ks Is), both exact at every vertex. glspec21 3.9 clamps their sum before
    fog; Mesa (8-bit buffer here, so no emulation) adds, fogs, and clamps at the write. The
    core must give Mesa's value, which differs from the specification's by 0.4 in red.
    """
    quad = builders.grid((4.0, 4.0), (2, 2), (0.0, 0.0, 0.0), material=0)
    view = glm.look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    kd, ks, f, c_fog = np.array([1.0, 0.5, 0.2]), np.array([0.8, 0.8, 0.8]), 0.5, np.array([0.1, 0.2, 0.3])
    prog = glm.GLProgram(
        view=view, projection=glm.ortho(-1.0, 1.0, -0.75, 0.75, 1.0, 10.0), width=64, height=48, meshes=(quad,),
        materials=(glm.GLMaterial(ambient=(0, 0, 0), diffuse=tuple(kd), specular=tuple(ks), shininess=10.0),),
        lights=(glm.GLLight(),),  # GL_LIGHT0's defaults: white, from (0, 0, 1, 0) in eye space
        light_model=glm.GLLightModel(ambient=(0, 0, 0), color_control="separate"),
        fog=glm.GLFog(mode="linear", start=0.0, end=10.0, color=tuple(c_fog)))  # z_eye = 5: f = 0.5
    mesa_value = np.clip(f * (np.clip(kd, 0, 1) + np.clip(ks, 0, 1)) + (1 - f) * c_fog, 0, 1)
    spec_value = f * np.clip(kd + ks, 0, 1) + (1 - f) * c_fog
    assert np.abs(mesa_value - spec_value).max() > 0.3  # the two readings are far apart here
    byte = gl_mesa.render_program(prog, unorm8=True)
    flt = gl_mesa.render_program(prog)
    core = render(glm.to_scene(prog), precision="float64").rgba
    assert byte[..., 3].all() and flt[..., 3].all() and core[..., 3].all()
    np.testing.assert_allclose(byte[..., :3], np.broadcast_to(mesa_value, byte[..., :3].shape), atol=0.5 / 255 + 1e-6)
    np.testing.assert_allclose(flt[..., :3], np.broadcast_to(mesa_value, flt[..., :3].shape), atol=1e-5)
    np.testing.assert_allclose(core[..., :3], np.broadcast_to(mesa_value, core[..., :3].shape), atol=1e-6)


def test_no_attenuation_shortcut_in_llvmpipe():
    """Mesa's old software T&L (tnl/t_vb_lighttmp.h) skipped a light whose attenuation was
    below 1e-3; llvmpipe's generated vertex program does not. A light at attenuation 5e-4 with
    colour 1000 lights a quad at 0.5 * N.L, as the core with attenuation_cutoff = 0 does."""
    quad = builders.grid((2.0, 2.0), (4, 4), (0.0, 0.0, 0.0), material=0)
    view = glm.look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    prog = glm.GLProgram(
        view=view, projection=glm.ortho(-1.2, 1.2, -0.9, 0.9, 1.0, 10.0), width=64, height=48, meshes=(quad,),
        materials=(glm.GLMaterial(ambient=(0, 0, 0), diffuse=(1, 1, 1)),),
        lights=(glm.GLLight(position=(0.0, 0.0, 1.0, 1.0), diffuse=(1000, 1000, 1000), constant_attenuation=2000.0,
                            modelview=view),),
        light_model=glm.GLLightModel(ambient=(0, 0, 0)))
    scene = glm.to_scene(prog)
    assert scene.shading.attenuation_cutoff == 0.0
    mesa = gl_mesa.render_program(prog)
    # closed form per vertex (distance from (0,0,1) to a grid vertex), interpolated: at least
    # 0.5 / sqrt(1 + 2) at the corners, so the light is clearly there
    assert mesa[..., :3][mesa[..., 3] > 0].min() > 0.25
    core = render(scene, precision="float64").rgba
    v = judge(core, mesa)
    assert v.ok, v.text
    shortcut = render(scene.with_shading(attenuation_cutoff=1e-3), precision="float64").rgba
    assert shortcut[..., :3].max() == 0.0  # the shortcut would leave it black


def test_glortho_local_viewer_looks_from_the_eye_point():
    """Why ``to_scene`` refuses glOrtho + GL_LIGHT_MODEL_LOCAL_VIEWER: Mesa's local viewer is
    normalize(-P_eye) even under glOrtho, so it differs from the infinite viewer, which is
    what the core's orthographic camera ('local' = the view axis) would give."""
    ortho = CASES["ortho"].prog
    local = replace(ortho, light_model=glm.GLLightModel(local_viewer=True))
    with pytest.raises(ValueError, match="LOCAL_VIEWER with glOrtho"):
        glm.to_scene(local)
    a, b = gl_mesa.render_program(ortho), gl_mesa.render_program(local)
    v = judge(a, b)
    assert not v.ok, v.text


def test_fog_is_per_fragment_on_z_eye():
    """llvmpipe computes the fog coordinate |z_eye| per vertex, interpolates it and evaluates
    the fog factor per fragment, so the factor is exp(-d |z_eye|) at each pixel centre, not an
    interpolation of per-vertex factors. A two-triangle floor from z_eye = -1.2 to -20 under
    an emissive white material shows it: closed form per pixel, Mesa and the core agree."""
    n, d = 0.1, 0.3
    floor = builders.grid((16.0, 18.8), (1, 1), (0.0, -1.0, -10.6), axes=((1, 0, 0), (0, 0, -1)))
    prog = glm.GLProgram(view=np.eye(4), projection=glm.frustum(-0.1, 0.1, -0.1, 0.1, n, 100.0), width=64, height=64,
                         meshes=(floor,), materials=(glm.GLMaterial(ambient=(0, 0, 0), emission=(1, 1, 1)),),
                         lights=(), fog=glm.GLFog(mode="exp", density=d, color=(0, 0, 0)))
    mesa = gl_mesa.render_program(prog)
    core = render(glm.to_scene(prog), precision="float64").rgba
    j, i = np.nonzero(mesa[..., 3] > 0)
    assert j.size > 1000 and np.array_equal(mesa[..., 3], core[..., 3])
    y_near = 0.1 - 0.2 * (j + 0.5) / 64  # the pixel centre on the near plane (row 0 at the top)
    z = n / -y_near  # |z_eye| where the ray meets the floor y = -1
    f = np.exp(-d * z)
    np.testing.assert_allclose(mesa[j, i, 0], f, atol=2e-6)
    np.testing.assert_allclose(core[j, i, 0], f, atol=2e-6)
    z0, z1 = 1.2, 20.0  # per-vertex factors, interpolated (linear in z_eye on this floor)
    f_vertex = np.exp(-d * z0) + (np.exp(-d * z1) - np.exp(-d * z0)) * (z - z0) / (z1 - z0)
    assert np.abs(f_vertex - f).max() > 0.1


def test_a_core_scene_through_mesa():
    """``gl_mesa.render_scene``: any core scene in the OpenGL model, drawn by Mesa with every
    parameter explicit (world-space lights under the view matrix, glFrustum from the core
    camera's view plane). Blender's camera conventions (sensor fit, 16:9) and the default
    render settings (precision 'auto', the shading plan) on the benchmark scene."""
    scene = glm.apply_model(builders.benchmark_scene(48, 24, 256, 144), "opengl")
    expected = gl_mesa.render_scene(scene)
    actual = render(scene).rgba
    v = judge(actual, expected)
    print(f"benchmark scene: {v.text}")
    assert v.ok, v.text
    assert v.stats["coverage_mismatch"] <= MAX_COVERAGE_MISMATCH * int((actual[..., 3] > 0).sum())
    # the program path and the scene path agree for a builder program too
    prog = CASES["spot"].prog
    np.testing.assert_allclose(gl_mesa.render_scene(glm.to_scene(prog)), gl_mesa.render_program(prog), atol=2e-5)
    with pytest.raises(ValueError, match="not in the OpenGL model"):
        gl_mesa.render_scene(builders.benchmark_scene(8, 4, 16, 9))


def _course_scene(prog: glm.GLProgram) -> Scene:
    """A GL program's scene with the course's settings, as an extracted scene would have them."""
    return glm.apply_model(glm.to_scene(prog), "course").with_shading(two_sided=True, facing="polygon",
                                                                      zero_shininess="spec", mode="phong")


def test_shininess_above_128_is_clamped_as_gl_can_draw_it():
    """Extraction yields shininess 312 (and spot exponents above 128); GL refuses both
    (GL_INVALID_VALUE). The OpenGL model clamps them to 128 with a warning, and that scene is
    what Mesa draws; the unclamped one cannot be drawn at all."""
    prog = program(lights=(SPOT,))
    scene = _course_scene(prog)
    scene = replace(scene, materials=(replace(scene.materials[0], shininess=312.0),) + scene.materials[1:],
                    lights=(replace(scene.lights[0], spot_exponent=150.0, spot_cutoff=60.0),))
    with pytest.warns(glm.GLLimitWarning):
        gl = glm.apply_model(scene, "opengl")
    assert gl.materials[0].shininess == 128.0 and gl.lights[0].spot_exponent == 128.0
    v = judge(render(gl, precision="float64").rgba, gl_mesa.render_scene(gl))
    print(f"clamped to 128: {v.text}")
    assert v.ok, v.text
    unclamped = replace(gl, materials=scene.materials, lights=scene.lights)
    with pytest.raises(ValueError, match=r"materials\[0\].shininess 312 > 128 \(GL_INVALID_VALUE\).*"
                                         r"lights\[0\].spot_exponent 150 > 128"):
        gl_mesa.program_of(unclamped)


def test_cli_light_model_options_draw_what_mesa_draws(tmp_path):
    """``--model opengl --two-sided --viewer local --separate-specular`` is the scene Mesa draws
    with GL_LIGHT_MODEL_TWO_SIDE, LOCAL_VIEWER and SEPARATE_SPECULAR_COLOR; without them the
    GL defaults, which differ on this open bowl (its inside shows back faces)."""
    scene = _course_scene(program(meshes=(_bowl(),), lights=(replace(TOP_LIGHT, linear_attenuation=0.1),)))
    path = save_scene(scene, tmp_path / "bowl")
    images = {}
    for name, flags, options in (
            ("set", ["--two-sided", "--viewer", "local", "--separate-specular"],
             dict(two_side=True, local_viewer=True, separate_specular=True)),
            ("defaults", [], {})):
        out = tmp_path / f"{name}.exr"
        code, _, stderr = run("render", path, "-o", out, "--model", "opengl", "--precision", "float64", *flags)
        assert code == 0, stderr
        mesa = gl_mesa.render_scene(glm.apply_model(scene, "opengl", **options))
        images[name] = mesa
        v = judge(read_image(out), mesa)
        print(f"--model opengl {' '.join(flags)}: {v.text}")
        assert v.ok, v.text
    assert not judge(images["set"], images["defaults"]).ok  # the options change what Mesa draws


def test_directional_spot_light_with_shininess_0_is_not_reproduced():
    """The documented gap: Mesa's zero-shininess program gives (N.L)^(N.L) under a directional
    light with a spot cut-off as well; the core keeps that light's constant spot factor in its
    colours and gives 1. ``to_scene`` warns, and Mesa's image does differ."""
    sun = glm.GLLight(position=(0.3, 0.2, 1.0, 0.0), spot_direction=(-0.3, -0.2, -1.0), spot_cutoff=30.0,
                      specular=(1, 1, 1))
    prog = program(lights=(sun,), materials=(glm.GLMaterial(diffuse=(0.3, 0.3, 0.3), specular=(0.6, 0.6, 0.6)),) * 3)
    with pytest.warns(glm.GLLimitWarning, match="not reproduced"):
        scene = glm.to_scene(prog)
    v = judge(render(scene, precision="float64").rgba, gl_mesa.render_program(prog))
    assert not v.ok, v.text


_QUAD_VIEW = glm.look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))


@pytest.mark.parametrize("light,mesa_path", [
    (dict(position=(0.7, -0.4, 0.9, 1.0)), False),  # (kc, kl, kq) = (1, 0, 0): no attenuation factor
    (dict(position=(0.7, -0.4, 0.9, 1.0), constant_attenuation=2.0), True),
    (dict(position=(0.7, -0.4, 0.9, 1.0), linear_attenuation=0.3), True),
    (dict(position=(0.7, -0.4, 0.9, 1.0), quadratic_attenuation=0.5), True),
    (dict(position=(0.7, -0.4, 0.9, 1.0), spot_direction=(-0.7, 0.4, -0.9), spot_cutoff=60.0, spot_exponent=2.0), True),
    (dict(position=(0.5, -0.3, 0.8, 0.0)), False),
    (dict(position=(0.5, -0.3, 0.8, 0.0), constant_attenuation=2.0), False),  # no distance: no factor
], ids=["point", "point_kc", "point_kl", "point_kq", "spot", "directional", "directional_kc"])
def test_zero_shininess_per_light_kind(light, mesa_path):
    """GL_SHININESS 0 on a finely divided quad, specular only, under each kind of light: the
    OpenGL model matches Mesa, and the specification's 0^0 = 1 differs exactly where Mesa's
    program takes its LIT path (a spot cut-off, or a positional light not at (1, 0, 0))."""
    quad = builders.grid((2.0, 2.0), (48, 48), (0.0, 0.0, 0.0), material=0)
    prog = glm.GLProgram(view=_QUAD_VIEW, projection=glm.ortho(-1, 1, -1, 1, 1.0, 10.0), width=48, height=48,
                         meshes=(quad,), materials=(glm.GLMaterial(ambient=(0, 0, 0), diffuse=(0, 0, 0),
                                                                   specular=(1, 1, 1), shininess=0.0),),
                         lights=(glm.GLLight(modelview=_QUAD_VIEW, **light),),
                         light_model=glm.GLLightModel(ambient=(0, 0, 0)))
    scene = glm.to_scene(prog)
    mesa = gl_mesa.render_program(prog)
    v = judge(render(scene, precision="float64").rgba, mesa)
    assert v.ok, v.text
    spec = judge(render(scene.with_shading(zero_shininess="spec"), precision="float64").rgba, mesa)
    assert spec.ok != mesa_path, spec.text
