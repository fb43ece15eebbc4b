# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.voxels.SparseGrids: conservation, centres, sparsity, bad input."""

import numpy as np
import pytest

from physics import voxels
from physics.voxels import SparseGrids


def _points(n=20000, seed=0):
    rng = np.random.default_rng(seed)
    pos = rng.normal(0.0, 2000.0, (n, 3)) + [5e3, 2e5, 110e3]
    ph = rng.random((n, 3)) * [1.0, 5.0, 0.5]
    return pos, ph


@pytest.mark.parametrize("deposit", ["trilinear", "nearest"])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_photon_conservation(deposit, dtype):
    pos, ph = _points()
    g = SparseGrids(250.0, deposit=deposit, dtype=dtype)
    for a in range(0, len(pos), 3000):  # several chunks
        g.add(pos[a : a + 3000], ph[a : a + 3000])
    total_in = ph.sum(axis=0)
    np.testing.assert_allclose(g.input_photons, total_in, rtol=1e-12)
    np.testing.assert_allclose(g.total_photons(), total_in, rtol=1e-5)
    # sum of VER x voxel volume over the blocks == photons
    ver_sum = sum(v.sum(axis=(1, 2, 3), dtype=np.float64) for _, v in g.blocks())
    np.testing.assert_allclose(ver_sum * g.voxel_volume_cm3, total_in, rtol=1e-5)
    assert g.n_points == len(pos)


def test_chunking_does_not_change_result():
    pos, ph = _points(5000)
    a, b = SparseGrids(300.0), SparseGrids(300.0)
    a.add(pos, ph)
    for i in range(0, 5000, 777):
        b.add(pos[i : i + 777], ph[i : i + 777])
    lo, hi = a.index_bbox()
    np.testing.assert_allclose(a.dense(lo, hi - lo + 1), b.dense(lo, hi - lo + 1), rtol=1e-5, atol=1e-30)


def test_nearest_voxel_centre_convention():
    dx = 100.0
    g = SparseGrids(dx, deposit="nearest")
    # voxel (3, -2, 1000) has its centre at (300, -200, 100000) and spans +-50 m
    pts = np.array([[300.0, -200.0, 100000.0], [349.9, -249.9, 99950.1], [250.1, -150.1, 100049.9]])
    g.add(pts, np.ones((3, 3)))
    assert g.active_voxel_count() == 1
    d = g.dense((3, -2, 1000), (1, 1, 1))
    assert d[1, 0, 0, 0] == pytest.approx(3.0 / g.voxel_volume_cm3, rel=1e-6)
    np.testing.assert_allclose(g.voxel_centre_m((3, -2, 1000)), [300.0, -200.0, 100000.0])
    # 350 m is the boundary: it belongs to the next voxel
    g.add(np.array([[350.0, -200.0, 100000.0]]), np.ones((1, 3)))
    assert g.dense((4, -2, 1000), (1, 1, 1))[0, 0, 0, 0] > 0


def test_trilinear_weights_and_centroid():
    dx = 10.0
    g = SparseGrids(dx, n_lines=1)
    p = np.array([[12.5, -7.5, 31.0]])  # fractions (0.25, 0.25, 0.1) from voxel (1, -1, 3)
    g.add(p, np.array([[8.0]]))
    d = g.dense((1, -1, 3), (2, 2, 2))[0] * g.voxel_volume_cm3
    assert d.sum() == pytest.approx(8.0, rel=1e-6)
    assert d[0, 0, 0] == pytest.approx(8 * 0.75 * 0.75 * 0.9, rel=1e-6)
    assert d[1, 1, 1] == pytest.approx(8 * 0.25 * 0.25 * 0.1, rel=1e-5)
    idx = np.stack(np.meshgrid(*[np.arange(2)] * 3, indexing="ij"), -1) + [1, -1, 3]
    centroid = (d[..., None] * g.voxel_centre_m(idx)).sum(axis=(0, 1, 2)) / d.sum()
    np.testing.assert_allclose(centroid, p[0], atol=1e-4)


def test_trilinear_across_block_boundary_negative_coords():
    g = SparseGrids(1.0, n_lines=1)
    g.add(np.array([[-0.5, 7.5, 15.5]]), np.array([[1.0]]))  # straddles blocks on all axes
    assert g.n_blocks == 8
    assert g.active_voxel_count() == 8
    assert g.total_photons()[0] == pytest.approx(1.0, rel=1e-6)


def test_sparse_memory_thin_long_line():
    # 1000 km long, 1 voxel thick line at 50 m voxels: the bounding box (20 000 x 1 x 1
    # voxels but 8^3 blocks) allocates ~2 500 blocks; a dense box of the beams' 3D
    # extent (1000 km x 20 km x 20 km) would be 1.6e11 voxels.
    x = np.linspace(-500e3, 500e3, 400_000)
    pos = np.stack([x, 0.02 * x, 110e3 + 0.02 * x], axis=1)
    g = SparseGrids(50.0, deposit="nearest")
    g.add(pos, np.ones((len(x), 3)))
    lo, hi = g.index_bbox()
    bbox_voxels = float(np.prod(hi - lo + 1))
    allocated_voxels = g.n_blocks * 512
    assert allocated_voxels < 1e-3 * bbox_voxels
    assert g.nbytes < 64e6
    np.testing.assert_allclose(g.total_photons(), len(x), rtol=1e-5)


def test_zero_and_dark_points_and_empty():
    g = SparseGrids(100.0)
    g.add(np.empty((0, 3)), np.empty((0, 3)))
    assert g.n_blocks == 0 and g.active_voxel_count() == 0 and g.index_bbox() is None
    assert list(g.blocks()) == []
    assert g.total_photons().tolist() == [0.0, 0.0, 0.0]
    # dark points with NaN positions are ignored (no light to place)
    g.add(np.array([[np.nan, 0, 0], [0, 0, 0]]), np.zeros((2, 3)))
    assert g.n_blocks == 0 and g.n_points == 2
    assert g.dense((0, 0, 0), (2, 2, 2)).shape == (3, 2, 2, 2)


