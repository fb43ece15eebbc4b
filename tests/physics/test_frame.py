# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.frame: spherical-Earth altitude, field direction, descent direction, bases."""

from __future__ import annotations

import numpy as np
import pytest

from physics.constants import EARTH_RADIUS
from physics.frame import (
    altitude,
    descent_direction,
    field_direction,
    local_up,
    orthonormal_basis,
    world_from_horizontal,
)


def test_altitude_values_and_shapes():
    assert altitude(np.zeros(3)) == 0.0
    assert altitude(np.array([0.0, 0.0, 1e5])) == pytest.approx(1e5, abs=1e-9)
    p = np.zeros((2, 3, 1, 3))
    assert altitude(p).shape == (2, 3, 1)
    # far point on the tangent plane rises above the sphere: h = sqrt(R^2 + x^2) - R
    x = 500e3
    exact = np.hypot(EARTH_RADIUS, x) - EARTH_RADIUS
    assert altitude(np.array([x, 0.0, 0.0])) == pytest.approx(exact, rel=1e-12)


def test_world_from_horizontal_round_trip_far_away():
    xy = np.array([[0.0, 0.0], [300e3, 200e3], [-2000e3, 1500e3]])
    for h in (0.0, 100e3, 999e3):
        p = world_from_horizontal(xy, h)
        np.testing.assert_allclose(altitude(p), h, atol=1e-6)
        np.testing.assert_array_equal(p[:, :2], xy)
    assert world_from_horizontal(np.array([0.0, 200e3]), 100e3).shape == (3,)


def test_world_from_horizontal_rejects_impossible_and_nan():
    with pytest.raises(ValueError):
        world_from_horizontal(np.array([2 * EARTH_RADIUS, 0.0]), 0.0)
    with pytest.raises(ValueError):
        world_from_horizontal(np.array([np.nan, 0.0]), 0.0)


def test_local_up_is_unit_and_radial():
    up = local_up(np.array([[0.0, 0.0, 0.0], [1e6, 0.0, 0.0]]))
    np.testing.assert_allclose(np.linalg.norm(up, axis=1), 1.0)
    np.testing.assert_allclose(up[0], [0, 0, 1])
    assert up[1, 0] > 0


@pytest.mark.parametrize("inc", [-90.0, -78.0, -1.0, 0.0, 1.0, 45.0, 78.0, 90.0])
@pytest.mark.parametrize("dec", [-180.0, -10.0, 0.0, 10.0, 90.0, 180.0])
def test_field_and_descent_directions(inc, dec):
    b = field_direction(inc, dec)
    assert np.linalg.norm(b) == pytest.approx(1.0)
    assert np.isfinite(b).all()
    assert b[2] == pytest.approx(-np.sin(np.radians(inc)), abs=1e-15)
    d = descent_direction(b)
    assert d[2] <= 1e-12  # beams always go down (or horizontally for I = 0)
    np.testing.assert_allclose(np.abs(d), np.abs(b))
    if inc < 0:
        np.testing.assert_allclose(d, -b)  # south: B points up, beams still descend


def test_field_direction_components():
    np.testing.assert_allclose(field_direction(90, 0), [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(field_direction(-90, 0), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(field_direction(0, 0), [0, 1, 0], atol=1e-15)  # horizontal, north
    np.testing.assert_allclose(field_direction(0, 90), [1, 0, 0], atol=1e-15)  # east
    np.testing.assert_allclose(descent_direction(field_direction(0, 90)), [1, 0, 0], atol=1e-15)


@pytest.mark.parametrize("bad", [(np.nan, 0.0), (0.0, np.inf), (91.0, 0.0), (0.0, 181.0)])
def test_field_direction_rejects_bad_angles(bad):
    with pytest.raises(ValueError):
        field_direction(*bad)


def test_orthonormal_basis_for_many_directions():
    rng = np.random.default_rng(0)
    dirs = np.concatenate([np.eye(3), -np.eye(3), rng.normal(size=(50, 3))])
    for d in dirs:
        d = d / np.linalg.norm(d)
        e1, e2 = orthonormal_basis(d)
        m = np.stack([e1, e2, d])
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(m) == pytest.approx(1.0)
