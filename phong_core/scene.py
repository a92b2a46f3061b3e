"""Scene records: camera, render settings, meshes, materials, lights, fog, shading options.

Frozen dataclasses; arrays are numpy arrays that callers must not mutate. Every record is in
world space with Blender's axes (right-handed, +Z up); the camera looks along its local -Z
with +Y up, as Blender's and OpenGL's cameras do.

Values here are already complete: filling in defaults (the course's or the OpenGL
specification's, see ``defaults.py``) and validating is the job of ``scenefile.py``.

Every field carries its ``FieldSpec`` (fields.py): kind, default per default set, range, the
light types that have it, its documentation and whether the Blender add-on shows it. That
metadata is the scene schema's one source: the file reader, ``scenefile.validate_scene``,
docs/scene.schema.json and the add-on's properties are all generated from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from .fields import spec

RGB = tuple[float, float, float]
Vec3 = tuple[float, float, float]

LIGHT_TYPES = ("point", "directional", "spot")
FOG_MODES = ("off", "linear", "exp", "exp2")
FOG_DISTANCES = ("depth", "euclidean")
SHADING_MODES = ("flat", "gouraud", "phong")
SPECULAR_MODELS = ("phong", "blinn")
VIEWERS = ("local", "infinite")
INTERPOLATIONS = ("perspective", "screen")
FLAT_CONVENTIONS = ("centroid", "provoking")
FACING_TESTS = ("polygon", "triangle")
ZERO_SHININESS = ("spec", "mesa")
SENSOR_FITS = ("AUTO", "HORIZONTAL", "VERTICAL")
CAMERA_TYPES = ("perspective", "orthographic")
PRECISIONS = ("float32", "float64")
DEFAULT_SETS = ("course", "opengl")
COLOR_SPACES = ("Linear Rec.709", "Linear Rec.2020", "ACEScg", "ACES2065-1", "Linear DCI-P3 D65",
                "Linear CIE-XYZ D65", "Non-Color")


def _gl(course, opengl, other=None):
    """Defaults of the two sets (defaults.py explains where each comes from)."""
    d = {"course": course, "opengl": opengl}
    if other is not None:
        d["opengl:other"] = other
    return d


_BLACK, _WHITE, _GREY = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (0.2, 0.2, 0.2)

MAX_TOON_BANDS = 8
# K = 3 bands at 1/3 and 2/3; the edges past K - 1 are at 1, which no clamped value passes
TOON_EDGES = (1.0 / 3.0, 2.0 / 3.0) + (1.0,) * (MAX_TOON_BANDS - 3)


@dataclass(frozen=True)
class Camera:
    """A Blender camera. ``world_from_camera`` is the camera object's 4x4 world matrix
    (scale is ignored, as Blender ignores it for the view)."""

    world_from_camera: np.ndarray = spec(  # (4, 4) float64
        "matrix", "Blender's camera.matrix_world (looking along its local -Z, +Y up; scale ignored)",
        key="matrix_world")
    type: Literal["perspective", "orthographic"] = spec("choice", "projection", "perspective", choices=CAMERA_TYPES)
    lens: float = spec("number", "focal length, mm (perspective)", 50.0, positive=True)
    ortho_scale: float = spec("number", "width of the view along the fitted axis, scene units (orthographic)",
                              7.0, positive=True)
    sensor_width: float = spec("number", "sensor width, mm", 36.0, positive=True)
    sensor_height: float = spec("number", "sensor height, mm", 24.0, positive=True)
    sensor_fit: Literal["AUTO", "HORIZONTAL", "VERTICAL"] = spec(
        "choice", "AUTO: sensor_width on the larger image axis; HORIZONTAL; VERTICAL (sensor_height)", "AUTO",
        choices=SENSOR_FITS)
    shift_x: float = spec("number", "lens shift in units of the fitted view size, as Blender's shift", 0.0)
    shift_y: float = spec("number", "lens shift in units of the fitted view size, as Blender's shift", 0.0)
    clip_start: float = spec("number", "near plane (view depth), > 0", 0.1, positive=True)
    clip_end: float = spec("number", "far plane (view depth), > clip_start", 1000.0, positive=True)

    @property
    def eye(self) -> np.ndarray:
        return np.asarray(self.world_from_camera, dtype=np.float64)[:3, 3]

    @property
    def world_from_camera_rotation(self) -> np.ndarray:
        """Orthonormal rotation part (columns: camera X, Y, Z axes in world space)."""
        m = np.asarray(self.world_from_camera, dtype=np.float64)[:3, :3]
        # Gram-Schmidt on the columns: removes scale and shear the object may carry.
        x = m[:, 0] / np.linalg.norm(m[:, 0])
        y = m[:, 1] - x * np.dot(x, m[:, 1])
        y /= np.linalg.norm(y)
        z = np.cross(x, y)
        if np.dot(z, m[:, 2]) < 0:  # a mirrored camera matrix: keep the view direction
            z = -z
        return np.stack([x, y, z], axis=1)


MAX_RESOLUTION = 65536


@dataclass(frozen=True)
class Render:
    resolution_x: int = spec("integer", "image width before the percentage", 1920, lo=1, hi=MAX_RESOLUTION)
    resolution_y: int = spec("integer", "image height before the percentage", 1080, lo=1, hi=MAX_RESOLUTION)
    resolution_percentage: int = spec("integer", "the image is resolution * percentage / 100 pixels", 100,
                                      lo=1, hi=10000)
    pixel_aspect_x: float = spec("number", "pixel aspect ratio, x", 1.0, positive=True)
    pixel_aspect_y: float = spec("number", "pixel aspect ratio, y", 1.0, positive=True)

    @property
    def width(self) -> int:
        return max(1, int(self.resolution_x * self.resolution_percentage / 100))

    @property
    def height(self) -> int:
        return max(1, int(self.resolution_y * self.resolution_percentage / 100))


@dataclass(frozen=True)
class Material:
    """The course's material (slide 4.3): coefficients per R, G, B channel."""

    name: str = spec("string", "material name", "Material")
    ambient: RGB = spec("rgb", "Ka, ambient reflection coefficient", _gl(_BLACK, _GREY), ui=True,
                        label="Ambient (Ka)")
    diffuse: RGB = spec("rgb", "Kd, diffuse reflection coefficient", _gl(_WHITE, (0.8, 0.8, 0.8)), ui=True,
                        label="Diffuse (Kd)")
    specular: RGB = spec("rgb", "Ks, specular reflection coefficient", _gl(_WHITE, _BLACK), ui=True,
                         label="Specular (Ks)")
    emission: RGB = spec("rgb", "Ke, emitted colour", _BLACK, ui=True, label="Emission (Ke)")
    shininess: float = spec("number", "n in (cos alpha)^n (GL_SHININESS; OpenGL allows 0 to 128)", 0.0, lo=0.0,
                            ui=True, label="Shininess (n)", soft_max=1000.0)
    # toon (cel) shading, used when Shading.toon is on (lighting.toon_levels)
    toon_bands: int = spec("integer", "K, the bands of toon shading: N.L and the specular factor take the levels "
                                      "0, 1/(K-1), ..., 1", 3, lo=2, hi=MAX_TOON_BANDS, ui=True, label="Toon Bands (K)")
    toon_edges: tuple[float, ...] = spec(
        "numbers", "band edges of toon shading: a value x in [0, 1] (N.L, the specular factor) is in band b, the "
                   "number of the first K - 1 edges below x (x > edge), and becomes b / (K - 1); later edges are "
                   "ignored", TOON_EDGES, lo=0.0, hi=1.0, size=MAX_TOON_BANDS - 1, ui=True, label="Toon Edges")


    # image textures (texture.py): the name of a texture of Scene.textures, or '' for none; where
    # set, the coefficient at a point is the colour above times the texture's colour at its UV
    ambient_texture: str = spec("string", "texture multiplying Ka per point ('' = none)", "")
    diffuse_texture: str = spec("string", "texture multiplying Kd per point ('' = none)", "")
    emission_texture: str = spec("string", "texture multiplying Ke per point ('' = none)", "")

    @property
    def textured(self) -> bool:
        return bool(self.ambient_texture or self.diffuse_texture or self.emission_texture)


