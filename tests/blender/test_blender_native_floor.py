"""EEVEE's isolating configuration renders one image: the native runs' noise floor without a
second render.

The batch's native runs measure Blender's own noise with a second render of another seed
(phong_tools/batch/native.py, noise_floor). EEVEE has no seed: the second render had the same
settings as the first, so the batch renders it once in the isolating configuration and reports
the floor as 0 by construction. That holds only if EEVEE renders the same pixels every time;
this test renders bundled scenes (lights of every kind, specular materials, fog, toon, many
objects) and a scene with what could make a rasterizer's output vary between renders (shadow
maps kept, a textured material, an area light) twice each and requires the two images to be
bitwise equal. The control: Cycles' two seeds of the same file as saved do differ, so the test
can tell two renders apart."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs

bpy = bs.bpy
from phong_compare import renders  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = ("13_light_spot", "16_coloured_lights", "20_fog_exp2", "29_plain_principled", "30_plain_sun_spot",
           "33_toon_shading", "34_fog_many_objects")


def _small(sc, w=64, h=36):
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = w, h, 100


def _twice(sc, engine, tmp_path, **kw):
    a, _, _ = renders.render_native(sc, engine, tmp_path / "a.exr", **kw)
    b, _, _ = renders.render_native(sc, engine, tmp_path / "b.exr", **kw)
    return a, b


@pytest.mark.parametrize("name", BUNDLED)
def test_eevee_isolating_renders_are_one_image(name, tmp_path):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_scenes" / f"{name}.blend"), load_ui=False)
    sc = bpy.context.scene
    _small(sc)
    a, b = _twice(sc, "EEVEE", tmp_path)
    assert (a[..., 3] > 0.5).sum() > 200, name  # something rendered
    assert a[..., :3].max() > 0.02, name  # and lit
    assert np.array_equal(a, b), (name, float(np.abs(a - b).max()))


def _hard_scene(tmp_path):
    """A textured sphere on a ground, a spot, a sun and an area light, shadows on."""
    sc = bs.reset()
    _small(sc, 80, 45)
    bs.camera(sc, location=(0.0, -6.0, 2.5), target=(0.0, 0.0, 0.3))
    img = bpy.data.images.new("Checker", 16, 16)
    px = np.indices((16, 16)).sum(axis=0) % 2
    rgba = np.stack([px, 1 - px, 0.5 + 0 * px, 1 + 0 * px], axis=-1).astype(np.float32)
    img.pixels.foreach_set(rgba.ravel())
    mat = bs.material("Textured", base_colour=(0.8, 0.8, 0.8))
    tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
    tex.image = img
    mat.node_tree.links.new(tex.outputs["Color"], mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"])
    bs.uv_sphere(mat=mat)
    bs.plane(mat=bs.material("Grey", base_colour=(0.6, 0.6, 0.6)))
    bs.light(sc, "spot", name="Spot", location=(2.0, -2.0, 4.0), energy=500.0)
    bs.light(sc, "directional", name="Sun", location=(-2, -1, 5), energy=2.0)
    bs.light(sc, "area", name="Panel", location=(-2.0, -2.0, 3.0), energy=200.0, size=1.0)
    return sc


def test_eevee_one_image_with_shadows_textures_and_an_area_light(tmp_path):
    sc = _hard_scene(tmp_path)
    for shadows in (False, True):
        a, b = _twice(sc, "EEVEE", tmp_path, shadows=shadows)
        assert a[..., :3].max() > 0.02
        assert np.array_equal(a, b), (shadows, float(np.abs(a - b).max()))


def test_control_cycles_seeds_differ_as_saved(tmp_path):
    """The same comparison tells two renders apart: Cycles' file-as-saved renders (soft lights,
    bounces, several samples) with seeds 0 and 1 are not equal."""
    sc = _hard_scene(tmp_path)
    sc.cycles.samples = 4
    a, _, _ = renders.render_native(sc, "CYCLES", tmp_path / "a.exr", as_is=True, seed=0)
    b, _, _ = renders.render_native(sc, "CYCLES", tmp_path / "b.exr", as_is=True, seed=1)
    assert not np.array_equal(a, b)
