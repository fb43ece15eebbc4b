# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of the shipped 70-500 km atmosphere tables (physics/data/atmosphere_*.csv) and their
registry, against NRLMSIS 2.1 and USSA 1976: :cite:`Emmert2022`, :cite:`NASA1976`. Needs neither bpy nor pymsis."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from physics.atmosphere import (
    ATMOSPHERES,
    DATA_DIR,
    USSA76,
    AtmosphereTable,
    atmosphere,
    atmosphere_at,
    load_table,
    mass_density,
)

REPO = Path(__file__).resolve().parents[2]
KM = 1000.0
CM3 = 1e6  # cm^-3 -> m^-3
LEVELS = ("low", "medium", "high")
NAMES = ("USSA 1976", "NRLMSIS 2.1 low", "NRLMSIS 2.1 medium", "NRLMSIS 2.1 high")

# NRLMSIS 2.1 (:cite:`Emmert2022`; pymsis 0.13.0), Tromsø 2003-01-15 00 UT:
# level -> rows (z km, T K, rho kg m^-3, N2, O2, O in cm^-3).
PHYSICS_MD_MSIS = {
    "low": [  # F10.7 = 70, Ap = 4
        (90, 201, 2.49e-6, 4.03e13, 1.08e13, 4.54e11),
        (100, 191, 4.95e-7, 7.97e12, 2.04e12, 3.76e11),
        (110, 225, 8.04e-8, 1.29e12, 2.89e11, 1.65e11),
        (120, 351, 1.64e-8, 2.61e11, 5.02e10, 5.73e10),
        (150, 579, 1.48e-9, 2.17e10, 2.94e9, 1.17e10),
        (200, 641, 1.48e-10, 1.57e9, 1.41e8, 2.51e9),
        (250, 647, 2.41e-11, 1.43e8, 8.99e6, 6.34e8),
        (300, 647, 5.17e-12, 1.36e7, 6.12e5, 1.65e8),
    ],
    "medium": [  # F10.7 = 150, Ap = 4
        (100, 193, 5.06e-7, 8.18e12, 2.05e12, 4.22e11),
        (150, 691, 1.64e-9, 2.42e10, 2.11e9, 1.51e10),
        (200, 841, 2.39e-10, 2.69e9, 1.41e8, 3.97e9),
        (300, 873, 1.72e-11, 7.46e7, 2.28e6, 5.04e8),
    ],
    "high": [  # F10.7 = 200, Ap = 30
        (100, 194, 5.11e-7, 8.30e12, 2.06e12, 3.60e11),
        (150, 816, 1.76e-9, 2.94e10, 2.25e9, 1.00e10),
        (200, 1086, 2.96e-10, 4.39e9, 2.00e8, 3.01e9),
        (300, 1191, 2.97e-11, 2.83e8, 8.44e6, 6.03e8),
    ],
}


def msis(level: str) -> AtmosphereTable:
    return atmosphere(f"NRLMSIS 2.1 {level}")


def test_shipped_files_load_and_are_small():
    assert list(ATMOSPHERES) == list(NAMES)
    for name in NAMES:
        table = atmosphere(name)
        assert table.name == name
        assert table.altitude_range_m == (70 * KM, 500 * KM)
        assert table.altitude_m.size == 431 and np.all(np.diff(table.altitude_m) == KM)
        assert table.rho_kg_m3 is not None
        for a in (table.n_n2, table.n_o2, table.n_o, table.temperature_k, table.rho_kg_m3):
            assert a.shape == table.altitude_m.shape and np.all(np.isfinite(a)) and np.all(a > 0)
            assert not a.flags.writeable
        assert ATMOSPHERES[name] is table  # cached: read once
    files = sorted(DATA_DIR.glob("atmosphere_*.csv"))
    assert len(files) == 4 and all(f.stat().st_size < 100_000 for f in files)


@pytest.mark.parametrize("level", LEVELS)
def test_nrlmsis_matches_physics_md_within_5_percent(level):
    rows = np.array(PHYSICS_MD_MSIS[level])
    z = rows[:, 0] * KM
    n_n2, n_o2, n_o, t = atmosphere_at(z, msis(level))
    np.testing.assert_allclose(t, rows[:, 1], rtol=0.05)
    np.testing.assert_allclose(mass_density(z, msis(level)), rows[:, 2], rtol=0.05)
    np.testing.assert_allclose(n_n2, rows[:, 3] * CM3, rtol=0.05)
    np.testing.assert_allclose(n_o2, rows[:, 4] * CM3, rtol=0.05)
    np.testing.assert_allclose(n_o, rows[:, 5] * CM3, rtol=0.05)
    # The table is the NRLMSIS run quoted above (3 significant digits), not merely close to it.
    np.testing.assert_allclose(n_n2, rows[:, 3] * CM3, rtol=0.006)


