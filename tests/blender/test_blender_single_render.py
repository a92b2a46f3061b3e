"""Every shading mode from one render (pipeline.mode_setup / render_modes, nodes_aov.py) against
today's separate renders (one node setup and one render per mode, pipeline.render_phong) and the
separate surface-id render (pipeline.surface_ids), on every bundled scene (blend_scenes/).

Bound: Cycles at one sample with the deterministic settings evaluates the same node graphs at the
same rays, so every pixel must be equal bit for bit (0 difference, coverage included), and the
surface ids equal. EEVEE writes its combined pass at half precision and its AOVs at float, so an
AOV's colour may differ from a separate render's combined pass by the half-float rounding of the
value (2^-11 relative, 1e-4 absolute below 2^-14: half-float spacing); coverage and surface ids
equal. EEVEE renders cost seconds each (a fixed cost per render, whatever the size), so EEVEE runs
on scenes that cover its cases (fog, toon bands, the split specular colour, Gouraud's missed
highlight); Cycles on all of them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

bpy = bs.bpy
ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted(p.stem for p in (ROOT / "blend_scenes").glob("*.blend"))
EEVEE_SCENES = ("09_gouraud_missed_highlight", "18_fog_linear", "33_toon_shading")
SIZE = (64, 36)
MODES = ("flat", "gouraud", "phong")

pytestmark = pytest.mark.blender


def _pipeline():
    from phong_compare import pipeline  # noqa: PLC0415
    return pipeline


def _separate_and_single(name, engine, tmp_path, edit=None):
    pipeline = _pipeline()
    bl_scene = pipeline.open_blend(ROOT / "blend_scenes" / f"{name}.blend")
    if edit is not None:
        edit(bl_scene)
    pipeline.localize(bl_scene)
    pipeline.set_size(bl_scene, SIZE)
    core_scene, _ = pipeline.extract(bl_scene)
    separate = {m: pipeline.render_phong(bl_scene, core_scene, m, engine, tmp_path / f"{m}.exr")[0] for m in MODES}
    ids, objects = pipeline.surface_ids(bl_scene, core_scene, engine, tmp_path / "surface.exr")
    with pipeline.mode_setup(bl_scene, core_scene, MODES, surface=True) as setup:
        assert setup.errors == {} and setup.primary == "phong" and sorted(setup.aov.modes) == ["flat", "gouraud"]
        single = pipeline.render_modes(bl_scene, setup, engine, tmp_path / "modes.exr")
    # the setup is gone again: no generated data, no AOV left on the view layer
    assert not pipeline.nodes_active(bl_scene)
    assert not [a.name for layer in bl_scene.view_layers for a in layer.aovs if a.name.startswith("phong_compare_")]
    return separate, (ids, objects), single


def _check(name, engine, separate, surface, single, tol):
    for m in MODES:
        a, b = separate[m], single.images[m]
        assert a.shape == b.shape == (SIZE[1], SIZE[0], 4), (m, a.shape, b.shape)
        np.testing.assert_array_equal(a[..., 3], b[..., 3], err_msg=f"{name} {engine} {m}: coverage")
        diff = np.abs(a[..., :3].astype(np.float64) - b[..., :3])
        bound = tol(np.abs(a[..., :3].astype(np.float64)))
        if not (diff <= bound).all():
            save_failure(f"single_render_{name}_{engine}_{m}", b, a)
            raise AssertionError(f"{name} {engine} {m}: single render differs by up to {diff.max():.3g} "
                                 f"at {np.argwhere(diff > bound)[:3].tolist()}")
    ids, objects = surface
    assert single.surface is not None
    assert single.surface[1] == objects
    np.testing.assert_array_equal(single.surface[0], ids, err_msg=f"{name} {engine}: surface ids")


@pytest.mark.parametrize("name", SCENES)
def test_cycles_single_render_is_bitwise_the_separate_renders(name, tmp_path):
    separate, surface, single = _separate_and_single(name, "CYCLES", tmp_path)
    _check(name, "CYCLES", separate, surface, single, lambda v: np.zeros_like(v))


@pytest.mark.parametrize("name", EEVEE_SCENES)
def test_eevee_single_render_is_the_separate_renders_to_half_float(name, tmp_path):
    separate, surface, single = _separate_and_single(name, "EEVEE", tmp_path)
    _check(name, "EEVEE", separate, surface, single, lambda v: np.maximum(v * 2.0 ** -11, 2.0 ** -24) * 1.0001)


def test_a_file_saved_with_osl_gives_every_mode_and_the_surface_ids(tmp_path):
    """A public file saved with Cycles' Open Shading Language on gave zeros for every AOV (the
    further modes and the surface ids: Cycles writes no AOVs under OSL) and so a parity run far
    apart. The deterministic settings shade with SVM: the single render is again bitwise the
    separate renders, and the file's own choice is back afterwards."""
    def osl_on(bl_scene):
        bl_scene.cycles.shading_system = True

    separate, surface, single = _separate_and_single("07_shading_spheres", "CYCLES", tmp_path, osl_on)
    assert bpy.context.scene.cycles.shading_system is True
    assert (surface[0][..., 0] > 0).any()  # the separate surface-id render has surfaces
    _check("07_shading_spheres", "CYCLES", separate, surface, single, lambda v: np.zeros_like(v))


