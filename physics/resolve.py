# SPDX-License-Identifier: GPL-3.0-or-later
"""Resolve parameters into a plan: everything a bake computes once before its first beam.

:mod:`physics.params` holds data, ranges and I/O only; whatever needs a model to turn those
numbers into the quantities the walk and the light use is resolved here, once:

-   the field direction (IGRF-14 at the site when one is set, :mod:`physics.igrf`);
-   each sheet's energy flux (solved from a 557.7 nm target brightness through the light
    model, :func:`physics.brightness.energy_flux_for_brightness`, when one is set);
-   each sheet's deposition weights (:class:`physics.deposition.DepositionWeights`: the light
    follows the spectrum's ionization profile on the emission model's atmosphere);
-   the exposure's time samples (:mod:`physics.motion`) and, per instant, the concrete sheets'
    start points and walk constants (:func:`physics.beams.plan_sheets`).

-   :func:`resolve` : parameters → :class:`Plan`.
-   :func:`field_angles` : inclination and declination of a :class:`~physics.params.FieldParams`.
-   :func:`solved_energy_flux` : a sheet's energy flux in erg cm⁻² s⁻¹.

Stages downstream (:func:`physics.beams.walk`, :func:`physics.bake.bake_grids`) take the plan
and never look the parameters up again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .params import IGRF_ALTITUDE_KM, AuroraParams, FieldParams, SheetParams

if TYPE_CHECKING:  # annotations only
    from .chemistry import EmissionModel

__all__ = ["Plan", "resolve", "field_angles", "solved_energy_flux"]


def field_angles(field: FieldParams) -> tuple[float, float]:
    """Inclination and declination in degrees, from IGRF-14 when the field names a site.

    IGRF is evaluated at :data:`physics.params.IGRF_ALTITUDE_KM` above the site (the height
    of peak auroral emission); without a site the given angles are returned as they are.
    """
    if not field.uses_site:
        return field.inclination_deg, field.declination_deg
    from . import igrf  # imported only when a site is used

    # uses_site: latitude, longitude and year are all set
    assert field.latitude_deg is not None and field.longitude_deg is not None and field.year is not None
    inc, dec, _ = igrf.inclination_declination(field.latitude_deg, field.longitude_deg, IGRF_ALTITUDE_KM, field.year)
    return float(inc), float(dec)


def solved_energy_flux(sheet: SheetParams) -> float:
    """Energy flux in erg cm⁻² s⁻¹: ``energy_flux``, or the flux whose 557.7 nm vertical column
    equals ``brightness_kr`` for the sheet's spectrum on the emission model's default atmosphere."""
    if sheet.brightness_kr is None:
        return sheet.energy_flux
    from .brightness import energy_flux_for_brightness

    return float(energy_flux_for_brightness(sheet.spectrum_model(), target_kr=sheet.brightness_kr))


@dataclass(frozen=True)
class Plan:
    """What a bake needs before its first beam (see :func:`resolve`).

    Attributes
    ----------
    params
        The :class:`~physics.params.AuroraParams` this plan was resolved from.
    inclination_deg, declination_deg
        Field direction, degrees (IGRF's when a site is set).
    field
        Unit field vector :math:`\\hat{B}`, (3,), world frame.
    descent
        Unit descent direction :math:`\\hat{d}` (along ±B, downward), (3,).
    energy_flux
        Per entry of ``params.sheets``: energy flux in erg cm⁻² s⁻¹ (solved when a brightness
        is the target).
    deposition
        Per entry of ``params.sheets``: its :class:`~physics.deposition.DepositionWeights`
        (empty when resolved with ``light=False``).
    times
        Instants in seconds across the exposure (:func:`physics.motion.sample_times`); one
        zero instant for a still aurora or when resolved with ``motion=False``.
    instants
        Per instant: the concrete sheets' :class:`~physics.beams.SheetPlan`, in beam order.
    """

    params: AuroraParams
    inclination_deg: float
    declination_deg: float
    field: np.ndarray
    descent: np.ndarray
    energy_flux: tuple[float, ...]
    deposition: tuple
    times: np.ndarray
    instants: tuple[tuple, ...]

    @property
    def sheets(self) -> tuple:
        """The nominal (first instant's) sheet plans."""
        return self.instants[0]

    @property
    def n_beams(self) -> int:
        """Beams launched per instant."""
        return int(sum(sp.beams for sp in self.instants[0]))

    def beam_offsets(self, instant: int = 0) -> np.ndarray:
        """First global beam index of each concrete sheet of one instant, (n_sheets,) int64."""
        return np.array([sp.beam_offset for sp in self.instants[instant]], dtype=np.int64)

    def sheet_deposition(self, instant: int = 0) -> list:
        """Deposition weights of each concrete sheet of one instant (its parameter sheet's)."""
        return [self.deposition[sp.geometry.sheet_index] for sp in self.instants[instant]]


def resolve(
    params: AuroraParams, model: EmissionModel | None = None, *, light: bool = True, motion: bool = True
) -> Plan:
    """Resolve validated parameters into a :class:`Plan`.

    Parameters
    ----------
    params
        Validated :class:`~physics.params.AuroraParams`.
    model
        Emission model whose atmosphere the deposition weights use
        (default :data:`physics.chemistry.DEFAULT_MODEL`).
    light
        Compute the deposition weights (the walk alone does not need them).
    motion
        Plan every instant of the exposure (``False``: the nominal geometry only).

    Raises
    ------
    ValueError
        If start points lie above 1000 km or below ground (from :func:`physics.beams.plan_sheets`).
    """
    from . import beams
    from . import motion as motion_mod
    from .frame import descent_direction, field_direction

    inc, dec = field_angles(params.field)
    b_hat = field_direction(inc, dec)
    d = descent_direction(b_hat)
    fluxes = tuple(solved_energy_flux(sheet) for sheet in params.sheets)
    deposition: tuple = ()
    if light:
        from .atmosphere import resolve_atmosphere
        from .chemistry import DEFAULT_MODEL
        from .deposition import DepositionWeights

        table = resolve_atmosphere((model or DEFAULT_MODEL).atmosphere)
        deposition = tuple(
            DepositionWeights.for_spectrum(
                sheet.spectrum_model(), 1e3 * sheet.bottom_km, 1e3 * sheet.top_km, atmosphere=table
            )
            for sheet in params.sheets
        )
    times = motion_mod.sample_times(params) if motion else np.zeros(1)
    instants = []
    for instant in times:
        moved = motion_mod.at_time(params, float(instant))
        instants.append(tuple(beams.plan_sheets(moved, b_hat, d, fluxes)))
    return Plan(
        params=params,
        inclination_deg=inc,
        declination_deg=dec,
        field=b_hat,
        descent=d,
        energy_flux=fluxes,
        deposition=deposition,
        times=np.asarray(times, dtype=np.float64),
        instants=tuple(instants),
    )
