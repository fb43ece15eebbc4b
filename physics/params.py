# SPDX-License-Identifier: GPL-3.0-or-later
"""Aurora parameters: frozen dataclasses, one range table, TOML presets.

Every user-facing number of the model is a field of a frozen dataclass below
and has exactly one entry in :data:`PARAMETER_RANGES` (valid range, unit,
description). Validation runs at construction: a bad value raises
``ValueError`` naming the parameter, its value and its valid range; NaN and
infinities are rejected. The add-on's properties, the CLI's ``--help`` and the
preset loader all read the same table.

User-facing units: km, keV, degrees, erg cm⁻² s⁻¹ (the physics converts to SI).

Public API
----------
-   :class:`FieldParams`, :class:`SheetParams`, :class:`BeamParams`,
    :class:`GridParams`, :class:`AuroraParams`
-   :data:`PARAMETER_RANGES`, :class:`ParameterRange`, :data:`PATH_KINDS`
-   :func:`load_preset`, :func:`available_presets`, :data:`PRESETS_DIR`
-   :meth:`AuroraParams.from_dict`, :meth:`AuroraParams.to_dict`,
    :meth:`AuroraParams.parameter_hash`, :func:`with_overrides`

References
----------
-   :cite:`Baranoski2000` : seed paper, §3.1.1 (sheet parameters Pi, Pf, n, b,
    φ, w, λ, np) and §3.2 (dt, L, αD, Δα, δL).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:  # annotations only: spectra imports nothing from here, but is imported lazily
    from .spectra import Spectrum

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Blender 4.5 ships 3.11
    tomllib = None  # type: ignore[assignment]

__all__ = [
    "ParameterRange",
    "PARAMETER_RANGES",
    "PATH_KINDS",
    "PRESETS_DIR",
    "MAX_START_POINTS_PER_SHEET",
    "IGRF_ALTITUDE_KM",
    "FieldParams",
    "SheetParams",
    "BeamParams",
    "GridParams",
    "AuroraParams",
    "load_preset",
    "check_value",
    "MAX_PRESET_BYTES",
    "available_presets",
    "with_overrides",
]


class ParameterRange(NamedTuple):
    """Valid closed range, unit and description of one parameter."""

    min: float
    max: float
    unit: str
    description: str


PARAMETER_RANGES: dict[str, ParameterRange] = {
    # -- top level
    "seed": ParameterRange(0, 2**63 - 1, "", "Random seed; the same inputs give the same grids bit for bit"),
    # -- geomagnetic field
    "field.inclination_deg": ParameterRange(
        -90.0, 90.0, "deg", "Field inclination (dip) I, positive downward (north); beams always descend"
    ),
    "field.declination_deg": ParameterRange(-180.0, 180.0, "deg", "Field declination D, east of geographic north"),
    "field.latitude_deg": ParameterRange(
        -90.0, 90.0, "deg", "Observer latitude for an IGRF field (optional, with longitude_deg and year)"
    ),
    "field.longitude_deg": ParameterRange(
        -180.0, 360.0, "deg", "Observer longitude (east) for an IGRF field (optional)"
    ),
    "field.year": ParameterRange(1900.0, 2030.0, "yr", "Decimal year of the IGRF-14 field (optional)"),
    # -- one electron sheet (applies to each [[sheets]] entry)
    "sheet.points_km": ParameterRange(
        -5000.0, 5000.0, "km", "Path vertices [x east, y north]: line = [Pi, Pf], polyline = 2 or more"
    ),
    "sheet.arc_center_km": ParameterRange(
        -20000.0, 20000.0, "km", "Centre [x, y] of the circle an arc path follows (auroral oval)"
    ),
    "sheet.arc_radius_km": ParameterRange(1.0, 10000.0, "km", "Radius of an arc path"),
    "sheet.arc_start_deg": ParameterRange(
        -360.0, 360.0, "deg", "Bearing (clockwise from north, seen from arc_center_km) of the arc's start"
    ),
    "sheet.arc_end_deg": ParameterRange(-360.0, 360.0, "deg", "Bearing of the arc's end"),
    "sheet.top_km": ParameterRange(30.0, 1000.0, "km", "Top of the display: altitude of the start points"),
    "sheet.bottom_km": ParameterRange(
        20.0, 990.0, "km", "Bottom of the display: altitude beams reach at t = 1 (sets L)"
    ),
    "sheet.thickness_km": ParameterRange(
        0.0, 50.0, "km", "Sheet thickness w: sine amplitude of the layers (start points within +-w)"
    ),
    "sheet.wavelength_km": ParameterRange(0.01, 100000.0, "km", "Wavelength lambda of the layers' sine curves"),
    "sheet.phase_shift_deg": ParameterRange(
        0.0, 63.0, "deg", "Phase shift phi between the boundary layers (seed: up to 0.35 pi = 63 deg)"
    ),
    "sheet.points_per_wave": ParameterRange(2, 100000, "", "Start points n per wavelength of each layer"),
    "sheet.layers": ParameterRange(0, 64, "", "Internal layers b between the two boundary layers"),
    "sheet.step_jitter": ParameterRange(0.0, 1.0, "", "Jitter j of the parametric step: step = ds (1 + j (2 xi - 1))"),
    "sheet.fold_spacing_points": ParameterRange(0, 1000000, "", "Mean start points np between folds (0: no folds)"),
    "sheet.fold_jitter": ParameterRange(
        0.0, 1.0, "", "Random displacement of np (fraction) and of the points on a fold"
    ),
    "sheet.fold_width_km": ParameterRange(0.1, 1000.0, "km", "Length of sheet each fold replaces"),
    "sheet.fold_amplitude_km": ParameterRange(0.0, 1000.0, "km", "How far a fold bulges across the sheet"),
    "sheet.fold_stage": ParameterRange(0.0, 1.0, "", "Rotational stage of the folds: 0 gentle bend .. 1 closed curl"),
    "sheet.fold_evolution": ParameterRange(
        0.0,
        1.0,
        "",
        "How far each fold winds up and relaxes over time: amplitude x (1 +- e), stage +- e/2 (0: folds keep their shape)",
    ),
    "sheet.fold_evolution_period_s": ParameterRange(
        0.0, 3600.0, "s", "Period of each fold's winding up and relaxing (each fold at its own phase); 0: none"
    ),
    "sheet.brightness_variation": ParameterRange(
        0.0,
        2.0,
        "",
        "Brightness variation along the sheet: standard deviation of the log of the light per start point "
        "(0: uniform; 0.5: most within 0.6-1.65 times the mean); the sheet's total power is kept",
    ),
    "sheet.brightness_scale_km": ParameterRange(
        0.1, 10000.0, "km", "Length along the sheet over which the brightness varies (correlation length)"
    ),
    "sheet.count": ParameterRange(1, 32, "", "Sheets in the system (arcs/bands of similar geometry)"),
    "sheet.drift_kms": ParameterRange(
        -50.0, 50.0, "km/s", "Drift velocity [east, north] of the sheet (seed section 5: e.g. 2.5 km/s)"
    ),
    "sheet.curl_speed_kms": ParameterRange(
        -20.0,
        20.0,
        "km/s",
        "Speed of folds and curls along the sheet (seed section 5: 8.5 km/s); the same beams and noise advect",
    ),
    "sheet.pulse_period_s": ParameterRange(
        0.0, 600.0, "s", "Pulsation period (pulsating aurora: 2-20 s, mostly 6-10); 0: steady"
    ),
    "sheet.pulse_phase": ParameterRange(0.0, 1.0, "", "Pulsation phase at time 0, fraction of the period"),
    "sheet.pulse_duty": ParameterRange(0.05, 0.95, "", "Fraction of each pulsation period the sheet is on"),
    "sheet.flicker_hz": ParameterRange(0.0, 100.0, "Hz", "Flicker frequency (2-20 Hz in nature); 0: none"),
    "sheet.flicker_fraction": ParameterRange(0.0, 1.0, "", "Share of the light that flickers (10-20 % in nature)"),
    "sheet.spacing_km": ParameterRange(1.0, 1000.0, "km", "Spacing between the sheets of a system (seed 10-100)"),
    "sheet.energy_kev": ParameterRange(
        0.1, 1000.0, "keV", "Electron energy: E (mono) or characteristic E0 (maxwellian); sets dt"
    ),
    "sheet.energy_flux": ParameterRange(
        0.0, 1000.0, "erg cm^-2 s^-1", "Precipitating energy flux Q over the footprint (10 ~ IBC II)"
    ),
    "sheet.brightness_kr": ParameterRange(
        0.0, 10000.0, "kR", "Target 557.7 nm vertical column brightness (optional; sets energy_flux)"
    ),
    # -- beams
    "beams.per_point": ParameterRange(1, 1000000, "", "Beams launched per start point (quality knob)"),
    "beams.dt": ParameterRange(1e-6, 1.0, "", "Path step dt (optional; default from energy: 10 keV -> 1/300)"),
    "beams.loss_cone_deg": ParameterRange(0.0, 10.0, "deg", "Loss-cone angle alpha_D: initial polar tilt"),
    "beams.loss_cone_decrease_deg": ParameterRange(
        0.0, 10.0, "deg", "Decrease d_alpha of the tilt over the path (seed 0.015 rad = 0.86 deg)"
    ),
    "beams.path_variation": ParameterRange(0.0, 1.0, "", "Path-length variation dL: t runs over [0, 1 - zeta dL]"),
    "beams.depth_noise_km": ParameterRange(
        0.0, 100.0, "km", "Amplitude of the correlated start-point shift along the field"
    ),
    "beams.depth_noise_scale_km": ParameterRange(0.1, 10000.0, "km", "Correlation length of the start-point noise"),
    "beams.pool_spacing_voxels": ParameterRange(
        0.01,
        64.0,
        "",
        "Least spacing, in voxel edges, of the start points that launch beams along each layer: closer "
        "neighbours are pooled into one beam carrying their light (optional; default every start point)",
    ),
    # -- grid
    "grid.voxel_size_m": ParameterRange(10.0, 100000.0, "m", "Voxel edge length of the baked grids"),
    "grid.along_field": ParameterRange(
        1.0, 64.0, "", "Voxel edge along the field in voxel edges (field-aligned grids); 1: cubic voxels"
    ),
    "grid.shutter_s": ParameterRange(
        0.0, 3600.0, "s", "Exposure time averaged into the grid (exposure blur); 0: one instant"
    ),
    "grid.time_s": ParameterRange(
        -1.0e7, 1.0e7, "s", "Aurora time of the exposure's centre (frames of a sequence; 0: the preset's instant)"
    ),
    "grid.time_samples": ParameterRange(
        0, 256, "", "Time samples across the exposure; 0: from the shutter and the fastest motion"
    ),
}
"""The one range table: ``key -> (min, max, unit, description)``, closed ranges.
``sheet.*`` keys apply to each entry of ``sheets``."""

SPECTRUM_KINDS: tuple[str, ...] = ("mono", "maxwellian")
"""Valid values of ``sheet.spectrum``: monoenergetic at ``energy_kev`` or Maxwellian of
characteristic energy ``energy_kev`` (:mod:`physics.spectra`)."""

PATH_KINDS: tuple[str, ...] = ("line", "polyline", "arc")
"""Valid values of ``sheet.path``: straight Pi->Pf, a polyline, or an arc of a circle."""

MAX_START_POINTS_PER_SHEET: int = 2_000_000
"""Most start points (layers x points per layer) one sheet may have; beyond it
``ValueError`` names ``points_per_wave`` and ``wavelength_km`` (a wavelength far
below the sheet's size). Raise ``beams.per_point`` for more beams instead."""

MIN_PULSE_PERIOD_S: float = 0.5
"""Shortest pulsation period, s: faster on-off modulation is flicker (``flicker_hz``)."""

IGRF_ALTITUDE_KM: float = 110.0
"""Altitude in km above the site at which IGRF gives the field direction: the
height of peak auroral emission (the dip changes by ~0.1 deg over 0-250 km)."""

PRESETS_DIR: Path = Path(__file__).resolve().parent.parent / "presets"
"""Folder of the bundled TOML presets (``<repo>/presets``)."""

_INT_KEYS = {k for k, r in PARAMETER_RANGES.items() if isinstance(r.min, int) and isinstance(r.max, int)}


def _check_number(label: str, key: str, value: Any) -> float | int:
    """Validate one scalar against its range; returns it as float or int."""
    rng = PARAMETER_RANGES[key]
    valid = f"valid range [{rng.min:g}, {rng.max:g}]" + (f" {rng.unit}" if rng.unit else "")
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ValueError(f"{label} = {value!r} is not a number; {valid}")
    if key in _INT_KEYS:
        if isinstance(value, float):
            if not math.isfinite(value):
                raise ValueError(f"{label} = {value!r} is not finite; {valid}")
            if value != int(value):
                raise ValueError(f"{label} = {value!r} is not an integer; {valid}")
        try:
            value = int(value)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{label} = {value!r} is not an integer; {valid}") from None
    else:
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{label} = {value!r} is not finite; {valid}")
    if not (rng.min <= value <= rng.max):
        raise ValueError(f"{label} = {value!r} is out of range; {valid}")
    return value


def check_value(key: str, value: Any) -> float | int:
    """Validate one value of the range table's ``key`` as every field is validated (finite, an
    integer where the key is, within the closed range); returns it as float or int.

    Raises
    ------
    ValueError
        Naming the key, the value and the valid range.
    """
    if key not in PARAMETER_RANGES:
        raise ValueError(f"unknown parameter key {key!r}; see `python -m physics --help`")
    return _check_number(key, key, value)


def _check_vector(label: str, key: str, value: Any, length: int) -> tuple[float, ...]:
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"{label} = {value!r} must be a list of {length} numbers") from None
    if len(items) != length:
        raise ValueError(f"{label} = {value!r} must be a list of {length} numbers")
    return tuple(float(_check_number(f"{label}[{i}]", key, v)) for i, v in enumerate(items))


