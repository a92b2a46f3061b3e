"""Native runs of the bundled scenes: the fitted result is never worse than the default mapping.

One batch over the bundled scenes that hold every kind of material the library has (SCENES:
a Principled sweep of Kd, the course's and OpenGL's defaults, fog, shininess from 0 to
10,000, plastic / gold / glossy / rough Principled, Diffuse, Emission and no
material), --against native, both engines, every shading, 96 x 54. (The whole library, 34 files,
took 12 minutes of the suite on the shared 2-core machine; the same batch over blend_scenes/
checks it whole: ``scripts/batch.py blend_scenes --against native --resolution 96x54``, whose
terminal summary counts the fits kept and rejected.) For each
native run the scene means are recomputed here from the per-pixel ΔE2000 maps the batch saved
(heat.npz: the default mapping's core render against Blender's; heat_fitted.npz: the fitted
one's), and the verdict must follow them: kept only where the fitted mean is below the default
mapping's, so the run's result (the fit where kept, else the default mapping) is never worse.
Every fitted value that enters a scene lies in OpenGL's ranges, no bundled material's fit is
degenerate, and each rejection is said in report.json, the HTML page and the terminal.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"

pytestmark = [pytest.mark.blender, pytest.mark.slow]


# (04_specular_n_sweep's shininess range lies within 24's extremes, 16's coloured lights change no
# material kind: left to the whole-library batch above, they took a fifth of this test's 92 s)
SCENES = ("02_diffuse_kd_sweep", "06_course_gl_example", "18_fog_linear", "24_hard_shininess_extremes",
          "29_plain_principled", "31_plain_diffuse_emission")


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    out = tmp_path_factory.mktemp("bundle") / "out"
    files = [str(ROOT / "blend_scenes" / f"{name}.blend") for name in SCENES]
    r = subprocess.run([sys.executable, str(BATCH), *files, "--out", str(out), "--engines",
                        "cycles,eevee", "--against", "native", "--resolution", "96x54", "--no-progress"],
                       capture_output=True, text=True, timeout=3600, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return out, json.loads((out / "report.json").read_text()), r.stdout


def native_runs(report):
    for s in report["scenes"]:
        for r in s["runs"]:
            if r.get("against") == "native":
                yield s, r


def test_every_native_run_is_no_worse_than_the_default_mapping(bundle):
    out, report, _ = bundle
    runs = list(native_runs(report))
    assert len(runs) == 2 * 3 * len(SCENES)
    for s, r in runs:
        where = f"{s['scene']} {r['engine']}/{r['shading']}"
        assert r["status"] == "ok", (where, r.get("error"))
        v = r["fit"]
        assert v["status"] in ("kept", "rejected"), (where, v)
        d = out / "scenes" / s["scene"] / f"{r['engine']}-native" / r["shading"]
        default = float(np.nanmean(np.load(d / "heat.npz")["delta_e2000"]))
        fitted = float(np.nanmean(np.load(d / "heat_fitted.npz")["delta_e2000"]))
        assert v["default_mean"] == pytest.approx(default, rel=1e-4, abs=1e-6), where
        assert v["fitted_mean"] == pytest.approx(fitted, rel=1e-4, abs=1e-6), where
        assert (v["status"] == "kept") == (v["fitted_mean"] < v["default_mean"]), (where, v)
        result = fitted if v["status"] == "kept" else default
        assert result <= default + 1e-6, where


def test_fits_are_in_opengls_ranges_and_not_degenerate(bundle):
    out, report, _ = bundle
    for s, r in native_runs(report):
        where = f"{s['scene']} {r['engine']}/{r['shading']}"
        for name, m in r["fitted"]["materials"].items():
            assert m["degenerate"] is None and m["ranges"] == "opengl", (where, name, m)
            colours = [x for k in ("ambient", "diffuse", "specular", "emission") for x in m[k]]
            assert 0.0 <= min(colours) and max(colours) <= 1.0, (where, name, m)
            assert 0.0 <= m["shininess"] <= 128.0, (where, name, m)
        used = {k for k, m in r["fitted"]["materials"].items() if m["used"]}
        assert used == (set(r["fit"]["materials"]) if r["fit"]["status"] == "kept" else set()), where


def test_every_verdict_is_said_in_the_report_the_page_and_the_terminal(bundle):
    out, report, stdout = bundle
    runs = list(native_runs(report))
    kept = sum(r["fit"]["status"] == "kept" for _, r in runs)
    rejected = [r for _, r in runs if r["fit"]["status"] == "rejected"]
    assert f"fitted Phong (native runs): kept in {kept} of {len(runs)}, rejected in {len(rejected)}" in stdout
    page = (out / "index.html").read_text(encoding="utf-8")
    for r in rejected:
        assert r["fit"]["note"].startswith("fit rejected: scene ΔE2000 mean ")
        assert r["fit"]["note"] in page
    assert "'Ke'" in page  # the page's table has every fitted parameter, Ke included
