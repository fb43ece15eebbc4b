# SPDX-License-Identifier: GPL-3.0-or-later
"""The bake cache checks what it trusts (truncated or grid-less files are rebaked, the volume shows the
new bake even under an unchanged path) and Clear Unused Bakes deletes only what provably belongs to
nothing: two .blend files share a cache folder, a file saved from an unsaved session keeps its bakes."""

from __future__ import annotations

import importlib
from pathlib import Path

import bpy
import numpy as np


def module(addon, name):
    return importlib.import_module(f"{addon.__name__}.{name}")


def add(seed=None, preset="rays"):
    assert bpy.ops.aurora.add(preset=preset, quality="PREVIEW") == {"FINISHED"}
    obj = bpy.context.active_object
    if seed is not None:
        obj.aurora.seed = seed
        assert bpy.ops.aurora.bake_all(quality="PREVIEW") == {"FINISHED"}
    return obj


def bake_file(obj) -> Path:
    return Path(bpy.path.abspath(obj.data.filepath)).resolve()


def shows_three_grids(obj) -> bool:
    obj.data.grids.load()
    return not obj.data.grids.error_message and len(obj.data.grids) == 3


def test_a_truncated_cache_file_is_baked_again(addon):
    path = bake_file(add())
    data = path.read_bytes()
    path.write_bytes(data[:-64])  # the last grid's tail: OpenVDB's metadata read still accepts it
    module(addon, "physics.vdb").read_metadata(path)
    again = add()
    assert again.aurora.bake_status.startswith("baked"), again.aurora.bake_status
    assert path.stat().st_size == len(data) and shows_three_grids(again)  # (each write has its own UUID)


def test_a_cache_file_missing_a_grid_is_baked_again(addon):
    first = add()
    path = bake_file(first)
    ovdb = module(addon, "physics.vdb").find_openvdb()
    grids, meta = ovdb.readAll(str(path))
    ovdb.write(str(path), grids=grids[:2], metadata=meta)  # same parameter hash, one grid gone
    again = add()
    assert again.aurora.bake_status.startswith("baked"), again.aurora.bake_status
    assert shows_three_grids(again)


def test_the_volume_shows_the_rebake_of_a_file_blender_once_failed_to_read(addon):
    obj = add()
    obj.aurora.seed = 11
    params = obj.aurora.to_params("PREVIEW")
    path = module(addon, "aurora_addon.cache").cache_file(params)
    path.write_bytes(b"a bake cut short by a crash")
    obj.data.filepath = str(path)
    assert not obj.data.grids.load()  # Blender now holds this failed read of the path
    assert bpy.ops.aurora.bake_all(quality="PREVIEW") == {"FINISHED"}
    assert obj.aurora.parameter_hash == params.parameter_hash()
    assert shows_three_grids(obj), obj.data.grids.error_message


def _save(path: Path) -> None:
    assert bpy.ops.wm.save_as_mainfile(filepath=str(path)) == {"FINISHED"}


def _clear() -> None:
    assert bpy.ops.aurora.clear_cache("EXEC_DEFAULT") == {"FINISHED"}


def test_two_blend_files_sharing_a_cache_folder_keep_each_others_bakes(addon, tmp_path):
    _save(tmp_path / "a.blend")
    alpha = bake_file(add(seed=1))
    _save(tmp_path / "a.blend")
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    _save(tmp_path / "b.blend")
    obj = add(seed=2)
    beta = bake_file(obj)
    _save(tmp_path / "b.blend")
    _clear()
    assert alpha.exists() and beta.exists()  # a.blend uses alpha: b.blend must not delete it
    obj.aurora.seed = 3
    assert bpy.ops.aurora.bake_all(quality="PREVIEW") == {"FINISHED"}
    gamma = bake_file(obj)
    _save(tmp_path / "b.blend")  # b.blend no longer uses beta
    _clear()
    assert alpha.exists() and not beta.exists() and gamma.exists()
    (tmp_path / "a.blend").unlink()  # nothing uses alpha any more
    (tmp_path / "a.blend1").unlink(missing_ok=True)
    _clear()
    assert not alpha.exists() and gamma.exists()


