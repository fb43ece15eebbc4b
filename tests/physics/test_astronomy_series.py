# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.astronomy's series and reductions written out again from their published sources.

Where a test re-derives the series the module documents (the Astronomical Almanac's low-precision
Sun and Moon, Meeus's four-term nutation, USNO's GMST), it compares at 1e-9° or tighter over the
whole valid range 1800-2199, so a wrong coefficient, rate or sign fails even where it stays inside
the formula's stated accuracy. Where the source gives a worked example of a fuller theory (Meeus
47.a, 48.a, 25.a), the comparison is at the low-precision formula's own stated accuracy. The
precession, the aberration and the topocentric reduction are checked against formulations other
than the module's (Meeus eq. 21.4, eq. 23.3, eq. 13.5-13.6), so they are not the same code twice.
"""

from __future__ import annotations

import datetime as dt
import math
import re
import time

import numpy as np
import pytest

from physics import astronomy

ARCSEC_DEG = 1.0 / 3600.0
KAPPA_RAD = math.radians(20.49552 * ARCSEC_DEG)  # constant of aberration, Meeus ch. 23

# Julian dates (UT) spread over the module's whole range, 1800..2199, none at J2000 (where every
# rate term vanishes), and Meeus's two worked-example dates.
DATES_JD = [
    2378496.5 + 0.37,  # 1800 Jan 1
    2396758.5 + 0.81,  # 1850 Jan 1
    2415020.5 + 0.13,  # 1900 Jan 0
    2433282.5 + 0.52,  # 1950 Jan 1
    2446895.5,  # 1987 Apr 10 (22.a)
    2448724.5 - astronomy.DELTA_T_S / 86400.0,  # 1992 Apr 12 0h TD (47.a)
    2461390.42,  # 2026 Dec 15
    2469807.5 + 0.66,  # 2050 Jan 1
    2488069.5 + 0.29,  # 2100 Jan 1
    2506331.5 + 0.94,  # 2150 Jan 1
    2524593.5 - 0.01,  # 2199 Dec 31
]

SITES = [(69.65, 18.96), (0.0, 100.0), (-45.0, 170.5), (-33.9, 18.4), (64.8, -147.7), (89.0, 300.0), (35.0, 0.0)]


def centuries_tt(jd_ut):
    """Julian centuries of TT from J2000, with the module's fixed ΔT."""
    return (jd_ut + astronomy.DELTA_T_S / 86400.0 - astronomy.J2000) / 36525.0


def wrap180(deg):
    return (deg + 180.0) % 360.0 - 180.0


def sind(x):
    return math.sin(math.radians(x))


def cosd(x):
    return math.cos(math.radians(x))


def unit_vector(ra_rad, dec_rad):
    """(x, y, z) of right ascension/declination in radians: x to the equinox, z to the pole."""
    cd = np.cos(dec_rad)
    return np.stack([cd * np.cos(ra_rad), cd * np.sin(ra_rad), np.sin(dec_rad)], axis=-1)


def when_of(jd_ut):
    return dt.datetime(2000, 1, 1, 12, tzinfo=dt.UTC) + dt.timedelta(days=jd_ut - astronomy.J2000)


# --- time ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("jd", DATES_JD)
def test_gmst_is_usnos_formula_over_the_whole_range(jd):
    # USNO: GMST = 18.697374558 h + 24.06570982441908 h D + 0.000026 h T², D days and T centuries
    # from J2000 (UT1). At T = ±2 the T² term is 0.4 s: a wrong power or century shows.
    days = jd - astronomy.J2000
    hours = 18.697374558 + 24.06570982441908 * days + 0.000026 * (days / 36525.0) ** 2
    assert wrap180(astronomy.gmst_deg(jd) - (hours % 24.0) * 15.0) == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize("jd", DATES_JD)
def test_gast_adds_the_equation_of_the_equinoxes_with_the_true_obliquity(jd):
    # USNO: GAST = GMST + Δψ cos ε, ε = ε0 + Δε the true obliquity.
    dpsi, deps = astronomy.nutation(jd)
    eqeq = dpsi * math.cos(math.radians(astronomy.mean_obliquity_deg(jd) + deps))
    gast = astronomy.gast_deg(jd)
    assert 0.0 <= gast < 360.0
    assert wrap180(gast - astronomy.gmst_deg(jd) - eqeq) == pytest.approx(0.0, abs=1e-10)


