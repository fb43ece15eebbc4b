# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene building: aurora volume objects, their emission-only material, and the polar night scene.

Everything here writes datablocks from finished results (a baked .vdb, validated parameters);
no physics is computed here. Units: metres, world frame +X east, +Y north, +Z up.
"""

from __future__ import annotations

from pathlib import Path

import bpy

from ..physics import constants, rgb
from .nodes import node_tree

AURORA_MATERIAL_TAG = "aurora_material"
"""Custom property marking materials built by :func:`aurora_material` (value: material version)."""

EXPOSURE_NODE = "Aurora Exposure"
"""Name of the Value node holding the photographic gain (cd m⁻² → display-linear)."""

NIGHT_SKY_LUMINANCE: float = 2.5e-4
"""Luminance of a dark, moonless natural night sky in cd m⁻² (≈21.6 mag arcsec⁻² in V;
L = 10.8e4 · 10^(−0.4 m) cd m⁻², the usual astronomical conversion). Airglow and starlight."""

NIGHT_SKY_COLOUR = (0.55, 0.75, 1.0)
"""Relative linear Rec.709 tint of the night sky background (bluish), luminance-normalised below."""

SKY_LUMINANCE_KEY = "aurora_sky_luminance"
"""Custom property on the world holding the sky luminance in cd m⁻² it was built with."""

CLIP_END_M: float = 3.0e6
"""Camera far clip in metres: the horizon at 300 km altitude lies ~2000 km away."""


def working_space() -> str:
    """Name of the .blend's scene-linear working colour space (Blender 5: configurable; 4.5: Rec.709)."""
    colorspace = getattr(bpy.data, "colorspace", None)
    return getattr(colorspace, "working_space", "Linear Rec.709") if colorspace else "Linear Rec.709"


def exposure_gain(scene) -> float:
    """Display-linear value per cd m⁻² for the scene's camera settings (``scene.aurora``)."""
    settings = scene.aurora
    return rgb.exposure_gain(settings.iso, settings.f_number, settings.shutter_s)


def _output(node, identifier):
    return next(socket for socket in node.outputs if socket.identifier == identifier)


def aurora_material(scene, name: str = "Aurora Emission") -> bpy.types.Material:
    """Emission-only volume material reading the three line grids.

    Emission colour = Σ_line grid(VER) · RGB(line) · k(line), strength = photographic gain, where
    RGB(line) is the working-space colour of 1 W m⁻² sr⁻¹ of the line in cd m⁻² and
    k(line) converts photons cm⁻³ s⁻¹ integrated over a metre of path to W m⁻² sr⁻¹. Cycles
    integrates emission strength per metre along each ray, so a pixel shows the line-of-sight
    column radiance times the camera gain. No density, absorption or scattering.

    Atmospheric extinction (``scene.aurora_sky.use_extinction``): each line's emission is
    multiplied by T = 10^(−0.4 k X), X the Kasten–Young airmass of the ray's elevation
    (from the Geometry node's Incoming vector, which points back along the ray). All auroral
    emission lies above the ≤ 30 km of air that dims it, so one factor per ray is exact for
    every sample on it. k per line sits in Value nodes that :func:`.sky.update_extinction`
    rewrites (0 turns extinction off).
    """
    from . import nodes as node_math
    from . import sky

    material = bpy.data.materials.new(name)
    material[AURORA_MATERIAL_TAG] = 1
    tree = node_tree(material)
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    output = nodes.new("ShaderNodeOutputMaterial")
    output.location = (900, 0)
    emission = nodes.new("ShaderNodeEmission")
    emission.location = (650, 0)
    gain = nodes.new("ShaderNodeValue")
    gain.name = gain.label = EXPOSURE_NODE
    gain.location = (400, -250)
    gain.outputs[0].default_value = exposure_gain(scene)

    space = working_space()
    expr = node_math.Expr(tree, x=-1000, y=700)
    geometry = nodes.new("ShaderNodeNewGeometry")
    geometry.location = (-1200, 700)
    airmass = node_math.kasten_young_airmass(expr, expr.mul(expr.z_of(geometry.outputs["Incoming"]), -1.0))
    k_lines = sky.line_k(scene)
    total = None
    for index, (line, grid) in enumerate(zip(constants.LINES, constants.GRID_NAMES)):
        attribute = nodes.new("ShaderNodeAttribute")
        attribute.attribute_type = "GEOMETRY"
        attribute.attribute_name = grid
        attribute.location = (-400, -200 * index)
        scale = nodes.new("ShaderNodeVectorMath")
        scale.operation = "SCALE"
        scale.label = f"{line / 10:.1f} nm"
        scale.location = (-150, -200 * index)
        colour = rgb.line_rgb(line / 10.0, space) * rgb.photon_radiance_factor(line)
        scale.inputs[0].default_value = tuple(float(c) for c in colour)
        k_node = expr.value(float(k_lines[index]), f"{node_math.EXTINCTION_K_PREFIX}{line}")
        links.new(
            expr.mul(_output(attribute, "Fac"), node_math.transmittance(expr, airmass, k_node)), scale.inputs["Scale"]
        )
        if total is None:
            total = scale
        else:
            add = nodes.new("ShaderNodeVectorMath")
            add.operation = "ADD"
            add.location = (100 + 120 * index, -100 * index)
            links.new(total.outputs[0], add.inputs[0])
            links.new(scale.outputs[0], add.inputs[1])
            total = add
    links.new(total.outputs[0], emission.inputs["Color"])
    links.new(gain.outputs[0], emission.inputs["Strength"])
    links.new(emission.outputs[0], output.inputs["Volume"])
    return material


