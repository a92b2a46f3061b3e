"""Probe where Blender's renderers round: the evidence behind docs/blender-parity.md.

    python scripts/blender_precision_probe.py [--out out/precision]          (bpy module)
    blender -b --factory-startup -P scripts/blender_precision_probe.py -- --no-eevee   (e.g. 3.4)

Measures, on this Blender:
1. where Cycles' one sample per pixel lands (an orthographic camera over a plane, Geometry
   Position written out), for BOX filter widths 0.01 and 0.1;
2. the Geometry node's Normal on a smooth 64 x 32 UV sphere against the core's interpolation of
   the extracted corner normals: as they are, and through the 2 x 16-bit octahedral encoding;
3. Cycles' hit points on that sphere and on a parity scene (Geometry Position) against the
   exact ones: the float32 error as a plane offset in float32 spacings (precision.HIT_POINT_ULPS);
   per-pixel Phong on that sphere (the core issue's material and light): core against Cycles as
   is, with the sample offset reproduced, with the packed normals reproduced, with both, and with
   this version's conventions (precision.conventions);
4. EEVEE: its Normal against float, 10-bit rounded and 10-bit truncated corner normals; the
   precision of its render target (a constant emission) and of a FLOAT_COLOR attribute;
5. where each engine puts a polygon's edge relative to a pixel centre: cards whose left or right
   edge lies k/2048 px right of the centres of one column, k = -16..16 (which pixels they cover).
At the end, the conventions these measurements imply, against precision.conventions(this
version) ("conventions": "agrees" per field). Differences are amplified in the shader (0.5 + k (value - reference)) where EEVEE's half-float
render target would otherwise hide them.

Runs inside Blender (the bpy module, or a Blender executable through scripts/
blender_precision_probe.py, whose bootstrap makes the checkout importable). Defines one function
per measurement (``sample_offset``, ``normals``, ``hit_points``, ``phong_sphere``,
``eevee_storage``, ``edge_placement``), ``implied_conventions`` and ``main``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from pathlib import Path

import bpy
import numpy as np

from phong_core.files import write_text

ROOT = Path(__file__).resolve().parents[2]
W, H = 160, 120


def _pipeline():
    from phong_compare import extract, nodes, precision, render_setup  # noqa: PLC0415
    return extract, nodes, render_setup, precision


def _emission_tree(mat, build):
    """Replace ``mat``'s tree by [build(tree, geometry)] => [Emission] => [Output]."""
    if mat.node_tree is None:
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    geo = tree.nodes.new("ShaderNodeNewGeometry")
    em = tree.nodes.new("ShaderNodeEmission")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(build(tree, geo), em.inputs["Color"])
    tree.links.new(em.outputs[0], out.inputs["Surface"])


def _amplified(tree, value, reference, k):
    """0.5 + k (value - reference): a difference EEVEE's half-float target can show."""
    sub = tree.nodes.new("ShaderNodeVectorMath")
    sub.operation = "SUBTRACT"
    tree.links.new(value, sub.inputs[0])
    if isinstance(reference, tuple):
        sub.inputs[1].default_value = reference
    else:
        tree.links.new(reference, sub.inputs[1])
    ma = tree.nodes.new("ShaderNodeVectorMath")
    ma.operation = "MULTIPLY_ADD"
    tree.links.new(sub.outputs[0], ma.inputs[0])
    ma.inputs[1].default_value = (k, k, k)
    ma.inputs[2].default_value = (0.5, 0.5, 0.5)
    return ma.outputs[0]


