# SPDX-License-Identifier: GPL-3.0-or-later
"""The aurora layer's forward mapping (physics.forward): cameras, flux, colours, workers, cancel."""

import math

import numpy as np
import pytest

from physics import forward, rgb
from physics.constants import LINES
from physics.forward import LayerCamera, LayerCancelled, render_rayleigh
from physics.lineofsight import camera_basis, splat_image_rayleigh
from physics.voxels import SparseGrids


def _slab(voxel_m=1000.0, ver=1000.0, z0=100e3, z1=110e3, half_width=40e3, n_lines=3):
    """Uniform VER slab z0..z1, |x|, |y| < half_width (voxel-centre deposits)."""
    g = SparseGrids(voxel_m, n_lines=n_lines, deposit="nearest")
    xs = np.arange(-half_width + voxel_m / 2, half_width, voxel_m)
    zs = np.arange(z0 + voxel_m / 2, z1, voxel_m)
    pts = np.stack(np.meshgrid(xs, xs, zs, indexing="ij"), -1).reshape(-1, 3)
    g.add(pts, np.full((len(pts), n_lines), ver * g.voxel_volume_cm3))
    return g


def _blob(seed=3, n=3000, centre=(20e3, 150e3, 110e3), spread=(20e3, 5e3, 15e3)):
    rng = np.random.default_rng(seed)
    g = SparseGrids(500.0)
    g.add(rng.normal(size=(n, 3)) * spread + centre, rng.random((n, 3)) * 1e20)
    return g


def _zenith_fisheye(size=64):
    return LayerCamera(
        size,
        size,
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 1.0),
        (0.0, 1.0, 0.0),
        "FISHEYE_EQUISOLID",
        sensor_width_mm=2 * 2 * 8.0 * math.sin(math.pi / 4),
        fisheye_lens_mm=8.0,
        fisheye_fov_rad=math.pi,
    )


def test_perspective_layer_is_the_line_of_sight_splat():
    g = _blob()
    f, u = camera_basis(20.0)
    cam = LayerCamera(48, 27, (0.0, 0.0, 2.0), tuple(f), tuple(u), sensor_width_mm=36.0, lens_mm=16.0)
    np.testing.assert_array_equal(
        render_rayleigh(g, cam, subdivision=1, blur_m=300.0),
        splat_image_rayleigh(g, (0, 0, 2), 48, 27, 16.0, 36.0, f, u, blur_m=300.0),
    )


def test_fisheye_sees_an_overhead_slab_at_its_column_brightness():
    # 1000 photons cm^-3 s^-1 over 10 km = 1 kR straight up, 1 kR / cos(z) at zenith angle z.
    g = _slab(voxel_m=2000.0, half_width=130e3)  # reaches 51° from the zenith at 100 km
    cam = _zenith_fisheye(48)
    img = render_rayleigh(g, cam)[..., 1]
    assert img[23:25, 23:25].mean() == pytest.approx(1000.0, rel=0.01)
    # Pixel at radius r (px): θ = 2 asin(r p / 2f); the slab is 1/cos θ brighter there.
    pitch = cam.pitch_mm
    r_px = 12.0
    theta = 2.0 * math.asin(r_px * pitch / (2.0 * cam.fisheye_lens_mm))
    row = img[24, 24 + 11 : 24 + 13].mean()  # pixel centres at 11.5 and 12.5 px from the centre
    assert row == pytest.approx(1000.0 / math.cos(theta), rel=0.02)


def test_fisheye_looking_up_with_north_up_has_east_on_the_left():
    # As every all-sky image: seen from below, east lies left of north.
    g = SparseGrids(500.0)
    g.add(np.array([[60e3, 0.0, 100e3]]), np.ones((1, 3)) * 1e22)  # east of the zenith
    img = render_rayleigh(g, _zenith_fisheye(32))[..., 0]
    row, col = np.unravel_index(np.argmax(img), img.shape)
    assert col < 16 and abs(row - 15.5) < 1.5