TEXTURE_INTERPOLATIONS = ("Closest", "Linear", "Cubic")
TEXTURE_EXTENSIONS = ("REPEAT", "EXTEND", "CLIP", "MIRROR")


@dataclass(frozen=True)
class Texture:
    """An image on a material's colour input, sampled as Blender's Image Texture node samples it
    (texture.py). ``pixels`` (H, W, 4) float: row 0 is the image's bottom row (v = 0); colours
    in the scene's working space, or sRGB-encoded (``srgb_encoded``: decoded after the lookup, or
    pixel by pixel before it with ``srgb_decode_first``)."""

    name: str = spec("string", "texture name (materials name it)")
    pixels: np.ndarray = spec("array", "(H, W, 4) RGBA, row 0 at the bottom", array=("f", (4,), False))
    interpolation: Literal["Closest", "Linear", "Cubic"] = spec(
        "choice", "Blender's Image Texture interpolation: nearest pixel, bilinear, cubic B-spline", "Linear",
        choices=TEXTURE_INTERPOLATIONS)
    extension: Literal["REPEAT", "EXTEND", "CLIP", "MIRROR"] = spec(
        "choice", "outside [0, 1]: wrap, clamp to the edge, black, or mirror", "REPEAT", choices=TEXTURE_EXTENSIONS)
    srgb_encoded: bool = spec("bool", "pixels hold sRGB-encoded values, decoded after interpolation (images in "
                                      "sRGB, 8-bit or float, as Cycles samples them)", False)
    srgb_decode_first: bool = spec("bool", "with srgb_encoded: each pixel decoded before the interpolation instead "
                                           "(a GPU's sRGB texture, as EEVEE samples 8-bit sRGB images)", False)
    float_image: bool = spec("bool", "the image is a float buffer (EXR, HDR, float PNG or TIFF): EEVEE keeps it as a "
                                     "half-float GPU texture, decoded from sRGB by Blender before the upload", False)
    source: str = spec("string", "where the pixels came from (an image file's name, for reports)", "")


