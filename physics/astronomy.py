# SPDX-License-Identifier: GPL-3.0-or-later
"""Positional astronomy for one observer: time, sidereal time, apparent places, the Moon.

Pure numpy, accurate to a few arcseconds for stars and ≈0.3° for the Moon over 1800–2200,
far below what a camera resolves (a 200 mm lens on a 6000 px sensor: 25″ per pixel).

Frames: the Blender world is the observer's local tangent plane, ENU (+X east, +Y north,
+Z up). Angles in the public functions are degrees unless the name says ``_rad``.

Public functions
----------------
-   :func:`parse_utc` : an ISO-8601 UTC time string → timezone-aware ``datetime`` (UTC).
-   :func:`julian_date` : ``datetime`` → Julian date (UT).
-   :func:`gmst_deg` / :func:`gast_deg` : Greenwich mean / apparent sidereal time.
-   :func:`precession_matrix` : IAU 1976 precession J2000 → mean equator and equinox of date.
-   :func:`nutation` / :func:`nutation_matrix` : nutation in longitude and obliquity
    (the four largest terms) and its rotation.
-   :func:`apparent_radec` : ICRS catalogue place + proper motion → apparent place of date
    (proper motion, precession, nutation, annual aberration).
-   :func:`altaz` : apparent right ascension/declination → true (airless) altitude/azimuth.
-   :func:`refraction_deg` : Bennett/Sæmundsson refraction for a true altitude.
-   :func:`enu_from_altaz` : altitude/azimuth → ENU unit vectors.
-   :func:`star_directions` : the whole chain for a catalogue at one site and time.
-   :func:`sun_position` : low-precision solar ecliptic longitude.
-   :func:`moon_position` : low-precision topocentric Moon (direction, distance, phase).

References
----------
-   :cite:`USNO_GAST` : USNO, "Computing Greenwich Apparent Sidereal Time" (GMST and the
    equation of the equinoxes, 0.1 s per century).
-   :cite:`Lieske1977` : Lieske, J. H. et al. (1977). Expressions for the precession
    quantities based upon the IAU (1976) system of astronomical constants. A&A 58, 1.
-   :cite:`Meeus1998` : Meeus, J. (1998). Astronomical Algorithms, 2nd ed. Willmann-Bell.
    (ch. 21 precession, ch. 22 nutation low-precision terms, ch. 23 aberration, ch. 16
    refraction after Bennett 1982 and Sæmundsson 1986, ch. 48 lunar phase angle.)
-   :cite:`AA_lowprec` : The Astronomical Almanac, section C (Sun) and D (Moon),
    "low-precision formulae": Sun 0.01°, Moon 0.3° in longitude and 0.2° in latitude.
-   :cite:`Bennett1982` : Bennett, G. G. (1982). The calculation of astronomical
    refraction in marine navigation. J. Navigation 35, 255.
"""

from __future__ import annotations

import datetime as _dt
import math
import re
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "J2000",
    "DELTA_T_S",
    "TIME_RANGE_YEARS",
    "parse_utc",
    "julian_date",
    "julian_epoch",
    "gmst_deg",
    "gast_deg",
    "mean_obliquity_deg",
    "precession_matrix",
    "nutation",
    "nutation_matrix",
    "apparent_radec",
    "altaz",
    "refraction_deg",
    "enu_from_altaz",
    "star_directions",
    "sun_position",
    "MoonPosition",
    "moon_position",
    "validate_site",
]

J2000: float = 2451545.0
"""Julian date of the J2000.0 epoch (2000-01-01 12:00 TT)."""

DELTA_T_S: float = 69.2
"""TT − UT1 in seconds, held fixed at its 2020s value: a minute of error moves the sky by
15″, so no table of ΔT is needed. UT1 − UTC (< 0.9 s) is ignored likewise."""

TIME_RANGE_YEARS: tuple[int, int] = (1800, 2200)
"""Years over which the precession polynomials and low-precision ephemerides hold."""

ARCSEC = math.pi / (180.0 * 3600.0)
"""One arcsecond in radians."""

ABERRATION_CONSTANT_RAD: float = 20.49552 * ARCSEC
"""Constant of annual aberration κ = v⊕/c (Meeus ch. 23)."""


_DATE_AND_NEXT = re.compile(r"(\d{4}-\d{2}-\d{2}|\d{8})(.)")
"""A calendar date (extended or basic form) and the character after it, if any."""


