# SPDX-License-Identifier: GPL-3.0-or-later
"""Small deterministic 3D gradient noise (Perlin's improved noise), in numpy.

Used for the seed's correlated perturbation of the beams' start points
along the field (§3.2): neighbouring beams get similar offsets, so their end
depths are correlated.

Public functions
----------------
-   :func:`permutation_table` : the seeded 512-entry lattice hash.
-   :func:`gradient_noise3` : one octave of 3D gradient noise in [-1, 1].
-   :func:`fractal_noise3` : a sum of octaves, normalised to [-1, 1].

References
----------
-   :cite:`Perlin2002` : Perlin, K. (2002). Improving noise. ACM Transactions
    on Graphics, 21(3), 681-682. doi:10.1145/566654.566636
-   :cite:`Baranoski2000` : seed paper, §3.2 (reference [28] there is
    Perlin's noise).
"""

from __future__ import annotations

import numpy as np

__all__ = ["GRADIENTS", "permutation_table", "gradient_noise3", "fractal_noise3"]

GRADIENTS: np.ndarray = np.array(
    [
        [1, 1, 0],
        [-1, 1, 0],
        [1, -1, 0],
        [-1, -1, 0],
        [1, 0, 1],
        [-1, 0, 1],
        [1, 0, -1],
        [-1, 0, -1],
        [0, 1, 1],
        [0, -1, 1],
        [0, 1, -1],
        [0, -1, -1],
        [1, 1, 0],
        [-1, 1, 0],
        [0, -1, 1],
        [0, -1, -1],
    ],
    dtype=np.float64,
)
"""The 16 lattice gradients of :cite:`Perlin2002` (12 cube-edge directions,
four repeated), dimensionless."""


def permutation_table(seed: int) -> np.ndarray:
    """The seeded lattice hash: a permutation of 0..255, repeated twice.

    Parameters
    ----------
    seed
        Non-negative integer seed.

    Returns
    -------
    numpy.ndarray
        Shape (512,), int64.
    """
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed))))
    p = rng.permutation(256).astype(np.int64)
    return np.concatenate([p, p])


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def gradient_noise3(points: np.ndarray, seed: int) -> np.ndarray:
    """One octave of 3D gradient noise at points given in lattice units.

    Parameters
    ----------
    points
        Sample positions, shape (..., 3), in lattice units (one unit is the
        correlation length; divide world metres by it first).
    seed
        Integer seed of the lattice hash.

    Returns
    -------
    numpy.ndarray
        Noise values in [-1, 1] (the rare excursions of improved noise just
        past 1 are clipped), shape (...), float64; exactly 0 at lattice points; deterministic for a given seed on every platform.

    Raises
    ------
    ValueError
        If any coordinate is not finite.

    Examples
    --------
    >>> float(gradient_noise3(np.zeros(3), seed=1))
    0.0
    """
    p = np.asarray(points, dtype=np.float64)
    if not np.all(np.isfinite(p)):
        raise ValueError("gradient_noise3: non-finite sample position")
    shape = p.shape[:-1]
    p = p.reshape(-1, 3)
    perm = permutation_table(seed)
    fl = np.floor(p)
    cell = fl.astype(np.int64) & 255
    f = p - fl
    u = _fade(f)
    xi, yi, zi = cell[:, 0], cell[:, 1], cell[:, 2]
    result = np.zeros(p.shape[0])
    # Trilinear blend of the 8 corner contributions.
    for dx in (0, 1):
        wx = u[:, 0] if dx else 1.0 - u[:, 0]
        for dy in (0, 1):
            wy = u[:, 1] if dy else 1.0 - u[:, 1]
            for dz in (0, 1):
                wz = u[:, 2] if dz else 1.0 - u[:, 2]
                h = perm[perm[perm[xi + dx] + yi + dy] + zi + dz] & 15
                g = GRADIENTS[h]
                dot = g[:, 0] * (f[:, 0] - dx) + g[:, 1] * (f[:, 1] - dy) + g[:, 2] * (f[:, 2] - dz)
                result += wx * wy * wz * dot
    return np.clip(result, -1.0, 1.0).reshape(shape)


def fractal_noise3(points: np.ndarray, seed: int, octaves: int = 3, persistence: float = 0.5) -> np.ndarray:
    """Sum of ``octaves`` octaves of :func:`gradient_noise3`, normalised to [-1, 1].

    Parameters
    ----------
    points
        Sample positions, shape (..., 3), lattice units of the first octave.
    seed
        Integer seed; octave ``k`` uses seed ``seed + k``.
    octaves
        Number of octaves :math:`K \\geq 1`.
    persistence
        Amplitude ratio between successive octaves, dimensionless, in (0, 1].

    Returns
    -------
    numpy.ndarray
        Values in [-1, 1], shape (...), float64.
    """
    if octaves < 1:
        raise ValueError(f"octaves = {octaves!r} is out of range [1, inf)")
    p = np.asarray(points, dtype=np.float64)
    total = np.zeros(p.shape[:-1])
    amp, norm, freq = 1.0, 0.0, 1.0
    for k in range(int(octaves)):
        total += amp * gradient_noise3(p * freq, seed + k)
        norm += amp
        amp *= persistence
        freq *= 2.0
    return total / norm
