# SPDX-License-Identifier: GPL-3.0-or-later
"""The layer's exposure blur (physics.forward.shutter_instants, interpolate_motion): as many shutter
instants as the image motion needs, between motion steps interpolated as Cycles interpolates them."""

import math

import numpy as np
import pytest

from physics import forward
from physics.forward import LayerCamera, interpolate_motion, render_rayleigh, shutter_instants
from physics.lineofsight import camera_basis
from physics.voxels import SparseGrids


def _blob(voxel_m=500.0, seed=3, n=3000, centre=(20e3, 150e3, 110e3), spread=(20e3, 5e3, 15e3)):
    rng = np.random.default_rng(seed)
    g = SparseGrids(voxel_m)
    g.add(rng.normal(size=(n, 3)) * spread + centre, rng.random((n, 3)) * 1e20)
    return g


def _camera(width=96, height=54):
    f, u = camera_basis(20.0)
    return LayerCamera(width, height, (0.0, 0.0, 2.0), tuple(f), tuple(u), sensor_width_mm=36.0, lens_mm=16.0)


def _drift(east_m, count=3):
    """Motion steps of a drift of east_m over the shutter, centred on the frame's position."""
    steps = []
    for t in np.linspace(0.0, 1.0, count):
        m = np.eye(4)
        m[0, 3] = (t - 0.5) * east_m
        steps.append(m)
    return steps


def _mean_image(grids, cam, matrices):
    return sum(render_rayleigh(grids, cam, world_from_grid=m) for m in matrices) / len(matrices)


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _px_per_m(grids, cam):
    """Image motion (px) of the blob per metre of drift (the motion is linear in the drift)."""
    return forward.image_motion_px(grids, cam, _drift(1.0))


def test_a_static_aurora_is_imaged_once():
    g, cam = _blob(), _camera()
    still = np.eye(4)
    still[:3, 3] = (1e3, 2e3, 0.0)
    instants = shutter_instants(g, cam, [still, still.copy(), still.copy()])
    assert len(instants) == 1
    np.testing.assert_array_equal(instants[0], still)


def test_sub_step_motion_takes_the_middle_instant_and_more_motion_takes_instants_a_step_apart():
    g, cam = _blob(), _camera()
    per_m = _px_per_m(g, cam)
    slow = _drift(0.8 * forward.MOTION_STEP_PX / per_m)
    instants = shutter_instants(g, cam, slow)
    assert len(instants) == 1
    np.testing.assert_allclose(instants[0], slow[1], atol=1e-9)  # the shutter's middle
    moved_px = 2.5
    fast = _drift(moved_px / per_m)
    instants = shutter_instants(g, cam, fast)
    assert len(instants) == math.ceil(moved_px / forward.MOTION_STEP_PX) == 10
    # Successive instants move the lit voxels by at most a step in the image.
    for a, b in zip(instants, instants[1:]):
        assert forward.image_motion_px(g, cam, [a, b]) <= forward.MOTION_STEP_PX + 1e-9
    # The instants are the middles of equal parts of the shutter.
    np.testing.assert_allclose(
        [m[0, 3] for m in instants], [(k + 0.5) / 10 * fast[2][0, 3] * 2 - fast[2][0, 3] for k in range(10)]
    )


def test_long_motion_is_capped():
    g, cam = _blob(), _camera()
    fast = _drift(40.0 / _px_per_m(g, cam))
    assert len(shutter_instants(g, cam, fast)) == forward.MOTION_SAMPLES_MAX


def test_motion_outside_the_image_does_not_count():
    # A blob far to the camera's right moves 50 px a shutter, but is not in the image at any instant.
    g, cam = _blob(centre=(400e3, 150e3, 110e3), spread=(5e3, 5e3, 5e3)), _camera()
    steps = _drift(20e3)
    assert forward.image_motion_px(g, cam, steps) == 0.0
    assert len(shutter_instants(g, cam, steps)) == 1


