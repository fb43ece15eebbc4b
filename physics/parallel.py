# SPDX-License-Identifier: GPL-3.0-or-later
"""Every core: a bake's beams split into fixed tasks, run in worker processes, merged in order.

The light of an aurora is a sum over blocks of beams, each block drawing from its own random
stream (:mod:`physics.beams`). A **task** is a fixed run of consecutive blocks of one sheet at
one instant (:data:`TASK_BLOCKS`, set by the parameters only); it walks its beams, turns them
into light and deposits them into grids of its own. The bake's grids are the sum of the task
grids, added **in task order** in float32. So the result depends on neither the number of
workers nor the order in which they finish: 1 and N workers give the same grids bit for bit.
With one worker the tasks run in the calling process, by the same code.

Workers are plain Python processes started with the interpreter running the bake
(:func:`worker_python`: ``sys.executable``, which is Blender's bundled Python inside Blender 2.91+
and the one that imported the ``bpy`` module otherwise; the bundled Python found under
``sys.prefix`` where ``sys.executable`` is the Blender program itself), importing this package by its folder, so they need neither bpy nor the add-on's package name.
They talk to the bake over their stdin/stdout pipes (pickled numpy arrays and plain values),
stay alive between bakes (a preview does not pay their start twice) and are killed when a bake is
cancelled, so cancelling takes no longer than the next poll (:data:`POLL_S`).

-   :func:`default_workers` : how many workers a bake uses by default.
-   :func:`worker_python` : the interpreter worker processes run.
-   :func:`make_tasks` : the tasks of a plan.
-   :func:`run_task` : one task, into its own :class:`~physics.voxels.SparseGrids`.
-   :func:`run` : all tasks of a plan, over ``workers`` processes, into one grid set.
-   :func:`map_ordered` : any other numpy work of this package (the aurora layer's chunks,
    :mod:`physics.forward`) over the same worker processes, results in submission order.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import importlib
import os
import pickle
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from . import beams as _beams
from .chemistry import line_photon_rates
from .spread import SpreadTable, deposit_spread
from .voxels import BLOCK_VOXELS, GridMemoryError, SparseGrids, field_aligned_frame

if TYPE_CHECKING:  # annotations only
    from .beams import EmissionChunk
    from .camera import View
    from .chemistry import EmissionModel
    from .resolve import Plan

__all__ = [
    "TASK_BLOCKS",
    "POLL_S",
    "MIN_PARALLEL_POINTS",
    "Task",
    "default_workers",
    "worker_python",
    "deposition_weights",
    "make_tasks",
    "run_task",
    "run",
    "map_ordered",
    "shutdown",
]

TASK_BLOCKS: int = 2
"""Blocks of beams per task (fixed, so the grids never depend on how the work is shared): about
2.6e5 padded steps, 0.1 s of one core, small enough to balance two to sixteen workers."""

POLL_S: float = 0.05
"""How often the bake checks ``cancel()`` while workers run, in seconds."""

MIN_PARALLEL_POINTS: float = 2.0e6
"""Below this many expected emission points a bake runs in its own process: starting workers
(~0.3 s the first time) costs more than they save (the preview)."""

_ROOT = str(Path(__file__).resolve().parent.parent)
"""The folder holding this ``physics`` package (the repository, or the installed extension)."""


def default_workers() -> int:
    """Workers a bake uses by default: ``AURORA_BAKE_WORKERS`` if set, else every CPU core."""
    text = os.environ.get("AURORA_BAKE_WORKERS", "").strip()
    if text:
        try:
            value = int(text)
        except ValueError:
            raise ValueError(f"AURORA_BAKE_WORKERS = {text!r} is not an integer; valid range [1, 256]") from None
        if not 1 <= value <= 256:
            raise ValueError(f"AURORA_BAKE_WORKERS = {value} is out of range; valid range [1, 256]")
        return value
    return max(1, os.cpu_count() or 1)


def worker_python() -> str:
    """Path of the Python interpreter that worker processes (these and the frame workers of
    :func:`physics.timeline.bake_sequence`) are started with.

    ``sys.executable`` when it is a Python: a plain interpreter, the one that imported the
    ``bpy`` module, or Blender's bundled Python (Blender 2.91+ sets ``sys.executable`` to it).
    Where it is the Blender program itself (older builds and some packagings; it would start a
    second Blender, not run ``-c``), the bundled interpreter of the running Python, found under
    ``sys.prefix`` (``<version>/python`` in a Blender install): ``bin/python3.X``, ``bin/python3``,
    ``bin/python``, ``bin/python.exe`` or ``python.exe``.

    Raises
    ------
    RuntimeError
        When no interpreter is found: a message saying so and that one worker (``workers=1``,
        ``AURORA_BAKE_WORKERS=1``) bakes without any.
    """
    exe = sys.executable or ""
    name = os.path.basename(exe).lower()
    if exe and not name.startswith("blender") and os.path.isfile(exe):
        return exe
    major, minor = sys.version_info[:2]
    candidates = [
        os.path.join(sys.prefix, "bin", f"python{major}.{minor}"),
        os.path.join(sys.prefix, "bin", f"python{major}"),
        os.path.join(sys.prefix, "bin", "python"),
        os.path.join(sys.prefix, "bin", "python.exe"),
        os.path.join(sys.prefix, "python.exe"),
    ]
    for candidate in candidates:
        if os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    raise RuntimeError(
        f"no Python interpreter to start bake workers with: sys.executable is {exe!r} and none of "
        f"{', '.join(candidates)} exists; bake with one worker (workers=1, AURORA_BAKE_WORKERS=1)"
    )


@dataclass(frozen=True)
class Task:
    """A fixed share of a bake: ``blocks`` (sheet index, block index) of instant ``instant``."""

    index: int
    instant: int
    blocks: tuple[tuple[int, int], ...]
    beams: int


def make_tasks(plan: Plan) -> list[Task]:
    """The tasks of a :class:`~physics.resolve.Plan`, in merge order (instant, sheet, block)."""
    tasks: list[Task] = []
    for instant, sheets in enumerate(plan.instants):
        for s, sp in enumerate(sheets):
            n_blocks = _beams.block_count(sp)
            for first in range(0, n_blocks, TASK_BLOCKS):
                blocks = tuple((s, b) for b in range(first, min(n_blocks, first + TASK_BLOCKS)))
                n = sum(min(sp.block_beams, sp.beams - b * sp.block_beams) for _, b in blocks)
                tasks.append(Task(len(tasks), instant, blocks, n))
    return tasks


@dataclass
class _Context:
    """What every task of one bake shares (built once per process)."""

    plan: Any
    model: Any
    deposit: str
    spread_table: Any
    spread_seed: int
    share: float
    grids: Any = None  # task grids, cleared and refilled by every task of this process
    view: Any = None  # physics.camera.View: only points it contains are deposited
    # The bake's grid limit, MB (None: none). A task's blocks are a subset of the merged grids'
    # blocks, so a task past the limit means the bake is past it too: refusing in the task stops a
    # worker from growing a grid that the merge would refuse anyway (16 GB were seen over 2 workers).
    memory_limit_mb: float | None = None


def deposition_weights(chunk: EmissionChunk, beam_offsets: np.ndarray, deposition: list) -> np.ndarray:
    """Per-point deposition weights (mean 1 per beam), from the sheet each point's beam belongs to."""
    if len(deposition) == 1:
        return deposition[0](chunk.altitude)
    sheet = np.searchsorted(beam_offsets, chunk.beam_id, side="right") - 1
    weights = np.empty(len(chunk))
    for index in np.unique(sheet):
        mask = sheet == index
        weights[mask] = deposition[index](chunk.altitude[mask])
    return weights


