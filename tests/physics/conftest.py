# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared fixtures of the physics tests."""

from __future__ import annotations

import dataclasses

import pytest


def _cut(table, lo_km: float, hi_km: float):
    """``table`` restricted to its nodes in [lo_km, hi_km]: the same atmosphere, a shorter range."""
    keep = (table.altitude_m >= lo_km * 1e3) & (table.altitude_m <= hi_km * 1e3)
    keep_t = (table.temperature_altitude_m >= lo_km * 1e3) & (table.temperature_altitude_m <= hi_km * 1e3)
    return dataclasses.replace(
        table,
        name=f"{table.name} {lo_km:g}-{hi_km:g} km",
        altitude_m=table.altitude_m[keep],
        n_n2=table.n_n2[keep],
        n_o2=table.n_o2[keep],
        n_o=table.n_o[keep],
        temperature_altitude_m=table.temperature_altitude_m[keep_t],
        temperature_k=table.temperature_k[keep_t],
        rho_kg_m3=None if table.rho_kg_m3 is None else table.rho_kg_m3[keep],
    )


@pytest.fixture
def cut_table():
    """``cut_table(table, lo_km, hi_km)``: an atmosphere table cut to a shorter altitude range."""
    return _cut
