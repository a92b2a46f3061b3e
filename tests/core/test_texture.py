"""Image textures in the core (phong_core/texture.py): every interpolation and extension against
closed forms computed here (bilinear by hand, the cubic B-spline as the sum of its piecewise
kernel over every pixel), perspective-correct UVs against an analytic ray-plane intersection, UV
seams under Gouraud, the scene file's textures and UVs, and bad texture references."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import phong_core as pc
from phong_core import texture as tx
from phong_core.scene import Camera, Light, Material, Mesh, Render, Scene, Texture
from phong_core.scenefile import SceneError, load_scene, look_at_matrix, save_scene, validate_scene

RNG = np.random.default_rng(7)
IMG = np.concatenate([RNG.random((5, 4, 3)), np.ones((5, 4, 1))], axis=2)  # H 5, W 4, row 0 = bottom


def _pixel(i, j, extension="REPEAT", img=IMG):
    """Pixel (column i, row j) with the extension's rule for indices off the image."""
    H, W = img.shape[:2]
    if extension == "REPEAT":
        return img[j % H, i % W, :3]
    if extension == "EXTEND":
        return img[min(max(j, 0), H - 1), min(max(i, 0), W - 1), :3]
    if extension == "MIRROR":
        def m(k, n):
            k %= 2 * n
            return k if k < n else 2 * n - 1 - k
        return img[m(j, H), m(i, W), :3]
    return img[j, i, :3] if 0 <= i < W and 0 <= j < H else np.zeros(3)  # CLIP


def _bilinear(u, v, extension):
    H, W = IMG.shape[:2]
    x, y = u * W - 0.5, v * H - 0.5
    i, j = math.floor(x), math.floor(y)
    a, b = x - i, y - j
    out = ((1 - a) * (1 - b) * _pixel(i, j, extension) + a * (1 - b) * _pixel(i + 1, j, extension)
           + (1 - a) * b * _pixel(i, j + 1, extension) + a * b * _pixel(i + 1, j + 1, extension))
    return out  # CLIP: the taps beyond the edge read 0, no cut at [0, 1] (Cycles)


def _bspline(t):
    t = abs(t)
    return 2 / 3 - t * t + t ** 3 / 2 if t < 1 else (2 - t) ** 3 / 6 if t < 2 else 0.0


def _cubic(u, v, extension):
    """sum over pixels of B3(x - i) B3(y - j) p(i, j): the kernel at every pixel in reach."""
    H, W = IMG.shape[:2]
    x, y = u * W - 0.5, v * H - 0.5
    out = np.zeros(3)
    for i in range(math.floor(x) - 3, math.floor(x) + 4):
        for j in range(math.floor(y) - 3, math.floor(y) + 4):
            out += _bspline(x - i) * _bspline(y - j) * _pixel(i, j, extension)
    return out


def _closest(u, v, extension):
    H, W = IMG.shape[:2]
    return _pixel(math.floor(u * W), math.floor(v * H), extension)


UVS = np.array([(0.1, 0.2), (0.5, 0.5), (0.93, 0.07), (0.0, 1.0), (1.0, 0.0), (-0.3, 0.4), (1.37, -0.61),
                (2.05, 1.5), (0.125, 0.1), (0.999, 0.999)])
EXPECTED = {"Closest": _closest, "Linear": _bilinear, "Cubic": _cubic}


@pytest.mark.parametrize("interpolation", tx.INTERPOLATIONS)
@pytest.mark.parametrize("extension", tx.EXTENSIONS)
def test_sampling_matches_the_closed_forms(interpolation, extension):
    got = tx.sample(IMG, UVS[:, 0], UVS[:, 1], interpolation, extension)
    want = np.array([EXPECTED[interpolation](u, v, extension) for u, v in UVS]).T
    assert np.allclose(got, want, atol=1e-12)


