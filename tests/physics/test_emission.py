# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.emission: yields, quenching, calibration against GLOW, hot path."""

import numpy as np
import pytest

from physics import emission
from physics.atmosphere import USSA76, atmosphere
from physics.constants import ELECTRON_VOLT
from physics.emission import (
    DEFAULT_MODEL,
    emission_model,
    ionization_fractions,
    line_photon_rates,
    line_yields,
    loss_rates,
    production_O1D,
    production_O1S,
    radiative_fraction_O1D,
    radiative_fraction_O1S,
)

ACTIVITY = ["NRLMSIS 2.1 low", "NRLMSIS 2.1 medium", "NRLMSIS 2.1 high"]


def test_prompt_blue_yield():
    # 1 W = 1/(35 eV) ion pairs/s; 427.8 = YIELD_4278_N2 photons per N2 ionization (GLOW, :cite:`Solomon1988`)
    z = np.array([150e3])
    r = line_photon_rates(z, np.array([1.0]))
    f_n2 = ionization_fractions(z)[0, 0]
    assert r[0, 0] == pytest.approx(emission.YIELD_4278_N2 * f_n2 / (35 * ELECTRON_VOLT), rel=1e-6)
    np.testing.assert_allclose(ionization_fractions(np.array([100e3, 300e3])).sum(-1), 1.0)


def test_productions_follow_composition():
    # O(1S): below ~110 km O2 takes the N2(A) energy instead of O, so production falls
    # downwards (the O2+ recombination source, which needs no O, keeps ~half of it at 90 km);
    # O(1D) production grows with the O share of ionization.
    z = np.arange(90e3, 300e3, 5e3)
    p1s = production_O1S(z)
    assert np.all(np.diff(p1s[:5]) > 0) and p1s[0] < 0.6 * p1s[4] and p1s.max() < 0.2
    assert np.all(np.diff(production_O1D(z)) > 0)
    assert np.all(production_O1S(np.array([50e3, np.nan])) == 0)


@pytest.mark.parametrize("table", ACTIVITY[:2])
def test_quenching_bands_physics_md_3_3(table):
    # GLOW's rates (:cite:`Solomon1988`) on NRLMSIS 2.1 (F10.7 = 70 / 150, GLOW rates): O(1S) radiative fraction
    # 0.65-0.69 / 0.81-0.83 / 0.92-0.93 / 0.98 at 90 / 95 / 100 / 110 km (±0.03 here: our
    # A(297.2) and O quenching); O(1D) 10 % radiative at 189-208 km, 90 % at 294-382 km.
    z = np.array([90e3, 95e3, 100e3, 110e3])
    loss_1s, _ = loss_rates(z, table)
    f1s = (emission.A_5577 + emission.A_2972) / loss_1s
    np.testing.assert_allclose(f1s, [0.67, 0.82, 0.925, 0.98], atol=0.035)
    _, loss_1d = loss_rates(np.array([185e3, 212e3, 290e3, 390e3]), table)
    f1d = (emission.A_6300 + emission.A_6364) / loss_1d
    assert f1d[0] < 0.1 < f1d[1] and f1d[2] < 0.9 < f1d[3]


@pytest.mark.parametrize("table", ACTIVITY)
def test_red_is_quenched_at_180_km_and_free_at_400_km(table):
    # issue 4: radiative fraction of O(1D) < 0.1 at 180 km and > 0.9 at 400 km, every activity.
    # With A(1D) = 0.0093 s^-1 (GITM, FLIP; GLOW's rates: :cite:`Solomon1988`) it is 0.041-0.067 at 180 km and
    # 0.906 / 0.971 / 0.996 at 400 km on high / medium / low. The high-activity margin is thin
    # and rests on A: GLOW's 0.0077 s^-1 gives 0.889 there (see emission.A_6300).
    _, loss_1d = loss_rates(np.array([180e3, 400e3]), table)
    f1d = (emission.A_6300 + emission.A_6364) / loss_1d
    assert f1d[0] < 0.1
    assert f1d[1] > 0.9
    # red = 630.0 nm only: the 636.4 nm share is left out
    np.testing.assert_allclose(
        radiative_fraction_O1D(np.array([180e3, 400e3]), table),
        f1d * emission.A_6300 / (emission.A_6300 + emission.A_6364),
    )
    assert radiative_fraction_O1S(np.array([110e3]), table)[0] > 0.9


def test_table_matches_exact_yields():
    z = np.random.default_rng(0).uniform(70e3, 500e3, 20000)
    exact = line_yields(z) / emission.ENERGY_PER_ION_PAIR
    approx = line_photon_rates(z, np.ones_like(z))
    # The default model tabulates the yields every 100 m and interpolates linearly: the error
    # goes as the step squared (1e-4 measured at 100 m, 1e-6 at 10 m, 8e-3 at 1 km).
    np.testing.assert_allclose(approx, exact, rtol=2e-4)


def test_outside_table_nan_inf_zero():
    z = np.array([0.0, 69.9e3, 500.1e3, 1e7, np.nan, np.inf, -np.inf, 70e3, 500e3])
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


def test_model_range_and_other_tables():
    assert DEFAULT_MODEL.altitude_range_m == (70e3, 500e3)
    assert DEFAULT_MODEL.atmosphere == "NRLMSIS 2.1 medium"
    m = emission_model(USSA76, step_m=1000.0)
    assert m.altitude_range_m == (90e3, 400e3) and m.atmosphere == "USSA 1976"
    assert emission_model("NRLMSIS 2.1 low", 500.0).atmosphere == "NRLMSIS 2.1 low"
    with pytest.raises(ValueError, match="atmosphere"):
        emission_model("MSIS 3000")
    np.testing.assert_allclose(
        line_yields(np.array([120e3]), atmosphere("NRLMSIS 2.1 medium")), line_yields(np.array([120e3]))
    )
