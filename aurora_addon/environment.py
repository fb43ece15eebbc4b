# SPDX-License-Identifier: GPL-3.0-or-later
"""The aurora's light on the scene as an environment image in the world (:mod:`physics.envmap`).

Cycles cannot sample a volume's emission as a light, so snow and trees lit by the aurora volume
are noisy long after the rest of the frame has converged. :func:`refresh` forward-maps the baked
grids (the aurora layer's renderer, :mod:`physics.forward`, with the material's photometry and
extinction) into an upward 180° equisolid fisheye seen from the scene camera, writes it to the
bake cache (``//aurora_cache/environment/``) and adds it to the night sky's world for every ray
but camera rays, where Cycles samples it by importance. The aurora volumes then stay visible to
camera rays only, so nothing is counted twice: camera rays see the volume (sharp, with its
parallax) and the sky; diffuse, glossy and shadow rays see the sky and the image. Glossy rays
take the image as well (the lake's mirror image): a mirror with the volume while light samples
see the image would count a rough surface's aurora twice, and at infinity the image misplaces a
curtain 100 km away by under 0.02 rad as seen from a point of a lake a few km wide. The image is
as fine as the scene's sharpest reflection shows the sky (:func:`image_size`): at the horizon as fine
as the camera's pixel where a lake mirrors the aurora, 256 pixels (0.9°) where every surface is
diffuse and the image only lights the scene.

The image holds scene-linear radiance before the exposure gain, divided in the world by the sky's
zenith luminance (the Background's strength is that luminance times the gain,
:func:`.scene_build.update_exposure`), so the exposure can change without a refresh.

The image stands for one state of the scene, named by :func:`light_key` (the bake files, the
volumes' transforms, the observer, extinction, working space; not its size, which follows the
render's pixel only for the mirror image's sharpness). :func:`sync` switches the
image on only while the key still matches (before every render: :func:`sync_before_render`);
otherwise the world ignores it and the volumes light the scene themselves, as before (correct,
just noisier). So an aurora that moves (keyframed drift, a VDB sequence) is lit by its volume on
every frame, a hidden aurora sheds no light, and a re-bake without a refresh is never shown with
the old light. Refreshed by Bake/Add, Add Star Sky and ``scripts/render.py``.

Files: the image's name carries its key; a file of that name which is not ours (no matching key in
its header) is never overwritten (the next free name is used), and a new image is written to a
temporary file, read back and compared before it is renamed into place.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..physics import constants, envmap, forward, rgb
from . import baking, cache

NODE_PREFIX = "Aurora Environment"
"""Name prefix of every world node this module adds (and removes again)."""

SWITCH_NODE = f"{NODE_PREFIX} On"
"""Value node: 1 while the image matches the scene (:func:`sync`), else 0."""

KEY_PROPERTY = "aurora_environment_key"
"""World custom property: the :func:`light_key` of the image attached to it."""

IMAGE_TAG = "aurora_environment"
"""Custom property on the image datablocks this module loads (value: the file's name)."""

HEADER_KEY = "aurora:environment_key"
"""EXR header attribute of an environment image: its key (what makes a file ours)."""

VISIBILITY_KEY = "aurora_environment_visibility_was"
"""Object custom property: the aurora's ray visibility before :func:`sync` hid it from non-camera rays."""

FOLDER = cache.ENVIRONMENT_FOLDER
"""Sub-folder of the bake cache holding the environment images (with its own manifest: who uses
which image, so *Clear Unused Bakes* removes only images nothing uses)."""

VERSION = 1
"""Part of every key: a change of how the image is made invalidates the old images."""

_RAYS = ("visible_diffuse", "visible_glossy", "visible_transmission", "visible_volume_scatter", "visible_shadow")


def _animated(obj) -> bool:
    while obj is not None:
        data = obj.animation_data
        if data is not None and (data.action is not None or len(data.drivers) > 0):
            return True
        obj = obj.parent
    return False


def observer_m(scene) -> np.ndarray:
    """Where the image is seen from: the scene camera (metres), else the world origin."""
    camera = scene.camera
    return np.array(camera.matrix_world.translation, dtype=np.float64) if camera is not None else np.zeros(3)


def image_size(scene) -> int:
    """Pixels of the image for ``scene``: as fine as its sharpest reflection shows the sky, at
    most the camera's pixel (:func:`physics.envmap.detail_rad`); 256 where every surface is diffuse."""
    from . import sky

    return envmap.size_for(envmap.detail_rad(sky.pixel_angle_rad(scene), reflection_roughnesses(scene)))


_GLOSSY_NODES: dict[str, tuple[str, ...]] = {
    "ShaderNodeBsdfPrincipled": ("Roughness",),
    "ShaderNodeBsdfGlossy": ("Roughness",),
    "ShaderNodeBsdfAnisotropic": ("Roughness",),
    "ShaderNodeBsdfMetallic": ("Roughness",),
    "ShaderNodeBsdfGlass": ("Roughness",),
    "ShaderNodeBsdfRefraction": ("Roughness",),
}
"""Closures that show the world sharply, and their roughness inputs (Principled's coat: below)."""


def _roughness(socket) -> float:
    """An input's roughness: a linked one may be anything, so it counts as a mirror (0)."""
    if socket.is_linked:
        return 0.0
    return min(1.0, max(0.0, float(socket.default_value)))


def _tree_roughnesses(tree, seen: set) -> list[float]:
    if tree is None or tree.as_pointer() in seen:  # (a material's own tree is named like every other's)
        return []
    seen.add(tree.as_pointer())
    found: list[float] = []
    for node in tree.nodes:
        if node.mute:
            continue
        if node.bl_idname == "ShaderNodeGroup":
            found += _tree_roughnesses(node.node_tree, seen)
            continue
        names = _GLOSSY_NODES.get(node.bl_idname, ())
        found += [_roughness(node.inputs[name]) for name in names if name in node.inputs]
        coat = node.inputs.get("Coat Weight") if node.bl_idname == "ShaderNodeBsdfPrincipled" else None
        if coat is not None and (coat.is_linked or coat.default_value > 0.0) and "Coat Roughness" in node.inputs:
            found.append(_roughness(node.inputs["Coat Roughness"]))
    return found


def reflection_roughnesses(scene) -> list[float]:
    """Roughness of every glossy or refractive closure of the materials ``scene`` renders, read from
    its evaluated dependency graph (so instanced objects' materials count, a forest's among them);
    where a material cannot be read that way, of every material in the file (a wider set can only
    make the image finer than needed)."""
    if bpy.context.scene == scene:
        depsgraph = bpy.context.evaluated_depsgraph_get()  # brought up to date
    else:
        depsgraph = scene.view_layers[0].depsgraph
        depsgraph.update()
    materials = [i.original for i in depsgraph.ids if isinstance(i, bpy.types.Material)]
    if not materials:
        materials = [m for m in bpy.data.materials if m.users]
    seen: set = set()
    found: list[float] = []
    for material in materials:
        if bpy.app.version >= (5, 0, 0) or material.use_nodes:
            found += _tree_roughnesses(material.node_tree, seen)
    return found


def light_key(scene) -> str | None:
    """Hash of everything the image depends on, or None where no image can stand for the aurora's
    light: no aurora renders, one has no bake file, or one moves over time (keyframes, drivers or
    a VDB sequence: its volume lights the scene per frame)."""
    from . import layer, sky

    volumes = layer.aurora_volumes(scene)
    if not volumes:
        return None
    parts: list = [VERSION, bpy.app.version[:2]]
    for obj in sorted(volumes, key=lambda o: o.name):
        if obj.data.is_sequence or _animated(obj):
            return None
        path = layer.volume_file(obj)
        if not path.is_file():
            return None
        # A bake's name is the hash of its parameters and the physics (deterministic grids): name
        # and size stand for its content, and still do when the project folder moves.
        matrix = np.array(obj.matrix_world, dtype=np.float64).round(6).tolist()
        parts.append([path.name, path.stat().st_size, matrix])
    parts += [
        observer_m(scene).round(0).tolist(),
        [round(float(k), 9) for k in sky.line_k(scene)],
        _working_space(),
    ]
    return hashlib.sha256(json.dumps(parts).encode()).hexdigest()[:20]


def _working_space() -> str:
    from .scene_build import working_space

    return working_space()


@dataclass
class LightPlan:
    """What the environment image of the scene's aurora needs, read from Blender in the main thread
    (:func:`plan_light`), so that :class:`LightJob` can make it in a worker thread."""

    key: str
    size: int
    path: Path
    ours: bool
    """A file of ours for this key is already at ``path``: nothing to render."""
    observer_m: np.ndarray
    working_space: str
    transmittance: tuple | None
    bakes: list = field(default_factory=list)
    """(bake file, world matrix) of each aurora volume."""


def plan_light(scene) -> LightPlan | None:
    """The :class:`LightPlan` of the scene's aurora as it is now, or None where no image can stand
    for its light (:func:`light_key`) or the world is not the add-on's night sky."""
    from . import layer

    key = light_key(scene)
    world = scene.world
    if key is None or world is None or _background(world) is None:
        return None
    size = image_size(scene)
    path, ours = image_path(scene, key, size)
    bakes = [
        (layer.volume_file(obj), np.array(obj.matrix_world, dtype=np.float64)) for obj in layer.aurora_volumes(scene)
    ]
    return LightPlan(
        key, size, path, ours, observer_m(scene), _working_space(), layer.transmittance_table(scene), bakes
    )


def plan_pixels(plan: LightPlan, workers: int = 1, progress=None, cancel=None) -> np.ndarray:
    """The aurora's radiance before the exposure gain per image pixel, scene-linear RGB (size, size, 3),
    row 0 at the top (north), as :func:`physics.envmap.zenith_camera` sees it. Reads no Blender
    data (runs in a worker thread); ``progress``/``cancel`` as the bake's."""
    from . import layer

    camera = envmap.zenith_camera(plan.size, plan.observer_m)
    colours = np.array([rgb.line_rgb(line / 10.0, plan.working_space) for line in constants.LINES])
    weights = forward.line_weights(colours, constants.LINES, 1.0)
    out = np.zeros((plan.size, plan.size, 3))
    n = max(1, len(plan.bakes))
    for index, (path, world_matrix) in enumerate(plan.bakes):

        def report(fraction, message, index=index):
            if progress is not None:
                progress((index + fraction) / n, message)

        grids, matrix = layer.bake_as_drawn(path, world_matrix)
        rayleigh = forward.render_rayleigh(
            grids,
            camera,
            world_from_grid=matrix,
            transmittance=plan.transmittance,
            centres_below_px=envmap.CENTRES_BELOW_PX,
            workers=workers,
            progress=report,
            cancel=cancel,
        )
        out += forward.layer_rgb(rayleigh, weights)
    return out


def _openimageio():
    """Blender's bundled OpenImageIO (the bpy wheel exposes it on request): EXR headers and exact floats."""
    try:
        import OpenImageIO
    except ImportError:
        bpy.utils.expose_bundled_modules()
        import OpenImageIO
    return OpenImageIO


def _read_exr(path: Path):
    """(pixels (h, w, 3) float32, header key) of an EXR, or (None, None) when it cannot be read."""
    oiio = _openimageio()
    image = oiio.ImageInput.open(str(path))
    if image is None:
        oiio.geterror()  # taken, or OpenImageIO prints it at exit: a file that is not an image is an answer here
        return None, None
    try:
        spec = image.spec()
        key = spec.get_string_attribute(HEADER_KEY, "")
        pixels = image.read_image(0, 0, 0, 3, "float")
    finally:
        image.close()
    if pixels is None:
        return None, key or None
    return np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, 3), key or None


