# SPDX-License-Identifier: GPL-3.0-or-later
"""What ``aurora_addon/baking.py`` does to an aurora object and its files, on the real ``bpy``.

The add-on is registered from this checkout (:func:`addon_source.registered`), so an object's
``aurora`` settings are the add-on's own registered properties, and the functions are the
checkout's module (the one ``make mutate`` mutates). Each test takes one function through the
cases that decide its result: a finished bake or a reused one, a sequence replaced, a file Blender
once failed to read, a cache file that is incomplete or of other parameters, a bake cancelled.
The bakes are small real ones (120 km arc, 4 km voxels: about half a second).
"""

from __future__ import annotations

import importlib
import json
import os
from pathlib import Path

import bpy
import pytest
from addon_source import load, registered

baking = load("baking")


@pytest.fixture(scope="module", autouse=True)
def source_addon():
    with registered() as root:
        yield root


def _physics(root, name):
    return importlib.import_module(f"{root.__name__}.physics.{name}")


def _params(root, seed=3):
    params = _physics(root, "params")
    overrides = {"grid.voxel_size_m": 4000.0, "sheet.points_km": [[-60.0, 200.0], [60.0, 200.0]], "seed": seed}
    return params.with_overrides(params.load_preset("homogeneous_arc"), overrides)


def _bake(root, path: Path, seed=3) -> Path:
    _physics(root, "bake").bake(_params(root, seed), path, workers=1)
    return path


def _aurora(name="Aurora", params_json="{}"):
    obj = bpy.data.objects.new(name, bpy.data.volumes.new(name))
    bpy.context.scene.collection.objects.link(obj)
    obj.aurora.params_json = params_json
    return obj


def _failed_read(path: Path) -> None:
    """Make Blender fail to read ``path`` once (it then keeps that failure for the path)."""
    path.write_bytes(b"a bake cut short by a crash")
    volume = bpy.data.volumes.new("reader")
    volume.filepath = str(path)
    assert not volume.grids.load()


def _grid_names(volume) -> list[str]:
    return sorted(g.name for g in volume.grids)


def _save(path: Path) -> None:
    assert bpy.ops.wm.save_as_mainfile(filepath=str(path)) == {"FINISHED"}


GRIDS = ["emission_4278", "emission_5577", "emission_6300"]


def test_active_aurora_and_aurora_objects():
    scene = bpy.context.scene
    plain = _aurora("Plain volume", params_json="")  # a volume the user made
    mesh = bpy.data.objects.new("Mesh", bpy.data.meshes.new("Mesh"))
    scene.collection.objects.link(mesh)
    mesh.aurora.params_json = "{}"  # every object has the settings; only volumes are auroras
    first, second = _aurora("A"), _aurora("B")
    elsewhere = bpy.data.objects.new("Other scene", bpy.data.volumes.new("Other"))
    bpy.data.scenes.new("Other").collection.objects.link(elsewhere)
    elsewhere.aurora.params_json = "{}"
    assert sorted(o.name for o in baking.aurora_objects(scene)) == ["A", "B"]
    layer = bpy.context.view_layer.objects
    layer.active = None
    assert baking.active_aurora(bpy.context) is None
    for obj, expected in ((plain, None), (mesh, None), (first, first), (second, second)):
        layer.active = obj
        assert baking.active_aurora(bpy.context) == expected, obj.name


def test_size_on_disk(tmp_path):
    obj = _aurora()
    assert baking.size_on_disk(obj) == 0  # nothing baked yet
    bake = tmp_path / "aurora_cache" / "aurora_x.vdb"
    bake.parent.mkdir()
    bake.write_bytes(b"\0" * 1234)
    obj.aurora.cache_file = str(bake)
    assert baking.size_on_disk(obj) == 1234
    _save(tmp_path / "a.blend")
    obj.aurora.cache_file = "//aurora_cache/aurora_x.vdb"  # beside the .blend, as bakes are recorded
    assert baking.size_on_disk(obj) == 1234
    bake.unlink()
    assert baking.size_on_disk(obj) == 0  # deleted by hand: nothing on disk


