"""The study docs/what-each-approximation-costs.md: the ladder (``--ladder``) on the bundled scenes
and on the real-world corpus.

    .venv/bin/python scripts/ladder_study.py [--resolution 96x54] [--engines cycles] [--jobs 1]
    .venv/bin/python scripts/ladder_study.py --from OUT      # rewrite the document from earlier batches

Runs ``scripts/batch.py --ladder`` (phong shading, the three core rungs come with it) on
blend_scenes/ into OUT/bundled and on the corpus into OUT/corpus, then writes the document and
its figures (docs/img/ladder/) from the two reports: every number in it comes from this run.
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


def run_batch(paths: list, out: Path, args) -> float:
    cmd = [sys.executable, str(ROOT / "scripts" / "batch.py"), *map(str, paths), "--out", str(out), "--ladder",
           "--shading", "phong", "--resolution", args.resolution, "--engines", args.engines, "--jobs", str(args.jobs),
           "--no-progress", "--ladder-samples", str(args.samples)]
    t = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, text=True, capture_output=True)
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


def _f(x, d=2):
    return "–" if x is None else f"{x:.{d}f}"


def scene_table(ladders: list, kind_of: dict | None) -> str:
    from phong_core import ladder as L  # noqa: PLC0415

    steps = [r for r in L.RUNGS[1:]]
    head = "| scene | " + ("kind | " if kind_of else "") + "gap | " + " | ".join(r.short for r in steps) + " | costliest |"
    lines = [head, "|" + "---|" * (3 + len(steps) + (1 if kind_of else 0))]
    for name, lad in ladders:
        cells = []
        carried = False  # a core rung that could not be made: its step is in the next one's
        for r in lad["rungs"][1:]:
            if r["status"] == "skipped":
                cells.append("skip")
                carried = carried or r["side"] == "core"
            else:
                cells.append(f"{100 * r['share']:.0f}%" + ("~" if r.get("within_noise") else "") + ("†" if carried else ""))
                carried = False
        top = L.costliest(lad)
        lines.append(f"| {name} | " + (f"{kind_of.get(name, '?')} | " if kind_of else "") + f"{lad['total']:.2f} | "
                     + " | ".join(cells) + f" | {top['short'] if top and 'short' in top else (top['key'] if top else '–')} |")
    return "\n".join(lines)


def medians(ladders: list) -> list:
    from phong_core import ladder as L  # noqa: PLC0415

    out = []
    for k, spec in enumerate(L.RUNGS[1:], start=1):
        vals = [lad["rungs"][k]["share"] for _, lad in ladders if lad["rungs"][k].get("share") is not None]
        ran = sum(lad["rungs"][k]["status"] == "rendered" for _, lad in ladders)
        if vals:
            out.append((spec.short, statistics.median(vals), len(vals), ran))
    return out


def by_kind(ladders: list, kind_of: dict) -> list:
    from phong_core import ladder as L  # noqa: PLC0415

    groups: dict = {}
    for name, lad in ladders:
        groups.setdefault(kind_of.get(name, "bundled course scene"), []).append(lad)
    lines = []
    for kind, lads in sorted(groups.items()):
        per = []
        for k, spec in enumerate(L.RUNGS[1:], start=1):
            vals = [lad["rungs"][k]["share"] for lad in lads if lad["rungs"][k].get("share") is not None]
            if vals:
                per.append((statistics.median(vals), spec.short))
        per.sort(reverse=True)
        top = ", ".join(f"{s} {100 * m:.0f}%" for m, s in per[:3])
        lines.append(f"| {kind} | {len(lads)} | {top} |")
    return ["| kind of scene | scenes | largest median shares |", "|---|---|---|", *lines]


def alone_table(lads: list) -> str:
    """Median share of each Blender step in the chain against the same effect removed alone."""
    from phong_core import ladder as L  # noqa: PLC0415

    lines = ["| step | median share, chained | median share, alone | files where it was rendered |", "|---|---|---|---|"]
    for k, spec in enumerate(L.RUNGS[1:], start=1):
        if spec.side != "blender" or spec.key == "isolated":
            continue
        rendered = [lad["rungs"][k] for _, lad in lads if lad["rungs"][k]["status"] == "rendered"]
        alone = [r["alone_share"] for r in rendered if r.get("alone_share") is not None]
        chained = [r["share"] for r in rendered if r.get("share") is not None]
        if not rendered:
            continue
        lines.append(f"| {spec.short} | {100 * statistics.median(chained):.0f}% | "
                     f"{(f'{100 * statistics.median(alone):.0f}%') if alone else '–'} | {len(rendered)} |")
    return "\n".join(lines) + "\n"


def findings(lads: list, what: str) -> str:
    """Sentences read off the numbers (so they stay true when the study is run again)."""
    if not lads:
        return ""
    med = medians(lads)
    ranked = sorted(med, key=lambda m: -m[1])
    top = ranked[0]
    floors = [lad["rungs"][0]["noise_floor"]["mean"] for _, lad in lads if lad["rungs"][0].get("noise_floor")]
    gaps = [lad["total"] for _, lad in lads]
    wild = [name for name, lad in lads if sum(1 for r in lad["rungs"] if r.get("share") is not None
                                               and abs(r["share"]) > 1.0)]
    never = [m[0] for m in med if m[3] == 0]
    text = (f"Over {what} the gap between the file as saved and flat shading is a median "
            f"{statistics.median(gaps):.1f} ΔE2000 (mean over pixels; from {min(gaps):.1f} to {max(gaps):.1f}). "
            f"The costliest step is **{top[0]}** (median share {100 * top[1]:.0f}%), then {ranked[1][0]} "
            f"({100 * ranked[1][1]:.0f}%) and {ranked[2][0]} ({100 * ranked[2][1]:.0f}%). ")
    if floors:
        text += (f"The file as saved, at the capped samples, differs from itself (two seeds) by a median "
                 f"{statistics.median(floors):.2f} ΔE2000: that much of every d_k is the reference's own noise. ")
    if never:
        text += f"Never needed here (skipped in every file): {', '.join(never)}. "
    if wild:
        text += (f"In {', '.join(wild)} two steps have shares beyond ±100%: they move the image away from the file "
                 "as saved and back (e.g. Gouraud's error on huge triangles that flat shading happens to undo); read "
                 "those ladders step by step (ΔE against the previous rung) rather than by share.")
    return text + "\n"


def write_doc(out: Path, corpus_note: str, seconds: dict, args) -> None:
    from phong_tools.batch.ladder_report import shares_svg, waterfall_svg  # noqa: PLC0415

    from phong_core.files import write_text  # noqa: PLC0415

    IMG.mkdir(parents=True, exist_ok=True)
    engine = args.engines.split(",")[0]
    parts = []
    reports = {}
    for which in ("bundled", "corpus"):
        path = out / which / "report.json"
        if path.exists():
            reports[which] = json.loads(path.read_text())
    if "bundled" not in reports:
        raise SystemExit(f"no report in {out / 'bundled'}: run the study without --from first")
    kind_of = kinds()
    bundled = _ladders(reports["bundled"], engine)
    corpus = _ladders(reports["corpus"], engine) if "corpus" in reports else []
    for which, lads in (("bundled", bundled), ("corpus", corpus)):
        if lads:
            m = [(s, v, n) for s, v, n, _ in medians(lads)]
            write_text(IMG / f"shares_{which}.svg", shares_svg(m))
    examples = []
    import shutil  # noqa: PLC0415

    for which, lads in (("bundled", bundled), ("corpus", corpus)):
        for name, lad in lads:
            if name not in args.examples:
                continue
            write_text(IMG / f"waterfall_{name}.svg", waterfall_svg(lad))
            shown = []
            for key in SHOWN_RUNGS:  # the rung images beside the chart, from the report's folder
                r = next(r for r in lad["rungs"] if r["key"] == key)
                if r.get("image"):
                    shutil.copyfile(out / which / r["image"], IMG / f"{name}_{key}.png")
                    shown.append((key, r["label"]))
            examples.append((name, lad, shown))
    meta = reports["bundled"]
    parts.append(f"""# What each approximation costs: the ladder