def test_a_black_material_keeps_its_coverage_in_the_single_render(tmp_path):
    """A public calibration plate's black squares (a material whose Ka, Kd, Ks and Ke come out
    0): Cycles drops an Emission of constant black, and with the AOV Outputs of the single
    render in the material the surface wrote alpha 0 there, 19% of the picture left the
    coverage (parity 8.85 ΔE2000 mean). The setup's Emission takes a zero Cycles cannot fold:
    the single render is again bitwise the separate renders, coverage included."""
    from phong_compare import schema  # noqa: PLC0415

    def black(bl_scene):
        phong = schema.stored(bpy.data.materials["Red"])
        for k in ("ambient", "diffuse", "specular", "emission"):
            phong[k] = (0.0, 0.0, 0.0)

    separate, surface, single = _separate_and_single("07_shading_spheres", "CYCLES", tmp_path, black)
    covered = separate["phong"][..., 3] > 0.5
    assert covered.sum() > 100 and not separate["phong"][covered, :3].any()
    _check("07_shading_spheres", "CYCLES", separate, surface, single, lambda v: np.zeros_like(v))


def test_an_aov_left_empty_by_the_render_is_an_error_naming_it(tmp_path):
    """Where the combined pass has surfaces and an AOV's alpha is zero everywhere, the render
    wrote nothing to it: a RuntimeError naming the AOV, not zeros read as an image."""
    from phong_compare import render_setup  # noqa: PLC0415

    pipeline = _pipeline()
    bl_scene = pipeline.open_blend(ROOT / "blend_scenes" / "07_shading_spheres.blend")
    pipeline.set_size(bl_scene, (40, 24))
    core_scene, _ = pipeline.extract(bl_scene)
    with pipeline.mode_setup(bl_scene, core_scene, MODES, surface=True) as setup, \
            render_setup.deterministic_settings(bl_scene, "CYCLES"):
        bl_scene.cycles.shading_system = True  # what the settings switch off, forced back on
        names = [f"phong_compare_{m}" for m in setup.aov.modes]
        with pytest.raises(RuntimeError, match=r"wrote nothing to the AOV 'phong_compare_(flat|gouraud)' though "
                                               r"surfaces cover \d+ pixels"):
            render_setup.render_passes(bl_scene, "CYCLES", tmp_path / "modes.exr", names)
        bl_scene.cycles.shading_system = False
        passes, _ = render_setup.render_passes(bl_scene, "CYCLES", tmp_path / "modes.exr", names)
        assert all(passes[n].any() for n in names)


def test_read_exr_channels_matches_openimageio(tmp_path):
    """The multilayer reader (no OpenImageIO in Blender's own Python) against OpenImageIO."""
    import OpenImageIO as oiio  # noqa: PLC0415

    from phong_compare import render_setup  # noqa: PLC0415

    pipeline = _pipeline()
    bl_scene = pipeline.open_blend(ROOT / "blend_scenes" / "07_shading_spheres.blend")
    pipeline.set_size(bl_scene, (40, 24))
    core_scene, _ = pipeline.extract(bl_scene)
    path = tmp_path / "modes.exr"
    with pipeline.mode_setup(bl_scene, core_scene, MODES, surface=True) as setup:
        pipeline.render_modes(bl_scene, setup, "CYCLES", path)
    mine = render_setup.read_exr_channels(path)
    theirs = {}
    inp = oiio.ImageInput.open(str(path))
    k = 0
    while inp.seek_subimage(k, 0):
        spec = inp.spec()
        px = inp.read_image(oiio.FLOAT)
        part = spec.get_string_attribute("name")
        for c, cname in enumerate(spec.channelnames):
            full = cname if not part or cname.startswith(part + ".") else f"{part}.{cname}"
            theirs[full] = px[..., c]
        k += 1
    inp.close()
    assert sorted(mine) == sorted(theirs) and len(mine) >= 3 * 3 + 4
    for c in theirs:
        np.testing.assert_array_equal(mine[c], theirs[c], err_msg=c)
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr")
    with pytest.raises(ValueError, match="not an OpenEXR"):
        render_setup.read_exr_channels(bad)