def sample_offset():
    extract, nodes, render_setup, precision = _pipeline()
    out = {}
    for width in (0.01, 0.1):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        sc = bpy.context.scene
        bpy.ops.mesh.primitive_plane_add(size=40.0)
        plane = bpy.context.object
        cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
        sc.collection.objects.link(cam)
        sc.camera = cam
        cam.data.type = "ORTHO"
        cam.data.ortho_scale = 16.0
        cam.location = (0.0, 0.0, 5.0)
        sc.render.resolution_x, sc.render.resolution_y = 16, 8
        mat = bpy.data.materials.new("P")
        plane.data.materials.append(mat)
        _emission_tree(mat, lambda t, g: g.outputs["Position"])
        with render_setup.deterministic_settings(sc, "CYCLES"):
            sc.cycles.filter_width = width
            img, _ = render_setup.render_blender(sc, "CYCLES", ROOT / "out" / "precision" / "offset.exr")
        # 1 scene unit per pixel; pixel (i, j) centre at x = -8 + i + 0.5, y = 4 - (j + 0.5)
        dx = img[..., 0].astype(np.float64) + 8.0 - (np.arange(16) + 0.5)[None, :]
        dy_up = img[..., 1].astype(np.float64) - (4.0 - (np.arange(8) + 0.5)[:, None])
        out[f"width_{width}"] = {"dx_px": float(np.median(dx)), "dy_up_px": float(np.median(dy_up)),
                                 "spread_px": float(max(np.ptp(dx), np.ptp(dy_up)))}
    out["two_to_minus_11"] = 2.0 ** -11
    return out


def _sphere_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32)
    s = bpy.context.object
    for p in s.data.polygons:
        p.use_smooth = True
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    sc.collection.objects.link(cam)
    sc.camera = cam
    cam.location = (0.0, -5.0, 0.5)
    cam.rotation_euler = (math.radians(84.0), 0.0, 0.0)
    sc.render.resolution_x, sc.render.resolution_y = W, H
    mat = bpy.data.materials.new("M")
    s.data.materials.append(mat)
    return sc, mat


def _core_field(core_scene, fn):
    """Render ``fn(setup, samples) -> (3, N)`` per pixel with the core's visibility and barycentrics."""
    import phong_core  # noqa: PLC0415

    rmod = importlib.import_module("phong_core.render")
    saved = rmod.MODE_FUNCS["phong"]
    rmod.MODE_FUNCS["phong"] = fn
    try:
        return phong_core.render(core_scene, precision="float64").rgba
    finally:
        rmod.MODE_FUNCS["phong"] = saved


def _normal_minus_exact(k):
    """Per pixel: 0.5 + k (N - normalize(P)), N the interpolated normal, P on the unit sphere."""
    from phong_core.lighting import normalize  # noqa: PLC0415

    def fn(setup, samples):
        fd, b, f = setup.faces, samples.bary, samples.face
        N = normalize(fd.n_world[0][:, f] * b[0] + fd.n_world[1][:, f] * b[1] + fd.n_world[2][:, f] * b[2])
        return 0.5 + k * (N - normalize(samples.p_rel + fn.eye))
    return fn


def normals(engines):
    extract, nodes, render_setup, precision = _pipeline()
    sc, mat = _sphere_scene()
    k = 100.0
    _emission_tree(mat, lambda t, g: _amplified(t, g.outputs["Normal"], _normalized(t, g.outputs["Position"]), k))
    core_scene, _ = extract.extract_scene(sc)
    shifted = precision.cycles_sample_shift(core_scene)
    variants = {"float": lambda n: n, "octahedral 2x16": precision.octahedral_roundtrip,
                "10-bit rounded": lambda n: np.round(np.asarray(n) * 511.0) / 511.0,
                "10-bit truncated": precision.snorm10_truncate}
    out = {}
    for engine in engines:
        img, _ = render_setup.render_blender(sc, engine, ROOT / "out" / "precision" / f"normal_{engine}.exr")
        base = shifted if engine == "CYCLES" else core_scene
        row = {}
        for name, q in variants.items():
            fn = _normal_minus_exact(k)
            fn.eye = np.asarray(base.camera.eye, dtype=np.float64).reshape(3, 1)
            ref = _core_field(precision.with_normals(base, q), fn)
            both = (img[..., 3] > 0.999) & (ref[..., 3] > 0.999)
            d = np.abs(img[..., :3] - ref[..., :3])[both] / k
            row[name] = {"max": float(d.max()), "p99": float(np.percentile(d.max(-1), 99))}
        out[engine.lower()] = row
    return out


