# SPDX-License-Identifier: GPL-3.0-or-later
"""Radiometric calibration, black-box: a slab of known volume emission rate displays its analytic luminance.

A uniform slab of VER ε (photons cm⁻³ s⁻¹) and thickness T (m) has the column ε·T·100 cm and,
seen along a ray at angle θ to its normal, the radiance L = 10⁶ ε T / cos θ · h c / λ / (4π)
W m⁻² sr⁻¹. A D65 display shows it with the luminance 683 ȳ(λ) L cd m⁻², times the
photographic gain. Nothing here comes from ``physics.rgb``: the rendered working-space pixels
go to XYZ with colour-science's matrices (Bradford from ACEScg's D60 white to D65, as Blender's
``ACES-AP1_to_CIE-XYZ-D65_BFD``), ȳ is read from the CIE 1931 table, L from CODATA constants.
"""

from __future__ import annotations

import importlib
import math
import sys
import warnings
from pathlib import Path

import bpy
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from results import record_test_figure  # noqa: E402

SLAB_THICKNESS_M = 2_000.0
RECORD_TOLERANCE = 3e-5
"""The recorded ratios are rewritten only past this: repeated renders scatter by ±1 in the fifth
decimal (Cycles' threads), and the docs quote them to 0.01 % (bench/report.py)."""
VOXEL_M = 500.0
DISTANCE_M = 100_000.0


def module(addon, name):
    """A submodule of the installed extension (e.g. ``physics.voxels``)."""
    return importlib.import_module(f"{addon.__name__}.{name}")


def write_slab(addon, path, line_index, ver, thickness_m=SLAB_THICKNESS_M):
    """One uniform slab, perpendicular to +Y at DISTANCE_M, in the given line's grid only."""
    grids = module(addon, "physics.voxels").SparseGrids(VOXEL_M, deposit="nearest")
    half = 20_000.0
    xs = np.arange(-half, half + 1, VOXEL_M)
    ys = DISTANCE_M + np.arange(0.0, thickness_m, VOXEL_M)
    zs = np.arange(-half, half + 1, VOXEL_M)
    centres = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    photons = np.zeros((len(centres), 3))
    photons[:, line_index] = ver * (VOXEL_M * 100.0) ** 3  # photons s⁻¹ per voxel
    grids.add(centres, photons)
    module(addon, "physics.vdb").write_grids(path, grids, {"seed": 0, "parameter_hash": "slab", "version": 1})


def render_black_world(scene, scene_build, exr_path):
    """Render ``scene`` (its camera set) over a black world at 24x24 px, 16 samples, no denoising,
    Standard view, to a 32-bit EXR at ``exr_path``; its linear RGB pixels, (24, 24, 3) float64."""
    scene.world = bpy.data.worlds.new("Black")  # a new world is grey (0.05) unless told otherwise
    scene.world.color = (0.0, 0.0, 0.0)
    if scene.world.node_tree is not None:  # 5.x: worlds always have nodes
        scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene_build.configure_cycles(scene, samples=16, resolution=(24, 24))
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(exr_path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(scene.render.filepath)
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(24, 24, 4)[..., :3]
    bpy.data.images.remove(image)
    return pixels


def render_slab(addon, tmp_path, line_index, working_space="Linear Rec.709", thickness_m=SLAB_THICKNESS_M):
    scene = bpy.context.scene
    if working_space != "Linear Rec.709":
        assert bpy.ops.wm.set_working_color_space(working_space=working_space) == {"FINISHED"}
    path = tmp_path / f"slab_{line_index}_{thickness_m:.0f}.vdb"
    ver = 3.0e5
    write_slab(addon, path, line_index, ver, thickness_m)
    scene_build = module(addon, "aurora_addon.scene_build")
    scene.aurora_sky.use_extinction = False  # seen at 0° elevation; extinction has its own test (test_sky)
    obj = scene_build.create_aurora_object(bpy.context, path, name="Slab")
    camera_data = bpy.data.cameras.new("Calibration")
    camera_data.lens = 200.0  # narrow: every pixel crosses the slab within 5° of its normal
    camera_data.clip_end = 1e6
    camera = bpy.data.objects.new("Calibration", camera_data)
    camera.rotation_euler = (math.radians(90.0), 0.0, 0.0)  # looks along +Y
    bpy.context.collection.objects.link(camera)
    scene.camera = camera
    pixels = render_black_world(scene, scene_build, tmp_path / f"slab_{line_index}_{thickness_m:.0f}.exr")
    material = obj.data.materials[0]
    gain = material.node_tree.nodes[scene_build.EXPOSURE_NODE].outputs[0].default_value
    return pixels[CENTRE, CENTRE].reshape(-1, 3), ver, gain


SPACES = ["Linear Rec.709"] + (["Linear Rec.2020", "ACEScg"] if bpy.app.version >= (5, 0, 0) else [])
COLOURSPACE = {"Linear Rec.709": "ITU-R BT.709", "Linear Rec.2020": "ITU-R BT.2020", "ACEScg": "ACEScg"}
PLANCK, LIGHT = 6.62607015e-34, 299792458.0  # CODATA 2018, exact
CENTRE = slice(6, 18)  # the central 12 x 12 of 24 x 24 pixels


def _colour():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour
    return colour


def _d65():
    return np.asarray(_colour().CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])


