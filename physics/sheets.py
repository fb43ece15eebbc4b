# SPDX-License-Identifier: GPL-3.0-or-later
"""Electron sheets: the start points of the beams (seed §3.1.1, eq. 1-2).

A sheet's centre path runs from Pi to Pf (a straight line, a polyline or an
arc of a circle such as the auroral oval) at the display's top altitude. Its
two boundary layers and ``b`` internal layers are sine curves of wavelength
:math:`\\lambda` and amplitude :math:`w`, displaced along
:math:`\\hat{u}_b = \\hat{u}_a \\times \\hat{B}`, whose initial angles are spread
evenly so the boundary layers differ by the phase shift :math:`\\varphi`.
Portions of the curves are replaced by cubic Bézier folds every
:math:`n_p` start points (randomly displaced), whose control points set the
fold's rotational stage, from a gentle bend to a closed curl. A system is
``count`` such sheets at a given spacing.

Public API
----------
-   :class:`SheetGeometry` : start points of one concrete sheet.
-   :func:`build_sheets` : all concrete sheets of an :class:`~physics.params.AuroraParams`.
-   :func:`sheet_start_points` : one sheet.
-   :func:`path_polyline` : dense centre polyline of a sheet path (m).
-   :func:`parametric_positions` : the jittered parametric steps (eq. 1's s).
-   :func:`layer_initial_angles` : initial angles of the b + 2 layers.
-   :func:`fold_bezier` : control points of one fold.
-   :func:`fold_evolution_factors` : how far each fold has wound up at an instant.
-   :func:`along_sheet_weights` : the start points' light along the sheet.
-   :func:`bezier` : evaluate cubic Bézier curves.

References
----------
-   :cite:`Baranoski2000` : seed paper, §3.1.1, eq. (1)-(2), Fig. 9-10.
-   :cite:`Hallinan1976` : Hallinan, T. J. (1976). Auroral spirals, 2.
    Theory. JGR 81(22), 3959-3965 (the sheet model the seed follows).

Notes
-----
Readings of ambiguous passages of the seed:

*   **n.** The brief and §3.1.1 call n "the number of points in each sine
    wave", while eq. (2), :math:`d_r = (D/n)(2\\pi/\\lambda)`, is the phase
    advance over a step of length :math:`D/n`. We take n per wavelength: the
    regular step along the sheet is :math:`\\lambda/n` (so
    :math:`ds = \\lambda/(nD)` in the unit parameter of eq. 1) and eq. (2)
    becomes :math:`d_r = 2\\pi\\,(D\\,ds)/\\lambda`, the phase advance over that
    step. One layer has about :math:`nD/\\lambda` start points.
*   **Jittered step.** "s_new = s_old + (ds ξ). If ξ > 0.5 then we add to
    ds, otherwise we subtract from ds" is read as: the regular step ds is
    lengthened or shortened, with equal probability (ξ > 0.5 decides), by a
    uniform random fraction of itself. With ξ uniform that is
    :math:`s_{new} = s_{old} + ds\\,(1 + j(2\\xi - 1))`, uniform in
    :math:`[(1-j)ds, (1+j)ds]`, mean ds (so the point count is kept) and
    never negative (``step_jitter`` j ≤ 1; the seed's wording is j = 1).
    The phase :math:`\\varphi_r` advances with the actual step
    (:math:`d_r` scaled by the step), so every layer stays a true sine of
    wavelength :math:`\\lambda` sampled at jittered positions.
*   **Layers.** "b internal layers" plus the two boundaries: b + 2 sine
    curves, initial angles :math:`\\varphi^i_k = \\varphi_0 + k\\varphi/(b+1)`,
    :math:`k = 0..b+1`, with a random common phase :math:`\\varphi_0` per sheet.
*   **Folds.** Fold k replaces the sheet over
    :math:`[a_k, a_k + \\Delta]` along the path (Δ = ``fold_width_km``), in
    every layer, by a cubic Bézier from the layer's sine point at
    :math:`a_k` to the one at :math:`a_k + \\Delta`, with control points
    raised by the fold amplitude H across the sheet and pulled along it by
    the stage σ: :math:`P_1 = (\\Delta a(\\sigma), y_0 + H)`,
    :math:`P_2 = (\\Delta(1 - a(\\sigma)), y_1 + H)`,
    :math:`a = 1/3 + \\sigma(3/2 - 1/3)`. σ = 0 is a gentle bend (the Bézier
    is then a degree-elevated parabola); the curve self-intersects, a closed
    curl, for σ > 4/7. Gaps between folds hold
    :math:`n_p(1 + j_f(2\\xi - 1))` start points (quasi-periodic spacing
    :math:`d_f`). The start points falling on a fold keep their order and are
    spread evenly in arc length along the Bézier, each displaced by a uniform
    random ±j_f/2 of its spacing.
*   **Evolving folds** (beyond the seed, which names "small-scale temporal variations
    associated with the formation of curls and folds" as future work). With
    ``fold_evolution`` e > 0 and a period T, fold k winds up and relaxes as
    :math:`g_k(t) = \\sin 2\\pi(t/T + \\phi_k)`, :math:`\\phi_k` uniform per fold: amplitude
    :math:`H(1 + e g_k)`, stage :math:`\\mathrm{clip}(\\sigma + e g_k/2, 0, 1)`. A fold
    that winds up also bulges further, as growing curls do (:cite:`Hallinan1976`). The
    phases come from a stream of their own, so the start points and beams are the same at
    every instant and with evolution on or off.
*   **Brightness along the sheet.** The seed varies "the number of electron beams along
    each electron sheet" (§5). With the same beams at every instant (temporal coherence), we
    vary their power instead: start point i carries
    :math:`w_i = e^{\\sigma n(m_i)} / \\langle e^{\\sigma n} \\rangle`, n a smooth Gaussian
    random function of the material arc length m (periodic over the path, so the pattern
    re-enters seamlessly with the curls; Gaussian covariance of length
    ``brightness_scale_km``, unit variance), σ = ``brightness_variation``, the mean taken
    over the sheet's start points so its power :math:`QA` is exactly kept. The weights depend
    on m alone: a start point keeps its light as it travels.
*   **Curved paths and systems.** Eq. (1)'s :math:`\\vec{u}_a` is the local
    tangent of the centre path, so a polyline or arc carries the same
    layers. Sheets of a system are offset horizontally, perpendicular to the
    path (to its left: north for an eastward path), centred on the given
    path.
*   **Degenerate field.** Where :math:`\\hat{u}_a \\parallel \\hat{B}`
    (horizontal field along the sheet) the cross product vanishes; we use the
    horizontal normal :math:`\\hat{z} \\times \\hat{u}_a`, the limit of
    :math:`\\hat{u}_a \\times \\hat{B}` as B dips below the horizontal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .frame import world_from_horizontal
from .params import AuroraParams, SheetParams

__all__ = [
    "SPAWN_SHEETS",
    "SPAWN_SHEET_TIME",
    "MAX_BRIGHTNESS_SAMPLES",
    "MIN_FOOTPRINT_WIDTH",
    "ARC_SEGMENT_DEG",
    "CURL_PULL",
    "SheetGeometry",
    "build_sheets",
    "sheet_start_points",
    "path_polyline",
    "parametric_positions",
    "layer_initial_angles",
    "fold_bezier",
    "fold_evolution_factors",
    "along_sheet_weights",
    "bezier",
]

SPAWN_SHEETS: int = 1
"""First spawn-key word of the random streams of sheet geometry (see
:func:`sheet_rng`); beams use another word, so streams never overlap."""

MIN_FOOTPRINT_WIDTH: float = 100.0
"""Smallest footprint width in metres of a sheet: a zero-thickness sheet
(w = 0) is given this width, so its energy flux still carries finite power.
Observed fine-scale arcs are ~40 m to a few hundred metres thick (:cite:`Borovsky1991`;
:cite:`Calvert1997`)."""

ARC_SEGMENT_DEG: float = 0.1
"""Angular step, degrees, of the polyline an arc path is sampled to (sagitta
under 4 m on a 2000 km circle)."""

CURL_PULL: float = 1.5
"""Along-sheet pull :math:`a(1)` (fraction of the fold width, dimensionless)
of a fold's control points at stage 1; loops form for :math:`a > 1`."""

