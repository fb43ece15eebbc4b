# SPDX-License-Identifier: GPL-3.0-or-later
"""The aurora's environment image (physics.envmap): the world's mapping is the camera's, the
image's flux is the aurora's, its size follows the scene camera's pixel, bad input is refused."""

import math

import numpy as np
import pytest

from physics import envmap
from physics.forward import render_rayleigh, total_flux
from physics.voxels import SparseGrids


def test_direction_uv_is_where_the_zenith_camera_images_a_direction():
    """The world's node graph looks the image up at direction_uv: it must be the pixel the forward
    mapping put that direction's light in (east on the left seen from below, north at the top)."""
    camera = envmap.zenith_camera(256)
    rng = np.random.default_rng(4)
    d = rng.normal(size=(500, 3))
    d[:, 2] = np.abs(d[:, 2]) + 1e-3
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    px, py, _, visible = camera.project(d * 1e5)
    u, v, above = envmap.direction_uv(d)
    assert visible.all() and above.all()
    np.testing.assert_allclose(u * 256, px, atol=1e-6)
    np.testing.assert_allclose((1.0 - v) * 256, py, atol=1e-6)
    # The horizon is the circle touching the square's edges; the zenith its centre; north up.
    u, v, _ = envmap.direction_uv(np.array([[0.0, 1.0, 1e-9], [1.0, 0.0, 1e-9], [0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(np.stack([u, v], 1), [[0.5, 1.0], [0.0, 0.5], [0.5, 0.5]], atol=1e-6)
    assert not envmap.direction_uv(np.array([[0.0, 1.0, -0.1]]))[2][0], "below the horizon: no image"


def test_the_image_holds_the_aurora_flux_whatever_its_size():
    """Equal-area pixels: Σ radiance × pixel solid angle is the same flux at any image size (a
    curtain 150 km north at 110 km), so the light on the snow does not depend on the size chosen."""
    grids = SparseGrids(2000.0)
    rng = np.random.default_rng(2)
    points = rng.normal(size=(4000, 3)) * (40e3, 3e3, 10e3) + (0.0, 150e3, 110e3)
    grids.add(points, np.ones((4000, 3)) * 1e24)
    fluxes = [total_flux(render_rayleigh(grids, envmap.zenith_camera(n)), envmap.zenith_camera(n)) for n in (128, 512)]
    np.testing.assert_allclose(fluxes[0], fluxes[1], rtol=1e-3)
    assert fluxes[0][0] > 0


def test_size_follows_the_camera_pixel_and_is_bounded():
    # The 14 mm default camera at 960 px: 0.153° per pixel at the centre → 1504 px (0.25 px per
    # radian per pixel of size radially at the horizon: 1493 px, up to a multiple of 16).
    pixel = 2.0 * math.atan(36.0 / (2.0 * 14.0 * 960))
    size = envmap.size_for(pixel)
    assert size == 1504
    assert 1.0 / (envmap.HORIZON_PX_PER_RAD * size) <= pixel, "the horizon's pixel no wider than the camera's"
    assert envmap.size_for(1.0) == envmap.MIN_SIZE_PX and envmap.size_for(1e-5) == envmap.MAX_SIZE_PX


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_bad_pixel_angle_names_the_parameter(bad):
    with pytest.raises(ValueError, match="pixel_angle_rad"):
        envmap.size_for(bad)


@pytest.mark.parametrize("bad", [64, 5000, 200.5, True])
def test_bad_size_names_the_parameter(bad):
    with pytest.raises(ValueError, match="size_px"):
        envmap.zenith_camera(bad)


def test_the_image_is_as_fine_as_the_sharpest_reflection_and_the_camera_pixel():
    pixel = 2.0 * math.atan(36.0 / (2.0 * 14.0 * 960))  # 2.7 mrad
    assert envmap.detail_rad(pixel) == envmap.DIFFUSE_DETAIL_RAD, "diffuse only: the image only lights"
    assert envmap.size_for(envmap.detail_rad(pixel)) == 256
    # GGX α = r², the reflection spreads 2α: open water (0.02) is a mirror finer than the camera's
    # pixel, rough ice (0.25: 0.125 rad) is as coarse as diffuse, 0.05 (5 mrad) in between.
    assert envmap.reflection_detail_rad(0.05) == pytest.approx(0.005)
    assert envmap.detail_rad(pixel, [0.02, 0.9]) == pixel
    assert envmap.detail_rad(pixel, [0.25]) == envmap.DIFFUSE_DETAIL_RAD
    assert envmap.detail_rad(pixel, [0.25, 0.05]) == pytest.approx(0.005)
    assert envmap.detail_rad(0.1, [0.0]) == 0.1, "a coarse camera pixel bounds it"
    assert envmap.size_for(envmap.detail_rad(pixel, [0.0])) == envmap.size_for(pixel)


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan])
def test_a_bad_roughness_names_the_parameter(bad):
    with pytest.raises(ValueError, match="roughness"):
        envmap.reflection_detail_rad(bad)