def _convert(function, value, space):
    colour = _colour()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return np.asarray(
            function(
                value,
                colour.RGB_COLOURSPACES[COLOURSPACE[space]],
                illuminant=_d65(),
                chromatic_adaptation_transform="Bradford",
            ),
            dtype=np.float64,
        )


def display_xyz(rgb, space):
    """Working-space RGB -> the XYZ a D65 display shows (Bradford for ACEScg), via colour-science."""
    return _convert(_colour().RGB_to_XYZ, rgb, space)


def cie_xyz_bar(wavelength_nm):
    """CIE 1931 2° colour-matching functions at a wavelength, linear between the 1 nm samples."""
    cmfs = _colour().MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    return np.array([np.interp(wavelength_nm, cmfs.wavelengths, cmfs.values[:, k]) for k in range(3)])


def mean_obliquity():
    """Mean 1/cos θ of the central pixels' rays: 200 mm lens on the default 36 mm sensor, 24 px."""
    tan = (np.arange(24)[CENTRE] + 0.5 - 12.0) / 12.0 * (18.0 / 200.0)
    return float(np.mean(np.sqrt(1.0 + tan[:, None] ** 2 + tan[None, :] ** 2)))


def analytic_luminance(line, ver, thickness_m):
    """683 ȳ(λ) L in cd m⁻² averaged over the central pixels, from first principles."""
    radiance = 1e6 * ver * thickness_m * mean_obliquity() * PLANCK * LIGHT / (line * 1e-10) / (4.0 * np.pi)
    return 683.0 * cie_xyz_bar(line / 10.0)[1] * radiance


