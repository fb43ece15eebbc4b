# SPDX-License-Identifier: GPL-3.0-or-later
"""The default preset at the camera's own voxels for the ``make render`` camera at 960 and 1920 px.

For each width: the camera-derived voxel (``physics.camera``: 2/3 footprint across, 4x along B),
what the Final bake does with it (``physics.bake.bake_fitting``: the rung that fits
``FIT_MEMORY_LIMIT_MB`` of grids, each refusal a quarter octave coarser), its seconds (refused
attempts included), its peak RSS (the bake process's high-water mark plus its largest worker's
sampled peak: a worker's own ``ru_maxrss`` starts at its parent's on Linux) and pool, in a fresh process; what is resident stage by stage (the bake process and its
workers sampled every 5 ms: each attempt's walk, light, deposit and merge, the prune thresholds,
the write, the stats); and, at the voxel asked for, how many 8³ blocks each line lights
(``--lines``: every task's grids counted one at a time, so it fits in little memory), against the
blocks one pool shared by the three lines would allocate: what per-line blocks save.

Writes ``bench/results/camera_fit.json`` and the section between the ``camera-fit`` markers of
``docs/performance.md`` (``--doc-only`` rewrites it from the JSON). Usage: ``python
bench/camera_fit.py [--widths 960,1920] [--lines] [--doc-only]`` (minutes; run it on an idle machine).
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
import json, os, sys, tempfile, threading, time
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


_PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 1e6


def _rss_mb(pid="self"):
    try:
        with open(f"/proc/{pid}/statm") as fh:
            return int(fh.read().split()[1]) * _PAGE_MB
    except OSError:  # a worker that just exited
        return 0.0


from pathlib import Path
from physics import bake, parallel, vdb, voxels
from physics.params import AuroraParams
from physics.voxels import GridMemoryError

# What is resident, stage by stage: the bake process and its workers sampled every 5 ms (RSS), the
# stage named by wrapping the bake's own functions (nothing else changes).
stages = []
worker_peak = [0.0]  # the largest worker's RSS, sampled: a worker's own ru_maxrss starts at its parent's
# high-water mark on Linux (kept across fork and exec), so workers restarted after a refused attempt
# reported the bake process's peak as their own


def enter(name):
    stages.append({"stage": name, "process_mb": 0.0, "workers_mb": 0.0, "together_mb": 0.0})


def sample():
    while True:
        here = _rss_mb()
        each = [_rss_mb(w.proc.pid) for w in list(parallel._pool)]
        workers = sum(each)
        worker_peak[0] = max([worker_peak[0], *each])
        row = stages[-1]
        row["process_mb"] = max(row["process_mb"], here)
        row["workers_mb"] = max(row["workers_mb"], workers)
        row["together_mb"] = max(row["together_mb"], here + workers)
        time.sleep(0.005)


def staged(owner, name, label):
    inner = getattr(owner, name)

    def wrapper(*args, **kwargs):
        enter(label(*args) if callable(label) else label)
        try:
            return inner(*args, **kwargs)
        finally:
            enter("between stages")

    setattr(owner, name, wrapper)


enter("start")
staged(bake, "bake_grids", lambda p, *a: f"walk, light, deposit and merge at {p.grid.voxel_size_m:.0f} m")
staged(vdb, "prune_thresholds", "prune thresholds")
staged(vdb, "write_grids", "write: OpenVDB grids, file, check")
staged(voxels.SparseGrids, "vertical_columns_rayleigh", "stats: column brightness")
threading.Thread(target=sample, daemon=True).start()
params = AuroraParams.from_dict(json.loads(sys.argv[2]))
with tempfile.TemporaryDirectory() as folder:
    start, cpu = time.perf_counter(), time.process_time()
    try:
        baked, stats = bake.bake_fitting(params, lambda p: Path(folder) / f"{p.grid.voxel_size_m:.3f}.vdb")
        fallback = stats["fallback"]
        out = {"seconds": time.perf_counter() - start, "bake_cpu_s": time.process_time() - cpu,
               "voxel_baked_m": baked.grid.voxel_size_m, "rungs": fallback["rungs"] if fallback else 0,
               "message": fallback["message"] if fallback else None, "write_s": stats["seconds"]["write"],
               "peak_rss_mb": (_hwm_mb() or 0.0) + worker_peak[0], "pool_mb": stats["grid_capacity_mb"],
               "pool_used_mb": stats["grid_used_mb"],
               "process_peak_rss_mb": _hwm_mb(), "workers_peak_rss_mb": worker_peak[0],
               "workers_reported_peak_mb": stats["workers_peak_rss_mb"],
               "blocks": stats["blocks"], "points": stats["points"], "workers": stats["workers"]}
    except GridMemoryError as error:
        out = {"refused": str(error), "seconds": time.perf_counter() - start}
enter("end")
time.sleep(0.02)
out["memory_limit_mb"] = bake.FIT_MEMORY_LIMIT_MB
out["stages"] = [{k: round(v) if isinstance(v, float) else v for k, v in row.items()} for row in stages
                 if row["stage"] != "end" and row["together_mb"] > 0]
out["peak_together_mb"] = max(row["together_mb"] for row in out["stages"])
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
        for line, seen in enumerate(keys_per_line):
            seen.update(keys[other.line_keys(line)].tolist())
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


MARK_BEGIN, MARK_END = "<!-- camera-fit:begin -->", "<!-- camera-fit:end -->"
LINE_NAMES = ("427.8", "557.7", "630.0")


def markdown(data: dict) -> str:
    """The docs section: each frame's bake, what is resident stage by stage, the blocks per line."""
    f, m = data["figures"], data["machine"]
    widths = sorted(f["widths"].items(), key=lambda item: int(item[0]))
    rows, stages, lines = [], [], []
    for width, row in widths:
        b = row["bake"]
        if "refused" in b:
            rows.append(f"| {width} px | {row['voxel_asked_m']:.0f} m | refused | | {b['seconds']:.1f} | | | |")
            continue
        # Records before 2026-12-24 hold the pool's capacity only.
        pool = f"{b['pool_used_mb']:.0f} / {b['pool_mb']:.0f}" if "pool_used_mb" in b else f"— / {b['pool_mb']:.0f}"
        rows.append(
            f"| {width} px | {row['voxel_asked_m']:.0f} m × {row['along_field']:g} | {b['voxel_baked_m']:.0f} m | "
            f"{b['rungs']} | {b['seconds']:.1f} | {pool} | {b['peak_rss_mb']:.0f} "
            f"({b['process_peak_rss_mb']:.0f} + {b['workers_peak_rss_mb']:.0f}) | {b['peak_together_mb']:.0f} |"
        )
        stages.append(f"\n{width} px, stage by stage (MB resident, most while the stage ran):\n")
        stages.append("| stage | bake process | workers | together |\n|---|---|---|---|")
        stages += [
            f"| {s['stage']} | {s['process_mb']} | {s['workers_mb']} | {s['together_mb']} |" for s in b["stages"]
        ]
        if "lines" in row:
            ln = row["lines"]
            lines.append(
                f"- {width} px at {row['voxel_asked_m']:.0f} m: "
                + " / ".join(f"{n} nm {k}" for n, k in zip(LINE_NAMES, ln["blocks_per_line"]))
                + f" of {ln['blocks_union']} block positions: {ln['pool_mb_per_line']:.0f} MB of blocks where one "
                f"pool shared by the lines would hold {ln['pool_mb_shared']:.0f} MB ({ln['saving']:.0%} less)."
            )
    load = m["load_average_1min"]
    busy = (load or 0) > 0.5 * (m["cpus"] or 1)
    return "\n".join(
        [
            MARK_BEGIN,
            "## Memory at the camera's own voxels (960×540 and 1920×1080)",
            "",
            f"Regenerate with `{data['command']}` ({data['date']}, load average {load} on {m['cpus']} cores"
            + ("; other work shared the machine, so the seconds are inflated" if busy else "")
            + "). The default preset at the `make render` camera's own voxels (⅔ of a pixel footprint across, "
            "4× along B), baked as *Final* bakes it: `physics.bake.bake_fitting` under "
            f"`FIT_MEMORY_LIMIT_MB` = {widths[0][1]['bake']['memory_limit_mb']:g} MB of grids, a quarter-octave "
            "rung coarser after each refusal, with 2 workers, in a fresh process. **peak** is the bake process's "
            "high-water mark plus its largest worker's (sampled; each over the whole bake, refused attempts "
            "included); "
            "**at once** is the most the bake process and its workers held together, sampled every 5 ms. "
            "**pool MB**: the grids' blocks in use / the pool as allocated (it grows ahead of use), key tables "
            "included (`physics.bake.grid_memory_mb`).",
            "",
            "| frame | voxel asked | voxel baked | rungs | seconds | pool MB used / capacity | peak MB (process + worker) "
            "| at once MB |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
            *stages,
            "",
            "What is resident: the bake process holds the pool of one-line 8³ blocks (each line only the "
            "blocks it lights), the task grids the workers send back while they wait to be merged in task "
            "order; while it writes, OpenVDB's copy of the grids grows as the pool shrinks (since 2026-12-25 the "
            "write drains the pool, `physics.voxels.SparseGrids.drain`; before, both were whole at once). Each "
            "worker holds its task's grids (a fixed run of beams along the sheet, so at fine voxels a large "
            "share of the bake's blocks) and its walk's work arrays; after the merge the workers give their "
            "task grids back. The column statistics (now before the write) and the prune thresholds read the pool "
            "a few blocks at a time.",
            "",
            "Blocks per line at the voxel asked (`--lines`; every task's blocks counted):",
            "",
            *lines,
            MARK_END,
        ]
    )


