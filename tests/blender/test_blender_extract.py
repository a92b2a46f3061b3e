"""Extraction (addon/phong_compare/extract.py) against what Blender itself holds and renders.

Expected values come from bpy and mathutils directly (object matrices, Blender's own
world_to_camera_view projection, modifier arithmetic, the shoelace area of an n-gon), or from
a real Cycles render, never from the extraction code.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from pathlib import Path

from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

bpy = bs.bpy
ROOT = Path(__file__).resolve().parents[2]
extract, nodes, render_setup, precision = bs.pipeline()
from phong_compare import pipeline  # noqa: E402

pytestmark = pytest.mark.blender


def emission_material(name="Marker", colour=(1.0, 1.0, 1.0)):
    mat = bs.material(name)
    tree = mat.node_tree
    tree.nodes.clear()
    em = tree.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = tuple(colour) + (1.0,)
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(em.outputs[0], out.inputs["Surface"])
    return mat


def marker_quad(scene, cam, centre, half, mat, name):
    """A square facing the camera, centred on ``centre`` (its corners, world space)."""
    bpy.ops.mesh.primitive_plane_add(size=2.0 * half, location=centre)
    ob = bpy.context.object
    ob.name = name
    ob.rotation_euler = cam.rotation_euler
    ob.data.materials.append(mat)
    bpy.context.view_layer.update()
    return [ob.matrix_world @ v.co for v in ob.data.vertices]


def expected_mask(scene, cam, corners, width, height):
    """Pixel centres inside the quad projected with Blender's own world_to_camera_view."""
    from bpy_extras.object_utils import world_to_camera_view

    pts = []
    for c in corners:
        v = world_to_camera_view(scene, cam, c)
        pts.append((v.x * width, (1.0 - v.y) * height))  # raster: origin top-left, y down
    pts = np.array(pts)
    # order the four corners around their centre (a convex quad)
    ctr = pts.mean(0)
    pts = pts[np.argsort(np.arctan2(pts[:, 1] - ctr[1], pts[:, 0] - ctr[0]))]
    X, Y = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    inside = np.ones((height, width), bool)
    margin = np.full((height, width), np.inf)
    for k in range(4):
        a, b = pts[k], pts[(k + 1) % 4]
        e = b - a
        cross = e[0] * (Y - a[1]) - e[1] * (X - a[0])
        dist = cross / np.hypot(*e)
        inside &= dist >= 0
        margin = np.minimum(margin, np.abs(dist))
    return inside, margin


CAMERAS = {
    "perspective_shift": dict(type="PERSP", lens=35.0, sensor_fit="AUTO", shift_x=0.1, shift_y=-0.05, res=(80, 60, 100), aspect=(1.0, 1.0)),
    "vertical_fit_aspect": dict(type="PERSP", lens=50.0, sensor_fit="VERTICAL", shift_x=0.0, shift_y=0.08, res=(60, 72, 100), aspect=(1.5, 1.0)),
    "orthographic_half": dict(type="ORTHO", ortho_scale=6.0, sensor_fit="HORIZONTAL", shift_x=-0.05, shift_y=0.0, res=(128, 96, 50), aspect=(1.0, 1.0)),
}