def _normalized(tree, socket):
    n = tree.nodes.new("ShaderNodeVectorMath")
    n.operation = "NORMALIZE"
    tree.links.new(socket, n.inputs[0])
    return n.outputs[0]


def hit_points():
    """Cycles' hit points against the exact ones (the core's, at Cycles' sample position): the
    Geometry node's Position written out (Cycles writes float32 exactly), on the smooth 64 x 32
    sphere and on the point-light parity scene. The error is float32 rounding of the world-space
    intersection; at grazing incidence it grows as 1 / cos, as if the triangle's plane were moved
    along its normal: reported as |dP| cos in float32 spacings of the largest world coordinate
    (camera or hit point), whose worst precision.HIT_POINT_ULPS holds."""
    from phong_core.lighting import normalize  # noqa: PLC0415

    from . import blender_scenes as bs  # noqa: PLC0415

    extract, nodes, render_setup, precision = _pipeline()
    out = {}
    for name in ("sphere", "parity"):
        if name == "sphere":
            sc, mat = _sphere_scene()
        else:
            sc = bs.parity_scene("point", False)
            mat = bpy.data.materials.new("P")
            for ob in sc.objects:
                for slot in ob.material_slots if ob.type == "MESH" else ():
                    slot.material = mat
        _emission_tree(mat, lambda t, g: g.outputs["Position"])
        core_scene, _ = extract.extract_scene(sc)
        shifted = precision.emulate(core_scene, "CYCLES", "phong")
        with render_setup.deterministic_settings(sc, "CYCLES"):
            img, _ = render_setup.render_blender(sc, "CYCLES", ROOT / "out" / "precision" / f"hit_points_{name}.exr")
        eye = np.asarray(shifted.camera.eye, dtype=np.float64).reshape(3, 1)

        def cosine(setup, samples):
            c = np.abs(np.sum(setup.faces.ng_world[:, samples.face] * normalize(-samples.p_rel), axis=0, keepdims=True))
            return np.repeat(c, 3, axis=0)

        ref = _core_field(shifted, lambda setup, samples: samples.p_rel + eye)
        cos = _core_field(shifted, cosine)[..., 0]
        both = (img[..., 3] > 0.999) & (ref[..., 3] > 0.999)
        err = np.linalg.norm(img[..., :3].astype(np.float64) - ref[..., :3], axis=-1)
        big = np.maximum(np.abs(ref[..., :3]).max(-1), np.abs(eye).max())
        ulps = err * cos / np.spacing(big.astype(np.float32)).astype(np.float64)
        out[name] = {"pixels": int(both.sum()), "max_error": float(err[both].max()),
                     "error_cos_ulps": {"max": float(ulps[both].max()), "p99": float(np.percentile(ulps[both], 99)),
                                        "median": float(np.median(ulps[both]))},
                     "spacing_at_camera": float(np.spacing(np.float32(np.abs(eye).max())))}
    out["worst_ulps"] = max(out[n]["error_cos_ulps"]["max"] for n in ("sphere", "parity"))
    out["HIT_POINT_ULPS"] = precision.HIT_POINT_ULPS
    return out


def implied_conventions(doc: dict) -> dict:
    """What this run measured, in the terms of precision.Conventions, and whether
    precision.conventions(this version) says the same."""
    _, _, _, precision = _pipeline()
    off = doc["sample_offset"]["width_0.01"]
    n = doc["normals"]["cycles"]
    got = {"cycles_sample_offset_px": [off["dx_px"], off["dy_up_px"]],
           "cycles_packed_normals": n["octahedral 2x16"]["max"] < n["float"]["max"]}
    if "eevee" in doc["normals"]:
        e = doc["normals"]["eevee"]
        got["eevee_snorm10_normals"] = min(e, key=lambda k: e[k]["max"]) == "10-bit truncated"
    if "eevee_storage" in doc:
        t = doc["eevee_storage"]["render_target"]
        got["eevee_half_target"] = t["read"] == t["float16_toward_zero"]
    c = precision.conventions(bpy.app.version)
    agree = {k: (bool(np.allclose(v, getattr(c, k), rtol=0, atol=2e-7)) if isinstance(v, list) else v == getattr(c, k))
             for k, v in got.items()}
    return {"measured": got, "precision_py": c.measured_on, "agrees": agree}


