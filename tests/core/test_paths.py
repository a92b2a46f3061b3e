"""phong_core.paths: paths read as the kernel reads them, names made safe to show (issue 27).

The kernel's reading is checked against the kernel itself: a file is written through the path
(``open`` follows links and ``..`` as the kernel does) and found where ``opened`` says it is.
``printable`` is checked as a property over text of any code points (hypothesis): one line,
printable, encodable as UTF-8, and unchanged where nothing needed escaping.
"""

from __future__ import annotations

import os

from hypothesis import given, settings
from hypothesis import strategies as st

from phong_core import paths


def test_dotdot_after_a_link_is_resolved_after_the_link(tmp_path):
    (tmp_path / "D").mkdir()
    (tmp_path / "far" / "deep").mkdir(parents=True)
    os.symlink(tmp_path / "far" / "deep", tmp_path / "D" / "lnk")
    given_path = f"{tmp_path}/D/lnk/../x.txt"
    with open(given_path, "w") as f:  # the kernel's reading: lnk first, then '..'
        f.write("here")
    assert (tmp_path / "far" / "x.txt").read_text() == "here" and not (tmp_path / "D" / "x.txt").exists()
    assert paths.opened(given_path) == str(tmp_path / "far" / "x.txt")
    # the textual tidy (what Blender does to some paths) is the second reading; both are checked
    assert paths.candidates(given_path) == (str(tmp_path / "far" / "x.txt"), str(tmp_path / "D" / "x.txt"))
    assert not paths.within(paths.opened(given_path), [str(tmp_path / "D")])


def test_proc_self_root_and_fd_links_resolve_to_their_targets(tmp_path):
    secret = tmp_path / "s.txt"
    secret.write_text("x")
    assert paths.opened(f"/proc/self/root{secret}") == str(secret)
    with open(secret) as f:
        assert paths.opened(f"/proc/self/fd/{f.fileno()}") == str(secret)


def test_within_compares_whole_components_and_allow_dirs_need_not_exist(tmp_path):
    assert paths.within("/a/b/c", ["/a/b"]) and paths.within("/a/b", ["/a/b/"]) and paths.within("/x", ["/"])
    assert not paths.within("/a/bc", ["/a/b"]) and not paths.within("/a", ["/a/b"])
    assert paths.folder("/nonexistent/author/Downloads/") == "/nonexistent/author/Downloads"
    os.symlink(tmp_path, tmp_path.parent / f"{tmp_path.name}-link")
    assert paths.folder(f"{tmp_path}-link/not/yet") == f"{tmp_path}/not/yet"


def test_missing_and_dangling_are_not_there_a_fifo_is_never_opened_for_its_digest(tmp_path):
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")
    assert not paths.exists(str(tmp_path / "dangling")) and not paths.exists(str(tmp_path / "f" / "x"))
    assert paths.digest(str(tmp_path / "dangling")) is None
    os.mkfifo(tmp_path / "fifo")
    assert paths.digest(str(tmp_path / "fifo")).startswith("special:")  # returned at once, not blocked


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.text(alphabet=st.characters(codec=None, exclude_categories=()), max_size=40))
def test_printable_is_one_encodable_printable_line(text):
    shown = paths.printable(text)
    assert shown.isprintable() and "\n" not in shown and "\x1b" not in shown
    shown.encode("utf-8")  # no lone surrogate left
    if text.isprintable() and text.isascii():
        assert shown == text


def test_printable_escapes_the_bytes_of_a_non_utf8_name_and_control_sequences():
    name = os.fsdecode(b"caf\xe9\x1b]0;title\x07\n") + "\u202etxt"
    assert paths.printable(name) == "caf\\xe9\\x1b]0;title\\x07\\x0a\\u202etxt"
    assert paths.printable("Würfel ☃") == "Würfel ☃"
