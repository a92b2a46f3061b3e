"""Where the add-on finds the core renderer (``phong_core``) and its bundled dependencies.

Three layouts, one import (``from .core import pc``; sub-modules with ``core.module('compare')``):

- built zip (legacy add-on or 4.2+ extension): ``scripts/build_addon.py`` copies the core into
  this package as the sub-package ``phong_compare/phong_core/`` (relative import, so the add-on
  never clashes with another ``phong_core`` on ``sys.path``);
- repository checkout (the project's venv, where ``make venv`` installs the checkout, or a
  Blender executable running a script after scripts/blender_bootstrap.py): ``phong_core`` is an
  importable top-level package;
- the dependencies Blender does not ship (colour-science, typing-extensions; numba and llvmlite
  for the compiled backend, Linux x86_64 only): the 4.2+ extension gets them from the wheels its
  manifest lists (Blender installs those of its platform and Python itself);
  the legacy zip carries them unpacked in ``phong_compare/_vendor/``, which ``add_vendor_path``
  makes importable with a finder for exactly those top-level names, placed after Python's own
  finders (so a copy the user installed in Blender's Python wins). ``sys.path`` is never edited.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
VENDOR_DIR = PACKAGE_DIR / "_vendor"


def _load_core():
    if (PACKAGE_DIR / "phong_core" / "__init__.py").is_file():
        return importlib.import_module(".phong_core", __package__)
    if _importable("phong_core"):
        return importlib.import_module("phong_core")
    raise ImportError(
        f"phong_core not found: neither {PACKAGE_DIR / 'phong_core'} (built zip) nor an importable phong_core "
        "(a checkout: run `make venv`, or start Blender scripts through scripts/blender_bootstrap.py); "
        "build the add-on with scripts/build_addon.py")


def _importable(name: str) -> bool:
    return importlib.util.find_spec(name) is not None


class _VendorFinder(importlib.abc.MetaPathFinder):
    """Finds the top-level packages bundled in ``_vendor/`` (and only those); their submodules
    are found through the packages' own ``__path__`` as usual."""

    def __init__(self, folder: Path):
        self.folder = str(folder)
        self.names = {p.name.removesuffix(".py") for p in folder.iterdir()
                      if (p.is_dir() and (p / "__init__.py").is_file()) or p.suffix == ".py"}

    def find_spec(self, fullname, path=None, target=None):
        if path is not None or fullname not in self.names:
            return None
        return importlib.machinery.PathFinder.find_spec(fullname, [self.folder])


class _WheelFinder(importlib.abc.MetaPathFinder):
    """Finds the top-level packages of the pure-Python wheels in ``wheels/`` (the extension zip's,
    which Blender 4.2+ installs itself) inside the wheel files (zipimport): the same zip then runs
    when Blender 3.4-4.1 installs it as a legacy add-on."""

    def __init__(self, wheels):
        import zipfile  # noqa: PLC0415
        import zipimport  # noqa: PLC0415

        self.folder = str(WHEELS_DIR)
        self.importers = {}
        for whl in wheels:
            with zipfile.ZipFile(whl) as z:
                names = z.namelist()
            for n in names:
                top = n.split("/")[0]
                if n == f"{top}/__init__.py" or ("/" not in n and n.endswith(".py")):
                    self.importers.setdefault(top.removesuffix(".py"), zipimport.zipimporter(str(whl)))

    def find_spec(self, fullname, path=None, target=None):
        if path is not None or fullname not in self.importers:
            return None
        return self.importers[fullname].find_spec(fullname)


WHEELS_DIR = PACKAGE_DIR / "wheels"


def add_vendor_path() -> bool:
    """Make the legacy zip's unpacked dependencies importable (or, without them, the extension
    zip's wheels where Blender did not install them: before 4.2). True if either exists."""
    if not VENDOR_DIR.is_dir():
        # the pure-Python ones only: numba's and llvmlite's compiled wheels cannot run from a zip
        # (and are for Blender 4.2+'s Python), so Blender 3.4-4.1 render with numpy
        wheels = sorted(WHEELS_DIR.glob("*-none-any.whl")) if WHEELS_DIR.is_dir() else []
        if not wheels:
            return False
        if not any(isinstance(f, _WheelFinder) and f.folder == str(WHEELS_DIR) for f in sys.meta_path):
            sys.meta_path.append(_WheelFinder(wheels))
        return True
    if not any(isinstance(f, _VendorFinder) and f.folder == str(VENDOR_DIR) for f in sys.meta_path):
        sys.meta_path.append(_VendorFinder(VENDOR_DIR))
    return True


MOCKED_BY_COLOUR = {"scipy", "matplotlib", "mpl_toolkits"}


def scrub_colour_mocks() -> list[str]:
    """Remove the stand-ins colour-science puts in ``sys.modules`` for missing optional packages.

    colour-science 0.4.7 stores ``unittest.mock.MagicMock`` objects as ``sys.modules['scipy']``,
    ``['scipy.interpolate']`` (colour/algebra/interpolation.py) and ``matplotlib.*`` /
    ``mpl_toolkits.*`` (colour/plotting/__init__.py) when those packages are absent, as they are
    in Blender. Left there, any other add-on (or script) in the same Blender that does
    ``import scipy`` would silently get a MagicMock instead of an ImportError. colour keeps its
    own references, so dropping the entries does not affect it. Returns the names removed.
    """
    from unittest import mock  # noqa: PLC0415

    removed = [name for name, m in list(sys.modules.items())
               if name.split(".")[0] in MOCKED_BY_COLOUR and isinstance(m, mock.NonCallableMock)]
    for name in removed:
        del sys.modules[name]
    return removed


def import_colour():
    """colour-science, imported quietly (its missing-optional warnings) and then scrubbed."""
    import warnings  # noqa: PLC0415

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import colour  # noqa: PLC0415
    except ImportError as e:
        raise ImportError(f"colour-science is not importable in this Blender's Python ({e}): install the zip "
                          "built by scripts/build_addon.py, which bundles it") from None
    finally:
        scrub_colour_mocks()
    return colour


def warm_up() -> None:
    """Import colour-science (1.3 s in Blender 3.4 unpacked, 3.8 s from a wheel) once, on the
    main thread from a one-shot timer shortly after the add-on is enabled with a UI, so the first
    Compare does not wait for it. Not in a Python thread: Blender 3.4 crashed (segfault in the
    import's compile) when Build ran on the main thread meanwhile."""
    import bpy  # noqa: PLC0415

    def run():
        try:
            import_colour()
        except ImportError:
            pass  # Compare says it, when pressed
        return None

    if not bpy.app.timers.is_registered(run):
        bpy.app.timers.register(run, first_interval=1.0)


def module(name: str):
    """A core sub-module by name ('compare', 'colour', ...), from whichever copy ``pc`` is."""
    return importlib.import_module(f"{pc.__name__}.{name}")


def layout() -> str:
    """'vendored' (built zip) or 'checkout' (development), for the UI and the tests."""
    return "vendored" if pc.__name__ != "phong_core" else "checkout"


add_vendor_path()
pc = _load_core()
