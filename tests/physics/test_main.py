# SPDX-License-Identifier: GPL-3.0-or-later
"""`python -m physics`: help documents every key; bad input exits 2 with one line; simulate writes vdb + stats."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from physics.__main__ import main
from physics.params import PARAMETER_RANGES

REPO = Path(__file__).resolve().parents[2]


def test_help_documents_every_key():
    out = subprocess.run([sys.executable, "-m", "physics", "--help"], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0
    for key in PARAMETER_RANGES:
        assert key in out.stdout, key


@pytest.mark.parametrize(
    "sets, words",
    [
        (["sheet.thickness_km=nan"], ["thickness_km", "nan", "valid range"]),
        (["beams.dt=2"], ["beams.dt", "2.0", "[1e-06, 1]"]),
        (["sheet.points_per_wave=1"], ["points_per_wave", "1", "[2, 100000]"]),
        (["bogus.key=1"], ["bogus.key"]),
        (["novalue"], ["KEY=VALUE"]),
    ],
)
def test_invalid_input_exits_2_with_one_line(sets, words, tmp_path):
    args = [sys.executable, "-m", "physics", "simulate", "folded_curtain", "--out", str(tmp_path)]
    for s in sets:
        args += ["--set", s]
    out = subprocess.run(args, capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    for w in words:
        assert w in lines[0]


def test_unknown_preset_exits_2(tmp_path, capsys):
    assert main(["simulate", "no_such_preset", "--out", str(tmp_path)]) == 2
    assert "available presets" in capsys.readouterr().err


def test_simulate_writes_vdb_and_stats(tmp_path):
    from physics import vdb

    try:
        vdb.find_openvdb()
    except Exception:  # pragma: no cover - no openvdb here
        pytest.skip("openvdb not available")
    rc = main(
        [
            "simulate",
            "homogeneous_arc",
            "--quiet",
            "--out",
            str(tmp_path),
            "--set",
            "sheet.points_km=[[-20, 150], [20, 150]]",
        ]
    )
    assert rc == 0
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["beams"] > 0 and stats["points"] > 0
    assert {"simulate", "voxelize", "total"} <= set(stats["seconds"])
    assert (tmp_path / "homogeneous_arc.vdb").stat().st_size > 0