@pytest.mark.parametrize("name", list(CAMERAS))
def test_camera_framing_matches_blender_projection_in_cycles_and_core(name):
    cfg = CAMERAS[name]
    scene = bs.reset()
    w, h, pct = cfg["res"]
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = w, h, pct
    scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = cfg["aspect"]
    cam = bs.camera(scene, location=(0.4, -7.0, 1.5), target=(0.0, 0.0, 0.5))
    cam.data.type = cfg["type"]
    if cfg["type"] == "ORTHO":
        cam.data.ortho_scale = cfg["ortho_scale"]
    else:
        cam.data.lens = cfg["lens"]
    cam.data.sensor_fit = cfg["sensor_fit"]
    cam.data.shift_x, cam.data.shift_y = cfg["shift_x"], cfg["shift_y"]
    mat = emission_material()
    W, H = w * pct // 100, h * pct // 100
    markers = [marker_quad(scene, cam, c, hs, mat, f"M{i}") for i, (c, hs) in
               enumerate([((0.0, 0.0, 0.5), 0.25), ((-1.1, 1.5, 1.4), 0.3), ((0.9, -1.0, -0.2), 0.2)])]
    want = np.zeros((H, W), bool)
    margin = np.full((H, W), np.inf)
    for corners in markers:
        m, g = expected_mask(scene, cam, corners, W, H)
        want |= m
        margin = np.minimum(margin, g)
    assert want.sum() >= 3 * 4, "markers should cover a few pixels each"
    core_scene, _ = extract.extract_scene(scene)
    assert (core_scene.render.width, core_scene.render.height) == (W, H)
    import phong_core

    core = phong_core.render(core_scene).rgba
    cycles, _ = render_setup.render_blender(scene, "CYCLES", ROOT / "out" / "test-blender" / f"framing_{name}.exr")
    sure = margin > 0.01  # pixel centres clearly inside or outside (Cycles samples 2^-11 px off centre)
    for label, img in (("core", core), ("cycles", cycles)):
        got = img[..., 3] > 0.5
        bad = (got != want) & sure
        if bad.any():
            d = save_failure(f"framing_{name}_{label}", np.repeat(got[..., None], 3, -1), np.repeat(want[..., None], 3, -1))
            pytest.fail(f"{label}: {int(bad.sum())} pixels differ from Blender's projection ({d})")
        # emission 1 inside the markers: the colour is the material's, not the background
        assert np.allclose(img[want & sure][:, :3], 1.0, atol=1e-6)


def test_negative_scale_positions_winding_and_normals():
    scene = bs.reset()
    bs.camera(scene)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.5, 0.2, 0.1))
    cube = bpy.context.object
    cube.scale = (-1.0, 1.3, 0.8)
    cube.rotation_euler = (0.2, 0.0, 0.6)
    bpy.context.view_layer.update()
    want_positions = np.array([tuple(cube.matrix_world @ v.co) for v in cube.data.vertices])
    centre = np.array(tuple(cube.matrix_world.translation))
    core_scene, _ = extract.extract_scene(scene)
    (mesh,) = core_scene.meshes
    assert np.allclose(mesh.positions, want_positions, atol=1e-6)
    P = mesh.positions[mesh.triangles]
    ng = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    ng /= np.linalg.norm(ng, axis=1, keepdims=True)
    # counter-clockwise from the front: the winding normal points out of the (convex) cube
    assert (np.einsum("ij,ij->i", ng, P.mean(1) - centre) > 0).all()
    # flat corner normals equal the winding normal and are unit
    assert np.allclose(mesh.corner_normals, ng[:, None, :], atol=1e-5)


def test_modifiers_applied_with_render_settings():
    scene = bs.reset()
    bs.camera(scene)
    bpy.ops.mesh.primitive_cube_add(size=1.0)
    cube = bpy.context.object
    sub = cube.modifiers.new("Subdivision", "SUBSURF")
    sub.levels, sub.render_levels = 1, 2
    arr = cube.modifiers.new("Array", "ARRAY")
    arr.count = 3
    arr.relative_offset_displace = (1.2, 0.0, 0.0)
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0.0, 2.0, 0.0))
    hidden_vp = bpy.context.object
    hidden_vp.name = "ViewportHidden"
    hidden_vp.hide_viewport = True  # hidden in the viewport, still rendered
    core_scene, _ = extract.extract_scene(scene)
    by_name = {m.name: m.triangle_count for m in core_scene.meshes}
    # 6 faces x 4^levels quads x 2 triangles per copy
    assert by_name["Cube"] == 3 * 6 * 4 ** 2 * 2
    assert by_name["ViewportHidden"] == 12
    viewport_scene, skipped = extract.extract_scene(scene, bpy.context.evaluated_depsgraph_get())
    by_name = {m.name: m.triangle_count for m in viewport_scene.meshes}
    assert by_name["Cube"] == 3 * 6 * 4 ** 1 * 2  # the given depsgraph is used as is
    assert "ViewportHidden" not in by_name


