# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.astronomy against the worked examples of Meeus, *Astronomical Algorithms* (2nd ed., 1998),
each to the accuracy the module claims for its formula (the examples use the full theories):
Julian day (7.a), sidereal time (12.a, 12.b), nutation and obliquity (22.a), and the whole apparent
place of θ Persei (21.b, 23.a: proper motion, precession, nutation, aberration); then the range edges
of the site and the time, which the examples do not reach."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest

from physics import astronomy

ARCSEC_DEG = 1.0 / 3600.0


def hms_deg(h, m, s):
    return 15.0 * (h + m / 60.0 + s / 3600.0)


def dms_deg(d, m, s):
    return d + m / 60.0 + s / 3600.0


def tt(jde):
    """The module's UT argument whose TT is the example's JDE (Δt as the module takes it)."""
    return jde - astronomy.DELTA_T_S / 86400.0


def test_julian_day_example_7a_and_the_epochs():
    assert astronomy.julian_date(dt.datetime(1957, 10, 4, 19, 26, 24)) == pytest.approx(2436116.31, abs=1e-9)
    assert astronomy.julian_date(dt.datetime(2000, 1, 1, 12, tzinfo=dt.UTC)) == astronomy.J2000 == 2451545.0
    plus_two = dt.timezone(dt.timedelta(hours=2))
    assert astronomy.julian_date(dt.datetime(1987, 4, 10, 2, 0, 0, 500000, tzinfo=plus_two)) == pytest.approx(
        2446895.5 + 0.5 / 86400.0, abs=1e-9
    )
    assert astronomy.julian_epoch(2451545.0) == 2000.0
    assert astronomy.julian_epoch(2451545.0 + 365.25 * 28.5) == pytest.approx(2028.5, abs=1e-12)


def test_sidereal_time_examples_12a_12b():
    # 1987 April 10, 0h UT: mean 13h10m46.3668s, apparent 13h10m46.1351s; 19h21m UT: mean 8h34m57.0896s.
    assert astronomy.gmst_deg(2446895.5) == pytest.approx(hms_deg(13, 10, 46.3668), abs=0.002 * 15 / 3600)
    assert astronomy.gmst_deg(2446896.30625) == pytest.approx(hms_deg(8, 34, 57.0896), abs=0.002 * 15 / 3600)
    # the 4-term nutation (0.5″ in Δψ) moves the equation of the equinoxes by at most 0.03 s
    assert astronomy.gast_deg(2446895.5) == pytest.approx(hms_deg(13, 10, 46.1351), abs=0.03 * 15 / 3600)
    assert 0.0 <= astronomy.gmst_deg(2451545.0 + 0.7) < 360.0 and 0.0 <= astronomy.gast_deg(2451545.0 + 0.7) < 360.0


def test_nutation_and_obliquity_example_22a():
    jd = tt(2446895.5)  # 1987 April 10, 0h TD
    dpsi, deps = astronomy.nutation(jd)
    # Meeus: "accuracy 0.5″ in Δψ, 0.1″ in Δε" for these four terms
    assert dpsi / ARCSEC_DEG == pytest.approx(-3.788, abs=0.5)
    assert deps / ARCSEC_DEG == pytest.approx(9.443, abs=0.1)
    eps0 = astronomy.mean_obliquity_deg(jd)
    assert eps0 == pytest.approx(dms_deg(23, 26, 27.407), abs=0.002 * ARCSEC_DEG)  # IAU 1980, exact to 0.001″
    assert eps0 + deps == pytest.approx(dms_deg(23, 26, 36.850), abs=0.1 * ARCSEC_DEG)


def test_the_obliquity_far_from_j2000_follows_iau_1980():
    # Meeus eq. 22.2 at T = ±2 centuries (1800 and 2200), where the T² and T³ terms count
    for t in (-2.0, 2.0):
        jd = tt(astronomy.J2000 + 36525.0 * t)
        seconds = 21.448 - 46.8150 * t - 0.00059 * t**2 + 0.001813 * t**3
        assert astronomy.mean_obliquity_deg(jd) == pytest.approx(23.0 + 26.0 / 60.0 + seconds / 3600.0, abs=1e-9)


def test_precession_angles_example_21b():
    # θ Persei J2000 → mean place of 2028 Nov 13.19 TD: α 2h46m11.331s, δ +49°20′54.54″ (proper motion applied)
    jd = tt(2462088.69)
    ra0, dec0 = math.radians(hms_deg(2, 44, 11.986)), math.radians(dms_deg(49, 13, 42.48))
    years = 28.86705
    ra_pm = ra0 + math.radians(15 * 0.03425 * years / 3600.0)
    dec_pm = dec0 + math.radians(-0.0895 * years / 3600.0)
    u = np.array([math.cos(dec_pm) * math.cos(ra_pm), math.cos(dec_pm) * math.sin(ra_pm), math.sin(dec_pm)])
    v = astronomy.precession_matrix(jd) @ u
    assert np.degrees(np.arctan2(v[1], v[0])) == pytest.approx(hms_deg(2, 46, 11.331), abs=0.002 * 15 / 3600)
    assert np.degrees(np.arcsin(v[2])) == pytest.approx(dms_deg(49, 20, 54.54), abs=0.02 * ARCSEC_DEG)
    assert astronomy.precession_matrix(tt(astronomy.J2000)) == pytest.approx(np.eye(3), abs=1e-15)


