# SPDX-License-Identifier: GPL-3.0-or-later
"""The merge of a preset and a user's edits (physics.edits), without bpy."""

import pytest

from physics.edits import Edits, apply_edits
from physics.params import AuroraParams, load_preset


def _two_sheets():
    data = load_preset("folded_curtain").to_dict()
    data["sheets"] = [dict(data["sheets"][0], top_km=250.0), dict(data["sheets"][0], top_km=300.0)]
    return AuroraParams.from_dict(data)


def test_no_edits_give_the_base_back():
    base = _two_sheets()
    assert apply_edits(base, Edits(spectrum=base.sheets[0].spectrum)) == base


def test_a_sheet_setting_applies_to_every_sheet_only_once_edited():
    base = _two_sheets()
    same = apply_edits(base, Edits(values={"sheet.top_km": 250.0}))
    assert [s.top_km for s in same.sheets] == [250.0, 300.0]  # shown = first sheet's: differences kept
    edited = apply_edits(base, Edits(values={"sheet.top_km": 260.0}))
    assert [s.top_km for s in edited.sheets] == [260.0, 260.0]
    # float32 rounding of a shown value is not an edit
    assert apply_edits(base, Edits(values={"sheet.top_km": 250.0 * (1 + 1e-8)})).sheets[1].top_km == 300.0


def test_section_settings_seed_and_site():
    base = load_preset("folded_curtain")
    p = apply_edits(base, Edits(values={"seed": 9, "beams.per_point": 3, "field.inclination_deg": 70.0}))
    assert (p.seed, p.beams.per_point, p.field.inclination_deg) == (9, 3, 70.0)
    sited = apply_edits(base, Edits(site=(69.65, 18.96, 2025.0)))
    assert (sited.field.latitude_deg, sited.field.longitude_deg, sited.field.year) == (69.65, 18.96, 2025.0)
    assert apply_edits(sited, Edits()).field.latitude_deg is None  # the site is cleared as a whole
    with pytest.raises(ValueError, match="field.year"):
        apply_edits(base, Edits(values={"field.year": 2020.0}))
    with pytest.raises(ValueError, match="beams.per_point"):
        apply_edits(base, Edits(values={"beams.per_point": 0}))


def test_shutter_only_for_a_moving_aurora_and_brightness_modes():
    base = load_preset("folded_curtain")
    assert apply_edits(base, Edits(shutter_s=8.0)).grid.shutter_s == base.grid.shutter_s
    moving = apply_edits(base, Edits(drift_kms=(0.0, 2.5), shutter_s=8.0))
    assert moving.grid.shutter_s == 8.0 and all(s.drift_kms == (0.0, 2.5) for s in moving.sheets)
    target = apply_edits(base, Edits(brightness_kr=100.0))
    assert all(s.brightness_kr == 100.0 for s in target.sheets)
    assert apply_edits(target, Edits()).sheets[0].brightness_kr is None  # by flux: the target goes
    assert apply_edits(base, Edits(spectrum="maxwellian")).sheets[0].spectrum == "maxwellian"


def test_camera_voxel_is_computed_on_the_merged_parameters_and_quality_comes_last():
    base = load_preset("folded_curtain")
    seen = []

    def voxel_for(params):
        seen.append(params.sheets[0].top_km)
        return 777.0

    p = apply_edits(base, Edits(values={"sheet.top_km": 240.0}), voxel_for=voxel_for)
    assert seen == [240.0] and p.grid.voxel_size_m == 777.0
    # the camera's voxels are field-aligned, at most 1448 m along B; without them the grids stay the
    # preset's cubic ones
    from physics.camera import DEFAULT_ALONG_FIELD, MAX_ALONG_FIELD_M

    assert p.grid.along_field == pytest.approx(MAX_ALONG_FIELD_M / 777.0) and p.grid.along_field < DEFAULT_ALONG_FIELD
    fine = apply_edits(base, Edits(), voxel_for=lambda params: 256.0).grid
    assert fine.voxel_size_m == 256.0 and fine.along_field == DEFAULT_ALONG_FIELD > 1.0
    kept = apply_edits(base, Edits(), voxel_for=lambda params: None).grid
    assert kept.voxel_size_m == base.grid.voxel_size_m and kept.along_field is None
    preview = apply_edits(base, Edits(), quality="PREVIEW")
    assert preview.grid.voxel_size_m > base.grid.voxel_size_m
    # A preview ignores the camera: the voxel setting 4x coarser, so the live preview's cost does
    # not grow with the render's resolution (camera voxels at 1920 px are 8x finer than the preset's).
    seen.clear()
    assert apply_edits(base, Edits(values={"sheet.top_km": 240.0}), quality="PREVIEW", voxel_for=voxel_for) == (
        apply_edits(base, Edits(values={"sheet.top_km": 240.0}), quality="PREVIEW")
    )
    assert seen == []


