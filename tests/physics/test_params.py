# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.params: range table, validation at construction, dict/TOML round trips, presets, hash."""

from __future__ import annotations

import dataclasses
import math

import pytest

from physics import params as P
from physics.params import (
    PARAMETER_RANGES,
    AuroraParams,
    BeamParams,
    FieldParams,
    GridParams,
    SheetParams,
    available_presets,
    load_preset,
    with_overrides,
)

SCALAR_KEYS = [k for k in PARAMETER_RANGES if k not in ("sheet.points_km", "sheet.arc_center_km", "sheet.drift_kms")]


def _override_key(key: str) -> str:
    return key


def test_range_table_covers_every_numeric_field_and_nothing_else():
    sections = {"field": FieldParams, "sheet": SheetParams, "beams": BeamParams, "grid": GridParams}
    fields = {"seed"}
    for name, cls in sections.items():
        for f in dataclasses.fields(cls):
            if f.name not in ("path", "spectrum", "spread", "literal"):  # choices and switches, not ranges
                fields.add(f"{name}.{f.name}")
    assert fields == set(PARAMETER_RANGES)
    for key, r in PARAMETER_RANGES.items():
        assert r.min < r.max, key
        assert r.description, key


def test_defaults_are_valid_and_round_trip():
    p = AuroraParams()
    q = AuroraParams.from_dict(p.to_dict())
    assert q == p
    assert q.parameter_hash() == p.parameter_hash()


def test_parameter_hash_is_stable_and_sensitive():
    p = AuroraParams()
    assert p.parameter_hash() == AuroraParams().parameter_hash()
    assert len(p.parameter_hash()) == 64
    q = with_overrides(p, {"sheet.thickness_km": 2.0})
    assert q.parameter_hash() != p.parameter_hash()
    # int vs float spelling of the same value gives the same hash (normalised at construction)
    assert with_overrides(p, {"sheet.thickness_km": 3}).parameter_hash() == p.parameter_hash()


@pytest.mark.parametrize("key", SCALAR_KEYS)
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), "below", "above"])
def test_every_scalar_rejects_nan_inf_and_out_of_range(key, bad):
    r = PARAMETER_RANGES[key]
    if bad == "below":
        value = r.min - (1 if isinstance(r.min, int) else max(1e-3, abs(r.min) * 1e-3))
    elif bad == "above":
        value = r.max + (1 if isinstance(r.max, int) else max(1e-3, abs(r.max) * 1e-3))
    else:
        value = bad
    over = {key: value}
    if key.startswith("field.") and key not in ("field.inclination_deg", "field.declination_deg"):
        over = {"field.latitude_deg": 69.65, "field.longitude_deg": 18.96, "field.year": 2025.0, key: value}
    with pytest.raises(ValueError) as e:
        with_overrides(AuroraParams(), over)
    msg = str(e.value)
    name = key.split(".")[-1]
    assert name in msg
    assert "valid range" in msg
    if isinstance(value, float) and math.isnan(value):
        assert "nan" in msg


@pytest.mark.parametrize("key", ["sheet.points_km", "sheet.arc_center_km"])
def test_vector_parameters_reject_nan(key):
    value = [[0.0, float("nan")], [1.0, 1.0]] if key == "sheet.points_km" else [float("inf"), 0.0]
    with pytest.raises(ValueError, match="valid range"):
        with_overrides(AuroraParams(), {key: value})


def test_message_names_parameter_value_and_range():
    with pytest.raises(ValueError) as e:
        with_overrides(AuroraParams(), {"sheets[0].thickness_km": -1})
    assert str(e.value) == "sheets[0].thickness_km = -1.0 is out of range; valid range [0, 50] km"


def test_integer_parameters_reject_fractions_and_bools():
    with pytest.raises(ValueError, match="not an integer"):
        SheetParams(points_per_wave=10.5)
    with pytest.raises(ValueError, match="not a number"):
        SheetParams(layers=True)
    assert SheetParams(points_per_wave=10.0).points_per_wave == 10


def test_unknown_keys_are_rejected():
    for d, word in (
        ({"sedd": 1}, "sedd"),
        ({"beams": {"per_pointt": 1}}, "per_pointt"),
        ({"sheets": [{"thikness_km": 1.0}]}, "thikness_km"),
    ):
        with pytest.raises(ValueError, match=word):
            AuroraParams.from_dict(d)
    with pytest.raises(ValueError, match="unknown parameter key"):
        with_overrides(AuroraParams(), {"nope.x": 1})


