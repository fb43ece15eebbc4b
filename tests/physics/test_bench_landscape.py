# SPDX-License-Identifier: GPL-3.0-or-later
"""bench/landscape.py's equal-error arithmetic, on sweeps whose answer is known."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import landscape  # noqa: E402


def sweep(seconds_per_sample, noise_per_sample, reference_noise, samples=(1, 2, 4, 8)):
    """Rows of an unbiased render (error ∝ 1/√samples), measured against a reference whose own
    noise (one of its two seeds) is ``reference_noise``: the measured error holds both."""
    floor = reference_noise / math.sqrt(2.0)
    rows = []
    for n in samples:
        error = math.hypot(noise_per_sample / math.sqrt(n), floor)
        rows.append(("scene", n, seconds_per_sample * n, error, error))
    return {"rows": rows, "reference_noise": reference_noise, "reference_noise_display": reference_noise, "trees": 0}


def test_the_reference_noise_is_taken_out_of_the_error():
    s = sweep(1.0, 0.2, 0.03)
    rows = landscape.sweep_rows(s, "linear error")
    assert [r[3] for r in rows] == pytest.approx([0.2 / math.sqrt(n) for n in (1, 2, 4, 8)], rel=1e-12)


def test_errors_the_reference_noise_dominates_are_left_out():
    # The averaged reference's noise is 0.03/√2 = 0.0212: at 1 sample the render's own noise (0.02)
    # is 47 % of the variance, at 4 samples (0.01) 18 %, under the 20 % kept.
    s = sweep(1.0, 0.02, 0.03, samples=(1, 4))
    assert [r[1] for r in landscape.sweep_rows(s, "display error")] == [1]


def test_a_scene_twice_as_slow_per_sample_at_equal_noise_costs_two():
    sweeps = {"aurora only": sweep(1.0, 0.2, 0.01), "forest": sweep(2.0, 0.2, 0.01)}
    entries = landscape.ratios(sweeps, "linear error")
    assert entries and all(e["forest"] / e["aurora only"] == pytest.approx(2.0, rel=1e-9) for e in entries)


def test_a_scene_with_twice_the_variance_costs_two():
    # Equal error needs twice the samples when the variance per sample doubles; log-log
    # interpolation is exact for error ∝ time^-1/2.
    sweeps = {"aurora only": sweep(1.0, 0.2, 0.01), "forest": sweep(1.0, 0.2 * math.sqrt(2.0), 0.01)}
    entries = [e for e in landscape.ratios(sweeps, "display error") if e.get("forest")]
    assert entries and all(e["forest"] / e["aurora only"] == pytest.approx(2.0, rel=1e-9) for e in entries)


def test_product_rows_are_compared_among_themselves():
    base, forest = sweep(1.0, 0.2, 0.01), sweep(1.0, 0.2, 0.01)
    base["product"] = [(k, n, t, e / 4, e / 4) for k, n, t, e, _ in base["rows"]]
    forest["product"] = [(k, n, 3 * t, e / 4, e / 4) for k, n, t, e, _ in forest["rows"]]
    sweeps = {"aurora only": base, "forest": forest}
    raw = landscape.ratios(sweeps, "linear error", "raw")
    product = landscape.ratios(sweeps, "linear error", "product")
    assert all(e["forest"] / e["aurora only"] == pytest.approx(1.0) for e in raw if e.get("forest"))
    assert product and all(e["forest"] / e["aurora only"] == pytest.approx(3.0) for e in product if e.get("forest"))


def test_seed_noise_is_one_renders_noise():
    # Two renders of one picture with independent noise of σ = 0.03 each: their difference has
    # σ√2, and the noise reported is one render's.
    rng = np.random.default_rng(5)
    truth = rng.uniform(0.1, 1.0, (200, 300, 3))
    a, b = (truth + rng.normal(0.0, 0.03, truth.shape) for _ in range(2))
    assert landscape.seed_noise(a, b) == pytest.approx(0.03, rel=0.01)
    assert landscape.seed_noise(a, a) == 0.0


def noise_sweep(seconds_per_sample, noise_per_sample, samples=(1, 2, 4, 8), key="rows"):
    """Rows measured by seed-to-seed noise alone (no reference: the errors are None)."""
    rows = [
        (
            "scene",
            n,
            seconds_per_sample * n,
            None,
            None,
            noise_per_sample / math.sqrt(n),
            255 * noise_per_sample / n**0.5,
        )
        for n in samples
    ]
    return {key: rows, "trees": 0}


def test_noise_needs_no_reference_and_twice_the_variance_costs_two():
    sweeps = {"aurora only": noise_sweep(1.0, 0.02), "forest": noise_sweep(1.0, 0.02 * math.sqrt(2.0))}
    assert landscape._measures(sweeps) == [("raw", "display noise"), ("raw", "linear noise")]
    for metric in ("display noise", "linear noise"):
        entries = [e for e in landscape.ratios(sweeps, metric) if e.get("forest")]
        assert entries and all(e["forest"] / e["aurora only"] == pytest.approx(2.0, rel=1e-9) for e in entries)


def result_of(sweeps, **extra):
    return {
        "size": [96, 54],
        "reference_samples": 0,
        "voxels": "preset",
        "machine": "test",
        "command": "python bench/landscape.py --size 96x54",
        "load_average": "0.1 / 0.2",
        "note": "",
        "sweeps": sweeps,
        "aurora_light": {"samples": 8, "seconds_lit": 2.0, "seconds_unlit": 1.0, "snow_brightening": 1.1},
        "forest": [],
        **extra,
    }


def test_the_section_says_the_noise_verdict_without_a_reference():
    sweeps = {"aurora only": noise_sweep(1.0, 0.02), "forest": noise_sweep(1.0, 0.02 * math.sqrt(2.0))}
    text = landscape.section(result_of(sweeps))
    assert "forest, raw display noise: 2.00–2.00× (not met)" in text
    assert "| forest | 0 | 1 | raw | 1.00 | — | 7.21 | — | 0.0283 |" in text  # 255 × 0.02 × √2 levels at 1 spp
    assert "floor" not in text and "display error" not in text


def test_a_split_sweep_merges_raw_and_product_runs():
    raw = {k: {**noise_sweep(1.0, 0.02), "setup": setup()} for k in ("aurora only", "forest")}
    product = {
        k: {**noise_sweep(3.0, 0.005, (16, 32), key="product"), "rows": [], "setup": setup()}
        for k in ("aurora only", "forest")
    }
    first = result_of(raw)
    second = result_of(product, command="python bench/landscape.py --size 96x54 --samples ''", aurora_light=None)
    joined = landscape.merged(second, first)
    for kind in ("aurora only", "forest"):
        assert joined["sweeps"][kind]["rows"] == raw[kind]["rows"]
        assert joined["sweeps"][kind]["product"] == product[kind]["product"]
    assert joined["aurora_light"] == first["aurora_light"]
    assert [m["command"] for m in joined["merged"]] == [first["command"]]
    text = landscape.section(joined)
    assert "Commands: `python bench/landscape.py --size 96x54` (load" in text and "then `" in text
    assert ("product", "display noise") in landscape._measures(joined["sweeps"])
    with pytest.raises(ValueError, match="size"):
        landscape.merged(result_of(product, size=[192, 108]), first)


def test_the_product_noise_is_weighed_against_the_8_bit_rounding():
    # One 8-bit level's rounding is uniform in ±½ level: RMS 1/√12 = 0.289 levels.
    base = {"aurora only": noise_sweep(1.0, 0.02), "forest": noise_sweep(1.0, 0.02)}
    for kind, levels in (("aurora only", 0.2), ("forest", 0.35)):
        base[kind]["product"] = [(kind, 32, 30.0, None, None, 0.01, levels)]
    text = landscape.section(result_of(base))
    assert "0.29 levels an 8-bit PNG's own rounding carries: this scene's over, the aurora-only scene's under." in text
    base["forest"]["product"] = [("forest", 32, 30.0, None, None, 0.01, 0.28)]
    assert "rounding carries: both under." in landscape.section(result_of(base))


def test_band_noise_says_where_in_the_frame_the_noise_is():
    rng = np.random.default_rng(9)
    a = np.full((100, 40, 3), 0.3)
    b = a.copy()
    b[90:] += rng.normal(0.0, 0.02, b[90:].shape)  # only the bottom tenth differs (rows top first)
    bands = landscape.band_noise(a, b)
    assert len(bands) == 10 and bands[:9] == [0.0] * 9
    assert bands[9] == pytest.approx(0.02 / math.sqrt(2.0), rel=0.05)
    sweeps = {"aurora only": noise_sweep(1.0, 0.02), "forest": noise_sweep(1.0, 0.02)}
    sweeps["forest"]["product"] = [("forest", 32, 30.0, None, None, 0.01, 0.3, [255 * v for v in bands])]
    text = landscape.section(result_of(sweeps))
    assert "| forest | 32 | product | " + "0.00 | " * 9 + f"{255 * bands[9]:.2f} |" in text


def test_cycles_memory_is_read_from_either_versions_stats_lines():
    # 4.5 gives Blender's memory first and Cycles' own Peak last; 5.3 gives Cycles' Mem alone.
    blender_45 = [
        "Fra:1 Mem:8.57M (Peak 8.57M) | Time:00:00.25 | Mem:0.26M, Peak:0.31M | Scene, ViewLayer | Sample 1/1",
        "Fra:1 Mem:9.10M (Peak 9.90M) | Time:00:00.30 | Mem:0.20M, Peak:0.45M | Scene, ViewLayer | Finished",
    ]
    assert landscape.cycles_memory_mb(blender_45) == pytest.approx(0.45)
    blender_53 = [
        "Mem: 1M | Loading denoising kernels",
        "Mem: 1.2G | Sample 0/1",
        "Mem: 900M | Finished",
        "Time: 00:00.48",
    ]
    assert landscape.cycles_memory_mb(blender_53) == pytest.approx(1.2 * 1024)
    assert math.isnan(landscape.cycles_memory_mb(["Time: 00:00.48 (Saving: 00:00.18)"]))


def setup(**changes):
    base = {
        "blender": "5.3.0",
        "bake": {"file": "aurora_0123456789abcdef.vdb", "voxel_size_m": 256.0, "along_field": 4.0},
        "volume": {"step_size": 0.0, "precision": "FULL", "space": "WORLD"},
        "cycles": {"volume_step_rate": 1.0, "filter_width": 1.5},
        "landscape": {"kind": "FOREST", "trees": 46876},
        "stars": 0,
    }
    for path, value in changes.items():
        group, key = path.split("__")
        base[group] = {**base[group], key: value}
    return base


def test_runs_of_different_bakes_or_scenes_are_not_merged():
    raw = {k: {**noise_sweep(1.0, 0.02), "setup": setup()} for k in ("aurora only", "forest")}
    product = {
        k: {**noise_sweep(3.0, 0.005, (16, 32), key="product"), "rows": [], "setup": setup()}
        for k in ("aurora only", "forest")
    }
    first, second = result_of(raw), result_of(product, aurora_light=None)
    assert landscape.merged(second, first)["sweeps"]["forest"]["rows"] == raw["forest"]["rows"]
    other_bake = {
        k: {**v, "setup": setup(bake__voxel_size_m=128.0, bake__file="aurora_fedcba9876543210.vdb")}
        for k, v in product.items()
    }
    with pytest.raises(
        ValueError, match=r"'aurora only' scene differs.*bake\.file.*bake\.voxel_size_m: 256\.0 earlier, 128\.0 now"
    ):
        landscape.merged(result_of(other_bake), first)
    other_step = {**product, "forest": {**product["forest"], "setup": setup(volume__step_size=500.0)}}
    with pytest.raises(ValueError, match=r"'forest' scene differs.*volume\.step_size"):
        landscape.merged(result_of(other_step), first)
    unrecorded = {k: {kk: vv for kk, vv in v.items() if kk != "setup"} for k, v in raw.items()}
    with pytest.raises(ValueError, match="earlier run's 'aurora only' scene records no setup"):
        landscape.merged(second, result_of(unrecorded))


def sky_with_stars(shape=(60, 100), seed=3):
    """A dim noisy sky (linear RGB, rows bottom-up) with a few stars of known flux spread over
    a 2×2-pixel footprint, all in its upper half."""
    rng = np.random.default_rng(seed)
    image = np.full((*shape, 3), 0.01) + rng.normal(0.0, 5e-5, (*shape, 3))
    stars = [((50, 20), 1.0), ((45, 60), 0.5), ((40, 80), 0.25)]
    for (r, c), flux in stars:
        for dr, dc, share in ((0, 0, 0.55), (1, 0, 0.2), (0, 1, 0.15), (1, 1, 0.1)):
            image[r + dr, c + dc] += flux * share
    return image, stars


def test_bright_points_find_each_star_once_and_sum_its_flux():
    image, stars = sky_with_stars()
    found = landscape.bright_points(image, 3, slice(30, 60))
    assert sorted(found) == sorted(position for position, _ in stars)
    by_position = dict(zip(found, landscape.star_fluxes(image, found)))
    for position, flux in stars:
        assert by_position[position] == pytest.approx(flux, rel=0.01)  # luminance of a grey star = its flux


def test_the_denoisers_change_names_the_stars_it_dims_and_the_bands_it_shifts():
    image, stars = sky_with_stars()
    display = np.sqrt(image)
    dimmed = image.copy()
    (r, c), _ = stars[0]
    dimmed[r : r + 2, c : c + 2] = 0.01 + 0.5 * (image[r : r + 2, c : c + 2] - 0.01)  # the brightest star at half
    shifted = display.copy()
    shifted[:6] += 1.0 / 255  # the bottom band (rows run bottom-up) one level brighter
    change = landscape.denoiser_change(32, image, display, dimmed, shifted)
    assert change["stars"] == 3
    assert min(change["brightest_20_star_flux_ratio_p10_p50_p90"]) == pytest.approx(
        0.6, abs=0.01
    )  # 10th pct of 0.5, 1, 1
    assert change["mean_change_levels_by_band"][-1] == pytest.approx(1.0)
    assert change["mean_change_levels_by_band"][:-1] == pytest.approx([0.0] * 9)
    assert landscape.denoiser_change(32, image, display, image, display, stars=False)["stars"] == 0


def test_a_sweep_split_by_scene_keeps_every_scene_and_needs_one_bake():
    product = {
        k: {**noise_sweep(3.0, 0.005, (16, 32), key="product"), "rows": [], "setup": setup()}
        for k in ("aurora only", "default")
    }
    forest = {"forest": {**noise_sweep(3.0, 0.007, (16, 32), key="product"), "rows": [], "setup": setup()}}
    joined = landscape.merged(result_of(forest), result_of(product))
    assert list(joined["sweeps"]) == ["aurora only", "forest", "default"]
    assert joined["sweeps"]["default"]["product"] == product["default"]["product"]
    assert [e["forest"] / e["aurora only"] for e in joined["equal_error"]["product display noise"] if e.get("forest")]
    rebaked = {"forest": {**forest["forest"], "setup": setup(bake__file="aurora_fedcba9876543210.vdb")}}
    with pytest.raises(ValueError, match=r"do not share one bake.*bake\.file"):
        landscape.merged(result_of(rebaked), result_of(product))
    recut = {"forest": {**forest["forest"], "setup": setup(cycles__filter_width=1.0)}}
    with pytest.raises(ValueError, match=r"cycles\.filter_width: 1\.5 in 'aurora only', 1\.0 in 'forest'"):
        landscape.merged(result_of(recut), result_of(product))


def test_product_rows_of_different_product_settings_are_not_merged():
    settings = {"adaptive_threshold": 0.01, "adaptive_min_samples": 16, "use_denoising": True}
    product = {
        k: {
            **noise_sweep(3.0, 0.005, (16, 32), key="product"),
            "rows": [],
            "setup": setup(),
            "product_settings": settings,
        }
        for k in ("aurora only", "default")
    }
    same = {"forest": {**product["default"], "product_settings": dict(settings)}}
    assert list(landscape.merged(result_of(same), result_of(product))["sweeps"]) == ["aurora only", "forest", "default"]
    lower = {"forest": {**product["default"], "product_settings": {**settings, "adaptive_threshold": 0.0025}}}
    with pytest.raises(
        ValueError, match=r"product settings \(adaptive_threshold: 0\.01 in 'aurora only', 0\.0025 in 'forest'"
    ):
        landscape.merged(result_of(lower), result_of(product))
    # A scene without product rows (a raw sweep only) is not held to them.
    raw_only = {"forest": {**noise_sweep(1.0, 0.02), "setup": setup(), "product_settings": {"adaptive_threshold": 0.5}}}
    assert landscape.merged(result_of(raw_only), result_of(product))["sweeps"]["forest"]["rows"]


def test_star_windows_mask_the_stars_places_and_star_flux_noise_is_the_points_noise():
    mask = landscape.star_windows_mask([(10, 10), (0, 99)], (40, 100), half=3)
    assert mask[7:14, 7:14].all() and mask.sum() == 49 + 4 * 4  # the corner star's window is cut by the frame
    assert not mask[6, 10] and not mask[10, 14]
    image, stars = sky_with_stars()
    places = [position for position, _ in stars]
    other = image.copy()
    for (r, c), flux in stars:  # the same stars, their light shared differently among their pixels
        other[r, c] -= 0.2 * flux
        other[r + 1, c + 1] += 0.2 * flux
    assert landscape.star_flux_noise(image, other, places) == pytest.approx(0.0, abs=2e-3)
    off = ~landscape.star_windows_mask(places, image.shape[:2])
    assert landscape.seed_noise(image, other) > 10 * landscape.seed_noise(image[off], other[off])
    brighter = image.copy()
    for (r, c), flux in stars:
        brighter[r, c] += 0.1 * flux  # each 10 % brighter: the difference's RMS over √2, relative
    expected = (
        0.1
        / math.sqrt(2.0)
        / math.sqrt(np.mean([(1.05 * f) ** 2 for _, f in stars]))
        * math.sqrt(np.mean([f**2 for _, f in stars]))
    )
    assert landscape.star_flux_noise(image, brighter, places) == pytest.approx(expected, rel=0.02)


def test_as_clean_as_make_render_interpolates_or_extrapolates_along_the_scenes_own_slope():
    def product(level_at_16, seconds_per_sample, samples=(16, 32)):
        rows = [
            ("s", n, seconds_per_sample * n, None, None, 0.0, 0.0, [], level_at_16 * (16 / n) ** 0.5, None)
            for n in samples
        ]
        return {"product": rows, "rows": [], "trees": 0}

    sweeps = {"aurora only": product(1.0, 1.0), "forest": product(1.2, 1.0), "default": product(2.0, 1.0)}
    clean, base = landscape.as_clean_as_make_render(sweeps)
    assert base == (32, 32.0, pytest.approx(1.0 / math.sqrt(2.0)))
    # Forest: 1.2 at 16, 0.85 at 32: 0.707 needs (1.2/0.707)² × 16 = 46 samples, past 32: extrapolated.
    ratio, seconds, how = clean["forest"]
    assert ratio == pytest.approx(1.44, rel=1e-6) and "extrapolated" in how and "samples^-0.50" in how
    assert clean["default"][0] == pytest.approx(4.0, rel=1e-6)
    sweeps["forest"] = product(0.9, 1.0)  # reaches the level between its own 16 and 32 samples
    assert landscape.as_clean_as_make_render(sweeps)[0]["forest"][2] == "interpolated"
    flat = {"aurora only": product(1.0, 1.0), "forest": product(1.2, 1.0)}
    flat["forest"]["product"][1] = flat["forest"]["product"][1][:8] + (1.15, None)  # a denoiser's residue: flat
    assert landscape.as_clean_as_make_render(flat)[0]["forest"][0] is None


def test_under_the_rounding_is_the_time_each_scene_needs_for_grain_an_8_bit_png_cannot_show():
    def product(level_at_8, seconds_per_sample, samples=(8, 32)):
        rows = [
            ("s", n, seconds_per_sample * n, None, None, 0.0, 0.0, [], level_at_8 * (8 / n) ** 0.5, None)
            for n in samples
        ]
        return {"product": rows, "rows": [], "trees": 0}

    # 0.289 levels: the aurora-only scene (0.4 at 8 spp) between its 8 and 32 samples, the forest
    # (1.0 at 8 spp, 0.5 at 32) past its 32: (1.0 / 0.289)² × 8 = 96 samples.
    sweeps = {"aurora only": product(0.4, 1.0), "forest": product(1.0, 1.0)}
    rounding = landscape.under_the_rounding(sweeps)
    assert rounding["aurora only"] == (
        pytest.approx(8 * (0.4 / landscape.ROUNDING_LEVELS) ** 2, rel=1e-6),
        "interpolated",
    )
    seconds, how = rounding["forest"]
    assert seconds == pytest.approx(8 * (1.0 / landscape.ROUNDING_LEVELS) ** 2, rel=1e-6) and "extrapolated" in how
    text = landscape.section(result_of(sweeps))
    assert (
        "grain under the 8-bit rounding (0.29 levels, off the stars): the aurora-only scene 15.4 s (interpolated)"
        in text
    )
    assert "the forest scene 96.0 s, 6.25× (extrapolated" in text


def test_the_section_names_the_products_pixel_filter_from_the_recorded_setup():
    settings = {"use_adaptive_sampling": True, "adaptive_threshold": 0.0025, "adaptive_min_samples": 8}
    settings |= {"use_denoising": True, "denoiser": "OPENIMAGEDENOISE"}
    sweeps = {
        k: {**noise_sweep(3.0, 0.005, (8, 16), key="product"), "rows": [], "product_settings": settings}
        for k in ("aurora only", "default")
    }
    for kind, width in (("BOX", 1.0), ("GAUSSIAN", 0.75)):
        for s in sweeps.values():
            s["setup"] = setup(cycles__pixel_filter_type=kind, cycles__filter_width=width)
        text = landscape.section(result_of(sweeps))
        assert "min samples 8), the OpenImageDenoise denoiser and a " in text
        assert ("a 1 px box pixel filter" in text) == (kind == "BOX")
        assert ("a 0.75 px Gaussian pixel filter" in text) == (kind == "GAUSSIAN")


def test_the_section_says_where_the_recorded_forest_becomes_its_far_canopy():
    sweeps = {k: {**noise_sweep(3.0, 0.005, (8, 16), key="product"), "rows": []} for k in ("aurora only", "default")}
    for canopy, said in ((300.0, "out to 300 m; beyond"), (650.0, "out to 650 m; beyond"), (None, None)):
        for kind, s in sweeps.items():
            s["setup"] = setup() if canopy is None or kind == "aurora only" else setup(landscape__canopy_from_m=canopy)
        text = landscape.section(result_of(sweeps))
        assert ("far canopy" in text) == (said is not None), "runs before the canopy say nothing of it"
        assert said is None or said in text


def test_the_aurora_light_row_says_whether_it_was_rendered_raw_or_at_make_renders_settings():
    sweeps = {"aurora only": noise_sweep(1.0, 0.02)}
    light = {"samples": 128, "seconds_lit": 3.0, "seconds_unlit": 2.0, "snow_brightening": 1.1}
    raw = landscape.section(result_of(sweeps, aurora_light=light))
    assert "the add-on's setting) at 128 samples: 3.00 s against 2.00 s" in raw and "(1.50×)" in raw
    product = landscape.section(result_of(sweeps, aurora_light={**light, "treatment": "product"}))
    assert "at make render's settings (adaptive sampling, at most 128 samples a pixel, denoiser): 3.00 s" in product


def test_the_commands_of_runs_merged_one_after_another_are_listed_in_recording_order():
    sweeps = {"aurora only": {**noise_sweep(1.0, 0.02), "setup": setup()}}
    result = result_of(sweeps, command="python bench/landscape.py --run A", load_average="1.0 / 1.0")
    for name in "BCD":
        later = result_of(sweeps, command=f"python bench/landscape.py --run {name}", load_average="1.0 / 1.0")
        result = landscape.merged(later, result)
    text = landscape.section(result)
    places = [text.index(f"`python bench/landscape.py --run {name}`") for name in "ABCD"]
    assert places == sorted(places)
