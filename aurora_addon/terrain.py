# SPDX-License-Identifier: GPL-3.0-or-later
"""Pure-numpy landscape geometry: snowy relief on the spherical Earth, the lake, tree scatter.

No bpy here (tests run it without Blender); :mod:`.landscape` turns these arrays into objects.
Frame and units as everywhere: metres, +X east, +Y north, +Z up, observer at the origin on the
ground. Every random draw comes from a ``numpy.random.Generator`` seeded by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EARTH_RADIUS_M: float = 6_371_000.0
"""Earth radius in metres, the same sphere the physics uses (``physics.constants.EARTH_RADIUS``)."""

TERRAIN_RADIUS_M: float = 80_000.0
"""Outer edge of the terrain mesh in metres. From a 2 m tripod the bare sphere's horizon is 5 km
away; a 300 m hill still shows above it out to √(2R·300 m) + 5 km ≈ 67 km, so 80 km reaches past
everything the Earth's curvature does not hide."""

CLEAR_RADIUS_M: float = 25.0
"""Radius around the camera kept flat (the photographer's trampled spot) in metres."""


def curvature_drop(distance_m):
    """How far the sphere's surface lies below the tangent plane at horizontal distance ``distance_m``.

    Exact for a sphere of radius R: R − √(R² − d²) (≈ d²/2R: 0.5 m at 2.5 km, 500 m at 80 km).
    """
    d = np.asarray(distance_m, dtype=np.float64)
    return EARTH_RADIUS_M - np.sqrt(np.maximum(EARTH_RADIUS_M**2 - d * d, 0.0))


class ValueNoise:
    """Smooth 2D value noise on an integer lattice (quintic fade), reproducible from a seed.

    ``noise(x, y)`` lies in [−1, 1]; one lattice cell is one unit of the input coordinates.
    """

    def __init__(self, rng: np.random.Generator, size: int = 256):
        self.size = size
        self.table = rng.uniform(-1.0, 1.0, (size, size))

    def __call__(self, x, y):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        x0 = np.floor(x)
        y0 = np.floor(y)
        fx, fy = x - x0, y - y0
        ux = fx * fx * fx * (fx * (fx * 6.0 - 15.0) + 10.0)
        uy = fy * fy * fy * (fy * (fy * 6.0 - 15.0) + 10.0)
        i0 = x0.astype(np.int64) % self.size
        j0 = y0.astype(np.int64) % self.size
        i1, j1 = (i0 + 1) % self.size, (j0 + 1) % self.size
        t = self.table
        bottom = t[i0, j0] + ux * (t[i1, j0] - t[i0, j0])
        top = t[i0, j1] + ux * (t[i1, j1] - t[i0, j1])
        return bottom + uy * (top - bottom)


@dataclass(frozen=True)
class Relief:
    """Gentle snowy hills: fractal value noise whose amplitude grows with distance.

    Near the camera the ground is nearly flat (a few metres of swell); the amplitude rises to
    ``far_m`` with e-folding distance ``growth_m``, so distant ridges of a few hundred metres
    make a horizon line while the foreground stays walkable. Heights in metres above the
    tangent plane, *before* the Earth's curvature (see :func:`ground_height`).
    """

    seed: int = 0
    near_m: float = 4.0
    far_m: float = 250.0
    growth_m: float = 15_000.0
    wavelength_m: float = 6_000.0
    octaves: int = 6

    def __post_init__(self):
        for name, low, high in (
            ("near_m", 0.0, 1000.0),
            ("far_m", 0.0, 3000.0),
            ("growth_m", 1.0, 1e6),
            ("wavelength_m", 10.0, 1e6),
        ):
            value = getattr(self, name)
            if not (low <= value <= high):  # also rejects NaN
                raise ValueError(f"relief {name} = {value} is outside the valid range {low:g}..{high:g}")
        if not 1 <= self.octaves <= 12:
            raise ValueError(f"relief octaves = {self.octaves} is outside the valid range 1..12")

    def amplitude(self, distance_m):
        """Relief amplitude in metres at horizontal distance ``distance_m`` from the observer."""
        d = np.asarray(distance_m, dtype=np.float64)
        flat = np.clip(d / (4.0 * CLEAR_RADIUS_M), 0.0, 1.0) ** 2  # level under the tripod
        return flat * (self.near_m + (self.far_m - self.near_m) * (1.0 - np.exp(-d / self.growth_m)))

    def __call__(self, x, y):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        noise = ValueNoise(np.random.default_rng(self.seed))
        total = np.zeros(np.broadcast(x, y).shape)
        norm = 0.0
        for octave in range(self.octaves):
            scale = 2.0**octave
            # An offset per octave so lattice points never line up across octaves.
            total = (
                total
                + noise(x * scale / self.wavelength_m + 17.3 * octave, y * scale / self.wavelength_m - 9.1 * octave)
                / scale
            )
            norm += 1.0 / scale
        # Shift so the mean ground is near zero and the observer stands at height 0.
        hills = 0.5 * (total / norm + 1.0)  # 0..1: valleys to crests
        return self.amplitude(np.hypot(x, y)) * hills


