# SPDX-License-Identifier: GPL-3.0-or-later
"""The .vdb write: one ``copyFromArray`` per run of a line's lit blocks along z against one per 8³ block.

Bakes the default preset at ``--voxel-m`` into grids (no file), then builds the three OpenVDB
grids both ways (best of ``--repeat``, CPU seconds of this process, so other load on the machine
does not distort them), checks they hold the same active voxels, and times the whole
``physics.vdb.write_grids`` (pruning, file, verification) as the bake runs it.

Usage: ``python bench/vdb_write.py [--voxel-m 500] [--along-field 1] [--repeat 3]`` (``make bench``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from physics import bake as physics_bake  # noqa: E402
from physics import vdb  # noqa: E402
from physics.params import load_preset, with_overrides  # noqa: E402


def per_block(openvdb, grids):
    out = [openvdb.FloatGrid(0.0) for _ in range(grids.n_lines)]
    for origin, ver in grids.blocks():
        ijk = tuple(int(v) for v in origin)
        for line, g in enumerate(out):
            if ver[line].any():
                g.copyFromArray(ver[line], ijk=ijk, tolerance=0.0)
    return out


def per_run(openvdb, grids):
    out = [openvdb.FloatGrid(0.0) for _ in range(grids.n_lines)]
    for line, g in enumerate(out):
        for ijk, ver in vdb._line_runs(grids, line, 0.0):
            g.copyFromArray(ver, ijk=ijk, tolerance=0.0)
    return out


def cpu_best(fn, repeat: int):
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.process_time()
        result = fn()
        best = min(best, time.process_time() - start)
    return best, result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--voxel-m", type=float, default=500.0)
    parser.add_argument("--along-field", type=float, default=1.0, help="grid.along_field (field-aligned grids)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    overrides = {"grid.voxel_size_m": args.voxel_m}
    if args.along_field > 1.0:
        overrides["grid.along_field"] = args.along_field
    params = with_overrides(load_preset(args.preset), overrides)
    grids, _ = physics_bake.bake_grids(params, workers=1)
    openvdb = vdb.find_openvdb()
    block_s, a = cpu_best(lambda: per_block(openvdb, grids), args.repeat)
    run_s, b = cpu_best(lambda: per_run(openvdb, grids), args.repeat)
    same = [x.activeVoxelCount() for x in a] == [x.activeVoxelCount() for x in b]
    tolerances, _ = vdb.prune_thresholds(grids, physics_bake.PRUNE_LIGHT_FRACTION)
    with tempfile.TemporaryDirectory() as folder:
        write_s, _ = cpu_best(
            lambda: vdb.write_grids(Path(folder) / "a.vdb", grids, {"seed": 1}, tolerances=tolerances), args.repeat
        )
    print(
        f"{args.preset} at {args.voxel_m:g} m x {args.along_field:g} along B: {grids.n_blocks} blocks; copy into OpenVDB grids, CPU s: "
        f"per block {block_s:.2f}, per z-run {run_s:.2f} ({block_s / run_s:.2f}x), same voxels: {same}; "
        f"whole write_grids (prune, file, verification) {write_s:.2f} s CPU"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
