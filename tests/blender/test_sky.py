# SPDX-License-Identifier: GPL-3.0-or-later
"""The star sky in real renders: star places through the camera, star flux, extinction, bad input."""

from __future__ import annotations

import importlib
import math
import warnings

import bpy
import numpy as np
import pytest

SITE = (69.65, 18.96)
WHEN = "2026-12-15T21:00:00Z"


def module(addon, name):
    return importlib.import_module(f"{addon.__name__}.{name}")


def camera_at(direction_enu, lens_mm, clip_end=3.0e6):
    """A camera at the origin looking along ``direction_enu`` with its up toward the zenith."""
    import mathutils

    data = bpy.data.cameras.new("Test Camera")
    data.lens = lens_mm
    data.sensor_width = 36.0
    data.sensor_fit = "HORIZONTAL"
    data.clip_end = clip_end
    camera = bpy.data.objects.new("Test Camera", data)
    camera.rotation_euler = mathutils.Vector(-np.asarray(direction_enu)).to_track_quat("Z", "Y").to_euler()
    bpy.context.collection.objects.link(camera)
    bpy.context.scene.camera = camera
    return camera


def render(addon, tmp_path, name, resolution, samples):
    scene = bpy.context.scene
    scene_build = module(addon, "aurora_addon.scene_build")
    scene_build.configure_cycles(scene, samples=samples, resolution=resolution)
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(tmp_path / f"{name}.exr")
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(scene.render.filepath)
    width, height = resolution
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(height, width, 4)[::-1, :, :3]  # row 0 on top
    bpy.data.images.remove(image)
    return pixels


def sky_settings(scene, **overrides):
    props = scene.aurora_sky
    props.latitude_deg, props.longitude_deg = SITE
    props.time_utc = WHEN
    for key, value in overrides.items():
        setattr(props, key, value)
    return props


def bright_group(field, radius_deg=8.0):
    """The bright star (V < 2.5, altitude > 20°) with the most V < 3.5 neighbours within ``radius_deg``."""
    bright = np.flatnonzero((field["v_mag"] < 2.5) & (field["altitude_deg"] > 20.0))
    candidates = np.flatnonzero(field["v_mag"] < 3.5)
    best, best_members = None, []
    for index in bright:
        cos = field["enu"][candidates] @ field["enu"][index]
        members = candidates[cos > math.cos(math.radians(radius_deg))]
        if len(members) > len(best_members):
            best, best_members = index, members
    return best, best_members


def project(scene, camera, enu, resolution):
    """Pixel (column, row from the top) of a direction through the scene camera."""
    import mathutils
    from bpy_extras.object_utils import world_to_camera_view

    co = world_to_camera_view(scene, camera, mathutils.Vector(tuple(enu * 1.0e6)))
    width, height = resolution
    return co.x * width - 0.5, (1.0 - co.y) * height - 0.5


def centroid(pixels, column, row, half=3):
    luminance = pixels @ np.array([0.2126, 0.7152, 0.0722])
    c0, r0 = int(round(column)), int(round(row))
    window = luminance[r0 - half : r0 + half + 1, c0 - half : c0 + half + 1]
    window = window - np.median(luminance)
    window = np.clip(window, 0.0, None)
    rows, cols = np.mgrid[r0 - half : r0 + half + 1, c0 - half : c0 + half + 1]
    total = window.sum()
    return (cols * window).sum() / total, (rows * window).sum() / total, total