def test_gast_wraps_into_0_360_where_the_equation_of_the_equinoxes_crosses_0h():
    # Put GMST half an equation of the equinoxes (≈ ±1 s) before or after 0h, so that GAST
    # falls on the other side of 0h: it must still come back in [0, 360).
    rate = 360.98564736629  # degrees of GMST per day
    for jd0 in (2461390.42, 2446895.5):
        jd = jd0 + (360.0 - astronomy.gmst_deg(jd0)) / rate
        dpsi, deps = astronomy.nutation(jd)
        eqeq = dpsi * math.cos(math.radians(astronomy.mean_obliquity_deg(jd) + deps))
        jd -= 0.5 * eqeq / rate
        gmst, gast = astronomy.gmst_deg(jd), astronomy.gast_deg(jd)
        assert min(gmst, 360.0 - gmst) < abs(eqeq)  # the case is the one meant
        assert 0.0 <= gast < 360.0
        assert wrap180(gast - gmst - eqeq) == pytest.approx(0.0, abs=1e-9)


@pytest.fixture
def machine_five_hours_west_of_utc(monkeypatch):
    """The process's local time zone set to UTC-5 (a POSIX TZ string: no zone database needed)."""
    if not hasattr(time, "tzset"):
        pytest.skip("time.tzset is POSIX-only")
    monkeypatch.setenv("TZ", "EST+05")
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()


def test_times_do_not_depend_on_the_machines_time_zone(machine_five_hours_west_of_utc):
    # A render farm in New York must put the sky where one in Tromsø does.
    assert time.timezone == 5 * 3600  # the fixture took effect
    naive = astronomy.parse_utc("2026-12-15T22:00")
    assert naive.isoformat() == "2026-12-15T22:00:00+00:00"
    assert astronomy.parse_utc("2026-12-15T23:00+01:00").isoformat() == "2026-12-15T22:00:00+00:00"
    expected = 2461390.5 - 2.0 / 24.0  # 2026 Dec 15.91667
    plus_one = dt.timezone(dt.timedelta(hours=1))
    assert astronomy.julian_date(dt.datetime(2026, 12, 15, 23, 0, tzinfo=plus_one)) == pytest.approx(expected, abs=1e-9)
    assert astronomy.julian_date(dt.datetime(2026, 12, 15, 22, 0)) == pytest.approx(expected, abs=1e-9)
    assert astronomy.julian_date(naive) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize(
    "text",
    ["2026-12-15+01:00", "2026-12-15-05:00", "20261215-0500", "2026-12-15Z", "2026-12-15x22:00", "2026-12-15X22:00"],
)
def test_a_date_followed_by_anything_but_t_or_a_space_is_refused(text):
    # Python's fromisoformat takes any character after the date as the date/time separator, so
    # "2026-12-15-05:00" (a date with a UTC offset, not an ISO-8601 time) would read as 05:00 UTC.
    with pytest.raises(
        ValueError, match=re.escape(f"time_utc = '{text}' is not an ISO-8601 UTC time; use YYYY-MM-DDTHH:MM")
    ):
        astronomy.parse_utc(text)


def test_the_date_and_time_separators_iso_8601_and_rfc_3339_allow_are_accepted():
    expected = "2026-12-15T22:00:00+00:00"
    for text in (
        "2026-12-15T22:00Z",
        "2026-12-15t22:00z",
        "2026-12-15 22:00Z",
        "20261215T2200Z",
        "2026-12-15T22:00:00+00:00",
    ):
        assert astronomy.parse_utc(text).isoformat() == expected, text
    assert astronomy.parse_utc("2026-12-15").isoformat() == "2026-12-15T00:00:00+00:00"  # a date alone: its midnight


# --- nutation and precession ---------------------------------------------------------------------


