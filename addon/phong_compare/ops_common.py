"""What the add-on's operators share: checks of the scene, user-facing errors, progress.

``UserError`` carries a one-line message for ``Operator.report`` (a bad state the artist can
fix: no camera, nothing to render); any other exception is a bug and is reported with its
type, the traceback going to the system console. ``Progress`` drives the cursor progress
counter (window_manager.progress_begin/update/end) and the status-bar text, and is what the
panels show while a job runs (``Progress.current``); ``Progress.run`` runs pure numpy work (the
core render) in a worker thread while the main thread keeps the counter moving, so Blender data
is only ever touched from the main thread.

``Steps`` drives a job written as a generator of steps (``Checkpoint``: "the UI may redraw and
the user cancel here"; ``Work``: numpy work for a worker thread, whose result is sent back into
the generator): a modal operator calls ``tick()`` on each timer event and ``cancel()`` on Esc;
``run()`` does everything at once (scripts, background mode). A job cancelled while its work
runs stops at the work's next progress report (``Cancelled``); the thread touches no Blender
data, so the operator ends at once and the thread's result is dropped.

``JobOperator`` is what an operator running such a job mixes in (Compare, Run Ladder): from the
UI (invoke with a window) a modal operator ticked by a timer, one step per tick, Esc cancelling;
from a script or in background mode (no event loop: modal operators never run) ``execute``
does every step at once. One job at a time: ``Progress.current`` is the running one, and the
operators' polls refuse while it is set.
"""

from __future__ import annotations

import threading
import traceback

from . import core

RENDERABLE_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES"}


class UserError(Exception):
    """A problem with the scene the artist can fix; the message is shown as is."""


def scene_error(scene) -> str | None:
    """Why this scene cannot be rendered for a comparison, or None."""
    if scene is None:
        return "no active scene"
    if scene.camera is None:
        return (f"scene '{scene.name}' has no active camera: add a camera and make it active "
                "(View > Cameras > Set Active Object as Camera)")
    if not any(o.type in RENDERABLE_TYPES and not o.hide_render for o in scene.objects):
        return f"scene '{scene.name}' has no render-visible mesh: there is nothing to render"
    return None


def execute_safely(op, fn) -> set:
    """Run ``fn()`` for operator ``op``; turn exceptions into a report and {'CANCELLED'}."""
    try:
        message = fn()
    except UserError as e:
        op.report({"ERROR"}, str(e))
        return {"CANCELLED"}
    except Exception as e:  # a bug: say what, keep the traceback on the console
        traceback.print_exc()
        op.report({"ERROR"}, f"{op.bl_label} failed: {type(e).__name__}: {e} (traceback in the system console)")
        return {"CANCELLED"}
    finally:
        core.scrub_colour_mocks()  # whichever code imported colour-science
    if message:
        op.report({"INFO"}, message)
    return {"FINISHED"}


class Cancelled(Exception):
    """The user cancelled the running job (Esc)."""


class Progress:
    """Cursor progress counter (0..100 %) and status-bar text for one operator run.

    The status bar reads '<title>: <text> <percent> %' (plus ``hint``, e.g. 'Esc cancels');
    ``Progress.current`` is the running one (None when idle), for panels to draw."""

    STEPS = 1000
    current = None  # the Progress of the job running now

    def __init__(self, context, title: str, hint: str = ""):
        self.wm = context.window_manager
        self.workspace = getattr(context, "workspace", None)
        self.title = title
        self.hint = hint
        self.fraction = 0.0
        self.text = "starting"
        self.texts = []  # every status text shown, in order (what a user saw go by)

    def begin(self):
        self.wm.progress_begin(0, self.STEPS)
        Progress.current = self
        self.status("starting")
        return self

    def end(self) -> None:
        self.wm.progress_end()
        if Progress.current is self:
            Progress.current = None
        if self.workspace is not None:
            self.workspace.status_text_set(None)

    def __enter__(self):
        return self.begin()

    def __exit__(self, *exc):
        self.end()
        return False

    def line(self) -> str:
        hint = f" ({self.hint})" if self.hint else ""
        return f"{self.title}: {self.text} {100.0 * self.fraction:.0f} %{hint}"

    def status(self, text: str) -> None:
        self.text = text
        line = self.line()
        if not self.texts or self.texts[-1] != line:
            self.texts.append(line)
        if self.workspace is not None:
            self.workspace.status_text_set(line)

    def update(self, fraction: float, text: str | None = None) -> None:
        before = int(100 * self.fraction)
        self.fraction = min(1.0, max(0.0, float(fraction)))
        self.wm.progress_update(int(round(self.fraction * self.STEPS)))
        if text is not None or int(100 * self.fraction) != before:
            self.status(self.text if text is None else text)

    def run(self, work, span: tuple[float, float], text: str):
        """``work(report)`` in a worker thread; ``report(f)`` (f in [0, 1]) maps into ``span``.

        Returns work's result or re-raises its exception in the calling (main) thread.
        """
        lo, hi = span
        latest = [0.0]
        box = {}

        def target():
            try:
                box["result"] = work(lambda f: latest.__setitem__(0, f))
            except BaseException as e:  # handed back to the main thread
                box["error"] = e

        self.update(lo, text)
        t = threading.Thread(target=target, name="phong-compare", daemon=True)
        t.start()
        while t.is_alive():
            t.join(0.05)
            self.update(lo + (hi - lo) * latest[0])
        if "error" in box:
            raise box["error"]
        self.update(hi)
        return box["result"]


