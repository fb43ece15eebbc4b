# SPDX-License-Identifier: GPL-3.0-or-later
"""Cycles' ray-marching step through the aurora volume: render time against noise and bias.

Cycles marches an emission-only volume in steps of ``Volume.render.step_size`` (0: automatic,
"from the voxel size"). On the camera-fitted field-aligned grids that ``make render`` bakes
(256 m across B, 1024 m along it, rotated to the field) Cycles' automatic step is far shorter
than any voxel edge, and the 960×540 frame took about 38 s a sample. This bench renders the
``make render`` scene (``scripts/render.py`` at its defaults, 1 sample, to build and bake it) in
two horizontal bands of the frame, the aurora (with sky and stars) and the foreground (trees and
snow the aurora lights), at steps of 1, 1.5, 2, 3 and 4 times the grids' finest voxel edge, and
Cycles' automatic step in the aurora band, each twice with different seeds. For each it records
the seconds, the noise (relative L2 of one render, from the two seeds' difference:
sqrt(mean|A−B|²/2) / mean), the mean's departure from the finest explicit step's mean (bias,
with its own noise), and the cost at equal noise, seconds × noise², relative to the finest step.

Usage: ``python bench/volume_step.py [--samples 8] [--write]``; ``--write`` also regenerates the
``volume-step`` section of docs/performance.md. Writes ``bench/results/volume_step.json``.
Needs the extension built (``make extension``); installs it into a temporary user folder.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "performance.md"
BEGIN, END = "<!-- volume-step:begin -->", "<!-- volume-step:end -->"
FACTORS = (1.0, 1.5, 2.0, 3.0, 4.0)
"""Steps tried, in units of the grids' finest voxel edge (0 stands for Cycles' automatic step)."""
BANDS = {"aurora": (150, 280), "foreground": (300, 540)}
"""Rows (from the top of the 960×540 frame) of each band rendered: the aurora band holds the
curtain, sky and stars; the foreground the forest and the snow it lights."""


def build_scene(folder: Path) -> Path:
    """The ``make render`` scene, baked (render.py at its defaults, one sample); its .blend."""
    subprocess.run(
        [sys.executable, str(REPO / "scripts" / "build_extension.py")], cwd=REPO, check=True, capture_output=True
    )
    dist = max((REPO / "dist").glob("aurora_borealis-*.zip"))
    user = tempfile.mkdtemp(prefix="aurora-step-user-")
    subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "render.py"),
            "--extension",
            str(dist),
            "--samples",
            "1",
            "--output",
            str(folder / "aurora.png"),
        ],
        cwd=REPO,
        check=True,
        env={**os.environ, "BLENDER_USER_RESOURCES": user},
    )
    return folder / "aurora.blend"


def finest_edge_m(volume) -> float:
    """The grids' shortest voxel edge in object space (metres), from their index-to-object matrices."""
    volume.grids.load()
    return min(float(np.linalg.norm(np.array(grid.matrix_object)[:3, :3], axis=0).min()) for grid in volume.grids)


def render_band(scene, rows: tuple[int, int], seed: int, path: Path) -> tuple[np.ndarray, float]:
    """Linear RGB of the band's pixels and the render's seconds."""
    from render_speed import render

    height = scene.render.resolution_y
    settings = scene.render
    settings.use_border, settings.use_crop_to_border = True, True
    settings.border_min_x, settings.border_max_x = 0.0, 1.0
    settings.border_min_y, settings.border_max_y = (height - rows[1]) / height, (height - rows[0]) / height
    settings.image_settings.file_format = "OPEN_EXR"
    return render(scene, scene.cycles.samples, seed, path)


