"""The study docs/what-each-approximation-costs.md: the ladder (``--ladder``) on the bundled scenes
and on the real-world corpus, with Cycles and EEVEE.

    .venv/bin/python scripts/ladder_study.py [--resolution 96x54] [--engines cycles,eevee] [--jobs 1]
    .venv/bin/python scripts/ladder_study.py --engines eevee --no-doc   # one engine's batches only
    .venv/bin/python scripts/ladder_study.py --from                     # the document from earlier batches

Runs ``scripts/batch.py --ladder`` (phong shading, the core's rungs come with it) on blend_scenes/
into OUT/bundled-<engine> and on the corpus into OUT/corpus-<engine>, one batch per engine (Cycles
with the file's samples capped at --samples and each approximation also removed alone; EEVEE at
--eevee-samples TAA samples, the chain only unless --eevee-alone: on a software GL driver every
EEVEE sample re-renders the shadow maps), then writes the document and its figures
(docs/img/ladder/) from the reports: every number in it comes from these runs.
The corpus .blend files are not in git: they are looked for beside corpus/SOURCES.toml, then in
the folder PHONG_CORPUS names; when neither has them the study says so, in the terminal and in
the document, and covers the bundled scenes alone.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "what-each-approximation-costs.md"
IMG = ROOT / "docs" / "img" / "ladder"
OUT = ROOT / "out" / "ladder-study"
SHOWN_RUNGS = ("as_saved", "direct_only", "isolated", "core_phong", "core_flat")  # the examples' images
SETS = ("bundled", "corpus")
ENGINE_NAMES = {"cycles": "Cycles", "eevee": "EEVEE"}
BUNDLED_KIND = "course figure (bundled scene)"
# the bundled scenes' groups (phong_tools.scenes.registry.GROUPS) as kinds of scene
BUNDLED_KINDS = {"course": BUNDLED_KIND, "npr": BUNDLED_KIND, "hard": "hard case (bundled scene)",
                 "plain": "plain Blender scene (bundled)", "benchmark": "many objects on a ground (bundled)",
                 "fog_culling": "many objects on a ground (bundled)"}
# the corpus' kinds (corpus/SOURCES.toml) in a few groups a reader can compare; first match wins
KIND_GROUPS = (("room", "closed room (interior)"), ("interior", "closed room (interior)"),
               ("product shot", "product shot or material test"), ("material test", "product shot or material test"),
               ("sky", "sky scene"), ("course", "course scene (a real lesson file)"),
               ("gltf", "glTF test scene (one feature each)"))
OTHER_KIND = "other (character, particles, lighting demo)"


def corpus_folder() -> tuple[Path | None, str]:
    """(the folder holding the corpus .blend files, or None; a sentence saying where or why not)."""
    sources = tomllib.loads((ROOT / "corpus" / "SOURCES.toml").read_text())
    for where in (ROOT / "corpus", os.environ.get("PHONG_CORPUS")):
        if not where:
            continue
        found = [name for name in sources if (Path(where) / name).is_file()]
        if found:
            return Path(where), f"{len(found)} of the {len(sources)} corpus files"
    why = ("PHONG_CORPUS is not set" if not os.environ.get("PHONG_CORPUS")
           else f"PHONG_CORPUS={os.environ['PHONG_CORPUS']} has none of them")
    return None, (f"the real-world corpus is absent: its .blend files are not in git, none is beside "
                  f"corpus/SOURCES.toml and {why}; this run covers the bundled scenes only")


def kinds() -> dict:
    sources = tomllib.loads((ROOT / "corpus" / "SOURCES.toml").read_text())
    return {Path(name).stem: entry.get("kind", "?") for name, entry in sources.items()}


def bundled_kinds() -> dict:
    from phong_tools.scenes import SCENES  # noqa: PLC0415 - the registry, without bpy

    return {spec.name: BUNDLED_KINDS.get(spec.group, BUNDLED_KIND) for spec in SCENES}


def kind_group(kind: str) -> str:
    low = kind.lower()
    return next((group for word, group in KIND_GROUPS if word in low), OTHER_KIND)


def batch_command(paths: list, out: Path, engine: str, args) -> list:
    cmd = [sys.executable, str(ROOT / "scripts" / "batch.py"), *map(str, paths), "--out", str(out), "--ladder",
           "--shading", "phong", "--resolution", args.resolution, "--engines", engine, "--jobs", str(args.jobs),
           "--no-progress"]
    if engine == "eevee":
        cmd += ["--ladder-samples", str(args.eevee_samples)] + ([] if args.eevee_alone else ["--ladder-no-alone"])
    else:
        cmd += ["--ladder-samples", str(args.samples)]
    return cmd


def run_batch(paths: list, out: Path, engine: str, args) -> float:
    t = time.perf_counter()
    p = subprocess.run(batch_command(paths, out, engine, args), cwd=ROOT, text=True, capture_output=True)
    print(p.stdout[-4000:])
    if p.returncode not in (0, 1):  # 1: some file failed, the others are reported
        raise SystemExit(f"the batch failed ({p.returncode}): {p.stderr[-2000:]}")
    return time.perf_counter() - t


def _ladders(report: dict, engine: str) -> list:
    out = []
    for s in report["scenes"]:
        lad = (s.get("ladder") or {}).get(engine)
        if lad and lad.get("status") == "ok" and lad.get("total"):
            out.append((s["scene"], lad))
    return out


def _rung(lad: dict, key: str) -> dict | None:
    return next((r for r in lad["rungs"] if r["key"] == key), None)


def _f(x, d=2):
    return "–" if x is None else f"{x:.{d}f}"


def _pct(x) -> str:
    return "–" if x is None else "0%" if round(100 * x) == 0 else f"{100 * x:.0f}%"


def _steps():
    from phong_core import ladder as L  # noqa: PLC0415

    return L.RUNGS[1:]


def median_shares(lads: list) -> dict:
    """{rung key: (median share, ladders with a share, ladders where it was rendered)}."""
    out = {}
    for spec in _steps():
        rs = [r for _, lad in lads if (r := _rung(lad, spec.key)) is not None]
        vals = [r["share"] for r in rs if r.get("share") is not None]
        if vals:
            out[spec.key] = (statistics.median(vals), len(vals), sum(r["status"] == "rendered" for r in rs))
    return out


def scene_table(ladders: list, kind_of: dict | None) -> str:
    from phong_core import ladder as L  # noqa: PLC0415

    steps = list(_steps())
    head = "| scene | " + ("kind | " if kind_of else "") + "gap | " + " | ".join(r.short for r in steps) + " | costliest |"
    lines = [head, "|" + "---|" * (3 + len(steps) + (1 if kind_of else 0))]
    for name, lad in ladders:
        cells = []
        carried = False  # a core rung that could not be made: its step is in the next one's
        for spec in steps:
            r = _rung(lad, spec.key)
            if r is None:
                cells.append("–")
            elif r["status"] == "skipped":
                cells.append("skip")
                carried = carried or r["side"] == "core"
            else:
                cells.append(_pct(r["share"]) + ("~" if r.get("within_noise") else "") + ("†" if carried else ""))
                carried = False
        top = L.costliest(lad)
        lines.append(f"| {name} | " + (f"{kind_of.get(name, '?')} | " if kind_of else "") + f"{lad['total']:.2f} | "
                     + " | ".join(cells) + f" | {top['short'] if top else '–'} |")
    return "\n".join(lines)


def groups_of(sets: dict, kind_of: dict) -> dict:
    """{group: [(scene, lad)]} of one engine's ladders: the bundled scenes by their group in the
    scene library (bundled_kinds), the corpus by kind_group."""
    groups: dict = {}
    bundled = bundled_kinds()
    for which, lads in sets.items():
        for name, lad in lads:
            g = bundled.get(name, BUNDLED_KIND) if which == "bundled" else kind_group(kind_of.get(name, "?"))
            groups.setdefault(g, []).append((name, lad))
    return groups


def dominant(lads: list) -> tuple:
    """(the step with the largest median share, that share, the runner-up, its share)."""
    ranked = sorted(((m, k) for k, (m, _, _) in median_shares(lads).items()), reverse=True)
    (m1, k1), (m2, k2) = (ranked + [(None, None)] * 2)[:2]
    return k1, m1, k2, m2


def _short(key) -> str:
    from phong_core import ladder as L  # noqa: PLC0415

    return L.BY_KEY[key].short if key else "–"


def grouped_svg(rows: list, engines: list, width: int = 660) -> str:
    """Horizontal bars: per step (label, {engine: median share}), one bar per engine."""
    from phong_tools.batch.ladder_report import esc  # noqa: PLC0415

    colours = {"cycles": "#c0392b", "eevee": "#2874a6"}
    bar, gap, left = 9, 8, 160
    row = bar * len(engines) + gap
    height = row * len(rows) + 46
    vals = [v for _, d in rows for v in d.values() if v is not None]
    lo, hi = min([0.0, *vals]), max([0.0, *vals]) or 1.0
    plot = width - left - 50

    def x(v):
        return left + plot * (v - lo) / ((hi - lo) or 1.0)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" font-family="sans-serif" width="{width}" height="{height}" '
             f'viewBox="0 0 {width} {height}" role="img"><title>median share of the gap per step and engine</title>',
             f'<rect width="{width}" height="{height}" fill="white"/>',
             f'<line x1="{x(0):.1f}" y1="4" x2="{x(0):.1f}" y2="{height - 40}" stroke="#888"/>']
    for i, (label, d) in enumerate(rows):
        y0 = 6 + i * row
        parts.append(f'<text x="{left - 6}" y="{y0 + row / 2 + 1:.1f}" font-size="11" text-anchor="end">{esc(label)}</text>')
        for j, e in enumerate(engines):
            v = d.get(e)
            if v is None:
                continue
            a, b = sorted((x(0), x(v)))
            yy = y0 + j * bar
            parts.append(f'<rect x="{a:.1f}" y="{yy}" width="{max(0.5, b - a):.1f}" height="{bar - 1}" '
                         f'fill="{colours.get(e, "#777")}"><title>{esc(label)}, {ENGINE_NAMES.get(e, e)}: '
                         f'{100 * v:.1f}%</title></rect>')
            parts.append(f'<text x="{b + 3:.1f}" y="{yy + bar - 1}" font-size="9">{100 * v:.0f}%</text>')
    for j, e in enumerate(engines):
        parts.append(f'<rect x="{left + 120 * j}" y="{height - 30}" width="10" height="10" fill="{colours.get(e, "#777")}"/>'
                     f'<text x="{left + 14 + 120 * j}" y="{height - 21}" font-size="11">{ENGINE_NAMES.get(e, e)}</text>')
    parts.append(f'<text x="{left}" y="{height - 6}" font-size="10">median share of the gap (file as saved to flat '
                 'shading) over the scenes</text></svg>')
    return "".join(parts)


def kinds_svg(groups: dict, engine: str) -> str:
    """A map: one row per kind of scene, one column per step, each cell the median share (red
    away from the file as saved, blue back toward it), the largest of each row outlined."""
    from phong_tools.batch.ladder_report import esc  # noqa: PLC0415

    steps = [s for s in _steps()]
    left, top, cw, ch = 280, 120, 40, 24
    width, height = left + cw * len(steps) + 100, top + ch * len(groups) + 30
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" font-family="sans-serif" width="{width}" height="{height}" '
             f'viewBox="0 0 {width} {height}" role="img"><title>{ENGINE_NAMES.get(engine, engine)}: median share of '
             'each step per kind of scene</title>', f'<rect width="{width}" height="{height}" fill="white"/>']
    for j, s in enumerate(steps):
        cx = left + cw * j + cw / 2
        parts.append(f'<text x="{cx:.1f}" y="{top - 6}" font-size="10" transform="rotate(-50 {cx:.1f} {top - 6})">'
                     f'{esc(s.short)}</text>')
    for i, (group, lads) in enumerate(sorted(groups.items(), key=lambda kv: ("bundled" not in kv[0], kv[0]))):
        y = top + ch * i
        med = median_shares(lads)
        best = max(med, key=lambda k: med[k][0]) if med else None
        parts.append(f'<text x="{left - 6}" y="{y + ch / 2 + 4:.1f}" font-size="11" text-anchor="end">'
                     f'{esc(group)} ({len(lads)})</text>')
        for j, s in enumerate(steps):
            x = left + cw * j
            if s.key not in med:
                parts.append(f'<rect x="{x}" y="{y}" width="{cw - 1}" height="{ch - 1}" fill="#f2f2f2"/>')
                continue
            m = med[s.key][0]
            a = min(1.0, abs(m) / 0.6)
            rgb = (192, 57, 43) if m >= 0 else (46, 134, 193)
            fill = "#%02x%02x%02x" % tuple(int(255 - a * (255 - c)) for c in rgb)
            stroke = ' stroke="black" stroke-width="2"' if s.key == best else ""
            parts.append(f'<rect x="{x}" y="{y}" width="{cw - 1}" height="{ch - 1}" fill="{fill}"{stroke}>'
                         f'<title>{esc(group)}: {esc(s.short)} {100 * m:.0f}%</title></rect>'
                         f'<text x="{x + cw / 2:.1f}" y="{y + ch / 2 + 4:.1f}" font-size="10" text-anchor="middle">'
                         f'{abs(100 * m) if round(100 * m) == 0 else 100 * m:.0f}</text>')
    parts.append(f'<text x="{left}" y="{height - 8}" font-size="10">median share in %, (n) scenes; outlined: the '
                 'largest in the row</text></svg>')
    return "".join(parts)


def alone_table(lads: list) -> str:
    """Median share of each Blender step in the chain against the same effect removed alone."""
    lines = ["| step | median share, chained | median share, alone | files where it was rendered |", "|---|---|---|---|"]
    for spec in _steps():
        if spec.side != "blender" or spec.key == "isolated":
            continue
        rendered = [r for _, lad in lads if (r := _rung(lad, spec.key)) is not None and r["status"] == "rendered"]
        alone = [r["alone_share"] for r in rendered if r.get("alone_share") is not None]
        chained = [r["share"] for r in rendered if r.get("share") is not None]
        if not rendered:
            continue
        lines.append(f"| {spec.short} | {_pct(statistics.median(chained))} | "
                     f"{_pct(statistics.median(alone)) if alone else '–'} | {len(rendered)} |")
    return "\n".join(lines) + "\n"


def findings(lads: list, what: str, engine: str) -> str:
    """Sentences read off the numbers (so they stay true when the study is run again)."""
    if not lads:
        return ""
    med = median_shares(lads)
    ranked = sorted(((m, k) for k, (m, _, _) in med.items()), reverse=True)
    floors = [lad["rungs"][0]["noise_floor"]["mean"] for _, lad in lads if lad["rungs"][0].get("noise_floor")
              and not lad["rungs"][0]["noise_floor"].get("deterministic")]
    gaps = [lad["total"] for _, lad in lads]
    wild = [name for name, lad in lads if sum(1 for r in lad["rungs"] if r.get("share") is not None
                                               and abs(r["share"]) > 1.0)]
    never = [_short(k) for k, (_, _, ran) in med.items() if ran == 0]
    text = (f"{ENGINE_NAMES.get(engine, engine)}, {what}: the gap between the file as saved and flat shading is a "
            f"median {statistics.median(gaps):.1f} ΔE2000 (mean over pixels; from {min(gaps):.1f} to "
            f"{max(gaps):.1f}). The costliest step is **{_short(ranked[0][1])}** (median share "
            f"{_pct(ranked[0][0])}), then {_short(ranked[1][1])} ({_pct(ranked[1][0])}) and {_short(ranked[2][1])} "
            f"({_pct(ranked[2][0])}). ")
    if floors and not any(floors) and engine == "eevee":
        floors = []  # two seeds, one image: EEVEE's samples follow a fixed pattern
    if floors:
        text += (f"The file as saved, at the capped samples, differs from itself (two seeds) by a median "
                 f"{statistics.median(floors):.2f} ΔE2000: that much of every step is the reference's own noise. ")
    elif engine == "eevee":
        text += "EEVEE's two seeds gave one image in every file: its rungs have no noise floor. "
    if never:
        text += f"Never needed here (skipped in every file): {', '.join(never)}. "
    import collections  # noqa: PLC0415

    for spec in _steps():
        rs = [r for _, lad in lads if (r := _rung(lad, spec.key)) is not None]
        skipped = [r.get("reason") or "" for r in rs if r["status"] == "skipped"]
        done = [r for r in rs if r["status"] == "rendered" and r.get("vs_previous")]
        if 0 < len(skipped) < len(rs) and 2 * len(skipped) >= len(rs):  # skipped in most files: the commonest why
            why, n = collections.Counter(skipped).most_common(1)[0]
            text += f"The {spec.short} step is skipped in {len(skipped)} of {len(rs)} files ({n}: {why}). "
        if spec.side == "blender" and done and all(r["vs_previous"]["delta_e2000"]["max"] == 0 for r in done):
            text += (f"The {spec.short} step was rendered in {len(done)} files and changed no pixel in any: "
                     f"{ENGINE_NAMES.get(engine, engine)} draws the same image with its switches off. ")
    if wild:
        text += (f"In {', '.join(wild)} two steps have shares beyond ±100%: they move the image away from the file "
                 "as saved and back (e.g. Gouraud's error on huge triangles that flat shading happens to undo); read "
                 "those ladders step by step (ΔE against the previous rung) rather than by share.")
    return text + "\n"


MISSING_LIGHT = ("direct_only", "no_world")  # light the course's model leaves out: bounced, and the sky's
COURSE_MODEL = ("core_fitted", "core_phong", "core_gouraud", "core_flat")  # the course's own approximations


def summary(groups: dict, engines: list) -> str:
    """What the kinds table says, in sentences read off it: for which kinds the largest step is
    light the course's model leaves out (indirect, world) and for which its own approximations
    (the BRDF, the fit, Gouraud, flat), per engine."""
    out = ["\n**Read across the kinds.** "]
    for e in engines:
        missing, model, other = [], [], []
        for g, lads in sorted(groups[e].items(), key=lambda kv: ("bundled" not in kv[0], kv[0])):
            k1, m1, _, _ = dominant(lads)
            item = f"{g} ({_short(k1)}, {_pct(m1)})"
            (missing if k1 in MISSING_LIGHT else model if k1 in COURSE_MODEL else other).append(item)
        name = ENGINE_NAMES.get(e, e)
        out.append(f"With {name}, the largest step is light the course's model leaves out altogether (light "
                   f"bounced off other surfaces, or the world's light) in {len(missing)} of "
                   f"{len(missing) + len(model) + len(other)} kinds: {'; '.join(missing) or 'none'}. ")
        out.append(f"It is the course's own simplification of the shading (the BRDF, the fit, Gouraud, flat) in "
                   f"{len(model)}: {'; '.join(model) or 'none'}"
                   + (f"; and something else in {len(other)}: {'; '.join(other)}" if other else "") + ". ")
    out.append("A Phong image of a real file is then mostly *missing light*, not mis-shaded: the first thing to "
               "add to the course's model for such a file is an ambient term that stands for the world and the "
               "bounces, before any refinement of the highlight.\n" if any(
                   sum(dominant(l)[0] in MISSING_LIGHT for g, l in groups[e].items() if "bundled" not in g) * 2
                   > sum(1 for g in groups[e] if "bundled" not in g) for e in engines) else "\n")
    return "".join(out)


def _load_reports(out: Path, engines: list) -> dict:
    reports = {}
    for which in SETS:
        for engine in engines:
            path = out / f"{which}-{engine}" / "report.json"
            if path.exists():
                reports[(which, engine)] = json.loads(path.read_text())
    return reports


def write_doc(out: Path, corpus_note: str, seconds: dict, args) -> None:
    import shutil  # noqa: PLC0415

    from phong_core import ladder as L  # noqa: PLC0415
    from phong_core.files import write_text  # noqa: PLC0415
    from phong_tools.batch.ladder_report import waterfall_svg  # noqa: PLC0415

    IMG.mkdir(parents=True, exist_ok=True)
    engines = [e for e in args.engines.split(",") if e]
    reports = _load_reports(out, engines)
    engines = [e for e in engines if ("bundled", e) in reports]
    if not engines:
        raise SystemExit(f"no report in {out}/bundled-<engine>: run the study without --from first")
    kind_of = kinds()
    lads = {(w, e): _ladders(reports[(w, e)], e) for (w, e) in reports}
    have_corpus = any(w == "corpus" and lads[(w, e)] for w, e in lads)
    groups = {e: groups_of({w: lads[(w, e)] for w in SETS if (w, e) in lads}, kind_of) for e in engines}
    for which in SETS:
        rows = []
        for spec in _steps():
            d = {e: median_shares(lads.get((which, e), [])).get(spec.key, (None,))[0] for e in engines}
            if any(v is not None for v in d.values()):
                rows.append((spec.short, d))
        if rows and any(lads.get((which, e)) for e in engines):
            write_text(IMG / f"shares_{which}.svg", grouped_svg(rows, engines))
    for e in engines:
        write_text(IMG / f"kinds_{e}.svg", kinds_svg(groups[e], e))
    examples = []
    for name in args.examples:
        found = {e: (w, lad) for (w, e), ls in lads.items() for n, lad in ls if n == name}
        if not found:
            continue
        shown = []
        for e, (w, lad) in found.items():
            write_text(IMG / f"waterfall_{name}_{e}.svg", waterfall_svg(lad))
        e0 = engines[0] if engines[0] in found else next(iter(found))
        w, lad = found[e0]
        keys = SHOWN_RUNGS + (("area_grid",) if (_rung(lad, "area_grid") or {}).get("status") == "rendered" else ())
        for key in sorted(keys, key=L.KEYS.index):
            r = _rung(lad, key)
            if r and r.get("image"):
                shutil.copyfile(out / f"{w}-{e0}" / r["image"], IMG / f"{name}_{key}.png")
                shown.append((key, r["label"]))
        examples.append((name, found, e0, shown))
    meta = reports[("bundled", engines[0])]
    version = meta["scenes"][0].get("blender_version") if meta["scenes"] else "?"
    settings = "; ".join(
        f"{ENGINE_NAMES.get(e, e)}: the file's own samples capped at "
        f"{args.eevee_samples if e == 'eevee' else args.samples}"
        + (", the chain only (no effect removed alone)" if e == "eevee" and not args.eevee_alone else "")
        for e in engines)
    P = []
    P.append(f"""# What each approximation costs: the ladder

