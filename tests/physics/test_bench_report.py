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
