# SPDX-License-Identifier: GPL-3.0-or-later
"""The aurora layer (physics.forward through aurora_addon.layer) against Cycles, on both Blender versions.

-   the layer equals a converged Cycles render of the same aurora (no scene): relative L2 ≤ 2 %,
    mean ≤ 1 %, for three presets and two cameras (perspective, equisolid fisheye);
-   the fisheye layer's corona rays converge where Cycles' do, on the magnetic zenith;
-   the composite (Cycles scene with the aurora hidden from camera rays + the layer behind the
    foreground's alpha) equals a full Cycles render within its noise, mask edges included;
-   a camera the layer cannot image is refused with a clear message, and Cycles renders the aurora.

Cycles uses a 1-pixel box filter here, the layer's pixel (its default Blackman-Harris filter
would blur edges by a further pixel).
"""

from __future__ import annotations

import copy
import importlib
import math

import bpy
import numpy as np
import pytest
from mathutils import Vector
from test_presets_render import aim_camera, line_miss_distance, vanishing_point


def module(addon, name):
    return importlib.import_module(f"{addon.__name__}.{name}")


def black_world(scene):
    world = bpy.data.worlds.new("Black")
    world.color = (0.0, 0.0, 0.0)
    if world.node_tree is not None:
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world


def cycles_pixels(addon, scene, path, samples, seed=0):
    """A Cycles render of the scene as linear RGB (rows top first), box filter, no denoising."""
    module(addon, "aurora_addon.scene_build").configure_cycles(
        scene, samples=samples, resolution=(scene.render.resolution_x, scene.render.resolution_y)
    )
    cycles = scene.cycles
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.pixel_filter_type = "BOX"
    cycles.filter_width = 1.0
    cycles.seed = seed
    scene.view_settings.view_transform = "Standard"
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return read_exr(path)


def read_exr(path):
    image = bpy.data.images.load(str(path))
    width, height = image.size
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(height, width, 4)[::-1, :, :3]
    bpy.data.images.remove(image)
    return pixels


def fisheye_camera(direction, size):
    data = bpy.data.cameras.new("Fisheye")
    data.type = "PANO"
    data.panorama_type = "FISHEYE_EQUISOLID"
    data.fisheye_fov = math.pi
    data.fisheye_lens = 8.0
    data.sensor_width = data.sensor_height = 2 * 2 * 8.0 * math.sin(math.pi / 4)  # the 180° circle fills the frame
    data.clip_end = 3.0e6
    camera = bpy.data.objects.new("Fisheye", data)
    camera.location = (0.0, 0.0, 2.0)
    camera.rotation_euler = Vector(direction).to_track_quat("-Z", "Y").to_euler()
    bpy.context.collection.objects.link(camera)
    scene = bpy.context.scene
    scene.camera = camera
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    return camera


def baked(preset, quality="PREVIEW"):
    assert bpy.ops.aurora.add(preset=preset) == {"FINISHED"}
    obj = bpy.context.active_object
    assert bpy.ops.aurora.bake(quality=quality) == {"FINISHED"}
    return obj


def aurora_centre(obj):
    return sum((obj.matrix_world @ Vector(c) for c in obj.bound_box), Vector()) / 8.0


def layer_pixels(addon, scene):
    layer = module(addon, "aurora_addon.layer")
    return layer.render_rgb(layer.LayerInputs(scene))


def relative_errors(image, reference):
    l2 = float(np.linalg.norm(image - reference) / np.linalg.norm(reference))
    mean = float(abs(image.mean() - reference.mean()) / reference.mean())
    return l2, mean


# The corona bakes at final quality (1 km voxels): at preview quality (4 km, about a pixel footprint
# here) its rays are one voxel thin and the layer's Gaussian, standing in for the trilinear tent,
# differs from Cycles by 1.9 % (5.3) to 2.1 % (4.5) relative L2 at the perspective camera.
CASES = [
    ("folded_curtain", "PREVIEW", "perspective"),
    ("rayed_band", "PREVIEW", "perspective"),
    ("corona", "FINAL", "perspective"),
    ("folded_curtain", "PREVIEW", "fisheye"),
    ("rayed_band", "PREVIEW", "fisheye"),
    ("corona", "FINAL", "fisheye"),
]


