"""The batch's Blender workers in a sandbox (bubblewrap): the boundary a hostile .blend meets.

The worker's own guard (phong_compare/external.py) refuses, early and with a clear message,
files a .blend reads outside its folder; the sandbox is the wall for whatever the guard does not
know. The worker runs in new PID, network, IPC and UTS namespaces (``/proc`` shows the sandbox's
own processes only, so ``/proc/<pid>/root`` of a host process does not exist in it), in a new
session, dies with the batch, holds no capability (bubblewrap started as root would otherwise
keep them all, and with them the right to remount a read-only bind writable) and gets no new
privileges. It sees a read-only view of the system's programs and libraries (/usr), of the
project's Python and checkout and of the inputs (the folders the user named the .blend files
in, ``--allow-dir``, and each .blend where a link leads), one writable folder (the batch's
``--out``), a private /tmp, a minimal /dev, no home folder, no /etc beyond the dynamic linker's
cache, no network, and a cleared environment holding only what the worker needs (``ENVIRONMENT``
and the Mesa / Vulkan / locale prefixes of ``ENVIRONMENT_PREFIXES``): the caller's secrets stay
outside.

``prefix(...)`` is the bubblewrap command line that goes in front of the worker's (ending in
``--``), or None when the sandbox is off; ``command(prefix, env, cmd)`` the whole command line
with the worker's environment set inside; ``status(mode)`` says which, for the report. Where
bubblewrap is missing or cannot make its namespaces, the batch stops with one line unless
``--sandbox off`` was given: running a stranger's file unsandboxed is never a default.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

from phong_core import paths

MODES = ("auto", "on", "off")
HOW_TO_GET = "install bubblewrap (apt-get install bubblewrap; make test does, as root)"
OFF_HINT = "or run the workers unsandboxed with --sandbox off"
# what a worker needs of the caller's environment (everything else is cleared)
ENVIRONMENT = ("PATH", "LANG", "LANGUAGE", "TZ", "PYTHONPATH", "PYTHONHASHSEED", "PYTHONDONTWRITEBYTECODE",
               "PYTHONIOENCODING", "PYTHONUTF8", "OCIO", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
               "VK_ICD_FILENAMES", "VK_DRIVER_FILES", "GALLIUM_DRIVER", "EGL_PLATFORM",
               "__EGL_VENDOR_LIBRARY_FILENAMES", "__GLX_VENDOR_LIBRARY_NAME", "PHONG_WORKER_FD")
ENVIRONMENT_PREFIXES = ("LC_", "MESA_", "LIBGL_", "LP_")


@functools.cache
def available() -> str | None:
    """None when bubblewrap runs here, else why not."""
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        return "bubblewrap is not installed"
    try:
        p = subprocess.run([bwrap, *_system(), "--", "true"], capture_output=True, text=True, timeout=30,
                           env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")})
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"bubblewrap does not run here ({e})"
    if p.returncode != 0:
        return f"bubblewrap cannot make its namespaces here: {' '.join(p.stderr.split())}"
    return None


def _system() -> list[str]:
    args = ["--ro-bind", "/usr", "/usr"]
    for top in ("bin", "sbin", "lib", "lib32", "lib64", "libx32"):
        host = Path("/") / top
        if host.is_symlink():
            args += ["--symlink", os.readlink(host), f"/{top}"]
        elif host.is_dir():
            args += ["--ro-bind", str(host), f"/{top}"]
    # /etc: only the dynamic linker's cache and the alternatives links (Debian points some libraries there)
    args += ["--ro-bind-try", "/etc/ld.so.cache", "/etc/ld.so.cache", "--ro-bind-try", "/etc/alternatives",
             "/etc/alternatives", "--proc", "/proc", "--dev", "/dev", "--tmpfs", "/tmp",
             "--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try",
             "--new-session", "--die-with-parent", "--cap-drop", "ALL", "--clearenv"]
    return args


def environment(env: dict) -> dict:
    """What of ``env`` a sandboxed worker gets (ENVIRONMENT, ENVIRONMENT_PREFIXES)."""
    return {k: v for k, v in env.items() if k in ENVIRONMENT or k.startswith(ENVIRONMENT_PREFIXES)}


def command(prefix: list[str] | None, env: dict, cmd: list[str]) -> tuple[list[str], dict]:
    """(argv, environment for Popen) of ``cmd`` run with ``env``: with a sandbox ``prefix``, the
    environment is cleared inside and only ``environment(env)`` set again (and bubblewrap itself
    gets no more than that)."""
    if not prefix:
        return list(cmd), dict(env)
    keep = environment(env)
    sets = [a for k, v in sorted(keep.items()) for a in ("--setenv", k, v)]
    assert prefix[-1] == "--"
    return [*prefix[:-1], *sets, "--", *cmd], {k: keep[k] for k in keep if k == "PATH"}


def prefix(mode: str, read_only, writable: Path, cache: Path, chdir: Path) -> list[str] | None:
    """The bubblewrap prefix for a worker, or None (``mode`` off). ``read_only``: the paths it may
    read (input folders, linked .blend files; real paths taken here with phong_core.paths, the
    reading the guard uses; missing ones skipped); ``writable``: the batch's output folder;
    ``cache``: a folder inside it kept between workers (Mesa's shader cache: EEVEE compiles once).
    RuntimeError (one line) when the sandbox is asked for (on, or auto) and cannot run."""
    if mode == "off":
        return None
    why = available()
    if why is not None:
        raise RuntimeError(f"the workers' sandbox cannot run here: {why}; {HOW_TO_GET}, {OFF_HINT}")
    ro = {paths.folder(sys.base_prefix), paths.folder(sys.prefix), paths.folder(Path(__file__).resolve().parents[2])}
    ro |= {paths.folder(p) for p in read_only}
    args = ["bwrap", *_system()]
    out = paths.folder(writable)
    # read-only binds, the writable --out, then read-only inputs inside --out (a later bind wins)
    binds = sorted((r for r in ro if not paths.within(r, ["/usr"]) and paths.exists(r)),
                   key=lambda r: (paths.within(r, [out]), r))
    for real in binds:
        if paths.within(real, [out]) and "--bind" not in args:
            args += ["--bind", out, out]
        args += ["--ro-bind", real, real]
    cache.mkdir(parents=True, exist_ok=True)
    if "--bind" not in args:
        args += ["--bind", out, out]
    args += ["--setenv", "HOME", "/tmp", "--setenv", "TMPDIR", "/tmp",
             "--setenv", "XDG_CACHE_HOME", paths.folder(cache), "--chdir", paths.folder(chdir), "--"]
    return args


def status(mode: str) -> str:
    if mode == "off":
        return "off (--sandbox off)"
    why = available()
    return "bubblewrap" if why is None else f"none: {why}"