def test_apply_bake_records_a_finished_bake(source_addon, tmp_path):
    cache = baking.cache
    path = _bake(source_addon, tmp_path / "aurora_a.vdb")
    params = _params(source_addon)
    obj = _aurora()
    baking.apply_bake(obj, params, path, {"points": 123, "beams": 4}, seconds=3.14159)
    assert obj.data.filepath == str(path) and _grid_names(obj.data) == GRIDS
    settings = obj.aurora
    assert settings.parameter_hash == params.parameter_hash() and settings.cache_file == str(path)
    assert settings.bake_seconds == pytest.approx(3.14159, rel=1e-6)
    assert (settings.emission_points, settings.bake_status) == (123, "baked in 3.1 s")
    assert settings.sequence_status == ""  # not a sequence: its status is not touched
    entry = cache.read_manifest(tmp_path)["bakes"]["aurora_a.vdb"]
    assert entry["size"] == path.stat().st_size and list(entry["users"]) == [cache.SESSION]
    # a count beyond an IntProperty is shown at its largest; a bake without the count shows 0
    baking.apply_bake(obj, params, path, {"points": 2**40})
    assert settings.emission_points == 2**31 - 1
    baking.apply_bake(obj, params, path, {})
    assert (settings.emission_points, settings.bake_seconds, settings.bake_status) == (0, 0.0, "baked in 0.0 s")


def test_apply_bake_of_a_reused_bake_keeps_the_last_bakes_figures(source_addon, tmp_path):
    cache = baking.cache
    (tmp_path / "aurora_cache").mkdir()
    path = _bake(source_addon, tmp_path / "aurora_cache" / "aurora_b.vdb")
    _save(tmp_path / "shot.blend")
    obj = _aurora()
    obj.aurora.bake_seconds, obj.aurora.emission_points = 2.5, 77
    baking.apply_bake(obj, _params(source_addon), path, None)
    settings = obj.aurora
    assert (settings.bake_status, settings.bake_seconds, settings.emission_points) == ("cached bake reused", 2.5, 77)
    assert settings.cache_file == "//aurora_cache/aurora_b.vdb" and obj.data.filepath == settings.cache_file
    assert _grid_names(obj.data) == GRIDS
    # the saved file claims it by its name in the project; a reuse records no size (none was written)
    entry = cache.read_manifest(path.parent)["bakes"]["aurora_b.vdb"]
    assert entry["size"] is None and list(entry["users"]) == ["shot.blend"]


def test_apply_bake_replaces_a_loaded_sequence(source_addon, tmp_path):
    path = _bake(source_addon, tmp_path / "aurora_c.vdb")
    obj = _aurora()
    obj.data.is_sequence = True
    baking.apply_bake(obj, _params(source_addon), path, None)
    assert not obj.data.is_sequence and _grid_names(obj.data) == GRIDS
    assert obj.aurora.sequence_status == "still bake loaded; Bake Animation plays the sequence again"


def test_apply_bake_sets_cycles_step_from_the_grids_finest_voxel_edge(source_addon, tmp_path):
    # Cycles' automatic step on field-aligned grids is several times shorter than any voxel edge
    # (bench/volume_step.py); the step is set from the grids baked, in object space.
    scene_build = baking.scene_build
    params = _physics(source_addon, "params")
    obj = _aurora()
    baking.apply_bake(obj, _params(source_addon), _bake(source_addon, tmp_path / "cubic.vdb"), None)
    assert obj.data.render.space == "OBJECT"
    assert obj.data.render.step_size == pytest.approx(scene_build.STEP_VOXEL_EDGES * 4000.0, rel=1e-5)
    aligned = params.with_overrides(_params(source_addon), {"grid.along_field": 4.0})
    path = tmp_path / "aligned.vdb"
    _physics(source_addon, "bake").bake(aligned, path, workers=1)
    baking.apply_bake(obj, aligned, path, None)
    # across B, not along it (16 km) nor a diagonal of the rotated voxel
    assert obj.data.render.step_size == pytest.approx(scene_build.STEP_VOXEL_EDGES * 4000.0, rel=1e-5)
    # no grids (a file deleted meanwhile): Cycles' automatic step, not the last bake's
    baking.apply_bake(obj, aligned, tmp_path / "gone.vdb", None)
    assert obj.data.render.step_size == 0.0


