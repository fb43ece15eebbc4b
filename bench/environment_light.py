# SPDX-License-Identifier: GPL-3.0-or-later
"""Cost of the aurora's environment image (the light it sheds on snow and trees) against its error.

Builds the default scene as ``make render`` does (``aurora.build_scene``: forest; the
folded_curtain preset added at preview, then baked at Final from the camera's pixel at
``--size``; the star sky), then makes the scene's environment image
(``aurora_addon.environment.LightJob``: read the bake, forward-map it, write and verify the EXR)
three ways and times each end to end:

- *product*: the size the scene needs (:func:`aurora_addon.environment.image_size`: 256 px where
  every surface is diffuse, as in the forest) with field-aligned voxels under a pixel along B
  splatted at their centres (:data:`physics.envmap.CENTRES_BELOW_PX`);
- *camera pixel*: the size a mirror needs (a lake: the horizon's pixel no wider than the camera's),
  with the same rule;
- *before*: the camera-pixel size with every voxel splatted at its points along B (what every
  scene got before the size rule; read with today's reader, which no longer rebuilds SparseGrids).

Error: the image's light on a horizontal surface (snow) and on a vertical one facing north (a
tree's side toward the aurora), luminance, relative to *before* (the finest image); the images
all hold the same flux by construction. Results in ``bench/results/environment_light.json`` and
the section between the ``environment-light`` markers of docs/performance.md.

Usage: ``python bench/environment_light.py [--size 960x540] [--preset folded_curtain]``
(bpy must be installed; about two minutes on two idle cores).
"""

from __future__ import annotations

import argparse
import dataclasses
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
sys.path.insert(0, str(REPO))
import build_extension  # noqa: E402

from bench import results  # noqa: E402

MODULE = "bl_ext.user_default.aurora_borealis"
DOC = REPO / "docs" / "performance.md"
MARK_BEGIN, MARK_END = "<!-- environment-light:begin -->", "<!-- environment-light:end -->"
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def install() -> None:
    zip_path = build_extension.build(Path(tempfile.mkdtemp(prefix="aurora-bench-dist-")))
    assert bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True
    ) == {"FINISHED"}


def directions(size: int) -> np.ndarray:
    """World direction (x east, y north, z up) of every pixel centre of the environment image (the
    inverse of :func:`physics.envmap.direction_uv`), NaN outside the horizon's circle."""
    centres = (np.arange(size) + 0.5) / size
    u = centres[None, :].repeat(size, 0)
    v = 1.0 - centres[:, None].repeat(size, 1)  # row 0 at the top
    a, b = 2.0 * (0.5 - u), 2.0 * (v - 0.5)
    z = 1.0 - (a * a + b * b)
    root = np.sqrt(np.clip(1.0 + z, 0.0, None))
    d = np.stack([a * root, b * root, z], -1)
    d[z < 0.0] = np.nan
    return d


