# SPDX-License-Identifier: GPL-3.0-or-later
"""The aurora layer against Cycles: time against error for the aurora alone, at two render sizes.

The default preset (``folded_curtain``, final quality) seen by the default scene's camera, with
nothing else in the scene (black world, no ground), so that both renderers image the same grids.
For each size:

-   **reference**: Cycles with the add-on's settings and a 1-pixel box filter at ``--reference``
    samples, rendered twice with different seeds; the mean of the two is the reference and their
    difference gives its own noise, which is taken out of every error below
    (``error² = ‖I − R‖² − σ_R²``, relative to ‖R‖), so errors under the reference's noise read 0.
-   **Cycles** at 1, 2, 4, ... samples (time of ``bpy.ops.render.render``, one process, all cores);
-   **layer** (:func:`aurora_addon.layer.render_rgb`, the forward mapping), reading the bake file
    as the add-on does: in this process, then with 2 worker processes started for it (the first
    render of a session pays their start) and again with them running (every later frame or
    render); the seconds of reading the file are recorded apart.

Equal error: the Cycles time at the layer's error, interpolated log-log between the measured
sample counts (or extrapolated from the last two when the layer's error lies beyond them, marked
so). Writes ``bench/results/layer_speed.json`` and the section between the ``aurora-layer``
markers of ``docs/performance.md``.

Usage: ``python bench/layer_speed.py [--sizes 480x270,960x540] [--reference 256]``
(``make bench-layer``; bpy must be installed).
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import importlib
import json
import math
import os
import platform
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

RESULT = REPO / "bench" / "results" / "layer_speed.json"
RESULT_CAMERA = REPO / "bench" / "results" / "layer_speed_camera.json"
"""``--bake camera``'s record: the same measures on the product's camera-fitted field-aligned bake."""
DOC = REPO / "docs" / "performance.md"
BEGIN, END = "<!-- aurora-layer:begin -->", "<!-- aurora-layer:end -->"
SAMPLES = (1, 2, 4, 8, 16)
SUBDIVISIONS = (1, 2, 3)
"""Subdivisions k (lattice points per voxel edge, physics.forward.FOOTPRINT_SUBDIVISION) at which the
layer's error and seconds (in this process) are also measured against the reference."""


def install():
    zip_path = build_extension.build(Path(tempfile.mkdtemp(prefix="aurora-bench-dist-")))
    assert bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True
    ) == {"FINISHED"}
    return importlib.import_module("bl_ext.user_default.aurora_borealis.aurora_addon")


def aurora_alone(addon, size, folder: Path, camera_bake: bool = False):
    """The default scene's camera and the default aurora, and nothing else."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(folder / "layer_bench.blend"))
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    # The render size first: the camera-fitted voxels follow the pixel footprint.
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    assert bpy.ops.aurora.add(preset="folded_curtain") == {"FINISHED"}
    # The grids of the main record: the preset's 1000 m cubic voxels (not the camera's field-aligned
    # voxels that Voxel Size from Camera bakes by default since issue 13), so that a rerun bakes what
    # the kept reference renders show (bake_key checks it); --bake camera: the product's own bake
    # (what `make render` renders), field-aligned voxels fitted to the camera's pixel.
    bpy.context.active_object.aurora.voxel_auto = camera_bake
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    scene = bpy.context.scene
    keep = {scene.camera.name} | {obj.name for obj in addon.baking.aurora_objects(scene)}
    for obj in [o for o in scene.objects if o.name not in keep]:
        bpy.data.objects.remove(obj)
    world = bpy.data.worlds.new("Black")
    world.color = (0.0, 0.0, 0.0)
    if world.node_tree is not None:
        world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world
    addon.scene_build.configure_cycles(scene, samples=1, resolution=size)
    cycles = scene.cycles
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.pixel_filter_type = "BOX"
    cycles.filter_width = 1.0
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    return scene


def cycles(scene, samples, seed, path):
    scene.cycles.samples = samples
    scene.cycles.seed = seed
    scene.render.filepath = str(path)
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - start
    return read_exr(path), seconds


def read_exr(path):
    image = bpy.data.images.load(str(path))
    width, height = image.size
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(height, width, 4)[::-1, :, :3]
    bpy.data.images.remove(image)
    return pixels


def lit_list(grids):
    """(shortest voxel edge m, centres (n, 3) m, VER (n, lines)) of what ``aurora_addon.layer._read``
    returns: read_lit's list (with its frame: ``framed=True``), or SparseGrids voxel by voxel."""
    if isinstance(grids, tuple):
        voxel, centres, values, *rest = grids
        frame = rest[0] if rest else None
        return (voxel if frame is None else float(np.min(np.linalg.norm(frame, axis=0)) * voxel)), centres, values
    forward = importlib.import_module("bl_ext.user_default.aurora_borealis.physics.forward")
    parts = list(forward._lit_voxels(grids))
    centres = np.concatenate([c for c, _ in parts]) if parts else np.zeros((0, 3))
    values = np.concatenate([v for _, v in parts]) if parts else np.zeros((0, grids.n_lines))
    return float(np.min(grids.edges_m)), centres, values


def bake_key(lit) -> str:
    """A checksum of the bake's lit voxels (what Cycles renders): a kept render is reused only
    for the same grids."""
    voxel, centres, values = lit
    digest = hashlib.sha256(np.float64(voxel).tobytes())
    digest.update(np.ascontiguousarray(centres).tobytes())
    digest.update(np.ascontiguousarray(values).tobytes())
    return digest.hexdigest()[:16]


def kept_cycles(scene, samples, seed, renders: Path, key: str, run: dict):
    """A Cycles render kept in ``renders`` (the EXR and, beside it, its seconds and the run that
    rendered it), rendered and kept there first if it is not yet: so the long reference renders can
    be rendered by separate runs (each under the bench lock's limit) and used by a later one."""
    size = f"{scene.render.resolution_x}x{scene.render.resolution_y}"
    path = renders / f"cycles_{size}_{samples}spp_seed{seed}_{key}.exr"
    meta = path.with_suffix(".json")
    if path.exists() and meta.exists():
        info = json.loads(meta.read_text())
        return read_exr(path), info
    partial = path.with_name(path.stem + ".partial.exr")
    pixels, seconds = cycles(scene, samples, seed, partial)
    info = {"samples": samples, "seed": seed, "seconds": seconds, "blender": bpy.app.version_string, **run}
    partial.replace(path)  # a render that did not finish leaves no file to be taken for a whole one
    meta.write_text(json.dumps(info, indent=1, sort_keys=True) + "\n")
    return pixels, info