def run_task(
    ctx: _Context, task: Task, on_chunk: Callable[[float, int], None] | None = None
) -> tuple[SparseGrids, int, dict[str, float]]:
    """Walk one task's beams, turn them into light and deposit it into grids of its own.

    ``on_chunk(fraction of the task's beams done, points so far)``, if given, is called after
    every chunk (the in-process bake reports progress and polls ``cancel`` there).

    Returns the task's grids (``ctx.grids``, valid until the next task; held to the bake's
    memory limit, ``ctx.memory_limit_mb``, as the merge is), its number
    of emission points and its seconds (wall: ``simulate``, ``emission``, ``voxelize``; ``cpu``:
    the process's CPU time over the task).
    """
    plan = ctx.plan
    params = plan.params
    if ctx.grids is None:
        ctx.grids = SparseGrids(
            params.grid.voxel_size_m,
            deposit=ctx.deposit,
            frame=field_aligned_frame(plan.field, getattr(params.grid, "along_field", None) or 1.0),
            memory_limit_mb=ctx.memory_limit_mb,
        )
    grids = ctx.grids
    grids.clear()
    sheets = plan.instants[task.instant]
    beam_offsets, deposition = plan.beam_offsets(task.instant), plan.sheet_deposition(task.instant)
    seconds = {"simulate": 0.0, "emission": 0.0, "voxelize": 0.0, "cpu": 0.0}
    cpu0 = time.process_time()
    n_points = 0
    done = [0.0]

    def block_done(fraction: float) -> None:
        done[0] = fraction

    # Each round is one chunk (rounds are bounded by the block size), so the deposit order, and
    # with it the float32 rounding, is fixed by the task alone.
    chunks = _beams.walk(
        sheets,
        plan.descent,
        params.beams,
        params.seed,
        reuse=True,
        blocks=list(task.blocks),
        chunk_points=1 << 62,
        progress=block_done,
    )
    while True:
        t0 = time.perf_counter()
        chunk = next(chunks, None)
        t1 = time.perf_counter()
        seconds["simulate"] += t1 - t0
        if chunk is None:
            break
        if ctx.view is not None:
            keep = ctx.view.contains(chunk.position)
            if not keep.all():
                chunk = _beams.EmissionChunk(
                    **{f.name: getattr(chunk, f.name)[keep] for f in dataclasses.fields(_beams.EmissionChunk)}
                )
                if not len(chunk):
                    continue
        weights = deposition_weights(chunk, beam_offsets, deposition)
        power = chunk.power * (weights * ctx.share if ctx.share != 1.0 else weights)
        rates = line_photon_rates(chunk.altitude, power, ctx.model)
        t2 = time.perf_counter()
        if ctx.spread_table is not None:
            rates = deposit_spread(grids, chunk, rates, ctx.spread_table, ctx.spread_seed)
        grids.add(chunk.position, rates)
        seconds["emission"] += t2 - t1
        seconds["voxelize"] += time.perf_counter() - t2
        n_points += len(chunk)
        if on_chunk is not None:
            on_chunk(done[0], n_points)
    seconds["cpu"] = time.process_time() - cpu0
    return grids, n_points, seconds


