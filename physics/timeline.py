# SPDX-License-Identifier: GPL-3.0-or-later
"""Time in an animation: the time model, each frame's parameters, and baked VDB sequences.

A frame of an aurora animation stands for an interval of aurora time and exposes part of it:

-   **real time**: one frame is 1/fps s of aurora time (the seed's Fig. 18 runs at 60 fps);
-   **time-lapse**: one frame is ``interval_s`` of aurora time (photographers shoot one
    exposure every 2-20 s), exposing at most that interval.

:func:`frame_params` turns the aurora's parameters (possibly animated: one set per frame) into
the parameters of one frame: its aurora time (curls travel, patches pulsate) and its shutter
(exposure blur, :mod:`physics.motion`). Drift stays in the sheet's own frame: the object's
keyframes carry it (``move=False``, the add-on) or the sheets move (``move=True``).

:func:`plan_sequence` names one file per frame (``aurora_0001.vdb`` …, numbered by scene frame
so Blender's ``Volume.is_sequence`` plays it and separate frame ranges fill one folder) and a
key per frame: the SHA-256 of that frame's parameters and the physics that bakes them.
:func:`bake_sequence` bakes the frames whose file does not already carry their key, one frame
in memory per process at a time (flat memory over any number of frames), in parallel worker
processes when asked; each file is written atomically, so a cancelled or killed bake leaves only
whole frames, and baking again resumes with the missing ones. A frame's grids depend only on its
own parameters, so any split of the frames over processes gives the same files.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import motion
from .params import AuroraParams

if TYPE_CHECKING:  # annotations only
    from .voxels import SparseGrids

__all__ = [
    "TIME_MODES",
    "MAX_FRAME",
    "TimeModel",
    "frame_params",
    "FrameJob",
    "plan_sequence",
    "frame_is_baked",
    "bake_sequence",
    "frame_grids",
    "SequenceCancelled",
]

TIME_MODES: tuple[str, ...] = ("real_time", "time_lapse")
"""Valid :attr:`TimeModel.mode` values."""

MAX_FRAME: int = 1_048_574
"""Largest frame number Blender accepts (``MAXFRAME``); sequence frames run from 0 to it."""

MAX_FPS: float = 1000.0
MIN_INTERVAL_S, MAX_INTERVAL_S = 0.01, 3600.0

SEQUENCE_STEM: str = "aurora_"
"""File names of a sequence: ``aurora_<frame>.vdb`` with the frame zero-padded to 4+ digits."""


class SequenceCancelled(Exception):
    """A sequence bake was cancelled; the frames finished before it are kept, whole."""


@dataclass(frozen=True)
class TimeModel:
    """How scene frames map to aurora time, and each frame's exposure.

    Parameters
    ----------
    mode
        ``"real_time"`` (a frame is 1/fps s) or ``"time_lapse"`` (a frame is ``interval_s``).
    fps
        Frames per second of the animation, (0, 1000].
    interval_s
        Time-lapse interval: aurora seconds per frame, [0.01, 3600] (ignored in real time).
    exposure_s
        Exposure of each frame in seconds, [0, seconds per frame]: the shutter averaged into
        each frame's grids and Cycles' motion blur shutter. A frame cannot expose longer than
        the time it stands for.
    frame_start
        Scene frame whose exposure is centred on aurora time 0.
    """

    mode: str = "time_lapse"
    fps: float = 24.0
    interval_s: float = 10.0
    exposure_s: float = 8.0
    frame_start: int = 1

    def __post_init__(self) -> None:
        if self.mode not in TIME_MODES:
            raise ValueError(f"time mode = {self.mode!r} is not one of {list(TIME_MODES)}")
        for name, low, high in (("fps", 0.0, MAX_FPS), ("interval_s", MIN_INTERVAL_S, MAX_INTERVAL_S)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{name} = {value!r} is not a finite number; valid range ({low:g}, {high:g}]")
            if not (low < value <= high) or (name == "interval_s" and value < low):
                raise ValueError(
                    f"{name} = {value!r} is out of range; valid range {'(' if name == 'fps' else '['}{low:g}, {high:g}]"
                )
        frame_time = self.seconds_per_frame
        e = self.exposure_s
        if isinstance(e, bool) or not isinstance(e, (int, float)) or not math.isfinite(e) or e < 0.0:
            raise ValueError(f"exposure_s = {e!r} is out of range; valid range [0, {frame_time:g}] s")
        if e > frame_time * (1.0 + 1e-9):
            what = (
                f"interval_s = {self.interval_s:g} s"
                if self.mode == "time_lapse"
                else f"one real-time frame (1/{self.fps:g} s = {frame_time:.4g} s)"
            )
            fix = "lengthen the interval" if self.mode == "time_lapse" else "use time-lapse or a shorter exposure"
            raise ValueError(
                f"exposure_s = {e:g} s is longer than {what}: a frame cannot expose longer than "
                f"the time it stands for; {fix} (valid exposure: [0, {frame_time:.4g}] s)"
            )
        _check_frame("frame_start", self.frame_start)

    @property
    def seconds_per_frame(self) -> float:
        """Aurora seconds one frame stands for: 1/fps (real time) or ``interval_s`` (time-lapse)."""
        return 1.0 / self.fps if self.mode == "real_time" else float(self.interval_s)

    def frame_time_s(self, frame: float) -> float:
        """Aurora time in seconds of the centre of ``frame``'s exposure (0 at ``frame_start``)."""
        return (frame - self.frame_start) * self.seconds_per_frame

    @property
    def shutter_frames(self) -> float:
        """The exposure in frames: Cycles' ``motion_blur_shutter`` for object motion blur."""
        return self.exposure_s / self.seconds_per_frame


