"""Toon (cel) shading in the core: N.L and the specular factor quantized into each material's bands.

The expected band of a value x is computed independently of lighting.toon_levels: with the
edges sorted, the band is the number of edges strictly below x, which np.searchsorted gives
(side='left'). Render-level tests light a sphere so that the plain render is max(N.L, 0) (or the
specular factor) itself, and check that the toon render is that image quantized.
"""

from __future__ import annotations

import numpy as np
import pytest

from phong_core import render
from phong_core.builders import uv_sphere
from phong_core.lighting import MaterialArrays, illuminate, prepare_light, toon_levels
from phong_core.scene import TOON_EDGES, Light, Material, Shading
from phong_core.scenefile import SceneError, scene_from_dict, scene_to_dict, validate_scene
from phong_tools.oracles.simple_scenes import down_camera, scene


def expected_levels(x, edges):
    e = np.sort(np.asarray(edges, dtype=np.float64))
    return np.searchsorted(e, np.clip(x, 0.0, 1.0), side="left") / len(e)


@pytest.mark.parametrize("edges", [(0.5,), (1 / 3, 2 / 3), (0.1, 0.2, 0.75), (0.9, 0.2, 0.5), (0.0, 0.5, 1.0)])
def test_levels_count_the_edges_below(edges):
    x = np.linspace(-0.5, 1.5, 4001)
    x = np.concatenate([x, np.asarray(edges), np.nextafter(np.asarray(edges), 2.0)])  # on and just above each edge
    got = toon_levels(x, np.asarray(edges, dtype=np.float64)[:, None], 1.0 / len(edges))
    np.testing.assert_array_equal(got, expected_levels(x, edges))


def test_levels_per_point_with_different_band_counts():
    """Padding with +inf past a material's K - 1 gives each point its own material's bands."""
    x = np.array([0.2, 0.6, 0.9, 0.2, 0.6, 0.9])
    edges = np.array([[0.5] * 3 + [0.25] * 3, [np.inf] * 3 + [0.5] * 3, [np.inf] * 3 + [0.75] * 3])
    step = np.array([1.0] * 3 + [1 / 3] * 3)
    np.testing.assert_allclose(toon_levels(x, edges, step), [0, 1, 1, 0, 2 / 3, 1], rtol=0, atol=1e-15)


def _mat_arrays(m: Material):
    col = lambda v: np.asarray(v, dtype=np.float64).reshape(3, 1)
    edges = np.array([m.toon_edges[i] for i in range(m.toon_bands - 1)], dtype=np.float64)[:, None]
    return MaterialArrays(col(m.ambient), col(m.diffuse), col(m.specular), col(m.emission),
                          np.float64(m.shininess), edges, 1.0 / (m.toon_bands - 1))


