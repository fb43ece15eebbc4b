# SPDX-License-Identifier: GPL-3.0-or-later
"""bench/converge.py's all-sky tile: its rays are the equisolid frame's, its View holds them all,
and its reference walks the camera default's points."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import converge  # noqa: E402

from physics import beams  # noqa: E402
from physics.params import load_preset, with_overrides  # noqa: E402


def test_fisheye_directions_invert_the_layers_equisolid_projection():
    frame = converge.fisheye_frame(960, 540)
    rng = np.random.default_rng(3)
    # pixels inside the 180° circle (radius = half the frame height)
    radius, angle = 269.0 * np.sqrt(rng.random(200)), 2 * np.pi * rng.random(200)
    px, py = 480.0 + radius * np.cos(angle), 270.0 + radius * np.sin(angle)
    directions = converge.fisheye_directions(frame, px, py)
    assert np.allclose(np.linalg.norm(directions, axis=1), 1.0)
    qx, qy, _, visible = frame.project(np.asarray(converge.CAMERA_M) + 1e5 * directions)
    assert visible.all() and np.allclose(qx, px, atol=1e-6) and np.allclose(qy, py, atol=1e-6)
    # north (+Y) at the top of the image, east (+X) on the left, the zenith at the centre
    assert np.allclose(converge.fisheye_directions(frame, np.array([480.0]), np.array([270.0])), [[0, 0, 1]])
    top, left = converge.fisheye_directions(frame, np.array([480.0, 300.0]), np.array([100.0, 270.0]))
    assert top[1] > 0.5 and abs(top[0]) < 1e-12 and left[0] > 0.5 and abs(left[1]) < 1e-12


@pytest.mark.parametrize("centre", [(554.0, 298.0), (480.0, 270.0), (640.0, 120.0)])
def test_the_tile_view_holds_every_ray_of_the_tile(centre):
    tile = (64, 36)
    cam = converge.fisheye_tile_camera(centre, tile)
    x0, y0 = cam.box
    assert 0 <= x0 <= 960 - tile[0] and 0 <= y0 <= 540 - tile[1]
    px, py = np.meshgrid(np.linspace(x0, x0 + tile[0], 97), np.linspace(y0, y0 + tile[1], 55))
    rays = converge.fisheye_directions(converge.fisheye_frame(960, 540), px.ravel(), py.ravel())
    far = np.asarray(converge.CAMERA_M) + 300e3 * rays  # every ray at 300 km, the margin 1 m (rounding)
    strict = converge.View(cam.view.origin, cam.view.forward, cam.view.up, cam.view.half_tan_x, cam.view.half_tan_y, 1)
    assert strict.contains(far).all()
    # and not much more: the cone's corners lie within 10 % of the tile's extent
    wider = converge.View(strict.origin, strict.forward, strict.up, 0.9 * strict.half_tan_x, 0.9 * strict.half_tan_y, 0)
    assert not wider.contains(far).all()


def test_the_aligned_reference_walks_the_camera_defaults_points():
    corona = load_preset("corona")
    camera_voxel = 362.0
    with converge.camera_nodes(camera_voxel):
        fine = with_overrides(corona, {"grid.voxel_size_m": 90.5, "grid.along_field": 4.0})
        nodes = [plan.nodes for plan in beams.plan(fine)[1]]
    default = with_overrides(corona, {"grid.voxel_size_m": camera_voxel, "grid.along_field": 4.0})
    assert nodes == [plan.nodes for plan in beams.plan(default)[1]]
    assert nodes != [plan.nodes for plan in beams.plan(fine)[1]]  # the fine voxels' own rule differs


def test_entries_are_kept_per_preset_camera_and_width_the_make_render_frames_first(tmp_path, monkeypatch):
    # A --width run records beside the 960 px entries, never over them, and the goal's entry (the
    # default preset, perspective, 960 px) stays first whatever ran last.
    def entry(preset, width=None, camera=None):
        r = {"preset": preset, "failed": "not measured"}
        if width is not None:
            r["width"] = width
        if camera is not None:
            r["camera"] = camera
        return r

    results = tmp_path / "converge.json"
    previous = [entry("folded_curtain"), entry("rayed_arc"), entry("corona", camera="fisheye")]
    results.write_text(json.dumps(previous), encoding="utf-8")
    monkeypatch.setattr(converge, "RESULTS", results)
    monkeypatch.setattr(converge, "_write_docs", lambda text, results: None)
    monkeypatch.setattr(converge, "study", lambda preset, *args: entry(preset, converge.WIDTH))
    try:
        assert converge.main(["--presets", "folded_curtain", "--width", "480", "--write"]) == 0
        assert converge.main(["--presets", "folded_curtain", "--width", "240", "--write"]) == 0
    finally:
        converge.WIDTH, converge.HEIGHT = 960, 540
    got = [(r["preset"], r.get("camera", "perspective"), r.get("width", 960)) for r in json.loads(results.read_text())]
    assert got == [
        ("folded_curtain", "perspective", 960),
        ("rayed_arc", "perspective", 960),
        ("corona", "fisheye", 960),
        ("folded_curtain", "perspective", 480),
        ("folded_curtain", "perspective", 240),
    ]
    assert converge._entry_key(entry("corona")) != converge._entry_key(entry("corona", 480))


def test_an_entry_with_the_voxel_floor_lowered_is_kept_beside_the_products(tmp_path, monkeypatch):
    # --finest-voxel-m measures what a finer camera voxel would give where the floor holds it: its
    # entry must not replace the product's entry of the same preset, camera and width.
    results = tmp_path / "converge.json"
    product = {"preset": "corona", "width": 1920, "failed": "product floor"}
    results.write_text(json.dumps([product]), encoding="utf-8")
    monkeypatch.setattr(converge, "RESULTS", results)
    monkeypatch.setattr(converge, "_write_docs", lambda text, results: None)
    seen = []

    def study(preset, *args):
        seen.append(converge.FINEST_VOXEL_M)
        r = {"preset": preset, "width": converge.WIDTH, "failed": "lowered floor"}
        return r | ({"finest_voxel_m": converge.FINEST_VOXEL_M} if converge.FINEST_VOXEL_M else {})

    monkeypatch.setattr(converge, "study", study)
    try:
        assert converge.main(["--presets", "corona", "--width", "1920", "--finest-voxel-m", "50", "--write"]) == 0
    finally:
        converge.WIDTH, converge.HEIGHT, converge.FINEST_VOXEL_M = 960, 540, None
    got = json.loads(results.read_text())
    assert seen == [50.0] and [r["failed"] for r in got] == ["product floor", "lowered floor"]
    assert (
        converge._entry_name(got[1]) == "corona (1920 px) (floor 50 m)"
        and converge._entry_name(got[0]) == "corona (1920 px)"
    )
    with pytest.raises(SystemExit):
        converge.main(["--finest-voxel-m", "70"])  # above the product's floor (64 m): refused


def test_the_reference_and_tile_limits_reach_the_study_and_bad_ones_are_refused(tmp_path, monkeypatch):
    # The corona at 1920 px needs a reference longer along B (32 m x 4 passed the 2 GB grid limit on
    # its tile) and a tile limit under which its fine cubic rows are recorded as refused.
    monkeypatch.setattr(converge, "RESULTS", tmp_path / "converge.json")
    monkeypatch.setattr(converge, "_write_docs", lambda text, results: None)
    seen = []

    def study(preset, *args):
        seen.append((converge.REFERENCE_ALONG_FIELD, converge.TILE_MEMORY_MB))
        return {"preset": preset, "failed": "not measured"}

    monkeypatch.setattr(converge, "study", study)
    saved = converge.REFERENCE_ALONG_FIELD, converge.TILE_MEMORY_MB
    try:
        converge.main(["--presets", "corona", "--reference-along-field", "16", "--tile-memory-mb", "1200"])
        assert seen == [(16.0, 1200.0)]
        for bad in (["--reference-along-field", "0.5"], ["--reference-along-field", "65"], ["--tile-memory-mb", "0"]):
            with pytest.raises(SystemExit):
                converge.main(["--presets", "corona", *bad])
    finally:
        converge.REFERENCE_ALONG_FIELD, converge.TILE_MEMORY_MB = saved
    assert seen == [(16.0, 1200.0)]


def test_a_row_refused_on_the_tile_is_tabled_as_such_and_left_out_of_the_plot(tmp_path):
    entry = json.loads((Path(converge.RESULTS)).read_text(encoding="utf-8"))[0]
    row = dict(entry["voxel"][-1])
    refused = {
        "voxel_m": 64.0,
        "along_field": 1.0,
        "edge_per_footprint": 0.64,
        "tile_refused": "voxel_size_m = 64 m needs more than the grids' memory limit of 1200 MB",
        "tile_memory_mb": 1200.0,
        "per_point": 1,
        "frame": {},
    }
    entry = {**entry, "voxel": [refused, row]}
    text = converge.markdown([entry])
    assert "| 64 | 0.64 | refused on the tile (grids > 1200 MB) | — | — | — | — |" in text
    assert f"{row['voxel_error']:.2%} ± {row['voxel_error_se']:.2%}" in text
    pytest.importorskip("matplotlib")
    converge.plot([entry], tmp_path / "converge.png")
    assert (tmp_path / "converge.png").stat().st_size > 0


def test_the_moonshot_line_gives_the_bake_and_the_floor_its_cpu_seconds_set():
    frame = {"seconds": 5.5, "bake_cpu_s": 4.1, "worker_cpu_s": [2.2, 1.9], "write_s": 2.2}
    text = converge._moonshot({"frame": frame})
    assert "Moonshot (≤ 3 s): 5.5 s, **not met**" in text and "8.2 s in all" in text and "before 4.1 s" in text
    assert "**met**" in converge._moonshot({"frame": {**frame, "seconds": 2.9}})
    assert converge._moonshot({"frame": {"refused": "too large"}}) == converge._moonshot(None) == ""
