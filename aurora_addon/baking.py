# SPDX-License-Identifier: GPL-3.0-or-later
"""Bakes: a worker thread that never touches bpy, the cache check, and writing the result back.

The worker (:class:`BakeJob`) only runs :func:`physics.bake.bake` on plain values and records
progress in plain attributes; the main thread (a modal operator's timer, a ``bpy.app.timers``
callback, or a synchronous loop under ``blender -b``) polls it and applies the finished file to
the object with :func:`apply_bake`.
"""

from __future__ import annotations

import filecmp
import os
import shutil
import sys
import threading
import time
from pathlib import Path

import bpy

from . import cache, scene_build


class WorkerJob:
    """The life of one job in a worker thread that reads and writes no Blender data.

    Subclasses give :meth:`_work` (returns the stats dict), the exception that means "cancelled"
    and the exceptions whose message is shown as is. Attributes read by the main thread:
    ``done``, ``stats`` (dict when finished), ``error`` (str when failed), ``cancelled``,
    ``seconds``.
    """

    thread_name = "aurora-job"
    expected_errors: tuple[type[BaseException], ...] = (ValueError, OSError)

    def __init__(self, on_progress=None):
        self.on_progress = on_progress
        self.done = False
        self.stats: dict | None = None
        self.error: str | None = None
        self.cancelled = False
        self.seconds = 0.0
        self._cancel = threading.Event()
        self._thread: threading.Thread | None = None

    def cancel(self) -> None:
        """Ask the worker to stop; what the previous job left is never touched."""
        self._cancel.set()

    def _cancelled_error(self) -> type[BaseException]:
        raise NotImplementedError

    def _work(self) -> dict:
        raise NotImplementedError

    def run(self) -> None:
        """Run the job in the calling thread (used directly under ``blender -b``)."""
        start = time.perf_counter()
        try:
            self.stats = self._work()
        except self._cancelled_error():
            self.cancelled = True
        except self.expected_errors as error:
            self.error = str(error)
        except Exception as error:  # a worker must report, never die silently
            self.error = f"{type(error).__name__}: {error}"
        finally:
            self.seconds = time.perf_counter() - start
            self.done = True

    def start(self):
        self._thread = threading.Thread(target=self.run, name=self.thread_name, daemon=True)
        self._thread.start()
        return self

    def join(self, timeout: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout)


class BakeJob(WorkerJob):
    """One bake (:func:`physics.bake.bake`) in a worker thread.

    Besides :class:`WorkerJob`'s attributes: ``progress`` (0..1) and ``message``.
    ``on_progress(fraction, message)``, if set, is also called from the thread running the bake
    (so it must not touch bpy).
    """

    thread_name = "aurora-bake"

    def __init__(
        self, aurora_params, path: Path, on_progress=None, fit_memory: bool = False, max_rungs: int | None = None
    ):
        super().__init__(on_progress)
        self.params = aurora_params
        self.path = Path(path)
        self.progress = 0.0
        self.message = "queued"
        # Camera-derived voxels: past the grids' memory limit, bake coarser rungs of the camera's
        # ladder instead (physics.bake.bake_fitting), at most max_rungs (None: its default);
        # params and path then become the bake's.
        self.fit_memory = fit_memory
        self.max_rungs = max_rungs

    def _report(self, fraction: float, message: str) -> None:
        self.progress, self.message = fraction, message
        if self.on_progress is not None:
            self.on_progress(fraction, message)

    def _cancelled_error(self) -> type[BaseException]:
        from ..physics import bake

        return bake.BakeCancelled

    def _work(self) -> dict:
        from ..physics import bake

        if not self.fit_memory:
            return bake.bake(self.params, self.path, progress=self._report, cancel=self._cancel.is_set)
        from ..physics.voxels import GridMemoryError

        folder = self.path.parent
        rungs = bake.FALLBACK_RUNGS if self.max_rungs is None else self.max_rungs
        try:
            params, stats = bake.bake_fitting(
                self.params,
                lambda p: cache.cache_file(p, folder),
                max_rungs=rungs,
                memory_limit_mb=bake.FIT_MEMORY_LIMIT_MB,
                progress=self._report,
                cancel=self._cancel.is_set,
            )
        except GridMemoryError as error:
            if rungs < bake.FALLBACK_RUNGS:  # the ladder stopped where Voxel Pixels ends
                raise GridMemoryError(
                    f"{error}; Voxel Pixels at its maximum gives no coarser voxels: render a smaller frame, "
                    "or turn Voxel Size from Camera off and set a larger Voxel Size"
                ) from error
            raise
        self.params, self.path = params, Path(stats["path"])
        return stats


def cached_bake_is_valid(aurora_params, path: Path) -> bool:
    """True when ``path`` is a complete bake of these parameters (:func:`physics.vdb.validate_bake`:
    the size recorded when it was baked, complete to its last byte, the three grids with their voxel
    counts, this parameter hash). Bounded reads of a few kB; any doubt means bake again."""
    from ..physics import vdb

    try:
        vdb.validate_bake(path, parameter_hash=aurora_params.parameter_hash(), size=cache.recorded_size(path))
    except vdb.BakeFileError:
        return False  # truncated, a grid missing, other parameters: bake again (atomically replaces it)
    return True