def test_a_file_saved_with_the_automatic_step_gets_the_grids_step_on_load(source_addon, tmp_path):
    scene_build = baking.scene_build
    path = _bake(source_addon, tmp_path / "old.vdb")
    old, user, plain = _aurora("Old"), _aurora("User step"), _aurora("Plain volume", params_json="")
    for obj in (old, user, plain):
        baking.apply_bake(obj, _params(source_addon), path, None)
        obj.data.render.step_size = 0.0  # as files from before set_volume_step have it
    user.data.render.step_size = 123.0  # the user's own choice
    _save(tmp_path / "old.blend")
    assert bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "old.blend")) == {"FINISHED"}
    steps = {obj.name: obj.data.render.step_size for obj in bpy.data.objects}
    assert steps["Old"] == pytest.approx(scene_build.STEP_VOXEL_EDGES * 4000.0, rel=1e-5)
    assert (steps["User step"], steps["Plain volume"]) == (123.0, 0.0)  # kept; not an aurora: untouched


def test_apply_bake_of_a_file_gone_before_it_is_applied(source_addon, tmp_path):
    obj = _aurora()
    path = tmp_path / "aurora_gone.vdb"
    baking.apply_bake(obj, _params(source_addon), path, {"points": 5})  # deleted by hand meanwhile
    assert obj.aurora.cache_file == str(path) and obj.data.grids.error_message
    assert baking.cache.read_manifest(tmp_path)["bakes"]["aurora_gone.vdb"]["size"] is None


def test_load_volume_of_a_good_bake(source_addon, tmp_path):
    path = _bake(source_addon, tmp_path / "aurora_d.vdb")
    volume = bpy.data.volumes.new("v")
    assert baking.load_volume(volume, path) == path
    assert volume.filepath == str(path) and _grid_names(volume) == GRIDS
    assert sorted(os.listdir(tmp_path)) == ["aurora_d.vdb"]


def test_load_volume_after_the_volume_failed_to_read_another_file(source_addon, tmp_path):
    """A volume whose file was missing (deleted, another machine) shows a new bake under its own name."""
    volume = bpy.data.volumes.new("v")
    volume.filepath = str(tmp_path / "deleted.vdb")
    assert not volume.grids.load()
    path = _bake(source_addon, tmp_path / "aurora_e.vdb")
    assert baking.load_volume(volume, path) == path
    assert _grid_names(volume) == GRIDS and not volume.grids.error_message
    assert sorted(os.listdir(tmp_path)) == ["aurora_e.vdb"]  # no alias: the file itself loads


def test_load_volume_of_a_bake_blender_once_failed_to_read(source_addon, tmp_path):
    path = tmp_path / "aurora_f.vdb"
    _failed_read(path)
    _bake(source_addon, path)  # rebaked in place: Blender keeps its failure for this path
    volume = bpy.data.volumes.new("v")
    alias = tmp_path / "aurora_f.2.vdb"
    assert baking.load_volume(volume, path) == alias
    assert volume.filepath == str(alias) and _grid_names(volume) == GRIDS
    assert os.path.samefile(alias, path)  # a hard link: no second copy of the bytes
    assert sorted(os.listdir(tmp_path)) == ["aurora_f.2.vdb", "aurora_f.vdb"]
    # another volume showing the same bake reuses that alias
    other = bpy.data.volumes.new("w")
    assert baking.load_volume(other, path) == alias and _grid_names(other) == GRIDS
    assert sorted(os.listdir(tmp_path)) == ["aurora_f.2.vdb", "aurora_f.vdb"]


def test_load_volume_skips_an_alias_of_an_earlier_bake(source_addon, tmp_path):
    path = tmp_path / "aurora_g.vdb"
    _failed_read(path)
    _bake(source_addon, path, seed=4)
    earlier = tmp_path / "aurora_g.2.vdb"
    _bake(source_addon, earlier, seed=5)  # what the name showed before this bake
    volume = bpy.data.volumes.new("v")
    alias = tmp_path / "aurora_g.3.vdb"
    assert baking.load_volume(volume, path) == alias and os.path.samefile(alias, path)
    assert _grid_names(volume) == GRIDS
    assert not os.path.samefile(earlier, path)  # left as it was


def test_load_volume_tells_an_earlier_bake_of_the_same_size_and_time_by_its_bytes(source_addon, tmp_path):
    path = tmp_path / "aurora_m.vdb"
    _failed_read(path)
    _bake(source_addon, path)
    earlier = tmp_path / "aurora_m.2.vdb"
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF  # another bake's last byte: same size
    earlier.write_bytes(bytes(data))
    stat = path.stat()
    os.utime(earlier, ns=(stat.st_atime_ns, stat.st_mtime_ns))  # and the same time
    assert baking.load_volume(bpy.data.volumes.new("v"), path) == tmp_path / "aurora_m.3.vdb"
    assert earlier.read_bytes() == bytes(data)


