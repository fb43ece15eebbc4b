# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.extinction term by term: Kasten & Young's airmass, Hansen & Travis' Rayleigh depth, the
Ångström aerosol, the Chappuis ozone band, the site's altitude and the magnitude law.

Each term is checked against its published formula written out here (independently of the
module's own arrangement), so a changed constant, exponent or scale height fails; the module's
documented k values are checked to the digits it states.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics import extinction

N_OZONE = 300.0 * 2.6867e16  # 300 DU in molecules cm⁻²
TAU_TO_MAG = 2.5 / math.log(10.0)


def rayleigh(lam_nm, pressure_hpa=1013.25):
    mu = lam_nm / 1000.0  # Hansen & Travis (1974) eq. 2.29, λ in µm
    return 0.008569 * mu**-4 * (1.0 + 0.0113 * mu**-2 + 0.00013 * mu**-4) * pressure_hpa / 1013.25


@pytest.mark.parametrize("h", [0.0, 0.5, 5.0, 10.0, 30.0, 45.0, 75.0, 90.0])
def test_airmass_is_kasten_and_youngs_formula_in_the_zenith_angle(h):
    z = 90.0 - h
    expected = 1.0 / (math.cos(math.radians(z)) + 0.50572 * (96.07995 - z) ** -1.6364)
    assert float(extinction.airmass(h)) == pytest.approx(expected, rel=1e-12)


def test_airmass_clips_below_the_horizon_and_past_the_zenith_and_broadcasts():
    assert float(extinction.airmass(-5.0)) == float(extinction.airmass(0.0)) == pytest.approx(37.92, rel=1e-3)
    assert float(extinction.airmass(95.0)) == float(extinction.airmass(90.0)) == pytest.approx(0.99971, rel=1e-5)
    assert extinction.airmass(np.full((2, 3), 30.0)).shape == (2, 3)


def test_rayleigh_depth_is_hansen_and_travis_scaled_by_pressure():
    for lam in (427.8, 550.0, 630.0):
        assert float(extinction.rayleigh_optical_depth(lam)) == pytest.approx(rayleigh(lam), rel=1e-12)
    assert float(extinction.rayleigh_optical_depth(550.0)) == pytest.approx(0.09728, rel=1e-4)
    assert float(extinction.rayleigh_optical_depth(500.0, 506.625)) == pytest.approx(rayleigh(500.0) / 2, rel=1e-12)


def test_rayleigh_alone_at_sea_level_is_its_depth_in_magnitudes():
    k = extinction.extinction_coefficient([427.8, 557.7], aerosol_tau_550=0.0, ozone=False)
    assert k == pytest.approx(TAU_TO_MAG * rayleigh(np.array([427.8, 557.7])), rel=1e-12)
    assert extinction.MAGNITUDE_TO_TAU == pytest.approx(1.0857362, rel=1e-7)


@pytest.mark.parametrize("alpha", [0.0, 1.3, 2.5])
def test_aerosol_follows_angstroms_law(alpha):
    lam = np.array([427.8, 550.0, 630.0])
    clean = extinction.extinction_coefficient(lam, aerosol_tau_550=0.0, angstrom_alpha=alpha, ozone=False)
    hazy = extinction.extinction_coefficient(lam, aerosol_tau_550=0.2, angstrom_alpha=alpha, ozone=False)
    assert hazy - clean == pytest.approx(TAU_TO_MAG * 0.2 * (lam / 550.0) ** -alpha, rel=1e-9)


def test_the_sites_altitude_thins_rayleigh_and_aerosol_by_their_scale_heights():
    lam, h = 557.7, 2000.0
    rayleigh_up = extinction.extinction_coefficient(lam, site_altitude_m=h, aerosol_tau_550=0.0, ozone=False)
    assert float(rayleigh_up) == pytest.approx(TAU_TO_MAG * rayleigh(lam) * math.exp(-h / 8400.0), rel=1e-9)
    aerosol_sea = extinction.extinction_coefficient(lam, aerosol_tau_550=0.3, ozone=False) - TAU_TO_MAG * rayleigh(lam)
    aerosol_up = extinction.extinction_coefficient(lam, site_altitude_m=h, aerosol_tau_550=0.3, ozone=False)
    assert float(aerosol_up - rayleigh_up) == pytest.approx(float(aerosol_sea) * math.exp(-h / 1200.0), rel=1e-9)
    # ozone lies above any site: its term does not change with altitude
    ozone_sea = extinction.extinction_coefficient(lam) - extinction.extinction_coefficient(lam, ozone=False)
    ozone_up = extinction.extinction_coefficient(lam, site_altitude_m=h) - extinction.extinction_coefficient(
        lam, site_altitude_m=h, ozone=False
    )
    assert float(ozone_up) == pytest.approx(float(ozone_sea), rel=1e-9)


@pytest.mark.parametrize(
    "lam, sigma_cm2",
    [(390.0, 0.0), (427.8, 0.04e-21), (602.0, 5.2e-21), (616.0, 0.5 * (5.2e-21 + 4.3e-21)), (760.0, 2.0e-21)],
)
def test_ozone_is_the_chappuis_cross_section_times_300_dobson(lam, sigma_cm2):
    with_ozone = extinction.extinction_coefficient(lam, aerosol_tau_550=0.0)
    without = extinction.extinction_coefficient(lam, aerosol_tau_550=0.0, ozone=False)
    assert float(with_ozone - without) == pytest.approx(TAU_TO_MAG * sigma_cm2 * N_OZONE, rel=1e-9, abs=1e-15)


def test_the_documented_coefficients():
    # The module docstring's k at sea level with the default aerosol and ozone, to its digits.
    k = extinction.line_extinction_coefficients()
    assert k.round(2).tolist() == [0.37, 0.18, 0.14]
    assert round(float(extinction.extinction_coefficient(extinction.V_EFFECTIVE_NM)), 2) == 0.19
    assert extinction.V_EFFECTIVE_NM == 545.0


def test_line_coefficients_are_the_lines_in_nanometres_and_pass_the_settings_on():
    settings = {"site_altitude_m": 500.0, "aerosol_tau_550": 0.25, "angstrom_alpha": 0.8, "ozone": False}
    np.testing.assert_array_equal(
        extinction.line_extinction_coefficients(), extinction.extinction_coefficient([427.8, 557.7, 630.0])
    )
    np.testing.assert_array_equal(
        extinction.line_extinction_coefficients((5577, 6300), **settings),
        extinction.extinction_coefficient([557.7, 630.0], **settings),
    )


def test_transmittance_is_the_magnitude_law_with_v_band_default_and_settings():
    x30 = float(extinction.airmass(30.0))
    k_v = float(extinction.extinction_coefficient(545.0))
    assert float(extinction.transmittance(30.0)) == pytest.approx(10 ** (-0.4 * k_v * x30), rel=1e-12)
    k_site = float(extinction.extinction_coefficient(557.7, site_altitude_m=1500.0, aerosol_tau_550=0.1))
    assert float(extinction.transmittance(30.0, 557.7, site_altitude_m=1500.0, aerosol_tau_550=0.1)) == pytest.approx(
        10 ** (-0.4 * k_site * x30), rel=1e-12
    )
    grid = extinction.transmittance(np.array([[10.0], [90.0]]), k_mag=np.array([0.1, 0.2, 0.4]))
    expected = 10 ** (-0.4 * np.array([0.1, 0.2, 0.4])[None, :] * extinction.airmass(np.array([[10.0], [90.0]])))
    assert grid.shape == (2, 3) and grid == pytest.approx(expected, rel=1e-12)
    assert float(extinction.transmittance(90.0, 557.7)) == pytest.approx(0.845, abs=5e-4)  # the docstring's example


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"site_altitude_m": -0.001}, "site_altitude_m"),
        ({"site_altitude_m": 9000.001}, "site_altitude_m"),
        ({"site_altitude_m": math.inf}, "site_altitude_m"),
        ({"aerosol_tau_550": -0.001}, "aerosol_tau_550"),
        ({"aerosol_tau_550": 3.001}, "aerosol_tau_550"),
        ({"aerosol_tau_550": math.nan}, "aerosol_tau_550"),
        ({"angstrom_alpha": -0.001}, "angstrom_alpha"),
        ({"angstrom_alpha": 4.001}, "angstrom_alpha"),
        ({"angstrom_alpha": math.inf}, "angstrom_alpha"),
    ],
)
def test_settings_out_of_range_name_the_parameter_and_range(kwargs, name):
    with pytest.raises(ValueError, match=rf"{name} = .* is invalid: it must be within"):
        extinction.extinction_coefficient(557.7, **kwargs)


