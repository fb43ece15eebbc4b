# SPDX-License-Identifier: GPL-3.0-or-later
"""Colour and brightness of the auroral lines: radiance, working-space RGB, exposure.

Seed §4.2 turns the three line intensities into RGB with the CIE colour-matching
functions. Here each line is a monochromatic stimulus converted with colour-science into
the .blend's scene-linear working space, and the photometric chain is explicit so that a
column of 1 kR renders as the line's true radiance, times a photographic exposure:

    VER (photons cm⁻³ s⁻¹) × path (m) × :func:`photon_radiance_factor`  → W m⁻² sr⁻¹
    × :func:`line_rgb`  → working-space RGB scaled to luminance in cd m⁻²
    × :func:`exposure_gain`  → display-linear values (middle grey 0.18)

-   :func:`photon_radiance_factor` : radiance per (photons cm⁻³ s⁻¹ · m) path, per line.
-   :func:`line_rgb` : linear RGB of unit radiance at one wavelength, no negative parts.
-   :func:`line_colours` : :func:`line_rgb` of every line of :data:`physics.constants.LINES`.
-   :func:`exposure_gain` : luminance (cd m⁻²) → display-linear, from ISO, f-number, time.

The colour-science glue (import, working spaces, XYZ → RGB) is :mod:`physics.colorimetry`,
shared with the stars and the night sky; it imports colour-science only when called.

References
----------
-   :cite:`CIE1931` : CIE 015:2018 Colorimetry, 4th ed. (CIE 1931 2° standard observer
    colour-matching functions; :math:`K_m` = 683 lm W⁻¹).
-   :cite:`Mansencal2024` : Mansencal, T. et al. Colour 0.4.7 (colour-science).
    doi:10.5281/zenodo.3757045
-   :cite:`ISO2720` : ISO 2720:1974 General purpose photographic exposure meters
    (reflected-light calibration constant K = 12.5 cd s m⁻² ISO⁻¹ as used by Canon,
    Nikon and Sekonic).
-   :cite:`Hunten1956` : 1 R = 10¹⁰ photons m⁻² s⁻¹ column.
"""

from __future__ import annotations

import warnings

import numpy as np

from .colorimetry import WORKING_SPACES, check_working_space, colour_science, xyz_to_working_rgb
from .constants import LINES, PLANCK, SPEED_OF_LIGHT

__all__ = [
    "WORKING_SPACES",
    "LUMINOUS_EFFICACY",
    "EXPOSURE_METER_K",
    "MIDDLE_GREY",
    "photon_radiance_factor",
    "line_rgb",
    "line_colours",
    "exposure_gain",
]

LUMINOUS_EFFICACY: float = 683.0
"""Maximum luminous efficacy :math:`K_m` in lm W⁻¹ (cd sr lm⁻¹ per W sr⁻¹) for photopic
vision, :cite:`CIE1931`."""

EXPOSURE_METER_K: float = 12.5
"""Reflected-light exposure meter calibration constant :math:`K` in cd s m⁻² (ISO 2720)."""

MIDDLE_GREY: float = 0.18
"""Display-linear value a correctly metered scene's average luminance maps to."""


def photon_radiance_factor(line: float) -> float:
    """Radiance per unit path integral of volume emission rate, for one line.

    Parameters
    ----------
    line
        Air wavelength in ångström, one of :data:`physics.constants.LINES` (any positive
        value is accepted).

    Returns
    -------
    float
        :math:`10^6\\,h c / \\lambda / (4\\pi)` in W m⁻² sr⁻¹ per (photons cm⁻³ s⁻¹ · m):
        a path :math:`\\int \\epsilon\\,ds` (ε in cm⁻³ s⁻¹, s in m) is 100 ∫ε ds photons
        cm⁻² s⁻¹ = 10⁶ ∫ε ds m⁻² s⁻¹ of column, radiated isotropically into 4π sr.

    Notes
    -----
    The photon energy uses the **air** wavelength (as :cite:`Hunten1956` does); the vacuum
    value would be 0.03 % lower.

    References
    ----------
    :cite:`Hunten1956`.

    Examples
    --------
    1 kR = 10⁹ photons cm⁻² s⁻¹ column = a path of 10⁷ photons cm⁻³ s⁻¹ · m:

    >>> print(f"{photon_radiance_factor(5577) * 1e7 * 1e9:.1f} nW m-2 sr-1")
    283.4 nW m-2 sr-1
    """
    line = float(line)
    if not (np.isfinite(line) and line > 0.0):
        raise ValueError(f"line = {line!r} is invalid: it must be a wavelength > 0 in ångström")
    wavelength_m = line * 1e-10
    return 1.0e6 * PLANCK * SPEED_OF_LIGHT / wavelength_m / (4.0 * np.pi)


