# SPDX-License-Identifier: GPL-3.0-or-later
"""Where bakes go: ``//aurora_cache/`` beside a saved .blend, else the extension's user folder;
and who uses them: each cache folder's ``manifest.json``.

Never the add-on's own folder (it is replaced on upgrade and may be read-only).

Ownership (what *Clear Unused Bakes* may delete)
------------------------------------------------
Several .blend files may share one cache folder (every file of a project folder uses its
``aurora_cache``; an unsaved session bakes into the user folder and the file saved from it keeps
pointing there). So the folder's manifest records, per bake, its size when written and who uses
it: each .blend by path (relative to the project folder when inside it, so moving the folder keeps
the records), an unsaved session by a session id. A bake is recorded when it is applied to an
aurora, and on every save the file claims the bakes it uses and drops the ones it no longer uses.
A bake is deleted only when it provably belongs to nothing: recorded, not used by the open file,
and every claim lapsed (the claiming .blend is gone, or is the open file, which no longer uses it,
or an unsaved session silent for :data:`UNSAVED_RECORD_DAYS`). A bake the manifest does not know
(older versions, copied in) is kept.

A baked VDB sequence is one bake: its folder ``<object>_sequence/`` in the cache folder, recorded in
the cache folder's manifest as ``"<object>_sequence/"`` and used by a volume whose file lies in it.
Removing it deletes only the frame files the sequence bake writes (``aurora_<digits>.vdb``) and its
stale temporaries; any other file in the folder is the user's and stays (and with it the folder).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import time
import uuid
from pathlib import Path

import bpy

from .. import __package__ as base_package

CACHE_FOLDER = "aurora_cache"
"""Folder name of the bake cache, beside the .blend (``//aurora_cache``)."""

SEQUENCE_SUFFIX = "_sequence"
"""Name ending of a baked VDB sequence's folder in the cache folder (``<object>_sequence``)."""

_FRAME_FILE = re.compile(r"aurora_[0-9]{4,}\.vdb")
"""Names of the frame files a sequence bake writes (:data:`physics.timeline.SEQUENCE_STEM`)."""

ENVIRONMENT_FOLDER = "environment"
"""Sub-folder of a cache folder holding the aurora's environment images (:mod:`.environment`),
with a manifest of its own."""

ENVIRONMENT_PATTERN = "*_aurora_light_*.exr"
"""Names of the environment images (``<file>_aurora_light_<key>_<size>[-n].exr``)."""


def cache_dir() -> Path:
    """Folder for baked grids of the current file (created if missing)."""
    if bpy.data.filepath:
        folder = Path(bpy.path.abspath(f"//{CACHE_FOLDER}"))
    else:
        folder = Path(bpy.utils.extension_path_user(base_package, path=CACHE_FOLDER, create=True))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@functools.lru_cache(maxsize=1)
def physics_fingerprint() -> str:
    """SHA-256 of the physics package's code and data: a bake made by other physics is not reused."""
    root = Path(__file__).resolve().parent.parent / "physics"
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in {".py", ".csv", ".shc", ".toml"}):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def cache_file(params, folder: Path | None = None) -> Path:
    """The .vdb for a parameter set and this physics: equal settings reuse a bake, new physics re-bakes.

    ``folder``: the cache folder (:func:`cache_dir`, the default, reads bpy: a worker thread passes
    the folder its job was made with)."""
    key = hashlib.sha256(f"{params.parameter_hash()}:{physics_fingerprint()}".encode()).hexdigest()
    return (folder if folder is not None else cache_dir()) / f"aurora_{key[:16]}.vdb"


# -- who uses which bake: the folder's manifest --------------------------------------------------

MANIFEST_NAME = "manifest.json"
"""File in each cache folder recording, per bake, its size when written and the .blend files using it."""

MAX_MANIFEST_BYTES = 4 << 20
"""A manifest larger than this is not read (it is then treated as recording nothing: all is kept)."""

UNSAVED_RECORD_DAYS = 30.0
"""An unsaved session's claim on a bake lapses after this many days (the session cannot be asked
whether it is still open; a file saved from it claims its bakes by path on save)."""

SESSION = f"unsaved:{uuid.uuid4().hex[:16]}"
"""This Blender process's name in manifests while its file is unsaved."""


def user_id(folder: Path, blend: str | os.PathLike | None) -> str:
    """How a manifest in ``folder`` names a .blend: relative to the folder holding the cache folder
    when inside it (so moving a project folder keeps its records), else absolute; :data:`SESSION`
    for an unsaved file."""
    if not blend:
        return SESSION
    path = Path(os.path.abspath(blend))
    try:
        return path.relative_to(_project_folder(folder)).as_posix()
    except ValueError:
        return str(path)


def _project_folder(folder: Path) -> Path:
    """The folder holding the cache folder of a manifest's ``folder`` (absolute): its parent, or its
    grandparent for a cache folder's :data:`ENVIRONMENT_FOLDER` (so both name a .blend alike)."""
    folder = Path(os.path.abspath(folder))
    if folder.name == ENVIRONMENT_FOLDER and folder.parent.name == CACHE_FOLDER:
        return folder.parent.parent
    return folder.parent


