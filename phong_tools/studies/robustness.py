"""Measure the bounds reported in docs/robustness.md (the hard cases of issue 6).

Every number is computed here from the same scenes the tests use (tests/test_stability_*.py,
their scenes in phong_tools.oracles.stability_lighting and phong_tools.oracles.stability_precision): float32
against float64 renders, renders against the independent float64 equation
(phong_tools.oracles.reference.equation), and, for the two precision fixes, the float32
Moller-Trumbore the renderer used before (re-implemented below) against the float64 one it
uses now.

    python scripts/robustness.py            # prints the measured table
    python scripts/robustness.py --write    # also replaces the 'measured' section of docs/robustness.md

Defines ``measure`` (the rows), one function per case, ``float32_moller_trumbore``,
``table`` and ``main``.
"""

from __future__ import annotations

import argparse
import importlib
import time
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import numpy as np

from phong_core import render
from phong_core.builders import benchmark_scene
from phong_core.scene import Light, Material
from phong_tools.oracles import stability_lighting as tl
from phong_tools.oracles import stability_precision as tp
from phong_tools.studies.doc_sections import replace_section
from phong_tools.oracles.reference import equation
from phong_tools.oracles.simple_scenes import down_camera, mesh, quad, scene

ROOT = Path(__file__).resolve().parents[2]
bary_mod = importlib.import_module("phong_core.barycentrics")


def _render(sc, prec, **kw):
    return render(sc, precision=prec, plan="full", **kw).rgba


def max_abs(a, b, mask=None):
    m = (a[..., 3] == 1) if mask is None else mask
    return float(np.abs(a[..., :3].astype(np.float64) - b[..., :3])[m].max())


@contextmanager
def float32_moller_trumbore():
    """The renderer's ray-triangle step as it was before commit 19a2a10: Moller-Trumbore all in
    float32, for rays from the eye (perspective) as for the others."""
    saved = bary_mod.ray_barycentrics, bary_mod.eye_ray_barycentrics

    def mt32(o_rel, d_rel, faces, face, arithmetic=None):
        return saved[0](o_rel, d_rel, faces, face, np.float32)

    def eye32(d_rel, faces, face, band=None, slot=None):
        return saved[0](None, d_rel, faces, face, np.float32)

    bary_mod.ray_barycentrics, bary_mod.eye_ray_barycentrics = mt32, eye32
    try:
        yield
    finally:
        bary_mod.ray_barycentrics, bary_mod.eye_ray_barycentrics = saved


# ----------------------------------------------------------------------------- measurements
def far_from_origin():
    worst = 0.0
    for off in tp.OFFSETS:
        for mode in ("flat", "gouraud", "phong"):
            worst = max(worst, tp.precision_error(tp.sphere_scene(off, mode))[0])
    # what world-space float32 would do: positions rounded to float32 in world coordinates
    off = np.array([1e5, 1e5, 1e5])
    sc = tp.sphere_scene(off, "phong")
    m = sc.meshes[0]
    naive = replace(sc, meshes=(replace(m, positions=m.positions.astype(np.float32).astype(np.float64)),),
                    lights=tuple(replace(l, position=tuple(np.float32(l.position).astype(float))) for l in sc.lights),
                    camera=replace(sc.camera, world_from_camera=np.where(
                        np.arange(4) == 3, sc.camera.world_from_camera.astype(np.float32), sc.camera.world_from_camera)))
    naive_err = tp.rel_error(_render(naive, "float64"), _render(sc, "float64"))
    return worst, naive_err


def camera_far():
    sc = tp.sphere_scene((0.0, 0.0, 0.0), "phong", camera_distance=1e5, lens=50.0 * 1e5 / 4.0)
    err, _, _ = tp.precision_error(sc)
    return err, render(sc).stats["precision"]


def huge_faces():
    now, before = 0.0, 0.0
    for size in (1e3, 1e5, 1e6):
        for tilt in (0.0, 0.3):
            sc = tp.huge_plane(size, tilt)
            b = _render(sc, "float64")
            now = max(now, tp.rel_error(_render(sc, "float32"), b))
            with float32_moller_trumbore():
                before = max(before, tp.rel_error(_render(sc, "float32"), b))
    return now, before