@dataclass(frozen=True)
class Lake:
    """A lake north of the camera: an ellipse with a wobbly shore, its surface ``level_m`` high.

    The shore starts ``near_m`` in front of the camera; ``half_width_m``/``half_length_m`` are
    the ellipse semi-axes (east, north). Ground inside is pushed to ``depth_m`` below the level.
    """

    near_m: float = 40.0
    half_width_m: float = 2_500.0
    half_length_m: float = 1_400.0
    level_m: float = -0.5
    depth_m: float = 3.0
    seed: int = 0

    @property
    def centre(self) -> tuple[float, float]:
        return 0.0, self.near_m + self.half_length_m

    def inside(self, x, y):
        """Signed shore function: < 0 inside the lake, > 0 outside, 0 on the shore."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        cx, cy = self.centre
        u, v = (x - cx) / self.half_width_m, (y - cy) / self.half_length_m
        angle = np.arctan2(v, u)
        rng = np.random.default_rng(self.seed + 7)
        phases = rng.uniform(0.0, 2.0 * np.pi, 4)
        wobble = sum(0.06 / (k + 1) * np.sin((k + 2) * angle + phases[k]) for k in range(4))
        return np.hypot(u, v) - (1.0 + wobble)


def ground_height(x, y, relief: Relief, lake: Lake | None = None):
    """World z of the snow surface at (x, y): relief, lake basin, minus the Earth's curvature."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    z = relief(x, y)
    if lake is not None:
        shore = lake.inside(x, y)
        # A smooth bank 0.05 ellipse-radii wide from the surrounding snow down to the lake bed.
        t = np.clip(-shore / 0.05, 0.0, 1.0)
        bank = t * t * (3.0 - 2.0 * t)
        bed = lake.level_m - lake.depth_m
        outside = np.maximum(z, lake.level_m + 0.3 * np.clip(shore / 0.05, 0.0, 1.0))
        z = np.where(shore < 0.0, (1.0 - bank) * (lake.level_m + 0.05) + bank * bed, outside)
    return z - curvature_drop(np.hypot(x, y))