def test_bad_input():
    g = SparseGrids(100.0)
    with pytest.raises(ValueError, match="position_m"):
        g.add(np.zeros((2, 2)), np.ones((2, 3)))
    with pytest.raises(ValueError, match="photons_per_s"):
        g.add(np.zeros((2, 3)), np.ones((2, 2)))
    with pytest.raises(ValueError, match="photons_per_s"):
        g.add(np.zeros((1, 3)), np.array([[1.0, -1.0, 0.0]]))
    with pytest.raises(ValueError, match="photons_per_s"):
        g.add(np.zeros((1, 3)), np.array([[np.inf, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="photons_per_s"):
        g.add(np.zeros((1, 3)), np.array([[np.nan, 0.0, 0.0]]))
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match="non-finite"):
            g.add(np.array([[0.0, bad, 0.0]]), np.ones((1, 3)))
    with pytest.raises(ValueError, match="voxel size"):
        SparseGrids(0.001).add(np.array([[1e5, 0, 0]]), np.ones((1, 3)))
    assert g.n_blocks == 0  # nothing deposited by the failed calls
    for v in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="voxel_size_m"):
            SparseGrids(v)
    with pytest.raises(ValueError, match="deposit"):
        SparseGrids(1.0, deposit="cubic")


def test_deterministic():
    pos, ph = _points(3000, seed=4)
    a, b = SparseGrids(200.0), SparseGrids(200.0)
    a.add(pos, ph)
    b.add(pos, ph)
    for (oa, va), (ob, vb) in zip(a.blocks(), b.blocks()):
        assert (oa == ob).all() and np.array_equal(va, vb)


def _brute_force(pos, ph, dx, deposit):
    """Reference deposit, float64, one point at a time: (index of the first voxel, dense photons).

    Fractions come from the grids' own index arithmetic (p / Δ + 2^23, whose rounding sets
    them to ~2e-9), so float64 grids match to rounding.
    """
    offset = voxels._INDEX_OFFSET + (0.5 if deposit == "nearest" else 0.0)
    u = pos * (1.0 / dx) + offset
    i0 = np.floor(u).astype(np.int64)
    u -= voxels._INDEX_OFFSET
    i0 -= voxels._INDEX_OFFSET
    lo = i0.min(axis=0)
    out = np.zeros((ph.shape[1],) + tuple(i0.max(axis=0) - lo + 2))
    for p in range(len(pos)):
        if deposit == "nearest":
            out[(slice(None),) + tuple(i0[p] - lo)] += ph[p]
            continue
        f = u[p] - i0[p]
        for c in range(8):
            d = np.array([(c >> 2) & 1, (c >> 1) & 1, c & 1])
            w = np.prod(np.where(d == 1, f, 1.0 - f))
            out[(slice(None),) + tuple(i0[p] + d - lo)] += ph[p] * w
    return lo, out


@pytest.mark.parametrize("deposit", ["trilinear", "nearest"])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("batch", [None, 97])
def test_matches_point_by_point_deposit(deposit, dtype, batch, monkeypatch):
    # Beam-like runs of points straddling block faces on every axis (negative indices too),
    # points on voxel centres and faces (fractions exactly 0), dark points with NaN
    # positions, several chunks; with batch=97 each chunk is deposited in several batches.
    if batch is not None:
        from physics import scatter

        monkeypatch.setattr(scatter, "BATCH_POINTS", batch)
    rng = np.random.default_rng(7)
    dx = 2.0
    starts = rng.uniform(-40.0, 40.0, (60, 3))
    pos = (starts[:, None, :] + rng.normal(0.0, 1.5, (60, 25, 3)).cumsum(axis=1)).reshape(-1, 3)
    pos[::7] = np.round(pos[::7] / dx) * dx
    pos[3::11, 1] = np.round(pos[3::11, 1] / dx) * dx
    ph = rng.random((len(pos), 3)) * [1.0, 3.0, 0.2]
    ph[5::13] = 0.0
    pos[5::26] = np.nan
    g = SparseGrids(dx, deposit=deposit, dtype=dtype)
    for a in range(0, len(pos), 400):
        g.add(pos[a : a + 400], ph[a : a + 400])
    lit = ph.sum(axis=1) > 0
    lo, ref = _brute_force(pos[lit], ph[lit], dx, deposit)
    got = g.dense(lo, ref.shape[1:]) * g.voxel_volume_cm3
    rtol = 1e-12 if dtype == np.float64 else 2e-6
    np.testing.assert_allclose(got, ref, rtol=rtol, atol=0.0)
    assert g.active_voxel_count() == np.count_nonzero(ref.any(axis=0))
    # every allocated block holds light, and nothing lies outside the reference box
    assert all(v.any() for _, v in g.blocks())
    np.testing.assert_allclose(g.total_photons(), ref.sum(axis=(1, 2, 3)), rtol=1e-6 if dtype == np.float32 else 1e-12)


def test_trilinear_zero_fraction_at_block_face_allocates_no_neighbour():
    g = SparseGrids(1.0, n_lines=1)
    g.add(np.array([[7.0, 15.0, -1.0]]), np.array([[2.0]]))  # voxel centre, in-block offset 7 on all axes
    assert g.n_blocks == 1 and g.active_voxel_count() == 1
    assert g.dense((7, 15, -1), (1, 1, 1))[0, 0, 0, 0] * g.voxel_volume_cm3 == pytest.approx(2.0, rel=1e-6)


# -- field-aligned grids (a frame: voxels along B longer than across) ---------------------------

B_TILTED = np.array([0.17, -0.14, -0.975])  # downward, ~77° inclination, some declination


def test_field_aligned_frame_is_orthogonal_right_handed_and_along_b_pointing_up():
    from physics.voxels import field_aligned_frame

    f = field_aligned_frame(B_TILTED, 4.0)
    b = B_TILTED / np.linalg.norm(B_TILTED)
    np.testing.assert_allclose(f[:, 2], -4.0 * b)  # the third axis along B, upward, 4 edges long
    np.testing.assert_allclose(f.T @ f, np.diag([1.0, 1.0, 16.0]), atol=1e-12)
    assert np.linalg.det(f) == pytest.approx(4.0)
    assert field_aligned_frame(B_TILTED, 1.0) is None  # cubic: the grids as without a frame
    horizontal = field_aligned_frame(np.array([0.0, -1.0, 0.0]), 2.0)  # a horizontal (equatorial) field
    assert np.linalg.det(horizontal) == pytest.approx(2.0) and horizontal[1, 2] == pytest.approx(2.0)
    for bad in (0.5, 65.0, float("nan")):
        with pytest.raises(ValueError, match="along = .* valid range \\[1, 64\\]"):
            field_aligned_frame(B_TILTED, bad)
    with pytest.raises(ValueError, match="field"):
        field_aligned_frame(np.zeros(3), 4.0)


def test_field_aligned_deposit_conserves_light_and_keeps_the_centroid():
    from physics.voxels import field_aligned_frame

    rng = np.random.default_rng(3)
    frame = field_aligned_frame(B_TILTED, 4.0)
    g = SparseGrids(100.0, frame=frame)
    pts = rng.normal(size=(5000, 3)) * [3000.0, 3000.0, 20000.0] + [1e4, -5e3, 110e3]
    ph = rng.random((5000, 3))
    g.add(pts, ph)
    assert g.voxel_volume_cm3 == pytest.approx(4.0 * (100.0 * 100.0) ** 3)
    np.testing.assert_allclose(g.total_photons(), ph.sum(axis=0), rtol=1e-5)
    lo, hi = g.index_bbox()
    d = g.dense(lo, tuple(hi - lo + 1))[0] * g.voxel_volume_cm3
    idx = np.stack(np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(lo, hi)], indexing="ij"), -1)
    centroid = (d[..., None] * g.voxel_centre_m(idx)).sum(axis=(0, 1, 2)) / d.sum()
    expected = (ph[:, 0, None] * pts).sum(axis=0) / ph[:, 0].sum()
    np.testing.assert_allclose(centroid, expected, atol=1e-3)  # trilinear moves no centroid
    # the index space follows the field: a point moved 400 m along B moves one index along axis 3
    p0 = np.array([[1e4, -5e3, 110e3]])
    b_up = -B_TILTED / np.linalg.norm(B_TILTED)
    np.testing.assert_allclose(g.world_to_index(p0 + 400.0 * b_up) - g.world_to_index(p0), [[0.0, 0.0, 1.0]], atol=1e-9)
    np.testing.assert_allclose(g.voxel_centre_m(g.world_to_index(p0)), p0, atol=1e-6)


