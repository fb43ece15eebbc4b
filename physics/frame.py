# SPDX-License-Identifier: GPL-3.0-or-later
"""World frame: local tangent plane at the observer over a spherical Earth.

The world frame is Blender's: +X east, +Y north, +Z up, metres, observer at
the origin on the ground. The Earth is a sphere of radius
:data:`physics.constants.EARTH_RADIUS` centred at :math:`(0, 0, -R_E)`, so
altitude is measured along the local vertical of each point, not along +Z,
and a curtain 500 km away sits at the right height above the horizon.

Public functions
----------------
-   :func:`altitude` : world position -> altitude above the sphere (m).
-   :func:`world_from_horizontal` : tangent-plane (x, y) + altitude -> world
    position on the sphere shell of that altitude.
-   :func:`local_up` : unit local vertical at world positions.
-   :func:`field_direction` : geomagnetic field unit vector
    :math:`\\hat{B}` from inclination and declination.
-   :func:`descent_direction` : the unit direction in which beams precipitate
    (along :math:`\\pm\\hat{B}`, always downward).
-   :func:`orthonormal_basis` : two unit vectors completing a direction to a
    right-handed orthonormal frame (robust for any direction).

References
----------
-   :cite:`Baranoski2000` : Baranoski, G. V. G., Rokne, J. G., Shirley, P.,
    Trondsen, T. S., & Bastos, R. (2000). Simulating the Aurora Borealis.
    Pacific Graphics 2000, 2-14. doi:10.1109/PCCGA.2000.883852 (§2.1, Fig. 8).
"""

from __future__ import annotations

import numpy as np

from .constants import EARTH_RADIUS

__all__ = [
    "HORIZONTAL_FIELD_TOLERANCE",
    "altitude",
    "world_from_horizontal",
    "local_up",
    "field_direction",
    "descent_direction",
    "orthonormal_basis",
]

HORIZONTAL_FIELD_TOLERANCE: float = 1e-12
"""Vertical component of :math:`\\hat{B}` (dimensionless) under which the field
is treated as exactly horizontal: beams then walk along :math:`+\\hat{B}`."""


def altitude(position: np.ndarray) -> np.ndarray:
    """Altitude :math:`h` above the spherical Earth of world positions.

    Parameters
    ----------
    position
        World positions :math:`P`, shape (..., 3), metres.

    Returns
    -------
    numpy.ndarray
        Altitude :math:`h = |P - C| - R_E` in metres, shape (...), float64,
        with :math:`C = (0, 0, -R_E)`.

    Notes
    -----
    Evaluated as :math:`h = (x^2 + y^2 + z^2 + 2 z R_E) / (|P - C| + R_E)`,
    which avoids the cancellation of :math:`|P - C| - R_E` (two numbers near
    6.4e6 m) and keeps sub-millimetre precision in float64.

    Examples
    --------
    >>> float(altitude(np.array([0.0, 0.0, 100e3])))
    100000.0
    """
    p = np.asarray(position, dtype=np.float64)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    zc = z + EARTH_RADIUS
    r = np.sqrt(x * x + y * y + zc * zc)
    return (x * x + y * y + z * (z + 2.0 * EARTH_RADIUS)) / (r + EARTH_RADIUS)


def world_from_horizontal(xy: np.ndarray, h: np.ndarray | float) -> np.ndarray:
    """World position above tangent-plane coordinates at a given altitude.

    The point keeps the tangent-plane coordinates ``(x, y)`` and takes the
    ``z`` that puts it on the sphere of radius :math:`R_E + h`.

    Parameters
    ----------
    xy
        Tangent-plane coordinates ``(x, y)`` (east, north), shape (..., 2),
        metres.
    h
        Altitude :math:`h` above the sphere, metres, broadcastable to
        ``xy[..., 0]``.

    Returns
    -------
    numpy.ndarray
        World positions, shape (..., 3), float64, metres.

    Raises
    ------
    ValueError
        If :math:`x^2 + y^2 > (R_E + h)^2` (no such point exists), or if the
        input is not finite.

    Examples
    --------
    >>> p = world_from_horizontal(np.array([0.0, 200e3]), 100e3)
    >>> round(float(altitude(p)), 6)
    100000.0
    """
    xy = np.asarray(xy, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64)
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(h))):
        raise ValueError("world_from_horizontal: non-finite coordinates or altitude")
    rho2 = xy[..., 0] ** 2 + xy[..., 1] ** 2
    r = EARTH_RADIUS + h
    if np.any(rho2 > r * r):
        raise ValueError(
            "world_from_horizontal: horizontal distance exceeds the radius of the "
            "altitude shell (point beyond the horizon of a sphere)"
        )
    z = np.sqrt(r * r - rho2) - EARTH_RADIUS
    out = np.empty(xy.shape[:-1] + (3,), dtype=np.float64)
    out[..., 0] = xy[..., 0]
    out[..., 1] = xy[..., 1]
    out[..., 2] = z
    return out