def read_manifest(folder: Path) -> dict:
    """``{"bakes": {file name: {"size": bytes or None, "users": {user id: unix time}}}}`` of
    ``folder``; an absent, oversized or unreadable manifest records nothing (so nothing is removed)."""
    empty: dict = {"version": 1, "bakes": {}}
    path = Path(folder) / MANIFEST_NAME
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_MANIFEST_BYTES + 1)
        if len(raw) > MAX_MANIFEST_BYTES:
            return empty
        data = json.loads(raw.decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return empty
    bakes = data.get("bakes") if isinstance(data, dict) else None
    if not isinstance(bakes, dict):
        return empty
    clean = {}
    for name, entry in bakes.items():
        if not isinstance(entry, dict):
            continue
        size = entry.get("size")
        users = entry.get("users") if isinstance(entry.get("users"), dict) else {}
        clean[str(name)] = {
            "size": size if isinstance(size, int) and not isinstance(size, bool) else None,
            "users": {str(u): float(t) for u, t in users.items() if isinstance(t, (int, float))},
        }
    return {"version": 1, "bakes": clean}


def _write_manifest(folder: Path, manifest: dict) -> None:
    """Atomic replace of the folder's manifest; a failure to write it never fails a bake."""
    folder = Path(folder)
    tmp = folder / f".{MANIFEST_NAME}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        os.replace(tmp, folder / MANIFEST_NAME)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass


def record_use(path: Path, blend: str | None, size: int | None = None) -> None:
    """Record that ``blend`` (None/"" for this unsaved session) uses the bake ``path``; ``size``
    is the file's size when it was just written."""
    folder = Path(path).parent
    manifest = read_manifest(folder)
    entry = manifest["bakes"].setdefault(Path(path).name, {"size": None, "users": {}})
    if size is not None:
        entry["size"] = int(size)
    entry["users"][user_id(folder, blend)] = time.time()
    _write_manifest(folder, manifest)


def sequence_key(folder: Path) -> str:
    """Manifest name of a sequence folder: its name with a trailing ``/`` (never a file's name)."""
    return f"{Path(folder).name}/"


def record_sequence_use(folder: Path, blend: str | None) -> None:
    """Record that ``blend`` uses the baked sequence in ``folder`` (in its cache folder's manifest)."""
    folder = Path(folder)
    manifest = read_manifest(folder.parent)
    entry = manifest["bakes"].setdefault(sequence_key(folder), {"size": None, "users": {}})
    entry["users"][user_id(folder.parent, blend)] = time.time()
    _write_manifest(folder.parent, manifest)


def is_sequence_folder(path: Path) -> bool:
    """True for a folder a sequence bake makes: ``<name>_sequence`` directly in a cache folder."""
    path = Path(path)
    return path.name.endswith(SEQUENCE_SUFFIX) and path.parent.name == CACHE_FOLDER


def sequence_frames(folder: Path) -> list[Path]:
    """The frame files of a sequence folder that its bake wrote (``aurora_<digits>.vdb``), sorted."""
    try:
        return sorted(p for p in Path(folder).iterdir() if _FRAME_FILE.fullmatch(p.name) and p.is_file())
    except OSError:
        return []


def bake_size(path: Path) -> int:
    """Bytes of a bake: a file, or the frame files of a sequence folder."""
    path = Path(path)
    try:
        if path.is_dir():
            return sum(p.stat().st_size for p in sequence_frames(path))
        return path.stat().st_size
    except OSError:
        return 0


def recorded_size(path: Path) -> int | None:
    """The size recorded when ``path`` was baked, or None when the manifest does not say."""
    entry = read_manifest(Path(path).parent)["bakes"].get(Path(path).name)
    return entry["size"] if entry else None


def is_environment_image(path: Path) -> bool:
    """True for an environment image's file: :data:`ENVIRONMENT_PATTERN` in a cache folder's
    :data:`ENVIRONMENT_FOLDER`."""
    path = Path(path)
    return (
        path.match(ENVIRONMENT_PATTERN)
        and path.parent.name == ENVIRONMENT_FOLDER
        and path.parent.parent.name == CACHE_FOLDER
    )


def _used_paths() -> set[Path]:
    """Bake files the open .blend's volumes point at (resolved), the folder of each sequence, and
    the image files it uses (the environment images among them)."""
    used = set()
    for volume in bpy.data.volumes:
        if volume.filepath:
            path = Path(bpy.path.abspath(volume.filepath)).resolve()
            used.add(path)
            if is_sequence_folder(path.parent):
                used.add(path.parent)
    for image in bpy.data.images:
        if image.filepath:  # whatever its source: a file an image names is never removed under it
            used.add(Path(bpy.path.abspath(image.filepath)).resolve())
    return used


def sync_saved_file() -> None:
    """After a save: the file claims, by path, every bake its volumes use (in whichever cache
    folder), replacing this session's unsaved claims, and drops its claim on the bakes of its
    own cache folder it no longer uses."""
    blend = bpy.data.filepath
    if not blend:
        return
    # Only this add-on's cache folders get a manifest: never a folder of the user's own volumes,
    # nor a sequence's frame folder.
    used = {
        p
        for p in _used_paths()
        if (p.parent.name == CACHE_FOLDER and (p.name.startswith("aurora_") or p.is_dir())) or is_environment_image(p)
    }
    folders = {p.parent for p in used if p.exists()}
    own = Path(bpy.path.abspath(f"//{CACHE_FOLDER}"))
    for folder in (own, own / ENVIRONMENT_FOLDER):
        if folder.is_dir():
            folders.add(folder.resolve())
    for folder in folders:
        manifest = read_manifest(folder)
        me = user_id(folder, blend)
        changed = False
        for name, entry in manifest["bakes"].items():
            users = entry["users"]
            if (folder / name.rstrip("/")).resolve() in used:
                changed |= users.pop(SESSION, None) is not None or me not in users
                users[me] = time.time()
            elif me in users:
                del users[me]
                changed = True
        for path in used:
            name = sequence_key(path) if path.is_dir() else path.name
            if path.parent == folder and name not in manifest["bakes"] and path.exists():
                manifest["bakes"][name] = {"size": None, "users": {me: time.time()}}
                changed = True
        if changed:
            _write_manifest(folder, manifest)


@bpy.app.handlers.persistent
def record_saved_file(*_args) -> None:
    """``save_post`` handler: :func:`sync_saved_file`, never failing the save."""
    try:
        sync_saved_file()
    except OSError:  # a read-only cache folder: the records stay as they were (nothing is removed)
        pass


def _claim_lapsed(folder: Path, user: str, me: str, now: float, stamp: float) -> bool:
    """True when ``user``'s claim proves nothing: it is this file (which no longer uses the bake),
    a .blend that no longer exists, or an unsaved session silent for :data:`UNSAVED_RECORD_DAYS`."""
    if user == me:
        return True
    if user.startswith("unsaved:"):
        return now - stamp > UNSAVED_RECORD_DAYS * 86400.0
    path = Path(user) if os.path.isabs(user) else _project_folder(folder) / user
    return not path.exists()


def unused_bakes(folder: Path | None = None) -> tuple[list[Path], list[Path]]:
    """Bakes of ``folder`` (default :func:`cache_dir`) that provably belong to nothing, and those kept.

    A bake goes only when the manifest records it and every claim on it has lapsed
    (:func:`_claim_lapsed`) and the open file does not use it. A bake the manifest does not
    record (made by an older version, or copied in) is kept: nothing proves it unused. A baked
    sequence is listed by its folder (:func:`is_sequence_folder`); the environment images of the
    folder's :data:`ENVIRONMENT_FOLDER` by the same rule, from that folder's manifest.
    """
    folder = Path(folder) if folder is not None else cache_dir()
    used = _used_paths()
    now = time.time()
    removable, kept = [], []
    sequences = sorted(p for p in folder.glob(f"*{SEQUENCE_SUFFIX}") if p.is_dir() and is_sequence_folder(p))
    images = folder / ENVIRONMENT_FOLDER
    for where, paths in (
        (folder, sorted(folder.glob("aurora_*.vdb")) + sequences),
        (images, sorted(p for p in images.glob(ENVIRONMENT_PATTERN) if p.is_file())),
    ):
        manifest = read_manifest(where)  # (an absent folder's: empty)
        me = user_id(where, bpy.data.filepath)
        for path in paths:
            entry = manifest["bakes"].get(sequence_key(path) if path in sequences else path.name)
            if path.resolve() in used or entry is None:
                kept.append(path)
            elif all(_claim_lapsed(where, user, me, now, stamp) for user, stamp in entry["users"].items()):
                removable.append(path)
            else:
                kept.append(path)
    return removable, kept


def _remove_sequence(folder: Path) -> int | None:
    """Delete a sequence folder's frame files and stale temporaries, then the folder if nothing
    else is in it (another file there is the user's); the bytes freed, None if a frame stayed."""
    from ..physics import vdb

    freed = 0
    for frame in sequence_frames(folder):
        try:
            size = frame.stat().st_size
            frame.unlink()
        except OSError:
            return None
        freed += size
    vdb.remove_stale_temporaries(folder)
    try:
        folder.rmdir()
    except OSError:  # not empty: the user's files stay
        pass
    return freed


def remove_bakes(paths: list[Path]) -> int:
    """Delete ``paths`` (bakes of one folder: files, or sequence folders) and their manifest
    entries; returns the bytes freed."""
    freed = 0
    by_folder: dict[Path, list[Path]] = {}
    for path in paths:
        by_folder.setdefault(Path(path).parent, []).append(Path(path))
    for folder, group in by_folder.items():
        manifest = read_manifest(folder)
        for path in group:
            if path.is_dir():
                if not is_sequence_folder(path):
                    continue  # only a sequence bake's own folder
                size = _remove_sequence(path)
                if size is None:
                    continue
                freed += size
                manifest["bakes"].pop(sequence_key(path), None)
                continue
            try:
                size = path.stat().st_size
                path.unlink()
            except OSError:
                continue
            freed += size
            manifest["bakes"].pop(path.name, None)
        _write_manifest(folder, manifest)
    return freed