def _file_key(path: Path) -> str | None:
    """The key in an EXR's header (what makes the file ours), or None: read without its pixels."""
    oiio = _openimageio()
    image = oiio.ImageInput.open(str(path))
    if image is None:
        oiio.geterror()
        return None
    try:
        return image.spec().get_string_attribute(HEADER_KEY, "") or None
    finally:
        image.close()


def _write_verified(pixels: np.ndarray, path: Path, key: str) -> None:
    """Write ``pixels`` as a float RGB EXR tagged with ``key``: a temporary file beside ``path``,
    read back and compared, then put at ``path`` only if nothing is there (:func:`_place`)."""
    oiio = _openimageio()
    data = np.ascontiguousarray(pixels, dtype=np.float32)
    height, width, _ = data.shape
    temporary = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    try:
        spec = oiio.ImageSpec(width, height, 3, "float")
        spec.attribute("compression", "zip")
        spec.attribute(HEADER_KEY, key)
        out = oiio.ImageOutput.create(str(temporary))
        if out is None or not out.open(str(temporary), spec):
            raise OSError(f"cannot write {temporary}: {oiio.geterror()}")
        ok = out.write_image(data)
        out.close()
        if not ok:
            raise OSError(f"cannot write {temporary}: {oiio.geterror()}")
        back, back_key = _read_exr(temporary)
        if back is None or back_key != key or not np.array_equal(back, data):
            raise OSError(f"the environment image written to {temporary} does not read back as written")
        _place(temporary, path, key)
    finally:
        if temporary.exists():
            temporary.unlink()