def slivers():
    light = Light(type="point", position=(0.4, 0.3, 1.5))
    mat = Material(ambient=(0.1,) * 3, diffuse=(0.6, 0.5, 0.4), specular=(0.5,) * 3, shininess=40.0)
    two = mesh([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]], [[0, 1, 2], [0, 2, 3]])
    ref = _render(scene([two], [mat], [light], down_camera(5.0), 64, 64, ambient=(0.2,) * 3), "float64")
    sc = scene([tp.sliver_fan(5000)], [mat], [light], down_camera(5.0), 64, 64, ambient=(0.2,) * 3)
    now = max_abs(_render(sc, "float32"), ref)
    with float32_moller_trumbore():
        before = max_abs(_render(sc, "float32"), ref)
    return now, before


def benchmark():
    from phong_core import Renderer

    r = Renderer(benchmark_scene())
    b = r.render(precision="float64").rgba
    cov = b[..., 3] == 1
    a = r.render(precision="float32").rgba
    d = np.abs(a - b).max(-1)[cov]
    with float32_moller_trumbore():
        old = np.abs(r.render(precision="float32").rgba - b).max(-1)[cov]
    # cost of the float64 intersection: fastest of 5 float32 renders each way (the minimum is
    # the least disturbed by other load on the machine)
    t_new, t_old = [], []
    for _ in range(5):
        t = time.perf_counter(); r.render(precision="float32"); t_new.append(time.perf_counter() - t)
        with float32_moller_trumbore():
            t = time.perf_counter(); r.render(precision="float32"); t_old.append(time.perf_counter() - t)
    return float(d.max()), float(np.percentile(d, 99.9)), float(old.max()), min(t_new), min(t_old)


def shininess():
    out = {}
    light = Light(type="point", position=(0.0, 0.0, 1.0), diffuse=(0.8, 0.8, 0.8), specular=(1.0, 1.0, 1.0))
    P = tl.hits()
    for n in (0.0, 0.5, 2.5, 1e4, 1e6):
        mat = replace(tl.MAT, shininess=n)
        sc = tl.plane_scene([light], mat)
        ref = equation(P, tl.UP, tl.EYE, mat, [light], (0.2, 0.2, 0.2))
        out[n] = (max_abs(_render(sc, "float64", shading="phong"), ref), max_abs(_render(sc, "float32", shading="phong"), ref))
    return out


def spot_exponents():
    out = {}
    P = tl.hits()
    for e in (128.0, 500.0, 1e4, 1e6):
        light = tl.spot(40.0, e, position=(0.2, -0.1, 1.5))
        sc = tl.plane_scene([light])
        ref = equation(P, tl.UP, tl.EYE, tl.MAT, [light], (0.2, 0.2, 0.2))
        L = (P - light.position) / np.linalg.norm(P - light.position, axis=-1, keepdims=True)
        ok = np.abs(-L[..., 2] - np.cos(np.radians(40.0))) > 1e-9
        out[e] = (max_abs(_render(sc, "float64", shading="phong"), ref, ok),
                  max_abs(_render(sc, "float32", shading="phong"), ref, ok))
    return out


def grazing_view():
    out = {}
    for spec in ("phong", "blinn"):
        sc, ref, hit, nv = tl.grazing_view_case(spec)
        out[spec] = tuple(max_abs(img, ref, (img[..., 3] == 1) & hit)
                          for img in (_render(sc, "float64"), _render(sc, "float32")))
    return out, float(nv[hit].min())


def light_near_surface():
    out = {}
    for h in (1e-6, 1e-3, 1e-2):
        light = Light(type="point", position=(0.0, 0.0, h), ambient=(0.05,) * 3, quadratic_attenuation=1.0,
                      constant_attenuation=0.0)
        sc = tl.plane_scene([light])
        a, b = _render(sc, "float32", shading="phong"), _render(sc, "float64", shading="phong")
        out[h] = (tp.rel_error(a, b), render(sc).stats["precision"])
    return out


def cancelling_normals():
    q = quad(half=3.0)
    out = {}
    for delta in (1e-3, 1e-6):
        left, right = np.array([-1.0, 0.0, delta]), np.array([1.0, 0.0, delta])
        corner = {0: left, 1: right, 2: right, 3: left}
        m = replace(q, corner_normals=np.array([[corner[int(v)] for v in t] for t in q.triangles]))
        sc = scene([m], [tl.MAT], [tl.LIGHT], down_camera(tl.H_CAM), tl.RES, tl.RES, ambient=(0.2,) * 3)
        out[delta] = max_abs(_render(sc, "float32", shading="phong"), _render(sc, "float64", shading="phong"))
    return out


