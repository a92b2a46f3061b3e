"""Image textures in the Gouraud and flat node setups (nodes_geometry.texture_colour) against the
core, which lights each Gouraud corner with Ka, Kd, Ke textured at the corner's own UV
(phong_core/shading.py _gouraud_corners) and each flat polygon with them at the mean UV of its
corners (texture.py polygon_uv), in Cycles at the thresholds of the untextured scenes
(test_blender_parity.py); the CLIP cases the Geometry Nodes Image Texture samples otherwise leave
textures out and say so. Scenes: phong_tools.oracles.blender_scenes.texture_scene (a plane
whose UVs run outside [0, 1] and a UV sphere with Blender's seams), as test_blender_textures.py."""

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
    bs.write_test_image(png)
    bs.write_test_image(exr, float_image=True, seed=5)
    return {"png": png, "exr": exr, "missing": d / "moved-away.png"}


CASES = [("png", "Linear", "EXTEND", "sRGB", "Base Color"), ("png", "Linear", "MIRROR", "sRGB", "Base Color"),
         ("png", "Cubic", "REPEAT", "Non-Color", "Base Color"), ("exr", "Cubic", "EXTEND", "Linear Rec.709", "Base Color"),
         ("exr", "Cubic", "CLIP", "Linear Rec.709", "Diffuse"), ("png", "Linear", "REPEAT", "sRGB", "Emission Color"),
         ("missing", "Linear", "REPEAT", "sRGB", "Base Color")]


def _left_out(path, interpolation, extension, space, socket, mode="gouraud") -> bool:
    """True, once the build's note is checked, where this Blender's Geometry Nodes Image Texture
    samples otherwise and the setup leaves the texture out: 8-bit sRGB before 5.3
    (nodes_geometry.SRGB_BYTES_ENCODED; 4.2 and 4.5 decode before interpolating, 0.17 off)."""
    from phong_compare import nodes_geometry

    scene = bs.texture_scene(path, interpolation, extension, space, socket)
    core_scene, _ = extract.extract_scene(scene, shading=mode)
    (tex,) = core_scene.textures
    if nodes_geometry.textures_built(mode, tex):
        return False
    assert tex.srgb_encoded and bpy.app.version < nodes_geometry.SRGB_BYTES_ENCODED
    report = nodes.build_phong_nodes(scene, core_scene, mode=mode)
    nodes.restore_original_materials(scene)
    assert any(f"textures are not built for {mode}" in n and "before Blender 5.3" in n for n in report.notes), report.notes
    print(f"{interpolation} {extension} {space} {socket}: left out and noted in Blender {bpy.app.version_string}")
    return True


@pytest.mark.parametrize("image,interpolation,extension,space,socket", CASES)
def test_gouraud_textured_parity_cycles(images, image, interpolation, extension, space, socket, tmp_path):
    name = f"gouraud_{image}_{interpolation}_{extension}_{space.replace(' ', '')}_{socket.replace(' ', '')}"
    if _left_out(images[image], interpolation, extension, space, socket):
        return
    case = run_case(name, False, "gouraud", "CYCLES", tmp_path,
                    build=lambda: bs.texture_scene(images[image], interpolation, extension, space, socket))
    problems = _check(case, "raw", CYCLES_AS_IS) + _check(case, "explained", CYCLES_EXPLAINED)
    print(f"{name}: {case['raw']['pixels']} px, raw max abs {case['raw']['max_abs']:.2g} ΔE max "
          f"{case['raw']['de_max']:.3g} p99 {case['raw']['de_p99']:.3g}; explained max abs "
          f"{case['explained']['max_abs']:.2g} ΔE max {case['explained']['de_max']:.3g}")
    assert case["core_scene"].has_textures
    assert case["raw"]["pixels"] > 2000
    assert not problems, _save(case, problems)


@pytest.mark.parametrize("extension", ["REPEAT", "MIRROR"])
def test_gouraud_closest_texture_parity_cycles(images, extension, tmp_path):
    """Closest: the explained thresholds, and the raw maximum ones; not the raw p99 ΔE (measured
    0.022 against 0.02: a texel per corner makes steep colour gradients inside the sphere's
    triangles, on which Cycles' sub-pixel sample offset, reproduced in the explained render,
    moves the raw colour more than on untextured faces; the explained p99 is 0.00017)."""
    name = f"gouraud_png_Closest_{extension}"
    if _left_out(images["png"], "Closest", extension, "sRGB", "Base Color"):
        return
    case = run_case(name, False, "gouraud", "CYCLES", tmp_path,
                    build=lambda: bs.texture_scene(images["png"], "Closest", extension))
    raw_limits = {k: v for k, v in CYCLES_AS_IS.items() if k != "de_p99"}
    problems = _check(case, "raw", raw_limits) + _check(case, "explained", CYCLES_EXPLAINED)
    print(f"{name}: raw max abs {case['raw']['max_abs']:.2g} ΔE max {case['raw']['de_max']:.3g} p99 "
          f"{case['raw']['de_p99']:.3g}; explained max abs {case['explained']['max_abs']:.2g} ΔE p99 "
          f"{case['explained']['de_p99']:.3g}")
    assert case["raw"]["pixels"] > 2000
    assert not problems, _save(case, problems)