def test_ussa_table_equals_table_viii_at_its_nodes():
    # USSA 1976 Table VIII: :cite:`NASA1976` / the 8-node USSA76: O pinned exactly, N2 and O2 from the equations.
    u = atmosphere("USSA 1976")
    n_n2, n_o2, n_o, _ = atmosphere_at(USSA76.altitude_m, u)
    np.testing.assert_allclose(n_o, USSA76.n_o, rtol=1e-5)
    np.testing.assert_allclose(n_n2, USSA76.n_n2, rtol=2e-3)
    np.testing.assert_allclose(n_o2, USSA76.n_o2, rtol=2e-3)
    t = atmosphere_at(USSA76.temperature_altitude_m, u)[3]
    np.testing.assert_allclose(t, USSA76.temperature_k, rtol=1e-3)
    # USSA76 mass density at 100 km: 5.60e-7 kg m^-3 (test_atmosphere.py)
    assert mass_density(np.array([100 * KM]), u)[0] == pytest.approx(5.60e-7, rel=0.01)


def test_msis_and_ussa76_agree_within_a_factor_at_100_200_km():
    # USSA 1976 Table VIII: :cite:`NASA1976`: within ~1.5 for N2 and O at 100-200 km. That holds for the moderate
    # activity level (USSA76 is a moderate-activity reference); low and high activity depart
    # by up to ~2 (cold thermosphere: N2 1.86x lower at 200 km; storm: O 2x lower at 120-130 km).
    # Checked every 1 km against the shipped USSA table, and at the Table VIII nodes.
    factors = {"medium": 1.5, "low": 2.0, "high": 2.0}
    nodes = USSA76.altitude_m[(USSA76.altitude_m >= 100 * KM) & (USSA76.altitude_m <= 200 * KM)]
    for ref, z in ((atmosphere("USSA 1976"), np.arange(100, 201, 1.0) * KM), (USSA76, nodes)):
        u_n2, _, u_o, _ = atmosphere_at(z, ref)
        for level, factor in factors.items():
            n_n2, _, n_o, _ = atmosphere_at(z, msis(level))
            worst = np.exp(np.abs(np.log(np.concatenate([n_n2 / u_n2, n_o / u_o])))).max()
            assert worst < factor, (ref.name, level, worst)


def test_o_overtakes_n2_between_150_and_200_km():
    z = np.arange(70, 501, 0.5) * KM
    for table in (atmosphere("USSA 1976"), USSA76, msis("low"), msis("medium")):
        lo, hi = table.altitude_range_m
        zz = z[(z >= lo) & (z <= hi)]
        n_n2, _, n_o, _ = atmosphere_at(zz, table)
        above = n_o > n_n2
        cross = zz[np.argmax(above)]
        assert 150 * KM < cross < 200 * KM, (table.name, cross)
        assert np.all(above[zz >= cross]) and not np.any(above[zz < cross])
    # At high activity the hot thermosphere lifts N2: the crossover moves above 200 km.
    n_n2, _, n_o, _ = atmosphere_at(z, msis("high"))
    assert 200 * KM < z[np.argmax(n_o > n_n2)] < 250 * KM


def test_higher_activity_is_denser_and_hotter_at_300_km():
    z = np.array([300 * KM, 400 * KM, 500 * KM])
    rho = [mass_density(z, msis(level)) for level in LEVELS]
    assert np.all(rho[0] < rho[1]) and np.all(rho[1] < rho[2])
    for i in (0, 1, 2):  # N2, O2, O
        n = [atmosphere_at(z[:1], msis(level))[i][0] for level in LEVELS]
        assert n[0] < n[1] < n[2]
    t = [atmosphere_at(z[:1], msis(level))[3][0] for level in LEVELS]
    assert t[0] < t[1] < t[2]


