# SPDX-License-Identifier: GPL-3.0-or-later
"""Earth's main magnetic field from the International Geomagnetic Reference Field, in numpy.

A pure-numpy evaluation of IGRF-14 (degree and order 13, 1900.0–2030.0) at geodetic
positions, so the extension needs neither ppigrf nor pandas at run time. The
coefficient table ships as ``physics/data/IGRF14.shc`` (see ``physics/data/README.md``).

Public functions
----------------
-   :func:`field_enu` : main-field vector :math:`(B_e, B_n, B_u)` in nT, geodetic
    east/north/up, at geodetic latitude, longitude and altitude.
-   :func:`inclination_declination` : inclination :math:`I`, declination :math:`D`
    (degrees) and total intensity :math:`F` (nT).
-   :func:`inclination_declination_from_enu` : the same angles from given
    :math:`(B_e, B_n, B_u)` components.
-   :func:`decimal_year` : a ``datetime.date``/``datetime.datetime`` or a decimal
    year as a decimal year.
-   :func:`read_shc` : parse a ``.shc`` coefficient file into :class:`ShcModel`
    (no caching).
-   :func:`load_coefficients` : :func:`read_shc` behind an explicit, bounded
    ``functools.lru_cache`` keyed on the file path.

References
----------
-   :cite:`IGRF14` : International Association of Geomagnetism and Aeronomy (2024).
    IGRF-14 [Data set]. Zenodo. doi:10.5281/zenodo.14012302
-   :cite:`Alken2021` : Alken, P., Thébault, E., Beggan, C. D., et al. (2021).
    International Geomagnetic Reference Field: the thirteenth generation. Earth,
    Planets and Space, 73, 49. doi:10.1186/s40623-020-01288-x (the defining
    equations, unchanged in IGRF-14).
-   :cite:`Wertz1978` : Wertz, J. R. (Ed.) (1978). Spacecraft Attitude
    Determination and Control, Appendix H. D. Reidel. (Recursion for the
    Schmidt semi-normalised associated Legendre functions.)
-   :cite:`NIMA2000` : National Imagery and Mapping Agency (2000). Department of
    Defense World Geodetic System 1984, TR8350.2, 3rd ed. (WGS84 ellipsoid.)
-   :cite:`Laundal2021` : Laundal, K. M. et al. ppigrf 2.1.0, Pure Python IGRF,
    https://github.com/IAGA-VMOD/ppigrf (MIT): the dev-only test oracle whose
    conventions this module follows.
"""

from __future__ import annotations

import datetime as _dt
import functools
import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

__all__ = [
    "IGRF14_PATH",
    "IGRF_REFERENCE_RADIUS",
    "WGS84_SEMI_MAJOR_AXIS",
    "WGS84_ECCENTRICITY_SQUARED",
    "LATITUDE_RANGE",
    "ALTITUDE_RANGE",
    "ShcModel",
    "read_shc",
    "load_coefficients",
    "decimal_year",
    "field_enu",
    "inclination_declination",
    "inclination_declination_from_enu",
]

# What a date may be given as (see decimal_year).
DateLike: TypeAlias = _dt.date | _dt.datetime | np.datetime64 | float

IGRF14_PATH: Path = Path(__file__).resolve().parent / "data" / "IGRF14.shc"
"""Path of the shipped IGRF-14 coefficient table (``.shc``), :cite:`IGRF14`."""

IGRF_REFERENCE_RADIUS: float = 6371.2
"""Geomagnetic reference radius :math:`a` in kilometres (IGRF convention), :cite:`Alken2021`."""

WGS84_SEMI_MAJOR_AXIS: float = 6378.137
"""WGS84 equatorial radius :math:`A` in kilometres, :cite:`NIMA2000`."""

WGS84_ECCENTRICITY_SQUARED: float = 0.00669437999014
"""WGS84 first eccentricity squared :math:`e^2` (dimensionless), :cite:`NIMA2000`."""

LATITUDE_RANGE: tuple[float, float] = (-90.0, 90.0)
"""Valid geodetic latitude :math:`\\varphi` in degrees (inclusive)."""

ALTITUDE_RANGE: tuple[float, float] = (-1.0, 2000.0)
"""Valid altitude above the WGS84 ellipsoid :math:`h` in kilometres (inclusive).

The IGRF describes the internal field and holds above the surface; the upper
bound keeps it in the low-Earth region where external fields stay small
compared with the auroral use of this module (100–600 km)."""


