# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.nightsky and physics.stars formula by formula: the sky's airmass and van Rhijn gain,
the dark-sky profile (Krisciunas & Schaefer 1991 eq. 2), the sky colours from their stated
spectra, the Moon's magnitude and light, Ballesteros' temperatures, Bessell's V and Planck colours.

The formulas are written out here from their sources (the modules' docstrings give them), so a
changed constant, exponent or clip fails; the spectra are summed on the CMFs' own 5 nm grid, so
the colours must agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics import extinction, nightsky, stars
from physics.colorimetry import cie_1931_cmfs, luminance_weights, xyz_to_working_rgb
from physics.rgb import line_rgb

R_EARTH_M = 6_371_000.0
SPACES = ("Linear Rec.709", "Linear Rec.2020", "ACEScg")


def ks(z_deg):
    return 1.0 / np.sqrt(1.0 - 0.96 * np.sin(np.radians(z_deg)) ** 2)


def test_surface_brightness_to_luminance():
    for mag in (18.0, 21.8, 22.0):
        assert float(nightsky.magnitude_per_arcsec2_to_luminance(mag)) == pytest.approx(
            10.8e4 * 10 ** (-0.4 * mag), rel=1e-12
        )
    assert nightsky.magnitude_per_arcsec2_to_luminance(np.float32(21.8)).dtype == np.float64


@pytest.mark.parametrize("z", [0.0, 30.0, 60.0, 80.0, 89.0, 90.0])
def test_ks_airmass_and_van_rhijn(z):
    assert float(nightsky.ks_airmass(z)) == pytest.approx(ks(z), rel=1e-12)
    # KS91's 0.96 is van Rhijn's (R / (R + H))² for a shell at H = R (1/√0.96 − 1) ≈ 131 km.
    h = R_EARTH_M * (1.0 / math.sqrt(0.96) - 1.0)
    assert float(nightsky.van_rhijn(z, h)) == pytest.approx(ks(z), rel=1e-12)
    ratio = R_EARTH_M / (R_EARTH_M + 97_000.0)  # the defaults: the 557.7 nm layer, the physics' sphere
    expected = 1.0 / math.sqrt(1.0 - (ratio * math.sin(math.radians(z))) ** 2)
    assert float(nightsky.van_rhijn(z)) == pytest.approx(expected, rel=1e-12)
    assert float(nightsky.van_rhijn(z, 50_000.0, 3_000_000.0)) == pytest.approx(
        1.0 / math.sqrt(1.0 - (3e6 / 3.05e6 * math.sin(math.radians(z))) ** 2), rel=1e-12
    )


def test_airmasses_clip_to_zenith_and_horizon_in_float64():
    assert nightsky.ks_airmass([-10.0, 100.0]).tolist() == [1.0, pytest.approx(5.0, rel=1e-12)]
    assert nightsky.van_rhijn([-10.0, 100.0]).tolist() == [1.0, float(nightsky.van_rhijn(90.0))]
    z32 = np.array([45.0, 80.0], dtype=np.float32)
    for f in (nightsky.ks_airmass, nightsky.van_rhijn):
        assert f(z32).dtype == np.float64 and f(z32) == pytest.approx(f([45.0, 80.0]), rel=1e-12)


@pytest.mark.parametrize("h", [0.0, 5.0, 20.0, 45.0, 90.0])
def test_dark_sky_is_ks91_eq2_with_the_airglow_share(h):
    x, f, l0 = ks(90.0 - h), 2.5 / 3.5, 2.0e-4
    k_v = float(extinction.extinction_coefficient(545.0))
    expected = l0 * (f * x + 1.0 - f) * 10 ** (-0.4 * k_v * (x - 1.0))
    assert float(nightsky.dark_sky_luminance(h)) == pytest.approx(expected, rel=1e-12)
    assert float(nightsky.dark_sky_luminance(h, 1.8e-4, k_mag=0.3)) == pytest.approx(
        1.8e-4 * (f * x + 1.0 - f) * 10 ** (-0.4 * 0.3 * (x - 1.0)), rel=1e-12
    )
    assert float(nightsky.dark_sky_luminance(h, extinction_on=False, airglow_fraction=0.4)) == pytest.approx(
        l0 * (0.4 * x + 0.6), rel=1e-12
    )


def test_dark_sky_clips_elevation_and_accepts_the_ends_of_its_ranges():
    assert float(nightsky.dark_sky_luminance(-5.0)) == float(nightsky.dark_sky_luminance(0.0))
    assert float(nightsky.dark_sky_luminance(95.0)) == float(nightsky.dark_sky_luminance(90.0)) == 2.0e-4
    assert nightsky.dark_sky_luminance(np.float32(20.0)).dtype == np.float64
    assert float(nightsky.dark_sky_luminance(30.0, 0.0)) == 0.0
    x = ks(60.0)
    assert float(nightsky.dark_sky_luminance(30.0, airglow_fraction=0.0, extinction_on=False)) == pytest.approx(2e-4)
    assert float(nightsky.dark_sky_luminance(30.0, airglow_fraction=1.0, extinction_on=False)) == pytest.approx(
        2e-4 * x
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"zenith_luminance": -1e-6}, r"zenith_luminance = -1e-06 is invalid: it must be finite and >= 0 cd/m²"),
        ({"zenith_luminance": math.nan}, r"zenith_luminance = nan is invalid"),
        ({"zenith_luminance": math.inf}, r"zenith_luminance = inf is invalid"),
        ({"airglow_fraction": -0.01}, r"airglow_fraction = -0.01 is invalid: it must be within 0..1"),
        ({"airglow_fraction": 1.01}, r"airglow_fraction = 1.01 is invalid: it must be within 0..1"),
    ],
)
def test_dark_sky_bad_input_names_the_parameter_and_range(kwargs, message):
    with pytest.raises(ValueError, match=message):
        nightsky.dark_sky_luminance(30.0, **kwargs)


