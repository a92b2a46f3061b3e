"""Field metadata: the one description of every scene parameter.

Each field of the scene records (scene.py) carries a ``FieldSpec`` in its dataclass metadata:
its kind, its default in each default set, its range, the light types that have it, its
documentation, and how the Blender add-on shows it. Everything that needs to know the schema
reads it from there:

- the scene-file reader (scenefile.py) checks and converts every value with ``check``;
- ``validate_record`` checks a record built in memory (the Blender extraction) the same way;
- ``json_schema()`` generates docs/scene.schema.json (tests/core/test_schema.py fails when the
  committed file is stale);
- the add-on generates its PropertyGroups from the fields marked ``ui`` (same names).

Defaults: ``FieldSpec.default`` is one value, or a mapping from default-set name to value
(``"course"``, ``"opengl"``; for lights also ``"opengl:other"``, the value of GL_LIGHT1 and
after). The dataclass default of the field is the course set's value. ``defaults.py`` builds
the two default sets from these.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

REQUIRED = object()  # a field without a default (the reader demands it)

# Magnitudes the renderer can evaluate without overflow, even in float32 (max 3.4e38):
# coordinates and other numbers up to 1e15 (squares stay far below the float32 range), colours
# and intensities up to 1e9 (Id * Kd times the largest attenuation, 1e20, stays below it), and
# positive sizes (lens, sensor, scale, pixel aspect, clip distances) from 1e-12.
MAX_MAGNITUDE = 1e15
MAX_INTENSITY = 1e9
MIN_POSITIVE = 1e-12

KINDS = ("number", "integer", "rgb", "vector", "numbers", "choice", "bool", "string", "matrix", "array")


@dataclass(frozen=True)
class FieldSpec:
    """How one scene parameter is stored, checked, documented and shown.

    kind     'number' (float), 'integer', 'rgb' (3 floats >= 0, <= MAX_INTENSITY), 'vector'
             (3 floats within MAX_MAGNITUDE), 'numbers' (``size`` floats in [lo, hi]; a file may
             give fewer, the rest are the default's), 'choice' (one of ``choices``), 'bool',
             'string', 'matrix' (4x4), 'array' (an .npz array of a mesh)
    lo, hi   the closed range of a number; ``positive``: > 0 and >= MIN_POSITIVE (sizes)
    also     values allowed outside [lo, hi] (GL_SPOT_CUTOFF: [0, 90] or 180)
    kinds    the light types that have this field (empty: every record has it)
    key      the name in the JSON file when it differs from the field's name
    ui       shown by the Blender add-on (a property of the same name)
    array    (dtype kind 'f' or 'i', trailing shape, per triangle) for 'array' fields
    size     how many values a 'numbers' field holds
    """

    kind: str
    doc: str
    default: Any = REQUIRED
    lo: float | None = None
    hi: float | None = None
    positive: bool = False
    also: tuple = ()
    choices: tuple = ()
    nonzero: bool = False
    kinds: tuple = ()
    key: str = ""
    ui: bool = False
    label: str = ""  # the add-on's label (default: from the name)
    labels: tuple = ()  # the add-on's label of each choice
    soft_max: float | None = None  # the add-on's slider range
    array: tuple = ()
    required_if: tuple = ()  # light types for which the field must be given
    size: int = 0  # 'numbers': the length of the tuple

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown field kind {self.kind!r}")

    def default_for(self, default_set: str = "course", other_light: bool = False) -> Any:
        """This field's default in ``default_set`` (``other_light``: a light after GL_LIGHT0)."""
        d = self.default
        if not isinstance(d, Mapping):
            return d
        if other_light and f"{default_set}:other" in d:
            return d[f"{default_set}:other"]
        return d[default_set]


def spec(kind: str, doc: str, default: Any = REQUIRED, **options) -> dataclasses.Field:
    """A dataclass field with its ``FieldSpec`` (the dataclass default: the course set's)."""
    fs = FieldSpec(kind=kind, doc=doc, default=default, **options)
    plain = fs.default_for("course")
    meta = MappingProxyType({"spec": fs})
    if plain is REQUIRED:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=plain, metadata=meta)


def specs(record) -> dict[str, FieldSpec]:
    """{field name: FieldSpec} of a record class or instance, in declaration order."""
    return {f.name: f.metadata["spec"] for f in dataclasses.fields(record) if "spec" in f.metadata}


def json_key(name: str, fs: FieldSpec) -> str:
    return fs.key or name


def applies(fs: FieldSpec, light_type: str | None) -> bool:
    return not fs.kinds or light_type in fs.kinds


# ----------------------------------------------------------------------------- checks
class SceneError(ValueError):
    """A scene problem: a value that breaks its field's rules, a missing file, a bad array.
    ``field`` is the path of the offending value ('' for the file)."""

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}" if field else problem)


