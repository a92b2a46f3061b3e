"""What Build and Compare say about each object: rendered exactly, approximated (how) or skipped (why).

No bpy (``gather`` duck-types Blender objects), so plain pytest tests it. The inputs are what
the stages return: the extraction's ``skipped`` list of (label, reason) (extract.py: objects,
lights, materials and the world it left out or replaced), the core scene's meshes and lights,
and the node build's report (nodes.py: notes, lights built as constants). ``classify`` turns
them into one ``Note`` per object, worst first; the panels list them (scene.phong.notes).

- EXACT: both renderers evaluate the Phong model of this object with the same values (from its
  Phong properties, or from its Principled BSDF / light power by the default mapping, which the
  note says); a collection instancer is exact when its instances are;
- APPROXIMATED: rendered, with something replaced: a textured input by its unlinked value, an
  unsupported shader by the viewport colour, an instanced light fixed where it was at Build, an
  area light rendered as a grid of point lights;
- SKIPPED: not in the comparison, and why (hidden in renders, a light portal, invisible to
  camera rays, no Blender object to set up, ...);
- IGNORED: Blender renders nothing for it either (an empty, another camera, outside the view).
"""

from __future__ import annotations

from dataclasses import dataclass

from . import schema

EXACT, APPROXIMATED, SKIPPED, IGNORED = "EXACT", "APPROXIMATED", "SKIPPED", "IGNORED"
STATUSES = (SKIPPED, APPROXIMATED, EXACT, IGNORED)  # display order: worst first
LABELS = {EXACT: "Rendered exactly", APPROXIMATED: "Approximated", SKIPPED: "Skipped", IGNORED: "Nothing to render"}
SHORT = {EXACT: "exact", APPROXIMATED: "approximated", SKIPPED: "skipped", IGNORED: "nothing to render"}
ICONS = {EXACT: "CHECKMARK", APPROXIMATED: "ERROR", SKIPPED: "CANCEL", IGNORED: "DOT"}

# extraction reasons (extract.py) for which Blender renders nothing either
_NOTHING_TO_RENDER = ("a camera that is not the scene camera", "outside the camera view", "no faces")
_INSTANCE = " (instance "


@dataclass(frozen=True)
class Note:
    name: str
    status: str  # one of STATUSES
    text: str  # how it is rendered, or why not


@dataclass
class SceneFacts:
    """What ``classify`` needs to know about the Blender scene (``gather`` reads it)."""

    instancers: dict  # object name -> instanced collection name (collection instances)
    mesh_materials: dict  # core mesh label -> [material names its faces use]
    mapped_materials: set  # material names whose values come from the default mapping
    mapped_lights: set  # light labels whose values come from power and colour


def source_name(label: str) -> tuple[str, str | None]:
    """'Cube (instance 3 from Empty)' -> ('Cube', 'Empty'); 'Cube' -> ('Cube', None)."""
    if _INSTANCE in label and label.endswith(")"):
        head, tail = label.split(_INSTANCE, 1)
        parent = tail[:-1].split(" from ", 1)[1] if " from " in tail else None
        return head, parent
    return label, None


_AREA_GRID = " (area grid "  # extract.AREA_GRID: a point of an area light's grid
_AREA_APPROXIMATED = "area light "  # extract's note on an area light it rendered as a grid


def area_light_name(label: str) -> str:
    """'Panel (area grid 3 of 16)' -> 'Panel' (the area light a grid point stands for)."""
    return label.split(_AREA_GRID, 1)[0] if _AREA_GRID in label and label.endswith(")") else label


def _quoted(label: str, kind: str) -> str | None:
    """"material 'Red'" -> 'Red' (the extraction's label of a material or world note)."""
    prefix = f"{kind} '"
    if label.startswith(prefix) and label.endswith("'"):
        return label[len(prefix):-1]
    return None


