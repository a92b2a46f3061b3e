"""The add-on's panels: the 3D View sidebar's Phong tab (the whole workflow) and the Properties
editor (Material tab > Phong, Light data tab > Phong, Render tab > Phong Comparison).

Layout only: values live in properties.py, actions in the ops_*.py operators, the statistics'
wording in stats.py, the notes' in notes.py, the help text in help.py. The workflow, statistics
and per-object notes are drawn by one function each, used by the sidebar and the Render tab.
Buttons stand in the rows of ``ROWS`` (one row per tuple), which tests/addon/test_addon_ui.py measures
against the panels' default widths, so no label is cut ("Restore Original M...").

Settings this Blender cannot render (flat and Gouraud before 4.2, the provoking vertex) are
drawn greyed with the reason (``unavailable``, ``draw_choice``): Build and Compare would refuse
them. A note about settings moved from add-on 0.1 (migrate.py) tops the workflow until dismissed.

The Material tab shows a generated copy '<name> [Phong]' as its original: the panel edits the
original's values (the one place to edit; live.py writes them into the node setup at once).
"""

from __future__ import annotations

import bpy

from . import help as help_text
from . import images, notes, schema, stats
from .ops_common import Progress
from .ops_materials import phong_nodes_active

CATEGORY = "Phong"  # the sidebar tab

# (operator, label, icon or "") per button; one tuple per row. Rows of several buttons, and the
# long second Compare, have no icons: at the Properties editor's default width (192 px in a
# 1280 px window) an icon costs a short label its last letters.
ROWS = {
    "build": ((("phong.build_nodes", "Build Phong Nodes", "NODETREE"),),
              (("phong.restore_materials", "Restore Originals", "LOOP_BACK"),)),
    "compare": ((("phong.compare", "Compare", "IMAGE_REFERENCE"),),
                (("phong.compare", "Against Blender's Shading", ""),)),
    "renders": ((("phong.render_core", "Render Core Image", ""),), (("phong.render_blender", "Render Blender Image", ""),)),
    "images": ((("phong.show_image", "Core", ""), ("phong.show_image", "Blender", "")),
               (("phong.show_image", "ΔE", ""), ("phong.flip_image", "Flip", "ARROW_LEFTRIGHT"))),
}
IMAGE_KEYS = {"Core": "CORE", "Blender": "BLENDER", "ΔE": "HEAT"}


class _Properties:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"


class _Sidebar:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = CATEGORY


def _fields(layout, group, names):
    for name in names:
        layout.prop(group, name)


def _scale(context) -> float:
    return context.preferences.system.ui_scale if context.preferences else 1.0


def text_width(context, text: str) -> float:
    """Pixels ``text`` takes in the UI font at the UI scale (blf, as the widgets draw it)."""
    import blf  # noqa: PLC0415

    styles = getattr(context.preferences, "ui_styles", None)
    points = styles[0].widget.points if styles and hasattr(styles[0], "widget") else 11
    size = points * _scale(context)
    if bpy.app.version < (4, 0, 0):
        blf.size(0, size, 72)
    else:
        blf.size(0, size)
    return blf.dimensions(0, text)[0]


def usable_width(context) -> float:
    """The width a panel's layout gets in this region (margins and the sidebar's tabs off)."""
    region = getattr(context, "region", None)
    width = region.width if region is not None else 300
    tabs = 20 if region is not None and region.type == "UI" else 0
    return width - (tabs + 26) * _scale(context)


def wrapped(layout, context, text: str, icon: str = "NONE", inset: float = 0.0) -> None:
    """``text`` as labels broken to the region's width (Blender's labels are clipped);
    ``inset``: pixels the enclosing box takes off (about 20 for a box)."""
    width = usable_width(context) - ((28 if icon != "NONE" else 0) + 12 + inset) * _scale(context)
    col = layout.column(align=True)
    for i, line in enumerate(help_text.wrap(text, width, lambda t: text_width(context, t))):
        col.label(text=line, icon=icon if i == 0 else "BLANK1" if icon != "NONE" else "NONE")


def _buttons(layout, rows, scale_y: float = 1.0, native_second: bool = False):
    for r, row_buttons in enumerate(rows):
        row = layout.row(align=True)
        row.scale_y = scale_y if r == 0 else 1.0
        for op, text, icon in row_buttons:
            props = row.operator(op, text=text, icon=icon or "NONE")
            if op == "phong.show_image":
                props.image = IMAGE_KEYS[text]
            elif op == "phong.compare" and r == 1 and native_second:
                props.native = True


