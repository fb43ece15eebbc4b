# SPDX-License-Identifier: GPL-3.0-or-later
"""N-panel: View3D > Sidebar > Aurora, sub-panels hanging off one parent (``bl_parent_id``).

Operators are named by their ``bl_idname`` strings, so this package never imports ``operators``
(which import it). Each sub-panel draws the settings that :data:`.properties.SETTINGS` assigns to it, so a new
parameter appears in the UI by adding one line there.
"""

from __future__ import annotations

import bpy

from . import landscape
from .baking import active_aurora, size_on_disk
from .properties import SETTINGS


class AuroraPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Aurora"


class AuroraSettingsPanel(AuroraPanel):
    """A sub-panel of the active aurora's settings."""

    bl_parent_id = "VIEW3D_PT_aurora"
    groups: tuple[str, ...] = ()

    @classmethod
    def poll(cls, context):
        return active_aurora(context) is not None

    def draw_settings(self, settings, groups=None):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = True  # the keyframe diamonds: every setting can be animated
        column = layout.column()
        for name, _key, group in SETTINGS:
            if group in (groups or self.groups):
                column.prop(settings, name)
        return column

    def draw(self, context):
        self.draw_settings(active_aurora(context).aurora)


class VIEW3D_PT_aurora(AuroraPanel, bpy.types.Panel):
    bl_label = "Aurora"

    def draw(self, context):
        layout = self.layout
        column = layout.column(align=True)
        column.operator_menu_enum("aurora.add", "preset", text="Add Aurora", icon="ADD")
        column.operator("aurora.build_scene", icon="WORLD")
        obj = active_aurora(context)
        if obj is None:
            layout.label(text="Select an aurora to edit it", icon="INFO")
            return
        row = layout.row(align=True)
        row.label(text=f"{obj.name}: {obj.aurora.preset}", icon="VOLUME_DATA")
        row.operator("aurora.save_preset", text="", icon="ADD")
        row.operator("aurora.remove_preset", text="", icon="REMOVE")


class VIEW3D_PT_aurora_form(AuroraSettingsPanel, bpy.types.Panel):
    bl_label = "Form"
    groups = ("FORM",)

    def draw(self, context):
        settings = active_aurora(context).aurora
        self.draw_settings(settings)
        self.layout.label(text="Folds")
        self.draw_settings(settings, ("FOLDS",))


class VIEW3D_PT_aurora_motion(AuroraSettingsPanel, bpy.types.Panel):
    bl_label = "Motion"
    groups = ("MOTION",)

    def draw(self, context):
        settings = active_aurora(context).aurora
        layout = self.layout
        layout.use_property_split = True
        column = layout.column()
        column.prop(settings, "drift_kms")
        row = column.row(align=True)
        row.operator("aurora.keyframe_drift", icon="KEY_HLT")
        row.prop(settings, "drift_keyframed", text="", icon="DECORATE_KEYFRAME")
        self.draw_settings(settings)
        layout.label(text="Pulsation and Flicker")
        self.draw_settings(settings, ("PULSATION",))


class VIEW3D_PT_aurora_electrons(AuroraSettingsPanel, bpy.types.Panel):
    bl_label = "Electrons and Brightness"
    groups = ("ELECTRONS",)

    def draw(self, context):
        settings = active_aurora(context).aurora
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(settings, "spectrum")
        layout.prop(settings, "energy_kev", text="E0 (keV)" if settings.spectrum == "maxwellian" else "Energy (keV)")
        layout.prop(settings, "brightness_mode")
        layout.prop(settings, {"FLUX": "energy_flux", "KR": "brightness_kr", "IBC": "ibc"}[settings.brightness_mode])


class VIEW3D_PT_aurora_field(AuroraSettingsPanel, bpy.types.Panel):
    bl_label = "Field and Site"
    groups = ("FIELD",)

    def draw(self, context):
        settings = active_aurora(context).aurora
        self.layout.prop(settings, "use_site")
        if not settings.use_site:
            self.draw_settings(settings, ("FIELD",))
            return
        # The site and date are the scene's (the same ones the stars and the Moon use).
        column = self.layout.column()
        column.use_property_split = True
        sky = context.scene.aurora_sky
        column.prop(sky, "latitude_deg")
        column.prop(sky, "longitude_deg")
        column.prop(sky, "time_utc")


class VIEW3D_PT_aurora_quality(AuroraSettingsPanel, bpy.types.Panel):
    bl_label = "Quality"
    groups = ("QUALITY",)

    def draw(self, context):
        settings = active_aurora(context).aurora
        self.layout.prop(settings, "quality", expand=True)
        self.layout.prop(settings, "voxel_auto")
        if settings.voxel_auto:
            self.layout.prop(settings, "voxel_pixels")
            if settings.camera_note("FINAL"):
                self.layout.label(
                    text="No perspective or fisheye scene camera: Final bakes the Voxel Size", icon="INFO"
                )
        self.draw_settings(settings)
        self.layout.prop(context.scene.aurora, "live_preview")
        scene_settings = context.scene.aurora
        box = self.layout.box()
        box.label(text="Render")
        box.prop(scene_settings, "use_aurora_layer")
        box.prop(scene_settings, "layer_workers")
        box.prop(scene_settings, "layer_quality")
        row = box.row(align=True)
        row.operator("aurora.render_layer", text="Layer (Frame)", icon="RENDER_STILL").animation = False
        row.operator("aurora.render_layer", text="Layer (Range)", icon="RENDER_ANIMATION").animation = True


