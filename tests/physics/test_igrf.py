# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests for :mod:`physics.igrf`: sourced values, analytic fields, poles, bad input, and
ppigrf 2.1.0 as a dev-only oracle (skipped where ppigrf is not installed)."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest

from physics import igrf

ANGLE_TOLERANCE_DEG = 0.05
"""Agreement required in inclination and declination, degrees (BRIEF, dependency notes)."""

INTENSITY_TOLERANCE_REL = 1.0e-3
"""Agreement required in total intensity F, relative (0.1 %)."""

# (name, geodetic lat, lon east) — auroral zones and polar caps of both hemispheres,
# mid and low latitudes, longitudes on both sides of the antimeridian.
SITES = [
    ("Tromso", 69.65, 18.96),
    ("Kiruna", 67.86, 20.22),
    ("Sodankyla", 67.37, 26.63),
    ("Longyearbyen", 78.22, 15.65),
    ("Reykjavik", 64.15, -21.94),
    ("Narsarsuaq", 61.16, -45.43),
    ("Qaanaaq", 77.47, -69.23),
    ("Resolute Bay", 74.70, -94.83),
    ("Iqaluit", 63.75, -68.52),
    ("Churchill", 58.77, -94.17),
    ("Yellowknife", 62.45, -114.37),
    ("Fairbanks", 64.84, -147.72),
    ("Anadyr", 64.73, 177.51),
    ("Norilsk", 69.35, 88.20),
    ("Murmansk", 68.97, 33.08),
    ("Oslo", 59.91, 10.75),
    ("Edinburgh", 55.95, -3.19),
    ("Boulder", 40.01, -105.27),
    ("Tokyo", 35.68, 139.69),
    ("Singapore", 1.35, 103.82),
    ("Quito", -0.18, -78.47),
    ("Nairobi", -1.29, 36.82),
    ("Cape Town", -33.92, 18.42),
    ("Ushuaia", -54.80, -68.30),
    ("Hobart", -42.88, 147.33),
    ("Invercargill", -46.41, 168.35),
    ("Macquarie Island", -54.50, 158.94),
    ("Dumont d'Urville", -66.66, 140.00),
    ("Mawson", -67.60, 62.87),
    ("Davis", -68.58, 77.97),
    ("Syowa", -69.00, 39.58),
    ("Halley", -75.58, -26.66),
    ("McMurdo", -77.85, 166.67),
    ("Dome C", -75.10, 123.35),
    ("near South Pole", -89.99, 139.27),
    ("near North Pole", 89.99, -60.0),
    ("South Pole", -90.0, 0.0),
    ("North Pole", 90.0, 0.0),
    ("lon 359", 45.0, 359.0),
    ("lon -180", -30.0, -180.0),
]
SITE_LAT = np.array([s[1] for s in SITES])
SITE_LON = np.array([s[2] for s in SITES])
AT_POLE = np.abs(SITE_LAT) == 90.0
"""ppigrf 2.1.0 returns NaN there (it divides by sin(colatitude)); the oracle skips them."""
ORACLE_LAT, ORACLE_LON = SITE_LAT[~AT_POLE], SITE_LON[~AT_POLE]

ORACLE_DATES = [
    dt.datetime(1965, 1, 1),
    dt.datetime(1968, 5, 17, 6, 30),
    dt.datetime(1972, 12, 31),
    dt.datetime(1977, 3, 1),
    dt.datetime(1981, 9, 15),
    dt.datetime(1986, 2, 28),
    dt.datetime(1990, 1, 1),
    dt.datetime(1994, 7, 1),
    dt.datetime(1999, 12, 31, 23, 59),
    dt.datetime(2003, 6, 21),
    dt.datetime(2008, 2, 29),
    dt.datetime(2012, 10, 10),
    dt.datetime(2016, 4, 1),
    dt.datetime(2020, 1, 1),
    dt.datetime(2023, 8, 8),
    dt.datetime(2025, 1, 1),
    dt.datetime(2026, 6, 30),
    dt.datetime(2028, 2, 29),
    dt.datetime(2029, 12, 1),
]
ORACLE_ALTITUDES_KM = (0.0, 110.0)


