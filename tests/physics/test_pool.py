# SPDX-License-Identifier: GPL-3.0-or-later
"""Start points pooled to a least spacing (``beams.pool_spacing_voxels``, the preview's lever):
each run of neighbours along a layer launches one beam from its middle point carrying the run's
light, so a sheet's power, and the light of every stretch of it, is kept."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from physics import quality
from physics.beams import count_beams, plan, pool_start_points, simulate
from physics.params import AuroraParams, BeamParams, GridParams, SheetParams, load_preset, with_overrides
from physics.sheets import SheetGeometry


def geometry(counts=(10, 7), length=10.0, weight=True, seed=0):
    """Two layers of start points interleaved in along-path order, as _along_path_order leaves them."""
    rng = np.random.default_rng(seed)
    layer = np.concatenate([np.full(n, k) for k, n in enumerate(counts)])
    material = np.concatenate([np.sort(rng.uniform(0.0, length, n)) for n in counts])
    order = np.argsort(material, kind="stable")
    layer, material = layer[order], material[order]
    m = layer.size
    points = np.column_stack([material, layer.astype(float), np.full(m, 1e5)])
    w = rng.uniform(0.2, 3.0, m) if weight else None
    return SheetGeometry(
        start_points=points,
        layer=layer,
        s=material.copy(),
        on_fold=np.arange(m) % 3 == 0,
        centre=points + [0.0, 0.0, 1.0],
        phase=np.arange(m, dtype=float),
        folds=np.zeros((0, 2)),
        length=length,
        footprint_area=1.0,
        sheet_index=0,
        member=0,
        weight=None if w is None else w / w.mean(),
        material=material,
        noise_points=points - [0.5, 0.0, 0.0],
    )


@pytest.mark.parametrize("weighted", [True, False])
def test_each_run_of_a_layer_becomes_its_middle_point_carrying_the_runs_weight(weighted):
    g = geometry(weight=weighted)
    pooled = pool_start_points(g, 3.0)
    # Layer 0: 10 points over 10 m, runs of round(3 / 1) = 3: [0-2] [3-5] [6-8] [9], middles 1, 4, 7, 9.
    # Layer 1: 7 points, runs of round(3 / (10/7)) = 2: [0-1] [2-3] [4-5] [6], middles 1, 3, 5, 6.
    expect_middles = {0: [1, 4, 7, 9], 1: [1, 3, 5, 6]}
    runs = {0: [(0, 3), (3, 6), (6, 9), (9, 10)], 1: [(0, 2), (2, 4), (4, 6), (6, 7)]}
    source = g.weight if weighted else np.ones(g.count)
    total = source.sum()
    expected_weight = {}
    for layer in (0, 1):
        members = np.flatnonzero(g.layer == layer)
        for middle, (a, b) in zip(expect_middles[layer], runs[layer]):
            expected_weight[int(members[middle])] = source[members[a:b]].sum()
    kept = sorted(expected_weight)
    np.testing.assert_array_equal(pooled.start_points, g.start_points[kept])
    np.testing.assert_array_equal(pooled.layer, g.layer[kept])
    np.testing.assert_array_equal(pooled.material, g.material[kept])
    # every per-point field follows its point (each differs from point to point here)
    for name in ("s", "on_fold", "centre", "phase", "noise_points"):
        np.testing.assert_array_equal(getattr(pooled, name), getattr(g, name)[kept], err_msg=name)
    assert np.all(np.diff(pooled.material) >= 0.0)  # still in along-path order
    # Weights: the runs' sums, rescaled to mean 1 (so the sheet's power is shared the same way).
    w = np.array([expected_weight[i] for i in kept])
    np.testing.assert_allclose(pooled.weight, w * (len(kept) / total), rtol=1e-12)
    assert pooled.weight.mean() == pytest.approx(1.0, rel=1e-12)


def test_a_layer_too_sparse_to_pool_keeps_every_point_and_its_weight_beside_a_pooled_one():
    # layer 0: 2 points over 10 m, round(3 x 2 / 10) = 1 (kept as they are); layer 1: 10 points,
    # runs of 3 (middles 1, 4, 7, 9); the sparse layer comes first, so the pooled one follows it
    g = geometry(counts=(2, 10), seed=3)
    pooled = pool_start_points(g, 3.0)
    sparse, dense = np.flatnonzero(g.layer == 0), np.flatnonzero(g.layer == 1)
    kept = np.sort(np.concatenate([sparse, dense[[1, 4, 7, 9]]]))
    np.testing.assert_array_equal(pooled.start_points, g.start_points[kept])
    weight = g.weight.copy()
    for middle, (a, b) in zip([1, 4, 7, 9], [(0, 3), (3, 6), (6, 9), (9, 10)]):
        weight[dense[middle]] = g.weight[dense[a:b]].sum()
    np.testing.assert_allclose(pooled.weight, weight[kept] / weight[kept].mean(), rtol=1e-12)
    # a sheet that records no material coordinate (SheetGeometry's default: the same as s) pools
    # the same way and still records none
    unmarked = pool_start_points(dataclasses.replace(g, material=None), 3.0)
    assert unmarked.material is None
    np.testing.assert_array_equal(unmarked.start_points, pooled.start_points)
    # a sheet of one point is left as it is; two points in one run become one
    one = geometry(counts=(1,), seed=4)
    assert pool_start_points(one, 3.0) is one
    two = geometry(counts=(2,), seed=4)
    assert pool_start_points(two, 30.0).count == 1  # round(30 x 2 / 10) = 6: one run of both


def test_spacing_under_the_start_points_own_keeps_the_sheet_unchanged():
    g = geometry()
    assert pool_start_points(g, 1.0) is g  # runs of round(1.0) = 1 and round(0.7) = 1
    with pytest.raises(ValueError, match="spacing_m"):
        pool_start_points(g, 0.0)
    with pytest.raises(ValueError, match="spacing_m"):
        pool_start_points(g, math.nan)


def small(pool=None, **sheet):
    base = dict(
        points_km=((-30.0, 200.0), (30.0, 200.0)),
        wavelength_km=20.0,
        points_per_wave=20,
        layers=1,
        thickness_km=1.0,
        brightness_variation=0.5,
        brightness_scale_km=5.0,
        energy_flux=7.0,
    )
    base.update(sheet)
    return AuroraParams(
        seed=5,
        sheets=(SheetParams(**base),),
        beams=BeamParams(pool_spacing_voxels=pool),
        grid=GridParams(voxel_size_m=1000.0),
    )


def beam_power(params):
    """Power per beam (summed over its points), and the plans."""
    _, plans = plan(params)
    beams = sum(sp.beams for sp in plans)
    total = np.zeros(beams)
    for chunk in simulate(params):
        np.add.at(total, chunk.beam_id, chunk.power)
    return total, plans


def test_a_pooled_beam_carries_exactly_the_light_of_its_run():
    full, full_plans = beam_power(small())
    pooled, pooled_plans = beam_power(small(pool=3.0))  # 1 km voxels: runs of 3 start points, 3 km
    g_full, g_pool = full_plans[0].geometry, pooled_plans[0].geometry
    assert g_pool.count < g_full.count / 2.5
    # Per layer, beam j of the pooled sheet stands for the unpooled layer's beams of run j.
    for layer in np.unique(g_full.layer):
        members = np.flatnonzero(g_full.layer == layer)
        k = round(3000.0 * members.size / g_full.length)
        assert k == 3
        run_power = np.add.reduceat(full[members], np.arange(0, members.size, k))
        np.testing.assert_allclose(pooled[np.flatnonzero(g_pool.layer == layer)], run_power, rtol=1e-9)
    # So the sheet's power is the flux times its footprint, pooled or not.
    expect = 7.0 * 1e-3 * g_full.footprint_area  # erg cm^-2 s^-1 = 1e-3 W m^-2
    assert pooled.sum() == pytest.approx(expect, rel=1e-9) and full.sum() == pytest.approx(expect, rel=1e-9)


def test_pooling_finer_than_the_start_points_changes_no_point():
    a = [c.position for c in simulate(small())]
    b = [c.position for c in simulate(small(pool=0.2))]  # 200 m: under the 1 km spacing
    np.testing.assert_array_equal(np.concatenate(a), np.concatenate(b))


def test_the_preview_pools_start_points_to_half_a_preview_voxel_and_final_does_not():
    params = load_preset("folded_curtain")
    preview = quality.at_quality(params, "PREVIEW")
    assert preview.beams.pool_spacing_voxels == quality.PREVIEW_POOL_SPACING_VOXELS == 0.5
    assert quality.at_quality(params, "FINAL").beams.pool_spacing_voxels is None
    unpooled = with_overrides(preview, {"beams.pool_spacing_voxels": None})
    # 1 km start points, 4 km preview voxels: runs of two.
    assert count_beams(preview) == pytest.approx(count_beams(unpooled) / 2, abs=4)
    # The parameter stays out of the hash when unset (cached bakes keep their names).
    assert "pool_spacing_voxels" not in params.to_dict()["beams"]


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, 100.0])
def test_a_bad_pool_spacing_is_refused_naming_the_parameter_and_range(bad):
    with pytest.raises(ValueError, match=r"beams\.pool_spacing_voxels.*\[0\.01, 64\]"):
        with_overrides(load_preset("folded_curtain"), {"beams.pool_spacing_voxels": bad})
