# SPDX-License-Identifier: GPL-3.0-or-later
"""Line-of-sight brightness: what a pinhole camera sees of the grids, in rayleighs, without noise.

A pixel of an emission-only volume render is the mean over the pixel of the ray integral
:math:`\\int \\epsilon\\,dl` (Cycles reproduces it to 0.3 %, README "Environment"); for a line's
volume emission rate :math:`\\epsilon` (photons cm⁻³ s⁻¹) the same integral is its brightness,
:math:`4\\pi I = 10^{-6} \\int \\epsilon\\,dl[\\mathrm{cm}]` rayleighs (:cite:`Hunten1956`). This
module evaluates it deterministically: every pixel's rays (a ``supersample`` × ``supersample``
grid of sub-pixel rays, i.e. a box pixel filter) are marched through the grids' trilinear field
(:meth:`physics.voxels.SparseGrids.sample`, the interpolation a renderer applies) with the
midpoint rule. It gives a converged reference image for measuring what a bake setting changes
(``bench/voxel_error.py``) and a synthetic imager for researchers.

Camera convention: a pinhole at ``origin_m`` looking along ``forward`` with ``up`` the image's
up, the sensor width spanning the image width (Blender's ``sensor_fit = 'HORIZONTAL'``); row 0
is the top of the image.

References
----------
-   :cite:`Hunten1956` : Hunten, D. M., Roach, F. E., & Chamberlain, J. W. (1956). A
    photometric unit for the airglow and aurora. J. Atmos. Terr. Phys. 8, 345–346.
"""

from __future__ import annotations

import math

import numpy as np

from .voxels import BLOCK_SIZE, SparseGrids

__all__ = ["camera_basis", "pixel_rays", "line_of_sight_rayleigh", "image_rayleigh"]

_CM_PER_M: float = 100.0
_RAYLEIGH: float = 1.0e6
"""Photons cm⁻² s⁻¹ of column per rayleigh."""

_SAMPLES_PER_BATCH: int = 1 << 20
"""Ray samples evaluated at a time (bounds the working memory to ~0.2 GB)."""