def _validate_fields(obj: Any, section: str, prefix: str, skip: tuple[str, ...] = ()) -> None:
    """Check and normalise every numeric field of a frozen dataclass in place."""
    for f in dataclasses.fields(obj):
        if f.name in skip:
            continue
        key = f"{section}.{f.name}"
        if key not in PARAMETER_RANGES:
            continue
        value = getattr(obj, f.name)
        if value is None:
            continue
        object.__setattr__(obj, f.name, _check_number(f"{prefix}{f.name}", key, value))


@dataclass(frozen=True)
class FieldParams:
    """Geomagnetic field direction.

    Parameters
    ----------
    inclination_deg
        Inclination :math:`I` in degrees, positive downward (northern
        hemisphere), [-90, 90]. Default 78 (Tromsø).
    declination_deg
        Declination :math:`D` in degrees east of north, [-180, 180]. Default 10.
    latitude_deg, longitude_deg, year
        Optional site (geodetic degrees) and decimal year: when all three are
        given, :func:`physics.resolve.field_angles` evaluates IGRF-14
        (:mod:`physics.igrf`) at :data:`IGRF_ALTITUDE_KM` above the site, and
        ``inclination_deg`` / ``declination_deg`` are ignored.
    """

    inclination_deg: float = 78.0
    declination_deg: float = 10.0
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    year: float | None = None

    def __post_init__(self) -> None:
        _validate_fields(self, "field", "field.")
        site = (self.latitude_deg, self.longitude_deg, self.year)
        if any(v is not None for v in site) and not all(v is not None for v in site):
            raise ValueError(
                f"field.latitude_deg, field.longitude_deg and field.year must be given together (got {site!r})"
            )

    @property
    def uses_site(self) -> bool:
        """True when the field comes from a site and date through IGRF."""
        return self.latitude_deg is not None