def measure():
    t0 = time.perf_counter()
    far, naive = far_from_origin()
    cam_err, cam_prec = camera_far()
    huge_now, huge_before = huge_faces()
    sl_now, sl_before = slivers()
    bm = benchmark()
    sh = shininess()
    sp = spot_exponents()
    gv, nv_min = grazing_view()
    ln = light_near_surface()
    cn = cancelling_normals()
    rows = [
        ("Geometry 1e5 - 1.7e6 units from the origin, camera and light beside it (all modes)",
         "float32 within 1e-4 relative of float64", f"{far:.2e} relative (world-space float32 instead of camera-relative: {naive:.2e})",
         "test_stability_precision::test_far_from_the_origin_float32_within_1e4_of_float64"),
        ("Camera 1e5 units from the geometry (1e6 mm lens), light 3 units from it",
         "auto precision switches to float64", f"float32 would err by {cam_err:.2e} relative; auto chose {cam_prec}",
         "test_stability_precision::test_camera_far_from_the_geometry_switches_to_float64"),
        ("Huge faces (2e3 - 2e6 units) 1 unit under the camera",
         "float32 within 2e-5 relative of float64", f"{huge_now:.2e} (float32 intersection before 19a2a10: {huge_before:.2e})",
         "test_stability_precision::test_huge_face_near_the_camera"),
        ("Square fanned into 5000 slivers (aspect ~3500)",
         "both precisions within 5e-5 of the 2-triangle square", f"float32 {sl_now:.2e} (before 19a2a10: {sl_before:.2e})",
         "test_stability_precision::test_sliver_fan"),
        ("Benchmark scene, 783k triangles, 1920x1080, Phong",
         "float32 vs float64", f"max {bm[0]:.2e}, 99.9th percentile {bm[1]:.2e} (before 19a2a10: max {bm[2]:.2e}); "
                              f"float32 render {bm[3]:.2f} s vs {bm[4]:.2f} s with the float32 intersection (fastest of 5)",
         "(scripts/robustness.py)"),
        ("Shininess n = 0, 0.5, 2.5, 1e4, 1e6 (mirror direction on a pixel)",
         "float64 = equation to 1e-6; float32 within n 16 2^-24 Ks Is",
         "; ".join(f"n={n:g}: f64 {a:.1e}, f32 {b:.1e}" for n, (a, b) in sh.items()),
         "test_stability_lighting::test_shininess_extremes"),
        ("Spot exponent 128 .. 1e6, cut-off 40",
         "float64 = equation to 1e-6; float32 within e 8 2^-24",
         "; ".join(f"e={e:g}: f64 {a:.1e}, f32 {b:.1e}" for e, (a, b) in sp.items()),
         "test_stability_lighting::test_spot_exponent_zero_and_beyond_128, ::test_spot_cutoff_ninety_is_a_half_space"),
        (f"Grazing view (N.V down to {nv_min:.1e})", "float64 = equation to 1e-7; float32 within 1e-4",
         "; ".join(f"{k}: f64 {a:.1e}, f32 {b:.1e}" for k, (a, b) in gv.items()),
         "test_stability_lighting::test_grazing_view"),
        ("Point light h above the surface, kq = 1 (1/d^2), 5 units from the camera",
         "auto picks float64 where float32 cannot resolve h",
         "; ".join(f"h={h:g}: float32 error {e:.1e} relative, auto {p}" for h, (e, p) in ln.items()),
         "test_stability_lighting::test_point_light_on_or_near_the_surface"),
        ("Phong normals cancelling to length delta",
         "float32 vs float64 (ill-conditioned: direction error ~ 2^-24 / delta)",
         "; ".join(f"delta={d:g}: {e:.1e}" for d, e in cn.items()),
         "test_stability_lighting::test_interpolated_normals_that_nearly_cancel"),
    ]
    return rows, time.perf_counter() - t0


def table(rows) -> str:
    out = ["| case | property | measured | test |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | `{d}` |" for a, b, c, d in rows]
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="update the 'measured' section of docs/robustness.md")
    args = ap.parse_args(argv)
    rows, secs = measure()
    text = table(rows)
    print(text)
    print(f"\n({secs:.1f} s)")
    if args.write:
        replace_section(ROOT / "docs" / "robustness.md", "measured",
                        f"Generated by `python scripts/robustness.py --write` ({time.strftime('%Y-%m-%d')}, "
                        f"this 2-core machine).\n\n{text}")
        print("wrote docs/robustness.md (measured section)")

