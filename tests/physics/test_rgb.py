# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.rgb: radiance per photon path, line colours, exposure."""

import sys
import warnings

import numpy as np
import pytest

from physics.constants import LINES
from physics.rgb import WORKING_SPACES, exposure_gain, line_colours, line_rgb, photon_radiance_factor


@pytest.mark.parametrize("line, nw_per_kr", [(4278, 369.5), (5577, 283.4), (6300, 250.9), (3914, 403.9)])
def test_radiance_factor_physics_md_6_1(line, nw_per_kr):
    # 1 kR = 1e9 photons cm^-2 s^-1 column = a path of 1e7 photons cm^-3 s^-1 x 1 m
    assert photon_radiance_factor(line) * 1e7 * 1e9 == pytest.approx(nw_per_kr, abs=0.06)


def test_radiance_factor_bad():
    for bad in (0, -1, np.nan):
        with pytest.raises(ValueError, match="line"):
            photon_radiance_factor(bad)


def _colour():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour
    return colour


@pytest.mark.parametrize("space", list(WORKING_SPACES))
def test_no_negative_components_and_displayed_luminance_kept(space):
    # the luminance a D65 display shows (working RGB -> XYZ D65, Bradford from ACEScg's white)
    # is the stimulus' own 683 ybar in every working space, desaturated or not
    colour = _colour()
    cs = colour.RGB_COLOURSPACES[WORKING_SPACES[space]]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    for wl in list(np.linspace(380, 780, 41)) + [427.8, 557.7, 630.0]:
        c = line_rgb(wl, space)
        assert c.shape == (3,) and np.isfinite(c).all() and (c >= 0).all()
        xyz = 683.0 * colour.wavelength_to_XYZ(wl, cmfs)
        shown = colour.RGB_to_XYZ(c, cs, illuminant=d65, chromatic_adaptation_transform="Bradford")
        assert float(shown[1]) == pytest.approx(float(xyz[1]), rel=1e-9), wl


def test_557_chromaticity_vs_colour_science():
    colour = _colour()
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    xy_true = colour.XYZ_to_xy(colour.wavelength_to_XYZ(557.7, cmfs))
    # The out-of-gamut colour is desaturated toward white: its chromaticity lies on the
    # segment from the white point to the spectral chromaticity (same hue), at the gamut
    # boundary. In Rec.2020 (primaries on the locus at 467, 532, 630 nm) it stays within
    # 0.02 of the spectral chromaticity; Rec.709's gamut is smaller.
    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    for space, tol in (("Linear Rec.2020", 0.02), ("ACEScg", 0.03), ("Linear Rec.709", 0.08)):
        cs = colour.RGB_COLOURSPACES[WORKING_SPACES[space]]
        c = line_rgb(557.7, space)
        xyz = np.asarray(cs.matrix_RGB_to_XYZ) @ c
        if space == "ACEScg":  # back to D65 for comparison
            xyz = colour.chromatic_adaptation(
                xyz,
                colour.xy_to_XYZ(cs.whitepoint),
                colour.xy_to_XYZ(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]),
                method="Von Kries",
                transform="Bradford",
            )
        xy = colour.XYZ_to_xy(xyz)
        assert np.hypot(*(xy - xy_true)) < tol, space
        if space != "ACEScg":  # ACEScg (AP1) holds 557.7 nm; the others do not
            assert min(c) == pytest.approx(
                0.0, abs=1e-9 * max(c)
            )  # on the gamut boundary  # same white: hue exact (collinear with white and locus)
            d1, d2 = xy - white, xy_true - white
            assert abs(d1[0] * d2[1] - d1[1] * d2[0]) < 1e-9
        assert c[1] > c[0] > c[2]  # green dominant, yellowish


def test_in_gamut_colour_is_exact():
    # 630.0 nm is Rec.2020's red primary: (almost) no clipping, chromaticity exact.
    colour = _colour()
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    cs = colour.RGB_COLOURSPACES["ITU-R BT.2020"]
    c = line_rgb(630.0, "Linear Rec.2020")
    xy = colour.XYZ_to_xy(np.asarray(cs.matrix_RGB_to_XYZ) @ c)
    np.testing.assert_allclose(xy, colour.XYZ_to_xy(colour.wavelength_to_XYZ(630.0, cmfs)), atol=2e-3)


