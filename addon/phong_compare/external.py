"""What a .blend reads besides itself, and the guard that refuses files outside its folder.

A .blend can make Blender read other files without any Python: linked libraries, images, fonts,
sounds, movie clips, volumes, caches (Alembic/USD, point caches, fluid caches, mesh caches),
IES and OSL script files of shader nodes, and the Geometry Nodes import nodes (Import Text, OBJ,
PLY, STL, CSV, VDB, ...), which turn any file, the system's password file included, into
geometry. Disabling scripts covers none of these. A file from a stranger is therefore checked
before Blender evaluates it:

1. ``prescan(path)`` links the file's datablocks into an empty session (linking reads no
   image, evaluates no modifier and runs no import node) and lists every external path they
   name, each with the datablock or node that names it;
2. after the real open, ``blend_paths()`` (Blender's own list, ``bpy.utils.blend_paths``) is
   checked again, for anything the first list does not know.

``check(paths, allowed)`` refuses, with one line naming the datablock or node, a path outside
the allowed folders (the .blend's own folder by default; the batch's ``--allow-dir`` adds
more), a path that is not a regular file (a FIFO would hang the worker, a device would never
end), and an import node whose path comes from a link (it cannot be checked before
evaluation). Missing files are allowed: nothing is read. The batch also runs its workers in a
sandbox where the system provides one (phong_tools/batch/sandbox.py), so that what this guard
misses still cannot reach an output.

``dependencies(paths)`` gives each existing file's SHA-256: the batch's --resume key covers
the files a scene reads, not only the .blend.
"""

from __future__ import annotations

import hashlib
import os
import stat
from dataclasses import dataclass

import bpy


class ExternalFileError(ValueError):
    """A .blend reads a file it may not; the message is one line naming what and why."""


@dataclass(frozen=True)
class ExternalPath:
    kind: str  # 'library', 'image', 'import node', ...
    owner: str  # the datablock or node that names it
    path: str  # absolute (may not exist)
    linked: bool = False  # an import node path given by a link (unknown before evaluation)


# ID collections linked by the pre-scan, and the attribute holding each one's file path
LINKED_TYPES = ("scenes", "objects", "meshes", "materials", "node_groups", "worlds", "images", "fonts", "sounds",
                "movieclips", "volumes", "cache_files", "texts", "lights")
FILE_ATTRIBUTES = {"images": "image", "fonts": "font", "sounds": "sound", "movieclips": "movie clip",
                   "volumes": "volume", "cache_files": "cache file"}


def _abspath(path: str, library) -> str:
    return os.path.normpath(bpy.path.abspath(path, library=library))


def _node_paths(tree, owner: str, library):
    for node in tree.nodes:
        label = f"{owner}: node '{node.name}'"
        if node.bl_idname.startswith("GeometryNodeImport"):
            socket = next((s for s in node.inputs if s.bl_idname.startswith("NodeSocketString")), None)
            if socket is None:
                continue
            if socket.is_linked:
                yield ExternalPath("import node", label, "", linked=True)
            elif socket.default_value:
                yield ExternalPath("import node", label, _abspath(socket.default_value, library))
        elif node.bl_idname in ("ShaderNodeTexIES", "ShaderNodeScript") and getattr(node, "mode", "") == "EXTERNAL":
            if node.filepath:
                yield ExternalPath("shader node", label, _abspath(node.filepath, library))


