# SPDX-License-Identifier: GPL-3.0-or-later
"""Radiometric calibration: a slab of known volume emission rate renders as its analytic radiance.

A uniform slab of VER ε (photons cm⁻³ s⁻¹) and thickness T (m), seen face-on, has the column
ε·T·100 cm, i.e. ε·T/10⁴ R, and the radiance L = ε·T·k(line) W m⁻² sr⁻¹ with k from
:func:`physics.rgb.photon_radiance_factor`. The aurora material shows L in cd m⁻² through the
line colour (683·CMF) times the photographic gain, so pixel / (gain · RGB(line)) must equal L.
"""

from __future__ import annotations

import importlib
import math

import bpy
import numpy as np
import pytest

SLAB_THICKNESS_M = 2_000.0
VOXEL_M = 500.0
DISTANCE_M = 100_000.0


def module(addon, name):
    """A submodule of the installed extension (e.g. ``physics.voxels``)."""
    return importlib.import_module(f"{addon.__name__}.{name}")


def write_slab(addon, path, line_index, ver):
    """One uniform slab, perpendicular to +Y at DISTANCE_M, in the given line's grid only."""
    grids = module(addon, "physics.voxels").SparseGrids(VOXEL_M, deposit="nearest")
    half = 20_000.0
    xs = np.arange(-half, half + 1, VOXEL_M)
    ys = DISTANCE_M + np.arange(0.0, SLAB_THICKNESS_M, VOXEL_M)
    zs = np.arange(-half, half + 1, VOXEL_M)
    centres = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    photons = np.zeros((len(centres), 3))
    photons[:, line_index] = ver * (VOXEL_M * 100.0) ** 3  # photons s⁻¹ per voxel
    grids.add(centres, photons)
    module(addon, "physics.vdb").write_grids(path, grids, {"seed": 0, "parameter_hash": "slab", "version": 1})


def render_slab(addon, tmp_path, line_index, working_space="Linear Rec.709"):
    scene = bpy.context.scene
    if working_space != "Linear Rec.709":
        assert bpy.ops.wm.set_working_color_space(working_space=working_space) == {"FINISHED"}
    path = tmp_path / f"slab_{line_index}.vdb"
    ver = 3.0e5
    write_slab(addon, path, line_index, ver)
    scene_build = module(addon, "aurora_addon.scene_build")
    obj = scene_build.create_aurora_object(bpy.context, path, name="Slab")
    camera_data = bpy.data.cameras.new("Calibration")
    camera_data.lens = 200.0  # narrow: every pixel crosses the slab within 5° of its normal
    camera_data.clip_end = 1e6
    camera = bpy.data.objects.new("Calibration", camera_data)
    camera.rotation_euler = (math.radians(90.0), 0.0, 0.0)  # looks along +Y
    bpy.context.collection.objects.link(camera)
    scene.camera = camera
    scene.world = bpy.data.worlds.new("Black")  # a new world is grey (0.05) unless told otherwise
    scene.world.color = (0.0, 0.0, 0.0)
    if scene.world.node_tree is not None:  # 5.x: worlds always have nodes
        scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene_build.configure_cycles(scene, samples=16, resolution=(24, 24))
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(tmp_path / f"slab_{line_index}.exr")
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(scene.render.filepath)
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(24, 24, 4)[..., :3]
    bpy.data.images.remove(image)
    material = obj.data.materials[0]
    gain = material.node_tree.nodes[scene_build.EXPOSURE_NODE].outputs[0].default_value
    return pixels[6:18, 6:18].reshape(-1, 3), ver, gain


@pytest.mark.parametrize("line_index, line", [(0, 4278), (1, 5577), (2, 6300)])
def test_slab_renders_its_analytic_radiance_within_3_percent(addon, tmp_path, line_index, line):
    pixels, ver, gain = render_slab(addon, tmp_path, line_index)
    rgb = module(addon, "physics.rgb")
    colour = rgb.line_rgb(line / 10.0, "Linear Rec.709")
    channel = int(np.argmax(colour))
    # Off-axis rays cross the slab obliquely: mean 1/cos over the central pixels (< 0.1 %).
    expected_radiance = ver * SLAB_THICKNESS_M * rgb.photon_radiance_factor(line)
    measured = pixels[:, channel].mean() / (gain * colour[channel])
    print(f"calibration {line}: measured/analytic = {measured / expected_radiance:.4f}")
    assert measured == pytest.approx(expected_radiance, rel=0.03)
    # The same slab read as a column brightness: ε·T[cm]/10⁶ R.
    column_rayleigh = ver * SLAB_THICKNESS_M * 100.0 / 1e6
    assert measured / rgb.photon_radiance_factor(line) * 100.0 / 1e6 == pytest.approx(column_rayleigh, rel=0.03)


SPACES = ["Linear Rec.709"] + (["ACEScg"] if bpy.app.version >= (5, 0, 0) else [])


@pytest.mark.parametrize("space", SPACES)
@pytest.mark.parametrize("line_index, line", [(0, 4278), (1, 5577), (2, 6300)])
def test_line_renders_the_chromaticity_colour_science_predicts(addon, tmp_path, space, line_index, line):
    pixels, _, _ = render_slab(addon, tmp_path, line_index, space)
    mean = pixels.mean(axis=0)
    predicted = module(addon, "physics.rgb").line_rgb(line / 10.0, space)
    assert np.all(mean >= 0)
    # Chromaticity as RGB proportions: within 0.01 of colour-science's prediction.
    np.testing.assert_allclose(mean / mean.sum(), predicted / predicted.sum(), atol=0.01)
