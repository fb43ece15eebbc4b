# SPDX-License-Identifier: GPL-3.0-or-later
"""``aurora.render_layer``: the aurora layer of this frame or the frame range, then the composite.

The numpy work runs in :class:`~..aurora_addon.layer.LayerJob` (worker processes, no bpy in the
thread); a 0.1 s timer shows progress; Esc cancels (layer images already written stay). A camera
the layer cannot image is reported and the aurora stays a Cycles volume (nothing is changed).
"""

from __future__ import annotations

import sys

import bpy
from bpy.props import BoolProperty

from ..aurora_addon import baking, layer
from .common import ModalProgress


class AURORA_OT_render_layer(ModalProgress, bpy.types.Operator):
    """Image the baked auroras for the scene camera without noise and composite them over the Cycles scene"""

    bl_idname = "aurora.render_layer"
    bl_label = "Render Aurora Layer"
    bl_options = {"REGISTER"}

    animation: BoolProperty(
        name="Frame Range", description="Every frame of the scene's range, not only this one", default=False
    )

    @classmethod
    def poll(cls, context):
        if context.scene is None or not baking.aurora_objects(context.scene):
            cls.poll_message_set("The scene has no aurora objects")
            return False
        return True

    def _refuse(self, context, error) -> set:
        layer.restore_cycles(context.scene)
        context.scene.aurora.use_aurora_layer = False
        self.report({"ERROR"}, f"{error}; the aurora is rendered by Cycles instead")
        return {"CANCELLED"}

    def execute(self, context):
        scene = context.scene
        first = scene.frame_current
        self._frames = list(range(scene.frame_start, scene.frame_end + 1)) if self.animation else [first]
        self._pending = list(self._frames)
        self._workers = layer.workers_for(scene)
        try:
            layer.layer_camera(scene)
        except layer.LayerUnsupported as error:
            return self._refuse(context, error)
        if bpy.app.background or context.window is None:
            for frame in self._pending:
                try:
                    layer.frame_layer(scene, frame, workers=self._workers, progress=_stderr_progress(frame))
                except (ValueError, OSError) as error:
                    return self._refuse(context, error)
            scene.frame_set(first)
            return self._finish(context)
        self._first = first
        try:
            self._job = self._next_job(context)
        except (ValueError, OSError) as error:
            return self._refuse(context, error)
        self._begin_progress(context)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _next_job(self, context):
        scene = context.scene
        frame = self._pending[0]
        if scene.frame_current != frame:
            scene.frame_set(frame)
        return layer.LayerJob(layer.LayerInputs(scene), frame, self._workers).start()

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancel()
            self._job.join()
            self._cleanup(context)
            self.report({"WARNING"}, "Aurora layer cancelled; layer images already written are kept")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        job = self._job
        if not job.done:
            done = len(self._frames) - len(self._pending)
            context.window_manager.progress_update(int(100 * (done + job.progress) / len(self._frames)))
            context.workspace.status_text_set(
                f"Aurora layer: frame {job.frame} {100 * job.progress:.0f}% ({job.message}) — Esc to cancel"
            )
            return {"RUNNING_MODAL"}
        if job.error or job.pixels is None:
            self._cleanup(context)
            return self._refuse(context, job.error or "the layer stopped")
        layer.write_exr(job.pixels, layer.layer_path(context.scene, job.frame))
        self._pending.pop(0)
        if self._pending:
            self._job = self._next_job(context)
            return {"RUNNING_MODAL"}
        self._cleanup(context)
        return self._finish(context)

    def _cleanup(self, context):
        super()._cleanup(context)
        if context.scene.frame_current != getattr(self, "_first", context.scene.frame_current):
            context.scene.frame_set(self._first)

    def _finish(self, context):
        layer.use_layer(context.scene, self._frames)
        count = len(self._frames)
        self.report({"INFO"}, f"Aurora layer: {count} frame{'s' if count != 1 else ''}; F12 composites it over Cycles")
        return {"FINISHED"}


def _stderr_progress(frame: int):
    last = [-25]

    def report(fraction, message):
        percent = int(100 * fraction)
        if percent - last[0] >= 25 or percent == 100:
            print(f"aurora layer frame {frame}: {percent:3d}% {message}", file=sys.stderr, flush=True)
            last[0] = percent

    return report
