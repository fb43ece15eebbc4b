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

For each scene, renders at a range of sample counts, each twice (two seeds). Their *noise* is
what changes from one seed to the next, the RMS of the two renders' difference over √2 (the
noise of one render; no reference needed, and it is the error of an unbiased render against the
converged picture), measured two ways:

-   ``display noise``: in the picture a user sees, i.e. the render through the scene's view
    transform (the Exposure Rig's AgX, as ``make render``), 16-bit, RMS over pixels and channels
    in 8-bit code levels (1 = 1/255 of the output range). The view's code values are already
    perceptual, so equal levels are equal visible grain, however dark or bright the picture; a
    star's core and an aurora's highlight roll off there as they do on screen;
-   ``linear noise``: relative to the mean of the scene-linear image. A star is a tiny emitter
    10³–10⁴× the sky, so with stars this measures the stars' sub-pixel coverage alone.

With ``--reference-samples`` N > 0, each scene also gets a reference (twice, two seeds) and the
first render of each pair is measured against it (``display`` and ``linear`` *error*, the old
measures): that catches a denoiser's bias, which noise does not, as far as the reference's own
noise allows.

Two sweeps, every scene alike, one seed for all their renders:

-   ``raw`` (``--samples``): every pixel the given samples, no adaptive sampling, no denoiser:
    noise against samples;
-   ``product`` (``--product-samples``): the Cycles settings the scene builder leaves and
    ``make render`` renders with (its adaptive sampling and denoiser, read off the built scene,
    so the bench follows the product's defaults), the sample count being the most a pixel gets.

A reference is itself noisy: an error is reported less the averaged reference's own noise
(independent of the render's, so their variances subtract). That noise is the RMS of two
references' difference over every pixel, so its variance is known to a few per cent; errors are
compared down to where the reference holds 80 % of the measured variance (:data:`FLOOR_SHARE`),
where such an uncertainty moves the corrected error by about a tenth.

The figure of merit is the time each scene needs for the same noise (log-log interpolation, as
``bench/render_speed.py``), divided by the aurora-only time (goal ≤ 1.5×), for each measure.
The user's picture is ``make render``'s: the product's settings, seen through the view
transform, i.e. the *product, display noise* comparison.

A sweep too long for one run can be split: ``--merge earlier.json`` keeps that run's sweeps,
aurora-light and forest rows wherever this run does not make its own (e.g. the raw sweep in one
run, ``--samples ''`` and the product sweep in the next).

Writes ``bench/results/landscape.json`` and its section of ``docs/performance.md``.
Usage: ``python bench/landscape.py [--size 960x540] [--reference-samples 0] [--samples 1,2,4,8,16]
[--product-samples 16,32] [--merge JSON]``
(``make bench-landscape``; ``--docs-from bench/results/landscape.json`` only rewrites the docs).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import shlex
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
PRODUCT_SAMPLES = (128, 8)
"""The product sweep's sample counts (the most a pixel gets: ``make render``'s cap of 128, where
adaptive sampling stops the converged pixels early; at 8, under the adaptive minimum, every pixel
gets 8)."""
SEEDS = (7, 8)
"""The two seeds of every sweep render (the references use 0 and 1)."""
LEVELS = 255.0
"""Display noise unit: one 8-bit code level of the view's output."""
ROUNDING_LEVELS = 1.0 / math.sqrt(12.0)
"""RMS of rounding to whole 8-bit levels (uniform within ±½ level): the error an 8-bit PNG, which
``make render`` writes, carries on any picture; render noise well under it cannot be seen there."""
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
    # As scene_build's fallback world: the exposure follows the Exposure Rig, and the aurora's
    # environment light (aurora_addon.environment) can be added to it.
    world[scene_build.SKY_LUMINANCE_KEY] = scene_build.NIGHT_SKY_LUMINANCE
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


CANOPY_FROM_M = None
"""``--canopy-from``: the distance beyond which the forest is its far canopy (None: the add-on's default)."""


def scene_for(kind, size, folder):
    """One of the three scenes, built as ``scripts/render.py`` builds the default scene: the frame's
    size first, the aurora added at preview and baked at final quality with the camera's voxels,
    the star sky for the final resolution, then the Exposure Rig. Returns the scene, the Cycles
    settings the product left on it (:data:`PRODUCT_SETTINGS`) and its setup (:func:`setup_of`)."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(folder / "bench.blend"))  # one bake cache for every scene
    scene = bpy.context.scene
    scene.aurora_landscape.landscape = "TUNDRA" if kind == "aurora only" else "FOREST"
    if kind != "default" and hasattr(scene, "aurora_sky"):
        scene.aurora_sky.use_stars = False
    if CANOPY_FROM_M is not None:
        scene.aurora_landscape.canopy_from_m = CANOPY_FROM_M
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    if kind != "default":
        uniform_sky(scene)
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    if PRESET_VOXELS:
        # Add bakes the camera's voxels at Final unless told not to (as render.py --preset-voxels).
        assert bpy.ops.aurora.add(preset="folded_curtain", voxel_from_camera=False) == {"FINISHED"}
    else:
        assert bpy.ops.aurora.add(preset="folded_curtain", quality="PREVIEW") == {"FINISHED"}
        bpy.context.active_object.aurora.voxel_auto = True  # render.py's final quality: voxels from the camera
        assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    if kind == "default":
        assert bpy.ops.aurora.add_star_sky() == {"FINISHED"}  # star disks sized for this resolution, as render.py
    assert bpy.ops.aurora.exposure_rig() == {"FINISHED"}  # the view a user sees (render.py does the same)
    product = {name: getattr(scene.cycles, name) for name in PRODUCT_SETTINGS}
    setup = setup_of(scene)
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    return scene, product, setup


CYCLES_SETUP = (
    "samples_offset",
    "volume_biased",
    "volume_step_rate",
    "volume_max_steps",
    "volume_bounces",
    "max_bounces",
    "diffuse_bounces",
    "glossy_bounces",
    "transparent_max_bounces",
    "use_light_tree",
    "pixel_filter_type",
    "filter_width",
    "light_sampling_threshold",
    "sample_clamp_direct",
    "sample_clamp_indirect",
)
"""Scene Cycles settings that change a render's time or noise but not between a sweep's renders
(the adaptive sampling and denoiser settings, which do, are the treatment's: :func:`treat`)."""


def setup_of(scene) -> dict:
    """What a sweep's renders depend on besides their samples, seed and treatment: the bake (its
    cache file, named by the parameters' and the physics' hash; voxel size; along-B factor), the
    volume's render settings, the scene's Cycles settings (:data:`CYCLES_SETUP`), the view, the
    landscape and the star sky. :func:`merged` refuses to join runs whose setups differ."""
    aurora = next(o for o in scene.objects if o.type == "VOLUME")
    grid = aurora.aurora.to_params("FINAL").grid
    render = aurora.data.render
    land = scene.aurora_landscape
    landscape = importlib.import_module(f"{MODULE}.aurora_addon.landscape")
    stars = next((o for o in scene.objects if "aurora_star_count" in o), None)
    return {
        "blender": bpy.app.version_string,
        "bake": {
            "file": Path(bpy.path.abspath(aurora.data.filepath)).name,
            "voxel_size_m": grid.voxel_size_m,
            "along_field": grid.along_field,
        },
        "volume": {"step_size": render.step_size, "precision": render.precision, "space": render.space},
        "cycles": {name: getattr(scene.cycles, name) for name in CYCLES_SETUP if hasattr(scene.cycles, name)},
        "view": {
            "transform": scene.view_settings.view_transform,
            "look": scene.view_settings.look,
            "exposure": scene.view_settings.exposure,
        },
        "landscape": {
            "kind": land.landscape,
            "camera": land.camera,
            "seed": land.seed,
            "tree_density": land.tree_density,
            "trees": landscape.tree_count(scene),
            **({"canopy_from_m": land.canopy_from_m} if hasattr(land, "canopy_from_m") else {}),
        },
        "stars": int(stars["aurora_star_count"]) if stars is not None else 0,
        "world": scene.world.name if scene.world else None,
        "aurora_light": aurora_light_source(scene),
    }


def aurora_light_source(scene) -> str:
    """What lights the snow and trees with the aurora: its ``environment`` image (the add-on's
    default since it has one: aurora_addon.environment) or its ``volume`` through diffuse rays."""
    try:
        environment = importlib.import_module(f"{MODULE}.aurora_addon.environment")
    except ImportError:
        return "volume"
    return "environment" if environment.is_current(scene) else "volume"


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


def seed_noise(a, b):
    """The noise of one of two renders that differ only in their seed: RMS of their difference
    over √2 (their noises are independent and alike, so the difference's variance is twice one's)."""
    return float(np.sqrt(np.mean((a - b) ** 2)) / math.sqrt(2.0))


BANDS = 10
"""Horizontal bands of the frame (top first) over which a row's display noise is also given:
where in the picture the noise is (sky, treeline, foreground snow)."""


def band_noise(a, b, bands=BANDS):
    """:func:`seed_noise` over each of ``bands`` horizontal bands of equal height, top first
    (``a`` and ``b`` hold their rows top first)."""
    edges = np.linspace(0, a.shape[0], bands + 1).round().astype(int)
    return [seed_noise(a[lo:hi], b[lo:hi]) for lo, hi in zip(edges[:-1], edges[1:])]


def noise_sweep(kind, size, reference_samples, sweeps, folder, denoiser_check=True):
    """References (raw, two seeds; none if ``reference_samples`` is 0) and, per treatment in
    ``sweeps`` ({treatment: sample counts}), two renders per sample count (:data:`SEEDS`).

    A row is (kind, samples, seconds (mean of the two), linear error, display error, linear
    noise, display noise in levels, display noise in levels per band (:func:`band_noise`)), the
    errors None without a reference."""
    scene, product, setup = scene_for(kind, size, folder)
    treat(scene, product, "raw")
    # Every scene has the same camera, site and time, so the same star places (with or without stars).
    star_positions = star_pixels(scene)
    star_mask = star_windows_mask(star_positions, (size[1], size[0]))
    has_stars = setup["stars"] > 0
    extra = {"star_mask_share": float(star_mask.mean()), "stars_in_frame": len(star_positions)}
    if reference_samples > 0:
        lin_a, disp_a, ref_seconds = render_both(scene, reference_samples, 0, folder / f"{kind}_ref_a.exr")
        lin_b, disp_b, _ = render_both(scene, reference_samples, 1, folder / f"{kind}_ref_b.exr")
        reference_noise = render_speed.relative_rms(lin_b, lin_a) / math.sqrt(2.0)
        display_noise = render_speed.relative_rms(disp_b, disp_a) / math.sqrt(2.0)
        lin_ref, disp_ref = 0.5 * (lin_a + lin_b), 0.5 * (disp_a + disp_b)
        extra = {
            "reference_seconds": ref_seconds,
            "reference_noise": reference_noise,
            "reference_noise_display": display_noise,
        }
        print(
            f"{kind}: reference {reference_samples} spp {ref_seconds:.1f} s, own noise {reference_noise:.4f} "
            f"linear, {display_noise:.4f} display",
            flush=True,
        )
    out = {key: [] for key in TREATMENTS.values()}
    for treatment, samples_list in sweeps.items():
        treat(scene, product, treatment)
        for samples in samples_list:
            pair = [
                render_both(scene, samples, seed, folder / f"{kind}_{samples}_{treatment}_{seed}.exr") for seed in SEEDS
            ]
            (linear, display, seconds), (linear_b, display_b, seconds_b) = pair
            errors = (None, None)
            if reference_samples > 0:
                errors = (render_speed.relative_rms(linear, lin_ref), render_speed.relative_rms(display, disp_ref))
            row = (
                kind,
                samples,
                0.5 * (seconds + seconds_b),
                *errors,
                seed_noise(linear, linear_b) / float(np.mean(0.5 * (linear + linear_b))),
                seed_noise(display, display_b) * LEVELS,
                [LEVELS * v for v in band_noise(display[::-1], display_b[::-1])],  # image rows run bottom-up
                seed_noise(display[~star_mask], display_b[~star_mask]) * LEVELS,
                star_flux_noise(linear, linear_b, star_positions) if has_stars else None,
            )
            out[TREATMENTS[treatment]].append(row)
            print(
                f"{kind:12} {samples:4d} spp {treatment:8} {row[2]:7.2f} s  noise {row[5]:.4f} linear "
                f"{row[6]:.3f} display levels",
                flush=True,
            )
            if treatment == "product":
                last_product = (samples, linear, display)
    if denoiser_check and sweeps.get("product") and product["use_denoising"]:
        samples, linear, display = last_product
        treat(scene, product, "product")
        scene.cycles.use_denoising = False  # the same adaptive sampling: only the denoiser differs
        raw_linear, raw_display, _ = render_both(scene, samples, SEEDS[0], folder / f"{kind}_{samples}_undenoised.exr")
        extra["denoiser"] = denoiser_change(samples, raw_linear, raw_display, linear, display, setup["stars"] > 0)
        print(f"{kind}: the denoiser at {samples} spp: {extra['denoiser']}", flush=True)
    trees = importlib.import_module(f"{MODULE}.aurora_addon.landscape").tree_count(scene)
    return {**out, **extra, "trees": trees, "product_settings": product, "setup": setup}


STAR_MASK_RADIUS = 3
"""Half-width (px) of the window masked around each star's place for the noise off the stars: the
disk's 1.5 px radius (``star_size_px``) and the 1.5 px pixel filter."""


def star_pixels(scene):
    """(row from the bottom, column) of every catalogue star in the frame, from its apparent place
    (:func:`sky.star_field`, the site and time of the scene) through the scene camera: where the
    star sky draws them, whether or not this scene has one."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    sky = importlib.import_module(f"{MODULE}.aurora_addon.sky")
    astronomy = importlib.import_module(f"{MODULE}.physics.astronomy")
    field = sky.star_field(scene, astronomy.parse_utc(scene.aurora_sky.time_utc))
    width, height = scene.render.resolution_x, scene.render.resolution_y
    origin = scene.camera.matrix_world.translation
    out = []
    for direction in field["enu"]:
        x, y, z = world_to_camera_view(scene, scene.camera, origin + Vector(direction.tolist()) * 1e7)
        if z > 0 and 0 <= x < 1 and 0 <= y < 1:
            out.append((int(y * height), int(x * width)))
    return out


def star_windows_mask(positions, shape, half=STAR_MASK_RADIUS):
    """Boolean (rows bottom-up, columns): True within ``half`` px of a star's place."""
    mask = np.zeros(shape, dtype=bool)
    for r, c in positions:
        mask[max(0, r - half) : r + half + 1, max(0, c - half) : c + half + 1] = True
    return mask


def star_flux_noise(a, b, positions, half=None):
    """Seed-to-seed noise of the stars as points: each star's window flux (:func:`star_fluxes`)
    in the two renders, the RMS of their difference over √2, relative to the RMS flux, over the
    stars clear of the frame's border (``half``: :data:`STAR_WINDOW`). None without stars."""
    half = STAR_WINDOW if half is None else half
    h, w = a.shape[:2]
    inside = [(r, c) for r, c in positions if half + 1 <= r < h - half - 1 and half + 1 <= c < w - half - 1]
    if not inside:
        return None
    fa, fb = star_fluxes(a, inside, half), star_fluxes(b, inside, half)
    return float(np.sqrt(np.mean((fa - fb) ** 2)) / math.sqrt(2.0) / np.sqrt(np.mean((0.5 * (fa + fb)) ** 2)))


STAR_WINDOW = 2
"""Half-width (px) of the window a star's flux is summed over: 5×5 px, the disk (``star_size_px``)
and the pixel filter's spread; the background is the median of the ring just outside it."""


def star_fluxes(linear, positions, half=STAR_WINDOW):
    """Background-subtracted luminance summed over a (2·half+1)² window at each (row, column)."""
    lum = linear @ np.array([0.2126, 0.7152, 0.0722])
    out = []
    for r, c in positions:
        window = lum[r - half - 1 : r + half + 2, c - half - 1 : c + half + 2]
        ring = np.concatenate([window[0], window[-1], window[1:-1, 0], window[1:-1, -1]])
        out.append(float(window[1:-1, 1:-1].sum() - np.median(ring) * (2 * half + 1) ** 2))
    return np.array(out)


def bright_points(linear, count=100, rows=None, half=STAR_WINDOW):
    """The ``count`` brightest stars: local maxima of luminance that stand out of the sky around
    them, brightest by window flux over the ring's median, within ``rows`` (a slice; default: all
    rows clear of the border)."""
    lum = linear @ np.array([0.2126, 0.7152, 0.0722])
    h, w = lum.shape
    lo, hi = (rows.start, rows.stop) if rows is not None else (0, h)
    edge = half + 2
    candidates = []
    for r in range(max(lo, edge), min(hi, h - edge)):
        row = lum[r, edge:-edge]
        peak = np.nonzero(
            (row > lum[r - 1, edge:-edge])
            & (row >= lum[r + 1, edge:-edge])
            & (row > lum[r, edge - 1 : -edge - 1])
            & (row >= lum[r, edge + 1 : w - edge + 1])
        )[0]
        for c in peak + edge:
            # A star's own pixel, not a noise peak on its flank (the largest of its window) nor
            # of the sky (10 robust standard deviations of its ring above the ring's median).
            window = lum[r - half - 1 : r + half + 2, c - half - 1 : c + half + 2]
            ring = np.concatenate([window[0], window[-1], window[1:-1, 0], window[1:-1, -1]])
            median = np.median(ring)
            spread = 1.4826 * np.median(np.abs(ring - median))
            if lum[r, c] >= window[1:-1, 1:-1].max() and lum[r, c] > median + 10.0 * spread:
                candidates.append((r, int(c)))
    if not candidates:
        return []
    flux = star_fluxes(linear, candidates, half)
    order = np.argsort(flux)[::-1][:count]
    return [candidates[i] for i in order if flux[i] > 0]


def denoiser_change(samples, raw_linear, raw_display, linear, display, stars=True):
    """What the product's denoiser did to one render: the same seed, samples and adaptive
    sampling undenoised (the denoiser's input) against denoised. Mean display change (levels) per band, top first (a
    brightening or darkening bias: tree silhouettes, snow); RMS change (levels: about the noise
    taken out); and, with ``stars``, the flux of the brightest stars above the treeline (linear,
    window sums over the ring's median), denoised over raw: median and 10th–90th percentiles, for
    the 100 brightest and the 20 brightest."""
    # Image rows run bottom-up: the upper 45 % of the frame is sky above every treeline.
    top = slice(int(0.55 * raw_linear.shape[0]), raw_linear.shape[0])
    stars = bright_points(raw_linear, 100, top) if stars else []
    ratio = star_fluxes(linear, stars) / star_fluxes(raw_linear, stars) if stars else np.array([])

    def spread(values):
        if not len(values):
            return None
        return [float(np.percentile(values, q)) for q in (10, 50, 90)]

    edges = np.linspace(0, display.shape[0], BANDS + 1).round().astype(int)
    d, r = display[::-1], raw_display[::-1]
    return {
        "samples": samples,
        "mean_change_levels_by_band": [float(LEVELS * (d[a:b] - r[a:b]).mean()) for a, b in zip(edges[:-1], edges[1:])],
        "rms_change_levels": float(LEVELS * np.sqrt(np.mean((d - r) ** 2))),
        "stars": len(stars),
        "star_flux_ratio_p10_p50_p90": spread(ratio),
        "brightest_20_star_flux_ratio_p10_p50_p90": spread(ratio[:20]),
    }


def aurora_light_cost(size, folder, samples=16, treatment="raw"):
    """Render time of the aurora-only scene with the aurora lighting the snow (the add-on's way: its
    environment image, where the add-on has one), with the aurora volume lighting it through diffuse
    rays instead (the image switched off), and with no aurora light at all (the image off and the
    volume hidden from every ray but camera rays), at equal samples; and the snow's brightening
    each way. ``treatment`` (:func:`treat`): ``raw``, every pixel ``samples``; ``product``, make
    render's adaptive sampling and denoiser with ``samples`` the most a pixel gets, where the cost
    is what the adaptive sampler spends on the aurora-lit snow's noise."""
    scene, product, setup = scene_for("aurora only", size, folder)
    treat(scene, product, treatment)
    aurora = next(o for o in scene.objects if o.type == "VOLUME")
    lit, lit_seconds = render_speed.render(scene, samples, 3, folder / "lit.exr")
    out = {"samples": samples, "treatment": treatment, "source": setup["aurora_light"]}
    if setup["aurora_light"] == "environment":
        environment = importlib.import_module(f"{MODULE}.aurora_addon.environment")
        environment.detach(scene.world)
        environment.sync(scene)  # the volume visible to every ray again: it lights the snow itself
        volume_lit, out["seconds_volume_lit"] = render_speed.render(scene, samples, 3, folder / "volume_lit.exr")
    for name in ("visible_diffuse", "visible_glossy", "visible_shadow"):
        setattr(aurora, name, False)
    dark, dark_seconds = render_speed.render(scene, samples, 3, folder / "unlit.exr")
    lum = np.array([0.2126, 0.7152, 0.0722])
    bottom = max(1, size[1] // 10)  # the bottom tenth of the frame is snow only (EXR rows run bottom-up)
    snow_dark = float((dark[:bottom] @ lum).mean())
    out.update(
        seconds_lit=lit_seconds,
        seconds_unlit=dark_seconds,
        snow_brightening=float((lit[:bottom] @ lum).mean()) / snow_dark,
    )
    if "seconds_volume_lit" in out:
        out["snow_brightening_volume_lit"] = float((volume_lit[:bottom] @ lum).mean()) / snow_dark
    return out


def forest_cost(trees, folder):
    """Build time, tree count, Cycles' memory (240×135, 1 sample), the process's resident peak
    during that render (above its RSS when the render starts) and its RSS growth over build and render."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    scene = bpy.context.scene
    land = scene.aurora_landscape
    land.landscape = "FOREST"
    # Trees ≈ density × area × 0.65 (35 % glades) over the 2 km forest radius, every one instanced
    # (no far canopy): the cost of instancing that many.
    land.tree_density = trees / (math.pi * land.forest_radius_m**2 / 1e4 * 0.65)
    if hasattr(land, "canopy_from_m"):
        land.canopy_from_m = land.forest_radius_m
    rss_before = rss_mb()
    start = time.perf_counter()
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    build_seconds = time.perf_counter() - start
    landscape = importlib.import_module(f"{MODULE}.aurora_addon.landscape")
    count = landscape.tree_count(scene)
    variant_tris = sum(len(o.data.polygons) for o in bpy.data.objects if o.name.startswith("Aurora Conifer"))
    mean_tris = variant_tris / max(1, len([o for o in bpy.data.objects if o.name.startswith("Aurora Conifer")]))
    stats = []
    handler = lambda text, *_: stats.append(text)  # noqa: E731
    bpy.app.handlers.render_stats.append(handler)
    scene.render.resolution_x, scene.render.resolution_y = 240, 135
    scene.cycles.samples = 1
    scene.render.filepath = str(folder / f"trees_{trees}.png")
    rss_at_render = rss_mb()
    reset_peak_rss()
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    render_seconds = time.perf_counter() - start
    render_peak = rss_mb("VmHWM:")
    bpy.app.handlers.render_stats.remove(handler)
    return {
        "requested": trees,
        "trees": count,
        "build_seconds": build_seconds,
        "render_seconds_240x135_1spp": render_seconds,
        "cycles_peak_mb": cycles_memory_mb(stats),
        "render_rss_peak_growth_mb": render_peak - rss_at_render,
        "rss_growth_mb": rss_mb() - rss_before,
        "instanced_triangles": variant_tris,
        "realized_triangles": int(round(mean_tris * count)),
    }


def rss_mb(field: str = "VmRSS:") -> float:
    """The process's resident memory (``VmRSS``) or its resident peak (``VmHWM``), MB (Linux)."""
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith(field):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def reset_peak_rss() -> None:
    """Start the process's resident peak (``VmHWM``) afresh at its present RSS (Linux: writing 5
    to ``/proc/self/clear_refs``), so the next reading is the peak of what follows."""
    with open("/proc/self/clear_refs", "w", encoding="ascii") as refs:
        refs.write("5")


def cycles_memory_mb(stats) -> float:
    """Cycles' peak memory from a render's stats lines: its own ``Peak`` where it gives one (4.5:
    ``Fra:1 Mem:8.57M (Peak 8.57M) | ... | Mem:0.26M, Peak:0.26M | ...``, Blender's memory first,
    Cycles' last), else the largest ``Mem`` of the render's updates (5.3 prints only ``Mem: 12M``,
    Cycles' memory in use at each update, so that is the peak as far as the updates see it);
    NaN when no line gives either."""
    for label in ("Peak", "Mem"):
        values = [v for v in (stats_mb(text, label) for text in stats) if not math.isnan(v)]
        if values:
            return max(values)
    return float("nan")


def stats_mb(text: str, label: str = "Peak") -> float:
    """The last ``label`` (``Peak`` or ``Mem``) figure of a Cycles stats line, MB (K, M, G); NaN if none."""
    import re

    found = re.findall(rf"{label}[: ]+([\d.]+)\s*([KMG])", text)
    if not found:
        return float("nan")
    value, unit = found[-1]
    return float(value) * {"K": 1.0 / 1024.0, "M": 1.0, "G": 1024.0}[unit]


METRICS = {
    "display noise off stars": (8, None),
    "display noise": (6, None),
    "linear noise": (5, None),
    "display error": (4, "reference_noise_display"),
    "linear error": (3, "reference_noise"),
}
"""Measure: (its column in a sweep row, the key of the reference's own noise; None for the
seed-to-seed noise, which needs no reference)."""

TREATMENTS = {"raw": "rows", "product": "product"}
"""How the renders were treated (:func:`treat`): the key of their rows in a sweep."""


def reference_floor(sweep, metric):
    """The averaged reference's own noise (relative RMS): one reference's, over √2 for two seeds;
    0 for the seed-to-seed noise."""
    key = METRICS[metric][1]
    return 0.0 if key is None else sweep.get(key, math.inf) / math.sqrt(2.0)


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
        if len(r) > column and r[column] is not None and FLOOR_SHARE * r[column] ** 2 >= floor**2
    ]


def ratios(sweeps, metric="linear noise", treatment="raw"):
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


UNITS = {
    "display noise off stars": "levels",
    "display noise": "levels",
    "linear noise": "",
    "display error": "",
    "linear error": "",
}
"""The unit each measure's figures carry in the docs."""


def _figure(value, metric) -> str:
    """A measure's value as the docs print it: levels with two decimals, relative ones with four."""
    return f"{value:.2f}" if metric.startswith("display noise") else f"{value:.4f}"


def _equal_error_table(sweeps, entries, metric):
    kinds = [k for k in sweeps if k != "aurora only"]
    unit = f" ({UNITS[metric]})" if UNITS[metric] else ""
    lines = [
        f"| {metric}{unit} | aurora only s | " + " | ".join(kinds) + " |",
        "|---|---|" + "---|" * len(kinds),
    ]
    for entry in entries:
        cells = []
        for kind in kinds:
            t = entry.get(kind)
            cells.append("—" if t is None else f"{t:.2f} s ({t / entry['aurora only']:.2f}×)")
        lines.append(f"| {_figure(entry['error'], metric)} | {entry['aurora only']:.2f} | " + " | ".join(cells) + " |")
    return lines if entries else ["(no level reached by the aurora-only scene that the others reach)"]


MIN_EXTRAPOLATION_SLOPE = -0.25
"""Noise falling more slowly than samples^-0.25 between two renders (a denoiser's residue, which
is no power law) is not extrapolated: the level is then called out of reach along that slope."""


USER_METRIC = "display noise off stars"
"""The noise of the goal (the user's picture: see :func:`section`)."""


def time_to_level(rows, target):
    """(seconds, how) a scene's rows (:func:`sweep_rows`) need to reach ``target``: log-log between
    its measured points where the level lies within them, else extrapolated (flagged): noise along
    its two nearest points' power of the samples, time in proportion to the samples from the nearer
    one; (None, how) where its noise falls more slowly than :data:`MIN_EXTRAPOLATION_SLOPE`, (None,
    None) with fewer than two rows."""
    rows = sorted(rows, key=lambda r: r[1])
    seconds = time_at_error(rows, target)
    if seconds is not None:
        return seconds, "interpolated"
    if len(rows) < 2:
        return None, None
    ends = rows[-2:] if target < min(r[3] for r in rows) else rows[:2]
    (_, n0, _, e0), (_, n1, t1, e1) = ends
    slope = math.log(e1 / e0) / math.log(n1 / n0) if e0 > 0 and e1 > 0 else 0.0  # noise ∝ samples^slope
    how = f"extrapolated along its {n0}–{n1} spp noise slope, samples^{slope:.2f}"
    if slope > MIN_EXTRAPOLATION_SLOPE:
        return None, how
    # The samples that reach the level along that slope, at the nearer render's time per sample.
    return t1 * (target / e1) ** (1.0 / slope), how


def as_clean_as_make_render(sweeps, metric=USER_METRIC, treatment="product"):
    """Per other scene: the time it needs to be as clean (``metric``) as the aurora-only scene at
    the treatment's top sample count (``make render``'s 32), over that render's time
    (:func:`time_to_level`). Returns {kind: (ratio, seconds, how)} (ratio and seconds None where
    out of reach) and the aurora-only row used ((samples, seconds, level)); ({}, None) without rows."""
    base_rows = sweep_rows(sweeps["aurora only"], metric, treatment)
    if not base_rows:
        return {}, None
    top = max(base_rows, key=lambda r: r[1])
    target, base_seconds = top[3], top[2]
    out = {}
    for kind, sweep in sweeps.items():
        rows = sweep_rows(sweep, metric, treatment)
        if kind == "aurora only" or not rows:
            continue
        seconds, how = time_to_level(rows, target)
        if how is not None:
            out[kind] = (None if seconds is None else seconds / base_seconds, seconds, how)
    return out, (top[1], base_seconds, target)


def under_the_rounding(sweeps, metric=USER_METRIC, treatment="product"):
    """Per scene: (seconds, how) to reach the 8-bit output's own rounding, :data:`ROUNDING_LEVELS`
    (:func:`time_to_level`): the time to a picture whose grain an 8-bit PNG cannot show apart from
    a converged one's."""
    out = {}
    for kind, sweep in sweeps.items():
        rows = sweep_rows(sweep, metric, treatment)
        if rows:
            out[kind] = time_to_level(rows, ROUNDING_LEVELS)
    return out


def _mask_share(sweeps):
    """The share of the frame the star windows mask (recorded with each sweep), None if none recorded."""
    return next((s["star_mask_share"] for s in sweeps.values() if "star_mask_share" in s), None)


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
    """Why two scenes share no level: the range each reaches (corrected errors or noise, samples)."""
    rows, base = sweep_rows(sweeps[kind], metric, treatment), sweep_rows(sweeps["aurora only"], metric, treatment)
    if not rows or not base:
        scene = kind if not rows else "the aurora-only scene"
        return f" ({scene}'s errors are all within its reference's noise)"
    low, high = min(rows, key=lambda r: r[3]), max(base, key=lambda r: r[3])
    if low[3] > high[3]:
        return (
            f" (its lowest, {_figure(low[3], metric)} at {low[1]} spp, is above the aurora-only scene's highest, "
            f"{_figure(high[3], metric)} at {high[1]} spp)"
        )
    return ""


def _has(sweeps, metric, treatment) -> bool:
    """Whether every scene has rows of this treatment that hold this measure."""
    column = METRICS[metric][0]
    rows = [s.get(TREATMENTS[treatment], []) for s in sweeps.values()]
    return all(r and all(len(x) > column and x[column] is not None for x in r) for r in rows)


def _measures(sweeps):
    """(treatment, metric) pairs the sweeps hold, the user's picture (product, display noise) first."""
    return [(t, m) for t in ("product", "raw") for m in METRICS if _has(sweeps, m, t)]


def _forest_text(sweeps) -> str:
    """How the forest scenes draw their forest, as their setups recorded it ("" before the far canopy)."""
    land = next((s["setup"]["landscape"] for k, s in sweeps.items() if k != "aurora only" and "setup" in s), {})
    if "canopy_from_m" not in land:
        return ""
    return (
        f" The forest scenes' *trees* are the instanced ones, out to {land['canopy_from_m']:g} m; beyond, to the "
        "forest radius, the forest is its far canopy (one mesh: `aurora_addon.terrain.canopy_shell`)."
    )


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
    cycles = next((s["setup"]["cycles"] for s in sweeps.values() if s.get("setup")), {})
    kind = cycles.get("pixel_filter_type")
    filters = {"BOX": "box", "GAUSSIAN": "Gaussian", "BLACKMAN_HARRIS": "Blackman-Harris"}
    pixel = f" and a {cycles['filter_width']:g} px {filters.get(kind, kind)} pixel filter" if kind else ""
    return (
        f" *Product*: the same scene with the Cycles settings `make render` renders with, {adaptive}, "
        f"{denoiser}{pixel}; the sample count is the maximum a pixel gets (every render, raw or product, "
        "uses the scene's pixel filter)."
    )


def _runs_text(result) -> str:
    """Where the result was recorded: its command and load, and those of any run merged into it."""
    # merged() appends each earlier run after the runs merged into it, so the list is in recording order.
    runs = [*result.get("merged", []), result]
    parts = [
        f"`{run.get('command', '?').split(' --note ')[0]}` (load average {run.get('load_average', '?')}, "
        f"1 min, at the start and end)"
        for run in runs
    ]
    return ("Commands: " if len(parts) > 1 else "Command: ") + "; then ".join(parts) + "."


def _cell(row, column, floor, metric):
    if len(row) <= column or row[column] is None:
        return "—"
    return _figure(corrected(row[column], floor), metric)


def section(result) -> str:
    """The docs section, from a recorded result alone (tests/physics/test_figures.py checks it)."""
    size, sweeps = result["size"], result["sweeps"]
    measures = _measures(sweeps)
    has_reference = result.get("reference_samples", 0) > 0
    lines = [
        MARK_BEGIN,
        "## Landscape: forest, sky and the aurora's light on the snow",
        "",
        f"`make bench-landscape` (`bench/landscape.py`), {size[0]}×{size[1]}, Cycles CPU, "
        f"{result['machine']}. {_runs_text(result)} {result['note']}".rstrip(),
        "",
        "Render time and noise against samples. Every render is made twice (two seeds); its *noise* is what "
        "changes from one seed to the next (the RMS of the two renders' difference over √2, the error of an "
        "unbiased render against the converged picture, with no reference needed): *display noise*, in the picture "
        "a user sees (the AgX view of the Exposure Rig, 16-bit), RMS over pixels and channels in 8-bit code levels "
        "(1 = 1/255 of the output range: the view's code values are perceptual, so equal levels are equal visible "
        "grain however dark the picture); *linear noise*, relative to the scene-linear image's mean."
        + (
            f" *Error*: the first render of each pair against the scene's own {result['reference_samples']}-sample "
            f"reference (two seeds averaged), less that reference's own noise (the *floor* row; levels where it is "
            f"over {FLOOR_SHARE:.0%} of the measured variance are left out of the comparisons)."
            if has_reference
            else ""
        )
        + " *Raw*: every pixel the given samples, no denoiser."
        + _product_text(sweeps)
        + _forest_text(sweeps),
        "",
        "| scene | trees | samples | treatment | seconds | display noise off stars (levels) | display noise "
        "(levels) | star flux noise | linear noise " + ("| display error | linear error |" if has_reference else "|"),
        "|---|---|---|---|---|---|---|---|---|" + ("---|---|" if has_reference else ""),
    ]
    for kind, sweep in sweeps.items():
        floor_d, floor_l = reference_floor(sweep, "display error"), reference_floor(sweep, "linear error")
        if has_reference and "reference_seconds" in sweep:
            lines.append(
                f"| {kind} | {sweep['trees']:,} | {result['reference_samples']}×2 (floor) | raw | "
                f"{sweep['reference_seconds']:.2f} | — | — | — | — | {floor_d:.4f} | {floor_l:.4f} |"
            )
        for treatment, key in TREATMENTS.items():
            for row in sweep.get(key, []):
                cells = [
                    _cell(row, 8, 0.0, "display noise off stars"),
                    _cell(row, 6, 0.0, "display noise"),
                    "—" if len(row) <= 9 or row[9] is None else f"{row[9]:.1%}",
                    _cell(row, 5, 0.0, "linear noise"),
                ]
                if has_reference:
                    cells += [_cell(row, 4, floor_d, "display error"), _cell(row, 3, floor_l, "linear error")]
                lines.append(
                    f"| {kind} | {sweep['trees']:,} | {row[1]} | {treatment} | {row[2]:.2f} | "
                    + " | ".join(cells)
                    + " |"
                )
    verdicts = []
    for treatment, metric in measures:
        entries = ratios(sweeps, metric, treatment)
        lines += [
            "",
            f"Time for equal *{metric}*, {treatment}, relative to the aurora-only scene (goal: ≤ 1.5×):",
            "",
        ]
        lines += _equal_error_table(sweeps, entries, metric)
        for kind, span in _summary(sweeps, entries).items():
            if span is None:
                verdicts.append(
                    f"{kind}, {treatment} {metric}: no shared level{_apart(sweeps, kind, metric, treatment)}"
                )
            else:
                met = "met" if span[1] <= 1.5 else "not met"
                verdicts.append(f"{kind}, {treatment} {metric}: {span[0]:.2f}–{span[1]:.2f}× ({met})")
    clean, base = as_clean_as_make_render(sweeps)
    if base is not None:
        said = "; ".join(
            f"the {kind} scene {seconds:.1f} s, {ratio:.2f}× ({how}; {'met' if ratio <= 1.5 else 'not met'})"
            if ratio is not None
            else f"the {kind} scene out of reach along its own slope ({how}; not met)"
            for kind, (ratio, seconds, how) in clean.items()
        )
        verdicts.append(
            f"as clean as the aurora-only scene's `make render` picture ({base[0]} samples, "
            f"{_figure(base[2], 'display noise')} levels in {base[1]:.1f} s): {said or 'no scene to compare'}"
        )
    rounding = under_the_rounding(sweeps)
    base = rounding.get("aurora only", (None, None))[0]
    if base is not None:
        said = "; ".join(
            f"the {kind} scene "
            + (
                f"{seconds:.1f} s, {seconds / base:.2f}× ({how}; {'met' if seconds / base <= 1.5 else 'not met'})"
                if seconds is not None
                else f"out of reach along its own slope ({how}; not met)"
            )
            for kind, (seconds, how) in rounding.items()
            if kind != "aurora only" and how is not None
        )
        verdicts.append(
            f"grain under the 8-bit rounding ({ROUNDING_LEVELS:.2f} levels, off the stars): the aurora-only scene "
            f"{base:.1f} s ({rounding['aurora only'][1]}); {said or 'no scene to compare'}"
        )
    user = [
        v
        for v in verdicts
        if f", product {USER_METRIC}:" in v or v.startswith("as clean as") or v.startswith("grain under")
    ]
    others = [v for v in verdicts if v not in user]
    lines += [
        "",
        "*Equal noise*, for the goal, means equal noise in the picture the user gets: `make render`'s image, "
        "rendered at the product's Cycles settings (adaptive sampling, denoiser) and seen through the Exposure "
        "Rig's AgX view as an 8-bit PNG, i.e. the *product, display noise off stars* comparison, with the stars "
        "judged as the points they are. A star is a 1.5-pixel cone of light 10–10⁴× a sky pixel's flux: from "
        "one seed to the next its few pixels share its light differently, which moves the per-pixel RMS by "
        "many levels yet is not grain anyone sees in a still (a point of the same brightness at the same "
        "place); what one can see is its brightness, so the stars are measured by their *star flux noise* (each "
        f"star's {2 * STAR_WINDOW + 1}×{2 * STAR_WINDOW + 1}-pixel flux, seed to seed, relative RMS over the stars "
        f"in the frame), and the grain by the display noise of every pixel more than {STAR_MASK_RADIUS} px from "
        "a catalogue star's place (the same pixels in every scene: the stars' places do not depend on whether a "
        "scene draws them"
        + (f"; {share:.1%} of the frame is masked" if (share := _mask_share(sweeps)) is not None else "")
        + "). Whole-frame display noise, linear noise and the raw sweep are diagnostics: they say where the noise "
        "comes from, not what the user sees.",
        "",
        "Goal (forest and stars ≤ 1.5× the aurora-only time at equal noise in the user's picture): "
        + ("; ".join(user) if user else "not measured (no product sweep with display noise in this result)")
        + "."
        + (" Diagnostics: " + "; ".join(others) + "." if others else ""),
    ]
    light = result.get("aurora_light")
    if light:
        settings = (
            f"make render's settings (adaptive sampling, at most {light['samples']} samples a pixel, denoiser)"
            if light.get("treatment") == "product"
            else f"{light['samples']} samples"
        )
        if light.get("source") == "environment":
            text = (
                f"The aurora's light on the snow (aurora-only scene, {settings}), from its environment image (the "
                f"add-on's way): {light['seconds_lit']:.2f} s; from the volume through diffuse rays instead "
                f"{light['seconds_volume_lit']:.2f} s; without aurora light {light['seconds_unlit']:.2f} s "
                f"({light['seconds_lit'] / light['seconds_unlit']:.2f}× and "
                f"{light['seconds_volume_lit'] / light['seconds_unlit']:.2f}×). It brightens the snow "
                f"{light['snow_brightening']:.3f}× lit by the image, {light['snow_brightening_volume_lit']:.3f}× "
                "by the volume."
            )
        else:
            text = (
                f"The aurora's light on the snow (aurora visible to diffuse rays, the add-on's setting) at {settings}: "
                f"{light['seconds_lit']:.2f} s against {light['seconds_unlit']:.2f} s with "
                f"the volume hidden from diffuse rays ({light['seconds_lit'] / light['seconds_unlit']:.2f}×); it "
                f"brightens the snow {light['snow_brightening']:.2f}×."
            )
        lines += ["", text]
    lines += [
        "",
        "Forest memory and build time (Geometry-Nodes instances, never realized, every tree instanced out to the "
        "2 km forest radius; render 240×135, 1 sample):",
        "",
        "| trees | build s | render s | Cycles memory MB | render's resident peak MB | process RSS growth MB "
        "| triangles stored | triangles if realized |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in result["forest"]:
        memory = row.get("cycles_peak_mb", math.nan)
        peak = row.get("render_rss_peak_growth_mb")
        lines.append(
            f"| {row['trees']:,} | {row['build_seconds']:.2f} | {row['render_seconds_240x135_1spp']:.2f} | "
            + ("—" if math.isnan(memory) else f"{memory:.0f}")
            + " | "
            + ("—" if peak is None else f"+{peak:.0f}")
            + f" | {row['rss_growth_mb']:.0f} | {row['instanced_triangles']:,} | {row['realized_triangles']:,} |"
        )
    if result["forest"]:
        lines += [
            "",
            "*Cycles memory*: the largest memory Cycles reports during the render (5.3 prints only the memory in "
            "use at each update, 4.5 its own peak); *render's resident peak*: the process's resident high-water "
            "mark over the render above its size when the render starts; *RSS growth*: over build and render.",
        ]
    lines += _denoiser(sweeps)
    lines += _equal_samples(sweeps)
    lines += _bands(sweeps)
    lines += ["", MARK_END]
    return "\n".join(lines)


def _at_equal_samples(sweeps, kind, key):
    """(samples, time ratio, this scene's row, the aurora-only row) at each sample count both have."""
    base = {r[1]: r for r in sweeps["aurora only"].get(key, [])}
    return [(r[1], r[2] / base[r[1]][2], r, base[r[1]]) for r in sweeps[kind].get(key, []) if r[1] in base]


def _error_text(sweep, row, metric):
    """A measure's value; an error "within the reference's noise" where the floor holds most of it."""
    column = METRICS[metric][0]
    floor = reference_floor(sweep, metric)
    if FLOOR_SHARE * row[column] ** 2 < floor**2:
        return f"≤ {row[column]:.4f} (within the reference's noise)"
    return _figure(corrected(row[column], floor), metric) + (" levels" if metric.startswith("display noise") else "")


def _rounding_text(row, base) -> str:
    """Both pictures' display noise (off the stars, where recorded) against the 8-bit output's own
    rounding (:data:`ROUNDING_LEVELS`)."""
    column = 8 if len(row) > 8 and len(base) > 8 else 6  # the noise off the stars where recorded
    if len(row) <= column or row[column] is None or base[column] is None:
        return ""
    side = {True: "under", False: "over"}
    a, b = row[column] <= ROUNDING_LEVELS, base[column] <= ROUNDING_LEVELS
    where = f"both {side[a]}" if a == b else f"this scene's {side[a]}, the aurora-only scene's {side[b]}"
    return f" Against the {ROUNDING_LEVELS:.2f} levels an 8-bit PNG's own rounding carries: {where}."


def _equal_samples(sweeps):
    """Paragraphs on the scenes at equal samples: time per sample, and the product's picture."""
    lines = []
    for kind in [k for k in sweeps if k != "aurora only"]:
        raw = _at_equal_samples(sweeps, kind, "rows")
        if raw:
            per_sample = ", ".join(f"{ratio:.2f}× ({n} spp)" for n, ratio, _, _ in raw)
            lines += ["", f"At equal samples (raw) the {kind} scene takes {per_sample} the aurora-only time."]
        product = _at_equal_samples(sweeps, kind, "product")
        metrics = [m for m in METRICS if _has(sweeps, m, "product")]
        for n, ratio, row, base in product:
            said = ", ".join(
                f"{m} {_error_text(sweeps[kind], row, m)} against {_error_text(sweeps['aurora only'], base, m)}"
                for m in metrics
            )
            lines += [
                "",
                f"At the product's settings and {n} samples the {kind} scene takes {ratio:.2f}× the aurora-only "
                f"time; {said} (aurora only).{_rounding_text(row, base)}",
            ]
    forest, default = sweeps.get("forest"), sweeps.get("default")
    if forest is not None and default is not None and _has(sweeps, "display noise", "raw"):
        top = max((r[1] for r in default["rows"]), default=None)
        pair = [(f, d) for f in forest["rows"] for d in default["rows"] if f[1] == d[1] == top]
        if pair:
            f, d = pair[0]
            lines += [
                "",
                f"The star sky's own share, raw at {top} samples: the default scene's linear noise is "
                f"{d[5] / f[5]:.2f}× the forest's and its display noise {d[6] / f[6]:.2f}×.",
            ]
    return lines


def _denoiser(sweeps):
    """What the product's denoiser changed, per scene that recorded it (:func:`denoiser_change`)."""
    lines = []
    for kind, sweep in sweeps.items():
        change = sweep.get("denoiser")
        if not change:
            continue
        bands = ", ".join(f"{v:+.2f}" for v in change["mean_change_levels_by_band"])
        text = (
            f"The denoiser in the {kind} scene at {change['samples']} samples (the same render undenoised, same "
            f"seed, against denoised): it changes the picture by {change['rms_change_levels']:.2f} levels RMS (the "
            f"noise it takes out), and its mean by band, top first: {bands} levels."
        )
        if change["stars"] and change["star_flux_ratio_p10_p50_p90"]:
            p10, p50, p90 = change["star_flux_ratio_p10_p50_p90"]
            b10, b50, b90 = change["brightest_20_star_flux_ratio_p10_p50_p90"]
            text += (
                f" The {change['stars']} brightest stars above the treeline keep {p50:.2f} of their flux (median; "
                f"10th–90th percentile {p10:.2f}–{p90:.2f}), the 20 brightest {b50:.2f} ({b10:.2f}–{b90:.2f})."
            )
        lines += ["", text]
    return lines


def _bands(sweeps):
    """A table of the display noise by horizontal band, for every row that records it."""
    rows = [(kind, t, r) for kind, s in sweeps.items() for t, key in TREATMENTS.items() for r in s.get(key, [])]
    rows = [(kind, t, r) for kind, t, r in rows if len(r) > 7 and r[7]]
    if not rows:
        return []
    count = len(rows[0][2][7])
    lines = [
        "",
        f"Where the noise is: display noise (levels) in {count} horizontal bands of the frame, top first:",
        "",
        "| scene | samples | treatment | " + " | ".join(str(i + 1) for i in range(count)) + " |",
        "|---|---|---|" + "---|" * count,
    ]
    for kind, treatment, row in rows:
        lines.append(f"| {kind} | {row[1]} | {treatment} | " + " | ".join(f"{v:.2f}" for v in row[7]) + " |")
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


KINDS = ("aurora only", "forest", "default")
"""The scenes, in the order the bench renders and the docs list them (``default`` only with a sky module)."""

SHARED_SETUP = ("blender", "bake", "volume", "cycles", "view", "aurora_light")
"""The parts of a scene's setup (:func:`setup_of`) every scene of one result must share."""


def _differences(a, b, path=""):
    """The key paths (``bake.voxel_size_m``) where two nested dicts differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += _differences(a.get(key), b.get(key), f"{path}.{key}" if path else key)
        return out
    return [] if a == b else [(path, a, b)]


def merged(result, earlier):
    """``result`` with ``earlier``'s sweep rows, aurora-light and forest rows wherever ``result``
    has none of its own. Both runs must be of the same size, voxels and reference samples, and
    every scene both measure must have the same setup (:func:`setup_of`: the same bake, volume and
    Cycles settings, view, landscape and stars): rows of different bakes or scenes are not one
    sweep. Raises ``ValueError`` naming what differs."""
    for key in ("size", "voxels", "reference_samples"):
        if list(np.atleast_1d(result[key])) != list(np.atleast_1d(earlier[key])):
            raise ValueError(f"--merge: the earlier run's {key} is {earlier[key]}, this run's {result[key]}")
    for kind, sweep in result["sweeps"].items():
        before = earlier["sweeps"].get(kind)
        if before is None:
            continue
        if "setup" not in before or "setup" not in sweep:
            which = "earlier" if "setup" not in before else "this"
            raise ValueError(
                f"--merge: the {which} run's '{kind}' scene records no setup (bake, volume and Cycles settings), "
                "so it cannot be shown to be the same scene: rerun it with this bench/landscape.py"
            )
        differ = _differences(before["setup"], sweep["setup"])
        if differ:
            said = "; ".join(f"{key}: {a!r} earlier, {b!r} now" for key, a, b in differ)
            raise ValueError(f"--merge: the '{kind}' scene differs from the earlier run's ({said}); not merged")
    out = dict(result)
    sweeps = {}
    for kind in [k for k in KINDS if k in result["sweeps"] or k in earlier["sweeps"]]:
        before, sweep = earlier["sweeps"].get(kind, {}), result["sweeps"].get(kind, {})
        joined = dict(before)
        joined.update({k: v for k, v in sweep.items() if v or k not in before})
        for key in TREATMENTS.values():
            joined[key] = sweep.get(key) or before.get(key, [])
        sweeps[kind] = joined
    # Scenes measured in different runs are compared with each other: what every scene shares
    # (the bake, the volume's and Cycles' settings, the view, Blender) must be the same in all.
    if unrecorded := [kind for kind, sweep in sweeps.items() if "setup" not in sweep]:
        raise ValueError(
            f"--merge: the '{unrecorded[0]}' scene records no setup (bake, volume and Cycles settings), so it "
            "cannot be shown to share the other scenes' bake: rerun it with this bench/landscape.py"
        )
    first = next(iter(sweeps))
    for kind, sweep in sweeps.items():
        shared = {key: sweep["setup"].get(key) for key in SHARED_SETUP}
        differ = _differences({key: sweeps[first]["setup"].get(key) for key in SHARED_SETUP}, shared)
        if differ:
            said = "; ".join(f"{key}: {a!r} in '{first}', {b!r} in '{kind}'" for key, a, b in differ)
            raise ValueError(f"--merge: the scenes of the two runs do not share one bake and settings ({said})")
    # Product rows are compared across scenes at equal noise: they must come from one product
    # (its adaptive sampling and denoiser), or a scene measured before a change of the product's
    # threshold would be weighed against one measured after it.
    with_product = [kind for kind, sweep in sweeps.items() if sweep.get("product")]
    for kind in with_product[1:]:
        base, this = with_product[0], sweeps[kind]
        differ = _differences(sweeps[base].get("product_settings"), this.get("product_settings"))
        if differ:
            said = "; ".join(f"{key}: {a!r} in '{base}', {b!r} in '{kind}'" for key, a, b in differ)
            raise ValueError(f"--merge: the scenes' product rows were rendered at different product settings ({said})")
    out["sweeps"] = sweeps
    for key in ("aurora_light", "forest"):
        if not result.get(key):
            out[key] = earlier.get(key)
    out["merged"] = [
        *earlier.get("merged", []),
        {"command": earlier.get("command", "?"), "load_average": earlier.get("load_average", "?")},
    ]
    if earlier.get("note") and earlier["note"] not in result.get("note", ""):
        out["note"] = (earlier["note"] + " " + result.get("note", "")).strip()
    out["equal_error"] = equal_error(sweeps)
    return out


def atomic_json(path: Path, data) -> None:
    """Write ``data`` as JSON through a checked temp file: a crash mid-write must not lose the old file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    staged = path.with_suffix(path.suffix + ".tmp")
    staged.write_text(json.dumps(data, indent=1), encoding="utf-8")
    json.loads(staged.read_text(encoding="utf-8"))
    staged.replace(path)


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
    parser.add_argument(
        "--reference-samples", type=int, default=0, help="samples of each of the two references (0: no reference)"
    )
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
    parser.add_argument(
        "--canopy-from",
        type=float,
        default=None,
        metavar="M",
        help="the forest scenes' far canopy from this distance in metres (default: the add-on's; the forest "
        "radius or more: every tree instanced)",
    )
    parser.add_argument("--trees", default="1000,10000", help="forest sizes of the memory rows ('' for none)")
    parser.add_argument(
        "--light-samples", type=int, default=8, help="samples of the aurora-light renders (0: not measured)"
    )
    parser.add_argument(
        "--light-treatment",
        choices=("raw", "product"),
        default="raw",
        help="the aurora-light renders' settings: raw (every pixel --light-samples) or product (make render's "
        "adaptive sampling and denoiser, --light-samples the most a pixel gets)",
    )
    parser.add_argument(
        "--denoiser-check",
        default="all",
        help="scenes whose top product render is also rendered undenoised, to measure what the denoiser "
        "changed ('all', '' for none, or a comma list: 'aurora only,default')",
    )
    parser.add_argument(
        "--scenes",
        default="all",
        help="the scenes this run renders ('all', or a comma list of 'aurora only', 'forest', 'default'): "
        "a sweep too long for one run can be split by scene, --merge joining them",
    )
    parser.add_argument(
        "--partial",
        type=Path,
        default=None,
        metavar="JSON",
        help="also write the sweeps measured so far here after each scene (a run stopped by its time limit keeps them)",
    )
    parser.add_argument("--note", default="", help="a sentence on the conditions (e.g. a loaded machine)")
    parser.add_argument(
        "--merge",
        type=Path,
        default=None,
        metavar="JSON",
        help="an earlier run's result whose rows this run keeps where it makes none (a sweep split over runs)",
    )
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
    earlier = json.loads(args.merge.read_text(encoding="utf-8")) if args.merge is not None else None
    global PRESET_VOXELS, CANOPY_FROM_M
    PRESET_VOXELS = args.preset_voxels
    CANOPY_FROM_M = args.canopy_from
    load_start = os.getloadavg()[0]
    blender()
    render_speed.install()
    folder = Path(tempfile.mkdtemp(prefix="aurora-bench-landscape-"))
    kinds = [k for k in KINDS if k != "default" or has_sky()]
    if args.scenes != "all":
        wanted = [k.strip() for k in args.scenes.split(",") if k.strip()]
        if unknown := [k for k in wanted if k not in kinds]:
            parser.error(f"--scenes: {', '.join(unknown)} is not a scene (valid: all, or some of {', '.join(kinds)})")
        kinds = [k for k in kinds if k in wanted]
    if "aurora only" not in kinds and (earlier is None or "aurora only" not in earlier["sweeps"]):
        parser.error(
            "--scenes: every other scene is compared with 'aurora only': render it too, or --merge a run that has it"
        )
    checked = (
        kinds if args.denoiser_check == "all" else [k.strip() for k in args.denoiser_check.split(",") if k.strip()]
    )
    if unknown := [k for k in checked if k not in kinds]:
        parser.error(
            f"--denoiser-check: {', '.join(unknown)} is not a scene (valid: all, or some of {', '.join(kinds)})"
        )
    sweeps = {}
    for kind in kinds:
        sweeps[kind] = noise_sweep(kind, size, args.reference_samples, sweep_samples, folder, kind in checked)
        if args.partial is not None:  # what a run cut short by its time limit has measured
            atomic_json(
                args.partial, {"size": size, "voxels": "preset" if args.preset_voxels else "camera", "sweeps": sweeps}
            )
    light = (
        aurora_light_cost(size, folder, args.light_samples, args.light_treatment) if args.light_samples > 0 else None
    )
    forest = [forest_cost(int(n), folder) for n in args.trees.split(",") if n.strip()]
    for row in forest:
        print(row, flush=True)
    result = {
        "size": size,
        "reference_samples": args.reference_samples,
        "voxels": "preset" if args.preset_voxels else "camera",
        "sky": has_sky(),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Blender {bpy.app.version_string}",
        "load_average": f"{load_start:.1f} / {os.getloadavg()[0]:.1f}",
        "command": "python bench/landscape.py " + shlex.join(_without_note(argv if argv is not None else sys.argv[1:])),
        "note": args.note,
        "sweeps": sweeps,
        "equal_error": equal_error(sweeps) if "aurora only" in sweeps else {},  # merged() recomputes it
        "aurora_light": light,
        "forest": forest,
    }
    if earlier is not None:
        result = merged(result, earlier)
    out = REPO / "bench" / "results" / "landscape.json"
    atomic_json(out, result)
    write_docs(result)
    print(f"wrote {out} and docs/performance.md", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
