"""The built extension bundles numba and llvmlite for Linux x86_64: installed in the bpy module
(Blender 5.3, Python 3.13) with an empty user folder, the add-on's compiled backend loads them
from the extension's site-packages (this Python's own numba hidden: tests/support/addon_numba_child.py),
LLVM compiles a function, and Auto renders with numba. The zip's wheels are checked against the
manifest and requirements.lock in tests/addon/test_addon_build.py."""

from __future__ import annotations

import os
import sys

import pytest

from tests.support.addon_support import ROOT, built_zips, run_child  # noqa: F401  (fixture)

pytestmark = [pytest.mark.blender, pytest.mark.slow]

CHILD = ROOT / "tests" / "support" / "addon_numba_child.py"


@pytest.mark.skipif(not sys.platform.startswith("linux") or os.uname().machine != "x86_64",
                    reason="the zip bundles numba for Linux x86_64 only")
def test_installed_extension_loads_its_bundled_numba(built_zips, tmp_path):
    r = run_child([sys.executable, str(CHILD)], {"BLENDER_USER_RESOURCES": tmp_path / "user"},
                  {"zip": built_zips["extension"]}, tmp_path)
    assert r["errors"] == [], "\n".join(r["errors"]) + r["_log"]
    assert r["install"] == ["FINISHED"]
    site = os.path.join(r["extensions_dir"], ".local", "lib", "python{}.{}".format(*r["python"]), "site-packages")
    assert r["available"] and r["status"] == "", r["status"]
    assert r["numba_file"] == os.path.join(site, "numba", "__init__.py"), "numba did not load from the extension"
    assert r["llvmlite_file"] == os.path.join(site, "llvmlite", "__init__.py")
    assert r["njit"] == 41
    assert r["core_backend"] == ["numba", ""]
