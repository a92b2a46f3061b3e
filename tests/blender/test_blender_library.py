"""What the batch over the bundled scenes (blend_scenes/) found, pinned on small scenes built here.

Bugs fixed (each test fails with the code before the fix):
- geometry nodes lit flat faces with the Normal input on the face domain, which Blender 5.3 gives
  as the mean of a face's custom corner normals (scene 10); the two-sided test of Gouraud used it
  too. Now the polygon's Newell normal, from the positions.
- the core decided two-sided back faces per triangle in flat and Gouraud shading, so a non-planar
  polygon could get two colours (Suzanne, scene 08); Blender's face domain decides per polygon.
- the spot cone test of the node setup excluded the cone's edge (c > cos cutoff), the core and
  GL include it (c >= cos cutoff): a vertex exactly on the edge (scene 14 before its feet moved).

Differences explained, not bugs (docs/blender-parity.md, "The bundled scenes"):
- pixels where the two renders show different surfaces: the surface-id render tells them apart
  (visibility mismatches, counted apart from shading differences by the batch);
- Cycles' 2^-11 px sample offset flipping a pixel across a spot cone's edge (scene 16) or an
  object's edge (visibility, scenes 07, 25, 29, ...);
- Cycles shading a non-planar flat polygon triangle by triangle (scene 26, per-pixel mode);
- Cycles' float32 arithmetic 1e5 units from the origin (scene 22): Blender's own image changes
  when the whole scene is moved there, the core's does not.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from pathlib import Path

from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

bpy = bs.bpy
ROOT = Path(__file__).resolve().parents[2]
extract, nodes, render_setup, precision = bs.pipeline()

pytestmark = pytest.mark.blender

WHITE_SUN = dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(0.0, 0.0, 0.0))
KA, KD = (0.3, 0.2, 0.1), (0.7, 0.5, 0.3)
GLOBAL_AMBIENT = (0.2, 0.2, 0.2)


def _matte(name="Matte", kd=KD):
    return bs.material(name, dict(ambient=KA, diffuse=kd, specular=(0.0, 0.0, 0.0), emission=(0.0, 0.0, 0.0),
                                  shininess=1.0))


def _lambert(n, to_light, kd=KD):
    """The course's equation for a matte material under one white sun (closed form, float64)."""
    n = np.asarray(n, float) / np.linalg.norm(n, axis=-1, keepdims=True)
    ndl = np.maximum(n @ np.asarray(to_light, float), 0.0)[..., None]
    return np.asarray(GLOBAL_AMBIENT) * np.asarray(KA) + np.asarray(kd) * ndl


def _expect(ok: bool, message: str, name: str, core, blender, mask=None):
    """Fail with ``message``, saving the core (actual), Blender (expected) and difference images."""
    if not ok:
        pytest.fail(f"{message} (images in {save_failure(name, core, blender, mask)})")


def _mesh_object(name, verts, faces, mat, smooth=False):
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    for p in me.polygons:
        p.use_smooth = smooth
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    me.materials.append(mat)
    return ob


