# SPDX-License-Identifier: GPL-3.0-or-later
"""The add operator bakes real grids into a volume object; a tiny Cycles render shows a green aurora."""

from __future__ import annotations

import hashlib
import importlib
import math
import os

import bpy
import numpy as np

GRIDS = ("emission_4278", "emission_5577", "emission_6300")


def add_default_aurora():
    assert bpy.ops.aurora.add(preset="folded_curtain") == {"FINISHED"}
    return bpy.context.active_object


def test_add_creates_volume_object_with_three_non_empty_grids(addon):
    obj = add_default_aurora()
    assert obj.type == "VOLUME" and obj.aurora.preset == "folded_curtain"
    volume = obj.data
    assert volume.grids.load() and not volume.grids.error_message
    assert {grid.name for grid in volume.grids} >= set(GRIDS)
    # Each grid holds light: read the very file Blender loaded, through the physics API.
    summary = addon.physics.vdb.read_grids(bpy.path.abspath(volume.filepath), dense=False)
    for name in GRIDS:
        assert summary[name]["active_voxels"] > 0 and summary[name]["sum"] > 0, name
    # Blender's own bounds of the loaded grids: a curtain 100-300 km up, 150-300 km north.
    corners = np.array([obj.matrix_world @ __import__("mathutils").Vector(c) for c in obj.bound_box])
    assert corners[:, 1].min() > 50e3 and corners[:, 1].max() < 400e3
    assert corners[:, 2].min() > 60e3 and corners[:, 2].max() < 500e3
    material = volume.materials[0]
    attributes = {n.attribute_name for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeAttribute"}
    assert attributes == set(GRIDS)


def test_second_add_with_same_settings_reuses_the_cached_bake(addon):
    first = add_default_aurora()  # baked, or reused from an earlier test of the session
    path = bpy.path.abspath(first.data.filepath)
    before = os.stat(path)
    second = add_default_aurora()
    # no bake ran: the operator says so, and the file is the very same one (a bake writes a new
    # file and renames it over the old, which changes the inode and the modification time)
    assert second.aurora.bake_status == "cached bake reused"
    after = os.stat(bpy.path.abspath(second.data.filepath))
    assert (after.st_ino, after.st_mtime_ns, after.st_size) == (before.st_ino, before.st_mtime_ns, before.st_size)
    assert second.aurora.parameter_hash == first.aurora.parameter_hash


def _grid_checksums(addon, path):
    """sha256 of each grid's dense float32 voxels, with its index box and world transform."""
    out = {}
    vdb = importlib.import_module(f"{addon.__name__}.physics.vdb")
    for name, info in vdb.read_grids(path).items():
        digest = hashlib.sha256(np.ascontiguousarray(info["array"], dtype=np.float32).tobytes())
        digest.update(np.asarray(info["index_min"], dtype=np.int64).tobytes())
        for corner in ((0, 0, 0), (1, 1, 1)):  # origin and voxel size of the transform
            digest.update(np.asarray(info["index_to_world"](corner), dtype=np.float64).tobytes())
        out[name] = digest.hexdigest()
    return out


def test_the_operator_bakes_what_the_physics_api_bakes(addon, tmp_path):
    # aurora.add in an empty scene (no camera: bearing 0) at Preview quality, against the physics
    # package alone with the same parameters: the same grids bit for bit
    assert bpy.ops.aurora.add(preset="homogeneous_arc", quality="PREVIEW") == {"FINISHED"}
    obj = bpy.context.active_object

    def physics(name):
        return importlib.import_module(f"{addon.__name__}.physics.{name}")

    preset = physics("params").load_preset("homogeneous_arc")
    placed = physics("placement").placed_for_camera(preset, 0.0)
    # It drifts: its exposure blur spans the scene's shutter (physics.edits), as any later bake's.
    assert any(placed.sheets[0].drift_kms)
    exposed = physics("params").with_overrides(placed, {"grid.shutter_s": float(bpy.context.scene.aurora.shutter_s)})
    params = physics("quality").at_quality(exposed, "PREVIEW")
    assert obj.aurora.parameter_hash == params.parameter_hash()
    api = physics("bake").bake(params, tmp_path / "api.vdb")
    operator = _grid_checksums(addon, bpy.path.abspath(obj.data.filepath))
    assert operator == _grid_checksums(addon, api["path"])
    assert set(operator) == set(GRIDS)


def test_corrupted_cache_file_is_baked_again(addon):
    first = add_default_aurora()
    path = bpy.path.abspath(first.data.filepath)
    with open(path, "wb") as handle:
        handle.write(b"not an OpenVDB file")
    second = add_default_aurora()
    assert second.aurora.emission_points > 0, "must re-bake, not reuse the corrupted file"
    assert second.data.grids.load() and len(second.data.grids) == 3


def render_linear(scene, path, resolution=(64, 36), samples=8):
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.exposure = 0.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path))
    pixels = np.array(image.pixels[:], dtype=np.float32).reshape(resolution[1], resolution[0], 4)[::-1, :, :3]
    bpy.data.images.remove(image)
    return pixels  # row 0 = top of the picture


def test_tiny_cycles_render_shows_green_curtain_over_dark_sky(addon, tmp_path):
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    scene = bpy.context.scene
    # The default Final bake: voxels from the camera at the frame rendered (64x36 here: 3.4 km).
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 64, 36, 100
    obj = add_default_aurora()
    assert obj.aurora.to_params("FINAL").grid.along_field and obj.aurora.parameter_hash == (
        obj.aurora.to_params("FINAL").parameter_hash()
    )
    pixels = render_linear(scene, tmp_path / "tiny.exr")
    assert np.all(np.isfinite(pixels))
    luminance = pixels @ np.array([0.2126, 0.7152, 0.0722])
    curtain = luminance >= np.quantile(luminance, 0.95)
    brightest = pixels[curtain].mean(axis=0)
    assert brightest[1] > 1.5 * brightest[0] and brightest[1] > 1.5 * brightest[2], f"not green: {brightest}"
    # Sky well above the curtain's top (elevation > 60°) is dark: the night-sky background only.
    scene.camera.rotation_euler[0] = math.radians(90.0 + 75.0)
    sky = render_linear(scene, tmp_path / "sky.exr")
    background = scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value
    sky_luminance = sky @ np.array([0.2126, 0.7152, 0.0722])
    assert np.median(sky_luminance) < 1.2 * background
    assert np.median(sky_luminance) < 0.2 * luminance[curtain].mean()
