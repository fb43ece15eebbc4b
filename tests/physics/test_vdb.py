# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.vdb: round trip, voxel centres, sparsity, atomic writes, bad files.

Uses the openvdb module bundled in the bpy wheel (found without importing bpy).
"""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from physics import vdb
from physics.constants import GRID_NAMES, LINES
from physics.voxels import SparseGrids

try:
    vdb.find_openvdb()
except ImportError as exc:  # pragma: no cover - environment without bpy/openvdb
    pytest.skip(f"openvdb unavailable: {exc}", allow_module_level=True)

META = {"seed": 7, "parameter_hash": "0123abcd", "version": "0.1.0", "exposure": 0.5}


def _grids():
    g = SparseGrids(100.0, deposit="nearest")
    pts = np.array([[300.0, -200.0, 100e3], [-1000.0, 5000.0, 150e3], [0.0, 0.0, 250e3]])
    g.add(pts, np.array([[1.0, 2.0, 0.0], [0.5, 4.0, 1.0], [0.0, 0.0, 3.0]]))
    return g


def test_no_bpy_imported():
    """Finding openvdb through the bpy wheel's folder must not import bpy (own process)."""
    import subprocess

    code = "import sys; from physics import vdb; vdb.find_openvdb(); print('bpy' in sys.modules)"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=Path(__file__).resolve().parents[2]
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"


def test_round_trip_names_metadata_class(tmp_path):
    g = _grids()
    path = vdb.write_grids(tmp_path / "a.vdb", g, META)
    r = vdb.read_grids(path)
    assert list(r) == list(GRID_NAMES)
    for line, name in zip(LINES, GRID_NAMES):
        m = r[name]["metadata"]
        assert m["line"] == line and m["units"] == "photons cm^-3 s^-1"
        assert m["seed"] == 7 and m["parameter_hash"] == "0123abcd" and m["version"] == "0.1.0"
        assert m["voxel_size_m"] == 100.0
        assert r[name]["grid_class"] == "fog volume"
    md = vdb.read_metadata(path)
    assert set(md) == set(GRID_NAMES) and md["emission_5577"]["seed"] == 7


def test_voxel_centres_land_at_world_positions(tmp_path):
    g = _grids()
    r = vdb.read_grids(vdb.write_grids(tmp_path / "c.vdb", g, {}))
    info = r["emission_4278"]  # voxels at (3,-2,1000) and (-10,50,1500)
    np.testing.assert_allclose(info["voxel_size_m"], [100.0] * 3)
    assert info["active_voxels"] == 2
    lo, hi = info["bbox"]
    assert tuple(lo) == (-10, -2, 1000) and tuple(hi) == (3, 50, 1500)
    np.testing.assert_allclose(info["index_to_world"]((3, -2, 1000)), [300.0, -200.0, 100e3])
    np.testing.assert_allclose(info["index_to_world"]((-10, 50, 1500)), [-1000.0, 5000.0, 150e3])
    arr = info["array"]
    v = arr[tuple(np.array([3, -2, 1000]) - info["index_min"])]
    assert v == pytest.approx(1.0 / g.voxel_volume_cm3, rel=1e-6)


def test_values_and_conservation(tmp_path):
    rng = np.random.default_rng(2)
    g = SparseGrids(250.0)
    g.add(rng.normal(0, 1500, (5000, 3)) + [0, 1e5, 120e3], rng.random((5000, 3)))
    r = vdb.read_grids(vdb.write_grids(tmp_path / "v.vdb", g, {}))
    for line, name in enumerate(GRID_NAMES):
        info = r[name]
        assert info["active_voxels"] == g.active_voxel_count(line)
        assert info["sum"] * g.voxel_volume_cm3 == pytest.approx(g.input_photons[line], rel=1e-5)
        d = g.dense(info["index_min"], info["array"].shape)[line]
        np.testing.assert_allclose(info["array"], d, rtol=1e-6)


def test_empty_grids_still_three_named(tmp_path):
    r = vdb.read_grids(vdb.write_grids(tmp_path / "e.vdb", SparseGrids(10.0), {"seed": 1}))
    assert list(r) == list(GRID_NAMES)
    assert all(v["active_voxels"] == 0 and v["bbox"] is None for v in r.values())


def test_sparse_file_inactive_background(tmp_path):
    g = SparseGrids(10.0, deposit="nearest")
    g.add(np.array([[0.0, 0.0, 0.0]]), np.ones((1, 3)))  # one voxel in one 8^3 block
    r = vdb.read_grids(vdb.write_grids(tmp_path / "s.vdb", g, {}), dense=False)
    assert all(v["active_voxels"] == 1 for v in r.values())


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    path = tmp_path / "keep.vdb"
    vdb.write_grids(path, _grids(), {"seed": 1})
    before = path.read_bytes()
    ovdb = vdb.find_openvdb()

    def broken_write(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(ovdb, "write", broken_write)
    with pytest.raises(OSError, match="disk full"):
        vdb.write_grids(path, SparseGrids(5.0), {"seed": 2})
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["keep.vdb"]  # no temp file left behind


def test_missing_and_corrupted_files(tmp_path):
    missing = tmp_path / "nope.vdb"
    with pytest.raises(FileNotFoundError, match="nope.vdb"):
        vdb.read_grids(missing)
    with pytest.raises(FileNotFoundError, match="nope.vdb"):
        vdb.read_metadata(missing)
    bad = tmp_path / "bad.vdb"
    bad.write_bytes(b"not a vdb file" * 10)
    with pytest.raises(ValueError, match="bad.vdb"):
        vdb.read_grids(bad)
    with pytest.raises(ValueError, match="bad.vdb"):
        vdb.read_metadata(bad)
    # a truncated real file
    good = vdb.write_grids(tmp_path / "t.vdb", _grids(), {})
    data = open(good, "rb").read()
    trunc = tmp_path / "trunc.vdb"
    trunc.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="trunc.vdb"):
        vdb.read_grids(trunc)


