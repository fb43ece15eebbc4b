# SPDX-License-Identifier: GPL-3.0-or-later
"""Block-sparse voxel grids: emission points → volume emission rate per line.

Seed §4.1 forward-maps emission points onto the image plane; the 3D equivalent deposits
each point's photons into a voxel grid per line, which :mod:`physics.vdb` writes as
OpenVDB grids. Memory grows with the *active blocks* (8³ voxels each, as OpenVDB's leaf
nodes), never with the bounding box, so a 1000 km curtain 100 m thick costs what its
light occupies.

-   :class:`SparseGrids` : accumulate chunks of points with :meth:`SparseGrids.add`, read
    back the volume emission rate (VER) in photons cm⁻³ s⁻¹ per block or as a dense box.

Voxel-centre convention
-----------------------
Voxel :math:`(i, j, k)` has its **centre** at world :math:`(i, j, k)\\,\\Delta` metres and
covers :math:`[(i-\\tfrac12)\\Delta, (i+\\tfrac12)\\Delta)` on each axis, where
:math:`\\Delta` is the voxel size. This is OpenVDB's convention (integer index
coordinates are voxel centres), so the grid transform is a pure scale by :math:`\\Delta`
with no offset (:func:`physics.vdb.write_grids`).

Deposit
-------
``"trilinear"`` (cloud-in-cell, the default) splits a point's photons among the 8 voxels
whose centres surround it, with weights that sum to one: it conserves photons exactly,
moves the grid's centroid nowhere, and cuts the per-voxel sampling noise of a given
number of points to about 0.3 of the variance of ``"nearest"`` (:cite:`HockneyEastwood1988`
§5-3), at 8× the accumulation work. ``"nearest"`` puts all of a point's photons in the
voxel containing it.

References
----------
-   :cite:`HockneyEastwood1988` : Hockney, R. W., & Eastwood, J. W. (1988). Computer
    Simulation Using Particles. CRC Press. doi:10.1201/9780367806934 (charge assignment:
    NGP and CIC).
-   :cite:`Museth2013` : Museth, K. (2013). VDB: High-resolution sparse volumes with
    dynamic topology. ACM TOG 32(3), 27. doi:10.1145/2487228.2487235 (8³ leaf nodes).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

__all__ = ["SparseGrids", "BLOCK_SIZE", "DEPOSIT_METHODS"]

BLOCK_LOG2: int = 3
"""log₂ of the block edge in voxels."""

BLOCK_SIZE: int = 1 << BLOCK_LOG2
"""Block edge in voxels (8, OpenVDB's leaf node size, :cite:`Museth2013`)."""

_BLOCK_VOXELS: int = BLOCK_SIZE**3
_COORD_BITS: int = 21
"""Bits per axis of a packed block key (3 × 21 = 63 bits of an int64)."""
_INDEX_OFFSET: int = 1 << (_COORD_BITS + BLOCK_LOG2 - 1)
"""Added to voxel indices so they are non-negative: indices span ±2²³ voxels per axis."""
_INDEX_LIMIT: int = 1 << (_COORD_BITS + BLOCK_LOG2)

DEPOSIT_METHODS: tuple[str, ...] = ("trilinear", "nearest")
"""Valid values of ``SparseGrids(deposit=...)``."""

_CM_PER_M: float = 100.0


class SparseGrids:
    """Per-line sparse voxel grids accumulating photons from emission points.

    Parameters
    ----------
    voxel_size_m
        Voxel edge :math:`\\Delta` in metres, finite and > 0.
    n_lines
        Number of lines (the last axis of ``photons_per_s`` in :meth:`add`), ≥ 1.
    deposit
        ``"trilinear"`` (default) or ``"nearest"``; see the module notes.
    dtype
        Storage type of the accumulated photons s⁻¹, ``numpy.float32`` (default; the VDB
        files are float32) or ``numpy.float64``.

    Notes
    -----
    Storage is a pool of blocks, shape (capacity, n_lines, 8, 8, 8) flattened per block in
    x, y, z order (C order, x slowest), with a sorted table of packed block keys. New
    capacity comes from ``numpy.zeros`` (untouched pages cost no resident memory). Indices
    span ±2²³ voxels per axis (±8 390 km at 1 m voxels); points outside raise
    ``ValueError``. Accumulation is sequential (``numpy.add.at``), hence deterministic.

    Examples
    --------
    >>> g = SparseGrids(100.0)
    >>> g.add(np.array([[0.0, 0.0, 100e3]]), np.array([[1.0, 2.0, 3.0]]))
    >>> g.total_photons().tolist()
    [1.0, 2.0, 3.0]
    >>> g.active_voxel_count()
    1
    """

    def __init__(
        self,
        voxel_size_m: float,
        n_lines: int = 3,
        *,
        deposit: str = "trilinear",
        dtype: type = np.float32,
    ) -> None:
        voxel_size_m = float(voxel_size_m)
        if not (np.isfinite(voxel_size_m) and voxel_size_m > 0.0):
            raise ValueError(f"voxel_size_m = {voxel_size_m!r} is invalid: it must be a finite length > 0 m")
        if int(n_lines) != n_lines or n_lines < 1:
            raise ValueError(f"n_lines = {n_lines!r} is invalid: it must be an integer >= 1")
        if deposit not in DEPOSIT_METHODS:
            raise ValueError(f'deposit = "{deposit}" is invalid, it must be one of {DEPOSIT_METHODS}')
        if np.dtype(dtype) not in (np.dtype(np.float32), np.dtype(np.float64)):
            raise ValueError(f"dtype = {dtype!r} is invalid: it must be float32 or float64")
        self.voxel_size_m: float = voxel_size_m
        self.n_lines: int = int(n_lines)
        self.deposit: str = deposit
        self.dtype = np.dtype(dtype)
        self._inv = 1.0 / voxel_size_m
        self._keys = np.empty(0, dtype=np.int64)  # sorted packed block keys
        self._slots = np.empty(0, dtype=np.int64)  # pool slot of each key
        self._data = np.zeros((0, self.n_lines, _BLOCK_VOXELS), dtype=self.dtype)
        self._n_blocks = 0
        self._n_points = 0
        self._input_photons = np.zeros(self.n_lines, dtype=np.float64)

    # ------------------------------------------------------------------ accumulation

    def add(self, position_m: np.ndarray, photons_per_s: np.ndarray) -> None:
        """Deposit emission points into the grids.

        Parameters
        ----------
        position_m
            World positions in metres, shape (N, 3) (+X east, +Y north, +Z up).
        photons_per_s
            Photon emission rate of each point per line, shape (N, n_lines), finite and ≥ 0
            (e.g. :func:`physics.emission.line_photon_rates`).

        Raises
        ------
        ValueError
            On shape mismatch, non-finite positions (of points that carry light), negative
            or non-finite photon rates, or positions beyond the index range of this voxel
            size. Nothing is deposited then.
        """
        pos = np.asarray(position_m, dtype=np.float64)
        ph = np.asarray(photons_per_s, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ValueError(f"position_m must have shape (N, 3), got {pos.shape}")
        if ph.shape != (pos.shape[0], self.n_lines):
            raise ValueError(f"photons_per_s must have shape ({pos.shape[0]}, {self.n_lines}), got {ph.shape}")
        if pos.shape[0] == 0:
            return
        totals = ph.sum(axis=0)
        # (ph >= 0) is False for NaN and negatives; an inf makes its line's total inf.
        if not ((ph >= 0.0).all() and np.isfinite(totals).all()):
            raise ValueError("photons_per_s must be finite and >= 0 for every point")
        n_in = pos.shape[0]
        lit = ph.dot(np.ones(self.n_lines)) > 0.0
        if not lit.all():
            pos, ph = pos[lit], ph[lit]
            if pos.shape[0] == 0:
                self._n_points += n_in
                return

        if self.deposit == "nearest":
            idx = self._indices(pos, 0.5, 0)
            if not self._deposit_box(idx, None, ph):
                self._deposit(idx, ph)
        else:
            u = pos * self._inv
            u += _INDEX_OFFSET
            self._check_range(u, 1)
            i0 = u.astype(np.int64)  # floor: u > 0
            f = u - i0
            g = 1.0 - f
            idx0 = (i0[:, 0], i0[:, 1], i0[:, 2])
            if self._deposit_box(idx0, (f, g), ph):
                self._n_points += n_in
                self._input_photons += totals
                return
            for corner in range(8):
                a, b, c = (corner >> 2) & 1, (corner >> 1) & 1, corner & 1
                w = (f[:, 0] if a else g[:, 0]) * (f[:, 1] if b else g[:, 1])
                w *= f[:, 2] if c else g[:, 2]
                idx = tuple(i0[:, k] + d if d else i0[:, k] for k, d in enumerate((a, b, c)))
                self._deposit(idx, ph * w[:, None])
        self._n_points += n_in
        self._input_photons += totals

    def _indices(self, pos: np.ndarray, shift: float, margin: int) -> tuple[np.ndarray, ...]:
        """Offset integer voxel indices per axis: floor(pos / Δ + shift) + offset."""
        out = []
        for k in range(3):
            u = pos[:, k] * self._inv
            u += _INDEX_OFFSET + shift
            self._check_range(u, margin)
            out.append(u.astype(np.int64))
        return tuple(out)

    def _check_range(self, u: np.ndarray, margin: int) -> None:
        # Written so NaN fails too (comparisons with NaN are False).
        if not (u.min() >= 0.0 and u.max() < _INDEX_LIMIT - margin):
            half = (_INDEX_OFFSET - 1) * self.voxel_size_m
            if not np.isfinite(u).all():
                raise ValueError("position_m has non-finite values at points that carry light")
            raise ValueError(
                f"positions reach beyond ±{half:.4g} m, the index range at voxel_size_m = "
                f"{self.voxel_size_m:g} m; use a larger voxel size"
            )

    def _deposit_box(self, idx: tuple[np.ndarray, ...], frac: tuple[np.ndarray, np.ndarray] | None,
                     weights: np.ndarray) -> bool:
        """Accumulate a spatially compact chunk in a local dense box, then merge its blocks.

        ``idx`` are offset voxel indices (the base corner for trilinear, with ``frac`` =
        (f, 1 - f) of shape (N, 3)); returns False, doing nothing, when the chunk's
        block-aligned bounding box is too large for this to pay (> 2 voxels per deposit).
        """
        n = weights.shape[0]
        extra = 0 if frac is None else 1
        lo = [int(a.min()) & ~(BLOCK_SIZE - 1) for a in idx]
        hi = [((int(a.max()) + extra) | (BLOCK_SIZE - 1)) + 1 for a in idx]
        dims = [h - l for h, l in zip(hi, lo)]
        volume = dims[0] * dims[1] * dims[2]
        n_dep = n * (8 if frac is not None else 1)
        if volume > max(2 * n_dep, 1 << 15) or volume > (1 << 27):
            return False
        sy, sx = dims[2], dims[1] * dims[2]
        flat = (idx[0] - lo[0]) * sx
        flat += (idx[1] - lo[1]) * sy
        flat += idx[2] - lo[2]
        nb = [d // BLOCK_SIZE for d in dims]
        boxes = np.empty((self.n_lines, nb[0] * nb[1] * nb[2], _BLOCK_VOXELS), dtype=np.float64)
        if frac is None:
            corner_w = None
        else:
            # Corner-major (8, N) layout keeps every product a long contiguous loop.
            f, g = frac
            offs = np.array([((c >> 2) & 1) * sx + ((c >> 1) & 1) * sy + (c & 1) for c in range(8)])
            flat = (flat[None, :] + offs[:, None]).reshape(-1)
            corner_w = np.empty((8, n))
            for c in range(8):
                np.multiply(f[:, 0] if c & 4 else g[:, 0], f[:, 1] if c & 2 else g[:, 1], out=corner_w[c])
                corner_w[c] *= f[:, 2] if c & 1 else g[:, 2]
            scratch = np.empty((8, n))
        for line in range(self.n_lines):
            w = weights[:, line]
            if corner_w is not None:
                np.multiply(corner_w, w[None, :], out=scratch)
                w = scratch.reshape(-1)
            acc = np.bincount(flat, weights=w, minlength=volume)
            acc = acc.reshape(nb[0], BLOCK_SIZE, nb[1], BLOCK_SIZE, nb[2], BLOCK_SIZE)
            boxes[line] = acc.transpose(0, 2, 4, 1, 3, 5).reshape(-1, _BLOCK_VOXELS)
        lit = np.flatnonzero(boxes.any(axis=(0, 2)))
        if lit.size == 0:
            return True
        bx, rem = np.divmod(lit, nb[1] * nb[2])
        by, bz = np.divmod(rem, nb[2])
        key = ((bx + (lo[0] >> BLOCK_LOG2)) << (2 * _COORD_BITS))
        key |= (by + (lo[1] >> BLOCK_LOG2)) << _COORD_BITS
        key |= bz + (lo[2] >> BLOCK_LOG2)
        slot_u, u_of = self._slots_for(key)
        slots = slot_u[u_of]  # keys are unique: one slot per lit block
        self._data[slots] += boxes[:, lit].transpose(1, 0, 2).astype(self.dtype, copy=False)
        return True

    def _deposit(self, idx: tuple[np.ndarray, ...], weights: np.ndarray) -> None:
        """Add ``weights`` (N, n_lines) at offset voxel indices ``idx`` (3 arrays of int64)."""
        ix, iy, iz = idx
        key = (ix >> BLOCK_LOG2) << (2 * _COORD_BITS)
        key |= (iy >> BLOCK_LOG2) << _COORD_BITS
        key |= iz >> BLOCK_LOG2
        m = BLOCK_SIZE - 1
        local = (ix & m) << (2 * BLOCK_LOG2)
        local |= (iy & m) << BLOCK_LOG2
        local |= iz & m
        slot_u, u_of_point = self._slots_for(key)
        n_u = slot_u.shape[0]
        if n_u * _BLOCK_VOXELS <= 2 * key.shape[0]:
            # Dense enough: histogram into the chunk's own compact blocks (bincount is
            # cache-friendly), then add each touched block once (slot_u is unique).
            flat = u_of_point * _BLOCK_VOXELS + local
            size = n_u * _BLOCK_VOXELS
            for line in range(self.n_lines):
                acc = np.bincount(flat, weights=weights[:, line], minlength=size)
                self._data[slot_u, line] += acc.reshape(n_u, _BLOCK_VOXELS).astype(self.dtype, copy=False)
        else:
            # Sparse chunk: scatter straight into the pool.
            flat = slot_u[u_of_point] * (self.n_lines * _BLOCK_VOXELS) + local
            pool = self._data.reshape(-1)
            for line in range(self.n_lines):
                if line:
                    flat += _BLOCK_VOXELS
                np.add.at(pool, flat, weights[:, line].astype(self.dtype, copy=False))

    def _slots_for(self, key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unique pool slots of the keys' blocks and, per key, its index in that list.

        Allocates blocks for new keys.
        """
        # Points arrive beam by beam, so neighbours share blocks: collapse runs of equal
        # keys before the (sorting) unique, which then sees far fewer keys.
        change = np.empty(key.shape[0], dtype=bool)
        change[0] = True
        np.not_equal(key[1:], key[:-1], out=change[1:])
        run_keys = key[change]
        uniq, inv = np.unique(run_keys, return_inverse=True)
        n_old = self._keys.shape[0]
        pos = np.searchsorted(self._keys, uniq)
        found = pos < n_old
        found[found] = self._keys[pos[found]] == uniq[found]
        slot_u = np.empty(uniq.shape[0], dtype=np.int64)
        slot_u[found] = self._slots[pos[found]]
        new = ~found
        n_new = int(new.sum())
        if n_new:
            new_slots = np.arange(self._n_blocks, self._n_blocks + n_new, dtype=np.int64)
            slot_u[new] = new_slots
            self._reserve(self._n_blocks + n_new)
            self._keys = np.insert(self._keys, pos[new], uniq[new])
            self._slots = np.insert(self._slots, pos[new], new_slots)
            self._n_blocks += n_new
        run_id = np.cumsum(change) - 1
        return slot_u, inv.reshape(-1)[run_id]

    def _reserve(self, n_blocks: int) -> None:
        cap = self._data.shape[0]
        if n_blocks <= cap:
            return
        new_cap = max(n_blocks, 2 * cap, 64)
        data = np.zeros((new_cap, self.n_lines, _BLOCK_VOXELS), dtype=self.dtype)
        data[: self._n_blocks] = self._data[: self._n_blocks]
        self._data = data

    # ------------------------------------------------------------------ read-out

    @property
    def voxel_volume_cm3(self) -> float:
        """Voxel volume :math:`\\Delta^3` in cm³."""
        return (self.voxel_size_m * _CM_PER_M) ** 3

    @property
    def n_blocks(self) -> int:
        """Number of allocated 8³ blocks."""
        return self._n_blocks

    @property
    def n_points(self) -> int:
        """Number of points passed to :meth:`add` (dark points included)."""
        return self._n_points

    @property
    def nbytes(self) -> int:
        """Bytes held by the block pool and key tables (allocated capacity)."""
        return int(self._data.nbytes + self._keys.nbytes + self._slots.nbytes)

    @property
    def input_photons(self) -> np.ndarray:
        """Sum of all photons s⁻¹ passed to :meth:`add`, per line, float64 (shape (n_lines,))."""
        return self._input_photons.copy()

    def total_photons(self) -> np.ndarray:
        """Photons s⁻¹ held by the grids per line, shape (n_lines,) float64.

        Equals Σ VER × voxel volume; matches :attr:`input_photons` up to float32 rounding.
        """
        return self._data[: self._n_blocks].sum(axis=(0, 2), dtype=np.float64)

    def active_voxel_count(self, line: int | None = None) -> int:
        """Number of voxels with non-zero emission, for one line or for any line (``None``)."""
        d = self._data[: self._n_blocks]
        if line is None:
            return int(np.count_nonzero(d.any(axis=1)))
        return int(np.count_nonzero(d[:, line]))

    def _unoffset(self, keys: np.ndarray) -> np.ndarray:
        mask = (1 << _COORD_BITS) - 1
        b = np.stack([(keys >> (2 * _COORD_BITS)) & mask, (keys >> _COORD_BITS) & mask, keys & mask], axis=-1)
        return (b << BLOCK_LOG2) - _INDEX_OFFSET

    def block_origins(self) -> np.ndarray:
        """Voxel index (i, j, k) of the first voxel of every block, shape (n_blocks, 3) int64, sorted."""
        return self._unoffset(self._keys)

    def index_bbox(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Inclusive (min, max) voxel indices of the non-zero voxels, or ``None`` if empty."""
        mins, maxs = [], []
        for origin, ver in self.blocks():
            nz = np.nonzero(ver.any(axis=0))
            if nz[0].size:
                loc = np.stack(nz, axis=-1)
                mins.append(origin + loc.min(axis=0))
                maxs.append(origin + loc.max(axis=0))
        if not mins:
            return None
        return np.min(mins, axis=0), np.max(maxs, axis=0)

    def blocks(self) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Iterate over blocks in key order (deterministic).

        Yields
        ------
        tuple
            ``(origin, ver)``: ``origin`` the (i, j, k) index of the block's first voxel
            (int64, shape (3,)); ``ver`` the volume emission rate in photons cm⁻³ s⁻¹, shape
            (n_lines, 8, 8, 8) float32, C-contiguous, axes x, y, z.
        """
        origins = self.block_origins()
        scale = 1.0 / self.voxel_volume_cm3
        for origin, slot in zip(origins, self._slots):
            block = self._data[slot].reshape(self.n_lines, BLOCK_SIZE, BLOCK_SIZE, BLOCK_SIZE)
            yield origin, np.ascontiguousarray(block * scale, dtype=np.float32)

    def dense(self, index_min: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
        """Dense copy of a box of the grids as volume emission rate.

        Parameters
        ----------
        index_min
            Voxel index (i, j, k) of the box's first voxel.
        shape
            Box size in voxels (nx, ny, nz).

        Returns
        -------
        numpy.ndarray
            VER in photons cm⁻³ s⁻¹, shape (n_lines, nx, ny, nz) float64; zero where no
            block is allocated. Voxel [l, a, b, c] has its centre at world
            ``(index_min + (a, b, c)) * voxel_size_m``.
        """
        lo = np.asarray(index_min, dtype=np.int64).reshape(3)
        shape = tuple(int(s) for s in shape)
        if any(s < 0 for s in shape):
            raise ValueError(f"shape = {shape} is invalid: sizes must be >= 0")
        out = np.zeros((self.n_lines,) + shape, dtype=np.float64)
        hi = lo + np.asarray(shape)
        origins = self.block_origins()
        if origins.shape[0] == 0 or 0 in shape:
            return out
        sel = np.all((origins + BLOCK_SIZE > lo) & (origins < hi), axis=1)
        scale = 1.0 / self.voxel_volume_cm3
        for origin, slot in zip(origins[sel], self._slots[sel]):
            block = self._data[slot].reshape(self.n_lines, BLOCK_SIZE, BLOCK_SIZE, BLOCK_SIZE)
            a = np.maximum(lo, origin)
            b = np.minimum(hi, origin + BLOCK_SIZE)
            src = tuple(slice(int(x - o), int(y - o)) for x, y, o in zip(a, b, origin))
            dst = tuple(slice(int(x - l), int(y - l)) for x, y, l in zip(a, b, lo))
            out[(slice(None),) + dst] = block[(slice(None),) + src] * scale
        return out

    def vertical_columns_rayleigh(self) -> tuple[np.ndarray, np.ndarray]:
        r"""Vertical (along +Z) column emission of every (i, j) voxel column, in rayleighs.

        Returns
        -------
        tuple
            ``(ij, columns)``: ``ij`` the (i, j) indices of the columns with light, shape
            (M, 2) int64; ``columns`` shape (M, n_lines) float64, :math:`\sum_k
            \epsilon_{ijk}\,\Delta` in R (1 R = 10⁶ photons cm⁻² s⁻¹ column). A sanity
            number for zenith-looking brightness (IBC classes), not a line-of-sight integral.
        """
        if self._n_blocks == 0:
            return np.empty((0, 2), dtype=np.int64), np.empty((0, self.n_lines))
        blocks = self._data[self._slots].reshape(-1, self.n_lines, BLOCK_SIZE, BLOCK_SIZE, BLOCK_SIZE)
        per_block = blocks.sum(axis=-1, dtype=np.float64)  # (nb, L, 8, 8) photons s^-1
        origins = self.block_origins()
        bxy, inv = np.unique(origins[:, :2], axis=0, return_inverse=True)
        acc = np.zeros((bxy.shape[0], self.n_lines, BLOCK_SIZE, BLOCK_SIZE))
        np.add.at(acc, inv.reshape(-1), per_block)
        # photons s^-1 in a column of cross-section Δ² -> photons cm^-2 s^-1 -> R
        acc *= 1.0 / ((self.voxel_size_m * _CM_PER_M) ** 2 * 1.0e6)
        acc = acc.transpose(0, 2, 3, 1).reshape(-1, self.n_lines)
        loc = np.stack(np.meshgrid(np.arange(BLOCK_SIZE), np.arange(BLOCK_SIZE), indexing="ij"), -1).reshape(-1, 2)
        ij = (bxy[:, None, :] + loc[None]).reshape(-1, 2)
        lit = acc.any(axis=1)
        return ij[lit], acc[lit]

    def voxel_centre_m(self, index: np.ndarray) -> np.ndarray:
        """World position in metres of the centre of voxel(s) ``index`` (…, 3): ``index * voxel_size_m``."""
        return np.asarray(index, dtype=np.float64) * self.voxel_size_m

    def __repr__(self) -> str:
        return (
            f"SparseGrids(voxel_size_m={self.voxel_size_m:g}, n_lines={self.n_lines}, "
            f"deposit={self.deposit!r}, blocks={self._n_blocks}, points={self._n_points})"
        )
