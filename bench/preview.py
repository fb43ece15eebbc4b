# SPDX-License-Identifier: GPL-3.0-or-later
"""Preview latency: how long a preview-quality re-bake of a preset takes after a change.

The add-on's live preview re-bakes the edited aurora at preview quality
(:func:`physics.quality.at_quality`) after a 0.15 s debounce and swaps the grids in; this times
the bake (simulate, light, voxelize, write) on one core, the part that is not Blender's.

Usage: ``python bench/preview.py [--preset folded_curtain] [--repeat 5]`` (part of ``make bench``).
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    context = machine()
    base = params.load_preset(args.preset)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for name in quality.QUALITIES:
            p = quality.at_quality(base, name)
            seconds, stats = [], None
            for run in range(args.repeat):
                changed = params.with_overrides(p, {"seed": p.seed + run})  # a new bake each time
                start = time.perf_counter()
                stats = bake.bake(changed, Path(folder) / f"{name}_{run}.vdb")
                seconds.append(time.perf_counter() - start)
            rows.append((name, p.grid.voxel_size_m, stats["points"], statistics.median(seconds), min(seconds)))
    print(f"preview latency, preset '{args.preset}', {args.repeat} bakes each (median / best), one core")
    print(f"{'quality':8} {'voxel m':>8} {'points':>10} {'median s':>9} {'best s':>7} {'+debounce s':>12}")
    for name, voxel, points, median, best in rows:
        print(f"{name:8} {voxel:8.0f} {points:10d} {median:9.3f} {best:7.3f} {median + DEBOUNCE_S:12.3f}")
    record(
        "preview",
        {
            "preset": args.preset,
            "repeat": args.repeat,
            "debounce_s": DEBOUNCE_S,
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
