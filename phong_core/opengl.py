"""OpenGL 1.x fixed-function lighting as a model of the core, and a glLight/glMaterial builder.

Two things live here.

1. The model switch (``MODELS``, ``apply_model``): the same scene evaluated with the
   course's choices or with OpenGL's (glspec21 section 2.14.1, as Mesa implements it in
   src/mesa/main/ffvertex_prog.c, the vertex program every Gallium driver, llvmpipe
   included, generates from the fixed-function state):

       colour = Ke + Ka * Acs + sum_i att_i spot_i (Ka Ai + max(N.L, 0) Kd Di
                                                    + [N.L > 0] max(N.H, 0)^s Ks Si)

   with H = normalize(L + V), V = (0, 0, 1) in eye space unless GL_LIGHT_MODEL_LOCAL_VIEWER,
   lit colours clamped to [0, 1] per vertex before interpolation, GL_FLAT taking the
   provoking (last) vertex's colour, GL_LIGHT_MODEL_TWO_SIDE lighting back faces with -N
   (off: back faces are lit with the front normal; a back face is decided per triangle, by
   its winding), GL_SEPARATE_SPECULAR_COLOR clamping and interpolating the specular sum apart
   and adding it after interpolation, and fog on the eye-space depth |z_eye| (Mesa's default
   GL_EYE_PLANE_ABSOLUTE_NV). With GL_SHININESS 0, Mesa's program evaluates the specular
   factor of spot and attenuated point lights as (N.L)^(N.L) instead of the specification's
   0^0 = 1 (``zero_shininess``: 'mesa' by default, 'spec' for the specification). GL refuses
   GL_SHININESS and GL_SPOT_EXPONENT above 128: ``apply_model`` clamps them with a warning.

2. The builder (``GLLight``, ``GLMaterial``, ``GLLightModel``, ``GLFog``, ``GLProgram``,
   ``to_scene``): a student's glLightfv / glMaterialfv / glLightModel / glFog / glShadeModel
   calls written as records, with OpenGL's conventions (positions (x, y, z, w) transformed by
   the modelview current at the glLightfv call, GL_SPOT_DIRECTION, GL_SPOT_CUTOFF in degrees,
   unspecified parameters taking the specification's defaults from ``defaults.py``), turned
   into a core ``Scene`` in the OpenGL model. gluLookAt / gluPerspective / glFrustum /
   glOrtho give the camera.

docs/course-vs-opengl.md lists every difference between the two models with pictures;
tests/oracles/test_opengl_mesa.py renders the same programs through Mesa's real fixed-function
OpenGL (phong_tools/oracles/gl_mesa.py) and compares.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields, replace
from typing import Callable, Literal

import numpy as np

from . import camera as camera_mod
from . import defaults as defaults_mod
from .scene import ZERO_SHININESS, Camera, Fog, Light, Material, Mesh, Render, Scene, Shading

GL_MAX_LIGHTS = 8  # Mesa's (and the specification's minimum); the model itself has no limit
MAX_SHININESS = 128.0  # glspec21 table 2.11: GL_SHININESS and GL_SPOT_EXPONENT in [0, 128]
MAX_SPOT_EXPONENT = 128.0
GL_LIGHT_POSITION = (0.0, 0.0, 1.0, 0.0)  # glspec21 table 2.10 (a directional light along -z_eye)
GL_SPOT_DIRECTION = (0.0, 0.0, -1.0)
GL_FOG_MODE = "exp"  # glspec21 table 6.9: GL_FOG_MODE defaults to GL_EXP

ShadeModel = Literal["smooth", "flat"]


class GLLimitWarning(UserWarning):
    """A scene value OpenGL refuses (GL_INVALID_VALUE), clamped by ``apply_model``, or a GL
    program the model does not reproduce exactly."""


# ----------------------------------------------------------------------------- the model switch
def opengl_shading(shade_model: str = "smooth", local_viewer: bool = False, two_side: bool = False,
                   separate_specular: bool = False, backface_culling: bool = False,
                   zero_shininess: str = "mesa") -> Shading:
    """The core's ``Shading`` that reproduces glShadeModel + glLightModel semantics.

    ``shade_model``: 'smooth' (GL_SMOOTH, also accepted as 'gouraud') or 'flat' (GL_FLAT).
    ``zero_shininess``: 'mesa' (what Mesa computes for GL_SHININESS 0) or 'spec' (0^0 = 1).
    """
    mode = {"smooth": "gouraud", "gouraud": "gouraud", "flat": "flat"}.get(shade_model)
    if mode is None:
        raise ValueError(f"shade model {shade_model!r}: OpenGL 1.x has GL_SMOOTH ('smooth') and GL_FLAT "
                         "('flat') only; per-pixel (Phong) shading is not fixed-function")
    if zero_shininess not in ZERO_SHININESS:
        raise ValueError(f"zero_shininess {zero_shininess!r} is not one of {list(ZERO_SHININESS)}")
    return Shading(
        mode=mode,
        specular="blinn",  # glspec21 eq. 2.5: (n . h)^s with h = VP + (0,0,1) or VP + VE
        viewer="local" if local_viewer else "infinite",  # GL_LIGHT_MODEL_LOCAL_VIEWER, default FALSE
        interpolation="perspective",  # smooth colours are interpolated perspective-correctly
        flat="provoking",  # glspec21 table 2.12: the last vertex of a triangle
        two_sided=bool(two_side),  # GL_LIGHT_MODEL_TWO_SIDE: back faces lit with -N
        facing="triangle",  # glspec21 2.14.1: front or back from each triangle's window winding
        backface_culling=bool(backface_culling),
        clamp_vertex_colors=True,  # glspec21 2.14.6: lit colours clamped to [0, 1] per vertex
        separate_specular=bool(separate_specular),  # GL_LIGHT_MODEL_COLOR_CONTROL
        zero_shininess=zero_shininess,  # Mesa: (N.L)^(N.L) under spot / attenuated lights (ffvertex_prog.c)
        attenuation_cutoff=0.0,  # llvmpipe has no 1e-3 light-skipping shortcut (the classic tnl had)
    )


def _check_local_viewer(orthographic: bool, local_viewer: bool) -> None:
    if orthographic and local_viewer:
        # Mesa's local viewer is normalize(-P_eye) under any projection; the core's orthographic
        # 'local' viewer is the view axis (Cycles' Incoming for orthographic cameras).
        raise ValueError("GL_LIGHT_MODEL_LOCAL_VIEWER with glOrtho looks from the eye point (0, 0, 0) in eye "
                         "space; the core's orthographic camera has no eye point, so this is not reproduced")


def _course_model(scene: Scene, **options) -> Scene:
    """The course's choices (slides 3-4): R.V, local viewer, no clamping, centroid flat shading.

    The slides say nothing about back faces, interpolation or the fog distance: those stay
    the scene's (the core's defaults: normal flipped toward the viewer, perspective-correct,
    |z_eye|)."""
    if options:
        raise ValueError(f"model 'course' takes no options (got {sorted(options)})")
    return scene.with_shading(specular="phong", viewer="local", flat="centroid", clamp_vertex_colors=False,
                              separate_specular=False, attenuation_cutoff=0.0)


def _within_gl_limits(scene: Scene) -> Scene:
    """GL_SHININESS and GL_SPOT_EXPONENT clamped to [0, 128] (glspec21 table 2.11: GL refuses
    larger values with GL_INVALID_VALUE), with a warning naming each clamped value. Extracted
    scenes reach them (a Principled roughness near 0 maps to a shininess in the hundreds)."""
    def clamped(records, attr, limit, what):
        out = []
        for r in records:
            value = getattr(r, attr)
            if value > limit:
                warnings.warn(f"{what} {r.name!r}: {attr} {value:g} is above OpenGL's {limit:g} (GL_INVALID_VALUE); "
                              f"the OpenGL model uses {limit:g}", GLLimitWarning, stacklevel=4)
                r = replace(r, **{attr: limit})
            out.append(r)
        return tuple(out)

    return replace(scene, materials=clamped(scene.materials, "shininess", MAX_SHININESS, "material"),
                   lights=clamped(scene.lights, "spot_exponent", MAX_SPOT_EXPONENT, "light"))


def _opengl_model(scene: Scene, shading: str | None = None, local_viewer: bool = False, two_side: bool = False,
                  separate_specular: bool = False, zero_shininess: str = "mesa") -> Scene:
    """OpenGL fixed-function semantics; the scene's Phong mode becomes GL_SMOOTH (Gouraud)."""
    if shading == "phong":
        raise ValueError("--model opengl: OpenGL 1.x fixed-function has no per-pixel (Phong) shading; "
                         "use --shading gouraud (GL_SMOOTH) or flat (GL_FLAT)")
    _check_local_viewer(scene.camera.type == "orthographic", local_viewer)
    mode = shading or scene.shading.mode
    gl = opengl_shading("flat" if mode == "flat" else "smooth", local_viewer, two_side, separate_specular,
                        scene.shading.backface_culling, zero_shininess)
    return replace(_within_gl_limits(scene), shading=gl, fog=replace(scene.fog, distance="depth"))