def camera_basis(pitch_deg: float = 0.0, heading_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(forward, up) unit vectors of a camera pitched up by ``pitch_deg`` from the horizon,
    heading ``heading_deg`` clockwise from north (+Y), world +Z up.

    Examples
    --------
    >>> forward, up = camera_basis(90.0)
    >>> np.round(forward, 12).tolist(), np.round(up, 12).tolist()
    ([0.0, 0.0, 1.0], [0.0, -1.0, 0.0])
    """
    for name, value in (("pitch_deg", pitch_deg), ("heading_deg", heading_deg)):
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value!r} is not finite; valid range (-inf, inf) degrees")
    p, h = math.radians(pitch_deg), math.radians(heading_deg)
    horizontal = np.array([math.sin(h), math.cos(h), 0.0])
    forward = math.cos(p) * horizontal + np.array([0.0, 0.0, math.sin(p)])
    up = -math.sin(p) * horizontal + np.array([0.0, 0.0, math.cos(p)])
    return forward, up


def pixel_rays(width: int, height: int, lens_mm: float, sensor_width_mm: float, forward, up,
               supersample: int = 1) -> np.ndarray:
    """Unit ray directions of every sub-pixel sample, shape (height, width, supersample², 3).

    Sub-pixel samples sit at the centres of a ``supersample`` × ``supersample`` grid inside each
    pixel, so their mean is a box-filtered pixel.
    """
    for name, value in (("width", width), ("height", height), ("supersample", supersample)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name} = {value!r} is out of range; valid: an integer >= 1")
    for name, value in (("lens_mm", lens_mm), ("sensor_width_mm", sensor_width_mm)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is out of range; valid range (0, inf)")
    f = np.asarray(forward, dtype=np.float64)
    u = np.asarray(up, dtype=np.float64)
    f = f / np.linalg.norm(f)
    u = u - f * (u @ f)
    if not np.linalg.norm(u) > 1e-9:
        raise ValueError("up must not be parallel to forward")
    u /= np.linalg.norm(u)
    right = np.cross(f, u)
    pitch = sensor_width_mm / width  # mm per pixel, square pixels
    sub = (np.arange(supersample) + 0.5) / supersample
    x = ((np.arange(width)[:, None] + sub[None, :]).reshape(-1) - 0.5 * width) * pitch
    y = (0.5 * height - (np.arange(height)[:, None] + sub[None, :]).reshape(-1)) * pitch
    d = (lens_mm * f[None, None, :] + x[None, :, None] * right + y[:, None, None] * u)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    s = supersample
    # (H s, W s, 3) -> (H, W, s*s, 3): the sub-pixel samples of each pixel together.
    return d.reshape(height, s, width, s, 3).transpose(0, 2, 1, 3, 4).reshape(height, width, s * s, 3)


def _box(grids: SparseGrids) -> tuple[np.ndarray, np.ndarray]:
    """World box (lo, hi) in metres holding every point where the grids' trilinear field is > 0."""
    origins = grids.block_origins()
    lo = (origins.min(axis=0) - 1) * grids.voxel_size_m
    hi = (origins.max(axis=0) + BLOCK_SIZE) * grids.voxel_size_m
    return lo, hi


def line_of_sight_rayleigh(grids: SparseGrids, origin_m, directions: np.ndarray,
                           step_m: float | None = None) -> np.ndarray:
    """Brightness of every line along every ray, in rayleighs.

    Parameters
    ----------
    grids
        The emission grids (VER in photons cm⁻³ s⁻¹ per line).
    origin_m
        Ray origin (world, metres), shape (3,).
    directions
        Unit ray directions, shape (..., 3).
    step_m
        Midpoint-rule step along the rays; default half the voxel edge (the trilinear field is
        piecewise linear along a ray between voxel faces, so the rule's error is well under 1 %).

    Returns
    -------
    numpy.ndarray
        Shape (..., n_lines): :math:`10^{-6} \\int \\epsilon\\,dl` with dl in cm, in R.
    """
    step = 0.5 * grids.voxel_size_m if step_m is None else float(step_m)
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step_m = {step_m!r} is out of range; valid range (0, inf) m")
    origin = np.asarray(origin_m, dtype=np.float64).reshape(3)
    d = np.asarray(directions, dtype=np.float64)
    flat = d.reshape(-1, 3)
    out = np.zeros((flat.shape[0], grids.n_lines))
    if grids.n_blocks == 0 or flat.shape[0] == 0:
        return out.reshape(d.shape[:-1] + (grids.n_lines,))
    lo, hi = _box(grids)
    # Slab test: the parameter interval [t0, t1] of each ray inside the box.
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / flat
        ta = (lo - origin) * inv
        tb = (hi - origin) * inv
    t0 = np.maximum(np.nanmax(np.minimum(ta, tb), axis=1), 0.0)
    t1 = np.nanmin(np.maximum(ta, tb), axis=1)
    n_steps = np.where(t1 > t0, np.ceil((t1 - t0) / step), 0).astype(np.int64)
    rays = np.flatnonzero(n_steps)
    # Batches of whole rays, about _SAMPLES_PER_BATCH samples each.
    ends = np.cumsum(n_steps[rays])
    start = 0
    while start < rays.size:
        done_before = ends[start - 1] if start else 0
        stop = int(np.searchsorted(ends, done_before + _SAMPLES_PER_BATCH, side="right"))
        stop = max(stop, start + 1)
        batch = rays[start:stop]
        counts = n_steps[batch]
        owner = np.repeat(np.arange(batch.size), counts)
        k = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
        t = t0[batch][owner] + (k + 0.5) * step
        points = origin + t[:, None] * flat[batch][owner]
        values = grids.sample(points)
        sums = np.zeros((batch.size, grids.n_lines))
        np.add.at(sums, owner, values)
        # The last step of a ray is cut at t1: the midpoint rule over whole steps overshoots by
        # < one step where the field is zero anyway (the box encloses all light with margin).
        out[batch] = sums * (step * _CM_PER_M / _RAYLEIGH)
        start = stop
    return out.reshape(d.shape[:-1] + (grids.n_lines,))


def image_rayleigh(grids: SparseGrids, origin_m, width: int, height: int, lens_mm: float, sensor_width_mm: float,
                   forward, up, *, supersample: int = 2, step_m: float | None = None) -> np.ndarray:
    """Box-filtered image of each line's brightness, shape (height, width, n_lines), rayleighs.

    Examples
    --------
    A 10 km slab of 1000 photons cm⁻³ s⁻¹ seen face-on from below is 1 kR:

    >>> g = SparseGrids(1000.0, n_lines=1)
    >>> xy = np.stack(np.meshgrid(np.arange(-40e3, 40e3, 250.0), np.arange(-40e3, 40e3, 250.0)), -1).reshape(-1, 2)
    >>> for z in np.arange(100e3 + 125.0, 110e3, 250.0):
    ...     pts = np.column_stack([xy, np.full(len(xy), z)])
    ...     g.add(pts, np.full((len(xy), 1), 1000.0 * g.voxel_volume_cm3 / 64))
    >>> forward, up = camera_basis(90.0)
    >>> img = image_rayleigh(g, (0.0, 0.0, 0.0), 3, 3, 500.0, 36.0, forward, up, step_m=100.0)
    >>> round(float(img[1, 1, 0]))
    1000
    """
    directions = pixel_rays(width, height, lens_mm, sensor_width_mm, forward, up, supersample)
    return line_of_sight_rayleigh(grids, origin_m, directions, step_m).mean(axis=2)
