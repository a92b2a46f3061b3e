"""Convergence study: a tessellated UV sphere against the analytic sphere, per shading mode.

For each shading mode (flat, gouraud, phong) and tessellation level (segments x segments/2
UV sphere with exact smooth normals, phong_core.builders.uv_sphere), the core renders the
sphere in float64 at pixel centres; the reference is an independent ray tracer: the exact
ray-sphere intersection per pixel centre, the exact normal, and the course's equation in
float64 (phong_tools.oracles.reference.equation, written from the slides). The error is measured
over the pixels covered in both images (the inscribed polyhedron's silhouette is excluded;
the coverage difference is reported apart). The observed order p is the least-squares slope of
log(error) against log(h), h = 2 pi / segments the angular edge length, over the finest
levels, plus the local orders between consecutive levels.

    python scripts/convergence.py                 # prints the table
    python scripts/convergence.py --write         # also updates docs/robustness.md and
                                                  # docs/img/convergence.png
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from phong_core import render
from phong_core.builders import uv_sphere
from phong_core.files import atomic_path
from phong_core.scene import Camera, Light, Material, Render, Scene, Shading
from phong_tools.studies.doc_sections import replace_section
from phong_tools.oracles.reference import equation

ROOT = Path(__file__).resolve().parents[2]
LEVELS = (8, 16, 32, 64, 128, 256)
MODES = ("flat", "gouraud", "phong")
RES = 256
EYE = np.array([0.0, 0.0, 4.0])
LENS, SENSOR = 50.0, 36.0
MAT = Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.7, 0.5, 0.3), specular=(0.6, 0.6, 0.6), shininess=30.0)
LIGHT = Light(type="point", position=(2.0, 1.5, 3.0))
AMBIENT = (0.3, 0.3, 0.3)
FIT_FROM = 3  # least-squares fit over LEVELS[FIT_FROM - 1:] ... the finest levels


def camera() -> Camera:
    m = np.eye(4)
    m[:3, 3] = EYE  # looking down -Z, +Y up
    return Camera(world_from_camera=m, lens=LENS, sensor_width=SENSOR, clip_start=0.1, clip_end=100.0)


def analytic(res=RES):
    """Reference image (H, W, 3) and coverage of the exact sphere |p| = 1."""
    px = np.arange(res) + 0.5
    scale = SENSOR / LENS / res
    X, Y = np.meshgrid((px - res / 2) * scale, (res / 2 - px) * scale)
    d = np.stack([X, Y, -np.ones_like(X)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    b = d @ EYE
    disc = b * b - (EYE @ EYE - 1.0)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    P = EYE + t[..., None] * d
    return equation(P, P, EYE, MAT, [LIGHT], AMBIENT), hit


def study(levels=LEVELS, modes=MODES, res=RES):
    ref, hit = analytic(res)
    rows = []
    for mode in modes:
        for s in levels:
            sc = Scene(camera=camera(), render=Render(res, res), meshes=(uv_sphere(1.0, s, s // 2),), materials=(MAT,),
                       lights=(LIGHT,), ambient=AMBIENT, shading=Shading(mode=mode))
            t0 = time.perf_counter()
            img = render(sc, precision="float64", plan="full").rgba
            secs = time.perf_counter() - t0
            cov = img[..., 3] == 1
            both = cov & hit
            err = np.abs(img[..., :3] - ref)[both]
            rows.append(dict(mode=mode, segments=s, triangles=s * 2 * (s // 2 - 1), h=2 * np.pi / s,
                             mean=float(err.mean()), rms=float(np.sqrt((err ** 2).mean())), max=float(err.max()),
                             silhouette=int((cov != hit).sum()), seconds=secs))
    return rows


def orders(rows, mode, key="mean"):
    r = [x for x in rows if x["mode"] == mode]
    h = np.array([x["h"] for x in r])
    e = np.array([x[key] for x in r])
    local = np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])
    fit = np.polyfit(np.log(h[FIT_FROM - 1:]), np.log(e[FIT_FROM - 1:]), 1)[0]
    return fit, local


def table(rows) -> str:
    out = ["| mode | segments x rings | triangles | mean abs error | RMS | max | local order (mean) | silhouette px |",
           "|---|---|---|---|---|---|---|---|"]
    for mode in MODES:
        fit, local = orders(rows, mode)
        for i, x in enumerate(r for r in rows if r["mode"] == mode):
            lo = "" if i == 0 else f"{local[i - 1]:.2f}"
            out.append(f"| {mode} | {x['segments']} x {x['segments'] // 2} | {x['triangles']} | {x['mean']:.3e} | "
                       f"{x['rms']:.3e} | {x['max']:.3e} | {lo} | {x['silhouette']} |")
    out.append("")
    out.append("| mode | observed order p (mean error, least squares over segments "
               f"{LEVELS[FIT_FROM - 1]}..{LEVELS[-1]}) | observed order (RMS) | observed order (max) |")
    out.append("|---|---|---|---|")
    for mode in MODES:
        out.append(f"| {mode} | {orders(rows, mode)[0]:.2f} | {orders(rows, mode, 'rms')[0]:.2f} | "
                   f"{orders(rows, mode, 'max')[0]:.2f} |")
    return "\n".join(out)


def plot(rows, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    for mode, mk in zip(MODES, "osd"):
        r = [x for x in rows if x["mode"] == mode]
        fit, _ = orders(rows, mode)
        ax.loglog([x["segments"] for x in r], [x["mean"] for x in r], marker=mk, label=f"{mode} (p = {fit:.2f})")
    s = np.array(LEVELS, float)
    first = [x for x in rows if x["mode"] == "flat"][0]["mean"]
    ax.loglog(s, first * (s[0] / s), "k:", lw=1, label="slope 1 (h)")
    ax.loglog(s, first * (s[0] / s) ** 2, "k--", lw=1, label="slope 2 (h²)")
    ax.set_xlabel("segments (UV sphere segments x segments/2; h = 2π / segments)")
    ax.set_ylabel("mean |core − analytic| (linear RGB)")
    ax.set_title(f"Tessellated sphere vs ray-traced sphere, {RES}x{RES}, float64")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="update docs/robustness.md and docs/img/convergence.png")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = study()
    text = table(rows)
    print(text)
    print(f"\n({time.perf_counter() - t0:.1f} s)")
    if args.write:
        replace_section(ROOT / "docs" / "robustness.md", "convergence",
                        f"Generated by `python scripts/convergence.py --write`.\n\n{text}")
        plot(rows, ROOT / "docs" / "img" / "convergence.png")
        print("wrote docs/robustness.md (convergence section) and docs/img/convergence.png")

