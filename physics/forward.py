# SPDX-License-Identifier: GPL-3.0-or-later
"""Forward mapping of the emission grids into a camera image: the seed's renderer (§4.1), noise-free.

The seed projects every emission point through a pinhole onto the image raster and accumulates
its light in the pixel it hits (§4.1, Fig. 13), converts the three lines to RGB (§4.2) and
composites the result between a background and a foreground mask (§5). Here the points are the
grids' trilinear field (what Cycles samples) on a lattice, and each lattice point's photons go
to the pixels as the exact box-filter integral of a small Gaussian (EWA splatting,
:cite:`Zwicker2001`), so a pixel holds its mean brightness over the pixel, without the sampling
noise of a ray tracer. Where a voxel images a pixel or more (:data:`SUBDIVIDE_FROM_PX`) the
lattice is that of spacing Δ/3 through the voxel centres (:data:`FOOTPRINT_SUBDIVISION`), on whose
cells the trilinear field is itself trilinear, so its points' Δ/3 tents rebuild the field exactly
and a Gaussian stands in only for those small tents: the splats then have the footprint of the
trilinear voxels that Cycles ray-marches, not just its second moments. Field-aligned voxels
(r times longer along the field) take the same lattice on the grids' own axes, where Cycles'
trilinear field lives: by default ⌈r⌉ points along the field and their centres across
(:data:`FRAMED_SUBDIVISION`), with ``subdivision = k`` k across and k⌈r⌉ along. Smaller voxels are
splatted at their centres (field-aligned ones with ⌈r⌉ points along the field):

    pixel mean column brightness [R] = 10⁻⁶ Ω_p⁻¹ Σ_points N_point / r²      (N photons s⁻¹, r cm)

(a point source of N photons s⁻¹ seen over a pixel of solid angle Ω_p is a radiance
N / (4π r² Ω_p) photons cm⁻² s⁻¹ sr⁻¹, and 4πI / 10⁶ is rayleighs, :cite:`Hunten1956`).

Cameras (:class:`LayerCamera`): Blender's perspective camera and Cycles' equisolid fisheye
(``r = 2 f sin(θ/2)``, the usual all-sky lens; equal-area, so every pixel of the circle subtends
``(pitch / f)²`` sr exactly). Orthographic and other panoramic cameras are refused with a
``ValueError`` naming the camera type (the add-on then renders the aurora with Cycles).

Colours (:func:`layer_rgb`): per-line rayleighs × 10⁴ (a column of 1 R is a path integral of
10⁴ photons cm⁻³ s⁻¹ · m) × :func:`physics.rgb.photon_radiance_factor` × the line's working-space
RGB × the photographic gain, i.e. exactly the weights of the add-on's Cycles emission material.
An optional per-line transmittance of the atmosphere as a function of the elevation of each
point's line of sight multiplies every point's photons before they are splatted.

Exposure blur (:func:`shutter_instants`): a moving aurora is imaged at instants across the shutter
and their images averaged, as Cycles' object motion blur averages its samples' times; the object's
transform between Cycles' motion steps is interpolated as Cycles interpolates it
(:func:`interpolate_motion`), and the instants are as many as the image motion needs: one, at the
middle of the exposure, when no lit voxel moves :data:`MOTION_STEP_PX` over the shutter (a real-time
frame of a drifting arc moves a tenth of that), else instants that far apart, at most
:data:`MOTION_SAMPLES_MAX`.

Work is split in chunks of lit voxels over worker processes (:func:`render_rayleigh`,
``workers``: the bake's own, :func:`physics.parallel.map_ordered`, kept alive between renders);
each chunk returns only the image rows it touched, the chunks are summed in their submission order
(the image does not depend on ``workers``), and at most ``2 × workers`` chunks are in flight,
which bounds the memory.

References
----------
-   :cite:`Baranoski2000` : Baranoski, G. V. G., Rokne, J. G., Shirley, P., Trondsen, T. S., &
    Bastos, R. (2000). Simulating the aurora borealis. Pacific Graphics 2000, §4-§5.
-   :cite:`Zwicker2001` : Zwicker, M., Pfister, H., van Baar, J., & Gross, M. (2001). EWA volume
    splatting. IEEE Visualization 2001, 29–36. doi:10.1109/VISUAL.2001.964490
-   :cite:`Hunten1956` : Hunten, D. M., Roach, F. E., & Chamberlain, J. W. (1956). A photometric
    unit for the airglow and aurora. J. Atmos. Terr. Phys. 8, 345–346.
-   Cycles ``kernel/camera/projection.h`` (``fisheye_equisolid_to_direction``): the equisolid
    mapping and its sensor fit, which :class:`LayerCamera` reproduces.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .voxels import BLOCK_SIZE, BLOCK_VOXELS, SparseGrids

__all__ = [
    "PROJECTIONS",
    "LayerCamera",
    "LayerCancelled",
    "image_motion_px",
    "interpolate_motion",
    "layer_rgb",
    "line_weights",
    "render_rayleigh",
    "shutter_instants",
    "total_flux",
]

PROJECTIONS: tuple[str, ...] = ("PERSPECTIVE", "FISHEYE_EQUISOLID")
"""Cameras the layer can image (Blender ``Camera.type = 'PERSP'``; ``'PANO'`` with
``panorama_type = 'FISHEYE_EQUISOLID'``)."""

_CM_PER_M: float = 100.0
_RAYLEIGH: float = 1.0e6
"""Photons cm⁻² s⁻¹ of column per rayleigh."""

_PATH_M_PER_RAYLEIGH: float = 1.0e4
"""A column of 1 R = 10⁶ photons cm⁻² s⁻¹ is a path integral of 10⁴ photons cm⁻³ s⁻¹ · m."""

SPLAT_SIGMAS: float = 4.0
"""Half-width of a splat's image footprint in standard deviations (its light beyond: < 1e-4)."""

VOXEL_BLUR: float = 0.42
"""σ of the Gaussian each voxel centre carries, in voxel edges, when the lattice is the voxels
themselves (the default): about the trilinear tent's own σ = Δ/√6 = 0.41 Δ, so the splatted field
has the trilinear field's second moment, while a lattice of such Gaussians still sums to a flat
field within 6 % (ripple 2 exp(−2π²σ²/Δ²) per axis, which lines of sight across many voxels average
out). ``bench/layer_speed.py`` records the layer's error against converged Cycles at several σ
(docs/performance.md); ``tests/blender/test_layer.py`` measures it at this σ (three presets,
perspective and fisheye; relative L2 ≤ 2 %)."""

LATTICE_BLUR: float = 0.6
"""σ of each lattice point's Gaussian, in lattice spacings, for a lattice finer than the voxels
(k > 1), where the points carry the tent-weighted field: a lattice of such Gaussians sums to a flat
field within 0.2 %."""

FOOTPRINT_SUBDIVISION: int = 3
"""Subdivision k of cubic grids whose voxels image at least :data:`SUBDIVIDE_FROM_PX` across: the
splatted points are the trilinear field on the lattice of spacing Δ/k through the voxel centres
(:func:`_subdivide`). The trilinear field is trilinear on every Δ/k sub-cell of such a lattice, so
the Δ/k tents of those points rebuild it exactly; each point carries a Gaussian of the Δ/k tent's
own σ (:data:`SUBDIVIDED_BLUR`), so the kernel whose shape the Gaussian only approximates is k
times smaller than the voxel's. ``bench/layer_speed.py`` (docs/performance.md) measured the default
aurora at 1.4 px per voxel (960×540) against converged Cycles, in one process: k = 1, 2, 3 gave
0.75, 0.25 and 0.06 % error in 1.4, 7.8 and 31 s, 20×, 14× and 22× Cycles' time at those errors;
at 0.7 px per voxel (480×270) 28.8×, 19.6× and 20.3×: k = 2 is neither the fast nor the exact
choice, so the layer takes k = 1 below a pixel and k = 3 from a pixel."""

FRAMED_SUBDIVISION: int = 1
"""Default subdivision k of grids with a frame (field-aligned voxels): their lattice carries the
field at ⌈r⌉ points along each voxel's long edge (exact tents along B) and the voxel centres across
(:data:`VOXEL_BLUR`), 4 points a voxel of r = 4 (the old tent-weighted lattice had 8). k = 3 (the
footprint lattice of :data:`FOOTPRINT_SUBDIVISION`, 36 points a voxel) is what ``subdivision = 3``
gives. On the product's camera-fitted bake at 480×270 (512 m × 4 along B, voxels 0.30-0.40 px
across), against converged Cycles: k = 1 0.21 % relative L2 in 6.2 s, k = 2 0.05 % in 49 s, k = 3
under the reference's own noise in 189 s (``bench/layer_speed.py --bake camera``,
bench/results/layer_speed_camera.json): k = 1 is well inside the layer's 2 % and 8× cheaper than
k = 2. Such voxels image under :data:`SUBDIVIDE_FROM_PX`, so Final splats them at k = 1 whatever
this says; it matters only where field-aligned voxels image a pixel or more."""