def _relative(a, b):
    return np.abs(a - b) / np.abs(b)


def _angle_difference(a_deg, b_deg):
    return np.abs((a_deg - b_deg + 180.0) % 360.0 - 180.0)


# -- sourced values (IGRF-14, :cite:`IGRF14`, via ppigrf 2.1.0) ---------------------

# (lat, lon, epoch, altitude km, I deg, D deg, F nT or None)
PHYSICS_MD_TABLE = [
    (69.65, 18.96, 2000.0, 0.0, 78.02, 5.07, 52849.0),
    (69.65, 18.96, 2000.0, 110.0, 77.99, 4.45, 50515.0),
    (69.65, 18.96, 2025.0, 0.0, 78.42, 10.82, 53819.0),
    (69.65, 18.96, 2025.0, 110.0, 78.39, 10.18, 51405.0),
    (67.86, 20.22, 2025.0, 0.0, 77.57, 10.87, 53576.0),
    (67.86, 20.22, 2025.0, 110.0, 77.54, 10.26, None),
    (64.84, -147.72, 2000.0, 0.0, 77.11, 24.59, 56852.0),
    (64.84, -147.72, 2000.0, 110.0, 77.11, 24.02, None),
    (64.84, -147.72, 2025.0, 0.0, 76.96, 15.37, 56220.0),
    (64.84, -147.72, 2025.0, 110.0, 76.94, 15.12, 53419.0),
    (65.12, -147.47, 2025.0, 0.0, 77.19, 15.46, None),
    (65.12, -147.47, 2025.0, 110.0, 77.17, 15.21, None),
    (62.45, -114.37, 2000.0, 0.0, 81.68, 24.04, 59774.0),
    (62.45, -114.37, 2000.0, 110.0, 81.52, 23.19, None),
    (62.45, -114.37, 2025.0, 0.0, 80.33, 15.68, 57856.0),
    (62.45, -114.37, 2025.0, 110.0, 80.19, 15.10, 54878.0),
]


@pytest.mark.parametrize(("lat", "lon", "epoch", "alt", "inc", "dec", "total"), PHYSICS_MD_TABLE)
def test_physics_md_table(lat, lon, epoch, alt, inc, dec, total):
    i, d, f = igrf.inclination_declination(lat, lon, alt, epoch)
    assert abs(i - inc) <= ANGLE_TOLERANCE_DEG
    assert abs(d - dec) <= ANGLE_TOLERANCE_DEG
    if total is not None:
        assert abs(f - total) <= INTENSITY_TOLERANCE_REL * total


def test_tromso_in_test_band():
    """IGRF-14: :cite:`IGRF14` test band: Tromsø I = 78.0–78.5° over the IGRF-14 era 2000–2029."""
    years = np.arange(2000.0, 2030.0, 1.0)
    inc = np.array([igrf.inclination_declination(69.65, 18.96, 0.0, y)[0] for y in years])
    assert np.all((inc >= 78.0) & (inc <= 78.5))


def test_ppigrf_own_test_vector():
    """ppigrf's test/test_inclination_declination.py: (-2938.0, 16308.1, -52741.9) nT."""
    i, d, f = igrf.inclination_declination_from_enu(-2938.0, 16308.1, -52741.9)
    assert i == pytest.approx(72.5582, abs=1e-3)
    assert d == pytest.approx(-10.2126, abs=1e-3)
    assert f == pytest.approx(math.sqrt(2938.0**2 + 16308.1**2 + 52741.9**2))


def test_southern_hemisphere_points_up():
    lat = np.array([-42.88, -77.85, -67.60, -54.50, -90.0])  # Hobart, McMurdo, Mawson, Macquarie, pole
    lon = np.array([147.33, 166.67, 62.87, 158.94, 0.0])
    for year in (1965.0, 2000.0, 2025.0, 2029.5):
        i, _, _ = igrf.inclination_declination(lat, lon, 0.0, year)
        assert np.all(i < -60.0)
        _, _, b_u = igrf.field_enu(lat, lon, 110.0, year)
        assert np.all(b_u > 0.0)


