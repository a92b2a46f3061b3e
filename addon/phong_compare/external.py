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

import os
import re
import stat
from dataclasses import dataclass, field

import bpy

from .core import module as _core_module

paths = _core_module("paths")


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
    """The absolute path Blender makes of a datablock's path (``//`` against the file or its
    library), not tidied: links and ``..`` are left for the kernel's reading (phong_core.paths)."""
    return bpy.path.abspath(path, library=library)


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


def _image_paths(block, path: str):
    """The files an image reads: its path, each UDIM tile of a tiled image (``<UDIM>`` /
    ``<UVTILE>`` replaced by the tile's number), every frame of a sequence beside the first."""
    if block.source == "TILED" and ("<UDIM>" in path or "<UVTILE>" in path):
        tiles = [t.number for t in getattr(block, "tiles", ())] or [1001]
        return tuple(path.replace("<UDIM>", str(n)).replace("<UVTILE>", f"u{(n - 1001) % 10 + 1}_v{(n - 1001) // 10 + 1}")
                     for n in tiles)
    if block.source == "SEQUENCE":
        return (path, *sequence_frames(path))
    return (path,)


def sequence_frames(path: str) -> tuple[str, ...]:
    """The other frames of an image sequence whose first file is ``path`` (the same name with
    other digits in its last run of digits), as they are in its folder now."""
    folder, name = os.path.split(path)
    m = re.search(r"(\d+)(?!.*\d)", name)
    if m is None:
        return ()
    head, tail = name[:m.start()], name[m.end():]
    pattern = re.compile(re.escape(head) + r"\d+" + re.escape(tail) + r"\Z")
    try:
        names = sorted(n for n in os.listdir(folder) if pattern.match(n) and n != name)
    except OSError:
        return ()
    return tuple(os.path.join(folder, n) for n in names[:100000])


def listed_paths(library_file: str | None = None):
    """Every external path the session's datablocks name (ExternalPath, unchecked)."""
    own = set(paths.candidates(library_file)) if library_file else set()
    for lib in bpy.data.libraries:
        path = _abspath(lib.filepath, None)
        if not set(paths.candidates(path)) & own:
            yield ExternalPath("library", f"library '{lib.name}'", path)
    for coll, kind in FILE_ATTRIBUTES.items():
        for block in getattr(bpy.data, coll, ()):
            if getattr(block, "packed_file", None) is not None or not getattr(block, "filepath", ""):
                continue
            if coll == "fonts" and block.filepath == "<builtin>":
                continue
            if coll == "images" and block.source not in ("FILE", "SEQUENCE", "MOVIE", "TILED"):
                continue
            path = _abspath(block.filepath, block.library)
            if coll == "images":
                for one in _image_paths(block, path):
                    yield ExternalPath(kind, f"{kind} '{block.name}'", one)
            else:
                yield ExternalPath(kind, f"{kind} '{block.name}'", path)
    for group in bpy.data.node_groups:
        yield from _node_paths(group, f"node group '{group.name}'", group.library)
    for mat in bpy.data.materials:
        if mat.node_tree is not None:
            yield from _node_paths(mat.node_tree, f"material '{mat.name}'", mat.library)
    for ob in bpy.data.objects:
        for mod in ob.modifiers:
            for attr in ("filepath", "cache_directory", "bake_directory"):
                value = getattr(mod, attr, "")
                if isinstance(value, str) and value:
                    yield ExternalPath("modifier", f"object '{ob.name}': modifier '{mod.name}'",
                                       _abspath(value, ob.library))
            domain = getattr(mod, "domain_settings", None)
            if domain is not None and getattr(domain, "cache_directory", ""):
                yield ExternalPath("fluid cache", f"object '{ob.name}': modifier '{mod.name}'",
                                   _abspath(domain.cache_directory, ob.library))
            for bake in getattr(mod, "bakes", ()) or ():  # Geometry Nodes bakes with a folder of their own
                if getattr(bake, "use_custom_path", False) and getattr(bake, "directory", ""):
                    yield ExternalPath("modifier", f"object '{ob.name}': modifier '{mod.name}': bake",
                                       _abspath(bake.directory, ob.library))
            cache = getattr(mod, "point_cache", None)  # cloth, soft body
            if cache is not None:
                yield from _point_cache(cache, f"object '{ob.name}': modifier '{mod.name}'", ob.library)
        for ps in getattr(ob, "particle_systems", ()):
            yield from _point_cache(ps.point_cache, f"object '{ob.name}': particles '{ps.name}'", ob.library)


def _point_cache(cache, owner: str, library):
    """A point cache's folder on disk: its own path, or the file's blendcache_NAME folder beside it."""
    if getattr(cache, "use_external", False) and getattr(cache, "filepath", ""):
        yield ExternalPath("point cache", owner, _abspath(cache.filepath, library))
    elif getattr(cache, "use_disk_cache", False):
        source = library.filepath if library is not None else bpy.data.filepath
        if source:
            stem = os.path.splitext(os.path.basename(bpy.path.abspath(source)))[0]
            yield ExternalPath("point cache", owner, _abspath(f"//blendcache_{stem}", library))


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
    return [ExternalPath("file", paths.UNNAMED_OWNER, p)
            for p in bpy.utils.blend_paths(absolute=True, packed=False, local=False)
            if "<UDIM>" not in p and "<UVTILE>" not in p]  # tiles: each one listed by its image


