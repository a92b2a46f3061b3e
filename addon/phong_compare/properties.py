"""PropertyGroups of the add-on, generated from schema.py (the core records' fields) and stats.py.

``Material.phong``, ``Light.phong`` and ``Scene.phong`` (with its nested ``shading`` and ``fog``)
are PointerProperties to groups whose fields are exactly ``schema.fields(kind)`` (the core's
names, defaults, ranges and documentation; enum items in the core's order, so the ID properties
Blender stores are what ``schema.read(id.get("phong"), kind)`` expects when the add-on is not
loaded). Beyond the schema, only fields nobody extracts:

- ``Light.phong.spot_cutoff``: read-only, derived (GL_SPOT_CUTOFF = spot_size / 2; 180 degrees
  for point lights), never stored;
- ``Scene.phong.engine``: which engine 'Render Blender Image' and 'Compare' use;
- ``Scene.phong.result``: the last comparison's statistics (stats.RESULT_FIELDS);
- ``Scene.phong.notes``: how Build / Compare rendered each object (notes.py), for the list.

Every material field has an update callback (``live.material_changed``): an edit is written
into the Phong node setup built from that material at once, so the viewport follows.
"""

from __future__ import annotations

import math

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty, StringProperty)

from . import notes, schema, stats
from .core import module

_fields = module("fields")

ENGINES = (("CYCLES", "Cycles", "Cycles CPU, 1 sample through each pixel centre"),
           ("EEVEE", "EEVEE", "EEVEE, 1 TAA sample, filter size 0 (half-float attributes)"))
BACKENDS = (("AUTO", "Auto", "The compiled loops (numba) where numba loads in this Blender, else numpy"),
            ("NUMBA", "numba", "The core's compiled loops (the same images as numpy); numpy where numba cannot load"),
            ("NUMPY", "numpy", "The core's vectorized reference"))


def _common(kind, name, fs):
    return {"name": schema.ui_label(kind, name, fs), "description": schema.ui_description(kind, name, fs)}


def _limits(fs):
    out = {}
    if fs.positive:
        out["min"] = _fields.MIN_POSITIVE
    elif fs.lo is not None:
        out["min"] = fs.lo
    if fs.hi is not None and not fs.also:
        out["max"] = fs.hi
    if fs.soft_max is not None:
        out["soft_max"] = fs.soft_max
    return out


def _bool(kind, name, fs, **kw):
    return BoolProperty(default=schema.default(fs), **_common(kind, name, fs), **kw)


def _float(kind, name, fs, **kw):
    return FloatProperty(default=schema.default(fs), **_limits(fs), **_common(kind, name, fs), **kw)


def _color(kind, name, fs, **kw):
    limits = {"min": 0.0, "soft_max": 1.0, **_limits(fs)}
    return FloatVectorProperty(default=schema.default(fs), size=3, subtype="COLOR", **limits, **_common(kind, name, fs), **kw)


def _enum(kind, name, fs, **kw):
    items = [(v.upper(), lab, "") for v, lab in zip(fs.choices, schema.enum_labels(fs))]
    return EnumProperty(items=items, default=schema.default(fs).upper(), **_common(kind, name, fs), **kw)


def _int(kind, name, fs, **kw):
    return IntProperty(default=schema.default(fs), **_limits(fs), **_common(kind, name, fs), **kw)


def _numbers(kind, name, fs, **kw):
    return FloatVectorProperty(default=schema.default(fs), size=fs.size, **_limits(fs), **_common(kind, name, fs), **kw)


MAKERS = {"bool": _bool, "number": _float, "integer": _int, "numbers": _numbers, "rgb": _color, "choice": _enum}


def schema_annotations(kind: str, **kw) -> dict:
    """The group's fields; ``kw`` (e.g. ``update=``) goes to every property."""
    return {name: MAKERS[fs.kind](kind, name, fs, **kw) for name, fs in schema.fields(kind)}


def _material_update(self, context):
    """A Phong value of a material changed: write it into its node setup (live.py)."""
    from . import live  # loaded on use: it reaches the node builders
    live.material_changed(self.id_data, context)


def _use_phong_update(self, context):
    """The Phong box of a material: ticked, it starts from the mapped values (live.py)."""
    from . import live  # noqa: PLC0415
    live.use_phong_changed(self.id_data, context)