_POSITIONAL = ("point", "spot")
_AIMED = ("directional", "spot")


@dataclass(frozen=True)
class Light:
    """A light of the course (slide 4.2) with OpenGL's parameters.

    ``direction`` is the direction the light travels (from the light into the scene), as
    GL_SPOT_DIRECTION and Blender's -Z light axis; for a directional light the vector toward
    the light is ``-direction`` (OpenGL's GL_POSITION (x, y, z, 0) is that vector)."""

    type: Literal["point", "directional", "spot"] = spec("choice", "light type", choices=LIGHT_TYPES)
    name: str = spec("string", "light name", "Light")
    position: Vec3 = spec("vector", "world position (point, spot)", (0.0, 0.0, 0.0), kinds=_POSITIONAL,
                          required_if=_POSITIONAL)
    direction: Vec3 = spec("vector", "direction the light travels (directional, spot)", (0.0, 0.0, -1.0),
                           nonzero=True, kinds=_AIMED, required_if=_AIMED)
    ambient: RGB = spec("rgb", "Isa, ambient intensity of this light", _BLACK, ui=True, label="Ambient (Isa)",
                        soft_max=1.0)
    diffuse: RGB = spec("rgb", "Isd, diffuse intensity", _gl(_WHITE, _WHITE, _BLACK), ui=True,
                        label="Diffuse (Isd)", soft_max=1.0)
    specular: RGB = spec("rgb", "Iss, specular intensity", _gl(_WHITE, _WHITE, _BLACK), ui=True,
                         label="Specular (Iss)", soft_max=1.0)
    constant_attenuation: float = spec("number", "kc in att = 1 / (kc + kl d + kq d^2)", 1.0, lo=0.0,
                                       kinds=_POSITIONAL, ui=True, label="Constant (kc)")
    linear_attenuation: float = spec("number", "kl", 0.0, lo=0.0, kinds=_POSITIONAL, ui=True, label="Linear (kl)")
    quadratic_attenuation: float = spec("number", "kq", 0.0, lo=0.0, kinds=_POSITIONAL, ui=True,
                                        label="Quadratic (kq)")
    spot_cutoff: float = spec("number", "GL_SPOT_CUTOFF, degrees: [0, 90], or 180 for no cone", 180.0,
                              lo=0.0, hi=90.0, also=(180.0,), kinds=("spot",))
    spot_exponent: float = spec("number", "GL_SPOT_EXPONENT ([0, 128] in OpenGL; any value >= 0 here)", 0.0,
                                lo=0.0, kinds=("spot",), ui=True, soft_max=128.0)

    @property
    def positional(self) -> bool:
        return self.type != "directional"


