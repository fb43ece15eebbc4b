# SPDX-License-Identifier: GPL-3.0-or-later
"""What a bake will cost, and whether its physics can happen, known before it starts.

Every parameter in :data:`physics.params.PARAMETER_RANGES` is valid on its own, but some
combinations ask for days of work (10⁶ beams per start point on a dense sheet) or for light that
cannot exist (a field so close to horizontal that beams never descend to the display's bottom
over the curved Earth). :func:`check` refuses both before any work, with a message naming the
keys the user set, the estimate and the limit.

-   :func:`estimate` : beams, emission points and seconds of a parameter set.
-   :func:`check` : ``ValueError`` for work over :data:`MAX_EMISSION_POINTS` or beams that
    cannot descend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .constants import EARTH_RADIUS

__all__ = ["Work", "estimate", "check", "minimum_inclination_deg", "MAX_EMISSION_POINTS", "POINTS_PER_SECOND"]

POINTS_PER_SECOND: float = 7.0e5
"""Emission points a bake turns into grids per second, end to end (simulate, light, voxelize, write):
``python -m physics simulate folded_curtain --out out/bake`` gives 1.59 M points in 2.27 s on the
project's 2-core machine (under load). Used only to say how long a refused bake would take."""

MAX_EMISSION_POINTS: float = 2.0e9
"""Most emission points one bake may have: about 50 minutes at :data:`POINTS_PER_SECOND` (the
bundled presets' final bakes have 10⁴-10⁷). Beyond it the bake is refused with its estimate, never left to
run for days."""


@dataclass(frozen=True)
class Work:
    """Expected size of a bake: ``beams``, emission ``points`` (all time samples) and ``seconds``."""

    beams: float
    points: float
    time_samples: int

    @property
    def seconds(self) -> float:
        return self.points / POINTS_PER_SECOND


def _duration(seconds: float) -> str:
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("hours", 3600), ("minutes", 60)):
        if seconds >= 2 * size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def estimate(params: Any) -> Work:
    """Beams and emission points of ``params`` without simulating (start points from
    :attr:`~physics.params.SheetParams.start_points_estimate`).

    A beam's t advances by ``dt ξ``, ξ uniform in [0, 1], over [0, 1 - ζ δL]: the literal walk
    makes about ``2 (1 - δL/2) / dt`` emission points (10 keV: ≈ 570, as a bake measures); the
    expected walk goes on to t = 1 and makes :func:`physics.beams.nodes_per_step` points per
    step, from the path length of a straight field line through the display and the estimated
    start points' spacing along the sheet.
    """
    from . import beams as _beams
    from . import motion as _motion
    from .resolve import field_angles

    bp = params.beams
    beams = points = 0.0
    sin_inc = max(abs(math.sin(math.radians(field_angles(params.field)[0]))), math.sin(_beams.MIN_DESCENT_ANGLE))
    for sheet in params.sheets:
        n = sheet.count * sheet.start_points_estimate * bp.per_point
        dt = bp.dt if bp.dt is not None else _beams.step_from_energy(sheet.energy_kev)
        beams += n
        if bp.literal:
            points += n * 2.0 * (1.0 - 0.5 * bp.path_variation) / dt
        else:
            L = 1e3 * (sheet.top_km - sheet.bottom_km) / sin_inc
            spacing = 1e3 * sheet.length_km / (sheet.start_points_estimate * bp.per_point)
            points += n * 2.0 / dt * _beams.nodes_per_step(L, dt, bp.loss_cone_deg, params.grid.voxel_size_m, spacing)
    samples = int(_motion.time_samples(params))
    return Work(beams=beams, points=points * samples, time_samples=samples)


def minimum_inclination_deg(top_km: float, bottom_km: float) -> float:
    """Smallest field inclination at which a straight field line from ``top_km`` reaches ``bottom_km``.

    A line leaving radius :math:`r_t = R_E + h_t` at :math:`I` below the local horizontal comes
    closest to Earth's centre at :math:`r_t \\cos I`; it reaches :math:`r_b = R_E + h_b` only
    when :math:`\\cos I \\le r_b / r_t`.

    Examples
    --------
    >>> round(minimum_inclination_deg(250.0, 100.0), 1)
    12.2
    """
    return math.degrees(math.acos((EARTH_RADIUS + 1e3 * bottom_km) / (EARTH_RADIUS + 1e3 * top_km)))


