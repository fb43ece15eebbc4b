# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.beams' expected walk (``beams.literal`` off, the bake's default) against the literal walk.

The expected walk deposits each beam's average over its random end and lateral walk; these
check that its light has the literal walk's statistics (two-sample Kolmogorov-Smirnov tests at
the 1 % level: D < 1.63 sqrt((n + m) / (n m))) and that it keeps every beam's power.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics import beams
from physics.beams import nodes_per_step, plan, simulate
from physics.frame import orthonormal_basis
from physics.params import AuroraParams, BeamParams, GridParams, SheetParams

KS_1PCT = 1.63


def small(literal, voxel_m=128.0, seed=5, **beams):
    sheet = SheetParams(
        points_km=((-20.0, 200.0), (20.0, 200.0)), wavelength_km=20.0, points_per_wave=20, layers=0, thickness_km=1.0
    )
    bp = BeamParams(literal=literal, depth_noise_km=0.0, **beams)
    return AuroraParams(seed=seed, sheets=(sheet,), beams=bp, grid=GridParams(voxel_size_m=voxel_m))


def collect(params):
    chunks = list(simulate(params))
    return {f: np.concatenate([getattr(c, f) for c in chunks]) for f in ("position", "beam_id", "t", "power")}


def ks_two_sample(a, b, wa=None, wb=None):
    """Largest gap between the (weighted) empirical CDFs of samples a and b."""
    wa = np.ones(a.size) if wa is None else wa
    wb = np.ones(b.size) if wb is None else wb
    grid = np.sort(np.concatenate([a, b]))

    def cdf(x, w):
        order = np.argsort(x)
        c = np.concatenate([[0.0], np.cumsum(w[order])]) / w.sum()
        return c[np.searchsorted(x[order], grid, side="right")]

    return float(np.max(np.abs(cdf(a, wa) - cdf(b, wb))))


def first_at(cat, t0):
    """Index of each beam's first point at t >= t0 (beams that get there)."""
    order = np.lexsort((cat["t"], cat["beam_id"]))
    bid, t = cat["beam_id"][order], cat["t"][order]
    pick = order[(t >= t0) & np.concatenate([[True], (bid[1:] != bid[:-1]) | (t[:-1] < t0)])]
    return pick


def forced(monkeypatch, nodes):
    """The expected walk's nodes per step forced to ``nodes`` (None: the rule's own)."""
    if nodes is not None:
        monkeypatch.setattr(beams, "nodes_per_step", lambda *args: nodes)


@pytest.mark.parametrize("t0, nodes", [(0.3, None), (0.9, None), (0.9, 38)])
def test_lateral_displacement_matches_the_literal_walk(t0, nodes, monkeypatch):
    # dt = 1/100 keeps the walks short; L sin(alpha) sqrt(dt/3) ~ 380 m, so 128 m voxels take 4 nodes
    # (the beams are dense: 60 per start point). 38 nodes: what the rule gives sparse rays (the
    # lattice's pairs run 19 to a step).
    kw = dict(per_point=60, dt=0.01, path_variation=0.0)
    forced(monkeypatch, nodes)
    samples = {}
    for literal in (True, False):
        p = small(literal, **kw)
        d, plans = plan(p)
        sp = plans[0]
        assert sp.nodes == (1 if literal else nodes or 4)
        cat = collect(p)
        idx = first_at(cat, t0)
        rel = cat["position"][idx] - sp.start[cat["beam_id"][idx] // sp.per_point]
        e1, e2 = orthonormal_basis(d)
        samples[literal] = (rel @ e1, np.hypot(rel @ e1, rel @ e2))
    n, m = samples[True][0].size, samples[False][0].size
    assert n > 2000 and m > 2000
    critical = KS_1PCT * math.sqrt((n + m) / (n * m))
    for component in range(2):  # one lateral axis, and the distance from the field line
        assert ks_two_sample(samples[True][component], samples[False][component]) < critical


def test_penetration_depth_matches_the_literal_walk():
    # The light's distribution along the path (power-weighted t), the end depth spread by dL = 0.5.
    # Both walks' randomness is per beam (their end), so the beams count as the samples; points
    # are discrete in t to within a step (dt), the tolerance's second term.
    kw = dict(per_point=60, dt=0.01, path_variation=0.5)
    cats = {literal: collect(small(literal, **kw)) for literal in (True, False)}
    n = len(np.unique(cats[True]["beam_id"]))
    gap = ks_two_sample(cats[True]["t"], cats[False]["t"], cats[True]["power"], cats[False]["power"])
    assert gap < KS_1PCT * math.sqrt(2.0 / n) + 0.01
    # The deepest tenth of the path holds about the light the literal walk's ends leave there:
    # E over zeta of the share of [0.9, 1] in [0, t_max], the integral of -ln(t)/dL over it,
    # here a little more (both walks emit a step's energy at its end, dt/3 = 0.003 deeper in t).
    expect = (0.1 + 0.9 * math.log(0.9)) / 0.5
    deep = {literal: cat["power"][cat["t"] > 0.9].sum() / cat["power"].sum() for literal, cat in cats.items()}
    assert deep[False] == pytest.approx(expect, rel=0.1)
    assert deep[True] == pytest.approx(deep[False], rel=0.15)  # the literal's own ends: ~5 % noise


@pytest.mark.parametrize("path_variation", [0.0, 0.1, 1.0])
@pytest.mark.parametrize("voxel_m", [128.0, 400.0, 2000.0])
def test_each_beam_deposits_its_power(path_variation, voxel_m):
    p = small(False, voxel_m=voxel_m, per_point=2, path_variation=path_variation)
    _, plans = plan(p)
    sp = plans[0]
    if voxel_m == 128.0:
        assert sp.nodes > beams.NODES_PER_STEP  # 250 m between beams: the sparse rule's nodes
    cat = collect(p)
    per_beam = np.bincount(cat["beam_id"] - sp.beam_offset, weights=cat["power"], minlength=sp.beams)
    np.testing.assert_allclose(per_beam, sp.beam_power, rtol=1e-9)
    assert cat["t"].max() <= 1.0 and cat["t"].min() >= 0.0 and (cat["power"] >= 0.0).all()


def test_nodes_follow_what_the_voxels_resolve():
    # sigma = L sin(alpha) sqrt(dt/3) = 225 m for the default preset's 155 km paths
    assert [nodes_per_step(155e3, 1 / 300, 2.5, v) for v in (128.0, 200.0, 400.0, 600.0, 1000.0, 4000.0)] == [
        4,
        4,
        2,
        2,
        1,
        1,
    ]
    assert nodes_per_step(155e3, 1 / 300, 0.0, 10.0) == 1  # no loss cone: no lateral spread to fill
