# SPDX-License-Identifier: GPL-3.0-or-later
"""scripts/render.py: bad input exits 2 with one line, and a tiny headless render works end to end."""

from __future__ import annotations

import importlib
import os
import tempfile

import pytest
from bpy_helpers import REPO, run_python

SCRIPT = str(REPO / "scripts" / "render.py")


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--preset", "no_such_form"], "folded_curtain"),
        (["--resolution", "0x0"], "4..16384"),
        (["--resolution", "wide"], "WIDTHxHEIGHT"),
        (["--samples", "-3"], "1..65536"),
        (["--frame", "one"], "integer"),
        (["--frames", "9-3"], "START <= END"),
        (["--frame", "2", "--frames", "1-3"], "not allowed"),
        (["--iso", "nan"], "25..409600"),
        (["--shutter", "0"], "shutter"),
        (["--quality", "ultra"], "preview"),
        (["--landscape", "jungle"], "tundra"),
        (["--camera", "50mm"], "fisheye"),
        (["--video"], "--video needs --frames"),
        (["--frames", "1-2", "--real-time", "--shutter", "8"], "longer than a real-time frame"),
        (["--frames", "1-2", "--time-lapse", "4", "--shutter", "8"], "longer than the --time-lapse interval"),
        (["--frames=-1-3"], "START-END"),
        (["--fps", "0"], "1..240"),
        (["--site", "91,0"], "-90..90"),
        (["--site", "north"], "LAT,LON"),
        (["--site", "60,400"], "-180..360"),
        (["--time", "2026-12-15T25:00Z"], "time_utc"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args, expected):
    result = run_python(SCRIPT, *args, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert "Traceback" not in result.stderr + result.stdout


def test_bad_output_paths_exit_2_before_any_work(tmp_path):
    """A folder, an unknown suffix, a path under a file, an unwritable folder or nothing: one line, exit 2."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    cases = [
        (str(tmp_path), "is a folder"),
        (str(tmp_path / "shot.gif"), ".png"),
        (str(afile / "shot.png"), "is a file"),
        ("", "empty"),
        (str(tmp_path / "shot.mp4"), "--video"),
    ]
    if os.geteuid() != 0:  # root writes anywhere
        cases.append((str(locked / "shot.png"), "cannot be written"))
    for output, expected in cases:
        result = run_python(SCRIPT, "--output", output, timeout=60)
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1 and expected in lines[0], (output, result.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "locked"]


def test_blend_name_replaces_only_this_scripts_untouched_output(tmp_path):
    import render

    output = tmp_path / "shot.png"
    assert render.free_blend_path(output) == tmp_path / "shot.blend"
    (tmp_path / "shot.blend").write_bytes(b"saved by render.py")
    render.record_output(tmp_path / "shot.blend")
    assert render.free_blend_path(output) == tmp_path / "shot.blend"  # a rerun replaces its own file
    (tmp_path / "shot.blend").write_bytes(b"opened and saved by the artist")
    assert render.free_blend_path(output) == tmp_path / "shot-2.blend"
    (tmp_path / "shot-2.blend1").write_bytes(b"a lone backup")
    assert render.free_blend_path(output) == tmp_path / "shot-3.blend"


def test_help_lists_the_options():
    result = run_python(SCRIPT, "--help", timeout=60)
    assert result.returncode == 0
    for option in ("--preset", "--output", "--resolution", "--samples", "--frame", "--landscape", "--camera"):
        assert option in result.stdout


def test_headless_render_writes_image_and_blend(extension_zip, tmp_path):
    user = tempfile.mkdtemp(prefix="aurora-render-user-")
    output = tmp_path / "shot.png"
    # The user's own shot.blend (and its backup) sit where the render's .blend would go: never touched.
    users_blend, users_backup = tmp_path / "shot.blend", tmp_path / "shot.blend1"
    users_blend.write_bytes(b"the artist's work")
    users_backup.write_bytes(b"the artist's backup")
    result = run_python(
        SCRIPT,
        "--extension",
        str(extension_zip),
        "--output",
        str(output),
        "--resolution",
        "48x27",
        "--samples",
        "2",
        env={"BLENDER_USER_RESOURCES": user},
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert output.stat().st_size > 0
    assert users_blend.read_bytes() == b"the artist's work" and users_backup.read_bytes() == b"the artist's backup"
    blend = tmp_path / "shot-2.blend"
    assert blend.stat().st_size > 0 and f"blend: {blend}" in result.stdout and "instead" in result.stdout
    assert any((tmp_path / "aurora_cache").glob("*.vdb")), "bake cache must sit beside the .blend"
    assert "image:" in result.stdout and "total:" in result.stdout
    # The saved .blend opens with the aurora in it, its grids found through the relative path.
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(blend))
    volumes = [obj for obj in bpy.data.objects if obj.type == "VOLUME"]
    assert len(volumes) == 1 and volumes[0].data.filepath.startswith("//aurora_cache/")
    assert volumes[0].data.grids.load() and len(volumes[0].data.grids) == 3


def test_several_auroras_over_a_frame_range_with_exposure(addon, extension_zip, tmp_path):
    user = tempfile.mkdtemp(prefix="aurora-render-user-")
    output = tmp_path / "shot.png"
    result = run_python(
        SCRIPT,
        "--extension",
        str(extension_zip),
        "--output",
        str(output),
        "--preset",
        "rays",
        "--preset",
        "homogeneous_arc",
        "--quality",
        "preview",
        "--frames",
        "3-4",
        "--iso",
        "800",
        "--shutter",
        "15",
        "--resolution",
        "32x18",
        "--samples",
        "1",
        env={"BLENDER_USER_RESOURCES": user},
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert sorted(p.name for p in tmp_path.glob("shot_*.png")) == ["shot_0003.png", "shot_0004.png"]
    assert "bake 'rays' (preview)" in result.stdout and "bake 'homogeneous_arc' (preview)" in result.stdout
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "shot.blend"))
    assert len([o for o in bpy.data.objects if o.type == "VOLUME"]) == 2
    assert bpy.context.scene.aurora.iso == 800.0 and bpy.context.scene.aurora.shutter_s == 15.0


def test_auto_camera_is_the_fisheye_for_overhead_forms_only():
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    try:
        import render
    finally:
        sys.path.pop(0)
    assert render.camera_preset("auto", ["corona"]) == "FISHEYE"
    assert render.camera_preset("auto", ["folded_curtain"]) == "14MM"
    assert render.camera_preset("auto", ["corona", "folded_curtain"]) == "14MM"
    assert render.camera_preset("24mm", ["corona"]) == "24MM"


def test_the_default_sample_cap_is_the_scene_builders(addon):
    import importlib
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    try:
        import render
    finally:
        sys.path.pop(0)
    scene_build = importlib.import_module(f"{addon.__name__}.aurora_addon.scene_build")
    assert render.parse_args([]).samples == scene_build.RENDER_SAMPLES


def test_animated_range_bakes_a_sequence_then_renders_an_mp4(addon, extension_zip, tmp_path):
    user = tempfile.mkdtemp(prefix="aurora-render-user-")
    output = tmp_path / "anim.png"
    result = run_python(
        SCRIPT,
        "--extension",
        str(extension_zip),
        "--output",
        str(output),
        "--preset",
        "drifting_arc",
        "--quality",
        "preview",
        "--frames",
        "1-2",
        "--real-time",
        "--fps",
        "30",
        "--shutter",
        "0.02",
        "--video",
        "--resolution",
        "32x18",
        "--samples",
        "1",
        "--workers",
        "1",
        env={"BLENDER_USER_RESOURCES": user},
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert (tmp_path / "anim.mp4").stat().st_size > 0
    assert "bake animation 'Aurora' (preview, frames 1-2: 2 baked" in result.stdout
    sequence = sorted(p.name for p in (tmp_path / "aurora_cache" / "Aurora_sequence").iterdir())
    assert sequence == ["aurora_0001.vdb", "aurora_0002.vdb"]
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "anim.blend"))
    obj = next(o for o in bpy.data.objects if o.type == "VOLUME")
    assert obj.data.is_sequence and obj.data.frame_duration == 2 and obj.aurora.drift_keyframed
    scene = bpy.context.scene
    assert scene.aurora.time_mode == "REAL_TIME" and scene.render.fps == 30
    assert scene.render.use_motion_blur and abs(scene.render.motion_blur_shutter - 0.6) < 1e-6  # 0.02 s x 30 fps


def test_a_final_sequence_bakes_every_frame_at_the_cameras_voxels(addon, extension_zip, tmp_path):
    """--frames at the default --quality final: each frame's grids at the camera-derived voxels of
    the single-frame final bake, not at the Preview quality the aurora was added with."""
    import re

    user = tempfile.mkdtemp(prefix="aurora-render-user-")
    result = run_python(
        SCRIPT,
        "--extension",
        str(extension_zip),
        "--output",
        str(tmp_path / "final.png"),
        "--preset",
        "drifting_arc",
        "--frames",
        "1-2",
        "--resolution",
        "64x36",
        "--samples",
        "1",
        "--workers",
        "1",
        env={"BLENDER_USER_RESOURCES": user},
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "bake animation 'Aurora' (final, frames 1-2: 2 baked" in result.stdout
    camera_voxel = float(re.search(r"bake 'drifting_arc' \(final, (\d+) m voxels", result.stdout).group(1))
    vdb = importlib.import_module(f"{addon.__name__}.physics.vdb")

    def voxel_sizes(path):
        return {round(float(meta["voxel_size_m"])) for meta in vdb.inspect_file(path).values()}

    cache = tmp_path / "aurora_cache"
    single = [voxel_sizes(p) for p in cache.glob("aurora_*.vdb")]  # the preview the aurora was added at, the final
    assert {camera_voxel} in single and any(sizes != {camera_voxel} for sizes in single)
    for frame in (1, 2):
        assert voxel_sizes(cache / "Aurora_sequence" / f"aurora_000{frame}.vdb") == {camera_voxel}


def test_aurora_layer_frames_render_the_cycles_scene_pass_once(extension_zip, tmp_path):
    """--aurora-layer: the layer per frame composited over one Cycles scene pass (static scene)."""
    user = tempfile.mkdtemp(prefix="aurora-render-user-")
    output = tmp_path / "layer_####.png"
    result = run_python(
        SCRIPT,
        "--extension",
        str(extension_zip),
        "--output",
        str(output),
        "--aurora-layer",
        "--preset",
        "homogeneous_arc",
        "--quality",
        "preview",
        "--frames",
        "1-2",
        "--resolution",
        "32x18",
        "--samples",
        "2",
        "--landscape",
        "tundra",
        env={"BLENDER_USER_RESOURCES": user},
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "Cycles scene pass, once for all 2 frames" in result.stdout
    assert "aurora layer frame 1" in result.stdout and "aurora layer frame 2" in result.stdout
    for frame in (1, 2):
        assert (tmp_path / f"layer_{frame:04d}.png").stat().st_size > 0


def test_aurora_layer_follows_a_drifting_arc_sequence_into_an_mp4(extension_zip, tmp_path):
    """--aurora-layer over a VDB sequence with drift keyframes: one Cycles scene pass, one video."""
    user = tempfile.mkdtemp(prefix="aurora-render-user-")
    output = tmp_path / "drift.png"
    result = run_python(
        SCRIPT,
        "--extension",
        str(extension_zip),
        "--output",
        str(output),
        "--aurora-layer",
        "--preset",
        "drifting_arc",
        "--quality",
        "preview",
        "--frames",
        "1-2",
        "--real-time",
        "--fps",
        "30",
        "--shutter",
        "0.02",
        "--video",
        "--resolution",
        "32x18",
        "--samples",
        "1",
        "--workers",
        "1",
        "--landscape",
        "tundra",
        env={"BLENDER_USER_RESOURCES": user},
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "Cycles scene pass, once for all 2 frames" in result.stdout
    assert (tmp_path / "drift.mp4").stat().st_size > 0
    layers = sorted((tmp_path / "aurora_cache" / "layer").glob("drift_layer_*.exr"))
    assert [p.name for p in layers] == ["drift_layer_0001.exr", "drift_layer_0002.exr"]
    import bpy
    import numpy as np

    images = [bpy.data.images.load(str(p)) for p in layers]
    first, second = (np.array(image.pixels[:]) for image in images)
    assert first.sum() > 0 and not np.allclose(first, second), "the arc drifts between the frames"