def test_line_hues():
    c = line_colours("Linear Rec.709")
    assert c.shape == (len(LINES), 3)
    assert c[0, 2] > c[0, 0] > c[0, 1]  # 427.8 violet-blue
    assert np.argmax(c[1]) == 1  # 557.7 green
    assert np.argmax(c[2]) == 0  # 630.0 red


def test_bad_arguments():
    with pytest.raises(ValueError, match="working_space"):
        line_rgb(557.7, "sRGB")
    for wl in (300.0, 900.0, np.nan):
        with pytest.raises(ValueError, match="wavelength_nm"):
            line_rgb(wl)
    for kw in ({"iso": 0}, {"f_number": -2}, {"shutter_s": np.inf}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            exposure_gain(**kw)


def test_exposure_gain():
    assert exposure_gain() == pytest.approx(0.18 * 8 * 3200 / (12.5 * 2.8**2))
    # one stop more light (double time) doubles the gain; f-number scales as N^-2
    assert exposure_gain(shutter_s=16) == pytest.approx(2 * exposure_gain())
    assert exposure_gain(f_number=5.6) == pytest.approx(exposure_gain() / 4)
    # the luminance metered as middle grey maps to 0.18
    lum = 12.5 * 2.8**2 / (8 * 3200)
    assert lum * exposure_gain() == pytest.approx(0.18)


def test_warnings_silenced(recwarn):
    line_rgb(557.7)
    assert not [w for w in recwarn if "related API features are not available" in str(w.message)]


def test_import_is_lazy():
    # importing physics.rgb must not import colour (it costs ~0.8 s)
    import subprocess

    code = "import sys, physics.rgb, physics.vdb; print('colour' in sys.modules, 'openvdb' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_radiance_factor_is_the_rayleigh_definition():
    # A path of 1 photon cm^-3 s^-1 over 1 m is a column of 100 photons cm^-2 s^-1 (1e-4 R),
    # i.e. 100e4 photons m^-2 s^-1 over 4 pi sr (Hunten 1956), each of energy h c / lambda
    # (exact SI h and c).
    h, c = 6.62607015e-34, 299792458.0
    for line in (*LINES, 0.5, 1e5):  # any positive wavelength in angstrom
        per_photon_j = h * c / (line * 1e-10)
        assert photon_radiance_factor(line) == pytest.approx(
            100.0 * 1e4 * per_photon_j / (4 * np.pi), rel=1e-12, abs=0.0
        )


def test_line_colours_are_each_lines_rgb():
    for space in WORKING_SPACES:
        expected = np.stack([line_rgb(line / 10.0, space) for line in (4278, 5577, 6300)])
        np.testing.assert_array_equal(line_colours(space), expected)
    np.testing.assert_array_equal(line_colours(), line_colours("Linear Rec.709"))


def test_wavelength_range_is_the_cmf_range_360_to_830_nm():
    assert line_rgb(360.0).min() >= 0 and line_rgb(830.0).min() >= 0
    for wl in (359.99, 830.01):
        with pytest.raises(ValueError, match=r"wavelength_nm = .* is invalid: it must be in \[360, 830\] nm"):
            line_rgb(wl)


def test_exposure_gain_short_and_fast_settings():
    # Values below 1 are ordinary: half a second, f/0.95, ISO 0.5 follow the same law.
    g = exposure_gain()
    assert exposure_gain(shutter_s=0.5) == pytest.approx(g / 16)
    assert exposure_gain(f_number=0.95) == pytest.approx(g * (2.8 / 0.95) ** 2)
    assert exposure_gain(iso=0.5) == pytest.approx(g / 6400)
    for name in ("iso", "f_number", "shutter_s"):
        with pytest.raises(ValueError, match=rf"^{name} = 0.0 is invalid: it must be a finite value > 0$"):
            exposure_gain(**{name: 0.0})
