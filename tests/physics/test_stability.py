# SPDX-License-Identifier: GPL-3.0-or-later
"""Numerical stability of sheets + beams on hard cases (issue 3): each gives a clear
ValueError or a correct, finite result — never a hang, a crash or NaN/inf."""

from __future__ import annotations

import itertools
import math
import tracemalloc

import numpy as np
import pytest

from physics.beams import MAX_ALTITUDE, count_beams, plan, simulate
from physics.params import PARAMETER_RANGES, AuroraParams, BeamParams, FieldParams, SheetParams, with_overrides


def small(beams=None, field=None, **sheet):
    base = dict(
        points_km=((-20.0, 200.0), (20.0, 200.0)), wavelength_km=20.0, points_per_wave=20, layers=0, thickness_km=1.0
    )
    base.update(sheet)
    return AuroraParams(
        seed=9, sheets=(SheetParams(**base),), beams=beams or BeamParams(), field=field or FieldParams()
    )


def run(params, max_points=20_000_000):
    """Simulate with a guard on size (a walk that never ends fails here); return concatenated arrays."""
    pos, h, t, power, n = [], [], [], [], 0
    for c in simulate(params):
        n += len(c)
        assert n <= max_points
        pos.append(c.position)
        h.append(c.altitude)
        t.append(c.t)
        power.append(c.power)
    out = {k: np.concatenate(v) for k, v in dict(position=pos, altitude=h, t=t, power=power).items()}
    for k, v in out.items():
        assert np.isfinite(v).all(), k
    assert np.all((out["altitude"] >= 0) & (out["altitude"] <= MAX_ALTITUDE))
    assert np.all((out["t"] >= 0) & (out["t"] <= 1))
    return out


def test_field_parallel_to_the_sheet():
    # horizontal field along an east-west sheet: u_a x B = 0
    out = run(small(field=FieldParams(inclination_deg=0.0, declination_deg=90.0)))
    assert out["position"].shape[0] > 0


def test_zero_length_sheet_is_a_clear_error():
    with pytest.raises(ValueError, match="zero length"):
        small(points_km=((5.0, 200.0), (5.0, 200.0)))


def test_zero_thickness_gives_finite_nonzero_light():
    p = small(thickness_km=0.0)
    out = run(p)
    _, plans = plan(p)
    assert out["power"].sum() == pytest.approx(10.0 * 1e-3 * plans[0].geometry.footprint_area, rel=1e-9)
    assert out["power"].sum() > 0


@pytest.mark.parametrize("lam", [0.0, -1.0])
def test_non_positive_wavelength_is_a_clear_error(lam):
    with pytest.raises(ValueError, match="wavelength_km"):
        small(wavelength_km=lam)


def test_wavelength_far_below_the_sheet_size_is_a_clear_error():
    with pytest.raises(ValueError, match="wavelength_km.*start points"):
        small(points_km=((-2000.0, 200.0), (2000.0, 200.0)), wavelength_km=0.05, points_per_wave=100)


def test_fewer_than_two_points_per_wave_is_a_clear_error():
    for n in (1, 0, -3):
        with pytest.raises(ValueError, match="points_per_wave"):
            small(points_per_wave=n)
    run(small(points_per_wave=2))


def test_no_internal_layers_is_fine():
    run(small(layers=0))


@pytest.mark.parametrize("dt", [0.0, -0.1, 1.5, float("nan")])
def test_bad_dt_is_a_clear_error(dt):
    with pytest.raises(ValueError, match="beams.dt"):
        BeamParams(dt=dt)


def _points_per_beam(dt=1.0):
    # 8400 beams of the literal walk; no path variation, so every beam walks t to exactly 1
    chunks = list(simulate(small(beams=BeamParams(literal=True, dt=dt, path_variation=0.0, per_point=100))))
    beam = np.concatenate([c.beam_id for c in chunks])
    power = np.concatenate([c.power for c in chunks])
    return np.bincount(beam), np.bincount(beam, weights=power)


def _renewal(n):
    """P(a beam makes n deflections) when t advances by xi uniform on [0, 1) up to 1 (dt = 1):
    P(S_n <= 1) - P(S_(n+1) <= 1) = 1/n! - 1/(n+1)!; the mean is e - 1 = 1.72."""
    return 1.0 / math.factorial(n) - 1.0 / math.factorial(n + 1)


def test_dt_one_gives_one_to_a_few_points_per_beam():
    # The largest step, dt = 1: t advances by xi per step, so a beam makes 1 point (P = 1/2),
    # 2 (1/3), 3 (1/8), ... (the renewal count of uniform steps under 1), never 0 and never
    # many (the law past 3 points, and the power each beam carries, are the test below).
    counts, _ = _points_per_beam()
    assert counts.min() >= 1 and counts.max() <= 10
    freq = np.bincount(counts, minlength=8)[1:] / counts.size
    for n in (1, 2, 3):  # 4 sigma of a binomial frequency over 8400 beams
        p = _renewal(n)
        assert abs(freq[n - 1] - p) <= 4 * math.sqrt(p * (1 - p) / counts.size), (n, freq[n - 1], p)


