# SPDX-License-Identifier: GPL-3.0-or-later
"""Exposure blur: time samples from the shutter and the fastest drift; the grid is their mean."""

from __future__ import annotations

import numpy as np
import pytest

from physics import motion, vdb
from physics.bake import bake
from physics.params import AuroraParams, load_preset, with_overrides


def test_time_samples_follow_shutter_drift_and_voxel():
    still = AuroraParams()
    assert motion.time_samples(still) == 1 and list(motion.sample_times(still)) == [0.0]
    moving = with_overrides(still, {"grid.shutter_s": 8.0, "sheet.drift_kms": [2.5, 0.0]})
    assert motion.time_samples(moving) == 20  # 20 km of drift over 1 km voxels
    assert motion.time_samples(with_overrides(moving, {"grid.voxel_size_m": 4000.0})) == 5
    assert motion.time_samples(with_overrides(moving, {"grid.time_samples": 3})) == 3
    assert motion.time_samples(with_overrides(moving, {"grid.shutter_s": 3600.0})) == motion.MAX_TIME_SAMPLES
    times = motion.sample_times(moving)
    assert times.mean() == pytest.approx(0.0, abs=1e-12) and times.max() - times.min() == pytest.approx(8.0 * 19 / 20)


def test_at_time_moves_sheets_by_their_drift_only():
    p = with_overrides(load_preset("folded_curtain"), {"sheet.drift_kms": [0.0, -2.0]})
    moved = motion.at_time(p, 5.0)
    np.testing.assert_allclose(
        np.array(moved.sheets[0].points_km) - np.array(p.sheets[0].points_km), [[0.0, -10.0], [0.0, -10.0]]
    )
    assert moved.seed == p.seed and moved.field == p.field
    assert motion.at_time(p, 0.0) is p


def test_bad_drift_is_a_clear_error():
    with pytest.raises(ValueError, match="drift_kms"):
        with_overrides(AuroraParams(), {"sheet.drift_kms": [0.0, float("nan")]})
    with pytest.raises(ValueError, match="drift_kms"):
        with_overrides(AuroraParams(), {"sheet.drift_kms": [100.0, 0.0]})


def test_blurred_grid_keeps_light_and_centre_and_spreads_along_the_drift(tmp_path):
    base = with_overrides(
        load_preset("homogeneous_arc"),
        {"grid.voxel_size_m": 2000.0, "sheet.points_km": [[-40.0, 150.0], [40.0, 150.0]]},
    )
    blurred = with_overrides(base, {"grid.shutter_s": 10.0, "sheet.drift_kms": [0.0, 2.0]})  # 20 km north
    still_stats = bake(base, tmp_path / "still.vdb", spread=False)
    blur_stats = bake(blurred, tmp_path / "blur.vdb", spread=False)
    assert blur_stats["points"] == 10 * still_stats["points"]
    for name, photons in still_stats["photons_per_s"].items():
        assert blur_stats["photons_per_s"][name] == pytest.approx(photons, rel=1e-3)

    def north_moments(path):
        grid = vdb.read_grids(path)["emission_5577"]
        y = (np.arange(grid["array"].shape[1]) + grid["index_min"][1]) * 2000.0
        profile = grid["array"].sum(axis=(0, 2))
        mean = y @ profile / profile.sum()
        return mean, np.average((y - mean) ** 2, weights=profile)

    still_mean, still_var = north_moments(tmp_path / "still.vdb")
    blur_mean, blur_var = north_moments(tmp_path / "blur.vdb")
    assert blur_mean == pytest.approx(still_mean, abs=200.0)
    n, travel = 10, 20e3  # n instants spread over travel·(n-1)/n: variance of a uniform comb
    assert blur_var - still_var == pytest.approx(travel**2 * (n**2 - 1) / (12 * n**2), rel=0.05)
