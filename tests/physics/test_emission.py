# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.emission: yields, quenching, calibration against GLOW, hot path."""

import numpy as np
import pytest

from physics import emission
from physics.atmosphere import USSA76, atmosphere
from physics.constants import ELECTRON_VOLT
from physics.emission import (
    CALIBRATED,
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


def test_every_function_reads_the_table_it_is_given(cut_table):
    # A table cut to 100-150 km is the same atmosphere there (its nodes are the full table's)
    # and no atmosphere elsewhere: every function must agree with the full table inside and
    # give "no light" outside (loss rates NaN: unknown), whatever the default table holds there.
    full = atmosphere("NRLMSIS 2.1 medium")
    cut = cut_table(full, 100, 150)
    z = np.array([[101.3e3, 120e3, 149.9e3], [90e3, 160e3, 300e3]])  # any shape S: (2, 3)
    inside = np.s_[0]
    for f in (ionization_fractions, production_O1S, production_O1D, radiative_fraction_O1S, radiative_fraction_O1D):
        got, ref = f(z, cut), f(z, full)
        assert got.shape == ref.shape and got.shape[:2] == (2, 3)
        np.testing.assert_allclose(got[inside], ref[inside], rtol=1e-12)
        assert (ref[1] > 0).all() and (got[1] == 0).all(), f.__name__
    for got, ref in zip(loss_rates(z, cut), loss_rates(z, full), strict=True):
        np.testing.assert_allclose(got[inside], ref[inside], rtol=1e-12)
        assert np.isnan(got[1]).all() and np.isfinite(ref[1]).all()
    y = line_yields(z, cut)
    assert y.shape == (2, 3, 3) and (y[1] == 0).all()
    np.testing.assert_allclose(y[inside], line_yields(z, full)[inside], rtol=1e-12)
    # Ionization shares: per point (the last axis), over N2, O2, O; the same as one by one.
    f = ionization_fractions(z, full)
    np.testing.assert_allclose(f.sum(-1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(f[1, 2], ionization_fractions(np.array([300e3]), full)[0], rtol=1e-12)


def test_radiative_fractions_stay_below_their_branching_ratio():
    # Quenching only removes atoms: the 557.7 (630.0) share of O(1S) (O(1D)) is at most
    # A_line / sum(A) (557.7 vs 297.2 nm; 630.0 vs 636.4 nm), reached where collisions stop.
    z = np.arange(80e3, 500e3, 10e3)
    cap_1s = emission.A_5577 / (emission.A_5577 + emission.A_2972)
    cap_1d = emission.A_6300 / (emission.A_6300 + emission.A_6364)
    f1s, f1d = radiative_fraction_O1S(z), radiative_fraction_O1D(z)
    assert (f1s <= cap_1s).all() and f1s[-1] == pytest.approx(cap_1s, rel=1e-3)
    assert (f1d <= cap_1d).all() and f1d[-1] == pytest.approx(cap_1d, rel=0.02)
    assert f1s[0] < 0.8 * cap_1s and f1d[10] < 0.2 * cap_1d  # 80 km, 180 km: quenched


def test_line_yields_scale_with_the_efficiencies_given():
    # 427.8 is prompt: photons per ion pair are the N2 efficiency times the N2 share, so a
    # fit trying twice the efficiency must see twice the blue and the same green and red.
    z = np.array([100e3, 200e3])
    y = line_yields(z)
    y2 = line_yields(z, efficiencies=CALIBRATED._replace(yield_4278_n2=2 * CALIBRATED.yield_4278_n2))
    np.testing.assert_allclose(y2[:, 0], 2 * y[:, 0], rtol=1e-12)
    np.testing.assert_allclose(y2[:, 1:], y[:, 1:], rtol=1e-12)


def test_emission_model_tabulates_the_table_it_is_given():
    # Built here, not imported: DEFAULT_MODEL is made at import and would not see a change.
    high = atmosphere("NRLMSIS 2.1 high")
    m = emission_model(high, step_m=250.0)
    nodes = 70e3 + 250.0 * np.arange(1721)
    assert m.altitude_range_m == (70e3, 500e3) and m.photons_per_joule.shape == (1721, 3)
    exact = line_yields(nodes, high) / emission.ENERGY_PER_ION_PAIR
    # At the nodes (the top one included) the lookup is the table itself...
    np.testing.assert_allclose(line_photon_rates(nodes, np.ones(nodes.size), m), exact, rtol=1e-12)
    # ...between them linear interpolation, within the step's error (250 m: ~6e-4, as step^2).
    mid = nodes[:-1] + 125.0
    np.testing.assert_allclose(
        line_photon_rates(mid, np.ones(mid.size), m), line_yields(mid, high) / emission.ENERGY_PER_ION_PAIR, rtol=1.5e-3
    )
    for a in (m.photons_per_joule, m.base, m.slope):
        assert not a.flags.writeable
    # The documented default is the grid of the bake's model. Only the grid: DEFAULT_MODEL's
    # values were computed at import, so comparing them would be a snapshot of the code.
    d = emission_model()
    assert (d.altitude0_m, d.step_m, d.atmosphere, d.photons_per_joule.shape) == (
        DEFAULT_MODEL.altitude0_m,
        DEFAULT_MODEL.step_m,
        DEFAULT_MODEL.atmosphere,
        DEFAULT_MODEL.photons_per_joule.shape,
    )


def test_emission_model_step_range_is_0_to_10_km(cut_table):
    cut = cut_table(atmosphere("NRLMSIS 2.1 medium"), 100, 110)
    assert emission_model(cut, step_m=0.5).photons_per_joule.shape == (20001, 3)
    assert emission_model(cut, step_m=10_000.0).photons_per_joule.shape == (2, 3)
    for bad in (0.0, -1.0, 10_000.5, np.nan, np.inf):
        with pytest.raises(ValueError, match=r"step_m = .* must be in \(0, 10000\] m"):
            emission_model(cut, step_m=bad)


def test_photon_rates_input_forms():
    z = np.array([101.37e3, 250.11e3, 480.9e3])
    p = np.array([0.0, 0.5, 2.0])  # zero and fractional watts are valid powers
    r = line_photon_rates(z, p)
    assert (r[0] == 0).all() and (r[1:] > 0).all()
    # Any shape is taken point by point, like the flat arrays.
    np.testing.assert_array_equal(line_photon_rates(z[:, None], p), r)
    np.testing.assert_array_equal(line_photon_rates(z, p[:, None]), r)
    # Altitudes in float32 (Blender's arrays) are computed in float64, not rounded to float32 steps.
    z32 = z.astype(np.float32)
    np.testing.assert_array_equal(line_photon_rates(z32, p), line_photon_rates(z32.astype(np.float64), p))
    with pytest.raises(ValueError, match=r"^power_w must be finite and >= 0 W for every emission point$"):
        line_photon_rates(z, -p)