def test_northern_auroral_zone_points_down():
    i, _, _ = igrf.inclination_declination(SITE_LAT[:15], SITE_LON[:15], 110.0, 2025.0)
    assert np.all(i > 70.0)


# -- coefficient table and time interpolation --------------------------------------------


def test_read_shc_igrf14():
    model = igrf.read_shc(igrf.IGRF14_PATH)
    assert model.degree_max == 13
    assert model.valid_range == (1900.0, 2030.0)
    np.testing.assert_array_equal(model.epochs, np.arange(1900.0, 2030.1, 5.0))
    assert model.g.shape == model.h.shape == (27, 14, 14)
    assert model.g[-2, 1, 0] == -29350.0  # g_1^0(2025.0)
    assert model.h[-2, 1, 1] == 4545.5  # h_1^1(2025.0)
    # 2030.0 column = 2025.0 + 5 yr x secular variation (IGRF-14 SV of g_1^0: 12.6 nT/yr)
    assert (model.g[-1, 1, 0] - model.g[-2, 1, 0]) / 5.0 == pytest.approx(12.6)
    assert np.all(model.h[:, :, 0] == 0.0)
    assert not model.g.flags.writeable


def test_load_coefficients_is_an_explicit_cache():
    igrf.load_coefficients.cache_clear()
    first = igrf.load_coefficients()
    assert igrf.load_coefficients() is first
    assert igrf.load_coefficients.cache_info().hits >= 1
    with pytest.raises(ValueError):
        first.g[0, 1, 0] = 0.0  # the shared arrays are read-only


def test_linear_in_time_between_and_after_epochs():
    """The field is linear in its coefficients, which are linear in time within an interval."""
    lat, lon = SITE_LAT, SITE_LON
    for t0, t1 in ((1995.0, 2000.0), (2025.0, 2030.0)):
        b0 = np.array(igrf.field_enu(lat, lon, 110.0, t0))
        b1 = np.array(igrf.field_enu(lat, lon, 110.0, t1))
        bmid = np.array(igrf.field_enu(lat, lon, 110.0, 0.5 * (t0 + t1)))
        np.testing.assert_allclose(bmid, 0.5 * (b0 + b1), atol=1e-6)


def test_continuous_across_an_epoch():
    b_before = np.array(igrf.field_enu(SITE_LAT, SITE_LON, 0.0, 2025.0 - 1e-9))
    b_at = np.array(igrf.field_enu(SITE_LAT, SITE_LON, 0.0, 2025.0))
    np.testing.assert_allclose(b_before, b_at, atol=1e-3)


def test_date_forms_agree():
    ref = igrf.field_enu(69.65, 18.96, 110.0, 2025.0)
    utc_plus_one = dt.timezone(dt.timedelta(hours=1))
    for date in (
        dt.date(2025, 1, 1),
        dt.datetime(2025, 1, 1),
        dt.datetime(2025, 1, 1, 1, 0, tzinfo=utc_plus_one),
        np.datetime64("2025-01-01T00:00"),
        2025,
        np.float32(2025.0),
    ):
        np.testing.assert_allclose(igrf.field_enu(69.65, 18.96, 110.0, date), ref, rtol=0, atol=1e-9)
    assert igrf.decimal_year(dt.datetime(2024, 7, 2)) == 2024.5  # leap year: 183 of 366 days
    assert igrf.decimal_year(dt.date(2023, 7, 2)) == pytest.approx(2023 + 182 / 365)


# -- analytic fields through a synthetic model ----------------------------------------------


def _dipole_model(g10=0.0, g11=0.0, h11=0.0):
    g = np.zeros((2, 2, 2))
    h = np.zeros((2, 2, 2))
    g[:, 1, 0], g[:, 1, 1], h[:, 1, 1] = g10, g11, h11
    return igrf.ShcModel(epochs=np.array([2000.0, 2010.0]), g=g, h=h, degree_max=1, valid_range=(2000.0, 2010.0))