def test_points_outside_the_fisheye_field_are_not_imaged():
    g = SparseGrids(500.0)
    g.add(np.array([[0.0, 300e3, -10e3]]), np.ones((1, 3)) * 1e22)  # below the horizon
    assert not render_rayleigh(g, _zenith_fisheye(32)).any()


@pytest.mark.parametrize("projection", ["PERSPECTIVE", "FISHEYE_EQUISOLID"])
def test_total_flux_does_not_depend_on_the_resolution(projection):
    g = _blob()
    f, u = camera_basis(40.0)
    flux = []
    for width in (40, 120):
        cam = LayerCamera(
            width,
            width * 9 // 16,
            (0.0, 0.0, 2.0),
            tuple(f),
            tuple(u),
            projection,
            sensor_width_mm=36.0,
            lens_mm=16.0,
            fisheye_lens_mm=8.0,
        )
        flux.append(forward.total_flux(render_rayleigh(g, cam), cam))
    np.testing.assert_allclose(flux[0], flux[1], rtol=0.01)
    assert flux[0].min() > 0


def test_orthographic_camera_is_refused_naming_the_valid_cameras():
    with pytest.raises(ValueError, match="projection = 'ORTHOGRAPHIC' is not supported.*PERSPECTIVE"):
        LayerCamera(10, 10, projection="ORTHOGRAPHIC")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"width": 0}, "width"),
        ({"lens_mm": -1.0}, "lens_mm"),
        ({"forward": (0, 0, 0)}, "forward"),
        ({"origin_m": (math.nan, 0, 0)}, "origin_m"),
    ],
)
def test_bad_camera_values_name_the_parameter(kwargs, name):
    args = {"width": 10, "height": 10, **kwargs}
    with pytest.raises(ValueError, match=name):
        LayerCamera(**args)


def test_colours_are_the_cycles_material_weights():
    weights = forward.line_weights(rgb.line_colours(), LINES, 2.0)
    image = np.zeros((1, 1, 3))
    image[0, 0, 1] = 1000.0  # 1 kR of 557.7 nm = a path of 10^7 photons cm^-3 s^-1 m
    expected = 1e7 * rgb.photon_radiance_factor(5577) * rgb.line_colours()[1] * 2.0
    np.testing.assert_allclose(forward.layer_rgb(image, weights)[0, 0], expected, rtol=1e-12)


def test_transmittance_scales_each_line_by_its_elevation_value():
    g = _slab(half_width=8e3)
    cam = _zenith_fisheye(16)
    clear = render_rayleigh(g, cam)
    table = (np.array([-90.0, 90.0]), np.array([[0.5, 0.8, 1.0], [0.5, 0.8, 1.0]]))
    hazy = render_rayleigh(g, cam, transmittance=table)
    np.testing.assert_allclose(hazy, clear * [0.5, 0.8, 1.0], rtol=1e-12)
    with pytest.raises(ValueError, match="transmittance"):
        render_rayleigh(g, cam, transmittance=(np.array([0.0, 1.0]), np.full((2, 3), 2.0)))


def test_world_from_grid_moves_the_image_as_moving_the_grid_does():
    g = _blob(n=500)
    f, u = camera_basis(20.0)
    cam = LayerCamera(40, 24, (0.0, 0.0, 2.0), tuple(f), tuple(u), sensor_width_mm=36.0, lens_mm=16.0)
    shift = np.eye(4)
    shift[:3, 3] = (10e3, 0.0, 0.0)
    moved = render_rayleigh(g, cam, world_from_grid=shift)
    g2 = SparseGrids(500.0)
    for origin, ver in g.blocks():
        idx = np.argwhere(ver[0] > 0)
        pts = (origin + idx) * 500.0 + (10e3, 0.0, 0.0)
        g2.add(pts, ver[:, idx[:, 0], idx[:, 1], idx[:, 2]].T.astype(np.float64) * g.voxel_volume_cm3, "nearest")
    np.testing.assert_allclose(moved, render_rayleigh(g2, cam), rtol=1e-5, atol=1e-9 * moved.max())


