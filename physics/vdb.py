# SPDX-License-Identifier: GPL-3.0-or-later
"""OpenVDB files of the per-line emission grids.

One ``.vdb`` per bake holds three FOG_VOLUME float grids named
:data:`physics.constants.GRID_NAMES` (``emission_4278``, ``emission_5577``,
``emission_6300``) with the volume emission rate in photons cm⁻³ s⁻¹.

-   :func:`find_openvdb` : import ``openvdb``, or find the module that ships inside the
    ``bpy`` wheel without importing ``bpy``.
-   :func:`write_grids` : :class:`physics.voxels.SparseGrids` → one .vdb, atomically.
-   :func:`read_grids`, :func:`read_metadata` : read a file back (tests, inspection).
-   :func:`validate_bake`, :func:`inspect_file` : check a file without trusting it (bounded reads,
    no OpenVDB): complete to the last byte, the three grids there with their voxel counts.
-   :func:`remove_stale_temporaries` : delete what writes killed part-way left behind.
-   :func:`read_sparse` : a file back into SparseGrids (the aurora layer reads bakes so).

Transform and voxel centres
---------------------------
Each grid's transform is a linear scale by the voxel size :math:`\\Delta` in metres and no
translation: index coordinate :math:`(i, j, k)` maps to world :math:`(i, j, k)\\Delta`,
which OpenVDB (and Blender/Cycles reading it) takes as the **centre** of voxel
:math:`(i, j, k)`; the voxel spans :math:`\\pm\\Delta/2` around it. This is the
convention of :mod:`physics.voxels`. Grids with a frame F (field-aligned voxels) are written
with the affine transform :math:`F\\Delta` (OpenVDB's ``createLinearTransform(matrix)``, rows
the index axes' world vectors); Blender's volume object places the grid by the file's own
transform, and :func:`read_sparse` gives the frame back.

``openvdb`` is imported inside the functions, never at module import, so importing
:mod:`physics` stays cheap and works where OpenVDB is absent.

References
----------
-   :cite:`Museth2013` : Museth, K. (2013). VDB: High-resolution sparse volumes with
    dynamic topology. ACM TOG 32(3), 27. doi:10.1145/2487228.2487235
-   :cite:`OpenVDBPython` : the ``openvdb`` module (``copyFromArray`` tolerance, FOG_VOLUME,
    C-contiguous float32 in x, y, z order).
"""

from __future__ import annotations

import glob
import importlib
import importlib.util
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from .constants import GRID_NAMES, LINES
from .voxels import BLOCK_SIZE

__all__ = [
    "find_openvdb",
    "write_grids",
    "read_grids",
    "read_metadata",
    "VER_UNITS",
    "BakeFileError",
    "inspect_file",
    "validate_bake",
    "remove_stale_temporaries",
    "read_sparse",
    "read_lit",
    "FRAME_KEY",
]

VER_UNITS: str = "photons cm^-3 s^-1"
"""Units string written into every grid's metadata."""

_RESERVED_METADATA = {
    "class",
    "name",
    "file_bbox_min",
    "file_bbox_max",
    "file_compression",
    "file_mem_bytes",
    "file_voxel_count",
    "is_local_space",
    "is_saved_as_half_float",
    "value_type",
    "vector_type",
}


def find_openvdb() -> Any:
    """Import and return the ``openvdb`` module.

    Tries ``import openvdb`` first; otherwise locates the module bundled in the ``bpy``
    wheel (``<bpy>/<X.Y>/python/lib/python3.*/site-packages``, where
    ``bpy.utils.expose_bundled_modules()`` points) via ``importlib.util.find_spec``,
    **without importing bpy**, and adds that folder to ``sys.path``.

    Raises
    ------
    ImportError
        If neither is found, with a message saying where it looked.
    """
    try:
        return importlib.import_module("openvdb")
    except ImportError:
        pass
    spec = importlib.util.find_spec("bpy")
    looked = "no bpy module found"
    if spec is not None:
        roots = list(spec.submodule_search_locations or []) or [os.path.dirname(spec.origin or "")]
        for root in roots:
            pattern = os.path.join(root, "*", "python", "lib", "python3*", "site-packages")
            for site in sorted(glob.glob(pattern)):
                if glob.glob(os.path.join(site, "openvdb*")):
                    if site not in sys.path:
                        sys.path.append(site)
                    return importlib.import_module("openvdb")
        looked = f"looked in {', '.join(roots)}/<X.Y>/python/lib/python3.*/site-packages"
    raise ImportError(
        "the openvdb Python module is not available: install Blender's bpy wheel "
        f"(it bundles openvdb) or an openvdb build for this Python ({looked})"
    )


def _metadata_value(key: str, value: Any) -> str | int | float | bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        v = int(value)
        if not -(2**63) <= v < 2**63:
            raise ValueError(f"metadata {key!r} = {v} does not fit a 64-bit integer")
        return v
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, str):
        return value
    raise ValueError(f"metadata {key!r} has type {type(value).__name__}: only str, int, float and bool are written")


