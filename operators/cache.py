# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.clear_cache``: delete baked grids no aurora in this file uses."""

from __future__ import annotations

from pathlib import Path

import bpy

from ..aurora_addon import cache


class AURORA_OT_clear_cache(bpy.types.Operator):
    """Delete the cached bakes (.vdb) of this file's cache folder that no aurora object uses"""

    bl_idname = "aurora.clear_cache"
    bl_label = "Clear Unused Bakes"
    bl_options = {"REGISTER"}

    def invoke(self, context, event):
        return context.window_manager.invoke_confirm(self, event)

    def execute(self, context):
        in_use = {Path(bpy.path.abspath(volume.filepath)).resolve() for volume in bpy.data.volumes if volume.filepath}
        removed, freed = 0, 0
        for path in cache.cache_dir().glob("aurora_*.vdb"):
            if path.resolve() not in in_use:
                freed += path.stat().st_size
                path.unlink()
                removed += 1
        self.report({"INFO"}, f"Removed {removed} unused bake{'s' if removed != 1 else ''} ({freed / 1e6:.1f} MB)")
        return {"FINISHED"}
