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


def _private_imports(path: Path) -> list[str]:
    """Uses of another module's private names in one file (dunders allowed): ``from <this package's
    module> import _name``, and ``module._name`` where ``module`` was imported from this package
    (``from . import layer`` … ``layer._read``)."""
    import ast

    found = []
    tree = ast.parse(path.read_text(encoding="utf-8"))
    modules = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        own = node.level > 0 or (node.module or "").split(".")[0] in ("physics", "aurora_addon", "operators")
        for alias in node.names if own else ():
            if alias.name.startswith("_") and not alias.name.startswith("__"):
                found.append(f"{path.name}:{node.lineno} imports {alias.name}")
            modules.add(alias.asname or alias.name)
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in modules
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
        ):
            found.append(f"{path.name}:{node.lineno} uses {node.value.id}.{node.attr}")
    return sorted(found, key=lambda hit: int(hit.split(":")[1].split()[0]))


def test_no_module_imports_another_modules_private_names():
    # a private name is a module's own business: whoever needs it across modules gets a public
    # function (colour-science glue lives in physics.colorimetry, node helpers in aurora_addon.nodes)
    files = [REPO / "__init__.py", *(REPO / "physics").rglob("*.py"), *(REPO / "aurora_addon").rglob("*.py")]
    files += [*(REPO / "operators").rglob("*.py")]
    assert len(files) > 30
    found = [hit for path in files for hit in _private_imports(path)]
    assert found == []


def test_the_private_import_check_sees_one(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        "from .rgb import _x, __all__\nfrom physics.stars import _cmfs\nfrom numpy import _y\n"
        "def f():\n    from ..scene_build import node_tree, _tag\n"
        "    from . import layer as lay, sky\n    import numpy as np\n"
        "    return lay._read(sky.public, np._core, sky.__name__), layer._oiio\n",
        encoding="utf-8",
    )
    assert _private_imports(probe) == [
        "probe.py:1 imports _x",
        "probe.py:2 imports _cmfs",
        "probe.py:5 imports _tag",
        "probe.py:8 uses lay._read",
    ]
