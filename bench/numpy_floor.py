# SPDX-License-Identifier: GPL-3.0-or-later
"""The numpy floor of the end-to-end engine: what one core can reach without a compiled kernel.

Usage: ``python bench/numpy_floor.py [--preset folded_curtain]`` (``make bench``; ~5 s on one
core of this 2-core machine).

What it shows
-------------
Issue 3 asks for >= 30 M emission points per second per core end to end (simulate + light +
voxelize), i.e. <= 33.3 ns per point. In numpy every pass over an array costs time per
element, so a chain that needs K_k passes of a primitive of cost c_k per point cannot run
faster than 1 / sum(K_k c_k). The script

1. times, on one core (OMP/OPENBLAS/MKL threads = 1), the primitive passes the engine cannot
   avoid, on arrays of the engine's sizes and dtypes: raw random bits
   (``Generator(SFC64).bit_generator.random_raw``, one walk round's 263 x 249 draws), an
   in-place multiply (float64 and float32, one round's 131k elements), a row-wise cumulative
   sum (int32 and complex64 over the (beams, steps) round), a gather (``np.take`` from a
   4096-entry table), a scatter-add (``np.add.at`` of the real 8 x 2^15 corner indices of
   one deposit batch of the preset into its real sparse pool, float32), ``np.bincount`` with
   weights into a pool-sized array and folded into the pool (one round's 8 corners x 3 lines,
   3.1 M elements), sqrt and a float64 -> int64 cast. Each is the best of several timings;
   ``np.add.at`` flips between ~1.8 and ~4 ns per element for the very same call on this
   machine and is taken at its fastest;
2. counts the passes of each kind one emission point needs in the current code and in a
   minimal numpy implementation of the same model, with the trilinear (cloud-in-cell, the
   default) and the nearest deposit;
3. prints a table (primitive, size, ns/element, passes per point and ns per point for the
   current code and both minimal chains), the floors in M points/s that the minimal counts
   imply, and beside them measured figures: the chain of ``bench/speed.py`` (``_grid_chain``,
   what ``make bench`` reports as simulate+emission+voxelize), the same engine calls without
   its statistics, with the nearest deposit, simulate alone, and the two minimal chains
   written out in numpy (:class:`MinimalSketch`, a timing sketch that follows the minimal
   pass lists on the engine's round shape; its photon conservation is checked every run).
   "modelled" beside a measured row is its pass count times the table's costs: the gap says
   how optimistic in-cache, same-dtype primitive costs are.

How the counts were obtained
----------------------------
By reading, line by line, ``physics/beams.py`` ``_BlockWalk`` (``walk_items``, ``WALK_CONT``,
``WALK_COMPACT``), ``physics/deposition.py`` ``DepositionWeights.__call__`` and
``physics/emission.py`` ``line_photon_rates`` (``LIGHT``), and ``physics/voxels.py``
``SparseGrids.add`` / ``physics.scatter`` ``deposit`` / ``add_trilinear`` / ``scatter`` (``VOXEL_ADD``,
``DARK``, ``TRILINEAR``, ``ODD``, ``NEAREST``); every entry names the statement it counts.
Conventions: a pass over 8-byte data (float64, int64, intp, complex64) is one "elementwise
f64" pass, over 4-byte or smaller data (float32, int32, uint32, bool, int8) one "elementwise
f32" pass, whatever the operation; a reduction (min, max, sum, all, any, count_nonzero,
argmin, flatnonzero) is one elementwise pass over its input; ``einsum`` of three coordinates
three f64 passes; fancy and boolean-mask indexing, indexed assignment and ``np.repeat``
gathers. Per-beam and per-block work (hundreds of elements per round) is left out. The walk's
entries are per *padded* step; the padded steps, continuation-round steps and compacted points
per emitted point, the share of points on the trilinear "odd" path (spill on 2-3 axes) and
of dark points come from one instrumented run of the preset, which wraps
``physics.beams._block_rng`` and ``_Outputs.get`` and ``SparseGrids.add`` /
``physics.scatter.add_trilinear`` / ``scatter`` in this process only (nothing in ``physics/`` changes).

The minimal chains (``MIN_COMMON`` + ``MIN_TRILINEAR`` / ``MIN_NEAREST``) are generous lower
bounds, not designs: 32 random bits per step split into xi and azimuth (2 passes), one
cumulative sum for t and one (complex) for the lateral walk, sin(theta) linear in t, the
cos(theta) correction folded into L (first order), coordinates computed directly in voxel
units (no scaling pass in the voxelizer), the altitude from |Q| (3 passes + sqrt), one
pre-multiplied deposition x yield table per line read at the nearest node with clipped
indices (no masks, no interpolation), one pool address per point from 3 casts, 4 integer
passes and 1 gather (block lookup), the trilinear corners' spill into neighbour blocks free
(e.g. blocks with a ghost apron, so a corner is a constant offset applied by slicing the
pool), and the unavoidable 8 corners x 3 lines (trilinear) or 3 lines (nearest) of
scatter-add, each fed by one product pass. Anything a real implementation adds makes it
slower, so the floors are upper bounds on what pure numpy reaches on this machine. The scatter
takes the faster of ``np.add.at`` and ``np.bincount`` (+ one index pass per element for
bincount, which needs explicit indices).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from physics import beams  # noqa: E402
from physics.deposition import DepositionWeights  # noqa: E402
from physics.emission import line_photon_rates  # noqa: E402
from physics.params import load_preset  # noqa: E402
from physics.voxels import SparseGrids  # noqa: E402
from physics import scatter as scatter_kernels  # noqa: E402
from speed import _grid_chain  # noqa: E402

TARGET = 30e6  # emission points per second per core (issue 3)

# ---------------------------------------------------------------- primitive passes

PRIMITIVES = {
    # key: label
    "raw": "random_raw (uint64)",
    "ew64": "elementwise f64 (mul in place)",
    "ew32": "elementwise f32 (mul in place)",
    "cs32": "cumsum rows int32",
    "csc64": "cumsum rows complex64",
    "gather": "gather np.take (4096 table)",
    "scatter": "scatter np.add.at (pool f32)",
    "bincount": "bincount weights+fold (pool)",
    "sqrt": "sqrt f64",
    "cast": "cast f64->int64 (astype)",
}


def _ns_per_element(fn, n: int, repeat: int = 5, number: int = 10) -> float:
    """Best of ``repeat`` timings of ``number`` calls of ``fn``, in ns per element of n."""
    fn()
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best / n * 1e9


def measure_primitives(rows: int, steps: int, flat: np.ndarray, pool: np.ndarray, pool_len: int,
                       bincount_idx: np.ndarray) -> dict[str, tuple[int, float]]:
    """ns per element of each primitive, with the element count it was timed on."""
    rng = np.random.default_rng(0)
    n = rows * steps  # one walk round / one chunk of points
    f64 = rng.random(n) + 1.0
    f32 = f64.astype(np.float32)
    ints = rng.integers(0, 1 << 20, (rows, steps), dtype=np.int32)
    cplx = (rng.random((rows, steps)) + 1j * rng.random((rows, steps))).astype(np.complex64)
    out32 = np.empty_like(ints)
    outc = np.empty_like(cplx)
    table = rng.random(4096)
    idx = rng.integers(0, 4096, n).astype(np.intp)
    gathered = np.empty(n)
    bits = np.random.Generator(np.random.SFC64(1)).bit_generator
    raw_shape = (rows, steps // 2)
    one64, one32 = 1.0, np.float32(1.0)
    values = rng.random(flat.shape[0]).astype(np.float32)
    weights = rng.random(bincount_idx.shape[0])

    def fold_bincount():
        np.add(pool[:pool_len], np.bincount(bincount_idx, weights, minlength=pool_len), out=pool[:pool_len],
               casting="unsafe")

    at_calls = [_ns_per_element(lambda: np.add.at(pool, flat, values), flat.shape[0], repeat=1, number=1)
                 for _ in range(100)]
    res = {
        "raw": (raw_shape[0] * raw_shape[1], _ns_per_element(lambda: bits.random_raw(raw_shape),
                                                             raw_shape[0] * raw_shape[1])),
        "ew64": (n, _ns_per_element(lambda: np.multiply(f64, one64, out=f64), n)),
        "ew32": (n, _ns_per_element(lambda: np.multiply(f32, one32, out=f32), n)),
        "cs32": (n, _ns_per_element(lambda: np.cumsum(ints, axis=1, out=out32), n)),
        "csc64": (n, _ns_per_element(lambda: np.cumsum(cplx, axis=1, out=outc), n)),
        "gather": (n, _ns_per_element(lambda: np.take(table, idx, out=gathered, mode="clip"), n)),
        # np.add.at on this machine flips between ~1.8 and ~4 ns per element for the very same
        # call and data (a machine effect, not numpy's): the fastest of many single calls, as a
        # floor wants; the median is kept for the notes.
        "scatter": (flat.shape[0], min(at_calls)),
        "bincount": (bincount_idx.shape[0], _ns_per_element(fold_bincount, bincount_idx.shape[0],
                                                            repeat=3, number=1)),
        "sqrt": (n, _ns_per_element(lambda: np.sqrt(f64, out=f64), n)),
        "cast": (n, _ns_per_element(lambda: f64.astype(np.int64), n)),
    }
    pool[:] = 0.0
    res["scatter_median"] = (flat.shape[0], float(np.median(at_calls)))
    return res


# ---------------------------------------------------------------- pass counts, current code
# (primitive, passes, statement). Per padded step of a walk round unless said otherwise.

def walk_items(n_poly: int) -> list[tuple[str, float, str]]:
    """physics/beams.py _BlockWalk, every round, per padded step (n_poly: c(t) series terms)."""
    return [
        ("raw", 0.5, "random_raw((na, S // 2)): one 64-bit draw per two steps"),
        ("ew64", 1, "az = bitwise_and(k, mask12, out=intp)"),
        ("ew32", 2, "k >>= sh; k |= one"),
        ("cs32", 1, "cs = cumsum(k, axis=1)"),
        ("ew64", 1, "power = multiply(k, p_unit)"),
        ("ew32", 1, "t32 = multiply(cs, unit32, dtype=f32)"),
        ("ew64", 1, "s = multiply(cs, s_unit)"),
        ("ew32", 8, "w = t32*-dalpha; += alpha; c = w*w; *= -1/6; += 1; w *= c; *= lat_unit; *= k"),
        ("gather", 1, "lat = take(table, az)"),
        ("ew32", 2, "lat.real *= w; lat.imag *= w"),
        ("csc64", 1, "lab = cumsum(lat, axis=1)"),
        ("ew32", 2 * n_poly, f"c(t) Horner over {n_poly} terms: multiply, (+=, *=) per term, c *= L32"),
        ("ew64", 1, "s -= c"),
        ("ew64", 6, "two lateral axes: multiply(s, d[j]); += q0; += l"),
        ("ew32", 3, "lp = la*ka; c = lb*kb; lp += c"),
        ("ew64", 3, "third axis: multiply(s, d[ip]); += q0; += lp"),
        ("ew64", 3, "h = einsum('ijk,ijk->jk', pos, pos)"),
        ("sqrt", 1, "sqrt(h)"),
        ("ew64", 2, "h -= R; pos[2] -= R"),
        ("ew64", 1, "bid broadcast fill (full rounds)"),
        ("ew32", 1, "energy fill (_Outputs.get)"),
        ("ew64", 2, "h.min(), h.max()"),
    ]


WALK_CONT = [  # per padded step of continuation rounds (not the first round of a block)
    ("ew64", 1, "cs += cs_carry"),
    ("ew64", 1, "lab += uv_carry"),
    ("gather", 1, "cs[part] (rows of finishing beams)"),
    ("ew64", 1, "cs[part] <= thr"),
    ("ew32", 1, "count_nonzero(...)"),
]

WALK_COMPACT = [  # per emitted point of a round where beams finish (padded -> compact)
    ("gather", 1, "idx = repeat(shift, n)"),
    ("ew64", 2, "arange(m); idx += arange"),
    ("gather", 6, "take pos[0..2], h, t, power by idx"),
    ("gather", 1, "bid = repeat(bid0 + active, n)"),
]

LIGHT = [  # per point: physics/deposition.py DepositionWeights.__call__ + physics/emission.py line_photon_rates
    ("ew64", 3, "dep: (h - bottom) / step; rint"),
    ("ew64", 3, "dep: isfinite(index); index >= 0; index < size"),
    ("ew32", 2, "dep: & ; &"),
    ("ew64", 1, "dep: out = zeros(N)"),
    ("gather", 1, "dep: index[valid]"),
    ("cast", 1, "dep: .astype(int64)"),
    ("gather", 2, "dep: table[...]; out[valid] = ..."),
    ("ew64", 1, "chain: power * dep(h)"),
    ("ew64", 2, "lpr: isfinite(p); p.min()"),
    ("ew32", 1, "lpr: .all()"),
    ("ew64", 2, "lpr: f = (z - z0) * (1/step)"),
    ("ew64", 2, "lpr: f >= 0; f <= n - 1"),
    ("ew32", 1, "lpr: &"),
    ("ew64", 2, "lpr: where(inside, p, 0); where(inside, f, 0)"),
    ("cast", 1, "lpr: f.astype(intp)"),
    ("ew64", 2, "lpr: minimum(i, n - 2); w = f - i"),
    ("gather", 6, "lpr: 3 lines x base.take(i), slope.take(i)"),
    ("ew64", 12, "lpr: 3 lines x (slope*w; v += ; v *= p; out[line] = v)"),
]

VOXEL_ADD = [  # per point: SparseGrids.add and _deposit, either deposit
    ("ew64", 3, "add: totals = ph.sum(axis=0)"),
    ("ew64", 3, "add: ph >= 0"),
    ("ew32", 3, "add: .all()"),
    ("ew64", 3, "add: u = pos.T * (1/voxel)"),
    ("ew64", 4, "add: phT.sum(axis=0) == 0"),
    ("ew32", 3, "add: dark.any(); argmin(dark); flatnonzero(dark)"),
    ("ew64", 3, "add: u += offset"),
    ("ew64", 6, "add: _check_range u.min(), u.max()"),
    ("cast", 3, "_deposit: vox = u.astype(int64)"),
    ("ew64", 3, "_deposit: blk = vox >> 3"),
    ("ew64", 4, "_deposit: key = blk0 << 42; |= blk1 << 21; |= blk2"),
    ("ew64", 3, "_deposit: vox &= 7"),
    ("ew64", 1, "_compact: not_equal(key[1:], key[:-1])"),
    ("ew32", 1, "_compact: flatnonzero(change)"),
    ("gather", 1, "_compact: repeat(inv, runs)"),
    ("ew64", 3, "_deposit: phT.astype(float32)"),
]

DARK = [("gather", 3, "add: u[:, dark] = u[:, lit]")]  # per dark point

TRILINEAR = [  # per point: _deposit (trilinear) + _add_trilinear + _scatter
    ("ew64", 3, "_deposit: u -= vox"),
    ("ew64", 3, "edge = loc == 7"),
    ("ew64", 3, "frac > 0"),
    ("ew32", 11, "spill = edge & ...; spill, edge bit packing (2 x 2 shifts + 2 ors)"),
    ("ew64", 1, "bid <<= 3"),
    ("ew64", 1, "seen[bid | spill]: the or"),
    ("gather", 1, "seen[...] = True"),
    ("ew64", 1, "jump[bid | spill]: the or"),
    ("gather", 1, "d = jump[...]"),
    ("gather", 1, "flat0 = table[bid]"),
    ("ew64", 5, "flat0 += loc0 << 6; += loc1 << 3; += loc2"),
    ("ew32", 3, "spill == 4, == 2, == 1"),
    ("ew64", 5, "x1 = flat0 + where(..); dy = where(..); z1 = where(..); z1 += 1"),
    ("ew64", 10, "corners: flat0 + dy, x1 + dy; 8 x np.add(.., out=flat[c])"),
    ("ew32", 6, "odd = flatnonzero(((spill & (spill - 1)) != 0) | (edge != spill))"),
    ("ew64", 6, "g = 1 - frac (f32 out); f = frac.astype(f32)"),
    ("ew32", 12, "wxy (4 products), w (8 products)"),
    ("ew32", 24, "_scatter: 3 lines x multiply(w, phT[line]) over 8 corners"),
    ("scatter", 24, "_scatter: 3 lines x np.add.at over 8 corners"),
]

ODD = [  # per point that spills on 2-3 axes (or sits on a face with a zero fraction)
    ("gather", 5, "b_o, s_o, lx, ly, lz = [...][odd]"),
    ("ew64", 10, "x1, lx, y1, ly, z1 wraps and shifts"),
    ("ew32", 8, "8 corners: s_o & c"),
    ("ew64", 32, "8 corners: b_o + ..; row += xs, ys, zs"),
    ("gather", 16, "8 corners: table[...]; flat[c, odd] = row"),
]

NEAREST = [  # per point: _deposit (nearest) + _scatter
    ("gather", 1, "flat = slots[bid]"),
    ("ew64", 5, "flat += vox0 << 6; += vox1 << 3; += vox2"),
    ("scatter", 3, "_scatter: 3 lines x np.add.at(values = phT[line])"),
]

# ---------------------------------------------------------------- pass counts, minimal numpy chain

MIN_COMMON = [  # simulate + light, per point
    ("raw", 0.5, "32 random bits per step (20-bit xi + 12-bit azimuth), as the code draws"),
    ("ew64", 1, "azimuth = k & 4095, written as intp (np.take's index type)"),
    ("ew32", 1, "xi = k >> 12 (in place)"),
    ("cs32", 1, "t: running sum of xi along the beam"),
    ("gather", 1, "azimuth -> (cos psi, sin psi) table"),
    ("ew32", 3, "lateral step L dt xi sin(theta(t)), sin linear in t: (a + b cs) * xi"),
    ("ew32", 2, "scale the azimuth vector (real, imag)"),
    ("csc64", 1, "lateral walk: running sum of the steps"),
    ("ew64", 1, "along the field s = L t (cos theta correction folded into L)"),
    ("ew64", 6, "2 lateral world axes: s d_j + q0_j + l_j, in voxel units, offset folded"),
    ("ew32", 3, "3rd axis' lateral part from l.d = 0: ka la + kb lb"),
    ("ew64", 3, "3rd world axis: s d + q0 + l"),
    ("ew64", 3, "|Q|^2 (einsum over 3 coordinates)"),
    ("sqrt", 1, "|Q| (altitude = |Q| - R, R folded into the table offset)"),
    ("ew64", 1, "power per point: k x per-beam constant"),
    ("ew64", 2, "altitude-table index: scale + offset"),
    ("cast", 1, "index -> int (nearest node)"),
    ("gather", 3, "one deposition x yield table per line, take(mode='clip'), zero-padded ends"),
    ("cast", 3, "voxel indices floor(x), floor(y), floor(z)"),
    ("ew64", 4, "combine the 3 indices into one pool address (2 multiply + 2 add)"),
    ("gather", 1, "block -> pool slot (one lookup)"),
]

MIN_TRILINEAR = [  # + per point
    ("ew64", 3, "fractions f = x - floor(x)"),
    ("ew32", 3, "g = 1 - f"),
    ("ew32", 4, "y-z corner weights (4 products)"),
    ("ew32", 2, "power x f_x, power x g_x"),
    ("ew32", 6, "x 3 line weights"),
    ("ew32", 24, "value of each (line, corner): 3 x 8 products"),
    ("scatter", 24, "np.add.at, 3 lines x 8 corners (corner = pool slice, no index pass)"),
]

MIN_NEAREST = [  # + per point
    ("ew64", 3, "photons per line = table value x power"),
    ("scatter", 3, "np.add.at, 3 lines"),
]


def _per_point(groups: list[tuple[list, float]]) -> dict[str, float]:
    """Passes per point by primitive from (items, occurrences per point) groups."""
    out = {k: 0.0 for k in PRIMITIVES}
    for items, scale in groups:
        for key, count, _ in items:
            out[key] += count * scale
    return out


def _ns(counts: dict[str, float], ns: dict[str, float]) -> float:
    return sum(counts[k] * ns[k] for k in counts)


def _with_bincount(counts: dict[str, float]) -> dict[str, float]:
    """The same chain with every np.add.at element done by bincount (+ one index pass)."""
    c = dict(counts)
    c["bincount"] += c["scatter"]
    c["ew64"] += c["scatter"]
    c["scatter"] = 0.0
    return c


# ---------------------------------------------------------------- instrumented run

@contextmanager
def _patched(obj, name, wrapper):
    original = getattr(obj, name)
    setattr(obj, name, wrapper(original))
    try:
        yield
    finally:
        setattr(obj, name, original)


class _CountingRng:
    """A Generator stand-in recording the (beams, steps/2) shape of every raw draw."""

    def __init__(self, gen, rounds):
        self._gen, self._rounds, self._first = gen, rounds, True
        self.bit_generator = self

    def random(self, *args, **kwargs):
        return self._gen.random(*args, **kwargs)

    def random_raw(self, size):
        self._rounds.append({"padded": 2 * size[0] * size[1], "first": self._first, "m": 0})
        self._first = False
        return self._gen.bit_generator.random_raw(size)


def instrumented_run(params, max_capture: int):
    """One trilinear chain with counters; returns occurrence rates and captured scatter indices."""
    rounds, flats, stat = [], [], {"odd": 0, "dark": 0, "deposited": 0}

    def rng_wrap(orig):
        return lambda *a, **k: _CountingRng(orig(*a, **k), rounds)

    def get_wrap(orig):
        def get(self, n, energy):
            rounds[-1]["m"] = n
            return orig(self, n, energy)
        return get

    def add_wrap(orig):
        def add(self, position_m, photons_per_s, deposit=None):
            stat["dark"] += int(np.count_nonzero(np.asarray(photons_per_s).sum(axis=1) == 0.0))
            return orig(self, position_m, photons_per_s, deposit)
        return add

    def tri_wrap(orig):
        def tri(grids, ukeys, bid, loc, frac, phT):
            edge = (loc == 7).view(np.int8)
            spill = edge & (frac > 0.0).view(np.int8)
            spill = (spill[0] << 2) | (spill[1] << 1) | spill[2]
            edge = (edge[0] << 2) | (edge[1] << 1) | edge[2]
            stat["odd"] += int(np.count_nonzero(((spill & (spill - 1)) != 0) | (edge != spill)))
            stat["deposited"] += bid.shape[0]
            return orig(grids, ukeys, bid, loc, frac, phT)
        return tri

    def scatter_wrap(orig):
        def scatter(grids, flat, phT, w=None):
            if sum(f.shape[0] for f in flats) < max_capture:
                flats.append(flat.copy())
            return orig(grids, flat, phT, w)
        return scatter

    _, plans = beams.plan(params)
    sheet = params.sheets[0]
    dep = DepositionWeights.build(plans[0].energy_kev, 1e3 * sheet.bottom_km, 1e3 * sheet.top_km)
    grids = SparseGrids(params.grid.voxel_size_m)
    n = 0
    with _patched(beams, "_block_rng", rng_wrap), _patched(beams._Outputs, "get", get_wrap), \
            _patched(SparseGrids, "add", add_wrap), _patched(scatter_kernels, "add_trilinear", tri_wrap), \
            _patched(scatter_kernels, "scatter", scatter_wrap):
        for c in beams.simulate(params, chunk_points=1 << 40):
            n += len(c)
            grids.add(c.position, line_photon_rates(c.altitude, c.power * dep(c.altitude)))
    rates = {
        "padded": sum(r["padded"] for r in rounds) / n,
        "cont": sum(r["padded"] for r in rounds if not r["first"]) / n,
        "compact": sum(r["m"] for r in rounds if r["m"] < r["padded"]) / n,
        "odd": stat["odd"] / max(stat["deposited"], 1),
        "dark": stat["dark"] / n,
    }
    return rates, flats, grids


# ---------------------------------------------------------------- the minimal chains, written out

class MinimalSketch:
    """MIN_COMMON + MIN_NEAREST / MIN_TRILINEAR as straight numpy, timed on the engine's round shape.

    A timing sketch, not an implementation: the preset's field direction, path length, dt,
    loss cone and steps per round, slabs of whole beams of ~2^15 points side by side along x
    like a sheet, every round full (no continuation rounds, compaction, dark points, range
    checks or validation), made-up light tables; :meth:`check` confirms that the pool receives
    exactly the photons the points carry. Differences from the pass list: a dense pool over the
    points' bounding box replaces the block lookup (1 gather fewer) and z is shifted once to
    index it (1 pass more).
    """

    def __init__(self, params, rows: int | None = None) -> None:
        d, plans = beams.plan(params)
        sp = plans[0]
        # Slabs of ~2^15 points (whole beams: the cumulative sums run along rows) keep the
        # temporaries in cache; measured fastest of 16-263 rows for both deposits.
        self.R, self.S = rows or max(1, round(2**15 / sp.steps_per_round)), sp.steps_per_round
        R, S = self.R, self.S
        inv = 1.0 / params.grid.voxel_size_m
        unit = sp.dt * 2.0 ** -20  # t per unit of the 20-bit xi (mean 1/2)
        L = float(np.median(sp.L)) * inv  # voxel units
        alpha = math.radians(params.beams.loss_cone_deg)
        dalpha = math.radians(params.beams.loss_cone_decrease_deg)
        self.d, self.ip, self.ia, self.ib, self.table, self.ka, self.kb = beams._lateral_frame(d)
        f32 = np.float32
        self.s_row = np.full((R, 1), L * unit)
        self.a_row = np.full((R, 1), L * unit * alpha, f32)  # lateral step ~ (alpha - t dalpha) L unit xi
        self.b_row = np.full((R, 1), -L * unit * dalpha * unit, f32)
        self.p_row = np.full((R, 1), 1e-3 * unit)
        rng = np.random.default_rng(0)
        self.q0 = np.stack([0.5 * np.arange(R), 1.5 * rng.random(R),
                            np.full(R, (beams.EARTH_RADIUS + 1e3 * params.sheets[0].top_km) * inv)])[:, :, None]
        dz = 100.0  # light tables: 100 m nodes from the ground to 1000 km, zero-padded ends
        n_nodes = 10_001
        self.tabs = [np.concatenate([[0.0], rng.random(n_nodes - 2), [0.0]]) for _ in range(3)]
        self.h_scale = params.grid.voxel_size_m / dz
        self.h_off = -beams.EARTH_RADIUS / dz + 0.5  # nearest node by truncation
        self.bits = np.random.Generator(np.random.SFC64(7)).bit_generator
        shape = (R, S)
        self.az = np.empty(shape, np.intp)
        self.cs = np.empty(shape, np.int32)
        self.lat = np.empty(shape, np.complex64)
        self.w, self.c, self.v32 = (np.empty(shape, f32) for _ in range(3))
        self.s, self.q2, self.p = (np.empty(shape) for _ in range(3))
        self.pos, self.g = np.empty((3,) + shape), np.empty((3,) + shape)
        self.W = np.empty((3,) + shape)
        self.wyz = np.empty((4,) + shape, f32)
        self.px, self.rx = np.empty((2,) + shape, f32), np.empty((2,) + shape, f32)
        # Size the dense pool from one walk: x, y shifted to >= 4 voxels, z indexed from its minimum.
        self._walk()
        lo, hi = self.pos.min(axis=(1, 2)), self.pos.max(axis=(1, 2))
        self.q0[:2, :, 0] += (4.0 - lo[:2])[:, None]
        self.z0 = int(lo[2]) - 4
        self.NX, self.NY = int(hi[0] - lo[0]) + 10, int(hi[1] - lo[1]) + 10
        NZ = int(hi[2]) - self.z0 + 10
        self.pool = np.zeros((3, self.NX * self.NY * NZ), np.float32)
        self.offsets = [(c >> 2) + ((c >> 1) & 1) * self.NX + (c & 1) * self.NX * self.NY for c in range(8)]

    def _walk(self) -> np.ndarray:
        """MIN_COMMON's walk: positions (3, R, S) in voxel units; returns xi (int32)."""
        f32 = np.float32
        k = self.bits.random_raw((self.R, self.S // 2)).view(np.uint32)  # raw 0.5
        np.bitwise_and(k, np.uint32(4095), out=self.az)  # ew64
        np.right_shift(k, np.uint32(12), out=k)  # ew32
        xi = k.view(np.int32)
        cs = np.cumsum(xi, axis=1, out=self.cs)  # cs32
        lat = np.take(self.table, self.az, out=self.lat, mode="clip")  # gather
        w = np.multiply(cs, self.b_row, out=self.w, dtype=f32, casting="unsafe")  # ew32 x3
        w += self.a_row
        np.multiply(w, xi, out=w, dtype=f32, casting="unsafe")
        lat.real *= w  # ew32 x2
        lat.imag *= w
        lab = np.cumsum(lat, axis=1, out=lat)  # csc64
        s = np.multiply(cs, self.s_row, out=self.s)  # ew64
        pos, d = self.pos, self.d
        for j, lj in ((self.ia, lab.real), (self.ib, lab.imag)):  # ew64 x6
            np.multiply(s, d[j], out=pos[j])
            pos[j] += self.q0[j]
            pos[j] += lj
        lp = np.multiply(lab.real, self.ka, out=self.w)  # ew32 x3
        lp += np.multiply(lab.imag, self.kb, out=self.c)
        np.multiply(s, d[self.ip], out=pos[self.ip])  # ew64 x3
        pos[self.ip] += self.q0[self.ip]
        pos[self.ip] += lp
        return xi

    def round(self, trilinear: bool) -> int:
        """One round of R x S points through walk, light and deposit; returns the point count."""
        xi = self._walk()
        pos = self.pos
        r = np.sqrt(np.einsum("ijk,ijk->jk", pos, pos, out=self.q2), out=self.q2)  # ew64 x3, sqrt
        p = np.multiply(xi, self.p_row, out=self.p)  # ew64: power
        r *= self.h_scale  # ew64 x2: table index
        r += self.h_off
        ii = r.astype(np.intp)  # cast
        W = [np.take(tab, ii, out=self.W[line], mode="clip") for line, tab in enumerate(self.tabs)]  # gather x3
        vx, vy, vz = (pos[j].astype(np.intp) for j in range(3))  # cast x3
        if trilinear:
            for j, v in enumerate((vx, vy, vz)):
                pos[j] -= v  # ew64 x3: fractions
        vz -= self.z0  # (sketch: 1 pass more)
        vz *= self.NY  # ew64 x4: address (dense pool: no block lookup)
        vz += vy
        vz *= self.NX
        vz += vx
        addr = vz.reshape(-1)
        if not trilinear:
            for line in range(3):
                np.multiply(W[line], p, out=self.v32, casting="unsafe")  # ew64 x3
                np.add.at(self.pool[line], addr, self.v32.reshape(-1))  # scatter x3
            return xi.size
        f, g = pos, np.subtract(1.0, pos, out=self.g)  # ew x3: g = 1 - f
        for c in range(4):  # ew x4: y-z weights
            np.multiply(f[1] if c >> 1 else g[1], f[2] if c & 1 else g[2], out=self.wyz[c], casting="unsafe")
        np.multiply(p, g[0], out=self.px[0], casting="unsafe")  # ew x2
        np.multiply(p, f[0], out=self.px[1], casting="unsafe")
        v = self.v32.reshape(-1)
        for line in range(3):
            for a in range(2):
                np.multiply(W[line], self.px[a], out=self.rx[a], casting="unsafe")  # ew x6
            for c in range(8):
                np.multiply(self.rx[c >> 2], self.wyz[c & 3], out=self.v32)  # ew x24
                np.add.at(self.pool[line, self.offsets[c]:], addr, v)  # scatter x24
        return xi.size

    def check(self) -> float:
        """Largest relative difference, over lines and both deposits, between the photons one
        round puts in the pool and those its points carry (Σ W p)."""
        worst = 0.0
        for trilinear in (False, True):
            self.pool[:] = 0.0
            self.round(trilinear)
            given = (self.W * self.p).sum(axis=(1, 2))
            got = self.pool.sum(axis=1, dtype=np.float64)
            worst = max(worst, float(np.max(np.abs(got - given) / given)))
        self.pool[:] = 0.0
        return worst

    def time(self, trilinear: bool, points: int = 1 << 20, repeat: int = 3) -> tuple[int, float]:
        """Best-of-``repeat`` (points, seconds) of about ``points`` points."""
        rounds = max(1, points // (self.R * self.S))
        self.round(trilinear)
        best, n = math.inf, 0
        for _ in range(repeat):
            t0 = time.perf_counter()
            n = sum(self.round(trilinear) for _ in range(rounds))
            best = min(best, time.perf_counter() - t0)
        return n, best


# ---------------------------------------------------------------- measured chains

def _time_chain(params, deposit: str | None, repeat: int = 3) -> tuple[int, float]:
    """Best-of seconds of simulate [+ light + voxelize] over the preset; deposit None: simulate only;
    "speed": bench/speed.py's _grid_chain (with its statistics)."""
    best, n = math.inf, 0
    for _ in range(repeat):
        if deposit == "speed":
            consume, _stats = _grid_chain(params)
        elif deposit is not None:
            _, plans = beams.plan(params)
            sheet = params.sheets[0]
            dep = DepositionWeights.build(plans[0].energy_kev, 1e3 * sheet.bottom_km, 1e3 * sheet.top_km)
            grids = SparseGrids(params.grid.voxel_size_m, deposit=deposit)

            def consume(c, dep=dep, grids=grids):
                grids.add(c.position, line_photon_rates(c.altitude, c.power * dep(c.altitude)))
        else:
            consume = None
        n = 0
        t0 = time.perf_counter()
        for c in beams.simulate(params):
            n += len(c)
            if consume is not None:
                consume(c)
        best = min(best, time.perf_counter() - t0)
    return n, best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="folded_curtain")
    args = ap.parse_args(argv)
    params = load_preset(args.preset)
    t_start = time.perf_counter()
    sp = beams.plan(params)[1][0]
    round_points = sp.block_beams * sp.steps_per_round  # one first walk round: the engine's chunk

    rates, flats, grids = instrumented_run(params, max_capture=8 * round_points)
    bp = params.beams
    n_poly = len(beams._along_coefficients(math.radians(bp.loss_cone_deg), math.radians(bp.loss_cone_decrease_deg)))
    batch_flat = flats[0]  # one deposit batch: 8 corners x 2^15 points, the engine's real indices
    pool_len = grids.n_blocks * grids._block_stride
    corners = np.concatenate(flats)[: 8 * round_points]
    bincount_idx = np.concatenate([corners + line * 512 for line in range(3)])  # 8 corners x 3 lines
    prim = measure_primitives(sp.block_beams, sp.steps_per_round, batch_flat, grids._data.reshape(-1), pool_len,
                              bincount_idx)
    ns = {k: v[1] for k, v in prim.items()}

    walk = [(walk_items(n_poly), rates["padded"]), (WALK_CONT, rates["cont"]), (WALK_COMPACT, rates["compact"])]
    consumer = [(LIGHT, 1.0), (VOXEL_ADD, 1.0), (DARK, rates["dark"])]
    current = _per_point(walk + consumer + [(TRILINEAR, 1.0), (ODD, rates["odd"])])
    current_near = _per_point(walk + consumer + [(NEAREST, 1.0)])
    min_tri = _per_point([(MIN_COMMON, 1.0), (MIN_TRILINEAR, 1.0)])
    min_near = _per_point([(MIN_COMMON, 1.0), (MIN_NEAREST, 1.0)])

    measured = {name: _time_chain(params, dep) for name, dep in
                (("speed", "speed"), ("trilinear", "trilinear"), ("nearest", "nearest"), ("simulate", None))}
    sketch = MinimalSketch(params)
    conservation = sketch.check()
    sketched = {"trilinear": sketch.time(True), "nearest": sketch.time(False)}

    print(f"preset {args.preset}, numpy {np.__version__}, one thread; walk rounds {sp.block_beams} x "
          f"{sp.steps_per_round} steps, deposit batches {batch_flat.shape[0] // 8} points, "
          f"pool {pool_len / 1e6:.2f} M float32; load average {os.getloadavg()[0]:.2f} (2 cores: others' work "
          f"slows every figure)")
    print(f"per emitted point: {rates['padded']:.3f} padded steps, {rates['cont']:.3f} in continuation rounds, "
          f"{rates['compact']:.3f} compacted; trilinear odd path {rates['odd']:.3f}, dark {rates['dark']:.3f}")
    print()
    head = (f"{'primitive':31s} {'size':>8s} {'ns/elem':>8s} | {'current':>7s} {'ns/pt':>6s} | "
            f"{'min tri':>7s} {'ns/pt':>6s} | {'min near':>8s} {'ns/pt':>6s}")
    print(head)
    print("-" * len(head))
    for k, label in PRIMITIVES.items():
        size, c = prim[k]
        print(f"{label:31s} {size:>8d} {c:>8.3f} | {current[k]:>7.2f} {current[k] * c:>6.1f} | "
              f"{min_tri[k]:>7.2f} {min_tri[k] * c:>6.1f} | {min_near[k]:>8.2f} {min_near[k] * c:>6.1f}")
    print("-" * len(head))
    tot = {name: (sum(c.values()), _ns(c, ns)) for name, c in (("cur", current), ("tri", min_tri), ("near", min_near))}
    print(f"{'total passes, ns per point':31s} {'':>8s} {'':>8s} | {tot['cur'][0]:>7.1f} {tot['cur'][1]:>6.1f} | "
          f"{tot['tri'][0]:>7.1f} {tot['tri'][1]:>6.1f} | {tot['near'][0]:>8.1f} {tot['near'][1]:>6.1f}")
    print(f"{'M points/s (modelled / floor)':31s} {'':>8s} {'':>8s} | {1e3 / tot['cur'][1]:>14.2f} | "
          f"{1e3 / tot['tri'][1]:>14.2f} | {1e3 / tot['near'][1]:>15.2f}")
    print()
    floors = {}
    for name, c in (("trilinear", min_tri), ("nearest", min_near)):
        via_at, via_bc = _ns(c, ns), _ns(_with_bincount(c), ns)
        floors[name] = 1e3 / min(via_at, via_bc)
        print(f"minimal {name:9s}: {via_at:6.1f} ns/pt with np.add.at, {via_bc:6.1f} ns/pt with np.bincount "
              f"(+1 index pass) -> floor {floors[name]:5.2f} M points/s")

    print(f"\ntarget: {TARGET / 1e6:.0f} M points/s per core = {1e9 / TARGET:.1f} ns per point")
    print(f"{'measured, best of 3':52s} {'points':>9s} {'seconds':>8s} {'M pts/s':>8s} {'ns/pt':>7s} {'modelled':>9s}")
    model = {"speed": None, "trilinear": _ns(current, ns), "nearest": _ns(current_near, ns),
             "simulate": _ns(_per_point(walk), ns)}
    labels = {"speed": "engine end to end: bench/speed.py _grid_chain",
              "trilinear": "engine end to end, its calls only (trilinear)",
              "nearest": "engine end to end, its calls only (nearest)",
              "simulate": "engine simulate alone"}
    rows = [(labels[k], *measured[k], model[k]) for k in labels]
    rows += [(f"minimal chain written out ({k}, sketch)", *sketched[k],
              _ns(min_tri if k == "trilinear" else min_near, ns)) for k in ("trilinear", "nearest")]
    for label, n, sec, m in rows:
        print(f"{label:52s} {n:>9d} {sec:>8.3f} {n / sec / 1e6:>8.2f} {sec / n * 1e9:>7.1f} "
              f"{'' if m is None else f'{m:.1f}':>9s}")
    print(f"(sketch: photons deposited = photons carried to {conservation:.1e}, both deposits; np.add.at: "
          f"fastest {ns['scatter']:.2f}, median {prim['scatter_median'][1]:.2f} ns/element over 100 calls)")
    e2e = measured["speed"][0] / measured["speed"][1] / 1e6
    ratio = measured["trilinear"][1] / measured["trilinear"][0] * 1e9 / model["trilinear"]
    print(f"\n'modelled' = passes x ns/element of the table (in-cache, same-dtype primitives): the engine takes "
          f"{ratio:.1f}x its model (mixed dtypes, broadcasting, strided views, temporaries, call overhead), "
          f"so the floors are optimistic.")
    written = {k: v[0] / v[1] / 1e6 for k, v in sketched.items()}
    print(f"\nend to end, one core: engine {e2e:.2f} M points/s; target {TARGET / 1e6:.0f} M points/s.")
    for name in ("trilinear", "nearest"):
        f, w = floors[name], written[name]
        if f * 1e6 < 0.85 * TARGET:
            verdict = "below the target even as a floor: not reachable with numpy"
        elif w * 1e6 >= TARGET:
            verdict = "the written-out chain reaches the target"
        elif f * 1e6 <= 1.15 * TARGET:
            verdict = "the floor is within 15 % of the target (undecided), the written-out chain below it"
        else:
            verdict = "the ideal floor clears the target, the written-out chain does not"
        print(f"  {name:9s}: floor {f:5.1f} ({f * 1e6 / TARGET:.2f} x target), minimal chain written out {w:5.1f} "
              f"({w * 1e6 / TARGET:.2f} x target): {verdict}")
    print(f"(ran in {time.perf_counter() - t_start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
