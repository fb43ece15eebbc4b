# SPDX-License-Identifier: GPL-3.0-or-later
"""Voxel size against image error without render noise: is the camera-derived voxel enough?

The default preset seen by the default scene's camera (at 2 m, 16 mm lens on a 36 mm sensor,
pitched 24° up, looking north), at one or more image widths. For every voxel size the aurora is
baked into grids (``physics.bake.bake_grids``, the bake's own chain) and imaged with
``physics.lineofsight.splat_image_rayleigh``: the box-filtered pixel integral of the trilinear
field Cycles samples, on a lattice of a quarter of the nearest pixel footprint, every lattice
point spread by the same small Gaussian (σ = 0.15 of that footprint) in every image, so that no
image is favoured. The three lines are combined into display-linear RGB with the add-on
material's weights (line colour × radiance factor). What is measured:

-   **voxel error**: the systematic part of ``‖I_v − I_ref‖ / ‖I_ref‖`` (relative L2 over all
    pixels and channels), the reference being ``--reference-m`` (250 m). Render noise is absent
    by construction; the beams' Monte Carlo noise is removed with two independent beam streams
    A and B (same sheets, other beams and diffusion draws): with ``Δ_S = I_v,S − I_ref,S``,
    ``bias² = ‖(Δ_A + Δ_B)/2‖² − ‖Δ_A − Δ_B‖²/4``. The ± is a jackknife over 16 image strips.
-   **beam noise**: ``‖I_A − I_B‖ / (√2 ‖Ī‖)``, one stream's own noise at ``--per-point`` beams:
    what more beams (not a finer voxel) would remove.
-   **bake seconds**: ``physics.bake.bake`` (with the pruned .vdb write, as the add-on runs it)
    at the preset's own beam count, one core for the numpy work.

Prints one table per width and, with ``--write``, puts them into ``docs/performance.md`` (the
section between the ``voxel-error`` markers).

Usage: ``python bench/voxel_error.py [--widths 120,240] [--per-point 4] [--write]``
(``make bench-voxel``; about 35 minutes on two cores with the defaults).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core

import argparse  # noqa: E402
import contextlib  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from physics import bake as physics_bake  # noqa: E402
from physics import beams as physics_beams  # noqa: E402
from physics.camera import (  # noqa: E402
    DEFAULT_PIXELS_PER_VOXEL,
    nearest_emission_distance_m,
    pixel_angle_rad,
    voxel_size_for_camera,
)
from physics.constants import LINES  # noqa: E402
from physics.lineofsight import camera_basis, splat_image_rayleigh  # noqa: E402
from physics.params import load_preset, with_overrides  # noqa: E402
from physics.rgb import line_colours, photon_radiance_factor  # noqa: E402

CAMERA_M = (0.0, 0.0, 2.0)
PITCH_DEG, LENS_MM, SENSOR_MM = 24.0, 16.0, 36.0
"""The camera of the recorded voxel-error figures: the scene's default before the landscape's
camera presets (aurora_addon.landscape.CAMERA_PRESETS; its 14 mm at 22° is a little wider)."""

PIXELS_PER_VOXEL = (0.25, DEFAULT_PIXELS_PER_VOXEL, 0.7, 1.0)
"""Camera-derived voxel edges measured, in pixel footprints (the add-on's default among them)."""

LATTICE_PER_FOOTPRINT = 4
"""Lattice points per nearest pixel footprint (the splat's sampling); blur σ = 0.6 lattice."""

STRIPS = 16
MARK_BEGIN, MARK_END = "<!-- voxel-error:begin -->", "<!-- voxel-error:end -->"


def rgb_weights() -> np.ndarray:
    """(line, channel) weights turning per-line rayleighs into the material's linear RGB."""
    return np.array([line_colours()[i] * photon_radiance_factor(line) for i, line in enumerate(LINES)])


@contextlib.contextmanager
def with_stream(stream: int):
    """Beams and diffusion draws from independent stream ``stream`` (0: the bake's own)."""
    saved = physics_beams.SPAWN_BEAMS, physics_bake._SPAWN_SPREAD
    # Only the spawn keys of the beam walk and of the diffusion draws change: the sheets' start
    # points and the correlated depth noise (the form) stay the same.
    physics_beams.SPAWN_BEAMS = saved[0] + 1000 * stream
    physics_bake._SPAWN_SPREAD = saved[1] + 1000 * stream
    try:
        yield
    finally:
        physics_beams.SPAWN_BEAMS, physics_bake._SPAWN_SPREAD = saved


def image(params, width: int, stream: int, footprint_m: float) -> np.ndarray:
    height = round(width * 9 / 16)
    forward, up = camera_basis(PITCH_DEG)
    with with_stream(stream):
        grids, _ = physics_bake.bake_grids(params)
    lattice = footprint_m / LATTICE_PER_FOOTPRINT
    per_line = splat_image_rayleigh(
        grids, CAMERA_M, width, height, LENS_MM, SENSOR_MM, forward, up, lattice_m=lattice, blur_m=0.6 * lattice
    )
    return per_line @ rgb_weights()


def strips(a: np.ndarray) -> np.ndarray:
    """Per-strip sums of squares of an (H, W, 3) image over STRIPS column strips."""
    return np.array([float((s**2).sum()) for s in np.array_split(a, STRIPS, axis=1)])


def voxel_error(images_v, images_ref) -> tuple[float, float]:
    """(systematic relative L2 error, jackknife standard error) from two streams each."""
    d_a, d_b = images_v[0] - images_ref[0], images_v[1] - images_ref[1]
    signal = strips(d_a + d_b) / 4.0 - strips(d_a - d_b) / 4.0
    norm = strips(0.5 * (images_ref[0] + images_ref[1]))

    def estimate(keep):
        return math.sqrt(max(signal[keep].sum(), 0.0) / norm[keep].sum())

    full = estimate(np.ones(STRIPS, dtype=bool))
    leave = np.array([estimate(np.arange(STRIPS) != k) for k in range(STRIPS)])
    se = math.sqrt((STRIPS - 1) / STRIPS * ((leave - leave.mean()) ** 2).sum())
    return full, se


def beam_noise(images) -> float:
    mean = 0.5 * (images[0] + images[1])
    return float(np.linalg.norm(images[0] - images[1]) / (math.sqrt(2.0) * np.linalg.norm(mean)))


def bake_seconds(params) -> float:
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        physics_bake.bake(params, Path(folder) / "aurora.vdb")
        return time.perf_counter() - start


def study(preset, width: int, per_point: int, reference_m: float, timings: dict) -> tuple[list[tuple], float]:
    base = load_preset(preset)
    angle = pixel_angle_rad(LENS_MM, SENSOR_MM, width)
    footprint_m = nearest_emission_distance_m(base, CAMERA_M) * angle
    labels = {reference_m: "reference"}
    for pixels in PIXELS_PER_VOXEL:
        size = voxel_size_for_camera(base, CAMERA_M, angle, pixels_per_voxel=pixels)
        if size != reference_m:
            default = " (default)" if pixels == DEFAULT_PIXELS_PER_VOXEL else ""
            labels[size] = f"camera, {pixels:.2g} px{default}"
    camera_m = voxel_size_for_camera(base, CAMERA_M, angle)
    images = {}
    for size in sorted(labels):
        params = with_overrides(base, {"grid.voxel_size_m": size, "beams.per_point": per_point})
        start = time.perf_counter()
        images[size] = [image(params, width, stream, footprint_m) for stream in (0, 1)]
        if size not in timings:
            timings[size] = bake_seconds(with_overrides(base, {"grid.voxel_size_m": size}))
        print(
            f"  {width} px, {size:7.1f} m: imaged in {time.perf_counter() - start:5.1f} s, bake {timings[size]:6.2f} s",
            flush=True,
        )
    rows = []
    for size in sorted(labels):
        error, se = voxel_error(images[size], images[reference_m]) if size != reference_m else (0.0, 0.0)
        rows.append(
            (
                labels[size],
                size,
                size / footprint_m,
                timings[size],
                timings[reference_m] / timings[size],
                error,
                se,
                beam_noise(images[size]),
            )
        )
    return rows, camera_m


def table(width: int, rows) -> str:
    height = round(width * 9 / 16)
    lines = [
        f"**{width}×{height} px**\n",
        "| voxel | edge m | edge / footprint | bake s | speed-up vs reference | voxel error | "
        "beam noise (one stream) |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {label} | {size:.0f} | {ratio:.2f} | {seconds:.2f} | {speed:.1f}× | {error:.2%} ± {se:.2%} | {noise:.1%} |"
        for label, size, ratio, seconds, speed, error, se, noise in rows
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--widths", default="120,240")
    parser.add_argument("--per-point", type=int, default=4, help="beams per start point of the imaged bakes")
    parser.add_argument("--reference-m", type=float, default=250.0)
    parser.add_argument("--write", action="store_true", help="update docs/performance.md")
    args = parser.parse_args(argv)
    timings: dict[float, float] = {}
    parts = []
    verdicts = []
    for width in (int(w) for w in args.widths.split(",")):
        rows, camera_m = study(args.preset, width, args.per_point, args.reference_m, timings)
        text = table(width, rows)
        print(text, flush=True)
        parts.append(text + "\n")
        _, _, _, _, speed, error, se, _ = next(r for r in rows if r[1] == camera_m)
        met = speed >= 3.0 and error + 2 * se < 0.02
        verdicts.append(
            f"{width} px: camera-derived {camera_m:.0f} m, {speed:.1f}× faster than "
            f"{args.reference_m:g} m, voxel error {error:.2%} ± {se:.2%}: "
            f"{'met' if met else 'not met'}"
        )
    for line in verdicts:
        print(line)
    if args.write:
        body = f"""{MARK_BEGIN}
## Voxel size against image error, without render noise

Regenerate with `make bench-voxel` (`bench/voxel_error.py`); numbers from its last run on this
machine. Default preset, the default scene's camera; each bake imaged by
`physics.lineofsight.splat_image_rayleigh` (the deterministic box-filtered pixel integral of the
trilinear field Cycles samples, on a lattice of ¼ of the nearest pixel footprint, the same
σ = 0.15-footprint splat in every image), lines combined with the material's RGB weights.
**Voxel error**: the systematic relative L2 difference from the {args.reference_m:g} m reference, with the
beams' Monte Carlo noise removed by two independent beam streams (± a jackknife over {STRIPS} image
strips). **Beam noise**: one stream's own noise at {args.per_point} beams per start point, which more beams, not smaller voxels,
remove. **Bake s**: `physics.bake.bake` with the .vdb write at the preset's beam count.

{chr(10).join(parts)}
Target "camera-derived voxels bake ≥ 3× faster than a fixed fine size at < 2 % image error"
(error + 2 standard errors < 2 %):

{chr(10).join("- " + v for v in verdicts)}
{MARK_END}"""
        path = REPO / "docs" / "performance.md"
        text = path.read_text(encoding="utf-8")
        if MARK_BEGIN in text:
            text = text[: text.index(MARK_BEGIN)] + body + text[text.index(MARK_END) + len(MARK_END) :]
        else:
            text = text.rstrip("\n") + "\n\n" + body + "\n"
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
