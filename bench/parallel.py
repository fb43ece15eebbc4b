# SPDX-License-Identifier: GPL-3.0-or-later
"""Every core: bake scaling over worker processes, bit-identity, and how fast a cancel lands.

For one preset (``--per-point`` beams per start point, so the bake is worth splitting) this
runs ``physics.bake.bake_grids`` with 1 and N workers and prints, per run, wall seconds, the
bake process's CPU seconds and each worker's CPU seconds. Wall-clock scaling needs an idle
machine; where other work shares the cores, the **CPU-time scaling** is the honest figure:
``CPU(1 worker) / max(worker CPU, parent CPU)`` with N workers, i.e. the speed-up an idle
machine with N cores would see (worker start-up, ~0.3 s once per session, left out). It then
checks that the grids are bit-identical, and times a cancel: ``bake`` with N workers is
cancelled at 30 % progress and the delay from the cancel flag to ``BakeCancelled`` is printed
(the modal operator's budget is 0.5 s).

Also runs the ``make render`` bake, the default preset at the camera default voxel (``--camera``:
256 m × 4 along B, one beam per point), the same way.

Usage: ``python bench/parallel.py [--preset folded_curtain] [--per-point 4] [--workers 2] [--write]``
(``make bench``); ``--write`` records ``bench/results/parallel.json`` and rewrites the section between
the ``parallel`` markers of ``docs/performance.md``; ``--doc-only`` rewrites it from the JSON.
"""

from __future__ import annotations

import os

# One core per process (as the bake's workers run): BLAS threads in the 1-worker bake would count
# several cores' CPU against one.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from results import RESULTS, machine, record  # noqa: E402

from physics import bake as physics_bake  # noqa: E402
from physics import parallel  # noqa: E402
from physics.camera import DEFAULT_ALONG_FIELD  # noqa: E402
from physics.params import load_preset, with_overrides  # noqa: E402

MARK_BEGIN, MARK_END = "<!-- parallel:begin -->", "<!-- parallel:end -->"
CAMERA_VOXEL_M = 256.0
"""The make-render camera's default voxel for the default preset (bench/converge.py's camera row)."""


def digest(grids) -> str:
    h = hashlib.sha256()
    for origin, ver in grids.blocks():
        h.update(origin.tobytes())
        h.update(ver.tobytes())
    return h.hexdigest()[:16]


def timed(params, workers: int):
    wall0, cpu0 = time.perf_counter(), time.process_time()
    grids, info = physics_bake.bake_grids(params, workers=workers)
    return grids, info, time.perf_counter() - wall0, time.process_time() - cpu0


def cancel_delay(params, workers: int) -> tuple[float, float]:
    """Seconds from the cancel flag (set at 30 % progress) to BakeCancelled, and the progress then."""
    flag = threading.Event()
    when = [0.0, 0.0]

    def progress(fraction, message):
        if fraction >= 0.3 and not flag.is_set():
            when[0], when[1] = time.perf_counter(), fraction
            flag.set()

    with tempfile.TemporaryDirectory() as folder:
        try:
            physics_bake.bake(params, Path(folder) / "a.vdb", workers=workers, progress=progress, cancel=flag.is_set)
        except physics_bake.BakeCancelled:
            return time.perf_counter() - when[0], when[1]
    raise RuntimeError("the bake finished before it was cancelled")


def measure(label: str, params, workers: int) -> dict:
    """1 and ``workers`` workers: wall, CPU of the bake process and of each worker, bit-identity, a cancel."""
    timed(params, workers)  # start the workers once (their start-up is not the bake's)
    rows = {}
    for n in (1, workers):
        grids, info, wall, cpu = timed(params, n)
        rows[n] = {
            "digest": digest(grids),
            "points": info["points"],
            "wall_s": wall,
            "bake_process_cpu_s": cpu,
            "worker_cpu_s": info["seconds"]["worker_cpu"],
        }
        print(
            f"{label}, {info['points']} points, {n} worker(s): wall {wall:.2f} s, bake process CPU {cpu:.2f} s, "
            f"worker CPU {', '.join(f'{c:.2f}' for c in info['seconds']['worker_cpu'])} s",
            flush=True,
        )
        del grids
    one, many = rows[1], rows[workers]
    critical = max(max(many["worker_cpu_s"]), many["bake_process_cpu_s"])
    delay, at = cancel_delay(params, workers)
    out = {
        "label": label,
        "workers": workers,
        "points": one["points"],
        "one_worker_cpu_s": one["bake_process_cpu_s"],
        "one_worker_wall_s": one["wall_s"],
        "bake_process_cpu_s": many["bake_process_cpu_s"],
        "worker_cpu_s": many["worker_cpu_s"],
        "wall_s": many["wall_s"],
        "cpu_scaling": one["bake_process_cpu_s"] / critical,
        "wall_scaling": one["wall_s"] / many["wall_s"],
        "bit_identical": one["digest"] == many["digest"],
        "cancel_at": at,
        "cancel_delay_s": delay,
    }
    print(
        f"CPU-time scaling, {workers} workers: {out['cpu_scaling']:.2f}x (wall-clock: {out['wall_scaling']:.2f}x); "
        f"bit-identical: {out['bit_identical']}; cancel at {at:.0%}: BakeCancelled after {delay:.3f} s (budget 0.5 s)",
        flush=True,
    )
    return out