def _check_frame(name: str, frame: Any) -> int:
    if (
        isinstance(frame, bool)
        or not isinstance(frame, (int,))
        and not (isinstance(frame, float) and frame.is_integer())
    ):
        raise ValueError(f"{name} = {frame!r} is not an integer frame; valid range [0, {MAX_FRAME}]")
    frame = int(frame)
    if not 0 <= frame <= MAX_FRAME:
        raise ValueError(
            f"{name} = {frame} is out of range; valid range [0, {MAX_FRAME}] (sequence files are numbered by frame)"
        )
    return frame


def frame_params(
    params: AuroraParams, frame: int, time_model: TimeModel, *, move: bool = False, blur_drift: bool = True
) -> AuroraParams:
    """Parameters of one frame of an animation.

    Parameters
    ----------
    params
        The aurora at aurora time 0 (for animated settings: the settings evaluated at ``frame``).
    frame
        Scene frame, [0, :data:`MAX_FRAME`].
    time_model
        Frame → aurora time and the frame's exposure.
    move
        Move the sheets by their drift to the frame's time. False (the add-on): the aurora
        object's keyframes carry the drift and the physics stays in the sheet's own frame.
    blur_drift
        Average the drift across the exposure into the grids. False when Cycles' object
        motion blur does it (the add-on's default: measured to work for volumes,
        ``bench/volume_motion_blur.py``).

    Returns
    -------
    AuroraParams
        With ``grid.shutter_s`` the frame's exposure where something moves within it (0 for
        a still aurora, whose frames then share one parameter hash) and ``grid.time_s`` the
        frame's aurora time where the aurora is time dependent.
    """
    frame = _check_frame("frame", frame)
    if move and not blur_drift:
        raise ValueError(
            "frame_params: move=True needs blur_drift=True (the drift that moves the sheets also blurs them)"
        )
    data = params.to_dict()
    if not blur_drift:
        for sheet in data["sheets"]:
            sheet["drift_kms"] = [0.0, 0.0]
    drifting = any(any(sheet["drift_kms"]) for sheet in data["sheets"])
    moving = drifting or motion.is_time_dependent(params)
    data["grid"]["shutter_s"] = float(time_model.exposure_s) if moving else 0.0
    data["grid"]["time_s"] = 0.0
    return motion.at_time(AuroraParams.from_dict(data), time_model.frame_time_s(frame), move=move)


