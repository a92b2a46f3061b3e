"""Publishing the library: thumbnails, blend_scenes/README.md and thumbs/facts.json.

    content_hash        SHA-256 of an extracted scene's records and arrays (what a file renders)
    publish             move freshly saved files into the library, only those whose content changed
    render_thumbs       extract a saved file and render its thumbnails with phong_core
    phong_summary       the README's "Phong settings" column, read from the extracted scene
    write_readme        blend_scenes/README.md from the facts of every scene
    thumbs_and_readme   all of the above for the scenes given

Thumbnails (blend_scenes/thumbs/*.png) are rendered by phong_core from the scene extracted from
the saved file (addon/phong_compare/extract.py), so they show what the batch compares; this step
needs the project's Python (numpy, OpenImageIO, bpy module). Blender writes memory addresses
into .blend files and two saves of one scene never have the same bytes, so a file in the library
is replaced only when its extracted content (``content_hash``) or the Blender version that saved
it changed; then git sees no change for a scene that did not change.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from phong_core.files import write_text

from .registry import GROUPS, SCENES, SceneSpec


THUMB_WIDTH = 192  # one thumbnail; scenes comparing shading modes get three of MODE_THUMB_WIDTH
MODE_THUMB_WIDTH = 128
THUMB_SPP = 4


def _fmt(v) -> str:
    if isinstance(v, (tuple, list)):
        if max(v) - min(v) < 5e-4:
            return _fmt(v[0])
        return "(" + ", ".join(_fmt(c) for c in v) + ")"
    return f"{float(v):.4g}"


def _field_summary(label, values, limit=6) -> str:
    """'Kd 0.5' when every material has the same value, else the values in material order."""
    texts = [_fmt(v) for v in values]
    if len(set(texts)) == 1:
        return f"{label} {texts[0]}"
    return f"{label} " + " / ".join(texts[:limit]) + (" / ..." if len(texts) > limit else "")


def phong_summary(spec: SceneSpec, scene) -> str:
    """What the extracted scene sets, in the course's symbols (from the core scene itself)."""
    parts = []
    mats = [m for m in scene.materials]
    if spec.group == "plain":
        parts.append("no Phong properties (default mapping)")
    if mats:
        parts.append(", ".join([_field_summary("Ka", [m.ambient for m in mats]),
                                _field_summary("Kd", [m.diffuse for m in mats]),
                                _field_summary("Ks", [m.specular for m in mats]),
                                _field_summary("n", [m.shininess for m in mats])]
                               + ([_field_summary("Ke", [m.emission for m in mats])]
                                  if any(max(m.emission) > 0 for m in mats) else [])))
    kinds = {}
    for lt in scene.lights:
        kinds[lt.type] = kinds.get(lt.type, 0) + 1
    lights = ", ".join(f"{n} {k}" for k, n in kinds.items()) or "no light"
    spots = [lt for lt in scene.lights if lt.type == "spot"]
    if spots:
        lights += "; " + _field_summary("cutoff", [lt.spot_cutoff for lt in spots]) + ", " + _field_summary(
            "exponent", [lt.spot_exponent for lt in spots])
    if any(max(lt.ambient) > 0 for lt in scene.lights):
        lights += "; " + _field_summary("Isa", [lt.ambient for lt in scene.lights])
    if any(_fmt(lt.diffuse) != "1" for lt in scene.lights):
        lights += "; " + _field_summary("Isd", [lt.diffuse for lt in scene.lights])
    parts.append(lights)
    parts.append(f"Ia {_fmt(scene.ambient)}")
    sh = scene.shading
    parts.append(f"{sh.mode} shading, {'R.V' if sh.specular == 'phong' else 'N.H'}, {sh.viewer} viewer"
                 + ("" if sh.two_sided else ", one-sided"))
    if sh.toon and mats:
        parts.append("toon: " + _field_summary("K", [m.toon_bands for m in mats]) + ", edges "
                     + " / ".join("(" + ", ".join(_fmt(e) for e in m.toon_edges[:m.toon_bands - 1]) + ")" for m in mats))
    f = scene.fog
    if f.mode != "off":
        how = f"start {_fmt(f.start)}, end {_fmt(f.end)}" if f.mode == "linear" else f"density {_fmt(f.density)}"
        parts.append(f"fog {f.mode} ({how}, colour {_fmt(f.color)}, {f.distance})")
    parts.append(f"{scene.triangle_count:,} triangles, {scene.render.width}x{scene.render.height}")
    return "; ".join(parts)


