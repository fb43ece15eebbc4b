# SPDX-License-Identifier: GPL-3.0-or-later
"""The layer's subdivided lattice (physics.forward._subdivide): the trilinear field on the Δ/k
lattice, merged, and the image it gives against the exact footprint of a trilinear voxel."""

import math

import numpy as np
import pytest

from physics import forward
from physics.forward import LayerCamera, render_rayleigh
from physics.voxels import SparseGrids, field_aligned_frame


def _box_filtered_image(cam, pts, w, sub):
    """The points' light (w per point, over 4π sr and the distance squared, in cm) box-filtered into
    the camera's pixels: each point shared bilinearly among ``sub`` × ``sub`` sub-pixels per pixel."""
    px, py, _, _ = cam.project(pts)
    w = w / (np.sum((pts - np.asarray(cam.origin_m)) ** 2, axis=1) * 1e4)
    fx, fy = px * sub - 0.5, py * sub - 0.5  # in sub-pixels from the first sub-pixel's centre
    ix, iy = np.floor(fx).astype(int), np.floor(fy).astype(int)
    ax, ay = fx - ix, fy - iy
    width, height = cam.width * sub, cam.height * sub
    img = np.zeros(width * height)
    for dx, dy, share in ((0, 0, (1 - ax) * (1 - ay)), (1, 0, ax * (1 - ay)), (0, 1, (1 - ax) * ay), (1, 1, ax * ay)):
        img += np.bincount((iy + dy) * width + ix + dx, w * share, minlength=width * height)
    return img.reshape(cam.height, sub, cam.width, sub).sum(axis=(1, 3))


def _voxels(seed=4, n=60, delta=1000.0):
    """n distinct voxels (centres on the Δ lattice, clustered so that their tents overlap), 3 lines."""
    rng = np.random.default_rng(seed)
    index = np.unique(rng.integers(-3, 4, size=(3 * n, 3)), axis=0)[:n]
    centres = index * delta + np.array([250e3, -40e3, 100e3])  # an origin off the lattice's zero
    return centres, rng.random((index.shape[0], 3)) * 100.0


def _trilinear(centres, values, delta, points):
    """Σ_v c_v Π_a max(0, 1 − |y_a − x_v,a| / Δ) at each point, brute force."""
    d = np.abs(points[:, None, :] - centres[None, :, :]) / delta
    tent = np.prod(np.clip(1.0 - d, 0.0, None), axis=-1)  # (points, voxels)
    return tent @ values


@pytest.mark.parametrize("k", [2, 3])
def test_subdivided_points_carry_the_trilinear_field_once_each(k):
    delta = 1000.0
    centres, values = _voxels()
    points, field = forward._subdivide(centres, values, delta, k)
    np.testing.assert_allclose(field, _trilinear(centres, values, delta, points), rtol=1e-12, atol=1e-12)
    # On the Δ/k lattice through the centres, each point once, and every point the tents reach is there.
    steps = (points - centres[0]) / (delta / k)
    np.testing.assert_allclose(steps, np.rint(steps), atol=1e-9)
    assert np.unique(np.rint(steps), axis=0).shape[0] == points.shape[0]
    lo, hi = np.rint(steps).min(axis=0), np.rint(steps).max(axis=0)
    grid = np.stack(np.meshgrid(*(np.arange(a, b + 1) for a, b in zip(lo, hi)), indexing="ij"), -1).reshape(-1, 3)
    every = _trilinear(centres, values, delta, centres[0] + grid * (delta / k))
    assert np.count_nonzero(every.any(axis=1)) == points.shape[0]
    # The lattice's cells hold the voxels' photons: Σ field (Δ/k)³ = Σ c Δ³.
    np.testing.assert_allclose(field.sum(axis=0) / k**3, values.sum(axis=0), rtol=1e-12)


def test_the_sorting_merge_gives_the_counting_merge_points(monkeypatch):
    centres, values = _voxels(seed=9)
    dense = forward._subdivide(centres, values, 1000.0, 2)
    monkeypatch.setattr(forward, "DENSE_MERGE_CELLS", 0)
    sorted_ = forward._subdivide(centres, values, 1000.0, 2)
    np.testing.assert_array_equal(dense[0], sorted_[0])
    np.testing.assert_allclose(dense[1], sorted_[1], rtol=1e-13)


