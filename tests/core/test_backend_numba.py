"""The compiled backend (phong_core/jit) against the numpy reference: the same images.

Every bundled scene (the library in blend_scenes/, extracted by the bpy module as
tests/scenes/test_scenes.py does), every stability case of phong_tools/oracles/stability_*.py
and every fixed-function program of phong_tools/oracles/opengl_cases.py is rendered by both
backends, small, in float32 and float64, in each shading mode, with the OpenGL model, toon
shading, screen-space interpolation and supersampling. Each pair must be bitwise equal (the
compiled loops repeat the reference's operations in its order and dtype; ``ULPS`` = 0 is the
bound, checked), with the same coverage, the same face per pixel and the same stats.

numba is optional for the product: without it 'auto' renders with numpy and 'numba' is a
one-line error naming the reason (tested by hiding the module).
"""

from __future__ import annotations

import importlib
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from phong_core import jit as jit_mod
from phong_core import load_scene
from phong_core import opengl as glm
from phong_core.render import Renderer, RenderSettings

ULPS = 0  # the stated bound: float32 outputs may differ by at most this many units in the last place
HERE = Path(__file__).resolve()
LIBRARY = HERE.parents[2] / "blend_scenes"

numba_missing = jit_mod.status()
needs_numba = pytest.mark.skipif(bool(numba_missing), reason=numba_missing or "")


def ulp_distance(a: np.ndarray, b: np.ndarray) -> int:
    """Largest distance in float32 units in the last place between ``a`` and ``b`` (float32,
    finite): the difference of their ordered integer representations."""
    def ordered(x):
        i = x.view(np.int32).astype(np.int64)
        return np.where(i < 0, -(i & 0x7FFFFFFF), i)
    return int(np.abs(ordered(a) - ordered(b)).max(initial=0))


def check_same(renderer: Renderer, what: str, **settings) -> None:
    """Render with both backends and require equal images, coverage, faces and stats."""
    ref = renderer.render(backend="numpy", **settings)
    got = renderer.render(backend="numba", **settings)
    assert got.stats.pop("backend") == "numba" and ref.stats.pop("backend") == "numpy"
    assert got.stats == ref.stats, f"{what} {settings}: stats differ: {got.stats} != {ref.stats}"
    assert np.array_equal(got.rgba[..., 3], ref.rgba[..., 3]), f"{what} {settings}: coverage differs"
    if ref.face is None:
        assert got.face is None
    else:
        assert np.array_equal(got.face, ref.face), f"{what} {settings}: faces differ"
    assert np.isfinite(ref.rgba).all() and np.isfinite(got.rgba).all()
    d = ulp_distance(got.rgba, ref.rgba)
    n = int(np.count_nonzero(got.rgba != ref.rgba))
    assert d <= ULPS, f"{what} {settings}: {n} values differ, by up to {d} ulps (bound {ULPS})"


def small(scene, width=96):
    """The scene's resolution scaled to ``width`` pixels wide (at least 8 high)."""
    w, h = scene.render.width, scene.render.height
    return (width, max(8, round(h * width / w)))


# ----------------------------------------------------------------------------- bundled scenes
@pytest.fixture(scope="module")
def library(tmp_path_factory):
    from tests.scenes.test_scenes import extract_all  # noqa: PLC0415 - the library's own extraction child

    out = tmp_path_factory.mktemp("extracted-numba")
    facts = extract_all(sorted(LIBRARY.glob("*.blend")), out)
    return {name: load_scene(out / name / "scene.json") for name in facts}


LIBRARY_NAMES = sorted(p.stem for p in LIBRARY.glob("*.blend"))


@needs_numba
def test_bundled_scenes_same_closed_meshes(library):
    """The set-up's closed-mesh test by the compiled pass (jit/topology.py) finds the meshes the
    numpy reference finds, with the same orientation, in every bundled scene."""
    from phong_core.visibility import HiddenFaces  # noqa: PLC0415

    closed = 0
    for name, scene in library.items():
        want = HiddenFaces(scene).closed_meshes()
        assert HiddenFaces(scene, backend="numba").closed_meshes() == want, name
        closed += len(want)
    assert closed > 10  # spheres, Suzanne's closed parts, the benchmark sphere: the test has cases


@needs_numba
@pytest.mark.parametrize("name", LIBRARY_NAMES)
def test_bundled_scene_same_image(library, name):
    scene = library[name]
    r = Renderer(scene)
    res = small(scene)
    for precision in ("float32", "float64"):
        for mode in ("flat", "gouraud", "phong"):
            check_same(r, name, shading=mode, precision=precision, resolution=res)
    check_same(r, name, resolution=res, spp=4)
    check_same(r, name, resolution=res, plan="full")
    check_same(r, name, resolution=res, interpolation="screen", shading="gouraud")
    gl = Renderer(glm.apply_model(scene, "opengl", separate_specular=True, two_side=True))
    for mode in ("flat", "gouraud"):
        check_same(gl, f"{name} (OpenGL)", resolution=res, shading=mode)


