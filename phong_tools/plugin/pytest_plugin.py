"""Parity checks of your own scenes as pytest tests (active once the project is installed).

    pytest --phong-scenes course/                       # one test per .blend x engine x shading
    pytest --phong-scenes course/ --phong-engines cycles,eevee --phong-shading phong -n auto

collects, for each .blend under the folder, tests named like
``course/07_shading_spheres.blend::cycles-phong`` (``...::cycles-phong-native`` against Blender's
own shading, ``--phong-against native``), each comparing the core's render with Blender's on the
batch's pipeline (phong_tools.batch: the same worker, the same statistics as a report.json run).
A fixture serves hand-written tests::

    def test_my_shader_library(phong_compare):
        stats = phong_compare("shaders/marble.blend", engine="eevee", shading="gouraud", against="nodes")
        assert stats["delta_e2000"]["p99"] < 0.05

and ``@pytest.mark.phong(p99=0.05, max=0.5)`` on such a test checks those limits on every
statistics the fixture returns. ``phong_ladder`` gives the file's ladder (the batch's
``--ladder``: what each approximation costs, docs/what-each-approximation-costs.md)::

    def test_the_room_is_mostly_indirect_light(phong_ladder):
        ladder = phong_ladder("scenes/room.blend", engine="cycles")
        shares = {r["key"]: r["share"] for r in ladder["rungs"]}
        assert shares["direct_only"] > 0.5

Limits, first the defaults (the parity thresholds of docs/blender.md per engine; against Blender's own
shading, the fit's p95 target and the noise floor), then ``[tool.phong_compare]`` in the project's
pyproject.toml, then the marker::

    [tool.phong_compare.limits]
    "course/**" = { p99 = 0.05, max = 0.5 }               # glob patterns, relative to the rootdir
    "course/22_*.blend" = { max = 2.0 }                    # later and longer patterns win
    "course/**" = { eevee = { max = 0.8 } }                # per engine

A limit names a ΔE2000 statistic (mean, p95, p99, p999, max), ``above_jnd``,
``coverage_mismatch_pixels``, ``visibility_mismatch_pixels``, ``noise_floor``, or with the prefix
``fitted.`` (``fitted.p95``) one of the fitted parameters' statistics (native runs). A failure says
which statistic, the measured value against the limit and how many pixels are above it, and saves
the core, Blender and heat-map images under a folder it names (``--phong-failures``, default
``phong-failures/`` in the rootdir). Results are cached (``--phong-cache``, default the pytest
cache folder): a second run of unchanged scenes, settings and code reuses them, as the batch's
``--resume`` does.
"""

from __future__ import annotations

import fnmatch
import json
import shutil
import threading
import tomllib
from argparse import Namespace
from pathlib import Path

import pytest

ENGINES = ("cycles", "eevee")
SHADINGS = ("flat", "gouraud", "phong")
DE_KEYS = ("mean", "p95", "p99", "p999", "max")
LADDER_SAMPLES = 16  # the batch's --ladder-samples default
# the parity thresholds of docs/blender.md (tests/blender/test_blender_parity.py holds them on the parity scenes)
DEFAULTS = {
    "nodes": {"cycles": {"max": 0.15, "p99": 0.02, "coverage_mismatch_pixels": 3},
              "eevee": {"max": 0.3, "p99": 0.1, "coverage_mismatch_pixels": 3}},
    # against Blender's own shading: what a fitted Phong reaches (issue 13's target at roughness
    # 0.2-0.3), and a reference that is deterministic
    "native": {"cycles": {"fitted.p95": 2.0, "noise_floor": 0.01}, "eevee": {"fitted.p95": 2.0, "noise_floor": 0.01}},
}


