"""Image textures: extraction (extract._image_texture, _image_pixels) and the node setup's Image
Texture (nodes_shader.image_texture) against Blender (Cycles), per-pixel Phong.

Images are written here with OpenImageIO (8-bit sRGB PNG, float EXR) and read back by the
extraction with OpenImageIO; each case renders phong_tools.oracles.blender_scenes.texture_scene (a
plane whose UVs run outside [0, 1], so the extension shows, and a UV sphere with Blender's own
seams) with the core and with Blender through the Phong node setup, at the thresholds of the
untextured scenes (test_blender_parity.py)."""

from __future__ import annotations

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs
from phong_tools.oracles.parity import run_case
from tests.blender.test_blender_parity import CYCLES_AS_IS, CYCLES_EXPLAINED, _check, _save

bpy = bs.bpy
extract, nodes, render_setup, precision = bs.pipeline()

pytestmark = pytest.mark.blender


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    d = tmp_path_factory.mktemp("textures")
    png, exr = d / "colours.png", d / "colours.exr"
    return {"png": (png, bs.write_test_image(png)), "exr": (exr, bs.write_test_image(exr, float_image=True, seed=5)),
            "missing": (d / "moved-away.png", None)}


def test_extraction_reads_the_image_as_blender_does(images):
    png, px = images["png"]
    scene = bs.texture_scene(png, "Closest", "EXTEND")
    core_scene, skipped = extract.extract_scene(scene)
    (tex,) = core_scene.textures
    assert tex.srgb_encoded and tex.interpolation == "Closest" and tex.extension == "EXTEND"
    assert np.allclose(tex.pixels[..., :3], px[::-1], atol=1e-7)  # bottom row first, encoded values
    mat = core_scene.materials[0]
    assert mat.diffuse_texture == mat.ambient_texture == tex.name and mat.diffuse == (1.0, 1.0, 1.0)
    assert not any("Base Color" in why and "unlinked" in why for _, why in skipped)
    assert all(m.uvs is not None for m in core_scene.meshes)
    # Non-Color: the same bytes, raw; a float EXR read linear as it is
    scene = bs.texture_scene(png, color_space="Non-Color")
    (raw,) = extract.extract_scene(scene)[0].textures
    assert not raw.srgb_encoded and np.allclose(raw.pixels[..., :3], px[::-1], atol=1e-7)
    exr, fpx = images["exr"]
    (lin,) = extract.extract_scene(bs.texture_scene(exr, color_space="Linear Rec.709"))[0].textures
    assert not lin.srgb_encoded and np.allclose(lin.pixels[..., :3], fpx[::-1], atol=1e-6)
    assert lin.pixels[..., :3].max() > 1.0
    # an sRGB float image: kept encoded, as Cycles keeps it (decoded after the interpolation)
    core_scene, skipped = extract.extract_scene(bs.texture_scene(exr, color_space="sRGB"))
    (enc,) = core_scene.textures
    assert enc.srgb_encoded and enc.float_image and np.allclose(enc.pixels[..., :3], fpx[::-1], atol=1e-6)
    assert not raw.float_image and lin.float_image


def test_a_missing_image_is_magenta_and_noted(images):
    path, _ = images["missing"]
    core_scene, skipped = extract.extract_scene(bs.texture_scene(path))
    (tex,) = core_scene.textures
    assert np.array_equal(tex.pixels, [[[1.0, 0.0, 1.0, 1.0]]])
    assert any("missing" in why and "magenta" in why for _, why in skipped)
    (none,) = extract.extract_scene(bs.texture_scene(None))[0].textures
    assert np.array_equal(none.pixels, [[[1.0, 0.0, 1.0, 1.0]]])


