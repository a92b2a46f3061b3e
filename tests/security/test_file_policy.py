"""What a .blend may read (issue 22, the file policy; issue 27, 5-7), on an ordinary file made
here (tests/support/hostile_blend.py) as real-world files are:

- a file it names that does not exist (a texture in the author's Downloads folder) is a note,
  not a refusal; ``--allow-dir`` takes a path prefix that does not exist here (batch, extract);
- Blender's own installation files are allowed wherever the file was saved;
- UDIM tiles are read, each tile a dependency of --resume; a missing file it names is recorded,
  and when it appears --resume renders the scene again (it reused the stale result);
- a .blend whose name is not UTF-8 and holds escape codes is reported with its bytes escaped and
  does not stop the batch (report.csv was never written: UnicodeEncodeError);
- a curve without splines, an empty text, metaballs and an empty mesh: notes, no traceback.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import shutil
from pathlib import Path

import pytest

from tests.security.test_guard_paths import batch, extract, make_blend

MISSING = "/nonexistent/author/Downloads/wood.png"


def _install_file() -> Path:
    spec = importlib.util.find_spec("bpy")
    assert spec is not None and spec.origin, "bpy is part of the locked environment"
    found = sorted(Path(spec.origin).parent.glob("*/datafiles/colormanagement/config.ocio"))
    assert found, "no colour-management file in the bpy module's installation"
    return found[0]


@pytest.fixture(scope="module")
def ordinary(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("policy")
    scenes = tmp / "scenes"
    (scenes / "tiles").mkdir(parents=True)
    for n in (1001, 1002):
        (scenes / "tiles" / f"t.{n}.png").write_bytes(b"tile %d" % n)
    blend = make_blend(scenes / "ordinary.blend", imports=["//later/words.txt"], empties=True,
                       images=[{"name": "Wood", "path": MISSING},
                               {"name": "Tiles", "path": "//tiles/t.<UDIM>.png", "source": "TILED",
                                "tiles": [1001, 1002]},
                               {"name": "Blender's own", "path": str(_install_file())}])
    odd = scenes.joinpath(os.fsdecode(b"caf\xe9 \x1b[31mred\x1b[0m.blend"))
    shutil.copyfile(blend, odd)
    return tmp, scenes


def test_missing_files_are_notes_and_the_batch_reports_every_name(ordinary):
    tmp, scenes = ordinary
    out = tmp / "out"
    p, report = batch(scenes, out, "--allow-dir", "/nonexistent/author/assets")
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert len(report["scenes"]) == 2 and all(s["status"] == "ok" for s in report["scenes"]), report["scenes"]
    sc = next(s for s in report["scenes"] if s["scene"] == "ordinary")
    notes = [f"{a}: {b}" for a, b in sc["skipped"]]
    assert any(n.startswith(f"image 'Wood': reads {MISSING}, which does not exist here") for n in notes), notes
    assert any("later/words.txt, which does not exist here" in n for n in notes), notes
    assert not any("<UDIM>" in n for n in notes), notes
    for name in ("NoSplines", "EmptyText", "NoElements", "EmptyMesh"):
        assert f"{name}: no faces" in notes, (name, notes)
    deps = sc["dependencies"]
    for n in (1001, 1002):  # each tile read, hashed
        assert len(deps[str((scenes / "tiles" / f"t.{n}.png").resolve())]) == 64
    assert deps[str(scenes / "later" / "words.txt")] is None  # missing, recorded
    assert deps[str(_install_file().resolve())] is not None
    # the file whose name is not UTF-8: escaped in the terminal and the CSV, never raw
    text = (out / "report.csv").read_bytes()
    assert b"\x1b" not in text and b"\xe9" not in text
    rows = list(csv.DictReader(text.decode("utf-8").splitlines()))
    assert any(r["blend"].endswith("caf\\xe9 \\x1b[31mred\\x1b[0m.blend") for r in rows), [r["blend"] for r in rows]
    assert "\x1b" not in p.stdout + p.stderr
    assert (out / "index.html").read_bytes().decode("utf-8")


def test_resume_renders_again_when_a_missing_file_appears_or_a_tile_changes(ordinary):
    tmp, scenes = ordinary
    out = tmp / "out"  # the previous test's results
    if not (out / "report.json").exists():
        batch(scenes, out)
    _, again = batch(scenes / "ordinary.blend", out, "--resume")
    assert again["scenes"][0].get("resumed") is True
    before = again["scenes"][0]["triangles"]
    (scenes / "later").mkdir()
    (scenes / "later" / "words.txt").write_text("now here\n")
    p, third = batch(scenes / "ordinary.blend", out, "--resume")
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert not third["scenes"][0].get("resumed"), "a stale result was reused: the missing file appeared"
    assert third["scenes"][0]["triangles"] > before  # the words became glyphs
    (scenes / "tiles" / "t.1002.png").write_bytes(b"another tile")
    _, fourth = batch(scenes / "ordinary.blend", out, "--resume")
    assert not fourth["scenes"][0].get("resumed"), "a changed UDIM tile did not invalidate the result"
    _, fifth = batch(scenes / "ordinary.blend", out, "--resume")
    assert fifth["scenes"][0].get("resumed") is True


def test_extract_scene_takes_the_same_policy(ordinary):
    tmp, scenes = ordinary
    p = extract(scenes / "ordinary.blend", tmp / "x", "--allow-dir", "/nonexistent/prefix/of/the/author")
    assert p.returncode == 0, p.stderr
    assert f"note: image 'Wood': reads {MISSING}, which does not exist here" in p.stdout, p.stdout
    assert "Traceback" not in p.stderr


def test_a_bake_folder_inside_is_refused_for_what_it_is(tmp_path):
    """A disk bake's folder inside the allowed one: refused (Blender follows '../' in a bake's blob
    names, so its files cannot be checked), and the message says it is a folder, not "a FIFO or a
    device" (issue 27, 6); a FIFO is named as one."""
    external = pytest.importorskip("phong_compare.external", reason="bpy is part of the locked environment")
    (tmp_path / "bake").mkdir()
    os.mkfifo(tmp_path / "pipe")
    listed = [external.ExternalPath("modifier", "object 'Cube': modifier 'GeometryNodes'", str(tmp_path / "bake")),
              external.ExternalPath("import node", "node group 'G': node 'Import Text'", str(tmp_path / "pipe"))]
    with pytest.raises(external.ExternalFileError) as e:
        external.check(listed, [str(tmp_path)], str(tmp_path / "x.blend"))
    msg = str(e.value)
    assert "2 reads refused" in msg and "\n" not in msg
    assert f"modifier 'GeometryNodes' reads {tmp_path / 'bake'}, which is not a regular file but a folder" in msg
    assert f"node 'Import Text' reads {tmp_path / 'pipe'}, which is not a regular file but a FIFO" in msg


