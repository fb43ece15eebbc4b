# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.build_scene``: polar night scene (camera north, snow, night sky) and Cycles settings."""

from __future__ import annotations

import bpy

from ..aurora_addon import scene_build


class AURORA_OT_build_scene(bpy.types.Operator):
    """Add a polar night scene: a camera looking north, a snow plane, a dark sky, Cycles settings"""

    bl_idname = "aurora.build_scene"
    bl_label = "Polar Night Scene"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to build the scene")
            return False
        return context.scene is not None and context.collection is not None

    def execute(self, context):
        scene_build.build_night_scene(context)
        scene_build.configure_cycles(context.scene)
        self.report({"INFO"}, "Built polar night scene")
        return {"FINISHED"}
