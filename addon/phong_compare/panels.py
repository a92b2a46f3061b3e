"""Properties-editor panels: Phong coefficients (Material tab), OpenGL light parameters (Light
data tab), and in the Render tab the lighting model, fog, the operators' buttons and the last
comparison's statistics.

Layout only: values live in properties.py, actions in the ops_*.py operators, the statistics'
wording in stats.panel_rows.
"""

from __future__ import annotations

import bpy

from . import images, stats
from .ops_materials import phong_nodes_active


class _Properties:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"


def _fields(layout, group, names):
    for name in names:
        layout.prop(group, name)


class PHONG_PT_material(_Properties, bpy.types.Panel):
    bl_label = "Phong"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return getattr(context, "material", None) is not None

    def draw_header(self, context):
        self.layout.prop(context.material.phong, "use_phong", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        phong = context.material.phong
        if not phong.use_phong:
            layout.label(text="Off: Kd, Ks, n come from the Principled BSDF (docs/blender-mapping.md)", icon="INFO")
        col = layout.column()
        col.active = phong.use_phong
        _fields(col, phong, ("ambient", "diffuse", "specular", "emission", "shininess"))
        layout.operator("phong.fit_material", icon="SHADING_RENDERED")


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
            layout.label(text="Area lights have no OpenGL equivalent: skipped", icon="ERROR")
            return
        if not phong.use_phong:
            layout.label(text="Off: intensities come from Power and Color (docs/blender-mapping.md)", icon="INFO")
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
        layout = self.layout
        phong = context.scene.phong
        row = layout.row(align=True)
        row.operator("phong.build_nodes", icon="NODETREE")
        row.operator("phong.restore_materials", icon="LOOP_BACK")
        if phong_nodes_active(context.scene):
            layout.label(text="Phong nodes active: materials show the Phong equation", icon="INFO")
        layout.prop(phong, "engine", expand=True)
        row = layout.row(align=True)
        row.operator("phong.render_core", icon="RENDER_STILL")
        row.operator("phong.render_blender", icon="BLENDER")
        big = layout.row()
        big.scale_y = 1.5
        big.operator("phong.compare", icon="IMAGE_REFERENCE")
        layout.operator("phong.compare", text="Compare Against Blender's Own Shading", icon="SHADING_RENDERED").native = True


class PHONG_PT_render_model(_Properties, bpy.types.Panel):
    bl_label = "Lighting Model"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        phong = context.scene.phong
        shading = phong.shading
        layout.prop(phong, "defaults")
        layout.prop(shading, "mode")
        if shading.mode == "FLAT":
            layout.prop(shading, "flat")
        _fields(layout, shading, ("specular", "viewer", "two_sided"))
        layout.prop(phong, "use_world_ambient")
        row = layout.row()
        row.active = not phong.use_world_ambient
        row.prop(phong, "ambient")


class PHONG_PT_render_fog(_Properties, bpy.types.Panel):
    bl_label = "Fog"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        fog = context.scene.phong.fog
        layout.prop(fog, "mode")
        col = layout.column()
        col.active = fog.mode != "OFF"
        if fog.mode in {"OFF", "LINEAR"}:
            _fields(col, fog, ("start", "end"))
        if fog.mode in {"OFF", "EXP", "EXP2"}:
            col.prop(fog, "density")
        _fields(col, fog, ("color", "distance"))


class PHONG_PT_render_statistics(_Properties, bpy.types.Panel):
    bl_label = "Statistics"
    bl_context = "render"
    bl_parent_id = "PHONG_PT_render"

    def draw(self, context):
        layout = self.layout
        rows = stats.panel_rows(context.scene.phong.result)
        if not rows:
            layout.label(text="Press Compare to measure the difference", icon="INFO")
            return
        col = layout.column(align=True)
        for label, value in rows:
            split = col.split(factor=0.36, align=True)
            split.label(text=label)
            split.label(text=value)
        row = layout.row(align=True)
        for key, text in (("CORE", "Core"), ("BLENDER", "Blender"), ("HEAT", "ΔE")):
            sub = row.row(align=True)
            sub.enabled = bpy.data.images.get(images.NAMES[key]) is not None
            sub.operator("phong.show_image", text=text, icon="IMAGE_DATA").image = key


classes = (PHONG_PT_material, PHONG_PT_light, PHONG_PT_render, PHONG_PT_render_model,
           PHONG_PT_render_fog, PHONG_PT_render_statistics)