def first_sample_check(scene, folder):
    """Whether Cycles' first sample is taken at the pixel centre: a 1-spp render with a pixel filter
    of 0.01 px against one of 1.5 px (Gaussian, the same seed). Equal images mean the filter
    offset of sample 0 is the filter's centre, so a 1-spp render point-samples the image (only the
    ray marching's offset is random) instead of sampling the pixel box, which makes its error
    against the box-filtered reference a different one from that of 2 spp and more."""
    cyc = scene.cycles
    kept = cyc.pixel_filter_type, cyc.filter_width
    images = {}
    try:
        cyc.pixel_filter_type = "GAUSSIAN"
        for samples in (1, 2):
            for width in (0.01, 1.5):
                cyc.filter_width = width
                images[samples, width], _ = cycles(scene, samples, 7, folder / f"filter_{samples}_{width}.exr")
    finally:
        cyc.pixel_filter_type, cyc.filter_width = kept
    out = {}
    for samples in (1, 2):
        narrow, wide = images[samples, 0.01], images[samples, 1.5]
        out[f"{samples}_spp"] = float(np.linalg.norm(wide - narrow) / np.linalg.norm(wide))
    return out


def error(image, reference, reference_noise2):
    """Relative L2 error against the reference with the reference's own noise taken out."""
    d2 = float(np.sum((image - reference) ** 2)) - reference_noise2
    return math.sqrt(max(d2, 0.0)) / float(np.linalg.norm(reference))


def time_at_error(rows, target):
    """Cycles seconds at ``target`` error: log-log interpolation, else extrapolation from the end."""
    pts = sorted((r["seconds"], r["error"]) for r in rows if r["error"] > 0)
    if len(pts) < 2 or target <= 0:  # an error under the reference's noise reads 0: no equal-error point
        return None, False
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if e1 <= target <= e0:
            f = math.log(target / e0) / math.log(e1 / e0)
            return math.exp(math.log(t0) + f * math.log(t1 / t0)), False
    (t0, e0), (t1, e1) = (pts[-2], pts[-1]) if target < pts[-1][1] else (pts[0], pts[1])
    slope = math.log(e1 / e0) / math.log(t1 / t0)
    return math.exp(math.log(t1) + math.log(target / e1) / slope), True


def measure(
    addon,
    size,
    reference_samples,
    folder,
    samples_list=SAMPLES,
    *,
    renders=None,
    seeds=(101, 202),
    run=None,
    camera_bake=False,
    subdivisions=SUBDIVISIONS,
):
    """One size's figures; with ``run["stage"]`` only the reference renders (kept in ``renders``)."""
    scene = aurora_alone(addon, size, folder, camera_bake)
    layer = addon.layer
    inputs = layer.LayerInputs(scene)
    parallel = importlib.import_module("bl_ext.user_default.aurora_borealis.physics.parallel")
    renders = folder if renders is None else renders
    key = bake_key(lit_list(layer._read(inputs.volumes[0][1])))
    kept = [kept_cycles(scene, reference_samples, seed, renders, key, run or {}) for seed in seeds]
    if (run or {}).get("stage"):
        return None
    (ref_a, info_a), (ref_b, info_b) = kept
    reference = 0.5 * (ref_a + ref_b)
    # Var of the mean of two renders = half a render's; ‖a − b‖² = 2 × a render's noise².
    noise2 = 0.25 * float(np.sum((ref_a - ref_b) ** 2))
    parallel.shutdown()  # the 2-worker run starts its workers, as a session's first render does
    runs = {}
    for key_, workers in (("1", 1), ("2, starting them", 2), ("2, running", 2)):
        start = time.perf_counter()
        pixels = layer.render_rgb(inputs, workers=workers)
        runs[key_] = (workers, pixels, time.perf_counter() - start)
    start = time.perf_counter()
    grids = layer._read(inputs.volumes[0][1])
    read_seconds = time.perf_counter() - start
    rows = []
    for samples in samples_list:
        pixels, seconds = cycles(scene, samples, 7, folder / f"cycles_{samples}.exr")
        rows.append({"samples": samples, "seconds": seconds, "error": error(pixels, reference, noise2)})
        print(
            f"{size[0]}x{size[1]} Cycles {samples:3d} spp: {seconds:6.2f} s, error {rows[-1]['error']:.4f}", flush=True
        )
    # Cycles at the reference's samples: its error against its own expectation is its noise (it has
    # no bias against itself), which the two seeds estimate without any reference, ‖a − b‖² / 2.
    rows.append(
        {
            "samples": reference_samples,
            # the faster of the two: a render slowed by other work on the machine would favour the layer
            "seconds": min(info_a["seconds"], info_b["seconds"]),
            "error": math.sqrt(2.0 * noise2) / float(np.linalg.norm(reference)),
            "pair": True,
        }
    )
    print(f"{size[0]}x{size[1]} Cycles {reference_samples} spp (two seeds): error {rows[-1]['error']:.4f}", flush=True)
    first_sample = first_sample_check(scene, folder)
    # The layer's error and seconds against the same reference at several subdivisions
    # (physics.forward.FOOTPRINT_SUBDIVISION; k = 1: each voxel centre a Gaussian of VOXEL_BLUR).
    forward = importlib.import_module("bl_ext.user_default.aurora_borealis.physics.forward")
    chosen, threshold, framed_k = forward.FOOTPRINT_SUBDIVISION, forward.SUBDIVIDE_FROM_PX, forward.FRAMED_SUBDIVISION
    framed = not isinstance(grids, tuple) and grids.has_frame
    sweep = []
    try:
        forward.SUBDIVIDE_FROM_PX = 0.0  # every k as such, whatever the voxels' size in the image
        for k in subdivisions:
            forward.FOOTPRINT_SUBDIVISION = forward.FRAMED_SUBDIVISION = k
            start = time.perf_counter()
            pixels = layer.render_rgb(inputs, workers=1)
            seconds = time.perf_counter() - start
            sweep.append({"subdivision": k, "seconds": seconds, "error": error(pixels, reference, noise2)})
            print(f"{size[0]}x{size[1]} layer, k = {k}: {seconds:6.2f} s, error {sweep[-1]['error']:.4f}", flush=True)
    finally:
        forward.FOOTPRINT_SUBDIVISION, forward.SUBDIVIDE_FROM_PX = chosen, threshold
        forward.FRAMED_SUBDIVISION = framed_k
    layer_rows = []
    for key, (workers, pixels, seconds) in runs.items():
        e = error(pixels, reference, noise2)
        at, extrapolated = time_at_error(rows, e)
        layer_rows.append(
            {
                "run": key,
                "workers": workers,
                "seconds": seconds,
                "error": e,
                "mean_error": float(abs(pixels.mean() - reference.mean()) / reference.mean()),
                "cycles_seconds_at_equal_error": at,
                "extrapolated": extrapolated,
                "speedup": at / seconds if at else None,
            }
        )
        print(
            f"{size[0]}x{size[1]} layer, workers {key}: {seconds:6.2f} s, error {e:.4f}, "
            f"Cycles at that error {at and round(at, 1)} s{' (extrapolated)' if extrapolated else ''}",
            flush=True,
        )
    voxel, centres, _ = lit_list(grids)
    _, _, scale, visible = inputs.camera.project(centres)
    return {
        "voxel_px": [float(np.min(scale[visible]) * voxel), float(np.max(scale[visible]) * voxel)],
        "voxel_edges_m": [voxel] * 3 if not framed else [float(e) for e in grids.edges_m],
        "framed": framed,
        "framed_subdivision": framed_k,
        "subdivide_from_px": threshold,
        "size": list(size),
        "voxel_size_m": voxel,
        "lit_voxels": int(centres.shape[0]),
        "layer_read_seconds": read_seconds,
        "voxel_blur": forward.VOXEL_BLUR,
        "subdivision": chosen,
        "subdivision_sweep": sweep,
        "first_sample": first_sample,
        "reference": {
            "samples": reference_samples,
            "seeds": list(seeds),
            "renders": [info_a, info_b],
            "seconds": [info_a["seconds"], info_b["seconds"]],
            "noise": math.sqrt(noise2) / float(np.linalg.norm(reference)),
        },
        "cycles": rows,
        "layer": layer_rows,
    }


