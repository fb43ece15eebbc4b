# SPDX-License-Identifier: GPL-3.0-or-later
"""Registration: one factory over every class, then property pointers and handlers; unregister in reverse."""

from __future__ import annotations

import bpy
from bpy.app.handlers import persistent
from bpy.props import PointerProperty

from .. import operators
from . import panels, preview, properties

CLASSES = properties.CLASSES + operators.CLASSES + panels.CLASSES

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


@persistent
def _stop_previews(*_args):
    # A preview job of the old file must not write into objects of the new one.
    preview.cancel_all()


def register():
    _register_classes()
    bpy.types.Object.aurora = PointerProperty(type=properties.AuroraObjectProperties)
    bpy.types.Scene.aurora = PointerProperty(type=properties.AuroraSceneProperties)
    bpy.app.handlers.load_pre.append(_stop_previews)


def unregister():
    preview.cancel_all()
    if _stop_previews in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(_stop_previews)
    del bpy.types.Scene.aurora
    del bpy.types.Object.aurora
    _unregister_classes()
