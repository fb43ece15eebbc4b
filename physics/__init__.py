# SPDX-License-Identifier: GPL-3.0-or-later
"""Aurora physics: pure numpy, never bpy. One module per idea of the model.

-   :mod:`physics.params` : validated parameters, the range table, TOML presets.
-   :mod:`physics.frame` : tangent plane ⇄ altitude over a spherical Earth; field direction.
-   :mod:`physics.igrf` : IGRF-14 main field (inclination, declination) for a site and date.
-   :mod:`physics.sheets` : electron sheets, layers and Bézier folds (seed §3.1.1, eq. 1-2).
-   :mod:`physics.noise` : seeded 3D gradient noise (seed §3.2 depth perturbation).
-   :mod:`physics.beams` : beam random walks down the field, streamed (seed §3.2, eq. 3-4).
-   :mod:`physics.atmosphere`, :mod:`physics.deposition` : neutral atmosphere (NRLMSIS 2.1,
    USSA 1976), Fang 2010 / Fang 2008 ionization.
-   :mod:`physics.chemistry` : line yields per ion pair, with composition-dependent
    production and quenching; the per-point photon rates.
-   :mod:`physics.brightness` : altitude profiles, column brightness in rayleighs, the flux
    for a target brightness (kR, IBC class). :mod:`physics.emission` gathers both namespaces.
-   :mod:`physics.spectra` : electron spectra (monoenergetic, Maxwellian, mixtures).
-   :mod:`physics.spread` : per-line effective lifetime and diffusion length (voxel blur).
-   :mod:`physics.voxels`, :mod:`physics.vdb` : sparse per-line grids and their .vdb file.
-   :mod:`physics.rgb` : line colours (colour-science), radiance and photographic exposure.
-   :mod:`physics.bake` : the whole chain, parameters → .vdb, with progress and cancel.

``python -m physics --help`` is the command-line entry (``simulate``, ``profile``). The names
below load their module on first use, so importing :mod:`physics` stays cheap inside Blender.
"""

from __future__ import annotations

import importlib

__all__ = ["AuroraParams", "load_preset", "available_presets", "simulate", "count_beams", "EmissionChunk"]

_HOME = {
    "AuroraParams": "params",
    "load_preset": "params",
    "available_presets": "params",
    "simulate": "beams",
    "count_beams": "beams",
    "EmissionChunk": "beams",
}


def __getattr__(name: str) -> object:
    if name in _HOME:
        return getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
