# SPDX-License-Identifier: GPL-3.0-or-later
"""Sky operators: *Add Star Sky*, *Expose for Aurora* (a meter) and *Exposure Rig*.

Each works on an artist's own scene as well as on the built night scene: Add Star Sky only
replaces what it made before; the exposure operators only change ``scene.aurora``, the
colour management and the scene camera's f-stop.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import bpy
import numpy as np
from bpy.props import EnumProperty, FloatProperty, IntProperty

from ..aurora_addon import scene_build, sky
from .common import object_mode_poll

VIEW_TRANSFORM = "AgX"
"""Night photographs hold stars 10⁴× the sky and aurora cores that overexpose: AgX rolls
highlights off smoothly and desaturates them toward white, as a sensor's saturation does,
instead of Standard's per-channel clip that turns an overexposed 557.7 nm core flat yellow-green
and stars into hard discs; its toe keeps the dark sky's low values nearly linear, so the airglow
gradient is kept; Filmic skews the hue of saturated lights (green toward yellow), which AgX was
made to avoid."""

WHITE_BALANCE_K = 4000.0
"""The camera's white balance for the night sky, kelvin. The dark sky's light is physically a
pale yellow-green under a daylight (D65) white: the 557.7 nm airglow line, sodium and a flat
photon continuum (``physics.nightsky.airglow_rgb``); night photographers set 3,500-4,500 K
instead, which renders that sky the bluish-green (and the snow the blue-white) of their
photographs. It is a camera setting applied in the view, like the ISO, so the scene-linear render
and every photometric figure keep the one physical scale."""


class AURORA_OT_add_star_sky(bpy.types.Operator):
    """Add the night sky for the scene's site and UTC time: dark-sky world, catalogue stars, optional Moon"""

    bl_idname = "aurora.add_star_sky"
    bl_label = "Add Star Sky"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return object_mode_poll(cls, context, "add the star sky")

    def execute(self, context):
        try:
            sky.build_sky(context.scene)
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        stars = next((o for o in context.scene.objects if o.get(sky.SKY_TAG) == "stars"), None)
        count = stars["aurora_star_count"] if stars is not None else 0
        moon = any(o.get(sky.SKY_TAG) == "moon" for o in context.scene.objects)
        note = "" if not context.scene.aurora_sky.use_moon else (" and the Moon" if moon else "; the Moon is down")
        self.report({"INFO"}, f"Star sky: {count} stars{note}")
        return {"FINISHED"}


def apply_exposure_rig(scene) -> None:
    """Photographic gain on every sky/aurora datablock, a night-photography view transform, the lens's f-stop."""
    scene_build.update_exposure(scene)
    view = scene.view_settings
    view.view_transform = VIEW_TRANSFORM
    view.look = "None"
    view.exposure = 0.0
    view.gamma = 1.0
    view.use_white_balance = True
    view.white_balance_temperature = WHITE_BALANCE_K
    view.white_balance_tint = 0.0
    camera = scene.camera
    if camera is not None and camera.type == "CAMERA":
        camera.data.dof.aperture_fstop = scene.aurora.f_number
        camera["aurora_exposure_gain"] = scene_build.exposure_gain(scene)


class AURORA_OT_exposure_rig(bpy.types.Operator):
    """Put the photographic exposure (ISO, f-number, shutter) on the scene: gain on the aurora and sky, AgX view, the camera's f-stop"""

    bl_idname = "aurora.exposure_rig"
    bl_label = "Exposure Rig"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        apply_exposure_rig(context.scene)
        gain = scene_build.exposure_gain(context.scene)
        self.report({"INFO"}, f"Exposure gain {gain:.3g} per cd/m², view transform {VIEW_TRANSFORM}")
        return {"FINISHED"}