def source_material(material):
    """The material the Phong panel edits: a generated copy's original (None: the copy made for
    faces without a material), else the material itself."""
    from .live import original  # noqa: PLC0415
    return original(material)


# ----------------------------------------------------------------------------- shared drawing
def unavailable(prop: str) -> dict[str, str]:
    """{enum item: why this Blender cannot render it} for ``scene.phong.shading.<prop>``: Build
    and Compare refuse these (nodes._check_supported), so the panels grey them with the reason."""
    from . import nodes_geometry  # noqa: PLC0415

    if prop == "mode" and not nodes_geometry.supported():
        need = ".".join(map(str, nodes_geometry.MIN_VERSION[:2]))
        why = f"Flat and Gouraud need Blender {need}+ (this is {bpy.app.version_string})"
        return {"FLAT": why, "GOURAUD": why}
    if prop == "flat":
        return {"PROVOKING": "Provoking Vertex: Blender's faces are polygons, not GL triangles"}
    return {}


CHOICE_SPLIT = 0.4  # the label's share of a draw_choice row; the buttons get the rest


def draw_choice(layout, group, prop: str, text: str, context=None) -> None:
    """An enum of ``scene.phong.shading`` as a row of buttons, the ones this Blender cannot do
    greyed, and the reason under them (when one of them is chosen, or always when asked)."""
    missing = unavailable(prop)
    if not missing:
        layout.prop(group, prop, text=text)
        return
    split = layout.split(factor=CHOICE_SPLIT, align=True)
    head = split.row()
    head.alignment = "RIGHT"
    head.label(text=text)
    # one button a line: three in a row were cut to "F", "G", "P" at the sidebar's default width
    # (and a property-split layout drew each as a label beside a box)
    col = split.column(align=True)
    col.use_property_split = False
    for item in group.bl_rna.properties[prop].enum_items:
        sub = col.row(align=True)
        sub.enabled = item.identifier not in missing
        sub.prop_enum(group, prop, item.identifier)
    for reason in dict.fromkeys(missing.values()):
        if context is not None:
            wrapped(layout, context, reason, icon="ERROR" if getattr(group, prop) in missing else "INFO")
        else:
            layout.label(text=reason, icon="INFO")


def draw_migration_note(layout, context) -> None:
    note = context.scene.phong.migration_note
    if not note:
        return
    box = layout.box()
    wrapped(box, context, note, icon="FILE_REFRESH", inset=20)
    box.operator("phong.dismiss_note", text="Dismiss", icon="X")


def draw_workflow(layout, context, renders: bool = False) -> None:
    scene = context.scene
    phong = scene.phong
    draw_migration_note(layout, context)
    if phong_nodes_active(scene):
        layout.label(text="Phong nodes on", icon="NODETREE")
    else:
        layout.label(text="Original materials", icon="MATERIAL")
    col = layout.column(align=True)
    _buttons(col, ROWS["build"])
    col = layout.column()
    col.use_property_split = True
    col.use_property_decorate = False
    draw_choice(col, phong.shading, "mode", "Shading", context)
    col.row().prop(phong, "engine", expand=True)
    running = Progress.current
    if running is not None:
        box = layout.box()
        box.label(text=f"{running.text}: {100.0 * running.fraction:.0f} %", icon="SORTTIME")
        box.label(text="Esc cancels", icon="CANCEL")
    col = layout.column(align=True)
    _buttons(col, ROWS["compare"], scale_y=1.5, native_second=True)
    if renders:
        _buttons(layout.column(align=True), ROWS["renders"])


def draw_statistics(layout, context) -> None:
    result = context.scene.phong.result
    rows = stats.panel_rows(result)
    if not rows:
        wrapped(layout, context, "Press Compare to measure the difference", icon="INFO")
        return
    wrapped(layout, context, stats.panel_notice(result), icon="CHECKMARK" if result.same_surface else "ERROR")
    draw_rows(layout, context, rows)
    col = layout.column(align=True)
    have = {k: bpy.data.images.get(n) is not None for k, n in images.NAMES.items()}
    for r, row_buttons in enumerate(ROWS["images"]):
        row = col.row(align=True)
        for op, text, icon in row_buttons:
            sub = row.row(align=True)
            if op == "phong.show_image":
                sub.enabled = have[IMAGE_KEYS[text]]
                sub.operator(op, text=text, icon=icon or "NONE").image = IMAGE_KEYS[text]
            else:
                sub.enabled = have["CORE"] and have["BLENDER"]
                sub.operator(op, text=text, icon=icon or "NONE")


