# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.astronomy: time parsing, sidereal time, apparent places, refraction, the Moon.

astropy (dev-only, offline: bundled IERS tables) is the independent oracle where installed.
"""

from __future__ import annotations

import datetime as dt
import math
import warnings

import numpy as np
import pytest

from physics import astronomy, stars

SITE = (69.65, 18.96)  # Tromsø
WHEN = "2026-12-15T22:00:00Z"


@pytest.fixture(scope="module")
def catalogue():
    return stars.load_catalogue()


def _astropy():
    pytest.importorskip("astropy")
    from astropy.utils import iers

    iers.conf.auto_download = False
    iers.conf.iers_degraded_accuracy = "ignore"
    import astropy.units as u
    from astropy.coordinates import AltAz, EarthLocation, SkyCoord, get_body
    from astropy.time import Time

    return u, AltAz, EarthLocation, SkyCoord, get_body, Time


def test_parse_utc_accepts_iso_forms_and_converts_offsets():
    assert astronomy.parse_utc("2026-12-15T22:00:00Z") == astronomy.parse_utc("2026-12-15 23:00:00+01:00")
    assert astronomy.parse_utc("2026-12-15T22:00").tzinfo is not None


@pytest.mark.parametrize("bad", ["", "tomorrow", "2026-13-01T00:00Z", "2026-12-15T25:00Z", "1700-01-01T00:00Z", None])
def test_parse_utc_rejects_malformed_time_with_a_clear_message(bad):
    with pytest.raises(ValueError, match="time_utc"):
        astronomy.parse_utc(bad)


@pytest.mark.parametrize(
    "lat, lon, name",
    [
        (90.5, 0.0, "latitude_deg"),
        (-91.0, 0.0, "latitude_deg"),
        (float("nan"), 0.0, "latitude_deg"),
        (0.0, 400.0, "longitude_deg"),
    ],
)
def test_bad_site_is_refused_naming_the_parameter_and_range(lat, lon, name):
    with pytest.raises(ValueError, match=rf"{name}.*-?\d+\.\.\d+"):
        astronomy.altaz(0.0, 0.0, lat, lon, astronomy.J2000)


def test_gmst_matches_the_usno_example():
    # USNO: 2000-01-01 12:00 UT1 (JD 2451545.0) GMST = 18.697374558 h.
    assert astronomy.gmst_deg(astronomy.J2000) == pytest.approx(18.697374558 * 15.0, abs=1e-9)
    # One solar day later the sky has turned 360.9856°.
    assert (astronomy.gmst_deg(astronomy.J2000 + 1.0) - astronomy.gmst_deg(astronomy.J2000)) % 360 == pytest.approx(
        0.98564736629, abs=1e-6
    )


def test_polaris_altitude_equals_latitude(catalogue):
    """Polaris circles the pole at 0.63°: at an hour angle of ±6 h its altitude is the latitude.

    02:30 UTC on 2026-12-16 at Tromsø puts Polaris near H = +6 h, so its
    refracted altitude is the latitude within 0.3° (the issue's bar); the altitude averaged over
    a sidereal day is the latitude (plus refraction) within 0.02° at any site.
    """
    polaris = np.flatnonzero(catalogue.hip == 11767)
    assert polaris.size == 1
    args = [getattr(catalogue, f)[polaris] for f in ("ra_rad", "dec_rad", "pm_ra_masyr", "pm_dec_masyr")]
    for lat, lon in (SITE, (60.0, -150.0), (45.0, 100.0)):
        alt, _az, _enu = astronomy.star_directions(
            *args, stars.CATALOGUE_EPOCH, lat, lon, astronomy.parse_utc("2026-12-16T02:30:00Z")
        )
        if (lat, lon) == SITE:
            assert alt[0] == pytest.approx(lat, abs=0.3)
        base = astronomy.parse_utc(WHEN)

        day = [base + dt.timedelta(hours=h) for h in np.arange(0.0, 23.9345, 23.9345 / 48)]
        true_alts = [
            astronomy.star_directions(*args, stars.CATALOGUE_EPOCH, lat, lon, t, refraction=False)[0][0] for t in day
        ]
        assert np.mean(true_alts) == pytest.approx(lat, abs=0.02)
        assert np.ptp(true_alts) == pytest.approx(2 * 0.63, abs=0.05)


def test_refraction_inverts_bennetts_apparent_altitude_formula():
    # Bennett (1982) gives R from the apparent altitude h0: R = 1′ / tan(h0 + 7.31°/(h0 + 4.4°)),
    # 34.5′ at h0 = 0. Sæmundsson's true-altitude formula must land on the same apparent altitude.
    true = np.array([-0.5, 0.0, 2.0, 10.0, 45.0, 89.9])
    refraction = astronomy.refraction_deg(true, 1010.0, 10.0)
    apparent = true + refraction
    bennett = 1.0 / np.tan(np.radians(apparent + 7.31 / (apparent + 4.4))) / 60.0
    assert np.abs(refraction - bennett).max() * 60.0 < 0.3  # arcmin
    assert 1.0 / np.tan(np.radians(7.31 / 4.4)) == pytest.approx(34.5, abs=0.1)  # the horizon's 34.5′
    assert abs(refraction[-1]) < 1e-4
    assert np.all(np.isfinite(astronomy.refraction_deg(np.linspace(-90, 90, 1001))))


def test_star_places_match_astropy(catalogue):
    u, AltAz, EarthLocation, SkyCoord, _get_body, Time = _astropy()
    idx = np.arange(0, len(catalogue), 97)
    when = astronomy.parse_utc(WHEN)
    for lat, lon in (SITE, (-33.9, 18.4), (64.8, -147.7)):
        alt, az, enu = astronomy.star_directions(
            catalogue.ra_rad[idx],
            catalogue.dec_rad[idx],
            catalogue.pm_ra_masyr[idx],
            catalogue.pm_dec_masyr[idx],
            stars.CATALOGUE_EPOCH,
            lat,
            lon,
            when,
            refraction=False,
        )
        t = Time(WHEN.rstrip("Z"), scale="utc")
        coords = SkyCoord(
            ra=catalogue.ra_rad[idx] * u.rad,
            dec=catalogue.dec_rad[idx] * u.rad,
            pm_ra_cosdec=catalogue.pm_ra_masyr[idx] * u.mas / u.yr,
            pm_dec=catalogue.pm_dec_masyr[idx] * u.mas / u.yr,
            distance=1e6 * u.pc,
            obstime=Time(stars.CATALOGUE_EPOCH, format="jyear"),
            frame="icrs",
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            frame = AltAz(obstime=t, location=EarthLocation(lat=lat * u.deg, lon=lon * u.deg, height=0 * u.m))
            ref = coords.apply_space_motion(new_obstime=t).transform_to(frame)
        cos = np.sum(enu * astronomy.enu_from_altaz(ref.alt.deg, ref.az.deg), axis=1)
        separation_arcsec = np.degrees(np.arccos(np.clip(cos, -1, 1))) * 3600
        assert separation_arcsec.max() < 5.0  # a 200 mm lens on a 6000 px sensor: 25″ per pixel


def test_refracted_altitudes_match_astropy_above_ten_degrees():
    u, AltAz, EarthLocation, SkyCoord, _get_body, Time = _astropy()
    t = Time("2026-12-15T22:00:00", scale="utc")
    loc = EarthLocation(lat=SITE[0] * u.deg, lon=SITE[1] * u.deg, height=0 * u.m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dry = AltAz(obstime=t, location=loc)
        wet = AltAz(
            obstime=t,
            location=loc,
            pressure=1010 * u.hPa,
            temperature=-10 * u.deg_C,
            relative_humidity=0.5,
            obswl=0.55 * u.micron,
        )
        coords = SkyCoord(alt=np.array([10.0, 15.0, 30.0, 60.0]) * u.deg, az=np.zeros(4) * u.deg, frame=dry)
        refracted = coords.transform_to(wet).alt.deg
    ours = coords.alt.deg + astronomy.refraction_deg(coords.alt.deg, 1010.0, -10.0)
    assert np.abs(ours - refracted).max() * 3600 < 15.0


def test_moon_matches_astropy_within_the_low_precision_bounds():
    u, AltAz, EarthLocation, _SkyCoord, get_body, Time = _astropy()
    for iso in ("2026-12-15T22:00:00", "2026-12-24T03:00:00", "2027-01-02T18:30:00"):
        t = Time(iso, scale="utc")
        loc = EarthLocation(lat=SITE[0] * u.deg, lon=SITE[1] * u.deg, height=0 * u.m)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = get_body("moon", t, loc).transform_to(AltAz(obstime=t, location=loc))
            moon_geo, sun_geo = get_body("moon", t), get_body("sun", t)
            psi = math.radians(sun_geo.separation(moon_geo).deg)
            sun_km, moon_km = sun_geo.distance.km, moon_geo.distance.km
            alpha = math.degrees(math.atan2(sun_km * math.sin(psi), moon_km - sun_km * math.cos(psi)))
        ours = astronomy.moon_position(*SITE, astronomy.parse_utc(iso))
        cos = float(ours.enu @ astronomy.enu_from_altaz(ref.alt.deg, ref.az.deg))
        # np.clip keeps a NaN (min(1.0, nan) is 1.0: a NaN altitude would pass as 0° off)
        assert math.degrees(math.acos(np.clip(cos, -1.0, 1.0))) < 0.3
        assert ours.distance_km == pytest.approx(ref.distance.km, rel=0.005)
        assert ours.phase_angle_deg == pytest.approx(alpha, abs=0.5)
        assert ours.angular_radius_deg == pytest.approx(math.degrees(math.asin(1737.4 / ref.distance.km)), rel=0.01)
