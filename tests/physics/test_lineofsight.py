# SPDX-License-Identifier: GPL-3.0-or-later
"""Line-of-sight images of the grids (physics.lineofsight) and the trilinear field they read."""

import math

import numpy as np
import pytest

from physics.lineofsight import camera_basis, image_rayleigh, line_of_sight_rayleigh, pixel_rays, splat_image_rayleigh
from physics.voxels import SparseGrids


def _slab(voxel_m=1000.0, ver=1000.0, z0=100e3, z1=110e3, half_width=40e3, n_lines=1):
    """Uniform VER slab z0..z1, |x|, |y| < half_width, deposited at 4 points per voxel edge."""
    g = SparseGrids(voxel_m, n_lines=n_lines)
    s = voxel_m / 4
    xy = np.stack(
        np.meshgrid(np.arange(-half_width, half_width, s), np.arange(-half_width, half_width, s)), -1
    ).reshape(-1, 2)
    for z in np.arange(z0 + s / 2, z1, s):
        pts = np.column_stack([xy, np.full(len(xy), z)])
        g.add(pts, np.full((len(xy), n_lines), ver * g.voxel_volume_cm3 / 64))
    return g


def test_sample_returns_voxel_values_at_centres_and_interpolates_between():
    g = SparseGrids(100.0)
    g.add(np.array([[0.0, 0.0, 100e3], [800.0, 0.0, 100e3]]), np.array([[1.0, 2.0, 3.0], [3.0, 0.0, 0.0]]))
    # Both points sit on voxel centres (x = 0 and x = 800 m: voxel 8 is in the next block).
    dense = g.dense(np.array([0, 0, 1000]), (9, 1, 1))[:, :, 0, 0]
    centres = np.column_stack([np.arange(9) * 100.0, np.zeros(9), np.full(9, 100e3)])
    np.testing.assert_allclose(g.sample(centres), dense.T, rtol=1e-6)
    mid = g.sample(np.array([[750.0, 0.0, 100e3], [50.0, 0.0, 100e3 + 50.0]]))
    v = 1.0 / g.voxel_volume_cm3
    np.testing.assert_allclose(mid[0], [0.5 * 3 * v, 0.0, 0.0], rtol=1e-6)  # across the block face
    np.testing.assert_allclose(mid[1], [0.25 * v, 0.5 * v, 0.75 * v], rtol=1e-6)  # half way on x and z


def test_sample_reads_zero_off_the_grid_and_at_non_finite_points():
    g = SparseGrids(100.0)
    g.add(np.array([[0.0, 0.0, 100e3]]), np.array([[1.0, 1.0, 1.0]]))
    far = g.sample(np.array([[1e7, 0, 0], [np.nan, 0, 100e3], [np.inf, 0, 0], [0.0, 0.0, -1e9]]))
    assert far.shape == (4, 3) and not far.any()
    assert SparseGrids(100.0).sample(np.zeros((2, 3))).shape == (2, 3)


def test_sample_search_path_matches_table_path(monkeypatch):
    rng = np.random.default_rng(5)
    g = SparseGrids(100.0)
    g.add(rng.normal(size=(4000, 3)) * 3000 + [0, 0, 1e5], rng.random((4000, 3)))
    q = rng.normal(size=(5000, 3)) * 3000 + [0, 0, 1e5]
    table = g.sample(q)
    from physics import lineofsight

    monkeypatch.setattr(lineofsight, "_TABLE_ENTRIES", 1)
    lineofsight._LOOKUPS.pop(g)
    np.testing.assert_array_equal(g.sample(q), table)


@pytest.mark.parametrize("voxel_m", [250.0, 1000.0, 2500.0])
def test_face_on_slab_is_its_column_brightness(voxel_m):
    # 1000 cm^-3 s^-1 over 10 km = 1e9 photons cm^-2 s^-1 = 1 kR, whatever the voxel size.
    g = _slab(voxel_m, half_width=8e3 if voxel_m < 1000 else 40e3)
    forward, up = camera_basis(90.0)
    img = image_rayleigh(g, (0.0, 0.0, 0.0), 3, 3, 500.0, 36.0, forward, up)
    np.testing.assert_allclose(img[..., 0], 1000.0, rtol=5e-3)


