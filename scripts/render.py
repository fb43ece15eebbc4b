# SPDX-License-Identifier: GPL-3.0-or-later
"""Headless aurora render: bake a preset, build the polar night scene, render with Cycles.

Runs both ways, with the same arguments:

    blender -b --factory-startup -P scripts/render.py -- --preset folded_curtain --output out/aurora.png
    .venv/bin/python scripts/render.py --preset folded_curtain --output out/aurora.png

Writes the image and a .blend beside it (its bake cache in ``aurora_cache/`` next to the .blend).
The image format follows the ``--output`` suffix (.png, .jpg, .exr, .tif); another suffix, a folder
or a place that cannot be written is refused before anything runs. **A user's .blend is never
overwritten**: ``NAME.blend`` is replaced only when it is this script's own earlier output, unchanged
since (its SHA-256 is recorded in ``aurora_cache/render_outputs.json``); any other existing
``NAME.blend`` (or a lone ``.blend1`` backup) makes the script save the first free ``NAME-2.blend``,
``NAME-3.blend``, ... instead, and say so; the printed ``blend:`` line is the file written.
With ``--frames A-B`` the auroras are animated first: drift becomes location keyframes (Cycles
motion blur with the time model's shutter), and auroras that change over time (travelling curls,
pulsation, keyframed settings) bake a VDB sequence for the range; then the range renders as a
image sequence in the ``--output`` format, or an MP4 through Blender's FFmpeg output (``--video``).
``--time-lapse S`` (default 10 s per frame) or ``--real-time`` sets how much aurora time a
frame stands for; ``--shutter`` is each frame's exposure.
The Aurora Borealis extension must be installed in Blender's user folder (``make render`` does it
in an isolated folder); if it is installed but disabled it is enabled, and ``--extension ZIP``
installs it first. Exit codes: 0 done, 1 failure, 2 bad arguments.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
EXTENSION_ID = "aurora_borealis"
EXTENSION_MODULE = f"bl_ext.user_default.{EXTENSION_ID}"


def _preset_names() -> list[str]:
    sys.path.insert(0, str(REPO))
    try:
        from physics import params  # the repo copy: pure numpy, cheap, no bpy
    finally:
        sys.path.pop(0)
    return list(params.available_presets())


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments: one line naming the problem and what is valid, exit code 2, no usage dump."""

    def error(self, message):
        self.exit(2, f"render.py: error: {message}\n")


def _resolution(text: str) -> tuple[int, int]:
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT, e.g. 960x540") from None
    if not (4 <= width <= 16384 and 4 <= height <= 16384):
        raise argparse.ArgumentTypeError(f"{text}: width and height must be within 4..16384")
    return width, height


def _bounded(kind: type, low, high, what: str):
    """argparse type: an int or float within [low, high] (NaN refused), one-line message naming the range."""
    noun = "an integer" if kind is int else "a number"

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not {noun} ({what}, valid: {low:g}..{high:g})") from None
        if not low <= value <= high:  # also rejects NaN
            raise argparse.ArgumentTypeError(f"{text} is outside the valid range {low:g}..{high:g} ({what})")
        return value

    return parse


IMAGE_FORMATS: dict[str, str] = {
    ".png": "PNG",
    ".jpg": "JPEG",
    ".jpeg": "JPEG",
    ".exr": "OPEN_EXR",
    ".tif": "TIFF",
    ".tiff": "TIFF",
}
"""``--output`` suffix -> Blender image format: the file written is the file named."""


def _output_path(text: str) -> Path:
    """argparse type: an image path whose suffix names the format, in a folder that can be written."""
    if not text.strip():
        raise argparse.ArgumentTypeError("--output is empty; give an image file such as out/aurora.png")
    path = Path(text).expanduser()
    if path.is_dir() or text.endswith(("/", "\\")):
        raise argparse.ArgumentTypeError(f"{text} is a folder; give an image file in it, e.g. {path / 'aurora.png'}")
    if path.suffix.lower() not in IMAGE_FORMATS and path.suffix.lower() != ".mp4":
        raise argparse.ArgumentTypeError(
            f"{text}: the suffix must be one of {', '.join(sorted(IMAGE_FORMATS))} (it sets the format written), "
            "or .mp4 with --video"
        )
    ancestor = path.resolve().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text}: the folder {ancestor} cannot be written")
    return path


