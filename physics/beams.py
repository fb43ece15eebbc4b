# SPDX-License-Identifier: GPL-3.0-or-later
"""Beam precipitation: random walks down the field from the sheets (seed §3.2).

Every start point of :mod:`physics.sheets` launches ``beams.per_point``
beams. A beam's path parameter advances as :math:`t_{new} = t_{old} + dt\\,\\xi`
and its position as :math:`P_{new} = P_{old} + \\vec{v}_p`, where
:math:`\\vec{v}_p` is :math:`(L\\,dt\\,\\xi)\\hat{B}` (eq. 3) tilted by the polar
angle :math:`\\theta = \\alpha_D - t\\,\\Delta\\alpha` (eq. 4) at azimuth
:math:`\\psi = 2\\pi\\xi'`. Every deflection point is an emission point. The
walk of a beam ends at :math:`t_{max} = 1 - \\zeta\\,\\delta L`, and each start
point is shifted along the field by a 3D correlated noise, so neighbouring
beams end at correlated depths.

Public API
----------
-   :class:`EmissionChunk` : one bounded batch of emission points
    (docs/architecture.md).
-   :func:`simulate` : stream the chunks of a parameter set.
-   :func:`count_beams` : number of beams :func:`simulate` launches.
-   :func:`collisions_from_energy`, :func:`step_from_energy` : dt from E.
-   :func:`path_lengths` : the per-beam L from the display's altitude range.
-   :func:`plan` : the sheets, field and per-sheet beam setup (for tools).

References
----------
-   :cite:`Baranoski2000` : seed paper, §3.2, eq. (3)-(4), Fig. 11.
-   :cite:`Rees1989` : Rees, M. H. (1989). Physics and Chemistry of the Upper
    Atmosphere. Cambridge University Press (≈35 eV lost per ion pair).

Notes
-----
Readings and implementation choices:

*   **dt from energy.** The seed: a 10 keV electron collides about 300
    times before it stops, so dt = 1/300. 10 keV / 300 = 33 eV per
    collision, the energy lost per ionising collision (≈35 eV per ion pair,
    :cite:`Rees1989`, used by Fang 2010). We therefore take the collision
    count proportional to energy, :math:`N(E) = E / \\varepsilon_c` with
    :math:`\\varepsilon_c` = 10 keV / 300, and :math:`dt = 1/N` (capped at
    1). ``beams.dt`` overrides it.
*   **L.** The seed's L is "associated with the height chosen for the
    display". Each beam's L is the distance along the descent direction from
    its (unperturbed) start point to the sphere of altitude ``bottom_km``, so
    :math:`t = 1` reaches the display's bottom on the curved Earth. A field
    too flat to get there (horizontal field) uses
    :math:`L = (h_{top} - h_{bottom}) / \\sin 5°` (:data:`MIN_DESCENT_ANGLE`).
*   **Eq. (4).** The garbled :math:`\\theta = \\alpha_D(t\\,\\Delta\\alpha)` is read
    as :math:`\\theta = \\alpha_D - t\\,\\Delta\\alpha`, with t the step's new
    value. The tilt keeps the step length :math:`L\\,dt\\,\\xi`.
*   **Same ξ.** The ξ that advances t is the one that scales the step (eq. 3);
    the azimuth uses an independent draw.
*   **Depth noise.** The seed perturbs the start point's z; we shift it along
    the descent direction by :math:`A\\,n(P/\\ell)` (n: fractal gradient noise
    in [-1, 1], A = ``depth_noise_km``, ℓ = ``depth_noise_scale_km``) and keep
    L, so the whole beam, and its end depth, moves with its neighbours.
*   **Power.** A sheet's power is :math:`Q\\,A` (energy flux times footprint
    area, :attr:`~physics.sheets.SheetGeometry.footprint_area`), shared
    equally by its beams. A beam gives each emission point the energy lost
    over its step, :math:`P_b\\,\\Delta t_i / t_{max}`; the last point also
    takes the remainder up to :math:`t_{max}`, so a beam's points sum to
    :math:`P_b` exactly and streaming needs no look-ahead. A beam whose first
    step already passes :math:`t_{max}` still makes that one deflection and
    carries all of :math:`P_b`. Points that leave [0, 1000] km (possible only
    for near-horizontal fields) are dropped with their power.

Implementation (speed without changing results):

*   Beams are processed in blocks of a fixed number of beams (set by the
    parameters only, never by ``chunk_points``); block k draws from its own
    generator, ``SeedSequence(seed, spawn_key=(2, sheet, member, k))``, so
    the points are the same bit for bit for any chunk size.
*   One 64-bit raw draw per step gives both ξ (its top 25 bits, made odd:
    :math:`\\xi = (2m+1)/2^{25}`, exactly uniform on the 2²⁴ midpoints, mean
    1/2) and the azimuth (its low 12 bits: 4096 directions, 0.09°).
*   t is an exact integer cumulative sum; the lateral walk is one
    complex64 cumulative sum; the along-field coordinate uses the exact
    integral of :math:`\\cos\\theta(t)` (θ is linear in t), which differs from
    the per-step sum :math:`\\sum L\\,\\Delta t_i \\cos\\theta_i` by
    :math:`O(L\\,dt\\,\\Delta\\alpha\\,\\theta)`, under 1e-6 L.
*   Steps are drawn in rounds: the first covers the steps every beam needs
    (about :math:`2(1 - \\delta L)/dt`), shorter continuation rounds finish
    the beams still walking, so little padding is computed and any dt (down
    to 1e-6) runs in bounded memory (at most :data:`MAX_ROUND_STEPS` steps
    per beam per round).
*   Positions are :math:`P_0 + L(a\\hat{d} + u e_1 + v e_2)` in float64; the
    lateral walk (u, v) is summed in float32 (its magnitude is ~1e-3 L, so
    the absolute error is ~1e-5 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from .constants import EARTH_RADIUS, ERG
from .frame import altitude, descent_direction, field_direction, orthonormal_basis
from .noise import fractal_noise3
from .params import AuroraParams
from .sheets import SheetGeometry, build_sheets

__all__ = [
    "COLLISION_ENERGY_KEV",
    "MIN_DESCENT_ANGLE",
    "MAX_ALTITUDE",
    "BLOCK_POINTS",
    "MAX_ROUND_STEPS",
    "DEFAULT_CHUNK_POINTS",
    "EmissionChunk",
    "SheetPlan",
    "collisions_from_energy",
    "step_from_energy",
    "path_lengths",
    "plan",
    "count_beams",
    "simulate",
]

COLLISION_ENERGY_KEV: float = 10.0 / 300.0
"""Energy lost per collision :math:`\\varepsilon_c` in keV: the seed's 10 keV
electron colliding ~300 times (§3.2), i.e. 33 eV, close to the 35 eV per ion
pair of :cite:`Rees1989`."""

MIN_DESCENT_ANGLE: float = math.radians(5.0)
"""Smallest descent angle below the horizontal, radians, used for L when the
field is too flat to reach the display's bottom (horizontal field)."""

