# SPDX-License-Identifier: GPL-3.0-or-later
"""Generate the shipped neutral-atmosphere tables ``physics/data/atmosphere_*.csv``.

Dev-only: this script needs pymsis (NRLMSIS 2.1, compiled Fortran, non-commercial licence) and
ussa1976 (U.S. Standard Atmosphere 1976 equations, needs xarray and scipy). Neither is a
dependency of the extension, which only reads the CSV files (:func:`physics.atmosphere.load_table`).
Install them into a scratch virtual environment outside the repository and run from the
repository root::

    python3.11 -m venv /tmp/msisvenv
    /tmp/msisvenv/bin/pip install pymsis==0.13.0 ussa1976==0.3.4 numpy
    /tmp/msisvenv/bin/python tools/make_atmosphere_tables.py          # (re)write the files
    /tmp/msisvenv/bin/python tools/make_atmosphere_tables.py --check  # byte-compare, exit 1 on change

Tables written (70-500 km every 1 km; densities in cm⁻³, temperature in K, mass density in
kg m⁻³):

-   ``atmosphere_nrlmsis21_{low,medium,high}.csv`` : NRLMSIS 2.1 at the fixed auroral site and
    time (:cite:`Emmert2022`; Tromsø 69.6° N 19.0° E, 2003-01-15 00 UT),
    for three solar/geomagnetic activity levels (:data:`ACTIVITY`). F10.7, F10.7a and Ap are
    all passed explicitly, so pymsis never tries to download a space-weather file (pymsis downloads one if any of them is ``None``).
-   ``atmosphere_ussa1976.csv`` : U.S. Standard Atmosphere 1976 from the ussa1976 package's
    implementation of the standard's equations, with atomic oxygen pinned to Table VIII (see
    :func:`ussa1976_columns`).

References
----------
-   Emmert, J. T., Jones, M., Siskind, D. E., Drob, D. P., Picone, J. M., Stevens, M. H., et al.
    (2022). NRLMSIS 2.1: An empirical model of nitric oxide incorporated into MSIS. J. Geophys.
    Res. Space Physics, 127, e2022JA030896. doi:10.1029/2022JA030896
-   Lucas, G. (2022). pymsis [Computer software]. doi:10.5281/zenodo.5348502
-   NOAA, NASA, USAF (1976). U.S. Standard Atmosphere, 1976. NASA-TM-X-74335. Table VIII
    (pp. 210-215) as transcribed in ``rayference/ussa1976:tests/test_core.py`` (commit 1a045a9).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "physics" / "data"

ALTITUDE_KM = np.arange(70.0, 501.0, 1.0)
"""Table altitudes in km: 70-500 km every 1 km (431 rows, about 30 kB a file). The floor is
70 km so that the hardest beams the light model is tested with (100 keV, Fang 2010
ionization peak at 82.5-83 km, peak altitudes of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`)) deposit their energy inside the table
(∫q·Δε dz / Q = 1.006-1.007); with the earlier 80 km floor 10 % of a 100 keV beam fell below
it (0.897 on NRLMSIS). The 80-500 km rows did not change."""

SITE_LAT_DEG, SITE_LON_DEG = 69.6, 19.0
"""Tromsø, geodetic latitude and longitude in degrees (the tables' reference site)."""

SITE_DATE = "2003-01-15T00:00"
"""UT date and time of the NRLMSIS runs: winter polar night at the site."""

ACTIVITY: dict[str, tuple[float, float, float]] = {
    "low": (70.0, 70.0, 4.0),
    "medium": (150.0, 150.0, 4.0),
    "high": (200.0, 200.0, 30.0),
}
"""Activity level -> (F10.7 of the previous day, 81-day mean F10.7a, both in sfu =
10⁻²² W m⁻² Hz⁻¹; daily Ap). The three cases: solar minimum and quiet,
moderate solar and quiet, solar maximum and active (Ap = 30 ~ Kp 4+). All seven ap entries
(daily Ap and the six 3-hourly ap values) are set to Ap; with pymsis' default options only the
daily Ap is used."""

M_O_KG = 15.9994 * 1.660_539_066_60e-27
"""Mass of an O atom in kg (CODATA 2018 atomic mass constant)."""

# U.S. Standard Atmosphere 1976, Table VIII (pp. 210-215): atomic oxygen in cm⁻³ at the
# altitudes (km) transcribed in rayference/ussa1976:tests/test_core.py (commit 1a045a9). The
# 86 km value is the standard's boundary condition (ussa1976.core.O_7 = 8.6e16 m⁻³).
# :cite:`NASA1976` Table VIII lists the 90-400 km rows.
USSA_TABLE_VIII_O_KM = np.array([86.0, 90.0, 95.0, 100.0, 110.0, 120.0, 150.0, 200.0, 300.0, 400.0, 500.0])
USSA_TABLE_VIII_O_CM3 = np.array(
    [8.6e10, 2.443e11, 4.365e11, 4.298e11, 2.303e11, 9.275e10, 1.780e10, 4.050e9, 5.443e8, 9.584e7, 1.836e7]
)

COLUMNS = ("altitude_km", "T_K", "n_N2_per_cm3", "n_O2_per_cm3", "n_O_per_cm3", "rho_kg_m3")
_FORMATS = ("{:.0f}", "{:.2f}", "{:.5e}", "{:.5e}", "{:.5e}", "{:.5e}")

COMMAND = "/tmp/msisvenv/bin/python tools/make_atmosphere_tables.py"


def nrlmsis21_columns(activity: str) -> dict[str, np.ndarray]:
    """NRLMSIS 2.1 temperature, N₂, O₂, O (cm⁻³) and total mass density (kg m⁻³) on
    :data:`ALTITUDE_KM` at the site for one :data:`ACTIVITY` level."""
    import pymsis

    f107, f107a, ap = ACTIVITY[activity]
    out = pymsis.calculate(
        np.datetime64(SITE_DATE),
        SITE_LON_DEG,
        SITE_LAT_DEG,
        ALTITUDE_KM,
        f107s=[f107],
        f107as=[f107a],
        aps=[[ap] * 7],
        version=2.1,
    ).reshape(ALTITUDE_KM.size, -1)
    v = pymsis.Variable
    return {
        "altitude_km": ALTITUDE_KM,
        "T_K": out[:, v.TEMPERATURE],
        "n_N2_per_cm3": out[:, v.N2] * 1e-6,
        "n_O2_per_cm3": out[:, v.O2] * 1e-6,
        "n_O_per_cm3": out[:, v.O] * 1e-6,
        "rho_kg_m3": out[:, v.MASS_DENSITY],
    }


def ussa1976_columns() -> dict[str, np.ndarray]:
    """U.S. Standard Atmosphere 1976 on :data:`ALTITUDE_KM`.

    Temperature, N₂, O₂ and the mass density come from ``ussa1976.core.compute`` (the
    standard's equations; at the Table VIII altitudes its N₂ and O₂ are within 0.2 % of the
    table and its temperature within 0.1 % of Table I). Its atomic oxygen is 2-7 % above
    Table VIII from 90 km up (the package's own tests accept O at 10 % with a "TODO:
    investigate"), and zero at 86 km. So O is the package's profile times a correction factor,
    interpolated linearly in altitude in log space between the Table VIII nodes
    (:data:`USSA_TABLE_VIII_O_KM`), which makes O equal Table VIII at every node and keeps the
    package's shape between them (the ~96 km O peak). The standard defines no O below 86 km;
    there O is extrapolated exponentially downward with the 86-90 km Table VIII e-folding
    length (3.83 km). The mass density is the package's, with the O correction applied.
    """
    from ussa1976 import core

    z_m = ALTITUDE_KM * 1e3
    ds = core.compute(z=z_m, variables=["t", "n", "rho"])
    t = ds["t"].values
    n = ds["n"]
    n_n2 = n.sel(s="N2").values * 1e-6
    n_o2 = n.sel(s="O2").values * 1e-6
    o_pkg = n.sel(s="O").values * 1e-6
    rho = ds["rho"].values

    above = ALTITUDE_KM > USSA_TABLE_VIII_O_KM[0]
    o_pkg_nodes = core.compute(z=USSA_TABLE_VIII_O_KM[1:] * 1e3, variables=["n"])["n"].sel(s="O").values * 1e-6
    ln_ratio = np.log(USSA_TABLE_VIII_O_CM3 / np.concatenate(([USSA_TABLE_VIII_O_CM3[0]], o_pkg_nodes)))
    o = np.empty_like(o_pkg)
    o[above] = o_pkg[above] * np.exp(np.interp(ALTITUDE_KM[above], USSA_TABLE_VIII_O_KM, ln_ratio))
    h_o_km = (USSA_TABLE_VIII_O_KM[1] - USSA_TABLE_VIII_O_KM[0]) / np.log(
        USSA_TABLE_VIII_O_CM3[1] / USSA_TABLE_VIII_O_CM3[0]
    )
    o[~above] = USSA_TABLE_VIII_O_CM3[0] * np.exp((ALTITUDE_KM[~above] - USSA_TABLE_VIII_O_KM[0]) / h_o_km)
    rho = rho + (o - o_pkg) * 1e6 * M_O_KG
    return {
        "altitude_km": ALTITUDE_KM,
        "T_K": t,
        "n_N2_per_cm3": n_n2,
        "n_O2_per_cm3": n_o2,
        "n_O_per_cm3": o,
        "rho_kg_m3": rho,
    }


def _columns_header() -> list[str]:
    return [
        "altitude: 70-500 km every 1 km, above the local surface",
        "columns: altitude_km [km]; T_K neutral kinetic temperature [K];",
        "  n_N2_per_cm3, n_O2_per_cm3, n_O_per_cm3 number densities [cm^-3];",
        "  rho_kg_m3 total mass density of all species [kg m^-3]",
        "interpolate: ln(n) and ln(rho) linearly in altitude, T linearly (physics.atmosphere.atmosphere_at)",
    ]


def nrlmsis21_header(activity: str) -> list[str]:
    import pymsis

    f107, f107a, ap = ACTIVITY[activity]
    return [
        f"name: NRLMSIS 2.1 {activity}",
        "source: NRLMSIS 2.1 (Emmert et al. 2022, JGR Space Physics 127, e2022JA030896,",
        "  doi:10.1029/2022JA030896), run through pymsis "
        f"{pymsis.__version__} (doi:10.5281/zenodo.5348502), version=2.1, default options",
        f"site: Tromso {SITE_LAT_DEG} N {SITE_LON_DEG} E (geodetic), {SITE_DATE} UT (winter night, the tables' reference site)",
        f"inputs: F10.7 = {f107:g} sfu, F10.7a (81-day mean) = {f107a:g} sfu, Ap = {ap:g}"
        " (all seven ap entries); passed explicitly, no space-weather download",
        *_columns_header(),
        "licence: NRLMSIS model output. The NRLMSIS 2.x code is not for commercial use without contacting",
        "  NRL; pymsis is a dev-only tool here and is not shipped (physics/data/README.md)",
        f"generator: {COMMAND}",
    ]


def ussa1976_header() -> list[str]:
    import ussa1976

    return [
        "name: USSA 1976",
        "source: U.S. Standard Atmosphere, 1976 (NOAA, NASA, USAF; NASA-TM-X-74335). T, N2, O2, rho from",
        f"  the standard's equations as implemented by ussa1976 {ussa1976.__version__} (rayference);",
        "  O = ussa1976's O profile rescaled to equal Table VIII (pp. 210-215) at 86, 90, 95, 100, 110,",
        "  120, 150, 200, 300, 400, 500 km (the package's O runs 2-7 % high), log-linear factor between;",
        "  rho corrected for the O change. Below 86 km the standard gives no O: EXTRAPOLATED there as",
        "  8.6e10 cm^-3 * exp((z - 86 km) / 3.83 km), the 86-90 km Table VIII e-folding length",
        "inputs: none (a fixed mid-latitude, moderate-activity reference atmosphere)",
        *_columns_header(),
        "licence: U.S. Government work, public domain",
        f"generator: {COMMAND}",
    ]


def render_csv(header: list[str], columns: dict[str, np.ndarray]) -> str:
    """The CSV text: ``#`` comment lines, one column-name line, then one row per altitude."""
    arrays = [np.asarray(columns[c], dtype=np.float64) for c in COLUMNS]
    for name, a in zip(COLUMNS, arrays):
        if a.shape != ALTITUDE_KM.shape or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ValueError(f"column {name} is not finite and positive on every altitude")
    lines = ["# Aurora Borealis neutral atmosphere table, read by physics.atmosphere.load_table"]
    lines += ["# " + h for h in header]
    lines.append(",".join(COLUMNS))
    for row in zip(*arrays):
        lines.append(",".join(f.format(x) for f, x in zip(_FORMATS, row)))
    return "\n".join(lines) + "\n"


def tables() -> dict[str, str]:
    """File name -> CSV text of every shipped table."""
    out = {f"atmosphere_nrlmsis21_{a}.csv": render_csv(nrlmsis21_header(a), nrlmsis21_columns(a)) for a in ACTIVITY}
    out["atmosphere_ussa1976.csv"] = render_csv(ussa1976_header(), ussa1976_columns())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA, help="output folder (default physics/data)")
    parser.add_argument(
        "--check", action="store_true", help="compare with the files in --out instead of writing; exit 1 if any differs"
    )
    args = parser.parse_args(argv)
    changed = []
    for name, text in tables().items():
        path = args.out / name
        if args.check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                changed.append(name)
        else:
            tmp = path.with_suffix(".csv.tmp")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(path)
            print(f"wrote {path.relative_to(REPO) if path.is_relative_to(REPO) else path} ({len(text)} bytes)")
    if changed:
        print("differ from the generator: " + ", ".join(changed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
