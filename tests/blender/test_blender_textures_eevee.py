"""Image textures in EEVEE: how its GPU samples them, measured, and the core against it.

EEVEE uploads an 8-bit sRGB image as an sRGB texture (SRGB8_A8), whose texels the GPU decodes
before it filters them; Cycles filters the encoded bytes and decodes afterwards. The core samples
either way (phong_core/texture.py ``srgb_decode_first``, ``for_engine``). EEVEE samples Linear and
Cubic images through a mipmapped anisotropic sampler: on Mesa's llvmpipe (this machine's EEVEE)
that is an elliptical Gaussian (EWA) at least a texel wide, which the core does not reproduce
(the extraction's note says so); Closest reads one texel unfiltered, as the core does.

The probe is an orthographic view of a plane whose emission is a 4 x 1 image, 64 pixels a
texel, read along a row; the parity cases are test_blender_textures.py's scenes in EEVEE."""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import texture
from phong_tools.oracles import blender_scenes as bs
from phong_tools.oracles.parity import run_case
from tests.blender.test_blender_parity import EEVEE_AS_IS, _check, _save, beyond_half_ulp

bpy = bs.bpy
extract, nodes, render_setup, precision = bs.pipeline()

pytestmark = [pytest.mark.blender, pytest.mark.slow]

BYTES = np.array([0, 255, 51, 204])  # the probe image's texels, encoded
WIDTH = 256  # pixels of the probe's row: 64 a texel


