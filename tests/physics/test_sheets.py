# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.sheets: seed §3.1.1 start points, layers, jittered steps, folds, systems, curved paths.

Statistical tolerances are stated next to each check (k-sigma of the estimator).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics.frame import altitude, field_direction, world_from_horizontal
from physics.params import AuroraParams, GridParams, SheetParams
from physics.sheets import (
    ARC_SEGMENT_DEG,
    CURL_PULL,
    MIN_FOOTPRINT_WIDTH,
    SheetGeometry,
    _Polyline,
    along_sheet_weights,
    bezier,
    build_sheets,
    fold_bezier,
    fold_evolution_factors,
    layer_initial_angles,
    parametric_positions,
    path_polyline,
    sheet_rng,
    sheet_start_points,
    sheet_time_rng,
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


# -- exact geometry: every start point from eq. (1)-(2) and the fold model, computed here ----------


def _casteljau(control: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points of the cubic Bézier ``control`` (4, D) at ``u`` (S,), by de Casteljau's construction."""
    p = np.broadcast_to(control, u.shape + control.shape).copy()
    for r in range(3, 0, -1):
        p = (1.0 - u)[:, None, None] * p[:, :r] + u[:, None, None] * p[:, 1 : r + 1]
    return p[:, 0]


def _frame_at(sheet: SheetParams, s: np.ndarray, b: np.ndarray, offset: float = 0.0):
    """Centre point, unit tangent (3D) and unit u_b at arc lengths ``s`` of a polyline path, from its
    vertices: the segment holding s, the point that far along it."""
    xy = path_polyline(sheet, offset)
    seg = np.diff(xy, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, seg.shape[0] - 1)
    t2 = seg[i] / np.hypot(seg[i, 0], seg[i, 1])[:, None]
    centre = world_from_horizontal(xy[i] + (s - cum[i])[:, None] * t2, 1e3 * sheet.top_km)
    tangent = np.concatenate([t2, np.zeros((s.size, 1))], axis=1)
    ub = np.cross(tangent, b)
    return centre, tangent, ub / np.linalg.norm(ub, axis=1, keepdims=True)


def _layer_angles(g, sheet: SheetParams) -> np.ndarray:
    """The initial angle of each layer, read off the points (phi_r - 2 pi s / lambda is one number per layer)."""
    lam = 1e3 * sheet.wavelength_km
    angles = []
    for k in range(sheet.layers + 2):
        a = g.phase[g.layer == k] - 2.0 * np.pi * g.s[g.layer == k] / lam
        np.testing.assert_allclose(a, a[0], rtol=0, atol=1e-9)  # eq. (2): phi_r advances with s
        angles.append(a[0])
    return np.array(angles)


def _check_fold_points(g, sheet, b, material, travel=0.0, grow=None):
    """Every point on a fold lies on its fold's Bézier (module notes), at the arc-length fraction its
    material position gives, within the fold jitter; every other point is on its sine. ``material``:
    the points' material arc lengths; ``grow``: e g_k per fold (evolving folds). Returns the tapers."""
    w, lam, width = 1e3 * sheet.thickness_km, 1e3 * sheet.wavelength_km, 1e3 * sheet.fold_width_km
    angles = _layer_angles(g, sheet)
    np.testing.assert_allclose(g.folds[:, 1] - g.folds[:, 0], width, rtol=1e-12)  # each fold is Delta long
    grow = np.zeros(g.folds.shape[0]) if grow is None else grow
    start = np.mod(g.folds[:, 0] + travel, g.length)
    taper = np.ones(g.folds.shape[0])
    if travel != 0.0:
        taper = np.clip(np.minimum(start, g.length - start - width) / width, 0.0, 1.0)
    # which fold each point belongs to, in material coordinates
    fold = np.full(g.count, -1)
    for k, (a, e) in enumerate(g.folds):
        fold[(material >= a) & (material <= e) & (taper[k] > 0.0)] = k
    np.testing.assert_array_equal(g.on_fold, fold >= 0)
    centre, _, ub = _frame_at(sheet, g.s, b)
    off = ~g.on_fold
    np.testing.assert_allclose(g.start_points[off], (centre + (w * np.sin(g.phase))[:, None] * ub)[off], atol=1e-6)
    c0, t0, u0 = _frame_at(sheet, start, b)
    u = np.linspace(0.0, 1.0, 2049)
    worst_dist, worst_frac, jitters = 0.0, 0.0, []
    for k in np.unique(fold[fold >= 0]):
        amp = 1e3 * sheet.fold_amplitude_km * (1.0 + grow[k]) * taper[k]
        stage = np.clip(sheet.fold_stage + 0.5 * grow[k], 0.0, 1.0) * taper[k]
        pull = 1.0 / 3.0 + stage * (CURL_PULL - 1.0 / 3.0)
        for layer in np.unique(g.layer[fold == k]):
            sel = np.flatnonzero((fold == k) & (g.layer == layer))
            y0 = w * np.sin(angles[layer] + 2.0 * np.pi * start[k] / lam)
            y1 = w * np.sin(angles[layer] + 2.0 * np.pi * (start[k] + width) / lam)
            cp = np.array([[0.0, y0], [width * pull, y0 + amp], [width * (1.0 - pull), y1 + amp], [width, y1]])
            local = _casteljau(cp, u)
            curve = c0[k] + local[:, :1] * t0[k] + local[:, 1:] * u0[k]
            arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
            arc /= arc[-1]
            nominal = (material[sel] - g.folds[k, 0]) / width
            half = 0.5 * sheet.fold_jitter / sel.size  # the jitter: +-jf/2 of the points' spacing
            d = np.linalg.norm(curve[None, :, :] - g.start_points[sel, None, :], axis=2)
            lo = np.minimum(nominal, 1.0) - half - 1e-3
            hi = np.maximum(nominal, 0.0) + half + 1e-3
            d[(arc[None, :] < lo[:, None]) | (arc[None, :] > hi[:, None])] = np.inf  # its own stretch only
            j = np.argmin(d, axis=1)
            # refine about the nearest sample, three times: 41 parameters over its two neighbours
            lo_u, hi_u = u[np.maximum(j - 1, 0)], u[np.minimum(j + 1, u.size - 1)]
            for _ in range(3):
                uu = lo_u[:, None] + (hi_u - lo_u)[:, None] * np.linspace(0.0, 1.0, 41)[None, :]
                loc = _casteljau(cp, uu.ravel()).reshape(uu.shape + (2,))
                dd = np.linalg.norm(
                    c0[k] + loc[..., :1] * t0[k] + loc[..., 1:] * u0[k] - g.start_points[sel, None], axis=2
                )
                best = np.argmin(dd, axis=1)
                du = (hi_u - lo_u) / 40.0
                lo_u, hi_u = uu[np.arange(sel.size), best] - du, uu[np.arange(sel.size), best] + du
            worst_dist = max(worst_dist, float(dd.min(axis=1).max()))
            frac = arc[j]
            worst_frac = max(worst_frac, float(np.max(np.maximum(frac - hi + 1e-3, lo + 1e-3 - frac), initial=0.0)))
            inner = (nominal > 0.0) & (nominal < 1.0)
            jitters.extend(((frac - nominal) / (2 * half))[inner] if half > 0 else [])
    # the point is on the curve (the refined search resolves 1e-3 m)
    assert worst_dist < 1e-3
    # the code's arc-length table (129 samples) places a point to 1e-3 of the fold
    assert worst_frac < 1e-3
    return taper, np.array(jitters)


_BENT = ((-100.0, 200.0), (0.0, 230.0), (60.0, 215.0), (120.0, 250.0))


def test_still_sheet_points_follow_eq_1_exactly():
    s = _sheet(path="polyline", points_km=_BENT, step_jitter=0.5)
    g = sheet_start_points(s, B, sheet_rng(4, 0, 0), sheet_index=2, member=1)
    assert (g.sheet_index, g.member) == (2, 1)
    assert g.layer.dtype == np.int64 and g.on_fold.dtype == bool and not g.on_fold.any()
    assert g.noise_points is None and g.weight is None and g.folds.shape == (0, 2)
    angles = _layer_angles(g, s)
    np.testing.assert_allclose(np.diff(angles), math.radians(s.phase_shift_deg) / (s.layers + 1), atol=1e-12)
    assert g.phase[g.layer == 0][0] == angles[0] and g.s[0] == 0.0  # every layer starts at Pi
    centre, _, ub = _frame_at(s, g.s, B)
    np.testing.assert_allclose(g.centre, centre, rtol=0, atol=1e-6)
    w = 1e3 * s.thickness_km
    np.testing.assert_allclose(g.start_points, centre + (w * np.sin(g.phase))[:, None] * ub, rtol=0, atol=1e-6)
    seg = np.diff(1e3 * np.array(_BENT), axis=0)
    assert g.length == pytest.approx(np.hypot(seg[:, 0], seg[:, 1]).sum(), rel=1e-12)
    assert g.footprint_area == pytest.approx(g.length * 2.0 * w, rel=1e-12)  # D x 2w
    # the defaults: sheet 0, member 0, no travel
    d = sheet_start_points(s, B, sheet_rng(4, 0, 0))
    assert (d.sheet_index, d.member, d.noise_points) == (0, 0, None)
    np.testing.assert_array_equal(d.start_points, g.start_points)


def test_the_common_phase_is_uniform_over_a_turn():
    s = _sheet(points_km=((0.0, 200.0), (10.0, 200.0)), points_per_wave=2, layers=0)
    phi0 = np.array([_geom(s, seed).phase[0] for seed in range(200)])  # phi_r at s = 0 of layer 0
    assert phi0.min() >= 0.0 and phi0.max() < 2 * np.pi
    # mean of 200 uniform draws on [0, 2 pi): sd 2 pi / sqrt(12 x 200) = 0.128; allow 4 sd
    assert phi0.mean() == pytest.approx(np.pi, abs=0.52)
    assert phi0.min() < 0.3 and phi0.max() > 2 * np.pi - 0.3


def test_a_sub_metre_path_still_gives_its_start_points():
    s = _sheet(points_km=((0.0, 200.0), (0.0005, 200.0)), layers=0)
    g = _geom(s)
    assert g.length == pytest.approx(0.5, rel=1e-9) and g.count == 2  # one point per layer, at Pi
    np.testing.assert_allclose(g.centre[:, :2], [[0.0, 200e3]] * 2, atol=1e-9)


@pytest.mark.parametrize("path", ["line", "arc"])
@pytest.mark.parametrize("stage", [0.3, 0.9])
def test_fold_points_lie_on_their_bezier_at_their_arc_length(path, stage):
    kw = dict(fold_spacing_points=4, fold_width_km=4.0, fold_amplitude_km=3.0, fold_stage=stage, fold_jitter=0.6)
    if path == "arc":
        kw.update(path="arc", arc_center_km=(0.0, 1200.0), arc_radius_km=1000.0, arc_start_deg=174.0, arc_end_deg=186.0)
    s = _sheet(layers=1, points_km=((-100.0, 200.0), (100.0, 180.0)), **kw)
    g = _geom(s, seed=11)
    assert g.folds.shape[0] > 8 and g.on_fold.sum() > 100
    assert _geom(_folded(fold_spacing_points=1)).folds.shape[0] > 5  # n_p = 1 is folds too
    # the first fold begins within a fold width of Pi: a still sheet keeps it whole (no taper)
    assert g.folds[0, 0] < 1e3 * s.fold_width_km
    taper, jitter = _check_fold_points(g, s, B, g.s)
    assert np.all(taper == 1.0)
    # the jitter of the arc-length fraction is uniform over +-jf/2 of the spacing: mean 0, sd 1/sqrt(12)
    jitter = jitter[np.isfinite(jitter)]
    assert abs(jitter.mean()) < 4 * 0.29 / math.sqrt(jitter.size) + 0.02
    assert jitter.std() == pytest.approx(1 / math.sqrt(12), rel=0.2)


def _folded(**kw) -> SheetParams:
    base = dict(
        layers=1,
        fold_spacing_points=4,
        fold_width_km=4.0,
        fold_amplitude_km=3.0,
        fold_stage=0.5,
        fold_jitter=0.6,
        points_km=((-60.0, 200.0), (60.0, 190.0)),
    )
    base.update(kw)
    return _sheet(**base)


def test_travelling_curls_carry_the_points_and_folds_along_the_path():
    s = _folded()
    still = _geom(s, seed=5)
    # put fold 3 half a width past Pi (taper 1/2) and fold 6 across the path's end (taper 0)
    width = 1e3 * s.fold_width_km
    travel = still.length - still.folds[3, 0] + 0.5 * width
    g = sheet_start_points(s, B, sheet_rng(5, 0, 0), travel=travel)
    assert g.count == still.count
    np.testing.assert_array_equal(g.layer, still.layer)
    np.testing.assert_allclose(g.s, np.mod(still.s + travel, still.length), rtol=0, atol=1e-6)
    # each point keeps its material coordinate (the still sheet's s), which orders the beams
    # the same way in every frame (beams._along_path_order)
    np.testing.assert_array_equal(g.material, still.s)
    np.testing.assert_array_equal(g.folds, still.folds)  # recorded in material coordinates
    taper, _ = _check_fold_points(g, s, B, still.s, travel=travel)
    assert taper[3] == pytest.approx(0.5) and np.any(taper == 0.0) and np.sum(taper == 1.0) > 5
    # fold 0 carried across the path's end (taper 0) while fold 1 is whole: each fold its own taper
    seam = still.length - still.folds[0, 0] - 0.5 * width
    across = sheet_start_points(s, B, sheet_rng(5, 0, 0), travel=seam)
    taper, _ = _check_fold_points(across, s, B, still.s, travel=seam)
    assert taper[0] == 0.0 and taper[1] > 0.0
    # a metre of travel is travel too
    metre = sheet_start_points(s, B, sheet_rng(5, 0, 0), travel=1.0)
    np.testing.assert_allclose(metre.s, np.mod(still.s + 1.0, still.length), rtol=0, atol=1e-9)
    assert metre.noise_points is not None
    # the depth noise is sampled where each point was before travelling: back along the path
    ua = np.array([120e3, -10e3, 0.0]) / math.hypot(120e3, 10e3)
    np.testing.assert_allclose(g.noise_points, g.start_points - travel * ua, rtol=0, atol=1e-6)
    assert g.weight is None


def test_travelling_folds_on_an_arc_sample_their_noise_behind_the_fold_start():
    s = _folded(
        path="arc",
        arc_center_km=(0.0, 1200.0),
        arc_radius_km=1000.0,
        arc_start_deg=175.0,
        arc_end_deg=185.0,
        fold_stage=0.8,
    )
    still = _geom(s, seed=6)
    travel = 0.37 * still.length
    g = sheet_start_points(s, B, sheet_rng(6, 0, 0), travel=travel)
    _check_fold_points(g, s, B, still.s, travel=travel)
    _, tangent, _ = _frame_at(s, g.s, B)
    off = ~g.on_fold
    np.testing.assert_allclose(g.noise_points[off], (g.start_points - travel * tangent)[off], rtol=0, atol=1e-6)
    # a point on a fold is carried with its fold: back along the tangent at the fold's start
    fold = np.searchsorted(still.folds[:, 0], still.s, side="right") - 1
    _, t_start, _ = _frame_at(s, np.mod(still.folds[:, 0] + travel, still.length), B)
    on = g.on_fold
    np.testing.assert_allclose(g.noise_points[on], g.start_points[on] - travel * t_start[fold[on]], rtol=0, atol=1e-6)


@pytest.mark.parametrize("stage", [0.15, 0.85])
def test_evolving_folds_wind_up_with_their_own_phase(stage):
    s = _folded(fold_stage=stage, fold_evolution=0.9, fold_evolution_period_s=40.0)
    t = 13.0
    g = sheet_start_points(s, B, sheet_rng(8, 0, 0), time_s=t, seed=8, sheet_index=1, member=2)
    grow = s.fold_evolution * fold_evolution_factors(s, g.folds.shape[0], t, sheet_time_rng(8, 1, 2, 1))
    assert np.ptp(grow) > 1.0  # the folds are at different stages
    assert np.any(stage + 0.5 * grow < 0.0) or np.any(stage + 0.5 * grow > 1.0)  # the stage is clipped
    _check_fold_points(g, s, B, g.s, grow=grow)
    # the defaults are time 0 and seed 0
    at0 = sheet_start_points(s, B, sheet_rng(8, 0, 0), time_s=0.0, seed=0)
    np.testing.assert_array_equal(sheet_start_points(s, B, sheet_rng(8, 0, 0)).start_points, at0.start_points)
    # the start points off the folds and the beams' streams do not change with evolution
    still = sheet_start_points(_folded(fold_stage=stage), B, sheet_rng(8, 0, 0), time_s=t, seed=8)
    np.testing.assert_array_equal(g.start_points[~g.on_fold], still.start_points[~still.on_fold])


def test_fold_evolution_factors_are_periodic_sines_with_a_phase_per_fold():
    s = _sheet(fold_evolution=0.5, fold_evolution_period_s=0.5)
    g = [fold_evolution_factors(s, 200, t, np.random.default_rng(3)) for t in (0.1, 0.6, 0.35)]
    assert g[0].shape == (200,) and np.all(np.abs(g[0]) <= 1.0)
    np.testing.assert_allclose(g[1], g[0], atol=1e-12)  # one period later
    np.testing.assert_allclose(g[2], -g[0], atol=1e-12)  # half a period later
    # phases uniform per fold: sin of a uniform phase has mean 0 and mean square 1/2
    assert abs(g[0].mean()) < 4 * math.sqrt(0.5 / 200) and np.mean(g[0] ** 2) == pytest.approx(0.5, abs=0.1)
    # fold k keeps its phase whatever the folds after it
    np.testing.assert_array_equal(fold_evolution_factors(s, 1, 0.1, np.random.default_rng(3)), g[0][:1])
    for off in (dict(fold_evolution=0.0), dict(fold_evolution=0.5, fold_evolution_period_s=0.0)):
        z = fold_evolution_factors(_sheet(**off), 5, 0.1, np.random.default_rng(3))
        np.testing.assert_array_equal(z, np.zeros(5))
    assert fold_evolution_factors(s, 0, 0.1, np.random.default_rng(3)).shape == (0,)


def test_fold_bezier_stages_from_a_parabola_to_a_loop():
    y0, y1 = np.array([0.25, -1.0]), np.array([0.5, 0.75])
    cp = fold_bezier(2.0, 1.5, 0.0, y0, y1)
    assert cp.shape == (2, 4, 2)
    u = np.linspace(0.0, 1.0, 11)
    for c in cp:
        p = _casteljau(c, u)
        np.testing.assert_allclose(p[:, 0], 2.0 * u, atol=1e-12)  # stage 0: a degree-elevated parabola
    np.testing.assert_allclose(cp[:, 0], np.stack([np.zeros(2), y0], 1))  # from the layer's sine points
    np.testing.assert_allclose(cp[:, 3], np.stack([np.full(2, 2.0), y1], 1))
    np.testing.assert_allclose(cp[:, 1, 1], y0 + 1.5)
    np.testing.assert_allclose(cp[:, 2, 1], y1 + 1.5)  # raised by the amplitude across the sheet
    assert fold_bezier(2.0, 1.5, 1.0, y0, y1)[0, 1, 0] == pytest.approx(2.0 * CURL_PULL)  # a(1)
    # x stops being monotone (the curl starts to close) past stage 4/7
    for stage, monotone in ((4 / 7 - 0.01, True), (4 / 7 + 0.01, False)):
        x = _casteljau(fold_bezier(1.0, 0.5, stage, np.zeros(1), np.zeros(1))[0], np.linspace(0, 1, 2001))[:, 0]
        assert bool(np.all(np.diff(x) > 0)) is monotone
    # float32 offsets are kept to float64 precision
    y32 = np.array([1234.567], dtype=np.float32)
    c32 = fold_bezier(2000.0, 3000.1, 0.5, y32, y32)
    assert c32[0, 1, 1] == float(y32[0]) + 3000.1 and c32[0, 2, 1] == float(y32[0]) + 3000.1


def test_bezier_agrees_with_de_casteljau():
    rng = np.random.default_rng(2)
    control = rng.normal(size=(3, 4, 2)) * 1e3
    u = rng.random((3, 17))
    got = bezier(control, u)
    assert got.shape == (3, 17, 2)
    for c, uu, p in zip(control, u, got, strict=True):
        np.testing.assert_allclose(p, _casteljau(c, uu), rtol=0, atol=1e-9)
    # float32 parameters are evaluated in float64
    u32 = np.float32([[0.1234567, 0.7654321]])
    np.testing.assert_allclose(
        bezier(control[:1], u32)[0], _casteljau(control[0], u32[0].astype(np.float64)), rtol=0, atol=1e-9
    )


# -- brightness along the sheet ------------------------------------------------------------------


def test_along_sheet_weights_are_a_periodic_log_normal_pattern_of_mean_one():
    length, scale = 20000e3, 50e3  # 400 correlation lengths: sample statistics to ~5-8 %
    m = np.linspace(0.0, length, 80001)
    w = along_sheet_weights(m, length, scale, 0.4, np.random.default_rng(9))
    assert w.shape == m.shape and w.dtype == np.float64
    assert w.mean() == pytest.approx(1.0, rel=1e-12) and w.min() > 0.0
    assert w[0] == pytest.approx(w[-1], rel=1e-12)  # periodic over the path
    # a function of the material position alone: any order, any subset, the same pattern up to its mean
    sub = along_sheet_weights(m[::-7], length, scale, 0.4, np.random.default_rng(9))
    np.testing.assert_allclose(np.log(sub) - np.log(w[::-7]), np.log(sub[0] / w[-1]), atol=1e-12)
    wrapped = along_sheet_weights(m[:5] + length, length, scale, 0.4, np.random.default_rng(9))
    np.testing.assert_allclose(np.log(wrapped / w[:5]), np.log(wrapped[0] / w[0]), atol=1e-12)
    # log w is sigma times one unit-variance field: doubling sigma doubles it (about its mean)
    w2 = along_sheet_weights(m, length, scale, 0.8, np.random.default_rng(9))
    lw, lw2 = np.log(w), np.log(w2)
    np.testing.assert_allclose(lw2 - lw2.mean(), 2.0 * (lw - lw.mean()), atol=1e-10)
    assert np.std(lw) == pytest.approx(0.4, rel=0.1)
    # Gaussian covariance of length l: correlation exp(-1/2) at one length, exp(-2) at two
    n = (lw - lw.mean()) / lw.std()
    lag = int(round(scale / (m[1] - m[0])))
    # (the estimates' sd over seeds is ~0.03 at one length, ~0.06 at two: 400 lengths)
    assert np.mean(n[:-lag] * n[lag:]) == pytest.approx(math.exp(-0.5), abs=0.1)
    assert np.mean(n[: -2 * lag] * n[2 * lag :]) == pytest.approx(math.exp(-2.0), abs=0.15)
    # continuous: the largest change between points l/200 apart is ~0.007 here (0.02: no jumps)
    assert np.abs(np.diff(lw)).max() < 0.02
    # float32 positions are read at their values
    m32 = m[:2000].astype(np.float32)
    np.testing.assert_allclose(
        along_sheet_weights(m32, length, scale, 0.4, np.random.default_rng(9)),
        along_sheet_weights(m32.astype(np.float64), length, scale, 0.4, np.random.default_rng(9)),
        rtol=1e-13,
    )
    # smooth on the scale of l/8: linear between nodes at least 8 per correlation length
    nodes = np.flatnonzero(np.abs(np.diff(lw, 2)) > 1e-9)
    assert np.all(np.diff(nodes) <= (scale / 8) / (m[1] - m[0]) + 1)


@pytest.mark.parametrize("lengths", [2.0, 4.0])
def test_short_sheets_keep_the_variance_of_their_own_modes(lengths):
    # A sheet D = 2 or 4 correlation lengths long holds only its few longest modes: the expected
    # variance of log w over the sheet is sigma^2 sum S_k / (1/2 + sum S_k), k >= 1, with
    # S_k = exp(-2 pi^2 (k l / D)^2) (the notes' spectrum); 400 sheets: the mean to ~5 %.
    length = 100e3
    m = np.arange(0.0, length, length / 4096)
    var = [
        np.var(np.log(along_sheet_weights(m, length, length / lengths, 0.5, np.random.default_rng(s))))
        for s in range(400)
    ]
    k = np.arange(1, 64)
    spectrum = np.exp(-2.0 * (np.pi * k / lengths) ** 2)
    assert np.mean(var) / 0.25 == pytest.approx(spectrum.sum() / (0.5 + spectrum.sum()), rel=0.15)


def test_along_sheet_weights_edge_cases():
    m = np.linspace(0.0, 100e3, 11)
    np.testing.assert_array_equal(along_sheet_weights(m, 100e3, 10e3, 0.0, np.random.default_rng(1)), np.ones(11))
    assert along_sheet_weights(np.zeros(0), 100e3, 10e3, 0.5, np.random.default_rng(1)).shape == (0,)
    # far shorter than its correlation length: a common factor, which the normalisation removes
    short = along_sheet_weights(m, 100e3, 1e7, 0.5, np.random.default_rng(1))
    assert np.ptp(short) < 1e-9
    # the grid stays bounded for a path a million correlation lengths long
    long = along_sheet_weights(np.linspace(0.0, 1e9, 1001), 1e9, 1e3, 0.5, np.random.default_rng(1))
    assert np.isfinite(long).all() and long.mean() == pytest.approx(1.0, rel=1e-12)


def test_a_sheets_brightness_pattern_is_its_own_stream_and_travels_with_it():
    s = _folded(brightness_variation=0.5, brightness_scale_km=20.0)
    still = sheet_start_points(s, B, sheet_rng(3, 1, 2), sheet_index=1, member=2, seed=3)
    assert still.weight.shape == (still.count,) and still.weight.mean() == pytest.approx(1.0, rel=1e-12)
    expect = along_sheet_weights(still.s, still.length, 20e3, 0.5, sheet_time_rng(3, 1, 2, 0))
    np.testing.assert_array_equal(still.weight, expect)
    # the same start points as a uniform sheet (the pattern draws from a stream of its own)
    plain = sheet_start_points(_folded(), B, sheet_rng(3, 1, 2), sheet_index=1, member=2, seed=3)
    np.testing.assert_array_equal(still.start_points, plain.start_points)
    # a travelling point keeps its light
    moved = sheet_start_points(s, B, sheet_rng(3, 1, 2), sheet_index=1, member=2, seed=3, travel=0.3 * still.length)
    np.testing.assert_array_equal(moved.weight, still.weight)
    # other seeds and other sheets of the system get other patterns
    for other in (
        dict(seed=4, sheet_index=1, member=2),
        dict(seed=3, sheet_index=0, member=2),
        dict(seed=3, sheet_index=1, member=0),
    ):
        assert not np.allclose(sheet_start_points(s, B, sheet_rng(3, 1, 2), **other).weight, still.weight)


def test_the_evolution_streams_are_seeded_and_distinct():
    draw = [sheet_time_rng(5, 0, 0, k).random(4) for k in (0, 1)]
    np.testing.assert_array_equal(draw[0], sheet_time_rng(5, 0, 0, 0).random(4))  # reproducible
    assert not np.allclose(draw[0], draw[1])  # the pattern and the fold phases: two streams
    for other in ((6, 0, 0, 0), (5, 1, 0, 0), (5, 0, 1, 0)):
        assert not np.allclose(sheet_time_rng(*other).random(4), draw[0])
    assert not np.allclose(sheet_rng(5, 0, 0).random(4), draw[0])  # and not the geometry's
    assert not np.allclose(sheet_rng(5, 0, 1).random(4), sheet_rng(5, 0, 0).random(4))


# -- paths, the u_b direction, systems, the jittered steps ---------------------------------------


def test_polyline_paths_and_their_offsets():
    pts = ((0.0, 0.0), (100.0, 0.0), (100.0, 0.0), (150.0, 50.0), (160.0, -40.0), (300.0, -20.0))
    s = _sheet(path="polyline", points_km=pts)
    xy = path_polyline(s)
    np.testing.assert_array_equal(xy, 1e3 * np.array([pts[0], pts[1], *pts[3:]]))  # the repeat dropped
    # offset to the left of the path by exactly |offset| at every vertex, along the bisecting normal
    for offset in (1.0, -2500.0):
        moved = path_polyline(s, offset)
        d = np.diff(xy, axis=0) / np.linalg.norm(np.diff(xy, axis=0), axis=1, keepdims=True)
        left = np.stack([-d[:, 1], d[:, 0]], axis=1)
        normal = np.concatenate([left[:1], left[:-1] + left[1:], left[-1:]])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        np.testing.assert_allclose(moved, xy + offset * normal, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(moved - xy, axis=1), abs(offset), rtol=1e-9)
    # a hairpin (the path turns back by 150 degrees) keeps the offset's length at its vertex
    hairpin = _sheet(path="polyline", points_km=((0.0, 0.0), (100.0, 0.0), (100.0 - 86.6, 50.0)))
    np.testing.assert_allclose(np.linalg.norm(path_polyline(hairpin, 500.0) - path_polyline(hairpin), axis=1), 500.0)
    # a sub-metre segment is a segment: the path's length is the sum of its segments
    tiny = _sheet(path="polyline", points_km=((0.0, 0.0), (0.0005, 0.0), (100.0, 0.0)))
    assert path_polyline(tiny).shape == (3, 2)
    poly = _Polyline(path_polyline(tiny))
    assert poly.length == pytest.approx(100e3, rel=1e-15)
    at, tangent = poly.at(np.array([0.0, 0.25, 0.75, 50e3]))
    np.testing.assert_allclose(at, [[0.0, 0.0], [0.25, 0.0], [0.75, 0.0], [50e3, 0.0]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tangent, [[1.0, 0.0]] * 4, atol=1e-12)


def test_arc_paths_run_by_bearing_from_the_centre():
    arc = _sheet(path="arc", arc_center_km=(0.0, -1800.0), arc_radius_km=2000.0, arc_start_deg=-5.0, arc_end_deg=5.0)
    xy = path_polyline(arc)
    d = xy - np.array([0.0, -1800e3])
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), 2000e3, rtol=1e-12)
    bearing = np.degrees(np.arctan2(d[:, 0], d[:, 1]))  # clockwise from north, as a compass
    assert bearing[0] == pytest.approx(-5.0) and bearing[-1] == pytest.approx(5.0)
    assert np.all(np.diff(bearing) > 0) and np.diff(bearing).max() <= ARC_SEGMENT_DEG * (1 + 1e-9)
    # the bearing-0 point is due north of the centre, 90 degrees due east
    east = path_polyline(
        _sheet(path="arc", arc_center_km=(10.0, 20.0), arc_radius_km=100.0, arc_start_deg=0.0, arc_end_deg=90.0)
    )
    np.testing.assert_allclose(east[[0, -1]], [[10e3, 120e3], [110e3, 20e3]], atol=1e-6)


def test_a_field_along_the_sheet_uses_the_horizontal_normal_for_any_bearing():
    b = field_direction(0.0, 60.0)  # horizontal, 60 degrees east of north
    along = 100.0 * np.array([math.sin(math.radians(60.0)), math.cos(math.radians(60.0))])
    s = _sheet(points_km=((0.0, 200.0), (along[0], 200.0 + along[1])))
    g = _geom(s, b=b)
    ub = np.array([-along[1], along[0], 0.0]) / 100.0  # z x u_a
    w = 1e3 * s.thickness_km
    # every point is degenerate: each is offset by w sin(phi_r) along its own unit normal
    np.testing.assert_allclose(g.start_points - g.centre, (w * np.sin(g.phase))[:, None] * ub, rtol=0, atol=1e-6)


def test_systems_record_their_sheets_and_carry_time_to_each():
    a = _folded(count=2, curl_speed_kms=8.5, fold_evolution=0.5, brightness_variation=0.3)
    b = _sheet(count=1)
    params = AuroraParams(sheets=(a, b), seed=7, grid=GridParams(time_s=3.0))
    geoms = build_sheets(params, B)
    assert [(g.sheet_index, g.member) for g in geoms] == [(0, 0), (0, 1), (1, 0)]
    for g in geoms[:2]:
        offset = 1e3 * a.spacing_km * (g.member - 0.5)
        ref = sheet_start_points(
            a, B, sheet_rng(7, 0, g.member), offset, 0, g.member, travel=8.5e3 * 3.0, time_s=3.0, seed=7
        )
        np.testing.assert_array_equal(g.start_points, ref.start_points)
        np.testing.assert_array_equal(g.weight, ref.weight)
        np.testing.assert_array_equal(g.noise_points, ref.noise_points)
    assert not np.array_equal(geoms[0].s, geoms[1].s)  # each member its own jitter


def test_a_batch_of_steps_that_falls_short_is_continued_from_its_last_point():
    class Short:
        """The first batch of steps all at their shortest (xi = 0), the rest regular (xi = 1/2)."""

        def __init__(self):
            self.sizes = []

        def random(self, n):
            self.sizes.append(n)
            return np.full(n, 0.0 if len(self.sizes) == 1 else 0.5)

    rng = Short()
    s = parametric_positions(1000.0, 1.0, 0.5, rng)
    first = rng.sizes[0]  # that many half steps, then whole steps from the last of them
    assert len(rng.sizes) >= 2 and 0.5 * first < 1000.0
    expect = np.concatenate([0.5 * np.arange(first + 1), 0.5 * first + np.arange(1.0, 1001.0)])
    np.testing.assert_array_equal(s, expect[expect <= 1000.0])


def _numbered_geometry(m, optional=True):
    """A sheet whose every per-point field holds the point's own number, so a field that does not
    follow its point shows as a wrong number."""
    n = np.arange(m, dtype=float)
    return SheetGeometry(
        start_points=np.column_stack([n, n + 0.1, n + 0.2]),
        layer=np.arange(m) * 7,
        s=n + 0.3,
        on_fold=np.arange(m) % 2 == 1,
        centre=np.column_stack([n + 0.4, n, n]),
        phase=n + 0.5,
        folds=np.array([[1.0, 2.0]]),
        length=123.0,
        footprint_area=45.0,
        sheet_index=3,
        member=2,
        noise_points=np.column_stack([n + 0.6, n, n]) if optional else None,
        weight=n + 0.7 if optional else None,
        material=n + 0.8 if optional else None,
    )


@pytest.mark.parametrize("optional", [True, False])
def test_take_carries_every_per_point_field_with_its_point_and_keeps_the_sheet(optional):
    g = _numbered_geometry(6, optional)
    index = np.array([4, 0, 5, 2])
    t = g.take(index)
    assert t.count == 4
    np.testing.assert_array_equal(t.start_points[:, 0], index)
    for name, offset in (("s", 0.3), ("phase", 0.5)):
        np.testing.assert_array_equal(getattr(t, name), index + offset)
    np.testing.assert_array_equal(t.layer, index * 7)
    np.testing.assert_array_equal(t.on_fold, index % 2 == 1)
    np.testing.assert_array_equal(t.centre[:, 0], index + 0.4)
    if optional:
        np.testing.assert_array_equal(t.noise_points[:, 0], index + 0.6)
        np.testing.assert_array_equal(t.weight, index + 0.7)
        np.testing.assert_array_equal(t.material, index + 0.8)
    else:
        assert t.noise_points is None and t.weight is None and t.material is None
    np.testing.assert_array_equal(t.folds, g.folds)
    assert (t.length, t.footprint_area, t.sheet_index, t.member) == (123.0, 45.0, 3, 2)
    assert g.count == 6  # the sheet taken from is unchanged


@pytest.mark.parametrize("optional", [True, False])
def test_take_with_weights_gives_the_kept_points_those_weights(optional):
    g = _numbered_geometry(5, optional)
    t = g.take(np.array([1, 3]), weight=np.array([2.5, 0.5]))
    np.testing.assert_array_equal(t.weight, [2.5, 0.5])
    np.testing.assert_array_equal(t.s, [1.3, 3.3])
