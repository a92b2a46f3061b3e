"""Command line: ``python -m phong_core render SCENE -o OUT.exr|OUT.png [options]``.

Exit codes: 0 success, 2 bad input (invalid scene, bad option, a resource limit), 3 output
cannot be written, 1 unexpected internal error, 130 interrupted (SIGINT, Ctrl-C), 143
terminated (SIGTERM). Every failure prints one line starting with "error:" and leaves no output
file behind (images are written to a temporary name and renamed when complete; SIGTERM is
turned into an exception, so the temporary file is removed then too).
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import warnings
from pathlib import Path

from . import __version__
from .scene import (FLAT_CONVENTIONS, INTERPOLATIONS, PRECISIONS, SHADING_MODES, SPECULAR_MODELS, VIEWERS,
                    ZERO_SHININESS)

EXIT_BAD_INPUT = 2
EXIT_OUTPUT = 3
EXIT_INTERNAL = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it
EXIT_TERMINATED = 143  # 128 + SIGTERM

DESCRIPTION = """\
Render a phong-scene file (JSON + .npz, see docs/scene-format.md) with the course's Phong
illumination model: I = Ke + Ia*Ka + sum over lights of att*spot*(Ia_l*Ka + Id_l*Kd*max(N.L,0)
+ Is_l*Ks*max(R.V,0)^n). Options override the scene's own settings."""


