# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.add``: preset → parameters placed for the camera → bake (cache) → volume object."""

from __future__ import annotations

import json
import math

import bpy
from bpy.props import EnumProperty
from mathutils import Vector

from ..aurora_addon import baking, presets, preview, scene_build
from .common import object_mode_poll

_preset_items_cache: list[tuple[str, str, str]] = []


def preset_items(_self, _context):
    # Blender keeps only pointers to these strings: hold them at module level.
    _preset_items_cache[:] = presets.items()
    return _preset_items_cache


def camera_bearing(scene) -> float:
    """Heading of the scene camera in degrees clockwise from north (0 without a camera)."""
    camera = scene.camera
    if camera is None:
        return 0.0
    forward = camera.matrix_world.to_3x3() @ Vector((0.0, 0.0, -1.0))
    if math.hypot(forward.x, forward.y) < 1e-6:  # looking straight up or down: keep north
        return 0.0
    return math.degrees(math.atan2(forward.x, forward.y))


class AURORA_OT_add(bpy.types.Operator):
    """Add an aurora from a form preset, facing the active camera: bake it and load it as a volume"""

    bl_idname = "aurora.add"
    bl_label = "Add Aurora"
    bl_options = {"REGISTER", "UNDO"}

    preset: EnumProperty(name="Preset", description="Auroral form to add", items=preset_items)
    quality: EnumProperty(
        name="Quality",
        description="Bake quality of the first bake",
        items=(("FINAL", "Final", "The preset's voxel size and beams"), ("PREVIEW", "Preview", "Coarse voxels")),
        default="FINAL",
    )

    @classmethod
    def poll(cls, context):
        return object_mode_poll(cls, context, "add an aurora")

    def execute(self, context):
        from ..physics import placement
        from ..physics.quality import at_quality

        try:
            aurora_params = placement.placed_for_camera(presets.load(self.preset), camera_bearing(context.scene))
            baked_params = at_quality(aurora_params, self.quality)
            path, job = baking.job_for(baked_params)
            if job is not None:
                baking.run_with_stderr_progress(job, self.preset) if bpy.app.background else job.run()
                if job.error:
                    raise ValueError(job.error)
            obj = scene_build.create_aurora_object(context, path, name="Aurora")
        except (ValueError, OSError, RuntimeError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        settings = obj.aurora
        settings.preset = self.preset
        settings.params_json = json.dumps(aurora_params.to_dict())
        settings.load_settings(aurora_params)
        with preview.suspended():
            settings.quality = self.quality
        baking.apply_bake(obj, baked_params, path, job.stats if job else None, job.seconds if job else 0.0)
        for other in context.selected_objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        self.report({"INFO"}, f"Added aurora '{self.preset}': {settings.bake_status}")
        return {"FINISHED"}