@pytest.mark.parametrize("kind", ["directional", "point", "spot"])
def test_illuminate_quantizes_diffuse_and_specular(kind):
    """The toon equation is the plain one with max(N.L, 0) and the specular factor replaced by
    their levels; ambient, attenuation and the spot factor are not quantized."""
    rng = np.random.default_rng(3)
    n = 5000
    N = rng.normal(size=(3, n))
    N /= np.linalg.norm(N, axis=0)
    P = rng.uniform(-1, 1, size=(3, n))
    V = rng.normal(size=(3, n))
    V /= np.linalg.norm(V, axis=0)
    light = Light(type=kind, position=(0.3, 0.2, 3.0), direction=(0.0, -0.1, -1.0), spot_cutoff=60.0,
                  spot_exponent=2.0, ambient=(0.1, 0.1, 0.1), diffuse=(0.9, 0.8, 0.7), specular=(1.0, 1.0, 1.0),
                  constant_attenuation=0.5, linear_attenuation=0.1, quadratic_attenuation=0.05)
    m = Material(ambient=(0.1, 0.2, 0.3), diffuse=(0.6, 0.5, 0.4), specular=(0.5, 0.5, 0.5), shininess=8.0,
                 toon_bands=4, toon_edges=(0.2, 0.45, 0.8) + (1.0,) * 4)
    lt = prepare_light(light, np.zeros(3), np.float64)
    mat = _mat_arrays(m)
    got = illuminate(P, N, V, mat, [lt], (0.0, 0.0, 0.0), toon=True)
    # reference: the same light evaluated term by term in float64, written out here
    if kind == "directional":
        L = -np.asarray(light.direction)[:, None] / np.linalg.norm(light.direction)
        factor = 1.0
        L = np.broadcast_to(L, P.shape)
    else:
        Lv = np.asarray(light.position)[:, None] - P
        d = np.linalg.norm(Lv, axis=0)
        L = Lv / d
        factor = 1.0 / (0.5 + 0.1 * d + 0.05 * d * d)
        if kind == "spot":
            S = np.asarray(light.direction) / np.linalg.norm(light.direction)
            c = -(L * S[:, None]).sum(0)
            factor = factor * np.where(c >= np.cos(np.radians(60.0)), np.clip(c, 0, 1) ** 2.0, 0.0)
    ndl = (N * L).sum(0)
    R = 2 * ndl * N - L
    s = np.where(ndl > 0, np.clip((R * V).sum(0), 0, 1) ** 8.0, 0.0)
    edges = m.toon_edges[:3]
    expected = factor * (np.asarray(light.ambient)[:, None] * np.asarray(m.ambient)[:, None]
                         + np.outer(np.multiply(light.diffuse, m.diffuse), expected_levels(ndl, edges))
                         + np.outer(np.multiply(light.specular, m.specular), expected_levels(s, edges)))
    # values within 1e-12 of an edge may fall either side of it
    near = (np.abs(ndl[:, None] - np.asarray(edges)) < 1e-12).any(1) | (np.abs(s[:, None] - np.asarray(edges)) < 1e-12).any(1)
    np.testing.assert_allclose(got[:, ~near], expected[:, ~near], rtol=1e-12, atol=1e-14)


def _sphere_scene(mat, toon, mode="phong", size=96):
    sun = Light(type="directional", direction=(-0.4, 0.6, -0.7), diffuse=(1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0))
    return scene([uv_sphere(1.0, 48, 24)], [mat], [sun], down_camera(4.0), size, size, ambient=(0.0, 0.0, 0.0),
                 shading=Shading(mode=mode, toon=toon))


@pytest.mark.parametrize("mode", ["phong", "gouraud", "flat"])
def test_diffuse_bands_are_the_plain_render_quantized(mode):
    """Kd = 1 under a white sun, nothing else: the plain image is max(N.L, 0) wherever the
    equation is evaluated, and toon shading quantizes exactly that value (flat: per face;
    Gouraud: at the corners, then interpolated, so there the bands blend)."""
    mat = Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), toon_bands=3,
                   toon_edges=(0.3, 0.7) + (1.0,) * 5)
    plain = render(_sphere_scene(mat, False, mode), precision="float64").rgba
    toon = render(_sphere_scene(mat, True, mode), precision="float64").rgba
    covered = plain[..., 3] == 1
    assert covered.sum() > 3000
    if mode == "gouraud":  # corners quantized, then interpolated: within the levels' range
        assert toon[..., :3][covered].min() >= 0 and toon[..., :3][covered].max() <= 1
        assert not np.array_equal(toon, plain)
        return
    x = plain[..., 0][covered]
    ok = (np.abs(x[:, None] - np.array([0.3, 0.7])) > 1e-9).all(1)
    np.testing.assert_array_equal(toon[..., 0][covered][ok], expected_levels(x[ok], (0.3, 0.7)))
    assert set(np.unique(toon[..., 0][covered])) == {0.0, 0.5, 1.0}


