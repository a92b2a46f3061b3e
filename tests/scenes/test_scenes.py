"""The scene library blend_scenes/: every file opens and extracts, every scene is rendered, and
each scene shows what blend_scenes/README.md says it shows.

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
import os
import shutil
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from phong_core import load_scene
from phong_core.builders import benchmark_scene
from phong_core.render import Renderer
from phong_tools.scenes import SCENES  # registers every scene; no bpy at import time
from phong_tools.scenes.benchmark import BENCH_CENTRES, BENCH_TRIANGLES
from phong_tools.scenes.course import MISSED_EYE, MISSED_POINT, MISSED_TRIANGLE
from phong_tools.scenes.fog import (CULL_FAR, CULL_FOG, FOG_AMBIENT, FOG_COLOUR, FOG_CUBE_X, FOG_DEPTHS, FOG_EYE,
                                    FOG_KD, FOG_LIGHT, FOG_SETTINGS)
from phong_tools.scenes.hard import (FAR_OFFSET, GRAZING_DEG, GRAZING_KA, GRAZING_KD, GRAZING_WARM, NEAR_CLIP,
                                     NEAR_EYE_HEIGHT, NEAR_LENS, NEAR_PITCH_DEG, TINY, ngon_shapes)
from phong_tools.scenes.layout import ROW4_X, ROW5_X, ROW_RES, ROW_SCALE
from phong_tools.scenes.lights import (MANY_LIGHTS, SPOT_CUTOFF_X, SPOT_CUTOFFS, SPOT_EXPONENT_CUTOFF, SPOT_EXPONENT_X,
                                       SPOT_EXPONENTS, SPOT_HEIGHT, SPOT_Y, TOP_RES, TOP_SCALE)
from phong_tools.scenes.publish import MODE_THUMB_WIDTH, THUMB_WIDTH, thumb_names
from tests.support.helpers import assert_image_close, save_failure

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "blend_scenes"
MAKE = ROOT / "scripts" / "make_scenes.py"

NAMES = [s.name for s in SCENES]
SPECS = {s.name: s for s in SCENES}
HOW_TO_GET_BLENDER = ("install Debian's Blender 3.4 (apt-get install blender python3-numpy) or set "
                      "BLENDER=/path/to/blender-3.4")

# The child: open each .blend with scripts disabled, extract, save the core scene and facts.
CHILD = r'''
import json, os, sys
argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
root, out, blends = argv[0], argv[1], argv[2:]
import runpy
runpy.run_path(os.path.join(root, "scripts", "blender_bootstrap.py"))  # the project's one bootstrap
import bpy
from phong_compare import schema
from phong_compare.pipeline import extract_file
from phong_core.scenefile import save_scene
facts = {}
for path in blends:
    stem = os.path.splitext(os.path.basename(path))[0]
    try:
        scene, skipped = extract_file(path)
    except Exception as e:
        facts[stem] = {"error": f"{type(e).__name__}: {e}"}
        continue
    save_scene(scene, os.path.join(out, stem, "scene"))
    ids = {}
    for kind, coll in (("material", bpy.data.materials), ("light", bpy.data.lights), ("scene", bpy.data.scenes)):
        for idb in coll:
            ids[f"{kind}:{idb.name}"] = {"stored": schema.stored(idb) is not None, "values": schema.read_id(idb, kind)}
    objects = {}
    for ob in bpy.data.objects:
        objects[ob.name] = {"type": ob.type, "modifiers": [m.type for m in ob.modifiers],
                            "node_groups": [m.node_group.name for m in ob.modifiers if m.type == "NODES" and m.node_group],
                            "stored_vertices": len(ob.data.vertices) if ob.type == "MESH" else None}
    facts[stem] = {"skipped": [list(s) for s in skipped], "file_version": list(bpy.data.version),
                   "blender": list(bpy.app.version), "ids": ids, "objects": objects}
with open(os.path.join(out, "facts.json"), "w") as f:
    json.dump(facts, f)
sys.stdout.flush()
if getattr(bpy.app, "binary_path", ""):
    os._exit(0)
'''


def _child_env() -> dict:
    env = dict(os.environ)
    for k in ("OCIO", "MATERIALX_SEARCH_PATH", "PXR_MTLX_STDLIB_SEARCH_PATHS"):
        if "bpy" in env.get(k, ""):
            env.pop(k)
    return env


def extract_all(blends, out: Path, blender: str | None = None, timeout=600) -> dict:
    """Extract every file in a child process; returns {stem: facts} (scenes under out/<stem>/)."""
    out.mkdir(parents=True, exist_ok=True)
    child = out / "extract_child.py"
    child.write_text(CHILD)
    args = [str(ROOT), str(out), *map(str, blends)]
    if blender:
        cmd = [blender, "-b", "--factory-startup", "--python-exit-code", "1", "-P", str(child), "--", *args]
    else:
        cmd = [sys.executable, str(child), *args]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=out, env=_child_env())
    facts_path = out / "facts.json"
    assert r.returncode == 0 and facts_path.exists(), f"extraction child failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    facts = json.loads(facts_path.read_text())
    errors = {k: v["error"] for k, v in facts.items() if "error" in v}
    assert not errors, f"files that do not extract: {errors}"
    return facts


def generate(out: Path, *extra, timeout=600):
    r = subprocess.run([sys.executable, str(MAKE), "--out", str(out), "--no-thumbs", *extra], capture_output=True,
                       text=True, timeout=timeout, cwd=ROOT, env=_child_env())
    assert r.returncode == 0, f"make_scenes.py failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


def blender34() -> str | None:
    exe = os.environ.get("BLENDER") or shutil.which("blender")
    return exe if exe and os.path.exists(exe) else None


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def library(tmp_path_factory):
    """{name: (core scene, facts)} for every committed file, extracted by the bpy module."""
    blends = sorted(LIBRARY.glob("*.blend"))
    out = tmp_path_factory.mktemp("extracted")
    facts = extract_all(blends, out)
    return {name: (load_scene(out / name / "scene.json"), facts[name]) for name in facts}


@lru_cache(maxsize=64)
def _render(path_key, shading, resolution, spp, plan, extra):
    scene = _SCENES[path_key]
    for k, v in extra:
        scene = scene.with_shading(**{k: v})
    res = Renderer(scene).render(shading=shading, resolution=resolution, spp=spp, plan=plan)
    rgba = res.rgba.astype(np.float64)
    assert np.isfinite(rgba).all(), f"{path_key}: non-finite pixels"
    return rgba


_SCENES: dict = {}


def render(library, name, shading=None, resolution=None, spp=1, plan="minimal", **shading_changes):
    _SCENES.setdefault(name, library[name][0])
    return _render(name, shading, resolution, spp, plan, tuple(sorted(shading_changes.items())))


def covered(img):
    return img[..., 3] >= 1.0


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
PX = ROW_RES[0] / ROW_SCALE  # 32 pixels per unit


def row_window(img, x, half=28):
    """The square of pixels around the object at world x of a row scene (centre row 90)."""
    c = int(round((x + ROW_SCALE / 2) * PX))
    r = ROW_RES[1] // 2
    return img[r - half:r + half, c - half:c + half]


def row_windows(img, xs):
    wins = [row_window(img, x) for x in xs]
    both = np.logical_and.reduce([covered(w) for w in wins])
    return [w[..., :3] for w in wins], both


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
def _unique(pixels):
    return len(np.unique(pixels.round(7), axis=0))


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


# ----------------------------------------------------------------------------- lights
def _ground(img):
    """Pixels of the grey ground (R = G = B; the other objects are coloured)."""
    cov = covered(img)
    rgb = img[..., :3]
    return cov & (np.abs(rgb[..., 0] - rgb[..., 1]) < 1e-6) & (np.abs(rgb[..., 1] - rgb[..., 2]) < 1e-6)


def test_directional_light_gives_a_uniform_ground(library):
    img = render(library, "12_light_directional")
    g = _ground(img)
    expected = 0.6 * 0.1 + 0.6 * (1 / math.sqrt(3))  # Ka Ia + Kd N.L with L = (1, -1, 1) / sqrt 3
    assert g.mean() > 0.3
    assert np.allclose(img[g][:, 0], expected, atol=2e-5), (img[g][:, 0].min(), img[g][:, 0].max(), expected)


def test_point_light_ground_peaks_below_the_light(library):
    img = render(library, "11_light_point")
    v = img[_ground(img)][:, 0]
    assert v.max() == pytest.approx(0.6 * 0.1 + 0.6 * 1.0, abs=0.01), "N.L = 1 right below the light"
    assert v.min() < 0.35


def test_spot_light_leaves_only_ambient_outside_the_cone(library):
    img = render(library, "13_light_spot")
    v = img[_ground(img)][:, 0]
    assert (np.abs(v - 0.06) < 1e-6).mean() > 0.05 and v.max() > 0.3


def _top_world(width, height):
    """World (x, y) of the pixel centres of the top view (16 px per unit at 320 px)."""
    px = width / TOP_SCALE
    x = (np.arange(width) + 0.5) / px - TOP_SCALE / 2
    y = (height / 2 - (np.arange(height) + 0.5)) / px
    return np.meshgrid(x, y)


def _spot_expectation(width, height, xs, cutoffs, exponents, margin_px=1.0):
    """Ka Ia + Kd (cos)^(e+1) under spots pointing down from height h; mask away from cone edges."""
    X, Y = _top_world(width, height)
    h = SPOT_HEIGHT
    expected = np.full(X.shape, 0.05 * 1.0)
    keep = np.ones(X.shape, bool)
    px = width / TOP_SCALE
    for xs_, c, e in zip(xs, cutoffs, exponents):
        r = np.hypot(X - xs_, Y - SPOT_Y)
        cos = h / np.hypot(r, h)  # = -L.S (spot axis straight down) = N.L (ground normal up)
        inside = cos >= math.cos(math.radians(c))
        expected = expected + np.where(inside, cos ** (e + 1), 0.0)
        keep &= np.abs(r - h * math.tan(math.radians(c))) > margin_px / px
    return expected, keep


def test_spot_cutoff_sweep_disk_areas_and_values(library):
    w, h = TOP_RES[0] * 2, TOP_RES[1] * 2
    img = render(library, "14_spot_cutoff_sweep", resolution=(w, h))
    expected, keep = _spot_expectation(w, h, SPOT_CUTOFF_X, SPOT_CUTOFFS, [0.0] * 4)
    assert_image_close("test_scenes/spot-cutoff", img, np.repeat(expected[..., None], 3, -1), keep & covered(img),
                       atol=1e-5)
    px = w / TOP_SCALE
    X, _ = _top_world(w, h)
    for x, c in zip(SPOT_CUTOFF_X, SPOT_CUTOFFS):
        lit = (img[..., 0] > 0.05 + 1e-3) & (np.abs(X - x) < 2.5)
        area = math.pi * (SPOT_HEIGHT * math.tan(math.radians(c)) * px) ** 2
        assert abs(lit.sum() - area) < 0.03 * area + 10, f"cutoff {c}: {lit.sum()} lit pixels, disk area {area:.0f}"


def test_spot_exponent_sweep_closed_form(library):
    w, h = TOP_RES
    img = render(library, "15_spot_exponent_sweep")
    n = len(SPOT_EXPONENTS)
    expected, keep = _spot_expectation(w, h, SPOT_EXPONENT_X, [SPOT_EXPONENT_CUTOFF] * n, SPOT_EXPONENTS)
    assert_image_close("test_scenes/spot-exponent", img, np.repeat(expected[..., None], 3, -1), keep & covered(img),
                       atol=1e-5)


def test_coloured_lights_add_per_channel(library):
    img = render(library, "16_coloured_lights")
    rgb, cov = img[..., :3], covered(img)
    dark = 0.9 * 0.05  # Ka Ia
    for ch in range(3):
        others = [k for k in range(3) if k != ch]
        only = cov & (rgb[..., ch] > dark + 0.2) & np.all(np.abs(rgb[..., others] - dark) < 1e-6, axis=-1)
        assert only.sum() > 100, f"channel {ch}: no region lit by its light alone"
    white = cov & np.all(rgb > 0.3, axis=-1) & (rgb.max(-1) - rgb.min(-1) < 0.05)
    assert white.sum() > 20, "where the three spots overlap, R + G + B make white"


def test_more_than_eight_lights_add_up(library):
    from dataclasses import replace

    scene = library["17_many_lights"][0]
    assert len(scene.lights) == MANY_LIGHTS > 8
    assert all(max(lt.diffuse) > 0 for lt in scene.lights)

    def with_lights(lights):
        return Renderer(replace(scene, lights=tuple(lights))).render(plan="full").rgba.astype(np.float64)

    full = with_lights(scene.lights)
    first8, rest, none = with_lights(scene.lights[:8]), with_lights(scene.lights[8:]), with_lights(())
    cov = covered(full)
    # The sum over lights (course 3.2): I(all) = I(first 8) + I(last 4) - I(no light).
    assert_image_close("test_scenes/many-lights", full, first8 + rest - none, cov, atol=1e-5)
    assert np.abs(full - first8)[cov].max() > 0.05, "lights 9 to 12 contribute visibly"


# ----------------------------------------------------------------------------- fog
@pytest.mark.parametrize("mode", ["linear", "exp", "exp2"])
def test_fog_row_fades_toward_the_fog_colour(library, mode):
    name = {"linear": "18_fog_linear", "exp": "19_fog_exp", "exp2": "20_fog_exp2"}[mode]
    img = render(library, name)
    settings = FOG_SETTINGS[mode]
    W, H = ROW_RES
    focal = 30.0 / 36.0 * W  # lens / sensor width, in pixels
    fog = np.array(FOG_COLOUR)
    to_light = -np.array(FOG_LIGHT) / np.linalg.norm(FOG_LIGHT)
    c0 = np.array(FOG_KD) * FOG_AMBIENT + np.array(FOG_KD) * max(to_light.dot((0.0, -1.0, 0.0)), 0.0)
    dists = []
    for x, z in zip(FOG_CUBE_X, FOG_DEPTHS):  # z = eye-space depth of the cube's front face
        col = int(W / 2 + x / z * focal)
        row = int(H / 2 - (0.5 - FOG_EYE[2]) / z * focal)
        if mode == "linear":
            f = (settings["end"] - z) / (settings["end"] - settings["start"])
        elif mode == "exp":
            f = math.exp(-settings["density"] * z)
        else:
            f = math.exp(-(settings["density"] * z) ** 2)
        f = min(max(f, 0.0), 1.0)
        expected = f * c0 + (1 - f) * fog  # C = f C + (1 - f) C_fog
        got = img[row, col, :3]
        assert np.allclose(got, expected, atol=1e-4), f"{mode}: cube at depth {z}: {got} vs {expected}"
        dists.append(np.linalg.norm(got - fog))
    assert all(a > b for a, b in zip(dists, dists[1:])), f"{mode}: distance to the fog colour by depth: {dists}"
    assert not np.allclose(fog, library[name][0].background), "fog colour differs from the background"


def test_fog_many_objects_culls_the_domes_within_half_a_code_value(library):
    """34: the plan culls the 16 domes and nothing else, from the exp2 cull distance computed here
    (f(d) W = half an 8-bit code value); the culled render stays within that of the unculled one."""
    sc = library["34_fog_many_objects"][0]
    half = 0.5 / 255.0 / 12.92
    res = Renderer(sc).render()
    fc = res.plan.fog_cull
    assert sorted(m.name for m in fc.meshes) == [f"Dome{k:02d}" for k in range(len(CULL_FAR))]
    assert len(fc.meshes) == len(sc.meshes) // 2
    assert sc.fog.mode == CULL_FOG["mode"] and sc.fog.density == pytest.approx(CULL_FOG["density"], rel=1e-6)
    assert fc.distance == pytest.approx(math.sqrt(math.log(fc.scale / half)) / sc.fog.density, rel=1e-12)
    assert all(m.nearest > fc.distance for m in fc.meshes)
    full = Renderer(sc).render(fog_cull=False)
    assert np.abs(res.rgba - full.rgba).max() <= half
    assert (res.face == -2).mean() > 0.4, "the culled domes cover much of the image"
    np.testing.assert_array_equal(res.rgba[res.face != -2], full.rgba[res.face != -2])


# ----------------------------------------------------------------------------- hard cases
def test_ground_through_the_near_plane(library):
    img = render(library, "21_hard_near_plane")
    W, H = ROW_RES
    p = math.radians(NEAR_PITCH_DEG)
    v = (H / 2 - (np.arange(H) + 0.5)) / W * (36.0 / NEAR_LENS)  # view-plane y at depth 1
    dz = -math.sin(p) + v * math.cos(p)  # world z of the ray (forward component 1)
    with np.errstate(divide="ignore"):
        depth = np.where(dz < 0, NEAR_EYE_HEIGHT / -dz, np.inf)  # where the ray meets z = 0
    reach = depth * (math.cos(p) + v * math.sin(p))  # distance along +Y of that point
    cov = covered(img)[:, :100]  # left of the sphere
    inside = (depth > 1.1 * NEAR_CLIP) & (reach < 90.0)
    cut = depth < 0.9 * NEAR_CLIP
    assert cut.sum() >= 5 and inside.sum() >= 50, "the near plane cuts the ground inside the view"
    assert cov[inside].all(), f"rows beyond the near plane must be covered: {np.where(inside & ~cov.all(1))[0]}"
    assert not cov[cut].any(), f"rows nearer than clip start must be cut: {np.where(cut & cov.any(1))[0]}"
    assert not cov[np.isinf(depth)].any(), "no ground above the horizon"


def test_far_from_origin_renders_as_at_the_origin(library):
    from dataclasses import replace

    scene = library["22_hard_far_from_origin"][0]
    o = np.array(FAR_OFFSET)
    assert np.linalg.norm(o) == pytest.approx(1e5)
    assert all(np.linalg.norm(m.positions.mean(0)) > 0.99e5 for m in scene.meshes)
    m = np.array(scene.camera.world_from_camera, dtype=np.float64)
    m[:3, 3] -= o
    home = replace(scene, meshes=tuple(replace(mh, positions=mh.positions - o) for mh in scene.meshes),
                   lights=tuple(replace(lt, position=tuple(np.array(lt.position) - o)) for lt in scene.lights),
                   camera=replace(scene.camera, world_from_camera=m))
    for shading in ("flat", "gouraud", "phong"):
        far = render(library, "22_hard_far_from_origin", shading)
        near = Renderer(home).render(shading=shading).rgba.astype(np.float64)
        assert (covered(far) != covered(near)).sum() <= 2, f"{shading}: coverage changes with the offset"
        assert_image_close(f"test_scenes/far-{shading}", far, near, covered(far) & covered(near), atol=1e-3)


def test_grazing_light_on_the_ground(library):
    img = render(library, "23_hard_grazing_light")
    cos = math.cos(math.radians(GRAZING_DEG))
    expected = GRAZING_KA * 1.0 + GRAZING_KD * cos * np.array(GRAZING_WARM)  # the 90 degree light adds 0
    cov = covered(img)
    ground = cov & np.all(np.abs(img[..., :3] - expected) < 2e-5, axis=-1)
    assert ground.sum() > 0.3 * cov.sum(), f"ground pixels at Ka Ia + Kd cos(89.5) Id: {ground.sum()} of {cov.sum()}"


def test_shininess_zero_and_ten_thousand(library):
    (ref, n0, n128, n1e4), both = row_windows(render(library, "24_hard_shininess_extremes"), ROW4_X)
    d = ref - 0.1  # the diffuse part (Ka Ia = 0.1)
    lit, unlit = both & (d.min(-1) > 1e-4), both & (np.abs(d).max(-1) < 1e-6)
    assert lit.sum() > 500 and unlit.sum() > 100
    # n = 0: (cos alpha)^0 = 1 wherever N.L > 0, so the whole lit half gets + Ks Iss = 0.5.
    assert_image_close("test_scenes/n0-lit", n0 - ref, np.full_like(ref, 0.5), lit, atol=1e-5)
    assert_image_close("test_scenes/n0-unlit", n0 - ref, np.zeros_like(ref), unlit, atol=1e-6)
    for w in (n128, n1e4):
        assert np.all(w[both] - ref[both] >= -1e-6) and np.all(w[both] - ref[both] <= 0.5 + 1e-6)
    assert ((n1e4 - ref)[both] > 0.01).sum() < ((n128 - ref)[both] > 0.01).sum()


def test_mirrored_objects(library):
    img = render(library, "25_hard_mirrored")
    (a, b), both = row_windows(img, (-3.0, -1.0))
    assert (covered(row_window(img, -3.0)) != covered(row_window(img, -1.0))).sum() <= 2
    assert_image_close("test_scenes/mirrored-sphere", b, a, both, atol=1e-5)
    axis = int((2.5 + ROW_SCALE / 2) * PX)  # the mirror plane x = 2.5 falls on a pixel boundary
    left = covered(img)[:, axis - 64:axis]
    right = covered(img)[:, axis:axis + 64]
    assert left.sum() > 300
    assert (left != right[:, ::-1]).sum() <= 4, "the mirrored L covers the mirror image of the L"


def _inside_polygon(x, z, pts):
    """Crossing-number test of points (x, z) against a closed polygon (even-odd rule)."""
    inside = np.zeros(x.shape, bool)
    for (x0, z0), (x1, z1) in zip(pts, pts[1:] + pts[:1]):
        crosses = (z0 > z) != (z1 > z)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (z - z0) * (x1 - x0) / (z1 - z0)
        inside ^= crosses & (x < xc)
    return inside


def test_ngons_and_concave_polygons(library):
    """Coverage is exactly the pixel centres inside each polygon; flat shading lights each once."""
    flat = render(library, "26_hard_ngons_concave", "flat")
    cov = covered(flat)
    W, H = ROW_RES
    X, Z = np.meshgrid((np.arange(W) + 0.5) / PX - ROW_SCALE / 2, (H / 2 - (np.arange(H) + 0.5)) / PX)
    union = np.zeros(cov.shape, bool)
    for name, (cx, outline, _ys) in ngon_shapes().items():
        pts = [(cx + x, z) for x, z in outline]
        inside = _inside_polygon(X, Z, pts)
        union |= inside
        assert inside.sum() > 300, name
        assert cov[inside].all(), f"{name}: {(~cov & inside).sum()} pixel centres inside the polygon are not covered"
        assert _unique(flat[inside][:, :3]) == 1, f"{name}: flat shading lights a polygon once"
    assert not cov[~union].any(), f"{(cov & ~union).sum()} covered pixels outside every polygon"


def test_open_meshes_show_lit_back_faces(library):
    two = render(library, "27_hard_open_mesh_inside")
    culled = render(library, "27_hard_open_mesh_inside", backface_culling=True)
    one = render(library, "27_hard_open_mesh_inside", two_sided=False)
    back = covered(two) & (~covered(culled) | np.any(np.abs(two - culled)[..., :3] > 1e-6, axis=-1))
    assert back.sum() > 0.1 * covered(two).sum(), "the inner surfaces (back faces) are visible"
    # Light from above: flipped toward the viewer the inner normals face the light.
    assert two[back][:, :3].mean() > one[back][:, :3].mean() + 0.1
    assert (np.abs(two - one)[back][:, :3].max(-1) > 1e-3).mean() > 0.9


def test_tiny_and_sliver_triangles_cover_without_cracks(library):
    img = render(library, "28_hard_tiny_sliver")
    scene = library["28_hard_tiny_sliver"][0]
    assert scene.triangle_count > 80_000
    W, H = ROW_RES
    X, Z = np.meshgrid((np.arange(W) + 0.5) / PX - ROW_SCALE / 2, (H / 2 - (np.arange(H) + 0.5)) / PX)
    t = TINY
    inside = np.zeros((H, W), bool)
    outside = np.ones((H, W), bool)
    m = 1.0 / PX  # one pixel
    r = np.hypot(X - t["fan"]["x"], Z)
    inside |= r < t["fan"]["radius"] - m
    outside &= r > t["fan"]["radius"] + m
    for key, (sx, sz) in (("grid", (t["grid"]["size"],) * 2), ("strip", t["strip"]["size"])):
        dx, dz = np.abs(X - t[key]["x"]), np.abs(Z)
        inside |= (dx < sx / 2 - m) & (dz < sz / 2 - m)
        outside &= (dx > sx / 2 + m) | (dz > sz / 2 + m)
    cov = covered(img)
    if not cov[inside].all() or cov[outside].any():
        save_failure("test_scenes/tiny-sliver", np.repeat(cov[..., None], 3, -1).astype(float),
                     np.repeat(inside[..., None], 3, -1).astype(float))
    assert cov[inside].all(), f"{(~cov & inside).sum()} uncovered pixels inside the shapes (cracks)"
    assert not cov[outside].any()
    to_light = -np.array((0.3, 1.0, -0.4)) / np.linalg.norm((0.3, 1.0, -0.4))
    expected = 0.2 * 1.0 + 0.6 * to_light.dot((0.0, -1.0, 0.0))
    assert np.allclose(img[cov][:, :3], expected, atol=2e-5), (img[cov][:, :3].min(), img[cov][:, :3].max(), expected)


# ----------------------------------------------------------------------------- plain scenes
def _mat(scene, name):
    return next(m for m in scene.materials if m.name == name)


def _light(scene, name):
    return next(lt for lt in scene.lights if lt.name == name)


def test_plain_scenes_use_the_default_mapping(library):
    """REFERENCE.md 'Light units': point Id = P / (4 pi^2) with kq = 1, sun Id = E / pi, world = ambient;
    docs/blender-mapping.md: Kd = Ka = base colour x (1 - metallic)."""
    s = library["29_plain_principled"][0]
    for name, base, metal in (("Plastic", (0.8, 0.1, 0.1), 0), ("Gold", (1.0, 0.77, 0.34), 1),
                              ("Glossy", (0.1, 0.25, 0.8), 0), ("Rough", (0.8, 0.8, 0.8), 0),
                              ("Ground", (0.5, 0.5, 0.5), 0)):
        m = _mat(s, name)
        assert np.allclose(m.diffuse, np.array(base) * (1 - metal), atol=1e-6) and m.ambient == m.diffuse, name
        assert max(m.specular) > 0, name
    assert _mat(s, "Glossy").shininess > _mat(s, "Plastic").shininess > _mat(s, "Rough").shininess
    pt = _light(s, "Point")
    assert pt.diffuse == pytest.approx((1000 / (4 * math.pi ** 2),) * 3)
    assert (pt.constant_attenuation, pt.linear_attenuation, pt.quadratic_attenuation) == (0, 0, 1)
    assert s.ambient == pytest.approx((0.05,) * 3) and s.background == pytest.approx((0.05,) * 3)

    s = library["30_plain_sun_spot"][0]
    assert _light(s, "Sun").diffuse == pytest.approx(tuple(3.0 / math.pi * c for c in (1.0, 0.95, 0.85)), rel=1e-6)
    spot = _light(s, "Spot")
    assert spot.type == "spot" and spot.spot_cutoff == pytest.approx(20.0, abs=1e-4) and spot.spot_exponent > 0
    assert spot.diffuse == pytest.approx((1500 / (4 * math.pi ** 2),) * 3)
    assert s.ambient == pytest.approx((0.08, 0.09, 0.12))

    s = library["31_plain_diffuse_emission"][0]
    assert _mat(s, "Diffuse").diffuse == pytest.approx((0.2, 0.7, 0.3)) and max(_mat(s, "Diffuse").specular) == 0
    assert _mat(s, "Glow").emission == pytest.approx((2.0, 1.2, 0.4)) and max(_mat(s, "Glow").diffuse) == 0
    assert _mat(s, "(no material)").diffuse == pytest.approx((0.8,) * 3)
    assert s.ambient == pytest.approx((0.1, 0.1, 0.125))


# ----------------------------------------------------------------------------- benchmark
@pytest.mark.slow
def test_benchmark_scene_is_the_core_issue_definition(library):
    scene, facts = library["32_benchmark"]
    assert scene.triangle_count == 783_360 == BENCH_TRIANGLES
    for k in range(3):
        ob = facts["objects"][f"Sphere{k}"]
        assert ob["stored_vertices"] == 0 and ob["modifiers"] == ["NODES"], "spheres are generated, not stored"
    m = np.array(scene.camera.world_from_camera)
    assert np.allclose(m[:3, 3], (0, -7, 0.5)) and np.allclose(-m[:3, 2], (0, 1, 0), atol=1e-6)
    assert (scene.camera.lens, scene.camera.sensor_width, scene.render.width, scene.render.height) == (50, 36, 1920, 1080)
    (light,) = scene.lights
    assert light.type == "point" and np.allclose(light.position, (3, -4, 3))
    (mat,) = scene.materials
    assert np.allclose(mat.diffuse, (0.8, 0.2, 0.1)) and np.allclose(mat.specular, 0.5)
    assert mat.shininess == 20 and np.allclose(mat.ambient, 0.05) and np.allclose(scene.ambient, 1.0)
    centres = sorted(tuple(np.round(mh.positions.mean(0), 6)) for mh in scene.meshes)
    assert np.allclose(centres, sorted(BENCH_CENTRES), atol=1e-6)
    # Against the core's own benchmark builder (an independent sphere): the same picture.
    res = (480, 270)
    got = render(library, "32_benchmark", resolution=res)
    ref = Renderer(benchmark_scene(width=res[0], height=res[1])).render().rgba.astype(np.float64)
    assert (covered(got) != covered(ref)).mean() < 0.002
    assert_image_close("test_scenes/benchmark", got, ref, covered(got) & covered(ref), atol=0.01)
