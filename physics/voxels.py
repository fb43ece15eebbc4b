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

__all__ = ["SparseGrids", "BLOCK_SIZE", "DEPOSIT_METHODS", "GridMemoryError", "DEFAULT_MEMORY_LIMIT_MB"]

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

DEFAULT_MEMORY_LIMIT_MB: float = 2048.0
"""Most memory a bake's grid pool may take, MB. The process peaks at about 2.3× its pool (the
write's copies), so this keeps a bake under ~5 GB of RAM: voxels fine enough to need more
(e.g. camera-derived ones for a 1920-pixel-wide frame) are refused with a clear message before
they swap the machine."""


class GridMemoryError(ValueError):
    """The grids would need more memory than their limit (a ValueError: bad input, nothing lost)."""


DEPOSIT_METHODS: tuple[str, ...] = ("trilinear", "nearest")
"""Valid values of ``SparseGrids(deposit=...)``."""

_CM_PER_M: float = 100.0


_BATCH_POINTS: int = 1 << 15
"""Points per batch deposited at a time (the batch's ~30 temporary arrays then stay in cache)."""

_CORNER_OFFSETS: np.ndarray = np.array(
    [(((c >> 2) & 1) << (2 * BLOCK_LOG2)) + (((c >> 1) & 1) << BLOCK_LOG2) + (c & 1) for c in range(8)],
    dtype=np.int64,
)
"""In-block flat offset of corner c from the lower corner, where no corner leaves the block."""


def _neighbour_key(offset: int) -> int:
    """Packed-key difference to the block at +(bit 2, bit 1, bit 0) of ``offset`` along (x, y, z)."""
    return (((offset >> 2) & 1) << (2 * _COORD_BITS)) | (((offset >> 1) & 1) << _COORD_BITS) | (offset & 1)


_NEIGHBOUR_KEYS: np.ndarray = np.array([_neighbour_key(o) for o in range(8)], dtype=np.int64)
"""Packed-key differences to the block at spill offset o (bits 4 +x, 2 +y, 1 +z)."""

_SPILL_SUPERSETS: np.ndarray = np.array(
    [[sum(1 << s for s in range(8) if s & o == o) for o in range(8)]], dtype=np.uint8
)
"""Bit s of entry o set where spill s reaches offset o (s has all of o's axes), shape (1, 8)."""

_SPILL_WRAP: np.ndarray = np.array(
    [0, BLOCK_SIZE, BLOCK_SIZE << BLOCK_LOG2, 0, BLOCK_SIZE << (2 * BLOCK_LOG2), 0, 0, 0], dtype=np.int64
)
"""Flat in-block index by which a one-axis spill's offset wraps (0 for no or several axes)."""


