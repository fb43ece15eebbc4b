# SPDX-License-Identifier: GPL-3.0-or-later
"""Aurora Borealis: physically based volumetric aurora for Blender.

Extension entry point and registration. ``physics`` is pure numpy; ``aurora_addon`` holds the
Blender glue (properties, panels, previews, scene building) and never imports ``operators``;
``operators`` (thin) import ``aurora_addon``. Only this module sees both: it registers every class
with one factory, then the property pointers and handlers, and unregisters in reverse.
"""

_state: dict = {}


def _classes() -> tuple:
    from . import operators
    from .aurora_addon import landscape_settings, panels, properties, sky

    # Sub-panels after their parent (panels.CLASSES holds VIEW3D_PT_aurora).
    return properties.CLASSES + landscape_settings.CLASSES + sky.CLASSES + operators.CLASSES + panels.CLASSES


def register():
    import bpy
    from bpy.props import PointerProperty

    from .aurora_addon import cache, environment, landscape_settings, preview, properties, scene_build, sky

    register_classes, unregister_classes = bpy.utils.register_classes_factory(_classes())
    register_classes()
    _state["unregister_classes"] = unregister_classes
    bpy.types.Object.aurora = PointerProperty(type=properties.AuroraObjectProperties)
    bpy.types.Scene.aurora = PointerProperty(type=properties.AuroraSceneProperties)
    bpy.types.Scene.aurora_landscape = PointerProperty(type=landscape_settings.AuroraLandscapeProperties)
    bpy.types.Scene.aurora_sky = PointerProperty(type=sky.AuroraSkyProperties)
    bpy.app.handlers.load_pre.append(preview.stop_previews)
    bpy.app.handlers.load_post.append(sky.migrate_site)
    bpy.app.handlers.load_post.append(scene_build.migrate_volume_step)
    bpy.app.handlers.save_post.append(cache.record_saved_file)
    bpy.app.handlers.render_pre.append(environment.sync_before_render)


def unregister():
    import bpy

    from .aurora_addon import cache, environment, preview, scene_build, sky

    preview.cancel_all()
    if environment.sync_before_render in bpy.app.handlers.render_pre:
        bpy.app.handlers.render_pre.remove(environment.sync_before_render)
    if cache.record_saved_file in bpy.app.handlers.save_post:
        bpy.app.handlers.save_post.remove(cache.record_saved_file)
    if sky.migrate_site in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(sky.migrate_site)
    if scene_build.migrate_volume_step in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(scene_build.migrate_volume_step)
    del bpy.types.Scene.aurora_sky
    if preview.stop_previews in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(preview.stop_previews)
    del bpy.types.Scene.aurora_landscape
    del bpy.types.Scene.aurora
    del bpy.types.Object.aurora
    _state.pop("unregister_classes")()
