# SPDX-License-Identifier: GPL-3.0-or-later
"""Animation in Blender: drift keyframes, motion blur, time settings, VDB sequences, animated settings."""

from __future__ import annotations

import importlib
import time
from pathlib import Path

import bpy
import numpy as np
import pytest


def module(addon, name):
    return importlib.import_module(f"{addon.__name__}.{name}")


def small_aurora(tmp_path, **settings):
    """A quick aurora (homogeneous arc at preview quality) in a saved file, so the cache is local."""
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "anim.blend"))
    assert bpy.ops.aurora.add(preset="homogeneous_arc", quality="PREVIEW") == {"FINISHED"}
    obj = bpy.context.active_object
    obj.aurora.quality = "PREVIEW"
    obj.aurora.voxel_size_m = 2000.0  # preview: 8 km voxels
    for name, value in settings.items():
        setattr(obj.aurora, name, value)
    return obj


def test_drift_keyframes_move_the_object_linearly_and_extrapolate(addon, tmp_path):
    obj = small_aurora(tmp_path)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 20
    scene.aurora.time_mode, scene.aurora.interval_s, scene.aurora.shutter_s = "TIME_LAPSE", 10.0, 8.0
    obj.aurora.drift_kms = (2.5, -0.1)
    assert bpy.ops.aurora.keyframe_drift() == {"FINISHED"}
    positions = {}
    for frame in (1, 2, 7, 100):  # 100 is far past the keys: linear extrapolation
        scene.frame_set(frame)
        positions[frame] = np.array(obj.matrix_world.translation[:2])
    step = np.array([2.5e3, -0.1e3]) * 10.0  # m per frame (10 s of aurora per frame)
    for frame, position in positions.items():
        np.testing.assert_allclose(position - positions[1], step * (frame - 1), rtol=1e-3)
    # Cycles blurs the object's motion over the exposure (8 s of a 10 s frame), centred like the bakes.
    assert scene.render.use_motion_blur and scene.render.motion_blur_shutter == pytest.approx(0.8)
    assert scene.render.motion_blur_position == "CENTER"
    # The bake keeps the sheet in its own frame: no baked drift, no second blur.
    assert obj.aurora.drift_keyframed and obj.aurora.to_params().sheets[0].drift_kms == (0.0, 0.0)
    # Real time at 24 fps: 2.5 km/s is 104 m per frame.
    scene.aurora.time_mode, scene.aurora.shutter_s = "REAL_TIME", 1 / 48
    assert bpy.ops.aurora.keyframe_drift() == {"FINISHED"}
    scene.frame_set(2)
    second = np.array(obj.matrix_world.translation[:2])
    scene.frame_set(1)
    np.testing.assert_allclose(second - np.array(obj.matrix_world.translation[:2]), step / 10.0 / 24.0, rtol=1e-3)
    np.testing.assert_allclose(np.array(obj.matrix_world.translation[:2]), positions[1], atol=1e-6)


def test_bad_time_settings_are_clear_messages(addon, tmp_path):
    obj = small_aurora(tmp_path)
    scene = bpy.context.scene
    scene.aurora.time_mode, scene.aurora.shutter_s = "REAL_TIME", 8.0
    animation = module(addon, "aurora_addon.animation")
    with pytest.raises(ValueError, match="Time settings: Shutter = 8 s is longer than one real-time frame"):
        animation.time_model(scene)
    with pytest.raises(ValueError, match="Frame End = 2 is before Frame Start = 5"):
        animation.plan(obj, scene, 5, 2)
    scene.aurora.time_mode, scene.aurora.interval_s = "TIME_LAPSE", 2.0
    with pytest.raises(ValueError, match="longer than Interval"):
        animation.time_model(scene)


def _sum(path: Path) -> float:
    """Sum of every voxel of the three grids in a baked file."""
    from physics import vdb as physics_vdb

    grids = physics_vdb.read_grids(path)
    return float(sum(g["array"].sum(dtype=np.float64) for g in grids.values()))


