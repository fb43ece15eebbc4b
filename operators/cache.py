# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.clear_cache``: delete the bakes of this file's cache folder that provably belong to nothing.

The ownership rule lives in :func:`aurora_addon.cache.unused_bakes` (the folder's manifest of which
.blend uses which bake); this operator lists what goes, asks, and deletes.
"""

from __future__ import annotations

import bpy

from ..aurora_addon import cache
from ..physics import vdb

_SHOWN = 12
"""Bakes listed by name in the confirmation; the rest are counted."""


def _name(path) -> str:
    """A bake as the dialog names it: a file, or a sequence folder and its frame count."""
    if path.is_dir():
        return f"{path.name}/ ({len(cache.sequence_frames(path))} frames)"
    return path.name


class AURORA_OT_clear_cache(bpy.types.Operator):
    """Delete the cached bakes (.vdb files, baked sequences, the aurora's environment images) of this \
file's cache folder that no .blend uses: recorded in the folder's manifest, and every file that used \
them gone or no longer using them. Lists them first"""

    bl_idname = "aurora.clear_cache"
    bl_label = "Clear Unused Bakes"
    bl_options = {"REGISTER"}

    def invoke(self, context, event):
        removable, kept = cache.unused_bakes()
        if not removable:
            self.report(
                {"INFO"}, f"No unused bakes: {len(kept)} kept (used by this or another .blend, or of unknown owner)"
            )
            return {"CANCELLED"}
        return context.window_manager.invoke_props_dialog(self, width=460)

    def draw(self, context):
        removable, kept = cache.unused_bakes()
        total = sum(cache.bake_size(path) for path in removable)
        layout = self.layout
        layout.label(
            text=f"Delete {len(removable)} unused bake{'s' if len(removable) != 1 else ''} "
            f"({total / 1e6:.1f} MB) from {cache.cache_dir()}:",
            icon="TRASH",
        )
        column = layout.column(align=True)
        for path in removable[:_SHOWN]:
            column.label(text=f"    {_name(path)}  ({cache.bake_size(path) / 1e6:.1f} MB)")
        if len(removable) > _SHOWN:
            column.label(text=f"    … and {len(removable) - _SHOWN} more")
        layout.label(text=f"Kept: {len(kept)} used by this or another .blend, or of unknown owner")

    def execute(self, context):
        folder = cache.cache_dir()
        removable, kept = cache.unused_bakes(folder)
        freed = cache.remove_bakes(removable)
        stale = vdb.remove_stale_temporaries(folder)
        extra = f", {len(stale)} left-over temporary file{'s' if len(stale) != 1 else ''}" if stale else ""
        self.report(
            {"INFO"},
            f"Removed {len(removable)} unused bake{'s' if len(removable) != 1 else ''} "
            f"({freed / 1e6:.1f} MB){extra}; kept {len(kept)}",
        )
        return {"FINISHED"}
