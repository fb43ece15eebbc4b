# SPDX-License-Identifier: GPL-3.0-or-later
"""Deposit kernels of :class:`physics.voxels.SparseGrids`: points → flat pool indices → scatter-adds.

:meth:`SparseGrids.add <physics.voxels.SparseGrids.add>` validates a chunk and hands it here in
batches of :data:`BATCH_POINTS`; these kernels turn offset voxel coordinates into flat indices of
the grids' block pool (:attr:`~physics.voxels.SparseGrids.pool`, allocating blocks through
:meth:`~physics.voxels.SparseGrids.slots_for`) and accumulate the photons there.

-   :func:`deposit` : one batch, nearest or trilinear (cloud-in-cell, :cite:`HockneyEastwood1988`).
-   :func:`add_trilinear` : the 8 corner indices and weights of every point.
-   :func:`scatter` : ``pool[flat] += photons × weights``, line by line (``numpy.add.at``: sequential,
    hence deterministic).

Each line allocates only the blocks it lights (:class:`~physics.voxels.SparseGrids` stores one-line
blocks): a batch's corner indices are first formed once in a *batch layout* (block j of the
batch's sorted unique keys at ``j × 512``), then mapped per line to that line's pool slots. Blocks a
line does not reach with light map to the pool's zero block, where that line's points add only
exact zeros (photons 0 × weight).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .voxels import BLOCK_LOG2, BLOCK_SIZE, BLOCK_VOXELS, COORD_BITS

if TYPE_CHECKING:  # annotations only
    from .voxels import SparseGrids

__all__ = ["BATCH_POINTS", "deposit", "add_trilinear", "scatter"]

BATCH_POINTS: int = 1 << 15
"""Points per batch deposited at a time (the batch's ~30 temporary arrays then stay in cache)."""

_CORNER_OFFSETS: np.ndarray = np.array(
    [(((c >> 2) & 1) << (2 * BLOCK_LOG2)) + (((c >> 1) & 1) << BLOCK_LOG2) + (c & 1) for c in range(8)],
    dtype=np.int64,
)
"""In-block flat offset of corner c from the lower corner, where no corner leaves the block."""


def _neighbour_key(offset: int) -> int:
    """Packed-key difference to the block at +(bit 2, bit 1, bit 0) of ``offset`` along (x, y, z)."""
    return (((offset >> 2) & 1) << (2 * COORD_BITS)) | (((offset >> 1) & 1) << COORD_BITS) | (offset & 1)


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


def _reached_by_line(phT: np.ndarray, owner: np.ndarray, n_owners: int) -> np.ndarray:
    """(n_owners, n_lines) bool: which owners (blocks) some point with light of each line names in
    ``owner`` (n,) (a point's block, or block and spill code)."""
    reached = np.zeros((n_owners, phT.shape[0]), dtype=bool)
    for line in range(phT.shape[0]):
        lit = phT[line] > 0.0
        if lit.all():
            reached[owner, line] = True
        elif lit.any():
            reached[owner[lit], line] = True
    return reached


def deposit(grids: SparseGrids, u: np.ndarray, phT: np.ndarray, trilinear: bool) -> None:
    """Deposit a batch: ``u`` (3, n) offset index coordinates (shifted by 1/2 for nearest),
    ``phT`` (n_lines, n) photon rates."""
    vox = u.astype(np.int64)  # floor: u > 0
    if trilinear:
        u -= vox  # u - floor(u): the fraction f in [0, 1), exact (u is add()'s own array)
    blk = vox >> BLOCK_LOG2
    key = blk[0] << (2 * COORD_BITS)
    key |= blk[1] << COORD_BITS
    key |= blk[2]
    vox &= BLOCK_SIZE - 1  # in-block offsets
    ukeys, bid = _compact(key)
    phT = phT.astype(grids.dtype, copy=False)
    if trilinear:
        add_trilinear(grids, ukeys, bid, vox, u, phT)
    else:
        slots = grids.slots_for(ukeys, _reached_by_line(phT, bid, ukeys.shape[0]))  # (blocks, lines)
        local = vox[0] << (2 * BLOCK_LOG2)
        local += vox[1] << BLOCK_LOG2
        local += vox[2]
        scatter(grids, bid, local, slots, phT)


def add_trilinear(
    grids: SparseGrids, ukeys: np.ndarray, bid: np.ndarray, loc: np.ndarray, frac: np.ndarray, phT: np.ndarray
) -> None:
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
    # Which of the reached blocks each line lights: a point lights, in each line it has light in,
    # its own block and the neighbours its spill reaches (their corners have weight > 0).
    seen_by_line = _reached_by_line(phT, bid | spill, n_u * 8).reshape(n_u, 8, -1)
    lit = np.zeros((uniq.shape[0], phT.shape[0]), dtype=bool)
    for line in range(phT.shape[0]):
        line_mask = np.packbits(seen_by_line[:, :, line], axis=1, bitorder="little")  # (n_u, 1)
        reach = np.concatenate([line_mask[:, 0] != 0, (line_mask[u_of, 0] & _SPILL_SUPERSETS[0, o_of]) != 0])
        lit[inv[reach], line] = True
    slots = grids.slots_for(uniq, lit)  # (uniq, lines)
    table = np.zeros(n_u * 8, dtype=np.int64)  # batch-layout offset of (block, spill offset)
    table[where] = inv << (3 * BLOCK_LOG2)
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
    g = np.subtract(1.0, frac, out=np.empty(frac.shape, dtype=grids.dtype))
    f = frac.astype(grids.dtype, copy=False)
    wxy = [np.multiply(f[0] if a else g[0], f[1] if b else g[1]) for a in (0, 1) for b in (0, 1)]
    w = np.empty((8, n), dtype=grids.dtype)
    for c in range(8):
        np.multiply(wxy[c >> 1], f[2] if c & 1 else g[2], out=w[c])
    corners = flat.reshape(-1)
    scatter(grids, corners >> (3 * BLOCK_LOG2), corners & (BLOCK_VOXELS - 1), slots, phT, w)


def scatter(
    grids: SparseGrids,
    block: np.ndarray,
    local: np.ndarray,
    slots: np.ndarray,
    phT: np.ndarray,
    w: np.ndarray | None = None,
) -> None:
    """pool[slots[block, line] × 512 + local] += photons (× corner weights ``w`` (8, N)), line by line.

    ``block`` and ``local`` (same shape: N, or 8N corners corner-major) are each entry's batch
    block and in-block offset; ``slots`` (batch blocks, n_lines) the pool slot of each batch block
    per line (0, the zero block, where a line has none)."""
    pool = grids.pool
    scratch = np.empty(local.shape[0], dtype=grids.dtype)
    index = np.empty(local.shape[0], dtype=np.int64)
    for line in range(grids.n_lines):
        # A line without light here adds exact zeros: skip it (the spread's one-line deposits and
        # the unspread rest, whose spread lines are zero, would otherwise pay for all three).
        if not phT[line].any():
            continue
        if w is None:
            values = phT[line]
        else:
            values = scratch
            np.multiply(w, phT[line], out=scratch.reshape(w.shape))
        np.take(slots[:, line] << (3 * BLOCK_LOG2), block, out=index)
        index += local
        np.add.at(pool, index, values)
