# SPDX-License-Identifier: GPL-3.0-or-later
"""Energy deposition of precipitating electrons vs altitude (Fang et al. 2010 monoenergetic,
Fang et al. 2008 Maxwellian).

-   :func:`fang2010_coefficients` : the :math:`C_1..C_8` of eq. (5) for an energy.
-   :func:`energy_dissipation_Fang2010` : :math:`f(y, E)\\,Q/H`, eq. (1)-(4).
-   :func:`ionization_rate_Fang2010` : ion-pair production rate :math:`q(z)` on a tabulated
    atmosphere.
-   :func:`fang2008_coefficients`, :func:`energy_dissipation_Fang2008`,
    :func:`ionization_rate_Fang2008` : the same for an isotropic Maxwellian of
    characteristic energy :math:`E_0` (:cite:`Fang2008`).
-   :func:`deposition_profile` : the normalised altitude profile of deposited energy.
-   :class:`DepositionWeights` : per-point weights that redistribute a beam's power along its
    emission points so the deposited energy follows the profile (fast table lookup).

References
----------
-   :cite:`Fang2010` : Fang, X., Randall, C. E., Lummerzheim, D., Wang, W., Lu, G.,
    Solomon, S. C., & Frahm, R. A. (2010). Parameterization of monoenergetic electron impact
    ionization. Geophysical Research Letters, 37, L22106. doi:10.1029/2010GL045406
-   :cite:`Fang2008` : Fang, X., Randall, C. E., Lummerzheim, D., Solomon, S. C., Mills,
    M. J., Marsh, D. R., Jackman, C. H., Wang, W., & Lu, G. (2008). Electron impact
    ionization: A new parameterization for 100 eV to 1 MeV electrons. Journal of
    Geophysical Research, 113, A09311. doi:10.1029/2008JA013384. Table of :math:`P_{ij}` as
    coded in ``gemini3d/gemini3d:src/ionization/fang.f90`` (``fang2008``, commit 047787b)
    and, identically, ``st-bender/pyeppaurora:src/eppaurora/electrons.py`` (``POLY_F2008``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .atmosphere import MASS_N2, MASS_O, MASS_O2, USSA76, AtmosphereTable, atmosphere_at
from .constants import BOLTZMANN, EARTH_RADIUS, ELECTRON_VOLT, ENERGY_PER_ION_PAIR_EV, ERG

if TYPE_CHECKING:  # annotations only (these modules import this one, or are heavy)
    from .spectra import Spectrum

__all__ = [
    "FANG2010_P",
    "ENERGY_PER_ION_PAIR_KEV",
    "fang2010_coefficients",
    "energy_dissipation_Fang2010",
    "scale_height",
    "ionization_rate_Fang2010",
    "KEV_PER_ERG",
    "FANG2008_P",
    "FANG2008_Y_EXPONENT",
    "fang2008_coefficients",
    "energy_dissipation_Fang2008",
    "ionization_rate_Fang2008",
    "deposition_profile",
    "DepositionWeights",
]

FANG2010_P: np.ndarray = np.array(
    [
        [1.24616e0, 1.45903e0, -2.42269e-1, 5.95459e-2],
        [2.23976e0, -4.22918e-7, 1.36458e-2, 2.53332e-3],
        [1.41754e0, 1.44597e-1, 1.70433e-2, 6.39717e-4],
        [2.48775e-1, -1.50890e-1, 6.30894e-9, 1.23707e-3],
        [-4.65119e-1, -1.05081e-1, -8.95701e-2, 1.22450e-2],
        [3.86019e-1, 1.75430e-3, -7.42960e-4, 4.60881e-4],
        [-6.45454e-1, 8.49555e-4, -4.28581e-2, -2.99302e-3],
        [9.48930e-1, 1.97385e-1, -2.50660e-3, -2.06938e-3],
    ]
)
"""Fang 2010 Table 1, :math:`P_{ij}` (i = 1..8 rows, j = 0..3 columns), dimensionless."""

FANG2008_P: np.ndarray = np.array(
    [
        [3.49979e-1, -6.18200e-2, -4.08124e-2, 1.65414e-2],
        [5.85425e-1, -5.00793e-2, 5.69309e-2, -4.02491e-3],
        [1.69692e-1, -2.58981e-2, 1.96822e-2, 1.20505e-3],
        [-1.22271e-1, -1.15532e-2, 5.37951e-6, 1.20189e-3],
        [1.57018e0, 2.87896e-1, -4.14857e-1, 5.18158e-2],
        [8.83195e-1, 4.31402e-2, -8.33599e-2, 1.02515e-2],
        [1.90953e0, -4.74704e-2, -1.80200e-1, 2.46652e-2],
        [-1.29566e0, -2.10952e-1, 2.73106e-1, -2.92752e-2],
    ]
)
"""Fang 2008 :math:`P_{ij}` (Maxwellian, i = 1..8 rows, j = 0..3 columns), dimensionless; the
same digits in gemini3d ``fang.f90`` and pyeppaurora ``POLY_F2008`` (:cite:`Fang2008`)."""

FANG2008_Y_EXPONENT: float = 0.606
"""Exponent of the normalised column mass in :cite:`Fang2008` eq. (4),
:math:`y = (\\rho H / 4\\times10^{-6})^{0.606} / E_0` (gemini3d uses 0.606; pyeppaurora
uses the Roble & Ridley 1987 value :math:`1/1.65 = 0.60606`)."""

ENERGY_PER_ION_PAIR_KEV: float = ENERGY_PER_ION_PAIR_EV / 1000.0
"""Mean energy lost per ion pair :math:`\\Delta\\epsilon` in keV,
:data:`physics.constants.ENERGY_PER_ION_PAIR_EV` (:cite:`Fang2010`)."""

ENERGY_RANGE_KEV: tuple[float, float] = (0.1, 1000.0)
"""Validity of the parameterisation in keV (100 eV to 1 MeV, :cite:`Fang2010`)."""

SURFACE_GRAVITY: float = 9.80665
"""Standard gravity :math:`g_0` in m s⁻²; :math:`g(z) = g_0 (R_E/(R_E+z))^2`."""


def _check_energy(energy_kev: npt.ArrayLike) -> np.ndarray:
    energy = np.asarray(energy_kev, dtype=np.float64)
    lo, hi = ENERGY_RANGE_KEV
    if not np.all(np.isfinite(energy)) or np.any((energy < lo) | (energy > hi)):
        raise ValueError(f"energy_kev = {energy_kev!r} is out of range; valid range [{lo:g}, {hi:g}] keV")
    return energy


def fang2010_coefficients(energy_kev: npt.ArrayLike) -> np.ndarray:
    """Coefficients :math:`C_i = \\exp(\\sum_j P_{ij} (\\ln E)^j)`, eq. (5) of :cite:`Fang2010`.

    Parameters
    ----------
    energy_kev
        Electron energy :math:`E` in keV, 0.1-1000, any shape.

    Returns
    -------
    numpy.ndarray
        Shape ``energy.shape + (8,)``, dimensionless.

    Examples
    --------
    >>> np.round(fang2010_coefficients(1.0), 5)[:3].tolist()
    [3.47697, 9.39108, 4.12696]
    """
    log_e = np.log(_check_energy(energy_kev))[..., None]
    powers = log_e[..., None] ** np.arange(4)  # (..., 1, 4)
    return np.exp(np.sum(FANG2010_P * powers, axis=-1))


def energy_dissipation_Fang2010(
    energy_kev: npt.ArrayLike,
    flux_kev_cm2_s: npt.ArrayLike,
    scale_height_cm: npt.ArrayLike,
    mass_density_g_cm3: npt.ArrayLike,
) -> np.ndarray:
    """Energy dissipation rate :math:`f(y,E)\\,Q/H` in keV cm⁻³ s⁻¹, eq. (1)-(4) of :cite:`Fang2010`.

    Parameters
    ----------
    energy_kev
        Incident energy :math:`E` in keV.
    flux_kev_cm2_s
        Incident energy flux :math:`Q` in keV cm⁻² s⁻¹.
    scale_height_cm
        Atmospheric scale height :math:`H` in cm.
    mass_density_g_cm3
        Mass density :math:`\\rho` in g cm⁻³.

    Returns
    -------
    numpy.ndarray
        :math:`f Q / H`; dividing by :data:`ENERGY_PER_ION_PAIR_KEV` gives ion pairs cm⁻³ s⁻¹.

    Examples
    --------
    The unit test value of ``st-bender/pyeppaurora``:

    >>> print(f"{float(energy_dissipation_Fang2010(10.0, 1.0, 6e5, 5e-10)):.8e}")
    1.96516057e-07
    """
    energy = _check_energy(energy_kev)
    column = np.asarray(mass_density_g_cm3, dtype=np.float64) * np.asarray(scale_height_cm, dtype=np.float64)
    y = (2.0 / energy) * (column / 6.0e-6) ** 0.7
    c = fang2010_coefficients(energy)
    c = np.moveaxis(c, -1, 0)
    f = c[0] * y ** c[1] * np.exp(-c[2] * y ** c[3]) + c[4] * y ** c[5] * np.exp(-c[6] * y ** c[7])
    return f * np.asarray(flux_kev_cm2_s, dtype=np.float64) / np.asarray(scale_height_cm, dtype=np.float64)


def fang2008_coefficients(e0_kev: npt.ArrayLike) -> np.ndarray:
    """Coefficients :math:`C_i = \\exp(\\sum_j P_{ij} (\\ln E_0)^j)`, eq. (7) of :cite:`Fang2008`.

    Parameters
    ----------
    e0_kev
        Characteristic energy :math:`E_0` of the Maxwellian in keV, 0.1-1000, any shape.

    Returns
    -------
    numpy.ndarray
        Shape ``e0.shape + (8,)``, dimensionless.

    Examples
    --------
    At :math:`E_0` = 1 keV the coefficients are :math:`\\exp(P_{i0})`:

    >>> np.round(fang2008_coefficients(1.0), 5)[:2].tolist()
    [1.41904, 1.79575]
    """
    log_e = np.log(_check_energy(e0_kev))[..., None]
    powers = log_e[..., None] ** np.arange(4)
    return np.exp(np.sum(FANG2008_P * powers, axis=-1))


def energy_dissipation_Fang2008(
    e0_kev: npt.ArrayLike,
    flux_kev_cm2_s: npt.ArrayLike,
    scale_height_cm: npt.ArrayLike,
    mass_density_g_cm3: npt.ArrayLike,
    y_exponent: float = FANG2008_Y_EXPONENT,
) -> np.ndarray:
    """Energy dissipation rate :math:`f(y,E_0)\\,Q_0/(2H)` in keV cm⁻³ s⁻¹, eq. (2)-(7) of :cite:`Fang2008`.

    Parameters
    ----------
    e0_kev
        Characteristic energy :math:`E_0` of the isotropic Maxwellian
        :math:`\\phi(E) \\propto E \\exp(-E/E_0)` in keV (mean energy :math:`2E_0`).
    flux_kev_cm2_s
        Total incident energy flux :math:`Q_0` in keV cm⁻² s⁻¹.
    scale_height_cm
        Atmospheric scale height :math:`H` in cm.
    mass_density_g_cm3
        Mass density :math:`\\rho` in g cm⁻³.
    y_exponent
        Exponent of the normalised column mass, :data:`FANG2008_Y_EXPONENT` (0.606).

    Returns
    -------
    numpy.ndarray
        :math:`f Q_0 / (2H)`; dividing by :data:`ENERGY_PER_ION_PAIR_KEV` gives ion pairs
        cm⁻³ s⁻¹ (eq. 2: :math:`q = Q_0 f / (2 \\Delta\\epsilon H)`).

    Examples
    --------
    The unit-test value of ``st-bender/pyeppaurora`` (which uses the exponent 1/1.65):

    >>> print(f"{float(energy_dissipation_Fang2008(10.0, 1.0, 6e5, 5e-10, 1 / 1.65)):.8e}")
    4.44256875e-07
    """
    e0 = _check_energy(e0_kev)
    column = np.asarray(mass_density_g_cm3, dtype=np.float64) * np.asarray(scale_height_cm, dtype=np.float64)
    y = (column / 4.0e-6) ** y_exponent / e0
    c = np.moveaxis(fang2008_coefficients(e0), -1, 0)
    f = c[0] * y ** c[1] * np.exp(-c[2] * y ** c[3]) + c[4] * y ** c[5] * np.exp(-c[6] * y ** c[7])
    return 0.5 * f * np.asarray(flux_kev_cm2_s, dtype=np.float64) / np.asarray(scale_height_cm, dtype=np.float64)


def scale_height(altitude_m: npt.ArrayLike, table: AtmosphereTable = USSA76) -> tuple[np.ndarray, np.ndarray]:
    """Atmospheric scale height :math:`H = k_B T/(\\bar m g)` in m and mass density in kg m⁻³.

    NaN outside the table's altitude range.
    """
    z = np.asarray(altitude_m, dtype=np.float64)
    n_n2, n_o2, n_o, temperature = atmosphere_at(z, table)
    total = n_n2 + n_o2 + n_o
    rho = n_n2 * MASS_N2 + n_o2 * MASS_O2 + n_o * MASS_O
    gravity = SURFACE_GRAVITY * (EARTH_RADIUS / (EARTH_RADIUS + z)) ** 2
    return BOLTZMANN * temperature * total / (rho * gravity), rho


def ionization_rate_Fang2010(
    altitude_m: npt.ArrayLike, energy_kev: float, energy_flux_erg: float, table: AtmosphereTable = USSA76
) -> np.ndarray:
    """Ion-pair production rate :math:`q(z)` in cm⁻³ s⁻¹ for monoenergetic electrons.

    Parameters
    ----------
    altitude_m
        Altitudes in metres (any shape). Zero outside the atmosphere table, never NaN.
    energy_kev
        Electron energy :math:`E` in keV, 0.1-1000.
    energy_flux_erg
        Energy flux :math:`Q` in erg cm⁻² s⁻¹ (≥ 0).
    table
        Neutral atmosphere.

    References
    ----------
    :cite:`Fang2010`, eq. (1)-(5).
    """
    return _ionization_on_table(energy_dissipation_Fang2010, altitude_m, energy_kev, energy_flux_erg, table)


def ionization_rate_Fang2008(
    altitude_m: npt.ArrayLike, e0_kev: float, energy_flux_erg: float, table: AtmosphereTable = USSA76
) -> np.ndarray:
    """Ion-pair production rate :math:`q(z)` in cm⁻³ s⁻¹ for an isotropic Maxwellian.

    Parameters
    ----------
    altitude_m
        Altitudes :math:`z` in metres (any shape). Zero outside the atmosphere table, never NaN.
    e0_kev
        Characteristic energy :math:`E_0` in keV, 0.1-1000 (mean energy :math:`2E_0`).
    energy_flux_erg
        Total energy flux :math:`Q_0` in erg cm⁻² s⁻¹ (≥ 0).
    table
        Neutral atmosphere.

    Returns
    -------
    numpy.ndarray
        :math:`q(z)`, ion pairs cm⁻³ s⁻¹, of ``altitude_m``'s shape.

    Notes
    -----
    On :data:`physics.atmosphere.USSA76` the peak lies at 148 / 120 / 110 / 108 / 102 / 97 km
    for :math:`E_0` = 0.5 / 1 / 2 / 3 / 5 / 10 keV, against GLOW's 153 / 120 / 111.5 / 109 /
    104 / 99 km (peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`)); on NRLMSIS 2.1 low at 139.5 / 118.5 / 110 / 106.5 / 102.5 /
    96.5 km. The 13 km gap at 0.5 keV is the parameterization's, not the atmosphere's: on
    MSIS-00 at GLOW's own inputs (2016 day 355, Tromsø, F10.7 = 70, Ap = 4) Fang 2008 still
    peaks at 140 km, and GLOW's Maxwellian has no low-energy tail there (``itail = 0`` in
    ``NCAR/GLOW:glowbasic.f90``). It reflects the transport model the parameterization was
    fitted to against GLOW's two-stream one, as does the 1.5-2.5 km at 5-10 keV.

    References
    ----------
    :cite:`Fang2008`, eq. (2)-(7).

    Examples
    --------
    >>> z = np.arange(90e3, 400e3, 500.0)
    >>> q = ionization_rate_Fang2008(z, 2.0, 1.0)
    >>> print(f"{z[q.argmax()] / 1e3:.1f} km")
    110.0 km
    """
    return _ionization_on_table(energy_dissipation_Fang2008, altitude_m, e0_kev, energy_flux_erg, table)


KEV_PER_ERG: float = ERG / (1000.0 * ELECTRON_VOLT)
"""keV in one erg (6.2415e8)."""


def _ionization_on_table(
    dissipation: Callable[[float, float, np.ndarray, np.ndarray], np.ndarray],
    altitude_m: npt.ArrayLike,
    energy_kev: float,
    energy_flux_erg: float,
    table: AtmosphereTable,
) -> np.ndarray:
    """q(z) in cm⁻³ s⁻¹ from an energy-dissipation law on a table; zero outside it."""
    if not np.isfinite(energy_flux_erg) or energy_flux_erg < 0:
        raise ValueError(f"energy_flux_erg = {energy_flux_erg!r} is out of range; valid range [0, inf)")
    _check_energy(energy_kev)
    height, rho = scale_height(altitude_m, table)
    inside = np.isfinite(height)
    q = np.zeros(np.shape(height))
    q[inside] = dissipation(energy_kev, energy_flux_erg * KEV_PER_ERG, height[inside] * 100.0, rho[inside] * 1.0e-3)
    return q / ENERGY_PER_ION_PAIR_KEV


def deposition_profile(altitude_m: npt.ArrayLike, energy_kev: float, table: AtmosphereTable = USSA76) -> np.ndarray:
    """Deposited energy per metre of altitude, normalised to unit integral over ``altitude_m``.

    ``altitude_m`` must be an increasing, evenly spaced grid (m). Returns m⁻¹; all zero when
    no energy is deposited inside the grid.
    """
    z = np.asarray(altitude_m, dtype=np.float64)
    q = ionization_rate_Fang2010(z, energy_kev, 1.0, table)
    step = z[1] - z[0] if z.size > 1 else 1.0
    total = q.sum() * step
    return q / total if total > 0 else q


@dataclass(frozen=True)
class DepositionWeights:
    """Per-point weights turning beams of evenly spread points into Fang 2010 deposition.

    The seed's beams (§3.2) place their emission points evenly in the path parameter, so a
    beam's points are spread uniformly in altitude between its start (``top_m``) and the
    bottom of the display (``bottom_m``). Giving point *i* the weight
    :math:`w_i = p(z_i)\\,(z_{top} - z_{bottom})`, with :math:`p` the deposition profile of
    the beam's energy normalised over that span, makes the expected deposited power at each
    altitude follow Fang 2010 while the sheet's total power is kept (mean weight 1).

    Notes
    -----
    The weights depend on altitude only: a beam whose path the δL perturbation cuts short
    (``beams.path_variation``) deposits nothing below its end, so the sheet loses the weight
    of the span it skipped (for the default 0.1, about the bottom tenth of a short beam's
    path). The spectrum enters through the profile (:meth:`for_spectrum`), not through beams
    of different energies.
    """

    bottom_m: float
    top_m: float
    step_m: float
    table: np.ndarray  # weights on the grid bottom_m + k step_m

    @classmethod
    def build(
        cls,
        energy_kev: float,
        bottom_m: float,
        top_m: float,
        step_m: float = 100.0,
        atmosphere: AtmosphereTable = USSA76,
    ) -> DepositionWeights:
        """Tabulate the weights for one energy and altitude span (m)."""
        if not (np.isfinite(bottom_m) and np.isfinite(top_m) and top_m > bottom_m):
            raise ValueError(f"deposition span [{bottom_m!r}, {top_m!r}] m must be finite with top > bottom")
        grid = np.arange(bottom_m, top_m + 0.5 * step_m, step_m)
        weights = deposition_profile(grid, energy_kev, atmosphere) * (top_m - bottom_m)
        return cls(float(bottom_m), float(top_m), float(step_m), weights)

    @classmethod
    def for_spectrum(
        cls,
        spectrum: Spectrum,
        bottom_m: float,
        top_m: float,
        step_m: float = 100.0,
        atmosphere: AtmosphereTable = USSA76,
    ) -> DepositionWeights:
        """Tabulate the weights for a spectrum of :mod:`physics.spectra` (mono, Maxwellian, mixture).

        Same contract as :meth:`build` (mean weight 1 over the span), with the profile of the
        spectrum's own ionization rate (Fang 2008 for a Maxwellian).

        Examples
        --------
        >>> from physics.spectra import Maxwellian
        >>> w = DepositionWeights.for_spectrum(Maxwellian(2.0), 90e3, 250e3)
        >>> print(f"{w.table.mean():.2f}")
        1.00
        """
        if not (np.isfinite(bottom_m) and np.isfinite(top_m) and top_m > bottom_m):
            raise ValueError(f"deposition span [{bottom_m!r}, {top_m!r}] m must be finite with top > bottom")
        if not (np.isfinite(step_m) and step_m > 0):
            raise ValueError(f"step_m = {step_m!r} must be finite and > 0 m")
        grid = np.arange(bottom_m, top_m + 0.5 * step_m, step_m)
        q = spectrum.ionization_rate(grid, 1.0, atmosphere)
        total = q.sum() * step_m
        weights = (q / total if total > 0 else q) * (top_m - bottom_m)
        return cls(float(bottom_m), float(top_m), float(step_m), weights)

    def __call__(self, altitude_m: np.ndarray) -> np.ndarray:
        """Weights at the points' altitudes (m), nearest grid node; 0 outside the span."""
        index = np.rint((np.asarray(altitude_m, dtype=np.float64) - self.bottom_m) / self.step_m)
        valid = np.isfinite(index) & (index >= 0) & (index < self.table.size)
        out = np.zeros(index.shape)
        out[valid] = self.table[index[valid].astype(np.int64)]
        return out