def _one_voxel_camera():
    """A 14 mm camera looking north 30° up; one 1 km voxel 16 km away, 35° right and 10° above
    the axis (so its three axes all show in the image), about 3 pixels across."""
    elev = math.radians(30.0)
    forward_ = (0.0, math.cos(elev), math.sin(elev))
    up = (0.0, -math.sin(elev), math.cos(elev))
    cam = LayerCamera(120, 80, (0.0, 0.0, 0.0), forward_, up, sensor_width_mm=36.0, lens_mm=14.0)
    az, el = math.radians(35.0), math.radians(40.0)
    direction = np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])
    return cam, np.round(16e3 * direction / 1000.0) * 1000.0


def _exact_footprint(cam, centre, delta, n=96, sub=8):
    """The box-filtered image of one trilinear voxel (VER 1 photon cm⁻³ s⁻¹): its tent Λ³ by an n³
    midpoint rule, each point's photons / r² shared bilinearly among the sub × sub sub-pixels around
    it, summed per pixel (photons cm⁻² s⁻¹ per pixel, as the layer's image × its solid angle)."""
    o = (np.arange(n) + 0.5) / n * 2.0 * delta - delta
    tent = 1.0 - np.abs(o) / delta
    pts = centre + np.stack(np.meshgrid(o, o, o, indexing="ij"), -1).reshape(-1, 3)
    w = np.einsum("i,j,k->ijk", tent, tent, tent).reshape(-1) * (2.0 * delta / n * 100.0) ** 3
    return _box_filtered_image(cam, pts, w, sub)


def test_a_subdivided_voxel_has_the_footprint_of_its_trilinear_tent():
    # The voxel-centre Gaussian (k = 1) has the tent's second moments but not its shape; the
    # subdivided lattice rebuilds the tent from Δ/k tents, each a Gaussian of their own σ, so its
    # image is the exact footprint within a small fraction of the k = 1 error.
    cam, centre = _one_voxel_camera()
    delta = 1000.0
    g = SparseGrids(delta, n_lines=1, deposit="nearest")
    g.add(centre[None, :], np.full((1, 1), g.voxel_volume_cm3))  # VER 1 photon cm⁻³ s⁻¹
    exact = _exact_footprint(cam, centre, delta)
    omega = cam.pixel_solid_angle()
    images = {k: render_rayleigh(g, cam, subdivision=k)[..., 0] * omega * 1e6 for k in (1, 2, 3)}
    _, _, scale, _ = cam.project(centre[None, :])
    assert 2.5 < scale[0] * delta < 4.0  # pixels across the voxel: its shape is resolved
    err = {k: np.linalg.norm(img - exact) / np.linalg.norm(exact) for k, img in images.items()}
    for img in images.values():
        assert img.sum() == pytest.approx(exact.sum(), rel=1e-3)
    assert err[1] > 0.03  # the Gaussian's shape error at 3 px per voxel
    assert err[2] < min(0.02, 0.35 * err[1])
    assert err[3] < 0.6 * err[2]


def test_the_default_layer_is_subdivided_and_explicit_lattices_keep_theirs():
    cam, centre = _one_voxel_camera()
    g = SparseGrids(1000.0, n_lines=1, deposit="nearest")
    g.add(centre[None, :], np.ones((1, 1)) * 1e20)
    default = render_rayleigh(g, cam)
    np.testing.assert_array_equal(default, render_rayleigh(g, cam, subdivision=forward.FOOTPRINT_SUBDIVISION))
    assert not np.allclose(default, render_rayleigh(g, cam, subdivision=1), rtol=1e-3, atol=0)
    np.testing.assert_array_equal(
        render_rayleigh(g, cam, lattice_m=500.0), render_rayleigh(g, cam, lattice_m=500.0, subdivision=1)
    )


