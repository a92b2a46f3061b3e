"""Real legacy OpenGL on the CPU: Mesa's fixed-function pipeline through OSMesa (llvmpipe).

Renders an ``opengl.GLProgram`` (what a student's glLight / glMaterial / glFog program draws)
or a core ``Scene`` in the OpenGL model through glLightfv / glMaterialfv / glLightModel /
glFog / glShadeModel calls into a GL_FLOAT RGBA buffer, and returns it as (H, W, 4) float32,
row 0 at the top, alpha = coverage. Only parameters the program sets are passed to GL, so
GL's own defaults are what the defaults tests check. tests/oracles/test_opengl_mesa.py and
phong_tools.studies.opengl_figures (docs/course-vs-opengl.md) draw with it.

What a student's 8-bit window shows, without its quantization (``clamp=True``):
- GL_CLAMP_VERTEX_COLOR TRUE (the default): lit colours clamped per vertex by GL.
- The pixels are clamped to [0, 1] after reading, as the fixed-point write would. Measured
  on Mesa 22.3 llvmpipe: GL_CLAMP_FRAGMENT_COLOR TRUE has no effect on a GL_FLOAT OSMesa
  buffer, and on a GL_UNSIGNED_BYTE buffer the colour sum (primary + separate specular) is
  not clamped before fog but only by the final write; ``unorm8=True`` draws into such a
  buffer to check this emulation.
- GL_CLAMP_READ_COLOR FALSE: Mesa counts the OSMesa buffer as fixed-point for reading and
  would otherwise clamp glReadPixels.
The camera is the program's (glFrustum / glOrtho / gluLookAt); for a core ``Scene`` it is
the core camera's view plane (``CameraModel``), so both sample the same pixel centres.

More than GL_MAX_LIGHTS (8) lights: one pass per group of 8, added with glBlendFunc(GL_ONE,
GL_ONE) and glDepthFunc(GL_EQUAL) into the float buffer, with both clamps off; emission and
global ambient only in the first pass and the fog colour black after it, so the sum is
f * sum(C_k) + (1 - f) * C_fog exactly. The per-vertex clamp of the total cannot be done
this way, so multi-pass renders are unclamped (``clamp=False``).

Every render uses a fresh context, so parameters a program leaves unset keep Mesa's own
initial values. PYOPENGL_PLATFORM must be 'osmesa' before OpenGL is
first imported; this module sets it. Missing OSMesa raises ``OSMesaUnavailable`` naming the
Debian package (tests fail with that message; they never skip).

Defines ``render_program``, ``render_scene``, ``render_triangle_ids``, ``renderer_string``,
``program_of``, ``projection_of``, ``MAX_LIGHTS`` and ``OSMesaUnavailable``.
"""

from __future__ import annotations

import os

import numpy as np

from phong_core import opengl as glm
from phong_core.camera import CameraModel
from phong_core.lighting import mesa_attenuated, prepare_light
from phong_core.scene import Scene

INSTALL_HINT = ("OSMesa (Mesa's off-screen OpenGL) is needed for the OpenGL parity tests: "
                "apt-get install libosmesa6, and pip install pyopengl")
MAX_LIGHTS = 8


class OSMesaUnavailable(RuntimeError):
    pass


_GL = None  # (gl module, osmesa module)


def _load():
    global _GL
    if _GL is not None:
        return _GL
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    if os.environ["PYOPENGL_PLATFORM"] != "osmesa":
        raise OSMesaUnavailable(f"PYOPENGL_PLATFORM is {os.environ['PYOPENGL_PLATFORM']!r}, not 'osmesa'. "
                                + INSTALL_HINT)
    try:
        from OpenGL import GL as gl  # noqa: PLC0415 - the platform must be chosen first
        from OpenGL import osmesa  # noqa: PLC0415
        from OpenGL import platform as glplatform  # noqa: PLC0415
    except Exception as e:  # ImportError, or PyOpenGL failing to load libOSMesa
        raise OSMesaUnavailable(f"{INSTALL_HINT} ({type(e).__name__}: {e})") from e
    if "OSMesa" not in type(glplatform.PLATFORM).__name__:
        raise OSMesaUnavailable(f"PyOpenGL was already loaded with {type(glplatform.PLATFORM).__name__}. "
                                + INSTALL_HINT)
    _GL = (gl, osmesa)
    return _GL


