# SPDX-License-Identifier: GPL-3.0-or-later
"""Where bakes go: ``//aurora_cache/`` beside a saved .blend, else the extension's user folder.

Never the add-on's own folder (it is replaced on upgrade and may be read-only).
"""

from __future__ import annotations

from pathlib import Path

import bpy

from .. import __package__ as base_package

CACHE_FOLDER = "aurora_cache"
"""Folder name of the bake cache, beside the .blend (``//aurora_cache``)."""


def cache_dir() -> Path:
    """Folder for baked grids of the current file (created if missing)."""
    if bpy.data.filepath:
        folder = Path(bpy.path.abspath(f"//{CACHE_FOLDER}"))
    else:
        folder = Path(bpy.utils.extension_path_user(base_package, path=CACHE_FOLDER, create=True))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def cache_file(params) -> Path:
    """The .vdb for a parameter set: named by its parameter hash, so equal settings reuse a bake."""
    return cache_dir() / f"aurora_{params.parameter_hash()[:16]}.vdb"
