# SPDX-License-Identifier: GPL-3.0-or-later
"""Turning presets toward a camera heading, and writing presets back as TOML."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from physics import placement, quality, tomlio
from physics.params import AuroraParams, available_presets, load_preset


@pytest.mark.parametrize("name", available_presets())
def test_every_preset_round_trips_through_toml(name):
    params = load_preset(name)
    assert AuroraParams.from_dict(tomllib.loads(tomlio.dumps(params.to_dict(), header="a\nb"))) == params


def test_writer_rejects_what_toml_cannot_hold():
    with pytest.raises(ValueError, match="non-finite"):
        tomlio.dumps({"seed": math.nan})
    with pytest.raises(ValueError, match="cannot write"):
        tomlio.dumps({"seed": object()})
    assert tomllib.loads(tomlio.dumps({"name": 'a "quoted" \\ name'}))["name"] == 'a "quoted" \\ name'


@pytest.mark.parametrize("bearing", [0.0, 90.0, -135.0, 359.0, 720.0])
def test_facing_turns_sheets_about_the_observer_and_keeps_the_field(bearing):
    params = load_preset("folded_curtain")
    turned = placement.facing(params, bearing)
    assert turned.field == params.field and turned.beams == params.beams
    before = np.array(params.sheets[0].points_km)
    after = np.array(turned.sheets[0].points_km)
    np.testing.assert_allclose(np.linalg.norm(after, axis=1), np.linalg.norm(before, axis=1))
    centre_bearing = math.degrees(math.atan2(*after.mean(axis=0)))
    assert (centre_bearing - bearing + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-9)
    sheet, turned_sheet = params.sheets[0], turned.sheets[0]
    assert turned_sheet.arc_end_deg - turned_sheet.arc_start_deg == pytest.approx(
        sheet.arc_end_deg - sheet.arc_start_deg
    )


@pytest.mark.parametrize("bearing", [90.0, -135.0])
def test_facing_turns_the_drift_with_the_sheets(bearing):
    # drifting_arc drifts south, toward the observer; turned to face the camera it must still
    # drift toward the observer (along -centre), at the same speed, and its curls keep their speed.
    params = load_preset("drifting_arc")
    turned = placement.facing(params, bearing)
    for sheet, turned_sheet in zip(params.sheets, turned.sheets):
        drift = np.array(turned_sheet.drift_kms)
        assert np.linalg.norm(drift) == pytest.approx(np.linalg.norm(sheet.drift_kms), rel=1e-12)
        centre = np.array(turned_sheet.points_km).mean(axis=0)
        np.testing.assert_allclose(drift / np.linalg.norm(drift), -centre / np.linalg.norm(centre), atol=1e-9)
        assert turned_sheet.curl_speed_kms == sheet.curl_speed_kms


def test_facing_rejects_a_non_finite_bearing():
    with pytest.raises(ValueError, match="bearing_deg"):
        placement.facing(load_preset("folded_curtain"), math.inf)


def test_overhead_forms_stay_with_the_field_and_curtains_turn():
    corona = load_preset("corona")
    assert placement.is_overhead(corona) and placement.placed_for_camera(corona, 190.0) == corona
    curtain = load_preset("folded_curtain")
    assert not placement.is_overhead(curtain)
    assert placement.placed_for_camera(curtain, 90.0) == placement.facing(curtain, 90.0)


def test_quality_preview_is_coarser_and_bad_names_are_refused():
    params = load_preset("folded_curtain")
    assert quality.at_quality(params, "FINAL") is params
    preview = quality.at_quality(params, "PREVIEW")
    assert preview.grid.voxel_size_m == 4 * params.grid.voxel_size_m and preview.beams.per_point == 1
    assert params.grid.spread and not preview.grid.spread
    with pytest.raises(ValueError, match="PREVIEW, FINAL"):
        quality.at_quality(params, "ULTRA")


def test_camera_voxel_size_is_the_pixel_footprint_at_the_nearest_emission():
    from physics import camera

    params = load_preset("folded_curtain")  # the curtain's nearest point: x = 0, y = 200 km, 100 km up
    distance = camera.nearest_emission_distance_m(params, (0.0, 0.0, 2.0))
    assert distance == pytest.approx(math.hypot(200e3, 100e3), rel=0.02)
    angle = camera.pixel_angle_rad(16.0, 36.0, 960)
    voxel = camera.voxel_size_for_camera(params, (0.0, 0.0, 2.0), angle, pixels_per_voxel=1.0)
    assert voxel <= distance * angle < voxel * 2.0**0.25  # snapped down to the quarter-octave ladder
    default = camera.voxel_size_for_camera(params, (0.0, 0.0, 2.0), angle)
    assert default <= camera.DEFAULT_PIXELS_PER_VOXEL * distance * angle < default * 2.0**0.25
    assert camera.voxel_size_for_camera(params, (0.0, 0.0, 2.0), camera.pixel_angle_rad(16.0, 36.0, 12)) == 4000.0
    assert camera.voxel_size_for_camera(params, (0.0, 0.0, 2.0), angle / 1e3) == camera.VOXEL_BOUNDS_M[0] == 64.0
    with pytest.raises(ValueError, match="width_px"):
        camera.pixel_angle_rad(16.0, 36.0, 0)
    with pytest.raises(ValueError, match="pixels_per_voxel"):
        camera.voxel_size_for_camera(params, (0.0, 0.0, 2.0), angle, pixels_per_voxel=math.nan)


def test_spread_switch_must_be_a_boolean():
    from physics.params import with_overrides

    with pytest.raises(ValueError, match="grid.spread"):
        with_overrides(load_preset("folded_curtain"), {"grid.spread": "yes"})


@pytest.mark.parametrize("theta_deg", [0.5, 12.0, 45.0, 80.0])
def test_fisheye_pixel_angle_is_the_equisolid_projections_pixel(theta_deg):
    # The pixel's angular sides measured through the layer's equisolid projection (which matches
    # Cycles', tests/physics/test_forward.py): their geometric mean is the pixel angle everywhere.
    from physics import camera, forward

    lens, width = 7.16, 960
    cam = forward.LayerCamera(
        width, 540, forward=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0), projection="FISHEYE_EQUISOLID", fisheye_lens_mm=lens
    )
    theta, step, phi = math.radians(theta_deg), 1e-5, 0.7

    def direction(t, p):
        return np.array([[math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]])

    def pixels(a, b):
        pa, pb = cam.project(direction(*a) * 1e5), cam.project(direction(*b) * 1e5)
        return math.hypot(float(pb[0][0] - pa[0][0]), float(pb[1][0] - pa[1][0]))

    radial = step / pixels((theta, phi), (theta + step, phi))  # radians per pixel along the radius
    tangential = step * math.sin(theta) / pixels((theta, phi), (theta, phi + step))
    angle = camera.fisheye_pixel_angle_rad(lens, 36.0, width)
    assert math.sqrt(radial * tangential) == pytest.approx(angle, rel=1e-4)
    assert radial == pytest.approx(angle / math.cos(theta / 2), rel=1e-4)  # equisolid, not equidistant
    with pytest.raises(ValueError, match="fisheye_lens_mm"):
        camera.fisheye_pixel_angle_rad(0.0, 36.0, width)


def test_the_all_sky_camera_gives_the_corona_voxels_of_its_pixel_footprint():
    # The corona seen by the Scene panel's all-sky fisheye at 960 px: at its nearest emission, 113 km
    # away, a pixel spans 592 m (the preset's 1 km voxels were what the Final bake fell back to).
    # Its rays (σ = 176 m) are sharper than a third of that, so the voxels work from 3/4 of the
    # footprint: 2/3 of 444 m snaps down the quarter-octave ladder to 2^8 m (bench/converge.py
    # --camera fisheye: 1.38 % voxel error, where 2/3 of the footprint itself, 362 m, gave 2.96 %).
    from physics import camera

    corona = load_preset("corona")
    angle = camera.fisheye_pixel_angle_rad(10.125 / (2.0 * math.sin(math.pi / 4)), 36.0, 960)
    distance = camera.nearest_emission_distance_m(corona, (0.0, 0.0, 2.0))
    assert 100e3 < distance < 120e3
    assert camera.lateral_spread_m(corona) < camera.SHARP_SPREAD_FOOTPRINTS * distance * angle
    assert camera.voxel_footprint_m(corona, (0.0, 0.0, 2.0), angle) == pytest.approx(0.75 * distance * angle)
    voxel = camera.voxel_size_for_camera(corona, (0.0, 0.0, 2.0), angle)
    assert voxel == pytest.approx(2.0**8) and voxel <= camera.DEFAULT_PIXELS_PER_VOXEL * 0.75 * distance * angle
    # Twice the pixels: 296 m pixels, σ over a third of them: the footprint itself, 2/3 of it 2^7.5 m.
    assert camera.voxel_footprint_m(corona, (0.0, 0.0, 2.0), angle / 2) == pytest.approx(distance * angle / 2)
    assert camera.voxel_size_for_camera(corona, (0.0, 0.0, 2.0), angle / 2) == pytest.approx(2.0**7.5)


@pytest.mark.parametrize("name", ["corona", "folded_curtain", "rayed_arc"])
def test_the_cameras_lateral_spread_is_the_one_the_walks_nodes_follow(name):
    # nodes_per_step gives 1 node below σ / voxel = 1/4 and 2 above: the σ at which it switches is
    # the one the camera's sharp-light rule compares with the footprint.
    from physics import beams, camera

    params = load_preset(name)
    sigma = camera.lateral_spread_m(params)
    sheet = min(beams.plan(params)[1], key=lambda p: float(p.L.max()) * p.dt**0.5)  # the sharpest sheet
    L, dt, cone = float(sheet.L.max()), sheet.dt, params.beams.loss_cone_deg
    assert beams.nodes_per_step(L, dt, cone, 4.0 * sigma * 1.001) == 1
    assert beams.nodes_per_step(L, dt, cone, 4.0 * sigma * 0.999) == 2