class Checkpoint:
    """A step boundary: progress ``fraction`` with ``text``; the UI redraws, Esc is seen here."""

    def __init__(self, fraction: float, text: str):
        self.fraction, self.text = fraction, text


class Work:
    """``fn(report)`` for a worker thread (numpy only, no Blender data); ``report(f)``, f in
    [0, 1], maps into ``span`` of the job's progress and raises ``Cancelled`` once cancelled."""

    def __init__(self, fn, span: tuple[float, float], text: str):
        self.fn, self.span, self.text = fn, span, text


class Steps:
    """Runs a generator of ``Checkpoint`` / ``Work`` steps; its return value is ``result``.

    ``tick()`` advances by at most one step and returns False once the job ended (``result`` or
    ``error`` set); ``cancel()`` stops it (the generator's ``finally`` blocks run); ``run()``
    does every step in the calling thread's loop and returns the result (or raises)."""

    def __init__(self, steps, progress: Progress | None = None):
        self.steps = steps
        self.progress = progress if progress is not None else _Silent()
        self.result = None
        self.error = None
        self.done = False
        self.cancelled = threading.Event()
        self._thread = None
        self._box = {}
        self._work = None
        self._latest = [0.0]
        self._send = None

    def _report(self, f: float) -> None:
        if self.cancelled.is_set():
            raise Cancelled()
        self._latest[0] = min(1.0, max(0.0, float(f)))

    def _start(self, work: Work) -> None:
        self._work, self._box, self._latest = work, {}, [0.0]
        box = self._box

        def target():
            try:
                box["result"] = work.fn(self._report)
            except BaseException as e:  # handed back to the main thread
                box["error"] = e

        self.progress.update(work.span[0], work.text)
        self._thread = threading.Thread(target=target, name="phong-compare", daemon=True)
        self._thread.start()

    def _advance(self, value=None, error=None) -> None:
        try:
            step = self.steps.throw(error) if error is not None else self.steps.send(value)
        except StopIteration as stop:
            self.result, self.done = stop.value, True
            return
        except BaseException as e:
            self.error, self.done = e, True
            return
        if isinstance(step, Work):
            self._start(step)
        elif isinstance(step, Checkpoint):
            self.progress.update(step.fraction, step.text)
        else:
            self.error, self.done = TypeError(f"a job step must be a Checkpoint or a Work, not {step!r}"), True

    def tick(self) -> bool:
        if self.done:
            return False
        if self._thread is not None:
            lo, hi = self._work.span
            if self._thread.is_alive():
                self.progress.update(lo + (hi - lo) * self._latest[0])
                return True
            self._thread = None
            box = self._box
            if "error" in box:
                self._advance(error=box["error"])
            else:
                self.progress.update(hi)
                self._advance(box.get("result"))
        else:
            self._advance(None)
        return not self.done

    def cancel(self) -> None:
        """Stop the job: the running work stops at its next report, its result is dropped."""
        self.cancelled.set()
        self._thread = None
        if not self.done:
            self.steps.close()
            self.done = True
            self.error = Cancelled()

    def run(self):
        while self.tick():
            if self._thread is not None:
                self._thread.join(0.05)
        if self.error is not None:
            raise self.error
        return self.result


