# SPDX-License-Identifier: GPL-3.0-or-later
"""Fang 2010 deposition: golden value, peak altitudes, energy closure, hard cases, point weights."""

from __future__ import annotations

import numpy as np
import pytest

from physics import deposition

GRID = np.arange(90e3, 400e3, 100.0)


def test_golden_value_of_pyeppaurora_to_1e6():
    value = deposition.energy_dissipation_Fang2010(10.0, 1.0, 6.0e5, 5.0e-10)
    assert float(value) == pytest.approx(1.96516057e-7, rel=1e-6)


def test_coefficients_at_1_kev_match_the_table():
    expected = [3.47697, 9.39108, 4.12696, 1.28245, 0.62806, 1.47111, 0.52442, 2.58294]
    np.testing.assert_allclose(deposition.fang2010_coefficients(1.0), expected, atol=5e-6)  # physics.md quotes 5 decimals


@pytest.mark.parametrize("energy, low, high", [(1, 146, 173), (2, 126, 140), (5, 109, 117.5), (10, 101, 110),
                                               (20, 95, 103)])
def test_peak_ionization_altitude_in_the_published_band(energy, low, high):
    # physics.md §1.2: Fang 2010 on NRLMSIS and GLOW, ±3 km; here on USSA76.
    q = deposition.ionization_rate_Fang2010(GRID, energy, 1.0)
    assert low <= GRID[q.argmax()] / 1e3 <= high


@pytest.mark.parametrize("energy", [1.0, 3.0, 10.0, 30.0])
def test_energy_closure(energy):
    # ∫ q Δε dz / Q; 90 km floor of the table cuts the hardest beams, so 1-30 keV here.
    q = deposition.ionization_rate_Fang2010(GRID, energy, 1.0)
    deposited_erg = q.sum() * 100.0 * 100.0 * deposition.ENERGY_PER_ION_PAIR_KEV * 1.602176634e-16 / 1e-7
    assert 0.9 <= deposited_erg <= 1.05


@pytest.mark.parametrize("energy", [0.05, 2000.0, np.nan, np.inf])
def test_energy_outside_validity_is_a_clear_error(energy):
    with pytest.raises(ValueError, match="energy_kev"):
        deposition.ionization_rate_Fang2010(GRID, energy, 1.0)


@pytest.mark.parametrize("flux", [-1.0, np.nan])
def test_bad_flux_is_a_clear_error(flux):
    with pytest.raises(ValueError, match="energy_flux_erg"):
        deposition.ionization_rate_Fang2010(GRID, 5.0, flux)


def test_outside_the_table_is_zero_never_nan_and_zero_flux_is_dark():
    q = deposition.ionization_rate_Fang2010(np.array([10e3, 500e3, np.nan]), 5.0, 1.0)
    assert np.all(q == 0)
    assert np.all(deposition.ionization_rate_Fang2010(GRID, 5.0, 0.0) == 0)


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
