# SPDX-License-Identifier: GPL-3.0-or-later
"""N-panel: View3D > Sidebar > Aurora, with sub-panels hanging off one parent (``bl_parent_id``)."""

from __future__ import annotations

import bpy

from ..operators import AURORA_OT_add, AURORA_OT_build_scene


def active_aurora(context):
    """The active object when it is an aurora volume, else None."""
    obj = context.active_object
    if obj is not None and obj.type == "VOLUME" and obj.aurora.parameter_hash:
        return obj
    return None


class AuroraPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Aurora"


class VIEW3D_PT_aurora(AuroraPanel, bpy.types.Panel):
    bl_label = "Aurora"

    def draw(self, context):
        layout = self.layout
        column = layout.column(align=True)
        column.operator_menu_enum(AURORA_OT_add.bl_idname, "preset", text="Add Aurora", icon="ADD")
        column.operator(AURORA_OT_build_scene.bl_idname, icon="WORLD")
        obj = active_aurora(context)
        if obj is None:
            layout.label(text="Select an aurora to see its settings", icon="INFO")
        else:
            layout.label(text=f"{obj.name}: {obj.aurora.preset}", icon="VOLUME_DATA")


class VIEW3D_PT_aurora_bake(AuroraPanel, bpy.types.Panel):
    bl_label = "Bake"
    bl_parent_id = "VIEW3D_PT_aurora"

    @classmethod
    def poll(cls, context):
        return active_aurora(context) is not None

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = active_aurora(context).aurora
        column = layout.column()
        column.enabled = False
        column.prop(settings, "cache_file")
        column.prop(settings, "emission_points")
        column.prop(settings, "bake_seconds")


class VIEW3D_PT_aurora_camera(AuroraPanel, bpy.types.Panel):
    bl_label = "Camera Exposure"
    bl_parent_id = "VIEW3D_PT_aurora"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.aurora
        layout.prop(settings, "iso")
        layout.prop(settings, "f_number")
        layout.prop(settings, "shutter_s")


CLASSES = (VIEW3D_PT_aurora, VIEW3D_PT_aurora_bake, VIEW3D_PT_aurora_camera)
