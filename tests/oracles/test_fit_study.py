"""phong_tools.studies.fit_study without Blender: the n conventions against the importers' own formulas,
and the closed-form fit recovering known parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phong_tools.studies import fit_study as fs


@pytest.mark.parametrize("r", [0.0, 0.1, 0.35, 0.5, 0.9, 1.0])
def test_importer_conventions_invert_their_roughness(r):
    # OBJ/MTL importer: roughness = 1 - sqrt(Ns / 1000); FBX importer: roughness = 1 - sqrt(shininess) / 10
    assert 1.0 - math.sqrt(float(fs.obj_n(r)) / 1000.0) == pytest.approx(r)
    assert 1.0 - math.sqrt(float(fs.fbx_n(r))) / 10.0 == pytest.approx(r)


def test_walter_is_the_default_mapping():
    from phong_compare import mapping

    for r in (0.2, 0.5, 0.8):
        assert float(fs.walter_n(r, "blinn")) == pytest.approx(mapping.blinn_exponent_from_roughness(r))
        assert float(fs.walter_n(r, "phong")) == pytest.approx(mapping.shininess_from_roughness(r, "phong"))


def test_closed_form_fit_recovers_its_parameters():
    r = np.repeat(np.arange(0.2, 0.95, 0.1), 5)
    rng = np.random.default_rng(1)
    n = fs.closed_form_n(r, 1.3, 3.2) * np.exp(rng.normal(0, 0.01, r.size))
    a, b = fs.fit_closed_form(r, n)
    assert a == pytest.approx(1.3, rel=0.03) and b == pytest.approx(3.2, rel=0.01)
    assert fs.closed_form_n(1.0, a, b) == pytest.approx(0.0)


def test_grid_is_the_issues():
    specs = fs.grid_specs()
    assert len(specs) == 10 * 3 * 2 * 4
    assert {s["roughness"] for s in specs} == set(fs.ROUGHNESS) and fs.ROUGHNESS[0] == 0.1 and fs.ROUGHNESS[-1] == 1.0
    assert {s["level"] for s in specs} == {0.0, 0.5, 1.0} and {s["metallic"] for s in specs} == {0.0, 1.0}
    assert sum(s["class"] == "lambert" for s in specs) == 40