def after_open(path: str) -> list[ExternalPath]:
    """The external paths of the open file ``path``: its datablocks' and Blender's own list."""
    return list(listed_paths(os.path.abspath(os.fspath(path)))) + blend_paths()


def blender_folders() -> list[str]:
    """The running Blender's own installation folders (bundled assets, fonts, colour management):
    a file may read those wherever it was saved."""
    found = []
    for where in ("LOCAL", "SYSTEM"):
        try:
            found.append(bpy.utils.resource_path(where))
        except (ValueError, TypeError):
            pass
    for kind in ("DATAFILES",):
        try:
            found.append(bpy.utils.system_resource(kind))
        except (ValueError, TypeError):
            pass
    return [paths.folder(f) for f in found if f and os.path.isabs(f)]


def allowed_folders(blend: str, allow_dirs=()) -> list[str]:
    """The folders a file may read from: the folder of ``blend`` as the user named it (a linked
    .blend does not widen it to where the link points), the ``allow_dirs`` (any path prefix, there
    or not) and Blender's own installation."""
    named = os.path.dirname(os.path.abspath(os.fsdecode(blend)))
    return [paths.folder(named), *(paths.folder(d) for d in allow_dirs)]


@dataclass
class Checked:
    reads: list[str] = field(default_factory=list)  # real paths that exist and may be read
    missing: list[ExternalPath] = field(default_factory=list)  # named, not there: nothing is read
    folders: list[str] = field(default_factory=list)  # the allowed folders it was checked against

    def notes(self) -> list[tuple[str, str]]:
        """(datablock, reason) of each missing file, for the scene's notes."""
        seen, out = set(), []
        for p in self.missing:
            if (p.owner, p.path) not in seen:
                seen.add((p.owner, p.path))
                out.append((paths.printable(p.owner), f"reads {paths.printable(p.path)}, which does not exist here: "
                                                      "nothing is read (Blender draws it as a missing file)"))
        return out


def _kind_of(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return ("not a regular file but a folder, whose files Blender reads by names the .blend gives (a bake's "
                "names can lead outside with '../')")
    if stat.S_ISFIFO(mode):
        return "not a regular file but a FIFO (reading it would block until --timeout)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "not a regular file but a device (reading it might never end)"
    if stat.S_ISSOCK(mode):
        return "not a regular file but a socket"
    return "not a regular file"


# kinds whose path is a folder Blender lists itself (caches, sequences' folders)
FOLDER_KINDS = ("fluid cache", "point cache", "image")


def check(listed, allowed, blend: str, *, install: bool = True) -> Checked:
    """Check every path of ``listed`` (ExternalPath) against the ``allowed`` folders (and Blender's
    own installation, unless ``install`` is False). Refused, all at once in one ExternalFileError
    (one line, each refusal with the datablock or node, the path as the file gives it and, where
    links lead elsewhere, where it leads): an existing file outside the folders, anything that is
    not a regular file (or a cache folder), an import node whose path comes from a link. Missing
    files are not refused (nothing is read): they are ``missing`` in the result, the files that
    exist are ``reads`` (real paths, for --resume)."""
    folders = [paths.folder(a) for a in allowed] + (blender_folders() if install else [])
    result, refused, seen = Checked(), [], set()
    for p in listed:
        who = paths.printable(p.owner)
        if p.linked:
            refused.append(f"{who} reads a path given by a link, which cannot be checked before Blender evaluates it")
            continue
        there = False
        for real in paths.candidates(p.path):
            if not paths.exists(real):
                continue
            there = True
            if not paths.first_mention(seen, p.owner, real):
                continue
            shown = paths.shown(p.path, real)
            if not paths.within(real, folders):
                refused.append(f"{who} reads {shown}, outside the allowed folders")
                continue
            try:
                mode = os.stat(real).st_mode
            except OSError as e:
                refused.append(f"{who} reads {shown}, which cannot be examined ({e.strerror})")
                continue
            if stat.S_ISDIR(mode) and p.kind in FOLDER_KINDS:
                result.reads.append(real)
            elif not stat.S_ISREG(mode):
                refused.append(f"{who} reads {shown}, which is {_kind_of(mode)}")
            else:
                result.reads.append(real)
        if not there and not (p.owner == paths.UNNAMED_OWNER and p.path in {m.path for m in result.missing}):
            result.missing.append(p)
    if refused:
        raise ExternalFileError(paths.refused_message(blend, refused, folders[:len(allowed)]))
    result.reads = sorted(set(result.reads))
    result.folders = folders
    return result


def dependencies(checked: Checked) -> dict[str, str | None]:
    """{real path: SHA-256} of the files a scene reads, and {path: None} for each file it names
    that is missing (every reading of it): when one appears, --resume renders the scene again."""
    out = {p: paths.digest(p) for p in checked.reads}
    for p in checked.missing:
        if not p.linked:
            for real in paths.candidates(p.path):
                out.setdefault(real, None)
    return out