def listed_paths(library_file: str | None = None):
    """Every external path the session's datablocks name (ExternalPath, unchecked)."""
    own = os.path.normpath(library_file) if library_file else None
    for lib in bpy.data.libraries:
        path = _abspath(lib.filepath, None)
        if path != own:
            yield ExternalPath("library", f"library '{lib.name}'", path)
    for coll, kind in FILE_ATTRIBUTES.items():
        for block in getattr(bpy.data, coll, ()):
            if getattr(block, "packed_file", None) is not None or not getattr(block, "filepath", ""):
                continue
            if coll == "fonts" and block.filepath == "<builtin>":
                continue
            if coll == "images" and block.source not in ("FILE", "SEQUENCE", "MOVIE", "TILED"):
                continue
            yield ExternalPath(kind, f"{kind} '{block.name}'", _abspath(block.filepath, block.library))
    for group in bpy.data.node_groups:
        yield from _node_paths(group, f"node group '{group.name}'", group.library)
    for mat in bpy.data.materials:
        if mat.node_tree is not None:
            yield from _node_paths(mat.node_tree, f"material '{mat.name}'", mat.library)
    for ob in bpy.data.objects:
        for mod in ob.modifiers:
            for attr in ("filepath", "cache_directory"):
                value = getattr(mod, attr, "")
                if isinstance(value, str) and value:
                    yield ExternalPath("modifier", f"object '{ob.name}': modifier '{mod.name}'",
                                       _abspath(value, ob.library))
            domain = getattr(mod, "domain_settings", None)
            if domain is not None and getattr(domain, "cache_directory", ""):
                yield ExternalPath("fluid cache", f"object '{ob.name}': modifier '{mod.name}'",
                                   _abspath(domain.cache_directory, ob.library))
        for ps in getattr(ob, "particle_systems", ()):
            cache = ps.point_cache
            if getattr(cache, "use_external", False) and cache.filepath:
                yield ExternalPath("point cache", f"object '{ob.name}': particles '{ps.name}'",
                                   _abspath(cache.filepath, ob.library))


def prescan(path: str) -> list[ExternalPath]:
    """The external paths of ``path`` without opening it: its datablocks linked into an empty
    session (nothing is evaluated), listed, then the session emptied again."""
    path = os.path.abspath(os.fspath(path))
    # An empty session (read_homefile with use_empty: no datablocks; 11 ms, where
    # read_factory_settings also resets the preferences and re-registers every add-on, 50 ms)
    bpy.ops.wm.read_homefile(use_empty=True)
    try:
        with bpy.data.libraries.load(path, link=True) as (src, dst):
            for coll in LINKED_TYPES:
                if hasattr(src, coll):
                    setattr(dst, coll, list(getattr(src, coll)))
        return list(listed_paths(path))
    finally:
        bpy.ops.wm.read_homefile(use_empty=True)


def blend_paths() -> list[ExternalPath]:
    """Blender's own list of the open file's external paths (bpy.utils.blend_paths)."""
    return [ExternalPath("file", "a path of the file", os.path.normpath(p))
            for p in bpy.utils.blend_paths(absolute=True, packed=False, local=False)]


def after_open(path: str) -> list[ExternalPath]:
    """The external paths of the open file ``path``: its datablocks' and Blender's own list."""
    return list(listed_paths(os.path.abspath(os.fspath(path)))) + blend_paths()


def _inside(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def check(paths, allowed, blend: str) -> list[str]:
    """Refuse (ExternalFileError) the first path that may not be read; return the paths that
    exist (for the --resume key)."""
    folders = [os.path.realpath(a) for a in allowed]
    existing = []
    for p in paths:
        if p.linked:
            raise ExternalFileError(f"{blend}: {p.owner} reads a path given by a link, which cannot be checked "
                                    "before Blender evaluates it: refused")
        real = os.path.realpath(p.path)
        if not any(_inside(real, f) for f in folders):
            where = " or ".join(folders)
            raise ExternalFileError(f"{blend}: {p.owner} reads {p.path}, outside {where}: refused "
                                    "(--allow-dir DIR allows another folder)")
        try:
            st = os.stat(real)
        except FileNotFoundError:
            continue  # nothing to read
        except OSError as e:
            raise ExternalFileError(f"{blend}: {p.owner} reads {p.path}, which cannot be examined ({e.strerror})") from None
        if stat.S_ISDIR(st.st_mode) and p.kind in ("fluid cache", "modifier", "point cache", "image"):
            continue  # a cache folder or an image sequence's folder, inside the allowed ones
        if not stat.S_ISREG(st.st_mode):
            raise ExternalFileError(f"{blend}: {p.owner} reads {p.path}, which is not a regular file "
                                    "(a FIFO or a device could hang or never end): refused")
        existing.append(real)
    return sorted(set(existing))


def dependencies(paths) -> dict[str, str]:
    """{path: SHA-256} of the files a scene reads."""
    out = {}
    for p in paths:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        out[p] = h.hexdigest()
    return out