@pytest.mark.parametrize("preset, quality, camera", CASES)
def test_layer_equals_converged_cycles(addon, tmp_path, preset, quality, camera):
    obj = baked(preset, quality)
    scene = bpy.context.scene
    black_world(scene)
    if camera == "perspective":
        aim_camera(aurora_centre(obj) - Vector((0.0, 0.0, 2.0)), 16.0, (48, 27))
    else:
        fisheye_camera((0.0, 0.0, 1.0), 32)
    layer = layer_pixels(addon, scene)
    cycles = cycles_pixels(addon, scene, tmp_path / "cycles.exr", samples=256)
    l2, mean = relative_errors(layer, cycles)
    print(
        f"layer vs Cycles, {preset} ({quality.lower()}) {camera}: relative L2 {100 * l2:.2f} %, mean {100 * mean:.2f} %"
    )
    assert l2 <= 0.02 and mean <= 0.01


@pytest.mark.parametrize("along", [1.0, 4.0], ids=["cubic", "field-aligned"])
def test_a_lone_voxel_renders_where_the_layer_puts_it(addon, tmp_path, along):
    """One voxel 100 km north and 100 km up, a 200 mm lens: the same flux and where Cycles draws it.

    Blender 4.5's Cycles draws a .vdb half a voxel off (aurora_addon.layer.CYCLES_HALF_VOXEL_OFFSET,
    which the layer follows there: without it a lone voxel on the horizon moved by 1.13 px, 508 m).
    Measured here: Cycles/layer flux 1.001 on 5.3, 0.993 on 4.5 (whole auroras agree within 0.15 %
    on both, above). The field-aligned voxel (1 × 1 × 4 km, its long axis along a tilted B, the
    file's own transform) must land where Cycles draws it too, along and across the field."""
    voxels = module(addon, "physics.voxels")
    frame = voxels.field_aligned_frame(np.array([0.21, -0.16, -0.965]), along)
    g = voxels.SparseGrids(1000.0, deposit="nearest", frame=frame)
    centre = g.voxel_centre_m(np.round(g.world_to_index(np.array([0.0, 100e3, 100e3]))))
    g.add(centre[None], np.array([[0.0, 1e27, 0.0]]))  # 45° up: little extinction
    path = tmp_path / "one.vdb"
    module(addon, "physics.vdb").write_grids(path, g, {"seed": 0, "parameter_hash": "one", "version": 1})
    obj = module(addon, "aurora_addon.scene_build").create_aurora_object(bpy.context, path, name="One")
    obj.aurora.params_json = "{}"  # an aurora object for the layer
    scene = bpy.context.scene
    black_world(scene)
    aim_camera(Vector((0.0, 1.0, 1.0)), 200.0, (40, 40)).location = (0.0, 0.0, 0.0)
    layer = layer_pixels(addon, scene)[..., 1]
    cycles = cycles_pixels(addon, scene, tmp_path / "one.exr", samples=64)[..., 1]
    ratio = cycles.sum() / layer.sum()
    centroids = []
    for axis in (0, 1):  # columns, then rows
        for image in (layer, cycles):
            profile = image.sum(axis=axis)
            centroids.append((np.arange(40) * profile).sum() / profile.sum())
    print(
        f"lone voxel (along {along:g}): Cycles/layer flux {ratio:.4f}, column centroids {centroids[0]:.2f} / "
        f"{centroids[1]:.2f} px, row centroids {centroids[2]:.2f} / {centroids[3]:.2f} px"
    )
    assert ratio == pytest.approx(1.0, abs=0.025)
    assert abs(centroids[0] - centroids[1]) < 0.1 and abs(centroids[2] - centroids[3]) < 0.1


