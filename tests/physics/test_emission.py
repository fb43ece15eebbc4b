# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.emission: yields, quenching, calibration against GLOW, hot path."""

import doctest

import numpy as np
import pytest

from physics import emission
from physics.atmosphere import MASS_N2, MASS_O, MASS_O2, atmosphere_at
from physics.constants import ELECTRON_VOLT
from physics.emission import (
    DEFAULT_MODEL,
    emission_model,
    line_photon_rates,
    line_yields,
    radiative_fraction_O1D,
    radiative_fraction_O1S,
)

# Fang et al. (2010) Table 1 (physics.md §1.1), used here only as a test-side deposition
# profile to check the line ratios the production efficiencies were calibrated for.
_P_FANG2010 = np.array([
    [1.24616E+0, 1.45903E+0, -2.42269E-1, 5.95459E-2],
    [2.23976E+0, -4.22918E-7, 1.36458E-2, 2.53332E-3],
    [1.41754E+0, 1.44597E-1, 1.70433E-2, 6.39717E-4],
    [2.48775E-1, -1.50890E-1, 6.30894E-9, 1.23707E-3],
    [-4.65119E-1, -1.05081E-1, -8.95701E-2, 1.22450E-2],
    [3.86019E-1, 1.75430E-3, -7.42960E-4, 4.60881E-4],
    [-6.45454E-1, 8.49555E-4, -4.28581E-2, -2.99302E-3],
    [9.48930E-1, 1.97385E-1, -2.50660E-3, -2.06938E-3],
])


def _fang2010_profile(z, energy_kev):
    n_n2, n_o2, n_o, t = atmosphere_at(z)
    rho = n_n2 * MASS_N2 + n_o2 * MASS_O2 + n_o * MASS_O
    mbar = rho / (n_n2 + n_o2 + n_o)
    g = 9.80665 * (6371e3 / (6371e3 + z)) ** 2
    h = 1.380649e-23 * t / (mbar * g)
    c = np.exp((_P_FANG2010 * np.log(energy_kev) ** np.arange(4)).sum(axis=1))
    y = 2.0 / energy_kev * (rho * 1e-3 * h * 100.0 / 6e-6) ** 0.7
    f = c[0] * y ** c[1] * np.exp(-c[2] * y ** c[3]) + c[4] * y ** c[5] * np.exp(-c[6] * y ** c[7])
    q = f / h
    return q / q.sum()


def test_doctests():
    assert doctest.testmod(emission).failed == 0


def test_prompt_blue_yield():
    # 1 W = 1/(35 eV) ion pairs/s, 0.0155 photons each (physics.md §2.2)
    r = line_photon_rates(np.array([150e3]), np.array([1.0]))
    assert r[0, 0] == pytest.approx(0.0155 / (35 * ELECTRON_VOLT), rel=1e-12)


def test_quenching_bands_physics_md_3_3():
    # O(1S): 50 % quenched near 86 km, 92-93 % radiative at 100 km... with USSA76 the
    # total loss includes A(297.2); the 557.7 fraction is A5577/(A_total + q).
    a_ratio = emission.A_5577 / (emission.A_5577 + emission.A_2972)
    f1s = radiative_fraction_O1S(np.array([90e3, 100e3, 110e3])) / a_ratio
    assert 0.55 < f1s[0] < 0.75 and 0.85 < f1s[1] < 0.95 and f1s[2] > 0.95
    # O(1D): >90 % quenched below ~190-210 km, mostly radiative by ~300 km.
    a1d = emission.A_6300 / (emission.A_6300 + emission.A_6364)
    f1d = radiative_fraction_O1D(np.array([180e3, 300e3, 400e3])) / a1d
    assert f1d[0] < 0.1 and 0.5 < f1d[1] and f1d[2] > 0.8


@pytest.mark.parametrize(
    "energy_kev, ratio_green, ratio_red",
    # GLOW monoenergetic F10.7=70 (physics.md §2.1): 5577/4278 and 6300/4278, with bands
    [(1.0, (4.0, 7.3), (2.5, 8.0)), (2.0, (4.0, 7.0), (0.8, 2.5)), (5.0, (4.0, 6.5), (0.2, 0.5)),
     (10.0, (3.6, 6.0), (0.05, 0.2))],
)
def test_column_ratios_few_kev(energy_kev, ratio_green, ratio_red):
    z = np.arange(90e3, 400e3, 250.0)
    q = _fang2010_profile(z, energy_kev)
    col = (q[:, None] * line_photon_rates(z, np.ones_like(z))).sum(axis=0)
    assert ratio_green[0] < col[1] / col[0] < ratio_green[1]
    assert ratio_red[0] < col[2] / col[0] < ratio_red[1]


def test_red_sits_high_green_low():
    z = np.arange(90e3, 400e3, 250.0)
    for e in (2.0, 5.0, 10.0):
        ver = _fang2010_profile(z, e)[:, None] * line_yields(z)
        z_green, z_red = z[np.argmax(ver[:, 1])], z[np.argmax(ver[:, 2])]
        assert z_red > 195e3, (e, z_red)
        assert z_green < 160e3
    # 5 keV: GLOW 557.7 peak 114.5 km (±3 km test band of physics.md §1.2)
    ver5 = _fang2010_profile(z, 5.0)[:, None] * line_yields(z)
    assert abs(z[np.argmax(ver5[:, 1])] - 114.5e3) < 3e3


def test_table_matches_exact_yields():
    z = np.random.default_rng(0).uniform(90e3, 400e3, 20000)
    exact = line_yields(z) / emission.ENERGY_PER_ION_PAIR
    approx = line_photon_rates(z, np.ones_like(z))
    np.testing.assert_allclose(approx, exact, rtol=1e-3)


def test_outside_table_nan_inf_zero():
    z = np.array([0.0, 89.9e3, 400.1e3, 1e7, np.nan, np.inf, -np.inf, 90e3, 400e3])
    r = line_photon_rates(z, np.ones_like(z))
    assert np.isfinite(r).all()
    assert (r[:7] == 0).all()
    assert (r[7:, 0] > 0).all()


def test_bad_power_and_shapes():
    with pytest.raises(ValueError, match="power_w"):
        line_photon_rates(np.array([100e3]), np.array([-1.0]))
    with pytest.raises(ValueError, match="power_w"):
        line_photon_rates(np.array([100e3]), np.array([np.nan]))
    with pytest.raises(ValueError, match="same length"):
        line_photon_rates(np.array([100e3, 1.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="step_m"):
        emission_model(step_m=0.0)


def test_empty_and_linear_in_power():
    assert line_photon_rates(np.empty(0), np.empty(0)).shape == (0, 3)
    z = np.array([100e3, 200e3])
    np.testing.assert_allclose(line_photon_rates(z, 3 * np.ones(2)), 3 * line_photon_rates(z, np.ones(2)))


def test_model_range():
    assert DEFAULT_MODEL.altitude_range_m == (90e3, 400e3)
    assert DEFAULT_MODEL.atmosphere == "USSA 1976"