def prune_thresholds(grids: Any, light_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-line VER below which voxels may go inactive while losing at most ``light_fraction``.

    Parameters
    ----------
    grids
        :class:`physics.voxels.SparseGrids`.
    light_fraction
        Largest share of each line's total light (Σ VER, all voxels have one volume) that the
        faintest voxels may carry, in [0, 1).

    Returns
    -------
    tuple of numpy.ndarray
        ``(thresholds, lost)``, each (n_lines,): the VER tolerance to pass to OpenVDB (voxels
        at or below it are dropped; 0 keeps all) and the share of light actually dropped.
    """
    if not (0.0 <= light_fraction < 1.0):
        raise ValueError(f"light_fraction = {light_fraction!r} is out of range; valid range [0, 1)")
    thresholds, lost = np.zeros(grids.n_lines), np.zeros(grids.n_lines)
    if light_fraction == 0.0:
        return thresholds, lost
    for line in range(grids.n_lines):
        # Sorting every voxel (and a float64 running sum of them) took 6x a line's blocks in
        # memory: instead the light per band of values (the float32's top 16 bits: 128 bands per
        # octave, ordered as the values), in a pass over a few blocks at a time; only the band
        # where the running light passes the target is then sorted, for the exact cut.
        light = np.zeros(_PRUNE_BANDS)
        for ver in _line_values(grids, line):
            light += np.bincount(ver.view(np.int32) >> _PRUNE_BAND_SHIFT, weights=ver, minlength=_PRUNE_BANDS)
        cumulative = np.cumsum(light)
        if cumulative[-1] == 0.0:
            continue
        target = light_fraction * cumulative[-1]
        # The faintest values carrying at most the target: every band whose running light stays
        # within it, then the sorted values of the first band that passes it. Of those, the values
        # strictly below the first one kept go (ties with it stay: a cut at a value must keep or
        # drop all voxels of that value together).
        band = int(np.searchsorted(cumulative, target, side="right"))
        before = cumulative[band - 1] if band else 0.0
        below = np.flatnonzero(light[:band])
        last_below = int(below[-1]) if below.size else -1
        values = np.sort(_band_values(grids, line, (band, last_below)))
        in_band = values[(values.view(np.int32) >> _PRUNE_BAND_SHIFT) == band]
        running = before + np.cumsum(in_band, dtype=np.float64)
        first_kept = in_band[min(int(np.searchsorted(running, target, side="right")), in_band.size - 1)]
        dropped = values[values < first_kept]
        if dropped.size:
            thresholds[line] = float(np.nextafter(np.float32(dropped[-1]), np.float32(np.inf)))
            lost[line] = float((before + in_band[in_band < first_kept].sum(dtype=np.float64)) / cumulative[-1])
    return thresholds, lost


_PRUNE_BAND_SHIFT: int = 16
"""Low bits of a float32's pattern dropped to give its band in :func:`prune_thresholds` (positive
floats order as their bit patterns, so bands of 2¹⁶ patterns order as the values)."""

_PRUNE_BANDS: int = 1 << (31 - _PRUNE_BAND_SHIFT)
"""Bands of positive float32 values."""

_VALUE_BLOCKS: int = 1 << 13
"""Blocks of one line :func:`prune_thresholds` reads at a time (4 M voxels, 17 MB of float32)."""


def _line_values(grids: Any, line: int) -> Iterator[np.ndarray]:
    """The lit voxels' VER of one line, float32 as the file holds it, a few blocks at a time."""
    scale = 1.0 / grids.voxel_volume_cm3
    pool = grids.pool.reshape(-1, BLOCK_SIZE**3)
    slots = grids.line_slots(line)
    for lo in range(0, slots.size, _VALUE_BLOCKS):
        ver = np.asarray(pool[slots[lo : lo + _VALUE_BLOCKS]] * scale, dtype=np.float32).reshape(-1)
        yield ver[ver > 0]


def _band_values(grids: Any, line: int, bands: tuple[int, ...]) -> np.ndarray:
    """The lit voxels' VER of one line (float32) that fall in the ``bands`` of :func:`prune_thresholds`."""
    parts = []
    for ver in _line_values(grids, line):
        band = ver.view(np.int32) >> _PRUNE_BAND_SHIFT
        parts.append(ver[np.isin(band, bands)])
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.float32)


_RUN_BLOCKS: int = 64
"""Most blocks stacked along z into one ``copyFromArray`` call (bounds the copy to 128 kB)."""


