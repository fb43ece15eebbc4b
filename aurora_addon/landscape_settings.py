# SPDX-License-Identifier: GPL-3.0-or-later
"""``Scene.aurora_landscape``: what *Polar Night Scene* builds (its *Scene* sub-panel is in :mod:`.panels`)."""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from . import landscape


class AuroraLandscapeProperties(bpy.types.PropertyGroup):
    """Landscape, camera and forest of the polar night scene (read by ``aurora.build_scene``)."""

    landscape: EnumProperty(
        name="Landscape",
        description="Foreground the scene builder makes",
        items=[(key, label, tip) for key, (label, tip) in landscape.LANDSCAPES.items()],
        default="FOREST",
    )
    camera: EnumProperty(
        name="Camera",
        description="Lens of the scene camera at the tripod (north; the fisheye looks straight up)",
        items=[
            (
                key,
                label,
                f"{label}" + (f", pitched {pitch:g}° up" if key != "FISHEYE" else ": equisolid 180°, north at the top"),
            )
            for key, (label, _lens, pitch) in landscape.CAMERA_PRESETS.items()
        ],
        default="14MM",
    )
    keep_camera: BoolProperty(
        name="Keep Camera",
        description="Keep the scene's own camera instead of adding the preset camera",
        default=False,
    )
    tree_density: FloatProperty(
        name="Tree Density (/ha)",
        description="Trees per hectare before glades are cut out (open boreal forest: 10-100)",
        default=landscape.ForestSettings.density_per_ha,
        min=0.5,
        max=5000.0,
        soft_max=200.0,
    )
    tree_height_m: FloatProperty(
        name="Tree Height (m)",
        description="Mean conifer height in metres (lognormal spread, sigma 0.25)",
        default=11.0,
        min=1.0,
        max=60.0,
        soft_max=30.0,
    )
    forest_radius_m: FloatProperty(
        name="Forest Radius (m)",
        description="Trees stand within this distance of the camera",
        default=landscape.FOREST_RADIUS_M,
        min=100.0,
        max=20_000.0,
        soft_max=5_000.0,
    )
    canopy_from_m: FloatProperty(
        name="Far Canopy From (m)",
        description="Beyond this distance the forest is drawn as one canopy with a serrated top instead of "
        "single trees (a few pixels each there, they would only add grain); at or beyond the forest radius: "
        "every tree instanced",
        default=landscape.CANOPY_FROM_M,
        min=100.0,
        max=20_000.0,
        soft_max=5_000.0,
    )
    relief_m: FloatProperty(
        name="Hills (m)",
        description="Height of the distant hills in metres (the foreground stays gentle)",
        default=250.0,
        min=0.0,
        max=3000.0,
        soft_max=800.0,
    )
    lake_frozen: BoolProperty(
        name="Frozen Lake",
        description="Rough ice instead of open, mirror-smooth water",
        default=False,
    )
    seed: IntProperty(name="Seed", description="Seed of the hills and the forest", default=0, min=0)

    def forest(self) -> landscape.ForestSettings:
        return landscape.ForestSettings(
            density_per_ha=self.tree_density,
            height_m=self.tree_height_m,
            radius_m=self.forest_radius_m,
            seed=self.seed,
            canopy_from_m=self.canopy_from_m,
        )


CLASSES = (AuroraLandscapeProperties,)
