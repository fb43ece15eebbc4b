# SPDX-License-Identifier: GPL-3.0-or-later
"""Motion across an exposure: drift, travelling curls, pulsation, and the time samples of exposure blur.

A photograph integrates the aurora over its shutter time; the seed averages images sampled
uniformly in time (seed §4.3, Fig. 17: 2-16 samples over 1/30 to 4/15 s). The 3D equivalent
averages the grids of the aurora at those instants. Samples are needed only where something
changes: their number follows from how far the fastest sheet drifts or its curls travel during
the shutter, in voxels, and from how many pulsation or flicker periods the shutter spans.

The aurora's time is ``grid.time_s`` (the exposure's centre). What depends on it:

-   curls and folds travel along the sheet at ``curl_speed_kms`` (:mod:`physics.sheets`
    advects the same start points, beams, noise coordinates and brightness pattern; seed §5);
-   evolving folds wind up and relax (``fold_evolution``, :func:`physics.sheets.fold_evolution_factors`);
-   the light of a pulsating or flickering sheet is scaled by :func:`intensity_factor`;
-   drift moves the sheet only *within* the exposure (:func:`at_time`); where the sheet is at
    a frame is the object's transform (the add-on keyframes it) or
    :func:`physics.timeline.frame_params` with ``move=True``.
"""

from __future__ import annotations

import math

import numpy as np

from .params import AuroraParams, SheetParams

__all__ = [
    "MAX_TIME_SAMPLES",
    "SAMPLES_PER_PERIOD",
    "PULSE_EDGE",
    "fastest_speed_ms",
    "is_time_dependent",
    "folds_evolve",
    "intensity_factor",
    "time_samples",
    "sample_times",
    "at_time",
]

MAX_TIME_SAMPLES: int = 64
"""Most automatic time samples; more can be asked for explicitly (``grid.time_samples``)."""


SAMPLES_PER_PERIOD: int = 8
"""Time samples per pulsation or flicker period inside one exposure (a box average of a
square wave sampled 8 times per period is within a few % of its mean)."""

PULSE_EDGE: float = 0.1
"""Rise and fall time of a pulsation, fraction of its period (raised-cosine ramps centred on
the on/off instants, so the light is above half its peak for exactly ``pulse_duty``)."""


def fastest_speed_ms(params: AuroraParams) -> float:
    """Fastest motion of any sheet in m/s: its drift or its curls along it."""
    return max(max(1e3 * math.hypot(*sheet.drift_kms), 1e3 * abs(sheet.curl_speed_kms)) for sheet in params.sheets)


def folds_evolve(sheet: SheetParams) -> bool:
    """True when the sheet has folds that wind up and relax over time."""
    return sheet.fold_spacing_points > 0 and sheet.fold_evolution > 0.0 and sheet.fold_evolution_period_s > 0.0


def is_time_dependent(params: AuroraParams) -> bool:
    """True when the grids change with ``grid.time_s`` (curls travel, folds evolve, light
    pulsates or flickers).

    Drift alone is not: the sheet keeps its own frame and the object carries it.
    """
    return any(
        s.curl_speed_kms != 0.0
        or s.pulse_period_s > 0.0
        or (s.flicker_hz > 0.0 and s.flicker_fraction > 0.0)
        or folds_evolve(s)
        for s in params.sheets
    )


