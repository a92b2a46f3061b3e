"""The one command line (``phong``, pyproject's [project.scripts]): every subcommand answers
``--help`` under its own name, unknown commands and bad input fail in one line."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from phong_tools.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[2]


def phong(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "phong_tools.cli", *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_entry_point_is_declared():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"phong": "phong_tools.cli:main"}


def test_top_level_help_lists_every_command():
    r = phong("--help")
    assert r.returncode == 0
    for name in COMMANDS:
        assert f"\n  {name} " in r.stdout, name
    assert phong().returncode == 2  # no command: the usage, and a failure


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_command_help_is_under_its_own_name(name):
    r = phong(name, "--help")
    assert r.returncode == 0, r.stderr
    # (importing bpy may log a line before the help: the usage line is the first of argparse's)
    usage = [line for line in r.stdout.splitlines() if line.startswith("usage:")]
    assert usage and usage[0].startswith(f"usage: phong {name}"), r.stdout[:300]


def test_unknown_command_is_one_line():
    r = phong("rendr", "x")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert "unknown command 'rendr'" in r.stderr and "render" in r.stderr


def test_bad_scene_fails_in_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"camera": 1}')
    out = tmp_path / "out.png"
    r = phong("render", str(bad), "-o", str(out))
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("error:") and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]
