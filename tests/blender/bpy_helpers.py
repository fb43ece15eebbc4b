# SPDX-License-Identifier: GPL-3.0-or-later
"""Helpers shared by the bpy tests (plain module: test files import it by name)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def run_python(*args, timeout=600, env=None):
    """Run this interpreter on a script in a fresh process (own bpy, own user folder)."""
    full_env = {**os.environ, **(env or {})}
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=timeout, env=full_env, cwd=REPO
    )
