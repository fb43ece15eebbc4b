# SPDX-License-Identifier: GPL-3.0-or-later
"""Presets: the bundled TOML forms in ``presets/`` and the user's own, saved beside them in the UI.

User presets live in ``bpy.utils.extension_path_user(__package__, path="presets")`` (kept across
upgrades, never in the add-on folder). Identifiers: a bundled preset by its name, a user preset
as ``user:<name>``. Every file is validated on load (:func:`physics.params.load_preset`).
"""

from __future__ import annotations

import os
import re
import tempfile
import tomllib
from pathlib import Path

import bpy

from .. import __package__ as base_package
from ..physics import params as physics_params
from ..physics import tomlio

USER_PREFIX = "user:"
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 _-]{0,62}$")


def user_dir(create: bool = False) -> Path:
    """Folder of the user's presets."""
    return Path(bpy.utils.extension_path_user(base_package, path="presets", create=create))


def user_presets() -> list[str]:
    """Names of the user's saved presets, sorted."""
    folder = user_dir()
    return sorted(p.stem for p in folder.glob("*.toml")) if folder.is_dir() else []


def items() -> list[tuple[str, str, str]]:
    """(identifier, label, description) of every preset: bundled first, then the user's."""
    entries = [
        (name, name.replace("_", " ").title(), f"Built-in preset '{name}'")
        for name in physics_params.available_presets()
    ]
    entries += [(USER_PREFIX + name, f"{name} (user)", f"Your preset in {user_dir()}") for name in user_presets()]
    return entries


def load(identifier: str):
    """Validated parameters of a preset identifier; ``ValueError`` names the file, key and problem."""
    if identifier.startswith(USER_PREFIX):
        path = user_dir() / f"{identifier[len(USER_PREFIX) :]}.toml"
        if not path.is_file():
            raise ValueError(f"user preset '{identifier[len(USER_PREFIX) :]}' not found in {user_dir()}")
        return physics_params.load_preset(path)
    return physics_params.load_preset(identifier)


def check_name(name: str) -> str:
    """A valid user preset name, or ``ValueError`` saying what is allowed."""
    name = name.strip()
    if not NAME_RE.match(name):
        raise ValueError(f"preset name {name!r} is invalid: use 1-63 letters, digits, spaces, '-' or '_'")
    return name


def save(name: str, aurora_params) -> Path:
    """Write ``aurora_params`` as the user preset ``name`` (atomic), returning its path."""
    name = check_name(name)
    folder = user_dir(create=True)
    path = folder / f"{name}.toml"
    text = tomlio.dumps(aurora_params.to_dict(), header=f"User preset '{name}', saved by Aurora Borealis.")
    physics_params.AuroraParams.from_dict(tomllib.loads(text))  # never write what cannot load back
    handle, temporary = tempfile.mkstemp(dir=folder, suffix=".toml.tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def remove(name: str) -> None:
    """Delete the user preset ``name`` (bundled presets cannot be removed)."""
    path = user_dir() / f"{check_name(name)}.toml"
    if not path.is_file():
        raise ValueError(f"user preset '{name}' not found in {user_dir()}")
    path.unlink()
