# SPDX-License-Identifier: GPL-3.0-or-later
"""The landscape's cost: render time against noise with and without the forest (and the star
sky, where the scene has one), the aurora's light on the snow, and the forest's memory and
build time for 1,000 and 10,000 trees.

Scenes (the default folded curtain, baked as ``make render`` bakes it: final quality, voxels from
the camera's pixel footprint, or with ``--preset-voxels`` the preset's own, as
``render.py --preset-voxels``; the default 14 mm camera):

-   ``aurora only``: open tundra (bare snow hills) under a uniform night sky, no stars;
-   ``forest``: the boreal forest under the same uniform sky, no stars;
-   ``default``: the boreal forest under the scene's own sky (``sky.build_sky``: airglow,
    catalogue stars), when the add-on has one.

For each scene: a reference at ``--reference-samples`` (twice, two seeds: its own noise is
printed) and renders at a range of sample counts, each measured two ways against the scene's
own reference:

-   ``display``: the picture a user sees, i.e. the render through the scene's view transform
    (the Exposure Rig's AgX, as ``make render``), 16-bit, RMS over pixels and channels relative
    to the reference picture's mean. A star's core and an aurora's highlight roll off there as
    they do on screen, so their noise counts as much as it shows;
-   ``linear``: relative RMS of the scene-linear image. A star is a tiny emitter 10³–10⁴× the
    sky, so with stars its error measures the stars' sub-pixel coverage alone.

Two sweeps, every scene alike, one seed for all their renders:

-   ``raw`` (``--samples``): every pixel the given samples, no adaptive sampling, no denoiser:
    noise against samples;
-   ``product`` (``--product-samples``): the Cycles settings the scene builder leaves and
    ``make render`` renders with (its adaptive sampling and denoiser, read off the built scene,
    so the bench follows the product's defaults), the sample count being the most a pixel gets.

The reference is itself noisy: an error is reported less the averaged reference's own noise
(independent of the render's, so their variances subtract). That noise is the RMS of two
references' difference over every pixel, so its variance is known to a few per cent; errors are
compared down to where the reference holds 80 % of the measured variance (:data:`FLOOR_SHARE`),
where such an uncertainty moves the corrected error by about a tenth.

The figure of merit is the time each scene needs for the same error (log-log interpolation, as
``bench/render_speed.py``), divided by the aurora-only time (goal ≤ 1.5×), for each measure.

Writes ``bench/results/landscape.json`` and its section of ``docs/performance.md``.
Usage: ``python bench/landscape.py [--size 960x540] [--reference-samples 32] [--samples 1,2,4,8,16]
[--product-samples 32,64]``
(``make bench-landscape``; ``--docs-from bench/results/landscape.json`` only rewrites the docs).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report import time_at_error  # noqa: E402

bpy = render_speed = None  # imported by blender(): the docs section is written without Blender

REPO = Path(__file__).resolve().parents[1]
SAMPLES = (1, 2, 4, 8, 16)
"""The raw sweep's sample counts, up to 16 so that the forest's errors (higher at equal samples)
reach into the aurora-only scene's range."""
PRODUCT_SAMPLES = (32, 64)
"""The product sweep's sample counts (the most a pixel gets; ``make render`` renders 32): adaptive
sampling tests a pixel every 16 samples past its minimum, so at 32 no pixel stops early."""
MARK_BEGIN, MARK_END = "<!-- landscape:begin -->", "<!-- landscape:end -->"
MODULE = "bl_ext.user_default.aurora_borealis"


def blender():
    """Import render_speed, then bpy: render_speed points BLENDER_USER_RESOURCES at an isolated
    folder, which must happen before bpy starts (else the extension repository bpy knows is not
    the one installed into)."""
    global bpy, render_speed
    import render_speed  # noqa: I001 (before bpy: see above)
    import bpy


