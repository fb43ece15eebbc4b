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

from physics.beams import (
    BLOCK_POINTS,
    MAX_NODES_PER_STEP,
    NODES_PER_STEP,
    SAMPLE_NOISE,
    TARGET_BEAM_NOISE,
    _ExpectedPower,
    nodes_per_step,
    plan,
    simulate,
    step_from_energy,
)
from physics.params import AuroraParams, BeamParams, FieldParams, GridParams, SheetParams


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


def _params(literal, voxel_m=128.0, seed=5, **beams):
    """A 40 km sheet of 1 km thickness at 200 km, 80 start points 500 m apart (dt = 1/100 keeps the
    walks short)."""
    sheet = SheetParams(
        points_km=((-20.0, 200.0), (20.0, 200.0)), wavelength_km=20.0, points_per_wave=20, layers=0, thickness_km=1.0
    )
    bp = BeamParams(literal=literal, depth_noise_km=0.0, dt=0.01, **beams)
    return AuroraParams(seed=seed, sheets=(sheet,), beams=bp, grid=GridParams(voxel_size_m=voxel_m))


def _walk(literal, voxel_m=128.0, seed=5, **beams):
    """:func:`_params`' plan and its points, each beam's points in walk order."""
    p = _params(literal, voxel_m, seed, **beams)
    d, plans = plan(p)
    chunks = list(simulate(p))
    cat = {f: np.concatenate([getattr(c, f) for c in chunks]) for f in ("position", "beam_id", "t", "power")}
    order = np.argsort(cat["beam_id"], kind="stable")
    return d, plans[0], {f: v[order] for f, v in cat.items()}


# 128 m: the beams 500 m apart are sparse for the voxel (sigma ~ 3 voxels): the rule gives 56.
@pytest.mark.parametrize("voxel_m, nodes", [(2000.0, 1), (1000.0, 2), (128.0, 56)])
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


@pytest.fixture
def four_nodes(monkeypatch):
    """The expected walk at 4 nodes a step (two pairs), whatever the beams' spacing asks of
    nodes_per_step: these tests check where the nodes go, not how many there are."""
    import physics.beams

    monkeypatch.setattr(physics.beams, "nodes_per_step", lambda *args: 4)


@pytest.mark.parametrize("da", [0.0, 3.0])
def test_expected_walk_spreads_each_step_as_the_literal_walk_does(da, four_nodes):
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


def test_expected_walk_offsets_follow_the_shifted_r2_lattice(four_nodes):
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


# -- path lengths on the sphere, exact cases ------------------------------------------------------
# Start points and the bottom are whole metres, so every product path_lengths forms is an integer
# below 2^53, exact in float64: the grazing and on-the-sphere cases below are exact, not rounded.

_BOTTOM, _TOP = 100_000.0, 1_100_000.0
_L_MAX = (_TOP - _BOTTOM) / math.sin(math.radians(5.0))  # no crossing: (h_t - h_b) / sin 5 deg


def _lengths(start, direction):
    from physics.beams import path_lengths

    return path_lengths(np.array(start, dtype=np.float64), np.array(direction, dtype=np.float64), _BOTTOM, _TOP)


def test_path_length_is_the_distance_to_the_bottom_sphere():
    from physics.constants import EARTH_RADIUS as R

    rb = R + _BOTTOM
    # straight down from 250 km: 150 km; from 300 km at x = 500 km off the axis: down to the
    # sphere point below, z = sqrt(rb^2 - x^2); 0.5 m above the bottom: 0.5 m
    L = _lengths([[0.0, 0.0, 250e3], [500e3, 0.0, 300e3], [0.0, 0.0, _BOTTOM + 0.5]], [0.0, 0.0, -1.0])
    expect = [150e3, R + 300e3 - math.sqrt(rb * rb - 500e3**2), 0.5]
    np.testing.assert_allclose(L, expect, rtol=1e-12, atol=0.0)
    # a path grazing the sphere (straight down at x = rb from the axis) touches it at z = 0 (R + h on)
    assert _lengths([[rb, 0.0, 2_000e3]], [0.0, 0.0, -1.0])[0] == R + 2_000e3


def test_path_length_without_a_crossing_ahead_and_below_the_bottom():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ray that misses the sphere warns nothing (no sqrt of < 0)
        horizontal = _lengths([[0.0, 0.0, 250e3]], [1.0, 0.0, 0.0])  # it rises: never reaches the bottom
        up = _lengths([[0.0, 0.0, 250e3], [0.0, 0.0, _BOTTOM], [0.0, 0.0, 50e3]], [0.0, 0.0, 1.0])
    assert horizontal[0] == pytest.approx(_L_MAX, rel=1e-12)
    assert up[0] == pytest.approx(_L_MAX, rel=1e-12)  # the crossing lies behind
    assert up[1] == 0.0 and up[2] == 0.0  # on or below the bottom: nothing to walk
    down = _lengths([[0.0, 0.0, 50e3], [0.0, 0.0, _BOTTOM]], [0.0, 0.0, -1.0])
    assert down.tolist() == [0.0, 0.0]


def test_path_lengths_take_start_points_in_any_real_dtype_as_float64():
    start = np.array([[1234.5, -800.25, 250e3], [40e3, 3e3, 180e3]])
    d = np.array([0.3, 0.1, -0.9])
    d /= np.linalg.norm(d)
    from physics.beams import path_lengths

    ref = path_lengths(start.astype(np.float32).astype(np.float64), d, _BOTTOM, _TOP)
    np.testing.assert_array_equal(path_lengths(start.astype(np.float32), d, _BOTTOM, _TOP), ref)
    whole = np.round(start).astype(np.int64)
    np.testing.assert_array_equal(path_lengths(whole, d, _BOTTOM, _TOP), path_lengths(whole * 1.0, d, _BOTTOM, _TOP))