@pytest.mark.parametrize("jd", DATES_JD)
def test_nutation_is_meeus_four_term_series(jd):
    # Meeus ch. 22 (p. 144, "0.5″ in Δψ, 0.1″ in Δε"): Ω, L, L′ to first order in T, as the
    # module documents (Ω's T² term, 0.008° at T = 2, moves Δψ by 0.003″).
    t = centuries_tt(jd)
    omega = 125.04452 - 1934.136261 * t
    sun_l = 280.4665 + 36000.7698 * t
    moon_l = 218.3165 + 481267.8813 * t
    dpsi = -17.20 * sind(omega) - 1.32 * sind(2 * sun_l) - 0.23 * sind(2 * moon_l) + 0.21 * sind(2 * omega)
    deps = 9.20 * cosd(omega) + 0.57 * cosd(2 * sun_l) + 0.10 * cosd(2 * moon_l) - 0.09 * cosd(2 * omega)
    got = astronomy.nutation(jd)
    assert got[0] == pytest.approx(dpsi * ARCSEC_DEG, abs=1e-12)
    assert got[1] == pytest.approx(deps * ARCSEC_DEG, abs=1e-12)


@pytest.mark.parametrize("jd", DATES_JD)
def test_precession_matrix_is_meeus_rigorous_formula_21_4(jd):
    # Meeus eq. 21.4 from J2000: A = cos δ0 sin(α0 + ζ), B = cos θ cos δ0 cos(α0 + ζ) − sin θ sin δ0,
    # C = sin θ cos δ0 cos(α0 + ζ) + cos θ sin δ0; α = atan2(A, B) + z, δ = asin C, with ζ, z, θ of
    # eq. 21.3 (Lieske 1977). The T³ terms reach 0.3″ at T = ±2.
    t = centuries_tt(jd)
    zeta = math.radians((2306.2181 * t + 0.30188 * t**2 + 0.017998 * t**3) * ARCSEC_DEG)
    z = math.radians((2306.2181 * t + 1.09468 * t**2 + 0.018203 * t**3) * ARCSEC_DEG)
    theta = math.radians((2004.3109 * t - 0.42665 * t**2 - 0.041833 * t**3) * ARCSEC_DEG)
    matrix = astronomy.precession_matrix(jd)
    for ra0_deg in range(0, 360, 45):
        for dec0_deg in (-75.0, -30.0, 0.0, 20.0, 60.0, 80.0):
            ra0, dec0 = math.radians(ra0_deg), math.radians(dec0_deg)
            a = math.cos(dec0) * math.sin(ra0 + zeta)
            b = math.cos(theta) * math.cos(dec0) * math.cos(ra0 + zeta) - math.sin(theta) * math.sin(dec0)
            c = math.sin(theta) * math.cos(dec0) * math.cos(ra0 + zeta) + math.cos(theta) * math.sin(dec0)
            ra, dec = math.atan2(a, b) + z, math.asin(c)
            expected = [math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec)]
            u0 = [math.cos(dec0) * math.cos(ra0), math.cos(dec0) * math.sin(ra0), math.sin(dec0)]
            assert matrix @ np.array(u0) == pytest.approx(np.array(expected), abs=1e-12)


# --- the Sun and the apparent place ---------------------------------------------------------------


@pytest.mark.parametrize("jd", DATES_JD)
def test_the_sun_is_the_almanacs_low_precision_series(jd):
    # Astronomical Almanac, section C: n days from J2000 (TT), L = 280.460° + 0.9856474° n,
    # g = 357.528° + 0.9856003° n, λ = L + 1.915° sin g + 0.020° sin 2g,
    # R = 1.00014 − 0.01671 cos g − 0.00014 cos 2g au.
    n = jd + astronomy.DELTA_T_S / 86400.0 - astronomy.J2000
    g = 357.528 + 0.9856003 * n
    lam = 280.460 + 0.9856474 * n + 1.915 * sind(g) + 0.020 * sind(2 * g)
    distance = 1.00014 - 0.01671 * cosd(g) - 0.00014 * cosd(2 * g)
    got_lam, got_distance = astronomy.sun_position(jd)
    assert 0.0 <= got_lam < 360.0
    assert wrap180(got_lam - lam) == pytest.approx(0.0, abs=1e-9)
    assert got_distance == pytest.approx(distance, abs=1e-12)