@pytest.mark.parametrize("along", [1.0, 4.0], ids=["cubic", "field-aligned"])
def test_layer_quality_draft_splats_the_voxel_centres_and_final_their_footprint(addon, tmp_path, along):
    """A voxel 100 km north and 100 km up seen through a 200 mm lens (1.6 px across): Final (the
    default) splats a cubic voxel on the 3-per-edge lattice, Draft as Gaussians at the voxel centres
    (physics.forward's subdivision 1), as Final does field-aligned voxels; the same light either way."""
    voxels, forward = module(addon, "physics.voxels"), module(addon, "physics.forward")
    g = voxels.SparseGrids(
        1000.0, deposit="nearest", frame=voxels.field_aligned_frame(np.array([0.21, -0.16, -0.965]), along)
    )
    centre = g.voxel_centre_m(np.round(g.world_to_index(np.array([0.0, 100e3, 100e3]))))
    g.add(centre[None], np.array([[0.0, 1e27, 0.0]]))
    path = tmp_path / "one.vdb"
    module(addon, "physics.vdb").write_grids(path, g, {"seed": 0, "parameter_hash": "one", "version": 1})
    obj = module(addon, "aurora_addon.scene_build").create_aurora_object(bpy.context, path, name="One")
    obj.aurora.params_json = "{}"
    scene = bpy.context.scene
    black_world(scene)
    aim_camera(Vector((0.0, 1.0, 1.0)), 200.0, (40, 40)).location = (0.0, 0.0, 0.0)
    layer = module(addon, "aurora_addon.layer")
    assert scene.aurora.layer_quality == "FINAL"
    final = layer.render_rgb(layer.LayerInputs(scene))
    scene.aurora.layer_quality = "DRAFT"
    draft = layer.render_rgb(layer.LayerInputs(scene))
    inputs = layer.LayerInputs(scene)
    matrix = inputs.volumes[0][2]
    if layer.CYCLES_HALF_VOXEL_OFFSET:
        matrix = matrix @ layer._translation(layer._half_voxel(layer._read(path)))
    centres = forward.render_rayleigh(
        layer._read(path), inputs.camera, world_from_grid=matrix, transmittance=inputs.transmittance, subdivision=1
    )
    np.testing.assert_allclose(draft, forward.layer_rgb(centres, inputs.weights), rtol=1e-12, atol=0)
    if along == 1.0:
        assert np.linalg.norm(final - draft) > 0.005 * np.linalg.norm(final)  # 1.4 % for the cubic voxel
    else:  # field-aligned grids: Final is physics.forward.FRAMED_SUBDIVISION, the voxel centres across
        np.testing.assert_array_equal(final, draft)
    assert draft.sum() == pytest.approx(final.sum(), rel=2e-3)


def make_linear(obj):
    """Every keyframe of the object's action interpolates linearly (through its slot's channel bag:
    5.x's layered actions have no ``action.fcurves``)."""
    from bpy_extras import anim_utils

    anim = obj.animation_data
    for curve in anim_utils.action_get_channelbag_for_slot(anim.action, anim.action_slot).fcurves:
        for point in curve.keyframe_points:
            point.interpolation = "LINEAR"


def lone_voxel_drifting(addon, tmp_path, east_m_per_frame):
    """A lone 1 km voxel keyframed to drift east (linear keyframes), seen 45° up at frame 2 by a
    40 px camera, Cycles motion blur on over a whole frame."""
    g = module(addon, "physics.voxels").SparseGrids(1000.0, deposit="nearest")
    g.add(np.array([[0.0, 100e3, 100e3]]), np.array([[0.0, 1e27, 0.0]]))  # 45° up: little extinction
    path = tmp_path / "one.vdb"
    module(addon, "physics.vdb").write_grids(path, g, {"seed": 0, "parameter_hash": "one", "version": 1})
    obj = module(addon, "aurora_addon.scene_build").create_aurora_object(bpy.context, path, name="One")
    obj.aurora.params_json = "{}"
    for frame in (1, 2, 3):
        obj.location = ((frame - 2) * east_m_per_frame, 0.0, 0.0)
        obj.keyframe_insert("location", frame=frame)
    make_linear(obj)
    scene = bpy.context.scene
    scene.frame_set(2)
    black_world(scene)
    aim_camera(Vector((0.0, 1.0, 1.0)), 200.0, (40, 40)).location = (0.0, 0.0, 0.0)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = 1.0
    return obj, scene


def test_motion_blur_spreads_the_layer_as_cycles_spreads_the_volume(addon, tmp_path):
    """A lone voxel keyframed to move 4 km east per frame, Cycles motion blur over a whole frame."""
    _, scene = lone_voxel_drifting(addon, tmp_path, 4000.0)
    layer_module = module(addon, "aurora_addon.layer")
    inputs = layer_module.LayerInputs(scene)
    layer = layer_module.render_rgb(inputs)[..., 1].sum(axis=0)
    # ~7 px of motion: the most instants (a quarter pixel apart would need 28).
    assert inputs.instant_counts == [module(addon, "physics.forward").MOTION_SAMPLES_MAX]
    cycles = cycles_pixels(addon, scene, tmp_path / "blur.exr", samples=256)[..., 1].sum(axis=0)
    x = np.arange(40)

    def spread(columns):
        mean = (x * columns).sum() / columns.sum()
        return mean, math.sqrt((((x - mean) ** 2) * columns).sum() / columns.sum())

    (mean_l, width_l), (mean_c, width_c) = spread(layer), spread(cycles)
    print(
        f"motion blur: centroid {mean_l:.2f} / {mean_c:.2f} px, width {width_l:.2f} / {width_c:.2f} px, "
        f"flux {cycles.sum() / layer.sum():.4f}"
    )
    assert width_l > 1.5  # unblurred, the 1 km voxel is 0.8 px wide (σ) here: the motion dominates
    assert abs(mean_l - mean_c) < 0.15 and width_l == pytest.approx(width_c, rel=0.05)


