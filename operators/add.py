# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.add``: preset → validated parameters → bake (.vdb in the cache) → volume object."""

from __future__ import annotations

import sys
import time

import bpy
from bpy.props import EnumProperty

from .common import object_mode_poll
from ..aurora_addon import cache, scene_build

_preset_items_cache: list[tuple[str, str, str]] = []


def preset_items(_self, _context):
    from ..physics import params

    # Blender keeps only pointers to these strings: hold them at module level.
    _preset_items_cache[:] = [
        (name, name.replace("_", " ").title(), f"Built-in preset '{name}'") for name in params.available_presets()
    ]
    return _preset_items_cache


def _progress_reporter(context):
    """Progress callback: status-bar progress in the UI, lines on stderr under ``blender -b``."""
    if bpy.app.background:
        last = [-1]

        def report(fraction, message=""):
            percent = int(100 * fraction)
            if percent // 10 != last[0] // 10 or percent == 100:
                print(f"aurora bake: {percent:3d}% {message}", file=sys.stderr, flush=True)
                last[0] = percent

        return report, lambda: None
    window_manager = context.window_manager
    window_manager.progress_begin(0, 100)
    return (lambda fraction, message="": window_manager.progress_update(int(100 * fraction))), window_manager.progress_end


def bake_to_cache(context, aurora_params) -> tuple[object, dict | None]:
    """Bake ``aurora_params`` unless the cache holds a readable bake of the same parameter hash.

    Returns (path, stats), stats None when the cached bake was reused.
    """
    from ..physics import bake, vdb

    path = cache.cache_file(aurora_params)
    if path.exists():
        try:
            grids = vdb.read_metadata(path)
        except (OSError, ValueError):
            grids = {}  # unreadable or corrupted: bake again (atomically replaces it)
        if grids and all(meta.get("parameter_hash") == aurora_params.parameter_hash() for meta in grids.values()):
            return path, None
    progress, done = _progress_reporter(context)
    try:
        stats = bake.bake(aurora_params, path, progress=progress)
    finally:
        done()
    return path, stats


class AURORA_OT_add(bpy.types.Operator):
    """Add an aurora from a form preset: bake its emission grids and load them as a volume"""

    bl_idname = "aurora.add"
    bl_label = "Add Aurora"
    bl_options = {"REGISTER", "UNDO"}

    preset: EnumProperty(name="Preset", description="Auroral form to add", items=preset_items)

    @classmethod
    def poll(cls, context):
        return object_mode_poll(cls, context, "add an aurora")

    def execute(self, context):
        from ..physics import params

        start = time.perf_counter()
        try:
            aurora_params = params.load_preset(self.preset)
            path, stats = bake_to_cache(context, aurora_params)
            obj = scene_build.create_aurora_object(context, path, name="Aurora")
        except (ValueError, OSError, RuntimeError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        settings = obj.aurora
        settings.preset = self.preset
        settings.params_json = aurora_params.to_json() if hasattr(aurora_params, "to_json") else ""
        settings.parameter_hash = aurora_params.parameter_hash()
        settings.cache_file = obj.data.filepath
        if stats is not None:
            settings.bake_seconds = time.perf_counter() - start
            settings.emission_points = int(stats.get("points", 0))
        for other in context.selected_objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        reused = " (reused cached bake)" if stats is None else f" in {settings.bake_seconds:.1f} s"
        self.report({"INFO"}, f"Added aurora '{self.preset}'{reused}")
        return {"FINISHED"}