def test_a_disk_cache_folder_linked_outside_is_refused(tmp_path):
    """A cloth modifier's disk cache reads //blendcache_NAME/ without naming it in any path field:
    listed by the guard, so a link from there to a folder outside is refused."""
    external = pytest.importorskip("phong_compare.external", reason="bpy is part of the locked environment")
    import bpy  # noqa: PLC0415

    (tmp_path / "scenes").mkdir()
    (tmp_path / "private").mkdir()
    (tmp_path / "private" / "cloth_000001_00.bphys").write_bytes(b"cache")
    blend = tmp_path / "scenes" / "c.blend"
    try:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.mesh.primitive_plane_add()
        mod = bpy.context.object.modifiers.new("Cloth", "CLOTH")
        bpy.ops.wm.save_as_mainfile(filepath=str(blend))  # a disk cache needs a saved file
        mod.point_cache.use_disk_cache = True
        assert mod.point_cache.use_disk_cache
        bpy.ops.wm.save_mainfile()
        os.symlink(tmp_path / "private", tmp_path / "scenes" / "blendcache_c")
        with pytest.raises(external.ExternalFileError) as e:
            external.check(external.after_open(str(blend)), external.allowed_folders(str(blend)), str(blend))
    finally:
        bpy.ops.wm.read_factory_settings(use_empty=True)
    assert (f"object 'Plane': modifier 'Cloth' reads {tmp_path / 'scenes' / 'blendcache_c'} "
            f"(that is {tmp_path / 'private'}), outside the allowed folders") in str(e.value), str(e.value)