def _line_runs(grids: Any, line: int, cut: float) -> Iterator[tuple[tuple[int, int, int], np.ndarray]]:
    """Yield ``(ijk, ver)`` for runs of one line's lit blocks stacked along z: ``ijk`` the first
    voxel's index, ``ver`` (8, 8, 8 k) float32 VER with values below ``cut`` set to 0.

    One ``copyFromArray`` per run instead of per block (the blocks of a curtain come in columns
    along the index z axis: the nearly vertical field, or the field itself in field-aligned grids),
    and per line only the blocks where that line has light (the diffused red fills several times
    the blocks of the blue and green): the same voxels, fewer calls and fewer voxels visited."""
    keys = grids.line_keys(line)  # the blocks this line has (SparseGrids allocates only where it lights)
    if keys.size == 0:
        return
    pool = grids.pool.reshape(-1, BLOCK_SIZE**3)
    slots = np.asarray(grids.slots)[keys, line]
    yield from _stacked_runs(grids.block_origins()[keys], lambda lo, hi: pool[slots[lo:hi]], cut, grids)


def _stacked_runs(
    o: np.ndarray, fetch: Callable[[int, int], np.ndarray], cut: float, grids: Any
) -> Iterator[tuple[tuple[int, int, int], np.ndarray]]:
    """The runs of :func:`_line_runs` for blocks of one line with origins ``o`` (k, 3) in key order,
    ``fetch(lo, hi)`` giving blocks lo..hi - 1 as (hi - lo, 512) photons s⁻¹."""
    follows = np.zeros(o.shape[0], dtype=bool)
    follows[1:] = (o[1:, 0] == o[:-1, 0]) & (o[1:, 1] == o[:-1, 1]) & (o[1:, 2] == o[:-1, 2] + BLOCK_SIZE)
    starts = np.flatnonzero(~follows)
    ends = np.append(starts[1:], o.shape[0])
    scale = 1.0 / grids.voxel_volume_cm3
    for a, b in zip(starts, ends):
        for lo in range(int(a), int(b), _RUN_BLOCKS):
            hi = min(int(b), lo + _RUN_BLOCKS)
            k = hi - lo
            run = fetch(lo, hi) * scale  # (k, 512) VER, as SparseGrids.blocks
            run = np.asarray(run, dtype=np.float32)
            if cut > 0.0:
                run[run < cut] = 0.0
            ver = run.reshape(k, BLOCK_SIZE, BLOCK_SIZE, BLOCK_SIZE).transpose(1, 2, 0, 3)
            yield (
                (int(o[lo, 0]), int(o[lo, 1]), int(o[lo, 2])),
                np.ascontiguousarray(ver.reshape(BLOCK_SIZE, BLOCK_SIZE, BLOCK_SIZE * k)),
            )


def _drained_runs(grids: Any, cuts: np.ndarray) -> Iterator[tuple[int, tuple[int, int, int], np.ndarray]]:
    """``(line, ijk, ver)`` runs as :func:`_line_runs`'s, of every line, from
    :meth:`physics.voxels.SparseGrids.drain` (which frees the pool as they are taken)."""
    for line, origins, blocks in grids.drain():
        for ijk, ver in _stacked_runs(origins, lambda lo, hi: blocks[lo:hi], float(cuts[line]), grids):  # noqa: B023
            yield line, ijk, ver


FRAME_KEY: str = "grid_frame"
"""Metadata of grids with a frame: ``"Δ,F00,F01,…,F22"`` (voxel edge in m, then F row by row)."""


def _transform(vdb: Any, grids: Any) -> Any:
    """The OpenVDB transform of ``grids``: a uniform scale by Δ, or F Δ for grids with a frame."""
    if not getattr(grids, "has_frame", False):
        return vdb.createLinearTransform(voxelSize=float(grids.voxel_size_m))
    rows = (np.asarray(grids.frame, dtype=np.float64) * float(grids.voxel_size_m)).T  # row a: axis a's vector
    return vdb.createLinearTransform([[float(v) for v in row] + [0.0] for row in rows] + [[0.0, 0.0, 0.0, 1.0]])


def _index_to_world(transform: Any) -> np.ndarray:
    """The 4×4 affine index → world matrix (columns) of a linear OpenVDB transform."""
    origin = np.asarray(transform.indexToWorld((0.0, 0.0, 0.0)), dtype=np.float64)
    m = np.eye(4)
    for axis in range(3):
        unit = [0.0, 0.0, 0.0]
        unit[axis] = 1.0
        m[:3, axis] = np.asarray(transform.indexToWorld(tuple(unit)), dtype=np.float64) - origin
    m[:3, 3] = origin
    return m


