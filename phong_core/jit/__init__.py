"""The compiled backend (numba): the renderer's raster, interpolation, lighting and fog as
one compiled loop per band of rows (kernels.py), chosen with ``RenderSettings.backend``.

    'numpy'  the vectorized reference (render.py and its stages);
    'numba'  the compiled loops; an error when numba cannot be imported;
    'auto'   numba where it can be imported, numpy otherwise.

numba is optional: nothing here imports it until a render asks for the backend, and
``status()`` says why it is not available (the add-on shows that in its panel). The
machine code is cached on disk by numba (``cache=True``): numba 0.68 keys each entry by the
SHA-256 of kernels.py's source, numba's version and the CPU it was compiled for, so a cache
from another version of the kernels or of numba is never used (every loop lives in
kernels.py and calls nothing compiled elsewhere, so its source decides its code). The
cache directory is numba's (``__pycache__`` beside kernels.py, else a user-wide one, or
NUMBA_CACHE_DIR). A first run compiles every loop of the dtype it renders in (about 30 s
per dtype on the shared 2-core machine; ``warmup.warm()`` does both dtypes).
"""

from __future__ import annotations

import functools
import os
import threading
import time

BACKENDS = ("numpy", "numba", "auto")


# numba's threading layer: OpenMP, not TBB. numba loads the system's libtbb for TBB, and the bpy
# module's OpenVDB (linked against Blender's own TBB) then fails to import in the same process
# ("undefined symbol ... tbb ... wait_tree_vertex"); OpenMP (libgomp) is thread-safe like TBB.
# numba takes only a whole ordering of its three layers: TBB goes last, after workqueue (the
# fallback where libgomp is missing), so it is reached only where neither loads.
THREADING_LAYERS = ("omp", "workqueue", "tbb")


def _no_tbb() -> None:
    """Keep numba off TBB, unless the user chose a layer (NUMBA_THREADING_LAYER)."""
    if os.environ.get("NUMBA_THREADING_LAYER"):
        return
    os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", " ".join(THREADING_LAYERS))
    import numba  # noqa: PLC0415 - it may have been imported before this module set the variable

    numba.config.THREADING_LAYER_PRIORITY = list(THREADING_LAYERS)


_LOCK = threading.Lock()


@functools.cache
def _load():
    with _LOCK:  # once, also when preload's thread and a render ask together
        return _load_once()


def _load_once():
    """(kernels module or None, reason, seconds the import took)."""
    t0 = time.perf_counter()
    try:
        _no_tbb()
        from . import kernels  # noqa: PLC0415 - numba is optional and slow to import
    except Exception as e:  # ImportError, or numba failing to load its LLVM library
        return None, f"numba could not be loaded: {type(e).__name__}: {e}".splitlines()[0], time.perf_counter() - t0
    return kernels, "", time.perf_counter() - t0


def available() -> bool:
    return _load()[0] is not None


def status() -> str:
    """'' when numba loads, else a one-line reason."""
    return _load()[1]


def loaded():
    """The kernels module (an error naming the reason when numba cannot load)."""
    mod, reason, _ = _load()
    if mod is None:
        raise RuntimeError(f"backend 'numba': {reason}")
    return mod


def preload() -> None:
    """Import numba and load numba's cached machine code on a daemon thread, while the caller
    goes on (the CLI reads the scene file meanwhile): numba's import and its first cache load,
    which initializes LLVM's code generator, cost a whole process about half a second. Errors
    stay for ``status()`` to tell, as without it."""
    def run():
        mod = _load()[0]
        if mod is not None:
            try:
                mod.warm()
            except Exception:  # noqa: BLE001 - the render's own call reports a broken cache
                pass

    threading.Thread(target=run, name="phong-jit-preload", daemon=True).start()


def resolve(backend: str) -> str:
    """The backend a render uses for ``backend`` ('numpy', 'numba' or 'auto')."""
    if backend not in BACKENDS:
        raise ValueError(f"backend {backend!r} is not one of {list(BACKENDS)}")
    if backend == "auto":
        return "numba" if available() else "numpy"
    if backend == "numba":
        loaded()  # a clear error when numba cannot load
    return backend