def test_the_shutter_is_sampled_at_cycles_motion_steps_and_interpolated_as_the_animation_moves(addon, tmp_path):
    """Cycles samples an object's transform at 2^steps + 1 instants across the shutter and
    interpolates between them; the layer takes the same steps and, between them, the same
    interpolation, which for linear keyframes is where the animation puts the object."""
    obj, scene = lone_voxel_drifting(addon, tmp_path, 4000.0)
    layer = module(addon, "aurora_addon.layer")
    forward = module(addon, "physics.forward")
    obj.rotation_mode = "XYZ"
    for frame, angle in ((1, -0.2), (3, 0.2)):
        obj.rotation_euler = (0.0, 0.0, angle)
        obj.keyframe_insert("rotation_euler", frame=frame)
    make_linear(obj)
    for steps, count in ((1, 3), (2, 5)):
        obj.cycles.motion_steps = steps
        assert layer.motion_step_count(obj) == count
        matrices = layer._shutter_matrices(scene, [obj])[0]
        assert len(matrices) == count and scene.frame_current == 2
        for t in (0.0, 0.3, 0.5, 0.85, 1.0):
            time = 1.5 + t  # the shutter is centred on frame 2, one frame long
            scene.frame_set(math.floor(time), subframe=time - math.floor(time))
            animated = np.array(obj.matrix_world)
            scene.frame_set(2)
            # Linear location keyframes: exact; the rotation's Euler angle is linear in time too, so
            # slerp between the steps follows it exactly (about one axis).
            np.testing.assert_allclose(forward.interpolate_motion(matrices, t), animated, atol=1e-3)
    obj.cycles.use_motion_blur = False  # Cycles then draws the object where the frame puts it
    assert len(layer._shutter_matrices(scene, [obj])[0]) == 1


def test_a_still_aurora_under_motion_blur_is_splatted_once_and_a_slow_one_at_mid_exposure(addon, tmp_path):
    layer = module(addon, "aurora_addon.layer")
    forward = module(addon, "physics.forward")
    # Still: the motion blur setting changes nothing.
    obj, scene = lone_voxel_drifting(addon, tmp_path, 0.0)
    inputs = layer.LayerInputs(scene)
    still = layer.render_rgb(inputs)
    assert inputs.instant_counts == [1]
    scene.render.use_motion_blur = False
    np.testing.assert_array_equal(layer.render_rgb(layer.LayerInputs(scene)), still)
    # 40 m a frame (0.07 px of motion): one instant, the shutter's middle, within 0.1 % of the
    # mean of 9 instants across it (the layer's rule before it counted the motion).
    obj.animation_data_clear()
    for frame in (1, 2, 3):
        obj.location = ((frame - 2) * 40.0, 0.0, 0.0)
        obj.keyframe_insert("location", frame=frame)
    make_linear(obj)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_position = "START"  # the shutter opens at the frame: its middle is 2.5
    scene.frame_set(2)
    inputs = layer.LayerInputs(scene)
    slow = layer.render_rgb(inputs)
    assert inputs.instant_counts == [1]
    steps = inputs.shutter_matrices[0]
    assert len(steps) == 3
    nine = _mean_at(layer, inputs, [forward.interpolate_motion(steps, (k + 0.5) / 9) for k in range(9)])
    middle = _mean_at(layer, inputs, [forward.interpolate_motion(steps, 0.5)])
    np.testing.assert_array_equal(slow, middle)
    error = np.linalg.norm(slow - nine) / np.linalg.norm(nine)
    print(f"one instant against nine at 0.07 px of motion: {error:.2e}")
    assert error < 1e-3
    assert np.linalg.norm(still - nine) > 10 * np.linalg.norm(
        slow - nine
    )  # the frame's own position is not mid-exposure


