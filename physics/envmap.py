# SPDX-License-Identifier: GPL-3.0-or-later
"""The aurora as an environment image: the light it sheds on a scene a few kilometres wide.

Cycles cannot sample a volume's emission as a light: snow and trees lit by the aurora find it
only when a diffuse ray happens to cross the curtain, which takes most of a render's samples.
Seen from a scene a few km across, an aurora 100 km and more away is a light at infinity (its
direction changes by under 0.02 rad across the scene), so its light is an environment image,
which Cycles samples by importance (MIS) with little noise.

The image is the forward mapping of the baked grids (:mod:`physics.forward`, noise-free, exactly
the Cycles material's photometry: :func:`physics.forward.line_weights` and the per-line
extinction by the elevation of the line of sight) through an upward equisolid fisheye of 180°
(:func:`zenith_camera`): equal-area, so every pixel subtends the same solid angle and holds the
mean radiance over it, the horizon on the circle's rim. :func:`direction_uv` is its mapping from
a world direction to image coordinates, which the world's node graph evaluates per ray (a
Lambert azimuthal equal-area projection of the upper hemisphere):

    u = ½ − ½ x / √(1 + z),   v = ½ + ½ y / √(1 + z)   (x east, y north, z up; v from the bottom)

Directions below the horizon see nothing of it (the terrain hides the little aurora there).
Pure numpy.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from .forward import LayerCamera

SENSOR_MM: float = 36.0
"""Sensor width of the environment camera (any value: only the ratio to the focal length counts)."""

FISHEYE_LENS_MM: float = SENSOR_MM / (4.0 * math.sin(math.pi / 4.0))
"""Equisolid focal length whose 180° circle fills the square image: r = 2 f sin(θ/2) = half the
sensor at θ = 90°."""

MIN_SIZE_PX: int = 128
MAX_SIZE_PX: int = 4096
HORIZON_PX_PER_RAD: float = 0.25
"""Radial pixels per radian at the horizon per pixel of image size: dr/dθ = f cos(θ/2) in pixels,
f = size / (2√2) pixels, cos 45° = 1/√2."""


def zenith_camera(size_px: int, origin_m: npt.ArrayLike = (0.0, 0.0, 0.0)) -> LayerCamera:
    """The environment image's camera: at ``origin_m`` (world metres), looking up, north at the
    top of the image, an equisolid fisheye of 180° whose circle touches the square's edges."""
    size = int(size_px)
    if isinstance(size_px, bool) or size != size_px or not (MIN_SIZE_PX <= size <= MAX_SIZE_PX):
        raise ValueError(f"size_px = {size_px!r} is out of range; valid: an integer in [{MIN_SIZE_PX}, {MAX_SIZE_PX}]")
    return LayerCamera(
        width=size,
        height=size,
        origin_m=tuple(float(c) for c in np.asarray(origin_m, dtype=np.float64).reshape(3)),
        forward=(0.0, 0.0, 1.0),
        up=(0.0, 1.0, 0.0),
        projection="FISHEYE_EQUISOLID",
        sensor_width_mm=SENSOR_MM,
        fisheye_lens_mm=FISHEYE_LENS_MM,
        fisheye_fov_rad=math.pi,
    )


CENTRES_BELOW_PX: float = 1.0
"""The image's ``centres_below_px`` (:func:`physics.forward.render_rayleigh`): field-aligned voxels
under a pixel along B are splatted at their centres. Their light and centroids are kept; the shape
error this adds within a pixel (4 % relative L2 on a cluster at half a pixel) is nothing a diffuse
or rough surface shows, and the image's points fall by the voxels' elongation (4× by default)."""

DIFFUSE_DETAIL_RAD: float = 1.0 / 64.0
"""Finest angle (radians, 0.9°) the image resolves where no surface reflects it sharply. A diffuse
surface takes the sky's light cosine-weighted over the whole hemisphere, so detail of a degree
changes nothing it shows; a 256-pixel image (:func:`size_for`) holds it, finer than Cycles'
importance map of the world samples it by (0.35°, :data:`aurora_addon.environment.MAP_RESOLUTION`)
only by the map's own interpolation."""


def reflection_detail_rad(roughness: float) -> float:
    """Finest angle (radians) of the sky that a glossy reflection (or refraction) of Blender
    ``roughness`` r shows: 2α, α = r² the GGX width Blender's microfacet closures take (the
    squared remapping of Burley 2012; GGX: Walter et al. 2007, EGSR). The half vector spreads by
    about α, the reflected direction by twice that; a mirror (r = 0) shows any detail (0)."""
    r = float(roughness)
    if not (math.isfinite(r) and 0.0 <= r <= 1.0):
        raise ValueError(f"roughness = {roughness!r} is out of range; valid range [0, 1]")
    return 2.0 * r * r


def detail_rad(pixel_angle_rad: float, roughnesses: Iterable[float] = ()) -> float:
    """Finest angle (radians) the image must resolve for a scene whose camera pixel is
    ``pixel_angle_rad`` and whose glossy closures have ``roughnesses``: the sharpest reflection's
    detail (:func:`reflection_detail_rad`), at least the camera's pixel (a mirror shows the sky no
    sharper than the camera sees it directly), at most :data:`DIFFUSE_DETAIL_RAD` (no reflection
    sharper than diffuse: the image then only lights the scene)."""
    if not (math.isfinite(pixel_angle_rad) and pixel_angle_rad > 0.0):
        raise ValueError(f"pixel_angle_rad = {pixel_angle_rad!r} is out of range; valid range (0, inf)")
    sharpest = min([DIFFUSE_DETAIL_RAD, *(reflection_detail_rad(r) for r in roughnesses)])
    return max(float(pixel_angle_rad), sharpest)


def size_for(pixel_angle_rad: float) -> int:
    """Image size (pixels, a multiple of 16 in [:data:`MIN_SIZE_PX`, :data:`MAX_SIZE_PX`]) whose
    coarsest pixel, radially at the horizon, is no wider than ``pixel_angle_rad``: the finest angle
    the image must show (:func:`detail_rad`; the scene camera's pixel where a lake mirrors the
    aurora, so its mirror image stays as sharp as the aurora itself)."""
    if not (math.isfinite(pixel_angle_rad) and pixel_angle_rad > 0.0):
        raise ValueError(f"pixel_angle_rad = {pixel_angle_rad!r} is out of range; valid range (0, inf)")
    size = math.ceil(1.0 / (HORIZON_PX_PER_RAD * pixel_angle_rad) / 16.0) * 16
    return int(min(MAX_SIZE_PX, max(MIN_SIZE_PX, size)))


def direction_uv(directions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Image coordinates (u from the left, v from the bottom, both 0..1) of world directions
    (n, 3), and where they are above the horizon (z > 0). Same mapping as :func:`zenith_camera`."""
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    root = np.sqrt(np.clip(1.0 + d[:, 2], 1e-12, None))
    return 0.5 - 0.5 * d[:, 0] / root, 0.5 + 0.5 * d[:, 1] / root, d[:, 2] > 0.0