def pytest_addoption(parser):
    g = parser.getgroup("phong_compare", "parity of .blend scenes against the textbook Phong model")
    g.addoption("--phong-scenes", action="append", default=[], metavar="DIR",
                help="collect one test per .blend under DIR x engine x shading (repeatable)")
    g.addoption("--phong-engines", default="cycles", help="comma list of cycles, eevee (default cycles)")
    g.addoption("--phong-shading", default="flat,gouraud,phong", help="comma list of flat, gouraud, phong")
    g.addoption("--phong-against", default="nodes", help="nodes (the Phong node setup: parity), native, or both")
    g.addoption("--phong-cache", default=None, metavar="DIR", help="where results are kept between runs")
    g.addoption("--phong-failures", default=None, metavar="DIR", help="where a failure's images go")
    g.addoption("--phong-blender", default=None, metavar="PATH", help="a Blender executable (default: the bpy module)")
    g.addoption("--phong-timeout", type=float, default=1800.0, help="seconds allowed for one file's Blender side")
    g.addoption("--phong-backend", choices=("numpy", "numba", "auto"), default="numpy",
                help="the core's backend: numpy (the reference, default), numba or auto (the same images)")
    g.addoption("--phong-shadows", action="store_true",
                help="with --phong-against native or both: hard shadows in the native comparison (Blender keeps its "
                     "shadow rays, the core renders with shadows), as the batch's --shadows")
    g.addoption("--phong-gpu-backend", default="auto", choices=("auto", "opengl", "vulkan"),
                help="GPU backend of the Blender worker: auto (default) takes OpenGL where Vulkan's only device is a "
                     "CPU driver; a worker that crashes on Vulkan is retried on OpenGL")
    g.addoption("--phong-allow-dir", action="append", default=[], metavar="DIR",
                help="a folder (any path prefix, existing here or not) the .blend files may read from besides their "
                     "own and Blender's installation, as the batch's --allow-dir (repeatable)")
    g.addoption("--phong-no-file-guard", action="store_true",
                help="let the .blend files read files anywhere, as the batch's --no-file-guard")


def pytest_configure(config):
    config.addinivalue_line("markers", "phong(**limits): limits checked on the statistics phong_compare returns")
    dirs = config.getoption("phong_scenes")
    if not dirs:
        return
    for d in dirs:
        if not Path(d).is_dir():
            raise pytest.UsageError(f"--phong-scenes {d}: not a folder")
    explicit = [a for a in config.invocation_params.args if not str(a).startswith("-") and Path(str(a)).exists()
                and str(a) not in dirs]
    config.args[:] = [str(Path(d)) for d in dirs] + explicit
    config._phong = Runner(config)


def _split(text: str, allowed, what: str) -> list[str]:
    items = [x.strip().lower() for x in text.split(",") if x.strip()]
    bad = [x for x in items if x not in allowed]
    if bad or not items:
        raise pytest.UsageError(f"--phong-{what} {text!r}: a comma list of {', '.join(allowed)}")
    return items


