"""Build the installable add-on zips into dist/.

    .venv/bin/python scripts/build_addon.py [--out dist] [--wheel-dir DIR] [--blender-ext PATH]

Two zips of addon/phong_compare with phong_core vendored as the sub-package
phong_compare/phong_core/ (see addon/phong_compare/core.py):

- dist/phong_compare-VERSION.zip: the Blender 4.2+ extension, built and then validated by
  Blender's own tool (bpy/<ver>/scripts/addons_core/bl_pkg/cli/blender_ext.py, found in the
  bpy wheel, run under this Python), with the wheels its manifest lists;
- dist/phong_compare-VERSION-legacy.zip: the legacy add-on for Blender 3.4 to 4.1 (bl_info),
  the same wheels unpacked under phong_compare/_vendor/ (no manifest).

The wheels Blender does not ship are downloaded with pip at the versions and sha256 hashes of
requirements.lock (whose hashes cover every platform's files): colour-science and
typing-extensions (pure Python), and numba and llvmlite for the compiled backend, as built for
Linux x86_64 at Python 3.11 (Blender 4.2-4.5) and 3.13 (Blender 5), each fetched for its own
platform and Python (pip download --platform/--python-version/--abi). The manifest names them,
and a mismatch between manifest, lock, bl_info and pyproject is an error, as is a platform wheel
whose version an LTS lock (requirements-bpy45.lock, -bpy42.lock, the Python 3.11 tests) pins
differently. Blender installs only the wheels of its own platform and Python; the legacy zip
vendors only the pure-Python ones (numba's 200 MB unpacked would land in the add-on's folder),
so Blender 3.4-4.1 render with numpy, as the panel says. Only what
runs is shipped: colour-science 0.4.7's wheel carries a 78 MB coverage report (colour/htmlcov)
and its test suites, which Blender would unpack into the extensions' site-packages (97 MB in
all); ``trim_wheel`` rewrites each verified wheel without them (every other file byte for byte,
RECORD regenerated), so the add-on and its pure wheels unpack to 7.5 MB, and the legacy zip
vendors the same files. numba's test suites (4.8 MB) go the same way; llvmlite's (0.3 MB of
its 179 MB, nearly all libllvmlite.so) are left, as rewriting the wheel would recompress the
library for nothing (``worth_trimming``).
Exit status 0 on success, 1 with one 'build_addon: error: ...' line otherwise; nothing is
left in dist/ from a failed build (each zip is built under a temporary name beside its target:
phong_core.files.atomic_path).

Defines ``build`` (the whole build), its steps (``read_manifest``, ``wheel_pins``,
``lock_hashes``, ``check_versions``, ``fetch_wheels``, ``trim_wheel``, ``stage_package``,
``build_extension``, ``build_legacy``), ``unpacked_size``, ``BuildError`` and ``main`` (the
command line of scripts/build_addon.py).
"""

from __future__ import annotations

import argparse
import ast
import base64
import csv
import hashlib
import io
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from pathlib import Path

from phong_core.cli import prog  # the name --help shows (phong <command> or the script)
from phong_core.files import atomic_path

ROOT = Path(__file__).resolve().parents[2]
ADDON = ROOT / "addon" / "phong_compare"
CORE = ROOT / "phong_core"
PACKAGE = "phong_compare"
SKIP_DIRS = {"__pycache__", ".pytest_cache", "_vendor", "wheels", "phong_core"}
# Never shipped (trim_wheel; the legacy _vendor folder): colour-science 0.4.7's wheel carries a
# 78 MB coverage report, and test suites are not needed at run time.
VENDOR_SKIP = re.compile(r"^[^/]+/(htmlcov|tests?)/|/tests?/")
EXIT_ERROR = 1
LTS_LOCKS = ("requirements-bpy45.lock", "requirements-bpy42.lock")  # Python 3.11, as Blender 4.2-4.5


class BuildError(Exception):
    pass