def test_two_workers_give_the_same_image_and_progress_reaches_one(monkeypatch):
    monkeypatch.setattr(forward, "CHUNK_POINTS", 512)  # several chunks for the pool to share
    g = _blob(n=1500)
    f, u = camera_basis(20.0)
    cam = LayerCamera(32, 18, (0.0, 0.0, 2.0), tuple(f), tuple(u), sensor_width_mm=36.0, lens_mm=16.0)
    seen = []
    one = render_rayleigh(g, cam, progress=lambda fr, msg: seen.append(fr))
    two = render_rayleigh(g, cam, workers=2)
    np.testing.assert_array_equal(one, two)  # summed in submission order: identical
    assert seen[0] == 0.0 and seen[-1] == 1.0 and len(seen) > 2


def test_cancel_stops_the_layer():
    g = _blob(n=200)
    cam = LayerCamera(8, 8, forward=(0.0, 1.0, 0.3))
    with pytest.raises(LayerCancelled):
        render_rayleigh(g, cam, cancel=lambda: True)
    with pytest.raises(ValueError, match="workers"):
        render_rayleigh(g, cam, workers=0)


def test_cancel_with_workers_stops_them_and_the_next_render_starts_fresh(monkeypatch):
    from physics import parallel

    monkeypatch.setattr(forward, "CHUNK_POINTS", 256)
    g = _blob(n=1500)
    f, u = camera_basis(20.0)
    cam = LayerCamera(32, 18, (0.0, 0.0, 2.0), tuple(f), tuple(u), sensor_width_mm=36.0, lens_mm=16.0)
    seen = []
    with pytest.raises(LayerCancelled):
        render_rayleigh(g, cam, workers=2, progress=lambda fr, msg: seen.append(fr), cancel=lambda: len(seen) > 2)
    assert not parallel._pool  # the work in flight was dropped with its workers
    np.testing.assert_array_equal(render_rayleigh(g, cam, workers=2), render_rayleigh(g, cam))


def test_the_layer_of_a_bake_file_read_as_a_voxel_list_is_the_layer_of_its_grids(tmp_path, monkeypatch):
    from physics import vdb

    g = _blob(n=2000)
    path = tmp_path / "blob.vdb"
    vdb.write_grids(path, g, {"seed": 0, "parameter_hash": "blob", "version": 1})
    monkeypatch.setattr(vdb, "READ_SLAB_VOXELS", 20000)  # several z-slabs
    voxel, centres, ver = lit = vdb.read_lit(path)
    assert voxel == g.voxel_size_m and centres.shape == (g.active_voxel_count(), 3) and ver.dtype == np.float32
    f, u = camera_basis(20.0)
    cam = LayerCamera(40, 24, (0.0, 0.0, 2.0), tuple(f), tuple(u), sensor_width_mm=36.0, lens_mm=16.0)
    np.testing.assert_allclose(
        render_rayleigh(lit, cam), render_rayleigh(vdb.read_sparse(path), cam), rtol=1e-9, atol=0
    )


def test_an_off_axis_splat_is_stretched_along_the_radius_as_the_pinhole_stretches_a_blob():
    # A 3D Gaussian blob 40 degrees right of the axis of a 14 mm lens: its image is 1/cos(40°) = 1.31
    # times wider than tall. The splat's second moments (less the pixel box's 1/12) are those of
    # the blob's points projected through the pinhole.
    cam = LayerCamera(200, 120, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), sensor_width_mm=36.0, lens_mm=14.0)
    centre = np.array([math.tan(math.radians(40.0)) * 100e3, 100e3, 0.0])
    sigma = 1500.0
    g = SparseGrids(1000.0, deposit="nearest")
    g.add(centre[None, :] - 500.0, np.ones((1, 3)) * 1e24)  # one voxel; its centre is `centre`
    img = render_rayleigh(g, cam, subdivision=1, blur_m=sigma)[..., 1] * cam.pixel_solid_angle()
    rows, cols = np.indices(img.shape) + 0.5
    total = img.sum()
    mx, my = (cols * img).sum() / total, (rows * img).sum() / total
    var_x = (((cols - mx) ** 2) * img).sum() / total - 1.0 / 12.0
    var_y = (((rows - my) ** 2) * img).sum() / total - 1.0 / 12.0
    blob = centre + np.random.default_rng(5).normal(size=(200_000, 3)) * sigma
    px, py, _, _ = cam.project(blob)
    assert math.sqrt(var_x / var_y) == pytest.approx(1.0 / math.cos(math.radians(40.0)), rel=0.03)
    assert var_x == pytest.approx(px.var(), rel=0.03) and var_y == pytest.approx(py.var(), rel=0.03)


