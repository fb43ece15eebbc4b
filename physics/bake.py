# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake an aurora: parameters → emission points → per-line sparse grids → one .vdb file.

The single code path that the add-on, ``scripts/render.py``, ``python -m physics`` and
the tests call (docs/architecture.md):

    :func:`physics.resolve.resolve` (the plan) → :func:`physics.parallel.run` (tasks over worker
    processes, each :func:`physics.beams.walk` → :func:`physics.chemistry.line_photon_rates`
    → :func:`physics.spread.deposit_spread` → :meth:`physics.voxels.SparseGrids.add`, merged in
    task order) → :func:`physics.vdb.write_grids`

-   :func:`bake` : run the chain, report progress, honour cancellation, return stats.
-   :func:`bake_fitting` : :func:`bake`, falling back to coarser voxels while the grids would
    pass the memory limit (camera-derived voxels for a large frame).
-   :class:`BakeCancelled` : raised when ``cancel()`` asks to stop; no file is touched.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from . import budget as _budget
from . import parallel as _parallel
from .atmosphere import resolve_atmosphere
from .chemistry import DEFAULT_MODEL, EmissionModel
from .constants import GRID_NAMES
from .params import AuroraParams
from .resolve import resolve
from .spread import SPREAD_THRESHOLD, SpreadTable
from .voxels import BLOCK_VOXELS, DEFAULT_MEMORY_LIMIT_MB, SparseGrids, field_aligned_frame

if TYPE_CHECKING:  # annotations only
    from .camera import View

__all__ = [
    "bake",
    "bake_fitting",
    "bake_grids",
    "BakeCancelled",
    "FALLBACK_RUNGS",
    "FIT_MEMORY_LIMIT_MB",
    "GRID_FORMAT_VERSION",
    "grid_memory_mb",
    "SPREAD_THRESHOLD",
]

GRID_FORMAT_VERSION: int = 1
"""Version of the grid file layout (names, units, metadata keys) written by :func:`bake`."""

FALLBACK_RUNGS: int = 4
"""Most quarter-octave rungs :func:`bake_fitting` steps the voxel edge up (4: at most twice the
edge asked for, an eighth of the blocks of a volume, a quarter of those of a sheet)."""

FIT_MEMORY_LIMIT_MB: float = 1536.0
"""Grid memory limit of bakes at camera-derived voxels (:func:`bake_fitting`, the add-on's *Voxel
Size from Camera* at Final quality, ``make render``), MB. Each line holds only the blocks it lights
(:class:`physics.voxels.SparseGrids`), and the write takes the blocks out of the pool as OpenVDB's
copy of them grows (:func:`physics.vdb.write_grids` with ``consume``), so the bake process peaks at
about its pool and the task grids waiting to be merged, not twice its pool (1280 MB until
2026-12-25, when it did): the default preset's grids at the 128 m camera voxel of a 1920x1080
``make render`` frame (1395 MB) fit here. What each part costs, at 960 and 1920 px: ``python
bench/camera_fit.py --lines`` (docs/performance.md, *Memory at the camera's own voxels*)."""

_WRITE_SHARE: float = 0.05
"""Share of the progress bar given to writing the file."""


class BakeCancelled(Exception):
    """The bake was cancelled through its ``cancel`` callable; no file was written."""


def peak_rss_mb() -> float | None:
    """Peak resident set size of this process in MB, or ``None`` where unavailable (Windows)."""
    try:
        import resource
        import sys
    except ImportError:  # pragma: no cover - non-Unix
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # Linux reports kilobytes, macOS bytes.
    return peak / 1e6 if sys.platform == "darwin" else peak / 1e3


PRUNE_LIGHT_FRACTION: float = 1.0e-3
"""Share of each line's light the faintest voxels may carry and still be dropped from the file
(< 0.1 %): the halo of diffused red and the tails of trilinear deposits, which cost Cycles steps
and memory but no visible light."""

_SPAWN_SPREAD = 0x5B12EAD
"""SeedSequence spawn key of the diffusion draws (kept apart from the beams' streams)."""