class _Silent:
    """The progress of a job nobody watches (a script's call of the job's steps)."""

    fraction, text = 0.0, ""

    def update(self, fraction: float, text: str | None = None) -> None:
        self.fraction = fraction
        if text is not None:
            self.text = text


def running_refusal(cls) -> bool:
    """For an operator's poll: False, with the reason shown on the greyed button, while a job runs."""
    current = Progress.current
    if current is None:
        return True
    cls.poll_message_set(f"{current.title} is running (Esc cancels it)")
    return False


class JobOperator:
    """Mixin of an operator that runs a job of ``Steps`` (see the module docstring).

    The operator defines ``job_title`` (the status bar's), ``job_steps(context)`` (the
    generator), ``job_finish(context, result)`` (store the result, return the report line) and
    ``cancelled_message``; ``job_check(context)`` may refuse with a UserError before anything
    starts. ``modal`` ticks the job on each timer event and swallows other events (the scene
    stays as the job sees it until it ends); Esc cancels: the generator is closed, so its
    ``finally`` and ``with`` blocks give back what it changed, and nothing is stored."""

    TICK = 0.05  # seconds between the modal operator's timer events
    job_title = "Phong job"
    cancelled_message = "cancelled"
    _steps = None
    _timer = None
    _progress = None

    def job_check(self, context) -> None:
        return None

    def job_steps(self, context):
        raise NotImplementedError

    def job_finish(self, context, result) -> str:
        raise NotImplementedError

    def _job_start(self, context, hint: str = "") -> None:
        self._progress = Progress(context, self.job_title, hint=hint)
        self._steps = Steps(self.job_steps(context), self._progress)

    def _job_finish(self, context):
        if self._steps.error is not None:
            raise self._steps.error
        return self.job_finish(context, self._steps.result)

    def execute(self, context):
        def run():
            self.job_check(context)
            self._job_start(context)
            with self._progress:
                try:
                    self._steps.run()
                except BaseException:
                    self._steps.cancel()
                    raise
                return self._job_finish(context)
        return execute_safely(self, run)

    def invoke(self, context, event):
        import bpy  # noqa: PLC0415 - this module is importable without Blender (tests)

        if bpy.app.background or context.window is None:
            return self.execute(context)
        if execute_safely(self, lambda: self.job_check(context)) != {"FINISHED"}:
            return {"CANCELLED"}
        self._job_start(context, hint="Esc cancels")
        self._progress.begin()
        wm = context.window_manager
        self._timer = wm.event_timer_add(self.TICK, window=context.window)
        wm.modal_handler_add(self)
        self._redraw(context)
        return {"RUNNING_MODAL"}

    def _job_end(self, context) -> None:
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        self._progress.end()
        self._redraw(context, final=True)

    # while the job runs, the regions that show its progress: the status bar, the panels (the 3D
    # View's sidebar, the Properties editor); every region of those areas once it ends. Tagging the
    # whole 3D View and Image Editor at each tick redrew the viewport 20 times a second for nothing
    # (Blender 3.4 under Xvfb, llvmpipe: 0.3-0.5 s a redraw on a loaded machine, most of a 64 x 36
    # Compare's 3 s in the UI)
    PROGRESS_REGIONS = {"VIEW_3D": {"UI"}, "PROPERTIES": {"WINDOW"}}

    @classmethod
    def _redraw(cls, context, final: bool = False) -> None:
        for area in context.screen.areas if context.screen else ():
            if area.type == "STATUSBAR" or (final and area.type in {"VIEW_3D", "PROPERTIES", "IMAGE_EDITOR"}):
                area.tag_redraw()
            elif area.type in cls.PROGRESS_REGIONS:
                for region in area.regions:
                    if region.type in cls.PROGRESS_REGIONS[area.type]:
                        region.tag_redraw()

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._steps.cancel()
            self._job_end(context)
            self.report({"WARNING"}, self.cancelled_message)
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"RUNNING_MODAL"}  # the scene stays as the job sees it until it ends
        try:
            running = self._steps.tick()
        except BaseException as e:  # noqa: BLE001 - Steps keeps errors; this is a bug in the driver
            self._steps.error = e
            running = False
        self._redraw(context)
        if running:
            return {"RUNNING_MODAL"}
        self._job_end(context)
        if isinstance(self._steps.error, Cancelled):
            return {"CANCELLED"}
        return execute_safely(self, lambda: self._job_finish(context))