def addon_version() -> str:
    """bl_info['version'] of __init__.py, read without importing bpy."""
    tree = ast.parse((ADDON / "__init__.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "bl_info" for t in node.targets):
            return ".".join(str(v) for v in ast.literal_eval(node.value)["version"])
    raise BuildError(f"no bl_info in {ADDON / '__init__.py'}")


def read_manifest() -> dict:
    path = ADDON / "blender_manifest.toml"
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise BuildError(f"cannot read {path}: {e}") from None


def wheel_tags(rel: str) -> tuple[str, str, str]:
    """(python tag, abi tag, platform tag) of a wheel file name (PEP 427)."""
    return tuple(Path(rel).name[:-4].split("-")[-3:])


def is_pure(rel: str) -> bool:
    """A wheel for every platform and Python 3 (py3-none-any)."""
    return wheel_tags(rel)[1:] == ("none", "any")


def wheel_pins(manifest: dict) -> list[tuple[str, str, str]]:
    """[(relative path, distribution, version)] from the manifest's wheel file names (PEP 427)."""
    pins = []
    for rel in manifest.get("wheels", []):
        name = Path(rel).name
        parts = name[:-4].split("-") if name.endswith(".whl") else []
        if len(parts) not in (5, 6):
            raise BuildError(f"manifest wheel {rel!r} is not a wheel file name")
        pins.append((rel, parts[0], parts[1]))
    return pins


def _norm(dist: str) -> str:
    return re.sub(r"[-_.]+", "-", dist).lower()


def lock_hashes(lock_path: Path) -> dict[str, tuple[str, set[str]]]:
    """{normalized name: (version, {sha256, ...})} from a pip-compile --generate-hashes lock."""
    text = lock_path.read_text(encoding="utf-8")
    out = {}
    for m in re.finditer(r"^([A-Za-z0-9_.\-]+)==([^\s\\;]+)((?:\s*\\\s*\n\s*--hash=sha256:[0-9a-f]{64})+)", text, re.M):
        out[_norm(m.group(1))] = (m.group(2), set(re.findall(r"sha256:([0-9a-f]{64})", m.group(3))))
    return out


def check_versions(manifest: dict, pins, lock: dict) -> str:
    version = manifest.get("version")
    bl = addon_version()
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    if not (version == bl == pyproject):
        raise BuildError(f"versions disagree: manifest {version}, bl_info {bl}, pyproject.toml {pyproject}")
    for rel, dist, ver in pins:
        locked = lock.get(_norm(dist))
        if locked is None:
            raise BuildError(f"manifest wheel {rel} ({dist}) is not in requirements.lock")
        if locked[0] != ver:
            raise BuildError(f"manifest wheel {rel} is {dist} {ver} but requirements.lock pins {locked[0]}: "
                             "update the manifest's wheels")
    for lts in LTS_LOCKS:
        pinned = lock_hashes(ROOT / lts)
        for rel, dist, ver in pins:
            if not is_pure(rel) and wheel_tags(rel)[0] == "cp311" and pinned.get(_norm(dist), (ver,))[0] != ver:
                raise BuildError(f"manifest wheel {rel} is {dist} {ver} but {lts} pins {pinned[_norm(dist)][0]}: "
                                 "the Blender 4.x tests would run another version")
    return version


def sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def fetch_wheels(pins, lock: dict, dest: Path, wheel_dir: Path | None) -> None:
    """Put each pinned wheel in ``dest``: from ``wheel_dir`` if given, else pip download."""
    dest.mkdir(parents=True, exist_ok=True)
    if wheel_dir is not None:
        for rel, _dist, _ver in pins:
            src = wheel_dir / Path(rel).name
            if not src.is_file():
                raise BuildError(f"--wheel-dir {wheel_dir} has no {src.name}")
            shutil.copy2(src, dest / src.name)
    else:
        groups: dict[tuple[str, str, str], list] = {}  # one pip download per platform and Python
        for pin in pins:
            groups.setdefault(("", "", "") if is_pure(pin[0]) else wheel_tags(pin[0]), []).append(pin)
        for tags, group in groups.items():
            _pip_download(group, lock, dest, tags)
    for rel, dist, _ver in pins:
        path = dest / Path(rel).name
        if not path.is_file():
            raise BuildError(f"pip did not produce {path.name} (is the manifest's file name exact?)")
        if sha256(path) not in lock[_norm(dist)][1]:
            raise BuildError(f"{path.name}: sha256 does not match requirements.lock")


def _pip_download(pins, lock: dict, dest: Path, tags: tuple[str, str, str]) -> None:
    """pip download ``pins`` (hash-checked against ``lock``); ``tags`` (python, abi, platform) of a
    platform wheel ask for that wheel whatever this Python is, ('', '', '') for pure ones."""
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as req:
        for _rel, dist, ver in pins:
            hashes = " ".join(f"--hash=sha256:{h}" for h in sorted(lock[_norm(dist)][1]))
            req.write(f"{dist}=={ver} {hashes}\n")
    target = []
    if tags[0]:
        python, abi, platform = tags
        target = ["--implementation", python[:2], "--python-version", f"{python[2]}.{python[3:]}", "--abi", abi]
        for plat in platform.split("."):  # a compressed tag set: each one its own --platform
            target += ["--platform", plat]
    try:
        cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
               "--no-deps", "--only-binary=:all:", *target, "--require-hashes", "-r", req.name, "-d", str(dest)]
        r = subprocess.run(cmd, capture_output=True, text=True)
    finally:
        os.unlink(req.name)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise BuildError(f"pip download of the wheels failed: {last}")


def worth_trimming(path: Path, skip=VENDOR_SKIP, share: float = 0.01) -> bool:
    """True if the files ``skip`` matches are at least ``share`` of the wheel unpacked: a wheel
    rewritten is recompressed whole (llvmlite: 179 MB of library for 0.3 MB of tests)."""
    with zipfile.ZipFile(path) as z:
        infos = [i for i in z.infolist() if not i.is_dir()]
    total = sum(i.file_size for i in infos)
    return sum(i.file_size for i in infos if skip.search(i.filename)) >= share * max(total, 1)


def _record_hash(data: bytes) -> str:
    """A RECORD entry's hash (PEP 376/427: urlsafe base64 of the sha256, no padding)."""
    return "sha256=" + base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode("ascii")


def trim_wheel(path: Path, skip=VENDOR_SKIP) -> tuple[int, int]:
    """Rewrite the wheel ``path`` without the files ``skip`` matches, the others byte for byte in
    their order, and a RECORD listing exactly those (hash and size). Returns (files dropped,
    bytes dropped, uncompressed)."""
    with zipfile.ZipFile(path) as src:
        infos = src.infolist()
        record = next((i.filename for i in infos if i.filename.endswith(".dist-info/RECORD")), None)
        if record is None:
            raise BuildError(f"{path.name}: no .dist-info/RECORD (not a wheel?)")
        kept = [i for i in infos if not i.is_dir() and i.filename != record and not skip.search(i.filename)]
        dropped = [i for i in infos if not i.is_dir() and i.filename != record and skip.search(i.filename)]
        if not dropped:
            return 0, 0
        rows = io.StringIO()
        writer = csv.writer(rows, lineterminator="\n")
        partial = path.with_name(path.name + ".part")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
            for info in kept:
                data = src.read(info.filename)
                dst.writestr(info, data, zipfile.ZIP_DEFLATED)
                writer.writerow([info.filename, _record_hash(data), len(data)])
            writer.writerow([record, "", ""])
            dst.writestr(record, rows.getvalue(), zipfile.ZIP_DEFLATED)
    os.replace(partial, path)
    return len(dropped), sum(i.file_size for i in dropped)


def unpacked_size(zip_path: Path, python: str | None = "cp313") -> int:
    """Bytes on disk once Blender has installed ``zip_path``: its files, with each wheel it
    carries counted as its unpacked contents (what lands in the extensions' site-packages).
    Blender installs only the wheels of its own Python: ``python`` ('cp311', 'cp313') counts the
    pure wheels and that Python's, None the pure ones only (a platform without numba's wheels)."""
    total = 0
    with zipfile.ZipFile(zip_path) as z:
        for info in z.infolist():
            if info.filename.endswith(".whl"):
                if not is_pure(info.filename) and wheel_tags(info.filename)[0] != python:
                    total += info.file_size  # in the zip's folder, never unpacked
                    continue
                with zipfile.ZipFile(io.BytesIO(z.read(info.filename))) as w:
                    total += sum(i.file_size for i in w.infolist()) + info.file_size
            else:
                total += info.file_size
    return total


def copy_tree(src: Path, dst: Path, skip_dirs=SKIP_DIRS) -> None:
    for path in sorted(src.rglob("*")):
        rel = path.relative_to(src)
        if any(part in skip_dirs or part.startswith(".") for part in rel.parts) or path.suffix == ".pyc":
            continue
        if path.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, dst / rel)