@pytest.mark.parametrize(
    ("voxel_m", "bound_one", "bound_two"),
    [
        (500.0, 0.013, 0.0085),  # voxels of 0.14 px: detail at the pixel scale, the worst case
        (3500.0, 0.0012, 0.0009),  # voxels of 1 px
    ],
)
def test_sub_step_motion_is_imaged_as_the_continuous_smear_within_its_stated_error(voxel_m, bound_one, bound_two):
    """forward.MOTION_STEP_PX's figures: one instant for motion of a step (¼ px), two for half a pixel,
    against 32 instants (the continuous smear within 1e-4): the error stated there."""
    g, cam = _blob(voxel_m), _camera()
    per_m = _px_per_m(g, cam)
    voxel_px = voxel_m * per_m
    assert voxel_px == pytest.approx(0.14 if voxel_m == 500.0 else 1.0, abs=0.01)
    one_step = _drift(0.999 * forward.MOTION_STEP_PX / per_m)
    two_steps = _drift(1.998 * forward.MOTION_STEP_PX / per_m)
    assert len(shutter_instants(g, cam, one_step)) == 1 and len(shutter_instants(g, cam, two_steps)) == 2
    for steps, bound in ((one_step, bound_one), (two_steps, bound_two)):
        chosen = _mean_image(g, cam, shutter_instants(g, cam, steps))
        smear = _mean_image(g, cam, [interpolate_motion(steps, (k + 0.5) / 32) for k in range(32)])
        error = _rel(chosen, smear)
        print(f"voxels {voxel_px:.2f} px, motion {forward.image_motion_px(g, cam, steps):.2f} px: {error:.2e}")
        assert error < bound
        # ...where the frame's image alone (one instant at the shutter's opening) is far off.
        assert _rel(render_rayleigh(g, cam, world_from_grid=steps[0]), smear) > 3 * error


def test_translation_and_stretch_are_interpolated_linearly_between_steps():
    a, b, c = np.eye(4), np.eye(4), np.eye(4)
    a[:3, 3], b[:3, 3], c[:3, 3] = (0.0, 0.0, 0.0), (100.0, 0.0, 0.0), (100.0, 300.0, 0.0)
    b[:3, :3] = np.diag([2.0, 1.0, 1.0])
    np.testing.assert_allclose(interpolate_motion([a, b, c], 0.25), _with(np.diag([1.5, 1.0, 1.0]), (50.0, 0.0, 0.0)))
    np.testing.assert_allclose(
        interpolate_motion([a, b, c], 0.75), _with(np.diag([1.5, 1.0, 1.0]), (100.0, 150.0, 0.0))
    )
    for t, m in ((0.0, a), (0.5, b), (1.0, c)):
        np.testing.assert_allclose(interpolate_motion([a, b, c], t), m, atol=1e-12)


def _with(linear, translation):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = linear, translation
    return m


def _rot_z(deg):
    r = math.radians(deg)
    return np.array([[math.cos(r), -math.sin(r), 0.0], [math.sin(r), math.cos(r), 0.0], [0.0, 0.0, 1.0]])


def test_rotation_is_interpolated_by_slerp_the_short_way_with_its_scale_kept():
    a, b = _with(2.0 * _rot_z(0.0), (0, 0, 0)), _with(2.0 * _rot_z(120.0), (0, 0, 0))
    # Slerp, not a matrix lerp: at a quarter the object is turned 30°, and still scaled 2× (a lerp
    # of the matrices would shrink it).
    np.testing.assert_allclose(interpolate_motion([a, b], 0.25)[:3, :3], 2.0 * _rot_z(30.0), atol=1e-12)
    # From 170° to -170° is 20° the short way round, through 180°.
    c, d = _with(_rot_z(170.0), (0, 0, 0)), _with(_rot_z(-170.0), (0, 0, 0))
    np.testing.assert_allclose(interpolate_motion([c, d], 0.5)[:3, :3], _rot_z(180.0), atol=1e-12)
    # A mirrored object (negative scale) keeps its mirror along the way.
    e, f = _with(-_rot_z(0.0), (0, 0, 0)), _with(-_rot_z(90.0), (0, 0, 0))
    np.testing.assert_allclose(interpolate_motion([e, f], 0.5)[:3, :3], -_rot_z(45.0), atol=1e-12)


def test_bad_motion_input_names_what_is_wrong():
    with pytest.raises(ValueError, match=r"time = 1\.5 is out of range; valid range \[0, 1\]"):
        interpolate_motion([np.eye(4), np.eye(4)], 1.5)
    with pytest.raises(ValueError, match="finite, invertible"):
        interpolate_motion([np.eye(4), np.full((4, 4), np.nan)], 0.5)
    with pytest.raises(ValueError, match="at least one"):
        shutter_instants(_blob(), _camera(), [])