def _probe(tmp_path, interpolation, space):
    """EEVEE's row (WIDTH,) of the 4 x 1 image's emission, and the texture coordinates u of its
    pixel centres."""
    import OpenImageIO as oiio  # noqa: PLC0415

    path = tmp_path / "probe.png"
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(4, 1, 3, oiio.UINT8))
    out.write_image(np.repeat((BYTES / 255.0).astype(np.float32)[None, :, None], 3, axis=2))
    out.close()
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, 4
    cam = bs.camera(scene, location=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0))
    cam.data.type, cam.data.ortho_scale = "ORTHO", 2.0
    mat = bpy.data.materials.new("Probe")
    mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.interpolation, tex.extension = interpolation, "EXTEND"
    tex.image = bpy.data.images.load(str(path))
    tex.image.colorspace_settings.name = space
    emit, out_node = tree.nodes.new("ShaderNodeEmission"), tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(tex.outputs["Color"], emit.inputs["Color"])
    tree.links.new(emit.outputs[0], out_node.inputs["Surface"])
    bs.plane("Probe", 2.0, (0.0, 0.0, 0.0), mat=mat)
    rgba, _ = render_setup.render_blender(scene, "EEVEE", tmp_path / f"{interpolation}-{space}.exr")
    return rgba[rgba.shape[0] // 2, :, 0].astype(np.float64), (np.arange(WIDTH) + 0.5) / WIDTH


def _core(u, interpolation, srgb, first=False):
    px = np.ones((1, 4, 4))
    px[0, :, :3] = (BYTES / 255.0)[:, None]
    return texture.sample(px, u, np.full_like(u, 0.5), interpolation, "EXTEND", srgb, first)[0]


def test_eevee_decodes_srgb_texels_before_filtering(tmp_path):
    """Where only the texels 0 and 255 are in the filter's footprint (u in [1/8, 3/8]), decoding
    first leaves the sRGB row equal to the Non-Color row (sRGB maps 0 and 1 to themselves);
    decoding after the filter (Cycles' order) would move it by up to 0.33."""
    srgb, u = _probe(tmp_path, "Linear", "sRGB")
    raw, _ = _probe(tmp_path, "Linear", "Non-Color")
    inside = (u > 0.125) & (u < 0.375)
    first = np.abs(srgb - raw)[inside].max()
    after = np.abs(srgb - texture.srgb_to_linear(raw))[inside].max()
    print(f"sRGB against Non-Color, decode first: {first:.3g}; decode after: {after:.3g}")
    assert first < 1e-3 < 0.2 < after


def test_eevee_closest_reads_texels_as_the_core(tmp_path):
    """Closest: one texel, unfiltered, decoded; the core's either order gives the same. Off by
    the GPU's decoding (llvmpipe's cubic, measured 1.3e-3 at byte 204), within one half-float
    step of the render target once that decoding is reproduced (precision.llvmpipe_srgb_decode)."""
    row, u = _probe(tmp_path, "Closest", "sRGB")
    core = _core(u, "Closest", True, first=True)
    assert np.array_equal(core, _core(u, "Closest", True))
    err = np.abs(row - core).max()
    gpu = precision.gpu_name()
    px = np.ones((1, 4, 4))
    px[0, :, :3] = (BYTES / 255.0)[:, None]
    decode = precision.llvmpipe_srgb_decode if gpu == "llvmpipe" else texture.srgb_to_linear
    explained = texture.sample(np.concatenate([decode(px[..., :3]), px[..., 3:]], axis=-1), u, np.full_like(u, 0.5),
                               "Closest", "EXTEND")[0]
    explained = precision.render_target(np.dstack([explained[None]] * 4), "EEVEE")[0, :, 0]
    half_ulp = np.spacing(np.abs(explained).astype(np.float16)).astype(np.float64)
    print(f"Closest ({gpu}): max |EEVEE - core| {err:.3g}; explained {np.abs(row - explained).max():.3g}")
    assert err < 2e-3
    assert (np.abs(row - explained) <= half_ulp + 1e-7).all()
    if gpu == "llvmpipe":  # the driver's decoding is what differs: more than the target's rounding
        assert err > 1e-3


def test_eevee_linear_filter_is_named(tmp_path):
    """Linear: on llvmpipe the anisotropic sampler's EWA Gaussian, not bilinear (measured 0.10
    off at 64 pixels a texel, and a step at each texel centre, where a texel enters the
    footprint); on another GPU, bilinear at this magnification. The extraction's note for EEVEE
    says so."""
    import gpu  # noqa: PLC0415

    row, u = _probe(tmp_path, "Linear", "Non-Color")
    err = np.abs(row - _core(u, "Linear", False)).max()
    step = np.abs(np.diff(row))[31]  # pixels 31 -> 32 cross texel 0's centre: bilinear's slope is 1/64
    renderer = gpu.platform.renderer_get()
    print(f"{renderer}: Linear max |EEVEE - bilinear| {err:.3g}, step at a texel centre {step:.3g}")
    if "llvmpipe" in renderer:
        assert 0.05 < err < 0.15 and step > 0.05
    else:
        assert err < 2e-3
    scene = bs.texture_scene(tmp_path / "probe.png", "Linear")
    _, notes = extract.extract_scene(scene, engine="EEVEE")
    assert any("EWA" in why and "approximation" in why for _, why in notes), notes
    _, notes = extract.extract_scene(scene, engine="CYCLES")
    assert not any("EWA" in why for _, why in notes)


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    d = tmp_path_factory.mktemp("textures")
    png = d / "colours.png"
    bs.write_test_image(png)
    return {"png": png, "missing": d / "moved-away.png"}


# Closest: unfiltered in EEVEE too; a missing image is one magenta pixel (nothing to filter)
CASES = [("png", "Closest", "REPEAT", "sRGB", "Base Color"), ("png", "Closest", "EXTEND", "Non-Color", "Base Color"),
         ("png", "Closest", "MIRROR", "sRGB", "Emission Color"), ("missing", "Linear", "REPEAT", "sRGB", "Base Color")]


@pytest.mark.parametrize("image,interpolation,extension,space,socket", CASES)
def test_textured_parity_eevee(images, image, interpolation, extension, space, socket, tmp_path):
    """Per-pixel Phong in EEVEE at the untextured scenes' thresholds (test_blender_parity.py's
    test_eevee_parity): as is, and every pixel within one half-float step of the explained core."""
    name = f"eevee_{image}_{interpolation}_{extension}_{space.replace(' ', '')}_{socket.replace(' ', '')}"
    case = run_case(name, False, "phong", "EEVEE", tmp_path,
                    build=lambda: bs.texture_scene(images[image], interpolation, extension, space, socket))
    limits = EEVEE_AS_IS
    if space == "sRGB" and image == "png" and precision.gpu_name() == "llvmpipe":
        # llvmpipe decodes sRGB texels 0.2% low (its cubic; test_eevee_closest_reads_texels_as_the_core):
        # raw p99 measured 0.117 (REPEAT, Base Color) against the untextured 0.1; explained: 0 px off
        limits = {**EEVEE_AS_IS, "de_p99": 0.15}
    problems = _check(case, "raw", limits)
    im = case["images"]
    over, diff, both = beyond_half_ulp(im["explained"], im["blender"])
    print(f"{name}: {both} px, raw max abs {case['raw']['max_abs']:.2g} ΔE max {case['raw']['de_max']:.3g} "
          f"p99 {case['raw']['de_p99']:.3g}; beyond one half-float ulp: {int(over.sum())} px")
    if over.any():
        problems.append(f"{int(over.sum())} px beyond one half-float ulp (worst {float(diff[over].max()):.3g})")
    assert case["core_scene"].has_textures and both > 2000
    assert not problems, _save(case, problems)


@pytest.mark.parametrize("space", ["sRGB", "Linear Rec.709"])
def test_eevee_float_image_is_a_half_float_texture(tmp_path, space):
    """A float image in EEVEE: decoded from sRGB by Blender (the exact curve), held as a
    half-float texture (rounded to nearest), read unfiltered with Closest: every pixel within one
    half-float step of the explained core (precision.eevee_textures); Cycles' order for the same
    image (encoded values decoded after the lookup) is the core's for Cycles."""
    exr = tmp_path / "colours.exr"
    bs.write_test_image(exr, float_image=True, seed=5)
    case = run_case(f"eevee_exr_{space}", False, "phong", "EEVEE", tmp_path,
                    build=lambda: bs.texture_scene(exr, "Closest", "REPEAT", space, "Base Color"))
    (tex,) = case["core_scene"].textures
    assert tex.float_image and tex.srgb_encoded == (space == "sRGB") and tex.srgb_decode_first == (space == "sRGB")
    e, b = case["images"]["explained"], case["images"]["blender"]
    over, diff, both = beyond_half_ulp(e, b)
    steps = np.abs(e[..., :3] - b[..., :3]) / np.spacing(np.abs(e[..., :3]).astype(np.float16)).astype(np.float32)
    covered = (e[..., 3] > 0.999) & (b[..., 3] > 0.999)
    worst = float(steps[covered].max())
    print(f"float {space}: raw max abs {case['raw']['max_abs']:.2g} ΔE max {case['raw']['de_max']:.3g} "
          f"p99 {case['raw']['de_p99']:.3g}; beyond one half-float ulp {int(over.sum())} px, worst {worst:.3g} steps")
    assert not _check(case, "raw", EEVEE_AS_IS) and both > 2000
    if space == "sRGB":
        # Blender decodes the float image with OpenColorIO's processor, off the sRGB curve by up to
        # 2.5e-4 relative (measured 1.5476e-3 for 0.02, the curve 1.54799e-3): a texel near a
        # half-float boundary then lands on the next half value (measured 54 px at 2 steps)
        assert worst <= 2.01, _save(case, [f"{worst:.3g} half-float steps"])
    else:
        assert not over.any(), _save(case, [f"{int(over.sum())} px beyond one half-float ulp"])
