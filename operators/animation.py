# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.keyframe_drift`` and ``aurora.bake_animation``: drift as keyframes, VDB sequence bakes.

Thin: the settings are read and the Blender data written by :mod:`..aurora_addon.animation`;
the frames are baked by :func:`physics.timeline.bake_sequence` in a worker thread (frames in
parallel processes), progress per frame and overall in the status bar, Esc cancels and keeps
the finished frames, a new bake resumes. Synchronous under ``blender -b``.
"""

from __future__ import annotations

import bpy
from bpy.props import EnumProperty, IntProperty

from ..aurora_addon import animation
from ..aurora_addon.baking import active_aurora
from .bake import QUALITY_ITEMS
from .common import ModalProgress, active_aurora_poll


class AURORA_OT_keyframe_drift(bpy.types.Operator):
    """Keyframe the active aurora's drift on its location (linear, extrapolated), with Cycles motion blur"""

    bl_idname = "aurora.keyframe_drift"
    bl_label = "Keyframe Drift"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return active_aurora_poll(cls, context, "keyframe its drift")

    def execute(self, context):
        obj = active_aurora(context)
        try:
            east, north = animation.keyframe_drift(obj, context.scene)
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{obj.name} drifts {east:.0f} m east, {north:.0f} m north per frame")
        return {"FINISHED"}


class AURORA_OT_bake_animation(ModalProgress, bpy.types.Operator):
    """Bake the active aurora as a VDB sequence over the frame range (Esc cancels; baking again resumes)"""

    bl_idname = "aurora.bake_animation"
    bl_label = "Bake Animation"
    bl_options = {"REGISTER"}

    frame_start: IntProperty(name="Start", description="First frame (0: the scene's)", default=0, min=0)
    frame_end: IntProperty(name="End", description="Last frame (0: the scene's)", default=0, min=0)
    quality: EnumProperty(name="Quality", items=QUALITY_ITEMS, default="OBJECT")
    workers: IntProperty(
        name="Processes",
        description="Frames baked at once in worker processes (0: one per core but one)",
        default=0,
        min=0,
        max=256,
    )

    @classmethod
    def poll(cls, context):
        return active_aurora_poll(cls, context, "bake its animation")

    def execute(self, context):
        scene = context.scene
        obj = active_aurora(context)
        start = self.frame_start or scene.frame_start
        end = self.frame_end or scene.frame_end
        try:
            if any(obj.aurora.drift_kms) and not obj.aurora.drift_keyframed:
                animation.keyframe_drift(obj, scene)
            jobs = animation.plan(obj, scene, start, end, None if self.quality == "OBJECT" else self.quality)
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self._name, self._jobs = obj.name, jobs
        self._job = animation.SequenceJob(jobs, workers=self.workers or animation.default_workers())
        obj.aurora.sequence_status = f"baking frames {start}-{end}…"
        if bpy.app.background or context.window is None:
            animation.run_with_stderr_progress(self._job, obj.name)
            return self._finish(context)
        self._job.start()
        self._begin_progress(context)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancel()
            self._job.join()
            self._cleanup(context)
            return self._finish(context)
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if not self._job.done:
            state = self._job.state
            context.window_manager.progress_update(int(100 * state["fraction"]))
            frame = (
                f", frame {state['frame']} {100 * state['frame_fraction']:.0f}%" if state["frame"] is not None else ""
            )
            context.workspace.status_text_set(
                f"Aurora: {self._name} {state['done']}/{state['total']} frames ({100 * state['fraction']:.0f}%)"
                f"{frame} — Esc to cancel"
            )
            return {"RUNNING_MODAL"}
        self._cleanup(context)
        return self._finish(context)

    def _finish(self, context):
        obj = bpy.data.objects.get(self._name)
        job, jobs = self._job, self._jobs
        span = f"frames {jobs[0].frame}-{jobs[-1].frame}"
        if job.error:
            if obj is not None:
                obj.aurora.sequence_status = f"failed: {job.error}"
            self.report({"ERROR"}, f"{self._name}: {job.error}")
            return {"CANCELLED"}
        if job.cancelled:
            done = job.state["done"]
            if obj is not None:
                obj.aurora.sequence_status = f"cancelled at {done}/{len(jobs)} frames of {span}; bake again to resume"
            self.report(
                {"WARNING"},
                f"Animation bake cancelled after {done} of {len(jobs)} frames; the finished frames are kept",
            )
            return {"CANCELLED"}
        if obj is not None:
            animation.apply_sequence(obj, jobs)
            stats = job.stats or {}
            obj.aurora.sequence_status = (
                f"{span}: {len(stats.get('baked', []))} baked, "
                f"{len(stats.get('reused', [])) + len(stats.get('copied', []))} reused, "
                f"{job.seconds:.1f} s"
            )
        self.report({"INFO"}, f"Baked {self._name} {span}")
        return {"FINISHED"}