class Runner:
    """One batch comparison per .blend (every configured engine, shading and mode at once),
    cached, shared by that file's tests."""

    def __init__(self, config):
        self.config = config
        self.root = Path(str(config.rootpath))
        self.engines = _split(config.getoption("phong_engines"), ENGINES, "engines")
        self.shadings = _split(config.getoption("phong_shading"), SHADINGS, "shading")
        self.against = _split(config.getoption("phong_against"), ("nodes", "native"), "against")
        self._cache = config.getoption("phong_cache")
        failures = config.getoption("phong_failures")
        self.failures = Path(failures) if failures else self.root / "phong-failures"
        self.blender = config.getoption("phong_blender")
        self.timeout = config.getoption("phong_timeout")
        self.backend = config.getoption("phong_backend")
        self.shadows = bool(config.getoption("phong_shadows"))
        if self.shadows and "native" not in self.against:
            raise pytest.UsageError("--phong-shadows needs --phong-against native or both")
        from phong_core.paths import folder  # noqa: PLC0415

        self.allow_dir = [folder(d) for d in config.getoption("phong_allow_dir") or [] if d.strip()]
        self.no_file_guard = bool(config.getoption("phong_no_file_guard"))
        self.limits = _project_limits(self.root)
        self.docs: dict = {}
        self.lock = threading.Lock()
        self.worker = None

    @property
    def cache(self) -> Path:
        """--phong-cache, else the pytest cache folder (resolved on first use: the cache plugin
        configures after this one), else .phong_cache in the rootdir."""
        if self._cache:
            return Path(self._cache)
        cache = getattr(self.config, "cache", None)
        return Path(str(cache.mkdir("phong_compare"))) if cache is not None else self.root / ".phong_cache"

    def settings(self, engines, shadings, against, ladder: bool = False) -> dict:
        doc = {"engines": list(engines), "shadings": list(shadings), "resolution": None, "scale": None,
               "blender": "module" if not self.blender else Path(self.blender).name}
        if list(against) != ["nodes"]:
            doc.update(against=list(against), native_as_is=False)
            if self.shadows:  # as the batch's settings_of
                doc["native_shadows"] = True
        if ladder:  # as the batch's settings_of with --ladder (its default sample cap)
            doc.update(ladder=True, ladder_samples=LADDER_SAMPLES)
        if self.backend != "numpy":  # as the batch's settings_of
            doc.update(backend=self.backend)
        return doc

    def scene(self, blend: Path, engines=None, shadings=None, against=None, ladder: bool = False) -> dict:
        """The batch's scene document for ``blend`` (runs for every engine x shading x mode; with
        ``ladder``, the ladder of each engine)."""
        from phong_tools.batch import jobs  # noqa: PLC0415 - the batch only when a test needs it
        from phong_tools.batch.workers import PersistentWorker  # noqa: PLC0415

        engines, shadings, against = engines or self.engines, shadings or self.shadings, against or self.against
        key = (str(blend.resolve()), tuple(engines), tuple(shadings), tuple(against), ladder)
        with self.lock:
            if key in self.docs:
                return self.docs[key]
            self.cache.mkdir(parents=True, exist_ok=True)
            settings = self.settings(engines, shadings, against, ladder)
            import hashlib  # noqa: PLC0415

            tag = hashlib.sha256((str(blend.resolve()) + json.dumps(settings, sort_keys=True)).encode()).hexdigest()[:12]
            name = jobs.safe_name(f"{blend.stem}-{tag}")
            args = Namespace(out=str(self.cache), resume=True, retries=2, timeout=self.timeout, blender=self.blender,
                             backend=self.backend, allow_dir=self.allow_dir,
                             no_file_guard=self.no_file_guard)
            if self.worker is None:
                backend = getattr(self.config.option, "phong_gpu_backend", "auto")
                self.worker = PersistentWorker(self.blender, self.timeout, backend=backend)
            job = jobs.SceneJob(blend, name, args, settings, jobs.code_version())
            doc = job.run(self.worker)
            doc["_folder"] = str(self.cache / "scenes" / name)
            self.docs[key] = doc
            return doc

    def close(self):
        if self.worker is not None:
            self.worker.close()


def _project_limits(root: Path) -> list[tuple[str, dict]]:
    p = root / "pyproject.toml"
    if not p.is_file():
        return []
    try:
        doc = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise pytest.UsageError(f"{p}: {e}") from None
    table = doc.get("tool", {}).get("phong_compare", {}).get("limits", {})
    if not isinstance(table, dict):
        raise pytest.UsageError(f"{p}: [tool.phong_compare.limits] must be a table of glob = {{limits}}")
    return list(table.items())


def _flatten(limits: dict, engine: str) -> dict:
    """A limits table with its per-engine sub-tables resolved for ``engine``."""
    out = {k: v for k, v in limits.items() if not isinstance(v, dict)}
    out.update(limits.get(engine, {}) if isinstance(limits.get(engine), dict) else {})
    return out


def limits_for(rel: str, engine: str, against: str, project: list, marker: dict | None = None) -> dict:
    out = dict(DEFAULTS[against][engine])
    matches = [(pattern, table) for pattern, table in project if fnmatch.fnmatch(rel, pattern)]
    for _, table in sorted(matches, key=lambda pt: len(pt[0])):  # longer (more specific) patterns last
        out.update(_flatten(table, engine))
    if marker:
        out.update(_flatten(marker, engine))
    return out