def _mean_at(layer, inputs, matrices):
    """The mean of the layer images of ``inputs``' single aurora at each of these world matrices."""
    images = []
    for matrix in matrices:
        one = copy.copy(inputs)
        one.shutter_matrices = [[matrix]]
        images.append(layer.render_rgb(one))
    return sum(images) / len(images)


def test_fisheye_corona_rays_converge_on_the_magnetic_zenith_as_in_cycles(addon, tmp_path):
    physics_frame = module(addon, "physics.frame")
    params = module(addon, "physics.params").load_preset("corona")
    up_field = -np.asarray(physics_frame.field_direction(params.field.inclination_deg, params.field.declination_deg))
    baked("corona")
    size = 96
    fisheye_camera(up_field, size)  # equisolid: lines through the centre stay straight
    scene = bpy.context.scene
    black_world(scene)
    centre = np.array([(size - 1) / 2.0, (size - 1) / 2.0])
    for name, image in (
        ("layer", layer_pixels(addon, scene)),
        ("Cycles", cycles_pixels(addon, scene, tmp_path / "corona.exr", samples=8)),
    ):
        green = image[..., 1]
        point = vanishing_point(green)
        distance = float(np.linalg.norm(point - centre))
        near = line_miss_distance(green, centre)
        print(
            f"fisheye corona ({name}): vanishing point {distance:.1f} px from the magnetic zenith, "
            f"ray lines miss it by {near:.1f} px"
        )
        assert distance < 4.0 and near < 5.0


def occluded_scene(addon, obj):
    """The aurora behind a grey slab that covers the left part of the frame, under a faint sky."""
    scene = bpy.context.scene
    aim_camera(aurora_centre(obj) - Vector((0.0, 0.0, 2.0)), 16.0, (48, 27))
    camera = scene.camera
    bpy.context.view_layer.update()  # the camera's matrix_world follows its new rotation
    forward = camera.matrix_world.to_3x3() @ Vector((0.0, 0.0, -1.0))
    right = camera.matrix_world.to_3x3() @ Vector((1.0, 0.0, 0.0))
    bpy.ops.mesh.primitive_plane_add(size=1.0)
    slab = bpy.context.active_object
    slab.rotation_euler = camera.rotation_euler
    slab.scale = (40.0, 60.0, 1.0)
    slab.location = camera.location + forward * 50.0 - right * 22.0  # its edge crosses the frame, tilted
    slab.rotation_euler.z += 0.3
    material = bpy.data.materials.new("Grey")
    material.diffuse_color = (0.5, 0.5, 0.5, 1.0)
    slab.data.materials.append(material)
    world = bpy.data.worlds.new("Faint")
    scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.2, 0.3, 0.6, 1.0)
    background.inputs["Strength"].default_value = 0.02
    bpy.context.view_layer.objects.active = obj
    return scene, slab


