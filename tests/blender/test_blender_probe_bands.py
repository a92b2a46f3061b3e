"""Every light of a fit in one probe render (probes.ProbeScene(bands=...), light linking) against
one render per light, the way the fit probed before (bpy 5.3, Cycles and EEVEE).

Band b of the probe is lit by light b alone (its spheres are that light's receivers), so each
band must give the samples of a render lit by that light alone: the same covered pixels, the same
radiance (Cycles: to float rounding, as a delta light at one sample is exact either way; EEVEE to
its own per-position differences, which the module docstring of probes.py measures up to 0.02
at radiance ~1), and so the same fitted parameters."""

from __future__ import annotations

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs

bpy = bs.bpy
from phong_compare import probes  # noqa: E402

pytestmark = pytest.mark.blender


def _materials():
    bs.reset()
    plastic = bs.material("Plastic", base_colour=(0.7, 0.25, 0.1))
    plastic.node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.35
    gold = bs.material("Gold", base_colour=(1.0, 0.75, 0.3))
    gold.node_tree.nodes["Principled BSDF"].inputs["Metallic"].default_value = 1.0
    gold.node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.5
    return [plastic, gold, None]


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_one_linked_render_gives_each_lights_own_samples(engine):
    assert probes.linking_supported(engine)
    mats = _materials()
    lights = probes.FIT_LIGHTS
    with probes.ProbeScene(mats, radius_px=24, segments=96) as probe:
        apart = probe.probe(lights, engine)
    with probes.ProbeScene(mats, radius_px=24, segments=96, bands=len(lights)) as probe:
        assert probe.height == len(lights) * probe.cell_px * probe.rows // len(lights)
        together = probe.probe(lights, engine)
    # Cycles: a pixel or two at the rim round apart (2.3e-5); EEVEE: its per-position differences
    # (0.02 at radiance ~1, measured 0.031 at 3.7 on the gold highlight)
    atol, rtol = (1e-4, 0.0) if engine == "CYCLES" else (0.02, 0.02)
    for m, (a, b) in enumerate(zip(apart, together)):
        assert len(a.observed) == len(b.observed) > 1000, m
        assert np.array_equal(a.light, b.light)
        np.testing.assert_allclose(b.n_dot_l, a.n_dot_l, atol=1e-6)
        np.testing.assert_allclose(b.observed, a.observed, atol=atol, rtol=rtol, err_msg=f"material {m}")
        lit = a.observed.max() > 0.05
        assert lit, m  # each light lights its band (a band left dark would pass the comparison above)
        if engine == "EEVEE":
            assert abs(float(np.mean(b.observed - a.observed))) < 2e-3  # zero-mean differences


def test_fit_materials_probes_once_where_blender_links_lights(monkeypatch):
    """fit_materials makes one render for the four fit lights, and its fits are those of the
    per-light probe (the same samples within rounding)."""
    mats = _materials()[:2]
    calls = []
    real = probes.renders.render_native

    def counting(*args, **kwargs):
        calls.append(kwargs.get("separate_lights", True))
        return real(*args, **kwargs)

    monkeypatch.setattr(probes.renders, "render_native", counting)
    linked = probes.fit_materials(mats, "CYCLES", ("phong",), cache_dir=False, radius_px=24)
    assert calls == [False]
    monkeypatch.setattr(probes, "linking_supported", lambda engine: False)
    apart = probes.fit_materials(mats, "CYCLES", ("phong",), cache_dir=False, radius_px=24)
    assert len(calls) == 1 + len(probes.FIT_LIGHTS)
    for name in ("Plastic", "Gold"):
        a, b = apart[name]["phong"], linked[name]["phong"]
        for k in ("diffuse", "specular"):
            np.testing.assert_allclose(b[k], a[k], rtol=1e-3, atol=1e-4, err_msg=(name, k))
        assert b["shininess"] == pytest.approx(a["shininess"], rel=1e-3)
        assert b["error"]["fitted"]["mean"] == pytest.approx(a["error"]["fitted"]["mean"], rel=1e-3, abs=1e-4)


def test_bands_need_as_many_lights():
    mats = _materials()[:1]
    with probes.ProbeScene(mats, radius_px=8, segments=16, bands=2) as probe, \
            pytest.raises(ValueError, match="2 band\\(s\\) renders 2 lights at once, not 4"):
        probe.probe(probes.FIT_LIGHTS, "CYCLES")
    assert not any(c.name.startswith(probes.NAME) for c in bpy.data.collections)  # removed with the probe