def test_ngons_keep_their_polygon_index_and_area():
    scene = bs.reset()
    bs.camera(scene, location=(0.0, 0.0, 6.0), target=(0.0, 0.0, 0.0))
    ob = bs.ngon("Hexagon", 6, 1.0)
    concave = bs.ngon("Concave", 8, 1.0, location=(2.5, 0.0, 0.0))
    for i, v in enumerate(concave.data.vertices):  # pull every other vertex in: a star
        if i % 2:
            v.co *= 0.35
    bpy.context.view_layer.update()
    core_scene, _ = extract.extract_scene(scene)
    meshes = {m.name: m for m in core_scene.meshes}
    for name, n in (("Hexagon", 6), ("Concave", 8)):
        m = meshes[name]
        assert m.triangle_count == n - 2
        assert m.polygon_index is not None and set(m.polygon_index.tolist()) == {0}
        poly = np.array([tuple(v.co) for v in bpy.data.objects[name].data.vertices])[:, :2]
        shoelace = 0.5 * abs(np.dot(poly[:, 0], np.roll(poly[:, 1], -1)) - np.dot(poly[:, 1], np.roll(poly[:, 0], -1)))
        P = m.positions[m.triangles]
        tri_area = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum()
        assert tri_area == pytest.approx(shoelace, rel=1e-6)  # the triangles tile the polygon


def test_corner_normals_are_blenders_own():
    scene = bs.reset()
    bs.camera(scene)
    bpy.ops.mesh.primitive_cylinder_add(vertices=12)
    cyl = bpy.context.object
    for p in cyl.data.polygons:
        p.use_smooth = True
    # a sharp edge ring: corner normals then differ from vertex normals
    for e in cyl.data.edges:
        a, b = (cyl.data.vertices[i].co for i in e.vertices)
        e.use_edge_sharp = abs(a.z - b.z) < 1e-6
    cyl.rotation_euler = (0.3, 0.1, 0.0)
    bpy.context.view_layer.update()
    me = cyl.data
    if hasattr(me, "corner_normals"):
        loop_n = np.array([tuple(n.vector) for n in me.corner_normals])
    else:
        me.calc_normals_split()
        loop_n = np.array([tuple(l.normal) for l in me.loops])
    me.calc_loop_triangles()
    want = np.array([[loop_n[l] for l in t.loops] for t in me.loop_triangles])
    R = np.array(cyl.matrix_world.to_3x3())
    want = want @ np.linalg.inv(R)  # (R^-T n) for row vectors
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    core_scene, _ = extract.extract_scene(scene)
    got = core_scene.meshes[0].corner_normals
    assert np.allclose(got, want, atol=1e-6)
    assert not np.allclose(got[:, 0], got[:, 1], atol=1e-3)  # really per corner


def test_only_used_materials_lights_world_and_colour_space():
    scene = bs.reset()
    bs.camera(scene)
    a, b, c = (bs.material(n, dict(diffuse=(0.1 * i, 0.2, 0.3), shininess=float(i))) for i, n in enumerate("ABC", 1))
    ob = bs.uv_sphere("Sphere", 16, 8, mat=a)
    ob.data.materials.append(b)  # a second slot no face uses
    hidden = bs.uv_sphere("Hidden", 8, 4, location=(2, 0, 0), mat=c)
    hidden.hide_render = True
    sun = bs.light(scene, "directional", "Sun", location=(0, 0, 5), target=(1, 0, 0), energy=3.0, color=(1.0, 0.5, 0.25))
    spot = bs.light(scene, "spot", "Spot", location=(0, -3, 3), target=(0, 0, 0), energy=200.0, spot_size=math.radians(60),
                    spot_blend=0.0)
    world = bpy.data.worlds.new("W")
    scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (0.2, 0.4, 0.6, 1.0)
    bg.inputs["Strength"].default_value = 0.5
    core_scene, _ = extract.extract_scene(scene)
    assert [m.name for m in core_scene.materials] == ["A"]
    assert core_scene.materials[0].diffuse == pytest.approx((0.1, 0.2, 0.3))
    assert core_scene.materials[0].shininess == 1.0
    lights = {l.name: l for l in core_scene.lights}
    bpy.context.view_layer.update()
    # sun: Id = E colour / pi; direction = the object's -Z axis
    assert lights["Sun"].diffuse == pytest.approx(tuple(3.0 * x / math.pi for x in (1.0, 0.5, 0.25)))
    z = np.array(sun.matrix_world.to_3x3().col[2])
    assert lights["Sun"].direction == pytest.approx(tuple(-z / np.linalg.norm(z)), abs=1e-7)
    # spot: Id = P / (4 pi^2), 1/d^2, cutoff = half the cone
    s = lights["Spot"]
    assert s.diffuse == pytest.approx((200.0 / (4 * math.pi ** 2),) * 3)
    assert (s.constant_attenuation, s.linear_attenuation, s.quadratic_attenuation) == (0.0, 0.0, 1.0)
    assert s.spot_cutoff == pytest.approx(30.0)
    assert s.position == pytest.approx(tuple(spot.matrix_world.translation))
    # world colour x strength: global ambient (use_world_ambient defaults on) and background
    assert core_scene.ambient == pytest.approx((0.1, 0.2, 0.3))
    assert core_scene.background == pytest.approx((0.1, 0.2, 0.3))
    cs = getattr(bpy.data, "colorspace", None)
    assert core_scene.color_space == (cs.working_space if cs is not None else "Linear Rec.709")


