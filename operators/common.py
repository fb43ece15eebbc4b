# SPDX-License-Identifier: GPL-3.0-or-later
"""Checks shared by the operators (Node Wrangler's ``nw_check`` habit)."""

from __future__ import annotations

from ..aurora_addon.baking import active_aurora


def object_mode_poll(cls, context, action: str) -> bool:
    """True in Object Mode with a scene and collection; else says why the operator is disabled."""
    if context.mode != "OBJECT":
        cls.poll_message_set(f"Switch to Object Mode to {action}")
        return False
    return context.scene is not None and context.collection is not None


def active_aurora_poll(cls, context, action: str) -> bool:
    """True with an aurora object active; else says why the operator is disabled."""
    if active_aurora(context) is None:
        cls.poll_message_set(f"Select an aurora object to {action}")
        return False
    return True


class ModalProgress:
    """The progress bar, 0.1 s timer and status text of a modal operator that polls a worker job."""

    _timer = None

    def _begin_progress(self, context) -> None:
        window_manager = context.window_manager
        window_manager.progress_begin(0, 100)
        self._timer = window_manager.event_timer_add(0.1, window=context.window)

    def _cleanup(self, context) -> None:
        window_manager = context.window_manager
        if self._timer is not None:
            window_manager.event_timer_remove(self._timer)
            self._timer = None
        window_manager.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)
