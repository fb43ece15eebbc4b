# SPDX-License-Identifier: GPL-3.0-or-later
"""Writing presets: the parameter dict of :meth:`physics.params.AuroraParams.to_dict` as TOML.

Python reads TOML (``tomllib``) but does not write it; presets need only scalars, lists,
tables and arrays of tables, so this small writer covers exactly that.
"""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["dumps"]


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"cannot write non-finite value {value!r} to a preset")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a valid TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(item) for item in value) + "]"
    raise ValueError(f"cannot write {type(value).__name__} value {value!r} to a preset")


def dumps(data: dict[str, Any], header: str = "") -> str:
    """TOML text of a nested dict: top-level scalars, then tables, then arrays of tables.

    Examples
    --------
    >>> print(dumps({"seed": 1, "grid": {"voxel_size_m": 500.0}, "sheets": [{"layers": 2}]}))
    seed = 1
    <BLANKLINE>
    [grid]
    voxel_size_m = 500.0
    <BLANKLINE>
    [[sheets]]
    layers = 2
    <BLANKLINE>
    """
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    tables, arrays = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, (list, tuple)) and value and all(isinstance(v, dict) for v in value):
            arrays.append((key, value))
        else:
            lines.append(f"{key} = {_value(value)}")
    for key, table in tables:
        lines += ["", f"[{key}]"] + [f"{k} = {_value(v)}" for k, v in table.items()]
    for key, items in arrays:
        for item in items:
            lines += ["", f"[[{key}]]"] + [f"{k} = {_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"