def test_axial_dipole_analytic():
    """B_r = 2 (a/r)^3 g10 cos(theta), B_theta = (a/r)^3 g10 sin(theta) (Alken et al. 2021, eq. 1)."""
    g10 = -30000.0
    model = _dipole_model(g10=g10)
    a = igrf.IGRF_REFERENCE_RADIUS
    equatorial, polar = (
        igrf.WGS84_SEMI_MAJOR_AXIS,
        igrf.WGS84_SEMI_MAJOR_AXIS * math.sqrt(1.0 - igrf.WGS84_ECCENTRICITY_SQUARED),
    )
    b_e, b_n, b_u = igrf.field_enu(0.0, [0.0, 77.0, -120.0], 0.0, 2005.0, coefficients=model)
    np.testing.assert_allclose(b_n, -g10 * (a / equatorial) ** 3, rtol=1e-12)
    np.testing.assert_allclose([b_e, b_u], 0.0, atol=1e-9)
    for lat, sign in ((90.0, 1.0), (-90.0, -1.0)):
        b_e, b_n, b_u = igrf.field_enu(lat, [0.0, 45.0, 180.0], 0.0, 2005.0, coefficients=model)
        np.testing.assert_allclose(b_u, sign * 2.0 * g10 * (a / polar) ** 3, rtol=1e-12)
        np.testing.assert_allclose(np.hypot(b_e, b_n), 0.0, atol=1e-8)


def test_equatorial_dipole_at_the_pole():
    """V = a^3 g11 x / r^3 gives B = -g11 (a/r)^3 x-hat at the north pole: exercises P/sin(theta)."""
    g11 = 2000.0
    model = _dipole_model(g11=g11)
    polar = igrf.WGS84_SEMI_MAJOR_AXIS * math.sqrt(1.0 - igrf.WGS84_ECCENTRICITY_SQUARED)
    expected = g11 * (igrf.IGRF_REFERENCE_RADIUS / polar) ** 3
    # north along meridian lon is -(cos lon, sin lon, 0); east is (-sin lon, cos lon, 0)
    b_e, b_n, b_u = igrf.field_enu(90.0, [0.0, 90.0], 0.0, 2000.0, coefficients=model)
    np.testing.assert_allclose(b_n, [expected, 0.0], atol=1e-8 * expected)
    np.testing.assert_allclose(b_e, [0.0, expected], atol=1e-8 * expected)
    np.testing.assert_allclose(b_u, 0.0, atol=1e-8 * expected)


# -- poles, shapes -----------------------------------------------------------------------


@pytest.mark.parametrize("lat", [90.0, -90.0])
def test_poles_finite_and_continuous(lat):
    lon = np.linspace(-180.0, 180.0, 13)
    for alt in (0.0, 110.0, 2000.0):
        b = np.array(igrf.field_enu(lat, lon, alt, 2025.0))
        assert np.all(np.isfinite(b))
        i, d, f = igrf.inclination_declination(lat, lon, alt, 2025.0)
        assert np.all(np.isfinite([i, d, f]))
        # intensity, dip and the horizontal magnitude do not depend on the meridian at the pole
        np.testing.assert_allclose(f, f[0], rtol=1e-12)
        np.testing.assert_allclose(i, i[0], atol=1e-10)
        np.testing.assert_allclose(np.hypot(b[0], b[1]), np.hypot(b[0, 0], b[1, 0]), rtol=1e-9)
        # and the pole is the limit of its neighbourhood along each meridian
        near = lat - math.copysign(1e-6, lat)
        i_near, d_near, f_near = igrf.inclination_declination(near, lon, alt, 2025.0)
        np.testing.assert_allclose(f_near, f, rtol=1e-6)  # 1e-6 deg is 0.1 m of real gradient
        np.testing.assert_allclose(i_near, i, atol=1e-5)
        np.testing.assert_allclose(_angle_difference(d_near, d), 0.0, atol=1e-4)


