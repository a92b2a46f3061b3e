"""Toon shading against Blender: the bands of the core and of the Phong node setup (Math nodes:
comparisons and sums) fall on the same pixels, in Cycles and EEVEE, in every shading mode.

phong_tools.oracles.toon_parity renders its toon scene (three materials with K = 2, 3, 4 and uneven
edges; red = Kd q(N.L), green = Ks q(spec)) with the core and with Blender and reads back the
band index of each term per pixel. Measured (bpy 5.3, 128 x 96, 8740 px compared per case):
Cycles as is p99 ΔE2000 0 (Phong, flat) to 0.013 (Gouraud: quantized corners interpolated),
0 to 2 pixels in another band (values on an edge to within Cycles' rounding); with Blender's
rounding reproduced (precision.emulate) 0 pixels. EEVEE: p99 0.012 to 0.014 (its half-float
target), at most 5 band pixels as is, 1 reproduced (a flat edge pixel showing the neighbour face).
Debian's Blender 3.4 (Cycles, per-pixel: 3.4 builds no geometry nodes setup) renders the same
scene in a child process and agrees exactly: ΔE2000 0, no pixel in another band.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from phong_core import load_scene
from phong_core.imageio import read_image
from phong_tools.oracles.blender_scenes import HOW_TO_GET_BLENDER, blender_executable
from phong_tools.oracles.toon_parity import compare_case, run_case
from tests.support.addon_support import foreign_blender_env
from tests.support.helpers import save_failure

pytestmark = pytest.mark.blender

LIGHTS = ("point", "directional", "spot")
MODES = ("phong", "gouraud", "flat")
# per engine: ΔE2000 p99 as is, band pixels as is, band pixels with Blender's rounding reproduced
LIMITS = {"CYCLES": (0.02, 4, 0), "EEVEE": (0.1, 10, 1)}


def _problems(case, engine):
    p99, as_is, explained = LIMITS[engine]
    raw, exp = case["raw"], case["explained"]
    out = []
    if raw["de_p99"] > p99:
        out.append(f"p99 ΔE2000 {raw['de_p99']:.3g} > {p99}")
    for term in ("diffuse", "specular"):
        if raw[f"{term}_band_mismatch"] > as_is:
            out.append(f"{raw[f'{term}_band_mismatch']} px in another {term} band > {as_is}")
        if exp[f"{term}_band_mismatch"] > explained:
            out.append(f"{exp[f'{term}_band_mismatch']} px in another {term} band with Blender's rounding > {explained}")
    if raw["coverage_mismatch"] > 3:
        out.append(f"coverage mismatch {raw['coverage_mismatch']} px")
    return out


def _check(case, engine):
    assert case["pixels"] > 5000
    assert case["diffuse_bands_seen"] == [0, 1, 2, 3]  # the K = 4 sphere shows all of its bands
    assert len(case["specular_bands_seen"]) >= 3
    problems = _problems(case, engine)
    if problems:
        im = case["images"]
        both = (im["core"][..., 3] > 0.999) & (im["blender"][..., 3] > 0.999)
        d = save_failure(f"toon_{engine.lower()}_{case['mode']}_{case['light']}", im["core"], im["blender"], both)
        return f"{case['mode']} {case['light']}: {'; '.join(problems)} (images in {d})"
    return None


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("light", LIGHTS)
def test_cycles_toon_bands(light, mode, tmp_path):
    problem = _check(run_case(light, mode, "CYCLES", tmp_path), "CYCLES")
    assert problem is None, problem


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES)
def test_eevee_toon_bands(mode, tmp_path):
    """Every light of one mode in one test: EEVEE's shader compilation is paid once."""
    problems = [p for light in LIGHTS if (p := _check(run_case(light, mode, "EEVEE", tmp_path), "EEVEE"))]
    assert not problems, "\n".join(problems)


def test_blender_34_cycles_toon_bands(tmp_path):
    """Debian's Blender 3.4 renders the toon scene (its Python has no colour-science: the
    comparison runs here, with 3.4's rounding for the reproduced variant)."""
    exe = blender_executable()
    if exe is None:
        pytest.skip(f"no Blender executable on PATH or in $BLENDER: {HOW_TO_GET_BLENDER}")
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([exe, "-b", "--factory-startup", "--python-exit-code", "1", "-P",
                           str(root / "scripts" / "toon_parity.py"), "--", "--engines", "cycles", "--modes", "phong",
                           "--save-only", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600,
                          env=foreign_blender_env())
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    version = next(line.split()[1] for line in proc.stdout.splitlines() if line.startswith("Blender "))
    problems = []
    for light in LIGHTS:
        stem = tmp_path / f"toon_cycles_phong_{light}"
        case = compare_case(load_scene(stem.with_suffix(".json")), read_image(stem.with_suffix(".exr")), "CYCLES",
                            "phong", version=version)
        case["light"] = light
        problems.append(_check(case, "CYCLES"))
    assert problems == [None] * len(LIGHTS), "\n".join(p for p in problems if p)
