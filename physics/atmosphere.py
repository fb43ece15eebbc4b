# SPDX-License-Identifier: GPL-3.0-or-later
"""Tabulated neutral atmosphere: N₂, O₂, O number densities and temperature vs altitude.

The light model (:mod:`physics.emission`) needs the quenchers of O(¹S) and O(¹D) and the
temperature of their rate coefficients. This module holds one named table and one
interpolator; a later NRLMSIS-derived table (issue 4) plugs in as another
:class:`AtmosphereTable` without touching its callers.

-   :data:`USSA76` : U.S. Standard Atmosphere 1976, 90-400 km.
-   :func:`atmosphere_at` : number densities and temperature at given altitudes,
    log-linear in altitude (exact for an exponential atmosphere between nodes).
-   :func:`mass_density` : mass density from the number densities.

References
----------
-   :cite:`NASA1976` : NOAA, NASA, USAF (1976). U.S. Standard Atmosphere, 1976.
    NASA-TM-X-74335, Table VIII pp. 210-215 (number densities) and Table I (kinetic
    temperature), as transcribed in ``rayference/ussa1976:tests/test_core.py`` (commit
    1a045a9); see ``shared/reference/physics.md`` §4.2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "AtmosphereTable",
    "USSA76",
    "ATMOSPHERES",
    "atmosphere_at",
    "mass_density",
    "MASS_N2",
    "MASS_O2",
    "MASS_O",
]

_AMU: float = 1.660_539_066_60e-27
"""Atomic mass constant in kg (CODATA 2018)."""

MASS_N2: float = 28.0134 * _AMU
"""Mass of an N₂ molecule in kg."""

MASS_O2: float = 31.9988 * _AMU
"""Mass of an O₂ molecule in kg."""

MASS_O: float = 15.9994 * _AMU
"""Mass of an O atom in kg."""


@dataclass(frozen=True)
class AtmosphereTable:
    """A neutral atmosphere tabulated at a few altitudes.

    Parameters
    ----------
    name
        Model name with source and year, e.g. ``"USSA 1976"``.
    altitude_m
        Node altitudes :math:`z` of the densities in metres, strictly increasing.
    n_n2, n_o2, n_o
        Number densities of N₂, O₂ and O at ``altitude_m`` in m⁻³.
    temperature_altitude_m
        Node altitudes of the temperature in metres (may differ from ``altitude_m``).
    temperature_k
        Kinetic temperature :math:`T` in kelvin at ``temperature_altitude_m``.

    Notes
    -----
    The valid range is the span of ``altitude_m``; outside it :func:`atmosphere_at` returns
    NaN so callers decide explicitly what "no atmosphere known" means (the emission model
    emits nothing there).
    """

    name: str
    altitude_m: np.ndarray
    n_n2: np.ndarray
    n_o2: np.ndarray
    n_o: np.ndarray
    temperature_altitude_m: np.ndarray
    temperature_k: np.ndarray

    @property
    def altitude_range_m(self) -> tuple[float, float]:
        """Lowest and highest tabulated altitude in metres."""
        return float(self.altitude_m[0]), float(self.altitude_m[-1])


_KM = 1000.0
_CM3 = 1.0e6  # cm⁻³ -> m⁻³

USSA76: AtmosphereTable = AtmosphereTable(
    name="USSA 1976",
    altitude_m=np.array([90, 100, 110, 120, 150, 200, 300, 400], dtype=np.float64) * _KM,
    n_n2=np.array([5.547e13, 9.210e12, 1.641e12, 3.726e11, 3.124e10, 2.925e9, 9.593e7, 4.669e6]) * _CM3,
    n_o2=np.array([1.479e13, 2.151e12, 2.621e11, 4.395e10, 2.750e9, 1.918e8, 3.942e6, 1.252e5]) * _CM3,
    n_o=np.array([2.443e11, 4.298e11, 2.303e11, 9.275e10, 1.780e10, 4.050e9, 5.443e8, 9.584e7]) * _CM3,
    temperature_altitude_m=np.array([90, 100, 110, 120, 130, 200, 500], dtype=np.float64) * _KM,
    temperature_k=np.array([186.87, 195.08, 240.0, 360.0, 469.27, 854.56, 999.24]),
)
"""U.S. Standard Atmosphere 1976 (:cite:`NASA1976`, Table VIII), 90-400 km; densities in m⁻³,
temperature in K. Provisional: issue 4 replaces it with NRLMSIS 2.1 tables."""

ATMOSPHERES: dict[str, AtmosphereTable] = {"USSA 1976": USSA76}
"""Registry of the named atmosphere tables."""


def atmosphere_at(
    altitude_m: np.ndarray, table: AtmosphereTable = USSA76
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Number densities of N₂, O₂, O and temperature at the given altitudes.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` above the spherical Earth in metres, any shape.
    table
        The tabulated atmosphere, :data:`USSA76` by default.

    Returns
    -------
    tuple of numpy.ndarray
        ``(n_n2, n_o2, n_o, temperature)``: number densities in m⁻³ and kinetic temperature
        in K, each of ``altitude_m``'s shape. NaN outside the table's altitude range and for
        non-finite altitudes.

    Notes
    -----
    Densities are interpolated linearly in :math:`\\ln n` against altitude (piecewise
    exponential, i.e. a constant scale height between nodes); temperature linearly.

    References
    ----------
    :cite:`NASA1976`

    Examples
    --------
    >>> n_n2, n_o2, n_o, t = atmosphere_at(np.array([100e3, 105e3]))
    >>> print(f"{n_n2[0]:.4g}")
    9.21e+18
    >>> bool(n_n2[1] < n_n2[0])
    True
    """
    z = np.asarray(altitude_m, dtype=np.float64)
    lo, hi = table.altitude_range_m
    inside = np.isfinite(z) & (z >= lo) & (z <= hi)
    zc = np.where(inside, z, lo)
    out = []
    for n in (table.n_n2, table.n_o2, table.n_o):
        v = np.exp(np.interp(zc, table.altitude_m, np.log(n)))
        out.append(np.where(inside, v, np.nan))
    t = np.interp(zc, table.temperature_altitude_m, table.temperature_k)
    out.append(np.where(inside, t, np.nan))
    return out[0], out[1], out[2], out[3]


def mass_density(altitude_m: np.ndarray, table: AtmosphereTable = USSA76) -> np.ndarray:
    """Mass density :math:`\\rho` of N₂ + O₂ + O in kg m⁻³ (NaN outside the table).

    Examples
    --------
    >>> rho = mass_density(np.array([100e3]))
    >>> bool(4e-7 < rho[0] < 6e-7)
    True
    """
    n_n2, n_o2, n_o, _ = atmosphere_at(altitude_m, table)
    return n_n2 * MASS_N2 + n_o2 * MASS_O2 + n_o * MASS_O
