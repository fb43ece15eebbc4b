# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake quality: the same aurora at preview (fast feedback) or final resolution."""

from __future__ import annotations

from .motion import time_samples
from .params import PARAMETER_RANGES, AuroraParams

__all__ = ["PREVIEW_VOXEL_FACTOR", "PREVIEW_POOL_SPACING_VOXELS", "QUALITIES", "at_quality"]

PREVIEW_MAX_TIME_SAMPLES: int = 4
"""Most exposure-blur time samples a preview bakes."""

PREVIEW_VOXEL_FACTOR: float = 4.0
"""Preview voxels are this many times the final edge length (64× fewer voxels per volume)."""

PREVIEW_POOL_SPACING_VOXELS: float = 0.5
"""Least spacing along a layer, in preview voxel edges, of the start points a preview launches
beams from (``beams.pool_spacing_voxels``): two per voxel per layer. The default preset's start
points lie 1 km apart, four to a 4 km preview voxel; pooling them in pairs halves the preview's
points (``bench/preview.py`` measures the time and the image difference it makes)."""

QUALITIES: tuple[str, ...] = ("PREVIEW", "FINAL")
"""Valid quality names."""


def at_quality(params: AuroraParams, quality: str) -> AuroraParams:
    """``params`` for a bake quality.

    Parameters
    ----------
    params
        Validated parameters (final quality).
    quality
        ``"FINAL"`` returns ``params``; ``"PREVIEW"`` multiplies the voxel edge by
        :data:`PREVIEW_VOXEL_FACTOR` (capped at its valid maximum), launches one beam per
        start point, pools start points closer than :data:`PREVIEW_POOL_SPACING_VOXELS`
        preview voxels along each layer (:func:`physics.beams.pool_start_points`), bakes at
        most :data:`PREVIEW_MAX_TIME_SAMPLES` exposure-blur instants and leaves out the
        excited-state spread.

    Examples
    --------
    >>> from physics.params import load_preset
    >>> at_quality(load_preset("folded_curtain"), "PREVIEW").grid.voxel_size_m
    4000.0
    """
    if quality == "FINAL":
        return params
    if quality != "PREVIEW":
        raise ValueError(f"quality = {quality!r} is invalid; valid: {', '.join(QUALITIES)}")
    data = params.to_dict()
    data["grid"]["voxel_size_m"] = min(
        data["grid"]["voxel_size_m"] * PREVIEW_VOXEL_FACTOR, PARAMETER_RANGES["grid.voxel_size_m"].max
    )
    data["beams"]["per_point"] = 1
    data["beams"]["pool_spacing_voxels"] = max(
        PREVIEW_POOL_SPACING_VOXELS, data["beams"].get("pool_spacing_voxels") or 0.0
    )
    data["grid"]["spread"] = False  # the excited-state spread is detail, and costs most of a preview
    preview = AuroraParams.from_dict(data)
    samples = time_samples(preview)
    if samples > PREVIEW_MAX_TIME_SAMPLES:
        data["grid"]["time_samples"] = PREVIEW_MAX_TIME_SAMPLES
        preview = AuroraParams.from_dict(data)
    return preview