def update_exposure(scene) -> None:
    """Write the scene's photographic gain into every aurora and sky material, the world and the moonlight."""
    if scene is None:
        return
    value = exposure_gain(scene)
    for material in bpy.data.materials:
        if (material.get(AURORA_MATERIAL_TAG) or material.get("aurora_sky")) and material.node_tree:
            node = material.node_tree.nodes.get(EXPOSURE_NODE)
            if node is not None:
                node.outputs[0].default_value = value
    world = scene.world
    if world is not None and world.get(SKY_LUMINANCE_KEY) and world.node_tree:
        for node in world.node_tree.nodes:
            if node.bl_idname == "ShaderNodeBackground":
                node.inputs["Strength"].default_value = world[SKY_LUMINANCE_KEY] * value
    from . import sky

    sky.update_sky_exposure(scene, value)


def blend_relative(path: Path) -> str:
    """``//``-relative path when the .blend is saved and the file lies beside it, else absolute."""
    if bpy.data.filepath:
        try:
            return bpy.path.relpath(str(path))
        except ValueError:  # another drive on Windows
            pass
    return str(path)


def new_aurora_object(context, name: str = "Aurora") -> bpy.types.Object:
    """Volume object with the emission material, linked to the scene, with no grids yet (the bake
    that follows points it at its file: :func:`.baking.apply_bake`)."""
    volume = bpy.data.volumes.new(name)
    # VER reaches 10⁵–10⁶ photons cm⁻³ s⁻¹ in bright aurora: beyond half floats (max 65504).
    volume.render.precision = "FULL"
    volume.render.space = "OBJECT"
    volume.render.step_size = 0.0  # automatic until grids load: set_volume_step
    if hasattr(volume.render, "clipping"):
        volume.render.clipping = 0.0  # the grids are already sparse; keep every photon
    volume.materials.append(aurora_material(context.scene, f"{name} Emission"))
    obj = bpy.data.objects.new(name, volume)
    context.collection.objects.link(obj)
    return obj


STEP_VOXEL_EDGES = 1.5
"""Cycles' ray-marching step through an aurora volume, in its grids' finest voxel edges.

``bench/volume_step.py`` measured it on the ``make render`` scene (camera-fitted field-aligned
grids, 256 m across B): in the aurora's band of the frame one edge renders with the noise of
Cycles' automatic step (7.79 % against 7.78 % at 8 samples) in 0.29 of its time, 1.5 edges with
1.4 % more noise in 0.72 of one edge's time, the least cost at equal noise of the steps tried
(1 to 4 edges), and the band's mean unchanged within its noise: an emission-only volume's
estimate of the line integral stays unbiased whatever the step (each sample's random offset
along the ray). In the foreground (snow and trees the aurora lights) the step changes neither
the time nor the noise."""


def volume_step_m(volume) -> float | None:
    """The step :func:`set_volume_step` gives ``volume``: :data:`STEP_VOXEL_EDGES` times its grids'
    shortest voxel edge, in object space (metres); None when no grid is loaded."""
    volume.grids.load()  # the file's grid metadata (a no-op when loaded)
    edges = [min(grid.matrix_object.to_3x3().col[axis].length for axis in range(3)) for grid in volume.grids]
    return STEP_VOXEL_EDGES * min(edges) if edges else None


def set_volume_step(volume, voxel_edge_m: float | None = None) -> None:
    """Set Cycles' ray-marching step through ``volume`` from its grids (object space).

    Cycles' automatic step (``step_size = 0``) is far shorter than any voxel edge on the
    field-aligned grids (rotated to the field, 4× longer along it): ``bench/volume_step.py``
    measured 3.5× the render time of a one-edge step at the same noise. ``voxel_edge_m``: the
    finest voxel edge baked, for a volume sequence (Blender loads a sequence's grids per frame,
    not when it is set up); else it is read off the loaded grids. Without either (a failed load)
    the step stays automatic."""
    step = STEP_VOXEL_EDGES * voxel_edge_m if voxel_edge_m is not None else volume_step_m(volume)
    volume.render.space = "OBJECT"  # the step follows the grids when the object is scaled
    volume.render.step_size = 0.0 if step is None else step


