"""The add-on's Phong parameters: the core's own fields, read from Blender data without bpy.

The fields are the core records' (phong_core/scene.py): every field marked ``ui`` in its
``FieldSpec`` becomes a property of the same name, default, range and documentation
(properties.py builds the PropertyGroups from this module). Beyond them the add-on has a few
fields of its own (``ADDON_FIELDS``: ``use_phong``, ``use_world_ambient``). The scene group
holds the core's ``Shading`` and ``Fog`` records as nested groups, so a value has the same path
in Blender as in a scene file: ``scene.phong.fog.start`` is the file's ``fog.start``.

Blender stores the values as ID properties named ``phong`` on materials, lights and scenes
(through the PropertyGroups when the add-on is enabled). Because ID properties live in the
.blend file, extraction reads them even when the add-on is not registered (batch runs with the
bpy module): ``read_id(id, kind)`` finds the group where each Blender version keeps it
(``id.get("phong")`` up to 4.x, ``id.bl_system_properties_get()["phong"]`` from 5.0 on) and
fills the fields a file does not hold with their defaults (the course's default set). Files
saved by add-on 0.1 kept the scene's shading and fog settings flat (``fog_start``,
``shading_mode``, ...): ``LEGACY_SCENE_NAMES`` reads them.

``use_phong`` on a material or light says the stored values are authoritative; when False (or
the group is absent) the documented default mapping from Blender's own data applies
(docs/blender-mapping.md). Enum values are the core's strings, upper-cased for Blender (RNA enum
identifiers): 'PHONG' <-> 'phong'; ID properties store them as ints in item order.
"""

from __future__ import annotations

from .core import module

_scene = module("scene")
_fields = module("fields")
FieldSpec = _fields.FieldSpec

# kind -> the core record whose ``ui`` fields the group has
RECORDS = {"material": _scene.Material, "light": _scene.Light, "scene": _scene.Scene,
           "shading": _scene.Shading, "fog": _scene.Fog}
# groups nested in a group: kind -> {field name: kind of the nested group}
NESTED = {"scene": {"shading": "shading", "fog": "fog"}}

ADDON_FIELDS = {
    "material": (("use_phong", FieldSpec("bool", "Use these Phong coefficients instead of the mapping from the "
                                         "Principled BSDF", False)),),
    "light": (("use_phong", FieldSpec("bool", "Use these OpenGL light parameters instead of the mapping from "
                                      "power and colour", False)),),
    "scene": (("use_world_ambient", FieldSpec("bool", "Take the global ambient from the world colour instead",
                                              True)),),
}

# add-on 0.1 (flat scene group) -> (nested group, field)
LEGACY_SCENE_NAMES = {
    "shading_mode": ("shading", "mode"), "specular_model": ("shading", "specular"),
    "viewer": ("shading", "viewer"), "flat_convention": ("shading", "flat"), "two_sided": ("shading", "two_sided"),
    "fog_mode": ("fog", "mode"), "fog_start": ("fog", "start"), "fog_end": ("fog", "end"),
    "fog_density": ("fog", "density"), "fog_color": ("fog", "color"), "fog_distance": ("fog", "distance"),
}


# Blender keeps at most this many bytes of a description registered from Python (RNA_DYN_DESCR_MAX
# is 240 with the terminating NUL); a longer one is cut mid-word in the tooltip.
DESCRIPTION_MAX = 239

