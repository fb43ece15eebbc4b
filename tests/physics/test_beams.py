# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.beams: the seed §3.2 walk, its statistics, power bookkeeping, determinism, streaming.

These check the literal walk (``beams.literal``); tests/physics/test_expected_walk.py checks the
expected walk the bake deposits against it. Statistical tolerances are stated next to each check
(k-sigma of the estimator).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics.beams import (
    EmissionChunk,
    collisions_from_energy,
    count_beams,
    plan,
    simulate,
    step_from_energy,
)
from physics.frame import altitude
from physics.params import AuroraParams, BeamParams, SheetParams, load_preset


def small(beams=None, seed=3, field=None, **sheet):
    base = dict(
        points_km=((-20.0, 200.0), (20.0, 200.0)), wavelength_km=20.0, points_per_wave=20, layers=0, thickness_km=1.0
    )
    base.update(sheet)
    kw = {}
    if field is not None:
        kw["field"] = field
    return AuroraParams(seed=seed, sheets=(SheetParams(**base),), beams=beams or BeamParams(literal=True), **kw)


def collect(params, **kw):
    chunks = list(simulate(params, **kw))
    cat = {
        f: np.concatenate([getattr(c, f) for c in chunks])
        for f in ("position", "altitude", "beam_id", "energy_kev", "t", "power")
    }
    return chunks, cat


def per_beam(cat):
    """Points grouped by beam (stable: keeps each beam's step order)."""
    order = np.argsort(cat["beam_id"], kind="stable")
    ids, first, counts = np.unique(cat["beam_id"][order], return_index=True, return_counts=True)
    return order, ids, first, counts


def test_chunk_fields_match_the_contract():
    chunks, cat = collect(small())
    c = chunks[0]
    assert isinstance(c, EmissionChunk)
    n = len(c)
    assert c.position.shape == (n, 3) and c.position.dtype == np.float64
    assert c.altitude.shape == (n,) and c.altitude.dtype == np.float64
    assert c.beam_id.dtype == np.int64 and c.energy_kev.dtype == np.float32
    assert c.t.dtype == np.float32 and c.power.dtype == np.float64
    np.testing.assert_allclose(cat["altitude"], altitude(cat["position"]))
    assert np.all((cat["t"] > 0) & (cat["t"] <= 1))
    assert np.all(cat["power"] > 0)
    assert np.all(cat["energy_kev"] == 10.0)
    for f in cat.values():
        assert np.isfinite(f).all()


def test_energy_to_collisions_and_dt():
    assert collisions_from_energy(10.0) == pytest.approx(300.0)
    assert step_from_energy(10.0) == pytest.approx(1 / 300)
    assert step_from_energy(1.0) == pytest.approx(1 / 30)
    assert step_from_energy(0.1) == pytest.approx(1 / 3)
    np.testing.assert_allclose(collisions_from_energy(np.array([1.0, 100.0])), [30.0, 3000.0])
    _, plans = plan(small(beams=BeamParams(literal=True, dt=0.01)))
    assert plans[0].dt == 0.01


def test_beam_ids_are_global_and_complete():
    p = small(count=2, spacing_km=20.0)
    _, cat = collect(p)
    ids = np.unique(cat["beam_id"])
    np.testing.assert_array_equal(ids, np.arange(count_beams(p)))


