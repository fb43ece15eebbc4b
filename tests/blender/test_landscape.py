# SPDX-License-Identifier: GPL-3.0-or-later
"""The polar night landscape in real bpy: what the builder makes and replaces, the forest's
instancing, and small Cycles renders: tree silhouettes, the horizon line, snow lit by the aurora,
the lake's mirror image."""

from __future__ import annotations

import importlib
import math

import bpy
import numpy as np
import pytest

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def landscape_module(addon):
    return importlib.import_module(f"{addon.__name__}.aurora_addon.landscape")


def build(landscape="FOREST", **settings):
    scene = bpy.context.scene
    scene.aurora_landscape.landscape = landscape
    for key, value in settings.items():
        setattr(scene.aurora_landscape, key, value)
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    return scene


def render(scene, path, size=(96, 54), samples=16, adaptive=False):
    """Scene-linear pixels (row 0 at the top), no denoiser; ``adaptive``: with the adaptive
    sampling the scene builder set (else every pixel takes every sample)."""
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.cycles.samples = samples
    # Set either way: a non-adaptive render must not leave the next "adaptive" one without it.
    scene.cycles.use_adaptive_sampling = adaptive
    scene.cycles.use_denoising = False
    scene.cycles.seed = 1
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path))
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(size[1], size[0], 4)[::-1, :, :3]
    bpy.data.images.remove(image)
    return pixels  # row 0 = top