# -- worker processes -----------------------------------------------------------------------

_BOOT = """
import sys
sys.path.insert(0, sys.argv[1])
from physics import parallel
parallel._serve(sys.stdin.buffer, sys.stdout.buffer)
"""


def _trim_heap() -> None:
    """Hand freed heap memory back to the system (glibc's ``malloc_trim``; nothing elsewhere).

    glibc keeps the pages of freed allocations below its (growing) mmap threshold: an idle worker
    kept ~400 MB of its walk's and deposits' freed arrays resident while the bake process wrote
    the file (bench/camera_fit.py at 1920 px), and the bake process its merge's.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # another C library (musl): nothing to trim
        pass


def _peak_rss_mb() -> float:
    """This worker's peak resident set size, MB. On Linux its own memory's high-water mark
    (``VmHWM``): ``ru_maxrss`` starts at the parent's peak there (it is kept across fork and
    exec), so a worker started by a large bake process would report that process's peak."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1e3
    except OSError:  # not Linux
        pass
    try:
        import resource
    except ImportError:  # pragma: no cover - Windows
        return 0.0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1e6 if sys.platform == "darwin" else peak / 1e3


def _serve(inp: IO[bytes], out: IO[bytes]) -> None:
    """A worker's loop: read (setup | task) messages, answer each task with its grids."""
    from .chemistry import EmissionModel
    from .params import AuroraParams
    from .resolve import resolve
    from .spread import SpreadTable

    ctx: _Context | None = None
    key = None
    while True:
        try:
            message = pickle.load(inp)
        except EOFError:
            return
        kind = message[0]
        if kind == "release":  # the bake is merged: give the task grids' pool back (no reply)
            if ctx is not None:
                ctx.grids = None
            _trim_heap()
            continue
        reply: tuple[Any, ...]
        try:
            if kind == "call":
                _, index, function, payload = message
                reply = ("result", index, _resolve(function)(payload))
            elif kind == "setup":
                (_, setup_key, params_dict, model_fields, deposit, spread_fields, spread_seed, share, view, limit) = (
                    message
                )
                if setup_key != key:
                    from .camera import View

                    params = AuroraParams.from_dict(params_dict)
                    model = EmissionModel(**model_fields)
                    table = SpreadTable(**spread_fields) if spread_fields is not None else None
                    ctx = _Context(
                        resolve(params, model),
                        model,
                        deposit,
                        table,
                        spread_seed,
                        share,
                        view=View.from_tuple(view) if view is not None else None,
                        memory_limit_mb=limit,
                    )
                    key = setup_key
                reply = ("ready",)
            else:
                _, task = message
                if ctx is None:
                    raise RuntimeError("a task came before any setup message")
                grids, n_points, seconds = run_task(ctx, Task(*task))
                # Views, not copies: pickle writes them out before the next task refills the grids
                # (a copy of a task's pool was the worker's largest allocation at fine voxels).
                reply = (
                    "done",
                    task[0],
                    (
                        grids.keys,
                        grids.slots,
                        grids.pool[: grids.pool_rows * BLOCK_VOXELS],
                        grids.n_points,
                        grids.input_photons,
                    ),
                    n_points,
                    seconds,
                    _peak_rss_mb(),
                )
        except GridMemoryError as error:  # bad input, not a failure: the bake re-raises it as such
            reply = ("memory", str(error))
        except Exception as error:  # report, never die silently
            reply = ("error", f"{type(error).__name__}: {error}")
        pickle.dump(reply, out, protocol=pickle.HIGHEST_PROTOCOL)
        out.flush()


