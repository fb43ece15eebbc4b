# SPDX-License-Identifier: GPL-3.0-or-later
"""Line chemistry: photons per ion pair at the three lines, per altitude.

Seed §3.3-3.4 samples published spectral-ratio and intensity-vs-height curves at each
emission point. Here they follow from physics: electrons deposit energy as ion pairs at
35 eV each (:data:`physics.constants.ENERGY_PER_ION_PAIR`, :mod:`physics.deposition`); the
ionization is shared between N₂, O₂ and O by their cross sections; N₂⁺ 1NG 427.8 nm is prompt
and proportional to N₂ ionization; O(¹S) (557.7 nm) and O(¹D) (630.0 nm) are produced by
channels that depend on the local composition and then either radiate or are quenched by
collisions, so every yield depends on altitude through the neutral atmosphere
(:mod:`physics.atmosphere`). Column brightness, rayleighs and the flux for a target
brightness are :mod:`physics.brightness`.

-   :func:`ionization_fractions` : shares of ionization on N₂, O₂ and O.
-   :func:`production_O1S`, :func:`production_O1D` : excited atoms per ion pair.
-   :func:`loss_rates`, :func:`loss_rates_from_densities` : total loss (radiation plus
    quenching) of O(¹S) and O(¹D).
-   :func:`radiative_fraction_O1S`, :func:`radiative_fraction_O1D` : the fraction of
    excited atoms that emit the line.
-   :func:`line_yields` : photons per ion pair at each line, exact, at any altitudes.
-   :class:`EmissionModel`, :func:`emission_model`, :data:`DEFAULT_MODEL` : the yields
    tabulated on a fine altitude grid, for the per-point hot path.
-   :func:`line_photon_rates` : photons s⁻¹ per point and line from altitude and power.

Calibration
-----------
Five numbers are calibrated: the 427.8 nm yield per N₂ ionization, two O(¹S) and two
O(¹D) efficiencies (below, each marked **Calibrated**; together :data:`CALIBRATED`).
``python tools/fit_emission.py`` fits them by least squares in ln I to GLOW's twelve
Maxwellian columns (GLOW, :cite:`Solomon1988`, read from ``tools/data/glow_reference.csv``: E₀ =
0.5-10 keV, 1 erg cm⁻² s⁻¹, F10.7 = 70 and 150) using Fang 2008 on the NRLMSIS 2.1 low and
medium tables, 70-500 km, and prints them to the three digits coded here; the split of each
pair also sets the shape (557.7/427.8 falling with energy, 630.0 nm peaking near 200 km and
above). Everything else is a sourced rate. Errors against GLOW, 427.8 / 557.7 / 630.0 nm:
rms of ln I 1.5 / 3.5 / 28.3 %, held out 1.7 / 5.1 / 33.6 % (each energy left out of the fit
in turn). The tool also prints the cases the fit never sees (monoenergetic columns, peak
altitudes, each activity fitted from the other, and F10.7 = 200 at Ap = 30 on NRLMSIS 2.1 high
against GLOW runs made by ``tools/glow_runs.py``); ``tests/physics/test_calibration_fit.py``
holds them to tolerances taken from the sources' own scatter. Where they fail, the test says
so: the 557.7 nm activity trend runs opposite in energy to GLOW's (16-19 % under GLOW at
0.5-1 keV on the high table), and 630.0 nm misses GLOW's thermal-electron source.

Not modelled: thermal-electron excitation of O(¹D) (GLOW's main 630.0 nm source above
~250 km in hard aurora, hence our low 630.0/427.8 at 10 keV), electron quenching of O(¹D)
(no electron density in the tables), the O(¹S) cascade to O(¹D), and the loss of O₂⁺ to
NO⁺ before it recombines (:func:`production_O1S`).

References
----------
-   :cite:`Solomon1988` : Solomon, S. C., Hays, P. B., & Abreu, V. J. (1988). The auroral
    6300 Å emission: observations and modeling. JGR 93(A9), 9867-9882.
    doi:10.1029/JA093iA09p09867. (GLOW model; rates, branching ratios and Einstein
    coefficients as coded in ``NCAR/GLOW:gchem.f90`` v0.981, commit 0eec5f9.)
-   :cite:`RobleRidley1987` : Roble, R. G., & Ridley, E. C. (1987). An auroral model for the
    NCAR thermospheric general circulation model (TGCM). Annales Geophysicae 5A(6), 369-382
    (ionization shared as 0.92 n(N₂) : 1.5 n(O₂) : 0.56 n(O), as in TIE-GCM).
-   :cite:`Fang2010` : Fang, X. et al. (2010). Parameterization of monoenergetic electron
    impact ionization. GRL 37, L22106. doi:10.1029/2010GL045406 (35 eV per ion pair).
-   :cite:`BorstZipf1970` : Borst, W. L., & Zipf, E. C. (1970). Cross section for electron
    impact excitation of the (0,0) first negative band of N₂⁺ from threshold to 3 keV.
    Phys. Rev. A 1, 834. doi:10.1103/PhysRevA.1.834
-   :cite:`Piper1981` : Piper, L. G., Caledonia, G. E., & Kennealy, J. P. (1981). Rate
    constants for deactivation of N₂(A³Σu⁺, v'=0,1) by O. J. Chem. Phys. 75, 2847.
    doi:10.1063/1.442358 (GLOW k26; k29 for O₂ from Piper et al. 1981a).
-   :cite:`Streit1976` : Streit, G. E. et al. (1976). Temperature dependence of O(¹D) rate
    constants for reactions with O₂, N₂, CO₂, O₃, and H₂O. J. Chem. Phys. 65, 4761.
    doi:10.1063/1.432930
-   :cite:`Slanger1972` : Slanger, T. G., Wood, B. J., & Black, G. (1972). Temperature
    coefficients for N₂O and O(¹S) quenching. Chem. Phys. Lett. 17, 401.
    doi:10.1016/0009-2614(72)87166-3
-   GLOW ``gchem.f90`` also supplies the O₂⁺ chemistry of :data:`BRANCH_O1S_O2P` with the
    sources it cites: Yee et al. (1988) for the O(¹S) yield of O₂⁺ + e; McFarland et al. (1973,
    1974) for N₂⁺ + O₂ and N₂⁺ + O; Chen et al. (1978) and St. Maurice & Torr (1978) for
    O⁺ + O₂ and O⁺ + N₂; Torr (1985) for N₂⁺ + O → O⁺; Richards & Torr (1985) for N⁺ from N₂.
    The O(¹D) radiative rate is GITM's (``GITMCode/GITM:src/calc_chemistry.Earth.f90``,
    commit 2732249), as also coded in FLIP (P. Richards; ``NOAA-SWPC/IPE:src/ipelib/flip/
    Rates.f``, commit fabd45e).
-   :cite:`Solomon1988` : GLOW's columns, ratios and yields (``tools/data/glow_reference.csv``),
    Einstein A coefficients and quenching rates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from .atmosphere import AtmosphereTable, atmosphere_at, resolve_atmosphere
from .constants import ENERGY_PER_ION_PAIR, LINES

__all__ = [
    "IONIZATION_WEIGHTS",
    "YIELD_4278_N2",
    "N2A_PER_ION_PAIR",
    "BRANCH_O1S_N2A",
    "BRANCH_O1S_O2P",
    "N2P_PER_N2_IONIZATION",
    "O1S_PER_O_IONIZATION",
    "O1D_PER_ION_PAIR",
    "O1D_PER_O_IONIZATION",
    "A_5577",
    "A_2972",
    "A_6300",
    "A_6364",
    "A_N2A",
    "Efficiencies",
    "CALIBRATED",
    "loss_rates",
    "loss_rates_from_densities",
    "ionization_fractions",
    "production_O1S",
    "production_O1D",
    "radiative_fraction_O1S",
    "radiative_fraction_O1D",
    "line_yields",
    "EmissionModel",
    "emission_model",
    "DEFAULT_MODEL",
    "line_photon_rates",
]

IONIZATION_WEIGHTS: tuple[float, float, float] = (0.92, 1.5, 0.56)
"""Relative ionization per molecule of N₂, O₂, O, dimensionless: the ionization rate is
shared as :math:`0.92 n_{N_2} : 1.5 n_{O_2} : 0.56 n_O` (:cite:`RobleRidley1987`, as in
TIE-GCM; the 1.5 of O₂ includes dissociative ionization)."""

YIELD_4278_N2: float = 0.0204
"""N₂⁺ 1NG (0,1) 427.8 nm photons per N₂ ionization, dimensionless. **Calibrated** (see
Calibration): the fit to GLOW's 427.8 nm columns (193-257 R per erg cm⁻² s⁻¹). GLOW codes
0.11 (N₂⁺(B) fraction, :cite:`BorstZipf1970`) × 0.20 ((0,1) branching) = 0.022 per N₂
impact ionization (GLOW: :cite:`Solomon1988`), but turns 1 erg into 1.57e10 ion pairs
(``out.basic.aur``, ≈ 40 eV per pair, backscattered electrons included) where Fang counts
35 eV, so the same photons per unit energy need fewer per ion pair here."""

A_N2A: float = 0.77
"""Einstein A of N₂(A³Σu⁺) Vegard-Kaplan emission in s⁻¹ (Shemansky 1969, GLOW A10)."""

_K_N2A_O: float = 3.1e-11 * 1.0e-6
"""N₂(A) + O rate coefficient, 3.1e-11 cm³ s⁻¹ (:cite:`Piper1981`, GLOW k26), in m³ s⁻¹."""

_K_N2A_O2: float = 4.1e-12 * 1.0e-6
"""N₂(A) + O₂ rate coefficient, 4.1e-12 cm³ s⁻¹ (Piper et al. 1981a, GLOW k29), in m³ s⁻¹."""

BRANCH_O1S_N2A: float = 0.19
"""O(¹S) per N₂(A) + O collision (Sharp & Torr 1979, GLOW B18), dimensionless."""

BRANCH_O1S_O2P: float = 0.03
"""O(¹S) per O₂⁺ + e dissociative recombination, dimensionless: GLOW's
:math:`0.12 + 0.02 \\log_{10}(n_e/n_O\\,(300/T_e)^{0.7})` floored at 0.03 (``gchem.f90``
BZ(1), Yee et al. 1988), which is the floor wherever auroral O(¹S) is made (n_e/n_O < 3e-5
below ~200 km at 1-100 erg cm⁻² s⁻¹)."""

N2P_PER_N2_IONIZATION: float = 0.84
"""N₂⁺ per N₂ ionization (the rest is dissociative, N⁺ + N: GLOW B15 = 0.16, Richards & Torr
1985), dimensionless."""

N2A_PER_ION_PAIR: float = 0.422
"""N₂(A³Σu⁺) molecules (with cascade) produced per ion pair, dimensionless. **Calibrated**
(with :data:`O1S_PER_O_IONIZATION`, see Calibration) to GLOW's 557.7 nm columns, with the
O₂⁺ recombination source (:data:`BRANCH_O1S_O2P`) fixed; a free number of order one, as
expected for the triplet states that cascade into N₂(A). This term and the O₂⁺ one carry
hard aurora, whose O(¹S) is made low down where the O share of ionization vanishes."""

O1S_PER_O_IONIZATION: float = 0.166
"""O(¹S) per ion pair on atomic O, dimensionless. **Calibrated** (with
:data:`N2A_PER_ION_PAIR`): direct electron-impact excitation of O (GLOW's ``AGLW(2,1)``
source), which grows with the O share of ionization; this term carries soft aurora, the N₂(A)
and O₂⁺ terms hard aurora, so I(557.7)/I(427.8) falls from ≈ 6.5 at E₀ = 0.5 keV to ≈ 3.5 at
10 keV as in GLOW."""

O1D_PER_ION_PAIR: float = 0.83
"""O(¹D) per ion pair from ion chemistry (O₂⁺ + e, N(²D) + O₂, N⁺ + O₂), dimensionless.
**Calibrated** with :data:`O1D_PER_O_IONIZATION` to GLOW's 630.0 nm columns."""

