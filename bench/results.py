# SPDX-License-Identifier: GPL-3.0-or-later
"""Recorded benchmark results: every figure the README and docs quote is read from here.

Each benchmark calls :func:`record` with its figures; they land in ``bench/results/<name>.json``
together with the command that produced them, the date, the machine and its load at the start
(the timings of a shared machine are inflated by whatever else runs; the load says how much).
``bench/report.py`` turns the files into the README's performance section, and
``tests/physics/test_figures.py`` fails when the README and the files disagree.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
import sys
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def _script() -> str:
    script = Path(sys.argv[0]).resolve()
    try:
        return script.relative_to(RESULTS.parent.parent).as_posix()
    except ValueError:
        return script.as_posix()


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import numpy as np

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "cpus": os.cpu_count(),
        "load_average_1min": round(load, 2) if load is not None else None,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(terse=True),
    }


def load_context(load_start: float | None, **extra: Any) -> dict[str, Any]:
    """A record's ``machine``: the cores, the 1-minute load average at the start (``load_start``,
    taken before the run) and now, at its end, and ``extra`` (e.g. the Blender version)."""
    load_end = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "cpus": os.cpu_count(),
        "load_average_1min": None if load_start is None else round(load_start, 2),
        "load_average_1min_end": None if load_end is None else round(load_end, 2),
        **extra,
    }


def record(
    name: str,
    figures: dict[str, Any],
    *,
    command: str | None = None,
    context: dict[str, Any] | None = None,
    path: Path | None = None,
) -> Path:
    """Write ``figures`` to ``path`` (default ``bench/results/<name>.json``, atomically); returns it."""
    RESULTS.mkdir(exist_ok=True)
    data = {
        "benchmark": name,
        "command": command or " ".join(["python", _script(), *sys.argv[1:]]),
        "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": context if context is not None else machine(),
        "figures": figures,
    }
    path = RESULTS / f"{name}.json" if path is None else Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)
    print(f"recorded {path}")
    return path


def load(name: str) -> dict[str, Any]:
    """The recorded result ``name`` (``FileNotFoundError`` naming the command that makes it)."""
    path = RESULTS / f"{name}.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `make bench` (bench/{name}.py) to record it")
    return json.loads(path.read_text())


def record_test_figure(name: str, version: str, values: dict[str, float], test: str, *, tolerance: float = 0.0) -> Path:
    """Record figures a test measures (``bench/results/<name>.json``, one entry per ``version``).

    Written by the test itself on every run, without a date, and only when a value moved by more
    than ``tolerance`` (absolute; the measurement's own run-to-run scatter, e.g. Cycles' thread
    scheduling in the fifth decimal), so a repeated measurement leaves the tracked file untouched;
    the docs quote these figures (``bench/report.py``), so the figure in the docs is the one the
    test measured, to within that tolerance.
    """
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{name}.json"
    data = json.loads(path.read_text()) if path.exists() else {"benchmark": name, "recorded_by": test, "figures": {}}
    entry = data["figures"].setdefault(version, {})
    unchanged = all(k in entry and abs(entry[k] - v) <= tolerance for k, v in values.items())
    if unchanged and data.get("recorded_by") == test:
        return path
    entry.update(values)
    data["recorded_by"] = test
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path