def _place(temporary: Path, path: Path, key: str) -> None:
    """Give the verified ``temporary`` the name ``path`` without ever replacing a file there: the
    name was free when the job was planned, but a file may have arrived since (the job runs for
    seconds). A hard link creates the name only if it is free (atomic, POSIX and NTFS); where the
    file system has no links, the name is checked just before the rename. A file of ours for the
    same key at ``path`` (another job's) is as good as this one; any other is kept, and this
    image is not written (the volumes light the scene; the next refresh takes the next free name)."""
    try:
        os.link(temporary, path)
        return
    except FileExistsError:
        pass
    except OSError:  # no hard links here (FAT, some network shares)
        if not path.exists():
            os.replace(temporary, path)
            return
    if _file_key(path) != key:
        raise OSError(f"{path} appeared while the environment image was made and is not ours: it is kept")


def image_path(scene, key: str, size: int) -> tuple[Path, bool]:
    """Where the image of ``key`` at ``size`` pixels goes in the bake cache, and whether a file of
    ours is already there.

    A file at the name that is not ours (its header has no such key) is kept: the next free name
    ``…-2.exr``, ``…-3.exr`` is taken instead."""

    folder = cache.cache_dir() / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{Path(bpy.data.filepath).stem if bpy.data.filepath else 'untitled'}_aurora_light_{key}_{size}"
    for index in range(1, 100):
        path = folder / (f"{stem}.exr" if index == 1 else f"{stem}-{index}.exr")
        if not path.exists():
            return path, False
        if _file_key(path) == key:
            return path, True
    raise OSError(f"no free name for the environment image in {folder}")


