"""The backend dimension of the bench (phong_tools/bench/speed.py --backends): the numpy
reference against the compiled loops (numba), and Mesa's llvmpipe fixed-function OpenGL, in
one run on one machine, so the ratios compare.

    python -m phong_tools.bench.speed --only-backends [--runs 5] [--out out/bench]

Measured (the benchmark scene: three 512x256 UV spheres, 783k triangles, one point light):

- warm renders in one process, 1920x1080: flat, Gouraud and Phong with each backend (median of
  --runs after a warm-up), and the OpenGL model's Gouraud (the fixed-function equation) with
  each backend beside llvmpipe drawing the same program (phong_tools.oracles.gl_mesa: context,
  client-array draw of the triangles, glFinish and read-back, median of --runs after a warm-up);
- renderer set-up (``Renderer(scene)``, median of 3);
- whole processes ``python -m phong_core render S -o x.exr --shading phong --backend B`` at
  1920x1080 and 3840x2160: wall time and peak RSS (median of --runs, fresh processes), and the
  first run after install: numba's cache directory empty (NUMBA_CACHE_DIR), so every kernel
  is compiled;
- the viewport's frames: the engine's render call (threads 1, one band, ``Renderer.with_scene``
  for each new camera) at 640x360 on the course's spheres scene (07_shading_spheres, extracted)
  and on the benchmark scene: frames per second of the render alone (median frame).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from phong_core import Renderer, save_scene
from phong_core.builders import benchmark_scene
from phong_core.opengl import apply_model

from .common import _LAUNCHER, ROOT, cpu_pressure, median_seconds, timed

SHADINGS = ("flat", "gouraud", "phong")

BACKENDS = ("numpy", "numba")


def _process(cmd: list[str], env: dict | None = None) -> tuple[float, int]:
    """(wall seconds, peak RSS bytes) of a fresh process (speed.py's launcher)."""
    p = subprocess.run([sys.executable, "-c", _LAUNCHER, *cmd], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, **(env or {})})
    wall, rss_kb, _cpu, code = p.stdout.split()[-4:]
    if code != "0":
        raise RuntimeError(f"{' '.join(cmd[:6])} exited {code}: {p.stderr.strip()[-300:]}")
    return float(wall), int(rss_kb) * 1024


