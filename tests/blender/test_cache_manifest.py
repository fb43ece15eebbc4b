# SPDX-License-Identifier: GPL-3.0-or-later
"""The cache folder's bookkeeping (``aurora_addon/cache.py``) case by case, on the real ``bpy``.

``test_cache_trust.py`` drives the same code through the installed extension and real bakes;
these tests call its functions directly on small files, one rule at a time, so that a wrong
comparison or a dropped record fails a named check. The module is loaded from this checkout's
source (:mod:`addon_source`), so ``make mutate`` can mutate it.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import bpy
from addon_source import REPO, load

cache = load("cache")
DAY = 86400.0


def _manifest(folder: Path, bakes: dict) -> None:
    (folder / cache.MANIFEST_NAME).write_text(json.dumps({"version": 1, "bakes": bakes}))


def _bake(folder: Path, name: str, size: int = 8) -> Path:
    path = folder / name
    path.write_bytes(b"\0" * size)
    return path


def test_user_ids():
    folder = Path("/projects/show/aurora_cache")
    assert cache.user_id(folder, None) == cache.SESSION and cache.user_id(folder, "") == cache.SESSION
    assert cache.SESSION.startswith("unsaved:") and len(cache.SESSION) == len("unsaved:") + 16
    # inside the project folder (the one holding aurora_cache): relative, so moving it keeps them
    assert cache.user_id(folder, "/projects/show/shots/a.blend") == "shots/a.blend"
    assert cache.user_id(folder, Path("/projects/show/b.blend")) == "b.blend"
    assert cache.user_id(folder, "/elsewhere/c.blend") == str(Path("/elsewhere/c.blend"))


def test_read_manifest_keeps_what_is_well_formed(tmp_path):
    empty = {"version": 1, "bakes": {}}
    assert cache.read_manifest(tmp_path) == empty  # absent
    for text in ("{not json", "[]", '{"bakes": []}', '{"bakes": 3}', "\xff"):
        (tmp_path / cache.MANIFEST_NAME).write_text(text, encoding="latin-1")
        assert cache.read_manifest(tmp_path) == empty, text
    _manifest(
        tmp_path,
        {
            "aurora_a.vdb": {"size": 120, "users": {"a.blend": 5, "unsaved:x": 7.5, "bad": "yesterday"}},
            "aurora_b.vdb": {"size": True, "users": ["a.blend"]},
            "aurora_c.vdb": "not an entry",
            "aurora_d.vdb": {"size": "12"},
        },
    )
    assert cache.read_manifest(tmp_path) == {
        "version": 1,
        "bakes": {
            "aurora_a.vdb": {"size": 120, "users": {"a.blend": 5.0, "unsaved:x": 7.5}},
            "aurora_b.vdb": {"size": None, "users": {}},
            "aurora_d.vdb": {"size": None, "users": {}},
        },
    }


def test_an_oversized_manifest_records_nothing(tmp_path):
    record = json.dumps({"bakes": {"aurora_a.vdb": {"size": 1, "users": {}}}})
    path = tmp_path / cache.MANIFEST_NAME
    path.write_text(record + " " * (cache.MAX_MANIFEST_BYTES - len(record)))  # exactly the limit: read
    assert list(cache.read_manifest(tmp_path)["bakes"]) == ["aurora_a.vdb"]
    path.write_text(record + " " * (cache.MAX_MANIFEST_BYTES + 1 - len(record)))  # one byte more: not
    assert cache.read_manifest(tmp_path)["bakes"] == {}


def test_record_use_and_recorded_size(tmp_path):
    bake = _bake(tmp_path, "aurora_a.vdb")
    assert cache.recorded_size(bake) is None
    before = time.time()
    cache.record_use(bake, None, size=8)
    cache.record_use(bake, str(tmp_path.parent / "shot.blend"))  # no size: the recorded one stays
    entry = cache.read_manifest(tmp_path)["bakes"]["aurora_a.vdb"]
    assert entry["size"] == 8 and cache.recorded_size(bake) == 8
    assert set(entry["users"]) == {cache.SESSION, "shot.blend"}
    assert all(before <= t <= time.time() for t in entry["users"].values())
    # the file on disk is the documented format, and no temporary file is left beside it
    assert json.loads((tmp_path / cache.MANIFEST_NAME).read_text())["bakes"]["aurora_a.vdb"]["size"] == 8
    cache.record_use(_bake(tmp_path, "aurora_b.vdb"), None)  # used, size unknown
    on_disk = json.loads((tmp_path / cache.MANIFEST_NAME).read_text())
    assert on_disk["version"] == 1 and set(on_disk["bakes"]["aurora_b.vdb"]) == {"size", "users"}
    assert on_disk["bakes"]["aurora_b.vdb"]["size"] is None
    (tmp_path / "aurora_b.vdb").unlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["aurora_a.vdb", cache.MANIFEST_NAME]


def test_a_manifest_that_cannot_be_written_fails_nothing(tmp_path):
    missing = tmp_path / "gone"
    cache._write_manifest(missing, {"version": 1, "bakes": {}})  # no folder: nothing raised
    assert not missing.exists()
    (tmp_path / cache.MANIFEST_NAME).mkdir()  # a folder where the manifest goes: replace fails
    cache._write_manifest(tmp_path, {"version": 1, "bakes": {}})
    assert [p.name for p in tmp_path.iterdir()] == [cache.MANIFEST_NAME]  # its temporary file removed


def test_which_claims_have_lapsed(tmp_path):
    folder = tmp_path / "aurora_cache"
    folder.mkdir()
    (tmp_path / "here.blend").write_bytes(b"")
    now = 1.0e9
    lapsed = cache._claim_lapsed
    assert lapsed(folder, "me.blend", "me.blend", now, now)  # the open file, which no longer uses it
    assert not lapsed(folder, "here.blend", "me.blend", now, now)  # another file that exists
    assert lapsed(folder, "gone.blend", "me.blend", now, now)  # a file that is gone
    assert not lapsed(folder, str(tmp_path / "here.blend"), "me.blend", now, now)  # absolute path
    assert lapsed(folder, str(tmp_path / "gone.blend"), "me.blend", now, now)
    days = cache.UNSAVED_RECORD_DAYS
    assert not lapsed(folder, "unsaved:1", "me.blend", now, now - days * DAY)  # silent 30 days: kept
    assert lapsed(folder, "unsaved:1", "me.blend", now, now - days * DAY - 1.0)  # a second more: lapsed
    assert days == 30.0


def test_unused_bakes_only_what_provably_belongs_to_nothing(tmp_path):
    folder = tmp_path / "aurora_cache"
    folder.mkdir()
    (tmp_path / "other.blend").write_bytes(b"")
    old = time.time() - 40 * DAY
    names = ["aurora_mine.vdb", "aurora_other.vdb", "aurora_unknown.vdb", "aurora_shown.vdb", "aurora_old.vdb"]
    paths = {n: _bake(folder, n) for n in names}
    _bake(folder, "user_volume.vdb")  # not a bake of this add-on: never listed
    _manifest(
        folder,
        {
            "aurora_mine.vdb": {"size": 8, "users": {cache.SESSION: time.time()}},
            "aurora_other.vdb": {"size": 8, "users": {"other.blend": time.time(), cache.SESSION: time.time()}},
            "aurora_shown.vdb": {"size": 8, "users": {cache.SESSION: time.time()}},
            "aurora_old.vdb": {"size": 8, "users": {"unsaved:abandoned": old, "gone.blend": old}},
        },
    )
    volume = bpy.data.volumes.new("shown")
    volume.filepath = str(paths["aurora_shown.vdb"])
    removable, kept = cache.unused_bakes(folder)
    assert removable == [paths["aurora_mine.vdb"], paths["aurora_old.vdb"]]  # sorted by name
    assert kept == [paths["aurora_other.vdb"], paths["aurora_shown.vdb"], paths["aurora_unknown.vdb"]]
    # A file already gone is skipped, the rest still removed; an unrecorded one is removed too.
    extra = _bake(folder, "aurora_unrecorded.vdb", size=5)
    freed = cache.remove_bakes([removable[0], folder / "aurora_never_there.vdb", removable[1], extra])
    assert freed == 21 and not any(p.exists() for p in [*removable, extra])
    assert set(cache.read_manifest(folder)["bakes"]) == {"aurora_other.vdb", "aurora_shown.vdb"}


def test_saving_claims_the_bakes_the_file_uses(tmp_path):
    # Saved first, while nothing exists: an installed extension's own save handler (other tests
    # install it) then has nothing to do, and what follows is this module's work alone.
    blend = tmp_path / "show.blend"
    assert bpy.ops.wm.save_as_mainfile(filepath=str(blend)) == {"FINISHED"}
    folder = tmp_path / "aurora_cache"
    folder.mkdir()
    (tmp_path / "other.blend").write_bytes(b"")
    assert cache.cache_dir() == folder
    kept, dropped, new = (_bake(folder, n) for n in ("aurora_kept.vdb", "aurora_dropped.vdb", "aurora_new.vdb"))
    plain = _bake(tmp_path, "aurora_plain.vdb")  # a user's volume outside any aurora_cache: no manifest
    _manifest(
        folder,
        {
            "aurora_kept.vdb": {"size": 8, "users": {cache.SESSION: 1.0}},
            "aurora_dropped.vdb": {"size": 8, "users": {"show.blend": 1.0, "other.blend": 1.0}},
            "aurora_both.vdb": {"size": 8, "users": {cache.SESSION: 1.0, "show.blend": 1.0}},
        },
    )
    both = _bake(folder, "aurora_both.vdb")
    for path in (kept, new, plain, both):
        bpy.data.volumes.new(path.stem).filepath = str(path)
    cache.sync_saved_file()
    bakes = cache.read_manifest(folder)["bakes"]
    assert set(bakes["aurora_kept.vdb"]["users"]) == {"show.blend"}  # the session's claim replaced
    assert set(bakes["aurora_dropped.vdb"]["users"]) == {"other.blend"}  # no longer used by show.blend
    assert bakes["aurora_new.vdb"]["size"] is None and set(bakes["aurora_new.vdb"]["users"]) == {"show.blend"}
    assert abs(bakes["aurora_new.vdb"]["users"]["show.blend"] - time.time()) < 60
    assert set(bakes["aurora_both.vdb"]["users"]) == {"show.blend"}  # claimed by path already: session dropped
    on_disk = json.loads((folder / cache.MANIFEST_NAME).read_text())["bakes"]["aurora_new.vdb"]
    assert set(on_disk) == {"size", "users"} and on_disk["size"] is None
    assert not (tmp_path / cache.MANIFEST_NAME).exists()
    # Saving again with nothing changed writes nothing.
    manifest = folder / cache.MANIFEST_NAME
    os.utime(manifest, (1.0e9, 1.0e9))
    cache.sync_saved_file()
    assert manifest.stat().st_mtime == 1.0e9
    # Clear Unused Bakes from this saved file: its own folder by default; the bake only it
    # claimed and no longer shows goes, the one another file claims stays.
    bpy.data.volumes.remove(bpy.data.volumes["aurora_both"])
    assert cache.unused_bakes() == cache.unused_bakes(folder)
    removable, _ = cache.unused_bakes()
    assert removable == [both]
    # A file that stops using a bake it claimed drops the claim.
    bpy.data.volumes.remove(bpy.data.volumes["aurora_kept"])
    cache.sync_saved_file()
    assert cache.read_manifest(folder)["bakes"]["aurora_kept.vdb"]["users"] == {}


def test_the_cache_file_names_the_parameters_and_the_physics(tmp_path):
    from physics.params import load_preset, with_overrides

    assert bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "f.blend")) == {"FINISHED"}
    a = load_preset("rays")
    b = with_overrides(a, {"seed": a.seed + 1})
    path = cache.cache_file(a)
    assert path.parent == tmp_path / "aurora_cache" and path.parent.is_dir()
    assert path.name.startswith("aurora_") and path.suffix == ".vdb" and len(path.stem) == len("aurora_") + 16
    assert cache.cache_file(load_preset("rays")) == path and cache.cache_file(b) != path
    # a folder given (a worker thread's, which must not read bpy): the same name in that folder
    assert cache.cache_file(a, tmp_path / "elsewhere") == tmp_path / "elsewhere" / path.name
    fingerprint = cache.physics_fingerprint()
    assert len(fingerprint) == 64 and int(fingerprint, 16) >= 0


def test_an_unsaved_file_bakes_into_the_extensions_user_folder():
    folder = cache.cache_dir()
    assert folder.name == cache.CACHE_FOLDER and folder.is_dir()
    # under Blender's user resources (a temporary folder in these tests), in this package's own
    # extension folder, never inside the add-on's source
    assert folder.is_relative_to(os.environ["BLENDER_USER_RESOURCES"])
    assert folder.parent.name == "aurora_borealis_checkout" and not folder.is_relative_to(REPO)


def test_sequence_bakes_are_one_bake_each(tmp_path):
    folder = tmp_path / "aurora_cache"
    seq = folder / "aurora_1234abcd_sequence"
    seq.mkdir(parents=True)
    frames = [_bake(seq, f"aurora_{n:04d}.vdb", size=10) for n in (2, 1, 10)]
    mine = _bake(seq, "notes.txt", size=3)  # the user's file in the folder
    _bake(seq, "aurora_12.vdb", size=7)  # not a frame name (fewer than 4 digits)
    assert cache.sequence_key(seq) == "aurora_1234abcd_sequence/"
    assert cache.is_sequence_folder(seq)
    assert not cache.is_sequence_folder(folder / "aurora_x")  # not a sequence's name
    assert not cache.is_sequence_folder(tmp_path / "other" / "aurora_1234abcd_sequence")  # not in a cache folder
    assert cache.sequence_frames(seq) == sorted(frames) and cache.sequence_frames(tmp_path / "gone") == []
    assert cache.bake_size(seq) == 30 and cache.bake_size(frames[0]) == 10 and cache.bake_size(tmp_path / "gone") == 0
    cache.record_sequence_use(seq, str(tmp_path / "show.blend"))  # named relative to the project folder
    on_disk = json.loads((folder / cache.MANIFEST_NAME).read_text())["bakes"]["aurora_1234abcd_sequence/"]
    assert on_disk["size"] is None and set(on_disk) == {"size", "users"} and set(on_disk["users"]) == {"show.blend"}
    cache.record_sequence_use(seq, None)
    entry = cache.read_manifest(folder)["bakes"]["aurora_1234abcd_sequence/"]
    assert entry["size"] is None and set(entry["users"]) == {"show.blend", cache.SESSION}
    del entry["users"]["show.blend"]  # no show.blend exists here: its claim would lapse anyway
    cache._write_manifest(folder, {"version": 1, "bakes": {"aurora_1234abcd_sequence/": entry}})
    _bake(folder, "aurora_x_sequence")  # a file with a sequence's name: not a sequence, never listed
    # Shown by a volume (any of its frames): kept, and listed by its folder.
    volume = bpy.data.volumes.new("seq")
    volume.filepath = str(frames[0])
    assert cache.unused_bakes(folder) == ([], [seq])
    bpy.data.volumes.remove(volume)  # this unsaved session no longer shows it: it goes
    assert cache.unused_bakes(folder) == ([seq], [])
    plain = folder / "aurora_plain_dir"
    plain.mkdir()  # a folder that is not a sequence bake's: never removed
    before, after = _bake(folder, "aurora_before.vdb", size=4), _bake(folder, "aurora_after.vdb", size=2)
    # files and sequences in one call, in any order: each removed, their bytes summed
    assert cache.remove_bakes([before, plain, seq, after]) == 36
    assert not before.exists() and not after.exists()
    assert not any(f.exists() for f in frames) and mine.exists() and plain.is_dir()  # the user's file stays
    assert "aurora_1234abcd_sequence/" not in cache.read_manifest(folder)["bakes"]
    mine.unlink()
    (seq / "aurora_12.vdb").unlink()
    _bake(seq, "aurora_0001.vdb")
    assert cache.remove_bakes([seq]) == 8 and not seq.exists()  # emptied: the folder goes too


def test_saving_claims_a_sequence_by_its_folder(tmp_path):
    assert bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "show.blend")) == {"FINISHED"}
    folder = tmp_path / "aurora_cache"
    seq = folder / "aurora_feed_sequence"
    seq.mkdir(parents=True)
    frame = _bake(seq, "aurora_0001.vdb")
    bpy.data.volumes.new("seq").filepath = str(frame)
    cache.sync_saved_file()
    bakes = cache.read_manifest(folder)["bakes"]
    assert list(bakes) == ["aurora_feed_sequence/"] and set(bakes["aurora_feed_sequence/"]["users"]) == {"show.blend"}
    assert not (seq / cache.MANIFEST_NAME).exists()  # a frame folder gets no manifest


def test_saving_replaces_the_sessions_claim_where_the_file_already_claims_the_bake(tmp_path):
    # The one change a save makes here: a bake claimed by the unsaved session and by this file
    # (saved from that session) keeps the file's claim only, on disk.
    assert bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "show.blend")) == {"FINISHED"}
    folder = tmp_path / "aurora_cache"
    folder.mkdir()
    bake = _bake(folder, "aurora_both.vdb")
    _manifest(folder, {"aurora_both.vdb": {"size": 8, "users": {cache.SESSION: 1.0, "show.blend": 1.0}}})
    bpy.data.volumes.new("both").filepath = str(bake)
    cache.sync_saved_file()
    assert set(json.loads((folder / cache.MANIFEST_NAME).read_text())["bakes"]["aurora_both.vdb"]["users"]) == {
        "show.blend"
    }


def test_environment_images_are_bakes_of_their_own_folder(tmp_path):
    """The environment images (``aurora_cache/environment/``) follow the bakes' rule from their
    folder's own manifest, naming a .blend as the cache folder's does (relative to the project
    folder, so moving the project keeps the claims): used by the open file (an image datablock)
    or claimed by another file, kept; claimed only by this file, which no longer uses it, removed;
    unrecorded or not an environment image's name, kept or never listed; saving claims what the
    file shows."""
    blend = tmp_path / "show.blend"
    assert bpy.ops.wm.save_as_mainfile(filepath=str(blend)) == {"FINISHED"}
    (tmp_path / "other.blend").write_bytes(b"")
    folder = tmp_path / "aurora_cache"
    images = folder / cache.ENVIRONMENT_FOLDER
    images.mkdir(parents=True)
    names = ["show_aurora_light_a_256.exr", "show_aurora_light_b_256.exr", "x_aurora_light_c_256-2.exr"]
    shown, dropped, other = (_bake(images, n) for n in names)
    unknown = _bake(images, "show_aurora_light_d_256.exr")
    user = _bake(images, "my_sky.exr")  # the user's own file: never listed
    assert cache.is_environment_image(shown) and not cache.is_environment_image(user)
    assert not cache.is_environment_image(_bake(tmp_path, "show_aurora_light_e_256.exr")), "not in a cache"
    assert cache.user_id(images, str(blend)) == "show.blend" == cache.user_id(folder, str(blend))
    # Only a cache folder's own environment folder names a .blend from the project folder above it.
    plain = tmp_path / "renders" / cache.ENVIRONMENT_FOLDER
    assert cache.user_id(plain, str(tmp_path / "renders" / "a.blend")) == "a.blend"
    assert cache.user_id(folder / "x_sequence", str(folder / "b.blend")) == "b.blend"
    _manifest(
        images,
        {
            shown.name: {"size": 8, "users": {"show.blend": 1.0}},
            dropped.name: {"size": 8, "users": {"show.blend": 1.0}},
            other.name: {"size": 8, "users": {"other.blend": 1.0, "show.blend": 1.0}},
        },
    )
    image = bpy.data.images.new("env", 4, 4)
    image.source = "FILE"
    image.filepath = str(shown)
    removable, kept = cache.unused_bakes(folder)
    assert removable == [dropped]
    assert kept == [shown, unknown, other]
    (tmp_path / "other.blend").unlink()
    assert cache.unused_bakes(folder)[0] == [dropped, other], "the other file gone: its claim lapsed"
    assert cache.remove_bakes([dropped]) == 8 and not dropped.exists() and user.exists()
    assert set(cache.read_manifest(images)["bakes"]) == {shown.name, other.name}
    cache.sync_saved_file()
    bakes = cache.read_manifest(images)["bakes"]
    assert bakes[shown.name]["users"].keys() == {"show.blend"} and bakes[other.name]["users"].keys() == {"other.blend"}
    assert unknown.name not in bakes, "only what the file shows is claimed"
    cache.record_use(unknown, str(blend), size=8)
    assert cache.read_manifest(images)["bakes"][unknown.name] == {
        "size": 8,
        "users": {"show.blend": cache.read_manifest(images)["bakes"][unknown.name]["users"]["show.blend"]},
    }
    bpy.data.images.remove(image)