# -- the start points' order along the path ----------------------------------------------------------


def _per_point(g):
    """The per-start-point arrays of a SheetGeometry, by field name (folds are per fold)."""
    import dataclasses

    out = {}
    for f in dataclasses.fields(g):
        a = getattr(g, f.name)
        if isinstance(a, np.ndarray) and f.name != "folds" and a.shape[:1] == (g.count,):
            out[f.name] = a
    return out


@pytest.mark.parametrize("material", [True, False])
def test_start_points_are_sorted_along_the_path_with_all_that_belongs_to_them(material):
    # A sheet's start points come layer by layer; _along_path_order sorts them by their material
    # coordinate (s where there is none), stably, and every per-point array (position, layer, s,
    # phase, noise coordinates, weight, ...) moves with its point. The sheet comes straight from
    # build_sheets (plan_sheets would have sorted it already); here its points are shuffled, s is
    # what curls travelling 7 km would give (mod D), so it orders them differently, the key is
    # coarsened to 2 km (ties, to see the stability), and the noise coordinates and fold flags
    # differ from point to point, so each field is told apart.
    import dataclasses

    from physics.beams import _along_path_order

    sheet = SheetParams(
        points_km=((-20.0, 200.0), (20.0, 200.0)),
        wavelength_km=20.0,
        points_per_wave=20,
        layers=2,
        thickness_km=1.0,
        brightness_variation=0.8,
        brightness_scale_km=5.0,
    )
    p = AuroraParams(seed=5, sheets=(sheet,), beams=BeamParams(depth_noise_km=0.0, dt=0.05))
    from physics.frame import field_direction
    from physics.resolve import field_angles
    from physics.sheets import build_sheets

    g0 = build_sheets(p, field_direction(*field_angles(p.field)))[0]
    shuffle = np.random.default_rng(1).permutation(g0.count)
    fields = {name: a[shuffle] for name, a in _per_point(g0).items()}
    fields["on_fold"] = shuffle % 3 == 0  # (no folds here: all False, which no order tells apart)
    fields["material"] = np.floor(fields["material"] / 2e3) * 2e3
    fields["s"] = np.mod(fields["material"] + 7e3, g0.length)
    fields["noise_points"] = fields["start_points"] + np.array([10.0, -20.0, 30.0])
    if not material:
        fields["material"] = None
    g = dataclasses.replace(g0, **fields)
    assert g.weight is not None and np.unique(g.start_points, axis=0).shape[0] == g.count
    out = _along_path_order(g)
    # each output point's input index, found by its position
    where = {tuple(row): i for i, row in enumerate(g.start_points)}
    perm = np.array([where[tuple(row)] for row in out.start_points])
    assert sorted(perm.tolist()) == list(range(g.count))
    key = g.material if material else g.s
    assert np.all(np.diff(key[perm]) >= 0.0)  # along the path by the key
    ties = np.diff(key[perm]) == 0.0
    assert ties.sum() > g.count // 4 and np.all(np.diff(perm)[ties] > 0)  # stable: ties keep their order
    got = _per_point(out)
    assert sorted(got) == sorted(name for name, a in fields.items() if a is not None)
    for name, a in got.items():
        np.testing.assert_array_equal(a, fields[name][perm], err_msg=name)
    if not material:
        assert out.material is None
    for f in dataclasses.fields(g):  # the rest of the sheet is untouched
        if f.name not in fields:
            assert getattr(out, f.name) is getattr(g, f.name), f.name


# -- plan_sheets: start points, path lengths, power, rounds ----------------------------------------


def _sheet(**kw):
    base = dict(points_km=((-20.0, 200.0), (20.0, 200.0)), wavelength_km=20.0, points_per_wave=20, layers=0)
    return SheetParams(**{**base, "thickness_km": 1.0, **kw})


@pytest.mark.parametrize("travel", [False, True])
def test_depth_noise_moves_each_start_point_along_the_descent_by_A_n(travel):
    # Module Notes: the start point moves along d by A n(P / l), n the fractal gradient noise of
    # physics.noise (two octaves, in [-1, 1]) on the aurora's noise stream (spawn key SPAWN_NOISE),
    # evaluated where the point sits before the curls' travel (geometry.noise_points); L stays that
    # of the unperturbed point. A = 0.5 km, l = 3 km. Rounding: ~1e-10 m on 200 km coordinates.
    from physics.beams import SPAWN_NOISE
    from physics.noise import fractal_noise3

    sheet = _sheet(curl_speed_kms=2.0 if travel else 0.0)
    p = AuroraParams(
        seed=11,
        sheets=(sheet,),
        beams=BeamParams(depth_noise_km=0.5, depth_noise_scale_km=3.0, dt=0.05),
        grid=GridParams(time_s=3.0),
    )
    d, plans = plan(p)
    sp = plans[0]
    g = sp.geometry
    assert (g.noise_points is not None) == travel
    where = g.noise_points if travel else g.start_points
    seed = int(np.random.SeedSequence(p.seed, spawn_key=(SPAWN_NOISE,)).generate_state(1)[0] & 0x7FFFFFFF)
    n = fractal_noise3(where / 3e3, seed, octaves=2)
    shift = sp.start - g.start_points
    np.testing.assert_allclose(shift, 500.0 * n[:, None] * d, rtol=0.0, atol=1e-6)
    assert np.abs(n).max() > 0.1  # the noise is there to see
    from physics.beams import path_lengths

    np.testing.assert_array_equal(sp.L, path_lengths(g.start_points, d, 1e3 * sheet.bottom_km, 1e3 * sheet.top_km))


