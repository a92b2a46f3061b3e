"""Regenerate the pictures the README shows.

    .venv/bin/python scripts/make_readme_figures.py                 # renders and heat maps
    .venv/bin/python scripts/make_readme_figures.py --report DIR    # + a screenshot of DIR/index.html

docs/img/shading_*.png: three UV spheres of increasing tessellation (12x6, 24x12, 64x32) under one
point light, rendered by phong_core with each shading mode at 4 spp (sRGB, 'Standard' view).
docs/img/heat_*_vs_phong.png: CIEDE2000 of flat and Gouraud against per-pixel Phong at 16 spp
(what each approximation costs on this scene). docs/img/shading_toon.png: the same spheres with toon
shading (K = 3 bands at 0.2 and 0.6, `--toon` renders only it). docs/img/report.png and report_scene.png: a batch
report (its top, and one scene's section) in headless Chromium (needs `chromium`).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from phong_core import render
from phong_core.compare import compare, write_heatmap
from phong_core.files import atomic_path
from phong_core.imageio import write_png
from phong_core.scene import TOON_EDGES, Scene
from phong_tools.scenes.example import course_scene

ROOT = Path(__file__).resolve().parents[2]
IMG = ROOT / "docs" / "img"


def toon_scene(width=480, height=200) -> Scene:
    """The README's scene with toon shading: three bands at N.L (and specular factor) 0.2 and 0.6,
    and Ka = 0.3 Kd, so the unlit band keeps the material's hue."""
    sc = course_scene("phong", width, height)
    m = sc.materials[0]
    mat = replace(m, ambient=tuple(0.3 * c for c in m.diffuse), toon_bands=3, toon_edges=(0.2, 0.6) + TOON_EDGES[2:])
    return replace(sc, materials=(mat,)).with_shading(toon=True)


def toon_figure() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    r = render(toon_scene(), spp=4)
    write_png(IMG / "shading_toon.png", r.rgba)
    print(f"wrote {IMG / 'shading_toon.png'} ({r.seconds:.2f} s)")


def renders_and_heatmaps() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    ref = render(course_scene("phong"), spp=16, precision="float64").rgba
    for mode in ("flat", "gouraud", "phong"):
        r = render(course_scene(mode), spp=4)
        write_png(IMG / f"shading_{mode}.png", r.rgba)
        print(f"wrote {IMG / f'shading_{mode}.png'} ({r.seconds:.2f} s)")
        if mode != "phong":
            c = compare(render(course_scene(mode), spp=16, precision="float64").rgba, ref)
            write_heatmap(IMG / f"heat_{mode}_vs_phong.png", c.heat, vmax=20.0, title=f"ΔE2000, {mode} vs Phong")
            print(f"wrote {IMG / f'heat_{mode}_vs_phong.png'} (mean ΔE {c.delta_e2000['mean']:.2f}, "
                  f"p99 {c.delta_e2000['p99']:.1f}, above 1: {100 * c.above_jnd:.0f}%)")


def report_screenshot(report_dir: Path, anchor: str | None = None, name: str = "report.png",
                      size: str = "1280,1700") -> int:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print("error: chromium is not installed (apt-get install chromium)", file=sys.stderr)
        return 2
    page = (report_dir / "index.html").resolve()
    if not page.exists():
        print(f"error: {page} does not exist (run scripts/batch.py first)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as profile, atomic_path(IMG / name) as shot:
        subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                        "--disable-background-networking", "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={profile}", f"--window-size={size}", "--hide-scrollbars",
                        "--virtual-time-budget=3000", f"--screenshot={shot}",
                        page.as_uri() + (f"?scene={anchor}" if anchor else "")],
                       check=True, capture_output=True, timeout=120)
    print(f"wrote {IMG / name}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--report", type=Path, help="a batch output folder to screenshot")
    ap.add_argument("--only-report", action="store_true", help="only the report screenshot")
    ap.add_argument("--toon", action="store_true", help="only the toon figure")
    args = ap.parse_args()
    if args.toon:
        toon_figure()
        return 0
    if not args.only_report:
        renders_and_heatmaps()
        toon_figure()
    if args.report:
        return (report_screenshot(args.report)
                or report_screenshot(args.report, "07_shading_spheres", "report_scene.png", "1280,1000"))
    return 0

