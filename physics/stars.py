# SPDX-License-Identifier: GPL-3.0-or-later
"""Star catalogue, brightness and colour: the naked-eye sky on the aurora's photometric scale.

The shipped catalogue (``physics/data/stars/hipparcos_v7.npz``, made by
``tools/make_star_catalogue.py``; source and licence in ``physics/data/README.md``) holds
every Hipparcos star with V ≤ 7.0: ICRS position at epoch J1991.25, proper motion,
Hipparcos magnitude Hp and Johnson B−V.

Chain for one star:
    Hp, B−V → V (Bessell 2000, V−Hp against B−V) → illuminance E = E₀ 10^(−0.4 V) lx
    (E₀ = 2.54 × 10⁻⁶ lx for V = 0) → colour: B−V → T (Ballesteros 2012) → Planck
    spectrum → CIE 1931 XYZ → working-space RGB with luminance 1 (colour-science's CMFs).

References
----------
-   :cite:`vanLeeuwen2007` : van Leeuwen, F. (2007). Validation of the new Hipparcos
    reduction. A&A 474, 653 (CDS catalogue I/311, ``hip2.dat``).
-   :cite:`Bessell2000` : Bessell, M. S. (2000). The Hipparcos and Tycho photometric system
    passbands. PASP 112, 961, table 2 (V−Hp tabulated against B_T−V_T with Δ(B−V)).
-   :cite:`Ballesteros2012` : Ballesteros, F. J. (2012). New insights into black bodies.
    EPL 97, 34008: T = 4600 K [1/(0.92 (B−V) + 1.7) + 1/(0.92 (B−V) + 0.62)].
-   :cite:`Hollan` : J. Hollan, a star of V = 0 gives 2.54 × 10⁻⁶ lx (the usual
    L = 10.8 × 10⁴ · 10^(−0.4 m) cd m⁻² per arcsec² zero point).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .colorimetry import check_working_space, cie_1931_cmfs, luminance_weights, xyz_to_working_rgb

__all__ = [
    "CATALOGUE_PATH",
    "CATALOGUE_EPOCH",
    "V_ZERO_ILLUMINANCE_LX",
    "Catalogue",
    "load_catalogue",
    "hp_to_v",
    "v_to_illuminance",
    "bv_to_temperature",
    "blackbody_rgb",
]

CATALOGUE_PATH = Path(__file__).with_name("data") / "stars" / "hipparcos_v7.npz"
"""The shipped star catalogue (see ``physics/data/README.md``)."""

CATALOGUE_EPOCH: float = 1991.25
"""Julian epoch of the Hipparcos positions (ICRS)."""

V_ZERO_ILLUMINANCE_LX: float = 2.54e-6
"""Illuminance of a V = 0 star above the atmosphere, in lx (:cite:`Hollan`)."""

# Bessell (2000) table 2: B_T − V_T, Δ(B−V) = (B−V) − (B_T−V_T), V − Hp (mag).
_BT_VT = np.arange(-0.25, 2.0001, 0.05)
_DELTA_BV = 1e-3 * np.array(
    [
        31,
        21,
        11,
        5,
        2,
        -5,
        -10,
        -17,
        -20,
        -21,
        -23,
        -25,
        -25,
        -26,
        -30,
        -35,
        -45,
        -51,
        -60,
        -68,
        -76,
        -85,
        -94,
        -104,
        -113,
        -122,
        -131,
        -142,
        -154,
        -166,
        -178,
        -189,
        -199,
        -210,
        -222,
        -234,
        -245,
        -256,
        -266,
        -277,
        -288,
        -299,
        -309,
        -320,
        -331,
        -342,
    ]
)
_V_HP = 1e-3 * np.array(
    [
        66,
        51,
        36,
        21,
        6,
        -11,
        -25,
        -38,
        -48,
        -58,
        -69,
        -79,
        -87,
        -94,
        -101,
        -108,
        -114,
        -120,
        -127,
        -131,
        -134,
        -137,
        -142,
        -147,
        -151,
        -155,
        -158,
        -157,
        -160,
        -162,
        -164,
        -166,
        -166,
        -165,
        -164,
        -161,
        -157,
        -153,
        -148,
        -143,
        -137,
        -131,
        -125,
        -119,
        -112,
        -106,
    ]
)
_BV_TABLE = _BT_VT + _DELTA_BV  # Johnson B−V, increasing


@dataclass(frozen=True)
class Catalogue:
    """Stars as parallel arrays (one entry per star)."""

    hip: np.ndarray
    """Hipparcos number."""
    ra_rad: np.ndarray
    """ICRS right ascension at :data:`CATALOGUE_EPOCH`, radians."""
    dec_rad: np.ndarray
    """ICRS declination at :data:`CATALOGUE_EPOCH`, radians."""
    pm_ra_masyr: np.ndarray
    """Proper motion in RA times cos δ, mas yr⁻¹."""
    pm_dec_masyr: np.ndarray
    """Proper motion in declination, mas yr⁻¹."""
    hp_mag: np.ndarray
    """Hipparcos magnitude Hp."""
    b_v: np.ndarray
    """Johnson B−V colour index."""

    def __len__(self) -> int:
        return int(self.hip.size)

    @property
    def v_mag(self) -> np.ndarray:
        """Johnson V from Hp and B−V (:func:`hp_to_v`)."""
        return hp_to_v(self.hp_mag, self.b_v)

    def brighter_than(self, v_limit: float) -> Catalogue:
        """The stars with V ≤ ``v_limit``."""
        keep = self.v_mag <= v_limit
        return Catalogue(**{name: getattr(self, name)[keep] for name in self.__dataclass_fields__})


_FIELDS = ("hip", "ra_rad", "dec_rad", "pm_ra_masyr", "pm_dec_masyr", "hp_mag", "b_v")


def load_catalogue(path: Path | str | None = None) -> Catalogue:
    """Read the star catalogue (``.npz`` with the :class:`Catalogue` fields).

    Raises ``ValueError`` naming the file when it is missing or lacks a field.
    """
    path = Path(path) if path is not None else CATALOGUE_PATH
    if not path.is_file():
        raise ValueError(
            f"star catalogue file {path} is missing; reinstall the extension or rebuild it with "
            "tools/make_star_catalogue.py"
        )
    try:
        with np.load(path) as data:
            missing = [name for name in _FIELDS if name not in data]
            if missing:
                raise ValueError(f"star catalogue file {path} lacks the field(s) {', '.join(missing)}")
            arrays = {name: np.asarray(data[name]) for name in _FIELDS}
    except (OSError, EOFError, zipfile.BadZipFile) as error:
        raise ValueError(f"star catalogue file {path} cannot be read: {error}") from None
    arrays["ra_rad"] = arrays["ra_rad"].astype(np.float64)
    arrays["dec_rad"] = arrays["dec_rad"].astype(np.float64)
    for name in ("pm_ra_masyr", "pm_dec_masyr", "hp_mag", "b_v"):
        arrays[name] = arrays[name].astype(np.float64)
    return Catalogue(**arrays)


def hp_to_v(hp_mag: npt.ArrayLike, b_v: npt.ArrayLike) -> np.ndarray:
    """Johnson V from Hipparcos Hp and Johnson B−V (Bessell 2000, table 2).

    V − Hp runs from +0.07 (B−V = −0.22) through −0.13 (solar, 0.65) to −0.17 (1.2) and back
    to −0.11 (1.66); linear interpolation in B−V, held at the table's ends outside it
    (M stars redder than 1.66 are outside Bessell's calibration).
    """
    return np.asarray(hp_mag, dtype=np.float64) + np.interp(np.asarray(b_v, dtype=np.float64), _BV_TABLE, _V_HP)


def v_to_illuminance(v_mag: npt.ArrayLike) -> np.ndarray:
    """Illuminance in lx at normal incidence of a star of V magnitude (outside the atmosphere)."""
    return V_ZERO_ILLUMINANCE_LX * 10.0 ** (-0.4 * np.asarray(v_mag, dtype=np.float64))


def bv_to_temperature(b_v: npt.ArrayLike) -> np.ndarray:
    """Effective temperature in K from B−V (Ballesteros 2012), B−V clipped to −0.4..2.0.

    10,125 K at B−V = 0, 5,778 K... at 0.65 (the Sun is 5,772 K).
    """
    bv = np.clip(np.asarray(b_v, dtype=np.float64), -0.4, 2.0)
    return 4600.0 * (1.0 / (0.92 * bv + 1.7) + 1.0 / (0.92 * bv + 0.62))


def blackbody_rgb(temperature_k: npt.ArrayLike, working_space: str = "Linear Rec.709") -> np.ndarray:
    """Working-space linear RGB of a blackbody, scaled to luminance Y = 1, shape (..., 3).

    Planck's law B_λ(T) integrated against the CIE 1931 2° CMFs (5 nm steps), XYZ → RGB
    with :func:`physics.colorimetry.xyz_to_working_rgb` (D65 white, Bradford adaptation for ACEScg),
    divided by Y. Hot stars come out bluish-white, cool ones orange; no component is
    negative for 1,500–40,000 K in Rec.709 (checked by the tests), and any rounding
    negative is clipped.
    """
    check_working_space(working_space)
    t = np.asarray(temperature_k, dtype=np.float64)
    if not np.all(np.isfinite(t)) or np.any(t <= 0.0):
        raise ValueError("temperature_k must be finite and > 0 K")
    wavelengths, xyz_bar = cie_1931_cmfs()
    lam = wavelengths * 1e-9
    c2 = 1.438776877e-2  # m K, second radiation constant hc/k
    # In logarithms, each spectrum scaled to its own peak (the colour ignores the scale): λ⁻⁵ /
    # (e^x − 1) underflows to 0 for every visible λ below ~100 K and overflows e^x, and
    # ln(e^x − 1) = x + ln(1 − e^−x) holds for every x > 0.
    x = c2 / (lam * t[..., None])
    log_planck = -5.0 * np.log(lam) - x - np.log(-np.expm1(-x))
    with np.errstate(under="ignore"):  # the far tails are 0 at this scale
        planck = np.exp(log_planck - log_planck.max(axis=-1, keepdims=True))
    xyz = planck @ xyz_bar
    xyz = xyz / xyz[..., 1:2]
    rgb = xyz_to_working_rgb(xyz, working_space)
    y_row = luminance_weights(working_space)
    rgb = np.maximum(rgb, 0.0)
    return rgb / (rgb @ y_row)[..., None]
