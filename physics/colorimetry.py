# SPDX-License-Identifier: GPL-3.0-or-later
"""CIE colorimetry shared by the aurora's lines, the stars and the night sky.

One place for what every colour in the scene goes through: colour-science imported safely,
the CIE 1931 2° colour-matching functions, and CIE XYZ (D65 display white) → the .blend's
scene-linear working space, the inverse of what Blender's display transform does.

-   :data:`WORKING_SPACES` : Blender working-space names → colour-science colourspaces.
-   :data:`CHROMATIC_ADAPTATION` : the adaptation D65 → the space's white (ACEScg only).
-   :func:`colour_science` : the ``colour`` package, its optional-dependency noise silenced.
-   :func:`check_working_space` : the clear error for an unknown working space.
-   :func:`cie_1931_cmfs` : the 2° observer's x̄ ȳ z̄ at 5 nm, 360–830 nm.
-   :func:`xyz_to_working_rgb` : XYZ under a D65 display → working-space linear RGB.
-   :func:`luminance_weights` : the RGB → Y row of a working space.

colour-science is imported inside the functions (it takes ≈0.8 s and warns about the
optional SciPy and Matplotlib), so ``import physics`` stays cheap.

References
----------
-   :cite:`CIE1931` : CIE 015:2018 Colorimetry, 4th ed. (CIE 1931 2° standard observer).
-   :cite:`Mansencal2024` : Mansencal, T. et al. Colour 0.4.7 (colour-science).
    doi:10.5281/zenodo.3757045
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "WORKING_SPACES",
    "CHROMATIC_ADAPTATION",
    "colour_science",
    "check_working_space",
    "cie_1931_cmfs",
    "xyz_to_working_rgb",
    "luminance_weights",
]

WORKING_SPACES: dict[str, str] = {
    "Linear Rec.709": "ITU-R BT.709",
    "Linear Rec.2020": "ITU-R BT.2020",
    "ACEScg": "ACEScg",
}
"""Blender scene-linear working spaces (``bpy.data.colorspace.working_space`` names in
Blender 5; 4.5 always uses Linear Rec.709) → colour-science colourspace names."""

CHROMATIC_ADAPTATION: str = "Bradford"
"""Chromatic adaptation D65 → the space's white (only ACEScg, white ≈ D60), as in
Blender's OCIO config (``ACES-AP1_to_CIE-XYZ-D65_BFD``)."""

_OBSERVER = "CIE 1931 2 Degree Standard Observer"
_CMFS_CACHE: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def colour_science() -> Any:
    """Import colour-science with its optional-dependency warnings silenced.

    Without Matplotlib, ``colour.plotting`` puts ``unittest.mock.MagicMock`` objects into
    ``sys.modules`` under ``matplotlib`` and friends. Inside Blender that would hand every other
    add-on a fake Matplotlib, so the placeholders are taken out again (colour never plots here).
    """
    import sys

    before = set(sys.modules)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour
    for name in set(sys.modules) - before:
        if type(sys.modules[name]).__module__.startswith("unittest.mock"):
            del sys.modules[name]
    return colour


def check_working_space(working_space: str) -> str:
    """``working_space`` if it is one of :data:`WORKING_SPACES`, else a ValueError naming them."""
    if working_space not in WORKING_SPACES:
        raise ValueError(f'working_space = "{working_space}" is invalid, it must be one of {tuple(WORKING_SPACES)}')
    return working_space


def cie_1931_cmfs() -> tuple[np.ndarray, np.ndarray]:
    """CIE 1931 2° colour-matching functions at 5 nm steps, 360–830 nm.

    Returns ``(wavelengths, xyz_bar)``: wavelengths in nm, shape (95,), and x̄ ȳ z̄ (ȳ peaks at
    1 at 555 nm), shape (95, 3), float64 (:cite:`CIE1931` via colour-science). Computed once
    per process; the arrays are shared, do not write into them.
    """
    if "cmfs" not in _CMFS_CACHE:
        colour = colour_science()
        cmfs = colour.MSDS_CMFS[_OBSERVER]
        wavelengths = np.arange(360.0, 830.1, 5.0)
        xyz_bar = np.asarray(cmfs[wavelengths], dtype=np.float64)
        wavelengths.flags.writeable = False
        xyz_bar.flags.writeable = False
        _CMFS_CACHE["cmfs"] = (wavelengths, xyz_bar)
    return _CMFS_CACHE["cmfs"]


def xyz_to_working_rgb(xyz: npt.ArrayLike, working_space: str = "Linear Rec.709") -> np.ndarray:
    """Working-space linear RGB of CIE XYZ seen on a D65 display, shape of ``xyz``.

    XYZ → RGB with the space's matrix, adapting D65 → the space's white by
    :data:`CHROMATIC_ADAPTATION` (ACEScg only; Rec.709 and Rec.2020 are D65): the inverse of
    Blender's display transform, so the RGB shows the given XYZ. Components outside the
    space's gamut come out negative; callers decide how to bring them in.
    """
    check_working_space(working_space)
    colour = colour_science()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        space = colour.RGB_COLOURSPACES[WORKING_SPACES[working_space]]
        d65 = colour.CCS_ILLUMINANTS[_OBSERVER]["D65"]
        rgb = colour.XYZ_to_RGB(
            np.asarray(xyz, dtype=np.float64),
            space,
            illuminant=d65,
            chromatic_adaptation_transform=CHROMATIC_ADAPTATION,
        )
    return np.asarray(rgb, dtype=np.float64)


def luminance_weights(working_space: str = "Linear Rec.709") -> np.ndarray:
    """The working space's RGB → Y row, shape (3,): ``rgb @ luminance_weights(space)`` is Y.

    Rec.709: (0.2126, 0.7152, 0.0722). The space's own matrix (for ACEScg, Y under its D60
    white, which is how these colours have always been normalised here).
    """
    check_working_space(working_space)
    colour = colour_science()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        space = colour.RGB_COLOURSPACES[WORKING_SPACES[working_space]]
        row = np.asarray(space.matrix_RGB_to_XYZ, dtype=np.float64)[1]
    return row
