# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators, one per module; ``CLASSES`` is registered by ``aurora_addon.registration``."""

from .add import AURORA_OT_add
from .scene import AURORA_OT_build_scene

__all__ = ["CLASSES", "AURORA_OT_add", "AURORA_OT_build_scene"]

CLASSES = (AURORA_OT_add, AURORA_OT_build_scene)
