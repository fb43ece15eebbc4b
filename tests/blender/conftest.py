# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures for tests that drive the real ``bpy`` module.

Blender's user folder is a temporary directory set *before* ``bpy`` is imported, so installing
the extension never touches the real configuration. The built zip (``make test`` builds it) is
installed once per session; every test starts from an empty factory file.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
_USER_RESOURCES = tempfile.mkdtemp(prefix="aurora-bpy-user-")
os.environ["BLENDER_USER_RESOURCES"] = _USER_RESOURCES

import bpy  # noqa: E402  (after the environment variable, deliberately)

sys.path.insert(0, str(REPO / "scripts"))
import build_extension  # noqa: E402

EXTENSION_MODULE = "bl_ext.user_default.aurora_borealis"


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(_USER_RESOURCES, ignore_errors=True)


@pytest.fixture(scope="session")
def extension_zip() -> Path:
    """The extension zip of this checkout: ``dist/`` if up to date, else built into a temp dir."""
    path = build_extension.zip_path()
    sources = [REPO / "__init__.py", REPO / "blender_manifest.toml"]
    for folder in ("physics", "aurora_addon", "operators", "presets"):
        sources += [p for p in (REPO / folder).rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    if not path.exists() or path.stat().st_mtime < max(p.stat().st_mtime for p in sources):
        path = build_extension.build(Path(tempfile.mkdtemp(prefix="aurora-dist-")))
    return path


@pytest.fixture(scope="session")
def addon(extension_zip):
    """Install and enable the extension once; yield its Python module."""
    result = bpy.ops.extensions.package_install_files(
        filepath=str(extension_zip), repo="user_default", enable_on_install=True
    )
    assert result == {"FINISHED"}
    module = sys.modules[EXTENSION_MODULE]
    yield module


@pytest.fixture(autouse=True)
def clean_file(request):
    """An empty factory file per test (keeps the installed extension enabled)."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    yield