@pytest.mark.parametrize("bad", [0.0, -400.0, math.nan, math.inf, [557.7, 0.0]])
def test_a_wavelength_must_be_finite_and_positive(bad):
    with pytest.raises(ValueError, match=r"wavelength_nm = .* is invalid: it must be finite and > 0 nm"):
        extinction.extinction_coefficient(bad)


def test_the_ranges_include_their_ends():
    for kwargs in (
        {"site_altitude_m": 0.0},
        {"site_altitude_m": 9000.0},
        {"aerosol_tau_550": 0.0},
        {"aerosol_tau_550": 3.0},
        {"angstrom_alpha": 0.0},
        {"angstrom_alpha": 4.0},
    ):
        assert np.isfinite(extinction.extinction_coefficient(557.7, **kwargs))


def test_float32_inputs_are_computed_in_float64():
    # Blender hands float32 arrays: the factors are computed in float64 all the same.
    elevations = np.array([10.0, 45.0], dtype=np.float32)
    assert extinction.airmass(elevations).dtype == np.float64
    assert extinction.airmass(elevations) == pytest.approx(extinction.airmass([10.0, 45.0]), rel=1e-12)
    for lam in (np.float32(557.7), np.array([427.8, 630.0], dtype=np.float32)):
        assert extinction.rayleigh_optical_depth(lam).dtype == np.float64
        assert extinction.extinction_coefficient(lam).dtype == np.float64
    assert extinction.transmittance(np.float32(30.0), k_mag=np.float32(0.25)).dtype == np.float64
    assert float(extinction.transmittance(np.float32(30.0), k_mag=np.float32(0.25))) == pytest.approx(
        10 ** (-0.1 * float(extinction.airmass(30.0))), rel=1e-12
    )


def test_any_positive_wavelength_is_accepted():
    # "> 0 nm": a vacuum-ultraviolet 0.5 nm is physically meaningless here but not out of range.
    assert np.isfinite(extinction.extinction_coefficient(0.5, ozone=False))