@pytest.mark.parametrize("alpha_deg", [0.0, 2.5])
def test_mean_along_field_descent_per_step_is_L_dt_over_2(alpha_deg):
    bp = BeamParams(
        literal=True, loss_cone_deg=alpha_deg, loss_cone_decrease_deg=0.0, path_variation=0.0, depth_noise_km=0.0
    )
    p = small(beams=bp)
    d, plans = plan(p)
    sp = plans[0]
    _, cat = collect(p)
    order, ids, first, counts = per_beam(cat)
    pos = cat["position"][order]
    start = sp.start[ids // sp.per_point]
    prev = np.empty_like(pos)
    prev[1:] = pos[:-1]
    prev[first] = start
    step_along = (pos - prev) @ d
    L = np.repeat(sp.L[ids // sp.per_point], counts)
    ratio = step_along / (L * sp.dt / 2 * math.cos(math.radians(alpha_deg)))
    # xi uniform: per-step sd/mean = 0.577; the mean over N steps has sd 0.577/sqrt(N); allow 5 sd
    tol = 5 * 0.577 / math.sqrt(ratio.size)
    assert ratio.mean() == pytest.approx(1.0, abs=tol)
    assert ratio.max() <= 2.0 + 1e-6 and ratio.min() >= 0.0


def test_lateral_spread_matches_the_random_walk():
    alpha = 2.5
    bp = BeamParams(
        literal=True,
        per_point=20,
        loss_cone_deg=alpha,
        loss_cone_decrease_deg=0.0,
        path_variation=0.0,
        depth_noise_km=0.0,
    )
    p = small(beams=bp)
    d, plans = plan(p)
    sp = plans[0]
    _, cat = collect(p)
    order, ids, first, counts = per_beam(cat)
    theta = math.radians(alpha)
    for k in (10, 100, 400):
        ok = counts > k
        idx = order[first[ok] + k - 1]  # the k-th deflection point
        rel = cat["position"][idx] - sp.start[ids[ok] // sp.per_point]
        lateral = rel - np.outer(rel @ d, d)
        r2 = np.einsum("ij,ij->i", lateral, lateral)
        L = sp.L[ids[ok] // sp.per_point]
        # E|r_k|^2 = k E[(L dt xi)^2] sin^2(theta) = k L^2 dt^2 sin^2(theta) / 3
        expect = k * (L * sp.dt) ** 2 * math.sin(theta) ** 2 / 3
        ratio = r2 / expect
        # |r|^2 of a 2D walk has sd ~ its mean: the mean of N has sd ~ 1/sqrt(N); allow 5 sd
        assert ratio.mean() == pytest.approx(1.0, abs=5 / math.sqrt(ok.sum()))


def test_tilt_decreases_with_depth():
    # theta = alpha_D - t d_alpha: with d_alpha = alpha_D the lateral steps vanish at t = 1
    a = 3.0
    bp = BeamParams(
        literal=True, per_point=10, loss_cone_deg=a, loss_cone_decrease_deg=a, path_variation=0.0, depth_noise_km=0.0
    )
    p = small(beams=bp)
    d, plans = plan(p)
    _, cat = collect(p)
    order, ids, first, counts = per_beam(cat)
    pos = cat["position"][order]
    t = cat["t"][order].astype(float)
    step = np.diff(pos, axis=0)
    same = np.ones(len(pos) - 1, bool)
    same[first[1:] - 1] = False
    step, tt = step[same], t[1:][same]
    lat = np.linalg.norm(step - np.outer(step @ d, d), axis=1)
    along = step @ d
    tilt = np.arctan2(lat, along)
    expect = np.radians(a) * (1 - tt)
    # steps under 1 % of the mean are left out: their float32 lateral walk is only good to ~1e-5 m
    big = along > 0.01 * along.mean()
    np.testing.assert_allclose(tilt[big], expect[big], atol=2e-4)


def test_end_depths_follow_the_path_variation():
    dl = 0.5
    bp = BeamParams(literal=True, per_point=50, path_variation=dl, depth_noise_km=0.0)
    p = small(beams=bp)
    _, plans = plan(p)
    dt = plans[0].dt
    _, cat = collect(p)
    order, ids, first, counts = per_beam(cat)
    t_end = cat["t"][order[first + counts - 1]].astype(float)
    u = np.sort((1.0 - t_end) / dl)  # uniform on [0, 1] (zeta), shifted by at most dt/dL
    n = u.size
    assert u.min() >= -1e-6 and u.max() <= 1.0 + dt / dl + 1e-6
    ks = np.max(np.abs(u - (np.arange(1, n + 1) - 0.5) / n))
    assert ks < 1.63 / math.sqrt(n) + dt / dl  # Kolmogorov-Smirnov at the 1 % level


def test_beams_end_at_the_display_bottom_without_perturbations():
    bp = BeamParams(literal=True, per_point=5, path_variation=0.0, depth_noise_km=0.0)
    p = small(beams=bp, top_km=230.0, bottom_km=110.0)
    _, cat = collect(p)
    order, ids, first, counts = per_beam(cat)
    h_end = cat["altitude"][order[first + counts - 1]]
    # t_end lies within one step of 1: one step descends at most L dt sin(I) ~ 0.8 km here
    assert np.all(np.abs(h_end - 110e3) < 1.0e3)
    assert cat["altitude"].max() < 230e3 + 1.5e3


def test_correlated_depth_noise_makes_neighbours_end_together():
    def end_alt(noise_km):
        bp = BeamParams(literal=True, path_variation=0.0, depth_noise_km=noise_km, depth_noise_scale_km=30.0)
        p = small(beams=bp, points_km=((-200.0, 200.0), (200.0, 200.0)), thickness_km=0.0, layers=0)
        _, cat = collect(p)
        order, ids, first, counts = per_beam(cat)
        return cat["altitude"][order[first + counts - 1]], ids

    h, ids = end_alt(10.0)
    layer0 = h[: h.size // 2]  # layer 0, along the sheet (1 km apart)
    dev = layer0 - layer0.mean()
    assert dev.std() > 1e3  # the noise moves the ends by kilometres
    assert np.corrcoef(dev[:-1], dev[1:])[0, 1] > 0.9  # neighbours together
    far = 60  # two correlation lengths apart
    assert abs(np.corrcoef(dev[:-far], dev[far:])[0, 1]) < 0.6
    h0, _ = end_alt(0.0)
    assert h0.std() < 0.5e3


def test_power_sums_to_flux_times_footprint_per_sheet():
    p = small(count=3, spacing_km=15.0, energy_flux=7.0)
    d, plans = plan(p)
    _, cat = collect(p)
    for sp in plans:
        sel = (cat["beam_id"] >= sp.beam_offset) & (cat["beam_id"] < sp.beam_offset + sp.beams)
        expect = 7.0 * 1e-3 * sp.geometry.footprint_area  # erg cm^-2 s^-1 = 1e-3 W m^-2
        assert cat["power"][sel].sum() == pytest.approx(expect, rel=1e-9)


def test_same_seed_same_points_independent_of_chunk_size():
    p = small()
    _, ref = collect(p)
    for chunk in (1000, 7):
        chunks, cat = collect(p, chunk_points=chunk)
        assert max(len(c) for c in chunks) <= chunk
        for f in ref:
            np.testing.assert_array_equal(cat[f], ref[f])
    _, other = collect(small(seed=4))
    assert other["position"].shape != ref["position"].shape or not np.array_equal(other["position"], ref["position"])


def test_default_preset_bakes_quickly_and_sanely():
    p = load_preset("folded_curtain")
    n = 0
    hmin, hmax = np.inf, -np.inf
    for c in simulate(p):
        n += len(c)
        hmin, hmax = min(hmin, c.altitude.min()), max(hmax, c.altitude.max())
    assert 5e5 < n < 5e6
    assert 90e3 < hmin < 110e3 and 240e3 < hmax < 270e3


def test_southern_hemisphere_beams_descend():
    from physics.params import FieldParams

    p = small(field=FieldParams(inclination_deg=-70.0, declination_deg=-20.0))
    _, cat = collect(p)
    order, ids, first, counts = per_beam(cat)
    h = cat["altitude"][order]
    same = np.ones(h.size - 1, bool)
    same[first[1:] - 1] = False
    assert np.all(np.diff(h)[same] < 0)


def test_progress_reports_fractions_up_to_one():
    seen = []
    for _ in simulate(small(beams=BeamParams(literal=True, per_point=30)), progress=seen.append):
        pass
    assert seen and seen[-1] == 1.0 and all(0 < a <= b for a, b in zip(seen, seen[1:]))


@pytest.mark.parametrize("bad", [0, -5, 2.5, True])
def test_chunk_points_must_be_a_positive_integer(bad):
    with pytest.raises(ValueError, match="chunk_points"):
        next(simulate(small(), chunk_points=bad))


@pytest.mark.parametrize("inc, dec", [(78.0, 10.0), (55.0, -35.0), (-70.0, 120.0)])
def test_altitude_is_that_of_the_chunk_positions(inc, dec):
    # h is |P - C| - R from the walk's own float64 numbers: it matches frame.altitude of the
    # returned positions to float64 rounding (< 1e-6 m), for any field direction
    from physics.params import FieldParams

    p = small(beams=BeamParams(literal=True, per_point=3), field=FieldParams(inclination_deg=inc, declination_deg=dec))
    _, cat = collect(p)
    assert np.abs(cat["altitude"] - altitude(cat["position"])).max() < 1e-6


def test_along_field_distance_is_the_integral_of_cos_theta():
    # s = (P - P0) . d = L (t - c(t)) = L (sin a - sin(a - t da)) / da, the exact integral (Notes);
    # to the rounding of the chunk's float32 t (~1e-7 L at most, ~1.5e-8 L on average)
    a, da = 6.0, 4.0
    bp = BeamParams(
        literal=True, per_point=4, loss_cone_deg=a, loss_cone_decrease_deg=da, path_variation=0.3, depth_noise_km=0.0
    )
    p = small(beams=bp)
    d, plans = plan(p)
    sp = plans[0]
    _, cat = collect(p)
    src = cat["beam_id"] // sp.per_point
    s = np.einsum("ij,j->i", cat["position"] - sp.start[src], d)
    t = cat["t"].astype(float)
    ar, dar = math.radians(a), math.radians(da)
    expect = sp.L[src] * (math.sin(ar) - np.sin(ar - t * dar)) / dar
    assert np.abs(s - expect).max() < 3e-7 * sp.L.max()
    assert np.abs(s - expect).mean() < 5e-8 * sp.L.max()


def test_streamed_chunks_stay_valid_while_views_of_them_are_kept():
    # output arrays are reused for later rounds only when no view of them is left
    p = small(beams=BeamParams(literal=True, per_point=40))
    kept, copies = [], []
    for c in simulate(p, chunk_points=5000):
        kept.append((c.position[:, 2], c.altitude[1:], c.t))  # views only; the chunk is dropped
        copies.append((c.position[:, 2].copy(), c.altitude[1:].copy(), c.t.copy()))
    assert len(kept) > 3
    for views, ref in zip(kept, copies):
        for v, r in zip(views, ref):
            np.testing.assert_array_equal(v, r)
    _, cat = collect(p)
    np.testing.assert_array_equal(np.concatenate([v[0] for v in kept]), cat["position"][:, 2])
    # a consumer that drops every chunk before the next (the arrays are reused) sees the same points
    streamed = [
        np.column_stack([c.position, c.altitude, c.t, c.power, c.beam_id, c.energy_kev])
        for c in simulate(p, chunk_points=5000)
    ]
    ref = np.column_stack([cat[f] for f in ("position", "altitude", "t", "power", "beam_id", "energy_kev")])
    np.testing.assert_array_equal(np.concatenate(streamed), ref)


def test_kept_chunks_hold_no_more_memory_than_their_points():
    # reused output arrays are sized for the largest round; smaller rounds get their own size
    import tracemalloc

    p = small(beams=BeamParams(literal=True, per_point=30))
    tracemalloc.start()
    chunks = list(simulate(p))
    held, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    n = sum(len(c) for c in chunks)
    per_point = 3 * 8 + 8 + 8 + 4 + 4 + 8  # position, altitude, beam_id, energy_kev, t, power
    assert held < 1.25 * n * per_point + 2e6