*Generated by `python scripts/ladder_study.py` on {datetime.date.today()} ({meta.get('machine')}, Blender
{meta['scenes'][0].get('blender_version') if meta['scenes'] else '?'}); {engine}, {args.resolution}, the file's own
samples capped at {args.samples}. Every number below comes from that run; rerun the command to regenerate the
document and its figures.*

The course's Phong model and Blender's renderers are far apart on a real scene, and the distance
has many causes. The **ladder** walks from Blender's render of the file as saved down to the
course's model in its crudest form, removing one approximation per rung, and measures each step:

| rung | what it removes | who renders |
|---|---|---|
""")
    from phong_core import ladder as L  # noqa: PLC0415

    for k, r in enumerate(L.RUNGS):
        parts.append(f"| {k}. {r.key}: {r.label} | {r.removes or '(the starting point)'} | "
                     f"{'Blender' if r.side == 'blender' else 'the core'} |\n")
    parts.append(f"""
Blender's rungs are renders of the file with its own materials and lights, the settings of each
step applied on top of the previous ones (`addon/phong_compare/ladder.py` lists every switch);
rung {L.KEYS.index("isolated")} is the isolating configuration of `--against native` (one exact sample per light,
summed). The core's rungs render the default mapping of the file's materials, and the Phong
parameters fitted to them (`docs/phong-vs-blender.md`), where the batch kept the fit (a fit that
renders the scene further from Blender than the default mapping is rejected, and the rung is
skipped: the next step then carries the whole BRDF, marked †).