class _Context:
    """A fresh OSMesa context bound to a (H, W, 4) GL_FLOAT buffer: every render starts from
    GL's own initial state, so parameters a program leaves unset keep Mesa's defaults."""

    def __init__(self, width: int, height: int, unorm8: bool = False):
        self.gl, self.osmesa = _load()
        try:
            self.ctx = self.osmesa.OSMesaCreateContextExt(self.osmesa.OSMESA_RGBA, 24, 0, 0, None)
        except Exception as e:
            raise OSMesaUnavailable(f"{INSTALL_HINT} (OSMesaCreateContextExt failed: {e})") from e
        if not self.ctx:
            raise OSMesaUnavailable(f"{INSTALL_HINT} (OSMesaCreateContextExt returned NULL)")
        kind = (np.uint8, self.gl.GL_UNSIGNED_BYTE) if unorm8 else (np.float32, self.gl.GL_FLOAT)
        self.buf = np.zeros((height, width, 4), dtype=kind[0])
        if not self.osmesa.OSMesaMakeCurrent(self.ctx, self.buf, kind[1], width, height):
            self.close()
            raise OSMesaUnavailable(f"OSMesaMakeCurrent failed for a {width}x{height} buffer")

    def close(self):
        if self.ctx:
            self.osmesa.OSMesaDestroyContext(self.ctx)
            self.ctx = None

    def __enter__(self):
        return self.gl

    def __exit__(self, *exc):
        self.close()


def renderer_string() -> str:
    """GL_RENDERER / GL_VERSION of the context the tests use."""
    with _Context(4, 4) as gl:
        return f"{gl.glGetString(gl.GL_RENDERER).decode()}, OpenGL {gl.glGetString(gl.GL_VERSION).decode()}"


def _f4(rgb, alpha=1.0):
    v = [float(x) for x in np.asarray(rgb, dtype=np.float64).ravel()]
    return (v + [alpha])[:4] if len(v) == 3 else v[:4]


def _soup(mesh):
    """Non-indexed triangle soup: positions (3F, 3) and normals (3F, 3), corner 2 last (provoking)."""
    P = np.asarray(mesh.positions, dtype=np.float64)[np.asarray(mesh.triangles)].reshape(-1, 3)
    N = np.asarray(mesh.corner_normals, dtype=np.float64).reshape(-1, 3)
    return P, N


