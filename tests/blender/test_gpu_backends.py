"""EEVEE on both of Blender 5.x's GPU backends here (Vulkan on lavapipe, OpenGL on llvmpipe).

The suite runs Blender on OpenGL (tests/support/gpu_backend.py: bpy 5.3's Vulkan shader compiler
crashes now and then); this test renders EEVEE's parity cases for a point and a spot light in a
child process on each backend and checks that each passes the parity thresholds of
tests/blender/test_blender_parity.py, that each is within one half-float ulp of the explained core
(Blender's rounding reproduced), and that the two backends' images agree to one half-float ulp,
so what the suite proves on OpenGL holds on the backend Blender 5.x users get by default. A
Vulkan child that dies of a signal is run once more, with a warning (the crash is Blender's).
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from tests.support.gpu_backend import env_for
from tests.blender.test_blender_parity import EEVEE_AS_IS, _check, _half_ulp, beyond_half_ulp

pytestmark = pytest.mark.blender
CHILD = Path(__file__).resolve().parents[1] / "support" / "blender_child.py"


def _run(backend: str, out: Path) -> dict:
    out.mkdir()
    for attempt in (1, 2):
        r = subprocess.run([sys.executable, str(CHILD), "--", "eevee", str(out)], capture_output=True, text=True,
                           timeout=600, env=env_for(backend), cwd=out)
        if r.returncode >= 0 or attempt == 2:
            break
        warnings.warn(f"Blender on {backend} died of signal {-r.returncode} (run again): {r.stderr[-500:]}")
    assert r.returncode == 0, f"{backend}: exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
    return json.loads(line[len("RESULT "):])


@pytest.mark.slow
def test_eevee_agrees_on_vulkan_and_opengl(tmp_path):
    import bpy

    if bpy.app.version < (4, 2, 0):
        pytest.fail("this test is for Blender 4.2 and later (EEVEE Next)")
    got = {b: _run(b, tmp_path / b.lower()) for b in ("VULKAN", "OPENGL")}
    for backend, r in got.items():
        assert r["backend"] == backend, f"asked for {backend}, Blender ran on {r['backend']} ({r['renderer']})"
        for kind, case in r["cases"].items():
            assert case["raw"]["pixels"] > 2000
            assert not _check(case, "raw", EEVEE_AS_IS), (backend, _check(case, "raw", EEVEE_AS_IS))
            over, diff, both = beyond_half_ulp(*(np.load(tmp_path / backend.lower() / f"{kind}_{n}.npy")
                                                 for n in ("explained", "blender")), slack=1.01e-12)
            assert both > 2000
            assert not over.any(), f"{backend} {kind}: {int(over.sum())} px beyond one half-float ulp of the " \
                                   f"explained core (worst {float(diff[over].max()):.3g})"
    for kind in ("point", "spot"):
        vk = np.load(tmp_path / "vulkan" / f"{kind}_blender.npy")
        gl = np.load(tmp_path / "opengl" / f"{kind}_blender.npy")
        assert vk.shape == gl.shape
        diff = np.abs(vk - gl)
        assert (diff <= 1.01 * _half_ulp(np.maximum(np.abs(vk), np.abs(gl))) + 1e-7).all(), \
            f"{kind}: backends differ by up to {diff.max():.3g} at {int((diff > 0).sum())} values"