@dataclass(frozen=True)
class Fog:
    mode: Literal["off", "linear", "exp", "exp2"] = spec(
        "choice", "GL_FOG_MODE, or off", "off", choices=FOG_MODES, ui=True, labels=("Off", "Linear", "Exp", "Exp2"))
    start: float = spec("number", "GL_FOG_START (linear)", 0.0, ui=True)
    end: float = spec("number", "GL_FOG_END (linear)", 1.0, ui=True)
    density: float = spec("number", "GL_FOG_DENSITY (exp, exp2)", 1.0, lo=0.0, ui=True)
    color: RGB = spec("rgb", "GL_FOG_COLOR", _BLACK, ui=True)
    # 'depth' = eye-space |z| (what Mesa and most GL implementations use, and Blender's
    # Camera Data "View Z Depth"); 'euclidean' = distance to the eye ("View Distance").
    distance: Literal["depth", "euclidean"] = spec(
        "choice", "z of the fog factor: eye-space |z| (GL, Mesa) or the distance to the eye", "depth",
        choices=FOG_DISTANCES, ui=True, labels=("Depth |z|", "Euclidean"))


@dataclass(frozen=True)
class Shading:
    """How the model is evaluated. The course's choices are the defaults."""

    mode: Literal["flat", "gouraud", "phong"] = spec(
        "choice", "where the equation is evaluated: per face, per corner (colours interpolated), per pixel",
        "phong", choices=SHADING_MODES, ui=True)
    specular: Literal["phong", "blinn"] = spec(
        "choice", "max(R.V, 0)^n (the course) or max(N.H, 0)^n (OpenGL)", "phong", choices=SPECULAR_MODELS,
        ui=True, labels=("Phong (R.V)", "Blinn (N.H)"))
    viewer: Literal["local", "infinite"] = spec(
        "choice", "true direction to the eye, or OpenGL's default infinite viewer", "local", choices=VIEWERS,
        ui=True, labels=("Local Viewer", "Infinite Viewer"))
    interpolation: Literal["perspective", "screen"] = spec(
        "choice", "perspective-correct (OpenGL, Blender) or linear in screen space (the course's scanlines)",
        "perspective", choices=INTERPOLATIONS)
    flat: Literal["centroid", "provoking"] = spec(
        "choice", "flat shading lit at the face centre with the face normal, or at the provoking (last) vertex",
        "centroid", choices=FLAT_CONVENTIONS, ui=True, labels=("Face Centre", "Provoking Vertex"))
    two_sided: bool = spec("bool", "back faces lit with the normal flipped toward the viewer", True, ui=True)
    toon: bool = spec("bool", "toon (cel) shading, the course's NPR remark: N.L and the specular factor quantized "
                              "into each material's bands (toon_bands, toon_edges)", False, ui=True)
    facing: Literal["polygon", "triangle"] = spec(
        "choice", "which plane decides that a face is seen from behind (two-sided flat and Gouraud): the source "
                  "polygon's (Blender's face domain) or each triangle's own (OpenGL's window winding)", "polygon",
        choices=FACING_TESTS)
    backface_culling: bool = spec("bool", "drop faces seen from behind", False)
    # OpenGL fixed-function extras (the course's model leaves them off)
    clamp_vertex_colors: bool = spec(
        "bool", "clamp lit colours to [0, 1] before interpolation, and the final colour after fog "
                "(OpenGL with a fixed-point framebuffer)", False)
    separate_specular: bool = spec("bool", "GL_SEPARATE_SPECULAR_COLOR: clamp the specular sum apart", False)
    zero_shininess: Literal["spec", "mesa"] = spec(
        "choice", "specular factor of a material with shininess 0 where N.L > 0: 'spec' 0^0 = 1 (glspec21 eq. 2.5); "
                  "'mesa' (N.L)^(N.L) under spot and attenuated point lights, 1 under the others (Mesa's "
                  "fixed-function vertex program)", "spec", choices=ZERO_SHININESS)
    attenuation_cutoff: float = spec(
        "number", "skip a positional light whose attenuation is below this (Mesa's shortcut uses 1e-3; 0 = never)",
        0.0, lo=0.0)


