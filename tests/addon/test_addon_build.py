"""scripts/build_addon.py (phong_tools.packaging.addon_build): the two zips, Blender's own manifest
validator, clean failures.

Contents are checked against the source tree and the manifest (not against the build script's
own lists); validation is Blender's blender_ext.py from the bpy wheel.
"""

from __future__ import annotations

import ast
import hashlib
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from tests.support.addon_support import ADDON, ROOT, build, built_zips  # noqa: F401  (fixture)

MANIFEST = tomllib.loads((ADDON / "blender_manifest.toml").read_text(encoding="utf-8"))


def blender_ext() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("bpy")
    found = sorted(Path(spec.origin).parent.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    assert found, "the bpy wheel ships blender_ext.py"
    return found[-1]


def validate(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(blender_ext()), "validate", str(path)],
                          capture_output=True, text=True, timeout=120)


def source_modules() -> set[str]:
    return {p.name for p in ADDON.glob("*.py")}


def test_manifest_source_passes_blenders_validator():
    r = validate(ADDON)
    assert r.returncode == 0 and "Success" in r.stdout, r.stdout + r.stderr


def test_built_extension_passes_blenders_validator(built_zips):
    r = validate(built_zips["extension"])
    assert r.returncode == 0 and "Success" in r.stdout, r.stdout + r.stderr


def test_extension_zip_holds_addon_core_and_manifest_wheels(built_zips):
    names = set(zipfile.ZipFile(built_zips["extension"]).namelist())
    # one top-level folder (Blender 4.2+ finds the manifest there; 3.4's legacy installer then
    # unpacks one package instead of scattering the modules)
    assert all(n.startswith("phong_compare/") for n in names), sorted(n for n in names if "/" not in n)
    names = {n.removeprefix("phong_compare/") for n in names}
    assert "blender_manifest.toml" in names
    assert source_modules() <= names
    core = {f"phong_core/{p.name}" for p in (ROOT / "phong_core").glob("*.py")}
    assert core <= names
    for wheel in MANIFEST["wheels"]:
        assert wheel.removeprefix("./") in names
    assert not any("__pycache__" in n or n.endswith(".pyc") or n.startswith("_vendor/") for n in names)


def _locked_wheels(dest: Path) -> dict[str, Path]:
    """The manifest's wheels as requirements.lock pins them (pip download --require-hashes)."""
    from phong_tools.packaging import addon_build

    pins = addon_build.wheel_pins(MANIFEST)
    addon_build.fetch_wheels(pins, addon_build.lock_hashes(ROOT / "requirements.lock"), dest, None)
    return {rel.removeprefix("./"): dest / Path(rel).name for rel, _d, _v in pins}


def _record(w: zipfile.ZipFile) -> dict[str, str]:
    import csv

    name = next(n for n in w.namelist() if n.endswith(".dist-info/RECORD"))
    return {row[0]: row[1] for row in csv.reader(w.read(name).decode("utf-8").splitlines()) if row}


def test_extension_wheels_are_the_locked_files_minus_what_never_runs(built_zips, tmp_path):
    """Each shipped wheel holds exactly the locked wheel's files but its coverage report and tests,
    byte for byte, and a RECORD whose hashes are those files'."""
    import base64

    z = zipfile.ZipFile(built_zips["extension"])
    for rel, locked_path in _locked_wheels(tmp_path).items():
        import io

        shipped = zipfile.ZipFile(io.BytesIO(z.read(f"phong_compare/{rel}")))
        locked = zipfile.ZipFile(locked_path)
        dropped = set(locked.namelist()) - set(shipped.namelist())
        assert set(shipped.namelist()) <= set(locked.namelist()), f"{rel}: files the locked wheel has not"
        assert all(re.search(r"/(htmlcov|tests?)/", n) for n in dropped), sorted(dropped)[:5]
        record = _record(shipped)
        files = [n for n in shipped.namelist() if not n.endswith("/")]  # llvmlite's, as downloaded, lists folders
        for name in files:
            data = shipped.read(name)
            if name.endswith(".dist-info/RECORD"):
                continue
            assert data == locked.read(name), f"{rel}: {name} differs from the locked wheel's"
            digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
            assert record[name] == f"sha256={digest}", f"{rel}: RECORD is wrong for {name}"
        assert set(record) == set(files)
        if "colour_science" in rel:
            assert any("/htmlcov/" in n for n in dropped), "the coverage report was expected in the locked wheel"


def _installed(z: zipfile.ZipFile, python: str | None) -> int:
    """Bytes on disk after Blender installs the zip: every file of it, and the wheels it unpacks
    for ``python`` (the pure ones and that Python's; None: a platform without numba's wheels)."""
    import io

    total = 0
    for info in z.infolist():
        total += info.file_size
        tag = info.filename.rsplit("-", 3)[-3] if info.filename.endswith(".whl") else None
        if tag is not None and (info.filename.endswith("-none-any.whl") or tag == python):
            total += sum(i.file_size for i in zipfile.ZipFile(io.BytesIO(z.read(info.filename))).infolist())
    return total