def test_load_volume_gives_up_after_the_ninety_ninth_name(source_addon, tmp_path):
    path = tmp_path / "aurora_n.vdb"
    _failed_read(path)
    _bake(source_addon, path)
    for index in range(2, 100):  # every alias name taken by other files
        (tmp_path / f"aurora_n.{index}.vdb").write_bytes(b"another bake")
    volume = bpy.data.volumes.new("v")
    assert baking.load_volume(volume, path) == path
    assert volume.filepath == str(path) and volume.grids.error_message  # the failure shows
    assert not (tmp_path / "aurora_n.100.vdb").exists() and len(os.listdir(tmp_path)) == 99


def test_load_volume_copies_where_the_folder_has_no_hard_links(source_addon, tmp_path, monkeypatch):
    path = tmp_path / "aurora_h.vdb"
    _failed_read(path)
    _bake(source_addon, path)

    def no_links(src, dst, *args, **kwargs):
        raise OSError(f"hard links not supported: {src} -> {dst}")

    monkeypatch.setattr(os, "link", no_links)  # as on FAT or some network shares
    alias = tmp_path / "aurora_h.2.vdb"
    assert baking.load_volume(bpy.data.volumes.new("v"), path) == alias
    assert not os.path.samefile(alias, path) and alias.read_bytes() == path.read_bytes()
    # a copy with the same bytes is reused, never copied again
    other = bpy.data.volumes.new("w")
    assert baking.load_volume(other, path) == alias and _grid_names(other) == GRIDS
    assert sorted(os.listdir(tmp_path)) == ["aurora_h.2.vdb", "aurora_h.vdb"]