def test_field_aligned_grids_use_fewer_blocks_for_a_field_line():
    from physics.voxels import field_aligned_frame

    b_up = -B_TILTED / np.linalg.norm(B_TILTED)
    line = np.array([0.0, 0.0, 100e3]) + np.linspace(0.0, 150e3, 20000)[:, None] * b_up
    cubic, aligned = SparseGrids(100.0), SparseGrids(100.0, frame=field_aligned_frame(B_TILTED, 8.0))
    for g in (cubic, aligned):
        g.add(line, np.ones((len(line), 3)))
    assert aligned.n_blocks * 8 <= cubic.n_blocks


def test_frame_is_checked_and_merge_needs_the_same_frame():
    from physics.voxels import field_aligned_frame

    for bad in (np.zeros((3, 3)), np.eye(2), np.full((3, 3), np.nan)):
        with pytest.raises(ValueError, match="frame = .* invalid"):
            SparseGrids(100.0, frame=bad)
    assert not SparseGrids(100.0, frame=np.eye(3)).has_frame
    a, b = SparseGrids(100.0, frame=field_aligned_frame(B_TILTED, 4.0)), SparseGrids(100.0)
    with pytest.raises(ValueError, match="same voxel_size_m and frame"):
        a.merge(b)


def test_memory_guard_refuses_field_aligned_grids_with_a_clear_message():
    from physics.voxels import GridMemoryError, field_aligned_frame

    g = SparseGrids(100.0, frame=field_aligned_frame(B_TILTED, 4.0), memory_limit_mb=0.05)
    pts = np.random.default_rng(1).uniform(-5e4, 5e4, size=(20000, 3)) + [0.0, 0.0, 2e5]
    with pytest.raises(
        GridMemoryError,
        match=r"voxel_size_m = 100 m needs more than the grids' memory limit of 0.05 MB .*800 x 800 x 3200 m",
    ):
        g.add(pts, np.ones((len(pts), 3)))


# -- column brightness, merging, clearing, sampling ---------------------------------------------


def _columns_from_pool(g):
    """{(i, j): column in R}, summed here from the pool in float64: photons/s over the third index
    of each (i, j), over the voxel volume V, times the rise |F[2, 2]| dz of a voxel (dz in cm;
    1 R = 1e6 photons cm^-2 s^-1)."""
    out: dict = {}
    for origin, slots in zip(g.block_origins(), g.slots, strict=True):
        block = g.pool.reshape(-1, 512)[slots].astype(np.float64)  # (lines, 512): slot 0 is zeros
        col = block.reshape(g.n_lines, 8, 8, 8).sum(axis=3)
        for a in range(8):
            for b in range(8):
                key = (int(origin[0] + a), int(origin[1] + b))
                out[key] = out.get(key, 0.0) + col[:, a, b]
    scale = abs(g.frame[2, 2]) * g.voxel_size_m * 100.0 / (g.voxel_volume_cm3 * 1e6)
    return {k: v * scale for k, v in out.items() if np.any(v)}


def test_vertical_columns_of_a_slab_are_its_emission_times_its_thickness():
    # 10 x 10 columns of 24 voxels each (three blocks high, starting mid-block), every voxel
    # 2 photons/s of line 0 and 6 of line 2: VER (2, 0, 6) / dV, column VER x 24 dz
    dx = 50.0
    g = SparseGrids(dx, deposit="nearest", dtype=np.float64)
    i, j, k = np.meshgrid(np.arange(-3, 7), np.arange(5, 15), np.arange(4, 28), indexing="ij")
    centres = np.stack([i, j, k], -1).reshape(-1, 3) * dx
    g.add(centres, np.tile([2.0, 0.0, 6.0], (len(centres), 1)))
    ij, col = g.vertical_columns_rayleigh()
    assert ij.dtype == np.int64 and ij.shape == (100, 2) and col.shape == (100, 3)
    assert sorted(map(tuple, ij.tolist())) == sorted((a, b) for a in range(-3, 7) for b in range(5, 15))
    dz_cm = dx * 100.0
    expect = np.array([2.0, 0.0, 6.0]) / g.voxel_volume_cm3 * 24 * dz_cm / 1e6
    np.testing.assert_allclose(col, np.tile(expect, (100, 1)), rtol=1e-12)
    one = SparseGrids(dx, n_lines=1, deposit="nearest")
    one.add(np.array([[100.0, 50.0, 1e5]]), np.array([[3.0]]))  # one block, one column
    ij1, col1 = one.vertical_columns_rayleigh()
    assert ij1.tolist() == [[2, 1]] and col1[0, 0] == pytest.approx(3.0 / one.voxel_volume_cm3 * dz_cm / 1e6, rel=1e-7)
    empty_ij, empty_col = SparseGrids(dx, n_lines=2).vertical_columns_rayleigh()
    assert empty_ij.shape == (0, 2) and empty_ij.dtype == np.int64 and empty_col.shape == (0, 2)


@pytest.mark.parametrize("aligned, keys_at_a_time", [(False, None), (True, None), (False, 3), (True, 7)])
def test_vertical_columns_sum_each_column_of_the_dense_grids(aligned, keys_at_a_time, monkeypatch):
    from physics.voxels import field_aligned_frame

    if keys_at_a_time is not None:  # whole-grid readers go a few keys at a time: columns cut across reads
        monkeypatch.setattr(voxels, "_KEYS_AT_A_TIME", keys_at_a_time)
    frame = field_aligned_frame(B_TILTED, 4.0) if aligned else None
    pos, ph = _points(4000, seed=2)
    ph[:, 1] = 0.0  # a dark line
    g = SparseGrids(400.0, frame=frame)
    g.add(pos, ph)
    ij, col = g.vertical_columns_rayleigh()
    expect = _columns_from_pool(g)
    assert len(ij) == len(expect) and len(set(map(tuple, ij.tolist()))) == len(ij)
    for (a, b), c in zip(ij.tolist(), col, strict=True):
        np.testing.assert_allclose(c, expect[(a, b)], rtol=1e-12, atol=0.0)  # float64 sums of the float32 voxels
    assert np.all(col[:, 1] == 0.0) and np.all(col.any(axis=1))
    # the columns hold every photon: a column of voxels of volume V, each rising h = |F22| dz,
    # holds (R x 1e6) V / h photons/s
    rise_cm = abs(g.frame[2, 2]) * g.voxel_size_m * 100.0
    np.testing.assert_allclose(col.sum(axis=0) * 1e6 * g.voxel_volume_cm3 / rise_cm, g.total_photons(), rtol=1e-5)
    # voxels lit in any line and in each, counted over the same reads
    assert g.active_voxel_count() == sum(int(np.count_nonzero(ver.any(axis=0))) for _, ver in g.blocks())
    per_line = [sum(int(np.count_nonzero(ver[line])) for _, ver in g.blocks()) for line in range(3)]
    assert [g.active_voxel_count(line) for line in range(3)] == per_line and per_line[1] == 0


