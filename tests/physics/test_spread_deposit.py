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


@pytest.fixture
def table():
    # Built inside each test, not at import or once per module: mutation testing maps a function
    # to the tests that ran it, and code run at collection (or in another test) escapes it.
    return spread.SpreadTable.build("NRLMSIS 2.1 medium")


def chunk_at(altitude_m, n, position=(0.0, 200e3, None)):
    x, y, _ = position
    pos = np.tile([x, y, altitude_m], (n, 1)).astype(np.float64)
    return SimpleNamespace(
        position=pos,
        altitude=np.full(n, altitude_m),
        beam_id=np.arange(n, dtype=np.int64),
        t=np.full(n, 0.5, np.float32),
    )


def test_point_normals_are_fixed_per_point_whatever_the_chunking():
    beam = np.arange(5000, dtype=np.int64)
    t = np.linspace(0.0, 1.0, 5000).astype(np.float32)
    whole = spread.point_normals(3, beam, t)
    order = np.random.default_rng(0).permutation(5000)
    np.testing.assert_array_equal(spread.point_normals(3, beam[order], t[order]), whole[order])
    np.testing.assert_array_equal(
        np.concatenate([spread.point_normals(3, beam[:7], t[:7]), spread.point_normals(3, beam[7:], t[7:])]), whole
    )
    assert abs(np.corrcoef(whole.T)[0, 1]) < 0.05 and not np.array_equal(spread.point_normals(4, beam, t), whole)
    # t is hashed as the float32 the beams store, whatever array type it comes in
    np.testing.assert_array_equal(spread.point_normals(3, beam, t.astype(np.float64)), whole)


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


def _splitmix64_reference(state: int) -> int:
    """SplitMix64's output for one state, in Python integers (Steele, Lea & Flood 2014)."""
    mask = (1 << 64) - 1
    z = (state + 0x9E3779B97F4A7C15) & mask
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    return z ^ (z >> 31)


def test_point_hash_is_splitmix64_bit_for_bit():
    # The spread's normals are part of the grids' bit-for-bit determinism across versions:
    # the hash is pinned to SplitMix64 (its first output from state 0 is 0xE220A8397B1DCDAF).
    states = [0, 1, 0x9E3779B97F4A7C15, 2**63 + 12345, 2**64 - 1]
    got = spread._splitmix64(np.array(states, dtype=np.uint64))
    assert int(got[0]) == 0xE220A8397B1DCDAF
    assert [int(v) for v in got] == [_splitmix64_reference(s) for s in states]


def test_oxygen_diffusion_is_chapman_enskog_over_blancs_law():
    # Rigid spheres, first Chapman-Enskog approximation (Chapman & Cowling 1970, §10.3):
    # D_Oj = 3 / (8 n d²) · sqrt(k T / (2π μ)); Blanc's law 1/D = Σ_j x_j / D_Oj.
    from physics.atmosphere import atmosphere, atmosphere_at
    from physics.constants import BOLTZMANN

    table = atmosphere("NRLMSIS 2.1 medium")
    z = np.array([100e3, 180e3, 350e3])
    n_n2, n_o2, n_o, t = atmosphere_at(z, table)
    species = (
        (n_n2, spread.MASS_N2, spread.DIAMETER_N2),
        (n_o2, spread.MASS_O2, spread.DIAMETER_O2),
        (n_o, spread.MASS_O, spread.DIAMETER_O),
    )
    n = n_n2 + n_o2 + n_o
    inverse = 0.0
    for n_j, m_j, d_j in species:
        mu = spread.MASS_O * m_j / (spread.MASS_O + m_j)
        d = (spread.DIAMETER_O + d_j) / 2.0
        d_oj = 3.0 / (8.0 * n * d**2) * np.sqrt(BOLTZMANN * t / (2.0 * np.pi * mu))
        inverse = inverse + (n_j / n) / d_oj
    np.testing.assert_allclose(spread.diffusion_coefficient_O(z, table), 1.0 / inverse, rtol=1e-12)
    outside = np.array([0.0, 60e3, 600e3, np.nan])  # no gas tabulated: zero, never NaN
    np.testing.assert_array_equal(spread.diffusion_coefficient_O(outside, table), 0.0)


def _point_normals_reference(seed: int, beam: int, t: float) -> list[float]:
    """physics.spread.point_normals for one point, in Python integers and math (no numpy hashing)."""
    import math
    import struct

    mask = (1 << 64) - 1
    key = _splitmix64_reference((beam & mask) ^ _splitmix64_reference(seed & mask))
    key = _splitmix64_reference(key ^ struct.unpack("<I", struct.pack("<f", t))[0])
    out = []
    for axis in range(3):
        a = _splitmix64_reference((key + 2 * axis + 1) & mask)
        b = _splitmix64_reference((key + 2 * axis + 2) & mask)
        u1 = ((a >> 11) + 1.0) * 2.0**-53  # (0, 1]
        u2 = (b >> 11) * 2.0**-53
        out.append(math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2))
    return out


