"""Run Ladder as a job of steps (addon/phong_compare/ops_ladder.py, ladder.render_ladder_steps),
driven here as the modal operator's timer drives it (ops_common.Steps.tick, Esc = Steps.cancel),
with the bpy module: the progress advances rung by rung ("rung k of N: its label"), between two
steps every setting of the scene is as it was (a dump of the scene's RNA, the lights', camera's,
objects' and world's, and the datablocks, taken before and compared at each step), cancelling or
failing half-way leaves the scene, the previous table and no temporary files behind, the figures
equal the synchronous path's (the operator called from a script), and no job starts while one
runs."""

from __future__ import annotations

import json
import os
import tempfile
import warnings

import pytest

bpy = pytest.importorskip("bpy")

from tests.blender.test_blender_ladder import _scene as _ladder_scene  # noqa: E402
from tests.support.helpers import registered_addon  # noqa: E402

pytestmark = pytest.mark.blender
SCALE, SAMPLES = 0.5, 2  # 32x18 renders of two samples: the whole ladder in a few seconds


def _scene():
    """Every Blender rung changes something here (tests/blender/test_blender_ladder.py's scene:
    depth of field, a Gaussian pixel filter, 12 bounces, shadows, a soft point light and a sun
    with an angle, a grey world), at 8 samples."""
    return _ladder_scene(samples=8)


@pytest.fixture()
def addon():
    sc = _scene()  # a factory reset first: it would unregister the add-on
    with registered_addon():
        from phong_compare import ops_common, ops_ladder  # noqa: PLC0415

        yield sc, ops_common, ops_ladder
        ops_common.Progress.current = None


# ----------------------------------------------------------------------------- the scene's state
def _rna(struct, depth=2) -> dict:
    """Every readable property of ``struct``: values, ID pointers by name, nested structs to
    ``depth`` (render.image_settings, camera.dof, light.cycles, ...)."""
    out = {}
    for prop in struct.bl_rna.properties:
        name = prop.identifier
        if name == "rna_type":
            continue
        try:
            with warnings.catch_warnings():  # properties due to go in Blender 6 are still read
                warnings.simplefilter("ignore", DeprecationWarning)
                value = getattr(struct, name)
        except Exception:  # noqa: BLE001 - a property this build cannot read
            continue
        if prop.type == "POINTER":
            if value is None:
                out[name] = None
            elif isinstance(value, bpy.types.ID):
                out[name] = ("ID", value.name)
            elif depth > 0:
                out[name] = _rna(value, depth - 1)
        elif prop.type == "COLLECTION":
            continue
        elif getattr(prop, "is_array", False) or (prop.type in ("INT", "FLOAT", "BOOLEAN") and prop.array_length):
            out[name] = tuple(value)
        else:
            out[name] = value
    return out


def state(sc) -> dict:
    """What a ladder could change: the scene's render, Cycles, EEVEE and colour settings, its
    world, every object's (visibility, materials), light's and camera's settings, the
    datablocks there are, and the scene's custom properties."""
    objects = {}
    for ob in sc.objects:
        objects[ob.name] = {"object": _rna(ob, 1), "slots": [s.material.name if s.material else None
                                                             for s in ob.material_slots],
                            "data": _rna(ob.data, 2) if ob.type in ("LIGHT", "CAMERA") else None}
    render = _rna(sc.render)
    if not sc.render.image_settings.has_linear_colorspace:
        # a format without a linear colour space (PNG): Blender derives this from the format on
        # each switch of the format (the ladder's EXR and back fills in 'sRGB' for the file's
        # unset ''); it is neither shown nor used, and switching to a linear format resets it
        del render["image_settings"]["linear_colorspace_settings"]
    return {"scene": _rna(sc, 0), "render": render, "cycles": _rna(sc.cycles), "eevee": _rna(sc.eevee),
            "view": _rna(sc.view_settings), "display": _rna(sc.display_settings), "objects": objects,
            "world": sc.world.name if sc.world else None,
            "data": {kind: sorted(x.name for x in getattr(bpy.data, kind))
                     for kind in ("materials", "node_groups", "worlds", "objects", "lights", "cameras", "meshes")},
            # custom properties, not the storage of registered settings (Cycles', the add-on's:
            # compared above through RNA; Blender 4.x stores a value set back to its default there)
            "custom": {k: _plain(sc[k]) for k in sc.keys() if k not in sc.bl_rna.properties.keys()}}