def test_merge_adds_the_other_grids_as_if_their_points_were_added_here():
    pos, ph = _points(6000, seed=5)
    whole = SparseGrids(300.0, dtype=np.float64)
    whole.add(pos, ph)
    a, b = SparseGrids(300.0, dtype=np.float64), SparseGrids(300.0, dtype=np.float64)
    a.add(pos[:2500], ph[:2500])
    b.add(pos[2500:], ph[2500:])
    a.merge(b)
    assert a.n_points == 6000 and a.n_blocks == whole.n_blocks
    np.testing.assert_allclose(a.input_photons, ph.sum(axis=0), rtol=1e-12)
    lo, hi = whole.index_bbox()
    np.testing.assert_allclose(a.dense(lo, hi - lo + 1), whole.dense(lo, hi - lo + 1), rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(a.keys, whole.keys)
    # merging empty grids changes nothing; b is left as it was
    before = a.dense(lo, hi - lo + 1)
    a.merge(SparseGrids(300.0, dtype=np.float64))
    np.testing.assert_array_equal(a.dense(lo, hi - lo + 1), before)
    assert a.n_points == 6000 and b.n_points == 3500
    with pytest.raises(ValueError, match=r"^merge needs grids of the same voxel_size_m and frame$"):
        a.merge(SparseGrids(301.0))


def test_merge_blocks_takes_blocks_by_slot_and_refuses_past_the_memory_limit():
    from physics.voxels import GridMemoryError

    src = SparseGrids(100.0, n_lines=1, dtype=np.float64)
    # three blocks, added one at a time out of key order: slots and key order differ
    for p, v in (((5000.0, 0.0, 0.0), 1.0), ((-5000.0, 0.0, 0.0), 2.0), ((0.0, 0.0, 0.0), 4.0)):
        src.add(np.array([p]), np.array([[v]]))
    assert not np.array_equal(src.slots[:, 0], np.arange(1, 4))  # slot 0 is the zero block
    dst = SparseGrids(100.0, n_lines=1, dtype=np.float64)
    dst.merge_blocks(src.keys, src.slots, src.pool[: src.pool_rows * 512], n_points=3, input_photons=np.array([7.0]))
    for p, v in (((5000.0, 0.0, 0.0), 1.0), ((-5000.0, 0.0, 0.0), 2.0), ((0.0, 0.0, 0.0), 4.0)):
        idx = np.round(np.array(p) / 100.0).astype(int)
        assert dst.dense(idx, (1, 1, 1))[0, 0, 0, 0] * dst.voxel_volume_cm3 == pytest.approx(v, rel=1e-12)
    assert dst.n_points == 3 and dst.input_photons.tolist() == [7.0]
    # float32 blocks merge into float64 grids (converted), and the counts are kept without them
    dst.merge_blocks(src.keys, src.slots, src.pool[: src.pool_rows * 512].astype(np.float32))
    assert dst.total_photons()[0] == pytest.approx(14.0, rel=1e-6) and dst.n_points == 3
    # past the limit: GridMemoryError, nothing added
    small = SparseGrids(100.0, n_lines=1, dtype=np.float64, memory_limit_mb=3 * 512 * 8 / 1e6)
    with pytest.raises(GridMemoryError, match="memory limit"):  # 3 blocks and the zero block: 4 > 3
        small.merge_blocks(src.keys, src.slots, src.pool[: src.pool_rows * 512], n_points=3)
    assert small.n_blocks == 0 and small.n_points == 0 and small.total_photons()[0] == 0.0


def test_clear_empties_the_grids_and_keeps_the_pool():
    pos, ph = _points(3000, seed=6)
    g = SparseGrids(200.0)
    g.add(pos, ph)
    nbytes = g.nbytes
    g.clear()
    assert g.n_blocks == 0 and g.n_points == 0 and g.index_bbox() is None
    assert g.input_photons.tolist() == [0.0, 0.0, 0.0] and g.total_photons().tolist() == [0.0, 0.0, 0.0]
    assert g.keys.shape == (0,) and g.slots.shape == (0, 3) and g.keys.dtype == np.int64
    assert g.nbytes >= nbytes - 16 * 3000 and not g.pool.any()  # the pool kept, and zero
    # refilled with other points, the grids are those of fresh grids
    pos2, ph2 = _points(2000, seed=7)
    g.add(pos2, ph2)
    fresh = SparseGrids(200.0)
    fresh.add(pos2, ph2)
    np.testing.assert_array_equal(g.keys, fresh.keys)
    np.testing.assert_array_equal(g.slots, fresh.slots)  # the same slots: the zero block first again
    assert g.n_points == 2000 and g.n_line_blocks == fresh.n_line_blocks and g.pool_rows == fresh.pool_rows
    np.testing.assert_array_equal(g.input_photons, fresh.input_photons)
    for (oa, va), (ob, vb) in zip(g.blocks(), fresh.blocks(), strict=True):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(va, vb)


def test_sample_reads_the_voxel_values_at_their_centres():
    g = SparseGrids(100.0, n_lines=2, deposit="nearest", dtype=np.float64)
    g.add(np.array([[300.0, -200.0, 1e5], [400.0, -200.0, 1e5]]), np.array([[1.0, 2.0], [3.0, 0.0]]))
    got = g.sample(np.array([[300.0, -200.0, 1e5], [350.0, -200.0, 1e5], [0.0, 0.0, 0.0]]))
    v = 1.0 / g.voxel_volume_cm3
    np.testing.assert_allclose(got, [[1.0 * v, 2.0 * v], [2.0 * v, 1.0 * v], [0.0, 0.0]], rtol=1e-12)


# -- the constructor's checks, the index range's ends, the pool's growth and its limit ----------


def test_constructor_refuses_bad_lines_dtypes_and_limits_naming_them():
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match=r"^n_lines = .* is invalid: it must be an integer >= 1$"):
            SparseGrids(100.0, n_lines=bad)
    for bad in (np.int32, np.float16, np.complex128):
        with pytest.raises(ValueError, match=r"^dtype = .* is invalid: it must be float32 or float64$"):
            SparseGrids(100.0, dtype=bad)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"^memory_limit_mb = .* is out of range; valid range \(0, inf\) or None$"):
            SparseGrids(100.0, memory_limit_mb=bad)
    g = SparseGrids(100.0, memory_limit_mb=np.float32(0.5))
    assert g.memory_limit_mb == 0.5 and type(g.memory_limit_mb) is float
    assert SparseGrids(100.0).memory_limit_mb is None
    # an empty grid holds nothing, in its storage type
    for dtype in (np.float32, np.float64):
        e = SparseGrids(100.0, dtype=dtype)
        assert e.dtype == np.dtype(dtype) and e.pool.dtype == np.dtype(dtype) and e.nbytes == 0
    assert SparseGrids(100.0).dtype == np.float32  # the VDB files' type by default