def test_slant_path_grows_as_one_over_cosine():
    g = _slab(2500.0, half_width=160e3)
    zenith = math.radians(50.0)
    d = np.array([[0.0, math.sin(zenith), math.cos(zenith)]])
    (value,) = line_of_sight_rayleigh(g, (0.0, 0.0, 0.0), d, step_m=100.0)[:, 0]
    assert value == pytest.approx(1000.0 / math.cos(zenith), rel=5e-3)


def test_rays_that_miss_the_grid_see_nothing():
    g = _slab(1000.0)
    d = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # down, and along the ground
    assert not line_of_sight_rayleigh(g, (0.0, 0.0, 0.0), d).any()
    assert not line_of_sight_rayleigh(SparseGrids(100.0), (0.0, 0.0, 0.0), d).any()


def test_pixel_rays_follow_the_pinhole_and_the_image_orientation():
    forward, up = camera_basis(0.0)  # looking north, horizon
    rays = pixel_rays(4, 2, 18.0, 36.0, forward, up, supersample=2)
    assert rays.shape == (2, 4, 4, 3)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=-1), 1.0)
    centre = rays.reshape(-1, 3).mean(axis=0)
    np.testing.assert_allclose(centre / np.linalg.norm(centre), [0.0, 1.0, 0.0], atol=1e-12)
    assert rays[0, :, :, 2].min() > 0 > rays[1, :, :, 2].max()  # row 0 is the top
    assert rays[:, 0, :, 0].max() < 0 < rays[:, -1, :, 0].min()  # column 0 is the left (west)
    # The image's outer edge is at half the sensor over the lens: 45 degrees for 36 mm at 18 mm.
    edge = pixel_rays(1, 1, 18.0, 36.0, forward, up, supersample=1000)[0, 0]
    assert math.degrees(np.arctan2(edge[:, 0], edge[:, 1]).max()) == pytest.approx(45.0, abs=0.05)


def test_camera_basis_heading_and_pitch():
    forward, up = camera_basis(24.0, 90.0)
    np.testing.assert_allclose(forward, [math.cos(math.radians(24)), 0.0, math.sin(math.radians(24))], atol=1e-12)
    assert forward @ up == pytest.approx(0.0, abs=1e-12) and up[2] > 0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"width": 0}, "width"),
        ({"height": 1.5}, "height"),
        ({"supersample": True}, "supersample"),
        ({"lens_mm": 0.0}, "lens_mm"),
        ({"sensor_width_mm": float("nan")}, "sensor_width_mm"),
    ],
)
def test_bad_camera_input_names_the_parameter(kwargs, name):
    forward, up = camera_basis(10.0)
    args = {"width": 4, "height": 3, "lens_mm": 16.0, "sensor_width_mm": 36.0, "forward": forward, "up": up}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        pixel_rays(**args)


def test_bad_step_and_degenerate_up_are_refused():
    g = _slab(1000.0, half_width=10e3)
    with pytest.raises(ValueError, match="step_m"):
        line_of_sight_rayleigh(g, (0, 0, 0), np.array([[0.0, 0.0, 1.0]]), step_m=0.0)
    with pytest.raises(ValueError, match="up"):
        pixel_rays(2, 2, 16.0, 36.0, (0, 0, 1), (0, 0, 2))
    with pytest.raises(ValueError, match="pitch_deg"):
        camera_basis(float("inf"))


@pytest.mark.parametrize("lattice_m", [None, 400.0])
def test_splat_face_on_slab_is_its_column_brightness_with_no_lattice_pattern(lattice_m):
    g = _slab(1000.0, half_width=40e3)
    forward, up = camera_basis(90.0)
    img = splat_image_rayleigh(g, (0.0, 0.0, 0.0), 3, 3, 500.0, 36.0, forward, up, lattice_m=lattice_m)
    np.testing.assert_allclose(img[..., 0], 1000.0, rtol=1e-3)


def test_splat_matches_ray_marching_on_a_smooth_field():
    g = _slab(1000.0, half_width=40e3)
    forward, up = camera_basis(60.0)
    splat = splat_image_rayleigh(g, (0.0, 0.0, 0.0), 32, 18, 16.0, 36.0, forward, up)[..., 0]
    rays = image_rayleigh(g, (0.0, 0.0, 0.0), 32, 18, 16.0, 36.0, forward, up, supersample=4, step_m=100.0)[..., 0]
    assert np.linalg.norm(splat - rays) / np.linalg.norm(rays) < 0.01
    assert splat.sum() > 0 and np.isfinite(splat).all()