def test_composite_equals_a_full_cycles_render_within_noise(addon, tmp_path):
    obj = baked("folded_curtain")
    scene, _slab = occluded_scene(addon, obj)
    samples = 64
    full_a = cycles_pixels(addon, scene, tmp_path / "full_a.exr", samples, seed=1)
    full_b = cycles_pixels(addon, scene, tmp_path / "full_b.exr", samples, seed=2)
    layer = module(addon, "aurora_addon.layer")
    layer_rgb = layer.render_rgb(layer.LayerInputs(scene))
    path = layer.write_exr(layer_rgb, tmp_path / "layer.exr")
    # The foreground's coverage, from the scene pass the composite reads: edge pixels are 0 < α < 1.
    layer.configure_scene_pass(scene)
    alpha = coverage(scene, tmp_path / "scene_pass.exr")
    # The same at 4 × 4 sub-pixels: the layer's and the coverage's structure inside each pixel.
    render = scene.render
    render.resolution_x, render.resolution_y = 4 * render.resolution_x, 4 * render.resolution_y
    try:
        alpha_fine = coverage(scene, tmp_path / "scene_pass_fine.exr")
        layer_fine = layer.render_rgb(layer.LayerInputs(scene))
    finally:
        render.resolution_x, render.resolution_y = render.resolution_x // 4, render.resolution_y // 4
    layer.build_composite(scene, layer.load_image(path))
    assert not obj.visible_camera and scene.render.film_transparent
    composite = cycles_pixels(addon, scene, tmp_path / "composite.exr", samples, seed=3)
    edge = (alpha > 0.02) & (alpha < 0.98)
    assert (alpha > 0.98).mean() > 0.2 and (alpha < 0.02).mean() > 0.2 and edge.sum() >= 10
    aurora_covered = (alpha > 0.98) & (layer_pixels(addon, scene).sum(axis=-1) > 0)
    assert aurora_covered.any(), "the slab must hide some aurora"

    # Alpha compositing gives a partly covered pixel u · (the aurora's mean over the pixel), where
    # Cycles sums the aurora over the pixel's uncovered part: the composite is off by minus the
    # covariance, over the pixel, of the uncovered share and the aurora (a few % on edge pixels
    # that cut bright structure, here 5 km pixels on 4 km voxels). That is the method's, and is
    # predicted from the 4 × 4 sub-pixel images; the layer's own agreement with Cycles (2 %, the
    # cross-check's bound) is allowed everywhere.
    def pixel_mean(fine):
        h, w = alpha.shape
        return fine.reshape(h, 4, w, 4, *fine.shape[2:]).mean(axis=(1, 3))

    uncovered_fine = (1.0 - alpha_fine)[..., None]
    method = pixel_mean(uncovered_fine) * pixel_mean(layer_fine) - pixel_mean(uncovered_fine * layer_fine)
    reference = 0.5 * (full_a + full_b)
    for name, mask in (("whole frame", np.ones_like(edge)), ("mask edge", edge)):
        # One render's noise, from the two seeds (E‖a − b‖² = 2 σ²). Against the two renders' mean the
        # reference holds σ²/2 of it and the composite at most σ² (the same scene less the aurora's
        # camera-ray noise), so E d² <= bias² + 1.5 σ². The noise part is allowed twice its norm:
        # pure noise over the fewest terms allowed here (30) exceeds that with probability 1e-4 (the
        # F(30, 30) tail at 4, both norms estimated); the seeds are fixed, so the outcome is too.
        noise2 = 0.5 * float(np.sum((full_a - full_b)[mask] ** 2))
        scale = float(np.linalg.norm(reference[mask]))
        raw = float(np.linalg.norm((composite - reference)[mask])) / scale
        d2 = float(np.sum((composite - reference - method)[mask] ** 2))
        limit = math.sqrt((0.02 * scale) ** 2 + 4.0 * 1.5 * noise2)
        print(
            f"composite vs full Cycles (two seeds' mean), {name}: {100 * raw:.2f} %, less the method's "
            f"predicted edge error {100 * math.sqrt(d2) / scale:.2f} %, one render's noise "
            f"{100 * math.sqrt(noise2) / scale:.2f} %, limit {100 * limit / scale:.2f} %"
        )
        assert math.sqrt(d2) <= limit
    layer.restore_cycles(scene)
    assert obj.visible_camera and not scene.render.film_transparent


def coverage(scene, path):
    """α of the scene pass (transparent film, aurora hidden from camera rays), rows top first."""
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path))
    width, height = image.size
    alpha = np.array(image.pixels[:], dtype=np.float64).reshape(height, width, 4)[::-1, :, 3]
    bpy.data.images.remove(image)
    return alpha


def test_orthographic_camera_is_refused_and_cycles_keeps_the_aurora(addon):
    obj = baked("homogeneous_arc")
    scene = bpy.context.scene
    aim_camera(aurora_centre(obj), 16.0, (16, 9))
    scene.camera.data.type = "ORTHO"
    layer = module(addon, "aurora_addon.layer")
    with pytest.raises(layer.LayerUnsupported, match="orthographic.*PERSP.*FISHEYE_EQUISOLID"):
        layer.layer_camera(scene)
    # Under blender -b an operator's error report raises; the message names the camera and the fallback.
    with pytest.raises(RuntimeError, match="orthographic.*rendered by Cycles instead"):
        bpy.ops.aurora.render_layer()
    assert obj.visible_camera and not scene.aurora.use_aurora_layer and not scene.render.film_transparent


def composite_only(scene, layer, scene_pass, layer_path, path):
    """The compositor alone (a saved scene pass and a layer image: Cycles renders nothing), rows top first."""
    layer.build_composite(scene, layer.load_image(layer_path), layer.load_image(scene_pass))
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.view_settings.view_transform = "Standard"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return read_exr(path)


