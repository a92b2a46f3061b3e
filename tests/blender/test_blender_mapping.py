"""The default mapping (mapping.py, docs/blender-mapping.md) against Cycles' own shading.

A sphere with a real Diffuse BSDF (or Principled BSDF without specular) is rendered by Cycles
with Blender's point, sun and spot lights and with a uniform world, direct lighting only
(max_bounces 0); the core renders the extraction of the same scene, whose Phong parameters come
from the mapping alone (no ``phong`` properties). Agreement is stated in docs/blender-mapping.md;
the terminator band (N.L < 0.1) is reported apart (it agrees as well). Closed-form checks of the mapping functions come first.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pathlib import Path

from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

bpy = bs.bpy
ROOT = Path(__file__).resolve().parents[2]
extract, nodes, render_setup, precision = bs.pipeline()
from phong_compare import mapping  # noqa: E402

pytestmark = pytest.mark.blender


# ----------------------------------------------------------------------------- closed forms
def test_light_factors_are_the_radiometric_ones():
    # point: I = P / (4 pi) W/sr; Lambert radiance rho I cos / (pi d^2) = Id Kd cos / d^2 with Kd = rho
    assert mapping.point_intensity(100.0, (1.0, 0.5, 0.0)) == pytest.approx((100 / (4 * math.pi ** 2), 50 / (4 * math.pi ** 2), 0.0))
    # sun: irradiance E; Lambert radiance rho E cos / pi
    assert mapping.sun_intensity(2.0, (1.0, 1.0, 1.0)) == pytest.approx((2 / math.pi,) * 3)
    assert mapping.spot_cutoff(math.radians(60.0)) == pytest.approx(30.0)
    assert mapping.spot_cutoff(math.radians(180.0)) == pytest.approx(90.0)


@pytest.mark.parametrize("size_deg,blend", [(60.0, 0.2), (90.0, 0.5), (30.0, 1.0)])
def test_spot_blend_exponent_halves_where_the_smoothstep_does(size_deg, blend):
    size = math.radians(size_deg)
    e = mapping.spot_exponent_from_blend(size, blend)
    cos_half = math.cos(size / 2)
    c = cos_half + 0.5 * blend * (1 - cos_half)  # smoothstep(0, 1, 1/2) = 1/2 there
    assert c ** e == pytest.approx(0.5)
    assert mapping.spot_exponent_from_blend(size, 0.0) == 0.0


def test_principled_mapping_closed_forms():
    m = mapping.principled_to_phong((0.5, 0.4, 0.3), metallic=0.0, specular_level=0.5, roughness=0.5, ior=1.5)
    assert m["diffuse"] == pytest.approx((0.5, 0.4, 0.3)) and m["ambient"] == m["diffuse"]
    n_blinn = 2 / 0.25 ** 2 - 2  # Walter et al. 2007: alpha = roughness^2 = 0.25
    assert m["shininess"] == pytest.approx(n_blinn / 4)  # R.V lobe
    f0 = ((1.5 - 1) / (1.5 + 1)) ** 2  # 0.04
    assert m["specular"] == pytest.approx((f0 * (n_blinn + 2) / 8,) * 3)
    legacy = mapping.principled_to_phong((0.5, 0.4, 0.3), specular_level=0.5, roughness=0.5, legacy=True)
    assert legacy["specular"] == pytest.approx(m["specular"])  # 3.x: 0.08 x 0.5 = 0.04 as well
    metal = mapping.principled_to_phong((0.9, 0.6, 0.2), metallic=1.0, roughness=0.5)
    assert metal["diffuse"] == (0.0, 0.0, 0.0)
    assert metal["specular"] == pytest.approx(tuple(c * (n_blinn + 2) / 8 for c in (0.9, 0.6, 0.2)))
    assert mapping.shininess_from_roughness(0.0) == mapping.SHININESS_MAX


# ----------------------------------------------------------------------------- against Cycles
W, H = 96, 72


def _diffuse_material(colour, principled=False):
    mat = bs.material("Lambert")
    tree = mat.node_tree
    if principled:
        bsdf = tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = tuple(colour) + (1.0,)
        level = bsdf.inputs.get("Specular IOR Level") or bsdf.inputs["Specular"]
        level.default_value = 0.0
        bsdf.inputs["Roughness"].default_value = 1.0
        return mat
    tree.nodes.clear()
    d = tree.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = tuple(colour) + (1.0,)
    d.inputs["Roughness"].default_value = 0.0  # Lambert (Oren-Nayar off)
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(d.outputs[0], out.inputs["Surface"])
    return mat


def _scene(kind, principled=False):
    scene = bs.reset()
    scene.render.resolution_x, scene.render.resolution_y = W, H
    bs.camera(scene, location=(0.0, -6.0, 1.0), target=(0.0, 0.0, 0.0))
    bs.uv_sphere("Sphere", 96, 48, mat=_diffuse_material((0.8, 0.5, 0.2), principled))
    if kind == "point":
        bs.light(scene, "point", location=(3.0, -3.0, 3.0), energy=900.0, color=(1.0, 0.9, 0.8), shadow_soft_size=0.0)
    elif kind == "sun":
        bs.light(scene, "directional", location=(2.0, -3.0, 4.0), energy=2.5, color=(0.9, 0.95, 1.0), angle=0.0)
    elif kind == "spot":
        bs.light(scene, "spot", location=(0.5, -4.0, 1.5), target=(0.3, 0.0, 0.4), energy=1500.0,
                 spot_size=math.radians(22.0), spot_blend=0.0, shadow_soft_size=0.0)
    else:  # a uniform world, sampled only through the BSDF (exact for a Lambert surface)
        world = bpy.data.worlds.new("World")
        scene.world = world
        if world.node_tree is None:
            world.use_nodes = True
        world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.3, 0.4, 0.5, 1.0)
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 1.0
        world.cycles.sampling_method = "NONE"
    return scene


def _cycles_direct_light(scene, name, samples):
    """Cycles' own shading, deterministic except for the light: max_bounces 0 (direct only)."""
    with render_setup.deterministic_settings(scene, "CYCLES"):
        scene.cycles.samples = samples
        return render_setup.render_blender(scene, "CYCLES", ROOT / "out" / "test-blender" / f"mapping_{name}.exr")[0]


