"""One scene of the batch: the Blender side in a worker process, then the core and the comparison.

``SceneJob.run`` takes one .blend through the comparison. The Blender half runs in its own
process (scripts/blender_worker.py -> phong_compare.pipeline.run_task: open with scripts
disabled, extract the core scene, build the Phong node setup, deterministic renders, surface
ids), so a crash or a leak in one file cannot take the batch down; it is retried when Blender
dies of a signal. This process then renders the core image of every run and compares both in
CIE Lab / CIEDE2000 (phong_core.compare). Outputs, under ``--out``:

    scenes/<name>/scene.json, scene.npz, worker.json, result.json
    scenes/<name>/<engine>-<shading>/core.exr blender.exr core.png blender.png heat.png

Every file is written under a temporary name and renamed; a scene's folder is swapped in whole
when the scene is done, so an interrupted batch leaves complete results only, and ``--resume``
reuses every result whose key (the .blend's SHA-256, the settings, the code version) still
matches. A scene that fails gets status "error" with its message.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

from phong_core import paths
from phong_core.files import write_text

from . import native
from . import features as features_mod
from .comparing import fan_out, far_from_origin, same_surface, save_heat
from . import workers as workers_mod
from .workers import PerFileWorker

ROOT = Path(__file__).resolve().parents[2]
ENGINES = ("cycles", "eevee")
SHADINGS = ("flat", "gouraud", "phong")
CODE_FILES = ("phong_core", "addon/phong_compare", "phong_tools/batch", "scripts/blender_worker.py")


# ----------------------------------------------------------------------------- helpers
def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def safe_name(text: str) -> str:
    """A file-system-safe name: letters, digits, '.', '_', '-'; never '.', '..' or hidden."""
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._-") or "scene"
    return s[:80]


def find_blends(paths: list[str]) -> list[Path]:
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found += sorted(q for q in p.rglob("*.blend") if q.is_file())
        elif p.is_file():
            if p.suffix.lower() != ".blend":
                raise SystemExit(_usage_error(f"{p} is not a .blend file"))
            found.append(p)
        else:
            raise SystemExit(_usage_error(f"{p} does not exist"))
    seen, out = set(), []
    for p in found:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            out.append(p)
    return out


def _usage_error(msg: str) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return 2


def assign_names(blends: list[Path]) -> dict[Path, str]:
    """Unique safe names from file stems, disambiguated in sorted-path order (shard-stable)."""
    names, used = {}, set()
    for p in sorted(blends, key=lambda q: str(q.resolve())):
        base = safe_name(p.stem)
        name, k = base, 2
        while name.lower() in used:
            name, k = f"{base}-{k}", k + 1
        used.add(name.lower())
        names[p] = name
    return names


def sha256_file(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def code_version() -> str:
    h = hashlib.sha256()
    for rel in CODE_FILES:
        p = ROOT / rel
        files = sorted(p.rglob("*.py")) if p.is_dir() else [p]
        for f in files:
            if f.is_file():
                h.update(str(f.relative_to(ROOT)).encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def inside(base: Path, target: Path) -> Path:
    """``target`` resolved, refusing anything outside ``base`` (names cannot escape --out)."""
    b, t = base.resolve(), target.resolve()
    if t != b and b not in t.parents:
        raise ValueError(f"{target} is outside {base}")
    return t


def hidden_outside(worker: dict) -> list[str]:
    """The files a sandboxed worker found missing that exist here outside the folders it allowed
    (the sandbox hid them: refused as the guard refuses them outside a sandbox)."""
    folders = worker.get("allowed")
    if not isinstance(folders, list):
        return []  # the guard was off
    out, seen = [], set()
    for m in worker.get("missing") or []:
        out += paths.outside(m["owner"], m["path"], folders, seen)
    return out


# ----------------------------------------------------------------------------- one scene
class SceneJob:
    def __init__(self, blend: Path, name: str, args, settings: dict, code: str):
        self.blend, self.name, self.args, self.settings, self.code = blend, name, args, settings, code
        self.out = Path(args.out)
        self.dir = inside(self.out, self.out / "scenes" / name)

    def key(self) -> str:
        h = hashlib.sha256()
        h.update(sha256_file(self.blend).encode())
        h.update(json.dumps(self.settings, sort_keys=True).encode())
        h.update(self.code.encode())
        return h.hexdigest()

    def cached(self, key: str) -> dict | None:
        p = self.dir / "result.json"
        if not p.exists():
            return None
        try:
            doc = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError):
            return None
        if doc.get("key") != key or doc.get("status") != "ok":
            return None
        # the files the scene reads (libraries, images, imported files) must be unchanged too
        # (a folder by its listing; a file it named that was missing, None, must still be missing)
        deps = doc.get("dependencies") or {}
        if not isinstance(deps, dict):
            return None
        for path, digest in deps.items():
            try:
                if paths.digest(path) != digest:
                    return None
            except OSError:
                return None
        return doc

    def run(self, worker=None) -> dict:
        """Take the file through the comparison with ``worker`` (workers.PersistentWorker or
        PerFileWorker; a new PerFileWorker when None)."""
        self.worker = worker or PerFileWorker(self.args.blender, self.args.timeout)
        t_start = time.perf_counter()
        try:
            key = self.key()
        except OSError as e:
            return self._error(f"cannot read {self.blend}: {e.strerror or e}", None, t_start)
        if self.args.resume:
            hit = self.cached(key)
            if hit is not None:
                hit["resumed"] = True
                return hit
        (self.out / "scenes").mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{self.name}.{os.getpid()}.", dir=self.out / "scenes"))
        tmp.chmod(0o777 & ~_UMASK)  # mkdtemp makes 0700: a finished scene folder gets the umask's mode
        try:
            doc = self._run_in(tmp, key, t_start)
            write_text(tmp / "result.json", json.dumps(doc, indent=1))
            self._swap_in(tmp)
            return doc
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)

    def _swap_in(self, tmp: Path) -> None:
        old = None
        if self.dir.exists():
            old = self.dir.with_name(f".{self.name}.old-{os.getpid()}-{threading.get_ident()}")
            os.replace(self.dir, old)
        os.replace(tmp, self.dir)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def _error(self, msg, key, t_start, extra=None) -> dict:
        doc = {"scene": self.name, "blend": str(self.blend), "status": "error", "error": paths.printable(msg), "key": key,
               "runs": [], "seconds": time.perf_counter() - t_start}
        doc.update(extra or {})
        return doc

    def _run_in(self, tmp: Path, key: str, t_start: float) -> dict:
        # Blender opens the file where a link leads; it may read from the folder the user named
        task = {"blend": paths.opened(self.blend), "named": os.path.abspath(self.blend), "out": str(tmp), "engines": self.settings["engines"],
                "shadings": self.settings["shadings"], "resolution": self.settings["resolution"],
                "scale": self.settings["scale"], "against": self.settings.get("against", ["nodes"]),
                "native_as_is": self.settings.get("native_as_is", False),
                "native_shadows": self.settings.get("native_shadows", False),
                "fit": self.settings.get("fit", "opengl"),
                "ladder": bool(self.settings.get("ladder")), "ladder_samples": self.settings.get("ladder_samples"),
                "ladder_alone": self.settings.get("ladder_alone", True),
                "fit_cache": str((self.out / "fit-cache").resolve()),
                "guard": not getattr(self.args, "no_file_guard", False),
                "allow_dirs": list(getattr(self.args, "allow_dir", [])),
                "frame_camera": bool(self.settings.get("frame_camera"))}
        task_path = tmp / "task.json"
        task_path.write_text(json.dumps(task))
        wj = tmp / "worker.json"
        crashes, start_seconds, backend_notes = [], 0.0, []
        stop = getattr(self.args, "stop", None)
        for attempt in range(1 + self.args.retries):
            if stop is not None and stop.is_set():
                return self._error("the batch was interrupted", key, t_start)
            outcome = self.worker.run(task_path)
            start_seconds += outcome.start_seconds
            if outcome.timed_out:
                return self._error(f"the Blender side took longer than {self.args.timeout} s", key, t_start)
            if outcome.written:
                break
            crashes.append(f"Blender exited with status {outcome.returncode} before finishing"
                           + (f": {outcome.tail}" if outcome.tail else ""))
            if not workers_mod.crashed(outcome.returncode):
                break  # a clean exit without a result is not a crash worth retrying
            fall_back = getattr(self.worker, "fall_back_to_opengl", None)
            if fall_back is not None and fall_back():  # a crash on Vulkan: the next attempt runs on OpenGL
                backend_notes.append(f"Blender crashed on the Vulkan GPU backend ({crashes[-1].split(':')[0]}): "
                                     "retried on OpenGL")
            for d in tmp.iterdir():  # a crash (a signal, e.g. in EEVEE's GL driver): start over
                if d.is_dir():
                    shutil.rmtree(d, ignore_errors=True)
        if not wj.exists():
            return self._error(crashes[-1] + (f" ({len(crashes)} attempts)" if len(crashes) > 1 else ""),
                               key, t_start, {"crashes": crashes, "gpu_backend_notes": backend_notes})
        worker = json.loads(wj.read_text())
        worker["start_seconds"] = start_seconds
        if crashes:
            worker["crashes"] = crashes
        worker["gpu_backend"] = getattr(self.worker, "backend_reason", None)
        worker["gpu_backend_notes"] = backend_notes
        if not worker.get("ok"):
            return self._error(worker.get("error") or "the Blender side failed", key, t_start)
        refused = hidden_outside(worker)
        if refused:
            return self._error(paths.refused_message(str(self.blend), refused, worker["allowed"][:1 + len(
                getattr(self.args, "allow_dir", []))]), key, t_start)
        from phong_core.fields import SceneError  # noqa: PLC0415
        from phong_core.limits import LimitError  # noqa: PLC0415

        try:
            return self._compare(tmp, worker, key, t_start)
        except (SceneError, LimitError) as e:  # a bound of the core side (phong_core.limits): the file's error
            return self._error(str(e), key, t_start)

    def _compare(self, tmp: Path, worker: dict, key: str, t_start: float) -> dict:
        import numpy as np  # noqa: PLC0415

        from phong_core import compare, load_scene  # noqa: PLC0415
        from phong_core.imageio import write_exr, write_png  # noqa: PLC0415
        from phong_core.render import Renderer  # noqa: PLC0415

        from phong_core import limits as limits_mod  # noqa: PLC0415

        bounds = getattr(self.args, "limits", None) or limits_mod.DEFAULTS
        scene = load_scene(tmp / "scene.json", bounds)  # the batch's --max-* bounds
        # the render's estimated peak memory against what the machine has, before allocating it
        limits_mod.check_render(scene.triangle_count, sum(m.positions.shape[0] for m in scene.meshes),
                                scene.render.width, scene.render.height, 1, bounds)
        from phong_core import texture as texture_mod  # noqa: PLC0415

        backend = getattr(self.args, "backend", "numpy")
        renderers = {"cycles": Renderer(scene, backend)}
        if texture_mod.gpu_decoded(scene):
            # EEVEE's per-pixel shader decodes sRGB texels before filtering (texture.for_engine);
            # the Gouraud and flat setups read textures in Geometry Nodes, as Cycles does
            renderers["eevee"] = Renderer(texture_mod.for_engine(scene, "eevee"), backend)

        def variant(engine, shading):
            return "eevee" if engine == "eevee" and shading == "phong" and "eevee" in renderers else "cycles"

        core_cache: dict[tuple, tuple] = {}
        core_surface: dict = {}
        backend = getattr(self.args, "backend", "numpy")
        for w in worker["runs"]:  # the core renders first, one per shading mode (one renderer, in order)
            shading = w["shading"]
            ck = (variant(w["engine"], shading), shading)  # not ``key``: that is the scene's result key
            if w.get("ok") and ck not in core_cache:
                renderer = renderers[ck[0]]
                res = renderer.render(shading=shading, backend=backend)
                # core_seconds: the render and the renderer's set-up, as one core process spends them
                core_cache[ck] = (res.rgba, renderer.setup_seconds + res.seconds,
                                  {**res.stats, "setup_seconds": renderer.setup_seconds})
                core_surface[ck] = res.surface

        def one_run(w):
            """(entry, error or None) of one node-setup run: its comparison and images."""
            engine, shading = w["engine"], w["shading"]
            entry = {"engine": engine, "shading": shading, "against": "nodes", "status": "ok", "error": None}
            run_dir = tmp / f"{engine}-{shading}"
            run_dir.mkdir(exist_ok=True)
            if not w.get("ok"):
                entry.update(status="error", error=w.get("error"))
                return entry, f"{engine}/{shading}: {w.get('error')}"
            ck = (variant(engine, shading), shading)
            core, core_s, stats = core_cache[ck]
            blender = blender_image(run_dir, scene.color_space)
            if blender.shape[2] == 3:
                blender = np.concatenate([blender, np.ones_like(blender[..., :1])], axis=2)
            same = same_surface(tmp, worker, engine, core_surface[ck])
            if blender.shape != core.shape:
                entry.update(status="error", error=f"image sizes differ: Blender {blender.shape[1]}x{blender.shape[0]}, "
                                                    f"core {core.shape[1]}x{core.shape[0]}")
                return entry, f"{engine}/{shading}: {entry['error']}"
            t_compare = time.perf_counter()
            cmp = compare.compare(core, blender, scene.color_space, same_surface=same)
            write_exr(run_dir / "core.exr", core, scene.color_space)
            write_png(run_dir / "core.png", core, scene.color_space)
            # Blender's film is transparent (premultiplied, black where empty): show it over the
            # scene's background like the core image, so flipping between them compares shading
            bg = np.asarray(scene.background, dtype=np.float32)
            shown = blender[..., :3] + (1.0 - blender[..., 3:4]) * bg
            write_png(run_dir / "blender.png", shown, scene.color_space)
            vmax = compare.write_heatmap(run_dir / "heat.png", cmp.heat, marks=cmp.visibility)
            save_heat(run_dir / "heat.npz", cmp)
            s = cmp.summary()
            entry.update(
                core_seconds=core_s, blender_seconds=w["blender_seconds"],
                delta_e2000=s["delta_e2000"], above_jnd=s["above_jnd"], delta_e_itp=s["delta_e_itp"],
                coverage_mismatch=s["coverage_mismatch"], coverage_mismatch_pixels=s["coverage_mismatch_pixels"],
                visibility_mismatch=s["visibility_mismatch"], visibility_mismatch_pixels=s["visibility_mismatch_pixels"],
                delta_e2000_all=s["delta_e2000_all"], above_jnd_all=s["above_jnd_all"],
                pixels_compared=s["pixels_compared"], oiio=s["oiio"], max_abs_linear=s["max_abs_linear"],
                heat_scale=vmax, core_stats=stats, build_seconds=w.get("build_seconds", 0.0),
                compare_seconds=time.perf_counter() - t_compare,
                images={k: f"scenes/{self.name}/{engine}-{shading}/{k}.png" for k in ("core", "blender", "heat")},
            )
            entry["features"] = features_mod.run_features(tmp, worker, engine, "nodes")
            reason = features_mod.not_comparable(entry["features"], blender, core, len(scene.lights), "nodes",
                                                 pixels_compared=s["pixels_compared"])
            if reason:
                entry["not_comparable"] = reason
            return entry, None

        # the runs' comparisons side by side where the batch has a pool for them (compare_pool): a
        # file compared while the other slots are idle (the batch's last, largest file) uses them
        pool = getattr(self.args, "compare_pool", None)
        done = fan_out(pool, one_run, worker["runs"])
        runs = [entry for entry, _ in done]
        errors = [err for _, err in done if err]
        gap = None
        if worker.get("native"):
            native_runs, gap = native.compare_runs(tmp, worker, self.name, self.settings["shadings"], bounds,
                                                  backend=backend, pool=pool)
            runs += native_runs
            errors += [f"{r['engine']}/{r['shading']}/native: {r['error']}" for r in native_runs if r["status"] != "ok"]
        ladder_doc, ladder_seconds = None, 0.0
        if worker.get("ladder"):
            from . import ladder as ladder_mod  # noqa: PLC0415

            t_ladder = time.perf_counter()
            try:
                ladder_doc = ladder_mod.compare_ladder(tmp, worker, self.name, bounds,
                                                       backend=getattr(self.args, "backend", "numpy"),
                                                       native_runs=[r for r in runs if r.get("against") == "native"])
            except Exception as e:  # noqa: BLE001 - the scene's runs stand without its ladder
                ladder_doc = {eng: {"status": "error", "error": f"the ladder's comparison failed: {type(e).__name__}: {e}"}
                              for eng in worker["ladder"].get("engines", {})}
            errors += [f"{eng}/ladder: {d['error']}" for eng, d in ladder_doc.items() if d["status"] != "ok"]
            ladder_seconds = (worker.get("timings") or {}).get("ladder", 0.0) + time.perf_counter() - t_ladder
        doc = {"scene": self.name, "blend": str(self.blend), "status": "ok" if not errors else "error",
               "error": paths.printable("; ".join(errors)) if errors else None, "key": key, "runs": runs,
               "blender_version": worker.get("blender_version"), "color_space": worker.get("color_space"),
               "skipped": worker.get("skipped", []), "features": worker.get("features", []), "width": worker.get("width"), "height": worker.get("height"),
               "triangles": worker.get("triangles"), "lights": worker.get("lights"),
               "worker_crashes_retried": len(worker.get("crashes", [])),
               "gpu_backend": worker.get("gpu_backend"), "gpu_backend_notes": worker.get("gpu_backend_notes", []),
               "far_from_origin": far_from_origin(scene),
               "dependencies": worker.get("dependencies") or {}, "localized": worker.get("localized") or [],
               "missing_files": worker.get("missing_files") or [],
               "seconds": time.perf_counter() - t_start}
        doc["time_split"] = time_split(runs, worker)
        if ladder_doc is not None:  # the scene's, not a run's: Blender's rungs, the core's, their comparisons
            doc["time_split"]["ladder"] = ladder_seconds
        if worker.get("native"):
            doc["native_config"] = worker["native"]["config"]
        if gap is not None:
            doc["native_engine_gap"] = gap
        if ladder_doc is not None:
            doc["ladder"] = ladder_doc
        return doc


def blender_image(run_dir: Path, color_space: str):
    """The Blender image of a run: ``blender.npz`` (one render gave every mode: the worker saved
    each mode's image; written here as ``blender.exr``, the run's output) or ``blender.exr``."""
    import numpy as np  # noqa: PLC0415

    from phong_core.imageio import read_image, write_exr  # noqa: PLC0415

    npz = run_dir / "blender.npz"
    if not npz.exists():
        return read_image(run_dir / "blender.exr")
    with np.load(npz) as f:
        rgba = f["rgba"]
    write_exr(run_dir / "blender.exr", rgba, color_space)
    npz.unlink()
    return rgba


SPLIT = ("blender_start", "file_open", "extraction", "node_build", "blender_render", "surface_ids", "fit",
         "core_render", "comparison")


def time_split(runs: list[dict], worker: dict) -> dict:
    """Where the time of one file went (seconds), into each run's ``time_split`` and the sum for
    the scene: Blender's start (charged to the file that waited for it), file open, extraction,
    node build, Blender render, surface ids, the fit (native), core render (with its set-up) and
    the comparison (statistics and images). What a file pays once (start, open, extraction,
    surface ids) and what runs share (a core render or node setup serving several runs) is
    divided equally among them, so the runs' parts add up to the scene's."""
    ok = [r for r in runs if r.get("status") == "ok"]
    t = worker.get("timings") or {}
    shared = {"blender_start": worker.get("start_seconds", 0.0), "file_open": t.get("file_open", 0.0),
              "extraction": t.get("extraction", 0.0), "surface_ids": t.get("surface_ids", 0.0)}
    core_users: dict = {}
    for r in ok:
        core_users.setdefault((r.get("against", "nodes"), r["shading"]), []).append(r)
    native = (worker.get("native") or {}).get("engines", {})
    native_runs: dict = {}
    for r in ok:
        if r.get("against") == "native":
            native_runs.setdefault(r["engine"], []).append(r)
    total = dict.fromkeys(SPLIT, 0.0)
    for r in ok:
        n_core = len(core_users[(r.get("against", "nodes"), r["shading"])])
        part = {k: v / len(ok) for k, v in shared.items()}
        if r.get("against") == "native":
            e, share = native.get(r["engine"], {}), len(native_runs[r["engine"]])
            part["blender_render"] = (e.get("blender_seconds", 0.0) + e.get("floor_seconds", 0.0)) / share
            part["fit"] = e.get("fit_seconds", 0.0) / share
            part["node_build"] = 0.0
            fitted = (r.get("fitted") or {}).get("core_seconds", 0.0)
            part["core_render"] = r.get("core_seconds", 0.0) / n_core + fitted
        else:
            part.update(blender_render=r.get("blender_seconds", 0.0), node_build=r.get("build_seconds", 0.0), fit=0.0,
                        core_render=r.get("core_seconds", 0.0) / n_core)
        part["comparison"] = r.get("compare_seconds", 0.0)
        r["time_split"] = {k: part[k] for k in SPLIT}
        for k in SPLIT:
            total[k] += part[k]
    return total
