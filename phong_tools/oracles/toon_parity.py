"""Toon shading: the core against Blender through the Phong node setup, bands pixel by pixel.

    python scripts/toon_parity.py [--engines cycles,eevee] [--modes phong,gouraud,flat]
    blender -b --factory-startup -P scripts/toon_parity.py -- --engines cycles --modes phong --save-only --out DIR

The scene (``toon_scene``) lights two spheres and a ground plane with one light whose colour
channels keep the terms apart: every material's Kd is red only, its Ks green only and its Ka
blue only, the light has no ambient and no attenuation (a spot: exponent 0), fog is off. The
red channel is then Kd_r q(N.L) [inside the cone] and the green one Ks_g q(spec) [...], so the
band index of each term is read back from either image (``band_indices``): the test counts the
pixels where Blender's band differs from the core's, next to the usual CIEDE2000 statistics.
The spheres have different band counts (K = 3, 4) and uneven edges, the ground K = 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

# (name, Kd red, Ks green, Ka blue, shininess, K, edges)
MATERIALS = (("Toon3", 0.8, 0.6, 0.1, 30.0, 3, (0.25, 0.6)),
             ("Toon4", 0.7, 0.5, 0.15, 12.0, 4, (0.15, 0.45, 0.8)),
             ("Toon2", 0.6, 0.0, 0.05, 1.0, 2, (0.5,)))


def toon_scene(kind: str, width: int = 128, height: int = 96):
    """The toon parity scene in the current Blender session (phong_tools.oracles.blender_scenes helpers)."""
    from . import blender_scenes as bs  # noqa: PLC0415

    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = width, height
    bs.camera(scene, location=(0.0, -6.0, 2.2), target=(0.0, 0.0, 0.0))
    mats = []
    for name, kd, ks, ka, n, k, edges in MATERIALS:
        mats.append(bs.material(name, dict(ambient=(0.0, 0.0, ka), diffuse=(kd, 0.0, 0.0), specular=(0.0, ks, 0.0),
                                           emission=(0.0, 0.0, 0.0), shininess=n, toon_bands=k,
                                           toon_edges=tuple(edges) + (1.0,) * (7 - len(edges)))))
    bs.uv_sphere("SphereK3", 48, 24, (-1.1, 0.0, 0.0), 1.0, mat=mats[0])
    bs.uv_sphere("SphereK4", 24, 12, (1.1, 0.2, 0.1), 0.9, mat=mats[1])
    bs.plane("Ground", 8.0, (0.0, 0.0, -1.0), mat=mats[2])
    white = dict(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0))
    if kind == "point":
        bs.light(scene, "point", location=(2.5, -4.0, 3.5), phong=dict(constant_attenuation=1.0, linear_attenuation=0.0,
                                                                       quadratic_attenuation=0.0, **white))
    elif kind == "directional":
        bs.light(scene, "directional", location=(2.0, -3.0, 5.0), phong=white)
    else:
        bs.light(scene, "spot", location=(-0.5, -4.0, 4.0), target=(0.0, 0.0, -0.5), spot_size=math.radians(70.0),
                 spot_blend=0.0, phong=dict(constant_attenuation=1.0, linear_attenuation=0.0, quadratic_attenuation=0.0,
                                            spot_exponent=0.0, **white))
    bs.set_scene_phong(scene, use_world_ambient=False, ambient=(0.2, 0.2, 0.2), shading=dict(toon=True),
                       fog=dict(mode="off"))
    return scene


def band_indices(rgba: np.ndarray, material: np.ndarray, core_scene) -> tuple[np.ndarray, np.ndarray]:
    """(diffuse band, specular band) per pixel: red / Kd_r and green / Ks_g times K - 1, rounded
    (-1 where the pixel shows no material of the scene, or one without specular for the latter)."""
    diffuse = np.full(rgba.shape[:2], -1, dtype=np.int64)
    specular = diffuse.copy()
    for i, m in enumerate(core_scene.materials):
        at = material == i
        k = m.toon_bands - 1
        diffuse[at] = np.rint(rgba[..., 0][at] / m.diffuse[0] * k)
        if m.specular[1] > 0:
            specular[at] = np.rint(rgba[..., 1][at] / m.specular[1] * k)
    return diffuse, specular


def run_case(kind: str, mode: str, engine: str, out_dir: Path, width: int = 128, height: int = 96) -> dict:
    """Render the toon scene with the core and with ``engine``; ΔE2000 statistics (as is, and
    with Blender's rounding reproduced: precision.emulate) and band mismatches per term."""
    core_scene, blender, seconds = render_blender(kind, mode, engine, out_dir, width, height)
    out = compare_case(core_scene, blender, engine, mode)
    out.update(light=kind, blender_seconds=seconds)
    return out


def render_blender(kind: str, mode: str, engine: str, out_dir: Path, width: int = 128, height: int = 96):
    """The toon scene extracted and rendered by ``engine`` in the running Blender: (core scene,
    Blender's RGBA, seconds); both are also saved as ``toon_<engine>_<mode>_<kind>.json / .exr``
    in ``out_dir`` (a Blender without the project's Python, 3.4, compares them elsewhere)."""
    from phong_compare import pipeline  # noqa: PLC0415
    from phong_core.scenefile import save_scene  # noqa: PLC0415

    scene = toon_scene(kind, width, height)
    core_scene, _ = pipeline.extract(scene, shading=mode)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = out_dir / f"toon_{engine.lower()}_{mode}_{kind}"
    save_scene(core_scene, stem)
    with pipeline.phong_setup(scene, core_scene, mode):
        blender, seconds = pipeline.render(scene, engine, stem.with_suffix(".exr"))
    return core_scene, blender, seconds


def compare_case(core_scene, blender: np.ndarray, engine: str, mode: str, version=None) -> dict:
    """The core's render of ``core_scene`` (and with the rounding of Blender ``version`` reproduced)
    against Blender's image: ΔE2000 statistics and the pixels in another band, per term."""
    from phong_compare import precision  # noqa: PLC0415
    from phong_core.compare import compare  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    renderer = Renderer(core_scene)
    result = renderer.render()
    core = result.rgba
    explained_scene = precision.emulate(core_scene, engine, mode, version=version)
    explained = precision.render_target(Renderer(explained_scene).render().rgba, engine, version)
    covered = (core[..., 3] > 0.999) & (blender[..., 3] > 0.999)
    material = np.where(result.face >= 0, renderer.geometry.material_index[np.maximum(result.face, 0)], -1)
    material = np.where(covered, material, -1)
    bands = {name: band_indices(image, material, core_scene)
             for name, image in (("core", core), ("explained", explained), ("blender", blender))}
    out = {"engine": engine.lower(), "mode": mode, "pixels": int(covered.sum())}
    for key, image in (("raw", core), ("explained", explained)):
        c = compare(image, blender, core_scene.color_space)
        d, s = bands["core" if key == "raw" else "explained"]
        bd, bs_ = bands["blender"]
        out[key] = {"de_max": c.delta_e2000["max"], "de_p99": c.delta_e2000["p99"], "de_mean": c.delta_e2000["mean"],
                    "max_abs": c.max_abs_linear, "coverage_mismatch": c.coverage_mismatch_pixels,
                    "diffuse_band_mismatch": int(((d != bd) & (d >= 0)).sum()),
                    "specular_band_mismatch": int(((s != bs_) & (s >= 0)).sum())}
    lit = bands["core"][0]
    out["diffuse_bands_seen"] = sorted(set(np.unique(lit[lit >= 0]).tolist()))
    spec = bands["core"][1]
    out["specular_bands_seen"] = sorted(set(np.unique(spec[spec >= 0]).tolist()))
    out["images"] = {"core": core, "explained": explained, "blender": blender}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engines", default="cycles,eevee")
    ap.add_argument("--modes", default="phong,gouraud,flat")
    ap.add_argument("--lights", default="point,directional,spot")
    ap.add_argument("--out", default="out/toon_parity")
    ap.add_argument("--save-only", action="store_true",
                    help="only the extracted scenes and Blender's images (a Blender whose Python has no colour-science)")
    args = ap.parse_args(sys.argv[sys.argv.index("--") + 1:] if argv is None and "--" in sys.argv else argv)
    rows = []
    for engine in args.engines.split(","):
        for mode in args.modes.split(","):
            for kind in args.lights.split(","):
                if args.save_only:
                    render_blender(kind, mode, engine.upper(), Path(args.out))
                    continue
                r = run_case(kind, mode, engine.upper(), Path(args.out))
                r.pop("images")
                rows.append(r)
                a, e = r["raw"], r["explained"]
                print(f"{r['engine']} {mode} {kind}: {r['pixels']} px; as is p99 ΔE {a['de_p99']:.3g} max {a['de_max']:.3g}, "
                      f"band mismatch diffuse {a['diffuse_band_mismatch']} specular {a['specular_band_mismatch']}; "
                      f"explained max ΔE {e['de_max']:.3g}, band mismatch {e['diffuse_band_mismatch']} / "
                      f"{e['specular_band_mismatch']}", flush=True)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    if not args.save_only:
        (Path(args.out) / "toon_parity.json").write_text(json.dumps(rows, indent=1))
    return 0