def _set_light(gl, slot: int, lt: glm.GLLight, explicit_defaults: bool, view: np.ndarray):
    """glLightfv for the parameters the record sets (all of them when ``explicit_defaults``)."""
    L = gl.GL_LIGHT0 + slot
    gl.glEnable(L)
    gl.glMatrixMode(gl.GL_MODELVIEW)
    off = (0.0, 0.0, 0.0, 1.0)  # GL_LIGHT1..7's defaults, given to lights 8 and up
    params = [
        (gl.GL_POSITION, lt.position, (0.0, 0.0, 1.0, 0.0)),
        (gl.GL_AMBIENT, lt.ambient, off),
        (gl.GL_DIFFUSE, lt.diffuse, off),
        (gl.GL_SPECULAR, lt.specular, off),
        (gl.GL_SPOT_DIRECTION, lt.spot_direction, (0.0, 0.0, -1.0)),
    ]
    for pname, value, default in params:
        if value is None and not explicit_defaults:
            continue
        if value is None and pname in (gl.GL_POSITION, gl.GL_SPOT_DIRECTION):
            gl.glLoadIdentity()  # GL's initial position and spot direction are in eye coordinates
        else:
            gl.glLoadMatrixd(np.ascontiguousarray((np.eye(4) if lt.modelview is None else lt.modelview).T))
        v = default if value is None else value
        if pname == gl.GL_SPOT_DIRECTION:
            gl.glLightfv(L, pname, [float(x) for x in v][:3])
        elif pname == gl.GL_POSITION:
            gl.glLightfv(L, pname, [float(x) for x in v])
        else:
            gl.glLightfv(L, pname, _f4(v))
    scalars = [
        (gl.GL_SPOT_EXPONENT, lt.spot_exponent, 0.0),
        (gl.GL_SPOT_CUTOFF, lt.spot_cutoff, 180.0),
        (gl.GL_CONSTANT_ATTENUATION, lt.constant_attenuation, 1.0),
        (gl.GL_LINEAR_ATTENUATION, lt.linear_attenuation, 0.0),
        (gl.GL_QUADRATIC_ATTENUATION, lt.quadratic_attenuation, 0.0),
    ]
    for pname, value, default in scalars:
        if value is None and not explicit_defaults:
            continue
        gl.glLightf(L, pname, float(default if value is None else value))
    gl.glLoadMatrixd(np.ascontiguousarray(view.T))


_MATERIAL_DEFAULTS = {"ambient": (0.2, 0.2, 0.2, 1.0), "diffuse": (0.8, 0.8, 0.8, 1.0),
                      "specular": (0.0, 0.0, 0.0, 1.0), "emission": (0.0, 0.0, 0.0, 1.0), "shininess": 0.0}


def _set_material(gl, m: glm.GLMaterial, emission_off: bool, touched: set):
    """glMaterial for the fields ``m`` sets. GL material state is sticky, so a field that an
    earlier material set and this one leaves unset is put back to glspec21's table 6.8 value
    (``touched`` remembers them); fields no material sets keep Mesa's own initial value."""
    FB = gl.GL_FRONT_AND_BACK
    pnames = {"ambient": gl.GL_AMBIENT, "diffuse": gl.GL_DIFFUSE, "specular": gl.GL_SPECULAR,
              "emission": gl.GL_EMISSION, "shininess": gl.GL_SHININESS}
    for key, pname in pnames.items():
        value = getattr(m, key)
        if key == "emission" and emission_off:
            value = (0.0, 0.0, 0.0)
        if value is None:
            if key not in touched:
                continue
            value = _MATERIAL_DEFAULTS[key]
        touched.add(key)
        if key == "shininess":
            gl.glMaterialf(FB, pname, float(value))
        else:
            gl.glMaterialfv(FB, pname, _f4(value))