def _material_annotations() -> dict:
    out = schema_annotations("material", update=_material_update)
    fs = dict(schema.fields("material"))["use_phong"]
    out["use_phong"] = _bool("material", "use_phong", fs, update=_use_phong_update)
    return out


RESULT_MAKERS = {
    "bool": lambda label: BoolProperty(name=label),
    "int": lambda label: IntProperty(name=label),
    "float": lambda label: FloatProperty(name=label, precision=6),
    "string": lambda label: StringProperty(name=label),
}


def _spot_cutoff(self):
    light = self.id_data
    return light.spot_size / 2.0 if light.type == "SPOT" else math.pi


PHONG_PG_result = type("PHONG_PG_result", (bpy.types.PropertyGroup,), {
    "__doc__": "Statistics of the last Phong comparison",
    "__annotations__": {name: RESULT_MAKERS[kind](label) for name, kind, label in stats.RESULT_FIELDS},
})

PHONG_PG_material = type("PHONG_PG_material", (bpy.types.PropertyGroup,), {
    "__doc__": "Phong material coefficients (the course's Ka, Kd, Ks, Ke, n)",
    "__annotations__": _material_annotations(),
})

PHONG_PG_note = type("PHONG_PG_note", (bpy.types.PropertyGroup,), {
    "__doc__": "How one object was rendered by the last Build or Compare (notes.py)",
    "__annotations__": {
        "status": EnumProperty(name="Status", items=[(s, notes.LABELS[s], "") for s in notes.STATUSES],
                               default=notes.EXACT),
        "text": StringProperty(name="How", description="How it is rendered, or why not"),
    },
})

PHONG_PG_light = type("PHONG_PG_light", (bpy.types.PropertyGroup,), {
    "__doc__": "OpenGL light parameters",
    "__annotations__": {
        **schema_annotations("light"),
        "spot_cutoff": FloatProperty(
            name="Spot Cutoff", subtype="ANGLE", get=_spot_cutoff,
            description="GL_SPOT_CUTOFF, half of Blender's Spot Size (180 degrees for a point light); "
                        "change Spot Size to change it"),
    },
})

PHONG_PG_shading = type("PHONG_PG_shading", (bpy.types.PropertyGroup,), {
    "__doc__": "How the Phong model is evaluated (the core's Shading record)",
    "__annotations__": schema_annotations("shading"),
})

PHONG_PG_fog = type("PHONG_PG_fog", (bpy.types.PropertyGroup,), {
    "__doc__": "OpenGL fog (the core's Fog record)",
    "__annotations__": schema_annotations("fog"),
})

PHONG_PG_scene = type("PHONG_PG_scene", (bpy.types.PropertyGroup,), {
    "__doc__": "Phong lighting model, fog and comparison settings of the scene",
    "__annotations__": {
        **schema_annotations("scene"),
        "shading": PointerProperty(type=PHONG_PG_shading, name="Shading"),
        "fog": PointerProperty(type=PHONG_PG_fog, name="Fog"),
        "engine": EnumProperty(name="Engine", items=ENGINES, default="CYCLES",
                               description="Engine for the Blender image of the comparison"),
        "backend": EnumProperty(name="Core Backend", items=BACKENDS, default="AUTO",
                                description="How the core renders for this engine and the comparison (the same "
                                            "images either way)"),
        "result": PointerProperty(type=PHONG_PG_result),
        "notes": CollectionProperty(type=PHONG_PG_note, name="Objects"),
        "notes_index": IntProperty(name="Active Object Note", default=0, min=0),
        "notes_source": StringProperty(name="Notes From", description="The step that made the notes"),
        "migration_note": StringProperty(
            name="Moved Settings", description="What was moved from the flat settings of add-on 0.1 when the file "
                                               "opened (migrate.py)"),
    },
})

# Registered in this order (a group before the groups that point to it).
classes = (PHONG_PG_result, PHONG_PG_material, PHONG_PG_note, PHONG_PG_light, PHONG_PG_shading, PHONG_PG_fog,
           PHONG_PG_scene)
# (ID type, property name, group)
POINTERS = ((bpy.types.Material, "phong", PHONG_PG_material),
            (bpy.types.Light, "phong", PHONG_PG_light),
            (bpy.types.Scene, "phong", PHONG_PG_scene))


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    for id_type, attr, group in POINTERS:
        setattr(id_type, attr, PointerProperty(type=group, name="Phong"))


def unregister():
    for id_type, attr, _group in reversed(POINTERS):
        delattr(id_type, attr)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
