# SPDX-License-Identifier: GPL-3.0-or-later
"""Add-on modules loaded from this checkout's source (not from the installed extension zip).

``load("cache")`` is ``aurora_addon/cache.py`` as module ``aurora_addon.cache``: the name that
``make mutate`` (mutmut) gives the file it mutates, so a mutant is what these tests run. The
checkout is registered as the parent package, so the module's relative imports (``..physics``,
``.. import __package__``) resolve inside it; ``bpy`` is the real module.
"""

from __future__ import annotations

import importlib.util
import sys
import types
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# This checkout as a package, the ``..`` of aurora_addon: named as an extension beside the
# installed one, so bpy.utils.extension_path_user accepts it (its user folder is its own).
_ROOT = "bl_ext.user_default.aurora_borealis_checkout"


def load(name: str) -> types.ModuleType:
    full = f"aurora_addon.{name}"
    if full in sys.modules:
        return sys.modules[full]
    if _ROOT not in sys.modules:
        root = types.ModuleType(_ROOT)
        root.__path__ = [str(REPO)]
        root.__package__ = _ROOT
        sys.modules[_ROOT] = root
    spec = importlib.util.spec_from_file_location(full, REPO / "aurora_addon" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    module.__package__ = f"{_ROOT}.aurora_addon"  # relative imports resolve inside the checkout
    sys.modules[full] = module
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # __package__ != __spec__.parent, deliberately
        spec.loader.exec_module(module)
    # Later relative imports (inside functions) read __package__; without a spec to compare it
    # with, importlib does not warn that they differ.
    module.__spec__ = None
    return module