def irradiance(pixels: np.ndarray, normal: tuple[float, float, float]) -> float:
    """Luminance-weighted irradiance (radiance units × sr) on a surface of ``normal`` from the image."""
    envmap = importlib.import_module(f"{MODULE}.physics.envmap")
    size = pixels.shape[0]
    omega = envmap.zenith_camera(size).pixel_solid_angle()
    cosine = np.nan_to_num(np.clip(directions(size) @ np.asarray(normal, dtype=np.float64), 0.0, None))
    return float(np.sum((pixels @ LUMINANCE) * cosine * omega))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="960x540", help="render size WxH (default 960x540)")
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--doc-only", action="store_true", help="regenerate the docs section from the record")
    args = parser.parse_args(argv)
    if args.doc_only:
        write_doc(results.load("environment_light"))
        return 0
    load_start = os.getloadavg()[0]
    width, height = (int(x) for x in args.size.split("x"))
    install()
    env = importlib.import_module(f"{MODULE}.aurora_addon.environment")
    envmap = importlib.import_module(f"{MODULE}.physics.envmap")
    sky = importlib.import_module(f"{MODULE}.aurora_addon.sky")
    layer = importlib.import_module(f"{MODULE}.aurora_addon.layer")
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    work = Path(tempfile.mkdtemp(prefix="aurora-bench-env-"))
    bpy.ops.wm.save_as_mainfile(filepath=str(work / "scene.blend"))  # the cache beside it
    scene = bpy.context.scene
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = width, height, 100
    assert bpy.ops.aurora.add(preset=args.preset, quality="PREVIEW") == {"FINISHED"}
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    assert bpy.ops.aurora.add_star_sky() == {"FINISHED"}
    plan = env.plan_light(scene)
    assert plan is not None, "the default scene has an environment image"
    camera_size = envmap.size_for(sky.pixel_angle_rad(scene))
    workers = layer.default_workers()
    rule = envmap.CENTRES_BELOW_PX
    variants = {
        "product": (plan.size, rule),
        "camera pixel": (camera_size, rule),
        "before": (camera_size, None),
    }
    rows, images = {}, {}
    for name, (size, centres) in variants.items():
        envmap.CENTRES_BELOW_PX = centres  # plan_pixels reads it at every call
        job_plan = dataclasses.replace(plan, size=size, ours=False, path=work / f"{name.replace(' ', '_')}.exr")
        start = time.perf_counter()
        job = env.LightJob(job_plan, workers)
        job.run()
        seconds = time.perf_counter() - start
        assert job.error is None, job.error
        images[name] = env.plan_pixels(job_plan, workers)
        rows[name] = {"size_px": size, "centres_below_px": centres, "seconds": round(seconds, 2)}
        print(f"{name}: {size} px in {seconds:.2f} s", flush=True)
    envmap.CENTRES_BELOW_PX = rule
    grid = layer.aurora_volumes(scene)[0].aurora.to_params("FINAL").grid
    for name, image in images.items():
        for surface, normal in (("horizontal", (0.0, 0.0, 1.0)), ("north", (0.0, 1.0, 0.0))):
            ratio = irradiance(image, normal) / irradiance(images["before"], normal)
            rows[name][f"{surface}_irradiance_error"] = round(float(ratio - 1.0), 6)
    figures = {
        "render_size": [width, height],
        "preset": args.preset,
        "workers": workers,
        "voxel_m": grid.voxel_size_m,
        "along_field": grid.along_field,
        "variants": rows,
        "blender": bpy.app.version_string,
    }
    data_path = results.record(
        "environment_light", figures, context=results.load_context(load_start, blender=bpy.app.version_string)
    )
    write_doc(results.load("environment_light"))
    print(f"wrote {data_path}")
    return 0


def markdown(data: dict) -> str:
    f, machine = data["figures"], data["machine"]
    rows = f["variants"]
    lines = [
        "## The aurora's environment image: cost against error",
        "",
        f"`{data['command']}` ({data['date']}; {machine['cpus']} CPUs, "
        f"load average {machine['load_average_1min']} / {machine.get('load_average_1min_end')}, Blender "
        f"{f['blender']}): the default scene at {f['render_size'][0]}×{f['render_size'][1]}, {f['preset']} baked at "
        f"Final ({f['voxel_m']:g} m voxels × {f['along_field'] or 1:g} along B), its environment image made by `LightJob` ({f['workers']} workers: read the bake, forward-map it, "
        "write and verify the EXR), end to end: *product*, the size the scene needs (every surface diffuse: "
        "256 px) with field-aligned voxels under a pixel along B at their centres; *camera pixel*, the size a "
        "mirror needs (a lake), the same rule; *before*, the image every scene got before the size rule (the "
        "camera's pixel, every voxel's points along B; today's reader). Error: the image's luminance irradiance "
        "on a horizontal surface (snow) and on a vertical one facing north (a tree's side toward the aurora) "
        "against *before*.",
        "",
        "| image | size px | voxels under a pixel along B | seconds | horizontal irradiance | north-facing irradiance |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in rows.items():
        rule = "points along B" if row["centres_below_px"] is None else f"centres (< {row['centres_below_px']:g} px)"
        lines.append(
            f"| {name} | {row['size_px']} | {rule} | {row['seconds']:.1f} | "
            f"{100 * row['horizontal_irradiance_error']:+.4f} % | {100 * row['north_irradiance_error']:+.4f} % |"
        )
    product, before = rows["product"], rows["before"]
    lines += [
        "",
        f"The forest (every surface diffuse) takes the *product* image: {before['seconds'] / product['seconds']:.1f}× "
        f"faster than *before* ({product['seconds']:.1f} s against {before['seconds']:.1f} s) for the same light on the "
        f"snow within {100 * abs(product['horizontal_irradiance_error']):.4f} %. A scene with a mirror (the lake's open "
        f"water) takes the *camera pixel* image, {rows['camera pixel']['seconds']:.1f} s"
        + (
            ": at that size hardly a voxel images under a pixel along B, and the centres rule changes its light by "
            "under 0.0001 %."
            if rows["camera pixel"]["horizontal_irradiance_error"] == 0.0
            else "."
        ),
    ]
    return "\n".join(lines)


def write_doc(data: dict) -> None:
    text = DOC.read_text()
    section = f"{MARK_BEGIN}\n{markdown(data)}\n{MARK_END}"
    if MARK_BEGIN in text:
        head, rest = text.split(MARK_BEGIN, 1)
        text = head + section + rest.split(MARK_END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    DOC.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