def stage_package(dst: Path) -> None:
    """addon/phong_compare + phong_core/ (as phong_compare/phong_core/) into ``dst``."""
    copy_tree(ADDON, dst)
    copy_tree(CORE, dst / "phong_core", skip_dirs={"__pycache__"})
    if not (dst / "phong_core" / "__init__.py").is_file():
        raise BuildError(f"no phong_core package at {CORE}")


def find_blender_ext(explicit: str | None) -> Path:
    if explicit:
        path = Path(explicit)
    else:
        spec = importlib.util.find_spec("bpy")  # locates the wheel without importing Blender
        if spec is None or spec.origin is None:
            raise BuildError("bpy is not installed in this Python: run with .venv/bin/python, or pass --blender-ext")
        found = sorted(Path(spec.origin).parent.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
        if not found:
            raise BuildError(f"no blender_ext.py under {Path(spec.origin).parent}; pass --blender-ext")
        path = found[-1]
    if not path.is_file():
        raise BuildError(f"blender_ext.py not found at {path}")
    return path


def run_blender_ext(tool: Path, *args: str) -> str:
    r = subprocess.run([sys.executable, str(tool), *args], capture_output=True, text=True)
    out = (r.stdout + r.stderr).strip()
    if r.returncode != 0:
        lines = [ln for ln in out.splitlines() if ln.strip()]
        raise BuildError(f"blender_ext.py {args[0]} failed: {' | '.join(lines[-3:]) or 'no output'}")
    return out


def build_extension(stage: Path, tool: Path, out_zip: Path) -> None:
    """Blender's extension build, then every entry moved under one top-level folder
    ``phong_compare/`` (Blender 4.2+ finds the manifest in a single sub-folder): installed in
    Blender 3.4-4.1 as a legacy add-on, the same zip then unpacks into one package folder (its
    __init__ has bl_info; core.py imports the wheels in it) instead of scattering its modules
    and phong_core/ over the add-ons folder."""
    flat = out_zip.with_name(out_zip.name + ".flat")
    run_blender_ext(tool, "build", "--source-dir", str(stage), "--output-filepath", str(flat))
    try:
        with zipfile.ZipFile(flat) as src, zipfile.ZipFile(out_zip, "w", zipfile.ZIP_DEFLATED) as dst:
            for info in src.infolist():
                if not info.is_dir():  # a wheel is compressed already: stored, not deflated again
                    dst.writestr(f"{PACKAGE}/{info.filename}", src.read(info.filename),
                                 zipfile.ZIP_STORED if info.filename.endswith(".whl") else zipfile.ZIP_DEFLATED)
    finally:
        flat.unlink(missing_ok=True)
    run_blender_ext(tool, "validate", str(out_zip))


def build_legacy(stage: Path, wheels: Path, out_zip: Path) -> None:
    """A zip with the top-level folder phong_compare/, wheels unpacked into _vendor/."""
    with zipfile.ZipFile(out_zip, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(stage.rglob("*")):
            rel = path.relative_to(stage)
            if path.is_file() and rel.parts[0] != "wheels" and rel.name != "blender_manifest.toml":
                z.write(path, f"{PACKAGE}/{rel.as_posix()}")
        for whl in sorted(w for w in wheels.glob("*.whl") if is_pure(w.name)):
            with zipfile.ZipFile(whl) as w:
                for info in w.infolist():
                    if info.is_dir() or VENDOR_SKIP.search(info.filename):
                        continue
                    z.writestr(f"{PACKAGE}/_vendor/{info.filename}", w.read(info.filename), zipfile.ZIP_DEFLATED)


def build(out_dir: Path, wheel_dir: Path | None, blender_ext: str | None, legacy: bool = True,
          extension: bool = True) -> list[Path]:
    manifest = read_manifest()
    pins = wheel_pins(manifest)
    lock = lock_hashes(ROOT / "requirements.lock")
    version = check_versions(manifest, pins, lock)
    tool = find_blender_ext(blender_ext) if extension else None
    out_dir.mkdir(parents=True, exist_ok=True)
    outputs = []
    with tempfile.TemporaryDirectory(prefix="build_addon_") as tmp:
        stage = Path(tmp) / PACKAGE
        stage_package(stage)
        fetch_wheels(pins, lock, stage / "wheels", wheel_dir)
        for rel, _dist, _ver in pins:  # verified against the lock above; now only what runs
            if worth_trimming(stage / "wheels" / Path(rel).name):
                trim_wheel(stage / "wheels" / Path(rel).name)
        targets = []
        if extension:
            targets.append((out_dir / f"{PACKAGE}-{version}.zip", lambda p: build_extension(stage, tool, p)))
        if legacy:
            targets.append((out_dir / f"{PACKAGE}-{version}-legacy.zip",
                            lambda p: build_legacy(stage, stage / "wheels", p)))
        for final, make in targets:
            with atomic_path(final) as partial:  # in dist/ under its own name only when complete
                make(Path(partial))
            outputs.append(final)
    return outputs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=prog("scripts/build_addon.py"), description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "dist"), help="output folder (default: dist/)")
    ap.add_argument("--wheel-dir", help="take the wheels from this folder instead of downloading them")
    ap.add_argument("--blender-ext", help="path to Blender's blender_ext.py (default: the one in the bpy wheel)")
    ap.add_argument("--no-legacy", action="store_true", help="skip the Blender 3.4-4.1 zip")
    ap.add_argument("--no-extension", action="store_true", help="skip the Blender 4.2+ extension zip")
    args = ap.parse_args(argv)
    try:
        outputs = build(Path(args.out), Path(args.wheel_dir) if args.wheel_dir else None, args.blender_ext,
                        legacy=not args.no_legacy, extension=not args.no_extension)
    except BuildError as e:
        print(f"build_addon: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    for path in outputs:
        kind = "legacy add-on (Blender 3.4-4.1)" if path.name.endswith("-legacy.zip") else "extension (Blender 4.2+)"
        if kind.startswith("legacy"):
            print(f"{path}  [{kind}, {path.stat().st_size / 1e6:.1f} MB, {unpacked_size(path) / 1e6:.1f} MB installed]")
        else:
            print(f"{path}  [{kind}, {path.stat().st_size / 1e6:.1f} MB; installed: "
                  f"{unpacked_size(path, 'cp313') / 1e6:.0f} MB on Linux x86_64 with Blender 5 (numba), "
                  f"{unpacked_size(path, 'cp311') / 1e6:.0f} MB with Blender 4.2-4.5 (numba), "
                  f"{unpacked_size(path, None) / 1e6:.0f} MB elsewhere (numpy)]")
    return 0

