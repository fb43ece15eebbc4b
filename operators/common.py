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