KNOWN = set(DE_KEYS) | {"above_jnd", "coverage_mismatch_pixels", "visibility_mismatch_pixels", "noise_floor"}


def _value(run: dict, name: str):
    src, stat = (run.get("fitted"), name[len("fitted."):]) if name.startswith("fitted.") else (run, name)
    if src is None:
        return None
    if stat in DE_KEYS:
        return (src.get("delta_e2000") or {}).get(stat)
    if stat == "noise_floor":
        return (run.get("noise_floor") or {}).get("max")
    return src.get(stat)


class PhongMismatch(AssertionError):
    pass


def check(run: dict, limits: dict, where: str, failures: Path, folder: Path | None) -> None:
    """Raise PhongMismatch naming every broken limit, after saving the run's images."""
    unknown = [k for k in limits if k.removeprefix("fitted.") not in KNOWN]
    if unknown:
        raise pytest.UsageError(f"{where}: unknown limit(s) {unknown}; known: {sorted(KNOWN)} (fitted.<stat> too)")
    if run.get("status") != "ok":
        raise PhongMismatch(f"{where}: the comparison failed: {run.get('error')}")
    broken = []
    for name, limit in limits.items():
        value = _value(run, name)
        if value is None:
            broken.append((name, f"{name}: not measured (limit {limit})"))
        elif value > limit:
            broken.append((name, f"{name} = {value:.4g} > {limit:g}"))
    if not broken:
        return
    saved = _save_images(run, failures, where, folder)
    counts = _pixels_above(run, limits, folder)
    return_text = "; ".join(f"{b} ({counts[n]} px above)" if n in counts else b for n, b in broken)
    raise PhongMismatch(f"{where}: {return_text}" + (f"; images in {saved}" if saved else ""))


def _heat(run: dict, folder: Path | None, fitted: bool):
    """The run's per-pixel ΔE2000 (the batch's heat.npz beside its heat map), or None."""
    import numpy as np  # noqa: PLC0415

    rel = (run.get("images") or {}).get("heat")
    if folder is None or rel is None:
        return None
    path = folder.parents[1] / Path(rel).with_name("heat_fitted.npz" if fitted else "heat.npz")
    if not path.is_file():
        return None
    with np.load(path) as f:
        return f["delta_e2000"]


def _pixels_above(run: dict, limits: dict, folder: Path | None) -> dict:
    """How many compared pixels have a ΔE2000 above each broken ΔE limit."""
    out = {}
    for name, limit in limits.items():
        stat = name.removeprefix("fitted.")
        if stat in DE_KEYS:
            heat = _heat(run, folder, name.startswith("fitted."))
            if heat is not None:
                out[name] = int((heat > limit).sum())
    return out


def _save_images(run: dict, failures: Path, where: str, folder: Path | None) -> Path | None:
    if folder is None or not run.get("images"):
        return None
    from phong_tools.batch.jobs import safe_name  # noqa: PLC0415

    dest = failures / safe_name(where.replace("::", "-").replace("/", "-"))
    dest.mkdir(parents=True, exist_ok=True)
    report_root = folder.parents[1]  # images are named relative to the batch folder
    for label, rel in run["images"].items():
        src = report_root / rel
        if src.is_file():
            shutil.copy(src, dest / f"{label}.png")
    (dest / "statistics.json").write_text(json.dumps({k: v for k, v in run.items() if k != "images"}, indent=1))
    return dest


class BlendFile(pytest.File):
    def collect(self):
        r: Runner = self.config._phong
        for against in r.against:
            for engine in r.engines:
                for shading in r.shadings:
                    name = f"{engine}-{shading}" + ("" if against == "nodes" else f"-{against}")
                    yield BlendItem.from_parent(self, name=name, engine=engine, shading=shading, against=against)


