# SPDX-License-Identifier: GPL-3.0-or-later
"""Landscape geometry without Blender: curvature, relief, lake, Poisson-disk scatter, conifers."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from aurora_addon import conifers, terrain
from physics import constants


def test_terrain_uses_the_physics_earth():
    assert terrain.EARTH_RADIUS_M == constants.EARTH_RADIUS


def test_curvature_drop_is_the_sphere_and_hides_the_far_ground():
    d = np.array([0.0, 5_000.0, 80_000.0])
    drop = terrain.curvature_drop(d)
    assert drop[0] == 0.0
    np.testing.assert_allclose(drop[1:], d[1:] ** 2 / (2 * constants.EARTH_RADIUS), rtol=1e-3)
    # From a 2 m tripod the bare sphere's horizon (dip sqrt(2h/R)) lies ~5 km away.
    assert 4_900 < math.sqrt(2 * 2.0 * constants.EARTH_RADIUS) < 5_100


def test_relief_is_flat_at_the_tripod_gentle_near_and_hilly_far():
    relief = terrain.Relief(seed=3)
    assert relief(0.0, 0.0) == 0.0
    angle = np.linspace(0, 2 * np.pi, 720)
    near = relief(300 * np.cos(angle), 300 * np.sin(angle))
    far = relief(40_000 * np.cos(angle), 40_000 * np.sin(angle))
    assert 0.0 <= near.max() < 15.0, "foreground swell of metres, not hills"
    assert 60.0 < far.max() - far.min() <= relief.far_m, "distant hills of tens to hundreds of metres"
    np.testing.assert_array_equal(relief(1234.0, 987.0), terrain.Relief(seed=3)(1234.0, 987.0))
    assert relief(1234.0, 987.0) != terrain.Relief(seed=4)(1234.0, 987.0)


@pytest.mark.parametrize("field, value", [("far_m", -1.0), ("far_m", float("nan")), ("wavelength_m", 0.0)])
def test_relief_rejects_bad_input_naming_the_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        terrain.Relief(**{field: value})


def test_ground_height_includes_the_curvature_and_the_lake_basin():
    relief = terrain.Relief(seed=0, far_m=0.0, near_m=0.0)  # bare sphere
    assert terrain.ground_height(0.0, 50_000.0, relief) == pytest.approx(-terrain.curvature_drop(50_000.0))
    lake = terrain.Lake()
    cx, cy = lake.centre
    inside = terrain.ground_height(cx, cy, terrain.Relief(seed=0), lake)
    assert inside < lake.level_m - 1.0, "the lake bed lies under the water surface"
    shore_out = terrain.ground_height(cx, cy + 1.3 * lake.half_length_m, terrain.Relief(seed=0), lake)
    assert shore_out > lake.level_m, "the ground around the lake stands above the water"


def test_polar_grid_covers_the_disk_with_valid_faces():
    xy, quads, fan = terrain.polar_grid(1000.0, rings=10, segments=16)
    assert len(xy) == 1 + 10 * 16 and quads.max() < len(xy) and fan.max() < len(xy)
    assert np.hypot(*xy.T).max() == pytest.approx(1000.0)
    with pytest.raises(ValueError, match="radius"):
        terrain.polar_grid(0.5, inner_m=1.0)


def test_poisson_disk_keeps_the_minimum_distance_and_fills_the_area():
    rng = np.random.default_rng(5)
    points = terrain.poisson_disk((300.0, 200.0), 10.0, rng, centre=(50.0, -20.0))
    assert np.all(np.abs(points[:, 0] - 50.0) <= 300.0) and np.all(np.abs(points[:, 1] + 20.0) <= 200.0)
    d = np.sqrt(((points[:, None] - points[None, :]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 10.0
    # Nearly maximal: density close to the 0.6/r^2 the spacing rule assumes, and no big holes.
    density = len(points) / (600.0 * 400.0)
    assert 0.55 / 100 < density < 0.7 / 100
    probe = np.random.default_rng(1).uniform([-250, -170], [350, 180], (2000, 2))
    gap = np.sqrt(((probe[:, None] - points[None, :]) ** 2).sum(-1)).min(axis=1)
    assert gap.max() < 2.0 * 10.0
    again = terrain.poisson_disk((300.0, 200.0), 10.0, np.random.default_rng(5), centre=(50.0, -20.0))
    np.testing.assert_array_equal(points, again)


def test_poisson_disk_refuses_a_runaway_request():
    with pytest.raises(ValueError, match="spacing"):
        terrain.poisson_disk(1e6, 0.5, np.random.default_rng(0))
    with pytest.raises(ValueError, match="spacing"):
        terrain.poisson_disk(100.0, float("nan"), np.random.default_rng(0))


def test_forest_scatter_density_clearing_heights_and_keep_mask():
    scatter = terrain.forest_scatter(1000.0, 40.0, 12.0, 6, seed=2, clearing_m=60.0, patchiness=0.0)
    area_ha = 2000.0 * 2000.0 / 1e4
    assert 0.8 * 40 < len(scatter) / area_ha < 1.2 * 40
    distance = np.hypot(*scatter.xy.T)
    assert distance.min() > 60.0
    bearing = np.degrees(np.arctan2(scatter.xy[:, 0], scatter.xy[:, 1]))
    assert not np.any((distance < 120.0) & (np.abs(bearing) < 35.0)), "the view north stays open"
    assert 10.0 < np.median(scatter.height_m) < 14.0
    assert set(np.unique(scatter.variant)) == set(range(6))
    glades = terrain.forest_scatter(1000.0, 40.0, 12.0, 6, seed=2, patchiness=0.4)
    assert 0.5 * len(scatter) < len(glades) < 0.7 * len(scatter)
    east = terrain.forest_scatter(1000.0, 40.0, 12.0, 6, seed=2, keep=lambda x, y: x > 0)
    assert np.all(east.xy[:, 0] > 0)
    with pytest.raises(ValueError, match="tree density"):
        terrain.forest_scatter(1000.0, 0.0, 12.0, 6, seed=2)
    with pytest.raises(ValueError, match="tree height"):
        terrain.forest_scatter(1000.0, 10.0, 100.0, 6, seed=2)


def test_crown_radius_is_the_taper_law():
    z = np.array([0.0, 3.0, 6.0, 12.0, 13.0])
    r = conifers.crown_radius(z, 12.0, 1.5, 1.2)
    np.testing.assert_allclose(r, 1.5 * np.clip(1 - z / 12.0, 0, 1) ** 1.2)


@pytest.mark.parametrize("kind", ["spruce", "pine"])
def test_conifer_mesh_stays_inside_its_crown_and_whorls_droop(kind):
    shape = next(s for s in conifers.variants(6, 12.0, seed=1) if s.kind == kind)
    mesh = conifers.conifer_mesh(shape)
    v = mesh.vertices
    assert mesh.faces.max() < len(v) and np.all(np.isfinite(v))
    assert v[:, 2].max() <= shape.height_m + 1e-6 and v[:, 2].min() >= -0.31
    radial = np.hypot(v[:, 0], v[:, 1])
    # No vertex beyond the taper envelope of the whorl it hangs from (+8 % branch jitter).
    needles = np.unique(mesh.faces[mesh.material == 1])
    whorls = conifers.whorl_heights(shape, np.random.default_rng(shape.seed))
    assert radial[needles].max() <= 1.09 * shape.radius_m
    assert len(whorls) >= 8 and np.all(np.diff(whorls) > 0)
    # Branch tips hang below their whorl (drooping), and the crown starts at the crown base.
    assert v[needles, 2].min() >= shape.crown_base * shape.height_m - shape.radius_m
    assert len(mesh.faces) < 2000, "a variant stays low-poly: it is instanced thousands of times"


def test_snow_sits_on_up_facing_faces_only():
    mesh = conifers.conifer_mesh(conifers.ConiferShape(seed=4))
    nz = mesh.face_normals()[:, 2]
    assert np.all(mesh.snow[nz < 0.35] == 0.0), "no snow on undersides or the trunk"
    assert np.all(mesh.snow[mesh.material == 0] == 0.0)
    assert mesh.snow[nz > 0.6].mean() > 0.35, "snow on most up-facing branch tops"
    assert 0.1 < mesh.snow.mean() < 0.6


def test_variants_differ_are_deterministic_and_bounded():
    a, b = conifers.variants(6, 12.0, seed=0), conifers.variants(6, 12.0, seed=0)
    assert a == b
    assert len({(s.kind, round(s.height_m, 3), round(s.slenderness, 3)) for s in a}) == 6
    assert {s.kind for s in a} == {"spruce", "pine"}
    assert all(6.0 <= s.slenderness <= 10.0 for s in a if s.kind == "spruce")
    np.testing.assert_array_equal(conifers.conifer_mesh(a[0]).vertices, conifers.conifer_mesh(b[0]).vertices)
    with pytest.raises(ValueError, match="variants"):
        conifers.variants(3)
    with pytest.raises(ValueError, match="slenderness"):
        conifers.ConiferShape(slenderness=0.0)


def _canopy_over_stands(inner=700.0, outer=2000.0, density=60.0, height=11.0, seed=0):
    relief = terrain.Relief(seed=seed)
    scatter = terrain.forest_scatter(outer, density, height, 6, seed, clearing_m=30.0)
    shell = terrain.canopy_shell(
        inner, outer, relief, height, terrain.spacing_for_density(density), seed, scatter.glade_threshold
    )
    x, y, z = shell.vertices.T
    above = z - terrain.ground_height(x, y, relief)
    return scatter, shell, above


def test_far_canopy_stands_where_the_trees_would_at_their_height_and_nowhere_else():
    scatter, shell, above = _canopy_over_stands()
    x, y = shell.vertices[:, 0], shell.vertices[:, 1]
    r = np.hypot(x, y)
    used = np.unique(shell.faces)
    assert r[used].min() > 700.0 - 3 * 10.0 and r[used].max() < 2000.0 + 10.0, "from the near forest to the radius"
    # Under the snow (sunk 1 m) or up to the tallest tree, never floating or towering.
    assert above.min() >= -1.0 - 1e-6 and above.max() <= 2.5 * 11.0
    # Where trees stand (the same stands), the canopy stands over them; in the glades it does not.
    segments = int(math.ceil(2 * np.pi * 2000.0 / 10.0 / 2.0)) * 2
    heights = above.reshape(-1, segments)  # rings from 680 m (two spacings inside 700 m) by 10 m
    far = (np.hypot(*scatter.xy.T) > 800.0) & (np.hypot(*scatter.xy.T) < 1950.0)  # (the scatter is a square)
    ring = np.round((np.hypot(*scatter.xy[far].T) - 680.0) / 10.0).astype(int)
    seg = np.round(np.arctan2(scatter.xy[far, 1], scatter.xy[far, 0]) % (2 * np.pi) / (2 * np.pi) * segments)
    around = [
        heights[(ring + i).clip(0, len(heights) - 1), (seg.astype(int) + j) % segments]
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
    ]
    assert np.mean(np.max(around, axis=0) > 0.3 * 11.0) > 0.9
    glade = (terrain.glade_noise(0, x, y) < scatter.glade_threshold - 0.05) & (r > 800.0) & (r < 1900.0)
    assert glade.sum() > 1000 and np.all(above[glade] < 0.0)
    # The stand's top: every other vertex a crown of the trees' heights (lognormal around 11 m),
    # its neighbours lower, so the skyline is serrated, not a smooth roof.
    standing = (r > 800.0) & (r < 1900.0) & (terrain.glade_noise(0, x, y) > scatter.glade_threshold + 0.05)
    ok = standing.reshape(heights.shape)
    checker = (np.add.outer(np.arange(len(heights)), np.arange(segments)) % 2 == 0) & ok
    assert 9.0 < np.median(heights[checker]) < 13.0
    left, right = np.roll(heights, 1, axis=1), np.roll(heights, -1, axis=1)
    peak = (heights > np.maximum(left, right))[ok]
    assert 0.35 < peak.mean() < 0.6, "crowns alternate with gaps along every ring"


def test_far_canopy_snow_faces_up_determinism_and_bad_input():
    _, shell, _ = _canopy_over_stands(inner=1500.0)
    normals = shell.face_normals()
    assert np.all(normals[:, 2] >= 0.0), "faces turned up (a height field)"
    assert np.all(shell.snow[normals[:, 2] < 0.35] == 0.0) and shell.snow.max() > 0.9
    np.testing.assert_array_equal(shell.vertices, _canopy_over_stands(inner=1500.0)[1].vertices)
    # A very dense forest far out is drawn at a wider spacing, not a runaway mesh.
    dense = terrain.canopy_shell(1000.0, 20_000.0, terrain.Relief(), 11.0, 1.0, 0)
    assert len(dense.vertices) <= 1.05 * terrain.CANOPY_MAX_VERTICES
    with pytest.raises(ValueError, match="canopy from 900"):
        terrain.canopy_shell(900.0, 800.0, terrain.Relief(), 11.0, 10.0, 0)
    with pytest.raises(ValueError, match="tree height"):
        terrain.canopy_shell(700.0, 800.0, terrain.Relief(), 0.5, 10.0, 0)


def _hits(mesh, origins, direction):
    """Whether each ray (origins (N, 3), one direction) crosses a triangle of ``mesh`` (Möller–Trumbore)."""
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origins[:, None, :] - a[None]
    u = np.einsum("nij,ij->ni", s, p) * inv
    q = np.cross(s, e1[None])
    v = (q @ direction) * inv
    t = np.einsum("nij,ij->ni", q, e2) * inv
    return np.any(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0), axis=1)


@pytest.mark.parametrize("kind", ["spruce", "pine"])
def test_a_crown_is_opaque_at_its_core_not_a_lattice_of_blades(kind):
    """Seen from the side, no sky shows through the middle of a crown: horizontal rays passing
    the axis at 45 % of the crown radius hit the tree (the core), where the blades alone let
    many through (the grain of a distant treeline: each such pixel sees tree or sky at random)."""
    shape = next(s for s in conifers.variants(6, 12.0, seed=1) if s.kind == kind)
    low = max(shape.crown_base, 0.1) * shape.height_m + 0.3
    heights = np.linspace(low, 0.85 * shape.height_m, 12)
    offsets = 0.45 * conifers.crown_radius(heights, shape.height_m, shape.radius_m, shape.taper_power)
    share = {}
    for core in (shape.core, 0.0):
        mesh = conifers.conifer_mesh(replace(shape, core=core))
        hits = []
        for angle in np.linspace(0.0, np.pi, 8, endpoint=False):
            toward = np.array([np.cos(angle), np.sin(angle), 0.0])
            across = np.array([-np.sin(angle), np.cos(angle), 0.0])
            origins = -20.0 * toward + offsets[:, None] * across + heights[:, None] * np.array([0.0, 0.0, 1.0])
            hits.append(_hits(mesh, origins, toward))
        share[core] = np.mean(hits)
    assert share[shape.core] == 1.0
    assert share[0.0] < 0.9, "the test can tell: blades alone leave gaps"
    assert len(conifers.conifer_mesh(shape).faces) < 2000