MAX_ALTITUDE: float = 1_000_000.0
"""Top of the modelled atmosphere in metres: start points above it are an
error, emission points above it are dropped."""

BLOCK_POINTS: int = 1 << 17
"""Target padded steps x beams of one block (fixed: results do not depend on
the chunk size)."""

MAX_ROUND_STEPS: int = 1 << 16
"""Most steps one round draws per beam (bounds memory for tiny dt)."""

DEFAULT_CHUNK_POINTS: int = 1 << 20
"""Default bound on the points of one :class:`EmissionChunk`."""

SPAWN_BEAMS: int = 2
SPAWN_NOISE: int = 3
_AZIMUTH_BITS: int = 12
_AZIMUTHS: np.ndarray = np.exp(
    1j * (2.0 * np.pi / (1 << _AZIMUTH_BITS)) * (np.arange(1 << _AZIMUTH_BITS) + 0.5)
).astype(np.complex64)
_XI_SCALE: float = 2.0**-25


@dataclass(frozen=True)
class EmissionChunk:
    """One bounded batch of emission (deflection) points.

    Attributes
    ----------
    position
        (N, 3) float64, metres, world frame.
    altitude
        (N,) float64, metres above the spherical Earth.
    beam_id
        (N,) int64, global beam index, stable across chunk sizes.
    energy_kev
        (N,) float32, the beam's electron energy E, keV.
    t
        (N,) float32, path parameter in [0, 1].
    power
        (N,) float64, W: electron energy flux carried by this point; per
        sheet the points sum to :math:`Q A` (flux times footprint area).
    """

    position: np.ndarray
    altitude: np.ndarray
    beam_id: np.ndarray
    energy_kev: np.ndarray
    t: np.ndarray
    power: np.ndarray

    def __len__(self) -> int:
        return int(self.altitude.shape[0])