@pytest.mark.parametrize("target", ["moon", "stars"])
def test_the_moon_and_stars_add_under_the_layer_and_only_the_foreground_holds_it_out(addon, tmp_path, target):
    """The aurora lies in front of the sky: the Moon's opaque disk and overlapping star disks (which
    end a camera path after the transparent-bounce limit, so Cycles counts them opaque) must not
    hide the layer, while a slab 200 m away still does. The composite of a constant layer L minus
    that of a black layer is the layer's share of each pixel: L on the sky objects, 0 on the slab."""
    sky = module(addon, "aurora_addon.sky")
    astronomy = module(addon, "physics.astronomy")
    layer = module(addon, "aurora_addon.layer")
    scene = bpy.context.scene
    props = scene.aurora_sky
    props.latitude_deg, props.longitude_deg = 69.65, 18.96
    props.time_utc = "2026-12-24T21:00:00Z"  # a gibbous Moon 30-odd degrees up
    props.use_moon = target == "moon"
    when = astronomy.parse_utc(props.time_utc)
    if target == "moon":
        moon = astronomy.moon_position(props.latitude_deg, props.longitude_deg, when)
        direction, lens = astronomy.enu_from_altaz(moon.altitude_deg, moon.azimuth_deg), 600.0
    else:
        field = sky.star_field(scene, when)
        high = np.flatnonzero(field["altitude_deg"] > 40.0)
        direction, lens = field["enu"][high[np.argmin(field["v_mag"][high])]], 50.0
        props.star_size_px = 3.0  # disks ~2° wide at this size: many overlap
    camera = aim_camera(Vector(direction), lens, (48, 48))
    camera.location = (0.0, 0.0, 0.0)
    module(addon, "aurora_addon.scene_build").configure_cycles(scene, samples=4, resolution=(48, 48))
    sky.build_sky(scene)
    bpy.context.view_layer.update()
    right = camera.matrix_world.to_3x3() @ Vector((1.0, 0.0, 0.0))
    forward = camera.matrix_world.to_3x3() @ Vector((0.0, 0.0, -1.0))
    bpy.ops.mesh.primitive_plane_add(size=1.0)
    slab = bpy.context.active_object  # covers the left third of the frame, 200 m away
    width = 200.0 * 36.0 / lens  # the frame's width there
    slab.rotation_euler = camera.rotation_euler
    slab.scale = (width, 2.0 * width, 1.0)
    slab.location = camera.location + forward * 200.0 - right * (2.0 * width / 3.0)
    layer.configure_scene_pass(scene)
    alpha = coverage(scene, tmp_path / "alpha.exr")  # the transparent film's alpha, before any composite
    scene_pass = layer.render_scene_pass(scene, tmp_path / "scene_pass.exr")
    constant = 1000.0
    lit = layer.write_exr(np.full((48, 48, 3), constant), tmp_path / "lit.exr")
    black = layer.write_exr(np.zeros((48, 48, 3)), tmp_path / "black.exr")
    share = (
        composite_only(scene, layer, scene_pass, lit, tmp_path / "a.exr")
        - composite_only(scene, layer, scene_pass, black, tmp_path / "b.exr")
    )[..., 1] / constant
    slab_pixels = share[:, :10]
    sky_pixels = (alpha > 0.5) & (np.arange(48)[None, :] >= 20)  # the Moon or the star disks Cycles counts opaque
    print(
        f"{target}: {int(sky_pixels.sum())} opaque sky pixels, layer share there {share[sky_pixels].min():.4f}; "
        f"on the slab {np.abs(slab_pixels).max():.4f}"
    )
    assert sky_pixels.sum() >= 5
    np.testing.assert_allclose(share[sky_pixels], 1.0, atol=1e-3)
    np.testing.assert_allclose(slab_pixels, 0.0, atol=1e-3)


def artist_effect(scene, gain):
    """The artist's own compositor effect on Blender 5.3+: the picture it is fed, times ``gain``."""
    group = bpy.data.node_groups.new("Artist Grade", "CompositorNodeTree")
    group.interface.new_socket("Image", in_out="INPUT", socket_type="NodeSocketColor")
    group.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    scale = group.nodes.new("ShaderNodeMix")
    scale.data_type, scale.blend_type = "RGBA", "MULTIPLY"
    scale.inputs[0].default_value = 1.0
    scale.inputs[7].default_value = (gain, gain, gain, 1.0)
    group.links.new(group.nodes.new("NodeGroupInput").outputs[0], scale.inputs[6])
    group.links.new(scale.outputs[2], group.nodes.new("NodeGroupOutput").inputs[0])
    effect = scene.compositor_effects.new(name="Grade")
    effect.node_group = group
    return effect


