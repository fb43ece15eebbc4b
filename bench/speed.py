# SPDX-License-Identifier: GPL-3.0-or-later
"""Speed of the product's bake: ``physics.bake.bake_grids`` with the preset's own settings.

Usage: ``python bench/speed.py [--preset folded_curtain] [--repeat 3] [--no-baseline]``
(``make bench``). Times the very call the add-on's bake makes (:func:`physics.bake.bake_grids`:
the sheets' spectrum weighting, the line emission, the excited-state spread, every time sample
of the preset, the trilinear deposit), without the .vdb write, on one worker (one core: its
stages) and on the default workers (every core, what the add-on uses). Then the
beam walk alone (:func:`physics.beams.simulate`) against the seed's walk written one point at
a time (``bench/beams_baseline.py``), which is what vectorising the walk bought.
Records ``bench/results/speed.json``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from beams_baseline import simulate_baseline  # noqa: E402
from results import machine, record  # noqa: E402

from physics import motion  # noqa: E402
from physics.bake import bake_grids  # noqa: E402
from physics.beams import simulate  # noqa: E402
from physics.parallel import default_workers  # noqa: E402
from physics.params import load_preset  # noqa: E402


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _walk_seconds(impl, params) -> tuple[float, int]:
    start = time.perf_counter()
    points = sum(len(c) for c in impl(params))
    return time.perf_counter() - start, points


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="folded_curtain")
    ap.add_argument("--repeat", type=int, default=3, help="timed bakes (the fastest is reported)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the per-point walk (slow)")
    args = ap.parse_args(argv)
    context = machine()  # the load before this benchmark adds its own
    params = load_preset(args.preset)
    sheets = params.sheets
    settings = {
        "preset": args.preset,
        "spectra": sorted({s.spectrum for s in sheets}),
        "spread": bool(params.grid.spread),
        "time_samples": motion.time_samples(params),
        "voxel_size_m": params.grid.voxel_size_m,
        "deposit": "trilinear",
    }
    print(
        f"preset {args.preset}: spectra {settings['spectra']}, spread {settings['spread']}, "
        f"{settings['time_samples']} time sample(s), {settings['voxel_size_m']:.0f} m voxels, "
        f"numpy {np.__version__}, one thread"
    )
    bake_grids(params, workers=1)  # warm-up: imports, atmosphere and spread tables
    runs = []
    for _ in range(max(1, args.repeat)):
        start = time.perf_counter()
        grids, info = bake_grids(params, workers=1)
        runs.append((time.perf_counter() - start, info))
    total, info = min(runs, key=lambda r: r[0])
    workers = default_workers()
    parallel_s = min(_timed(lambda: bake_grids(params)) for _ in range(max(1, args.repeat)))
    stages = {k: round(v, 4) for k, v in info["seconds"].items() if k != "write" and isinstance(v, float)}
    figures = {
        "settings": settings,
        "beams": info["beams"],
        "points": info["points"],
        "active_voxels": int(grids.active_voxel_count()),
        "bake_grids_s": round(total, 4),
        "stages_s": stages,
        "points_per_s": round(info["points"] / total),
        "repeat": len(runs),
        "default_workers": workers,
        "bake_grids_default_workers_s": round(parallel_s, 4),
    }
    print(f"\n{'bake_grids (best of ' + str(len(runs)) + ')':28s} {'seconds':>8s} {'M points/s':>11s}")
    print(f"{'whole':28s} {total:8.3f} {info['points'] / total / 1e6:11.2f}")
    for key, sec in stages.items():
        print(f"{'  ' + key:28s} {sec:8.3f} {info['points'] / sec / 1e6 if sec else float('inf'):11.2f}")
    print(f"{info['beams']} beams, {info['points']} emission points, {figures['active_voxels']} active voxels")
    print(f"on the default {workers} workers: {parallel_s:.3f} s")
    if not args.no_baseline:
        walk_s, points = min(_walk_seconds(simulate, params) for _ in range(max(1, args.repeat)))
        base_s, base_points = _walk_seconds(simulate_baseline, params)
        figures["walk"] = {
            "simulate_s": round(walk_s, 4),
            "simulate_points_per_s": round(points / walk_s),
            "baseline_s": round(base_s, 4),
            "baseline_points_per_s": round(base_points / base_s),
            "speedup": round((base_s / base_points) / (walk_s / points), 1),
        }
        w = figures["walk"]
        print(
            f"\nbeam walk alone: vectorised {w['simulate_s']:.3f} s ({w['simulate_points_per_s'] / 1e6:.1f} M "
            f"points/s), per-point seed baseline {w['baseline_s']:.3f} s "
            f"({w['baseline_points_per_s'] / 1e6:.2f} M points/s): {w['speedup']}x per point"
        )
    record("speed", figures, context=context)
    return 0


if __name__ == "__main__":
    sys.exit(main())