def _path_length_km(kind: str, points: tuple[tuple[float, float], ...], radius: float, a0: float, a1: float) -> float:
    if kind == "arc":
        return radius * math.radians(abs(a1 - a0))
    return sum(math.dist(points[i], points[i + 1]) for i in range(len(points) - 1))


@dataclass(frozen=True)
class SheetParams:
    """One electron sheet (or a system of ``count`` similar sheets), seed §3.1.1.

    Parameters
    ----------
    path
        ``"line"`` (Pi -> Pf), ``"polyline"`` or ``"arc"``.
    points_km
        Path vertices ``(x, y)`` in km on the tangent plane (east, north):
        ``[Pi, Pf]`` for a line, two or more for a polyline.
    arc_center_km, arc_radius_km, arc_start_deg, arc_end_deg
        Circle centre (km), radius (km) and start/end bearings (degrees,
        clockwise from north as seen from the centre) of an arc path.
    top_km, bottom_km
        Display altitude range in km: start points sit at ``top_km``; beams
        reach ``bottom_km`` at :math:`t = 1` (this sets :math:`L`).
    thickness_km
        Thickness :math:`w` in km (sine amplitude).
    wavelength_km
        Wavelength :math:`\\lambda` in km.
    phase_shift_deg
        Phase shift :math:`\\varphi` between the boundary layers, degrees.
    points_per_wave
        Start points :math:`n` per wavelength.
    layers
        Internal layers :math:`b`.
    step_jitter
        Jitter fraction :math:`j` of the parametric step ds.
    fold_spacing_points
        Mean start points :math:`n_p` between folds (0: no folds).
    fold_jitter
        Random displacement (fraction) of :math:`n_p` and of the fold points.
    fold_width_km, fold_amplitude_km
        Along-sheet length each fold replaces, and its bulge across the sheet, km.
    fold_stage
        Rotational stage of the folds, 0 (gentle bend) to 1 (closed curl).
    count, spacing_km
        Sheets in the system and their spacing (km), offset poleward-and-back
        around the given path.
    drift_kms
        Drift velocity ``(east, north)`` of the whole sheet in km/s (seed §5: arcs drift at
        e.g. 2.5 km/s); it moves the sheet across the exposure (:mod:`physics.motion`).
    curl_speed_kms
        Speed in km/s at which folds, start points and the depth noise travel along the sheet
        (seed §5: curls at 8.5 km/s), positive from the path's start to its end; the pattern
        re-enters at the start (:func:`physics.sheets.sheet_start_points`).
    pulse_period_s, pulse_phase, pulse_duty
        Pulsating aurora: on-off period in s (0: steady), phase at time 0 (fraction of a period)
        and on fraction (:func:`physics.motion.intensity_factor`).
    flicker_hz, flicker_fraction
        Flickering: frequency in Hz (0: none) and the share of the light that flickers.
    fold_evolution, fold_evolution_period_s
        Folds that evolve: each fold winds up and relaxes with period ``fold_evolution_period_s``
        (s; 0: never) at its own random phase, its amplitude scaled by :math:`1 + e\\sin` and its
        stage shifted by :math:`(e/2)\\sin` (``fold_evolution`` e in [0, 1];
        :func:`physics.sheets.fold_evolution_factors`).
    brightness_variation, brightness_scale_km
        Brightness along the sheet: the light of each start point is scaled by a smooth random
        log-normal factor of log standard deviation ``brightness_variation`` (0: uniform) and
        correlation length ``brightness_scale_km`` along the sheet, normalised so the sheet's
        power is unchanged; it travels with the curls (:func:`physics.sheets.along_sheet_weights`).
        A ``brightness_kr`` target is then the sheet's mean column brightness.
    spectrum
        ``"mono"`` or ``"maxwellian"`` (:data:`SPECTRUM_KINDS`): the electrons' energy spectrum.
    energy_kev
        Electron energy :math:`E` (mono) or characteristic energy :math:`E_0` (Maxwellian) in keV.
    energy_flux
        Energy flux :math:`Q` in erg cm⁻² s⁻¹ (1 erg cm⁻² s⁻¹ = 1 mW m⁻²).
    brightness_kr
        Optional target 557.7 nm vertical column brightness in kR (IBC I-IV = 1, 10, 100,
        1000 kR); when given, :func:`physics.resolve.solved_energy_flux` solves the flux for
        it and ``energy_flux`` is not used.
    """

    path: str = "line"
    points_km: tuple[tuple[float, float], ...] = ((-250.0, 200.0), (250.0, 200.0))
    arc_center_km: tuple[float, float] = (0.0, 2200.0)
    arc_radius_km: float = 2000.0
    arc_start_deg: float = 172.0
    arc_end_deg: float = 188.0
    top_km: float = 250.0
    bottom_km: float = 100.0
    thickness_km: float = 3.0
    wavelength_km: float = 60.0
    phase_shift_deg: float = 45.0
    points_per_wave: int = 60
    layers: int = 2
    step_jitter: float = 0.5
    fold_spacing_points: int = 0
    fold_jitter: float = 0.3
    fold_width_km: float = 20.0
    fold_amplitude_km: float = 12.0
    fold_stage: float = 0.5
    count: int = 1
    spacing_km: float = 30.0
    drift_kms: tuple[float, float] = (0.0, 0.0)
    curl_speed_kms: float = 0.0
    pulse_period_s: float = 0.0
    pulse_phase: float = 0.0
    pulse_duty: float = 0.5
    flicker_hz: float = 0.0
    flicker_fraction: float = 0.15
    fold_evolution: float = 0.0
    fold_evolution_period_s: float = 60.0
    brightness_variation: float = 0.0
    brightness_scale_km: float = 50.0
    spectrum: str = "mono"
    energy_kev: float = 10.0
    energy_flux: float = 10.0
    brightness_kr: float | None = None

    def __post_init__(self) -> None:
        if self.path not in PATH_KINDS:
            raise ValueError(f"sheet.path = {self.path!r} is not one of {list(PATH_KINDS)}")
        if self.spectrum not in SPECTRUM_KINDS:
            raise ValueError(f"sheet.spectrum = {self.spectrum!r} is not one of {list(SPECTRUM_KINDS)}")
        _validate_fields(self, "sheet", "sheet.", skip=("points_km", "arc_center_km", "drift_kms"))
        object.__setattr__(self, "drift_kms", _check_vector("sheet.drift_kms", "sheet.drift_kms", self.drift_kms, 2))
        try:
            raw = list(self.points_km)
        except TypeError:
            raise ValueError(f"sheet.points_km = {self.points_km!r} must be a list of [x, y] pairs") from None
        pts = tuple(_check_vector(f"sheet.points_km[{i}]", "sheet.points_km", p, 2) for i, p in enumerate(raw))
        object.__setattr__(self, "points_km", pts)
        object.__setattr__(
            self, "arc_center_km", _check_vector("sheet.arc_center_km", "sheet.arc_center_km", self.arc_center_km, 2)
        )
        if self.path == "line" and len(pts) != 2:
            raise ValueError(f"sheet.points_km has {len(pts)} points; a line path needs exactly 2 (Pi, Pf)")
        if self.path == "polyline" and len(pts) < 2:
            raise ValueError(f"sheet.points_km has {len(pts)} points; a polyline needs 2 or more")
        if 0.0 < self.pulse_period_s < MIN_PULSE_PERIOD_S:
            raise ValueError(
                f"sheet.pulse_period_s = {self.pulse_period_s!r} is too short; valid: 0 (steady) or "
                f"[{MIN_PULSE_PERIOD_S:g}, 600] s (pulsating aurora: 2-20 s; faster modulation is flicker_hz)"
            )
        if self.bottom_km >= self.top_km:
            raise ValueError(f"sheet.bottom_km = {self.bottom_km!r} must be below sheet.top_km = {self.top_km!r}")
        length = self.length_km
        if not length > 0.0:
            raise ValueError(
                "sheet path has zero length (Pi = Pf, or arc_start_deg = arc_end_deg); valid: a path longer than 0 km"
            )
        n_start = self.start_points_estimate
        if n_start > MAX_START_POINTS_PER_SHEET:
            raise ValueError(
                f"sheet.wavelength_km = {self.wavelength_km!r} with sheet.points_per_wave = "
                f"{self.points_per_wave!r} gives ~{n_start:.3g} start points over {length:.4g} km, "
                f"more than {MAX_START_POINTS_PER_SHEET}; raise wavelength_km or lower points_per_wave "
                "(use beams.per_point for more beams)"
            )

    @property
    def length_km(self) -> float:
        """Length :math:`D` of the sheet's centre path, km."""
        return _path_length_km(self.path, self.points_km, self.arc_radius_km, self.arc_start_deg, self.arc_end_deg)

    def spectrum_model(self) -> Spectrum:
        """The sheet's electron spectrum as a :mod:`physics.spectra` object."""
        from .spectra import spectrum

        return spectrum(self.spectrum, self.energy_kev)

    @property
    def start_points_estimate(self) -> float:
        """Expected start points of one sheet: :math:`(b + 2)\\, n D / \\lambda`."""
        return (self.layers + 2) * self.points_per_wave * self.length_km / self.wavelength_km