def collisions_from_energy(energy_kev: float | np.ndarray) -> float | np.ndarray:
    """Collisions :math:`N(E) = E/\\varepsilon_c` of an electron of energy E.

    Parameters
    ----------
    energy_kev
        Electron energy :math:`E` in keV.

    Returns
    -------
    float or numpy.ndarray
        Collision count (dimensionless, not rounded).

    Examples
    --------
    >>> round(collisions_from_energy(10.0))
    300
    """
    return np.asarray(energy_kev, dtype=np.float64) / COLLISION_ENERGY_KEV if np.ndim(energy_kev) else (
        float(energy_kev) / COLLISION_ENERGY_KEV
    )


def step_from_energy(energy_kev: float) -> float:
    """Path step :math:`dt = \\min(1, 1/N(E))` (seed §3.2: 10 keV -> 1/300)."""
    return min(1.0, 1.0 / collisions_from_energy(float(energy_kev)))


def path_lengths(start: np.ndarray, direction: np.ndarray, bottom: float, top: float) -> np.ndarray:
    """Path length L from start points along a direction to the altitude ``bottom``.

    Parameters
    ----------
    start
        Start points, (M, 3), metres.
    direction
        Unit descent direction :math:`\\hat{d}`, (3,).
    bottom, top
        Display bottom and top altitude :math:`h_b, h_t`, metres.

    Returns
    -------
    numpy.ndarray
        L in metres, (M,): the first crossing of the sphere
        :math:`|P - C| = R_E + h_b`; :math:`(h_t - h_b)/\\sin 5°` where there is
        none; 0 for start points already below :math:`h_b`.
    """
    q = np.asarray(start, dtype=np.float64).copy()
    q[:, 2] += EARTH_RADIUS
    qd = q @ direction
    rb = EARTH_RADIUS + bottom
    qq = np.einsum("ij,ij->i", q, q)
    disc = qd * qd - (qq - rb * rb)
    l_max = (top - bottom) / math.sin(MIN_DESCENT_ANGLE)
    with np.errstate(invalid="ignore"):
        root = -qd - np.sqrt(np.maximum(disc, 0.0))
    L = np.where((disc >= 0.0) & (root >= 0.0), root, l_max)
    L = np.minimum(L, l_max)
    L[qq <= rb * rb] = 0.0
    return L


@dataclass(frozen=True)
class SheetPlan:
    """Per concrete sheet: start points, beams and walk constants (see :func:`plan`)."""

    geometry: SheetGeometry
    start: np.ndarray  # (M, 3) perturbed start points, m
    L: np.ndarray  # (M,) path lengths, m
    per_point: int
    beams: int
    beam_offset: int
    dt: float
    steps_per_round: int  # first round
    steps_per_next_round: int  # continuation rounds
    block_beams: int
    energy_kev: float
    beam_power: float  # W