RENDER_RECORD = "render_outputs.json"
"""File in the .blend's ``aurora_cache/`` holding the SHA-256 of each .blend this script saved."""


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _recorded_outputs(folder: Path) -> dict[str, str]:
    """``{blend name: sha256}`` of this script's earlier saves in ``folder`` ({} when none or unreadable)."""
    record = folder / "aurora_cache" / RENDER_RECORD
    try:
        if record.stat().st_size > 1 << 20:
            return {}
        data = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}


def record_output(blend: Path) -> None:
    """Remember ``blend``'s content as this script's own output (atomic write)."""
    folder = blend.parent / "aurora_cache"
    folder.mkdir(exist_ok=True)
    outputs = _recorded_outputs(blend.parent)
    outputs[blend.name] = _sha256(blend)
    tmp = folder / f".{RENDER_RECORD}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(outputs, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, folder / RENDER_RECORD)


def free_blend_path(output: Path) -> Path:
    """The .blend to save beside ``output``, never a user's file.

    ``NAME.blend`` when it is free (no .blend, no ``.blend1`` backup) or is this script's own
    earlier output, unchanged since; else the first free ``NAME-N.blend``.
    """
    stem = output.stem.rstrip("#_") or "aurora"
    ours = _recorded_outputs(output.parent)
    for index in range(1, 10_000):
        candidate = output.with_name(f"{stem}.blend" if index == 1 else f"{stem}-{index}.blend")
        if not candidate.exists() and not candidate.with_suffix(".blend1").exists():
            return candidate
        if candidate.is_file() and candidate.name in ours and ours[candidate.name] == _sha256(candidate):
            return candidate  # our own untouched output from an earlier run: no user work in it
    raise RuntimeError(f"no free .blend name beside {output} ({stem}.blend .. {stem}-9999.blend all exist)")


def _site(text: str) -> tuple[float, float]:
    try:
        latitude, longitude = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not LAT,LON in degrees, e.g. 69.65,18.96") from None
    if not -90.0 <= latitude <= 90.0:  # also rejects NaN
        raise argparse.ArgumentTypeError(f"latitude {latitude:g} is outside the valid range -90..90 degrees")
    if not -180.0 <= longitude <= 360.0:
        raise argparse.ArgumentTypeError(f"longitude {longitude:g} is outside the valid range -180..360 degrees")
    return latitude, longitude


