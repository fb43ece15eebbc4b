# SPDX-License-Identifier: GPL-3.0-or-later
"""Animation glue: the scene's time model, drift keyframes, motion blur, and VDB sequences on volumes.

The physics of motion lives in :mod:`physics.motion` and :mod:`physics.timeline`; this module
reads Blender data (the scene's frame rate and time settings, the aurora's possibly animated
settings frame by frame) and writes it (location keyframes, Cycles motion blur, the volume's
sequence settings). The sequence bake itself runs in :class:`SequenceJob`'s worker thread on
plain values, never touching bpy.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from ..physics import timeline
from . import baking, cache, scene_build

DRIFT_PATH = "location"
"""Data path of the drift keyframes (the object's location, metres per frame from km/s)."""


def time_model(scene) -> timeline.TimeModel:
    """The scene's :class:`physics.timeline.TimeModel`: time mode, interval, the camera's shutter
    as each frame's exposure, the render frame rate, aurora time 0 at the scene's first frame.

    Raises ``ValueError`` naming the setting and its valid range (e.g. a shutter longer than
    the interval).
    """
    settings = scene.aurora
    fps = scene.render.fps / scene.render.fps_base
    mode = "real_time" if settings.time_mode == "REAL_TIME" else "time_lapse"
    try:
        return timeline.TimeModel(
            mode=mode,
            fps=fps,
            interval_s=settings.interval_s,
            exposure_s=settings.shutter_s,
            frame_start=max(0, scene.frame_start),
        )
    except ValueError as error:
        # Name the settings as the user sees them.
        message = str(error).replace("exposure_s", "Shutter").replace("interval_s", "Interval")
        raise ValueError(f"Time settings: {message}") from None


def fcurves(obj) -> list:
    """The object's F-curves (Blender 4.4+ slotted actions; 5.x has no ``Action.fcurves``)."""
    from bpy_extras import anim_utils

    data = obj.animation_data
    if data is None or data.action is None:
        return []
    bag = anim_utils.action_get_channelbag_for_slot(data.action, data.action_slot)
    return list(bag.fcurves) if bag is not None else []


def keyframe_drift(obj, scene) -> tuple[float, float]:
    """Keyframe the aurora's drift on its location: linear keys, linear extrapolation.

    The drift velocity (``obj.aurora.drift_kms``, km/s east and north) times the aurora seconds
    per frame of the time model gives metres per frame; keys at the scene's first frame (the
    object's current location) and the next frame extrapolate to any frame. The object moves,
    so the bakes keep the sheet in its own frame (``drift_keyframed``) and Cycles' object
    motion blur (measured to blur volumes: ``bench/volume_motion_blur.py``) gives the
    exposure blur, with the shutter of the time model (:func:`configure_motion_blur`).

    Returns the displacement per frame in metres (east, north).
    """
    model = time_model(scene)
    step = [1e3 * v * model.seconds_per_frame for v in obj.aurora.drift_kms]
    first = scene.frame_start
    # The location at the first frame stays where the user put the aurora (re-keying keeps it).
    location = list(obj.location)
    for fc in fcurves(obj):
        if fc.data_path == DRIFT_PATH and fc.array_index in (0, 1):
            location[fc.array_index] = fc.evaluate(first)
            _remove_fcurve(obj, fc)
    for axis in (0, 1):
        obj.location[axis] = location[axis]
        obj.keyframe_insert(DRIFT_PATH, index=axis, frame=first)
        obj.location[axis] = location[axis] + step[axis]
        obj.keyframe_insert(DRIFT_PATH, index=axis, frame=first + 1)
        obj.location[axis] = location[axis]
    for fc in fcurves(obj):
        if fc.data_path == DRIFT_PATH and fc.array_index in (0, 1):
            fc.extrapolation = "LINEAR"
            for key in fc.keyframe_points:
                key.interpolation = "LINEAR"
    obj.aurora.drift_keyframed = True
    configure_motion_blur(scene)
    return step[0], step[1]


def _remove_fcurve(obj, fc) -> None:
    from bpy_extras import anim_utils

    data = obj.animation_data
    bag = anim_utils.action_get_channelbag_for_slot(data.action, data.action_slot)
    bag.fcurves.remove(fc)


def clear_drift(obj) -> None:
    """Remove the drift keyframes; bakes blur the drift again themselves."""
    for fc in fcurves(obj):
        if fc.data_path == DRIFT_PATH and fc.array_index in (0, 1):
            _remove_fcurve(obj, fc)
    obj.aurora.drift_keyframed = False


def configure_motion_blur(scene) -> None:
    """Cycles motion blur with the time model's shutter, centred on the frame like the bakes."""
    model = time_model(scene)
    render = scene.render
    render.use_motion_blur = model.shutter_frames > 0.0
    render.motion_blur_shutter = model.shutter_frames
    render.motion_blur_position = "CENTER"


# -- sequences -----------------------------------------------------------------------------


def sequence_folder(obj) -> Path:
    """The aurora's sequence folder in the bake cache (one per object; frames carry their key)."""
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", obj.name).strip("._") or "aurora"
    folder = cache.cache_dir() / f"{safe}_sequence"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def frame_parameters(obj, scene, frames, quality: str | None = None) -> dict:
    """Each frame's physics parameters: the aurora's settings *as animated at that frame*
    (keyframed flux, fold stage, speeds …) turned into that frame's time and shutter.

    Evaluates the scene at each frame (main thread), then restores the current frame.
    Raises ``ValueError`` naming the setting (and the frame) when a value is invalid.
    """
    model = time_model(scene)
    current = scene.frame_current, scene.frame_subframe
    out = {}
    try:
        for frame in frames:
            scene.frame_set(frame)
            try:
                params = obj.aurora.to_params(quality)
                out[frame] = timeline.frame_params(
                    params, frame, model, move=False, blur_drift=not obj.aurora.drift_keyframed
                )
            except ValueError as error:
                raise ValueError(f"frame {frame}: {error}") from None
    finally:
        scene.frame_set(current[0], subframe=current[1])
    return out


def plan(obj, scene, frame_start: int, frame_end: int, quality: str | None = None) -> list:
    """The :func:`physics.timeline.plan_sequence` of the aurora over ``frame_start..frame_end``."""
    for name, value in (("Frame Start", frame_start), ("Frame End", frame_end)):
        if not 0 <= value <= timeline.MAX_FRAME:
            raise ValueError(
                f"{name} = {value} is out of range; valid range [0, {timeline.MAX_FRAME}] "
                "(sequence files are numbered by frame)"
            )
    if frame_end < frame_start:
        raise ValueError(f"Frame End = {frame_end} is before Frame Start = {frame_start}")
    frames = range(frame_start, frame_end + 1)
    # Width from the scene's whole range, so separately baked ranges share one file pattern.
    digits = timeline.frame_digits(max(frame_end, scene.frame_end))
    return timeline.plan_sequence(
        frame_parameters(obj, scene, frames, quality),
        sequence_folder(obj),
        fingerprint=cache.physics_fingerprint(),
        digits=digits,
    )


def default_workers() -> int:
    """Frame worker processes: one per core but one (Blender keeps a core), at least one."""
    return max(1, (os.cpu_count() or 1) - 1)


class SequenceJob(baking.WorkerJob):
    """A sequence bake (:func:`physics.timeline.bake_sequence`) in a worker thread (no bpy):
    progress per frame and overall (``state``), cancel."""

    thread_name = "aurora-sequence"
    expected_errors = (ValueError, OSError, RuntimeError)

    def __init__(self, jobs: list, workers: int = 1, on_progress=None):
        super().__init__(on_progress)
        self.jobs = jobs
        self.workers = workers
        self.state: dict = {
            "done": 0,
            "total": len(jobs),
            "fraction": 0.0,
            "frame_fraction": 0.0,
            "frame": None,
            "message": "queued",
        }

    def _report(self, state: dict) -> None:
        self.state = state
        if self.on_progress is not None:
            self.on_progress(state)

    def _cancelled_error(self) -> type[BaseException]:
        return timeline.SequenceCancelled

    def _work(self) -> dict:
        return timeline.bake_sequence(
            self.jobs, workers=self.workers, progress=self._report, cancel=self._cancel.is_set
        )


def run_with_stderr_progress(job: SequenceJob, label: str) -> None:
    """Synchronous sequence bake for ``blender -b``: a line per finished frame on stderr."""
    last = [-1]

    def report(state):
        if state["done"] != last[0]:
            print(
                f"aurora animation {label}: {state['done']}/{state['total']} frames "
                f"({100 * state['fraction']:.0f}%) {state['message']}",
                file=sys.stderr,
                flush=True,
            )
            last[0] = state["done"]

    job.on_progress = report
    job.run()


def apply_sequence(obj, jobs: list) -> None:
    """Point the aurora's volume at its baked sequence so Blender plays it (main thread only).

    Blender maps scene frame F to sequence frame ``F - frame_start + 1``, clips it to
    ``[1, frame_duration]`` and adds ``frame_offset``, then reads the file whose trailing
    digits are that number (:cite:`BlenderVolume`). The files are numbered by scene frame,
    so the offset is ``first - 1``; outside the baked range the aurora is hidden (CLIP).
    """
    import bpy

    first, last = jobs[0].frame, jobs[-1].frame
    volume = obj.data
    volume.filepath = scene_build.blend_relative(jobs[0].path)
    volume.is_sequence = True
    volume.frame_start = first
    volume.frame_duration = last - first + 1
    volume.frame_offset = first - 1
    volume.sequence_mode = "CLIP"
    volume.grids.load()
    # Every frame's grids share the first's voxels; across B is their finest edge (along_field >= 1).
    scene_build.set_volume_step(volume, jobs[0].params.grid.voxel_size_m)
    settings = obj.aurora
    settings.sequence_folder = scene_build.blend_relative(jobs[0].path.parent)
    settings.cache_file = volume.filepath
    if cache.is_sequence_folder(jobs[0].path.parent):
        cache.record_sequence_use(jobs[0].path.parent, bpy.data.filepath)  # Clear Unused Bakes knows it


def is_sequence_baked(jobs: list) -> bool:
    """True when every frame of ``jobs`` is baked with its key."""
    return all(timeline.frame_is_baked(job) for job in jobs)