@pytest.mark.skipif(
    "compositor_effects" not in bpy.types.Scene.bl_rna.properties, reason="Blender 5.3+: the compositor effect stack"
)
def test_the_layer_is_its_own_first_compositor_effect_and_leaves_the_artists_alone(addon, tmp_path):
    """5.3's compositor is a stack of effects, each fed the one before's picture. The layer adds an
    effect of its own at the top (the artist's grade then acts on the aurora too, as on a Cycles
    render of it), never edits the artist's node groups, removes only its own effect and group when
    turned off (and the nodes an earlier version put into the artist's group), and does not touch
    the deprecated ``Scene.compositing_node_group``."""
    import warnings

    layer = module(addon, "aurora_addon.layer")
    scene = bpy.context.scene
    aim_camera(Vector((0.0, 1.0, 0.3)), 35.0, (16, 16)).location = (0.0, 0.0, 0.0)
    module(addon, "aurora_addon.scene_build").configure_cycles(scene, samples=1, resolution=(16, 16))
    black_world(scene)
    scene_pass = layer.render_scene_pass(scene, tmp_path / "scene_pass.exr")
    lit = layer.write_exr(np.full((16, 16, 3), 0.25), tmp_path / "lit.exr")
    plain = composite_only(scene, layer, scene_pass, lit, tmp_path / "plain.exr")
    np.testing.assert_allclose(plain[..., :3], 0.25, rtol=1e-4)  # black sky: the layer alone
    layer.restore_cycles(scene)
    assert len(scene.compositor_effects) == 0 and layer.TREE_NAME not in bpy.data.node_groups

    grade = artist_effect(scene, 2.0)
    nodes_before = sorted(n.name for n in grade.node_group.nodes)
    # What an earlier version left there (it built into the active effect's group): removed.
    grade.node_group.nodes.new("ShaderNodeMix").name = f"{layer.NODE_PREFIX} Scene + Sky"
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        graded = composite_only(scene, layer, scene_pass, lit, tmp_path / "graded.exr")
        again = composite_only(scene, layer, scene_pass, lit, tmp_path / "again.exr")  # rebuilt in place
        assert [e.name for e in scene.compositor_effects] == [layer.EFFECT_NAME, "Grade"]
        np.testing.assert_allclose(graded[..., :3], 2.0 * plain[..., :3], rtol=1e-4)
        np.testing.assert_array_equal(again, graded)
        assert sorted(n.name for n in grade.node_group.nodes) == nodes_before
        layer.restore_cycles(scene)
    assert [e.name for e in scene.compositor_effects] == ["Grade"] and grade.node_group.name == "Artist Grade"
    assert layer.TREE_NAME not in bpy.data.node_groups
    assert sorted(n.name for n in grade.node_group.nodes) == nodes_before


def test_the_layer_job_runs_reports_and_cancels_as_the_bake_job_does(addon, tmp_path):
    """The modal operator's worker-thread job (its modal path needs a window; the job itself does not)."""
    g = module(addon, "physics.voxels").SparseGrids(1000.0, deposit="nearest")
    g.add(np.array([[0.0, 100e3, 100e3]]), np.array([[0.0, 1e27, 0.0]]))
    path = tmp_path / "one.vdb"
    module(addon, "physics.vdb").write_grids(path, g, {"seed": 0, "parameter_hash": "one", "version": 1})
    obj = module(addon, "aurora_addon.scene_build").create_aurora_object(bpy.context, path, name="One")
    obj.aurora.params_json = "{}"
    scene = bpy.context.scene
    aim_camera(Vector((0.0, 1.0, 1.0)), 200.0, (40, 40)).location = (0.0, 0.0, 0.0)
    layer = module(addon, "aurora_addon.layer")
    inputs = layer.LayerInputs(scene)
    job = layer.LayerJob(inputs, 1, 1).start()
    job.join(60.0)
    assert job.done and job.error is None and not job.cancelled and job.progress == 1.0
    np.testing.assert_array_equal(job.pixels, layer.render_rgb(inputs))
    stopped = layer.LayerJob(inputs, 1, 1)
    stopped.cancel()
    stopped.run()
    assert stopped.done and stopped.cancelled and stopped.pixels is None and stopped.error is None


def test_a_background_render_gives_the_layer_every_core(addon):
    """No interface to keep a core for under ``blender -b`` or bpy as a module (these tests)."""
    import os

    assert bpy.app.background
    assert module(addon, "aurora_addon.layer").default_workers() == max(1, min(8, os.cpu_count() or 2))