def _attribute(ob, name=None):
    """The evaluated object's FLOAT_COLOR attribute (RGB) and its loop triangles' corners and polygons."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    try:
        me.calc_loop_triangles()
        a = me.attributes[name or nodes.nodes_shader.ATTRIBUTE]
        v = np.empty(len(a.data) * 4, np.float32)
        a.data.foreach_get("color", v)
        loops = np.empty(len(me.loop_triangles) * 3, np.int32)
        me.loop_triangles.foreach_get("loops", loops)
        poly = np.empty(len(me.loop_triangles), np.int32)
        me.loop_triangles.foreach_get("polygon_index", poly)
        return v.reshape(-1, 4)[:, :3].astype(float), a.domain, loops.reshape(-1, 3), poly
    finally:
        ev.to_mesh_clear()


def _down(ob):
    """Point ``ob`` (camera or light) straight down -Z, +X right and +Y up in the image."""
    ob.rotation_euler = (0.0, 0.0, 0.0)
    return ob


def _sun_scene(location, target=(0.0, 0.0, 0.0), two_sided=True, cam=((0.0, -5.0, 0.3), (0.0, 0.0, 0.0))):
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    bs.camera(scene, location=cam[0], target=cam[1])
    bs.light(scene, "directional", name="Sun", location=location, target=target, phong=WHITE_SUN)
    bs.set_scene_phong(scene, use_world_ambient=False, ambient=GLOBAL_AMBIENT, two_sided=two_sided)
    to_light = np.subtract(location, target)
    return scene, to_light / np.linalg.norm(to_light)


# ----------------------------------------------------------------------------- bugs fixed
def test_flat_and_gouraud_with_custom_normals():
    """A quad seen at a grazing angle, smooth, with custom normals tilted 53 degrees toward the
    camera: flat must light the polygon with its own normal (+Z), Gouraud each corner with its
    custom normal, unflipped (the face is seen from the front). Before: flat used the mean custom
    normal, and Gouraud's two-sided test took the face for a back face and flipped every normal."""
    scene, to_light = _sun_scene(location=(0.0, 1.0, 3.0))
    ob = _mesh_object("Quad", [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [(0, 1, 2, 3)], _matte(), smooth=True)
    custom = np.array([0.0, 0.8, 0.6])
    ob.data.normals_split_custom_set([tuple(custom)] * 4)
    eye = np.array(scene.camera.location)
    assert np.dot(custom, -eye) > 0 > np.dot((0.0, 0.0, 1.0), -eye), "premise: the mean custom normal looks back-facing"
    stored = np.array([c.vector[:] for c in ob.data.corner_normals])  # Blender keeps them to ~1e-5
    assert np.abs(stored - custom).max() < 1e-4
    for mode, expected in (("flat", _lambert((0.0, 0.0, 1.0), to_light)), ("gouraud", _lambert(stored, to_light))):
        core_scene, _ = extract.extract_scene(scene, shading=mode)
        if mode == "gouraud" and "legacy_corner_normals" not in bpy.types.GeometryNodeInputNormal.bl_rna.properties:
            # 4.2: the Normal node gives face normals on corners; split normals are refused in one line
            with pytest.raises(RuntimeError, match="needs Blender 4.3"):
                nodes.build_phong_nodes(scene, core_scene, mode=mode)
            nodes.restore_original_materials(scene)
            continue
        nodes.build_phong_nodes(scene, core_scene, mode=mode)
        colour, domain, _, _ = _attribute(ob)
        assert domain == ("FACE" if mode == "flat" else "CORNER")
        assert np.abs(colour - expected).max() < 1e-6, f"{mode}: {colour} != {expected}"
        nodes.restore_original_materials(scene)


def _bent_quad():
    """A quad folded along its diagonal 0-2: triangle (0, 1, 2) faces the eye at (0, -4, 2), the
    plane of (0, 2, 3) is seen from behind, the polygon's (Newell normal, centre) from the front."""
    return [(-1.0, -1.0, 0.0), (1.0, -1.0, 0.0), (1.0, 1.0, 0.0), (-1.0, 1.0, -2.2)], [(0, 1, 2, 3)]


def _newell(verts):
    v = np.asarray(verts, float)
    return sum(np.cross(v[i], v[(i + 1) % len(v)]) for i in range(len(v))), v.mean(axis=0)


def test_two_sided_decides_per_polygon_in_flat_and_gouraud(tmp_path):
    """Flat shading lights a polygon once, with its Newell normal at its centre, so all of it gets
    one colour, and Gouraud flips all its corners or none: the core (rendered) and Blender's
    geometry nodes (attribute) agree with the closed form. Before, the core flipped the normal
    of the one triangle whose own plane is seen from behind."""
    import phong_core

    eye = (0.0, -4.0, 2.0)
    scene, to_light = _sun_scene(location=(1.0, -2.0, 3.0), cam=(eye, (0.0, 0.0, -0.5)))
    verts, faces = _bent_quad()
    ob = _mesh_object("Bent", verts, faces, _matte())
    n_poly, centre = _newell(verts)
    assert np.dot(n_poly, centre - np.asarray(eye)) < 0, "premise: the polygon is seen from the front"
    core_scene, _ = extract.extract_scene(scene, shading="flat")
    m = core_scene.meshes[0]
    p = m.positions[m.triangles]
    ng = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    back = np.einsum("ij,ij->i", ng, p.mean(axis=1) - eye) > 0
    assert back.sum() == 1, "premise: exactly one triangle's own plane is seen from behind"
    expected = _lambert(n_poly, to_light)
    # the core: every pixel of the polygon has the polygon's colour
    res = phong_core.render(core_scene, shading="flat")
    shown = res.surface[..., 0] == 0
    per_triangle = phong_core.render(replace(core_scene, meshes=(replace(m, polygon_index=None),)),
                                     shading="flat").surface[..., 1]
    assert (per_triangle[shown] == int(np.flatnonzero(back)[0])).sum() > 20, "premise: the back triangle is seen"
    err = np.abs(res.rgba[..., :3][shown] - expected).max()
    if err > 1e-5:
        d = save_failure("two_sided_per_polygon", res.rgba, np.broadcast_to(np.r_[expected, 1.0], res.rgba.shape), shown)
        pytest.fail(f"core flat colour off by {err:.3g} on the bent quad (images {d})")
    # Blender's geometry nodes: the face attribute (flat) and every corner (Gouraud, flat-shaded quad)
    for mode in ("flat", "gouraud"):
        core_scene, _ = extract.extract_scene(scene, shading=mode)
        nodes.build_phong_nodes(scene, core_scene, mode=mode)
        colour, _, _, _ = _attribute(ob)
        assert np.abs(colour - expected).max() < 1e-6, f"{mode}: {colour} != {expected}"
        nodes.restore_original_materials(scene)
    # and the core's Gouraud corners are the same colour (the quad is flat-shaded)
    gouraud = phong_core.render(core_scene, shading="gouraud").rgba[..., :3][shown]
    assert np.abs(gouraud - expected).max() < 1e-5


def test_spot_cone_edge_is_inside():
    """A ground vertex exactly on a 45-degree spot cone (spot 2 above it, 2 to the side): lit, as
    in the core and GL (spot = 0 only when c < cos cutoff). Before, the node setup's c > cos cutoff
    left it dark (scene 14's Gouraud max ΔE 55 before its spots moved)."""
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = 32, 32
    _down(bs.camera(scene, location=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0)))
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=4, y_subdivisions=4, size=8.0)  # vertices every 2 units
    ground = bpy.context.object
    ground.data.materials.append(bs.material("White", dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0),
                                                           specular=(0.0, 0.0, 0.0), emission=(0.0, 0.0, 0.0),
                                                           shininess=1.0)))
    _down(bs.light(scene, "spot", name="Spot", location=(0.0, 0.0, 2.0), target=(0.0, 0.0, -1.0),
             spot_size=math.radians(90.0), spot_blend=0.0,
             phong=dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(0.0, 0.0, 0.0),
                        constant_attenuation=1.0, linear_attenuation=0.0, quadratic_attenuation=0.0,
                        spot_exponent=0.0)))
    bs.set_scene_phong(scene, use_world_ambient=False, ambient=(0.0, 0.0, 0.0))
    core_scene, _ = extract.extract_scene(scene, shading="gouraud")
    nodes.build_phong_nodes(scene, core_scene, mode="gouraud")
    colour, _, _, _ = _attribute(ground)
    me = ground.data
    co = np.array([me.vertices[lp.vertex_index].co[:] for lp in me.loops])
    on_edge = np.isclose(np.hypot(co[:, 0], co[:, 1]), 2.0) & (np.abs(co[:, :2]).min(axis=1) == 0.0)
    assert on_edge.sum() == 16, "premise: the four vertices at distance 2 on the axes (4 corners each)"
    # N.L at those corners: cos 45 degrees; every corner inside the cone or on it is lit
    np.testing.assert_allclose(colour[on_edge], math.cos(math.radians(45.0)), atol=1e-6)