@dataclass(frozen=True)
class FrameJob:
    """One frame of a sequence bake: its parameters, key and file."""

    frame: int
    params: AuroraParams
    key: str
    path: Path

    def to_dict(self) -> dict[str, Any]:
        return {"frame": self.frame, "params": self.params.to_dict(), "key": self.key, "path": str(self.path)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FrameJob:
        return cls(int(d["frame"]), AuroraParams.from_dict(d["params"]), str(d["key"]), Path(d["path"]))


def frame_key(params: AuroraParams, fingerprint: str = "") -> str:
    """SHA-256 of a frame's parameters and of the physics that bakes them (``fingerprint``)."""
    return hashlib.sha256(f"{params.parameter_hash()}:{fingerprint}".encode()).hexdigest()


def frame_digits(last_frame: int) -> int:
    """Zero-padded width of the frame numbers: 4, or more for frames past 9999."""
    return max(4, len(str(int(last_frame))))


def plan_sequence(
    frames: Mapping[int, AuroraParams] | Iterable[tuple[int, AuroraParams]],
    folder: str | os.PathLike,
    *,
    fingerprint: str = "",
    digits: int | None = None,
) -> list[FrameJob]:
    """One :class:`FrameJob` per frame, in frame order.

    ``frames`` maps each scene frame to its parameters (from :func:`frame_params`). Files are
    ``folder/aurora_<frame>.vdb`` padded to ``digits`` (default :func:`frame_digits` of the
    last frame; pass the same value when a farm splits one sequence over several plans).
    """
    items = sorted(dict(frames).items())
    if not items:
        raise ValueError("frames is empty; valid: one or more frames")
    for frame, _ in items:
        _check_frame("frame", frame)
    width = digits if digits is not None else frame_digits(items[-1][0])
    folder = Path(folder)
    return [FrameJob(f, p, frame_key(p, fingerprint), folder / f"{SEQUENCE_STEM}{f:0{width}d}.vdb") for f, p in items]


def frame_is_baked(job: FrameJob) -> bool:
    """True when ``job.path`` is a complete bake (:func:`physics.vdb.validate_bake`: the whole file,
    all three grids) whose grids carry ``job.key``."""
    from . import vdb

    if not job.path.is_file():
        return False
    try:
        grids = vdb.validate_bake(job.path)
    except (vdb.BakeFileError, OSError, ValueError):
        return False  # incomplete or corrupted: bake it again (atomically replaced)
    return all(meta.get("frame_key") == job.key for meta in grids.values())


def _copy_atomic(source: Path, dest: Path) -> None:
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".vdb", dir=dest.parent)
    os.close(fd)
    try:
        shutil.copyfile(source, tmp)
        os.replace(tmp, dest)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _bake_one(
    job: FrameJob,
    progress: Callable[[float, str], None] | None,
    cancel: Callable[[], bool] | None,
    bake_kwargs: Mapping[str, Any],
) -> dict[str, Any]:
    from .bake import bake

    # "frame" is the first frame baked with this key (repeated frames are copies of it).
    meta = {"frame": job.frame, "frame_key": job.key, **dict(bake_kwargs.get("extra_metadata") or {})}
    kwargs = {k: v for k, v in bake_kwargs.items() if k != "extra_metadata"}
    return bake(job.params, job.path, progress=progress, cancel=cancel, extra_metadata=meta, **kwargs)