def parse_utc(text: str) -> _dt.datetime:
    """Parse an ISO-8601 UTC time, e.g. ``2026-12-15T22:00:00Z``.

    A string without an offset is read as UTC; one with an offset is converted to UTC.
    Raises ``ValueError`` naming the parameter, the value and the valid form and range.

    >>> parse_utc("2026-12-15T22:00Z").isoformat()
    '2026-12-15T22:00:00+00:00'
    """
    if not isinstance(text, str):
        raise ValueError(f"time_utc = {text!r} is invalid: it must be an ISO-8601 string, e.g. 2026-12-15T22:00:00Z")
    not_iso = ValueError(
        f"time_utc = {text!r} is not an ISO-8601 UTC time; use YYYY-MM-DDTHH:MM[:SS]Z, e.g. 2026-12-15T22:00:00Z"
    )
    cleaned = text.strip()
    # fromisoformat takes any character after the date as the date/time separator, so
    # "2026-12-15-05:00" (a date with an offset) would read as 05:00 UTC: ISO 8601 and
    # RFC 3339 separate a time from its date by "T" ("t", or a space, in RFC 3339) only.
    after_date = _DATE_AND_NEXT.match(cleaned)
    if after_date is not None and after_date.group(2) not in "Tt ":
        raise not_iso
    if cleaned.endswith(("Z", "z")):
        cleaned = cleaned[:-1] + "+00:00"
    try:
        when = _dt.datetime.fromisoformat(cleaned)
    except ValueError:
        raise not_iso from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=_dt.UTC)
    when = when.astimezone(_dt.UTC)
    low, high = TIME_RANGE_YEARS
    if not low <= when.year < high:
        raise ValueError(f"time_utc = {text!r} is outside the valid years {low}..{high - 1}")
    return when


def julian_date(when: _dt.datetime) -> float:
    """Julian date (UT) of a timezone-aware or naive-UTC ``datetime``."""
    if when.tzinfo is not None:
        when = when.astimezone(_dt.UTC).replace(tzinfo=None)
    delta = when - _dt.datetime(2000, 1, 1, 12, 0, 0)
    return J2000 + delta.days + (delta.seconds + delta.microseconds * 1e-6) / 86400.0


def julian_epoch(jd: float) -> float:
    """Julian epoch in years (J2000.0 → 2000.0) of a Julian date."""
    return 2000.0 + (jd - J2000) / 365.25


def _centuries_tt(jd_ut: float) -> float:
    return (jd_ut + DELTA_T_S / 86400.0 - J2000) / 36525.0


def gmst_deg(jd_ut: float) -> float:
    """Greenwich mean sidereal time in degrees [0, 360) at Julian date ``jd_ut`` (UT1).

    GMST [h] = 18.697374558 + 24.06570982441908 D + 0.000026 T², D days and T centuries
    from J2000 (:cite:`USNO_GAST`).
    """
    days = jd_ut - J2000
    centuries = days / 36525.0
    hours = 18.697374558 + 24.06570982441908 * days + 0.000026 * centuries**2
    return (hours % 24.0) * 15.0


def mean_obliquity_deg(jd_ut: float) -> float:
    """Mean obliquity of the ecliptic ε₀ in degrees (IAU 1980, Meeus eq. 22.2)."""
    t = _centuries_tt(jd_ut)
    return 23.0 + 26.0 / 60.0 + (21.448 - 46.8150 * t - 0.00059 * t**2 + 0.001813 * t**3) / 3600.0


def nutation(jd_ut: float) -> tuple[float, float]:
    """Nutation in longitude Δψ and in obliquity Δε, in degrees.

    The four largest terms (Meeus ch. 22, "accuracy 0.5″ in Δψ, 0.1″ in Δε"):
    Δψ = −17.20″ sin Ω − 1.32″ sin 2L − 0.23″ sin 2L′ + 0.21″ sin 2Ω,
    Δε = 9.20″ cos Ω + 0.57″ cos 2L + 0.10″ cos 2L′ − 0.09″ cos 2Ω.
    """
    t = _centuries_tt(jd_ut)
    omega = math.radians(125.04452 - 1934.136261 * t)
    sun_l = math.radians(280.4665 + 36000.7698 * t)
    moon_l = math.radians(218.3165 + 481267.8813 * t)
    dpsi = (
        -17.20 * math.sin(omega) - 1.32 * math.sin(2 * sun_l) - 0.23 * math.sin(2 * moon_l) + 0.21 * math.sin(2 * omega)
    )
    deps = (
        9.20 * math.cos(omega) + 0.57 * math.cos(2 * sun_l) + 0.10 * math.cos(2 * moon_l) - 0.09 * math.cos(2 * omega)
    )
    return dpsi / 3600.0, deps / 3600.0


