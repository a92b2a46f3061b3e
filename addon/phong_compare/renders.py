"""Blender's renders, below both the pipeline and the fit's probes: one deterministic render of
the scene as it is (``render``) and Blender's own rendering of the file's materials and lights
(``render_native``, isolated to the course's model or as saved).

pipeline.run_task renders through these and fits through probes.py, whose probe renders come
back here; neither of those two modules imports the other's caller.
"""

from __future__ import annotations

import os
from pathlib import Path

import bpy

from . import render_setup


def render(bl_scene, engine, out_path, *, spp: int = 1):
    """One deterministic render of the scene as it is (render_setup.py) into the EXR
    ``out_path``; the user's render settings are given back. Returns (rgba, seconds)."""
    with render_setup.deterministic_settings(bl_scene, engine, spp=spp):
        return render_setup.render_blender(bl_scene, engine, os.fspath(out_path))


def native_lights(bl_scene) -> tuple[list, bool]:
    """The light objects a render of ``bl_scene`` uses, and whether each can be rendered alone
    (False when lights come from instances, which have no switch of their own)."""
    lights = [ob for ob in bl_scene.objects if ob.type == "LIGHT" and not ob.hide_render]
    depsgraph = bpy.context.evaluated_depsgraph_get() if bpy.context.scene == bl_scene else None
    instanced = depsgraph is not None and any(inst.is_instance and inst.object.type == "LIGHT"
                                              for inst in depsgraph.object_instances)
    return lights, not instanced


def render_native(bl_scene, engine, out_path=None, *, as_is: bool = False, seed: int = 0,
                  separate_lights: bool = True, shadows: bool = False, area_samples: int = 1):
    """Blender's own rendering of the file: its materials and lights untouched, with the
    isolating configuration of render_setup.native_settings_list (direct light only, no shadows,
    radius 0, no world light) or, ``as_is``, as saved; ``shadows``: the isolating configuration
    with hard shadows kept (render_setup.native_settings_list). Returns (rgba, seconds, passes).

    Cycles samples one light per sample, so a render with several lights is noisy at one sample;
    direct light is linear in the lights, so the isolating Cycles render is one render per light
    (the others switched off) plus one with none (emission only), summed: sum(pass_k) - (K - 1)
    base. Each pass has one delta light and no world, which Cycles evaluates exactly at one
    sample. ``out_path``: the EXR folder's file name stem for the passes (kept beside it).
    ``separate_lights`` False: one render whatever the lights (each surface linked to one light
    alone, as the fit's probe bands are, is exact at one sample without the passes).
    ``area_samples``: the Cycles samples of a pass whose light is an area light (sampled over its
    area, so not exact at one sample; the ladder asks for more), and of a single render with an
    area light among its lights."""
    import numpy as np  # noqa: PLC0415

    engine_name = render_setup.engine_id(engine)
    out_path = Path(out_path) if out_path is not None else Path(bpy.app.tempdir or "/tmp") / "native.exr"
    triples = render_setup.native_settings_list(bl_scene, engine_name, as_is, seed, shadows=shadows)
    if not as_is:
        triples.append((bl_scene, "world", None))  # no world light on surfaces (background not compared)
    with render_setup.applied(bl_scene, triples):
        lights, separable = native_lights(bl_scene)

        def sampled(obs):  # more samples where an area light is on (Cycles, isolating only)
            if engine_name != "CYCLES" or as_is or int(area_samples) <= 1 or not any(
                    ob.data.type == "AREA" for ob in obs):
                return []
            return [(bl_scene.cycles, "samples", int(area_samples))]

        if engine_name != "CYCLES" or as_is or not separable or len(lights) <= 1 or not separate_lights:
            with render_setup.applied(bl_scene, sampled(lights)):
                rgba, seconds = render_setup.render_blender(bl_scene, engine_name, out_path)
            return rgba, seconds, 1
        off = [(ob, "hide_render", True) for ob in lights]
        with render_setup.applied(bl_scene, off):
            base, seconds = render_setup.render_blender(bl_scene, engine_name, out_path.with_suffix(".base.exr"))
            total = base.astype(np.float64)
            for k, ob in enumerate(lights):
                with render_setup.applied(bl_scene, [(ob, "hide_render", False), *sampled([ob])]):
                    rgba, t = render_setup.render_blender(bl_scene, engine_name,
                                                          out_path.with_suffix(f".light{k}.exr"))
                total += rgba.astype(np.float64) - base
                seconds += t
        return total.astype(np.float32), seconds, len(lights) + 1


