"""The deterministic Blender render (render_setup.py): settings applied, restored, images read
the right way up; and the precision helpers (precision.py) against brute-force references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs

bpy = bs.bpy
extract, nodes, render_setup, precision = bs.pipeline()

pytestmark = pytest.mark.blender


def _snapshot(scene):
    """Every plain RNA value of the structs render_setup touches."""
    owners = {"render": scene.render, "cycles": scene.cycles, "eevee": scene.eevee, "view": scene.view_settings,
              "image": scene.render.image_settings}
    out = {}
    for key, owner in owners.items():
        for prop in owner.bl_rna.properties:
            if prop.identifier in ("rna_type",) or prop.type in ("POINTER", "COLLECTION"):
                continue
            v = getattr(owner, prop.identifier)
            out[f"{key}.{prop.identifier}"] = tuple(v) if hasattr(v, "__len__") and not isinstance(v, str) else v
    return out


@pytest.mark.parametrize("engine", ("CYCLES", "EEVEE"))
def test_settings_are_applied_then_restored(engine):
    scene = bs.reset()
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 64
    scene.cycles.use_denoising = True
    scene.view_settings.view_transform = "AgX" if "AgX" in [i.identifier for i in scene.view_settings.bl_rna.properties["view_transform"].enum_items] else "Filmic"
    scene.view_settings.exposure = 1.5
    scene.render.dither_intensity = 1.0
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.eevee.taa_render_samples = 32
    scene.render.filter_size = 1.5
    before = _snapshot(scene)
    with render_setup.deterministic_settings(scene, engine) as changed:
        assert scene.render.engine == render_setup.engine_id(engine)
        assert scene.view_settings.view_transform == "Standard" and scene.view_settings.exposure == 0.0
        assert scene.render.dither_intensity == 0.0 and scene.render.film_transparent
        assert scene.render.image_settings.file_format == "OPEN_EXR"
        assert scene.render.image_settings.color_depth == "32"
        if engine == "CYCLES":
            c = scene.cycles
            assert (c.device, c.samples, c.use_adaptive_sampling, c.use_denoising) == ("CPU", 1, False, False)
            assert (c.pixel_filter_type, c.max_bounces) == ("BOX", 0)
            assert c.filter_width == pytest.approx(0.01)
        else:
            assert scene.eevee.taa_render_samples == 1 and scene.render.filter_size == 0.0
        assert len(changed) > 10
    assert _snapshot(scene) == before


def test_render_blender_reads_top_row_first_and_writes_atomically(tmp_path):
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 40, 30, 50
    cam = bs.camera(scene, location=(0, 0, 10), target=(0, 0, 0))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 4.0
    # a plane covering only the upper third of the frame (+Y is up in the camera view)
    bs.plane("Top", 1.0, location=(0.0, 1.2, 0.0))
    bpy.data.objects["Top"].scale = (4.0, 0.6, 1.0)
    out = tmp_path / "with#hash" / "image.exr"  # '#' would be a frame-number placeholder for Blender
    scene.render.filepath = "//user_output_"
    rgba, seconds = render_setup.render_blender(scene, "CYCLES", out)
    assert rgba.shape == (15, 20, 4) and rgba.dtype == np.float32
    assert out.is_file() and not list(out.parent.glob(".render_*"))
    rows = rgba[..., 3].max(axis=1)
    assert rows[:3].max() == 1.0 and rows[-3:].max() == 0.0  # the covered rows are at the top
    assert seconds > 0
    assert scene.render.filepath == "//user_output_"  # the user's output path is back
    back = render_setup.read_exr(out)
    assert np.array_equal(back, rgba)


@pytest.mark.parametrize("as_is", [False, True])
def test_a_file_saved_for_video_output_renders_its_image(tmp_path, as_is):
    """A public file saved with its output set to video (5.x: media type VIDEO, FFmpeg) failed
    every native render ("Cannot write a single file with an animation format selected"): the
    deterministic, isolating and as-saved settings write an image, and give the video back."""
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 32, 24, 100
    bs.camera(scene, location=(0, -6, 3), target=(0, 0, 0))
    bs.plane("Ground", 3.0)
    img = scene.render.image_settings
    if hasattr(img, "media_type"):
        img.media_type = "VIDEO"
    img.file_format = "FFMPEG"
    with render_setup.applied(scene, render_setup.native_settings_list(scene, "CYCLES", as_is=as_is)):
        rgba, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / "native.exr")
    assert rgba.shape == (24, 32, 4) and rgba[..., 3].max() == 1.0
    assert img.file_format == "FFMPEG" and getattr(img, "media_type", "VIDEO") == "VIDEO"


def test_engine_names():
    assert render_setup.engine_id("cycles") == "CYCLES"
    assert render_setup.engine_id("EEVEE") in ("BLENDER_EEVEE", "BLENDER_EEVEE_NEXT")
    with pytest.raises(ValueError, match="not CYCLES or EEVEE"):
        render_setup.engine_id("WORKBENCH")


# ----------------------------------------------------------------------------- precision helpers
def test_octahedral_roundtrip_error_bound_and_fixed_points():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(20000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    q = precision.octahedral_roundtrip(n)
    err = np.abs(q - n).max()
    # one 16-bit step in octahedral coordinates is 2/65535; the map stretches it by < 2.5
    assert 1e-6 < err < 2.5 * (1.0 / 65535.0) * 2
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
    assert np.allclose(precision.octahedral_roundtrip(q), q, atol=2e-7)  # decoded values re-encode to themselves
    # 65535 levels: 0 falls between two of them, so even the axes come back 1.5e-5 off
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    back = precision.octahedral_roundtrip(axes)
    assert np.allclose(back, axes, atol=2.5e-5) and not np.allclose(back, axes, atol=1e-6)


def test_snorm10_and_half_truncation_against_brute_force():
    x = np.linspace(-1.0, 1.0, 2001)
    s = precision.snorm10_truncate(x)
    assert np.all(np.abs(s) <= np.abs(x) + 1e-12) and np.all(np.abs(x - s) < 1.0 / 511.0)
    assert np.allclose(s * 511.0, np.round(s * 511.0))
    rng = np.random.default_rng(5)
    v = np.concatenate([rng.uniform(0, 4, 2000), rng.uniform(0, 1e-3, 200), [0.0, 1.0, 0.123456789, 65504.0, 1e6]]).astype(np.float32)
    h = precision.half_truncate(v)
    # brute force: the largest float16 not above v
    all_half = np.arange(0, 0x7C00, dtype=np.uint16).view(np.float16).astype(np.float32)
    want = all_half[np.searchsorted(all_half, v, side="right") - 1]
    assert np.array_equal(h, want)
    assert precision.half_truncate(np.float32([0.123456789]))[0] == pytest.approx(0.123413086, abs=1e-9)


def test_sample_shift_moves_pixel_centres_by_the_offset():
    """The shifted camera's pixel centres are the unshifted camera's rays at +2^-11 px (x, up)."""
    import phong_core
    from phong_core.camera import CameraModel

    from phong_core.builders import camera_look_at

    for fit, (w, h) in (("AUTO", (64, 48)), ("AUTO", (48, 64)), ("VERTICAL", (64, 48)), ("HORIZONTAL", (30, 90))):
        cam = camera_look_at((0.0, -5.0, 1.0), (0.0, 0.0, 0.0), lens=35.0, sensor_fit=fit, shift_x=0.1, shift_y=-0.2)
        sc = phong_core.Scene(camera=cam, render=phong_core.Render(w, h, pixel_aspect_x=1.25))
        a = CameraModel.from_scene(sc.camera, sc.render)
        b = CameraModel.from_scene(precision.cycles_sample_shift(sc).camera, sc.render)
        px, py = np.array([0.5, w - 0.5, 10.5]), np.array([0.5, 7.5, h - 0.5])
        d_off = precision.CYCLES_SAMPLE_OFFSET_PX
        _, want = a.rays_from_raster(px + d_off, py - d_off, np.float64)  # (3, N), view z of -1: comparable
        _, got = b.rays_from_raster(px, py, np.float64)
        assert np.allclose(got, want, atol=1e-12), fit
