# SPDX-License-Identifier: GPL-3.0-or-later
"""Speed of the beam engine on one core: vectorised simulate vs the per-point baseline.

Usage: ``python bench/speed.py [--preset folded_curtain] [--no-baseline] [--per-point 1,4,16]``
(``make bench``). Prints a table: implementation, beams, points, seconds, points/s, MB peak,
for simulate alone and simulate + emission + voxelize ("end to end", no file write), then
the grid statistics of both implementations and their relative differences.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from beams_baseline import simulate_baseline  # noqa: E402
from physics.beams import count_beams, plan, simulate  # noqa: E402
from physics.params import load_preset, with_overrides  # noqa: E402


def _grid_chain(params):
    """(consume(chunk), stats()) feeding chunks through emission + voxelize like physics.bake."""
    from physics.deposition import DepositionWeights
    from physics.emission import line_photon_rates
    from physics.voxels import SparseGrids

    _, plans = plan(params)
    sp = plans[0]
    sheet = params.sheets[0]
    dep = DepositionWeights.build(sp.energy_kev, 1e3 * sheet.bottom_km, 1e3 * sheet.top_km)
    grids = SparseGrids(params.grid.voxel_size_m)
    acc = {"w": 0.0, "wh": 0.0, "whh": 0.0, "power": 0.0, "wy": 0.0}

    def consume(c):
        rates = line_photon_rates(c.altitude, c.power * dep(c.altitude))
        grids.add(c.position, rates)
        w = rates[:, 1]
        acc["w"] += w.sum()
        acc["wh"] += (w * c.altitude).sum()
        acc["whh"] += (w * c.altitude**2).sum()
        acc["wy"] += (w * c.position[:, 1]).sum()
        acc["power"] += c.power.sum()

    def stats():
        mean = acc["wh"] / acc["w"]
        return {
            "photons_5577": float(grids.total_photons()[1]),
            "photons_6300": float(grids.total_photons()[2]),
            "active_voxels": int(grids.active_voxel_count()),
            "mean_alt_5577_km": mean / 1e3,
            "sd_alt_5577_km": np.sqrt(acc["whh"] / acc["w"] - mean**2) / 1e3,
            "mean_y_5577_km": acc["wy"] / acc["w"] / 1e3,
            "power_W": acc["power"],
        }

    return consume, stats


def run(name, params, impl, chain, trace):
    if trace:
        tracemalloc.start()
    consume, stats = _grid_chain(params) if chain else (None, None)
    n = 0
    t0 = time.perf_counter()
    for c in impl(params):
        n += len(c)
        if consume:
            consume(c)
    sec = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 1e6 if trace else float("nan")
    if trace:
        tracemalloc.stop()
    row = (name, count_beams(params), n, sec, n / sec, peak)
    print(f"{row[0]:34s} {row[1]:>9d} {row[2]:>11d} {row[3]:>9.3f} {row[4] / 1e6:>9.2f}M {row[5]:>9.1f}")
    return row, (stats() if stats else None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="folded_curtain")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--per-point", default="1,4,16", help="beams.per_point values for the memory scan")
    args = ap.parse_args(argv)
    params = load_preset(args.preset)
    print(f"preset {args.preset}, numpy {np.__version__}, one thread")
    print(f"{'run':34s} {'beams':>9s} {'points':>11s} {'seconds':>9s} {'points/s':>10s} {'MB peak':>9s}")
    simulate(params)  # import warm-up
    sum(len(c) for c in simulate(params))
    row_v, _ = run("simulate (vectorised)", params, simulate, False, False)
    row_ve, st_v = run("simulate+emission+voxelize", params, simulate, True, False)
    for k in [int(x) for x in args.per_point.split(",") if x]:
        p = with_overrides(params, {"beams.per_point": k})
        run(f"simulate, per_point={k} (traced)", p, simulate, False, True)
    if args.no_baseline:
        return 0
    row_b, _ = run("baseline simulate (per point)", params, simulate_baseline, False, False)
    row_be, st_b = run("baseline simulate+emission+voxelize", params, simulate_baseline, True, False)
    print(f"\nspeed-up, simulate: {row_b[3] / row_v[3]:.1f}x; end to end: {row_be[3] / row_ve[3]:.1f}x")
    print("\nThe two walks use different random streams, so their grids agree statistically: between seeds")
    print("either implementation's 5577 photons move by ~1.5 % (the beam bottoms, where 557.7 nm peaks, set it).")
    print(f"\n{'grid statistic':24s} {'vectorised':>14s} {'baseline':>14s} {'rel. diff':>10s}")
    for key in st_v:
        a, b = st_v[key], st_b[key]
        print(f"{key:24s} {a:>14.6g} {b:>14.6g} {abs(a - b) / max(abs(b), 1e-300):>10.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