def test_a_file_saved_from_an_unsaved_session_keeps_its_bakes(addon, tmp_path):
    bake = bake_file(add(seed=4))  # unsaved: the bake goes to the extension's user folder
    assert "aurora_cache" in bake.parts and not bake.is_relative_to(tmp_path)
    _save(tmp_path / "saved.blend")
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    _clear()  # a new unsaved file: the user folder's bake belongs to saved.blend
    assert bake.exists()
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "saved.blend"))
    assert shows_three_grids([o for o in bpy.data.objects if o.type == "VOLUME"][0])


def test_unknown_bakes_are_kept_and_an_abandoned_unsaved_bake_goes(addon):
    cache = module(addon, "aurora_addon.cache")
    obj = add(seed=5)
    in_use = bake_file(obj)
    unknown = in_use.with_name("aurora_0000000000000000.vdb")  # copied in by hand: no record
    unknown.write_bytes(in_use.read_bytes())
    obj.aurora.seed = 6  # this unsaved session moves on: the seed-5 bake is its own and unused
    assert bpy.ops.aurora.bake_all(quality="PREVIEW") == {"FINISHED"}
    removable, kept = cache.unused_bakes()
    assert removable == [in_use] and unknown in kept and bake_file(obj) in kept
    _clear()
    assert not in_use.exists() and unknown.exists() and bake_file(obj).exists()
    unknown.unlink()


def test_clear_cache_removes_left_over_temporary_files(addon):
    import os
    import time

    vdb = module(addon, "physics.vdb")
    folder = bake_file(add()).parent
    dead = folder / f"{vdb.TEMP_PREFIX}killed.vdb"
    dead.write_bytes(np.zeros(16, np.uint8).tobytes())
    old = time.time() - vdb.STALE_TEMP_S - 1
    os.utime(dead, (old, old))
    _clear()
    assert not dead.exists()


def test_clear_cache_removes_an_unused_sequence_bake_and_never_a_users_file(addon, tmp_path):
    cache = module(addon, "aurora_addon.cache")
    _save(tmp_path / "seq.blend")
    obj = add()
    obj.aurora.voxel_size_m, obj.aurora.curl_speed_kms = 8000.0, 3.0  # every frame its own bake
    scene = bpy.context.scene
    scene.aurora.time_mode, scene.aurora.interval_s, scene.aurora.shutter_s = "TIME_LAPSE", 10.0, 0.0
    assert bpy.ops.aurora.bake_animation(frame_start=1, frame_end=2, workers=1) == {"FINISHED"}
    folder = Path(bpy.path.abspath(obj.aurora.sequence_folder)).resolve()
    frames = sorted(folder.glob("aurora_*.vdb"))
    assert folder.parent.name == "aurora_cache" and [p.name for p in frames] == ["aurora_0001.vdb", "aurora_0002.vdb"]
    notes = folder / "notes.txt"  # the user's own files in the folder
    notes.write_text("mine")
    theirs = folder / "aurora_final.vdb"
    theirs.write_bytes(frames[0].read_bytes())
    unknown = folder.with_name("Copied_sequence")  # a sequence folder no manifest records
    unknown.mkdir()
    (unknown / "aurora_0001.vdb").write_bytes(frames[0].read_bytes())
    _save(tmp_path / "seq.blend")
    _clear()
    assert all(p.exists() for p in frames)  # the volume plays it
    assert bpy.ops.aurora.bake(quality="PREVIEW") == {"FINISHED"}  # a still bake: the sequence is unused
    _save(tmp_path / "seq.blend")
    removable, kept = cache.unused_bakes()
    assert folder in removable and unknown in kept
    _clear()
    assert not any(p.exists() for p in frames) and notes.read_text() == "mine" and theirs.exists()
    assert (unknown / "aurora_0001.vdb").exists() and shows_three_grids(obj)
    notes.unlink(), theirs.unlink()
    # Baked again and left again, with nothing of the user's in it: the folder goes too.
    assert bpy.ops.aurora.bake_animation(frame_start=1, frame_end=2, workers=1) == {"FINISHED"}
    assert bpy.ops.aurora.bake(quality="PREVIEW") == {"FINISHED"}
    _save(tmp_path / "seq.blend")
    _clear()
    assert not folder.exists()