def load_volume(volume, path: Path) -> Path:
    """Point ``volume`` at the bake ``path`` and load its grids afresh; returns the file it shows.

    Blender keeps what it read from a path, grids or the error, for the whole session, so a file
    rebaked in place under the same path would keep showing an earlier failed read. The grids are
    always unloaded first; if the load still fails although the file is a valid bake, Blender holds
    such a stale failure, and the bake is shown through a fresh name beside it (a hard link, else a
    copy), which the cache manifest records like any bake.
    """
    from ..physics import vdb

    path = Path(path)
    volume.filepath = scene_build.blend_relative(path)
    if _load_grids(volume):
        return path
    try:
        vdb.validate_bake(path)
    except vdb.BakeFileError:
        return path  # really broken: the volume shows the error; the caller's status says more
    for index in range(2, 100):
        alias = path.with_name(f"{path.stem}.{index}{path.suffix}")
        if alias.exists():
            try:
                same = os.path.samefile(alias, path) or filecmp.cmp(alias, path, shallow=False)  # streamed
            except OSError:
                same = False
            if not same:
                continue  # an alias of an earlier bake of this name: try the next
        else:
            try:
                os.link(path, alias)
            except OSError:
                shutil.copy2(path, alias)
        volume.filepath = scene_build.blend_relative(alias)
        if _load_grids(volume):
            return alias
    return path


def _load_grids(volume) -> bool:
    """Unload ``volume``'s grids and load them from its file; True when they loaded.

    Blender (4.5 and 5.3) keeps the message of a volume's failed read through its next load: the
    first load after a failure reports it even when the new file loads (its grids are there), and
    the one after that succeeds. So a failed load is tried once more before the file counts as
    unreadable; a file Blender really cannot read fails both.
    """
    for _attempt in range(2):
        volume.grids.unload()
        if volume.grids.load():
            return True
    return False


def job_for(aurora_params, fit_memory: bool = False, max_rungs: int | None = None) -> tuple[Path, BakeJob | None]:
    """Cache path of ``aurora_params`` and a job to bake it, or None when the cache is valid.

    ``fit_memory``: the voxels come from the camera, and a bake past the memory limit falls back
    to coarser ones, at most ``max_rungs`` quarter octaves (:class:`BakeJob`)."""
    path = cache.cache_file(aurora_params)
    if cached_bake_is_valid(aurora_params, path):
        return path, None
    return path, BakeJob(aurora_params, path, fit_memory=fit_memory, max_rungs=max_rungs)


def run_with_stderr_progress(job: BakeJob, label: str) -> None:
    """Synchronous bake for ``blender -b``: progress lines on stderr, every 10 %."""
    last = [-10]

    def report(fraction, message):
        percent = int(100 * fraction)
        if percent - last[0] >= 10 or percent == 100:
            print(f"aurora bake {label}: {percent:3d}% {message}", file=sys.stderr, flush=True)
            last[0] = percent

    job.on_progress = report
    job.run()


def apply_bake(obj, aurora_params, path: Path, stats: dict | None, seconds: float = 0.0) -> None:
    """Point the aurora's volume at a finished bake and record it (main thread only)."""
    if obj.data.is_sequence:
        # A still bake replaces a loaded sequence (Bake Animation loads it again, reusing its frames).
        obj.data.is_sequence = False
        obj.aurora.sequence_status = "still bake loaded; Bake Animation plays the sequence again"
    path = load_volume(obj.data, Path(path))
    scene_build.set_volume_step(obj.data)
    relative = scene_build.blend_relative(path)
    written = path.stat().st_size if stats is not None and path.exists() else None
    cache.record_use(path, bpy.data.filepath, size=written)
    settings = obj.aurora
    settings.parameter_hash = aurora_params.parameter_hash()
    settings.cache_file = relative
    if stats is not None:
        settings.bake_seconds = seconds
        settings.emission_points = min(int(stats.get("points", 0)), 2**31 - 1)
        settings.bake_status = f"baked in {seconds:.1f} s"
    else:
        settings.bake_status = "cached bake reused"


def keep_fallback(obj, baked_params) -> str:
    """After a bake fell back to coarser voxels than the camera's (:class:`BakeJob` ``fit_memory``):
    set the aurora's Voxel Pixels to the voxel baked, so its settings give the bake that is loaded
    (and the next bake reuses it); returns the sentence saying so."""
    from ..physics import camera as physics_camera
    from . import preview
    from .properties import VOXEL_PIXELS_RANGE, camera_pixel

    pixel = camera_pixel(bpy.context.scene)
    if pixel is None:
        return "no camera to derive Voxel Pixels from"
    voxel = baked_params.grid.voxel_size_m
    pixels = physics_camera.pixels_per_voxel_for(baked_params, pixel[0], pixel[1], voxel)
    # The middle of the rung may lie past the maximum when the rung is the highest the maximum
    # gives (the fallback goes no further: AuroraObjectProperties.fallback_rungs): the maximum then.
    pixels = min(max(pixels, VOXEL_PIXELS_RANGE[0]), VOXEL_PIXELS_RANGE[1])
    if physics_camera.voxel_size_for_camera(baked_params, pixel[0], pixel[1], pixels) != voxel:
        return f"Voxel Pixels cannot give the {voxel:.0f} m voxels baked: kept at {obj.aurora.voxel_pixels:.2f}"
    with preview.suspended():  # the bake is loaded already: no preview re-bake for this change
        obj.aurora.voxel_pixels = pixels
    return f"Voxel Pixels set to {obj.aurora.voxel_pixels:.2f}"


def active_aurora(context):
    """The active object when it is an aurora volume, else None."""
    obj = context.active_object
    if obj is not None and obj.type == "VOLUME" and obj.aurora.params_json:
        return obj
    return None


def aurora_objects(scene) -> list:
    """The scene's aurora objects (volumes made by this add-on)."""
    return [obj for obj in scene.objects if obj.type == "VOLUME" and obj.aurora.params_json]


def size_on_disk(obj) -> int:
    """Bytes of the aurora's cache file (0 when missing)."""
    path = Path(bpy.path.abspath(obj.aurora.cache_file)) if obj.aurora.cache_file else None
    return path.stat().st_size if path is not None and path.exists() else 0