def gast_deg(jd_ut: float) -> float:
    """Greenwich apparent sidereal time in degrees: GMST + Δψ cos ε (equation of the equinoxes)."""
    dpsi, deps = nutation(jd_ut)
    eps = math.radians(mean_obliquity_deg(jd_ut) + deps)
    return (gmst_deg(jd_ut) + dpsi * math.cos(eps)) % 360.0


def _rot(axis: int, angle: float) -> np.ndarray:
    """Rotation matrix of the coordinate frame by ``angle`` (rad) about x (0), y (1) or z (2)."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, s], [0, -s, c]], dtype=np.float64)
    if axis == 1:
        return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]], dtype=np.float64)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]], dtype=np.float64)


def precession_matrix(jd_ut: float) -> np.ndarray:
    """IAU 1976 precession, J2000 mean equator/equinox → mean of date, shape (3, 3).

    P = R3(−z) R2(θ) R3(−ζ) with ζ, z, θ from :cite:`Lieske1977` (Meeus eq. 21.3), applied to
    column unit vectors (x to the equinox, z to the pole). ICRS is taken as J2000 (they differ
    by 0.02″).
    """
    t = _centuries_tt(jd_ut)
    zeta = (2306.2181 * t + 0.30188 * t**2 + 0.017998 * t**3) * ARCSEC
    z = (2306.2181 * t + 1.09468 * t**2 + 0.018203 * t**3) * ARCSEC
    theta = (2004.3109 * t - 0.42665 * t**2 - 0.041833 * t**3) * ARCSEC
    return _rot(2, -z) @ _rot(1, theta) @ _rot(2, -zeta)


def nutation_matrix(jd_ut: float) -> np.ndarray:
    """Mean of date → true of date: N = R1(−ε) R3(−Δψ) R1(ε₀), shape (3, 3)."""
    dpsi, deps = nutation(jd_ut)
    eps0 = math.radians(mean_obliquity_deg(jd_ut))
    eps = eps0 + math.radians(deps)
    return _rot(0, -eps) @ _rot(2, -math.radians(dpsi)) @ _rot(0, eps0)


def _unit(ra_rad: npt.ArrayLike, dec_rad: npt.ArrayLike) -> np.ndarray:
    cd = np.cos(dec_rad)
    return np.stack([cd * np.cos(ra_rad), cd * np.sin(ra_rad), np.sin(dec_rad)], axis=-1)


def sun_position(jd_ut: float) -> tuple[float, float]:
    """Geometric ecliptic longitude of the Sun (degrees, of date) and distance (au).

    :cite:`AA_lowprec`: L = 280.460° + 0.9856474° n, g = 357.528° + 0.9856003° n,
    λ = L + 1.915° sin g + 0.020° sin 2g, R = 1.00014 − 0.01671 cos g − 0.00014 cos 2g
    (n days from J2000); 0.01° over 1950–2050.
    """
    n = jd_ut + DELTA_T_S / 86400.0 - J2000
    mean_l = 280.460 + 0.9856474 * n
    g = math.radians(357.528 + 0.9856003 * n)
    lam = mean_l + 1.915 * math.sin(g) + 0.020 * math.sin(2 * g)
    distance = 1.00014 - 0.01671 * math.cos(g) - 0.00014 * math.cos(2 * g)
    return lam % 360.0, distance


def apparent_radec(
    ra_rad: npt.ArrayLike,
    dec_rad: npt.ArrayLike,
    pm_ra_masyr: npt.ArrayLike,
    pm_dec_masyr: npt.ArrayLike,
    catalogue_epoch: float,
    jd_ut: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Apparent (geocentric, true equator and equinox of date) RA/Dec in radians.

    Parameters
    ----------
    ra_rad, dec_rad
        ICRS position at ``catalogue_epoch`` in radians (arrays of one shape).
    pm_ra_masyr, pm_dec_masyr
        Proper motion μα* = μα cos δ and μδ in mas yr⁻¹ (Hipparcos convention).
    catalogue_epoch
        Julian epoch of the positions in years (Hipparcos: 1991.25).
    jd_ut
        Julian date (UT) of the observation.

    Notes
    -----
    Linear proper motion on the tangent plane (radial velocity and parallax, < 1″ for
    naked-eye stars, are left out), then annual aberration as u' = u + κ v̂⊕ renormalised
    (v̂⊕ the Earth's velocity direction from the low-precision solar longitude, circular
    orbit: ≤ 0.3″), then precession and nutation.
    """
    ra = np.asarray(ra_rad, dtype=np.float64)
    dec = np.asarray(dec_rad, dtype=np.float64)
    years = julian_epoch(jd_ut) - catalogue_epoch
    mas = ARCSEC / 1000.0
    # Tangent-plane unit vectors east (p) and north (q) at each star.
    p = np.stack([-np.sin(ra), np.cos(ra), np.zeros_like(ra)], axis=-1)
    q = np.stack([-np.sin(dec) * np.cos(ra), -np.sin(dec) * np.sin(ra), np.cos(dec)], axis=-1)
    u = _unit(ra, dec) + years * mas * (
        np.asarray(pm_ra_masyr, dtype=np.float64)[..., None] * p
        + np.asarray(pm_dec_masyr, dtype=np.float64)[..., None] * q
    )
    # Annual aberration, in the ecliptic of date then rotated to the mean equator of date.
    lam = math.radians(sun_position(jd_ut)[0])
    eps0 = math.radians(mean_obliquity_deg(jd_ut))
    velocity_ecl = np.array([math.sin(lam), -math.cos(lam), 0.0])  # Earth moves 90° behind the Sun
    velocity_eq_date = _rot(0, -eps0) @ velocity_ecl
    to_date = nutation_matrix(jd_ut) @ precession_matrix(jd_ut)
    u_date = u @ to_date.T
    u_date = u_date / np.linalg.norm(u_date, axis=-1, keepdims=True)
    u_date = u_date + ABERRATION_CONSTANT_RAD * velocity_eq_date
    u_date = u_date / np.linalg.norm(u_date, axis=-1, keepdims=True)
    ra_app = np.arctan2(u_date[..., 1], u_date[..., 0]) % (2.0 * math.pi)
    dec_app = np.arcsin(np.clip(u_date[..., 2], -1.0, 1.0))
    return ra_app, dec_app


