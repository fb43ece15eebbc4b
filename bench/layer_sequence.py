# SPDX-License-Identifier: GPL-3.0-or-later
"""A drifting-arc sequence rendered with the aurora layer against full Cycles frames.

Runs ``scripts/render.py`` twice on the ``drifting_arc`` preset (the motion session's VDB sequence
with drift keyframes), at ``--size``, for a sequence of ``--frames`` frames: once with
``--aurora-layer`` (one Cycles scene pass for the static scene, then the layer of every frame
composited), once as full Cycles frames. Both runs' bakes are left out of the comparison (the same
work for both); every other stage that ``render.py`` times is summed.

Runs on a loaded machine can take the whole sequence past the bench lock's 15 minutes, so each
run may render only the first frames and be extrapolated linearly, which is exact for costs that
are the same every frame: the layer run renders ``--layer-frames`` (default all) and its total is
the scene pass (once) plus the per-frame stages (layer, composite) × ``--frames``; the Cycles run
renders ``--cycles-frames`` and is scaled per frame. Every extrapolation is recorded and stated.
Writes ``bench/results/layer_sequence.json`` and its lines in the ``aurora-layer`` section of
``docs/performance.md`` (through ``bench/layer_speed.py --doc-only``).

The layer's seconds of each frame are recorded with the light the camera sees in that frame (its
layer image summed, relative to the first frame's), since a frame of the layer costs what is in
view: with render.py's default time-lapse (10 s of aurora a frame) the arc drifts 25 km south a
frame and leaves the view within a few frames, which real time (``--real-time``, 1/24 s a frame)
does not.

Usage: ``python bench/layer_sequence.py [--frames 48] [--layer-frames 8] [--cycles-frames 2]
[--size 960x540] [--quality final] [--real-time] [--shutter S]`` (``make bench-layer``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

import results  # noqa: E402

RESULT = REPO / "bench" / "results" / "layer_sequence.json"
STAGE = re.compile(r"^\[render\.py\] (?P<name>.+): (?P<seconds>[0-9.]+) s$")


def run(args: list[str], user: str) -> dict[str, float]:
    command = [sys.executable, str(REPO / "scripts" / "render.py"), *args]
    # The stage lines are echoed as they come, so a long run shows where it is.
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=REPO,
        env={**os.environ, "BLENDER_USER_RESOURCES": user},
    )
    stages: dict[str, float] = {}
    tail: list[str] = []
    assert process.stdout is not None
    for line in process.stdout:
        tail = [*tail[-40:], line]
        match = STAGE.match(line.strip())
        if match:
            print(line.strip(), flush=True)
            if match["name"] != "total":
                stages[match["name"]] = stages.get(match["name"], 0.0) + float(match["seconds"])
    if process.wait() != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{''.join(tail)}")
    return stages


def rendering(stages: dict[str, float]) -> float:
    """Seconds of everything but setup, bakes and the final save."""
    return sum(s for name, s in stages.items() if not name.startswith(("setup", "bake", "save")))


def once(stages: dict[str, float]) -> float:
    """Seconds of the stages a sequence pays once whatever its length (the static scene's pass)."""
    return sum(s for name, s in stages.items() if name.startswith("Cycles scene pass, once"))


def light_in_view(paths: list[Path]) -> list[float]:
    """Each frame's layer image summed (all pixels, all channels), relative to the first frame's: how
    much of the aurora's light the camera sees, which is what a frame of the layer costs (points out
    of view are dropped before they are splatted)."""
    import bpy

    sums = []
    for path in paths:
        image = bpy.data.images.load(str(path))
        sums.append(float(np.sum(np.asarray(image.pixels[:], dtype=np.float64).reshape(-1, 4)[:, :3])))
        bpy.data.images.remove(image)
    return [v / sums[0] if sums and sums[0] > 0 else 0.0 for v in sums]


def instants(paths: list[Path]) -> list[str]:
    """Each layer frame's shutter instants per aurora, from its EXR header (aurora_addon.layer)."""
    import bpy

    if hasattr(bpy.utils, "expose_bundled_modules"):
        bpy.utils.expose_bundled_modules()
    import OpenImageIO

    out = []
    for path in paths:
        image = OpenImageIO.ImageInput.open(str(path))
        out.append(image.spec().get_string_attribute("aurora:shutter_instants"))
        image.close()
    return out


def sequence_grids(folder: Path) -> dict:
    """Voxel edge, frame (field-aligned or not) and lit voxels of the sequence's first frame file: the
    grids both runs render (render.py bakes a sequence at the aurora's own quality)."""
    import bpy

    if hasattr(bpy.utils, "expose_bundled_modules"):
        bpy.utils.expose_bundled_modules()
    sys.path.insert(0, str(REPO))
    try:
        from physics import vdb
    finally:
        sys.path.pop(0)
    first = min(folder.rglob("*_sequence/*.vdb"))
    framed = any(vdb.FRAME_KEY in meta for meta in vdb.read_metadata(first).values())
    if framed:
        grids = vdb.read_sparse(first)
        return {
            "voxel_edges_m": [float(e) for e in grids.edges_m],
            "framed": True,
            "lit_voxels": grids.active_voxel_count(),
        }
    voxel, centres, _ = vdb.read_lit(first)
    return {"voxel_edges_m": [float(voxel)] * 3, "framed": False, "lit_voxels": int(centres.shape[0])}


def read_rgb(path: Path) -> np.ndarray:
    """An EXR as linear RGB (height, width, 3)."""
    import bpy

    image = bpy.data.images.load(str(path))
    width, height = image.size
    pixels = np.asarray(image.pixels[:], dtype=np.float64).reshape(height, width, 4)[:, :, :3]
    bpy.data.images.remove(image)
    return pixels


def frame_errors(layer_frame: Path, cycles_frame: Path, aurora: Path) -> dict[str, float]:
    """The layer run's frame (composite) against the full Cycles frame, linear RGB: relative L2 over
    the frame and over the pixels the aurora lights (its layer image above 1 % of its brightest
    pixel), and the relative difference of the means. Cycles' noise at the bench's samples is in
    both renders (the scene pass and the full frame) and is not taken out: the L2 figures bound the
    layer's error from above; the means average the noise away."""
    composite, full, light = read_rgb(layer_frame), read_rgb(cycles_frame), read_rgb(aurora).sum(axis=-1)
    lit = light > 0.01 * light.max()

    def rel(a, b):
        return float(np.linalg.norm(a - b) / np.linalg.norm(b))

    return {
        "frame_l2": rel(composite, full),
        "lit_l2": rel(composite[lit], full[lit]),
        "lit_pixels": int(lit.sum()),
        "mean": float(abs(composite.mean() - full.mean()) / full.mean()),
        "lit_mean": float(abs(composite[lit].mean() - full[lit].mean()) / full[lit].mean()),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=48, help="frames of the sequence")
    parser.add_argument("--layer-frames", type=int, default=None, help="frames the layer run renders (default all)")
    parser.add_argument("--cycles-frames", type=int, default=2, help="frames the full Cycles run renders")
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--quality", default="final", choices=("preview", "final"))
    parser.add_argument(
        "--real-time",
        action="store_true",
        help="one frame is 1/24 s of aurora time (render.py --real-time; default render.py's time-lapse, 10 s a frame)",
    )
    parser.add_argument("--shutter", type=float, default=None, help="render.py --shutter (seconds)")
    parser.add_argument(
        "--result",
        type=Path,
        default=RESULT,
        help="where the record goes (default bench/results/layer_sequence.json; the time-lapse check of "
        "docs/performance.md is bench/results/layer_sequence_timelapse.json)",
    )
    args = parser.parse_args(argv)
    layer_frames = args.frames if args.layer_frames is None else args.layer_frames
    # The layer run needs two frames at least: one frame is a still (scene and layer in one render).
    for name, value, least in (("--layer-frames", layer_frames, 2), ("--cycles-frames", args.cycles_frames, 1)):
        if not least <= value <= args.frames:
            parser.error(f"{name} {value} is out of range; valid: {least} to --frames ({args.frames})")
    subprocess.run(
        [sys.executable, str(REPO / "scripts" / "build_extension.py")],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    dist = max((REPO / "dist").glob("aurora_borealis-*.zip"))
    folder = Path(tempfile.mkdtemp(prefix="aurora-layer-seq-"))
    common = [
        "--extension",
        str(dist),
        "--preset",
        "drifting_arc",
        "--quality",
        args.quality,
        "--resolution",
        args.size,
        "--samples",
        str(args.samples),
        *(["--real-time"] if args.real_time else []),
        *([] if args.shutter is None else ["--shutter", str(args.shutter)]),
    ]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    # EXR frames (linear, no view transform), so the layer's frames and Cycles' compare as light.
    layer = run(
        [*common, "--aurora-layer", "--frames", f"1-{layer_frames}", "--output", str(folder / "layer" / "f.exr")],
        tempfile.mkdtemp(prefix="aurora-seq-user-"),
    )
    cycles = run(
        [*common, "--frames", f"1-{args.cycles_frames}", "--output", str(folder / "cycles" / "f.exr")],
        tempfile.mkdtemp(prefix="aurora-seq-user-"),
    )
    per_frame = [layer[f"aurora layer frame {f}"] for f in range(1, layer_frames + 1)]
    layer_images = sorted((folder / "layer").rglob("*_layer_[0-9][0-9][0-9][0-9].exr"))
    light = light_in_view(layer_images)
    errors = {
        str(f): frame_errors(
            folder / "layer" / f"f_{f:04d}.exr", folder / "cycles" / f"f_{f:04d}.exr", layer_images[f - 1]
        )
        for f in range(1, min(layer_frames, args.cycles_frames) + 1)
    }
    for frame, e in errors.items():
        print(f"frame {frame}: layer against full Cycles {e}", flush=True)
    layer_once = once(layer)
    layer_per_frame = (rendering(layer) - layer_once) / layer_frames
    layer_s = layer_once + layer_per_frame * args.frames
    cycles_per_frame = rendering(cycles) / args.cycles_frames
    figures = {
        "frames": args.frames,
        "size": args.size,
        "samples": args.samples,
        "quality": args.quality,
        "layer_seconds": layer_s,
        "layer_frames_measured": layer_frames,
        "layer_scene_pass_seconds": layer_once,
        "layer_seconds_per_frame": layer_per_frame,
        "layer_stages": layer,
        "cycles_stages": cycles,
        "cycles_frames_measured": args.cycles_frames,
        "cycles_seconds_per_frame": cycles_per_frame,
        "cycles_seconds_extrapolated": cycles_per_frame * args.frames,
        "speedup": cycles_per_frame * args.frames / layer_s,
        "scene_pass_once": any(name.startswith("Cycles scene pass, once") for name in layer),
        "time_mode": "real time, 24 frames per aurora second" if args.real_time else "time-lapse, 10 s a frame",
        "shutter_s": args.shutter,
        "layer_seconds_by_frame": per_frame,
        "light_in_view_by_frame": light,
        "errors_against_cycles_by_frame": errors,
        "shutter_instants_by_frame": instants(layer_images),
        "sequence_grids": sequence_grids(folder / "layer"),
    }
    result = args.result if args.result.is_absolute() else REPO / args.result
    command = "python bench/layer_sequence.py " + " ".join(argv or sys.argv[1:])
    results.record("layer_sequence", figures, command=command, context=results.load_context(load), path=result)
    print(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
