# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.beams, piece by piece: exact small cases and laws each stage must keep.

tests/physics/test_beams.py checks the literal walk's statistics against the seed's laws and
tests/physics/test_expected_walk.py the expected walk against the literal one; these pin the
pieces under them (the expected power against its definition integrated numerically, the
node count rule, path lengths on the sphere, the lateral frame, ...) on cases small enough to
know the answer exactly, so a wrong sign or bound in one stage fails here by name.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from physics.beams import NODES_PER_STEP, _ExpectedPower, nodes_per_step, plan, simulate, step_from_energy
from physics.params import AuroraParams, BeamParams, GridParams, SheetParams


def _expected_power_by_quadrature(t: np.ndarray, dl: float, n: int = 50_000) -> np.ndarray:
    """E over zeta of the power (/ P_b) the deflection point ending each step (t[i-1], t[i]] takes,
    straight from the literal walk's rule (module Notes) with t_max = 1 - zeta dL: a point at
    t_i <= t_max carries dt_i / t_max; the step within which the walk ends (t_{i-1} <= t_max <
    t_i) carries the rest (t_max - t_{i-1}) / t_max; steps after it nothing. The integrand is
    continuous in t_max, so the midpoint rule over n values of zeta is good to ~1/n^2."""
    zeta = (np.arange(n) + 0.5) / n
    t_max = (1.0 - zeta * dl)[:, None]
    lo, hi = t[None, :-1], t[None, 1:]
    inside = np.where(hi <= t_max, (hi - lo) / t_max, 0.0)
    rest = np.where((lo <= t_max) & (t_max < hi), (t_max - lo) / t_max, 0.0)
    return (inside + rest).mean(axis=0)


# Walks of a few steps: across a = 1 - dL, onto t = 1 exactly and past it, then padding steps
# (wholly past 1) that must carry nothing.
_WALKS = [
    [0.0, 0.3, 0.62, 0.85, 0.9, 0.95, 1.0, 1.1, 1.25],
    [0.0, 0.05, 0.5, 0.88, 0.97, 1.04, 1.3],
    [0.0, 1.2, 1.7],  # one step past the end: the forced first deflection carries all of P_b
    [0.0, 0.45, 0.9, 1.0],
]