def phong_sphere():
    """The prototype's measurement: per-pixel Phong on a ~4k-triangle sphere, Cycles."""
    import phong_core  # noqa: PLC0415

    extract, nodes, render_setup, precision = _pipeline()
    sc, mat = _sphere_scene()
    mat["phong"] = {"use_phong": True, "ambient": (0.05, 0.05, 0.05), "diffuse": (0.8, 0.2, 0.1),
                    "specular": (0.5, 0.5, 0.5), "shininess": 20.0}
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    sc.collection.objects.link(lamp)
    lamp.location = (3.0, -4.0, 3.0)
    lamp.data["phong"] = {"use_phong": True}
    sc["phong"] = {"use_world_ambient": False, "ambient": (1.0, 1.0, 1.0)}
    core_scene, _ = extract.extract_scene(sc, shading="phong")
    nodes.build_phong_nodes(sc, core_scene, mode="phong")
    img, _ = render_setup.render_blender(sc, "CYCLES", ROOT / "out" / "precision" / "phong_sphere.exr")
    variants = {
        "as is": core_scene,
        "sample offset": precision.cycles_sample_shift(core_scene),
        "packed normals": precision.with_normals(core_scene, precision.octahedral_smooth_faces),
        "both": precision.emulate(core_scene, "CYCLES", "phong", packed_normals=True),
        "this version's conventions": precision.emulate(core_scene, "CYCLES", "phong"),
    }
    out = {"triangles": core_scene.triangle_count}
    for name, s in variants.items():
        ref = phong_core.render(s).rgba
        both = (img[..., 3] > 0.999) & (ref[..., 3] > 0.999)
        row = {"max_abs": float(np.abs(img[..., :3] - ref[..., :3])[both].max())}
        try:
            from phong_core.compare import delta_e2000  # noqa: PLC0415 - needs colour-science

            row["max_de2000"] = float(delta_e2000(img[..., :3][both], ref[..., :3][both]).max())
        except ImportError:
            pass
        out[name] = row
    return out


def eevee_storage():
    """EEVEE's render target (a constant) and a FLOAT_COLOR face attribute, amplified."""
    extract, nodes, render_setup, precision = _pipeline()
    sc, mat = _sphere_scene()
    me = bpy.data.objects["Sphere"].data
    attr = me.attributes.new("c", "FLOAT_COLOR", "FACE")
    value = (0.123456789, 1.7, 1e-3)
    attr.data.foreach_set("color", np.tile(np.array(value + (1.0,), np.float32), len(me.polygons)))
    out = {}

    def constant(t, g):
        c = t.nodes.new("ShaderNodeCombineXYZ")
        for i, v in enumerate(value[:1] * 3):
            c.inputs[i].default_value = v
        return c.outputs[0]

    _emission_tree(mat, constant)
    img, _ = render_setup.render_blender(sc, "EEVEE", ROOT / "out" / "precision" / "eevee_constant.exr")
    got = float(img[..., 0][img[..., 3] > 0.999][0])
    out["render_target"] = {"written": value[0], "read": got,
                            "float16_nearest": float(np.float16(value[0])),
                            "float16_toward_zero": float(precision.half_truncate(np.float32([value[0]]))[0])}
    for engine in ("CYCLES", "EEVEE"):
        def attribute(t, g):
            a = t.nodes.new("ShaderNodeAttribute")
            a.attribute_name = "c"
            return _amplified(t, a.outputs["Vector"], value, 1000.0)
        _emission_tree(mat, attribute)
        img, _ = render_setup.render_blender(sc, engine, ROOT / "out" / "precision" / f"attr_{engine}.exr")
        cov = img[..., 3] > 0.999
        dev = np.abs(img[..., :3][cov] - 0.5) / 1000.0
        out[f"attribute_{engine.lower()}"] = {"max_deviation": float(dev.max())}
    return out