def _gl_seconds(scene, runs: int) -> tuple[float, list[float]]:
    from phong_tools.oracles import gl_mesa  # noqa: PLC0415 - needs PyOpenGL and OSMesa

    gl_mesa.render_scene(scene)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        gl_mesa.render_scene(scene)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def _frames(scene, backend: str, frames: int = 30) -> float:
    """Median seconds of the engine's render call over ``frames`` camera steps (as
    ViewportSession.frame: a new camera, with_scene, threads 1, one band)."""
    from phong_core.camera import look_at  # noqa: PLC0415

    eye0 = scene.camera.eye
    r = Renderer(scene)
    times = []
    for i in range(frames + 1):
        a = 0.01 * i
        c, s = np.cos(a), np.sin(a)
        eye = np.array([c * eye0[0] - s * eye0[1], s * eye0[0] + c * eye0[1], eye0[2]])
        target = eye + scene.camera.world_from_camera[:3, :3] @ np.array([0.0, 0.0, -1.0])
        cam = replace(scene.camera, world_from_camera=look_at(eye, target))
        r = r.with_scene(replace(scene, camera=cam))
        t0 = time.perf_counter()
        r.render(threads=1, bands_per_thread=1, backend=backend)
        if i:  # the first frame warms the renderer
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def stage_profile(scene, runs: int) -> dict:
    """Where a warm numba Phong render and the renderer's set-up spend their time (issue 25's
    0.15 s and 0.1 s targets): the set-up's two halves timed alone (the flattening, and the
    closed meshes with the default plan that run beside it on a second thread); a warm render's
    stages timed inside it (BandKernels' per-render tables, the bands' raster and shading calls,
    summed over the threads that run them) at the default threads, and the shading of one
    covered sample on one thread (threads=1: shade seconds / covered samples)."""
    import phong_core.geometry as geometry_mod  # noqa: PLC0415
    from phong_core.jit.backend import BandKernels  # noqa: PLC0415

    out = {"setup": {"total": median_seconds(lambda: Renderer(scene, "numba")),
                     "total_numpy": median_seconds(lambda: Renderer(scene, "numpy")),
                     "flatten": median_seconds(lambda: geometry_mod.build(scene))}}
    from phong_core.plan import make_plan  # noqa: PLC0415
    from phong_core.visibility import HiddenFaces  # noqa: PLC0415

    out["setup"]["closed_meshes"] = median_seconds(lambda: HiddenFaces(scene, backend="numba").closed_meshes())
    out["setup"]["closed_meshes_numpy"] = median_seconds(lambda: HiddenFaces(scene).closed_meshes())
    out["setup"]["plan"] = median_seconds(lambda: make_plan(scene))
    out["setup"]["closed_meshes_and_plan"] = out["setup"]["closed_meshes"] + out["setup"]["plan"]
    r = Renderer(scene, "numba")
    spent: dict = {}
    originals = {name: getattr(BandKernels, name) for name in ("__init__", "rasterize", "shade")}

    def timer(name):
        f = originals[name]

        def g(*a, **k):
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
        return g

    try:
        for name in originals:
            setattr(BandKernels, name, timer(name))
        for threads, key in ((0, "render"), (1, "render_1_thread")):
            kw = dict(shading="phong", backend="numba", threads=threads)
            r.render(**kw)
            spent.clear()
            walls = []
            for _ in range(runs):
                t0 = time.perf_counter()
                res = r.render(**kw)
                walls.append(time.perf_counter() - t0)
            out[key] = {"wall": statistics.median(walls), **{k: v / runs for k, v in spent.items()},
                        "samples_covered": res.stats["samples_covered"], "pixels": res.rgba.shape[0] * res.rgba.shape[1]}
    finally:
        for name, f in originals.items():
            setattr(BandKernels, name, f)
    one = out["render_1_thread"]
    out["shade_ns_per_sample_1_thread"] = one["shade"] / max(one["samples_covered"], 1) * 1e9
    print(f"  profile: set-up {out['setup']['total']:.3f} s (flatten {out['setup']['flatten']:.3f}, closed meshes + "
          f"plan {out['setup']['closed_meshes_and_plan']:.3f}); warm Phong {out['render']['wall']:.3f} s, tables "
          f"{out['render']['__init__']:.3f}, raster {out['render']['rasterize']:.3f}, shade "
          f"{out['render']['shade']:.3f} (thread-seconds); {out['shade_ns_per_sample_1_thread']:.0f} ns per "
          "covered sample on one thread", flush=True)
    return out


def profile_markdown(pr: dict) -> str:
    st, rd, one = pr["setup"], pr["render"], pr["render_1_thread"]
    rest = rd["wall"] - rd["__init__"]
    return "\n".join([
        "", "**What stands in the way** of the 0.15 s warm Phong and 0.1 s set-up targets (numba, benchmark "
        "scene, 1920x1080, same run; `stage_profile` in phong_tools/bench/backends.py):", "",
        "| part | seconds | |", "|---|---:|---|",
        f"| set-up, `Renderer(scene, 'numba')` | {st['total']:.3f} | the larger of the two halves below, which run side by "
        f"side (`Renderer(scene, 'numpy')`: {st.get('total_numpy', float('nan')):.3f}) |",
        f"| set-up: flattening the meshes (geometry.build, numpy) | {st['flatten']:.3f} | |",
        f"| set-up: closed meshes (visibility.HiddenFaces, compiled pass jit/topology.py, second thread) | "
        f"{st['closed_meshes']:.3f} | numpy's sort: {st.get('closed_meshes_numpy', float('nan')):.3f} |",
        f"| set-up: the default shading plan (second thread, after the closed meshes) | {st['plan']:.3f} | |",
        f"| warm Phong render, default threads | {rd['wall']:.3f} | {rd['samples_covered']:,} covered of "
        f"{rd['pixels']:,} samples |",
        f"| render: per-render face tables (BandKernels, serial) | {rd['__init__']:.3f} | {rd['__init__'] / rd['wall']:.0%} |",
        f"| render: raster calls (summed over threads) | {rd['rasterize']:.3f} | |",
        f"| render: shading calls (summed over threads) | {rd['shade']:.3f} | |",
        f"| render: the rest (plan, visibility reused, threads) | {max(rest - (rd['rasterize'] + rd['shade']) / 2, 0):.3f} | "
        "the wall time left after the tables and half the thread-seconds |",
        f"| shading, one thread (threads=1) | {one['shade']:.3f} | {pr['shade_ns_per_sample_1_thread']:.0f} ns per covered sample |",
    ]) + "\n"


