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
-   :func:`plan_sheets`, :func:`walk`, :func:`block_count` : the stages under
    :func:`simulate`, driven by :mod:`physics.resolve` and :mod:`physics.bake`.
-   :func:`pool_start_points` : start points pooled to a least spacing (``beams.pool_spacing_voxels``).

References
----------
-   :cite:`Baranoski2000` : seed paper, §3.2, eq. (3)-(4), Fig. 11.
-   :cite:`Rees1989` : Rees, M. H. (1989). Physics and Chemistry of the Upper
    Atmosphere. Cambridge University Press (≈35 eV lost per ion pair).
-   :cite:`Roberts2018` : Roberts, M. (2018). The unreasonable effectiveness of quasirandom
    sequences. extremelearning.com.au (the R2 sequence, generators 1/ρ and 1/ρ², ρ the
    plastic number).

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
    by its beams in proportion to their start point's
    :attr:`~physics.sheets.SheetGeometry.weight` (mean 1: brightness along the
    sheet; equally when it is ``None``). A beam gives each emission point the energy lost
    over its step, :math:`P_b\\,\\Delta t_i / t_{max}`; the last point also
    takes the remainder up to :math:`t_{max}`, so a beam's points sum to
    :math:`P_b` exactly and streaming needs no look-ahead. A beam whose first
    step already passes :math:`t_{max}` still makes that one deflection and
    carries all of :math:`P_b`. Points that leave [0, 1000] km (possible only
    for near-horizontal fields) are dropped with their power.

Expected walk (``beams.literal`` off, the default): a beam is a random walk (its ξ steps and
tilt θ as above), but what it deposits is its average over the two draws that only add noise
to a picture, computed exactly where possible (variance reduction by conditioning,
"Rao-Blackwellisation"; measured by ``bench/noise_sources.py``: at the default preset's
``make render`` camera voxel, one beam per start point, the end ζ alone gives 26 % of the 31 %
beam noise, the azimuths 16 %, the steps ξ 8 %, the diffusion draws 0.9 %; docs/performance.md):

*   **End depth.** Every beam walks on to its first step at or past t = 1, and each
    deflection point carries the literal point's power averaged over ζ
    (:class:`_ExpectedPower`): the same light at every depth, as if all ends had been drawn,
    and still exactly :math:`P_b` per beam.
*   **Lateral walk.** Given the steps, the literal point's lateral displacement has mean 0 and
    per-axis variance :math:`\\sigma_i^2 = \\tfrac12\\sum_{j \\le i} m_j^2` (:math:`m_j` the
    steps' lateral lengths; Gaussian by the central limit theorem past a few steps, where σ
    stops being negligible). Each point becomes m nodes (:func:`nodes_per_step`: 1, 2 or 4,
    as the voxels resolve σ) at offsets :math:`\\pm\\sigma_i z`, z standard 2D normals shared
    by antithetic pairs and taken along each beam from a randomly shifted R2 lattice
    (:cite:`Roberts2018`): every node's offset is exactly N(0, σ²) and a beam's cross-section
    is filled evenly. The m nodes tile the point's step at the midpoints of equal parts moved
    on by dt/3, the mean lag of the literal walk's emission behind the energy loss, so the
    light's centroid along the path is the literal one's.
*   tests/physics/test_expected_walk.py checks the lateral displacement and the light's
    distribution in depth against the literal walk (two-sample KS tests), and the power.
*   What it buys (``bench/noise_sources.py``, one beam per point, 128 m voxels): beam noise
    31 % → 1.4 % for 4 nodes per point, at 3× the tile's CPU time (the literal walk would need
    some 500 beams per point for that).

Implementation (speed without changing results):

*   Beams are processed in blocks of a fixed number of beams (set by the
    parameters only, never by ``chunk_points``); block k draws from its own
    generator, ``SeedSequence(seed, spawn_key=(2, sheet, member, k))``, so
    the points are the same bit for bit for any chunk size.
*   One 64-bit raw draw feeds two steps, 32 bits each: bits 12-31 give ξ
    (made odd: :math:`\\xi = (2m+1)/2^{21}`, exactly uniform on the 2²⁰
    midpoints, mean 1/2; the step quantum is ~1e-6 L dt) and bits 0-11 the
    azimuth (4096 directions, 0.09°).
