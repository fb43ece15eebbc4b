# SPDX-License-Identifier: GPL-3.0-or-later
"""Model only what the camera sees: the voxel size from a camera's pixel footprint.

A voxel much smaller than the pixel footprint at the aurora's distance costs bake time and
memory and changes no pixel; one much larger blurs what the camera can resolve. The camera's
voxels are field-aligned (:func:`physics.voxels.field_aligned_frame`): their edge across the
field is :data:`DEFAULT_PIXELS_PER_VOXEL` pixel footprints at the nearest emission, snapped down
to a quarter-octave ladder so small camera moves do not trigger re-bakes, and their edge along
the field :data:`DEFAULT_ALONG_FIELD` times that, where auroral light varies slowly, up to
:data:`MAX_ALONG_FIELD_M` (:func:`along_field_for_voxel`); finer than :data:`EQUAL_VOLUME_BELOW_M`
across, as much longer along B as keeps the volume of a voxel of that edge (the corona's rays at
1920×1080: 64 m × 977 m, 0.9 % voxel error, where the earlier 100 m floor held 3.96 %).

How fine is fine enough was measured, not guessed, at the ``make render`` picture (960×540):
``bench/converge.py`` images bakes of the default preset without render noise on a tile of the
frame (:mod:`physics.lineofsight`) against a reference of cubic voxels of 1/6 footprint
(docs/performance.md, "Convergence"): cubic voxels of 1/3 footprint (128 m) hold 0.2 % but their
full frame needs > 2 GB; field-aligned ones of 2/3 footprint across and 2.6 along (256 m × 1 km)
hold about 1 % in a few hundred MB. The curtains' sheets and lower borders are sharp below the
pixel across the field, so a cubic voxel of a whole footprint visibly softens them
(``bench/voxel_error.py``: 7.4 % at one footprint).

Light sharper than a third of the footprint needs finer voxels than that rule: the all-sky
fisheye sees the corona's rays (the beams' lateral spread σ = 176 m) with 592 m pixels, σ / footprint
0.30, and its 2/3-footprint voxels (362 m × 4 along B) measured 2.96 % voxel error, 1/2 footprint
(256 m × 4) 1.38 % (``bench/converge.py --camera fisheye --aligned 0.667x4,0.5x4``, the record of
commit 3a326a1; since then the camera default, 1.45 % in docs/performance.md); the perspective frames' 2/3 held
1.0-1.9 % at σ / footprint 0.37-0.88 (the rayed arc's 0.37: 1.86 %). So where σ is under
:data:`SHARP_SPREAD_FOOTPRINTS` of the footprint, the voxels work from :data:`SHARP_SCALE` of it
(:func:`voxel_footprint_m`): 2/3 of the footprint becomes 1/2.

Narrow frames put sheets under that rule too: the default preset's σ is 0.29 of the footprint at
480 px and 0.15 at 240 px. Measured there (``bench/converge.py --width 480`` / ``--width 240``,
docs/performance.md, 2026-12-25), 1/2 footprint holds 1.45 % (362 m × 4 along B) and 0.58 % (724 m ×
2); 2/3 footprint, with the along-field edge capped at :data:`MAX_ALONG_FIELD_M`, would hold 1.56 %
(512 m × 2.83) and 0.84 % (1024 m × 1.41), and failed only uncapped (512 m × 4: 2.77 %, 1024 m × 4:
8.39 %), by its along-field edge. So the rule holds the bar at 480 and 240 px; for sheets it is
conservative (2/3 would do), for rays it is needed, and σ alone does not tell the two apart (the
corona's rays in the all-sky frame: σ 0.30 of the footprint, like the curtain's at 480 px).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .beams import FINEST_CAMERA_VOXEL_M
from .frame import world_from_horizontal
from .params import AuroraParams
from .sheets import path_polyline
from .voxels import MAX_ALONG_FIELD

__all__ = [
    "VOXEL_BOUNDS_M",
    "DEFAULT_PIXELS_PER_VOXEL",
    "DEFAULT_ALONG_FIELD",
    "MAX_ALONG_FIELD_M",
    "EQUAL_VOLUME_BELOW_M",
    "along_field_for_voxel",
    "pixel_angle_rad",
    "fisheye_pixel_angle_rad",
    "nearest_emission_distance_m",
    "lateral_spread_m",
    "voxel_footprint_m",
    "voxel_size_for_camera",
    "coarser_voxel",
    "rungs_between",
    "pixels_per_voxel_for",
    "View",
]

DEFAULT_PIXELS_PER_VOXEL: float = 2.0 / 3.0
"""Voxel edge across the field in pixel footprints at the nearest emission (after the ladder's snap
down 0.56-0.67 footprints), for field-aligned voxels :data:`DEFAULT_ALONG_FIELD` times longer along
the field: the default preset's voxel error at 960×540 stays near 1 % (module notes)."""

