# SPDX-License-Identifier: GPL-3.0-or-later
"""The line chemistry's calibration: the code's efficiencies are what ``tools/fit_emission.py``
fits, and the fit holds on GLOW data it never saw.

The fit uses GLOW's twelve Maxwellian columns (``tools/data/glow_reference.csv``). Held out:
each energy in turn (leave-one-out), and each activity level (fitted on the other). Never
fitted: the monoenergetic columns and ratios, and every peak altitude. Tolerances come from
the sources, never from our results:

-   :func:`activity_spread`: per line, the rms over E₀ of ln(GLOW at F10.7 = 150 / GLOW at 70),
    how far GLOW's own columns move for one step of the one input we take from elsewhere (the
    neutral atmosphere: NRLMSIS 2.1 tables here, MSIS-00 in GLOW). Computed from the data file.
-   :data:`FANG2010_COLUMN` = 4 %: Fang 2010's stated accuracy of total ionization
    (:cite:`Fang2010`, :cite:`Fang2008`); the monoenergetic columns rest on Fang 2010, the fitted ones on Fang 2008.
-   Published ratios carry two significant digits: half a unit of the second digit.
-   Peaks: the range across models and solar activity of the peaks of Fang 2010 and GLOW
    (:cite:`Fang2010`, :cite:`Solomon1988`), ±3 km; GLOW's grid is 8-10 km above 200 km, so z(630.0) is good to ±10 km.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from physics import chemistry
from physics.brightness import line_profiles
from physics.chemistry import CALIBRATED, Efficiencies
from tools import fit_emission as fe
from tools.glow_reference import PEAK_BAND_MARGIN_KM, cases, glowpython_cases, mono_peak_band_km

FANG2010_COLUMN = 0.04
GLOW_GRID_ABOVE_200_KM = 10.0


@pytest.fixture(scope="module")
def maxwellian():
    return fe.basis(cases("maxwellian"))


@pytest.fixture(scope="module")
def mono():
    return fe.basis(cases("mono"))


def activity_spread() -> np.ndarray:
    """Per line: rms over E0 of ln(GLOW F10.7 = 150 / GLOW F10.7 = 70), Maxwellian columns."""
    low = {c.energy_kev: c.column_r for c in cases("maxwellian", 70)}
    high = {c.energy_kev: c.column_r for c in cases("maxwellian", 150)}
    ratio = np.log(np.array([high[e] for e in sorted(low)]) / np.array([low[e] for e in sorted(low)]))
    return np.sqrt(np.mean(ratio**2, axis=0))


def _half_digit(value: float) -> float:
    """Relative half unit of the second significant digit of a published two-digit number."""
    return 0.5 * 10.0 ** (math.floor(math.log10(value)) - 1) / value


def test_the_codes_efficiencies_are_the_fits(maxwellian):
    # what tools/fit_emission.py prints, to the SIGNIFICANT digits the code carries
    assert fe.rounded(fe.fit(maxwellian)) == CALIBRATED
    assert CALIBRATED == (
        chemistry.YIELD_4278_N2,
        chemistry.N2A_PER_ION_PAIR,
        chemistry.O1S_PER_O_IONIZATION,
        chemistry.O1D_PER_ION_PAIR,
        chemistry.O1D_PER_O_IONIZATION,
    )


def test_the_fit_recovers_efficiencies_that_made_the_data(maxwellian):
    # an independent check of the fitter: columns made by the model itself at chosen efficiencies
    # (not GLOW's) must give those efficiencies back, to the solver's precision
    truth = Efficiencies(0.03, 0.61, 0.09, 1.1, 1.1)
    made = fe.Basis(maxwellian.cases, maxwellian.offset, maxwellian.slope)
    columns = made.columns(truth)
    direct = np.array(
        [line_profiles(fe.GRID_M, c.spectrum_model(), 1.0, c.table, truth).column_rayleigh for c in maxwellian.cases]
    )
    np.testing.assert_allclose(columns, direct, rtol=1e-12)  # the model is affine in the efficiencies
    synthetic = fe.Basis(
        tuple(
            c.__class__(c.spectrum, c.energy_kev, c.f107, tuple(col), c.peak_km, c.ratios)
            for c, col in zip(maxwellian.cases, columns)
        ),
        maxwellian.offset,
        maxwellian.slope,
    )
    np.testing.assert_allclose(fe.fit(synthetic), truth, rtol=1e-9)


def test_docstring_quotes_the_fits_errors(maxwellian):
    # the Calibration section's figures are the tool's: in-sample and leave-one-energy-out rms
    err, loo = fe.log_errors(maxwellian, CALIBRATED), fe.leave_one_energy_out(maxwellian)
    quoted = re.search(
        r"rms of ln I\s+([\d.]+) / ([\d.]+) / ([\d.]+) %, held out\s+([\d.]+) / ([\d.]+) / ([\d.]+) %",
        chemistry.__doc__,
    )
    assert quoted, "the Calibration section must quote the fit's rms errors"
    expected = [f"{100 * fe.rms(e[:, k]):.1f}" for e in (err, loo) for k in range(3)]
    assert list(quoted.groups()) == expected


def test_held_out_energies_within_glows_own_activity_spread(maxwellian):
    # each E0 fitted without both of its columns: the rms error on the held-out columns stays
    # within the change GLOW itself shows for one activity step (4278 ~3 %, 5577 ~6 %, 6300 ~43 %)
    loo = fe.leave_one_energy_out(maxwellian)
    spread = activity_spread()
    for k in range(3):
        assert fe.rms(loo[:, k]) <= spread[k], (fe.LINES[k], fe.rms(loo[:, k]), spread[k])


@pytest.mark.parametrize(
    "line",
    [
        0,
        pytest.param(
            1,
            marks=pytest.mark.xfail(
                strict=True,
                reason=(
                    "fitted on one activity, the other's 557.7 nm columns come out at 6.0 % rms, no closer than GLOW's own "
                    "change between F10.7 = 70 and 150 (5.6 %): from NRLMSIS 2.1 low to medium our 557.7 column grows most at "
                    "soft energies (+13 % at 0.5 keV, +4 % at 10 keV) where GLOW's grows most at hard ones (+1 %, +8 %)"
                ),
            ),
        ),
        2,
    ],
)
def test_held_out_activity_within_glows_own_activity_spread(maxwellian, line):
    # fitted on F10.7 = 70 alone, predicting 150, and the other way round
    across = fe.across_activity(maxwellian)
    assert fe.rms(across[:, line]) <= activity_spread()[line]


@pytest.mark.parametrize("case", cases("mono"), ids=lambda c: f"{c.energy_kev:g}keV-F{c.f107}")
def test_never_fitted_mono_columns(case):
    # 427.8 and 557.7 nm columns of monoenergetic beams: Fang 2010's own 4 % plus two standard
    # deviations of GLOW's activity spread
    ours = line_profiles(fe.GRID_M, case.spectrum_model(), 1.0, case.table).column_rayleigh
    spread = activity_spread()
    for k in (0, 1):
        assert abs(math.log(ours[k] / case.column_r[k])) <= FANG2010_COLUMN + 2 * spread[k], (k, ours[k], case)
    # 630.0 nm: only the published two-digit ratio to 427.8 nm exists; its tolerance adds both
    # lines' spreads (the red line is the poorly modelled one: no thermal-electron excitation)
    red = ours[2] / ours[0]
    tol = FANG2010_COLUMN + 2 * (spread[0] + spread[2]) + _half_digit(case.ratios[1])
    assert abs(math.log(red / case.ratios[1])) <= tol, (red, case.ratios[1], tol)


@pytest.mark.parametrize("case", cases("mono"), ids=lambda c: f"{c.energy_kev:g}keV-F{c.f107}")
def test_never_fitted_mono_green_peak_in_the_models_band(case):
    z = line_profiles(fe.GRID_M, case.spectrum_model(), 1.0, case.table).peak_altitude_m[1] / 1e3
    lo, hi = mono_peak_band_km(case.energy_kev)
    assert lo <= z <= hi


_SOFT = pytest.mark.xfail(
    strict=True,
    reason=(
        "E0 = 0.5 keV: Fang 2008 puts this spectrum's ionization peak 13-14 km under GLOW's 153 km (139.5-140 km on "
        "NRLMSIS 2.1 low and on MSIS-00 at GLOW's date): a deposition-model difference the line chemistry inherits"
    ),
)


@pytest.mark.parametrize(
    "case",
    [pytest.param(c, marks=_SOFT) if c.energy_kev < 1 else c for c in cases("maxwellian")],
    ids=lambda c: f"{c.energy_kev:g}keV-F{c.f107}",
)
def test_never_fitted_maxwellian_blue_and_green_peaks(case):
    # GLOW gives 427.8 peaks at F10.7 = 70 only; the band is GLOW's value at both activities +-3 km
    peak = line_profiles(fe.GRID_M, case.spectrum_model(), 1.0, case.table).peak_altitude_m / 1e3
    same = [c for c in cases("maxwellian") if c.energy_kev == case.energy_kev]
    for k in (0, 1):
        glow = [c.peak_km[k] for c in same if np.isfinite(c.peak_km[k])]
        assert min(glow) - PEAK_BAND_MARGIN_KM <= peak[k] <= max(glow) + PEAK_BAND_MARGIN_KM, (k, peak[k], glow)


def test_never_fitted_red_peaks_in_glows_range(maxwellian):
    # 630.0 nm peaks of a broad layer: GLOW's range over every Maxwellian run, +-its 10 km grid
    glow = [c.peak_km[2] for c in maxwellian.cases]
    for c in maxwellian.cases:
        z = line_profiles(fe.GRID_M, c.spectrum_model(), 1.0, c.table).peak_altitude_m[2] / 1e3
        assert min(glow) - GLOW_GRID_ABOVE_200_KM <= z <= max(glow) + GLOW_GRID_ABOVE_200_KM, (c, z)


def build_scatter() -> np.ndarray:
    """Per line: the largest |ln(glowpython / reference run)| over the twelve Maxwellian runs both made
    on the same inputs: how far two builds of GLOW itself are apart (a source's own scatter)."""
    ours = {(c.energy_kev, c.f107): c.column_r for c in glowpython_cases("maxwellian") if c.f107 in (70, 150)}
    published = {(c.energy_kev, c.f107): c.column_r for c in cases("maxwellian")}
    assert set(ours) == set(published)
    return np.max(np.abs(np.log(np.array([ours[k] for k in published]) / np.array(list(published.values())))), axis=0)


@pytest.mark.parametrize(
    "line",
    [
        0,
        pytest.param(
            1,
            marks=pytest.mark.xfail(
                strict=True,
                reason=(
                    "at F10.7 = 200, Ap = 30 our 557.7 nm columns come out 16-19 % under GLOW's for E0 = 0.5-1 keV: from "
                    "NRLMSIS 2.1 medium to high they fall by 28 % at 0.5 keV and 8 % at 10 keV where GLOW's fall by 4 % and "
                    "17 %, the activity trend seen across F10.7 = 70 / 150"
                ),
            ),
        ),
        pytest.param(
            2,
            marks=pytest.mark.xfail(
                strict=True,
                reason=(
                    "at F10.7 = 200, Ap = 30 our 630.0 nm columns are 40-51 % over GLOW's at E0 = 0.5-1 keV and 48-77 % under at "
                    "5-10 keV, where GLOW's grow 1.5-2.2x from F10.7 = 150 (thermal-electron excitation of O(1D) in the hot "
                    "thermosphere, which the line chemistry does not model: physics.chemistry, Not modelled)"
                ),
            ),
        ),
    ],
)
def test_never_fitted_high_activity_columns(line):
    # F10.7 = 200, Ap = 30: our NRLMSIS 2.1 high table against GLOW on the same inputs. Tolerance:
    # the scatter between two builds of GLOW (glowpython against the reference runs, up to 6 %)
    # plus two standard deviations of GLOW's own activity spread
    tol = build_scatter()[line] + 2 * activity_spread()[line]
    for case in glowpython_cases("maxwellian", 200):
        ours = line_profiles(fe.GRID_M, case.spectrum_model(), 1.0, case.table).column_rayleigh[line]
        assert abs(math.log(ours / case.column_r[line])) <= tol, (case.energy_kev, ours, case.column_r[line], tol)


def test_never_fitted_high_activity_mono_green_peaks_in_the_models_band():
    # the band of the peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`) spans Fang 2010 up to F10.7 = 200, Ap = 30; GLOW's 557.7 peak
    # at that activity joins it
    for case in glowpython_cases("mono", 200):
        z = line_profiles(fe.GRID_M, case.spectrum_model(), 1.0, case.table).peak_altitude_m[1] / 1e3
        lo, hi = mono_peak_band_km(case.energy_kev)
        lo, hi = min(lo, case.peak_km[1] - PEAK_BAND_MARGIN_KM), max(hi, case.peak_km[1] + PEAK_BAND_MARGIN_KM)
        assert lo <= z <= hi, (case.energy_kev, z, lo, hi)
