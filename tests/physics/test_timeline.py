# SPDX-License-Identifier: GPL-3.0-or-later
"""Animation time: the time model, frame parameters, travelling curls, pulsation, VDB sequences."""

from __future__ import annotations

import doctest
import os

import numpy as np
import pytest

from physics import beams, motion, timeline, vdb
from physics.bake import bake_grids
from physics.params import AuroraParams, load_preset, with_overrides

REAL_1FPS = timeline.TimeModel(mode="real_time", fps=1.0, exposure_s=0.0)


def _small(**sheet):
    """A 400 km sheet at 4 km voxels: a bake of it takes a fraction of a second."""
    base = {
        "seed": 3,
        "grid": {"voxel_size_m": 4000.0, "spread": False},
        "beams": {"dt": 1 / 60, "depth_noise_km": 5.0},
        "sheets": [
            {
                "points_km": [[-200.0, 200.0], [200.0, 200.0]],
                "thickness_km": 1.0,
                "layers": 0,
                "wavelength_km": 20.0,
                "points_per_wave": 10,
                "top_km": 200.0,
                "bottom_km": 100.0,
                **sheet,
            }
        ],
    }
    return AuroraParams.from_dict(base)


def test_doctests():
    assert doctest.testmod(motion).failed == 0


def test_time_model_maps_frames_to_aurora_time_and_shutter():
    real = timeline.TimeModel(mode="real_time", fps=60.0, exposure_s=1 / 120, frame_start=1)
    assert real.frame_time_s(61) == pytest.approx(1.0)
    assert real.shutter_frames == pytest.approx(0.5)
    lapse = timeline.TimeModel(mode="time_lapse", fps=24.0, interval_s=10.0, exposure_s=8.0, frame_start=5)
    assert lapse.frame_time_s(7) == pytest.approx(20.0) and lapse.frame_time_s(5) == 0.0
    assert lapse.shutter_frames == pytest.approx(0.8)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fps": 0.0}, "fps = 0.0 is out of range"),
        ({"fps": float("nan")}, "fps"),
        ({"mode": "time_lapse", "interval_s": 4.0, "exposure_s": 8.0}, "exposure_s = 8 s is longer than interval_s"),
        ({"mode": "real_time", "fps": 24.0, "exposure_s": 8.0}, "use time-lapse"),
        ({"exposure_s": -1.0}, "exposure_s"),
        ({"frame_start": -3}, "frame_start = -3 is out of range"),
        ({"mode": "slow"}, "time mode"),
    ],
)
def test_bad_time_model_is_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        timeline.TimeModel(**kwargs)


def test_bad_motion_parameters_are_clear_errors():
    with pytest.raises(ValueError, match=r"curl_speed_kms = 100.0 is out of range; valid range \[-20, 20\]"):
        with_overrides(AuroraParams(), {"sheet.curl_speed_kms": 100.0})
    with pytest.raises(ValueError, match=r"drift_kms.*is out of range; valid range \[-50, 50\]"):
        with_overrides(AuroraParams(), {"sheet.drift_kms": [300.0, 0.0]})
    with pytest.raises(ValueError, match="pulse_period_s = 0.1 is too short"):
        with_overrides(AuroraParams(), {"sheet.pulse_period_s": 0.1})
    with pytest.raises(ValueError, match="frame = -1 is out of range"):
        timeline.frame_params(AuroraParams(), -1, REAL_1FPS)