def test_the_index_range_is_usable_to_its_last_voxel_and_refused_past_it():
    half = voxels.INDEX_OFFSET
    for deposit, inside, outside in (
        # trilinear needs the voxel above too: u = x + 2^23 must lie in [0, 2^24 - 1)
        ("trilinear", (-half, half - 1.5), (-half - 1e-3, half - 1.0)),
        # nearest: u = x + 2^23 + 1/2 in [0, 2^24)
        ("nearest", (-half - 0.5, half - 0.75), (-half - 0.5 - 1e-3, half - 0.5)),
    ):
        g = SparseGrids(1.0, n_lines=1, deposit=deposit, dtype=np.float64)
        for x in inside:
            g.add(np.array([[x, 0.0, 0.0]]), np.array([[1.0]]))
        assert g.total_photons()[0] == pytest.approx(2.0, rel=1e-12)
        lo, hi = g.index_bbox()
        assert lo[0] == -half and hi[0] == half - 1  # the first and the last voxel of the range
        for x in outside:
            with pytest.raises(
                ValueError,
                match=r"^positions reach beyond ±8\.389e\+06 m, the index range at voxel_size_m = 1 m; use a larger voxel size$",
            ):
                g.add(np.array([[x, 0.0, 0.0]]), np.array([[1.0]]))
    with pytest.raises(ValueError, match=r"^position_m has non-finite values at points that carry light$"):
        SparseGrids(1.0).add(np.array([[np.nan, 0.0, 0.0]]), np.ones((1, 3)))
    with pytest.raises(ValueError, match=r"beyond ±8389 m, the index range at voxel_size_m = 0\.001 m"):
        SparseGrids(0.001).add(np.array([[1e5, 0.0, 0.0]]), np.ones((1, 3)))


def _block_points(n):
    """n points in n distinct blocks (16 m blocks of 2 m voxels), one photon/s each."""
    return np.stack([np.arange(n) * 16.0, np.zeros(n), np.zeros(n)], axis=1), np.ones((n, 3))


def test_the_pool_grows_when_full_and_never_past_its_limit():
    block_bytes = 512 * 4  # one line's float32 block
    g = SparseGrids(2.0)
    pos, ph = _block_points(200)
    g.add(pos[:10], ph[:10])  # 10 positions x 3 lines and the zero block: 31 of the first 64
    first = g.pool.size
    assert first == 64 * 512
    g.add(pos[10:21], ph[10:21])  # exactly fills what the first growth reserved
    assert g.pool.size == first and g.n_line_blocks == 63
    sizes = {g.pool.size}
    for i in range(21, 200):  # one position at a time: the pool grows by doubling, a few times only
        g.add(pos[i : i + 1], ph[i : i + 1])
        sizes.add(g.pool.size)
    assert sizes == {64 * 512 << k for k in range(5)} and g.n_blocks == 200 and g.n_line_blocks == 600
    assert g.pool.dtype == np.float32
    # a limit just under eleven one-line blocks holds three positions (and the zero block), and
    # refuses the fourth with the message
    limited = SparseGrids(2.0, memory_limit_mb=(11 * block_bytes - 0.01) / 1e6)
    limited.add(pos[:3], ph[:3])
    assert limited.n_blocks == 3 and limited.pool.nbytes <= 10 * block_bytes
    with pytest.raises(
        voxels.GridMemoryError,
        match=r"^voxel_size_m = 2 m needs more than the grids' memory limit of 0\.022528 MB \(12 one-line blocks of "
        r"16 m and growing\); use a larger voxel size \(or more Voxel Pixels when it comes from the camera\), or "
        r"voxels longer along the field \(grid\.along_field\)$",
    ):
        limited.add(pos[3:4], ph[3:4])
    assert limited.n_blocks == 3 and limited.total_photons().tolist() == [3.0, 3.0, 3.0]
    # a line without light takes no memory: nine positions of one line fit where three of three did
    lines_apart = SparseGrids(2.0, memory_limit_mb=(11 * block_bytes - 0.01) / 1e6)
    only_red = np.zeros((9, 3))
    only_red[:, 2] = 1.0
    lines_apart.add(pos[:9], only_red)
    assert lines_apart.n_blocks == 9 and lines_apart.line_block_counts().tolist() == [0, 0, 9]
    # float64 grids of one line: the limit counts their own block size
    one = SparseGrids(2.0, n_lines=1, dtype=np.float64, memory_limit_mb=3 * 512 * 8 / 1e6)
    one.add(pos[:2], ph[:2, :1])
    with pytest.raises(voxels.GridMemoryError):
        one.add(pos[2:3], ph[2:3, :1])


# -- add: input types, dark points, per-call deposit; read-out types and boxes -------------------


def test_float32_input_is_deposited_at_its_exact_values():
    pos, ph = _points(3000, seed=8)
    p32, ph32 = pos.astype(np.float32), ph.astype(np.float32)
    a, b = SparseGrids(250.0, dtype=np.float64), SparseGrids(250.0, dtype=np.float64)
    a.add(p32, ph32)
    b.add(p32.astype(np.float64), ph32.astype(np.float64))
    np.testing.assert_array_equal(a.input_photons, b.input_photons)
    np.testing.assert_array_equal(a.keys, b.keys)
    lo, hi = b.index_bbox()
    np.testing.assert_array_equal(a.dense(lo, hi - lo + 1), b.dense(lo, hi - lo + 1))


def test_dark_points_anywhere_in_a_chunk_leave_the_lit_ones_and_are_counted():
    g = SparseGrids(100.0, n_lines=2, dtype=np.float64)
    pos = np.array([[np.nan, 0.0, 0.0], [100.0, 0.0, 0.0], [1e30, 0.0, 0.0], [200.0, 0.0, 0.0]])
    ph = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    g.add(pos, ph)  # the first point is dark
    assert g.total_photons().tolist() == [3.0, 0.0] and g.n_points == 4
    assert g.active_voxel_count() == 2 and g.active_voxel_count(0) == 2 and g.active_voxel_count(1) == 0
    g.add(pos[[0, 2]], ph[[0, 2]])  # a chunk of dark points only
    assert g.n_points == 6 and g.total_photons().tolist() == [3.0, 0.0]