@pytest.mark.parametrize("space", SPACES)
@pytest.mark.parametrize("line_index, line", [(0, 4278), (1, 5577), (2, 6300)])
def test_slab_displays_its_analytic_luminance_and_the_lines_hue(addon, tmp_path, space, line_index, line):
    pixels, ver, gain = render_slab(addon, tmp_path, line_index, space)
    mean = pixels.mean(axis=0)
    xyz = display_xyz(mean, space) / gain
    expected = analytic_luminance(line, ver, SLAB_THICKNESS_M)
    print(f"calibration {line} {space}: displayed / analytic luminance = {xyz[1] / expected:.5f}")
    # docs/architecture.md quotes this very measurement (bench/report.py reads the record).
    record_test_figure(
        "calibration",
        bpy.app.version_string,
        {f"{line} {space}": round(xyz[1] / expected, 5)},
        "tests/blender/test_calibration.py::test_slab_displays_its_analytic_luminance_and_the_lines_hue",
        tolerance=RECORD_TOLERANCE,
    )
    # Emission of a uniform slab is integrated exactly by ray marching; what is left is float32
    # pixels and the CMF interpolation: 0.2 % catches any colour or radiance error worth the name
    # (the ACEScg blue once showed 0.57 of its luminance).
    assert xyz[1] == pytest.approx(expected, rel=2e-3)
    # Hue: the displayed chromaticity lies on the line from the spectral locus to D65 white ...
    locus = cie_xyz_bar(line / 10.0)
    xy, xy_locus = xyz[:2] / xyz.sum(), locus[:2] / locus.sum()
    toward = (_d65() - xy_locus) / np.linalg.norm(_d65() - xy_locus)
    offset = xy - xy_locus
    assert abs(offset[0] * toward[1] - offset[1] * toward[0]) < 1e-3
    # ... as saturated as the working space allows: the locus itself inside the gamut, else on
    # the gamut's boundary (its smallest component zero), between the locus and the white
    if np.min(_convert(_colour().XYZ_to_RGB, locus, space)) >= 0.0:
        np.testing.assert_allclose(xy, xy_locus, atol=1e-3)
    else:
        assert 0.0 <= mean.min() < 1e-3 * mean.max()
        assert 0.0 < offset @ toward < np.linalg.norm(_d65() - xy_locus)


@pytest.mark.xfail(
    bpy.app.version < (5, 0, 0),
    strict=True,
    reason=(
        "Blender 4.5's Cycles (no volume_biased ray marching) renders this 4 km slab at 0.969 of its analytic "
        "luminance and an 8 km one at 0.985, while the 2 km one is exact; 5.x renders all three within 0.01 %"
    ),
)
def test_twice_the_path_displays_twice_the_light(addon, tmp_path):
    # independent of any colour: a slab twice as thick doubles every channel (the shader reads
    # the grid as emission per unit length, neither clamped nor normalised)
    thin, _, _ = render_slab(addon, tmp_path, 1)
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)  # only the thick slab in view
    thick, _, _ = render_slab(addon, tmp_path, 1, thickness_m=2 * SLAB_THICKNESS_M)
    np.testing.assert_allclose(thick.mean(axis=0), 2.0 * thin.mean(axis=0), rtol=2e-3)


# -- field-aligned grids: the voxels follow B (tilted) and are 4x longer along it ---------------

ALIGNED_FIELD = (0.21, -0.16, -0.965)  # downward, ~75° inclination, some declination
ALIGNED_ALONG = 4.0


def write_aligned_slab(addon, path, normal_axis, ver, layers, along=ALIGNED_ALONG):
    """A uniform slab of ``layers`` voxels across index axis ``normal_axis`` of field-aligned grids
    ``along`` times longer along B, ±6 km laterally (the camera's central pixels see ±4.5 km, its
    corners lie beyond ±8 km), centred on that axis' world direction at DISTANCE_M; 557.7 nm only.
    Returns the grids and the slab's thickness along its normal in metres."""
    voxels = module(addon, "physics.voxels")
    frame = voxels.field_aligned_frame(np.array(ALIGNED_FIELD), along)
    grids = voxels.SparseGrids(VOXEL_M, deposit="nearest", frame=frame)
    edge = float(grids.edges_m[normal_axis])
    first = round(DISTANCE_M / edge)
    axes = [np.arange(-n, n + 1) for n in np.round(6000.0 / grids.edges_m).astype(int)]
    axes[normal_axis] = np.arange(first, first + layers)
    index = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    photons = np.zeros((len(index), 3))
    photons[:, 1] = ver * grids.voxel_volume_cm3
    grids.add(grids.voxel_centre_m(index), photons)
    module(addon, "physics.vdb").write_grids(path, grids, {"seed": 0, "parameter_hash": "slab", "version": 1})
    return grids, layers * edge


