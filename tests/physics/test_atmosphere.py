# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.atmosphere: the USSA76 table and its log-linear interpolation."""

import numpy as np
import pytest

from physics.atmosphere import USSA76, atmosphere_at, mass_density


def test_nodes_reproduce_table():
    n_n2, n_o2, n_o, _ = atmosphere_at(USSA76.altitude_m)
    np.testing.assert_allclose(n_n2, USSA76.n_n2, rtol=1e-12)
    np.testing.assert_allclose(n_o2, USSA76.n_o2, rtol=1e-12)
    np.testing.assert_allclose(n_o, USSA76.n_o, rtol=1e-12)
    # USSA 1976 Table VIII: :cite:`NASA1976`: N2 at 100 km = 9.210e12 cm^-3
    assert atmosphere_at(np.array([100e3]))[0][0] == pytest.approx(9.210e18, rel=1e-9)


def test_log_linear_between_nodes():
    # Midpoint of 100-110 km is the geometric mean of the nodes.
    n_n2 = atmosphere_at(np.array([105e3]))[0][0]
    assert n_n2 == pytest.approx(np.sqrt(9.210e18 * 1.641e18), rel=1e-9)


def test_temperature_and_density_monotone():
    z = np.linspace(90e3, 400e3, 500)
    n_n2, n_o2, n_o, t = atmosphere_at(z)
    assert np.all(np.diff(n_n2) < 0) and np.all(np.diff(n_o2) < 0)
    assert np.all(np.diff(t) > 0)
    # O overtakes N2 between 150 and 200 km (USSA 1976 Table VIII: :cite:`NASA1976`)
    cross = z[np.argmax(n_o > n_n2)]
    assert 150e3 < cross < 200e3
    rho = mass_density(np.array([100e3]))[0]
    assert 4e-7 < rho < 7e-7  # USSA76: 5.60e-7 kg m^-3


def test_outside_and_nonfinite_are_nan():
    z = np.array([-1.0, 89e3, 401e3, np.nan, np.inf, -np.inf])
    for arr in atmosphere_at(z):
        assert np.isnan(arr).all()


def test_n_dimensional_and_empty():
    z = np.full((2, 3, 1), 120e3)
    out = atmosphere_at(z)
    assert all(a.shape == (2, 3, 1) for a in out)
    assert all(a.shape == (0,) for a in atmosphere_at(np.empty(0)))