def edge_placement(engines):
    """For each engine and each side, the k (edge k/2048 px right of a pixel centre) at which the
    pixel stops (left edge) or starts (right edge) being covered by the card: the exact centre
    would give 0 and 1 (a centre on a left edge is inside), Cycles' sample offset 1 and 2."""
    extract, nodes, render_setup, precision = _pipeline()
    w, h, px, col = 80, 68, 0.25, 44  # orthographic, 0.25 units per pixel; column 44 (x = 1.125)
    ks = list(range(-16, 17))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x, sc.render.resolution_y = w, h
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    sc.collection.objects.link(cam)
    sc.camera = cam
    cam.location, cam.rotation_euler = (0.0, 0.0, 10.0), (0.0, 0.0, 0.0)
    cam.data.type, cam.data.ortho_scale = "ORTHO", w * px
    card = bpy.data.materials.new("Card")
    _emission_tree(card, lambda t, g: _constant(t, (1.0, 0.0, 0.0)))
    x_c = (col + 0.5 - w / 2) * px
    for side, sign in (("left", 1.0), ("right", -1.0)):  # the card lies right of a left edge
        for i, k in enumerate(ks):
            edge = x_c + k / 2048 * px
            far = edge + sign * 4.0
            y0 = (h / 2 - 2 * i - 2) * px  # rows 2i and 2i + 1
            lo, hi = (edge, far) if sign > 0 else (far, edge)
            me = bpy.data.meshes.new(f"{side}{i}")
            me.from_pydata([(lo, y0, 1.0), (hi, y0, 1.0), (hi, y0 + 2 * px, 1.0), (lo, y0 + 2 * px, 1.0)], [], [(0, 1, 2, 3)])
            me.materials.append(card)
            ob = bpy.data.objects.new(f"{side}{i}", me)
            sc.collection.objects.link(ob)
            ob.hide_render = side != "left"
    out = {}
    for engine in engines:
        res = {}
        for side in ("left", "right"):
            for ob in sc.objects:
                if ob.type == "MESH":
                    ob.hide_render = not ob.name.startswith(side)
            img, _ = render_setup.render_blender(sc, engine, ROOT / "out" / "precision" / f"edge_{engine}_{side}.exr")
            covered = [k for i, k in enumerate(ks) if img[2 * i + 1, col, 3] > 0.5]
            res[side] = {"covered_k": covered,
                         "flip_at_k": (max(covered) + 1) if side == "left" else min(covered)}
        out[engine.lower()] = res
    return out


def _constant(tree, rgb):
    c = tree.nodes.new("ShaderNodeCombineXYZ")
    for i, v in enumerate(rgb):
        c.inputs[i].default_value = v
    return c.outputs[0]


def main(argv=None) -> int:
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/precision")
    ap.add_argument("--no-eevee", action="store_true", help="Cycles only (no GPU / EGL available)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    engines = ["CYCLES"] + ([] if args.no_eevee else ["EEVEE"])
    doc = {"blender": bpy.app.version_string, "sample_offset": sample_offset(), "normals": normals(engines),
           "hit_points": hit_points(), "phong_sphere": phong_sphere(), "edge_placement": edge_placement(engines)}
    if not args.no_eevee:
        doc["eevee_storage"] = eevee_storage()
    doc["conventions"] = implied_conventions(doc)
    write_text(out / "precision.json", json.dumps(doc, indent=1))
    print(json.dumps(doc, indent=1))
    return 0

