# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake an aurora: parameters → emission points → per-line sparse grids → one .vdb file.

The single code path that the add-on, ``scripts/render.py``, ``python -m physics`` and
the tests call (docs/architecture.md):

    :func:`physics.resolve.resolve` (the plan) → :func:`physics.beams.walk` (chunks)
    → :func:`physics.chemistry.line_photon_rates` → :func:`physics.spread.deposit_spread`
    → :meth:`physics.voxels.SparseGrids.add` → :func:`physics.vdb.write_grids`

-   :func:`bake` : run the chain, report progress, honour cancellation, return stats.
-   :class:`BakeCancelled` : raised when ``cancel()`` asks to stop; no file is touched.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from . import beams as _beams
from .constants import GRID_NAMES
from .deposition import DepositionWeights
from .atmosphere import resolve_atmosphere
from .chemistry import DEFAULT_MODEL, EmissionModel, line_photon_rates
from .resolve import resolve
from .spread import SPREAD_THRESHOLD, SpreadTable, deposit_spread
from .voxels import DEFAULT_MEMORY_LIMIT_MB, SparseGrids

__all__ = ["bake", "bake_grids", "BakeCancelled", "GRID_FORMAT_VERSION", "SPREAD_THRESHOLD"]

GRID_FORMAT_VERSION: int = 1
"""Version of the grid file layout (names, units, metadata keys) written by :func:`bake`."""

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


