"""retain_freed_memory: after it, a big allocation comes from the heap, not its own mmap.

Observed independently of the code under test, in /proc/self/maps of a fresh interpreter:
without the call a 256 MiB numpy array is an anonymous mapping of its own; with it the
[heap] segment grows to hold it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

PROBE = r"""
import json, sys
import numpy as np
if sys.argv[1] == "1":
    from phong_core.memory import retain_freed_memory
    assert retain_freed_memory()
a = np.ones(32 << 20)  # 256 MiB, written
heap, big_anon = 0, 0
for line in open("/proc/self/maps"):
    parts = line.split()
    lo, hi = (int(x, 16) for x in parts[0].split("-"))
    if len(parts) >= 6 and parts[5] == "[heap]":
        heap += hi - lo
    elif len(parts) == 5 and hi - lo >= a.nbytes:
        big_anon += 1
print(json.dumps({"heap": heap, "big_anon": big_anon, "nbytes": a.nbytes}))
"""


def probe(apply: bool) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE, "1" if apply else "0"], cwd=ROOT, capture_output=True,
                         text=True, check=True, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    return json.loads(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt and /proc are Linux-only")
def test_big_arrays_come_from_the_heap_after_retain_freed_memory():
    before, after = probe(False), probe(True)
    assert before["big_anon"] >= 1 and before["heap"] < before["nbytes"]
    assert after["heap"] >= after["nbytes"] and after["big_anon"] == 0


def test_the_cli_applies_it(tmp_path, monkeypatch):
    import phong_core.cli as cli
    import phong_core.memory as memory

    calls = []
    monkeypatch.setattr(memory, "retain_freed_memory", lambda: calls.append(1) or True)
    from phong_core import save_scene
    from phong_core.builders import many_lights_scene

    path = save_scene(many_lights_scene(8, 8), tmp_path / "s.json")
    assert cli.main(["validate", str(path)]) == 0
    assert calls == [1]
