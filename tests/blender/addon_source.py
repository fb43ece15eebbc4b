# SPDX-License-Identifier: GPL-3.0-or-later
"""Add-on modules loaded from this checkout's source (not from the installed extension zip).

``load("cache")`` is ``aurora_addon/cache.py`` as module ``aurora_addon.cache``: the name that
``make mutate`` (mutmut) gives the file it mutates, so a mutant is what these tests run. The
checkout is registered as the parent package, so the module's relative imports (``..physics``,
``.. import __package__``) resolve inside it; ``bpy`` is the real module.

:func:`registered` registers the whole add-on from the checkout (the root ``__init__.py``'s
``register``), so functions that read an aurora object's registered properties can be called on
real objects; the add-on's own modules then import each other under the checkout's package.
"""

from __future__ import annotations

import contextlib
import importlib.util
import sys
import types
import warnings
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# This checkout as a package, the ``..`` of aurora_addon: named as an extension beside the
# installed one, so bpy.utils.extension_path_user accepts it (its user folder is its own).
_ROOT = "bl_ext.user_default.aurora_borealis_checkout"
# The installed extension (conftest.EXTENSION_MODULE): registers the same class names.
_INSTALLED = "bl_ext.user_default.aurora_borealis"


def _root() -> types.ModuleType:
    """The checkout as a package: the root ``__init__.py`` (register, unregister) run in it."""
    root = sys.modules.get(_ROOT)
    if root is None:
        root = types.ModuleType(_ROOT)
        root.__path__ = [str(REPO)]
        root.__package__ = _ROOT
        root.__file__ = str(REPO / "__init__.py")
        sys.modules[_ROOT] = root
    if not hasattr(root, "register"):
        source = REPO / "__init__.py"
        exec(compile(source.read_text(encoding="utf-8"), str(source), "exec"), root.__dict__)
    return root


@contextlib.contextmanager
def registered() -> Iterator[types.ModuleType]:
    """The add-on registered from this checkout while the block runs; yields its root package.

    The installed extension registers the same class and property names, so where it is enabled
    (earlier tests of this session) it is disabled for the block and enabled again after.
    """
    import addon_utils
    import bpy

    installed = _INSTALLED in bpy.context.preferences.addons
    if installed:
        addon_utils.disable(_INSTALLED, default_set=True)
    root = _root()
    root.register()
    try:
        yield root
    finally:
        root.unregister()
        if installed:
            addon_utils.enable(_INSTALLED, default_set=True)


def load(name: str) -> types.ModuleType:
    full = f"aurora_addon.{name}"
    if full in sys.modules:
        return sys.modules[full]
    _root()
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
