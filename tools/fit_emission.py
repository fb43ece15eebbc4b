# SPDX-License-Identifier: GPL-3.0-or-later
"""Fit the line chemistry's five calibrated efficiencies to GLOW, and validate them on data the fit never saw (dev-only).

Usage: ``python tools/fit_emission.py``. Prints

1. the constants of :data:`physics.chemistry.CALIBRATED` as this fit makes them (to the
   precision the code carries them: :data:`SIGNIFICANT` digits) and the fit's rms error;
2. held-out validation: leave-one-out over energies (each E₀ fitted without both of its
   columns) and across activity (fitted on one F10.7, predicting the other);
3. the cases no fit sees: GLOW's monoenergetic columns and ratios, the peak altitudes, and a
   third activity level (F10.7 = 200, Ap = 30, from GLOW runs made by ``tools/glow_runs.py``).

The model (:mod:`physics.chemistry`) is affine in the efficiencies
:class:`~physics.chemistry.Efficiencies`, so one ``line_profiles`` call per efficiency and
case gives every column any efficiencies make. The fit is least squares in ln I on the twelve
Maxwellian columns of ``tools/data/glow_reference.csv`` (E₀ = 0.5-10 keV, 1 erg cm⁻² s⁻¹,
F10.7 = 70 / 150 against our NRLMSIS 2.1 low / medium tables, Fang 2008, 70-500 km on a
250 m grid):

-   427.8 nm: :data:`~physics.chemistry.YIELD_4278_N2` alone (a scale: geometric mean ratio);
-   557.7 nm: :data:`~physics.chemistry.N2A_PER_ION_PAIR` and
    :data:`~physics.chemistry.O1S_PER_O_IONIZATION` (Gauss-Newton; the O₂⁺ recombination term
    is a sourced rate and stays fixed);
-   630.0 nm: :data:`~physics.chemistry.O1D_PER_ION_PAIR` =
    :data:`~physics.chemistry.O1D_PER_O_IONIZATION`, one common value (the 1 : 1 split is
    held so that secondary-electron impact on O keeps its share; a scale).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from physics.brightness import line_profiles  # noqa: E402
from physics.chemistry import CALIBRATED, Efficiencies  # noqa: E402
from tools.glow_reference import GlowCase, cases, glowpython_cases  # noqa: E402

GRID_M: np.ndarray = np.arange(70e3, 500e3 + 1.0, 250.0)
"""Altitude grid of every column, m (the shipped tables' span, as ``energy_flux_for_brightness``)."""

SIGNIFICANT: int = 3
"""Significant digits of each printed (and coded) efficiency."""

LINES = ("4278", "5577", "6300")


@dataclass(frozen=True)
class Basis:
    """Columns of cases as affine functions of the efficiencies: ``offset + eff @ slope``.

    ``offset`` (n, 3) in R: the light with every efficiency zero (the fixed O₂⁺ recombination
    source of 557.7 nm); ``slope`` (n, 5, 3) in R per unit of each efficiency; ``peak`` (n, 3)
    km at the calibrated efficiencies.
    """

    cases: tuple[GlowCase, ...]
    offset: np.ndarray
    slope: np.ndarray

    def columns(self, eff: Efficiencies) -> np.ndarray:
        """Column brightness (n, 3) in R that the efficiencies give."""
        return self.offset + np.einsum("k,nkl->nl", np.asarray(eff, dtype=float), self.slope)

    def subset(self, keep) -> Basis:
        keep = np.asarray(keep, dtype=bool)
        return Basis(tuple(c for c, k in zip(self.cases, keep) if k), self.offset[keep], self.slope[keep])

    def glow(self) -> np.ndarray:
        """GLOW's columns (n, 3) in R, NaN where not published."""
        return np.array([c.column_r for c in self.cases])


def basis(runs: list[GlowCase]) -> Basis:
    """Evaluate the model's columns for every run, once per efficiency (the model is affine)."""
    offset, slope = [], []
    for run in runs:
        spectrum = run.spectrum_model()
        zero = line_profiles(GRID_M, spectrum, 1.0, run.table, Efficiencies(0.0, 0.0, 0.0, 0.0, 0.0)).column_rayleigh
        unit = [
            line_profiles(GRID_M, spectrum, 1.0, run.table, Efficiencies(*np.eye(5)[k])).column_rayleigh - zero
            for k in range(5)
        ]
        offset.append(zero)
        slope.append(unit)
    return Basis(tuple(runs), np.array(offset), np.array(slope))


def fit(b: Basis) -> Efficiencies:
    """Least squares in ln I to GLOW's columns of the cases in ``b`` (unrounded)."""
    g = np.log(b.glow())
    # 427.8 nm: I = y s_y, so ln y is the mean of ln G - ln s_y
    y = float(np.exp(np.mean(g[:, 0] - np.log(b.slope[:, 0, 0]))))
    # 630.0 nm: I = d (s_d1 + s_d2) with the split held 1 : 1
    s_d = b.slope[:, 3, 2] + b.slope[:, 4, 2]
    d = float(np.exp(np.mean(g[:, 2] - np.log(s_d))))
    # 557.7 nm: I = c0 + a s_a + o s_o; start from the relative linear fit, then Gauss-Newton in ln I
    c0, s_a, s_o, target = b.offset[:, 1], b.slope[:, 1, 1], b.slope[:, 2, 1], np.exp(g[:, 1])
    design = np.stack([s_a, s_o], axis=1) / target[:, None]
    p = np.linalg.lstsq(design, (target - c0) / target, rcond=None)[0]
    for _ in range(50):
        model = c0 + design.dot(p) * target
        r = np.log(model) - g[:, 1]
        jac = np.stack([s_a, s_o], axis=1) / model[:, None]
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        p = p + step
        if np.max(np.abs(step)) < 1e-12:
            break
    return Efficiencies(y, float(p[0]), float(p[1]), d, d)


def rounded(eff: Efficiencies, digits: int = SIGNIFICANT) -> Efficiencies:
    """The efficiencies to ``digits`` significant digits, as printed and as coded."""
    return Efficiencies(*(float(f"{v:.{digits}g}") for v in eff))


def log_errors(b: Basis, eff: Efficiencies) -> np.ndarray:
    """ln(ours / GLOW) per case and line, (n, 3); NaN where GLOW gives no column."""
    return np.log(b.columns(eff)) - np.log(b.glow())


def rms(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x)))


