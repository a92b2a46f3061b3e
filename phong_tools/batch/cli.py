"""Batch comparison: render many .blend scenes with Blender and with the core, report the difference.

    python scripts/batch.py [PATHS...] --out DIR [options]              (bpy module as Blender)
    blender -b -P scripts/batch.py -- [PATHS...] --out DIR [options]    (a real Blender)
    python scripts/batch.py merge DIR... --out DIR                      (combine shard outputs)

PATHS are .blend files or folders searched recursively (default: blend_scenes/). Each file goes
through jobs.SceneJob (Blender in a worker process, then the core render and the comparison);
the report (report.py, html.py) goes into DIR:

    scenes/<name>/...  report.json  report.csv  index.html  speed_error.png

A scene that fails gets status "error" with its message; the batch goes on and exits with
status 1 at the end (2 for bad arguments).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import re
import math
import shutil
import signal
import stat
import sys
import threading
import time
from pathlib import Path

from phong_core import paths as kernel_paths
from phong_core.cli import prog  # the name --help shows (phong <command> or the script)
from phong_core.cli import EXIT_INTERRUPTED, EXIT_OUTPUT, EXIT_TERMINATED, Terminated, add_limit_options, \
    limits_from, on_sigterm_raise
from phong_core.limits import LimitError

from . import report as batch_report
from . import sandbox
from .jobs import ENGINES, ROOT, SHADINGS, SceneJob, _usage_error, assign_names, code_version, find_blends
from .workers import PerFileWorker, PersistentWorker
from .workers import gpu_backend as workers_gpu


# ----------------------------------------------------------------------------- real Blender
AGAINST = ("nodes", "native")


def _reexec_outside_blender() -> None:
    """Started as ``blender -b -P batch.py -- ...``: continue in the project's Python, with this
    Blender as the renderer (the core side needs numpy, OpenImageIO and colour-science)."""
    bpy = sys.modules.get("bpy")  # preloaded inside Blender; never import the module just to ask
    if bpy is None:
        return
    binary = getattr(bpy.app, "binary_path", "")
    if not binary:
        return  # the bpy module: we are the project's Python already
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    py = os.environ.get("PHONG_PYTHON") or str(ROOT / ".venv" / "bin" / "python")
    if not Path(py).exists():
        print(f"error: the project's Python {py} does not exist; run `make venv` or set PHONG_PYTHON", file=sys.stderr)
        os._exit(2)
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(py, [py, str(ROOT / "scripts" / "batch.py"), *argv, "--blender", binary])


# ----------------------------------------------------------------------------- CLI
def parse_args(argv):
    ap = argparse.ArgumentParser(prog=prog("scripts/batch.py"), description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="*", metavar="PATHS", help=".blend files or folders (default: blend_scenes/)")
    ap.add_argument("--out", required=True, help="output folder (created)")
    ap.add_argument("--engines", default="cycles", help="comma list of cycles, eevee (default cycles)")
    ap.add_argument("--shading", default="flat,gouraud,phong", help="comma list of flat, gouraud, phong (default all)")
    ap.add_argument("--against", default="nodes",
                    help="comma list: nodes (Blender renders the course's equation as a node setup: parity) and/or "
                         "native (Blender renders the file's own materials and lights: how far Phong is from Blender, "
                         "with the default mapping and with Phong parameters fitted to each material); default nodes")
    ap.add_argument("--native-as-is", action="store_true",
                    help="native renders as the file is saved (shadows, bounces, light radii, world light) instead of "
                         "the isolating configuration (direct light only, no shadows, radius 0, no world light)")
    ap.add_argument("--shadows", action="store_true",
                    help="with --against native: hard shadows on both sides of the native comparison (Blender's "
                         "isolating renders keep their shadow rays, from radius-0 lights; the core renders with "
                         "--shadows); the node-setup comparison stays without (the course's model has none)")
    ap.add_argument("--fit", choices=("opengl", "free"), default="opengl",
                    help="the fitted Phong parameters' ranges (--against native): opengl (default: Ka, Kd, Ks, Ke in "
                         "[0, 1], n in [0, 128], values a course's OpenGL program takes) or free (non-negative, n up "
                         "to 1e5). Either way a fit is kept only where it renders the scene closer to Blender than "
                         "the default mapping")
    ap.add_argument("--ladder", action="store_true",
                    help="what each approximation costs: per file and engine, Blender renders the file as saved, then "
                         "without camera effects, direct light only, without shadows, with point lights, without world "
                         "light, in the isolating configuration; the core renders fitted Phong, the default mapping, "
                         "Gouraud and flat; each rung against the previous and the file as saved (implies --against "
                         "native; docs/what-each-approximation-costs.md)")
    ap.add_argument("--ladder-samples", type=int, default=16, metavar="N",
                    help="the ladder's Blender rungs render at most N Cycles samples (EEVEE TAA samples) of the "
                         "file's own (default 16): the noise floor of each rung says what that leaves")
    ap.add_argument("--ladder-no-alone", action="store_true",
                    help="the ladder without its renders of each approximation removed alone from the file as saved "
                         "(the chain only: about a third fewer Blender renders; the order dependence is then not "
                         "measured)")
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--resolution", metavar="WxH", help="render every scene at this size")
    size.add_argument("--scale", type=float, metavar="S", help="scale each scene's own resolution (e.g. 0.5)")
    ap.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel Blender processes (default 1)")
    ap.add_argument("--shard", metavar="I/N", help="process only shard I of N (1 <= I <= N), split by sorted path")
    ap.add_argument("--resume", action="store_true", help="reuse results whose input, settings and code are unchanged")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds allowed for one file's Blender side")
    ap.add_argument("--retries", type=int, default=2, metavar="N",
                    help="rerun a file's Blender side up to N times when Blender crashes (killed by a signal; "
                         "EEVEE on a software GL driver occasionally does, mostly while starting); default 2")
    ap.add_argument("--blender", default=None, help="a Blender executable for the Blender side (default: the bpy module)")
    ap.add_argument("--allow-dir", action="append", default=[], metavar="DIR",
                    help="a folder (any path prefix, existing here or not) the .blend files may read from besides "
                         "the folder they were named in and Blender's own installation (libraries, images, caches, "
                         "Geometry Nodes import nodes); repeatable. Any other existing file a .blend reads is refused "
                         "(all of them listed at once); a file it names that does not exist is a note")
    ap.add_argument("--sandbox", choices=("auto", "on", "off"), default="auto",
                    help="run the Blender workers in a bubblewrap sandbox (read-only system and inputs, only --out "
                         "writable, no network): auto (default) when bubblewrap runs here, on (an error if not), off")
    ap.add_argument("--frame-camera", action="store_true",
                    help="a file whose scene has no active camera (refused by default, as Blender refuses to render "
                         "it) gets one in memory, never saved: a 50 mm perspective camera looking from Blender's "
                         "default camera direction at the visible objects' bounding box, fitting it in the view; the "
                         "file's notes say so, with the camera's name. A scene with an active camera is unchanged")
    ap.add_argument("--no-file-guard", action="store_true",
                    help="let files read outside their folder (the sandbox still hides everything else): for testing "
                         "the sandbox alone")
    ap.add_argument("--worker-per-file", action="store_true",
                    help="start a new Blender process for every file (default: --jobs persistent workers, each "
                         "handling file after file: Blender starts and EEVEE compiles its shaders once per worker)")
    ap.add_argument("--worker-files", type=int, default=25, metavar="K",
                    help="retire a persistent worker after K files, a fresh one takes over (default 25)")
    ap.add_argument("--worker-memory", type=float, default=6.0, metavar="GB",
                    help="retire a persistent worker whose resident memory passes this after a file (default 6 GB)")
    ap.add_argument("--gpu-backend", choices=("auto", "opengl", "vulkan"), default="auto",
                    help="the GPU backend of the Blender workers (EEVEE): auto (default) takes OpenGL where Vulkan's "
                         "only device is a CPU driver (lavapipe: EEVEE crashes on it) and Vulkan where a GPU driver "
                         "is present; a worker that crashes on Vulkan is retried on OpenGL, with a note")
    ap.add_argument("--shader-cache", default=None, metavar="DIR",
                    help="Mesa's shader cache kept between batches for the sandboxed workers (default: "
                         "phong-compare/mesa_shader_cache in the user's cache folder; off: start cold). EEVEE on a CPU "
                         "driver compiles its shaders several times slower without it")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--backend", choices=("numpy", "numba", "auto"), default="numpy",
                    help="the core's backend: numpy (the reference, default), numba (compiled loops, the same "
                         "images) or auto (numba where it can be imported)")
    add_limit_options(ap, memory=False)  # the core side's bounds on each extracted scene (phong_core.limits)
    args = ap.parse_args(argv)
    engines = [e.strip().lower() for e in args.engines.split(",") if e.strip()]
    shadings = [s.strip().lower() for s in args.shading.split(",") if s.strip()]
    bad = [e for e in engines if e not in ENGINES] + [s for s in shadings if s not in SHADINGS]
    if bad or not engines or not shadings:
        ap.error(f"unknown engine or shading {bad}; engines: {', '.join(ENGINES)}; shadings: {', '.join(SHADINGS)}")
    against = [a.strip().lower() for a in args.against.split(",") if a.strip()]
    if not against or any(a not in AGAINST for a in against):
        ap.error(f"--against {args.against!r}: a comma list of {', '.join(AGAINST)}")
    if args.ladder:
        if args.native_as_is:
            ap.error("--ladder starts from the file as saved and ends in the isolating configuration: "
                     "leave out --native-as-is")
        if args.ladder_samples < 1:
            ap.error("--ladder-samples must be at least 1")
        if "native" not in against:
            against.append("native")
    if len(set(engines)) != len(engines) or len(set(shadings)) != len(shadings) or len(set(against)) != len(against):
        ap.error("an engine, shading or --against value is given twice")
    if args.native_as_is and "native" not in against:
        ap.error("--native-as-is needs --against native")
    if args.shadows and ("native" not in against or args.native_as_is):
        ap.error("--shadows needs --against native in the isolating configuration (not --native-as-is)")
    if args.fit != "opengl" and "native" not in against:
        ap.error("--fit needs --against native")
    args.engine_list, args.shading_list, args.against_list = engines, shadings, against
    args.res = None
    if args.resolution:
        m = re.fullmatch(r"(\d+)[xX](\d+)", args.resolution.strip())
        if not m or not (0 < int(m.group(1)) <= 65536 and 0 < int(m.group(2)) <= 65536):
            ap.error(f"--resolution {args.resolution!r} is not WIDTHxHEIGHT")
        args.res = [int(m.group(1)), int(m.group(2))]
    if args.scale is not None and not (0 < args.scale <= 16):
        ap.error(f"--scale {args.scale} must be in (0, 16]")
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    for d in args.allow_dir:
        if not d.strip() or "\0" in d:
            ap.error(f"--allow-dir {d!r}: not a path")
    args.allow_dir = [kernel_paths.folder(d) for d in args.allow_dir]  # any path prefix, there or not
    if args.worker_files < 1:
        ap.error("--worker-files must be at least 1")
    if not (args.worker_memory > 0 and args.worker_memory != float("inf")):
        ap.error(f"--worker-memory {args.worker_memory} must be a positive number of GB")
    if args.retries < 0:
        ap.error("--retries must be 0 or more")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        ap.error(f"--timeout {args.timeout} must be a positive number of seconds")
    if os.path.lexists(args.out) and not Path(args.out).is_dir():
        ap.error(f"--out {args.out!r} exists and is not a folder")
    args.limits = limits_from(args)
    args.stop = threading.Event()  # set when the batch is interrupted: jobs retry no more
    if args.res and args.res[0] * args.res[1] > args.limits.samples:
        ap.error(f"--resolution: {LimitError(f'{args.res[0]}x{args.res[1]} pixels', args.res[0] * args.res[1], 'samples', args.limits)}")
    args.shard_i, args.shard_n = 1, 1
    if args.shard:
        m = re.fullmatch(r"(\d+)/(\d+)", args.shard.strip())
        if not m or not (1 <= int(m.group(1)) <= int(m.group(2))):
            ap.error(f"--shard {args.shard!r} must be I/N with 1 <= I <= N")
        args.shard_i, args.shard_n = int(m.group(1)), int(m.group(2))
    if args.blender and not shutil.which(args.blender) and not Path(args.blender).exists():
        ap.error(f"--blender {args.blender!r} not found")
    return args


def settings_of(args) -> dict:
    doc = {"engines": args.engine_list, "shadings": args.shading_list, "resolution": args.res, "scale": args.scale,
           "blender": "module" if not args.blender else Path(args.blender).name}
    if args.against_list != ["nodes"]:  # (the default leaves the settings, and so --resume keys, as they were)
        doc.update(against=args.against_list, native_as_is=bool(args.native_as_is))
        if "native" in args.against_list:
            doc["fit"] = args.fit
        if getattr(args, "shadows", False):  # (only when set: the --resume keys of other batches stay)
            doc["native_shadows"] = True
    if getattr(args, "ladder", False):
        doc.update(ladder=True, ladder_samples=args.ladder_samples)
        if getattr(args, "ladder_no_alone", False):  # (only when set: the --resume keys of other batches stay)
            doc["ladder_alone"] = False
    if getattr(args, "frame_camera", False):  # (only when set: the --resume keys of other batches stay)
        doc["frame_camera"] = True
    if getattr(args, "backend", "numpy") != "numpy":  # the same images, other core timings
        doc.update(backend=args.backend)
    return doc


def shader_cache_dir(option: str | None) -> Path | None:
    """The shader cache kept between batches (None: --shader-cache off). The sandboxed workers
    write only inside --out (their XDG_CACHE_HOME is --out/worker-cache), so Mesa's shader cache
    starts empty in every new output folder and EEVEE compiles every shader again on the CPU
    (llvmpipe): measured on 04_lights.blend at 96x54, the first EEVEE render took 26.1 s with an
    empty cache and 4.5 s with a warm one. The batch copies this folder in before the workers start
    and what they added back after they stop."""
    if option == "off":
        return None
    if option:
        return Path(option)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "phong-compare" / "mesa_shader_cache"


def copy_shader_cache(src: Path, dst: Path) -> None:
    """Copy the shader cache ``src`` over ``dst`` (regular files only; a cache that cannot be
    copied is no error: the workers then compile their shaders again)."""
    if src.is_symlink() or not src.is_dir():
        return
    try:
        for path in src.rglob("*"):
            if path.is_symlink() or not path.is_file():
                continue
            target = dst / path.relative_to(src)
            target.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            tmp = target.with_name(f".{target.name}.{os.getpid()}")
            shutil.copyfile(path, tmp)
            os.replace(tmp, target)
    except OSError:
        pass


def clean_stale(scenes_dir: Path) -> None:
    """Remove temporary scene folders left by a batch that was killed (its pid is gone).
    Never through a symbolic link: neither a linked ``scenes`` folder nor a linked entry."""
    if scenes_dir.is_symlink() or not scenes_dir.is_dir():
        return
    for d in scenes_dir.iterdir():
        m = re.fullmatch(r"\.(.+)\.(\d+)\.[^.]+|\.(.+)\.old-(\d+)-\d+", d.name)
        if not (m and stat.S_ISDIR(os.lstat(d).st_mode)):
            continue
        pid = int(m.group(2) or m.group(4))
        try:
            os.kill(pid, 0)
            alive = pid != os.getpid()
        except ProcessLookupError:
            alive = False
        except PermissionError:
            alive = True
        if not alive:
            shutil.rmtree(d, ignore_errors=True)


def _warm_compare() -> None:
    """The comparison's compiled loops made ready while the workers start (compare.warm_up); a
    failure here is left to the first real comparison to report."""
    try:
        from phong_core import compare  # noqa: PLC0415

        compare.warm_up()
    except Exception:  # noqa: BLE001, S110 - only a head start: the comparison itself says what fails
        pass


def run_batch(argv) -> int:
    args = parse_args(argv)

    paths = args.paths or [str(ROOT / "blend_scenes")]
    blends = find_blends(paths)
    if not blends:
        return _usage_error(f"no .blend files in {', '.join(paths)}")
    names = assign_names(blends)
    ordered = sorted(blends, key=lambda q: str(q.resolve()))
    mine = [b for k, b in enumerate(ordered) if k % args.shard_n == args.shard_i - 1]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    clean_stale(out / "scenes")
    code = code_version()
    settings = settings_of(args)
    jobs = [SceneJob(b, names[b], args, settings, code) for b in mine]
    results: dict[str, dict] = {}
    bar = None
    if not args.no_progress:
        from tqdm import tqdm  # noqa: PLC0415

        bar = tqdm(total=len(jobs), desc="scenes", unit="scene", file=sys.stderr, dynamic_ncols=True)
    lock = threading.Lock()
    local = threading.local()  # each job slot (thread) has its own worker
    workers = []
    try:
        # read-only: the folders the user named the files in and --allow-dir, and each .blend
        # where it leads (a linked .blend: that file alone, never its folder)
        named = {kernel_paths.folder(os.path.dirname(os.path.abspath(b))) for b in mine}
        linked = {kernel_paths.opened(b) for b in mine} - {None}
        prefix = sandbox.prefix(args.sandbox, named | set(args.allow_dir)
                                | {t for t in linked if not kernel_paths.within(t, named)},
                                out, out / "worker-cache", ROOT)
    except RuntimeError as e:
        return _usage_error(str(e))
    shader_cache = None if prefix is None else shader_cache_dir(args.shader_cache)
    if shader_cache is not None:
        copy_shader_cache(shader_cache, out / "worker-cache" / "mesa_shader_cache")

    def worker():
        w = getattr(local, "worker", None)
        if w is None:
            if args.worker_per_file:
                w = PerFileWorker(args.blender, args.timeout, prefix, backend=args.gpu_backend)
            else:
                w = PersistentWorker(args.blender, args.timeout, args.worker_files, int(args.worker_memory * 2 ** 30),
                                     prefix, backend=args.gpu_backend)
            local.worker = w
            with lock:
                workers.append(w)
        return w

    def one(job: SceneJob):
        try:
            doc = job.run(worker())
        except Exception as e:  # noqa: BLE001 - a scene never takes the batch down
            doc = job._error(f"{type(e).__name__}: {e}", None, time.perf_counter())
        with lock:
            results[job.name] = doc
            if bar is not None:
                tag = "resumed" if doc.get("resumed") else doc["status"]
                bar.set_postfix_str(f"{job.name}: {tag}")
                bar.update(1)
        return doc

    t0 = time.perf_counter()
    previous = on_sigterm_raise()
    threading.Thread(target=_warm_compare, name="warm-compare", daemon=True).start()
    ex = cf.ThreadPoolExecutor(max_workers=args.jobs)
    # a file's comparisons side by side (jobs.fan_out), as many at once as there are job slots:
    # the last, largest file of a batch then uses the slots the others have left
    args.compare_pool = cf.ThreadPoolExecutor(max_workers=args.jobs, thread_name_prefix="compare") \
        if args.jobs > 1 else None
    try:
        for f in cf.as_completed([ex.submit(one, job) for job in jobs]):
            f.result()
    except (KeyboardInterrupt, Terminated):
        # stop at once: no new file, the running ones' workers killed (their jobs then remove their
        # temporary folders); what finished is kept (--resume reuses it)
        args.stop.set()
        ex.shutdown(wait=False, cancel_futures=True)
        for w in list(workers):
            w.kill()
        ex.shutdown(wait=True)
        if bar is not None:
            bar.close()
        print(f"note: {sum(1 for d in results.values() if d.get('status') == 'ok')} of {len(jobs)} files were done "
              "and are kept: rerun with --resume to finish", file=sys.stderr)
        raise
    finally:
        ex.shutdown(wait=True)
        if args.compare_pool is not None:
            args.compare_pool.shutdown(wait=True)
        for w in workers:
            w.close()
        if shader_cache is not None:  # what the workers compiled, for the next batch
            copy_shader_cache(out / "worker-cache" / "mesa_shader_cache", shader_cache)
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if bar is not None:
        bar.close()
    report = batch_report.build_report([results[j.name] for j in jobs], settings, code,
                                       shard=f"{args.shard_i}/{args.shard_n}", seconds=time.perf_counter() - t0)
    report["workers"] = {"mode": "per-file" if args.worker_per_file else "persistent", "slots": args.jobs,
                         "started": sum(w.started for w in workers),
                         "sandbox": sandbox.status(args.sandbox),
                         "gpu_backend": workers_gpu.choose(args.gpu_backend)[1],
                         "file_guard": "off (--no-file-guard)" if args.no_file_guard else "on"}
    return _write_report(out, report)


def _write_report(out: Path, report: dict) -> int:
    """Write the report files of a report held in memory (scenes and all)."""
    header = {k: v for k, v in report.items() if k != "scenes"}
    return _stream_report(out, header, lambda: iter(sorted(report["scenes"], key=lambda sc: sc["scene"])))


def _stream_report(out: Path, header: dict, scenes) -> int:
    """Write the report files scene by scene (report.ReportWriter); 1 if a scene failed, 3 (one
    line) if the files cannot be written."""
    try:
        with batch_report.ReportWriter(out, header) as writer:
            for scene in scenes():
                writer.add(scene)
    except OSError as e:  # a full disk (ENOSPC), a read-only folder
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        print(f"error: cannot write the report in {out}:{where} {e.strerror or e}", file=sys.stderr)
        return EXIT_OUTPUT
    print(batch_report.summary(writer, out))
    return 1 if writer.errors else 0


def run_merge(argv) -> int:
    ap = argparse.ArgumentParser(prog=prog("scripts/batch.py merge"), description="Combine shard outputs into one report.")
    ap.add_argument("dirs", nargs="+", metavar="DIR")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    if os.path.lexists(out) and not out.is_dir():
        return _usage_error(f"--out {args.out!r} exists and is not a folder")
    previous = on_sigterm_raise()  # SIGTERM while copying: the temporary folder is removed
    try:
        clean_stale(out / "scenes")
        header, scenes = batch_report.merge([Path(d) for d in args.dirs], out)
        return _stream_report(out, header, scenes)
    except ValueError as e:
        return _usage_error(str(e))
    except OSError as e:
        return _usage_error(str(e))
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def main(argv=None) -> int:
    _reexec_outside_blender()
    from phong_core.memory import retain_freed_memory  # noqa: PLC0415

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "merge":  # no render: glibc's default heap, which a merge of many
            return run_merge(argv[1:])  # shards' scenes would fragment otherwise (tests/batch/test_merge_memory.py)
        retain_freed_memory()  # the core renders here: reuse big freed arrays (phong_core/memory.py)
        return run_batch(argv)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print("error: terminated by SIGTERM", file=sys.stderr)
        return EXIT_TERMINATED


if __name__ == "__main__":
    raise SystemExit(main())
