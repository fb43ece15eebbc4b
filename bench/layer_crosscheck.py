# SPDX-License-Identifier: GPL-3.0-or-later
"""The layer against converged Cycles, aurora alone: three presets, two cameras (issue 15's table).

The cases of ``tests/blender/test_layer.py::test_layer_equals_converged_cycles`` (folded_curtain and
rayed_band at preview quality, corona at final quality; a 16 mm perspective camera aimed at the
aurora and the all-sky equisolid fisheye looking up), at a larger size than the test's. Each case's
reference is Cycles (the add-on's volume settings, 1-pixel box filter, no denoising) rendered twice
with different seeds; their mean is the reference and their difference its own noise, which is
taken out of the layer's error (``error² = ‖L − R‖² − ‖a − b‖²/4``, relative to ‖R‖), as in
``bench/layer_speed.py``. The goal: relative L2 ≤ 2 % and the mean within 1 %.

Writes ``bench/results/layer_crosscheck.json``; ``bench/layer_speed.py``'s docs section has its
table.

Usage: ``python bench/layer_crosscheck.py [--size 192x108] [--fisheye 128] [--samples 256]``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
# First: layer_speed sets Blender's user folder (a temporary one) before it imports bpy.
layer_speed = importlib.import_module("layer_speed")
results = importlib.import_module("results")

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from mathutils import Vector  # noqa: E402

RESULT = REPO / "bench" / "results" / "layer_crosscheck.json"
CASES = [
    ("folded_curtain", "PREVIEW", "perspective"),
    ("rayed_band", "PREVIEW", "perspective"),
    ("corona", "FINAL", "perspective"),
    ("folded_curtain", "PREVIEW", "fisheye"),
    ("rayed_band", "PREVIEW", "fisheye"),
    ("corona", "FINAL", "fisheye"),
]
SEEDS = (11, 22)


def black_world(scene):
    world = bpy.data.worlds.new("Black")
    world.color = (0.0, 0.0, 0.0)
    if world.node_tree is not None:
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world


def camera(scene, data, direction):
    obj = bpy.data.objects.new("Bench Camera", data)
    obj.location = (0.0, 0.0, 2.0)
    obj.rotation_euler = Vector(direction).to_track_quat("-Z", "Y").to_euler()
    bpy.context.collection.objects.link(obj)
    scene.camera = obj
    scene.render.resolution_percentage = 100


def case_scene(preset, quality, kind, size, fisheye_size):
    """The test's scene: the preset baked (before the camera, as the test does), a black world, and
    the 16 mm camera aimed at the aurora's centre or the 180° fisheye looking up."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    assert bpy.ops.aurora.add(preset=preset) == {"FINISHED"}
    obj = bpy.context.active_object
    assert bpy.ops.aurora.bake(quality=quality) == {"FINISHED"}
    scene = bpy.context.scene
    black_world(scene)
    if kind == "perspective":
        data = bpy.data.cameras.new("Perspective")
        data.lens, data.sensor_width, data.clip_end = 16.0, 36.0, 3.0e6
        centre = sum((obj.matrix_world @ Vector(c) for c in obj.bound_box), Vector()) / 8.0
        camera(scene, data, centre - Vector((0.0, 0.0, 2.0)))
        scene.render.resolution_x, scene.render.resolution_y = size
    else:
        data = bpy.data.cameras.new("Fisheye")
        data.type, data.panorama_type = "PANO", "FISHEYE_EQUISOLID"
        data.fisheye_fov, data.fisheye_lens = math.pi, 8.0
        data.sensor_width = data.sensor_height = 2 * 2 * 8.0 * math.sin(math.pi / 4)  # the circle fills the frame
        data.clip_end = 3.0e6
        camera(scene, data, (0.0, 0.0, 1.0))
        scene.render.resolution_x = scene.render.resolution_y = fisheye_size
    return scene


def cycles(addon, scene, samples, seed, path):
    addon.scene_build.configure_cycles(
        scene, samples=samples, resolution=(scene.render.resolution_x, scene.render.resolution_y)
    )
    settings = scene.cycles
    settings.use_adaptive_sampling = False
    settings.use_denoising = False
    settings.pixel_filter_type = "BOX"
    settings.filter_width = 1.0
    settings.seed = seed
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(path)
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    return layer_speed.read_exr(path), time.perf_counter() - start


def measure(addon, case, size, fisheye_size, samples, folder) -> dict:
    preset, quality, kind = case
    scene = case_scene(preset, quality, kind, size, fisheye_size)
    start = time.perf_counter()
    image = addon.layer.render_rgb(addon.layer.LayerInputs(scene))
    layer_seconds = time.perf_counter() - start
    (a, sa), (b, sb) = (cycles(addon, scene, samples, seed, folder / f"{preset}_{kind}_{seed}.exr") for seed in SEEDS)
    reference = 0.5 * (a + b)
    norm = float(np.linalg.norm(reference))
    noise2 = 0.25 * float(np.sum((a - b) ** 2))
    raw2 = float(np.sum((image - reference) ** 2))
    row = {
        "preset": preset,
        "quality": quality,
        "camera": kind,
        "size": [scene.render.resolution_x, scene.render.resolution_y],
        "layer_seconds": layer_seconds,
        "cycles_seconds": [sa, sb],
        "reference_noise": math.sqrt(noise2) / norm,
        "l2_raw": math.sqrt(raw2) / norm,
        "l2": math.sqrt(max(raw2 - noise2, 0.0)) / norm,
        "mean": float(abs(image.mean() - reference.mean()) / reference.mean()),
    }
    print(
        f"{preset} ({quality.lower()}) {kind} {row['size'][0]}x{row['size'][1]}: L2 {100 * row['l2']:.2f} % "
        f"(raw {100 * row['l2_raw']:.2f} %, reference noise {100 * row['reference_noise']:.2f} %), "
        f"mean {100 * row['mean']:.2f} %",
        flush=True,
    )
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", default="192x108", help="perspective render size")
    parser.add_argument("--fisheye", type=int, default=128, help="fisheye render size (square)")
    parser.add_argument("--samples", type=int, default=256, help="Cycles samples of each of the two reference renders")
    parser.add_argument("--result", type=Path, default=RESULT)
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    addon = layer_speed.install()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    folder = Path(tempfile.mkdtemp(prefix="aurora-layer-crosscheck-"))
    rows = [measure(addon, case, size, args.fisheye, args.samples, folder) for case in CASES]
    command = "python bench/layer_crosscheck.py " + " ".join(argv or sys.argv[1:])
    context = results.load_context(load, blender=bpy.app.version_string)
    results.record(
        "layer_crosscheck",
        {"samples": args.samples, "seeds": list(SEEDS), "cases": rows},
        command=command,
        context=context,
        path=args.result,
    )
    result = json.loads(args.result.read_text())
    print(layer_speed.crosscheck_text(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
