# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.vdb: round trip, voxel centres, sparsity, atomic writes, bad files.

Uses the openvdb module bundled in the bpy wheel (found without importing bpy).
"""

import os
import re
import shutil
import struct
import sys
import time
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
    g.add(rng.normal(size=(4000, 3)) * [5e3, 1e3, 3e3] + [0.0, 200e3, 110e3], rng.random((4000, 3)) * 1e18)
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
    assert info["metadata"]["voxel_edges_m"] == "250,250,1000"  # the edges along the index axes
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


# -- reading bakes back: read_lit, read_sparse, and files they refuse ------------------------------

# Voxel indices and photons s^-1 per line of a small hand-made bake: some voxels lit in one line
# only, one in all three, two far apart along z (empty slabs between them), one below z = 0.
IJK = np.array([[3, -2, 1000], [3, -2, 1001], [-10, 50, 1500], [0, 0, -7], [5, 5, 1000]])
PHOTONS = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [4.0, 5.0, 6.0], [0.0, 7.0, 0.0]]) * 1e6


def _small_bake(tmp_path, name="small.vdb"):
    g = SparseGrids(100.0, deposit="nearest")
    g.add(IJK * 100.0, PHOTONS)  # voxel centres: nearest puts each point's light in its own voxel
    return g, vdb.write_grids(tmp_path / name, g, META)


def _assert_lit(centres, ver, edge, ijk, expected):
    """read_lit's lists (in the reader's order) hold voxels ``ijk`` with VER rows ``expected``."""
    index = np.rint(centres / edge).astype(int)
    np.testing.assert_array_equal(index * edge, centres)  # centres exactly at index x edge
    order, want = np.lexsort(index.T[::-1]), np.lexsort(ijk.T[::-1])
    np.testing.assert_array_equal(index[order], ijk[want])
    np.testing.assert_allclose(ver[order], expected[want], rtol=1.2e-7, atol=0)  # float32: one ulp


def test_read_lit_gives_every_lit_voxel_at_its_centre_with_its_lines(tmp_path, monkeypatch):
    g, path = _small_bake(tmp_path)
    expected = PHOTONS / g.voxel_volume_cm3  # photons cm^-3 s^-1, 0 where a line has no light
    # bbox 16 x 53 x 1508 voxels: at most 4 z-layers per slab, so the voxels come from several
    # slabs and most slabs are empty
    monkeypatch.setattr(vdb, "READ_SLAB_VOXELS", 16 * 53 * 3 * 4)
    voxel, centres, ver = vdb.read_lit(path)
    assert voxel == 100.0 and centres.shape == (5, 3) and ver.shape == (5, 3) and ver.dtype == np.float32
    _assert_lit(centres, ver, 100.0, IJK, expected)
    monkeypatch.setattr(vdb, "READ_SLAB_VOXELS", 1 << 24)  # one slab: the same list
    _assert_lit(*vdb.read_lit(path)[1:], 100.0, IJK, expected)


def test_slabs_hold_at_most_read_slab_voxels(tmp_path, monkeypatch):
    g = SparseGrids(100.0, deposit="nearest")
    z = np.arange(40)
    # two lit columns side by side (x = 0 and 1 voxel), each voxel with its own light, so a slab
    # read into a buffer of the wrong depth puts voxels at the wrong x or z
    column = np.stack([np.zeros(40), np.zeros(40), z * 100.0], axis=1)
    light = np.stack([z + 1.0, 2.0 * (z + 1.0), 3.0 * (z + 1.0)], axis=1)
    g.add(np.concatenate([column, column + [100.0, 0.0, 0.0]]), np.concatenate([light, 10.0 * light]))
    path = vdb.write_grids(tmp_path / "columns.vdb", g, {})
    for budget, depth in ((3 * 2 * 7, 7), (3 * 2 * 7 + 5, 7), (1, 1), (1 << 24, 40)):
        monkeypatch.setattr(vdb, "READ_SLAB_VOXELS", budget)
        slabs = list(vdb._lit_slabs(path)[2])
        # the last slab of depth 7 is 5 deep: 40 = 5 x 7 + 5
        assert [len(c) for c, _ in slabs] == [2 * min(depth, 40 - z0) for z0 in range(0, 40, depth)], budget
        assert all(v.dtype == np.float32 for _, v in slabs), budget
        centres = np.concatenate([c for c, _ in slabs])
        ver = np.concatenate([v for _, v in slabs]) * g.voxel_volume_cm3
        index = np.rint(centres / 100.0).astype(int)
        assert np.all(index[:, 1] == 0) and sorted(map(tuple, index[:, [0, 2]])) == [
            (x, k) for x in (0, 1) for k in range(40)
        ], budget
        want = light[index[:, 2]] * np.where(index[:, 0] == 1, 10.0, 1.0)[:, None]
        np.testing.assert_allclose(ver, want, rtol=2e-7, atol=0)  # float32: about one ulp


def test_read_lit_of_empty_grids(tmp_path):
    path = vdb.write_grids(tmp_path / "empty.vdb", SparseGrids(50.0), {})
    voxel, centres, ver = vdb.read_lit(path)
    assert voxel == 50.0 and centres.shape == (0, 3) and ver.shape == (0, 3) and ver.dtype == np.float32
    assert vdb.read_sparse(path).active_voxel_count() == 0


def test_read_sparse_gives_back_the_written_grids(tmp_path):
    g, path = _small_bake(tmp_path)
    back = vdb.read_sparse(path)
    assert back.voxel_size_m == 100.0 and not back.has_frame
    assert [back.active_voxel_count(line) for line in range(3)] == [2, 3, 2]
    lo, hi = g.index_bbox()
    shape = tuple(int(s) for s in hi - lo + 1)
    np.testing.assert_allclose(back.dense(lo, shape), g.dense(lo, shape), rtol=1.2e-7, atol=0)
    from physics.voxels import GridMemoryError

    with pytest.raises(GridMemoryError):
        vdb.read_sparse(path, memory_limit_mb=1e-3)  # the limit reaches the grids it builds


def test_read_lit_refuses_field_aligned_grids_and_names_their_voxels(tmp_path):
    from physics.voxels import field_aligned_frame

    frame = field_aligned_frame(np.array([0.17, -0.14, -0.975]), 4.0)
    g = SparseGrids(250.0, frame=frame)
    g.add(np.array([[0.0, 200e3, 110e3]]), np.ones((1, 3)))
    path = vdb.write_grids(tmp_path / "aligned.vdb", g, {})
    with pytest.raises(
        ValueError, match=r"250 x 250 x 1000 m\): read them with read_sparse, whose SparseGrids carry the frame"
    ):
        vdb.read_lit(path)
    assert vdb.frame_text(250.0, frame) == "250 x 250 x 1000 m"


def test_read_lit_framed_gives_field_aligned_voxels_and_their_frame(tmp_path):
    # The list read_sparse's grids hold, voxel for voxel (its centres on the frame's lattice), with
    # the grids' own frame; cubic grids come with None; an empty file with its frame still.
    from physics.voxels import field_aligned_frame

    frame = field_aligned_frame(np.array([0.17, -0.14, -0.975]), 4.0)
    g = SparseGrids(250.0, frame=frame, deposit="nearest")
    rng = np.random.default_rng(7)
    index = np.unique(rng.integers(-20, 20, size=(300, 3)), axis=0) + np.array([10, 800, 100])
    g.add(g.voxel_centre_m(index), rng.random((index.shape[0], 3)) * g.voxel_volume_cm3)
    path = vdb.write_grids(tmp_path / "aligned.vdb", g, {})
    voxel, centres, ver, got = vdb.read_lit(path, framed=True)
    assert voxel == 250.0 and np.allclose(got, frame, atol=1e-12) and ver.dtype == np.float32
    back = vdb.read_sparse(path)
    order = np.lexsort(np.rint(back.world_to_index(centres)).T)
    steps = back.world_to_index(centres)
    np.testing.assert_allclose(steps, np.rint(steps), atol=1e-6)  # on the frame's lattice
    np.testing.assert_allclose(back.sample(centres[order]), ver[order], rtol=1e-6)
    assert centres.shape[0] == index.shape[0] == back.active_voxel_count()
    cubic = SparseGrids(100.0, deposit="nearest")
    cubic.add(np.array([[0.0, 1e4, 1e5]]), np.ones((1, 3)))
    assert vdb.read_lit(vdb.write_grids(tmp_path / "cubic.vdb", cubic, {}), framed=True)[3] is None


def _raw_file(path, grids):
    """A .vdb written by openvdb itself: ``grids`` is [(name, 4x4 transform rows, {ijk: value}, metadata)]."""
    ovdb = vdb.find_openvdb()
    out = []
    for name, rows, voxels, meta in grids:
        g = ovdb.FloatGrid(0.0)
        g.name = name
        g.transform = ovdb.createLinearTransform([[float(v) for v in row] for row in rows])
        acc = g.getAccessor()
        for ijk, value in voxels.items():
            acc.setValueOn(ijk, value)
        for k, v in meta.items():
            g[k] = v
        out.append(g)
    ovdb.write(str(path), grids=out)
    return path


def _scale(edge, shift=(0.0, 0.0, 0.0)):
    return [[edge, 0, 0, 0], [0, edge, 0, 0], [0, 0, edge, 0], [*shift, 1.0]]


def test_read_lit_places_voxels_by_the_files_transform_and_keeps_light_only(tmp_path):
    # a shifted transform (not what write_grids writes): the voxels are read where the file puts them
    shift = (1000.0, -500.0, 2.5e4)
    lit = {(1, 2, 3): 5.0, (4, 0, -1): -2.0}  # a negative value is no light
    path = _raw_file(
        tmp_path / "shifted.vdb",
        [
            ("emission_4278", _scale(200.0, shift), lit, {}),
            ("emission_5577", _scale(200.0, shift), {(1, 2, 3): -1.0, (4, 0, -1): 3.0}, {}),
            ("emission_6300", _scale(200.0, shift), {(7, 7, 7): -4.0}, {}),
        ],
    )
    voxel, centres, ver = vdb.read_lit(path)
    assert voxel == 200.0
    ijk = np.array([[1, 2, 3], [4, 0, -1]])
    order = np.argsort(centres[:, 0])
    np.testing.assert_array_equal(centres[order], ijk * 200.0 + shift)
    np.testing.assert_array_equal(ver[order], [[5.0, 0.0, 0.0], [0.0, 3.0, 0.0]])


def _skewed(by):
    """100 m cubes whose x axis leans ``by`` metres along y per voxel."""
    return [[100.0, by, 0, 0], [0, 100.0, 0, 0], [0, 0, 100.0, 0], [0, 0, 0, 1.0]]


@pytest.mark.parametrize(
    "case, match",
    [
        (
            "one grid",
            "has no grid emission_5577, emission_6300; an aurora bake holds emission_4278, emission_5577, emission_6300",
        ),
        ("first grid scaled", "do not share one transform"),
        ("second grid scaled", "do not share one transform"),
        ("skewed by 5 nm", "do not share one transform"),
        ("frame off by 1e-6", "disagrees with the grids' transform"),
        ("boxes", r"voxels are not cubes \(100 x 100 x 400 m\)"),
        ("frame text", r"grid_frame metadata 'a,b' is not 'voxel,F00,...,F22'"),
        ("frame of 9", r"is not 'voxel,F00"),
        ("frame elsewhere", "disagrees with the grids' transform"),
    ],
)
def test_files_that_are_not_aurora_bakes_are_refused_by_the_readers(tmp_path, case, match):
    one = {(0, 0, 0): 1.0}
    box = [[100.0, 0, 0, 0], [0, 100.0, 0, 0], [0, 0, 400.0, 0], [0, 0, 0, 1.0]]
    frame = {"grid_frame": ",".join(["100.0", "1.0", "0.0", "0.0", "0.0", "1.0", "0.0", "0.0", "0.0", "4.0"])}
    grids = {
        "one grid": [(n, _scale(100.0), one, {}) for n in GRID_NAMES[:1]],
        # one grid's edge 1e-6 longer (0.1 mm): the transforms are compared to 1e-9
        "first grid scaled": [(n, _scale(100.0001 if n == GRID_NAMES[0] else 100.0), one, {}) for n in GRID_NAMES],
        "second grid scaled": [(n, _scale(100.0001 if n == GRID_NAMES[1] else 100.0), one, {}) for n in GRID_NAMES],
        "skewed by 5 nm": [(n, _skewed(5e-9) if n == GRID_NAMES[0] else _scale(100.0), one, {}) for n in GRID_NAMES],
        "frame off by 1e-6": [
            (n, [[100.0, 0, 0, 0], [0, 100.0, 0, 0], [0, 0, 400.0004, 0], [0, 0, 0, 1.0]], one, frame)
            for n in GRID_NAMES
        ],
        "boxes": [(n, box, one, {}) for n in GRID_NAMES],
        "frame text": [(n, box, one, {"grid_frame": "a,b"}) for n in GRID_NAMES],
        "frame of 9": [(n, box, one, {"grid_frame": ",".join(["1.0"] * 9)}) for n in GRID_NAMES],
        "frame elsewhere": [(n, _scale(100.0), one, frame) for n in GRID_NAMES],
    }[case]
    path = _raw_file(tmp_path / "other.vdb", grids)
    for read in (vdb.read_lit, vdb.read_sparse):
        with pytest.raises(ValueError, match=match):
            read(path)


def test_field_aligned_files_are_read_by_their_frame_within_rounding(tmp_path):
    one = {(0, 0, 0): 1.0, (2, -1, 3): 2.0}
    frame = {"grid_frame": ",".join(["100.0", "1.0", "0.0", "0.0", "0.0", "1.0", "0.0", "0.0", "0.0", "4.0"])}
    # a box 100 x 100 x 400 m, shifted by whole voxels (a transform write_grids never writes), and
    # one with a 50 nm lean: both within the check's rounding (1e-9 of the voxel)
    shifted = [[100.0, 0, 0, 0], [0, 100.0, 0, 0], [0, 0, 400.0, 0], [300.0, -200.0, 800.0, 1.0]]
    leaning = [[100.0, 5e-8, 0, 0], [0, 100.0, 0, 0], [0, 0, 400.0, 0], [0, 0, 0, 1.0]]
    for rows, offset in ((shifted, (3, -2, 2)), (leaning, (0, 0, 0))):
        back = vdb.read_sparse(_raw_file(tmp_path / "framed.vdb", [(n, rows, one, frame) for n in GRID_NAMES]))
        assert back.has_frame and back.voxel_size_m == 100.0 and back.deposit == "nearest"
        np.testing.assert_array_equal(back.frame, np.diag([1.0, 1.0, 4.0]))
        assert back.active_voxel_count() == 2
        for ijk, value in one.items():
            index = np.array(ijk) + offset
            np.testing.assert_allclose(back.dense(index, (1, 1, 1))[:, 0, 0, 0], [value] * 3, rtol=1e-12)


def test_readers_name_a_missing_or_unreadable_file(tmp_path):
    for read in (vdb.read_lit, vdb.read_sparse):
        with pytest.raises(FileNotFoundError, match="VDB file not found: .*nope.vdb"):
            read(tmp_path / "nope.vdb")
        (tmp_path / "bad.vdb").write_bytes(b"nope")
        with pytest.raises(ValueError, match="bad.vdb' is not a readable OpenVDB file"):
            read(tmp_path / "bad.vdb")


# -- finding openvdb inside the bpy wheel ----------------------------------------------------------


def test_find_openvdb_finds_the_module_inside_the_bpy_wheel(monkeypatch):
    module = vdb.find_openvdb()
    site = os.path.dirname(module.__file__)  # <bpy>/<X.Y>/python/lib/python3.*/site-packages
    assert os.path.basename(os.path.dirname(os.path.dirname(os.path.dirname(site)))) == "python"
    monkeypatch.delitem(sys.modules, "openvdb")  # as in a fresh process: not imported, not on the path
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p != site])
    found = vdb.find_openvdb()
    assert found.FloatGrid is module.FloatGrid and sys.path[-1] == site and sys.path.count(site) == 1


def _no_bpy(monkeypatch, path):
    """This process as one where openvdb is not importable and ``bpy`` is whatever ``path`` holds."""
    monkeypatch.delitem(sys.modules, "openvdb")
    monkeypatch.delitem(sys.modules, "bpy", raising=False)
    monkeypatch.setattr(sys, "path", [str(path)])


def test_find_openvdb_says_where_it_looked(tmp_path, monkeypatch):
    vdb.find_openvdb()
    _no_bpy(monkeypatch, tmp_path)
    with pytest.raises(
        ImportError,
        match=r"^the openvdb Python module is not available: install Blender's bpy wheel \(it bundles openvdb\) .*\(no bpy module found\)$",
    ):
        vdb.find_openvdb()
    # a bpy package (a wheel's layout) whose site-packages has no openvdb
    (tmp_path / "bpy" / "5.3" / "python" / "lib" / "python3.13" / "site-packages").mkdir(parents=True)
    (tmp_path / "bpy" / "__init__.py").write_text("")
    looked = re.escape(f"(looked in {tmp_path / 'bpy'}/<X.Y>/python/lib/python3.*/site-packages)")
    with pytest.raises(ImportError, match=looked):
        vdb.find_openvdb()
    assert sys.path == [str(tmp_path)]  # nothing added
    # a bpy namespace package over two folders: both are looked in
    (tmp_path / "bpy" / "__init__.py").unlink()
    (tmp_path / "more" / "bpy").mkdir(parents=True)
    monkeypatch.setattr(sys, "path", [str(tmp_path), str(tmp_path / "more")])
    both = re.escape(f"(looked in {tmp_path / 'bpy'}, {tmp_path / 'more' / 'bpy'}/<X.Y>/")
    with pytest.raises(ImportError, match=both):
        vdb.find_openvdb()
    monkeypatch.setattr(sys, "path", [str(tmp_path)])
    # a bpy module that is one file: its folder is where the versions would be
    shutil.rmtree(tmp_path / "bpy")
    (tmp_path / "bpy.py").write_text("")
    with pytest.raises(ImportError, match=re.escape(f"(looked in {tmp_path}/<X.Y>/")):
        vdb.find_openvdb()


# -- checking files without trusting them: inspect_file, validate_bake -----------------------------


def _layout(data: bytes) -> tuple[dict, list[dict]]:
    """Byte offsets of a .vdb's header fields, walked with struct from OpenVDB's file layout
    (format 222+: magic, version, library version, offsets flag, UUID, file metadata, grids)."""

    def skip_strings(p, n):
        for _ in range(n):
            p += 4 + struct.unpack_from("<I", data, p)[0]
        return p

    head = {"version": 8, "offsets_flag": 20, "file_meta_count": 57}
    p = skip_strings(61, 3 * struct.unpack_from("<I", data, 57)[0])
    head["n_grids"] = p
    grids, p = [], p + 4
    for _ in range(struct.unpack_from("<I", data, head["n_grids"])[0]):
        g = {"name": p}
        p = skip_strings(p, 3)  # name, type, instance parent
        g.update(grid_pos=p, block_pos=p + 8, end=p + 16)
        grid_pos, _, end = struct.unpack_from("<qqq", data, p)
        g["meta_count"] = grid_pos + 4  # after the compression flags
        grids.append(g)
        p = end
    return head, grids


def _patched(tmp_path, data, name, *edits):
    """``data`` with struct edits ``(offset, format, value)`` written to ``tmp_path/name``."""
    buf = bytearray(data)
    for offset, fmt, value in edits:
        struct.pack_into(fmt, buf, offset, value)
    path = tmp_path / name
    path.write_bytes(bytes(buf))
    return path


def test_inspect_file_reads_the_metadata_openvdb_reads(tmp_path):
    meta = {**META, "big": 2**63 - 1, "small": -(2**63), "flag": False, "text": "Grüße"}
    g = _grids()
    path = vdb.write_grids(tmp_path / "i.vdb", g, meta)
    mine, theirs = vdb.inspect_file(path), vdb.read_metadata(path)
    assert list(mine) == list(GRID_NAMES)
    for line, name in enumerate(GRID_NAMES):
        scalars = {k: v for k, v in mine[name].items() if v is not None and not k.startswith("file_")}
        assert scalars == {k: theirs[name][k] for k in scalars} and set(meta) <= set(scalars)
        assert mine[name]["file_voxel_count"] == g.active_voxel_count(line)


def test_decode_meta_exact_bytes():
    decode = vdb._decode_meta
    assert decode(b"int32", bytes.fromhex("feffffff")) == -2
    assert decode(b"int64", bytes.fromhex("feffffffffffffff")) == -2
    assert decode(b"float", bytes.fromhex("0000803e")) == 0.25
    assert decode(b"double", bytes.fromhex("000000000000e03f")) == 0.5
    assert decode(b"bool", b"\x01") is True and decode(b"bool", b"\x00") is False
    assert decode(b"string", "Grüße".encode()) == "Grüße"
    assert decode(b"string", b"a\xffb") == "a\ufffdb"  # not UTF-8: replaced, never an exception
    assert decode(b"int32", b"\x01\x00") is None and decode(b"double", b"\x00" * 4) is None  # wrong size
    assert decode(b"vec3d", b"\x00" * 24) is None  # other types are not needed to judge a bake


def test_inspect_file_names_grids_as_openvdb_does(tmp_path):
    # a name with a space stays whole; OpenVDB writes a repeated name as name\x1eN, read back as name
    path = _raw_file(
        tmp_path / "names.vdb",
        [("my grid", _scale(1.0), {}, {}), ("twice", _scale(1.0), {}, {}), ("twice", _scale(1.0), {}, {"k": 1})],
    )
    assert b"twice\x1e" in path.read_bytes()
    assert list(vdb.inspect_file(path)) == ["my grid", "twice"]
    # a key that is not UTF-8 is read with replacement characters
    data = path.read_bytes()
    pos = data.index(b"\x01\x00\x00\x00k")  # the metadata key "k", its length first
    bad = _patched(tmp_path, data, "bad_key.vdb", (pos + 4, "<B", 0xFF))
    assert "\ufffd" in vdb.inspect_file(bad)["twice"]
    # and so is a grid name
    first = _layout(data)[1][0]["name"]
    bad = _patched(tmp_path, data, "bad_name.vdb", (first + 4, "<B", 0xFF))
    assert list(vdb.inspect_file(bad)) == ["\ufffdy grid", "twice"]


def _refused(path, match):
    with pytest.raises(vdb.BakeFileError, match=re.escape(f"{str(path)!r} is not a complete bake file: {match}")):
        vdb.inspect_file(path)


def test_inspect_file_refuses_damaged_headers_saying_what_is_wrong(tmp_path):
    data = open(vdb.write_grids(tmp_path / "good.vdb", _grids(), META), "rb").read()
    size = len(data)
    head, grids = _layout(data)
    first = grids[0]
    gp = struct.unpack_from("<q", data, first["grid_pos"])[0]

    def refused(match, *edits):
        _refused(_patched(tmp_path, data, "bad.vdb", *edits), match)

    refused("it does not start with the OpenVDB magic number", (0, "<Q", 0x56444221))
    refused("OpenVDB file version 221 is not one this add-on writes (222 or later)", (8, "<I", 221))
    refused("OpenVDB file version 1000 is not one", (8, "<I", 1000))
    for version in (222, 999):  # the versions it accepts (the layout is the same)
        assert list(vdb.inspect_file(_patched(tmp_path, data, f"v{version}.vdb", (8, "<I", version)))) == list(
            GRID_NAMES
        )
    refused("it has no grid offsets (not written by this add-on)", (head["offsets_flag"], "<B", 0))
    refused("a header claims 4097 metadata entries (garbage)", (head["file_meta_count"], "<I", 4097))
    refused("a header claims 4097 metadata entries (garbage)", (first["meta_count"], "<I", 4097))
    refused("it claims 4097 grids (garbage)", (head["n_grids"], "<I", 4097))
    refused("a header string claims 1048577 bytes (garbage)", (first["name"], "<I", (1 << 20) + 1))
    refused(f"it ends at byte {size}, inside a header that needs 1048576 more bytes", (first["name"], "<I", 1 << 20))
    refused("grid 'emission_4278' has offsets out of order (garbage)", (first["block_pos"], "<q", gp - 1))
    # signed offsets: -1 lies before the start (not at 2^64 - 1, past the end)
    refused(
        "grid 'emission_4278' has offsets out of order",
        *[(first[f], "<q", -1) for f in ("grid_pos", "block_pos", "end")],
    )
    refused(
        f"a grid points to byte {size + 1}, past the end of the file at {size} (truncated?)",
        (first["end"], "<q", size + 1),
    )
    # the limits themselves are not refused as garbage (4096 entries or grids: read on as far as the
    # file goes), nor a block offset equal to its grid's (a 1 MiB string is read on too: above)
    for offset in (head["file_meta_count"], head["n_grids"]):
        with pytest.raises(vdb.BakeFileError) as error:
            vdb.inspect_file(_patched(tmp_path, data, "limit.vdb", (offset, "<I", 4096)))
        assert "4096" not in str(error.value)  # read as far as the file goes, not refused as garbage
    assert list(vdb.inspect_file(_patched(tmp_path, data, "same.vdb", (first["block_pos"], "<q", gp)))) == list(
        GRID_NAMES
    )
    # cut short or with bytes after the last grid
    (tmp_path / "short.vdb").write_bytes(data[:12])
    _refused(tmp_path / "short.vdb", "it ends at byte 12, inside a header that needs 8 more bytes (truncated?)")
    (tmp_path / "long.vdb").write_bytes(data + b"\0" * 5)
    _refused(tmp_path / "long.vdb", f"its last grid ends at byte {size} but the file has {size + 5} bytes")


def test_inspect_file_refuses_what_is_not_a_file(tmp_path):
    with pytest.raises(vdb.BakeFileError, match=re.escape(f"{str(tmp_path)!r} is not a regular file")):
        vdb.inspect_file(tmp_path)
    missing = tmp_path / "gone.vdb"
    with pytest.raises(vdb.BakeFileError, match=re.escape(f"{str(missing)!r} cannot be read (No such file")):
        vdb.inspect_file(missing)
    with pytest.raises(vdb.BakeFileError, match=re.escape(f"{str(missing)!r} cannot be read (No such file")):
        vdb.validate_bake(missing, size=10)


def test_validate_bake_names_the_check_that_failed(tmp_path):
    g = _grids()
    path = Path(vdb.write_grids(tmp_path / "b.vdb", g, META))
    size = path.stat().st_size
    counts = {name: g.active_voxel_count(line) for line, name in enumerate(GRID_NAMES)}
    assert set(vdb.validate_bake(path, parameter_hash="0123abcd", size=size, voxel_counts=counts)) == set(GRID_NAMES)
    assert vdb.validate_bake(path, voxel_counts={"emission_5577": counts["emission_5577"]})  # only those named

    def refused(match, **checks):
        with pytest.raises(vdb.BakeFileError, match=re.escape(f"{path!r}{match}")):
            vdb.validate_bake(path, **checks)

    path = str(path)  # as the messages show it

    refused(f" has {size} bytes; it was written with {size + 1}", size=size + 1)
    refused(": grid emission_4278 was baked from other parameters", parameter_hash="0123abce")
    refused(": grid emission_5577 holds 2 voxels; 3 were written", voxel_counts={**counts, "emission_5577": 3})
    ovdb = vdb.find_openvdb()
    grids, meta = ovdb.readAll(path)
    for keep, lacks in ((grids[:2], "the grid emission_6300"), (grids[1:2], "the grids emission_4278, emission_6300")):
        ovdb.write(path, grids=keep, metadata=meta)
        refused(f" lacks {lacks}")
    # a header without its voxel count (the key renamed in place)
    data = open(vdb.write_grids(path, g, META), "rb").read()
    Path(path).write_bytes(data.replace(b"file_voxel_count", b"file_voxel_c0unt"))
    refused(": grid emission_4278 has no voxel count in its header")


def test_remove_stale_temporaries_removes_only_dead_writes(tmp_path):
    folder = tmp_path / "cache [1]"  # glob's special characters in the folder name are literal
    folder.mkdir()
    now = time.time()
    ages = {
        f"{vdb.TEMP_PREFIX}dead.vdb": 1000.0,
        ".tmp-old.vdb": 1000.0,  # an earlier version's name
        f"{vdb.TEMP_PREFIX}live.vdb": 10.0,  # still being written
        "aurora_x.vdb": 1e6,  # a bake
        f"{vdb.TEMP_PREFIX}note.txt": 1e6,  # not a temporary this module makes
    }
    for name, age in ages.items():
        (folder / name).write_bytes(b"x")
        os.utime(folder / name, (now - age, now - age))
    (tmp_path / f"{vdb.TEMP_PREFIX}outside.vdb").write_bytes(b"x")
    os.utime(tmp_path / f"{vdb.TEMP_PREFIX}outside.vdb", (now - 1000.0, now - 1000.0))
    removed = vdb.remove_stale_temporaries(folder, older_than_s=900.0)
    assert sorted(removed) == sorted(str(folder / n) for n in (f"{vdb.TEMP_PREFIX}dead.vdb", ".tmp-old.vdb"))
    assert sorted(os.listdir(folder)) == sorted(set(ages) - {f"{vdb.TEMP_PREFIX}dead.vdb", ".tmp-old.vdb"})
    assert (tmp_path / f"{vdb.TEMP_PREFIX}outside.vdb").exists()
    assert vdb.remove_stale_temporaries(folder, older_than_s=5.0) == [str(folder / f"{vdb.TEMP_PREFIX}live.vdb")]


# -- writing: metadata values, the temporary file, lossless pruning, the tolerance cut -------------


def test_metadata_values_are_written_as_their_own_type_within_64_bits(tmp_path):
    values = {
        "yes": np.bool_(True),
        "no": False,
        "top": 2**63 - 1,
        "bottom": np.int64(-(2**63)),
        "half": np.float32(0.5),
        "text": "x",
    }
    path = vdb.write_grids(tmp_path / "m.vdb", _grids(), values)
    meta = vdb.read_metadata(path)["emission_6300"]
    assert {k: (meta[k], type(meta[k])) for k in values} == {
        "yes": (True, bool),
        "no": (False, bool),
        "top": (2**63 - 1, int),
        "bottom": (-(2**63), int),
        "half": (0.5, float),
        "text": ("x", str),
    }
    for big in (2**63, -(2**63) - 1):
        with pytest.raises(ValueError, match=re.escape(f"metadata 'n' = {big} does not fit a 64-bit integer")):
            vdb.write_grids(tmp_path / "m.vdb", _grids(), {"n": big})
    with pytest.raises(ValueError, match=re.escape("metadata 'params' has type dict: only str, int, float and bool")):
        vdb.write_grids(tmp_path / "m.vdb", _grids(), {"params": {"a": 1}})
    with pytest.raises(ValueError, match=re.escape("metadata key 'class' is reserved by OpenVDB")):
        vdb.write_grids(tmp_path / "m.vdb", _grids(), {"class": "x"})


def test_write_goes_through_a_named_temporary_beside_the_file(tmp_path, monkeypatch):
    ovdb = vdb.find_openvdb()
    real_write, written = ovdb.write, []

    def recording_write(name, **kwargs):
        written.append((name, sorted(os.listdir(tmp_path))))
        real_write(name, **kwargs)

    monkeypatch.setattr(ovdb, "write", recording_write)
    path = vdb.write_grids(tmp_path / "a.vdb", _grids(), META)
    monkeypatch.undo()
    (tmp,) = [name for name, _ in written]
    assert os.path.dirname(tmp) == str(tmp_path)  # same folder: the rename is atomic
    assert os.path.basename(tmp).startswith(vdb.TEMP_PREFIX) and tmp.endswith(".vdb")
    assert written[0][1] == [os.path.basename(tmp)]  # the temporary exists (mkstemp) before the write
    assert sorted(os.listdir(tmp_path)) == ["a.vdb"]
    assert ovdb.readAll(path)[1] == {"creator": "aurora_borealis"}  # file-level metadata


def test_a_write_that_loses_voxels_keeps_the_previous_file(tmp_path, monkeypatch):
    """A stream that drops data yet ends in a well-formed table (voxel counts short) is a failed write."""
    path = tmp_path / "keep.vdb"
    vdb.write_grids(path, _grids(), META)
    before = path.read_bytes()
    ovdb = vdb.find_openvdb()
    real_write = ovdb.write

    def lossy_write(name, grids, metadata):
        grids[1].clear()  # one grid's voxels lost on the way
        real_write(name, grids=grids, metadata=metadata)

    monkeypatch.setattr(ovdb, "write", lossy_write)
    with pytest.raises(
        OSError,
        match=r"writing .*keep.vdb failed, the disk is full .*grid emission_5577 holds 0 voxels; 2 were written\); the previous file is kept",
    ):
        vdb.write_grids(path, _grids(), META)
    monkeypatch.undo()
    assert path.read_bytes() == before and sorted(os.listdir(tmp_path)) == ["keep.vdb"]


def test_lossless_pruning_keeps_every_value_and_a_uniform_block_becomes_a_tile(tmp_path):
    g = SparseGrids(100.0, deposit="nearest")
    ijk = np.stack(np.meshgrid(*[np.arange(8)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)  # block (0, 0, 0)
    distinct = 1.0 + 1e-3 * np.arange(512)  # VER values a tolerance of 1 would merge
    ph = np.zeros((1024, 3))
    ph[:512, 0] = distinct * g.voxel_volume_cm3
    ph[512:, 1] = 2.0 * g.voxel_volume_cm3  # block (8, 0, 0) uniform in line 1
    g.add(np.concatenate([ijk, ijk + [8, 0, 0]]) * 100.0, ph)
    path = vdb.write_grids(tmp_path / "block.vdb", g, {})
    r = vdb.read_grids(path)
    np.testing.assert_allclose(r["emission_4278"]["array"].reshape(-1), distinct, rtol=1.2e-7, atol=0)
    assert r["emission_4278"]["array"].dtype == np.float32 and r["emission_4278"]["array"].shape == (8, 8, 8)
    ovdb = vdb.find_openvdb()
    green = ovdb.readAll(path)[0][1]
    tiles = [(it.value, it.count) for it in green.citerOnValues() if it.count > 1]
    assert tiles == [(2.0, 512)]  # pruned to one tile of 512 voxels
    sparse = vdb.read_grids(path, dense=False)["emission_5577"]
    assert sparse["sum"] == 1024.0 and sparse["active_voxels"] == 512  # a tile's sum is value x count


def test_voxels_at_the_tolerance_are_kept(tmp_path):
    ver = np.array([1.0, 2.0, 3.0])  # exact in float32
    g = SparseGrids(100.0, deposit="nearest")
    g.add(
        np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 0.0, 0.0]]), np.outer(ver, [1, 1, 1]) * g.voxel_volume_cm3
    )
    r = vdb.read_grids(vdb.write_grids(tmp_path / "cut.vdb", g, {}, tolerances=[2.0, 0.0, 3.5]))
    blue = r["emission_4278"]  # below 2 dropped, 2 kept
    assert blue["array"].reshape(-1).tolist() == [2.0, 3.0] and blue["index_min"].tolist() == [1, 0, 0]
    assert r["emission_4278"]["active_voxels"] == 2 and r["emission_5577"]["active_voxels"] == 3
    assert r["emission_6300"]["active_voxels"] == 0


def test_read_grids_of_an_empty_grid(tmp_path):
    info = vdb.read_grids(vdb.write_grids(tmp_path / "e.vdb", SparseGrids(10.0), {}))["emission_5577"]
    assert info["array"].shape == (0, 0, 0) and info["array"].dtype == np.float32
    assert info["index_min"].tolist() == [0, 0, 0] and info["index_min"].dtype == np.int64
    assert info["sum"] == 0.0 and info["bbox"] is None and info["voxel_size_m"].dtype == np.float64
    assert vdb.read_grids(tmp_path / "e.vdb", dense=False)["emission_5577"]["sum"] == 0.0


def _line_of(values_per_line, edge=100.0, dtype=np.float32):
    """SparseGrids whose line l holds VER ``values_per_line[l]`` in voxels along x (nearest)."""
    g = SparseGrids(edge, deposit="nearest", dtype=dtype)
    for line, values in enumerate(values_per_line):
        values = np.asarray(values, dtype=np.float64)
        ph = np.zeros((values.size, 3))
        ph[:, line] = values * g.voxel_volume_cm3
        g.add(
            np.stack([np.arange(values.size) * edge, np.full(values.size, line * edge), np.zeros(values.size)], 1), ph
        )
    return g


@pytest.mark.parametrize(
    "values, fraction, dropped",
    [
        ([1, 2, 3, 4, 10], 0.10, [1]),  # 1/20 of the light; with 2 it would be 3/20
        ([1, 2, 3, 4, 10], 0.15, [1, 2]),  # exactly the fraction: allowed
        ([1, 2, 3, 4, 10], 0.01, []),  # less than the faintest voxel: nothing (threshold 0)
        ([1, 1, 1, 5], 0.2, []),  # a 1 fits, but its ties would not: all three stay
        ([1, 1, 1, 5], 0.4, [1, 1, 1]),
    ],
)
def test_prune_thresholds_exact_cases(values, fraction, dropped):
    g = _line_of([[], values, []])  # lines 0 and 2 without light, line 1 after an empty line
    thresholds, lost = vdb.prune_thresholds(g, fraction)
    assert lost.tolist() == [0.0, sum(dropped) / sum(values), 0.0]
    assert thresholds[0] == thresholds[2] == 0.0
    if dropped:  # the smallest float32 above the largest dropped value: it drops exactly those
        assert thresholds[1] == float(np.nextafter(np.float32(max(dropped)), np.float32(np.inf)))
    else:
        assert thresholds[1] == 0.0


def test_prune_thresholds_judge_the_float32_values_the_file_holds():
    # 1 and 1 + 1e-9 are one float32 value: kept or dropped together, never split by a float64 cut
    # (grids that hold float64 keep them apart until they are written)
    thresholds, lost = vdb.prune_thresholds(_line_of([[1.0, 1.0 + 1e-9, 10.0]], dtype=np.float64), 0.1)
    assert thresholds[0] == 0.0 and lost[0] == 0.0
    # adjacent float32 values: the threshold is the kept one itself, and it is kept (not lost)
    up = float(np.nextafter(np.float32(1.0), np.float32(2.0)))
    thresholds, lost = vdb.prune_thresholds(_line_of([[1.0, up, 100.0]]), 0.015)
    assert thresholds[0] == up and lost[0] == 1.0 / (1.0 + up + 100.0)
    # the share is of the total summed in float64: 2^24 + 3 is not a float32
    thresholds, lost = vdb.prune_thresholds(_line_of([[1.0, 1.0, 1.0, 2.0**24]]), 0.5)
    assert lost[0] == 3.0 / (2.0**24 + 3.0)


def test_runs_of_blocks_land_where_the_blocks_are(tmp_path):
    """Blocks stacked along z go in as one copy (and more than a run's 64 blocks in several): blocks
    next to each other in x or y, or with a gap in z, or lit in one line only, each land in place."""
    g = SparseGrids(100.0, deposit="nearest")
    rng = np.random.default_rng(9)
    blocks = [(0, 0, z) for z in range(70)] + [(1, 0, 0), (1, 0, 2), (0, 1, 1), (2, 2, 5), (2, 2, 6), (-1, 0, 3)]
    for n, block in enumerate(blocks):
        ijk = np.array(block) * 8 + rng.integers(0, 8, (12, 3))
        ph = rng.uniform(0.5, 1.5, (12, 3)) * g.voxel_volume_cm3
        ph[:, n % 3] = 0.0  # each block dark in one line
        g.add(ijk * 100.0, ph)
    r = vdb.read_grids(vdb.write_grids(tmp_path / "runs.vdb", g, {}))
    for line, name in enumerate(GRID_NAMES):
        info = r[name]
        assert info["active_voxels"] == g.active_voxel_count(line)
        expected = g.dense(info["index_min"], info["array"].shape)[line]
        np.testing.assert_allclose(info["array"], expected, rtol=1.2e-7, atol=0)


def test_read_grids_sums_in_float64(tmp_path):
    # 2^24 and 2999 ones: a float32 sum drops some of the ones (2^24 + 1 rounds to 2^24)
    g = SparseGrids(100.0, deposit="nearest")
    n = np.arange(3000)
    ver = np.ones(3000)
    ver[0] = 2.0**24
    g.add(np.stack([n % 50, n // 50, 0 * n], axis=1) * 100.0, np.outer(ver, [1, 1, 1]) * g.voxel_volume_cm3)
    path = vdb.write_grids(tmp_path / "sum.vdb", g, {})
    assert vdb.read_grids(path)["emission_4278"]["sum"] == 2.0**24 + 2999
    assert vdb.read_grids(path, dense=False)["emission_4278"]["sum"] == 2.0**24 + 2999


def test_voxel_edges_that_are_not_whole_metres_read_back(tmp_path):
    g = SparseGrids(12.345, deposit="nearest")
    g.add(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 5.0, 3.0]]) * 12.345, np.ones((3, 3)))
    path = vdb.write_grids(tmp_path / "edge.vdb", g, {})
    assert vdb.read_lit(path)[0] == 12.345 and vdb.read_sparse(path).voxel_size_m == 12.345


def test_only_blocks_stacked_along_z_share_a_copy(tmp_path):
    """Pairs of blocks next to each other in key order (x, y, z) that are not one above the other:
    each would land in the wrong place if it were copied as the continuation of the one before."""
    g = SparseGrids(100.0, deposit="nearest")
    traps = [
        (-5, 9, 0),  # the first block (its y is 9)
        (10, 0, 0),
        (11, 0, 1),  # x differs, z one block up
        (20, 20, 0),
        (21, 20, 1),  # x differs; the new y equals the old x
        (30, 31, 0),
        (31, 31, 1),  # x differs; the new x equals the old y
        (40, 3, 2),
        (40, 5, 3),  # y differs; the new z equals the old y
        (50, 2, 1),
        (50, 9, 2),  # y differs; the new y equals the first block's
        (60, 1, 4),
        (60, 4, 5),  # y differs; the new y equals the old z
    ]
    ijk = np.array(traps) * 8 + [1, 2, 3]  # one voxel per block
    values = np.arange(1.0, len(traps) + 1.0)
    g.add(ijk * 100.0, np.outer(values, [1.0, 0.0, 0.0]) * g.voxel_volume_cm3)
    voxel, centres, ver = vdb.read_lit(vdb.write_grids(tmp_path / "traps.vdb", g, {}))
    _assert_lit(centres, ver, 100.0, ijk, np.outer(values, [1.0, 0.0, 0.0]))


def _sorted_prune(ver: np.ndarray, fraction: float) -> tuple[float, float]:
    """The prune by its definition, the plain way: sort every value, a float64 running sum."""
    v = np.sort(ver[ver > 0])
    cumulative = np.cumsum(v, dtype=np.float64)
    cut = int(np.searchsorted(cumulative, fraction * cumulative[-1], side="right"))
    dropped = v[:cut][v[:cut] < v[cut]]
    if not dropped.size:
        return 0.0, 0.0
    threshold = float(np.nextafter(np.float32(dropped[-1]), np.float32(np.inf)))
    return threshold, float(v[v < threshold].sum(dtype=np.float64) / cumulative[-1])


@pytest.mark.parametrize("blocks_at_a_time", [2, 1 << 13])
@pytest.mark.parametrize("fraction", [1e-3, 0.05, 0.5])
def test_prune_thresholds_read_a_few_blocks_at_a_time_and_cut_where_sorting_all_would(
    blocks_at_a_time, fraction, monkeypatch
):
    monkeypatch.setattr(vdb, "_VALUE_BLOCKS", blocks_at_a_time)
    g = SparseGrids(100.0, deposit="nearest")
    rng = np.random.default_rng(4)
    pts = rng.uniform(-4e3, 4e3, (6000, 3)) + [0.0, 0.0, 150e3]
    ph = (rng.pareto(1.2, (6000, 3)) + 1e-3) * 1e12
    ph[:2000, 0] = 0.0  # a line with fewer blocks
    ph[::5, 1] = ph[0, 1]  # many ties in one line
    g.add(pts, ph)
    thresholds, lost = vdb.prune_thresholds(g, fraction)
    for line in range(3):
        ver = np.asarray(g.pool.reshape(-1, 512)[g.line_slots(line)] * (1.0 / g.voxel_volume_cm3), dtype=np.float32)
        want_threshold, want_lost = _sorted_prune(ver.reshape(-1), fraction)
        assert thresholds[line] == want_threshold and thresholds[line] > 0.0
        assert lost[line] == pytest.approx(want_lost, rel=1e-12) and lost[line] <= fraction


def test_consuming_write_gives_the_same_grids_and_empties_them(tmp_path, monkeypatch):
    """write_grids(consume=True) (the bake's: the pool shrinks as OpenVDB's grids grow) writes the
    voxels the plain write does, pruning cut included, across many drain windows and z-runs, with a
    frame; the plain write leaves the grids as they were, the consuming one leaves them empty."""
    from physics import voxels
    from physics.voxels import field_aligned_frame

    def made():
        g = SparseGrids(250.0, frame=field_aligned_frame(np.array([0.17, -0.14, -0.975]), 4.0))
        rng = np.random.default_rng(13)
        g.add(rng.normal(size=(6000, 3)) * [6e3, 2e3, 30e3] + [0.0, 200e3, 110e3], rng.random((6000, 3)) * 1e18)
        return g

    plain, consumed = made(), made()
    cuts, _ = vdb.prune_thresholds(plain, 0.05)
    assert (cuts > 0).all()
    blocks = plain.n_line_blocks
    monkeypatch.setattr(voxels, "DRAIN_ROWS", 7)  # many windows, z-runs cut at their edges
    a = vdb.read_grids(vdb.write_grids(tmp_path / "a.vdb", plain, META, tolerances=cuts))
    b = vdb.read_grids(vdb.write_grids(tmp_path / "b.vdb", consumed, META, tolerances=cuts, consume=True))
    assert plain.n_line_blocks == blocks and consumed.n_blocks == 0 and consumed.n_line_blocks == 0
    assert consumed.nbytes == 0 and consumed.total_photons().tolist() == [0.0, 0.0, 0.0]
    for name in GRID_NAMES:
        assert a[name]["active_voxels"] == b[name]["active_voxels"] > 0
        np.testing.assert_array_equal(a[name]["index_min"], b[name]["index_min"])
        np.testing.assert_array_equal(a[name]["array"], b[name]["array"])
        assert b[name]["metadata"]["grid_frame"] == a[name]["metadata"]["grid_frame"]


@pytest.mark.parametrize("consume", [False, True])
def test_the_file_holds_exactly_the_voxels_at_or_above_each_lines_cut(tmp_path, consume):
    """Both writes keep every voxel whose float32 VER is >= its line's cut, finite, and no other: a
    float64 grid's value just under a float32 cut rounds up to it and stays; values far below 1
    photon cm^-3 s^-1 stay too (the copy's own tolerance is 0)."""
    g = SparseGrids(100.0, deposit="nearest", dtype=np.float64)
    volume = g.voxel_volume_cm3
    cut = np.float32(3.0e-3)
    just_under = float(cut) * (1.0 - 1e-12)  # below the cut in float64, the cut itself in float32
    ver = np.array([[just_under, 1e-3, 0.5], [2e-3, 0.2, 0.0], [5e-4, 0.0, 7e-3], [0.0, 4e-3, 2.9e-3]])
    ijk = np.array([[0, 0, 1000], [1, 0, 1000], [40, 3, 1200], [2, 9, 900]])
    g.add(ijk * 100.0, ver * volume)
    f32 = ver.astype(np.float32)
    want = [int(np.count_nonzero(f32[:, line] >= cut)) for line in range(3)]
    assert want == [1, 2, 2]
    r = vdb.read_grids(vdb.write_grids(tmp_path / "cut.vdb", g, META, tolerances=[cut] * 3, consume=consume))
    for line, name in enumerate(GRID_NAMES):
        info = r[name]
        assert info["active_voxels"] == want[line]
        values = info["array"][info["array"] != 0]
        assert np.isfinite(info["array"]).all() and sorted(values.tolist()) == sorted(f32[f32[:, line] >= cut, line])
    faint = SparseGrids(100.0, deposit="nearest")
    faint.add(ijk * 100.0, np.full((4, 3), 1e-3 * volume))  # VER 1e-3: kept by a cut of 0
    back = vdb.read_grids(vdb.write_grids(tmp_path / "faint.vdb", faint, META, consume=consume))
    assert all(back[name]["active_voxels"] == 4 for name in GRID_NAMES)
