# SPDX-License-Identifier: GPL-3.0-or-later
"""Procedural conifers in pure numpy: spruce and pine meshes for Geometry-Nodes instancing.

A tree is a tapered trunk plus branch whorls. Each branch is a drooping blade (a flat
four-triangle pyramid: two upper faces, two lower faces) reaching the crown radius

    r(z) = R · (1 − z/H)^p,   z ≥ crown base,

with H/R ≈ 6–10 for boreal spruce (a modelling choice, not a measured proportion). Whorls sit every ~0.3–0.5 m
(spruce) or ~0.7 m (pine), turned by the golden angle so branches of successive whorls fill the
gaps. Inside the blades a closed cone of needles (the crown's core, half the crown radius) keeps
the sky from showing through the middle of a crown, as it does not in a real spruce: from a few
tens of metres on, the gaps between blades are smaller than a pixel and would only be grain.
Up-facing branch surfaces carry snow (a per-face value 0..1 from the face normal's z and a
per-branch draw), which the material mixes with needles; the trunk never does.

Nothing here imports bpy: :func:`conifer_mesh` returns arrays that :mod:`.landscape` writes into
a mesh once per variant, and the forest instances those few meshes thousands of times.
Heights in metres; a variant is built at its nominal height and scaled per instance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


@dataclass(frozen=True)
class ConiferShape:
    """Proportions of one conifer variant (metres, degrees)."""

    kind: str = "spruce"
    height_m: float = 12.0
    slenderness: float = 7.0  # H / R
    taper_power: float = 1.0  # p in r(z) = R (1 − z/H)^p
    crown_base: float = 0.06  # first whorl, as a fraction of H
    whorl_spacing_m: float = 0.4
    branches_per_whorl: int = 9
    droop_deg: float = 28.0  # droop of the lowest branches; the top ones rise a little
    blade_width: float = 0.32  # half-width at mid-length, as a fraction of branch length
    snow_cover: float = 0.7  # share of branches holding snow
    core: float = 0.5  # radius of the crown's opaque core, as a fraction of r(z) (0: none)
    seed: int = 0

    def __post_init__(self):
        checks = (
            ("height_m", 1.0, 80.0),
            ("slenderness", 1.5, 30.0),
            ("taper_power", 0.2, 3.0),
            ("crown_base", 0.0, 0.9),
            ("whorl_spacing_m", 0.05, 5.0),
            ("droop_deg", -30.0, 80.0),
            ("blade_width", 0.02, 1.0),
            ("snow_cover", 0.0, 1.0),
            ("core", 0.0, 0.95),
        )
        for name, low, high in checks:
            value = getattr(self, name)
            if not (low <= value <= high):
                raise ValueError(f"conifer {name} = {value} is outside the valid range {low:g}..{high:g}")
        if not 2 <= self.branches_per_whorl <= 24:
            raise ValueError(f"conifer branches_per_whorl = {self.branches_per_whorl} is outside 2..24")
        if self.kind not in ("spruce", "pine"):
            raise ValueError(f"conifer kind '{self.kind}' must be 'spruce' or 'pine'")

    @property
    def radius_m(self) -> float:
        return self.height_m / self.slenderness


def crown_radius(z_m, height_m: float, radius_m: float, power: float):
    """Crown radius r(z) = R (1 − z/H)^p in metres (0 at and above the top, R at the ground)."""
    z = np.asarray(z_m, dtype=np.float64)
    return radius_m * np.clip(1.0 - z / height_m, 0.0, 1.0) ** power


def whorl_heights(shape: ConiferShape, rng: np.random.Generator) -> np.ndarray:
    """Heights of the branch whorls in metres: crown base to just under the top, jittered ±20 %."""
    start = shape.crown_base * shape.height_m
    top = shape.height_m * 0.97
    count = max(int((top - start) / shape.whorl_spacing_m), 2)
    z = np.linspace(start, top, count)
    z[1:-1] += rng.uniform(-0.2, 0.2, count - 2) * shape.whorl_spacing_m
    return np.sort(z)


@dataclass
class ConiferMesh:
    """Triangle mesh of one conifer: vertices (N, 3) m, faces (M, 3), per-face snow and material."""

    vertices: np.ndarray
    faces: np.ndarray
    snow: np.ndarray  # 0..1 per face
    material: np.ndarray  # 0 bark, 1 needles (per face)

    def face_normals(self) -> np.ndarray:
        a, b, c = (self.vertices[self.faces[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def _outward(vertices, faces, centres):
    """Flip each triangle so its normal points away from ``centres`` (one per face)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    inward = np.sum(n * ((a + b + c) / 3.0 - centres), axis=1) < 0.0
    faces = faces.copy()
    faces[inward] = faces[inward][:, [0, 2, 1]]
    return faces