def _unique_inverse(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.unique(key, return_inverse=True)`` for a short 1-D int64 array, leaner."""
    order = np.argsort(key)
    sorted_key = key[order]
    first = np.empty(key.shape[0], dtype=bool)
    first[:1] = True
    np.not_equal(sorted_key[1:], sorted_key[:-1], out=first[1:])
    inv = np.empty(key.shape[0], dtype=np.int64)
    inv[order] = np.cumsum(first) - 1
    return sorted_key[first], inv


def _compact(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique values of ``key`` (int64) and, per element, its index among them."""
    # Points arrive beam by beam, so neighbours share blocks: collapse runs of equal keys
    # first; the (sorting) unique then sees a few hundred keys instead of the batch.
    n = key.shape[0]
    change = np.empty(n, dtype=bool)
    change[0] = True
    np.not_equal(key[1:], key[:-1], out=change[1:])
    starts = np.flatnonzero(change)
    uniq, inv = _unique_inverse(key[starts])
    runs = np.empty(starts.shape[0], dtype=np.int64)
    np.subtract(starts[1:], starts[:-1], out=runs[:-1])
    runs[-1] = n - starts[-1]
    return uniq, np.repeat(inv, runs)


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

    Notes
    -----
    Storage is a pool of blocks, shape (capacity, n_lines, 8, 8, 8) flattened per block in
    x, y, z order (C order, x slowest), with a sorted table of packed block keys. New
    capacity comes from ``numpy.zeros`` (untouched pages cost no resident memory). Indices
    span ±2²³ voxels per axis (±8 390 km at 1 m voxels); points outside raise
    ``ValueError``. Accumulation is sequential (``numpy.add.at`` on flat pool indices,
    batches of 2¹⁵ points, weights in the storage dtype), hence deterministic; only the
    blocks that receive light are allocated.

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
        self.dtype = np.dtype(dtype)
        self._inv = 1.0 / voxel_size_m
        self._keys = np.empty(0, dtype=np.int64)  # sorted packed block keys
        self._slots = np.empty(0, dtype=np.int64)  # pool slot of each key
        self._data = np.zeros((0, self.n_lines, _BLOCK_VOXELS), dtype=self.dtype)
        self._block_stride = self.n_lines * _BLOCK_VOXELS
        self._n_blocks = 0
        self._n_points = 0
        self._input_photons = np.zeros(self.n_lines, dtype=np.float64)
        self._lookup_cache = None  # (n_blocks it was built for, lookup) of sample()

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
        np.multiply(pos.T, self._inv, out=u)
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
        for lo in range(0, n_in, _BATCH_POINTS):
            self._deposit(u[:, lo:lo + _BATCH_POINTS], phT[:, lo:lo + _BATCH_POINTS], trilinear)
        self._n_points += n_in
        self._input_photons += totals

    def _deposit(self, u: np.ndarray, phT: np.ndarray, trilinear: bool) -> None:
        """Deposit a batch: ``u`` (3, n) offset index coordinates (shifted by 1/2 for nearest),
        ``phT`` (n_lines, n) photon rates."""
        vox = u.astype(np.int64)  # floor: u > 0
        if trilinear:
            u -= vox  # u - floor(u): the fraction f in [0, 1), exact (u is add()'s own array)
        blk = vox >> BLOCK_LOG2
        key = blk[0] << (2 * _COORD_BITS)
        key |= blk[1] << _COORD_BITS
        key |= blk[2]
        vox &= BLOCK_SIZE - 1  # in-block offsets
        ukeys, bid = _compact(key)
        phT = phT.astype(self.dtype, copy=False)
        if trilinear:
            self._add_trilinear(ukeys, bid, vox, u, phT)
        else:
            slots = self._slots_for(ukeys) * self._block_stride
            flat = slots[bid]
            flat += vox[0] << (2 * BLOCK_LOG2)
            flat += vox[1] << BLOCK_LOG2
            flat += vox[2]
            self._scatter(flat, phT)

    def _add_trilinear(self, ukeys: np.ndarray, bid: np.ndarray, loc: np.ndarray, frac: np.ndarray,
                       phT: np.ndarray) -> None:
        """Cloud-in-cell deposit: 8 corners per point, each a flat pool index and a weight."""
        n = bid.shape[0]
        m = BLOCK_SIZE - 1
        # Corners at in-block offset 7 + 1 land in the next block on that axis ("spill"),
        # unless the point's fraction on that axis is 0 (that corner's weight is 0).
        edge = (loc == m).view(np.int8)  # (3, N)
        spill = edge & (frac > 0.0).view(np.int8)
        spill = (spill[0] << 2) | (spill[1] << 1) | spill[2]  # bits as corner bits: 4 +x, 2 +y, 1 +z
        edge = (edge[0] << 2) | (edge[1] << 1) | edge[2]
        n_u = ukeys.shape[0]
        bid <<= 3
        seen = np.zeros(n_u * 8, dtype=bool)
        seen[bid | spill] = True
        # Blocks reached: offset o from block u iff a point of u spills at least on o's axes.
        mask = np.packbits(seen.reshape(n_u, 8), axis=1, bitorder="little")  # bit s: spill s seen
        u_of, o_of = np.nonzero(mask & _SPILL_SUPERSETS[:, 1:])
        o_of += 1
        where = np.concatenate([np.arange(n_u) << 3, (u_of << 3) | o_of])
        uniq, inv = _unique_inverse(np.concatenate([ukeys, ukeys[u_of] + _NEIGHBOUR_KEYS[o_of]]))
        table = np.zeros(n_u * 8, dtype=np.int64)  # pool offset of (block, spill offset)
        table[where] = (self._slots_for(uniq) * self._block_stride)[inv]
        # Where a point spills on one axis only, its corners on that axis are the lower
        # corner's index + a constant + the jump to the neighbour block (minus the 8 voxels
        # its in-block offset wraps by): one table lookup per point.
        one = where[_SPILL_WRAP[where & 7] != 0]
        jump = np.zeros(n_u * 8, dtype=np.int64)
        jump[one] = table[one] - table[one & ~7] - _SPILL_WRAP[one & 7]
        d = jump[bid | spill]
        flat0 = table[bid]
        flat0 += loc[0] << (2 * BLOCK_LOG2)
        flat0 += loc[1] << BLOCK_LOG2
        flat0 += loc[2]
        flat = np.empty((8, n), dtype=np.int64)
        x1 = flat0 + np.where(spill == 4, d, 0)
        dy = np.where(spill == 2, d, 0)
        z1 = np.where(spill == 1, d, 0)
        z1 += 1
        for c, xy in enumerate((flat0, flat0 + dy, x1, x1 + dy)):
            np.add(xy, _CORNER_OFFSETS[2 * c], out=flat[2 * c])
            np.add(flat[2 * c], z1, out=flat[2 * c + 1])
        # The rest: points spilling on 2 or 3 axes (diagonal neighbours) and points at a
        # block face with a zero fraction there (that corner, of weight 0, is wrapped into
        # its own block): every corner from the table, in-block offsets wrapped.
        odd = np.flatnonzero(((spill & (spill - 1)) != 0) | (edge != spill))
        if odd.size:
            b_o, s_o = bid[odd], spill[odd]
            lx, ly, lz = loc[0, odd], loc[1, odd], loc[2, odd]
            x1 = ((lx + 1) & m) << (2 * BLOCK_LOG2)
            lx <<= 2 * BLOCK_LOG2
            y1 = ((ly + 1) & m) << BLOCK_LOG2
            ly <<= BLOCK_LOG2
            z1 = (lz + 1) & m
            xs, ys, zs = (lx, x1), (ly, y1), (lz, z1)
            for c in range(8):
                row = table[b_o + (s_o & c)]
                row += xs[(c >> 2) & 1]
                row += ys[(c >> 1) & 1]
                row += zs[c & 1]
                flat[c, odd] = row
        # Weights in the storage precision (float32 by default: the pool's rounding anyway).
        # g = 1 - f in float64 first (exact for f >= 1/2), so g keeps its relative precision.
        g = np.subtract(1.0, frac, out=np.empty(frac.shape, dtype=self.dtype))
        f = frac.astype(self.dtype, copy=False)
        wxy = [np.multiply(f[0] if a else g[0], f[1] if b else g[1]) for a in (0, 1) for b in (0, 1)]
        w = np.empty((8, n), dtype=self.dtype)
        for c in range(8):
            np.multiply(wxy[c >> 1], f[2] if c & 1 else g[2], out=w[c])
        self._scatter(flat.reshape(-1), phT, w)

    def _scatter(self, flat: np.ndarray, phT: np.ndarray, w: np.ndarray | None = None) -> None:
        """pool[flat + line offset] += photons (× corner weights ``w`` (8, N)), line by line."""
        pool = self._data.reshape(-1)
        scratch = np.empty(flat.shape[0], dtype=self.dtype)
        for line in range(self.n_lines):
            if w is None:
                values = phT[line]
            else:
                values = scratch
                np.multiply(w, phT[line], out=scratch.reshape(w.shape))
            np.add.at(pool[line * _BLOCK_VOXELS:], flat, values)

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

    def _slots_for(self, keys: np.ndarray) -> np.ndarray:
        """Pool slots of sorted unique block ``keys``, allocating blocks for new keys."""
        n_old = self._keys.shape[0]
        pos = np.searchsorted(self._keys, keys)
        found = pos < n_old
        found[found] = self._keys[pos[found]] == keys[found]
        slots = np.empty(keys.shape[0], dtype=np.int64)
        slots[found] = self._slots[pos[found]]
        new = ~found
        n_new = int(np.count_nonzero(new))
        if n_new:
            new_slots = np.arange(self._n_blocks, self._n_blocks + n_new, dtype=np.int64)
            slots[new] = new_slots
            self._reserve(self._n_blocks + n_new)
            self._keys = np.insert(self._keys, pos[new], keys[new])
            self._slots = np.insert(self._slots, pos[new], new_slots)
            self._n_blocks += n_new
        return slots

    def _reserve(self, n_blocks: int) -> None:
        cap = self._data.shape[0]
        if n_blocks <= cap:
            return
        new_cap = max(n_blocks, 2 * cap, 64)
        if self.memory_limit_mb is not None:
            block_bytes = self.n_lines * _BLOCK_VOXELS * self.dtype.itemsize
            limit = int(self.memory_limit_mb * 1e6 // block_bytes)
            if n_blocks > limit:
                raise GridMemoryError(
                    f"voxel_size_m = {self.voxel_size_m:g} m needs more than the grids' memory limit of "
                    f"{self.memory_limit_mb:g} MB ({n_blocks} blocks of {8 * self.voxel_size_m:g} m and growing); "
                    "use a larger voxel size (or more Voxel Pixels when it comes from the camera)")
            new_cap = min(new_cap, limit)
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

    def sample(self, position_m: np.ndarray) -> np.ndarray:
        """Volume emission rate at world points, trilinear between voxel centres.

        This is the field a renderer's linear grid interpolation sees (Cycles' default for
        volume attributes), so line integrals of it reproduce a render without its noise
        (:mod:`physics.lineofsight`).

        Parameters
        ----------
        position_m
            World positions in metres, shape (N, 3); non-finite or out-of-grid points read 0.

        Returns
        -------
        numpy.ndarray
            VER in photons cm⁻³ s⁻¹, shape (N, n_lines) float64.
        """
        pos = np.asarray(position_m, dtype=np.float64).reshape(-1, 3)
        out = np.zeros((pos.shape[0], self.n_lines))
        if self._n_blocks == 0 or pos.shape[0] == 0:
            return out
        lookup = self._block_lookup()
        u = pos.T * self._inv  # (3, N) index coordinates; centres at integers
        # Points off the index range (or not finite) read 0: parked at the origin, masked out.
        ok = (np.abs(u) < _INDEX_LIMIT).all(axis=0)
        u[:, ~ok] = 0.0
        base = np.floor(u)
        frac = u - base
        lo = base.astype(np.int64)
        scale = 1.0 / self.voxel_volume_cm3
        pool = self._data.reshape(-1)
        for c in range(8):
            v = lo + np.array([[(c >> 2) & 1], [(c >> 1) & 1], [c & 1]], dtype=np.int64)
            slot = lookup(v >> BLOCK_LOG2, ok)
            hit = np.flatnonzero(slot >= 0)
            if hit.size == 0:
                continue
            loc = v[:, hit] & (BLOCK_SIZE - 1)
            flat = slot[hit] * self._block_stride + (loc[0] << (2 * BLOCK_LOG2)) + (loc[1] << BLOCK_LOG2) + loc[2]
            w = np.ones(hit.size)
            for axis in range(3):
                f = frac[axis, hit]
                w *= f if (c >> (2 - axis)) & 1 else 1.0 - f
            for line in range(self.n_lines):
                out[hit, line] += w * pool[flat + line * _BLOCK_VOXELS]
        out *= scale
        return out

    _TABLE_ENTRIES: int = 1 << 24
    """Largest dense block table :meth:`sample` builds (128 MB); sparser grids use a sorted search."""

    def _block_lookup(self):
        """``lookup(block_coords (3, N), valid (N,)) -> pool slot per point (-1: no block)``.

        A dense table of slots over the blocks' bounding box (one gather per lookup) where it
        has at most :attr:`_TABLE_ENTRIES` entries, else a binary search of the sorted keys.
        Cached until blocks are added.
        """
        cached = self._lookup_cache
        if cached is not None and cached[0] == self._n_blocks:
            return cached[1]
        blocks = self.block_origins() >> BLOCK_LOG2
        b_lo = blocks.min(axis=0)
        shape = blocks.max(axis=0) - b_lo + 1
        if int(np.prod(shape)) <= self._TABLE_ENTRIES:
            table = np.full(tuple(shape), -1, dtype=np.int64)
            rel = blocks - b_lo
            table[rel[:, 0], rel[:, 1], rel[:, 2]] = self._slots

            def lookup(b, valid):
                b = b - b_lo[:, None]
                inside = valid & np.all((b >= 0) & (b < shape[:, None]), axis=0)
                slot = np.full(b.shape[1], -1, dtype=np.int64)
                slot[inside] = table[b[0, inside], b[1, inside], b[2, inside]]
                return slot
        else:
            keys, slots = self._keys, self._slots
            limit = 1 << _COORD_BITS

            def lookup(b, valid):
                o = b + (_INDEX_OFFSET >> BLOCK_LOG2)
                inside = valid & np.all((o >= 0) & (o < limit), axis=0)
                key = (o[0] << (2 * _COORD_BITS)) | (o[1] << _COORD_BITS) | o[2]
                at = np.minimum(np.searchsorted(keys, key), keys.shape[0] - 1)
                found = inside & (keys[at] == key)
                return np.where(found, slots[at], -1)
        self._lookup_cache = (self._n_blocks, lookup)
        return lookup

    def voxel_centre_m(self, index: np.ndarray) -> np.ndarray:
        """World position in metres of the centre of voxel(s) ``index`` (…, 3): ``index * voxel_size_m``."""
        return np.asarray(index, dtype=np.float64) * self.voxel_size_m

    def __repr__(self) -> str:
        return (
            f"SparseGrids(voxel_size_m={self.voxel_size_m:g}, n_lines={self.n_lines}, "
            f"deposit={self.deposit!r}, blocks={self._n_blocks}, points={self._n_points})"
        )
