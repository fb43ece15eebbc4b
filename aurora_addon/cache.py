# SPDX-License-Identifier: GPL-3.0-or-later
"""Where bakes go: ``//aurora_cache/`` beside a saved .blend, else the extension's user folder.

Never the add-on's own folder (it is replaced on upgrade and may be read-only).
"""

from __future__ import annotations

import functools
import hashlib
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


@functools.lru_cache(maxsize=1)
def physics_fingerprint() -> str:
    """SHA-256 of the physics package's code and data: a bake made by other physics is not reused."""
    root = Path(__file__).resolve().parent.parent / "physics"
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in {".py", ".csv", ".shc", ".toml"}):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def cache_file(params) -> Path:
    """The .vdb for a parameter set and this physics: equal settings reuse a bake, new physics re-bakes."""
    key = hashlib.sha256(f"{params.parameter_hash()}:{physics_fingerprint()}".encode()).hexdigest()
    return cache_dir() / f"aurora_{key[:16]}.vdb"
