# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.build_scene`` (the polar night scene) and ``aurora.add_forest`` (conifers on a chosen ground)."""

from __future__ import annotations

import bpy

from ..aurora_addon import landscape, scene_build
from .common import object_mode_poll


class AURORA_OT_build_scene(bpy.types.Operator):
    """Build the polar night scene from the Scene settings: snowy terrain on the curved Earth,
    forest or lake, camera, night sky, Cycles settings. Rebuilding replaces only what it made"""

    bl_idname = "aurora.build_scene"
    bl_label = "Polar Night Scene"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return object_mode_poll(cls, context, "build the scene")

    def execute(self, context):
        settings = context.scene.aurora_landscape
        try:
            scene_build.build_night_scene(context, settings)
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        scene_build.configure_cycles(context.scene)
        trees = landscape.tree_count(context.scene)
        self.report({"INFO"}, f"Built polar night scene: {settings.landscape.lower()}, {trees:,} trees")
        return {"FINISHED"}


class AURORA_OT_add_forest(bpy.types.Operator):
    """Scatter procedural conifers over the active mesh object (its own extent), with the
    Scene panel's density and height, keeping a clearing in front of the camera"""

    bl_idname = "aurora.add_forest"
    bl_label = "Add Forest"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if not object_mode_poll(cls, context, "add a forest"):
            return False
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            cls.poll_message_set("Select the ground mesh to plant the forest on")
            return False
        return True

    def execute(self, context):
        settings = context.scene.aurora_landscape
        try:
            forest = landscape.add_forest(context, context.active_object, settings.forest())
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Added {len(forest.data.vertices):,} conifers on '{context.active_object.name}'")
        return {"FINISHED"}