def test_frame_params_of_a_still_or_object_drifted_aurora_share_one_hash():
    still = load_preset("folded_curtain")
    tm = timeline.TimeModel()
    hashes = {timeline.frame_params(still, f, tm).parameter_hash() for f in (1, 2, 50)}
    assert len(hashes) == 1
    drifting = with_overrides(still, {"sheet.drift_kms": [0.0, 2.5]})
    # Cycles blurs the object's motion: the bake is the still sheet in its own frame.
    frames = [timeline.frame_params(drifting, f, tm, blur_drift=False) for f in (1, 9)]
    assert (
        frames[0].parameter_hash() == frames[1].parameter_hash() == timeline.frame_params(still, 1, tm).parameter_hash()
    )
    # Baked blur keeps the sheet where it is and averages the drift over the exposure only.
    blurred = timeline.frame_params(drifting, 9, tm)
    assert blurred.grid.shutter_s == 8.0 and blurred.sheets[0].points_km == drifting.sheets[0].points_km
    moved = timeline.frame_params(drifting, 9, tm, move=True)  # 80 s later, 200 km north
    np.testing.assert_allclose(np.array(moved.sheets[0].points_km)[:, 1], [400.0, 400.0])


def test_curls_travel_along_the_sheet_with_the_same_beams():
    v = 8.5  # km/s, the seed's curls
    p = _small(
        curl_speed_kms=v,
        fold_spacing_points=60,
        fold_jitter=0.0,
        fold_width_km=20.0,
        fold_amplitude_km=15.0,
        fold_stage=0.7,
    )
    centroids = []
    for frame in (2, 3):  # aurora time 1 s and 2 s
        fp = timeline.frame_params(p, frame, REAL_1FPS)
        _, plans = beams.plan(fp)
        geometry = plans[0].geometry
        assert geometry.folds.shape[0] >= 1
        fold_beams = np.flatnonzero(geometry.on_fold & (geometry.s < geometry.s.max() / 2))
        xs, ws = [], []
        for chunk in beams.simulate(fp):
            on = np.isin(chunk.beam_id, fold_beams)
            xs.append(chunk.position[on, 0])
            ws.append(chunk.power[on])
        x, w = np.concatenate(xs), np.concatenate(ws)
        centroids.append(np.sum(x * w) / np.sum(w))
    assert (centroids[1] - centroids[0]) / 1e3 == pytest.approx(v * 1.0, rel=0.1)
    print(f"fold centroid moved {(centroids[1] - centroids[0]) / 1e3:.4f} km in 1 s at {v} km/s")


def test_still_curls_give_identical_frames_and_moving_curls_keep_the_beams():
    still = _small(fold_spacing_points=60)
    grids = [bake_grids(timeline.frame_params(still, f, REAL_1FPS))[0] for f in (1, 7)]
    lo, hi = grids[0].index_bbox()
    assert [b.tolist() for b in grids[1].index_bbox()] == [lo.tolist(), hi.tolist()]
    shape = tuple(int(n) for n in hi - lo + 1)
    np.testing.assert_array_equal(grids[0].dense(lo, shape), grids[1].dense(lo, shape))
    moving = with_overrides(still, {"sheet.curl_speed_kms": 3.0})
    counts = [sum(p.beams for p in beams.plan(timeline.frame_params(moving, f, REAL_1FPS))[1]) for f in (1, 5, 40)]
    assert len(set(counts)) == 1  # the pattern re-enters at the start: no beam is born or lost


def test_pulsation_has_the_set_period_and_duty_cycle():
    period, duty = 7.0, 0.35
    p = _small(pulse_period_s=period, pulse_duty=duty, pulse_phase=0.2, points_per_wave=2)
    tm = timeline.TimeModel(mode="real_time", fps=10.0, exposure_s=0.0)
    frames = np.arange(1, 601)  # 60 s at 10 fps
    light = np.array(
        [sum(sp.beam_power * sp.beams for sp in beams.plan(timeline.frame_params(p, int(f), tm))[1]) for f in frames]
    )
    n = 16 * light.size  # zero-padded: bins of 1/960 Hz, the period is not a whole fraction of 60 s
    spectrum = np.abs(np.fft.rfft(light - light.mean(), n=n))
    freqs = np.fft.rfftfreq(n, d=tm.seconds_per_frame)
    peak = freqs[np.argmax(spectrum)]
    assert 1.0 / peak == pytest.approx(period, rel=0.02)
    assert np.mean(light > 0.5 * light.max()) == pytest.approx(duty, abs=0.02)
    # The grids follow the light (same beams, power scaled): an on frame and a half-on frame.
    on, edge = (int(frames[np.argmax(light)]), int(frames[np.argmin(np.abs(light - 0.5 * light.max()))]))
    photons = [bake_grids(timeline.frame_params(p, f, tm))[0].total_photons() for f in (on, edge)]
    ratio = light[edge - 1] / light[on - 1]
    np.testing.assert_allclose(photons[1], photons[0] * ratio, rtol=1e-5)