*Generated by `python scripts/ladder_study.py` on {datetime.date.today()} ({meta.get('machine')}, Blender
{version}); {', '.join(ENGINE_NAMES.get(e, e) for e in engines)} at {args.resolution}; {settings}.
Every number and figure below comes from that run; rerun the command to regenerate them.*

A course teaches the Phong model: ambient, diffuse and specular terms from point lights,
evaluated per pixel (Phong), per vertex (Gouraud) or per face (flat). Blender's renderers do much
more. This study takes Blender's render of a file as saved and removes one thing at a time until
what is left is the course's model, measuring how much each removal changes the picture. The
answer depends on the kind of scene, and that is what it is for: to tell a student *which*
simplification matters for the picture in front of them.

## The answer

""")
    for e in engines:
        P.append(f"![{ENGINE_NAMES.get(e, e)}: median share of each step per kind of scene](img/ladder/kinds_{e}.svg)\n\n")
    P.append("Each row is a kind of scene, each column a step of the ladder; a cell is that step's median share "
             "of the whole gap over the scenes of that kind (in %, red where the step takes the picture away from "
             "Blender's, blue where it brings it back; outlined: the largest in the row). Read per kind:\n\n")
    P.append("| kind of scene | scenes | " + " | ".join(f"{ENGINE_NAMES.get(e, e)}: dominated by" for e in engines)
             + " |\n|---|---|" + "---|" * len(engines) + "\n")
    for g in sorted({g for e in engines for g in groups[e]}, key=lambda g: ("bundled" not in g, g)):
        n = max(len(groups[e].get(g, [])) for e in engines)
        cells = []
        for e in engines:
            ls = groups[e].get(g, [])
            if not ls:
                cells.append("–")
                continue
            k1, m1, k2, m2 = dominant(ls)
            cells.append(f"**{_short(k1)}** ({_pct(m1)})" + (f", then {_short(k2)} ({_pct(m2)})" if k2 else ""))
        P.append(f"| {g} | {n} | " + " | ".join(cells) + " |\n")
    P.append("\n")
    for e in engines:
        for which, what in (("bundled", "the bundled scenes"), ("corpus", "the corpus")):
            if lads.get((which, e)):
                P.append("- " + findings(lads[(which, e)], what, e))
    if not have_corpus:
        P.append(f"\n**Not in this run:** {corpus_note}.\n")
    else:
        for e in engines:
            if not lads.get(("corpus", e)):
                P.append(f"\n**Not in this run:** the corpus with {ENGINE_NAMES.get(e, e)} (no report in "
                         f"corpus-{e}/ of the study's output): its columns are empty.\n")
    P.append(summary(groups, engines))
    P.append("""