def bake_sequence(
    jobs: list[FrameJob],
    *,
    workers: int = 1,
    progress: Callable[[dict[str, Any]], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    bake_kwargs: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Bake the frames of ``jobs`` whose files do not already carry their key.

    Parameters
    ----------
    jobs
        From :func:`plan_sequence`; their folder must exist.
    workers
        Processes baking frames at once (1: this process, each frame spread over the cores by
        :mod:`physics.parallel`; more: ``python -m physics bake-frames`` worker processes, each
        baking its share one frame at a time on one core).
    progress
        Optional ``progress(state)`` with ``state`` a dict: ``frame`` (being baked or just
        done), ``frame_fraction`` (0..1 of that frame, in-process only), ``done``, ``total``
        (frames), ``fraction`` (overall 0..1) and ``message``.
    cancel
        Optional ``cancel() -> bool``, polled during every frame; a cancelled bake raises
        :class:`SequenceCancelled` after keeping every frame finished so far.
    bake_kwargs
        Passed on to :func:`physics.bake.bake` (``spread``, ``deposit``, ``extra_metadata``, …);
        with ``workers > 1`` they must be JSON-able.

    Returns
    -------
    dict
        ``baked``, ``reused`` (valid files found), ``copied`` (frames equal to an earlier frame
        of this bake, copied instead of baked): lists of frames; ``seconds``; ``per_frame``
        (seconds per baked frame); ``peak_rss_mb``.
    """
    from .bake import BakeCancelled, peak_rss_mb

    t0 = time.perf_counter()
    bake_kwargs = dict(bake_kwargs or {})
    if workers > 1:
        # Frames are the parallel unit: each frame bakes in its own process on one core (no
        # pool inside a pool). One frame at a time uses every core through physics.parallel.
        bake_kwargs.setdefault("workers", 1)
    total = len(jobs)
    reused = [job.frame for job in jobs if frame_is_baked(job)]
    todo = [job for job in jobs if job.frame not in set(reused)]
    # Frames whose key repeats (a still aurora, a steady pulsation cycle) are baked once.
    first_of: dict[str, FrameJob] = {}
    unique: list[FrameJob] = []
    repeats: list[tuple[FrameJob, FrameJob]] = []
    for job in jobs:
        if job.key in first_of:
            if job in todo:
                repeats.append((job, first_of[job.key]))
        else:
            first_of[job.key] = job
            if job in todo:
                unique.append(job)
    state: dict[str, Any] = {
        "frame": None,
        "frame_fraction": 0.0,
        "done": len(reused),
        "total": total,
        "fraction": 0.0,
        "message": f"{len(reused)} of {total} frames already baked",
    }

    def emit(**changes: Any) -> None:
        state.update(changes)
        state["fraction"] = (state["done"] + state["frame_fraction"]) / total if total else 1.0
        if progress is not None:
            progress(dict(state))

    emit()
    per_frame: dict[int, float] = {}
    baked: list[int] = []
    try:
        if workers <= 1 or len(unique) <= 1:
            for job in unique:
                start = time.perf_counter()
                emit(frame=job.frame, frame_fraction=0.0, message=f"frame {job.frame}")

                def frame_progress(f: float, m: str, job: FrameJob = job) -> None:
                    emit(frame_fraction=f, message=f"frame {job.frame}: {m}")

                _bake_one(job, frame_progress, cancel, bake_kwargs)
                per_frame[job.frame] = time.perf_counter() - start
                baked.append(job.frame)
                emit(done=state["done"] + 1, frame_fraction=0.0, message=f"frame {job.frame} baked")
        else:
            baked = _bake_in_workers(unique, workers, bake_kwargs, emit, state, cancel, per_frame)
    except BakeCancelled:
        raise SequenceCancelled(
            f"sequence bake cancelled after {state['done']} of {total} frames; "
            "the finished frames are kept and a new bake resumes"
        ) from None
    copied = []
    for job, source in repeats:
        if cancel is not None and cancel():
            raise SequenceCancelled(f"sequence bake cancelled after {state['done']} of {total} frames")
        _copy_with_frame(source, job)
        copied.append(job.frame)
        emit(done=state["done"] + 1, frame=job.frame, message=f"frame {job.frame} = frame {source.frame}")
    return {
        "baked": sorted(baked),
        "reused": reused,
        "copied": copied,
        "seconds": time.perf_counter() - t0,
        "per_frame": per_frame,
        "peak_rss_mb": peak_rss_mb(),
    }


def _copy_with_frame(source: FrameJob, job: FrameJob) -> None:
    """A repeated frame: the same grids (the key names the parameters, not the frame number)."""
    _copy_atomic(source.path, job.path)


def _bake_in_workers(
    jobs: list[FrameJob],
    workers: int,
    bake_kwargs: Mapping[str, Any],
    emit: Callable[..., None],
    state: dict[str, Any],
    cancel: Callable[[], bool] | None,
    per_frame: dict[int, float],
) -> list[int]:
    """Bake ``jobs`` in ``workers`` child processes (``python -m physics bake-frames``), round robin.

    The children run :func:`physics.parallel.worker_python` (the interpreter running this bake,
    Blender's bundled Python under ``blender -b``), get this process's ``sys.path`` (inside
    Blender it holds the bundled openvdb) and run the physics package alone, never bpy. Each prints one JSON line per finished frame.
    """
    from .parallel import worker_python

    python = worker_python()
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([root, *[p for p in sys.path if p]])
    shares = [jobs[i::workers] for i in range(min(workers, len(jobs)))]
    tmpdir = Path(tempfile.mkdtemp(prefix="aurora_seq_"))
    procs, readers, baked = [], [], []
    lock = threading.Lock()

    def read(proc: subprocess.Popen) -> None:
        for line in proc.stdout:  # type: ignore[union-attr]
            try:
                done = json.loads(line)
            except json.JSONDecodeError:
                continue
            with lock:
                baked.append(int(done["frame"]))
                per_frame[int(done["frame"])] = float(done["seconds"])
                emit(done=state["done"] + 1, frame=int(done["frame"]), message=f"frame {done['frame']} baked")

    try:
        for i, share in enumerate(shares):
            plan_path = tmpdir / f"plan_{i}.json"
            plan_path.write_text(json.dumps({"jobs": [j.to_dict() for j in share], "bake_kwargs": dict(bake_kwargs)}))
            proc = subprocess.Popen(
                [python, "-m", "physics", "bake-frames", str(plan_path)],
                cwd=root,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            procs.append(proc)
            reader = threading.Thread(target=read, args=(proc,), daemon=True)
            reader.start()
            readers.append(reader)
        while any(p.poll() is None for p in procs):
            if cancel is not None and cancel():
                for p in procs:
                    p.terminate()
                for p in procs:
                    p.wait()
                from .bake import BakeCancelled

                raise BakeCancelled("cancelled")
            time.sleep(0.05)
        for reader in readers:
            reader.join()
        failed = [p for p in procs if p.returncode != 0]
        if failed:
            err = failed[0].stderr  # a pipe (above)
            detail = err.read().strip()[-2000:] if err is not None else ""
            raise RuntimeError(f"a frame worker failed: {detail}")
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        shutil.rmtree(tmpdir, ignore_errors=True)
    return baked


def run_plan_file(path: str | os.PathLike) -> int:
    """Worker entry (``python -m physics bake-frames PLAN``): bake each job, one JSON line per frame."""
    data = json.loads(Path(path).read_text())
    kwargs = data.get("bake_kwargs", {})
    for item in data["jobs"]:
        job = FrameJob.from_dict(item)
        start = time.perf_counter()
        if not frame_is_baked(job):
            _bake_one(job, None, None, kwargs)
        print(json.dumps({"frame": job.frame, "seconds": time.perf_counter() - start}), flush=True)
    return 0


def frame_grids(
    params: AuroraParams, frame: int, time_model: TimeModel, **kwargs: Any
) -> tuple[SparseGrids, dict[str, Any]]:
    """In-memory grids of one frame, sheets moved to where they are at that frame.

    For renderers of the sequence outside Blender (e.g. a forward-mapped layer): the grids of
    ``frame_params(params, frame, time_model, move=True)`` through :func:`physics.bake.bake_grids`
    (``kwargs`` passed on). Returns ``(grids, info)``.
    """
    from .bake import bake_grids

    return bake_grids(frame_params(params, frame, time_model, move=True), **kwargs)