def runs_text(result) -> str:
    """Every run whose renders the figures use, in order: the --stage runs that rendered a reference
    render, then each size's own run."""
    seen, parts = set(), []
    for entry in result["figures"]["sizes"]:
        for info in entry["reference"].get("renders", []):
            if info.get("stage") and (info["command"], info["date"]) not in seen:
                seen.add((info["command"], info["date"]))
                parts.append(
                    f"`{info['command']}` ({info['date']}, load average {info['load_average_1min']} at the start: "
                    f"the reference render of seed {info['seed']}, {info['seconds']:.0f} s)"
                )
        run = entry.get("run")
        if run and (run["command"], run["date"]) not in seen:
            seen.add((run["command"], run["date"]))
            parts.append(
                f"`{run['command']}` ({run['date']}, load average {run['load_average_1min']} at the start and "
                f"{run['load_average_1min_end']} at the end{load_note(run)})"
            )
    return "; ".join(parts)


def section(result) -> str:
    lines = [
        "## Aurora layer against Cycles (aurora alone)",
        "",
        f"Runs: {runs_text(result)}; {result['machine']['cpus']} CPUs. A load average at the start counts the "
        "minute before the run, one at the end the run's own renders (they use every core). "
        "The default preset at final quality seen by the default scene's camera, no scene; "
        "errors are relative L2 against a Cycles reference (the mean of two renders with different seeds, its own "
        "noise taken out), Cycles with a 1-pixel box filter, the layer as `aurora_addon.layer.render_rgb` runs it "
        "(reading the bake file).",
        "",
        "| size | renderer | samples / workers | seconds | error | Cycles s at equal error | speed-up |",
        "|---|---|---|---|---|---|---|",
    ]
    for entry in result["figures"]["sizes"]:
        size = f"{entry['size'][0]}×{entry['size'][1]}"
        for row in entry["cycles"]:
            how = f"{row['samples']} spp" + (" (two seeds)" if row.get("pair") else "")
            lines.append(f"| {size} | Cycles | {how} | {row['seconds']:.2f} | {row['error']:.4f} | | |")
        for row in entry["layer"]:
            at = row["cycles_seconds_at_equal_error"]
            mark = " (extrapolated)" if row["extrapolated"] else ""
            lines.append(
                f"| {size} | layer | {row.get('run', row['workers'])} | {row['seconds']:.2f} | {row['error']:.4f} "
                f"| {'' if at is None else f'{at:.1f}{mark}'} | "
                f"{'' if row['speedup'] is None else format(row['speedup'], '.0f') + '×'} |"
            )
        ref = entry["reference"]
        seeds = f" (seeds {', '.join(map(str, ref['seeds']))})" if "seeds" in ref else ""
        lines.append(
            f"| {size} | reference | 2 × {ref['samples']} spp{seeds} | {sum(ref['seconds']):.1f} | "
            f"noise {ref['noise']:.4f} | | |"
        )
    best, verdicts = [], []
    for entry in result["figures"]["sizes"]:
        name = f"{entry['size'][0]}×{entry['size'][1]}"
        rows = [row for row in entry["layer"] if row["speedup"] and row.get("run") != "2, running"]
        floor = lower_bound(entry)
        if floor is not None:
            # A measured bound needs no extrapolation: it decides the goal where it exists.
            best.append(f"at least {floor[0]:.0f}× at {name} (a bound, no extrapolation: below)")
            verdicts.append(f"{'met' if floor[0] >= 20.0 else 'not shown by the bound'} at {name}")
        elif rows:
            top = max(rows, key=lambda row: row["speedup"])
            how = (
                " (Cycles' time extrapolated: it was not run to that error)"
                if top["extrapolated"]
                else " (Cycles' time interpolated between its measured sample counts)"
            )
            best.append(f"{top['speedup']:.1f}× at {name}{how}")
            verdicts.append(f"{'met' if top['speedup'] >= 20.0 else 'not met'} at {name}")
        else:
            verdicts.append(f"not measured at {name} (no equal-error point)")
    profile = "; ".join(
        f"{e['size'][0]}×{e['size'][1]}: {e['lit_voxels']:,} lit voxels of {e['voxel_size_m']:.0f} m, "
        f"reading the .vdb {e['layer_read_seconds']:.2f} s"
        for e in result["figures"]["sizes"]
        if "lit_voxels" in e
    )
    for entry in result["figures"]["sizes"]:
        if entry.get("subdivision_sweep"):
            lines += [
                "",
                f"The layer at {entry['size'][0]}×{entry['size'][1]} by its subdivision k (the splatted points are "
                "the trilinear field on the lattice of Δ/k through the voxel centres, each a Gaussian of the Δ/k "
                f"tent's σ; k = 1: the voxel centres, σ {entry['voxel_blur']:g} Δ; {uses_text(entry)}), error "
                "against the same reference and seconds in this process: "
                + ", ".join(sweep_text(entry, row) for row in entry["subdivision_sweep"])
                + "."
                + convergence_text(entry),
            ]
    lines += ["", quality_text(result)]
    against = []
    for e in result["figures"]["sizes"]:
        pixels = 3 * e["size"][0] * e["size"][1]
        err = min(row["error"] for row in e["layer"])
        against.append(
            f"at {e['size'][0]}×{e['size'][1]} the reference's own noise is {100 * e['reference']['noise']:.3f} % "
            f"against the layer's {100 * err:.3f} %, estimated over {pixels:,} pixel values (so known to "
            f"√(2/{pixels:,}) = {100 * math.sqrt(2 / pixels):.2f} % of its square)"
        )
    lines += [
        "",
        "What the errors are against: the reference is Cycles itself (the add-on's volume settings), the mean of "
        "two renders with different seeds; their difference estimates its own noise without bias "
        "(‖a − b‖²/4 for the mean of two, the seeds' noise being independent), which is taken out of every error "
        "(error² = ‖I − R‖² − σ_R²): "
        + "; ".join(against)
        + ". "
        + pair_text(result)
        + "The layer has no noise, so its error is its bias against converged Cycles; Cycles' own "
        "ray-marching bias against the exact integral is in neither error and not measured here.",
    ]
    first = [e for e in result["figures"]["sizes"] if "first_sample" in e]
    if first:
        lines += [
            "",
            "Cycles at 1 spp has a lower error than at 2 spp because its first sample is taken at the pixel "
            "centre: a 1-spp render with a Gaussian pixel filter of 0.01 px differs from one of 1.5 px by "
            + ", ".join(f"{100 * e['first_sample']['1_spp']:.2f} %" for e in first)
            + " (relative L2; at 2 spp by "
            + ", ".join(f"{100 * e['first_sample']['2_spp']:.1f} %" for e in first)
            + "; "
            + ", ".join(f"{e['size'][0]}×{e['size'][1]}" for e in first)
            + "), so a 1-spp render point-samples "
            "the image (only the ray march's offset is random) where more samples sample the pixel box. It is "
            "another estimator, not a better one, and it does not enter the comparison: the layer's errors lie "
            "far below the 1- and 2-spp errors, and its equal-error times come from the counts that bracket them.",
        ]
    lines += [
        "",
        f"Goal (issue 15): the layer ≥ 20× faster than Cycles at equal error, for a still (the layer in this "
        f"process or starting its workers). Measured here: {', '.join(best) or 'no equal-error point'}; the goal "
        f"is **{'; '.join(verdicts)}**. "
        "In the table, Cycles' time at the layer's error is interpolated log-log between its sample counts, or "
        "extrapolated from the last two (marked) where the layer's error is below that of the most samples timed: an "
        "estimate only, since Cycles' rate of convergence changes with its samples. The layer's cost "
        f"grows with the lit voxels (each splatted over the few pixels its Gaussian reaches), Cycles' with pixels × "
        f"samples ({profile}).",
        "",
    ]
    bound = bound_text(result)
    if bound:
        lines += [bound, ""]
    if RESULT_CAMERA.exists():
        lines += [camera_text(json.loads(RESULT_CAMERA.read_text())), ""]
    framed = REPO / "bench" / "results" / "layer_framed.json"
    if framed.exists():
        lines += [framed_text(json.loads(framed.read_text())), ""]
    crosscheck = REPO / "bench" / "results" / "layer_crosscheck.json"
    if crosscheck.exists():
        lines += [crosscheck_text(json.loads(crosscheck.read_text())), ""]
    sequence = REPO / "bench" / "results" / "layer_sequence.json"
    if sequence.exists():
        lines += [sequence_text(json.loads(sequence.read_text())), ""]
    timelapse = REPO / "bench" / "results" / "layer_sequence_timelapse.json"
    if timelapse.exists():
        lines += [timelapse_text(json.loads(timelapse.read_text())), ""]
    return "\n".join(lines)


