# SPDX-License-Identifier: GPL-3.0-or-later
"""Electron energy spectra of a sheet: monoenergetic, Maxwellian, and mixtures of them.

A spectrum says what the model needs: the ion-pair production profile :math:`q(z)` it gives
for an energy flux on a neutral atmosphere (the light of :mod:`physics.brightness` follows from
it, and a bake weights its beams' points by it through
:meth:`physics.deposition.DepositionWeights.for_spectrum`). Beams in a bake all share the
sheet's nominal energy; :meth:`sample_energies` draws energies weighted by energy flux for
checking the profiles against a sum of monoenergetic beams (``tests/physics/test_spectra.py``).

-   :class:`Monoenergetic` : all electrons at one energy :math:`E` (:cite:`Fang2010`).
-   :class:`Maxwellian` : :math:`\\phi(E) \\propto E \\exp(-E/E_0)`, characteristic energy
    :math:`E_0`, mean energy :math:`2E_0` (:cite:`Fang2008`; GLOW's Maxwellian).
-   :class:`Mixture` : components with fractions of the energy flux.
-   :data:`SPECTRA`, :func:`spectrum` : the registry, by name, validated.

References
----------
-   :cite:`Fang2010` : Fang, X. et al. (2010). Parameterization of monoenergetic electron
    impact ionization. Geophysical Research Letters, 37, L22106. doi:10.1029/2010GL045406
-   :cite:`Fang2008` : Fang, X. et al. (2008). Electron impact ionization: A new
    parameterization for 100 eV to 1 MeV electrons. Journal of Geophysical Research, 113,
    A09311. doi:10.1029/2008JA013384
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .atmosphere import USSA76, AtmosphereTable
from .deposition import ENERGY_RANGE_KEV, ionization_rate_Fang2008, ionization_rate_Fang2010

__all__ = ["Monoenergetic", "Maxwellian", "Mixture", "Spectrum", "SPECTRA", "spectrum"]


def _valid_energy(name: str, value: float) -> float:
    lo, hi = ENERGY_RANGE_KEV
    v = float(value)
    if not (np.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name} = {value!r} is out of range; valid range [{lo:g}, {hi:g}] keV")
    return v


@dataclass(frozen=True)
class Monoenergetic:
    """Isotropic monoenergetic electrons (:cite:`Fang2010`).

    Parameters
    ----------
    energy_kev
        Electron energy :math:`E` in keV, 0.1-1000.

    Examples
    --------
    >>> s = Monoenergetic(5.0)
    >>> s.mean_energy_kev
    5.0
    >>> s.sample_energies(np.random.default_rng(0), 3).tolist()
    [5.0, 5.0, 5.0]
    """

    energy_kev: float

    kind = "mono"

    def __post_init__(self) -> None:
        object.__setattr__(self, "energy_kev", _valid_energy("energy_kev", self.energy_kev))

    @property
    def mean_energy_kev(self) -> float:
        """Mean electron energy in keV (number-flux weighted)."""
        return self.energy_kev

    def ionization_rate(
        self, altitude_m: npt.ArrayLike, energy_flux_erg: float, table: AtmosphereTable = USSA76
    ) -> np.ndarray:
        """Ion-pair production rate :math:`q(z)` in cm⁻³ s⁻¹ for energy flux :math:`Q` in erg cm⁻² s⁻¹."""
        return ionization_rate_Fang2010(altitude_m, self.energy_kev, energy_flux_erg, table)

    def sample_energies(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Energies in keV of ``n`` beams that each carry an equal share of the energy flux."""
        return np.full(int(n), self.energy_kev)

    def to_dict(self) -> dict:
        """Plain-data form, e.g. for metadata: ``{"kind": "mono", "energy_kev": E}``."""
        return {"kind": self.kind, "energy_kev": self.energy_kev}