def test_linear_at_pixel_centres_is_the_pixel_and_cubic_smooths():
    H, W = IMG.shape[:2]
    u, v = (np.array([1, 2]) + 0.5) / W, (np.array([2, 3]) + 0.5) / H
    assert np.allclose(tx.sample(IMG, u, v, "Linear", "EXTEND").T, IMG[[2, 3], [1, 2], :3])
    # the B-spline is approximating: at a pixel centre 2/3 of the pixel and 1/6 of each neighbour per axis
    c = tx.sample(IMG, u[:1], v[:1], "Cubic", "REPEAT")[:, 0]
    w = np.array([1 / 6, 2 / 3, 1 / 6])
    want = sum(w[a] * w[b] * IMG[2 - 1 + b, 1 - 1 + a, :3] for a in range(3) for b in range(3))
    assert np.allclose(c, want)


def test_clip_fades_to_black_beyond_the_edge():
    """CLIP: Linear at u = 0 (half a pixel beyond the first centre) is half the edge pixel; just
    outside [0, 1] it is not yet 0 (Cycles reads 0 for taps beyond the edge, no cut)."""
    H, W = IMG.shape[:2]
    v = np.array([(2 + 0.5) / H])
    at_edge = tx.sample(IMG, np.array([0.0]), v, "Linear", "CLIP")[:, 0]
    assert np.allclose(at_edge, 0.5 * IMG[2, 0, :3])
    outside = tx.sample(IMG, np.array([-0.05]), v, "Linear", "CLIP")[:, 0]
    assert np.allclose(outside, (0.5 - 0.05 * W) * IMG[2, 0, :3])
    assert np.all(tx.sample(IMG, np.array([-0.4]), v, "Cubic", "CLIP") == 0.0)  # 1.6 pixels beyond the edge
    assert np.all(tx.sample(IMG, np.array([-0.01]), v, "Closest", "CLIP") == 0.0)


def test_srgb_encoded_pixels_are_decoded_after_interpolation():
    enc = np.zeros((1, 2, 4))
    enc[0, 1, :3] = 1.0
    got = tx.sample(enc, np.array([0.5]), np.array([0.5]), "Linear", "EXTEND", srgb_encoded=True)[:, 0]
    assert np.allclose(got, ((0.5 + 0.055) / 1.055) ** 2.4)  # the sRGB curve at the encoded mean 0.5


# ----------------------------------------------------------------------------- rendered
def _quad_scene(texture, eye=(1.3, -3.0, 0.9), uvs=None, mode="phong"):
    P = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], float)
    T = np.array([[0, 1, 2], [0, 2, 3]])
    N = np.tile(np.array([0.0, -1.0, 0.0]), (2, 3, 1))
    if uvs is None:
        corner_uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * 2.0 - 0.5  # -0.5 .. 1.5: extensions
        uvs = corner_uv[T]
    mat = Material(name="m", ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0), emission=(0.5, 1.0, 2.0),
                   emission_texture=texture.name)
    cam = Camera(world_from_camera=look_at_matrix(eye, (0, 0, 0)), lens=35)
    scene = Scene(camera=cam, render=Render(64, 48), materials=(mat,), lights=(), textures=(texture,),
                  meshes=(Mesh(name="q", positions=P, triangles=T, corner_normals=N, material_index=np.zeros(2, int),
                               uvs=uvs),), ambient=(0, 0, 0))
    return validate_scene(scene)


@pytest.mark.parametrize("interpolation", tx.INTERPOLATIONS)
def test_textures_are_perspective_correct(interpolation):
    """Emission texture, no light: each pixel is Ke x texture(uv), uv from the pixel's ray meeting
    the quad's plane y = 0 (computed here from the camera's rays)."""
    from phong_core.camera import CameraModel

    scene = _quad_scene(Texture(name="t", pixels=IMG, interpolation=interpolation, extension="MIRROR"))
    img = pc.render(scene).rgba
    cam = CameraModel.from_scene(scene.camera, scene.render)
    py, px = np.mgrid[0:48, 0:64] + 0.5
    _, d = cam.rays_from_raster(px.ravel(), py.ravel(), np.float64)
    t = -cam.eye[1] / d[1]
    hit = cam.eye[:, None] + d * t
    inside = (np.abs(hit[0]) < 0.98) & (np.abs(hit[2]) < 0.98)
    u, v = (hit[0] + 1) - 0.5, (hit[2] + 1) - 0.5  # the corner UVs' affine map on the quad
    want = np.array([EXPECTED[interpolation](a, b, "MIRROR") for a, b in zip(u[inside], v[inside])]) * [0.5, 1.0, 2.0]
    got = img.reshape(-1, 4)[inside, :3]
    assert inside.sum() > 500
    assert np.abs(got - want).max() < 2e-5  # float32 shading


