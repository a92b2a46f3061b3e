"""The batch report as one HTML page (index.html): a sortable table of every run, and per scene
the core and Blender images (hover or click to flip), the ΔE heat map and the statistics.

``index.html?scene=NAME`` shows one scene's section alone (a link to share).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from phong_core.files import write_text


def worst(run: dict) -> float:
    de = run.get("delta_e2000")
    return de["p99"] if de else float("inf")


def scene_badness(scene: dict) -> float:
    if scene["status"] != "ok":
        return float("inf")
    return max((worst(r) for r in scene["runs"]), default=0.0)


def _fmt(x, digits=3):
    if x is None or x == "":
        return ""
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


PAGE_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em;color:#222;background:#fafafa}
h1{margin-bottom:.2em} .meta{color:#666;font-size:.9em}
table{border-collapse:collapse;font-size:.85em;margin:1em 0}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right} th{background:#eee;cursor:pointer;user-select:none}
td.l,th.l{text-align:left} tr.err td{background:#fde2e2} th.sorted-desc::after{content:" \\25BC"} th.sorted-asc::after{content:" \\25B2"}
.scene{background:#fff;border:1px solid #ddd;border-radius:6px;padding:.8em;margin:1em 0}
.run{display:flex;gap:1em;align-items:flex-start;flex-wrap:wrap;margin:.6em 0}
.flip{position:relative;cursor:pointer} .flip img{display:block;max-width:480px;image-rendering:pixelated}
.flip .b{position:absolute;left:0;top:0;opacity:0} .flip:hover .b,.flip.show-b .b{opacity:1}
.tag{font-size:.75em;color:#555} .heat img{max-width:560px} .stats td,.stats th{font-size:.8em}
.error{color:#a00}
"""

PAGE_JS = """
(function(){  // index.html?scene=NAME shows that scene's section alone (a link to share)
  var only=new URLSearchParams(window.location.search).get('scene'); if(!only){return;}
  document.querySelectorAll('body > h2, body > img, #runs').forEach(function(e){e.style.display='none';});
  document.querySelectorAll('.scene').forEach(function(e){if(e.id!==only){e.style.display='none';}});
})();
window.addEventListener('load',function(){
  document.querySelectorAll('img').forEach(function(im){
    if(!im.complete||im.naturalWidth===0){console.error('image failed to load: '+im.getAttribute('src'));}
  });
});
document.querySelectorAll('.flip').forEach(function(f){
  f.addEventListener('click',function(){f.classList.toggle('show-b');
    var t=f.parentNode.querySelector('.which'); if(t){t.textContent=f.classList.contains('show-b')?'Blender':'core';}});
});
(function(){
  var table=document.getElementById('runs'); if(!table){return;}
  var heads=table.querySelectorAll('th');
  function key(td){var v=td.getAttribute('data-v'); if(v===null){v=td.textContent;}
    var n=parseFloat(v); return isNaN(n)?v.toLowerCase():n;}
  heads.forEach(function(th,i){th.addEventListener('click',function(){
    var body=table.tBodies[0], rows=Array.prototype.slice.call(body.rows);
    var desc=!th.classList.contains('sorted-desc');
    heads.forEach(function(h){h.classList.remove('sorted-desc','sorted-asc');});
    th.classList.add(desc?'sorted-desc':'sorted-asc');
    rows.sort(function(a,b){var x=key(a.cells[i]),y=key(b.cells[i]);
      if(x<y){return desc?1:-1;} if(x>y){return desc?-1:1;} return 0;});
    rows.forEach(function(r){body.appendChild(r);});
  });});
})();
"""


NATIVE_CONFIG = {"isolated": "isolating configuration: direct light only, no shadows, light radius 0, no world light",
                 "as-is": "the file as saved: shadows, bounces, light radii and world light included"}


def _flip_pair(a_src: str, a_alt: str, b_src: str, label_a: str) -> str:
    esc = html.escape
    return (f'<div><div class="flip" title="hover or click: Blender"><img class="a" src="{esc(a_src)}" alt="{esc(a_alt)}">'
            f'<img class="b" src="{esc(b_src)}" alt="Blender"></div>'
            f'<div class="tag">showing <span class="which">{esc(label_a)}</span> (hover or click for Blender)</div></div>')