def test_the_cameras_along_field_edge_stops_at_its_longest():
    from physics.camera import DEFAULT_ALONG_FIELD, MAX_ALONG_FIELD_M, along_field_for_voxel

    for voxel in (100.0, 256.0, 362.0, 2.0**8.5, 724.0, 1024.0, 1448.0, 4000.0):
        along = along_field_for_voxel(voxel)
        assert 1.0 <= along <= DEFAULT_ALONG_FIELD
        # the along-field edge: four cross edges, up to the longest, never shorter than cubic
        assert voxel * along == pytest.approx(min(DEFAULT_ALONG_FIELD * voxel, max(MAX_ALONG_FIELD_M, voxel)))
    assert along_field_for_voxel((2.0**0.25) ** 38) == 2.0 and along_field_for_voxel(2.0**8.5) == DEFAULT_ALONG_FIELD
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"voxel_m .* valid range \(0, inf\)"):
            along_field_for_voxel(bad)


def test_the_cameras_voxels_finer_than_100_m_keep_the_volume_of_100_m_ones_along_b():
    # Below 100 m across (light sharper than that: the corona's rays at 1920 px) the voxels grow
    # along B by the square of the ratio, so the grids cost what 100 m x 4 ones did, until the
    # along-field edge reaches its longest; a coarser rung (the memory fallback) never holds more.
    from physics.camera import (
        DEFAULT_ALONG_FIELD,
        EQUAL_VOLUME_BELOW_M,
        MAX_ALONG_FIELD_M,
        VOXEL_BOUNDS_M,
        along_field_for_voxel,
        coarser_voxel,
    )

    floor_volume = EQUAL_VOLUME_BELOW_M**3 * DEFAULT_ALONG_FIELD
    assert along_field_for_voxel(EQUAL_VOLUME_BELOW_M) == DEFAULT_ALONG_FIELD
    assert along_field_for_voxel(64.0) * 64.0 == pytest.approx(977.0, abs=0.5)  # the corona at 1920 px
    rungs = [coarser_voxel(VOXEL_BOUNDS_M[0] / 2.0**0.5, k) for k in range(10)]  # 45 m to 152 m
    volumes = []
    for voxel in rungs:
        along = along_field_for_voxel(voxel)
        volume = voxel**3 * along
        if voxel < EQUAL_VOLUME_BELOW_M and voxel * along < MAX_ALONG_FIELD_M * 0.999:
            assert volume == pytest.approx(floor_volume, rel=1e-8)
        assert voxel * along <= MAX_ALONG_FIELD_M * (1 + 1e-9)
        volumes.append(volume)
    assert along_field_for_voxel(rungs[0]) * rungs[0] == pytest.approx(MAX_ALONG_FIELD_M)  # 45 m: capped
    assert rungs[0] ** 3 * along_field_for_voxel(rungs[0]) < 0.9 * floor_volume
    assert all(b >= a * (1 - 1e-9) for a, b in zip(volumes, volumes[1:]))  # coarser: never smaller voxels
    assert volumes[-1] > 1.5 * floor_volume  # past 100 m the volume grows again (4x along B)
    assert along_field_for_voxel(1.0) == 64.0  # the frame's own limit (physics.voxels.MAX_ALONG_FIELD)