def test_specular_bands_are_the_plain_specular_quantized():
    mat = Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(1, 1, 1), shininess=20.0, toon_bands=2,
                   toon_edges=(0.5,) + (1.0,) * 6)
    plain = render(_sphere_scene(mat, False), precision="float64").rgba
    toon = render(_sphere_scene(mat, True), precision="float64").rgba
    covered = plain[..., 3] == 1
    x = plain[..., 1][covered]
    ok = np.abs(x - 0.5) > 1e-9
    np.testing.assert_array_equal(toon[..., 1][covered][ok], expected_levels(x[ok], (0.5,)))
    assert 0 < (toon[..., 1][covered] == 1).sum() < covered.sum() / 4  # a highlight disc, not everything


def test_toon_off_ignores_the_toon_fields():
    a = Material(diffuse=(0.8, 0.3, 0.2), specular=(0.5, 0.5, 0.5), shininess=10.0)
    b = Material(diffuse=(0.8, 0.3, 0.2), specular=(0.5, 0.5, 0.5), shininess=10.0, toon_bands=5,
                 toon_edges=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7))
    np.testing.assert_array_equal(render(_sphere_scene(a, False)).rgba, render(_sphere_scene(b, False)).rgba)


def test_materials_with_different_band_counts_in_one_render():
    m2 = Material(name="two", diffuse=(1, 1, 1), specular=(0, 0, 0), toon_bands=2, toon_edges=(0.5,) + (1.0,) * 6)
    m4 = Material(name="four", diffuse=(1, 1, 1), specular=(0, 0, 0), toon_bands=4,
                  toon_edges=(0.25, 0.5, 0.75) + (1.0,) * 4)
    left, right = uv_sphere(0.9, 48, 24, (-1.0, 0.0, 0.0), material=0), uv_sphere(0.9, 48, 24, (1.0, 0.0, 0.0), material=1)
    sun = Light(type="directional", direction=(0.0, 0.0, -1.0), diffuse=(1, 1, 1), specular=(0, 0, 0))
    sc = scene([left, right], [m2, m4], [sun], down_camera(5.0), 128, 64, ambient=(0, 0, 0),
               shading=Shading(toon=True))
    img = render(sc).rgba
    half = img.shape[1] // 2
    levels = lambda part: set(np.round(np.unique(part[..., 0][part[..., 3] == 1]).astype(np.float64), 6).tolist())
    lv, rv = levels(img[:, :half]), levels(img[:, half:])
    assert lv == {0.0, 1.0} and rv <= {0.0, 0.333333, 0.666667, 1.0} and len(rv) >= 3


def test_scene_file_round_trip_and_checks():
    mat = Material(toon_bands=4, toon_edges=(0.1, 0.4, 0.8) + (1.0,) * 4)
    sc = _sphere_scene(mat, True)
    doc, arrays = scene_to_dict(sc, "x.npz")
    back = scene_from_dict(doc, arrays_override=arrays)
    assert back.materials[0].toon_edges == mat.toon_edges and back.materials[0].toon_bands == 4
    assert back.shading.toon is True
    # a file may give fewer edges than seven: the rest are the default's
    doc["materials"][0]["toon_edges"] = [0.2, 0.6]
    assert scene_from_dict(doc, arrays_override=arrays).materials[0].toon_edges == (0.2, 0.6) + TOON_EDGES[2:]
    for bad, msg in (([0.2, 1.5], "must be <= 1"), ([], "expected 1 to 7 numbers"), ([0.1] * 8, "expected 1 to 7"),
                     ("0.5", "expected a list")):
        doc["materials"][0]["toon_edges"] = bad
        with pytest.raises(SceneError, match=msg):
            scene_from_dict(doc, arrays_override=arrays)
    doc["materials"][0]["toon_edges"] = [0.5]
    doc["materials"][0]["toon_bands"] = 9
    with pytest.raises(SceneError, match="toon_bands"):
        scene_from_dict(doc, arrays_override=arrays)
    with pytest.raises(SceneError, match="toon_bands"):
        validate_scene(_sphere_scene(Material(toon_bands=1), True))
