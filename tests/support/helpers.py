"""Test helpers: the Phong equation written out per pixel, and saving actual/expected/difference
images when a test fails.

Nothing here calls the renderer's camera, raster or lighting code: expected values are
computed from closed forms so that the tests check the renderer, not themselves. The
independent pinhole camera and the small scene constructors the tests share with the studies
are in phong_tools.oracles.reference and phong_tools.oracles.simple_scenes.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np

from phong_core.scene import Material

FAIL_DIR = Path(os.environ.get("PHONG_TEST_FAILURES", "out/test-failures"))


def phong_reference(P, N, eye, mat: Material, lights, ambient, specular="phong"):
    """The course's equation evaluated in float64 with (..., 3) arrays, written from the slides."""
    P, N = np.asarray(P, float), np.asarray(N, float)
    N = N / np.linalg.norm(N, axis=-1, keepdims=True)
    V = np.asarray(eye, float) - P
    V /= np.linalg.norm(V, axis=-1, keepdims=True)
    I = np.asarray(mat.emission, float) + np.asarray(ambient) * np.asarray(mat.ambient) + np.zeros_like(P)
    for l in lights:
        if l.type == "directional":
            L = -np.asarray(l.direction, float) / np.linalg.norm(l.direction) + np.zeros_like(P)
            f = np.ones(P.shape[:-1])
        else:
            D = np.asarray(l.position, float) - P
            d = np.linalg.norm(D, axis=-1)
            L = D / d[..., None]
            f = 1.0 / (l.constant_attenuation + l.linear_attenuation * d + l.quadratic_attenuation * d * d)
            if l.type == "spot" and l.spot_cutoff != 180.0:
                S = np.asarray(l.direction, float) / np.linalg.norm(l.direction)
                c = np.sum(-L * S, axis=-1)
                f = f * np.where(c >= np.cos(np.radians(l.spot_cutoff)), np.clip(c, 0, 1) ** l.spot_exponent, 0.0)
        ndl = np.sum(N * L, axis=-1)
        if specular == "phong":
            R = 2 * ndl[..., None] * N - L
            base = np.sum(R * V, axis=-1)
        else:
            H = L + V
            H /= np.linalg.norm(H, axis=-1, keepdims=True)
            base = np.sum(N * H, axis=-1)
        s = np.where(ndl > 0, np.clip(base, 0, 1) ** mat.shininess, 0.0)
        I = I + f[..., None] * (np.asarray(l.ambient) * mat.ambient + np.asarray(l.diffuse) * mat.diffuse
                                * np.maximum(ndl, 0)[..., None] + np.asarray(l.specular) * mat.specular * s[..., None])
    return I


def save_failure(name: str, actual: np.ndarray, expected: np.ndarray, mask=None) -> Path:
    """Write actual / expected / |difference| PNGs for a failed image test; returns the folder."""
    from phong_core.imageio import write_png

    d = FAIL_DIR / name
    d.mkdir(parents=True, exist_ok=True)
    a, e = np.asarray(actual, float)[..., :3], np.asarray(expected, float)[..., :3]
    diff = np.abs(a - e)
    if mask is not None:
        diff = np.where(mask[..., None], diff, 0)
    top = max(float(diff.max()), 1e-12)
    write_png(d / "actual.png", a)
    write_png(d / "expected.png", e)
    write_png(d / "difference.png", diff / top)
    return d


def assert_image_close(name, actual, expected, mask, atol, rtol=0.0):
    """Assert |actual - expected| <= atol + rtol*|expected| on ``mask``; save images if not."""
    a, e = np.asarray(actual, float)[..., :3], np.asarray(expected, float)[..., :3]
    err = np.abs(a - e) - rtol * np.abs(e)
    bad = (err > atol).any(axis=-1) & mask
    if bad.any():
        d = save_failure(name, np.where(mask[..., None], a, 0), np.where(mask[..., None], e, 0), mask)
        worst = np.unravel_index(np.argmax(np.where(mask, err.max(-1), -np.inf)), mask.shape)
        raise AssertionError(f"{name}: {int(bad.sum())} of {int(mask.sum())} pixels differ by more than {atol} "
                             f"(worst {err.max():.3g} at row {worst[0]}, col {worst[1]}: actual {a[worst]}, "
                             f"expected {e[worst]}); images in {d}")


def default_sigint() -> None:
    """For ``subprocess.Popen(preexec_fn=...)``: the child gets SIGINT's default action. A shell
    that starts the suite as a background job ignores SIGINT, and a child inherits that
    disposition (Python then installs no KeyboardInterrupt handler), so a test that sends SIGINT
    sets it itself."""
    import signal  # noqa: PLC0415

    signal.signal(signal.SIGINT, signal.SIG_DFL)


BATCH = Path(__file__).resolve().parents[2] / "scripts" / "batch.py"


def run_batch(args, timeout: float = 900):
    """``scripts/batch.py ARGS --no-progress`` in a child process: its CompletedProcess (text)."""
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    return subprocess.run([sys.executable, str(BATCH), *map(str, args), "--no-progress"], capture_output=True,
                          text=True, timeout=timeout, cwd=BATCH.parents[1])


@contextlib.contextmanager
def registered_addon():
    """The add-on registered in this bpy module for the block (and unregistered after it, unless
    it was registered before): yields the phong_compare package."""
    import bpy  # noqa: PLC0415
    import phong_compare  # noqa: PLC0415

    mine = not hasattr(bpy.types.Scene, "phong")
    if mine:
        phong_compare.register()
    try:
        yield phong_compare
    finally:
        if mine:
            phong_compare.unregister()


def batch_report(args, out: Path, timeout: float = 900):
    """``run_batch(args)`` that must exit 0 (the tails of its output as the failure's message),
    and the report.json it wrote into ``out``: (CompletedProcess, report)."""
    import json  # noqa: PLC0415

    p = run_batch(args, timeout)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return p, json.loads((Path(out) / "report.json").read_text())


def make_blends(folder: Path, script: str) -> Path:
    """Run the bpy ``script`` (which saves its .blend files into ``sys.argv[1]``) for ``folder`` in
    a child Python; the script itself is not left there. Returns ``folder``."""
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    path = folder / "make.py"
    path.write_text(script)
    p = subprocess.run([sys.executable, str(path), str(folder)], capture_output=True, text=True, timeout=300)
    path.unlink()
    assert p.returncode == 0, p.stderr[-2000:]
    return folder
