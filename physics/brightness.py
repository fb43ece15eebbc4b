# SPDX-License-Identifier: GPL-3.0-or-later
"""Brightness: altitude profiles of the three lines, column brightness in rayleighs, peaks, and
the energy flux that gives a target 557.7 nm brightness (kR or IBC class).

-   :func:`line_profiles`, :class:`LineProfiles` : q(z), the volume emission rates of the
    three lines (ionization of :mod:`physics.spectra` times the yields of
    :func:`physics.chemistry.line_yields`), their column brightness in rayleighs and peak
    altitudes, for a spectrum.
-   :data:`IBC_CLASSES`, :func:`energy_flux_for_brightness` : the energy flux that gives a
    target 557.7 nm column brightness (kR or IBC class I-IV).

References
----------
-   :cite:`Hunten1956` : the rayleigh, :data:`physics.constants.RAYLEIGH`.
-   :cite:`Solomon1988` : GLOW, whose runs (``tools/data/glow_reference.csv``) give the columns and peaks
    the model is held to; :cite:`Chamberlain1961`, :cite:`WMO2017` : the IBC classes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .atmosphere import AtmosphereTable, resolve_atmosphere
from .chemistry import CALIBRATED, Efficiencies, line_yields
from .constants import LINES

if TYPE_CHECKING:  # annotations only
    from .spectra import Spectrum

__all__ = [
    "LineProfiles",
    "line_profiles",
    "IBC_CLASSES",
    "energy_flux_for_brightness",
]


@dataclass(frozen=True)
class LineProfiles:
    """Altitude profiles of ionization and line emission for one spectrum and energy flux.

    Parameters
    ----------
    altitude_m
        Altitude grid :math:`z` in metres, shape (N,), increasing.
    ionization
        Ion-pair production rate :math:`q(z)` in cm⁻³ s⁻¹, shape (N,).
    ver
        Volume emission rate in photons cm⁻³ s⁻¹, shape (N, 3), lines in the order of
        :data:`physics.constants.LINES`.
    column_rayleigh
        Vertical column brightness of each line in R, :math:`\\int VER\\,dz[cm] / 10^6`
        (trapezoid over the grid), shape (3,).
    peak_altitude_m
        Altitude of each line's largest VER in metres, shape (3,); NaN for a line with no
        light on the grid (zero flux).
    atmosphere
        Name of the atmosphere table.
    spectrum
        The electron spectrum (:mod:`physics.spectra`).
    energy_flux_erg
        Energy flux :math:`Q` in erg cm⁻² s⁻¹.
    """

    altitude_m: np.ndarray
    ionization: np.ndarray
    ver: np.ndarray
    column_rayleigh: np.ndarray
    peak_altitude_m: np.ndarray
    atmosphere: str
    spectrum: object
    energy_flux_erg: float

    def table(self) -> dict[str, np.ndarray]:
        """Column name -> array (altitude in km, q and the three VERs), for printing or CSV.

        Examples
        --------
        The 557.7 nm volume emission rate (photons cm⁻³ s⁻¹) of a 2 keV Maxwellian at
        1 erg cm⁻² s⁻¹, every 10 km from 100 km: brightest near its 110 km peak.

        >>> from physics.spectra import Maxwellian
        >>> t = line_profiles(np.arange(100e3, 151e3, 10e3), Maxwellian(2.0), 1.0).table()
        >>> list(t)
        ['altitude_km', 'q_cm3_s', 'ver_4278_cm3_s', 'ver_5577_cm3_s', 'ver_6300_cm3_s']
        >>> [f"{z:.0f} km: {v:.0f}" for z, v in zip(t["altitude_km"], t["ver_5577_cm3_s"])]
        ['100 km: 88', '110 km: 499', '120 km: 307', '130 km: 154', '140 km: 90', '150 km: 58']
        """
        out = {"altitude_km": self.altitude_m / 1e3, "q_cm3_s": self.ionization}
        for i, line in enumerate(LINES):
            out[f"ver_{line}_cm3_s"] = self.ver[:, i]
        return out


def _check_grid(altitude_m: npt.ArrayLike) -> np.ndarray:
    z = np.asarray(altitude_m, dtype=np.float64)
    if z.ndim != 1 or z.size < 2 or not np.isfinite(z).all() or np.any(np.diff(z) <= 0):
        raise ValueError("altitude_m must be a 1-D, finite, strictly increasing grid of at least 2 altitudes (m)")
    return z


def line_profiles(
    altitude_m: npt.ArrayLike,
    spectrum: Spectrum,
    energy_flux_erg: float,
    table: AtmosphereTable | str | None = None,
    efficiencies: Efficiencies = CALIBRATED,
) -> LineProfiles:
    """Ionization, the three lines' volume emission rates, column brightness and peaks.

    Parameters
    ----------
    altitude_m
        Altitude grid :math:`z` in metres, 1-D, strictly increasing (e.g. 70-500 km). Levels
        outside the atmosphere table get zero ionization and light.
    spectrum
        A spectrum of :mod:`physics.spectra` (``Monoenergetic``, ``Maxwellian``, ``Mixture``).
    energy_flux_erg
        Precipitating energy flux :math:`Q` in erg cm⁻² s⁻¹, finite and ≥ 0.
    table
        Neutral atmosphere (table, name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).
    efficiencies
        The line chemistry's calibrated numbers (:data:`physics.chemistry.CALIBRATED`).

    Returns
    -------
    LineProfiles

    Raises
    ------
    ValueError
        Bad grid, negative or non-finite flux.

    Notes
    -----
    :math:`VER_\\ell(z) = q(z)\\,Y_\\ell(z)` with :math:`q` from the spectrum (Fang 2010 /
    Fang 2008) and the yields :math:`Y_\\ell` of :func:`line_yields`; everything is linear in
    :math:`Q`. Column brightness :math:`I_\\ell = \\int VER_\\ell\\,dz / 10^6` R with
    :math:`dz` in cm (:cite:`Hunten1956`). On 1000 levels this takes ≈ 1.1 ms on one core
    (``bench/light.py``).

    Examples
    --------
    >>> from physics.spectra import Maxwellian
    >>> p = line_profiles(np.arange(70e3, 500e3, 500.0), Maxwellian(2.0), 1.0)
    >>> [int(round(v, -1)) for v in p.column_rayleigh]  # GLOW: 240, 1393, 215 R
    [240, 1380, 260]
    >>> print(f"{p.peak_altitude_m[1] / 1e3:.0f} km")  # GLOW: 113 km
    110 km
    """
    z = _check_grid(altitude_m)
    tab = resolve_atmosphere(table)
    q = spectrum.ionization_rate(z, energy_flux_erg, tab)
    ver = q[:, None] * line_yields(z, tab, efficiencies)
    dz_cm = np.diff(z) * 100.0
    column = 0.5 * ((ver[1:] + ver[:-1]) * dz_cm[:, None]).sum(axis=0) / 1.0e6
    peak = np.where(ver.max(axis=0) > 0, z[np.argmax(ver, axis=0)], np.nan)
    return LineProfiles(z, q, ver, column, peak, tab.name, spectrum, float(energy_flux_erg))


IBC_CLASSES: dict[str, float] = {"I": 1.0e3, "II": 1.0e4, "III": 1.0e5, "IV": 1.0e6}
"""International Brightness Coefficient classes -> 557.7 nm column brightness in R
(1, 10, 100, 1000 kR; :cite:`Chamberlain1961`, :cite:`WMO2017`, conventional)."""

_PROFILE_GRID_M: np.ndarray = np.arange(70e3, 500e3 + 1.0, 250.0)


def energy_flux_for_brightness(
    spectrum: Spectrum,
    target_kr: float | None = None,
    ibc: str | int | None = None,
    table: AtmosphereTable | str | None = None,
) -> float:
    """Energy flux (erg cm⁻² s⁻¹) that gives a target 557.7 nm vertical column brightness.

    Parameters
    ----------
    spectrum
        A spectrum of :mod:`physics.spectra`.
    target_kr
        Target 557.7 nm column brightness :math:`I_{5577}` in kR, finite and ≥ 0.
    ibc
        Or an IBC class: ``"I"``-``"IV"`` or 1-4 (:data:`IBC_CLASSES`). Give exactly one of
        ``target_kr`` and ``ibc``.
    table
        Neutral atmosphere (table, name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).

    Returns
    -------
    float
        :math:`Q = I_{target} / I_{5577}(Q = 1)`; light is linear in :math:`Q`, so this is
        exact for the model (column on a 70-500 km, 250 m grid, the shipped tables' span).

    Examples
    --------
    >>> from physics.spectra import Maxwellian
    >>> q = energy_flux_for_brightness(Maxwellian(2.0), ibc="II")
    >>> print(f"{q:.2f} erg cm-2 s-1")
    7.27 erg cm-2 s-1
    """
    if (target_kr is None) == (ibc is None):
        raise ValueError("give exactly one of target_kr (kR of 557.7 nm) and ibc (I, II, III, IV)")
    if ibc is not None:
        numbered: dict[object, str] = {1: "I", 2: "II", 3: "III", 4: "IV"}
        key = ibc if isinstance(ibc, bool) else numbered.get(ibc, ibc)
        name = key.strip().upper() if isinstance(key, str) else None
        if name is None or name not in IBC_CLASSES:
            raise ValueError(f"ibc = {ibc!r} is invalid; it must be one of I, II, III, IV (or 1-4)")
        target_r = IBC_CLASSES[name]
    else:
        assert target_kr is not None  # exactly one of the two was given (checked above)
        t = float(target_kr)
        if not (np.isfinite(t) and t >= 0):
            raise ValueError(f"target_kr = {target_kr!r} is out of range; valid range [0, inf) kR")
        target_r = 1.0e3 * t
    unit = line_profiles(_PROFILE_GRID_M, spectrum, 1.0, table).column_rayleigh[1]
    if not unit > 0:
        raise ValueError(f"{spectrum!r} makes no 557.7 nm light on {resolve_atmosphere(table).name}")
    return target_r / unit
