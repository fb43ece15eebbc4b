# SPDX-License-Identifier: GPL-3.0-or-later
"""Bakes over worker processes (physics.parallel): the same grids bit for bit, prompt cancels."""

import hashlib

import numpy as np
import pytest

from physics import bake as bake_mod
from physics import parallel, vdb
from physics.params import load_preset, with_overrides
from physics.resolve import resolve


def _params(**extra):
    # Small but several tasks (~12): two sheets of a system, a few blocks each, with spread on.
    overrides = {
        "grid.voxel_size_m": 2000.0,
        "sheet.points_km": [[-120.0, 200.0], [120.0, 200.0]],
        "sheet.count": 2,
        "beams.per_point": 2,
    }
    overrides.update(extra)
    return with_overrides(load_preset("homogeneous_arc"), overrides)


def _digest(grids) -> str:
    h = hashlib.sha256()
    for origin, ver in grids.blocks():
        h.update(origin.tobytes())
        h.update(ver.tobytes())
    return h.hexdigest()


@pytest.fixture
def parallel_always(monkeypatch):
    monkeypatch.setattr(parallel, "MIN_PARALLEL_POINTS", 0.0)
    yield
    parallel.shutdown()


def test_one_and_two_workers_and_any_chunk_size_give_the_same_grids(parallel_always):
    params = _params()
    assert len(parallel.make_tasks(resolve(params))) >= 4
    one, info1 = bake_mod.bake_grids(params, workers=1)
    two, info2 = bake_mod.bake_grids(params, workers=2)
    chunked, _ = bake_mod.bake_grids(params, workers=2, chunk_points=1000)
    assert info1["workers"] == 1 and info2["workers"] == 2 and info1["points"] == info2["points"]
    assert _digest(one) == _digest(two) == _digest(chunked)
    assert one.n_points == two.n_points
    # the same blocks per line, in the same pool slots; each line holds only blocks it lit (the
    # diffused red lights more blocks than the blue, which would otherwise pay for the red's)
    np.testing.assert_array_equal(one.slots, two.slots)
    counts = two.line_block_counts()
    assert counts[0] < counts[2] and counts.sum() < 3 * two.n_blocks
    rows = two.pool.reshape(-1, 512)
    assert all(rows[two.line_slots(line)].any(axis=1).all() for line in range(3)) and not rows[0].any()
    np.testing.assert_array_equal(one.input_photons, two.input_photons)
    assert info2["workers_peak_rss_mb"] > 0 or not hasattr(__import__("os"), "getuid")


def test_field_aligned_grids_are_the_same_bit_for_bit_on_one_and_two_workers(parallel_always):
    params = _params(**{"grid.along_field": 4.0, "grid.voxel_size_m": 1000.0})
    one, _ = bake_mod.bake_grids(params, workers=1)
    two, _ = bake_mod.bake_grids(params, workers=2)
    assert one.has_frame and two.has_frame and np.array_equal(one.frame, two.frame)
    assert one.edges_m.tolist() == pytest.approx([1000.0, 1000.0, 4000.0])
    assert _digest(one) == _digest(two)
    np.testing.assert_allclose(one.total_photons(), one.input_photons, rtol=1e-5)


def test_sparse_rays_with_many_nodes_are_the_same_bit_for_bit_on_one_and_two_workers(parallel_always):
    # Rays 1.5 km apart at 400 m voxels take 8 nodes a step (physics.beams.nodes_per_step) and
    # blocks of half the beams; two sheets of two blocks each.
    params = with_overrides(
        load_preset("corona"),
        {"grid.voxel_size_m": 400.0, "sheet.points_km": [[-200.0, -30.0], [200.0, -90.0]], "sheet.count": 2},
    )
    plans = resolve(params).instants[0]
    assert all(sp.nodes >= 8 and sp.beams > sp.block_beams for sp in plans)
    one, info1 = bake_mod.bake_grids(params, workers=1)
    two, info2 = bake_mod.bake_grids(params, workers=2)
    chunked, _ = bake_mod.bake_grids(params, workers=2, chunk_points=5000)
    assert info2["workers"] == 2 and info1["points"] == info2["points"]
    assert _digest(one) == _digest(two) == _digest(chunked)


def test_motion_blur_tasks_cover_every_instant(parallel_always):
    params = _params(**{"sheet.drift_kms": [1.0, 0.0], "grid.shutter_s": 4.0})
    plan = resolve(params)
    tasks = parallel.make_tasks(plan)
    assert len(plan.times) == 2 and {t.instant for t in tasks} == {0, 1}
    assert sum(t.beams for t in tasks) == 2 * plan.n_beams
    one, _ = bake_mod.bake_grids(params, workers=1)
    two, _ = bake_mod.bake_grids(params, workers=2)
    assert _digest(one) == _digest(two)


def test_cancel_during_a_parallel_bake_keeps_the_previous_bake(tmp_path, parallel_always):
    path = tmp_path / "aurora.vdb"
    first = bake_mod.bake(_params(), path, workers=2)
    before = path.read_bytes()
    seen = []

    def progress(fraction, message):
        seen.append(fraction)

    with pytest.raises(bake_mod.BakeCancelled, match="left unchanged"):
        bake_mod.bake(_params(seed=5), path, workers=2, progress=progress, cancel=lambda: len(seen) > 1)
    assert path.read_bytes() == before and max(seen) < 1.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["aurora.vdb"]
    assert not parallel._pool  # the workers in flight were stopped
    again = bake_mod.bake(_params(), tmp_path / "b.vdb", workers=2)  # fresh workers bake again
    assert again["points"] == first["points"]
    assert (
        vdb.read_metadata(tmp_path / "b.vdb")["emission_5577"]["parameter_hash"]
        == vdb.read_metadata(path)["emission_5577"]["parameter_hash"]
    )