def test_load_volume_of_a_broken_file_shows_its_error(source_addon, tmp_path):
    path = tmp_path / "aurora_i.vdb"
    data = _bake(source_addon, path).read_bytes()
    path.write_bytes(data[: len(data) // 2])
    volume = bpy.data.volumes.new("v")
    assert baking.load_volume(volume, path) == path
    assert volume.filepath == str(path) and volume.grids.error_message
    assert sorted(os.listdir(tmp_path)) == ["aurora_i.vdb"]  # nothing to alias


def test_cached_bake_is_valid(source_addon, tmp_path):
    cache = baking.cache
    params = _params(source_addon)
    path = _bake(source_addon, tmp_path / "aurora_j.vdb")
    assert baking.cached_bake_is_valid(params, path)  # no size recorded: the file's own table decides
    cache.record_use(path, None, size=path.stat().st_size)
    assert baking.cached_bake_is_valid(params, path)
    assert not baking.cached_bake_is_valid(_params(source_addon, seed=4), path)  # other parameters
    cache.record_use(path, None, size=path.stat().st_size + 1)
    assert not baking.cached_bake_is_valid(params, path)  # not the file that was written
    cache.record_use(path, None, size=path.stat().st_size)
    data = path.read_bytes()
    path.write_bytes(data[:-64])
    cache.record_use(path, None, size=None)  # (no size recorded: keeps the one recorded before)
    assert not baking.cached_bake_is_valid(params, path)
    json_path = tmp_path / cache.MANIFEST_NAME
    json_path.write_text(json.dumps({"version": 1, "bakes": {}}))
    assert not baking.cached_bake_is_valid(params, path)  # truncated, whatever the manifest says
    path.unlink()
    assert not baking.cached_bake_is_valid(params, path)


def test_job_for_bakes_once_then_reuses(source_addon, tmp_path):
    _save(tmp_path / "a.blend")
    params = _params(source_addon, seed=8)
    path, job = baking.job_for(params)
    assert path == baking.cache.cache_file(params) and path.parent == tmp_path / "aurora_cache"
    assert isinstance(job, baking.BakeJob) and job.params is params and job.path == path
    seen = []
    job.on_progress = lambda fraction, message: seen.append(fraction)
    job.run()
    assert job.error is None and not job.cancelled and job.stats["points"] > 0
    assert job.progress == 1.0 and seen[-1] == 1.0  # the bake's progress reached the job
    meta = _physics(source_addon, "vdb").validate_bake(path, parameter_hash=params.parameter_hash())
    assert sorted(meta) == GRIDS
    baking.apply_bake(_aurora(), params, path, job.stats, job.seconds)
    assert baking.job_for(params) == (path, None)  # baked and recorded: reused


def test_a_bake_job_cancelled_before_it_runs_leaves_the_previous_file(source_addon, tmp_path):
    params = _params(source_addon)
    path = tmp_path / "aurora_k.vdb"
    path.write_bytes(b"previous")
    job = baking.BakeJob(params, path)
    job.cancel()
    job.run()
    assert job.done and job.cancelled and job.error is None and job.stats is None
    assert path.read_bytes() == b"previous"


def test_a_bake_job_reports_invalid_parameters(source_addon, tmp_path):
    job = baking.BakeJob(_params(source_addon), tmp_path / "no folder" / "aurora_l.vdb")
    job.run()
    assert job.done and not job.cancelled and "does not exist" in job.error


def test_keep_fallback_sets_voxel_pixels_to_the_voxel_baked(source_addon):
    camera = _physics(source_addon, "camera")
    properties = load("properties")
    scene = bpy.context.scene
    obj = _aurora("Fallback", json.dumps({"preset": "folded_curtain"}))
    params = _params(source_addon)
    before = obj.aurora.voxel_pixels
    saved = scene.camera
    try:
        scene.camera = None  # no camera: nothing to derive it from, nothing changes
        assert baking.keep_fallback(obj, params) == "no camera to derive Voxel Pixels from"
        assert obj.aurora.voxel_pixels == before
        cam = bpy.data.objects.new("FallbackCamera", bpy.data.cameras.new("FallbackCamera"))
        scene.collection.objects.link(cam)
        cam.location = (3.0e3, -2.0e3, 2.0)
        scene.camera = cam
        bpy.context.view_layer.update()
        position, angle = properties.camera_pixel(scene)
        # the bake fell back two quarter-octave rungs from the camera's voxel
        baked_m = camera.coarser_voxel(camera.voxel_size_for_camera(params, position, angle, before), 2)
        params = _physics(source_addon, "params").with_overrides(params, {"grid.voxel_size_m": baked_m})
        expected = camera.pixels_per_voxel_for(params, position, angle, baked_m)
        message = baking.keep_fallback(obj, params)
        assert obj.aurora.voxel_pixels == pytest.approx(expected, rel=1e-6) and expected != pytest.approx(before)
        # the value set gives the voxel baked again
        assert camera.voxel_size_for_camera(params, position, angle, obj.aurora.voxel_pixels) == baked_m
        assert message == f"Voxel Pixels set to {obj.aurora.voxel_pixels:.2f}"
        # The highest rung Voxel Pixels' maximum gives: its middle lies past the maximum, so the
        # maximum is set, which gives that rung (Blender would clamp a larger value to it anyway).
        top = properties.VOXEL_PIXELS_RANGE[1]
        coarsest = camera.voxel_size_for_camera(params, position, angle, top)
        params = _physics(source_addon, "params").with_overrides(params, {"grid.voxel_size_m": coarsest})
        assert camera.pixels_per_voxel_for(params, position, angle, coarsest) > top
        assert baking.keep_fallback(obj, params) == f"Voxel Pixels set to {top:.2f}"
        assert obj.aurora.voxel_pixels == top
        # A rung past it (the camera changed during the bake): no Voxel Pixels gives it; nothing changes.
        beyond = camera.coarser_voxel(coarsest, 1)
        params = _physics(source_addon, "params").with_overrides(params, {"grid.voxel_size_m": beyond})
        obj.aurora.voxel_pixels = before
        message = baking.keep_fallback(obj, params)
        assert message == f"Voxel Pixels cannot give the {beyond:.0f} m voxels baked: kept at {before:.2f}"
        assert obj.aurora.voxel_pixels == before
    finally:
        scene.camera = saved


def test_a_bake_job_fitting_memory_falls_back_to_coarser_voxels_and_records_that_bake(
    source_addon, tmp_path, monkeypatch
):
    _save(tmp_path / "fit.blend")
    bake = _physics(source_addon, "bake")
    params = _physics(source_addon, "params").with_overrides(
        _params(source_addon, seed=9), {"grid.voxel_size_m": 2000.0}
    )
    plain_path, plain = baking.job_for(params)
    assert plain.fit_memory is False  # the default: the preset's own voxels, no fallback
    monkeypatch.setattr(bake, "FIT_MEMORY_LIMIT_MB", 0.5)  # 2 km grids of this arc pass it, coarser ones fit
    path, job = baking.job_for(params, fit_memory=True)
    assert job.fit_memory is True and path == plain_path
    seen = []
    job.on_progress = lambda fraction, message: seen.append(fraction)
    job.run()
    assert job.error is None and not job.cancelled and seen[-1] == 1.0
    baked = job.params.grid.voxel_size_m
    assert baked > 2000.0 and job.params.grid.voxel_size_m != params.grid.voxel_size_m
    # the bake that fits is the job's result: its own cache file, in the same folder, of its parameters
    assert job.path == baking.cache.cache_file(job.params) != path and job.path.parent == path.parent
    assert job.stats["path"] == str(job.path) and not path.exists()
    meta = _physics(source_addon, "vdb").validate_bake(job.path, parameter_hash=job.params.parameter_hash())
    assert sorted(meta) == GRIDS


def test_a_bake_job_made_directly_fits_memory_only_when_asked_and_keeps_its_folder(source_addon, tmp_path, monkeypatch):
    bake = _physics(source_addon, "bake")
    params = _physics(source_addon, "params").with_overrides(
        _params(source_addon, seed=10), {"grid.voxel_size_m": 2000.0}
    )
    monkeypatch.setattr(bake, "FIT_MEMORY_LIMIT_MB", 0.5)  # as above: 2 km grids of this arc pass it
    direct = baking.BakeJob(params, tmp_path / "direct.vdb")
    direct.run()  # not asked to fit: bakes the voxels given (the grids' own limit is far larger)
    assert direct.error is None and direct.params is params and direct.path == tmp_path / "direct.vdb"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    fitting = baking.BakeJob(params, elsewhere / "asked.vdb", fit_memory=True)
    fitting.run()  # the bake that fits goes next to the path asked for, not into the default cache
    assert fitting.error is None and fitting.params.grid.voxel_size_m > 2000.0
    assert fitting.path == baking.cache.cache_file(fitting.params, elsewhere) and fitting.path.exists()
    cancelled = baking.BakeJob(params, elsewhere / "cancelled.vdb", fit_memory=True)
    cancelled.cancel()
    cancelled.run()  # the fitting bake honours a cancel too
    assert cancelled.cancelled and cancelled.stats is None and cancelled.params is params
    assert sorted(p.name for p in elsewhere.iterdir()) == [fitting.path.name]


def test_a_fitting_bake_job_steps_at_most_max_rungs_and_says_where_voxel_pixels_ends(
    source_addon, tmp_path, monkeypatch
):
    bake, camera = _physics(source_addon, "bake"), _physics(source_addon, "camera")
    params = _physics(source_addon, "params").with_overrides(
        _params(source_addon, seed=11), {"grid.voxel_size_m": 2000.0}
    )
    monkeypatch.setattr(bake, "FIT_MEMORY_LIMIT_MB", 0.5)  # as above: 2 km grids of this arc pass it
    free = baking.BakeJob(params, tmp_path / "free.vdb", fit_memory=True)
    assert free.max_rungs is None  # the default: physics.bake's own ladder
    free.run()
    needed = camera.rungs_between(2000.0, free.params.grid.voxel_size_m)
    assert free.error is None and 0 < needed < bake.FALLBACK_RUNGS
    # As many rungs as it needs: the same bake.
    path, job = baking.job_for(params, fit_memory=True, max_rungs=needed)
    assert job.max_rungs == needed and job.fit_memory is True
    job.run()
    assert job.error is None and job.params == free.params and job.path == baking.cache.cache_file(job.params)
    # One fewer (Voxel Pixels at its maximum gives no coarser voxel): refused, and the message says why.
    short = baking.BakeJob(params, tmp_path / "short.vdb", fit_memory=True, max_rungs=needed - 1)
    short.run()
    assert short.stats is None and short.params is params and not short.cancelled
    assert f"{needed - 1} coarser rung(s)" in short.error and "memory limit of 0.5 MB" in short.error
    assert short.error.endswith(
        "; Voxel Pixels at its maximum gives no coarser voxels: render a smaller frame, "
        "or turn Voxel Size from Camera off and set a larger Voxel Size"
    )
    # The whole ladder refused says only physics.bake's message (no word of Voxel Pixels).
    monkeypatch.setattr(bake, "FIT_MEMORY_LIMIT_MB", 1e-3)
    everything = baking.BakeJob(params, tmp_path / "all.vdb", fit_memory=True, max_rungs=bake.FALLBACK_RUNGS)
    everything.run()
    assert "memory limit" in everything.error and "Voxel Pixels at its maximum" not in everything.error