class HugeInt:
    """An integer literal too long to convert (Python refuses more than 4300 digits): the
    reader keeps its length, so the field that holds it is named in the error."""

    def __init__(self, digits: int):
        self.digits = digits

    def __repr__(self) -> str:
        return f"an integer of {self.digits} digits"


def _refuse_huge(v, path: str, limit: float) -> None:
    if isinstance(v, HugeInt):
        raise SceneError(path, f"{v!r} is too large (the limit is {fmt(limit)})")


def kind_of(v) -> str:
    """How a JSON value reads in an error message."""
    if isinstance(v, HugeInt):
        return repr(v)
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return f"the number {v}"
    if isinstance(v, str):
        return f"the string {v!r}" if len(v) < 40 else "a string"
    if isinstance(v, (list, tuple)):
        return "a list"
    if isinstance(v, dict):
        return "an object"
    return type(v).__name__


def fmt(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float))


def finite_number(v, path: str, limit: float = MAX_MAGNITUDE) -> float:
    _refuse_huge(v, path, limit)
    if not _is_number(v):
        raise SceneError(path, f"expected a number, got {kind_of(v)}")
    if not math.isfinite(v):
        raise SceneError(path, f"{v} is not finite")
    if abs(v) > limit:
        raise SceneError(path, f"{fmt(float(v))} is too large (the limit is {fmt(limit)})")
    return float(v)


def _number(fs: FieldSpec, v, path: str):
    integer = fs.kind == "integer"
    _refuse_huge(v, path, fs.hi if fs.hi is not None else MAX_MAGNITUDE)
    if not _is_number(v):
        raise SceneError(path, f"expected a number, got {kind_of(v)}")
    if not math.isfinite(v):
        raise SceneError(path, f"{v} is not finite")
    if integer and v != int(v):
        raise SceneError(path, f"{v} is not an integer")
    if fs.also and v in fs.also:
        return int(v) if integer else float(v)
    if fs.also and not (fs.lo <= v <= fs.hi):
        allowed = " or ".join(fmt(float(a)) for a in fs.also)
        raise SceneError(path, f"{fmt(v)} is outside [{fmt(fs.lo)}, {fmt(fs.hi)}] and is not {allowed}")
    lo = 0.0 if fs.positive else fs.lo
    if lo is not None and (v < lo or (fs.positive and v == lo)):
        raise SceneError(path, f"{fmt(v)} must be {'>' if fs.positive else '>='} {fmt(lo)}")
    if fs.hi is not None and v > fs.hi:
        raise SceneError(path, f"{fmt(v)} must be <= {fmt(fs.hi)}")
    if fs.hi is None and abs(v) > MAX_MAGNITUDE:
        raise SceneError(path, f"{fmt(v)} is too large (the limit is {fmt(MAX_MAGNITUDE)})")
    if fs.positive and v < MIN_POSITIVE:
        raise SceneError(path, f"{fmt(v)} is too small (the smallest size is {fmt(MIN_POSITIVE)})")
    return int(v) if integer else float(v)


def _triple(fs: FieldSpec, v, path: str) -> tuple:
    if not isinstance(v, (list, tuple)):
        raise SceneError(path, f"expected a list of 3 numbers, got {kind_of(v)}")
    if len(v) != 3:
        raise SceneError(path, f"expected 3 numbers, got {len(v)}")
    colour = fs.kind == "rgb"
    limit = MAX_INTENSITY if colour else MAX_MAGNITUDE
    out = []
    for i, x in enumerate(v):
        p = f"{path}[{i}]"
        _refuse_huge(x, p, limit)
        if not _is_number(x):
            raise SceneError(p, f"expected a number, got {kind_of(x)}")
        if not math.isfinite(x):
            raise SceneError(p, f"{x} is not finite")
        if colour and x < 0:
            raise SceneError(p, f"{fmt(x)} is negative")
        if abs(x) > limit:
            raise SceneError(p, f"{fmt(float(x))} is too large (the limit is {fmt(limit)})")
        out.append(float(x))
    if fs.nonzero and not any(out):
        raise SceneError(path, "is the zero vector")
    return tuple(out)


def _numbers(fs: FieldSpec, v, path: str) -> tuple:
    """1 to ``fs.size`` numbers in [lo, hi]; the missing trailing ones are the default's."""
    if not isinstance(v, (list, tuple)):
        raise SceneError(path, f"expected a list of up to {fs.size} numbers, got {kind_of(v)}")
    if not 1 <= len(v) <= fs.size:
        raise SceneError(path, f"expected 1 to {fs.size} numbers, got {len(v)}")
    item = FieldSpec("number", fs.doc, lo=fs.lo, hi=fs.hi)
    given = tuple(_number(item, x, f"{path}[{i}]") for i, x in enumerate(v))
    return given + tuple(fs.default_for("course"))[len(given):]


