# SPDX-License-Identifier: GPL-3.0-or-later
"""Motion across an exposure: drifting sheets and the time samples of exposure blur (seed §4.3, §5).

A photograph integrates the aurora over its shutter time; the seed averages images sampled
uniformly in time (Fig. 17: 2-16 samples over 1/30 to 4/15 s). The 3D equivalent averages the
grids of the aurora at those instants. Samples are needed only where something moves: their
number follows from how far the fastest sheet drifts during the shutter, in voxels.
"""

from __future__ import annotations

import math

import numpy as np

from .params import AuroraParams

__all__ = ["MAX_TIME_SAMPLES", "fastest_speed_ms", "time_samples", "sample_times", "at_time"]

MAX_TIME_SAMPLES: int = 64
"""Most automatic time samples; more can be asked for explicitly (``grid.time_samples``)."""


def fastest_speed_ms(params: AuroraParams) -> float:
    """Speed of the fastest-drifting sheet in m/s."""
    return max(1e3 * math.hypot(*sheet.drift_kms) for sheet in params.sheets)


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
    travel = grid.shutter_s * fastest_speed_ms(params)
    if travel <= 0.0:
        return 1
    return int(min(MAX_TIME_SAMPLES, max(1, math.ceil(travel / grid.voxel_size_m))))


def sample_times(params: AuroraParams) -> np.ndarray:
    """Instants in seconds, centred on the exposure's middle (t = 0 is the nominal geometry)."""
    n = time_samples(params)
    shutter = params.grid.shutter_s
    return ((np.arange(n) + 0.5) / n - 0.5) * shutter


def at_time(params: AuroraParams, t_s: float) -> AuroraParams:
    """``params`` with every sheet moved by its drift over ``t_s`` seconds (same seed, same beams)."""
    if t_s == 0.0 or fastest_speed_ms(params) == 0.0:
        return params
    data = params.to_dict()
    for sheet, original in zip(data["sheets"], params.sheets):
        dx, dy = (v * t_s for v in original.drift_kms)  # km
        sheet["points_km"] = [[x + dx, y + dy] for x, y in sheet["points_km"]]
        sheet["arc_center_km"] = [sheet["arc_center_km"][0] + dx, sheet["arc_center_km"][1] + dy]
    return AuroraParams.from_dict(data)
