# SPDX-License-Identifier: GPL-3.0-or-later
"""Bad input always gets a clear answer: preset files of any shape, numbers that overflow, work that
would take days, physics that cannot happen; each one line naming the file or the key and what is valid."""

from __future__ import annotations

import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from physics import budget
from physics.params import MAX_PRESET_BYTES, load_preset, with_overrides

REPO = Path(__file__).resolve().parents[2]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "physics", *args], capture_output=True, text=True, cwd=REPO, timeout=120
    )


@pytest.mark.parametrize(
    "shape, words",
    [
        ("nested", ["nested too deeply"]),
        ("huge", ["larger than", "MiB"]),
        ("binary", ["not UTF-8 text"]),
        ("nul", ["not UTF-8 text"]),
        ("folder", ["not a regular file"]),
    ],
)
def test_preset_files_of_any_shape_get_one_line_naming_the_file(tmp_path, shape, words):
    path = tmp_path / f"{shape}.toml"
    if shape == "nested":
        path.write_text("seed = " + "[" * 100_000 + "]" * 100_000 + "\n")
    elif shape == "huge":
        path.write_text("# padding\n" * (MAX_PRESET_BYTES // 10 + 10))
    elif shape == "binary":
        path.write_bytes(bytes(range(256)) * 4)
    elif shape == "nul":
        path.write_bytes(b"seed = 1\n\x00\x00\n")
    else:
        path.mkdir()
    tracemalloc.start()
    with pytest.raises(ValueError) as error:
        load_preset(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    message = str(error.value)
    assert str(path) in message and all(w in message for w in words), message
    assert peak < 64 * MAX_PRESET_BYTES  # a bounded read, whatever the file holds


def test_a_device_file_is_refused_without_reading_it():
    with pytest.raises(ValueError, match="/dev/zero.*not a regular file"):
        load_preset("/dev/zero")  # reading it would never end


def test_nested_values_in_a_preset_name_the_key(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("[[sheets]]\nthickness_km = " + "[" * 50 + "1" + "]" * 50 + "\n")
    with pytest.raises(ValueError, match=r"sheets\[0\]\.thickness_km.*not a number"):
        load_preset(path)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--flux-erg", "1e308"], ["--flux-erg", "valid range [0, 1000]"]),
        (["--flux-erg", "1e30"], ["--flux-erg", "valid range"]),
        (["--target-kr", "1e300"], ["--target-kr", "valid range [0, 10000]"]),
        (["--energy-kev", "1e300", "--flux-erg", "1"], ["energy", "1000"]),
    ],
)
def test_profile_refuses_what_would_overflow_never_prints_inf(args, words):
    base = ["profile", "--spectrum", "maxwellian"]
    if "--energy-kev" not in args:
        base += ["--energy-kev", "5"]
    result = _cli(*base, *args)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stdout[-500:] + result.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert "inf" not in result.stdout and "nan" not in result.stdout


def test_huge_jobs_are_refused_with_an_estimate_of_the_work():
    params = with_overrides(load_preset("folded_curtain"), {"beams.per_point": 1_000_000})
    with pytest.raises(ValueError) as error:
        budget.check(params)
    message = str(error.value)
    assert "days" in message and "beams.per_point = 1000000" in message and "limit" in message, message
    # the estimate is close to the bake's own count (drapery: 91 200 estimated, 93 073 baked)
    from physics.bake import bake_grids

    _, info = bake_grids(load_preset("drapery"), spread=False)
    assert budget.estimate(load_preset("drapery")).points == pytest.approx(info["points"], rel=0.05)


def test_huge_jobs_exit_2_from_the_command_line_before_any_work(tmp_path):
    result = _cli("simulate", "folded_curtain", "--out", str(tmp_path), "--set", "beams.per_point=1000000")
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "emission points" in lines[0], result.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("inclination", [0.0, 5.0, -9.0])
def test_a_field_too_flat_for_beams_to_descend_is_an_error_that_says_why(inclination):
    params = with_overrides(load_preset("homogeneous_arc"), {"field.inclination_deg": inclination})
    with pytest.raises(ValueError) as error:
        budget.check(params)
    message = str(error.value)
    assert f"field.inclination_deg = {inclination:g}" in message and "cannot descend" in message, message
    assert "|inclination| >= 10.0 deg" in message  # the arc's 200 -> 100 km display: acos(6471/6571)


def test_a_site_whose_field_is_too_flat_names_the_site():
    params = with_overrides(
        load_preset("homogeneous_arc"),
        {"field.latitude_deg": -12.05, "field.longitude_deg": -75.3, "field.year": 2025.0},
    )  # Huancayo: dip equator
    with pytest.raises(ValueError, match="field.latitude_deg = -12.05.*cannot descend"):
        budget.check(params)


def test_steep_fields_and_every_preset_pass():
    from physics.params import available_presets

    for name in available_presets():
        budget.check(load_preset(name))
    budget.check(with_overrides(load_preset("homogeneous_arc"), {"field.inclination_deg": -13.0}))


def test_drift_errors_name_the_drift_and_shutter_not_a_moved_point():
    params = with_overrides(
        load_preset("homogeneous_arc"),
        {"sheet.drift_kms": [50.0, 0.0], "grid.shutter_s": 3600.0, "grid.time_samples": 2},
    )
    with pytest.raises(ValueError) as error:
        budget.check(params)
        from physics import bake  # noqa: F401  (only reached if check let it through)
    message = str(error.value)
    assert "drift_kms" in message and "grid.shutter_s = 3600" in message, message


def test_turning_a_preset_for_the_camera_names_the_preset_keys_not_a_turned_point():
    from physics.placement import facing

    params = with_overrides(load_preset("homogeneous_arc"), {"sheet.points_km": [[4000, 4000], [4500, 4000]]})
    with pytest.raises(ValueError) as error:
        facing(params, 45.0)  # (4000, 4000) turns to (5657, 0): out of the +-5000 km square
    message = str(error.value)
    assert "sheet.points_km" in message and "turned 45 deg" in message and "[-5000, 5000]" in message, message
    assert "5656" not in message and "5657" not in message
