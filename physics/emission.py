# SPDX-License-Identifier: GPL-3.0-or-later
"""The light model's public names in one namespace: :mod:`physics.chemistry` (yields,
quenching, the per-point photon rates) and :mod:`physics.brightness` (profiles, columns in
rayleighs, the flux for a target brightness), with the shared :data:`ENERGY_PER_ION_PAIR` and
the default atmosphere. Kept so that ``from physics.emission import line_profiles`` and the
like keep working; new code imports from the two modules.

Examples
--------
>>> from physics import brightness, chemistry, emission
>>> emission.line_profiles is brightness.line_profiles and emission.A_6300 == chemistry.A_6300
True
"""

from __future__ import annotations

from .atmosphere import DEFAULT_ATMOSPHERE, resolve_atmosphere
from .brightness import *  # noqa: F401,F403
from .brightness import __all__ as _brightness_all
from .chemistry import *  # noqa: F401,F403
from .chemistry import __all__ as _chemistry_all
from .constants import ENERGY_PER_ION_PAIR

__all__ = ["ENERGY_PER_ION_PAIR", "DEFAULT_ATMOSPHERE", "resolve_atmosphere", *_chemistry_all, *_brightness_all]
