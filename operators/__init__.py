# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators, one idea per module; ``CLASSES`` is registered by the root package's ``register``."""

from .add import AURORA_OT_add
from .animation import AURORA_OT_bake_animation, AURORA_OT_keyframe_drift
from .bake import AURORA_OT_bake, AURORA_OT_bake_all
from .cache import AURORA_OT_clear_cache
from .layer import AURORA_OT_render_layer
from .presets import AURORA_OT_remove_preset, AURORA_OT_save_preset
from .scene import AURORA_OT_add_forest, AURORA_OT_build_scene
from .sky import AURORA_OT_add_star_sky, AURORA_OT_expose_for_aurora, AURORA_OT_exposure_rig

__all__ = ["CLASSES"]

CLASSES = (
    AURORA_OT_add,
    AURORA_OT_bake,
    AURORA_OT_bake_all,
    AURORA_OT_bake_animation,
    AURORA_OT_keyframe_drift,
    AURORA_OT_clear_cache,
    AURORA_OT_render_layer,
    AURORA_OT_save_preset,
    AURORA_OT_remove_preset,
    AURORA_OT_build_scene,
    AURORA_OT_add_forest,
    AURORA_OT_add_star_sky,
    AURORA_OT_exposure_rig,
    AURORA_OT_expose_for_aurora,
)