def write_grids(
    path: str | os.PathLike,
    grids: Any,
    metadata: dict | None = None,
    tolerances: Any = None,
    *,
    consume: bool = False,
) -> str:
    """Write the per-line grids of a :class:`physics.voxels.SparseGrids` to one .vdb file.

    Parameters
    ----------
    path
        Destination file. Its folder must exist. Written atomically: a temporary file in
        the same folder, checked with :func:`validate_bake` (complete to its last byte, each
        grid's voxel count as in memory), then ``os.replace``; on any failure the previous
        file (if any) is left untouched and the temporary file removed. Temporaries of
        writes killed part-way are removed first (:func:`remove_stale_temporaries`).
    grids
        :class:`physics.voxels.SparseGrids` with ``n_lines == len(LINES)``.
    metadata
        Extra per-grid metadata (str, int, float or bool values), e.g. ``seed``,
        ``parameter_hash``, ``version``. ``line`` (air wavelength in Å), ``units`` and
        ``voxel_size_m`` are always added. OpenVDB stores Python floats as 32-bit: pass
        values that need full precision as strings. The binding stores a string that
        parses as an integer (``"1"``) as an int: pass versions as ints or as
        ``"0.1.0"``-style strings.
    tolerances
        Optional per-line VER (n_lines,) below which voxels are left inactive (from
        :func:`prune_thresholds`); default 0: lossless.
    consume
        ``True``: take the blocks out of ``grids`` as they go into OpenVDB's grids
        (:meth:`physics.voxels.SparseGrids.drain`), so the process holds about one copy of the
        grids instead of two while it writes; ``grids`` is empty afterwards (whether or not the
        file then writes: the caller takes what it needs from them first). The file is the same. Default ``False``: ``grids`` is left as it was.

    Returns
    -------
    str
        The path written.

    Raises
    ------
    OSError
        The file could not be written completely (disk full, a file size limit); the message
        names the file and says the previous one is kept.

    Notes
    -----
    Each line's run of lit 8³ blocks stacked along z goes in by one ``copyFromArray``
    (C-contiguous float32, x, y, z order) with tolerance 0, so voxels equal to the background 0
    stay inactive; each grid is then
    pruned (tolerance 0, lossless). The grids are FOG_VOLUME with background 0. A grid may
    be empty (no active voxels): the file still holds all three named grids.
    """
    vdb = find_openvdb()
    path = os.fspath(path)
    if grids.n_lines != len(LINES):
        raise ValueError(f"grids has {grids.n_lines} lines; a bake file needs {len(LINES)} ({LINES})")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"cannot write {path!r}: folder {folder!r} does not exist")
    meta = {k: _metadata_value(k, v) for k, v in (metadata or {}).items()}
    for k in meta:
        if k in _RESERVED_METADATA:
            raise ValueError(f"metadata key {k!r} is reserved by OpenVDB")

    vdb_grids = []
    for name in GRID_NAMES:
        g = vdb.FloatGrid(0.0)
        g.name = name
        g.gridClass = vdb.GridClass.FOG_VOLUME
        g.transform = _transform(vdb, grids)
        vdb_grids.append(g)
    cut = np.zeros(len(LINES)) if tolerances is None else np.asarray(tolerances, dtype=np.float64)
    if consume:
        for line, ijk, column in _drained_runs(grids, cut):
            vdb_grids[line].copyFromArray(column, ijk=ijk, tolerance=0.0)
    else:
        for line, g in enumerate(vdb_grids):
            for ijk, column in _line_runs(grids, line, float(cut[line])):
                g.copyFromArray(column, ijk=ijk, tolerance=0.0)
    for line, g in enumerate(vdb_grids):
        g.prune(0.0)
        g_meta = dict(meta)
        g_meta.update(
            line=int(LINES[line]),
            units=VER_UNITS,
            voxel_size_m=float(grids.voxel_size_m),
        )
        if getattr(grids, "has_frame", False):
            # The transform holds F Δ; Δ and F themselves, exactly (repr of doubles: OpenVDB keeps
            # Python floats as float32), so read_sparse gives the same grids back.
            g_meta["voxel_edges_m"] = ",".join(f"{e:.9g}" for e in grids.edges_m)
            g_meta[FRAME_KEY] = ",".join(repr(float(v)) for v in [grids.voxel_size_m, *grids.frame.reshape(-1)])
        for k, v in g_meta.items():
            g[k] = v

    remove_stale_temporaries(folder)
    expected = {g.name: int(g.activeVoxelCount()) for g in vdb_grids}
    fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=".vdb", dir=folder)
    os.close(fd)
    try:
        vdb.write(tmp, grids=vdb_grids, metadata={"creator": "aurora_borealis"})
        # OpenVDB's stream ignores failed writes (a full disk, a file size limit): check the file
        # holds together to its last byte before it may replace a good one.
        try:
            validate_bake(tmp, voxel_counts=expected)
        except BakeFileError as exc:
            raise OSError(
                f"writing {path} failed, the disk is full or a file size limit was reached "
                f"({exc}); the previous file is kept"
            ) from None
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def _fsync(path: str) -> None:
    """Flush ``path`` to the disk, so a crash right after the rename cannot leave it empty."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. a platform that cannot open files read-only for fsync
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - file systems without fsync
        pass
    finally:
        os.close(fd)


def _open_checked(path: str | os.PathLike) -> str:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"VDB file not found: {path!r}")
    return path


def read_metadata(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """Per-grid metadata of a .vdb file, ``{grid name: {key: value}}``.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not a readable OpenVDB file.
    """
    vdb = find_openvdb()
    path = _open_checked(path)
    try:
        headers = vdb.readAllGridMetadata(path)
    except Exception as exc:
        raise ValueError(f"{path!r} is not a readable OpenVDB file ({exc})") from None
    return {g.name: dict(g.metadata) for g in headers}


def read_grids(path: str | os.PathLike, *, dense: bool = True) -> dict[str, dict[str, Any]]:
    """Read the grids of a .vdb file back (for tests and inspection).

    Parameters
    ----------
    path
        The .vdb file.
    dense
        If true, include each grid's active bounding box as a dense float32 array.

    Returns
    -------
    dict
        ``{name: info}`` with ``info`` holding ``voxel_size_m`` (3,), ``index_to_world``
        (a function ijk → world metres, voxel centres), ``active_voxels``, ``bbox`` (inclusive
        index min, max, or ``None`` when empty), ``sum`` (Σ of active values),
        ``grid_class``, ``metadata``, and with ``dense``: ``array`` (x, y, z) and
        ``index_min`` (the index of ``array[0, 0, 0]``).

    Raises
    ------
    FileNotFoundError, ValueError
        Missing file; not a readable OpenVDB file.
    """
    vdb = find_openvdb()
    path = _open_checked(path)
    try:
        grid_list, _ = vdb.readAll(path)
    except Exception as exc:
        raise ValueError(f"{path!r} is not a readable OpenVDB file ({exc})") from None
    out: dict[str, dict[str, Any]] = {}
    for g in grid_list:
        n_active = int(g.activeVoxelCount())
        info: dict[str, Any] = {
            "voxel_size_m": np.asarray(g.transform.voxelSize(), dtype=np.float64),
            "index_to_world": (lambda t: lambda ijk: np.asarray(t.indexToWorld(tuple(float(c) for c in ijk))))(
                g.transform
            ),
            "active_voxels": n_active,
            "grid_class": str(g.gridClass),
            "metadata": dict(g.metadata),
        }
        if n_active:
            lo, hi = g.evalActiveVoxelBoundingBox()
            info["bbox"] = (np.asarray(lo), np.asarray(hi))
            if dense:
                shape = tuple(int(h - l + 1) for l, h in zip(lo, hi))
                arr = np.zeros(shape, dtype=np.float32)
                g.copyToArray(arr, ijk=tuple(int(v) for v in lo))
                info["array"] = arr
                info["index_min"] = np.asarray(lo)
                info["sum"] = float(arr.sum(dtype=np.float64))
            else:
                total = 0.0
                for it in g.citerOnValues():  # tiles carry count > 1
                    total += float(it.value) * int(it.count)
                info["sum"] = total
        else:
            info["bbox"] = None
            info["sum"] = 0.0
            if dense:
                info["array"] = np.zeros((0, 0, 0), dtype=np.float32)
                info["index_min"] = np.zeros(3, dtype=np.int64)
        out[g.name] = info
    return out


# -- checking a file without trusting it ----------------------------------------------------------


class BakeFileError(ValueError):
    """A .vdb file that is not a complete bake: truncated, a grid missing, garbage, or not OpenVDB."""


_VDB_MAGIC = 0x56444220
_MAX_STRING_BYTES = 1 << 20
"""Longest name, type or metadata value accepted in a header (a bake's longest is a few kB)."""
_MAX_ENTRIES = 4096
"""Most metadata entries, or grids, accepted in one header."""
TEMP_PREFIX = ".aurora-tmp-"
"""Name prefix of the temporary file a write goes through (``.aurora-tmp-XXXX.vdb``)."""
STALE_TEMP_S: float = 900.0
"""Age in seconds after which an untouched temporary file belongs to a dead writer: a live write
appends to its file continuously, so 15 minutes without a change means the process is gone."""


class _Header:
    """Bounded little-endian reads of an untrusted file: every read checks the file's size first."""

    def __init__(self, fh: Any, size: int, path: str):
        self.fh, self.size, self.path = fh, size, path

    def bad(self, why: str) -> BakeFileError:
        return BakeFileError(f"{self.path!r} is not a complete bake file: {why}")

    def read(self, n: int) -> bytes:
        if n < 0 or self.fh.tell() + n > self.size:
            raise self.bad(f"it ends at byte {self.size}, inside a header that needs {n} more bytes (truncated?)")
        return self.fh.read(n)

    def u32(self) -> int:
        return int.from_bytes(self.read(4), "little")

    def i64(self) -> int:
        return int.from_bytes(self.read(8), "little", signed=True)

    def string(self) -> bytes:
        n = self.u32()
        if n > _MAX_STRING_BYTES:
            raise self.bad(f"a header string claims {n} bytes (garbage)")
        return self.read(n)

    def seek(self, position: int) -> None:
        if not 0 <= position <= self.size:
            raise self.bad(f"a grid points to byte {position}, past the end of the file at {self.size} (truncated?)")
        self.fh.seek(position)

    def metadata(self) -> dict[str, Any]:
        count = self.u32()
        if count > _MAX_ENTRIES:
            raise self.bad(f"a header claims {count} metadata entries (garbage)")
        out: dict[str, Any] = {}
        for _ in range(count):
            name, kind, value = self.string().decode("utf-8", "replace"), self.string(), self.string()
            out[name] = _decode_meta(kind, value)
        return out


def _decode_meta(kind: bytes, value: bytes) -> Any:
    import struct

    formats = {b"int32": "<i", b"int64": "<q", b"float": "<f", b"double": "<d", b"bool": "<?"}
    if kind == b"string":
        return value.decode("utf-8", "replace")
    fmt = formats.get(kind)
    if fmt is not None and len(value) == struct.calcsize(fmt):
        return struct.unpack(fmt, value)[0]
    return None  # vectors and other types: not needed to judge a bake


def inspect_file(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """Per-grid header metadata of a .vdb, read without trusting the file and without OpenVDB.

    Walks the file's own table of contents: the header, then each grid's descriptor, whose
    recorded end offset leads to the next; the last grid must end exactly at the file's size, so
    a truncated file is caught without reading its voxels. Every length is bounded (strings
    1 MiB, 4096 entries) and every offset checked against the size, so a damaged or hostile file
    costs at most a few reads of a few kB: never unbounded memory or time.

    Returns
    -------
    dict
        ``{grid name: metadata}``; the metadata's scalar values decoded (``file_voxel_count``
        is OpenVDB's own count of the grid's active voxels), others ``None``.

    Raises
    ------
    BakeFileError
        Not a regular file, not OpenVDB, truncated, or a header that does not hold together;
        the message says which.
    """
    import stat

    path = os.fspath(path)
    try:
        info = os.stat(path)
    except OSError as exc:
        raise BakeFileError(f"{path!r} cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        raise BakeFileError(f"{path!r} is not a regular file")
    try:
        with open(path, "rb") as fh:
            h = _Header(fh, info.st_size, path)
            if int.from_bytes(h.read(8), "little") != _VDB_MAGIC:
                raise h.bad("it does not start with the OpenVDB magic number")
            version = h.u32()
            if not 222 <= version < 1000:
                raise h.bad(f"OpenVDB file version {version} is not one this add-on writes (222 or later)")
            h.read(8)  # library major, minor
            if h.read(1) != b"\x01":
                raise h.bad("it has no grid offsets (not written by this add-on)")
            h.read(36)  # UUID
            h.metadata()  # file-level metadata
            n_grids = h.u32()
            if n_grids > _MAX_ENTRIES:
                raise h.bad(f"it claims {n_grids} grids (garbage)")
            grids: dict[str, dict[str, Any]] = {}
            end = h.fh.tell()
            for _ in range(n_grids):
                h.seek(end)
                name = h.string().decode("utf-8", "replace").split("\x1e")[0]
                h.string()  # grid type
                h.string()  # instance parent
                grid_pos, block_pos, end = h.i64(), h.i64(), h.i64()
                if not h.fh.tell() <= grid_pos <= block_pos <= end:
                    raise h.bad(f"grid {name!r} has offsets out of order (garbage)")
                h.seek(end)  # its data must be in the file
                h.seek(grid_pos)
                h.u32()  # compression flags
                grids[name] = h.metadata()
            if end != info.st_size:
                raise h.bad(f"its last grid ends at byte {end} but the file has {info.st_size} bytes")
    except OSError as exc:
        raise BakeFileError(f"{path!r} cannot be read ({exc.strerror})") from None
    return grids


def validate_bake(
    path: str | os.PathLike,
    *,
    parameter_hash: str | None = None,
    size: int | None = None,
    voxel_counts: dict[str, int] | None = None,
) -> dict[str, dict[str, Any]]:
    """Check that ``path`` is a complete bake, cheaply (a few kB read; no voxel is loaded).

    The checks, each naming what failed: a regular file; ``size`` bytes when given (the size
    recorded when it was written); the OpenVDB table of contents complete to the last byte
    (:func:`inspect_file`); the three grids :data:`GRID_NAMES` present, each with its voxel
    count; ``parameter_hash`` in every grid when given; ``voxel_counts`` (``{name: count}``)
    equal when given. One file per call, so a frame sequence checks each frame.

    Returns
    -------
    dict
        ``{grid name: metadata}`` as :func:`inspect_file`.

    Raises
    ------
    BakeFileError
        The first check that failed.
    """
    path = os.fspath(path)
    if size is not None:
        try:
            actual = os.stat(path).st_size
        except OSError as exc:
            raise BakeFileError(f"{path!r} cannot be read ({exc.strerror})") from None
        if actual != size:
            raise BakeFileError(f"{path!r} has {actual} bytes; it was written with {size}")
    grids = inspect_file(path)
    missing = [name for name in GRID_NAMES if name not in grids]
    if missing:
        raise BakeFileError(f"{path!r} lacks the grid{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    for name in GRID_NAMES:
        meta = grids[name]
        count = meta.get("file_voxel_count")
        if not isinstance(count, int) or count < 0:
            raise BakeFileError(f"{path!r}: grid {name} has no voxel count in its header")
        if voxel_counts is not None and name in voxel_counts and count != int(voxel_counts[name]):
            raise BakeFileError(f"{path!r}: grid {name} holds {count} voxels; {voxel_counts[name]} were written")
        if parameter_hash is not None and meta.get("parameter_hash") != parameter_hash:
            raise BakeFileError(f"{path!r}: grid {name} was baked from other parameters")
    return grids


def remove_stale_temporaries(folder: str | os.PathLike, older_than_s: float = STALE_TEMP_S) -> list[str]:
    """Delete the temporary files of writes that died in ``folder`` (untouched for ``older_than_s``).

    Only names this module makes (``.aurora-tmp-*.vdb``, and ``.tmp-*.vdb`` of earlier versions)
    are candidates, and only when no write has changed them for ``older_than_s`` seconds, so a
    bake still writing in another Blender is left alone. Returns the paths removed.
    """
    import time

    removed = []
    now = time.time()
    for pattern in (f"{TEMP_PREFIX}*.vdb", ".tmp-*.vdb"):
        for candidate in glob.glob(os.path.join(glob.escape(os.fspath(folder)), pattern)):
            try:
                if now - os.stat(candidate).st_mtime >= older_than_s:
                    os.unlink(candidate)
                    removed.append(candidate)
            except OSError:
                pass  # gone already, or not ours to remove
    return removed


READ_SLAB_VOXELS: int = 1 << 24
"""Most voxels :func:`read_sparse` and :func:`read_lit` copy out of a file at a time, all lines together
(64 MB of float32)."""


def read_sparse(path: str | os.PathLike, *, memory_limit_mb: float | None = None) -> Any:
    """Read a bake file back into :class:`physics.voxels.SparseGrids` (VER in photons cm⁻³ s⁻¹).

    The inverse of :func:`write_grids` up to the pruning it applied: every active voxel of the
    grids :data:`physics.constants.GRID_NAMES` goes back to its voxel. The file is read in z-slabs
    of at most :data:`READ_SLAB_VOXELS` voxels of the grids' joint bounding box, so memory stays
    bounded whatever the box. For inspection, and for the aurora layer when the grids are
    field-aligned (their frame comes back, from the transform and the :data:`FRAME_KEY` metadata);
    for cubic grids the layer reads :func:`read_lit`.

    Raises
    ------
    FileNotFoundError, ValueError
        Missing file; not a readable OpenVDB file; a grid missing; grids of different transforms.
    """
    from .voxels import SparseGrids

    voxel, frame, slabs = _lit_slabs(path)
    out = SparseGrids(voxel, n_lines=len(GRID_NAMES), deposit="nearest", memory_limit_mb=memory_limit_mb, frame=frame)
    cm3 = out.voxel_volume_cm3
    for centres, ver in slabs:
        out.add(centres, ver.astype(np.float64) * cm3, deposit="nearest")
    return out


def read_lit(path: str | os.PathLike, *, framed: bool = False) -> tuple:
    """The lit voxels of a bake file: ``(voxel edge m, centres (n, 3) m, VER (n, lines) float32)``.

    Every voxel active in any of the grids :data:`physics.constants.GRID_NAMES`, with its VER in
    photons cm⁻³ s⁻¹ per line (0 where that line's grid has none), at the voxel centres the file's
    transform gives (today index × edge). What :func:`read_sparse` holds, without building sparse blocks: the
    aurora layer (:mod:`physics.forward`) only needs the list.

    ``framed``: field-aligned grids too, and the frame as a fourth item, ``(voxel edge, centres,
    VER, frame)`` (the 3×3 frame of :class:`physics.voxels.SparseGrids`, None for cubic voxels):
    the list :func:`physics.forward.render_rayleigh` splats along the frame's axes. Without it,
    field-aligned grids are refused (a caller of the 3-tuple would take their voxels for cubes).
    """
    voxel, frame, slabs = _lit_slabs(path)
    if frame is not None and not framed:
        raise ValueError(
            f"{path!r} holds field-aligned grids (voxels {frame_text(voxel, frame)}): read them with read_sparse, "
            "whose SparseGrids carry the frame, or read_lit(framed=True)"
        )
    parts = list(slabs)
    if parts:
        centres, ver = np.concatenate([c for c, _ in parts]), np.concatenate([v for _, v in parts])
    else:
        centres, ver = np.zeros((0, 3)), np.zeros((0, len(GRID_NAMES)), dtype=np.float32)
    return (voxel, centres, ver, frame) if framed else (voxel, centres, ver)


def frame_text(voxel: float, frame: np.ndarray) -> str:
    """``"250 x 250 x 1000 m"``: a framed grid's voxel edges along its index axes."""
    return " x ".join(f"{e:.6g}" for e in np.linalg.norm(frame, axis=0) * voxel) + " m"


def _lit_slabs(path: str | os.PathLike) -> tuple[float, Any, Iterator[tuple[np.ndarray, np.ndarray]]]:
    """(voxel edge, frame or None, iterator of (centres m (n, 3), VER (n, lines) float32) per z-slab)."""
    vdb = find_openvdb()
    path = _open_checked(path)
    try:
        grid_list, _ = vdb.readAll(path)
    except Exception as exc:
        raise ValueError(f"{path!r} is not a readable OpenVDB file ({exc})") from None
    by_name = {g.name: g for g in grid_list}
    missing = [name for name in GRID_NAMES if name not in by_name]
    if missing:
        raise ValueError(f"{path!r} has no grid {', '.join(missing)}; an aurora bake holds {', '.join(GRID_NAMES)}")
    grids_in = [by_name[name] for name in GRID_NAMES]
    matrices = [_index_to_world(g.transform) for g in grids_in]
    if any(not np.allclose(mat, matrices[0], rtol=1e-9, atol=1e-9) for mat in matrices[1:]):
        raise ValueError(f"{path!r}: the grids do not share one transform")
    linear = matrices[0][:3, :3]
    text = dict(grids_in[0].metadata).get(FRAME_KEY)
    frame = None
    if text is None:  # cubic voxels: Δ is the transform's scale (the grids share it, checked above)
        edges = np.round(np.asarray(grids_in[0].transform.voxelSize(), dtype=np.float64), 9).tolist()
        if len(set(edges)) != 1:
            raise ValueError(f"{path!r}: the grids' voxels are not cubes ({' x '.join(f'{e:g}' for e in edges)} m)")
        voxel = float(edges[0])
    else:
        try:
            values = [float(v) for v in str(text).split(",")]
        except ValueError:
            values = []
        if len(values) != 10:
            raise ValueError(f"{path!r}: its {FRAME_KEY} metadata {text!r} is not 'voxel,F00,...,F22'")
        voxel, frame = values[0], np.array(values[1:]).reshape(3, 3)
        if not np.allclose(frame * voxel, linear, rtol=1e-9, atol=1e-9 * voxel):
            raise ValueError(f"{path!r}: its {FRAME_KEY} metadata disagrees with the grids' transform")
    boxes = [g.evalActiveVoxelBoundingBox() for g in grids_in if int(g.activeVoxelCount())]
    # The file's (linear) index-to-world map as an affine one: today a scale by the voxel edge,
    # but a grid written with a rotated or shifted transform is read where it is.
    transform = grids_in[0].transform
    origin = np.asarray(transform.indexToWorld((0.0, 0.0, 0.0)), dtype=np.float64)
    axes = np.stack(
        [np.asarray(transform.indexToWorld(step), dtype=np.float64) - origin for step in np.eye(3).tolist()]
    )

    def slabs() -> Iterator[tuple[np.ndarray, np.ndarray]]:
        if not boxes:
            return
        lo = np.min([np.asarray(b[0]) for b in boxes], axis=0).astype(np.int64)
        hi = np.max([np.asarray(b[1]) for b in boxes], axis=0).astype(np.int64)
        nx, ny, nz = (hi - lo + 1).tolist()
        dz = max(1, min(nz, READ_SLAB_VOXELS // max(1, nx * ny * len(grids_in))))
        # copyToArray writes every voxel of the box (the background where a grid has none), so
        # one buffer serves every full slab without zeroing.
        buffer = np.empty((len(grids_in), nx, ny, dz), dtype=np.float32)
        for z0 in range(int(lo[2]), int(hi[2]) + 1, dz):
            depth = min(dz, int(hi[2]) + 1 - z0)
            arr = buffer if depth == dz else np.empty((len(grids_in), nx, ny, depth), dtype=np.float32)
            for line, g in enumerate(grids_in):
                if int(g.activeVoxelCount()):
                    g.copyToArray(arr[line], ijk=(int(lo[0]), int(lo[1]), z0))
                else:
                    arr[line].fill(0.0)
            lit = np.flatnonzero((arr > 0.0).any(axis=0))
            if lit.size == 0:
                continue
            ver = arr.reshape(len(grids_in), -1)[:, lit].T  # (n, lines), in C order of the slab
            np.maximum(ver, 0.0, out=ver)
            i, j, k = np.unravel_index(lit, (nx, ny, depth))
            index = np.stack([i + lo[0], j + lo[1], k + z0], axis=1).astype(np.float64)
            # einsum, not ``@``: an int64 matrix product takes numpy's slow generic loop, a float64
            # one BLAS's threads, both seconds on a million voxels for a (3, 3) map.
            yield np.einsum("nj,jk->nk", index, axes) + origin, ver

    return voxel, frame, slabs()