def test_exposure_averages_pulsation_and_flicker():
    s = with_overrides(_small(pulse_period_s=8.0, pulse_duty=0.5), {"grid.shutter_s": 80.0})
    assert motion.time_samples(s) == 64  # capped; 10 periods x 8
    flicker = with_overrides(_small(flicker_hz=10.0, flicker_fraction=0.2), {"grid.shutter_s": 1 / 60})
    assert motion.time_samples(flicker) == 2
    t = np.linspace(0.0, 1.0, 10001)
    assert np.mean(motion.intensity_factor(flicker.sheets[0], t)) == pytest.approx(1.0, abs=1e-3)


def test_animated_flux_doubles_the_light_with_the_same_beams():
    p = _small(energy_flux=5.0)
    tm = timeline.TimeModel()
    first = bake_grids(timeline.frame_params(p, 1, tm))
    tenth = bake_grids(timeline.frame_params(with_overrides(p, {"sheet.energy_flux": 10.0}), 10, tm))
    assert first[1]["points"] == tenth[1]["points"]
    np.testing.assert_allclose(tenth[0].total_photons(), 2.0 * first[0].total_photons(), rtol=1e-6)


def _sequence(params, frames, folder, tm=REAL_1FPS):
    return timeline.plan_sequence(
        {f: timeline.frame_params(params, f, tm) for f in frames}, folder, fingerprint="test", digits=4
    )


def _grids(path):
    return {name: (g["array"], tuple(g["index_min"])) for name, g in vdb.read_grids(path).items()}


def test_sequence_bake_resumes_after_cancel_without_partial_frames(tmp_path):
    p = _small(curl_speed_kms=5.0)
    jobs = _sequence(p, range(1, 5), tmp_path)
    assert [j.path.name for j in jobs] == ["aurora_0001.vdb", "aurora_0002.vdb", "aurora_0003.vdb", "aurora_0004.vdb"]
    seen = []

    def cancel_after_two():
        return len([j for j in jobs if j.path.exists()]) >= 2

    with pytest.raises(timeline.SequenceCancelled, match="finished frames are kept"):
        timeline.bake_sequence(jobs, cancel=cancel_after_two, progress=seen.append)
    names = sorted(os.listdir(tmp_path))
    assert names == ["aurora_0001.vdb", "aurora_0002.vdb"]  # whole frames only, no temporary file
    assert all(timeline.frame_is_baked(j) for j in jobs[:2])
    assert seen[-1]["done"] == 2 and 0.0 <= seen[-1]["fraction"] <= 1.0
    stats = timeline.bake_sequence(jobs)
    assert stats["reused"] == [1, 2] and stats["baked"] == [3, 4]
    again = timeline.bake_sequence(jobs)
    assert again["baked"] == [] and again["reused"] == [1, 2, 3, 4]
    # A changed setting re-bakes only the frames it changes (animated flux from frame 3 on).
    changed = {
        f: timeline.frame_params(with_overrides(p, {"sheet.energy_flux": 20.0}) if f >= 3 else p, f, REAL_1FPS)
        for f in range(1, 5)
    }
    redo = timeline.bake_sequence(timeline.plan_sequence(changed, tmp_path, fingerprint="test", digits=4))
    assert redo["reused"] == [1, 2] and redo["baked"] == [3, 4]


