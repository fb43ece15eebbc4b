# SPDX-License-Identifier: GPL-3.0-or-later
"""The built zip validates, installs, registers its operators and N-panel, and unregisters cleanly."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import addon_utils
import bpy
import build_extension


def test_zip_validates_with_blenders_own_tool(extension_zip):
    result = subprocess.run(
        [sys.executable, str(build_extension.blender_ext_script()), "validate", str(extension_zip)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_zip_ships_the_extension_and_no_dev_files(extension_zip):
    names = zipfile.ZipFile(extension_zip).namelist()
    for required in (
        "blender_manifest.toml",
        "__init__.py",
        "aurora_addon/panels.py",
        "operators/add.py",
        "physics/beams.py",
        "presets/folded_curtain.toml",
        "wheels/colour_science-0.4.7-py3-none-any.whl",
    ):
        assert required in names
    top_level = {name.split("/")[0] for name in names}
    assert not top_level & {"tests", "scripts", "bench", "docs", "dist", "out", "Makefile", ".venv", ".git"}
    assert not any("numpy" in name.lower() for name in names), "numpy must never be bundled"


def test_install_registers_operators_panel_and_properties(addon):
    assert hasattr(bpy.types, "AURORA_OT_add") and hasattr(bpy.types, "AURORA_OT_build_scene")
    assert bpy.ops.aurora.add.idname() == "AURORA_OT_add"
    panel = bpy.types.VIEW3D_PT_aurora
    assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == ("VIEW_3D", "UI", "Aurora")
    assert bpy.types.VIEW3D_PT_aurora_bake.bl_parent_id == "VIEW3D_PT_aurora"
    assert "aurora" in bpy.types.Object.bl_rna.properties and "aurora" in bpy.types.Scene.bl_rna.properties


def test_bundled_colour_science_wheel_is_installed_for_the_extension(addon):
    user = Path(bpy.utils.resource_path("USER"))
    found = list(user.rglob("colour_science-0.4.7.dist-info"))
    assert found, f"colour-science wheel not installed under {user}"


def test_colour_science_converts_on_this_numpy(addon):
    """Proves colour-science runs on the numpy Blender ships (1.26 on 4.5, 2.x on 5.x)."""
    import numpy

    rgb = addon.physics.rgb.line_rgb(557.7, "Linear Rec.709")
    assert numpy.all(numpy.isfinite(rgb)) and numpy.all(rgb >= 0)
    assert rgb[1] > rgb[0] and rgb[1] > rgb[2], f"557.7 nm must be green-dominant on numpy {numpy.__version__}"


def _our_handlers():
    return [h for h in bpy.app.handlers.load_pre if getattr(h, "__module__", "").startswith("bl_ext.")]


def test_unregister_then_register_leaves_no_stale_classes_or_handlers(addon):
    assert len(_our_handlers()) == 1
    for _cycle in range(2):
        addon_utils.disable(addon.__name__, default_set=True)
        try:
            assert not hasattr(bpy.types, "AURORA_OT_add")
            assert not hasattr(bpy.types, "VIEW3D_PT_aurora")
            assert "aurora" not in bpy.types.Object.bl_rna.properties
            assert _our_handlers() == []
        finally:
            addon_utils.enable(addon.__name__, default_set=True)
    assert hasattr(bpy.types, "AURORA_OT_add") and hasattr(bpy.types, "VIEW3D_PT_aurora")
    assert "aurora" in bpy.types.Object.bl_rna.properties
    assert len(_our_handlers()) == 1


def test_addon_glue_never_imports_the_operators_and_panels_name_real_ones():
    # One direction only: operators import aurora_addon; the root package registers both.
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    for path in (root / "aurora_addon").glob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"from \.\.operators|from \.\. import operators|import operators", text), path.name
    idnames = set(
        re.findall(
            r'bl_idname = "(aurora\.\w+)"',
            "".join(p.read_text(encoding="utf-8") for p in (root / "operators").glob("*.py")),
        )
    )
    used = set(
        re.findall(r'operator(?:_menu_enum)?\("(aurora\.\w+)"', (root / "aurora_addon" / "panels.py").read_text())
    )
    assert used and used <= idnames