def _resolve(function: str) -> Callable[[Any], Any]:
    """``"module:name"`` of this package (e.g. ``"forward:run_payload"``) as the function itself."""
    module, _, name = function.partition(":")
    return getattr(importlib.import_module(f"{__package__}.{module}"), name)


class _Worker:
    def __init__(self) -> None:
        self.replies: queue.Queue = queue.Queue()  # (worker, reply); a bake may swap in its own
        env = dict(os.environ)
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env[var] = "1"  # one core each: the workers are the parallelism
        env["AURORA_BAKE_WORKERS"] = "1"  # a worker never starts workers of its own
        # The parent's import path (inside Blender: its bundled site-packages with numpy).
        env["PYTHONPATH"] = os.pathsep.join([_ROOT, *[p for p in sys.path if p]])
        self.proc = subprocess.Popen(
            [worker_python(), "-c", _BOOT, _ROOT], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env
        )
        stdin, stdout = self.proc.stdin, self.proc.stdout
        assert stdin is not None and stdout is not None  # both are pipes (above)
        self.stdin: IO[bytes] = stdin
        self.stdout: IO[bytes] = stdout
        self.reader = threading.Thread(target=self._read, daemon=True, name="aurora-bake-worker-reader")
        self.reader.start()

    def _read(self) -> None:
        stream = self.stdout
        while True:
            try:
                reply = pickle.load(stream)
            except Exception:  # EOF or a killed worker
                self.replies.put((self, ("exit",)))
                return
            self.replies.put((self, reply))

    def send(self, message: object) -> None:
        pickle.dump(message, self.stdin, protocol=pickle.HIGHEST_PROTOCOL)
        self.stdin.flush()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover
            pass
        for stream in (self.stdin, self.stdout):
            try:
                stream.close()
            except OSError:  # pragma: no cover
                pass


