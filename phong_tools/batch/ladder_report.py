"""The ladder on the report page, and the answer the report opens with.

    waterfall_svg(lad) -> str      one scene and engine: each step's change of the mean ΔE2000 to
                                   the file as saved, the noise floor shaded around where it starts
    strip_html(lad) -> str         the rung images stacked: hover a rung's name, or the arrow keys
                                   (after a click on the strip), to flip through them
    shares_svg(medians) -> str     the corpus-wide chart: the median share of each step
    Answer                         the summary: per engine, parity (median and worst run), Phong
                                   against Blender's own shading (default and fitted, median p95),
                                   the costliest approximation (largest median share), each linked
                                   to the runs behind it; ``html()`` for the page, ``text()`` for
                                   the end of the batch

Everything is hand-written SVG (no plotting library on the page); every text is escaped.
"""

from __future__ import annotations

import html
import statistics
from urllib.parse import quote

from phong_core import ladder as core_ladder

esc = html.escape


def _f(x, digits=3) -> str:
    if x is None:
        return "–"
    return f"{x:.{digits}g}"


def waterfall_svg(lad: dict, width: int = 640, height: int = 260) -> str:
    rungs = lad["rungs"][1:]
    if not rungs:
        return ""
    top = max([0.0, *(r["d"] for r in lad["rungs"])]) or 1.0
    floors = [r["noise_floor"]["mean"] * core_ladder.NOISE_MARGIN if r.get("noise_floor") else 0.0 for r in lad["rungs"]]
    top = max(top, max(lad["rungs"][k]["d"] + floors[k] for k in range(len(lad["rungs"])))) * 1.1
    left, bottom, pad = 44, 70, 8
    plot_w, plot_h = width - left - pad, height - bottom - pad
    step = plot_w / len(rungs)

    def y(v):
        return pad + plot_h * (1.0 - v / top)

    parts = [f'<svg class="waterfall" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif" width="{width}" height="{height}" '
             f'viewBox="0 0 {width} {height}" role="img"><title>ladder: mean ΔE2000 to the file as saved, step by '
             f'step (grey: noise floor)</title>',
             f'<line x1="{left}" y1="{y(0):.1f}" x2="{width - pad}" y2="{y(0):.1f}" stroke="#888"/>',
             f'<line x1="{left}" y1="{pad}" x2="{left}" y2="{y(0):.1f}" stroke="#888"/>']
    for t in (0.0, top / 2, top / 1.1):
        parts.append(f'<text x="{left - 4}" y="{y(t) + 4:.1f}" font-size="10" text-anchor="end">{_f(t, 2)}</text>')
    prev_d, prev_floor = 0.0, floors[0]
    for i, r in enumerate(rungs):
        x0 = left + i * step
        k = i + 1
        floor = max(prev_floor, floors[k])
        if floor > 0:  # the band a step must leave to be more than noise
            lo, hi = max(0.0, prev_d - floor), prev_d + floor
            parts.append(f'<rect class="noise" x="{x0 + 2:.1f}" y="{y(hi):.1f}" width="{step - 4:.1f}" '
                         f'height="{max(0.5, y(lo) - y(hi)):.1f}" fill="#ccc" opacity="0.6"/>')
        d = r["d"]
        name = esc(r["key"])
        if r["status"] == "skipped":
            parts.append(f'<text x="{x0 + step / 2:.1f}" y="{y(prev_d) - 4:.1f}" font-size="9" text-anchor="middle" '
                         f'fill="#888">skipped</text>')
        else:
            lo, hi = min(prev_d, d), max(prev_d, d)
            colour = "#bbb" if r.get("within_noise") else ("#c0392b" if d >= prev_d else "#2e86c1")
            parts.append(f'<rect class="step" data-rung="{name}" x="{x0 + step * 0.2:.1f}" y="{y(hi):.1f}" '
                         f'width="{step * 0.6:.1f}" height="{max(0.5, y(lo) - y(hi)):.1f}" fill="{colour}">'
                         f'<title>{esc(r["label"])}: step {_f(d - prev_d)} (mean ΔE2000 to as saved {_f(d)}), share '
                         f'{_f(100 * r["share"], 3) if r["share"] is not None else "–"}%'
                         f'{", within the noise" if r.get("within_noise") else ""}</title></rect>')
            if r["share"] is not None:
                parts.append(f'<text x="{x0 + step / 2:.1f}" y="{y(hi) - 3:.1f}" font-size="9" text-anchor="middle">'
                             f'{100 * r["share"]:.0f}%</text>')
        parts.append(f'<text x="{x0 + step / 2:.1f}" y="{y(0) + 10:.1f}" font-size="9" text-anchor="end" '
                     f'transform="rotate(-40 {x0 + step / 2:.1f} {y(0) + 10:.1f})">{name}</text>')
        if i + 1 < len(rungs):
            parts.append(f'<line x1="{x0 + step * 0.8:.1f}" y1="{y(d):.1f}" x2="{x0 + step * 1.2:.1f}" y2="{y(d):.1f}" '
                         'stroke="#555" stroke-dasharray="2,2"/>')
        prev_d, prev_floor = d, floors[k]
    parts.append("</svg>")
    return "".join(parts)


