"""The ladder study (phong_tools/studies/ladder_study.py): where it finds the corpus and what it
says when the corpus is absent, and the document it writes from a report (a synthetic one here:
two ladders made by phong_core.ladder.chain_stats)."""

from __future__ import annotations

import json
import tomllib
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest

from phong_core import ladder as L
from phong_tools.studies import ladder_study

ROOT = Path(__file__).resolve().parents[2]


def test_the_corpus_is_found_where_phong_corpus_points_and_its_absence_is_said(tmp_path, monkeypatch):
    names = list(tomllib.loads((ROOT / "corpus" / "SOURCES.toml").read_text()))
    if any((ROOT / "corpus" / n).is_file() for n in names):
        pytest.fail("corpus files inside the checkout: this test needs them elsewhere")  # never silently passes
    monkeypatch.delenv("PHONG_CORPUS", raising=False)
    folder, note = ladder_study.corpus_folder()
    assert folder is None and "corpus is absent" in note and "PHONG_CORPUS is not set" in note
    monkeypatch.setenv("PHONG_CORPUS", str(tmp_path))
    folder, note = ladder_study.corpus_folder()
    assert folder is None and f"PHONG_CORPUS={tmp_path} has none of them" in note
    (tmp_path / names[0]).parent.mkdir(parents=True)
    (tmp_path / names[0]).write_bytes(b"")
    folder, note = ladder_study.corpus_folder()
    assert folder == tmp_path and note == f"1 of the {len(names)} corpus files"


def _ladder(values, seed):
    rng = np.random.default_rng(seed)

    def img(v):
        rgb = np.full((8, 8, 3), v) + 0.002 * rng.standard_normal((8, 8, 3))
        return np.concatenate([np.clip(rgb, 0, None), np.ones((8, 8, 1))], axis=2).astype(np.float32)

    rungs = [{"key": k, "image": None if k == "no_camera" else img(v), "reason": "no depth of field" if k == "no_camera"
              else None, "seed1": img(v) if L.BY_KEY[k].side == "blender" and k != "no_camera" else None}
             for k, v in zip(L.KEYS, values)]
    stats = L.chain_stats(rungs, "Linear Rec.709")
    for r in stats["rungs"]:
        r["image"] = None
    return {"status": "ok", "samples": 4, "blender_seconds": 1.0, "native_seconds": 0.5, **stats}


def test_the_document_is_written_from_the_reports_and_says_when_the_corpus_is_absent(tmp_path, monkeypatch):
    out = tmp_path / "out"
    base = [0.5, 0.5, 0.48, 0.40, 0.35, 0.35, 0.30, 0.29, 0.285, 0.27, 0.28, 0.26, 0.2]
    assert len(base) == len(L.KEYS)
    scenes = {e: [{"scene": f"s{k}", "blender_version": "5.3.0",
                   "ladder": {e: _ladder(base[:1] + [v - (0.01 if e == "cycles" else 0.02) * k for v in base[1:]],
                                         k + (10 if e == "eevee" else 0))}}
                  for k in range(3)] for e in ("cycles", "eevee")}
    for e, sc in scenes.items():
        (out / f"bundled-{e}").mkdir(parents=True)
        (out / f"bundled-{e}" / "report.json").write_text(json.dumps({"machine": "test", "scenes": sc}))
    monkeypatch.setattr(ladder_study, "DOC", tmp_path / "doc.md")
    monkeypatch.setattr(ladder_study, "IMG", tmp_path / "img")
    args = Namespace(engines="cycles,eevee", resolution="8x8", samples=4, eevee_samples=2, eevee_alone=False,
                     examples=["s1"])
    ladder_study.write_doc(out, "the real-world corpus is absent: (reason)", {"bundled-cycles": 1.0}, args)
    doc = (tmp_path / "doc.md").read_text()
    assert "**Not in this run:** the real-world corpus is absent: (reason)." in doc
    assert "## The bundled scenes (3 files)" in doc
    # the median share of each step is the median of the three ladders' shares, per engine
    for k, spec in enumerate(L.RUNGS[1:], start=1):
        m = [float(np.median([s["ladder"][e]["rungs"][k]["share"] for s in scenes[e]])) for e in ("cycles", "eevee")]
        pct = ladder_study._pct  # whole percent, -0 written 0
        assert f"| {spec.short} | {pct(m[0])} | " in doc and f"| {pct(m[1])} | " in doc
    # the answer: the bundled scenes are one kind, its dominant step is the largest median share
    for e in ("cycles", "eevee"):
        med = {spec.short: float(np.median([s["ladder"][e]["rungs"][k]["share"] for s in scenes[e]]))
               for k, spec in enumerate(L.RUNGS[1:], start=1)}
        top = max(med, key=med.get)
        assert f"**{top}** ({ladder_study._pct(med[top])})" in doc.split("## The ladder")[0]  # s0..s2: no library scene
        assert (tmp_path / "img" / f"kinds_{e}.svg").read_text().startswith("<svg")
        assert (tmp_path / "img" / f"waterfall_s1_{e}.svg").is_file()
    assert doc.index("## The answer") < doc.index("## The ladder")
    assert (tmp_path / "img" / "shares_bundled.svg").read_text().startswith("<svg") and "| s1 | " in doc


def test_corpus_kinds_fall_into_the_groups_a_reader_compares():
    kinds = set(ladder_study.kinds().values())
    groups = {k: ladder_study.kind_group(k) for k in kinds}
    assert groups["interior (area-lit room)"] == groups["interior-like room"] == "closed room (interior)"
    assert groups["product shot (teapots)"] == groups["material test (subsurface)"]
    assert ladder_study.kind_group("character") == ladder_study.OTHER_KIND
    assert len(set(groups.values())) < len(kinds)  # fewer groups than kinds, each with its files
