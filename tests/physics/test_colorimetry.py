# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.colorimetry: the colour-science glue shared by lines, stars and sky."""

import numpy as np
import pytest

from physics import colorimetry, nightsky, stars
from physics.colorimetry import (
    WORKING_SPACES,
    check_working_space,
    cie_1931_cmfs,
    colour_science,
    luminance_weights,
    xyz_to_working_rgb,
)


def _d65_white_xyz():
    colour = colour_science()
    return colour.xy_to_XYZ(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])


@pytest.mark.parametrize("space", list(WORKING_SPACES))
def test_display_white_is_the_working_spaces_white(space):
    # Rec.709 and Rec.2020 are D65 spaces; ACEScg (white ~D60) is reached by Bradford adaptation,
    # so D65 on the display is (1, 1, 1) there too. Without the adaptation ACEScg's would be bluish.
    np.testing.assert_allclose(xyz_to_working_rgb(_d65_white_xyz(), space), np.ones(3), atol=2e-4)


def test_acescg_adapts_by_bradford():
    colour = colour_science()
    xyz = np.array([0.3, 0.5, 0.2])
    expected = colour.XYZ_to_RGB(
        xyz,
        colour.RGB_COLOURSPACES["ACEScg"],
        illuminant=colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"],
        chromatic_adaptation_transform="Bradford",
    )
    np.testing.assert_allclose(xyz_to_working_rgb(xyz, "ACEScg"), expected, rtol=1e-12)
    assert colorimetry.CHROMATIC_ADAPTATION == "Bradford"


def test_xyz_to_rgb_keeps_the_leading_shape():
    xyz = np.tile(_d65_white_xyz(), (4, 2, 1))
    assert xyz_to_working_rgb(xyz).shape == (4, 2, 3)


def test_luminance_weights_are_rec709s():
    np.testing.assert_array_equal(luminance_weights(), luminance_weights("Linear Rec.709"))
    np.testing.assert_allclose(luminance_weights("Linear Rec.709"), [0.2126, 0.7152, 0.0722], atol=1e-4)
    np.testing.assert_allclose(luminance_weights("Linear Rec.2020"), [0.2627, 0.6780, 0.0593], atol=1e-4)
    for space in WORKING_SPACES:
        assert luminance_weights(space).sum() == pytest.approx(1.0, abs=1e-6)


def test_cmfs_are_the_1931_observer_at_5_nm(monkeypatch):
    monkeypatch.setattr(colorimetry, "_CMFS_CACHE", {})  # compute them here, not in an earlier test
    wavelengths, xyz_bar = cie_1931_cmfs()
    assert wavelengths.shape == (95,) and xyz_bar.shape == (95, 3)
    assert wavelengths[0] == 360.0 and wavelengths[-1] == 830.0
    np.testing.assert_array_equal(np.diff(wavelengths), 5.0)
    assert xyz_bar.dtype == np.float64
    assert xyz_bar[np.searchsorted(wavelengths, 555.0), 1] == pytest.approx(1.0, abs=1e-4)
    assert xyz_bar[np.searchsorted(wavelengths, 600.0), 0] == pytest.approx(1.0622, abs=1e-4)
    # shared between callers: nobody may write into them
    assert cie_1931_cmfs()[1] is xyz_bar
    for shared in (wavelengths, xyz_bar):
        with pytest.raises(ValueError):
            shared[0] = 1.0


@pytest.mark.parametrize(
    "call",
    [
        lambda space: xyz_to_working_rgb(np.ones(3), space),
        luminance_weights,
        check_working_space,
        lambda space: stars.blackbody_rgb(5772.0, space),
        nightsky.airglow_rgb,
        nightsky.moonlit_sky_rgb,
    ],
)
def test_unknown_working_space_is_named(call):
    with pytest.raises(ValueError, match=r'working_space = "sRGB" is invalid.*Linear Rec\.709'):
        call("sRGB")


def test_colour_import_leaves_no_fake_modules_behind():
    """colour-science mocks Matplotlib when it is missing; none of that may leak into Blender."""
    import subprocess
    import sys

    # Matplotlib is blocked in the child, so colour-science makes its stand-ins whether or not
    # this environment has Matplotlib (bench-render installs it here; Blender has none). The
    # import runs here too, so that make mutate knows this test covers it (it maps tests to
    # code by what runs in the test's own process).
    from physics import colorimetry

    colorimetry.colour_science()
    code = (
        "import sys\n"
        "class NoMatplotlib:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] == 'matplotlib':\n"
        "            raise ImportError(name)\n"
        "sys.meta_path.insert(0, NoMatplotlib())\n"
        "from physics import rgb; rgb.line_rgb(557.7)\n"
        "print(sorted(n for n, m in sys.modules.items() if type(m).__module__.startswith('unittest.mock')))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=__import__("pathlib").Path(__file__).resolve().parents[2],
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
