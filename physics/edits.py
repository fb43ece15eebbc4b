# SPDX-License-Identifier: GPL-3.0-or-later
"""A preset and a user's edits merged into validated parameters (the add-on's settings, without bpy).

The add-on keeps each aurora's preset, placed for the camera, as its base parameters and shows a
few settings on top (N-panel). :func:`apply_edits` is the one rule that merges them, so it is the
same in the UI, in headless scripts and in tests:

-   a top-level or section setting (``seed``, ``field.*``, ``beams.*``, ``grid.*``) replaces the
    base value when it differs from it; an integer beyond Blender's 32-bit properties (a preset's
    64-bit seed) shows clamped to them and is kept, not clamped, until the user edits it;
-   a sheet setting (``sheet.*``, drift, spectrum, target brightness) applies to **every** sheet,
    but only when it differs from the **first** sheet's base value, so a preset whose sheets
    differ keeps its differences until the user edits that setting;
-   the field site (latitude, longitude, year) is set or cleared as a whole;
-   a drift carried by the object's keyframes (``drift_keyframed``) is left out of the
    parameters: Cycles' object motion blur blurs it and the physics stays in the sheet's frame;
-   a moving or changing aurora (drift, travelling curls, pulsation, flicker) takes the camera's
    shutter as its exposure (a still one keeps its cache key whatever the shutter);
-   a voxel size from the camera, when asked for, is computed on the merged parameters, and its
    voxels are field-aligned (``grid.along_field`` = :func:`physics.camera.along_field_for_voxel`);
    it sets the *final* bake only: a preview keeps the voxel setting (4× coarser), so the live
    preview costs what ``bench/preview.py`` measures whatever the camera (camera voxels 4× coarser
    are still several times finer than the preset's, and cost seconds at 1920×1080);
-   the quality (:func:`physics.quality.at_quality`) is applied last.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .params import AuroraParams
from .quality import at_quality

__all__ = ["Edits", "apply_edits", "SITE_KEYS"]

SITE_KEYS: tuple[str, ...] = ("field.latitude_deg", "field.longitude_deg", "field.year")
"""Keys set together by :attr:`Edits.site` (never through :attr:`Edits.values`)."""

_REL = 1e-6
"""Relative tolerance of "the shown value is the stored one": float settings hold float32."""


PROPERTY_INT_MAX: int = 2**31 - 1
"""Largest value of Blender's integer properties: a stored integer beyond it is shown clamped."""


def _same(shown: Any, stored: Any) -> bool:
    """True when a setting shows the stored value (float settings hold float32 in Blender; an
    integer beyond the 32-bit properties, such as a 64-bit seed, shows clamped to them)."""
    if (
        isinstance(shown, int)
        and not isinstance(shown, bool)
        and isinstance(stored, int)
        and not isinstance(stored, bool)
    ):
        return shown == max(-PROPERTY_INT_MAX, min(stored, PROPERTY_INT_MAX))
    if stored is None or isinstance(shown, (bool, int, str)):
        return shown == stored
    return abs(shown - stored) <= _REL * max(1.0, abs(stored))


@dataclass(frozen=True)
class Edits:
    """What a user set on top of a preset.

    Attributes
    ----------
    values
        Parameter key → shown value, for keys of :data:`physics.params.PARAMETER_RANGES`
        (``"seed"``, ``"sheet.top_km"``, ``"beams.per_point"``, ...), site keys excluded.
    drift_kms
        Drift (east, north) of every sheet, km/s.
    spectrum
        ``"mono"`` or ``"maxwellian"``.
    brightness_kr
        Target 557.7 nm column brightness in kR; ``None`` sets the brightness by energy flux
        (a preset's target is then removed).
    site
        ``(latitude_deg, longitude_deg, year)`` for an IGRF field, or ``None`` for the
        inclination and declination.
    shutter_s
        The camera's exposure time in s (applied to moving auroras), or ``None``.
    drift_keyframed
        The drift is keyframed on the object (left out of the parameters).
    """

    values: Mapping[str, Any] = field(default_factory=dict)
    drift_kms: tuple[float, float] = (0.0, 0.0)
    spectrum: str = "mono"
    brightness_kr: float | None = None
    site: tuple[float, float, float] | None = None
    shutter_s: float | None = None
    drift_keyframed: bool = False


