# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.noise: deterministic, bounded, continuous, correlated 3D gradient noise."""

from __future__ import annotations

import numpy as np
import pytest

from physics.noise import fractal_noise3, gradient_noise3, permutation_table


def test_permutation_table():
    p = permutation_table(3)
    assert p.shape == (512,)
    assert sorted(p[:256].tolist()) == list(range(256))
    np.testing.assert_array_equal(p[:256], p[256:])


def test_deterministic_and_seeded():
    x = np.random.default_rng(1).uniform(-50, 50, size=(1000, 3))
    a = gradient_noise3(x, 7)
    np.testing.assert_array_equal(a, gradient_noise3(x, 7))
    assert not np.array_equal(a, gradient_noise3(x, 8))


def test_range_zero_at_lattice_and_shapes():
    x = np.random.default_rng(2).uniform(-100, 100, size=(20000, 3))
    v = gradient_noise3(x, 1)
    assert np.all(np.abs(v) <= 1.0)
    assert 0.1 < v.std() < 0.5
    lattice = np.random.default_rng(3).integers(-50, 50, size=(100, 3)).astype(float)
    np.testing.assert_allclose(gradient_noise3(lattice, 1), 0.0, atol=1e-12)
    assert gradient_noise3(np.zeros((2, 3, 3)), 1).shape == (2, 3)
    f = fractal_noise3(x, 1, octaves=3)
    assert f.shape == (20000,) and np.all(np.abs(f) <= 1.0)


def test_continuous_and_correlated():
    rng = np.random.default_rng(4)
    x = rng.uniform(-100, 100, size=(5000, 3))
    step = rng.normal(size=(5000, 3))
    step /= np.linalg.norm(step, axis=1, keepdims=True)
    a = gradient_noise3(x, 5)
    near = gradient_noise3(x + 0.05 * step, 5)
    far = gradient_noise3(x + 3.0 * step, 5)
    assert np.max(np.abs(a - near)) < 0.2  # Lipschitz: gradients are bounded
    assert np.corrcoef(a, near)[0, 1] > 0.95
    assert abs(np.corrcoef(a, far)[0, 1]) < 0.1


def test_rejects_non_finite():
    with pytest.raises(ValueError):
        gradient_noise3(np.array([0.0, np.nan, 0.0]), 1)
    with pytest.raises(ValueError):
        fractal_noise3(np.zeros(3), 1, octaves=0)