@pytest.mark.parametrize("as_list", [False, True])
def test_voxels_smaller_than_a_pixel_keep_their_centres(as_list):
    # The subdivision pays where the voxel's shape shows: a voxel 0.68 px across is splatted at
    # its centre by default, one 1.37 px across is subdivided (chunk by chunk for SparseGrids, for
    # the whole list for a read_lit voxel list).
    cam, near = _one_voxel_camera()  # 3.4 px at 16 km
    for distance, subdivided in ((80e3, False), (40e3, True)):
        centre = np.round(near / np.linalg.norm(near) * distance / 1000.0) * 1000.0
        if as_list:
            g = (1000.0, centre[None, :], np.ones((1, 3), dtype=np.float32))
        else:
            g = SparseGrids(1000.0, n_lines=1, deposit="nearest")
            g.add(centre[None, :], np.ones((1, 1)) * 1e20)
        size = cam.project(centre[None, :])[2][0] * 1000.0
        assert (size >= forward.SUBDIVIDE_FROM_PX) == subdivided
        default, coarse = render_rayleigh(g, cam), render_rayleigh(g, cam, subdivision=1)
        assert np.array_equal(default, coarse) != subdivided
        np.testing.assert_array_equal(default, render_rayleigh(g, cam, subdivision=forward.FOOTPRINT_SUBDIVISION))


def test_a_voxel_list_off_the_world_axes_is_splatted_at_its_centres():
    # A bake file written with a rotated transform: read_lit's centres are not on a lattice along
    # the world axes, so the subdivision (which needs those axes) gives way to the voxel centres.
    cam, centre = _one_voxel_camera()
    turn = np.array([[math.cos(0.3), -math.sin(0.3), 0.0], [math.sin(0.3), math.cos(0.3), 0.0], [0.0, 0.0, 1.0]])
    centres = centre + np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [0.0, 0.0, 1000.0]]) @ turn.T
    lit = (1000.0, centres, np.ones((3, 3), dtype=np.float32))
    np.testing.assert_array_equal(render_rayleigh(lit, cam), render_rayleigh(lit, cam, subdivision=1))
    aligned = (1000.0, centre + np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]]), np.ones((2, 3), dtype=np.float32))
    assert not np.allclose(render_rayleigh(aligned, cam), render_rayleigh(aligned, cam, subdivision=1), rtol=1e-3)


@pytest.mark.parametrize("value", [0, -1, 1.5, True, "2"])
def test_a_bad_subdivision_names_itself(value):
    cam, centre = _one_voxel_camera()
    g = SparseGrids(1000.0, n_lines=1)
    g.add(centre[None, :], np.ones((1, 1)))
    with pytest.raises((ValueError, TypeError), match="subdivision"):
        render_rayleigh(g, cam, subdivision=value)


def test_subdivision_with_an_explicit_lattice_is_refused():
    cam, centre = _one_voxel_camera()
    g = SparseGrids(1000.0, n_lines=1)
    g.add(centre[None, :], np.ones((1, 1)))
    with pytest.raises(ValueError, match="subdivision > 1 is for grids without lattice_m"):
        render_rayleigh(g, cam, lattice_m=500.0, subdivision=2)
    aligned = SparseGrids(1000.0, n_lines=1, frame=field_aligned_frame(FIELD, 4.0))
    aligned.add(centre[None, :], np.ones((1, 1)))
    with pytest.raises(ValueError, match="subdivision > 1 is for grids without lattice_m"):
        render_rayleigh(aligned, cam, lattice_m=500.0, subdivision=2)


FIELD = np.array([0.2, 0.1, -0.975])
"""A field 13° from the vertical: field-aligned voxels then lie along none of the world axes."""


def _aligned_voxels(along, seed=5, n=40, delta=1000.0):
    """Field-aligned grids (voxels Δ × Δ × rΔ, the long axis along FIELD) holding n clustered voxels
    of 3 lines, deposited at their centres."""
    g = SparseGrids(delta, n_lines=3, deposit="nearest", frame=field_aligned_frame(FIELD, along))
    rng = np.random.default_rng(seed)
    index = np.unique(rng.integers(-3, 4, size=(3 * n, 3)), axis=0)[:n] + np.array([30, -5, 40])
    g.add(g.voxel_centre_m(index), rng.random((index.shape[0], 3)) * 100.0 * g.voxel_volume_cm3)
    return g


