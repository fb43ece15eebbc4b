# SPDX-License-Identifier: GPL-3.0-or-later
"""What numpy's primitives cost per element on one core: the floor under a pure-numpy bake.

Usage: ``python bench/numpy_floor.py`` (``make bench``; a few seconds). Times, best of several
runs, a float64 multiply, a float64 -> int64 cast, 64 random bits
(``Generator(SFC64).bit_generator.random_raw``), a gather (``np.take`` from a 4096-entry
table), and the two scatter-adds a voxelizer can use (``np.add.at`` and ``np.bincount`` with
weights, float32 values into a pool of 2^22 cells, random addresses), in ns per element.
The trilinear (cloud-in-cell) deposit adds every point to 8 voxel corners for each of 3
lines, 24 scatters per point, so the faster scatter alone sets a floor on the deposit's cost
per point whatever the rest of the code does; ``bench/speed.py`` measures what the bake
actually spends. Records ``bench/results/numpy_floor.json``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from results import machine, record  # noqa: E402

N = 1 << 18  # elements per call: one deposit batch's order of size
POOL = 1 << 22  # cells of the scatter target
SCATTERS_PER_POINT = 8 * 3  # trilinear corners x lines


def best_ns(fn, n: int, repeat: int = 15) -> float:
    fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e9 * min(times) / n


def main() -> int:
    context = machine()
    rng = np.random.default_rng(0)
    a, b = rng.random(N), rng.random(N)
    out = np.empty(N)
    bits = np.random.Generator(np.random.SFC64(1)).bit_generator
    table = rng.random(4096)
    index = rng.integers(0, 4096, N)
    cells = rng.integers(0, POOL, N)
    values = rng.random(N).astype(np.float32)
    pool = np.zeros(POOL, np.float32)
    costs = {
        "multiply_f64": best_ns(lambda: np.multiply(a, b, out=out), N),
        "cast_f64_to_i64": best_ns(lambda: a.astype(np.int64), N),
        "random_raw_64bit": best_ns(lambda: bits.random_raw(N), N),
        "gather_take": best_ns(lambda: np.take(table, index), N),
        "scatter_add_at_f32": best_ns(lambda: np.add.at(pool, cells, values), N),
        "scatter_bincount_f32": best_ns(lambda: np.bincount(cells, values, minlength=POOL), N),
    }
    scatter = min(costs["scatter_add_at_f32"], costs["scatter_bincount_f32"])
    floor_ns = SCATTERS_PER_POINT * scatter
    print(f"numpy {np.__version__}, one thread, {N} elements per call (best of 15)")
    for name, ns in costs.items():
        print(f"{name:24s} {ns:8.2f} ns/element")
    print(
        f"trilinear deposit floor: {SCATTERS_PER_POINT} scatters x {scatter:.2f} ns = {floor_ns:.0f} ns per point "
        f"({1e3 / floor_ns:.1f} M points/s at most, deposit alone)"
    )
    record(
        "numpy_floor",
        {
            "elements": N,
            "ns_per_element": {k: round(v, 3) for k, v in costs.items()},
            "scatters_per_point": SCATTERS_PER_POINT,
            "trilinear_floor_ns_per_point": round(floor_ns, 1),
            "trilinear_floor_points_per_s": round(1e9 / floor_ns),
        },
        context=context,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