def _to_luminance_one(rgb, space):
    return rgb / float(rgb @ luminance_weights(space))


@pytest.mark.parametrize("space", SPACES)
def test_airglow_colour_is_its_stated_spectrum(space):
    # 0.5 R/Å = 5 R/nm of photons over 400-720 nm; O 557.7 (250 R), Na 589.3 (40 R), O 630.0 (60 R);
    # energy ∝ photons / λ; mixed 2.5 : 1 with sunlight (5772 K) at luminance 1 each.
    nm, cmf = cie_1931_cmfs()
    inside = (nm >= 400.0) & (nm <= 720.0)
    continuum = xyz_to_working_rgb(683.0 * 5.0 * (5.0 / nm[inside]) @ cmf[inside], space)
    lines = sum(r / lam * line_rgb(lam, space) for lam, r in ((557.7, 250.0), (589.3, 40.0), (630.0, 60.0)))
    airglow = _to_luminance_one(np.maximum(continuum, 0.0) + lines, space)
    expected = _to_luminance_one((2.5 * airglow + stars.blackbody_rgb(5772.0, space)) / 3.5, space)
    got = nightsky.airglow_rgb(space)
    assert got == pytest.approx(expected, rel=1e-9)
    assert float(got @ luminance_weights(space)) == pytest.approx(1.0, rel=1e-12)
    if space == "Linear Rec.709":
        assert got[1] == got.max() and got[2] < got[0]  # green-cyan under the D65 white


@pytest.mark.parametrize("space", SPACES)
@pytest.mark.parametrize("temperature", [4600.0, 4100.0])
def test_moonlit_sky_is_moonlight_times_rayleighs_inverse_fourth_power(space, temperature):
    nm, cmf = cie_1931_cmfs()
    lam = nm * 1e-9
    planck = lam**-5 / np.expm1(1.438776877e-2 / (lam * temperature))
    xyz = (planck * nm**-4.0) @ cmf
    expected = _to_luminance_one(np.maximum(xyz_to_working_rgb(xyz / xyz[1], space), 0.0), space)
    got = nightsky.moonlit_sky_rgb(space, temperature) if temperature != 4600.0 else nightsky.moonlit_sky_rgb(space)
    assert got == pytest.approx(expected, rel=1e-9)
    if space == "Linear Rec.709" and temperature == 4600.0:
        moon = stars.blackbody_rgb(4600.0)
        assert got[2] / got[0] > 2.0 * moon[2] / moon[0] and got[2] > got[1] > got[0]  # the pale blue
    assert nightsky.moonlit_sky_rgb() == pytest.approx(nightsky.moonlit_sky_rgb("Linear Rec.709"), rel=0)