def test_animation_bake_plays_as_a_volume_sequence_and_resumes(addon, tmp_path):
    obj = small_aurora(tmp_path, curl_speed_kms=5.0, pulse_period_s=30.0)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 3
    scene.aurora.time_mode, scene.aurora.interval_s, scene.aurora.shutter_s = "TIME_LAPSE", 10.0, 1.0
    assert bpy.ops.aurora.bake_animation(workers=1) == {"FINISHED"}
    volume = obj.data
    assert volume.is_sequence and (volume.frame_start, volume.frame_duration, volume.frame_offset) == (1, 3, 0)
    scene_build = module(addon, "aurora_addon.scene_build")
    voxel = obj.aurora.to_params(obj.aurora.quality).grid.voxel_size_m  # preview: 8 km
    assert volume.render.step_size == pytest.approx(scene_build.STEP_VOXEL_EDGES * voxel, rel=1e-5)
    folder = Path(bpy.path.abspath(obj.aurora.sequence_folder))
    files = sorted(p.name for p in folder.iterdir())
    assert files == ["aurora_0001.vdb", "aurora_0002.vdb", "aurora_0003.vdb"]
    assert folder.parent == tmp_path / "aurora_cache"
    sums = {}
    for frame in (1, 3):
        scene.frame_set(frame)
        volume.grids.load()
        assert Path(bpy.path.abspath(volume.grids.frame_filepath)).name == f"aurora_{frame:04d}.vdb"
        assert {g.name for g in volume.grids} >= {"emission_4278", "emission_5577", "emission_6300"}
        sums[frame] = _sum(folder / f"aurora_{frame:04d}.vdb")
    assert sums[1] != sums[3]  # pulsating: frame 3 (20 s) is darker than frame 1 (0 s)
    assert "3 baked" in obj.aurora.sequence_status
    # A farm's second range (4-5) lands beside the first, the mapping shifted by the offset.
    assert bpy.ops.aurora.bake_animation(frame_start=4, frame_end=5, workers=1) == {"FINISHED"}
    assert (volume.frame_start, volume.frame_duration, volume.frame_offset) == (4, 2, 3)
    scene.frame_set(5)
    volume.grids.load()
    assert Path(bpy.path.abspath(volume.grids.frame_filepath)).name == "aurora_0005.vdb"
    # Baking 1-5 again bakes nothing: every frame carries its key.
    assert bpy.ops.aurora.bake_animation(frame_start=1, frame_end=5, workers=1) == {"FINISHED"}
    assert "0 baked, 5 reused" in obj.aurora.sequence_status
    # A still bake (or a live preview) loads one file: the volume stops being a sequence.
    assert bpy.ops.aurora.bake(quality="PREVIEW") == {"FINISHED"}
    assert not volume.is_sequence and "still bake loaded" in obj.aurora.sequence_status


def test_keyframed_flux_is_followed_frame_by_frame(addon, tmp_path):
    obj = small_aurora(tmp_path)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 10
    flux = obj.aurora.energy_flux
    obj.aurora.energy_flux = flux
    obj.keyframe_insert("aurora.energy_flux", frame=1)
    obj.aurora.energy_flux = 2 * flux
    obj.keyframe_insert("aurora.energy_flux", frame=10)
    animation = module(addon, "aurora_addon.animation")
    params = animation.frame_parameters(obj, scene, [1, 4, 10])
    assert scene.frame_current == 1  # restored
    fcurve = next(fc for fc in animation.fcurves(obj) if fc.data_path == "aurora.energy_flux")
    for frame in (1, 4, 10):
        assert params[frame].sheets[0].energy_flux == pytest.approx(fcurve.evaluate(frame), rel=1e-6)
    assert 1.0 < params[4].sheets[0].energy_flux / flux < 2.0
    jobs = animation.plan(obj, scene, 1, 10)
    timeline = module(addon, "physics.timeline")
    timeline.bake_sequence([jobs[0], jobs[9]])
    assert _sum(jobs[9].path) == pytest.approx(2.0 * _sum(jobs[0].path), rel=1e-5)