def test_still_sequence_bakes_one_frame_and_copies_it(tmp_path):
    jobs = _sequence(_small(), range(1, 4), tmp_path)
    stats = timeline.bake_sequence(jobs)
    assert stats["baked"] == [1] and stats["copied"] == [2, 3]
    a, c = _grids(jobs[0].path), _grids(jobs[2].path)
    for name in a:
        np.testing.assert_array_equal(a[name][0], c[name][0])


def test_frames_split_over_processes_equal_one_process(tmp_path):
    p = _small(curl_speed_kms=4.0, fold_spacing_points=60, pulse_period_s=6.0)
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    timeline.bake_sequence(_sequence(p, range(1, 7), one))
    # Two separate plans (a farm's split), the second in two worker processes.
    timeline.bake_sequence(_sequence(p, range(1, 4), two))
    stats = timeline.bake_sequence(_sequence(p, range(4, 7), two), workers=2)
    assert stats["baked"] == [4, 5, 6]
    for frame in range(1, 7):
        a, b = _grids(one / f"aurora_{frame:04d}.vdb"), _grids(two / f"aurora_{frame:04d}.vdb")
        assert a.keys() == b.keys()
        for name in a:
            assert a[name][1] == b[name][1]
            np.testing.assert_array_equal(a[name][0], b[name][0])


def test_motion_presets_carry_natures_numbers():
    arc = load_preset("drifting_arc")
    assert all(s.drift_kms == (0.0, -2.5) and s.curl_speed_kms == 8.5 for s in arc.sheets)  # seed §5
    assert all(s.brightness_variation > 0.0 for s in arc.sheets)  # seed §5: beams varied along the sheet
    assert motion.folds_evolve(arc.sheets[1])
    patches = load_preset("pulsating_patches")
    assert len(patches.sheets) >= 4
    periods = [s.pulse_period_s for s in patches.sheets]
    assert all(2.0 <= t <= 20.0 for t in periods) and sum(6.0 <= t <= 10.0 for t in periods) >= 2
    assert len({s.pulse_phase for s in patches.sheets}) == len(patches.sheets)
    for s in patches.sheets:
        assert 0.2 <= abs(s.drift_kms[0]) <= 0.3 and 10.0 <= 2 * s.thickness_km <= 100.0
        assert 10.0 <= s.length_km <= 100.0