MODELS: dict[str, Callable[..., Scene]] = {"course": _course_model, "opengl": _opengl_model}


def apply_model(scene: Scene, model: str | None, **options) -> Scene:
    """The scene evaluated with ``model`` ('course' or 'opengl'; None keeps the scene's own settings).

    Options of 'opengl': ``shading`` ('gouraud' | 'flat' | None = the scene's mode, Phong
    becoming Gouraud), ``local_viewer``, ``two_side``, ``separate_specular`` (glLightModel,
    all False by default as in OpenGL, whatever the scene says), ``zero_shininess`` ('mesa'
    by default, or 'spec'). Shininess and spot exponents above 128 are clamped to 128 with a
    ``GLLimitWarning``. Material and light defaults are the scene file's business
    ("defaults": "opengl"), not the model's: a loaded scene has explicit values.
    ``model_changes(scene, result)`` lists what the model changed.
    """
    if model is None:
        return scene
    try:
        fn = MODELS[model]
    except KeyError:
        raise ValueError(f"model {model!r} is not one of {list(MODELS)}") from None
    return fn(scene, **options)


def model_changes(before: Scene, after: Scene) -> list[tuple[str, object, object]]:
    """What ``apply_model`` changed, as (setting, old value, new value): each shading setting,
    the fog distance, and each clamped material or light value, e.g.
    ('shading.viewer', 'local', 'infinite') or ('materials[1].shininess', 312.0, 128.0)."""
    out = [(f"shading.{f.name}", getattr(before.shading, f.name), getattr(after.shading, f.name))
           for f in fields(Shading) if getattr(before.shading, f.name) != getattr(after.shading, f.name)]
    if before.fog.mode != "off" and before.fog.distance != after.fog.distance:
        out.append(("fog.distance", before.fog.distance, after.fog.distance))
    for kind, attr, old, new in (("materials", "shininess", before.materials, after.materials),
                                 ("lights", "spot_exponent", before.lights, after.lights)):
        out += [(f"{kind}[{i}].{attr}", getattr(a, attr), getattr(b, attr))
                for i, (a, b) in enumerate(zip(old, new)) if getattr(a, attr) != getattr(b, attr)]
    return out


