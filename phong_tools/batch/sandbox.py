"""The batch's Blender workers in a sandbox (bubblewrap), where the system has one.

The worker's own guard (phong_compare/external.py) refuses files a .blend reads outside its
folder; the sandbox is the second layer, for whatever the guard does not know: the worker sees
a read-only view of the system's programs and libraries (/usr), of the project's Python and
checkout and of the input folders, one writable folder (the batch's --out), a private /tmp, no
home folder, no /etc beyond the dynamic linker's cache, and no network. A .blend that makes
Blender read the system's password file finds nothing there.

``prefix(...)`` is the bubblewrap command line that goes in front of the worker's, or None when
the sandbox is off or unavailable; ``status(mode)`` says which, for the report.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

MODES = ("auto", "on", "off")
HOW_TO_GET = "install bubblewrap (apt-get install bubblewrap; make test does, as root)"


@functools.cache
def available() -> str | None:
    """None when bubblewrap runs here, else why not."""
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        return f"bubblewrap not found: {HOW_TO_GET}"
    try:
        p = subprocess.run([bwrap, *_system(), "--", "true"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"bubblewrap does not run here ({e})"
    if p.returncode != 0:
        return f"bubblewrap does not run here: {p.stderr.strip()[:200]}"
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
             "/etc/alternatives", "--proc", "/proc", "--dev", "/dev",
             "--tmpfs", "/tmp", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--die-with-parent",
             "--setenv", "HOME", "/tmp"]
    return args


def prefix(mode: str, read_only, writable: Path, cache: Path, chdir: Path) -> list[str] | None:
    """The bubblewrap prefix for a worker, or None (``mode`` off, or auto without bubblewrap).
    ``read_only``: the folders it may read (inputs); ``writable``: the batch's output folder;
    ``cache``: a folder inside it kept between workers (Mesa's shader cache: EEVEE compiles once)."""
    if mode == "off":
        return None
    why = available()
    if why is not None:
        if mode == "on":
            raise RuntimeError(f"--sandbox on: {why}")
        return None
    ro = {Path(sys.base_prefix).resolve(), Path(sys.prefix).resolve(), Path(__file__).resolve().parents[2]}
    ro |= {Path(p).resolve() for p in read_only}
    args = ["bwrap", *_system()]
    for folder in sorted(ro):
        if not str(folder).startswith("/usr"):
            args += ["--ro-bind", str(folder), str(folder)]
    cache.mkdir(parents=True, exist_ok=True)
    args += ["--bind", str(writable.resolve()), str(writable.resolve()),
             "--setenv", "XDG_CACHE_HOME", str(cache.resolve()), "--chdir", str(chdir.resolve()), "--"]
    return args


def status(mode: str) -> str:
    if mode == "off":
        return "off (--sandbox off)"
    why = available()
    return "bubblewrap" if why is None else f"none: {why}"
