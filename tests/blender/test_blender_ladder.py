"""The ladder's Blender rungs (addon/phong_compare/ladder.py): each rung's switches really set on
the scene (and given back), the rungs a file does not need detected from the scene, and the
first rung the same render as a plain render of the file as saved."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs

bpy = bs.bpy
pytestmark = pytest.mark.blender


def _ladder():
    from phong_compare import ladder, render_setup, renders  # noqa: PLC0415

    return ladder, render_setup, renders


def _scene(samples=16):
    """A sphere on a ground plane, a soft point light, a sun with an angle and a small area light, a
    grey world, depth of field, Cycles with 12 bounces: every Blender rung changes something."""
    sc = bs.reset()
    sc.render.engine = "CYCLES"
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 36, 100
    sc.cycles.samples = samples
    sc.cycles.max_bounces = 12
    sc.cycles.pixel_filter_type, sc.cycles.filter_width = "GAUSSIAN", 1.5
    cam = bs.camera(sc, location=(0.0, -6.0, 2.0), target=(0.0, 0.0, 0.0))
    cam.data.dof.use_dof = True
    cam.data.dof.focus_distance = 6.0
    cam.data.dof.aperture_fstop = 8.0
    bs.uv_sphere(mat=bs.material("Red", base_colour=(0.8, 0.2, 0.1)))
    bs.plane(mat=bs.material("Grey", base_colour=(0.6, 0.6, 0.6)))
    bs.light(sc, "point", name="Point", energy=600.0, shadow_soft_size=0.5)
    bs.light(sc, "directional", name="Sun", location=(-2, -1, 5), energy=2.0, angle=math.radians(10))
    bs.light(sc, "area", name="Panel", location=(2.0, -2.0, 3.0), energy=150.0, size=0.8)
    w = bpy.data.worlds.new("W")
    sc.world = w
    if w.node_tree is None:
        w.use_nodes = True
    w.node_tree.nodes["Background"].inputs["Color"].default_value = (0.2, 0.2, 0.2, 1.0)
    return sc


def test_each_rung_sets_its_switches_and_gives_them_back():
    ladder, render_setup, _ = _ladder()
    sc = _scene()
    point, sun = bpy.data.objects["Point"], bpy.data.objects["Sun"]
    world = sc.world
    seen = {}
    for key in [k for k in ladder.blender_rungs() if k not in ladder.NATIVE_RUNGS]:
        with render_setup.applied(sc, ladder.chain_triples(sc, "CYCLES", key, samples=4, seed=3)):
            seen[key] = {"dof": sc.camera.data.dof.use_dof, "blur": sc.render.use_motion_blur,
                         "bounces": sc.cycles.max_bounces, "samples": sc.cycles.samples, "seed": sc.cycles.seed,
                         "light_shadow": [point.data.use_shadow, sun.data.use_shadow],
                         "cast": [ob.visible_shadow for ob in sc.objects],
                         "radius": point.data.shadow_soft_size, "angle": sun.data.angle, "world": sc.world,
                         "area": (bpy.data.objects["Panel"].data.size, bpy.data.objects["Panel"].hide_render),
                         "filter": (sc.cycles.pixel_filter_type, sc.cycles.filter_width),
                         "view": sc.view_settings.view_transform, "transparent": sc.render.film_transparent}
    # every rung: the output set (Standard view, transparent film), samples capped, the seed given
    assert all(v["view"] == "Standard" and v["transparent"] and v["samples"] == 4 and v["seed"] == 3
               for v in seen.values())
    assert seen["as_saved"]["dof"] and seen["as_saved"]["bounces"] == 12 and seen["as_saved"]["world"] == world
    assert not seen["no_camera"]["dof"] and not seen["no_camera"]["blur"] and seen["no_camera"]["bounces"] == 12
    assert seen["as_saved"]["filter"] == ("GAUSSIAN", 1.5) and seen["no_camera"]["filter"] == ("GAUSSIAN", 1.5)
    assert seen["point_sampled"]["filter"] == ("BOX", pytest.approx(0.01)) and seen["no_shadows"]["filter"][0] == "BOX"
    assert seen["direct_only"]["bounces"] == 0 and not seen["direct_only"]["dof"]  # the chain keeps the rungs before
    assert seen["direct_only"]["light_shadow"] == [True, True]
    assert seen["no_shadows"]["light_shadow"] == [False, False] and not any(seen["no_shadows"]["cast"])
    assert seen["no_shadows"]["radius"] == pytest.approx(0.5)
    assert seen["point_lights"]["radius"] == 0.0 and seen["point_lights"]["angle"] == 0.0
    assert seen["no_world"]["area"] == (pytest.approx(0.8), False)  # area lights stay until area_grid
    assert seen["point_lights"]["world"] == world and seen["no_world"]["world"] is None
    assert seen["no_world"]["bounces"] == 0 and seen["no_world"]["light_shadow"] == [False, False]
    # everything given back
    assert sc.world == world and sc.cycles.max_bounces == 12 and sc.camera.data.dof.use_dof
    assert point.data.use_shadow and point.data.shadow_soft_size == pytest.approx(0.5)
    assert sun.data.angle == pytest.approx(math.radians(10)) and sc.cycles.samples == 16
    # alone: that rung's switches on the file as saved, nothing of the rungs before it
    with render_setup.applied(sc, ladder.chain_triples(sc, "CYCLES", "no_shadows", alone=True)):
        assert not point.data.use_shadow and sc.cycles.max_bounces == 12 and sc.camera.data.dof.use_dof
    with render_setup.applied(sc, ladder.chain_triples(sc, "EEVEE", "no_shadows")):
        if hasattr(sc.eevee, "use_shadows"):
            assert not sc.eevee.use_shadows
        assert not point.data.use_shadow


def test_rungs_the_file_does_not_need_are_named_with_their_reason():
    ladder, _, _ = _ladder()
    sc = _scene()
    assert {k: ladder.skip_reason(sc, "CYCLES", k) for k in ladder.blender_rungs()} == dict.fromkeys(
        ladder.blender_rungs())
    sc = bs.reset()
    bs.camera(sc)
    bs.uv_sphere()  # one closed convex object
    bs.light(sc, "point", shadow_soft_size=0.0)
    sc.cycles.max_bounces = 8
    reasons = {k: ladder.skip_reason(sc, "CYCLES", k) for k in ladder.blender_rungs()}
    assert "depth of field" in reasons["no_camera"] and reasons["point_sampled"] is None  # the default filter
    sc.cycles.pixel_filter_type, sc.cycles.filter_width = "BOX", 0.01
    assert "0.01 px" in ladder.skip_reason(sc, "CYCLES", "point_sampled")
    assert "convex" in reasons["direct_only"] and "convex" in reasons["no_shadows"]
    assert "point already" in reasons["point_lights"] and "no world" in reasons["no_world"]
    # a non-convex object shadows itself: the shadow and indirect rungs stay
    bpy.ops.mesh.primitive_monkey_add()
    for ob in [o for o in sc.objects if o.name.startswith("Sphere")]:
        bpy.data.objects.remove(ob)
    assert ladder.skip_reason(sc, "CYCLES", "no_shadows") is None
    assert ladder.skip_reason(sc, "CYCLES", "direct_only") is None
    # a black world sends no light; a strength-0 one neither
    w = bpy.data.worlds.new("Black")
    sc.world = w
    if w.node_tree is None:
        w.use_nodes = True
    bg = w.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (0.3, 0.3, 0.3, 1.0)
    assert ladder.skip_reason(sc, "CYCLES", "no_world") is None
    bg.inputs["Strength"].default_value = 0.0
    assert "sends no light" in ladder.skip_reason(sc, "CYCLES", "no_world")


def test_first_rung_is_a_plain_render_as_saved_and_the_isolated_rung_the_native_one(tmp_path):
    ladder, _, renders = _ladder()
    from phong_core.compare import compare  # noqa: PLC0415

    sc = _scene(samples=16)
    out = ladder.render_ladder(sc, "CYCLES", tmp_path / "ladder", samples=16, alone=False)
    by = {r["key"]: r for r in out["rungs"]}
    assert [r["key"] for r in out["rungs"]] == ladder.blender_rungs()
    assert all(r["status"] == "rendered" for r in out["rungs"])

    def load(p):
        with np.load(p) as f:
            return f["rgba"]

    first, first_seed1 = load(by["as_saved"]["files"]["seed0"]), load(by["as_saved"]["files"]["seed1"])
    plain0, _, _ = renders.render_native(sc, "CYCLES", tmp_path / "plain.exr", as_is=True, seed=0)
    plain1, _, _ = renders.render_native(sc, "CYCLES", tmp_path / "plain.exr", as_is=True, seed=1)
    assert np.array_equal(first, plain0)  # the same seed: the same render
    floor = compare(first, first_seed1, "Linear Rec.709")
    other = compare(first, plain1, "Linear Rec.709")
    assert floor.delta_e2000["mean"] > 0  # 16 samples are noisy ...
    assert other.delta_e2000["mean"] <= 1.25 * floor.delta_e2000["mean"]  # ... and another seed is within it
    # the isolating rung: with an area light in the file, at the ladder's samples rather than the
    # native run's one sample per light (exact for point lights, noisy for an area light)
    iso, iso1 = load(by["isolated"]["files"]["seed0"]), load(by["isolated"]["files"]["seed1"])
    assert "pass at 16 samples" in by["isolated"]["note"]
    native, _, _ = renders.render_native(sc, "CYCLES", tmp_path / "native.exr", seed=0)
    native1, _, _ = renders.render_native(sc, "CYCLES", tmp_path / "native.exr", seed=1)
    floor_iso = compare(iso, iso1, "Linear Rec.709").delta_e2000["mean"]
    floor_native = compare(native, native1, "Linear Rec.709").delta_e2000["mean"]
    assert floor_iso < 0.5 * floor_native  # the point of the samples
    cov = (iso[..., 3] > 0.999) & (native[..., 3] > 0.999)
    assert iso[..., :3][cov].mean() == pytest.approx(native[..., :3][cov].mean(), rel=0.02)  # one configuration
    assert not np.array_equal(first, iso)  # the ladder does span a gap
    # without an area light the rung is the native run's render itself
    bpy.data.objects.remove(bpy.data.objects["Panel"])
    out = ladder.render_ladder(sc, "CYCLES", tmp_path / "ladder2", samples=16, alone=False, only={"isolated"})
    plain = {r["key"]: r for r in out["rungs"]}["isolated"]
    native, _, _ = renders.render_native(sc, "CYCLES", tmp_path / "native.exr", seed=0)
    assert "note" not in plain and np.array_equal(load(plain["files"]["seed0"]), native)
    # the last Blender rung: the isolating render with the area light as the core's grid
    grid = load(by["area_grid"]["files"]["seed0"])
    assert by["area_grid"]["grid"][0]["light"] == "Panel" and not np.array_equal(grid, iso)
    assert compare(iso, grid, "Linear Rec.709").delta_e2000["mean"] > 0


def test_the_add_ons_ladder_runs_on_the_open_scene_and_keeps_its_table():
    import json  # noqa: PLC0415

    import phong_compare  # noqa: PLC0415
    from phong_compare import ops_ladder  # noqa: PLC0415
    from phong_core import ladder as L  # noqa: PLC0415

    sc = _scene(samples=4)
    try:
        phong_compare.register()
        registered = True
    except ValueError:  # registered already in this process
        registered = False
    before = (sc.render.resolution_x, sc.cycles.max_bounces, sc.world)
    try:
        assert bpy.ops.phong.ladder(scale=0.5, samples=4) == {"FINISHED"}
    finally:
        if registered:
            phong_compare.unregister()
    assert (sc.render.resolution_x, sc.cycles.max_bounces, sc.world) == before  # the scene given back
    data = json.loads(sc[ops_ladder.KEY])
    assert [r["key"] for r in data["rungs"]] == list(L.KEYS) and data["size"] == [32, 18]
    by = {r["key"]: r for r in data["rungs"]}
    assert by["core_fitted"]["status"] == "skipped" and "not fitted here" in by["core_fitted"]["reason"]
    assert all(by[k]["status"] == "rendered" for k in ("no_camera", "direct_only", "no_shadows", "no_world"))
    assert sum(r["share"] for r in data["rungs"]) == pytest.approx(1.0)
    lines = ops_ladder.rows(data)
    assert len(lines) == len(L.KEYS) and "skipped (not fitted here" in lines[L.KEYS.index("core_fitted")]


@pytest.mark.slow  # EEVEE compiles its shaders on first use (about 20 s on a software GL driver)
def test_eevee_rungs_are_rendered_once_when_its_two_seeds_agree(tmp_path):
    ladder, _, _ = _ladder()
    sc = _scene(samples=2)
    sc.render.resolution_x, sc.render.resolution_y = 32, 18
    sc.eevee.taa_render_samples = 2
    for ob in (bpy.data.objects["Point"], bpy.data.objects["Sun"]):
        ob.data.use_shadow = False  # EEVEE's shadow maps are slow on a software GL driver
    out = ladder.render_ladder(sc, "EEVEE", tmp_path / "eevee", samples=2, alone=False,
                               only={"point_sampled", "no_world"})
    by = {r["key"]: r for r in out["rungs"]}
    with np.load(by["as_saved"]["files"]["seed0"]) as a, np.load(by["as_saved"]["files"]["seed1"]) as b:
        same = np.array_equal(a["rgba"], b["rgba"])
    assert same == ("deterministic" in out)
    later = [r for r in out["rungs"][1:] if r["status"] == "rendered"]
    assert [r["key"] for r in later] == ["point_sampled", "no_world"]
    assert all(("seed1" in r["files"]) != same for r in later)
    assert by["direct_only"]["reason"] == "not asked for"
