# SPDX-License-Identifier: GPL-3.0-or-later
"""Light from deposited power: photons per second per emission point at the three lines.

Seed §3.3-3.4 samples published spectral-ratio and intensity-vs-height curves at each
emission point. Here they follow from physics: the power an electron beam deposits at a
point becomes ion pairs at 35 eV each; N₂⁺ 1NG 427.8 nm is prompt and proportional to
ionization; O(¹S) 557.7 nm and O(¹D) 630.0 nm are produced with a fixed efficiency per ion
pair and then either radiate or are quenched by collisions with the local neutral gas, so
their yields depend on altitude through :mod:`physics.atmosphere`.

-   :func:`line_yields` : photons per ion pair at each line, exact, at any altitudes.
-   :func:`radiative_fraction_O1S`, :func:`radiative_fraction_O1D` : the fraction of
    excited atoms that emit the line.
-   :class:`EmissionModel`, :func:`emission_model` : the yields tabulated on a fine
    altitude grid, for the per-point hot path.
-   :func:`line_photon_rates` : photons s⁻¹ per point and line from altitude and power.

References
----------
-   :cite:`Solomon1988` : Solomon, S. C., Hays, P. B., & Abreu, V. J. (1988). The auroral
    6300 Å emission: observations and modeling. JGR 93(A9), 9867-9882.
    doi:10.1029/JA093iA09p09867. (GLOW model; rates as coded in ``NCAR/GLOW:gchem.f90``.)
-   :cite:`Fang2010` : Fang, X. et al. (2010). Parameterization of monoenergetic electron
    impact ionization. GRL 37, L22106. doi:10.1029/2010GL045406 (35 eV per ion pair).
-   :cite:`BorstZipf1970` : Borst, W. L., & Zipf, E. C. (1970). Cross section for electron
    impact excitation of the (0,0) first negative band of N₂⁺ from threshold to 3 keV.
    Phys. Rev. A 1, 834.
-   :cite:`Streit1976` : Streit, G. E. et al. (1976). Temperature dependence of O(¹D) rate
    constants for reactions with O₂, N₂, CO₂, O₃, and H₂O. J. Chem. Phys. 65, 4761.
-   :cite:`Slanger1972` : Slanger, T. G., Wood, B. J., & Black, G. (1972). Temperature
    coefficients for N₂O and O(¹S) quenching. Chem. Phys. Lett.
-   ``shared/reference/physics.md`` §2.2 (yields), §3 (Einstein A, quenching).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .atmosphere import USSA76, AtmosphereTable, atmosphere_at
from .constants import ELECTRON_VOLT, LINES

__all__ = [
    "ENERGY_PER_ION_PAIR",
    "YIELD_4278",
    "EFFICIENCY_O1S",
    "EFFICIENCY_O1D",
    "A_5577",
    "A_2972",
    "A_6300",
    "A_6364",
    "radiative_fraction_O1S",
    "radiative_fraction_O1D",
    "line_yields",
    "EmissionModel",
    "emission_model",
    "DEFAULT_MODEL",
    "line_photon_rates",
]

ENERGY_PER_ION_PAIR: float = 35.0 * ELECTRON_VOLT
"""Mean energy lost per ion pair produced in air, :math:`\\Delta\\epsilon`, in J (35 eV,
:cite:`Fang2010`; GLOW and gemini3d use the same)."""

YIELD_4278: float = 0.0155
"""N₂⁺ 1NG (0,1) 427.8 nm photons per *total* ion pair (1 per ≈65), from GLOW
``out.basic.aur`` column integrals (physics.md §2.2, [derived]). It equals the GLOW
branching 0.11 (N₂⁺(B), :cite:`BorstZipf1970`) × 0.20 ((0,1) band) per N₂ ionization times
the N₂ share of ionization. Prompt: no quenching, no altitude dependence."""

EFFICIENCY_O1S: float = 0.09
"""O(¹S) atoms produced per ion pair, dimensionless. **Provisional calibration**: chosen so
the column ratio I(557.7)/I(427.8) of monoenergetic 1-10 keV beams deposited by
:cite:`Fang2010` on :data:`physics.atmosphere.USSA76` is 5.4-5.6, inside GLOW's 3.6-7.3
band (≈5.5 at 2 keV, physics.md §2.2). The
real production (O₂⁺ recombination, N₂(A) energy transfer, direct impact) depends on
composition; issue 4 replaces this constant."""

EFFICIENCY_O1D: float = 1.0
"""O(¹D) atoms produced per ion pair, dimensionless. **Provisional calibration**: of order
one (every O(¹S) cascades through O(¹D), plus O₂⁺ recombination and N(²D) + O₂), chosen so
that 630.0 nm sits high (volume emission peaking near 200-250 km, fading below ~200 km as
>90 % of O(¹D) is quenched there). With Fang 2010 deposition on USSA76, monoenergetic
beams of 1 / 2 / 5 / 10 / 20 keV then give I(630.0)/I(427.8) = 4.1 / 1.6 / 0.34 / 0.10 /
0.03 against GLOW's 5.4 / 1.7 / 0.33 / 0.10 / 0.04 (physics.md §2.1, F10.7 = 70). Thermal-electron
excitation, the main 630.0 nm source in soft aurora, is not modelled."""

A_5577: float = 1.06
"""Einstein A of O(¹S)→O(¹D) 557.7 nm in s⁻¹ (Kernahan & Pang 1975 as in GLOW
``gchem.f90`` A5; physics.md §3.1)."""

A_2972: float = 0.045
"""Einstein A of O(¹S)→O(³P) 297.2 nm in s⁻¹ (GLOW A4; physics.md §3.1)."""

A_6300: float = 0.00585
"""Einstein A of O(¹D)→O(³P₂) 630.0 nm in s⁻¹ (Baluja & Zeippen 1988 as in GLOW A2)."""

A_6364: float = 0.00185
"""Einstein A of O(¹D)→O(³P₁) 636.4 nm in s⁻¹ (GLOW A3). With :data:`A_6300` the total
radiative rate of O(¹D) is 0.0077 s⁻¹ (lifetime 130 s)."""

_CM3: float = 1.0e-6
"""cm³ in m³: rate coefficients below are quoted in cm³ s⁻¹ and converted once."""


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
(GLOW k10) is omitted: the neutral model carries no electron density yet."""


