# SPDX-License-Identifier: GPL-3.0-or-later
"""Baseline for bench/speed.py: the seed's beam walk (§3.2, eq. 3-4) one deflection point at a time.

A straightforward transcription, one Python loop iteration per emission point, using
``random.Random`` and ``math``: per step draw xi, advance t by dt xi, step L dt xi along
the descent direction, tilt the step by theta = alpha_D - t d_alpha around a random
azimuth 2 pi xi', emit the point. It shares the start points, L, dt and power
bookkeeping of :mod:`physics.beams` (via :func:`physics.beams.plan`), so both give the
same grids statistically (not bit for bit: the random streams differ).
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterator

import numpy as np

from physics.beams import EmissionChunk, plan
from physics.constants import EARTH_RADIUS
from physics.frame import orthonormal_basis
from physics.params import AuroraParams


def simulate_baseline(params: AuroraParams, chunk_points: int = 1 << 20) -> Iterator[EmissionChunk]:
    """Emission points of ``params`` by the per-point loop, in chunks like physics.beams.simulate."""
    d, plans = plan(params)
    e1, e2 = orthonormal_basis(d)
    d, e1, e2 = d.tolist(), e1.tolist(), e2.tolist()
    rnd = random.Random(params.seed)
    alpha = math.radians(params.beams.loss_cone_deg)
    dalpha = math.radians(params.beams.loss_cone_decrease_deg)
    dl = params.beams.path_variation
    R = EARTH_RADIUS
    buf: dict[str, list] = {k: [] for k in ("x", "y", "z", "h", "id", "t", "p")}

    def flush() -> EmissionChunk:
        pos = np.stack([np.asarray(buf["x"]), np.asarray(buf["y"]), np.asarray(buf["z"])], axis=1)
        n = pos.shape[0]
        chunk = EmissionChunk(
            pos,
            np.asarray(buf["h"]),
            np.asarray(buf["id"], dtype=np.int64),
            np.full(n, energy, np.float32),
            np.asarray(buf["t"], np.float32),
            np.asarray(buf["p"]),
        )
        for v in buf.values():
            v.clear()
        return chunk

    for sp in plans:
        energy = sp.energy_kev
        dt = sp.dt
        for j in range(sp.beams):
            m = j // sp.per_point
            x, y, z = sp.start[m].tolist()
            L = float(sp.L[m])
            t_max = 1.0 - rnd.random() * dl
            scale = sp.beam_power / t_max
            t = 0.0
            while True:
                xi = rnd.random()
                t_new = t + dt * xi
                done = t_new > t_max and t > 0.0
                if done:
                    break
                step = L * dt * xi  # eq. (3): |P' - P_old|
                theta = alpha - t_new * dalpha  # eq. (4)
                psi = 2.0 * math.pi * rnd.random()
                st, ct = math.sin(theta), math.cos(theta)
                cp, sps = math.cos(psi), math.sin(psi)
                for_d, for_1, for_2 = step * ct, step * st * cp, step * st * sps
                x += for_d * d[0] + for_1 * e1[0] + for_2 * e2[0]
                y += for_d * d[1] + for_1 * e1[1] + for_2 * e2[1]
                z += for_d * d[2] + for_1 * e1[2] + for_2 * e2[2]
                zc = z + R
                h = math.sqrt(x * x + y * y + zc * zc) - R
                last = t_new + dt > t_max  # the next step may end the beam: settle the remainder then
                buf["x"].append(x)
                buf["y"].append(y)
                buf["z"].append(z)
                buf["h"].append(h)
                buf["id"].append(sp.beam_offset + j)
                buf["t"].append(min(t_new, 1.0))
                buf["p"].append(scale * (t_new - t))
                t = t_new
                if len(buf["x"]) >= chunk_points:
                    yield flush()
            # the beam's last point takes the remainder up to t_max (as physics.beams)
            if buf["p"]:
                buf["p"][-1] += scale * (t_max - t)
            del last
    if buf["x"]:
        yield flush()