def validate_site(latitude_deg: float, longitude_deg: float) -> tuple[float, float]:
    """Check a site: latitude in [−90, 90]°, longitude in [−180, 360]°. Raises ``ValueError``."""
    lat, lon = float(latitude_deg), float(longitude_deg)
    if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
        raise ValueError(f"latitude_deg = {latitude_deg!r} is invalid: it must be within -90..90 degrees")
    if not (math.isfinite(lon) and -180.0 <= lon <= 360.0):
        raise ValueError(f"longitude_deg = {longitude_deg!r} is invalid: it must be within -180..360 degrees")
    return lat, lon


def altaz(
    ra_rad: npt.ArrayLike, dec_rad: npt.ArrayLike, latitude_deg: float, longitude_deg: float, jd_ut: float
) -> tuple[np.ndarray, np.ndarray]:
    """True (airless) altitude and azimuth in degrees of apparent RA/Dec (radians).

    H = GAST + λ_E − α; sin h = sin φ sin δ + cos φ cos δ cos H;
    A = atan2(−cos δ sin H, sin δ cos φ − cos δ cos H sin φ), from north through east.
    Geocentric: diurnal parallax and aberration (< 0.4″) are left out.
    """
    lat, lon = validate_site(latitude_deg, longitude_deg)
    phi = math.radians(lat)
    hour = math.radians(gast_deg(jd_ut) + lon) - np.asarray(ra_rad, dtype=np.float64)
    dec = np.asarray(dec_rad, dtype=np.float64)
    sin_h = math.sin(phi) * np.sin(dec) + math.cos(phi) * np.cos(dec) * np.cos(hour)
    altitude = np.degrees(np.arcsin(np.clip(sin_h, -1.0, 1.0)))
    azimuth = np.degrees(
        np.arctan2(
            -np.cos(dec) * np.sin(hour), np.sin(dec) * math.cos(phi) - np.cos(dec) * np.cos(hour) * math.sin(phi)
        )
    )
    return altitude, azimuth % 360.0