def polar_grid(radius_m: float = TERRAIN_RADIUS_M, rings: int = 180, segments: int = 512, inner_m: float = 1.0):
    """Vertices (x, y) and quad/triangle faces of a disk, rings spaced geometrically.

    Ring spacing grows with distance like a pixel's footprint on the ground, so the mesh has
    about equal detail per degree of view from the centre. Returns ``(xy (N, 2), quads (M, 4),
    fan (segments, 3))``: quads between rings, a triangle fan around the centre vertex 0.
    """
    if not (radius_m > inner_m > 0.0):
        raise ValueError(f"terrain radius {radius_m} m must exceed the inner ring {inner_m} m (> 0)")
    if rings < 2 or segments < 3:
        raise ValueError(f"terrain needs >= 2 rings and >= 3 segments, got {rings}, {segments}")
    radii = np.geomspace(inner_m, radius_m, rings)
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    rr, aa = np.meshgrid(radii, angles, indexing="ij")
    xy = np.concatenate(
        [[[0.0, 0.0]], np.stack([rr.ravel() * np.cos(aa.ravel()), rr.ravel() * np.sin(aa.ravel())], axis=1)]
    )
    index = 1 + np.arange(rings * segments).reshape(rings, segments)
    nxt = np.roll(index, -1, axis=1)
    quads = np.stack([index[:-1], nxt[:-1], nxt[1:], index[1:]], axis=-1).reshape(-1, 4)
    fan = np.stack([np.zeros(segments, dtype=np.int64), index[0], nxt[0]], axis=1)
    return xy, quads, fan


def poisson_disk(
    half_extent_m,
    min_distance_m: float,
    rng: np.random.Generator,
    centre=(0.0, 0.0),
    rounds: int = 24,
    max_points: int = 2_000_000,
) -> np.ndarray:
    """Points in a rectangle, no two closer than ``min_distance_m``: parallel dart throwing.

    The rectangle is ``centre ± half_extent_m`` (a number or (half-x, half-y)). A grid of cells of
    side r/√2 holds at most one point; each round throws one candidate into every empty cell,
    rejects candidates within r of an accepted point (5×5-cell neighbourhood), then settles
    conflicts among the new candidates by a random priority, so the result is a maximal-ish
    Poisson-disk set (no pair closer than r) in O(cells · rounds) vectorised work — a Bridson loop
    in Python is ~100× slower for 10⁴ trees. Returns (N, 2) positions in metres.
    """
    hx, hy = np.broadcast_to(np.asarray(half_extent_m, dtype=np.float64), (2,))
    r = float(min_distance_m)
    if not (r > 0.0 and math.isfinite(r)):
        raise ValueError(f"tree spacing = {min_distance_m} m must be a positive number")
    if not (hx > 0.0 and hy > 0.0 and math.isfinite(hx) and math.isfinite(hy)):
        raise ValueError(f"scatter extent = {half_extent_m} m must be positive")
    cell = r / math.sqrt(2.0)
    nx, ny = int(math.ceil(2.0 * hx / cell)), int(math.ceil(2.0 * hy / cell))
    if nx * ny > 4 * max_points:
        raise ValueError(
            f"tree spacing {r:g} m over ±{hx:g}×±{hy:g} m needs {nx * ny:,} cells; "
            f"the limit is {4 * max_points:,}: raise the spacing or shrink the area"
        )
    grid = np.full((nx + 4, ny + 4, 2), np.nan)  # padded by 2 cells: neighbour lookups never wrap
    cand_grid = np.full((nx + 4, ny + 4, 2), np.nan)
    prio_grid = np.full((nx + 4, ny + 4), -1.0)
    offsets = [(i, j) for i in range(-2, 3) for j in range(-2, 3) if (i, j) != (0, 0)]
    alive = np.argwhere(np.ones((nx, ny), dtype=bool))
    misses = np.zeros(len(alive), dtype=np.int8)
    for _ in range(rounds):
        if len(alive) == 0:
            break
        candidates = (alive + rng.random((len(alive), 2))) * cell
        ci, cj = alive[:, 0] + 2, alive[:, 1] + 2
        ok = np.ones(len(alive), dtype=bool)
        for di, dj in offsets:
            delta = grid[ci + di, cj + dj] - candidates
            ok &= ~(delta[:, 0] ** 2 + delta[:, 1] ** 2 < r * r)  # NaN (empty cell) compares False
        # Conflicts among this round's candidates: the lower random priority gives way.
        priority = rng.random(len(alive))
        cand_grid[ci[ok], cj[ok]] = candidates[ok]
        prio_grid[ci[ok], cj[ok]] = priority[ok]
        keep = ok.copy()
        for di, dj in offsets:
            delta = cand_grid[ci + di, cj + dj] - candidates
            close = delta[:, 0] ** 2 + delta[:, 1] ** 2 < r * r
            keep &= ~(close & (prio_grid[ci + di, cj + dj] > priority))
        cand_grid[ci, cj] = np.nan
        prio_grid[ci, cj] = -1.0
        grid[ci[keep], cj[keep]] = candidates[keep]
        # A cell is given up after five misses in a row: nearly always it is covered, and the
        # rest of the set stays valid (a denser set only needs more rounds, never a check).
        misses = np.where(ok, 0, misses + 1)
        still = ~keep & (misses < 5)
        alive, misses = alive[still], misses[still]
    points = grid[2:-2, 2:-2].reshape(-1, 2)
    points = points[~np.isnan(points[:, 0])]
    points = points[(points[:, 0] <= 2.0 * hx) & (points[:, 1] <= 2.0 * hy)]
    return points - np.array([hx, hy]) + np.asarray(centre, dtype=np.float64)


