# SPDX-License-Identifier: GPL-3.0-or-later
"""Cycles speed against error: the add-on's volume settings vs Blender's defaults.

Renders the default preset's scene (polar night camera, the baked curtain) at a small size with
each configuration over a range of sample counts, and measures the relative RMS error of each
image against a converged reference. The reference is the add-on's ray marching with a 4× finer
step (``volume_step_rate = 0.25``) at ``--reference-samples`` samples; its own noise is estimated
by rendering it twice with different seeds and is printed, so every error above it is real.

Configurations:

-   ``blender-default``: Cycles as a new scene has it (5.x: null scattering, 12 bounces).
-   ``addon``: :func:`aurora_addon.scene_build.configure_cycles` (ray marching at the voxel
    step, no volume bounces, 2 bounces in all).

The figure of merit is the time each needs to reach the same error, interpolated on a log-log
fit of error against time. Writes ``docs/performance.md`` and ``docs/render_speed.png``.

Usage: ``python bench/render_speed.py [--size 192x108] [--reference-samples 512]``
(``make bench-render``; bpy must be installed; a few minutes on two cores).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="aurora-bench-user-")

import bpy  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(REPO / "scripts"))
import build_extension  # noqa: E402

SAMPLES = {"blender-default": (8, 32, 128, 512), "addon": (1, 2, 4, 8, 16, 32)}
"""Sample counts per configuration, chosen so that their error ranges overlap."""


def install():
    zip_path = build_extension.build(Path(tempfile.mkdtemp(prefix="aurora-bench-dist-")))
    assert bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True) == {"FINISHED"}
    return importlib.import_module("bl_ext.user_default.aurora_borealis.aurora_addon.scene_build")


def scene_for(size):
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    bpy.ops.aurora.build_scene()
    bpy.ops.aurora.add(preset="folded_curtain")
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    return scene


def blender_defaults(scene):
    """Reset the Cycles settings the add-on changes to a new scene's values."""
    defaults = bpy.data.scenes.new("defaults").cycles
    for name in ("volume_bounces", "max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                 "transparent_max_bounces", "volume_step_rate", "volume_max_steps"):
        setattr(scene.cycles, name, getattr(defaults, name))
    if hasattr(scene.cycles, "volume_biased"):
        scene.cycles.volume_biased = defaults.volume_biased
    bpy.data.scenes.remove(defaults.id_data)


def render(scene, samples, seed, path):
    scene.cycles.samples = samples
    scene.cycles.seed = seed
    scene.render.filepath = str(path)
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - start
    image = bpy.data.images.load(str(path))
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(image.size[1], image.size[0], 4)[..., :3]
    bpy.data.images.remove(image)
    return pixels, seconds


def knob_reading(knobs):
    """What the knob tables say about the camera-voxel target, with this run's own figures."""
    ref_seconds, rows = knobs["voxel size"]
    _, camera_seconds, camera_error, _ = next(r for r in rows if r[0] == "camera-derived")
    time_rows = next(v for k, v in knobs.items() if k.startswith("time samples"))[1]
    return (f"Reading these: time samples converge to {min(r[2] for r in time_rows):.1%} under this "
            "protocol, so it resolves real grid changes; the voxel-size and beam errors include the "
            "references' own render and beam noise (see `bench/voxel_noise.py`): here the camera voxel "
            f"bakes {ref_seconds / camera_seconds:.1f}× faster than the 250 m reference and differs from "
            f"its render by {camera_error:.1%} relative RMS, noise included. The voxel-size target is "
            "measured without render or beam noise in the next section.")


def knob_tables(knobs):
    parts = []
    for name, (ref_seconds, rows) in knobs.items():
        parts.append(f"**{name}** (reference bake {ref_seconds:.2f} s)\n")
        parts.append("| setting | voxel m | bake s | speed-up vs reference | image error |\n|---|---|---|---|---|")
        parts += [f"| {label} | {voxel:g} | {seconds:.2f} | {ref_seconds / seconds:.1f}× | {error:.4f} |"
                  for label, seconds, error, voxel in rows]
        parts.append("")
    return "\n".join(parts)


def relative_rms(image, reference):
    return float(np.sqrt(np.mean((image - reference) ** 2)) / np.mean(reference))


def time_at_error(rows, error):
    """Seconds to reach ``error``: log-log interpolation between the measured points (None outside)."""
    points = sorted((r[3], r[2]) for r in rows)  # by error, increasing
    errors = np.log([p[0] for p in points])
    times = np.log([p[1] for p in points])
    if not errors[0] <= np.log(error) <= errors[-1]:
        return None
    return float(np.exp(np.interp(np.log(error), errors, times)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="192x108")
    parser.add_argument("--reference-samples", type=int, default=512)
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    scene_build = install()
    folder = Path(tempfile.mkdtemp(prefix="aurora-bench-render-"))

    scene = scene_for(size)
    scene_build.configure_cycles(scene, samples=args.reference_samples, resolution=size)
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.volume_step_rate = 0.25
    print(f"reference: add-on ray marching, step rate 0.25, {args.reference_samples} samples, {size[0]}x{size[1]}",
          flush=True)
    reference, ref_seconds = render(scene, args.reference_samples, 0, folder / "ref_a.exr")
    second, _ = render(scene, args.reference_samples, 1, folder / "ref_b.exr")
    reference_noise = relative_rms(second, reference) / np.sqrt(2.0)
    print(f"reference: {ref_seconds:.1f} s, own noise {reference_noise:.4f} (relative RMS)", flush=True)
    reference = 0.5 * (reference + second)

    rows = []
    for config in ("blender-default", "addon"):
        scene = scene_for(size)
        scene_build.configure_cycles(scene, samples=1, resolution=size)
        scene.cycles.use_adaptive_sampling = False
        if config == "blender-default":
            blender_defaults(scene)
        for samples in SAMPLES[config]:
            image, seconds = render(scene, samples, 7, folder / f"{config}_{samples}.exr")
            rows.append((config, samples, seconds, relative_rms(image, reference)))
            print(f"{config:16} {samples:4d} spp {seconds:7.2f} s  error {rows[-1][3]:.4f}", flush=True)

    default_rows = [r for r in rows if r[0] == "blender-default"]
    addon_rows = [r for r in rows if r[0] == "addon"]
    # Equal error: every measured error of either configuration that the other also spans.
    targets = sorted({r[3] for r in rows if r[3] > 2 * reference_noise})
    lines = []
    for error in targets:
        t_default, t_addon = time_at_error(default_rows, error), time_at_error(addon_rows, error)
        if t_default is not None and t_addon is not None:
            lines.append((error, t_default, t_addon, t_default / t_addon))
    for error, t_default, t_addon, ratio in lines:
        print(f"equal error {error:.4f}: defaults {t_default:.2f} s, add-on {t_addon:.2f} s, {ratio:.1f}x", flush=True)
    knobs = knob_study((240, 135))
    write_report(rows, lines, reference_noise, size, args.reference_samples, knobs)
    return 0


KNOB_SAMPLES = 32
KNOB_STEP_M = 250.0


def bake_and_render(size, setup, samples, seed):
    """The default preset set up by ``setup(obj, scene)``, freshly baked (timed) and rendered.

    Renders use a fixed KNOB_STEP_M ray-marching step, so renders of different grids share their
    Monte Carlo pattern. Returns (image, bake seconds, voxel size in m).
    """
    scene = scene_for(size)
    obj = bpy.context.active_object
    setup(obj, scene)
    cache = importlib.import_module("bl_ext.user_default.aurora_borealis.aurora_addon.cache")
    cache.cache_file(obj.aurora.to_params("FINAL")).unlink(missing_ok=True)  # time a real bake
    start = time.perf_counter()
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    bake_seconds = time.perf_counter() - start
    obj.data.render.step_size = KNOB_STEP_M
    scene.cycles.volume_step_rate = 1.0
    scene.cycles.use_adaptive_sampling = False
    image, _ = render(scene, samples, seed, Path(tempfile.mkdtemp()) / "knob.exr")
    return image, bake_seconds, obj.aurora.to_params().grid.voxel_size_m


def knob_study(size):
    """Bake-side knobs: voxel size (incl. the camera's), beams per start point, time samples.

    Every render uses the same seed, samples and a fixed ray-marching step (KNOB_STEP_M), so the
    Monte Carlo pattern is shared and the error measures what the knob changes. References: the
    finest voxel (250 m), 16 beams per start point, 32 time samples.
    """
    results = {}

    def measure(setup, label):
        image, bake_seconds, voxel = bake_and_render(size, setup, KNOB_SAMPLES, seed=3)
        print(f"knob {label:28} bake {bake_seconds:6.2f} s", flush=True)
        return image, bake_seconds, voxel

    def study(name, settings, reference):
        ref_image, ref_seconds, _ = measure(reference, f"{name} reference")
        rows = []
        for label, setup in settings:
            image, seconds, voxel = measure(setup, f"{name} {label}")
            rows.append((label, seconds, relative_rms(image, ref_image), voxel))
        results[name] = (ref_seconds, rows)

    def voxel(size_m):
        return lambda obj, scene: setattr(obj.aurora, "voxel_size_m", size_m)

    def camera(obj, scene):
        obj.aurora.voxel_auto = True

    study("voxel size", [("camera-derived", camera)] + [(f"{v:g} m", voxel(v)) for v in (500.0, 1000.0, 2000.0, 4000.0)],
          voxel(250.0))

    def beams(n):
        return lambda obj, scene: setattr(obj.aurora, "per_point", n)

    study("beams per start point", [(str(n), beams(n)) for n in (1, 2, 4, 8)], beams(16))

    def moving(samples):
        def setup(obj, scene):
            obj.aurora.drift_kms = (0.0, 2.5)  # the seed's arc drift, across an 8 s exposure: 20 km
            obj.aurora.time_samples = samples
        return setup

    study("time samples (2.5 km/s drift, 8 s)", [(str(n), moving(n)) for n in (1, 2, 4, 8, 16)], moving(32))
    return results


def write_report(rows, lines, reference_noise, size, reference_samples, knobs):
    table = ["| configuration | samples | seconds | relative RMS error |", "|---|---|---|---|"]
    table += [f"| {c} | {s} | {t:.2f} | {e:.4f} |" for c, s, t, e in rows]
    equal = ["| error | Blender defaults (s) | add-on (s) | speed-up |", "|---|---|---|---|"]
    equal += [f"| {e:.4f} | {a:.2f} | {b:.2f} | {r:.1f}× |" for e, a, b, r in lines]
    text = f"""# Performance

Regenerate with `make bench-render` (`bench/render_speed.py`); the numbers below are from its
last run on this machine (2 CPU cores, Cycles CPU, bpy {bpy.app.version_string}).

## Cycles: the add-on's volume settings vs Blender's defaults at equal error

Scene: the default preset (`folded_curtain`) in the polar night scene, {size[0]}×{size[1]} px,
Standard view, linear EXR, no denoising, no adaptive sampling. Reference: the add-on's ray
marching with a 4× finer step at {reference_samples} samples, averaged over two seeds (its own
noise: {reference_noise:.4f} relative RMS). Error: relative RMS against the reference.

{chr(10).join(table)}

Time to reach equal error, interpolated (log-log) between measured points, only where both
configurations' measurements span the error:

{chr(10).join(equal)}

![time against error](render_speed.png)

## Bake knobs: bake time against image error

Each knob baked through the add-on (`aurora.bake`, one core for the numpy work), rendered at
{KNOB_SAMPLES} samples, 240×135, with one seed and a fixed {KNOB_STEP_M:g} m ray-marching step so
that the renders share their Monte Carlo pattern; error: relative RMS against the knob's
reference render.

{knob_tables(knobs)}
{knob_reading(knobs)}
"""
    path = REPO / "docs" / "performance.md"
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    # The sections other benches write (voxel_error.py, converge.py, animation.py, landscape.py) survive this rewrite.
    for name in ("voxel-error", "converge", "animation", "landscape"):
        begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
        if begin in old and end in old:
            text = text.rstrip("\n") + "\n\n" + old[old.index(begin):old.index(end) + len(end)] + "\n"
    path.write_text(text, encoding="utf-8")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: table written, plot skipped")
        return
    figure, axes = plt.subplots(figsize=(6, 4))
    for config, marker in (("blender-default", "o"), ("addon", "s")):
        pts = [(t, e) for c, _, t, e in rows if c == config]
        axes.loglog(*zip(*pts), marker=marker, label=config)
    axes.axhline(reference_noise, color="grey", linestyle=":", label="reference noise")
    axes.set_xlabel("render time (s)")
    axes.set_ylabel("relative RMS error")
    axes.legend()
    axes.set_title("Cycles on the default aurora: time against error")
    figure.tight_layout()
    figure.savefig(REPO / "docs" / "render_speed.png", dpi=120)
    print("wrote docs/performance.md and docs/render_speed.png")


if __name__ == "__main__":
    sys.exit(main())
