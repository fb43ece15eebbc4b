# SPDX-License-Identifier: GPL-3.0-or-later
"""Every built-in preset bakes at preview quality and shows aurora in the default scene, and renders
what its grids hold (against the noise-free line of sight of the same grids, under a black sky);
the corona's rays converge on the magnetic zenith by perspective alone."""

from __future__ import annotations

import importlib

import bpy
import numpy as np
import pytest
from bpy_helpers import REPO
from mathutils import Vector

PRESETS = sorted(p.stem for p in (REPO / "presets").glob("*.toml"))
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def module(addon, name):
    return importlib.import_module(f"{addon.__name__}.{name}")


def aim_camera(direction, lens_mm, size):
    """A camera at the observer looking along ``direction`` (world), returned as the scene camera."""
    data = bpy.data.cameras.new("Test Camera")
    data.lens, data.sensor_width, data.clip_end = lens_mm, 36.0, 3.0e6
    camera = bpy.data.objects.new("Test Camera", data)
    camera.location = (0.0, 0.0, 2.0)
    camera.rotation_euler = Vector(direction).to_track_quat("-Z", "Y").to_euler()
    bpy.context.collection.objects.link(camera)
    scene = bpy.context.scene
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    return camera


def render_pixels(scene, path):
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path))
    width, height = image.size
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(height, width, 4)[::-1, :, :3]
    bpy.data.images.remove(image)
    return pixels


@pytest.mark.parametrize("preset", PRESETS)
def test_preset_with_default_options_bakes_at_preview_quality_and_shows_aurora(addon, tmp_path, preset):
    """render.py's defaults: the boreal forest scene and its automatic camera (14 mm north, or the
    all-sky fisheye for an overhead form such as the corona); the aurora must be in the frame."""
    import render  # scripts/ (conftest puts it on the path)

    scene = bpy.context.scene
    scene.aurora_landscape.camera = render.camera_preset("auto", [preset])
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    assert bpy.ops.aurora.add(preset=preset, quality="PREVIEW") == {"FINISHED"}
    obj = bpy.context.active_object
    # Baking again at preview quality reuses that bake unless the settings say otherwise (a
    # moving aurora's exposure blur follows the scene's shutter): then it bakes what they say.
    assert bpy.ops.aurora.bake(quality="PREVIEW") == {"FINISHED"}
    assert obj.aurora.parameter_hash == obj.aurora.to_params("PREVIEW").parameter_hash()
    module(addon, "aurora_addon.scene_build").configure_cycles(scene, samples=4, resolution=(96, 54))
    with_aurora = render_pixels(scene, tmp_path / f"{preset}.exr")
    obj.hide_render = True
    without = render_pixels(scene, tmp_path / f"{preset}_dark.exr")
    assert np.all(np.isfinite(with_aurora))
    # Aurora pixels: green light well above the night scene behind them (sky, stars, snow, trees).
    excess = (with_aurora - without)[..., 1]
    aurora = excess > np.maximum(0.5 * (without @ LUMINANCE), 1e-3)
    assert aurora.sum() >= 5, f"{preset}: no aurora in the default frame (max excess {excess.max():.2e})"


# Measured on the eleven presets (4 samples, 48 x 27 px; Blender 5.3): totals within 1.8 % of the line of
# sight, relative L2 0.08-0.30 (sample noise, and Cycles' 1.5 px Blackman-Harris pixel filter
# against the 2 x 2 box here). A render 4 % off in brightness, or with its light in the wrong
# pixels (shifted, flipped, missing a line: L2 near 1), fails.
TOTAL_TOLERANCE = 0.04
L2_TOLERANCE = 0.45
SAMPLES = 4

_CORONA_45 = pytest.mark.xfail(
    bpy.app.version < (5, 0, 0),
    strict=True,
    reason=(
        "Blender 4.5 renders the corona 0.50-0.55 relative L2 away from the line of sight of its grids, at 4 and at "
        "32 samples (5.x: 0.18 at 4), and every preset's total 1-3 % low, as it renders the 4 km calibration slab "
        "3 % dim (test_calibration): a 4.5 Cycles volume-integration difference, not investigated further"
    ),
)


def line_of_sight_pixels(addon, obj, camera, size):
    """Display-linear RGB that the object's grids should render to: the noise-free line of sight."""
    bake = module(addon, "physics.bake")
    lineofsight = module(addon, "physics.lineofsight")
    rgb = module(addon, "physics.rgb")
    constants = module(addon, "physics.constants")
    grids, _ = bake.bake_grids(obj.aurora.to_params("PREVIEW"))
    matrix = camera.matrix_world
    forward = -np.array(matrix.col[2][:3])
    up = np.array(matrix.col[1][:3])
    rayleigh = lineofsight.image_rayleigh(
        grids,
        np.array(matrix.translation),
        size[0],
        size[1],
        camera.data.lens,
        camera.data.sensor_width,
        forward,
        up,
        supersample=2,
    )
    material = obj.data.materials[0]
    gain = material.node_tree.nodes[module(addon, "aurora_addon.scene_build").EXPOSURE_NODE].outputs[0].default_value
    space = module(addon, "aurora_addon.scene_build").working_space()
    out = np.zeros(rayleigh.shape[:2] + (3,))
    for k, line in enumerate(constants.LINES):
        # 1 R = a path of 1e4 photons cm^-3 s^-1 m; radiance = path x photon_radiance_factor
        radiance = 1e4 * rayleigh[..., k] * rgb.photon_radiance_factor(line)
        out += radiance[..., None] * rgb.line_rgb(line / 10.0, space) * gain
    return out


