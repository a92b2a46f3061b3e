"""A synthetic batch report of any size (scripts/synthetic_report.py --runs 10000 --out DIR).

Plausible scenes and runs (parity and native, every statistic the real report has, a few
errors) with a handful of small PNGs that every image path points to, so the page can be opened
and timed at scale without rendering anything. Deterministic for a given --seed.
"""

from __future__ import annotations

import argparse
import json
import math
import random
from pathlib import Path

import numpy as np

ENGINES = ("cycles", "eevee")
SHADINGS = ("flat", "gouraud", "phong")


def _stats(rng, scale) -> dict:
    mean = rng.lognormvariate(math.log(scale), 1.0)
    return {"mean": mean, "p95": mean * 3, "p99": mean * 5, "p999": mean * 8, "max": mean * 12}


def _run(rng, engine, shading, against, images) -> dict:
    scale = 0.02 if against == "nodes" else 2.0
    run = {"engine": engine, "shading": shading, "against": against, "status": "ok", "error": None,
           "delta_e2000": _stats(rng, scale), "above_jnd": rng.random() * (0.01 if against == "nodes" else 0.4),
           "delta_e_itp": {"mean": 0.1, "p99": 0.3, "max": 1.0}, "coverage_mismatch": 0.0,
           "coverage_mismatch_pixels": 0, "visibility_mismatch": rng.random() * 1e-3,
           "visibility_mismatch_pixels": rng.randrange(20), "delta_e2000_all": _stats(rng, scale),
           "above_jnd_all": 0.0, "pixels_compared": rng.randrange(10000, 60000), "max_abs_linear": 1e-3,
           "core_seconds": rng.random(), "blender_seconds": rng.random() * 5, "heat_scale": 1.0}
    if against == "nodes":
        run.update(oiio={"PSNR": 90.0}, images={k: images[k] for k in ("core", "blender", "heat")})
    else:
        run.update(native_config="isolated", delta_e_hyab=_stats(rng, 2 * scale), flip=_stats(rng, 0.05),
                   noise_floor={"max": 0.0, "mean": 0.0, "pixels": 1000}, per_material={},
                   fitted={"delta_e2000": _stats(rng, scale / 3), "delta_e_hyab": _stats(rng, scale / 2),
                           "flip": _stats(rng, 0.02), "pixels_compared": 1000,
                           "materials": {"Material": {"ambient": [0.5, 0.2, 0.1], "diffuse": [0.5, 0.2, 0.1],
                                                      "specular": [0.3, 0.3, 0.3], "emission": [0, 0, 0],
                                                      "shininess": 30.0, "specular_model": "phong"}}},
                   images=dict(images))
    return run


def make_report(runs: int, seed: int = 0) -> dict:
    rng = random.Random(seed)
    per_scene = len(ENGINES) * len(SHADINGS) * 2  # parity and native
    images = {k: f"img/{k}.png" for k in ("core", "blender", "heat", "heat_hyab", "heat_flip", "core_fitted",
                                          "heat_fitted", "heat_hyab_fitted", "heat_flip_fitted")}
    scenes, made = [], 0
    k = 0
    while made < runs:
        n = min(per_scene, runs - made)
        combos = [(e, s, a) for a in ("nodes", "native") for e in ENGINES for s in SHADINGS][:n]
        scene = {"scene": f"scene_{k:05d}", "blend": f"scenes/scene_{k:05d}.blend", "status": "ok", "error": None,
                 "key": None, "width": 320, "height": 180, "triangles": rng.randrange(100, 100000), "lights": 2,
                 "color_space": "Linear Rec.709", "blender_version": "5.3.0", "skipped": [],
                 "runs": [_run(rng, *c, images) for c in combos], "native_config": "isolated"}
        if k % 97 == 5:  # a few failed files
            scene.update(status="error", error="RuntimeError: the Blender render wrote no image", runs=[])
        scenes.append(scene)
        made += n
        k += 1
    return {"format": "phong-batch-report", "version": 1, "generated": "synthetic", "machine": "synthetic",
            "settings": {"engines": list(ENGINES), "shadings": list(SHADINGS), "against": ["nodes", "native"]},
            "code_version": "synthetic", "shard": "1/1", "seconds": 0.0, "time_split": {}, "scenes": scenes}


def write(out: Path, runs: int, seed: int = 0) -> Path:
    from phong_core.imageio import write_png8  # noqa: PLC0415

    from .report import write_all  # noqa: PLC0415

    out.mkdir(parents=True, exist_ok=True)
    (out / "img").mkdir(exist_ok=True)
    for name in ("core", "blender", "heat", "heat_hyab", "heat_flip", "core_fitted", "heat_fitted", "heat_hyab_fitted",
                 "heat_flip_fitted"):
        write_png8(out / "img" / f"{name}.png", np.full((18, 32, 3), (40 + 20 * len(name)) % 256, dtype=np.uint8))
    write_all(out, make_report(runs, seed))
    return out / "index.html"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/synthetic_report.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be at least 1")
    page = write(args.out, args.runs, args.seed)
    print(f"wrote {page} ({args.runs} runs)")
    return 0