@dataclass(frozen=True)
class Scatter:
    """Trees for a forest: positions, heights, variants, turns (arrays of equal length)."""

    xy: np.ndarray
    height_m: np.ndarray
    variant: np.ndarray
    turn_rad: np.ndarray
    glade_threshold: float = -math.inf
    """The glade noise (:func:`glade_noise`) value above which this forest's stands grow (−∞: no glades)."""

    def __len__(self):
        return len(self.xy)


def spacing_for_density(trees_per_hectare: float) -> float:
    """Poisson-disk distance giving about ``trees_per_hectare`` (this sampler fills ≈ 0.6/r², measured)."""
    if not (0.5 <= trees_per_hectare <= 5000.0):
        raise ValueError(f"tree density = {trees_per_hectare} trees/ha is outside the valid range 0.5..5000")
    return math.sqrt(0.6 * 10_000.0 / trees_per_hectare)


GLADE_WAVELENGTH_M: float = 400.0
"""Lattice cell of the noise that opens bogs and glades between the stands, in metres."""


def glade_noise(seed: int, x, y):
    """The low-frequency noise (−1..1) whose highest values are forest and lowest glades; the
    instanced trees and the far canopy (:func:`canopy_shell`) read the same field."""
    return ValueNoise(np.random.default_rng(seed + 1))(
        np.asarray(x, dtype=np.float64) / GLADE_WAVELENGTH_M, np.asarray(y, dtype=np.float64) / GLADE_WAVELENGTH_M
    )


def forest_scatter(
    half_extent_m,
    trees_per_hectare: float,
    mean_height_m: float,
    variants: int,
    seed: int,
    centre=(0.0, 0.0),
    clearing_m: float = 60.0,
    heading_deg: float = 0.0,
    patchiness: float = 0.35,
    keep=None,
    max_trees: int = 200_000,
) -> Scatter:
    """Poisson-disk trees thinned into natural stands, with a clearing in front of the camera.

    ``clearing_m``: no trees within that distance of the observer, and within 2× that distance
    in the ±35° wedge around ``heading_deg`` (the camera's view stays open). ``patchiness`` in
    [0, 1]: share of the ground left open as bogs and glades by a low-frequency noise mask.
    ``keep``: optional ``f(x, y) -> bool array`` (e.g. not in the lake, on the ground object).
    Heights: lognormal around ``mean_height_m`` (σ 0.25), as in an uneven-aged stand.
    """
    if not (1.0 <= mean_height_m <= 60.0):
        raise ValueError(f"tree height = {mean_height_m} m is outside the valid range 1..60")
    if not (0.0 <= patchiness <= 0.9):
        raise ValueError(f"patchiness = {patchiness} is outside the valid range 0..0.9")
    if not (0.0 <= clearing_m <= 10_000.0):
        raise ValueError(f"clearing = {clearing_m} m is outside the valid range 0..10000")
    if variants < 1:
        raise ValueError(f"tree variants = {variants} must be at least 1")
    rng = np.random.default_rng(seed)
    xy = poisson_disk(half_extent_m, spacing_for_density(trees_per_hectare), rng, centre)
    x, y = xy[:, 0], xy[:, 1]
    distance = np.hypot(x, y)
    bearing = np.degrees(np.arctan2(x, y)) - heading_deg
    off_axis = np.abs((bearing + 180.0) % 360.0 - 180.0)
    mask = (distance > clearing_m) & ~((distance < 2.0 * clearing_m) & (off_axis < 35.0))
    threshold = -math.inf
    if patchiness > 0.0:
        glades = glade_noise(seed, x, y)
        if len(glades):
            threshold = float(np.quantile(glades, patchiness))
            mask &= glades > threshold
    if keep is not None and mask.any():
        mask[mask] = np.asarray(keep(x[mask], y[mask]), dtype=bool)
    xy = xy[mask]
    if len(xy) > max_trees:
        raise ValueError(f"{len(xy):,} trees exceed the limit of {max_trees:,}: lower the density or the area")
    n = len(xy)
    return Scatter(
        xy=xy,
        height_m=mean_height_m * np.exp(rng.normal(0.0, 0.25, n)).clip(0.3, 2.5),
        variant=rng.integers(0, variants, n),
        turn_rad=rng.uniform(0.0, 2.0 * np.pi, n),
        glade_threshold=threshold,
    )