@pytest.mark.parametrize("preset", [pytest.param(p, marks=_CORONA_45) if p == "corona" else p for p in PRESETS])
def test_preset_renders_what_its_grids_hold(addon, tmp_path, preset):
    """Alone under a black sky, seen by a pinhole camera aimed at it, each preset's preview render
    is the noise-free line of sight of the same grids (physics.lineofsight: the ray integral of
    each line, in rayleighs) through the line colours and the exposure gain. Atmospheric
    extinction is off here: it is a factor per ray that the sky's own tests check."""
    bpy.context.scene.aurora_sky.use_extinction = False
    assert bpy.ops.aurora.add(preset=preset, quality="PREVIEW") == {"FINISHED"}
    obj = bpy.context.active_object
    assert bpy.ops.aurora.bake(quality="PREVIEW") == {"FINISHED"}
    assert obj.aurora.parameter_hash == obj.aurora.to_params("PREVIEW").parameter_hash()
    centre = sum((obj.matrix_world @ Vector(c) for c in obj.bound_box), Vector()) / 8.0
    aim_camera(centre - Vector((0.0, 0.0, 2.0)), 16.0, (48, 27))
    scene = bpy.context.scene
    module(addon, "aurora_addon.scene_build").configure_cycles(scene, samples=SAMPLES, resolution=(48, 27))
    world = bpy.data.worlds.new("Black")
    world.color = (0.0, 0.0, 0.0)
    if world.node_tree is not None:
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world
    pixels = render_pixels(scene, tmp_path / f"{preset}.exr")
    assert np.all(np.isfinite(pixels))
    expected = line_of_sight_pixels(addon, obj, scene.camera, (48, 27))
    luminance, predicted = pixels @ LUMINANCE, expected @ LUMINANCE
    total = luminance.sum() / predicted.sum()
    error = np.linalg.norm(luminance - predicted) / np.linalg.norm(predicted)
    print(
        f"{preset}: render / line of sight, total {total:.4f}, relative L2 {error:.3f}, "
        f"max {luminance.max():.3g} vs {predicted.max():.3g}"
    )
    assert total == pytest.approx(1.0, rel=TOTAL_TOLERANCE), preset
    assert error < L2_TOLERANCE, preset


def ray_lines(luminance):
    """Ray lines through the 10 % strongest-gradient pixels: (points (x, y), unit normals, weights).

    A ray line runs through its pixel across the gradient, i.e. along the ray.
    """
    gy, gx = np.gradient(luminance)
    weight = gx**2 + gy**2
    strong = weight > np.quantile(weight, 0.9)
    rows, cols = np.nonzero(strong)
    normals = np.stack([gx[strong], gy[strong]], axis=1) / np.sqrt(weight[strong])[:, None]
    return np.stack([cols, rows], axis=1).astype(np.float64), normals, weight[strong]


def vanishing_point(luminance):
    """Least-squares point closest to every ray line: minimise Σ w (n·(x − p))²."""
    points, normals, w = ray_lines(luminance)
    a = np.einsum("i,ij,ik->jk", w, normals, normals)
    b = np.einsum("ij,ij->i", normals, points)
    return np.linalg.solve(a, np.einsum("i,ij,i->j", w, normals, b))


def test_corona_rays_converge_on_the_projected_magnetic_zenith(addon, tmp_path):
    physics_frame = module(addon, "physics.frame")
    params = module(addon, "physics.params").load_preset("corona")
    up_field = -np.asarray(physics_frame.field_direction(params.field.inclination_deg, params.field.declination_deg))
    assert bpy.ops.aurora.add(preset="corona") == {"FINISHED"}
    size = 128
    aim_camera(up_field, 12.0, (size, size))  # looking up the field: its vanishing point is the centre
    scene = bpy.context.scene
    module(addon, "aurora_addon.scene_build").configure_cycles(scene, samples=8, resolution=(size, size))
    world = bpy.data.worlds.new("Black")
    if world.node_tree is not None:
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    world.color = (0.0, 0.0, 0.0)
    scene.world = world
    # The rays are drawn by the green line; the diffused red halo (seed §4.3) has no ray structure.
    luminance = render_pixels(scene, tmp_path / "corona.exr")[..., 1]
    assert (luminance > 0.05 * luminance.max()).mean() > 0.02, "the crown must be in view"
    point = vanishing_point(luminance)
    centre = np.array([(size - 1) / 2.0, (size - 1) / 2.0])
    distance = float(np.linalg.norm(point - centre))
    print(f"corona vanishing point {point.round(1)}, {distance:.1f} px from the magnetic zenith")
    assert distance < 4.0
    # The ray lines themselves pass close to the zenith, and not close to a point 30 px away.
    near = line_miss_distance(luminance, centre)
    far = min(line_miss_distance(luminance, centre + offset) for offset in ([30.0, 0.0], [0.0, 30.0], [-21.0, -21.0]))
    print(f"corona ray lines miss the zenith by {near:.1f} px (median), points 30 px away by >= {far:.1f} px")
    assert near < 6.0 and far > 2.0 * near


def line_miss_distance(luminance, point):
    """Gradient-weighted median distance (px) of the ray lines from ``point``."""
    points, normals, w = ray_lines(luminance)
    miss = np.abs(np.einsum("ij,ij->i", normals, point - points))
    order = np.argsort(miss)
    cumulative = np.cumsum(w[order])
    return float(miss[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])