@dataclass(frozen=True)
class BeamParams:
    """Beam precipitation, seed §3.2.

    Parameters
    ----------
    per_point
        Beams launched from each start point (quality knob).
    dt
        Path step :math:`dt` (dimensionless, in (0, 1]); ``None`` derives it
        from each sheet's energy (see :func:`physics.beams.collisions_from_energy`).
    loss_cone_deg
        Loss-cone angle :math:`\\alpha_D` in degrees (seed: 2-3).
    loss_cone_decrease_deg
        :math:`\\Delta\\alpha` in degrees (seed: 0.015 rad).
    path_variation
        :math:`\\delta L`, dimensionless.
    depth_noise_km, depth_noise_scale_km
        Amplitude and correlation length (km) of the 3D noise shifting start
        points along the field.
    literal
        Deposit the seed's random walk as drawn: each beam its own random end
        depth and lateral path (the look of single rays at one beam per start
        point, at far more noise). Off (default): each beam deposits its
        expectation over the end depth and lateral walk, with the same
        statistics (:mod:`physics.beams`, "Expected walk").
    pool_spacing_voxels
        Start points closer than this many voxel edges (``grid.voxel_size_m``) along a layer
        launch their beams together: each run of neighbours becomes one start point (its middle
        one) carrying the run's light (:func:`physics.beams.pool_start_points`). ``None``
        (default, left out of the parameters and their hash): every start point launches its
        own beams. The preview sets it (:func:`physics.quality.at_quality`): start points
        much closer than a voxel add points, not detail.
    """

    per_point: int = 1
    dt: float | None = None
    loss_cone_deg: float = 2.5
    loss_cone_decrease_deg: float = math.degrees(0.015)
    path_variation: float = 0.1
    depth_noise_km: float = 5.0
    depth_noise_scale_km: float = 25.0
    literal: bool = False
    pool_spacing_voxels: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.literal, bool):
            raise ValueError(f"beams.literal = {self.literal!r} must be true or false")
        _validate_fields(self, "beams", "beams.")


