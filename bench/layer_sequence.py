# SPDX-License-Identifier: GPL-3.0-or-later
"""A drifting-arc sequence rendered with the aurora layer against full Cycles frames.

Runs ``scripts/render.py`` twice on the ``drifting_arc`` preset (the motion session's VDB sequence
with drift keyframes), at ``--size`` over ``--frames``: once with ``--aurora-layer`` (one Cycles
scene pass for the static scene, then the layer of every frame composited), once as full Cycles
frames over the first ``--cycles-frames`` frames only, extrapolated per frame to the whole range
(Cycles costs the same every frame). Both runs' bakes are left out of the comparison (the same
work for both); every other stage that ``render.py`` times is summed. Writes
``bench/results/layer_sequence.json`` and its lines in the ``aurora-layer`` section of
``docs/performance.md``.

Usage: ``python bench/layer_sequence.py [--frames 48] [--size 960x540] [--quality preview]``
(``make bench-layer``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULT = REPO / "bench" / "results" / "layer_sequence.json"
STAGE = re.compile(r"^\[render\.py\] (?P<name>.+): (?P<seconds>[0-9.]+) s$")


def run(args: list[str], user: str) -> dict[str, float]:
    command = [sys.executable, str(REPO / "scripts" / "render.py"), *args]
    result = subprocess.run(
        command,
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
        env={**os.environ, "BLENDER_USER_RESOURCES": user},
    )
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}")
    stages = {}
    for line in result.stdout.splitlines():
        match = STAGE.match(line.strip())
        if match and match["name"] != "total":
            stages[match["name"]] = stages.get(match["name"], 0.0) + float(match["seconds"])
    return stages


def rendering(stages: dict[str, float]) -> float:
    """Seconds of everything but setup, bakes and the final save."""
    return sum(s for name, s in stages.items() if not name.startswith(("setup", "bake", "save")))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=48)
    parser.add_argument("--cycles-frames", type=int, default=2)
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--quality", default="preview", choices=("preview", "final"))
    args = parser.parse_args(argv)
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
    ]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    layer = run(
        [*common, "--aurora-layer", "--frames", f"1-{args.frames}", "--output", str(folder / "layer" / "f.png")],
        tempfile.mkdtemp(prefix="aurora-seq-user-"),
    )
    cycles = run(
        [*common, "--frames", f"1-{args.cycles_frames}", "--output", str(folder / "cycles" / "f.png")],
        tempfile.mkdtemp(prefix="aurora-seq-user-"),
    )
    layer_s = rendering(layer)
    cycles_per_frame = rendering(cycles) / args.cycles_frames
    figures = {
        "frames": args.frames,
        "size": args.size,
        "samples": args.samples,
        "quality": args.quality,
        "layer_seconds": layer_s,
        "layer_stages": layer,
        "cycles_frames_measured": args.cycles_frames,
        "cycles_seconds_per_frame": cycles_per_frame,
        "cycles_seconds_extrapolated": cycles_per_frame * args.frames,
        "speedup": cycles_per_frame * args.frames / layer_s,
        "scene_pass_once": any(name.startswith("Cycles scene pass, once") for name in layer),
    }
    load_end = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    RESULT.parent.mkdir(exist_ok=True)
    RESULT.write_text(
        json.dumps(
            {
                "benchmark": "layer_sequence",
                "command": "python bench/layer_sequence.py " + " ".join(argv or sys.argv[1:]),
                "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
                "machine": {
                    "cpus": os.cpu_count(),
                    "load_average_1min": None if load is None else round(load, 2),
                    "load_average_1min_end": None if load_end is None else round(load_end, 2),
                },
                "figures": figures,
            },
            indent=1,
            sort_keys=True,
        )
        + "\n"
    )
    print(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