# -- the world -----------------------------------------------------------------------------------


def _background(world):
    """The Background node feeding the world's active output, or None."""
    tree = world.node_tree if world is not None else None
    if tree is None:
        return None
    outputs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputWorld"]
    output = next((n for n in outputs if n.is_active_output), outputs[0] if outputs else None)
    if output is None or not output.inputs["Surface"].links:
        return None
    node = output.inputs["Surface"].links[0].from_node
    return node if node.bl_idname == "ShaderNodeBackground" else None


def detach(world) -> None:
    """Remove the environment image's nodes from ``world``, restoring the Background's colour."""
    if world is None or world.node_tree is None:
        return
    tree = world.node_tree
    background = _background(world)
    add = tree.nodes.get(f"{NODE_PREFIX} Add")
    if add is not None and background is not None:
        source = add.inputs[0].links[0].from_socket if add.inputs[0].links else None
        if source is not None:
            tree.links.new(source, background.inputs["Color"])
        else:
            for link in list(background.inputs["Color"].links):
                tree.links.remove(link)
    for node in [n for n in tree.nodes if n.name.startswith(NODE_PREFIX)]:
        tree.nodes.remove(node)
    if KEY_PROPERTY in world:
        del world[KEY_PROPERTY]


def attach(world, image, key: str) -> bool:
    """Add ``image`` to the night sky ``world`` for every ray but camera rays; False (nothing
    changed) when the world is not one the add-on built (its Background strength must be the
    zenith luminance times the exposure gain: :data:`.scene_build.SKY_LUMINANCE_KEY`)."""
    from . import nodes
    from .scene_build import SKY_LUMINANCE_KEY

    background = _background(world)
    if background is None or not world.get(SKY_LUMINANCE_KEY):
        return False
    detach(world)
    tree = world.node_tree
    before = set(tree.nodes.keys())
    expr = nodes.Expr(tree, x=-1400, y=-700)
    coords = tree.nodes.new("ShaderNodeTexCoord")
    coords.location = (-1700, -700)
    split = tree.nodes.new("ShaderNodeSeparateXYZ")
    split.location = (-1550, -700)
    tree.links.new(coords.outputs["Generated"], split.inputs[0])  # the world ray's direction
    x, y, z = split.outputs[0], split.outputs[1], split.outputs[2]
    root = expr.math("SQRT", expr.math("MAXIMUM", expr.add(z, 1.0), 1e-6))
    uv = tree.nodes.new("ShaderNodeCombineXYZ")
    uv.location = (-900, -700)
    # physics.envmap.direction_uv: u = ½ − ½ x / √(1 + z), v = ½ + ½ y / √(1 + z).
    tree.links.new(expr.sub(0.5, expr.mul(0.5, expr.div(x, root))), uv.inputs[0])
    tree.links.new(expr.add(0.5, expr.mul(0.5, expr.div(y, root))), uv.inputs[1])
    texture = tree.nodes.new("ShaderNodeTexImage")
    texture.location = (-700, -700)
    texture.image = image
    texture.interpolation = "Linear"
    texture.extension = "CLIP"
    tree.links.new(uv.outputs[0], texture.inputs["Vector"])
    path = tree.nodes.new("ShaderNodeLightPath")
    path.location = (-900, -1000)
    switch = expr.value(0.0, SWITCH_NODE)
    # Every ray but camera rays, above the horizon, while the image matches the scene; the
    # Background's strength is zenith × gain, so the image's radiance is divided by the zenith's.
    weight = expr.mul(
        expr.mul(expr.sub(1.0, path.outputs["Is Camera Ray"]), expr.math("GREATER_THAN", z, 0.0)),
        expr.mul(switch, 1.0 / float(world[SKY_LUMINANCE_KEY])),
    )
    add = tree.nodes.new("ShaderNodeVectorMath")
    add.operation = "ADD"
    add.location = (200, -300)
    colour = background.inputs["Color"]
    if colour.links:
        tree.links.new(colour.links[0].from_socket, add.inputs[0])
    else:
        add.inputs[0].default_value = tuple(colour.default_value)[:3]
    tree.links.new(expr.scale(texture.outputs["Color"], weight), add.inputs[1])
    tree.links.new(add.outputs[0], colour)
    for name in set(tree.nodes.keys()) - before:
        node = tree.nodes[name]
        if name != SWITCH_NODE:
            node.name = f"{NODE_PREFIX} Add" if node == add else f"{NODE_PREFIX} {name}"
    world[KEY_PROPERTY] = key
    # The image is the world's brightest, most uneven part: Cycles samples the world by importance
    # from a map of it (its equirectangular map: 0.35° per pixel at 1024).
    world.cycles.sampling_method = "MANUAL"
    world.cycles.sample_map_resolution = MAP_RESOLUTION
    return True