def test_working_colour_space_of_the_file():
    """Blender 5 stores a working colour space per file, which extraction reads; before 5 there
    is none (no operator to set it) and the scene is Linear Rec.709, Blender's fixed space."""
    scene = bs.reset()
    bs.camera(scene)
    bs.uv_sphere("S", 8, 4)
    if not hasattr(bpy.data, "colorspace"):
        assert bpy.app.version < (5, 0, 0)
        assert extract.extract_scene(scene)[0].color_space == "Linear Rec.709"
        return
    target = "Linear Rec.2020"
    bpy.ops.wm.set_working_color_space(working_space=target, convert_colors=False)
    core_scene, _ = extract.extract_scene(scene)
    assert core_scene.color_space == bpy.data.colorspace.working_space == target


def test_skipped_things_are_listed_with_reasons():
    scene = bs.reset()
    cam = bs.camera(scene)
    bs.uv_sphere("Visible", 8, 4)
    bs.uv_sphere("NoRender", 8, 4, location=(1, 0, 0)).hide_render = True
    coll = bpy.data.collections.new("Off")
    scene.collection.children.link(coll)
    bpy.ops.mesh.primitive_cube_add(location=(0, 1, 0))
    in_coll = bpy.context.object
    in_coll.name = "InOffCollection"
    for c in in_coll.users_collection:
        c.objects.unlink(in_coll)
    coll.objects.link(in_coll)
    coll.hide_render = True
    invisible = bs.uv_sphere("CameraInvisible", 8, 4, location=(-1, 0, 0))
    invisible.visible_camera = False
    bs.uv_sphere("BehindCamera", 8, 4, location=(0, -20, 2.5))
    empty = bpy.data.objects.new("AnEmpty", None)
    scene.collection.objects.link(empty)
    bs.light(scene, "area", "AreaLight")
    bs.light(scene, "point", "DisabledLight").hide_render = True
    glass = bs.material("Glass")
    tree = glass.node_tree
    tree.nodes.clear()
    g = tree.nodes.new("ShaderNodeBsdfGlass")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(g.outputs[0], out.inputs["Surface"])
    bpy.data.objects["Visible"].data.materials.append(glass)
    core_scene, skipped = extract.extract_scene(scene)
    reasons = dict(skipped)
    assert [m.name for m in core_scene.meshes] == ["Visible"]
    assert "hide_render" in reasons["NoRender"]
    assert "collection" in reasons["InOffCollection"]
    assert "camera rays" in reasons["CameraInvisible"]
    assert "outside the camera view" in reasons["BehindCamera"]
    assert "not a mesh" in reasons["AnEmpty"]
    assert "area light" in reasons["AreaLight"] and "approximated by" in reasons["AreaLight"]
    assert "hide_render" in reasons["DisabledLight"]
    assert "GLASS" in reasons["material 'Glass'"]
    # the area light is a grid of spot lights (test_blender_area_lights.py checks the grid)
    assert core_scene.lights and all(lt.name.startswith("AreaLight (area grid ") for lt in core_scene.lights)
    assert cam.name not in reasons