O1D_PER_O_IONIZATION: float = 0.83
"""O(¹D) per ion pair on atomic O (secondary-electron impact on O, whose O(¹D) cross
section is large down to 2 eV), dimensionless. **Calibrated**: the split between this and
:data:`O1D_PER_ION_PAIR` sets the 630.0 nm peak (≥ 195 km on every table for E₀ = 0.5-10
keV; GLOW 197-281 km), the sum sets the column. The split is held at 1 : 1 and the common
value is fitted to GLOW's 630.0 nm columns (see Calibration); it goes with the O(¹D)
radiative rate :data:`A_6300` + :data:`A_6364` = 0.0093 s⁻¹ (with GLOW's 0.0077 s⁻¹ the same
fit gives 0.944). A free split would drop this O-impact term altogether (1.25 on
:data:`O1D_PER_ION_PAIR` alone, for a 9 % smaller rms error); it is kept because secondary
electrons do excite O(¹D) on atomic O."""

A_5577: float = 1.06
"""Einstein A of O(¹S)→O(¹D) 557.7 nm in s⁻¹ (Kernahan & Pang 1975 as in GLOW
``gchem.f90`` A5; GLOW's rates: :cite:`Solomon1988`)."""

A_2972: float = 0.045
"""Einstein A of O(¹S)→O(³P) 297.2 nm in s⁻¹ (GLOW A4; GLOW's rates: :cite:`Solomon1988`)."""