MAP_RESOLUTION = 1024
"""Width of Cycles' importance map of the world (equirectangular, 1024 × 512: 0.35° per pixel),
which it evaluates the world's nodes at once per render; the aurora's narrowest bright features
are wider than that from the ground, and MIS keeps the estimate unbiased whatever the map."""


def _set_switch(world, on: bool) -> None:
    node = world.node_tree.nodes.get(SWITCH_NODE) if world is not None and world.node_tree else None
    if node is not None:
        node.outputs[0].default_value = 1.0 if on else 0.0


def _set_volume_rays(scene, hidden: bool) -> None:
    """Hide every aurora from non-camera rays (keeping what it had), or give it back what it had."""
    from . import baking

    for obj in baking.aurora_objects(scene):
        if hidden:
            if VISIBILITY_KEY not in obj:
                obj[VISIBILITY_KEY] = {name: bool(getattr(obj, name)) for name in _RAYS}
            for name in _RAYS:
                if getattr(obj, name):
                    setattr(obj, name, False)
        elif VISIBILITY_KEY in obj:
            saved = obj[VISIBILITY_KEY]
            for name in _RAYS:
                setattr(obj, name, bool(saved.get(name, True)))
            del obj[VISIBILITY_KEY]


def is_current(scene) -> bool:
    """Whether the world's environment image stands for the scene's aurora as it is now."""
    world = scene.world
    if world is None or world.get(KEY_PROPERTY) is None or world.node_tree is None:
        return False
    if world.node_tree.nodes.get(SWITCH_NODE) is None:
        return False
    key = light_key(scene)
    return key is not None and key == world[KEY_PROPERTY] and _image_is_ours(world, key)


