# SPDX-License-Identifier: GPL-3.0-or-later
"""The aurora layer in Blender: the scene camera, the layer image, ray visibility and the compositor.

The layer (:mod:`physics.forward`, the seed's forward mapping, §4.1) images the baked grids for the
scene camera without noise; Cycles renders everything else. The composite (seed §5: background,
aurora, foreground mask) is, per pixel,

    out = Combined + Environment + Uncovered · Layer

with Cycles rendering the scene with a transparent film and the aurora invisible to camera rays
(it still lights the snow and the trees through diffuse rays): ``Combined`` is then everything
the camera sees on surfaces (premultiplied), ``Environment`` the sky that camera rays see between
them, and ``Uncovered`` the share of the pixel not covered by a surface **nearer than the sky**
(:func:`sky_threshold_m`). The aurora is emission only and lies in front of the sky, so the Moon's
disk and the star disks add under it; only the foreground (terrain, trees) holds it out. The
film's alpha cannot tell the two apart (the Moon is opaque, and overlapping star disks end a camera
path at the transparent-bounce limit, which Cycles counts as opaque), so ``Uncovered`` is Cycles'
Mist pass with the mist set to a step at that distance: a surface nearer than the threshold
covers its share of the pixel, one beyond it covers nothing. This is a normal node tree in the
scene's compositor, its nodes named ``Aurora Layer …``: Blender 4.5 ``scene.node_tree``; 5.0–5.2
the compositor node group ``scene.compositing_node_group``; 5.3 and later, where the compositor is
a stack of effects (``scene.compositor_effects``, each a node group fed the one before's image),
an effect of its own, first in the stack, so that the artist's effects (glare, grading) act on the
composited picture as they would on a Cycles render of the aurora, and their node groups are never
edited.

The scene's side can come from a Render Layers node (rendered with every frame) or from a saved
multilayer EXR of it (``scene pass``), so that a sequence in which only the aurora changes renders
Cycles once: a compositor without a Render Layers node does not render the scene at all.

Units: the layer is linear working-space RGB on the same scale as the Cycles aurora material
(line colour × radiometric factor × exposure gain, :func:`physics.forward.line_weights`), with the
scene's atmospheric extinction where the sky module provides it.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import bpy
import numpy as np

from ..physics import constants, forward, rgb, vdb
from . import baking, cache, scene_build

NODE_PREFIX = "Aurora Layer"
"""Name prefix of every compositor node this module makes (and removes again)."""

TREE_NAME = "Aurora Layer Composite"
"""Name of the compositor node group made on Blender 5.x when the scene has none."""

LAYER_FOLDER = "layer"
"""Sub-folder of the bake cache holding the layer images (``//aurora_cache/layer``)."""

_FILM_KEY = "aurora_layer_film_transparent_was"
"""Scene custom property: the film transparency before the layer set it (restored when off)."""

_MIST_KEY = "aurora_layer_mist_was"
"""World custom property: the world's mist start, depth and falloff before the layer set them."""

SKY_THRESHOLD_FRACTION: float = 0.5
"""Surfaces farther than this fraction of the sky's distance (:func:`aurora_addon.sky.sky_distance`,
where the star and Moon disks stand) count as sky in the composite: far beyond any terrain that
can cover the aurora (the horizon from a 9 km summit is 340 km away), well short of the sky."""

_V5 = bpy.app.version >= (5, 0, 0)

_EFFECTS = "compositor_effects" in bpy.types.Scene.bl_rna.properties
"""Blender 5.3+: the compositor is a stack of effects; ``Scene.compositing_node_group`` (the active
effect's group) is deprecated there, to be removed in 6.0."""

EFFECT_NAME = NODE_PREFIX
"""Name of the compositor effect the layer adds on Blender 5.3+ (first in the scene's stack)."""


class LayerUnsupported(ValueError):
    """The scene's camera is one the layer cannot image; render the aurora with Cycles."""


# -- the camera ---------------------------------------------------------------------------------


def render_size(scene) -> tuple[int, int]:
    """Output size in pixels (resolution × percentage)."""
    r = scene.render
    scale = r.resolution_percentage / 100.0
    return max(1, int(r.resolution_x * scale)), max(1, int(r.resolution_y * scale))


def layer_camera(scene) -> forward.LayerCamera:
    """The scene camera as a :class:`physics.forward.LayerCamera`.

    Raises
    ------
    LayerUnsupported
        No camera; an orthographic camera, a panoramic one other than the equisolid fisheye,
        lens shift, or non-square pixels (the message names the setting and what is valid).
    """
    obj = scene.camera
    if obj is None or obj.type != "CAMERA":
        raise LayerUnsupported("the scene has no camera; the aurora layer images the scene camera")
    data = obj.data
    name = f"camera '{obj.name}'"
    if data.type == "ORTHO":
        raise LayerUnsupported(
            f"{name} is orthographic; the aurora layer images perspective cameras and the "
            "equisolid fisheye (type PERSP, or PANO with panorama type FISHEYE_EQUISOLID)"
        )
    if data.type == "PANO" and data.panorama_type != "FISHEYE_EQUISOLID":
        raise LayerUnsupported(
            f"{name} has panorama type {data.panorama_type}; of the panoramic cameras the "
            "aurora layer images FISHEYE_EQUISOLID only"
        )
    if data.type not in ("PERSP", "PANO"):
        raise LayerUnsupported(f"{name} has type {data.type}; valid: PERSP, or PANO FISHEYE_EQUISOLID")
    if abs(data.shift_x) > 1e-9 or abs(data.shift_y) > 1e-9:
        raise LayerUnsupported(
            f"{name} has a lens shift ({data.shift_x:g}, {data.shift_y:g}); the aurora layer needs shift 0, 0"
        )
    if abs(scene.render.pixel_aspect_x - scene.render.pixel_aspect_y) > 1e-9:
        raise LayerUnsupported("the render's pixel aspect is not 1:1; the aurora layer needs square pixels")
    width, height = render_size(scene)
    # Blender's sensor fit (Cycles' blender_camera_sensor_size for both camera kinds).
    fit = data.sensor_fit
    horizontal = fit == "HORIZONTAL" or (fit == "AUTO" and width >= height)
    size = data.sensor_height if fit == "VERTICAL" else data.sensor_width
    across_width = size if horizontal else size * width / height
    matrix = np.array(obj.matrix_world, dtype=np.float64)
    rotation = matrix[:3, :3] / np.linalg.norm(matrix[:3, :3], axis=0)
    projection = "PERSPECTIVE" if data.type == "PERSP" else "FISHEYE_EQUISOLID"
    return forward.LayerCamera(
        width,
        height,
        tuple(matrix[:3, 3]),
        tuple(-rotation[:, 2]),
        tuple(rotation[:, 1]),
        projection,
        sensor_width_mm=across_width,
        lens_mm=data.lens,
        fisheye_lens_mm=data.fisheye_lens,
        fisheye_fov_rad=data.fisheye_fov,
    )


# -- the layer image ----------------------------------------------------------------------------


def aurora_volumes(scene) -> list:
    """Aurora objects that render (not hidden for rendering)."""
    return [obj for obj in baking.aurora_objects(scene) if not obj.hide_render]


def volume_file(obj) -> Path:
    """The .vdb the aurora object shows at the current frame (a sequence's frame file included)."""
    volume = obj.data
    frame_path = getattr(volume.grids, "frame_filepath", "") or volume.filepath
    return Path(bpy.path.abspath(frame_path, library=volume.library))


def line_weights(scene) -> np.ndarray:
    """(line, RGB) weights of the aurora material for the scene's working space and exposure."""
    space = scene_build.working_space()
    colours = [rgb.line_rgb(line / 10.0, space) for line in constants.LINES]
    return forward.line_weights(np.array(colours), constants.LINES, scene_build.exposure_gain(scene))


def transmittance_table(scene):
    """(elevation °, T per line) of the scene's atmospheric extinction, or ``None`` without one.

    The sky module (``scene.aurora_sky``) gives each line's k in magnitudes per airmass; the table
    samples :func:`physics.extinction.transmittance` every 0.25° from the horizon to the zenith
    (points below the horizon take the horizon's value).
    """
    try:
        from ..physics import extinction
        from . import sky
    except ImportError:
        return None
    k = np.asarray(sky.line_k(scene), dtype=np.float64)
    if not np.any(k > 0):
        return None
    elevation = np.linspace(0.0, 90.0, 361)
    table = np.stack([np.clip(extinction.transmittance(elevation, k_mag=float(ki)), 0.0, 1.0) for ki in k], -1)
    return elevation, table


CYCLES_HALF_VOXEL_OFFSET: bool = bpy.app.version < (5, 0, 0)
"""Blender 4.5's Cycles draws a .vdb half a voxel (+Δ/2) off the voxel-centre convention that the
files, OpenVDB and 5.x Cycles follow (measured: a lone voxel's image moves by Δ/2,
tests/blender/test_layer.py): on 4.5 the layer moves the grids the same way, so it lies where
Cycles draws them, for the composite's sake."""


def layer_subdivision(scene) -> int | None:
    """The subdivision (:func:`physics.forward.render_rayleigh`) of the scene's Layer Quality: Final
    the layer's own rule (None: :data:`physics.forward.FOOTPRINT_SUBDIVISION` where a voxel images
    a pixel or more), Draft the voxel centres (1)."""
    return 1 if getattr(scene.aurora, "layer_quality", "FINAL") == "DRAFT" else None


class LayerInputs:
    """Everything the layer needs, read from Blender on the main thread (plain values only)."""

    def __init__(self, scene):
        # Object matrices are only current after a depsgraph update (a script may just have moved them).
        view_layer = bpy.context.view_layer
        if view_layer is not None and view_layer in scene.view_layers.values():
            view_layer.update()
        self.camera = layer_camera(scene)
        self.weights = line_weights(scene)
        self.subdivision = layer_subdivision(scene)
        self.transmittance = transmittance_table(scene)
        self.volumes = []
        objects = aurora_volumes(scene)
        for obj in objects:
            path = volume_file(obj)
            if not path.is_file():
                raise FileNotFoundError(f"aurora '{obj.name}' has no baked grids at {path}; bake it first")
            self.volumes.append((obj.name, path, np.array(obj.matrix_world, dtype=np.float64)))
        self.shutter_matrices = _shutter_matrices(scene, objects)
        self.instant_counts: list[int] = []  # per aurora, the shutter instants render_rgb averaged


def motion_step_count(obj) -> int:
    """Object transforms Cycles samples across the shutter for its motion blur: 2^steps + 1, with
    ``steps`` the object's Cycles *Motion Steps* (``object_motion_steps`` in Cycles' Blender sync:
    one at the middle, and the same instants for objects with more or fewer steps)."""
    settings = getattr(obj, "cycles", None)
    steps = max(1, int(getattr(settings, "motion_steps", 1)))
    return (2 << (steps - 1)) + 1


def _shutter_matrices(scene, objects) -> list[list[np.ndarray]]:
    """Per aurora, its world matrices at Cycles' motion steps across the shutter
    (:func:`motion_step_count`, evenly spaced from its opening to its closing; the layer
    interpolates between them as Cycles does, :func:`physics.forward.interpolate_motion`), or just
    the frame's when motion blur is off (for the scene or the object) or the object does not move
    during the exposure."""
    frame_matrices = [[np.array(obj.matrix_world, dtype=np.float64)] for obj in objects]
    render = scene.render
    if not render.use_motion_blur or not objects or render.motion_blur_shutter <= 0.0:
        return frame_matrices
    shutter = float(render.motion_blur_shutter)
    # The shutter opens at the frame (START), closes at it (END) or is centred on it (Cycles' sync).
    start = {"START": 0.0, "END": -shutter}.get(render.motion_blur_position, -0.5 * shutter)
    frame = scene.frame_current
    counts = [motion_step_count(obj) for obj in objects]
    samples: list[list[np.ndarray]] = [[] for _ in objects]
    try:
        for t in sorted({k / (n - 1) for n in counts for k in range(n)}):
            time = frame + start + shutter * t
            scene.frame_set(math.floor(time), subframe=time - math.floor(time))
            for index, (obj, n) in enumerate(zip(objects, counts)):
                if abs(t * (n - 1) - round(t * (n - 1))) < 1e-9:
                    samples[index].append(np.array(obj.matrix_world, dtype=np.float64))
    finally:
        scene.frame_set(frame)
    blurred = [getattr(getattr(obj, "cycles", None), "use_motion_blur", True) for obj in objects]
    return [
        s if blur and not all(np.array_equal(m, s[0]) for m in s) else f
        for s, f, blur in zip(samples, frame_matrices, blurred)
    ]


def render_rgb(inputs: LayerInputs, *, workers: int = 1, progress=None, cancel=None) -> np.ndarray:
    """The layer as linear working-space RGB, shape (height, width, 3), row 0 at the top.

    Touches no Blender data (runs in a worker thread); ``progress``/``cancel`` as the bake's.
    """
    cam = inputs.camera
    out = np.zeros((cam.height, cam.width, 3))
    n = max(1, len(inputs.volumes))
    inputs.instant_counts = []
    for index, (name, path, _) in enumerate(inputs.volumes):
        matrices = inputs.shutter_matrices[index]

        def report(fraction, message, index=index, name=name, sample=0, count=1):
            if progress is not None:
                progress((index + (sample + fraction) / count) / n, f"{name}: {message}")

        grids = _read(path)
        # As many shutter instants as the image motion needs: one when no lit voxel moves ¼ px.
        instants = forward.shutter_instants(grids, cam, matrices)
        inputs.instant_counts.append(len(instants))
        count = len(instants)
        for sample, matrix in enumerate(instants):
            if CYCLES_HALF_VOXEL_OFFSET:
                matrix = matrix @ _translation(_half_voxel(grids))
            rayleigh = forward.render_rayleigh(
                grids,
                cam,
                world_from_grid=matrix,
                transmittance=inputs.transmittance,
                subdivision=inputs.subdivision,
                workers=workers,
                progress=lambda f, m, sample=sample, count=count: report(f, m, sample=sample, count=count),
                cancel=cancel,
            )
            out += forward.layer_rgb(rayleigh, inputs.weights) / count  # the shutter's mean image
    return out


class LayerJob(baking.WorkerJob):
    """One frame's layer in a worker thread (the bake's job lifecycle, :class:`~.baking.WorkerJob`),
    on the bake's worker processes. Reads no Blender data.

    Besides :class:`~.baking.WorkerJob`'s attributes: ``progress`` (0..1), ``message`` and
    ``pixels`` (the RGB image when finished).
    """

    thread_name = "aurora-layer"

    def __init__(self, inputs: LayerInputs, frame: int, workers: int):
        super().__init__()
        self.inputs, self.frame, self.workers = inputs, frame, workers
        self.progress, self.message = 0.0, "queued"
        self.pixels: np.ndarray | None = None

    def _report(self, fraction: float, message: str) -> None:
        self.progress, self.message = fraction, message

    def _cancelled_error(self) -> type[BaseException]:
        return forward.LayerCancelled

    def _work(self) -> dict:
        self.pixels = render_rgb(self.inputs, workers=self.workers, progress=self._report, cancel=self._cancel.is_set)
        return {"frame": self.frame}


def _read(path):
    """A bake file as the layer splats it: :func:`physics.vdb.read_lit`'s voxel list with its frame,
    ``(voxel edge, centres, VER, frame or None)`` (the list is all the splat needs: building sparse
    blocks from it, only to list them again, took seconds at Final)."""
    return vdb.read_lit(path, framed=True)


def _half_voxel(grids) -> np.ndarray:
    """Blender 4.5's half-voxel offset in world metres: half an index step on every axis (along the
    frame's axes for field-aligned grids)."""
    voxel, frame = grids[0], grids[3]
    return np.full(3, 0.5 * voxel) if frame is None else (frame @ np.full(3, 0.5)) * voxel


def _translation(offset_m) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = offset_m
    return matrix


def bake_as_drawn(path, matrix) -> tuple:
    """A bake file as the layer splats it and the world matrix that puts it where Cycles draws
    it (Blender 4.5's half-voxel offset included): ``(grids, world_from_grid)`` for
    :func:`physics.forward.render_rayleigh` (the environment light, :mod:`.environment`, uses it)."""
    grids = _read(path)
    matrix = np.asarray(matrix, dtype=np.float64)
    if CYCLES_HALF_VOXEL_OFFSET:
        matrix = matrix @ _translation(_half_voxel(grids))
    return grids, matrix


def default_workers() -> int:
    """Worker processes for the layer: every core but one for Blender's interface, every core in a
    background render (``blender -b``, bpy as a module: no interface to keep one for); 1 to 8."""
    return max(1, min(8, (os.cpu_count() or 2) - (0 if bpy.app.background else 1)))


def layer_path(scene, frame: int) -> Path:
    """Where the layer image of ``frame`` goes: ``<cache>/layer/<blend stem>_layer_<frame>.exr``."""
    folder = cache.cache_dir() / LAYER_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    stem = Path(bpy.data.filepath).stem if bpy.data.filepath else "untitled"
    return folder / f"{stem}_layer_{frame:04d}.exr"


def _oiio():
    """Blender's bundled OpenImageIO module (the bpy wheel exposes it on request)."""
    try:
        import OpenImageIO
    except ImportError:
        if not hasattr(bpy.utils, "expose_bundled_modules"):
            raise
        bpy.utils.expose_bundled_modules()
        import OpenImageIO
    return OpenImageIO


SHUTTER_INSTANTS_ATTRIBUTE = "aurora:shutter_instants"
"""EXR header attribute of a layer frame: the shutter instants averaged per aurora (comma-separated)."""


def write_exr(pixels: np.ndarray, path: Path, attributes: dict[str, str] | None = None) -> Path:
    """Write linear RGB (height, width, 3), row 0 at the top, as a 32-bit float RGBA EXR, atomically,
    with optional string ``attributes`` in its header.

    Written with OpenImageIO (bundled with Blender) so the floats go to the file as they are
    (``Image.save`` would bake a view transform into a generated image).
    """
    oiio = _oiio()
    height, width, _ = pixels.shape
    rgba = np.concatenate([pixels, np.ones((height, width, 1))], axis=-1).astype(np.float32)
    path = Path(path)
    temporary = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    try:
        spec = oiio.ImageSpec(width, height, 4, "float")
        spec.attribute("compression", "zip")
        for name, value in (attributes or {}).items():
            spec.attribute(name, str(value))
        out = oiio.ImageOutput.create(str(temporary))
        if out is None or not out.open(str(temporary), spec):
            raise OSError(f"cannot write {temporary}: {oiio.geterror()}")
        ok = out.write_image(np.ascontiguousarray(rgba))
        out.close()
        if not ok:
            raise OSError(f"cannot write {temporary}: {oiio.geterror()}")
        os.replace(temporary, path)
    finally:
        if temporary.exists():
            temporary.unlink()
    return path


# -- ray visibility and the compositor -----------------------------------------------------------


def sky_threshold_m(scene) -> float:
    """Distance (m) beyond which a surface is sky, which the aurora lies in front of (see the module)."""
    from . import sky

    return SKY_THRESHOLD_FRACTION * sky.sky_distance(scene)


def configure_scene_pass(scene) -> None:
    """Cycles side of the composite: transparent film, Environment and Mist passes, the mist as a
    step at :func:`sky_threshold_m`, the aurora hidden from camera rays."""
    if _FILM_KEY not in scene:
        scene[_FILM_KEY] = bool(scene.render.film_transparent)
    scene.render.film_transparent = True
    for view_layer in scene.view_layers:
        view_layer.use_pass_environment = True
        view_layer.use_pass_mist = True
    if scene.world is None:  # Cycles takes the mist settings from the world
        scene.world = bpy.data.worlds.new("Aurora Layer World")
        scene.world.color = (0.0, 0.0, 0.0)
    world = scene.world
    mist = world.mist_settings
    if _MIST_KEY not in world:
        world[_MIST_KEY] = {"start": mist.start, "depth": mist.depth, "falloff": mist.falloff}
    # mist = clamp((distance - start) / depth): 0 on a foreground surface, 1 on the sky objects;
    # Cycles' Mist pass is 1 - Σ over a pixel's samples of (1 - mist) × the surface's alpha.
    mist.start, mist.depth, mist.falloff = sky_threshold_m(scene), 1.0, "LINEAR"
    for obj in baking.aurora_objects(scene):
        obj.visible_camera = False  # still lights the snow and trees through diffuse rays


def restore_cycles(scene) -> None:
    """Undo :func:`configure_scene_pass` and remove the layer's compositor nodes: Cycles renders the aurora."""
    for obj in baking.aurora_objects(scene):
        obj.visible_camera = True
    if _FILM_KEY in scene:
        scene.render.film_transparent = bool(scene[_FILM_KEY])
        del scene[_FILM_KEY]
    world = scene.world
    if world is not None and _MIST_KEY in world:
        saved = world[_MIST_KEY]
        mist = world.mist_settings
        mist.start, mist.depth, mist.falloff = float(saved["start"]), float(saved["depth"]), str(saved["falloff"])
        del world[_MIST_KEY]
    if _EFFECTS:
        _remove_effect(scene)
        return
    tree = _existing_tree(scene)
    if tree is not None:
        for node in [n for n in tree.nodes if n.name.startswith(NODE_PREFIX)]:
            tree.nodes.remove(node)
        if _V5 and tree.name.startswith(TREE_NAME) and not tree.nodes:
            scene.compositing_node_group = None
            bpy.data.node_groups.remove(tree)
        elif not _V5:
            _relink_render_layers(scene, tree)


def _existing_tree(scene):
    return scene.compositing_node_group if _V5 else scene.node_tree


def _is_own_group(group) -> bool:
    # TREE_NAME, or Blender's ".001" copies of it (a copied scene). Earlier versions made a group of
    # that name on 5.3 too, through the deprecated Scene.compositing_node_group.
    return group is not None and (group.name == TREE_NAME or group.name.startswith(TREE_NAME + "."))


def _own_effects(scene) -> list:
    """5.3+: the compositor effects whose node group this module made."""
    return [e for e in scene.compositor_effects if _is_own_group(e.node_group)]


def _strip_old_nodes(scene) -> None:
    """5.3+: remove ``Aurora Layer …`` nodes an earlier version put into the artist's effect groups."""
    for effect in scene.compositor_effects:
        group = effect.node_group
        if group is not None and not _is_own_group(group):
            for node in [n for n in group.nodes if n.name.startswith(NODE_PREFIX)]:
                group.nodes.remove(node)


def _remove_effect(scene) -> None:
    """5.3+: remove the layer's effect and its node group; the artist's effects stay as they are."""
    _strip_old_nodes(scene)
    for effect in _own_effects(scene):
        group = effect.node_group
        scene.compositor_effects.remove(effect)
        if group.users == 0:
            bpy.data.node_groups.remove(group)


def _effect_tree(scene):
    """5.3+: the node group of the layer's own effect, made (first in the stack) where there is none."""
    effects = scene.compositor_effects
    _strip_old_nodes(scene)
    own = _own_effects(scene)
    for extra in own[1:]:  # one effect is enough: a copied scene may hold the group twice
        effects.remove(extra)
    if own:
        effect = own[0]
    else:
        effect = effects.new(name=EFFECT_NAME)
        tree = bpy.data.node_groups.new(TREE_NAME, "CompositorNodeTree")
        effect.node_group = tree
    tree = effect.node_group
    if not any(item.item_type == "SOCKET" and item.in_out == "OUTPUT" for item in tree.interface.items_tree):
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    effect.enable_for_render = True
    if effects[0] != effect:
        # The effects after it take its picture as their input; it reads the render passes itself.
        with bpy.context.temp_override(scene=scene):
            bpy.ops.scene.move_compositor_effect_to_index(name=effect.name, index=0)
        if effects[0] != effect:
            raise RuntimeError(f"could not move the compositor effect {effect.name!r} to the top of the stack")
    return effect.node_group


def _relink_render_layers(scene, tree) -> None:
    """4.5: give the Composite node back the Render Layers image when the layer's nodes are gone."""
    composite = next((n for n in tree.nodes if n.bl_idname == "CompositorNodeComposite"), None)
    layers = next((n for n in tree.nodes if n.bl_idname == "CompositorNodeRLayers"), None)
    if composite is not None and layers is not None and not composite.inputs[0].is_linked:
        tree.links.new(layers.outputs["Image"], composite.inputs[0])


def _tree(scene):
    """The scene's compositor node tree, created where there is none."""
    if _EFFECTS:
        return _effect_tree(scene)
    if _V5:
        tree = scene.compositing_node_group
        if tree is None:
            tree = bpy.data.node_groups.new(TREE_NAME, "CompositorNodeTree")
            scene.compositing_node_group = tree
        if not any(item.item_type == "SOCKET" and item.in_out == "OUTPUT" for item in tree.interface.items_tree):
            tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
        return tree
    scene.use_nodes = True
    return scene.node_tree


def _socket(sockets, *names):
    for name in names:
        if name in sockets:
            return sockets[name]
    raise RuntimeError(f"no socket {' or '.join(names)} among {[s.name for s in sockets]}")


def _by_id(sockets, identifier: str) -> int:
    """Index of the socket with this identifier (5.x Mix nodes repeat names across data types)."""
    return next(i for i, socket in enumerate(sockets) if socket.identifier == identifier)


class _Nodes:
    """Node creation that reads the same on 4.5 (Compositor* nodes) and 5.x (shared Shader* nodes)."""

    def __init__(self, tree):
        self.tree = tree

    def new(self, kind: str, label: str, x: float, y: float):
        node = self.tree.nodes.new(kind)
        node.name = node.label = f"{NODE_PREFIX} {label}"
        node.location = (x, y)
        return node

    def mix(self, blend: str, label: str, x: float, y: float, a, b):
        """Colour a (blend) b with factor 1; returns the output socket."""
        if _V5:
            node = self.new("ShaderNodeMix", label, x, y)
            node.data_type, node.blend_type = "RGBA", blend
            node.inputs[_by_id(node.inputs, "Factor_Float")].default_value = 1.0
            ins = (node.inputs[_by_id(node.inputs, "A_Color")], node.inputs[_by_id(node.inputs, "B_Color")])
            out = node.outputs[_by_id(node.outputs, "Result_Color")]
        else:
            node = self.new("CompositorNodeMixRGB", label, x, y)
            node.blend_type = blend
            node.inputs[0].default_value = 1.0
            ins, out = (node.inputs[1], node.inputs[2]), node.outputs[0]
        self.tree.links.new(a, ins[0])
        self.tree.links.new(b, ins[1])
        return out

    def opaque(self, label: str, x: float, y: float, image):
        node = self.new("CompositorNodeSetAlpha", label, x, y)
        if _V5:
            node.inputs["Type"].default_value = "Replace Alpha"
        else:
            node.mode = "REPLACE_ALPHA"
        node.inputs["Alpha"].default_value = 1.0
        self.tree.links.new(image, node.inputs["Image"])
        return node.outputs[0]


def load_image(path: Path, *, sequence: bool = False):
    """The image datablock for ``path`` (reloaded: the file may have been rewritten)."""
    path = Path(path)
    image = bpy.data.images.load(str(path), check_existing=True)
    if sequence:
        image.source = "SEQUENCE"
    image.reload()
    try:
        image.colorspace_settings.name = scene_build.working_space()
    except TypeError:  # a config without that name: float EXRs default to scene linear
        pass
    return image


def build_composite(scene, layer_image, scene_pass_image=None):
    """Set up the scene's compositor for the layer; returns the node tree.

    ``layer_image``: the layer's image datablock (an image sequence for animations).
    ``scene_pass_image``: a multilayer EXR of the scene pass to reuse, or ``None`` to take the
    scene from the Render Layers node (Cycles renders it with every frame). Earlier nodes of this
    module are replaced; other nodes stay, and the output is taken over. On Blender 5.3+ the nodes
    live in the layer's own compositor effect, first in the stack, and nothing else is edited.
    """
    configure_scene_pass(scene)
    tree = _tree(scene)
    for node in [n for n in tree.nodes if n.name.startswith(NODE_PREFIX)]:
        tree.nodes.remove(node)
    nodes = _Nodes(tree)
    if scene_pass_image is None:
        source = nodes.new("CompositorNodeRLayers", "Scene (Cycles)", -600, 200)
        source.scene = scene
        source.layer = bpy.context.view_layer.name if bpy.context.view_layer else scene.view_layers[0].name
        combined = _socket(source.outputs, "Image")
    else:
        source = nodes.new("CompositorNodeImage", "Scene Pass (saved)", -600, 200)
        source.image = scene_pass_image
        combined = _socket(source.outputs, "Combined", "Image")
    uncovered = _socket(source.outputs, "Mist")
    environment = _socket(source.outputs, "Environment", "Env")
    layer = nodes.new("CompositorNodeImage", "Image", -600, -200)
    layer.image = layer_image
    if layer_image.source == "SEQUENCE":
        # Files are numbered by scene frame: file n is frame n.
        layer.frame_start, layer.frame_offset = 1, 0
        layer.frame_duration = max(1, scene.frame_end)
    masked = nodes.mix("MULTIPLY", "Behind Foreground", -150, -200, layer.outputs["Image"], uncovered)
    sky = nodes.mix("ADD", "Scene + Sky", -150, 150, combined, environment)
    total = nodes.mix("ADD", "Scene + Aurora", 100, 0, sky, masked)
    result = nodes.opaque("Opaque", 300, 0, total)
    if _V5:
        output = next((n for n in tree.nodes if n.bl_idname == "NodeGroupOutput"), None) or nodes.new(
            "NodeGroupOutput", "Output", 500, 0
        )
        tree.links.new(result, output.inputs[0])
    else:
        output = next((n for n in tree.nodes if n.bl_idname == "CompositorNodeComposite"), None) or nodes.new(
            "CompositorNodeComposite", "Output", 500, 0
        )
        output.use_alpha = False
        tree.links.new(result, output.inputs[0])
    scene.render.use_compositing = True
    return tree


def render_scene_pass(scene, path: Path) -> Path:
    """Render the Cycles side once (aurora hidden from camera rays) into a multilayer EXR at ``path``."""
    configure_scene_pass(scene)
    settings = scene.render.image_settings
    saved = (
        scene.render.filepath,
        scene.render.use_compositing,
        settings.file_format,
        getattr(settings, "media_type", None),
        settings.color_depth,
    )
    try:
        if _V5:
            settings.media_type = "MULTI_LAYER_IMAGE"
        else:
            settings.file_format = "OPEN_EXR_MULTILAYER"
        settings.color_depth = "32"
        scene.render.use_compositing = False
        scene.render.filepath = str(path)
        bpy.ops.render.render(write_still=True)
    finally:
        scene.render.filepath, scene.render.use_compositing = saved[0], saved[1]
        if _V5:
            settings.media_type = saved[3]
        settings.file_format = saved[2]
        settings.color_depth = saved[4]
    return Path(path)


def scene_is_static(scene) -> bool:
    """True when nothing but the aurora can change between frames: then one scene pass serves all.

    Animated camera, objects other than the auroras, world or scene settings, drivers, or a
    non-aurora volume sequence all count as change.
    """
    auroras = {obj.name for obj in baking.aurora_objects(scene)}
    for obj in scene.objects:
        if obj.name in auroras:
            continue
        for idblock in (obj, obj.data):
            anim = getattr(idblock, "animation_data", None) if idblock is not None else None
            if anim is not None and (anim.action is not None or len(anim.drivers) or len(anim.nla_tracks)):
                return False
        if obj.type == "VOLUME" and obj.data.is_sequence:
            return False
    for idblock in (scene.world, scene):
        anim = getattr(idblock, "animation_data", None) if idblock is not None else None
        if anim is not None and (anim.action is not None or len(anim.drivers) or len(anim.nla_tracks)):
            return False
    return True


def workers_for(scene) -> int:
    """The scene's Layer Workers setting (0: :func:`default_workers`)."""
    chosen = int(getattr(scene.aurora, "layer_workers", 0))
    return chosen if chosen > 0 else default_workers()


def frame_layer(scene, frame: int, *, workers: int | None = None, progress=None, cancel=None) -> Path:
    """Compute and write the layer image of ``frame`` (the scene is set to that frame)."""
    if scene.frame_current != frame:
        scene.frame_set(frame)
    inputs = LayerInputs(scene)
    pixels = render_rgb(inputs, workers=workers or workers_for(scene), progress=progress, cancel=cancel)
    instants = ",".join(str(n) for n in inputs.instant_counts)
    return write_exr(pixels, layer_path(scene, frame), {SHUTTER_INSTANTS_ATTRIBUTE: instants})


def use_layer(scene, frames) -> None:
    """Composite the layer images of ``frames`` (already written) over the Cycles scene."""
    first = min(frames)
    image = load_image(layer_path(scene, first), sequence=True)
    build_composite(scene, image)
    scene.aurora.use_aurora_layer = True


__all__ = [
    "LayerInputs",
    "LayerJob",
    "LayerUnsupported",
    "build_composite",
    "configure_scene_pass",
    "frame_layer",
    "layer_camera",
    "layer_path",
    "layer_subdivision",
    "render_rgb",
    "render_scene_pass",
    "restore_cycles",
    "scene_is_static",
    "transmittance_table",
    "use_layer",
    "workers_for",
    "write_exr",
]
