# SPDX-License-Identifier: GPL-3.0-or-later
"""Never lose a user's work: a failed write keeps the good file, and a bake file is checked before it
is trusted (truncated, a grid missing, garbage or a device: a clear error, read in bounded time)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from physics import vdb
from physics.constants import GRID_NAMES
from physics.voxels import SparseGrids

REPO = Path(__file__).resolve().parents[2]

try:
    vdb.find_openvdb()
except ImportError as exc:  # pragma: no cover - environment without bpy/openvdb
    pytest.skip(f"openvdb unavailable: {exc}", allow_module_level=True)

# A cheap real bake: the homogeneous arc cut to 40 km of sheet, coarse voxels.
SMALL = ["--set", "sheet.points_km=[[-20, 150], [20, 150]]", "--set", "grid.voxel_size_m=2000"]


def _simulate(out: Path, *extra: str, limit_bytes: int | None = None) -> subprocess.CompletedProcess:
    def limit():  # in the child only: a disk that is full after limit_bytes of any one file
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return subprocess.run(
        [sys.executable, "-m", "physics", "simulate", "homogeneous_arc", "--out", str(out), *SMALL, *extra],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
        preexec_fn=limit if limit_bytes is not None else None,
    )


def _grids(points=((300.0, -200.0, 100e3), (-1000.0, 5000.0, 150e3), (0.0, 0.0, 250e3))) -> SparseGrids:
    g = SparseGrids(100.0, deposit="nearest")
    g.add(np.array(points), np.array([[1.0, 2.0, 0.5]] * len(points)))
    return g


def test_a_full_disk_keeps_the_good_bake_and_exits_non_zero(tmp_path):
    good = _simulate(tmp_path, "--quiet")
    assert good.returncode == 0, good.stderr
    path = tmp_path / "homogeneous_arc.vdb"
    before = path.read_bytes()
    # Same folder, other seed: the new file would replace the good one, but only half of it fits.
    full = _simulate(tmp_path, "--set", "seed=5", limit_bytes=len(before) // 2)
    lines = full.stderr.strip().splitlines()
    assert full.returncode == 1, full.stdout + full.stderr
    assert len(lines) == 1 and "homogeneous_arc.vdb" in lines[0] and "previous file is kept" in lines[0], lines
    assert "Traceback" not in full.stderr and full.stdout == ""
    assert path.read_bytes() == before  # the good bake is untouched ...
    assert sorted(p.name for p in tmp_path.iterdir()) == ["homogeneous_arc.vdb", "stats.json"]  # ... no temp left


@pytest.mark.parametrize("case", ["file", "under_file", "empty", "unwritable"])
def test_bad_out_folders_exit_2_with_one_line_and_no_work(tmp_path, case):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    if case == "unwritable" and os.geteuid() == 0:
        pytest.skip("root writes into any folder")
    out, words = {
        "file": (afile, "is a file"),
        "under_file": (afile / "bake", "is a file"),
        "empty": ("", "empty"),
        "unwritable": (locked / "bake", "cannot be written"),
    }[case]
    result = _simulate(out)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and words in lines[0], result.stderr
    assert afile.read_text() == "mine" and list(locked.iterdir()) == []


def test_a_complete_bake_validates_with_its_voxel_counts(tmp_path):
    path = vdb.write_grids(tmp_path / "ok.vdb", _grids(), {"parameter_hash": "abc"})
    counts = {name: info["active_voxels"] for name, info in vdb.read_grids(path, dense=False).items()}
    grids = vdb.validate_bake(path, parameter_hash="abc", size=os.path.getsize(path), voxel_counts=counts)
    assert list(grids) == list(GRID_NAMES)
    assert all(grids[n]["file_voxel_count"] == counts[n] > 0 for n in GRID_NAMES)
    with pytest.raises(vdb.BakeFileError, match="other parameters"):
        vdb.validate_bake(path, parameter_hash="def")
    with pytest.raises(vdb.BakeFileError, match="was written with"):
        vdb.validate_bake(path, size=os.path.getsize(path) + 1)
    with pytest.raises(vdb.BakeFileError, match="voxels"):
        vdb.validate_bake(path, voxel_counts={GRID_NAMES[0]: counts[GRID_NAMES[0]] + 1})


def test_every_truncation_of_a_bake_is_caught(tmp_path):
    """The table of contents' offsets must reach the last byte: cut anywhere, the file is invalid
    (read_metadata, what the cache trusted before, accepts most of these)."""
    data = Path(vdb.write_grids(tmp_path / "ok.vdb", _grids(), {})).read_bytes()
    cut_file = tmp_path / "cut.vdb"
    for cut in sorted({0, 1, 7, 8, 60, 200, *range(300, len(data), max(1, len(data) // 97)), len(data) - 1}):
        cut_file.write_bytes(data[:cut])
        with pytest.raises(vdb.BakeFileError, match="cut.vdb"):
            vdb.validate_bake(cut_file)


def test_a_file_without_all_three_grids_is_invalid(tmp_path):
    ovdb = vdb.find_openvdb()
    grid = ovdb.FloatGrid(0.0)
    grid.name = GRID_NAMES[1]
    grid.copyFromArray(np.ones((2, 2, 2), dtype=np.float32), ijk=(0, 0, 0), tolerance=0.0)
    path = tmp_path / "one_grid.vdb"
    ovdb.write(str(path), grids=[grid])
    vdb.read_metadata(path)  # OpenVDB itself reads it fine
    with pytest.raises(vdb.BakeFileError, match=f"{GRID_NAMES[0]}, {GRID_NAMES[2]}"):
        vdb.validate_bake(path)


def test_hostile_headers_cost_bounded_time_and_memory(tmp_path):
    magic = (0x56444220).to_bytes(8, "little") + (225).to_bytes(4, "little") + bytes(8) + b"\x01" + b"0" * 36
    cases = {
        "huge_string": magic + (1).to_bytes(4, "little") + (0xFFFFFFF0).to_bytes(4, "little"),
        "many_entries": magic + (0xFFFFFFFF).to_bytes(4, "little"),
        "many_grids": magic + bytes(4) + (0xFFFFFFFF).to_bytes(4, "little"),
        "far_offset": magic
        + bytes(4)
        + (1).to_bytes(4, "little")
        + b"\x01\x00\x00\x00a"
        + bytes(8)
        + (2**62).to_bytes(8, "little") * 3,
        "text": b"not a vdb file at all" * 100,
        "empty": b"",
    }
    for name, blob in cases.items():
        path = tmp_path / f"{name}.vdb"
        path.write_bytes(blob)
        tracemalloc.start()
        with pytest.raises(vdb.BakeFileError, match=f"{name}.vdb"):
            vdb.validate_bake(path)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < 1 << 20, (name, peak)  # the claimed 4 GB string or 4e9 entries are never allocated
    with pytest.raises(vdb.BakeFileError, match="not a regular file"):
        vdb.validate_bake("/dev/zero")
    with pytest.raises(vdb.BakeFileError, match="cannot be read"):
        vdb.validate_bake(tmp_path / "missing.vdb")


def test_temporaries_of_killed_writes_are_removed_by_the_next_write(tmp_path):
    dead = tmp_path / f"{vdb.TEMP_PREFIX}dead.vdb"
    legacy = tmp_path / ".tmp-legacy.vdb"
    live = tmp_path / f"{vdb.TEMP_PREFIX}live.vdb"
    mine = tmp_path / ".tmp-notes.txt"
    for path in (dead, legacy, live, mine):
        path.write_bytes(b"partial")
    old = time.time() - vdb.STALE_TEMP_S - 60
    for path in (dead, legacy, mine):
        os.utime(path, (old, old))
    vdb.write_grids(tmp_path / "next.vdb", _grids(), {})
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, mine.name, "next.vdb"])
