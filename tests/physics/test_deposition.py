# SPDX-License-Identifier: GPL-3.0-or-later
"""Fang 2010 / Fang 2008 deposition: golden values, peak altitudes, energy closure, hard cases, point weights."""

from __future__ import annotations

import numpy as np
import pytest

from physics import deposition
from physics.atmosphere import ATMOSPHERES, atmosphere

GRID = np.arange(90e3, 400e3, 100.0)
WIDE = np.arange(70e3, 500e3, 100.0)  # the shipped 70-500 km tables
TABLES = list(ATMOSPHERES)


def _closure(q):
    """∫ q Δε dz / Q for Q = 1 erg cm⁻² s⁻¹ on a 100 m grid."""
    return q.sum() * 100.0 * 100.0 * deposition.ENERGY_PER_ION_PAIR_KEV / deposition.KEV_PER_ERG


def test_golden_value_of_pyeppaurora_to_1e6():
    value = deposition.energy_dissipation_Fang2010(10.0, 1.0, 6.0e5, 5.0e-10)
    assert float(value) == pytest.approx(1.96516057e-7, rel=1e-6)


def test_fang2008_golden_value_of_pyeppaurora_to_1e6():
    # st-bender/pyeppaurora tests/test_ionization.py: fang2008 at E0 = 10 keV, H = 6e5 cm,
    # rho = 5e-10 g cm^-3, Q0 = 1 keV cm^-2 s^-1 -> 4.44256875e-07; pyeppaurora's y uses 1/1.65.
    value = deposition.energy_dissipation_Fang2008(10.0, 1.0, 6.0e5, 5.0e-10, y_exponent=1 / 1.65)
    assert float(value) == pytest.approx(4.44256875e-07, rel=1e-6)
    # with the paper's 0.606 (gemini3d) the value moves by < 0.1 %
    assert float(deposition.energy_dissipation_Fang2008(10.0, 1.0, 6.0e5, 5.0e-10)) == pytest.approx(
        4.44256875e-07, rel=1e-3
    )


def test_fang2008_table_matches_gemini3d_and_pyeppaurora():
    assert deposition.FANG2008_P.shape == (8, 4)
    assert deposition.FANG2008_P[0, 0] == 3.49979e-1 and deposition.FANG2008_P[7, 3] == -2.92752e-2
    np.testing.assert_allclose(deposition.fang2008_coefficients(1.0), np.exp(deposition.FANG2008_P[:, 0]))


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize("e0, glow_km", [(1, 120), (2, 111.5), (3, 109), (5, 104), (10, 99)])
def test_fang2008_peak_near_glow_maxwellian(table, e0, glow_km):
    # peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`) GLOW Maxwellian peaks (F10.7 70 and 150 alike), ±4 km: Fang 2008's
    # stated accuracy is 2 km plus GLOW's 1.5-2 km grid. At E0 = 0.5 keV Fang 2008 peaks at
    # 140-146 km against GLOW's 153 km; that case is left out.
    q = deposition.ionization_rate_Fang2008(WIDE, e0, 1.0, atmosphere(table))
    assert abs(WIDE[q.argmax()] / 1e3 - glow_km) <= 4.0


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize("e0", [0.5, 1.0, 2.0, 5.0, 10.0])
def test_fang2008_energy_closure(table, e0):
    q = deposition.ionization_rate_Fang2008(WIDE, e0, 1.0, atmosphere(table))
    assert 0.9 <= _closure(q) <= 1.05


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize(
    "energy, low, high", [(1, 146, 173), (2, 126, 140), (5, 109, 117.5), (10, 101, 110), (20, 95, 103)]
)
def test_peak_ionization_altitude_on_every_table(table, energy, low, high):
    # peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`): Fang 2010 on NRLMSIS (F10.7 70-200) and GLOW, ±3 km
    q = deposition.ionization_rate_Fang2010(WIDE, energy, 1.0, atmosphere(table))
    assert low <= WIDE[q.argmax()] / 1e3 <= high


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize("energy", [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0])
def test_energy_closure_1_to_100_kev(table, energy):
    # ∫ q Δε dz / Q in [0.9, 1.05] (issue 4; peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`): 0.94-1.01 for 1-100 keV) on
    # every table. The tables reach down to 70 km, 12.5 km under the 100 keV peak (82.5 km on
    # NRLMSIS), so the hardest beam deposits inside them (1.006-1.007; with the earlier 80 km
    # floor it was 0.897 on NRLMSIS).
    q = deposition.ionization_rate_Fang2010(WIDE, energy, 1.0, atmosphere(table))
    assert 0.9 <= _closure(q) <= 1.05