class BlendItem(pytest.Item):
    def __init__(self, *, engine, shading, against, **kw):
        super().__init__(**kw)
        self.engine, self.shading, self.against = engine, shading, against

    def runtest(self):
        r: Runner = self.config._phong
        blend = Path(str(self.path))
        doc = r.scene(blend)
        run = next((x for x in doc["runs"] if x["engine"] == self.engine and x["shading"] == self.shading
                    and x.get("against", "nodes") == self.against), None)
        if run is None:
            raise PhongMismatch(f"{self.nodeid}: no such run: " + (doc.get("error") or "the file failed"))
        marker = self.get_closest_marker("phong")
        limits = limits_for(_rel(blend, r.root), self.engine, self.against, r.limits, marker.kwargs if marker else None)
        check(run, limits, self.nodeid, r.failures, Path(doc["_folder"]))

    def repr_failure(self, excinfo):
        if isinstance(excinfo.value, PhongMismatch):
            return str(excinfo.value)
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, None, f"{self.path.name}::{self.name}"


def _rel(path: Path, root: Path) -> str:
    try:
        return path.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return path.as_posix()


def pytest_collect_file(file_path, parent):
    if file_path.suffix.lower() == ".blend" and getattr(parent.config, "_phong", None) is not None:
        dirs = [Path(d).resolve() for d in parent.config.getoption("phong_scenes")]
        if any(d == file_path.resolve().parent or d in file_path.resolve().parents for d in dirs):
            return BlendFile.from_parent(parent, path=file_path)
    return None


def pytest_unconfigure(config):
    r = getattr(config, "_phong", None)
    if r is not None:
        r.close()


@pytest.fixture
def phong_compare(request, pytestconfig):
    """``phong_compare(path, engine="cycles", shading="phong", against="nodes")`` -> the run's
    statistics (a report.json run); a ``phong`` marker's limits are checked on it."""
    runner = getattr(pytestconfig, "_phong", None) or Runner(pytestconfig)
    marker = request.node.get_closest_marker("phong")

    def compare(path, engine="cycles", shading="phong", against="nodes"):
        blend = Path(path)
        if not blend.is_absolute():
            blend = runner.root / blend
        if not blend.is_file():
            raise FileNotFoundError(f"{path}: no such .blend file")
        for value, allowed, what in ((engine, ENGINES, "engine"), (shading, SHADINGS, "shading"),
                                     (against, ("nodes", "native"), "against")):
            if value not in allowed:
                raise ValueError(f"{what} {value!r} is not one of {', '.join(allowed)}")
        doc = runner.scene(blend, [engine], [shading], [against])
        run = next((x for x in doc["runs"] if x["engine"] == engine and x["shading"] == shading
                    and x.get("against", "nodes") == against), None)
        if run is None:
            raise PhongMismatch(f"{path}: {engine}/{shading}/{against}: " + (doc.get("error") or "no such run"))
        if marker is not None:
            where = f"{request.node.nodeid}[{path}::{engine}-{shading}]"
            check(run, _flatten(marker.kwargs, engine), where, runner.failures, Path(doc["_folder"]))
        return run

    yield compare
    if getattr(pytestconfig, "_phong", None) is None:
        runner.close()


@pytest.fixture
def phong_ladder(pytestconfig):
    """``phong_ladder(path, engine="cycles")`` -> the file's ladder for that engine (report.json's
    ``ladder`` entry: every rung with its ΔE against the previous rung and the file as saved, its
    noise floor, its share of the gap, or why it was skipped)."""
    runner = getattr(pytestconfig, "_phong", None) or Runner(pytestconfig)

    def ladder(path, engine="cycles"):
        blend = Path(path)
        if not blend.is_absolute():
            blend = runner.root / blend
        if not blend.is_file():
            raise FileNotFoundError(f"{path}: no such .blend file")
        if engine not in ENGINES:
            raise ValueError(f"engine {engine!r} is not one of {', '.join(ENGINES)}")
        doc = runner.scene(blend, [engine], ["phong"], ["native"], ladder=True)
        lad = (doc.get("ladder") or {}).get(engine)
        if lad is None or lad.get("status") != "ok":
            raise PhongMismatch(f"{path}: {engine} ladder: " + ((lad or {}).get("error") or doc.get("error")
                                                                 or "no ladder"))
        return lad

    yield ladder
    if getattr(pytestconfig, "_phong", None) is None:
        runner.close()
