# SPDX-License-Identifier: GPL-3.0-or-later
"""How far an excited emitter drifts before it radiates: per-line lifetime and diffusion length.

Seed §4 blurs each colour channel of the image with its own Gaussian (red widest, blue
none), because O(¹D) lives ~110 s, O(¹S) ~0.7 s and N₂⁺(B) well under a millisecond. In
3D the same effect is diffusion of the excited atom through the neutral gas during its
effective lifetime; the voxelizer (issue 5) blurs each line's grid with it.

-   :func:`effective_lifetime` : :math:`\\tau = 1/(A + \\sum_i k_i n_i)` per line, s.
-   :func:`diffusion_coefficient_O` : :math:`D` of an O atom in the N₂/O₂/O mixture,
    m² s⁻¹ (hard-sphere kinetic theory).
-   :func:`diffusion_sigma` : per-axis Gaussian σ = :math:`\\sqrt{2 D \\tau}` of the
    emission point spread, m, per line.

Model
-----
An atom created at the origin and emitting at an exponentially distributed time
:math:`t` (mean :math:`\\tau`) has diffused with per-axis variance :math:`2Dt`; averaged over
:math:`t` the emission is spread with per-axis variance :math:`2D\\tau` (3D rms displacement
:math:`\\sqrt{6D\\tau}`). :math:`D` is the first Chapman-Enskog approximation for rigid
spheres, :math:`D_{Oj} = \\frac{3}{8 n d_{Oj}^2}\\sqrt{k_B T/(2\\pi\\mu_{Oj})}`, combined over
the mixture by Blanc's law, :math:`1/D = \\sum_j x_j / D_{Oj}` (:cite:`Chapman1970`), with
collision diameters :math:`d_{Oj} = (\\sigma_O + \\sigma_j)/2` from the Lennard-Jones
:math:`\\sigma` of :cite:`Svehla1962`. Altitude-local: :math:`D` and :math:`\\tau` are taken at
the emission altitude, which is fair while :math:`\\sqrt{2D\\tau}` stays below the scale
height; above ~300 km the red spread reaches tens of km and becomes only indicative
(the gas is nearly collisionless there). Gravity, winds and the hot (non-thermal) speed of
freshly made O(¹D) are not modelled. 427.8 nm is prompt: N₂⁺(B) lives ≈ 65 ns
(:cite:`Gilmore1992`), a spread of millimetres (the same O-atom :math:`D` is used for it: an
upper bound for an ion tied to the field).

Typical values on NRLMSIS 2.1 medium (per-axis σ): 630.0 nm 2 km at 200 km, 8 km at 250 km,
20 km at 300 km (τ = 12 / 42 / 80 s; radiative lifetime 107.5 s); 557.7 nm 24 m at 110 km, 0.2 km at 150 km
(τ ≈ 0.9 s); 427.8 nm 6 mm at 110 km. The seed's image-space blur (red σ 4.75 px at
218 px/35°, ≈ 3 km at 250 km range) is of the same order for red.

References
----------
-   :cite:`Chapman1970` : Chapman, S., & Cowling, T. G. (1970). The Mathematical Theory of
    Non-uniform Gases (3rd ed.), Cambridge University Press, §10.3 (rigid elastic spheres),
    ISBN 978-0-521-40844-8.
-   :cite:`Svehla1962` : Svehla, R. A. (1962). Estimated viscosities and thermal
    conductivities of gases at high temperatures. NASA TR R-132 (Lennard-Jones σ: N₂
    3.798 Å, O₂ 3.467 Å, O 3.050 Å).
-   :cite:`Gilmore1992` : Gilmore, F. R., Laher, R. R., & Espy, P. J. (1992). Franck-Condon
    factors, r-centroids, electronic transition moments, and Einstein coefficients for many
    nitrogen and oxygen band systems. J. Phys. Chem. Ref. Data 21, 1005.
    doi:10.1063/1.555910
-   Einstein A and quenching rates: :mod:`physics.chemistry` (GLOW's rates: :cite:`Solomon1988`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .atmosphere import MASS_N2, MASS_O, MASS_O2, AtmosphereTable, atmosphere_at, resolve_atmosphere
from .chemistry import loss_rates_from_densities
from .constants import BOLTZMANN, LINES

if TYPE_CHECKING:  # annotations only (these modules import this one, or are heavy)
    from .beams import EmissionChunk
    from .voxels import SparseGrids

__all__ = [
    "LIFETIME_4278",
    "DIAMETER_N2",
    "DIAMETER_O2",
    "DIAMETER_O",
    "effective_lifetime",
    "diffusion_coefficient_O",
    "diffusion_sigma",
    "SpreadTable",
    "point_normals",
    "SPREAD_THRESHOLD",
    "deposit_spread",
]

LIFETIME_4278: float = 6.5e-8
"""Radiative lifetime of N₂⁺(B²Σu⁺, v=0) in s (≈ 65 ns, :cite:`Gilmore1992`); 427.8 nm is
prompt and unquenched at auroral heights."""

DIAMETER_N2: float = 3.798e-10
"""Lennard-Jones collision diameter :math:`\\sigma` of N₂ in m (:cite:`Svehla1962`)."""

DIAMETER_O2: float = 3.467e-10
"""Lennard-Jones collision diameter :math:`\\sigma` of O₂ in m (:cite:`Svehla1962`)."""

DIAMETER_O: float = 3.050e-10
"""Lennard-Jones collision diameter :math:`\\sigma` of O in m (:cite:`Svehla1962`)."""


def effective_lifetime(altitude_m: npt.ArrayLike, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """Effective lifetime :math:`\\tau = 1/(A + \\sum_i k_i n_i)` of each line's emitter, in s.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape S.
    table
        Neutral atmosphere (table, name, or ``None`` for the emission model's default).

    Returns
    -------
    numpy.ndarray
        Shape S + (3,), seconds, lines in the order of :data:`physics.constants.LINES`:
        N₂⁺(B) (:data:`LIFETIME_4278`), O(¹S), O(¹D). Zero outside the table (nothing is
        emitted there), never NaN.

    Examples
    --------
    >>> tau = effective_lifetime(np.array([110e3, 300e3]), "NRLMSIS 2.1 medium")
    >>> bool(0.7 < tau[0, 1] < 0.95 and 60 < tau[1, 2] < 130)
    True
    """
    tab = resolve_atmosphere(table)
    z = np.asarray(altitude_m, dtype=np.float64)
    n_n2, n_o2, n_o, t = atmosphere_at(z, tab)
    loss_1s, loss_1d = loss_rates_from_densities(n_n2, n_o2, n_o, t)
    inside = np.isfinite(loss_1s)
    out = np.zeros(z.shape + (len(LINES),))
    out[..., 0] = np.where(inside, LIFETIME_4278, 0.0)
    out[..., 1] = np.where(inside, 1.0 / np.where(inside, loss_1s, 1.0), 0.0)
    out[..., 2] = np.where(inside, 1.0 / np.where(inside, loss_1d, 1.0), 0.0)
    return out


def diffusion_coefficient_O(altitude_m: npt.ArrayLike, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """Diffusion coefficient :math:`D` of an O atom in the local N₂/O₂/O gas, in m² s⁻¹.

    Parameters
    ----------
    altitude_m
        Altitude :math:`z` in metres, any shape.
    table
        Neutral atmosphere (table, name, or ``None`` for the emission model's default).

    Returns
    -------
    numpy.ndarray
        :math:`D` in m² s⁻¹ (rigid-sphere Chapman-Enskog, Blanc's law over N₂, O₂, O);
        zero outside the table, never NaN.

    Examples
    --------
    At 110 km the gas is dense (:math:`D` ~ 10² m² s⁻¹); at 300 km it is ~10⁵ times thinner:

    >>> d = diffusion_coefficient_O(np.array([110e3, 300e3]), "NRLMSIS 2.1 medium")
    >>> bool(50 < d[0] < 1000 and 1e6 < d[1] < 1e8)
    True
    """
    n_n2, n_o2, n_o, t = atmosphere_at(np.asarray(altitude_m, dtype=np.float64), resolve_atmosphere(table))
    inv: np.ndarray | float = 0.0
    n = n_n2 + n_o2 + n_o
    for n_j, m_j, d_j in ((n_n2, MASS_N2, DIAMETER_N2), (n_o2, MASS_O2, DIAMETER_O2), (n_o, MASS_O, DIAMETER_O)):
        mu = MASS_O * m_j / (MASS_O + m_j)
        d = 0.5 * (DIAMETER_O + d_j)
        # D_Oj = 3/(8 n d^2) sqrt(kT/(2 pi mu)); Blanc: 1/D = sum_j x_j / D_Oj = sum_j n_j 8 d^2 / (3 sqrt(...))
        inv = inv + n_j * 8.0 * d * d / (3.0 * np.sqrt(BOLTZMANN * t / (2.0 * np.pi * mu)))
    out = 1.0 / inv
    return np.where(np.isfinite(out) & (n > 0), out, 0.0)


def diffusion_sigma(altitude_m: npt.ArrayLike, table: AtmosphereTable | str | None = None) -> np.ndarray:
    """Per-axis Gaussian spread :math:`\\sigma = \\sqrt{2 D \\tau}` of each line's emission, in m.

    Parameters
    ----------
    altitude_m
        Emission altitude :math:`z` in metres, any shape S.
    table
        Neutral atmosphere (table, name, or ``None`` for the emission model's default).

    Returns
    -------
    numpy.ndarray
        Shape S + (3,), metres, lines in the order of :data:`physics.constants.LINES`; the 3D
        rms displacement is :math:`\\sqrt{3}\\,\\sigma`. Zero outside the table.

    Notes
    -----
    The voxelizer's per-line blur (issue 5): red wide and high, green small, blue none.

    Examples
    --------
    >>> s = diffusion_sigma(np.array([110e3, 250e3]), "NRLMSIS 2.1 medium")
    >>> bool(s[0, 0] < 0.01 < 1 < s[0, 1] < 100 < 1e3 < s[1, 2])
    True
    """
    tau = effective_lifetime(altitude_m, table)
    d = diffusion_coefficient_O(altitude_m, table)
    return np.sqrt(2.0 * d[..., None] * tau)


@dataclass(frozen=True)
class SpreadTable:
    """:func:`diffusion_sigma` tabulated on a regular altitude grid, for per-point lookup.

    Parameters
    ----------
    altitude0_m, step_m
        First node and spacing in metres.
    sigma_m
        Shape (n_nodes, 3): per-axis spread of each line at each node, metres.
    """

    altitude0_m: float
    step_m: float
    sigma_m: np.ndarray

    @classmethod
    def build(cls, table: AtmosphereTable | str | None = None, step_m: float = 250.0) -> SpreadTable:
        """Tabulate over the atmosphere table's altitude range (zero spread outside it)."""
        atmosphere = resolve_atmosphere(table)
        low, high = atmosphere.altitude_range_m
        grid = np.arange(low, high + 0.5 * step_m, step_m)
        return cls(float(low), float(step_m), np.nan_to_num(diffusion_sigma(grid, atmosphere)))

    def __call__(self, altitude_m: np.ndarray) -> np.ndarray:
        """Per-axis spread (N, 3) in metres at the points' altitudes (nearest node; 0 outside)."""
        index = np.rint((np.asarray(altitude_m, dtype=np.float64) - self.altitude0_m) / self.step_m)
        valid = np.isfinite(index) & (index >= 0) & (index < self.sigma_m.shape[0])
        out = np.zeros((index.shape[0], 3))
        out[valid] = self.sigma_m[index[valid].astype(np.int64)]
        return out


_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _splitmix64(x: np.ndarray | np.uint64) -> np.ndarray:
    """SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mix, wrapping arithmetic."""
    with np.errstate(over="ignore"):
        x = x + _GOLDEN
        x = (x ^ (x >> np.uint64(30))) * _MIX1
        x = (x ^ (x >> np.uint64(27))) * _MIX2
        return np.asarray(x ^ (x >> np.uint64(31)))


def point_normals(seed: int, beam_id: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Three standard normal numbers per emission point, fixed by (seed, beam, t) alone.

    The excited atoms' diffusion is drawn per point from a counter-based hash rather than a
    stream, so the grids do not depend on how the points were chunked.

    Parameters
    ----------
    seed
        The aurora's seed.
    beam_id
        (N,) global beam index of each point.
    t
        (N,) float32 path parameter of each point (strictly increasing along a beam).

    Returns
    -------
    numpy.ndarray
        (N, 3) float64, independent standard normals (Box-Muller on 53-bit uniforms).

    Examples
    --------
    >>> z = point_normals(1, np.arange(100_000), np.full(100_000, 0.5, np.float32))
    >>> bool(abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01)
    True
    """
    key = _splitmix64(np.asarray(beam_id, dtype=np.uint64) ^ _splitmix64(np.uint64(seed & 0xFFFFFFFFFFFFFFFF)))
    key = _splitmix64(key ^ np.asarray(t, dtype=np.float32).view(np.uint32).astype(np.uint64))
    out = np.empty((key.shape[0], 3))
    scale = 1.0 / 9007199254740992.0  # 2**-53
    for axis in range(3):
        a = _splitmix64(key + np.uint64(2 * axis + 1))
        b = _splitmix64(key + np.uint64(2 * axis + 2))
        u1 = ((a >> np.uint64(11)).astype(np.float64) + 1.0) * scale  # (0, 1]: log is finite
        u2 = (b >> np.uint64(11)).astype(np.float64) * scale
        out[:, axis] = np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
    return out


SPREAD_THRESHOLD: float = 0.25
"""Lines whose excited-state spread σ is below this fraction of the voxel edge are deposited at
the emission point: the trilinear deposit's own kernel (±1 voxel) already dwarfs them."""


def deposit_spread(
    grids: SparseGrids, chunk: EmissionChunk, rates: np.ndarray, table: SpreadTable, seed: int
) -> np.ndarray:
    """Deposit the light of lines that diffuse by ≥ :data:`SPREAD_THRESHOLD` voxels at jittered points.

    Each excited atom moves by a 3D Gaussian of per-axis σ = √(2Dτ) (:func:`diffusion_sigma`)
    before it radiates: depositing each point's line light at one displaced position, drawn per
    point from a counter-based hash (:func:`point_normals`), is a Monte Carlo convolution with
    that Gaussian whose expectation is exact for σ ≫ voxel; for σ ≪ voxel the line stays where
    it was emitted.

    Parameters
    ----------
    grids
        The :class:`~physics.voxels.SparseGrids` receiving the light.
    chunk
        Emission points (``position``, ``altitude``, ``beam_id``, ``t``; an
        :class:`~physics.beams.EmissionChunk`).
    rates
        (N, n_lines) photons s⁻¹ per point and line.
    table
        The :class:`SpreadTable` of the emission model's atmosphere.
    seed
        Seed of the diffusion draws.

    Returns
    -------
    numpy.ndarray
        ``rates`` with the light deposited here removed (``rates`` itself when nothing spreads).
    """
    sigma = table(chunk.altitude)
    wide = sigma > SPREAD_THRESHOLD * grids.voxel_size_m
    if not wide.any():
        return rates
    rates = np.array(rates)  # writable copy
    for line in np.flatnonzero(wide.any(axis=0)):
        mask = wide[:, line] & (rates[:, line] > 0.0)
        if not mask.any():
            continue
        normals = point_normals(seed + int(line), chunk.beam_id[mask], chunk.t[mask])
        moved = chunk.position[mask] + normals * sigma[mask, line, None]
        only = np.zeros((int(mask.sum()), rates.shape[1]))
        only[:, line] = rates[mask, line]
        # A Gaussian of a voxel or more is smooth already: the cheap nearest deposit suffices.
        coarse = sigma[mask, line] >= grids.voxel_size_m
        for chosen, deposit in ((coarse, "nearest"), (~coarse, "trilinear")):
            if chosen.any():
                grids.add(moved[chosen], only[chosen], deposit=deposit)
        rates[mask, line] = 0.0
    return rates