def _trunk(shape: ConiferShape, sides: int = 6):
    base_r = shape.height_m / 70.0
    levels = np.array([-0.3, shape.height_m * 0.5, shape.height_m])
    radii = np.array([base_r, base_r * 0.55, base_r * 0.05])
    angles = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    vertices = np.array([(r * math.cos(a), r * math.sin(a), z) for z, r in zip(levels, radii) for a in angles])
    faces = []
    for ring in range(len(levels) - 1):
        for k in range(sides):
            i0, i1 = ring * sides + k, ring * sides + (k + 1) % sides
            faces += [(i0, i1, i1 + sides), (i0, i1 + sides, i0 + sides)]
    faces = np.array(faces)
    centres = np.zeros((len(faces), 3))
    centres[:, 2] = vertices[faces].mean(axis=1)[:, 2]
    return vertices, _outward(vertices, faces, centres)


def conifer_mesh(shape: ConiferShape) -> ConiferMesh:
    """Build the mesh of one variant (deterministic for a given shape and seed)."""
    rng = np.random.default_rng(shape.seed)
    trunk_v, trunk_f = _trunk(shape)
    z = whorl_heights(shape, rng)
    n_b = shape.branches_per_whorl
    zz = np.repeat(z, n_b)
    azimuth = (
        np.repeat(np.arange(len(z)) * GOLDEN_ANGLE, n_b)
        + np.tile(np.arange(n_b) * 2.0 * np.pi / n_b, len(z))
        + rng.uniform(-0.25, 0.25, len(zz)) * 2.0 * np.pi / n_b
    )
    reach = crown_radius(zz, shape.height_m, shape.radius_m, shape.taper_power)
    length = np.maximum(reach * rng.uniform(0.8, 1.08, len(zz)), 0.05)
    # Lower branches droop most; near the top they rise a little (the leader's whorls).
    droop = np.radians(shape.droop_deg * (1.0 - zz / shape.height_m) - 8.0 * (zz / shape.height_m) ** 4)
    out = np.stack([np.cos(azimuth), np.sin(azimuth), np.zeros_like(azimuth)], axis=1)
    side = np.stack([-np.sin(azimuth), np.cos(azimuth), np.zeros_like(azimuth)], axis=1)
    up = np.array([0.0, 0.0, 1.0])
    root = np.zeros((len(zz), 3))
    root[:, 2] = zz
    tip = root + out * (length * np.cos(droop))[:, None] - up * (length * np.sin(droop))[:, None]
    # Mid-length: sags a little below the chord (a drooping branch bends), spreads sideways.
    mid = 0.5 * (root + tip) - up * (0.08 * length)[:, None]
    half_width = (shape.blade_width * length)[:, None]
    # Foliage depth: a blade spans most of the gap to the next whorl up, so seen from the side
    # the crown reads as a dense, layered silhouette rather than a stick with twigs.
    thickness = np.minimum(0.7 * shape.whorl_spacing_m + 0.1 * length, 0.6 * length + 0.05)[:, None]
    root_top = root + up * thickness
    root_bottom = root - up * 0.3 * thickness
    left, right = mid + side * half_width, mid - side * half_width
    # Five vertices per blade: root_top 0, root_bottom 1, left 2, right 3, tip 4.
    blade_v = np.stack([root_top, root_bottom, left, right, tip], axis=1).reshape(-1, 3)
    base = (np.arange(len(zz)) * 5)[:, None]
    local = np.array([(0, 2, 4), (0, 4, 3), (1, 4, 2), (1, 3, 4)])
    blade_f = (base[:, None, :] + local[None, :, :]).reshape(-1, 3)
    centre = (root_top + root_bottom + left + right + tip) / 5.0  # inside the convex blade
    blade_f = _outward(blade_v, blade_f, np.repeat(centre, 4, axis=0))

    vertices = np.concatenate([trunk_v, blade_v])
    faces = np.concatenate([trunk_f, blade_f + len(trunk_v)])
    material = np.concatenate([np.zeros(len(trunk_f), dtype=np.int64), np.ones(len(blade_f), dtype=np.int64)])
    mesh = ConiferMesh(vertices=vertices, faces=faces, snow=np.zeros(len(faces)), material=material)
    # Snow settles where the surface faces up (normal z from 0.35 to 0.75: smoothstep), on the
    # share ``snow_cover`` of branches; the trunk and undersides stay dark.
    t = np.clip((mesh.face_normals()[len(trunk_f) :, 2] - 0.35) / 0.4, 0.0, 1.0)
    holds = np.repeat(rng.random(len(zz)) < shape.snow_cover, 4)
    mesh.snow[len(trunk_f) :] = t * t * (3.0 - 2.0 * t) * holds
    if shape.core > 0.0:
        mesh = _with_core(mesh, shape, z[0], z[-1])
    return mesh