def refraction_deg(
    true_altitude_deg: npt.ArrayLike, pressure_hpa: float = 1010.0, temperature_c: float = -10.0
) -> np.ndarray:
    """Atmospheric refraction R in degrees for a true (airless) altitude h in degrees.

    Sæmundsson (1986), the inverse of Bennett's (1982) formula, :cite:`Meeus1998` eq. 16.4:
    R = 1.02′ / tan(h + 10.3°/(h + 5.11°)) · (P / 1010 hPa) · (283 K / (273 K + T)).
    0.1′ accuracy above 15°, about 0.5′ at the horizon (34′ there at standard conditions).
    Below −1° (under the horizon, never seen) the refraction at −1° is returned, so the
    formula's pole at h = −5.1° is never reached.
    """
    h = np.maximum(np.asarray(true_altitude_deg, dtype=np.float64), -1.0)
    arcmin = 1.02 / np.tan(np.radians(h + 10.3 / (h + 5.11)))
    return arcmin / 60.0 * (pressure_hpa / 1010.0) * (283.0 / (273.0 + temperature_c))


def enu_from_altaz(altitude_deg: npt.ArrayLike, azimuth_deg: npt.ArrayLike) -> np.ndarray:
    """Unit vectors (..., 3) east, north, up: (cos h sin A, cos h cos A, sin h)."""
    h = np.radians(np.asarray(altitude_deg, dtype=np.float64))
    a = np.radians(np.asarray(azimuth_deg, dtype=np.float64))
    return np.stack([np.cos(h) * np.sin(a), np.cos(h) * np.cos(a), np.sin(h)], axis=-1)