A_6300: float = 0.0071
"""Einstein A of O(¹D)→O(³P₂) 630.0 nm in s⁻¹, as coded in GITM
(``GITMCode/GITM:src/calc_chemistry.Earth.f90``, commit 2732249; GLOW's rates: :cite:`Solomon1988`).

The O(¹D) radiative rate is uncertain by 20 %: the codes below give a total of
0.0077-0.0093 s⁻¹ (lifetime 130-107.5 s). GLOW codes the low end (A2 = 0.00585 + A3 = 0.00185,
Baluja & Zeippen 1988); GITM (0.0071 + 0.0022), the FLIP model (``RTS(54) = 0.00934`` for
630.0 + 636.4 nm, P. Richards, rates after Fox & Sung 2001, JGR 106, 21305, as in
``NOAA-SWPC/IPE:src/ipelib/flip/Rates.f``, commit fabd45e) and the public MATLAB ``tau_O1D.m``
(1/107.5 s) code the high end, which is used here. The 630.0 nm branching
A₆₃₀₀/(A₆₃₀₀ + A₆₃₆₄) = 0.763 (GLOW 0.760) is kept from the same source. The choice matters
only where quenching competes with radiation (≈ 200-400 km): with 0.0077 s⁻¹ the radiative
fraction at 400 km on NRLMSIS 2.1 high (F10.7 = 200, Ap = 30) is 0.889, with 0.0093 s⁻¹ 0.906.
The 630.0 nm efficiencies are fitted with this A (:data:`O1D_PER_O_IONIZATION`)."""