def test_shapes_broadcast_and_scalars():
    lat = np.linspace(-60.0, 60.0, 6).reshape(2, 3, 1)
    lon = np.array([0.0, 100.0, 200.0, 300.0])
    b_e, b_n, b_u = igrf.field_enu(lat, lon, 110.0, 2010.0)
    assert b_e.shape == b_n.shape == b_u.shape == (2, 3, 4)
    flat = igrf.field_enu(np.broadcast_to(lat, (2, 3, 4)).ravel(), np.tile(lon, 6), 110.0, 2010.0)
    np.testing.assert_array_equal(b_e.ravel(), flat[0])
    i, d, f = igrf.inclination_declination(69.65, 18.96, 0.0, 2025.0)
    assert np.ndim(i) == np.ndim(d) == np.ndim(f) == 0
    assert isinstance(float(i), float)
    empty = igrf.field_enu(np.zeros(0), np.zeros(0), np.zeros(0), 2025.0)
    assert all(b.shape == (0,) for b in empty)


def test_chunked_evaluation_matches_pieces():
    """Positions are evaluated in chunks; results must not depend on where a chunk ends."""
    rng = np.random.default_rng(7)
    count = igrf._CHUNK + 321
    lat, lon = rng.uniform(-90.0, 90.0, count), rng.uniform(-180.0, 180.0, count)
    alt = rng.uniform(-1.0, 2000.0, count)
    whole = np.array(igrf.field_enu(lat, lon, alt, 2021.3))
    cut = count // 3
    halves = (slice(0, cut), slice(cut, None))
    pieces = np.concatenate([np.array(igrf.field_enu(lat[sl], lon[sl], alt[sl], 2021.3)) for sl in halves], axis=1)
    np.testing.assert_allclose(whole, pieces, rtol=0, atol=1e-9)
    assert np.all(np.isfinite(whole))


def test_longitude_wraps():
    a = np.array(igrf.field_enu(45.0, -10.0, 0.0, 2025.0))
    b = np.array(igrf.field_enu(45.0, 350.0, 0.0, 2025.0))
    c = np.array(igrf.field_enu(45.0, 710.0, 0.0, 2025.0))
    np.testing.assert_allclose(a, b, atol=1e-8)
    np.testing.assert_allclose(a, c, atol=1e-8)


# -- bad input ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"lat_deg": np.nan}, ["lat_deg", "nan", "finite"]),
        ({"lat_deg": [10.0, np.inf]}, ["lat_deg", "inf", "finite"]),
        ({"lat_deg": 90.5}, ["lat_deg", "90.5", "[-90, 90]"]),
        ({"lat_deg": [0.0, -91.0, 95.0]}, ["lat_deg", "-91", "[-90, 90]", "2 of 3"]),
        ({"lon_deg": -np.inf}, ["lon_deg", "inf", "finite"]),
        ({"altitude_km": np.nan}, ["altitude_km", "nan", "finite"]),
        ({"altitude_km": -1.5}, ["altitude_km", "-1.5", "[-1, 2000]", "km"]),
        ({"altitude_km": 2000.1}, ["altitude_km", "2000.1", "[-1, 2000]"]),
        ({"lat_deg": "north"}, ["lat_deg", "north"]),
        ({"date": 1899.99}, ["date", "1899.99", "1900.0", "2030.0"]),
        ({"date": dt.date(2030, 1, 2)}, ["date", "2030", "1900.0", "2030.0"]),
        ({"date": np.nan}, ["date", "nan", "finite"]),
        ({"date": "2025-01-01"}, ["date", "2025-01-01", "decimal year"]),
        ({"date": True}, ["date", "True"]),
    ],
)
def test_bad_input_names_parameter_and_range(kwargs, words):
    args = {"lat_deg": 69.65, "lon_deg": 18.96, "altitude_km": 110.0, "date": 2025.0}
    args.update(kwargs)
    for function in (igrf.field_enu, igrf.inclination_declination):
        with pytest.raises(ValueError) as info:
            function(**args)
        message = str(info.value)
        for word in words:
            assert word in message, (word, message)


