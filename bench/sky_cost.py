# SPDX-License-Identifier: GPL-3.0-or-later
"""Render-time cost of the star sky relative to the aurora-only render.

Builds the default scene (``aurora.build_scene``: forest, and the folded_curtain preset at
preview quality), renders it with a uniform night-sky world (aurora only: no stars, no node
sky), with the star sky (the node world plus every V ≤ 6.5 star above the horizon as a disk
mesh) and with the node world alone, round-robin ``--repeats`` times at the same samples, and
records the times, the median ratios to the aurora-only render and the star count in
``bench/results/sky_cost.json``. Adaptive sampling and denoising are off so both
renders trace the same number of paths.

Usage: ``python bench/sky_cost.py [--size 480x270] [--samples 16] [--repeats 3]``
(bpy must be installed; about a minute on two idle cores).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="aurora-bench-user-")

import bpy  # noqa: E402

sys.path.insert(0, str(REPO / "scripts"))
import build_extension  # noqa: E402

RESULTS = REPO / "bench" / "results" / "sky_cost.json"


def install():
    zip_path = build_extension.build(Path(tempfile.mkdtemp(prefix="aurora-bench-dist-")))
    assert bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True
    ) == {"FINISHED"}
    return importlib.import_module("bl_ext.user_default.aurora_borealis.aurora_addon.sky")


def timed_render(scene, path: Path) -> float:
    scene.render.filepath = str(path)
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="480x270", help="WIDTHxHEIGHT (default 480x270)")
    parser.add_argument("--samples", type=int, default=16, help="Cycles samples (default 16)")
    parser.add_argument("--repeats", type=int, default=3, help="renders per configuration (default 3)")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))
    sky = install()
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    assert bpy.ops.aurora.add(preset="folded_curtain", quality="PREVIEW") == {"FINISHED"}
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.cycles.samples = args.samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.render.image_settings.file_format = "PNG"
    folder = Path(tempfile.mkdtemp(prefix="aurora-sky-cost-"))
    timed_render(scene, folder / "warmup.png")  # kernels and the grid load, paid once

    build_start = time.perf_counter()
    sky.build_sky(scene)  # timed rebuild (catalogue, apparent places, colours, mesh, world)
    build_seconds = time.perf_counter() - build_start
    night_world = scene.world
    stars = next(o for o in scene.objects if o.get(sky.SKY_TAG) == "stars")
    # Aurora only: a uniform night-sky background (no stars, no node sky).
    plain_world = bpy.data.worlds.new("Plain Night")
    if plain_world.node_tree is None:  # 4.5: node trees are opt-in
        plain_world.use_nodes = True
    background = plain_world.node_tree.nodes["Background"]
    gain = importlib.import_module("bl_ext.user_default.aurora_borealis.aurora_addon.scene_build").exposure_gain(scene)
    background.inputs["Strength"].default_value = night_world["aurora_sky_luminance"] * gain
    configurations = {
        "aurora_only": (plain_world, True),
        "with_star_sky": (night_world, False),
        "node_sky_without_stars": (night_world, True),
    }
    times: dict[str, list[float]] = {name: [] for name in configurations}
    # Round-robin, so the load of a shared machine drifts into every configuration alike.
    for repeat in range(args.repeats):
        for name, (world, hide_stars) in configurations.items():
            scene.world = world
            stars.hide_render = hide_stars
            times[name].append(timed_render(scene, folder / f"{name}_{repeat}.png"))
    aurora_only, with_stars, sky_only = (times[name] for name in configurations)

    result = {
        "benchmark": "sky_cost",
        "size": [width, height],
        "samples": args.samples,
        "repeats": args.repeats,
        "star_count": int(stars["aurora_star_count"]),
        "sky_build_seconds": round(build_seconds, 3),
        "aurora_only_seconds": [round(t, 3) for t in aurora_only],
        "with_star_sky_seconds": [round(t, 3) for t in with_stars],
        "node_sky_without_stars_seconds": [round(t, 3) for t in sky_only],
        "ratio_median": round(statistics.median(with_stars) / statistics.median(aurora_only), 3),
        "ratio_node_sky_only_median": round(statistics.median(sky_only) / statistics.median(aurora_only), 3),
        "blender": bpy.app.version_string,
        "machine": f"{platform.machine()} {os.cpu_count()} cpus",
        "note": "timings on a shared machine; compare the ratio, not the seconds",
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    tmp.replace(RESULTS)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