def _stats_rows(rows) -> str:
    return "".join(f"<tr><th>{html.escape(k)}</th>" + "".join(f"<td>{v}</td>" for v in vals) + "</tr>" for k, vals in rows)


def _parity_run(r: dict) -> str:
    esc = html.escape
    im = r["images"]
    de = r["delta_e2000"]
    stats = ('<table class="stats"><tr><th>ΔE2000 mean</th><td>' + _fmt(de["mean"]) + '</td></tr>'
             + "".join(f"<tr><th>{k}</th><td>{_fmt(de[k])}</td></tr>" for k in ("p95", "p99", "p999", "max"))
             + f'<tr><th>&gt; JND (1)</th><td>{_fmt(100 * r["above_jnd"], 3)}%</td></tr>'
             + f'<tr><th>ΔE ITP max</th><td>{_fmt(r["delta_e_itp"]["max"])}</td></tr>'
             + f'<tr><th>coverage mismatch</th><td>{r["coverage_mismatch_pixels"]} px</td></tr>'
             + (f'<tr><th>visibility mismatch (cyan)</th><td>{r["visibility_mismatch_pixels"]} px</td></tr>'
                f'<tr><th>max ΔE, all covered</th><td>{_fmt(r["delta_e2000_all"]["max"])}</td></tr>'
                if r.get("delta_e2000_all") else "")
             + f'<tr><th>pixels compared</th><td>{r["pixels_compared"]}</td></tr>'
             + f'<tr><th>max |linear diff|</th><td>{_fmt(r["max_abs_linear"])}</td></tr>'
             + f'<tr><th>PSNR (OIIO)</th><td>{_fmt(r["oiio"]["PSNR"])}</td></tr>'
             + f'<tr><th>core / Blender</th><td>{_fmt(r["core_seconds"])} s / {_fmt(r["blender_seconds"])} s</td></tr>'
             + "</table>")
    return (f'<h3>{esc(r["engine"])} &middot; {esc(r["shading"])}</h3><div class="run">'
            + _flip_pair(im["core"], "core", im["blender"], "core")
            + f'<div class="heat"><img src="{esc(im["heat"])}" alt="ΔE2000 heat map"></div>{stats}</div>')


def _metric_rows(default: dict, fitted: dict | None) -> list:
    rows = []
    for label, key in (("ΔE2000", "delta_e2000"), ("ΔE HyAB", "delta_e_hyab"), ("FLIP", "flip")):
        for stat in ("mean", "p95", "max"):
            d = (default.get(key) or {}).get(stat)
            f = ((fitted or {}).get(key) or {}).get(stat)
            rows.append((f"{label} {stat}", [_fmt(d), _fmt(f) if fitted else ""]))
    return rows


def _native_run(r: dict) -> str:
    esc = html.escape
    im, fitted = r["images"], r.get("fitted")
    floor = r.get("noise_floor") or {}
    rows = _metric_rows(r, fitted)
    rows.append(("pixels compared", [str(r.get("pixels_compared", "")), str((fitted or {}).get("pixels_compared", ""))]))
    rows.append(("noise floor (max ΔE2000, two seeds)", [_fmt(floor.get("max")), ""]))
    stats = ('<table class="stats"><tr><th></th><th>default mapping</th><th>fitted</th></tr>' + _stats_rows(rows)
             + "</table>")
    heats = "".join(f'<div class="heat"><div class="tag">{esc(t)}</div><img src="{esc(im[k])}" alt="{esc(t)}"></div>'
                    for k, t in (("heat", "ΔE2000, default mapping"), ("heat_hyab", "ΔE HyAB"), ("heat_flip", "FLIP"))
                    if k in im)
    out = [f'<h4>{esc(r["engine"])} native &middot; core {esc(r["shading"])}</h4><div class="run">',
           _flip_pair(im["core"], "core, default mapping", im["blender"], "core (default mapping)"), heats, stats, "</div>"]
    if fitted:
        heats_f = "".join(f'<div class="heat"><div class="tag">{esc(t)}</div><img src="{esc(im[k])}" alt="{esc(t)}"></div>'
                          for k, t in (("heat_fitted", "ΔE2000, fitted"), ("heat_hyab_fitted", "ΔE HyAB, fitted"),
                                       ("heat_flip_fitted", "FLIP, fitted")) if k in im)
        mats = "".join(f'<tr><td class="l">{esc(name)}</td><td>{_vec(m["diffuse"])}</td><td>{_vec(m["specular"])}</td>'
                       f'<td>{_fmt(m["shininess"])}</td><td class="l">{esc(str(m.get("specular_model", "")))}</td></tr>'
                       for name, m in fitted["materials"].items())
        out += ['<div class="run">', _flip_pair(im["core_fitted"], "core, fitted", im["blender"], "core (fitted)"),
                heats_f, '<table class="stats"><tr><th class="l">material</th><th>Kd</th><th>Ks</th><th>n</th>'
                '<th class="l">model</th></tr>' + mats + "</table></div>"]
    elif r.get("fit_error"):
        out.append(f'<p class="error">{esc(r["fit_error"])}</p>')
    if r.get("floor_note"):
        out.append(f'<p class="error">{esc(r["floor_note"])}</p>')
    return "".join(out)