def uniform_sky(scene):
    """The uniform night sky (scene_build's fallback world), replacing whatever world the scene has."""
    scene_build = importlib.import_module(f"{MODULE}.aurora_addon.scene_build")
    world = bpy.data.worlds.new("Uniform Night")
    world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    tint = scene_build.NIGHT_SKY_COLOUR
    luminance = 0.2126 * tint[0] + 0.7152 * tint[1] + 0.0722 * tint[2]
    background.inputs["Color"].default_value = (*(c / luminance for c in tint), 1.0)
    background.inputs["Strength"].default_value = scene_build.NIGHT_SKY_LUMINANCE * scene_build.exposure_gain(scene)
    scene.world = world


def has_sky() -> bool:
    try:
        sky = importlib.import_module(f"{MODULE}.aurora_addon.sky")
    except ImportError:
        return False
    return hasattr(sky, "build_sky")


PRODUCT_SETTINGS = (
    "use_adaptive_sampling",
    "adaptive_threshold",
    "adaptive_min_samples",
    "use_denoising",
    "denoiser",
)
"""The Cycles settings of the picture ``make render`` writes that the bench's raw renders turn off."""


PRESET_VOXELS = False
"""Bake at the preset's own voxels (``render.py --preset-voxels``) instead of the camera's: ``--preset-voxels``."""