def classify(skipped, facts: SceneFacts, lights=(), build_notes=(), lights_fixed=()) -> list[Note]:
    """One Note per object (and one for the world when its colour was approximated), worst first.

    ``skipped``: the extraction's (label, reason) list; ``lights``: labels of the extracted
    lights; ``build_notes``: the node build's 'name: reason' strings; ``lights_fixed``: lights
    the node setup holds as constants (instances)."""
    material_notes: dict[str, list[str]] = {}
    notes: dict[str, Note] = {}
    for label, reason in skipped:
        mat = _quoted(label, "material")
        if mat is not None:
            material_notes.setdefault(mat, []).append(reason)
            continue
        world = _quoted(label, "world")
        if world is not None:
            notes[f"World '{world}'"] = Note(f"World '{world}'", APPROXIMATED, reason)
            continue
        name, parent = source_name(label)
        if parent is not None:  # an instance's own problem: reported on its instancer
            name = parent
        if name in facts.instancers and reason.startswith("not a mesh"):
            continue  # the instancer itself: decided from its instances below
        if reason.startswith(_AREA_APPROXIMATED):  # rendered, as a grid of point lights
            notes[name] = Note(name, APPROXIMATED, reason)
            continue
        status = IGNORED if reason in _NOTHING_TO_RENDER or reason == "not a mesh (EMPTY)" else SKIPPED
        text = "an empty: Blender renders nothing for it either" if reason == "not a mesh (EMPTY)" else reason
        if name not in notes or notes[name].status == IGNORED:
            notes[name] = Note(name, status, text)

    build_problems: dict[str, str] = {}
    for line in build_notes:
        name, _, reason = line.partition(": ")
        build_problems[source_name(name)[1] or source_name(name)[0]] = reason

    instances: dict[str, list[str]] = {}
    for label, mats in facts.mesh_materials.items():
        name, parent = source_name(label)
        if parent is not None:
            instances.setdefault(parent, []).append(name)
            owner = parent
        else:
            owner = name
        approximations = [f"material '{m}': {r}" for m in mats for r in material_notes.get(m, ())]
        problem = build_problems.get(owner)
        if problem:
            notes[owner] = Note(owner, SKIPPED, f"not set up in Blender: {problem}")
        elif approximations:
            notes[owner] = Note(owner, APPROXIMATED, "; ".join(dict.fromkeys(approximations)))
        elif owner not in notes or notes[owner].status == EXACT:
            how = "Phong values from its Principled BSDF (default mapping)" \
                if mats and all(m in facts.mapped_materials for m in mats) else "its material's Phong values"
            if any(m in facts.mapped_materials for m in mats) and not all(m in facts.mapped_materials for m in mats):
                how = "Phong values, some mapped from Principled BSDFs (default mapping)"
            if parent is None:
                notes[owner] = Note(owner, EXACT, how)
    for parent, names in instances.items():
        current = notes.get(parent)
        if current is not None and current.status in (SKIPPED, APPROXIMATED):
            continue
        collection = facts.instancers.get(parent)
        what = f"collection '{collection}'" if collection else "instances"
        shown = ", ".join(sorted(set(names))[:3]) + (", ..." if len(set(names)) > 3 else "")
        notes[parent] = Note(parent, EXACT, f"{what} instanced: {len(names)} object(s) rendered ({shown})")

    fixed = set(lights_fixed)
    for label in lights:
        name, parent = source_name(area_light_name(label))
        if name in notes and notes[name].text.startswith(_AREA_APPROXIMATED):
            continue
        owner = parent or name
        if label in fixed:
            notes[owner] = Note(owner, APPROXIMATED, "an instanced light: Blender's node setup holds it where it "
                                                     "was at Build (moving it needs a new Build)")
        elif owner not in notes:
            how = "intensity from its power and colour (default mapping)" if label in facts.mapped_lights \
                else "its OpenGL light values"
            notes[owner] = Note(owner, EXACT, f"light: {how}")
    order = {s: i for i, s in enumerate(STATUSES)}
    return sorted(notes.values(), key=lambda n: (order[n.status], n.name.lower()))


def counts(notes) -> dict[str, int]:
    out = {s: 0 for s in STATUSES}
    for n in notes:
        out[n.status] += 1
    return out


def summary(notes) -> str:
    """'4 exact, 1 approximated, 1 skipped' (statuses that occur, IGNORED left out)."""
    c = counts(notes)
    parts = [f"{c[s]} {SHORT[s]}" for s in (EXACT, APPROXIMATED, SKIPPED) if c[s]]
    return ", ".join(parts) if parts else "nothing rendered"


# ----------------------------------------------------------------------------- from Blender data
def gather(bl_scene, core_scene) -> SceneFacts:
    """The facts ``classify`` needs, read (duck-typed) from a bpy Scene and its core scene."""
    instancers = {}
    for ob in bl_scene.objects:
        coll = getattr(ob, "instance_collection", None)
        if getattr(ob, "instance_type", "NONE") == "COLLECTION" and coll is not None:
            instancers[ob.name] = coll.name
    names = [m.name for m in core_scene.materials]
    mesh_materials = {}
    for mesh in core_scene.meshes:
        used = sorted({int(k) for k in set(mesh.material_index.tolist())})
        mesh_materials[mesh.name] = [names[k] for k in used if k < len(names)]
    mapped_materials = set()
    seen = {}
    for ob in bl_scene.objects:
        for slot in getattr(ob, "material_slots", ()):
            mat = slot.material
            if mat is not None and mat.get("phong_compare_generated"):
                mat = mat.get("phong_compare_original")  # the Phong node setup's copy: its original
            if mat is not None:
                seen[mat.name] = mat
    for name in names:
        mat = seen.get(name)
        group = schema.stored(mat) if mat is not None else None
        if mat is not None and not (group is not None and group.get("use_phong")):
            mapped_materials.add(name)
    mapped_lights = set()
    for light in core_scene.lights:
        ob = bl_scene.objects.get(source_name(area_light_name(light.name))[0]) if hasattr(bl_scene.objects, "get") else None
        data = getattr(ob, "data", None)
        group = schema.stored(data) if data is not None else None
        if not (group is not None and group.get("use_phong")):
            mapped_lights.add(light.name)
    return SceneFacts(instancers=instancers, mesh_materials=mesh_materials, mapped_materials=mapped_materials,
                      mapped_lights=mapped_lights)
