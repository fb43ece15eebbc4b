# SPDX-License-Identifier: GPL-3.0-or-later
"""Block-sparse voxel grids: emission points → volume emission rate per line.

Seed §4.1 forward-maps emission points onto the image plane; the 3D equivalent deposits
each point's photons into a voxel grid per line, which :mod:`physics.vdb` writes as
OpenVDB grids. Memory grows with the *active blocks* (8³ voxels each, as OpenVDB's leaf
nodes), never with the bounding box, so a 1000 km curtain 100 m thick costs what its
light occupies.

-   :class:`SparseGrids` : the storage (a pool of one-line 8³ blocks, the sorted keys of the
    block positions and each position's block per line): accumulate chunks of points with
    :meth:`SparseGrids.add`, read back the volume emission rate (VER) in photons cm⁻³ s⁻¹ per
    block or as a dense box.
-   :func:`field_aligned_frame` : the axes of a field-aligned grid (third axis along B, its
    voxels ``along`` times longer there).

The deposit kernels (points → flat pool indices → scatter-adds) live in :mod:`physics.scatter`;
the trilinear field a renderer samples is read by :func:`physics.lineofsight.sample_grids`.

Voxel-centre convention
-----------------------
Voxel :math:`(i, j, k)` has its **centre** at world :math:`(i, j, k)\\,\\Delta` metres and
covers :math:`[(i-\\tfrac12)\\Delta, (i+\\tfrac12)\\Delta)` on each axis, where
:math:`\\Delta` is the voxel size. This is OpenVDB's convention (integer index
coordinates are voxel centres), so the grid transform is a pure scale by :math:`\\Delta`
with no offset (:func:`physics.vdb.write_grids`).

Field-aligned grids
-------------------
Auroral light is long along the field (the emission spans ~100–250 km along B) and thin across it
(curtains of ~km): cubic voxels fine enough for the thickness waste most of their cells along B.
Grids may carry a ``frame`` F, a 3×3 matrix whose columns are the world vectors of the index axes
per voxel edge: voxel (i, j, k) then has its centre at world :math:`F\\,(i, j, k)\\,\\Delta` and
the volume :math:`|\\det F|\\,\\Delta^3`. :func:`field_aligned_frame` gives F = R diag(1, 1, r):
two axes across the field, the third along it, its edge r Δ. OpenVDB grids take any affine index
-to-world transform, and Blender's volume objects honour it (:func:`physics.vdb.write_grids`);
the trilinear field a renderer sees is trilinear in index space, i.e. along the frame's axes.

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

__all__ = [
    "SparseGrids",
    "BLOCK_SIZE",
    "BLOCK_LOG2",
    "BLOCK_VOXELS",
    "COORD_BITS",
    "INDEX_OFFSET",
    "INDEX_LIMIT",
    "DEPOSIT_METHODS",
    "GridMemoryError",
    "DEFAULT_MEMORY_LIMIT_MB",
    "DRAIN_ROWS",
    "field_aligned_frame",
    "MAX_ALONG_FIELD",
]

BLOCK_LOG2: int = 3
"""log₂ of the block edge in voxels."""

BLOCK_SIZE: int = 1 << BLOCK_LOG2
"""Block edge in voxels (8, OpenVDB's leaf node size, :cite:`Museth2013`)."""

BLOCK_VOXELS: int = BLOCK_SIZE**3
"""Voxels per block."""
COORD_BITS: int = 21
"""Bits per axis of a packed block key (3 × 21 = 63 bits of an int64): key = bx << 42 | by << 21 | bz."""
INDEX_OFFSET: int = 1 << (COORD_BITS + BLOCK_LOG2 - 1)
"""Added to voxel indices so they are non-negative: indices span ±2²³ voxels per axis."""
INDEX_LIMIT: int = 1 << (COORD_BITS + BLOCK_LOG2)
"""Offset voxel indices lie in [0, INDEX_LIMIT)."""
_BLOCK_VOXELS, _COORD_BITS, _INDEX_OFFSET, _INDEX_LIMIT = BLOCK_VOXELS, COORD_BITS, INDEX_OFFSET, INDEX_LIMIT

DEFAULT_MEMORY_LIMIT_MB: float = 2048.0
"""Most memory a bake's grid pool may take, MB. The bake process holds its pool and the task grids
waiting to be merged; while it writes the file, OpenVDB's copy of the grids grows as the pool
shrinks (:meth:`SparseGrids.drain`), so the process holds about its pool and those task grids, not
twice its pool: voxels fine enough to need more are refused with a clear message before they swap
the machine."""


class GridMemoryError(ValueError):
    """The grids would need more memory than their limit (a ValueError: bad input, nothing lost)."""


DEPOSIT_METHODS: tuple[str, ...] = ("trilinear", "nearest")
"""Valid values of ``SparseGrids(deposit=...)``."""

_CM_PER_M: float = 100.0

DRAIN_ROWS: int = 1 << 13
"""Pool rows :meth:`SparseGrids.drain` hands out (and then frees) at a time: 16 MB of float32."""

_KEYS_AT_A_TIME: int = 1 << 11
"""Block positions a whole-grid reader gathers at a time (all lines: 12.6 MB of float32 blocks;
2¹⁵ held 201 MB, which bench/camera_fit.py saw as the column statistics' own peak at 960 px)."""

MAX_ALONG_FIELD: float = 64.0
"""Largest along-field voxel edge of :func:`field_aligned_frame`, in cross-field edges."""


def field_aligned_frame(field: np.ndarray, along: float) -> np.ndarray | None:
    """Axes of a field-aligned grid: ``SparseGrids(frame=...)`` for the field direction ``field``.

    Parameters
    ----------
    field
        The field direction (3,), world frame (any length; its sign does not matter).
    along
        Voxel edge along the field in cross-field voxel edges, in [1, :data:`MAX_ALONG_FIELD`].

    Returns
    -------
    numpy.ndarray or None
        ``None`` for ``along == 1`` (cubic voxels on the world axes: the grids as without a
        frame); else F = [e₁, e₂, r b̂] (3×3, columns), b̂ the field direction pointing up (+Z, so
        the third index grows with altitude; east for a horizontal field), e₁ the world axis least
        parallel to b̂ (X, or Y for a nearly east–west field) made perpendicular to it, e₂ = b̂ × e₁:
        right-handed and orthogonal, det F = r.

    Examples
    --------
    >>> field_aligned_frame(np.array([0.0, 0.0, -1.0]), 4.0).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 4.0]]
    """
    along = float(along)
    if not (np.isfinite(along) and 1.0 <= along <= MAX_ALONG_FIELD):
        raise ValueError(f"along = {along!r} is out of range; valid range [1, {MAX_ALONG_FIELD:g}] voxel edges")
    b = np.asarray(field, dtype=np.float64).reshape(3)
    norm = float(np.linalg.norm(b))
    if not (np.isfinite(norm) and norm > 0.0):
        raise ValueError(f"field = {b.tolist()} is invalid: it must be a finite non-zero vector")
    if along == 1.0:
        return None
    b = b / norm
    if b[2] < 0.0 or (b[2] == 0.0 and (b[0] < 0.0 or (b[0] == 0.0 and b[1] < 0.0))):
        b = -b
    axis = np.array([1.0, 0.0, 0.0]) if abs(b[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = axis - (axis @ b) * b
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(b, e1)
    return np.column_stack([e1, e2, along * b]) + 0.0  # (+ 0.0: no negative zeros)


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
    memory_limit_mb
        Most MB the block pool may take (``None``: no limit); a deposit that would need more
        raises :class:`GridMemoryError` (a bake then stops and writes nothing).
    frame
        Optional 3×3 matrix F (columns: world vector of each index axis per voxel edge; finite,
        |det F| ≥ 10⁻⁶): voxel (i, j, k) is centred at world F (i, j, k) Δ (module notes, e.g.
        :func:`field_aligned_frame`). ``None`` (default): F = I, cubic voxels on the world axes.

    Notes
    -----
    Storage is a pool of one-line blocks, shape (capacity, 8, 8, 8) flattened per block in
    x, y, z order (C order, x slowest), a sorted table of packed block keys (the positions where
    any line has light) and, per key, the pool slot of each line's block there (:attr:`slots`;
    0 where that line has none: slot 0 is the pool's one shared block of zeros, never written).
    Each line allocates only the blocks it lights: the diffused red fills several times the
    blocks of the blue and green, which would otherwise pay for the red's (:cite:`Museth2013`'s
    grids are per line anyway). New capacity comes from ``numpy.zeros`` (untouched pages cost no
    resident memory). Indices span ±2²³ voxels per axis (±8 390 km at 1 m voxels); points
    outside raise ``ValueError``. Accumulation is sequential (``numpy.add.at`` on flat pool
    indices, batches of 2¹⁵ points, weights in the storage dtype), hence deterministic.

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
        memory_limit_mb: float | None = None,
        frame: np.ndarray | None = None,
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
        if memory_limit_mb is not None and not (np.isfinite(memory_limit_mb) and memory_limit_mb > 0):
            raise ValueError(f"memory_limit_mb = {memory_limit_mb!r} is out of range; valid range (0, inf) or None")
        self.memory_limit_mb: float | None = None if memory_limit_mb is None else float(memory_limit_mb)
        self.voxel_size_m: float = voxel_size_m
        self.n_lines: int = int(n_lines)
        self.deposit: str = deposit
        self.dtype: np.dtype = np.dtype(dtype)
        self._inv = 1.0 / voxel_size_m
        self._frame: np.ndarray | None = None
        self._index_from_world: np.ndarray | None = None  # F⁻¹ / Δ
        self._det = 1.0
        if frame is not None:
            f = np.array(frame, dtype=np.float64)
            if f.shape != (3, 3) or not np.isfinite(f).all() or not abs(float(np.linalg.det(f))) >= 1e-6:
                raise ValueError(
                    f"frame = {np.asarray(frame).tolist()!r} is invalid: it must be a finite 3x3 matrix with |det| >= 1e-6"
                )
            if not np.array_equal(f, np.eye(3)):
                self._frame = f
                self._frame.flags.writeable = False
                self._index_from_world = np.linalg.inv(f) * self._inv
                self._det = abs(float(np.linalg.det(f)))
        self._keys = np.empty(0, dtype=np.int64)  # sorted packed block keys
        self._slots = np.empty((0, self.n_lines), dtype=np.int64)  # pool slot per key and line (0: none)
        self._data = np.zeros((0, _BLOCK_VOXELS), dtype=self.dtype)  # row 0: the shared zero block
        self._n_used = 1  # pool rows in use, the zero block included
        self._n_points = 0
        self._input_photons = np.zeros(self.n_lines, dtype=np.float64)

    # ------------------------------------------------------------------ accumulation

    def add(self, position_m: np.ndarray, photons_per_s: np.ndarray, deposit: str | None = None) -> None:
        """Deposit emission points into the grids.

        Parameters
        ----------
        position_m
            World positions in metres, shape (N, 3) (+X east, +Y north, +Z up).
        photons_per_s
            Photon emission rate of each point per line, shape (N, n_lines), finite and ≥ 0
            (e.g. :func:`physics.chemistry.line_photon_rates`).
        deposit
            ``"trilinear"`` or ``"nearest"`` for these points only (default: the grids' own).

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
        if deposit not in (None, "trilinear", "nearest"):
            raise ValueError(f"deposit = {deposit!r} is invalid; valid: 'trilinear', 'nearest'")
        trilinear = (deposit or self.deposit) == "trilinear"
        # Axis-major (3, N) scaled coordinates and (n_lines, N) rates: every later pass is
        # a contiguous loop.
        u = np.empty((3, n_in))
        if self._index_from_world is None:
            np.multiply(pos.T, self._inv, out=u)
        else:
            np.matmul(self._index_from_world, pos.T, out=u)
        phT = np.ascontiguousarray(ph.T)
        dark = phT.sum(axis=0) == 0.0
        if dark.any():
            # Dark points have no light to place (any position, NaN included): move them onto
            # a lit point, where their zero photons change nothing and allocate no block.
            lit = int(np.argmin(dark))
            if dark[lit]:
                self._n_points += n_in
                return
            u[:, np.flatnonzero(dark)] = u[:, lit, None]
        # Voxel (i, j, k) is centred at (i, j, k) Δ: floor(p/Δ) is the lower trilinear
        # corner, floor(p/Δ + 1/2) the voxel containing p.
        u += _INDEX_OFFSET if trilinear else _INDEX_OFFSET + 0.5
        self._check_range(u, 1 if trilinear else 0)
        # Batches of a few thousand points keep every temporary array in cache.
        for lo in range(0, n_in, _scatter.BATCH_POINTS):
            _scatter.deposit(
                self, u[:, lo : lo + _scatter.BATCH_POINTS], phT[:, lo : lo + _scatter.BATCH_POINTS], trilinear
            )
        self._n_points += n_in
        self._input_photons += totals

    def clear(self) -> None:
        """Remove every block but keep the pool's memory (zeroing only what was used), so grids
        refilled many times (a worker's task grids) pay no fresh page faults."""
        self._data[1 : self._n_used] = 0.0
        self._keys = np.empty(0, dtype=np.int64)
        self._slots = np.empty((0, self.n_lines), dtype=np.int64)
        self._n_used = 1
        self._n_points = 0
        self._input_photons = np.zeros(self.n_lines, dtype=np.float64)

    def merge(self, other: SparseGrids) -> None:
        """Add another grid set of the same voxel size, frame and lines into this one (block by
        block, in ``other``'s key order: deterministic)."""
        if other.voxel_size_m != self.voxel_size_m or not np.array_equal(other.frame, self.frame):
            raise ValueError("merge needs grids of the same voxel_size_m and frame")
        self.merge_blocks(
            other.keys,
            other.slots,
            other.pool[: other.pool_rows * BLOCK_VOXELS],
            n_points=other.n_points,
            input_photons=other.input_photons,
        )

    def merge_blocks(
        self,
        keys: np.ndarray,
        slots: np.ndarray,
        data: np.ndarray,
        *,
        n_points: int = 0,
        input_photons: np.ndarray | None = None,
    ) -> None:
        """Add blocks given as sorted packed ``keys``, their ``slots`` (one row per key, one column
        per line; 0: no block of that line) in ``data`` (a flat pool in this layout, its first
        block the zero block, photons s⁻¹) into these grids: each line only where it has a block.

        Raises
        ------
        GridMemoryError
            If the merged grids would pass their memory limit (nothing is added then).
        """
        keys = np.asarray(keys, dtype=np.int64)
        if keys.shape[0]:
            source = np.asarray(data, dtype=self.dtype).reshape(-1, BLOCK_VOXELS)
            slots = np.asarray(slots, dtype=np.int64).reshape(keys.shape[0], self.n_lines)
            present = slots > 0
            n_old = self._n_used
            mine = self.slots_for(keys, present)
            # Blocks new here are zero, and 0 + x is x exactly (photons are >= 0, never -0): copy
            # them straight into their slots, which slots_for numbered n_old, n_old + 1, ... in
            # (key, line) order, in one pass; only the blocks both hold are added (a gather, add
            # and scatter). A line's block absent from ``data`` is zero there: nothing to add.
            new = present & (mine >= n_old)
            n_new = int(np.count_nonzero(new))
            np.take(source, slots[new], axis=0, out=self._data[n_old : n_old + n_new])
            both = present & ~new
            if n_new < int(np.count_nonzero(present)):
                self._data[mine[both]] += source[slots[both]]
        self._n_points += int(n_points)
        if input_photons is not None:
            self._input_photons += input_photons

    def _check_range(self, u: np.ndarray, margin: int) -> None:
        # Written so NaN fails too (comparisons with NaN are False).
        if not (u.min() >= 0.0 and u.max() < _INDEX_LIMIT - margin):
            half = (_INDEX_OFFSET - 1) * float(self.edges_m.min())
            if not np.isfinite(u).all():
                raise ValueError("position_m has non-finite values at points that carry light")
            raise ValueError(
                f"positions reach beyond ±{half:.4g} m, the index range at voxel_size_m = "
                f"{self.voxel_size_m:g} m; use a larger voxel size"
            )

    def slots_for(self, keys: np.ndarray, lit: np.ndarray | None = None) -> np.ndarray:
        """Pool slots (len(keys), n_lines) of sorted unique block ``keys``, allocating a block for
        every line ``lit`` marks ((len(keys), n_lines) bool; ``None``: every line) that has none
        there yet. A line neither lit nor holding a block at a key gets slot 0, the zero block:
        only zeros may be added there. New blocks are numbered in (key, line) order."""
        n_old = self._keys.shape[0]
        pos = np.searchsorted(self._keys, keys)
        found = pos < n_old
        found[found] = self._keys[pos[found]] == keys[found]
        slots = np.zeros((keys.shape[0], self.n_lines), dtype=np.int64)
        slots[found] = self._slots[pos[found]]
        need = slots == 0
        if lit is not None:
            need &= lit
        n_new = int(np.count_nonzero(need))
        if n_new:
            self._reserve(self._n_used + n_new)
            slots[need] = np.arange(self._n_used, self._n_used + n_new, dtype=np.int64)
            self._n_used += n_new
            self._slots[pos[found]] = slots[found]
            new = ~found & need.any(axis=1)  # keys that no line lit stay out of the table
            self._keys = np.insert(self._keys, pos[new], keys[new])
            self._slots = np.insert(self._slots, pos[new], slots[new], axis=0)
        return slots

    def reserve(self, n_blocks: int) -> None:
        """Make room for ``n_blocks`` one-line blocks in all (a hint, capped at the memory limit;
        never raises).

        The pool grows by doubling otherwise, and every growth copies every block so far into fresh
        pages; a merge that knows about how many blocks are coming (:func:`physics.parallel.run`)
        allocates once. Capacity beyond the blocks used is never touched, so it costs address space
        only (``numpy.zeros``), not resident memory.
        """
        n_blocks = int(n_blocks) + 1  # and the zero block
        if self.memory_limit_mb is not None:
            block_bytes = _BLOCK_VOXELS * self.dtype.itemsize
            n_blocks = min(n_blocks, int(self.memory_limit_mb * 1e6 // block_bytes))
        if n_blocks > self._data.shape[0]:
            self._data = self._grown(n_blocks)

    def _reserve(self, n_blocks: int) -> None:
        cap = self._data.shape[0]
        if n_blocks <= cap:
            return
        new_cap = max(n_blocks, 2 * cap, 64)
        if self.memory_limit_mb is not None:
            block_bytes = _BLOCK_VOXELS * self.dtype.itemsize
            limit = int(self.memory_limit_mb * 1e6 // block_bytes)
            if n_blocks > limit:
                raise GridMemoryError(
                    f"voxel_size_m = {self.voxel_size_m:g} m needs more than the grids' memory limit of "
                    f"{self.memory_limit_mb:g} MB ({n_blocks - 1} one-line blocks of {self._block_text()} and growing); "
                    "use a larger voxel size (or more Voxel Pixels when it comes from the camera)"
                    + ", or voxels longer along the field (grid.along_field)"
                )
            new_cap = min(new_cap, limit)
        self._data = self._grown(new_cap)

    def _grown(self, capacity: int) -> np.ndarray:
        """A fresh pool of ``capacity`` blocks holding the blocks so far (the zero block first)."""
        data = np.zeros((capacity, _BLOCK_VOXELS), dtype=self.dtype)
        used = self._data[: self._n_used]  # empty before the first block
        data[: used.shape[0]] = used
        return data

    def _block_text(self) -> str:
        if self._frame is None:
            return f"{8 * self.voxel_size_m:g} m"
        return " x ".join(f"{8 * e:.6g}" for e in self.edges_m) + " m"

    # ------------------------------------------------------------------ read-out

    @property
    def keys(self) -> np.ndarray:
        """Sorted packed block keys (read-only view; see :data:`COORD_BITS`)."""
        view = self._keys.view()
        view.flags.writeable = False
        return view

    @property
    def slots(self) -> np.ndarray:
        """Pool slot of each line's block at each key of :attr:`keys`, shape (n_blocks, n_lines)
        int64 (read-only view); 0 where that line has no block there (the zero block)."""
        view = self._slots.view()
        view.flags.writeable = False
        return view

    @property
    def pool(self) -> np.ndarray:
        """The block pool as one flat array: voxel (x, y, z) of the block in slot s is at
        ``s * BLOCK_VOXELS + (x << 6 | y << 3 | z)``, line l's block at key index k in slot
        ``slots[k, l]``; photons s⁻¹. Slot 0 is all zeros."""
        return self._data.reshape(-1)

    @property
    def pool_rows(self) -> int:
        """Pool blocks in use, the zero block included (``pool[: pool_rows * BLOCK_VOXELS]``
        holds every block; 0 before the first block)."""
        return self._n_used if self._keys.shape[0] else 0

    def line_slots(self, line: int) -> np.ndarray:
        """Pool slots of line ``line``'s blocks, in key order (int64, only where it has one)."""
        column = self._slots[:, line]
        return column[column > 0]

    def line_keys(self, line: int) -> np.ndarray:
        """Indices into :attr:`keys` of the blocks of line ``line`` (int64, ascending)."""
        return np.flatnonzero(self._slots[:, line] > 0)

    @property
    def voxel_volume_cm3(self) -> float:
        """Voxel volume :math:`|\\det F|\\,\\Delta^3` in cm³ (Δ³ without a frame)."""
        return (self.voxel_size_m * _CM_PER_M) ** 3 * self._det

    @property
    def frame(self) -> np.ndarray:
        """The index axes' world vectors per voxel edge, F (3×3, columns; read-only; the identity
        without a frame)."""
        if self._frame is None:
            identity = np.eye(3)
            identity.flags.writeable = False
            return identity
        return self._frame

    @property
    def has_frame(self) -> bool:
        """Whether the grids carry a frame other than the identity (e.g. field-aligned)."""
        return self._frame is not None

    @property
    def index_to_world(self) -> np.ndarray:
        """4×4 affine matrix taking index coordinates (i, j, k, 1) to world metres (voxel centres):
        F Δ and no translation (the OpenVDB transform of :func:`physics.vdb.write_grids`)."""
        m = np.eye(4)
        m[:3, :3] = self.frame * self.voxel_size_m
        return m

    @property
    def edges_m(self) -> np.ndarray:
        """World length of a voxel along each index axis, metres (3,): Δ |F e_a|."""
        return np.linalg.norm(self.frame, axis=0) * self.voxel_size_m

    def world_to_index(self, position_m: np.ndarray) -> np.ndarray:
        """Index coordinates (…, 3) of world points (…, 3): voxel centres at integers."""
        pos = np.asarray(position_m, dtype=np.float64)
        if self._index_from_world is None:
            return pos * self._inv
        return pos @ self._index_from_world.T

    @property
    def n_blocks(self) -> int:
        """Number of 8³ block positions where any line has a block (the keys)."""
        return int(self._keys.shape[0])

    @property
    def n_line_blocks(self) -> int:
        """Number of one-line 8³ blocks allocated, all lines together (the memory they take:
        ``n_line_blocks × 512 × itemsize``)."""
        return self._n_used - 1

    def line_block_counts(self) -> np.ndarray:
        """One-line blocks allocated per line, shape (n_lines,) int64."""
        return np.count_nonzero(self._slots, axis=0).astype(np.int64)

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
        if self.n_blocks == 0:
            return np.zeros(self.n_lines)
        per_block = self._data[: self._n_used].sum(axis=1, dtype=np.float64)
        return np.bincount(self._line_of_rows(), weights=per_block, minlength=self.n_lines)[: self.n_lines]

    def _line_of_rows(self) -> np.ndarray:
        """The line of each pool row in use ((pool rows,) int64; the zero block's: n_lines)."""
        line = np.full(self._n_used, self.n_lines, dtype=np.int64)
        for index in range(self.n_lines):
            line[self.line_slots(index)] = index
        return line

    def active_voxel_count(self, line: int | None = None) -> int:
        """Number of voxels with non-zero emission, for one line or for any line (``None``)."""
        total = 0
        if line is not None:  # that line's blocks, a few at a time (count_nonzero copies them as bools)
            slots = self.line_slots(line)
            for lo in range(0, slots.shape[0], _KEYS_AT_A_TIME):
                total += int(np.count_nonzero(self._data[slots[lo : lo + _KEYS_AT_A_TIME]]))
            return total
        for lo in range(0, self.n_blocks, _KEYS_AT_A_TIME):  # the voxels of all lines, a few keys at a time
            slots = self._slots[lo : lo + _KEYS_AT_A_TIME]
            total += int(np.count_nonzero(self._data[slots].any(axis=1)))
        return total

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

    def drain(self, rows: int | None = None) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        """Hand every block out once, freeing the pool as it goes; the grids are empty afterwards.

        For a writer that needs the blocks once (:func:`physics.vdb.write_grids` with ``consume``):
        its copy of the grids (OpenVDB's, about the pool's size) then grows while the pool shrinks,
        instead of both being whole at once (2.8 GB at the 128 m camera voxel of a 1920 px frame).
        The pool is read from its last rows to its first, ``rows`` rows at a time; after each window
        it is shrunk in place to the rows still to come (``ndarray.resize``: the allocator gives the
        tail back, glibc by ``mremap``). Where other arrays still view the pool it cannot shrink: the
        blocks come out the same, the memory is freed only at the end.

        Parameters
        ----------
        rows
            Pool rows (one-line blocks) per window, ≥ 1 (default ``None``: :data:`DRAIN_ROWS`).

        Yields
        ------
        tuple
            ``(line, origins, blocks)``: the blocks of one line in one window, in key order:
            ``origins`` (k, 3) int64 voxel index of each block's first voxel, ``blocks`` (k, 512)
            photons s⁻¹ in the storage dtype (a copy; voxel (x, y, z) at ``x << 6 | y << 3 | z``).
            Every line's block at every key comes out exactly once.
        """
        rows = DRAIN_ROWS if rows is None else rows
        if isinstance(rows, bool) or not isinstance(rows, (int, np.integer)) or rows < 1:
            raise ValueError(f"rows = {rows!r} is out of range; valid range: an integer >= 1")
        rows = int(rows)
        row_key = np.zeros(self._n_used, dtype=np.int64)  # the key index and line of every pool row in use
        row_line = np.zeros_like(row_key)
        for line in range(self.n_lines):
            has = np.flatnonzero(self._slots[:, line])
            row_key[self._slots[has, line]] = has
            row_line[self._slots[has, line]] = line
        origins = self.block_origins()
        hi = self._n_used
        while hi > 1:  # row 0 is the shared zero block
            lo = max(1, hi - rows)
            keys, lines = row_key[lo:hi], row_line[lo:hi]
            for line in range(self.n_lines):
                mine = np.flatnonzero(lines == line)
                if mine.size:
                    mine = mine[np.argsort(keys[mine])]  # a line has one block per key: no ties
                    yield line, origins[keys[mine]], self._data[lo + mine]
            hi = lo
            try:
                self._data.resize((hi, _BLOCK_VOXELS))
            except ValueError:  # another array views the pool: it stays whole until the end
                pass
        self._data = np.zeros((0, _BLOCK_VOXELS), dtype=self.dtype)
        self.clear()

    def dense(self, index_min: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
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
            ``voxel_centre_m(index_min + (a, b, c))``.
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
        r"""Vertical (along +Z) column emission of every (i, j) voxel column, in rayleighs (with a
        frame: along the third index axis, as the vertical column of the height it spans).

        Returns
        -------
        tuple
            ``(ij, columns)``: ``ij`` the (i, j) indices of the columns with light, shape
            (M, 2) int64; ``columns`` shape (M, n_lines) float64, :math:`\sum_k
            \epsilon_{ijk}\,\Delta` in R (1 R = 10⁶ photons cm⁻² s⁻¹ column). A sanity
            number for zenith-looking brightness (IBC classes), not a line-of-sight integral.
        """
        n = self.n_blocks
        if n == 0:
            return np.empty((0, 2), dtype=np.int64), np.empty((0, self.n_lines))
        # Keys sort by (x, y, z), so each (x, y) column of blocks is one contiguous run of keys.
        origins = self.block_origins()
        new_column = np.ones(n, dtype=bool)
        new_column[1:] = np.any(origins[1:, :2] != origins[:-1, :2], axis=1)
        starts = np.flatnonzero(new_column)
        bxy = origins[starts, :2]
        column = np.cumsum(new_column) - 1
        acc = np.zeros((starts.shape[0], self.n_lines, BLOCK_SIZE, BLOCK_SIZE))
        # A few keys at a time (bounded memory): sum each block along z, then its column's run.
        for lo in range(0, n, _KEYS_AT_A_TIME):
            hi = min(n, lo + _KEYS_AT_A_TIME)
            per_block = (
                self._data[self._slots[lo:hi]]
                .reshape(hi - lo, self.n_lines, BLOCK_SIZE, BLOCK_SIZE, BLOCK_SIZE)
                .sum(axis=-1, dtype=np.float64)
            )  # (keys, L, 8, 8) photons s^-1; the zero block where a line has none
            runs = np.flatnonzero(new_column[lo:hi])
            if runs.size == 0 or runs[0] != 0:
                runs = np.concatenate([[0], runs])
            acc[column[lo + runs]] += np.add.reduceat(per_block, runs, axis=0)
        # photons s^-1 in a column of cross-section Δ² -> photons cm^-2 s^-1 -> R
        # (With a frame: columns along the third index axis, whose voxels rise by F[2, 2] Δ: the
        # light of a field line's voxels over the vertical column it spans.)
        acc *= abs(float(self.frame[2, 2])) * self.voxel_size_m * _CM_PER_M / (self.voxel_volume_cm3 * 1.0e6)
        columns = acc.transpose(0, 2, 3, 1).reshape(-1, self.n_lines)
        loc = np.stack(np.meshgrid(np.arange(BLOCK_SIZE), np.arange(BLOCK_SIZE), indexing="ij"), -1).reshape(-1, 2)
        ij = (bxy[:, None, :] + loc[None]).reshape(-1, 2)
        lit = columns.any(axis=1)
        return ij[lit], columns[lit]

    def sample(self, position_m: np.ndarray) -> np.ndarray:
        """Volume emission rate at world points, trilinear between voxel centres
        (:func:`physics.lineofsight.sample_grids`, where the reader lives)."""
        from .lineofsight import sample_grids

        return sample_grids(self, position_m)

    def voxel_centre_m(self, index: np.ndarray) -> np.ndarray:
        """World position in metres of the centre of voxel(s) ``index`` (…, 3): F ``index`` Δ
        (``index * voxel_size_m`` without a frame)."""
        idx = np.asarray(index, dtype=np.float64)
        if self._frame is None:
            return idx * self.voxel_size_m
        return (idx @ self._frame.T) * self.voxel_size_m

    def __repr__(self) -> str:
        return (
            f"SparseGrids(voxel_size_m={self.voxel_size_m:g}, n_lines={self.n_lines}, "
            f"deposit={self.deposit!r}, blocks={self.n_blocks}, line_blocks={self.n_line_blocks}, "
            f"points={self._n_points}"
            + (f", edges_m={np.round(self.edges_m, 3).tolist()}" if self._frame is not None else "")
            + ")"
        )


from . import scatter as _scatter  # noqa: E402  (the kernels read this module's block layout)