def plan(params: AuroraParams) -> tuple[np.ndarray, list[SheetPlan]]:
    """Field direction and per-sheet beam setup of a parameter set.

    Returns
    -------
    tuple
        The unit descent direction (3,) and one :class:`SheetPlan` per
        concrete sheet.

    Raises
    ------
    ValueError
        If start points lie above 1000 km or below ground.
    """
    inc, dec = params.field.direction_angles()
    b_hat = field_direction(inc, dec)
    d = descent_direction(b_hat)
    geoms = build_sheets(params, b_hat)
    bp = params.beams
    noise_seed = int(np.random.SeedSequence(params.seed, spawn_key=(SPAWN_NOISE,)).generate_state(1)[0] & 0x7FFFFFFF)
    plans = []
    offset = 0
    for g in geoms:
        sheet = params.sheets[g.sheet_index]
        label = f"sheets[{g.sheet_index}]"
        top, bottom = 1e3 * sheet.top_km, 1e3 * sheet.bottom_km
        L = path_lengths(g.start_points, d, bottom, top)
        start = g.start_points
        if bp.depth_noise_km > 0.0 and g.count:
            shift = 1e3 * bp.depth_noise_km * fractal_noise3(
                start / (1e3 * bp.depth_noise_scale_km), noise_seed, octaves=2
            )
            start = start + shift[:, None] * d
        if g.count:
            h = altitude(start)
            if h.max() > MAX_ALTITUDE:
                raise ValueError(
                    f"{label}: start points reach {h.max() / 1e3:.4g} km, above {MAX_ALTITUDE / 1e3:g} km; "
                    f"lower {label}.top_km ({sheet.top_km:g}), thickness_km, fold_amplitude_km or beams.depth_noise_km"
                )
            if h.min() < 0.0:
                raise ValueError(
                    f"{label}: start points reach {h.min() / 1e3:.4g} km, below ground; "
                    f"raise {label}.top_km ({sheet.top_km:g}) or lower thickness_km, fold_amplitude_km"
                )
        dt = bp.dt if bp.dt is not None else step_from_energy(sheet.energy_kev)
        n_mean = 2.0 / dt
        # Round 1 covers the steps every beam needs, about 2 (1 - dL) / dt; continuation
        # rounds cover the rest (t_max spread + 5 sigma of the step count) in two halves.
        sigma = math.sqrt(n_mean / 3.0)
        steps = int(min(MAX_ROUND_STEPS, max(4, math.ceil(n_mean * (1.0 - bp.path_variation) - 3.0 * sigma))))
        steps_next = int(min(MAX_ROUND_STEPS, max(16, math.ceil(0.5 * (n_mean * bp.path_variation + 8.0 * sigma)))))
        block_beams = max(1, BLOCK_POINTS // steps)
        beams = g.count * bp.per_point
        power_total = sheet.energy_flux * (ERG / 1e-4) * g.footprint_area  # erg cm^-2 s^-1 -> W m^-2
        plans.append(
            SheetPlan(
                geometry=g,
                start=start,
                L=L,
                per_point=bp.per_point,
                beams=beams,
                beam_offset=offset,
                dt=float(dt),
                steps_per_round=steps,
                steps_per_next_round=steps_next,
                block_beams=block_beams,
                energy_kev=float(sheet.energy_kev),
                beam_power=power_total / beams if beams else 0.0,
            )
        )
        offset += beams
    return d, plans


def count_beams(params: AuroraParams) -> int:
    """Number of beams :func:`simulate` launches (start points x ``beams.per_point``)."""
    _, plans = plan(params)
    return int(sum(p.beams for p in plans))


def _block_rng(seed: int, g: SheetGeometry, block: int) -> np.random.Generator:
    ss = np.random.SeedSequence(int(seed), spawn_key=(SPAWN_BEAMS, g.sheet_index, g.member, int(block)))
    return np.random.Generator(np.random.SFC64(ss))


def _walk_block(
    sp: SheetPlan,
    params: AuroraParams,
    d: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    block: int,
) -> Iterator[tuple[np.ndarray, ...]]:
    """Yield (position, altitude, beam_id, t, power) arrays of one block, per round."""
    bp = params.beams
    j0 = block * sp.block_beams
    j1 = min(sp.beams, j0 + sp.block_beams)
    rng = _block_rng(params.seed, sp.geometry, block)
    nb = j1 - j0
    ids = np.arange(j0, j1, dtype=np.int64)
    src = ids // sp.per_point
    p0 = sp.start[src]
    L = sp.L[src]
    t_max = 1.0 - rng.random(nb) * bp.path_variation
    dt = sp.dt
    unit = dt * _XI_SCALE  # t per unit of the integer step
    thr = np.floor(t_max / unit).astype(np.int64)  # t <= t_max  <=>  cs <= thr
    alpha = math.radians(bp.loss_cone_deg)
    dalpha = math.radians(bp.loss_cone_decrease_deg)
    # c(t) = int_0^t (1 - cos theta) dtau, theta = alpha - tau dalpha (series to theta^4).
    c1 = alpha * alpha / 2.0 - alpha**4 / 24.0
    c2 = -(alpha * dalpha) / 2.0 + alpha**3 * dalpha / 12.0
    c3 = dalpha * dalpha / 6.0 - alpha * alpha * dalpha * dalpha / 12.0
    c4 = alpha * dalpha**3 / 24.0
    c5 = -(dalpha**4) / 120.0
    coef = np.float32(dt * _XI_SCALE)
    beam_power = sp.beam_power
    active = np.arange(nb)
    cs_carry = np.zeros(nb, dtype=np.int64)
    uv_carry = np.zeros(nb, dtype=np.complex64)
    mask12 = np.uint64((1 << _AZIMUTH_BITS) - 1)
    sh = np.uint64(39)
    one = np.uint64(1)
    S = sp.steps_per_round
    while active.size:
        na = active.size
        raw = rng.bit_generator.random_raw((na, S))
        k = raw >> sh
        k |= one
        k = k.view(np.int64)  # < 2^25: exact, and int64 converts to float faster
        cs = np.cumsum(k, axis=1)
        cs += cs_carry[active, None]
        # Steps with t <= t_max: rows are increasing, so one searchsorted over the
        # rows laid end to end (row r shifted by r * 2^62 > any cs) counts them all.
        tt = cs.astype(np.float64)
        tt *= unit
        shift = np.arange(na, dtype=np.int64) << (62 - max(0, (na - 1).bit_length()))
        if na > 1 and max(int(cs[:, -1].max()), int(thr.max())) >= int(shift[1]):
            n = np.count_nonzero(cs <= thr[active, None], axis=1)
        else:
            cs += shift[:, None]
            n = np.searchsorted(cs.ravel(), thr[active] + shift, side="right") - np.arange(na) * S
            cs -= shift[:, None]
        n = np.maximum(n, 1)  # a beam always makes its next deflection (see Notes)
        finished = n < S
        # Tilted step: lateral increments xi sin(theta) e^{i psi} (complex64 walk).
        th = tt.astype(np.float32)
        th *= np.float32(-dalpha)
        th += np.float32(alpha)
        xi = k.astype(np.float32)
        xi *= coef  # xi * dt, i.e. delta t
        sin_th = th * (np.float32(1.0) - th * th * np.float32(1.0 / 6.0))
        lat = np.take(_AZIMUTHS, (raw & mask12).view(np.int64))
        lat *= xi * sin_th
        uv = np.cumsum(lat, axis=1)
        uv += uv_carry[active, None]
        # Compact the valid steps (first n of each row).
        valid = np.arange(S)[None, :] < n[:, None]
        idx = np.flatnonzero(valid)
        t_pts = tt.ravel()[idx]
        uv_pts = uv.ravel()[idx]
        beam_local = np.repeat(active, n)
        Lp = np.repeat(L[active], n)
        c = t_pts * (c1 + t_pts * (c2 + t_pts * (c3 + t_pts * (c4 + t_pts * c5))))
        a = t_pts - c  # along-field distance / L
        u = uv_pts.real.astype(np.float64)
        v = uv_pts.imag.astype(np.float64)
        pos = np.empty((idx.size, 3))
        col = np.empty(idx.size)
        tmp = np.empty(idx.size)
        p0a = p0[active]
        for j in range(3):
            np.multiply(a, d[j], out=col)
            np.multiply(u, e1[j], out=tmp)
            col += tmp
            np.multiply(v, e2[j], out=tmp)
            col += tmp
            col *= Lp
            col += np.repeat(p0a[:, j], n)
            pos[:, j] = col
        h = altitude(pos)
        # Power: P_b (t_i - t_{i-1}) / t_max, a telescoping sum; the last point of a
        # finishing beam takes P_b (t_max - t_{i-1}) / t_max, so a beam sums to P_b.
        ends = np.cumsum(n) - 1
        t_prev = np.empty_like(t_pts)
        t_prev[1:] = t_pts[:-1]
        t_prev[ends - n + 1] = cs_carry[active].astype(np.float64) * unit
        fin_rows = np.flatnonzero(finished)
        last = ends[fin_rows]
        t_step = t_pts.copy()
        t_step[last] = t_max[active[fin_rows]]
        t_step -= t_prev
        power = t_step * (beam_power / t_max)[beam_local]
        bid = sp.beam_offset + j0 + beam_local.astype(np.int64)
        t_out = np.minimum(t_pts, 1.0).astype(np.float32)
        out = (h < 0.0) | (h > MAX_ALTITUDE)
        if out.any():
            keep = ~out
            pos, h, bid, t_out, power = pos[keep], h[keep], bid[keep], t_out[keep], power[keep]
        yield pos, h, bid, t_out, power
        # Carry the beams that used the whole round.
        cont = np.flatnonzero(~finished)
        if cont.size:
            cs_carry[active[cont]] = cs[cont, -1]
            uv_carry[active[cont]] = uv[cont, -1]
        active = active[cont]
        S = sp.steps_per_next_round


def simulate(
    params: AuroraParams,
    *,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    progress: Callable[[float], None] | None = None,
) -> Iterator[EmissionChunk]:
    """Stream the emission points of an aurora in bounded chunks.

    Parameters
    ----------
    params
        Validated :class:`~physics.params.AuroraParams`.
    chunk_points
        Upper bound on the points of one chunk (≥ 1). The points, in order,
        are the same for any value.
    progress
        Optional callable receiving the fraction of beams done, in [0, 1],
        after each block.

    Yields
    ------
    EmissionChunk
        Non-empty chunks of at most ``chunk_points`` points.

    Raises
    ------
    ValueError
        For an invalid ``chunk_points`` or start points outside [0, 1000] km.

    Examples
    --------
    >>> from physics.params import AuroraParams
    >>> n = sum(len(c) for c in simulate(AuroraParams()))
    >>> n > 0
    True
    """
    if isinstance(chunk_points, bool) or not isinstance(chunk_points, (int, np.integer)) or chunk_points < 1:
        raise ValueError(f"chunk_points = {chunk_points!r} is out of range; valid range [1, inf)")
    chunk_points = int(chunk_points)
    d, plans = plan(params)
    e1, e2 = orthonormal_basis(d)
    total = sum(p.beams for p in plans)
    done = 0
    for sp in plans:
        energy = np.float32(sp.energy_kev)
        n_blocks = -(-sp.beams // sp.block_beams) if sp.beams else 0
        for block in range(n_blocks):
            for pos, h, bid, t, power in _walk_block(sp, params, d, e1, e2, block):
                n = h.shape[0]
                for a in range(0, n, chunk_points):
                    b = min(n, a + chunk_points)
                    yield EmissionChunk(
                        position=pos[a:b],
                        altitude=h[a:b],
                        beam_id=bid[a:b],
                        energy_kev=np.full(b - a, energy, dtype=np.float32),
                        t=t[a:b],
                        power=power[a:b],
                    )
            done += min(sp.block_beams, sp.beams - block * sp.block_beams)
            if progress is not None:
                progress(done / total if total else 1.0)
    if progress is not None and total == 0:
        progress(1.0)