def render_program(prog: glm.GLProgram, clamp: bool = True, projection: glm.GLProjection | None = None,
                   unorm8: bool = False) -> np.ndarray:
    """Draw ``prog`` with Mesa; (H, W, 4) float32, row 0 = top, alpha = coverage (0 or 1).

    ``clamp=True``: what a fixed-point window shows, without its quantization: vertex colours
    clamped by GL, and the float buffer's pixels clamped to [0, 1] here as the fixed-point
    write would (Mesa leaves even GL_CLAMP_FRAGMENT_COLOR TRUE unapplied on a float buffer,
    and on an 8-bit buffer clamps only at that write, after fog). ``clamp=False`` turns
    GL_CLAMP_VERTEX_COLOR off and returns the float buffer as is (needed, and required, for
    more than 8 lights). ``unorm8=True`` draws into a real GL_UNSIGNED_BYTE buffer instead
    (values k/255). ``projection`` overrides the program's.
    """
    W, H = prog.width, prog.height
    # pass k draws GL_LIGHT(8k) .. GL_LIGHT(8k+7) in slots 0..7; pass 0 is the real GL_LIGHT0..7
    lights = [(i, lt) for i, lt in enumerate(prog.lights) if lt is not None]
    groups = [[(i, lt) for i, lt in lights if i // MAX_LIGHTS == k]
              for k in range(max([i // MAX_LIGHTS for i, _ in lights], default=0) + 1)]
    if len(groups) > 1 and clamp:
        raise ValueError(f"{len(lights)} lights need {len(groups)} additive passes, which cannot clamp the "
                         "per-vertex sum: call with clamp=False")
    if unorm8 and not clamp:
        raise ValueError("an 8-bit buffer always clamps: unorm8=True needs clamp=True")
    with _Context(W, H, unorm8) as gl:
        img = _draw(gl, prog, groups, clamp, projection or prog.projection, unorm8)
    if clamp:
        img[..., :3] = np.clip(img[..., :3], 0.0, 1.0)  # the fixed-point pixel write
    return img


def _draw(gl, prog, groups, clamp, p, unorm8=False) -> np.ndarray:
    W, H = prog.width, prog.height
    gl.glClampColor(gl.GL_CLAMP_VERTEX_COLOR, gl.GL_TRUE if clamp else gl.GL_FALSE)
    gl.glClampColor(gl.GL_CLAMP_FRAGMENT_COLOR, gl.GL_FALSE)  # llvmpipe ignores TRUE on float buffers
    gl.glClampColor(gl.GL_CLAMP_READ_COLOR, gl.GL_FALSE)

    gl.glViewport(0, 0, W, H)
    gl.glMatrixMode(gl.GL_PROJECTION)
    gl.glLoadIdentity()
    (gl.glFrustum if p.kind == "frustum" else gl.glOrtho)(p.left, p.right, p.bottom, p.top, p.near, p.far)
    view = np.asarray(prog.view, dtype=np.float64)
    gl.glMatrixMode(gl.GL_MODELVIEW)
    gl.glLoadMatrixd(np.ascontiguousarray(view.T))

    cc = prog.clear_color
    gl.glClearColor(float(cc[0]), float(cc[1]), float(cc[2]), 0.0)
    gl.glClearDepth(1.0)
    gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
    gl.glEnable(gl.GL_DEPTH_TEST)
    gl.glEnable(gl.GL_LIGHTING)
    gl.glEnable(gl.GL_NORMALIZE)
    gl.glShadeModel(gl.GL_FLAT if prog.shade_model == "flat" else gl.GL_SMOOTH)
    if prog.cull_face:
        gl.glEnable(gl.GL_CULL_FACE)
        gl.glCullFace(gl.GL_BACK)
        gl.glFrontFace(gl.GL_CCW)
    lm = prog.light_model
    gl.glLightModeli(gl.GL_LIGHT_MODEL_LOCAL_VIEWER, gl.GL_TRUE if lm.local_viewer else gl.GL_FALSE)
    gl.glLightModeli(gl.GL_LIGHT_MODEL_TWO_SIDE, gl.GL_TRUE if lm.two_side else gl.GL_FALSE)
    gl.glLightModeli(gl.GL_LIGHT_MODEL_COLOR_CONTROL,
                     gl.GL_SEPARATE_SPECULAR_COLOR if lm.color_control == "separate" else gl.GL_SINGLE_COLOR)
    fog = prog.fog
    if fog is not None:
        gl.glEnable(gl.GL_FOG)
        if fog.mode is not None:
            gl.glFogi(gl.GL_FOG_MODE, {"linear": gl.GL_LINEAR, "exp": gl.GL_EXP, "exp2": gl.GL_EXP2}[fog.mode])
        for pname, value in ((gl.GL_FOG_DENSITY, fog.density), (gl.GL_FOG_START, fog.start), (gl.GL_FOG_END, fog.end)):
            if value is not None:
                gl.glFogf(pname, float(value))

    soups = [_soup(m) for m in prog.meshes]
    touched: set = set()
    gl.glEnableClientState(gl.GL_VERTEX_ARRAY)
    gl.glEnableClientState(gl.GL_NORMAL_ARRAY)
    for k, group in enumerate(groups):
        first = k == 0
        if not first:  # later passes add their lights only
            for i in range(MAX_LIGHTS):
                gl.glDisable(gl.GL_LIGHT0 + i)
            gl.glLightModelfv(gl.GL_LIGHT_MODEL_AMBIENT, (0.0, 0.0, 0.0, 1.0))
            gl.glEnable(gl.GL_BLEND)
            gl.glBlendEquation(gl.GL_FUNC_ADD)
            gl.glBlendFunc(gl.GL_ONE, gl.GL_ONE)
            gl.glDepthFunc(gl.GL_EQUAL)
            gl.glDepthMask(gl.GL_FALSE)
        elif lm.ambient is not None:
            gl.glLightModelfv(gl.GL_LIGHT_MODEL_AMBIENT, _f4(lm.ambient))
        if fog is not None:
            if first and fog.color is not None:
                gl.glFogfv(gl.GL_FOG_COLOR, _f4(fog.color, 0.0))
            elif not first:
                gl.glFogfv(gl.GL_FOG_COLOR, (0.0, 0.0, 0.0, 0.0))
        for index, lt in group:
            # GL_LIGHT0..7 keep Mesa's own defaults; lights 8 and up get GL_LIGHT1..7's explicitly
            _set_light(gl, index % MAX_LIGHTS, lt, explicit_defaults=index >= MAX_LIGHTS, view=view)
        for mesh, (P, N) in zip(prog.meshes, soups):
            mi = np.asarray(mesh.material_index)
            for mat_id in np.unique(mi):
                _set_material(gl, prog.materials[int(mat_id)], emission_off=not first, touched=touched)
                sel = np.repeat(mi == mat_id, 3)
                Ps = np.ascontiguousarray(P[sel], dtype=np.float32)
                Ns = np.ascontiguousarray(N[sel], dtype=np.float32)
                gl.glVertexPointer(3, gl.GL_FLOAT, 0, Ps)
                gl.glNormalPointer(gl.GL_FLOAT, 0, Ns)
                gl.glDrawArrays(gl.GL_TRIANGLES, 0, Ps.shape[0])
    gl.glDisableClientState(gl.GL_VERTEX_ARRAY)
    gl.glDisableClientState(gl.GL_NORMAL_ARRAY)
    gl.glFinish()
    err = gl.glGetError()
    if err != gl.GL_NO_ERROR:
        raise RuntimeError(f"OpenGL error 0x{err:04x} while drawing {prog.name}")
    data = gl.glReadPixels(0, 0, W, H, gl.GL_RGBA, gl.GL_UNSIGNED_BYTE if unorm8 else gl.GL_FLOAT)
    kind = np.uint8 if unorm8 else np.float32
    img = np.frombuffer(data, dtype=kind).reshape(H, W, 4) if isinstance(data, bytes) else \
        np.asarray(data, dtype=kind).reshape(H, W, 4)
    img = img[::-1].astype(np.float32) / (255.0 if unorm8 else 1.0)  # GL's row 0 is the bottom
    img[..., 3] = (img[..., 3] > 0).astype(np.float32)
    return img


def projection_of(scene: Scene) -> glm.GLProjection:
    """glFrustum / glOrtho of the core camera's view plane (camera.py), so pixel grids match."""
    cam = CameraModel.from_scene(scene.camera, scene.render)
    pl, n, f = cam.plane, cam.near, cam.far
    if cam.perspective:
        return glm.GLProjection("frustum", pl.left * n, pl.right * n, pl.bottom * n, pl.top * n, n, f)
    return glm.GLProjection("ortho", pl.left, pl.right, pl.bottom, pl.top, n, f)


def program_of(scene: Scene) -> glm.GLProgram:
    """A core scene in the OpenGL model as explicit GL state (every parameter set).

    Lights are given in world coordinates with the view matrix as their modelview; the
    core's light direction (the way light travels) is GL's -position for directional lights
    and GL_SPOT_DIRECTION for spots.
    """
    s = scene.shading
    problems = []
    if s.mode not in ("gouraud", "flat"):
        problems.append(f"shading.mode={s.mode!r} (fixed-function has gouraud and flat)")
    if s.specular != "blinn":
        problems.append(f"shading.specular={s.specular!r} (OpenGL computes Blinn's N.H)")
    if s.mode == "flat" and s.flat != "provoking":
        problems.append(f"shading.flat={s.flat!r} (GL_FLAT uses the provoking vertex)")
    if s.interpolation != "perspective":
        problems.append("shading.interpolation='screen' (GL interpolates perspective-correctly)")
    if scene.fog.mode != "off" and scene.fog.distance != "depth":
        problems.append("fog.distance='euclidean' (Mesa uses |z_eye|)")
    if s.attenuation_cutoff:
        problems.append("shading.attenuation_cutoff (llvmpipe has no such shortcut)")
    if s.two_sided and s.facing != "triangle":
        problems.append("shading.facing='polygon' (GL decides back faces per triangle)")
    if s.zero_shininess != "mesa" and any(m.shininess == 0 for m in scene.materials) and any(
            mesa_attenuated(prepare_light(l, np.zeros(3), np.float64)) for l in scene.lights):
        problems.append("shading.zero_shininess='spec' (Mesa gives (N.L)^(N.L) for shininess 0 under these lights)")
    for i, m in enumerate(scene.materials):
        if m.shininess > glm.MAX_SHININESS:
            problems.append(f"materials[{i}].shininess {m.shininess:g} > {glm.MAX_SHININESS:g} (GL_INVALID_VALUE)")
    for i, l in enumerate(scene.lights):
        if l.type == "spot" and l.spot_exponent > glm.MAX_SPOT_EXPONENT:
            problems.append(f"lights[{i}].spot_exponent {l.spot_exponent:g} > {glm.MAX_SPOT_EXPONENT:g} "
                            "(GL_INVALID_VALUE)")
    if problems:
        raise ValueError("scene is not in the OpenGL model: " + "; ".join(problems)
                         + " (use phong_core.opengl.apply_model(scene, 'opengl'))")
    cam = scene.camera
    R = cam.world_from_camera_rotation
    view = np.eye(4)
    view[:3, :3] = R.T
    view[:3, 3] = -R.T @ cam.eye
    lights = []
    for l in scene.lights:
        common = dict(ambient=l.ambient, diffuse=l.diffuse, specular=l.specular, modelview=view, name=l.name)
        if l.type == "directional":
            d = -np.asarray(l.direction, dtype=np.float64)
            lights.append(glm.GLLight(position=(*d, 0.0), spot_cutoff=180.0, **common))
        else:
            lights.append(glm.GLLight(
                position=(*l.position, 1.0), spot_direction=tuple(l.direction),
                spot_cutoff=l.spot_cutoff if l.type == "spot" else 180.0,
                spot_exponent=l.spot_exponent if l.type == "spot" else 0.0,
                constant_attenuation=l.constant_attenuation, linear_attenuation=l.linear_attenuation,
                quadratic_attenuation=l.quadratic_attenuation, **common))
    mats = tuple(glm.GLMaterial(ambient=m.ambient, diffuse=m.diffuse, specular=m.specular, emission=m.emission,
                                shininess=m.shininess, name=m.name) for m in scene.materials)
    f = scene.fog
    fog = None if f.mode == "off" else glm.GLFog(mode=f.mode, density=f.density, start=f.start, end=f.end,
                                                  color=f.color)
    return glm.GLProgram(
        view=view, projection=projection_of(scene), width=scene.render.width, height=scene.render.height,
        meshes=scene.meshes, materials=mats, lights=tuple(lights),
        light_model=glm.GLLightModel(ambient=scene.ambient, local_viewer=s.viewer == "local",
                                     two_side=s.two_sided,
                                     color_control="separate" if s.separate_specular else "single"),
        fog=fog, shade_model="flat" if s.mode == "flat" else "smooth", clear_color=scene.background,
        cull_face=s.backface_culling, name=scene.name)


def render_scene(scene: Scene, clamp: bool | None = None) -> np.ndarray:
    """A core scene (OpenGL model) through Mesa; ``clamp`` defaults to the scene's per-vertex clamp."""
    prog = program_of(scene)
    return render_program(prog, clamp=scene.shading.clamp_vertex_colors if clamp is None else clamp)


def render_triangle_ids(prog: glm.GLProgram, projection: glm.GLProjection | None = None) -> np.ndarray:
    """Which triangle Mesa draws at each pixel: (H, W) int64, -1 where nothing is drawn.

    Triangles are numbered through the meshes in order, as the core concatenates them. Drawn
    unlit with GL_FLAT and the id as the (unclamped, float) colour, with the same projection,
    depth test and culling as ``render_program``.
    """
    W, H = prog.width, prog.height
    with _Context(W, H) as gl:
        gl.glClampColor(gl.GL_CLAMP_VERTEX_COLOR, gl.GL_FALSE)
        gl.glClampColor(gl.GL_CLAMP_FRAGMENT_COLOR, gl.GL_FALSE)
        gl.glClampColor(gl.GL_CLAMP_READ_COLOR, gl.GL_FALSE)
        gl.glViewport(0, 0, W, H)
        p = projection or prog.projection
        gl.glMatrixMode(gl.GL_PROJECTION)
        gl.glLoadIdentity()
        (gl.glFrustum if p.kind == "frustum" else gl.glOrtho)(p.left, p.right, p.bottom, p.top, p.near, p.far)
        gl.glMatrixMode(gl.GL_MODELVIEW)
        gl.glLoadMatrixd(np.ascontiguousarray(np.asarray(prog.view, dtype=np.float64).T))
        gl.glClearColor(0.0, 0.0, 0.0, 0.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glShadeModel(gl.GL_FLAT)
        if prog.cull_face:
            gl.glEnable(gl.GL_CULL_FACE)
        gl.glEnableClientState(gl.GL_VERTEX_ARRAY)
        gl.glEnableClientState(gl.GL_COLOR_ARRAY)
        base = 0
        for mesh in prog.meshes:
            P, _ = _soup(mesh)
            F = P.shape[0] // 3
            ids = np.repeat(np.arange(base + 1, base + F + 1, dtype=np.float64), 3)
            C = np.ascontiguousarray(np.stack([ids, np.zeros_like(ids), np.zeros_like(ids)], axis=1), dtype=np.float32)
            Ps = np.ascontiguousarray(P, dtype=np.float32)
            gl.glVertexPointer(3, gl.GL_FLOAT, 0, Ps)
            gl.glColorPointer(3, gl.GL_FLOAT, 0, C)
            gl.glDrawArrays(gl.GL_TRIANGLES, 0, Ps.shape[0])
            base += F
        gl.glDisableClientState(gl.GL_VERTEX_ARRAY)
        gl.glDisableClientState(gl.GL_COLOR_ARRAY)
        gl.glFinish()
        data = gl.glReadPixels(0, 0, W, H, gl.GL_RGBA, gl.GL_FLOAT)
    img = np.frombuffer(data, dtype=np.float32).reshape(H, W, 4) if isinstance(data, bytes) else \
        np.asarray(data, dtype=np.float32).reshape(H, W, 4)
    return np.rint(img[::-1, :, 0]).astype(np.int64) - 1
