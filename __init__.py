# SPDX-License-Identifier: GPL-3.0-or-later
"""Aurora Borealis: physically based volumetric aurora for Blender.

Extension entry point. Everything lives in ``aurora_addon`` (Blender glue), ``operators``
(thin operators) and ``physics`` (pure numpy); this module only registers.
"""


def register():
    from .aurora_addon import registration

    registration.register()


def unregister():
    from .aurora_addon import registration

    registration.unregister()