# ----------------------------------------------------------------------------- surface ids
def _edge_scene(width=40, height=30):
    """Orthographic camera (1 unit = 4 px) over a blue ground; a red card in front whose right edge
    lies 2^-12 px right of the pixel centres of column 24: the core sees the card there, Cycles'
    sample, 2^-11 px further right, the ground."""
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = width, height
    cam = _down(bs.camera(scene, location=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0)))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = width / 4.0
    red = bs.material("Red", dict(ambient=(0.2, 0.0, 0.0), diffuse=(0.8, 0.1, 0.1), specular=(0.0, 0.0, 0.0),
                                  emission=(0.0, 0.0, 0.0), shininess=1.0))
    blue = bs.material("Blue", dict(ambient=(0.0, 0.0, 0.2), diffuse=(0.1, 0.2, 0.8), specular=(0.0, 0.0, 0.0),
                                    emission=(0.0, 0.0, 0.0), shininess=1.0))
    bs.plane("Ground", 20.0, (0.0, 0.0, 0.0), mat=blue)
    px = 0.25  # world units per pixel
    edge = (24 + 0.5 - width / 2) * px + 2.0 ** -12 * px
    _mesh_object("Card", [(-3.0, -2.0, 1.0), (edge, -2.0, 1.0), (edge, 2.0, 1.0), (-3.0, 2.0, 1.0)], [(0, 1, 2, 3)], red)
    bs.light(scene, "directional", name="Sun", location=(1.0, -1.0, 3.0), phong=WHITE_SUN)
    bs.set_scene_phong(scene, use_world_ambient=False, ambient=GLOBAL_AMBIENT)
    return scene


