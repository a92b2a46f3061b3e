"""The add-on's background warm-up of numba's loops (addon/phong_compare/jit_warmup.py) in the
bpy module: while the job runs, renders take numpy and the panel's reason names the progress;
afterwards Auto renders with numba; the operator runs it again; a failing compile is reported.
The job's steps are gated (a threading.Event) so the running state is observed for certain."""

from __future__ import annotations

import threading

import pytest

from tests.support.helpers import registered_addon

pytestmark = pytest.mark.blender

bpy = pytest.importorskip("bpy")


def _job(pkg):
    return pkg.jit_warmup


@pytest.fixture
def addon():
    with registered_addon() as pkg:
        job = _job(pkg)
        if not job.jit_mod.available():
            pytest.fail(f"numba does not load in this venv: {job.jit_mod.status()}")
        job.STATE.update(running=False, done=False, error="")
        yield pkg
        job.wait(120)
        job.STATE.update(running=False, done=False, error="")  # the next tests see a fresh job


def _gated(monkeypatch, job, fail=False):
    warmup = job.core_module("jit.warmup")
    original = warmup.warm
    gate = threading.Event()

    def warm(dtypes, progress):
        gate.wait(60)
        if fail:
            raise RuntimeError("LLVM ran out of memory\nsecond line")
        return original(dtypes=dtypes, progress=progress)

    monkeypatch.setattr(warmup, "warm", warm)
    return gate


def test_renders_take_numpy_while_warming_then_numba(addon, monkeypatch):
    job = addon.jit_warmup
    from phong_compare.engine import core_backend

    scene = bpy.context.scene
    scene.phong.backend = "AUTO"
    gate = _gated(monkeypatch, job)
    assert job.start(poll=False)
    assert not job.start(poll=False), "a second job started beside the first"
    backend, why = core_backend(scene)
    assert backend == "numpy" and why == "compiling the numba loops 0/7 in the background", why
    assert job.progress_line() == "Phong: compiling the numba loops 0/7"
    assert not job.PHONG_OT_warm_jit.poll(bpy.context)
    gate.set()
    assert job.wait(120)
    assert job.STATE["done"] and job.STATE["step"] == job.STATE["total"] == 7 and job.STATE["error"] == ""
    assert core_backend(scene) == ("numba", "") and job.progress_line() == ""
    scene.phong.backend = "NUMPY"
    assert core_backend(scene) == ("numpy", "")


def test_the_operator_runs_the_job_again(addon):
    job = addon.jit_warmup
    job.STATE["done"] = True
    assert bpy.ops.phong.warm_jit() == {"FINISHED"}
    assert job.wait(120) and job.STATE["done"] and job.STATE["step"] == 7


def test_a_failing_compile_is_reported_and_numba_is_not_claimed(addon, monkeypatch):
    job = addon.jit_warmup
    gate = _gated(monkeypatch, job, fail=True)
    assert job.start(poll=False)
    gate.set()
    assert job.wait(60)
    assert not job.STATE["done"] and job.STATE["error"] == "RuntimeError: LLVM ran out of memory"
    assert job.progress_line() == "Phong: compiling the numba loops failed: RuntimeError: LLVM ran out of memory"
    from phong_compare.engine import core_backend

    bpy.context.scene.phong.backend = "AUTO"
    assert core_backend(bpy.context.scene) == ("numpy", "compiling the numba loops failed: RuntimeError: LLVM ran out of memory")