def test_plan_paths_end_at_the_bottom_or_take_the_flat_field_length():
    # t = 1 reaches the display's bottom on the curved Earth (module Notes): the nominal start point
    # moved by L along d sits at bottom_km, to float64 rounding of ~1e7 m coordinates (1e-6 m).
    # A horizontal field never gets there: L = (h_top - h_bottom) / sin 5 deg.
    sheet = _sheet(top_km=230.0, bottom_km=95.0)
    d, plans = plan(AuroraParams(seed=3, sheets=(sheet,), beams=BeamParams(dt=0.05)))
    g = plans[0].geometry
    from physics.frame import altitude

    np.testing.assert_allclose(altitude(g.start_points + plans[0].L[:, None] * d), 95e3, rtol=0.0, atol=1e-6)
    flat = AuroraParams(
        seed=3, sheets=(sheet,), beams=BeamParams(dt=0.05), field=FieldParams(inclination_deg=0.0, declination_deg=0.0)
    )
    L = plan(flat)[1][0].L
    np.testing.assert_allclose(L, (230e3 - 95e3) / math.sin(math.radians(5.0)), rtol=1e-12)


def test_sheet_power_follows_its_flicker():
    # The sheet's power Q A is scaled by its light at the instant (physics.motion): flicker
    # 1 + f sin(2 pi nu t), here f = 0.2, nu = 1 Hz at t = 1/8 s (sin = 1/sqrt 2) against t = 0.
    sheet = _sheet(flicker_hz=1.0, flicker_fraction=0.2)

    def power(t):
        sp = plan(AuroraParams(seed=3, sheets=(sheet,), beams=BeamParams(dt=0.05), grid=GridParams(time_s=t)))[1][0]
        return sp.beam_power * sp.beams

    assert power(0.125) / power(0.0) == pytest.approx(1.0 + 0.2 / math.sqrt(2.0), rel=1e-12)


@pytest.mark.parametrize("above", [True, False])
def test_start_points_out_of_range_name_the_sheet_and_the_altitude_they_reach(above):
    from physics.frame import altitude, field_direction
    from physics.resolve import field_angles
    from physics.sheets import build_sheets

    if above:
        sheet, field, word = _sheet(top_km=1000.0, bottom_km=900.0, thickness_km=50.0, wavelength_km=2000.0), None, ""
    else:
        sheet = _sheet(
            points_km=((-200.0, 200.0), (200.0, 200.0)),
            top_km=30.0,
            bottom_km=20.0,
            thickness_km=50.0,
            wavelength_km=200.0,
        )
        field = FieldParams(inclination_deg=10.0, declination_deg=0.0)
    kw = {} if field is None else {"field": field}
    p = AuroraParams(seed=9, sheets=(sheet, sheet), beams=BeamParams(depth_noise_km=0.0), **kw)
    h = altitude(build_sheets(p, field_direction(*field_angles(p.field)))[0].start_points)
    reach = f"{(h.max() if above else h.min()) / 1e3:.4g}"
    word = "above 1000 km" if above else "below ground"
    with pytest.raises(ValueError, match=rf"^sheets\[0\]: start points reach {reach} km, {word}; "):
        plan(p)


def _rounds(p):
    """Per beam of a one-block sheet: the rounds it walks (walk yields one chunk per round here)."""
    d, plans = plan(p)
    sp = plans[0]
    from physics.beams import block_count

    assert block_count(sp) == 1
    chunks = list(simulate(p))
    rounds = np.zeros(sp.beams, dtype=np.int64)
    for c in chunks:
        rounds[np.unique(c.beam_id) - sp.beam_offset] += 1
    points = np.bincount(np.concatenate([c.beam_id for c in chunks]) - sp.beam_offset, minlength=sp.beams)
    return sp, rounds, points, len(chunks)


@pytest.mark.parametrize("literal", [True, False])
@pytest.mark.parametrize("dl", [0.105, 0.12, 0.5])
def test_rounds_are_even_and_sized_to_the_walks(literal, dl):
    # dt = 1/100: n = 2/dt = 200 steps of mean dt/2 to t = 1, their count's sigma sqrt(n/3) = 8.2.
    # Round 1 holds the steps nearly every walk needs, n (1 - dL) less 3 sigma: under 0.13 % of the
    # beams end in it (a binomial count over ~500 beams: at most 4, its mean + 4 sigma); two
    # continuation rounds share the rest, n dL + 8 sigma, so every walk ends within 3 rounds
    # (5 sigma). Every round has an even number of steps (a 64-bit draw feeds two; dL = 0.105 and
    # 0.12 give odd counts before the rounding up). The plan's nodes are the walk's points per
    # step: a literal walk makes ~n (1 - dL/2) points (mean t_max), an expected one m (n + 1/2).
    sp, rounds, points, n_chunks = _rounds(
        AuroraParams(
            seed=5,
            sheets=(_sheet(),),
            beams=BeamParams(literal=literal, dt=0.01, path_variation=dl, depth_noise_km=0.0, per_point=6),
        )
    )
    assert sp.steps_per_round % 2 == 0 and sp.steps_per_next_round % 2 == 0
    assert sp.beams >= 480 and rounds.min() >= 1
    assert np.count_nonzero(rounds == 1) <= 4
    assert rounds.max() <= 3 and n_chunks <= 3
    per_step = points.mean() / (sp.nodes * 200.0)
    assert per_step == pytest.approx(1.0 - dl / 2.0 if literal else 1.0, abs=0.03)