def _core_surface_objects(core_scene, res, report):
    number = np.asarray(report.objects + [0])
    s = res.surface
    return np.where(s[..., 0] >= 0, number[s[..., 0]], -1), s[..., 1]


def test_surface_ids_tell_visibility_from_shading(tmp_path):
    """The surface-id render gives, per pixel, the object and polygon Cycles shows; where it differs
    from the core's (the card's edge column) the colours differ by a lot, and nowhere else."""
    import phong_core
    from phong_core.compare import compare

    scene = _edge_scene()
    core_scene, _ = extract.extract_scene(scene, shading="phong")
    nodes.build_phong_nodes(scene, core_scene, mode="phong")
    blender, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / "colour.exr")
    report = nodes.build_surface_id_nodes(scene, core_scene)
    ids = render_setup.render_surface_ids(scene, "CYCLES", tmp_path / "ids.exr")
    nodes.restore_original_materials(scene)
    assert not any(m.get(nodes.nodes_shader.TAG) for m in bpy.data.materials), "restore leaves no id material"
    res = phong_core.render(core_scene)
    obj, poly = _core_surface_objects(core_scene, res, report)
    same = (ids[..., 0] == obj) & (ids[..., 1] == poly)
    covered = (ids[..., 0] >= 0) & (obj >= 0)
    differ = covered & ~same
    cols = np.unique(np.nonzero(differ)[1])
    assert cols.tolist() == [24] and differ.sum() == 16, f"visibility mismatches in columns {cols}, {differ.sum()} px"
    c = compare(res.rgba, blender, core_scene.color_space, same_surface=same)
    assert c.visibility_mismatch_pixels == 16
    assert c.delta_e2000_all["max"] > 20.0  # red against blue
    _expect(c.delta_e2000["max"] < 0.05 and c.pixels_compared == covered.sum() - 16,
            f"same-surface max ΔE {c.delta_e2000['max']:.3g}", "library_edge_column", res.rgba, blender, same)
    # the explanation: with Cycles' sample positions, the core sees what Cycles sees everywhere
    shifted = phong_core.render(precision.cycles_sample_shift(core_scene))
    obj_s, poly_s = _core_surface_objects(core_scene, shifted, report)
    assert ((ids[..., 0] == obj_s) & (ids[..., 1] == poly_s))[covered].all()


def test_surface_ids_decode_large_polygon_indices(tmp_path):
    """Polygon indices above the 1024 digit base come back exact (a 48 x 48 grid: 2304 faces)."""
    import phong_core

    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = 96, 96
    cam = _down(bs.camera(scene, location=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0)))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2.0
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=48, y_subdivisions=48, size=2.0)
    bpy.context.object.data.materials.append(_matte())
    bs.light(scene, "directional", name="Sun", location=(0.0, 0.0, 3.0), phong=WHITE_SUN)
    core_scene, _ = extract.extract_scene(scene, shading="flat")
    report = nodes.build_surface_id_nodes(scene, core_scene)
    ids = render_setup.render_surface_ids(scene, "CYCLES", tmp_path / "ids.exr")
    nodes.restore_original_materials(scene)
    res = phong_core.render(precision.cycles_sample_shift(core_scene))
    obj, poly = _core_surface_objects(core_scene, res, report)
    assert ids[..., 1].max() > 2000
    assert (ids[..., 0] == obj).all() and (ids[..., 1] == poly).all()