def test_uv_seam_keeps_each_faces_own_texel_under_gouraud():
    """Two triangles share their diagonal's vertices but map them to other texels: Gouraud lights
    each corner with its own face's UV, so the faces do not bleed into each other."""
    two = np.zeros((1, 2, 4))
    two[0, 0, :3], two[0, 1, :3] = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    red, blue = (0.25, 0.5), (0.75, 0.5)
    uvs = np.array([[red, red, red], [blue, blue, blue]])
    scene = _quad_scene(Texture(name="t", pixels=two, interpolation="Closest"), eye=(0.0, -3.0, 0.0), uvs=uvs)
    for mode in ("gouraud", "phong", "flat"):
        img = pc.render(scene, shading=mode).rgba
        below, above = img[34, 40, :3], img[14, 24, :3]  # one pixel in each triangle
        assert np.allclose(below, (0.5, 0.0, 0.0)) and np.allclose(above, (0.0, 0.0, 2.0)), mode


def test_scene_file_keeps_textures_and_uvs(tmp_path):
    scene = _quad_scene(Texture(name="t", pixels=IMG, interpolation="Cubic", extension="CLIP", source="img.png"))
    save_scene(scene, tmp_path / "s")
    back = load_scene(tmp_path / "s.json")
    assert back.textures[0].interpolation == "Cubic" and back.textures[0].extension == "CLIP"
    assert np.array_equal(back.textures[0].pixels, IMG.astype(np.float32).astype(np.float64))
    assert np.array_equal(back.meshes[0].uvs, scene.meshes[0].uvs)
    assert back.has_textures and not pc.Scene(camera=scene.camera).has_textures
    assert np.array_equal(pc.render(back).rgba, pc.render(validate_scene(back)).rgba)


def test_a_material_naming_no_texture_is_refused():
    scene = _quad_scene(Texture(name="t", pixels=IMG))
    from dataclasses import replace

    bad = replace(scene, materials=(replace(scene.materials[0], diffuse_texture="nope"),))
    with pytest.raises(SceneError, match=r"materials\[0\]\.diffuse_texture: names no texture"):
        validate_scene(bad)
    twice = replace(scene, textures=scene.textures * 2)
    with pytest.raises(SceneError, match=r"textures\[1\]\.name"):
        validate_scene(twice)


def test_compiled_backend_leaves_textured_scenes_to_the_reference_and_says_so():
    """The numba kernels sample no textures: a textured scene asked of them is rendered by the
    numpy path (the same image as the reference, not an untextured one) and the stats say why."""
    pytest.importorskip("numba", reason="numba is in the locked environment")
    from phong_core import jit

    if not jit.available():
        pytest.fail("numba is locked but does not load")
    scene = _quad_scene(Texture(name="t", pixels=IMG, interpolation="Linear", extension="REPEAT"))
    ref = pc.render(scene)
    got = pc.render(scene, backend="numba")
    assert np.array_equal(got.rgba, ref.rgba)
    assert got.stats["backend"] == "numpy" and "textured" in got.stats["backend_note"]


def test_flat_samples_the_polygons_mean_uv():
    """A quad that is one polygon (polygon_index 0 for both triangles): flat shading lights it at
    the polygon's centre, so it samples the mean UV of its four corners, one colour for the
    polygon (Blender's face domain averages a corner attribute so), not each triangle's own mean."""
    from dataclasses import replace

    two = np.zeros((1, 2, 4))
    two[0, 0, :3], two[0, 1, :3] = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)  # u < 1/2 red, u >= 1/2 blue
    corner_uv = np.array([[0.0, 0.5], [1.0, 0.5], [1.0, 0.5], [0.4, 0.5]])
    T = np.array([[0, 1, 2], [0, 2, 3]])
    # the polygon's mean u: (0 + 1 + 1 + 0.4) / 4 = 0.6, blue; the second triangle's alone 0.467, red
    assert corner_uv[:, 0].mean() > 0.5 > corner_uv[T[1], 0].mean()
    scene = _quad_scene(Texture(name="t", pixels=two, interpolation="Closest"), eye=(0.0, -3.0, 0.0), uvs=corner_uv[T])
    quad = validate_scene(replace(scene, meshes=(replace(scene.meshes[0], polygon_index=np.zeros(2, dtype=np.int64)),)))
    img = pc.render(quad, shading="flat").rgba
    below, above = img[34, 40, :3], img[14, 24, :3]  # one pixel in each triangle
    assert np.allclose(below, (0.0, 0.0, 2.0)) and np.allclose(above, (0.0, 0.0, 2.0))
    # two separate triangles: each its own mean UV
    img = pc.render(scene, shading="flat").rgba
    assert np.allclose(img[34, 40, :3], (0.0, 0.0, 2.0)) and np.allclose(img[14, 24, :3], (0.5, 0.0, 0.0))