def star_directions(
    ra_rad: npt.ArrayLike,
    dec_rad: npt.ArrayLike,
    pm_ra_masyr: npt.ArrayLike,
    pm_dec_masyr: npt.ArrayLike,
    catalogue_epoch: float,
    latitude_deg: float,
    longitude_deg: float,
    when: _dt.datetime,
    *,
    refraction: bool = True,
    pressure_hpa: float = 1010.0,
    temperature_c: float = -10.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Apparent altitude/azimuth (degrees) and ENU unit vectors of catalogue stars.

    Returns ``(altitude_deg, azimuth_deg, enu)``: the altitude includes refraction when
    ``refraction`` is true (it lifts a star at the horizon by ≈0.6°).
    """
    jd = julian_date(when)
    ra_app, dec_app = apparent_radec(ra_rad, dec_rad, pm_ra_masyr, pm_dec_masyr, catalogue_epoch, jd)
    altitude, azimuth = altaz(ra_app, dec_app, latitude_deg, longitude_deg, jd)
    if refraction:
        altitude = altitude + refraction_deg(altitude, pressure_hpa, temperature_c)
    return altitude, azimuth, enu_from_altaz(altitude, azimuth)


@dataclass(frozen=True)
class MoonPosition:
    """The Moon seen from a site at one time (topocentric, airless unless stated)."""

    altitude_deg: float
    """True topocentric altitude (no refraction)."""
    azimuth_deg: float
    """Azimuth from north through east."""
    distance_km: float
    """Topocentric distance."""
    phase_angle_deg: float
    """Sun–Moon–observer angle α: 0° full, 180° new (the α of Krisciunas & Schaefer 1991)."""
    illuminated_fraction: float
    """Fraction of the disk lit, (1 + cos α)/2."""
    angular_radius_deg: float
    """Apparent angular radius of the disk, asin(1737.4 km / distance)."""
    bright_limb_angle_deg: float
    """Position angle of the lit limb's midpoint, from the celestial north through east."""

    @property
    def enu(self) -> np.ndarray:
        return enu_from_altaz(self.altitude_deg, self.azimuth_deg)


MOON_RADIUS_KM: float = 1737.4
"""Mean radius of the Moon in km."""

EARTH_EQUATORIAL_RADIUS_KM: float = 6378.14
"""Earth radius used with the lunar parallax in km (the almanac's)."""


def moon_position(latitude_deg: float, longitude_deg: float, when: _dt.datetime) -> MoonPosition:
    """Low-precision topocentric Moon and its phase (:cite:`AA_lowprec`, :cite:`Meeus1998` ch. 48).

    Geocentric ecliptic longitude λ, latitude β and horizontal parallax π from the almanac's
    six-, four- and five-term series (0.3°, 0.2°, 0.003°); distance = R⊕ / sin π; then
    precession-free: the series are of date. The observer's offset (up to 1° of parallax) is
    taken out in the equatorial frame with a spherical Earth. The phase angle α is from the
    geocentric elongation ψ of the Moon from the Sun: tan α = R sin ψ / (Δ − R cos ψ).
    """
    lat, lon = validate_site(latitude_deg, longitude_deg)
    jd = julian_date(when)
    t = _centuries_tt(jd)

    def s(a: float, b: float) -> float:
        return math.sin(math.radians(a + b * t))

    def c(a: float, b: float) -> float:
        return math.cos(math.radians(a + b * t))

    lam = (
        218.32
        + 481267.881 * t
        + 6.29 * s(135.0, 477198.87)
        - 1.27 * s(259.3, -413335.36)
        + 0.66 * s(235.7, 890534.22)
        + 0.21 * s(269.9, 954397.74)
        - 0.19 * s(357.5, 35999.05)
        - 0.11 * s(186.5, 966404.03)
    )
    beta = (
        5.13 * s(93.3, 483202.02) + 0.28 * s(228.2, 960400.89) - 0.28 * s(318.3, 6003.15) - 0.17 * s(217.6, -407332.21)
    )
    parallax = (
        0.9508
        + 0.0518 * c(135.0, 477198.87)
        + 0.0095 * c(259.3, -413335.36)
        + 0.0078 * c(235.7, 890534.22)
        + 0.0028 * c(269.9, 954397.74)
    )
    distance_geo = EARTH_EQUATORIAL_RADIUS_KM / math.sin(math.radians(parallax))
    lam_r, beta_r = math.radians(lam), math.radians(beta)
    ecl = np.array([math.cos(beta_r) * math.cos(lam_r), math.cos(beta_r) * math.sin(lam_r), math.sin(beta_r)])
    eps = math.radians(mean_obliquity_deg(jd))
    equ = (_rot(0, -eps) @ ecl) * distance_geo
    # Observer in the same equatorial-of-date frame (spherical Earth of mean radius).
    theta = math.radians(gast_deg(jd) + lon)
    phi = math.radians(lat)
    observer = 6371.0 * np.array([math.cos(phi) * math.cos(theta), math.cos(phi) * math.sin(theta), math.sin(phi)])
    topo = equ - observer
    distance = float(np.linalg.norm(topo))
    ra = math.atan2(topo[1], topo[0])
    dec = math.asin(topo[2] / distance)
    altitude, azimuth = altaz(ra, dec, lat, lon, jd)
    # Phase from the geocentric elongation.
    sun_lam, sun_r = sun_position(jd)
    sun_lam_r = math.radians(sun_lam)
    cos_psi = math.cos(beta_r) * math.cos(lam_r - sun_lam_r)
    psi = math.acos(max(-1.0, min(1.0, cos_psi)))
    sun_km = sun_r * 1.495978707e8
    alpha = math.degrees(math.atan2(sun_km * math.sin(psi), distance_geo - sun_km * math.cos(psi)))
    # Position angle of the bright limb (Meeus eq. 48.5) from the Sun's and Moon's RA/Dec.
    sun_equ = _rot(0, -eps) @ np.array([math.cos(sun_lam_r), math.sin(sun_lam_r), 0.0])
    sun_ra, sun_dec = math.atan2(sun_equ[1], sun_equ[0]), math.asin(sun_equ[2])
    chi = math.degrees(
        math.atan2(
            math.cos(sun_dec) * math.sin(sun_ra - ra),
            math.sin(sun_dec) * math.cos(dec) - math.cos(sun_dec) * math.sin(dec) * math.cos(sun_ra - ra),
        )
    )
    return MoonPosition(
        altitude_deg=float(altitude),
        azimuth_deg=float(azimuth),
        distance_km=distance,
        phase_angle_deg=abs(alpha),
        illuminated_fraction=(1.0 + math.cos(math.radians(alpha))) / 2.0,
        angular_radius_deg=math.degrees(math.asin(MOON_RADIUS_KM / distance)),
        bright_limb_angle_deg=chi % 360.0,
    )