def test_the_sun_of_meeus_example_25a():
    # 1992 October 13, 0h TD: true geometric longitude 199.90988°, R = 0.99766 au (Meeus 25.a);
    # the almanac's series holds 0.01° in longitude (its λ includes the 20.5″ of aberration).
    lam, distance = astronomy.sun_position(2448908.5 - astronomy.DELTA_T_S / 86400.0)
    assert lam == pytest.approx(199.90988, abs=0.01)
    assert distance == pytest.approx(0.99766, abs=1e-4)


def test_annual_aberration_is_meeus_formula_23_3():
    # Meeus eq. 23.3 without the eccentricity terms (the module takes a circular orbit):
    # Δα = −κ (cos α cos ☉ cos ε + sin α sin ☉) / cos δ,
    # Δδ = −κ [cos ☉ cos ε (tan ε cos δ − sin α sin δ) + cos α sin δ sin ☉], applied to the place
    # of date. First order in κ: the two agree to κ² tan δ ≈ 0.01″.
    for jd in (2461390.42, 2462088.69, 2448908.5):
        ra0 = np.radians(np.repeat(np.arange(0.0, 360.0, 30.0), 11))
        dec0 = np.radians(np.tile(np.arange(-75.0, 76.0, 15.0), 12))
        ra, dec = astronomy.apparent_radec(ra0, dec0, np.zeros_like(ra0), np.zeros_like(ra0), 2000.0, jd)
        to_date = astronomy.nutation_matrix(jd) @ astronomy.precession_matrix(jd)
        u = unit_vector(ra0, dec0) @ to_date.T  # mean J2000 → true equator and equinox of date
        a, d = np.arctan2(u[:, 1], u[:, 0]), np.arcsin(u[:, 2])
        sun = math.radians(astronomy.sun_position(jd)[0])
        eps = math.radians(astronomy.mean_obliquity_deg(jd))
        da = -KAPPA_RAD * (np.cos(a) * math.cos(sun) * math.cos(eps) + np.sin(a) * math.sin(sun)) / np.cos(d)
        dd = -KAPPA_RAD * (
            math.cos(sun) * math.cos(eps) * (math.tan(eps) * np.cos(d) - np.sin(a) * np.sin(d))
            + np.cos(a) * np.sin(d) * math.sin(sun)
        )
        expected = unit_vector(a + da, d + dd)
        got = unit_vector(ra, dec)
        separation = np.degrees(np.arccos(np.clip(np.sum(got * expected, axis=1), -1.0, 1.0))) / ARCSEC_DEG
        assert np.all(np.isfinite(separation)) and separation.max() < 0.02


def test_proper_motion_moves_a_star_by_mu_times_the_years():
    # Barnard's star (Hipparcos: μα* = −801.551, μδ = 10362.394 mas/yr) 150 years from its epoch:
    # the tangent-plane step of |μ| Δt = 1559″ lands atan(|μ| Δt) away from the star without proper
    # motion. Aberration moves the two places alike to κ × 1559″ = 0.15″ (1e-4 of the step).
    ra0, dec0 = math.radians(269.45207511), math.radians(4.69339088)
    mu = math.hypot(-801.551, 10362.394) * 1e-3 * ARCSEC_DEG  # degrees per year
    jd = astronomy.J2000 + 150.0 * 365.25 - 8.75 * 365.25  # 150 years after J1991.25
    moving = astronomy.apparent_radec(ra0, dec0, -801.551, 10362.394, 1991.25, jd)
    still = astronomy.apparent_radec(ra0, dec0, 0.0, 0.0, 1991.25, jd)
    u = [unit_vector(r, d) for r, d in (moving, still)]
    separation = math.degrees(math.acos(float(np.clip(u[0] @ u[1], -1.0, 1.0))))
    assert separation == pytest.approx(math.degrees(math.atan(math.radians(mu * 150.0))), rel=2e-4)


# --- float32 input and the edges of the sphere ----------------------------------------------------