# Limits from the measurements in docs/blender-mapping.md (about 3x above them). 'as is': the
# core at pixel centres; 'explained': the core with Cycles' 2^-11 px sample offset and packed
# normals reproduced (precision.emulate), which leaves float32 rounding only. excess = the
# largest |core - Cycles| beyond rel x value (linear).
AS_IS = {"rel": 1e-3, "excess": 5e-3, "de_max": 0.4, "de_p99": 0.05, "de_mean": 0.005}
EXPLAINED = {"rel": 2e-5, "excess": 3e-5, "de_max": 0.005, "de_p99": 1e-3, "de_mean": 1e-4}
CASES = {  # light, Principled (specular level 0) instead of Diffuse BSDF, Cycles samples
    "point": ("point", False, 1),
    "sun": ("sun", False, 1),
    "spot": ("spot", False, 1),
    "world": ("world", False, 1),
    "principled_point": ("point", True, 1),
}


@pytest.mark.parametrize("name", list(CASES))
def test_lambert_scene_matches_cycles_diffuse_bsdf(name):
    kind, principled, samples = CASES[name]
    import phong_core
    from phong_core.compare import delta_e2000

    scene = _scene(kind, principled)
    core_scene, skipped = extract.extract_scene(scene)
    assert core_scene.materials[0].specular == (0.0, 0.0, 0.0)
    core = phong_core.render(core_scene).rgba
    # the same with Cycles' sample position and packed normals reproduced (precision.py)
    explained = phong_core.render(precision.emulate(core_scene, "CYCLES", "phong")).rgba
    cyc = _cycles_direct_light(scene, name, samples)
    covered = (core[..., 3] > 0.999) & (cyc[..., 3] > 0.999) & (explained[..., 3] > 0.999)
    assert covered.sum() > 1000
    band = covered & (_ndotl(core_scene, kind) < 0.1) if kind != "world" else np.zeros_like(covered)
    lines, failures = [], []
    for label, img, limits in (("as is", core, AS_IS), ("explained", explained, EXPLAINED)):
        diff = np.abs(img[..., :3] - cyc[..., :3])
        excess = (diff - limits["rel"] * cyc[..., :3]).max(-1)  # beyond the relative allowance
        de = delta_e2000(img[..., :3][covered], cyc[..., :3][covered])
        got = {"excess": float(excess[covered].max()), "de_max": float(de.max()),
               "de_p99": float(np.percentile(de, 99)), "de_mean": float(de.mean())}
        lines.append(f"{name} {label}: {int(covered.sum())} px, max |diff| {float(diff[covered].max()):.2g}, "
                     f"max |diff| - {limits['rel']:g} x value {got['excess']:.2g}, ΔE max {got['de_max']:.3g} "
                     f"p99 {got['de_p99']:.2g} mean {got['de_mean']:.2g}; terminator band (N.L < 0.1) "
                     f"{int(band.sum())} px, max |diff| there {float(diff[band].max()) if band.any() else 0.0:.2g}")
        over = [k for k in ("excess", "de_max", "de_p99", "de_mean") if got[k] > limits[k]]
        if over:
            d = save_failure(f"mapping_{name}_{label.replace(' ', '_')}", img, cyc, covered)
            failures.append(f"{lines[-1]}: over the limits {', '.join(f'{k} {limits[k]}' for k in over)}; images {d}")
    print("\n".join(lines))
    assert not failures, "\n".join(failures)


