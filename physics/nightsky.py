# SPDX-License-Identifier: GPL-3.0-or-later
"""The natural night sky's luminance: airglow (van Rhijn), extra-atmospheric light, moonlight.

All luminances in cd m⁻² as the camera sees them (after extinction), so the sky sits on
the aurora's photometric scale: a pixel shows luminance × the photographic gain.

Dark sky at an apparent elevation h (zenith angle z = 90° − h), Krisciunas & Schaefer
(1991) eq. 2 with the airglow share made explicit:

    L(h) = L_zenith · [f · X(z) + (1 − f)] · 10^(−0.4 k (X(z) − 1)),   X(z) = (1 − 0.96 sin² z)^(−1/2)

-   L_zenith: 2.0 × 10⁻⁴ cd m⁻² by default (21.8 mag arcsec⁻² in V; the natural zenith sky
    is V 21.9 at solar minimum, 0.4 mag brighter at maximum: 1.7–2.5 × 10⁻⁴ cd m⁻²).
-   f = 2.5/3.5: the airglow's share of it (airglow : zodiacal light = 2.5 : 1, Benn &
    Ellison 1998); the rest (zodiacal light, faint stars) lies outside the atmosphere and
    gains no path length.
-   X(z): KS91's path length through the airglow layer, a van Rhijn (1921) thin-shell gain
    (R/(R + H))² = 0.96, i.e. H ≈ 130 km; 5× at the horizon. KS91 use the same X for the
    extinction, which stands in for the light scattered back into the line of sight: a
    direct-beam airmass (38 at the horizon) would black out the horizon that photographs
    show glowing (Garstang 1989). So the dark sky brightens 2.4× toward the horizon and
    peaks there, as the measured profiles do within their 10–30 % scatter.

Moonlit sky: Krisciunas & Schaefer (1991), as coded in desihub/specsim.

References
----------
-   :cite:`vanRhijn1921` : van Rhijn, P. J. (1921). Publ. Astron. Lab. Groningen 31.
-   :cite:`BennEllison1998` : Benn, C. R. & Ellison, S. L. (1998). La Palma night-sky
    brightness. ING Technical Note 115.
-   :cite:`KS1991` : Krisciunas, K. & Schaefer, B. E. (1991). A model of the brightness of
    moonlight. PASP 103, 1033.
-   :cite:`Garstang1989` : Garstang, R. H. (1989). Night-sky brightness at observatories and
    sites. PASP 101, 306.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from . import extinction
from .colorimetry import cie_1931_cmfs, luminance_weights, xyz_to_working_rgb

__all__ = [
    "DARK_ZENITH_LUMINANCE",
    "DARK_ZENITH_RANGE",
    "AIRGLOW_FRACTION",
    "AIRGLOW_HEIGHT_M",
    "NANOLAMBERT",
    "FOOTCANDLE",
    "van_rhijn",
    "ks_airmass",
    "dark_sky_luminance",
    "airglow_rgb",
    "moonlit_sky_rgb",
    "moon_magnitude",
    "moon_illuminance_lx",
    "moonlit_sky_luminance",
    "magnitude_per_arcsec2_to_luminance",
]

DARK_ZENITH_LUMINANCE: float = 2.0e-4
"""Default zenith luminance of the moonless natural sky in cd m⁻² (≈ 21.8 mag arcsec⁻²)."""

DARK_ZENITH_RANGE: tuple[float, float] = (1.7e-4, 2.5e-4)
"""Natural zenith luminance from solar minimum to maximum (22.0 to 21.6 mag arcsec⁻²)."""

AIRGLOW_FRACTION: float = 2.5 / 3.5
"""Share of the dark zenith sky that is airglow (Benn & Ellison 1998: airglow : zodiacal = 2.5 : 1)."""

AIRGLOW_HEIGHT_M: float = 97_000.0
"""Height of the thin-layer van Rhijn model in m (the O 557.7 nm airglow layer)."""

NANOLAMBERT: float = 1e-9 * 1e4 / math.pi
"""One nanolambert in cd m⁻² (1 L = 10⁴/π cd m⁻²)."""

FOOTCANDLE: float = 10.763910
"""One foot-candle in lx."""


def magnitude_per_arcsec2_to_luminance(mag: npt.ArrayLike) -> np.ndarray:
    """Surface brightness in V mag arcsec⁻² → cd m⁻²: L = 10.8 × 10⁴ · 10^(−0.4 m)."""
    return 10.8e4 * 10.0 ** (-0.4 * np.asarray(mag, dtype=np.float64))


def van_rhijn(
    zenith_angle_deg: npt.ArrayLike, layer_height_m: float = AIRGLOW_HEIGHT_M, earth_radius_m: float = 6_371_000.0
) -> np.ndarray:
    """Path-length gain of a thin emitting shell at height H seen at zenith angle z (1 at the zenith)."""
    z = np.radians(np.clip(np.asarray(zenith_angle_deg, dtype=np.float64), 0.0, 90.0))
    ratio = earth_radius_m / (earth_radius_m + layer_height_m)
    return 1.0 / np.sqrt(1.0 - (ratio * np.sin(z)) ** 2)


def ks_airmass(zenith_angle_deg: npt.ArrayLike) -> np.ndarray:
    """KS91's sky airmass X(z) = (1 − 0.96 sin² z)^(−1/2): 1 at the zenith, 5 at the horizon."""
    z = np.radians(np.clip(np.asarray(zenith_angle_deg, dtype=np.float64), 0.0, 90.0))
    return 1.0 / np.sqrt(1.0 - 0.96 * np.sin(z) ** 2)