def line_rgb(wavelength_nm: float, working_space: str = "Linear Rec.709") -> np.ndarray:
    """Linear RGB of a monochromatic stimulus of unit radiance (1 W m⁻² sr⁻¹).

    Parameters
    ----------
    wavelength_nm
        Wavelength :math:`\\lambda` in nm, within the CMF range 360-830 nm.
    working_space
        One of :data:`WORKING_SPACES`: ``"Linear Rec.709"``, ``"Linear Rec.2020"``,
        ``"ACEScg"``.

    Returns
    -------
    numpy.ndarray
        Shape (3,) float64, ≥ 0: RGB in the working space that a D65 display shows with the
        luminance :math:`Y = 683\\,\\bar y(\\lambda)` cd m⁻², the same in every working space
        (in Rec.709 and Rec.2020 RGB (1, 1, 1) is 1 cd m⁻² of D65 white).

    Notes
    -----
    :math:`XYZ = K_m\\,(\\bar x, \\bar y, \\bar z)(\\lambda)` with the CIE 1931 2° CMFs
    (interpolated by colour-science between the 1 nm samples), then XYZ → RGB with the
    space's matrix, adapting D65 → the space's white by Bradford (ACEScg only), the inverse
    of what Blender's display transform does (``ACES-AP1_to_CIE-XYZ-D65_BFD``).

    Every monochromatic stimulus lies on the spectral locus, outside Rec.709 (and mostly
    outside Rec.2020 and ACEScg), so some components come out negative. Negative
    emission is not physical, and Cycles would subtract light with it. The stimulus is
    therefore mixed, in display XYZ, with D65 white of the same luminance, just enough that
    no component is negative: the displayed luminance Y and dominant wavelength (hue) are
    exact, only the saturation drops to the gamut boundary. The mix is made toward the
    *display's* white (D65, which is (1, 1, 1) only in Rec.709 and Rec.2020) at the
    *display's* luminance: mixing toward the working space's own white at its own
    luminance would be the same in those two spaces but not in ACEScg, whose adapted (D60)
    luminance of a saturated blue differs from what the display shows (0.57 of it at
    427.8 nm). (Clipping negatives and rescaling Y, the simpler alternative, also shifts
    the hue.)

    References
    ----------
    :cite:`CIE1931`, :cite:`Mansencal2024`.

    Examples
    --------
    >>> rgb = line_rgb(557.7)
    >>> bool(rgb.min() >= 0.0 and rgb[1] > rgb[0] > rgb[2])
    True
    """
    check_working_space(working_space)
    wavelength_nm = float(wavelength_nm)
    if not (np.isfinite(wavelength_nm) and 360.0 <= wavelength_nm <= 830.0):
        raise ValueError(f"wavelength_nm = {wavelength_nm!r} is invalid: it must be in [360, 830] nm")
    colour = colour_science()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
        xyz = LUMINOUS_EFFICACY * np.asarray(colour.wavelength_to_XYZ(wavelength_nm, cmfs), dtype=np.float64)
        d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
        d65_white = colour.xy_to_XYZ(d65)
    rgb = xyz_to_working_rgb(xyz, working_space)
    # D65 white of luminance 1 as the working space holds it
    display_white = xyz_to_working_rgb(d65_white, working_space)
    return _desaturate_into_gamut(rgb, float(xyz[1]) * display_white)


def _desaturate_into_gamut(rgb: np.ndarray, white: np.ndarray) -> np.ndarray:
    r"""Mix ``rgb`` with ``white`` (the display white at the stimulus's luminance, ≥ 0) just
    enough to remove negative components.

    :math:`c' = (1-s)\,c + s\,w` with the smallest :math:`s \in [0, 1]` making every
    component ≥ 0. Both :math:`c` and :math:`w` show the same luminance, and the display's
    XYZ is linear in RGB, so that luminance is kept exactly; the chromaticity moves along the
    straight line to the white point, so the dominant wavelength (hue) is kept too.
    """
    if not float(white.max()) > 0.0:
        return np.zeros(3)
    neg = rgb < 0.0
    if not neg.any():
        return rgb
    s = float(np.max(-rgb[neg] / (white[neg] - rgb[neg])))
    out = (1.0 - s) * rgb + s * white
    return np.maximum(out, 0.0)  # rounding only


def line_colours(working_space: str = "Linear Rec.709") -> np.ndarray:
    """:func:`line_rgb` of each line of :data:`physics.constants.LINES`, shape (3, 3).

    Examples
    --------
    >>> c = line_colours("ACEScg")
    >>> c.shape, bool(c.min() >= 0.0)
    ((3, 3), True)
    """
    return np.stack([line_rgb(line / 10.0, working_space) for line in LINES])


def exposure_gain(iso: float = 3200.0, f_number: float = 2.8, shutter_s: float = 8.0) -> float:
    """Factor mapping scene luminance in cd m⁻² to display-linear values.

    Parameters
    ----------
    iso
        Arithmetic ISO speed :math:`S`, > 0 (default 3200).
    f_number
        Aperture :math:`N`, > 0 (default 2.8).
    shutter_s
        Exposure time :math:`t` in s, > 0 (default 8).

    Returns
    -------
    float
        :math:`g = 0.18\\,t S / (K N^2)` in m² cd⁻¹: the reflected-light exposure equation
        :math:`N^2/t = L S / K` gives the luminance :math:`L = K N^2 / (t S)` a meter
        renders as middle grey (0.18).

    References
    ----------
    :cite:`ISO2720`.

    Examples
    --------
    >>> print(f"{exposure_gain():.2f}")
    47.02
    """
    for name, v in (("iso", iso), ("f_number", f_number), ("shutter_s", shutter_s)):
        if not (np.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} = {v!r} is invalid: it must be a finite value > 0")
    return MIDDLE_GREY * shutter_s * iso / (EXPOSURE_METER_K * f_number**2)
