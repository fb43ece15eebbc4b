# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.build_scene``: polar night scene (camera north, snow, night sky) and Cycles settings."""

from __future__ import annotations

import bpy

from ..aurora_addon import scene_build
from .common import object_mode_poll


class AURORA_OT_build_scene(bpy.types.Operator):
    """Add a polar night scene: a camera looking north, a snow plane, a dark sky, Cycles settings"""

    bl_idname = "aurora.build_scene"
    bl_label = "Polar Night Scene"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return object_mode_poll(cls, context, "build the scene")

    def execute(self, context):
        scene_build.build_night_scene(context)
        scene_build.configure_cycles(context.scene)
        self.report({"INFO"}, "Built polar night scene")
        return {"FINISHED"}