def apply_edits(
    base: AuroraParams,
    edits: Edits,
    *,
    quality: str = "FINAL",
    voxel_for: Callable[[AuroraParams], float | None] | None = None,
) -> AuroraParams:
    """Validated parameters: ``base`` with ``edits`` applied (rules in the module notes).

    Parameters
    ----------
    base
        The preset's parameters (placed for the camera).
    edits
        The user's settings.
    quality
        ``"FINAL"`` or ``"PREVIEW"`` (:func:`physics.quality.at_quality`).
    voxel_for
        Optional ``voxel_for(params) -> metres or None``: the voxel edge from the camera, computed
        on the merged parameters (``None`` keeps the voxel setting); the camera's voxels are
        field-aligned (``grid.along_field``, :func:`physics.camera.along_field_for_voxel`). Used at
        ``"FINAL"`` quality only (module notes).

    Raises
    ------
    ValueError
        An unknown key, or a value out of range (naming the parameter, value and valid range).
    """
    data = base.to_dict()
    first_sheet = dict(data["sheets"][0])
    for key, value in edits.values.items():
        section, _, name = key.partition(".")
        if key in SITE_KEYS:
            raise ValueError(f"{key} is set through Edits.site (latitude, longitude and year together)")
        if key == "seed":
            if not _same(value, data["seed"]):  # a 64-bit preset seed is kept, never clamped silently
                data["seed"] = value
        elif section == "sheet":
            if not _same(value, first_sheet.get(name)):
                for sheet in data["sheets"]:
                    sheet[name] = value
        elif section in ("field", "beams", "grid") and name:
            if not _same(value, data[section].get(name)):
                data[section][name] = value
        else:
            raise ValueError(f"unknown parameter key {key!r} in the edits")
    drift = [float(v) for v in edits.drift_kms]
    if not all(_same(a, b) for a, b in zip(drift, first_sheet.get("drift_kms", [0.0, 0.0]))):
        for sheet in data["sheets"]:
            sheet["drift_kms"] = drift
    if edits.drift_keyframed:
        # The object's location keyframes carry the drift and Cycles' motion blur blurs it
        # (measured: bench/volume_motion_blur.py); the physics stays in the sheet's frame.
        for sheet in data["sheets"]:
            sheet["drift_kms"] = [0.0, 0.0]
    moving = any(
        any(sheet.get("drift_kms", (0.0, 0.0)))
        or sheet.get("curl_speed_kms", 0.0)
        or sheet.get("pulse_period_s", 0.0)
        or (sheet.get("flicker_hz", 0.0) and sheet.get("flicker_fraction", 0.0))
        or (
            sheet.get("fold_spacing_points", 0)
            and sheet.get("fold_evolution", 0.0)
            and sheet.get("fold_evolution_period_s", 0.0)
        )
        for sheet in data["sheets"]
    )
    if edits.shutter_s is not None and moving:
        data["grid"]["shutter_s"] = float(edits.shutter_s)
    if edits.spectrum != first_sheet.get("spectrum", "mono"):
        for sheet in data["sheets"]:
            sheet["spectrum"] = edits.spectrum
    if edits.brightness_kr is None:
        if "brightness_kr" in first_sheet:
            for sheet in data["sheets"]:
                sheet.pop("brightness_kr", None)
    elif not _same(edits.brightness_kr, first_sheet.get("brightness_kr")):
        for sheet in data["sheets"]:
            sheet["brightness_kr"] = edits.brightness_kr
    for key in SITE_KEYS:
        data["field"].pop(key.partition(".")[2], None)
    if edits.site is not None:
        for key, value in zip(SITE_KEYS, edits.site):
            data["field"][key.partition(".")[2]] = value
    if voxel_for is not None and quality == "FINAL":
        voxel = voxel_for(AuroraParams.from_dict(data))
        if voxel is not None:
            from .camera import along_field_for_voxel

            data["grid"]["voxel_size_m"] = voxel
            data["grid"]["along_field"] = along_field_for_voxel(voxel)
    return at_quality(AuroraParams.from_dict(data), quality)
