# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.sheets: seed §3.1.1 start points, layers, jittered steps, folds, systems, curved paths.

Statistical tolerances are stated next to each check (k-sigma of the estimator).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics.frame import altitude, field_direction
from physics.params import AuroraParams, SheetParams
from physics.sheets import (
    MIN_FOOTPRINT_WIDTH,
    bezier,
    build_sheets,
    fold_bezier,
    layer_initial_angles,
    parametric_positions,
    sheet_rng,
    sheet_start_points,
)

B = field_direction(78.0, 10.0)


def _sheet(**kw) -> SheetParams:
    base = dict(
        points_km=((-100.0, 200.0), (100.0, 200.0)),
        wavelength_km=20.0,
        thickness_km=2.0,
        points_per_wave=40,
        layers=3,
        phase_shift_deg=50.0,
    )
    base.update(kw)
    return SheetParams(**base)


def _geom(sheet, seed=0, b=B):
    return sheet_start_points(sheet, b, sheet_rng(seed, 0, 0))


def test_start_points_lie_within_w_of_the_centre_curve():
    s = _sheet()
    g = _geom(s)
    dist = np.linalg.norm(g.start_points - g.centre, axis=1)
    assert dist.max() <= 1e3 * s.thickness_km * (1 + 1e-12)
    assert dist.max() > 0.99e3 * s.thickness_km  # the sine reaches its amplitude
    np.testing.assert_allclose(altitude(g.centre), 1e3 * s.top_km, atol=1e-6)
    # the displacement is perpendicular to both the sheet and B (eq. 1)
    d = (g.start_points - g.centre)[dist > 1.0]
    np.testing.assert_allclose(d @ B, 0.0, atol=1e-6)
    np.testing.assert_allclose(d[:, 0], 0.0, atol=1e-6)  # and to the east-west sheet


def test_boundary_layers_phase_difference_equals_phi():
    s = _sheet(step_jitter=1.0)
    g = _geom(s)
    w, lam = 1e3 * s.thickness_km, 1e3 * s.wavelength_km
    phases = []
    for k in (0, s.layers + 1):
        sel = g.layer == k
        y = np.linalg.norm(g.start_points[sel] - g.centre[sel], axis=1) * np.sign(np.sin(g.phase[sel]))
        # least-squares fit y = a sin(2 pi s / lam) + b cos(2 pi s / lam): phase = atan2(b, a)
        arg = 2 * np.pi * g.s[sel] / lam
        A = np.stack([np.sin(arg), np.cos(arg)], axis=1)
        (a, b), *_ = np.linalg.lstsq(A, y, rcond=None)
        assert math.hypot(a, b) == pytest.approx(w, rel=1e-9)
        phases.append(math.atan2(b, a))
    diff = (phases[1] - phases[0]) % (2 * np.pi)
    assert diff == pytest.approx(math.radians(s.phase_shift_deg), abs=1e-9)


def test_layer_initial_angles_are_even():
    a = layer_initial_angles(4, 1.0, 0.3)
    assert a.shape == (6,)
    np.testing.assert_allclose(np.diff(a), 0.2)
    assert a[-1] - a[0] == pytest.approx(1.0)
    assert layer_initial_angles(0, 0.7).tolist() == [0.0, 0.7]  # b = 0: the two boundaries


@pytest.mark.parametrize("jitter", [0.0, 0.3, 1.0])
def test_jittered_parametric_step(jitter):
    rng = np.random.default_rng(5)
    s = parametric_positions(1e6, 100.0, jitter, rng)
    steps = np.diff(s)
    assert s[0] == 0.0 and s[-1] <= 1e6 and np.all(steps >= 0)
    assert steps.min() >= 100.0 * (1 - jitter) - 1e-9 and steps.max() <= 100.0 * (1 + jitter) + 1e-9
    # mean step = ds: the estimator's sd is ds j / sqrt(3 N); allow 5 sd
    tol = 5 * 100.0 * max(jitter, 1e-9) / math.sqrt(3 * steps.size)
    assert steps.mean() == pytest.approx(100.0, abs=max(tol, 1e-9))
    if jitter > 0:
        assert steps.std() == pytest.approx(100.0 * jitter / math.sqrt(3), rel=0.05)


def test_point_count_matches_n_per_wave():
    s = _sheet(step_jitter=0.0)
    g = _geom(s)
    per_layer = s.points_per_wave * s.length_km / s.wavelength_km
    assert g.count == (s.layers + 2) * (int(per_layer) + 1)


def test_fold_spacing_averages_np_points():
    np_mean = 12
    s = SheetParams(
        points_km=((-4000.0, 0.0), (4000.0, 0.0)),
        wavelength_km=40.0,
        points_per_wave=40,
        layers=0,
        fold_spacing_points=np_mean,
        fold_jitter=0.3,
        fold_width_km=3.0,
        fold_amplitude_km=2.0,
        top_km=250.0,
    )
    g = _geom(s)
    assert g.folds.shape[0] > 500
    gaps = g.folds[1:, 0] - g.folds[:-1, 1]
    layer0 = np.sort(g.s[g.layer == 0])
    counts = np.searchsorted(layer0, g.folds[1:, 0]) - np.searchsorted(layer0, g.folds[:-1, 1], side="right")
    # mean gap holds np points: sd of the mean ~ np*jf/sqrt(3 F) + counting noise; allow 5 %
    assert counts.mean() == pytest.approx(np_mean, rel=0.05)
    assert gaps.std() > 0  # quasi-periodic, not periodic
    assert g.on_fold.any()