@needs_numba
def test_every_bundled_scene_was_compared(library):
    assert sorted(library) == LIBRARY_NAMES and len(LIBRARY_NAMES) >= 30


# ----------------------------------------------------------------------------- stability cases
def _stability_cases():
    from phong_core.scene import Light, Material  # noqa: PLC0415
    from phong_tools.oracles import stability_lighting as sl  # noqa: PLC0415
    from phong_tools.oracles import stability_precision as sp  # noqa: PLC0415
    from phong_tools.oracles.simple_scenes import down_camera  # noqa: PLC0415
    from phong_tools.oracles.simple_scenes import scene as simple_scene  # noqa: PLC0415

    cases = {}
    for n in (0.0, 0.5, 2.0, 2.5, 1e4, 1e6):
        for spec in ("phong", "blinn"):
            cases[f"shininess-{n}-{spec}"] = sl.plane_scene([sl.LIGHT], mat=replace(sl.MAT, shininess=n), specular=spec)
    for h in (0.0, 1e-12, 1e-6, 1e-3):
        for att in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)):
            light = Light(type="point", position=(0.0, 0.0, h), ambient=(0.05,) * 3, constant_attenuation=att[0],
                          linear_attenuation=att[1], quadratic_attenuation=att[2])
            cases[f"light-{h}-{att}"] = sl.plane_scene([light])
    for cutoff in (0.0, 40.0, 90.0, 180.0):
        for e in (0.0, 0.5, 2.0, 128.0, 1e6):
            cases[f"spot-{cutoff}-{e}"] = sl.plane_scene([sl.spot(cutoff, e)])
    cases["directional-zero"] = sl.plane_scene([Light(type="directional", direction=(0.0, 0.0, 0.0))])
    cases["mesa-zero-shininess"] = sl.plane_scene([sl.spot(40.0, 2.0), sl.LIGHT], mat=replace(sl.MAT, shininess=0.0),
                                                  zero_shininess="mesa", specular="blinn", clamp_vertex_colors=True)
    cases["cutoff-two-materials"] = replace(
        sl.plane_scene([sl.LIGHT], attenuation_cutoff=0.3, separate_specular=True, clamp_vertex_colors=True),
        materials=(sl.MAT, Material(diffuse=(0.2, 0.9, 0.1), specular=(1, 1, 1), shininess=2.0)))
    for spec in ("phong", "blinn"):
        cases[f"grazing-view-{spec}"] = sl.grazing_view_case(spec)[0]
    for o in sp.OFFSETS:
        cases[f"far-sphere-{o}"] = sp.sphere_scene(o, res=48)
    for size in (1e3, 1e6):
        for tilt in (0.0, 1e-3):
            cases[f"huge-plane-{size}-{tilt}"] = sp.huge_plane(size, tilt)
    fan = sp.sliver_fan(200)
    cases["sliver-fan"] = simple_scene([fan], [sl.MAT], [sl.LIGHT], down_camera(6.0), 48, 48)
    return cases


STABILITY = _stability_cases()


@needs_numba
@pytest.mark.parametrize("name", sorted(STABILITY))
def test_stability_case_same_image(name):
    r = Renderer(STABILITY[name])
    for precision in ("float32", "float64"):
        for mode in ("flat", "gouraud", "phong"):
            check_same(r, name, shading=mode, precision=precision, plan="full")
    check_same(r, name)  # the minimal plan: culled lights, integer exponents, the plan's precision
    check_same(r, name, shading="gouraud", interpolation="screen", spp=4)
    toon = replace(STABILITY[name], shading=replace(STABILITY[name].shading, toon=True))
    check_same(Renderer(toon), f"{name} (toon)", precision="float32")


# ----------------------------------------------------------------------------- fixed-function programs
@needs_numba
def test_opengl_cases_same_image():
    from phong_tools.oracles.opengl_cases import CASES  # noqa: PLC0415

    for name, case in CASES.items():
        scene = glm.to_scene(case.prog)
        r = Renderer(scene)
        for precision in ("float32", "float64"):
            check_same(r, name, precision=precision, resolution=small(scene, 80))


