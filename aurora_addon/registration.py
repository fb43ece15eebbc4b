# SPDX-License-Identifier: GPL-3.0-or-later
"""Registration: one factory over every class, then the property pointers; unregister in reverse."""

from __future__ import annotations

import bpy
from bpy.props import PointerProperty

from .. import operators
from . import panels, properties

CLASSES = properties.CLASSES + operators.CLASSES + panels.CLASSES

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    bpy.types.Object.aurora = PointerProperty(type=properties.AuroraObjectProperties)
    bpy.types.Scene.aurora = PointerProperty(type=properties.AuroraSceneProperties)


def unregister():
    del bpy.types.Scene.aurora
    del bpy.types.Object.aurora
    _unregister_classes()