def test_overrides_address_one_or_every_sheet():
    base = AuroraParams(sheets=(SheetParams(), SheetParams(thickness_km=1.0)))
    every = with_overrides(base, {"sheet.wavelength_km": "80"})
    assert [s.wavelength_km for s in every.sheets] == [80.0, 80.0]
    one = with_overrides(base, {"sheets.1.wavelength_km": 90, "sheets[0].path": "arc"})
    assert [s.wavelength_km for s in one.sheets] == [60.0, 90.0]
    assert one.sheets[0].path == "arc"
    with pytest.raises(ValueError, match="sheet index 2"):
        with_overrides(base, {"sheets.2.layers": 1})


def test_cross_field_checks():
    with pytest.raises(ValueError, match="bottom_km"):
        SheetParams(top_km=100.0, bottom_km=150.0)
    with pytest.raises(ValueError, match="zero length"):
        SheetParams(points_km=((1.0, 2.0), (1.0, 2.0)))
    with pytest.raises(ValueError, match="exactly 2"):
        SheetParams(points_km=((0.0, 0.0), (1.0, 0.0), (2.0, 0.0)))
    with pytest.raises(ValueError, match="path"):
        SheetParams(path="spiral")
    with pytest.raises(ValueError, match="together"):
        FieldParams(latitude_deg=60.0)
    with pytest.raises(ValueError, match="empty"):
        AuroraParams(sheets=())


def test_polyline_and_arc_lengths():
    poly = SheetParams(path="polyline", points_km=((0, 0), (3, 4), (3, 10)))
    assert poly.length_km == pytest.approx(11.0)
    arc = SheetParams(path="arc", arc_radius_km=1000.0, arc_start_deg=170.0, arc_end_deg=190.0)
    assert arc.length_km == pytest.approx(1000.0 * math.radians(20.0))


def test_far_too_short_wavelength_is_a_clear_error():
    with pytest.raises(ValueError, match="wavelength_km"):
        SheetParams(wavelength_km=0.01)


def test_site_field_goes_through_igrf():
    f = FieldParams(latitude_deg=69.65, longitude_deg=18.96, year=2025.0)
    from physics.resolve import field_angles

    inc, dec = field_angles(f)
    assert 77.5 < inc < 79.5 and 9.0 < dec < 12.0  # Tromso, IGRF-14: :cite:`IGRF14`
    assert field_angles(FieldParams()) == (78.0, 10.0)


@pytest.mark.parametrize("name", available_presets())
def test_every_bundled_preset_loads(name):
    p = load_preset(name)
    assert isinstance(p, AuroraParams)
    assert load_preset(P.PRESETS_DIR / f"{name}.toml") == p


def test_default_preset_exists_and_is_a_folded_curtain():
    assert {"folded_curtain", "homogeneous_arc"} <= set(available_presets())
    p = load_preset("folded_curtain")
    s = p.sheets[0]
    assert s.fold_spacing_points > 0
    mid_y = 0.5 * (s.points_km[0][1] + s.points_km[-1][1])
    assert 150.0 <= mid_y <= 300.0 and 400.0 <= s.length_km <= 800.0


def test_bad_preset_files_name_the_file_and_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = 1\n[[sheets]]\nthickness_km = nan\n")
    with pytest.raises(ValueError) as e:
        load_preset(bad)
    assert "bad.toml" in str(e.value) and "sheets[0].thickness_km" in str(e.value)
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[beams]\nspeed = 3\n")
    with pytest.raises(ValueError, match="unknown.toml.*speed"):
        load_preset(unknown)
    broken = tmp_path / "broken.toml"
    broken.write_text("seed = = 1\n")
    with pytest.raises(ValueError, match="broken.toml.*invalid TOML"):
        load_preset(broken)
    with pytest.raises(ValueError, match="not found"):
        load_preset("no_such_preset")
    with pytest.raises(ValueError, match="cannot read"):
        load_preset(tmp_path / "missing.toml")


def test_spectrum_and_target_brightness_keys():
    sheet = SheetParams(spectrum="maxwellian", energy_kev=2.0, brightness_kr=10.0)
    assert sheet.spectrum_model().mean_energy_kev == pytest.approx(4.0)
    with pytest.raises(ValueError, match=r"sheet.spectrum = 'kappa' is not one of \['mono', 'maxwellian'\]"):
        SheetParams(spectrum="kappa")
    with pytest.raises(ValueError, match="brightness_kr"):
        SheetParams(brightness_kr=-1.0)
    p = with_overrides(AuroraParams(), {"sheet.spectrum": "maxwellian", "sheet.brightness_kr": 100})
    assert AuroraParams.from_dict(p.to_dict()) == p and p.sheets[0].brightness_kr == 100.0