def test_float32_input_is_computed_in_float64():
    # A float32 catalogue (e.g. read from a compact file) holds values float64 represents exactly:
    # the results must be those of the same values in float64, not float32-rounded sines.
    rng = np.random.default_rng(7)
    alt = rng.uniform(-1.0, 90.0, 64).astype(np.float32)
    az = rng.uniform(0.0, 360.0, 64).astype(np.float32)
    ra = rng.uniform(0.0, 2 * math.pi, 64).astype(np.float32)
    dec = rng.uniform(-1.5, 1.5, 64).astype(np.float32)
    pm = rng.uniform(-500.0, 500.0, 64).astype(np.float32)
    jd = 2461390.42

    def same(a, b):
        assert a.dtype == np.float64
        assert a == pytest.approx(b, rel=1e-14, abs=1e-13)

    same(astronomy.enu_from_altaz(alt, az), astronomy.enu_from_altaz(alt.astype(float), az.astype(float)))
    same(astronomy.refraction_deg(alt), astronomy.refraction_deg(alt.astype(float)))
    for got, ref in zip(
        astronomy.altaz(ra, dec, 69.65, 18.96, jd),
        astronomy.altaz(ra.astype(float), dec.astype(float), 69.65, 18.96, jd),
    ):
        same(got, ref)
    args64 = [x.astype(float) for x in (ra, dec, pm, pm[::-1])]
    for got, ref in zip(
        astronomy.apparent_radec(ra, dec, pm, pm[::-1], 1991.25, jd), astronomy.apparent_radec(*args64, 1991.25, jd)
    ):
        same(got, ref)


def test_a_star_at_the_zenith_or_the_nadir_has_a_finite_altitude_at_every_latitude():
    # sin φ sin δ + cos φ cos δ cos H rounds past ±1 for many latitudes (74 of these 2001):
    # without the clip, arcsin gives NaN and the star vanishes from the sky.
    jd, lon = 2451545.3, 25.0
    on_meridian = math.radians(astronomy.gast_deg(jd) + lon)
    for lat in np.linspace(-89.9, 89.9, 2001):
        phi = math.radians(lat)
        alt, _ = astronomy.altaz(np.array([on_meridian, on_meridian + math.pi]), np.array([phi, -phi]), lat, lon, jd)
        assert alt == pytest.approx([90.0, -90.0], abs=1e-5)


def test_star_directions_add_the_refraction_at_the_given_pressure_and_temperature():
    ra, dec = np.radians([10.0, 100.0, 200.0, 300.0]), np.radians([60.0, 20.0, -10.0, 75.0])
    pm = np.zeros(4)
    when = astronomy.parse_utc("2026-12-15T22:00:00Z")
    airless, az, _ = astronomy.star_directions(ra, dec, pm, pm, 1991.25, 69.65, 18.96, when, refraction=False)
    default_alt, default_az, default_enu = astronomy.star_directions(ra, dec, pm, pm, 1991.25, 69.65, 18.96, when)
    assert default_alt == pytest.approx(airless + astronomy.refraction_deg(airless, 1010.0, -10.0), abs=1e-12)
    assert default_az == pytest.approx(az, abs=1e-12)
    assert default_enu == pytest.approx(astronomy.enu_from_altaz(default_alt, az), abs=1e-12)
    alt, _, _ = astronomy.star_directions(
        ra, dec, pm, pm, 1991.25, 69.65, 18.96, when, pressure_hpa=700.0, temperature_c=20.0
    )
    assert alt == pytest.approx(airless + astronomy.refraction_deg(airless, 700.0, 20.0), abs=1e-12)
    assert np.all(alt - airless > 0.0)  # refraction lifts


# --- the Moon -------------------------------------------------------------------------------------


def almanac_moon(jd_ut):
    """Astronomical Almanac low-precision Moon (section D): λ, β, π in degrees, T from J2000 (TT)."""
    t = centuries_tt(jd_ut)
    lam = (
        218.32
        + 481267.881 * t
        + 6.29 * sind(135.0 + 477198.87 * t)
        - 1.27 * sind(259.3 - 413335.36 * t)
        + 0.66 * sind(235.7 + 890534.22 * t)
        + 0.21 * sind(269.9 + 954397.74 * t)
        - 0.19 * sind(357.5 + 35999.05 * t)
        - 0.11 * sind(186.5 + 966404.03 * t)
    )
    beta = (
        5.13 * sind(93.3 + 483202.02 * t)
        + 0.28 * sind(228.2 + 960400.89 * t)
        - 0.28 * sind(318.3 + 6003.15 * t)
        - 0.17 * sind(217.6 - 407332.21 * t)
    )
    parallax = (
        0.9508
        + 0.0518 * cosd(135.0 + 477198.87 * t)
        + 0.0095 * cosd(259.3 - 413335.36 * t)
        + 0.0078 * cosd(235.7 + 890534.22 * t)
        + 0.0028 * cosd(269.9 + 954397.74 * t)
    )
    return lam, beta, parallax