def test_moon_magnitude_and_light_follow_ks91_and_the_inverse_square():
    for alpha in (-60.0, 0.0, 45.0, 90.0):
        m = -12.73 + 0.026 * abs(alpha) + 4e-9 * alpha**4
        assert float(nightsky.moon_magnitude(alpha)) == pytest.approx(m, rel=1e-12)
        lux = 10 ** (-0.4 * (m + 16.57)) * 10.763910
        assert float(nightsky.moon_illuminance_lx(alpha)) == pytest.approx(lux, rel=1e-12)
        assert float(nightsky.moon_illuminance_lx(alpha, 363_300.0)) == pytest.approx(
            lux * (384_400.0 / 363_300.0) ** 2, rel=1e-12
        )
    assert nightsky.moon_magnitude(np.float32(7.3)).dtype == np.float64
    assert float(nightsky.moon_magnitude(np.float32(7.25))) == pytest.approx(-12.73 + 0.026 * 7.25 + 4e-9 * 7.25**4)


def test_moonlit_sky_is_ks91_eqs_15_to_21():
    rho, z, z_moon, alpha, k = np.array([5.0, 40.0, 120.0]), np.array([0.0, 30.0, 60.0]), 50.0, 30.0, 0.2
    f = 10**5.36 * (1.06 + np.cos(np.radians(rho)) ** 2) + 10 ** (6.15 - rho / 40.0)
    footcandles = 10 ** (-0.4 * (nightsky.moon_magnitude(alpha) + 16.57)) * (384_400.0 / 370_000.0) ** 2
    nl = f * footcandles * 10 ** (-0.4 * k * ks(z_moon)) * (1.0 - 10 ** (-0.4 * k * ks(z)))
    got = nightsky.moonlit_sky_luminance(rho, z, z_moon, alpha, k_mag=k, distance_km=370_000.0)
    assert got == pytest.approx(nl * 1e-5 / math.pi, rel=1e-12)
    # the defaults: KS91's k = 0.172 and the mean distance
    default = nightsky.moonlit_sky_luminance(rho, z, z_moon, alpha)
    nl_default = f * footcandles / (384_400.0 / 370_000.0) ** 2 * 10 ** (-0.4 * 0.172 * ks(z_moon))
    assert default == pytest.approx(nl_default * (1.0 - 10 ** (-0.4 * 0.172 * ks(z))) * 1e-5 / math.pi, rel=1e-12)
    # sky zenith angles clip to the horizon; float32 separations in float64
    assert nightsky.moonlit_sky_luminance(40.0, 100.0, z_moon, alpha) == nightsky.moonlit_sky_luminance(
        40.0, 90.0, z_moon, alpha
    )
    assert nightsky.moonlit_sky_luminance(40.0, -10.0, z_moon, alpha) == nightsky.moonlit_sky_luminance(
        40.0, 0.0, z_moon, alpha
    )
    r32 = nightsky.moonlit_sky_luminance(np.float32(40.5), np.float32(30.5), z_moon, alpha)
    assert r32.dtype == np.float64
    assert float(r32) == pytest.approx(float(nightsky.moonlit_sky_luminance(40.5, 30.5, z_moon, alpha)), rel=1e-12)


def test_no_moonlight_from_a_moon_at_or_below_the_horizon():
    rho, z = np.array([10.0, 50.0]), np.array([[0.0], [40.0], [70.0]])
    for z_moon in (90.0, 90.5, 120.0):
        dark = nightsky.moonlit_sky_luminance(rho, z, z_moon, 0.0)
        assert dark.shape == (3, 2) and not dark.any()
    assert nightsky.moonlit_sky_luminance(rho, z, 89.9, 0.0).min() > 0.0


def test_ballesteros_temperature_and_its_clip():
    for bv in (-0.4, 0.0, 0.65, 1.2, 2.0):
        expected = 4600.0 * (1.0 / (0.92 * bv + 1.7) + 1.0 / (0.92 * bv + 0.62))
        assert float(stars.bv_to_temperature(bv)) == pytest.approx(expected, rel=1e-12)
    t = stars.bv_to_temperature(np.array([-1.0, -0.4, 2.0, 3.0, 0.625], dtype=np.float32))
    assert t[0] == t[1] and t[2] == t[3] and t.dtype == np.float64
    assert t[4] == pytest.approx(float(stars.bv_to_temperature(0.625)), rel=1e-12)