# ----------------------------------------------------------------------------- engines' sRGB order
def test_srgb_decode_first_interpolates_the_decoded_texels():
    """EEVEE's order (a GPU sRGB texture): each texel decoded, then interpolated."""
    enc = np.zeros((1, 2, 4))
    enc[0, 0, :3], enc[0, 1, :3] = 0.2, 0.8
    u, v = np.array([0.5, 0.375]), np.array([0.5, 0.5])  # halfway between the centres; a quarter of the way
    got = tx.sample(enc, u, v, "Linear", "EXTEND", srgb_encoded=True, srgb_decode_first=True)[0]
    dec = [((c + 0.055) / 1.055) ** 2.4 for c in (0.2, 0.8)]
    assert np.allclose(got, [0.5 * dec[0] + 0.5 * dec[1], 0.75 * dec[0] + 0.25 * dec[1]])
    after = tx.sample(enc, u, v, "Linear", "EXTEND", srgb_encoded=True)[0]
    assert abs(after[0] - ((0.5 + 0.055) / 1.055) ** 2.4) < 1e-12 and abs(after[0] - got[0]) > 0.05
    # Closest reads one texel: the order does not matter
    assert np.array_equal(tx.sample(enc, u, v, "Closest", "EXTEND", True, True), tx.sample(enc, u, v, "Closest", "EXTEND", True))


def test_for_engine_sets_the_order_of_srgb_textures_only():
    srgb = Texture(name="s", pixels=IMG, srgb_encoded=True)
    lin = Texture(name="l", pixels=IMG)
    scene = _quad_scene(srgb)
    scene = dataclasses.replace(scene, textures=(srgb, lin))
    eevee = tx.for_engine(scene, "eevee")
    assert [t.srgb_decode_first for t in eevee.textures] == [True, False]
    assert tx.for_engine(scene, "cycles") is scene and tx.for_engine(scene, "EEVEE", shader_textures=False) is scene
    assert tx.for_engine(eevee, "cycles").textures[0].srgb_decode_first is False
    assert tx.gpu_decoded(scene) and not tx.gpu_decoded(_quad_scene(lin))
    assert not tx.gpu_decoded(_quad_scene(Texture(name="c", pixels=IMG, srgb_encoded=True, interpolation="Closest")))


def test_eevee_order_renders_as_a_texture_decoded_beforehand(tmp_path):
    """A second way to the same image: the texels decoded here and sampled as linear values."""
    enc = np.clip(IMG, 0.0, 1.0)
    scene = tx.for_engine(_quad_scene(Texture(name="t", pixels=enc, interpolation="Cubic", srgb_encoded=True)), "eevee")
    dec = enc.copy()
    dec[..., :3] = tx.srgb_to_linear(enc[..., :3])
    ref = _quad_scene(Texture(name="t", pixels=dec, interpolation="Cubic"))
    got, want = pc.render(scene).rgba, pc.render(ref).rgba
    assert np.abs(got - want).max() < 1e-6
    cycles = _quad_scene(Texture(name="t", pixels=enc, interpolation="Cubic", srgb_encoded=True))
    assert np.abs(got - pc.render(cycles).rgba).max() > 1e-3
    save_scene(scene, tmp_path / "s")
    assert load_scene(tmp_path / "s.json").textures[0].srgb_decode_first