def _plain(value):
    """A custom property as plain values (Blender 4.x keeps Cycles' settings as one, a group)."""
    if hasattr(value, "to_dict"):
        return value.to_dict()
    return value.to_list() if hasattr(value, "to_list") else value


def diff(a: dict, b: dict, path="") -> list[str]:
    if not isinstance(a, dict) or not isinstance(b, dict):
        return [] if a == b else [f"{path}: {a!r} -> {b!r}"]
    return [d for k in sorted(set(a) | set(b)) for d in diff(a.get(k), b.get(k), f"{path}.{k}")]


def _progress(ops_common):
    return ops_common.Progress(bpy.context, "Phong ladder").begin()


def _drive(ops_common, steps, progress, sc, before, stop_after=None):
    """Tick the job as the modal operator does; at each step boundary (no work running) the
    scene must be as it was. Returns the (fraction, text) seen; cancels after ``stop_after``."""
    seen, checks = [], 0
    while steps.tick():
        if steps._thread is None:  # a step boundary: the UI could draw here
            assert diff(before, state(sc)) == [], f"the scene differs between steps at {progress.text!r}"
            checks += 1
        else:
            steps._thread.join(0.05)
        if not seen or seen[-1] != (progress.fraction, progress.text):
            seen.append((progress.fraction, progress.text))
        if stop_after is not None and sum(t.startswith("rung ") for _f, t in seen) >= stop_after:
            steps.cancel()
            break
    if seen[-1] != (progress.fraction, progress.text):  # the last tick's: the job's end
        seen.append((progress.fraction, progress.text))
    assert checks > 0
    return seen