def markdown(data: dict) -> str:
    f, m = data["figures"], data["machine"]
    rows = "\n".join(
        f"| {r['label']} | {r['points'] / 1e6:.1f} M | {r['one_worker_cpu_s']:.2f} | "
        f"{' + '.join(f'{c:.2f}' for c in r['worker_cpu_s'])} | {r['bake_process_cpu_s']:.2f} | "
        f"**{r['cpu_scaling']:.2f}×** | {r['one_worker_wall_s']:.1f} → {r['wall_s']:.1f} s ({r['wall_scaling']:.2f}×) | "
        f"{'yes' if r['bit_identical'] else '**no**'} | {r['cancel_delay_s']:.3f} s at {r['cancel_at']:.0%} |"
        for r in f["runs"]
    )
    return f"""{MARK_BEGIN}
## Every core

Regenerate with `{data["command"]}` (in `make bench`; {data["date"]}, load average
{m["load_average_1min"]} on {m["cpus"]} cores{": other work shared the machine, so read the CPU-time figures" if (m["load_average_1min"] or 0) > 0.5 * (m["cpus"] or 1) else ""}).
`physics.bake.bake_grids` with 1 and {f["runs"][0]["workers"]} worker processes (`physics.parallel`); **CPU-time
scaling** = CPU of the 1-worker bake / max(each worker's CPU, the bake process's CPU) with
{f["runs"][0]["workers"]}, the speed-up an idle machine with that many cores would see (worker start-up,
~0.3 s once per session, left out); the wall-clock figures need an idle machine. A cancel is set at
~30 % of a parallel `bake` and timed to `BakeCancelled` (the modal operator's budget is 0.5 s).

| bake | points | CPU, 1 worker s | worker CPU s | bake process CPU s | CPU-time scaling | wall | bit-identical | cancel |
|---|---|---|---|---|---|---|---|---|
{rows}

The bake process merges each task's grids as they arrive (tasks are runs of beams along the
sheet, so each holds its own stretch of blocks) and writes nothing here (`bake_grids`). A scaling
above the worker count comes from that merge: with 1 worker it runs in the one process and counts in
its CPU; with more it runs in the bake process beside the workers (its CPU is in its own column).
{MARK_END}"""


def write_doc(data: dict) -> None:
    doc = REPO / "docs" / "performance.md"
    body = doc.read_text(encoding="utf-8")
    body = body[: body.index(MARK_BEGIN)] + markdown(data) + body[body.index(MARK_END) + len(MARK_END) :]
    doc.write_text(body, encoding="utf-8")
    print(f"wrote {doc}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--per-point", type=int, default=4)
    parser.add_argument("--workers", type=int, default=max(2, os.cpu_count() or 2))
    parser.add_argument("--no-camera", action="store_true", help="leave out the camera-default bake")
    parser.add_argument("--write", action="store_true", help="record bench/results/parallel.json and the docs")
    parser.add_argument("--doc-only", action="store_true", help="rewrite the docs section from the JSON")
    args = parser.parse_args(argv)
    if args.doc_only:
        write_doc(json.loads((RESULTS / "parallel.json").read_text(encoding="utf-8")))
        return 0
    context = machine()
    if (context["load_average_1min"] or 0) > 0.5 * (context["cpus"] or 1):
        print(
            f"note: load average {context['load_average_1min']} on {context['cpus']} cores: wall-clock times are "
            "inflated by other work; read the CPU-time scaling"
        )
    base = load_preset(args.preset)
    runs = [
        measure(
            f"{args.preset}, {args.per_point} beams/point, preset voxel",
            with_overrides(base, {"beams.per_point": args.per_point}),
            args.workers,
        )
    ]
    if not args.no_camera:
        camera = {"grid.voxel_size_m": CAMERA_VOXEL_M, "grid.along_field": DEFAULT_ALONG_FIELD}
        runs.append(
            measure(
                f"{args.preset}, 1 beam/point, {CAMERA_VOXEL_M:.0f} m x {DEFAULT_ALONG_FIELD:g} along B (make render)",
                with_overrides(base, camera),
                args.workers,
            )
        )
    parallel.shutdown()
    if args.write:
        path = record("parallel", {"runs": runs}, context=context)
        write_doc(json.loads(path.read_text(encoding="utf-8")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
