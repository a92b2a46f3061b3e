"""The real-world corpus (corpus/SOURCES.toml) through the batch: every file, both engines, at
96x54, in one batch call with two workers, against the Phong node setup (PHONG_CORPUS_AGAINST=
nodes,native adds Blender's own shading and its fit: several minutes more on two cores).

Checks, per file: no traceback anywhere (result, worker log), no crash left unretried, no
refusal except of a file that exists outside the allowed folders, every feature listed for the
file (by looking at it in Blender) named in the scene's notes, and no run whose Blender image
is black reported as a match.

The .blend files themselves are third-party data and are not kept in git: they are looked for
in corpus/ beside SOURCES.toml, then in the folder PHONG_CORPUS names (e.g. a copy in the
project's shared data). Where neither has them the test is skipped with a reason that names how
many files are missing and where to put them (pytest -rs shows it). Each file is checked against
its sha256.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from phong_core.imageio import read_image

ROOT = Path(__file__).resolve().parents[2]
SOURCES = ROOT / "corpus" / "SOURCES.toml"
RESOLUTION = "96x54"
AGAINST = os.environ.get("PHONG_CORPUS_AGAINST", "nodes")


def _corpus() -> tuple[dict, Path]:
    entries = tomllib.loads(SOURCES.read_text())
    where = os.environ.get("PHONG_CORPUS")
    for base in [ROOT / "corpus", *([Path(where)] if where else [])]:
        if all((base / f).is_file() for f in entries):
            return entries, base
    missing = [f for f in entries if not (ROOT / "corpus" / f).is_file()]
    pytest.skip(f"the corpus files are not here: {len(missing)} of {len(entries)} missing from corpus/ "
                f"(e.g. {missing[:3]}); put them there (SOURCES.toml says where each comes from) or set "
                "PHONG_CORPUS to a folder that has them")


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    entries, base = _corpus()
    for f, e in entries.items():
        digest = hashlib.sha256((base / f).read_bytes()).hexdigest()
        assert digest == e["sha256"], f"{f}: sha256 {digest} is not the one SOURCES.toml gives"
    out = tmp_path_factory.mktemp("realworld")
    cmd = [sys.executable, str(ROOT / "scripts" / "batch.py"), *[str(base / f) for f in entries], "--out", str(out),
           "--engines", "cycles,eevee", "--shading", "phong", "--against", AGAINST, "--resolution", RESOLUTION,
           "--jobs", "2", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "addon")])}
    for v in ("VK_ICD_FILENAMES", "VK_DRIVER_FILES"):  # the batch chooses the backend itself (--gpu-backend auto)
        saved = env.pop("PHONG_TESTS_SAVED_" + v, None)
        if saved:
            env[v] = saved
        else:
            env.pop(v, None)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=1800)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr[-3000:]
    report = json.loads((out / "report.json").read_text())
    return entries, base, out, report, {s["blend"]: s for s in report["scenes"]}


def test_every_file_ran_without_traceback_or_crash(batch):
    entries, base, out, report, scenes = batch
    assert len(scenes) == len(entries)
    for f in entries:
        s = scenes[str(base / f)]
        text = json.dumps(s)
        assert "Traceback" not in text, f"{f}: a traceback in the result"
        assert not (s.get("error") or "").startswith("Blender exited"), f"{f}: the worker crashed: {s['error']}"
        log = out / "scenes" / s["scene"] / "blender.log"
        if log.exists():
            assert "Traceback" not in log.read_text(errors="replace"), f"{f}: a traceback in blender.log"


def test_refusals_only_of_existing_files_outside(batch):
    entries, base, out, report, scenes = batch
    for f in entries:
        s = scenes[str(base / f)]
        if "ExternalFileError" not in (s.get("error") or ""):
            continue
        # every path refused ("... reads PATH, outside ...") is a file that exists, outside the file's folder
        refused = re.findall(r"reads (/.+?)(?:, outside|; |$)", s["error"])
        assert refused, f"{f}: a refusal naming no path: {s['error']}"
        for p in map(Path, refused):
            assert p.exists() and not p.is_relative_to(base / Path(f).parent), f"{f}: refused {p}, which " + (
                "does not exist" if not p.exists() else "is inside the file's folder")


def test_every_listed_feature_is_named(batch):
    entries, base, out, report, scenes = batch
    kinds_named = {}
    for f, e in entries.items():
        s = scenes[str(base / f)]
        if s["status"] != "ok" and not s.get("features"):
            continue  # refused before opening (the refusal test checks why)
        named = {x["kind"] for x in s.get("features", [])}
        kinds_named[f] = named
        missing = set(e["features"]) - named
        assert not missing, f"{f}: listed but not named: {sorted(missing)} (named: {sorted(named)})"
        # and named in the notes the report shows, with its kind's label
        notes = " | ".join(f"{a}: {b}" for a, b in s["skipped"])
        for x in s.get("features", []):
            assert x["name"] in notes, f"{f}: {x['kind']} of {x['name']} is not in the notes"
    assert len(kinds_named) >= len(entries) - 3, f"only {len(kinds_named)} files were opened"


def test_no_black_picture_is_a_match(batch):
    entries, base, out, report, scenes = batch
    for f in entries:
        s = scenes[str(base / f)]
        for r in s["runs"]:
            if r.get("status") != "ok":
                continue
            if r.get("against") == "native":
                blender = np.load(out / "scenes" / s["scene"] / f"{r['engine']}-native" / "blender.npz")["rgba"]
            else:
                blender = read_image(out / "scenes" / s["scene"] / f"{r['engine']}-{r['shading']}" / "blender.exr")
            if float(blender[..., :3].max()) < 1e-3 and any(x["state"] == "in picture" for x in r.get("features", [])):
                assert r.get("not_comparable"), f"{f} {r['engine']}: Blender's image is black but the run is a match"
            for x in r.get("features", []):
                assert x["state"] in ("in picture", "switched off", "no effect")
                if x["pixels"] is not None:
                    assert 0 <= x["pixels"] <= blender.shape[0] * blender.shape[1]