@pytest.mark.parametrize("image", ["missing", "none"])
def test_engines_draw_a_missing_file_magenta_and_only_cycles_an_empty_node(images, image, tmp_path):
    """What the extraction's notes say, measured: an Image Texture on Emission Color whose file
    is missing is magenta in Cycles and EEVEE; one with no image at all is magenta in Cycles and
    black in EEVEE (the cause of a public file's black EEVEE render, docs/real-world.md)."""
    path = images["missing"][0] if image == "missing" else None
    scene = bs.texture_scene(path, socket="Emission Color", width=32, height=24)
    note = [why for _, why in extract.extract_scene(scene)[1] if "magenta" in why]
    assert note and (image == "missing" or "EEVEE draws it black" in note[0]), note
    seen = {}
    for engine in ("CYCLES", "EEVEE"):
        rgba, _, _ = _render_native(scene, engine, tmp_path / f"{engine}.exr")
        cov = rgba[..., 3] >= 0.999
        seen[engine] = rgba[cov][:, :3].mean(axis=0)
    # the lit grey base colour is the same in R, G and B: what the emission adds is R - G (= B - G)
    emitted = {e: (c[0] - c[1], c[2] - c[1]) for e, c in seen.items()}
    assert min(emitted["CYCLES"]) > 0.2, seen
    if image == "missing":
        assert min(emitted["EEVEE"]) > 0.2, seen
    else:
        assert max(map(abs, emitted["EEVEE"])) < 0.01, seen


def _render_native(scene, engine, path):
    from phong_compare import renders  # noqa: PLC0415

    return renders.render_native(scene, engine, path)


CASES = [("png", "Closest", "REPEAT", "sRGB", "Base Color"), ("png", "Linear", "EXTEND", "sRGB", "Base Color"),
         ("png", "Cubic", "CLIP", "sRGB", "Base Color"), ("png", "Linear", "MIRROR", "sRGB", "Base Color"),
         ("png", "Cubic", "REPEAT", "Non-Color", "Base Color"), ("exr", "Linear", "REPEAT", "Linear Rec.709", "Base Color"),
         ("exr", "Cubic", "EXTEND", "Linear Rec.709", "Base Color"), ("exr", "Linear", "REPEAT", "sRGB", "Base Color"),
         ("exr", "Cubic", "MIRROR", "sRGB", "Emission Color"), ("png", "Linear", "REPEAT", "sRGB", "Emission Color"),
         ("png", "Closest", "CLIP", "sRGB", "Diffuse"), ("missing", "Linear", "REPEAT", "sRGB", "Base Color")]


@pytest.mark.parametrize("image,interpolation,extension,space,socket", CASES)
def test_textured_parity_cycles(images, image, interpolation, extension, space, socket, tmp_path):
    path, _ = images[image]
    name = f"{image}_{interpolation}_{extension}_{space.replace(' ', '')}_{socket.replace(' ', '')}"
    case = run_case(name, False, "phong", "CYCLES", tmp_path,
                    build=lambda: bs.texture_scene(path, interpolation, extension, space, socket))
    raw = CYCLES_AS_IS
    if image == "exr" and space == "sRGB":
        # the float image in sRGB decodes to colours up to 2.5 with steep texel-to-texel steps, on
        # which Cycles' 2^-11 px sample offset (reproduced in the explained render) moves the raw
        # colour more: measured raw ΔE max 0.181, p99 0.0248 (Linear REPEAT); explained 8.5e-6 max abs
        raw = {**CYCLES_AS_IS, "de_max": 0.25, "de_p99": 0.03}
    problems = _check(case, "raw", raw) + _check(case, "explained", CYCLES_EXPLAINED)
    print(f"{name}: {case['raw']['pixels']} px, raw max abs {case['raw']['max_abs']:.2g} ΔE max "
          f"{case['raw']['de_max']:.3g} p99 {case['raw']['de_p99']:.3g}; explained max abs "
          f"{case['explained']['max_abs']:.2g} ΔE max {case['explained']['de_max']:.3g}")
    assert case["core_scene"].has_textures
    assert case["raw"]["pixels"] > 2000
    assert not problems, _save(case, problems)
