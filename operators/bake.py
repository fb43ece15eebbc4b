# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.bake`` / ``aurora.bake_all``: modal bakes in a worker thread, synchronous under ``blender -b``.

The numpy work runs in :class:`~..aurora_addon.baking.BakeJob` (no bpy in the thread); a 0.1 s
timer copies progress to the status bar and ``window_manager.progress_*``; Esc cancels and leaves
the previous bake loaded. Bakes whose cache is valid are reused without work.
"""

from __future__ import annotations

import bpy
from bpy.props import EnumProperty

from ..aurora_addon import baking, environment, layer
from ..aurora_addon.baking import active_aurora
from .common import ModalProgress, active_aurora_poll

QUALITY_ITEMS = (
    ("FINAL", "Final", "Bake at the aurora's chosen voxel size and beams"),
    ("PREVIEW", "Preview", "Bake coarse voxels for quick feedback"),
    ("OBJECT", "As Set", "Use each aurora's own Quality setting"),
)


class _BakeQueue(ModalProgress):
    """Modal machinery shared by bake and bake_all: one job at a time over a list of objects."""

    quality: EnumProperty(name="Quality", items=QUALITY_ITEMS, default="FINAL")

    def targets(self, context) -> list:
        raise NotImplementedError

    @staticmethod
    def interactive(context) -> bool:
        """A modal bake needs an event loop: not under ``blender -b`` or without a window."""
        return not bpy.app.background and context.window is not None

    def _quality(self, obj) -> str:
        return obj.aurora.quality if self.quality == "OBJECT" else self.quality

    def _params(self, obj):
        return obj.aurora.to_params(self._quality(obj))

    def execute(self, context):
        self._queue = [obj.name for obj in self.targets(context)]
        self._done, self._failed, self._warnings = 0, [], []
        self._light, self._light_done = None, False  # the environment image's job, once the bakes are done
        if not self.interactive(context):
            while (job := self._next_job()) is not None:
                baking.run_with_stderr_progress(job, self._queue[0])
                self._complete(job)
            return self._finish(context)
        self._job = self._next_job()
        if self._job is None:
            return self._finish(context)
        self._job.start()
        self._begin_progress(context)
        self.listen(context)
        return {"RUNNING_MODAL"}

    def listen(self, context) -> None:
        """Hand this operator Blender's events (a timer tick every 0.1 s, Esc)."""
        context.window_manager.modal_handler_add(self)

    def _next_job(self):
        """The job of the queue's first aurora that needs work; cached bakes are applied on the way.

        Returns None when the queue is empty. Auroras with invalid settings are reported and skipped.
        """
        while self._queue:
            obj = bpy.data.objects.get(self._queue[0])
            if obj is None:
                self._queue.pop(0)
                continue
            try:
                aurora_params = self._params(obj)
            except ValueError as error:
                self._failed.append(f"{obj.name}: {error}")
                self._queue.pop(0)
                continue
            # Final voxels from the camera may be too fine to fit: the job then falls back to coarser ones.
            fit = obj.aurora.voxels_from_camera(self._quality(obj))
            note = obj.aurora.camera_note(self._quality(obj))
            if note:  # Voxel Size from Camera asked for, no camera to derive it from
                self._warnings.append(f"{obj.name}: {note}")
            rungs = obj.aurora.fallback_rungs(aurora_params) if fit else None
            path, job = baking.job_for(aurora_params, fit_memory=fit, max_rungs=rungs)
            if job is not None:
                obj.aurora.bake_status = "baking…"
                return job
            baking.apply_bake(obj, aurora_params, path, None)
            self._done += 1
            self._queue.pop(0)
        return None

    def _complete(self, job):
        """Apply a finished job to the queue's first aurora (or record its failure) and move on."""
        name = self._queue.pop(0)
        obj = bpy.data.objects.get(name)
        if job.error:
            self._failed.append(f"{name}: {job.error}")
            if obj is not None:
                obj.aurora.bake_status = f"failed: {job.error}"
        elif obj is not None:
            baking.apply_bake(obj, job.params, job.path, job.stats, job.seconds)
            fallback = (job.stats or {}).get("fallback")
            if fallback:
                self._warnings.append(f"{name}: {fallback['message']}; {baking.keep_fallback(obj, job.params)}")
            self._done += 1

    def modal(self, context, event):
        if self._light is not None:  # the bakes are done; the environment image of their light is being made
            return self._light_modal(context, event, self._light)
        if event.type == "ESC":
            self._job.cancel()
            self._job.join()
            for name in self._queue:
                obj = bpy.data.objects.get(name)
                if obj is not None:
                    obj.aurora.bake_status = "cancelled: previous bake kept"
            self._queue.clear()
            self._cleanup(context)
            self.report({"WARNING"}, "Bake cancelled; the previous bakes are kept")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if not self._job.done:
            context.window_manager.progress_update(int(100 * self._job.progress))
            context.workspace.status_text_set(
                f"Aurora: baking {self._queue[0]} {100 * self._job.progress:.0f}% ({self._job.message}) — Esc to cancel"
            )
            return {"RUNNING_MODAL"}
        self._complete(self._job)
        self._job = self._next_job()
        if self._job is None:
            self._light = self._start_light(context) if self._done else None
            if self._light is not None:
                return {"RUNNING_MODAL"}
            self._cleanup(context)
            return self._finish(context)
        self._job.start()
        return {"RUNNING_MODAL"}

    def _start_light(self, context):
        """The environment image of the new bakes' light as a worker-thread job, when one must be
        rendered (seconds at Final); None when :meth:`_finish` can attach it at once."""
        try:
            plan = environment.plan_light(context.scene)
        except (OSError, ValueError) as error:
            self._warnings.append(
                f"the aurora's light on the scene comes from its volume (no environment image: {error})"
            )
            self._light_done = True
            environment.sync(context.scene)
            return None
        if plan is None or plan.ours:
            return None
        return environment.LightJob(plan, layer.default_workers()).start()

    def _light_modal(self, context, event, light):
        """Progress and Esc while the environment image is made: Esc skips it (the volumes light the
        scene, as before it); the bakes themselves are done and kept either way."""
        if event.type == "ESC":
            light.cancel()
            light.join()
        elif event.type != "TIMER":
            return {"PASS_THROUGH"}
        elif not light.done:
            context.window_manager.progress_update(int(100 * light.progress))
            context.workspace.status_text_set(
                f"Aurora: the aurora's light on the scene {100 * light.progress:.0f}% — Esc to skip"
            )
            return {"RUNNING_MODAL"}
        if light.cancelled:
            self._warnings.append("the aurora's light on the scene comes from its volume (environment image skipped)")
        elif light.error is not None:
            self._warnings.append(
                f"the aurora's light on the scene comes from its volume (no environment image: {light.error})"
            )
        self._light, self._light_done = None, True
        if light.cancelled or light.error is not None:
            environment.sync(context.scene)
        else:
            environment.apply_light(context.scene, light.plan)
        self._cleanup(context)
        return self._finish(context)

    def _finish(self, context):
        if self._done and not self._light_done:  # the aurora's light on the scene follows the new bake
            light_warning = environment.refresh_reporting(context.scene)
            if light_warning:
                self._warnings.append(light_warning)
        for message in self._warnings:
            self.report({"WARNING"}, message)
        for message in self._failed:
            self.report({"ERROR"}, message)
        if self._failed:
            return {"CANCELLED"}
        self.report({"INFO"}, f"Baked {self._done} aurora{'s' if self._done != 1 else ''}")
        return {"FINISHED"}


class AURORA_OT_bake(_BakeQueue, bpy.types.Operator):
    """Bake the active aurora's emission grids (Esc cancels and keeps the previous bake)"""

    bl_idname = "aurora.bake"
    bl_label = "Bake Aurora"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return active_aurora_poll(cls, context, "bake")

    def targets(self, context):
        return [active_aurora(context)]


class AURORA_OT_bake_all(_BakeQueue, bpy.types.Operator):
    """Bake every aurora in the scene, one after the other (Esc cancels the rest)"""

    bl_idname = "aurora.bake_all"
    bl_label = "Bake All Auroras"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is None or not baking.aurora_objects(context.scene):
            cls.poll_message_set("The scene has no aurora objects")
            return False
        return True

    def targets(self, context):
        return baking.aurora_objects(context.scene)
