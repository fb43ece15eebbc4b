# SPDX-License-Identifier: GPL-3.0-or-later
"""Every N-panel setting's own minimum and maximum (and just inside them), after Blender's float32
round trip, are accepted by the physics validation; a seed beyond 32 bits is never changed silently."""

from __future__ import annotations

import importlib
import json

import bpy
import numpy as np


def module(addon, name):
    return importlib.import_module(f"{addon.__name__}.{name}")


def add():
    assert bpy.ops.aurora.add(preset="rays", quality="PREVIEW") == {"FINISHED"}
    return bpy.context.active_object


def _probe_values(rna) -> list:
    low, high = rna.hard_min, rna.hard_max
    if rna.type == "INT":
        return [low, high, low + 1, high - 1]
    inward = [np.nextafter(np.float32(low), np.float32(high)), np.nextafter(np.float32(high), np.float32(low))]
    return [low, high, *(float(v) for v in inward)]


def test_every_setting_bound_passes_the_physics_after_the_float32_round_trip(addon):
    props = module(addon, "aurora_addon.properties")
    params = module(addon, "physics.params")
    settings = add().aurora
    swept = [(name, key) for name, key, _ in props.SETTINGS] + [("brightness_kr", "sheet.brightness_kr")]
    refused = []
    for name, key in swept:
        rna = settings.bl_rna.properties[name]
        for value in _probe_values(rna):
            setattr(settings, name, value)
            shown = getattr(settings, name)  # what Blender stored: float32 for float settings
            try:
                params.check_value(key, shown)
            except ValueError as error:
                refused.append(f"{name} = {shown!r}: {error}")
    rna = settings.bl_rna.properties["drift_kms"]
    for value in (rna.hard_min, rna.hard_max):
        settings.drift_kms = (value, value)
        for component in settings.drift_kms:
            try:
                params.check_value("sheet.drift_kms", component)
            except ValueError as error:
                refused.append(f"drift_kms = {component!r}: {error}")
    assert refused == []
    assert len(swept) >= 24


def test_a_seed_beyond_32_bits_is_kept_not_clamped(addon):
    params = module(addon, "physics.params")
    obj = add()
    big = params.with_overrides(obj.aurora.base_params(), {"seed": 2**40 + 7})
    obj.aurora.params_json = json.dumps(big.to_dict())
    obj.aurora.load_settings(big)
    assert obj.aurora.seed == 2**31 - 1  # the property shows what it can hold ...
    assert obj.aurora.to_params().seed == 2**40 + 7  # ... and the bake keeps the preset's seed
    obj.aurora.seed = 12  # an edit is an edit
    assert obj.aurora.to_params().seed == 12
