"""Bounded fuzzing of phong_core.scenefile.load_scene (hypothesis).

Mutated JSON documents (values replaced by any JSON value, NaN and Inf included, keys
dropped or added, lists resized, the text truncated or its bytes flipped, hostile text
inserted: deep nesting, integers of thousands of digits, duplicate keys) and mutated .npz
files (arrays replaced by other dtypes and shapes, pickled objects, huge declared shapes,
bytes truncated, flipped or inserted). The only allowed outcomes: a Scene, or a SceneError
whose message is non-empty (and names a field, or the file). Never another exception, never
a hang: each load runs under a 10 s alarm. A Scene that loads is rendered at 8 x 6 pixels:
its output must be finite, or the render must refuse it with a ValueError.

Reproducible: derandomized, no example database, bounded example counts.
"""

from __future__ import annotations

import io
import json
import math
import signal
import zipfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from phong_core import builders, render, save_scene
from phong_core.scene import Fog, Light, Scene
from phong_core.scenefile import SceneError, load_scene

pytestmark = [pytest.mark.filterwarnings("error::RuntimeWarning"), pytest.mark.slow]

FUZZ = settings(max_examples=300, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@contextmanager
def alarm(seconds=10):
    def fire(*_):
        raise TimeoutError(f"load_scene took more than {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def base_scene() -> Scene:
    sc = builders.benchmark_scene(8, 4, 16, 12)
    lights = sc.lights + (Light(type="spot", name="Spot", position=(1.0, -3.0, 2.0), direction=(0.0, 1.0, -0.5),
                                spot_cutoff=30.0, spot_exponent=4.0, linear_attenuation=0.2),
                          Light(type="directional", name="Sun", direction=(0.2, 0.3, -1.0)))
    from dataclasses import replace

    return replace(sc, lights=lights, fog=Fog(mode="exp", density=0.1, color=(0.1, 0.1, 0.2)))


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    path = save_scene(base_scene(), d / "base")
    return path, json.loads(path.read_text()), path.with_suffix(".npz").read_bytes()


def check_outcome(path: Path):
    """load_scene(path) returns a Scene or raises a SceneError with a message; a Scene renders.
    Returns the outcome as a label for hypothesis' statistics."""
    try:
        with alarm():
            sc = load_scene(path)
    except SceneError as e:
        assert str(e).strip(), "empty SceneError message"
        assert e.problem.strip(), "SceneError without a problem text"
        return f"SceneError in {e.field.split('[')[0].split('.')[0] or 'file'}"
    assert isinstance(sc, Scene)
    try:
        with alarm(30):
            img = render(sc, resolution=(8, 6)).rgba
    except ValueError as e:
        assert str(e).strip()
        return "render refused"
    assert np.isfinite(img).all(), "a scene that loads must render to finite values"
    return "loaded and rendered"


# ----------------------------------------------------------------------------- JSON
strings = (st.text(max_size=12)
           | st.sampled_from(["point", "spot", "directional", "phong", "flat", "gouraud", "linear", "exp",
                              "course", "opengl", "Linear Rec.709", "ACEScg", "m0", "m1", "base.npz", "../x.npz",
                              "/etc/passwd", "base.json", "", "orthographic", "VERTICAL", "euclidean"]))
json_scalar = (st.none() | st.booleans() | st.integers(-10 ** 20, 10 ** 20)
               | st.sampled_from([0, -1, 1, 2 ** 31, 2 ** 63, 10 ** 12, 0.5, -0.0, 1e-320, 1e308, -1e308,
                                  math.nan, math.inf, -math.inf, 180, 90, 65536, 65537])
               | st.floats(allow_nan=True, allow_infinity=True) | strings)
number = (st.sampled_from([0, -1, 1, 2, 0.5, -0.0, 1e-320, 1e-30, 1e-6, 1e6, 1e15, 1e30, 1e38, 1e39, 1e300, 1e308,
                           -1e308, 2 ** 31, 2 ** 63, 10 ** 12, 180, 90, 90.0001, 65536, 65537, math.nan, math.inf,
                           -math.inf])
          | st.floats(-1e3, 1e3) | st.integers(-5, 5))
json_value = st.recursive(json_scalar, lambda inner: st.lists(inner, max_size=5)
                          | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=12)


def paths(doc, prefix=()):
    """Every path (tuple of keys / indices) into a JSON document."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += paths(v, prefix + (i,))
    return out


def mutate(doc, data):
    """One structural mutation of a deep copy of ``doc``."""
    doc = json.loads(json.dumps(doc))
    ps = paths(doc)
    p = data.draw(st.sampled_from(ps[1:]), label="path")
    parent = doc
    for k in p[:-1]:
        parent = parent[k]
    key = p[-1]
    op = data.draw(st.sampled_from(["perturb", "perturb", "perturb", "replace", "delete", "add", "resize"]), label="op")
    if op == "perturb":  # keep the type, so that the document often still loads
        old = parent[key]
        if isinstance(old, bool):
            parent[key] = not old
        elif isinstance(old, (int, float)):
            parent[key] = data.draw(number, label="number")
        elif isinstance(old, str):
            parent[key] = data.draw(strings, label="string")
        elif isinstance(old, list) and old and all(isinstance(v, (int, float)) for v in old):
            i = data.draw(st.integers(0, len(old) - 1), label="index")
            old[i] = data.draw(number, label="number")
        else:
            parent[key] = data.draw(json_value, label="value")
    elif op == "replace":
        parent[key] = data.draw(json_value, label="value")
    elif op == "delete":
        del parent[key]
    elif op == "add" and isinstance(parent, dict):
        parent[data.draw(st.text(max_size=10), label="new key")] = data.draw(json_value, label="value")
    elif op == "resize" and isinstance(parent[key], list):
        n = data.draw(st.integers(0, 6), label="length")
        parent[key] = (parent[key] * 7)[:n] if parent[key] else [data.draw(json_value)] * n
    else:
        parent[key] = data.draw(json_value, label="value")
    return doc


@FUZZ
@given(data=st.data())
def test_mutated_json_documents(saved, tmp_path_factory, data):
    path, doc, npz = saved
    d = tmp_path_factory.mktemp("j")
    doc2 = doc
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        doc2 = mutate(doc2, data)
    (d / "base.npz").write_bytes(npz)
    p = d / "s.json"
    p.write_text(json.dumps(doc2))  # NaN / Infinity written as JSON extensions on purpose
    event(check_outcome(p))


@FUZZ
@given(data=st.data())
def test_mutated_json_text(saved, tmp_path_factory, data):
    """Truncated text, flipped and inserted bytes (invalid UTF-8 included)."""
    path, doc, npz = saved
    raw = bytearray(path.read_bytes())
    d = tmp_path_factory.mktemp("t")
    (d / "base.npz").write_bytes(npz)
    for _ in range(data.draw(st.integers(1, 4))):
        op = data.draw(st.sampled_from(["truncate", "flip", "insert"]))
        i = data.draw(st.integers(0, max(0, len(raw) - 1)))
        if op == "truncate":
            raw = raw[:i]
        elif op == "flip" and raw:
            raw[i] ^= data.draw(st.integers(1, 255))
        else:
            raw[i:i] = data.draw(st.binary(min_size=1, max_size=4))
    p = d / "s.json"
    p.write_bytes(bytes(raw))
    event(check_outcome(p))


HOSTILE = st.one_of(  # issue 16: what a stranger's text may hold
    st.integers(60, 3000).map(lambda n: "[" * n + "]" * n),  # deep nesting (closed)
    st.integers(60, 3000).map(lambda n: "[" * n),  # deep nesting (unclosed)
    st.integers(300, 6000).map(lambda n: "9" * n),  # integers past Python's digit limit
    st.sampled_from(['"lens": 35, ', '"format": "phong-scene", ', '"arrays": "sub/base.npz", ',
                     '"arrays": ".", ', '"x-a": 1, "x-a": 2, ', '"\\[[[[", ', "[[[[", "]]]]"]),
)


@FUZZ
@given(data=st.data())
def test_hostile_json_insertions(saved, tmp_path_factory, data):
    """Deep nesting, integers of thousands of digits, duplicate keys and arrays paths with a
    folder, inserted anywhere in the text (inside strings too): a Scene or a SceneError."""
    path, doc, npz = saved
    text = path.read_text()
    d = tmp_path_factory.mktemp("h")
    (d / "base.npz").write_bytes(npz)
    (d / "sub").mkdir()
    (d / "sub" / "base.npz").write_bytes(npz)
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        text = text[:i] + data.draw(HOSTILE) + text[i:]
    p = d / "s.json"
    p.write_text(text)
    event(check_outcome(p))


# ----------------------------------------------------------------------------- NPZ
ARRAY_KEYS = ["m0.positions", "m0.triangles", "m0.corner_normals", "m0.material_index", "m1.positions",
              "m2.triangles", "m0.polygon_index"]


@st.composite
def odd_arrays(draw):
    kind = draw(st.sampled_from(["f8", "f4", "f2", ">f8", "i8", "u1", "i4", ">i4", "u8", "b1", "c16", "U3", "O",
                                 "M8[s]", "V8", "f8-struct"]))
    shape = tuple(draw(st.lists(st.integers(0, 5), max_size=3)))
    n = int(np.prod(shape)) if shape else 1
    if kind == "O":
        return np.array([object()] * n, dtype=object).reshape(shape)
    if kind == "f8-struct":
        return np.zeros(shape, dtype=[("a", "f8"), ("b", "i4")])
    if kind in ("U3", "M8[s]", "V8"):
        return np.zeros(shape, dtype=kind)
    values = draw(st.lists(st.sampled_from([0, 1, 2, 3, -1, 7, 2 ** 40, 0.5, np.nan, np.inf, -np.inf, 1e300]),
                           min_size=n, max_size=n))
    with np.errstate(all="ignore"):
        a = np.array(values, dtype=np.float64).reshape(shape)
        if np.dtype(kind).kind in "iub":
            a = np.nan_to_num(a, nan=0, posinf=3, neginf=-1).astype(kind)
        else:
            a = a.astype(kind)
    if draw(st.booleans()) and a.ndim == 2:
        a = np.asfortranarray(a)
    return a


def npz_bytes(arrays: dict, raw_members: dict | None = None) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for k, v in arrays.items():
            if k + ".npy" in (raw_members or {}):
                continue
            b = io.BytesIO()
            np.save(b, v, allow_pickle=True)
            z.writestr(k + ".npy", b.getvalue())
        for k, v in (raw_members or {}).items():
            z.writestr(k, v)
    return buf.getvalue()


@FUZZ
@given(data=st.data())
def test_mutated_arrays(saved, tmp_path_factory, data):
    """Arrays replaced by other dtypes / shapes / pickled objects, dropped, or given headers
    that declare an absurd shape (10^12 triangles) over a few bytes."""
    path, doc, npz = saved
    arrays = dict(np.load(io.BytesIO(npz)))
    raw = {}
    for _ in range(data.draw(st.integers(1, 3))):
        key = data.draw(st.sampled_from(ARRAY_KEYS))
        op = data.draw(st.sampled_from(["replace", "drop", "header", "rename"]))
        if op == "replace":
            arrays[key] = data.draw(odd_arrays())
        elif op == "drop":
            arrays.pop(key, None)
        elif op == "rename" and key in arrays:
            arrays[key + "x"] = arrays.pop(key)
        else:
            v = arrays.pop(key, np.zeros((2, 3)))
            header = np.lib.format.header_data_from_array_1_0(np.ascontiguousarray(v))
            header["shape"] = tuple(data.draw(st.sampled_from([10 ** 12, 2 ** 62, -1, 0, 3]))
                                    for _ in range(max(1, v.ndim)))
            b = io.BytesIO()
            try:
                np.lib.format.write_array_header_1_0(b, header)
            except ValueError:
                b = io.BytesIO(b"\x93NUMPY\x01\x00" + b"{garbage}".ljust(118) + b"\n")
            raw[key + ".npy"] = b.getvalue() + np.ascontiguousarray(v).tobytes()[: data.draw(st.integers(0, 64))]
    d = tmp_path_factory.mktemp("a")
    (d / "base.npz").write_bytes(npz_bytes(arrays, raw))
    p = d / "s.json"
    p.write_text(json.dumps(doc))
    event(check_outcome(p))


@FUZZ
@given(data=st.data())
def test_garbled_npz_bytes(saved, tmp_path_factory, data):
    """The .npz itself truncated, with flipped or inserted bytes (zip directory, local
    headers, compressed streams)."""
    path, doc, npz = saved
    raw = bytearray(npz)
    for _ in range(data.draw(st.integers(1, 6))):
        op = data.draw(st.sampled_from(["truncate", "flip", "flip", "insert", "zero"]))
        i = data.draw(st.integers(0, max(0, len(raw) - 1)))
        if op == "truncate":
            raw = raw[:i]
        elif op == "flip" and raw:
            raw[i] ^= data.draw(st.integers(1, 255))
        elif op == "zero":
            raw[i:i + 16] = bytes(len(raw[i:i + 16]))
        else:
            raw[i:i] = data.draw(st.binary(min_size=1, max_size=8))
    d = tmp_path_factory.mktemp("z")
    (d / "base.npz").write_bytes(bytes(raw))
    p = d / "s.json"
    p.write_text(json.dumps(doc))
    event(check_outcome(p))


def test_the_unmutated_scene_loads(saved):
    """The base of the fuzzing is itself valid (else every outcome would be an error)."""
    path, doc, npz = saved
    assert check_outcome(path) == "loaded and rendered"