def camera_text(result) -> str:
    """The same measures on the product's camera-fitted field-aligned bake (``--bake camera``)."""
    parts = []
    for e in result["figures"]["sizes"]:
        edges = e.get("voxel_edges_m") or [e["voxel_size_m"]] * 3
        grids = (
            f"{min(edges):.0f} m × {max(edges) / min(edges):g} along B"
            if e.get("framed")
            else f"{edges[0]:.0f} m cubic"
        )
        ref = e["reference"]
        cycles = ", ".join(
            f"{row['samples']} spp{' (two seeds)' if row.get('pair') else ''} {100 * row['error']:.2f} % in "
            f"{row['seconds']:.1f} s"
            for row in e["cycles"]
        )
        layer_rows = []
        for row in e["layer"]:
            at = row["cycles_seconds_at_equal_error"]
            speed = (
                ""
                if at is None
                else f", Cycles at that error {at:.0f} s{' (extrapolated)' if row['extrapolated'] else ''}: "
                f"{at / row['seconds']:.1f}×"
            )
            layer_rows.append(
                f"{RUN_NAMES.get(row.get('run'), row.get('run'))} {100 * row['error']:.2f} % in {row['seconds']:.2f} s"
                f"{speed}"
            )
        sweep = ", ".join(sweep_text(e, row) for row in e.get("subdivision_sweep", []))
        floor = lower_bound(e)
        bound = (
            f"; without extrapolating, at least {floor[0]:.0f}× (Cycles' lowest measured error is above the layer's "
            "raw error)"
            if floor is not None
            else ""
        )
        still = [row["speedup"] for row in e["layer"] if row["speedup"] and row.get("run") != "2, running"]
        if still:
            extrapolated = any(row["extrapolated"] for row in e["layer"])
            bound += f"; goal ≥ 20×: {'met' if max(still) >= 20.0 else 'not met'}" + (
                " (Cycles' time extrapolated past its most samples)" if extrapolated and floor is None else ""
            )
        run = e.get("run", {})
        parts.append(
            f"at {e['size'][0]}×{e['size'][1]} (`{run.get('command', result['command'])}`, {run.get('date', result['date'])}, "
            f"load average {run.get('load_average_1min')} at the start and {run.get('load_average_1min_end')} at the "
            f"end{load_note(run) if run else ''}): {e['lit_voxels']:,} lit voxels of {grids} (a voxel "
            f"{e['voxel_px'][0]:.2f}-{e['voxel_px'][1]:.2f} px across), reading the .vdb {e['layer_read_seconds']:.2f} "
            f"s; the reference 2 × {ref['samples']} spp (its noise {100 * ref['noise']:.2f} %); Cycles {cycles}; the "
            f"layer (Final: k = {e.get('framed_subdivision', 1)} on field-aligned grids) "
            + "; ".join(layer_rows)
            + bound
            + (
                f"; by the field-aligned subdivision k (physics.forward.FRAMED_SUBDIVISION), in this process: {sweep}"
                if sweep
                else ""
            )
        )
    return (
        "**On the product's bake** (`--bake camera`: the camera-fitted field-aligned voxels that Voxel Size from "
        "Camera bakes by default and `make render` renders; the rows above are on the preset's 1000 m cubic voxels), "
        "the same measures against the same kind of reference: " + "; ".join(parts) + "."
    )