@pytest.mark.parametrize("image,interpolation,extension,space,socket", [c for c in CASES if c[0] != "missing"])
def test_flat_textured_parity_cycles(images, image, interpolation, extension, space, socket, tmp_path):
    """The explained thresholds, and the raw p99 and coverage ones. Not the raw maxima: on this
    scene a few pixels' centres lie on a polygon boundary, where Cycles' sub-pixel sample offset
    (reproduced in the explained render) picks the neighbouring polygon's flat colour; measured
    raw max abs 0.03 to 0.1 with and without a texture (a missing image's constant magenta: 0.073)."""
    name = f"flat_{image}_{interpolation}_{extension}_{space.replace(' ', '')}_{socket.replace(' ', '')}"
    if _left_out(images[image], interpolation, extension, space, socket, "flat"):
        return
    case = run_case(name, False, "flat", "CYCLES", tmp_path,
                    build=lambda: bs.texture_scene(images[image], interpolation, extension, space, socket))
    raw_limits = {k: CYCLES_AS_IS[k] for k in ("de_p99", "coverage_mismatch")}
    problems = _check(case, "raw", raw_limits) + _check(case, "explained", CYCLES_EXPLAINED)
    print(f"{name}: raw max abs {case['raw']['max_abs']:.2g} p99 {case['raw']['de_p99']:.3g}; explained max abs "
          f"{case['explained']['max_abs']:.2g} ΔE max {case['explained']['de_max']:.3g}")
    assert case["raw"]["pixels"] > 2000
    assert not problems, _save(case, problems)


def test_the_texture_is_what_brings_gouraud_close(images, tmp_path, monkeypatch):
    """The same case with the geometry nodes' textures left out (the factors alone, as before)
    is far from the core: the parity above is the texture's, not the lighting's alone."""
    from phong_compare import nodes_geometry

    monkeypatch.setattr(nodes_geometry, "textures_built", lambda mode, texture: False)
    case = run_case("gouraud_untextured", False, "gouraud", "CYCLES", tmp_path,
                    build=lambda: bs.texture_scene(images["png"], "Linear", "EXTEND", "Non-Color"))
    assert case["explained"]["max_abs"] > 100 * CYCLES_EXPLAINED["max_abs"], case["explained"]


@pytest.mark.parametrize("mode,interpolation,extension", [("gouraud", "Closest", "CLIP"), ("flat", "Linear", "CLIP")])
def test_textures_left_out_are_noted(images, mode, interpolation, extension):
    scene = bs.texture_scene(images["png"], interpolation, extension, "sRGB")
    core_scene, _ = extract.extract_scene(scene, shading=mode)
    report = nodes.build_phong_nodes(scene, core_scene, mode=mode)
    try:
        notes = [n for n in report.notes if "textures are not built" in n]
        assert len(notes) == 1 and "CLIP with Closest or an 8-bit sRGB image" in notes[0] and mode in notes[0], report.notes
        kinds = {nd.bl_idname for g in bpy.data.node_groups if g.get("phong_compare_generated") for nd in g.nodes}
        assert "GeometryNodeImageTexture" not in kinds
    finally:
        nodes.restore_original_materials(scene)
    # built where it is (no CLIP, Non-Color): one Image Texture node per tree, no note
    scene = bs.texture_scene(images["png"], interpolation, "REPEAT", "Non-Color")
    core_scene, _ = extract.extract_scene(scene, shading=mode)
    report = nodes.build_phong_nodes(scene, core_scene, mode=mode)
    try:
        assert not [n for n in report.notes if "textures are not built" in n], report.notes
        trees = [g for g in bpy.data.node_groups if g.get("phong_compare_generated") and g.bl_idname == "GeometryNodeTree"]
        tex = [[t for t in g.nodes if t.bl_idname == "GeometryNodeImageTexture"] for g in trees]
        assert trees and all(len(t) == 1 and t[0].interpolation == interpolation for t in tex)
    finally:
        nodes.restore_original_materials(scene)
