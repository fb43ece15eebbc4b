# SPDX-License-Identifier: GPL-3.0-or-later
"""Every core: bake scaling over worker processes, bit-identity, and how fast a cancel lands.

For one preset (``--per-point`` beams per start point, so the bake is worth splitting) this
runs ``physics.bake.bake_grids`` with 1 and N workers and prints, per run, wall seconds, the
bake process's CPU seconds and each worker's CPU seconds. Wall-clock scaling needs an idle
machine; where other work shares the cores, the **CPU-time scaling** is the honest figure:
``CPU(1 worker) / max(worker CPU, parent CPU)`` with N workers, i.e. the speed-up an idle
machine with N cores would see (worker start-up, ~0.3 s once per session, left out). It then
checks that the grids are bit-identical, and times a cancel: ``bake`` with N workers is
cancelled at 30 % progress and the delay from the cancel flag to ``BakeCancelled`` is printed
(the modal operator's budget is 0.5 s).

Usage: ``python bench/parallel.py [--preset folded_curtain] [--per-point 4] [--workers 2]``
(``make bench``).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from physics import bake as physics_bake  # noqa: E402
from physics import parallel  # noqa: E402
from physics.params import load_preset, with_overrides  # noqa: E402


def digest(grids) -> str:
    h = hashlib.sha256()
    for origin, ver in grids.blocks():
        h.update(origin.tobytes())
        h.update(ver.tobytes())
    return h.hexdigest()[:16]


def timed(params, workers: int):
    wall0, cpu0 = time.perf_counter(), time.process_time()
    grids, info = physics_bake.bake_grids(params, workers=workers)
    return grids, info, time.perf_counter() - wall0, time.process_time() - cpu0


def cancel_delay(params, workers: int) -> tuple[float, float]:
    """Seconds from the cancel flag (set at 30 % progress) to BakeCancelled, and the progress then."""
    flag = threading.Event()
    when = [0.0, 0.0]

    def progress(fraction, message):
        if fraction >= 0.3 and not flag.is_set():
            when[0], when[1] = time.perf_counter(), fraction
            flag.set()

    with tempfile.TemporaryDirectory() as folder:
        try:
            physics_bake.bake(params, Path(folder) / "a.vdb", workers=workers, progress=progress, cancel=flag.is_set)
        except physics_bake.BakeCancelled:
            return time.perf_counter() - when[0], when[1]
    raise RuntimeError("the bake finished before it was cancelled")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--per-point", type=int, default=4)
    parser.add_argument("--workers", type=int, default=max(2, os.cpu_count() or 2))
    args = parser.parse_args(argv)
    params = with_overrides(load_preset(args.preset), {"beams.per_point": args.per_point})
    if os.getloadavg()[0] > 0.5 * (os.cpu_count() or 1) if hasattr(os, "getloadavg") else False:
        print(
            f"note: load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores: wall-clock times are "
            "inflated by other work; read the CPU-time scaling"
        )
    timed(params, args.workers)  # start the workers once (their start-up is not the bake's)
    rows = {}
    for workers in (1, args.workers):
        grids, info, wall, cpu = timed(params, workers)
        rows[workers] = (digest(grids), info, wall, cpu)
        worker_cpu = info["seconds"]["worker_cpu"]
        print(
            f"{args.preset}, {args.per_point} beams/point, {info['points']} points, {workers} worker(s): "
            f"wall {wall:.2f} s, bake process CPU {cpu:.2f} s, worker CPU "
            f"{', '.join(f'{c:.2f}' for c in worker_cpu)} s, {info['points'] / wall / 1e6:.2f} M points/s wall"
        )
    cpu_one = rows[1][3]
    n = args.workers
    critical = max(max(rows[n][1]["seconds"]["worker_cpu"]), rows[n][3])
    print(f"CPU-time scaling, {n} workers: {cpu_one / critical:.2f}x (wall-clock: {rows[1][2] / rows[n][2]:.2f}x)")
    print(f"bit-identical grids for 1 and {n} workers: {rows[1][0] == rows[n][0]} ({rows[1][0]})")
    delay, at = cancel_delay(params, n)
    print(f"cancel at {at:.0%} of a {n}-worker bake: BakeCancelled after {delay:.3f} s (budget 0.5 s)")
    parallel.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