def test_add_names_what_is_wrong():
    g = SparseGrids(100.0)
    with pytest.raises(ValueError, match=r"^photons_per_s must have shape \(5, 3\), got \(5, 2\)$"):
        g.add(np.zeros((5, 3)), np.ones((5, 2)))
    with pytest.raises(ValueError, match=r"^photons_per_s must be finite and >= 0 for every point$"):
        g.add(np.zeros((1, 3)), -np.ones((1, 3)))
    with pytest.raises(ValueError, match=r"^deposit = 'cubic' is invalid; valid: 'trilinear', 'nearest'$"):
        g.add(np.zeros((1, 3)), np.ones((1, 3)), deposit="cubic")
    with pytest.raises(ValueError, match=r"^shape = \(-1, 1, 1\) is invalid: sizes must be >= 0$"):
        g.dense((0, 0, 0), (-1, 1, 1))


def test_read_out_types_are_documented_ones():
    g = SparseGrids(100.0, dtype=np.float64)
    g.add(*_points(500))
    assert all(v.dtype == np.float32 and v.flags.c_contiguous for _, v in g.blocks())  # the VDB files' type
    f32 = SparseGrids(100.0)
    f32.add(*_points(500))
    assert f32.total_photons().dtype == np.float64
    rows = f32.pool.reshape(-1, 512)
    by_line = [rows[f32.slots[:, line]].astype(np.float64).sum() for line in range(3)]
    np.testing.assert_allclose(f32.total_photons(), by_line, rtol=1e-12)
    idx = np.array([[123457.3, -7.1, 3.7]], dtype=np.float32)
    np.testing.assert_array_equal(g.voxel_centre_m(idx), idx.astype(np.float64) * 100.0)
    assert g.dense((0, 0, 0), (0, 2, 2)).shape == (3, 0, 2, 2)


def test_dense_boxes_are_slices_of_the_whole_box_and_the_bbox_is_exact():
    g = SparseGrids(10.0, n_lines=1, deposit="nearest", dtype=np.float64)
    rng = np.random.default_rng(12)
    idx = rng.integers(-37, 43, size=(300, 3))  # extremes mid-block (the blocks start at multiples of 8)
    g.add(idx * 10.0, rng.random((300, 1)) + 0.1)
    lo, hi = g.index_bbox()
    np.testing.assert_array_equal(lo, idx.min(axis=0))
    np.testing.assert_array_equal(hi, idx.max(axis=0))
    whole = g.dense(lo, tuple(hi - lo + 1))
    for _ in range(30):
        a = rng.integers(-50, 40, 3)
        size = rng.integers(0, 30, 3)
        box = g.dense(a, tuple(size))
        ref = np.zeros((1,) + tuple(size))
        # the part of the box inside the whole box, copied from it
        s0, s1 = np.maximum(a, lo), np.minimum(a + size, hi + 1)
        if np.all(s1 > s0):
            ref[(slice(None),) + tuple(slice(x - y, z - y) for x, z, y in zip(s0, s1, a))] = whole[
                (slice(None),) + tuple(slice(x - y, z - y) for x, z, y in zip(s0, s1, lo))
            ]
        np.testing.assert_array_equal(box, ref)


# -- frames: their construction, what the grids make of them -----------------------------------


def test_field_aligned_frame_orients_every_field_the_documented_way():
    from physics.voxels import field_aligned_frame

    # the third axis points up, or (horizontal fields) east, or (along the meridian) north
    for field, up in (
        ([0.0, 0.0, -2.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 0.5], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([0.0, -3.0, 0.0], [0.0, 1.0, 0.0]),
        ([-0.6, -0.8, 0.0], [0.6, 0.8, 0.0]),
        ([-0.6, 0.8, 0.0], [0.6, -0.8, 0.0]),
        ([0.6, 0.8, 0.0], [0.6, 0.8, 0.0]),
        ([0.6, -0.8, 0.0], [0.6, -0.8, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 1.0, 0.0]),
    ):
        f = field_aligned_frame(np.array([field]), 3.0)  # any shape of 3 numbers
        # float32 input is read at its values
        f32 = np.float32(field)
        np.testing.assert_array_equal(field_aligned_frame(f32, 3.0), field_aligned_frame(f32.astype(np.float64), 3.0))
        np.testing.assert_allclose(f[:, 2], 3.0 * np.array(up), atol=1e-15)
        np.testing.assert_allclose(f.T @ f, np.diag([1.0, 1.0, 9.0]), atol=1e-12)
        assert np.linalg.det(f) == pytest.approx(3.0)  # right-handed
        assert not np.signbit(f[f == 0.0]).any()  # no negative zeros
    # e1 is the world axis least parallel to b, made perpendicular to it: X unless b is near X
    b = B_TILTED / np.linalg.norm(B_TILTED)
    f = field_aligned_frame(B_TILTED, 2.0)
    x = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(f[:, 0], (x - (x @ b) * b) / np.linalg.norm(x - (x @ b) * b), atol=1e-15)
    near_x = np.array([0.95, 0.1, -0.2])
    f = field_aligned_frame(near_x, 2.0)
    bx = -near_x / np.linalg.norm(near_x)
    y = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(f[:, 0], (y - (y @ bx) * bx) / np.linalg.norm(y - (y @ bx) * bx), atol=1e-15)
    np.testing.assert_allclose(f[:, 1], np.cross(bx, f[:, 0]), atol=1e-15)
    assert field_aligned_frame(B_TILTED, 64.0)[:, 2] @ b == pytest.approx(-64.0)  # the largest is valid
    with pytest.raises(ValueError, match=r"^along = 0\.5 is out of range; valid range \[1, 64\] voxel edges$"):
        field_aligned_frame(B_TILTED, 0.5)
    for bad in ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [np.inf, 0.0, 1.0]):
        with pytest.raises(ValueError, match=r"^field = \[.*\] is invalid: it must be a finite non-zero vector$"):
            field_aligned_frame(np.array(bad), 2.0)


