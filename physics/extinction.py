# SPDX-License-Identifier: GPL-3.0-or-later
"""Atmospheric extinction: airmass, extinction coefficient per wavelength, transmittance.

Light from the aurora (100–400 km), the stars and the Moon crosses the whole lower
atmosphere on its way to the camera, so every one of them is dimmed by the same factor

    T = 10^(−0.4 k(λ) X(h))

with X the airmass of the apparent elevation h and k(λ) the zenith extinction in
magnitudes per airmass. All auroral emission lies above the absorbing and scattering
layers (≤ 30 km), so every sample along a camera ray shares one factor, which the
renderer can apply from the ray's direction alone.

k(λ) = 1.0857 (τ_Rayleigh + τ_aerosol + τ_ozone):
-   Rayleigh: τ_R = 0.008569 λ⁻⁴ (1 + 0.0113 λ⁻² + 0.00013 λ⁻⁴) (λ in µm) at 1013.25 hPa
    (Hansen & Travis 1974, eq. 2.29), scaled with the site pressure (scale height 8.4 km);
-   aerosol: Ångström law τ_a = τ_a,550 (λ / 550 nm)^(−α), default τ_a,550 = 0.05 and α = 1.3,
    a clean polar or continental winter atmosphere (scale height 1.2 km);
-   ozone: Chappuis band, τ_O3 = σ(λ) N with N = 300 DU = 8.07 × 10¹⁸ cm⁻² and the
    Chappuis-band cross-section read off the published 293 K curve (Serdyuchenko et al.
    2014) at a few wavelengths: approximate, ±20 % (unverified against the data file), which
    moves k by ≤ 0.01 mag.
This gives k = 0.18 mag/airmass at 557.7 nm, 0.14 at 630.0 nm, 0.37 at 427.8 nm and 0.19 in V
(545 nm) at sea level (tests/physics/test_extinction.py): within the 0.15–0.3 of observatories
(Palomar 0.15 in V at 1,700 m; 0.2 for visual work) and bluer lines dimmed more, as a
Rayleigh-dominated sky does.

References
----------
-   :cite:`KastenYoung1989` : Kasten, F. & Young, A. T. (1989). Revised optical air mass
    tables and approximation formula. Applied Optics 28, 4735.
-   :cite:`HansenTravis1974` : Hansen, J. E. & Travis, L. D. (1974). Light scattering in
    planetary atmospheres. Space Sci. Rev. 16, 527.
-   :cite:`Serdyuchenko2014` : Serdyuchenko, A. et al. (2014). High spectral resolution ozone
    absorption cross-sections. Atmos. Meas. Tech. 7, 625.
-   :cite:`Angstrom1929` : Ångström, A. (1929). On the atmospheric transmission of sun
    radiation and on dust in the air. Geogr. Ann. 11, 156.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "MAGNITUDE_TO_TAU",
    "V_EFFECTIVE_NM",
    "airmass",
    "rayleigh_optical_depth",
    "extinction_coefficient",
    "line_extinction_coefficients",
    "transmittance",
]

MAGNITUDE_TO_TAU: float = 2.5 / math.log(10.0)
"""Magnitudes per unit optical depth, 2.5 log₁₀ e = 1.0857."""

V_EFFECTIVE_NM: float = 545.0
"""Effective wavelength of the Johnson V band in nm, used for broadband starlight."""

RAYLEIGH_SCALE_HEIGHT_M: float = 8_400.0
AEROSOL_SCALE_HEIGHT_M: float = 1_200.0
OZONE_COLUMN_CM2: float = 300.0 * 2.6867e16
"""300 Dobson units in molecules cm⁻² (1 DU = 2.6867 × 10¹⁶ cm⁻²)."""

_OZONE_NM = np.array([400.0, 427.8, 450.0, 500.0, 545.0, 557.7, 575.0, 602.0, 630.0, 650.0, 700.0])
_OZONE_CM2 = np.array([0.01, 0.04, 0.15, 1.6, 3.0, 3.4, 4.3, 5.2, 4.3, 3.5, 2.0]) * 1e-21
"""Ozone absorption cross-section (cm² molecule⁻¹, 293 K) across the Chappuis band, read
approximately (±20 %, unverified) off Serdyuchenko et al. (2014); peak ≈ 5.2 × 10⁻²¹ cm² at 602 nm."""


def airmass(elevation_deg: npt.ArrayLike) -> np.ndarray:
    """Relative optical airmass X of an apparent elevation h in degrees (Kasten & Young 1989).

    X = 1 / [sin h + 0.50572 (h + 6.07995°)^−1.6364], i.e. their formula in the zenith
    angle z = 90° − h. 1 at the zenith, 1.99 at 30°, 5.59 at 10°, 37.9 at the horizon.
    Elevations below the horizon are clipped to 0° (such rays end on the ground; a ray
    reflected up from a lake is passed its own, upward elevation).
    """
    h = np.clip(np.asarray(elevation_deg, dtype=np.float64), 0.0, 90.0)
    return 1.0 / (np.sin(np.radians(h)) + 0.50572 * (h + 6.07995) ** -1.6364)


def rayleigh_optical_depth(wavelength_nm: npt.ArrayLike, pressure_hpa: float = 1013.25) -> np.ndarray:
    """Rayleigh optical depth of the whole atmosphere at the zenith (Hansen & Travis 1974)."""
    lam = np.asarray(wavelength_nm, dtype=np.float64) / 1000.0
    return 0.008569 * lam**-4 * (1.0 + 0.0113 * lam**-2 + 0.00013 * lam**-4) * pressure_hpa / 1013.25


def extinction_coefficient(
    wavelength_nm: npt.ArrayLike,
    *,
    site_altitude_m: float = 0.0,
    aerosol_tau_550: float = 0.05,
    angstrom_alpha: float = 1.3,
    ozone: bool = True,
) -> np.ndarray:
    """Zenith extinction k(λ) in magnitudes per airmass.

    Parameters
    ----------
    wavelength_nm
        Wavelength in nm (400–700 for the ozone term; Rayleigh and aerosol hold beyond).
    site_altitude_m
        Observer's altitude above sea level in m (≥ 0): Rayleigh and aerosol optical depths
        fall with their scale heights, ozone lies above.
    aerosol_tau_550
        Aerosol optical depth at 550 nm at sea level (≥ 0; 0.05 clean, 0.2–0.3 hazy).
    angstrom_alpha
        Ångström exponent of the aerosol (0–4; 1.3 typical).
    ozone
        Include the Chappuis-band ozone absorption (300 DU).
    """
    lam = np.asarray(wavelength_nm, dtype=np.float64)
    if not np.all(np.isfinite(lam)) or np.any(lam <= 0.0):
        raise ValueError(f"wavelength_nm = {wavelength_nm!r} is invalid: it must be finite and > 0 nm")
    if not (math.isfinite(site_altitude_m) and 0.0 <= site_altitude_m <= 9_000.0):
        raise ValueError(f"site_altitude_m = {site_altitude_m!r} is invalid: it must be within 0..9000 m")
    if not (math.isfinite(aerosol_tau_550) and 0.0 <= aerosol_tau_550 <= 3.0):
        raise ValueError(f"aerosol_tau_550 = {aerosol_tau_550!r} is invalid: it must be within 0..3")
    if not (math.isfinite(angstrom_alpha) and 0.0 <= angstrom_alpha <= 4.0):
        raise ValueError(f"angstrom_alpha = {angstrom_alpha!r} is invalid: it must be within 0..4")
    pressure = 1013.25 * math.exp(-site_altitude_m / RAYLEIGH_SCALE_HEIGHT_M)
    tau = rayleigh_optical_depth(lam, pressure)
    tau = tau + aerosol_tau_550 * (lam / 550.0) ** -angstrom_alpha * math.exp(-site_altitude_m / AEROSOL_SCALE_HEIGHT_M)
    if ozone:
        tau = tau + np.interp(lam, _OZONE_NM, _OZONE_CM2, left=0.0, right=_OZONE_CM2[-1]) * OZONE_COLUMN_CM2
    return MAGNITUDE_TO_TAU * tau


def line_extinction_coefficients(lines_angstrom: Sequence[int] = (4278, 5577, 6300), **kwargs: Any) -> np.ndarray:
    """:func:`extinction_coefficient` of each auroral line (ångström, as in ``constants.LINES``)."""
    return np.asarray(extinction_coefficient(np.asarray(lines_angstrom, dtype=np.float64) / 10.0, **kwargs))


def transmittance(
    elevation_deg: npt.ArrayLike,
    wavelength_nm: npt.ArrayLike = V_EFFECTIVE_NM,
    *,
    k_mag: npt.ArrayLike | None = None,
    **kwargs: Any,
) -> np.ndarray:
    """Fraction of light that crosses the atmosphere at an apparent elevation (degrees).

    T = 10^(−0.4 k X(h)), with X from :func:`airmass` and k from
    :func:`extinction_coefficient` (``kwargs`` pass its site and aerosol settings), or the
    given ``k_mag`` (mag per airmass). Broadcasts ``elevation_deg`` against ``wavelength_nm``.

    >>> round(float(transmittance(90.0, 557.7)), 3)
    0.845
    """
    k = extinction_coefficient(wavelength_nm, **kwargs) if k_mag is None else np.asarray(k_mag, dtype=np.float64)
    return 10.0 ** (-0.4 * k * airmass(elevation_deg))