def _attached_image(world):
    """The image datablock of the world's environment-image node (:func:`attach`), or None."""
    node = next(
        (n for n in world.node_tree.nodes if n.name.startswith(NODE_PREFIX) and n.bl_idname == "ShaderNodeTexImage"),
        None,
    )
    return node.image if node is not None else None


def _image_is_ours(world, key: str) -> bool:
    """Whether the world's environment image is ours for ``key``: packed into the .blend (the data
    attached), or a file whose header carries the key (a file replaced on disk since is not)."""
    image = _attached_image(world)
    if image is None:
        return False
    if image.packed_file is not None:
        return True
    return _file_key(Path(bpy.path.abspath(image.filepath))) == key


def sync(scene) -> bool:
    """Light the scene with the environment image where it matches the scene, else with the volumes
    (:func:`is_current`). Returns whether the image is on."""
    on = is_current(scene)
    _set_switch(scene.world, on)
    _set_volume_rays(scene, on)
    return on


class LightJob(baking.WorkerJob):
    """The environment image of a :class:`LightPlan` made and written in a worker thread (the bake's
    job lifecycle, :class:`~.baking.WorkerJob`: progress, cancel); :func:`apply_light` then puts
    it in the world in the main thread. Reads no Blender data. Cancelled, it writes nothing (a
    partial image never reaches the file)."""

    thread_name = "aurora-environment"

    def __init__(self, plan: LightPlan, workers: int):
        super().__init__()
        self.plan, self.workers = plan, workers
        self.progress, self.message = 0.0, "queued"

    def _report(self, fraction: float, message: str) -> None:
        self.progress, self.message = fraction, message

    def _cancelled_error(self) -> type[BaseException]:
        return forward.LayerCancelled

    def _work(self) -> dict:
        plan = self.plan
        if not plan.ours:
            start = time.perf_counter()
            pixels = plan_pixels(plan, self.workers, progress=self._report, cancel=self._cancel.is_set)
            if self._cancel.is_set():
                raise forward.LayerCancelled()
            _write_verified(pixels, plan.path, plan.key)
            print(
                f"aurora: environment light {plan.size}x{plan.size} px in {time.perf_counter() - start:.1f} s: "
                f"{plan.path.name}",
                flush=True,
            )
        self.progress, self.message = 1.0, "done"
        return {"path": str(plan.path)}