*   t is an exact integer cumulative sum (int32 in a first round of under
    1024 steps, int64 past it). The along-field
    coordinate uses the exact integral of :math:`\\cos\\theta(t)` (θ is linear
    in t): :math:`s = L\\,(t - c(t))`, with :math:`L\\,t` in float64 and the
    small :math:`c(t) = \\int_0^t (1 - \\cos\\theta) \\le 0.016\\,t` in float32
    (absolute error ~1e-10 L) from its series, whose terms under 1e-8 are
    left out (error under 2e-8 L: 3 mm on the default preset's 150 km). The
    integral differs from the per-step sum :math:`\\sum L\\,\\Delta t_i
    \\cos\\theta_i` by :math:`O(L\\,dt\\,\\Delta\\alpha\\,\\theta)`, under 1e-6 L.
*   The lateral walk :math:`\\ell = \\sum L\\,\\Delta t_i \\sin\\theta_i
    (\\cos\\psi_i e_1 + \\sin\\psi_i e_2)` is one complex64 cumulative sum, in
    metres, of its world components on the two axes least aligned with
    :math:`\\hat{d}`; the third follows from :math:`\\ell\\cdot\\hat{d} = 0`
    (:func:`_lateral_frame`). Its magnitude is ~1e-3 L, so its float32
    error is ~1e-5 m.
*   Steps are drawn in rounds: the first covers the steps every beam needs
    (about :math:`2(1 - \\delta L)/dt`), shorter continuation rounds finish
    the beams still walking, so little padding is computed and any dt (down
    to 1e-6) runs in bounded memory (at most :data:`MAX_ROUND_STEPS` steps
    per beam per round). A round's draws are taken before the previous round is
    placed, so the literal walk sees whether a beam's walk ends at a round's last
    step (its next step passes :math:`t_{max}`).
*   :math:`Q = P - C = Q_0 + s\\hat{d} + \\ell` (C the Earth's centre) is
    built axis-major, (3, N) float64, so every pass is contiguous; the
    altitude is :math:`|Q| - R` from the same numbers (float64 rounding,
    under 1e-6 m; tests/physics/test_beams.py checks it against
    :func:`~physics.frame.altitude` of the chunk's positions), and the
    chunk's ``position`` is the transpose, an (N, 3) column-major view.
*   Work arrays are allocated once per :func:`walk` call. The arrays the
    chunks are views of follow one explicit rule (:class:`_Outputs`):
    :func:`simulate` gives every round arrays of its own (a caller may keep
    its chunks); the bake, which uses each chunk at once, asks
    :func:`walk` for ``reuse=True`` and gets no page faults.
*   The walk of one block runs in named stages (:class:`_BlockWalk`:
    draw, advance, place, compact), one round at a time.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from .constants import EARTH_RADIUS, ERG
from .frame import altitude, orthonormal_basis
from .motion import intensity_factor
from .noise import fractal_noise3
from .params import AuroraParams, BeamParams
from .sheets import SheetGeometry, build_sheets

__all__ = [
    "COLLISION_ENERGY_KEV",
    "MIN_DESCENT_ANGLE",
    "MAX_ALTITUDE",
    "BLOCK_POINTS",
    "MAX_ROUND_STEPS",
    "DEFAULT_CHUNK_POINTS",
    "NODES_PER_STEP",
    "MAX_NODES_PER_STEP",
    "FINEST_CAMERA_VOXEL_M",
    "CAMERA_VOXEL_FOOTPRINTS",
    "TARGET_BEAM_NOISE",
    "SAMPLE_NOISE",
    "nodes_per_step",
    "EmissionChunk",
    "SheetPlan",
    "collisions_from_energy",
    "step_from_energy",
    "path_lengths",
    "plan",
    "plan_sheets",
    "pool_start_points",
    "block_count",
    "count_beams",
    "walk",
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

NODES_PER_STEP: int = 4
"""Most emission points per step of the expected walk (``beams.literal`` off): the midpoints of
equal parts of the step, each carrying the power of its part and a lateral offset (two antithetic
pairs), so a beam's light fills its lateral spread evenly instead of following one random path
(:func:`nodes_per_step`)."""

MAX_NODES_PER_STEP: int = 256
"""Most emission points per step :func:`nodes_per_step` gives sparse light (rays far apart): the
corona at 1920×1080 needs some 130-170 (64, the cap before 2026-12-25, left it at 3.0 % beam noise;
docs/performance.md, "Beam noise at each preset's camera default (1920×1080)")."""

FINEST_CAMERA_VOXEL_M: float = 64.0
"""The finest voxel edge the camera gives (:data:`physics.camera.VOXEL_BOUNDS_M`), metres (100 until
2026-12-25, which held the corona's rays at 1920×1080 to 3.96 % voxel error). A voxel there may stand
for a pixel footprint as small as itself, where :func:`nodes_per_step` otherwise takes it for
:data:`CAMERA_VOXEL_FOOTPRINTS` of one."""

CAMERA_VOXEL_FOOTPRINTS: float = 2.0 / 3.0
"""Voxel edge in pixel footprints :func:`nodes_per_step`'s samples per voxel assume
(:data:`physics.camera.DEFAULT_PIXELS_PER_VOXEL`, where :data:`SAMPLE_NOISE` was measured)."""

TARGET_BEAM_NOISE: float = 0.02
"""Beam noise :func:`nodes_per_step` aims at: issue 13's convergence target at the picture the user
renders (one beam stream's relative L2 noise, ``bench/converge.py``'s measure)."""

SAMPLE_NOISE: float = 0.026
"""Beam noise at one node sample per voxel's worth of sheet (:func:`nodes_per_step`'s N = 1),
measured by ``bench/noise_sources.py --write-camera`` at the camera defaults (2026-12-24): the
noise times √N is 2.1 % (folded_curtain, 2 nodes), 2.5 % (rayed_arc, 2 nodes) and 2.5 % (corona,
32 nodes), up to 3.0 % (corona, 4 nodes: its noise falls a little faster than 1/√N)."""

SPAWN_BEAMS: int = 2
SPAWN_NOISE: int = 3
_AZIMUTH_BITS: int = 12
_AZIMUTHS: np.ndarray = np.exp(
    1j * (2.0 * np.pi / (1 << _AZIMUTH_BITS)) * (np.arange(1 << _AZIMUTH_BITS) + 0.5)
).astype(np.complex64)
_XI_BITS: int = 20
_XI_SCALE: float = 2.0 ** -(_XI_BITS + 1)


_R2: tuple[float, float] = (1.0 / 1.32471795724474602596, 1.0 / 1.32471795724474602596**2)
"""Generators of the R2 rank-1 lattice, :math:`1/\\rho` and :math:`1/\\rho^2` (ρ the plastic number,
:cite:`Roberts2018`): the 2D sequence of lowest known discrepancy of this kind."""

_RAYLEIGH: np.ndarray = np.sqrt(-2.0 * np.log1p(-(np.arange(1 << _AZIMUTH_BITS) + 0.5) / (1 << _AZIMUTH_BITS))).astype(
    np.float32
)
"""Rayleigh quantiles at the midpoints of 4096 equal-probability bins: the radius |z| of a
standard 2D normal z (at most 4.3)."""


@functools.lru_cache(maxsize=64)
def _pair_sign(nodes: int) -> np.ndarray:
    """+1, -1, +1, ... for the nodes of a round: nodes 2p and 2p + 1 form pair p (+z, -z); rounds
    have an even number of steps, so a pair never straddles two rounds."""
    sign = np.where(np.arange(nodes) % 2, np.float32(-1.0), np.float32(1.0)).astype(np.float32)
    sign.flags.writeable = False
    return sign


class _ExpectedPower:
    r"""The literal walk's power per deflection point, averaged over its end :math:`t_{max}`.

    The literal walk ends at :math:`t_{max} = 1 - \zeta\,\delta L` (ζ uniform on [0, 1]): its
    point i (at :math:`t_i \le t_{max}`) carries :math:`P_b\,\Delta t_i/t_{max}`, the last
    one also the rest up to :math:`t_{max}`, and a first step past :math:`t_{max}` all of
    :math:`P_b`. Averaged over ζ, the deflection point at :math:`t_i` carries
    :math:`P_b\,[\Delta t_i\,w(t_i) + T(t_{i-1}, t_i)]`, where
    :math:`w(t) = E[1(t \le t_{max})/t_{max}]` is :math:`-\ln(\max(t, a))/\delta L` below 1
    (:math:`a = 1 - \delta L`; 1 for δL = 0) and 0 from 1 on, and
    :math:`T(t_{i-1}, t_i) = E[1(t_{i-1} \le t_{max} < t_i)(t_{max} - t_{i-1})/t_{max}]` is the
    rest of a walk ending within the step, :math:`\frac{1}{\delta L}\int_{l}^{h}
    (1 - t_{i-1}/\tau)\,d\tau` over :math:`[l, h] = [\max(t_{i-1}, a), \min(t_i, 1)]`. (The
    literal walk gives that rest to the point before the step; here the step's own point takes
    it: the same energy, ~0.1 % of a beam's, one step lower.) A walk carried on to its first
    step at or past t = 1 thus deposits exactly :math:`P_b`: the sum telescopes to
    :math:`E[\sum_i \mathrm{power}_i]/P_b = 1`, the first step's
    :math:`T(0, t_1) = P(t_{max} < t_1)` being the forced first deflection.

    Examples
    --------
    A walk of equal steps of 0.01 deposits exactly its beam's power (δL = 0.1):

    >>> t = np.linspace(0.0, 1.0, 101)
    >>> print(f"{float(_ExpectedPower(0.1)(t[:-1], t[1:]).sum()):.12f}")
    1.000000000000
    """

    def __init__(self, path_variation: float) -> None:
        dl = float(path_variation)
        self.dl, self.a = dl, 1.0 - dl
        self.c = 1.0 if dl == 0.0 else (-math.log(self.a) / dl if self.a > 0.0 else 0.0)

    def __call__(self, t_lo: np.ndarray, t_hi: np.ndarray) -> np.ndarray:
        """Per step (t_lo, t_hi] (float64, t_hi unclipped), the deflection point's power / P_b."""
        out = np.multiply(np.subtract(t_hi, t_lo), self.c)
        end = t_hi >= 1.0
        if self.dl == 0.0:  # t_max = 1: the step that reaches 1 takes the rest from its start
            out[end] = np.maximum(1.0 - t_lo[end], 0.0)
            return out
        out[end] = 0.0  # w = 0 from t = 1 on
        tail = np.flatnonzero(t_hi > self.a)
        if tail.size:
            lo, hi = t_lo.reshape(-1)[tail], t_hi.reshape(-1)[tail]
            flat = out.reshape(-1)
            inside = hi < 1.0
            # w(t_i) = -ln(t_i)/dL between a and 1 (replacing c t)
            flat[tail[inside]] = (hi[inside] - lo[inside]) * (-np.log(hi[inside]) / self.dl)
            low, high = np.maximum(lo, self.a), np.minimum(hi, 1.0)
            step = high > low
            with np.errstate(divide="ignore", invalid="ignore"):
                rest = high - low - np.where(lo > 0.0, lo * np.log(high / low), 0.0)
            flat[tail[step]] += rest[step] / self.dl
        return out


def nodes_per_step(
    L_max: float, dt: float, loss_cone_deg: float, voxel_size_m: float, beam_spacing_m: float | None = None
) -> int:
    r"""Emission points per step of the expected walk: only as many as the voxels resolve and the
    light's sparseness needs.

    The lateral spread of a beam reaches a per-axis σ of about
    :math:`L \sin\alpha_D \sqrt{dt/3}` at its end (n ≈ 2/dt steps of mean square length
    :math:`(L\,dt)^2/3`, half of it per axis). Where that is under a quarter voxel the
    deposit's own kernel hides it and one point per step suffices; under one voxel, two;
    else :data:`NODES_PER_STEP`.

    Sparse light needs more (``beam_spacing_m``: the distance along the sheet between its beams,
    all layers together, i.e. path length / (start points × beams per point)). The nodes sample
    each beam's cross-section; how many samples a voxel's worth of sheet gets is
    :math:`N = m\,(v / s)\,/\max(1, (\sigma/v)^2)` (m nodes, v the voxel, s the beam spacing:
    beams per voxel along the sheet, their nodes spread over a σ² area once σ passes the voxel).
    The beam noise of the picture falls as :math:`c/\sqrt{N}`, so m is the least even number with
    :math:`N \ge (c / \text{target})^2` (:data:`SAMPLE_NOISE`, :data:`TARGET_BEAM_NOISE`), at most
    :data:`MAX_NODES_PER_STEP`. The voxel stands for the camera's pixel footprint here: *Voxel
    Size from Camera* makes it 0.56-0.67 footprints (:mod:`physics.camera`), so the rule is the
    camera's (``bench/noise_sources.py --write-camera`` measures it at each preset's camera
    default: docs/performance.md, "Beam noise at each preset's camera default"). At the camera's
    finest voxel (:data:`FINEST_CAMERA_VOXEL_M`) the footprint may be as small as the voxel: a
    pixel then holds (1 / :data:`CAMERA_VOXEL_FOOTPRINTS`)² = 2.25 times fewer voxels, and the
    samples a voxel needs grow by as much (the corona at 1920×1080 when the finest voxel was 100 m:
    0.99 footprint, beam noise 3.0 % at 64 nodes, 1.9 % at 128; at 64 m, 0.64 footprint, the cap).

    Examples
    --------
    >>> nodes_per_step(155e3, 1 / 300, 2.5, 128.0), nodes_per_step(155e3, 1 / 300, 2.5, 1000.0)
    (4, 1)

    Rays 1.45 km apart seen at 128 m voxels (the corona at its camera default) need many more:

    >>> nodes_per_step(155e3, 1 / 180, 1.5, 128.0), nodes_per_step(155e3, 1 / 180, 1.5, 128.0, 1446.0)
    (4, 36)

    At the camera's finest voxel, 64 m (the corona at 1920×1080), 2.25 times the samples, up to the
    cap; a 100 m voxel, no longer the finest, counts as 2/3 of a footprint:

    >>> nodes_per_step(155e3, 1 / 180, 1.5, 64.0, 1446.0), nodes_per_step(155e3, 1 / 180, 1.5, 100.0, 1446.0)
    (256, 76)
    """
    sigma = L_max * math.sin(math.radians(loss_cone_deg)) * math.sqrt(dt / 3.0)
    ratio = sigma / voxel_size_m
    if ratio < 0.25:
        return 1
    nodes = 2 if ratio < 1.0 else NODES_PER_STEP
    if beam_spacing_m is not None:
        need = (SAMPLE_NOISE / TARGET_BEAM_NOISE) ** 2 * max(1.0, ratio * ratio) * beam_spacing_m / voxel_size_m
        if voxel_size_m <= FINEST_CAMERA_VOXEL_M:  # the footprint may be as small as the voxel
            need /= CAMERA_VOXEL_FOOTPRINTS**2
        nodes = max(nodes, min(MAX_NODES_PER_STEP, 2 * math.ceil(need / 2.0)))
    return nodes


def _along_coefficients(alpha: float, dalpha: float) -> list[float]:
    """Coefficients of :math:`c(t) = \\int_0^t (1 - \\cos\\theta)\\,d\\tau = \\sum_k c_k t^k`, k = 1..5.

    :math:`\\theta = \\alpha - \\tau\\,\\Delta\\alpha`, series to :math:`\\theta^4`; trailing
    terms under 1e-8 are left out (with t <= 1 they move a point by at most 1e-8 of its path
    length: 2 cm on a 2000 km path, far below any voxel).
    """
    coef = [
        alpha * alpha / 2.0 - alpha**4 / 24.0,
        -(alpha * dalpha) / 2.0 + alpha**3 * dalpha / 12.0,
        dalpha * dalpha / 6.0 - alpha * alpha * dalpha * dalpha / 12.0,
        alpha * dalpha**3 / 24.0,
        -(dalpha**4) / 120.0,
    ]
    while coef and abs(coef[-1]) < 1e-8:
        coef.pop()
    return coef


@dataclass(frozen=True)
class EmissionChunk:
    """One bounded batch of emission (deflection) points.

    Attributes
    ----------
    position
        (N, 3) float64, metres, world frame (column-major: each coordinate
        is contiguous, ``position.T`` is a C-contiguous (3, N) array).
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
    return (
        np.asarray(energy_kev, dtype=np.float64) / COLLISION_ENERGY_KEV
        if np.ndim(energy_kev)
        else (float(energy_kev) / COLLISION_ENERGY_KEV)
    )


def step_from_energy(energy_kev: float) -> float:
    """Path step :math:`dt = \\min(1, 1/N(E))` (seed §3.2: 10 keV -> 1/300)."""
    return min(1.0, 1.0 / float(collisions_from_energy(float(energy_kev))))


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
    beam_power: float  # W per beam of unit weight (SheetGeometry.weight)
    nodes: int = 1  # emission points per step of the expected walk (nodes_per_step)


def plan(params: AuroraParams) -> tuple[np.ndarray, list[SheetPlan]]:
    """Field direction and per-sheet beam setup of a parameter set (nominal geometry).

    A convenience for tools and tests: :func:`physics.resolve.resolve` makes the whole plan.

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
    from .resolve import resolve

    resolved = resolve(params, light=False, motion=False)
    return resolved.descent, list(resolved.sheets)


def _along_path_order(g: SheetGeometry) -> SheetGeometry:
    """The sheet's start points sorted along the path by their material coordinate (stable).

    Beams are walked in blocks of consecutive start points and a bake's tasks are runs of blocks
    (:mod:`physics.parallel`); the sheets come layer by layer, each layer spanning the whole path,
    so in their own order every block lights nearly every voxel block of the curtain. Sorted along
    the path, a block covers one stretch: its task grids hold that stretch's voxel blocks only,
    and the merge moves each voxel block about once instead of once per task. The set of start
    points, and so the statistics of the light, is the same. The key is the coordinate before the
    curls' travel (:attr:`~physics.sheets.SheetGeometry.material`), not ``s``: a start point then
    keeps its beam, and its beam's random draws, from frame to frame.
    """
    key = g.material if g.material is not None else g.s
    order = np.argsort(key, kind="stable")
    return g.take(order)


def pool_start_points(g: SheetGeometry, spacing_m: float) -> SheetGeometry:
    """The sheet's start points pooled to a least spacing along each layer (power kept exactly).

    Each layer's start points (in the along-path order of :func:`_along_path_order`) are taken in
    runs of ``k = round(spacing_m / ds)`` neighbours, ``ds`` the layer's mean spacing
    (``length`` over its points); each run becomes its middle point, whose weight is the run's
    summed weight (1 per point where ``g.weight`` is ``None``), rescaled to mean 1. A sheet's
    power is shared by its beams in proportion to these weights (:func:`plan_sheets`), so every
    run's light, and the sheet's total, is kept; only where inside the run it starts is not.
    The kept points stay in along-path order; with ``k`` < 2 ``g`` is returned unchanged.

    Parameters
    ----------
    g
        A sheet's start points, ordered by :func:`_along_path_order`.
    spacing_m
        Least spacing of the kept start points along each layer, metres (finite, > 0).

    Raises
    ------
    ValueError
        If ``spacing_m`` is not finite and positive.

    Examples
    --------
    >>> from physics.params import load_preset
    >>> from physics.resolve import resolve
    >>> g = resolve(load_preset("folded_curtain"), light=False, motion=False).sheets[0].geometry
    >>> pooled = pool_start_points(g, 2000.0)
    >>> g.count, pooled.count, round(float(pooled.weight.mean()), 12)
    (2794, 1399, 1.0)
    """
    if not (math.isfinite(spacing_m) and spacing_m > 0.0):
        raise ValueError(f"spacing_m = {spacing_m!r} is out of range; valid range (0, inf)")
    if g.count < 2:
        return g
    keep = np.zeros(g.count, dtype=bool)
    weight = np.zeros(g.count, dtype=np.float64)
    source = g.weight if g.weight is not None else np.ones(g.count)
    pooled = False
    for layer in np.unique(g.layer):
        members = np.flatnonzero(g.layer == layer)
        k = round(spacing_m * members.size / g.length)  # sheets are longer than 0 (sheet_start_points)
        if k < 2:
            keep[members] = True
            weight[members] = source[members]
            continue
        pooled = True
        starts = np.arange(0, members.size, k)
        sizes = np.minimum(starts + k, members.size) - starts
        middle = members[starts + sizes // 2]
        keep[middle] = True
        weight[middle] = np.add.reduceat(source[members], starts)
    if not pooled:
        return g
    kept = np.flatnonzero(keep)
    w = weight[kept]
    return g.take(kept, weight=w / w.mean())


def plan_sheets(
    params: AuroraParams, b_hat: np.ndarray, d: np.ndarray, energy_flux: tuple[float, ...]
) -> list[SheetPlan]:
    """Per concrete sheet: start points, path lengths and walk constants.

    Parameters
    ----------
    params
        The parameters (at one instant: :func:`physics.motion.at_time`).
    b_hat, d
        Unit field vector and descent direction (3,), resolved once (:mod:`physics.resolve`).
    energy_flux
        Energy flux per entry of ``params.sheets``, erg cm⁻² s⁻¹ (solved once).

    Raises
    ------
    ValueError
        If start points lie above 1000 km or below ground.
    """
    bp = params.beams
    geoms = [_along_path_order(g) for g in build_sheets(params, b_hat)]
    if bp.pool_spacing_voxels is not None:
        geoms = [pool_start_points(g, bp.pool_spacing_voxels * params.grid.voxel_size_m) for g in geoms]
    noise_seed = int(np.random.SeedSequence(params.seed, spawn_key=(SPAWN_NOISE,)).generate_state(1)[0] & 0x7FFFFFFF)
    plans = []
    offset = 0
    for g in geoms:
        sheet = params.sheets[g.sheet_index]
        label = f"sheets[{g.sheet_index}]"
        top, bottom = 1e3 * sheet.top_km, 1e3 * sheet.bottom_km
        L = path_lengths(g.start_points, d, bottom, top)
        start = g.start_points
        if bp.depth_noise_km > 0.0:
            # Noise coordinates travel with the curls (physics.sheets), so frames stay coherent.
            where = g.noise_points if g.noise_points is not None else start
            shift = (
                1e3 * bp.depth_noise_km * fractal_noise3(where / (1e3 * bp.depth_noise_scale_km), noise_seed, octaves=2)
            )
            start = start + shift[:, None] * d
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
        steps += steps & 1  # even: one 64-bit draw feeds two steps
        steps_next += steps_next & 1
        beams = g.count * bp.per_point
        nodes = (
            1
            if bp.literal
            else nodes_per_step(float(L.max()), float(dt), bp.loss_cone_deg, params.grid.voxel_size_m, g.length / beams)
        )
        # >= 2: steps <= MAX_ROUND_STEPS = BLOCK_POINTS / 2. Many nodes (sparse rays) take blocks of
        # fewer beams, so a block's points, and its work arrays, stay within 4 nodes' worth.
        block_beams = max(2, BLOCK_POINTS // (steps * max(1, nodes // NODES_PER_STEP)))
        power_total = energy_flux[g.sheet_index] * (ERG / 1e-4) * g.footprint_area  # erg cm^-2 s^-1 -> W m^-2
        power_total *= float(intensity_factor(sheet, params.grid.time_s))  # pulsation, flicker (physics.motion)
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
                beam_power=power_total / beams,
                nodes=nodes,
            )
        )
        offset += beams
    return plans


def count_beams(params: AuroraParams) -> int:
    """Number of beams :func:`simulate` launches (start points x ``beams.per_point``)."""
    _, plans = plan(params)
    return int(sum(p.beams for p in plans))


def _block_rng(seed: int, g: SheetGeometry, block: int) -> np.random.Generator:
    ss = np.random.SeedSequence(int(seed), spawn_key=(SPAWN_BEAMS, g.sheet_index, g.member, int(block)))
    return np.random.Generator(np.random.SFC64(ss))


class _Scratch:
    """Work arrays of one :func:`simulate` call, reused by every round of every block."""

    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}

    def get(self, name: str, dtype: npt.DTypeLike, shape: tuple[int, ...]) -> np.ndarray:
        n = math.prod(shape)
        a = self.arrays.get(name)
        if a is None or a.size < n or a.dtype != dtype:
            a = self.arrays[name] = np.empty(n, dtype=dtype)
        return a[:n].reshape(shape)


class _Outputs:
    """The arrays a round's points are written to, under one explicit reuse rule.

    ``reuse=True`` (the bake's own streaming consumer): one set of arrays, sized for the
    largest round, takes every round, so a chunk's arrays are valid only until the next chunk
    is requested; reusing them avoids the page faults of fresh multi-megabyte allocations,
    which cost as much as the whole walk. ``reuse=False`` (:func:`simulate`'s default): every
    round gets arrays of its own, so a caller may keep its chunks.
    """

    FIELDS = (
        ("pos", np.float64, (3,)),
        ("h", np.float64, ()),
        ("bid", np.int64, ()),
        ("t", np.float32, ()),
        ("power", np.float64, ()),
        ("energy", np.float32, ()),
    )

    def __init__(self, capacity: int, reuse: bool) -> None:
        self.capacity = capacity  # points of the largest round
        self.reuse = reuse
        self.owners: list[np.ndarray] | None = None

    def get(self, n: int, energy: np.float32) -> dict[str, np.ndarray]:
        """Views for n points: pos (3, n), h, bid, t, power, energy (n,, filled)."""
        if self.reuse and self.owners is not None and self.owners[0].shape[-1] >= n:
            owners = self.owners
        else:
            size = max(n, self.capacity) if self.reuse else n  # a round has at least one point
            owners = [np.empty(lead + (size,), dtype=dt) for _, dt, lead in self.FIELDS]
            if self.reuse:
                self.owners = owners
        views = {name: a[..., :n] for (name, _, _), a in zip(self.FIELDS, owners)}
        views["energy"].fill(energy)
        return views


def _lateral_frame(d: np.ndarray) -> tuple:
    """Constants of the world-frame lateral walk for the descent direction d.

    The lateral step :math:`\\ell = m(\\cos\\psi\\,e_1 + \\sin\\psi\\,e_2)` is summed in world
    components: those on the two axes (ia, ib) least aligned with d as one complex64
    cumulative sum (``table`` holds them per azimuth), the third (ip, :math:`|d_{ip}| \\ge
    1/\\sqrt 3`) from :math:`\\ell \\cdot d = 0`: :math:`\\ell_{ip} = k_a \\ell_{ia} + k_b \\ell_{ib}`.

    Returns
    -------
    tuple
        (d, ip, ia, ib, table, ka, kb).
    """
    e1, e2 = orthonormal_basis(d)
    ip = int(np.argmax(np.abs(d)))
    ia, ib = (j for j in range(3) if j != ip)
    lateral = np.outer(_AZIMUTHS.real, e1) + np.outer(_AZIMUTHS.imag, e2)  # float32 x float64: float64
    table = (lateral[:, ia] + 1j * lateral[:, ib]).astype(np.complex64)
    return d, ip, ia, ib, table, np.float32(-d[ia] / d[ip]), np.float32(-d[ib] / d[ip])


def _place_positions(
    dest: dict[str, np.ndarray],
    shape: tuple[int, ...],
    s: np.ndarray,
    frame: tuple,
    cols: dict[str, np.ndarray],
    la: np.ndarray,
    lb: np.ndarray,
    lp: np.ndarray,
    spare: np.ndarray,
) -> None:
    """Write points Q = Q0 + s d + l (m, axis-major) into ``dest["pos"]`` and their altitudes.

    Shared by the literal walk and the expected walk. ``s``: along-field distances (m);
    ``la``, ``lb``: the lateral offsets on the frame's axes ia, ib (m); the third component
    follows from l·d = 0 (:func:`_lateral_frame`). ``lp`` and ``spare`` are float32 buffers of
    ``shape`` that this overwrites. The altitude |Q| - R goes into ``dest["h"]`` (sub-nanometre
    rounding in float64) and R is then taken off z, so the chunk's position is the transpose.
    """
    d, ip, ia, ib, _table, ka, kb = frame
    pos = dest["pos"].reshape((3,) + shape)
    q0_names = ("q0x", "q0y", "q0z")
    for j, lj in ((ia, la), (ib, lb)):
        pj = pos[j]
        np.multiply(s, d[j], out=pj)
        pj += cols[q0_names[j]]
        pj += lj
    np.multiply(la, ka, out=lp)
    np.multiply(lb, kb, out=spare)
    lp += spare
    pj = pos[ip]
    np.multiply(s, d[ip], out=pj)
    pj += cols[q0_names[ip]]
    pj += lp
    h = np.einsum("ijk,ijk->jk", pos, pos, out=dest["h"].reshape(shape))
    np.sqrt(h, out=h)
    h -= EARTH_RADIUS
    pos[2] -= EARTH_RADIUS


@dataclass
class _Steps:
    """One round's padded steps (na beams x S steps) once drawn and advanced."""

    active: np.ndarray  # (na,) block-local indices of the beams walking this round
    first: bool  # the block's first round
    k: np.ndarray  # (na, S) int32 step integers (t advances by k * unit)
    azimuth: np.ndarray  # (na, S) azimuth table indices
    cs: np.ndarray  # (na, S) cumulative step integers (t = cs * unit)
    n: np.ndarray  # (na,) points each beam makes this round (>= 1)
    finished: np.ndarray  # indices into active of beams ending this round
    walking: np.ndarray  # indices into active of beams that walk on
    nodes: int = 1  # emission points per step (the expected walk's quadrature nodes; 1 literal)

    @property
    def compact(self) -> bool:
        """Padded rows must be packed: some beam stops before the round's last step."""
        return self.finished.size > 0

    @property
    def width(self) -> int:
        """Padded points per beam this round."""
        return int(self.k.shape[1]) * self.nodes

    @property
    def points(self) -> np.ndarray:
        """(na,) points each beam makes this round."""
        return self.n * self.nodes if self.nodes != 1 else self.n


class _BlockWalk:
    """The random walk of one block of beams, in named stages per round.

    :meth:`rounds` repeats, until every beam of the block has ended:

    1.  :meth:`draw` — raw 32-bit draws: step integers (ξ) and azimuths;
    2.  :meth:`advance` — cumulative t, where each beam ends, the points' power and t;
    3.  :meth:`place` — along-field and lateral displacement, positions and altitudes;
    4.  :meth:`compact` — pack the finished beams' padded rows into the output arrays.
    """

    def __init__(
        self,
        sp: SheetPlan,
        bp: BeamParams,
        seed: int,
        frame: tuple,
        block: int,
        scratch: _Scratch,
        outputs: _Outputs,
        energy: np.float32,
    ) -> None:
        self.sp, self.frame, self.scratch, self.outputs, self.energy = sp, frame, scratch, outputs, energy
        j0 = block * sp.block_beams
        j1 = min(sp.beams, j0 + sp.block_beams)
        self.rng = _block_rng(seed, sp.geometry, block)
        nb = j1 - j0
        src = np.arange(j0, j1, dtype=np.int64) // sp.per_point
        p0 = sp.start[src]
        L = sp.L[src]
        # Each beam's power P_b: the sheet's share per beam times its start point's weight.
        weight = sp.geometry.weight
        self.beam_power = sp.beam_power * (weight[src] if weight is not None else np.ones(nb))
        self.literal = bool(bp.literal)
        self.nodes = sp.nodes
        self.unit = sp.dt * _XI_SCALE  # t per unit of the integer step
        if self.literal:
            self.t_max = 1.0 - self.rng.random(nb) * bp.path_variation
            self.threshold = np.floor(self.t_max / self.unit).astype(np.int64)  # t <= t_max  <=>  cs <= threshold
        else:
            # Every beam walks on to t = 1; its end t_max enters through the power (_ExpectedPower).
            self.t_max = np.ones(nb)
            self.threshold = np.full(nb, math.ceil(1.0 / self.unit) - 1, dtype=np.int64)  # cs <= it <=> t < 1
            self.expected_power = _ExpectedPower(bp.path_variation)
            self.var_carry = np.zeros(nb, dtype=np.float32)
            self.lattice = self.rng.random((nb, 2))  # each beam's shift of the R2 lattice (place_nodes)
        alpha = math.radians(bp.loss_cone_deg)
        dalpha = math.radians(bp.loss_cone_decrease_deg)
        f32 = np.float32
        self.poly = [f32(c) for c in _along_coefficients(alpha, dalpha)]
        self.neg_dalpha, self.alpha32 = f32(-dalpha), f32(alpha)
        # Per-beam constants, as column vectors broadcast along the steps.
        self.beam: dict[str, np.ndarray] = {
            "s_unit": L * self.unit,  # metres along the field per unit of k (before the tilt)
            "L": L,
            "L32": L.astype(f32),
            "lat_unit": (L * self.unit).astype(f32),  # metres of lateral step per unit of k
            "p_unit": self.beam_power / self.t_max * self.unit,  # W per unit of k
            "p_beam": self.beam_power,
            "q0x": p0[:, 0].copy(),  # Q0 = P0 - C, C = (0, 0, -R) the Earth's centre
            "q0y": p0[:, 1].copy(),
            "q0z": p0[:, 2] + EARTH_RADIUS,
        }
        self.bid0 = sp.beam_offset + j0
        self.nb = nb
        self.cs_carry = np.zeros(nb, dtype=np.int64)
        self.lateral_carry = np.zeros(nb, dtype=np.complex64)
        self.steps_done = 0  # steps of the rounds walked so far (the same for every walking beam)

    def rounds(self) -> Iterator[tuple[np.ndarray, ...]]:
        """Yield (position, altitude, beam_id, t, power, energy) arrays, one set per round."""
        active = np.arange(self.nb)
        S = self.sp.steps_per_round
        first = True
        buffer = 0
        k, azimuth = self.draw(active.size, S, buffer)
        while active.size:
            cols = self.beam if first else {key: v[active] for key, v in self.beam.items()}
            cols = {key: v[:, None] for key, v in cols.items()}
            steps = self.advance(active, first, k, azimuth)
            if steps.walking.size:
                # The next round's draws come now, before this round's points are placed: they are
                # the generator's next draws either way (placing draws nothing), and the literal
                # walk needs each walking beam's next step to know whether its walk ends here.
                buffer ^= 1
                k, azimuth = self.draw(steps.walking.size, self.sp.steps_per_next_round, buffer)
                if self.literal:
                    steps, keep = self.end_at_round(steps, k)
                    if keep is not None:
                        k, azimuth = k[keep], azimuth[keep]
            out = self.outputs.get(int(steps.points.sum()), self.energy)
            # Full rounds are computed in the output arrays; padded ones in scratch, then compacted.
            dest = self._padded(out, active.size * steps.width) if steps.compact else out
            if self.literal:
                self.place(steps, cols, dest)
            else:
                self.place_nodes(steps, cols, dest)
            self.compact(steps, dest, out)
            yield self._in_range(out)
            self.steps_done += S
            active = active[steps.walking]
            S = self.sp.steps_per_next_round
            first = False

    # -- stage 1 -------------------------------------------------------------------------
    def draw(self, na: int, S: int, buffer: int) -> tuple[np.ndarray, np.ndarray]:
        """One 32-bit draw per step: bits 12-31 give ξ = (2m + 1) / 2²¹ (as the odd integer
        2m + 1, int32), bits 0-11 the azimuth index. ``buffer`` (0 or 1) picks the azimuths'
        work array: a round's draws are taken while the previous round's are still in use."""
        k = self.rng.bit_generator.random_raw((na, S // 2)).view(np.uint32)
        azimuth = np.bitwise_and(
            k, np.uint32((1 << _AZIMUTH_BITS) - 1), out=self.scratch.get(f"az{buffer}", np.intp, k.shape)
        )
        k >>= np.uint32(32 - _XI_BITS - 1)
        k |= np.uint32(1)
        return k.view(np.int32), azimuth

    # -- stage 2 -------------------------------------------------------------------------
    def advance(self, active: np.ndarray, first: bool, k: np.ndarray, azimuth: np.ndarray) -> _Steps:
        """t as an exact integer cumulative sum, and the points each beam makes this round."""
        na, S = k.shape
        if first and S < (1 << (31 - _XI_BITS - 1)):
            cs = np.cumsum(k, axis=1, out=self.scratch.get("cs32", np.int32, k.shape))
        else:  # sums past 2^31
            cs = np.cumsum(k, axis=1, dtype=np.int64, out=self.scratch.get("cs", np.int64, k.shape))
            if not first:
                cs += self.cs_carry[active, None]
        threshold = self.threshold[active]
        n = np.full(na, S, dtype=np.int64)
        part = np.flatnonzero(cs[:, -1] > threshold)
        if not self.literal:
            # The step that reaches t = 1 is the beam's last (clipped to 1 in place_nodes).
            if part.size:
                n[part] = np.count_nonzero(cs[part] <= threshold[part, None], axis=1) + 1
            finished = np.zeros(na, dtype=bool)
            finished[part] = True
            return _Steps(
                active=active,
                first=first,
                k=k,
                azimuth=azimuth,
                cs=cs,
                n=n,
                finished=part,
                walking=np.flatnonzero(~finished),
                nodes=self.nodes,
            )
        if part.size:
            n[part] = np.count_nonzero(cs[part] <= threshold[part, None], axis=1)
            # A beam always makes its first deflection (see Notes). Only a first round can have
            # n = 0: a continuation round walks only beams whose next step is inside t_max
            # (end_at_round), so a beam that ended at a round's last step gets no extra point.
            np.maximum(n, 1, out=n)
        stops = n < S
        return _Steps(
            active=active,
            first=first,
            k=k,
            azimuth=azimuth,
            cs=cs,
            n=n,
            finished=np.flatnonzero(stops),
            walking=np.flatnonzero(~stops),
        )

    def end_at_round(self, steps: _Steps, k_next: np.ndarray) -> tuple[_Steps, np.ndarray | None]:
        """Literal walk: the walking beams whose next step (the first of ``k_next``, the next
        round's draws) passes t_max end at this round's last step, which takes the rest of their
        power; the rows of ``k_next`` to keep (``None``: all).

        Without this look-ahead such a beam would make a point at the next round's first step
        past t_max, one more than the renewal count of its steps (seed §3.2: the walk stops at
        the last t within t_max)."""
        cont = steps.walking
        # int32 sums only in first rounds of under 1024 steps of < 2^21 units: this one stays below 2^31
        ends = steps.cs[cont, -1] + k_next[:, 0] > self.threshold[steps.active[cont]]
        if not ends.any():
            return steps, None
        finished = np.sort(np.concatenate([steps.finished, cont[ends]]))
        steps = replace(steps, finished=finished, walking=cont[~ends])
        return steps, ~ends

    # -- stage 3 -------------------------------------------------------------------------
    def place(self, steps: _Steps, cols: dict[str, np.ndarray], dest: dict[str, np.ndarray]) -> None:
        """Power, t, positions and altitudes of every padded step, written into ``dest``."""
        f32 = np.float32
        scratch = self.scratch
        k, cs, n, active = steps.k, steps.cs, steps.n, steps.active
        shape = k.shape
        fin, cont = steps.finished, steps.walking
        d, ip, ia, ib, table, ka, kb = self.frame
        # Power: P_b (t_i - t_{i-1}) / t_max = P_b k_i unit / t_max; the last point of a
        # finishing beam takes P_b (t_max - t_{i-1}) / t_max, so a beam sums to P_b.
        power = np.multiply(k, cols["p_unit"], out=dest["power"].reshape(shape))
        if fin.size:
            last = n[fin] - 1
            prev = np.where(last > 0, cs[fin, np.maximum(last - 1, 0)], self.cs_carry[active[fin]])
            tm = self.t_max[active[fin]]
            power[fin, last] = (tm - prev * self.unit) * (self.beam_power[active[fin]] / tm)
        if cont.size:
            self.cs_carry[active[cont]] = cs[cont, -1]
        t32 = np.multiply(cs, f32(self.unit), out=dest["t"].reshape(shape), dtype=f32, casting="unsafe")
        s = np.multiply(cs, cols["s_unit"], out=scratch.get("s", np.float64, shape))  # L t
        # Tilted step: lateral increment L dt xi sin(theta) e^{i psi}, theta = alpha - t dalpha.
        w = np.multiply(t32, self.neg_dalpha, out=scratch.get("w", f32, shape))
        w += self.alpha32
        c = np.multiply(w, w, out=scratch.get("c", f32, shape))
        c *= f32(-1.0 / 6.0)
        c += f32(1.0)
        w *= c  # sin(theta), to theta^5/120
        w *= cols["lat_unit"]
        w *= k
        lat = np.take(table, steps.azimuth, out=scratch.get("lat", np.complex64, shape), mode="clip")
        lat.real *= w
        lat.imag *= w
        lab = np.cumsum(lat, axis=1, out=lat)  # (l[ia], l[ib])
        if not steps.first:
            lab += self.lateral_carry[active, None]
        if cont.size:
            self.lateral_carry[active[cont]] = lab[cont, -1]
        la, lb = lab.real, lab.imag
        # Along-field distance s = L (t - c(t)), c(t) = int_0^t (1 - cos theta) (c < 0.02, float32).
        if self.poly:
            np.multiply(t32, self.poly[-1], out=c)
            for coef in self.poly[-2::-1]:
                c += coef
                c *= t32
            c *= cols["L32"]
            s -= c
        # Q = P - C = Q0 + s d + l, axis-major (3, N); the chunk's position is its transpose
        # (an (N, 3) column-major array) once R is taken off z.
        _place_positions(dest, shape, s, self.frame, cols, la, lb, w, c)  # w and c are spent
        # t <= t_max <= 1 in integers, but float32 rounds a t within 6e-8 of 1 up to 1.0000001
        np.minimum(t32, f32(1.0), out=t32)

    # -- stage 3 (expected walk) -----------------------------------------------------------
    def place_nodes(self, steps: _Steps, cols: dict[str, np.ndarray], dest: dict[str, np.ndarray]) -> None:
        r"""The expected walk's nodes: power, t, positions and altitudes, written into ``dest``.

        Each deflection point :math:`t_i` (the last one, past t = 1, clipped to 1) becomes ``nodes``
        points sharing its expected power (:class:`_ExpectedPower`), on the beam's axis
        :math:`Q_0 + s(t_i)\hat{d}` moved laterally by :math:`\pm\sigma_i\,z`: σ² the per-axis
        variance of the literal walk's lateral displacement there given these steps,
        :math:`\tfrac12\sum_{j\le i} m_j^2` (:math:`m_j = L\,\Delta t_j \sin\theta_j`, the
        steps' lateral lengths; the azimuths, uniform, average out), and z a standard 2D normal shared by each pair of
        consecutive nodes, the pair taking +z and −z (antithetic). Pair p of a beam takes the
        p-th point of a rank-1 lattice (the R2 sequence, :cite:`Roberts2018`) shifted by the
        beam's own uniform (u, v): azimuth 2π frac(u + p g₁) and Rayleigh radius
        :math:`\sqrt{-2\ln(1 - \mathrm{frac}(v + p g_2))}`. Each z is thus exactly standard
        normal, and a beam's successive pairs fill its cross-section evenly (low discrepancy)
        instead of at random.
        """
        f32 = np.float32
        scratch = self.scratch
        k, cs, active = steps.k, steps.cs, steps.active
        na, S = k.shape
        m = steps.nodes
        shape = (na, S * m)
        cont = steps.walking
        if cont.size:
            self.cs_carry[active[cont]] = cs[cont, -1]
        d, ip, ia, ib, table, ka, kb = self.frame
        # Step bounds in t, float64 (integer sums times the unit); the last step passes t = 1.
        t_hi = np.multiply(cs, self.unit, out=scratch.get("t_hi", np.float64, (na, S)))
        t_lo = np.subtract(cs, k, out=scratch.get("t_lo", np.float64, (na, S)))  # exact: sums < 2^53
        t_lo *= self.unit
        # The deflection point's power, shared by its m nodes (padding past the end: zero).
        power = dest["power"].reshape(na, S, m)
        power[...] = (self.expected_power(t_lo, t_hi) * (cols["p_beam"] / m))[..., None]
        np.minimum(t_hi, 1.0, out=t_hi)  # the last point sits at t = 1 (every step starts below it)
        # sin(theta) at the step's end, theta = alpha - t_hi dalpha (to theta^5/120), for the lateral lengths
        th = scratch.get("th", f32, (na, S))
        th[...] = t_hi
        th *= self.neg_dalpha
        th += self.alpha32
        sq = np.multiply(th, th, out=scratch.get("sq", f32, (na, S)))
        sq *= f32(-1.0 / 6.0)
        sq += f32(1.0)
        th *= sq
        span = np.subtract(t_hi, t_lo, out=t_hi)  # t_hi is spent
        # The m nodes tile the point's step, at the midpoints of m equal parts moved on by dt/3: the
        # literal walk emits the energy lost over a step at the step's end, on average dt/3 (in t)
        # past where it was lost (E[dt^2] / (2 E[dt]) for steps dt xi), so the nodes keep the
        # literal light's centroid along the path while spreading it evenly (none past t = 1).
        tn = scratch.get("tn", np.float64, (na, S, m))
        lag = self.sp.dt / 3.0
        for j in range(m):
            np.multiply(span, (j + 0.5) / m, out=tn[..., j])
            tn[..., j] += t_lo
        tn += lag
        np.minimum(tn, 1.0, out=tn)
        t32 = dest["t"].reshape(na, S, m)
        t32[...] = tn
        # Along-field distance s = L (t - c(t)) at the nodes.
        s = tn.reshape(shape)  # tn is spent once t32 holds it
        s *= cols["L"]
        c = scratch.get("c", f32, shape)
        tf = t32.reshape(shape)
        if self.poly:
            np.multiply(tf, self.poly[-1], out=c)
            for coef in self.poly[-2::-1]:
                c += coef
                c *= tf
            c *= cols["L32"]
            s -= c
        # Lateral step lengths m_i = L (t_hi - t_lo) sin(theta(t_hi)), their running sum of squares.
        mi = sq  # sq is spent: its array takes m_i, m_i^2, then their running sum
        mi[...] = span
        mi *= cols["L32"]
        mi *= th
        np.multiply(mi, mi, out=mi)  # m_i^2
        var = np.cumsum(mi, axis=1, out=mi)
        if not steps.first:
            var += self.var_carry[active, None]
        if cont.size:
            self.var_carry[active[cont]] = var[cont, -1]
        # sigma^2 = V_i / 2 per axis at the deflection point, for each of its m nodes.
        sigma = scratch.get("sigma", f32, (na, S, m))
        var *= f32(0.5)
        np.sqrt(var, out=var)
        sigma[...] = var[..., None]
        sig = sigma.reshape(shape)
        # Pairs of consecutive nodes share z = R e^{i psi} from the beam's shifted R2 lattice, +z and -z.
        n_pairs = S * m // 2
        first_pair = self.steps_done * m // 2  # steps_done is a sum of even round lengths
        pairs = np.arange(first_pair, first_pair + n_pairs)  # (times a float generator: float64 phases)
        lattice = self.lattice[active]
        z = scratch.get("z", np.complex64, (na, n_pairs))
        phase = scratch.get("phase", np.float64, (na, n_pairs))
        index = scratch.get("lattice_index", np.intp, (na, n_pairs))
        radius = scratch.get("radius", f32, (na, n_pairs))
        for col, g, out_table in ((0, _R2[0], None), (1, _R2[1], _RAYLEIGH)):
            np.multiply(pairs, g, out=phase)
            phase += lattice[:, col, None]
            np.floor(phase, out=index, casting="unsafe")
            phase -= index
            phase *= 1 << _AZIMUTH_BITS
            np.floor(phase, out=index, casting="unsafe")
            if out_table is None:
                np.take(table, index, out=z, mode="clip")
            else:
                np.take(out_table, index, out=radius, mode="clip")
        z.real *= radius
        z.imag *= radius
        lat = np.repeat(z, 2, axis=1)
        sign = _pair_sign(S * m)
        sig *= sign
        lat.real *= sig
        lat.imag *= sig
        la, lb = lat.real, lat.imag
        _place_positions(dest, shape, s, self.frame, cols, la, lb, c, sig)  # c and sig are spent

    # -- stage 4 -------------------------------------------------------------------------
    def compact(self, steps: _Steps, dest: dict[str, np.ndarray], out: dict[str, np.ndarray]) -> None:
        """Beam ids, and the first n points of each padded row packed into the output arrays."""
        n, active = steps.points, steps.active
        na, S = steps.k.shape[0], steps.width
        if not steps.compact:
            out["bid"].reshape(na, S)[:] = (self.bid0 + active)[:, None]
            return
        # Flat indices of the first n points of each row: point i of row r is at r S + i - o_r.
        shift = np.arange(0, na * S, S, dtype=np.int64)
        shift -= np.cumsum(n)
        shift += n
        idx = np.repeat(shift, n)
        idx += np.arange(int(n.sum()), dtype=np.int64)
        for j in range(3):
            np.take(dest["pos"][j], idx, out=out["pos"][j], mode="clip")
        for name in ("h", "t", "power"):
            np.take(dest[name], idx, out=out[name], mode="clip")
        out["bid"][:] = np.repeat(self.bid0 + active, n)

    def _padded(self, out: dict[str, np.ndarray], size: int) -> dict[str, np.ndarray]:
        """Work arrays of ``size`` padded points for the fields a stage writes and :meth:`compact`
        packs (beam ids and the energy go straight into ``out``)."""
        return {
            name: self.scratch.get("pad_" + name, out[name].dtype, out[name].shape[:-1] + (size,))
            for name in ("pos", "h", "t", "power")
        }

    @staticmethod
    def _in_range(out: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
        """The round's arrays, without points outside [0, 1000] km (near-horizontal fields only)."""
        pos, h, bid, t_out, power, en = out["pos"], out["h"], out["bid"], out["t"], out["power"], out["energy"]
        if h.min() < 0.0 or h.max() > MAX_ALTITUDE:  # a round has at least one point
            keep = np.flatnonzero((h >= 0.0) & (h <= MAX_ALTITUDE))
            pos, h, bid, t_out, power, en = pos[:, keep], h[keep], bid[keep], t_out[keep], power[keep], en[keep]
        return pos.T, h, bid, t_out, power, en


def block_count(sp: SheetPlan) -> int:
    """Blocks of beams of one concrete sheet (fixed by the parameters, never by chunk sizes)."""
    return -(-sp.beams // sp.block_beams)


def _chunk_points(chunk_points: int) -> int:
    """``chunk_points`` as an int, or a ValueError naming it and its range."""
    if isinstance(chunk_points, bool) or not isinstance(chunk_points, (int, np.integer)) or chunk_points < 1:
        raise ValueError(f"chunk_points = {chunk_points!r} is out of range; valid range [1, inf)")
    return int(chunk_points)


def walk(
    sheets: Sequence[SheetPlan],
    descent: np.ndarray,
    beam_params: BeamParams,
    seed: int,
    *,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    progress: Callable[[float], None] | None = None,
    reuse: bool = False,
    blocks: list[tuple[int, int]] | None = None,
) -> Iterator[EmissionChunk]:
    """Stream the emission points of planned sheets (:func:`physics.resolve.resolve`).

    Parameters
    ----------
    sheets
        The :class:`SheetPlan` of one instant, in beam order.
    descent
        Unit descent direction (3,).
    beam_params
        The :class:`~physics.params.BeamParams` of the walk.
    seed
        The aurora's seed (each block draws from its own stream of it).
    chunk_points
        Upper bound on the points of one chunk (≥ 1).
    progress
        Optional callable receiving the fraction of beams done, in [0, 1], after each block.
    reuse
        The buffer rule (:class:`_Outputs`): ``True`` writes every round into the same arrays,
        so a chunk is valid only until the next one is requested (for consumers that use each
        chunk at once); ``False`` gives every round arrays of its own.
    blocks
        Only these ``(sheet index, block index)`` pairs, in this order (a share of the work,
        :mod:`physics.parallel`); default every block of every sheet.
    """
    chunk_points = _chunk_points(chunk_points)
    frame = _lateral_frame(descent)
    if blocks is None:
        blocks = [(i, b) for i, sp in enumerate(sheets) for b in range(block_count(sp))]
    total = sum(min(sheets[i].block_beams, sheets[i].beams - b * sheets[i].block_beams) for i, b in blocks)
    done = 0
    scratch = _Scratch()
    outputs = _Outputs(
        max((p.block_beams * max(p.steps_per_round, p.steps_per_next_round) * p.nodes for p in sheets), default=1),
        reuse,
    )
    for index, block in blocks:
        sp = sheets[index]
        walker = _BlockWalk(sp, beam_params, seed, frame, block, scratch, outputs, np.float32(sp.energy_kev))
        for pos, h, bid, t, power, en in walker.rounds():
            n = h.shape[0]
            for a in range(0, n, chunk_points):
                b = min(n, a + chunk_points)
                yield EmissionChunk(
                    position=pos[a:b], altitude=h[a:b], beam_id=bid[a:b], energy_kev=en[a:b], t=t[a:b], power=power[a:b]
                )
        done += min(sp.block_beams, sp.beams - block * sp.block_beams)
        if progress is not None:
            progress(done / total)  # a block has at least one beam
    if progress is not None and total == 0:
        progress(1.0)


def simulate(
    params: AuroraParams,
    *,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    progress: Callable[[float], None] | None = None,
) -> Iterator[EmissionChunk]:
    """Stream the emission points of an aurora (its nominal geometry) in bounded chunks.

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
        Non-empty chunks of at most ``chunk_points`` points; a caller may keep them.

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
    chunk_points = _chunk_points(chunk_points)  # before the plan: a bad value fails at once
    descent, sheets = plan(params)
    yield from walk(sheets, descent, params.beams, params.seed, chunk_points=chunk_points, progress=progress)