A_6364: float = 0.0022
"""Einstein A of O(¹D)→O(³P₁) 636.4 nm in s⁻¹ (GITM, with :data:`A_6300`). The total
radiative rate of O(¹D) is 0.0093 s⁻¹ (lifetime 107.5 s)."""


class Efficiencies(NamedTuple):
    """The five calibrated numbers of the line chemistry, dimensionless (see Calibration).

    Every yield is affine in them, which is what ``tools/fit_emission.py`` uses to fit them.
    """

    yield_4278_n2: float
    """427.8 nm photons per N₂ ionization, :data:`YIELD_4278_N2`."""
    n2a_per_ion_pair: float
    """N₂(A³Σu⁺) per ion pair, :data:`N2A_PER_ION_PAIR`."""
    o1s_per_o_ionization: float
    """O(¹S) per ion pair on O, :data:`O1S_PER_O_IONIZATION`."""
    o1d_per_ion_pair: float
    """O(¹D) per ion pair from ion chemistry, :data:`O1D_PER_ION_PAIR`."""
    o1d_per_o_ionization: float
    """O(¹D) per ion pair on O, :data:`O1D_PER_O_IONIZATION`."""


CALIBRATED: Efficiencies = Efficiencies(
    YIELD_4278_N2, N2A_PER_ION_PAIR, O1S_PER_O_IONIZATION, O1D_PER_ION_PAIR, O1D_PER_O_IONIZATION
)
"""The efficiencies the model uses (the module constants above)."""


_CM3: float = 1.0e-6
"""cm³ in m³: rate coefficients below are quoted in cm³ s⁻¹ and converted once."""


def _o2p_per_ion_pair(
    n_n2: np.ndarray,
    n_o2: np.ndarray,
    n_o: np.ndarray,
    f_n2: np.ndarray,
    f_o2: np.ndarray,
    f_o: np.ndarray,
    t: np.ndarray,
) -> np.ndarray:
    """O₂⁺ ions made per ion pair: O₂ ionization, plus the share of N₂⁺ and O⁺ that charge-transfer to O₂.

    N₂⁺ + O₂ → O₂⁺ + N₂ (k4 = 5.0e-11 (300/T)^0.8, McFarland et al. 1973) against
    N₂⁺ + O → NO⁺ + N (k3, GLOW's fit to McFarland et al. 1974) and → O⁺ + N₂ (k39 = 2.0e-11,
    Torr 1985); O⁺ + O₂ → O₂⁺ + O (k2, Chen et al. 1978 / St. Maurice & Torr 1978) against
    O⁺ + N₂ → NO⁺ + N (k1, St. Maurice & Torr 1978); all in cm³ s⁻¹ as coded in GLOW
    ``gchem.f90``, with the ion temperature taken equal to the neutral one (the tables carry no
    ion temperature; they differ little below ~150 km, where this source matters). O₂ ionization
    is counted whole (its dissociative share gives O⁺, most of which returns to O₂⁺ there).
    """
    t3 = t / 300.0
    k1 = 1.533e-12 - 5.92e-13 * t3 + 8.6e-14 * t3**2
    k2 = 3.53e-11 - 1.84e-11 * t3 + 4.62e-12 * t3**2 - 4.95e-13 * t3**3 + 2.0e-14 * t3**4
    k3 = 1.793e-10 - 6.242e-11 * t3 + 1.225e-11 * t3**2 - 1.016e-12 * t3**3 + 3.087e-14 * t3**4
    k4 = 5.0e-11 * (300.0 / t) ** 0.8
    from_n2p = k4 * n_o2 / (k4 * n_o2 + (k3 + 2.0e-11) * n_o)
    from_op = k2 * n_o2 / (k2 * n_o2 + k1 * n_n2)
    return f_o2 + N2P_PER_N2_IONIZATION * f_n2 * from_n2p + f_o * from_op