def test_fold_stage_goes_from_bend_to_closed_curl():
    u = np.linspace(0, 1, 2001)
    gentle = bezier(fold_bezier(1.0, 0.5, 0.0, np.zeros(1), np.zeros(1)), u[None])[0]
    assert np.all(np.diff(gentle[:, 0]) > 0)  # x monotone: a bend, no loop
    assert gentle[:, 1].max() == pytest.approx(0.75 * 0.5)
    curl = bezier(fold_bezier(1.0, 0.5, 1.0, np.zeros(1), np.zeros(1)), u[None])[0]
    assert np.any(np.diff(curl[:, 0]) < 0)  # x turns back
    # self-intersection: the curve crosses x = 1/2 at three parameters, two at the same point
    x = curl[:, 0] - 0.5
    crossings = np.flatnonzero(np.sign(x[1:]) != np.sign(x[:-1]))
    assert crossings.size >= 3
    y_at = curl[crossings, 1]
    assert abs(y_at[0] - y_at[-1]) < 1e-3


def test_fold_points_lie_on_the_curve_between_the_sine_ends():
    s = _sheet(fold_spacing_points=30, fold_width_km=4.0, fold_amplitude_km=3.0, fold_stage=0.8, layers=0)
    g = _geom(s)
    assert g.on_fold.sum() > 0
    # points on folds depart from their sine by at most ~ amplitude + w (the bulge)
    dev = np.linalg.norm(g.start_points - g.centre, axis=1)
    assert dev[g.on_fold].max() <= 1e3 * (s.fold_amplitude_km + s.fold_width_km + s.thickness_km)
    assert dev[~g.on_fold].max() <= 1e3 * s.thickness_km * (1 + 1e-12)
    assert np.isfinite(g.start_points).all()


def test_field_parallel_to_the_sheet_uses_the_horizontal_normal():
    b = field_direction(0.0, 90.0)  # horizontal, east: parallel to an east-west sheet
    g = _geom(_sheet(), b=b)
    d = g.start_points - g.centre
    assert np.isfinite(g.start_points).all()
    np.testing.assert_allclose(d[:, 0], 0.0, atol=1e-6)
    np.testing.assert_allclose(d[:, 2], 0.0, atol=1e-6)  # offsets are horizontal, north-south


def test_zero_thickness_collapses_onto_the_centre_with_finite_footprint():
    s = _sheet(thickness_km=0.0)
    g = _geom(s)
    np.testing.assert_allclose(g.start_points, g.centre)
    assert g.footprint_area == pytest.approx(g.length * MIN_FOOTPRINT_WIDTH)


def test_minimal_layers_and_points():
    g = _geom(_sheet(layers=0, points_per_wave=2))
    assert set(np.unique(g.layer)) == {0, 1}
    assert g.count >= 2


def test_systems_are_offset_by_the_spacing():
    s = _sheet(count=3, spacing_km=30.0, thickness_km=0.0)
    geoms = build_sheets(AuroraParams(sheets=(s,)), B)
    assert [g.member for g in geoms] == [0, 1, 2]
    ys = [g.centre[:, 1].mean() for g in geoms]
    np.testing.assert_allclose(np.diff(ys), 30e3, rtol=1e-9)
    assert np.mean(ys) == pytest.approx(200e3)


def test_arc_and_polyline_paths():
    arc = SheetParams(
        path="arc",
        arc_center_km=(0.0, 2200.0),
        arc_radius_km=2000.0,
        arc_start_deg=175.0,
        arc_end_deg=185.0,
        thickness_km=0.0,
        wavelength_km=50.0,
        points_per_wave=20,
    )
    g = _geom(arc)
    r = np.hypot(g.centre[:, 0], g.centre[:, 1] - 2200e3)
    np.testing.assert_allclose(r, 2000e3, rtol=1e-5)
    assert g.length == pytest.approx(2000e3 * math.radians(10.0), rel=1e-5)
    poly = SheetParams(path="polyline", points_km=((-100.0, 150.0), (0.0, 200.0), (100.0, 150.0)), thickness_km=0.0)
    gp = _geom(poly)
    assert gp.length == pytest.approx(2 * math.hypot(100e3, 50e3))
    assert gp.centre[:, 1].max() == pytest.approx(200e3, abs=1e3)  # within one point spacing of the vertex


def test_same_seed_same_points_other_seed_other_points():
    s = _sheet(fold_spacing_points=20)
    a, b, c = _geom(s, 1), _geom(s, 1), _geom(s, 2)
    np.testing.assert_array_equal(a.start_points, b.start_points)
    assert a.start_points.shape != c.start_points.shape or not np.array_equal(a.start_points, c.start_points)