def expected_moon(lat, lon, jd):
    """The module's documented chain, written from the sources: the almanac's series; its
    topocentric reduction (geocentric direction cosines, minus the observer on a sphere of
    6371 km at the local sidereal time); Meeus 13.5-13.6 for altitude and azimuth; Meeus 48.2,
    48.3, 48.1 for the phase from the geocentric elongation; Meeus 48.5 for the bright limb."""
    lam, beta, parallax = almanac_moon(jd)
    eps = astronomy.mean_obliquity_deg(jd)
    geo_km = 6378.14 / sind(parallax)
    # ecliptic → equatorial direction cosines of date (Meeus 13.3-13.4 as a vector)
    l_ = cosd(beta) * cosd(lam)
    m_ = cosd(eps) * cosd(beta) * sind(lam) - sind(eps) * sind(beta)
    n_ = sind(eps) * cosd(beta) * sind(lam) + cosd(eps) * sind(beta)
    lst = astronomy.gast_deg(jd) + lon
    x = geo_km * l_ - 6371.0 * cosd(lat) * cosd(lst)
    y = geo_km * m_ - 6371.0 * cosd(lat) * sind(lst)
    z = geo_km * n_ - 6371.0 * sind(lat)
    distance = math.sqrt(x * x + y * y + z * z)
    ra, dec = math.degrees(math.atan2(y, x)), math.degrees(math.asin(z / distance))
    hour = lst - ra
    # Meeus 13.5 (azimuth from the south) and 13.6
    azimuth = (
        math.degrees(math.atan2(sind(hour), cosd(hour) * sind(lat) - math.tan(math.radians(dec)) * cosd(lat))) + 180.0
    ) % 360.0
    altitude = math.degrees(math.asin(sind(lat) * sind(dec) + cosd(lat) * cosd(dec) * cosd(hour)))
    sun_lam, sun_au = astronomy.sun_position(jd)
    sun_km = sun_au * 149597870.7
    psi = math.acos(cosd(beta) * cosd(lam - sun_lam))  # 48.2 in ecliptic form
    phase = math.degrees(math.atan2(sun_km * math.sin(psi), geo_km - sun_km * math.cos(psi)))  # 48.3
    sun_ra = math.degrees(math.atan2(cosd(eps) * sind(sun_lam), cosd(sun_lam)))  # β☉ = 0
    sun_dec = math.degrees(math.asin(sind(eps) * sind(sun_lam)))
    chi = math.degrees(
        math.atan2(
            cosd(sun_dec) * sind(sun_ra - ra),
            sind(sun_dec) * cosd(dec) - cosd(sun_dec) * sind(dec) * cosd(sun_ra - ra),
        )
    )
    return {
        "altitude_deg": altitude,
        "azimuth_deg": azimuth,
        "distance_km": distance,
        "phase_angle_deg": phase,
        "illuminated_fraction": (1.0 + cosd(phase)) / 2.0,  # 48.1
        "angular_radius_deg": math.degrees(math.asin(1737.4 / distance)),
        "bright_limb_angle_deg": chi % 360.0,
    }


@pytest.mark.parametrize("jd", DATES_JD)
def test_the_moon_is_the_almanacs_series_reduced_to_the_site(jd):
    when = when_of(jd)
    jd_of_when = astronomy.julian_date(when)  # microsecond rounding of the datetime
    for lat, lon in SITES:
        moon = astronomy.moon_position(lat, lon, when)
        expected = expected_moon(lat, lon, jd_of_when)
        for name, value in expected.items():
            got = getattr(moon, name)
            assert math.isfinite(got), name
            if name in ("azimuth_deg", "bright_limb_angle_deg"):
                assert 0.0 <= got < 360.0, name
                assert wrap180(got - value) == pytest.approx(0.0, abs=1e-9), name
            else:
                assert got == pytest.approx(value, rel=1e-12, abs=1e-9), name
    assert moon.enu == pytest.approx(astronomy.enu_from_altaz(moon.altitude_deg, moon.azimuth_deg), abs=1e-15)