def apply_light(scene, plan: LightPlan) -> Path | None:
    """Put the (written) image of ``plan`` in the scene's world and light the scene with it; returns
    its file, or None (the volumes light the scene) when the world no longer takes it or the scene
    changed meanwhile (the key no longer matches)."""
    world = scene.world
    if world is None or light_key(scene) != plan.key or not plan.path.is_file() or _file_key(plan.path) != plan.key:
        sync(scene)  # (a file that is not ours at the name is never shown as the aurora's light)
        return None
    path = plan.path
    image = next((i for i in bpy.data.images if i.get(IMAGE_TAG) == path.name), None)
    if image is None:
        image = bpy.data.images.load(str(path))
        image[IMAGE_TAG] = path.name
        from .scene_build import blend_relative

        image.filepath = blend_relative(path)  # beside a saved .blend: moves with the project
    try:
        image.colorspace_settings.name = plan.working_space
    except TypeError:  # a working space without a colour space of that name: keep the EXR's linear
        pass
    if not attach(world, image, plan.key):
        sync(scene)
        return None
    try:
        cache.record_use(path, bpy.data.filepath, size=path.stat().st_size)
    except OSError:  # a read-only cache folder: unrecorded, the image is kept as of unknown owner
        pass
    for old in [i for i in bpy.data.images if i.get(IMAGE_TAG) and i.users == 0]:
        bpy.data.images.remove(old)
    sync(scene)
    return path


def refresh(scene, workers: int | None = None) -> Path | None:
    """Make (or reuse) the environment image for the scene's aurora as it is now, put it in the
    world and light the scene with it; returns its file. None where no image can stand for the
    aurora's light (:func:`light_key`) or the world is not the add-on's night sky: the volumes
    light the scene themselves. In the calling thread (the N-panel's bake runs :class:`LightJob`
    in a worker thread instead, with progress and Esc)."""
    from . import layer

    plan = plan_light(scene)
    if plan is None:
        sync(scene)
        return None
    job = LightJob(plan, layer.default_workers() if workers is None else workers)
    job.run()
    if job.error is not None:
        raise OSError(job.error)
    return apply_light(scene, plan)


def light_status(scene) -> tuple[str, str] | None:
    """(text, icon) saying where the aurora's light on the scene comes from, for the N-panel; None
    where no aurora renders. An image out of date (the aurora moved or was re-baked since) is a
    warning: the render is still right, only noisier, until Bake refreshes it."""
    if not layer_volumes(scene):
        return None
    world = scene.world
    if is_current(scene):
        image = _attached_image(world)
        size = f" {image.size[0]} px" if image is not None and image.size[0] else ""
        return f"Aurora light: environment image{size}", "LIGHT_SUN"
    if light_key(scene) is None:
        return "Aurora light: from the volumes (an aurora moves over time or is not baked)", "INFO"
    if world is None or _background(world) is None or not world.get(_sky_luminance_key()):
        return "Aurora light: from the volumes (Add Star Sky for a low-noise environment light)", "INFO"
    if world.get(KEY_PROPERTY) is not None:
        return "Aurora light: environment image out of date, volumes light the scene (Bake refreshes it)", "ERROR"
    return "Aurora light: from the volumes (Bake makes the environment image)", "INFO"


def _sky_luminance_key() -> str:
    from .scene_build import SKY_LUMINANCE_KEY

    return SKY_LUMINANCE_KEY


def layer_volumes(scene) -> list:
    from . import layer

    return layer.aurora_volumes(scene)


_told: set[str] = set()


@bpy.app.handlers.persistent
def sync_before_render(scene, *_args) -> None:
    """``render_pre``: the image lights the scene only while it matches it (:func:`sync`); says once
    per session and cause when the volumes light it instead."""
    if scene is None:
        return
    if scene.world is None or scene.world.get(KEY_PROPERTY) is None:
        _set_volume_rays(scene, False)
        return
    if sync(scene) or not layer_volumes(scene):
        return
    if light_key(scene) is None:
        message = "an aurora moves over time (keyframes, drivers or a VDB sequence) or has no bake file"
    else:
        message = "the environment image is out of date (an aurora moved or was re-baked; Bake refreshes it)"
    if message not in _told:
        _told.add(message)
        print(f"aurora: {message}: the aurora volumes light the scene themselves", flush=True)


def refresh_reporting(scene) -> str | None:
    """:func:`refresh` for an operator: a warning to report when the image could not be made (the
    volumes then light the scene themselves), else None."""
    try:
        refresh(scene)
    except (OSError, ValueError, RuntimeError, ImportError) as error:
        sync(scene)
        return f"the aurora's light on the scene comes from its volume (no environment image: {error})"
    return None
