# SPDX-License-Identifier: GPL-3.0-or-later
"""Placing an aurora around the observer: turn a preset's sheets to face a camera heading.

Only the sheets' geometry and their drift velocity turn; the geomagnetic field stays fixed to geographic north, so a
curtain turned east still follows the real field lines.
"""

from __future__ import annotations

import math

from .params import AuroraParams

__all__ = ["OVERHEAD_KM", "is_overhead", "facing", "placed_for_camera"]

OVERHEAD_KM: float = 100.0
"""Horizontal distance in km within which a form counts as overhead (e.g. a corona): such forms
are tied to the magnetic zenith, not to where a camera happens to look, and are not turned."""


def _turn_xy(point: tuple[float, float] | list[float], angle_rad: float) -> list[float]:
    x, y = point
    cos, sin = math.cos(angle_rad), math.sin(angle_rad)
    # Clockwise (a bearing) seen from above: north (0, 1) turns to east (1, 0) at +90°.
    return [x * cos + y * sin, -x * sin + y * cos]


def is_overhead(params: AuroraParams) -> bool:
    """True when the sheets' mean path point lies within :data:`OVERHEAD_KM` of the observer."""
    points = []
    for sheet in params.sheets:
        if sheet.path != "arc":
            points += list(sheet.points_km)
        else:  # an arc of the oval: its mid-bearing point
            bearing = math.radians(0.5 * (sheet.arc_start_deg + sheet.arc_end_deg))
            cx, cy = sheet.arc_center_km
            points.append((cx + sheet.arc_radius_km * math.sin(bearing), cy + sheet.arc_radius_km * math.cos(bearing)))
    x = sum(p[0] for p in points) / len(points)
    y = sum(p[1] for p in points) / len(points)
    return math.hypot(x, y) < OVERHEAD_KM


def placed_for_camera(params: AuroraParams, bearing_deg: float) -> AuroraParams:
    """The preset turned toward a camera heading, unless it is an overhead form (kept as is)."""
    return params if is_overhead(params) else facing(params, bearing_deg)


def facing(params: AuroraParams, bearing_deg: float) -> AuroraParams:
    """Return ``params`` with every sheet turned about the observer by ``bearing_deg``.

    Parameters
    ----------
    params
        Validated parameters; presets are written for an observer looking north.
    bearing_deg
        Heading in degrees clockwise from geographic north (0: unchanged, 90: east).

    Returns
    -------
    AuroraParams
        The same aurora, placed in the direction of ``bearing_deg``.

    Examples
    --------
    >>> from physics.params import load_preset
    >>> p = facing(load_preset("folded_curtain"), 90.0)
    >>> [round(c) for c in p.sheets[0].points_km[0]]
    [200, 350]
    """
    if not math.isfinite(bearing_deg):
        raise ValueError(f"bearing_deg = {bearing_deg!r} is not finite; valid range (-inf, inf) degrees")
    if bearing_deg % 360.0 == 0.0:
        return params
    angle = math.radians(bearing_deg)
    data = params.to_dict()
    for sheet in data["sheets"]:
        sheet["points_km"] = [_turn_xy(p, angle) for p in sheet["points_km"]]
        sheet["arc_center_km"] = _turn_xy(sheet["arc_center_km"], angle)
        # The drift is a direction on the ground too: an arc drifting equatorward (toward the
        # observer) must still drift toward the observer once it is turned to face the camera.
        sheet["drift_kms"] = _turn_xy(sheet["drift_kms"], angle)
        span = sheet["arc_end_deg"] - sheet["arc_start_deg"]
        start = (sheet["arc_start_deg"] + bearing_deg) % 360.0
        # Keep both bearings inside the valid [-360, 360] while preserving the arc's span and sense.
        sheet["arc_start_deg"] = start - 360.0 if span >= 0 else start
        sheet["arc_end_deg"] = sheet["arc_start_deg"] + span
    try:
        return AuroraParams.from_dict(data)
    except ValueError:
        # Name what the user set (the preset's path and the heading), not the turned point.
        from .params import PARAMETER_RANGES

        pts, ctr = PARAMETER_RANGES["sheet.points_km"], PARAMETER_RANGES["sheet.arc_center_km"]
        raise ValueError(
            f"the preset's sheet.points_km / sheet.arc_center_km, turned {bearing_deg:g} deg to face the camera, "
            f"leave their valid range (points_km [{pts.min:g}, {pts.max:g}] km, arc_center_km "
            f"[{ctr.min:g}, {ctr.max:g}] km per coordinate); bring the preset's sheets nearer the observer, "
            "or face the camera closer to north"
        ) from None