def test_the_bright_limb_angles_cover_both_halves_of_the_circle():
    # The lit limb faces the Sun: east (χ ≈ 90°) after full Moon, west (χ ≈ 270°) before it; both
    # halves must come out of the same [0, 360) range (chi is negative before the mod).
    angles = [astronomy.moon_position(69.65, 18.96, when_of(2461390.42 + d)).bright_limb_angle_deg for d in range(30)]
    assert min(angles) < 180.0 < max(angles)
    assert all(0.0 <= a < 360.0 for a in angles)


def geocentric_from_topocentric(moon, lat, lon, jd):
    """λ, β (degrees) and Δ (km) of the Moon's centre seen from the Earth's centre, rebuilt from
    a topocentric MoonPosition (the inverse of Meeus 13.5-13.6, plus the observer's 6371 km)."""
    h, a = math.radians(moon.altitude_deg), math.radians(moon.azimuth_deg)
    phi = math.radians(lat)
    dec = math.asin(math.sin(phi) * math.sin(h) + math.cos(phi) * math.cos(h) * math.cos(a))
    hour = math.atan2(
        -math.sin(a) * math.cos(h), math.cos(phi) * math.sin(h) - math.sin(phi) * math.cos(h) * math.cos(a)
    )
    lst = math.radians(astronomy.gast_deg(jd) + lon)
    ra = lst - hour
    topo = moon.distance_km * np.array([math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec)])
    geo = topo + 6371.0 * np.array([math.cos(phi) * math.cos(lst), math.cos(phi) * math.sin(lst), math.sin(phi)])
    eps = math.radians(astronomy.mean_obliquity_deg(jd))
    x, y, z = geo[0], math.cos(eps) * geo[1] + math.sin(eps) * geo[2], -math.sin(eps) * geo[1] + math.cos(eps) * geo[2]
    distance = float(np.linalg.norm(geo))
    return math.degrees(math.atan2(y, x)) % 360.0, math.degrees(math.asin(z / distance)), distance


@pytest.mark.parametrize("lat, lon", SITES)
def test_the_moon_of_meeus_example_47a_within_the_series_accuracy(lat, lon):
    # Meeus 47.a (ELP-2000/82, 1992 April 12, 0h TD): λ = 133.162655°, β = −3.229126°,
    # Δ = 368409.7 km. The almanac's series claims 0.3° in λ, 0.2° in β and 0.003° in the
    # parallax π (Δ = 6378.14 km / sin π: 0.003° of π ≈ 0.99° is 0.3 % of Δ, 1100 km).
    jd = 2448724.5 - astronomy.DELTA_T_S / 86400.0
    moon = astronomy.moon_position(lat, lon, when_of(jd))
    lam, beta, distance = geocentric_from_topocentric(moon, lat, lon, astronomy.julian_date(when_of(jd)))
    assert lam == pytest.approx(133.162655, abs=0.3)
    assert beta == pytest.approx(-3.229126, abs=0.2)
    assert distance == pytest.approx(368409.7, rel=0.003)


def test_the_phase_and_bright_limb_of_meeus_example_48a():
    # Meeus 48.a (1992 April 12, 0h TD): phase angle i = 69.0756°, illuminated fraction k = 0.6786,
    # bright limb χ = 285.0°. The series' 0.3° in λ and 0.2° in β move the elongation, hence i, by
    # ≤ 0.36°; k by ≤ sin(i)/2 × 0.36° = 0.003. χ here is of the topocentric Moon (up to π = 1°
    # from the geocentric one, ≤ 1.1° of χ at ψ = 111°).
    when = when_of(2448724.5 - astronomy.DELTA_T_S / 86400.0)
    for lat, lon in SITES:
        moon = astronomy.moon_position(lat, lon, when)
        assert moon.phase_angle_deg == pytest.approx(69.0756, abs=0.4)
        assert moon.illuminated_fraction == pytest.approx(0.6786, abs=0.003)
        assert moon.bright_limb_angle_deg == pytest.approx(285.0, abs=1.5)
