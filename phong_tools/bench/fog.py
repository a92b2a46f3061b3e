"""Fog culling's benchmark (issue 17): the foggy scene with many objects, culled against unculled.

    python scripts/bench_fog.py [--resolution 320x180,1280x720] [--repeats 9] [--processes 5] [--json F]

(this module is what scripts/bench_fog.py runs)

The scene is the core twin of blend_scenes/34_fog_many_objects (``fog_many_objects``: the same
layout constants, phong_tools/scenes/fog.py, built with phong_core.builders instead of Blender):
16 small spheres near the eye, 16 large domes beyond the exp2 fog's cull distance. Everything is measured
in one run, on one machine, culled and unculled alternated so that a change in the machine's load
falls on both:

- in one process: two renderers of the scene, ``fog_cull=True`` and ``fog_cull=False`` (each keeps
  its own caches), one warm-up render each, then --repeats rounds of one render of each; the
  medians of the render times and their ratio;
- whole processes (what a user meets): the scene saved once, then --processes rounds of
  ``python -m phong_core render S -o X.exr`` and the same with ``--no-fog-cull``, wall time of
  each process (import, load, set-up, render, EXR); medians and their ratio;
- the error: max CIEDE2000 of the culled image against the unculled one over every pixel, the
  max absolute linear difference, and the bound the plan claims for it.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from phong_core import Renderer, load_scene, save_scene
from phong_core.builders import camera_look_at, uv_sphere
from phong_core.compare import delta_e2000
from phong_core.files import write_text
from phong_core.scene import Fog, Light, Material, Render, Scene, Shading

from .speed import cpu_pressure, machine
from ..scenes import fog as layout

ROOT = Path(__file__).resolve().parents[2]


def fog_many_objects(width: int = 320, height: int = 180, segments: int = layout.CULL_SEGMENTS,
                     rings: int = layout.CULL_RINGS) -> Scene:
    """The core twin of 34_fog_many_objects at ``width`` x ``height``."""
    grey = lambda v: (float(v),) * 3  # noqa: E731
    mats = tuple(Material(name=f"Near{i}", ambient=kd, diffuse=kd, specular=grey(0.4), shininess=30.0)
                 for i, kd in enumerate(layout.CULL_KD))
    mats += (Material(name="Dome", ambient=grey(layout.CULL_DOME_KD), diffuse=grey(layout.CULL_DOME_KD),
                      specular=grey(0.2), shininess=10.0),)
    meshes = [uv_sphere(layout.CULL_NEAR_RADIUS, segments, rings, c, material=k % 2, name=f"Near{k:02d}")
              for k, c in enumerate(layout.CULL_NEAR)]
    meshes += [uv_sphere(layout.CULL_FAR_RADIUS, segments, rings, c, material=2, name=f"Dome{k:02d}")
               for k, c in enumerate(layout.CULL_FAR)]
    sun = Light(type="directional", name="Sun", direction=layout.FOG_LIGHT, ambient=grey(0.0), diffuse=grey(1.0),
                specular=grey(1.0))
    cam = camera_look_at(layout.CULL_EYE, layout.CULL_TARGET, lens=layout.CULL_LENS, sensor_width=36.0,
                         clip_start=0.1, clip_end=100.0)
    return Scene(camera=cam, render=Render(width, height), meshes=tuple(meshes), materials=mats, lights=(sun,),
                 ambient=grey(layout.FOG_AMBIENT), fog=Fog(**layout.CULL_FOG), shading=Shading(mode="phong"),
                 background=layout.FOG_BACKGROUND, name="34_fog_many_objects")


def in_process(scene: Scene, repeats: int, threads: int = 0) -> dict:
    """Alternated warm renders, culled and unculled: medians (s) and the images of the last round."""
    on, off = Renderer(scene), Renderer(scene)
    res = {True: on.render(fog_cull=True, threads=threads), False: off.render(fog_cull=False, threads=threads)}
    times: dict = {True: [], False: []}
    for _ in range(repeats):
        for cull, r in ((True, on), (False, off)):
            t0 = time.perf_counter()
            res[cull] = r.render(fog_cull=cull, threads=threads)
            times[cull].append(time.perf_counter() - t0)
    culled, full = res[True], res[False]
    fc = culled.plan.fog_cull
    de = delta_e2000(culled.rgba[..., :3].reshape(-1, 3), full.rgba[..., :3].reshape(-1, 3))
    m_on, m_off = statistics.median(times[True]), statistics.median(times[False])
    return {
        "culled_s": m_on, "unculled_s": m_off, "speedup": m_off / m_on,
        "max_de2000": float(de.max()), "max_abs_linear": float(np.abs(culled.rgba - full.rgba).max()),
        "bound": fc.error, "limit": fc.bound, "cull_distance": fc.distance,
        "culled_meshes": len(fc.meshes), "meshes": len(scene.meshes),
        "fogged_pixels": float(np.mean(culled.face == -2)) if culled.face is not None else None,
        "triangles": culled.stats["triangles"], "culled_triangles": culled.stats.get("fog_culled_triangles", 0),
        "repeats": repeats,
    }


def run_process(cmd: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def whole_process(scene: Scene, repeats: int) -> dict:
    """Alternated fresh ``python -m phong_core render`` processes, culled and --no-fog-cull."""
    with tempfile.TemporaryDirectory() as tmp:
        path = save_scene(scene, Path(tmp) / "fog")
        base = [sys.executable, "-m", "phong_core", "render", str(path), "-q", "-o"]
        cmds = {True: base + [str(Path(tmp) / "on.exr")], False: base + [str(Path(tmp) / "off.exr"), "--no-fog-cull"]}
        for c in cmds.values():  # warm-up: the file cache
            run_process(c)
        times: dict = {True: [], False: []}
        for _ in range(repeats):
            for cull in (True, False):
                times[cull].append(run_process(cmds[cull]))
    m_on, m_off = statistics.median(times[True]), statistics.median(times[False])
    return {"culled_s": m_on, "unculled_s": m_off, "speedup": m_off / m_on, "repeats": repeats}


def _resolution(text: str) -> tuple[int, int]:
    w, h = text.lower().split("x")
    return int(w), int(h)


def markdown(doc: dict) -> str:
    lines = [f"Scene: {doc['scene']}. Machine: {doc['machine']}; {doc['load_start']} at the start, "
             f"{doc['load_end']} at the end.",
             f"Command: `{doc['command']}`", "",
             "| resolution | how | culled (s) | unculled (s) | speed-up | max ΔE2000 | max abs linear | bound | "
             "culled meshes | fogged pixels |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in doc["rows"]:
        p = row["in_process"]
        fogged = "" if p["fogged_pixels"] is None else f"{100 * p['fogged_pixels']:.0f} %"
        lines.append(f"| {row['resolution']} | in process, median of {p['repeats']} | {p['culled_s']:.4f} | "
                     f"{p['unculled_s']:.4f} | **{p['speedup']:.2f}x** | {p['max_de2000']:.2g} | "
                     f"{p['max_abs_linear']:.2g} | {p['bound']:.2g} (limit {p['limit']:.2g}) | "
                     f"{p['culled_meshes']} of {p['meshes']} | {fogged} |")
        w = row.get("whole_process")
        if w:
            lines.append(f"| {row['resolution']} | whole process, median of {w['repeats']} | {w['culled_s']:.3f} | "
                         f"{w['unculled_s']:.3f} | {w['speedup']:.2f}x | | | | | |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolution", default="320x180,1280x720",
                    help="comma list of WxH (default 320x180, the scene file's, and 1280x720)")
    ap.add_argument("--repeats", type=int, default=9, help="alternated rounds in one process (default 9)")
    ap.add_argument("--processes", type=int, default=5, help="alternated rounds of whole processes (default 5; 0: none)")
    ap.add_argument("--threads", type=int, default=0, help="render threads (default: one per CPU)")
    ap.add_argument("--segments", type=int, default=layout.CULL_SEGMENTS, help=argparse.SUPPRESS)  # tests: tiny
    ap.add_argument("--scene", default=None, metavar="S",
                    help="a scene file (S.json) instead of the core twin, e.g. 34_fog_many_objects extracted by "
                         "scripts/extract_scene.py")
    ap.add_argument("--json", default=None, metavar="FILE", help="also write the figures to FILE")
    args = ap.parse_args(argv)
    doc = {"machine": machine(), "load_start": cpu_pressure(), "scene": args.scene or "core twin of 34_fog_many_objects",
           "command": "python scripts/bench_fog.py " + " ".join(argv if argv is not None else sys.argv[1:]), "rows": []}
    for res in args.resolution.split(","):
        w, h = _resolution(res)
        if args.scene:
            scene = load_scene(args.scene)
            scene = replace(scene, render=replace(scene.render, resolution_x=w, resolution_y=h, resolution_percentage=100))
        else:
            scene = fog_many_objects(w, h, args.segments, max(2, args.segments // 2))
        row = {"resolution": f"{w}x{h}", "in_process": in_process(scene, args.repeats, args.threads)}
        if args.processes > 0:
            row["whole_process"] = whole_process(scene, args.processes)
        doc["rows"].append(row)
    doc["load_end"] = cpu_pressure()
    text = markdown(doc)
    print(text, end="")
    if args.json:
        write_text(Path(args.json), json.dumps(doc, indent=1) + "\n")
    return 0


def run() -> None:
    sys.exit(main())