def _engine_gap(gap: dict) -> str:
    esc = html.escape
    im = gap["images"]
    rows = [(f"{label} {stat}", [_fmt((gap.get(key) or {}).get(stat))])
            for label, key in (("ΔE2000", "delta_e2000"), ("ΔE HyAB", "delta_e_hyab"), ("FLIP", "flip"))
            for stat in ("mean", "p95", "max")]
    heats = "".join(f'<div class="heat"><div class="tag">{esc(t)}</div><img src="{esc(im[k])}" alt="{esc(t)}"></div>'
                    for k, t in (("heat", "ΔE2000"), ("heat_hyab", "ΔE HyAB"), ("heat_flip", "FLIP")) if k in im)
    return ('<h4>The engines\' own gap: EEVEE native against Cycles native</h4><div class="run">' + heats
            + '<table class="stats">' + _stats_rows(rows) + "</table></div>")


def _split_table(split: dict, wall) -> str:
    if not any(split.values()):
        return ""
    total = sum(split.values())
    cells = "".join(f"<tr><th>{html.escape(k.replace('_', ' '))}</th><td>{v:.1f} s</td><td>{100 * v / total:.0f}%</td></tr>"
                    for k, v in split.items() if v)
    return ('<h2>Where the time went</h2><table class="stats">' + cells
            + f'<tr><th>sum over files</th><td>{total:.1f} s</td><td></td></tr>'
            + (f'<tr><th>wall time of the batch</th><td>{wall:.1f} s</td><td></td></tr>' if wall else "") + "</table>")


def _vec(v) -> str:
    return "(" + ", ".join(_fmt(float(x)) for x in v) + ")"


