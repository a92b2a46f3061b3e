"""Writing files so that a crash never leaves a partial one: the project's one atomic write.

Everything the project writes (scene files, images, reports, .blend files, plots) goes to a
temporary name in the target's own folder and is renamed over the target once complete
(``os.replace`` is atomic within one file system), so a reader sees the old file or the whole
new one. The temporary name is hidden (``.NAME.XXXX.tmp``) and removed on any failure,
including KeyboardInterrupt and SIGTERM turned into an exception (phong_core.cli): the name is
chosen first and the file created inside the ``try`` that removes it, so no moment exists at
which a signal's exception leaves it behind.

    atomic_write(path, lambda f: f.write(data))   # a writer that takes an open binary file
    with atomic_path(path) as tmp:                 # a writer that takes a file name
        image.save(tmp)                            #   (OpenImageIO, matplotlib, Blender)
    write_text(path, text) / write_bytes(path, data)
"""

from __future__ import annotations

import contextlib
import itertools
import os
import secrets
from pathlib import Path


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# the temporary file is created 0600; a finished file gets the permissions open() would have given it
_FILE_MODE = 0o666 & ~_current_umask()
_COUNTER = itertools.count()


class WriteError(OSError):
    """A file could not be written; the message names the file and the reason."""


def _temporary(path: Path) -> str:
    """A fresh temporary name beside ``path`` (not created yet): unpredictable, and unique to this
    process (pid, counter) so that no other writer can hold it. Keeps the suffix: writers that
    pick a format from the name (OpenImageIO, matplotlib) need it."""
    if not path.parent.is_dir():
        raise WriteError(f"cannot write {str(path)!r}: directory {str(path.parent)!r} does not exist")
    return str(path.with_name(f".{path.name}.{os.getpid()}-{next(_COUNTER)}-{secrets.token_hex(4)}.tmp{path.suffix}"))


def _create(tmp: str, path: Path) -> None:
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o600)
    except OSError as e:
        raise WriteError(f"cannot write {str(path)!r}: {e.strerror or e}") from None
    os.close(fd)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary file name beside ``path``; rename it over ``path`` when the block ends
    without an exception, remove it otherwise."""
    path = Path(path)
    tmp = _temporary(path)
    try:
        _create(tmp, path)  # inside the try: whenever an exception comes, the file is removed
        yield tmp
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path, write) -> None:
    """Call ``write(fileobj)`` on a temporary binary file beside ``path``, flush it to disk, then
    rename it over ``path``."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())


def write_bytes(path, data: bytes) -> None:
    atomic_write(path, lambda f: f.write(data))


def write_text(path, text: str) -> None:
    atomic_write(path, lambda f: f.write(text.encode("utf-8")))


NPZ_LEVEL = 1  # zlib level of the .npz files written (numpy's savez_compressed uses 6)


def save_npz(file, level: int = NPZ_LEVEL, **arrays) -> None:
    """np.savez_compressed's format (``np.load`` reads it the same, the arrays bit for bit) at
    zlib ``level`` (0: stored, not compressed). ``file``: a path or an open binary file. Level 1
    writes a render's float32 RGBA 3-4x faster than numpy's level 6, the file ~10% larger."""
    import zipfile  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415
    from numpy.lib import format as npy  # noqa: PLC0415

    if not 0 <= int(level) <= 9:
        raise ValueError(f"npz compression level must be 0-9, got {level!r}")
    method = zipfile.ZIP_STORED if level == 0 else zipfile.ZIP_DEFLATED
    with zipfile.ZipFile(file, mode="w", compression=method, compresslevel=None if level == 0 else int(level),
                         allowZip64=True) as zf:
        for name, value in arrays.items():
            with zf.open(name + ".npy", "w", force_zip64=True) as f:
                npy.write_array(f, np.asanyarray(value), allow_pickle=False)