def test_coefficients_at_1_kev_match_the_table():
    expected = [3.47697, 9.39108, 4.12696, 1.28245, 0.62806, 1.47111, 0.52442, 2.58294]
    np.testing.assert_allclose(
        deposition.fang2010_coefficients(1.0), expected, atol=5e-6
    )  # the coefficients are quoted to 5 decimals


@pytest.mark.parametrize(
    "energy, low, high", [(1, 146, 173), (2, 126, 140), (5, 109, 117.5), (10, 101, 110), (20, 95, 103)]
)
def test_peak_ionization_altitude_in_the_published_band(energy, low, high):
    # peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`): Fang 2010 on NRLMSIS and GLOW, ±3 km; here on USSA76.
    q = deposition.ionization_rate_Fang2010(GRID, energy, 1.0)
    assert low <= GRID[q.argmax()] / 1e3 <= high


@pytest.mark.parametrize("energy", [1.0, 3.0, 10.0, 30.0])
def test_energy_closure(energy):
    # ∫ q Δε dz / Q; 90 km floor of the table cuts the hardest beams, so 1-30 keV here.
    q = deposition.ionization_rate_Fang2010(GRID, energy, 1.0)
    deposited_erg = q.sum() * 100.0 * 100.0 * deposition.ENERGY_PER_ION_PAIR_KEV * 1.602176634e-16 / 1e-7
    assert 0.9 <= deposited_erg <= 1.05


RATES = [deposition.ionization_rate_Fang2010, deposition.ionization_rate_Fang2008]


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("energy", [0.05, 2000.0, np.nan, np.inf, -1.0])
def test_energy_outside_validity_is_a_clear_error(rate, energy):
    with pytest.raises(ValueError, match="energy_kev"):
        rate(GRID, energy, 1.0)


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("flux", [-1.0, np.nan, np.inf])
def test_bad_flux_is_a_clear_error(rate, flux):
    with pytest.raises(ValueError, match="energy_flux_erg"):
        rate(GRID, 5.0, flux)


@pytest.mark.parametrize("rate", RATES)
def test_outside_the_table_is_zero_never_nan_and_zero_flux_is_dark(rate):
    q = rate(np.array([10e3, 500e3, np.nan, np.inf, -np.inf]), 5.0, 1.0)
    assert np.all(q == 0)
    assert np.all(rate(GRID, 5.0, 0.0) == 0)
    # just outside the 70-500 km table: zero; on its floor a 100 keV beam still ionizes
    q = rate(np.array([69.9e3, 70e3, 500e3, 500.1e3]), 100.0, 1.0, atmosphere("NRLMSIS 2.1 low"))
    assert q[0] == 0 and q[3] == 0 and q[1] > 0 and np.isfinite(q).all()


@pytest.mark.parametrize("energy", [0.1, 1000.0])
def test_validity_edges_are_finite(energy):
    for rate in RATES:
        q = rate(WIDE, energy, 1.0, atmosphere("NRLMSIS 2.1 medium"))
        assert np.isfinite(q).all() and q.max() > 0


def test_point_weights_keep_power_and_follow_the_profile():
    weights = deposition.DepositionWeights.build(10.0, 100e3, 250e3)
    uniform = np.random.default_rng(3).uniform(100e3, 250e3, 200_000)
    w = weights(uniform)
    assert w.mean() == pytest.approx(1.0, rel=0.02)
    histogram, edges = np.histogram(uniform, bins=150, weights=w)
    assert 100 <= edges[histogram.argmax()] / 1e3 <= 110
    assert np.all(weights(np.array([50e3, 300e3, np.nan])) == 0)
    with pytest.raises(ValueError):
        deposition.DepositionWeights.build(10.0, 250e3, 100e3)


def test_point_weights_for_a_spectrum():
    from physics.spectra import Maxwellian, Monoenergetic

    mono = deposition.DepositionWeights.for_spectrum(Monoenergetic(10.0), 100e3, 250e3)
    np.testing.assert_allclose(mono.table, deposition.DepositionWeights.build(10.0, 100e3, 250e3).table, rtol=1e-12)
    maxw = deposition.DepositionWeights.for_spectrum(Maxwellian(2.0), 90e3, 250e3, 100.0, atmosphere("NRLMSIS 2.1 low"))
    z = 90e3 + 100.0 * np.arange(maxw.table.size)
    assert (
        106e3 <= z[maxw.table.argmax()] <= 114e3
    )  # Fang 2008 peak, peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`) GLOW 111.5 km
    assert maxw.table.mean() == pytest.approx(1.0, rel=0.01)
    with pytest.raises(ValueError, match="step_m"):
        deposition.DepositionWeights.for_spectrum(Maxwellian(2.0), 90e3, 250e3, 0.0)