@pytest.mark.parametrize("dl", [0.0, 0.1, 0.5, 1.0])
@pytest.mark.parametrize("walk", range(len(_WALKS)))
def test_expected_power_is_the_literal_power_averaged_over_the_end(dl, walk):
    t = np.array(_WALKS[walk])
    ref = _expected_power_by_quadrature(t, dl)
    # a 2-D (beams x steps) input, as the walk passes it: two copies of the walk
    lo, hi = np.tile(t[:-1], (2, 1)), np.tile(t[1:], (2, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning (log of 0, 0 * inf) reaches a bake's console
        got = _ExpectedPower(dl)(lo, hi)
    assert got.shape == lo.shape
    np.testing.assert_allclose(got[0], ref, rtol=0.0, atol=1e-8)
    np.testing.assert_array_equal(got[1], got[0])
    assert got[0].sum() == pytest.approx(1.0, abs=1e-12)  # a walk to t >= 1 deposits exactly P_b
    assert np.all(got[0][t[:-1] >= 1.0] == 0.0)  # padding past the end


@pytest.mark.parametrize("voxel_ratio, nodes", [(0.2, 1), (0.26, 2), (0.95, 2), (1.05, NODES_PER_STEP), (3.0, 4)])
def test_nodes_follow_the_beam_spread_against_the_voxel(voxel_ratio, nodes):
    # The rule (nodes_per_step): sigma = L sin(alpha_D) sqrt(dt / 3), the end spread of a walk of
    # ~2/dt steps of mean square (L dt)^2 / 3 (half per axis); 1 node under a quarter voxel, 2
    # under one voxel, else 4. The ratios sit a few per cent from the bounds.
    L, dt, alpha = 150e3, 1 / 300, 2.5
    sigma = L * math.sin(math.radians(alpha)) * math.sqrt(dt / 3.0)
    assert nodes_per_step(L, dt, alpha, sigma / voxel_ratio) == nodes


def _walk(literal, voxel_m=128.0, seed=5, **beams):
    """A 40 km sheet of 1 km thickness at 200 km (dt = 1/100 keeps the walks short), its plan and
    its points, each beam's points in walk order."""
    sheet = SheetParams(
        points_km=((-20.0, 200.0), (20.0, 200.0)), wavelength_km=20.0, points_per_wave=20, layers=0, thickness_km=1.0
    )
    bp = BeamParams(literal=literal, depth_noise_km=0.0, dt=0.01, **beams)
    p = AuroraParams(seed=seed, sheets=(sheet,), beams=bp, grid=GridParams(voxel_size_m=voxel_m))
    d, plans = plan(p)
    chunks = list(simulate(p))
    cat = {f: np.concatenate([getattr(c, f) for c in chunks]) for f in ("position", "beam_id", "t", "power")}
    order = np.argsort(cat["beam_id"], kind="stable")
    return d, plans[0], {f: v[order] for f, v in cat.items()}


@pytest.mark.parametrize("voxel_m, nodes", [(2000.0, 1), (1000.0, 2), (128.0, 4)])
@pytest.mark.parametrize("dl", [0.0, 1.0])
def test_expected_walk_gives_every_beam_its_power_whatever_its_nodes(voxel_m, nodes, dl):
    _, sp, cat = _walk(False, voxel_m=voxel_m, path_variation=dl)
    assert sp.nodes == nodes
    per_beam = np.bincount(cat["beam_id"] - sp.beam_offset, weights=cat["power"], minlength=sp.beams)
    np.testing.assert_allclose(per_beam, sp.beam_power, rtol=1e-9)
    assert np.all(np.bincount(cat["beam_id"] - sp.beam_offset) % nodes == 0)  # whole steps of m nodes
    assert cat["t"].min() > 0.0 and cat["t"].max() <= 1.0 and (cat["power"] >= 0.0).all()


def test_expected_walk_nodes_lie_at_the_integral_of_cos_theta_along_the_field():
    # s = (P - P0) . d = L (sin a - sin(a - t da)) / da at every node (module Notes), to the
    # rounding of the chunk's float32 t (~6e-8 L)
    a, da = 6.0, 4.0
    d, sp, cat = _walk(False, loss_cone_deg=a, loss_cone_decrease_deg=da, path_variation=0.3)
    src = (cat["beam_id"] - sp.beam_offset) // sp.per_point
    s = np.einsum("ij,j->i", cat["position"] - sp.start[src], d)
    ar, dar = math.radians(a), math.radians(da)
    expect = sp.L[src] * (math.sin(ar) - np.sin(ar - cat["t"].astype(float) * dar)) / dar
    assert np.abs(s - expect).max() < 3e-7 * sp.L.max()


@pytest.mark.parametrize("da", [0.0, 3.0])
def test_expected_walk_spreads_each_step_as_the_literal_walk_does(da):
    # A node of step k sits sigma_k z off the beam's axis, z a standard 2D normal and sigma_k^2 half
    # the sum of the steps' squared lateral lengths, so E|offset|^2 = sum_j E[(L dt xi sin theta_j)^2]
    # = (L dt)^2 / 3 sum_j sin^2(alpha - t_j da), the literal walk's law (test_beams.py), t_j ~ j dt / 2.
    # Averaged over windows of steps (each step's nodes take fresh z), within the first round of
    # steps (176 at dt = 1/100 without path variation) and across into the second.
    alpha = 3.0
    d, sp, cat = _walk(False, loss_cone_deg=alpha, loss_cone_decrease_deg=da, path_variation=0.0, per_point=16)
    m = sp.nodes
    assert m == 4 and sp.steps_per_round == 176
    bid = cat["beam_id"]
    first = np.flatnonzero(np.concatenate([[True], bid[1:] != bid[:-1]]))
    counts = np.diff(np.append(first, bid.size))
    src = (bid - sp.beam_offset) // sp.per_point
    rel = cat["position"] - sp.start[src]
    lateral = rel - np.outer(rel @ d, d)
    r2 = np.einsum("ij,ij->i", lateral, lateral)
    law = np.cumsum(np.sin(np.radians(alpha - np.arange(1, 191) * sp.dt / 2 * da)) ** 2) * sp.dt**2 / 3
    for k0, k1 in ((1, 20), (90, 110), (150, 176), (177, 190)):
        ok = first[counts >= k1 * m]  # beams that get to step k1
        per_step = r2[ok[:, None] + np.arange(k1 * m)].reshape(ok.size, k1, m).mean(axis=2)
        ratio = (per_step[:, k0 - 1 :] / law[k0 - 1 : k1]).mean(axis=1) / sp.L[src[ok]] ** 2
        # 4 standard errors of the mean over beams, plus 1.5 % for the beams cut short by k1 (their
        # steps were smaller) and the t_j ~ j dt / 2 reading
        se = ratio.std() / math.sqrt(ratio.size)
        assert ratio.mean() == pytest.approx(1.0, abs=4 * se + 0.015), (k0, k1, ratio.mean(), se)


def test_expected_walk_keeps_the_literal_light_centroid_along_the_path():
    # The literal walk emits a step's energy at its end, dt/3 on average past where it was lost; the
    # expected walk's nodes tile each step and are moved on by dt/3, so a beam's power-weighted mean t
    # is the same on average. Without path variation it is 1/2 + dt/3 + O(dt^2) for both: per beam
    # it varies by ~4e-4 (the sum of squared steps), so 4 standard errors of the difference of the
    # means are ~5e-5; the ends (the last step, within dt of t = 1) are treated differently by
    # O(dt^2) = 1e-4. A lag of dt/4 instead of dt/3 moves it by dt/12 = 8e-4.
    def centroids(literal):
        _, sp, cat = _walk(literal, path_variation=0.0)
        b = cat["beam_id"] - sp.beam_offset
        return np.bincount(b, weights=cat["power"] * cat["t"]) / np.bincount(b, weights=cat["power"])

    lit, exp = centroids(True), centroids(False)
    se = math.sqrt(lit.var() / lit.size + exp.var() / exp.size)
    assert abs(exp.mean() - lit.mean()) < 4 * se + 1e-4
    assert exp.mean() == pytest.approx(0.5 + 0.01 / 3, abs=3e-4)


@pytest.mark.parametrize("literal", [True, False])
def test_reused_output_arrays_give_the_points_fresh_ones_do(literal):
    # walk(reuse=True), the bake's consumer, writes every round into one set of arrays sized for the
    # largest round; used at once (copied here), its chunks are the points of simulate's fresh arrays.
    from physics.beams import walk

    _, sp, ref = _walk(literal, path_variation=0.3, per_point=2)
    sheet = SheetParams(
        points_km=((-20.0, 200.0), (20.0, 200.0)), wavelength_km=20.0, points_per_wave=20, layers=0, thickness_km=1.0
    )
    bp = BeamParams(literal=literal, depth_noise_km=0.0, dt=0.01, path_variation=0.3, per_point=2)
    p = AuroraParams(seed=5, sheets=(sheet,), beams=bp, grid=GridParams(voxel_size_m=128.0))
    d, plans = plan(p)
    got = [
        {f: getattr(c, f).copy() for f in ("position", "beam_id", "t", "power")}
        for c in walk(plans, d, bp, p.seed, reuse=True)
    ]
    cat = {f: np.concatenate([g[f] for g in got]) for f in got[0]}
    order = np.argsort(cat["beam_id"], kind="stable")
    for f in ref:
        np.testing.assert_array_equal(cat[f][order], ref[f])


@pytest.mark.parametrize("literal", [True, False])
def test_each_beam_carries_its_start_points_share_of_the_light_along_the_sheet(literal):
    # With brightness along the sheet (weights of mean 1 over the start points), a beam's power is
    # the sheet's power per beam times its start point's weight, and the sheet keeps Q A.
    sheet = SheetParams(
        points_km=((-20.0, 200.0), (20.0, 200.0)),
        wavelength_km=20.0,
        points_per_wave=20,
        layers=0,
        thickness_km=1.0,
        brightness_variation=0.8,
        brightness_scale_km=5.0,
    )
    bp = BeamParams(literal=literal, depth_noise_km=0.0, dt=0.05, per_point=2)
    p = AuroraParams(seed=5, sheets=(sheet,), beams=bp)
    _, plans = plan(p)
    sp = plans[0]
    weight = sp.geometry.weight
    assert weight is not None and weight.std() > 0.1
    chunks = list(simulate(p))
    bid = np.concatenate([c.beam_id for c in chunks]) - sp.beam_offset
    per_beam = np.bincount(bid, weights=np.concatenate([c.power for c in chunks]), minlength=sp.beams)
    np.testing.assert_allclose(per_beam, sp.beam_power * weight[np.arange(sp.beams) // sp.per_point], rtol=1e-9)
    assert per_beam.sum() == pytest.approx(sp.beam_power * sp.beams, rel=1e-9)


def test_plan_gives_the_nominal_geometry_of_a_drifting_exposure():
    # plan() is the nominal (t = 0) geometry, not the first instant of the exposure: with 4 km of
    # drift over an 8 s shutter (4 time samples) its start points are those of the same aurora at rest.
    from physics.params import with_overrides

    base = AuroraParams(seed=5)
    moving = with_overrides(base, {"grid.shutter_s": 8.0, "sheet.drift_kms": [0.0, 0.5]})
    _, still = plan(base)
    _, nominal = plan(moving)
    assert len(still) == len(nominal)
    for a, b in zip(still, nominal):
        np.testing.assert_array_equal(a.start, b.start)


def test_the_step_is_capped_at_the_whole_path():
    # dt = min(1, 1/N(E)): under 1/30 keV an electron makes fewer than one collision on its path
    assert step_from_energy(0.02) == 1.0
    assert step_from_energy(1 / 30) == pytest.approx(1.0)
    assert step_from_energy(0.05) == pytest.approx(2 / 3)


def test_expected_walk_offsets_follow_the_shifted_r2_lattice():
    # Pair p of a beam's nodes sits at +-sigma z_p, z_p = R_p e^{i psi_p}, (psi_p / 2 pi, F(R_p)) the
    # p-th point of the R2 lattice shifted by the beam's own uniform (u, v) (module Notes): one pair
    # on, the azimuth turns by 2 pi / rho (to the 4096 directions' resolution); the start azimuth is
    # independent of the radii; and each offset component is normal (E|x| / sqrt(E x^2) = sqrt(2/pi)).
    from physics.frame import orthonormal_basis

    d, sp, cat = _walk(False, loss_cone_deg=3.0, loss_cone_decrease_deg=0.0, path_variation=0.0, per_point=16)
    assert sp.nodes == 4  # step 1 holds pairs 0 and 1
    bid = cat["beam_id"]
    first = np.flatnonzero(np.concatenate([[True], bid[1:] != bid[:-1]]))
    src = (bid - sp.beam_offset) // sp.per_point
    rel = cat["position"] - sp.start[src]
    lateral = rel - np.outer(rel @ d, d)
    e1, e2 = orthonormal_basis(d)
    psi = np.arctan2(lateral @ e2, lateral @ e1)
    r = np.linalg.norm(lateral, axis=1)
    p0, p1 = first, first + 2  # the + node of pairs 0 and 1
    turn = np.mod(psi[p1] - psi[p0], 2 * np.pi) / (2 * np.pi)
    np.testing.assert_allclose(turn, 1.0 / 1.32471795724474602596 % 1.0, atol=2.0 / 4096)
    np.testing.assert_allclose(psi[first + 1], psi[p0] - np.pi * np.sign(psi[p0]), atol=1e-4)  # -z
    start = np.mod(psi[p0], 2 * np.pi)
    ratio = np.log(r[p1] / r[p0])
    assert abs(np.corrcoef(start, ratio)[0, 1]) < 4 / math.sqrt(first.size)
    # a node's offset components, each N(0, sigma^2): over steps 50-60 (sigma nearly the same there)
    rows = (first[:, None] + np.arange(50 * 4, 60 * 4)).ravel()
    for axis in range(3):
        if axis == int(np.argmax(np.abs(d))):
            continue
        x = lateral[rows, axis] / np.sqrt(np.mean(lateral[rows, axis] ** 2))
        assert np.mean(np.abs(x)) == pytest.approx(math.sqrt(2 / math.pi), abs=0.03)
