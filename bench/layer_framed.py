# SPDX-License-Identifier: GPL-3.0-or-later
"""The layer's subdivision on the product's field-aligned bake: is FRAMED_SUBDIVISION = 1 enough?

The default preset (``folded_curtain``) seen by the default scene's camera with nothing else in the
scene (as ``bench/layer_speed.py``), baked as the product bakes it: Final quality with Voxel Size
from Camera, field-aligned voxels fitted to the camera's pixel (``make render``'s bake at 960×540:
256 m × 4 along B). The layer (:func:`aurora_addon.layer.render_rgb`, one process, reading the bake
file) at field-aligned subdivisions k = 1 (the default, :data:`physics.forward.FRAMED_SUBDIVISION`:
⌈r⌉ points along each voxel's long edge, the voxel centres across), 2 and 3 (k across, k⌈r⌉ along:
the trilinear field on a lattice fine enough that its tents rebuild it exactly, what the footprint
lattice does for cubic voxels, where k = 3 measured 0.03 % from converged Cycles at 960×540). Each
k's error is its relative L2 against k = 3, and its seconds; the difference between k = 1 and k = 3
is the error k = 1 adds to the layer's own (the converged lattice's) error against Cycles.

Writes ``bench/results/layer_framed.json``; the ``aurora-layer`` section of ``docs/performance.md``
says it (``bench/layer_speed.py --doc-only``, its ``framed_text``).

Usage: ``python bench/layer_framed.py [--sizes 480x270,960x540]``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
# First: layer_speed sets Blender's user folder (a temporary one) before it imports bpy.
layer_speed = importlib.import_module("layer_speed")
results = importlib.import_module("results")

import bpy  # noqa: E402
import numpy as np  # noqa: E402

RESULT = REPO / "bench" / "results" / "layer_framed.json"
SUBDIVISIONS = (1, 2, 3)


def measure(addon, size, folder: Path, subdivisions=SUBDIVISIONS) -> dict:
    scene = layer_speed.aurora_alone(addon, size, folder, camera_bake=True)
    layer = addon.layer
    forward = layer.forward
    inputs = layer.LayerInputs(scene)
    grids = layer._read(inputs.volumes[0][1])
    if grids[3] is None:  # read_lit's (voxel edge, centres, VER, frame): cubic voxels
        raise RuntimeError(f"{size}: the camera bake is not field-aligned; this bench measures field-aligned grids")
    kept, threshold = forward.FRAMED_SUBDIVISION, forward.SUBDIVIDE_FROM_PX
    images, rows = {}, []
    try:
        # Every k as such: the layer's own rule keeps the voxel centres of chunks whose voxels image
        # under SUBDIVIDE_FROM_PX whatever k says (recorded below as what Final does here).
        forward.SUBDIVIDE_FROM_PX = 0.0
        for k in subdivisions:
            forward.FRAMED_SUBDIVISION = k
            start = time.perf_counter()
            images[k] = layer.render_rgb(inputs, workers=1)
            rows.append({"subdivision": k, "seconds": time.perf_counter() - start})
            print(f"{size[0]}x{size[1]} k = {k}: {rows[-1]['seconds']:.2f} s", flush=True)
    finally:
        forward.FRAMED_SUBDIVISION, forward.SUBDIVIDE_FROM_PX = kept, threshold
    finest = images[max(subdivisions)]
    for row in rows:
        image = images[row["subdivision"]]
        row["error_against_finest"] = float(np.linalg.norm(image - finest) / np.linalg.norm(finest))
        row["mean_against_finest"] = float(abs(image.mean() - finest.mean()) / finest.mean())
    voxel, centres, _ = layer_speed.lit_list(grids)
    _, _, scale, visible = inputs.camera.project(centres)
    return {
        "size": list(size),
        "voxel_edges_m": [float(e) for e in grids.edges_m],
        "lit_voxels": int(centres.shape[0]),
        "voxel_px": [float(np.min(scale[visible]) * voxel), float(np.max(scale[visible]) * voxel)],
        "default_subdivision": kept,
        "subdivide_from_px": threshold,
        "rows": rows,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", default="480x270,960x540")
    parser.add_argument(
        "--subdivisions",
        default=",".join(map(str, SUBDIVISIONS)),
        help="field-aligned subdivisions k to run, the largest the reference (k = 3 costs minutes at 960x540)",
    )
    parser.add_argument("--result", type=Path, default=RESULT)
    args = parser.parse_args(argv)
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    subdivisions = tuple(sorted(int(v) for v in args.subdivisions.split(",")))
    addon = layer_speed.install()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    folder = Path(tempfile.mkdtemp(prefix="aurora-layer-framed-"))
    entries = [measure(addon, size, folder, subdivisions) for size in sizes]
    command = "python bench/layer_framed.py " + " ".join(argv or sys.argv[1:])
    context = results.load_context(load, blender=bpy.app.version_string)
    results.record("layer_framed", {"sizes": entries}, command=command, context=context, path=args.result)
    result = json.loads(args.result.read_text())
    print(layer_speed.framed_text(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