def test_clear_errors():
    scene = bs.reset()
    bs.uv_sphere("S", 8, 4)
    with pytest.raises(extract.ExtractionError, match="no active camera"):
        extract.extract_scene(scene)
    cam = bs.camera(scene)
    cam.data.type = "PANO"
    with pytest.raises(extract.ExtractionError, match="panoramic"):
        extract.extract_scene(scene)
    cam.data.type = "PERSP"
    ob = bpy.data.objects["S"]
    ob.data.vertices[3].co = (float("nan"), 0.0, 0.0)
    with pytest.raises(extract.ExtractionError, match=r"object 'S' has non-finite vertex coordinates \(vertex 3"):
        extract.extract_scene(scene)
    bpy.data.objects.remove(ob)
    bs.light(scene, "point")
    with pytest.raises(extract.ExtractionError, match="nothing to render"):
        extract.extract_scene(scene)


def test_zero_focal_length_is_refused():
    # Blender's RNA clamps lens to >= 1 mm (so bpy cannot make this camera): a file written by
    # another tool could still hold 0. The camera reader gets a stand-in with Blender's fields.
    cam = bpy.data.cameras.new("C")
    cam.lens = 0.0
    assert cam.lens == 1.0
    data = types.SimpleNamespace(type="PERSP", lens=0.0, sensor_width=36.0, sensor_height=24.0, clip_start=0.1,
                                 clip_end=100.0, ortho_scale=7.0, sensor_fit="AUTO", shift_x=0.0, shift_y=0.0)
    ob = types.SimpleNamespace(name="Flat", data=data, matrix_world=np.eye(4))
    with pytest.raises(extract.ExtractionError, match="camera 'Flat' has focal length 0 mm"):
        extract._camera(ob, ob)


def test_phong_properties_and_mapping_are_read():
    scene = bs.reset()
    bs.camera(scene)
    raw = bs.material("Raw", dict(ambient=(0.1, 0.1, 0.1), diffuse=(0.2, 0.3, 0.4), specular=(0.5, 0.6, 0.7),
                                  emission=(0.01, 0.02, 0.03), shininess=42.0))
    mapped = bs.material("Mapped", base_colour=(0.5, 0.25, 0.125))
    bsdf = mapped.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = 0.5
    s1 = bs.uv_sphere("S1", 8, 4, mat=raw)
    s2 = bs.uv_sphere("S2", 8, 4, location=(2, 0, 0), mat=mapped)
    lamp = bs.light(scene, "point", phong=dict(diffuse=(0.3, 0.2, 0.1), specular=(0.9, 0.8, 0.7),
                                               ambient=(0.01, 0.0, 0.0), constant_attenuation=0.5,
                                               linear_attenuation=0.25, quadratic_attenuation=0.125))
    bs.set_scene_phong(scene, use_world_ambient=False, ambient=(0.3, 0.3, 0.3),
                       shading=dict(mode="gouraud", specular="blinn", two_sided=False),
                       fog=dict(mode="exp", density=0.25))
    core_scene, _ = extract.extract_scene(scene)
    mats = {m.name: m for m in core_scene.materials}
    assert mats["Raw"].specular == pytest.approx((0.5, 0.6, 0.7)) and mats["Raw"].shininess == 42.0
    assert mats["Raw"].emission == pytest.approx((0.01, 0.02, 0.03))
    m = mats["Mapped"]
    assert m.diffuse == pytest.approx((0.5, 0.25, 0.125)) and m.ambient == m.diffuse
    # roughness 0.5: alpha = 0.25, n_blinn = 2 / alpha^2 - 2 = 30 (the scene uses Blinn)
    assert m.shininess == pytest.approx(30.0)
    l = core_scene.lights[0]
    assert (l.constant_attenuation, l.linear_attenuation, l.quadratic_attenuation) == (0.5, 0.25, 0.125)
    assert l.diffuse == pytest.approx((0.3, 0.2, 0.1)) and l.ambient == pytest.approx((0.01, 0.0, 0.0))
    assert core_scene.ambient == pytest.approx((0.3, 0.3, 0.3))
    sh = core_scene.shading
    assert (sh.mode, sh.specular, sh.two_sided) == ("gouraud", "blinn", False)
    assert (core_scene.fog.mode, core_scene.fog.density) == ("exp", 0.25)
    assert extract.extract_scene(scene, shading="flat")[0].shading.mode == "flat"