@dataclass(frozen=True)
class GridParams:
    """Voxel grid.

    Parameters
    ----------
    voxel_size_m
        Voxel edge length in metres (across the field, for field-aligned grids).
    along_field
        Voxel edge along the field in voxel edges: > 1 bakes field-aligned grids (two axes
        across B, the third along it, :func:`physics.voxels.field_aligned_frame`), whose voxels
        are that much longer along the field, where auroral light varies slowly; ``None``
        (default, left out of the parameters and their hash) or 1: cubic voxels on the world axes.
    shutter_s
        Exposure time in seconds averaged into the grid (seed §4.3 exposure blur); 0 bakes one
        instant.
    time_s
        Aurora time in seconds of the exposure's centre: curls have travelled ``curl_speed_kms``
        times it and pulsation is at its phase (:mod:`physics.motion`, :mod:`physics.timeline`).
        Sheet positions are those of time 0 in the sheet's own frame; drift moves them only
        within the exposure (a sequence moves the object, or :func:`physics.timeline.frame_params`
        moves the sheets).
    time_samples
        Time samples across the exposure; 0 chooses them from the shutter and the fastest
        motion (:func:`physics.motion.time_samples`).
    spread
        Spread each line by its excited atoms' diffusion before they radiate (seed §4.3; red
        widest). Preview bakes leave it out for speed.
    """

    voxel_size_m: float = 1000.0
    along_field: float | None = None
    shutter_s: float = 0.0
    time_s: float = 0.0
    time_samples: int = 0
    spread: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.spread, bool):
            raise ValueError(f"grid.spread = {self.spread!r} must be true or false")
        _validate_fields(self, "grid", "grid.")


