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
    # a span that holds only a trace of a soft spectrum's ionization (8e-21 of it in 85-92 km) is
    # still normalised over the span, however small the total (mean 0.986: the grid's 71 nodes)
    trace = deposition.DepositionWeights.for_spectrum(Maxwellian(0.3), 85e3, 92e3)
    assert 0 < trace.table.sum() and trace.table.mean() == pytest.approx(7e3 / 7.1e3, rel=1e-9)
    with pytest.raises(ValueError, match="step_m"):
        deposition.DepositionWeights.for_spectrum(Maxwellian(2.0), 90e3, 250e3, 0.0)


@pytest.mark.parametrize("table", ["NRLMSIS 2.1 medium", "NRLMSIS 2.1 high"])
def test_scale_height_is_the_tables_hydrostatic_pressure_scale_height(table):
    # NRLMSIS is in hydrostatic (diffusive) equilibrium with inverse-square gravity, so the
    # pressure scale height -p/(dp/dz) of its own N2 + O2 + O (p = n k T) is kT/(m g(z)).
    # Measured: 1.002-1.007 from 180 to 480 km (He and H are left out of the table; the rest
    # is the central difference across the 1 km nodes; below 180 km the temperature gradient
    # makes that difference coarse). Gravity ~ 1/r^3 would give 0.98 at 180 km, 0.93 at 480 km.
    tab = atmosphere(table)
    z = np.arange(180e3, 481e3, 20e3)
    height, rho = deposition.scale_height(z, tab)

    def pressure(zz):
        n_n2, n_o2, n_o, t = deposition.atmosphere_at(zz, tab)
        return (n_n2 + n_o2 + n_o) * t

    hydrostatic = -pressure(z) * 1e3 / (pressure(z + 500.0) - pressure(z - 500.0))
    np.testing.assert_allclose(height / hydrostatic, 1.0, atol=0.01)
    assert (rho > 0).all()
    # float32 altitudes (Blender's arrays) are computed in float64.
    z32 = z.astype(np.float32)
    np.testing.assert_array_equal(
        deposition.scale_height(z32, tab)[0], deposition.scale_height(z32.astype(float), tab)[0]
    )


def test_ionization_rate_is_the_dissipation_law_on_the_tables_column():
    # q(z) = f(y, E) Q / H / 35 eV with H in cm and rho in g cm^-3 (Fang 2010 eq. 1-4 units).
    tab = atmosphere("NRLMSIS 2.1 low")
    z = np.array([95e3, 110e3, 150e3])
    height, rho = deposition.scale_height(z, tab)
    expected = deposition.energy_dissipation_Fang2010(10.0, 2.0 * deposition.KEV_PER_ERG, height * 1e2, rho * 1e-3)
    q = deposition.ionization_rate_Fang2010(z, 10.0, 2.0, tab)
    np.testing.assert_allclose(q * deposition.ENERGY_PER_ION_PAIR_KEV, expected, rtol=1e-12)


@pytest.mark.parametrize("coefficients", [deposition.fang2010_coefficients, deposition.fang2008_coefficients])
def test_coefficients_of_many_energies_are_each_energys(coefficients):
    energies = np.array([[0.5, 3.0], [10.0, 100.0]])
    many = coefficients(energies)
    assert many.shape == (2, 2, 8)
    for idx in np.ndindex(energies.shape):
        np.testing.assert_allclose(many[idx], coefficients(energies[idx]), rtol=1e-14)


def test_deposition_profile_integrates_to_one_on_any_grid():
    for z, energy in [
        (np.arange(300e3, 400e3, 100.0), 10.0),  # the far tail: raw integral 7e4
        (np.arange(95e3, 97e3, 100.0), 5.0),  # below the peak: raw integral 3e-6 < 1
        (np.array([110e3, 110.5e3]), 3.0),  # two nodes
    ]:
        p = deposition.deposition_profile(z, energy, atmosphere("NRLMSIS 2.1 medium"))
        assert p.sum() * (z[1] - z[0]) == pytest.approx(1.0, rel=1e-12)
    assert np.isfinite(deposition.deposition_profile(np.array([110e3]), 3.0)).all()
    # Nothing deposited inside the grid (outside the table): all zero, not NaN.
    assert (deposition.deposition_profile(np.arange(600e3, 610e3, 100.0), 10.0) == 0).all()
    # The profile is that table's: NRLMSIS high is denser at 300 km than low, so the tail is stronger.
    z = np.arange(90e3, 400e3, 100.0)
    lo = deposition.deposition_profile(z, 1.0, atmosphere("NRLMSIS 2.1 low"))
    hi = deposition.deposition_profile(z, 1.0, atmosphere("NRLMSIS 2.1 high"))
    assert hi[z >= 200e3].sum() > 1.5 * lo[z >= 200e3].sum()


@pytest.mark.parametrize("make", ["build", "for_spectrum"])
def test_point_weights_cover_the_whole_span_and_only_it(make):
    from physics.spectra import Monoenergetic

    bottom, top = 95e3, 251.07e3  # a span that is not a whole number of 100 m steps
    tab = atmosphere("NRLMSIS 2.1 high")
    if make == "build":
        w = deposition.DepositionWeights.build(10.0, bottom, top, 100.0, tab)
    else:
        w = deposition.DepositionWeights.for_spectrum(Monoenergetic(10.0), bottom, top, 100.0, tab)
    assert (w.bottom_m, w.top_m, w.step_m) == (bottom, top, 100.0)
    # Points at the bottom and the top of the span get their weight; just outside, none.
    inside = w(np.array([bottom, bottom + 40.0, top - 40.0, top]))
    assert (inside > 0).all()
    assert (w(np.array([bottom - 60.0, top + 150.0, -np.inf, np.inf])) == 0).all()
    # Weights are that table's deposition profile, scaled to mean 1 over the span.
    grid = bottom + 100.0 * np.arange(w.table.size)
    np.testing.assert_allclose(w.table, deposition.deposition_profile(grid, 10.0, tab) * (top - bottom), rtol=1e-9)
    # float32 altitudes pick the same nodes as their float64 values.
    z32 = np.random.default_rng(1).uniform(bottom, top, 50_000).astype(np.float32)
    np.testing.assert_array_equal(w(z32), w(z32.astype(np.float64)))


@pytest.mark.parametrize("make", ["build", "for_spectrum"])
def test_point_weights_span_and_step_checks(make):
    from physics.spectra import Monoenergetic

    def weights(bottom, top, step=100.0):
        if make == "build":
            return deposition.DepositionWeights.build(10.0, bottom, top, step)
        return deposition.DepositionWeights.for_spectrum(Monoenergetic(10.0), bottom, top, step)

    for bottom, top in [(100e3, 100e3), (250e3, 100e3), (100e3, np.inf), (np.nan, 100e3), (-np.inf, 100e3)]:
        with pytest.raises(ValueError, match=r"^deposition span \[.*\] m must be finite with top > bottom$"):
            weights(bottom, top)
    assert weights(100e3, 101e3, 0.5).table.size == 2001  # a fine step is valid
    # Mean weight 1 however faint the span's deposition (raw integral 3e-6 here), and all
    # zero (not NaN) where nothing is deposited (above the table).
    np.testing.assert_allclose(weights(95e3, 97e3).table.mean() * 21 / 20, 1.0, rtol=1e-12)  # 21 nodes, 20 steps
    assert (weights(600e3, 610e3).table == 0).all()