SUBDIVIDED_BLUR: float = 1.0 / math.sqrt(6.0)
"""σ of each subdivided lattice point's Gaussian, in lattice spacings: the tent's own σ, s/√6."""

SUBDIVIDE_FROM_PX: float = 1.0
"""A chunk of voxels is subdivided (:data:`FOOTPRINT_SUBDIVISION`) only when one of them images at
least this many pixels across (``scale`` × Δ); smaller voxels keep their centres and
:data:`VOXEL_BLUR`, whose shape error the pixel box then mostly hides. A lone voxel's image differs
from its exact box-filtered footprint by 7.1 %, 1.6 % and 0.6 % at 3.4, 0.83 and 0.42 px with the
voxel-centre Gaussian, 1.4 %, 0.4 % and 0.1 % at k = 2 (tests/physics/test_forward_subdivision.py);
the pixel comes from the two sizes ``bench/layer_speed.py`` measures (see FOOTPRINT_SUBDIVISION),
where the voxels image at 0.7 and 1.4 px: k = 1 measured best at the first, k = 3 at the second."""

DENSE_MERGE_CELLS: int = 1 << 22
"""Largest box of the subdivided lattice (points) merged by counting into a dense array; a chunk
whose box is larger is merged by sorting (the same points, in the same order)."""

CHUNK_POINTS: int = 1 << 18
"""Lattice points per chunk of work (a chunk's arrays stay under ~0.1 GB)."""

_VOXELS_PER_BATCH: int = 1 << 16


class LayerCancelled(Exception):
    """The layer render was cancelled through its ``cancel`` callable."""


def _unit(v: npt.ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(a))
    if not (math.isfinite(n) and n > 0.0):
        raise ValueError(f"{name} = {v!r} is not a finite non-zero vector")
    return a / n