def test_a_beam_whose_first_step_passes_its_end_still_deflects_once():
    # dt = 1, dL = 0.5: t_max = 1 - zeta / 2, and the first step xi passes it for a quarter of the
    # beams (E[1 - t_max]); each still makes that one deflection and carries all of P_b (Notes).
    p = AuroraParams(
        seed=5, sheets=(_sheet(),), beams=BeamParams(literal=True, dt=1.0, path_variation=0.5, depth_noise_km=0.0)
    )
    d, plans = plan(p)
    sp = plans[0]
    chunks = list(simulate(p))
    bid = np.concatenate([c.beam_id for c in chunks]) - sp.beam_offset
    counts = np.bincount(bid, minlength=sp.beams)
    assert counts.min() == 1 and np.count_nonzero(counts == 1) > sp.beams // 4
    per_beam = np.bincount(bid, weights=np.concatenate([c.power for c in chunks]), minlength=sp.beams)
    np.testing.assert_allclose(per_beam, sp.beam_power, rtol=1e-12)


@pytest.mark.parametrize("n_mean, first", [(2125.0, (2000, 2048)), (3100.0, (2048, 4096))])
def test_first_rounds_past_2_to_the_31_step_units_keep_t_exact(n_mean, first):
    # t is an integer sum of steps of up to 2^21 units (module Notes): past 1024 steps a round's sums
    # may pass 2^31 (about 2048 steps on average), so they are summed in int64. First rounds of
    # ~2046 and ~3000 steps: each beam's t rises step by step to its end at t = 1 (dL = 0).
    p = AuroraParams(
        seed=5,
        sheets=(_sheet(points_per_wave=2),),
        beams=BeamParams(literal=True, dt=2.0 / n_mean, path_variation=0.0, depth_noise_km=0.0, per_point=4),
    )
    d, plans = plan(p)
    sp = plans[0]
    assert first[0] <= sp.steps_per_round < first[1]
    chunks = list(simulate(p))
    bid = np.concatenate([c.beam_id for c in chunks])
    t = np.concatenate([c.t for c in chunks]).astype(np.float64)
    order = np.argsort(bid, kind="stable")
    bid, t = bid[order], t[order]
    same = bid[1:] == bid[:-1]
    assert np.all(np.diff(t)[same] >= 0.0)  # float32 t: steps under its 6e-8 rounding near 1 can tie
    last = np.append(~same, True)
    assert t.min() > 0.0 and np.all(t[last] <= 1.0) and np.all(t[last] > 1.0 - sp.dt)


# -- walk: progress, chunking, the output arrays, the work arrays -----------------------------------


def test_progress_is_the_share_of_beams_walked_after_each_block():
    # dt = 1/500: 1000-step walks, blocks of 154 beams; 492 beams make 4 blocks. Each report comes
    # after a block's points, and is the share of the beams seen so far.
    from physics.beams import block_count, walk

    p = AuroraParams(
        seed=5, sheets=(_sheet(),), beams=BeamParams(literal=True, dt=0.002, depth_noise_km=0.0, per_point=6)
    )
    d, plans = plan(p)
    seen: set[int] = set()
    reports = []
    for c in walk(plans, d, p.beams, p.seed, progress=lambda f: reports.append((f, len(seen)))):
        seen.update(np.unique(c.beam_id).tolist())
    assert len(reports) == block_count(plans[0]) >= 3 and len(seen) == plans[0].beams
    np.testing.assert_allclose([f for f, _ in reports], [n / plans[0].beams for _, n in reports], rtol=1e-15)
    assert reports[-1][0] == 1.0


def test_a_walk_of_nothing_reports_it_is_done():
    from physics.beams import walk

    p = AuroraParams(seed=5, sheets=(_sheet(),), beams=BeamParams(dt=0.05))
    d, plans = plan(p)
    reports: list[float] = []
    assert list(walk(plans, d, p.beams, p.seed, blocks=[], progress=reports.append)) == []
    assert reports == [1.0]
    assert list(walk(plans, d, p.beams, p.seed, blocks=[])) == []  # without a progress callable
    reports.clear()
    assert list(walk([], d, p.beams, p.seed, progress=reports.append)) == [] and reports == [1.0]


def test_one_point_chunks_are_the_same_points():
    p = AuroraParams(seed=5, sheets=(_sheet(),), beams=BeamParams(literal=True, dt=0.25, depth_noise_km=0.0))
    one = list(simulate(p, chunk_points=1))
    ref = list(simulate(p))
    assert all(len(c) == 1 for c in one) and len(one) == sum(len(c) for c in ref)
    for f in ("position", "beam_id", "t", "power"):
        np.testing.assert_array_equal(
            np.concatenate([getattr(c, f) for c in one]), np.concatenate([getattr(c, f) for c in ref])
        )


@pytest.mark.parametrize("bad", [0, 2.0, True])
def test_walk_checks_chunk_points_itself(bad):
    from physics.beams import walk

    p = AuroraParams(seed=5, sheets=(_sheet(),), beams=BeamParams(dt=0.05))
    d, plans = plan(p)
    with pytest.raises(ValueError, match=r"^chunk_points = .* is out of range; valid range \[1, inf\)$"):
        next(walk(plans, d, p.beams, p.seed, chunk_points=bad))