def test_apparent_place_of_theta_persei_example_23a():
    # Hipparcos-style input: μα* = μα cos δ in mas/yr; apparent α 2h46m14.390s, δ +49°21′07.45″
    ra0, dec0 = math.radians(hms_deg(2, 44, 11.986)), math.radians(dms_deg(49, 13, 42.48))
    pm_ra = 0.03425 * 15.0 * 1000.0 * math.cos(dec0)
    ra, dec = astronomy.apparent_radec(
        np.array([ra0]), np.array([dec0]), np.array([pm_ra]), np.array([-89.5]), 2000.0, tt(2462088.69)
    )
    # the module's budget: 0.5″ of nutation, 0.3″ of circular-orbit aberration
    assert math.degrees(float(ra[0])) == pytest.approx(hms_deg(2, 46, 14.390), abs=0.8 * ARCSEC_DEG)
    assert math.degrees(float(dec[0])) == pytest.approx(dms_deg(49, 21, 7.45), abs=0.8 * ARCSEC_DEG)
    # proper motion enters per year since the catalogue's epoch: the same star a century later moves
    later = astronomy.apparent_radec(ra0, dec0, pm_ra, -89.5, 1900.0, tt(2462088.69))
    assert math.degrees(float(later[1])) == pytest.approx(
        dms_deg(49, 21, 7.45) - 8.95 * ARCSEC_DEG, abs=1.0 * ARCSEC_DEG
    )


def test_altitude_and_azimuth_of_a_star_on_the_meridian_and_the_enu_axes():
    jd = 2451545.0 + 0.3
    lat, lon = 60.0, 25.0
    ra = math.radians(astronomy.gast_deg(jd) + lon)  # hour angle 0: on the meridian
    for dec_deg, alt_expected, az_expected in ((30.0, 60.0, 180.0), (80.0, 70.0, 0.0)):
        alt, az = astronomy.altaz(ra, math.radians(dec_deg), lat, lon, jd)
        assert float(alt) == pytest.approx(alt_expected, abs=1e-9) and float(az) == pytest.approx(az_expected, abs=1e-7)
    # six hours west of the meridian on the equator: setting due west at the horizon
    alt, az = astronomy.altaz(ra - math.pi / 2, 0.0, lat, lon, jd)
    assert float(alt) == pytest.approx(0.0, abs=1e-9) and float(az) == pytest.approx(270.0, abs=1e-7)
    enu = astronomy.enu_from_altaz(np.array([0.0, 0.0, 90.0, 30.0]), np.array([90.0, 0.0, 0.0, 225.0]))
    expected = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [-math.cos(math.radians(30)) / math.sqrt(2)] * 2 + [0.5]]
    assert enu == pytest.approx(np.array(expected, dtype=float), abs=1e-12)


def test_refraction_is_saemundsson_scaled_by_pressure_and_temperature():
    for h in (0.0, 5.0, 15.0, 45.0):
        arcmin = 1.02 / math.tan(math.radians(h + 10.3 / (h + 5.11)))
        assert float(astronomy.refraction_deg(h, 1010.0, 10.0)) == pytest.approx(arcmin / 60.0, rel=1e-12)
        assert float(astronomy.refraction_deg(h)) == pytest.approx(arcmin / 60.0 * 283.0 / 263.0, rel=1e-12)
        assert float(astronomy.refraction_deg(h, 505.0, 10.0)) == pytest.approx(arcmin / 120.0, rel=1e-12)
    assert float(astronomy.refraction_deg(-3.0)) == float(astronomy.refraction_deg(-1.0))


@pytest.mark.parametrize("lat, lon", [(-90.0, 0.0), (90.0, 0.0), (0.0, -180.0), (0.0, 360.0)])
def test_the_site_ranges_include_their_ends(lat, lon):
    assert astronomy.validate_site(lat, lon) == (lat, lon)


@pytest.mark.parametrize(
    "lat, lon, message",
    [
        (-90.001, 0.0, r"latitude_deg = -90.001 is invalid: it must be within -90..90 degrees"),
        (90.001, 0.0, r"latitude_deg = 90.001 is invalid"),
        (math.nan, 0.0, r"latitude_deg = nan is invalid"),
        (0.0, -180.001, r"longitude_deg = -180.001 is invalid: it must be within -180..360 degrees"),
        (0.0, 360.001, r"longitude_deg = 360.001 is invalid"),
        (0.0, math.inf, r"longitude_deg = inf is invalid"),
    ],
)
def test_a_site_out_of_range_is_named_with_its_range(lat, lon, message):
    with pytest.raises(ValueError, match=message):
        astronomy.validate_site(lat, lon)


def test_the_time_range_and_forms():
    assert astronomy.parse_utc("1800-01-01T00:00:00Z").year == 1800
    assert astronomy.parse_utc(" 2199-12-31T23:59z ").isoformat() == "2199-12-31T23:59:00+00:00"
    assert astronomy.parse_utc("2026-12-24T23:30-01:00").isoformat() == "2026-12-25T00:30:00+00:00"
    for text in ("1799-12-31T23:59:59Z", "2200-01-01T00:00:00Z"):
        with pytest.raises(ValueError, match=rf"time_utc = '{text}' is outside the valid years 1800..2199"):
            astronomy.parse_utc(text)
    with pytest.raises(ValueError, match=r"time_utc = 20261215 is invalid: it must be an ISO-8601 string"):
        astronomy.parse_utc(20261215)
    with pytest.raises(ValueError, match=r"time_utc = 'noon' is not an ISO-8601 UTC time; use YYYY-MM-DDTHH:MM"):
        astronomy.parse_utc("noon")
