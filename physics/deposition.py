# SPDX-License-Identifier: GPL-3.0-or-later
"""Energy deposition of precipitating electrons vs altitude (Fang et al. 2010, monoenergetic).

-   :func:`fang2010_coefficients` : the :math:`C_1..C_8` of eq. (5) for an energy.
-   :func:`energy_dissipation_Fang2010` : :math:`f(y, E)\\,Q/H`, eq. (1)-(4).
-   :func:`ionization_rate_Fang2010` : ion-pair production rate :math:`q(z)` on a tabulated
    atmosphere.
-   :func:`deposition_profile` : the normalised altitude profile of deposited energy.
-   :class:`DepositionWeights` : per-point weights that redistribute a beam's power along its
    emission points so the deposited energy follows the profile (fast table lookup).

References
----------
-   :cite:`Fang2010` : Fang, X., Randall, C. E., Lummerzheim, D., Wang, W., Lu, G.,
    Solomon, S. C., & Frahm, R. A. (2010). Parameterization of monoenergetic electron impact
    ionization. Geophysical Research Letters, 37, L22106. doi:10.1029/2010GL045406
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .atmosphere import MASS_N2, MASS_O, MASS_O2, USSA76, AtmosphereTable, atmosphere_at
from .constants import EARTH_RADIUS

__all__ = [
    "FANG2010_P",
    "ENERGY_PER_ION_PAIR_KEV",
    "fang2010_coefficients",
    "energy_dissipation_Fang2010",
    "scale_height",
    "ionization_rate_Fang2010",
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

ENERGY_PER_ION_PAIR_KEV: float = 0.035
"""Mean energy lost per ion pair :math:`\\Delta\\epsilon` in keV (:cite:`Fang2010`)."""

ENERGY_RANGE_KEV: tuple[float, float] = (0.1, 1000.0)
"""Validity of the parameterisation in keV (100 eV to 1 MeV, :cite:`Fang2010`)."""

SURFACE_GRAVITY: float = 9.80665
"""Standard gravity :math:`g_0` in m s⁻²; :math:`g(z) = g_0 (R_E/(R_E+z))^2`."""

BOLTZMANN: float = 1.380_649e-23
"""Boltzmann constant :math:`k_B` in J K⁻¹ (CODATA 2018, exact)."""


def _check_energy(energy_kev) -> np.ndarray:
    energy = np.asarray(energy_kev, dtype=np.float64)
    lo, hi = ENERGY_RANGE_KEV
    if not np.all(np.isfinite(energy)) or np.any((energy < lo) | (energy > hi)):
        raise ValueError(f"energy_kev = {energy_kev!r} is out of range; valid range [{lo:g}, {hi:g}] keV")
    return energy


def fang2010_coefficients(energy_kev) -> np.ndarray:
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
    >>> np.round(fang2010_coefficients(1.0), 5)[:3]
    array([3.47697, 9.39108, 4.12696])
    """
    log_e = np.log(_check_energy(energy_kev))[..., None]
    powers = log_e[..., None] ** np.arange(4)  # (..., 1, 4)
    return np.exp(np.sum(FANG2010_P * powers, axis=-1))


def energy_dissipation_Fang2010(energy_kev, flux_kev_cm2_s, scale_height_cm, mass_density_g_cm3) -> np.ndarray:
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


def scale_height(altitude_m, table: AtmosphereTable = USSA76) -> tuple[np.ndarray, np.ndarray]:
    """Atmospheric scale height :math:`H = k_B T/(\\bar m g)` in m and mass density in kg m⁻³.

    NaN outside the table's altitude range.
    """
    z = np.asarray(altitude_m, dtype=np.float64)
    n_n2, n_o2, n_o, temperature = atmosphere_at(z, table)
    total = n_n2 + n_o2 + n_o
    rho = n_n2 * MASS_N2 + n_o2 * MASS_O2 + n_o * MASS_O
    gravity = SURFACE_GRAVITY * (EARTH_RADIUS / (EARTH_RADIUS + z)) ** 2
    return BOLTZMANN * temperature * total / (rho * gravity), rho


def ionization_rate_Fang2010(altitude_m, energy_kev: float, energy_flux_erg: float,
                             table: AtmosphereTable = USSA76) -> np.ndarray:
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
    if not np.isfinite(energy_flux_erg) or energy_flux_erg < 0:
        raise ValueError(f"energy_flux_erg = {energy_flux_erg!r} is out of range; valid range [0, inf)")
    height, rho = scale_height(altitude_m, table)
    flux_kev = energy_flux_erg * 1.0e-7 / 1.602_176_634e-16  # erg -> keV
    inside = np.isfinite(height)
    q = np.zeros(np.shape(height))
    q[inside] = energy_dissipation_Fang2010(energy_kev, flux_kev, height[inside] * 100.0, rho[inside] * 1.0e-3)
    return q / ENERGY_PER_ION_PAIR_KEV


def deposition_profile(altitude_m, energy_kev: float, table: AtmosphereTable = USSA76) -> np.ndarray:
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
    Provisional reading for the first pipeline: beams whose path the δL perturbation cuts
    short lose the energy below their end (a few per cent). Issue 4 makes beams carry energy
    so that penetration itself follows the spectrum.
    """

    bottom_m: float
    top_m: float
    step_m: float
    table: np.ndarray  # weights on the grid bottom_m + k step_m

    @classmethod
    def build(cls, energy_kev: float, bottom_m: float, top_m: float, step_m: float = 100.0,
              atmosphere: AtmosphereTable = USSA76) -> "DepositionWeights":
        """Tabulate the weights for one energy and altitude span (m)."""
        if not (np.isfinite(bottom_m) and np.isfinite(top_m) and top_m > bottom_m):
            raise ValueError(f"deposition span [{bottom_m!r}, {top_m!r}] m must be finite with top > bottom")
        grid = np.arange(bottom_m, top_m + 0.5 * step_m, step_m)
        weights = deposition_profile(grid, energy_kev, atmosphere) * (top_m - bottom_m)
        return cls(float(bottom_m), float(top_m), float(step_m), weights)

    def __call__(self, altitude_m: np.ndarray) -> np.ndarray:
        """Weights at the points' altitudes (m), nearest grid node; 0 outside the span."""
        index = np.rint((np.asarray(altitude_m, dtype=np.float64) - self.bottom_m) / self.step_m)
        valid = np.isfinite(index) & (index >= 0) & (index < self.table.size)
        out = np.zeros(index.shape)
        out[valid] = self.table[index[valid].astype(np.int64)]
        return out