def _resolution(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT (for example 640x360)")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= 65536 and 1 <= h <= 65536):
        raise argparse.ArgumentTypeError(f"{w}x{h} must be between 1x1 and 65536x65536")
    return w, h


def _spp(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    r = int(n ** 0.5 + 0.5) if n > 0 else 0
    if n < 1 or r * r != n or n > 256:
        raise argparse.ArgumentTypeError(f"{n} must be a perfect square from 1 to 256 (1, 4, 9, 16, ...)")
    return n


def _limit(text: str) -> int:
    from .limits import parse_count  # noqa: PLC0415

    try:
        return parse_count(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_limit_options(p: argparse.ArgumentParser, memory: bool = True) -> None:
    """The resource bounds (phong_core.limits) as options; also used by scripts/batch.py."""
    from .limits import DEFAULTS, OPTIONS, size_text  # noqa: PLC0415

    g = p.add_argument_group("resource limits", "what a scene may ask for; each is refused before allocation "
                                                "(docs/robustness.md). Counts take 4000000, 1e7 or 2G")
    helps = {"array_bytes": "decompressed .npz arrays in bytes, an array counted once per mesh that uses it",
             "triangles": "triangles of all meshes", "vertices": "vertices of all meshes",
             "meshes": "entries of the scene's 'meshes' list",
             "samples": "image pixels times samples per pixel",
             "json_bytes": "size of the scene .json in bytes", "json_depth": "nesting depth of the scene .json"}
    for name, text in helps.items():
        default = getattr(DEFAULTS, name)
        shown = size_text(default) if name.endswith("bytes") else f"{default:,}"
        g.add_argument(OPTIONS[name], dest=f"max_{name}", type=_limit, default=default, metavar="N",
                       help=f"{text} (default {shown})")
    if memory:
        g.add_argument(OPTIONS["memory"], dest="max_memory", type=_limit, default=None, metavar="BYTES",
                       help="the render's estimated peak memory (default: the memory available, MemAvailable)")


def limits_from(args):
    """The ``Limits`` the parsed options ask for."""
    from .limits import Limits  # noqa: PLC0415

    return Limits(**{name: getattr(args, f"max_{name}") for name in ("array_bytes", "triangles", "vertices",
                                                                    "meshes", "samples", "json_bytes",
                                                                    "json_depth")},
                  memory=getattr(args, "max_memory", None))


# The program name the help shows: the ``phong`` command sets it for the subcommand it runs
# ("phong render", "phong batch", ...); run directly, each entry point shows its own.
PROG: list[str] = []


def prog(default: str) -> str:
    """The program name an entry point's ``--help`` shows: ``default`` unless the ``phong``
    command runs it as a subcommand."""
    return PROG[-1] if PROG else default


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog("python -m phong_core"), description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"phong_core {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("render", help="render a scene to an EXR or PNG image",
                       description="Render SCENE to OUT. EXR output is 32-bit float scene-linear RGBA "
                                   "(alpha = coverage) in the scene's working colour space; PNG output "
                                   "is 8-bit sRGB like Blender's 'Standard' view transform.")
    r.add_argument("scene", metavar="SCENE", help="scene file S.json (with its .npz beside it), or S as "
                                                  "extraction and save_scene name it")
    r.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output image; the extension picks the format: .exr (linear float) or .png (sRGB 8-bit)")
    r.add_argument("--shading", choices=SHADING_MODES,
                   help="flat: one colour per face; gouraud: lit at the corners, colours interpolated; "
                        "phong: normals interpolated, lit per pixel (default: the scene's, normally phong)")
    r.add_argument("--model", choices=("course", "opengl"),
                   help="course: the slides' model (R.V, local viewer, no clamping, flat at the centroid); "
                        "opengl: OpenGL 1.x fixed-function as Mesa computes it (N.H, infinite viewer, colours "
                        "clamped per vertex, GL_FLAT at the provoking vertex, Gouraud for phong; "
                        "docs/course-vs-opengl.md). It prints each scene setting it changes; opengl takes "
                        "--viewer, --two-sided, --separate-specular and --zero-shininess as glLightModel "
                        "settings (default: GL's). Default: the scene's own settings")
    r.add_argument("--specular", choices=SPECULAR_MODELS,
                   help="phong: max(R.V,0)^n, the course; blinn: max(N.H,0)^n, what OpenGL computes")
    r.add_argument("--viewer", choices=VIEWERS,
                   help="local: true direction to the eye (default); infinite: OpenGL's default (0,0,1) in eye space")
    r.add_argument("--interpolation", choices=INTERPOLATIONS,
                   help="perspective: perspective-correct, what OpenGL and Blender do (default); "
                        "screen: the course's scanline interpolation, linear in screen space")
    r.add_argument("--flat", choices=FLAT_CONVENTIONS,
                   help="flat shading lit at the face centroid with the face normal (default), or at the "
                        "provoking (last) vertex like glShadeModel(GL_FLAT)")
    r.add_argument("--toon", action=argparse.BooleanOptionalAction, default=None,
                   help="toon (cel) shading: N.L and the specular factor quantized into each material's "
                        "toon_bands at its toon_edges; default: the scene's")
    r.add_argument("--two-sided", action=argparse.BooleanOptionalAction, default=None,
                   help="light back faces with the normal flipped toward the viewer (GL_LIGHT_MODEL_TWO_SIDE); "
                        "default: the scene's, off under --model opengl")
    r.add_argument("--separate-specular", action=argparse.BooleanOptionalAction, default=None,
                   help="GL_SEPARATE_SPECULAR_COLOR: the specular sum clamped and interpolated apart; "
                        "default: the scene's, off under --model opengl")
    r.add_argument("--zero-shininess", choices=ZERO_SHININESS,
                   help="specular factor of shininess 0 where N.L > 0: spec = 1 (0^0, the specification), "
                        "mesa = (N.L)^(N.L) under spot and attenuated point lights, as Mesa computes it; "
                        "default: the scene's, mesa under --model opengl")
    r.add_argument("--spp", type=_spp, default=1, metavar="N",
                   help="samples per pixel, a perfect square: an n x n stratified grid, box filtered (default 1: the pixel centre)")
    r.add_argument("--precision", choices=PRECISIONS + ("auto",), default="auto",
                   help="shading precision; auto (default) takes float32 unless the scene's camera-relative "
                        "extent against its nearest distances needs float64 (geometry is made camera-relative "
                        "in float64 first; see --explain and docs/robustness.md)")
    r.add_argument("--plan", choices=("minimal", "full"), default="minimal",
                   help="minimal (default): model only what the scene needs (skip zero terms, cull lights "
                        "that cannot change a pixel by half an 8-bit code value, choose the precision); full: no plan, every "
                        "term of every light (and float64 under --precision auto)")
    r.add_argument("--fog-cull", action=argparse.BooleanOptionalAction, default=True,
                   help="fog culling (default on, minimal plan only): meshes so deep in the fog that they cannot "
                        "change a pixel by half an 8-bit code value are not shaded, their pixels take the fog "
                        "colour (docs/fog-culling.md); --no-fog-cull shades every mesh")
    r.add_argument("--explain", action="store_true",
                   help="print the shading plan (terms, culled lights and the error they allow, fog-culled meshes, "
                        "precision) before rendering")
    r.add_argument("--resolution", type=_resolution, metavar="WxH",
                   help="override the scene's resolution (and resolution percentage)")
    r.add_argument("--threads", type=int, default=0, metavar="N", help="worker threads (default: one per CPU)")
    r.add_argument("--backend", choices=("numpy", "numba", "auto"), default="numpy",
                   help="numpy: the vectorized reference (default); numba: the compiled loops, the same image "
                        "(needs numba; its first run compiles them, later runs load them from numba's cache); "
                        "auto: numba where it can be imported, else numpy")
    r.add_argument("--shadows", action="store_true",
                   help="hard shadows: each light's diffuse and specular terms are zero where a triangle lies "
                        "between the point and the light (exact shadow rays through a BVH; point, spot and sun "
                        "lights; docs/model.md, Shadows). Off by default: the course's model has none")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary line")
    add_limit_options(r)

    v = sub.add_parser("validate", help="check a scene file and print a summary",
                       description="Load and validate SCENE; print a summary, or the first problem found.")
    v.add_argument("scene", metavar="SCENE", help="S.json, or S")
    add_limit_options(v, memory=False)

    sc = sub.add_parser("schema", help="print the scene file's JSON Schema (docs/scene.schema.json)",
                        description="Print the JSON Schema of the scene file, generated from the scene "
                                    "records' field metadata (what docs/scene.schema.json holds).")
    sc.add_argument("-o", "--output", metavar="FILE", help="write it to FILE (atomically) instead of printing it")
    return p


def _fail(msg: str, code: int) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def _check_output(path: Path) -> str | None:
    if path.suffix.lower() not in (".exr", ".png"):
        return f"output {str(path)!r}: the extension must be .exr or .png"
    parent = path.parent if str(path.parent) else Path(".")
    try:
        if not parent.is_dir():
            return f"output {str(path)!r}: directory {str(parent)!r} does not exist"
        if not os.access(parent, os.W_OK):
            return f"output {str(path)!r}: directory {str(parent)!r} is not writable"
        if path.is_dir():
            return f"output {str(path)!r} is a directory"
        max_name = os.pathconf(parent, "PC_NAME_MAX")
    except OSError as e:  # a name too long, a loop of links
        return f"output {str(path)!r}: {e.strerror or e}"
    from .files import _temporary  # noqa: PLC0415 - the temporary name beside it is longer still

    if len(os.fsencode(Path(_temporary(path)).name)) > max_name:
        return f"output {str(path)!r}: the file name is longer than this file system allows ({max_name} bytes)"
    return None


def _summary(scene) -> str:
    return (f"{scene.name}: {scene.triangle_count} triangles in {len(scene.meshes)} meshes, "
            f"{len(scene.materials)} materials, {len(scene.lights)} lights, "
            f"{scene.render.width}x{scene.render.height}, fog {scene.fog.mode}, defaults {scene.defaults}")


def _schema(output: str | None) -> int:
    from .files import WriteError, write_text  # noqa: PLC0415
    from .scenefile import json_schema_text  # noqa: PLC0415

    if output is None:
        sys.stdout.write(json_schema_text())
        return 0
    try:
        write_text(output, json_schema_text())
    except (WriteError, OSError) as e:
        return _fail(str(e), EXIT_OUTPUT)
    return 0


def _apply_model(scene, args):
    """``--model`` and the light-model options: under opengl they are glLightModel settings
    (unset ones take GL's values); otherwise they override the scene's settings. Prints what
    the model changes (unless -q) and every value it clamps to a GL limit."""
    gl_options = {"two_sided": args.two_sided, "separate_specular": args.separate_specular,
                  "zero_shininess": args.zero_shininess}
    given = {k: v for k, v in gl_options.items() if v is not None}
    if args.model is None:
        return scene.with_shading(**given) if given else scene
    from .opengl import apply_model, model_changes  # noqa: PLC0415

    options = {}
    if args.model == "opengl":
        options = dict(shading=args.shading, local_viewer=args.viewer == "local", two_side=bool(args.two_sided),
                       separate_specular=bool(args.separate_specular),
                       zero_shininess=args.zero_shininess or "mesa")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = apply_model(scene, args.model, **options)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if not args.quiet:
        for setting, old, new in model_changes(scene, result):
            hint = _KEEP_HINT.get(setting, "") if args.model == "opengl" else ""
            print(f"note: --model {args.model} changes {setting} from {old!r} to {new!r}{hint}", file=sys.stderr)
    if args.model != "opengl" and given:
        result = result.with_shading(**given)
    return result


_KEEP_HINT = {"shading.viewer": " (--viewer local keeps it)", "shading.two_sided": " (--two-sided keeps it)",
              "shading.separate_specular": " (--separate-specular keeps it)",
              "shading.zero_shininess": " (--zero-shininess spec keeps it)"}


class Terminated(BaseException):
    """SIGTERM, raised in the main thread like KeyboardInterrupt, so every ``finally`` runs and
    temporary files are removed (phong_core.files removes its own on any BaseException)."""


def _raise_terminated(signum, frame):
    raise Terminated()


def on_sigterm_raise():
    """Turn SIGTERM into ``Terminated`` in this (main) thread; returns the previous handler, or
    None when not in the main thread (where Python cannot set handlers)."""
    try:
        return signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:
        return None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    previous = on_sigterm_raise()
    written: list[Path] = []  # the output, once it is complete
    try:
        return _main(args, written)
    except KeyboardInterrupt:
        return _fail(f"interrupted ({_what_was_written(written)})", EXIT_INTERRUPTED)
    except Terminated:
        return _fail(f"terminated by SIGTERM ({_what_was_written(written)})", EXIT_TERMINATED)
    except MemoryError:
        return _fail("out of memory (the limits in docs/robustness.md bound a scene's needs: lower them, "
                     "or free memory)", EXIT_INTERNAL)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _what_was_written(written: list[Path]) -> str:
    return f"{written[0]} was written whole before" if written else "nothing written"


def _main(args, written: list[Path]) -> int:
    if args.command == "schema":
        return _schema(args.output)
    from .limits import LimitError, check_render  # noqa: PLC0415
    from .memory import retain_freed_memory  # noqa: PLC0415
    from .scenefile import SceneError, load_scene  # noqa: PLC0415 - keep --help fast

    limits = limits_from(args)
    if args.command == "render" and args.backend != "numpy":
        from . import jit  # noqa: PLC0415

        jit.preload()  # numba's import and first cache load beside the scene file's reading
    try:
        scene = load_scene(args.scene, limits)
    except SceneError as e:
        return _fail(f"{args.scene}: {e}", EXIT_BAD_INPUT)
    except OSError as e:  # e.g. an unreadable folder on the way
        return _fail(f"{args.scene}: cannot read: {e.strerror or e}", EXIT_BAD_INPUT)
    retain_freed_memory()  # our own process: reuse big freed arrays (phong_core/memory.py)
    if args.command == "validate":
        print(_summary(scene))
        return 0

    w, h = args.resolution or (scene.render.width, scene.render.height)
    try:
        check_render(scene.triangle_count, sum(m.positions.shape[0] for m in scene.meshes), w, h, args.spp, limits)
    except LimitError as e:
        return _fail(f"{args.scene}: {e}", EXIT_BAD_INPUT)
    except ValueError as e:  # the estimate against the memory available
        return _fail(f"{args.scene}: {e}", EXIT_BAD_INPUT)

    try:
        scene = _apply_model(scene, args)
        if args.toon is not None:
            scene = scene.with_shading(toon=args.toon)
    except ValueError as e:
        return _fail(str(e), EXIT_BAD_INPUT)

    out = Path(args.output)
    problem = _check_output(out)
    if problem:
        return _fail(problem, EXIT_OUTPUT)

    from .imageio import ImageWriteError, write_image  # noqa: PLC0415
    from .render import Renderer, RenderSettings  # noqa: PLC0415

    bar = None
    progress = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm  # noqa: PLC0415

        bar = tqdm(total=100, desc="render", unit="%", delay=0.5, leave=False, file=sys.stderr)

        def _progress(frac):
            bar.n = round(100 * frac)
            bar.refresh()

        progress = _progress

    settings = RenderSettings(shading=args.shading, specular=args.specular, viewer=args.viewer,
                              interpolation=args.interpolation, flat=args.flat, spp=args.spp,
                              precision=args.precision, plan=args.plan, fog_cull=args.fog_cull,
                              resolution=args.resolution, threads=args.threads, progress=progress,
                              backend=args.backend, shadows=args.shadows)
    if args.explain:
        from .plan import explain, make_plan  # noqa: PLC0415

        print(explain(make_plan(scene, full=args.plan == "full", fog_culling=args.fog_cull), scene))
    try:
        with warnings.catch_warnings():  # an overflow is reported once, as an error, by the renderer
            warnings.simplefilter("ignore", RuntimeWarning)
            result = Renderer(scene, settings.backend).render(settings)
    except ValueError as e:
        return _fail(str(e), EXIT_BAD_INPUT)
    except RuntimeError as e:  # --backend numba where numba cannot load
        if not str(e).startswith("backend 'numba'"):
            raise
        return _fail(str(e), EXIT_BAD_INPUT)
    finally:
        if bar is not None:
            bar.close()
    try:
        write_image(out, result.rgba, scene.color_space)
    except (ImageWriteError, OSError) as e:
        return _fail(str(e), EXIT_OUTPUT)
    written.append(out)
    if not args.quiet:
        h, w = result.rgba.shape[:2]
        extra = ""
        if args.shadows:
            extra = f", shadows: BVH {result.stats['bvh_seconds']:.2f} s, {result.stats['shadow_rays']} rays"
            if "backend_note" in result.stats:
                extra += f" ({result.stats['backend_note']})"
        print(f"wrote {out} ({w}x{h}, {scene.shading.mode if args.shading is None else args.shading}, "
              f"{args.spp} spp, {result.seconds:.2f} s{extra})")
    return 0