# ----------------------------------------------------------------------------- tests
def test_stepped_ladder_shows_each_rung_and_equals_the_synchronous_run(addon):
    sc, ops_common, ops_ladder = addon
    from phong_core import ladder as core_ladder  # noqa: PLC0415

    before = state(sc)
    progress = _progress(ops_common)
    steps = ops_common.Steps(ops_ladder.ladder_steps(sc, "CYCLES", scale=SCALE, samples=SAMPLES), progress)
    seen = _drive(ops_common, steps, progress, sc, before)
    progress.end()
    assert steps.error is None and steps.done
    stepped = steps.result
    assert diff(before, state(sc)) == []
    # the progress: non-decreasing, to 100 %, every rung's line "rung k of N: its label" in order
    fractions = [f for f, _t in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    n = len(core_ladder.RUNGS)
    labels = [t for _f, t in seen if t.startswith("rung ")]
    ks = [int(t.split()[1]) for t in labels]
    assert ks == sorted(ks) and all(f"of {n}: " in t for t in labels)
    rendered = [r["key"] for r in stepped["rungs"] if r["status"] == "rendered"]
    for key in rendered:  # each rendered rung had its own line
        k = core_ladder.KEYS.index(key)
        assert any(t.startswith(f"rung {k + 1} of {n}: {core_ladder.RUNGS[k].label}") for t in labels), (key, labels)
    assert any("second seed" in t for t in labels) and any("alone" in t for t in labels)
    assert all(p.endswith(" %") for p in progress.texts), progress.texts  # no "Esc cancels" hint outside a UI
    # the synchronous path (what a script's call of the operator runs) gives the same figures
    assert bpy.ops.phong.ladder(scale=SCALE, samples=SAMPLES) == {"FINISHED"}
    table = json.loads(sc[ops_ladder.KEY])
    assert table["rungs"] == ops_ladder.compact(stepped)["rungs"]
    assert table["total"] == stepped["total"] and table["size"] == [32, 18]
    assert diff(before, {**state(sc), "custom": {}}) == []  # the table is the one thing added


def test_cancel_between_rungs_leaves_the_scene_the_table_and_no_files(addon, monkeypatch):
    sc, ops_common, ops_ladder = addon
    sc[ops_ladder.KEY] = json.dumps({"previous": True})
    before = state(sc)
    made = []
    real = tempfile.mkdtemp
    monkeypatch.setattr(tempfile, "mkdtemp", lambda *a, **k: made.append(real(*a, **k)) or made[-1])
    progress = _progress(ops_common)
    steps = ops_common.Steps(ops_ladder.ladder_steps(sc, "CYCLES", scale=SCALE, samples=SAMPLES), progress)
    seen = _drive(ops_common, steps, progress, sc, before, stop_after=4)  # Esc after the fourth render's line
    progress.end()
    assert isinstance(steps.error, ops_common.Cancelled) and steps.result is None
    assert len([t for _f, t in seen if t.startswith("rung ")]) == 4 and seen[-1][0] < 0.5
    assert diff(before, state(sc)) == []
    assert json.loads(sc[ops_ladder.KEY]) == {"previous": True}
    ours = [p for p in made if os.path.basename(p).startswith("phong_ladder_")]
    assert len(ours) == 1 and not any(os.path.exists(p) for p in made), "the renders' folder was left behind"
    assert ops_common.Progress.current is None


def test_cancel_during_the_core_rungs_stops_the_worker(addon):
    sc, ops_common, ops_ladder = addon
    before = state(sc)
    progress = _progress(ops_common)
    steps = ops_common.Steps(ops_ladder.ladder_steps(sc, "CYCLES", scale=SCALE, samples=SAMPLES), progress)
    while steps.tick():
        if steps._thread is not None and "(core)" in progress.text:
            thread = steps._thread
            steps.cancel()
            thread.join(10.0)
            assert not thread.is_alive(), "the core render went on after the cancel"
            break
        if steps._thread is not None:
            steps._thread.join(0.01)
    progress.end()
    assert isinstance(steps.error, ops_common.Cancelled)
    assert diff(before, state(sc)) == []


def test_a_failing_render_gives_every_setting_back(addon, monkeypatch):
    sc, ops_common, ops_ladder = addon
    from phong_compare import render_setup  # noqa: PLC0415

    before = state(sc)
    calls, real = [], render_setup.render_blender
    seen_inside = {}

    def failing(bl_scene, engine, out_path):
        calls.append(1)
        if len(calls) == 9:  # direct_only's first render: the chain's switches and the size in force
            seen_inside.update(x=bl_scene.render.resolution_x, bounces=bl_scene.cycles.max_bounces,
                               dof=bl_scene.camera.data.dof.use_dof, filter=bl_scene.cycles.pixel_filter_type)
            raise RuntimeError("the render failed")
        return real(bl_scene, engine, out_path)

    monkeypatch.setattr(render_setup, "render_blender", failing)
    with pytest.raises(RuntimeError, match="Run Ladder failed: RuntimeError: the render failed"):
        bpy.ops.phong.ladder(scale=SCALE, samples=SAMPLES)  # a script's call: the error report raises
    assert seen_inside == {"x": 32, "bounces": 0, "dof": False, "filter": "BOX"}
    assert diff(before, state(sc)) == []
    assert ops_ladder.KEY not in sc.keys() and ops_common.Progress.current is None


def test_no_second_job_while_one_runs(addon):
    sc, ops_common, ops_ladder = addon
    others = (bpy.ops.phong.compare, bpy.ops.phong.render_core, bpy.ops.phong.render_blender,
              bpy.ops.phong.build_nodes)  # and Fit (it needs a material in the context)
    assert bpy.ops.phong.ladder.poll() and all(op.poll() for op in others)
    progress = _progress(ops_common)
    try:
        assert not bpy.ops.phong.ladder.poll() and not any(op.poll() for op in others)
        with pytest.raises(RuntimeError, match="Phong ladder is running"):
            bpy.ops.phong.ladder()
    finally:
        progress.end()
    assert bpy.ops.phong.ladder.poll()