SPAWN_SHEET_TIME: int = 0x5EE7
"""First spawn-key word of the streams of a sheet's evolution (:func:`sheet_time_rng`): the
brightness pattern along it (second word 0) and the folds' phases (1). Streams of their own, so
turning either on changes neither the start points nor the beams."""

MAX_BRIGHTNESS_SAMPLES: int = 1 << 20
"""Most samples of the brightness pattern along one sheet (at least 8 per correlation length
below it: a path 130 000 correlation lengths long)."""

_BEZIER_LENGTH_SAMPLES: int = 129


def sheet_rng(seed: int, sheet_index: int, member: int) -> np.random.Generator:
    """Generator of one concrete sheet's geometry (spawn key (1, sheet, member))."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(SPAWN_SHEETS, int(sheet_index), int(member)))
    return np.random.Generator(np.random.PCG64(ss))


def sheet_time_rng(seed: int, sheet_index: int, member: int, stream: int) -> np.random.Generator:
    """Generator of one evolution stream of a concrete sheet (spawn key (0x5EE7, stream, sheet, member))."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(SPAWN_SHEET_TIME, int(stream), int(sheet_index), int(member)))
    return np.random.Generator(np.random.PCG64(ss))


@dataclass(frozen=True)
class SheetGeometry:
    """Start points of one concrete sheet (one member of a system).

    Attributes
    ----------
    start_points
        World positions of the start points, (M, 3) float64, metres.
    layer
        Layer index of each point (0 and b + 1 are the boundaries), (M,) int64.
    s
        Arc length of each point along the centre path, (M,) float64, metres.
    on_fold
        Whether the point lies on a Bézier fold, (M,) bool.
    centre
        Centre-curve point of each start point (the sheet before the
        :math:`w \\sin\\varphi_r` displacement, folds excluded), (M, 3) float64, m.
    phase
        Phase :math:`\\varphi_r` of each point, (M,) float64, radians.
    folds
        Along-path start and end :math:`[a_k, a_k + \\Delta]` of each fold, (F, 2), metres.
    length
        Centre path length :math:`D`, metres.
    footprint_area
        Area over which the sheet's energy flux is spread, m²:
        :math:`D \\max(2w, W_{min})`, see :data:`MIN_FOOTPRINT_WIDTH`.
    sheet_index, member
        Index in ``params.sheets`` and position in the system.
    noise_points
        Where the start points' depth noise is evaluated, (M, 3) metres: the start points
        carried back along the path by the curls' travel, so the noise advects with them;
        ``None`` when nothing travels (the start points themselves).
    weight
        Relative light of each start point, (M,) float64, mean exactly 1 (brightness along the
        sheet, :func:`along_sheet_weights`); ``None`` when uniform.
    material
        Arc length of each point before the curls' travel, its material coordinate m
        (``s = (m + travel) mod D``), (M,) float64, metres: the same at every instant, so it
        orders the points the same way in every frame. ``None``: the same as ``s``.
    """

    start_points: np.ndarray
    layer: np.ndarray
    s: np.ndarray
    on_fold: np.ndarray
    centre: np.ndarray
    phase: np.ndarray
    folds: np.ndarray
    length: float
    footprint_area: float
    sheet_index: int
    member: int
    noise_points: np.ndarray | None = None
    weight: np.ndarray | None = None
    material: np.ndarray | None = None

    @property
    def count(self) -> int:
        """Number of start points M."""
        return int(self.start_points.shape[0])

    def take(self, index: np.ndarray, weight: np.ndarray | None = None) -> SheetGeometry:
        """The same sheet with only the start points ``index``, in that order.

        Every per-point field (positions, layer, arc length, fold flag, centre, phase, noise
        points, weight, material coordinate) follows its point; the per-sheet fields (folds,
        length, footprint area, indices) are kept, so the sheet's power and extent do not change.

        Parameters
        ----------
        index
            Indices of the points to keep, (K,) int; a permutation reorders the sheet.
        weight
            Relative light of the kept points, (K,) float64, replacing theirs; ``None`` keeps
            each kept point's own weight.
        """
        own = None if self.weight is None else self.weight[index]
        return replace(
            self,
            start_points=self.start_points[index],
            layer=self.layer[index],
            s=self.s[index],
            on_fold=self.on_fold[index],
            centre=self.centre[index],
            phase=self.phase[index],
            noise_points=None if self.noise_points is None else self.noise_points[index],
            weight=own if weight is None else weight,
            material=None if self.material is None else self.material[index],
        )