def check(fs: FieldSpec, v, path: str):
    """``v`` converted to the field's Python type (float, int, tuple, str, bool), or a SceneError."""
    if fs.kind in ("number", "integer"):
        return _number(fs, v, path)
    if fs.kind in ("rgb", "vector"):
        return _triple(fs, v, path)
    if fs.kind == "numbers":
        return _numbers(fs, v, path)
    if fs.kind == "choice":
        if v not in fs.choices:
            hint = difflib.get_close_matches(str(v), [str(c) for c in fs.choices], n=1)
            extra = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise SceneError(path, f"{v!r} is not one of {list(fs.choices)}{extra}")
        return v
    if fs.kind == "bool":
        if not isinstance(v, bool):
            raise SceneError(path, f"expected true or false, got {kind_of(v)}")
        return v
    if fs.kind == "string":
        if not isinstance(v, str):
            raise SceneError(path, f"expected a string, got {kind_of(v)}")
        return v
    raise TypeError(f"{path}: fields of kind {fs.kind!r} are checked by their record")


def validate_record(record, path: str, light_type: str | None = None) -> None:
    """Check every scalar field of a record in memory against its spec (SceneError if not)."""
    for name, fs in specs(record).items():
        if fs.kind in ("matrix", "array") or not applies(fs, light_type):
            continue
        value = getattr(record, name)
        check(fs, list(value) if isinstance(value, tuple) else value, f"{path}.{name}" if path else name)


# ----------------------------------------------------------------------------- JSON Schema
def _number_schema(fs: FieldSpec) -> dict:
    s: dict = {"type": "integer" if fs.kind == "integer" else "number"}
    if fs.positive:
        s["minimum"] = MIN_POSITIVE
    elif fs.lo is not None:
        s["minimum"] = fs.lo
    s["maximum"] = fs.hi if fs.hi is not None else MAX_MAGNITUDE
    if fs.lo is None and not fs.positive:
        s["minimum"] = -MAX_MAGNITUDE
    if fs.also:
        return {"oneOf": [s] + [{"const": a} for a in fs.also]}
    return s


def value_schema(fs: FieldSpec) -> dict:
    """The JSON Schema of one field's value."""
    if fs.kind in ("number", "integer"):
        s = _number_schema(fs)
    elif fs.kind in ("rgb", "vector"):
        item = ({"type": "number", "minimum": 0, "maximum": MAX_INTENSITY} if fs.kind == "rgb"
                else {"type": "number", "minimum": -MAX_MAGNITUDE, "maximum": MAX_MAGNITUDE})
        s = {"type": "array", "items": item, "minItems": 3, "maxItems": 3}
        if fs.nonzero:
            s["not"] = {"items": {"const": 0}}
    elif fs.kind == "numbers":
        item = {"type": "number", "minimum": fs.lo, "maximum": fs.hi}
        s = {"type": "array", "items": item, "minItems": 1, "maxItems": fs.size}
    elif fs.kind == "choice":
        s = {"enum": list(fs.choices)}
    elif fs.kind == "bool":
        s = {"type": "boolean"}
    elif fs.kind == "string":
        s = {"type": "string"}
    elif fs.kind == "matrix":
        row = {"type": "array", "items": {"type": "number", "minimum": -MAX_MAGNITUDE, "maximum": MAX_MAGNITUDE},
               "minItems": 4, "maxItems": 4}
        s = {"type": "array", "items": row, "minItems": 4, "maxItems": 4}
    else:
        raise TypeError(f"no JSON value for kind {fs.kind!r}")
    s = {"description": fs.doc, **s}
    d = fs.default
    if d is not REQUIRED and not isinstance(d, Mapping):
        s["default"] = list(d) if isinstance(d, tuple) else d
    elif isinstance(d, Mapping):
        s["default"] = _jsonable(d.get("course"))
        others = {k: _jsonable(v) for k, v in d.items() if k != "course"}
        s["description"] += " Defaults: " + ", ".join(f"{k} {v}" for k, v in {"course": s["default"], **others}.items())
    return s


def _jsonable(v):
    return list(v) if isinstance(v, tuple) else v


def object_schema(record, extra: dict | None = None, skip=()) -> dict:
    """An object whose properties are the record's fields (JSON names); unknown keys refused,
    ``x-`` keys free."""
    props = {}
    for name, fs in specs(record).items():
        if name in skip or fs.kind == "array":
            continue
        props[json_key(name, fs)] = value_schema(fs)
    props.update(extra or {})
    return {"type": "object", "additionalProperties": False, "patternProperties": {"^x-": {}}, "properties": props}