def draw_rows(layout, context, rows) -> None:
    """(label, value) rows in two columns; a row whose label or value would be cut there (a
    narrow sidebar) gets the value on the next line instead."""
    width = usable_width(context)
    pad = 10 * _scale(context)
    labels = max(text_width(context, label) for label, _ in rows) + pad if rows else 0.0
    factor = min(0.55, max(0.35, labels / max(width, 1.0)))
    col = layout.column(align=True)
    for label, value in rows:
        if (text_width(context, label) + pad <= factor * width
                and text_width(context, value) + pad <= (1.0 - factor) * width):
            split = col.split(factor=factor, align=True)
            split.label(text=label)
            split.label(text=value)
        else:
            col.label(text=label)
            col.label(text=value, icon="BLANK1")


def draw_details(layout, context) -> None:
    draw_rows(layout, context, stats.detail_rows(context.scene.phong.result))


def draw_notes(layout, context) -> None:
    phong = context.scene.phong
    if len(phong.notes) == 0:
        wrapped(layout, context, "Build or Compare lists each object here", icon="INFO")
        return
    wrapped(layout, context, f"{phong.notes_source}: {notes.summary(phong.notes)}")
    layout.template_list("PHONG_UL_notes", "", phong, "notes", phong, "notes_index", rows=4)
    if 0 <= phong.notes_index < len(phong.notes):
        item = phong.notes[phong.notes_index]
        wrapped(layout.box(), context, f"{item.name}: {notes.LABELS[item.status].lower()}: {item.text}",
                icon=notes.ICONS[item.status], inset=20)


def draw_model(layout, context) -> None:
    layout.use_property_split = True
    layout.use_property_decorate = False
    phong = context.scene.phong
    shading = phong.shading
    layout.prop(phong, "defaults")
    if shading.mode == "FLAT":
        draw_choice(layout, shading, "flat", "Flat", context)
    _fields(layout, shading, ("specular", "viewer", "two_sided", "toon"))
    # no split for these two: their labels would be cut at the sidebar's default width
    col = layout.column(align=True)
    col.use_property_split = False
    col.prop(phong, "use_world_ambient")
    sub = col.column(align=True)
    sub.active = not phong.use_world_ambient
    sub.label(text=schema.ui_label("scene", "ambient", dict(schema.fields("scene"))["ambient"]))
    sub.prop(phong, "ambient", text="")
    layout.prop(phong, "backend")
    from .engine import core_backend  # noqa: PLC0415 - engine registers after the panels

    backend, why = core_backend(context.scene)
    if why:  # broken into lines: one label was cut ("Rendering with numpy: nu...No module named 'numba'")
        wrapped(layout, context, f"Rendering with numpy: {why}", icon="INFO")
    elif phong.backend != "NUMPY":
        layout.label(text=f"Rendering with {backend}", icon="CHECKMARK")
    from . import jit_warmup  # noqa: PLC0415

    if phong.backend != "NUMPY" and jit_warmup.jit_mod.available() and not jit_warmup.STATE["done"]:
        # idle: the job can be run by hand (once per install; the loops are then cached)
        layout.operator("phong.warm_jit", icon="SORTTIME")


def draw_fog(layout, context) -> None:
    layout.use_property_split = True
    layout.use_property_decorate = False
    fog = context.scene.phong.fog
    layout.prop(fog, "mode")
    col = layout.column()
    col.active = fog.mode != "OFF"
    if fog.mode in {"OFF", "LINEAR"}:
        _fields(col, fog, ("start", "end"))
    if fog.mode in {"OFF", "EXP", "EXP2"}:
        col.prop(fog, "density")
    _fields(col, fog, ("color", "distance"))