def backend_section(args, blender=None) -> dict:
    runs = args.runs
    doc: dict = {"load": [cpu_pressure()]}
    from phong_core import jit  # noqa: PLC0415

    doc["numba"] = jit.status() or "loaded"
    scene = benchmark_scene()
    setups = {backend: median_seconds(lambda backend=backend: Renderer(scene, backend))
              for backend in (("numpy", "numba") if doc["numba"] == "loaded" else ("numpy",))}
    r = Renderer(scene, "numba" if "numba" in setups else "numpy")
    doc["setup_seconds"] = setups.get("numba", setups["numpy"])
    doc["setup_seconds_by_backend"] = setups
    doc["triangles"] = scene.triangle_count
    warm = {}
    for backend in BACKENDS:
        for mode in SHADINGS:
            med, times, res = timed(r, runs, shading=mode, backend=backend)
            warm[f"{backend}/{mode}"] = {"seconds": med, "runs": times, "precision": res.stats["precision"]}
            print(f"  {backend} {mode} 1920x1080: {med:.3f} s", flush=True)
    gl_scene = apply_model(scene, "opengl")
    rg = Renderer(gl_scene)
    for backend in BACKENDS:
        med, times, _ = timed(rg, runs, backend=backend)
        warm[f"{backend}/opengl-gouraud"] = {"seconds": med, "runs": times}
        print(f"  {backend} OpenGL model (Gouraud) 1920x1080: {med:.3f} s", flush=True)
    try:
        med, times = _gl_seconds(gl_scene, runs)
        warm["llvmpipe/opengl-gouraud"] = {"seconds": med, "runs": times}
        print(f"  llvmpipe fixed-function 1920x1080: {med:.3f} s", flush=True)
    except Exception as e:  # noqa: BLE001 - no OSMesa: the row says why
        warm["llvmpipe/opengl-gouraud"] = {"error": f"{type(e).__name__}: {e}"}
    doc["warm"] = warm
    if jit.available():
        doc["profile"] = stage_profile(scene, runs)
    # whole processes
    procs = {}
    with tempfile.TemporaryDirectory() as tmp:
        sf = Path(tmp) / "bench.json"
        save_scene(scene, sf)
        out = Path(tmp) / "out.exr"
        base = [sys.executable, "-m", "phong_core", "render", str(sf), "-o", str(out), "--shading", "phong", "-q"]
        cold_dir = Path(tmp) / "numba-cache"
        cold_dir.mkdir()
        wall, rss = _process(base + ["--backend", "numba"], env={"NUMBA_CACHE_DIR": str(cold_dir)})
        procs["numba/first-run"] = {"seconds": wall, "peak_rss": rss}
        print(f"  first run after install (numba compiles): {wall:.2f} s", flush=True)
        for backend in BACKENDS:
            for res in (None, (3840, 2160)):
                cmd = base + ["--backend", backend] + (["--resolution", f"{res[0]}x{res[1]}"] if res else [])
                _process(cmd)  # warm-up (file cache, numba's cache)
                got = [_process(cmd) for _ in range(runs)]
                key = f"{backend}/{'3840x2160' if res else '1920x1080'}"
                procs[key] = {"seconds": statistics.median(g[0] for g in got),
                              "peak_rss": int(statistics.median(g[1] for g in got)), "runs": [g[0] for g in got]}
                print(f"  whole process {key}: {procs[key]['seconds']:.2f} s, "
                      f"{procs[key]['peak_rss'] / 2**20:.0f} MB", flush=True)
    doc["processes"] = procs
    # viewport frames
    view = {}
    spheres = None
    if blender is not None:
        try:
            spheres = blender.open(Path(args.scenes) / "07_shading_spheres.blend")
        except Exception as e:  # noqa: BLE001
            view["spheres_error"] = f"{type(e).__name__}: {e}"
    for name, sc in (("spheres", spheres), ("benchmark", scene)):
        if sc is None:
            continue
        sc = replace(sc, render=replace(sc.render, resolution_x=640, resolution_y=360, resolution_percentage=100))
        for backend in BACKENDS:
            t = _frames(sc, backend)
            view[f"{backend}/{name}"] = {"seconds": t, "fps": 1.0 / t, "triangles": sc.triangle_count}
            print(f"  viewport {name} 640x360 {backend}: {1 / t:.1f} fps", flush=True)
    doc["viewport"] = view
    doc["load"].append(cpu_pressure())
    return doc


