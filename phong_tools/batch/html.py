"""The batch report as one HTML page (index.html), usable at any size.

The page carries the report's data (the table of every run and each scene's section, worst
first) as JSON, and draws from it only what is on screen: the table of runs a page of 100 rows
at a time (click a column to sort every run by it), the scenes' sections ten at a time, with
images loaded as they scroll into view. A report of 10,000 runs opens as fast as one of ten
(phong_tools/bench/speed.py measures it). Everything from the report reaches the page as text
(textContent), never as markup: file and object names cannot inject anything; the one exception,
the ladder's chart and image strip, is markup made by ladder_report.py with every text escaped.

Per scene: the core and Blender images (hover or click to flip), the ΔE heat map and the
statistics of each parity run; against Blender's own shading, the default mapping and the fitted
parameters side by side, their CIEDE2000 / HyAB / FLIP heat maps, the noise floor and the
engines' own gap; with ``--ladder``, the ladder (its waterfall chart, the rung images to flip
through and its table) per engine. The page opens with the answer (ladder_report.Answer).
``index.html?scene=NAME`` shows one scene's section alone (a link to share).
"""

from __future__ import annotations

import html
import json
import shutil
from pathlib import Path

from phong_core.files import atomic_path

from .ladder_report import Answer, page_ladder


def largest_share(split: dict) -> tuple[str, float, float] | None:
    """(part, seconds, fraction of the total) of the time split's largest part, or None when no
    time was recorded: the next bottleneck, named in the summary and the report page."""
    total = sum(v for v in split.values() if v > 0)
    if not total:
        return None
    k = max(split, key=lambda k: split[k])
    return k, split[k], split[k] / total


def worst(run: dict) -> float:
    """A run's p99 ΔE2000 (inf for a failed run; 0 for a run that is not comparable: no match, no miss)."""
    if run.get("not_comparable"):
        return 0.0
    de = run.get("delta_e2000")
    return de["p99"] if de else float("inf")


def scene_badness(scene: dict) -> float:
    """Worst p99 ΔE2000 of the scene's parity runs (its native runs when it has no parity run)."""
    if scene["status"] != "ok":
        return float("inf")
    runs = [r for r in scene["runs"] if r.get("against", "nodes") == "nodes"] or scene["runs"]
    return max((worst(r) for r in runs), default=0.0)


def _fmt(x, digits=3):
    if x is None or x == "":
        return ""
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


NATIVE_CONFIG = {"isolated": "isolating configuration: direct light only, no shadows, light radius 0, no world light",
                 "as-is": "the file as saved: shadows, bounces, light radii and world light included"}
TABLE = ("scene", "engine", "shading", "against", "ΔE mean", "p95", "p99", "p99.9", "max", "> JND",
         "coverage mismatch", "visibility mismatch", "core s", "Blender s", "error")


def _row(s: dict, r: dict) -> list:
    de = r.get("delta_e2000") or {}
    err = r.get("status", s["status"]) != "ok"
    pct = lambda v: None if v is None else 100.0 * v  # noqa: E731
    whole = not s["runs"]  # a file that failed as a whole: one row for all its runs
    note = f"not comparable: {r['not_comparable']}" if r.get("not_comparable") else ""
    return [s["scene"], r.get("engine", "all" if whole else ""), r.get("shading", "all" if whole else ""),
            r.get("against", "all" if whole else "nodes"),
            *(de.get(k) for k in ("mean", "p95", "p99", "p999", "max")), pct(r.get("above_jnd")),
            pct(r.get("coverage_mismatch")), pct(r.get("visibility_mismatch")), r.get("core_seconds"),
            r.get("blender_seconds"), r.get("error") or (s.get("error") if err and not s["runs"] else "") or note,
            1 if err or note else 0]


def _num(v):
    return None if v is None else float(v)


