# SPDX-License-Identifier: GPL-3.0-or-later
"""Live preview: a debounced re-bake at preview quality after each settings change.

Each change restarts a short timer; when it fires, the aurora is baked at preview quality in a
worker thread (:class:`~.baking.BakeJob`) and its grids are swapped in when the job is done.
A newer change cancels an older job. Nothing runs under ``blender -b`` (no event loop there:
scripts bake explicitly).
"""

from __future__ import annotations

import contextlib

import bpy

from . import baking

DEBOUNCE_S = 0.15
"""Quiet time after the last change before a preview bake starts, in seconds."""

POLL_S = 0.05
"""How often a running preview job is polled, in seconds."""

_pending: dict[str, float] = {}
_jobs: dict[str, baking.BakeJob] = {}
_suspended = [0]


@contextlib.contextmanager
def suspended():
    """Settings changed inside this block schedule no preview (e.g. loading a preset)."""
    _suspended[0] += 1
    try:
        yield
    finally:
        _suspended[0] -= 1


def schedule(obj) -> None:
    """Ask for a preview bake of ``obj`` once changes have settled."""
    if _suspended[0] or bpy.app.background or obj is None or not obj.aurora.params_json:
        return
    scene = bpy.context.scene
    if scene is None or not scene.aurora.live_preview:
        return
    name = obj.name
    first = name not in _pending
    _pending[name] = DEBOUNCE_S
    if first:
        bpy.app.timers.register(lambda: _tick(name), first_interval=POLL_S)


def _tick(name: str):
    """Timer callback: count down the debounce, then start or poll the job."""
    obj = bpy.data.objects.get(name)
    if obj is None:
        _pending.pop(name, None)
        job = _jobs.pop(name, None)
        if job is not None:
            job.cancel()
        return None
    if name in _pending:
        _pending[name] -= POLL_S
        if _pending[name] > 0:
            return POLL_S
        del _pending[name]
        old = _jobs.pop(name, None)
        if old is not None:
            old.cancel()
        try:
            aurora_params = obj.aurora.to_params("PREVIEW")
        except ValueError as error:
            obj.aurora.bake_status = f"invalid: {error}"
            return None
        path, job = baking.job_for(aurora_params)
        if job is None:
            baking.apply_bake(obj, aurora_params, path, None)
            return None
        _jobs[name] = job.start()
        return POLL_S
    job = _jobs.get(name)
    if job is None:
        return None
    if not job.done:
        return POLL_S
    del _jobs[name]
    if job.error:
        obj.aurora.bake_status = f"preview failed: {job.error}"
    elif not job.cancelled:
        baking.apply_bake(obj, job.params, job.path, job.stats, job.seconds)
        obj.aurora.bake_status = f"preview in {job.seconds:.2f} s"
    return None


def cancel_all() -> None:
    """Stop every pending or running preview (unregister, file load)."""
    _pending.clear()
    for job in _jobs.values():
        job.cancel()
    _jobs.clear()


@bpy.app.handlers.persistent
def stop_previews(*_args) -> None:
    """``load_pre`` handler: a preview job of the old file must not write into objects of the new one."""
    cancel_all()