def test_batch_counts_visibility_mismatches_apart(tmp_path):
    """End to end: scripts/batch.py on a saved .blend of the edge scene reports the edge column as
    visibility mismatches, shading differences below 1 JND, and the all-pixel maximum apart."""
    _edge_scene()
    blend = tmp_path / "edge.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "scripts/batch.py", str(blend), "--out", str(out), "--no-progress",
                        "--shading", "phong,flat"], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    runs = json.loads((out / "report.json").read_text())["scenes"][0]["runs"]
    for run in runs:
        assert run["visibility_mismatch_pixels"] == 16, run
        assert run["delta_e2000"]["max"] < 0.05 and run["delta_e2000_all"]["max"] > 20.0, run
    assert "visibility_mismatch" in (out / "report.csv").read_text().splitlines()[0]


# ----------------------------------------------------------------------------- explained
def test_spot_edge_pixel_is_cycles_sample_offset(tmp_path):
    """Scene 16's lone pixel: a spot cone's edge between a pixel centre and Cycles' sample 2^-11 px
    to its right. As is the pixel is lit in the core and dark in Cycles; with the sample offset
    reproduced they agree."""
    import phong_core

    scene = bs.reset()
    w = h = 32
    scene.render.resolution_x, scene.render.resolution_y = w, h
    cam = _down(bs.camera(scene, location=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0)))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 8.0  # 0.25 units per pixel
    bs.plane("Ground", 20.0, (0.0, 0.0, 0.0), mat=_matte())
    r_edge = (22 + 0.5 - w / 2) * 0.25 + 2.0 ** -12 * 0.25  # pixel (row 15.5 ~ y = -0.125, column 22)
    y = -0.125
    cutoff = math.atan(math.hypot(r_edge, y) / 2.0)
    _down(bs.light(scene, "spot", name="Spot", location=(0.0, 0.0, 2.0), target=(0.0, 0.0, -1.0),
                   spot_size=2 * cutoff, spot_blend=0.0,
                   phong=dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(0.0, 0.0, 0.0),
                              constant_attenuation=1.0, linear_attenuation=0.0, quadratic_attenuation=0.0,
                              spot_exponent=0.0)))
    bs.set_scene_phong(scene, use_world_ambient=False, ambient=GLOBAL_AMBIENT)
    core_scene, _ = extract.extract_scene(scene, shading="phong")
    nodes.build_phong_nodes(scene, core_scene, mode="phong")
    blender, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / "spot.exr")
    core = phong_core.render(core_scene).rgba
    explained = phong_core.render(precision.emulate(core_scene, "CYCLES", "phong")).rgba
    row = 16  # the row whose centre is at y = -0.125
    d_core = np.abs(core[row, 22, :3] - blender[row, 22, :3]).max()
    d_expl = np.abs(explained[..., :3] - blender[..., :3]).max()
    _expect(d_core > 0.3, f"premise: the pixel flips across the cone edge (|diff| {d_core:.3g})",
            "library_spot_edge", core, blender)
    _expect(d_expl < 1e-5, f"with Cycles' sample offset the images agree everywhere (|diff| {d_expl:.3g})",
            "library_spot_edge_explained", explained, blender)


def test_nonplanar_flat_polygon_cycles_shades_triangles(tmp_path):
    """Scene 26: a flat-shaded non-planar octagon per pixel. Its corner normals (Blender's, what
    geometry nodes and EEVEE use) are the polygon's normal; Cycles shades each triangle with its own
    geometric normal, so as is they differ widely, and agree once the core is given Cycles'
    per-triangle normals (precision.cycles_flat_triangles)."""
    import phong_core

    scene, _ = _sun_scene(location=(-2.0, -4.0, 3.0), cam=((0.0, -5.0, 0.3), (0.0, 0.0, 0.0)))
    verts = [(math.cos(a) * 1.4, 0.35 * (-1) ** k, math.sin(a) * 1.4)
             for k, a in enumerate(np.linspace(0.0, 2.0 * math.pi, 9)[:-1] + math.pi / 8)]
    _mesh_object("Octagon", verts, [tuple(range(8))], _matte())
    core_scene, _ = extract.extract_scene(scene, shading="phong")
    n_poly, _ = _newell(verts)
    n = core_scene.meshes[0].corner_normals
    np.testing.assert_allclose(n, np.broadcast_to(n_poly / np.linalg.norm(n_poly), n.shape), atol=1e-6)
    nodes.build_phong_nodes(scene, core_scene, mode="phong")
    blender, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / "octagon.exr")
    both = (blender[..., 3] > 0.999)
    as_is = phong_core.render(core_scene).rgba
    explained = phong_core.render(precision.emulate(core_scene, "CYCLES", "phong")).rgba
    d_as_is = np.abs(as_is[..., :3] - blender[..., :3])[both].max()
    d_expl = np.abs(explained[..., :3] - blender[..., :3])[both].max()
    _expect(d_as_is > 0.1, f"premise: Cycles shades the triangles apart (|diff| {d_as_is:.3g})",
            "library_octagon", as_is, blender, both)
    _expect(d_expl < 1e-5, f"with per-triangle normals the images agree (|diff| {d_expl:.3g})",
            "library_octagon_explained", explained, blender, both)