def test_hp_to_v_and_illuminance_in_float64():
    v = stars.hp_to_v(np.float32(5.1), np.float32(0.625))
    assert v.dtype == np.float64 and float(v) == pytest.approx(
        float(stars.hp_to_v(float(np.float32(5.1)), 0.625)), rel=1e-12
    )
    lux = stars.v_to_illuminance(np.array([0.0, 2.5, 6.5], dtype=np.float32))
    assert lux.dtype == np.float64 and lux == pytest.approx(2.54e-6 * 10 ** (-0.4 * np.array([0.0, 2.5, 6.5])))


@pytest.mark.parametrize("space", SPACES)
def test_blackbody_colour_is_plancks_law_through_the_cmfs(space):
    nm, cmf = cie_1931_cmfs()
    temps = np.array([[2000.0, 5772.0], [10000.0, 30000.0]])
    lam = nm * 1e-9
    planck = lam**-5 / np.expm1(1.438776877e-2 / (lam * temps[..., None]))
    xyz = planck @ cmf
    rgb = np.maximum(xyz_to_working_rgb(xyz / xyz[..., 1:2], space), 0.0)
    expected = rgb / (rgb @ luminance_weights(space))[..., None]
    got = stars.blackbody_rgb(temps, space)
    assert got.shape == (2, 2, 3) and got == pytest.approx(expected, rel=1e-9)
    assert stars.blackbody_rgb(np.float32(5772.0), space) == pytest.approx(
        stars.blackbody_rgb(5772.0, space), rel=1e-12
    )


def test_blackbody_colour_of_a_very_cool_body_is_finite_and_silent():
    with np.errstate(
        over="raise", invalid="raise", divide="raise"
    ):  # Planck's law underflows at every visible λ below ~100 K: no warning, no NaN
        for t in (0.5, 30.0, 300.0):
            rgb = stars.blackbody_rgb(t)
            assert np.all(np.isfinite(rgb)) and rgb[0] > rgb[2], t
    # the Wien limit: far below 1000 K the colour is that of λ⁻⁵ e^(−c2/λT) at the red end
    assert stars.blackbody_rgb(30.0) == pytest.approx(stars.blackbody_rgb(29.0), abs=0.02)


@pytest.mark.parametrize("bad", [0.0, -100.0, math.nan, math.inf, [5000.0, 0.5, 0.0]])
def test_blackbody_refuses_a_temperature_that_is_not_finite_and_positive(bad):
    with pytest.raises(ValueError, match=r"^temperature_k must be finite and > 0 K$"):
        stars.blackbody_rgb(bad)
    assert np.all(np.isfinite(stars.blackbody_rgb(0.5)))  # any positive temperature is a temperature


def test_brighter_than_keeps_every_field_of_the_stars_at_or_above_the_limit():
    catalogue = stars.load_catalogue()
    v = catalogue.v_mag
    limit = float(np.sort(v)[100])  # a magnitude some star has exactly
    bright = catalogue.brighter_than(limit)
    keep = v <= limit
    assert len(bright) == int(keep.sum()) and limit in bright.v_mag
    for name in catalogue.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(bright, name), getattr(catalogue, name)[keep])


def test_the_catalogue_is_read_in_float64_and_bad_files_are_named(tmp_path):
    catalogue = stars.load_catalogue()
    for name in ("ra_rad", "dec_rad", "pm_ra_masyr", "pm_dec_masyr", "hp_mag", "b_v"):
        assert getattr(catalogue, name).dtype == np.float64, name
    with pytest.raises(
        ValueError, match=r"is missing; reinstall the extension or rebuild it with tools/make_star_catalogue.py"
    ):
        stars.load_catalogue(tmp_path / "nope.npz")
    partial = tmp_path / "partial.npz"
    np.savez(partial, hip=np.arange(3), ra_rad=np.zeros(3))
    with pytest.raises(ValueError, match=r"lacks the field\(s\) dec_rad, pm_ra_masyr, pm_dec_masyr, hp_mag, b_v$"):
        stars.load_catalogue(partial)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(ValueError, match=rf"star catalogue file {truncated} cannot be read: "):
        stars.load_catalogue(truncated)