_pool: list[_Worker] = []
_pool_lock = threading.Lock()
_use_lock = threading.Lock()
"""Held while a bake or a :func:`map_ordered` uses the workers (one user at a time: a layer render
started during a bake waits for it)."""


@contextlib.contextmanager
def _in_use(check_cancel: Callable[[], None]) -> Iterator[None]:
    """Hold :data:`_use_lock`, polling ``check_cancel`` while another user has the workers."""
    while not _use_lock.acquire(timeout=POLL_S):
        check_cancel()
    try:
        yield
    finally:
        _use_lock.release()


def shutdown() -> None:
    """Stop every worker process (at exit, and after a cancelled or failed bake)."""
    with _pool_lock:
        while _pool:
            _pool.pop().kill()


atexit.register(shutdown)


def _workers(n: int) -> list[_Worker]:
    with _pool_lock:
        _pool[:] = [w for w in _pool if w.alive()]
        while len(_pool) < n:
            _pool.append(_Worker())
        return _pool[:n]


def _fields(obj: Any) -> dict[str, Any]:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}


def _reserve_for(grids: SparseGrids, tasks: list[Task]) -> None:
    """After the first task's merge, room for the blocks of its instant's tasks at its rate (+10 %).

    Each task covers its own stretch of a sheet (:mod:`physics.beams` walks start points along the
    path), so blocks grow about linearly with the beams merged; one allocation then replaces the
    pool's doublings, each of which copied every block so far (0.7 s of the bake process's CPU at
    the camera voxel). Later exposure instants light about the same blocks again, so they are not
    counted; where they do need more, the pool grows as before. Room never used costs untouched
    address space only.
    """
    first = tasks[0]
    beams = sum(t.beams for t in tasks if t.instant == first.instant)
    if first.beams:
        grids.reserve(int(1.1 * grids.n_line_blocks * beams / first.beams) + 1)