def _ndotl(core_scene, kind):
    """N.L per pixel from the sphere's analytic normal (independent of both renderers)."""
    import phong_core
    from phong_core.camera import CameraModel

    cam = CameraModel.from_scene(core_scene.camera, core_scene.render)
    py, px = np.mgrid[0:H, 0:W] + 0.5
    o_rel, d_rel = cam.rays_from_raster(px.ravel(), py.ravel(), np.float64)
    d = d_rel.T / np.linalg.norm(d_rel, axis=0)[:, None]  # (N, 3) unit directions
    o = np.broadcast_to(cam.eye, d.shape) if o_rel is None else o_rel.T + cam.eye  # (N, 3) world
    # ray / unit sphere at the origin
    b = np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - 1.0
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    P = o + t[:, None] * d
    N = P / np.linalg.norm(P, axis=1, keepdims=True)
    if not core_scene.lights:
        return np.ones((H, W))
    lt = core_scene.lights[0]
    L = -np.asarray(lt.direction)[None, :] if lt.type == "directional" else np.asarray(lt.position) - P
    L = L / np.linalg.norm(L, axis=-1, keepdims=True)
    out = np.einsum("ij,ij->i", N, np.broadcast_to(L, N.shape))
    out[disc < 0] = -1.0
    return out.reshape(H, W)


@pytest.mark.parametrize("roughness", (0.3, 0.5))
def test_principled_specular_mapping_is_an_approximation_within_stated_bounds(roughness):
    """Principled with its default specular (level 0.5): Ks, n from the normalized Blinn-Phong
    equivalence. Not exact (Fresnel, GGX shape, the diffuse under the coat): docs/blender-mapping.md
    states how far; this holds the highlight peak within 10% and the mean ΔE2000 under 2."""
    import phong_core
    from phong_core.compare import compare

    scene = _scene("point", principled=True)
    bsdf = bpy.data.materials["Lambert"].node_tree.nodes["Principled BSDF"]
    (bsdf.inputs.get("Specular IOR Level") or bsdf.inputs["Specular"]).default_value = 0.5
    bsdf.inputs["Roughness"].default_value = roughness
    core_scene, _ = extract.extract_scene(scene)
    assert core_scene.materials[0].specular[0] > 0
    core = phong_core.render(precision.emulate(core_scene, "CYCLES", "phong")).rgba
    cyc = _cycles_direct_light(scene, f"principled_{roughness}", 1)
    both = (core[..., 3] > 0.999) & (cyc[..., 3] > 0.999)
    c = compare(core, cyc)
    peak = core[..., :3][both].max() / cyc[..., :3][both].max()
    print(f"roughness {roughness}: Ks {core_scene.materials[0].specular[0]:.3f}, n {core_scene.materials[0].shininess:.3g}: "
          f"peak ratio {peak:.3f}, ΔE2000 mean {c.delta_e2000['mean']:.2f} p95 {c.delta_e2000['p95']:.2f} "
          f"max {c.delta_e2000['max']:.2f}")
    assert 0.9 < peak < 1.1
    assert c.delta_e2000["mean"] < 2.0