def _reporter(progress: Callable[[float, str], None] | None) -> Callable[[float, str], None]:
    """``progress`` with its fraction clamped to [0, 1] (a no-op without one)."""

    def report(fraction: float, message: str) -> None:
        if progress is not None:
            progress(min(max(float(fraction), 0.0), 1.0), message)

    return report


def _canceller(cancel: Callable[[], bool] | None, message: str) -> Callable[[], None]:
    """A check raising :class:`BakeCancelled` (``message``) once ``cancel()`` returns true."""

    def check_cancel() -> None:
        if cancel is not None and cancel():
            raise BakeCancelled(message)

    return check_cancel


def bake_grids(
    params: Any,
    *,
    progress: Callable[[float, str], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    model: EmissionModel = DEFAULT_MODEL,
    deposit: str = "trilinear",
    chunk_points: int | None = None,
    spread: bool = True,
    cancelled_message: str = "bake cancelled",
    memory_limit_mb: float | None = DEFAULT_MEMORY_LIMIT_MB,
    workers: int | None = None,
    view: View | None = None,
) -> tuple[SparseGrids, dict[str, Any]]:
    """Simulate an aurora into in-memory grids: :func:`bake` without the file.

    For inspection and measurement (e.g. :mod:`physics.lineofsight` images of the grids);
    the arguments are :func:`bake`'s, ``progress`` fractions run over the whole of [0, 1].
    ``view`` (a :class:`physics.camera.View`) deposits only the light inside it (the beams are
    still walked whole: the same points, fewer deposits), e.g. one tile of a frame.

    Returns
    -------
    tuple
        ``(grids, info)``: the :class:`~physics.voxels.SparseGrids` (unpruned) and a dict
        with ``beams``, ``points``, ``time_samples``, ``seconds`` (``simulate``,
        ``emission``, ``voxelize`` summed over the workers, ``merge``; ``write`` 0), ``workers``
        and ``workers_peak_rss_mb`` (largest worker peak, 0 without workers).

    Raises
    ------
    BakeCancelled
        If ``cancel()`` returned true (with ``cancelled_message``).
    ValueError
        From :func:`physics.budget.check`, before any work: days of work, beams that cannot
        descend, or a drift that carries a sheet out of range.
    """

    report, check_cancel = _reporter(progress), _canceller(cancel, cancelled_message)

    if isinstance(params, AuroraParams):  # (stand-ins of the chain's tests carry no physics to check)
        _budget.check(params)
    plan = resolve(params, model)
    n_beams = plan.n_beams
    atmosphere_table = resolve_atmosphere(model.atmosphere)
    grids = SparseGrids(
        params.grid.voxel_size_m,
        deposit=deposit,
        memory_limit_mb=memory_limit_mb,
        frame=field_aligned_frame(plan.field, getattr(params.grid, "along_field", None) or 1.0),
    )
    spread_table = SpreadTable.build(atmosphere_table) if spread and params.grid.spread else None
    spread_seed = int(np.random.SeedSequence(params.seed, spawn_key=(_SPAWN_SPREAD,)).generate_state(1)[0])
    # Exposure blur (seed §4.3): the grid is the mean of the aurora at instants across the shutter.
    times = plan.times
    if workers is None:
        workers = _parallel.default_workers()
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or not 1 <= workers <= 256:
        raise ValueError(f"workers = {workers!r} is out of range; valid range [1, 256]")
    expected_points = sum(2.0 * sp.beams * sp.nodes / sp.dt for sheets in plan.instants for sp in sheets)
    if expected_points < _parallel.MIN_PARALLEL_POINTS:
        workers = 1
    report(
        0.0,
        f"simulating {n_beams} beams"
        + (f" at {len(times)} instants" if len(times) > 1 else "")
        + (f" on {workers} workers" if workers > 1 else ""),
    )
    check_cancel()

    def task_progress(fraction: float, points: int) -> None:
        report(fraction, f"{points} emission points, {grids.n_blocks} blocks")

    n_points, seconds, worker_peak = _parallel.run(
        plan,
        grids,
        model=model,
        deposit=deposit,
        spread_table=spread_table,
        spread_seed=spread_seed,
        workers=int(workers),
        progress=task_progress,
        check_cancel=check_cancel,
        view=view,
    )
    seconds["write"] = 0.0
    return grids, {
        "beams": n_beams,
        "points": n_points,
        "time_samples": len(times),
        "seconds": seconds,
        "workers": int(workers),
        "workers_peak_rss_mb": worker_peak,
    }


def bake(
    params: Any,
    path: str | os.PathLike,
    *,
    progress: Callable[[float, str], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    model: EmissionModel = DEFAULT_MODEL,
    deposit: str = "trilinear",
    chunk_points: int | None = None,
    extra_metadata: dict | None = None,
    spread: bool = True,
    memory_limit_mb: float | None = DEFAULT_MEMORY_LIMIT_MB,
    workers: int | None = None,
) -> dict[str, Any]:
    """Simulate an aurora and write its three emission grids to one .vdb file.

    Parameters
    ----------
    params
        Validated :class:`physics.params.AuroraParams` (uses ``grid.voxel_size_m``,
        ``seed``, ``parameter_hash()`` and ``to_dict()``).
    path
        Destination .vdb; its folder must exist. Written atomically at the end.
    progress
        Optional ``progress(fraction, message)``, fraction in [0, 1], called after every
        chunk of emission points and around the write.
    cancel
        Optional ``cancel() -> bool``, polled after every chunk and before writing; when
        it returns true the bake stops with :class:`BakeCancelled` and ``path`` is not
        touched (an existing file stays as it was).
    model
        Emission model (altitude yields), :data:`physics.chemistry.DEFAULT_MODEL`.
    deposit
        Voxel deposit, ``"trilinear"`` (default) or ``"nearest"``
        (:class:`physics.voxels.SparseGrids`).
    chunk_points
        Accepted for compatibility and ignored: the bake works in rounds of one block of beams
        (:mod:`physics.parallel`), which bound its memory by themselves, so the grids never
        depend on a chunk size.
    spread
        Spread each line by its excited state's diffusion before it radiates
        (:func:`physics.spread.deposit_spread`; red widest, green small, blue none). ``False`` for tests and
        benchmarks that need the undiffused emission.
    extra_metadata
        More per-grid metadata (str, int, float, bool values), e.g. the add-on version.
    memory_limit_mb
        Most MB the grids may take (:data:`physics.voxels.DEFAULT_MEMORY_LIMIT_MB`; ``None``:
        no limit). A bake that needs more stops with :class:`physics.voxels.GridMemoryError`
        naming the voxel size, and ``path`` is not touched.
    workers
        Worker processes (:mod:`physics.parallel`; default
        :func:`physics.parallel.default_workers`, every core); bakes of fewer than
        :data:`physics.parallel.MIN_PARALLEL_POINTS` points run in this process. The grids are
        the same bit for bit for any number.

    Returns
    -------
    dict
        ``path``; ``beams``; ``points``; ``voxel_size_m``; ``active_voxels`` and
        ``photons_per_s`` (dicts by grid name, before pruning); ``pruned_light_fraction``
        (share of each line's light left out of the file by :data:`PRUNE_LIGHT_FRACTION`); ``peak_column_kR`` (brightest vertical
        column per grid, kR); ``seconds`` (``simulate``, ``emission``, ``voxelize``,
        ``write``, ``total``); ``blocks``; ``grid_used_mb`` (the one-line blocks in use and the
        key tables: what the grids hold) and ``grid_capacity_mb`` (the block pool as allocated,
        grown ahead of use, and the tables: what the process holds for them; see
        :func:`grid_memory_mb`); ``peak_rss_mb`` (``None`` where unavailable).

    Raises
    ------
    BakeCancelled
        If ``cancel()`` returned true.
    ValueError
        For invalid parameters or inputs (from the stages).
    """
    from . import vdb  # openvdb glue, imported only when a bake runs

    t_start = time.perf_counter()
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"cannot bake to {path!r}: folder {folder!r} does not exist")

    cancelled = f"bake cancelled; {path!r} left unchanged"
    report, check_cancel = _reporter(progress), _canceller(cancel, cancelled)
    grids, info = bake_grids(
        params,
        progress=lambda f, m: report(f * (1.0 - _WRITE_SHARE), m),
        cancel=cancel,
        model=model,
        deposit=deposit,
        chunk_points=chunk_points,
        spread=spread,
        cancelled_message=cancelled,
        memory_limit_mb=memory_limit_mb,
        workers=workers,
    )
    seconds, n_beams, n_points = info["seconds"], info["beams"], info["points"]
    report(1.0 - _WRITE_SHARE, "writing grids")
    check_cancel()
    metadata = {
        "seed": int(params.seed),
        "parameter_hash": params.parameter_hash(),
        "parameters": json.dumps(params.to_dict(), sort_keys=True, separators=(",", ":")),
        "version": GRID_FORMAT_VERSION,
        "generator": "aurora_borealis physics.bake",
        "atmosphere": model.atmosphere,
        "deposit": deposit,
        "spread": bool(spread),
        "time_samples": info["time_samples"],
        "beams": n_beams,
        "points": n_points,
    }
    metadata.update(extra_metadata or {})

    # What the stats read from the grids, before the write takes their blocks (consume: the pool
    # shrinks as OpenVDB's copy grows, so the bake process holds about one copy of the grids). They
    # and the prune thresholds only read the pool, mostly in numpy calls that let other threads run:
    # on a second thread beside the thresholds they take the core the idle workers leave free.
    def statistics() -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
        _, columns = grids.vertical_columns_rayleigh()
        peak = columns.max(axis=0) / 1e3 if columns.shape[0] else np.zeros(len(GRID_NAMES))
        active = {name: grids.active_voxel_count(i) for i, name in enumerate(GRID_NAMES)}
        return peak, grids.total_photons(), active

    counts: dict[str, Any] = {"voxel_size_m": grids.voxel_size_m, "blocks": grids.n_blocks, **grid_memory_mb(grids)}
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="aurora-bake-stats") as side:
        reading = side.submit(statistics)
        tolerances, pruned = vdb.prune_thresholds(grids, PRUNE_LIGHT_FRACTION)
        peak_kr, photons, counts["active_voxels"] = reading.result()
    vdb.write_grids(path, grids, metadata, tolerances=tolerances, consume=True)
    seconds["write"] = time.perf_counter() - t0
    seconds["total"] = time.perf_counter() - t_start
    report(1.0, f"wrote {path}")
    return {
        "path": path,
        "beams": n_beams,
        "points": n_points,
        "voxel_size_m": counts["voxel_size_m"],
        "blocks": counts["blocks"],
        "active_voxels": counts["active_voxels"],
        "photons_per_s": {name: float(photons[i]) for i, name in enumerate(GRID_NAMES)},
        "peak_column_kR": {name: float(peak_kr[i]) for i, name in enumerate(GRID_NAMES)},
        "seconds": seconds,
        "grid_used_mb": counts["grid_used_mb"],
        "grid_capacity_mb": counts["grid_capacity_mb"],
        "pruned_light_fraction": {name: float(pruned[i]) for i, name in enumerate(GRID_NAMES)},
        "peak_rss_mb": peak_rss_mb(),
        "workers": info["workers"],
        "workers_peak_rss_mb": info["workers_peak_rss_mb"],
    }