@pytest.mark.parametrize(("k", "along"), [((2, 2, 8), 4.0), ((3, 3, 9), 2.5)])
def test_field_aligned_points_carry_the_grids_own_trilinear_field(k, along):
    # The lattice of k_a points per edge along the grids' own axes: each point holds the field that
    # the grids' trilinear reader (the one Cycles' sampling matches, trilinear in index space) gives
    # there, each point once, and the lattice's cells hold the voxels' photons.
    g = _aligned_voxels(along)
    centres, values = next(forward._lit_voxels(g))
    axes = g.frame * g.voxel_size_m
    points, field = forward._subdivide(centres, values, g.voxel_size_m, k, axes)
    np.testing.assert_allclose(field, g.sample(points), rtol=1e-6)  # the reader samples in float32
    steps = np.linalg.solve(axes, (points - centres[0]).T).T * np.asarray(k)
    np.testing.assert_allclose(steps, np.rint(steps), atol=1e-6)
    assert np.unique(np.rint(steps), axis=0).shape[0] == points.shape[0]
    assert field.any(axis=1).all()
    np.testing.assert_allclose(field.sum(axis=0) / np.prod(k), values.sum(axis=0), rtol=1e-12)


def _exact_aligned_footprint(cam, centre, axes, n=48, sub=8):
    """The box-filtered image of one trilinear field-aligned voxel (VER 1 photon cm⁻³ s⁻¹, edges
    the columns of ``axes``): its tent in index space by a midpoint rule of n points per cross-field
    edge (n r along), shared bilinearly among sub × sub sub-pixels, summed per pixel."""
    lengths = np.linalg.norm(axes, axis=0)
    counts = [max(n, round(n * length / lengths.min())) for length in lengths]
    o = [(np.arange(c) + 0.5) / c * 2.0 - 1.0 for c in counts]  # index offsets in (−1, 1)
    u = np.stack(np.meshgrid(*o, indexing="ij"), -1).reshape(-1, 3)
    tent = np.prod(1.0 - np.abs(u), axis=1)
    cell_cm3 = abs(np.linalg.det(axes)) * 8.0 / np.prod(counts) * 1e6
    pts = centre + u @ axes.T
    return _box_filtered_image(cam, pts, tent * cell_cm3, sub)


def test_a_field_aligned_voxel_has_the_footprint_of_its_trilinear_tent():
    # A 1 × 1 × 4 km voxel along a tilted field, 3.4 px across: the footprint-exact lattice (3 points
    # per cross-field edge, 12 along) against the old tent-weighted offset lattice at the cross-field
    # edge (0.6 spacings of blur) and the voxel-centre σ (subdivision 1: the centres across, 4 points along).
    cam, centre = _one_voxel_camera()
    g = SparseGrids(1000.0, n_lines=1, deposit="nearest", frame=field_aligned_frame(FIELD, 4.0))
    index = np.rint(g.world_to_index(centre[None, :]))
    at = g.voxel_centre_m(index)
    g.add(at, np.full((1, 1), g.voxel_volume_cm3))  # VER 1 photon cm⁻³ s⁻¹
    exact = _exact_aligned_footprint(cam, at[0], g.frame * g.voxel_size_m)
    omega = cam.pixel_solid_angle()
    images = {
        "default": render_rayleigh(g, cam, subdivision=3),
        "k1": render_rayleigh(g, cam, subdivision=1),
        "offset lattice": render_rayleigh(g, cam, lattice_m=1000.0),
    }
    err = {}
    for name, img in images.items():
        img = img[..., 0] * omega * 1e6
        assert img.sum() == pytest.approx(exact.sum(), rel=1e-3), name
        err[name] = np.linalg.norm(img - exact) / np.linalg.norm(exact)
    # Field-aligned grids default to FRAMED_SUBDIVISION (the centres across, the field lattice along B).
    np.testing.assert_array_equal(
        render_rayleigh(g, cam), render_rayleigh(g, cam, subdivision=forward.FRAMED_SUBDIVISION)
    )
    assert min(err["k1"], err["offset lattice"]) > 0.03  # a Gaussian's shape error at 3 px per voxel
    assert err["k1"] < err["offset lattice"]
    assert err["default"] < min(0.01, 0.15 * err["k1"], 0.15 * err["offset lattice"])