def _k_o1s_o2(t: np.ndarray) -> np.ndarray:
    """O(¹S) + O₂ quenching, 4.0e-12 exp(−865/T) cm³ s⁻¹ (:cite:`Slanger1972`, GLOW k36), in m³ s⁻¹."""
    return 4.0e-12 * _CM3 * np.exp(-865.0 / t)


_K_O1S_O: float = 2.0e-14 * _CM3
"""O(¹S) + O quenching in m³ s⁻¹ (Slanger & Black 1981, GLOW k11). O(¹S) + N₂ is negligible."""


def _k_o1d_n2(t: np.ndarray) -> np.ndarray:
    """O(¹D) + N₂ quenching, 2.0e-11 exp(107.8/T) cm³ s⁻¹ (:cite:`Streit1976`, GLOW k8), in m³ s⁻¹."""
    return 2.0e-11 * _CM3 * np.exp(107.8 / t)


def _k_o1d_o2(t: np.ndarray) -> np.ndarray:
    """O(¹D) + O₂ quenching, 2.9e-11 exp(67.5/T) cm³ s⁻¹ (:cite:`Streit1976`, GLOW k9), in m³ s⁻¹."""
    return 2.9e-11 * _CM3 * np.exp(67.5 / t)


_K_O1D_O: float = 3.0e-12 * _CM3
"""O(¹D) + O quenching in m³ s⁻¹ (Abreu et al. 1986, GLOW k27). Electron quenching
(GLOW k10) is omitted: the neutral model carries no electron density."""