def _stats_block(r: dict) -> dict:
    """What a section shows of one run (numbers only: the page formats them)."""
    keep = ("engine", "shading", "against", "status", "error", "images", "delta_e2000", "above_jnd", "delta_e_itp",
            "delta_e_hyab", "flip", "coverage_mismatch_pixels", "visibility_mismatch_pixels", "delta_e2000_all",
            "pixels_compared", "max_abs_linear", "core_seconds", "blender_seconds", "noise_floor", "floor_note",
            "fit_error", "per_material", "fit", "not_comparable", "features", "time_split")
    out = {k: r[k] for k in keep if k in r}
    if r.get("oiio"):
        out["psnr"] = _num(r["oiio"].get("PSNR")) if r["oiio"].get("PSNR") != float("inf") else "inf"
    if r.get("fitted"):
        f = r["fitted"]
        out["fitted"] = {k: f[k] for k in ("delta_e2000", "delta_e_hyab", "flip", "pixels_compared", "materials",
                                           "per_material", "fitted_materials") if k in f}
    return out


def page_rows(s: dict) -> list:
    """The table rows of one scene (a failed file is one row)."""
    return [_row(s, r) for r in (s["runs"] or [{"status": "error", "error": s.get("error")}])]


def page_section(s: dict) -> dict:
    """What the page shows of one scene in its section."""
    return {"scene": s["scene"], "blend": s.get("blend"), "status": s["status"], "error": s.get("error"),
            "badness": min(scene_badness(s), 1e300), "width": s.get("width"), "height": s.get("height"),
            "triangles": s.get("triangles"), "lights": s.get("lights"), "color_space": s.get("color_space"),
            "blender_version": s.get("blender_version"), "skipped": s.get("skipped") or [],
            "gpu_backend": s.get("gpu_backend"), "gpu_backend_notes": s.get("gpu_backend_notes") or [],
            "native_config": s.get("native_config"), "native_engine_gap": s.get("native_engine_gap"),
            "runs": [_stats_block(r) for r in s["runs"]], "ladder": page_ladder(s.get("ladder"))}


