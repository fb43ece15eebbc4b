# SPDX-License-Identifier: GPL-3.0-or-later
"""Cost of the light model inside a bake: deposition weighting and line emission vs the whole bake.

Bakes the preset once (timed end to end), then replays its chunks through the per-point light
stages alone: the spectrum's deposition weights (physics.deposition) and the line photon rates
(physics.emission). Prints each stage's seconds and its share of the bake, on one core.

Usage: ``python bench/weighting.py [--preset folded_curtain] [--repeat 5]`` (part of ``make bench``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from results import machine, record  # noqa: E402

from physics import bake, beams, params  # noqa: E402
from physics.emission import line_photon_rates  # noqa: E402
from physics.parallel import deposition_weights  # noqa: E402
from physics.resolve import resolve  # noqa: E402


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    context = machine()
    p = params.load_preset(args.preset)
    with tempfile.TemporaryDirectory() as folder:
        bake_s = best(lambda: bake.bake(p, Path(folder) / "a.vdb"), max(1, args.repeat // 2))
    chunks = list(beams.simulate(p))
    plan = resolve(p)
    offsets, weights = plan.beam_offsets(), plan.sheet_deposition()
    points = sum(len(c) for c in chunks)
    weight_s = best(lambda: [deposition_weights(c, offsets, weights) for c in chunks], args.repeat)
    rates_s = best(lambda: [line_photon_rates(c.altitude, c.power) for c in chunks], args.repeat)
    print(f"light model inside a bake, preset '{args.preset}', {points} points, one core (best of {args.repeat})")
    print(f"{'stage':28} {'seconds':>8} {'share of bake':>14}")
    print(f"{'whole bake':28} {bake_s:8.3f} {'100 %':>14}")
    print(f"{'deposition weighting':28} {weight_s:8.3f} {100 * weight_s / bake_s:12.1f} %")
    print(f"{'line photon rates':28} {rates_s:8.3f} {100 * rates_s / bake_s:12.1f} %")
    record(
        "weighting",
        {
            "preset": args.preset,
            "points": points,
            "bake_s": round(bake_s, 4),
            "deposition_weights_s": round(weight_s, 4),
            "line_photon_rates_s": round(rates_s, 4),
            "deposition_weights_share": round(weight_s / bake_s, 5),
            "line_photon_rates_share": round(rates_s / bake_s, 5),
        },
        context=context,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
