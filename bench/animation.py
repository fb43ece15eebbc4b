# SPDX-License-Identifier: GPL-3.0-or-later
"""Animation benchmarks: per-frame bake time, a 240-frame preview sequence, memory, render per frame.

    .venv/bin/python bench/animation.py            # all, writes bench/results/animation.json
    .venv/bin/python bench/animation.py --write    # and the "Animation" section of docs/performance.md
    make bench-animation                            # the same, with --write

-   **per frame**: seconds to bake one frame of ``drifting_arc`` (curls travelling at 8.5 km/s:
    every frame is a new bake) at preview (4× voxels) and final quality, in real time (24 fps,
    1/48 s exposure: one instant per frame) and in time-lapse (10 s frames, 8 s exposure: the
    exposure blur takes one instant per voxel the curls travel);
-   **240 frames at preview quality** (10 s of real time at 24 fps, the seed's kind of
    animation): one process and ``--workers`` processes (frames in parallel), and the resident
    memory of the baking process after every frame (it must stay flat: one frame's grids at a
    time);
-   **render per frame**: Cycles time per frame of the default animated scene (``render.py
    --preset drifting_arc --frames``, preview bake, small image) from its stage lines.

The frames are baked into a temporary folder, so nothing is reused between runs.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from physics import timeline  # noqa: E402
from physics.params import load_preset  # noqa: E402
from physics.quality import at_quality  # noqa: E402

PRESET = "drifting_arc"
MARK_BEGIN, MARK_END = "<!-- animation:begin -->", "<!-- animation:end -->"
TIME_LAPSE = timeline.TimeModel(mode="time_lapse", interval_s=10.0, exposure_s=8.0)
REAL_TIME = timeline.TimeModel(mode="real_time", fps=24.0, exposure_s=1.0 / 48.0)


def _load() -> float:
    """1-minute load average (0 where the platform has none): how busy the machine was."""
    return round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else 0.0


def _rss_mb() -> float:
    """Current resident set size of this process, MB (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError):
        return 0.0


def _jobs(quality: str, frames: range, folder: Path, model: timeline.TimeModel) -> list:
    base = at_quality(load_preset(PRESET), quality)
    # The object carries the drift (add-on default); curls travel, the exposure blurs them.
    params = {f: timeline.frame_params(base, f, model, blur_drift=False) for f in frames}
    return timeline.plan_sequence(params, folder, fingerprint="bench")


