"""phong_core/opengl.py without Mesa: the model switch, the builder's GL semantics and errors.

Expected values come from the OpenGL 2.1 specification (tables 2.10, 6.8-6.10; section
2.11 for the projection matrices; 2.14.2 for how GL_POSITION and GL_SPOT_DIRECTION are
transformed), written out here, not from the code under test.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from phong_core import builders, render, save_scene
from phong_core import opengl as glm
from phong_core.camera import CameraModel
from phong_core.imageio import read_image
from phong_core.scene import Light, Material, Scene

from tests.core.test_cli import run

VIEW = glm.look_at((1.0, -4.0, 2.0), (0.2, 0.3, -0.1), (0.0, 0.0, 1.0))


def _program(**kw):
    base = dict(view=VIEW, projection=glm.perspective(50.0, 4 / 3, 0.5, 40.0), width=64, height=48,
                meshes=(builders.uv_sphere(1.0, 12, 6),))
    base.update(kw)
    return glm.GLProgram(**base)


# ----------------------------------------------------------------------------- camera
def test_look_at_is_gluLookAt():
    eye, center, up = np.array([1.0, -4.0, 2.0]), np.array([0.2, 0.3, -0.1]), np.array([0.0, 0.0, 1.0])
    m = glm.look_at(eye, center, up)
    R = m[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0
    np.testing.assert_allclose(m @ [*eye, 1.0], [0, 0, 0, 1], atol=1e-12)  # the eye at the origin
    c = m @ [*center, 1.0]
    np.testing.assert_allclose(c[:2], 0, atol=1e-12)  # the centre on the -z axis
    assert c[2] < 0
    u = R @ up
    assert abs(u[0]) < 1e-12 and u[1] > 0  # up in the +y half of the y-z plane


@pytest.mark.parametrize("kind,bounds", [
    ("frustum", (-0.3, 0.3, -0.225, 0.225, 0.5, 40.0)),
    ("frustum", (-0.1, 0.35, -0.3, 0.05, 0.7, 20.0)),  # off-centre
    ("frustum", (-0.3, 0.3, -0.3, 0.3, 0.5, 40.0)),  # square frustum on a 4:3 viewport: stretched pixels
    ("ortho", (-3.0, 2.0, -1.5, 2.0, 1.0, 30.0)),
])
def test_core_camera_projects_like_the_gl_matrices(kind, bounds):
    """Window coordinates from the spec's glFrustum / glOrtho matrix and viewport transform
    (glspec21 2.11.1, 2.12) equal the core camera's raster positions (row 0 at the top)."""
    proj = (glm.frustum if kind == "frustum" else glm.ortho)(*bounds)
    W, H = 80, 60
    cam, rnd = glm.camera_from_gl(VIEW, proj, W, H)
    model = CameraModel.from_scene(cam, rnd)
    rng = np.random.default_rng(1)
    p_eye = np.stack([rng.uniform(-2, 2, 200), rng.uniform(-2, 2, 200), rng.uniform(-15, -1.5, 200)], axis=1)
    p_world = (np.linalg.inv(VIEW) @ np.c_[p_eye, np.ones(200)].T).T[:, :3]
    clip = (proj.matrix() @ np.c_[p_eye, np.ones(200)].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    x_win, y_win = (ndc[:, 0] + 1) * W / 2, (ndc[:, 1] + 1) * H / 2
    c = model.clip_from_view(model.view_from_rel(model.rel_from_world(p_world)))
    rx, ry = model.raster_from_ndc(c[:, 0] / c[:, 3], c[:, 1] / c[:, 3])
    np.testing.assert_allclose(rx, x_win, atol=1e-9)
    np.testing.assert_allclose(ry, H - y_win, atol=1e-9)
    assert cam.clip_start == proj.near and cam.clip_end == proj.far


def test_gluPerspective_is_the_symmetric_frustum():
    p = glm.perspective(60.0, 1.5, 0.1, 10.0)
    top = 0.1 * math.tan(math.radians(30.0))
    assert p.kind == "frustum"
    np.testing.assert_allclose([p.left, p.right, p.bottom, p.top, p.near, p.far],
                               [-1.5 * top, 1.5 * top, -top, top, 0.1, 10.0], rtol=1e-15)


# ----------------------------------------------------------------------------- builder
def test_unset_parameters_take_the_specification_defaults():
    scene = glm.to_scene(_program(lights=(glm.GLLight(), glm.GLLight(position=(0, 0, 1, 1))),
                                  materials=(glm.GLMaterial(),), fog=glm.GLFog()))
    m = scene.materials[0]
    assert (m.ambient, m.diffuse, m.specular, m.emission, m.shininess) == (
        (0.2, 0.2, 0.2), (0.8, 0.8, 0.8), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)  # table 6.8
    l0, l1 = scene.lights
    assert (l0.ambient, l0.diffuse, l0.specular) == ((0, 0, 0), (1, 1, 1), (1, 1, 1))  # table 6.10, LIGHT0
    assert (l1.ambient, l1.diffuse, l1.specular) == ((0, 0, 0), (0, 0, 0), (0, 0, 0))  # LIGHT1..7
    assert l0.type == "directional"  # GL_POSITION (0, 0, 1, 0): toward +z of eye space
    cam_z = scene.camera.world_from_camera[:3, 2]
    np.testing.assert_allclose(l0.direction, -cam_z, atol=1e-12)
    assert (l1.constant_attenuation, l1.linear_attenuation, l1.quadratic_attenuation) == (1.0, 0.0, 0.0)
    assert l1.type == "point" and l1.spot_cutoff == 180.0
    assert scene.ambient == (0.2, 0.2, 0.2)  # GL_LIGHT_MODEL_AMBIENT
    f = scene.fog
    assert (f.mode, f.density, f.start, f.end, f.color, f.distance) == ("exp", 1.0, 0.0, 1.0, (0, 0, 0), "depth")
    s = scene.shading
    assert (s.mode, s.specular, s.viewer, s.flat, s.two_sided, s.clamp_vertex_colors, s.separate_specular) == (
        "gouraud", "blinn", "infinite", "provoking", False, True, False)
    assert scene.defaults == "opengl"


def test_course_defaults_differ_where_the_slides_say_so():
    scene = glm.to_scene(_program(lights=(glm.GLLight(), glm.GLLight(position=(0, 0, 1, 1))),
                                  materials=(glm.GLMaterial(),)), defaults="course")
    m = scene.materials[0]
    assert (m.ambient, m.diffuse, m.specular) == ((0, 0, 0), (1, 1, 1), (1, 1, 1))  # slide 4.3
    assert scene.lights[1].diffuse == (1, 1, 1)  # slide 4.2: every light white


def test_light_positions_follow_the_modelview_at_the_call():
    world_from_eye = np.linalg.inv(VIEW)
    scene = glm.to_scene(_program(lights=(
        glm.GLLight(position=(1.0, 2.0, 3.0, 1.0), modelview=VIEW),  # after gluLookAt: world coordinates
        glm.GLLight(position=(2.0, 4.0, 6.0, 2.0), modelview=VIEW),  # w = 2: the point (1, 2, 3)
        glm.GLLight(position=(0.5, -1.0, -2.0, 1.0)),  # identity: eye coordinates, moves with the camera
        glm.GLLight(position=(0.0, 3.0, 4.0, 0.0), modelview=VIEW),  # directional toward +y+z (world)
        glm.GLLight(position=(0.0, 0.0, 2.0, 1.0), spot_direction=(0.0, 0.0, -2.0), spot_cutoff=30.0,
                    spot_exponent=2.0, modelview=VIEW),
    )))
    a, b, c, d, e = scene.lights
    np.testing.assert_allclose(a.position, (1, 2, 3), atol=1e-12)
    np.testing.assert_allclose(b.position, (1, 2, 3), atol=1e-12)
    np.testing.assert_allclose(c.position, (world_from_eye @ [0.5, -1.0, -2.0, 1.0])[:3], atol=1e-12)
    assert d.type == "directional"
    np.testing.assert_allclose(d.direction, (0, -0.6, -0.8), atol=1e-12)  # the way light travels
    assert e.type == "spot" and e.spot_cutoff == 30.0 and e.spot_exponent == 2.0
    np.testing.assert_allclose(e.direction, (0, 0, -1), atol=1e-12)  # normalized, world space


def test_directional_light_keeps_its_spot_factor_as_a_constant():
    """glspec21 eq. 2.5 applies the spot factor with VP = the light's direction; it is the same
    at every vertex: (cos between -VP and the spot axis)^exponent inside the cone, else 0."""
    axis = np.array([0.3, 0.2, -1.0])
    c = float(np.dot(-np.array([0.0, 0.0, 1.0]), axis / np.linalg.norm(axis)))
    lt = glm.GLLight(position=(0, 0, 1, 0), diffuse=(1, 0.5, 0.25), spot_direction=tuple(axis), spot_cutoff=30.0,
                     spot_exponent=3.0)
    (l,) = glm.to_scene(_program(lights=(lt,))).lights
    assert l.type == "directional"
    np.testing.assert_allclose(l.diffuse, np.array([1, 0.5, 0.25]) * c ** 3, rtol=1e-12)
    (l,) = glm.to_scene(_program(lights=(glm.GLLight(position=(0, 0, 1, 0), spot_direction=tuple(axis),
                                                     spot_cutoff=10.0),))).lights
    assert c < math.cos(math.radians(10.0)) and l.diffuse == (0.0, 0.0, 0.0)  # outside the cone


def test_fog_colour_is_clamped_as_glFog_does():
    assert glm.to_scene(_program(fog=glm.GLFog(mode="linear", color=(2.0, -1.0, 0.5)))).fog.color == (1.0, 0.0, 0.5)


@pytest.mark.parametrize("prog_kw,fragment", [
    (dict(lights=(glm.GLLight(spot_cutoff=120.0),)), "lights[0].spot_cutoff: 120 is outside [0, 90] and is not 180"),
    (dict(lights=(glm.GLLight(spot_exponent=129.0),)), "lights[0].spot_exponent: 129 is outside [0, 128]"),
    (dict(lights=(None, glm.GLLight(linear_attenuation=-1.0))), "lights[1].linear_attenuation: -1 is outside"),
    (dict(lights=(glm.GLLight(position=(0, 0, 0, 0)),)), "a directional light (w = 0) needs a nonzero direction"),
    (dict(lights=(glm.GLLight(position=(1, 2, 3)),)), "lights[0].position: expected 4 finite numbers"),
    (dict(lights=(glm.GLLight(diffuse=(1, 2)),)), "lights[0].diffuse: expected 3 or 4 finite numbers"),
    (dict(lights=(glm.GLLight(position=(0, 0, 0, 1), spot_cutoff=20.0, spot_direction=(0, 0, 0)),)),
     "spot_direction: is zero"),
    (dict(materials=(glm.GLMaterial(shininess=200.0),)), "materials[0].shininess: 200 is outside [0, 128]"),
    (dict(materials=()), "needs at least one material"),
    (dict(fog=glm.GLFog(mode="exp3")), "fog.mode: 'exp3' is not one of"),
    (dict(fog=glm.GLFog(density=-0.5)), "fog.density: -0.5 is outside"),
    (dict(view=np.diag([2.0, 2.0, 2.0, 1.0])), "must be a rigid transform"),
    (dict(shade_model="phong"), "per-pixel (Phong) shading is not fixed-function"),
    (dict(projection=glm.ortho(-1, 1, -1, 1, 1, 10), light_model=glm.GLLightModel(local_viewer=True)),
     "LOCAL_VIEWER with glOrtho"),
    (dict(light_model=glm.GLLightModel(color_control="both")), "color_control: 'both'"),
])
def test_bad_gl_parameters_give_one_line_errors(prog_kw, fragment):
    with pytest.raises(ValueError) as e:
        glm.to_scene(_program(**prog_kw))
    msg = str(e.value)
    assert fragment in msg and "\n" not in msg


@pytest.mark.parametrize("call,fragment", [
    (lambda: glm.frustum(-1, 1, -1, 1, 0.0, 10), "0 < near < far"),
    (lambda: glm.frustum(-1, 1, -1, 1, 2.0, 1.0), "0 < near < far"),
    (lambda: glm.perspective(0.0, 1.0, 0.1, 10), "0 < fovy < 180"),
    (lambda: glm.look_at((0, 0, 0), (0, 0, 0)), "center equals eye"),
    (lambda: glm.look_at((0, 0, 0), (0, 0, -1), (0, 0, 1)), "up is parallel"),
])
def test_bad_camera_calls(call, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        call()


# ----------------------------------------------------------------------------- model switch
def test_apply_model():
    scene = builders.benchmark_scene(16, 8, 40, 30)
    assert glm.apply_model(scene, None) is scene
    gl = glm.apply_model(scene, "opengl")
    s = gl.shading
    assert (s.mode, s.specular, s.viewer, s.flat, s.clamp_vertex_colors, s.two_sided, s.facing, s.zero_shininess) == (
        "gouraud", "blinn", "infinite", "provoking", True, False, "triangle", "mesa")
    assert gl.fog.distance == "depth"
    assert glm.apply_model(scene, "opengl", shading="flat", local_viewer=True, two_side=True,
                           separate_specular=True).shading == glm.opengl_shading("flat", True, True, True)
    assert glm.apply_model(scene, "opengl", zero_shininess="spec").shading.zero_shininess == "spec"
    with pytest.raises(ValueError, match="zero_shininess 'one' is not one of"):
        glm.apply_model(scene, "opengl", zero_shininess="one")
    back = glm.apply_model(gl, "course").shading
    assert (back.specular, back.viewer, back.flat, back.clamp_vertex_colors, back.separate_specular) == (
        "phong", "local", "centroid", False, False)
    with pytest.raises(ValueError, match="no per-pixel"):
        glm.apply_model(scene, "opengl", shading="phong")
    with pytest.raises(ValueError, match="model 'direct3d' is not one of"):
        glm.apply_model(scene, "direct3d")


def _quad_scene(light: Light, shininess: float = 0.0) -> Scene:
    """A 2 x 2 quad at z = 0 (normal +z) seen from above, lit by ``light``: specular only."""
    quad = builders.grid((2.0, 2.0), (8, 8), (0.0, 0.0, 0.0), material=0)
    prog = glm.GLProgram(view=glm.look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                         projection=glm.ortho(-1, 1, -1, 1, 1.0, 10.0), width=8, height=8, meshes=(quad,),
                         materials=(glm.GLMaterial(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(1, 1, 1),
                                                   shininess=shininess),),
                         light_model=glm.GLLightModel(ambient=(0, 0, 0)))
    return replace(glm.to_scene(prog), lights=(light,))


@pytest.mark.parametrize("light,mesa_path", [
    (Light(type="point", position=(0.7, -0.4, 0.9)), False),  # kc, kl, kq = 1, 0, 0: no att factor
    (Light(type="point", position=(0.7, -0.4, 0.9), constant_attenuation=2.0), True),
    (Light(type="point", position=(0.7, -0.4, 0.9), quadratic_attenuation=0.5), True),
    (Light(type="spot", position=(0.7, -0.4, 0.9), direction=(-0.6, 0.3, -0.9), spot_cutoff=80.0), True),
    (Light(type="spot", position=(0.7, -0.4, 0.9), spot_cutoff=180.0), False),
    (Light(type="directional", direction=(-0.5, 0.3, -0.8)), False),
])
def test_zero_shininess_specular_factor(light, mesa_path):
    """GL_SHININESS 0 at the quad's vertices (pixel centres on the grid's vertices would be
    interpolated: use flat shading at the provoking vertex, one vertex per face): 'spec' gives
    att * spot * 1, 'mesa' gives att * spot * (N.L)^(N.L) for spot and attenuated lights
    (Mesa's ffvertex_prog.c), written out here from N = +z."""
    scene = _quad_scene(light).with_shading(mode="flat")
    corner = scene.meshes[0].positions[scene.meshes[0].triangles[:, 2]]  # provoking vertices
    if light.type == "directional":
        L = -np.asarray(light.direction) / np.linalg.norm(light.direction) + 0 * corner
        factor = np.ones(len(corner))
    else:
        D = np.asarray(light.position) - corner
        d = np.linalg.norm(D, axis=1)
        L = D / d[:, None]
        factor = 1 / (light.constant_attenuation + light.linear_attenuation * d + light.quadratic_attenuation * d * d)
        if light.type == "spot" and light.spot_cutoff != 180.0:
            S = np.asarray(light.direction) / np.linalg.norm(light.direction)
            factor = factor * (np.sum(-L * S, axis=1) >= math.cos(math.radians(light.spot_cutoff)))
    ndl = L[:, 2]
    expected = {"spec": factor * (ndl > 0), "mesa": factor * (ndl > 0) * (ndl ** ndl if mesa_path else 1.0)}
    for mode, value in expected.items():
        r = render(scene.with_shading(zero_shininess=mode), precision="float64")
        got = r.rgba[..., 0][r.face >= 0]
        want = value[r.face[r.face >= 0]]
        np.testing.assert_allclose(got, want, atol=1e-12, err_msg=mode)
    assert mesa_path == (not np.allclose(expected["spec"], expected["mesa"]))
    # a shininess just above 0 is the ordinary power in both readings: ~1 wherever N.H > 0
    tiny = render(_quad_scene(light, 1e-30).with_shading(mode="flat"), precision="float64").rgba
    np.testing.assert_allclose(tiny, render(scene.with_shading(mode="flat", zero_shininess="spec"),
                                            precision="float64").rgba, atol=1e-12)


def test_a_directional_spot_light_with_shininess_0_warns():
    """Mesa gives (N.L)^(N.L) under a directional light with a spot cut-off too; the core folds
    that light's spot factor into its colours and cannot, so ``to_scene`` says so."""
    prog = _program(lights=(glm.GLLight(spot_cutoff=30.0, spot_direction=(0, 0, -1)),),
                    materials=(glm.GLMaterial(specular=(1, 1, 1)),))
    with pytest.warns(glm.GLLimitWarning, match="not reproduced"):
        glm.to_scene(prog)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        glm.to_scene(prog, zero_shininess="spec")
        glm.to_scene(replace(prog, materials=(glm.GLMaterial(specular=(1, 1, 1), shininess=5.0),)))


def test_apply_model_clamps_what_gl_refuses_with_a_warning():
    """GL_SHININESS and GL_SPOT_EXPONENT are in [0, 128] (glspec21 table 2.11); extracted scenes
    reach 312 or 987. The OpenGL model uses 128, says so, and lists it in model_changes."""
    scene = builders.benchmark_scene(16, 8, 40, 30)
    scene = replace(scene, materials=(replace(scene.materials[0], shininess=312.0),) + scene.materials[1:],
                    lights=scene.lights + (Light(type="spot", position=(0, -3, 3), direction=(0, 1, -1),
                                                 spot_cutoff=30.0, spot_exponent=200.0),))
    with pytest.warns(glm.GLLimitWarning) as caught:
        gl = glm.apply_model(scene, "opengl")
    messages = [str(w.message) for w in caught]
    assert any("shininess 312 is above OpenGL's 128" in m for m in messages)
    assert any("spot_exponent 200 is above OpenGL's 128" in m for m in messages)
    assert gl.materials[0].shininess == 128.0 and gl.lights[-1].spot_exponent == 128.0
    changes = dict((k, (a, b)) for k, a, b in glm.model_changes(scene, gl))
    assert changes["materials[0].shininess"] == (312.0, 128.0)
    assert changes["lights[1].spot_exponent"] == (200.0, 128.0)
    assert changes["shading.two_sided"] == (True, False) and changes["shading.viewer"] == ("local", "infinite")
    with warnings.catch_warnings():  # within the limits: no warning, and the course model clamps nothing
        warnings.simplefilter("error")
        glm.apply_model(builders.benchmark_scene(16, 8, 40, 30), "opengl")
        assert glm.apply_model(scene, "course").materials[0].shininess == 312.0


def test_cli_model_option(tmp_path):
    scene = builders.benchmark_scene(16, 8, 40, 30)
    path = save_scene(scene, tmp_path / "s")
    out = tmp_path / "gl.exr"
    code, stdout, stderr = run("render", path, "-o", out, "--model", "opengl", "--precision", "float64", "-q")
    assert code == 0, stderr
    expected = render(glm.apply_model(scene, "opengl"), precision="float64").rgba
    np.testing.assert_allclose(read_image(out), expected, atol=1e-6)
    code, _, stderr = run("render", path, "-o", tmp_path / "x.exr", "--model", "opengl", "--shading", "phong")
    assert code == 2 and stderr.startswith("error:") and "no per-pixel" in stderr
    assert not (tmp_path / "x.exr").exists()


def test_cli_model_opengl_prints_what_it_overrides_and_takes_the_light_model(tmp_path):
    """--model opengl changes the scene's two-sided, viewer and separate-specular settings to
    GL's defaults: it says so, and --two-sided, --viewer, --separate-specular, --zero-shininess
    set them (as apply_model's options). Without --model they override the scene's settings."""
    scene = builders.benchmark_scene(16, 8, 40, 30).with_shading(separate_specular=True)
    scene = replace(scene, materials=(replace(scene.materials[0], shininess=312.0),))
    path = save_scene(scene, tmp_path / "s")
    code, _, stderr = run("render", path, "-o", tmp_path / "a.exr", "--model", "opengl", "--precision", "float64")
    assert code == 0, stderr
    for line in ("shading.two_sided from True to False (--two-sided keeps it)",
                 "shading.viewer from 'local' to 'infinite' (--viewer local keeps it)",
                 "shading.separate_specular from True to False (--separate-specular keeps it)",
                 "shading.zero_shininess from 'spec' to 'mesa'", "shading.mode from 'phong' to 'gouraud'",
                 "materials[0].shininess from 312.0 to 128.0"):
        assert f"note: --model opengl changes {line}" in stderr, stderr
    assert "warning: material 'Bench': shininess 312 is above OpenGL's 128" in stderr
    with pytest.warns(glm.GLLimitWarning):
        plain = glm.apply_model(scene, "opengl")
    np.testing.assert_allclose(read_image(tmp_path / "a.exr"), render(plain, precision="float64").rgba, atol=1e-6)

    code, _, stderr = run("render", path, "-o", tmp_path / "b.exr", "--model", "opengl", "--two-sided", "--viewer",
                          "local", "--separate-specular", "--zero-shininess", "spec", "--precision", "float64", "-q")
    assert code == 0, stderr
    assert "note:" not in stderr and "warning:" in stderr  # -q keeps the warnings only
    with pytest.warns(glm.GLLimitWarning):
        kept = glm.apply_model(scene, "opengl", two_side=True, local_viewer=True, separate_specular=True,
                               zero_shininess="spec")
    assert (kept.shading.two_sided, kept.shading.viewer, kept.shading.separate_specular) == (True, "local", True)
    np.testing.assert_allclose(read_image(tmp_path / "b.exr"), render(kept, precision="float64").rgba, atol=1e-6)

    code, _, stderr = run("render", path, "-o", tmp_path / "c.exr", "--no-two-sided", "--no-separate-specular",
                          "--precision", "float64")
    assert code == 0 and "note:" not in stderr, stderr
    own = scene.with_shading(two_sided=False, separate_specular=False)
    np.testing.assert_allclose(read_image(tmp_path / "c.exr"), render(own, precision="float64").rgba, atol=1e-6)


def test_missing_osmesa_fails_with_the_install_hint():
    """The Mesa tests never skip: without OSMesa the harness raises an error naming the package
    (simulated here by a PyOpenGL platform other than OSMesa, in a fresh process)."""
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    from tests.core.test_cli import ROOT  # noqa: PLC0415

    code = ("import os; os.environ['PYOPENGL_PLATFORM'] = 'egl'\n"
            "from phong_tools.oracles import gl_mesa\n"
            "try:\n    gl_mesa.renderer_string()\nexcept gl_mesa.OSMesaUnavailable as e:\n"
            "    print(e); raise SystemExit(3)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert p.returncode == 3, p.stderr
    assert "apt-get install libosmesa6" in p.stdout