# -- paths -------------------------------------------------------------------------


def path_polyline(sheet: SheetParams, offset: float = 0.0) -> np.ndarray:
    """Dense centre polyline of a sheet's path on the tangent plane.

    Parameters
    ----------
    sheet
        Sheet parameters (``path``, ``points_km`` or the ``arc_*`` keys).
    offset
        Horizontal offset in metres, perpendicular to the path, positive to
        its left (a system's member).

    Returns
    -------
    numpy.ndarray
        Vertices ``(x, y)`` in metres, shape (V, 2), V ≥ 2.
    """
    if sheet.path == "arc":
        cx, cy = (1e3 * c for c in sheet.arc_center_km)
        a0, a1 = sheet.arc_start_deg, sheet.arc_end_deg
        nseg = max(16, int(math.ceil(abs(a1 - a0) / ARC_SEGMENT_DEG)))
        bearing = np.radians(np.linspace(a0, a1, nseg + 1))
        r = 1e3 * sheet.arc_radius_km
        xy = np.stack([cx + r * np.sin(bearing), cy + r * np.cos(bearing)], axis=-1)
    else:
        xy = 1e3 * np.asarray(sheet.points_km, dtype=np.float64)
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 0.0])
        xy = xy[keep]
    if offset != 0.0 and xy.shape[0] >= 2:
        d = np.diff(xy, axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        normal_seg = np.stack([-d[:, 1], d[:, 0]], axis=1)
        normal = np.empty_like(xy)
        normal[0], normal[-1] = normal_seg[0], normal_seg[-1]
        mid = normal_seg[:-1] + normal_seg[1:]
        normal[1:-1] = mid / np.maximum(np.linalg.norm(mid, axis=1, keepdims=True), 1e-12)
        xy = xy + offset * normal
    return xy


class _Polyline:
    """Arc-length evaluation of a polyline (positions and unit tangents)."""

    def __init__(self, xy: np.ndarray):
        self.xy = xy
        seg = np.diff(xy, axis=0)
        self.seglen = np.linalg.norm(seg, axis=1)
        self.tangent = seg / np.maximum(self.seglen, 1e-300)[:, None]
        self.cum = np.concatenate([[0.0], np.cumsum(self.seglen)])
        self.length = float(self.cum[-1])

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        i = np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.seglen) - 1)
        local = s - self.cum[i]
        return self.xy[i] + local[:, None] * self.tangent[i], self.tangent[i]