def grid_memory_mb(grids: SparseGrids) -> dict[str, float]:
    """What the grids take, MB: ``grid_used_mb``, the pool's blocks in use (the shared zero block
    included) and the key tables, and ``grid_capacity_mb``, the pool as allocated (it grows ahead
    of use, :meth:`~physics.voxels.SparseGrids.reserve`) and the tables."""
    tables = grids.keys.nbytes + grids.slots.nbytes
    used = grids.pool_rows * BLOCK_VOXELS * grids.dtype.itemsize + tables
    return {"grid_used_mb": used / 1e6, "grid_capacity_mb": grids.nbytes / 1e6}


def bake_fitting(
    params: AuroraParams,
    path_for: Callable[[AuroraParams], str | os.PathLike],
    *,
    max_rungs: int = FALLBACK_RUNGS,
    memory_limit_mb: float = FIT_MEMORY_LIMIT_MB,
    progress: Callable[[float, str], None] | None = None,
    **kwargs: Any,
) -> tuple[AuroraParams, dict[str, Any]]:
    """:func:`bake`, stepping the voxel edge up the camera's ladder while the grids pass the limit.

    For voxels derived from a camera (:func:`physics.camera.voxel_size_for_camera`): a large frame
    asks for voxels whose grids need more than ``memory_limit_mb``. Each refusal
    (:class:`physics.voxels.GridMemoryError`, raised before the file is touched) is followed by a
    bake one quarter-octave rung coarser (:func:`physics.camera.coarser_voxel`), up to
    ``max_rungs`` rungs; the parameters and path of the bake that fits are returned. Field-aligned
    voxels at the camera's own along-field factor (:func:`physics.camera.along_field_for_voxel`) keep
    following it, so a rung past 362 m is not longer along B than the camera allows.

    Parameters
    ----------
    params
        The parameters asked for.
    path_for
        ``path_for(params)``: where the bake of those parameters goes (e.g. a cache keyed by
        their hash).
    max_rungs
        Most rungs to step up (≥ 0; 0: :func:`bake` alone).
    memory_limit_mb
        The grids' memory limit, MB (> 0; default :data:`FIT_MEMORY_LIMIT_MB`).
    progress
        As :func:`bake`'s; each attempt reports over the whole of [0, 1].
    **kwargs
        Passed on to :func:`bake` (``cancel``, ``workers``, ...).

    Returns
    -------
    tuple
        ``(params, stats)``: the parameters baked (``params`` itself when it fitted) and
        :func:`bake`'s stats, plus ``fallback``: ``None``, or a dict with ``voxel_size_m`` asked
        for, ``rungs`` stepped, ``refused`` (one message per refused voxel size) and ``message``
        (one sentence for the user, naming both voxel sizes and the limit).

    Raises
    ------
    physics.voxels.GridMemoryError
        When the voxel ``max_rungs`` rungs up still does not fit (its message names every voxel
        size tried).
    """
    from .camera import along_field_for_voxel, coarser_voxel
    from .params import with_overrides
    from .voxels import GridMemoryError

    if isinstance(max_rungs, bool) or not isinstance(max_rungs, int) or max_rungs < 0:
        raise ValueError(f"max_rungs = {max_rungs!r} is out of range; valid range: an integer >= 0")
    asked = float(params.grid.voxel_size_m)
    refused: list[str] = []
    current = params
    for rung in range(max_rungs + 1):
        try:
            stats = bake(current, path_for(current), progress=progress, memory_limit_mb=memory_limit_mb, **kwargs)
        except GridMemoryError as error:
            refused.append(str(error))
            voxel = float(current.grid.voxel_size_m)
            coarser = coarser_voxel(voxel, 1) if rung < max_rungs else voxel
            if coarser <= voxel:  # the last rung, or the ladder's top
                raise GridMemoryError(
                    f"voxel_size_m = {asked:g} m and {rung} coarser rung(s) up to {voxel:g} m all need more than "
                    f"the grids' memory limit of {memory_limit_mb:g} MB; use larger voxels "
                    "(more Voxel Pixels when they come from the camera) or a smaller frame"
                ) from error
            step: dict[str, Any] = {"grid.voxel_size_m": coarser}
            if current.grid.along_field is not None and current.grid.along_field == along_field_for_voxel(voxel):
                # the camera's own along-field factor follows the coarser voxel (physics.edits gives
                # the settings that baked voxel with it, so the bake loaded is the one they ask for)
                step["grid.along_field"] = along_field_for_voxel(coarser)
            current = with_overrides(current, step)
            if progress is not None:
                progress(0.0, f"{voxel:g} m voxels need more than {memory_limit_mb:g} MB: trying {coarser:.0f} m")
            continue
        stats["fallback"] = (
            None
            if rung == 0
            else {
                "voxel_size_m": asked,
                "rungs": rung,
                "refused": refused,
                "message": (
                    f"{asked:.0f} m voxels need more than the grids' memory limit of {memory_limit_mb:g} MB: "
                    f"baked at {float(current.grid.voxel_size_m):.0f} m ({rung} quarter-octave rung"
                    f"{'s' if rung != 1 else ''} coarser)"
                ),
            }
        )
        return current, stats
    raise AssertionError("unreachable")  # pragma: no cover