def thumb_names(spec: SceneSpec) -> list[tuple[str, str | None]]:
    """(file name, shading override) of the thumbnails of a scene."""
    if spec.modes:
        return [(f"{spec.name}-{m}.png", m) for m in ("flat", "gouraud", "phong")]
    return [(f"{spec.name}.png", None)]


def render_thumbs(spec: SceneSpec, blend: Path, thumbs_dir: Path) -> dict:
    """Extract ``blend`` (scripts disabled), render its thumbnails with the core; facts for README."""
    from phong_compare.pipeline import extract_file  # noqa: PLC0415
    from phong_core.imageio import write_png  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    import bpy  # noqa: PLC0415

    scene, skipped = extract_file(blend)
    saved_by = "{}.{}".format(*bpy.data.version[:2])  # (major, minor, file subversion) of the saving Blender
    renderer = Renderer(scene)
    w = MODE_THUMB_WIDTH if spec.modes else THUMB_WIDTH
    h = max(1, round(w * scene.render.height / scene.render.width))
    thumbs_dir.mkdir(parents=True, exist_ok=True)
    names = []
    for name, mode in thumb_names(spec):
        res = renderer.render(shading=mode, spp=THUMB_SPP, resolution=(w, h))
        write_png(thumbs_dir / name, res.rgba, scene.color_space)
        names.append(name)
    return {"summary": phong_summary(spec, scene), "saved_by": saved_by, "thumbs": names, "content": content_hash(scene),
            "skipped": [f"{n}: {r}" for n, r in skipped]}


README_HEAD = """# blend_scenes: the course's figures and the hard cases

Generated by `scripts/make_scenes.py` (do not edit by hand: rerun it). One compressed .blend per
scene; open one in Blender with the Phong Compare add-on, or run them all through the batch:

    python scripts/batch.py blend_scenes --out out/scenes

Regenerate (files, thumbnails and this page):

    python scripts/make_scenes.py --blender /usr/bin/blender     # saved by Blender 3.4: open in 3.4 and 5.x
    python scripts/make_scenes.py                                # saved by the bpy module (5.x only)

{versions}

Thumbnails are rendered by the core renderer (phong_core, {spp} samples per pixel) from the scene
extracted from each file, i.e. what the batch compares against Blender. The "Phong settings" column
is read from that extracted scene: Ka, Kd, Ks, n (one value when all materials share it, else one
per material in order, separated by /), the lights, the global ambient Ia, the shading and fog.
Scenes marked with three thumbnails compare flat | Gouraud | Phong shading.
"""