# -- eq. (1)-(2) building blocks -----------------------------------------------------


def parametric_positions(length: float, step: float, jitter: float, rng: np.random.Generator) -> np.ndarray:
    """Jittered parametric positions along a path (the s of eq. 1, in metres).

    Parameters
    ----------
    length
        Path length :math:`D` in metres.
    step
        Regular step :math:`D\\,ds` in metres (:math:`\\lambda/n`).
    jitter
        Jitter fraction :math:`j \\in [0, 1]`.
    rng
        Random generator.

    Returns
    -------
    numpy.ndarray
        Positions :math:`s_0 = 0 < s_1 \\leq ... \\leq D`, metres, float64:
        :math:`s_{k+1} = s_k + ds\\,(1 + j(2\\xi - 1))`, ξ uniform in [0, 1].
    """
    n_reg = int(length / step)
    draws = n_reg + 6 * int(math.sqrt(n_reg + 1)) + 16
    parts = [np.zeros(1)]
    last = 0.0
    while True:
        xi = rng.random(draws)
        s = last + np.cumsum(step * (1.0 + jitter * (2.0 * xi - 1.0)))
        inside = s <= length
        parts.append(s[inside])
        if not inside[-1]:
            break
        last = float(s[-1])
    return np.concatenate(parts)


def layer_initial_angles(layers: int, phase_shift: float, phase0: float = 0.0) -> np.ndarray:
    """Initial angles :math:`\\varphi^i_k` of the b + 2 layers.

    Parameters
    ----------
    layers
        Internal layers :math:`b \\geq 0`.
    phase_shift
        Phase shift :math:`\\varphi` in radians between the boundary layers.
    phase0
        Common phase :math:`\\varphi_0` in radians.

    Returns
    -------
    numpy.ndarray
        :math:`\\varphi_0 + k\\varphi/(b+1)`, k = 0..b+1, radians, shape (b + 2,).

    Examples
    --------
    >>> layer_initial_angles(1, 0.5).tolist()
    [0.0, 0.25, 0.5]
    """
    k = np.arange(layers + 2, dtype=np.float64)
    return phase0 + k * (phase_shift / (layers + 1))