def test_splat_leaves_out_light_behind_the_camera():
    g = _slab(1000.0, half_width=10e3)
    forward, up = camera_basis(-90.0)  # looking down, the slab overhead
    assert not splat_image_rayleigh(g, (0.0, 0.0, 0.0), 4, 4, 16.0, 36.0, forward, up).any()


@pytest.mark.parametrize(
    "kwargs, name",
    [({"lattice_m": 0.0}, "lattice_m"), ({"blur_m": float("nan")}, "blur_m"), ({"lens_mm": -1.0}, "lens_mm")],
)
def test_splat_bad_input_names_the_parameter(kwargs, name):
    g = _slab(1000.0, half_width=5e3)
    forward, up = camera_basis(90.0)
    args = {"lens_mm": 16.0}
    args.update(kwargs)
    lens = args.pop("lens_mm")
    with pytest.raises(ValueError, match=name):
        splat_image_rayleigh(g, (0.0, 0.0, 0.0), 4, 4, lens, 36.0, forward, up, **args)


def _aligned_slab(along=4.0, voxel_m=1000.0, ver=1000.0):
    """The face-on slab of _slab, deposited into field-aligned grids (B tilted 13° from vertical)."""
    from physics.voxels import field_aligned_frame

    g = SparseGrids(voxel_m, n_lines=1, frame=field_aligned_frame(np.array([0.2, 0.1, -0.975]), along))
    s = voxel_m / 4
    xy = np.stack(np.meshgrid(np.arange(-40e3, 40e3, s), np.arange(-40e3, 40e3, s)), -1).reshape(-1, 2)
    for z in np.arange(100e3 + s / 2, 110e3, s):
        g.add(np.column_stack([xy, np.full(len(xy), z)]), np.full((len(xy), 1), ver * s**3 * 1e6))
    return g


@pytest.mark.parametrize("along", [2.0, 4.0])
def test_field_aligned_slab_is_its_column_brightness_by_rays_and_by_splats(along):
    # 1000 cm^-3 s^-1 over 10 km = 1 kR seen face-on, whatever the voxels' shape and tilt.
    g = _aligned_slab(along)
    assert g.has_frame and g.edges_m[2] == pytest.approx(1000.0 * along)
    forward, up = camera_basis(90.0)
    rays = image_rayleigh(g, (0.0, 0.0, 0.0), 3, 3, 500.0, 36.0, forward, up)
    splat = splat_image_rayleigh(g, (0.0, 0.0, 0.0), 3, 3, 500.0, 36.0, forward, up)
    np.testing.assert_allclose(rays[..., 0], 1000.0, rtol=5e-3)
    np.testing.assert_allclose(splat[..., 0], 1000.0, rtol=5e-3)
    # sampling is trilinear along the frame's axes: the voxel centres read their own values
    lo, _ = g.index_bbox()
    idx = lo + np.array([[40, 40, 3], [41, 40, 3], [40, 40, 4]])
    centres = g.voxel_centre_m(idx)
    dense = np.array([g.dense(i, (1, 1, 1))[0, 0, 0, 0] for i in idx])
    np.testing.assert_allclose(g.sample(centres)[:, 0], dense, rtol=1e-6)
    mid = g.sample(0.5 * (centres[0] + centres[2])[None])[0, 0]
    assert mid == pytest.approx(0.5 * (dense[0] + dense[2]), rel=1e-6)


def test_field_aligned_grids_image_like_cubic_grids_on_a_smooth_field():
    cubic, aligned = _slab(1000.0, half_width=40e3), _aligned_slab(4.0)
    forward, up = camera_basis(60.0)
    a = splat_image_rayleigh(aligned, (0.0, 0.0, 0.0), 32, 18, 16.0, 36.0, forward, up, lattice_m=500.0)[..., 0]
    c = splat_image_rayleigh(cubic, (0.0, 0.0, 0.0), 32, 18, 16.0, 36.0, forward, up, lattice_m=500.0)[..., 0]
    assert np.linalg.norm(a - c) / np.linalg.norm(c) < 0.03
