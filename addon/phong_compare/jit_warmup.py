"""Warm numba's cache of the core's compiled loops in the background, with a progress report.

A first render with the compiled backend after install compiles its loops (17 s or more on a
2-core machine per dtype); numba caches them on disk, so that is paid once. With a window,
``start()`` (called when the add-on is enabled, and by the Warm Compiled Backend operator)
runs phong_core.jit.warmup's steps on a Python thread (compiling holds the GIL only between
LLVM's passes; the UI stays responsive), and a timer on the main thread shows
"Phong: compiling the numba loops 3/7 (phong float32)" in the status bar and redraws the
panels. Until it is done, ``engine.core_backend`` renders with numpy (same images) and says
why, so no render waits on the compiler; afterwards every kernel loads from the cache.

A thread and not a modal operator: one step (one dtype and mode) takes seconds, a timer job
would freeze the UI for each. Disabling the add-on meanwhile lets the thread finish its step
list (it touches no Blender data); the progress timer is removed.
"""

from __future__ import annotations

import threading
import time

import bpy

from .core import module as core_module

jit_mod = core_module("jit")

# the job's state, read by core_backend, the panel and the timer (assigned whole by the thread)
STATE = {"running": False, "done": False, "step": 0, "total": 0, "label": "", "error": "", "seconds": 0.0,
         "started": 0.0}
_LOCK = threading.Lock()
_THREAD: threading.Thread | None = None


def progress_line() -> str:
    """What the status bar and the panel show while warming ('' when idle)."""
    s = STATE
    if s["running"]:
        what = f" ({s['label']})" if s["label"] else ""
        return f"Phong: compiling the numba loops {s['step']}/{s['total']}{what}"
    if s["error"]:
        return f"Phong: compiling the numba loops failed: {s['error']}"
    return ""


def _run(dtypes) -> None:
    warmup = core_module("jit.warmup")

    def progress(done, total, label):
        with _LOCK:
            STATE.update(step=done, total=total, label=label)

    try:
        seconds = warmup.warm(dtypes=dtypes, progress=progress)
        with _LOCK:
            STATE.update(running=False, done=True, seconds=seconds, label="")
    except Exception as e:  # numba failing to compile: the renders stay on numpy, the panel says why
        with _LOCK:
            STATE.update(running=False, done=False, error=f"{type(e).__name__}: {e}".splitlines()[0])


def start(dtypes=("float32", "float64"), poll: bool = True) -> bool:
    """Start the job unless it runs or ran; False when numba cannot load (the panel says why)
    or there is nothing to do. ``poll``: the main-thread timer that reports progress."""
    global _THREAD
    if STATE["running"] or STATE["done"]:
        return False
    if not jit_mod.available():
        return False
    with _LOCK:
        STATE.update(running=True, done=False, step=0, total=len(dtypes) * 3 + 1, label="", error="",
                     started=time.perf_counter())
    _THREAD = threading.Thread(target=_run, args=(tuple(dtypes),), name="phong-numba-warmup", daemon=True)
    _THREAD.start()
    if poll and not bpy.app.timers.is_registered(_report):
        bpy.app.timers.register(_report, first_interval=0.25)
    return True


def wait(timeout: float | None = None) -> bool:
    """Block until the job ends (tests, background scripts); True if it is not running."""
    if _THREAD is not None:
        _THREAD.join(timeout)
    return not STATE["running"]


def _status_text(text):
    for window in getattr(bpy.context.window_manager, "windows", ()):
        try:
            window.workspace.status_text_set(text)
        except (AttributeError, RuntimeError, TypeError):
            pass


def _redraw():
    for window in getattr(bpy.context.window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type in {"VIEW_3D", "PROPERTIES"}:
                area.tag_redraw()


def _report():
    """Main-thread timer: the progress line in the status bar while the job runs."""
    line = progress_line()
    _status_text(line or None)
    _redraw()
    if STATE["running"]:
        return 0.5
    if STATE["done"]:
        print(f"Phong Compare: numba loops ready in {STATE['seconds']:.1f} s (cached for the next start)")
    return None


class PHONG_OT_warm_jit(bpy.types.Operator):
    """Compile the core's numba loops now, in the background (once per install: then cached)"""

    bl_idname = "phong.warm_jit"
    bl_label = "Compile Compiled Backend"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return not STATE["running"]

    def execute(self, context):
        if not jit_mod.available():
            self.report({"WARNING"}, f"Rendering with numpy: {jit_mod.status()}")
            return {"CANCELLED"}
        STATE["done"] = False  # run again on request (a cache cleared by hand)
        start(poll=not bpy.app.background)
        self.report({"INFO"}, "Compiling the numba loops in the background")
        return {"FINISHED"}


classes = (PHONG_OT_warm_jit,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    if bpy.app.timers.is_registered(_report):
        bpy.app.timers.unregister(_report)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)


def start_with_ui() -> None:
    """On enable with a window: start the job shortly after (a one-shot timer, so enabling
    returns at once), when the scene's Core Backend is not NumPy."""

    def later():
        scene = getattr(bpy.context, "scene", None)
        asked = getattr(getattr(scene, "phong", None), "backend", "AUTO")
        if asked != "NUMPY":
            start()
        return None

    if not bpy.app.timers.is_registered(later):
        bpy.app.timers.register(later, first_interval=2.0)