def fold_bezier(width: float, amplitude: float, stage: float, y0: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """Control points of folds in the sheet's local frame (x along, y across).

    Parameters
    ----------
    width
        Fold width :math:`\\Delta` along the sheet, metres.
    amplitude
        Fold amplitude H across the sheet, metres.
    stage
        Rotational stage :math:`\\sigma \\in [0, 1]` (0 gentle bend, 1 closed curl).
    y0, y1
        Across-sheet offsets (m) of the layer curves at the fold's two ends, shape (K,).

    Returns
    -------
    numpy.ndarray
        Control points :math:`P_0..P_3`, shape (K, 4, 2), metres.
    """
    y0 = np.asarray(y0, dtype=np.float64)
    y1 = np.asarray(y1, dtype=np.float64)
    a = 1.0 / 3.0 + stage * (CURL_PULL - 1.0 / 3.0)
    cp = np.empty(y0.shape + (4, 2))
    cp[..., 0, 0], cp[..., 0, 1] = 0.0, y0
    cp[..., 1, 0], cp[..., 1, 1] = width * a, y0 + amplitude
    cp[..., 2, 0], cp[..., 2, 1] = width * (1.0 - a), y1 + amplitude
    cp[..., 3, 0], cp[..., 3, 1] = width, y1
    return cp


def fold_evolution_factors(sheet: SheetParams, count: int, time_s: float, rng: np.random.Generator) -> np.ndarray:
    """How far each fold has wound up at aurora time ``time_s``: :math:`g_k(t) \\in [-1, 1]`.

    Parameters
    ----------
    sheet
        Sheet parameters (``fold_evolution``, ``fold_evolution_period_s``).
    count
        Number of folds F (their phases are drawn in fold order, so fold k keeps its phase
        whatever the folds after it).
    time_s
        Aurora time in seconds.
    rng
        The folds' phase stream (:func:`sheet_time_rng` stream 1).

    Returns
    -------
    numpy.ndarray
        :math:`\\sin 2\\pi(t/T + \\phi_k)`, shape (F,); zeros when the folds do not evolve.
        Amplitude :math:`H(1 + e g_k)` and stage :math:`\\sigma + e g_k / 2` follow (module notes).
    """
    if not (sheet.fold_evolution > 0.0 and sheet.fold_evolution_period_s > 0.0) or count == 0:
        return np.zeros(count)
    phase = rng.random(count)
    return np.sin(2.0 * math.pi * (time_s / sheet.fold_evolution_period_s + phase))


def along_sheet_weights(
    material: np.ndarray, length: float, scale: float, variation: float, rng: np.random.Generator
) -> np.ndarray:
    """Relative light of start points at material arc lengths ``material``, mean 1 over them.

    Parameters
    ----------
    material
        Material arc length of each start point along the path, metres, in [0, ``length``].
    length
        Path length D, metres (the pattern is periodic over it).
    scale
        Correlation length ℓ of the pattern, metres.
    variation
        Log standard deviation σ ≥ 0.
    rng
        The pattern's stream (:func:`sheet_time_rng` stream 0).

    Returns
    -------
    numpy.ndarray
        :math:`w_i = e^{\\sigma n(m_i)}` divided by its mean over the points, (M,) float64.

    Notes
    -----
    n is a random Fourier series on the circle of circumference D whose mode k has variance
    :math:`S_k = e^{-2\\pi^2 (k\\ell/D)^2}` (the spectrum of a Gaussian covariance of length ℓ),
    synthesised by an inverse FFT on at least 8 samples per ℓ and interpolated linearly. It is
    scaled by the variance :math:`\\tfrac12 + \\sum_{k\\ge1} S_k` of the same process *with*
    its mean mode, which is then dropped: a sheet much longer than ℓ gets a unit-variance
    pattern, one much shorter nearly none (its variation would be a common factor, and the
    normalisation removes that).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> m = np.linspace(0.0, 500e3, 2001)
    >>> w = along_sheet_weights(m, 500e3, 50e3, 0.5, rng)
    >>> round(float(w.mean()), 12), bool(w.min() > 0.0)
    (1.0, True)
    """
    if variation <= 0.0 or material.size == 0:
        return np.ones(material.shape)
    n_grid = int(min(MAX_BRIGHTNESS_SAMPLES, 1 << max(6, math.ceil(math.log2(8.0 * length / scale)))))
    k = np.arange(n_grid // 2 + 1, dtype=np.float64)
    amp = np.exp(-((math.pi * k * scale / length) ** 2))  # sqrt(S_k)
    amp[0] = amp[-1] = 0.0  # no mean mode, no Nyquist mode
    coef = amp * (rng.standard_normal(k.size) - 1j * rng.standard_normal(k.size)) * (0.5 * n_grid)
    field = np.fft.irfft(coef, n_grid) / math.sqrt(0.5 + float(np.sum(amp * amp)))
    x = np.mod(np.asarray(material, dtype=np.float64) / length, 1.0) * n_grid
    i = np.floor(x).astype(np.int64) % n_grid
    f = x - np.floor(x)
    value = (1.0 - f) * field[i] + f * field[(i + 1) % n_grid]
    w = np.exp(variation * value)
    return w / w.mean()


def bezier(control: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Evaluate cubic Bézier curves.

    Parameters
    ----------
    control
        Control points, shape (..., 4, D).
    u
        Curve parameters in [0, 1], shape broadcastable to ``control[..., 0, 0]``
        with an extra trailing sample axis: (..., S).

    Returns
    -------
    numpy.ndarray
        Points, shape (..., S, D).
    """
    u = np.asarray(u, dtype=np.float64)[..., None]
    v = 1.0 - u
    c = control[..., None, :, :]
    return (
        (v**3) * c[..., 0, :] + (3 * v * v * u) * c[..., 1, :] + (3 * v * u * u) * c[..., 2, :] + (u**3) * c[..., 3, :]
    )


def _arc_length_parameter(control: np.ndarray, f: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Bézier parameter u at arc-length fraction f; control (G, 4, 2), f and group (N,)."""
    us = np.linspace(0.0, 1.0, _BEZIER_LENGTH_SAMPLES)
    pts = bezier(control, np.broadcast_to(us, control.shape[:-2] + us.shape))
    seg = np.linalg.norm(np.diff(pts, axis=-2), axis=-1)
    cum = np.concatenate([np.zeros(seg.shape[:-1] + (1,)), np.cumsum(seg, axis=-1)], axis=-1)
    cum /= np.maximum(cum[..., -1:], 1e-300)
    # One monotone table for all curves: curve g occupies [2g, 2g + 1].
    offs = 2.0 * np.arange(control.shape[0], dtype=np.float64)[:, None]
    return np.interp(2.0 * group + f, (cum + offs).ravel(), np.broadcast_to(us, cum.shape).ravel())


def _ub_directions(tangent_xy: np.ndarray, b_hat: np.ndarray) -> np.ndarray:
    """Unit :math:`\\hat{u}_a \\times \\hat{B}` per tangent, with the degenerate fallback."""
    ua = np.zeros((tangent_xy.shape[0], 3))
    ua[:, :2] = tangent_xy
    ub = np.cross(ua, b_hat)
    norm = np.linalg.norm(ub, axis=1)
    bad = norm < 1e-9
    if np.any(bad):
        ub[bad] = np.cross(np.array([0.0, 0.0, 1.0]), ua[bad])
        norm[bad] = np.linalg.norm(ub[bad], axis=1)
    return ub / norm[:, None]


# -- one sheet -------------------------------------------------------------------


def sheet_start_points(
    sheet: SheetParams,
    b_hat: np.ndarray,
    rng: np.random.Generator,
    offset: float = 0.0,
    sheet_index: int = 0,
    member: int = 0,
    travel: float = 0.0,
    time_s: float = 0.0,
    seed: int = 0,
) -> SheetGeometry:
    """Start points of one sheet, seed eq. (1)-(2) with Bézier folds.

    Parameters
    ----------
    sheet
        Sheet parameters (km, degrees as in :class:`~physics.params.SheetParams`).
    b_hat
        Unit geomagnetic field :math:`\\hat{B}`, shape (3,).
    rng
        Random generator of this sheet.
    offset
        Horizontal offset of the centre path, metres (system member).
    sheet_index, member
        Recorded in the result.
    travel
        How far, in metres, the curls have travelled along the path (``curl_speed_kms`` times
        the aurora's time; seed §5). See *Travelling curls* below.
    time_s
        Aurora time in seconds: the stage of evolving folds (:func:`fold_evolution_factors`).
    seed
        The aurora's seed: the evolution streams (:func:`sheet_time_rng`) of the folds' phases
        and of the brightness along the sheet.

    Returns
    -------
    SheetGeometry

    Notes
    -----
    :math:`P(s, \\varphi_r) = C(s) + w \\sin(\\varphi_r)\\,\\hat{u}_b(s)`, where
    :math:`C(s)` is the centre path at the top altitude (eq. 1 with
    :math:`P_i + s\\vec{u}_a` generalised to curved paths), and
    :math:`\\varphi_r = \\varphi^i_k + 2\\pi s/\\lambda` (eq. 2 accumulated over
    the actual steps). See the module notes for the readings chosen.

    *Travelling curls.* The random draws (jittered steps, fold gaps, fold jitter) are made once
    in the sheet's material coordinate m, exactly as for a still sheet, and carried along the
    path: a start point sits at :math:`s = (m + \\text{travel}) \\bmod D`, a fold starting at
    :math:`a_k` at :math:`(a_k + \\text{travel}) \\bmod D`. The pattern leaves at the path's
    end and re-enters at its start, so the point count (and with it every beam's random
    stream) is the same at every instant: consecutive frames differ by the motion, not by new
    random numbers. The layers' sine stays put (it is the sheet's shape, not a pattern on
    it): a travelling point follows it. While it travels, a fold grows over its first width
    from the path's start and shrinks over its last width before the end (amplitude and stage
    scaled by the distance, :math:`\\tau = \\min(a, D - a - \\Delta)/\\Delta` clipped to [0, 1]), so
    it never jumps at the seam; a still sheet (travel 0) keeps its folds unscaled.
    """
    b_hat = np.asarray(b_hat, dtype=np.float64)
    poly = _Polyline(path_polyline(sheet, offset))
    length = poly.length
    if not length > 0.0:
        raise ValueError("sheet path has zero length (Pi = Pf); valid: a path longer than 0 km")
    w = 1e3 * sheet.thickness_km
    lam = 1e3 * sheet.wavelength_km
    step = lam / sheet.points_per_wave
    top = 1e3 * sheet.top_km
    phi0 = 2.0 * math.pi * rng.random()
    angles = layer_initial_angles(sheet.layers, math.radians(sheet.phase_shift_deg), phi0)

    # Fold intervals along the path (shared by all layers).
    folds = []
    if sheet.fold_spacing_points > 0:
        width = 1e3 * sheet.fold_width_km
        pos = 0.0
        while True:
            gap = sheet.fold_spacing_points * (1.0 + sheet.fold_jitter * (2.0 * rng.random() - 1.0))
            a = pos + gap * step
            if a + width > length:
                break
            folds.append((a, a + width))
            pos = a + width
    folds_arr = np.asarray(folds, dtype=np.float64).reshape(-1, 2)

    s_parts, layer_parts, phase_parts = [], [], []
    for k, ang in enumerate(angles):
        s = parametric_positions(length, step, sheet.step_jitter, rng)
        s_parts.append(s)
        layer_parts.append(np.full(s.shape, k, dtype=np.int64))
        phase_parts.append(ang + (2.0 * math.pi / lam) * s)
    s = np.concatenate(s_parts)
    layer = np.concatenate(layer_parts)
    material = s
    if travel != 0.0:
        s = np.mod(material + travel, length)
        phase_parts = [angles[k] + (2.0 * math.pi / lam) * s[layer == k] for k in range(angles.shape[0])]
    phase = np.concatenate(phase_parts)

    xy, tangent = poly.at(s)
    centre = world_from_horizontal(xy, top)
    ub = _ub_directions(tangent, b_hat)
    points = centre + (w * np.sin(phase))[:, None] * ub
    on_fold = np.zeros(s.shape, dtype=bool)

    noise_points = None
    if travel != 0.0:
        # The noise is a field carried along with the pattern: evaluated where the point was
        # before travelling (along the local tangent), it is continuous in space at every instant.
        back = np.zeros((s.shape[0], 3))
        back[:, :2] = tangent * travel
        noise_points = points - back
    world_folds = folds_arr
    taper = np.ones(folds_arr.shape[0])
    if travel != 0.0 and folds_arr.shape[0]:
        width = 1e3 * sheet.fold_width_km
        start_w = np.mod(folds_arr[:, 0] + travel, length)
        world_folds = np.stack([start_w, start_w + width], axis=1)
        taper = np.clip(np.minimum(start_w, length - start_w - width) / width, 0.0, 1.0)

    if folds_arr.shape[0]:
        width = 1e3 * sheet.fold_width_km
        # Evolving folds: amplitude H (1 + e g), stage sigma + e g / 2 (g = 0: as set).
        grow = sheet.fold_evolution * fold_evolution_factors(
            sheet, folds_arr.shape[0], time_s, sheet_time_rng(seed, sheet_index, member, 1)
        )
        amp = 1e3 * sheet.fold_amplitude_km * (1.0 + grow) * taper
        stage = np.clip(sheet.fold_stage + 0.5 * grow, 0.0, 1.0) * taper
        fold_id = np.searchsorted(folds_arr[:, 0], material, side="right") - 1
        inside = (fold_id >= 0) & (material <= folds_arr[np.maximum(fold_id, 0), 1])
        inside &= taper[np.maximum(fold_id, 0)] > 0.0
        on_fold = inside
        ends = world_folds.reshape(-1)
        exy, etan = poly.at(ends)
        e_centre = world_from_horizontal(exy, top).reshape(-1, 2, 3)
        e_ub = _ub_directions(etan, b_hat).reshape(-1, 2, 3)
        flat_tan3 = np.zeros((ends.shape[0], 3))
        flat_tan3[:, :2] = etan
        e_tan3 = flat_tan3.reshape(-1, 2, 3)
        jf = sheet.fold_jitter
        nl = angles.shape[0]
        sel = np.flatnonzero(inside)
        key = fold_id[sel] * nl + layer[sel]
        order = np.argsort(key, kind="stable")
        sel, key = sel[order], key[order]
        groups, first, counts = np.unique(key, return_index=True, return_counts=True)
        g_fold, g_layer = groups // nl, groups % nl
        a0 = world_folds[g_fold, 0]
        y0 = w * np.sin(angles[g_layer] + (2.0 * math.pi / lam) * a0)
        y1 = w * np.sin(angles[g_layer] + (2.0 * math.pi / lam) * (a0 + width))
        cp = fold_bezier(width, amp[g_fold], stage[g_fold], y0, y1)  # (G, 4, 2)
        gi = np.repeat(np.arange(groups.shape[0]), counts)
        m = counts[gi].astype(np.float64)
        f = (material[sel] - folds_arr[g_fold[gi], 0]) / width + (jf / m) * (rng.random(sel.shape[0]) - 0.5)
        f = np.clip(f, 0.0, 1.0)
        u = _arc_length_parameter(cp, f, gi)
        us = u[:, None]
        v = 1.0 - us
        c = cp[gi]
        loc = (v**3) * c[:, 0] + (3 * v * v * us) * c[:, 1] + (3 * v * us * us) * c[:, 2] + (us**3) * c[:, 3]
        points[sel] = e_centre[g_fold[gi], 0] + loc[:, :1] * e_tan3[g_fold[gi], 0] + loc[:, 1:2] * e_ub[g_fold[gi], 0]
        if noise_points is not None:
            noise_points[sel] = points[sel] - travel * e_tan3[g_fold[gi], 0]

    weight = None
    if sheet.brightness_variation > 0.0:
        weight = along_sheet_weights(
            material,
            length,
            1e3 * sheet.brightness_scale_km,
            sheet.brightness_variation,
            sheet_time_rng(seed, sheet_index, member, 0),
        )
    footprint = length * max(2.0 * w, MIN_FOOTPRINT_WIDTH)
    return SheetGeometry(
        start_points=points,
        layer=layer,
        s=s,
        on_fold=on_fold,
        centre=centre,
        phase=phase,
        folds=folds_arr,
        length=length,
        footprint_area=footprint,
        sheet_index=sheet_index,
        member=member,
        noise_points=noise_points,
        weight=weight,
        material=material,
    )


def build_sheets(params: AuroraParams, b_hat: np.ndarray) -> list[SheetGeometry]:
    """All concrete sheets of a parameter set (systems expanded).

    Parameters
    ----------
    params
        Validated parameters.
    b_hat
        Unit geomagnetic field :math:`\\hat{B}`, shape (3,).

    Returns
    -------
    list of SheetGeometry
        In order of ``params.sheets``, members of a system in order of offset.
    """
    out = []
    for i, sheet in enumerate(params.sheets):
        travel = 1e3 * sheet.curl_speed_kms * params.grid.time_s  # m along the path (seed §5)
        for j in range(sheet.count):
            offset = 1e3 * sheet.spacing_km * (j - 0.5 * (sheet.count - 1))
            rng = sheet_rng(params.seed, i, j)
            out.append(
                sheet_start_points(
                    sheet, b_hat, rng, offset, i, j, travel=travel, time_s=params.grid.time_s, seed=params.seed
                )
            )
    return out
