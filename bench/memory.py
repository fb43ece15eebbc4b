# SPDX-License-Identifier: GPL-3.0-or-later
"""Peak memory of final-quality bakes: every preset, and the default one at camera-derived voxels.

Each bake runs in a fresh Python process (``physics.bake.bake`` with the .vdb write, its default
workers), so its peak resident set size (``ru_maxrss``, the bake process's own) is its own. The
camera rows use the camera's own voxels as *Voxel Size from Camera* makes them (field-aligned,
:func:`physics.camera.along_field_for_voxel` times longer along B). Prints a table: bake, voxel edge, beams,
emission points, blocks, grid MB in use and the pool's capacity (``physics.bake.grid_memory_mb``), peak
RSS MB, seconds. The issue's bar: the largest preset
at final quality bakes within 2 GB peak RSS. Camera-derived voxels for wide frames can need far
more; past :data:`physics.voxels.DEFAULT_MEMORY_LIMIT_MB` of grids the bake is refused, and the
row says so.

Usage: ``python bench/memory.py [--widths 240,480,960]`` (part of ``make bench``; a few minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, tempfile, time
sys.path.insert(0, sys.argv[1])
from physics import bake, params
base = params.load_preset(sys.argv[2])
p = params.with_overrides(base, {"grid.voxel_size_m": float(sys.argv[3]), "grid.along_field": float(sys.argv[4])}) if float(sys.argv[3]) > 0 else base
from physics.voxels import GridMemoryError
with tempfile.TemporaryDirectory() as folder:
    t = time.perf_counter()
    try:
        stats = bake.bake(p, folder + "/aurora.vdb")
    except GridMemoryError as error:
        print(json.dumps({"voxel": p.grid.voxel_size_m, "refused": str(error), "seconds": time.perf_counter() - t}))
        raise SystemExit(0)
    seconds = time.perf_counter() - t
print(json.dumps({"voxel": stats["voxel_size_m"], "along_field": p.grid.along_field or 1.0, "beams": stats["beams"], "points": stats["points"],
                  "blocks": stats["blocks"], "pool_mb": stats["grid_capacity_mb"], "used_mb": stats["grid_used_mb"], "rss_mb": stats["peak_rss_mb"],
                  "seconds": seconds}))
"""

LIMIT_MB = 2000.0
"""The issue's bar for the largest preset at final quality."""


def run(preset: str, voxel_m: float = 0.0, along_field: float = 1.0) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(REPO), preset, str(voxel_m), str(along_field)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--widths", default="240,480,960", help="image widths for the camera-derived rows")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(REPO))
    from physics import camera, params
    from physics.voxels import DEFAULT_MEMORY_LIMIT_MB

    print(
        f"{'bake':34s} {'voxel m':>8s} {'beams':>7s} {'points':>10s} {'blocks':>8s} {'used MB':>8s} {'pool MB':>8s} "
        f"{'RSS MB':>8s} {'seconds':>8s}"
    )
    worst = ("", 0.0)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from results import machine, record

    context = machine()
    rows: dict[str, dict] = {}

    def show(label, row):
        if "refused" in row:
            print(f"{label:34s} {row['voxel']:8.0f} refused after {row['seconds']:.1f} s: {row['refused']}", flush=True)
            return
        print(
            f"{label:34s} {row['voxel']:8.0f} {row['beams']:7d} {row['points']:10d} {row['blocks']:8d} "
            f"{row.get('used_mb', float('nan')):8.1f} {row['pool_mb']:8.1f} {row['rss_mb']:8.0f} {row['seconds']:8.2f}",
            flush=True,
        )

    for preset in params.available_presets():
        row = run(preset)
        rows[f"preset {preset}"] = row
        show(f"preset {preset}", row)
        if row["rss_mb"] > worst[1]:
            worst = (preset, row["rss_mb"])
    base = params.load_preset("folded_curtain")
    for width in (int(w) for w in args.widths.split(",") if w):
        angle = camera.pixel_angle_rad(16.0, 36.0, width)
        voxel = camera.voxel_size_for_camera(base, (0.0, 0.0, 2.0), angle)
        # the camera's own voxels as Voxel Size from Camera makes them: field-aligned, longer along B
        rows[f"camera {width} px"] = row = run("folded_curtain", voxel, camera.along_field_for_voxel(voxel))
        show(f"folded_curtain, camera @ {width} px", row)
    verdict = "within" if worst[1] <= LIMIT_MB else "OVER"
    print(f"\nlargest preset peak RSS: {worst[0]} {worst[1]:.0f} MB, {verdict} the {LIMIT_MB:.0f} MB bar")
    record(
        "memory",
        {
            "limit_mb": LIMIT_MB,
            "grid_limit_mb": DEFAULT_MEMORY_LIMIT_MB,
            "largest_preset": worst[0],
            "largest_preset_rss_mb": worst[1],
            "rows": rows,
        },
        context=context,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