@pytest.mark.parametrize("name", NAMES)
def test_log_linear_interpolation_exact_at_nodes(name):
    table = atmosphere(name)
    n_n2, n_o2, n_o, t = atmosphere_at(table.altitude_m, table)
    for got, want in ((n_n2, table.n_n2), (n_o2, table.n_o2), (n_o, table.n_o), (t, table.temperature_k)):
        np.testing.assert_allclose(got, want, rtol=1e-12)
    np.testing.assert_allclose(mass_density(table.altitude_m, table), table.rho_kg_m3, rtol=1e-12)
    # Half-way between nodes: the geometric mean of the densities, the mean temperature.
    mid = 0.5 * (table.altitude_m[:-1] + table.altitude_m[1:])
    n_n2, _, _, t = atmosphere_at(mid, table)
    np.testing.assert_allclose(n_n2, np.sqrt(table.n_n2[:-1] * table.n_n2[1:]), rtol=1e-12)
    np.testing.assert_allclose(t, 0.5 * (table.temperature_k[:-1] + table.temperature_k[1:]), rtol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_nan_outside_70_500_km(name):
    table = atmosphere(name)
    z = np.array([-1.0, 69.999e3, 500.001e3, 1e9, np.nan, np.inf, -np.inf])
    for arr in (*atmosphere_at(z, table), mass_density(z, table)):
        assert np.isnan(arr).all()
    edges = np.array([70e3, 500e3])
    for arr in (*atmosphere_at(edges, table), mass_density(edges, table)):
        assert np.all(np.isfinite(arr))
    out = atmosphere_at(np.full((2, 3, 1), 120e3), table)
    assert all(a.shape == (2, 3, 1) for a in out)
    assert mass_density(np.empty(0), table).shape == (0,)


def test_bad_name_raises_value_error_listing_names():
    with pytest.raises(ValueError) as err:
        atmosphere("MSIS-00")
    for name in NAMES:
        assert repr(name) in str(err.value)
    with pytest.raises(ValueError):
        atmosphere(None)  # type: ignore[arg-type]
    assert atmosphere("  ussa 1976 ") is atmosphere("USSA 1976")


def test_registry_accepts_a_custom_table_and_rejects_other_values():
    ATMOSPHERES["test custom"] = USSA76
    try:
        assert atmosphere("test custom") is USSA76 and "test custom" in ATMOSPHERES
    finally:
        del ATMOSPHERES["test custom"]
    assert list(ATMOSPHERES) == list(NAMES)
    with pytest.raises(TypeError):
        ATMOSPHERES["bad"] = {"n_n2": 1.0}  # type: ignore[assignment]
    with pytest.raises(KeyError):
        ATMOSPHERES["nope"]


def _write(path: Path, body: str) -> Path:
    path.write_text("# name: test table\n" + body, encoding="utf-8")
    return path


def test_load_table_reads_names_units_and_column_order(tmp_path):
    p = _write(
        tmp_path / "t.csv",
        "n_O_per_cm3,altitude_km,T_K,n_N2_per_cm3,n_O2_per_cm3\n1e10,100,200,1e12,1e11\n2e9,110,250,1e11,1e10\n",
    )
    t = load_table(p)
    assert t.name == "test table" and t.rho_kg_m3 is None
    np.testing.assert_array_equal(t.altitude_m, [100e3, 110e3])
    np.testing.assert_array_equal(t.n_n2, [1e18, 1e17])
    np.testing.assert_array_equal(t.n_o, [1e16, 2e15])
    np.testing.assert_array_equal(t.temperature_k, [200, 250])
    # no rho column: mass density is the N2 + O2 + O sum
    assert mass_density(np.array([100e3]), t)[0] == pytest.approx(
        (1e18 * 28.0134 + 1e17 * 31.9988 + 1e16 * 15.9994) * 1.66053906660e-27
    )


@pytest.mark.parametrize(
    "body, message",
    [
        ("altitude_km,T_K,n_N2_per_cm3,n_O2_per_cm3\n100,200,1,1\n110,200,1,1\n", "columns"),
        ("altitude_km,T_K,n_N2_per_cm3,n_O2_per_cm3,n_O_per_cm3\n110,200,1,1,1\n100,200,1,1,1\n", "increasing"),
        ("altitude_km,T_K,n_N2_per_cm3,n_O2_per_cm3,n_O_per_cm3\n100,200,1,1,1\n110,200,1,-1,1\n", "positive"),
        ("altitude_km,T_K,n_N2_per_cm3,n_O2_per_cm3,n_O_per_cm3\n100,200,1,1,1\n110,200,1,nan,1\n", "finite"),
        ("altitude_km,T_K,n_N2_per_cm3,n_O2_per_cm3,n_O_per_cm3\n100,200,1,1,x\n110,200,1,1,1\n", "row"),
        ("altitude_km,T_K,n_N2_per_cm3,n_O2_per_cm3,n_O_per_cm3\n100,200,1,1,1\n", "two rows"),
    ],
)
def test_load_table_rejects_bad_files_naming_them(tmp_path, body, message):
    p = _write(tmp_path / "bad.csv", body)
    with pytest.raises(ValueError, match=message) as err:
        load_table(p)
    assert "bad.csv" in str(err.value)


def test_import_reads_no_table_and_loading_needs_no_pymsis():
    code = (
        "import sys, physics.atmosphere as a; assert not a.ATMOSPHERES._tables; "
        "[a.atmosphere(n) for n in a.ATMOSPHERES]; "
        "print(sorted({'pymsis', 'ussa1976', 'xarray', 'pandas', 'bpy'} & set(sys.modules)))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