def test_field_aligned_voxels_smaller_than_a_pixel_keep_their_centres_across():
    cam, near = _one_voxel_camera()  # 3.4 px across at 16 km
    for distance, subdivided in ((80e3, False), (40e3, True)):
        g = SparseGrids(1000.0, n_lines=1, deposit="nearest", frame=field_aligned_frame(FIELD, 4.0))
        at = g.voxel_centre_m(np.rint(g.world_to_index(near[None, :] / np.linalg.norm(near) * distance)))
        g.add(at, np.ones((1, 1)) * 1e20)
        size = cam.project(at)[2][0] * 1000.0
        assert (size >= forward.SUBDIVIDE_FROM_PX) == subdivided
        fine, coarse = render_rayleigh(g, cam, subdivision=3), render_rayleigh(g, cam, subdivision=1)
        assert np.array_equal(fine, coarse) != subdivided
        np.testing.assert_allclose(fine.sum(), coarse.sum(), rtol=1e-3)


def _aligned_cluster(distance_m):
    """40 field-aligned voxels of 1 × 1 × 4 km clustered ``distance_m`` from the camera, and the camera."""
    cam, near = _one_voxel_camera()
    g = SparseGrids(1000.0, n_lines=1, deposit="nearest", frame=field_aligned_frame(FIELD, 4.0))
    rng = np.random.default_rng(3)
    index = np.unique(rng.integers(-3, 4, size=(120, 3)), axis=0)[:40]
    index = index + np.rint(g.world_to_index(near[None, :] / np.linalg.norm(near) * distance_m))
    g.add(g.voxel_centre_m(index), rng.random((index.shape[0], 1)) * 100.0 * g.voxel_volume_cm3)
    return cam, g


@pytest.mark.parametrize(("distance_m", "centres"), [(150e3, False), (400e3, True)])
def test_centres_below_px_splats_voxels_under_a_pixel_along_b_at_their_centres(monkeypatch, distance_m, centres):
    # At 400 km the 4 km long edge images 0.54 px: with centres_below_px = 1 each voxel is one point
    # (its light and centroid kept, its elongation not); at 150 km (1.5 px along B) the points along
    # B stay, and the image is the default's. Against a fine tent-weighted lattice as the reference.
    cam, g = _aligned_cluster(distance_m)
    reference = render_rayleigh(g, cam, lattice_m=125.0)
    counted = []
    splat = forward._splat
    monkeypatch.setattr(forward, "_splat", lambda c, p, w, b: (counted.append(p.shape[0]), splat(c, p, w, b))[1])
    image = render_rayleigh(g, cam, centres_below_px=1.0)
    default = render_rayleigh(g, cam)
    assert (sum(counted[:-1]) == g.active_voxel_count()) == centres
    assert sum(counted[-1:]) > g.active_voxel_count(), "by default the points along B stay"
    np.testing.assert_allclose(image.sum(), reference.sum(), rtol=1e-3)
    error = np.linalg.norm(image - reference) / np.linalg.norm(reference)
    if centres:
        assert 0.01 < error < 0.06, error  # the elongation lost, within the pixel
        assert np.linalg.norm(default - reference) / np.linalg.norm(reference) < 0.005
    else:
        np.testing.assert_array_equal(image, default)
        assert error < 0.005


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_a_bad_centres_below_px_names_itself(bad):
    cam, g = _aligned_cluster(150e3)
    with pytest.raises(ValueError, match="centres_below_px"):
        render_rayleigh(g, cam, centres_below_px=bad)


@pytest.mark.parametrize("centres_below_px", [None, 1.0])
def test_a_field_aligned_voxel_list_with_its_frame_renders_as_its_sparse_grids(centres_below_px):
    # read_lit(framed=True)'s (voxel edge, centres, VER, frame): the layer's reader. The same points
    # as the SparseGrids it came from, at 150 km (points along B) and 400 km (centres, if asked).
    for distance_m in (150e3, 400e3):
        cam, g = _aligned_cluster(distance_m)
        centres, values = (np.concatenate(a) for a in zip(*forward._lit_voxels(g)))
        listed = (g.voxel_size_m, centres, values.astype(np.float32), g.frame)
        kwargs = {"centres_below_px": centres_below_px}
        np.testing.assert_allclose(
            render_rayleigh(listed, cam, **kwargs), render_rayleigh(g, cam, **kwargs), rtol=1e-9, atol=0.0
        )
        lattice = render_rayleigh(listed, cam, lattice_m=500.0)
        np.testing.assert_allclose(lattice, render_rayleigh(g, cam, lattice_m=500.0), rtol=1e-9, atol=0.0)