def test_nonplanar_flat_polygons_are_named_for_cycles():
    """A public three.js course's flat-shaded Suzanne (500 faces, many non-planar quads): Cycles'
    Phong runs were 1.93 ΔE2000 mean apart from the core, EEVEE's 0.027, and nothing said why.
    The batch names such meshes (precision.cycles_flat_triangle_notes, in the worker's notes
    where Cycles and per-pixel shading run); a planar polygon gets no note."""
    for tilt, named in ((0.35, ["Octagon"]), (0.0, [])):
        scene, _ = _sun_scene(location=(-2.0, -4.0, 3.0), cam=((0.0, -5.0, 0.3), (0.0, 0.0, 0.0)))
        verts = [(math.cos(a) * 1.4, tilt * (-1) ** k, math.sin(a) * 1.4)
                 for k, a in enumerate(np.linspace(0.0, 2.0 * math.pi, 9)[:-1] + math.pi / 8)]
        _mesh_object("Octagon", verts, [tuple(range(8))], _matte())
        core_scene, _ = extract.extract_scene(scene, shading="phong")
        notes = precision.cycles_flat_triangle_notes(core_scene)
        assert [n for n, _ in notes] == named, notes
        if named:  # the triangles that tilt, as Blender's own loop triangles give them
            me = bpy.data.objects["Octagon"].data
            me.calc_loop_triangles()
            poly = me.polygons[0].normal
            apart = sum(t.normal.angle(poly) > precision.TILT_NOTE_RADIANS for t in me.loop_triangles)
            assert 0 < apart and f"Cycles shades {apart} of its {len(me.loop_triangles)} flat triangles" in notes[0][1]


def _far_scene(offset, mode):
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = 96, 72
    o = np.asarray(offset, float)
    bs.camera(scene, location=tuple(o + (0.0, -7.5, 2.0)), target=tuple(o + (0.0, 0.0, 0.2)))
    scene.camera.data.clip_end = 100.0
    red = bs.material("Red", dict(ambient=(0.1, 0.03, 0.02), diffuse=(0.8, 0.3, 0.2), specular=(0.6, 0.6, 0.6),
                                  emission=(0.0, 0.0, 0.0), shininess=40.0))
    bs.uv_sphere("Sphere", 48, 24, tuple(o + (0.0, 0.0, 0.0)), 1.3, mat=red)
    bs.light(scene, "point", name="Lamp", location=tuple(o + (-3.0, -4.0, 4.0)),
             phong=dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0),
                        constant_attenuation=1.0, linear_attenuation=0.0, quadratic_attenuation=0.0))
    bs.set_scene_phong(scene, use_world_ambient=False, ambient=(0.1, 0.1, 0.1))
    core_scene, _ = extract.extract_scene(scene, shading=mode)
    nodes.build_phong_nodes(scene, core_scene, mode=mode)
    return scene, core_scene


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["phong", "gouraud"])
def test_far_from_origin_is_cycles_float32(mode, tmp_path):
    """Scene 22: the same sphere, camera and light at the origin and 1e5 units away (60000, 80000,
    0). The core's images are the same (it works relative to the camera, in float64 where it
    matters); Cycles' differ: its rays and triangles are float32 in world space, where the spacing
    of floats is 2^-7 = 0.0078 units at 8e4, and its image far away differs from its image at the
    origin about as much as from the core. At the origin core and Cycles agree (parity)."""
    import phong_core
    from phong_core.compare import compare

    out = {}
    for name, offset in (("origin", (0.0, 0.0, 0.0)), ("far", (6.0e4, 8.0e4, 0.0))):
        scene, core_scene = _far_scene(offset, mode)
        blender, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / f"{name}.exr")
        out[name] = (phong_core.render(core_scene).rgba, blender, core_scene.color_space)
    (core_o, bl_o, cs), (core_f, bl_f, _) = out["origin"], out["far"]
    both = (bl_o[..., 3] > 0.999) & (bl_f[..., 3] > 0.999) & (core_o[..., 3] > 0.999) & (core_f[..., 3] > 0.999)
    core_shift = np.abs(core_f - core_o)[..., :3][both].max()
    parity = compare(core_o, bl_o, cs).delta_e2000["max"]
    blender_shift = compare(bl_f, bl_o, cs).delta_e2000
    core_vs_far = compare(core_f, bl_f, cs).delta_e2000
    print(f"\n{mode}: core far-origin {core_shift:.2g}; parity at origin max ΔE {parity:.3g}; "
          f"Cycles far vs Cycles origin max ΔE {blender_shift['max']:.3g} p99 {blender_shift['p99']:.3g}; "
          f"core vs Cycles far max ΔE {core_vs_far['max']:.3g} p99 {core_vs_far['p99']:.3g}")
    _expect(core_shift < 2e-5, "the core is translation invariant", f"library_far_core_{mode}", core_f, core_o, both)
    _expect(parity < 0.15, "at the origin the images agree (as is, test_blender_parity's threshold)",
            f"library_far_origin_{mode}", core_o, bl_o)
    assert blender_shift["p99"] > 0.05, "premise: Cycles' own image changes when moved 1e5 away"
    assert core_vs_far["p99"] < 2.0 * blender_shift["p99"] and core_vs_far["max"] < 2.0 * blender_shift["max"] + 0.2