def scene_for(kind, size, folder):
    """One of the three scenes, built as ``scripts/render.py`` builds the default scene: the frame's
    size first, the aurora added at preview and baked at final quality with the camera's voxels,
    the star sky for the final resolution, then the Exposure Rig. Returns the scene and the Cycles
    settings the product left on it (:data:`PRODUCT_SETTINGS`)."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(folder / "bench.blend"))  # one bake cache for every scene
    scene = bpy.context.scene
    scene.aurora_landscape.landscape = "TUNDRA" if kind == "aurora only" else "FOREST"
    if kind != "default" and hasattr(scene, "aurora_sky"):
        scene.aurora_sky.use_stars = False
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    if kind != "default":
        uniform_sky(scene)
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    if PRESET_VOXELS:
        assert bpy.ops.aurora.add(preset="folded_curtain") == {"FINISHED"}
    else:
        assert bpy.ops.aurora.add(preset="folded_curtain", quality="PREVIEW") == {"FINISHED"}
        bpy.context.active_object.aurora.voxel_auto = True  # render.py's final quality: voxels from the camera
        assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    if kind == "default":
        assert bpy.ops.aurora.add_star_sky() == {"FINISHED"}  # star disks sized for this resolution, as render.py
    assert bpy.ops.aurora.exposure_rig() == {"FINISHED"}  # the view a user sees (render.py does the same)
    product = {name: getattr(scene.cycles, name) for name in PRODUCT_SETTINGS}
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    return scene, product


def treat(scene, product, treatment):
    """Cycles settings for a treatment: ``raw`` (every pixel the given samples, no denoiser) or
    ``product`` (the settings ``make render`` renders with: its adaptive sampling and denoiser)."""
    if treatment == "product":
        for name, value in product.items():
            setattr(scene.cycles, name, value)
    else:
        scene.cycles.use_adaptive_sampling = False
        scene.cycles.use_denoising = False


def render_both(scene, samples, seed, path):
    """Scene-linear pixels (EXR), display pixels (the scene's view transform, 16-bit PNG, raw
    code values 0..1) and the render's seconds (denoising included) at the scene's settings."""
    linear, seconds = render_speed.render(scene, samples, seed, path)
    settings = scene.render.image_settings
    settings.file_format, settings.color_depth = "PNG", "16"
    png = path.with_suffix(".png")
    bpy.data.images["Render Result"].save_render(str(png), scene=scene)
    settings.file_format, settings.color_depth = "OPEN_EXR", "32"
    image = bpy.data.images.load(str(png))
    image.colorspace_settings.name = "Non-Color"  # the code values as written, not linearised again
    display = np.array(image.pixels[:], dtype=np.float64).reshape(image.size[1], image.size[0], 4)[..., :3]
    bpy.data.images.remove(image)
    return linear, display, seconds


def noise_sweep(kind, size, reference_samples, sweeps, folder):
    """References (raw, two seeds) and, per treatment in ``sweeps`` ({treatment: sample counts}),
    one render per sample count with a third seed."""
    scene, product = scene_for(kind, size, folder)
    treat(scene, product, "raw")
    lin_a, disp_a, ref_seconds = render_both(scene, reference_samples, 0, folder / f"{kind}_ref_a.exr")
    lin_b, disp_b, _ = render_both(scene, reference_samples, 1, folder / f"{kind}_ref_b.exr")
    reference_noise = render_speed.relative_rms(lin_b, lin_a) / math.sqrt(2.0)
    display_noise = render_speed.relative_rms(disp_b, disp_a) / math.sqrt(2.0)
    lin_ref, disp_ref = 0.5 * (lin_a + lin_b), 0.5 * (disp_a + disp_b)
    print(
        f"{kind}: reference {reference_samples} spp {ref_seconds:.1f} s, own noise {reference_noise:.4f} "
        f"linear, {display_noise:.4f} display",
        flush=True,
    )
    out = {key: [] for key in TREATMENTS.values()}
    for treatment, samples_list in sweeps.items():
        treat(scene, product, treatment)
        for samples in samples_list:
            linear, display, seconds = render_both(scene, samples, 7, folder / f"{kind}_{samples}_{treatment}.exr")
            row = (
                kind,
                samples,
                seconds,
                render_speed.relative_rms(linear, lin_ref),
                render_speed.relative_rms(display, disp_ref),
            )
            out[TREATMENTS[treatment]].append(row)
            print(
                f"{kind:12} {samples:4d} spp {treatment:8} {seconds:7.2f} s  error {row[3]:.4f} linear "
                f"{row[4]:.4f} display",
                flush=True,
            )
    trees = importlib.import_module(f"{MODULE}.aurora_addon.landscape").tree_count(scene)
    return {
        **out,
        "reference_seconds": ref_seconds,
        "reference_noise": reference_noise,
        "reference_noise_display": display_noise,
        "trees": trees,
        "product_settings": product,
    }


def aurora_light_cost(size, folder, samples=16):
    """Render time of the aurora-only scene with the aurora visible to diffuse rays (it lights the
    snow) and with that switched off, at equal samples; and the snow's brightening."""
    scene, product = scene_for("aurora only", size, folder)
    treat(scene, product, "raw")
    aurora = next(o for o in scene.objects if o.type == "VOLUME")
    lit, lit_seconds = render_speed.render(scene, samples, 3, folder / "lit.exr")
    aurora.visible_diffuse = False
    dark, dark_seconds = render_speed.render(scene, samples, 3, folder / "unlit.exr")
    lum = np.array([0.2126, 0.7152, 0.0722])
    bottom = max(1, size[1] // 10)  # the bottom tenth of the frame is snow only (EXR rows run bottom-up)
    snow_lit = float((lit[:bottom] @ lum).mean())
    snow_dark = float((dark[:bottom] @ lum).mean())
    return {
        "samples": samples,
        "seconds_lit": lit_seconds,
        "seconds_unlit": dark_seconds,
        "snow_brightening": snow_lit / snow_dark,
    }


def forest_cost(trees, folder):
    """Build time, tree count, Cycles peak memory (240×135, 1 sample) and process RSS growth."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    scene = bpy.context.scene
    land = scene.aurora_landscape
    land.landscape = "FOREST"
    # Trees ≈ density × area × 0.65 (35 % glades) over the 2 km forest radius.
    land.tree_density = trees / (math.pi * land.forest_radius_m**2 / 1e4 * 0.65)
    rss_before = rss_mb()
    start = time.perf_counter()
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    build_seconds = time.perf_counter() - start
    landscape = importlib.import_module(f"{MODULE}.aurora_addon.landscape")
    count = landscape.tree_count(scene)
    variant_tris = sum(len(o.data.polygons) for o in bpy.data.objects if o.name.startswith("Aurora Conifer"))
    mean_tris = variant_tris / max(1, len([o for o in bpy.data.objects if o.name.startswith("Aurora Conifer")]))
    stats = []
    handler = lambda text: stats.append(text)  # noqa: E731
    bpy.app.handlers.render_stats.append(handler)
    scene.render.resolution_x, scene.render.resolution_y = 240, 135
    scene.cycles.samples = 1
    scene.render.filepath = str(folder / f"trees_{trees}.png")
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    render_seconds = time.perf_counter() - start
    bpy.app.handlers.render_stats.remove(handler)
    peak = max((peak_mb(text) for text in stats), default=float("nan"))
    return {
        "requested": trees,
        "trees": count,
        "build_seconds": build_seconds,
        "render_seconds_240x135_1spp": render_seconds,
        "cycles_peak_mb": peak,
        "rss_growth_mb": rss_mb() - rss_before,
        "instanced_triangles": variant_tris,
        "realized_triangles": int(round(mean_tris * count)),
    }


def rss_mb() -> float:
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def peak_mb(text: str) -> float:
    import re

    match = re.search(r"Peak[: ]+([\d.]+)\s*([MG])", text)
    if not match:
        return float("nan")
    return float(match.group(1)) * (1024.0 if match.group(2) == "G" else 1.0)


METRICS = {"display": (4, "reference_noise_display"), "linear": (3, "reference_noise")}
"""Error measure: (its column in a sweep row, the key of the reference's own noise)."""

TREATMENTS = {"raw": "rows", "product": "product"}
"""How the renders were treated (:func:`treat`): the key of their rows in a sweep."""


def reference_floor(sweep, metric):
    """The averaged reference's own noise (relative RMS): one reference's, over √2 for two seeds."""
    return sweep.get(METRICS[metric][1], math.inf) / math.sqrt(2.0)


def corrected(error, floor):
    """The error against the converged image: the measured one less the reference's own noise,
    which is independent of the render's, so the variances subtract."""
    return math.sqrt(max(error**2 - floor**2, 0.0))


FLOOR_SHARE = 0.8
"""The largest share of a measured error's variance that may be the reference's own noise."""


def sweep_rows(sweep, metric, treatment="raw"):
    """(kind, samples, seconds, corrected error) for one measure and treatment, where the
    reference's noise is at most :data:`FLOOR_SHARE` of the measured variance."""
    column = METRICS[metric][0]
    floor = reference_floor(sweep, metric)
    return [
        (r[0], r[1], r[2], corrected(r[column], floor))
        for r in sweep.get(TREATMENTS[treatment], [])
        if len(r) > column and FLOOR_SHARE * r[column] ** 2 >= floor**2
    ]


def ratios(sweeps, metric="linear", treatment="raw"):
    """Time of each scene for the (corrected) errors both it and the aurora-only scene reach,
    with the aurora-only time, for one error measure and treatment."""
    base = sweep_rows(sweeps["aurora only"], metric, treatment)
    if not base:
        return []
    out = []
    for error in sorted({r[3] for s in sweeps.values() for r in sweep_rows(s, metric, treatment)}):
        t0 = time_at_error(base, error)
        if t0 is None:
            continue
        entry = {"error": error, "aurora only": t0}
        for kind, sweep in sweeps.items():
            rows = sweep_rows(sweep, metric, treatment)
            if kind != "aurora only" and rows:
                entry[kind] = time_at_error(rows, error)
        out.append(entry)
    return out


def _equal_error_table(sweeps, entries):
    kinds = [k for k in sweeps if k != "aurora only"]
    lines = [
        "| error | aurora only s | " + " | ".join(kinds) + " |",
        "|---|---|" + "---|" * len(kinds),
    ]
    for entry in entries:
        cells = []
        for kind in kinds:
            t = entry.get(kind)
            cells.append("—" if t is None else f"{t:.2f} s ({t / entry['aurora only']:.2f}×)")
        lines.append(f"| {entry['error']:.4f} | {entry['aurora only']:.2f} | " + " | ".join(cells) + " |")
    return lines if entries else ["(no error level reached by the aurora-only scene above its reference's noise)"]


def _summary(sweeps, entries):
    """Per scene: the range of its equal-error time ratios (None where no error level is shared)."""
    out = {}
    for kind in sweeps:
        if kind == "aurora only":
            continue
        values = [e[kind] / e["aurora only"] for e in entries if e.get(kind)]
        out[kind] = (min(values), max(values)) if values else None
    return out


def _apart(sweeps, kind, metric, treatment):
    """Why two scenes share no error level: the range each reaches (corrected errors, samples)."""
    rows, base = sweep_rows(sweeps[kind], metric, treatment), sweep_rows(sweeps["aurora only"], metric, treatment)
    if not rows or not base:
        scene = kind if not rows else "the aurora-only scene"
        return f" ({scene}'s errors are all within its reference's noise)"
    low, high = min(rows, key=lambda r: r[3]), max(base, key=lambda r: r[3])
    if low[3] > high[3]:
        return (
            f" (its lowest, {low[3]:.4f} at {low[1]} spp, is above the aurora-only scene's highest, "
            f"{high[3]:.4f} at {high[1]} spp)"
        )
    return ""


def _measures(sweeps):
    """(treatment, metric) pairs the sweeps hold, the user's picture (product, display) first."""
    rows = [r for s in sweeps.values() for r in s["rows"]]
    metrics = ("display", "linear") if rows and all(len(r) > 4 for r in rows) else ("linear",)
    treatments = [t for t in ("product", "raw") if all(s.get(TREATMENTS[t]) for s in sweeps.values())]
    return [(t, m) for t in treatments for m in metrics]


def _product_text(sweeps) -> str:
    """The product's settings as the sweeps recorded them, in words."""
    settings = next((s["product_settings"] for s in sweeps.values() if s.get("product_settings")), None)
    if settings is None:
        return ""
    if settings["use_adaptive_sampling"]:
        minimum = settings["adaptive_min_samples"] or "automatic"
        adaptive = f"adaptive sampling (noise threshold {settings['adaptive_threshold']:g}, min samples {minimum})"
    else:
        adaptive = "no adaptive sampling"
    names = {"OPENIMAGEDENOISE": "OpenImageDenoise", "OPTIX": "OptiX"}
    name = names.get(settings["denoiser"], settings["denoiser"])
    denoiser = f"the {name} denoiser" if settings["use_denoising"] else "no denoiser"
    return (
        f" *Product*: the same scene with the Cycles settings `make render` renders with, {adaptive} and "
        f"{denoiser}; the sample count is the maximum a pixel gets."
    )


def section(result) -> str:
    """The docs section, from a recorded result alone (tests/physics/test_figures.py checks it)."""
    size, sweeps = result["size"], result["sweeps"]
    measures = _measures(sweeps)
    lines = [
        MARK_BEGIN,
        "## Landscape: forest, sky and the aurora's light on the snow",
        "",
        f"`make bench-landscape` (`bench/landscape.py`), {size[0]}×{size[1]}, Cycles CPU, "
        f"{result['machine']}, load average {result.get('load_average', '?')} (1 min, at the start and end). "
        f"Command: `{result.get('command', '?').split(' --note ')[0]}`. {result['note']}",
        "",
        "Render time and noise against samples. Error against each scene's own "
        f"{result['reference_samples']}-sample reference (two seeds averaged, no denoiser), less that "
        f"reference's own noise (the *floor* row; levels where it is over {FLOOR_SHARE:.0%} of the measured "
        "variance are left out of the comparisons): *display*, the RMS of the picture a user sees (the AgX view of the "
        "Exposure Rig, 16-bit) relative to its mean; *linear*, the relative RMS of the scene-linear image. "
        "*Raw*: every pixel the given samples, no denoiser." + _product_text(sweeps),
        "",
        "| scene | trees | samples | treatment | seconds | display error | linear error |",
        "|---|---|---|---|---|---|---|",
    ]
    for kind, sweep in sweeps.items():
        floor_d, floor_l = reference_floor(sweep, "display"), reference_floor(sweep, "linear")
        lines.append(
            f"| {kind} | {sweep['trees']:,} | {result['reference_samples']}×2 (floor) | raw | "
            f"{sweep['reference_seconds']:.2f} | {floor_d:.4f} | {floor_l:.4f} |"
        )
        for treatment, key in TREATMENTS.items():
            for row in sweep.get(key, []):
                display = f"{corrected(row[4], floor_d):.4f}" if len(row) > 4 else "—"
                lines.append(
                    f"| {kind} | {sweep['trees']:,} | {row[1]} | {treatment} | "
                    f"{row[2]:.2f} | {display} | {corrected(row[3], floor_l):.4f} |"
                )
    verdicts = []
    for treatment, metric in measures:
        entries = ratios(sweeps, metric, treatment)
        lines += [
            "",
            f"Time for equal *{metric}* error, {treatment}, relative to the aurora-only scene (goal: ≤ 1.5×):",
            "",
        ]
        lines += _equal_error_table(sweeps, entries)
        for kind, span in _summary(sweeps, entries).items():
            if span is None:
                verdicts.append(
                    f"{kind}, {treatment} {metric}: no shared error level{_apart(sweeps, kind, metric, treatment)}"
                )
            else:
                met = "met" if span[1] <= 1.5 else "not met"
                verdicts.append(f"{kind}, {treatment} {metric}: {span[0]:.2f}–{span[1]:.2f}× ({met})")
    lines += ["", "Goal (forest and stars ≤ 1.5× the aurora-only time at equal error): " + "; ".join(verdicts) + "."]
    light = result["aurora_light"]
    lines += [
        "",
        f"The aurora's light on the snow (aurora visible to diffuse rays, the add-on's setting) at "
        f"{light['samples']} samples: {light['seconds_lit']:.2f} s against {light['seconds_unlit']:.2f} s with "
        f"the volume hidden from diffuse rays ({light['seconds_lit'] / light['seconds_unlit']:.2f}×); it "
        f"brightens the snow {light['snow_brightening']:.2f}×.",
        "",
        "Forest memory and build time (Geometry-Nodes instances, never realized; render 240×135, 1 sample):",
        "",
        "| trees | build s | render s | process RSS growth MB | triangles stored | triangles if realized |",
        "|---|---|---|---|---|---|",
    ]
    for row in result["forest"]:
        lines.append(
            f"| {row['trees']:,} | {row['build_seconds']:.2f} | {row['render_seconds_240x135_1spp']:.2f} | "
            f"{row['rss_growth_mb']:.0f} | {row['instanced_triangles']:,} | "
            f"{row['realized_triangles']:,} |"
        )
    lines += _equal_samples(sweeps)
    lines += ["", MARK_END]
    return "\n".join(lines)


def _at_equal_samples(sweeps, kind, key):
    """(samples, time ratio, this scene's row, the aurora-only row) at each sample count both have."""
    base = {r[1]: r for r in sweeps["aurora only"].get(key, [])}
    return [(r[1], r[2] / base[r[1]][2], r, base[r[1]]) for r in sweeps[kind].get(key, []) if r[1] in base]


def _error_text(sweep, row, metric):
    """A corrected error, or "within the reference's noise" where the floor holds most of it."""
    column = METRICS[metric][0]
    floor = reference_floor(sweep, metric)
    if FLOOR_SHARE * row[column] ** 2 < floor**2:
        return f"≤ {row[column]:.4f} (within the reference's noise)"
    return f"{corrected(row[column], floor):.4f}"


def _equal_samples(sweeps):
    """Paragraphs on the scenes at equal samples: time per sample, and the product's picture."""
    lines = []
    for kind in [k for k in sweeps if k != "aurora only"]:
        raw = _at_equal_samples(sweeps, kind, "rows")
        if raw:
            per_sample = ", ".join(f"{ratio:.2f}× ({n} spp)" for n, ratio, _, _ in raw)
            lines += ["", f"At equal samples (raw) the {kind} scene takes {per_sample} the aurora-only time."]
        product = _at_equal_samples(sweeps, kind, "product")
        for n, ratio, row, base in product:
            lines += [
                "",
                f"At the product's settings and {n} samples the {kind} scene takes {ratio:.2f}× the aurora-only "
                f"time; display error {_error_text(sweeps[kind], row, 'display')} against "
                f"{_error_text(sweeps['aurora only'], base, 'display')}, linear "
                f"{_error_text(sweeps[kind], row, 'linear')} against "
                f"{_error_text(sweeps['aurora only'], base, 'linear')} (aurora only).",
            ]
    forest, default = sweeps.get("forest"), sweeps.get("default")
    if forest is not None and default is not None:
        top = max((r[1] for r in default["rows"]), default=None)
        pair = [(f, d) for f in forest["rows"] for d in default["rows"] if f[1] == d[1] == top]
        if pair:
            f, d = pair[0]
            fl = (reference_floor(forest, "linear"), reference_floor(default, "linear"))
            fd = (reference_floor(forest, "display"), reference_floor(default, "display"))
            lines += [
                "",
                f"The star sky's own share, raw at {top} samples: the default scene's linear error is "
                f"{corrected(d[3], fl[1]) / corrected(f[3], fl[0]):.2f}× the forest's and its display error "
                f"{corrected(d[4], fd[1]) / corrected(f[4], fd[0]):.2f}×.",
            ]
    return lines


def write_docs(result):
    body = section(result)
    path = REPO / "docs" / "performance.md"
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    if MARK_BEGIN in text:
        text = text[: text.index(MARK_BEGIN)] + body + text[text.index(MARK_END) + len(MARK_END) :]
    else:
        text = text.rstrip("\n") + "\n\n" + body + "\n"
    path.write_text(text, encoding="utf-8")


def equal_error(sweeps):
    return {f"{t} {m}": ratios(sweeps, m, t) for t, m in _measures(sweeps)}


def _without_note(argv):
    """The command-line arguments less ``--note`` and its sentence (the docs print the note apart)."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == "--note":
            skip = True
        elif not arg.startswith("--note="):
            out.append(arg)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--reference-samples", type=int, default=32, help="samples of each of the two references")
    parser.add_argument(
        "--samples", default=",".join(str(n) for n in SAMPLES), help="sample counts of the raw sweep ('' for none)"
    )
    parser.add_argument(
        "--product-samples",
        default=",".join(str(n) for n in PRODUCT_SAMPLES),
        help="sample counts of the sweep at make render's own Cycles settings ('' for none)",
    )
    parser.add_argument(
        "--preset-voxels",
        action="store_true",
        help="bake at the preset's voxels (render.py --preset-voxels), not the camera's (make render's default)",
    )
    parser.add_argument("--trees", default="1000,10000")
    parser.add_argument("--light-samples", type=int, default=8, help="samples of the aurora-light renders")
    parser.add_argument("--note", default="", help="a sentence on the conditions (e.g. a loaded machine)")
    parser.add_argument(
        "--docs-from",
        type=Path,
        default=None,
        metavar="JSON",
        help="only rewrite the docs section from a saved result (bench/results/landscape.json)",
    )
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    counts = {"raw": args.samples, "product": args.product_samples}
    sweep_samples = {t: tuple(int(v) for v in text.split(",") if v.strip()) for t, text in counts.items()}
    if args.docs_from is not None:
        result = json.loads(args.docs_from.read_text(encoding="utf-8"))
        result["equal_error"] = equal_error(result["sweeps"])
        write_docs(result)
        return 0
    global PRESET_VOXELS
    PRESET_VOXELS = args.preset_voxels
    load_start = os.getloadavg()[0]
    blender()
    render_speed.install()
    folder = Path(tempfile.mkdtemp(prefix="aurora-bench-landscape-"))
    kinds = ["aurora only", "forest"] + (["default"] if has_sky() else [])
    sweeps = {kind: noise_sweep(kind, size, args.reference_samples, sweep_samples, folder) for kind in kinds}
    light = aurora_light_cost(size, folder, args.light_samples)
    forest = [forest_cost(int(n), folder) for n in args.trees.split(",")]
    for row in forest:
        print(row, flush=True)
    result = {
        "size": size,
        "reference_samples": args.reference_samples,
        "voxels": "preset" if args.preset_voxels else "camera",
        "sky": has_sky(),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Blender {bpy.app.version_string}",
        "load_average": f"{load_start:.1f} / {os.getloadavg()[0]:.1f}",
        "command": "python bench/landscape.py " + " ".join(_without_note(argv if argv is not None else sys.argv[1:])),
        "note": args.note,
        "sweeps": sweeps,
        "equal_error": equal_error(sweeps),
        "aurora_light": light,
        "forest": forest,
    }
    out = REPO / "bench" / "results" / "landscape.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1), encoding="utf-8")
    write_docs(result)
    print(f"wrote {out} and docs/performance.md", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
