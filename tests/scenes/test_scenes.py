"""The scene library blend_scenes/: every file opens and extracts, every scene is rendered, and
each scene shows what blend_scenes/README.md says it shows: the library itself, determinism
and versions, the row scenes and the shading modes (test_scenes_lights.py: lights, fog, the
hard cases, the plain and benchmark scenes).

Expected values come from the scenes' definitions (the numbers in phong_tools/scenes/, which
the README states) and closed forms written out here: the course's equation at one point,
Lambert ratios, the spot and fog formulas, pinhole projection, polygon areas, the course's mean
vertex normals and Blender's angle-weighted ones, linear superposition of lights. Nothing here
calls the core's camera, lighting or fog code to compute an expectation.

The .blend files are opened in child processes (the bpy module of this venv, and Debian's
Blender 3.4 when installed), never in the pytest process: opening a file replaces Blender's
global state. The children save the extracted core scenes (phong_core.scenefile) and a facts
file; the tests render those scenes with the core.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from phong_core import load_scene
from phong_tools.scenes import SCENES
from phong_tools.scenes.course import MISSED_EYE, MISSED_POINT, MISSED_TRIANGLE
from phong_tools.scenes.layout import ROW4_X, ROW5_X, ROW_RES, ROW_SCALE
from phong_tools.scenes.lights import TOP_RES
from phong_tools.scenes.publish import MODE_THUMB_WIDTH, THUMB_WIDTH, thumb_names
from tests.scenes.scene_library import (HOW_TO_GET_BLENDER, LIBRARY, MAKE, NAMES, ROOT, SPECS, _SCENES, _child_env, _render,
                                        PX, _unique, blender34, covered, extract_all, generate, render,
                                        row_windows)
from tests.support.helpers import assert_image_close


# ----------------------------------------------------------------------------- the library itself
def test_library_files_match_the_generator():
    on_disk = sorted(p.stem for p in LIBRARY.glob("*.blend"))
    assert on_disk == sorted(NAMES), \
        f"blend_scenes/ and the registry (phong_tools.scenes) disagree: {set(on_disk) ^ set(NAMES)}"
    total = sum(p.stat().st_size for p in LIBRARY.rglob("*") if p.is_file())
    assert total < 5 * 1024 * 1024, f"blend_scenes/ is {total / 1e6:.1f} MB: keep it a few MB"
    assert max(p.stat().st_size for p in LIBRARY.glob("*.blend")) < 300 * 1024


def test_readme_table_has_every_scene_and_thumbnail():
    text = (LIBRARY / "README.md").read_text(encoding="utf-8")
    for spec in SCENES:
        row = next((ln for ln in text.splitlines() if ln.startswith(f"| [`{spec.name}`]({spec.name}.blend)")), None)
        assert row is not None, f"README has no row for {spec.name}"
        for thumb, _mode in thumb_names(spec):
            path = LIBRARY / "thumbs" / thumb
            assert f"(thumbs/{thumb})" in row, f"README row of {spec.name} lacks {thumb}"
            data = path.read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
            width = int.from_bytes(data[16:20], "big")
            assert width == (MODE_THUMB_WIDTH if spec.modes else THUMB_WIDTH), f"{path}: width {width}"
            assert len(data) < 60 * 1024


def test_make_scenes_rejects_bad_arguments(tmp_path):
    r = subprocess.run([sys.executable, str(MAKE), "--out", str(tmp_path / "x"), "--only", "no_such_scene"],
                       capture_output=True, text=True, timeout=120, cwd=ROOT, env=_child_env())
    assert r.returncode == 2 and "unknown scene 'no_such_scene'" in r.stderr, r.stderr
    assert not (tmp_path / "x").exists()


def test_registry_holds_each_scenes_settings():
    """Per-scene settings are arguments of the decorator: the spot sweeps are top views, the
    benchmark is full HD, every other scene has the row resolution."""
    assert NAMES == sorted(NAMES) and len(set(NAMES)) == len(NAMES) == 34
    other = {n: s.resolution for n, s in SPECS.items() if s.resolution != ROW_RES}
    assert other == {"14_spot_cutoff_sweep": TOP_RES, "15_spot_exponent_sweep": TOP_RES, "32_benchmark": (1920, 1080)}
    assert [n for n, s in SPECS.items() if s.modes] == ["07_shading_spheres", "08_shading_suzanne",
                                                         "09_gouraud_missed_highlight", "26_hard_ngons_concave"]
    groups = [s.group for s in SCENES]
    assert groups == ["course"] * 20 + ["hard"] * 8 + ["plain"] * 3 + ["benchmark"] + ["npr"] + ["fog_culling"]


@pytest.mark.slow
def test_a_file_is_replaced_only_when_its_content_changed(tmp_path):
    """Blender never writes the same bytes twice: a second run keeps the first run's file, a run
    that finds another content recorded in facts.json replaces it."""
    name = "12_light_directional"
    out = tmp_path / "lib"

    def run():
        r = subprocess.run([sys.executable, str(MAKE), "--out", str(out), "--only", name], capture_output=True,
                           text=True, timeout=300, cwd=ROOT, env=_child_env())
        assert r.returncode == 0, f"make_scenes.py failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
        return r.stdout, (out / f"{name}.blend").read_bytes()

    log, first = run()
    assert f"{name}.blend  written" in log
    assert (out / "README.md").exists() and (out / "thumbs" / f"{name}.png").exists()
    log, second = run()
    assert f"{name}.blend  unchanged" in log and second == first
    facts_path = out / "thumbs" / "facts.json"
    facts = json.loads(facts_path.read_text())
    facts[name]["content"] = "0" * 64
    facts_path.write_text(json.dumps(facts))
    log, third = run()
    assert f"{name}.blend  written" in log and third != first
    assert sorted(p.name for p in out.iterdir()) == [f"{name}.blend", "README.md", "thumbs"], "no staging left behind"


@pytest.mark.slow
def test_blender_option_saves_with_that_blender(tmp_path):
    """--blender runs the entry point inside that Blender (through the bootstrap), also with --no-thumbs."""
    exe = blender34()
    if exe is None:
        pytest.skip(f"no Blender 3.4 executable: {HOW_TO_GET_BLENDER}")
    name = "07_shading_spheres"
    r = subprocess.run([sys.executable, str(MAKE), "--blender", exe, "--out", str(tmp_path / "lib"), "--no-thumbs",
                        "--only", name], capture_output=True, text=True, timeout=300, cwd=ROOT, env=_child_env())
    assert r.returncode == 0, f"make_scenes.py failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    assert sorted(p.name for p in (tmp_path / "lib").iterdir()) == [f"{name}.blend"]
    facts = extract_all([tmp_path / "lib" / f"{name}.blend"], tmp_path / "x")
    assert facts[name]["file_version"][:2] == [3, 4], f"not saved by Blender 3.4: {facts[name]['file_version']}"


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "32_benchmark" else n for n in NAMES])
def test_scene_extracts_and_renders(library, name):
    """Each scene: opened with scripts disabled, extracted, rendered by the core (finite, non-empty)."""
    scene, facts = library[name]
    assert scene.meshes and scene.lights, f"{name}: no meshes or no lights extracted"
    res = None if name != "32_benchmark" else (480, 270)
    img = render(library, name, resolution=res)
    cov = covered(img)
    assert img.shape[:2] == ((scene.render.height, scene.render.width) if res is None else res[::-1])
    assert (scene.render.width, scene.render.height) == SPECS[name].resolution
    assert cov.mean() > 0.02, f"{name}: only {cov.mean():.1%} of the image is covered"
    assert (img[..., :3] >= 0).all()
    assert np.abs(img[cov][:, :3] - scene.background).max() > 0.05, f"{name}: the objects are invisible on the background"
    assert np.allclose(img[~cov][:, :3], scene.background), f"{name}: uncovered pixels are not the background"
    assert not facts["skipped"], f"{name}: the extraction left things out: {facts['skipped']}"
    assert facts["file_version"][:2] == [3, 4], f"{name} was not saved by Blender 3.4 ({facts['file_version']})"
    stored = {k: v["stored"] for k, v in facts["ids"].items()}
    phong = {k: v["values"].get("use_phong", True) for k, v in facts["ids"].items()}
    if SPECS[name].group == "plain":
        assert not any(stored.values()), f"{name}: a plain scene carries Phong properties: {stored}"
    else:
        assert all(stored.values()), f"{name}: IDs without stored Phong properties: {[k for k, v in stored.items() if not v]}"
        assert all(phong.values()), f"{name}: use_phong off on {[k for k, v in phong.items() if not v]}"


# ----------------------------------------------------------------------------- determinism, versions
@pytest.mark.slow
def test_generator_is_deterministic_and_the_library_is_current(library, tmp_path):
    """Two runs (bpy module) give identical scenes; both match the committed files (saved by 3.4)."""
    runs = []
    for k in (1, 2):
        generate(tmp_path / f"run{k}")
        runs.append(extract_all(sorted((tmp_path / f"run{k}").glob("*.blend")), tmp_path / f"x{k}"))
    assert sorted(runs[0]) == sorted(runs[1]) == sorted(NAMES)
    for name in NAMES:
        a = (tmp_path / "x1" / name / "scene.json").read_text()
        b = (tmp_path / "x2" / name / "scene.json").read_text()
        assert json.loads(a) == json.loads(b), f"{name}: scene differs between two runs"
        za, zb = np.load(tmp_path / "x1" / name / "scene.npz"), np.load(tmp_path / "x2" / name / "scene.npz")
        assert sorted(za.files) == sorted(zb.files)
        for key in za.files:
            assert np.array_equal(za[key], zb[key]), f"{name}: array {key} differs between two runs"
    # The committed files against a fresh generation: same records and, as images, the same scene.
    for name in NAMES:
        fresh = load_scene(tmp_path / "x1" / name / "scene.json")
        committed = library[name][0]
        assert fresh.triangle_count == committed.triangle_count, name
        assert len(fresh.lights) == len(committed.lights), name
        for la, lb in zip(fresh.lights, committed.lights):
            assert la.type == lb.type and np.allclose(la.position, lb.position, atol=1e-5), (name, la, lb)
            assert np.allclose(la.diffuse, lb.diffuse, rtol=1e-6), (name, la, lb)
        assert np.allclose(fresh.camera.world_from_camera, committed.camera.world_from_camera, atol=1e-5), name
        if SPECS[name].group != "plain":  # Principled BSDF defaults differ between 3.4 and 5.x (IOR 1.45 / 1.5)
            assert fresh.materials == committed.materials, name
        _SCENES[f"fresh:{name}"] = fresh
        res = (160, 90) if name == "32_benchmark" else None
        a = _render(f"fresh:{name}", None, res, 1, "minimal", ())
        b = render(library, name, resolution=res)
        both = covered(a) & covered(b)
        assert (covered(a) != covered(b)).mean() < 0.002, f"{name}: coverage differs from a fresh generation"
        if SPECS[name].group != "plain":
            assert_image_close(f"test_scenes/current-{name}", a, b, both, atol=2e-3)


@pytest.mark.slow
def test_every_file_opens_and_extracts_in_blender_34(library, tmp_path):
    exe = blender34()
    if exe is None:
        pytest.skip(f"no Blender 3.4 executable: {HOW_TO_GET_BLENDER}")
    facts = extract_all(sorted(LIBRARY.glob("*.blend")), tmp_path, blender=exe)
    assert sorted(facts) == sorted(NAMES)
    assert facts[NAMES[0]]["blender"][:2] == [3, 4], f"{exe} is Blender {facts[NAMES[0]]['blender']}, not 3.4"
    normal_err = {}
    for name in NAMES:
        old = load_scene(tmp_path / name / "scene.json")
        new = library[name][0]
        assert old.triangle_count == new.triangle_count, name
        for ma, mb in zip(old.meshes, new.meshes):
            assert ma.name == mb.name and np.allclose(ma.positions, mb.positions, atol=1e-4), (name, ma.name)
            # Blender 3.4 splits two non-planar quads of Suzanne's chin along the other diagonal (the
            # split Cycles 3.4 renders, which extraction reads: docs/blender-parity.md section 8);
            # every polygon still covers the same vertices
            split = ~(ma.triangles == mb.triangles).all(axis=1)
            allowed = {162, 163} if ma.name.startswith("Suzanne") else set()
            assert set(np.unique(ma.polygon_index[split]).tolist()) <= allowed, (name, ma.name)
            for poly in np.unique(ma.polygon_index[split]):
                assert set(ma.triangles[ma.polygon_index == poly].ravel()) == set(mb.triangles[mb.polygon_index == poly].ravel())
            if split.any():
                continue  # corner normals follow the split
            groups = library[name][1]["objects"].get(ma.name, {}).get("node_groups", [])
            if any(g.startswith("UVSphere") for g in groups):
                # The UV Sphere node gives its mesh the exact sphere normals, in 3.4 too (Cycles 3.4
                # renders them; extraction reads them from the evaluated mesh, not its copy's
                # recomputed angle-weighted ones, 2.7 degrees off on the 10x5 sphere).
                radial = mb.positions - mb.positions.mean(axis=0)
                radial /= np.linalg.norm(radial, axis=1, keepdims=True)
                assert _angle(mb.corner_normals, radial[mb.triangles]).max() < 0.05, (name, ma.name)
                assert _angle(ma.corner_normals, radial[ma.triangles]).max() < 0.05, (name, ma.name)
                continue
            normal_err[f"{name}/{ma.name}"] = float(_angle(ma.corner_normals, mb.corner_normals).max())
        assert [lt.type for lt in old.lights] == [lt.type for lt in new.lights], name
        for la, lb in zip(old.lights, new.lights):
            assert np.allclose(la.diffuse, lb.diffuse, rtol=1e-6) and la.spot_cutoff == pytest.approx(lb.spot_cutoff)
        if SPECS[name].group != "plain":
            assert old.materials == new.materials and old.fog == new.fog and old.shading == new.shading, name
        else:
            assert [m.diffuse for m in old.materials] == [m.diffuse for m in new.materials], name
    assert max(normal_err.values()) < 0.1, {k: v for k, v in normal_err.items() if v >= 0.1}


# ----------------------------------------------------------------------------- row scenes
def test_ambient_only_is_flat_ka_times_ia(library):
    img = render(library, "01_ambient_only")
    colours = np.unique(img[covered(img)][:, :3].round(6), axis=0)
    ka = np.array([(0.8, 0.35, 0.2), (0.2, 0.45, 0.8), (0.3, 0.7, 0.3)]) * 1.0  # Ia = 1
    assert len(colours) == 3, f"ambient only should give exactly three colours (one per object), got {len(colours)}"
    assert np.allclose(np.sort(colours, axis=0), np.sort(ka, axis=0), atol=1e-6), colours


def test_diffuse_sweep_scales_with_kd(library):
    kd = (0.2, 0.4, 0.6, 0.8, 1.0)
    wins, both = row_windows(render(library, "02_diffuse_kd_sweep"), ROW5_X)
    ref = wins[-1]
    lit = both & (ref[..., 0] > 0.01)
    assert ref[lit].max() > 0.99, "Kd = 1 sphere should reach Isd Kd cos 0 = 1 where N = L"
    assert np.all(ref[both & ~lit] < 0.01), "Ka = 0: the unlit side is black"
    for w, k in zip(wins, kd):
        assert_image_close(f"test_scenes/kd-{k}", w, ref * k, lit, atol=2e-5, rtol=1e-4)


def test_diffuse_ambient_sweep_keeps_ka_ia_on_the_dark_side(library):
    kd = (0.15, 0.3, 0.45, 0.6, 0.75)
    wins, both = row_windows(render(library, "03_diffuse_ambient_kd_sweep"), ROW5_X)
    for w in wins:
        assert abs(w[both].min() - 0.2) < 1e-6, "the unlit side is Ka Ia = 0.2"
    diff_ref = (wins[-1] - 0.2) / kd[-1]
    for w, k in zip(wins, kd):
        assert_image_close(f"test_scenes/kd-ambient-{k}", (w - 0.2) / k, diff_ref, both, atol=5e-5)


def test_specular_highlight_shrinks_as_n_grows(library):
    scale = 4
    img = render(library, "04_specular_n_sweep", resolution=(ROW_RES[0] * scale, ROW_RES[1] * scale))
    # Without the specular term I <= Ka Ia + Kd (cos theta <= 1): brighter pixels are highlight.
    limit = 0.1 * 1.0 + 0.35 + 0.01  # red channel
    counts = []
    for x in ROW5_X:
        c = int((x + ROW_SCALE / 2) * PX * scale)
        win = img[:, c - 30 * scale:c + 30 * scale, 0]
        counts.append(int((win > limit).sum()))
    assert all(a > b for a, b in zip(counts, counts[1:])), f"highlight pixel counts for n = 1..1000: {counts}"
    assert counts[-1] >= 1, "n = 1000 still has a highlight at 4x resolution"


def test_phong_sum_is_ambient_plus_diffuse_plus_specular(library):
    (a, d, s, total), both = row_windows(render(library, "05_phong_sum"), ROW4_X)
    assert_image_close("test_scenes/phong-sum", total, a + d + s, both, atol=1e-5)
    assert s[both].max() > 0.4 and d[both].max() > 0.5


def test_gl_example_light_colour_and_ambient(library):
    img = render(library, "06_course_gl_example")
    cov = covered(img)
    left, right = cov.copy(), cov.copy()
    left[:, 160:] = False
    right[:, :160] = False
    L, R = img[left][:, :3], img[right][:, :3]
    # Light (1, 0.2, 0.2) on white materials: G = B = 0.2 R; OpenGL's material adds Isa Ka = 0.5 x 0.2.
    assert np.allclose(L[:, 1], 0.2 * L[:, 0], atol=1e-6) and np.allclose(L[:, 2], L[:, 1], atol=1e-6)
    assert np.allclose(R[:, 1] - 0.1, 0.2 * (R[:, 0] - 0.1), atol=1e-6)
    assert R.min() >= 0.1 - 1e-6 and L[:, 1].min() < 0.05


# ----------------------------------------------------------------------------- shading modes
def test_flat_gouraud_phong_on_spheres(library):
    flat = render(library, "07_shading_spheres", "flat")
    gour = render(library, "07_shading_spheres", "gouraud")
    phong = render(library, "07_shading_spheres", "phong")
    low, high = covered(flat).copy(), covered(flat).copy()
    low[:, 160:] = False
    high[:, :160] = False
    assert _unique(flat[low][:, :3]) <= 10 * 5, "flat shading: at most one colour per face of the 10x5 sphere"
    err_low = np.abs(gour - phong)[low & covered(gour)][:, :3].mean()
    err_high = np.abs(gour - phong)[high & covered(gour)][:, :3].mean()
    assert err_low > 3 * err_high, f"Gouraud vs Phong: low-poly {err_low:.4f} should differ much more than high-poly {err_high:.4f}"


def test_flat_suzanne_has_one_colour_per_face(library):
    flat = render(library, "08_shading_suzanne", "flat")
    phong = render(library, "08_shading_suzanne", "phong")
    n_flat, n_phong = _unique(flat[covered(flat)][:, :3]), _unique(phong[covered(phong)][:, :3])
    assert n_flat <= 500 < n_phong, (n_flat, n_phong)


def test_gouraud_misses_the_highlight_inside_the_triangle(library):
    scene = library["09_gouraud_missed_highlight"][0]
    (light,) = scene.lights
    eye, P, N = np.array(MISSED_EYE), np.array(MISSED_POINT), np.array([0.0, 0.0, 1.0])
    ka = kd = np.array([0.2, 0.3, 0.5])
    ks, n, ia = 0.8, 60.0, 0.2

    def phong_at(p):  # the course's equation, written out
        L = np.array(light.position) - p
        L /= np.linalg.norm(L)
        V = (eye - p) / np.linalg.norm(eye - p)
        R = 2 * N.dot(L) * N - L
        return ka * ia + kd * max(N.dot(L), 0) + ks * max(R.dot(V), 0) ** n * (N.dot(L) > 0)

    Lm = (np.array(light.position) - P) / np.linalg.norm(np.array(light.position) - P)
    assert (2 * N.dot(Lm) * N - Lm).dot((eye - P) / np.linalg.norm(eye - P)) == pytest.approx(1.0, abs=1e-6), \
        "the light sits on the mirror ray through MISSED_POINT"
    peak = phong_at(P)
    corners = np.max([phong_at(np.array(c)) for c in MISSED_TRIANGLE], axis=0)
    g = render(library, "09_gouraud_missed_highlight", "gouraud")
    p = render(library, "09_gouraud_missed_highlight", "phong")
    g_max, p_max = g[covered(g)][:, :3].max(axis=0), p[covered(p)][:, :3].max(axis=0)
    assert np.all(g_max <= corners + 1e-4), f"Gouraud interpolates the corners: max {g_max} > corners {corners}"
    assert np.all(p_max >= peak - 0.03), f"Phong shows the highlight: max {p_max}, expected about {peak}"
    assert g_max[2] < 0.6 * peak[2]


def _face_normals(mesh):
    p = mesh.positions[mesh.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _angle(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1, 1)))


def test_vertex_normals_course_mean_vs_blender_angle_weighted(library):
    scene = library["10_vertex_normals_mean_vs_angle"][0]
    meshes = {m.name: m for m in scene.meshes}
    course, blender = meshes["CourseMeanNormals"], meshes["BlenderAngleNormals"]
    for mesh, kind in ((course, "mean"), (blender, "angle")):
        fn = _face_normals(mesh)
        acc = np.zeros_like(mesh.positions)
        for f, tri in enumerate(mesh.triangles):
            for c in range(3):
                if kind == "mean":  # course 4.1.1: N = (N1 + ... + Nk) / k
                    w = 1.0
                else:  # the angle of the face at this corner
                    p0, p1, p2 = (mesh.positions[tri[(c + k) % 3]] for k in range(3))
                    u, v = p1 - p0, p2 - p0
                    w = math.acos(np.clip(u.dot(v) / np.linalg.norm(u) / np.linalg.norm(v), -1, 1))
                acc[tri[c]] += w * fn[f]
        expect = acc / np.linalg.norm(acc, axis=1, keepdims=True)
        got = mesh.corner_normals
        err = _angle(got, expect[mesh.triangles]).max()
        assert err < 0.2, f"{mesh.name}: corner normals are {err:.3f} degrees from the {kind}-weighted normals"
    diff = _angle(course.corner_normals, blender.corner_normals)
    assert diff.min() > 10.0, f"the two normal conventions should differ visibly at every corner (min {diff.min():.1f} deg)"