@dataclass(frozen=True)
class Maxwellian:
    """Isotropic Maxwellian :math:`\\phi(E) = Q_0 E \\exp(-E/E_0) / (2E_0^3)` (:cite:`Fang2008`).

    Parameters
    ----------
    e0_kev
        Characteristic energy :math:`E_0` in keV, 0.1-1000 (the mode of the number flux;
        mean energy :math:`2E_0`, as in GLOW).

    Notes
    -----
    :meth:`ionization_rate` is the Fang 2008 parameterisation fitted to transport runs for
    this spectrum (total ionization within a few per cent, :cite:`Fang2010`, :cite:`Fang2008`).
    :meth:`sample_energies` draws electron energies weighted by energy flux,
    :math:`E\\,\\phi(E) \\propto E^2 e^{-E/E_0}`, i.e. a gamma distribution of shape 3 and
    scale :math:`E_0`, clipped to Fang's 0.1-1000 keV. Beams that then deposit by Fang 2010
    monoenergetic profiles sum to the Fang 2010 profile integrated over the Maxwellian,
    which agrees with Fang 2008 in peak altitude to ~2 km (see tests).

    Examples
    --------
    >>> s = Maxwellian(2.0)
    >>> s.mean_energy_kev
    4.0
    >>> e = s.sample_energies(np.random.default_rng(1), 100_000)
    >>> bool(abs(e.mean() / 6.0 - 1) < 0.01)  # energy-flux weighted mean 3 E0
    True
    """

    e0_kev: float

    kind = "maxwellian"

    def __post_init__(self) -> None:
        object.__setattr__(self, "e0_kev", _valid_energy("e0_kev", self.e0_kev))

    @property
    def mean_energy_kev(self) -> float:
        """Mean electron energy :math:`2E_0` in keV (number-flux weighted)."""
        return 2.0 * self.e0_kev

    def ionization_rate(
        self, altitude_m: npt.ArrayLike, energy_flux_erg: float, table: AtmosphereTable = USSA76
    ) -> np.ndarray:
        """Ion-pair production rate :math:`q(z)` in cm⁻³ s⁻¹ for energy flux :math:`Q_0` in erg cm⁻² s⁻¹."""
        return ionization_rate_Fang2008(altitude_m, self.e0_kev, energy_flux_erg, table)

    def sample_energies(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Energies in keV of ``n`` beams that each carry an equal share of the energy flux."""
        lo, hi = ENERGY_RANGE_KEV
        return np.clip(rng.gamma(3.0, self.e0_kev, int(n)), lo, hi)

    def to_dict(self) -> dict:
        """Plain-data form: ``{"kind": "maxwellian", "e0_kev": E0}``."""
        return {"kind": self.kind, "e0_kev": self.e0_kev}


@dataclass(frozen=True)
class Mixture:
    """A sum of spectra, each carrying a fraction of the total energy flux.

    Parameters
    ----------
    components
        Pairs ``(weight, spectrum)``; weights are finite, ≥ 0, not all zero, and are
        normalised to fractions of the energy flux.

    Examples
    --------
    A soft Maxwellian with a hard monoenergetic (inverted-V) peak:

    >>> m = Mixture(((3.0, Maxwellian(0.5)), (1.0, Monoenergetic(8.0))))
    >>> [round(w, 2) for w, _ in m.components]
    [0.75, 0.25]
    """

    components: tuple

    kind = "mixture"

    def __post_init__(self) -> None:
        comps = tuple(self.components)
        if not comps:
            raise ValueError("mixture components must not be empty")
        weights = np.array([float(w) for w, _ in comps])
        if not (np.isfinite(weights).all() and (weights >= 0).all() and weights.sum() > 0):
            raise ValueError(f"mixture weights {weights.tolist()} must be finite, >= 0 and not all zero")
        for _, s in comps:
            if not isinstance(s, (Monoenergetic, Maxwellian, Mixture)):
                raise ValueError(f"mixture component {s!r} is not a spectrum")
        fractions = weights / weights.sum()
        object.__setattr__(self, "components", tuple((float(f), s) for f, (_, s) in zip(fractions, comps)))

    @property
    def mean_energy_kev(self) -> float:
        """Number-flux weighted mean energy in keV."""
        number = sum(f / s.mean_energy_kev for f, s in self.components)
        return 1.0 / number

    def ionization_rate(
        self, altitude_m: npt.ArrayLike, energy_flux_erg: float, table: AtmosphereTable = USSA76
    ) -> np.ndarray:
        """Ion-pair production rate in cm⁻³ s⁻¹: the flux-weighted sum of the components'."""
        q: np.ndarray | None = None
        for f, s in self.components:
            part = s.ionization_rate(altitude_m, energy_flux_erg * f, table)
            q = part if q is None else q + part
        assert q is not None  # a mixture has at least one component (checked at construction)
        return q

    def sample_energies(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Energies in keV of ``n`` beams (equal energy-flux shares): component by fraction, then its draw."""
        n = int(n)
        fractions = np.array([f for f, _ in self.components])
        pick = rng.choice(len(fractions), size=n, p=fractions)
        out = np.empty(n)
        for i, (_, s) in enumerate(self.components):
            mask = pick == i
            out[mask] = s.sample_energies(rng, int(mask.sum()))
        return out

    def to_dict(self) -> dict:
        """Plain-data form: ``{"kind": "mixture", "components": [[fraction, {...}], ...]}``."""
        return {"kind": self.kind, "components": [[f, s.to_dict()] for f, s in self.components]}


Spectrum = Monoenergetic | Maxwellian | Mixture
"""Any electron spectrum of this module."""

SPECTRA: dict[str, Callable[[float], Spectrum]] = {
    "mono": Monoenergetic,
    "maxwellian": Maxwellian,
}
"""Single-parameter spectra by name: name -> constructor taking the energy in keV
(:math:`E` for ``mono``, :math:`E_0` for ``maxwellian``). Mixtures are built from these."""


def spectrum(kind: str, energy_kev: float) -> Spectrum:
    """The spectrum named ``kind`` at energy ``energy_kev`` (keV).

    Parameters
    ----------
    kind
        A key of :data:`SPECTRA`: ``"mono"`` or ``"maxwellian"``.
    energy_kev
        :math:`E` (mono) or :math:`E_0` (Maxwellian) in keV, 0.1-1000.

    Raises
    ------
    ValueError
        Unknown kind (the message lists the valid ones) or energy out of range.

    Examples
    --------
    >>> spectrum("maxwellian", 2.0)
    Maxwellian(e0_kev=2.0)
    """
    try:
        make = SPECTRA[kind]
    except (KeyError, TypeError):
        raise ValueError(f"spectrum {kind!r} is invalid; it must be one of {', '.join(SPECTRA)}") from None
    return make(energy_kev)