def write_readme(out_dir: Path, facts: dict) -> Path:
    versions = sorted({f["saved_by"] for f in facts.values()})
    total = sum((out_dir / f"{name}.blend").stat().st_size for name in facts)
    thumbs = sum((out_dir / "thumbs" / t).stat().st_size for f in facts.values() for t in f["thumbs"])
    if all(v.startswith("3.4") for v in versions):
        opens = "Blender 3.4 to 5.x open them (5.x reads 3.4 files; tests/scenes/test_scenes.py opens each in both)."
    else:
        opens = "A file saved by Blender 4.x or 5.x does not open in 3.4: these need that version or newer."
    vtext = (f"These files were saved by Blender {', '.join(versions)}. {opens} "
             f"Total size: {total / 1024 / 1024:.2f} MiB for {len(facts)} files, thumbnails "
             f"{thumbs / 1024:.0f} KiB (measured by make_scenes.py when it wrote this page).")
    lines = [README_HEAD.format(versions=vtext, spp=THUMB_SPP), "",
             "| Scene | What it shows (course section) | Phong settings | Thumbnail |", "|---|---|---|---|"]
    current = None
    for spec in SCENES:
        f = facts.get(spec.name)
        if f is None:
            continue
        if spec.group != current:
            current = spec.group
            lines.append(f"| **{GROUPS[current]}** | | | |")
        imgs = " ".join(f"![{t}](thumbs/{t})" for t in f["thumbs"])
        shows = f"**{spec.title}.** {spec.shows} *({spec.course})*".replace("|", "\\|")
        lines.append(f"| [`{spec.name}`]({spec.name}.blend) | {shows} | {f['summary'].replace('|', '/')} | {imgs} |")
    notes = [(n, f["skipped"]) for n, f in facts.items() if f["skipped"]]
    if notes:
        lines += ["", "Left out or approximated by the extraction (its `skipped` list):", ""]
        lines += [f"- `{n}`: " + "; ".join(s) for n, s in notes]
    text = "\n".join(lines) + "\n"
    path = out_dir / "README.md"
    write_text(path, text)
    return path


def content_hash(scene) -> str:
    """SHA-256 of an extracted scene's records and arrays: what a file renders, not its bytes
    (Blender writes memory addresses into .blend files, so two saves of one scene differ)."""
    import hashlib  # noqa: PLC0415

    from phong_core.scenefile import scene_to_dict  # noqa: PLC0415

    doc, arrays = scene_to_dict(scene, "arrays.npz")
    doc.pop("name", None)
    h = hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode())
    for key in sorted(arrays):
        a = arrays[key]
        h.update(f"{key}{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def publish(staged: Path, out_dir: Path, specs, facts: dict) -> None:
    """Move each freshly saved file from ``staged`` into ``out_dir``, unless the file already
    there has the same content (then the old bytes stay and git sees no change)."""
    from phong_compare.pipeline import extract_file  # noqa: PLC0415

    import bpy  # noqa: PLC0415

    for spec in specs:
        new = staged / f"{spec.name}.blend"
        if not new.exists():
            raise SystemExit(f"error: {new} was not generated")
        scene, _ = extract_file(new)
        digest = content_hash(scene)
        version = "{}.{}".format(*bpy.data.version[:2])
        old = out_dir / f"{spec.name}.blend"
        same = old.exists() and facts.get(spec.name, {}).get("content") == digest and \
            facts[spec.name].get("saved_by") == version
        if same:
            new.unlink()
        else:
            os.replace(new, old)  # a finished file, renamed within --out (the staging folder is inside it)
        print(f"  {spec.name}.blend  {'unchanged' if same else 'written'}", flush=True)


def _load_facts(out_dir: Path) -> dict:
    path = out_dir / "thumbs" / "facts.json"
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def thumbs_and_readme(specs, out_dir: Path, staged: Path | None = None) -> None:
    facts = _load_facts(out_dir)
    if staged is not None:
        publish(staged, out_dir, specs, facts)
    for spec in specs:
        blend = out_dir / f"{spec.name}.blend"
        if not blend.exists():
            raise SystemExit(f"error: {blend} does not exist: generate it first (without --thumbs-only)")
        t0 = time.perf_counter()
        facts[spec.name] = render_thumbs(spec, blend, out_dir / "thumbs")
        print(f"  thumbs/{spec.name}  {time.perf_counter() - t0:.2f} s", flush=True)
    known = {s.name for s in SCENES}
    facts = {k: v for k, v in facts.items() if k in known and (out_dir / f"{k}.blend").exists()}
    facts_path = out_dir / "thumbs" / "facts.json"
    facts_path.parent.mkdir(parents=True, exist_ok=True)
    write_text(facts_path, json.dumps(facts, indent=1, sort_keys=True) + "\n")
    print(f"wrote {write_readme(out_dir, facts)}")