def strip_html(lad: dict) -> str:
    imgs, names = [], []
    for k, r in enumerate(lad["rungs"]):
        src = r.get("image")
        note = f" (skipped: {r['reason']})" if r["status"] == "skipped" else ""
        names.append(f'<button type="button" class="rung" data-k="{k}" title="{esc(r["label"] + note)}">'
                     f'{k}. {esc(r["key"])}{" ✕" if note else ""}</button>')
        if src:
            on = ' class="on"' if k == 0 else ""
            imgs.append(f'<img data-k="{k}" src="{esc(src)}" alt="{esc(r["label"])}"{on}>')
        else:  # a skipped rung shows the previous rung's image (nothing changed)
            imgs.append(f'<div data-k="{k}" class="skipped">{esc(r["label"])}: skipped, {esc(r.get("reason") or "")}'
                        '</div>')
    return (f'<div class="ladder-strip" tabindex="0" title="hover a rung, or click here and use the arrow keys">'
            f'<div class="frames">{"".join(imgs)}</div><div class="rungs">{"".join(names)}</div>'
            f'<div class="tag now">0. {esc(lad["rungs"][0]["label"])}</div></div>')


def table_rows(lad: dict) -> list:
    """The ladder's table: one row per rung (text cells)."""
    head = ["rung", "removes", "ΔE00 mean / p95 / max vs previous", "HyAB mean vs previous",
            "ΔE00 mean / p95 / max vs as saved", "HyAB mean vs as saved", "noise floor ΔE00 mean / max", "share",
            "removed alone: ΔE00 mean (share)", "note"]
    rows = [head]
    for r in lad["rungs"]:
        def three(m):
            return "–" if not m else f"{_f(m['delta_e2000']['mean'])} / {_f(m['delta_e2000']['p95'])} / " \
                                     f"{_f(m['delta_e2000']['max'])}"
        fl = r.get("noise_floor") or {}
        note = f"skipped: {r['reason']}" if r["status"] == "skipped" else (
            "within the noise" if r.get("within_noise") else "")
        if fl.get("deterministic"):
            note = (note + "; " if note else "") + ("deterministic (core)" if r["side"] == "core" else
                                                    "deterministic (two seeds gave one image)")
        if r.get("render_note"):
            note = "; ".join([*([note] if note else []), r["render_note"]])
        if r.get("grid"):  # area_grid: the grid that stood in for each area light
            note = "; ".join([*([note] if note else []), *(f"{g['light']}: {g['note']}" for g in r["grid"])])
        a = r.get("alone")
        rows.append([f"{r['key']}: {r['label']}", r["removes"], three(r.get("vs_previous")),
                     _f((r.get("vs_previous") or {}).get("delta_e_hyab", {}).get("mean")),
                     three(r.get("vs_as_saved")), _f((r.get("vs_as_saved") or {}).get("delta_e_hyab", {}).get("mean")),
                     f"{_f(fl.get('mean'))} / {_f(fl.get('max'))}" if fl else "–",
                     f"{100 * r['share']:.1f}%" if r.get("share") is not None else "–",
                     f"{_f(a['delta_e2000']['mean'])} ({100 * r['alone_share']:.0f}%)" if a and r.get("alone_share")
                     is not None else "–", note])
    return rows