@pytest.mark.slow
def test_far_from_origin_explained_at_the_camera(tmp_path):
    """A plain Blender scene (subdivided Suzanne, Principled roughness 0.3, one point light: the
    default mapping) 5000 units from the origin, Cycles, per-pixel Phong. The batch labels it far
    from the origin (parity.far_from_origin: the float32 spacing there is 2^-11 px or more), and
    the emulation of Blender's rounding leaves its residual as it is (p99 0.34, max 4.45 on the
    issue's 5000-unit scene); re-rendered by Blender with the whole scene moved to the camera
    (parity.explain_at_camera, exact for the core), the residual vanishes to the parity level."""
    import phong_core
    from phong_core.compare import compare

    from phong_tools.oracles import parity

    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = 160, 120
    o = np.array([3000.0, 4000.0, 0.0])
    bpy.ops.mesh.primitive_monkey_add(location=tuple(o))
    suzanne = bpy.context.object
    suzanne.modifiers.new("Subdivision", "SUBSURF").levels = 2
    suzanne.modifiers["Subdivision"].render_levels = 2
    for poly in suzanne.data.polygons:
        poly.use_smooth = True
    mat = bpy.data.materials.new("Plastic")
    if mat.node_tree is None:
        mat.use_nodes = True
    principled = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    principled.inputs["Base Color"].default_value = (0.8, 0.25, 0.1, 1.0)
    principled.inputs["Roughness"].default_value = 0.3
    suzanne.data.materials.append(mat)
    bs.camera(scene, location=tuple(o + (0.4, -4.0, 0.8)), target=tuple(o))
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    scene.collection.objects.link(lamp)
    lamp.location = tuple(o + (2.0, -3.0, 3.0))
    lamp.data.energy = 1000.0
    blend = tmp_path / "suzanne_far.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))

    version = bpy.app.version_string
    core_scene, _ = extract.extract_scene(scene, shading="phong")
    label = parity.far_from_origin(core_scene)
    nodes.build_phong_nodes(scene, core_scene, mode="phong")
    far, _ = render_setup.render_blender(scene, "CYCLES", tmp_path / "far.exr")
    nodes.restore_original_materials(scene)
    explained = phong_core.render(precision.emulate(core_scene, "CYCLES", "phong")).rgba
    as_is = compare(explained, far, core_scene.color_space).delta_e2000
    at_camera = parity.explain_at_camera(blend, ["cycles"], ["phong"], version, tmp_path / "at_camera")
    moved = at_camera["cycles/phong"]
    print(f"\nfar from the origin: spacing {label['spacing_px']:.3g} px; explained as is max ΔE {as_is['max']:.3g} "
          f"p99 {as_is['p99']:.3g}; at the camera max {moved['max']:.3g} p99 {moved['p99']:.3g} "
          f"(core shift {at_camera['core_shift']:.2g}, visibility {moved['visibility_mismatch_pixels']} px)")
    assert label["far"] and label["spacing_px"] > parity.FAR_SPACING_PX
    cam = core_scene.camera
    at_origin = replace(core_scene, meshes=tuple(replace(m, positions=np.asarray(m.positions) - cam.eye) for m in core_scene.meshes),
                        camera=replace(cam, world_from_camera=np.vstack([np.hstack([cam.world_from_camera_rotation, np.zeros((3, 1))]),
                                                                         [[0.0, 0.0, 0.0, 1.0]]])))
    assert not parity.far_from_origin(at_origin)["far"], "the same scene at the camera is not far from the origin"
    assert as_is["p99"] > 0.05, "premise: the emulation does not reproduce the far-from-origin residual"
    assert at_camera["core_shift"] < 2e-5, "the core is translation invariant"
    assert moved["max"] < 0.01 and moved["p99"] < 0.001, moved  # the bundled scenes' explained Cycles bound