def loss_rates(altitude_m: npt.ArrayLike, table: AtmosphereTable | str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Total loss rates :math:`A + \\sum_i k_i n_i` of O(¹S) and O(¹D) in s⁻¹ (NaN outside the table).

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape.
    table
        Neutral atmosphere (table, name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).

    Returns
    -------
    tuple of numpy.ndarray
        ``(loss_1s, loss_1d)`` in s⁻¹; their inverses are the effective lifetimes.
    """
    return loss_rates_from_densities(*atmosphere_at(altitude_m, resolve_atmosphere(table)))


def loss_rates_from_densities(
    n_n2: np.ndarray, n_o2: np.ndarray, n_o: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Total loss rates of O(¹S) and O(¹D) in s⁻¹ from number densities and temperature.

    Parameters
    ----------
    n_n2, n_o2, n_o
        Number densities of N₂, O₂ and O in m⁻³ (arrays of one shape, or scalars).
    t
        Neutral temperature in K.

    Returns
    -------
    tuple of numpy.ndarray
        ``(loss_1s, loss_1d)``: :math:`A_{5577} + A_{2972} + k_{O_2} n_{O_2} + k_O n_O` and
        :math:`A_{6300} + A_{6364} + \\sum_i k_i n_i` (rates of :mod:`physics.chemistry`).

    Examples
    --------
    >>> loss_1s, loss_1d = loss_rates_from_densities(0.0, 0.0, 0.0, 300.0)  # no collisions
    >>> print(f"{1 / loss_1s:.3f} s, {1 / loss_1d:.1f} s")  # the radiative lifetimes
    0.905 s, 107.5 s
    """
    loss_1s = A_5577 + A_2972 + _k_o1s_o2(t) * n_o2 + _K_O1S_O * n_o
    loss_1d = A_6300 + A_6364 + _k_o1d_n2(t) * n_n2 + _k_o1d_o2(t) * n_o2 + _K_O1D_O * n_o
    return loss_1s, loss_1d


def ionization_fractions(altitude_m: npt.ArrayLike, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """Shares of the ionization on N₂, O₂ and O, :math:`w_i n_i / \\sum_j w_j n_j`.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape S.
    table
        Neutral atmosphere (table, name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).

    Returns
    -------
    numpy.ndarray
        Shape S + (3,), dimensionless, summing to 1; 0 outside the table.

    References
    ----------
    :cite:`RobleRidley1987` (weights :data:`IONIZATION_WEIGHTS`).

    Examples
    --------
    >>> f = ionization_fractions(np.array([100e3, 300e3]), "NRLMSIS 2.1 medium")
    >>> bool(f[0, 0] > 0.6 and f[1, 2] > 0.75)
    True
    """
    n_n2, n_o2, n_o, _ = atmosphere_at(altitude_m, resolve_atmosphere(table))
    w = np.stack([IONIZATION_WEIGHTS[0] * n_n2, IONIZATION_WEIGHTS[1] * n_o2, IONIZATION_WEIGHTS[2] * n_o], -1)
    return np.nan_to_num(w / w.sum(axis=-1, keepdims=True), nan=0.0)


def _productions(
    n_n2: np.ndarray, n_o2: np.ndarray, n_o: np.ndarray, t: np.ndarray, eff: Efficiencies = CALIBRATED
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(427.8 photons, O(¹S), O(¹D)) per ion pair before quenching, from number densities in m⁻³
    and the temperature in K."""
    w_n2 = IONIZATION_WEIGHTS[0] * n_n2
    w_o2 = IONIZATION_WEIGHTS[1] * n_o2
    w_o = IONIZATION_WEIGHTS[2] * n_o
    total = w_n2 + w_o2 + w_o
    f_n2 = w_n2 / total
    f_o2 = w_o2 / total
    f_o = w_o / total
    to_o = _K_N2A_O * n_o / (_K_N2A_O * n_o + _K_N2A_O2 * n_o2 + A_N2A)
    o2p = _o2p_per_ion_pair(n_n2, n_o2, n_o, f_n2, f_o2, f_o, t)
    p_1s = eff.n2a_per_ion_pair * BRANCH_O1S_N2A * to_o + BRANCH_O1S_O2P * o2p + eff.o1s_per_o_ionization * f_o
    p_1d = eff.o1d_per_ion_pair + eff.o1d_per_o_ionization * f_o
    return eff.yield_4278_n2 * f_n2, p_1s, p_1d


def production_O1S(altitude_m: npt.ArrayLike, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """O(¹S) atoms produced per ion pair, dimensionless (0 outside the table).

    :math:`P_{1S} = \\epsilon_A\\,b_{18}\\,\\frac{k_{26} n_O}{k_{26} n_O + k_{29} n_{O_2} + A_{VK}}
    + b_{DR}\\,f_{O_2^+} + \\epsilon_O f_O`: energy transfer from N₂(A³Σu⁺) to O (GLOW's main
    auroral source; :cite:`Piper1981`), dissociative recombination of the O₂⁺ made per ion pair
    (:math:`f_{O_2^+}`, from O₂ ionization and charge transfer of N₂⁺ and O⁺ to O₂; GLOW's BZ(1)
    term, largest below ~105 km where the O share is small), and electron impact on O in
    proportion to the O share :math:`f_O` of ionization. :math:`\\epsilon_A` =
    :data:`N2A_PER_ION_PAIR`, :math:`b_{18}` = :data:`BRANCH_O1S_N2A`, :math:`b_{DR}` =
    :data:`BRANCH_O1S_O2P`, :math:`\\epsilon_O` = :data:`O1S_PER_O_IONIZATION`. Every O₂⁺ is taken
    to recombine: O₂⁺ + NO and O₂⁺ + N, which compete with recombination when the electron
    density is low, are left out (the tables carry neither NO, N nor electrons, and keeping
    them would make light non-linear in flux). That is the bright-aurora limit; at
    1 erg cm⁻² s⁻¹ it overstates this term, by an estimated 10-40 % (n_e ~ 10⁵ cm⁻³ against
    NO ~ 10⁷-10⁸ cm⁻³ near 100 km), which the calibrated efficiencies absorb.

    Examples
    --------
    >>> p = production_O1S(np.array([95e3, 110e3]), "NRLMSIS 2.1 medium")
    >>> bool(p[0] < p[1] < 0.2)
    True
    """
    n = atmosphere_at(altitude_m, resolve_atmosphere(table))
    return np.nan_to_num(_productions(*n)[1], nan=0.0)


def production_O1D(altitude_m: npt.ArrayLike, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """O(¹D) atoms produced per ion pair, dimensionless (0 outside the table).

    :math:`P_{1D} = \\epsilon_{1D} + \\epsilon_{1D,O} f_O` with :data:`O1D_PER_ION_PAIR` and
    :data:`O1D_PER_O_IONIZATION`.

    Examples
    --------
    >>> p = production_O1D(np.array([100e3, 300e3]), "NRLMSIS 2.1 medium")
    >>> bool(0.8 < p[0] < p[1] < 1.7)
    True
    """
    n = atmosphere_at(altitude_m, resolve_atmosphere(table))
    return np.nan_to_num(_productions(*n)[2], nan=0.0)


def radiative_fraction_O1S(altitude_m: np.ndarray, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """Fraction of O(¹S) atoms that emit 557.7 nm: :math:`A_{5577} / (A_{5577} + A_{2972} + \\sum_i k_i n_i)`.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape.
    table
        Neutral atmosphere supplying :math:`n_{O_2}`, :math:`n_O` and :math:`T` (table,
        name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).

    Returns
    -------
    numpy.ndarray
        Dimensionless fraction in [0, 1); 0 outside the table and for non-finite altitude.

    References
    ----------
    :cite:`Solomon1988` (GLOW rates; 50 % quenched near 86 km, 98 % radiative at 110 km).

    Examples
    --------
    >>> f = radiative_fraction_O1S(np.array([110e3]))
    >>> bool(0.9 < f[0] < 0.96)
    True
    """
    loss_1s, _ = loss_rates(altitude_m, table)
    return np.nan_to_num(A_5577 / loss_1s, nan=0.0)


def radiative_fraction_O1D(altitude_m: np.ndarray, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """Fraction of O(¹D) atoms that emit 630.0 nm: :math:`A_{6300} / (A_{6300} + A_{6364} + \\sum_i k_i n_i)`.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape.
    table
        Neutral atmosphere supplying :math:`n_{N_2}`, :math:`n_{O_2}`, :math:`n_O`, :math:`T`
        (table, name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).

    Returns
    -------
    numpy.ndarray
        Dimensionless fraction in [0, 0.76); 0 outside the table and for non-finite altitude.
        The fraction of O(¹D) that *radiates* at all (630.0 + 636.4 nm) is this times
        :math:`(A_{6300} + A_{6364}) / A_{6300}`.

    References
    ----------
    :cite:`Solomon1988` (GLOW rates; 90 % quenched below ≈190-210 km).

    Examples
    --------
    >>> f = radiative_fraction_O1D(np.array([150e3, 300e3]))
    >>> bool(f[0] < 0.02 < 0.5 < f[1])
    True
    """
    _, loss_1d = loss_rates(altitude_m, table)
    return np.nan_to_num(A_6300 / loss_1d, nan=0.0)


def line_yields(
    altitude_m: np.ndarray, table: AtmosphereTable | str | None = None, efficiencies: Efficiencies = CALIBRATED
) -> np.ndarray:
    """Photons per ion pair at each line, evaluated exactly at the given altitudes.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, shape S.
    table
        Neutral atmosphere (table, name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).
    efficiencies
        The calibrated numbers, :data:`CALIBRATED` unless a fit is trying others.

    Returns
    -------
    numpy.ndarray
        Photons per ion pair, shape S + (3,), lines in the order of
        :data:`physics.constants.LINES`; zero outside the table's altitude range, never NaN.

    Notes
    -----
    :math:`Y_{4278} = y_{N_2} f_{N_2}`, :math:`Y_{5577} = P_{1S}\\,A_{5577}/L_{1S}`,
    :math:`Y_{6300} = P_{1D}\\,A_{6300}/L_{1D}` with :func:`ionization_fractions`,
    :func:`production_O1S`, :func:`production_O1D` and the loss rates :math:`L` of
    :func:`loss_rates`.

    Examples
    --------
    >>> y = line_yields(np.array([110e3]))
    >>> bool(4.0 < y[0, 1] / y[0, 0] < 7.0)
    True
    """
    tab = resolve_atmosphere(table)
    z = np.asarray(altitude_m, dtype=np.float64)
    n_n2, n_o2, n_o, t = atmosphere_at(z, tab)
    y_4278, p_1s, p_1d = _productions(n_n2, n_o2, n_o, t, efficiencies)
    loss_1s, loss_1d = loss_rates_from_densities(n_n2, n_o2, n_o, t)
    out = np.empty(z.shape + (len(LINES),), dtype=np.float64)
    out[..., 0] = y_4278
    out[..., 1] = p_1s * A_5577 / loss_1s
    out[..., 2] = p_1d * A_6300 / loss_1d
    return np.nan_to_num(out, nan=0.0)


@dataclass(frozen=True)
class EmissionModel:
    """Line yields tabulated on a regular altitude grid, for fast per-point lookup.

    Parameters
    ----------
    altitude0_m
        Altitude of the first node in metres.
    step_m
        Node spacing in metres.
    photons_per_joule
        Shape (n_nodes, 3): photons per joule of deposited power at each node and line
        (line yield / :data:`ENERGY_PER_ION_PAIR`).
    atmosphere
        Name of the atmosphere table the yields came from (for metadata).
    base, slope
        Shape (3, n_nodes - 1): per line, the node value and the difference to the next
        node (precomputed so the lookup is one gather each).
    """

    altitude0_m: float
    step_m: float
    photons_per_joule: np.ndarray
    atmosphere: str
    base: np.ndarray
    slope: np.ndarray

    @property
    def altitude_range_m(self) -> tuple[float, float]:
        """Lowest and highest altitude with emission, in metres."""
        n = self.photons_per_joule.shape[0]
        return self.altitude0_m, self.altitude0_m + (n - 1) * self.step_m


def emission_model(table: AtmosphereTable | str | None = None, step_m: float = 100.0) -> EmissionModel:
    """Tabulate :func:`line_yields` on a regular grid over the atmosphere's altitude range.

    Parameters
    ----------
    table
        Neutral atmosphere (table, name, or ``None`` for :data:`DEFAULT_ATMOSPHERE`).
    step_m
        Node spacing in metres, in (0, 10 000]. With 100 m, linear interpolation
        between nodes departs from :func:`line_yields` by < 0.2 % (the quenching
        profiles vary on the 5-30 km scale height).

    Returns
    -------
    EmissionModel

    Examples
    --------
    >>> m = emission_model(step_m=1000.0)
    >>> m.photons_per_joule.shape, m.atmosphere
    ((431, 3), 'NRLMSIS 2.1 medium')
    """
    if not (np.isfinite(step_m) and 0.0 < step_m <= 10_000.0):
        raise ValueError(f"step_m = {step_m!r} is invalid: it must be in (0, 10000] m")
    table = resolve_atmosphere(table)
    lo, hi = table.altitude_range_m
    n = int(np.floor((hi - lo) / step_m + 1e-9)) + 1
    z = lo + step_m * np.arange(n)
    values = line_yields(z, table) / ENERGY_PER_ION_PAIR
    base = np.ascontiguousarray(values[:-1].T)
    slope = np.ascontiguousarray((values[1:] - values[:-1]).T)
    for a in (values, base, slope):
        a.setflags(write=False)
    return EmissionModel(float(lo), float(step_m), values, table.name, base, slope)


DEFAULT_MODEL: EmissionModel = emission_model()
"""The emission model on :data:`DEFAULT_ATMOSPHERE` (NRLMSIS 2.1 medium, 70-500 km) at 100 m
altitude steps; :func:`physics.bake.bake` uses it unless given another."""


def line_photon_rates(altitude_m: np.ndarray, power_w: np.ndarray, model: EmissionModel = DEFAULT_MODEL) -> np.ndarray:
    """Photons per second emitted at each line by each emission point.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` of each point above the spherical Earth in metres, shape (N,).
    power_w
        Power :math:`P` deposited at each point (the share of the beam's energy flux it
        carries) in W, shape (N,), finite and ≥ 0.
    model
        Tabulated yields, :data:`DEFAULT_MODEL` by default.

    Returns
    -------
    numpy.ndarray
        Shape (N, 3) float64, photons s⁻¹ at 427.8, 557.7, 630.0 nm (order of
        :data:`physics.constants.LINES`). Zero outside the model's altitude range and for
        non-finite altitudes; never NaN. The array is Fortran-ordered (each line's column
        is contiguous), which is what :meth:`physics.voxels.SparseGrids.add` reads fastest.

    Raises
    ------
    ValueError
        If the shapes differ or ``power_w`` has negative or non-finite values.

    Notes
    -----
    :math:`\\dot N_\\ell = P / \\Delta\\epsilon \\cdot Y_\\ell(z)` with the yields
    :math:`Y_\\ell` of :func:`line_yields`, interpolated linearly from the model's table by
    index arithmetic (no search). The excited states are taken to emit where they are
    produced; their drift during the lifetime is :mod:`physics.spread`, by which the bake
    spreads each line's emission.

    References
    ----------
    :cite:`Solomon1988`; seed §3.3-3.4.

    Examples
    --------
    >>> r = line_photon_rates(np.array([110e3, 50e3]), np.array([1.0, 1.0]))
    >>> r.shape
    (2, 3)
    >>> print(f"{r[0, 0]:.3g}")  # YIELD_4278_N2 (0.0204) x N2 share (0.70) per 35 eV
    2.55e+15
    >>> r[1].tolist()
    [0.0, 0.0, 0.0]
    """
    z = np.asarray(altitude_m, dtype=np.float64).reshape(-1)
    p = np.asarray(power_w, dtype=np.float64).reshape(-1)
    if z.shape != p.shape:
        raise ValueError(f"altitude_m and power_w must have the same length, got {z.shape[0]} and {p.shape[0]}")
    if p.size and not (np.isfinite(p).all() and p.min() >= 0.0):
        raise ValueError("power_w must be finite and >= 0 W for every emission point")
    n_nodes = model.photons_per_joule.shape[0]
    f = (z - model.altitude0_m) * (1.0 / model.step_m)
    inside = (f >= 0.0) & (f <= n_nodes - 1)  # False for NaN
    p = np.where(inside, p, 0.0)
    f = np.where(inside, f, 0.0)
    i = np.minimum(f.astype(np.intp), n_nodes - 2)
    w = f - i
    out = np.empty((len(LINES), z.size), dtype=np.float64)
    for line in range(len(LINES)):
        v = model.base[line].take(i)
        v += model.slope[line].take(i) * w
        v *= p
        out[line] = v
    return out.T
