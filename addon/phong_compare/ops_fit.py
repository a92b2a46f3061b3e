"""Fit Phong to Blender: the Phong values that best reproduce Blender's own shading of a material.

The operator probes the active material (probes.py: spheres in a temporary scene lit by four
suns, Blender's native render through the isolating configuration), fits Kd, Ks, n and Ke
(phong_core.fit) for the scene's engine and specular model, writes them into the material's
Phong properties (``use_phong`` on) and reports the probe's ΔE2000 with the default mapping
and with the fit. Undoable; the logic lives in probes.py.
"""

from __future__ import annotations

import bpy

from .ops_common import UserError, execute_safely


def fit_material(material, engine: str, specular_model: str, cache_dir=None) -> dict:
    """The fitted entry of ``material`` (probes.fit_materials) for ``engine`` and the model."""
    from . import probes  # loaded on use (bpy-side probe renders)

    model = specular_model.lower()
    try:
        return probes.fit_materials([material], engine, (model,), cache_dir=cache_dir)[material.name_full][model]
    except probes.fit.FitError as e:
        raise UserError(f"material '{material.name}' cannot be fitted: {e}") from None


def write_fit(material, entry: dict) -> None:
    """Store a fitted entry in ``material.phong`` and switch it on."""
    phong = material.phong
    for name in ("ambient", "diffuse", "specular", "emission"):
        setattr(phong, name, tuple(float(v) for v in entry[name]))
    phong.shininess = float(entry["shininess"])
    phong.use_phong = True


def describe_fit(material, entry: dict, engine: str) -> str:
    before, after = entry["error"]["default"], entry["error"]["fitted"]

    def rgb(v):
        return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"
    cached = " (cached)" if entry.get("cached") else ""
    return (f"'{material.name}' fitted to {engine.title()}{cached}: Kd {rgb(entry['diffuse'])}, Ks {rgb(entry['specular'])}, "
            f"n {entry['shininess']:.4g} ({entry['specular_model']}); probe ΔE2000 p95 {before['p95']:.3g} -> "
            f"{after['p95']:.3g}, mean {before['mean']:.3g} -> {after['mean']:.3g} (default mapping -> fit)")


class PHONG_OT_fit_material(bpy.types.Operator):
    """Fit the Phong coefficients (Kd, Ks, n, Ke) of the active material to Blender's own \
rendering of it (probe spheres under four suns, the scene's engine and specular model) and \
switch its Phong values on"""

    bl_idname = "phong.fit_material"
    bl_label = "Fit Phong to Blender"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if getattr(context, "material", None) is None:
            cls.poll_message_set("no active material")
            return False
        return context.scene is not None

    def execute(self, context):
        def run():
            material, scene = context.material, context.scene
            engine = scene.phong.engine
            entry = fit_material(material, engine, scene.phong.shading.specular)
            write_fit(material, entry)
            return describe_fit(material, entry, engine)
        return execute_safely(self, run)


classes = (PHONG_OT_fit_material,)