class PHONG_UL_notes(bpy.types.UIList):
    """One row per object: its status icon, name and status; the box below the list gives the
    active row's whole text."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        if usable_width(context) < 260 * _scale(context):  # narrow: the icon says the status
            row = layout.row(align=True)
            row.active = item.status != notes.IGNORED
            row.label(text=item.name, icon=notes.ICONS[item.status])
            return
        split = layout.split(factor=0.6, align=True)
        split.active = item.status != notes.IGNORED
        split.label(text=item.name, icon=notes.ICONS[item.status])
        split.label(text=notes.SHORT[item.status])


# ----------------------------------------------------------------------------- Properties editor
class PHONG_PT_material(_Properties, bpy.types.Panel):
    bl_label = "Phong"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return getattr(context, "material", None) is not None

    def draw_header(self, context):
        mat = source_material(context.material)
        if mat is not None:
            self.layout.prop(mat.phong, "use_phong", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        shown = context.material
        mat = source_material(shown)
        if mat is None:
            layout.label(text="Made for faces without a material: Blender's grey diffuse", icon="INFO")
            return
        if mat != shown:
            wrapped(layout, context, f"'{shown.name}' is generated by Build: these are the values of "
                                     f"'{mat.name}', edit them here", icon="LINKED")
        phong = mat.phong
        if not phong.use_phong:
            self._draw_mapping(layout, context, mat)
        col = layout.column()
        col.active = phong.use_phong
        _fields(col, phong, ("ambient", "diffuse", "specular", "emission", "shininess"))
        if context.scene.phong.shading.toon:  # the bands apply with or without these coefficients
            toon = layout.column(align=True)
            toon.prop(phong, "toon_bands")
            for i in range(phong.toon_bands - 1):
                toon.prop(phong, "toon_edges", index=i, text=f"Edge {i + 1}")
        layout.operator("phong.fit_material", icon="SHADING_RENDERED")

    @staticmethod
    def _draw_mapping(layout, context, mat):
        """What the default mapping gives now (the values Build and Compare use while unticked)."""
        try:
            from .live import material_values  # noqa: PLC0415
            v = material_values(mat, context.scene.phong.shading.specular)
        except Exception:  # noqa: BLE001 - a panel must draw whatever the material holds
            v = None
        box = layout.box()
        wrapped(box, context, "Unticked: the values come from the material's shader (default mapping; "
                              "see Help in the sidebar's Phong tab). Tick to set them here.", icon="INFO")
        if v is not None:
            rgb = lambda c: ", ".join(f"{x:.3g}" for x in c)  # noqa: E731
            col = box.column(align=True)
            col.label(text=f"Kd {rgb(v.diffuse)}   Ka {rgb(v.ambient)}")
            col.label(text=f"Ks {rgb(v.specular)}   n {v.shininess:.3g}")
            if any(v.emission):
                col.label(text=f"Ke {rgb(v.emission)}")


class PHONG_PT_light(_Properties, bpy.types.Panel):
    bl_label = "Phong"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return getattr(context, "light", None) is not None

    def draw_header(self, context):
        self.layout.prop(context.light.phong, "use_phong", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        light = context.light
        phong = light.phong
        if light.type == "AREA":
            wrapped(layout, context, "Area lights are not part of the Phong model: skipped", icon="ERROR")
            return
        if not phong.use_phong:
            wrapped(layout, context, "Unticked: intensities come from Power and Color (point: P c / 4 pi^2 "
                                     "with 1/d^2; sun: strength c / pi)", icon="INFO")
        col = layout.column()
        col.active = phong.use_phong
        _fields(col, phong, ("ambient", "diffuse", "specular"))
        if light.type in {"POINT", "SPOT"}:
            sub = col.column(align=True)
            _fields(sub, phong, ("constant_attenuation", "linear_attenuation", "quadratic_attenuation"))
        if light.type == "SPOT":
            col.prop(phong, "spot_exponent")
            row = layout.row()
            row.enabled = False  # derived: GL_SPOT_CUTOFF = Spot Size / 2
            row.prop(phong, "spot_cutoff")


class PHONG_PT_render(_Properties, bpy.types.Panel):
    bl_label = "Phong Comparison"
    bl_context = "render"

    def draw(self, context):
        draw_workflow(self.layout, context, renders=True)


class PHONG_PT_render_model(_Properties, bpy.types.Panel):
    bl_label = "Lighting Model"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"

    def draw(self, context):
        draw_model(self.layout, context)


class PHONG_PT_render_fog(_Properties, bpy.types.Panel):
    bl_label = "Fog"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_fog(self.layout, context)


class PHONG_PT_render_statistics(_Properties, bpy.types.Panel):
    bl_label = "Statistics"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"

    def draw(self, context):
        draw_statistics(self.layout, context)


class PHONG_PT_render_details(_Properties, bpy.types.Panel):
    bl_label = "Details"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render_statistics"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return context.scene.phong.result.valid

    def draw(self, context):
        draw_details(self.layout, context)


def draw_ladder(layout, context) -> None:
    """The ladder on the open scene: while it runs, its rung and percentage; the button (greyed
    while a job runs) and, once run, one line per rung (ops_ladder.py)."""
    from . import ops_ladder  # noqa: PLC0415

    running = Progress.current
    if running is not None and running.title == ops_ladder.PHONG_OT_ladder.job_title:
        box = layout.box()
        wrapped(box, context, f"{running.text}: {100.0 * running.fraction:.0f} %", icon="SORTTIME", inset=20)
        box.label(text="Esc cancels", icon="CANCEL")
    layout.operator("phong.ladder", icon="SORTSIZE")
    data = ops_ladder.stored(context.scene)
    if data is None:
        wrapped(layout, context, "Renders the scene as saved, then removes one approximation per step down to the "
                                 "course's model; each step's share of the gap (mean ΔE2000 to the file as saved).",
                icon="INFO")
        return
    col = layout.column(align=True)
    size = data.get("size") or ["?", "?"]
    col.label(text=f"{data.get('engine')}, {size[0]}x{size[1]}, gap ΔE {data['total']:.3g}")
    for line in ops_ladder.rows(data):
        wrapped(col, context, line)


class PHONG_PT_render_ladder(_Properties, bpy.types.Panel):
    bl_label = "What Each Approximation Costs"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_ladder(self.layout, context)


class PHONG_PT_render_notes(_Properties, bpy.types.Panel):
    bl_label = "Objects"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_notes(self.layout, context)


# ----------------------------------------------------------------------------- 3D View sidebar
class PHONG_PT_sidebar(_Sidebar, bpy.types.Panel):
    bl_label = "Phong Compare"

    def draw(self, context):
        draw_workflow(self.layout, context)


class PHONG_PT_sidebar_statistics(_Sidebar, bpy.types.Panel):
    bl_label = "Statistics"
    bl_parent_id = "PHONG_PT_sidebar"

    def draw(self, context):
        draw_statistics(self.layout, context)


class PHONG_PT_sidebar_details(_Sidebar, bpy.types.Panel):
    bl_label = "Details"
    bl_parent_id = "PHONG_PT_sidebar_statistics"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return context.scene.phong.result.valid

    def draw(self, context):
        draw_details(self.layout, context)


class PHONG_PT_sidebar_notes(_Sidebar, bpy.types.Panel):
    bl_label = "Objects"
    bl_parent_id = "PHONG_PT_sidebar"

    def draw(self, context):
        draw_notes(self.layout, context)


class PHONG_PT_sidebar_model(_Sidebar, bpy.types.Panel):
    bl_label = "Lighting Model"
    bl_parent_id = "PHONG_PT_sidebar"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_model(self.layout, context)


class PHONG_PT_sidebar_fog(_Sidebar, bpy.types.Panel):
    bl_label = "Fog"
    bl_parent_id = "PHONG_PT_sidebar"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_fog(self.layout, context)


class PHONG_PT_sidebar_help(_Sidebar, bpy.types.Panel):
    bl_label = "Help"
    bl_parent_id = "PHONG_PT_sidebar"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        for title, paragraphs in help_text.SECTIONS:
            box = layout.box()
            box.label(text=title, icon="QUESTION")
            for text in paragraphs:
                wrapped(box, context, text)


# ----------------------------------------------------------------------------- Image Editor
class PHONG_PT_image(bpy.types.Panel):
    """The Image Editor's sidebar, Phong tab: switch and flip the images, the statistics."""

    bl_space_type = "IMAGE_EDITOR"
    bl_region_type = "UI"
    bl_category = CATEGORY
    bl_label = "Phong Compare"

    def draw(self, context):
        draw_statistics(self.layout, context)



