# SPDX-License-Identifier: GPL-3.0-or-later
"""Cycles speed against error: the add-on's volume settings vs Blender's defaults.

Renders the default preset's scene (polar night camera, the baked curtain) at a small size with
each configuration over a range of sample counts, and measures the relative RMS error of each
image against a converged reference. Two references, each rendered twice with different seeds
(their own noise is printed, so every error above it is real):

-   the add-on's own method refined: its ray marching with a 4× finer step
    (``volume_step_rate = 0.25``) at ``--reference-samples`` samples. It shares the add-on's
    ray-marching bias, so errors against it flatter the add-on;
-   an independent one: Cycles' unbiased null-scattering volume integrator (Blender's default
    settings) at ``--independent-samples`` samples, which converges to the exact line integral
    of the interpolated grids. Both equal-error tables are reported.

Configurations:

-   ``blender-default``: Cycles as a new scene has it (5.x: null scattering, 12 bounces).
-   ``addon``: :func:`aurora_addon.scene_build.configure_cycles` (ray marching at the voxel
    step, no volume bounces, 2 bounces in all).

The figure of merit is the time each needs to reach the same error, interpolated on a log-log
fit of error against time. Records ``bench/results/render_speed.json``; ``docs/performance.md``
(its Cycles and bake-knob sections, by ``bench/report.py``) and ``docs/render_speed.png`` are
written from that record.

Usage: ``python bench/render_speed.py [--size 192x108] [--reference-samples 512]
[--independent-samples 2048]``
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
sys.path.insert(0, str(REPO / "bench"))
import build_extension  # noqa: E402
import report  # noqa: E402
from report import time_at_error  # noqa: E402
from results import load, machine, record  # noqa: E402

SAMPLES = {"blender-default": (8, 32, 128, 512), "addon": (1, 2, 4, 8, 16, 32)}
"""Sample counts per configuration, chosen so that their error ranges overlap."""


def install():
    zip_path = build_extension.build(Path(tempfile.mkdtemp(prefix="aurora-bench-dist-")))
    assert bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True
    ) == {"FINISHED"}
    return importlib.import_module("bl_ext.user_default.aurora_borealis.aurora_addon.scene_build")


def scene_for(size):
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    bpy.ops.aurora.build_scene()
    # The recorded studies set their own voxels (Voxel Size, or voxel_auto for the camera-derived row);
    # since 1973c42 Add would otherwise bake the camera voxels of the home file's 1920x1080 frame first.
    bpy.ops.aurora.add(preset="folded_curtain", voxel_from_camera=False)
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
    for name in (
        "volume_bounces",
        "max_bounces",
        "diffuse_bounces",
        "glossy_bounces",
        "transmission_bounces",
        "transparent_max_bounces",
        "volume_step_rate",
        "volume_max_steps",
    ):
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


def relative_rms(image, reference):
    return float(np.sqrt(np.mean((image - reference) ** 2)) / np.mean(reference))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="192x108")
    parser.add_argument("--reference-samples", type=int, default=512)
    parser.add_argument("--independent-samples", type=int, default=2048)
    args = parser.parse_args(argv)
    context = machine()
    size = tuple(int(v) for v in args.size.split("x"))
    scene_build = install()
    folder = Path(tempfile.mkdtemp(prefix="aurora-bench-render-"))

    scene = scene_for(size)
    scene_build.configure_cycles(scene, samples=args.reference_samples, resolution=size)
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.volume_step_rate = 0.25
    print(
        f"reference: add-on ray marching, step rate 0.25, {args.reference_samples} samples, {size[0]}x{size[1]}",
        flush=True,
    )
    reference, ref_seconds = render(scene, args.reference_samples, 0, folder / "ref_a.exr")
    second, _ = render(scene, args.reference_samples, 1, folder / "ref_b.exr")
    reference_noise = relative_rms(second, reference) / np.sqrt(2.0)
    print(f"reference: {ref_seconds:.1f} s, own noise {reference_noise:.4f} (relative RMS)", flush=True)
    reference = 0.5 * (reference + second)

    scene = scene_for(size)
    scene_build.configure_cycles(scene, samples=args.independent_samples, resolution=size)
    scene.cycles.use_adaptive_sampling = False
    blender_defaults(scene)
    print(f"independent reference: Blender's null scattering, {args.independent_samples} samples", flush=True)
    independent, independent_seconds = render(scene, args.independent_samples, 0, folder / "ind_a.exr")
    second, _ = render(scene, args.independent_samples, 1, folder / "ind_b.exr")
    independent_noise = relative_rms(second, independent) / np.sqrt(2.0)
    independent = 0.5 * (independent + second)
    references_differ = relative_rms(reference, independent)
    print(
        f"independent reference: {independent_seconds:.1f} s, own noise {independent_noise:.4f}; "
        f"the two references differ by {references_differ:.4f}",
        flush=True,
    )

    rows = []
    for config in ("blender-default", "addon"):
        scene = scene_for(size)
        scene_build.configure_cycles(scene, samples=1, resolution=size)
        scene.cycles.use_adaptive_sampling = False
        if config == "blender-default":
            blender_defaults(scene)
        for samples in SAMPLES[config]:
            image, seconds = render(scene, samples, 7, folder / f"{config}_{samples}.exr")
            rows.append((config, samples, seconds, relative_rms(image, reference), relative_rms(image, independent)))
            print(
                f"{config:16} {samples:4d} spp {seconds:7.2f} s  error {rows[-1][3]:.4f} "
                f"(independent {rows[-1][4]:.4f})",
                flush=True,
            )

    def equal_error(column, noise):
        by = [(r[0], r[1], r[2], r[column]) for r in rows]
        default_rows = [r for r in by if r[0] == "blender-default"]
        addon_rows = [r for r in by if r[0] == "addon"]
        # Equal error: every measured error of either configuration that the other also spans.
        out = []
        for error in sorted({r[3] for r in by if r[3] > 2 * noise}):
            t_default, t_addon = time_at_error(default_rows, error), time_at_error(addon_rows, error)
            if t_default is not None and t_addon is not None:
                out.append(
                    {
                        "error": round(error, 5),
                        "default_s": round(t_default, 3),
                        "addon_s": round(t_addon, 3),
                        "speedup": round(t_default / t_addon, 2),
                    }
                )
        return out

    lines = equal_error(3, reference_noise)
    lines_independent = equal_error(4, max(independent_noise, references_differ))
    for row in lines:
        print(
            f"equal error {row['error']:.4f}: defaults {row['default_s']:.2f} s, add-on {row['addon_s']:.2f} s, "
            f"{row['speedup']:.1f}x",
            flush=True,
        )
    knobs = knob_study((240, 135))
    record(
        "render_speed",
        {
            "bpy": bpy.app.version_string,
            "size": list(size),
            "reference": {
                "method": "add-on ray marching, volume_step_rate 0.25",
                "samples": args.reference_samples,
                "noise": round(reference_noise, 5),
            },
            "independent_reference": {
                "method": "Cycles null scattering (Blender's default volume settings)",
                "samples": args.independent_samples,
                "noise": round(independent_noise, 5),
                "seconds": round(independent_seconds, 2),
            },
            "references_differ": round(references_differ, 5),
            "rows": [
                {
                    "config": c,
                    "samples": n,
                    "seconds": round(t, 3),
                    "error": round(e, 5),
                    "error_independent": round(ei, 5),
                }
                for c, n, t, e, ei in rows
            ],
            "equal_error": lines,
            "equal_error_independent": lines_independent,
            "knob_samples": KNOB_SAMPLES,
            "knob_step_m": KNOB_STEP_M,
            "knobs": {
                name: {
                    "reference_s": round(ref, 3),
                    "rows": [
                        {"label": lab, "seconds": round(sec, 3), "error": round(err, 5), "voxel_m": vox}
                        for lab, sec, err, vox in knob_rows
                    ],
                }
                for name, (ref, knob_rows) in knobs.items()
            },
        },
        context=context,
    )
    write_report()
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

    study(
        "voxel size",
        [("camera-derived", camera)] + [(f"{v:g} m", voxel(v)) for v in (500.0, 1000.0, 2000.0, 4000.0)],
        voxel(250.0),
    )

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


def write_report():
    """docs/performance.md's Cycles and knob sections and docs/render_speed.png, from the record."""
    data = load("render_speed")["figures"]
    path = REPO / "docs" / "performance.md"
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    path.write_text(report.performance_doc(load("render_speed"), old), encoding="utf-8")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: table written, plot skipped")
        return
    figure, axes = plt.subplots(figsize=(6, 4))
    for config, marker in (("blender-default", "o"), ("addon", "s")):
        pts = [(r["seconds"], r["error"]) for r in data["rows"] if r["config"] == config]
        axes.loglog(*zip(*pts), marker=marker, label=f"{config} vs add-on reference")
        pts = [(r["seconds"], r["error_independent"]) for r in data["rows"] if r["config"] == config]
        axes.loglog(*zip(*pts), marker=marker, linestyle="--", label=f"{config} vs null-scattering reference")
    axes.axhline(data["reference"]["noise"], color="grey", linestyle=":", label="reference noise")
    axes.set_xlabel("render time (s)")
    axes.set_ylabel("relative RMS error")
    axes.legend()
    axes.set_title("Cycles on the default aurora: time against error")
    figure.tight_layout()
    figure.savefig(REPO / "docs" / "render_speed.png", dpi=120)
    print("wrote docs/performance.md and docs/render_speed.png")


if __name__ == "__main__":
    sys.exit(main())
