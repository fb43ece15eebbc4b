# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.spectra: registry, validation, ionization, and beam energy draws that reproduce the spectrum."""

from __future__ import annotations

import numpy as np
import pytest

from physics.atmosphere import atmosphere
from physics.deposition import ionization_rate_Fang2008, ionization_rate_Fang2010
from physics.spectra import SPECTRA, Maxwellian, Mixture, Monoenergetic, spectrum

Z = np.arange(80e3, 500e3, 250.0)
MSIS = atmosphere("NRLMSIS 2.1 medium")


def test_registry_and_errors():
    assert set(SPECTRA) == {"mono", "maxwellian"}
    assert spectrum("mono", 3.0) == Monoenergetic(3.0)
    with pytest.raises(ValueError, match="mono, maxwellian"):
        spectrum("kappa", 3.0)
    for bad in (0.05, 2000.0, np.nan, np.inf, -1.0):
        with pytest.raises(ValueError, match="keV"):
            spectrum("maxwellian", bad)
        with pytest.raises(ValueError, match="energy_kev"):
            Monoenergetic(bad)
    for comps in (
        (),
        ((-1.0, Maxwellian(1.0)),),
        ((0.0, Maxwellian(1.0)),),
        ((np.nan, Maxwellian(1.0)),),
        ((1.0, "maxwellian"),),
    ):
        with pytest.raises(ValueError, match="mixture"):
            Mixture(comps)


def test_ionization_dispatch_and_linearity():
    np.testing.assert_array_equal(
        Monoenergetic(5.0).ionization_rate(Z, 2.0, MSIS), ionization_rate_Fang2010(Z, 5.0, 2.0, MSIS)
    )
    np.testing.assert_array_equal(
        Maxwellian(2.0).ionization_rate(Z, 2.0, MSIS), ionization_rate_Fang2008(Z, 2.0, 2.0, MSIS)
    )
    mix = Mixture(((1.0, Maxwellian(0.5)), (3.0, Monoenergetic(10.0))))
    expected = 0.25 * ionization_rate_Fang2008(Z, 0.5, 1.0, MSIS) + 0.75 * ionization_rate_Fang2010(Z, 10.0, 1.0, MSIS)
    np.testing.assert_allclose(mix.ionization_rate(Z, 1.0, MSIS), expected, rtol=1e-12)
    assert np.all(mix.ionization_rate(Z, 0.0, MSIS) == 0)
    assert mix.to_dict()["components"][1] == [0.75, {"kind": "mono", "energy_kev": 10.0}]


@pytest.mark.parametrize("e0", [1.0, 2.0, 5.0])
def test_beam_energy_draws_reproduce_the_maxwellian(e0):
    # Beams of equal power with energies from sample_energies, each deposited by Fang 2010,
    # sum to Fang 2010 integrated over the Maxwellian; it peaks within 3 km of Fang 2008 and
    # carries the same energy (within 5 %).
    rng = np.random.default_rng(7)
    energies = Maxwellian(e0).sample_energies(rng, 200)
    q = sum(ionization_rate_Fang2010(Z, e, 1.0 / energies.size, MSIS) for e in energies)
    q08 = Maxwellian(e0).ionization_rate(Z, 1.0, MSIS)
    assert abs(Z[q.argmax()] - Z[q08.argmax()]) <= 3e3
    assert q.sum() == pytest.approx(q08.sum(), rel=0.05)


def test_draws_are_deterministic_and_in_range():
    m = Mixture(((1.0, Maxwellian(300.0)), (1.0, Monoenergetic(0.1))))
    a = m.sample_energies(np.random.default_rng(3), 10_000)
    b = m.sample_energies(np.random.default_rng(3), 10_000)
    np.testing.assert_array_equal(a, b)
    assert a.min() >= 0.1 and a.max() <= 1000.0
    assert Maxwellian(1.0).sample_energies(np.random.default_rng(0), 0).shape == (0,)
