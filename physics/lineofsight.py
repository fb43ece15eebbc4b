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
import weakref
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from .forward import LayerCamera, render_rayleigh
from .voxels import BLOCK_LOG2, BLOCK_SIZE, BLOCK_VOXELS, COORD_BITS, INDEX_LIMIT, INDEX_OFFSET, SparseGrids

__all__ = [
    "sample_grids",
    "camera_basis",
    "pixel_rays",
    "line_of_sight_rayleigh",
    "image_rayleigh",
    "splat_image_rayleigh",
]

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


def _check_camera(width: int, height: int, lens_mm: float, sensor_width_mm: float, supersample: int = 1) -> None:
    for name, value in (("width", width), ("height", height), ("supersample", supersample)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name} = {value!r} is out of range; valid: an integer >= 1")
    for name, size in (("lens_mm", lens_mm), ("sensor_width_mm", sensor_width_mm)):
        if not (math.isfinite(size) and size > 0):
            raise ValueError(f"{name} = {size!r} is out of range; valid range (0, inf)")


def _camera_frame(forward: npt.ArrayLike, up: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal (forward, up, right) of a camera; ``up`` is made perpendicular to ``forward``."""
    f = np.asarray(forward, dtype=np.float64)
    f = f / np.linalg.norm(f)
    u = np.asarray(up, dtype=np.float64)
    u = u - f * (u @ f)
    if not np.linalg.norm(u) > 1e-9:
        raise ValueError("up must not be parallel to forward")
    u /= np.linalg.norm(u)
    return f, u, np.cross(f, u)


def pixel_rays(
    width: int,
    height: int,
    lens_mm: float,
    sensor_width_mm: float,
    forward: npt.ArrayLike,
    up: npt.ArrayLike,
    supersample: int = 1,
) -> np.ndarray:
    """Unit ray directions of every sub-pixel sample, shape (height, width, supersample², 3).

    Sub-pixel samples sit at the centres of a ``supersample`` × ``supersample`` grid inside each
    pixel, so their mean is a box-filtered pixel.
    """
    _check_camera(width, height, lens_mm, sensor_width_mm, supersample)
    f, u, right = _camera_frame(forward, up)
    pitch = sensor_width_mm / width  # mm per pixel, square pixels
    sub = (np.arange(supersample) + 0.5) / supersample
    x = ((np.arange(width)[:, None] + sub[None, :]).reshape(-1) - 0.5 * width) * pitch
    y = (0.5 * height - (np.arange(height)[:, None] + sub[None, :]).reshape(-1)) * pitch
    d = lens_mm * f[None, None, :] + x[None, :, None] * right + y[:, None, None] * u
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    s = supersample
    # (H s, W s, 3) -> (H, W, s*s, 3): the sub-pixel samples of each pixel together.
    return d.reshape(height, s, width, s, 3).transpose(0, 2, 1, 3, 4).reshape(height, width, s * s, 3)


def _box(grids: SparseGrids) -> tuple[np.ndarray, np.ndarray]:
    """World box (lo, hi) in metres holding every point where the grids' trilinear field is > 0."""
    origins = grids.block_origins()
    lo_index = origins.min(axis=0) - 1
    hi_index = origins.max(axis=0) + BLOCK_SIZE
    if not grids.has_frame:
        return lo_index * grids.voxel_size_m, hi_index * grids.voxel_size_m
    # The world box of the index box's 8 corners (a frame rotates and stretches the index box).
    corners = np.array([[(hi_index if (c >> a) & 1 else lo_index)[a] for a in range(3)] for c in range(8)])
    world = grids.voxel_centre_m(corners)
    return world.min(axis=0), world.max(axis=0)


def line_of_sight_rayleigh(
    grids: SparseGrids, origin_m: npt.ArrayLike, directions: np.ndarray, step_m: float | None = None
) -> np.ndarray:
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
        Midpoint-rule step along the rays; default half the (shortest) voxel edge (the trilinear
        field is piecewise linear along a ray between voxel faces, so the rule's error is well
        under 1 %).

    Returns
    -------
    numpy.ndarray
        Shape (..., n_lines): :math:`10^{-6} \\int \\epsilon\\,dl` with dl in cm, in R.
    """
    step = 0.5 * float(grids.edges_m.min()) if step_m is None else float(step_m)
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
        values = sample_grids(grids, points)
        sums = np.zeros((batch.size, grids.n_lines))
        np.add.at(sums, owner, values)
        # The last step of a ray is cut at t1: the midpoint rule over whole steps overshoots by
        # < one step where the field is zero anyway (the box encloses all light with margin).
        out[batch] = sums * (step * _CM_PER_M / _RAYLEIGH)
        start = stop
    return out.reshape(d.shape[:-1] + (grids.n_lines,))


def image_rayleigh(
    grids: SparseGrids,
    origin_m: npt.ArrayLike,
    width: int,
    height: int,
    lens_mm: float,
    sensor_width_mm: float,
    forward: npt.ArrayLike,
    up: npt.ArrayLike,
    *,
    supersample: int = 2,
    step_m: float | None = None,
) -> np.ndarray:
    r"""Box-filtered image of each line's brightness, shape (height, width, n_lines), rayleighs.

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


def splat_image_rayleigh(
    grids: SparseGrids,
    origin_m: npt.ArrayLike,
    width: int,
    height: int,
    lens_mm: float,
    sensor_width_mm: float,
    forward: npt.ArrayLike,
    up: npt.ArrayLike,
    *,
    lattice_m: float | None = None,
    blur_m: float | None = None,
) -> np.ndarray:
    r"""Box-filtered image of each line's brightness by splatting, shape (height, width, n_lines), R.

    :func:`image_rayleigh` marches rays, whose pixel integral converges slowly where light is
    sharp below the pixel; this integrates the volume instead. A pixel's mean brightness is
    :math:`10^{-6}\,\Omega_p^{-1}\int_{\mathrm{cone}} \epsilon\,dV / r^2`. The grids'
    trilinear field :math:`\sum_v c_v \Lambda(x - x_v)` (Λ the unit tent on every axis) is
    evaluated on a lattice of spacing :math:`s = \Delta/k`, :math:`k = \lceil\Delta /
    \mathrm{lattice\_m}\rceil`: the voxel centres for k = 1, else the points
    :math:`x_v + o`, :math:`o \in \{(j + \tfrac12)s - \Delta\}^3` carrying
    :math:`c_v\Lambda(o)` (the 8 voxels whose tents cover a lattice point add up to the field
    there). Each lattice point's photons :math:`\epsilon s^3` are spread over the pixels as an
    isotropic Gaussian of σ = ``blur_m`` (default 0.6 s: a lattice of such Gaussians sums to a
    flat field within 0.2 %, so the lattice leaves no pattern; elliptically weighted average
    splatting, :cite:`Zwicker2001`), projected to σ f / (z p) pixels (f lens, z depth, p pixel
    pitch); its share of each pixel box is a product of two normal-CDF differences. The result
    is the box-filtered image of the trilinear field blurred by that Gaussian, which is
    negligible where ``blur_m`` is well under the pixel footprint (give every compared image the
    same ``blur_m``). Lattice points behind the camera are left out. The engine is the aurora
    layer's, :func:`physics.forward.render_rayleigh`, here for a perspective camera.

    References
    ----------
    -   :cite:`Zwicker2001` : Zwicker, M., Pfister, H., van Baar, J., & Gross, M. (2001). EWA
        volume splatting. IEEE Visualization 2001, 29–36. doi:10.1109/VISUAL.2001.964490
    """
    _check_camera(width, height, lens_mm, sensor_width_mm)
    f, u, _ = _camera_frame(forward, up)
    camera = LayerCamera(
        width,
        height,
        tuple(np.asarray(origin_m, dtype=np.float64).reshape(3)),
        tuple(f),
        tuple(u),
        "PERSPECTIVE",
        sensor_width_mm=sensor_width_mm,
        lens_mm=lens_mm,
    )
    if blur_m is None:  # this imager's own default: 0.6 lattice spacings (the layer's differs at k = 1)
        edges = grids.edges_m
        lattice = float(edges.min()) if lattice_m is None else float(lattice_m)
        if math.isfinite(lattice) and lattice > 0.0:
            blur_m = 0.6 * max(float(e) / max(1, math.ceil(e / lattice - 1e-9)) for e in edges)
    return render_rayleigh(grids, camera, lattice_m=lattice_m, subdivision=1, blur_m=blur_m)


# -- the grids' trilinear field (moved here from SparseGrids: a reader, not storage) --------------

_LOOKUPS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Per grids: (n_blocks it was built for, block lookup) of :func:`sample_grids` (a line's block
added at a key already there changes no key index, so the lookup holds until keys are added)."""


def sample_grids(grids: SparseGrids, position_m: np.ndarray) -> np.ndarray:
    """Volume emission rate at world points, trilinear between voxel centres.

    This is the field a renderer's linear grid interpolation sees (Cycles' default for
    volume attributes), so line integrals of it reproduce a render without its noise
    (:mod:`physics.lineofsight`). With a frame (field-aligned grids) the interpolation is
    trilinear in index space, along the frame's axes, as OpenVDB's and Cycles' samplers.

    Parameters
    ----------
    grids
        The :class:`~physics.voxels.SparseGrids` to read.
    position_m
        World positions in metres, shape (N, 3); non-finite or out-of-grid points read 0.

    Returns
    -------
    numpy.ndarray
        VER in photons cm⁻³ s⁻¹, shape (N, n_lines) float64.
    """
    pos = np.asarray(position_m, dtype=np.float64).reshape(-1, 3)
    out = np.zeros((pos.shape[0], grids.n_lines))
    if grids.n_blocks == 0 or pos.shape[0] == 0:
        return out
    lookup = _block_lookup(grids)
    u = np.ascontiguousarray(grids.world_to_index(pos).T)  # (3, N) index coordinates; centres at integers
    # Points off the index range (or not finite) read 0: parked at the origin, masked out.
    ok = (np.abs(u) < INDEX_LIMIT).all(axis=0)
    u[:, ~ok] = 0.0
    base = np.floor(u)
    frac = u - base
    lo = base.astype(np.int64)
    scale = 1.0 / grids.voxel_volume_cm3
    pool, slots = grids.pool, grids.slots
    for c in range(8):
        v = lo + np.array([[(c >> 2) & 1], [(c >> 1) & 1], [c & 1]], dtype=np.int64)
        key = lookup(v >> BLOCK_LOG2, ok)
        hit = np.flatnonzero(key >= 0)
        if hit.size == 0:
            continue
        loc = v[:, hit] & (BLOCK_SIZE - 1)
        local = (loc[0] << (2 * BLOCK_LOG2)) + (loc[1] << BLOCK_LOG2) + loc[2]
        w = np.ones(hit.size)
        for axis in range(3):
            f = frac[axis, hit]
            w *= f if (c >> (2 - axis)) & 1 else 1.0 - f
        for line in range(grids.n_lines):
            # A line without a block at a key reads the pool's zero block (slot 0).
            out[hit, line] += w * pool[slots[key[hit], line] * BLOCK_VOXELS + local]
    out *= scale
    return out


_TABLE_ENTRIES: int = 1 << 24
"""Largest dense block table :func:`sample_grids` builds (128 MB); sparser grids use a sorted search."""


def _block_lookup(grids: SparseGrids) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``lookup(block_coords (3, N), valid (N,)) -> key index per point (-1: no block)`` of ``grids``.

    A dense table of slots over the blocks' bounding box (one gather per lookup) where it
    has at most :attr:`_TABLE_ENTRIES` entries, else a binary search of the sorted keys.
    Cached until blocks are added.
    """
    cached = _LOOKUPS.get(grids)
    if cached is not None and cached[0] == grids.n_blocks:
        return cached[1]
    blocks = grids.block_origins() >> BLOCK_LOG2
    b_lo = blocks.min(axis=0)
    shape = blocks.max(axis=0) - b_lo + 1
    if int(np.prod(shape)) <= _TABLE_ENTRIES:
        table = np.full(tuple(shape), -1, dtype=np.int64)
        rel = blocks - b_lo
        table[rel[:, 0], rel[:, 1], rel[:, 2]] = np.arange(blocks.shape[0])

        def lookup(b: np.ndarray, valid: np.ndarray) -> np.ndarray:
            b = b - b_lo[:, None]
            inside = valid & np.all((b >= 0) & (b < shape[:, None]), axis=0)
            slot = np.full(b.shape[1], -1, dtype=np.int64)
            slot[inside] = table[b[0, inside], b[1, inside], b[2, inside]]
            return slot
    else:
        keys = grids.keys
        limit = 1 << COORD_BITS

        def lookup(b: np.ndarray, valid: np.ndarray) -> np.ndarray:
            o = b + (INDEX_OFFSET >> BLOCK_LOG2)
            inside = valid & np.all((o >= 0) & (o < limit), axis=0)
            key = (o[0] << (2 * COORD_BITS)) | (o[1] << COORD_BITS) | o[2]
            at = np.minimum(np.searchsorted(keys, key), keys.shape[0] - 1)
            found = inside & (keys[at] == key)
            return np.where(found, at, -1)

    _LOOKUPS[grids] = (grids.n_blocks, lookup)
    return lookup