def _deposition_weights(chunk: Any, beam_offsets: np.ndarray, deposition: list[DepositionWeights]) -> np.ndarray:
    """Per-point deposition weights (mean 1 per beam), from the sheet each point's beam belongs to."""
    if len(deposition) == 1:
        return deposition[0](chunk.altitude)
    sheet = np.searchsorted(beam_offsets, chunk.beam_id, side="right") - 1
    weights = np.empty(len(chunk))
    for index in np.unique(sheet):
        mask = sheet == index
        weights[mask] = deposition[index](chunk.altitude[mask])
    return weights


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
) -> tuple[SparseGrids, dict[str, Any]]:
    """Simulate an aurora into in-memory grids: :func:`bake` without the file.

    For inspection and measurement (e.g. :mod:`physics.lineofsight` images of the grids);
    the arguments are :func:`bake`'s, ``progress`` fractions run over the whole of [0, 1].

    Returns
    -------
    tuple
        ``(grids, info)``: the :class:`~physics.voxels.SparseGrids` (unpruned) and a dict
        with ``beams``, ``points``, ``time_samples`` and ``seconds`` (``simulate``,
        ``emission``, ``voxelize``; ``write`` 0).

    Raises
    ------
    BakeCancelled
        If ``cancel()`` returned true (with ``cancelled_message``).
    """

    report, check_cancel = _reporter(progress), _canceller(cancel, cancelled_message)

    plan = resolve(params, model)
    n_beams = plan.n_beams
    atmosphere_table = resolve_atmosphere(model.atmosphere)
    grids = SparseGrids(params.grid.voxel_size_m, deposit=deposit, memory_limit_mb=memory_limit_mb)
    spread_table = SpreadTable.build(atmosphere_table) if spread and params.grid.spread else None
    spread_seed = int(np.random.SeedSequence(params.seed, spawn_key=(_SPAWN_SPREAD,)).generate_state(1)[0])
    seconds = {"simulate": 0.0, "emission": 0.0, "voxelize": 0.0, "write": 0.0}
    done = [0.0]

    def beam_progress(fraction: float) -> None:
        done[0] = fraction

    kwargs: dict[str, Any] = {"progress": beam_progress}
    if chunk_points is not None:
        kwargs["chunk_points"] = chunk_points
    # Exposure blur (seed §4.3): the grid is the mean of the aurora at instants across the shutter.
    times = plan.times
    share = 1.0 / len(times)
    report(0.0, f"simulating {n_beams} beams" + (f" at {len(times)} instants" if len(times) > 1 else ""))
    check_cancel()
    n_points = 0
    for sample, sheets in enumerate(plan.instants):
        beam_offsets, deposition = plan.beam_offsets(sample), plan.sheet_deposition(sample)
        # Each chunk is used at once, so the walk may write the next round into the same arrays.
        chunks = _beams.walk(sheets, plan.descent, params.beams, params.seed, reuse=True, **kwargs)
        while True:
            t0 = time.perf_counter()
            chunk = next(chunks, None)
            t1 = time.perf_counter()
            seconds["simulate"] += t1 - t0
            if chunk is None:
                break
            weights = _deposition_weights(chunk, beam_offsets, deposition)
            rates = line_photon_rates(chunk.altitude, chunk.power * (weights * share if share != 1.0 else weights),
                                      model)
            t2 = time.perf_counter()
            if spread_table is not None:
                rates = deposit_spread(grids, chunk, rates, spread_table, spread_seed)
            grids.add(chunk.position, rates)
            t3 = time.perf_counter()
            seconds["emission"] += t2 - t1
            seconds["voxelize"] += t3 - t2
            n_points += len(chunk)
            fraction = (sample + done[0]) * share
            report(fraction, f"{n_points} emission points, {grids.n_blocks} blocks")
            check_cancel()

    return grids, {"beams": n_beams, "points": n_points, "time_samples": len(times), "seconds": seconds}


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
        Upper bound on points per chunk (memory bound); the grids do not depend on it
        beyond float32 rounding. Default: :data:`physics.beams.DEFAULT_CHUNK_POINTS`.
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

    Returns
    -------
    dict
        ``path``; ``beams``; ``points``; ``voxel_size_m``; ``active_voxels`` and
        ``photons_per_s`` (dicts by grid name, before pruning); ``pruned_light_fraction``
        (share of each line's light left out of the file by :data:`PRUNE_LIGHT_FRACTION`); ``peak_column_kR`` (brightest vertical
        column per grid, kR); ``seconds`` (``simulate``, ``emission``, ``voxelize``,
        ``write``, ``total``); ``blocks``; ``grid_memory_mb``; ``peak_rss_mb`` (``None``
        where unavailable).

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
    grids, info = bake_grids(params, progress=lambda f, m: report(f * (1.0 - _WRITE_SHARE), m), cancel=cancel,
                             model=model, deposit=deposit, chunk_points=chunk_points, spread=spread,
                             cancelled_message=cancelled, memory_limit_mb=memory_limit_mb)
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
    t0 = time.perf_counter()
    tolerances, pruned = vdb.prune_thresholds(grids, PRUNE_LIGHT_FRACTION)
    vdb.write_grids(path, grids, metadata, tolerances=tolerances)
    seconds["write"] = time.perf_counter() - t0
    seconds["total"] = time.perf_counter() - t_start
    report(1.0, f"wrote {path}")

    _, columns = grids.vertical_columns_rayleigh()
    peak_kr = columns.max(axis=0) / 1e3 if columns.shape[0] else np.zeros(len(GRID_NAMES))
    photons = grids.total_photons()
    return {
        "path": path,
        "beams": n_beams,
        "points": n_points,
        "voxel_size_m": grids.voxel_size_m,
        "blocks": grids.n_blocks,
        "active_voxels": {name: grids.active_voxel_count(i) for i, name in enumerate(GRID_NAMES)},
        "photons_per_s": {name: float(photons[i]) for i, name in enumerate(GRID_NAMES)},
        "peak_column_kR": {name: float(peak_kr[i]) for i, name in enumerate(GRID_NAMES)},
        "seconds": seconds,
        "grid_memory_mb": grids.nbytes / 1e6,
        "pruned_light_fraction": {name: float(pruned[i]) for i, name in enumerate(GRID_NAMES)},
        "peak_rss_mb": peak_rss_mb(),
    }
