# SPDX-License-Identifier: GPL-3.0-or-later
"""Speed and accuracy of the light model (issue 4): altitude profiles, calibration against GLOW.

Usage: ``python bench/light.py [--repeat 200] [--no-calibration]``. Prints

1. the time of one :func:`physics.brightness.line_profiles` call (q, three VERs, columns,
   peaks) for a Maxwellian and a monoenergetic spectrum on a 1000-level grid (target < 5 ms),
   and its parts (ionization, yields);
2. speed against error: time and column-brightness / peak-altitude error against a 10 m
   reference grid, for 100 to 10 000 levels over 70-500 km;
3. the calibration table: our columns, ratios and peaks for Maxwellian E0 = 0.5-10 keV at
   1 erg cm⁻² s⁻¹ on NRLMSIS 2.1 low / medium beside GLOW F10.7 = 70 / 150
   (GLOW runs: :cite:`Solomon1988`, tools/data/glow_reference.csv).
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

from results import machine, record  # noqa: E402

from physics.atmosphere import atmosphere  # noqa: E402
from physics.brightness import line_profiles  # noqa: E402
from physics.chemistry import line_yields  # noqa: E402
from physics.spectra import Maxwellian, Monoenergetic  # noqa: E402
from tools.glow_reference import cases  # noqa: E402

# GLOW runs (:cite:`Solomon1988`, tools/data/glow_reference.csv), Maxwellian: (I4278, I5577, I6300, z5577, z6300) at F10.7 = 70 / 150
GLOW = {
    c.energy_kev: tuple(k.column_r + k.peak_km[1:] for k in cases("maxwellian") if k.energy_kev == c.energy_kev)
    for c in cases("maxwellian", 70)
}


def _time(fn, repeat):
    fn()  # warm (table read, caches)
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(t)), 1e3 * float(np.min(t))


def speed(repeat: int) -> dict:
    table = atmosphere("NRLMSIS 2.1 medium")
    z = np.linspace(70e3, 500e3, 1000)
    print("line_profiles on 1000 levels (70-500 km), NRLMSIS 2.1 medium, one core")
    print(f"{'case':34s} {'median ms':>10s} {'min ms':>8s}")
    figures = {}
    for name, s in (("Maxwellian E0 = 2 keV", Maxwellian(2.0)), ("mono E = 10 keV", Monoenergetic(10.0))):
        med, low = _time(lambda: line_profiles(z, s, 1.0, table), repeat)  # noqa: B023  (timed here, in the loop)
        print(f"{name:34s} {med:10.3f} {low:8.3f}")
        figures[name] = {"median_ms": round(med, 4), "min_ms": round(low, 4)}
    med, low = _time(lambda: Maxwellian(2.0).ionization_rate(z, 1.0, table), repeat)
    print(f"{'  of which ionization (Fang 2008)':34s} {med:10.3f} {low:8.3f}")
    med, low = _time(lambda: line_yields(z, table), repeat)
    print(f"{'  of which line yields':34s} {med:10.3f} {low:8.3f}")
    print()
    return {"levels": 1000, "line_profiles": figures}


def speed_vs_error(repeat: int) -> None:
    table = atmosphere("NRLMSIS 2.1 medium")
    s = Maxwellian(2.0)
    ref = line_profiles(np.arange(70e3, 500e3 + 1.0, 10.0), s, 1.0, table)
    print("speed against error (Maxwellian E0 = 2 keV), reference: 10 m grid")
    print(f"{'levels':>7s} {'step m':>8s} {'ms':>7s} {'max |dI|/I':>11s} {'max |dz_peak| m':>16s}")
    for n in (100, 300, 1000, 3000, 10000):
        z = np.linspace(70e3, 500e3, n)
        ms, _ = _time(lambda: line_profiles(z, s, 1.0, table), max(5, repeat // 10))  # noqa: B023  (called at once)
        p = line_profiles(z, s, 1.0, table)
        err = np.max(np.abs(p.column_rayleigh / ref.column_rayleigh - 1))
        dz = np.max(np.abs(p.peak_altitude_m - ref.peak_altitude_m))
        print(f"{n:7d} {z[1] - z[0]:8.1f} {ms:7.3f} {err:11.2e} {dz:16.0f}")
    print()


def calibration() -> None:
    z = np.arange(70e3, 500e3 + 1.0, 250.0)
    print(
        "calibration: Maxwellian, 1 erg cm^-2 s^-1; ours on NRLMSIS 2.1 low | GLOW F10.7=70 ; ours on medium | GLOW 150"
    )
    head = (
        f"{'E0':>5s} {'I4278 R':>15s} {'I5577 R':>17s} {'I6300 R':>17s} {'5577/4278':>15s} "
        f"{'6300/4278':>17s} {'z5577 km':>15s} {'z6300 km':>15s}"
    )
    for k, name in enumerate(("low", "medium")):
        print(f"-- NRLMSIS 2.1 {name} vs GLOW F10.7 = {(70, 150)[k]}")
        print(head)
        for e0, glow in GLOW.items():
            g = glow[k]
            p = line_profiles(z, Maxwellian(e0), 1.0, f"NRLMSIS 2.1 {name}")
            c, pk = p.column_rayleigh, p.peak_altitude_m / 1e3
            print(
                f"{e0:5.1f} {c[0]:7.0f}|{g[0]:<7.0f} {c[1]:8.0f}|{g[1]:<8.0f} {c[2]:8.0f}|{g[2]:<8.0f} "
                f"{c[1] / c[0]:7.2f}|{g[1] / g[0]:<7.2f} {c[2] / c[0]:8.3f}|{g[2] / g[0]:<8.3f} "
                f"{pk[1]:7.1f}|{g[3]:<7.1f} {pk[2]:7.1f}|{g[4]:<7.1f}"
            )
    print()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200, help="timed repetitions (median reported)")
    ap.add_argument("--no-calibration", action="store_true", help="skip the GLOW comparison table")
    args = ap.parse_args(argv)
    context = machine()
    record("light", speed(args.repeat), context=context)
    speed_vs_error(args.repeat)
    if not args.no_calibration:
        calibration()
    return 0


if __name__ == "__main__":
    sys.exit(main())