def test_point_normals_are_box_muller_on_the_hashed_point():
    beam = np.array([0, 1, 7, 123_456_789], dtype=np.int64)
    t = np.array([0.0, 0.25, 0.5, 1.0], dtype=np.float32)
    expected = [_point_normals_reference(11, int(b), float(v)) for b, v in zip(beam, t)]
    np.testing.assert_allclose(spread.point_normals(11, beam, t), expected, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("name", ["NRLMSIS 2.1 high", "USSA 1976"])
def test_spread_follows_the_atmosphere_it_is_given(name):
    # Every function honours its table (the default is NRLMSIS 2.1 medium): another gives other values.
    from physics.atmosphere import atmosphere

    z = np.array([110e3, 250e3])
    for fn in (spread.effective_lifetime, spread.diffusion_coefficient_O, spread.diffusion_sigma):
        other, default = fn(z, atmosphere(name)), fn(z)
        np.testing.assert_array_equal(fn(z, name), other)
        assert not np.allclose(other, default, rtol=1e-3), fn.__name__
    built = spread.SpreadTable.build(name)
    assert not np.allclose(built(z), spread.SpreadTable.build()(z), rtol=1e-3)


def test_sigma_is_the_diffusion_length_over_the_lifetime():
    # σ = sqrt(2 D τ) per axis: the rms displacement of a random walk after τ.
    z = np.array([100e3, 150e3, 300e3])
    d = spread.diffusion_coefficient_O(z, "NRLMSIS 2.1 low")
    tau = spread.effective_lifetime(z, "NRLMSIS 2.1 low")
    np.testing.assert_allclose(
        spread.diffusion_sigma(z, "NRLMSIS 2.1 low"), np.sqrt(2.0 * d[:, None] * tau), rtol=1e-14
    )


def test_spread_table_nodes_and_edges(table):
    # The default table has a node every 250 m over the atmosphere's 70-500 km: a lookup there is
    # diffusion_sigma exactly; the first and last nodes are inside, beyond them or not finite is zero.
    nodes = np.array([70e3, 70.25e3, 74.25e3, 213.5e3, 500e3])
    np.testing.assert_array_equal(table(nodes), spread.diffusion_sigma(nodes, "NRLMSIS 2.1 medium"))
    assert np.all(table(nodes[[0, -1]]) > 0)
    outside = np.array([69.8e3, 500.2e3, np.nan, np.inf, -np.inf])
    np.testing.assert_array_equal(table(outside), 0.0)


def test_each_point_spreads_only_its_wide_lines(table):
    # 300 km: red (sigma 20 km) and green (2 km) wide at 1 km voxels, blue not; 100 km: none wide.
    voxel = 1000.0
    high, low = chunk_at(300e3, 10), chunk_at(100e3, 10)
    chunk = SimpleNamespace(**{k: np.concatenate([getattr(high, k), getattr(low, k)]) for k in vars(high)})
    chunk.beam_id = np.arange(20, dtype=np.int64)
    rates = np.ones((20, 3))
    rates[:10, 1] = 0.0  # green is wide up there but has no light: the red must still spread
    grids = SparseGrids(voxel)
    rest = _deposit_spread(grids, chunk, rates, table, seed=2)
    np.testing.assert_array_equal(rest[:10], [[1.0, 0.0, 0.0]] * 10)  # red (and no green) moved out
    np.testing.assert_array_equal(rest[10:], rates[10:])  # 100 km: nothing wide, nothing moved
    np.testing.assert_allclose(grids.total_photons(), [0.0, 0.0, 10.0], rtol=1e-6)


def test_each_point_of_a_beam_gets_its_own_displacement(table):
    # Two deflection points of one beam at one place: their red goes to independent places
    # (drawn from beam and t), so with sigma = 20 km on 1 km voxels, two voxels.
    chunk = chunk_at(300e3, 2)
    chunk.beam_id = np.zeros(2, dtype=np.int64)
    chunk.t = np.array([0.2, 0.7], np.float32)
    grids = SparseGrids(1000.0)
    _deposit_spread(grids, chunk, np.array([[0.0, 0.0, 1.0]] * 2), table, seed=9)
    lo, hi = grids.index_bbox()
    assert np.count_nonzero(grids.dense(lo, tuple(int(v) for v in hi - lo + 1))[2]) == 2


def test_spreads_below_a_voxel_go_in_trilinear_whatever_the_grids_deposit(table):
    # Green at 300 km: sigma 2.1 km, between the threshold (0.25 voxel) and one 3 km voxel:
    # a sub-voxel Gaussian, deposited trilinear (smooth) even into nearest-deposit grids.
    voxel = 3000.0
    sigma = table(np.array([300e3]))[0, 1]
    assert SPREAD_THRESHOLD * voxel < sigma < voxel
    chunk = chunk_at(300e3, 1)
    grids = SparseGrids(voxel, deposit="nearest")
    _deposit_spread(grids, chunk, np.array([[0.0, 1.0, 0.0]]), table, seed=4)
    lo, hi = grids.index_bbox()
    dense = grids.dense(lo, tuple(int(v) for v in hi - lo + 1))[1]
    assert np.count_nonzero(dense) == 8  # one point, its trilinear corners
    np.testing.assert_allclose(grids.total_photons()[1], 1.0, rtol=1e-6)


def test_lifetimes_without_collisions_are_one_over_the_einstein_a():
    # High up, collisions stop: an excited state lives 1/sum(A) of its transitions (seed §4:
    # ~110 s for O(1D), ~0.7 s for O(1S) with older A values; here the chemistry's A's).
    from physics import chemistry

    tau = spread.effective_lifetime(np.array([300e3, 500e3]), "NRLMSIS 2.1 low")
    assert tau[0, 1] == pytest.approx(1.0 / (chemistry.A_5577 + chemistry.A_2972), rel=1e-3)
    assert tau[1, 2] == pytest.approx(1.0 / (chemistry.A_6300 + chemistry.A_6364), rel=0.01)
    assert tau[0, 0] < 1e-6  # 427.8 is prompt


def test_float32_altitudes_pick_the_nodes_of_their_float64_values(table):
    z32 = np.random.default_rng(6).uniform(70e3, 500e3, 50_000).astype(np.float32)
    np.testing.assert_array_equal(table(z32), table(z32.astype(np.float64)))