def dark_sky_luminance(
    elevation_deg: npt.ArrayLike,
    zenith_luminance: float = DARK_ZENITH_LUMINANCE,
    *,
    airglow_fraction: float = AIRGLOW_FRACTION,
    extinction_on: bool = True,
    k_mag: float | None = None,
) -> np.ndarray:
    """Moonless sky luminance in cd m⁻² at an apparent elevation (degrees), as observed.

    ``zenith_luminance`` is the observed zenith value (extinction included); ``k_mag`` the V
    extinction (default :func:`physics.extinction.extinction_coefficient` at 545 nm).
    Elevations below 0° are clipped to the horizon.
    """
    if not (math.isfinite(zenith_luminance) and zenith_luminance >= 0.0):
        raise ValueError(f"zenith_luminance = {zenith_luminance!r} is invalid: it must be finite and >= 0 cd/m²")
    if not 0.0 <= airglow_fraction <= 1.0:
        raise ValueError(f"airglow_fraction = {airglow_fraction!r} is invalid: it must be within 0..1")
    x = ks_airmass(90.0 - np.clip(np.asarray(elevation_deg, dtype=np.float64), 0.0, 90.0))
    shape = airglow_fraction * x + (1.0 - airglow_fraction)
    if extinction_on:
        k = extinction.extinction_coefficient(extinction.V_EFFECTIVE_NM) if k_mag is None else k_mag
        shape = shape * 10.0 ** (-0.4 * k * (x - 1.0))
    return zenith_luminance * shape


def airglow_rgb(working_space: str = "Linear Rec.709") -> np.ndarray:
    """Working-space colour of the dark sky, luminance 1, from a model night-sky spectrum.

    The spectrum (photons per nm): an airglow pseudo-continuum of 0.5 R Å⁻¹ over 400–720 nm
    (Leinert et al. 1998: 0.4–1 R Å⁻¹; O₂ Herzberg bands, NO₂) plus the lines O 557.7 nm
    (250 R), Na 589.3 nm (40 R, winter) and O 630.0 nm (60 R), plus the extra-atmospheric
    share as sunlight (zodiacal light, a 5,772 K blackbody) in the :data:`AIRGLOW_FRACTION`
    split. It comes out a pale green-cyan under a D65 white: the 557.7 nm line on a flat
    photon continuum, the "bluish-green" of long exposures of a dark sky.
    """
    from .rgb import line_rgb
    from .stars import blackbody_rgb

    wavelengths, xyz_bar = cie_1931_cmfs()
    continuum_photons = np.where((wavelengths >= 400.0) & (wavelengths <= 720.0), 5.0, 0.0)  # R per nm
    # Photons → energy ∝ 1/λ; XYZ luminance per W m⁻² sr⁻¹ handled by line_rgb for lines.
    energy = continuum_photons / wavelengths
    xyz = 683.0 * (energy[:, None] * xyz_bar).sum(axis=0) * 5.0  # 5 nm steps
    continuum = np.maximum(xyz_to_working_rgb(xyz, working_space), 0.0)
    lines = sum(
        rayleighs / wavelength * line_rgb(wavelength, working_space)
        for wavelength, rayleighs in ((557.7, 250.0), (589.3, 40.0), (630.0, 60.0))
    )
    airglow = continuum + lines
    y_row = luminance_weights(working_space)
    airglow = airglow / float(airglow @ y_row)
    mix = AIRGLOW_FRACTION * airglow + (1.0 - AIRGLOW_FRACTION) * blackbody_rgb(5772.0, working_space)
    return mix / float(mix @ y_row)


