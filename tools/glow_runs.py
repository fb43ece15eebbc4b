# SPDX-License-Identifier: GPL-3.0-or-later
"""Run the real GLOW model (``glowpython``) for the validation cases of ``tools/data/glowpython_runs.csv`` (dev-only).

Usage (GLOW is never a dependency of the extension or of the tests; this only regenerates
the data file the tests read)::

    apt-get install gfortran
    python3 -m venv /tmp/glowenv
    /tmp/glowenv/bin/pip install "numpy<2" pandas==2.2.3 glowpython==4.0.4
    /tmp/glowenv/bin/python tools/glow_runs.py > tools/data/glowpython_runs.csv

Inputs as the runs of tools/data/glow_reference.csv: Tromsø (69.6N, 19.0E), 2016 day 355 00 UT, energy flux
1 erg cm⁻² s⁻¹, 250 energy bins, F10.7 = F10.7a = F10.7p given explicitly (so GLOW never
downloads indices). Besides F10.7 = 70 and 150 at Ap = 4 (the reference runs' two activities, which
measure how far this build of GLOW is from the one those runs used) it runs F10.7 = 200 at
Ap = 30, the inputs of our NRLMSIS 2.1 high table, which no fit sees. Columns are the
trapezoid of GLOW's volume emission rate over its altitude grid (NaN levels as 0), peaks the
altitude of the largest rate.
"""

from __future__ import annotations

import sys
from datetime import datetime

import numpy as np

RUNS = [("maxwellian", f107, ap, (0.5, 1.0, 2.0, 3.0, 5.0, 10.0)) for f107, ap in ((70, 4), (150, 4), (200, 30))]
RUNS += [("mono", f107, ap, (1.0, 2.0, 5.0, 10.0, 20.0)) for f107, ap in ((70, 4), (200, 30))]
TIME = datetime(2016, 12, 20, 0, 0)  # 2016 day 355
SITE = (69.6, 19.0)
LINES = ("4278", "5577", "6300")


def main() -> int:
    import glowpython as glow

    print("# GLOW (glowpython 4.0.4, Python bindings of NCAR GLOW) run by tools/glow_runs.py [derived]:")
    print("# Tromso 69.6N 19.0E, 2016 day 355 00 UT, Q = 1 erg cm-2 s-1, F10.7 = F10.7a = F10.7p.")
    print("# i_* = column brightness in R, z_* = altitude of peak volume emission in km.")
    print("spectrum,energy_kev,f107,ap," + ",".join(f"i_{l}" for l in LINES) + "," + ",".join(f"z_{l}" for l in LINES))
    for spectrum, f107, ap, energies in RUNS:
        indices = {"f107a": f107, "f107": f107, "f107p": f107, "Ap": ap}
        for energy in energies:
            if spectrum == "maxwellian":
                ds = glow.maxwellian(TIME, *SITE, 250, Q=1.0, Echar=1e3 * energy, geomag_params=indices)
            else:
                ds = glow.monoenergetic(TIME, *SITE, 250, fmono=1.0, emono=1e3 * energy, geomag_params=indices)
            z = np.asarray(ds["alt_km"].values, dtype=float)
            columns, peaks = [], []
            for line in LINES:
                ver = np.nan_to_num(np.asarray(ds["ver"].sel(wavelength=line).values, dtype=float))
                columns.append(float(np.sum(0.5 * (ver[1:] + ver[:-1]) * np.diff(z) * 1e5)) / 1e6)
                peaks.append(float(z[np.argmax(ver)]))
            print(
                f"{spectrum},{energy:g},{f107},{ap},"
                + ",".join(f"{c:.1f}" for c in columns)
                + ","
                + ",".join(f"{p:.1f}" for p in peaks),
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
