"""Core against Blender through the Phong node setup: every shading mode x light type x fog on/off,
Cycles and EEVEE (docs/blender-parity.md has the measured numbers and how to rerun them).

Each case renders tests/blender_scenes.parity_scene with the core and with Blender and compares
with phong_core.compare (CIEDE2000 over pixels covered in both; coverage mismatches counted
apart) twice:
- as is: the core's own render, against the thresholds below (set ~2-3x above the measured
  worst case);
- explained: the core scene with the rounding Blender applies reproduced (precision.emulate:
  this Blender version's sample offset and normal packing for Cycles, EEVEE's 10-bit normals and
  half-float render target: precision.conventions). Cycles then agrees to float32 rounding, EEVEE
  to one half-float ulp, which shows that nothing else differs. The same thresholds hold on every
  Blender of the matrix (`make test`: bpy 5.3, 4.5 LTS, 4.2 LTS; 3.4.1 in test_blender_cli.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_tools.oracles.parity import run_case
from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

pytestmark = pytest.mark.blender

MODES = ("phong", "gouraud", "flat")
CASES = [(k, f) for k in bs.LIGHT_TYPES for f in (False, True)]

# Thresholds (linear max |diff|, CIEDE2000 max and 99th percentile, coverage mismatch pixels)
CYCLES_AS_IS = {"max_abs": 1e-3, "de_max": 0.15, "de_p99": 0.02, "coverage_mismatch": 3}
CYCLES_EXPLAINED = {"max_abs": 6e-5, "de_max": 0.005, "de_p99": 0.001, "coverage_mismatch": 0}
# |diff| / value beyond Cycles' float32 hit point (precision.hit_point_bound, per-pixel Phong): the
# specular exponent amplifies float32 rounding, and grazing incidence the hit point's (Blender
# 4.2.23: 4.6e-4 at one pixel of the point-light scene without the bound, 5.7e-6 beyond it)
CYCLES_EXPLAINED_REL = 2.5e-4
EEVEE_AS_IS = {"max_abs": 6e-3, "de_max": 0.3, "de_p99": 0.1, "coverage_mismatch": 3}


def _check(case: dict, key: str, limits: dict) -> list[str]:
    got = case[key]
    return [f"{case['engine']} {case['mode']} {case['light']} fog={case['fog']} {key}: {k} {got[k]:.3g} > {v}"
            for k, v in limits.items() if got[k] > v]


def _save(case, problems):
    im = case["images"]
    name = f"parity_{case['engine']}_{case['mode']}_{case['light']}_{'fog' if case['fog'] else 'nofog'}"
    both = (im["core"][..., 3] > 0.999) & (im["blender"][..., 3] > 0.999)
    d = save_failure(name, im["core"], im["blender"], both)
    save_failure(name + "_explained", im["explained"], im["blender"], both)
    return f"{'; '.join(problems)} (images in {d})"


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("light,fog", CASES)
def test_cycles_parity(mode, light, fog, tmp_path):
    case = run_case(light, fog, mode, "CYCLES", tmp_path)
    problems = _check(case, "raw", CYCLES_AS_IS) + _check(case, "explained", CYCLES_EXPLAINED)
    if case["explained_max_rel"] > CYCLES_EXPLAINED_REL:
        problems.append(f"explained relative difference {case['explained_max_rel']:.3g} > {CYCLES_EXPLAINED_REL}")
    assert case["raw"]["pixels"] > 2000
    assert not problems, _save(case, problems)


def _half_ulp(x):
    """Spacing of float16 at |x| (the EEVEE render target's resolution)."""
    return np.spacing(np.abs(x).astype(np.float16)).astype(np.float32)


def beyond_half_ulp(explained, blender, slack=1e-7):
    """Pixels covered in both where EEVEE's colour differs from the explained core's by more
    than one half-float ulp (plus ``slack``): (mask, |difference|, pixels covered in both)."""
    both = (explained[..., 3] > 0.999) & (blender[..., 3] > 0.999)
    e, b = explained[..., :3], blender[..., :3]
    diff = np.abs(e - b)
    return (diff > 1.01 * _half_ulp(e) + slack).any(-1) & both, diff, int(both.sum())


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES)
def test_eevee_parity(mode, tmp_path):
    """All six light x fog cases of one mode in one test: EEVEE's start-up (shader compilation,
    ~15-30 s on llvmpipe) is then paid once per worker and mode."""
    problems = []
    for light, fog in CASES:
        case = run_case(light, fog, mode, "EEVEE", tmp_path)
        p = _check(case, "raw", EEVEE_AS_IS)
        im = case["images"]
        if case["explained"]["coverage_mismatch"]:
            p.append(f"explained coverage mismatch {case['explained']['coverage_mismatch']} px")
        over, diff, _ = beyond_half_ulp(im["explained"], im["blender"])
        if over.any():
            p.append(f"{int(over.sum())} px differ from the explained core by more than one half-float ulp "
                     f"(worst {float(diff[over].max()):.3g})")
        assert case["raw"]["pixels"] > 2000
        if p:
            problems.append(_save(case, [f"{light} fog={fog}: " + x for x in p]))
    assert not problems, "\n".join(problems)