def write_html(path: Path, report: dict, plot: bool) -> None:
    esc = html.escape
    rows = []
    for s in report["scenes"]:
        for r in (s["runs"] or [{"engine": "", "shading": "", "status": "error", "error": s.get("error")}]):
            de = r.get("delta_e2000") or {}
            err = r.get("status", s["status"]) != "ok"
            bad = float("inf") if err else worst(r)
            cells = [f'<td class="l"><a href="#{esc(s["scene"])}">{esc(s["scene"])}</a></td>',
                     f'<td class="l">{esc(r.get("engine", ""))}</td>', f'<td class="l">{esc(r.get("shading", ""))}</td>',
                     f'<td class="l">{esc(r.get("against", "nodes"))}</td>']
            for k in ("mean", "p95", "p99", "p999", "max"):
                v = de.get(k)
                cells.append(f'<td data-v="{v if v is not None else (1e9 if err else "")}">{_fmt(v)}</td>')
            aj = r.get("above_jnd")
            cells.append(f'<td data-v="{aj if aj is not None else ""}">{_fmt(100 * aj, 3) + "%" if aj is not None else ""}</td>')
            cm = r.get("coverage_mismatch")
            cells.append(f'<td data-v="{cm if cm is not None else ""}">{_fmt(100 * cm, 3) + "%" if cm is not None else ""}</td>')
            vm = r.get("visibility_mismatch")
            cells.append(f'<td data-v="{vm if vm is not None else ""}">{_fmt(100 * vm, 3) + "%" if vm is not None else ""}</td>')
            cells.append(f'<td>{_fmt(r.get("core_seconds"))}</td><td>{_fmt(r.get("blender_seconds"))}</td>')
            cells.append(f'<td class="l error">{esc(r.get("error") or "")}</td>')
            rows.append((bad, f'<tr class="{"err" if err else ""}">' + "".join(cells) + "</tr>"))
    rows.sort(key=lambda t: -t[0])
    table = ('<table id="runs"><thead><tr><th class="l">scene</th><th class="l">engine</th><th class="l">shading</th>'
             '<th class="l">against</th><th>ΔE mean</th><th>p95</th><th class="sorted-desc">p99</th><th>p99.9</th><th>max</th>'
             '<th>&gt; JND</th><th>coverage mismatch</th><th>visibility mismatch</th><th>core s</th><th>Blender s</th><th class="l">error</th>'
             '</tr></thead><tbody>' + "".join(r for _, r in rows) + "</tbody></table>")
    sections = []
    for s in sorted(report["scenes"], key=lambda s: -scene_badness(s)):
        parts = [f'<div class="scene" id="{esc(s["scene"])}"><h2>{esc(s["scene"])}</h2>'
                 f'<div class="meta">{esc(s["blend"])} &middot; {_fmt(s.get("width"))}x{_fmt(s.get("height"))} &middot; '
                 f'{_fmt(s.get("triangles"))} triangles &middot; {_fmt(s.get("lights"))} lights &middot; '
                 f'{esc(str(s.get("color_space") or ""))} &middot; Blender {esc(str(s.get("blender_version") or ""))}</div>']
        if s.get("error"):
            parts.append(f'<p class="error">{esc(s["error"])}</p>')
        if s.get("skipped"):
            parts.append('<details><summary>skipped: ' + str(len(s["skipped"])) + '</summary><ul>'
                         + "".join(f"<li>{esc(str(n))}: {esc(str(w))}</li>" for n, w in s["skipped"]) + "</ul></details>")
        native = [r for r in s["runs"] if r.get("against") == "native"]
        for r in s["runs"]:
            if r.get("status") != "ok":
                parts.append(f'<p class="error">{esc(r["engine"])} / {esc(r["shading"])} / {esc(r.get("against", "nodes"))}: '
                             f'{esc(r.get("error") or "")}</p>')
            elif r.get("against", "nodes") == "nodes":
                parts.append(_parity_run(r))
        if native:
            config = s.get("native_config", "isolated")
            parts.append(f'<h3 class="native">Against Blender\'s own shading ({esc(NATIVE_CONFIG[config])})</h3>'
                         '<p class="tag">Blender renders the file\'s own materials and lights; the core renders the Phong '
                         'model with the default mapping from them, and with Phong parameters fitted to each material.</p>')
            parts += [_native_run(r) for r in native if r.get("status") == "ok"]
            if s.get("native_engine_gap"):
                parts.append(_engine_gap(s["native_engine_gap"]))
        parts.append("</div>")
        sections.append("".join(parts))
    n_err = sum(s["status"] != "ok" for s in report["scenes"])
    page = (
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Phong vs Blender: batch report</title>"
        f"<style>{PAGE_CSS}</style></head><body>"
        "<h1>Phong vs Blender</h1>"
        f'<div class="meta">{len(report["scenes"])} scenes, {n_err} with errors &middot; {esc(report["generated"])} &middot; '
        f'{esc(report["machine"])} &middot; settings {esc(json.dumps(report["settings"]))} &middot; shard {esc(report["shard"])}</div>'
        + _split_table(report.get("time_split") or {}, report.get("seconds"))
        + ('<h2>Speed against error</h2><img src="speed_error.png" alt="speed against error plot">' if plot else "")
        + "<h2>All runs (click a column to sort; worst first)</h2>" + table
        + "".join(sections) + f"<script>{PAGE_JS}</script></body></html>")
    write_text(path, page)