@dataclass(frozen=True)
class ShcModel:
    """A spherical-harmonic main-field model read from a ``.shc`` file.

    Attributes
    ----------
    epochs
        Decimal years :math:`t_k` of the coefficient snapshots, shape (K,), increasing.
    g, h
        Schmidt semi-normalised Gauss coefficients :math:`g_n^m, h_n^m` in nT,
        shape (K, N + 1, N + 1), indexed ``[k, n, m]``; zero where undefined
        (``m > n``, ``n = 0``, ``h_n^0``). Read-only.
    degree_max
        Maximum degree :math:`N` of the expansion.
    valid_range
        ``(start, end)`` decimal years of validity stated in the file header.
    """

    epochs: np.ndarray
    g: np.ndarray
    h: np.ndarray
    degree_max: int
    valid_range: tuple[float, float]


def read_shc(path: str | Path) -> ShcModel:
    """Parse a ``.shc`` (spherical harmonic coefficient) file; no caching.

    Parameters
    ----------
    path
        File in the ESA Swarm ``.shc`` format: ``#`` comment lines, then a
        header ``N_MIN N_MAX N_TIMES SPLINE_ORDER N_STEPS [START END]``, a line
        of ``N_TIMES`` epochs (decimal years), and one line ``n m c(t_1) ...
        c(t_K)`` per coefficient, ``m < 0`` standing for :math:`h_n^{|m|}`.

    Returns
    -------
    ShcModel
        The coefficients, read-only.

    Raises
    ------
    ValueError
        If the file is malformed (wrong counts, spline order other than linear,
        epochs not increasing, validity outside the epochs).

    Notes
    -----
    In IGRF-14 the last column (2030.0) is the 2025.0 main field plus five
    years of the predictive secular variation, so linear interpolation between
    the last two columns *is* the IGRF's linear extrapolation with the secular
    variation up to the end of validity.

    Examples
    --------
    >>> model = read_shc(IGRF14_PATH)
    >>> model.degree_max, model.valid_range, float(model.g[-2, 1, 0])
    (13, (1900.0, 2030.0), -29350.0)
    """
    path = Path(path)
    lines = [
        line.split()
        for line in path.read_text(encoding="ascii").splitlines()
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if len(lines) < 3:
        raise ValueError(f"{path}: too few lines for a .shc file")
    header = lines[0]
    n_min, n_max, n_times, spline_order = (int(v) for v in header[:4])
    if spline_order != 2:
        raise ValueError(f"{path}: spline order {spline_order} is not supported (only 2, piecewise linear)")
    epochs = np.array([float(v) for v in lines[1]], dtype=np.float64)
    if epochs.size != n_times or np.any(np.diff(epochs) <= 0.0):
        raise ValueError(f"{path}: expected {n_times} increasing epochs, got {epochs.tolist()}")
    if len(header) >= 7:
        valid_range = (float(header[5]), float(header[6]))
    else:
        valid_range = (float(epochs[0]), float(epochs[-1]))
    if valid_range[0] < epochs[0] or valid_range[1] > epochs[-1]:
        raise ValueError(
            f"{path}: validity {valid_range} extends beyond the epochs "
            f"{epochs[0]}..{epochs[-1]}; extrapolation is not supported"
        )

    g = np.zeros((n_times, n_max + 1, n_max + 1), dtype=np.float64)
    h = np.zeros_like(g)
    expected = (n_max + 1) ** 2 - n_min**2
    rows = lines[2:]
    if len(rows) != expected:
        raise ValueError(f"{path}: expected {expected} coefficient lines, got {len(rows)}")
    for row in rows:
        n, m = int(row[0]), int(row[1])
        values = np.array([float(v) for v in row[2:]], dtype=np.float64)
        if values.size != n_times or not (n_min <= n <= n_max) or abs(m) > n:
            raise ValueError(f"{path}: bad coefficient line {' '.join(row)!r}")
        if m >= 0:
            g[:, n, m] = values
        else:
            h[:, n, -m] = values
    for array in (epochs, g, h):
        array.setflags(write=False)
    return ShcModel(epochs=epochs, g=g, h=h, degree_max=n_max, valid_range=valid_range)


@functools.lru_cache(maxsize=4)
def load_coefficients(path: str | Path = IGRF14_PATH) -> ShcModel:
    """:func:`read_shc` behind an explicit cache keyed on ``path``.

    The table is read once per path per process (at most four paths are kept);
    the returned arrays are read-only, so sharing them is safe. Tests and
    callers can inspect or reset the cache with ``load_coefficients.cache_info()``
    and ``load_coefficients.cache_clear()``; pass a :class:`ShcModel` as
    ``coefficients`` to :func:`field_enu` to bypass it entirely.

    Parameters
    ----------
    path
        ``.shc`` file; the shipped IGRF-14 table by default.

    Returns
    -------
    ShcModel
    """
    return read_shc(path)


def decimal_year(date: DateLike) -> float:
    """A date as a decimal year.

    Parameters
    ----------
    date
        ``datetime.datetime`` (a time-zone-aware one is converted to UTC first),
        ``datetime.date`` (taken at 00:00), ``numpy.datetime64``, or a real
        number already in decimal years.

    Returns
    -------
    float
        :math:`y + (t - t_y) / (t_{y+1} - t_y)` where :math:`t_y` is 1 January
        of year :math:`y`, so that leap years are respected.

    Raises
    ------
    ValueError
        If ``date`` is of another type or not finite.

    Examples
    --------
    >>> import datetime
    >>> decimal_year(datetime.date(2025, 1, 1)), decimal_year(datetime.datetime(2024, 7, 2))
    (2025.0, 2024.5)
    """
    if isinstance(date, np.datetime64):
        date = date.astype("datetime64[us]").item()
    if isinstance(date, _dt.datetime):
        if date.tzinfo is not None:
            date = date.astimezone(_dt.UTC).replace(tzinfo=None)
        start = _dt.datetime(date.year, 1, 1)
        end = _dt.datetime(date.year + 1, 1, 1)
        return date.year + (date - start) / (end - start)
    if isinstance(date, _dt.date):
        first = _dt.date(date.year, 1, 1)
        last = _dt.date(date.year + 1, 1, 1)
        return date.year + (date - first).days / (last - first).days
    if isinstance(date, numbers.Real) and not isinstance(date, bool):
        value = float(date)
        if not math.isfinite(value):
            raise ValueError(f"date must be a finite decimal year; got {date!r}")
        return value
    raise ValueError(
        "date must be a datetime.date, datetime.datetime, numpy.datetime64 or a decimal "
        f"year (float); got {date!r} of type {type(date).__name__}"
    )


def _coefficients_at(model: ShcModel, date: DateLike) -> tuple[np.ndarray, np.ndarray]:
    """Gauss coefficients :math:`g_n^m, h_n^m` (nT) at ``date``, linear in time."""
    year = decimal_year(date)
    start, end = model.valid_range
    if not (start <= year <= end):
        raise ValueError(
            f"date must lie in the model's validity {start:.1f}–{end:.1f} (decimal years); got {date!r} (= {year:.4f})"
        )
    epochs = model.epochs
    k = int(np.clip(np.searchsorted(epochs, year, side="right") - 1, 0, epochs.size - 2))
    w = (year - epochs[k]) / (epochs[k + 1] - epochs[k])
    g = (1.0 - w) * model.g[k] + w * model.g[k + 1]
    h = (1.0 - w) * model.h[k] + w * model.h[k + 1]
    return g, h


def _as_checked_array(value: npt.ArrayLike, name: str, unit: str, valid: tuple[float, float] | None) -> np.ndarray:
    """``value`` as a float64 array; ValueError naming ``name`` if non-finite or out of range."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number or an array of them; got {value!r}") from None
    bad = ~np.isfinite(array)
    if np.any(bad):
        raise ValueError(
            f"{name} must be finite ({unit}); got {float(array[bad].flat[0])!r} "
            f"({int(bad.sum())} of {array.size} values non-finite)"
        )
    if valid is not None:
        lo, hi = valid
        bad = (array < lo) | (array > hi)
        if np.any(bad):
            raise ValueError(
                f"{name} must be in [{lo:g}, {hi:g}] {unit}; got {array[bad].flat[0]:g} "
                f"({int(bad.sum())} of {array.size} values out of range)"
            )
    return array


def _geodetic_to_geocentric(
    lat_rad: np.ndarray, h_km: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Geocentric radius (km), sine and cosine of the geocentric colatitude, and
    cosine/sine of :math:`\\delta = \\varphi - \\varphi_c`, the angle from the geocentric
    to the geodetic vertical, for WGS84 geodetic latitude and altitude."""
    sin_lat, cos_lat = np.sin(lat_rad), np.cos(lat_rad)
    a, e2 = WGS84_SEMI_MAJOR_AXIS, WGS84_ECCENTRICITY_SQUARED
    prime_vertical = a / np.sqrt(1.0 - e2 * sin_lat**2)
    p = (prime_vertical + h_km) * cos_lat  # distance from the rotation axis
    z = (prime_vertical * (1.0 - e2) + h_km) * sin_lat
    r = np.hypot(p, z)
    sin_theta, cos_theta = p / r, z / r  # geocentric colatitude theta
    # delta = lat - (pi/2 - theta): cos and sin by the angle-difference identities.
    cos_delta = cos_lat * sin_theta + sin_lat * cos_theta
    sin_delta = sin_lat * sin_theta - cos_lat * cos_theta
    return r, sin_theta, cos_theta, cos_delta, sin_delta


def _schmidt_factors(degree_max: int) -> np.ndarray:
    """Schmidt semi-normalisation factors :math:`S_n^m` (Gauss to Schmidt), :cite:`Wertz1978`."""
    s = np.zeros((degree_max + 1, degree_max + 1))
    s[0, 0] = 1.0
    for n in range(1, degree_max + 1):
        s[n, 0] = s[n - 1, 0] * (2.0 * n - 1.0) / n
        for m in range(1, n + 1):
            s[n, m] = s[n, m - 1] * math.sqrt((n - m + 1) * (2.0 if m == 1 else 1.0) / (n + m))
    return s


_CHUNK: int = 1 << 12
"""Positions evaluated together in :func:`_field_geocentric`; bounds its memory to
about ten arrays of ``(N + 1) x _CHUNK`` floats (a few MB for N = 13); 4096 was the
fastest of 1024–16384 on 10⁴ positions."""


def _field_geocentric(
    g: np.ndarray,
    h: np.ndarray,
    r: np.ndarray,
    sin_t: np.ndarray,
    cos_t: np.ndarray,
    lon_rad: np.ndarray,
    degree_max: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:math:`(B_r, B_\\theta, B_\\phi)` in nT from the potential's gradient, :cite:`Alken2021` eq. 1.

    Evaluated in chunks of :data:`_CHUNK` positions; see :func:`_field_geocentric_chunk`.
    """
    out = [np.empty_like(r) for _ in range(3)]
    for lo in range(0, r.size, _CHUNK):
        part = slice(lo, lo + _CHUNK)
        for target, value in zip(
            out,
            _field_geocentric_chunk(g, h, r[part], sin_t[part], cos_t[part], lon_rad[part], degree_max),
        ):
            target[part] = value
    return out[0], out[1], out[2]


def _field_geocentric_chunk(
    g: np.ndarray,
    h: np.ndarray,
    r: np.ndarray,
    sin_t: np.ndarray,
    cos_t: np.ndarray,
    lon_rad: np.ndarray,
    degree_max: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The field at one chunk of positions.

    One pass over the degrees n; for each, the recursion of :cite:`Wertz1978` runs
    for all orders m at once (rows of ``(N + 1, positions)`` arrays) for the
    Gauss-normalised :math:`P_n^m`, :math:`dP_n^m/d\\theta` and :math:`P_n^m/\\sin\\theta`.
    The last is run from :math:`P_1^1/\\sin\\theta = 1`, so :math:`B_\\phi` never
    divides by :math:`\\sin\\theta` and stays finite at the poles.
    """
    n_max = degree_max
    schmidt = _schmidt_factors(n_max)
    m = np.arange(n_max + 1, dtype=np.float64)
    cos_m = np.cos(m[:, None] * lon_rad)  # cos(m phi), rows m
    sin_m = np.sin(m[:, None] * lon_rad)
    npos = r.size
    # Gauss-normalised P, dP/dtheta and P/sin(theta) of degree n - 1 (rows m = 0..n-1)
    # and n - 2; rows only where m <= degree, as P_n^m = 0 for m > n.
    p1, dp1, q1 = np.ones((1, npos)), np.zeros((1, npos)), np.zeros((1, npos))
    p2 = dp2 = q2 = np.zeros((0, npos))
    ratio = IGRF_REFERENCE_RADIUS / r
    ratio_pow = ratio * ratio
    b_r, b_t, b_p = np.zeros(npos), np.zeros(npos), np.zeros(npos)
    for n in range(1, n_max + 1):
        ratio_pow = ratio_pow * ratio  # (a/r)^(n+2)
        p, dp, q = np.empty((n + 1, npos)), np.empty((n + 1, npos)), np.empty((n + 1, npos))
        # m < n: P_n^m = cos P_{n-1}^m - K_n^m P_{n-2}^m, K_n^{n-1} = 0 (and derivatives)
        np.multiply(cos_t, p1, out=p[:n])
        np.multiply(cos_t, dp1, out=dp[:n])
        dp[:n] -= sin_t * p1
        np.multiply(cos_t, q1, out=q[:n])
        if n > 1:
            k = (((n - 1) ** 2 - m[: n - 1] ** 2) / ((2 * n - 1) * (2 * n - 3)))[:, None]
            p[: n - 1] -= k * p2
            dp[: n - 1] -= k * dp2
            q[: n - 1] -= k * q2
        # m = n: P_n^n = sin P_{n-1}^{n-1}; P_1^1 / sin = 1 starts the regular P/sin
        np.multiply(sin_t, p1[n - 1], out=p[n])
        np.multiply(sin_t, dp1[n - 1], out=dp[n])
        dp[n] += cos_t * p1[n - 1]
        if n == 1:
            q[n] = 1.0
        else:
            np.multiply(sin_t, q1[n - 1], out=q[n])
        q[0] = 0.0  # P_n^0 / sin is never used (it multiplies m = 0)
        p2, dp2, q2, p1, dp1, q1 = p1, dp1, q1, p, dp, q
        # Schmidt semi-normalisation folded into the coefficients
        gs = (schmidt[n, : n + 1] * g[n, : n + 1])[:, None]
        hs = (schmidt[n, : n + 1] * h[n, : n + 1])[:, None]
        c, s = cos_m[: n + 1], sin_m[: n + 1]
        a = gs * c + hs * s  # g cos(m phi) + h sin(m phi)
        b = m[: n + 1, None] * (hs * c - gs * s)
        b_r += ((n + 1) * ratio_pow) * np.einsum("mp,mp->p", p, a)
        b_t -= ratio_pow * np.einsum("mp,mp->p", dp, a)
        b_p -= ratio_pow * np.einsum("mp,mp->p", q, b)
    return b_r, b_t, b_p


def field_enu(
    lat_deg: npt.ArrayLike,
    lon_deg: npt.ArrayLike,
    altitude_km: npt.ArrayLike,
    date: DateLike,
    *,
    coefficients: ShcModel | None = None,
) -> tuple[Any, Any, Any]:
    """IGRF main-field vector in geodetic east, north and up components.

    Parameters
    ----------
    lat_deg
        Geodetic (WGS84) latitude :math:`\\varphi` in degrees, [-90, 90]; array-like.
    lon_deg
        Longitude :math:`\\lambda` in degrees east, any finite value; array-like.
    altitude_km
        Height :math:`h` above the WGS84 ellipsoid in kilometres, [-1, 2000]; array-like.
    date
        ``datetime.date``, ``datetime.datetime`` or decimal year in the model's
        validity (1900.0–2030.0 for IGRF-14); one date for all positions.
    coefficients
        Model to evaluate; :func:`load_coefficients` () (IGRF-14) by default.

    Returns
    -------
    tuple of numpy.ndarray
        :math:`(B_e, B_n, B_u)` in nT, each of the broadcast shape of the
        positions (numpy scalars for scalar input).

    Raises
    ------
    ValueError
        If a position is non-finite or out of range, or ``date`` is outside the
        validity, naming the parameter, its value and the valid range.

    Notes
    -----
    -   The coefficients are interpolated linearly in decimal years between the
        five-yearly epochs; after 2025.0 this is the IGRF-14 predictive secular
        variation (see :func:`read_shc`). ppigrf interpolates linearly in days;
        the two differ by under a day of secular change.
    -   The geodetic position is converted to geocentric through Earth-centred
        Cartesian coordinates, and the field is rotated back by the exact angle
        :math:`\\delta` between the geocentric and geodetic verticals (ppigrf
        uses :math:`\\sin\\delta` in place of :math:`\\delta`, which differs by
        below :math:`10^{-8}` rad).
    -   At the poles east and north follow the meridian ``lon_deg`` (the limit
        along it), so :math:`B_e, B_n` depend on ``lon_deg`` there while the
        horizontal intensity, :math:`B_u` and :math:`F` do not; no NaN arises.

    References
    ----------
    :cite:`IGRF14`, :cite:`Alken2021`, :cite:`Wertz1978`, :cite:`NIMA2000`

    Examples
    --------
    >>> be, bn, bu = field_enu(69.65, 18.96, 0.0, 2025.0)  # Tromso
    >>> round(float(np.sqrt(be**2 + bn**2 + bu**2)), -1)
    53820.0
    """
    model = load_coefficients() if coefficients is None else coefficients
    lat = _as_checked_array(lat_deg, "lat_deg", "degrees", LATITUDE_RANGE)
    lon = _as_checked_array(lon_deg, "lon_deg", "degrees", None)
    alt = _as_checked_array(altitude_km, "altitude_km", "km", ALTITUDE_RANGE)
    g, h = _coefficients_at(model, date)

    lat, lon, alt = np.broadcast_arrays(lat, lon, alt)
    shape = lat.shape
    lat_rad = np.radians(lat.ravel())
    lon_rad = np.radians(lon.ravel())
    r, sin_t, cos_t, cos_d, sin_d = _geodetic_to_geocentric(lat_rad, alt.ravel())
    b_r, b_t, b_p = _field_geocentric(g, h, r, sin_t, cos_t, lon_rad, model.degree_max)

    b_e = b_p
    b_n = -cos_d * b_t - sin_d * b_r
    b_u = -sin_d * b_t + cos_d * b_r
    e, n, u = (b.reshape(shape)[()] for b in (b_e, b_n, b_u))
    return e, n, u


def inclination_declination(
    lat_deg: npt.ArrayLike,
    lon_deg: npt.ArrayLike,
    altitude_km: npt.ArrayLike,
    date: DateLike,
    *,
    coefficients: ShcModel | None = None,
) -> tuple[Any, Any, Any]:
    """IGRF inclination, declination and total intensity.

    Parameters
    ----------
    lat_deg, lon_deg, altitude_km, date, coefficients
        As for :func:`field_enu`.

    Returns
    -------
    tuple of numpy.ndarray
        Inclination :math:`I = \\arctan2(-B_u, H)` in degrees, positive when the
        field points downward (northern hemisphere); declination
        :math:`D = \\arctan2(B_e, B_n)` in degrees, positive east of geodetic
        north, in (-180, 180]; total intensity :math:`F` in nT.

    Notes
    -----
    :math:`D` uses ``arctan2`` and so stays right where the horizontal field
    points south of east-west (near the dip poles), where ppigrf's
    ``arcsin(Be / H)`` folds it into [-90, 90]. Where :math:`H = 0` exactly,
    :math:`I = \\pm 90` and :math:`D = 0`.

    Examples
    --------
    >>> i, d, f = inclination_declination(69.65, 18.96, 0.0, 2025.0)  # Tromso
    >>> round(float(i), 2), round(float(d), 2), round(float(f), -1)
    (78.42, 10.82, 53820.0)
    """
    b_e, b_n, b_u = field_enu(lat_deg, lon_deg, altitude_km, date, coefficients=coefficients)
    return inclination_declination_from_enu(b_e, b_n, b_u)


def inclination_declination_from_enu(
    b_e: npt.ArrayLike, b_n: npt.ArrayLike, b_u: npt.ArrayLike
) -> tuple[Any, Any, Any]:
    """Inclination, declination and total intensity of a field given in east/north/up.

    Parameters
    ----------
    b_e, b_n, b_u
        Field components :math:`B_e, B_n, B_u` (any one unit, e.g. nT); array-like,
        broadcast together.

    Returns
    -------
    tuple of numpy.ndarray
        :math:`I` and :math:`D` in degrees and :math:`F` in the unit of the input;
        see :func:`inclination_declination`.

    Examples
    --------
    >>> i, d, f = inclination_declination_from_enu(-2938.0, 16308.1, -52741.9)
    >>> round(float(i), 3), round(float(d), 3)  # ppigrf's test vector: 72.5582, -10.2126
    (72.558, -10.213)
    """
    b_e, b_n, b_u = (np.asarray(b, dtype=np.float64) for b in (b_e, b_n, b_u))
    horizontal = np.hypot(b_e, b_n)
    inclination = np.degrees(np.arctan2(-b_u, horizontal))
    declination = np.degrees(np.arctan2(b_e, b_n))
    total = np.hypot(horizontal, b_u)
    return inclination[()], declination[()], total[()]