@dataclass(frozen=True)
class Mesh:
    """Triangles in world space.

    positions      (V, 3) float64  world-space vertex positions
    triangles      (F, 3) int64    vertex indices, counter-clockwise seen from the front
    corner_normals (F, 3, 3) float64  per-corner shading normals (Blender's corner normals)
    material_index (F,) int64      index into Scene.materials
    polygon_index  (F,) int64      source polygon of each triangle (n-gons), or None
    """

    name: str = spec("string", "mesh name")
    positions: np.ndarray = spec("array", "(V, 3) world-space vertex positions", array=("f", (3,), False))
    triangles: np.ndarray = spec("array", "(F, 3) vertex indices, counter-clockwise seen from the front",
                                 array=("i", (3,), False))
    corner_normals: np.ndarray = spec("array", "(F, 3, 3) shading normal of each corner",
                                      array=("f", (3, 3), True))
    material_index: np.ndarray = spec("array", "(F,) index into materials", array=("i", (), True))
    polygon_index: np.ndarray | None = spec("array", "(F,) source polygon of each triangle (optional)", None,
                                            array=("i", (), True))
    uvs: np.ndarray | None = spec("array", "(F, 3, 2) texture coordinates of each corner (optional)", None,
                                  array=("f", (3, 2), True))
    weighted_normals: bool = spec("bool", "per-pixel Phong blends the corner normals with their lengths as given, "
                                          "then normalizes (a mesh Cycles interpolates in object space: the normals "
                                          "mapped by the inverse transpose, not normalized)", False)

    @property
    def triangle_count(self) -> int:
        return int(self.triangles.shape[0])


@dataclass(frozen=True)
class Scene:
    camera: Camera
    render: Render = field(default_factory=Render)
    meshes: tuple[Mesh, ...] = ()
    materials: tuple[Material, ...] = ()
    lights: tuple[Light, ...] = ()
    textures: tuple[Texture, ...] = ()
    ambient: RGB = spec("rgb", "global ambient light Ia (GL_LIGHT_MODEL_AMBIENT)", _GREY, ui=True,
                        label="Global Ambient", soft_max=1.0)
    background: RGB = spec("rgb", "colour of uncovered pixels (alpha 0 there)", _BLACK)
    fog: Fog = field(default_factory=Fog)
    shading: Shading = field(default_factory=Shading)
    defaults: Literal["course", "opengl"] = spec(
        "choice", "which default set fills fields left out", "course", choices=DEFAULT_SETS, ui=True,
        labels=("Course", "OpenGL"))
    color_space: str = spec("choice", "working space of every colour (Blender's scene setting)",
                            "Linear Rec.709", choices=COLOR_SPACES)
    name: str = spec("string", "scene name", "scene")

    def with_shading(self, **changes) -> "Scene":
        return replace(self, shading=replace(self.shading, **changes))

    @property
    def triangle_count(self) -> int:
        return sum(m.triangle_count for m in self.meshes)

    @property
    def has_textures(self) -> bool:
        """A material samples a texture: per-point coefficients (texture.py), which the numpy
        path evaluates (a backend without textures must leave such a scene to it)."""
        return any(m.textured for m in self.materials)