def _with_core(mesh: ConiferMesh, shape: ConiferShape, bottom_m: float, top_m: float, sides: int = 8):
    """Add the crown's core: a closed cone of needles (no snow) of radius ``shape.core`` · r(z)
    from the lowest whorl to the leader. Inside a real crown the shoots of many whorls overlap so
    densely that no sky shows through; the blades alone leave gaps smaller than a pixel from a
    few tens of metres on, and each such pixel's samples see tree or sky at random (grain)."""
    levels = np.linspace(bottom_m, top_m, 6)
    radii = shape.core * crown_radius(levels, shape.height_m, shape.radius_m, shape.taper_power)
    angles = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    ring = np.stack(
        [np.outer(radii, np.cos(angles)), np.outer(radii, np.sin(angles)), np.repeat(levels[:, None], sides, 1)], -1
    ).reshape(-1, 3)
    apex = len(ring)
    vertices = np.concatenate([ring, [[0.0, 0.0, shape.height_m * 0.98]], [[0.0, 0.0, bottom_m]]])
    faces = []
    for level in range(len(levels) - 1):
        for k in range(sides):
            i0, i1 = level * sides + k, level * sides + (k + 1) % sides
            faces += [(i0, i1, i1 + sides), (i0, i1 + sides, i0 + sides)]
    top = (len(levels) - 1) * sides
    faces += [(top + k, top + (k + 1) % sides, apex) for k in range(sides)]
    faces += [(k, (k + 1) % sides, apex + 1) for k in range(sides)]  # the underside closes it
    faces = np.array(faces)
    centres = np.zeros((len(faces), 3))
    centres[:, 2] = 0.5 * (bottom_m + top_m)
    faces = _outward(vertices, faces, centres)
    offset = len(mesh.vertices)
    return ConiferMesh(
        vertices=np.concatenate([mesh.vertices, vertices]),
        faces=np.concatenate([mesh.faces, faces + offset]),
        snow=np.concatenate([mesh.snow, np.zeros(len(faces))]),
        material=np.concatenate([mesh.material, np.ones(len(faces), dtype=np.int64)]),
    )


def variants(count: int = 6, height_m: float = 12.0, seed: int = 0) -> list[ConiferShape]:
    """``count`` (4–8) shapes: mostly narrow boreal spruce, every third a Scots pine.

    Spruce: H/R 6–10, p 0.9–1.2, branches from near the ground. Pine: crown from ~55 % of the
    height, rounder top (p 0.5), sparser and more level whorls, a bare trunk below.
    """
    if not 4 <= count <= 8:
        raise ValueError(f"conifer variants = {count} is outside the valid range 4..8")
    rng = np.random.default_rng(seed)
    shapes = []
    for index in range(count):
        scale = float(rng.uniform(0.8, 1.2))
        base = ConiferShape(height_m=height_m * scale, seed=int(seed * 101 + index))
        if index % 3 == 2:
            shapes.append(
                replace(
                    base,
                    kind="pine",
                    slenderness=float(rng.uniform(3.5, 4.5)),
                    taper_power=0.55,
                    crown_base=float(rng.uniform(0.5, 0.62)),
                    whorl_spacing_m=0.7,
                    branches_per_whorl=7,
                    droop_deg=8.0,
                    blade_width=0.45,
                    snow_cover=0.5,
                )
            )
        else:
            shapes.append(
                replace(
                    base,
                    slenderness=float(rng.uniform(6.0, 10.0)),
                    taper_power=float(rng.uniform(0.9, 1.2)),
                    crown_base=float(rng.uniform(0.03, 0.1)),
                    whorl_spacing_m=float(rng.uniform(0.3, 0.5)),
                )
            )
    return shapes