def _write_blend_with_scripts(path, marker_dir):
    bs.reset()
    scene = bpy.context.scene
    bs.camera(scene)
    text = bpy.data.texts.new("autorun.py")
    text.write(f"open({str(marker_dir / 'text_block_ran')!r}, 'w').write('1')\n")
    text.use_module = True  # registered: runs on load when scripts may auto-run
    ob = bs.uv_sphere("S", 8, 4)
    fc = ob.driver_add("location", 0)
    fc.driver.type = "SCRIPTED"
    fc.driver.expression = f"len(open({str(marker_dir / 'driver_ran')!r}, 'w').write('1')) * 0"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))


def test_extract_blend_never_runs_stored_python(tmp_path):
    blend = tmp_path / "scripts.blend"
    markers = tmp_path / "markers"
    markers.mkdir()
    _write_blend_with_scripts(blend, markers)
    before = blend.read_bytes()
    core_scene, _ = pipeline.extract_file(blend)
    assert core_scene.name == "scripts" and core_scene.meshes
    assert sorted(p.name for p in markers.iterdir()) == []
    assert blend.read_bytes() == before  # never saved over
    # control: the same file with scripts allowed does run both (so the check above can fail)
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=True)
    bpy.context.scene.frame_set(2)
    assert sorted(p.name for p in markers.iterdir()) == ["driver_ran", "text_block_ran"]
    bs.reset()


def test_extract_blend_errors(tmp_path):
    with pytest.raises(extract.ExtractionError, match="no such .blend file"):
        pipeline.extract_file(tmp_path / "missing.blend")
    bad = tmp_path / "bad.blend"
    bad.write_bytes(b"not a blend file at all")
    with pytest.raises(extract.ExtractionError, match="cannot open"):
        pipeline.extract_file(bad)
    assert bpy.data.texts.get(pipeline.OPEN_MARKER) is None  # the session it kept has no leftover


def _blocks(data: bytes):
    """(code, old address, data offset, length) of each block of an uncompressed .blend."""
    import struct  # noqa: PLC0415

    large = data[:9] == b"BLENDER17"  # Blender 5's header and 64-bit block lengths
    off, head = (17, "<4siQqq") if large else (12, "<4siQii")
    size = struct.calcsize(head)
    while off + size <= len(data):
        fields = struct.unpack_from(head, data, off)
        code, old, length = (fields[0], fields[2], fields[3]) if large else (fields[0], fields[2], fields[1])
        yield code, old, off + size, length
        if code == b"ENDB":
            return
        off += size + length


def test_a_file_blender_mends_while_reading_is_opened_with_a_note(tmp_path):
    """A public three.js course file holds a shape key whose owner pointer is null: Blender
    reads it, reports an error ("... it will be deleted") and opens it, as its window does, but
    the operator raises, and the batch refused the file ("cannot open"). Made here: a cube with
    shape keys, its key's pointer to the mesh zeroed in the saved file."""
    import struct  # noqa: PLC0415

    sc = bs.reset()
    bs.camera(sc)
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    cube.shape_key_add(name="Basis")
    cube.shape_key_add(name="Open")
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sc.collection.objects.link(sun)
    path = tmp_path / "key_without_owner.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=False)
    data = bytearray(path.read_bytes())
    blocks = list(_blocks(bytes(data)))
    mesh_address = struct.pack("<Q", next(b for b in blocks if b[0] == b"ME\0\0")[1])
    _, _, start, length = next(b for b in blocks if b[0] == b"KE\0\0")
    at = data.find(mesh_address, start, start + length)  # Key.from: the mesh it belongs to
    assert at >= 0
    data[at:at + 8] = bytes(8)
    path.write_bytes(bytes(data))
    bs.reset()
    with pytest.raises(RuntimeError, match="pointer"):  # what Blender's operator does with it
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    bs.reset()
    notes = []
    scene = pipeline.open_blend(path, notes=notes)
    assert bpy.data.filepath == str(path) and scene.camera is not None
    assert any("Blender reported on opening it" in why and "pointer" in why for _, why in notes), notes
    core_scene, _ = extract.extract_scene(scene)
    assert [m.name for m in core_scene.meshes] == ["Cube"] and len(core_scene.lights) == 1
    assert bpy.data.texts.get(pipeline.OPEN_MARKER) is None