class VIEW3D_PT_aurora_bake(AuroraSettingsPanel, bpy.types.Panel):
    bl_label = "Bake"

    def draw(self, context):
        layout = self.layout
        obj = active_aurora(context)
        settings = obj.aurora
        row = layout.row(align=True)
        row.operator("aurora.bake", icon="RENDER_STILL").quality = "FINAL"
        row.operator("aurora.bake_all", text="All").quality = "FINAL"
        layout.operator("aurora.clear_cache", icon="TRASH")
        column = layout.column(align=True)
        column.label(text=f"Status: {settings.bake_status or 'not baked'}")
        column.label(text=f"Size on disk: {size_on_disk(obj) / 1e6:.1f} MB")
        column.label(text=f"Last bake: {settings.bake_seconds:.1f} s, {settings.emission_points:,} points")
        column.label(text=f"Cache: {settings.cache_file}")
        scene = context.scene
        from . import environment

        light = environment.light_status(scene)
        if light is not None:
            column.label(text=light[0], icon=light[1])
        layout.operator("aurora.bake_animation", icon="RENDER_ANIMATION")
        column = layout.column(align=True)
        column.label(
            text=f"Frames {scene.frame_start}-{scene.frame_end}, "
            f"{'time-lapse' if scene.aurora.time_mode == 'TIME_LAPSE' else 'real time'}"
        )
        column.label(text=f"Animation: {settings.sequence_status or 'not baked'}")
        if settings.sequence_folder:
            column.label(text=f"Sequence: {settings.sequence_folder}")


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
        layout.prop(settings, "time_mode")
        if settings.time_mode == "TIME_LAPSE":
            layout.prop(settings, "interval_s")
        row = layout.row(align=True)
        row.operator("aurora.expose_for_aurora", icon="LIGHT_SUN")
        row.operator("aurora.exposure_rig", icon="CAMERA_DATA")


class VIEW3D_PT_aurora_sky(AuroraPanel, bpy.types.Panel):
    bl_label = "Sky"
    bl_parent_id = "VIEW3D_PT_aurora"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        sky = context.scene.aurora_sky
        column = layout.column()
        column.prop(sky, "latitude_deg")
        column.prop(sky, "longitude_deg")
        column.prop(sky, "time_utc")
        column.prop(sky, "use_stars")
        sub = column.column()
        sub.active = sky.use_stars
        sub.prop(sky, "star_limit_v")
        sub.prop(sky, "star_size_px")
        column.prop(sky, "sky_zenith_luminance")
        column.prop(sky, "use_moon")
        column.prop(sky, "use_extinction")
        sub = column.column()
        sub.active = sky.use_extinction
        sub.prop(sky, "aerosol_tau_550")
        layout.operator("aurora.add_star_sky", icon="WORLD")
        from . import sky as sky_module

        stale = sky_module.stars_need_resize(context.scene)
        if stale:
            layout.label(text=stale, icon="ERROR")


class VIEW3D_PT_aurora_scene(AuroraPanel, bpy.types.Panel):
    bl_label = "Scene"
    bl_parent_id = "VIEW3D_PT_aurora"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.aurora_landscape
        layout.prop(settings, "landscape")
        layout.prop(settings, "camera")
        layout.prop(settings, "keep_camera")
        column = layout.column()
        column.active = settings.landscape != "TUNDRA"
        column.prop(settings, "tree_density")
        column.prop(settings, "tree_height_m")
        column.prop(settings, "forest_radius_m")
        column.prop(settings, "canopy_from_m")
        layout.prop(settings, "relief_m")
        row = layout.row()
        row.active = settings.landscape == "LAKE"
        row.prop(settings, "lake_frozen")
        layout.prop(settings, "seed")
        layout.operator("aurora.build_scene", icon="WORLD")
        layout.operator("aurora.add_forest", icon="OUTLINER_OB_POINTCLOUD")
        trees = landscape.tree_count(context.scene)
        if trees:
            layout.label(text=f"Forest: {trees:,} trees")


CLASSES = (
    VIEW3D_PT_aurora,
    VIEW3D_PT_aurora_form,
    VIEW3D_PT_aurora_motion,
    VIEW3D_PT_aurora_electrons,
    VIEW3D_PT_aurora_field,
    VIEW3D_PT_aurora_quality,
    VIEW3D_PT_aurora_bake,
    VIEW3D_PT_aurora_camera,
    VIEW3D_PT_aurora_sky,
    VIEW3D_PT_aurora_scene,
)