def test_validity_end_points_accepted():
    for date in (1900.0, dt.date(1900, 1, 1), 2030.0, dt.datetime(2030, 1, 1)):
        assert np.all(np.isfinite(igrf.field_enu(69.65, 18.96, 110.0, date)))
    for alt in igrf.ALTITUDE_RANGE:
        assert np.all(np.isfinite(igrf.field_enu(69.65, 18.96, alt, 2025.0)))


def test_read_shc_rejects_malformed(tmp_path):
    text = igrf.IGRF14_PATH.read_text(encoding="ascii").splitlines()
    short = tmp_path / "short.shc"
    short.write_text("\n".join(text[:-1]) + "\n", encoding="ascii")
    with pytest.raises(ValueError, match="coefficient lines"):
        igrf.read_shc(short)
    cubic = tmp_path / "cubic.shc"
    cubic.write_text("\n".join([*text[:3], "1  13 27 4 1 1900.0 2030.0", *text[4:]]), encoding="ascii")
    with pytest.raises(ValueError, match="spline order"):
        igrf.read_shc(cubic)


# -- ppigrf 2.1.0 as oracle (dev-only; needs pandas) ----------------------------------------


@pytest.fixture(scope="module")
def oracle_grid():
    ppigrf = pytest.importorskip("ppigrf")
    rows = []
    for alt in ORACLE_ALTITUDES_KM:
        # ppigrf takes lon first and returns (n_dates, n_sites) arrays
        be, bn, bu = ppigrf.igrf(ORACLE_LON, ORACLE_LAT, alt, ORACLE_DATES)
        for k, date in enumerate(ORACLE_DATES):
            rows.append((alt, date, np.array([be[k], bn[k], bu[k]])))
    return rows


def test_against_ppigrf(oracle_grid):
    worst = np.zeros(4)
    for alt, date, oracle in oracle_grid:
        ours = np.array(igrf.field_enu(ORACLE_LAT, ORACLE_LON, alt, date))
        i, d, f = igrf.inclination_declination(ORACLE_LAT, ORACLE_LON, alt, date)
        # the oracle's angles through arctan2 (ppigrf's arcsin(Be/H) folds D into [-90, 90])
        i_ref, d_ref, f_ref = igrf.inclination_declination_from_enu(*oracle)
        errors = np.array(
            [
                np.max(np.abs(i - i_ref)),
                np.max(_angle_difference(d, d_ref)),
                np.max(_relative(f, f_ref)),
                np.max(np.abs(ours - oracle)),
            ]
        )
        worst = np.maximum(worst, errors)
    assert worst[0] <= ANGLE_TOLERANCE_DEG, worst
    assert worst[1] <= ANGLE_TOLERANCE_DEG, worst
    assert worst[2] <= INTENSITY_TOLERANCE_REL, worst
    # Same model, same maths: components agree to well under 1 nT; what remains is the
    # time axis (decimal years here, days in ppigrf) and ppigrf's sin(delta) ~ delta.
    assert worst[3] <= 1.0, worst


@pytest.mark.filterwarnings("ignore:'where' used without 'out':UserWarning")
def test_ppigrf_declination_agrees_where_it_is_unfolded(oracle_grid):
    """ppigrf.get_inclination_declination itself, where its arcsin is valid (B_n > 0)."""
    ppigrf = pytest.importorskip("ppigrf")
    for alt, date, oracle in oracle_grid[:: len(ORACLE_DATES) // 3]:
        i_ref, d_ref = ppigrf.get_inclination_declination(*oracle, degrees=True)
        i, d, _ = igrf.inclination_declination(ORACLE_LAT, ORACLE_LON, alt, date)
        north = oracle[1] > 0.0
        np.testing.assert_allclose(i, i_ref, atol=ANGLE_TOLERANCE_DEG)
        np.testing.assert_allclose(d[north], d_ref[north], atol=ANGLE_TOLERANCE_DEG)