def markdown(doc: dict) -> str:
    w = doc["warm"]
    gl = w.get("llvmpipe/opengl-gouraud", {}).get("seconds")
    lines = [f"**Backends** (benchmark scene, {doc['triangles']:,} triangles; one run, {doc['load'][0]}): "
             f"set-up {doc['setup_seconds']:.3f} s (numpy's closed-mesh test: "
             f"{doc.get('setup_seconds_by_backend', {}).get('numpy', float('nan')):.3f} s)",
             "", "| in one process, 1920x1080 | numpy | numba | numpy / numba | numba / llvmpipe |",
             "|---|---|---|---|---|"]
    for mode in (*SHADINGS, "opengl-gouraud"):
        a, b = w[f"numpy/{mode}"]["seconds"], w[f"numba/{mode}"]["seconds"]
        lines.append(f"| {mode} | {a:.3f} s | {b:.3f} s | {a / b:.1f}x | "
                     f"{f'{b / gl:.2f}' if gl and mode == 'opengl-gouraud' else ''} |")
    if gl:
        lines.append(f"| llvmpipe fixed-function (Gouraud) | | | | {gl:.3f} s |")
    p = doc["processes"]
    lines += ["", "| whole process, Phong | numpy | numba |", "|---|---|---|"]
    for res in ("1920x1080", "3840x2160"):
        a, b = p[f"numpy/{res}"], p[f"numba/{res}"]
        lines.append(f"| {res} | {a['seconds']:.2f} s, {a['peak_rss'] / 2**20:.0f} MB | "
                     f"{b['seconds']:.2f} s, {b['peak_rss'] / 2**20:.0f} MB |")
    lines.append(f"| first run after install (empty numba cache), 1920x1080 | | "
                 f"{p['numba/first-run']['seconds']:.1f} s |")
    v = doc.get("viewport", {})
    if v:
        lines += ["", "| viewport render call, 640x360, threads 1 | numpy | numba |", "|---|---|---|"]
        for name in ("spheres", "benchmark"):
            if f"numpy/{name}" in v:
                lines.append(f"| {name} ({v[f'numpy/{name}']['triangles']:,} triangles) | "
                             f"{v[f'numpy/{name}']['fps']:.0f} fps | {v[f'numba/{name}']['fps']:.0f} fps |")
    if doc.get("profile"):
        lines.append(profile_markdown(doc["profile"]).rstrip("\n"))
    return "\n".join(lines) + "\n"


def publish(md: str) -> None:
    """The tables into docs/benchmarks.md between <!-- backend-bench:start --> and <!-- backend-bench:end -->."""
    from phong_tools.studies.doc_sections import replace_section  # noqa: PLC0415

    readme = ROOT / "docs" / "benchmarks.md"
    replace_section(readme, "backend-bench", md.rstrip("\n"))
    print(f"published the backend tables to {readme}")
