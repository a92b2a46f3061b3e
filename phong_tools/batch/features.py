"""What each run's picture holds that the core does not model (the worker's scan,
addon/phong_compare/unmodelled.py), with the pixels each feature touches, and whether it
leaves the run comparable at all.

    run_features(worker, engine, config) -> list of entries (kind, label, name, detail, state,
                                            pixels, fraction): every feature of the file, with
                                            what this run's render does with it
    not_comparable(entries, blender_rgba, core_rgba, core_lights, config) -> reason or None

``config``: 'nodes' (the Phong node setup), 'isolated' or 'as-is' (native renders).
A run is not comparable when Blender's image is black while a feature is in it (a fog box, a
scene lit only by what the core does not model), when a feature in the picture covers at least
DOMINATES of it, when a native run's only lights are ones the core does not model, when no
pixel is covered in both images (nothing compared), or when every surface is black in both
(nothing lit: a scene lit only by its world, whose isolating render has none). Such a run keeps
its numbers, but is never reported as a match.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

DOMINATES = 0.5  # a feature shown over at least half the picture makes the run not comparable
BLACK = 1e-3  # linear: an image whose every pixel is below this is black
LABELS = {
    "depth_of_field": "depth of field", "motion_blur": "motion blur", "object_volume": "object volume",
    "world_volume": "world volume", "light_nodes": "light node tree / IES", "area_light": "area light",
    "emission_lighting": "emission lighting other surfaces", "transparency": "transparency / alpha blending",
    "transmission": "transmission", "subsurface": "subsurface scattering", "normal_map": "normal / bump map",
    "displacement": "displacement", "texture": "texture", "vertex_colours": "vertex colours",
    "missing_image": "missing image", "hdri_world": "HDRI / textured world", "particles": "particles and hair",
    "curves_text": "curves and text", "grease_pencil": "grease pencil", "compositor": "compositor",
    "view_transform": "view transform / look / exposure", "shader": "shader the mapping does not cover",
    "holdout": "holdout / shadow catcher", "backface_culling": "back-face culling",
}
UNMODELLED_LIGHTS = ("area_light", "light_nodes")


def _object_numbers(names, mesh_names, objects) -> list[int]:
    """Surface-id object numbers of the core meshes drawn from the objects ``names``."""
    wanted = set(names)
    nums = set()
    for i, mesh in enumerate(mesh_names or []):
        src = mesh.split(" (instance ")[0]
        if src in wanted and objects is not None and i < len(objects) and objects[i]:
            nums.add(int(objects[i]))
    return sorted(nums)


def _ids(folder: Path, engine: str):
    p = folder / f"{engine}-surface.npz"
    return np.load(p)["ids"] if p.exists() else None


def run_features(folder: Path, worker: dict, engine: str, config: str) -> list[dict]:
    feats = worker.get("features") or []
    if not feats:
        return []
    ids = _ids(folder, engine)
    objects = (worker.get("surface_ids") or {}).get("objects")
    total = int(worker.get("width") or 0) * int(worker.get("height") or 0)
    out = []
    for f in feats:
        state = (f.get("runs") or {}).get(config, "in picture")
        pixels = None
        if f.get("scope") == "image":
            pixels = total
        elif f.get("scope") == "objects" and f.get("objects") and ids is not None and objects is not None:
            nums = _object_numbers(f["objects"], worker.get("mesh_names"), objects)
            pixels = int(np.isin(ids[..., 0], nums).sum()) if nums else None
        elif f.get("scope") == "background" and ids is not None:
            pixels = int((ids[..., 0] < 0).sum())
        out.append({"kind": f["kind"], "label": LABELS.get(f["kind"], f["kind"]), "name": f["name"],
                    "detail": f["detail"], "state": state, "pixels": pixels,
                    "fraction": (pixels / total) if pixels is not None and total else None})
    return out


def _surfaces_black(rgba) -> bool:
    """Whether the image has surfaces (alpha above 0.5) and every one of them is black."""
    if rgba is None:
        return False
    a = np.asarray(rgba)
    covered = a[..., 3] > 0.5
    return bool(covered.any()) and float(np.abs(a[covered][:, :3]).max()) < BLACK


def not_comparable(entries: list[dict], blender_rgba, core_rgba, core_lights: int, config: str,
                   pixels_compared: int | None = None) -> str | None:
    """Why a run cannot be compared (its picture dominated by what the core does not model, or
    no pixel covered in both images: ``pixels_compared`` 0), or None."""
    if pixels_compared == 0:
        return ("no pixel shows a surface in both Blender's image and the core's: nothing was compared "
                "(see the coverage mismatch)")
    if _surfaces_black(blender_rgba) and _surfaces_black(core_rgba):
        return (f"every surface is black in both images ({core_lights} light(s) the core models; none reaches a "
                "surface that reflects it, none emits): the shading was not compared")
    shown = [e for e in entries if e["state"] == "in picture"]
    if not shown:
        return None
    blender_black = blender_rgba is not None and float(np.max(np.asarray(blender_rgba)[..., :3], initial=0.0)) < BLACK
    core_black = core_rgba is not None and float(np.max(np.asarray(core_rgba)[..., :3], initial=0.0)) < BLACK
    names = "; ".join(f"{e['label']} ({e['name']})" for e in shown[:3]) + (" ..." if len(shown) > 3 else "")
    if blender_black:
        both = " and the core's" if core_black else ""
        return f"Blender's image{both} is black, with {names} in the picture"
    big = [e for e in shown if e["fraction"] is not None and e["fraction"] >= DOMINATES and e["kind"] != "curves_text"]
    if big:
        e = max(big, key=lambda x: x["fraction"])
        return f"{e['label']} ({e['name']}) covers {100 * e['fraction']:.0f}% of the picture"
    if config != "nodes" and core_lights == 0 and any(e["kind"] in UNMODELLED_LIGHTS for e in shown):
        lights = "; ".join(e["name"] for e in shown if e["kind"] in UNMODELLED_LIGHTS)
        return f"the only lights are ones the core does not model ({lights})"
    return None