The order goes from what acts on the whole picture to what acts on one surface point: the camera
and the film first (depth of field, motion blur, the pixel filter's antialiasing blur every
edge), then the light transport from the global to the local (light arriving by way of other
surfaces; light blocked by them; the size of the lights; the light of the sky), then the BRDF
and the interpolation of the course's model. Because shadows go before the world, the world step
measures the world's light unshadowed; the "alone" figures below show each effect as it is in
the file.

**How a step is measured.** Each rung is compared with the previous rung and with the file as
saved: ΔE2000 (mean, p95, max) and ΔE HyAB (for differences too large for CIEDE2000). Let d_k be
the mean ΔE2000 of rung k against the file as saved (d_0 = 0). The **share** of step k is
(d_k − d_(k−1)) / d_N, N the last rung: the shares of one ladder sum to 1, and a step that
brings the image back toward the file as saved has a negative share. ΔE is not additive, so the
order matters: each of Blender's approximations is also removed **alone** from the file as
saved, and the report shows both (a large difference between the chained share and the alone
share means the effects overlap, e.g. shadows of indirect light). A step can change the image a
lot (its ΔE against the previous rung, in each report) and still have a small share: it then
moves the image sideways, neither toward nor away from the file as saved. Each of Blender's rungs is
rendered with two seeds; their ΔE2000 is the rung's **noise floor**, and a step whose mean is at
most {L.NOISE_MARGIN} times the larger floor of its two rungs is marked as within the noise (`~`
below). The as-saved render carries its own noise (its floor is in each report), which every
d_k includes. A rung that changes nothing for the file (no depth of field or motion blur, no
world light, one convex object that shadows nothing, lights that are points already) is
detected from the scene, not rendered, and shown as `skip`.