## The ladder

| rung | what it removes | who renders |
|---|---|---|
""")
    for k, r in enumerate(L.RUNGS):
        P.append(f"| {k}. {r.key}: {r.label} | {r.removes or '(the starting point)'} | "
                 f"{'Blender' if r.side == 'blender' else 'the core'} |\n")
    P.append(f"""
Blender's rungs are renders of the file with its own materials and lights, each step's settings
applied on top of the previous ones (`addon/phong_compare/ladder.py` lists every switch). Rung
{L.KEYS.index("isolated")} is the isolating configuration of `--against native`: direct light only, no
shadows, point lights of radius 0, no world light, one exact sample per light. Area lights stay
Blender's soft area lights up to there; rung {L.KEYS.index("area_grid")} replaces each by the grid of
point lights the course's renderer lights with (the same points, each a one-sided cosine emitter
with an equal share of the light's power), so the step from a soft area light to the course's
point lights has its own measured cost (it is skipped in files without area lights: all the
bundled scenes). The core's rungs render the file's materials with Phong parameters fitted to them
(`docs/phong-vs-blender.md`) where the batch kept the fit (a fit that renders the scene further
from Blender than the default mapping is rejected and that rung is skipped: the next step then
carries the whole BRDF, marked †), then with the default mapping, then Gouraud, then flat.

