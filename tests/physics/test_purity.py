# SPDX-License-Identifier: GPL-3.0-or-later
"""physics/ never imports bpy or mathutils, and imports cheaply (no colour-science, no openvdb)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

BLOCKER = r"""
import importlib, pkgutil, sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('bpy', 'mathutils', 'bmesh'):
            raise ImportError('physics must not import ' + name)
sys.meta_path.insert(0, Block())
import physics
modules = sorted(m.name for m in pkgutil.iter_modules(physics.__path__) if m.name != '__main__')
for name in modules:
    importlib.import_module('physics.' + name)
heavy = sorted({'colour', 'openvdb', 'bpy', 'mathutils'} & set(sys.modules))
print(len(modules), heavy)
"""


def test_every_physics_module_imports_without_bpy_and_without_heavy_modules():
    result = subprocess.run([sys.executable, "-c", BLOCKER], capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 0, result.stderr
    count, heavy = result.stdout.strip().split(" ", 1)
    assert int(count) >= 5
    assert heavy == "[]", f"imported at module level: {heavy}"


def test_physics_sources_mention_no_bpy_import():
    for path in (REPO / "physics").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for banned in ("import bpy", "from bpy", "import mathutils", "from mathutils"):
            assert banned not in text, f"{path.relative_to(REPO)} contains '{banned}'"