# The panels' label and tooltip of each field, where the core's short documentation is not enough
# for a student: the symbol, and its role in I = Ia Ka + sum over lights of att spot (Isa Ka +
# Isd Kd (N.L) + Iss Ks (R.V)^n) + Ke, with fog mixing the result toward the fog colour.
UI_TEXT = {
    ("material", "use_phong"): (None, "Use the Ka, Kd, Ks, Ke and n set here; unticked, Build and Compare take "
                                      "them from the material's Principled BSDF (the default mapping shown below)"),
    ("material", "ambient"): (None, "Ka: the fraction of ambient light reflected, in Ia Ka and Isa Ka of every "
                                    "light"),
    ("material", "diffuse"): (None, "Kd: the fraction of light reflected diffusely, in Isd Kd max(N.L, 0) "
                                    "(Lambert)"),
    ("material", "specular"): (None, "Ks: the colour and strength of the highlight, in Iss Ks max(R.V, 0)^n"),
    ("material", "emission"): (None, "Ke: light the surface emits itself, added to the sum unlit"),
    ("material", "shininess"): (None, "n: the exponent of the highlight in Ks (R.V)^n; larger n, smaller and "
                                      "sharper highlight (GL_SHININESS, 0 to 128 in OpenGL)"),
    ("material", "toon_bands"): (None, "K: toon shading's number of bands; N.L and the specular factor take "
                                       "the levels 0, 1/(K-1), ..., 1"),
    ("material", "toon_edges"): (None, "Toon shading: a value x in [0, 1] (N.L or the specular factor) falls "
                                       "in band b, the number of the first K - 1 edges below x, and becomes "
                                       "b / (K - 1)"),
    ("light", "use_phong"): (None, "Use the Isa, Isd, Iss and attenuation set here; unticked, they come from "
                                   "the light's Power and Color"),
    ("light", "ambient"): (None, "Isa: this light's ambient intensity, in Isa Ka (attenuated and spotlit like "
                                 "the rest; GL_AMBIENT)"),
    ("light", "diffuse"): (None, "Isd: this light's diffuse intensity, in Isd Kd max(N.L, 0) (GL_DIFFUSE)"),
    ("light", "specular"): (None, "Iss: this light's specular intensity, in Iss Ks max(R.V, 0)^n "
                                  "(GL_SPECULAR)"),
    ("light", "constant_attenuation"): (None, "kc: the constant term of att = 1 / (kc + kl d + kq d^2), d the "
                                              "distance to the light (GL_CONSTANT_ATTENUATION)"),
    ("light", "linear_attenuation"): (None, "kl: the term growing with the distance d in att = 1 / (kc + kl d + "
                                            "kq d^2) (GL_LINEAR_ATTENUATION)"),
    ("light", "quadratic_attenuation"): (None, "kq: the term growing with d^2 in att = 1 / (kc + kl d + kq d^2); "
                                               "kq alone is the physical inverse square law "
                                               "(GL_QUADRATIC_ATTENUATION)"),
    ("light", "spot_exponent"): (None, "s: a spot's falloff toward its edge, spot = max(-L.D, 0)^s inside the "
                                       "cone (GL_SPOT_EXPONENT; 0 to 128 in OpenGL, any s >= 0 here)"),
    ("scene", "use_world_ambient"): (None, "Take the global ambient Ia from the world colour; untick to set Ia "
                                           "below"),
    ("scene", "ambient"): (None, "Ia: the global ambient light, in Ia Ka, lighting every surface equally "
                                 "(GL_LIGHT_MODEL_AMBIENT)"),
    ("scene", "defaults"): (None, "Which default set fills the values a material or light leaves out: the "
                                  "course's or OpenGL's"),
    ("shading", "mode"): ("Shading", "Where the equation is evaluated: once per face (Flat), per vertex with the "
                                     "colours interpolated (Gouraud), or per pixel with the normal interpolated "
                                     "(Phong)"),
    ("shading", "specular"): (None, "The highlight's cosine: max(R.V, 0)^n with R the mirrored light (the "
                                    "course), or Blinn's max(N.H, 0)^n with H halfway between L and V "
                                    "(OpenGL)"),
    ("shading", "viewer"): (None, "V: the true direction from the surface to the eye (local viewer), or "
                                  "OpenGL's default: V = (0, 0, 1) in eye space everywhere"),
    ("shading", "flat"): (None, "Where a flat face is lit: at its centre with its face normal, or at its "
                                "provoking (last) vertex as OpenGL does"),
    ("shading", "two_sided"): (None, "Light back faces with N flipped toward the viewer "
                                     "(GL_LIGHT_MODEL_TWO_SIDE)"),
    ("shading", "toon"): (None, "Toon (cel) shading: N.L and the specular factor quantized into each "
                                "material's K bands (Toon Bands, Toon Edges)"),
    ("fog", "mode"): ("Fog", "GL_FOG_MODE: the fog factor f of C = f C + (1 - f) Cf: linear (End - z) / (End - "
                             "Start), exp e^(-density z), exp2 e^(-(density z)^2), or off"),
    ("fog", "start"): (None, "Start: the distance z where linear fog begins (f = 1 nearer) (GL_FOG_START)"),
    ("fog", "end"): (None, "End: the distance z where linear fog hides everything (f = 0 beyond) "
                           "(GL_FOG_END)"),
    ("fog", "density"): (None, "Density: how fast exp and exp2 fog thicken with the distance z "
                               "(GL_FOG_DENSITY)"),
    ("fog", "color"): (None, "Cf: the colour the fog mixes toward, C = f C + (1 - f) Cf (GL_FOG_COLOR)"),
    ("fog", "distance"): (None, "z of the fog factor: the eye-space depth |z| (OpenGL, Mesa), or the true "
                                "distance to the eye"),
}