def page_ladder(ladder: dict | None) -> dict | None:
    """What the page shows of a scene's ladder: per engine the table, the chart and the strip."""
    if not ladder:
        return None
    out = {}
    for engine, lad in ladder.items():
        if lad.get("status") != "ok":
            out[engine] = {"error": lad.get("error")}
            continue
        out[engine] = {"table": table_rows(lad), "waterfall": waterfall_svg(lad), "strip": strip_html(lad),
                       "total": lad["total"], "share_sum": lad["share_sum"], "samples": lad.get("samples"),
                       "seconds": {"ladder_blender": lad.get("blender_seconds"), "native_blender": lad.get("native_seconds"),
                                   "core": lad.get("core_seconds")},
                       "side": [side_line(s) for s in lad.get("side", [])]}
    return out


def shares_svg(medians: list, width: int = 620) -> str:
    """Horizontal bars: (label, median share, scenes) per step, in ladder order."""
    if not medians:
        return ""
    row, left = 18, 190
    height = row * len(medians) + 30
    lo = min(0.0, *(m for _, m, _ in medians))
    hi = max(0.0, *(m for _, m, _ in medians)) or 1.0
    span = (hi - lo) or 1.0
    plot = width - left - 50

    def x(v):
        return left + plot * (v - lo) / span

    parts = [f'<svg class="shares" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif" width="{width}" height="{height}" '
             f'viewBox="0 0 {width} {height}" role="img"><title>median share of the gap per step</title>',
             f'<line x1="{x(0):.1f}" y1="4" x2="{x(0):.1f}" y2="{height - 24}" stroke="#888"/>']
    for i, (label, m, n) in enumerate(medians):
        yy = 6 + i * row
        a, b = sorted((x(0), x(m)))
        parts.append(f'<text x="{left - 6}" y="{yy + 11}" font-size="11" text-anchor="end">{esc(label)}</text>')
        parts.append(f'<rect class="share" x="{a:.1f}" y="{yy + 2}" width="{max(0.5, b - a):.1f}" height="{row - 6}" '
                     f'fill="{"#c0392b" if m >= 0 else "#2e86c1"}"><title>{esc(label)}: median share '
                     f'{100 * m:.1f}% over {n} scene(s)</title></rect>')
        parts.append(f'<text x="{b + 4:.1f}" y="{yy + 11}" font-size="10">{100 * m:.0f}%</text>')
    parts.append(f'<text x="{left}" y="{height - 8}" font-size="10">median share of the gap over the scenes</text></svg>')
    return "".join(parts)


def _median(xs):
    return statistics.median(xs) if xs else None


def _link(scene: str) -> str:
    return "?scene=" + quote(scene, safe="")


