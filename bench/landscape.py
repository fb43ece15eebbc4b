# SPDX-License-Identifier: GPL-3.0-or-later
"""The landscape's cost: render time against noise with and without the forest (and the star
sky, where the scene has one), the aurora's light on the snow, and the forest's memory and
build time for 1,000 and 10,000 trees.

Scenes (the default folded curtain, baked once at final quality, the default 14 mm camera):

-   ``aurora only``: open tundra (bare snow hills) under a uniform night sky, no stars;
-   ``forest``: the boreal forest under the same uniform sky, no stars;
-   ``default``: the boreal forest under the scene's own sky (``sky.build_sky``: airglow,
    catalogue stars), when the add-on has one.

For each scene: a reference at ``--reference-samples`` (twice, two seeds: its own noise is
printed) and renders at a range of sample counts; error = relative RMS against the scene's own
reference. The figure of merit is the time each scene needs for the same error (log-log
interpolation, as ``bench/render_speed.py``), divided by the aurora-only time (goal ≤ 1.5×).

Writes ``bench/results/landscape.json`` and its section of ``docs/performance.md``.
Usage: ``python bench/landscape.py [--size 960x540] [--reference-samples 64]`` (``make bench-landscape``).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bpy  # noqa: E402
import numpy as np  # noqa: E402
import render_speed  # noqa: E402  (installs nothing by itself; sets an isolated Blender user folder)

REPO = render_speed.REPO
SAMPLES = (2, 4, 8, 16)
MARK_BEGIN, MARK_END = "<!-- landscape:begin -->", "<!-- landscape:end -->"
MODULE = "bl_ext.user_default.aurora_borealis"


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


def scene_for(kind, size, folder):
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(folder / "bench.blend"))  # one bake cache for every scene
    scene = bpy.context.scene
    scene.aurora_landscape.landscape = "TUNDRA" if kind == "aurora only" else "FOREST"
    if kind != "default" and hasattr(scene, "aurora_sky"):
        scene.aurora_sky.use_stars = False
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    if kind != "default":
        uniform_sky(scene)
    assert bpy.ops.aurora.add(preset="folded_curtain") == {"FINISHED"}
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    return scene


def noise_sweep(kind, size, reference_samples, folder):
    scene = scene_for(kind, size, folder)
    reference, ref_seconds = render_speed.render(scene, reference_samples, 0, folder / f"{kind}_ref_a.exr")
    second, _ = render_speed.render(scene, reference_samples, 1, folder / f"{kind}_ref_b.exr")
    reference_noise = render_speed.relative_rms(second, reference) / math.sqrt(2.0)
    reference = 0.5 * (reference + second)
    print(f"{kind}: reference {reference_samples} spp {ref_seconds:.1f} s, own noise {reference_noise:.4f}", flush=True)
    rows = []
    for samples in SAMPLES:
        image, seconds = render_speed.render(scene, samples, 7, folder / f"{kind}_{samples}.exr")
        rows.append((kind, samples, seconds, render_speed.relative_rms(image, reference)))
        print(f"{kind:12} {samples:4d} spp {seconds:7.2f} s  error {rows[-1][3]:.4f}", flush=True)
    trees = importlib.import_module(f"{MODULE}.aurora_addon.landscape").tree_count(scene)
    return {"rows": rows, "reference_seconds": ref_seconds, "reference_noise": reference_noise, "trees": trees}


def aurora_light_cost(size, folder, samples=16):
    """Render time of the aurora-only scene with the aurora visible to diffuse rays (it lights the
    snow) and with that switched off, at equal samples; and the snow's brightening."""
    scene = scene_for("aurora only", size, folder)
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


