# SPDX-License-Identifier: GPL-3.0-or-later
"""The polar night landscape: snowy terrain on the spherical Earth, lake, conifer forest, camera.

Geometry comes from the pure-numpy :mod:`.terrain` and :mod:`.conifers`; this module only writes
datablocks. Everything it makes is tagged (:data:`TAG`) and lives in one collection per scene,
so a rebuild removes exactly what the last build made and nothing of the user's.

Order of work in :func:`build`: validate and compute every array first (bad input raises
``ValueError`` before a datablock exists), then write; if writing fails the new datablocks are
removed again, so nothing is left half-built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import bpy
import numpy as np

from . import conifers, terrain
from .nodes import node_tree

TAG = "aurora_landscape"
"""Custom property on every object, collection, mesh, material and node group the builder made."""

COLLECTION = "Aurora Landscape"
VARIANTS = "Aurora Conifer Variants"

CAMERA_HEIGHT_M = 2.0
"""Camera height above the snow in metres (a photographer's tripod)."""

CAMERA_PRESETS: dict[str, tuple[str, float, float]] = {
    # name: (label, focal length mm, pitch above the horizon in degrees). Pitches put the
    # horizon about a fifth up the 16:9 frame and a 100-250 km curtain 200 km away inside it.
    "14MM": ("14 mm", 14.0, 22.0),
    "20MM": ("20 mm", 20.0, 18.0),
    "24MM": ("24 mm", 24.0, 15.0),
    "FISHEYE": ("All-sky fisheye", 0.0, 90.0),
}

LANDSCAPES = {
    "FOREST": ("Boreal Forest", "Snowy hills with a spruce and pine forest, a clearing in front of the camera"),
    "TUNDRA": ("Open Tundra", "Treeless snowy hills out to the horizon"),
    "LAKE": ("Lake Shore", "A lake in front of the camera mirroring the sky, forest around its shore"),
}

SNOW_ALBEDO = 0.9
"""Diffuse reflectance of the snow (fresh snow 0.96-0.99, less with impurities: :cite:`WarrenWiscombe1980`)."""

FOREST_RADIUS_M = 2_000.0
"""The forest (trees, then its far canopy: :data:`CANOPY_FROM_M`) reaches this far from the camera
by default; farther trees are about a pixel at 14 mm and 960 px (12 m at 2 km: 0.34°, ~2 px)."""


CANOPY_FROM_M = 300.0
"""Beyond this distance the builder's forest is its far canopy (:func:`terrain.canopy_shell`),
not instanced trees. At 14 mm and 960 px (2.7 mrad a pixel) an 11 m spruce 300 m away is 14 px
tall and 4 px wide, and the farther trees, a few pixels each and overlapping, make a dark band
whose every edge pixel sees tree or sky at random: grain. Chosen by measurement (480×270, 32
samples, make render's settings: display noise off the stars 0.270 levels with the canopy from
700 m, 0.251 from 300 m, ``bench/landscape.py --canopy-from``), the transition checked in a
960×540 render (no seam: tests/blender/test_landscape.py compares it with every tree instanced)."""


@dataclass(frozen=True)
class ForestSettings:
    density_per_ha: float = 60.0
    height_m: float = 11.0
    radius_m: float = FOREST_RADIUS_M
    variants: int = 6
    seed: int = 0
    canopy_from_m: float = CANOPY_FROM_M
    """Trees stand as instances out to here, the far canopy beyond (to ``radius_m``)."""


# ---------------------------------------------------------------------------------------------
# Bookkeeping: find and remove what a previous build made


def _tagged(idblock) -> bool:
    return bool(idblock.get(TAG))


def _tag(idblock, value=1):
    idblock[TAG] = value
    return idblock


def landscape_collection(scene):
    """This scene's landscape collection (a tagged child of the scene collection), or None."""
    return next((c for c in scene.collection.children if _tagged(c) and c.get(TAG) == "landscape"), None)


def remove_built(scene) -> None:
    """Remove the objects, meshes, materials, node groups and collections the last build made."""
    collection = landscape_collection(scene)
    if collection is not None:
        remove_collection(scene, collection)


def forest_collection(scene, ground_name: str):
    """The collection *Add Forest* made on the object named ``ground_name``, or None."""
    return next(
        (
            c
            for c in scene.collection.children
            if _tagged(c) and c.get(TAG) == "forest" and c.get("ground") == ground_name
        ),
        None,
    )


def remove_collection(scene, collection) -> None:
    """Remove a tagged collection with its tagged objects and their orphaned tagged data.

    Objects the user moved into it are not deleted: they go to the scene collection.
    Datablocks still used elsewhere (a material the user assigned) are kept.
    """
    collections = [collection, *collection.children_recursive]
    collections += [obj["variants"] for obj in collection.objects if _tagged(obj) and obj.get("variants") is not None]
    others = [c for c in scene.collection.children_recursive if c not in collections]
    for coll in collections:
        for obj in list(coll.objects):
            if _tagged(obj):
                continue
            # The user's object: keep it in the scene, outside the collection about to go.
            if obj.name not in scene.collection.objects and not any(obj.name in c.objects for c in others):
                scene.collection.objects.link(obj)
            coll.objects.unlink(obj)
    doomed = [obj for coll in collections for obj in coll.objects if _tagged(obj)]
    data = {obj.data for obj in doomed if obj.data is not None}
    for obj in doomed:
        if obj.name in bpy.data.objects:
            bpy.data.objects.remove(obj)
    for block in data:
        if _tagged(block) and block.users == 0:
            (bpy.data.meshes if isinstance(block, bpy.types.Mesh) else bpy.data.cameras).remove(block)
    for coll in collections:
        if coll.name in bpy.data.collections:
            bpy.data.collections.remove(coll)
    for pool in (bpy.data.materials, bpy.data.node_groups, bpy.data.meshes):
        for block in list(pool):
            if _tagged(block) and block.users == 0:
                pool.remove(block)


# ---------------------------------------------------------------------------------------------
# Materials


def _diffuse_material(name, colour):
    material = _tag(bpy.data.materials.new(name))
    tree = node_tree(material)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (*colour, 1.0)
    tree.links.new(diffuse.outputs[0], out.inputs["Surface"])
    material.diffuse_color = (*colour, 1.0)
    return material


def snow_material():
    """Lambertian snow of albedo :data:`SNOW_ALBEDO` (a Diffuse BSDF: cheaper than Principled)."""
    return _diffuse_material("Aurora Snow", (SNOW_ALBEDO,) * 3)


SNOW_DETAIL_M = (60.0, 240.0)
"""From the first distance to the second (metres from the camera) the needles' per-face snow
blends into its mean (:data:`FAR_SNOW_SHARE`). A branch's snow patch is about half a metre: at
14 mm and 960 px (2.7 mrad a pixel) it fills a pixel at ~190 m, and farther each pixel's samples
land on snow (albedo 0.86) or needles (0.03) at random, grain that the denoiser keeps because
its albedo guide has the same grain. Blended, a distant crown is the grey it averages to."""

FAR_SNOW_SHARE = 0.40
"""The share of snow a crown shows from the side at a distance, where its patches blend
(matched in a render: the treeline as bright with the blend as without, tests/blender/test_landscape.py)."""


def needle_material():
    """Dark spruce needles (albedo ~0.05), mixed with snow by the mesh's per-face ``snow`` value,
    which far from the camera blends into its mean (:data:`SNOW_DETAIL_M`)."""
    material = _tag(bpy.data.materials.new("Aurora Conifer Needles"))
    tree = node_tree(material)
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    needles = nodes.new("ShaderNodeBsdfDiffuse")
    needles.inputs["Color"].default_value = (0.030, 0.050, 0.032, 1.0)
    snow = nodes.new("ShaderNodeBsdfDiffuse")
    snow.inputs["Color"].default_value = (SNOW_ALBEDO * 0.95,) * 3 + (1.0,)
    attribute = nodes.new("ShaderNodeAttribute")
    attribute.attribute_type = "GEOMETRY"
    attribute.attribute_name = "snow"
    camera = nodes.new("ShaderNodeCameraData")
    far = nodes.new("ShaderNodeMapRange")
    far.name = "Snow Detail"
    far.interpolation_type = "SMOOTHSTEP"
    far.inputs["From Min"].default_value, far.inputs["From Max"].default_value = SNOW_DETAIL_M
    blend = nodes.new("ShaderNodeMix")
    blend.name = "Far Snow"
    blend.data_type = "FLOAT"
    links.new(camera.outputs["View Distance"], far.inputs["Value"])
    links.new(far.outputs["Result"], blend.inputs["Factor"])
    links.new(attribute.outputs["Fac"], blend.inputs["A"])
    blend.inputs["B"].default_value = FAR_SNOW_SHARE
    mix = nodes.new("ShaderNodeMixShader")
    links.new(blend.outputs["Result"], mix.inputs[0])
    links.new(needles.outputs[0], mix.inputs[1])
    links.new(snow.outputs[0], mix.inputs[2])
    links.new(mix.outputs[0], out.inputs["Surface"])
    material.diffuse_color = (0.03, 0.05, 0.03, 1.0)
    return material


def lake_material(frozen: bool):
    """Open water: a black dielectric (IOR 1.33) mirror with Fresnel reflectance, roughness 0.02.
    Frozen: rough ice (IOR 1.31, roughness 0.25) with a little snow dust in the base colour."""
    material = _tag(bpy.data.materials.new("Aurora Lake Ice" if frozen else "Aurora Lake Water"))
    tree = node_tree(material)
    bsdf = next(node for node in tree.nodes if node.bl_idname == "ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (0.12, 0.14, 0.16, 1.0) if frozen else (0.0, 0.0, 0.0, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.25 if frozen else 0.02
    bsdf.inputs["IOR"].default_value = 1.31 if frozen else 1.33
    return material


# ---------------------------------------------------------------------------------------------
# Meshes


def _mesh(name, vertices, polygons_flat, loop_totals):
    """A mesh from numpy arrays via foreach_set (from_pydata is ~10x slower at 10⁵ vertices)."""
    mesh = _tag(bpy.data.meshes.new(name))
    vertices = np.asarray(vertices, dtype=np.float32)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.ravel())
    mesh.loops.add(len(polygons_flat))
    mesh.loops.foreach_set("vertex_index", np.asarray(polygons_flat, dtype=np.int32))
    totals = np.asarray(loop_totals, dtype=np.int32)
    mesh.polygons.add(len(totals))
    mesh.polygons.foreach_set("loop_start", (np.cumsum(totals) - totals).astype(np.int32))
    mesh.polygons.foreach_set("loop_total", totals)
    mesh.update(calc_edges=True)
    mesh.validate(clean_customdata=False)
    return mesh


def terrain_mesh(
    relief: terrain.Relief, lake: terrain.Lake | None, radius_m=terrain.TERRAIN_RADIUS_M, rings=180, segments=512
):
    xy, quads, fan = terrain.polar_grid(radius_m, rings, segments)
    z = terrain.ground_height(xy[:, 0], xy[:, 1], relief, lake)
    vertices = np.column_stack([xy, z])
    flat = np.concatenate([fan.ravel(), quads.ravel()])
    totals = np.concatenate([np.full(len(fan), 3), np.full(len(quads), 4)])
    mesh = _mesh("Aurora Terrain", vertices, flat, totals)
    mesh.polygons.foreach_set("use_smooth", np.ones(len(totals), dtype=bool))
    return mesh


def lake_mesh(lake: terrain.Lake, segments=256):
    """The lake surface: a flat disk at the lake level, a little larger than the shore."""
    angle = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    cx, cy = lake.centre
    ring = np.column_stack(
        [
            cx + 1.1 * lake.half_width_m * np.cos(angle),
            cy + 1.1 * lake.half_length_m * np.sin(angle),
            np.full(segments, lake.level_m),
        ]
    )
    return _mesh("Aurora Lake", ring, np.arange(segments), [segments])


def conifer_variant_mesh(shape: conifers.ConiferShape, name: str, bark, needles):
    tree = conifers.conifer_mesh(shape)
    mesh = _mesh(name, tree.vertices, tree.faces.ravel(), np.full(len(tree.faces), 3))
    mesh.materials.append(bark)
    mesh.materials.append(needles)
    mesh.polygons.foreach_set("material_index", tree.material.astype(np.int32))
    snow = mesh.attributes.new("snow", "FLOAT", "FACE")
    snow.data.foreach_set("value", tree.snow.astype(np.float32))
    return mesh


def forest_node_group(variants_collection):
    """Geometry Nodes: one instance of a variant per point, picked by the ``variant`` attribute,
    turned by ``rotation`` and scaled by ``scale``. The instances are never realized, so Cycles
    keeps each variant's mesh once and every tree costs one transform."""
    group = _tag(bpy.data.node_groups.new("Aurora Forest", "GeometryNodeTree"))
    group.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = group.nodes, group.links
    source = nodes.new("NodeGroupInput")
    sink = nodes.new("NodeGroupOutput")
    info = nodes.new("GeometryNodeCollectionInfo")
    info.transform_space = "ORIGINAL"
    info.inputs["Collection"].default_value = variants_collection
    info.inputs["Separate Children"].default_value = True
    info.inputs["Reset Children"].default_value = True
    instance = nodes.new("GeometryNodeInstanceOnPoints")
    instance.inputs["Pick Instance"].default_value = True

    def attribute(name, kind):
        node = nodes.new("GeometryNodeInputNamedAttribute")
        node.data_type = kind
        node.inputs["Name"].default_value = name
        return next(s for s in node.outputs if s.enabled and s.name == "Attribute")

    euler = nodes.new("FunctionNodeEulerToRotation")
    links.new(attribute("rotation", "FLOAT_VECTOR"), euler.inputs[0])
    links.new(source.outputs[0], instance.inputs["Points"])
    links.new(info.outputs[0], instance.inputs["Instance"])
    links.new(attribute("variant", "INT"), instance.inputs["Instance Index"])
    links.new(euler.outputs[0], instance.inputs["Rotation"])
    links.new(attribute("scale", "FLOAT"), instance.inputs["Scale"])
    links.new(instance.outputs[0], sink.inputs[0])
    return group


def canopy_mesh(shell: terrain.CanopyShell, needles):
    """The far canopy's mesh, in the needle material (its ``snow`` per face as the trees')."""
    mesh = _mesh("Aurora Far Canopy", shell.vertices, shell.faces.ravel(), np.full(len(shell.faces), 3))
    mesh.materials.append(needles)
    snow = mesh.attributes.new("snow", "FLOAT", "FACE")
    snow.data.foreach_set("value", shell.snow.astype(np.float32))
    return mesh


def forest_points_mesh(scatter: terrain.Scatter, z, nominal_heights):
    """Points (vertices only) with per-point ``variant``, ``scale`` and ``rotation`` attributes."""
    mesh = _tag(bpy.data.meshes.new("Aurora Forest Points"))
    n = len(scatter)
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", np.column_stack([scatter.xy, z]).astype(np.float32).ravel())
    variant = mesh.attributes.new("variant", "INT", "POINT")
    variant.data.foreach_set("value", scatter.variant.astype(np.int32))
    scale = mesh.attributes.new("scale", "FLOAT", "POINT")
    scale.data.foreach_set(
        "value", (scatter.height_m / np.asarray(nominal_heights)[scatter.variant]).astype(np.float32)
    )
    rotation = mesh.attributes.new("rotation", "FLOAT_VECTOR", "POINT")
    euler = np.zeros((n, 3), dtype=np.float32)
    euler[:, 2] = scatter.turn_rad
    rotation.data.foreach_set("vector", euler.ravel())
    mesh.update()
    return mesh


# ---------------------------------------------------------------------------------------------
# Forest on any ground (the builder's terrain or the artist's own object)


def make_forest(collection, scatter: terrain.Scatter, z, forest: ForestSettings, name="Aurora Forest"):
    """Variant meshes in a collection of their own (not in the scene: only instanced), the
    points object with the instancing modifier linked into ``collection``. Returns the object."""
    shapes = conifers.variants(forest.variants, forest.height_m, forest.seed)
    bark = _diffuse_material("Aurora Conifer Bark", (0.035, 0.025, 0.02))
    needles = needle_material()
    variants_collection = _tag(bpy.data.collections.new(VARIANTS), "variants")
    for index, shape in enumerate(shapes):
        # Zero-padded names: Collection Info's separate children come in name order.
        label = f"Aurora Conifer {index:02d} ({shape.kind})"
        obj = _tag(bpy.data.objects.new(label, conifer_variant_mesh(shape, label, bark, needles)))
        variants_collection.objects.link(obj)
    points = _tag(bpy.data.objects.new(name, forest_points_mesh(scatter, z, [s.height_m for s in shapes])))
    modifier = points.modifiers.new("Aurora Forest", "NODES")
    modifier.node_group = forest_node_group(variants_collection)
    points["variants"] = variants_collection
    collection.objects.link(points)
    return points


def scatter_on_object(ground, forest: ForestSettings, clearing_m=60.0, heading_deg=0.0, origin=(0.0, 0.0)):
    """Trees over ``ground``'s own extent: Poisson-disk over its world XY bounds, each tree
    dropped onto the surface by a ray cast; points that miss it (holes, a non-rectangular
    outline) or land on slopes steeper than 40° are dropped. Returns (scatter, z)."""
    from mathutils import Vector

    corners = np.array([ground.matrix_world @ Vector(c) for c in ground.bound_box])
    low, high = corners.min(axis=0), corners.max(axis=0)
    centre = 0.5 * (low[:2] + high[:2])
    half = np.maximum(0.5 * (high[:2] - low[:2]), 1.0)
    scatter = terrain.forest_scatter(
        half,
        forest.density_per_ha,
        forest.height_m,
        forest.variants,
        forest.seed,
        centre=centre - np.asarray(origin),
        clearing_m=clearing_m,
        heading_deg=heading_deg,
    )
    inverse = ground.matrix_world.inverted()
    top = high[2] + 10.0
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = ground.evaluated_get(depsgraph)
    down_local = (inverse.to_3x3() @ Vector((0.0, 0.0, -1.0))).normalized()
    z = np.full(len(scatter), np.nan)
    for index, (x, y) in enumerate(scatter.xy + np.asarray(origin)):
        hit, location, normal, _ = evaluated.ray_cast(inverse @ Vector((x, y, top)), down_local)
        if hit:
            world_normal = (inverse.transposed().to_3x3() @ normal).normalized()
            if world_normal.z > math.cos(math.radians(40.0)):
                z[index] = (ground.matrix_world @ location).z
    ok = np.isfinite(z)
    scatter = terrain.Scatter(
        xy=scatter.xy[ok] + np.asarray(origin),
        height_m=scatter.height_m[ok],
        variant=scatter.variant[ok],
        turn_rad=scatter.turn_rad[ok],
    )
    return scatter, z[ok] - 0.2  # sink the trunk base a little into the snow


def add_forest(context, ground, forest: ForestSettings):
    """*Add Forest*: conifers over the artist's own ground object, replacing an earlier forest
    on it. A clearing of 60 m is kept around and in front of the scene camera. Returns the
    forest object. Raises ``ValueError`` (nothing written) for bad settings or no trees."""
    if ground is None or ground.type != "MESH":
        raise ValueError("Add Forest needs a mesh object as the ground (select it, make it active)")
    scene = context.scene
    origin, heading = (0.0, 0.0), 0.0
    if scene.camera is not None:
        from mathutils import Vector

        origin = tuple(scene.camera.matrix_world.translation[:2])
        forward = scene.camera.matrix_world.to_3x3() @ Vector((0.0, 0.0, -1.0))
        if math.hypot(forward.x, forward.y) > 1e-6:
            heading = math.degrees(math.atan2(forward.x, forward.y))
    scatter, z = scatter_on_object(ground, forest, heading_deg=heading, origin=origin)
    conifers.variants(forest.variants, forest.height_m, forest.seed)
    if len(scatter) == 0:
        raise ValueError(
            f"no tree fits on '{ground.name}': it is smaller than the tree spacing "
            f"({terrain.spacing_for_density(forest.density_per_ha):.1f} m) or too steep"
        )
    previous = forest_collection(scene, ground.name)
    if previous is not None:
        remove_collection(scene, previous)
    collection = _tag(bpy.data.collections.new(f"Aurora Forest ({ground.name})"), "forest")
    collection["ground"] = ground.name
    scene.collection.children.link(collection)
    try:
        return make_forest(collection, scatter, z, forest)
    except Exception:
        remove_collection(scene, collection)
        raise


# ---------------------------------------------------------------------------------------------
# Camera


def camera_object(preset: str, name="Aurora Camera"):
    """Camera at the tripod looking north (or straight up for the fisheye, north at the top)."""
    if preset not in CAMERA_PRESETS:
        raise ValueError(f"camera preset '{preset}' is not one of {', '.join(CAMERA_PRESETS)}")
    _label, lens, pitch = CAMERA_PRESETS[preset]
    data = _tag(bpy.data.cameras.new(name))
    data.sensor_width = 36.0
    data.clip_start = 0.1
    data.clip_end = 3.0e6  # the horizon at 300 km altitude lies ~2000 km away
    if preset == "FISHEYE":
        # Equisolid (r = 2f sin(θ/2)), 180°: the whole sky in a circle the height of the frame
        # (16:9, sensor 36 x 20.25 mm: f = 10.125 / (2 sin 45°) = 7.16 mm).
        data.type = "PANO"
        if hasattr(data, "panorama_type"):
            data.panorama_type = "FISHEYE_EQUISOLID"
        data.fisheye_fov = math.pi
        data.fisheye_lens = 10.125 / (2.0 * math.sin(math.radians(45.0)))
        rotation = (math.pi, 0.0, math.pi)  # look up; image top = north, east on the left
    else:
        data.lens = lens
        rotation = (math.radians(90.0 + pitch), 0.0, 0.0)
    camera = _tag(bpy.data.objects.new(name, data))
    camera.location = (0.0, 0.0, CAMERA_HEIGHT_M)
    camera.rotation_euler = rotation
    return camera


def aim_at_magnetic_zenith(camera, inclination_deg: float, declination_deg: float) -> None:
    """Point ``camera`` up the field line (the magnetic zenith, where a corona's rays converge),
    image top toward geographic north. The upward field direction: −B̂ in the north, +B̂ south."""
    from mathutils import Vector

    from ..physics import frame

    b = frame.field_direction(inclination_deg, declination_deg)
    up = -b if b[2] < 0.0 else b
    camera.rotation_euler = Vector(up.tolist()).to_track_quat("-Z", "Y").to_euler()


# ---------------------------------------------------------------------------------------------
# The whole landscape


def build(
    context,
    landscape: str = "FOREST",
    camera: str = "14MM",
    keep_camera: bool = False,
    forest: ForestSettings = ForestSettings(),
    lake_frozen: bool = False,
    relief_m: float = 250.0,
    seed: int = 0,
):
    """Build (or rebuild) the landscape in ``context.scene``; returns the scene camera.

    Parameters: ``landscape`` one of :data:`LANDSCAPES`; ``camera`` one of
    :data:`CAMERA_PRESETS`; ``keep_camera``: keep the scene's camera if it is not one this
    builder made; ``forest`` trees (density trees/ha, mean height m, radius m); ``relief_m``
    amplitude of the distant hills in metres; ``seed`` for the relief and the forest.
    Raises ``ValueError`` naming the bad parameter before anything is written.
    """
    scene = context.scene
    # 1. Validate and compute everything (no datablocks yet).
    if landscape not in LANDSCAPES:
        raise ValueError(f"landscape '{landscape}' is not one of {', '.join(LANDSCAPES)}")
    if camera not in CAMERA_PRESETS:
        raise ValueError(f"camera preset '{camera}' is not one of {', '.join(CAMERA_PRESETS)}")
    if not (100.0 <= forest.radius_m <= 20_000.0):
        raise ValueError(f"forest radius = {forest.radius_m} m is outside the valid range 100..20000")
    if not (100.0 <= forest.canopy_from_m <= 20_000.0):
        raise ValueError(f"far canopy from = {forest.canopy_from_m} m is outside the valid range 100..20000")
    relief = terrain.Relief(seed=seed, far_m=relief_m, near_m=min(4.0, relief_m))
    lake = terrain.Lake(seed=seed) if landscape == "LAKE" else None
    scatter = z = shell = None
    if landscape != "TUNDRA":

        def inside(x, y):
            return np.hypot(x, y) < forest.radius_m

        keep = inside if lake is None else (lambda x, y: inside(x, y) & (lake.inside(x, y) > 0.08))
        scatter = terrain.forest_scatter(
            forest.radius_m,
            forest.density_per_ha,
            forest.height_m,
            forest.variants,
            forest.seed + seed,
            clearing_m=30.0 if lake is None else 20.0,
            keep=keep,
        )
        if forest.canopy_from_m < forest.radius_m:
            # The same stands (scattered over the whole radius, so the glades do not move), the
            # far ones drawn by the canopy.
            shell = terrain.canopy_shell(
                forest.canopy_from_m,
                forest.radius_m,
                relief,
                forest.height_m,
                terrain.spacing_for_density(forest.density_per_ha),
                forest.seed + seed,
                scatter.glade_threshold,
                lake,
            )
            near = np.hypot(scatter.xy[:, 0], scatter.xy[:, 1]) < forest.canopy_from_m
            scatter = terrain.Scatter(
                xy=scatter.xy[near],
                height_m=scatter.height_m[near],
                variant=scatter.variant[near],
                turn_rad=scatter.turn_rad[near],
                glade_threshold=scatter.glade_threshold,
            )
        z = terrain.ground_height(scatter.xy[:, 0], scatter.xy[:, 1], relief, lake) - 0.2
        conifers.variants(forest.variants, forest.height_m, forest.seed)  # validates the variant count
    user_camera = scene.camera if keep_camera and scene.camera is not None and not _tagged(scene.camera) else None

    # 2. Replace the previous build, then write.
    remove_built(scene)
    collection = _tag(bpy.data.collections.new(COLLECTION), "landscape")
    scene.collection.children.link(collection)
    try:
        ground = _tag(bpy.data.objects.new("Aurora Terrain", terrain_mesh(relief, lake)))
        ground.data.materials.append(snow_material())
        collection.objects.link(ground)
        if lake is not None:
            water = _tag(bpy.data.objects.new("Aurora Lake", lake_mesh(lake)))
            water.data.materials.append(lake_material(lake_frozen))
            collection.objects.link(water)
        if scatter is not None and len(scatter):
            trees = make_forest(collection, scatter, z, forest)
            if shell is not None and len(shell.faces):
                needles = trees["variants"].objects[0].data.materials[1]  # the trees' own needles
                canopy = _tag(bpy.data.objects.new("Aurora Far Canopy", canopy_mesh(shell, needles)))
                collection.objects.link(canopy)
        if user_camera is None:
            cam = camera_object(camera)
            collection.objects.link(cam)
            scene.camera = cam
        collection["settings"] = {"landscape": landscape, "camera": camera, "trees": len(scatter or ())}
    except Exception:
        remove_built(scene)
        raise
    return scene.camera


def tree_count(scene) -> int:
    """Number of trees the scene's landscape forest holds (0 without one)."""
    collection = landscape_collection(scene)
    if collection is None:
        return 0
    return sum(
        len(obj.data.vertices)
        for obj in collection.objects
        if obj.type == "MESH" and obj.modifiers.get("Aurora Forest")
    )