def worst(x) -> float:
    """The entry of largest magnitude (NaN ignored)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x[np.argmax(np.abs(x))])


def leave_one_energy_out(b: Basis) -> np.ndarray:
    """ln(ours / GLOW) of each case when its energy (both activities) was left out of the fit."""
    energies = np.array([c.energy_kev for c in b.cases])
    out = np.full(b.offset.shape, np.nan)
    for e in np.unique(energies):
        held = energies == e
        eff = fit(b.subset(~held))
        out[held] = log_errors(b.subset(held), eff)
    return out


def across_activity(b: Basis) -> np.ndarray:
    """ln(ours / GLOW) of each case when fitted on the other activity's six columns only."""
    f107 = np.array([c.f107 for c in b.cases])
    out = np.full(b.offset.shape, np.nan)
    for f in np.unique(f107):
        held = f107 == f
        out[held] = log_errors(b.subset(held), fit(b.subset(~held)))
    return out


def _pct(x) -> str:
    return f"{100.0 * (np.exp(x) - 1.0):+6.1f}%"


def main() -> int:
    maxwellian = basis(cases("maxwellian"))
    eff = fit(maxwellian)
    coded = rounded(eff)
    err = log_errors(maxwellian, coded)
    names = ("YIELD_4278_N2", "N2A_PER_ION_PAIR", "O1S_PER_O_IONIZATION", "O1D_PER_ION_PAIR", "O1D_PER_O_IONIZATION")
    print(
        "fit: least squares in ln I to GLOW's 12 Maxwellian columns (GLOW runs: :cite:`Solomon1988`, tools/data/glow_reference.csv)"
    )
    for name, value, code in zip(names, eff, CALIBRATED):
        mark = "" if float(f"{value:.{SIGNIFICANT}g}") == code else f"   <- physics.chemistry has {code}"
        print(f"  {name:22s} = {value:.{SIGNIFICANT}g}{mark}")
    print("error of the printed constants, per line: rms of ln(ours / GLOW) (as %), worst ours / GLOW - 1")
    for k, line in enumerate(LINES):
        print(f"  {line}: rms {100 * rms(err[:, k]):4.1f} %   worst {_pct(worst(err[:, k]))}")
    print()
    loo, act = leave_one_energy_out(maxwellian), across_activity(maxwellian)
    print("held out (the fit never saw the case): ours / GLOW - 1")
    print(f"{'E0 keV':>7s} {'F10.7':>6s} | {'in-sample':^23s} | {'leave energy out':^23s} | {'other activity':^23s}")
    for i, c in enumerate(maxwellian.cases):
        row = " ".join(_pct(v) for v in err[i]), " ".join(_pct(v) for v in loo[i]), " ".join(_pct(v) for v in act[i])
        print(f"{c.energy_kev:7.1f} {c.f107:6d} | {row[0]} | {row[1]} | {row[2]}")
    print(
        "rms    "
        + "       | "
        + " | ".join(" ".join(f"{100 * rms(e[:, k]):6.1f}%" for k in range(3)) for e in (err, loo, act))
    )
    print()
    mono = basis(cases("mono"))
    columns = mono.columns(coded)
    print("never fitted: monoenergetic, ours / GLOW (columns; published two-digit ratios); 557.7 peak km")
    print(
        f"{'E keV':>6s} {'F10.7':>6s} {'I4278':>7s} {'I5577':>7s} {'5577/4278':>10s} {'6300/4278':>10s} "
        f"{'z5577 ours|GLOW':>16s}"
    )
    for i, c in enumerate(mono.cases):
        p = line_profiles(GRID_M, c.spectrum_model(), 1.0, c.table)
        ratio = columns[i, 1:] / columns[i, 0]
        print(
            f"{c.energy_kev:6.1f} {c.f107:6d} {columns[i, 0] / c.column_r[0]:7.3f} "
            f"{columns[i, 1] / c.column_r[1]:7.3f} {ratio[0] / c.ratios[0]:10.3f} {ratio[1] / c.ratios[1]:10.3f} "
            f"{p.peak_altitude_m[1] / 1e3:8.1f}|{c.peak_km[1]:<7.1f}"
        )
    print()
    print("never fitted: Maxwellian peak altitudes, ours | GLOW km")
    for c in maxwellian.cases:
        p = line_profiles(GRID_M, c.spectrum_model(), 1.0, c.table).peak_altitude_m / 1e3
        print(f"{c.energy_kev:6.1f} {c.f107:6d} " + " ".join(f"{o:6.1f}|{g:<6.1f}" for o, g in zip(p, c.peak_km)))
    print()
    print("never fitted: F10.7 = 200, Ap = 30 (NRLMSIS 2.1 high) against GLOW run here (tools/glow_runs.py)")
    print(f"{'E0 keV':>7s}  ours / GLOW - 1 (4278 5577 6300)   peaks ours|GLOW km")
    for c in glowpython_cases("maxwellian", 200):
        p = line_profiles(GRID_M, c.spectrum_model(), 1.0, c.table)
        ratio = np.log(p.column_rayleigh / np.array(c.column_r))
        print(
            f"{c.energy_kev:7.1f}  "
            + " ".join(_pct(v) for v in ratio)
            + "   "
            + " ".join(f"{o / 1e3:6.1f}|{g:<6.1f}" for o, g in zip(p.peak_altitude_m, c.peak_km))
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
