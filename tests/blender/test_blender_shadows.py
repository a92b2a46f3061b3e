"""The core's hard shadows (``--shadows``, phong_core/shadows.py) against Cycles' own shadow rays.

The Phong node setup is one emission shader per material: Cycles casts no shadow ray for it, and
a node cannot ask for one, so the node setup cannot carry a shadow factor. The comparison is
therefore the native one where the mapping is exact (docs/blender-mapping.md): every material
made a Diffuse BSDF (roughness 0: Lambert) of its own base colour, point and spot lights of
radius 0, spot blend 0, sun angle 0, no world; Cycles renders its direct light with shadows
(renders.render_native(..., shadows=True): the isolating configuration with the shadow switches
left on and the shadow-terminator offsets at 0), the core renders the default mapping's
extraction of the same scene with ``shadows=True``. Scenes: the bundled ones whose objects cast
shadows on a ground (11, 12, 13, 16, 30) and one made for it (a square occluder over a ground,
under a point, a sun and a spot light).

A shadow's outline crosses pixels: where Cycles' sample (2^-11 px off the pixel centre) and the
core's fall on either side of it, one pixel is lit and the other not. Those pixels ("flips":
|diff| above 10% of the value and 0.01) are counted apart and must lie on the outline (within
one pixel of a pixel whose lit / shadowed state differs in the core's own image); every other
pixel is held to the limits of the default mapping's parity (tests/blender/test_blender_mapping.py),
the largest excess over the relative allowance to that test's limit or, where the same scene
rendered without shadows on both sides already exceeds it (a bundled scene's cubes and ground
at grazing angles, not the mapping test's sphere), to that scene's own: shadows add nothing.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from phong_tools.oracles import blender_scenes as bs
from tests.support.helpers import save_failure

bpy = bs.bpy
ROOT = Path(__file__).resolve().parents[2]
extract, nodes, render_setup, precision = bs.pipeline()
from phong_compare import renders  # noqa: E402

pytestmark = pytest.mark.blender

W, H = 128, 72
AS_IS = {"rel": 1e-3, "excess": 5e-3, "de_p99": 0.05, "de_mean": 0.005}  # the mapping test's, off the outline
EXPLAINED = {"rel": 2e-5, "excess": 3e-5, "de_p99": 1e-3, "de_mean": 1e-4}
FLIPS_MAX = 0.01  # at most this share of the covered pixels may flip (all of them on an outline)
BUNDLED = ("11_light_point", "12_light_directional", "13_light_spot", "16_coloured_lights", "30_plain_sun_spot")
MADE = ("occluder_point", "occluder_sun", "occluder_spot")


def _diffuse(mat):
    """Make ``mat`` a Diffuse BSDF (Lambert) of its Principled base colour (or its own colour)."""
    tree = mat.node_tree
    colour = tuple(mat.diffuse_color)[:3]
    bsdf = next((n for n in tree.nodes if n.bl_idname in ("ShaderNodeBsdfPrincipled", "ShaderNodeBsdfDiffuse")), None)
    if bsdf is not None:
        colour = tuple(bsdf.inputs[0].default_value)[:3]
    tree.nodes.clear()
    d = tree.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = colour + (1.0,)
    d.inputs["Roughness"].default_value = 0.0
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(d.outputs[0], out.inputs["Surface"])


def _exact_mapping(scene):
    """Every material a Lambert one, lights as points (radius 0, blend 0, angle 0), no world."""
    for mat in bpy.data.materials:
        if mat.node_tree is None:
            mat.use_nodes = True
        _diffuse(mat)
    for ob in scene.objects:
        if ob.type == "MESH" and not ob.material_slots:
            mat = bs.material(f"{ob.name}_Lambert")
            _diffuse(mat)
            ob.data.materials.append(mat)
        if ob.type == "LIGHT":
            ob.data.shadow_soft_size = 0.0
            if ob.data.type == "SPOT":
                ob.data.spot_blend = 0.0
            if ob.data.type == "SUN":
                ob.data.angle = 0.0
    scene.world = None
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = W, H, 100


def _made(kind):
    scene = bs.reset()
    bs.camera(scene, location=(0.8, -6.0, 5.0), target=(0.0, 0.0, 0.0), lens=35.0)
    bs.plane("Ground", size=10.0, location=(0.0, 0.0, 0.0), mat=bs.material("Ground"))
    bs.plane("Occluder", size=2.0, location=(0.0, 0.0, 1.0), mat=bs.material("Occluder", base_colour=(0.2, 0.5, 0.8)))
    if kind == "occluder_point":
        bs.light(scene, "point", location=(2.5, 1.0, 4.0), energy=1500.0)
    elif kind == "occluder_sun":
        bs.light(scene, "directional", location=(2.0, 1.0, 4.0), target=(0.0, 0.0, 0.0), energy=3.0)
    else:
        bs.light(scene, "spot", location=(1.5, 0.5, 4.0), target=(-0.2, -0.2, 0.0), energy=3000.0,
                 spot_size=math.radians(70.0))
    return scene


def _load(name):
    if name in MADE:
        scene = _made(name)
    else:
        bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_scenes" / f"{name}.blend"))
        scene = bpy.context.scene
    _exact_mapping(scene)
    return scene


def _outline(lit):
    """Pixels within one pixel of a pixel whose lit state differs."""
    pad = np.pad(lit, 1, mode="edge")
    out = np.zeros(lit.shape, dtype=bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out |= pad[dy:dy + lit.shape[0], dx:dx + lit.shape[1]] != lit
    return out


@pytest.fixture(scope="module")
def results():
    return {}


@pytest.mark.parametrize("name", MADE + BUNDLED)
def test_core_shadows_match_cycles_direct_light_with_shadows(name, results):
    from phong_core import Renderer
    from phong_core.compare import delta_e2000

    scene = _load(name)
    core_scene, _ = extract.extract_scene(scene, mapping_only=True, shading="phong")
    assert all(m.specular == (0.0, 0.0, 0.0) for m in core_scene.materials)
    # the bundled files' own global ambient (their phong properties) has no counterpart in a Cycles
    # render without a world: Ia = 0, direct light only
    core_scene = replace(core_scene, ambient=(0.0, 0.0, 0.0))
    r = Renderer(core_scene)
    core, core_off = r.render(shadows=True), r.render()
    explained_r = Renderer(precision.emulate(core_scene, "CYCLES", "phong"))
    explained, explained_off = explained_r.render(shadows=True).rgba, explained_r.render().rgba
    out = ROOT / "out" / "test-blender" / f"shadows_{name}.exr"
    out.parent.mkdir(parents=True, exist_ok=True)
    cyc, seconds, passes = renders.render_native(scene, "CYCLES", out, shadows=True)
    cyc_off, _, _ = renders.render_native(scene, "CYCLES", out.with_suffix(".off.exr"), shadows=False)
    covered = (core.rgba[..., 3] > 0.999) & (cyc[..., 3] > 0.999) & (explained[..., 3] > 0.999)
    assert covered.sum() > 2000
    # the case casts shadows, in both renderers
    shadowed = covered & (core_off.rgba[..., :3].max(-1) - core.rgba[..., :3].max(-1) > 0.02)
    cyc_shadowed = covered & (cyc_off[..., :3].max(-1) - cyc[..., :3].max(-1) > 0.02)
    assert shadowed.sum() >= 20 and cyc_shadowed.sum() >= 20, (int(shadowed.sum()), int(cyc_shadowed.sum()))
    # per light lit or not (one light at a time would be exact; the sum's state serves for the outline)
    lit_state = np.round((core.rgba[..., :3] / np.maximum(core_off.rgba[..., :3], 1e-9)).max(-1), 1)
    outline = _outline(lit_state) | _outline(covered)
    lines, failures = [], []
    for label, img, img_off, limits in (("as is", core.rgba, core_off.rgba, AS_IS),
                                        ("explained", explained, explained_off, EXPLAINED)):
        # the same scene without shadows on both sides: what the mapping leaves here (a bundled
        # scene's cube and ground, not the mapping test's sphere); shadows may add nothing to it
        diff_off = np.abs(img_off[..., :3] - cyc_off[..., :3])
        both_off = (img_off[..., 3] > 0.999) & (cyc_off[..., 3] > 0.999)
        excess_off = float((diff_off - limits["rel"] * cyc_off[..., :3]).max(-1)[both_off].max())
        allowed = max(limits["excess"], excess_off)
        diff = np.abs(img[..., :3] - cyc[..., :3])
        flip = covered & (diff > np.maximum(0.1 * np.abs(cyc[..., :3]), 0.01)).any(-1)
        rest = covered & ~flip
        excess = (diff - limits["rel"] * cyc[..., :3]).max(-1)
        de = delta_e2000(img[..., :3][rest], cyc[..., :3][rest])
        got = {"excess": float(excess[rest].max()), "de_p99": float(np.percentile(de, 99)), "de_mean": float(de.mean()),
               "flips": int(flip.sum()), "flips_off_outline": int((flip & ~outline).sum()),
               "max_diff": float(diff.max(-1)[rest].max())}
        lines.append(f"{name} {label}: {int(covered.sum())} px, {int(shadowed.sum())} in shadow, flips "
                     f"{got['flips']} ({got['flips_off_outline']} off the outline), others: max |diff| {got['max_diff']:.2g}, "
                     f"max |diff| - {limits['rel']:g} x value {got['excess']:.2g} (without shadows "
                     f"{excess_off:.2g}), ΔE p99 {got['de_p99']:.2g} mean {got['de_mean']:.2g}"
                     f"; Cycles {seconds:.2f} s, {passes} passes")
        over = [k for k in ("de_p99", "de_mean") if got[k] > limits[k]]
        if got["excess"] > allowed:
            over.append(f"excess {allowed:.2g}")
        if got["flips_off_outline"]:
            over.append("flips off the outline")
        if got["flips"] > FLIPS_MAX * covered.sum():
            over.append(f"flips > {FLIPS_MAX:g} of the pixels")
        if over:
            d = save_failure(f"shadows_{name}_{label.replace(' ', '_')}", img, cyc, covered)
            failures.append(f"{lines[-1]}: over the limits ({', '.join(over)}); images {d}")
    print("\n".join(lines))
    results[name] = lines
    assert not failures, "\n".join(failures)
