# SPDX-License-Identifier: GPL-3.0-or-later
"""How much of the voxel-size image error is the reference's own render noise?

Renders the default preset at 240×135 with 250 m voxels twice (seeds 3 and 4) to measure the
reference's self-noise, then 500 m and camera-derived voxels with seed 3, at 32 and 128 samples
(fixed 250 m ray-marching step, as in ``render_speed.knob_study``). Prints relative RMS errors.

Usage: ``python bench/voxel_noise.py`` (several minutes; bpy needed).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import render_speed as bench  # noqa: E402  (sets up the isolated Blender user folder)


def render_with(voxel_m, samples, seed, camera=False):
    def setup(obj, _scene):
        if camera:
            obj.aurora.voxel_auto = True
        else:
            obj.aurora.voxel_size_m = voxel_m

    return bench.bake_and_render((240, 135), setup, samples, seed)[0]


def main() -> int:
    bench.install()
    for samples in (32, 128):
        reference = render_with(250.0, samples, 3)
        noise = bench.relative_rms(render_with(250.0, samples, 4), reference) / 2**0.5
        coarse = bench.relative_rms(render_with(500.0, samples, 3), reference)
        camera = bench.relative_rms(render_with(0.0, samples, 3, camera=True), reference)
        print(
            f"{samples:4d} spp: reference self-noise {noise:.4f}; 500 m vs reference {coarse:.4f}; "
            f"camera-derived vs reference {camera:.4f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
