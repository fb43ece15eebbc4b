# SPDX-License-Identifier: GPL-3.0-or-later
"""Property groups: ``Object.aurora`` (one per aurora object) and ``Scene.aurora`` (camera exposure).

Settings live on each aurora object so several auroras coexist in one scene. The full validated
parameter set is stored as JSON (``params_json``) so a bake is reproducible from the object alone.
"""

from __future__ import annotations

import bpy
from bpy.props import FloatProperty, IntProperty, StringProperty


def _update_exposure(self, context):
    # Exposure only rescales the material's gain node: no re-bake, no new datablocks.
    from . import scene_build

    scene_build.update_exposure(context.scene if context else None)


class AuroraObjectProperties(bpy.types.PropertyGroup):
    """Per-object aurora settings and bake record."""

    preset: StringProperty(
        name="Preset",
        description="Form preset this aurora was created from",
        default="",
    )
    params_json: StringProperty(
        name="Parameters",
        description="Validated physics parameters (JSON) this aurora was baked with",
        default="",
        options={"HIDDEN"},
    )
    parameter_hash: StringProperty(
        name="Parameter Hash",
        description="SHA-256 of the parameters; the cache file is keyed by it",
        default="",
    )
    cache_file: StringProperty(
        name="Cache File",
        description="Baked OpenVDB file (three emission grids in photons cm⁻³ s⁻¹)",
        default="",
        subtype="FILE_PATH",
        options={"PATH_SUPPORTS_BLEND_RELATIVE"},  # the cache sits at //aurora_cache
    )
    bake_seconds: FloatProperty(
        name="Last Bake Time",
        description="Wall-clock time of the last bake",
        default=0.0,
        min=0.0,
        unit="TIME_ABSOLUTE",
    )
    emission_points: IntProperty(
        name="Emission Points",
        description="Number of electron deflection (emission) points in the last bake",
        default=0,
        min=0,
    )


class AuroraSceneProperties(bpy.types.PropertyGroup):
    """Photographic exposure of the scene's camera, applied to every aurora material."""

    iso: FloatProperty(
        name="ISO",
        description="Sensor sensitivity (ISO arithmetic speed)",
        default=3200.0,
        min=25.0,
        max=409600.0,
        soft_max=25600.0,
        update=_update_exposure,
    )
    f_number: FloatProperty(
        name="f-number",
        description="Aperture f-number N",
        default=2.8,
        min=0.7,
        max=64.0,
        soft_max=22.0,
        update=_update_exposure,
    )
    shutter_s: FloatProperty(
        name="Shutter",
        description="Exposure time in seconds",
        default=8.0,
        min=1.0e-4,
        max=3600.0,
        soft_max=60.0,
        unit="TIME_ABSOLUTE",
        update=_update_exposure,
    )


CLASSES = (AuroraObjectProperties, AuroraSceneProperties)
