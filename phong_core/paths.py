"""Paths as the kernel opens them, and names made safe to show: the project's one place for both.

``opened(path)`` is what a program that opens ``path`` reads: the real path (``os.path.realpath``)
of the path exactly as given, every symbolic link resolved where it stands, so ``D/lnk/../x``
with ``lnk`` a link to a folder elsewhere is ``x`` beside that folder's target, as the kernel
walks it. Collapsing ``..`` as text first (``os.path.normpath``) would make it ``D/x`` and let the
read escape. Blender opens some paths as given (the Geometry Nodes import nodes) and tidies
others as text before opening them (``//`` paths, images): ``candidates(path)`` gives both
readings, and a path is inside the allowed folders only if every reading is. The file guard
(phong_compare/external.py), the sandbox's binds (phong_tools/batch/sandbox.py) and the batch's
``--resume`` dependencies use these functions and no other resolution.

``within(real, folders)`` compares whole path components: ``/a/bc`` is not inside ``/a/b``.

``printable(text)`` escapes what a terminal, a CSV or a log line would act on or mangle:
control characters (C0, DEL, C1: newlines, ANSI and OSC escape sequences), the Unicode format
and separator characters that reorder or split a line (U+202E, U+2028, ...; every character
Python's ``str.isprintable`` refuses), and the bytes of a
file name that is not UTF-8 (Python keeps them as lone surrogates, which no UTF-8 writer
accepts): each becomes ``\\xNN``, ``\\uNNNN`` or ``\\U0010NNNN``, so the text stays one line,
readable, and encodable.
"""

from __future__ import annotations

import hashlib
import os
import stat

def opened(path) -> str:
    """The real path of ``path`` as the kernel resolves it (links first, then ``..``)."""
    return candidates(path)[0]


def candidates(path) -> tuple[str, ...]:
    """The real paths ``path`` may be read as: as given, and tidied as text first (what Blender
    does to some paths before opening them). One entry when both agree."""
    raw = os.fsdecode(path)
    if not os.path.isabs(raw):
        raw = os.path.join(os.getcwd(), raw)
    # "//" at the start is POSIX's implementation-defined root; Linux treats it as "/"
    first = os.path.realpath(raw)
    second = os.path.realpath(os.path.normpath(raw))
    return (first,) if first == second else (first, second)


def folder(path) -> str:
    """An allowed folder as a real path: any path prefix, existing or not (the part that exists
    resolved, the rest kept as text)."""
    return opened(path).rstrip(os.sep) or os.sep


def within(real: str, folders) -> bool:
    """Whether the real path ``real`` is one of ``folders`` (real paths) or inside one."""
    for f in folders:
        f = f.rstrip(os.sep) or os.sep
        if real == f or real.startswith(f if f == os.sep else f + os.sep):
            return True
    return False


def exists(real: str) -> bool:
    """Whether something is there to read (a dangling link or a missing file: nothing is)."""
    try:
        os.stat(real)
    except FileNotFoundError:
        return False
    except NotADirectoryError:
        return False
    except OSError:
        return True  # there, but not examinable (permission, a loop): treated as existing
    return True


def printable(text) -> str:
    """``text`` with every character a terminal, CSV or log would act on escaped (module doc)."""
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    text = str(text)
    if text.isprintable() and text.isascii():
        return text
    out = []
    for ch in text:
        o = ord(ch)
        if 0xDC80 <= o <= 0xDCFF:  # a byte of a non-UTF-8 file name (surrogateescape)
            out.append(f"\\x{o - 0xDC00:02x}")
        elif not ch.isprintable():  # Python's definition: categories C*, Z* but the space
            out.append(f"\\x{o:02x}" if o < 0x100 else f"\\u{o:04x}" if o < 0x10000 else f"\\U{o:08x}")
        else:
            out.append(ch)
    return "".join(out)


def digest(path) -> str | None:
    """What a file read through ``path`` is now, for the batch's --resume: the SHA-256 of the
    file; for a folder (a cache), of its listing (relative names, sizes and modification times,
    recursively, no link followed); None when nothing is there."""
    real = opened(path)
    h = hashlib.sha256()
    try:
        if os.path.isdir(real):
            for root, dirs, files in os.walk(real):
                dirs.sort()
                for n in sorted(files):
                    st = os.lstat(os.path.join(root, n))
                    h.update(os.fsencode(os.path.relpath(os.path.join(root, n), real)) + b"\0")
                    h.update(f"{st.st_size}:{st.st_mtime_ns}\0".encode())
            return "folder:" + h.hexdigest()
        # non-blocking: a FIFO put there since is opened at once, and never read
        fd = os.open(real, os.O_RDONLY | os.O_NONBLOCK)
        with open(fd, "rb", closefd=True) as f:
            mode = os.fstat(fd).st_mode
            if not stat.S_ISREG(mode):
                return f"special:{stat.S_IFMT(mode):o}"
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    except (FileNotFoundError, NotADirectoryError):
        return None
    return h.hexdigest()


def shown(path: str, real: str) -> str:
    """A path as a file gives it, and where it leads when links or '..' take it elsewhere."""
    return printable(path) + ("" if real == path else f" (that is {printable(real)})")


def refused_message(blend: str, refusals: list[str], folders) -> str:
    """The one line of a file's refused reads (the file guard's, and the batch's check of what a
    sandboxed worker could not see)."""
    n = len(refusals)
    where = ", ".join(printable(f) for f in folders) or "none"
    return (f"{printable(blend)}: {n} {'read' if n == 1 else 'reads'} refused: " + "; ".join(refusals)
            + f" (allowed: {where}; --allow-dir DIR allows another folder)")


def outside(owner: str, path: str, folders, seen: set | None = None) -> list[str]:
    """The refusals (strings for refused_message) of one path a file names, read as it will be
    (candidates), where a reading exists outside ``folders``; [] when none does. ``seen``: real
    paths refused already (each is named once, by the first datablock that reads it)."""
    seen = set() if seen is None else seen
    out = []
    for real in candidates(path):
        if not first_mention(seen, owner, real) or not exists(real) or within(real, folders):
            continue
        out.append(f"{printable(owner)} reads {shown(path, real)}, outside the allowed folders")
    return out


# Blender's own list of a file's paths (bpy.utils.blend_paths) does not say which datablock names one
UNNAMED_OWNER = "a path of the file"


def first_mention(seen: set, owner: str, real: str) -> bool:
    """Whether (owner, real) is new in ``seen`` (which it joins): each datablock reading a file is
    named once, and Blender's unnamed entry only for a file no datablock names."""
    if (owner, real) in seen or (owner == UNNAMED_OWNER and real in seen):
        return False
    seen.update({(owner, real), real})
    return True
