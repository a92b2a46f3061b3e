"""The Phong node setup that follows the materials' Phong properties while the user edits them.

The original material's ``phong`` properties are the one place to edit: Build makes a live
setup (``build``: ``nodes.build_phong_nodes(..., live=True)``), and every material property has
an update callback (properties.py) that calls ``material_changed``, which writes the
material's new Phong values into the nodes built from it:

- per pixel: the inputs Ka, Kd, Ks, Ke, n of the Phong group node in each generated copy
  '<name> [Phong]' (``nodes_shader.write_material_values``);
- Gouraud / flat: the named Index Switch nodes of each object's geometry group, at the slots
  that hold the material (``nodes_geometry.write_slot_values``).

The values are what the extraction would give: the properties when ``use_phong`` is ticked,
else the default mapping of the material's own shader (extract.py), so ticking or unticking
the box switches between the two at once. A live setup is built with every term of every light
(``NodePlan.for_editing``), so no edit can need a node that is not there: an edit never
rebuilds. The write happens inside the update callback, so it belongs to the edit's undo
step (Ctrl+Z takes back both). Nothing runs on a timer or handler.

Not followed live (they apply on the next Build or Compare): the lights' and the scene's Phong
settings, and edits of the original's Principled BSDF while its Phong box is unticked.
"""

from __future__ import annotations

import bpy

from . import nodes, nodes_geometry, nodes_shader


def build(bl_scene, core_scene=None, mode=None):
    """The live Phong node setup of ``bl_scene`` (a BuildReport)."""
    return nodes.build_phong_nodes(bl_scene, core_scene, mode=mode, live=True)


def original(material):
    """The user's material behind a generated copy (the material itself otherwise)."""
    if material is not None and material.get(nodes.TAG):
        return material.get(nodes.ORIGINAL)
    return material


def copies(material) -> list:
    """The generated materials built from ``material``."""
    return [m for m in bpy.data.materials if m.get(nodes.TAG) and m.get(nodes.ORIGINAL) == material]


def material_values(material, specular_model: str = "phong"):
    """The core Material the extraction makes of ``material`` (its Phong properties, or the
    default mapping when ``use_phong`` is off)."""
    from . import extract  # noqa: PLC0415

    return extract._material(material, specular_model.lower())[0]


def _specular_model(context) -> str:
    scene = getattr(context, "scene", None) or bpy.context.scene
    return scene.phong.shading.specular.lower() if scene is not None else "phong"


def material_changed(material, context=None) -> int:
    """Write ``material``'s current Phong values into every node setup built from it; returns
    how many nodes or slots were written (0: no setup uses it, or ``material`` is a copy)."""
    if material is None or material.get(nodes.TAG):
        return 0  # a generated copy's own values are never read
    targets = copies(material)
    groups = [g for g in bpy.data.node_groups if g.get(nodes.TAG) and nodes_geometry.SLOTS in g]
    if not targets and not groups:
        return 0
    values = material_values(material, _specular_model(context))
    written = sum(nodes_shader.write_material_values(m, values) for m in targets)
    key = material.name_full
    written += sum(nodes_geometry.write_slot_values(g, key, values) for g in groups)
    return written


COEFFICIENTS = ("ambient", "diffuse", "specular", "emission", "shininess")


def use_phong_changed(material, context=None) -> bool:
    """The material's Phong box was ticked or unticked. Ticked on a material whose coefficients
    were never set: they start at the mapped values the panel showed a moment before (not the
    course's defaults), so ticking alone changes nothing that renders. Returns whether they were
    filled in. Then the node setups follow, as for any edit."""
    from . import extract, schema  # noqa: PLC0415

    filled = False
    if material is not None and not material.get(nodes.TAG) and material.phong.use_phong:
        group = schema.stored(material)
        if group is None or not any(name in group for name in COEFFICIENTS):
            # the extraction's own entry for the mapping (not its helper, whose arguments differ
            # from version to version): the record the panel showed while the box was unticked
            mapped, _notes = extract._material(material, _specular_model(context), mapping_only=True)
            for name in COEFFICIENTS:
                setattr(material.phong, name, getattr(mapped, name))
            filled = True
    material_changed(material, context)
    return filled


def is_live(bl_scene) -> bool:
    """Whether the scene's slots hold a live setup (built by Build, not by a script)."""
    return any(slot.material is not None and slot.material.get(nodes.LIVE)
               for ob in bl_scene.objects for slot in ob.material_slots)