def horizon_row(scene, elevation_deg=0.0):
    """Image row (from the top, fractional) where the scene camera sees ``elevation_deg``."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    camera = scene.camera
    bearing = Vector((0.0, math.cos(math.radians(elevation_deg)), math.sin(math.radians(elevation_deg))))
    point = camera.matrix_world.translation + 1e5 * bearing
    view = world_to_camera_view(scene, camera, point)
    return (1.0 - view.y) * scene.render.resolution_y - 0.5


def test_build_creates_tagged_terrain_forest_camera_and_a_second_build_replaces_only_its_own(addon):
    land = landscape_module(addon)
    user = bpy.data.objects.new("User Rock", bpy.data.meshes.new("User Rock"))
    bpy.context.collection.objects.link(user)
    scene = build()
    collection = land.landscape_collection(scene)
    names = {obj.name for obj in collection.objects}
    assert {"Aurora Terrain", "Aurora Forest", "Aurora Far Canopy", "Aurora Camera"} <= names
    assert scene.camera.name == "Aurora Camera" and scene.camera.data.lens == 14.0
    # 60 trees/ha less the glades (a 400 m noise: their share so near the camera is not 35 %)
    # and the clearing, instanced out to the far canopy (300 m).
    trees, stand = land.tree_count(scene), 60 * math.pi * 300**2 / 1e4
    assert 0.3 * stand < trees < 1.1 * stand
    points = np.array([v.co[:2] for v in collection.objects["Aurora Forest"].data.vertices])
    assert np.hypot(*points.T).max() < land.CANOPY_FROM_M
    terrain = collection.objects["Aurora Terrain"]
    z = np.array([v.co.z for v in terrain.data.vertices])
    radius = np.array([math.hypot(v.co.x, v.co.y) for v in terrain.data.vertices])
    far = radius > 60_000
    assert z[far].max() < 0.0, "80 km out the ground has dropped below the tangent plane (curvature)"
    # The user's object moved into the landscape collection must survive a rebuild.
    guest = bpy.data.objects.new("User Lamp", bpy.data.lights.new("User Lamp", "POINT"))
    collection.objects.link(guest)
    meshes_before = len(bpy.data.meshes)
    build(landscape="TUNDRA")
    collection = land.landscape_collection(scene)
    assert {obj.name for obj in collection.objects} == {"Aurora Terrain", "Aurora Camera"}
    assert land.tree_count(scene) == 0
    assert "User Rock" in scene.objects and "User Lamp" in scene.objects
    assert [c for c in bpy.data.collections if c.get(land.TAG)] == [collection], "old collections removed"
    assert len(bpy.data.meshes) < meshes_before, "the forest's meshes went with it"
    assert not any(o.name.startswith("Aurora Terrain.") for o in bpy.data.objects), "no duplicates"


def test_keep_camera_keeps_the_users_camera(addon):
    data = bpy.data.cameras.new("Mine")
    mine = bpy.data.objects.new("Mine", data)
    bpy.context.collection.objects.link(mine)
    bpy.context.scene.camera = mine
    scene = build(landscape="TUNDRA", keep_camera=True)
    assert scene.camera == mine and "Aurora Camera" not in bpy.data.objects
    build(landscape="TUNDRA", keep_camera=False)
    assert scene.camera.name == "Aurora Camera" and "Mine" in bpy.data.objects


def test_bad_input_builds_nothing_and_keeps_the_previous_scene(addon):
    land = landscape_module(addon)
    scene = build(landscape="TUNDRA")
    before = sorted(o.name for o in bpy.data.objects)
    with pytest.raises(ValueError, match="tree height"):
        land.build(bpy.context, "FOREST", "14MM", forest=land.ForestSettings(height_m=0.2))
    with pytest.raises(ValueError, match="camera preset"):
        land.build(bpy.context, "FOREST", "200MM")
    with pytest.raises(ValueError, match="tree density"):
        land.build(bpy.context, "LAKE", "14MM", forest=land.ForestSettings(density_per_ha=1e5))
    assert sorted(o.name for o in bpy.data.objects) == before
    assert land.landscape_collection(scene) is not None


def test_forest_is_instanced_not_realized(addon):
    land = landscape_module(addon)
    scene = build(tree_density=10.0, forest_radius_m=800.0)
    forest = land.landscape_collection(scene).objects["Aurora Forest"]
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = forest.evaluated_get(depsgraph)
    assert len(evaluated.data.vertices) == 0 or evaluated.data.polygons[:] == [], "no realized tree mesh"
    # Instances are read while iterating: Blender reuses the iterator's struct.
    instances = [
        (i.object.original.data.name, i.matrix_world.to_scale().z)
        for i in depsgraph.object_instances
        if i.is_instance and i.parent and i.parent.original == forest
    ]
    assert len(instances) == land.tree_count(scene) > 100
    # Every tree is one of the 6 variant meshes (each stored once).
    assert len({name for name, _ in instances}) == 6
    heights = np.array([scale for _, scale in instances])
    assert heights.min() > 0.2 and heights.max() < 3.0


def test_add_forest_honours_the_ground_objects_extent(addon):
    bpy.ops.mesh.primitive_plane_add(size=400.0, location=(1000.0, 2000.0, 30.0))
    ground = bpy.context.active_object
    scene = bpy.context.scene
    scene.aurora_landscape.tree_density = 50.0
    assert bpy.ops.aurora.add_forest() == {"FINISHED"}
    forest = next(o for o in scene.objects if o.name.startswith("Aurora Forest"))
    co = np.array([v.co[:] for v in forest.data.vertices])
    assert 0.8 * 0.65 * 50 * 16 < len(co) < 1.2 * 0.65 * 50 * 16  # 16 ha, 35 % left to glades
    assert np.all(np.abs(co[:, 0] - 1000.0) <= 200.0) and np.all(np.abs(co[:, 1] - 2000.0) <= 200.0)
    np.testing.assert_allclose(co[:, 2], 30.0 - 0.2, atol=1e-3)
    # Again on the same ground: replaced, not doubled; the ground itself untouched.
    bpy.context.view_layer.objects.active = ground
    assert bpy.ops.aurora.add_forest() == {"FINISHED"}
    assert len([o for o in scene.objects if o.name.startswith("Aurora Forest")]) == 1
    assert ground.name in scene.objects
    # Too small for one tree: a clear message, nothing added.
    bpy.ops.mesh.primitive_plane_add(size=0.5, location=(0.0, 0.0, 0.0))
    scene.aurora_landscape.tree_density = 1.0
    count = len(bpy.data.objects)
    with pytest.raises(RuntimeError, match="no tree fits on 'Plane.001'"):
        bpy.ops.aurora.add_forest()
    assert len(bpy.data.objects) == count


def test_tree_silhouettes_are_darker_than_the_sky_above_them(addon, tmp_path):
    landscape_module(addon)
    scene = build(tree_density=60.0, forest_radius_m=300.0)
    night = render(scene, tmp_path / "trees.exr", size=(128, 72)) @ LUMINANCE
    # Where the trees are: the same view with the conifers glowing and the world black.
    glowing_forest(scene)
    scene.cycles.samples = 4
    tree = render(scene, tmp_path / "mask.exr", size=(128, 72), samples=4) @ LUMINANCE > 0.9
    assert tree.sum() > 50, "trees in view"
    pairs = []
    for column in range(tree.shape[1]):
        rows = np.flatnonzero(tree[:, column])
        if len(rows) and rows[0] >= 4 and tree[rows[0] : rows[0] + 2, column].all():
            top = rows[0]
            pairs.append((night[top + 1, column], night[top - 3 : top - 1, column].mean()))
    pairs = np.array(pairs)
    assert len(pairs) >= 10
    print(f"tree / sky above it: median {np.median(pairs[:, 0] / pairs[:, 1]):.3f} over {len(pairs)} columns")
    # Snow on a few crowns may catch the sky; the silhouettes as a whole are dark.
    assert np.median(pairs[:, 0] / pairs[:, 1]) < 0.5 and np.mean(pairs[:, 0] < 0.6 * pairs[:, 1]) > 0.75


def glowing_forest(scene):
    """The conifers and the far canopy (they share the needle material) glowing, the world black."""
    for material in bpy.data.materials:
        if material.name.startswith("Aurora Conifer"):
            material.node_tree.nodes.clear()
            out = material.node_tree.nodes.new("ShaderNodeOutputMaterial")
            light = material.node_tree.nodes.new("ShaderNodeEmission")
            material.node_tree.links.new(light.outputs[0], out.inputs["Surface"])
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0


def treeline(canopy_from_m, tmp_path, size=(320, 180)):
    """The default forest with the far canopy from ``canopy_from_m`` (the radius: every tree
    instanced): night luminance, forest coverage (0..1) and the rows of its treeline band."""
    scene = build(canopy_from_m=canopy_from_m)
    night = render(scene, tmp_path / f"night_{canopy_from_m:g}.exr", size=size, samples=32) @ LUMINANCE
    glowing_forest(scene)
    cover = render(scene, tmp_path / f"cover_{canopy_from_m:g}.exr", size=size, samples=32) @ LUMINANCE
    return scene, night, np.clip(cover, 0.0, 1.0)


def test_the_far_canopy_draws_the_treeline_the_single_trees_would(addon, tmp_path):
    """Beyond ``canopy_from_m`` the builder draws the forest as one canopy (terrain.canopy_shell):
    seen from the camera it must cover the sky where the instanced trees did (no gap between the
    near trees and it, no band of snow at the seam, nothing towering above the tree tops) and be as
    dark. Pulled in to 300 m here so that it makes most of the treeline."""
    land = landscape_module(addon)
    trees_scene, trees_night, trees_cover = treeline(land.FOREST_RADIUS_M, tmp_path)
    assert "Aurora Far Canopy" not in bpy.data.objects
    every_tree = land.tree_count(trees_scene)
    canopy_scene, canopy_night, canopy_cover = treeline(300.0, tmp_path)
    canopy = bpy.data.objects["Aurora Far Canopy"]
    assert canopy.users_collection[0] == land.landscape_collection(canopy_scene)
    assert land.tree_count(canopy_scene) < 0.1 * every_tree, "only the near trees are instanced"
    horizon = int(round(horizon_row(canopy_scene)))
    # Row coverage over the treeline band: the canopy covers at least as much of each row as the
    # trees did (a gap or a seam of snow shows as less) and reaches no higher than they do.
    rows = slice(horizon - 12, horizon + 3)
    by_trees, by_canopy = trees_cover[rows].mean(axis=1), canopy_cover[rows].mean(axis=1)
    print("coverage by row, trees:", np.round(by_trees, 2), "canopy:", np.round(by_canopy, 2))
    dense = by_trees > 0.5
    assert dense.sum() >= 3 and np.all(by_canopy[dense] > 0.9 * by_trees[dense])
    # Opaque where the single trees left the sky showing between them (that mix was the grain),
    # but no higher: where the trees cover less than half a row, so does the canopy.
    assert np.all(by_canopy[~dense] <= by_trees[~dense] + 0.05), "no canopy above the tree tops"
    # Shaded as the trees it replaces: where both cover the pixel wholly, as bright within 25 %;
    # and no row of the treeline brighter (a seam of snow between the near trees and the canopy).
    band = slice(horizon - 8, horizon + 2)
    solid = (trees_cover[band] > 0.95) & (canopy_cover[band] > 0.95)
    surface = canopy_night[band][solid].mean() / trees_night[band][solid].mean()
    ratio = canopy_night[band].mean(axis=1) / trees_night[band].mean(axis=1)
    sky = trees_night[horizon - 30 : horizon - 20].mean()
    print(f"canopy / trees where both are solid: {surface:.2f} over {solid.sum()} px; by row:", np.round(ratio, 2))
    assert solid.sum() > 100 and 0.75 < surface < 1.25
    assert np.all(ratio < 1.1)
    assert canopy_night[band].mean() < 0.7 * sky


def test_distant_crowns_blend_their_snow_into_a_grey_as_bright_as_its_patches(addon, tmp_path):
    """Far from the camera the needles' per-face snow blends into FAR_SNOW_SHARE (sub-pixel
    patches are grain, not detail): the treeline must stay as bright as with every patch drawn,
    i.e. the share is what the patches average to."""
    land = landscape_module(addon)
    scene = build()
    size = (320, 180)
    blended = render(scene, tmp_path / "blended.exr", size=size, samples=64) @ LUMINANCE
    detail = bpy.data.materials["Aurora Conifer Needles"].node_tree.nodes["Snow Detail"]
    assert tuple(detail.inputs[k].default_value for k in ("From Min", "From Max")) == land.SNOW_DETAIL_M
    detail.inputs["From Min"].default_value, detail.inputs["From Max"].default_value = 1e7, 2e7  # every patch
    patches = render(scene, tmp_path / "patches.exr", size=size, samples=64) @ LUMINANCE
    horizon = int(round(horizon_row(scene)))
    band = slice(horizon - 8, horizon + 2)
    ratio = blended[band].mean() / patches[band].mean()
    print(f"treeline luminance, blended / every patch: {ratio:.3f}")
    assert 0.9 < ratio < 1.1


def test_horizon_is_a_step_in_the_column_profile(addon, tmp_path):
    scene = build(landscape="TUNDRA", relief_m=0.0)  # bare curved snow: the horizon is sharp
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    pixels = render(scene, tmp_path / "horizon.exr", size=(64, 96), samples=16)
    profile = np.median(pixels @ LUMINANCE, axis=1)
    step = np.abs(np.diff(profile))
    expected = horizon_row(scene, -math.degrees(math.sqrt(2 * 2.0 / 6_371_000.0)))
    found = int(np.argmax(step)) + 0.5
    assert abs(found - expected) <= 1.5, f"horizon at row {found}, expected {expected:.1f}"
    assert step.max() > 5 * np.median(step)


@pytest.fixture()
def curtain(addon):
    """The default scene's camera with a preview curtain; returns (scene, aurora object)."""

    def make(landscape, **settings):
        scene = build(landscape, **settings)
        assert bpy.ops.aurora.add(preset="folded_curtain", quality="PREVIEW") == {"FINISHED"}
        return scene, bpy.context.active_object

    return make