class Answer:
    """The report's opening summary, filled scene by scene (bounded: a few numbers per run)."""

    def __init__(self):
        self.engines: dict = {}

    def _e(self, engine):
        return self.engines.setdefault(engine, {"parity": [], "default": [], "fitted": [], "shares": {}})

    def add(self, scene: dict) -> None:
        name = scene["scene"]
        for r in scene.get("runs") or []:
            if r.get("status") != "ok" or not r.get("delta_e2000") or r.get("not_comparable"):
                continue
            e = self._e(r["engine"])
            if r.get("against", "nodes") == "nodes":
                e["parity"].append((r["delta_e2000"]["mean"], name, r["shading"]))
            else:
                e["default"].append((r["delta_e2000"]["p95"], name, r["shading"]))
                f = r.get("fitted")
                kept = (r.get("fit") or {}).get("status") == "kept" and f and f.get("delta_e2000")
                # the fit as the run uses it: where it was rejected, the default mapping stands
                e["fitted"].append((f["delta_e2000"]["p95"] if kept else r["delta_e2000"]["p95"], name, r["shading"],
                                    bool(kept)))
        for engine, lad in (scene.get("ladder") or {}).items():
            if lad.get("status") != "ok" or lad.get("total") in (None, 0):
                continue
            e = self._e(engine)
            for r in lad["rungs"][1:]:
                if r.get("share") is not None:
                    e["shares"].setdefault(r["key"], []).append((r["share"], name))
                    e.setdefault("rendered", {}).setdefault(r["key"], 0)
                    e["rendered"][r["key"]] += r.get("status") == "rendered"

    def medians(self, engine: str) -> list:
        e = self.engines.get(engine, {})
        sh, ran = e.get("shares", {}), e.get("rendered", {})
        # a step skipped in every scene is 0 by definition, not measured: its label says so
        return [((core_ladder.BY_KEY[k].short or k) + ("" if ran.get(k) else " (skipped in all)"),
                 _median([s for s, _ in sh[k]]), len(sh[k]))
                for k in core_ladder.KEYS if k in sh]

    def lines(self) -> list[tuple[str, str | None]]:
        """(text, scene linked or None) per line, engine by engine."""
        out = []
        for engine in sorted(self.engines):
            e = self.engines[engine]
            if e["parity"]:
                worst = max(e["parity"])
                out.append((f"{engine}: parity (the node setup against the core): median ΔE2000 mean "
                            f"{_f(_median([v for v, _, _ in e['parity']]))} over {len(e['parity'])} runs, worst "
                            f"{_f(worst[0])} ({worst[1]}, {worst[2]})", worst[1]))
            if e["default"]:
                worst = max(e["default"])
                fitted = _median([x[0] for x in e["fitted"]])
                kept = sum(1 for x in e["fitted"] if x[3])
                out.append((f"{engine}: Phong against Blender's own shading: median ΔE2000 p95 "
                            f"{_f(_median([v for v, _, _ in e['default']]))} with the default mapping, {_f(fitted)} "
                            f"fitted (the fit kept in {kept} of {len(e['fitted'])} runs, the default mapping in the "
                            f"others); worst {_f(worst[0])} ({worst[1]}, {worst[2]})", worst[1]))
            if e["shares"]:
                med = [(m, k) for k, (_, m, _) in zip([k for k in core_ladder.KEYS if k in e["shares"]],
                                                        self.medians(engine))]
                m, key = max(med)
                top = max(e["shares"][key])
                out.append((f"{engine}: the costliest approximation: {core_ladder.BY_KEY[key].removes} "
                            f"({key}), median share {100 * m:.0f}% of the gap over {len(e['shares'][key])} scenes; "
                            f"largest in {top[1]} ({100 * top[0]:.0f}%)", top[1]))
        return out

    def text(self) -> list[str]:
        return [t for t, _ in self.lines()]

    def html(self) -> str:
        lines = self.lines()
        if not lines:
            return ""
        items = "".join(f'<li>{esc(t)}' + (f' <a href="{esc(_link(s))}">runs</a>' if s else "") + "</li>"
                        for t, s in lines)
        charts = "".join(f'<h3>{esc(engine)}: median share of each approximation</h3>' + shares_svg(self.medians(engine))
                         for engine in sorted(self.engines) if self.engines[engine]["shares"])
        return (f'<div class="overview answer"><h2>The answer</h2><ul class="answer">{items}</ul>{charts}'
                '<p class="tag">Share of a step: its change of the mean ΔE2000 to the file as saved, divided by the '
                'last rung\'s (the shares of a ladder sum to 1).</p></div>')


def side_line(s: dict) -> str:
    """One line of a side rung: its ΔE2000 against the chain's rung it stands beside, or why not."""
    head = f"{s['key']} ({s['label']}, against {s['against']})"
    if s.get("status") == "ok":
        de = s["vs_against"]["delta_e2000"]
        return f"{head}: ΔE2000 mean {de['mean']:.3g}, p95 {de['p95']:.3g}, max {de['max']:.3g}"
    return f"{head}: {s['status']}: {s['reason']}"
