# SPDX-License-Identifier: GPL-3.0-or-later
"""bench/landscape.py's equal-error arithmetic, on sweeps whose answer is known."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import landscape  # noqa: E402


def sweep(seconds_per_sample, noise_per_sample, reference_noise, samples=(1, 2, 4, 8)):
    """Rows of an unbiased render (error ∝ 1/√samples), measured against a reference whose own
    noise (one of its two seeds) is ``reference_noise``: the measured error holds both."""
    floor = reference_noise / math.sqrt(2.0)
    rows = []
    for n in samples:
        error = math.hypot(noise_per_sample / math.sqrt(n), floor)
        rows.append(("scene", n, seconds_per_sample * n, error, error))
    return {"rows": rows, "reference_noise": reference_noise, "reference_noise_display": reference_noise, "trees": 0}


def test_the_reference_noise_is_taken_out_of_the_error():
    s = sweep(1.0, 0.2, 0.03)
    rows = landscape.sweep_rows(s, "linear")
    assert [r[3] for r in rows] == pytest.approx([0.2 / math.sqrt(n) for n in (1, 2, 4, 8)], rel=1e-12)


def test_errors_the_reference_noise_dominates_are_left_out():
    # The averaged reference's noise is 0.03/√2 = 0.0212: at 1 sample the render's own noise (0.02)
    # is 47 % of the variance, at 4 samples (0.01) 18 %, under the 20 % kept.
    s = sweep(1.0, 0.02, 0.03, samples=(1, 4))
    assert [r[1] for r in landscape.sweep_rows(s, "display")] == [1]


def test_a_scene_twice_as_slow_per_sample_at_equal_noise_costs_two():
    sweeps = {"aurora only": sweep(1.0, 0.2, 0.01), "forest": sweep(2.0, 0.2, 0.01)}
    entries = landscape.ratios(sweeps, "linear")
    assert entries and all(e["forest"] / e["aurora only"] == pytest.approx(2.0, rel=1e-9) for e in entries)


def test_a_scene_with_twice_the_variance_costs_two():
    # Equal error needs twice the samples when the variance per sample doubles; log-log
    # interpolation is exact for error ∝ time^-1/2.
    sweeps = {"aurora only": sweep(1.0, 0.2, 0.01), "forest": sweep(1.0, 0.2 * math.sqrt(2.0), 0.01)}
    entries = [e for e in landscape.ratios(sweeps, "display") if e.get("forest")]
    assert entries and all(e["forest"] / e["aurora only"] == pytest.approx(2.0, rel=1e-9) for e in entries)


def test_product_rows_are_compared_among_themselves():
    base, forest = sweep(1.0, 0.2, 0.01), sweep(1.0, 0.2, 0.01)
    base["product"] = [(k, n, t, e / 4, e / 4) for k, n, t, e, _ in base["rows"]]
    forest["product"] = [(k, n, 3 * t, e / 4, e / 4) for k, n, t, e, _ in forest["rows"]]
    sweeps = {"aurora only": base, "forest": forest}
    raw = landscape.ratios(sweeps, "linear", "raw")
    product = landscape.ratios(sweeps, "linear", "product")
    assert all(e["forest"] / e["aurora only"] == pytest.approx(1.0) for e in raw if e.get("forest"))
    assert product and all(e["forest"] / e["aurora only"] == pytest.approx(3.0) for e in product if e.get("forest"))