def test_extension_size_stays_within_its_bounds(built_zips):
    """Issue 14: the 9.2 MB extension unpacked to 97 MB, most of it colour-science's coverage report.
    Issue 25: numba and llvmlite for Linux x86_64 (two Pythons) add about 125 MB to the zip,
    and an install unpacks one Python's pair (llvmlite's library alone is 179 MB)."""
    z = zipfile.ZipFile(built_zips["extension"])
    platform_wheels = sum(i.file_size for i in z.infolist()
                          if i.filename.endswith(".whl") and not i.filename.endswith("-none-any.whl"))
    assert _installed(z, None) - platform_wheels <= 20e6, "the add-on and its pure wheels unpack to more than 20 MB"
    assert built_zips["extension"].stat().st_size <= 140e6
    for python in ("cp311", "cp313"):
        assert 150e6 < _installed(z, python) - _installed(z, None) <= 220e6, python
    assert sum(i.file_size for i in zipfile.ZipFile(built_zips["legacy"]).infolist()) <= 20e6


def test_numba_wheels_for_both_blender_pythons_and_the_lts_locks():
    """The manifest bundles numba and llvmlite for Blender 4.2-4.5 (cp311) and 5 (cp313) on Linux
    x86_64, at the versions every lock pins, and the locks' hashes cover those files."""
    from phong_tools.packaging import addon_build

    pins = [(rel, dist, ver) for rel, dist, ver in addon_build.wheel_pins(MANIFEST) if not rel.endswith("-none-any.whl")]
    got = {(dist, rel.split("-")[2]) for rel, dist, _ver in pins}
    assert got == {(d, py) for d in ("numba", "llvmlite") for py in ("cp311", "cp313")}, got
    assert all("manylinux" in rel and rel.endswith("_x86_64.whl") for rel, _d, _v in pins)
    for lock in ("requirements.lock", "requirements-bpy45.lock", "requirements-bpy42.lock"):
        text = (ROOT / lock).read_text(encoding="utf-8")
        for _rel, dist, ver in pins:
            assert re.search(rf"^{dist}=={re.escape(ver)} \\$", text, re.M), f"{lock} does not pin {dist}=={ver}"


def test_built_numba_wheels_match_the_locks_hashes(built_zips):
    z = zipfile.ZipFile(built_zips["extension"])
    for wheel in MANIFEST["wheels"]:
        if "llvmlite" in wheel:  # shipped as downloaded (worth_trimming): its hash is the lock's
            digest = hashlib.sha256(z.read("phong_compare/" + wheel.removeprefix("./"))).hexdigest()
            for lock in ("requirements.lock", "requirements-bpy45.lock", "requirements-bpy42.lock"):
                assert f"sha256:{digest}" in (ROOT / lock).read_text(encoding="utf-8"), (wheel, lock)


def test_legacy_zip_layout(built_zips):
    names = set(zipfile.ZipFile(built_zips["legacy"]).namelist())
    assert {f"phong_compare/{m}" for m in source_modules()} <= names
    assert "phong_compare/phong_core/render.py" in names
    assert "phong_compare/_vendor/colour/__init__.py" in names
    assert "phong_compare/_vendor/typing_extensions.py" in names
    assert "phong_compare/blender_manifest.toml" not in names
    assert not any(n.startswith(("phong_compare/_vendor/numba", "phong_compare/_vendor/llvmlite")) for n in names)
    assert not any("/htmlcov/" in n or "/tests/" in n or "/wheels/" in n for n in names)
    assert all(n.startswith("phong_compare/") for n in names)


def test_versions_agree():
    tree = ast.parse((ADDON / "__init__.py").read_text(encoding="utf-8"))
    bl_info = next(ast.literal_eval(n.value) for n in tree.body
                   if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "bl_info")
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    assert ".".join(map(str, bl_info["version"])) == MANIFEST["version"] == pyproject
    assert bl_info["blender"] == (3, 4, 0)
    assert MANIFEST["blender_version_min"] == "4.2.0"


def _no_zips(out: Path) -> list[str]:
    return sorted(p.name for p in out.glob("*.zip")) if out.exists() else []


def test_missing_wheels_fail_with_one_line_and_no_output(tmp_path):
    empty = tmp_path / "wheels"
    empty.mkdir()
    out = tmp_path / "dist"
    r = build(out, "--wheel-dir", str(empty))
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("build_addon: error:") and "colour_science" in lines[0]
    assert _no_zips(out) == []


def test_tampered_wheel_is_refused(tmp_path, built_zips):
    wheels = tmp_path / "wheels"
    wheels.mkdir()
    z = zipfile.ZipFile(built_zips["extension"])
    for wheel in MANIFEST["wheels"]:
        data = z.read("phong_compare/" + wheel.removeprefix("./"))
        (wheels / Path(wheel).name).write_bytes(data[:-1] + bytes([data[-1] ^ 1]) if "colour" in wheel else data)
    out = tmp_path / "dist"
    r = build(out, "--wheel-dir", str(wheels))
    assert r.returncode == 1 and "sha256 does not match requirements.lock" in r.stderr
    assert _no_zips(out) == []


def test_missing_blender_ext_fails_cleanly(tmp_path):
    out = tmp_path / "dist"
    r = build(out, "--blender-ext", str(tmp_path / "nope.py"), "--no-legacy")
    assert r.returncode == 1 and r.stderr.startswith("build_addon: error: blender_ext.py not found")
    assert _no_zips(out) == []


@pytest.mark.parametrize("bad", ["wheels = [\"./wheels/colour_science-9.9.9-py3-none-any.whl\"]"])
def test_manifest_wheel_version_must_match_the_lock(bad):
    from phong_tools.packaging import addon_build

    manifest = {**MANIFEST, **tomllib.loads(bad)}
    lock = addon_build.lock_hashes(ROOT / "requirements.lock")
    with pytest.raises(addon_build.BuildError, match=r"is colour_science 9.9.9 but requirements.lock pins \d"):
        addon_build.check_versions(manifest, addon_build.wheel_pins(manifest), lock)