@dataclass(frozen=True)
class LayerCamera:
    """A camera the layer images, in the world frame (metres; +X east, +Y north, +Z up).

    Parameters
    ----------
    width, height
        Image size in pixels (≥ 1). Row 0 is the top of the image.
    origin_m
        Projection centre (world, metres).
    forward, up
        Viewing direction and the image's up (``up`` is made perpendicular to ``forward``);
        Blender's camera looks along its local −Z with +Y up.
    projection
        One of :data:`PROJECTIONS`.
    sensor_width_mm
        Sensor extent across the image **width** in mm, after Blender's sensor fit (AUTO or
        HORIZONTAL with width ≥ height: ``sensor_width``; otherwise the fitted side's size
        scaled by the aspect); pixels are square, so the pixel pitch is this / ``width``.
    lens_mm
        Perspective focal length, mm.
    fisheye_lens_mm, fisheye_fov_rad
        Equisolid focal length (mm) and field of view (radians, (0, 2π]); points farther than
        half the field of view from ``forward`` are not imaged (black, as in Cycles).
    """

    width: int
    height: int
    origin_m: tuple = (0.0, 0.0, 0.0)
    forward: tuple = (0.0, 1.0, 0.0)
    up: tuple = (0.0, 0.0, 1.0)
    projection: str = "PERSPECTIVE"
    sensor_width_mm: float = 36.0
    lens_mm: float = 50.0
    fisheye_lens_mm: float = 10.5
    fisheye_fov_rad: float = math.pi
    _basis: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} = {value!r} is out of range; valid: an integer >= 1")
        if self.projection not in PROJECTIONS:
            raise ValueError(
                f"projection = {self.projection!r} is not supported by the aurora layer; "
                f"valid: {', '.join(PROJECTIONS)}"
            )
        names = ["sensor_width_mm", "lens_mm" if self.projection == "PERSPECTIVE" else "fisheye_lens_mm"]
        for name in names:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r} is out of range; valid range (0, inf) mm")
        if self.projection == "FISHEYE_EQUISOLID" and not (0.0 < self.fisheye_fov_rad <= 2.0 * math.pi):
            raise ValueError(f"fisheye_fov_rad = {self.fisheye_fov_rad!r} is out of range; valid range (0, 2π]")
        origin = np.asarray(self.origin_m, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(origin)):
            raise ValueError(f"origin_m = {self.origin_m!r} is not finite")
        f = _unit(self.forward, "forward")
        u = np.asarray(self.up, dtype=np.float64).reshape(3)
        u = u - f * (u @ f)
        if not np.linalg.norm(u) > 1e-9:
            raise ValueError("up must not be parallel to forward")
        u /= np.linalg.norm(u)
        object.__setattr__(self, "_basis", np.stack([np.cross(f, u), u, f]))  # rows: right, up, forward

    @property
    def pitch_mm(self) -> float:
        """Pixel pitch on the sensor, mm."""
        return self.sensor_width_mm / self.width

    @property
    def focal_mm(self) -> float:
        return self.lens_mm if self.projection == "PERSPECTIVE" else self.fisheye_lens_mm

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Continuous pixel coordinates of world points.

        Returns
        -------
        tuple
            ``(px, py, scale, visible)``: x from the image's left edge and y from its top edge in
            pixels; ``scale`` pixels per metre of a small displacement at the point, across the
            line of sight (the image's local magnification); ``visible`` where the point is
            imaged at all (in front of a perspective camera, inside a fisheye's field of view).
        """
        rel = np.asarray(points_m, dtype=np.float64) - np.asarray(self.origin_m, dtype=np.float64)
        # einsum, not ``@``: an (n, 3) × (3, 3) product goes to BLAS, whose threads spin against
        # the worker processes (and anything else on the machine) for no gain at this size.
        cam = np.einsum("nj,kj->nk", rel, self._basis)  # (n, 3): right, up, forward
        x, y, z = cam[:, 0], cam[:, 1], cam[:, 2]
        pitch, focal = self.pitch_mm, self.focal_mm
        if self.projection == "PERSPECTIVE":
            visible = z > 0.0
            zs = np.where(visible, z, 1.0)
            px = focal * x / zs / pitch + 0.5 * self.width
            py = 0.5 * self.height - focal * y / zs / pitch
            return px, py, focal / (zs * pitch), visible
        r = np.sqrt(x * x + y * y + z * z)
        rs = np.where(r > 0.0, r, 1.0)
        theta = np.arccos(np.clip(z / rs, -1.0, 1.0))
        visible = (r > 0.0) & (theta <= 0.5 * self.fisheye_fov_rad)
        radius = 2.0 * focal * np.sin(0.5 * theta) / pitch  # pixels from the image centre
        lateral = np.hypot(x, y)
        ls = np.where(lateral > 0.0, lateral, 1.0)
        cos_phi = np.where(lateral > 0.0, x / ls, 1.0)
        sin_phi = np.where(lateral > 0.0, y / ls, 0.0)
        px = 0.5 * self.width + radius * cos_phi
        py = 0.5 * self.height - radius * sin_phi
        # Equisolid magnification: f cos(θ/2) radially, f / cos(θ/2) tangentially; ``scale`` is
        # their geometric mean (the mapping is equal-area), splat_covariance gives the shape.
        return px, py, focal / (rs * pitch), visible

    def splat_covariance(
        self, px: np.ndarray, py: np.ndarray, sigma_px: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Image covariance (var x, var y, cov xy; pixels², x right, y down) of an isotropic 3D
        Gaussian imaged with ``sigma_px`` (its σ times :meth:`project`'s ``scale``) at (px, py).

        Perspective: (σ f / z)² (I + u uᵀ), u = the image point's offset from the centre over f,
        i.e. stretched by 1/cos θ along the radius at θ off axis (1.6× at the edge of a 14 mm
        frame) and correlated between x and y off both axes. Equisolid fisheye: magnifications
        f cos(θ/2) along the radius and f / cos(θ/2) across it (``scale`` is their geometric
        mean f / r), so the splat is squeezed radially and widened tangentially by cos(θ/2)^±1.
        """
        s2 = sigma_px * sigma_px
        dx, dy = px - 0.5 * self.width, py - 0.5 * self.height
        if self.projection == "PERSPECTIVE":
            k = self.pitch_mm / self.focal_mm
            ux, uy = dx * k, dy * k
            return s2 * (1.0 + ux * ux), s2 * (1.0 + uy * uy), s2 * ux * uy
        radius = np.hypot(dx, dy)
        half_theta = np.arcsin(np.clip(radius * self.pitch_mm / (2.0 * self.focal_mm), 0.0, 1.0))
        c2 = np.cos(half_theta) ** 2
        radial, tangential = s2 * c2, s2 / np.maximum(c2, 1e-12)
        rs = np.where(radius > 0.0, radius, 1.0)
        cx, cy = np.where(radius > 0.0, dx / rs, 1.0), np.where(radius > 0.0, dy / rs, 0.0)
        return (
            radial * cx * cx + tangential * cy * cy,
            radial * cy * cy + tangential * cx * cx,
            (radial - tangential) * cx * cy,
        )

    def pixel_solid_angle(self) -> np.ndarray:
        """Solid angle of every pixel in sr, shape (height, width)."""
        pitch, focal = self.pitch_mm, self.focal_mm
        if self.projection == "FISHEYE_EQUISOLID":
            return np.full((self.height, self.width), (pitch / focal) ** 2)  # equal-area: exact
        xc = (np.arange(self.width) + 0.5 - 0.5 * self.width) * pitch
        yc = (0.5 * self.height - np.arange(self.height) - 0.5) * pitch
        # pitch² f / (f² + x² + y²)^(3/2) at the pixel centre (pixels are small against f).
        return pitch**2 * focal / (focal**2 + xc[None, :] ** 2 + yc[:, None] ** 2) ** 1.5

    def elevation(self, points_m: np.ndarray) -> np.ndarray:
        """Elevation of each point's line of sight above the horizontal plane, radians."""
        rel = np.asarray(points_m, dtype=np.float64) - np.asarray(self.origin_m, dtype=np.float64)
        return np.arctan2(rel[:, 2], np.hypot(rel[:, 0], rel[:, 1]))


def _lattice(delta: float, lattice_m: float | None) -> tuple[float, np.ndarray, np.ndarray]:
    """(spacing, sub-point offsets (m, 3), tent weights (m,)) of the lattice that carries the field."""
    lattice = delta if lattice_m is None else float(lattice_m)
    if not (math.isfinite(lattice) and lattice > 0.0):
        raise ValueError(f"lattice_m = {lattice_m!r} is out of range; valid range (0, inf) m")
    k = max(1, math.ceil(delta / lattice - 1e-9))
    spacing = delta / k
    if k == 1:
        return spacing, np.zeros((1, 3)), np.ones(1)
    o = (np.arange(2 * k) + 0.5) * spacing - delta
    tent = 1.0 - np.abs(o) / delta
    sub = np.stack(np.meshgrid(o, o, o, indexing="ij"), -1).reshape(-1, 3)
    return spacing, sub, np.einsum("i,j,k->ijk", tent, tent, tent).reshape(-1)


def _subdivide(
    centres: np.ndarray,
    values: np.ndarray,
    delta: float,
    k: int | tuple[int, int, int],
    axes: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The trilinear field of voxels (centres m on a lattice of edge Δ, VER (n, lines)) on the
    lattice of spacing Δ/k through their centres: (points m (m, 3), field (m, lines)).

    Voxel v adds c_v Λ(o/k) to the point at its centre + o Δ/k for every o in (−k, k)³ (Λ the unit
    tent per axis); points that several voxels reach are merged, so a lattice point appears once per
    chunk, in increasing index order (first axis slowest). Σ field · (Δ/k)³ = Σ c_v Δ³ exactly.

    ``axes``: the world vectors of one voxel edge along each index axis (3×3, columns; default
    Δ times the world axes), for grids with a frame (field-aligned voxels, :attr:`SparseGrids.frame`
    × Δ): the lattice is then that of the grid's own axes, ``k`` may differ per axis (k_a points per
    edge a) and the field is trilinear in the grid's index coordinates, as Cycles samples it.
    """
    n_lines = values.shape[1]
    if centres.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros((0, n_lines))
    origin = centres[0]
    ks = np.broadcast_to(np.asarray(k, dtype=np.int64), (3,))
    axes_m = np.eye(3) * delta if axes is None else np.asarray(axes, dtype=np.float64)
    index = np.rint(np.linalg.solve(axes_m, (centres - origin).T).T).astype(np.int64) * ks
    o = [np.arange(-(ka - 1), ka) for ka in ks]
    tents = [1.0 - np.abs(oa) / ka for oa, ka in zip(o, ks)]
    lo = index.min(axis=0) - (ks - 1)
    span = index.max(axis=0) + (ks - 1) - lo + 1
    strides = np.array([span[1] * span[2], span[2], 1], dtype=np.int64)
    offsets = np.stack(np.meshgrid(*o, indexing="ij"), -1).reshape(-1, 3) @ strides
    weights = np.einsum("i,j,k->ijk", *tents).reshape(-1)
    keys = ((index - lo) @ strides)[:, None] + offsets[None, :]  # (n, (2k - 1)³)
    flat = keys.reshape(-1)
    cells = int(np.prod(span))
    if cells <= DENSE_MERGE_CELLS:
        at = np.flatnonzero(np.bincount(flat, minlength=cells))
        field = np.stack(
            [
                np.bincount(flat, (values[:, line, None] * weights).reshape(-1), minlength=cells)[at]
                for line in range(n_lines)
            ],
            axis=-1,
        )
    else:
        order = np.argsort(flat, kind="stable")
        sorted_keys = flat[order]
        starts = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])
        at = sorted_keys[starts]
        contrib = (values[:, None, :] * weights[None, :, None]).reshape(-1, n_lines)[order]
        field = np.add.reduceat(contrib, starts, axis=0)
    fine = np.stack([at // strides[0], (at // strides[1]) % span[1], at % span[2]], axis=-1) + lo
    return origin + (fine / ks) @ axes_m.T, field


def _frame_of(grids: SparseGrids | tuple) -> np.ndarray | None:
    """The frame (3×3) of field-aligned grids: SparseGrids' own, or a voxel list's read with it
    (:func:`physics.vdb.read_lit` with ``framed=True``: its fourth item); None for cubic voxels."""
    if isinstance(grids, SparseGrids):
        return grids.frame if grids.has_frame else None
    return None if len(grids) < 4 or grids[3] is None else np.asarray(grids[3], dtype=np.float64)


def _framed_voxel(grids: SparseGrids | tuple, frame: np.ndarray) -> tuple[np.ndarray, float]:
    """(edges m (3,), volume cm³) of a field-aligned voxel: Δ |F e_a| and |det F| Δ³ (SparseGrids'
    own values, a voxel list's computed alike)."""
    if isinstance(grids, SparseGrids):
        return grids.edges_m, grids.voxel_volume_cm3
    delta = float(grids[0])
    return np.linalg.norm(frame, axis=0) * delta, (delta * _CM_PER_M) ** 3 * abs(float(np.linalg.det(frame)))


def _frame_lattice(
    grids: SparseGrids | tuple, frame: np.ndarray, lattice_m: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]:
    """The tent-weighted lattice of an explicit ``lattice_m`` for grids of edge Δ with a frame
    ``frame`` (voxels of edges Δ |F e_a| along the frame's axes): per axis k_a = ⌈edge_a / lattice⌉ points per voxel
    edge, offset by half a spacing (None: the shortest edge). Returns (world spacing per axis (3,),
    world sub-point offsets (m, 3), tent weights (m,), cell volume in cm³, whether any axis keeps its
    voxel centres only (k = 1))."""
    edges, voxel_cm3 = _framed_voxel(grids, frame)
    delta = grids.voxel_size_m if isinstance(grids, SparseGrids) else float(grids[0])
    lattice = float(edges.min()) if lattice_m is None else float(lattice_m)
    if not (math.isfinite(lattice) and lattice > 0.0):
        raise ValueError(f"lattice_m = {lattice_m!r} is out of range; valid range (0, inf) m")
    ks = [max(1, math.ceil(e / lattice - 1e-9)) for e in edges]
    offsets, tents = [], []
    for k in ks:  # in the grid's own units (index × Δ), tents of half-width Δ
        if k == 1:
            offsets.append(np.zeros(1))
            tents.append(np.ones(1))
        else:
            o = (np.arange(2 * k) + 0.5) * (delta / k) - delta
            offsets.append(o)
            tents.append(1.0 - np.abs(o) / delta)
    sub = np.stack(np.meshgrid(*offsets, indexing="ij"), -1).reshape(-1, 3) @ frame.T
    weights = np.einsum("i,j,k->ijk", *tents).reshape(-1)
    cell_cm3 = voxel_cm3 / float(np.prod(ks))
    return edges / np.asarray(ks, dtype=np.float64), sub, weights, cell_cm3, min(ks) == 1


def _lit_voxels(grids: SparseGrids | tuple) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield (centres m (n, 3), VER (n, n_lines)) of the non-zero voxels, a batch at a time.

    ``grids``: :class:`~physics.voxels.SparseGrids`, or :func:`physics.vdb.read_lit`'s
    ``(voxel edge, centres, VER)`` (or ``(…, frame)``).
    """
    if isinstance(grids, tuple):
        centres_all, values_all = grids[1], grids[2]
        for a in range(0, centres_all.shape[0], _VOXELS_PER_BATCH):
            yield centres_all[a : a + _VOXELS_PER_BATCH], values_all[a : a + _VOXELS_PER_BATCH].astype(np.float64)
        return
    offsets = np.stack(np.meshgrid(*(np.arange(BLOCK_SIZE),) * 3, indexing="ij"), -1).reshape(-1, 3)
    # The pool read a group of blocks at a time (a Python step per block cost seconds at 10⁵
    # blocks), in the batches the block-by-block walk made: a batch ends at the block where it
    # reaches _VOXELS_PER_BATCH lit voxels (the chunks, hence the sums' order, stay the same).
    n_blocks, n_lines = grids.n_blocks, grids.n_lines
    if n_blocks == 0:
        return
    origins, slots = grids.block_origins(), grids.slots
    pool = grids.pool.reshape(-1, BLOCK_VOXELS)
    scale = 1.0 / grids.voxel_volume_cm3

    def scaled(a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        """VER of blocks a..b, (blocks, lines, voxels) float32 as blocks() gives it, and where lit."""
        ver = np.ascontiguousarray(pool[slots[a:b]] * scale, dtype=np.float32)
        lit = ver[:, 0] != 0
        for line in range(1, n_lines):  # not any(axis=1): a reduction over 3 values is slow
            lit |= ver[:, line] != 0
        return ver, lit

    centres: list[np.ndarray] = []
    values: list[np.ndarray] = []
    n = 0
    for a in range(0, n_blocks, _BLOCKS_AT_A_TIME):
        b = min(n_blocks, a + _BLOCKS_AT_A_TIME)
        ver, lit = scaled(a, b)
        counts = np.count_nonzero(lit, axis=1)
        if not counts.any():
            continue
        group_centres = grids.voxel_centre_m((origins[a:b, None, :] + offsets[None, :, :])[lit])  # block by block
        group_values = np.stack([ver[:, line][lit] for line in range(n_lines)], axis=-1).astype(np.float64)
        taken = 0
        for count, end in zip(counts.tolist(), np.cumsum(counts).tolist()):
            n += count
            if n >= _VOXELS_PER_BATCH:
                yield (
                    np.concatenate([*centres, group_centres[taken:end]]),
                    np.concatenate([*values, group_values[taken:end]]),
                )
                centres, values, n, taken = [], [], 0, end
        if taken < group_centres.shape[0]:
            centres.append(group_centres[taken:])
            values.append(group_values[taken:])
    if n:
        yield np.concatenate(centres), np.concatenate(values)


_BLOCKS_AT_A_TIME: int = 256
"""Blocks read from the pool at once by :func:`_lit_voxels` (256 × 3 lines × 512 voxels: 1.6 MB)."""


def _grid_shape(grids: SparseGrids | tuple) -> tuple[float, int, int]:
    """(voxel edge m, lines, lit voxels) of SparseGrids or a :func:`physics.vdb.read_lit` tuple."""
    if isinstance(grids, tuple):
        voxel, centres, values = grids[:3]
        return float(voxel), int(values.shape[1]), int(centres.shape[0])
    return grids.voxel_size_m, grids.n_lines, grids.active_voxel_count()


@dataclass(frozen=True)
class _Task:
    """One chunk of work: plain arrays, picklable for worker processes."""

    camera: LayerCamera
    centres: np.ndarray
    values: np.ndarray
    sub: np.ndarray
    sub_w: np.ndarray
    cell_cm3: float
    blur_m: float
    world_from_grid: np.ndarray | None
    transmittance: tuple[np.ndarray, np.ndarray] | None
    voxel_m: float = 0.0
    """The voxels' edge (their shortest edge with a frame), m: what :data:`SUBDIVIDE_FROM_PX` measures."""
    subdivision: tuple[int, int, int] = (1, 1, 1)
    """k_a > 1 on some axis: the chunk's voxels are splatted as their field on the lattice of k_a
    points per voxel edge (:func:`_subdivide`; ``sub`` is then the one zero offset)."""
    axes: np.ndarray | None = None
    """World vectors of a voxel edge along each index axis (3×3, columns) for grids with a frame."""
    coarse: tuple[tuple[int, int, int], float, float] | None = None
    """(subdivision, σ m, cell cm³) of a chunk whose voxels all image smaller than
    :data:`SUBDIVIDE_FROM_PX` (None: the chunk is splatted as it is, whatever its size)."""
    point: tuple[float, float, float] | None = None
    """(long edge / short edge × :data:`SUBDIVIDE_FROM_PX` / ``centres_below_px``, σ m, voxel cm³)
    of field-aligned voxels (``render_rayleigh``'s ``centres_below_px``): a chunk whose voxels' long
    edge images under ``centres_below_px`` is splatted at the voxel centres, each a Gaussian of that
    σ, instead of ⌈r⌉ points along the edge (None: always the lattice or :attr:`coarse`)."""

    def payload(self) -> tuple:
        """The task as plain values (a worker process imports this package under its own name)."""
        cam = self.camera
        camera = {f.name: getattr(cam, f.name) for f in dataclasses.fields(cam) if f.init}
        return (
            camera,
            self.centres,
            self.values,
            self.sub,
            self.sub_w,
            self.cell_cm3,
            self.blur_m,
            self.world_from_grid,
            self.transmittance,
            self.voxel_m,
            self.subdivision,
            self.axes,
            self.coarse,
            self.point,
        )


def run_payload(payload: tuple) -> tuple[int, np.ndarray]:
    """:func:`_run_task` of a :meth:`_Task.payload` (what a worker process runs)."""
    camera, *rest = payload
    return _run_task(_Task(LayerCamera(**camera), *rest))


def _run_task(task: _Task) -> tuple[int, np.ndarray]:
    """Splat one chunk; returns (first row, photons cm⁻² s⁻¹ of the rows it touched (rows, W, lines))."""
    cam = task.camera
    n_lines = task.values.shape[1]
    centres, values = task.centres, task.values
    ks, blur_m, cell_cm3 = task.subdivision, task.blur_m, task.cell_cm3
    if task.coarse is not None or task.point is not None:
        size_px = _voxel_px(task)
        if task.coarse is not None and size_px < SUBDIVIDE_FROM_PX:
            ks, blur_m, cell_cm3 = task.coarse
        if task.point is not None and size_px * task.point[0] < SUBDIVIDE_FROM_PX:
            ks, blur_m, cell_cm3 = (1, 1, 1), task.point[1], task.point[2]
    if max(ks) > 1:
        centres, values = _subdivide(centres, values, task.voxel_m, ks, task.axes)
    points = (centres[:, None, :] + task.sub[None, :, :]).reshape(-1, 3)
    photons = (values[:, None, :] * task.sub_w[None, :, None]).reshape(-1, n_lines) * cell_cm3
    if task.world_from_grid is not None:
        m = task.world_from_grid
        points = np.einsum("nj,kj->nk", points, m[:3, :3]) + m[:3, 3]  # not BLAS: see project
        photons = photons * abs(float(np.linalg.det(m[:3, :3])))
    if task.transmittance is not None:
        grid_deg, table = task.transmittance
        elevation = np.degrees(cam.elevation(points))
        photons = photons * np.stack([np.interp(elevation, grid_deg, table[:, i]) for i in range(n_lines)], -1)
    return _splat(cam, points, photons, blur_m)


def _voxel_px(task: _Task) -> float:
    """Largest image size (pixels) of a chunk's voxels that the camera images, 0 if none."""
    centres, voxel = task.centres, task.voxel_m
    if task.world_from_grid is not None:
        m = task.world_from_grid
        centres = np.einsum("nj,kj->nk", centres, m[:3, :3]) + m[:3, 3]
        voxel *= abs(float(np.linalg.det(m[:3, :3]))) ** (1.0 / 3.0)
    _, _, scale, visible = task.camera.project(centres)
    return float(np.max(scale[visible], initial=0.0)) * voxel


CORRELATED_PROJECTIONS: tuple[str, ...] = ("FISHEYE_EQUISOLID",)
"""Projections whose splats carry the x-y correlation of their image covariance
(:meth:`LayerCamera.splat_covariance`). The fisheye's splats are squeezed along the radius and
widened across it by cos(θ/2)^±1 (2× in aspect at the horizon of a 180° lens), along directions
that are diagonal almost everywhere. A perspective camera's correlation (u_x u_y off both axes)
changes the default scene's 960×540 layer by 0.04 % relative L2 at twice the splat's cost, so it
keeps the marginals there."""

SPLAT_BATCH: int = 4096
"""Points whose pixel weights are formed at once: a batch's (points × rows × columns) arrays stay
in the processor's cache (a few MB), which a whole chunk's do not."""


def _splat(cam: LayerCamera, points: np.ndarray, photons: np.ndarray, blur_m: float) -> tuple[int, np.ndarray]:
    """Each point's photons / r² (cm⁻²), spread as a projected Gaussian of σ = blur_m, per pixel."""
    width, height, n_lines = cam.width, cam.height, photons.shape[1]
    px, py, scale, visible = cam.project(points)
    var_x, var_y, cov_xy = cam.splat_covariance(px, py, blur_m * scale)
    sig_x, sig_y = np.sqrt(var_x), np.sqrt(var_y)
    # Points whose splat misses the image altogether are dropped before the pixel loops.
    reach_x, reach_y = SPLAT_SIGMAS * sig_x + 1.0, SPLAT_SIGMAS * sig_y + 1.0
    keep = visible & (px > -reach_x) & (px < width + reach_x) & (py > -reach_y) & (py < height + reach_y)
    if not keep.all():
        points, photons, px, py = points[keep], photons[keep], px[keep], py[keep]
        sig_x, sig_y, var_x, var_y, cov_xy = sig_x[keep], sig_y[keep], var_x[keep], var_y[keep], cov_xy[keep]
    if px.size == 0:
        return 0, np.zeros((0, width, n_lines))
    # A correlated splat is the marginal Gaussian in y times, within each pixel row, x's
    # distribution there: x | y is normal with mean px + slope (y - py) and variance
    # var_x - cov² / var_y; over the row it is a mixture, matched in mean and variance from y's
    # mean and variance within the row. A perspective camera's splats keep their two marginals
    # only (CORRELATED_PROJECTIONS).
    correlated = cam.projection in CORRELATED_PROJECTIONS
    rel: np.ndarray = points - np.asarray(cam.origin_m, dtype=np.float64)
    weight = photons / (np.einsum("nj,nj->n", rel, rel) * _CM_PER_M**2)[:, None]
    # Each point covers the pixels from floor(p - 4σ) to floor(p + 4σ) on each axis, mx × my of
    # them (the two differ off a perspective camera's axis, where the splat is stretched).
    x0 = np.floor(px - SPLAT_SIGMAS * sig_x).astype(np.int64)
    y0 = np.floor(py - SPLAT_SIGMAS * sig_y).astype(np.int64)
    mx = np.floor(px + SPLAT_SIGMAS * sig_x).astype(np.int64) - x0 + 1
    my = np.floor(py + SPLAT_SIGMAS * sig_y).astype(np.int64) - y0 + 1
    row0 = max(0, int(np.min(y0)))
    row1 = min(height, int(np.max(y0 + my)))
    band = max(row1 - row0, 0)
    if band == 0:
        return 0, np.zeros((0, width, n_lines))
    size = band * width
    if not correlated:
        return row0, _splat_separable(px, py, sig_x, sig_y, weight, x0, y0, mx, my, width, row0, row1)
    slope = cov_xy / var_y
    var_x_given_y = np.maximum(var_x - cov_xy * slope, 1e-6 * var_x)
    out = np.zeros((n_lines, size))
    # Points with the same window shape are splatted together, SPLAT_BATCH at a time.
    order = np.argsort(mx * (int(np.max(my)) + 1) + my, kind="stable")
    shape_x, shape_y = mx[order], my[order]
    cuts = np.flatnonzero((np.diff(shape_x) != 0) | (np.diff(shape_y) != 0)) + 1
    for first, last in zip([0, *cuts.tolist()], [*cuts.tolist(), order.size]):
        edges_x, edges_y = np.arange(int(shape_x[first]) + 1), np.arange(int(shape_y[first]) + 1)
        for a in range(first, last, SPLAT_BATCH):
            sel = order[a : min(last, a + SPLAT_BATCH)]
            ix = x0[sel, None] + edges_x  # pixel edges (n, mx + 1): a pixel's weight is a CDF difference
            iy = y0[sel, None] + edges_y
            cy = _phi((iy - py[sel, None]) / sig_y[sel, None])
            wy = np.diff(cy, axis=1)
            row_mean, row_var = _row_moments(iy, py[sel, None], sig_y[sel, None], cy, wy)
            b = slope[sel, None]
            centre_x = px[sel, None] + b * (row_mean - py[sel, None])  # (n, my)
            sd_x = np.sqrt(var_x_given_y[sel, None] + b * b * row_var)
            wx = np.diff(_phi((ix[:, None, :] - centre_x[:, :, None]) / sd_x[:, :, None]), axis=2)
            cols, rows = ix[:, :-1], iy[:, :-1]
            wx[np.broadcast_to(((cols < 0) | (cols >= width))[:, None, :], wx.shape)] = 0.0  # off the image: lost
            wy[(rows < row0) | (rows >= row1)] = 0.0
            flat = (
                (np.clip(rows, row0, row1 - 1) - row0)[:, :, None] * width + np.clip(cols, 0, width - 1)[:, None, :]
            ).reshape(-1)
            for line in range(n_lines):
                contrib = (wy * weight[sel, line, None])[:, :, None] * wx
                out[line] += np.bincount(flat, contrib.reshape(-1), minlength=size)
    return row0, out.T.reshape(band, width, n_lines)


def _splat_separable(
    px: np.ndarray,
    py: np.ndarray,
    sig_x: np.ndarray,
    sig_y: np.ndarray,
    weight: np.ndarray,
    x0: np.ndarray,
    y0: np.ndarray,
    mx: np.ndarray,
    my: np.ndarray,
    width: int,
    row0: int,
    row1: int,
) -> np.ndarray:
    """Separable splats (x and y independent) into rows row0..row1: (rows, width, lines).

    Each point's window is mx × my pixels from (x0, y0) (its Gaussian to :data:`SPLAT_SIGMAS` σ);
    pixels off the image lose their light. The band is accumulated column by column, so that a
    batch of points that lie close together in x adds to a short stretch of it.
    """
    n_lines = weight.shape[1]
    band = row1 - row0
    out = np.zeros((n_lines, width * band))  # column-major: index col * band + (row - row0)
    # Points with the same window shape are splatted together, SPLAT_BATCH at a time.
    cls = mx * (int(np.max(my)) + 1) + my
    order = np.argsort(cls, kind="stable")
    cuts = np.flatnonzero(np.diff(cls[order])) + 1
    for first, last in zip([0, *cuts.tolist()], [*cuts.tolist(), order.size]):
        group = order[first:last]
        wmx, wmy = int(mx[group[0]]), int(my[group[0]])
        edges_x, edges_y = np.arange(wmx + 1), np.arange(wmy + 1)
        for a in range(0, group.size, SPLAT_BATCH):
            sel = group[a : a + SPLAT_BATCH]
            ix = x0[sel, None] + edges_x  # pixel edges (n, mx + 1): a pixel's weight is a CDF difference
            iy = y0[sel, None] + edges_y
            wx = np.diff(_phi((ix - px[sel, None]) / sig_x[sel, None]), axis=1)
            wy = np.diff(_phi((iy - py[sel, None]) / sig_y[sel, None]), axis=1)
            cols, rows = ix[:, :-1], iy[:, :-1] - row0
            if np.min(cols) < 0 or np.max(cols) >= width or np.min(rows) < 0 or np.max(rows) >= band:
                wx *= (cols >= 0) & (cols < width)  # off the image: lost
                wy *= (rows >= 0) & (rows < band)
                cols, rows = np.clip(cols, 0, width - 1), np.clip(rows, 0, band - 1)
            flat = ((cols * band)[:, None, :] + rows[:, :, None]).reshape(-1)
            lo = int(np.min(flat))
            flat -= lo
            span = int(np.max(flat)) + 1
            kernel = wy[:, :, None] * wx[:, None, :]
            for line in range(n_lines):
                out[line, lo : lo + span] += np.bincount(
                    flat, (kernel * weight[sel, line, None, None]).reshape(-1), minlength=span
                )
    return out.reshape(n_lines, width, band).transpose(2, 1, 0)


def _row_moments(
    edges: np.ndarray, centre: np.ndarray, sigma: np.ndarray, cdf: np.ndarray, share: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance of a normal(centre, sigma) restricted to each pixel row [edge j, edge j+1)
    (the truncated normal's moments), given its CDF at the edges and each row's share; rows holding
    almost none of it (< 1e-6) get their centre and a uniform row's variance 1/12."""
    a = (edges - centre) / sigma  # (n, m + 1) standardised edges
    pdf = np.exp(-0.5 * a * a) * (1.0 / math.sqrt(2.0 * math.pi))
    lo, hi = a[:, :-1], a[:, 1:]
    tiny = share < 1e-6  # below the CDF's own error (1.5e-7) the moments would be noise
    z = np.where(tiny, 1.0, share)
    d1 = (pdf[:, :-1] - pdf[:, 1:]) / z
    d2 = (lo * pdf[:, :-1] - hi * pdf[:, 1:]) / z
    mean = np.where(tiny, edges[:, :-1] + 0.5, centre + sigma * d1)
    var = np.where(tiny, 1.0 / 12.0, np.maximum(sigma * sigma * (1.0 + d2 - d1 * d1), 0.0))
    return mean, var


def _phi(x: np.ndarray) -> np.ndarray:
    """Standard normal CDF (Abramowitz & Stegun 7.1.26 erf, |error| < 1.5e-7), vectorised."""
    z = np.abs(x) / math.sqrt(2.0)
    t = 1.0 / (1.0 + 0.3275911 * z)
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
    erf = 1.0 - poly * np.exp(-z * z)
    return 0.5 * (1.0 + np.sign(x) * erf)


def _tasks(
    grids: SparseGrids | tuple,
    camera: LayerCamera,
    lattice_m: float | None,
    blur_m: float | None,
    world_from_grid: npt.ArrayLike | None,
    transmittance: tuple[npt.ArrayLike, npt.ArrayLike] | None,
    subdivision: int | None = None,
    centres_below_px: float | None = None,
) -> tuple[int, Iterator[_Task]]:
    delta, n_lines, n_lit = _grid_shape(grids)
    if centres_below_px is not None and not (math.isfinite(centres_below_px) and centres_below_px > 0.0):
        raise ValueError(
            f"centres_below_px = {centres_below_px!r} is out of range; valid range (0, inf) pixels, or None"
        )
    frame = _frame_of(grids)
    framed = frame is not None
    if subdivision is not None:
        if isinstance(subdivision, bool) or int(subdivision) != subdivision or subdivision < 1:
            raise ValueError(f"subdivision = {subdivision!r} is out of range; valid: an integer >= 1")
        if subdivision > 1 and lattice_m is not None:
            raise ValueError(
                "subdivision > 1 is for grids without lattice_m (an explicit lattice_m takes the tent-weighted lattice)"
            )
    fine: tuple[int, int, int] = (1, 1, 1)
    axes, voxel_m, coarse = None, delta, None
    point: tuple[float, float, float] | None = None
    if lattice_m is not None and frame is not None:  # field-aligned, tent-weighted
        spacings, sub, sub_w, cell_cm3, centred = _frame_lattice(grids, frame, lattice_m)
        spacing = float(spacings.max())
        default_blur = (VOXEL_BLUR if centred else LATTICE_BLUR) * spacing
    elif lattice_m is not None:
        spacing, sub, sub_w = _lattice(delta, lattice_m)
        cell_cm3 = (spacing * _CM_PER_M) ** 3
        default_blur = (VOXEL_BLUR if sub.shape[0] == 1 else LATTICE_BLUR) * spacing
    else:
        # The field on the lattice of k_a points per voxel edge through the voxel centres (the
        # footprint-exact splat): k points per edge of a cubic voxel; a field-aligned voxel, r times
        # longer along the field, gets k ⌈r⌉ along it, so the lattice's cells are about cubes of the
        # cross-field edge / k and one isotropic σ fits their tents.
        m = (FRAMED_SUBDIVISION if framed else FOOTPRINT_SUBDIVISION) if subdivision is None else int(subdivision)
        if frame is not None:
            edges, voxel_cm3 = _framed_voxel(grids, frame)
            axes, voxel_m = frame * delta, float(edges.min())
        else:
            edges, voxel_cm3 = np.full(3, delta), (delta * _CM_PER_M) ** 3
            if m > 1 and isinstance(grids, tuple) and not _on_world_lattice(grids[1], delta):
                m = 1  # a file whose voxels are not along the world axes: its voxel centres
        per_edge = tuple(max(1, math.ceil(e / voxel_m - 1e-9)) for e in edges)
        fine = (m * per_edge[0], m * per_edge[1], m * per_edge[2])
        sub, sub_w = np.zeros((1, 3)), np.ones(1)
        spacing = float(np.max(edges / np.asarray(fine)))
        cell_cm3 = voxel_cm3 / float(np.prod(fine))
        default_blur = (SUBDIVIDED_BLUR if m > 1 else VOXEL_BLUR) * spacing
        if m > 1 and blur_m is None:
            # With the default σ, chunks of voxels too small in the image for their shape to show
            # keep their centres across (SUBDIVIDE_FROM_PX); an explicit σ is that of every point.
            coarse_spacing = float(np.max(edges / np.asarray(per_edge)))
            coarse = (per_edge, VOXEL_BLUR * coarse_spacing, voxel_cm3 / float(np.prod(per_edge)))
        if centres_below_px is not None and max(per_edge) > 1 and blur_m is None:
            # The centre carries each voxel, with the σ of its tents' mean variance (Σ e² / 18)^½.
            point = (
                float(edges.max() / voxel_m) * SUBDIVIDE_FROM_PX / centres_below_px,
                float(np.sqrt(np.sum(edges**2) / 18.0)),
                voxel_cm3,
            )
    if blur_m is None:
        blur = default_blur
    else:
        blur = float(blur_m)
    if not (math.isfinite(blur) and blur > 0.0):
        raise ValueError(f"blur_m = {blur_m!r} is out of range; valid range (0, inf) m")
    matrix = None
    if world_from_grid is not None:
        matrix = np.asarray(world_from_grid, dtype=np.float64).reshape(4, 4)
        if not np.all(np.isfinite(matrix)) or abs(np.linalg.det(matrix[:3, :3])) < 1e-12:
            raise ValueError("world_from_grid must be a finite, invertible 4×4 affine matrix")
        if np.allclose(matrix, np.eye(4)):
            matrix = None
    if coarse is not None and isinstance(grids, tuple):
        # A voxel list whose voxels all image under SUBDIVIDE_FROM_PX is splatted at its centres
        # throughout, in chunks of voxel-centre size (each chunk would decide the same).
        probe = _Task(camera, grids[1], grids[2][:0], sub, sub_w, cell_cm3, blur, matrix, None, voxel_m, fine)
        if _voxel_px(probe) < SUBDIVIDE_FROM_PX:
            (fine, blur, cell_cm3), coarse = coarse, None
    table = None
    if transmittance is not None:
        grid_deg = np.asarray(transmittance[0], dtype=np.float64).reshape(-1)
        values = np.asarray(transmittance[1], dtype=np.float64).reshape(grid_deg.size, n_lines)
        if (
            grid_deg.size < 2
            or np.any(np.diff(grid_deg) <= 0)
            or not np.all(np.isfinite(values))
            or np.any(values < 0)
            or np.any(values > 1)
        ):
            raise ValueError(
                "transmittance must be (elevations in degrees, increasing; values (n, n_lines) within 0..1)"
            )
        table = (grid_deg, values)
    # A subdivided voxel becomes about Π k_a points, twice that on a thin sheet's boundary.
    per_chunk = max(1, CHUNK_POINTS // (sub.shape[0] if max(fine) == 1 else 2 * math.prod(fine)))
    n_tasks = max(1, math.ceil(n_lit / per_chunk))

    def generate() -> Iterator[_Task]:
        for centres, values in _lit_voxels(grids):
            for a in range(0, centres.shape[0], per_chunk):
                yield _Task(
                    camera,
                    centres[a : a + per_chunk],
                    values[a : a + per_chunk],
                    sub,
                    sub_w,
                    cell_cm3,
                    blur,
                    matrix,
                    table,
                    voxel_m,
                    fine,
                    axes,
                    coarse,
                    point,
                )

    return n_tasks, generate()


def _on_world_lattice(centres: np.ndarray, delta: float) -> bool:
    """Whether voxel centres (m) lie on one lattice of edge Δ along the world axes."""
    if centres.shape[0] == 0:
        return True
    rel = (centres - centres[0]) / delta
    return bool(np.max(np.abs(rel - np.rint(rel))) < 1e-6)


def render_rayleigh(
    grids: SparseGrids | tuple,
    camera: LayerCamera,
    *,
    lattice_m: float | None = None,
    subdivision: int | None = None,
    blur_m: float | None = None,
    world_from_grid: npt.ArrayLike | None = None,
    transmittance: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    centres_below_px: float | None = None,
    workers: int = 1,
    progress: Callable[[float, str], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> np.ndarray:
    r"""Box-filtered image of each line's brightness, shape (height, width, n_lines), rayleighs.

    Parameters
    ----------
    grids
        Emission grids (VER in photons cm⁻³ s⁻¹ per line): :class:`~physics.voxels.SparseGrids`
        (e.g. from :func:`physics.bake.bake_grids`), or the lit voxels of a bake file,
        :func:`physics.vdb.read_lit`.
    camera
        The camera (:class:`LayerCamera`).
    lattice_m
        Spacing of a tent-weighted lattice carrying the trilinear field, metres (the measuring
        benches' lattice, :func:`physics.lineofsight.splat_image_rayleigh`); default none: the
        ``subdivision`` lattice. A finer lattice (Δ/k, offset by half a spacing) carries the tent
        weights at k³·8 points per voxel. Grids with a frame (field-aligned voxels, longer along
        one axis) get ⌈edge / lattice⌉ points per edge on each axis.
    subdivision
        k ≥ 1 without ``lattice_m``: the splatted points are the trilinear field on the lattice of
        spacing Δ/k through the voxel centres (:func:`_subdivide`), each a Gaussian of
        σ = :data:`SUBDIVIDED_BLUR` · Δ/k; default :data:`FOOTPRINT_SUBDIVISION`. k = 1 is the voxel
        centres with :data:`VOXEL_BLUR`. Grids with a frame get k points per edge across the field
        and k ⌈r⌉ along it (r: the long edge in short edges), along their own axes. A voxel list
        (:func:`physics.vdb.read_lit`) whose centres are not on a lattice along the world axes is
        splatted at its centres (k = 1).
    blur_m
        σ of each lattice point's Gaussian, metres; default :data:`SUBDIVIDED_BLUR` spacings on the
        subdivided lattice, :data:`VOXEL_BLUR` voxel edges on the voxel lattice,
        :data:`LATTICE_BLUR` spacings on a finer ``lattice_m``.
    world_from_grid
        Optional 4×4 affine transform of the grids into the world (the volume object's matrix).
    transmittance
        Optional ``(elevation_deg (n,), T (n, n_lines))``: the atmosphere's transmittance per
        line against the elevation of the line of sight, linearly interpolated.
    centres_below_px
        Optional, pixels, for field-aligned grids with the default σ: voxels whose long edge images
        under this many pixels are splatted at their centres, each a Gaussian of its tents' mean
        σ, instead of ⌈r⌉ points along the field (r times fewer points; every line's photons and
        each voxel's centroid kept, its elongation not: a cluster of such voxels at half a pixel
        along B measured 4 % relative L2 against 0.1 % with the points along,
        tests/physics/test_forward_subdivision.py). For an image that only lights a scene (the
        environment image, :mod:`physics.envmap`); default None, the points along B everywhere.
    workers
        Worker processes (1: this process): the bake's workers (:mod:`physics.parallel`), started
        once and kept between renders. Physics is pure numpy, so workers run under Blender's
        Python as under plain Python.
    progress, cancel
        ``progress(fraction, message)`` after every chunk; ``cancel() -> bool`` polled after
        every chunk, raising :class:`LayerCancelled` when true.

    Notes
    -----
    A pixel's mean brightness is :math:`10^{-6}\,\Omega_p^{-1}\int_{\mathrm{cone}} \epsilon\,dV /
    r^2`; the grids' trilinear field :math:`\sum_v c_v \Lambda(x - x_v)` (Λ the unit tent on every
    axis) is evaluated on a lattice of spacing :math:`s = \Delta/k`, :math:`k = \lceil\Delta /
    \mathrm{lattice\_m}\rceil`: the points :math:`x_v + o`, :math:`o \in \{(j + \tfrac12)s -
    \Delta\}^3` carry :math:`c_v\Lambda(o)` (the 8 voxels whose tents cover a lattice point add
    up to the field there); for k = 1 the voxel centres carry :math:`c_v` (a Gaussian of the
    tent's width then stands in for the tent). The default ``subdivision`` lattice
    :math:`x_v + j\Delta/k` holds the field itself, :math:`f(y) = \sum_v c_v \Lambda(y - x_v)`:
    the field is trilinear on each of its cells, so the Δ/k tents of its points rebuild it
    exactly, and each point's Gaussian has the Δ/k tent's σ. Each point's photons
    :math:`\epsilon s^3` are spread over the pixels as an isotropic 3D Gaussian of σ = ``blur_m``
    imaged by the camera (:meth:`LayerCamera.splat_covariance`: stretched along the radius off a
    perspective camera's axis); its share of each pixel box is a product of
    two normal-CDF differences, so the result is the box-filtered image of the field blurred by
    that Gaussian. Points behind a perspective camera or outside a fisheye's field are left out.
    """
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers = {workers!r} is out of range; valid: an integer >= 1")
    n_tasks, tasks = _tasks(
        grids, camera, lattice_m, blur_m, world_from_grid, transmittance, subdivision, centres_below_px
    )
    out = np.zeros((camera.height, camera.width, _grid_shape(grids)[1]))

    def report(done: int) -> None:
        if progress is not None:
            progress(min(done / n_tasks, 1.0), f"aurora layer: {done}/{n_tasks} chunks")

    def check_cancel() -> None:
        if cancel is not None and cancel():
            raise LayerCancelled("aurora layer cancelled")

    def accumulate(result: tuple[int, np.ndarray]) -> None:
        row0, band = result
        out[row0 : row0 + band.shape[0]] += band

    report(0)
    check_cancel()
    from . import parallel

    workers = 1 if n_tasks == 1 else int(workers)  # one chunk: starting workers cannot pay
    payloads = tasks if workers == 1 else (task.payload() for task in tasks)
    function = "forward:_run_task" if workers == 1 else "forward:run_payload"
    for done, result in enumerate(
        parallel.map_ordered(function, payloads, workers=workers, check_cancel=check_cancel), start=1
    ):
        accumulate(result)
        report(done)
    check_cancel()
    omega = camera.pixel_solid_angle()
    return out / (omega[:, :, None] * _RAYLEIGH)


# -- exposure (motion) blur ----------------------------------------------------------------------

MOTION_STEP_PX: float = 0.25
"""Most image motion (pixels) of any lit voxel between successive shutter instants the layer averages
(:func:`shutter_instants`); a shutter over which no lit voxel moves more than this is imaged at its
middle instant alone. The error against the continuous smear grows about as the square of the
spacing s (each instant stands for a stretch s long, whose own blur it lacks): one instant, against
32, measured 1.2 % relative L2 for motion of ¼ px and 3.2 % for ½ px on a cloud of voxels 7×
smaller than a pixel (detail at the pixel scale, the worst case), 0.10 % and 0.32 % on voxels of a
pixel; two instants over ½ px (s = ¼ px) 0.78 % and 0.08 % (tests/physics/test_forward_motion.py).
So a quarter of a pixel, not half: one instant then costs at most about 1 %."""

MOTION_SAMPLES_MAX: int = 16
"""Most shutter instants per frame (each costs a frame's splat, so 16 of them cost 16 frames): a
shutter over which a voxel moves more than 4 px (16 × :data:`MOTION_STEP_PX`) is averaged over 16
instants spaced more than a quarter pixel apart (the time-lapse default's 8 s exposure of an arc
drifting 2.5 km/s: 15 px at 480×270, instants 0.94 px apart)."""

MOTION_PROBE_VOXELS: int = 4096
"""Lit voxels (every n-th of them) whose image paths measure the motion (:func:`image_motion_px`)."""


def _rotation_quaternion(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method: the largest term first)."""
    trace = float(np.trace(r))
    diagonal = np.diag(r)
    if trace >= float(diagonal.max()):
        w = 0.5 * math.sqrt(max(1.0 + trace, 0.0))
        q = np.array([w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)])
    else:
        i = int(np.argmax(diagonal))
        j, k = (i + 1) % 3, (i + 2) % 3
        v = 0.5 * math.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 0.0))
        q = np.empty(4)
        q[0] = (r[k, j] - r[j, k]) / (4 * v)
        q[1 + i] = v
        q[1 + j] = (r[j, i] + r[i, j]) / (4 * v)
        q[1 + k] = (r[k, i] + r[i, k]) / (4 * v)
    return q / np.linalg.norm(q)


def _quaternion_rotation(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _decompose(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(translation, rotation quaternion, stretch) with linear part = rotation × stretch: Cycles'
    ``transform_decompose`` (the polar decomposition; a mirror keeps −R, so the rotation is proper)."""
    linear = matrix[:3, :3]
    u, _, vt = np.linalg.svd(linear)
    rotation = u @ vt  # the orthogonal polar factor, which Cycles' iteration converges to
    if np.linalg.det(rotation) < 0.0:
        rotation = -rotation
    return matrix[:3, 3].copy(), _rotation_quaternion(rotation), rotation.T @ linear


def _motion_steps(steps: Iterable[npt.ArrayLike]) -> list[np.ndarray]:
    out = [np.asarray(m, dtype=np.float64).reshape(4, 4) for m in steps]
    if not out:
        raise ValueError("motion steps: at least one 4×4 world matrix is needed")
    for m in out:
        if not np.all(np.isfinite(m)) or abs(np.linalg.det(m[:3, :3])) < 1e-12:
            raise ValueError("motion steps must be finite, invertible 4×4 affine matrices")
    return out


def interpolate_motion(steps: Iterable[npt.ArrayLike], time: float) -> np.ndarray:
    """World matrix at ``time`` (0 the shutter's opening, 1 its closing) between motion steps.

    ``steps``: the object's world matrices at equally spaced instants from the opening to the
    closing, as Cycles samples them for object motion blur (``2^steps + 1`` of them, ``steps`` the
    object's Cycles *Motion Steps*: 3 by default). Between two steps the matrix is interpolated as
    Cycles does (``transform_motion_array_interpolate``): translation and stretch linearly, the
    rotation by slerp, its quaternions' signs matched along the steps; so the layer's object is
    where Cycles draws it at every instant, not only at the steps.
    """
    mats = _motion_steps(steps)
    if not (math.isfinite(time) and 0.0 <= time <= 1.0):
        raise ValueError(f"time = {time!r} is out of range; valid range [0, 1] (the shutter)")
    if len(mats) == 1:
        return mats[0].copy()
    parts = [_decompose(m) for m in mats]
    for i in range(1, len(parts)):  # the shortest way round: q and −q are the same rotation
        if float(parts[i][1] @ parts[i - 1][1]) < 0.0:
            parts[i] = (parts[i][0], -parts[i][1], parts[i][2])
    last = len(mats) - 1
    step = min(int(time * last), last - 1)
    f = time * last - step
    (ta, qa, sa), (tb, qb, sb) = parts[step], parts[step + 1]
    cos = float(np.clip(qa @ qb, -1.0, 1.0))
    if cos > 0.9995:  # nearly equal: Cycles' normalised lerp
        q = (1.0 - f) * qa + f * qb
    else:
        angle = math.acos(cos)
        q = (math.sin((1.0 - f) * angle) * qa + math.sin(f * angle) * qb) / math.sin(angle)
    out = np.eye(4)
    out[:3, :3] = _quaternion_rotation(q) @ ((1.0 - f) * sa + f * sb)
    out[:3, 3] = (1.0 - f) * ta + f * tb
    return out


def _probe_centres(grids: SparseGrids | tuple, count: int) -> np.ndarray:
    """Every n-th lit voxel centre (grid metres), about ``count`` of them."""
    stride = max(1, _grid_shape(grids)[2] // max(1, count))
    if isinstance(grids, tuple):
        return np.asarray(grids[1], dtype=np.float64)[::stride]
    picked = [centres[::stride] for centres, _ in _lit_voxels(grids)]
    return np.concatenate(picked) if picked else np.zeros((0, 3))


def image_motion_px(
    grids: SparseGrids | tuple, camera: LayerCamera, steps: Iterable[npt.ArrayLike], *, probe: int | None = None
) -> float:
    """The longest image path (pixels) of a lit voxel over the shutter: :data:`MOTION_PROBE_VOXELS`
    of them (every n-th) carried through :func:`interpolate_motion` at four instants per step and
    projected by ``camera``, counting the voxels in front of the camera throughout and inside the
    image at some instant (0 when none is)."""
    mats = _motion_steps(steps)
    centres = _probe_centres(grids, MOTION_PROBE_VOXELS if probe is None else int(probe))
    if len(mats) == 1 or centres.shape[0] == 0:
        return 0.0
    path = np.zeros(centres.shape[0])
    ahead = np.ones(centres.shape[0], dtype=bool)
    seen = np.zeros(centres.shape[0], dtype=bool)
    previous = None
    for t in np.linspace(0.0, 1.0, 4 * (len(mats) - 1) + 1):
        m = interpolate_motion(mats, float(t))
        px, py, _, visible = camera.project(np.einsum("nj,kj->nk", centres, m[:3, :3]) + m[:3, 3])
        ahead &= visible
        seen |= visible & (px >= 0.0) & (px <= camera.width) & (py >= 0.0) & (py <= camera.height)
        if previous is not None:
            path += np.hypot(px - previous[0], py - previous[1])
        previous = px, py
    return float(np.max(path[ahead & seen], initial=0.0))


def shutter_instants(
    grids: SparseGrids | tuple, camera: LayerCamera, steps: Iterable[npt.ArrayLike]
) -> list[np.ndarray]:
    """World matrices at the instants whose images the layer averages for the exposure's motion blur.

    One matrix (no motion, or a single step) is returned as it is. Otherwise the lit voxels' image
    motion d (:func:`image_motion_px`) sets the count: d ≤ :data:`MOTION_STEP_PX` takes the
    shutter's middle instant alone (every voxel is then within d/2 of where it is at any instant of
    the exposure), more takes n = ⌈d / MOTION_STEP_PX⌉ instants (at most
    :data:`MOTION_SAMPLES_MAX`) at the middles of n equal parts of the shutter, so successive ones
    are at most that far apart in the image. ``steps`` as in :func:`interpolate_motion`.
    """
    mats = _motion_steps(steps)
    if all(np.array_equal(m, mats[0]) for m in mats[1:]):
        return [mats[0]]
    moved = image_motion_px(grids, camera, mats)
    n = 1 if moved <= MOTION_STEP_PX else min(MOTION_SAMPLES_MAX, math.ceil(moved / MOTION_STEP_PX))
    return [interpolate_motion(mats, (k + 0.5) / n) for k in range(n)]


def line_weights(line_rgb: np.ndarray, lines_angstrom: Iterable[float], exposure_gain: float) -> np.ndarray:
    """(n_lines, 3) weights turning per-line rayleighs into working-space RGB, as the Cycles material does.

    ``line_rgb[i]`` is :func:`physics.rgb.line_rgb` of line i (cd m⁻² per W m⁻² sr⁻¹ as RGB); the
    weight is 10⁴ (m of path per R) × :func:`physics.rgb.photon_radiance_factor` × that × gain.
    """
    from .rgb import photon_radiance_factor

    colours = np.asarray(line_rgb, dtype=np.float64).reshape(-1, 3)
    factors = np.array([photon_radiance_factor(int(line)) for line in lines_angstrom])
    if colours.shape[0] != factors.size:
        raise ValueError(f"line_rgb has {colours.shape[0]} rows for {factors.size} lines")
    if not (math.isfinite(exposure_gain) and exposure_gain >= 0):
        raise ValueError(f"exposure_gain = {exposure_gain!r} is out of range; valid range [0, inf)")
    return _PATH_M_PER_RAYLEIGH * factors[:, None] * colours * float(exposure_gain)


def layer_rgb(rayleigh: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Linear working-space RGB (height, width, 3) of a per-line rayleigh image and :func:`line_weights`."""
    return np.einsum("hwl,lc->hwc", np.asarray(rayleigh, dtype=np.float64), np.asarray(weights, dtype=np.float64))


def total_flux(image: np.ndarray, camera: LayerCamera) -> np.ndarray:
    """Σ pixel value × pixel solid angle per channel: the image's flux, independent of resolution."""
    omega = camera.pixel_solid_angle()
    return np.einsum("hwc,hw->c", np.asarray(image, dtype=np.float64), omega)
