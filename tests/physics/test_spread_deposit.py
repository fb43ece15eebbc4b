# SPDX-License-Identifier: GPL-3.0-or-later
"""Per-line spread in the voxelizer: red wide, green small, blue none; sound for σ ≪ and ≫ voxel."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from physics import spread
from physics.spread import SPREAD_THRESHOLD
from physics.spread import deposit_spread as _deposit_spread
from physics.voxels import SparseGrids


@pytest.fixture(scope="module")
def table():
    # Built inside the tests, not at import: code run at collection escapes mutation testing.
    return spread.SpreadTable.build("NRLMSIS 2.1 medium")


def chunk_at(altitude_m, n, position=(0.0, 200e3, None)):
    x, y, _ = position
    pos = np.tile([x, y, altitude_m], (n, 1)).astype(np.float64)
    return SimpleNamespace(position=pos, altitude=np.full(n, altitude_m), beam_id=np.arange(n, dtype=np.int64),
                           t=np.full(n, 0.5, np.float32))


def test_point_normals_are_fixed_per_point_whatever_the_chunking():
    beam = np.arange(5000, dtype=np.int64)
    t = np.linspace(0.0, 1.0, 5000).astype(np.float32)
    whole = spread.point_normals(3, beam, t)
    order = np.random.default_rng(0).permutation(5000)
    np.testing.assert_array_equal(spread.point_normals(3, beam[order], t[order]), whole[order])
    np.testing.assert_array_equal(np.concatenate([spread.point_normals(3, beam[:7], t[:7]),
                                                  spread.point_normals(3, beam[7:], t[7:])]), whole)
    assert abs(np.corrcoef(whole.T)[0, 1]) < 0.05 and not np.array_equal(spread.point_normals(4, beam, t), whole)


def test_wide_red_line_spreads_by_its_sigma_and_keeps_every_photon(table):
    voxel = 1000.0
    chunk = chunk_at(300e3, 40_000)
    sigma = table(chunk.altitude[:1])[0]
    assert sigma[2] > 10 * voxel and sigma[0] < SPREAD_THRESHOLD * voxel  # red ≫ voxel, blue ≪ voxel
    grids = SparseGrids(voxel)
    rates = np.tile([1.0, 1.0, 1.0], (40_000, 1))
    rest = _deposit_spread(grids, chunk, rates, table, seed=5)
    grids.add(chunk.position, rest)
    np.testing.assert_allclose(grids.total_photons(), [40_000.0] * 3, rtol=1e-6)
    lo, hi = grids.index_bbox()
    dense = grids.dense(lo, tuple(int(v) for v in hi - lo + 1))  # (lines, x, y, z) VER
    x = (np.arange(dense.shape[1]) + lo[0]) * voxel
    red_x = dense[2].sum(axis=(1, 2))
    std = np.sqrt(np.average((x - x @ red_x / red_x.sum()) ** 2, weights=red_x))
    # Spreads of a voxel or more go in by nearest deposit: it adds a box's variance, voxel²/12.
    assert std == pytest.approx(np.sqrt(sigma[2] ** 2 + voxel**2 / 12.0), rel=0.03)
    blue_x = dense[0].sum(axis=(1, 2))
    assert np.count_nonzero(blue_x) <= 2  # blue stays where it was emitted


def test_narrow_lines_are_deposited_unchanged(table):
    chunk = chunk_at(105e3, 1000)
    assert np.all(table(chunk.altitude) < SPREAD_THRESHOLD * 1000.0)
    rates = np.ones((1000, 3))
    grids = SparseGrids(1000.0)
    assert _deposit_spread(grids, chunk, rates, table, seed=1) is rates and grids.n_blocks == 0