Read the gap in CIEDE2000 units: 1 is a just-noticeable difference, 5 to 10 a clearly different
picture; the bundled scenes are small, evenly lit course figures, the corpus real files.
""")
    parts.append(f"\n## The bundled scenes ({len(bundled)} scenes)\n\n")
    if bundled:
        parts.append(f"![median share per step, bundled scenes](img/ladder/shares_bundled.svg)\n\n")
        parts.append("Median share of each step (over the scenes; `rendered` counts where the rung was not skipped):\n\n"
                     "| step | median share | scenes | rendered |\n|---|---|---|---|\n")
        for s, v, n, ran in medians(bundled):
            parts.append(f"| {s} | {100 * v:.0f}% | {n} | {ran} |\n")
        parts.append("\n" + findings(bundled, "the bundled scenes"))
        parts.append("\nOrder dependence: each Blender step in the chain against the same effect removed alone from "
                     "the file as saved (over the files where the rung was rendered):\n\n" + alone_table(bundled))
        parts.append("\nPer scene (share of each step; `~` within the noise; † the step also carries a core rung "
                     "that could not be made before it, e.g. a rejected fit):\n\n" + scene_table(bundled, None) + "\n")
    parts.append("\n## The real-world corpus\n\n")
    if corpus:
        parts.append(f"{len(corpus)} files with a ladder, of the {len(reports['corpus']['scenes'])} in the corpus batch "
                     f"(see docs/real-world.md for each file).\n\n"
                     "![median share per step, corpus](img/ladder/shares_corpus.svg)\n\n"
                     "| step | median share | scenes | rendered |\n|---|---|---|---|\n")
        for s, v, n, ran in medians(corpus):
            parts.append(f"| {s} | {100 * v:.0f}% | {n} | {ran} |\n")
        parts.append("\n" + findings(corpus, "the corpus"))
        parts.append("\nOrder dependence (as above):\n\n" + alone_table(corpus))
        parts.append("\nWhich approximation dominates for which kind of scene (the corpus' kinds, from "
                     "corpus/SOURCES.toml):\n\n" + "\n".join(by_kind(corpus, kind_of)) + "\n")
        parts.append("\nPer file (`~` within the noise; † carries a core rung that could not be made, e.g. a rejected "
                     "fit):\n\n" + scene_table(corpus, kind_of) + "\n")
        failed = [s["scene"] for s in reports["corpus"]["scenes"] if not (s.get("ladder") or {}).get(engine, {})
                  .get("total")]
        if failed:
            parts.append(f"\nNo ladder for: {', '.join(failed)} (an error, or nothing comparable: the report says "
                         "why).\n")
    else:
        parts.append(f"**Not in this run:** {corpus_note}.\n")
    if examples:
        parts.append("\n## Examples\n\nEach bar is one step: its change of the mean ΔE2000 to the file as saved (red: "
                     "away from it, blue: back toward it, grey: within the noise); the grey band around where a step "
                     "starts is the noise floor.\n\n")
        for name, lad, shown in examples:
            top = L.costliest(lad)
            parts.append(f"**{name}**: gap {lad['total']:.1f}; the costliest step {top['short']} "
                         f"({100 * top['share']:.0f}%)\n\n![ladder of {name}](img/ladder/waterfall_{name}.svg)\n\n")
            if shown:
                parts.append("| " + " | ".join(label for _, label in shown) + " |\n|" + "---|" * len(shown) + "\n| "
                             + " | ".join(f"![{key}](img/ladder/{name}_{key}.png)" for key, _ in shown) + " |\n\n")
    cost = []
    for which, rep in reports.items():
        lad_s = [(s["ladder"][engine].get("blender_seconds") or 0.0, s["ladder"][engine].get("native_seconds") or 0.0)
                 for s in rep["scenes"] if (s.get("ladder") or {}).get(engine, {}).get("status") == "ok"]
        if lad_s:
            cost.append(f"- {which}: the ladder's Blender renders took a median {statistics.median(a for a, _ in lad_s):.2f} s "
                        f"per file against {statistics.median(b for _, b in lad_s):.2f} s for the isolating native run's "
                        f"two renders (the ladder: up to 7 rungs x 2 seeds + 6 effects alone, at the capped samples; the native run: 1 sample per light)\n")
    parts.append("\n## Not in this study\n\nEEVEE: the batch's `--ladder --engines cycles,eevee` runs it (EEVEE's "
                 "two seeds give one image, so each rung is rendered once), but on a software GL driver a rung with "
                 "shadow maps is slow (docs/batch.md gives a measurement), too slow for 55 files here. The "
                 "core's shadows: the batch's report has the side rung `core_shadows` (the core's Phong with hard "
                 "shadows against Blender's direct-light rung, which keeps its shadows) per scene; this study's "
                 "chain does not use it.\n")
    parts.append("\n## Cost\n\n" + "".join(f"- {k}: batch wall time {v:.0f} s\n" for k, v in seconds.items()) + "".join(cost) +
                 "\nThe rungs run in the file's worker after its native runs: one Blender process, one scene load; "
                 "only render settings change between rungs. Each report gives the ladder's Blender time per scene "
                 "beside the native run's.\n")
    write_text(DOC, "".join(parts))
    print(f"wrote {DOC} and {IMG}/")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolution", default="96x54")
    ap.add_argument("--engines", default="cycles")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--samples", type=int, default=64, help="the ladder's cap on the file's own samples")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--from", dest="from_", action="store_true", help="rewrite the document from the batches in --out")
    ap.add_argument("--examples", default="05_phong_sum,29_plain_principled,light_area,render_voxelao_teapots",
                    help="scenes whose waterfall charts go into the document")
    args = ap.parse_args(argv)
    args.examples = [x for x in args.examples.split(",") if x]
    out = Path(args.out)
    folder, note = corpus_folder()
    print(("corpus: " + note) if folder is not None else f"NOTE: {note}", file=sys.stderr)
    seconds = {}
    if not args.from_:
        seconds["bundled scenes"] = run_batch([ROOT / "blend_scenes"], out / "bundled", args)
        if folder is not None:
            seconds["corpus"] = run_batch([folder], out / "corpus", args)
        (out / "seconds.json").write_text(json.dumps(seconds))
    elif (out / "seconds.json").exists():
        seconds = json.loads((out / "seconds.json").read_text())
    write_doc(out, note, seconds, args)
    print(f"{platform.node()}: done", file=sys.stderr)
    return 0