def test_dt_one_points_per_beam_follow_the_renewal_law_past_the_first_round():
    counts, power = _points_per_beam()
    np.testing.assert_allclose(power, np.median(power), rtol=1e-9)  # every beam carries its P_b
    freq = np.bincount(counts, minlength=8)[1:] / counts.size
    for n in (4, 5):
        p = _renewal(n)
        assert abs(freq[n - 1] - p) <= 4 * math.sqrt(p * (1 - p) / counts.size), (n, freq[n - 1], p)


def test_tiny_dt_runs_in_rounds_with_bounded_chunks():
    # one start point per layer (a 10 m sheet of 100 000 km waves): 2 beams of ~2e6 steps each
    p = small(
        points_km=((0.0, 200.0), (0.01, 200.0)),
        wavelength_km=1e5,
        points_per_wave=2,
        beams=BeamParams(dt=1e-6, path_variation=0.0),
    )
    assert count_beams(p) == 2
    n = 0
    t_last = 0.0
    biggest = 0
    for c in simulate(p, chunk_points=1 << 18):
        n += len(c)
        biggest = max(biggest, len(c))
        assert np.isfinite(c.position).all()
        t_last = max(t_last, float(c.t.max()))
    assert 3.9e6 < n < 4.1e6  # ~2/dt deflections per beam
    assert biggest <= 1 << 18
    assert t_last == pytest.approx(1.0, abs=1e-5)


def test_zero_beams_is_a_clear_error():
    with pytest.raises(ValueError, match="per_point"):
        BeamParams(per_point=0)


def test_a_hundred_million_beams_stream_without_allocating_them():
    p = with_overrides(AuroraParams(), {"beams.per_point": 50_000})  # ~2000 start points
    total = count_beams(p)
    assert total >= 1e8
    tracemalloc.start()
    gen = simulate(p, chunk_points=100_000)
    chunks = list(itertools.islice(gen, 3))
    gen.close()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert all(0 < len(c) <= 100_000 for c in chunks)
    assert peak < 200e6  # bounded by the block, not by 1e8 beams (that would be > 10 GB)


@pytest.mark.parametrize("inc", [0.0, 90.0, -90.0, 0.5, -0.5])
def test_horizontal_and_vertical_fields(inc):
    out = run(small(field=FieldParams(inclination_deg=inc, declination_deg=0.0)))
    assert out["position"].shape[0] > 0
    if abs(inc) == 90.0:
        # vertical field: beams fall straight down, spreading only by the tilt
        assert out["altitude"].min() < 105e3


@pytest.mark.parametrize(
    "key", sorted(k for k in PARAMETER_RANGES if k.startswith(("sheet.", "beams.", "field.in", "field.de", "grid.")))
)
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_nan_or_inf_in_any_parameter_is_a_clear_error(key, bad):
    vectors = ("sheet.arc_center_km", "sheet.drift_kms")
    value = [[bad, 0.0], [1.0, 0.0]] if key == "sheet.points_km" else ([bad, 0.0] if key in vectors else bad)
    with pytest.raises(ValueError, match="valid range"):
        with_overrides(small(), {key: value})


def test_start_points_above_1000_km_are_a_clear_error():
    p = small(top_km=1000.0, bottom_km=900.0, thickness_km=50.0, wavelength_km=2000.0)
    with pytest.raises(ValueError, match="above 1000 km"):
        next(simulate(p))


def test_start_points_below_ground_are_a_clear_error():
    # a shallow field tilts u_b = u_a x B near vertical, so +-w reaches 20 km below ground
    p = small(
        points_km=((-200.0, 200.0), (200.0, 200.0)),
        top_km=30.0,
        bottom_km=20.0,
        thickness_km=50.0,
        wavelength_km=200.0,
        field=FieldParams(inclination_deg=10.0, declination_deg=0.0),
    )
    with pytest.raises(ValueError, match="below ground"):
        next(simulate(p))


def test_horizontal_field_far_walks_are_clipped_to_the_atmosphere():
    # a horizontal field over a tall display walks ~10 000 km: points above 1000 km are dropped
    p = small(
        top_km=950.0,
        bottom_km=100.0,
        field=FieldParams(inclination_deg=0.0, declination_deg=0.0),
        beams=BeamParams(dt=0.01),
    )
    out = run(p)
    assert out["altitude"].max() <= MAX_ALTITUDE
