# SPDX-License-Identifier: GPL-3.0-or-later
"""Run by each worker process of :func:`physics.forward.render_rayleigh` before its first task.

Executed with :func:`runpy.run_path` and the globals ``PACKAGE`` (this package's full dotted
name in the parent, e.g. ``physics`` or ``bl_ext.user_default.aurora_borealis.physics``) and
``PACKAGE_DIR`` (its folder). It registers the package under that name so that tasks pickled by
reference to ``PACKAGE.forward`` unpickle here. Parent packages that are not importable in a
plain Python process (Blender's ``bl_ext`` namespace, the extension's ``__init__`` that imports
bpy) are stood in for by empty namespace modules: physics never imports outside itself.
"""

import importlib.util
import os
import sys
import types


def _register(package: str, folder: str) -> None:
    if package in sys.modules:
        return
    parts = package.split(".")
    for i in range(1, len(parts)):
        parent = ".".join(parts[:i])
        if parent not in sys.modules:
            stand_in = types.ModuleType(parent)
            stand_in.__path__ = []  # a namespace: holds only what is registered below
            sys.modules[parent] = stand_in
    spec = importlib.util.spec_from_file_location(
        package, os.path.join(folder, "__init__.py"), submodule_search_locations=[folder]
    )
    if spec is None or spec.loader is None:  # only when __init__.py is missing: a broken install
        raise ImportError(f"cannot load the package {package!r} from {folder}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[package] = module
    spec.loader.exec_module(module)


if "PACKAGE" in globals():  # run by a worker; importing this module (tests, docs) does nothing
    _register(globals()["PACKAGE"], globals()["PACKAGE_DIR"])