def radiative_fraction_O1S(altitude_m: np.ndarray, table: AtmosphereTable = USSA76) -> np.ndarray:
    """Fraction of O(¹S) atoms that emit 557.7 nm: :math:`A_{5577} / (A_{5577} + A_{2972} + \\sum_i k_i n_i)`.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape.
    table
        Neutral atmosphere supplying :math:`n_{O_2}`, :math:`n_O` and :math:`T`.

    Returns
    -------
    numpy.ndarray
        Dimensionless fraction in [0, 1); 0 outside the table and for non-finite altitude.

    References
    ----------
    physics.md §3.1-3.3 (GLOW rates; 50 % quenched near 86 km, 98 % radiative at 110 km).

    Examples
    --------
    >>> f = radiative_fraction_O1S(np.array([110e3]))
    >>> bool(0.9 < f[0] < 0.96)
    True
    """
    _, n_o2, n_o, t = atmosphere_at(altitude_m, table)
    loss = A_5577 + A_2972 + _k_o1s_o2(t) * n_o2 + _K_O1S_O * n_o
    return np.nan_to_num(A_5577 / loss, nan=0.0)


def radiative_fraction_O1D(altitude_m: np.ndarray, table: AtmosphereTable = USSA76) -> np.ndarray:
    """Fraction of O(¹D) atoms that emit 630.0 nm: :math:`A_{6300} / (A_{6300} + A_{6364} + \\sum_i k_i n_i)`.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape.
    table
        Neutral atmosphere supplying :math:`n_{N_2}`, :math:`n_{O_2}`, :math:`n_O`, :math:`T`.

    Returns
    -------
    numpy.ndarray
        Dimensionless fraction in [0, 0.76); 0 outside the table and for non-finite altitude.

    References
    ----------
    physics.md §3.1-3.3 (90 % quenched below ≈190-210 km).

    Examples
    --------
    >>> f = radiative_fraction_O1D(np.array([150e3, 300e3]))
    >>> bool(f[0] < 0.02 < 0.5 < f[1])
    True
    """
    n_n2, n_o2, n_o, t = atmosphere_at(altitude_m, table)
    loss = A_6300 + A_6364 + _k_o1d_n2(t) * n_n2 + _k_o1d_o2(t) * n_o2 + _K_O1D_O * n_o
    return np.nan_to_num(A_6300 / loss, nan=0.0)