DEFAULT_ALONG_FIELD: float = 4.0
"""Along-field edge of the camera's voxels in cross-field edges (``grid.along_field``): 2.6
footprints at the default :data:`DEFAULT_PIXELS_PER_VOXEL`; ``bench/converge.py`` measured no
error from it at 4 (1/3 footprint across) and 2.9 % at 5.2 footprints (8 at 2/3)."""

MAX_ALONG_FIELD_M: float = 2.0**10.5
"""Longest along-field edge of the camera's voxels, metres (1448 m): light varies slowly along B, but
not slower than the emission's altitude profile, whose lower border is a few km deep. Measured on the
default preset (``bench/converge.py --width 480`` and ``--width 240``, docs/performance.md): at
DEFAULT_ALONG_FIELD the voxel error grows with the along-field edge itself, 1.0 % at 1024 m (960 px),
1.45 % at 1448 m (480 px), 2.8 % at 2048 m, 4.6 % at 2896 m (240 px, cubic voxels of that cross edge:
0.33 %). Coarser voxels than 362 m are therefore less than :data:`DEFAULT_ALONG_FIELD` times longer
along B (:func:`along_field_for_voxel`): at 240 px 724 m × 2, 0.58 % (2/3 footprint, 1024 m × 1.41,
0.84 %)."""

EQUAL_VOLUME_BELOW_M: float = 100.0
"""Cross-field edge below which the camera's voxels keep the volume of a voxel of this edge at
:data:`DEFAULT_ALONG_FIELD` (100 m × 400 m): finer across the field, longer along it by the square of
the ratio (:func:`along_field_for_voxel`), so that such grids cost about what the 100 m ones did
instead of growing as the cube of the ratio. Only light sharper than 100 m asks for them: the corona's
rays at 1920×1080 (64 m across, 977 m along B), where the floor of 100 m held 3.96 % voxel error, all
of it across the field (the same at 1×, 4× and 8× along B). Measured against 32 m × 16 along B
(``bench/converge.py --presets corona --width 1920 --reference-along-field 16``, docs/performance.md):
100 m × 4 4.3 %, 64 m × 8 0.8 %, 64 m × 16 0.9 %. Along B the error is set by the altitude profile in
metres (:data:`MAX_ALONG_FIELD_M`), so a curtain seen side-on at such voxels would keep about the
0.9 % of 128 m × 8 at 960 px (1024 m along B)."""

SHARP_SPREAD_FOOTPRINTS: float = 1.0 / 3.0
"""Lateral spread of the beams, in pixel footprints at the nearest emission, below which the light
counts as sharper than the pixel (module notes): the voxels then work from :data:`SHARP_SCALE` of
the footprint."""

SHARP_SCALE: float = 0.75
"""The share of the footprint the voxels of light sharper than the pixel work from: Voxel Pixels'
2/3 footprint becomes 1/2 (module notes: 2.96 % → 1.38 % for the corona in the all-sky frame)."""

VOXEL_BOUNDS_M: tuple[float, float] = (FINEST_CAMERA_VOXEL_M, 4000.0)
"""Sane bounds of a camera-derived voxel edge in metres: below 64 m even the longer voxels along B
(:data:`EQUAL_VOLUME_BELOW_M`) stop at :data:`MAX_ALONG_FIELD_M` and the grids grow as the square of
the ratio (64 m: the corona's rays at 1920×1080, 0.9 % voxel error; 100 m until 2026-12-25 held them at
3.96 %); above 4 km even a distant curtain loses its rays."""

SAMPLE_SPACING_M: float = 2000.0
"""Spacing of the samples along a sheet's path used to find its nearest point, metres."""