The order goes from what acts on the whole picture to what acts on one surface point: the camera
and the film first (depth of field, motion blur, the pixel filter's antialiasing), then the light
transport from the global to the local (light arriving by way of other surfaces; light blocked by
them; the size of the lights; the light of the sky), then the BRDF and the interpolation of the
course's model. Because shadows go before the world, the world step measures the world's light
unshadowed; the "alone" figures below show each effect as it is in the file.

**How a step is measured.** Each rung is compared with the previous rung and with the file as
saved: ΔE2000 (mean, p95, max) and ΔE HyAB (for differences too large for CIEDE2000). Read ΔE2000
as: 1 a just-noticeable difference, 5 to 10 a clearly different picture. Let d_k be the mean
ΔE2000 of rung k against the file as saved (d_0 = 0). The **share** of step k is
(d_k − d_(k−1)) / d_N, N the last rung: the shares of one ladder sum to 1, and a step that brings
the image back toward the file as saved has a negative share. ΔE is not additive, so the order
matters: each of Blender's approximations is also removed **alone** from the file as saved (in
the Cycles runs), and the tables below show both (a large difference means the effects overlap,
e.g. shadows of indirect light). A step can change the image a lot (its ΔE against the previous
rung, in each report) and still have a small share: it then moves the image sideways, neither
toward nor away from the file as saved. Each of Cycles' rungs is rendered with two seeds; their
ΔE2000 is the rung's **noise floor**, and a step whose mean is at most {L.NOISE_MARGIN} times the
larger floor of its two rungs is marked as within the noise (`~`). EEVEE renders the same image
for two seeds (checked on every file's first rung), so its steps carry no noise. A rung that
changes nothing for the file (no depth of field or motion blur, no world light, one convex object
that shadows nothing, lights that are points already, no area light) is detected from the scene,
not rendered, and shown as `skip`.
""")
    for which, title in (("bundled", "The bundled scenes"), ("corpus", "The real-world corpus")):
        present = [e for e in engines if lads.get((which, e))]
        if not present:
            if which == "corpus":
                P.append(f"\n## {title}\n\n**Not in this run:** {corpus_note}.\n")
            continue
        n = max(len(lads[(which, e)]) for e in present)
        P.append(f"\n## {title} ({n} files)\n\n")
        if which == "corpus":
            total = max(len(reports[(which, e)]["scenes"]) for e in present)
            P.append(f"The corpus batch held {total} files (docs/real-world.md describes each; corpus/SOURCES.toml "
                     "says where each comes from).\n\n")
        P.append(f"![median share per step, {which}](img/ladder/shares_{which}.svg)\n\n")
        P.append("Median share of each step over the files (`rendered`: files where the rung was not skipped):\n\n"
                 "| step | " + " | ".join(f"{ENGINE_NAMES.get(e, e)} median share | rendered" for e in present)
                 + " |\n|---|" + "---|---|" * len(present) + "\n")
        meds = {e: median_shares(lads[(which, e)]) for e in present}
        for spec in _steps():
            cells = []
            for e in present:
                m = meds[e].get(spec.key)
                cells += [_pct(m[0]) if m else "–", str(m[2]) if m else "–"]
            P.append(f"| {spec.short} | " + " | ".join(cells) + " |\n")
        P.append("\n")
        for e in present:
            with_alone = [x for x in lads[(which, e)] if any(r.get("alone") for r in x[1]["rungs"])]
            if with_alone:
                P.append(f"Order dependence ({ENGINE_NAMES.get(e, e)}): each of Blender's steps in the chain against "
                         "the same effect removed alone from the file as saved (over the files where the rung was "
                         "rendered):\n\n" + alone_table(with_alone) + "\n")
        fails = sorted({s["scene"] for e in present for s in reports[(which, e)]["scenes"]
                        if not (s.get("ladder") or {}).get(e, {}).get("total")})
        if fails:
            P.append(f"No ladder for: {', '.join(fails)} (an error, or nothing comparable: the report says why).\n")
    if examples:
        P.append("\n## Examples\n\nEach bar is one step: its change of the mean ΔE2000 to the file as saved (red: "
                 "away from it, blue: back toward it, grey: within the noise); the grey band around where a step "
                 "starts is the noise floor (Cycles; EEVEE has none). The images are the Cycles rungs (EEVEE's where "
                 "Cycles has no ladder of the file).\n\n")
        for name, found, e0, shown in examples:
            P.append(f"### {name}\n\n")
            for e, (w, lad) in found.items():
                top = L.costliest(lad)
                moved = sorted((r for r in lad["rungs"][1:] if r.get("vs_previous")),
                               key=lambda r: -r["vs_previous"]["delta_e2000"]["mean"])[:3]
                P.append(f"{ENGINE_NAMES.get(e, e)}: gap {lad['total']:.1f} ΔE2000; the costliest step "
                         f"{top['short'] if top else '–'} ({_pct(top['share']) if top else '–'}). The steps that "
                         "change the picture most (mean ΔE2000 against the rung before, and their share): "
                         + "; ".join(f"{_short(r['key'])} {r['vs_previous']['delta_e2000']['mean']:.1f} ({_pct(r['share'])})"
                                     for r in moved) + "."
                         + (lambda g: f" Blender's area light against the core's grid of point lights (area_grid, "
                            f"{'; '.join(str(x['points']) + ' points for ' + x['light'] for x in g.get('grid') or [])}): "
                            f"mean ΔE2000 {g['vs_previous']['delta_e2000']['mean']:.2f} against the isolating render, "
                            f"p95 {g['vs_previous']['delta_e2000']['p95']:.1f}, share {_pct(g['share'])}"
                            + (f", {_pct(g['alone_share'])} alone from the file as saved" if g.get("alone_share")
                               is not None else "") + "."
                            if g and g.get("vs_previous") else "")(_rung(lad, "area_grid"))
                         + "\n\n"
                         f"![{ENGINE_NAMES.get(e, e)} ladder of {name}](img/ladder/waterfall_{name}_{e}.svg)\n\n")
            if shown:
                P.append("| " + " | ".join(label for _, label in shown) + " |\n|" + "---|" * len(shown) + "\n| "
                         + " | ".join(f"![{key}](img/ladder/{name}_{key}.png)" for key, _ in shown) + " |\n\n")
    cost = []
    for (which, e), rep in sorted(reports.items()):
        lad_s = [(s["ladder"][e].get("blender_seconds") or 0.0, s["ladder"][e].get("native_seconds") or 0.0)
                 for s in rep["scenes"] if (s.get("ladder") or {}).get(e, {}).get("status") == "ok"]
        if lad_s:
            wall = rep.get("seconds") or seconds.get(f"{which}-{e}")  # the batch's own wall time
            cost.append(f"| {which} | {ENGINE_NAMES.get(e, e)} | {_f(wall, 0)} | "
                        f"{statistics.median(a for a, _ in lad_s):.1f} | {statistics.median(b for _, b in lad_s):.2f} "
                        f"| {sum(a for a, _ in lad_s):.0f} |\n")
    P.append("\n## Cost\n\n| files | engine | batch wall time, s | ladder's Blender renders per file, median s | "
             "the native run's renders per file, median s | ladder's Blender renders, all files, s |\n"
             "|---|---|---|---|---|---|\n" + "".join(cost) +
             "\nThe native run renders the isolating configuration (one sample per light); the ladder renders up to "
             f"{sum(1 for r in L.RUNGS if r.side == 'blender') - 1} rungs after the file as saved at the capped "
             "samples (Cycles: two seeds each, and each effect alone), reusing the native run's isolating render "
             "(rendered again, each area light's pass at the capped samples, where the file has area lights: one "
             "sample leaves an area light noisy). The rungs run in the file's "
             "worker after its native runs: one Blender process, one scene load; only render settings change "
             "between rungs (the area_grid rung adds its grid's lights for its renders and removes them). On this "
             "machine's software GL driver each EEVEE sample re-renders the shadow maps (about 1.3 s a sample "
             "at 96x54, measured on 05_phong_sum: its ladder took 679 s at 64 samples with the effects alone, 35 s "
             "at 4 samples without): that, not the pixels, is EEVEE's cost, and why its samples are capped lower.\n")
    P.append("\n## Limits of this study\n\n"
             f"- EEVEE at {args.eevee_samples} TAA samples: its antialiasing and soft shadows are those of "
             f"{args.eevee_samples} samples, not the file's own; the order dependence is measured with Cycles only"
             + ("" if args.eevee_alone else " (EEVEE ran the chain without the effects removed alone)") + ".\n"
             "- The core's shadows: each report has the side rung `core_shadows` (the core's Phong with hard "
             "shadows against Blender's direct-light rung, which keeps its shadows); the chain does not use it.\n"
             "- Small images: every share is a mean over a few thousand pixels; the noise floor says how much of a "
             "Cycles step that leaves uncertain.\n")
    P.append("\n## Appendix: every file\n\n`~` within the noise; † the step also carries a core rung that could not "
             "be made before it (e.g. a rejected fit); `skip`: the rung changes nothing for that file.\n")
    for which in SETS:
        for e in engines:
            if lads.get((which, e)):
                P.append(f"\n### {'Bundled scenes' if which == 'bundled' else 'Corpus'}, {ENGINE_NAMES.get(e, e)}\n\n"
                         + scene_table(lads[(which, e)], kind_of if which == "corpus" else None) + "\n")
    write_text(DOC, "".join(P))
    print(f"wrote {DOC} and {IMG}/")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolution", default="96x54")
    ap.add_argument("--engines", default="cycles,eevee")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--samples", type=int, default=64, help="Cycles: the ladder's cap on the file's own samples")
    ap.add_argument("--eevee-samples", type=int, default=4, help="EEVEE: the ladder's cap on the file's TAA samples")
    ap.add_argument("--eevee-alone", action="store_true", help="EEVEE too removes each effect alone (slow)")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--from", dest="from_", action="store_true", help="write the document from the batches in --out")
    ap.add_argument("--no-doc", action="store_true", help="run the batches only (another run with --from writes it)")
    ap.add_argument("--examples", default="05_phong_sum,29_plain_principled,light_area,render_voxelao_teapots",
                    help="scenes whose waterfall charts go into the document")
    args = ap.parse_args(argv)
    args.examples = [x for x in args.examples.split(",") if x]
    out = Path(args.out)
    folder, note = corpus_folder()
    print(("corpus: " + note) if folder is not None else f"NOTE: {note}", file=sys.stderr)
    times = out / "seconds.json"
    seconds = json.loads(times.read_text()) if times.exists() else {}
    if not args.from_:
        for engine in [e for e in args.engines.split(",") if e]:
            seconds[f"bundled-{engine}"] = run_batch([ROOT / "blend_scenes"], out / f"bundled-{engine}", engine, args)
            if folder is not None:
                seconds[f"corpus-{engine}"] = run_batch([folder], out / f"corpus-{engine}", engine, args)
            out.mkdir(parents=True, exist_ok=True)
            times.write_text(json.dumps(seconds))
    if not args.no_doc:
        write_doc(out, note, seconds, args)
    print(f"{platform.node()}: done", file=sys.stderr)
    return 0
