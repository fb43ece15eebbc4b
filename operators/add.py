# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.add``: preset → parameters placed for the camera → aurora object → bake (cache).

The first bake is the one the new aurora's own settings give (:meth:`AuroraObjectProperties.to_params`),
so a later *Bake* of unchanged settings reuses it; at Final quality with *Voxel Size from Camera*
(the default) its voxels come from the scene camera and fall back past the memory limit, exactly
as *Bake* does. Interactively such a bake can take seconds to tens of seconds (the frame's size
sets the voxels), so the aurora appears at once from a preview bake and the Final bake runs as the
modal *Bake* (progress bar, Esc keeps the preview); under ``blender -b`` it bakes in place, with
progress on stderr.
"""

from __future__ import annotations

import json
import math

import bpy
from bpy.props import BoolProperty, EnumProperty
from mathutils import Vector

from ..aurora_addon import baking, environment, presets, preview, scene_build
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
        items=(
            ("FINAL", "Final", "Voxels from the camera (or the preset's voxel size) and the preset's beams"),
            ("PREVIEW", "Preview", "Coarse voxels"),
        ),
        default="FINAL",
    )
    voxel_from_camera: BoolProperty(
        name="Voxel Size from Camera",
        description="The new aurora's Voxel Size from Camera setting: Final bakes take their voxels from "
        "the scene camera's pixel footprint (off: the preset's voxel size)",
        default=True,
    )

    @classmethod
    def poll(cls, context):
        return object_mode_poll(cls, context, "add an aurora")

    @staticmethod
    def interactive(context) -> bool:
        """A modal Final bake needs an event loop: not under ``blender -b`` or without a window."""
        return not bpy.app.background and context.window is not None

    def execute(self, context):
        from ..physics import placement

        try:
            aurora_params = placement.placed_for_camera(presets.load(self.preset), camera_bearing(context.scene))
        except (ValueError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        obj = scene_build.new_aurora_object(context, name="Aurora")
        settings = obj.aurora
        with preview.suspended():
            settings.preset = self.preset
            settings.params_json = json.dumps(aurora_params.to_dict())
            settings.load_settings(aurora_params)
            settings.quality = self.quality
            settings.voxel_auto = self.voxel_from_camera
        # A long camera bake in the UI runs modal after a preview; a script's runs here.
        modal_final = settings.voxels_from_camera(self.quality) and self.interactive(context)
        first = "PREVIEW" if modal_final else self.quality
        try:
            job, warning = self._first_bake(obj, first)
        except (ValueError, OSError, RuntimeError) as error:
            scene_build.remove_aurora_object(obj)
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        for other in context.selected_objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        note = warning or settings.camera_note(first)
        if note:
            self.report({"WARNING"}, f"{obj.name}: {note}")
        if modal_final:
            self.report({"INFO"}, f"Added aurora '{self.preset}' ({settings.bake_status}); baking Final…")
            bpy.ops.aurora.bake("INVOKE_DEFAULT", quality="FINAL")
            return {"FINISHED"}
        light_warning = environment.refresh_reporting(context.scene)
        if light_warning:
            self.report({"WARNING"}, light_warning)
        self.report({"INFO"}, f"Added aurora '{self.preset}': {settings.bake_status}")
        return {"FINISHED"}

    def _first_bake(self, obj, quality: str):
        """Bake what ``obj``'s settings give at ``quality`` (or reuse its cache) and load it.

        Returns the job (None when the cache was valid) and the warning of a fallback to coarser
        voxels (None without one); raises ``ValueError``/``RuntimeError`` when the bake or its load fails.
        """
        settings = obj.aurora
        baked_params = settings.to_params(quality)
        fit = settings.voxels_from_camera(quality)
        rungs = settings.fallback_rungs(baked_params) if fit else None
        path, job = baking.job_for(baked_params, fit_memory=fit, max_rungs=rungs)
        warning = None
        if job is not None:
            baking.run_with_stderr_progress(job, self.preset) if bpy.app.background else job.run()
            if job.error:
                raise ValueError(job.error)
            baked_params, path = job.params, job.path
        baking.apply_bake(obj, baked_params, path, job.stats if job else None, job.seconds if job else 0.0)
        scene_build.check_grids(obj.data, path)
        fallback = (job.stats or {}).get("fallback") if job is not None else None
        if fallback:
            warning = f"{fallback['message']}; {baking.keep_fallback(obj, baked_params)}"
        return job, warning
