"""The render engine's speed: viewport frames while orbiting a scene, and F12 against the core's CLI.

    python scripts/engine_bench.py [--frames 100] [--size 640x360] [--scene blend_scenes/07_shading_spheres.blend]
                                   [--gui] [--f12] [--publish] [--out out/engine_bench]

Viewport (always, bpy module): ``gpu.init()`` and a ``GPUOffScreen`` of the region's size stand
in for the 3D View. The engine's ``ViewportSession`` is synced once from the depsgraph (as
view_update is), then ``--frames`` frames orbit the view around the scene (a full turn, the
perspective projection of the scene camera at that size): each frame is the session's update
(the view's camera, the scene for it, the renderer's set-up reused), the core's render, and the
draw (texture, quad, then one pixel read back, so the GPU's work is finished and counted). The
frame time is update + render + draw; the median and 95th percentile, and the process CPU time
per frame (all threads: what the frame costs on an idle machine), are reported.

``--gui``: the same orbit in Blender's real UI (Debian's Blender 3.4 under xvfb-run, the 3D
View's region sized to ``--size``: phong_tools.packaging.engine_gui), with the whole window's redraw time.

``--f12``: the benchmark scene (blend_scenes/32_benchmark.blend, 783,360 triangles,
1920 x 1080): F12 with the engine (extraction through the render's depsgraph, the core's
set-up and render, the Render Result, the EXR written) against ``python -m phong_core render``
on the same scene extracted beforehand (a whole process: start, load, set-up, render, write),
alternated, median of ``--runs``.

``--publish`` writes the tables into docs/blender.md between ``<!-- engine-bench:start -->`` and
``<!-- engine-bench:end -->``. The machine's load average is printed with every result: the
timings are wall-clock times on a shared machine.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SCENE = ROOT / "blend_scenes" / "07_shading_spheres.blend"
BENCHMARK_SCENE = ROOT / "blend_scenes" / "32_benchmark.blend"


def load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def orbit_views(scene, depsgraph, frames: int, width: int, height: int):
    """(view, window) matrices of ``frames`` views turning once around the world's Z axis at the
    scene camera's distance and height, looking at the origin, with the camera's projection."""
    from mathutils import Matrix, Vector  # noqa: PLC0415

    cam = scene.camera.evaluated_get(depsgraph)
    window = cam.calc_matrix_camera(depsgraph, x=width, y=height)
    eye0 = cam.matrix_world.translation
    radius = math.hypot(eye0.x, eye0.y)
    for i in range(frames):
        a = 2.0 * math.pi * i / frames
        eye = Vector((radius * math.sin(a), -radius * math.cos(a), eye0.z))
        rotation = (-eye).to_track_quat("-Z", "Y").to_matrix().to_4x4()
        yield (Matrix.Translation(eye) @ rotation).inverted(), window


def viewport(blend: Path, frames: int, width: int, height: int, warmup: int = 5, threads: int = 1) -> dict:
    """The orbit in the bpy module with an offscreen GPU context (see the module docstring)."""
    import bpy  # noqa: PLC0415
    import gpu  # noqa: PLC0415
    from mathutils import Matrix  # noqa: PLC0415

    import phong_compare  # noqa: PLC0415
    from phong_compare import engine, pipeline  # noqa: PLC0415

    gpu.init()
    if not hasattr(bpy.types.Material, "phong"):
        phong_compare.register()
    scene = pipeline.open_blend(blend)
    scene.render.engine = engine.ENGINE_ID
    depsgraph = bpy.context.evaluated_depsgraph_get()
    session = engine.ViewportSession(threads=threads)
    t = time.perf_counter()
    session.sync(depsgraph)
    first_sync = time.perf_counter() - t
    offscreen = gpu.types.GPUOffScreen(width, height)
    cpu = []
    views = list(orbit_views(scene, depsgraph, frames + warmup, width, height))
    for i, (view, window) in enumerate(views):
        c0 = time.process_time()
        session.frame(width, height, view, window)
        t = time.perf_counter()
        with offscreen.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 0.0, 0.0))
            with gpu.matrix.push_pop():  # the region's pixel space, as in view_draw
                gpu.matrix.load_matrix(Matrix.Identity(4))
                gpu.matrix.load_projection_matrix(Matrix.Identity(4))
                gpu.matrix.translate((-1.0, -1.0))
                gpu.matrix.scale((2.0 / width, 2.0 / height))
                gpu.state.blend_set("ALPHA_PREMULT")
                session.draw(scene.render.film_transparent)
                gpu.state.blend_set("NONE")
            fb.read_color(width // 2, height // 2, 1, 1, 4, 0, "FLOAT")  # waits for the GPU
        session.drawn(time.perf_counter() - t)
        cpu.append(time.process_time() - c0)
        if i == warmup - 1:
            session.times.frames.clear()
            cpu.clear()
    summary = session.times.summary()
    return {"how": f"bpy module, gpu.init() offscreen (Mesa llvmpipe), {threads} thread{'s' if threads > 1 else ''}",
            "threads": threads, "blender": bpy.app.version_string,
            "scene": blend.name, "size": [width, height], "triangles": session.base.triangle_count,
            "first_sync_ms": 1000 * first_sync, "mesh_reads": session.cache.reads, **summary,
            "cpu_ms": {"median_ms": 1000 * statistics.median(cpu), "p95_ms": 1000 * _p95(cpu)},
            "fps_median": 1000.0 / summary["frame"]["median_ms"], "load": load()}


def _p95(values) -> float:
    import numpy as np  # noqa: PLC0415

    return float(np.percentile(values, 95))


def gui(blend: Path, frames: int, width: int, height: int, out: Path) -> dict:
    """The orbit in Blender's UI: Debian's Blender under xvfb-run (phong_tools.packaging.engine_gui)."""
    exe = shutil.which("blender")
    if exe is None or shutil.which("xvfb-run") is None:
        return {"error": "needs 'blender' and 'xvfb-run' on PATH"}
    out.mkdir(parents=True, exist_ok=True)
    win_w, win_h = width, max(height + 120, 480)  # the 3D View's region is fitted to the size inside it
    screen = f"-screen 0 {max(1280, win_w + 64)}x{max(800, win_h + 64)}x24"
    cmd = ["xvfb-run", "-a", "-s", screen, exe, "--factory-startup", "-p", "0", "0",
           str(win_w), str(win_h), "-P", str(ROOT / "scripts" / "engine_gui.py"), "--",
           str(out), "--blend", str(blend), "--frames", str(frames), "--size", f"{width}x{height}"]
    bpy_dir = os.path.dirname(importlib.util.find_spec("bpy").origin) if importlib.util.find_spec("bpy") else None
    env = {k: v for k, v in os.environ.items() if not (bpy_dir and bpy_dir in v)}  # no bpy OCIO config for 3.4
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, env=env)
    path = out / "gui.json"
    if not path.exists():
        return {"error": f"no gui.json (exit {proc.returncode}): {proc.stderr[-500:]}"}
    r = json.loads(path.read_text())
    redraw = r.get("redraw_s", [])
    r["redraw_ms"] = {"median_ms": 1000 * statistics.median(redraw), "p95_ms": 1000 * _p95(redraw)} if redraw else {}
    r.pop("frame_times", None)
    r.pop("redraw_s", None)
    r["how"] = f"Blender {r.get('blender')} UI under xvfb-run (Mesa llvmpipe), wm.redraw_timer per frame"
    r["load"] = load()
    return r


COURSE_SCENES = "01-20,33"  # blend_scenes/README.md: the course's figures and its toon scene


def course_scenes(spec: str = COURSE_SCENES) -> list[Path]:
    """The bundled scenes numbered in ``spec`` ('01-20,33')."""
    wanted = set()
    for part in spec.split(","):
        lo, _, hi = part.partition("-")
        wanted.update(range(int(lo), int(hi or lo) + 1))
    return sorted(p for p in (ROOT / "blend_scenes").glob("*.blend") if int(p.name[:2]) in wanted)


def gui_orbits(scenes: list[Path], frames: int, width: int, height: int, out: Path) -> list[dict]:
    """The orbit in Blender's UI (``gui``) for each scene: the frame rate while the view moves
    (one whole redraw of the window per orbit step, ``wm.redraw_timer``: the engine's view_draw,
    Blender's overlays and the buffer swap; 1 / the median redraw) and the seconds from the last
    step to the engine's own full-resolution frame (``refined_after_s``)."""
    rows = []
    for blend in scenes:
        r = gui(blend, frames, width, height, out / blend.stem)
        s = r.get("summary") or {}
        factors = r.get("factors") or []
        rows.append({"scene": blend.stem, "error": r.get("error") or "; ".join(r.get("errors", [])) or None,
                     "region": r.get("region"), "redraw_ms": r.get("redraw_ms", {}),
                     "fps": 1000.0 / r["redraw_ms"]["median_ms"] if r.get("redraw_ms") else None,
                     "factor": statistics.mode(factors) if factors else None,
                     "frame_ms": (s.get("frame") or {}).get("median_ms"),
                     "render_ms": (s.get("render") or {}).get("median_ms"),
                     "refined_after_s": r.get("refined_after_s"), "depth_ms": r.get("depth_ms"),
                     "engine_frames": s.get("frames"),  # images the engine rendered: the orbit's, the first, the refined
                     "blender": r.get("blender"), "load": r.get("load")})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def gui_table(rows: list[dict], frames: int, width: int, height: int) -> str:
    ok = [r for r in rows if r["fps"] is not None]
    lines = [f"Measured by `python scripts/engine_bench.py --gui-scenes {COURSE_SCENES} --size {width}x{height} "
             f"--frames {frames}` on {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
             f"{time.strftime('%Y-%m-%d')}: Blender {ok[0]['blender'] if ok else '?'} under xvfb-run (Mesa llvmpipe), "
             "the 3D View maximized, its region at that size, Rendered shading with Phong (course), the numpy "
             f"backend (the zips bundle no numba); {frames} orbit steps, each one whole redraw of the window "
             "(wm.redraw_timer: the engine's view_draw, Blender's overlays, the swap). Frames per second: 1 / "
             "the median redraw. Refined: seconds from the last step to the engine's own full-resolution frame "
             f"(its timer, {0.15:.2f} s after the last change, then the full render). Load average "
             f"{ok[-1]['load'] if ok else '?'} at the end: wall-clock times on a shared machine.", "",
             "| scene | region | fps while orbiting | redraw median / p95 (ms) | coarse factor | engine frame (ms) | "
             "of it the core's render (ms) | engine images per step | refined after (s) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if r["fps"] is None:
            lines.append(f"| {r['scene']} | | error: {r['error'][-120:]} | | | | | | |")
            continue
        refined = f"{r['refined_after_s']:.2f}" if r["refined_after_s"] is not None else "not within 5 s"
        lines.append(f"| {r['scene']} | {r['region'][0]}x{r['region'][1]} | {r['fps']:.1f} | "
                     f"{r['redraw_ms']['median_ms']:.0f} / "
                     f"{r['redraw_ms']['p95_ms']:.0f} | 1/{r['factor']} | {r['frame_ms']:.1f} | {r['render_ms']:.1f} | "
                     f"{(r.get('engine_frames') or 0) / frames:.2f} | {refined} |")
    return "\n".join(lines)


def f12(runs: int, out: Path) -> dict:
    """F12 with the engine on the benchmark scene against the core's CLI on the same scene."""
    import bpy  # noqa: PLC0415

    import phong_compare  # noqa: PLC0415
    from phong_compare import engine, pipeline  # noqa: PLC0415
    from phong_core.scenefile import save_scene  # noqa: PLC0415

    if not hasattr(bpy.types.Material, "phong"):
        phong_compare.register()
    out.mkdir(parents=True, exist_ok=True)
    scene = pipeline.open_blend(BENCHMARK_SCENE)
    core_scene, _ = pipeline.extract(scene)
    save_scene(core_scene, out / "benchmark")
    scene.render.engine = engine.ENGINE_ID
    scene.render.filepath = str(out / "f12.exr")
    settings = scene.render.image_settings
    settings.file_format, settings.color_depth = "OPEN_EXR", "32"
    cli = [sys.executable, "-m", "phong_core", "render", str(out / "benchmark.json"), "-o", str(out / "cli.exr"), "-q"]
    t_f12, t_cli = [], []
    for _ in range(runs):
        t = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        t_f12.append(time.perf_counter() - t)
        t = time.perf_counter()
        subprocess.run(cli, check=True)
        t_cli.append(time.perf_counter() - t)
    f, c = statistics.median(t_f12), statistics.median(t_cli)
    return {"scene": BENCHMARK_SCENE.name, "triangles": core_scene.triangle_count,
            "size": [core_scene.render.width, core_scene.render.height], "runs": runs,
            "f12_s": t_f12, "cli_s": t_cli, "f12_median_s": f, "cli_median_s": c, "ratio": f / c,
            "blender": bpy.app.version_string, "load": load()}


def table(result: dict) -> str:
    """The tables of docs/blender.md's engine section."""
    more = result.get("viewport_more", [])
    threads = ",".join(str(v["threads"]) for v in [result["viewport"]] + more)
    lines = [f"Measured by `python scripts/engine_bench.py{f' --threads {threads}' if more else ''}"
             f"{' --gui' if 'gui' in result else ''}"
             f"{' --f12' if 'f12' in result else ''}` on {platform.processor() or platform.machine()}, "
             f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')} (load average {result['viewport']['load']} "
             "while it ran: wall-clock times on a shared machine).", ""]
    v = result["viewport"]
    lines += [f"**Viewport** ({v['scene']}, {v['triangles']:,} triangles, {v['size'][0]}x{v['size'][1]}, "
              f"{v['frames']} frames orbiting the scene; frame = update + render + draw, medians of each part):", "",
              "| where | frame median (ms) | frame p95 (ms) | update | render | draw | CPU per frame, median / p95 (ms) |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for v in [result["viewport"]] + result.get("viewport_more", []):
        lines.append(f"| {v['how']} | {v['frame']['median_ms']:.1f} | {v['frame']['p95_ms']:.1f} | "
                     f"{v['update']['median_ms']:.2f} | {v['render']['median_ms']:.1f} | {v['draw']['median_ms']:.1f} | "
                     f"{v['cpu_ms']['median_ms']:.1f} / {v['cpu_ms']['p95_ms']:.1f} |")
    g = result.get("gui")
    if g and "summary" in g:
        s = g["summary"]
        lines.append(f"| {g['how']} | {s['frame']['median_ms']:.1f} | {s['frame']['p95_ms']:.1f} | "
                     f"{s['update']['median_ms']:.2f} | {s['render']['median_ms']:.1f} | {s['draw']['median_ms']:.1f} | "
                     f"(whole redraw {g['redraw_ms']['median_ms']:.0f}) |")
    f = result.get("f12")
    if f:
        lines += ["", f"**F12** ({f['scene']}, {f['triangles']:,} triangles, {f['size'][0]}x{f['size'][1]}, "
                      f"median of {f['runs']}): the engine {f['f12_median_s']:.2f} s (extraction, set-up, render, "
                      f"Render Result, EXR), the core's CLI {f['cli_median_s']:.2f} s (a whole process): "
                      f"**{f['ratio']:.2f}x**."]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--scene", type=Path, default=DEFAULT_SCENE)
    ap.add_argument("--threads", default="1", help="comma list of the viewport's core threads to measure (first: the engine's)")
    ap.add_argument("--gui", action="store_true", help="also the orbit in Blender's UI (blender, xvfb-run)")
    ap.add_argument("--f12", action="store_true", help="also F12 on the benchmark scene against the CLI")
    ap.add_argument("--gui-scenes", default=None, metavar="NUMBERS",
                    help=f"only the orbit in Blender's UI on these bundled scenes ('{COURSE_SCENES}': the course's), "
                         "a table of frame rates (with --publish: into docs/blender.md, section engine-gui)")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("out/engine_bench"))
    ap.add_argument("--publish", action="store_true", help="write the tables into docs/blender.md")
    args = ap.parse_args(argv)
    w, h = (int(x) for x in args.size.split("x"))
    if args.gui_scenes:
        rows = gui_orbits(course_scenes(args.gui_scenes), args.frames, w, h, args.out / "gui-scenes")
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "engine_gui_scenes.json").write_text(json.dumps(rows, indent=1))
        text = gui_table(rows, args.frames, w, h)
        print(text)
        if args.publish:
            from ..studies.doc_sections import replace_section  # noqa: PLC0415

            replace_section(ROOT / "docs" / "blender.md", "engine-gui", text)
        return 0
    threads = [int(t) for t in args.threads.split(",")]
    result = {"viewport": viewport(args.scene, args.frames, w, h, threads=threads[0])}
    print(json.dumps(result["viewport"], indent=1), flush=True)
    result["viewport_more"] = [viewport(args.scene, args.frames, w, h, threads=t) for t in threads[1:]]
    if args.gui:
        result["gui"] = gui(args.scene, args.frames, w, h, args.out / "gui")
        print(json.dumps(result["gui"], indent=1), flush=True)
    if args.f12:
        with tempfile.TemporaryDirectory() as tmp:
            result["f12"] = f12(args.runs, Path(tmp))
        print(json.dumps(result["f12"], indent=1), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "engine_bench.json").write_text(json.dumps(result, indent=1))
    text = table(result)
    print(text)
    if args.publish:
        from ..studies.doc_sections import replace_section  # noqa: PLC0415

        replace_section(ROOT / "docs" / "blender.md", "engine-bench", text)
    return 0