PAGE_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em;color:#222;background:#fafafa}
h1{margin-bottom:.2em} .meta{color:#666;font-size:.9em}
table{border-collapse:collapse;font-size:.85em;margin:1em 0}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right} #runs th{background:#eee;cursor:pointer;user-select:none}
td.l,th.l{text-align:left} tr.err td{background:#fde2e2} th.sorted-desc::after{content:" \\25BC"} th.sorted-asc::after{content:" \\25B2"}
.scene{background:#fff;border:1px solid #ddd;border-radius:6px;padding:.8em;margin:1em 0}
.run{display:flex;gap:1em;align-items:flex-start;flex-wrap:wrap;margin:.6em 0}
.flip{position:relative;cursor:pointer} .flip img{display:block;max-width:480px;image-rendering:pixelated}
.flip .b{position:absolute;left:0;top:0;opacity:0} .flip:hover .b,.flip.show-b .b{opacity:1}
.tag{font-size:.75em;color:#555} .heat img{max-width:560px} .stats td,.stats th{font-size:.8em} tr.largest th,tr.largest td{font-weight:bold}
.error{color:#a00} .pager{margin:.5em 0} .pager button{margin-right:.5em}
.scene,.meta,p.error,li,td.error{overflow-wrap:anywhere} #runs{overflow-x:auto;max-width:100%}
td.error{white-space:normal} tr.note td{border-top:none;font-size:.95em} .flip img,.heat img{max-width:100%} .run>*{min-width:0}
.features li{font-size:.85em}
.answer li{margin:.3em 0} .ladder-strip{outline:none;margin:.5em 0} .ladder-strip .frames{position:relative;display:inline-block}
.ladder-strip .frames>*{display:none} .ladder-strip .frames>.on{display:block}
.ladder-strip img{width:480px;max-width:100%;image-rendering:pixelated} .ladder-strip .skipped{width:480px;padding:2em 1em;background:#eee}
.ladder-strip .rungs button{font-size:.75em;margin:.1em} .ladder-strip .rungs button.on{background:#333;color:#fff}
.ladder-strip:focus{box-shadow:0 0 0 2px #69c}
"""

PAGE_JS = r"""
(function(){
var D = JSON.parse(document.getElementById('report-data').textContent);
var PAGE = 100, SCENES = 10;
function el(tag, attrs, kids){ var e = document.createElement(tag);
  for (var k in (attrs||{})) { if (k === 'text') { e.textContent = attrs[k]; } else { e.setAttribute(k, attrs[k]); } }
  (kids||[]).forEach(function(c){ if (c) { e.appendChild(typeof c === 'string' ? document.createTextNode(c) : c); } });
  return e; }
function fmt(v, d){ if (v === null || v === undefined || v === '') { return ''; }
  if (typeof v === 'number') { return Number(v.toPrecision(d || 3)).toString(); } return String(v); }
function pct(v){ return v === null || v === undefined ? '' : fmt(v) + '%'; }
function img(src, alt, cls){ var i = el('img', {src: src, alt: alt, loading: 'lazy'}); if (cls) { i.className = cls; }
  i.addEventListener('error', function(){ console.error('image failed to load: ' + src); }); return i; }
function flip(a, b, label){ var f = el('div', {'class': 'flip', title: 'hover or click: Blender'}, [img(a, label, 'a'), img(b, 'Blender', 'b')]);
  var which = el('span', {'class': 'which', text: label});
  f.addEventListener('click', function(){ f.classList.toggle('show-b'); which.textContent = f.classList.contains('show-b') ? 'Blender' : label; });
  return el('div', {}, [f, el('div', {'class': 'tag'}, ['showing ', which, ' (hover or click for Blender)'])]); }
function table(rows, cls){ var t = el('table', {'class': cls || 'stats'});
  rows.forEach(function(r){ t.appendChild(el('tr', {}, r.map(function(c, i){ return el(i === 0 ? 'th' : 'td', {text: c}); }))); });
  return t; }
function heat(src, label){ return el('div', {'class': 'heat'}, [el('div', {'class': 'tag', text: label}), img(src, label)]); }

// ------------------------------------------------------------------ the table of runs
var sortCol = 6, desc = true, page = 0;
function key(row, c){ var v = row[c]; if (row[row.length - 1] && c >= 4 && c <= 13) { return desc ? Infinity : -Infinity; }
  return v === null || v === undefined ? (desc ? -Infinity : Infinity) : (typeof v === 'string' ? v.toLowerCase() : v); }
function sortRows(){ D.rows.sort(function(a, b){ var x = key(a, sortCol), y = key(b, sortCol);
  if (x < y) { return desc ? 1 : -1; } if (x > y) { return desc ? -1 : 1; } return 0; }); }
function drawTable(){
  var box = document.getElementById('runs'); box.textContent = '';
  var head = el('tr', {}, D.columns.slice(0, 14).map(function(c, i){
    var th = el('th', {'class': (i < 4 || i === 14 ? 'l' : '') + (i === sortCol ? (desc ? ' sorted-desc' : ' sorted-asc') : ''), text: c});
    th.addEventListener('click', function(){ if (sortCol === i) { desc = !desc; } else { sortCol = i; desc = true; } page = 0; sortRows(); drawTable(); });
    return th; }));
  var body = el('tbody');
  D.rows.slice(page * PAGE, (page + 1) * PAGE).forEach(function(r){
    var tr = el('tr', {'class': r[r.length - 1] ? 'err' : ''});
    tr.appendChild(el('td', {'class': 'l'}, [el('a', {href: '?scene=' + encodeURIComponent(r[0]), text: r[0]})]));
    for (var i = 1; i < 4; i++) { tr.appendChild(el('td', {'class': 'l', text: r[i]})); }
    for (i = 4; i < 9; i++) { tr.appendChild(el('td', {text: fmt(r[i])})); }
    for (i = 9; i < 12; i++) { tr.appendChild(el('td', {text: pct(r[i])})); }
    tr.appendChild(el('td', {text: fmt(r[12])})); tr.appendChild(el('td', {text: fmt(r[13])}));
    body.appendChild(tr);
    // the error or note on a row of its own, across the table: never cut, whatever the width
    if (r[14]) { body.appendChild(el('tr', {'class': 'note' + (r[r.length - 1] ? ' err' : '')},
                                     [el('td', {'class': 'l error', colspan: '14', text: r[14]})])); } });
  box.appendChild(el('table', {id: 'runs-table'}, [el('thead', {}, [head]), body]));
  box.appendChild(pager(page, Math.ceil(D.rows.length / PAGE), D.rows.length + ' runs', function(p){ page = p; drawTable(); }));
}
function pager(p, pages, what, go){ var box = el('div', {'class': 'pager'});
  var prev = el('button', {text: 'previous'}), next = el('button', {text: 'next'});
  prev.disabled = p <= 0; next.disabled = p >= pages - 1;
  prev.addEventListener('click', function(){ go(p - 1); }); next.addEventListener('click', function(){ go(p + 1); });
  box.appendChild(prev); box.appendChild(next);
  box.appendChild(document.createTextNode('page ' + (p + 1) + ' of ' + Math.max(pages, 1) + ' (' + what + ')')); return box; }

// ------------------------------------------------------------------ scene sections
function parity(r){ var de = r.delta_e2000, im = r.images;
  var rows = [['ΔE2000 mean', fmt(de.mean)], ['p95', fmt(de.p95)], ['p99', fmt(de.p99)], ['p999', fmt(de.p999)],
              ['max', fmt(de.max)], ['> JND (1)', pct(100 * r.above_jnd)], ['ΔE ITP max', fmt(r.delta_e_itp.max)],
              ['coverage mismatch', r.coverage_mismatch_pixels + ' px']];
  if (r.delta_e2000_all) { rows.push(['visibility mismatch (cyan)', r.visibility_mismatch_pixels + ' px']);
    rows.push(['max ΔE, all covered', fmt(r.delta_e2000_all.max)]); }
  rows.push(['pixels compared', String(r.pixels_compared)], ['max |linear diff|', fmt(r.max_abs_linear)],
            ['PSNR (OIIO)', fmt(r.psnr)], ['core / Blender', fmt(r.core_seconds) + ' s / ' + fmt(r.blender_seconds) + ' s']);
  return [el('h3', {text: r.engine + ' \u00b7 ' + r.shading}),
          el('div', {'class': 'run'}, [flip(im.core, im.blender, 'core'), heat(im.heat, 'ΔE2000'), table(rows)])]; }
function metricRows(a, b){ var out = [['', 'default mapping', b ? 'fitted' : '']];
  [['ΔE2000', 'delta_e2000'], ['ΔE HyAB', 'delta_e_hyab'], ['FLIP', 'flip']].forEach(function(m){
    ['mean', 'p95', 'max'].forEach(function(s){ out.push([m[0] + ' ' + s, fmt((a[m[1]] || {})[s]), b ? fmt((b[m[1]] || {})[s]) : '']); }); });
  return out; }
function native(r){ var im = r.images, f = r.fitted, floor = r.noise_floor || {};
  var rows = metricRows(r, f); rows.push(['pixels compared', String(r.pixels_compared), f ? String(f.pixels_compared) : '']);
  rows.push([floor.basis ? 'noise floor (max ΔE2000; no seed in this engine, one image)' : 'noise floor (max ΔE2000, two seeds)', fmt(floor.max), '']);
  var out = [el('h4', {text: r.engine + ' native \u00b7 core ' + r.shading}),
    el('div', {'class': 'run'}, [flip(im.core, im.blender, 'core (default mapping)'), heat(im.heat, 'ΔE2000, default mapping'),
      heat(im.heat_hyab, 'ΔE HyAB'), heat(im.heat_flip, 'FLIP'), table(rows)])];
  var v = r.fit || {};
  if (v.note) { out.push(el('p', {'class': v.status === 'kept' ? 'tag' : 'error', text: v.note})); }
  if (f) { var mats = [['material', 'Ka', 'Kd', 'Ks', 'n', 'Ke', 'model', 'ranges', 'used']];
    var rgb = function(c){ return c ? '(' + c.map(function(x){ return fmt(x); }).join(', ') + ')' : ''; };
    Object.keys(f.materials).forEach(function(k){ var m = f.materials[k];
      mats.push([k, rgb(m.ambient), rgb(m.diffuse), rgb(m.specular), fmt(m.shininess), rgb(m.emission), m.specular_model || '',
                 m.ranges || '', m.degenerate ? 'no: degenerate (' + m.degenerate + ')' : (m.used ? 'yes' : 'no')]); });
    out.push(el('div', {'class': 'run'}, [flip(im.core_fitted, im.blender, v.status === 'kept' ? 'core (fitted, kept)' : 'core (fitted, rejected)'),
      heat(im.heat_fitted, 'ΔE2000, fitted'), heat(im.heat_hyab_fitted, 'ΔE HyAB, fitted'), heat(im.heat_flip_fitted, 'FLIP, fitted'),
      table(mats)])); }
  else if (r.fit_error) { out.push(el('p', {'class': 'error', text: r.fit_error})); }
  if (r.floor_note) { out.push(el('p', {'class': 'error', text: r.floor_note})); }
  return out; }
function gap(g){ var im = g.images, rows = metricRows(g, null).slice(1).map(function(r){ return [r[0], r[1]]; });
  return [el('h4', {text: 'The engines\' own gap: EEVEE native against Cycles native'}),
          el('div', {'class': 'run'}, [heat(im.heat, 'ΔE2000'), heat(im.heat_hyab, 'ΔE HyAB'), heat(im.heat_flip, 'FLIP'), table(rows)])]; }
function section(s){
  var box = el('div', {'class': 'scene', id: s.scene}, [el('h2', {text: s.scene}),
    el('div', {'class': 'meta', text: [s.blend, s.width && s.height ? s.width + 'x' + s.height : '',
      s.triangles != null ? fmt(s.triangles) + ' triangles' : '', s.lights != null ? fmt(s.lights) + ' lights' : '',
      s.color_space || '', s.blender_version ? 'Blender ' + s.blender_version : '',
      s.gpu_backend ? 'GPU backend ' + s.gpu_backend : ''].filter(function(x){ return x; }).join(' \u00b7 ')})]);
  s.gpu_backend_notes.forEach(function(n){ box.appendChild(el('p', {'class': 'error', text: n})); });
  if (s.error) { box.appendChild(el('p', {'class': 'error', text: s.error})); }
  if (s.skipped.length) { var ul = el('ul'); s.skipped.forEach(function(x){ ul.appendChild(el('li', {text: x[0] + ': ' + x[1]})); });
    box.appendChild(el('details', {}, [el('summary', {text: 'skipped: ' + s.skipped.length}), ul])); }
  var nat = [];
  s.runs.forEach(function(r){
    if (r.status === 'ok') { extras(r).forEach(function(e){ if ((r.against || 'nodes') === 'nodes') { box.appendChild(e); } else { nat.push(e); } }); }
    if (r.status !== 'ok') { box.appendChild(el('p', {'class': 'error', text: r.engine + ' / ' + r.shading + ' / ' + (r.against || 'nodes') + ': ' + (r.error || '')})); }
    else if ((r.against || 'nodes') === 'nodes') { parity(r).forEach(function(e){ box.appendChild(e); }); }
    else { nat.push(r); } });
  if (nat.length || s.native_engine_gap) {
    box.appendChild(el('h3', {'class': 'native', text: 'Against Blender\'s own shading (' + D.native_config[s.native_config || 'isolated'] + ')'}));
    box.appendChild(el('p', {'class': 'tag', text: 'Blender renders the file\'s own materials and lights; the core renders the Phong model with the default mapping from them, and with Phong parameters fitted to each material.'}));
    nat.forEach(function(r){ if (r instanceof Node) { box.appendChild(r); } else { native(r).forEach(function(e){ box.appendChild(e); }); } });
    if (s.native_engine_gap) { gap(s.native_engine_gap).forEach(function(e){ box.appendChild(e); }); } }
  if (s.ladder) { Object.keys(s.ladder).forEach(function(engine){ ladder(engine, s.ladder[engine]).forEach(function(e){ box.appendChild(e); }); }); }
  return box; }
function html(markup){ var d = el('div'); d.innerHTML = markup; return d; }  // markup made (and escaped) by ladder_report.py
function ladder(engine, L){
  var out = [el('h3', {'class': 'ladder', text: engine + ': what each approximation costs (the ladder)'})];
  if (L.error) { out.push(el('p', {'class': 'error', text: L.error})); return out; }
  out.push(el('p', {'class': 'tag', text: 'Each rung removes one approximation from the one before; the bars are the change of the mean \u0394E2000 to the file as saved (grey band: the noise floor, grey bar: a step within the noise). Gap to the last rung ' + fmt(L.total) + ', shares sum to ' + fmt(L.share_sum) + '. Blender rungs at most ' + L.samples + ' samples. Blender time: ladder ' + fmt(L.seconds.ladder_blender) + ' s, the native run ' + fmt(L.seconds.native_blender) + ' s; core ' + fmt(L.seconds.core) + ' s.'}));
  out.push(el('div', {'class': 'run'}, [html(L.waterfall), html(L.strip)]));
  out.push(table(L.table, 'stats ladder-table'));
  L.side.forEach(function(n){ out.push(el('p', {'class': 'tag', text: 'side rung ' + n})); });
  return out; }
function stripShow(strip, k){ var frames = strip.querySelectorAll('.frames>*'), buttons = strip.querySelectorAll('.rungs button');
  k = Math.max(0, Math.min(frames.length - 1, k)); strip.setAttribute('data-k', String(k));
  frames.forEach(function(f, i){ f.classList.toggle('on', i === k); }); buttons.forEach(function(b, i){ b.classList.toggle('on', i === k); });
  var now = strip.querySelector('.now'); if (now) { now.textContent = buttons[k] ? buttons[k].textContent + ' \u2014 ' + buttons[k].title : ''; } }
document.addEventListener('mouseover', function(ev){ var b = ev.target.closest && ev.target.closest('.ladder-strip .rungs button');
  if (b) { stripShow(b.closest('.ladder-strip'), Number(b.getAttribute('data-k'))); } });
document.addEventListener('keydown', function(ev){ var strip = document.activeElement && document.activeElement.closest && document.activeElement.closest('.ladder-strip');
  if (!strip || (ev.key !== 'ArrowRight' && ev.key !== 'ArrowLeft')) { return; }
  stripShow(strip, Number(strip.getAttribute('data-k') || 0) + (ev.key === 'ArrowRight' ? 1 : -1)); ev.preventDefault(); });
function extras(r){ var out = [], where = r.engine + ' \u00b7 ' + r.shading + ' \u00b7 ' + (r.against || 'nodes');
  if (r.not_comparable) { out.push(el('p', {'class': 'error nc', text: where + ': not comparable: ' + r.not_comparable})); }
  var shown = (r.features || []).filter(function(f){ return f.state !== 'no effect'; });
  if (shown.length) { var ul = el('ul', {'class': 'features'});
    shown.forEach(function(f){ ul.appendChild(el('li', {text: f.label + ' \u2014 ' + f.name + ': ' + f.state
      + (f.pixels != null ? ' (' + f.pixels + ' px, ' + fmt(100 * f.fraction) + '%)' : '') + '. ' + f.detail})); });
    out.push(el('details', {}, [el('summary', {text: where + ': not modelled by the core: ' + shown.length}), ul])); }
  if (r.time_split) { var parts = Object.keys(r.time_split).filter(function(k){ return r.time_split[k] > 0.0005; })
      .map(function(k){ return k.replace(/_/g, ' ') + ' ' + fmt(r.time_split[k]) + ' s'; });
    if (parts.length) { out.push(el('p', {'class': 'tag', text: where + ': time ' + parts.join(', ')})); } }
  return out; }
var scenePage = 0;
function drawScenes(only){
  var box = document.getElementById('scenes'); box.textContent = '';
  var list = only ? D.scenes.filter(function(s){ return s.scene === only; }) : D.scenes.slice(scenePage * SCENES, (scenePage + 1) * SCENES);
  if (only && !list.length) { box.appendChild(el('p', {'class': 'error', text: 'no scene named ' + only + ' in this report'})); }
  list.forEach(function(s){ box.appendChild(section(s)); });
  if (!only) { box.appendChild(pager(scenePage, Math.ceil(D.scenes.length / SCENES), D.scenes.length + ' scenes, worst first',
                                     function(p){ scenePage = p; drawScenes(null); box.scrollIntoView(); })); }
}
D.scenes.sort(function(a, b){ return b.badness - a.badness; });  // worst first
var only = new URLSearchParams(window.location.search).get('scene');
if (only) { document.querySelectorAll('.overview').forEach(function(e){ e.style.display = 'none'; }); }
else { sortRows(); drawTable(); }
drawScenes(only);
// when the page was drawn, in ms since navigation started (the bench reads it)
document.documentElement.setAttribute('data-drawn-ms', String(Math.round(performance.now())));
})();
"""


def _split_table(split: dict, wall) -> str:
    if not any(split.values()):
        return ""

    total = sum(split.values())
    top, top_s, top_frac = largest_share(split)
    mark = ' class="largest"'
    cells = "".join(f"<tr{mark if k == top else ''}><th>{html.escape(k.replace('_', ' '))}</th>"
                    f"<td>{v:.1f} s</td><td>{100 * v / total:.0f}%</td></tr>"
                    for k, v in split.items() if v)
    return ('<div class="overview"><h2>Where the time went</h2>'
            f'<p class="largest-share">Largest share: <b>{html.escape(top.replace("_", " "))}</b>, '
            f'{top_s:.1f} s ({100 * top_frac:.0f}% of the time summed over files)</p><table class="stats">' + cells
            + f'<tr><th>sum over files</th><td>{total:.1f} s</td><td></td></tr>'
            + (f'<tr><th>wall time of the batch</th><td>{wall:.1f} s</td><td></td></tr>' if wall else "")
            + "</table></div>")


def _finite(v):
    """``v`` with every NaN or infinite float replaced by None (JSON has neither)."""
    if isinstance(v, float):
        return v if v == v and abs(v) != float("inf") else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def row_json(doc) -> str:
    """One value of the page's data as script-safe JSON."""
    return _json_for_script(doc)


def _json_for_script(doc) -> str:
    """JSON that cannot end its <script> element early (nor open a comment): '<', '>' and '&'
    only occur inside strings, where their \\u escapes mean the same."""
    try:
        text = json.dumps(doc, ensure_ascii=False, allow_nan=False)
    except ValueError:  # a NaN or an infinity somewhere: only then is the document walked
        text = json.dumps(_finite(doc), ensure_ascii=False, allow_nan=False)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:  # a non-UTF-8 file name's bytes (lone surrogates): as JSON escapes
        text = json.dumps(json.loads(text), ensure_ascii=True, allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def write_html_page(path: Path, header: dict, count: int, errors: int, rows, sections, plot: bool,
                    answer: str = "") -> None:
    """index.html from the report's header and the page data written so far (``rows`` and
    ``sections``: files holding comma-separated JSON values, copied into the page in blocks)."""
    esc = html.escape
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as f:
        f.write("<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Phong vs Blender: batch report"
                f"</title><style>{PAGE_CSS}</style></head><body><h1>Phong vs Blender</h1>"
                f'<div class="meta">{count} scenes, {errors} with errors &middot; {esc(str(header.get("generated")))} &middot; '
                f'{esc(str(header.get("machine")))} &middot; settings {esc(json.dumps(header.get("settings")))} &middot; '
                f'shard {esc(str(header.get("shard")))}</div>'
                + answer
                + _split_table(header.get("time_split") or {}, header.get("seconds"))
                + ('<div class="overview"><h2>Speed against error</h2><img src="speed_error.png" '
                   'alt="speed against error plot"></div>' if plot else "")
                + '<div class="overview"><h2>All runs (click a column to sort; worst first)</h2><div id="runs"></div></div>'
                + '<div id="scenes"></div><script id="report-data" type="application/json">'
                + '{"columns": ' + row_json(TABLE) + ', "native_config": ' + row_json(NATIVE_CONFIG) + ', "rows": [')
        for part, close in ((rows, '], "scenes": ['), (sections, "]}")):
            part.seek(0)
            shutil.copyfileobj(part, f, 1 << 20)
            f.write(close)
        f.write(f"</script><script>{PAGE_JS}</script></body></html>")


def write_html(path: Path, report: dict, plot: bool) -> None:
    """index.html of a report held in memory."""
    import io  # noqa: PLC0415

    answer = Answer()
    for sc in report["scenes"]:
        answer.add(sc)
    rows = io.StringIO(",".join(row_json(r) for sc in report["scenes"] for r in page_rows(sc)))
    sections = io.StringIO(",".join(row_json(page_section(sc)) for sc in report["scenes"]))
    write_html_page(path, report, len(report["scenes"]), sum(sc["status"] != "ok" for sc in report["scenes"]),
                    rows, sections, plot, answer=answer.html())