def _check_descent(params: Any) -> None:
    from .resolve import field_angles

    inc, _ = field_angles(params.field)
    for index, sheet in enumerate(params.sheets):
        needed = minimum_inclination_deg(sheet.top_km, sheet.bottom_km)
        if abs(inc) >= needed:
            continue
        lowest = ((EARTH_RADIUS + 1e3 * sheet.top_km) * math.cos(math.radians(inc)) - EARTH_RADIUS) / 1e3
        if params.field.uses_site:
            f = params.field
            given = (
                f"the IGRF field at field.latitude_deg = {f.latitude_deg:g}, field.longitude_deg = "
                f"{f.longitude_deg:g}, field.year = {f.year:g} dips {inc:.1f} deg, which"
            )
        else:
            given = f"field.inclination_deg = {inc:g}"
        raise ValueError(
            f"{given} is too close to horizontal for sheets[{index}]: a field line {abs(inc):.3g} deg below the "
            f"horizon from top_km = {sheet.top_km:g} km never gets below {lowest:.0f} km over the curved Earth, "
            f"so beams cannot descend to bottom_km = {sheet.bottom_km:g} km and the aurora would be nearly dark; "
            f"valid: |inclination| >= {needed:.1f} deg for these altitudes (aurora forms where the field is "
            f"steep), or bottom_km above {lowest:.0f} km"
        )


def _check_drift(params: Any) -> None:
    """The exposure's first and last instants must keep every sheet in range: name the drift and
    the shutter the user set, not the moved end point :func:`physics.motion.at_time` computes."""
    from . import motion as _motion

    times = _motion.sample_times(params)
    for instant in (float(times[0]), float(times[-1])):
        try:
            _motion.at_time(params, instant)
        except ValueError:
            from .params import PARAMETER_RANGES

            pts, ctr = PARAMETER_RANGES["sheet.points_km"], PARAMETER_RANGES["sheet.arc_center_km"]
            fastest = max(params.sheets, key=lambda s: math.hypot(*s.drift_kms))
            travel = abs(instant) * math.hypot(*fastest.drift_kms)
            raise ValueError(
                f"sheet.drift_kms = {list(fastest.drift_kms)} km/s over grid.shutter_s = {params.grid.shutter_s:g} s "
                f"moves a sheet up to {travel:.4g} km, past the valid range of its path (sheet.points_km "
                f"[{pts.min:g}, {pts.max:g}] km, sheet.arc_center_km [{ctr.min:g}, {ctr.max:g}] km); lower the drift "
                "or the shutter, or start the sheet further from the edge"
            ) from None


def check(params: Any) -> Work:
    """Refuse a bake that cannot finish in reasonable time or whose beams cannot descend.

    Returns
    -------
    Work
        The estimate, when the bake may run.

    Raises
    ------
    ValueError
        More than :data:`MAX_EMISSION_POINTS` expected (naming the keys that set the work, the
        estimate and how long it would take), a field too flat to reach the display's bottom, or
        a drift that carries a sheet out of range during the exposure.
    """
    _check_descent(params)
    _check_drift(params)
    work = estimate(params)
    if work.points > MAX_EMISSION_POINTS:
        first = params.sheets[0]
        samples = f" x {work.time_samples} time samples" if work.time_samples > 1 else ""
        raise ValueError(
            f"this bake would make ~{work.points:.2g} emission points ({work.beams:.2g} beams{samples}), "
            f"about {_duration(work.seconds)} at ~{POINTS_PER_SECOND:.2g} points/s; the limit is "
            f"{MAX_EMISSION_POINTS:.2g} points (~{_duration(MAX_EMISSION_POINTS / POINTS_PER_SECOND)}). "
            f"Lower beams.per_point = {params.beams.per_point}, sheet.points_per_wave = {first.points_per_wave} "
            f"or sheet.count = {first.count}, or raise beams.dt"
            + (f" or lower grid.time_samples = {params.grid.time_samples}" if params.grid.time_samples > 1 else "")
        )
    return work