def framed_text(result) -> str:
    """bench/layer_framed.py's sentence: the field-aligned subdivision against the finest one."""
    m = result["machine"]
    parts = []
    for e in result["figures"]["sizes"]:
        edges = e["voxel_edges_m"]
        finest = max(row["subdivision"] for row in e["rows"])
        rows = ", ".join(
            f"k = {row['subdivision']} in {row['seconds']:.1f} s"
            + (
                f" ({100 * row['error_against_finest']:.2f} % from k = {finest}, means within "
                f"{100 * row['mean_against_finest']:.3f} %)"
                if row["subdivision"] != finest
                else ""
            )
            for row in e["rows"]
        )
        rule = ""
        if "subdivide_from_px" in e:
            below = e["voxel_px"][1] < e["subdivide_from_px"]
            rule = (
                f"; the voxels image under {e['subdivide_from_px']:g} px, so Final (physics.forward.SUBDIVIDE_FROM_PX) "
                "splats them at k = 1 whatever FRAMED_SUBDIVISION says"
                if below
                else f"; voxels of {e['subdivide_from_px']:g} px or more take FRAMED_SUBDIVISION"
            )
        parts.append(
            f"at {e['size'][0]}×{e['size'][1]} ({e['lit_voxels']:,} lit voxels of {min(edges):.0f} m × "
            f"{max(edges) / min(edges):g} along B, {e['voxel_px'][0]:.2f}-{e['voxel_px'][1]:.2f} px across) {rows}{rule}"
        )
    return (
        f"**Field-aligned subdivision on the product's bake** (`{result['command']}`, {result['date']}, load average "
        f"{m['load_average_1min']} at the start and {m['load_average_1min_end']} at the end"
        f"{load_note(result)}): the default preset baked as `make render` bakes it (Voxel Size from "
        "Camera), the layer in one process at field-aligned subdivision k, every k as such (the default k = 1: ⌈r⌉ points along "
        "each voxel's long edge, its centre across; k = 3: the trilinear field on a lattice whose tents rebuild "
        "it exactly, as the footprint lattice does for cubic voxels, which measured 0.03 % from converged Cycles "
        "at 960×540 above): " + "; ".join(parts) + ". The difference from the finest k run is what the default adds to "
        "the layer's error against Cycles on these grids (Cycles itself is not rendered here; below k = 3 the finest "
        "k run is itself short of the exact lattice, so the difference is then a lower bound)."
    )


