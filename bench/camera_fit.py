# SPDX-License-Identifier: GPL-3.0-or-later
"""The default preset at the camera's own voxels for the ``make render`` camera at 960 and 1920 px.

For each width: the camera-derived voxel (``physics.camera``: 2/3 footprint across, 4x along B),
what the Final bake does with it (``physics.bake.bake_fitting``: the rung that fits
``FIT_MEMORY_LIMIT_MB`` of grids, each refusal a quarter octave coarser), its seconds (refused
attempts included), its peak RSS (bake process plus its largest worker) and pool, in a fresh
process; and, at the voxel asked for, how many 8³ blocks each line lights (``--lines``: every
task's grids counted one at a time, so it fits in little memory), against the blocks the shared
pool allocates for all three lines together: what per-line blocks would save.

Writes ``bench/results/camera_fit.json``. Usage: ``python bench/camera_fit.py [--widths 960,1920]
[--lines]`` (minutes; run it on an idle machine, ``/work/wt/quietbench`` here).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from results import machine, record  # noqa: E402

CAMERA_M = (0.0, 0.0, 2.0)
LENS_MM, SENSOR_MM = 16.0, 36.0

_CHILD = """
import json, sys, tempfile, time
try:  # the peak RSS carried over from the forked bench process is reset (Linux)
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
except OSError:
    pass
sys.path.insert(0, sys.argv[1])


def _hwm_mb():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1e3


from pathlib import Path
from physics import bake
from physics.params import AuroraParams
from physics.voxels import GridMemoryError
params = AuroraParams.from_dict(json.loads(sys.argv[2]))
with tempfile.TemporaryDirectory() as folder:
    start, cpu = time.perf_counter(), time.process_time()
    try:
        baked, stats = bake.bake_fitting(params, lambda p: Path(folder) / f"{p.grid.voxel_size_m:.3f}.vdb")
        fallback = stats["fallback"]
        out = {"seconds": time.perf_counter() - start, "bake_cpu_s": time.process_time() - cpu,
               "voxel_baked_m": baked.grid.voxel_size_m, "rungs": fallback["rungs"] if fallback else 0,
               "message": fallback["message"] if fallback else None, "write_s": stats["seconds"]["write"],
               "peak_rss_mb": (_hwm_mb() or 0.0) + stats["workers_peak_rss_mb"], "pool_mb": stats["grid_memory_mb"],
               "blocks": stats["blocks"], "points": stats["points"], "workers": stats["workers"]}
    except GridMemoryError as error:
        out = {"refused": str(error), "seconds": time.perf_counter() - start}
out["memory_limit_mb"] = bake.FIT_MEMORY_LIMIT_MB
print(json.dumps(out))
"""


def fitted_bake(params) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(REPO), json.dumps(params.to_dict())],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def line_blocks(params) -> dict:
    """Blocks each line lights in the whole bake, and the union (what the shared pool holds).

    Every task's grids are read as the bake merges them (one task at a time in this process), so
    the count needs a task's memory, not the bake's; the sets of block keys are exact.
    """
    import numpy as np

    from physics import bake
    from physics.voxels import BLOCK_VOXELS, SparseGrids

    keys_per_line: list[set[int]] = [set(), set(), set()]
    union: set[int] = set()

    def collect(self, other):
        keys = np.asarray(other.keys)
        lit = other._data[np.asarray(other.slots)].any(axis=2)  # (blocks, lines)
        for line, seen in enumerate(keys_per_line):
            seen.update(keys[lit[:, line]].tolist())
        union.update(keys.tolist())

    merge, reserve = SparseGrids.merge, SparseGrids.reserve
    SparseGrids.merge, SparseGrids.reserve = collect, lambda self, n: None
    try:
        start = time.perf_counter()
        bake.bake_grids(params, workers=1, memory_limit_mb=None)
        seconds = time.perf_counter() - start
    finally:
        SparseGrids.merge, SparseGrids.reserve = merge, reserve
    line_mb = BLOCK_VOXELS * 4 / 1e6
    per_line = [len(s) for s in keys_per_line]
    return {
        "blocks_union": len(union),
        "blocks_per_line": per_line,
        "pool_mb_shared": 3 * len(union) * line_mb,
        "pool_mb_per_line": sum(per_line) * line_mb,
        "saving": 1.0 - sum(per_line) / (3 * len(union)) if union else 0.0,
        "count_seconds": seconds,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--widths", default="960,1920")
    parser.add_argument("--lines", action="store_true", help="count the blocks each line lights")
    args = parser.parse_args(argv)
    from physics.camera import DEFAULT_ALONG_FIELD, pixel_angle_rad, voxel_size_for_camera
    from physics.params import load_preset, with_overrides

    context = machine()
    base = load_preset("folded_curtain")
    rows = {}
    for width in (int(w) for w in args.widths.split(",")):
        voxel = voxel_size_for_camera(base, CAMERA_M, pixel_angle_rad(LENS_MM, SENSOR_MM, width))
        params = with_overrides(base, {"grid.voxel_size_m": voxel, "grid.along_field": DEFAULT_ALONG_FIELD})
        row = {"voxel_asked_m": voxel, "along_field": DEFAULT_ALONG_FIELD, "bake": fitted_bake(params)}
        print(f"{width} px: camera voxel {voxel:.0f} m x {DEFAULT_ALONG_FIELD:g} along B: {row['bake']}", flush=True)
        if args.lines:
            row["lines"] = line_blocks(params)
            print(f"  blocks per line {row['lines']}", flush=True)
        rows[str(width)] = row
    record("camera_fit", {"preset": "folded_curtain", "widths": rows}, context=context)
    return 0


if __name__ == "__main__":
    sys.exit(main())