def test_memory_guard_refuses_a_parallel_bake_clearly(tmp_path, parallel_always):
    from physics.voxels import GridMemoryError

    with pytest.raises(GridMemoryError, match=r"voxel_size_m = 2000 m needs more than the grids' memory limit"):
        bake_mod.bake(_params(), tmp_path / "a.vdb", workers=2, memory_limit_mb=0.01)
    assert not (tmp_path / "a.vdb").exists()
    with pytest.raises(GridMemoryError, match=r"voxel_size_m = 2000 m needs more .* x 64000 m and growing"):
        bake_mod.bake(_params(**{"grid.along_field": 4.0}), tmp_path / "a.vdb", workers=2, memory_limit_mb=0.01)
    assert not (tmp_path / "a.vdb").exists()


@pytest.mark.parametrize("workers", [1, 2])
def test_a_task_past_the_memory_limit_is_refused_before_its_grids_are_merged(
    tmp_path, parallel_always, monkeypatch, workers
):
    # A task's blocks are a subset of the bake's, so a task grid past the limit is refused where it
    # grows (in the worker), not after it has been built whole and sent back to be merged: an
    # unlimited task grid once reached 5.8 GB in each of two workers under a 2 GB limit.
    from physics.voxels import GridMemoryError, SparseGrids

    merged = []
    for name in ("merge", "merge_blocks"):
        original = getattr(SparseGrids, name)
        monkeypatch.setattr(
            SparseGrids, name, lambda self, *a, _o=original, **k: (merged.append(1), _o(self, *a, **k))[1]
        )
    with pytest.raises(GridMemoryError, match=r"voxel_size_m = 2000 m needs more than the grids' memory limit"):
        bake_mod.bake(_params(), tmp_path / "a.vdb", workers=workers, memory_limit_mb=0.01)
    assert merged == [] and not (tmp_path / "a.vdb").exists()


def test_worker_count_is_checked():
    with pytest.raises(ValueError, match=r"workers = 0 is out of range; valid range \[1, 256\]"):
        bake_mod.bake_grids(_params(), workers=0)


def test_a_view_deposits_only_what_it_sees():
    from physics.camera import View

    params = _params(**{"grid.spread": False})
    full, info_full = bake_mod.bake_grids(params, workers=1)
    # Looking north-east from the observer: the sheet's eastern half, no margin.
    view = View((0.0, 0.0, 2.0), (0.6, 0.8, 0.25), (0.0, 0.0, 1.0), 0.3, 0.3, 0.0)
    part, info_part = bake_mod.bake_grids(params, workers=1, view=view)
    assert 0 < info_part["points"] < info_full["points"] and 0 < part.n_blocks < full.n_blocks
    # Voxels well inside the view hold the same light (the dropped points never reach them);
    # voxels well outside it hold none.
    lo, hi = full.index_bbox()
    box = full.dense(lo, hi - lo + 1)
    box_part = part.dense(lo, hi - lo + 1)
    idx = np.stack(np.meshgrid(*(np.arange(a, b + 1) for a, b in zip(lo, hi)), indexing="ij"), -1).reshape(-1, 3)
    centres = idx * full.voxel_size_m
    shrunk = View(view.origin, view.forward, view.up, 0.25, 0.25, 0.0).contains(centres)
    np.testing.assert_allclose(box_part.reshape(3, -1)[:, shrunk], box.reshape(3, -1)[:, shrunk], rtol=1e-5)
    widened = View(view.origin, view.forward, view.up, 0.36, 0.36, 0.0).contains(centres)
    assert (box_part.reshape(3, -1)[:, ~widened] == 0).all()
    with pytest.raises(ValueError, match="margin_m"):
        View((0, 0, 0), (0, 1, 0), (0, 0, 1), 0.3, 0.3, float("nan"))


def test_workers_start_with_blenders_python_when_sys_executable_is_blender(monkeypatch, tmp_path, parallel_always):
    import os
    import sys

    real = sys.executable
    assert parallel.worker_python() == real  # plain Python and the bpy module: the running interpreter
    # Blender built so that sys.executable is the program itself: its bundled Python is under sys.prefix.
    prefix = tmp_path / "5.3" / "python"
    (prefix / "bin").mkdir(parents=True)
    bundled = prefix / "bin" / f"python{sys.version_info[0]}.{sys.version_info[1]}"
    os.symlink(real, bundled)
    monkeypatch.setattr(sys, "executable", str(tmp_path / "blender"))
    monkeypatch.setattr(sys, "prefix", str(prefix))
    assert parallel.worker_python() == str(bundled)
    parallel.shutdown()  # workers of earlier tests were started with the real path
    params = _params()
    one, _ = bake_mod.bake_grids(params, workers=1)
    two, info = bake_mod.bake_grids(params, workers=2)  # workers started through the bundled path
    assert info["workers"] == 2 and _digest(one) == _digest(two)
    # No Python anywhere: a clear message, naming the way out.
    monkeypatch.setattr(sys, "prefix", str(tmp_path / "nowhere"))
    parallel.shutdown()
    with pytest.raises(RuntimeError, match=r"no Python interpreter to start bake workers with.*workers=1"):
        bake_mod.bake_grids(params, workers=2)