def line_yields(altitude_m: np.ndarray, table: AtmosphereTable = USSA76) -> np.ndarray:
    """Photons per ion pair at each line, evaluated exactly at the given altitudes.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, shape (N,) (any shape S works: the result is S + (3,)).
    table
        Neutral atmosphere.

    Returns
    -------
    numpy.ndarray
        Photons per ion pair, shape S + (3,), lines in the order of
        :data:`physics.constants.LINES`; zero outside the table's altitude range.

    Examples
    --------
    >>> y = line_yields(np.array([110e3]))
    >>> bool(4.0 < y[0, 1] / y[0, 0] < 7.0)
    True
    """
    z = np.asarray(altitude_m, dtype=np.float64)
    lo, hi = table.altitude_range_m
    inside = np.isfinite(z) & (z >= lo) & (z <= hi)
    out = np.empty(z.shape + (len(LINES),), dtype=np.float64)
    out[..., 0] = np.where(inside, YIELD_4278, 0.0)
    out[..., 1] = EFFICIENCY_O1S * radiative_fraction_O1S(z, table)
    out[..., 2] = EFFICIENCY_O1D * radiative_fraction_O1D(z, table)
    return out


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


def emission_model(table: AtmosphereTable = USSA76, step_m: float = 100.0) -> EmissionModel:
    """Tabulate :func:`line_yields` on a regular grid over the atmosphere's altitude range.

    Parameters
    ----------
    table
        Neutral atmosphere.
    step_m
        Node spacing in metres, in (0, 10 000]. With 100 m, linear interpolation
        between nodes departs from :func:`line_yields` by < 0.1 % (the quenching
        profiles vary on the 5-30 km scale height).

    Returns
    -------
    EmissionModel

    Examples
    --------
    >>> m = emission_model(step_m=1000.0)
    >>> m.photons_per_joule.shape
    (311, 3)
    """
    if not (np.isfinite(step_m) and 0.0 < step_m <= 10_000.0):
        raise ValueError(f"step_m = {step_m!r} is invalid: it must be in (0, 10000] m")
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
"""The emission model on :data:`physics.atmosphere.USSA76` at 100 m altitude steps."""


def line_photon_rates(
    altitude_m: np.ndarray, power_w: np.ndarray, model: EmissionModel = DEFAULT_MODEL
) -> np.ndarray:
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
    :math:`\\dot N_\\ell = P / \\Delta\\epsilon \\cdot Y_\\ell(z)` with :math:`Y_{4278}` =
    :data:`YIELD_4278`, :math:`Y_{5577} = \\eta_{1S} A_{5577}/(A_{1S} + \\sum k n)` and
    :math:`Y_{6300} = \\eta_{1D} A_{6300}/(A_{1D} + \\sum k n)`. The yields are
    interpolated linearly from the model's table by index arithmetic (no search). The
    excited states are assumed to emit where they are produced; their drift during the
    lifetime (0.7 s, 110 s) is the spatial spread of issue 5.

    References
    ----------
    physics.md §2.2 and §3; seed §3.3-3.4.

    Examples
    --------
    >>> r = line_photon_rates(np.array([110e3, 50e3]), np.array([1.0, 1.0]))
    >>> r.shape
    (2, 3)
    >>> print(f"{r[0, 0]:.4g}")  # 0.0155 photons per 35 eV
    2.764e+15
    >>> r[1].tolist()
    [0.0, 0.0, 0.0]
    """
    z = np.asarray(altitude_m, dtype=np.float64).reshape(-1)
    p = np.asarray(power_w, dtype=np.float64).reshape(-1)
    if z.shape != p.shape:
        raise ValueError(
            f"altitude_m and power_w must have the same length, got {z.shape[0]} and {p.shape[0]}"
        )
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