def test_grids_with_a_frame_map_index_and_world_both_ways():
    from physics.voxels import field_aligned_frame

    frame = field_aligned_frame(B_TILTED, 4.0)
    given = frame.copy()
    g = SparseGrids(50.0, frame=given)
    given[:] = 0.0  # the grids keep their own copy
    assert g.has_frame and np.array_equal(g.frame, frame)
    with pytest.raises(ValueError):
        g.frame[0, 0] = 2.0  # read-only
    m = g.index_to_world
    np.testing.assert_array_equal(m[:3, :3], frame * 50.0)
    np.testing.assert_array_equal(m[3], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(m[:3, 3], 0.0)
    np.testing.assert_allclose(g.edges_m, [50.0, 50.0, 200.0], rtol=1e-12)
    assert g.voxel_volume_cm3 == pytest.approx(4.0 * 5000.0**3, rel=1e-12)
    idx = np.array([[3.0, -2.0, 7.5], [0.25, 1.0, -4.0]])
    np.testing.assert_allclose(g.voxel_centre_m(idx), idx @ (frame * 50.0).T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(g.world_to_index(g.voxel_centre_m(idx)), idx, rtol=0, atol=1e-12)
    fine = SparseGrids(0.12345, frame=frame)  # edges to the millimetre
    assert repr(fine).endswith("edges_m=[0.123, 0.123, 0.494])")
    assert repr(g) == (
        "SparseGrids(voxel_size_m=50, n_lines=3, deposit='trilinear', blocks=0, line_blocks=0, points=0, "
        "edges_m=[50.0, 50.0, 200.0])"
    )
    # without a frame: the identity (read-only), cubic edges, a plain scale
    c = SparseGrids(50.0)
    assert not c.has_frame and np.array_equal(c.frame, np.eye(3)) and not c.frame.flags.writeable
    assert c.voxel_volume_cm3 == 5000.0**3
    np.testing.assert_array_equal(c.index_to_world, np.diag([50.0, 50.0, 50.0, 1.0]))
    np.testing.assert_array_equal(c.edges_m, [50.0, 50.0, 50.0])
    assert repr(c) == "SparseGrids(voxel_size_m=50, n_lines=3, deposit='trilinear', blocks=0, line_blocks=0, points=0)"
    # a left-handed frame is a frame: its volume is |det F|
    flip = SparseGrids(10.0, frame=np.diag([1.0, -1.0, 2.0]))
    assert flip.voxel_volume_cm3 == pytest.approx(2.0 * 1000.0**3)
    with pytest.raises(
        ValueError,
        match=r"^frame = \[\[1\.0, 0\.0, 0\.0\], \[0\.0, 1\.0, 0\.0\], \[0\.0, 0\.0, 1e-07\]\] is invalid: "
        r"it must be a finite 3x3 matrix with \|det\| >= 1e-6$",
    ):
        SparseGrids(10.0, frame=np.diag([1.0, 1.0, 1e-7]))
    # a float32 frame is read at its values: the grids of the same frame in float64
    f32 = frame.astype(np.float32)
    a, b = SparseGrids(50.0, frame=f32), SparseGrids(50.0, frame=f32.astype(np.float64))
    pts = np.array([[1234.5, -777.7, 105e3], [-3e3, 2e3, 140e3]])
    np.testing.assert_array_equal(a.world_to_index(pts), b.world_to_index(pts))
    # float32 positions too
    p32 = pts.astype(np.float32)
    np.testing.assert_array_equal(g.world_to_index(p32), g.world_to_index(p32.astype(np.float64)))
    np.testing.assert_array_equal(c.world_to_index(p32), p32.astype(np.float64) * (1.0 / 50.0))
    SparseGrids(10.0, frame=np.diag([1.0, 1.0, 1e-6]))  # the smallest accepted


def test_reserve_is_a_capacity_hint_capped_at_the_limit_that_changes_no_voxel():
    rng = np.random.default_rng(5)
    pos = rng.normal(size=(3000, 3)) * [20e3, 5e3, 10e3] + [0.0, 0.0, 150e3]
    rates = rng.random((3000, 3))
    plain, hinted = SparseGrids(250.0, memory_limit_mb=20.0), SparseGrids(250.0, memory_limit_mb=20.0)
    hinted.add(pos[:1000], rates[:1000])
    used = hinted.n_blocks
    hinted.reserve(used - 1)  # less than it holds: nothing shrinks, nothing is lost
    assert hinted.n_blocks == used
    hinted.reserve(10**9)  # far past the limit: capped, not refused
    block_bytes = voxels.BLOCK_VOXELS * 4  # one float32 line
    tables = hinted.keys.nbytes + hinted.slots.nbytes
    # the pool is the whole limit, to within the one block the floor leaves over
    assert 20.0e6 - block_bytes < hinted.nbytes - tables <= 20.0e6
    hinted.add(pos[1000:], rates[1000:])
    plain.add(pos[:1000], rates[:1000])
    plain.add(pos[1000:], rates[1000:])
    assert np.array_equal(plain.keys, hinted.keys)
    lo, hi = plain.index_bbox()
    shape = tuple(int(s) for s in hi - lo + 1)
    assert np.array_equal(plain.dense(lo, shape), hinted.dense(lo, shape))
    with pytest.raises(voxels.GridMemoryError, match="memory limit"):
        hinted.add(rng.uniform(-3e6, 3e6, (5000, 3)) * [1, 1, 0] + [0, 0, 150e3], np.ones((5000, 3)))


# -- per-line blocks: each line allocates only the blocks it lights ------------------------------


def _line_alone(pos, ph, line, deposit, dtype=np.float32):
    """One-line grids fed only ``line``'s light of the points (the blocks that line lights)."""
    g = SparseGrids(250.0, n_lines=1, deposit=deposit, dtype=dtype)
    for a in range(0, len(pos), 3000):
        g.add(pos[a : a + 3000], ph[a : a + 3000, line : line + 1])
    return g


@pytest.mark.parametrize("deposit", ["trilinear", "nearest"])
def test_each_line_holds_exactly_the_blocks_it_lights_with_the_values_it_would_alone(deposit):
    pos, ph = _points(12000, seed=21)
    # Lines lit in different places: blue only west of x = 5 km, red everywhere but in a band of
    # green-only points, and some points dark in every line; points on block faces and corners
    # (fractions 0 on one or more axes, spills along one to three axes) are included.
    ph[pos[:, 0] > 5e3, 0] = 0.0
    band = np.abs(pos[:, 1] - 2e5) < 800.0
    ph[band, 2] = 0.0
    ph[band, 0] = 0.0
    ph[::97] = 0.0
    pos[:300] = np.round(pos[:300] / 2000.0) * 2000.0 + [0.0, 0.0, 250.0 * 7]  # on block faces
    g = SparseGrids(250.0, deposit=deposit)
    for a in range(0, len(pos), 3000):
        g.add(pos[a : a + 3000], ph[a : a + 3000])
    counts = g.line_block_counts()
    assert counts[0] < counts[2] and counts.sum() == g.n_line_blocks < 3 * g.n_blocks  # the saving itself
    rows = g.pool.reshape(-1, 512)
    assert not rows[0].any()  # the shared zero block stays zero
    for line in range(3):
        alone = _line_alone(pos, ph, line, deposit)
        np.testing.assert_array_equal(g.keys[g.line_keys(line)], alone.keys)  # no block it does not light
        np.testing.assert_array_equal(rows[g.line_slots(line)], alone.pool.reshape(-1, 512)[alone.slots[:, 0]])
        assert rows[g.line_slots(line)].any(axis=1).all()  # every block it holds has light
    # merged from task grids (one per 3000 points, as a bake's tasks): the same blocks per line
    merged = SparseGrids(250.0, deposit=deposit)
    for a in range(0, len(pos), 3000):
        part = SparseGrids(250.0, deposit=deposit)
        part.add(pos[a : a + 3000], ph[a : a + 3000])
        merged.merge(part)
    np.testing.assert_array_equal(merged.keys, g.keys)
    np.testing.assert_array_equal(merged.line_block_counts(), counts)
    for line in range(3):
        np.testing.assert_array_equal(merged.keys[merged.line_keys(line)], g.keys[g.line_keys(line)])


def test_a_line_block_added_where_other_lines_have_blocks_is_read_back_everywhere():
    # blue first, red later at the same position: red's block joins the key blue made
    g = SparseGrids(100.0, deposit="nearest")
    p = np.array([[0.0, 0.0, 100e3]])
    g.add(p, np.array([[1.0, 0.0, 0.0]]))
    assert g.line_block_counts().tolist() == [1, 0, 0] and g.slots.tolist() == [[1, 0, 0]]
    before = g.sample(p)
    g.add(p, np.array([[0.0, 0.0, 3.0]]))
    assert g.n_blocks == 1 and g.line_block_counts().tolist() == [1, 0, 1] and g.slots.tolist() == [[1, 0, 2]]
    cm3 = g.voxel_volume_cm3
    np.testing.assert_allclose(g.sample(p)[0] * cm3, [1.0, 0.0, 3.0], rtol=1e-6)  # the sampler sees the new block
    assert before[0, 2] == 0.0
    assert g.total_photons().tolist() == [1.0, 0.0, 3.0] and g.active_voxel_count() == 1
    assert [g.active_voxel_count(line) for line in range(3)] == [1, 0, 1]
    (origin, ver), *_ = list(g.blocks())
    assert ver[:, 0, 0, 0].tolist() == pytest.approx([1.0 / cm3, 0.0, 3.0 / cm3])
    np.testing.assert_allclose(g.dense(origin, (8, 8, 8))[:, 0, 0, 0] * cm3, [1.0, 0.0, 3.0], rtol=1e-6)


def test_slots_for_allocates_only_the_lines_marked_and_numbers_new_blocks_in_key_then_line_order():
    g = SparseGrids(100.0)
    keys = np.array([5, 9, 40], dtype=np.int64)
    lit = np.array([[True, False, True], [False, False, False], [False, True, False]])
    slots = g.slots_for(keys, lit)
    # a key no line marks gets no block and stays out of the table; the others in (key, line) order
    assert slots.tolist() == [[1, 0, 2], [0, 0, 0], [0, 3, 0]]
    assert g.keys.tolist() == [5, 40] and g.slots.tolist() == [[1, 0, 2], [0, 3, 0]] and g.n_line_blocks == 3
    # known keys keep their blocks; a line marked where it has none gets one; None marks every line
    again = g.slots_for(np.array([5, 40], dtype=np.int64), np.array([[True, True, False], [False, True, False]]))
    assert again.tolist() == [[1, 4, 2], [0, 3, 0]] and g.slots.tolist() == [[1, 4, 2], [0, 3, 0]]
    every = g.slots_for(np.array([40, 41], dtype=np.int64))
    assert every.tolist() == [[5, 3, 6], [7, 8, 9]] and g.keys.tolist() == [5, 40, 41] and g.n_line_blocks == 9
    assert g.pool_rows == 10 and not g.pool.any()


def _drained(g, rows):
    """Every (line, origin) -> block drain hands out, checking each comes out once."""
    out = {}
    sizes = []
    for line, origins, blocks in g.drain(rows):
        assert origins.shape == (blocks.shape[0], 3) and blocks.shape[1] == voxels.BLOCK_VOXELS
        keys = [tuple(o) for o in origins.tolist()]
        assert keys == sorted(keys)  # key order within a window
        for key, block in zip(keys, blocks):
            assert (line, key) not in out
            out[line, key] = block.copy()
        sizes.append(g.nbytes)
    return out, sizes


@pytest.mark.parametrize("rows", [1, 5, 64, 10**6, None])
def test_drain_hands_out_every_block_once_and_frees_the_pool_as_it_goes(rows, monkeypatch):
    monkeypatch.setattr(voxels, "DRAIN_ROWS", 9)  # rows=None: drain's default, read when it runs
    g = SparseGrids(250.0)
    # the pool's first blocks: the red alone, at a key that later blocks sort before
    g.add(np.array([[9e4, 2e5, 110e3], [9e4, 2.1e5, 110e3]]), np.array([[0.0, 0.0, 2.0], [0.0, 3.0, 0.0]]))
    g.add(*_points(30000, seed=4))
    rows_used = g.n_line_blocks
    want = {}
    scale = g.voxel_volume_cm3
    for origin, ver in g.blocks():
        for line in range(3):
            has = g.slots[np.flatnonzero((g.block_origins() == origin).all(axis=1))[0], line] > 0
            if has:
                want[line, tuple(origin.tolist())] = ver[line].reshape(-1) * scale
    lines = g.line_block_counts().tolist()
    start = g.nbytes
    got, sizes = _drained(g, rows)
    assert sorted(got) == sorted(want) and len(got) == sum(lines)
    for key, block in want.items():
        np.testing.assert_allclose(got[key], block, rtol=1e-6)
    # the pool shrinks window by window (a drain that kept it whole would hold it to the end)
    assert all(later <= earlier for earlier, later in zip([start, *sizes], sizes))
    if rows_used > 2 * (rows or 9):
        assert len(sizes) > 2 and sizes[-1] < start / 2
    assert g.n_blocks == 0 and g.nbytes == 0 and g.active_voxel_count() == 0 and list(g.blocks()) == []
    assert g.n_points == 0 and g.n_line_blocks == 0 and g.pool.dtype == np.float32 and not g.input_photons.any()
    pos, ph = _points(100, seed=5)
    g.add(pos, ph)  # and the grids take light afterwards as new ones do
    fresh = SparseGrids(250.0)
    fresh.add(pos, ph)
    assert g.n_line_blocks == fresh.n_line_blocks == int(g.line_block_counts().sum())
    assert g.active_voxel_count() == fresh.active_voxel_count() and g.n_points == 100
    np.testing.assert_array_equal(g.total_photons(), fresh.total_photons())


def test_drain_of_empty_grids_yields_nothing():
    g = SparseGrids(250.0)
    assert list(g.drain()) == [] and g.n_blocks == 0
    g.add(np.array([[np.nan, 0.0, 0.0]]), np.zeros((1, 3)))  # a dark point: no block
    assert list(g.drain(1)) == [] and g.n_points == 0


def test_drain_with_the_pool_viewed_elsewhere_keeps_it_whole_and_gives_the_same_blocks():
    a, b = SparseGrids(250.0), SparseGrids(250.0)
    a.add(*_points(5000, seed=6))
    b.add(*_points(5000, seed=6))
    view = b.pool  # an outside view: the pool cannot shrink under it
    held = b.nbytes
    got_a, _ = _drained(a, 16)
    got_b, sizes_b = _drained(b, 16)
    assert all(size == held for size in sizes_b[:-1])
    assert got_a.keys() == got_b.keys() and all(np.array_equal(got_a[k], got_b[k]) for k in got_a)
    assert view.size >= 512 and b.n_blocks == 0


@pytest.mark.parametrize("rows", [0, -3, 2.5, True, "8"])
def test_drain_refuses_a_bad_window_naming_it(rows):
    g = SparseGrids(250.0)
    g.add(*_points(100))
    with pytest.raises(ValueError, match=r"rows = .* valid range: an integer >= 1"):
        next(g.drain(rows))
    assert g.n_blocks > 0  # nothing taken