@pytest.mark.parametrize("normal_axis, layers", [(0, 4), (2, 1)], ids=["across-B", "along-B"])
def test_field_aligned_slab_renders_its_analytic_luminance(addon, tmp_path, normal_axis, layers):
    # The rotated, stretched transform is the file's own: Blender's volume object must place the
    # voxels by it and Cycles step through them (along B: a slab one 2 km voxel thick, seen along
    # its long edge) to the same analytic luminance as the axis-aligned slab, within 1 %.
    ratio = render_aligned_slab(addon, tmp_path, normal_axis, layers, ALIGNED_ALONG)
    record_test_figure(
        "calibration_field_aligned",
        bpy.app.version_string,
        {f"{'across' if normal_axis == 0 else 'along'} B": round(ratio, 5)},
        "tests/blender/test_calibration.py::test_field_aligned_slab_renders_its_analytic_luminance",
        tolerance=RECORD_TOLERANCE,
    )
    assert ratio == pytest.approx(1.0, rel=1e-2)


@pytest.mark.parametrize("normal_axis, layers", [(0, 4), (2, 1)], ids=["across-B", "along-B"])
def test_the_finest_camera_voxels_long_along_b_render_their_analytic_luminance(addon, tmp_path, normal_axis, layers):
    # Below 100 m across, the camera's voxels are as much longer along B as keeps a 100 m voxel's
    # volume (physics.camera.along_field_for_voxel: 15.26 edges at its 64 m floor, the corona's rays
    # at 1920 px): Cycles must step through voxels that long as through the 4x ones, within 1 %.
    camera = module(addon, "physics.camera")
    along = camera.along_field_for_voxel(camera.VOXEL_BOUNDS_M[0])
    assert along > 15.0
    assert render_aligned_slab(addon, tmp_path, normal_axis, layers, along) == pytest.approx(1.0, rel=1e-2)


def render_aligned_slab(addon, tmp_path, normal_axis, layers, along):
    """Displayed / analytic luminance of :func:`write_aligned_slab`'s slab seen along its normal."""
    from mathutils import Matrix

    scene = bpy.context.scene
    path = tmp_path / f"aligned_{normal_axis}.vdb"
    ver = 3.0e5
    grids, thickness = write_aligned_slab(addon, path, normal_axis, ver, layers, along)
    scene_build = module(addon, "aurora_addon.scene_build")
    scene.aurora_sky.use_extinction = False
    obj = scene_build.create_aurora_object(bpy.context, path, name="Aligned slab")
    # The camera at the origin looks along the slab's normal (a column of the frame).
    forward = grids.frame[:, normal_axis] / np.linalg.norm(grids.frame[:, normal_axis])
    helper = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    right = np.cross(forward, helper)
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    camera_data = bpy.data.cameras.new("Calibration")
    camera_data.lens = 200.0
    camera_data.clip_end = 1e6
    camera = bpy.data.objects.new("Calibration", camera_data)
    camera.matrix_world = Matrix(
        [[*right, 0.0], [*up, 0.0], [*(-forward), 0.0], [0.0, 0.0, 0.0, 1.0]]
    ).transposed()  # columns: camera X = right, Y = up, Z = -forward
    bpy.context.collection.objects.link(camera)
    scene.camera = camera
    pixels = render_black_world(scene, scene_build, tmp_path / f"aligned_{normal_axis}.exr")
    gain = obj.data.materials[0].node_tree.nodes[scene_build.EXPOSURE_NODE].outputs[0].default_value
    xyz = display_xyz(pixels[CENTRE, CENTRE].reshape(-1, 3).mean(axis=0), "Linear Rec.709") / gain
    expected = analytic_luminance(5577, ver, thickness)
    print(
        f"field-aligned slab ({'across' if normal_axis == 0 else 'along'} B, {along:g}x): displayed / analytic = "
        f"{xyz[1] / expected:.5f}"
    )
    # Placed by the file's transform: the slab's light is in the centre, none at the image's corners
    assert pixels[0, 0].max() < 1e-3 * pixels[CENTRE, CENTRE].max()
    return float(xyz[1] / expected)