def _utc_time(text: str) -> str:
    sys.path.insert(0, str(REPO))
    try:
        from physics import astronomy  # the repo copy: pure numpy, cheap, no bpy
    finally:
        sys.path.pop(0)
    try:
        astronomy.parse_utc(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def _frame_range(text: str) -> tuple[int, int]:
    try:
        start, end = (int(part) for part in text.split("-"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not START-END, e.g. 1-48") from None
    if not 0 <= start <= end <= 1_048_574:
        raise argparse.ArgumentTypeError(f"{text}: need 0 <= START <= END <= 1048574")
    return start, end


RENDER_SAMPLES = 128
"""The default ``--samples``: the scene builder's cap (``aurora_addon.scene_build.RENDER_SAMPLES``,
which this script cannot import before Blender starts; a test keeps the two equal)."""


def parse_args(argv: list[str]) -> argparse.Namespace:
    presets = _preset_names()
    parser = OneLineParser(
        prog="render.py",
        description="Bake an aurora preset and render it in a polar night scene with Cycles (CPU).",
    )
    parser.add_argument(
        "--preset",
        action="append",
        choices=presets,
        metavar="NAME",
        help="form preset, repeat for several auroras in one scene (default folded_curtain); "
        f"one of: {', '.join(presets)}",
    )
    parser.add_argument(
        "--output",
        type=_output_path,
        default=REPO / "out" / "aurora.png",
        help="image path; its suffix sets the format (.png, .jpg, .exr, .tif); with --frames, '#' "
        "marks the frame number (default NAME_####.png); a .blend with the same stem is saved "
        "beside it, under a new name NAME-2.blend, ... if that .blend exists (never overwritten)",
    )
    parser.add_argument(
        "--resolution",
        type=_resolution,
        default=(960, 540),
        metavar="WxH",
        help="image size in pixels (default 960x540)",
    )
    parser.add_argument(
        "--samples",
        type=_bounded(int, 1, 65536, "sample count"),
        default=RENDER_SAMPLES,
        help=f"the most Cycles samples a pixel gets; adaptive sampling stops converged pixels early "
        f"(default {RENDER_SAMPLES})",
    )
    frames = parser.add_mutually_exclusive_group()
    frames.add_argument(
        "--frame", type=_bounded(int, 0, 1_048_574, "frame number"), default=1, help="scene frame to render (default 1)"
    )
    frames.add_argument(
        "--frames",
        type=_frame_range,
        default=None,
        metavar="START-END",
        help="render a frame range as numbered images, e.g. 1-48",
    )
    parser.add_argument(
        "--quality",
        choices=("final", "preview"),
        default="final",
        help="bake quality: final (field-aligned voxels from the camera's pixel footprint, unless "
        "--preset-voxels) or preview (the preset's voxels, 4x coarser, fast)",
    )
    parser.add_argument(
        "--preset-voxels",
        action="store_true",
        help="final quality at the preset's own voxel size instead of the camera-derived one",
    )
    parser.add_argument(
        "--iso", type=_bounded(float, 25.0, 409600.0, "ISO"), default=3200.0, help="camera ISO (default 3200)"
    )
    parser.add_argument(
        "--f-number",
        type=_bounded(float, 0.7, 64.0, "f-number"),
        default=2.8,
        help="camera aperture f-number (default 2.8)",
    )
    parser.add_argument(
        "--shutter",
        type=_bounded(float, 1e-4, 3600.0, "shutter time in seconds"),
        default=8.0,
        help="camera exposure time in seconds (default 8)",
    )
    parser.add_argument(
        "--landscape",
        choices=("forest", "tundra", "lake"),
        default="forest",
        help="foreground: boreal forest (default), open tundra or lake shore",
    )
    parser.add_argument(
        "--camera",
        choices=("auto", "14mm", "20mm", "24mm", "fisheye"),
        default="auto",
        help="camera preset; auto (default): the all-sky fisheye when every preset is an "
        "overhead form (corona), else 14 mm looking north",
    )
    timing = parser.add_mutually_exclusive_group()
    timing.add_argument(
        "--time-lapse",
        type=_bounded(float, 0.01, 3600.0, "seconds of aurora time per frame"),
        default=None,
        metavar="S",
        help="animation: one frame is S seconds of aurora time (default 10, or the shutter if longer)",
    )
    timing.add_argument(
        "--real-time",
        action="store_true",
        help="animation: one frame is 1/fps s of aurora time (the shutter must fit in a frame)",
    )
    parser.add_argument(
        "--fps", type=_bounded(int, 1, 240, "frames per second"), default=24, help="animation frame rate (default 24)"
    )
    parser.add_argument(
        "--video",
        action="store_true",
        help="with --frames: write one MP4 (H.264) through Blender's FFmpeg output instead of images",
    )
    parser.add_argument(
        "--workers",
        type=_bounded(int, 0, 256, "worker processes"),
        default=0,
        help="processes baking frames at once (default 0: one per core but one)",
    )
    parser.add_argument(
        "--site",
        type=_site,
        default=None,
        metavar="LAT,LON",
        help="observer latitude,longitude in degrees, north and east positive: the stars, the Moon "
        "and IGRF fields use it (default 69.65,18.96, Tromsø)",
    )
    parser.add_argument(
        "--time",
        type=_utc_time,
        default=None,
        metavar="ISO-8601-UTC",
        help="date and time of the scene in UTC, e.g. 2026-12-15T21:00:00Z (default that)",
    )
    parser.add_argument(
        "--moon",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="add the Moon for the site and time: disk, moonlight, moonlit sky (default off)",
    )
    parser.add_argument(
        "--aurora-layer",
        action="store_true",
        help="image the aurora by forward mapping (noise-free, no render samples) and composite "
        "it behind the Cycles foreground; a camera it cannot image falls back to Cycles",
    )
    parser.add_argument(
        "--layer-quality",
        choices=("final", "draft"),
        default="final",
        help="with --aurora-layer: final splats voxels imaging a pixel or more as their exact trilinear "
        "footprint, draft as a Gaussian at each voxel centre (faster, less exact; default final)",
    )
    parser.add_argument(
        "--extension",
        type=Path,
        default=None,
        metavar="ZIP",
        help="install this extension zip into the user folder first",
    )
    args = parser.parse_args(argv)
    args.preset = args.preset or ["folded_curtain"]
    if args.video and args.frames is None:
        parser.error("--video needs --frames START-END")
    if args.output.suffix.lower() == ".mp4" and not args.video:
        parser.error(f"--output {args.output}: an .mp4 is written only with --video (and --frames)")
    explicit_interval = args.time_lapse is not None
    if not explicit_interval:
        args.time_lapse = max(10.0, args.shutter)
    if args.frames is not None and args.real_time and args.shutter > 1.0 / args.fps:
        parser.error(
            f"--shutter {args.shutter:g} s is longer than a real-time frame (1/{args.fps} s); "
            "shorten it or use --time-lapse"
        )
    if args.frames is not None and explicit_interval and args.shutter > args.time_lapse:
        parser.error(f"--shutter {args.shutter:g} s is longer than the --time-lapse interval ({args.time_lapse:g} s)")
    return args


def script_args() -> list[str]:
    """Arguments after ``--`` under ``blender -b -P``, else the plain command line."""
    argv = sys.argv
    if "--" in argv:
        return argv[argv.index("--") + 1 :]
    return argv[1:] if not _inside_blender_binary() else []


def _inside_blender_binary() -> bool:
    return Path(sys.argv[0]).stem.lower().startswith("blender") if sys.argv else False


def ensure_extension(zip_path: Path | None) -> None:
    """Enable the installed extension; install ``zip_path`` first if given or if none is installed."""
    import addon_utils
    import bpy

    if zip_path is None and hasattr(bpy.types, "AURORA_OT_add"):
        return
    if zip_path is None:
        addon_utils.enable(EXTENSION_MODULE, default_set=True)
        if hasattr(bpy.types, "AURORA_OT_add"):
            return
        raise RuntimeError(
            f"the Aurora Borealis extension is not installed in {bpy.utils.resource_path('USER')}; "
            "run 'make render', or pass --extension dist/aurora_borealis-<version>.zip"
        )
    if not zip_path.is_file():
        raise RuntimeError(f"--extension: no such file {zip_path}")
    result = bpy.ops.extensions.package_install_files(
        filepath=str(zip_path.resolve()), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"} or not hasattr(bpy.types, "AURORA_OT_add"):
        raise RuntimeError(f"installing {zip_path} failed")


def camera_preset(choice: str, presets: list[str]) -> str:
    """The Scene panel's camera key for ``--camera``: auto picks the all-sky fisheye when every
    preset is an overhead form (a corona fills the sky around the magnetic zenith), else 14 mm.
    A lens chosen for overhead forms is aimed at their magnetic zenith instead of north (render)."""
    if choice != "auto":
        return choice.upper()
    return "FISHEYE" if overhead(presets) else "14MM"


def overhead(presets: list[str]) -> bool:
    """True when every preset is an overhead form (physics.placement.is_overhead)."""
    sys.path.insert(0, str(REPO))
    try:
        from physics import params, placement
    finally:
        sys.path.pop(0)
    return all(placement.is_overhead(params.load_preset(name)) for name in presets)


def render(args: argparse.Namespace) -> None:
    import bpy

    stages: list[tuple[str, float]] = []
    clock = time.perf_counter()

    def stage(name):
        nonlocal clock
        now = time.perf_counter()
        stages.append((name, now - clock))
        print(f"[render.py] {name}: {now - clock:.1f} s", flush=True)
        clock = now

    ensure_extension(args.extension)
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    output = args.output.resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    blend = free_blend_path(output)
    if blend.name != output.stem.rstrip("#_") + ".blend":
        print(
            f"[render.py] {blend.with_name(output.stem.rstrip('#_') + '.blend')} exists and is not this script's: "
            f"saving the scene as {blend.name} instead",
            flush=True,
        )
    # Save first so the bake cache goes beside the .blend (//aurora_cache, relative paths). From here
    # on the file is this run's own, so the final save may replace it.
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), check_existing=False)
    record_output(blend)
    stage("setup")

    scene = bpy.context.scene
    scene.aurora_landscape.landscape = args.landscape.upper()
    scene.aurora_landscape.camera = camera_preset(args.camera, args.preset)
    sky = scene.aurora_sky
    if args.site is not None:
        sky.latitude_deg, sky.longitude_deg = args.site
    if args.time is not None:
        sky.time_utc = args.time
    sky.use_moon = args.moon
    if bpy.ops.aurora.build_scene() != {"FINISHED"}:
        raise RuntimeError("building the polar night scene failed")
    if scene.aurora_landscape.camera != "FISHEYE" and overhead(args.preset):
        import importlib

        landscape = importlib.import_module(f"{EXTENSION_MODULE}.aurora_addon.landscape")
        resolve = importlib.import_module(f"{EXTENSION_MODULE}.physics.resolve")
        presets = importlib.import_module(f"{EXTENSION_MODULE}.aurora_addon.presets")
        landscape.aim_at_magnetic_zenith(scene.camera, *resolve.field_angles(presets.load(args.preset[0]).field))
    scene.aurora.iso, scene.aurora.f_number, scene.aurora.shutter_s = args.iso, args.f_number, args.shutter
    scene.aurora.time_mode = "REAL_TIME" if args.real_time else "TIME_LAPSE"
    scene.aurora.interval_s = args.time_lapse
    scene.render.fps, scene.render.fps_base = args.fps, 1.0
    if args.frames is not None:
        scene.frame_start, scene.frame_end = args.frames
    # The camera-derived voxels follow the pixel footprint: the frame's size is set first.
    scene.render.resolution_x, scene.render.resolution_y = args.resolution
    from_camera = args.quality == "final" and not args.preset_voxels
    for preset in args.preset:
        # Voxels from the camera (the add-on's default): add at preview (seconds), then bake the
        # final grids once at the camera's field-aligned voxels (physics.camera). The aurora keeps
        # its Preview quality setting for the N-panel; --frames' sequence bakes ask for --quality.
        quality = "PREVIEW" if from_camera else args.quality.upper()
        added = bpy.ops.aurora.add(preset=preset, quality=quality, voxel_from_camera=not args.preset_voxels)
        if added != {"FINISHED"}:
            raise RuntimeError(f"adding preset '{preset}' failed (see the message above)")
        if from_camera:
            obj = bpy.context.active_object
            if bpy.ops.aurora.bake(quality="FINAL") != {"FINISHED"}:
                raise RuntimeError(f"baking preset '{preset}' failed (see the message above)")
            grid = obj.aurora.to_params("FINAL").grid
            stage(f"bake '{preset}' (final, {grid.voxel_size_m:.0f} m voxels x {grid.along_field or 1:g} along B)")
        else:
            stage(f"bake '{preset}' ({args.quality})")
        if args.frames is not None:
            animate(bpy, bpy.context.active_object, args, stage)

    scene.cycles.samples = args.samples
    if args.video:
        set_video_output(scene)
    else:
        scene.render.image_settings.file_format = IMAGE_FORMATS[output.suffix.lower()]
    # The star sky for the site and time; its star disks are sized from the camera's pixel, so it is
    # (re)built at the final resolution. Then the exposure rig: gain everywhere, AgX view.
    if bpy.ops.aurora.add_star_sky() != {"FINISHED"}:
        raise RuntimeError("adding the star sky failed (see the message above)")
    bpy.ops.aurora.exposure_rig()
    size = f"{args.resolution[0]}x{args.resolution[1]}, {args.samples} samples"
    layer = aurora_layer(scene) if args.aurora_layer else None
    scene.aurora.layer_quality = args.layer_quality.upper()
    if layer is not None:
        output = render_with_layer(scene, layer, args, output, size, stage)
    elif args.frames is None:
        scene.frame_set(args.frame)
        scene.render.filepath = str(output)
        bpy.ops.render.render(write_still=True)
        stage(f"render frame {args.frame}, {size}")
    else:
        if args.video:
            pattern = str(output.with_suffix(".mp4"))
        else:
            pattern = str(output) if "#" in output.name else str(output.with_name(f"{output.stem}_####{output.suffix}"))
        scene.render.filepath = pattern
        scene.render.use_file_extension = False
        bpy.ops.render.render(animation=True)
        output = Path(pattern)
        stage(f"render frames {args.frames[0]}-{args.frames[1]}, {size}")

    bpy.ops.wm.save_as_mainfile(filepath=str(blend), check_existing=False)
    record_output(blend)
    stage("save")
    print(f"[render.py] image: {output}\n[render.py] blend: {blend}", flush=True)
    print(f"[render.py] total: {sum(seconds for _, seconds in stages):.1f} s", flush=True)


def animate(bpy, obj, args, stage) -> None:
    """Drift as keyframes; a VDB sequence over the range when the aurora changes over time."""
    settings = obj.aurora
    if any(settings.drift_kms) and bpy.ops.aurora.keyframe_drift() != {"FINISHED"}:
        raise RuntimeError(f"keyframing the drift of '{obj.name}' failed (see the message above)")
    from importlib import import_module

    motion = import_module(f"{EXTENSION_MODULE}.physics.motion")
    if motion.is_time_dependent(settings.to_params()):
        start, end = args.frames
        # Every frame at the quality asked (final: the camera's voxels, as the single frame's bake).
        quality = args.quality.upper()
        baked = bpy.ops.aurora.bake_animation(frame_start=start, frame_end=end, workers=args.workers, quality=quality)
        if baked != {"FINISHED"}:
            raise RuntimeError(f"baking the animation of '{obj.name}' failed (see the message above)")
        stage(f"bake animation '{obj.name}' ({args.quality}, {settings.sequence_status.rsplit(',', 1)[0]})")


def set_video_output(scene) -> None:
    """An H.264 MP4 through Blender's FFmpeg output."""
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # Blender 5.x: the container is a media type
        settings.media_type = "VIDEO"
    settings.file_format = "FFMPEG"
    scene.render.ffmpeg.format = "MPEG4"
    scene.render.ffmpeg.codec = "H264"
    scene.render.ffmpeg.constant_rate_factor = "HIGH"


def aurora_layer(scene):
    """The add-on's layer module when the scene camera suits it, else None (Cycles renders the aurora)."""
    import importlib

    layer = importlib.import_module(f"{EXTENSION_MODULE}.aurora_addon.layer")
    try:
        layer.layer_camera(scene)
    except layer.LayerUnsupported as error:
        print(f"[render.py] aurora layer: {error}; rendering the aurora with Cycles instead", flush=True)
        return None
    return layer


def render_with_layer(scene, layer, args, output: Path, size: str, stage) -> Path:
    """The aurora layer of every frame composited over Cycles; returns the image path (pattern for frames).

    A still renders the Cycles scene and composites in one render. A frame range whose camera and
    scene do not move (only the aurora changes) renders the Cycles scene pass once and composites
    every frame from it, with no Cycles work per frame; otherwise Cycles renders the scene pass
    with every frame. The layer images are written first, one per frame, and the compositor reads
    them as an image sequence, so --video works as without the layer.
    """
    import bpy

    frames = [args.frame] if args.frames is None else list(range(args.frames[0], args.frames[1] + 1))
    if not args.video:
        scene.render.image_settings.color_mode = "RGB"
    scene_pass = None
    if len(frames) > 1 and layer.scene_is_static(scene):
        scene.frame_set(frames[0])
        scene_pass = layer.load_image(
            layer.render_scene_pass(
                scene, layer.layer_path(scene, frames[0]).with_name(f"{output.stem.rstrip('#_')}_scene_pass.exr")
            )
        )
        stage(f"Cycles scene pass, once for all {len(frames)} frames (static camera and scene), {size}")
    elif len(frames) > 1:
        print("[render.py] the camera or scene moves: Cycles renders the scene pass with every frame", flush=True)
    paths = []
    for frame in frames:
        paths.append(layer.frame_layer(scene, frame))
        stage(f"aurora layer frame {frame}")
    layer.build_composite(scene, layer.load_image(paths[0], sequence=True), scene_pass)
    what = "composite" if scene_pass is not None else f"Cycles scene pass + composite, {size}"
    if args.frames is None:
        scene.frame_set(args.frame)
        scene.render.filepath = str(output)
        bpy.ops.render.render(write_still=True)
        stage(f"{what}, frame {args.frame}")
        return output
    if args.video:
        pattern = str(output.with_suffix(".mp4"))
    else:
        pattern = str(output) if "#" in output.name else str(output.with_name(f"{output.stem}_####{output.suffix}"))
    scene.render.filepath = pattern
    scene.render.use_file_extension = False
    bpy.ops.render.render(animation=True)
    stage(f"{what}, frames {frames[0]}-{frames[-1]}")
    return Path(pattern)


def main() -> int:
    args = parse_args(script_args())
    try:
        render(args)
    except Exception as error:  # headless driver: fail loudly, one line, non-zero exit
        print(f"render.py: error: {error}", file=sys.stderr, flush=True)
        return 1
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.exit(code)
