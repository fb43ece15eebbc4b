# SPDX-License-Identifier: GPL-3.0-or-later
"""Preview latency: how long a preview-quality re-bake of a preset takes after a change.

The add-on's live preview re-bakes the edited aurora at preview quality
(:func:`physics.quality.at_quality`) after a 0.15 s debounce and swaps the grids in; this times
the bake (simulate, light, voxelize, write) on one core, the part that is not Blender's.

The preview pools start points closer than half a preview voxel along each layer
(``beams.pool_spacing_voxels``, :data:`physics.quality.PREVIEW_POOL_SPACING_VOXELS`); the row
``PREVIEW_EVERY_POINT`` times the same preview from every start point, and the error columns say
what the pooling costs: the relative L2 difference of the images (``physics.lineofsight``, no
render noise, the ``make render`` camera at ``--width`` px, splatted on a lattice of one pixel
footprint) of the pooled and the unpooled
preview (the same beam stream), beside the unpooled preview's own beam noise (two streams) and its
difference from the final bake (what a preview gives up anyway: 4x voxels, no spread).

Usage: ``python bench/preview.py [--preset folded_curtain] [--repeat 5] [--width 240]`` (part of
``make bench``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results import machine, record  # noqa: E402

from physics import bake, params, quality  # noqa: E402

DEBOUNCE_S = 0.15  # aurora_addon.preview.DEBOUNCE_S (bpy module: not imported here)
UNPOOLED = "PREVIEW_EVERY_POINT"


def settings(base, name: str):
    """The parameters a row bakes: a quality, or the preview from every start point."""
    if name == UNPOOLED:
        return params.with_overrides(quality.at_quality(base, "PREVIEW"), {"beams.pool_spacing_voxels": None})
    return quality.at_quality(base, name)


def image_errors(base, width: int) -> dict[str, float]:
    """Relative L2 image differences (module notes) at the ``make render`` camera, ``width`` px."""
    import numpy as np
    from voxel_error import CAMERA_M, LENS_MM, PITCH_DEG, SENSOR_MM, beam_noise, rgb_weights, with_stream

    from physics.camera import nearest_emission_distance_m, pixel_angle_rad
    from physics.lineofsight import camera_basis, splat_image_rayleigh

    # One splat lattice point per pixel footprint at the nearest emission (the previews' voxels
    # are two footprints): the same lattice and blur for every image compared.
    footprint = nearest_emission_distance_m(base, CAMERA_M) * pixel_angle_rad(LENS_MM, SENSOR_MM, width)
    forward, up = camera_basis(PITCH_DEG)

    def image(p, stream):
        with with_stream(stream):
            grids, _ = bake.bake_grids(p)
        per_line = splat_image_rayleigh(
            grids,
            CAMERA_M,
            width,
            round(width * 9 / 16),
            LENS_MM,
            SENSOR_MM,
            forward,
            up,
            lattice_m=footprint,
            blur_m=0.6 * footprint,
        )
        return per_line @ rgb_weights()

    def rel(a, b):
        return float(np.linalg.norm(a - b) / np.linalg.norm(b))

    unpooled = [image(settings(base, UNPOOLED), stream) for stream in (0, 1)]
    pooled = image(settings(base, "PREVIEW"), 0)
    final = image(base, 0)
    return {
        "pooling_vs_every_point": rel(pooled, unpooled[0]),
        "every_point_beam_noise": beam_noise(unpooled),
        "every_point_vs_final": rel(unpooled[0], final),
        "pooled_vs_final": rel(pooled, final),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--width", type=int, default=240, help="image width of the error columns")
    args = parser.parse_args(argv)
    context = machine()
    base = params.load_preset(args.preset)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for name in (*quality.QUALITIES, UNPOOLED):
            p = settings(base, name)
            seconds, stats = [], None
            for run in range(args.repeat):
                changed = params.with_overrides(p, {"seed": p.seed + run})  # a new bake each time
                start = time.perf_counter()
                stats = bake.bake(changed, Path(folder) / f"{name}_{run}.vdb")
                seconds.append(time.perf_counter() - start)
            rows.append((name, p.grid.voxel_size_m, stats["points"], statistics.median(seconds), min(seconds)))
    errors = image_errors(base, args.width)
    print(f"preview latency, preset '{args.preset}', {args.repeat} bakes each (median / best), one core")
    print(f"{'quality':19} {'voxel m':>8} {'points':>10} {'median s':>9} {'best s':>7} {'+debounce s':>12}")
    for name, voxel, points, median, best in rows:
        print(f"{name:19} {voxel:8.0f} {points:10d} {median:9.3f} {best:7.3f} {median + DEBOUNCE_S:12.3f}")
    print(
        f"image differences at {args.width} px (relative L2): " + ", ".join(f"{k} {v:.2%}" for k, v in errors.items())
    )
    record(
        "preview",
        {
            "preset": args.preset,
            "repeat": args.repeat,
            "debounce_s": DEBOUNCE_S,
            "pool_spacing_voxels": quality.PREVIEW_POOL_SPACING_VOXELS,
            "image_width_px": args.width,
            "image_errors": {k: round(v, 5) for k, v in errors.items()},
            "qualities": {
                name: {"voxel_m": voxel, "points": points, "median_s": round(median, 4), "best_s": round(best, 4)}
                for name, voxel, points, median, best in rows
            },
        },
        context=context,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
