"""Fit Phong to Blender: the Phong values that best reproduce Blender's own shading of a material.

The operator fits the material the user sees in the Phong panel: the active material, or
after Build (when the slot holds the generated copy '<name> [Phong]') the copy's original, the
material the panel edits. It probes that material (probes.py: spheres in a temporary scene lit
by four suns, Blender's native render through the isolating configuration), fits Ka, Kd, Ks, n
and Ke (phong_core.fit) for the scene's engine and specular model, within OpenGL's ranges unless
the operator's Free Fit is ticked, and writes them into the original's Phong properties
(``use_phong`` on), where the panel shows them; a built setup follows at once (live.py). The
report says what changed (each value before -> after: before is what the material rendered
with, its Phong values or the default mapping) and the probe's ΔE2000 with the default mapping
and with the fit; the same text is kept on the material (ID property ``phong_compare_fit``).
A degenerate fit (phong_core.fit.degenerate) is never written: the operator says so and the
material is left as it was. Undoable (one step: the values and the setup that follows them).
"""

from __future__ import annotations

import bpy

from .ops_common import UserError, execute_safely, running_refusal

LAST_FIT = "phong_compare_fit"  # ID property on the material: the last fit's description
FIELDS = (("ambient", "Ka"), ("diffuse", "Kd"), ("specular", "Ks"), ("shininess", "n"), ("emission", "Ke"))


def target_material(material):
    """The material a fit of ``material`` writes to: a generated copy's original (live.original),
    else the material itself. Raises UserError for the copy made for faces without a material."""
    from .live import original  # noqa: PLC0415

    if material is None:
        raise UserError("no active material to fit")
    target = original(material)
    if target is None:
        raise UserError(f"'{material.name}' stands for faces without a material: give them a material to fit")
    return target


def fit_material(material, engine: str, specular_model: str, cache_dir=None, ranges: str = "opengl") -> dict:
    """The fitted entry of ``material`` (probes.fit_materials) for ``engine`` and the model."""
    from . import probes  # loaded on use (bpy-side probe renders)

    model = specular_model.lower()
    try:
        return probes.fit_materials([material], engine, (model,), cache_dir=cache_dir,
                                    ranges=ranges)[material.name_full][model]
    except probes.fit.FitError as e:
        raise UserError(f"material '{material.name}' cannot be fitted: {e}") from None


def current_values(material, specular_model: str) -> dict:
    """What ``material`` renders with now: its Phong values when ``use_phong`` is on, else the
    default mapping (the extraction's record, live.material_values)."""
    from .live import material_values  # noqa: PLC0415

    rec = material_values(material, specular_model)
    return {k: getattr(rec, k) for k, _ in FIELDS}


def write_fit(material, entry: dict) -> None:
    """Store a fitted entry in ``material.phong`` and switch it on."""
    phong = material.phong
    for name in ("ambient", "diffuse", "specular", "emission"):
        setattr(phong, name, tuple(float(v) for v in entry[name]))
    phong.shininess = float(entry["shininess"])
    phong.use_phong = True


def _fmt(v) -> str:
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(f"{float(x):.3g}" for x in v) + ")"
    return f"{float(v):.4g}"


def changes(before: dict, entry: dict) -> str:
    """'Kd (0.8, 0.8, 0.8) -> (0.757, ...), n 7.5 -> 6.51, ...': every value the fit set, with
    what it was."""
    parts = []
    for key, label in FIELDS:
        old, new = _fmt(before[key]), _fmt(entry[key])
        parts.append(f"{label} {new}" if old == new else f"{label} {old} -> {new}")
    return ", ".join(parts)


def describe_fit(material, entry: dict, engine: str, before: dict | None = None) -> str:
    err_before, err_after = entry["error"]["default"], entry["error"]["fitted"]
    cached = " (cached)" if entry.get("cached") else ""
    values = (changes(before, entry) if before is not None
              else ", ".join(f"{label} {_fmt(entry[key])}" for key, label in FIELDS))
    return (f"'{material.name}' fitted to {engine.title()}{cached}, {entry.get('ranges', 'opengl')} ranges "
            f"({entry['specular_model']}): {values}; probe ΔE2000 p95 {err_before['p95']:.3g} -> "
            f"{err_after['p95']:.3g}, mean {err_before['mean']:.3g} -> {err_after['mean']:.3g} (default mapping -> fit)")


class PHONG_OT_fit_material(bpy.types.Operator):
    """Fit Ka, Kd, Ks, n, Ke of the material the Phong panel shows (after Build: the original \
behind its copy) to Blender's render of it (probe spheres under four suns, the scene's engine \
and specular model) and tick its Use Phong"""

    bl_idname = "phong.fit_material"
    bl_label = "Fit Phong to Blender"
    bl_options = {"REGISTER", "UNDO"}

    free_fit: bpy.props.BoolProperty(
        name="Free Fit",
        description="Fit beyond OpenGL's ranges (colours above 1, shininess above 128): closer to Blender's "
                    "highlights, not values an OpenGL program takes",
        default=False)

    @classmethod
    def poll(cls, context):
        if getattr(context, "material", None) is None:
            cls.poll_message_set("no active material")
            return False
        return context.scene is not None and running_refusal(cls)

    def execute(self, context):
        def run():
            material, scene = target_material(context.material), context.scene
            engine = scene.phong.engine
            model = scene.phong.shading.specular
            entry = fit_material(material, engine, model, ranges="free" if self.free_fit else "opengl")
            if entry.get("degenerate"):
                raise UserError(f"'{material.name}': the fit is degenerate ({entry['degenerate']}); "
                                "the material keeps its values")
            before = current_values(material, model)
            write_fit(material, entry)
            text = describe_fit(material, entry, engine, before)
            material[LAST_FIT] = text
            return text
        return execute_safely(self, run)


classes = (PHONG_OT_fit_material,)