@dataclass
class CanopyShell:
    """The far forest's stand-in: a triangle mesh over the ground whose top is the stand's tree
    tops. Vertices (N, 3) in metres (world), faces (M, 3), per-face ``snow`` 0..1."""

    vertices: np.ndarray
    faces: np.ndarray
    snow: np.ndarray

    def face_normals(self) -> np.ndarray:
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


CANOPY_MAX_VERTICES: int = 400_000
"""The most vertices a far canopy gets; a denser forest's canopy is drawn at a wider spacing."""


def canopy_shell(
    inner_m: float,
    outer_m: float,
    relief: Relief,
    mean_height_m: float,
    spacing_m: float,
    seed: int,
    glade_threshold: float = -math.inf,
    lake: Lake | None = None,
    keep=None,
    snow_cover: float = 0.7,
) -> CanopyShell:
    """The forest from ``inner_m`` to ``outer_m`` as a photograph shows it there: an opaque canopy.

    Beyond a few hundred metres a tree spans a few pixels, and thousands of them against the sky
    leave each treeline pixel a random mix of tree and sky: grain that falls only slowly with
    samples. Seen from a tripod, a stand a few hundred metres deep is opaque below its tree tops
    (60 trees/ha with 3 m crowns: optical depth ≈ 0.006 m⁻² × 3 m × 300 m ≈ 5 at mid-height), so it
    is drawn as a surface: a polar grid at about the tree ``spacing_m`` over the ground
    (:func:`ground_height`), every other vertex (a checkerboard) raised to a tree top (lognormal
    around ``mean_height_m``, σ 0.25, as the instanced trees) and the others to 30-60 % of that
    height, split along the low diagonal, so every top is its own spike and the skyline is a
    serrated row of crowns. The canopy follows the stands of :func:`forest_scatter` (the same
    :func:`glade_noise` above ``glade_threshold``; ``keep(x, y)`` and the ``lake`` as the trees),
    rises from the ground over two spacings inside ``inner_m`` (under the last instanced trees: no
    gap) and falls over two spacings to ``outer_m``; faces wholly outside a stand are left out.
    Snow lies on up-facing faces as on the trees (:func:`conifers.conifer_mesh`), on a share
    ``snow_cover`` of them. Returns the mesh (metres, world frame).
    """
    if not (0.0 < inner_m < outer_m and math.isfinite(outer_m)):
        raise ValueError(f"canopy from {inner_m} m to {outer_m} m: need 0 < inner < outer")
    if not (1.0 <= mean_height_m <= 60.0):
        raise ValueError(f"tree height = {mean_height_m} m is outside the valid range 1..60")
    if not (spacing_m > 0.0 and math.isfinite(spacing_m)):
        raise ValueError(f"canopy spacing = {spacing_m} m must be a positive number")
    ramp = 2.0 * spacing_m
    start = max(inner_m - ramp, 0.5 * inner_m)
    # Widen the spacing if the grid would be too large (a very dense forest far out).
    area_cells = (outer_m - start) * 2.0 * math.pi * outer_m / spacing_m**2
    spacing = spacing_m * max(1.0, math.sqrt(area_cells / CANOPY_MAX_VERTICES))
    radii = np.arange(start, outer_m + 0.5 * spacing, spacing)
    segments = int(math.ceil(2.0 * math.pi * outer_m / spacing / 2.0)) * 2  # even: the checkerboard closes
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    rng = np.random.default_rng(seed + 3)
    # Jitter each vertex by up to a third of a cell so the crowns do not stand in visible rows.
    rr = radii[:, None] + rng.uniform(-1.0, 1.0, (len(radii), segments)) * spacing / 3.0
    aa = angles[None, :] + rng.uniform(-1.0, 1.0, (len(radii), segments)) * (spacing / 3.0) / rr
    x, y = (rr * np.cos(aa)).ravel(), (rr * np.sin(aa)).ravel()
    r = rr.ravel()
    stand = np.clip((r - start) / (inner_m - start), 0.0, 1.0) * np.clip((outer_m - r) / ramp, 0.0, 1.0)
    if math.isfinite(glade_threshold):
        # The trees stop where the noise crosses the threshold: the canopy fades over ±0.02 of it.
        stand = stand * np.clip((glade_noise(seed, x, y) - glade_threshold + 0.02) / 0.04, 0.0, 1.0)
    if lake is not None:
        stand = stand * np.clip(lake.inside(x, y) / 0.08, 0.0, 1.0)
    if keep is not None:
        stand = stand * np.asarray(keep(x, y), dtype=np.float64)
    ring, seg = np.meshgrid(np.arange(len(radii)), np.arange(segments), indexing="ij")
    top = ((ring + seg) % 2 == 0).ravel()
    crown = mean_height_m * np.exp(rng.normal(0.0, 0.25, len(r))).clip(0.3, 2.5)
    height = np.where(top, crown, crown * rng.uniform(0.3, 0.6, len(r))) * stand
    # Outside the stands the shell sinks a metre under the snow (no coincident surfaces).
    z = ground_height(x, y, relief, lake) + np.where(stand > 0.0, height - 0.2, -1.0)
    vertices = np.column_stack([x, y, z])
    index = np.arange(len(r)).reshape(len(radii), segments)
    nxt = np.roll(index, -1, axis=1)
    a, b, c, d = index[:-1], nxt[:-1], nxt[1:], index[1:]  # quad corners (ring i: a b, ring i+1: d c)
    # a and c are tops when (i + j) is even: split along b-d (the low diagonal), else along a-c.
    even = ((ring[:-1] + seg[:-1]) % 2 == 0)[..., None]
    first = np.where(even, np.stack([a, b, d], -1), np.stack([a, b, c], -1))
    second = np.where(even, np.stack([b, c, d], -1), np.stack([a, c, d], -1))
    faces = np.concatenate([first.reshape(-1, 3), second.reshape(-1, 3)])
    faces = faces[(stand[faces] > 0.0).any(axis=1)]
    shell = CanopyShell(vertices=vertices, faces=faces, snow=np.zeros(len(faces)))
    normals = shell.face_normals()
    down = normals[:, 2] < 0.0
    shell.faces[down] = shell.faces[down][:, [0, 2, 1]]
    nz = np.abs(normals[:, 2])
    t = np.clip((nz - 0.35) / 0.4, 0.0, 1.0)
    shell.snow[:] = t * t * (3.0 - 2.0 * t) * (rng.random(len(faces)) < snow_cover)
    return shell