def write_doc(data: dict) -> None:
    doc = REPO / "docs" / "performance.md"
    body = doc.read_text(encoding="utf-8")
    if MARK_BEGIN not in body:
        body = body.rstrip("\n") + "\n\n" + MARK_BEGIN + "\n" + MARK_END + "\n"
    body = body[: body.index(MARK_BEGIN)] + markdown(data) + body[body.index(MARK_END) + len(MARK_END) :]
    doc.write_text(body, encoding="utf-8")
    print(f"wrote {doc}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--widths", default="960,1920")
    parser.add_argument("--lines", action="store_true", help="count the blocks each line lights")
    parser.add_argument("--doc-only", action="store_true", help="rewrite the docs section from the JSON")
    args = parser.parse_args(argv)
    if args.doc_only:
        write_doc(json.loads((REPO / "bench" / "results" / "camera_fit.json").read_text(encoding="utf-8")))
        return 0
    from physics.camera import along_field_for_voxel, pixel_angle_rad, voxel_size_for_camera
    from physics.params import load_preset, with_overrides

    context = machine()
    base = load_preset("folded_curtain")
    rows = {}
    for width in (int(w) for w in args.widths.split(",")):
        voxel = voxel_size_for_camera(base, CAMERA_M, pixel_angle_rad(LENS_MM, SENSOR_MM, width))
        along = along_field_for_voxel(voxel)  # as Voxel Size from Camera makes it (physics.edits)
        params = with_overrides(base, {"grid.voxel_size_m": voxel, "grid.along_field": along})
        row = {"voxel_asked_m": voxel, "along_field": along, "bake": fitted_bake(params)}
        print(f"{width} px: camera voxel {voxel:.0f} m x {along:g} along B: {row['bake']}", flush=True)
        if args.lines:
            row["lines"] = line_blocks(params)
            print(f"  blocks per line {row['lines']}", flush=True)
        rows[str(width)] = row
    path = record("camera_fit", {"preset": "folded_curtain", "widths": rows}, context=context)
    write_doc(json.loads(path.read_text(encoding="utf-8")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
