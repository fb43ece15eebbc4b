# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.save_preset`` / ``aurora.remove_preset``: the user's own presets (TOML, user folder)."""

from __future__ import annotations

import bpy
from bpy.props import EnumProperty, StringProperty

from ..aurora_addon import presets
from ..aurora_addon.baking import active_aurora
from .common import active_aurora_poll

_user_items_cache: list[tuple[str, str, str]] = []


def user_preset_items(_self, _context):
    _user_items_cache[:] = [(name, name, f"Remove your preset '{name}'") for name in presets.user_presets()] or [
        ("", "(none)", "No user presets saved")
    ]
    return _user_items_cache


class AURORA_OT_save_preset(bpy.types.Operator):
    """Save the active aurora's settings as a preset of your own"""

    bl_idname = "aurora.save_preset"
    bl_label = "Save Aurora Preset"
    bl_options = {"REGISTER"}

    name: StringProperty(name="Name", description="Name of the new preset (letters, digits, spaces, - and _)")

    @classmethod
    def poll(cls, context):
        return active_aurora_poll(cls, context, "save its settings")

    def invoke(self, context, event):
        if not self.name:
            self.name = active_aurora(context).aurora.preset.removeprefix(presets.USER_PREFIX) + " copy"
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        try:
            path = presets.save(self.name, active_aurora(context).aurora.to_params("FINAL"))
        except (ValueError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Saved preset to {path}")
        return {"FINISHED"}


class AURORA_OT_remove_preset(bpy.types.Operator):
    """Delete one of your own presets (built-in presets stay)"""

    bl_idname = "aurora.remove_preset"
    bl_label = "Remove Aurora Preset"
    bl_options = {"REGISTER"}

    name: EnumProperty(name="Preset", description="Your preset to delete", items=user_preset_items)

    @classmethod
    def poll(cls, context):
        if not presets.user_presets():
            cls.poll_message_set("You have no saved presets")
            return False
        return True

    def invoke(self, context, event):
        return context.window_manager.invoke_confirm(self, event)

    def execute(self, context):
        try:
            presets.remove(self.name)
        except (ValueError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Removed preset '{self.name}'")
        return {"FINISHED"}