def intensity_factor(sheet: SheetParams, t_s: float | np.ndarray) -> float | np.ndarray:
    """Light of a sheet at aurora time ``t_s`` (s) relative to its steady light, ≥ 0.

    Pulsation: on for ``pulse_duty`` of each ``pulse_period_s``, off otherwise, with raised-
    cosine edges of :data:`PULSE_EDGE` periods centred on the switching instants (pulsating
    aurora rises and falls in a fraction of a second; :cite:`Humberset2018`). The on state carries the sheet's set flux, the off state none.
    Flicker: ``1 + f sin(2π ν t)`` with ``f = flicker_fraction`` (10-20 % of the light flickers,
    :cite:`McFadden1987`), mean 1 over whole periods.

    Examples
    --------
    >>> from physics.params import SheetParams
    >>> s = SheetParams(pulse_period_s=8.0, pulse_duty=0.5)
    >>> [float(intensity_factor(s, t)) for t in (2.0, 6.0)]
    [1.0, 0.0]
    """
    t = np.asarray(t_s, dtype=np.float64)
    out = np.ones_like(t)
    if sheet.pulse_period_s > 0.0:
        x = np.mod(t / sheet.pulse_period_s + sheet.pulse_phase, 1.0)  # phase in [0, 1)
        duty, edge = sheet.pulse_duty, min(PULSE_EDGE, 0.5 * sheet.pulse_duty, 0.5 * (1.0 - sheet.pulse_duty))
        # Distance (in periods) inside the on window [0, duty], negative outside, wrapped.
        inside = np.minimum(x, duty - x)
        outside = -np.minimum(x - duty, 1.0 - x)
        d = np.where((x >= 0.0) & (x <= duty), inside, outside)
        out = out * np.clip(0.5 + 0.5 * np.sin(np.clip(d / edge, -1.0, 1.0) * 0.5 * np.pi), 0.0, 1.0)
    if sheet.flicker_hz > 0.0 and sheet.flicker_fraction > 0.0:
        out = out * (1.0 + sheet.flicker_fraction * np.sin(2.0 * np.pi * sheet.flicker_hz * t))
    return float(out) if np.ndim(out) == 0 else out


def time_samples(params: AuroraParams) -> int:
    """Time samples across the exposure: explicit ``grid.time_samples``, else one per voxel of drift.

    Examples
    --------
    >>> from physics.params import with_overrides, AuroraParams
    >>> p = with_overrides(AuroraParams(), {"grid.shutter_s": 8.0, "sheet.drift_kms": [0.0, 0.5]})
    >>> time_samples(p)  # 4 km of drift over 1 km voxels
    4
    """
    grid = params.grid
    if grid.time_samples > 0:
        return int(grid.time_samples)
    if grid.shutter_s <= 0.0:
        return 1
    n = math.ceil(grid.shutter_s * fastest_speed_ms(params) / grid.voxel_size_m)
    for sheet in params.sheets:
        # Pulsation, flicker and evolving folds need samples per period the shutter spans
        # (none when it is short).
        for hz in (
            1.0 / sheet.pulse_period_s if sheet.pulse_period_s > 0.0 else 0.0,
            sheet.flicker_hz if sheet.flicker_fraction > 0.0 else 0.0,
            1.0 / sheet.fold_evolution_period_s if folds_evolve(sheet) else 0.0,
        ):
            cycles = grid.shutter_s * hz
            if cycles > 1.0 / SAMPLES_PER_PERIOD:
                n = max(n, math.ceil(SAMPLES_PER_PERIOD * cycles))
    return int(min(MAX_TIME_SAMPLES, max(1, n)))


def sample_times(params: AuroraParams) -> np.ndarray:
    """Instants in seconds, centred on the exposure's middle (t = 0 is the nominal geometry)."""
    n = time_samples(params)
    shutter = params.grid.shutter_s
    return ((np.arange(n) + 0.5) / n - 0.5) * shutter


def at_time(params: AuroraParams, t_s: float, *, move: bool = True) -> AuroraParams:
    """The aurora ``t_s`` seconds later (same seed, same beams).

    Every sheet drifts by ``drift_kms · t_s`` (unless ``move`` is false) and ``grid.time_s``
    advances by ``t_s`` when the aurora is time dependent (:func:`is_time_dependent`), so
    curls travel on and pulsation goes on. ``params`` itself is returned when nothing changes.
    """
    if t_s == 0.0:
        return params
    moves = move and any(any(sheet.drift_kms) for sheet in params.sheets)
    ages = is_time_dependent(params)
    if not (moves or ages):
        return params
    data = params.to_dict()
    if moves:
        for sheet, original in zip(data["sheets"], params.sheets):
            dx, dy = (v * t_s for v in original.drift_kms)  # km
            sheet["points_km"] = [[x + dx, y + dy] for x, y in sheet["points_km"]]
            sheet["arc_center_km"] = [sheet["arc_center_km"][0] + dx, sheet["arc_center_km"][1] + dy]
    if ages:
        data["grid"]["time_s"] = params.grid.time_s + t_s
    return AuroraParams.from_dict(data)