def ui_label(kind: str, name: str, fs: FieldSpec) -> str:
    text = UI_TEXT.get((kind, name), (None, None))[0]
    return text or label(name, fs)


def ui_description(kind: str, name: str, fs: FieldSpec) -> str:
    """The tooltip: UI_TEXT's as written (a symbol keeps its case: 'n:', 'kl:'), else the core's
    documentation with a capital."""
    text = UI_TEXT.get((kind, name), (None, None))[1]
    if text:
        return text
    return fs.doc[:1].upper() + fs.doc[1:] if fs.doc else ""


def fields(kind: str) -> tuple[tuple[str, FieldSpec], ...]:
    """(name, FieldSpec) of the group ``kind``: the add-on's own fields, then the record's ``ui``
    fields, in the record's order."""
    own = ADDON_FIELDS.get(kind, ())
    core = tuple((name, fs) for name, fs in _fields.specs(RECORDS[kind]).items() if fs.ui)
    return own + core


def default(fs: FieldSpec):
    return fs.default_for("course")


def label(name: str, fs: FieldSpec | None = None) -> str:
    """The field's UI label: its spec's label, else 'two_sided' -> 'Two Sided'."""
    return (fs.label if fs is not None else "") or name.replace("_", " ").title()


def enum_labels(fs: FieldSpec) -> tuple[str, ...]:
    labels = fs.labels or tuple(label(v) for v in fs.choices)
    if len(labels) != len(fs.choices):
        raise ValueError(f"enum labels {labels} do not match items {fs.choices}")
    return labels


def defaults(kind: str) -> dict:
    out = {name: default(fs) for name, fs in fields(kind)}
    for name, sub in NESTED.get(kind, {}).items():
        out[name] = defaults(sub)
    return out


def stored(id_block):
    """The ``phong`` group stored on a Blender ID (material, light, scene), or None.

    Blender 5.0 keeps properties registered with bpy.props apart from custom properties:
    ``id.get("phong")`` is then None and the group is in ``id.bl_system_properties_get()``.
    Blender 3.x/4.x keep it in the ID properties. Duck-typed, so no bpy import here.
    """
    system = getattr(id_block, "bl_system_properties_get", None)
    if system is not None:
        group = system()
        if group is not None and "phong" in group:
            return group["phong"]
    return id_block.get("phong")


def read_id(id_block, kind: str) -> dict:
    """``read(stored(id_block), kind)``: the values for an ID, add-on registered or not."""
    return read(stored(id_block), kind)


def _value(fs: FieldSpec, v, where: str):
    if fs.kind == "choice":
        items = fs.choices
        if isinstance(v, int) and not isinstance(v, bool) and 0 <= v < len(items):
            return items[v]
        if isinstance(v, str) and v.lower() in items:
            return v.lower()
        raise ValueError(f"{where}: stored value {v!r} is not one of {items}")
    if fs.kind == "rgb":
        v = tuple(float(x) for x in v)
        if len(v) != 3:
            raise ValueError(f"{where}: expected 3 components, got {len(v)}")
        return v
    if fs.kind == "numbers":
        v = tuple(float(x) for x in v)
        if not 1 <= len(v) <= fs.size:
            raise ValueError(f"{where}: expected 1 to {fs.size} values, got {len(v)}")
        return v + tuple(default(fs))[len(v):]
    if fs.kind == "number":
        return float(v)
    if fs.kind == "integer":
        return int(v)
    if fs.kind == "bool":
        return bool(v)
    return v


def read_field(kind: str, name: str, value, where: str):
    """One stored value of field ``name`` of group ``kind`` as the core's value."""
    return _value(dict(fields(kind))[name], value, where)


def read(group, kind: str) -> dict:
    """Values of an ID property group (a mapping, or None) with defaults for missing fields;
    nested groups (the scene's shading and fog) as nested dicts.

    ``group`` is what ``id.get("phong")`` returns: an IDPropertyGroup (mapping-like, enums
    stored as ints in item order) or None.
    """
    out = defaults(kind)
    if group is None:
        return out
    for name, fs in fields(kind):
        if name in group:
            out[name] = _value(fs, group[name], f"{kind} phong.{name}")
    for name, sub in NESTED.get(kind, {}).items():
        nested = group[name] if name in group else None
        out[name] = read(nested, sub)
        if kind == "scene":  # add-on 0.1 kept these flat
            sub_fields = dict(fields(sub))
            for old, (where, field) in LEGACY_SCENE_NAMES.items():
                if where == name and old in group and (nested is None or field not in nested):
                    out[name][field] = _value(sub_fields[field], group[old], f"scene phong.{old}")
    return out
