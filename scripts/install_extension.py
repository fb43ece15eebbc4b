# SPDX-License-Identifier: GPL-3.0-or-later
"""Install the extension zip into Blender's user folder and save the preferences.

Point ``BLENDER_USER_RESOURCES`` at the folder to use (``make install`` uses ``.blender_user/``
inside the repo) or this installs into your real Blender configuration.

Usage: ``python scripts/install_extension.py dist/aurora_borealis-<version>.zip``
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    if len(argv) != 1 or not Path(argv[0]).is_file():
        print("usage: install_extension.py EXTENSION_ZIP (an existing file)", file=sys.stderr)
        return 2
    if "BLENDER_USER_RESOURCES" not in os.environ:
        print(
            "install_extension.py: set BLENDER_USER_RESOURCES (refusing to touch your real Blender config)",
            file=sys.stderr,
        )
        return 2
    import bpy

    result = bpy.ops.extensions.package_install_files(
        filepath=str(Path(argv[0]).resolve()), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"} or not hasattr(bpy.types, "AURORA_OT_add"):
        print(f"install_extension.py: installing {argv[0]} failed", file=sys.stderr)
        return 1
    bpy.ops.wm.save_userpref()
    print(f"installed {Path(argv[0]).name} into {os.environ['BLENDER_USER_RESOURCES']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