# ----------------------------------------------------------------------------- the builder
def _rgb(value, what: str) -> tuple[float, float, float]:
    """An RGB or RGBA parameter (alpha accepted and ignored) as an RGB tuple of finite floats."""
    v = np.asarray(value, dtype=np.float64).ravel()
    if v.size not in (3, 4) or not np.isfinite(v).all():
        raise ValueError(f"{what}: expected 3 or 4 finite numbers (RGB or RGBA), got {value!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


def _number(value, what: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{what}: {value!r} is not finite")
    if x < lo or x > hi:
        raise ValueError(f"{what}: {x:g} is outside [{lo:g}, {hi:g}] (GL_INVALID_VALUE)")
    return x


def _matrix(m, what: str) -> np.ndarray:
    a = np.asarray(m, dtype=np.float64)
    if a.shape != (4, 4) or not np.isfinite(a).all():
        raise ValueError(f"{what}: expected a finite 4x4 matrix, got shape {a.shape}")
    return a


@dataclass(frozen=True)
class GLLight:
    """glLightfv parameters of one light; None means "never set", i.e. the GL default.

    ``position`` is GL_POSITION (x, y, z, w): w = 0 a directional light toward (x, y, z),
    otherwise a positional one at (x, y, z) / w. It and GL_SPOT_DIRECTION are transformed by
    ``modelview``, the modelview matrix current at the glLightfv call (None = identity, i.e.
    eye coordinates: the light moves with the camera; pass the gluLookAt matrix to fix the
    light in the world). Colours are RGB or RGBA (alpha ignored)."""

    position: tuple | None = None  # GL_POSITION, default (0, 0, 1, 0)
    ambient: tuple | None = None  # GL_AMBIENT, default (0, 0, 0, 1)
    diffuse: tuple | None = None  # GL_DIFFUSE, default (1,1,1,1) for GL_LIGHT0, else (0,0,0,1)
    specular: tuple | None = None  # GL_SPECULAR, as GL_DIFFUSE
    spot_direction: tuple | None = None  # GL_SPOT_DIRECTION, default (0, 0, -1)
    spot_exponent: float | None = None  # GL_SPOT_EXPONENT, [0, 128], default 0
    spot_cutoff: float | None = None  # GL_SPOT_CUTOFF, [0, 90] or 180, default 180
    constant_attenuation: float | None = None  # default 1
    linear_attenuation: float | None = None  # default 0
    quadratic_attenuation: float | None = None  # default 0
    modelview: np.ndarray | None = field(default=None, compare=False)
    name: str = ""


@dataclass(frozen=True)
class GLMaterial:
    """glMaterialfv(GL_FRONT_AND_BACK, ...) parameters; None = the GL default."""

    ambient: tuple | None = None  # default (0.2, 0.2, 0.2, 1)
    diffuse: tuple | None = None  # default (0.8, 0.8, 0.8, 1)
    specular: tuple | None = None  # default (0, 0, 0, 1)
    emission: tuple | None = None  # default (0, 0, 0, 1)
    shininess: float | None = None  # [0, 128], default 0
    name: str = "Material"


@dataclass(frozen=True)
class GLLightModel:
    """glLightModel parameters."""

    ambient: tuple | None = None  # GL_LIGHT_MODEL_AMBIENT, default (0.2, 0.2, 0.2, 1)
    local_viewer: bool = False  # GL_LIGHT_MODEL_LOCAL_VIEWER
    two_side: bool = False  # GL_LIGHT_MODEL_TWO_SIDE
    color_control: Literal["single", "separate"] = "single"  # GL_SINGLE_COLOR / GL_SEPARATE_SPECULAR_COLOR


@dataclass(frozen=True)
class GLFog:
    """glFog parameters (the record's presence means glEnable(GL_FOG))."""

    mode: Literal["linear", "exp", "exp2"] | None = None  # GL_FOG_MODE, default GL_EXP
    density: float | None = None  # default 1
    start: float | None = None  # default 0
    end: float | None = None  # default 1
    color: tuple | None = None  # default (0, 0, 0, 0); clamped to [0, 1] as glFogfv does


@dataclass(frozen=True)
class GLProjection:
    """The projection matrix as glFrustum or glOrtho takes it (gluPerspective gives a frustum)."""

    kind: Literal["frustum", "ortho"]
    left: float
    right: float
    bottom: float
    top: float
    near: float
    far: float

    def matrix(self) -> np.ndarray:
        """The 4x4 matrix glFrustum / glOrtho multiply onto the stack (glspec21 2.11.1)."""
        l, r, b, t, n, f = self.left, self.right, self.bottom, self.top, self.near, self.far
        if self.kind == "frustum":
            return np.array([[2 * n / (r - l), 0, (r + l) / (r - l), 0],
                             [0, 2 * n / (t - b), (t + b) / (t - b), 0],
                             [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                             [0, 0, -1, 0]])
        return np.array([[2 / (r - l), 0, 0, -(r + l) / (r - l)],
                         [0, 2 / (t - b), 0, -(t + b) / (t - b)],
                         [0, 0, -2 / (f - n), -(f + n) / (f - n)],
                         [0, 0, 0, 1]])


def frustum(left, right, bottom, top, near, far) -> GLProjection:
    """glFrustum(left, right, bottom, top, near, far)."""
    p = GLProjection("frustum", *(float(x) for x in (left, right, bottom, top, near, far)))
    if not (p.near > 0 and p.far > p.near and p.right != p.left and p.top != p.bottom):
        raise ValueError(f"glFrustum({left}, {right}, {bottom}, {top}, {near}, {far}): needs 0 < near < far, "
                         "left != right, bottom != top (GL_INVALID_VALUE)")
    return p


def ortho(left, right, bottom, top, near, far) -> GLProjection:
    """glOrtho(left, right, bottom, top, near, far). The core clips at clip_start > 0, so near > 0."""
    p = GLProjection("ortho", *(float(x) for x in (left, right, bottom, top, near, far)))
    if not (p.near > 0 and p.far > p.near and p.right != p.left and p.top != p.bottom):
        raise ValueError(f"glOrtho({left}, {right}, {bottom}, {top}, {near}, {far}): this model needs "
                         "0 < near < far (the camera clips at clip_start > 0), left != right, bottom != top")
    return p


def perspective(fovy, aspect, near, far) -> GLProjection:
    """gluPerspective(fovy degrees, aspect, near, far) as the frustum it builds."""
    if not (0 < fovy < 180 and aspect > 0):
        raise ValueError(f"gluPerspective({fovy}, {aspect}, ...): needs 0 < fovy < 180 and aspect > 0")
    top = near * math.tan(math.radians(fovy) / 2)
    return frustum(-top * aspect, top * aspect, -top, top, near, far)


def look_at(eye, center, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """gluLookAt's matrix (eye_from_world): the camera at ``eye`` looking at ``center``.

    The inverse of ``camera.look_at``'s world_from_camera, whose axes are gluLookAt's frame:
    rows s, u, -f, and the translation -R eye."""
    try:
        world_from_eye = camera_mod.look_at(eye, center, up)
    except camera_mod.LookAtError as e:
        name = "center" if e.argument == "target" else e.argument  # gluLookAt's parameter names
        reason = "equals eye" if e.argument == "target" and e.reason.startswith("equals") else e.reason
        raise ValueError(f"gluLookAt: {name} {reason}") from None
    m = np.eye(4)
    m[:3, :3] = world_from_eye[:3, :3].T
    m[:3, 3] = -m[:3, :3] @ world_from_eye[:3, 3]
    return m


@dataclass(frozen=True)
class GLProgram:
    """What a fixed-function program draws: one frame, in OpenGL's terms.

    ``view`` is the modelview matrix (eye_from_world, e.g. ``look_at``) current when the
    meshes are drawn; the meshes are in world coordinates with unit corner normals (as with
    GL_NORMALIZE). ``lights[i]`` is GL_LIGHTi (None = disabled); more than GL_MAX_LIGHTS is
    allowed here (the model sums them all before clamping; real OpenGL needs several passes).
    ``materials[k]`` is the material of faces with ``material_index == k``.
    """

    view: np.ndarray
    projection: GLProjection
    width: int
    height: int
    meshes: tuple[Mesh, ...] = ()
    materials: tuple[GLMaterial, ...] = (GLMaterial(),)
    lights: tuple[GLLight | None, ...] = (GLLight(),)
    light_model: GLLightModel = GLLightModel()
    fog: GLFog | None = None
    shade_model: ShadeModel = "smooth"
    clear_color: tuple = (0.0, 0.0, 0.0)
    cull_face: bool = False  # glEnable(GL_CULL_FACE) with glCullFace(GL_BACK), glFrontFace(GL_CCW)
    name: str = "gl-program"


def material_from_gl(m: GLMaterial, index: int = 0, defaults: str = "opengl") -> Material:
    d = defaults_mod.get(defaults).material
    what = f"materials[{index}]"
    pick = lambda v, key: _rgb(d[key] if v is None else v, f"{what}.{key}")
    shininess = d["shininess"] if m.shininess is None else m.shininess
    return Material(name=m.name, ambient=pick(m.ambient, "ambient"), diffuse=pick(m.diffuse, "diffuse"),
                    specular=pick(m.specular, "specular"), emission=pick(m.emission, "emission"),
                    shininess=_number(shininess, f"{what}.shininess", 0.0, MAX_SHININESS))


def light_from_gl(lt: GLLight, index: int, world_from_eye: np.ndarray, defaults: str = "opengl") -> Light:
    """One GL_LIGHTi as a core light in world space (glspec21 2.14.2 for the transforms)."""
    d = defaults_mod.light_defaults(defaults, index)
    what = f"lights[{index}]"
    num = lambda v, key, lo=0.0, hi=math.inf: _number(d[key] if v is None else v, f"{what}.{key}", lo, hi)
    ambient = _rgb(d["ambient"] if lt.ambient is None else lt.ambient, f"{what}.ambient")
    diffuse = _rgb(d["diffuse"] if lt.diffuse is None else lt.diffuse, f"{what}.diffuse")
    specular = _rgb(d["specular"] if lt.specular is None else lt.specular, f"{what}.specular")
    cutoff = num(lt.spot_cutoff, "spot_cutoff", 0.0, 180.0)
    if not (cutoff <= 90.0 or cutoff == 180.0):
        raise ValueError(f"{what}.spot_cutoff: {cutoff:g} is outside [0, 90] and is not 180 (GL_INVALID_VALUE)")
    exponent = num(lt.spot_exponent, "spot_exponent", 0.0, MAX_SPOT_EXPONENT)
    kc, kl, kq = (num(v, k) for v, k in ((lt.constant_attenuation, "constant_attenuation"),
                                            (lt.linear_attenuation, "linear_attenuation"),
                                            (lt.quadratic_attenuation, "quadratic_attenuation")))
    mv = np.eye(4) if lt.modelview is None else _matrix(lt.modelview, f"{what}.modelview")
    pos = np.asarray(GL_LIGHT_POSITION if lt.position is None else lt.position, dtype=np.float64).ravel()
    if pos.size != 4 or not np.isfinite(pos).all():
        raise ValueError(f"{what}.position: expected 4 finite numbers (x, y, z, w), got {lt.position!r}")
    sdir = np.asarray(GL_SPOT_DIRECTION if lt.spot_direction is None else lt.spot_direction, dtype=np.float64).ravel()
    if sdir.size != 3 or not np.isfinite(sdir).all():
        raise ValueError(f"{what}.spot_direction: expected 3 finite numbers, got {lt.spot_direction!r}")
    p_eye = mv @ pos  # GL_POSITION is transformed by the modelview at the call (eye coordinates)
    s_eye = mv[:3, :3] @ sdir  # GL_SPOT_DIRECTION by its upper-left 3x3
    R = world_from_eye[:3, :3]
    s_world = R @ s_eye
    if cutoff != 180.0 and np.linalg.norm(s_world) == 0:
        raise ValueError(f"{what}.spot_direction: is zero, so the spot cone has no axis")
    name = lt.name or f"GL_LIGHT{index}"
    if p_eye[3] == 0.0:
        to_light = R @ p_eye[:3]
        if np.linalg.norm(to_light) == 0:
            raise ValueError(f"{what}.position: a directional light (w = 0) needs a nonzero direction")
        if cutoff != 180.0:
            # A directional light keeps its spot factor in OpenGL (VP = the light's direction,
            # Mesa ffvertex_prog.c calculate_light_attenuation); it is the same at every vertex,
            # so it folds into the light's colours. Mesa tests cos > cutoff strictly.
            c = float(np.dot(-to_light / np.linalg.norm(to_light), s_world / np.linalg.norm(s_world)))
            spot = c ** exponent if c > math.cos(math.radians(cutoff)) else 0.0
            ambient, diffuse, specular = (tuple(spot * x for x in col) for col in (ambient, diffuse, specular))
        return Light(type="directional", name=name, direction=tuple(-to_light / np.linalg.norm(to_light)),
                     ambient=ambient, diffuse=diffuse, specular=specular)
    position = (world_from_eye @ (p_eye / p_eye[3]))[:3]
    spot = cutoff != 180.0
    return Light(type="spot" if spot else "point", name=name, position=tuple(position),
                 direction=tuple(s_world / np.linalg.norm(s_world)) if spot else (0.0, 0.0, -1.0),
                 ambient=ambient, diffuse=diffuse, specular=specular,
                 constant_attenuation=kc, linear_attenuation=kl, quadratic_attenuation=kq,
                 spot_cutoff=cutoff, spot_exponent=exponent)


def fog_from_gl(f: GLFog | None, defaults: str = "opengl") -> Fog:
    if f is None:
        return Fog(mode="off")
    d = defaults_mod.get(defaults).scene["fog"]
    mode = GL_FOG_MODE if f.mode is None else f.mode
    if mode not in ("linear", "exp", "exp2"):
        raise ValueError(f"fog.mode: {mode!r} is not one of 'linear', 'exp', 'exp2' (GL_INVALID_ENUM)")
    color = _rgb(d["color"] if f.color is None else f.color, "fog.color")
    density = d["density"] if f.density is None else f.density
    return Fog(mode=mode, start=_number(d["start"] if f.start is None else f.start, "fog.start"),
               end=_number(d["end"] if f.end is None else f.end, "fog.end"),
               density=_number(density, "fog.density", 0.0, math.inf),
               color=tuple(min(max(c, 0.0), 1.0) for c in color), distance="depth")


def camera_from_gl(view: np.ndarray, projection: GLProjection, width: int, height: int) -> tuple[Camera, Render]:
    """The core camera whose view plane is exactly the glFrustum / glOrtho window.

    The core fits the sensor horizontally: the half width of the plane at unit distance is
    0.5 sensor_width / lens (Blender's convention), the plane centre is given by shift_x /
    shift_y in units of its width, and a non-square frustum aspect becomes a pixel aspect.
    """
    view = _matrix(view, "view")
    R = view[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError("view: the modelview must be a rigid transform (rotation + translation) so that "
                         "eye-space distances are world distances; put any scale into the mesh")
    if not np.allclose(view[3], [0, 0, 0, 1]):
        raise ValueError("view: the last row of the modelview must be (0, 0, 0, 1)")
    if not (isinstance(width, int) and isinstance(height, int) and width >= 1 and height >= 1):
        raise ValueError(f"viewport {width}x{height}: needs positive integer sizes")
    world_from_eye = np.linalg.inv(view)
    p = projection
    scale = p.near if p.kind == "frustum" else 1.0  # frustum bounds are on the near plane
    l, r, b, t = p.left / scale, p.right / scale, p.bottom / scale, p.top / scale
    if r < l or t < b:
        raise ValueError("projection: left > right or bottom > top mirrors the image; not supported")
    hx, hy = 0.5 * (r - l), 0.5 * (t - b)
    # pixel_aspect_y / pixel_aspect_x = (hy / hx) * (width / height) keeps both extents
    aspect_y = (hy / hx) * (width / height)
    sensor = 36.0
    kw = dict(sensor_width=sensor, sensor_fit="HORIZONTAL", shift_x=0.5 * (l + r) / (2 * hx),
              shift_y=0.5 * (b + t) / (2 * hx), clip_start=p.near, clip_end=p.far)
    if p.kind == "frustum":
        cam = Camera(world_from_camera=world_from_eye, type="perspective", lens=0.5 * sensor / hx, **kw)
    else:
        cam = Camera(world_from_camera=world_from_eye, type="orthographic", ortho_scale=2 * hx, **kw)
    render = Render(resolution_x=width, resolution_y=height, pixel_aspect_x=1.0, pixel_aspect_y=aspect_y)
    return cam, render


def to_scene(program: GLProgram, defaults: str = "opengl", zero_shininess: str = "mesa") -> Scene:
    """The core scene (OpenGL model) that ``program`` draws.

    ``defaults`` fills the parameters the program leaves unset: 'opengl' (the specification,
    what OpenGL does) or 'course' (the slides' defaults, to see what they would change).
    ``zero_shininess``: 'mesa' (Mesa's specular factor for GL_SHININESS 0) or 'spec' (0^0 = 1).
    """
    cam, render = camera_from_gl(program.view, program.projection, program.width, program.height)
    world_from_eye = cam.world_from_camera
    if not program.materials:
        raise ValueError("materials: a program needs at least one material (GLMaterial() is the GL default)")
    materials = tuple(material_from_gl(m, i, defaults) for i, m in enumerate(program.materials))
    for k, mesh in enumerate(program.meshes):
        mi = np.asarray(mesh.material_index)
        if mi.size and (mi.min() < 0 or mi.max() >= len(materials)):
            raise ValueError(f"meshes[{k}].material_index: {int(mi.max())} has no material "
                             f"({len(materials)} given)")
    enabled = [(i, lt, light_from_gl(lt, i, world_from_eye, defaults)) for i, lt in enumerate(program.lights)
               if lt is not None]
    lights = tuple(light for _, _, light in enabled)
    lm = program.light_model
    _check_local_viewer(program.projection.kind == "ortho", lm.local_viewer)
    if lm.color_control not in ("single", "separate"):
        raise ValueError(f"light_model.color_control: {lm.color_control!r} is not 'single' or 'separate'")
    dset = defaults_mod.get(defaults)
    ambient = _rgb(dset.scene["ambient"] if lm.ambient is None else lm.ambient, "light_model.ambient")
    shading = opengl_shading(program.shade_model, lm.local_viewer, lm.two_side, lm.color_control == "separate",
                             program.cull_face, zero_shininess)
    if zero_shininess == "mesa" and any(m.shininess == 0 and any(m.specular) for m in materials):
        for i, lt, light in enabled:
            if light.type == "directional" and lt.spot_cutoff not in (None, 180.0) and any(light.specular):
                # Mesa's zero-shininess program gives (N.L)^(N.L) under this light too; the core's
                # directional lights carry the spot factor in their colours and get 1
                warnings.warn(f"lights[{i}]: a directional light with a spot cut-off and a material with shininess 0: "
                              "Mesa's specular factor (N.L)^(N.L) is not reproduced (the model gives 1)",
                              GLLimitWarning, stacklevel=2)
    background = tuple(min(max(c, 0.0), 1.0) for c in _rgb(program.clear_color, "clear_color"))
    return Scene(camera=cam, render=render, meshes=tuple(program.meshes), materials=materials, lights=lights,
                 ambient=ambient, background=background, fog=fog_from_gl(program.fog, defaults), shading=shading,
                 defaults=dset.name, name=program.name)