def astropy_direction(hip_index_fields, catalogue_fields):
    """Independent apparent place (astropy, with refraction) of catalogue stars, or None."""
    try:
        from astropy.utils import iers
    except ImportError:
        return None
    iers.conf.auto_download = False
    iers.conf.iers_degraded_accuracy = "ignore"
    import astropy.units as u
    from astropy.coordinates import AltAz, EarthLocation, SkyCoord
    from astropy.time import Time

    ra, dec, pmra, pmdec = catalogue_fields
    t = Time(WHEN.rstrip("Z"), scale="utc")
    coords = SkyCoord(
        ra=ra * u.rad,
        dec=dec * u.rad,
        pm_ra_cosdec=pmra * u.mas / u.yr,
        pm_dec=pmdec * u.mas / u.yr,
        distance=1e6 * u.pc,
        obstime=Time(1991.25, format="jyear"),
        frame="icrs",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        frame = AltAz(
            obstime=t,
            location=EarthLocation(lat=SITE[0] * u.deg, lon=SITE[1] * u.deg, height=0 * u.m),
            pressure=1010 * u.hPa,
            temperature=-10 * u.deg_C,
            relative_humidity=0.3,
            obswl=0.55 * u.micron,
        )
        altaz = coords.apply_space_motion(new_obstime=t).transform_to(frame)
    alt, az = np.radians(altaz.alt.deg), np.radians(altaz.az.deg)
    return np.stack([np.cos(alt) * np.sin(az), np.cos(alt) * np.cos(az), np.sin(alt)], axis=-1)


def test_star_images_land_on_their_apparent_places(addon, tmp_path):
    scene = bpy.context.scene
    sky = module(addon, "aurora_addon.sky")
    stars = module(addon, "physics.stars")
    astronomy = module(addon, "physics.astronomy")
    props = sky_settings(scene, sky_zenith_luminance=0.0, star_size_px=1.0)
    field = sky.star_field(scene, astronomy.parse_utc(WHEN))
    centre, members = bright_group(field)
    assert len(members) >= 3
    resolution = (240, 160)
    camera = camera_at(field["enu"][centre], lens_mm=100.0)  # 36 mm / 100 mm / 240 px: 0.086° per pixel
    pixel_deg = math.degrees(2 * math.atan(18.0 / 100.0)) / resolution[0]
    assert pixel_deg <= 0.1
    scene.render.resolution_x, scene.render.resolution_y = resolution  # star disks are sized for it
    sky.build_sky(scene)
    pixels = render(addon, tmp_path, "places", resolution, samples=32)

    catalogue = stars.load_catalogue()
    rows = [int(np.flatnonzero(catalogue.hip == hip)[0]) for hip in field["hip"][members]]
    oracle = astropy_direction(
        None,
        (catalogue.ra_rad[rows], catalogue.dec_rad[rows], catalogue.pm_ra_masyr[rows], catalogue.pm_dec_masyr[rows]),
    )
    expected_dirs = oracle if oracle is not None else field["enu"][members]
    checked = 0
    for enu in expected_dirs:
        column, row = project(scene, camera, enu, resolution)
        if not (4 <= column < resolution[0] - 4 and 4 <= row < resolution[1] - 4):
            continue
        cx, cy, _flux = centroid(pixels, column, row)
        assert math.hypot(cx - column, cy - row) < 1.5, (cx, cy, column, row)
        checked += 1
    assert checked >= 3
    assert props.use_extinction


def star_flux(addon, tmp_path, name, lens_mm, resolution, star_enu, star_size_px, samples=128):
    """Summed image flux of the star at the frame's centre, in lx (pixel sums × pixel solid angle / gain)."""
    scene = bpy.context.scene
    sky = module(addon, "aurora_addon.sky")
    scene_build = module(addon, "aurora_addon.scene_build")
    for obj in [o for o in bpy.data.objects if o.type == "CAMERA"]:
        bpy.data.objects.remove(obj)
    camera_at(star_enu, lens_mm=lens_mm)
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.aurora_sky.star_size_px = star_size_px
    sky.build_sky(scene)
    pixels = render(addon, tmp_path, name, resolution, samples=samples)
    width, height = resolution
    pixel_rad = 36.0 / lens_mm / width  # focal-plane pixel over the focal length, at the centre
    _cx, _cy, total = centroid(pixels, width / 2 - 0.5, height / 2 - 0.5, half=5)
    return total * pixel_rad**2 / scene_build.exposure_gain(scene)


def test_star_flux_is_independent_of_resolution_and_lens(addon, tmp_path):
    scene = bpy.context.scene
    sky = module(addon, "aurora_addon.sky")
    astronomy = module(addon, "physics.astronomy")
    sky_settings(scene, sky_zenith_luminance=0.0, star_limit_v=2.0)
    field = sky.star_field(scene, astronomy.parse_utc(WHEN))
    high = np.flatnonzero(field["altitude_deg"] > 25.0)
    brightest = high[np.argmin(field["v_mag"][high])]
    target = field["enu"][brightest]
    expected = field["illuminance_lx"][brightest]
    # Disks of 1.5 and 2.5 px radius: the images differ in size and shape, the flux must not.
    fluxes = {
        "100mm 96px": star_flux(addon, tmp_path, "a", 100.0, (96, 64), target, 1.5),
        "100mm 160px": star_flux(addon, tmp_path, "b", 100.0, (160, 106), target, 1.5),
        "50mm 96px": star_flux(addon, tmp_path, "c", 50.0, (96, 64), target, 2.5),
    }
    values = np.array(list(fluxes.values()))
    assert values.max() / values.min() < 1.05, fluxes
    # And the flux is the star's illuminance after extinction (no other light in the frame).
    assert values.mean() == pytest.approx(expected, rel=0.05), fluxes


def test_extinction_dims_a_slab_at_ten_degrees_by_the_expected_factor(addon, tmp_path):
    calibration = importlib.import_module("test_calibration")
    scene = bpy.context.scene
    extinction = module(addon, "physics.extinction")
    scene_build = module(addon, "aurora_addon.scene_build")
    sky = module(addon, "aurora_addon.sky")
    path = tmp_path / "slab.vdb"
    calibration.write_slab(addon, path, 1, 3.0e5)
    scene.aurora_sky.use_extinction = True
    obj = scene_build.create_aurora_object(bpy.context, path, name="Slab")
    elevation = 10.0
    obj.rotation_euler = (math.radians(elevation), 0.0, 0.0)  # the slab at +Y tilts up to 10° elevation
    direction = np.array([0.0, math.cos(math.radians(elevation)), math.sin(math.radians(elevation))])
    camera = camera_at(direction, lens_mm=200.0, clip_end=1e6)
    scene.world = bpy.data.worlds.new("Black")
    if scene.world.node_tree is not None:
        scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world.color = (0.0, 0.0, 0.0)
    resolution = (16, 24)
    dimmed = render(addon, tmp_path, "on", resolution, samples=16)
    scene.aurora_sky.use_extinction = False  # the update rewrites k in the material
    clear = render(addon, tmp_path, "off", resolution, samples=16)
    ratio = dimmed[..., 1].mean(axis=1) / clear[..., 1].mean(axis=1)  # per image row
    # Each row looks at its own elevation: the expected factor per row.
    k = sky.line_k_for(scene, use_extinction=True)[1]
    rows = np.arange(resolution[1])
    pixel = 36.0 / 200.0 / resolution[0]
    row_elevation = elevation + np.degrees(np.arctan((resolution[1] / 2 - 0.5 - rows) * pixel))
    expected = extinction.transmittance(row_elevation, k_mag=k)
    assert extinction.transmittance(elevation, k_mag=k) == pytest.approx(10 ** (-0.4 * k * 5.586), rel=1e-3)
    central = slice(4, resolution[1] - 4)
    assert ratio[central] == pytest.approx(expected[central], rel=0.02)
    assert camera is scene.camera


def count_blocks():
    return {
        name: len(getattr(bpy.data, name))
        for name in ("objects", "meshes", "materials", "worlds", "lights", "collections")
    }


def test_bad_site_time_or_catalogue_builds_nothing(addon, tmp_path, monkeypatch):
    scene = bpy.context.scene
    sky = module(addon, "aurora_addon.sky")
    stars = module(addon, "physics.stars")
    sky_settings(scene)
    before = count_blocks()
    scene.aurora_sky.time_utc = "2026-02-30T25:00"
    with pytest.raises(ValueError, match="time_utc"):
        sky.build_sky(scene)
    with pytest.raises(RuntimeError, match="time_utc"):  # the operator's report, raised in background mode
        bpy.ops.aurora.add_star_sky()
    assert count_blocks() == before
    scene.aurora_sky.time_utc = WHEN
    scene.aurora_sky.latitude_deg = 123.0  # the property clamps to its ±90° range
    assert scene.aurora_sky.latitude_deg == 90.0
    monkeypatch.setattr(stars, "CATALOGUE_PATH", tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="star catalogue file .*missing.npz is missing"):
        sky.build_sky(scene)
    assert count_blocks() == before


def test_rebuild_replaces_only_its_own_datablocks_and_the_moon_comes_up(addon):
    scene = bpy.context.scene
    sky = module(addon, "aurora_addon.sky")
    mine = bpy.data.objects.new("User Empty", None)
    scene.collection.objects.link(mine)
    user_world = bpy.data.worlds.new("User World")
    scene.world = user_world
    sky_settings(scene, use_moon=True, time_utc="2026-12-24T21:00:00Z")  # a waxing gibbous moon, high
    assert bpy.ops.aurora.add_star_sky() == {"FINISHED"}
    first = count_blocks()
    stars = next(o for o in bpy.data.objects if o.get(sky.SKY_TAG) == "stars")
    assert stars["aurora_star_count"] > 2500  # about half of the V <= 6.5 sky is up
    moon = next(o for o in bpy.data.objects if o.get(sky.SKY_TAG) == "moon")
    lamp = next(o for o in bpy.data.objects if o.get(sky.SKY_TAG) == "moonlight")
    assert lamp.data[sky.ILLUMINANCE_KEY] > 0.01  # lx: a gibbous moon
    assert np.linalg.norm(moon.location) > 1e6
    assert bpy.ops.aurora.add_star_sky() == {"FINISHED"}
    assert count_blocks() == first
    assert mine.name in bpy.data.objects and user_world.name in bpy.data.worlds
    assert user_world.use_fake_user  # it was the scene's world: kept for the artist to switch back
    assert scene.world.get(sky.SKY_TAG) == "world"


def test_polaris_in_the_built_sky_stands_at_the_site_latitude(addon):
    """Polaris circles the pole at 0.63°; at 02:30 UTC on 2026-12-16 it is near H = +6 h at Tromsø."""
    scene = bpy.context.scene
    sky = module(addon, "aurora_addon.sky")
    sky_settings(scene, time_utc="2026-12-16T02:30:00Z")
    sky.build_sky(scene)
    mesh = next(o for o in bpy.data.objects if o.get(sky.SKY_TAG) == "stars").data
    hip = np.zeros(len(mesh.polygons), dtype=np.int32)
    mesh.attributes["hip"].data.foreach_get("value", hip)
    face = mesh.polygons[int(np.flatnonzero(hip == 11767)[0])]
    centre = np.array(face.center)
    altitude = math.degrees(math.asin(centre[2] / np.linalg.norm(centre)))
    assert altitude == pytest.approx(SITE[0], abs=0.3)


def test_expose_for_aurora_meters_the_aurora_to_the_chosen_level(addon):
    scene = bpy.context.scene
    operators_sky = module(addon, "operators.sky")
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    assert bpy.ops.aurora.add(preset="folded_curtain", quality="PREVIEW") == {"FINISHED"}
    assert bpy.ops.aurora.add_star_sky() == {"FINISHED"}
    iso, f_number, shutter = scene.aurora.iso, scene.aurora.f_number, scene.aurora.shutter_s
    strength = scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value
    first = operators_sky.meter_aurora(scene, width=64)
    assert bpy.ops.aurora.expose_for_aurora(target=0.5, width=64) == {"FINISHED"}
    assert (scene.aurora.iso, scene.aurora.f_number) == (iso, f_number)
    assert scene.aurora.shutter_s == pytest.approx(shutter * 0.5 / first, rel=0.15)
    assert operators_sky.meter_aurora(scene, width=64) == pytest.approx(0.5, rel=0.15)  # an 8-sample meter
    # The metering render leaves the scene as it was (sky strength rescaled by the new gain only).
    gain_ratio = scene.aurora.shutter_s / shutter
    assert scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value == pytest.approx(
        strength * gain_ratio, rel=1e-5
    )
    assert all(not o.hide_render for o in scene.objects)
    assert bpy.ops.aurora.expose_for_aurora(target=1.0, adjust="ISO", width=64) == {"FINISHED"}
    assert scene.aurora.shutter_s == pytest.approx(shutter * gain_ratio)


def test_expose_for_aurora_without_aurora_says_so(addon):
    camera_at((0.0, 1.0, 0.3), lens_mm=24.0)
    sky_settings(bpy.context.scene, use_stars=False)
    shutter = bpy.context.scene.aurora.shutter_s
    with pytest.raises(RuntimeError, match="no aurora in the camera's view"):
        bpy.ops.aurora.expose_for_aurora(width=16)
    assert bpy.context.scene.aurora.shutter_s == shutter


def test_exposure_rig_puts_one_gain_on_aurora_sky_and_moonlight(addon):
    scene = bpy.context.scene
    sky = module(addon, "aurora_addon.sky")
    scene_build = module(addon, "aurora_addon.scene_build")
    camera_at((0.0, 1.0, 0.3), lens_mm=24.0)
    sky_settings(scene, use_moon=True, time_utc="2026-12-24T21:00:00Z")
    sky.build_sky(scene)
    scene.aurora.iso = 800.0
    assert bpy.ops.aurora.exposure_rig() == {"FINISHED"}
    gain = scene_build.exposure_gain(scene)
    assert scene.view_settings.view_transform == "AgX"
    # The night photographer's white balance, a view setting (the scene-linear render is untouched).
    assert scene.view_settings.use_white_balance
    assert scene.view_settings.white_balance_temperature == pytest.approx(4000.0)
    assert scene.camera.data.dof.aperture_fstop == pytest.approx(scene.aurora.f_number)
    for material in (m for m in bpy.data.materials if m.get(sky.SKY_TAG)):
        assert material.node_tree.nodes[scene_build.EXPOSURE_NODE].outputs[0].default_value == pytest.approx(gain)
    lamp = next(o for o in bpy.data.objects if o.get(sky.SKY_TAG) == "moonlight").data
    assert lamp.energy == pytest.approx(lamp[sky.ILLUMINANCE_KEY] * gain)
    world = scene.world
    assert world.node_tree.nodes["Background"].inputs["Strength"].default_value == pytest.approx(
        world[scene_build.SKY_LUMINANCE_KEY] * gain
    )