@bpy.app.handlers.persistent
def migrate_volume_step(*_args) -> None:
    """Files from before :func:`set_volume_step`: give their aurora volumes its step on load.

    Their volumes kept Cycles' automatic step (0), several times slower on field-aligned grids
    at the same noise. A still bake's step comes from its grids; a sequence (whose grids Blender
    loads per frame) gets it at its next Bake Animation. A step the user set is kept."""
    for obj in bpy.data.objects:
        if obj.type != "VOLUME" or not obj.aurora.params_json or obj.data.render.step_size != 0.0:
            continue
        if not obj.data.is_sequence:
            set_volume_step(obj.data)


def remove_aurora_object(obj) -> None:
    """Remove an aurora object made by :func:`new_aurora_object`, its volume and its material."""
    volume = obj.data
    materials = [m for m in volume.materials if m is not None and m.get(AURORA_MATERIAL_TAG) and m.users <= 1]
    bpy.data.objects.remove(obj)
    if volume.users == 0:
        bpy.data.volumes.remove(volume)
    for material in materials:
        if material.users == 0:
            bpy.data.materials.remove(material)


def check_grids(volume, vdb_path) -> None:
    """Raise ``RuntimeError`` unless ``volume`` loaded its file with the three emission grids."""
    volume.grids.load()
    names = {grid.name for grid in volume.grids}
    missing = [grid for grid in constants.GRID_NAMES if grid not in names]
    if missing or volume.grids.error_message:
        problem = volume.grids.error_message or f"missing grids {', '.join(missing)}"
        raise RuntimeError(f"cannot load aurora grids from {vdb_path}: {problem}")


def create_aurora_object(context, vdb_path: Path, name: str = "Aurora") -> bpy.types.Object:
    """Volume object loading the baked grids, with the emission material, linked to the scene.

    Raises ``RuntimeError`` (and removes what it created) when Blender cannot load the file or
    one of the three grids is missing.
    """
    obj = new_aurora_object(context, name)
    obj.data.filepath = blend_relative(vdb_path)
    try:
        check_grids(obj.data, vdb_path)
    except RuntimeError:
        remove_aurora_object(obj)
        raise
    set_volume_step(obj.data)
    return obj


ADAPTIVE_THRESHOLD = 0.0025
"""Adaptive sampling's noise threshold, a quarter of Cycles' default 0.01. Cycles' error measure
(``intern/cycles/kernel/film/adaptive_sampling.h``) is a pixel's noise over the square root of its
brightness: Σ|I − A| / (10⁻⁴ + √ΣI) over R, G, B, I the pixel's mean and A the mean of half its
samples, against 5× this threshold (relative, Σ|I − A| / ΣI, only where ΣI > 1). The exposure gain
is in the materials, so I is display-relative: at night every pixel is dark and 0.01 let the tree
silhouettes against the sky stop at 32 samples while they carried most of the picture's grain
(AgX lifts the dark levels); at 0.0025 they take more samples, the converged sky stops early, and
the aurora and the snow take more (bench/landscape.py, the landscape section of
docs/performance.md). The snow lit by the aurora converges with the sky now that its light comes
from the aurora's environment image, which Cycles samples by importance (:mod:`.environment`;
lit by the volume itself, through diffuse rays that happen to cross it, the snow took nearly the
whole cap); what still takes the cap is the treeline, whose distant trees are smaller than a pixel
(each pixel's samples hit or miss them)."""

ADAPTIVE_MIN_SAMPLES = 8
"""Samples every pixel takes before adaptive sampling may stop it. Cycles (4.5 and 5.3 alike:
``intern/cycles/integrator/adaptive_sampling.cpp``, ``scene/integrator.cpp``) tests pixels only
after a 0-based sample index ``i`` with ``i > max(4, min samples)`` and ``i % 16 == 15``, i.e.
after 16, 32, 48, ... samples: any minimum from 4 to 14 gives the first test at 16 samples, while
15 and 16 both put it at 32 (16 was the setting before: the smooth sky above the aurora, whose
camera rays march the curtain's whole height, could stop only at 32). There is no test at 8: the
interval is fixed at 16. A pixel that fails a test also keeps its 3×3 neighbours sampling (the
kernel's two-pass box filter of the convergence flags). 8 is read as "the first test at 16"; left
at 0 (automatic), Cycles picks its own minimum from the threshold (97 at 0.0025)."""