def measure(blend: Path, samples: int, folder: Path) -> dict:
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(blend))
    scene = bpy.context.scene
    scene.cycles.samples = samples
    volume = next(obj for obj in scene.objects if obj.type == "VOLUME").data
    edge = finest_edge_m(volume)
    rows = []
    for band, span in BANDS.items():
        settings = [*FACTORS, *((0.0,) if band == "aurora" else ())]
        reference_mean = None
        for factor in settings:
            volume.render.step_size = factor * edge
            # Object space: the step follows the grids if the object is scaled (0 stays automatic).
            volume.render.space = "OBJECT"
            a, seconds_a = render_band(scene, span, 1, folder / "a.exr")
            b, seconds_b = render_band(scene, span, 2, folder / "b.exr")
            mean = float(np.mean((a + b) / 2))
            noise = float(np.sqrt(np.mean((a - b) ** 2) / 2) / mean)
            if reference_mean is None:
                reference_mean = mean
            rows.append(
                {
                    "band": band,
                    "factor": factor,
                    "step_m": factor * edge,
                    "seconds": (seconds_a + seconds_b) / 2,
                    "noise": noise,
                    "mean": mean,
                    "mean_vs_finest": mean / reference_mean - 1.0,
                    # the mean of two renders' pixels: its own noise, from the per-pixel noise
                    "mean_noise": noise / np.sqrt(2 * a[..., 0].size),
                }
            )
            print(
                f"{band}: step {'auto' if factor == 0 else f'{factor:g} x'} ({factor * edge:.0f} m) "
                f"{rows[-1]['seconds']:.1f} s, noise {100 * noise:.2f} %, mean {100 * rows[-1]['mean_vs_finest']:+.2f} %",
                flush=True,
            )
        finest = next(r for r in rows if r["band"] == band and r["factor"] == FACTORS[0])
        for row in rows:
            if row["band"] == band:
                row["cost_at_equal_noise"] = (
                    row["seconds"] * row["noise"] ** 2 / (finest["seconds"] * finest["noise"] ** 2)
                )
    return {
        "edge_m": edge,
        "samples": samples,
        "size": [scene.render.resolution_x, scene.render.resolution_y],
        "bands": {k: list(v) for k, v in BANDS.items()},
        "rows": rows,
    }


def markdown(data: dict) -> str:
    f = data["figures"]
    lines = [
        "## Cycles' step through the aurora volume",
        "",
        f"Regenerate with `{data['command']}` ({data['date']}, load {data['machine']['load_average_1min']}; results in",
        "`bench/results/volume_step.json`). The `make render` scene (default preset at its camera's",
        f"field-aligned voxels, finest edge {f['edge_m']:.0f} m), two bands of the {f['size'][0]}×{f['size'][1]} frame at "
        f"{f['samples']} samples, each step twice",
        "with different seeds. *Noise*: one render's relative L2 from the seeds' difference. *Mean*: the band's mean",
        "against the finest explicit step's. *Cost at equal noise*: seconds × noise², relative to that step.",
        "",
        "| band | step | step m | seconds | noise | mean | cost at equal noise |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in f["rows"]:
        step = "automatic" if r["factor"] == 0 else f"{r['factor']:g} × edge"
        lines.append(
            f"| {r['band']} | {step} | {r['step_m']:.0f} | {r['seconds']:.1f} | {100 * r['noise']:.2f}% | "
            f"{100 * r['mean_vs_finest']:+.2f}% (±{100 * r['mean_noise']:.2f}%) | {r['cost_at_equal_noise']:.2f} |"
        )
    lines.append("")
    return "\n".join(lines) + "\n"


def write_doc(data: dict) -> None:
    from report import upsert_section

    DOC.write_text(upsert_section(DOC.read_text(encoding="utf-8"), BEGIN, END, markdown(data)), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=8, help="Cycles samples per render (default 8)")
    parser.add_argument("--write", action="store_true", help="also regenerate the docs/performance.md section")
    parser.add_argument("--doc-only", action="store_true", help="regenerate the docs section from the record")
    args = parser.parse_args(argv)
    import results

    if not args.doc_only:
        if args.samples < 1:
            parser.error(f"--samples {args.samples} is out of range; valid: 1 or more")
        folder = Path(tempfile.mkdtemp(prefix="aurora-step-"))
        context = results.machine()
        figures = measure(build_scene(folder), args.samples, folder)
        context["load_average_1min_end"] = round(os.getloadavg()[0], 2)
        results.record("volume_step", figures, context=context)
    if args.write or args.doc_only:
        write_doc(results.load("volume_step"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