def test_modal_animation_bake_reports_progress_and_escape_keeps_finished_frames(addon, tmp_path):
    obj = small_aurora(tmp_path, curl_speed_kms=2.0)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 40
    ops = module(addon, "operators.animation")
    animation = module(addon, "aurora_addon.animation")
    reports = []
    # Registered operator classes cannot be instanced: run the methods on a plain object.
    operator = ops.AURORA_OT_bake_animation
    mixins = tuple(base for base in operator.__bases__ if base is not bpy.types.Operator)
    plain = type(
        "Plain",
        mixins,
        {k: v for k, v in vars(operator).items() if not k.startswith("__") and callable(v)},
    )()
    plain.report = lambda kind, message: reports.append((kind, message))
    plain.frame_start, plain.frame_end, plain.quality, plain.workers = 1, 40, "OBJECT", 1
    plain._timer = None
    # No window under -b: drive the modal path by hand (timer ticks, then Esc).
    jobs = animation.plan(obj, scene, 1, 40)
    plain._name, plain._jobs = obj.name, jobs
    plain._job = animation.SequenceJob(jobs, workers=1).start()
    deadline = time.monotonic() + 60.0
    while plain._job.state["done"] < 2 and time.monotonic() < deadline:
        assert plain.modal(bpy.context, type("Event", (), {"type": "TIMER"})()) == {"RUNNING_MODAL"}
        time.sleep(0.05)
    assert plain._job.state["fraction"] > 0.0
    assert plain.modal(bpy.context, type("Event", (), {"type": "ESC"})()) == {"CANCELLED"}
    assert reports[-1][0] == {"WARNING"} and "finished frames are kept" in reports[-1][1]
    assert "bake again to resume" in obj.aurora.sequence_status
    folder = jobs[0].path.parent
    names = sorted(p.name for p in folder.iterdir())
    assert 2 <= len(names) < 40 and all(n.startswith("aurora_") and n.endswith(".vdb") for n in names)


def test_frames_bake_in_parallel_processes_under_bpy_as_in_one(addon, tmp_path, monkeypatch):
    """Bake Animation's frame workers run with the real bpy module's interpreter, and with Blender's
    bundled Python where ``sys.executable`` is the Blender program; every split gives the same files."""
    import os
    import sys

    from physics import vdb

    obj = small_aurora(tmp_path, curl_speed_kms=5.0)
    obj.aurora.voxel_size_m = 8000.0
    scene = bpy.context.scene
    scene.aurora.time_mode, scene.aurora.interval_s, scene.aurora.shutter_s = "TIME_LAPSE", 10.0, 0.0

    def bake(workers):
        assert bpy.ops.aurora.bake_animation(frame_start=1, frame_end=2, workers=workers) == {"FINISHED"}
        assert "2 baked" in obj.aurora.sequence_status
        folder = Path(bpy.path.abspath(obj.aurora.sequence_folder))
        out = {}
        for path in sorted(folder.glob("aurora_*.vdb")):
            out[path.name] = {n: g["array"] for n, g in vdb.read_grids(path).items()}
            path.unlink()
        return out

    results = [bake(2), bake(1)]
    prefix = tmp_path / "5.3" / "python"
    (prefix / "bin").mkdir(parents=True)
    os.symlink(sys.executable, prefix / "bin" / f"python{sys.version_info[0]}.{sys.version_info[1]}")
    monkeypatch.setattr(sys, "executable", str(tmp_path / "blender"))  # as in a build where it is Blender
    monkeypatch.setattr(sys, "prefix", str(prefix))
    results.append(bake(2))
    assert sorted(results[0]) == ["aurora_0001.vdb", "aurora_0002.vdb"]
    for other in results[1:]:
        assert other.keys() == results[0].keys()
        for name, grids in results[0].items():
            for grid, array in grids.items():
                np.testing.assert_array_equal(other[name][grid], array)
    first, second = (results[0][n]["emission_5577"].sum() for n in ("aurora_0001.vdb", "aurora_0002.vdb"))
    assert first != second  # the curls travel: two different frames


def test_a_presets_own_drift_keyframes_the_object_and_leaves_its_still_one_instant(addon, tmp_path):
    """homogeneous_arc drifts 50 m/s equatorward (presets/homogeneous_arc.toml): the N-panel shows
    it, Keyframe Drift moves the object v * dt, and its bakes stay one instant in the sheet's frame."""
    motion = module(addon, "physics.motion")
    obj = small_aurora(tmp_path)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 20
    scene.aurora.time_mode, scene.aurora.interval_s, scene.aurora.shutter_s = "TIME_LAPSE", 10.0, 8.0
    assert tuple(obj.aurora.drift_kms) == pytest.approx((0.0, -0.05))
    assert motion.time_samples(obj.aurora.to_params()) == 1  # 0.4 km in 8 s: under one voxel
    assert bpy.ops.aurora.keyframe_drift() == {"FINISHED"}
    scene.frame_set(1)
    first = np.array(obj.matrix_world.translation[:2])
    scene.frame_set(4)
    np.testing.assert_allclose(np.array(obj.matrix_world.translation[:2]) - first, (0.0, -1500.0), rtol=1e-3)
    params = obj.aurora.to_params()
    assert params.sheets[0].drift_kms == (0.0, 0.0) and motion.time_samples(params) == 1
    assert not motion.is_time_dependent(params)  # drift alone: no sequence to bake
