"""Issue 17: merging many shards holds one scene at a time, not the whole report.

Two merges of 100 shards (report.jsonl files written here, line by line, without the batch's
writer) differ only in how many scenes each shard holds. The merge's peak resident memory is
measured in a fresh process (/proc/self/status VmHWM), and its growth between the two is compared with the
growth of the report itself: a merge that keeps every scene (a json.load of the merged report,
measured the same way, is the yardstick) grows by several times the extra JSON; a streaming
merge by a small fraction of what that load grows.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from phong_tools.batch.synthetic import make_report

ROOT = Path(__file__).resolve().parents[2]
SHARDS = 100

# VmHWM: the peak resident size of this process's own memory map. (getrusage's ru_maxrss would
# carry the parent's: Linux keeps the larger of the two across the exec of a vforked child.)
PEAK = r"""
import sys
{body}
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(int(hwm.split()[1]) * 1024)
"""
MERGE = "from phong_tools.batch import cli\ncode = cli.main(sys.argv[1:])\nassert code in (0, 1), code"
LOAD = "import json\ndoc = json.load(open(sys.argv[1]))\nassert doc['scenes']"


def write_shards(root: Path, per_shard: int) -> int:
    """SHARDS shard folders of ``per_shard`` scenes each (a synthetic report dealt out like the
    batch's --shard does); returns the bytes of JSON written."""
    rep = make_report(per_shard * SHARDS * 12, seed=3)
    head = {k: v for k, v in rep.items() if k not in ("scenes", "time_split")}
    size = 0
    for sc in rep["scenes"]:
        for r in sc["runs"]:  # image paths as the batch writes them, inside the scene's folder
            r["images"] = {k: f"scenes/{sc['scene']}/{k}.png" for k in r.get("images", {})}
    for i in range(SHARDS):
        d = root / f"shard{i:03d}"
        d.mkdir(parents=True)
        part = sorted(rep["scenes"][i::SHARDS], key=lambda sc: sc["scene"])
        text = "\n".join([json.dumps(head), *(json.dumps(sc) for sc in part),
                          json.dumps({"end": {"time_split": {}}})]) + "\n"
        (d / "report.jsonl").write_text(text)
        size += len(text)
    return size


def peak(body: str, *args) -> int:
    p = subprocess.run([sys.executable, "-c", PEAK.format(body=body), *map(str, args)], capture_output=True,
                       text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return int(p.stdout.split()[-1])


def test_merge_of_many_shards_holds_one_scene_at_a_time(tmp_path):
    sizes, peaks, loads = [], [], []
    for per in (2, 12):
        src = tmp_path / f"in{per}"
        sizes.append(write_shards(src, per))
        out = tmp_path / f"out{per}"
        peaks.append(peak(MERGE, "merge", *sorted(src.iterdir()), "--out", out))
        merged = json.loads((out / "report.json").read_text())
        assert len(merged["scenes"]) == per * SHARDS
        names = [sc["scene"] for sc in merged["scenes"]]
        assert names == sorted(names)
        assert len((out / "report.jsonl").read_text().splitlines()) == per * SHARDS + 2
        loads.append(peak(LOAD, out / "report.json"))
    extra_json = sizes[1] - sizes[0]
    grown, grown_whole = peaks[1] - peaks[0], loads[1] - loads[0]
    # the yardstick: holding the scenes costs more than their JSON
    assert grown_whole > extra_json, (grown_whole, extra_json)
    # the merge: a small fraction of that (measured: 2.7 MB against 78 MB for 20 MB more JSON;
    # with glibc's heap kept whole, as the renderer sets it, the merge grew by half a whole load)
    assert grown < 0.15 * grown_whole, (f"merge peak grew {grown / 1e6:.1f} MB for {extra_json / 1e6:.1f} MB more "
                                        f"JSON (a whole load grew {grown_whole / 1e6:.1f} MB)")