def test_bad_arguments(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        vdb.write_grids(tmp_path / "no" / "dir.vdb", _grids(), {})
    with pytest.raises(ValueError, match="metadata"):
        vdb.write_grids(tmp_path / "m.vdb", _grids(), {"params": {"a": 1}})
    with pytest.raises(ValueError, match="lines"):
        vdb.write_grids(tmp_path / "m.vdb", SparseGrids(1.0, n_lines=2), {})
    assert not (tmp_path / "m.vdb").exists()


def test_prune_thresholds_drop_the_faintest_voxels_and_at_most_the_given_light(tmp_path):
    g = SparseGrids(100.0, deposit="nearest")
    rng = np.random.default_rng(2)
    pts = rng.uniform(-5e3, 5e3, (4000, 3)) + [0.0, 0.0, 150e3]
    g.add(pts, rng.pareto(1.5, (4000, 3)) + 1e-6)  # heavy tail: many faint voxels
    thresholds, lost = vdb.prune_thresholds(g, 1e-3)
    assert np.all(lost <= 1e-3) and np.all(lost > 0) and np.all(thresholds > 0)
    vdb.write_grids(tmp_path / "p.vdb", g, META, tolerances=thresholds)
    r = vdb.read_grids(tmp_path / "p.vdb", dense=False)
    total = g.total_photons() / (100.0**3 * 1e6)
    for line, name in enumerate(GRID_NAMES):
        assert r[name]["sum"] == pytest.approx(total[line] * (1 - lost[line]), rel=1e-5)
        assert r[name]["active_voxels"] < g.active_voxel_count(line)
    assert np.all(vdb.prune_thresholds(g, 0.0)[0] == 0)
    with pytest.raises(ValueError, match="light_fraction"):
        vdb.prune_thresholds(g, 1.0)


def test_read_sparse_gives_back_every_voxel_across_slabs(tmp_path, monkeypatch):
    rng = np.random.default_rng(11)
    g = SparseGrids(250.0)
    g.add(rng.normal(size=(4000, 3)) * [20e3, 3e3, 10e3] + [0.0, 200e3, 110e3], rng.random((4000, 3)) * 1e18)
    path = tmp_path / "sparse.vdb"
    vdb.write_grids(path, g, META)
    monkeypatch.setattr(vdb, "READ_SLAB_VOXELS", 5000)  # many z-slabs
    back = vdb.read_sparse(path)
    assert back.voxel_size_m == 250.0 and back.active_voxel_count() == g.active_voxel_count()
    lo, hi = g.index_bbox()
    shape = tuple(int(s) for s in hi - lo + 1)
    np.testing.assert_allclose(back.dense(lo, shape), g.dense(lo, shape), rtol=1e-6)
    with pytest.raises(ValueError, match="not a readable OpenVDB"):
        (tmp_path / "bad.vdb").write_bytes(b"nope")
        vdb.read_sparse(tmp_path / "bad.vdb")


def test_field_aligned_grids_are_written_with_their_transform_and_read_back(tmp_path):
    from physics.voxels import field_aligned_frame

    frame = field_aligned_frame(np.array([0.17, -0.14, -0.975]), 4.0)
    g = SparseGrids(250.0, frame=frame)
    rng = np.random.default_rng(12)
    g.add(rng.normal(size=(3000, 3)) * [10e3, 3e3, 20e3] + [0.0, 200e3, 110e3], rng.random((3000, 3)) * 1e18)
    path = tmp_path / "aligned.vdb"
    vdb.write_grids(path, g, META)
    info = vdb.read_grids(path)["emission_5577"]
    # OpenVDB's own transform puts index (i, j, k) where the grids do (voxel centres), 1 km along B
    ijk = np.array([3.0, -7.0, 440.0])
    np.testing.assert_allclose(info["index_to_world"](ijk), g.voxel_centre_m(ijk), atol=1e-6)
    np.testing.assert_allclose(info["voxel_size_m"], [250.0, 250.0, 1000.0])
    back = vdb.read_sparse(path)
    assert back.has_frame and np.array_equal(back.frame, g.frame) and back.voxel_size_m == 250.0
    assert back.active_voxel_count() == g.active_voxel_count()
    lo, hi = g.index_bbox()
    shape = tuple(int(s) for s in hi - lo + 1)
    np.testing.assert_allclose(back.dense(lo, shape), g.dense(lo, shape), rtol=1e-6)
    np.testing.assert_allclose(back.total_photons(), g.total_photons(), rtol=1e-5)


def test_prune_thresholds_of_empty_grids_are_zero():
    thresholds, lost = vdb.prune_thresholds(SparseGrids(100.0), 1e-3)
    assert not thresholds.any() and not lost.any()