def run(
    plan: Plan,
    grids: SparseGrids,
    *,
    model: EmissionModel | None,
    deposit: str,
    spread_table: SpreadTable | None,
    spread_seed: int,
    workers: int,
    progress: Callable[[float, int], None],
    check_cancel: Callable[[], None],
    view: View | None = None,
) -> tuple[int, dict[str, Any], float]:
    """Run every task of ``plan`` and add their grids into ``grids`` in task order.

    Parameters
    ----------
    workers
        Processes to use; 1 runs the tasks here. Either way the grids are the same bit for bit.
    progress
        ``progress(fraction of beams done, points so far)`` after every merged task.
    check_cancel
        Called between tasks and every :data:`POLL_S` while waiting; whatever it raises (a
        cancelled bake) stops the workers and propagates.
    view
        Optional :class:`physics.camera.View`: only the points inside it are deposited.

    Returns
    -------
    tuple
        Emission points, seconds (``simulate``, ``emission``, ``voxelize``, ``cpu`` summed over
        tasks; ``merge`` in this process; ``worker_cpu``: each worker's CPU seconds, a list) and
        the workers' largest peak RSS in MB (0 without workers). Summed CPU seconds measure
        the work where wall-clock time is distorted by other load on the machine.
    """
    tasks = make_tasks(plan)
    total_beams = sum(t.beams for t in tasks) or 1
    share = 1.0 / len(plan.times)
    # Seconds per stage (floats), and "worker_cpu": a list of floats.
    seconds: dict[str, Any] = {"simulate": 0.0, "emission": 0.0, "voxelize": 0.0, "cpu": 0.0, "merge": 0.0}
    done_beams = 0
    n_points = 0
    workers = max(1, min(int(workers), len(tasks)))
    if workers == 1:
        ctx = _Context(
            plan, model, deposit, spread_table, spread_seed, share, view=view, memory_limit_mb=grids.memory_limit_mb
        )
        for task in tasks:

            def on_chunk(fraction: float, points: int, task: Task = task) -> None:
                # Reads the running totals when called, i.e. during this task: late binding is meant.
                progress((done_beams + fraction * task.beams) / total_beams, n_points + points)  # noqa: B023
                check_cancel()

            part, n, secs = run_task(ctx, task, on_chunk)
            t0 = time.perf_counter()
            grids.merge(part)
            if task.index == 0:
                _reserve_for(grids, tasks)
            seconds["merge"] += time.perf_counter() - t0
            for k, v in secs.items():
                seconds[k] += v
            n_points += n
            done_beams += task.beams
            progress(done_beams / total_beams, n_points)
            check_cancel()
        seconds["worker_cpu"] = [seconds["cpu"]]
        return n_points, seconds, 0.0

    with _in_use(check_cancel):  # one user of the workers at a time
        worker_cpu: dict[int, float] = {}
        pool = _workers(workers)
        replies: queue.Queue = queue.Queue()
        for w in pool:
            w.replies = replies
        view_values = view.to_tuple() if view is not None else None
        setup = (
            "setup",
            plan.params.parameter_hash() + f"/{id(model)}/{deposit}/{spread_seed}/{share!r}/{view_values}",
            plan.params.to_dict(),
            _fields(model),
            deposit,
            _fields(spread_table) if spread_table is not None else None,
            spread_seed,
            share,
            view_values,
            grids.memory_limit_mb,
        )
        worker_peak = 0.0
        try:
            for w in pool:
                w.send(setup)
            for _ in pool:
                _expect(replies, "ready", check_cancel)
            # Largest first (then in task order): the last, partial task of a sheet then runs
            # beside full ones instead of after them (merges still go in task order).
            pending = sorted(tasks, key=lambda t: (t.beams, -t.index))
            results: dict[int, tuple] = {}
            next_merge = 0

            def feed(w: _Worker) -> None:
                if pending:
                    w.send(("task", dataclasses.astuple(pending.pop())))

            for w in pool:
                feed(w)
            while next_merge < len(tasks):
                while next_merge in results:
                    blocks, n, secs = results.pop(next_merge)
                    keys, slots, data, grid_points, photons = blocks
                    t0 = time.perf_counter()
                    grids.merge_blocks(keys, slots, data, n_points=grid_points, input_photons=photons)
                    if next_merge == 0:
                        _reserve_for(grids, tasks)
                    seconds["merge"] += time.perf_counter() - t0
                    for k, v in secs.items():
                        seconds[k] += v
                    n_points += n
                    done_beams += tasks[next_merge].beams
                    next_merge += 1
                    progress(done_beams / total_beams, n_points)
                    check_cancel()
                if next_merge >= len(tasks):
                    break
                check_cancel()
                try:
                    w, reply = replies.get(timeout=POLL_S)
                except queue.Empty:
                    continue
                if reply[0] == "done":
                    _, index, blocks, n, secs, peak = reply
                    worker_peak = max(worker_peak, peak)
                    worker_cpu[id(w)] = worker_cpu.get(id(w), 0.0) + secs["cpu"]
                    results[index] = (blocks, n, secs)
                    feed(w)
                elif reply[0] == "memory":
                    raise GridMemoryError(reply[1])
                elif reply[0] == "error":
                    raise RuntimeError(f"bake worker failed: {reply[1]}")
                else:
                    raise RuntimeError("a bake worker exited unexpectedly")
        except BaseException:
            shutdown()  # stop work in flight at once; the next bake starts fresh workers
            raise
        # Idle workers need no task grids: each held its largest task's pool (hundreds of MB at
        # camera voxels) beside the bake process while it wrote the file, and then until the next bake.
        for w in pool:
            w.send(("release",))
        _trim_heap()  # the replies and merge temporaries, before the write needs room for OpenVDB's copy
        seconds["worker_cpu"] = sorted(worker_cpu.values(), reverse=True)
        return n_points, seconds, worker_peak


