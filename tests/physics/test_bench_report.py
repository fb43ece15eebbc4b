# SPDX-License-Identifier: GPL-3.0-or-later
"""bench/report.py's time-at-error interpolation, which the landscape and render-speed goals read."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

from report import time_at_error  # noqa: E402


def _rows(*points):
    # (label, samples, seconds, error): the layout the benches hand in
    return [("scene", 0, seconds, error) for seconds, error in points]


def test_log_log_interpolation_between_the_measured_points():
    rows = _rows((10.0, 0.4), (40.0, 0.1))
    # error halves per doubling of time between them: 0.2 lies at 20 s
    assert time_at_error(rows, 0.2) == pytest.approx(20.0, rel=1e-12)
    assert time_at_error(rows, 0.4) == pytest.approx(10.0) and time_at_error(rows, 0.1) == pytest.approx(40.0)
    # outside the measured range: no figure rather than an extrapolated one
    assert time_at_error(rows, 0.5) is None and time_at_error(rows, 0.05) is None


def test_a_zero_error_row_or_target_gives_no_log_of_zero():
    rows = _rows((10.0, 0.4), (40.0, 0.1), (80.0, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "divide by zero in log" would fail here
        assert time_at_error(rows, 0.2) == pytest.approx(20.0, rel=1e-12)
        assert time_at_error(rows, 0.0) is None
        assert time_at_error(_rows((80.0, 0.0)), 0.1) is None


def test_a_test_figure_is_rewritten_only_when_it_moves_past_the_tolerance(tmp_path, monkeypatch):
    """bench/results.record_test_figure: repeated runs of a measuring test leave the tracked file alone."""
    import results

    monkeypatch.setattr(results, "RESULTS", tmp_path)
    path = results.record_test_figure("slab", "5.3.0", {"5577": 0.99988}, "test_x", tolerance=3e-5)
    first = path.read_text()
    results.record_test_figure("slab", "5.3.0", {"5577": 0.99987}, "test_x", tolerance=3e-5)
    assert path.read_text() == first  # within the scatter: untouched
    results.record_test_figure("slab", "5.3.0", {"5577": 0.99980}, "test_x", tolerance=3e-5)
    assert '"5577": 0.9998' in path.read_text() and path.read_text() != first  # moved: recorded
    results.record_test_figure("slab", "5.3.0", {"6300": 0.99980}, "test_x", tolerance=3e-5)
    assert '"6300": 0.9998' in path.read_text()  # a new figure is always recorded
    results.record_test_figure("slab", "4.5.15 LTS", {"5577": 1.00043}, "test_x")
    second = path.read_text()
    results.record_test_figure("slab", "4.5.15 LTS", {"5577": 1.00043}, "test_x")
    assert path.read_text() == second and "4.5.15 LTS" in second