def meter_aurora(scene, *, width: int = 128, samples: int = 8) -> float:
    """99th-percentile scene-linear luminance of the aurora's pixels at the current exposure.

    A small Cycles render of what the camera sees with the sky switched off (world strength 0,
    stars and Moon hidden): the aurora's own pixels are those above 1 % of the brightest.
    Everything changed for the metering render is restored. Raises ``ValueError`` without a
    camera or without aurora in view.
    """
    if scene.camera is None:
        raise ValueError("the scene has no camera to meter through")
    render = scene.render
    saved = {
        "res": (render.resolution_x, render.resolution_y, render.resolution_percentage),
        "path": render.filepath,
        "format": (render.image_settings.file_format, render.image_settings.color_depth),
        "samples": scene.cycles.samples if hasattr(scene, "cycles") else None,
        "denoise": getattr(scene.cycles, "use_denoising", None) if hasattr(scene, "cycles") else None,
        "view": scene.view_settings.view_transform,
        "engine": render.engine,
    }
    hidden = [obj for obj in scene.objects if obj.get(sky.SKY_TAG) and not obj.hide_render]
    world = scene.world
    strengths = []
    if world is not None and world.node_tree is not None:
        strengths = [
            (node, node.inputs["Strength"].default_value)
            for node in world.node_tree.nodes
            if node.bl_idname == "ShaderNodeBackground"
        ]
    folder = Path(tempfile.mkdtemp(prefix="aurora-meter-"))
    try:
        for obj in hidden:
            obj.hide_render = True
        for node, _value in strengths:
            node.inputs["Strength"].default_value = 0.0
        aspect = render.resolution_y / max(1, render.resolution_x)
        render.engine = "CYCLES"
        render.resolution_x, render.resolution_y = width, max(4, round(width * aspect))
        render.resolution_percentage = 100
        scene.cycles.samples = samples
        scene.cycles.use_denoising = False
        scene.view_settings.view_transform = "Standard"
        render.image_settings.file_format = "OPEN_EXR"
        render.image_settings.color_depth = "32"
        render.filepath = str(folder / "meter.exr")
        bpy.ops.render.render(write_still=True)
        image = bpy.data.images.load(render.filepath)
        pixels = np.array(image.pixels[:], dtype=np.float64).reshape(-1, 4)[:, :3]
        bpy.data.images.remove(image)
    finally:
        for obj in hidden:
            obj.hide_render = False
        for node, value in strengths:
            node.inputs["Strength"].default_value = value
        render.resolution_x, render.resolution_y, render.resolution_percentage = saved["res"]
        render.filepath = saved["path"]
        render.image_settings.file_format, render.image_settings.color_depth = saved["format"]
        if saved["samples"] is not None:
            scene.cycles.samples = saved["samples"]
            scene.cycles.use_denoising = saved["denoise"]
        scene.view_settings.view_transform = saved["view"]
        render.engine = saved["engine"]
        for path in folder.glob("*"):
            path.unlink()
        folder.rmdir()
    luminance = pixels @ np.array([0.2126, 0.7152, 0.0722])
    if not np.isfinite(luminance).all() or luminance.max() <= 0.0:
        raise ValueError("no aurora in the camera's view to meter")
    aurora = luminance[luminance > 0.01 * luminance.max()]
    return float(np.percentile(aurora, 99.0))


class AURORA_OT_expose_for_aurora(bpy.types.Operator):
    """Meter the aurora like a camera: set the shutter (or ISO) so its 99th-percentile pixel lands at the chosen level"""

    bl_idname = "aurora.expose_for_aurora"
    bl_label = "Expose for Aurora"
    bl_options = {"REGISTER", "UNDO"}

    target: FloatProperty(
        name="Level",
        description="Scene-linear value the aurora's 99th-percentile pixel should reach "
        "(1.0 ≈ 2.5 stops over middle grey, just under AgX's shoulder)",
        default=1.0,
        min=0.01,
        max=16.0,
    )
    adjust: EnumProperty(
        name="Adjust",
        items=(
            ("SHUTTER", "Shutter", "Keep ISO and aperture, change the exposure time"),
            ("ISO", "ISO", "Keep shutter and aperture, change the ISO"),
        ),
        default="SHUTTER",
    )
    width: IntProperty(
        name="Meter Width (px)", description="Width of the metering render", default=128, min=16, max=1024
    )

    @classmethod
    def poll(cls, context):
        return object_mode_poll(cls, context, "meter the aurora")

    def execute(self, context):
        scene = context.scene
        try:
            level = meter_aurora(scene, width=self.width)
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        settings = scene.aurora
        factor = self.target / level
        if self.adjust == "SHUTTER":
            wanted = settings.shutter_s * factor
            settings.shutter_s = min(max(wanted, 1e-4), 3600.0)
            result, got = f"shutter {settings.shutter_s:.3g} s", settings.shutter_s
        else:
            wanted = settings.iso * factor
            settings.iso = min(max(wanted, 25.0), 409600.0)
            result, got = f"ISO {settings.iso:.0f}", settings.iso
        clipped = "" if math.isclose(got, wanted, rel_tol=1e-3) else " (clamped to the valid range)"
        self.report({"INFO"}, f"Metered {level:.3g}: {result}{clipped}")
        return {"FINISHED"}


CLASSES = (AURORA_OT_add_star_sky, AURORA_OT_exposure_rig, AURORA_OT_expose_for_aurora)