def moonlit_sky_rgb(working_space: str = "Linear Rec.709", moon_temperature_k: float = 4600.0) -> np.ndarray:
    """Working-space colour (luminance 1) of moonlit sky: moonlight × Rayleigh's λ⁻⁴.

    Moonlight is sunlight reddened by the lunar surface (B−V 0.92, a 4,600 K blackbody by
    Ballesteros 2012); scattering by air molecules weights it by λ⁻⁴, which makes the moonlit
    sky the pale blue of a long moonlit exposure. (Aerosol scattering, flatter in λ, is left out.)
    """
    wavelengths, xyz_bar = cie_1931_cmfs()
    lam = wavelengths * 1e-9
    spectrum = lam**-5 / np.expm1(1.438776877e-2 / (lam * moon_temperature_k)) * wavelengths**-4.0
    xyz = spectrum @ xyz_bar
    rgb = np.maximum(xyz_to_working_rgb(xyz / xyz[1], working_space), 0.0)
    y_row = luminance_weights(working_space)
    return rgb / float(rgb @ y_row)


def moon_magnitude(phase_angle_deg: npt.ArrayLike) -> np.ndarray:
    """Apparent V magnitude of the Moon at mean distance, KS91 eq. 9: m = −12.73 + 0.026|α| + 4×10⁻⁹ α⁴."""
    alpha = np.abs(np.asarray(phase_angle_deg, dtype=np.float64))
    return -12.73 + 0.026 * alpha + 4e-9 * alpha**4


def moon_illuminance_lx(phase_angle_deg: npt.ArrayLike, distance_km: float = 384_400.0) -> np.ndarray:
    """Illuminance of the Moon outside the atmosphere in lx (KS91 eq. 8, scaled by distance⁻²).

    I* = 10^(−0.4 (m + 16.57)) foot-candles: 0.313 lx at full moon, 0.0285 lx at quarter.
    """
    footcandles = 10.0 ** (-0.4 * (moon_magnitude(phase_angle_deg) + 16.57))
    return footcandles * FOOTCANDLE * (384_400.0 / distance_km) ** 2


def moonlit_sky_luminance(
    separation_deg: npt.ArrayLike,
    zenith_angle_deg: npt.ArrayLike,
    moon_zenith_angle_deg: float,
    phase_angle_deg: npt.ArrayLike,
    k_mag: float = 0.172,
    distance_km: float = 384_400.0,
) -> np.ndarray:
    """Sky luminance added by moonlight, cd m⁻² (Krisciunas & Schaefer 1991, eqs. 15-21).

    B = f(ρ) · I* · 10^(−0.4 k X(Z_moon)) · (1 − 10^(−0.4 k X(Z))) nL with
    f(ρ) = 10^5.36 (1.06 + cos² ρ) + 10^(6.15 − ρ/40) (ρ the Moon–sky separation in degrees)
    and X(Z) = (1 − 0.96 sin² Z)^(−1/2); zero when the Moon is below the horizon.
    Stated accuracy 8–23 %.
    """
    rho = np.asarray(separation_deg, dtype=np.float64)
    z = np.radians(np.clip(np.asarray(zenith_angle_deg, dtype=np.float64), 0.0, 90.0))
    z_moon = float(moon_zenith_angle_deg)
    if z_moon >= 90.0:
        return np.zeros(np.broadcast(rho, z).shape)
    x = ks_airmass(np.degrees(z))
    x_moon = 1.0 / math.sqrt(1.0 - 0.96 * math.sin(math.radians(z_moon)) ** 2)
    f = 10.0**5.36 * (1.06 + np.cos(np.radians(rho)) ** 2) + 10.0 ** (6.15 - rho / 40.0)
    footcandles = moon_illuminance_lx(phase_angle_deg, distance_km) / FOOTCANDLE
    nanolamberts = f * footcandles * 10.0 ** (-0.4 * k_mag * x_moon) * (1.0 - 10.0 ** (-0.4 * k_mag * x))
    return nanolamberts * NANOLAMBERT