def _default_sheets() -> tuple[SheetParams, ...]:
    return (SheetParams(),)


@dataclass(frozen=True)
class AuroraParams:
    """All inputs of one aurora.

    Parameters
    ----------
    seed
        Integer random seed.
    sheets
        The electron sheets (each possibly a system).
    field
        Geomagnetic field.
    beams
        Beam precipitation.
    grid
        Voxel grid.
    """

    seed: int = 0
    sheets: tuple[SheetParams, ...] = dc_field(default_factory=_default_sheets)
    field: FieldParams = dc_field(default_factory=FieldParams)
    beams: BeamParams = dc_field(default_factory=BeamParams)
    grid: GridParams = dc_field(default_factory=GridParams)

    def __post_init__(self) -> None:
        object.__setattr__(self, "seed", _check_number("seed", "seed", self.seed))
        sheets = tuple(self.sheets)
        if not sheets:
            raise ValueError("sheets = [] is empty; valid: one or more sheets")
        for i, s in enumerate(sheets):
            if not isinstance(s, SheetParams):
                raise ValueError(f"sheets[{i}] = {s!r} is not a SheetParams")
        object.__setattr__(self, "sheets", sheets)
        for name, cls in (("field", FieldParams), ("beams", BeamParams), ("grid", GridParams)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} = {getattr(self, name)!r} is not a {cls.__name__}")

    # -- serialisation -------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (TOML/JSON-able, ``None`` fields omitted), inverse of :meth:`from_dict`."""

        def section(obj: Any) -> dict[str, Any]:
            out = {}
            for f in dataclasses.fields(obj):
                v = getattr(obj, f.name)
                if v is None:
                    continue
                if isinstance(v, tuple):
                    v = [list(x) if isinstance(x, tuple) else x for x in v]
                out[f.name] = v
            return out

        return {
            "seed": self.seed,
            "field": section(self.field),
            "beams": section(self.beams),
            "grid": section(self.grid),
            "sheets": [section(s) for s in self.sheets],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> AuroraParams:
        """Build validated parameters from a nested dict (as in a TOML preset).

        Missing keys take their defaults; unknown keys raise ``ValueError``
        naming the key.
        """
        if not isinstance(d, Mapping):
            raise ValueError(f"parameters must be a table/dict, got {type(d).__name__}")
        allowed = {"seed", "field", "beams", "grid", "sheets"}
        for k in d:
            if k not in allowed:
                raise ValueError(f"unknown key {k!r}; valid top-level keys: {sorted(allowed)}")

        def build(klass: type, data: Any, label: str) -> Any:
            if data is None:
                return klass()
            if not isinstance(data, Mapping):
                raise ValueError(f"{label} must be a table, got {data!r}")
            names = {f.name for f in dataclasses.fields(klass)}
            for k in data:
                if k not in names:
                    raise ValueError(f"unknown key {label}.{k}; valid keys: {sorted(names)}")
            try:
                return klass(**dict(data))
            except ValueError as e:
                msg = str(e)
                section = {"SheetParams": "sheet."}.get(klass.__name__)
                if section:
                    msg = msg.replace(section, f"{label}.")
                raise ValueError(msg) from None

        sheets_data = d.get("sheets", None)
        if sheets_data is None:
            sheets = _default_sheets()
        else:
            if isinstance(sheets_data, Mapping) or not isinstance(sheets_data, (list, tuple)):
                raise ValueError("sheets must be an array of tables ([[sheets]])")
            sheets = tuple(build(SheetParams, s, f"sheets[{i}]") for i, s in enumerate(sheets_data))
        return cls(
            seed=d.get("seed", 0),
            sheets=sheets,
            field=build(FieldParams, d.get("field"), "field"),
            beams=build(BeamParams, d.get("beams"), "beams"),
            grid=build(GridParams, d.get("grid"), "grid"),
        )

    def parameter_hash(self) -> str:
        """Stable SHA-256 hex digest of the canonical JSON of :meth:`to_dict`."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


# -- presets ---------------------------------------------------------------------


def available_presets() -> list[str]:
    """Names (file stems) of the bundled presets in :data:`PRESETS_DIR`, sorted."""
    if not PRESETS_DIR.is_dir():
        return []
    return sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))


MAX_PRESET_BYTES: int = 1 << 20
"""Largest preset file read (1 MiB; the bundled presets are under 2 kB): a larger file, a device,
a folder or a pipe is refused without reading it whole."""


def _read_toml(path: Path) -> dict[str, Any]:
    """Parse a preset file, read with a bound: a clear ``ValueError`` naming the file for anything
    that is not a TOML text file of at most :data:`MAX_PRESET_BYTES`."""
    if tomllib is None:  # pragma: no cover
        raise ValueError(f"{path}: TOML presets need Python 3.11+ (tomllib)")
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise ValueError(f"{path}: not a regular file (a folder, device or pipe); a preset is a .toml text file")
        if info.st_size > MAX_PRESET_BYTES:
            raise ValueError(
                f"{path}: {info.st_size} bytes is larger than a preset may be ({MAX_PRESET_BYTES // (1 << 20)} MiB)"
            )
        with open(path, "rb") as fh:
            raw = fh.read(MAX_PRESET_BYTES + 1)  # bounded even if the file grows meanwhile
    except OSError as e:
        raise ValueError(f"{path}: cannot read preset ({e.strerror})") from None
    if len(raw) > MAX_PRESET_BYTES:
        raise ValueError(f"{path}: larger than a preset may be ({MAX_PRESET_BYTES // (1 << 20)} MiB)")
    try:
        text = raw.decode("utf-8")
        if "\x00" in text:
            raise UnicodeDecodeError("utf-8", raw, raw.index(b"\x00"), raw.index(b"\x00") + 1, "NUL byte")
    except UnicodeDecodeError as e:
        raise ValueError(
            f"{path}: not UTF-8 text (binary byte at offset {e.start}); a preset is a TOML text file"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: invalid TOML: {e}") from None
    except RecursionError:
        raise ValueError(f"{path}: invalid TOML: arrays or tables nested too deeply") from None


def load_preset(name_or_path: str | Path) -> AuroraParams:
    """Load and validate a TOML preset.

    Parameters
    ----------
    name_or_path
        A bundled preset's name (file stem in :data:`PRESETS_DIR`, e.g.
        ``"folded_curtain"``) or a path to a ``.toml`` file.

    Returns
    -------
    AuroraParams

    Raises
    ------
    ValueError
        Unknown preset name, unreadable or invalid TOML, not a regular text file of at most
        :data:`MAX_PRESET_BYTES` (a device, binary bytes, a huge file: refused after a bounded
        read), unknown key, or a value out of range; the message names the file and the key.
    """
    text = str(name_or_path)
    candidate = Path(text).expanduser()
    if isinstance(name_or_path, Path) or candidate.suffix == ".toml" or "/" in text or "\\" in text:
        path = candidate
    else:
        path = PRESETS_DIR / f"{text}.toml"
        if not path.is_file():
            raise ValueError(f"preset {text!r} not found; available presets: {available_presets()}")
    data = _read_toml(path)
    try:
        return AuroraParams.from_dict(data)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


# -- overrides (CLI --set, add-on) -----------------------------------------------


def _parse_value(text: Any) -> Any:
    if not isinstance(text, str):
        return text
    if tomllib is not None:
        try:
            return tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            pass
    low = text.strip().lower()
    if low in ("nan", "+nan", "-nan"):
        return float("nan")
    if low in ("inf", "+inf", "-inf", "infinity", "-infinity"):
        return float(low.replace("infinity", "inf"))
    return text


def with_overrides(params: AuroraParams, overrides: Mapping[str, Any]) -> AuroraParams:
    """Return ``params`` with flat ``key = value`` overrides applied and validated.

    Parameters
    ----------
    params
        Base parameters.
    overrides
        Mapping of flat keys to values (strings are parsed as TOML values, so
        ``"2.5"``, ``"[1, 2]"``, ``'"arc"'`` or bare ``arc`` work). Keys:
        ``seed``, ``field.<name>``, ``beams.<name>``, ``grid.<name>``,
        ``sheet.<name>`` (every sheet) or ``sheets.<i>.<name>`` / ``sheets[i].<name>``.

    Raises
    ------
    ValueError
        Unknown key, or an invalid value (naming the key, value and range).

    Examples
    --------
    >>> curtain = with_overrides(load_preset("folded_curtain"), {"seed": "7", "sheet.thickness_km": 2.5})
    >>> curtain.seed, curtain.sheets[0].thickness_km
    (7, 2.5)
    >>> with_overrides(curtain, {"sheet.thickness_km": -1})
    Traceback (most recent call last):
    ...
    ValueError: sheets[0].thickness_km = -1.0 is out of range; valid range [0, 50] km
    """
    d = params.to_dict()
    for key, raw in overrides.items():
        value = _parse_value(raw)
        norm = key.replace("[", ".").replace("]", "")
        parts = norm.split(".")
        if parts == ["seed"]:
            d["seed"] = value
        elif len(parts) == 2 and parts[0] in ("field", "beams", "grid"):
            d[parts[0]][parts[1]] = value
        elif len(parts) == 2 and parts[0] == "sheet":
            for s in d["sheets"]:
                s[parts[1]] = value
        elif len(parts) == 3 and parts[0] == "sheets" and parts[1].isdigit():
            i = int(parts[1])
            if i >= len(d["sheets"]):
                raise ValueError(f"{key}: sheet index {i} out of range [0, {len(d['sheets']) - 1}]")
            d["sheets"][i][parts[2]] = value
        else:
            raise ValueError(f"unknown parameter key {key!r}; see `python -m physics --help`")
    return AuroraParams.from_dict(d)
