# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.extinction, physics.stars and physics.nightsky: the sky's photometry."""

from __future__ import annotations

import numpy as np
import pytest

from physics import extinction, nightsky, stars


def test_kasten_young_airmass_values():
    # Kasten & Young (1989): 1 at the zenith, 1.99 at z = 60°, 5.59 at 80°, 37.9 at the horizon.
    assert extinction.airmass([90.0, 30.0, 10.0, 0.0]) == pytest.approx([1.0, 1.994, 5.586, 37.92], rel=2e-3)
    assert extinction.airmass(-5.0) == extinction.airmass(0.0)
    assert np.all(np.diff(extinction.airmass(np.linspace(0, 90, 91))) < 0)


def test_extinction_per_line_is_in_the_observed_band_and_bluer_is_dimmer():
    k = extinction.line_extinction_coefficients()
    assert 0.15 <= k[1] <= 0.3  # 557.7 nm, the 0.15-0.3 mag/airmass
    assert k[0] > k[1] > k[2] > 0.1
    assert extinction.extinction_coefficient(557.7, site_altitude_m=2000.0) < k[1]
    assert extinction.rayleigh_optical_depth(550.0) == pytest.approx(0.0973, rel=0.02)  # Bucholtz 1995: 0.0973


def test_transmittance_is_the_magnitude_law():
    k = float(extinction.extinction_coefficient(557.7))
    assert extinction.transmittance(10.0, 557.7) == pytest.approx(10 ** (-0.4 * k * 5.586), rel=1e-3)
    assert extinction.transmittance(30.0, k_mag=0.2) == pytest.approx(10 ** (-0.08 * 1.994), rel=1e-3)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"site_altitude_m": -1.0}, "site_altitude_m"),
        ({"aerosol_tau_550": float("nan")}, "aerosol_tau_550"),
        ({"angstrom_alpha": 9.0}, "angstrom_alpha"),
    ],
)
def test_extinction_bad_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        extinction.extinction_coefficient(557.7, **kwargs)


def test_catalogue_has_the_naked_eye_sky():
    catalogue = stars.load_catalogue()
    v = catalogue.v_mag
    assert (v <= 6.5).sum() >= 5000
    assert len(catalogue) == np.unique(catalogue.hip).size
    vega = v[catalogue.hip == 91262][0]
    assert vega == pytest.approx(0.03, abs=0.06)
    assert np.all(np.isfinite(catalogue.ra_rad)) and np.all(np.abs(catalogue.dec_rad) <= np.pi / 2)


def test_missing_catalogue_gives_a_clear_message(tmp_path):
    with pytest.raises(ValueError, match="star catalogue file .* is missing"):
        stars.load_catalogue(tmp_path / "nope.npz")
    broken = tmp_path / "broken.npz"
    np.savez(broken, hip=np.arange(3))
    with pytest.raises(ValueError, match="lacks the field"):
        stars.load_catalogue(broken)


def test_hp_to_v_follows_bessell():
    # Johnson B−V 0.65 is B_T−V_T ≈ 0.72 in the table, where V − Hp = −0.132.
    assert stars.hp_to_v(5.0, 0.65) == pytest.approx(5.0 - 0.132, abs=0.004)
    assert stars.hp_to_v(5.0, -0.2) == pytest.approx(5.0 + 0.06, abs=0.01)


def test_flux_and_colour_chain():
    assert stars.v_to_illuminance(0.0) == pytest.approx(2.54e-6)
    assert stars.v_to_illuminance(5.0) == pytest.approx(2.54e-8)
    assert stars.bv_to_temperature([0.0, 0.65]) == pytest.approx([10125.0, 5778.0], abs=2.0)
    temperatures = np.array([1500.0, 3000.0, 5778.0, 10000.0, 40000.0])
    rgb = stars.blackbody_rgb(temperatures)
    y = rgb @ np.array([0.2126, 0.7152, 0.0722])
    assert y == pytest.approx(1.0, abs=2e-3)
    assert np.all(rgb >= 0.0)
    assert np.all(np.diff(rgb[:, 2] / rgb[:, 0]) > 0)  # hotter is bluer
    # A 6500 K blackbody is close to D65's white.
    assert stars.blackbody_rgb(6504.0) == pytest.approx([1.0, 1.0, 1.0], abs=0.08)


def test_dark_sky_profile():
    lum = nightsky.dark_sky_luminance(np.array([90.0, 30.0, 0.0]))
    assert nightsky.DARK_ZENITH_RANGE[0] <= lum[0] <= nightsky.DARK_ZENITH_RANGE[1]
    assert lum[0] < lum[1] < lum[2] < 3 * lum[0]  # van Rhijn brightening toward the horizon
    assert nightsky.magnitude_per_arcsec2_to_luminance(22.0) == pytest.approx(1.71e-4, rel=0.01)
    rgb = nightsky.airglow_rgb()
    assert rgb[1] == rgb.max() and np.all(rgb > 0)  # greenish


def test_moonlight_matches_krisciunas_schaefer_checks():
    # :cite:`KS1991`: I* 0.313 lx full, 0.0285 lx at quarter; zenith sky with a full moon (k 0.172)
    # 18.74 mag/arcsec² with the Moon at 30° altitude, 19.36 at 10°.
    assert nightsky.moon_illuminance_lx([0.0, 90.0]) == pytest.approx([0.313, 0.0285], rel=0.01)
    for moon_altitude, expected in ((30.0, 18.74), (10.0, 19.36)):
        z = 90.0 - moon_altitude
        nl = nightsky.moonlit_sky_luminance(z, 0.0, z, 0.0, k_mag=0.172) / nightsky.NANOLAMBERT
        assert (20.7233 - np.log(nl / 34.08)) / 0.92104 == pytest.approx(expected, abs=0.01)
    assert nightsky.moonlit_sky_luminance(30.0, 0.0, 95.0, 0.0) == 0.0