def _image_moments(img):
    """Centroid and covariance (pixels², the pixel box's 1/12 taken out) of an image's light."""
    rows, cols = np.indices(img.shape) + 0.5
    total = img.sum()
    mx, my = (cols * img).sum() / total, (rows * img).sum() / total
    var_x = (((cols - mx) ** 2) * img).sum() / total - 1.0 / 12.0
    var_y = (((rows - my) ** 2) * img).sum() / total - 1.0 / 12.0
    cov = ((cols - mx) * (rows - my) * img).sum() / total
    return mx, my, var_x, var_y, cov


def _zenith_fisheye(size: int) -> LayerCamera:
    """A size x size px equisolid 180° fisheye (8 mm on a 24 mm sensor) at the origin, looking up."""
    return LayerCamera(
        size,
        size,
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 1.0),
        (0.0, 1.0, 0.0),
        "FISHEYE_EQUISOLID",
        sensor_width_mm=24.0,
        fisheye_lens_mm=8.0,
        fisheye_fov_rad=math.pi,
    )


def test_a_fisheye_splat_has_the_shape_the_equisolid_lens_gives_a_blob():
    # A 3D Gaussian blob 70 degrees off the axis of a zenith fisheye, at azimuth 40 degrees: the
    # lens squeezes it along the radius by cos(35°) and widens it across by 1/cos(35°), along a
    # diagonal of the image. The splat's second moments, correlation included, are those of the
    # blob's points projected through the lens (a round splat has var_x = var_y and no covariance).
    cam = _zenith_fisheye(160)
    theta, phi = math.radians(70.0), math.radians(40.0)
    direction = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])
    centre, sigma = 100e3 * direction, 2500.0
    g = SparseGrids(1000.0, deposit="nearest")
    g.add(centre[None, :] - 500.0, np.ones((1, 3)) * 1e24)  # one voxel; its centre is `centre`
    img = render_rayleigh(g, cam, subdivision=1, blur_m=sigma)[..., 1] * cam.pixel_solid_angle()
    _, _, var_x, var_y, cov = _image_moments(img)
    px, py, _, _ = cam.project(centre + np.random.default_rng(6).normal(size=(200_000, 3)) * sigma)
    expected = np.cov(np.stack([px, py]))
    assert abs(cov) > 0.2 * math.sqrt(var_x * var_y)  # a diagonal, elongated splat
    np.testing.assert_allclose([var_x, var_y, cov], [expected[0, 0], expected[1, 1], expected[0, 1]], rtol=0.04)


def test_a_fisheye_splat_keeps_its_light_whatever_its_shape():
    # The correlated splat moves a point's light between its rows and columns, never off them: a
    # wide, strongly elongated splat 60 degrees off the axis holds the light of a narrow one.
    cam = _zenith_fisheye(120)
    g = SparseGrids(1000.0, deposit="nearest")
    g.add(np.array([[52e3, 44e3, 40e3]]), np.ones((1, 3)) * 1e24)
    narrow, wide = (render_rayleigh(g, cam, blur_m=b)[..., 0] * cam.pixel_solid_angle() for b in (200.0, 3000.0))
    assert (wide > 0).sum() > 4 * (narrow > 0).sum()
    # Both lose their tails beyond 4 σ (6e-5 per axis); a sheared row can reach a little further
    # past the window's corner (3e-5 here).
    assert wide.sum() == pytest.approx(narrow.sum(), rel=1e-4)