_LADDER_STEP: float = 2.0**0.25
"""Voxel sizes are snapped to powers of this factor (a quarter octave)."""


def pixel_angle_rad(lens_mm: float, sensor_width_mm: float, width_px: int) -> float:
    """Mean angle of one pixel across the image width, radians (pinhole, sensor fit horizontal).

    Pixels near the image edge subtend less than central ones; the mean is a fair measure of
    what the frame resolves.

    Examples
    --------
    >>> round(pixel_angle_rad(16.0, 36.0, 960) * 1e3, 3)
    1.759
    """
    for name, value in (("lens_mm", lens_mm), ("sensor_width_mm", sensor_width_mm), ("width_px", width_px)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is out of range; valid range (0, inf)")
    return math.atan(sensor_width_mm / (2.0 * lens_mm)) * 2.0 / width_px


def fisheye_pixel_angle_rad(fisheye_lens_mm: float, sensor_width_mm: float, width_px: int) -> float:
    """Angle of one pixel of an equisolid fisheye, radians: the pixel pitch over the focal length.

    Cycles' ``FISHEYE_EQUISOLID`` maps a direction θ off the axis to the image radius
    r = 2 f sin(θ/2) (``kernel/camera/projection.h``). The mapping is equal-area: every pixel of
    pitch p subtends (p/f)² sr wherever it lies, its side along the radius p / (f cos(θ/2)) and
    across it p cos(θ/2) / f, so p/f is the geometric mean of the two everywhere (the magnification
    :meth:`physics.forward.LayerCamera.project` images with). At the corona's magnetic zenith, 12°
    off the all-sky camera's axis, both sides lie within 0.6 % of it; at 60° off axis within
    ±15 %, where the aurora lies farther than overhead and its footprint is larger anyway.
    ``sensor_width_mm`` spans ``width_px`` pixels (the sensor fit resolved, as for
    :func:`pixel_angle_rad`); the field of view only clips the image and does not enter.

    Examples
    --------
    The all-sky camera of the Scene panel (``aurora_addon.landscape``: 180° on a 36 mm sensor,
    f = 10.125 mm / (2 sin 45°) = 7.16 mm) at 960 px across:

    >>> round(fisheye_pixel_angle_rad(10.125 / (2 * math.sin(math.pi / 4)), 36.0, 960) * 1e3, 3)
    5.238
    """
    for name, value in (
        ("fisheye_lens_mm", fisheye_lens_mm),
        ("sensor_width_mm", sensor_width_mm),
        ("width_px", width_px),
    ):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is out of range; valid range (0, inf)")
    return sensor_width_mm / width_px / fisheye_lens_mm


def _densified(xy: np.ndarray, spacing: float) -> np.ndarray:
    """Polyline vertices with extra points so that no gap exceeds ``spacing`` metres."""
    pieces = []
    for a, b in zip(xy[:-1], xy[1:]):
        n = max(1, int(math.ceil(float(np.linalg.norm(b - a)) / spacing)))
        pieces.append(a + (b - a) * np.linspace(0.0, 1.0, n, endpoint=False)[:, None])
    pieces.append(xy[-1:])
    return np.concatenate(pieces)


def nearest_emission_distance_m(params: AuroraParams, camera_m: npt.ArrayLike) -> float:
    """Distance in metres from ``camera_m`` (world, metres) to the nearest part of any sheet.

    The sheets' centre paths are sampled at their bottom, middle and top altitudes (the field's
    tilt shifts the real emission by at most a few tens of km; this only sets a voxel size).
    """
    camera = np.asarray(camera_m, dtype=np.float64).reshape(3)
    best = math.inf
    for sheet in params.sheets:
        xy = _densified(path_polyline(sheet), SAMPLE_SPACING_M)
        for height_km in (sheet.bottom_km, 0.5 * (sheet.bottom_km + sheet.top_km), sheet.top_km):
            points = world_from_horizontal(xy, 1e3 * height_km)
            best = min(best, float(np.min(np.linalg.norm(points - camera, axis=1))))
    return best


def lateral_spread_m(params: AuroraParams) -> float:
    r"""The beams' lateral spread at their end, per axis, metres: the least over the sheets.

    :math:`L \sin\alpha_D \sqrt{dt/3}` (L the longest path of the sheet's beams, α_D the loss
    cone, dt the walk's step), the estimate :func:`physics.beams.nodes_per_step` makes: the width of
    a ray, and of a sheet's sharpest edge.

    Examples
    --------
    >>> from physics.params import load_preset
    >>> round(lateral_spread_m(load_preset("corona")))
    176
    """
    from .beams import plan  # the walk's own plan (its field, paths and step); beams does not import camera

    _, plans = plan(params)
    loss_cone = math.radians(params.beams.loss_cone_deg)
    return min(float(p.L.max()) * math.sin(loss_cone) * math.sqrt(p.dt / 3.0) for p in plans)


def voxel_footprint_m(params: AuroraParams, camera_m: npt.ArrayLike, pixel_angle: float) -> float:
    """The pixel footprint the camera's voxels work from, metres: the footprint at the nearest
    emission (:func:`nearest_emission_distance_m` × ``pixel_angle``), times :data:`SHARP_SCALE`
    where the beams' lateral spread (:func:`lateral_spread_m`) is under
    :data:`SHARP_SPREAD_FOOTPRINTS` of it (light sharper than the pixel).

    Examples
    --------
    The corona through the all-sky fisheye at 960 px: 592 m pixels, rays of σ = 176 m (0.30 of
    them), so its voxels work from 3/4 of the footprint; through the 16 mm lens, 199 m pixels.

    >>> from physics.params import load_preset
    >>> corona = load_preset("corona")
    >>> fisheye = fisheye_pixel_angle_rad(10.125 / (2 * math.sin(math.pi / 4)), 36.0, 960)
    >>> round(voxel_footprint_m(corona, (0.0, 0.0, 2.0), fisheye))
    444
    >>> round(voxel_footprint_m(corona, (0.0, 0.0, 2.0), pixel_angle_rad(16.0, 36.0, 960)))
    199
    """
    footprint = nearest_emission_distance_m(params, camera_m) * pixel_angle
    if lateral_spread_m(params) < SHARP_SPREAD_FOOTPRINTS * footprint:
        footprint *= SHARP_SCALE
    return footprint


def voxel_size_for_camera(
    params: AuroraParams,
    camera_m: npt.ArrayLike,
    pixel_angle: float,
    pixels_per_voxel: float = DEFAULT_PIXELS_PER_VOXEL,
    bounds: tuple[float, float] = VOXEL_BOUNDS_M,
) -> float:
    """Voxel edge in metres: ``pixels_per_voxel`` pixel footprints at the nearest emission (of
    light sharper than the pixel, :data:`SHARP_SCALE` of them: :func:`voxel_footprint_m`).

    Parameters
    ----------
    params
        The aurora.
    camera_m
        Camera position (world, metres).
    pixel_angle
        Angle of one pixel in radians (:func:`pixel_angle_rad`, :func:`fisheye_pixel_angle_rad`).
    pixels_per_voxel
        Voxel edge in pixel footprints (> 0); the default keeps the voxels' image error under
        2 %, larger values bake faster and softer.
    bounds
        Lowest and highest voxel edge allowed, metres.

    Returns
    -------
    float
        The footprint snapped to the quarter-octave ladder, clamped to ``bounds``.

    Examples
    --------
    The homogeneous arc seen from the origin through a 16 mm lens on a 36 mm sensor, 240 px
    wide: its nearest emission is 179 km away, where one pixel (7.03 mrad) spans 1.26 km; the
    beams' lateral spread, 212 m, is under a third of that, so the voxels work from 3/4 of it
    (:func:`voxel_footprint_m`), and two thirds of those 945 m, 630 m, snap down the
    quarter-octave ladder to 2^9.25 m.

    >>> from physics.params import load_preset
    >>> arc = load_preset("homogeneous_arc")
    >>> print(f"{nearest_emission_distance_m(arc, (0.0, 0.0, 0.0)) / 1e3:.0f} km")
    179 km
    >>> angle = pixel_angle_rad(16.0, 36.0, 240)
    >>> print(f"{voxel_size_for_camera(arc, (0.0, 0.0, 0.0), angle):.1f} m")
    608.9 m
    >>> voxel_size_for_camera(arc, (0.0, 0.0, 0.0), angle / 1000)  # a huge frame: clamped to 64 m
    64.0
    """
    if not (math.isfinite(pixels_per_voxel) and pixels_per_voxel > 0):
        raise ValueError(f"pixels_per_voxel = {pixels_per_voxel!r} is out of range; valid range (0, inf)")
    footprint = voxel_footprint_m(params, camera_m, pixel_angle) * pixels_per_voxel
    snapped = _LADDER_STEP ** math.floor(math.log(max(footprint, 1e-9), _LADDER_STEP))
    return float(min(max(snapped, bounds[0]), bounds[1]))


def along_field_for_voxel(voxel_m: float) -> float:
    """``grid.along_field`` of the camera's voxels of edge ``voxel_m`` across the field:
    :data:`DEFAULT_ALONG_FIELD`, or less where that would make the along-field edge longer than
    :data:`MAX_ALONG_FIELD_M` (never under 1: cubic); below :data:`EQUAL_VOLUME_BELOW_M` across,
    more, so that a voxel keeps the volume of one of that edge (at most :data:`MAX_ALONG_FIELD_M`
    along B, and :data:`physics.voxels.MAX_ALONG_FIELD` edges).

    Examples
    --------
    >>> along_field_for_voxel(256.0), along_field_for_voxel(2.0**9.5), along_field_for_voxel(4000.0)
    (4.0, 2.0, 1.0)

    The corona's 64 m voxels at 1920 px: 15.26 edges (977 m) along B, the volume of 100 m × 400 m;
    45 m ones would need 2.6 km and stop at 1448 m.

    >>> along_field_for_voxel(64.0), along_field_for_voxel(100.0), along_field_for_voxel(2.0**5.5)
    (15.258789062, 4.0, 32.0)
    """
    if not (math.isfinite(voxel_m) and voxel_m > 0):
        raise ValueError(f"voxel_m = {voxel_m!r} is out of range; valid range (0, inf)")
    along = DEFAULT_ALONG_FIELD
    if voxel_m < EQUAL_VOLUME_BELOW_M:  # finer across the field than 100 m: longer along it, same volume
        along *= (EQUAL_VOLUME_BELOW_M / voxel_m) ** 3
    along = min(along, MAX_ALONG_FIELD_M / voxel_m, MAX_ALONG_FIELD)
    # rounded to 9 decimals: the ladder's voxels give round ratios (2, not 2.0000000000000027)
    return round(float(max(1.0, along)), 9)


def coarser_voxel(voxel_m: float, rungs: int = 1) -> float:
    """The voxel edge ``rungs`` quarter-octave rungs up the ladder of :func:`voxel_size_for_camera`.

    ``voxel_m`` is taken at its nearest rung; the result is that rung's power of 2^¼ plus
    ``rungs``, computed as :func:`voxel_size_for_camera` computes its own (so the same edge is the
    same float), and at most ``VOXEL_BOUNDS_M[1]``. A bake that the camera's voxels would take past
    its memory limit falls back up this ladder (:func:`physics.bake.bake_fitting`).

    Examples
    --------
    >>> round(coarser_voxel(128.0), 3), round(coarser_voxel(128.0, 2), 3), coarser_voxel(3000.0, 4)
    (152.219, 181.019, 4000.0)
    """
    if isinstance(rungs, bool) or not isinstance(rungs, int) or rungs < 0:
        raise ValueError(f"rungs = {rungs!r} is out of range; valid range: an integer >= 0")
    if not (math.isfinite(voxel_m) and voxel_m > 0.0):
        raise ValueError(f"voxel_m = {voxel_m!r} is out of range; valid range (0, inf) m")
    exponent = round(math.log(voxel_m, _LADDER_STEP)) + rungs
    return float(min(_LADDER_STEP**exponent, VOXEL_BOUNDS_M[1]))


def rungs_between(fine_m: float, coarse_m: float) -> int:
    """How many quarter-octave rungs of :func:`voxel_size_for_camera`'s ladder ``coarse_m`` lies
    above ``fine_m`` (each taken at its nearest rung; negative when it lies below).

    Examples
    --------
    >>> rungs_between(128.0, coarser_voxel(128.0, 3)), rungs_between(256.0, 128.0)
    (3, -4)
    """
    for name, value in (("fine_m", fine_m), ("coarse_m", coarse_m)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} = {value!r} is out of range; valid range (0, inf) m")
    return round(math.log(coarse_m, _LADDER_STEP)) - round(math.log(fine_m, _LADDER_STEP))


def pixels_per_voxel_for(params: AuroraParams, camera_m: npt.ArrayLike, pixel_angle: float, voxel_m: float) -> float:
    """The ``pixels_per_voxel`` for which :func:`voxel_size_for_camera` gives ``voxel_m`` (a ladder rung).

    The middle of the rung's range (in log), so a value stored in float32 (a Blender property)
    still snaps to the same rung.

    Examples
    --------
    >>> from physics.params import load_preset
    >>> curtain, angle = load_preset("folded_curtain"), pixel_angle_rad(16.0, 36.0, 1920)
    >>> pixels = pixels_per_voxel_for(curtain, (0.0, 0.0, 2.0), angle, coarser_voxel(128.0, 2))
    >>> voxel_size_for_camera(curtain, (0.0, 0.0, 2.0), angle, pixels) == coarser_voxel(128.0, 2)
    True
    """
    footprint = voxel_footprint_m(params, camera_m, pixel_angle)
    exponent = round(math.log(voxel_m, _LADDER_STEP))
    return float(_LADDER_STEP ** (exponent + 0.5) / footprint)


class View:
    """A camera's view cone, for baking only the light a (tile of a) frame can see.

    Parameters
    ----------
    origin_m
        Camera position (3,), metres, world frame.
    forward, up
        Unit viewing direction and the image's up direction (orthogonalised here).
    half_tan_x, half_tan_y
        Tangents of the half field of view across and up the image (sensor half-width / lens).
    margin_m
        Extra room around the cone, metres at the point's depth: light deposited just outside
        the cone that can still reach its pixels (trilinear corners, the diffusing red line).
    """

    def __init__(
        self,
        origin_m: npt.ArrayLike,
        forward: npt.ArrayLike,
        up: npt.ArrayLike,
        half_tan_x: float,
        half_tan_y: float,
        margin_m: float,
    ) -> None:
        f = np.asarray(forward, dtype=np.float64)
        f = f / np.linalg.norm(f)
        u = np.asarray(up, dtype=np.float64)
        u = u - (u @ f) * f
        u = u / np.linalg.norm(u)
        for name, value in (("half_tan_x", half_tan_x), ("half_tan_y", half_tan_y), ("margin_m", margin_m)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r} is out of range; valid range [0, inf)")
        self.origin = np.asarray(origin_m, dtype=np.float64).reshape(3)
        self.forward, self.up, self.right = f, u, np.cross(f, u)
        self.half_tan_x, self.half_tan_y, self.margin_m = float(half_tan_x), float(half_tan_y), float(margin_m)

    @classmethod
    def of_camera(
        cls,
        origin_m: npt.ArrayLike,
        forward: npt.ArrayLike,
        up: npt.ArrayLike,
        lens_mm: float,
        sensor_width_mm: float,
        width: int,
        height: int,
        margin_m: float,
    ) -> View:
        """The view of a pinhole camera (sensor fit horizontal) of ``width`` × ``height`` pixels."""
        half_x = 0.5 * sensor_width_mm / lens_mm
        return cls(origin_m, forward, up, half_x, half_x * height / width, margin_m)

    def to_tuple(self) -> tuple:
        """Plain values (for worker processes): :meth:`from_tuple` rebuilds the view."""
        return (
            tuple(self.origin),
            tuple(self.forward),
            tuple(self.up),
            self.half_tan_x,
            self.half_tan_y,
            self.margin_m,
        )

    @classmethod
    def from_tuple(cls, values: tuple) -> View:
        return cls(*values)

    def contains(self, position_m: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3) inside the cone widened by ``margin_m`` (in front of the camera)."""
        q = np.asarray(position_m, dtype=np.float64) - self.origin
        z = q @ self.forward
        x = np.abs(q @ self.right)
        y = np.abs(q @ self.up)
        return (z > 0.0) & (x <= z * self.half_tan_x + self.margin_m) & (y <= z * self.half_tan_y + self.margin_m)