def test_the_aurora_lights_the_snow_green(curtain, tmp_path):
    scene, aurora = curtain("TUNDRA")
    scene.camera.rotation_euler[0] = math.radians(90.0 - 25.0)  # look down at the snow
    lit = render(scene, tmp_path / "lit.exr", size=(32, 18), samples=32).reshape(-1, 3).mean(axis=0)
    aurora.hide_render = True
    dark = render(scene, tmp_path / "dark.exr", size=(32, 18), samples=32).reshape(-1, 3).mean(axis=0)
    print(f"snow with aurora {lit}, without {dark}")
    assert lit @ LUMINANCE > 1.05 * (dark @ LUMINANCE)
    assert lit[1] / (lit[0] + lit[2]) > 1.05 * dark[1] / (dark[0] + dark[2]), "greener"


def environment_module(addon):
    return importlib.import_module(f"{addon.__name__}.aurora_addon.environment")


def test_the_environment_light_matches_the_volume_light_on_the_snow(addon, curtain, tmp_path):
    """Add bakes the environment image and lights the scene with it, the aurora volume seen by
    camera rays only. The snow's brightening by the aurora, lit that way, is the volume's own light
    (the image switched off, the volume visible to every ray) within 3 %: same photometry, same
    extinction, nothing counted twice (a volume still visible to diffuse rays doubles it). And the
    camera sees the curtain once: the sky above the treeline renders as without the image."""
    scene, aurora = curtain("TUNDRA")
    env = environment_module(addon)
    assert env.is_current(scene), "Add made and attached the environment image"
    assert aurora.visible_camera and not (aurora.visible_diffuse or aurora.visible_glossy or aurora.visible_shadow)
    scene.camera.rotation_euler[0] = math.radians(90.0 - 25.0)  # look down at the snow
    size, samples = (32, 18), 128
    env_lit = render(scene, tmp_path / "env.exr", size=size, samples=samples).reshape(-1, 3).mean(axis=0)
    scene.camera.rotation_euler[0] = math.radians(90.0 + 10.0)  # the curtain over the horizon
    sky_env = render(scene, tmp_path / "sky_env.exr", size=(48, 27), samples=16)
    env.detach(scene.world)
    env.sync(scene)
    assert aurora.visible_diffuse and aurora.visible_glossy, "without the image the volume lights the scene"
    sky_volume = render(scene, tmp_path / "sky_volume.exr", size=(48, 27), samples=16)
    scene.camera.rotation_euler[0] = math.radians(90.0 - 25.0)
    volume_lit = render(scene, tmp_path / "volume.exr", size=size, samples=samples).reshape(-1, 3).mean(axis=0)
    aurora.hide_render = True
    dark = render(scene, tmp_path / "dark.exr", size=size, samples=samples).reshape(-1, 3).mean(axis=0)
    by_env, by_volume = (env_lit - dark) @ LUMINANCE, (volume_lit - dark) @ LUMINANCE
    print(f"aurora light on the snow: environment {by_env:.5g}, volume {by_volume:.5g}, sky {dark @ LUMINANCE:.5g}")
    assert by_volume > 0.05 * (dark @ LUMINANCE), "the aurora visibly lights the snow"
    assert abs(by_env / by_volume - 1.0) < 0.03
    top = slice(0, 10)  # the sky, with the curtain in it
    ratio = (sky_env[top] @ LUMINANCE).mean() / (sky_volume[top] @ LUMINANCE).mean()
    print(f"sky seen by the camera with / without the image: {ratio:.4f}")
    assert abs(ratio - 1.0) < 0.02