def per_frame(quality: str, n: int, model: timeline.TimeModel) -> dict:
    from physics.motion import time_samples

    with tempfile.TemporaryDirectory() as tmp:
        jobs = _jobs(quality, range(1, n + 1), Path(tmp), model)
        stats = timeline.bake_sequence(jobs)
    seconds = sorted(stats["per_frame"].values())
    return {
        "quality": quality,
        "mode": model.mode,
        "exposure_s": model.exposure_s,
        "frames": n,
        "seconds_per_frame_median": seconds[len(seconds) // 2],
        "seconds_per_frame": seconds,
        "voxel_size_m": jobs[0].params.grid.voxel_size_m,
        "time_samples": time_samples(jobs[0].params),
    }


def sequence(n: int, workers: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        jobs = _jobs("PREVIEW", range(1, n + 1), Path(tmp), REAL_TIME)
        rss = []
        t0 = time.perf_counter()
        if workers <= 1:
            stats = timeline.bake_sequence(
                jobs, progress=lambda s: rss.append((s["done"], _rss_mb())) if s["frame_fraction"] == 0.0 else None
            )
        else:
            stats = timeline.bake_sequence(jobs, workers=workers)
        seconds = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in Path(tmp).iterdir())
    out = {
        "frames": n,
        "workers": workers,
        "seconds": seconds,
        "seconds_per_frame": seconds / n,
        "baked": len(stats["baked"]),
        "disk_mb": size / 1e6,
    }
    if rss:
        by_frame = {}
        for done, mb in rss:
            by_frame[done] = mb
        values = [by_frame[k] for k in sorted(by_frame)]
        out["rss_mb"] = {
            "after_1": values[min(1, len(values) - 1)],
            "after_10": values[min(10, len(values) - 1)],
            "after_all": values[-1],
            "max": max(values),
        }
    return out


def render_per_frame(frames: int = 3) -> dict:
    """Cycles seconds per frame of the default animated scene (render.py stage lines)."""
    with tempfile.TemporaryDirectory() as tmp:
        sys.path.insert(0, str(REPO / "scripts"))
        import build_extension

        cmd = [
            sys.executable,
            str(REPO / "scripts" / "render.py"),
            "--extension",
            str(build_extension.zip_path()),
            "--preset",
            PRESET,
            "--quality",
            "preview",
            "--frames",
            f"1-{frames}",
            "--resolution",
            "240x135",
            "--samples",
            "16",
            "--output",
            str(Path(tmp) / "anim.png"),
            "--workers",
            "1",
        ]
        env = dict(os.environ, BLENDER_USER_RESOURCES=tempfile.mkdtemp(prefix="aurora-bench-user-"))
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    if done.returncode != 0:
        return {"error": (done.stderr or done.stdout).strip()[-500:]}
    stages = dict(re.findall(r"\[render.py\] (.+?): ([0-9.]+) s", done.stdout))
    render = next((float(v) for k, v in stages.items() if k.startswith("render frames")), None)
    bake = next((float(v) for k, v in stages.items() if k.startswith("bake animation")), None)
    return {
        "frames": frames,
        "resolution": "240x135",
        "samples": 16,
        "render_seconds": render,
        "render_seconds_per_frame": render / frames if render else None,
        "sequence_bake_seconds": bake,
    }


def markdown(results: dict) -> str:
    pf = results["per_frame"]
    seq = results["sequence"]
    lines = [
        MARK_BEGIN,
        "## Animation: per-frame bakes, a 240-frame sequence, memory, render",
        "",
        f"`{PRESET}` (curls travelling at 8.5 km/s: every frame is a new bake; drift carried by the "
        "object) baked by `physics.timeline.bake_sequence`, by `make bench-animation` "
        f"({results['machine']}).",
        "",
        "| bake | time | exposure | instants | voxel | frames | seconds per frame (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in pf:
        lines.append(
            f"| {row['quality'].lower()} | {row['mode'].replace('_', ' ')} | {row['exposure_s']:.3g} s | "
            f"{row['time_samples']} | {row['voxel_size_m']:g} m | {row['frames']} | "
            f"{row['seconds_per_frame_median']:.2f} |"
        )
    lines += [
        "",
        "| sequence (preview, real time 24 fps) | processes | total s | s per frame | disk | "
        "RSS after 1 / 10 / all frames |",
        "|---|---|---|---|---|---|",
    ]
    for row in seq:
        rss = row.get("rss_mb")
        memory = f"{rss['after_1']:.0f} / {rss['after_10']:.0f} / {rss['after_all']:.0f} MB" if rss else "—"
        lines.append(
            f"| {row['frames']} frames | {row['workers']} | {row['seconds']:.1f} | "
            f"{row['seconds_per_frame']:.2f} | {row['disk_mb']:.0f} MB | {memory} |"
        )
    r = results.get("render") or {}
    if r.get("render_seconds_per_frame"):
        lines += [
            "",
            f"Render of the default animated scene (`render.py --preset {PRESET} --quality preview "
            f"--frames 1-{r['frames']}`, {r['resolution']}, {r['samples']} samples, Cycles CPU): "
            f"{r['render_seconds_per_frame']:.1f} s per frame; its sequence bake "
            f"{r['sequence_bake_seconds']:.1f} s.",
        ]
    elif r.get("error"):
        lines += ["", f"Render per frame: not measured ({r['error'][:200]})."]
    for blur in sorted((REPO / "bench" / "results").glob("volume_motion_blur_*.json")):
        b = json.loads(blur.read_text())
        lines += [
            "",
            "**Object motion blur of volumes** (`bench/volume_motion_blur.py`, Blender "
            f"{b['blender']}): a blob moving {b['move_per_frame_m']:g} m per frame, shutter 1 frame, "
            f"grows its along-motion variance by {b['measured_variance_growth_m2']:.2f} m² "
            f"(a box of that width: {b['expected_variance_growth_m2']:.2f} m², ratio "
            f"{b['blur_ratio']:.2f}), light kept. Cycles' object motion blur "
            f"{'does' if b['object_motion_blur_blurs_volumes'] else 'does not'} blur volume objects, "
            "so keyframed drift is blurred by Cycles (shutter = exposure / seconds per frame) and the "
            "bakes keep the sheet in its own frame; curls, pulsation and flicker are averaged into "
            "the grids (Cycles cannot blur them).",
        ]
    lines += [
        "",
        "Per-frame memory: one frame's grids at a time (the RSS column); the frame worker "
        "processes each hold one frame too.",
    ]
    lines += ["", MARK_END]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="update docs/performance.md")
    parser.add_argument("--frames", type=int, default=240, help="frames of the preview sequence (default 240)")
    parser.add_argument("--workers", type=int, default=2, help="processes of the parallel sequence (default 2)")
    parser.add_argument("--no-render", action="store_true", help="skip the render-per-frame measurement")
    parser.add_argument(
        "--from-json", action="store_true", help="measure nothing: write the section from bench/results/animation.json"
    )
    args = parser.parse_args()
    out = REPO / "bench" / "results" / "animation.json"
    if args.from_json:
        return _write(markdown(json.loads(out.read_text())))
    load_start = _load()
    results = {
        "preset": PRESET,
        "per_frame": [
            per_frame("PREVIEW", 5, REAL_TIME),
            per_frame("FINAL", 3, REAL_TIME),
            per_frame("PREVIEW", 2, TIME_LAPSE),
        ],
        "sequence": [sequence(args.frames, 1), sequence(args.frames, args.workers)],
    }
    results["render"] = None if args.no_render else render_per_frame()
    load_end = _load()
    results["load_average_1min"] = [load_start, load_end]
    cores = os.cpu_count() or 1
    busy = max(load_start, load_end) > 0.5 * cores
    results["machine"] = (
        f"{cores} cores, 1-min load average {load_start:.1f} at the start and {load_end:.1f} at the end"
        + (": other jobs shared the machine, timings inflated" if busy else ": idle")
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    text = markdown(results)
    print(text)
    return _write(text) if args.write else 0


def _write(text: str) -> int:
    """Put ``text`` into docs/performance.md between the animation markers (appended if absent)."""
    path = REPO / "docs" / "performance.md"
    old = path.read_text(encoding="utf-8")
    if MARK_BEGIN in old:
        new = old[: old.index(MARK_BEGIN)] + text + old[old.index(MARK_END) + len(MARK_END) :]
    else:
        new = old.rstrip("\n") + "\n\n" + text + "\n"
    path.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