# ----------------------------------------------------------------------------- EEVEE
@pytest.mark.slow
def test_eevee_surface_ids_and_flat_polygons(tmp_path):
    """EEVEE (one process pays its shader compilation once): the surface ids survive its
    half-float render target (polygon indices above 2000 exact), and unlike Cycles it shades a
    flat non-planar polygon with the corner normals (the polygon normal, as extracted): as is it
    agrees with the core to EEVEE's precision, with Cycles' per-triangle normals it does not."""
    import phong_core
    from phong_core.compare import compare

    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = 96, 96
    cam = _down(bs.camera(scene, location=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0)))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2.0
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=48, y_subdivisions=48, size=2.0)  # cell edges on pixel edges
    bpy.context.object.data.materials.append(_matte())
    bs.light(scene, "directional", name="Sun", location=(0.0, 0.0, 3.0), phong=WHITE_SUN)
    core_scene, _ = extract.extract_scene(scene, shading="flat")
    report = nodes.build_surface_id_nodes(scene, core_scene)
    ids = render_setup.render_surface_ids(scene, "EEVEE", tmp_path / "ids.exr")
    obj, poly = _core_surface_objects(core_scene, phong_core.render(core_scene), report)
    assert ids[..., 1].max() > 2000
    assert (ids[..., 0] == obj).all() and (ids[..., 1] == poly).all()

    scene, _ = _sun_scene(location=(-2.0, -4.0, 3.0), cam=((0.0, -5.0, 0.3), (0.0, 0.0, 0.0)))
    verts = [(math.cos(a) * 1.4, 0.35 * (-1) ** k, math.sin(a) * 1.4)
             for k, a in enumerate(np.linspace(0.0, 2.0 * math.pi, 9)[:-1] + math.pi / 8)]
    _mesh_object("Octagon", verts, [tuple(range(8))], _matte())
    core_scene, _ = extract.extract_scene(scene, shading="phong")
    report = nodes.build_surface_id_nodes(scene, core_scene)
    ids = render_setup.render_surface_ids(scene, "EEVEE", tmp_path / "octagon_ids.exr")
    nodes.build_phong_nodes(scene, core_scene, mode="phong")
    blender, _ = render_setup.render_blender(scene, "EEVEE", tmp_path / "octagon.exr")
    for name, s, limit in (("as extracted", core_scene, 0.3), ("Cycles' triangles", precision.cycles_flat_triangles(core_scene), None)):
        res = phong_core.render(s)
        obj, poly = _core_surface_objects(s, res, report)
        c = compare(res.rgba, blender, s.color_space, same_surface=(ids[..., 0] == obj) & (ids[..., 1] == poly))
        print(f"\nEEVEE octagon, core {name}: max ΔE {c.delta_e2000['max']:.3g}, max |diff| {c.max_abs_linear:.3g}, "
              f"visibility {c.visibility_mismatch_pixels} px, coverage {c.coverage_mismatch_pixels} px")
        if limit is not None:
            assert c.delta_e2000["max"] < limit and c.max_abs_linear < 6e-3
        else:
            assert c.delta_e2000["max"] > 5.0