@needs_numba
def test_orthographic_and_fog_and_threads():
    """An orthographic camera (Moller-Trumbore rays), each fog mode on both distances, and
    bands split over 1 and 2 threads."""
    from phong_core.builders import benchmark_scene  # noqa: PLC0415
    from phong_core.scene import Fog  # noqa: PLC0415

    base = benchmark_scene(segments=24, rings=12, width=80, height=45)
    ortho = replace(base, camera=replace(base.camera, type="orthographic", ortho_scale=6.0))
    for mode in ("flat", "gouraud", "phong"):
        check_same(Renderer(ortho), "ortho", shading=mode, precision="float32")
    for fog in (Fog(mode="linear", start=5.0, end=9.0, color=(0.5, 0.6, 0.7)), Fog(mode="linear", start=7.0, end=7.0),
                Fog(mode="exp", density=0.2), Fog(mode="exp2", density=0.15, distance="euclidean")):
        sc = replace(base, fog=fog)
        for mode in ("flat", "phong"):
            check_same(Renderer(sc), f"fog {fog.mode}", shading=mode, plan="full")
            check_same(Renderer(sc), f"fog {fog.mode} (culled)", shading=mode)
    for threads in (1, 2):
        check_same(Renderer(base), "threads", threads=threads, bands_per_thread=1)


# ----------------------------------------------------------------------------- without numba
def test_without_numba_auto_is_numpy_and_numba_is_a_clear_error(monkeypatch):
    from phong_core.builders import benchmark_scene  # noqa: PLC0415

    monkeypatch.setitem(sys.modules, "numba", None)  # import numba raises ImportError
    monkeypatch.delitem(sys.modules, "phong_core.jit.kernels", raising=False)
    monkeypatch.delattr(jit_mod, "kernels", raising=False)  # (from . import kernels would find it there)
    jit_mod._load.cache_clear()
    try:
        assert not jit_mod.available() and "numba could not be loaded" in jit_mod.status()
        r = Renderer(benchmark_scene(segments=8, rings=4, width=16, height=9))
        res = r.render(backend="auto")
        assert res.stats["backend"] == "numpy"
        with pytest.raises(RuntimeError, match="backend 'numba': numba could not be loaded"):
            r.render(backend="numba")
    finally:
        jit_mod._load.cache_clear()
        monkeypatch.undo()
        importlib.invalidate_caches()
    assert jit_mod.available() == (not numba_missing)


def test_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="backend 'cuda' is not one of"):
        RenderSettings(backend="cuda").validate()
    assert math.isfinite(ULPS)


# ----------------------------------------------------------------------------- the CLI and the batch
@needs_numba
def test_cli_backend_numba_writes_the_numpy_image(tmp_path):
    import os  # noqa: PLC0415
    import subprocess  # noqa: PLC0415

    from phong_core import builders, save_scene  # noqa: PLC0415
    from phong_core.imageio import read_image  # noqa: PLC0415

    scene = save_scene(builders.benchmark_scene(16, 8, 40, 30), tmp_path / "s")
    env = dict(os.environ, PYTHONPATH=str(HERE.parents[2]))
    images = {}
    for backend in ("numpy", "numba", "auto"):
        out = tmp_path / f"{backend}.exr"
        p = subprocess.run([sys.executable, "-m", "phong_core", "render", str(scene), "-o", str(out), "-q",
                            "--backend", backend], capture_output=True, text=True, env=env, timeout=300)
        assert p.returncode == 0, p.stderr
        images[backend] = read_image(out)
    assert np.array_equal(images["numba"], images["numpy"]) and np.array_equal(images["auto"], images["numpy"])


def test_batch_settings_name_a_backend_other_than_numpy():
    from argparse import Namespace  # noqa: PLC0415

    from phong_tools.batch.cli import settings_of  # noqa: PLC0415

    args = Namespace(engine_list=["cycles"], shading_list=["phong"], res=None, scale=None, blender=None,
                     against_list=["nodes"], native_as_is=False, backend="numpy")
    assert "backend" not in settings_of(args)  # the --resume keys of numpy batches stay as they were
    assert settings_of(Namespace(**{**vars(args), "backend": "numba"}))["backend"] == "numba"


@needs_numba
def test_the_warm_up_entry_point_loads_every_loop():
    """``python -m phong_core.jit.warmup`` (what make test runs before the suite): exit 0, and a
    render after it in a new process finds its loops in numba's cache (no compile: a cache hit)."""
    import subprocess  # noqa: PLC0415

    root = HERE.parents[2]
    p = subprocess.run([sys.executable, "-m", "phong_core.jit.warmup"], capture_output=True, text=True, cwd=root,
                       timeout=900)
    assert p.returncode == 0 and p.stdout.startswith("numba warm-up: "), p.stdout + p.stderr
    probe = ("from phong_core.builders import benchmark_scene; from phong_core.render import Renderer; "
             "from phong_core.jit import kernels; "
             "Renderer(benchmark_scene(16, 8, 32, 18)).render(backend='numba', shading='phong', threads=1); "
             "s = kernels.shade_band.stats; print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))")
    q = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=root, timeout=900)
    hits, misses = map(int, q.stdout.split()[-2:])
    assert hits >= 1 and misses == 0, q.stdout + q.stderr
