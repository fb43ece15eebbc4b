# SPDX-License-Identifier: GPL-3.0-or-later
"""Does Cycles' object motion blur blur a moving *volume* object? Measured, not assumed.

A Gaussian blob of emission (an OpenVDB fog grid, as the aurora's) is rendered from an
orthographic camera three ways: still, moving by ``D`` per frame with render motion blur off,
and moving with motion blur on (shutter 1 frame). If transform motion blur applies to volumes,
the blurred image is the still one convolved with a box of width ``D``: its along-motion variance
grows by D²/12 and its brightness-weighted centroid is unchanged. The result decides what the
add-on does for keyframed drift (docs/performance.md, section "Motion"):

    .venv/bin/python bench/volume_motion_blur.py     # writes bench/results/volume_motion_blur_5.3.json
    .venv45/bin/python bench/volume_motion_blur.py   # and _4.5.json
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

SIGMA_M = 2.0
"""Blob standard deviation, metres (voxels 0.25 m)."""
MOVE_M = 8.0
"""Displacement per frame, metres: with shutter 1 the blur box is 8 m wide (variance +5.33 m²)."""


def _write_blob(path: Path) -> None:
    from physics.vdb import find_openvdb

    vdb = find_openvdb()
    voxel = 0.25
    n = int(4 * SIGMA_M / voxel)
    ax = (np.arange(-n, n + 1)) * voxel
    x, y, z = np.meshgrid(ax, ax, ax, indexing="ij")
    dense = np.exp(-(x * x + y * y + z * z) / (2 * SIGMA_M**2)).astype(np.float32)
    grid = vdb.FloatGrid()
    grid.copyFromArray(dense, ijk=(-n, -n, -n))
    grid.name = "density"
    grid.gridClass = vdb.GridClass.FOG_VOLUME
    grid.transform = vdb.createLinearTransform(voxelSize=voxel)
    vdb.write(str(path), grids=[grid])


def _fcurves(obj):
    """The object's F-curves on Blender 4.4+ slotted actions and 5.x (no ``Action.fcurves``)."""
    from bpy_extras import anim_utils

    data = obj.animation_data
    bag = anim_utils.action_get_channelbag_for_slot(data.action, data.action_slot)
    return bag.fcurves if bag is not None else []


def _render(bpy, out: Path, moving: bool, blur: bool) -> np.ndarray:
    scene = bpy.context.scene
    obj = bpy.data.objects["Blob"]
    obj.animation_data_clear()
    obj.location = (0.0, 0.0, 0.0)
    if moving:
        # Linear keys at frames 0 and 2: MOVE_M per frame, at x = 0 on frame 1 like the still.
        for frame, x in ((0, -MOVE_M), (2, MOVE_M)):
            obj.location.x = x
            obj.keyframe_insert("location", index=0, frame=frame)
        for fcurve in _fcurves(obj):
            for key in fcurve.keyframe_points:
                key.interpolation = "LINEAR"
    scene.render.use_motion_blur = blur
    scene.render.motion_blur_shutter = 1.0
    scene.render.motion_blur_position = "CENTER"  # the shutter spans frames 0.5..1.5
    scene.frame_set(1)
    scene.render.filepath = str(out)
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(str(out))
    w, h = img.size
    px = np.array(img.pixels[:], dtype=np.float64).reshape(h, w, 4)[..., :3].sum(axis=2)
    bpy.data.images.remove(img)
    return px


def _moments(image: np.ndarray, metres_per_px: float) -> tuple[float, float, float]:
    prof = image.sum(axis=0)
    x = (np.arange(prof.size) - 0.5 * (prof.size - 1)) * metres_per_px
    total = prof.sum()
    mean = float((prof * x).sum() / total)
    var = float((prof * (x - mean) ** 2).sum() / total)
    return float(total), mean, var


def main() -> dict:
    import bpy

    bpy.utils.expose_bundled_modules()
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    tmp = Path(tempfile.mkdtemp(prefix="aurora_mblur_"))
    vdb_path = tmp / "blob.vdb"
    _write_blob(vdb_path)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    if hasattr(scene.cycles, "volume_biased"):
        scene.cycles.volume_biased = True
    scene.render.resolution_x, scene.render.resolution_y = 96, 48
    scene.render.fps = 24
    # Linear pixels: no view transform (AgX lifts black), float EXR.
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    world = bpy.data.worlds.new("Black")
    world.color = (0.0, 0.0, 0.0)
    scene.world = world
    volume = bpy.data.volumes.new("Blob")
    volume.filepath = str(vdb_path)
    mat = bpy.data.materials.new("Emit")
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    pv = nodes.new("ShaderNodeVolumePrincipled")
    pv.inputs["Density"].default_value = 0.0
    pv.inputs["Emission Strength"].default_value = 1.0
    pv.inputs["Emission Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "density"
    mat.node_tree.links.new(attr.outputs["Fac"], pv.inputs["Emission Strength"])
    mat.node_tree.links.new(pv.outputs["Volume"], out.inputs["Volume"])
    volume.materials.append(mat)
    obj = bpy.data.objects.new("Blob", volume)
    scene.collection.objects.link(obj)
    cam_data = bpy.data.cameras.new("Cam")
    cam_data.type = "ORTHO"
    width_m = 32.0
    cam_data.ortho_scale = width_m
    cam = bpy.data.objects.new("Cam", cam_data)
    cam.location = (0.0, -50.0, 0.0)
    cam.rotation_euler = (np.pi / 2, 0.0, 0.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    m_per_px = width_m / scene.render.resolution_x

    results = {}
    t0 = time.perf_counter()
    for label, moving, blur in (("still", False, False), ("moving_no_blur", True, False), ("moving_blur", True, True)):
        img = _render(bpy, tmp / f"{label}.exr", moving, blur)
        total, mean, var = _moments(img, m_per_px)
        results[label] = {"total": total, "centroid_m": mean, "variance_m2": var}
    expected = MOVE_M**2 / 12.0
    grown = results["moving_blur"]["variance_m2"] - results["still"]["variance_m2"]
    report = {
        "blender": bpy.app.version_string,
        "move_per_frame_m": MOVE_M,
        "shutter_frames": 1.0,
        "expected_variance_growth_m2": expected,
        "measured_variance_growth_m2": grown,
        "blur_ratio": grown / expected,
        "object_motion_blur_blurs_volumes": bool(grown > 0.5 * expected),
        "renders": results,
        "seconds": time.perf_counter() - t0,
        "note": "measured under load by other sessions' jobs; timings inflated",
    }
    major, minor = bpy.app.version[:2]
    dest = REPO / "bench" / "results" / f"volume_motion_blur_{major}.{minor}.json"
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main()
