# SPDX-License-Identifier: GPL-3.0-or-later
"""Physical constants used across the aurora model, in SI units.

Each constant carries its unit and its source in the docstring below it.
Model-specific constants live with their model (e.g. ``physics.chemistry``).

References
----------
-   :cite:`Hunten1956` : Hunten, D. M., Roach, F. E., & Chamberlain, J. W.
    (1956). A photometric unit for the airglow and aurora. Journal of
    Atmospheric and Terrestrial Physics, 8(6), 345-346.
    doi:10.1016/0021-9169(56)90111-8
-   :cite:`CODATA2018` : Tiesinga, E. et al. (2021). CODATA recommended
    values of the fundamental physical constants: 2018.
-   :cite:`Fang2010` : Fang, X. et al. (2010). Parameterization of monoenergetic electron
    impact ionization. GRL 37, L22106. doi:10.1029/2010GL045406.
"""

from __future__ import annotations

__all__ = [
    "EARTH_RADIUS",
    "PLANCK",
    "SPEED_OF_LIGHT",
    "ELECTRON_VOLT",
    "BOLTZMANN",
    "ENERGY_PER_ION_PAIR_EV",
    "ENERGY_PER_ION_PAIR",
    "RAYLEIGH",
    "ERG",
    "LINES",
    "GRID_NAMES",
]

EARTH_RADIUS: float = 6_371_000.0
"""Mean Earth radius :math:`R_E` in metres (spherical Earth, BRIEF conventions)."""

PLANCK: float = 6.626_070_15e-34
"""Planck constant :math:`h` in J s (CODATA 2018, exact)."""

SPEED_OF_LIGHT: float = 299_792_458.0
"""Speed of light in vacuum :math:`c` in m s⁻¹ (exact)."""

ELECTRON_VOLT: float = 1.602_176_634e-19
"""Electron volt in joules (CODATA 2018, exact)."""

BOLTZMANN: float = 1.380_649e-23
"""Boltzmann constant :math:`k_B` in J K⁻¹ (CODATA 2018, exact)."""

ENERGY_PER_ION_PAIR_EV: float = 35.0
"""Mean energy lost per ion pair produced in air, :math:`\\Delta\\epsilon`, in eV
(:cite:`Fang2010`; GLOW and gemini3d use the same)."""

ENERGY_PER_ION_PAIR: float = ENERGY_PER_ION_PAIR_EV * ELECTRON_VOLT
""":data:`ENERGY_PER_ION_PAIR_EV` in J."""

ERG: float = 1.0e-7
"""One erg in joules."""

RAYLEIGH: float = 1.0e10
"""One rayleigh: 10¹⁰ photons m⁻² s⁻¹ column emission rate (10⁶ cm⁻²), :cite:`Hunten1956`."""

LINES: tuple[int, ...] = (4278, 5577, 6300)
"""The three bright auroral lines, as wavelength in ångström (air): N₂⁺ 1NG 427.8 nm,
O(¹S) 557.7 nm, O(¹D) 630.0 nm. Order is the order of every per-line array axis."""

GRID_NAMES: tuple[str, ...] = tuple(f"emission_{line}" for line in LINES)
"""OpenVDB grid name of each line, same order as :data:`LINES`."""