def crosscheck_text(result) -> str:
    """bench/layer_crosscheck.py's table: the layer against converged Cycles, three presets, two cameras."""
    f, m = result["figures"], result["machine"]
    lines = [
        f"**Cross-check** (`{result['command']}`, {result['date']}, load average {m['load_average_1min']} at the "
        f"start and {m['load_average_1min_end']} at the end{load_note(result)}; Blender {m['blender']}): the layer "
        f"against Cycles (2 × {f['samples']} spp, seeds {', '.join(map(str, f['seeds']))}, its own noise taken out), "
        "aurora alone; goal (issue 15): relative L2 ≤ 2 %, mean within 1 %.",
        "",
        "| preset | bake | camera | size | relative L2 | (raw, reference noise) | mean | goal |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in f["cases"]:
        met = row["l2"] <= 0.02 and row["mean"] <= 0.01
        lines.append(
            f"| {row['preset']} | {row['quality'].lower()} | {row['camera']} | {row['size'][0]}×{row['size'][1]} | "
            f"{100 * row['l2']:.2f} % | ({100 * row['l2_raw']:.2f} %, {100 * row['reference_noise']:.2f} %) | "
            f"{100 * row['mean']:.2f} % | {'met' if met else 'not met'} |"
        )
    return "\n".join(lines)


def quality_text(result) -> str:
    """The Layer Quality setting's two choices by size: Final (the layer's k rule) and Draft (k = 1)."""
    parts = []
    for entry in result["figures"]["sizes"]:
        sweep = {row["subdivision"]: row for row in entry.get("subdivision_sweep", [])}
        if 1 not in sweep:
            continue
        lo, hi = entry["voxel_px"]
        final = entry["subdivision"] if hi >= entry.get("subdivide_from_px", 0.0) else 1
        if final not in sweep:
            continue

        def one(row, cycles=entry["cycles"]):
            at, extrapolated = time_at_error(cycles, row["error"])
            speed = "" if at is None else f", {at / row['seconds']:.1f}× Cycles at that error"
            return f"{100 * row['error']:.2f} % in {row['seconds']:.2f} s{speed}{' (extrapolated)' if extrapolated else ''}"

        size = f"{entry['size'][0]}×{entry['size'][1]}"
        if final == 1:
            parts.append(f"at {size} (voxels {lo:.2f}-{hi:.2f} px) both are k = 1: {one(sweep[1])}")
        else:
            parts.append(f"at {size} (voxels {lo:.2f}-{hi:.2f} px) Final {one(sweep[final])}, Draft {one(sweep[1])}")
    if not parts:
        return ""
    return (
        "Layer Quality (the Quality panel's *Layer Quality*, `scene.aurora.layer_quality`, `render.py "
        "--layer-quality`): Final (the default) is the rule above, Draft is k = 1 everywhere; in one process "
        + "; ".join(parts)
        + "."
    )


def _grids_text(f) -> str:
    """The sequence's grids as the record names them (older records did not)."""
    g = f.get("sequence_grids")
    if not g:
        return f"{f['quality']} bake"
    edges = g["voxel_edges_m"]
    size = f"{min(edges):.0f} m × {max(edges) / min(edges):g} along B" if g["framed"] else f"{edges[0]:.0f} m cubic"
    return f"VDB sequence of {size} voxels, {g['lit_voxels']:,} lit in frame 1, baked at the aurora's own quality"


def _instants_text(f) -> str:
    counts = f.get("shutter_instants_by_frame")
    if not counts:
        return ""
    values = sorted({int(c) for text in counts for c in str(text).split(",") if c})
    each = " or ".join(str(v) for v in values)
    return (
        f"; each layer frame averaged {each} shutter instant{'s' if values != [1] else ''} "
        "(physics.forward.shutter_instants: one where no lit voxel moves a quarter pixel over the shutter)"
    )


def _errors_text(f) -> str:
    errors = f.get("errors_against_cycles_by_frame")
    if not errors:
        return (
            f" The layer's frames carry no aurora noise, Cycles' frames the noise of {f['samples']} samples; the two "
            "are not compared at equal error here."
        )
    parts = [
        f"frame {frame}: {100 * e['frame_l2']:.2f} % relative L2 over the frame, {100 * e['lit_l2']:.2f} % over the "
        f"{e['lit_pixels']:,} pixels the aurora lights (its layer above 1 % of its brightest pixel), means within "
        f"{100 * e['mean']:.2f} % and {100 * e['lit_mean']:.2f} %"
        for frame, e in sorted(errors.items(), key=lambda item: int(item[0]))
    ]
    return (
        " The layer's frames (composite) against the full Cycles frames, linear EXR: "
        + "; ".join(parts)
        + f". Cycles' noise at {f['samples']} samples is in both (the scene pass and the full frame) and is not "
        "taken out, so the L2 figures bound the layer's error from above; the means average the noise away."
    )


def sequence_text(seq) -> str:
    """The sequence bench's sentence (bench/layer_sequence.py)."""
    f = seq["figures"]
    measured = f.get("layer_frames_measured", f["frames"])
    per_frame = f.get("layer_seconds_by_frame") or []
    light = f.get("light_in_view_by_frame") or []
    spread = ""
    if per_frame:
        spread = f"; per frame {min(per_frame):.1f}-{max(per_frame):.1f} s"
        if light:
            spread += f", the light in view {100 * min(light):.0f}-{100 * max(light):.0f} % of the first frame's"
    layer_how = (
        f"measured on all {f['frames']} frames{spread}"
        if measured == f["frames"]
        else f"the scene pass {f['layer_scene_pass_seconds']:.1f} s once plus {f['layer_seconds_per_frame']:.2f} s per "
        f"frame of layer and composite, measured on {measured} frames{spread}, and extrapolated to {f['frames']}"
    )
    mode = f.get("time_mode", "time-lapse, 10 s a frame")
    shutter = "" if f.get("shutter_s") is None else f", shutter {f['shutter_s']:g} s"
    return (
        f"**Sequence** (`{seq['command']}`, {seq['date']}, load average {seq['machine']['load_average_1min']} "
        f"at the start and {seq['machine'].get('load_average_1min_end')} at the end{load_note(seq)}): "
        f"the `drifting_arc` preset ({_grids_text(f)}, drift keyframes) over {f['frames']} "
        f"frames at {f['size']} ({mode}{shutter}), {f['samples']} samples, render stages only (bakes left out, the "
        f"same for both): with the layer {f['layer_seconds']:.1f} s in all ({layer_how}; the Cycles scene pass "
        f"{'rendered once, the scene being static' if f['scene_pass_once'] else 'rendered with every frame'}"
        f"{_instants_text(f)}); "
        f"full Cycles frames {f['cycles_seconds_per_frame']:.1f} s per frame "
        f"(measured on {f['cycles_frames_measured']} frame{'s' if f['cycles_frames_measured'] > 1 else ''}), "
        f"{f['cycles_seconds_extrapolated']:.0f} s for {f['frames']}: **{f['speedup']:.1f}× faster** (goal 20×)."
        + _errors_text(f)
    )


def timelapse_text(seq) -> str:
    """What a time-lapse sequence's layer frames cost frame by frame, against the light in view and
    the shutter instants the exposure's motion needs."""
    f = seq["figures"]
    secs = f.get("layer_seconds_by_frame") or []
    light = f.get("light_in_view_by_frame") or []
    if not secs or not light:
        return ""
    gone = next((i for i, v in enumerate(light) if v < 0.2), None)
    instants = f.get("shutter_instants_by_frame") or []
    text = (
        f"In render.py's default time-lapse (10 s of aurora a frame, an 8 s exposure) the arc drifts 25 km south a "
        f"frame from 180 km north: `{seq['command']}` ({seq['date']}, load average "
        f"{seq['machine']['load_average_1min']} at the start) measured, frame by frame, the layer's seconds "
        + ", ".join(f"{v:.1f}" for v in secs)
        + " and the light in view "
        + ", ".join(f"{100 * v:.0f} %" for v in light)
        + " of the first frame's"
    )
    if gone is not None:
        text += f" (the arc grows brighter as it nears and has left the view by frame {gone + 1})"
    if not instants:
        return text + "."
    text += (
        ", each frame averaging "
        + ", ".join(str(c) for c in instants)
        + " shutter instants: over the 8 s exposure the arc's image moves many pixels, so its frames take the most "
        "instants (physics.forward.MOTION_SAMPLES_MAX, each a splat), and a frame with nothing in view one"
    )
    errors = f.get("errors_against_cycles_by_frame") or {}
    text += (
        f"; a full Cycles frame took {f['cycles_seconds_per_frame']:.1f} s (measured on "
        f"{f['cycles_frames_measured']}), so in time-lapse the layer's frames cost about what Cycles' do (the sequence "
        f"{f['speedup']:.1f}× faster in all, the scene pass rendered once), noise-free"
    )
    if "1" in errors:
        e = errors["1"]
        text += (
            f"; frame 1 against Cycles' {100 * e['frame_l2']:.2f} % relative L2 over the frame, "
            f"{100 * e['lit_l2']:.2f} % where the aurora lights it, means within {100 * e['mean']:.2f} % "
            f"(Cycles' noise at {f['samples']} samples not taken out)"
        )
    return text + "."


def pair_text(result) -> str:
    """What Cycles' row at the reference's samples is, where a size has one."""
    sizes = [
        f"{e['size'][0]}×{e['size'][1]}" for e in result["figures"]["sizes"] if any(r.get("pair") for r in e["cycles"])
    ]
    if not sizes:
        return ""
    return (
        f"Cycles' row at the reference's samples (two seeds; {', '.join(sizes)}) needs no reference at all: Cycles "
        "has no bias against its own expectation, so its error is its noise, √(‖a − b‖²/2) / ‖R‖; its seconds are "
        "the faster render's (the one less slowed by anything else on the machine: the choice that favours Cycles). "
    )


RUN_NAMES = {
    "1": "in one process",
    "2, starting them": "on 2 workers started for it",
    "2, running": "on 2 running workers",
}


def lower_bound(entry):
    """(speed-up, layer row) that needs neither an extrapolation nor the reference's noise taken out,
    or None: where the layer's raw error against the reference (its bias and the reference's own
    noise together, so at least its bias) is below Cycles' lowest measured error, Cycles needs more
    than that render's seconds to reach the layer's error, so the layer is at least that many times
    its own seconds faster (the best of the still rows: in one process or starting its workers)."""
    best = min(entry["cycles"], key=lambda row: row["error"])
    noise = entry["reference"]["noise"]
    rows = [row for row in entry["layer"] if row.get("run") != "2, running"]
    if not rows or max(math.hypot(row["error"], noise) for row in rows) >= best["error"]:
        return None
    top = min(rows, key=lambda row: row["seconds"])
    return best["seconds"] / top["seconds"], top


def bound_text(result) -> str:
    """The sentence of :func:`lower_bound` for every size that has one."""
    parts = []
    for entry in result["figures"]["sizes"]:
        if lower_bound(entry) is None:
            continue
        best = min(entry["cycles"], key=lambda row: row["error"])
        noise = entry["reference"]["noise"]
        rows = [row for row in entry["layer"] if row.get("run") != "2, running"]
        raw = max(math.hypot(row["error"], noise) for row in rows)
        speed = ", ".join(
            f"≥ {best['seconds'] / row['seconds']:.0f}× {RUN_NAMES.get(row.get('run'), row.get('run'))} "
            f"({row['seconds']:.1f} s)"
            for row in rows
        )
        parts.append(
            f"at {entry['size'][0]}×{entry['size'][1]} Cycles' lowest measured error, {100 * best['error']:.3f} % at "
            f"{best['samples']} spp in {best['seconds']:.0f} s, is above even the layer's raw error against the "
            f"reference ({100 * raw:.3f} %, the reference's noise not taken out, so at least the layer's bias), so "
            f"Cycles needs more than {best['seconds']:.0f} s to reach the layer's error: the layer is {speed} faster"
        )
    if not parts:
        return ""
    return "Without extrapolating and without taking any noise out: " + "; ".join(parts) + "."


def sweep_text(entry, row) -> str:
    """One subdivision's error and seconds, with Cycles' seconds at that error and the speed-up."""
    at, extrapolated = time_at_error(entry["cycles"], row["error"])
    text = f"k = {row['subdivision']}: {100 * row['error']:.2f} % in {row['seconds']:.2f} s"
    if at is None:
        return text
    return f"{text} (Cycles at that error {at:.0f} s{', extrapolated' if extrapolated else ''}: {at / row['seconds']:.1f}×)"


def uses_text(entry) -> str:
    """Which k the layer's own rows above used."""
    if "subdivide_from_px" not in entry:
        return f"this run's layer used k = {entry['subdivision']} throughout"
    lo, hi = entry["voxel_px"]
    k = entry["subdivision"] if hi >= entry["subdivide_from_px"] else 1
    return (
        f"the layer uses k = {entry['subdivision']} where a voxel images {entry['subdivide_from_px']:g} px or more "
        f"and k = 1 below; here the voxels image at {lo:.2f}-{hi:.2f} px, so its rows above are k = {k}"
    )


def convergence_text(entry) -> str:
    """How Cycles' error falls with its samples over the last two counts timed, and what that makes
    of its time at a lower error (the extrapolation's own slope)."""
    rows = sorted(entry["cycles"], key=lambda r: r["samples"])[-2:]
    if len(rows) < 2 or min(r["error"] for r in rows) <= 0:
        return ""
    (a, b) = rows
    slope = math.log(b["error"] / a["error"]) / math.log(b["samples"] / a["samples"])
    time_slope = math.log(b["error"] / a["error"]) / math.log(b["seconds"] / a["seconds"])
    return (
        f" Cycles' error fell as samples^{slope:.2f} from {a['samples']} to {b['samples']} spp (its sampler is "
        f"quasi-random), so its time at equal error grows as error^{1 / time_slope:.2f}, not error^-2: a "
        "smaller layer error buys less Cycles time than a Monte Carlo rate would say."
    )


def load_note(result) -> str:
    """What the load averages say: only the load at the start tells of other work, since the end's
    includes the bench's own renders (Cycles on every core, the layer's worker processes)."""
    machine = result.get("machine", result)
    start, end = (machine.get(k) for k in ("load_average_1min", "load_average_1min_end"))
    if start is None or end is None:
        return ""
    if start < 1.0:
        own = "" if end < 1.0 else f"; the {end} at the end counts the bench's own renders, which use every core"
        return f": idle at the start{own}"
    return (
        ": a one-minute average, so the start's counts work that ran in the minute before the bench or beside it, "
        "and every time may be inflated, Cycles' and the layer's alike"
    )


def write_doc(result) -> None:
    text = DOC.read_text() if DOC.exists() else ""
    block = f"{BEGIN}\n{section(result)}{END}"
    if BEGIN in text and END in text:
        text = text[: text.index(BEGIN)] + block + text[text.index(END) + len(END) :]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    DOC.write_text(text)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", default="480x270,960x540")
    parser.add_argument("--reference", type=int, default=256, help="Cycles samples of each reference render")
    parser.add_argument("--samples", default=",".join(map(str, SAMPLES)), help="Cycles sample counts to time")
    parser.add_argument("--no-write", action="store_true", help="print only")
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the recorded sizes not measured now (one size per run keeps each under the bench lock's 15 min)",
    )
    parser.add_argument(
        "--doc-only", action="store_true", help="only regenerate the docs/performance.md section from bench/results"
    )
    parser.add_argument("--reference-seeds", default="101,202", help="the Cycles seeds of the two reference renders")
    parser.add_argument(
        "--renders",
        type=Path,
        default=None,
        help="folder keeping the reference renders (each rendered once, then read): with --stage, separate runs "
        "can render them one by one",
    )
    parser.add_argument(
        "--stage", action="store_true", help="only render the reference renders (--reference-seeds) into --renders"
    )
    parser.add_argument(
        "--bake",
        choices=("preset", "camera"),
        default="preset",
        help="preset: the preset's 1000 m cubic voxels (bench/results/layer_speed.json); camera: the product's "
        "camera-fitted field-aligned bake, as make render bakes it (bench/results/layer_speed_camera.json)",
    )
    parser.add_argument("--result", type=Path, default=None, help="where the record goes (default by --bake)")
    parser.add_argument(
        "--subdivisions",
        default=",".join(map(str, SUBDIVISIONS)),
        help="the layer's subdivisions k to sweep (each k costs about k^3 the k = 1 time: on the camera-fitted 960x540 "
        "bake k = 3 took 12 min for the error k = 2 had)",
    )
    args = parser.parse_args(argv)
    if args.doc_only:
        write_doc(json.loads(RESULT.read_text()))
        return 0
    record = args.result or (RESULT_CAMERA if args.bake == "camera" else RESULT)
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    seeds = tuple(int(v) for v in args.reference_seeds.split(","))
    try:
        subdivisions = tuple(int(v) for v in args.subdivisions.split(","))
    except ValueError:
        subdivisions = ()
    if not subdivisions or min(subdivisions) < 1:
        parser.error(f"--subdivisions {args.subdivisions} is out of range; valid: whole numbers >= 1, comma-separated")
    if args.stage and args.renders is None:
        parser.error("--stage needs --renders (the folder that keeps the reference renders for a later run)")
    if not args.stage and len(seeds) != 2:
        parser.error(f"--reference-seeds {args.reference_seeds} is out of range; valid: two seeds (one with --stage)")
    if args.renders is not None:
        args.renders.mkdir(parents=True, exist_ok=True)
    addon = install()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    folder = Path(tempfile.mkdtemp(prefix="aurora-layer-bench-"))
    date = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    command = "python bench/layer_speed.py " + " ".join(argv or sys.argv[1:])
    entries = []
    for size in sizes:
        start_load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
        run = {
            "command": command,
            "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "load_average_1min": None if start_load is None else round(start_load, 2),
            "stage": args.stage,
        }
        entry = measure(
            addon,
            size,
            args.reference,
            folder,
            [int(v) for v in args.samples.split(",")],
            renders=args.renders,
            seeds=seeds,
            run=run,
            camera_bake=args.bake == "camera",
            subdivisions=subdivisions,
        )
        if entry is None:
            print(f"{size[0]}x{size[1]}: reference renders kept in {args.renders}")
            continue
        end_load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
        entry["run"] = {
            "command": command,
            "date": date,
            "load_average_1min": None if start_load is None else round(start_load, 2),
            "load_average_1min_end": None if end_load is None else round(end_load, 2),
        }
        entries.append(entry)
    if args.stage:
        return 0
    if args.merge and record.exists():
        measured = {tuple(e["size"]) for e in entries}
        kept = [e for e in json.loads(record.read_text())["figures"]["sizes"] if tuple(e["size"]) not in measured]
        entries = sorted(kept + entries, key=lambda e: e["size"][0] * e["size"][1])
    load_end = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    result = {
        "benchmark": "layer_speed",
        "command": command,
        "date": date,
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_1min": None if load is None else round(load, 2),
            "load_average_1min_end": None if load_end is None else round(load_end, 2),
            "python": platform.python_version(),
            "blender": bpy.app.version_string,
        },
        "figures": {"sizes": entries},
    }
    if not args.no_write:
        record.parent.mkdir(exist_ok=True)
        record.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
        if record in (RESULT, RESULT_CAMERA):
            write_doc(json.loads(RESULT.read_text()))
        print(f"wrote {record}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