@pytest.mark.parametrize("reuse", [True, False])
def test_reused_output_arrays_are_one_set_for_the_whole_walk(reuse):
    # _Outputs: reuse=True gives every round of every block the same arrays, sized once for the
    # largest round of any sheet (here the second sheet's full blocks, after a first sheet of a few
    # beams), so the bake's consumer never meets a fresh allocation; reuse=False gives each round
    # arrays of its own. dt = 1/500 and no path variation: first rounds of whole blocks are full.
    from physics.beams import walk

    short = _sheet(points_km=((-2.0, 200.0), (2.0, 200.0)))
    p = AuroraParams(
        seed=5,
        sheets=(short, _sheet()),
        beams=BeamParams(literal=True, dt=0.002, path_variation=0.0, depth_noise_km=0.0, per_point=4),
    )
    d, plans = plan(p)
    assert plans[0].beams < plans[0].block_beams < plans[1].beams
    arrays = [
        (c.position, c.altitude, c.beam_id, c.t, c.power, c.energy_kev)
        for c in walk(plans, d, p.beams, p.seed, reuse=reuse)
    ]
    assert len(arrays) > 4
    for later in arrays[1:]:
        for a, b in zip(arrays[0], later):
            assert np.shares_memory(a, b) == reuse


def test_work_arrays_are_kept_by_name_and_dtype_and_grow_when_too_small():
    from physics.beams import _Scratch

    scratch = _Scratch()
    a = scratch.get("x", np.float64, (4, 5))
    assert a.shape == (4, 5) and a.dtype == np.float64
    same = scratch.get("x", np.float64, (2, 10))  # as large: the same storage, reshaped
    assert same.shape == (2, 10) and np.shares_memory(a, same)
    assert np.shares_memory(a, scratch.get("x", np.float64, (3,)))  # smaller: a view of it
    big = scratch.get("x", np.float64, (30,))  # larger: new storage, kept under the name
    assert not np.shares_memory(a, big) and np.shares_memory(big, scratch.get("x", np.float64, (6, 5)))
    other = scratch.get("x", np.float32, (3,))  # another dtype: its own
    assert other.dtype == np.float32 and not np.shares_memory(other, big)
    assert not np.shares_memory(scratch.get("y", np.float64, (3,)), scratch.get("x", np.float64, (3,)))
    assert scratch.get("z", np.int64, (0, 3)).shape == (0, 3)


# -- the literal walk, step by step from its definition ---------------------------------------------