def test_sequence_command_bakes_resumes_and_refuses_bad_input(tmp_path, capsys):
    from physics.__main__ import main

    args = [
        "sequence",
        "homogeneous_arc",
        "--out",
        str(tmp_path),
        "--set",
        "grid.voxel_size_m=8000",
        "--set",
        "grid.spread=false",
        "--set",
        "sheet.curl_speed_kms=3",
        "--real-time",
        "--fps",
        "2",
        "--exposure",
        "0",
    ]
    assert main([*args, "--frames", "1-2"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["aurora_0001.vdb", "aurora_0002.vdb"]
    assert main([*args, "--frames", "1-3"]) == 0
    assert "1 baked, 2 reused" in capsys.readouterr().out
    assert main([*args, "--frames", "3-1"]) == 2
    assert main([*args[:-2], "--exposure", "2", "--frames", "1-2"]) == 2
    err = capsys.readouterr().err
    assert "--frames '3-1'" in err and "exposure_s = 2 s is longer than one real-time frame" in err


# -- brightness along the sheet and evolving folds ------------------------------------------


def test_brightness_pattern_along_the_sheet_has_the_set_variation_and_length():
    from physics.sheets import along_sheet_weights

    length, scale, sigma = 20000e3, 50e3, 0.5  # 400 correlation lengths: sample statistics to ~5 %
    m = np.linspace(0.0, length, 400001)
    w = along_sheet_weights(m, length, scale, sigma, np.random.default_rng(7))
    log_w = np.log(w)
    assert w.mean() == pytest.approx(1.0, rel=1e-12) and w.min() > 0.0
    assert np.std(log_w) == pytest.approx(sigma, rel=0.1)
    n = (log_w - log_w.mean()) / np.std(log_w)
    lag = int(round(scale / (m[1] - m[0])))
    # Gaussian covariance of length l: correlation exp(-1/2) one length apart, ~0 at four lengths.
    assert np.mean(n[:-lag] * n[lag:]) == pytest.approx(np.exp(-0.5), abs=0.08)
    assert abs(np.mean(n[: -4 * lag] * n[4 * lag :])) < 0.1
    assert w[0] == pytest.approx(w[-1], rel=1e-9)  # periodic: the pattern re-enters seamlessly
    # A sheet far shorter than the length scale is nearly uniform (the normalisation removes the rest).
    short = along_sheet_weights(np.linspace(0.0, 10e3, 101), 10e3, 1000e3, sigma, np.random.default_rng(7))
    assert np.ptp(short) < 1e-6


def test_brightness_along_the_sheet_moves_power_between_beams_and_keeps_the_sheets():
    uniform = _small(fold_spacing_points=60)
    varied = with_overrides(uniform, {"sheet.brightness_variation": 0.6, "sheet.brightness_scale_km": 40.0})
    (plan_u,), (plan_v,) = beams.plan(uniform)[1], beams.plan(varied)[1]
    np.testing.assert_array_equal(plan_u.start, plan_v.start)  # same start points and beams
    weight = plan_v.geometry.weight
    assert plan_u.geometry.weight is None and weight.mean() == pytest.approx(1.0, rel=1e-12)
    assert np.std(np.log(weight)) > 0.1 and weight.max() / weight.min() > 1.5  # (10 lengths: a sample of it)

    def per_beam(params):
        total = np.zeros(sum(p.beams for p in beams.plan(params)[1]))
        for chunk in beams.simulate(params):
            np.add.at(total, chunk.beam_id, chunk.power)
        return total

    pu, pv = per_beam(uniform), per_beam(varied)
    assert pv.sum() == pytest.approx(pu.sum(), rel=1e-9)  # the sheet's power Q A is kept
    np.testing.assert_allclose(pv, pu * np.repeat(weight, plan_v.per_point), rtol=1e-9)


def test_brightness_pattern_travels_with_the_curls():
    v = 6.0  # km/s
    p = _small(curl_speed_kms=v, brightness_variation=0.5, brightness_scale_km=30.0)
    g1, g2 = (beams.plan(timeline.frame_params(p, f, REAL_1FPS))[1][0].geometry for f in (2, 4))  # 1 s, 3 s
    np.testing.assert_array_equal(g1.weight, g2.weight)  # each start point keeps its light
    moved = np.mod(g2.s - g1.s, g1.length)
    np.testing.assert_allclose(moved, 2.0 * v * 1e3, rtol=1e-9)  # ... and carries it v dt along
    # The light's centroid (away from the seam) moves v dt.
    window = (g1.s > 50e3) & (g1.s < 250e3)
    c1 = np.sum(g1.s[window] * g1.weight[window]) / np.sum(g1.weight[window])
    c2 = np.sum(g2.s[window] * g2.weight[window]) / np.sum(g2.weight[window])
    assert (c2 - c1) / 1e3 == pytest.approx(2.0 * v, rel=1e-6)
    # No curls: the pattern stays, and a sequence of it is one bake.
    still = with_overrides(p, {"sheet.curl_speed_kms": 0.0})
    assert not motion.is_time_dependent(still)
    assert len({timeline.frame_params(still, f, REAL_1FPS).parameter_hash() for f in (1, 5)}) == 1


def _fold_bulge(params, time_s):
    """Peak across-sheet offset (m) of each fold's start points at one instant."""
    p = with_overrides(params, {"grid.time_s": time_s})
    g = beams.plan(p)[1][0].geometry
    y = g.start_points[:, 1] - 200e3  # the sheet runs east-west at y = 200 km
    ends = np.mod(g.folds + 1e3 * params.sheets[0].curl_speed_kms * time_s, g.length)
    bulge = []
    for a, _ in ends:
        on = g.on_fold & (g.s >= a) & (g.s <= a + 20e3)
        bulge.append(np.max(np.abs(y[on])))
    return np.array(bulge), g


def test_folds_wind_up_and_relax_with_the_set_period():
    from physics.sheets import CURL_PULL, fold_evolution_factors, sheet_time_rng

    period, depth = 40.0, 0.5
    p = _small(
        thickness_km=0.05,
        points_per_wave=40,  # 40 points per fold: the sampled peak is the curve's
        fold_spacing_points=120,
        fold_jitter=0.0,
        fold_width_km=20.0,
        fold_amplitude_km=15.0,
        fold_stage=0.5,
        fold_evolution=depth,
        fold_evolution_period_s=period,
    )
    assert motion.is_time_dependent(p)
    base, g0 = _fold_bulge(with_overrides(p, {"sheet.fold_evolution": 0.0}), 0.0)
    n_folds = g0.folds.shape[0]
    assert n_folds >= 3
    for t in (0.0, 7.0, 23.0):
        bulge, g = _fold_bulge(p, t)
        grow = fold_evolution_factors(p.sheets[0], n_folds, t, sheet_time_rng(p.seed, 0, 0, 1))
        # The bulge is 3/4 of the amplitude H (1 + e g) (a cubic Bezier lifted by H at both controls).
        np.testing.assert_allclose(bulge / base, 1.0 + depth * grow, rtol=0.03)
        assert g.count == g0.count  # the same start points and beams at every instant
    # Periodic and continuous: one period later the same sheet; 0.1 s later nearly the same one.
    a = beams.plan(with_overrides(p, {"grid.time_s": 5.0}))[1][0].start
    np.testing.assert_allclose(beams.plan(with_overrides(p, {"grid.time_s": 5.0 + period}))[1][0].start, a, atol=1e-3)
    step = np.abs(beams.plan(with_overrides(p, {"grid.time_s": 5.1}))[1][0].start - a).max()
    # Control points move at most 2 pi / T (e H + e/2 W (a(1) - a(0))) per second (factor 2: the
    # points' arc-length positions on the curve move too).
    rate = 2 * np.pi / period * (depth * 15e3 + depth / 2 * 20e3 * (CURL_PULL - 1 / 3))
    assert 0.0 < step < 2.0 * rate * 0.1
    # Frames follow the evolution; without it the frames are one.
    tm = timeline.TimeModel(mode="time_lapse", interval_s=10.0, exposure_s=0.0)
    assert timeline.frame_params(p, 1, tm).grid.time_s == 0.0 and timeline.frame_params(p, 3, tm).grid.time_s == 20.0
    off = with_overrides(p, {"sheet.fold_evolution": 0.0})
    assert not motion.is_time_dependent(off)
    assert len({timeline.frame_params(off, f, tm).parameter_hash() for f in (1, 2, 3)}) == 1


def test_evolving_folds_are_sampled_across_a_long_exposure():
    p = with_overrides(
        _small(fold_spacing_points=60, fold_evolution=0.5, fold_evolution_period_s=20.0), {"grid.shutter_s": 10.0}
    )
    assert motion.time_samples(p) == 4  # half a period x 8 samples per period


def test_bad_brightness_and_evolution_settings_are_clear_errors():
    with pytest.raises(ValueError, match=r"brightness_variation = -0.5 is out of range; valid range \[0, 2\]"):
        with_overrides(AuroraParams(), {"sheet.brightness_variation": -0.5})
    with pytest.raises(ValueError, match=r"brightness_scale_km = 0.0 is out of range; valid range \[0.1, 10000\]"):
        with_overrides(AuroraParams(), {"sheet.brightness_scale_km": 0.0})
    with pytest.raises(ValueError, match=r"fold_evolution = 1.5 is out of range; valid range \[0, 1\]"):
        with_overrides(AuroraParams(), {"sheet.fold_evolution": 1.5})
    with pytest.raises(ValueError, match=r"fold_evolution_period_s = -1.0 is out of range"):
        with_overrides(AuroraParams(), {"sheet.fold_evolution_period_s": -1.0})