def draw_image_header(self, context):
    """Core / Blender / ΔE and Flip in the Image Editor's header while it shows a Phong image."""
    space = context.space_data
    if space is None or space.image is None or space.image.name not in images.KEYS:
        return
    layout = self.layout
    row = layout.row(align=True)
    current = images.KEYS[space.image.name]
    for text, key in IMAGE_KEYS.items():
        sub = row.row(align=True)
        sub.enabled = bpy.data.images.get(images.NAMES[key]) is not None
        sub.operator("phong.show_image", text=text, depress=key == current).image = key
    row.operator("phong.flip_image", text="", icon="ARROW_LEFTRIGHT")


classes = (PHONG_UL_notes, PHONG_PT_material, PHONG_PT_light, PHONG_PT_render, PHONG_PT_render_model,
           PHONG_PT_render_fog, PHONG_PT_render_statistics, PHONG_PT_render_details, PHONG_PT_render_ladder,
           PHONG_PT_render_notes,
           PHONG_PT_sidebar, PHONG_PT_sidebar_statistics, PHONG_PT_sidebar_details, PHONG_PT_sidebar_notes,
           PHONG_PT_sidebar_model, PHONG_PT_sidebar_fog, PHONG_PT_sidebar_help, PHONG_PT_image)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.IMAGE_HT_header.append(draw_image_header)


def unregister():
    bpy.types.IMAGE_HT_header.remove(draw_image_header)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