def _literal_walk_by_hand(p):
    """Every beam of a one-block sheet walked from the module's definition, one beam at a time in
    float64 (no work arrays, no rounds of padded steps, no float32 series): the block's generator,
    SFC64 of SeedSequence(seed, spawn_key=(2, sheet, member, block)), first draws each beam's end
    t_max = 1 - zeta dL, then one 64-bit raw draw per two steps, round by round (the plan's round
    sizes: a round's rows go to the beams still inside t_max, in beam order), each 32-bit half
    giving xi = (2m + 1) / 2^21 from bits 12-31 (the step is dt xi: k = 2m + 1 units of dt 2^-21)
    and the azimuth psi = 2 pi (a + 1/2) / 4096 from bits 0-11. Point i is at t_i, the i-th sum of
    the steps, as long as t_i <= t_max (at least the first); it lies at L (sin a - sin(a - t da)) / da
    along d (the integral of cos theta) and sum_j L dt xi_j sin(theta_j) (cos psi_j e1 + sin psi_j
    e2) across it, theta_j = a - t_j da; it carries P_b dt xi_i / t_max, the last one the rest up to
    t_max."""
    from physics.beams import block_count
    from physics.frame import orthonormal_basis

    d, plans = plan(p)
    (sp,) = plans
    assert block_count(sp) == 1
    bp, g = p.beams, sp.geometry
    ss = np.random.SeedSequence(p.seed, spawn_key=(2, g.sheet_index, g.member, 0))
    rng = np.random.Generator(np.random.SFC64(ss))
    t_max = 1.0 - rng.random(sp.beams) * bp.path_variation
    unit = sp.dt / 2.0**21
    threshold = np.floor(t_max / unit)  # t <= t_max for a sum of k units: k <= threshold
    rows = [[] for _ in range(sp.beams)]
    walking, size, total = np.arange(sp.beams), sp.steps_per_round, np.zeros(sp.beams)
    while walking.size:
        raw = rng.bit_generator.random_raw((walking.size, size // 2)).view(np.uint32)
        for j, row in zip(walking, raw):
            rows[j].append(row)
        total[walking] += ((raw >> 11) | 1).sum(axis=1, dtype=np.int64)
        walking = walking[total[walking] <= threshold[walking]]
        size = sp.steps_per_next_round
    e1, e2 = orthonormal_basis(d)
    a, da = math.radians(bp.loss_cone_deg), math.radians(bp.loss_cone_decrease_deg)
    weight = g.weight if g.weight is not None else np.ones(g.count)
    out = {"position": [], "t": [], "power": [], "beam_id": []}
    for j in range(sp.beams):
        raw = np.concatenate(rows[j])
        k = ((raw >> 11) | 1).astype(np.int64)
        psi = 2.0 * np.pi * ((raw & 4095) + 0.5) / 4096
        cs = np.cumsum(k)
        n = max(1, int(np.count_nonzero(cs <= threshold[j])))
        t = cs[:n] * unit
        theta = a - t * da
        lateral = np.cumsum(
            (sp.L[j // sp.per_point] * k[:n] * unit * np.sin(theta))[:, None]
            * (np.cos(psi[:n])[:, None] * e1 + np.sin(psi[:n])[:, None] * e2),
            axis=0,
        )
        along = sp.L[j // sp.per_point] * (math.sin(a) - np.sin(a - t * da)) / da
        p_b = sp.beam_power * weight[j // sp.per_point]
        power = p_b * k[:n] * unit / t_max[j]
        power[-1] = p_b * (t_max[j] - (cs[n - 2] * unit if n > 1 else 0.0)) / t_max[j]
        out["position"].append(sp.start[j // sp.per_point] + along[:, None] * d + lateral)
        out["t"].append(t)
        out["power"].append(power)
        out["beam_id"].append(np.full(n, sp.beam_offset + j))
    return sp, {f: np.concatenate(v) for f, v in out.items()}


@pytest.mark.parametrize("dt, dl", [(0.01, 0.3), (0.2, 0.6)])
def test_literal_walk_is_its_definition_step_by_step(dt, dl):
    # A 10-degree loss cone losing 5 degrees over the path (the largest tilts, where sin theta and
    # the along-field integral matter most); dt = 1/100 walks 2-3 rounds (round 1 holds 116 steps),
    # dt = 1/5 many rounds of 4 and 16 steps. Tolerances: t is float32 (2e-7); positions carry the
    # float32 series of c(t) (3e-7 L) and the complex64 lateral sums (1e-5 of ~2 % of L): 1e-6 L.
    p = AuroraParams(
        seed=7,
        sheets=(_sheet(brightness_variation=0.5, brightness_scale_km=5.0),),
        beams=BeamParams(
            literal=True,
            dt=dt,
            path_variation=dl,
            loss_cone_deg=10.0,
            loss_cone_decrease_deg=5.0,
            depth_noise_km=0.5,
            per_point=2,
        ),
    )
    sp, ref = _literal_walk_by_hand(p)
    chunks = list(simulate(p))
    got = {f: np.concatenate([getattr(c, f) for c in chunks]) for f in ref}
    order = np.argsort(got["beam_id"], kind="stable")
    got = {f: v[order] for f, v in got.items()}
    np.testing.assert_array_equal(got["beam_id"], ref["beam_id"])
    np.testing.assert_allclose(got["t"], ref["t"], rtol=0.0, atol=2e-7)
    np.testing.assert_allclose(got["power"], ref["power"], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(got["position"], ref["position"], rtol=0.0, atol=1e-6 * sp.L.max())


def _expected_walk_by_hand(p):
    """Every beam of a one-block sheet walked as the expected walk defines it (module Notes,
    place_nodes), one beam at a time in float64: the generator first draws each beam's lattice
    shift (u, v), then the rounds' raw draws (as in the literal walk, to the first step reaching
    t = 1, rows to the beams still short of 1). Step i (t_lo, t_hi], both clipped to 1, has the
    power P_b E_zeta[...] (_ExpectedPower, checked above against its definition) shared by its m
    nodes at t_lo + (j + 1/2)(t_hi - t_lo)/m + dt/3 (clipped to 1), along d as in the literal walk;
    across it sigma_i z, sigma_i^2 half the running sum of (L (t_hi - t_lo) sin theta(t_hi))^2, and
    node q of the walk (counting on over rounds) takes +z (q even) or -z (q odd) of pair q // 2:
    z = R e^{i psi}, psi = 2 pi (a + 1/2) / 4096 with a = floor(4096 frac(u + P / rho)), R the
    Rayleigh quantile sqrt(-2 ln(1 - (b + 1/2) / 4096)) with b = floor(4096 frac(v + P / rho^2))."""
    from physics.beams import _ExpectedPower, block_count
    from physics.frame import orthonormal_basis

    d, plans = plan(p)
    (sp,) = plans
    assert block_count(sp) == 1
    bp, g = p.beams, sp.geometry
    m = sp.nodes
    rng = np.random.Generator(
        np.random.SFC64(np.random.SeedSequence(p.seed, spawn_key=(2, g.sheet_index, g.member, 0)))
    )
    lattice = rng.random((sp.beams, 2))
    unit = sp.dt / 2.0**21
    below_one = math.ceil(1.0 / unit) - 1  # t < 1 for a sum of k units: k <= below_one
    rows = [[] for _ in range(sp.beams)]
    walking, size, total = np.arange(sp.beams), sp.steps_per_round, np.zeros(sp.beams)
    while walking.size:
        raw = rng.bit_generator.random_raw((walking.size, size // 2)).view(np.uint32)
        for j, row in zip(walking, raw):
            rows[j].append(row)
        total[walking] += ((raw >> 11) | 1).sum(axis=1, dtype=np.int64)
        walking = walking[total[walking] <= below_one]
        size = sp.steps_per_next_round
    e1, e2 = orthonormal_basis(d)
    a, da = math.radians(bp.loss_cone_deg), math.radians(bp.loss_cone_decrease_deg)
    rho = 1.32471795724474602596
    weight = g.weight if g.weight is not None else np.ones(g.count)
    expected = _ExpectedPower(bp.path_variation)
    out = {"position": [], "t": [], "power": [], "beam_id": []}
    for j in range(sp.beams):
        L, p_b = sp.L[j // sp.per_point], sp.beam_power * weight[j // sp.per_point]
        k = ((np.concatenate(rows[j]) >> 11) | 1).astype(np.int64)
        cs = np.cumsum(k)
        n = int(np.count_nonzero(cs <= below_one)) + 1
        hi, lo = cs[:n] * unit, (cs[:n] - k[:n]) * unit
        power = np.repeat(expected(lo, hi) * p_b / m, m)
        hi, lo = np.minimum(hi, 1.0), np.minimum(lo, 1.0)
        t = np.minimum((lo[:, None] + (hi - lo)[:, None] * (np.arange(m) + 0.5) / m + sp.dt / 3.0).ravel(), 1.0)
        sigma = np.repeat(np.sqrt(0.5 * np.cumsum((L * (hi - lo) * np.sin(a - hi * da)) ** 2)), m)
        q = np.arange(n * m)
        pair = q // 2
        psi = 2.0 * np.pi * (np.floor(4096 * np.mod(lattice[j, 0] + pair / rho, 1.0)) + 0.5) / 4096
        b = np.floor(4096 * np.mod(lattice[j, 1] + pair / rho**2, 1.0))
        radius = np.sqrt(-2.0 * np.log(1.0 - (b + 0.5) / 4096))
        offset = np.where(q % 2 == 0, 1.0, -1.0) * sigma * radius
        lateral = offset[:, None] * (np.cos(psi)[:, None] * e1 + np.sin(psi)[:, None] * e2)
        along = L * (math.sin(a) - np.sin(a - t * da)) / da
        out["position"].append(sp.start[j // sp.per_point] + along[:, None] * d + lateral)
        out["t"].append(t)
        out["power"].append(power)
        out["beam_id"].append(np.full(n * m, sp.beam_offset + j))
    return sp, {f: np.concatenate(v) for f, v in out.items()}


@pytest.mark.parametrize("voxel_m, nodes", [(128.0, 4), (128.0, 6), (128.0, 8), (3000.0, 2), (10000.0, 1)])
def test_expected_walk_is_its_definition_step_by_step(voxel_m, nodes, monkeypatch):
    # As the literal walk's test: a 10-degree loss cone losing 5 degrees, dt = 1/100 (2-3 rounds),
    # every node count (forced: the sparse rule would give these 160 beams 64 nodes at 128 m, and
    # several blocks, which the one-beam-at-a-time reference does not follow; 8 nodes take blocks of
    # half the beams). Tolerances: t and positions as there (float32 t, 1e-6 L); the power is
    # float64 (1e-12).
    import physics.beams

    monkeypatch.setattr(physics.beams, "nodes_per_step", lambda *args: nodes)
    p = AuroraParams(
        seed=7,
        sheets=(_sheet(brightness_variation=0.5, brightness_scale_km=5.0),),
        beams=BeamParams(
            dt=0.01, path_variation=0.3, loss_cone_deg=10.0, loss_cone_decrease_deg=5.0, depth_noise_km=0.5, per_point=2
        ),
        grid=GridParams(voxel_size_m=voxel_m),
    )
    sp, ref = _expected_walk_by_hand(p)
    assert sp.nodes == nodes
    chunks = list(simulate(p))
    got = {f: np.concatenate([getattr(c, f) for c in chunks]) for f in ref}
    order = np.argsort(got["beam_id"], kind="stable")
    got = {f: v[order] for f, v in got.items()}
    np.testing.assert_array_equal(got["beam_id"], ref["beam_id"])
    np.testing.assert_allclose(got["t"], ref["t"], rtol=0.0, atol=2e-7)
    np.testing.assert_allclose(got["power"], ref["power"], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(got["position"], ref["position"], rtol=0.0, atol=1e-6 * sp.L.max())


def test_nodes_at_exactly_a_quarter_voxel_and_at_one_voxel():
    # The rule's bounds are strict: under a quarter voxel one node, under one voxel two, else four;
    # sigma / (4 sigma) is exactly 1/4 in floating point.
    L, dt, alpha = 150e3, 1 / 300, 2.5
    sigma = L * math.sin(math.radians(alpha)) * math.sqrt(dt / 3.0)
    assert nodes_per_step(L, dt, alpha, 4.0 * sigma) == 2
    assert nodes_per_step(L, dt, alpha, sigma) == NODES_PER_STEP


@pytest.mark.parametrize("loss_cone, decrease", [(10.0, 10.0), (10.0, 5.0), (2.5, 0.86)])
def test_along_field_series_is_the_integral_of_one_minus_cos_theta(loss_cone, decrease):
    # c(t) = int_0^t (1 - cos(a - tau da)) dtau = t - (sin a - sin(a - t da)) / da (module Notes).
    # The series to theta^4 leaves out theta^6/720 - ..., so on t in [0, 1] (theta <= a) it is
    # within a^6/720 of the integral, plus 1e-8 for each term dropped as under 1e-8.
    from physics.beams import _along_coefficients

    a, da = math.radians(loss_cone), math.radians(decrease)
    coef = _along_coefficients(a, da)
    t = np.linspace(0.0, 1.0, 101)
    series = sum(c * t ** (k + 1) for k, c in enumerate(coef))
    exact = t - (math.sin(a) - np.sin(a - t * da)) / da
    assert np.abs(series - exact).max() <= a**6 / 720 + 1e-8 * (5 - len(coef))


def test_collisions_are_float64_for_energies_of_any_real_dtype():
    # N(E) = E / eps_c, in float64 whatever the energies' dtype: float32 energies divided as they
    # are would give float32 counts (a few 1e-8 off); integers are exact in float64.
    from physics.beams import COLLISION_ENERGY_KEV, collisions_from_energy

    for e in (np.array([10.0, 3.7, 0.5], dtype=np.float32), np.array([10, 30, 1])):
        got = collisions_from_energy(e)
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, e.astype(np.float64) / COLLISION_ENERGY_KEV)


def test_sparse_beams_get_the_nodes_the_target_needs():
    # N = m (v / s) / max(1, (sigma / v)^2) samples a voxel's worth of sheet; m is the least even
    # count with N >= (c / target)^2, never under the lateral-spread rule's own, at most the cap.
    need = (SAMPLE_NOISE / TARGET_BEAM_NOISE) ** 2
    for L, dt, cone, voxel in (
        (155e3, 1 / 300, 2.5, 256.0),
        (155e3, 1 / 180, 1.5, 128.0),
        (103e3, 1 / 240, 2.0, 215.0),
    ):
        sigma = L * math.sin(math.radians(cone)) * math.sqrt(dt / 3.0)
        area = max(1.0, (sigma / voxel) ** 2)
        base = nodes_per_step(L, dt, cone, voxel)
        previous = base
        for spacing in (10.0, 100.0, 250.0, 500.0, 1000.0, 1446.0, 3000.0, 1e5):
            m = nodes_per_step(L, dt, cone, voxel, spacing)
            assert m % 2 == 0 and base <= m <= MAX_NODES_PER_STEP and m >= previous
            samples = m * (voxel / spacing) / area
            assert samples >= need or m == MAX_NODES_PER_STEP
            if m > base:  # the least such even count
                assert (m - 2) * (voxel / spacing) / area < need
            previous = m
        assert nodes_per_step(L, dt, cone, voxel, 1.0) == base  # dense beams: the lateral rule alone
        assert nodes_per_step(L, dt, cone, voxel, 1e9) == MAX_NODES_PER_STEP
    # sigma under a quarter voxel: one point per step however far apart the beams
    assert nodes_per_step(155e3, 1 / 300, 2.5, 4000.0, 1e6) == 1
    assert nodes_per_step(155e3, 1 / 300, 0.0, 10.0, 1e6) == 1


def test_the_cameras_finest_voxel_gets_the_samples_of_a_footprint_as_small_as_itself():
    # At the camera's finest voxel (its lower bound) the footprint may be as small as the voxel: the
    # samples a voxel needs grow by (1 / (2/3))^2 = 2.25 there, and only there.
    from physics.beams import CAMERA_VOXEL_FOOTPRINTS, FINEST_CAMERA_VOXEL_M
    from physics.camera import DEFAULT_PIXELS_PER_VOXEL, VOXEL_BOUNDS_M

    assert FINEST_CAMERA_VOXEL_M == VOXEL_BOUNDS_M[0] and CAMERA_VOXEL_FOOTPRINTS == DEFAULT_PIXELS_PER_VOXEL
    L, dt, cone, spacing = 155e3, 1 / 180, 1.5, 1446.0
    sigma = L * math.sin(math.radians(cone)) * math.sqrt(dt / 3.0)
    need = (SAMPLE_NOISE / TARGET_BEAM_NOISE) ** 2
    # (rays 361 m apart, so that the finest voxel's need stays under the cap)
    dense = spacing / 4.0
    for voxel, factor in ((FINEST_CAMERA_VOXEL_M, 2.25), (FINEST_CAMERA_VOXEL_M * 1.001, 1.0), (60.0, 2.25)):
        area = max(1.0, (sigma / voxel) ** 2)
        m = nodes_per_step(L, dt, cone, voxel, dense)
        assert m % 2 == 0 and m < MAX_NODES_PER_STEP
        assert m * (voxel / dense) / area >= factor * need > (m - 2) * (voxel / dense) / area
    assert nodes_per_step(L, dt, cone, FINEST_CAMERA_VOXEL_M, spacing) == 256  # the corona at 1920 px: the cap
    assert nodes_per_step(L, dt, cone, 100.0, spacing) == 76  # 100 m, no longer the finest: 2/3 footprint
    assert nodes_per_step(L, dt, cone, FINEST_CAMERA_VOXEL_M, 1e9) == MAX_NODES_PER_STEP == 256


def test_plan_takes_the_nodes_from_the_beams_spacing_and_keeps_blocks_bounded():
    # One beam per start point 250 m apart along the 40 km sheet, 128 m voxels: sparse for the rule.
    p = _params(False, per_point=1)
    _, plans = plan(p)
    sp = plans[0]
    spacing = sp.geometry.length / sp.beams
    assert sp.nodes == nodes_per_step(float(sp.L.max()), sp.dt, p.beams.loss_cone_deg, 128.0, spacing) > 4
    # A block holds at most 4 nodes' worth of points: fewer beams per block as the nodes grow.
    assert sp.block_beams == max(2, BLOCK_POINTS // (sp.steps_per_round * (sp.nodes // NODES_PER_STEP)))
    # Four times the beams per point: a quarter of the spacing, fewer nodes for the same samples.
    dense = plan(_params(False, per_point=4))[1][0]
    assert dense.nodes < sp.nodes and dense.nodes == nodes_per_step(
        float(dense.L.max()), dense.dt, p.beams.loss_cone_deg, 128.0, spacing / 4.0
    )
    # The literal walk makes one point per deflection whatever the spacing.
    assert plan(_params(True, per_point=1))[1][0].nodes == 1


def test_blocks_keep_two_beams_however_long_the_walks_and_many_the_nodes(monkeypatch):
    # dt = 1e-4: first rounds of ~17 700 steps; at 16 nodes a block of 4 nodes' worth of points
    # holds 131072 // (17 700 * 4) = 1 beam: the floor of 2 beams binds.
    import physics.beams

    monkeypatch.setattr(physics.beams, "nodes_per_step", lambda *args: 16)
    p = _params(False)
    p = AuroraParams(seed=p.seed, sheets=p.sheets, beams=BeamParams(depth_noise_km=0.0, dt=1e-4), grid=p.grid)
    sp = plan(p)[1][0]
    assert sp.nodes == 16 and sp.steps_per_round * 4 > BLOCK_POINTS // 2
    assert sp.block_beams == 2