def local_up(position: np.ndarray) -> np.ndarray:
    """Unit local vertical :math:`(P - C)/|P - C|` at world positions.

    Parameters
    ----------
    position
        World positions, shape (..., 3), metres.

    Returns
    -------
    numpy.ndarray
        Unit vectors, shape (..., 3), float64.
    """
    p = np.array(position, dtype=np.float64, copy=True)
    p[..., 2] += EARTH_RADIUS
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


def field_direction(inclination_deg: float, declination_deg: float) -> np.ndarray:
    """Unit geomagnetic field direction :math:`\\hat{B}` in the world frame.

    Parameters
    ----------
    inclination_deg
        Inclination (dip) :math:`I` in degrees, positive when the field points
        below the horizontal (northern hemisphere), in [-90, 90].
    declination_deg
        Declination :math:`D` in degrees, the azimuth of the horizontal field
        component east of geographic north, in [-180, 180].

    Returns
    -------
    numpy.ndarray
        :math:`\\hat{B} = (\\cos I \\sin D, \\cos I \\cos D, -\\sin I)`,
        shape (3,), float64.

    Raises
    ------
    ValueError
        If an angle is not finite or out of range.

    Notes
    -----
    The field is taken as uniform over the scene (its direction at the
    observer); over a 600 km display the dipole's direction changes by a few
    degrees at most.

    Examples
    --------
    >>> field_direction(90.0, 0.0).round(12).tolist()
    [0.0, 0.0, -1.0]
    """
    inc = float(inclination_deg)
    dec = float(declination_deg)
    if not (np.isfinite(inc) and -90.0 <= inc <= 90.0):
        raise ValueError(f"inclination_deg = {inc!r} is out of range [-90, 90] deg")
    if not (np.isfinite(dec) and -180.0 <= dec <= 180.0):
        raise ValueError(f"declination_deg = {dec!r} is out of range [-180, 180] deg")
    i = np.radians(inc)
    d = np.radians(dec)
    b = np.array([np.cos(i) * np.sin(d), np.cos(i) * np.cos(d), -np.sin(i)])
    return b / np.linalg.norm(b)


def descent_direction(b_hat: np.ndarray) -> np.ndarray:
    """Direction in which beams precipitate: :math:`\\pm\\hat{B}`, downward.

    Parameters
    ----------
    b_hat
        Unit field direction :math:`\\hat{B}`, shape (3,).

    Returns
    -------
    numpy.ndarray
        :math:`\\hat{B}` if it points down (northern hemisphere),
        :math:`-\\hat{B}` if it points up (southern hemisphere); a horizontal
        field (inclination 0) is returned unchanged, so beams walk along
        :math:`+\\hat{B}` and never hang.

    Examples
    --------
    >>> bool(descent_direction(field_direction(-70.0, 0.0))[2] < 0)
    True
    """
    b = np.asarray(b_hat, dtype=np.float64)
    if b[2] > HORIZONTAL_FIELD_TOLERANCE:
        return -b
    return b.copy()


def orthonormal_basis(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors :math:`e_1, e_2` with :math:`(e_1, e_2, \\hat{d})` right-handed orthonormal.

    Parameters
    ----------
    direction
        Unit direction :math:`\\hat{d}`, shape (3,).

    Returns
    -------
    tuple of numpy.ndarray
        :math:`e_1, e_2`, each shape (3,), float64.

    Notes
    -----
    :math:`e_1` is built from the world axis least aligned with
    :math:`\\hat{d}`, so the construction never divides by a small number,
    for vertical and horizontal directions alike.
    """
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(d)))] = 1.0
    e1 = np.cross(axis, d)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    return e1, e2