PIXEL_FILTER = "BOX"
PIXEL_FILTER_WIDTH_PX = 1.0
"""Each pixel averages the light over its own square (Cycles' default is a 1.5 px Blackman-Harris).
At night the grain sits where a pixel straddles an edge (tree silhouettes against the lit sky
and snow, the aurora's rays): the wider filter lets every pixel within ¾ px of an edge share its
coverage noise and passes the aurora's ray-march noise to the neighbours, while the 1 px box
keeps each edge's noise in the pixels it crosses (bench/landscape.py at equal settings otherwise).
It is also the aurora layer's pixel (:mod:`.layer` images each pixel's square, so its composite
over the scene pass now meets edges filtered alike). Star disks (1.5 px radius) stay points and
keep their flux (a normalized filter moves light between pixels, not out of the image)."""

RENDER_SAMPLES = 128
"""The most samples a pixel gets (``make render``, the scene builder): a cap, not a count. With
:data:`ADAPTIVE_THRESHOLD` the sky stops at 16 samples and the aurora well before the cap; the cap
is what the treeline's silhouettes take."""


def configure_cycles(scene, *, samples: int = RENDER_SAMPLES, resolution=(960, 540)) -> None:
    """Cycles on the CPU with settings for emission-only volumes.

    Ray marching (``volume_biased``, 5.x) is an order of magnitude faster than null scattering
    on emission-only volumes at equal noise (BRIEF environment facts); each aurora's step follows
    its voxels (:func:`set_volume_step`). No volume bounces: aurora is optically thin.
    """
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = samples
    cycles.use_adaptive_sampling = True
    cycles.adaptive_threshold = ADAPTIVE_THRESHOLD
    cycles.adaptive_min_samples = ADAPTIVE_MIN_SAMPLES
    cycles.pixel_filter_type = PIXEL_FILTER
    cycles.filter_width = PIXEL_FILTER_WIDTH_PX
    if hasattr(cycles, "volume_biased"):
        cycles.volume_biased = True
    cycles.volume_bounces = 0
    # The aurora lights the scene through these limits: a bounce limit stops *further*
    # scattering, so a diffuse ray from the snow (or a mirror ray off the lake, with no glossy
    # bounce allowed) still finds the aurora: in the world's environment image of it
    # (aurora_addon.environment, sampled by importance), or, where no image matches the aurora,
    # in the emission volume itself (tests/blender/test_landscape.py measures both). Deeper paths
    # add almost nothing at night: snow lit by snow lit by the aurora.
    cycles.max_bounces = 2
    cycles.diffuse_bounces = 1
    cycles.glossy_bounces = 0
    cycles.transmission_bounces = 0
    cycles.transparent_max_bounces = 2
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100


def build_night_scene(context, settings=None) -> bpy.types.Object:
    """Polar night scene: the landscape (:mod:`.landscape`: terrain on the curved Earth, forest
    or lake, camera looking north) and the dark night sky.

    ``settings``: an ``AuroraLandscapeProperties`` (default: the scene's ``aurora_landscape``).
    Rebuilding replaces only what an earlier build made. Raises ``ValueError`` for bad settings
    before anything is written. Returns the scene camera.
    """
    from . import landscape, sky

    scene = context.scene
    sky.validate_sky(scene)  # a bad site, time or catalogue raises before anything is built
    settings = settings if settings is not None else scene.aurora_landscape
    camera = landscape.build(
        context,
        settings.landscape,
        settings.camera,
        settings.keep_camera,
        settings.forest(),
        settings.lake_frozen,
        settings.relief_m,
        settings.seed,
    )
    build_world(scene)
    return camera


def build_world(scene) -> bpy.types.World:
    """The night sky: ``sky.build_sky`` where the sky module exists, else a uniform background.

    The uniform sky's radiance is the natural night sky luminance times the camera gain, so sky
    and aurora share one physical exposure.
    """
    try:
        from . import sky
    except ImportError:
        sky = None
    if sky is not None and hasattr(sky, "build_sky"):
        return sky.build_sky(scene)
    world = scene.world or bpy.data.worlds.new("Polar Night")
    scene.world = world
    background = next(node for node in node_tree(world).nodes if node.bl_idname == "ShaderNodeBackground")
    tint = NIGHT_SKY_COLOUR
    luminance = 0.2126 * tint[0] + 0.7152 * tint[1] + 0.0722 * tint[2]
    background.inputs["Color"].default_value = (*(c / luminance for c in tint), 1.0)
    world[SKY_LUMINANCE_KEY] = NIGHT_SKY_LUMINANCE
    background.inputs["Strength"].default_value = NIGHT_SKY_LUMINANCE * exposure_gain(scene)
    return world