def ratios(sweeps):
    """Time of each scene for the errors both it and the aurora-only scene reach (above twice
    either reference's own noise), with the aurora-only time."""
    base = sweeps["aurora only"]
    out = []
    for error in sorted({r[3] for s in sweeps.values() for r in s["rows"]}):
        t0 = render_speed.time_at_error(base["rows"], error)
        if t0 is None or error <= 2 * base["reference_noise"]:
            continue
        entry = {"error": error, "aurora only": t0}
        for kind, sweep in sweeps.items():
            if kind != "aurora only" and error > 2 * sweep["reference_noise"]:
                entry[kind] = render_speed.time_at_error(sweep["rows"], error)
        out.append(entry)
    return out


def write_docs(result):
    size = result["size"]
    lines = [
        MARK_BEGIN,
        "## Landscape: forest, sky and the aurora's light on the snow",
        "",
        f"`make bench-landscape` (`bench/landscape.py`), {size[0]}×{size[1]}, Cycles CPU, "
        f"{result['machine']}. {result['note']}",
        "",
        "Render time and noise against samples (error: relative RMS against each scene's own "
        f"{result['reference_samples']}-sample reference):",
        "",
        "| scene | trees | samples | seconds | error |",
        "|---|---|---|---|---|",
    ]
    for kind, sweep in result["sweeps"].items():
        for _, samples, seconds, error in sweep["rows"]:
            lines.append(f"| {kind} | {sweep['trees']:,} | {samples} | {seconds:.2f} | {error:.4f} |")
    lines += [
        "",
        "Time for equal error, relative to the aurora-only scene (goal: ≤ 1.5×):",
        "",
        "| error | aurora only s | " + " | ".join(k for k in result["sweeps"] if k != "aurora only") + " |",
        "|---|---|" + "---|" * (len(result["sweeps"]) - 1),
    ]
    for entry in result["equal_error"]:
        cells = []
        for kind in result["sweeps"]:
            if kind == "aurora only":
                continue
            t = entry.get(kind)
            cells.append("—" if t is None else f"{t:.2f} s ({t / entry['aurora only']:.2f}×)")
        lines.append(f"| {entry['error']:.4f} | {entry['aurora only']:.2f} | " + " | ".join(cells) + " |")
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
    lines += [
        "",
        "With stars the relative RMS is dominated by the star disks (sub-pixel emitters, a few "
        "samples each), so the default scene's error stays far above the aurora-only range at these "
        "sample counts and no equal-error time exists for it here (—); at equal samples it costs "
        + ", ".join(
            f"{d[2] / a[2]:.2f}× ({d[1]} spp)"
            for a, d in zip(
                result["sweeps"]["aurora only"]["rows"], result["sweeps"].get("default", {}).get("rows", [])
            )
        )
        + " the aurora-only render.",
        "",
        MARK_END,
    ]
    body = "\n".join(lines)
    path = REPO / "docs" / "performance.md"
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    if MARK_BEGIN in text:
        text = text[: text.index(MARK_BEGIN)] + body + text[text.index(MARK_END) + len(MARK_END) :]
    else:
        text = text.rstrip("\n") + "\n\n" + body + "\n"
    path.write_text(text, encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--reference-samples", type=int, default=64)
    parser.add_argument("--trees", default="1000,10000")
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
    if args.docs_from is not None:
        result = json.loads(args.docs_from.read_text(encoding="utf-8"))
        result["equal_error"] = ratios(result["sweeps"])
        write_docs(result)
        return 0
    render_speed.install()
    folder = Path(tempfile.mkdtemp(prefix="aurora-bench-landscape-"))
    kinds = ["aurora only", "forest"] + (["default"] if has_sky() else [])
    sweeps = {kind: noise_sweep(kind, size, args.reference_samples, folder) for kind in kinds}
    forest = [forest_cost(int(n), folder) for n in args.trees.split(",")]
    for row in forest:
        print(row, flush=True)
    result = {
        "size": size,
        "reference_samples": args.reference_samples,
        "sky": has_sky(),
        "machine": f"{platform.machine()}, Blender {bpy.app.version_string}",
        "note": args.note,
        "sweeps": sweeps,
        "equal_error": ratios(sweeps),
        "aurora_light": aurora_light_cost(size, folder),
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