def test_the_environment_image_is_as_fine_as_the_sharpest_reflection_needs(addon):
    """Snow and trees only take the image's light (256 px); open water mirrors it, so its image is
    as fine as the camera's pixel at the horizon; rough ice is as coarse as snow; a user's glossy
    material with a textured (linked) roughness counts as a mirror; a muted one does not count."""
    env = environment_module(addon)
    envmap = importlib.import_module(f"{addon.__name__}.physics.envmap")
    sky = importlib.import_module(f"{addon.__name__}.aurora_addon.sky")
    scene = build("FOREST")
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 960, 540, 100
    camera_size = envmap.size_for(sky.pixel_angle_rad(scene))
    assert camera_size >= 1024 and env.reflection_roughnesses(scene) == []
    assert env.image_size(scene) == 256
    build("LAKE", lake_frozen=True)
    assert min(env.reflection_roughnesses(scene)) == pytest.approx(0.25)
    assert env.image_size(scene) == 256
    build("LAKE", lake_frozen=False)
    assert env.image_size(scene) == camera_size, "the lake's mirror image as sharp as the sky"
    build("TUNDRA")
    assert env.image_size(scene) == 256
    bpy.ops.mesh.primitive_cube_add(location=(0.0, 30.0, 1.0))
    cube = bpy.context.active_object
    material = bpy.data.materials.new("User Chrome")
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = True  # always on, and deprecated, from 5.0
    tree = material.node_tree
    glossy = tree.nodes.new("ShaderNodeBsdfGlossy")
    glossy.inputs["Roughness"].default_value = 0.6
    tree.links.new(glossy.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    cube.data.materials.append(material)
    bpy.context.view_layer.update()
    assert 0.6 in [pytest.approx(r) for r in env.reflection_roughnesses(scene)]
    assert env.image_size(scene) == 256, "a rough reflection needs no detail"
    noise = tree.nodes.new("ShaderNodeTexNoise")
    tree.links.new(noise.outputs["Fac"], glossy.inputs["Roughness"])
    bpy.context.view_layer.update()
    assert env.image_size(scene) == camera_size, "a textured roughness may be a mirror"
    glossy.mute = True
    for node in tree.nodes:  # the new material's own Principled BSDF (unlinked now): a rough one
        if node.bl_idname == "ShaderNodeBsdfPrincipled":
            node.inputs["Roughness"].default_value = 0.5
    bpy.context.view_layer.update()
    assert env.image_size(scene) == 256, "a muted closure does not count"


def test_the_environment_light_switches_off_when_it_no_longer_matches(addon, curtain, tmp_path):
    """Moved, keyframed or hidden, the aurora is lit by its own volume at the next render (the image
    stands for one bake at one place); a refresh brings the image back. A file that is not ours at
    the image's name is kept."""
    scene, aurora = curtain("TUNDRA")
    env = environment_module(addon)

    def switch():  # looked up afresh: a refresh rebuilds the world's nodes
        return scene.world.node_tree.nodes[env.SWITCH_NODE].outputs[0].default_value

    assert env.is_current(scene) and switch() == 1.0
    assert env.light_status(scene)[1] == "LIGHT_SUN"
    aurora.location.x += 5000.0
    bpy.context.view_layer.update()
    assert env.light_status(scene) == (
        "Aurora light: environment image out of date, volumes light the scene (Bake refreshes it)",
        "ERROR",
    ), "the N-panel warns"
    env.sync_before_render(scene)
    assert switch() == 0.0 and aurora.visible_diffuse and aurora.visible_shadow
    path = env.refresh(scene)
    assert path is not None and path.is_file() and switch() == 1.0 and not aurora.visible_diffuse
    assert env.light_status(scene)[1] == "LIGHT_SUN"
    aurora.keyframe_insert("location", frame=1)
    assert env.light_key(scene) is None, "a keyframed aurora: no image stands for every frame"
    assert "moves over time" in env.light_status(scene)[0]
    env.sync_before_render(scene)
    assert switch() == 0.0 and aurora.visible_diffuse
    aurora.animation_data_clear()
    aurora.location.x += 1000.0
    bpy.context.view_layer.update()
    key = env.light_key(scene)
    foreign, _ = env.image_path(scene, key, env.image_size(scene))
    foreign.write_bytes(b"the user's own file")
    path = env.refresh(scene)
    assert path != foreign and foreign.read_bytes() == b"the user's own file"
    assert env.is_current(scene)
    aurora.hide_render = True
    env.sync_before_render(scene)
    assert switch() == 0.0, "a hidden aurora sheds no light"
    assert env.light_status(scene) is None


def test_the_environment_image_is_made_by_a_job_that_reports_and_cancels(addon, curtain, tmp_path, monkeypatch):
    """The N-panel's bake makes the environment image in a worker thread after the bakes (seconds at
    Final): :class:`LightJob` reads no Blender data, reports progress, writes what :func:`refresh`
    writes, and cancelled writes nothing (the volumes keep lighting the scene); the modal path
    needs a window, the job does not."""
    scene, aurora = curtain("TUNDRA")
    env = environment_module(addon)
    aurora.location.x += 2000.0  # a new key: the image must be rendered again
    bpy.context.view_layer.update()
    plan = env.plan_light(scene)
    assert plan is not None and not plan.ours and not plan.path.exists()
    stopped = env.LightJob(plan, 1)
    stopped.cancel()
    stopped.run()
    assert stopped.done and stopped.cancelled and stopped.error is None and not plan.path.exists()
    env.sync(scene)
    assert not env.is_current(scene) and aurora.visible_diffuse, "without the image the volume lights the scene"
    seen = []
    job = env.LightJob(plan, 1)
    job._report = lambda fraction, message: seen.append(fraction)  # the progress the modal bar shows
    job.start().join(120.0)
    assert job.done and job.error is None and not job.cancelled and job.progress == 1.0
    assert seen and 0.0 <= min(seen) and max(seen) <= 1.0 and plan.path.is_file()
    assert env.apply_light(scene, plan) == plan.path and env.is_current(scene) and not aurora.visible_diffuse
    by_job = env._read_exr(plan.path)[0]
    assert by_job.max() > 0.0, "the curtain is in the image"
    plan.path.unlink()
    assert env.refresh(scene, workers=1) == plan.path  # the synchronous path (blender -b, Add Star Sky)
    np.testing.assert_array_equal(env._read_exr(plan.path)[0], by_job)
    # a file of the user's arrives at the image's name while the job runs: it is kept, not shown
    plan.path.unlink()
    arrived = env.LightJob(plan, 1)
    original = env.plan_pixels

    def user_saves_meanwhile(*args, **kwargs):
        plan.path.write_bytes(b"the user's own file")
        return original(*args, **kwargs)

    monkeypatch.setattr(env, "plan_pixels", user_saves_meanwhile)
    arrived.run()
    monkeypatch.undo()
    assert arrived.error is not None and "is kept" in str(arrived.error)
    assert plan.path.read_bytes() == b"the user's own file"
    assert env.apply_light(scene, plan) is None and not env.is_current(scene) and aurora.visible_diffuse
    plan.path.unlink()
    assert env.refresh(scene, workers=1) == plan.path and env.is_current(scene)
    # the scene moved while the job ran: the image is not attached, the volumes light the scene
    aurora.location.x += 1000.0
    bpy.context.view_layer.update()
    assert env.apply_light(scene, plan) is None and not env.is_current(scene) and aurora.visible_diffuse


def test_lake_mirrors_the_aurora_below_the_horizon(curtain, tmp_path):
    scene, aurora = curtain("LAKE")
    scene.camera.rotation_euler[0] = math.radians(90.0 + 5.0)  # horizon mid-frame: sky and mirror
    scene.camera.data.lens = 20.0
    size = (64, 64)
    with_aurora = render(scene, tmp_path / "lake.exr", size=size)
    aurora.hide_render = True
    without = render(scene, tmp_path / "lake_dark.exr", size=size)
    excess = (with_aurora - without)[..., 1]  # green
    horizon = int(round(horizon_row(scene)))
    above = excess[: horizon - 1].max()
    below = excess[horizon + 2 :, 16:48]
    assert above > 0, "the curtain is in view"
    # The mirror image: bright green below the horizon, where only the lake can show the sky.
    assert below.max() > 0.01 * above and (below > 0.005 * above).sum() >= 10


def test_adaptive_sampling_stops_the_converged_pixels_early(curtain, tmp_path):
    """The scene builder's adaptive sampling stops converged pixels from 16 samples on (Cycles
    tests after 16, 32, 48, ... samples once past the minimum, and a minimum of 15 or 16 would put
    the first test at 32) and spends the rest of the cap on the noisy ones. With one seed, a pixel
    that takes every sample repeats the non-adaptive render's value exactly; one that stopped
    after n samples repeats the n-sample render's, as long as a pixel's sample sequence does not
    depend on the render's sample count: Cycles' classic tabulated Sobol pattern, whose table is
    the same for every count up to 256 (``MIN_TAB_SOBOL_SAMPLES``), not the automatic blue noise,
    which is laid out for the count (with it no pixel matched)."""
    scene, _ = curtain("FOREST")
    assert scene.cycles.use_adaptive_sampling
    scene.cycles.sampling_pattern = "TABULATED_SOBOL"
    size, samples = (64, 36), 64
    adaptive = render(scene, tmp_path / "adaptive.exr", size=size, samples=samples, adaptive=True)
    full = render(scene, tmp_path / "full.exr", size=size, samples=samples)
    stopped = np.any(adaptive != full, axis=-1)
    print(f"{stopped.mean():.0%} of the pixels stopped early")
    assert stopped.mean() > 0.25, "the smooth sky and snow stop early"
    assert (~stopped).sum() >= 5, "the noisiest pixels (treeline) take every sample"
    lum_a, lum_f = adaptive[stopped] @ LUMINANCE, full[stopped] @ LUMINANCE
    assert abs(lum_a.mean() / lum_f.mean() - 1.0) < 0.05, "the stopped pixels keep their brightness"
    # The sky above the aurora (the top rows) stops at the first test, after 16 samples: its
    # pixels equal the 16-sample render's exactly. (render() sets adaptive sampling either way.)
    at_16 = render(scene, tmp_path / "full_16.exr", size=size, samples=16)
    sky = slice(0, size[1] // 4)
    at_first_test = np.all(adaptive[sky] == at_16[sky], axis=-1)
    print(f"{at_first_test.mean():.0%} of the top quarter stopped after 16 samples")
    assert at_first_test.mean() > 0.2, "the smooth sky stops at Cycles' first test"


@pytest.mark.parametrize("inclination", [78.0, -70.0])
def test_aim_at_magnetic_zenith_looks_up_the_field_in_both_hemispheres(addon, inclination):
    land = landscape_module(addon)
    frame = importlib.import_module(f"{addon.__name__}.physics.frame")
    scene = build(landscape="TUNDRA", camera="20MM")
    land.aim_at_magnetic_zenith(scene.camera, inclination, 10.0)
    bpy.context.view_layer.update()
    forward = np.array(scene.camera.matrix_world.to_3x3().col[2]) * -1.0
    b = frame.field_direction(inclination, 10.0)
    np.testing.assert_allclose(forward, -b if b[2] < 0 else b, atol=1e-6)
    assert forward[2] > 0.9, "up, 12-20 degrees from the zenith"