def map_ordered(
    function: str,
    payloads: Iterable[Any],
    *,
    workers: int,
    check_cancel: Callable[[], None],
    in_flight: int = 2,
) -> Iterator[Any]:
    """Yield ``function(payload)`` for every payload, in the payloads' order, over worker processes.

    Parameters
    ----------
    function
        ``"module:name"`` of a function of this package (``"forward:run_payload"``). It and its
        payloads must pickle as plain values (numpy arrays, numbers, tuples, dicts): a worker
        imports this package as ``physics``, whatever its name in the calling process.
    workers
        Processes (the same ones the bake uses, kept alive between calls); 1 runs every call here.
    check_cancel
        Called between results and every :data:`POLL_S` while waiting; whatever it raises stops
        the workers (work in flight is dropped) and propagates.
    in_flight
        Payloads sent ahead per worker (bounds memory: at most ``in_flight × workers`` payloads
        and results exist at once).
    """
    call = _resolve(function)
    if workers <= 1:
        for payload in payloads:
            check_cancel()
            yield call(payload)
        return
    with _in_use(check_cancel):
        yield from _map_on_workers(function, payloads, int(workers), check_cancel, in_flight)


def _map_on_workers(
    function: str, payloads: Iterable[Any], workers: int, check_cancel: Callable[[], None], in_flight: int
) -> Iterator[Any]:
    pool = _workers(workers)
    replies: queue.Queue = queue.Queue()
    for w in pool:
        w.replies = replies
    source = iter(payloads)
    exhausted = False
    sent = 0
    next_out = 0
    results: dict[int, Any] = {}
    load = {id(w): 0 for w in pool}
    try:
        while True:
            for w in pool:  # top every worker up to its share of the work in flight
                while not exhausted and load[id(w)] < in_flight:
                    payload = next(source, _END)
                    if payload is _END:
                        exhausted = True
                        break
                    w.send(("call", sent, function, payload))
                    load[id(w)] += 1
                    sent += 1
            while next_out in results:
                value = results.pop(next_out)
                next_out += 1
                yield value
                check_cancel()
            if exhausted and next_out == sent:
                return
            check_cancel()
            try:
                w, reply = replies.get(timeout=POLL_S)
            except queue.Empty:
                continue
            if reply[0] == "result":
                results[reply[1]] = reply[2]
                load[id(w)] -= 1
            elif reply[0] == "error":
                raise RuntimeError(f"worker failed in {function}: {reply[1]}")
            else:
                raise RuntimeError(f"a worker exited unexpectedly in {function}")
    except BaseException:  # cancelled, failed, or the caller stopped early: drop the work in flight
        shutdown()
        raise


_END = object()


def _expect(replies: queue.Queue, kind: str, check_cancel: Callable[[], None]) -> None:
    while True:
        check_cancel()
        try:
            _, reply = replies.get(timeout=POLL_S)
        except queue.Empty:
            continue
        if reply[0] == kind:
            return
        if reply[0] == "error":
            raise RuntimeError(f"bake worker failed: {reply[1]}")
        raise RuntimeError("a bake worker exited unexpectedly")
