# SPDX-License-Identifier: GPL-3.0-or-later
"""GLOW reference runs: the one reader of ``tools/data/glow_reference.csv`` (dev-only).

The calibration (``tools/fit_emission.py``), ``bench/light.py`` and the tests read the GLOW
columns, ratios and peak altitudes of GLOW runs: :cite:`Solomon1988`, tools/data/glow_reference.csv through
:func:`load`, so the numbers are typed once. Not shipped with the extension (``/tools/`` is
excluded by the manifest); physics/ never imports it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

DATA: Path = Path(__file__).resolve().parent / "data" / "glow_reference.csv"

TABLE_FOR_F107: dict[int, str] = {70: "NRLMSIS 2.1 low", 150: "NRLMSIS 2.1 medium", 200: "NRLMSIS 2.1 high"}
"""Our atmosphere table with GLOW's inputs (F10.7 = 70 / 150 at Ap = 4, 200 at Ap = 30;
:cite:`Emmert2022`)."""


@dataclass(frozen=True)
class GlowCase:
    """One GLOW run at 1 erg cm⁻² s⁻¹; NaN where the runs give no number.

    ``column_r`` and ``peak_km`` are per line (427.8, 557.7, 630.0 nm) in R and km;
    ``ratios`` are the published (two-digit) I(557.7)/I(427.8) and I(630.0)/I(427.8).
    """

    spectrum: str
    energy_kev: float
    f107: int
    column_r: tuple[float, float, float]
    peak_km: tuple[float, float, float]
    ratios: tuple[float, float]

    @property
    def table(self) -> str:
        """Name of our atmosphere table with this run's solar activity."""
        return TABLE_FOR_F107[self.f107]

    def spectrum_model(self):
        """The run's spectrum as a :mod:`physics.spectra` object."""
        from physics.spectra import Maxwellian, Monoenergetic

        return (Maxwellian if self.spectrum == "maxwellian" else Monoenergetic)(self.energy_kev)


def _number(text: str) -> float:
    return float(text) if text.strip() else math.nan


def load(path: Path = DATA) -> list[GlowCase]:
    """Every run in the file, in file order."""
    with open(path, newline="", encoding="utf-8") as handle:
        rows = csv.DictReader(line for line in handle if not line.startswith("#"))
        return [
            GlowCase(
                spectrum=row["spectrum"],
                energy_kev=float(row["energy_kev"]),
                f107=int(row["f107"]),
                column_r=tuple(_number(row[f"i_{line}"]) for line in ("4278", "5577", "6300")),
                peak_km=tuple(_number(row[f"z_{line}"]) for line in ("4278", "5577", "6300")),
                ratios=(_number(row["r_5577_4278"]), _number(row["r_6300_4278"])),
            )
            for row in rows
        ]


def cases(spectrum: str | None = None, f107: int | None = None) -> list[GlowCase]:
    """The runs of one spectrum kind (``"maxwellian"``, ``"mono"``) and/or one F10.7."""
    return [c for c in load() if (spectrum in (None, c.spectrum)) and (f107 in (None, c.f107))]


MONO_PEAKS: Path = Path(__file__).resolve().parent / "data" / "mono_peak_ionization.csv"

PEAK_BAND_MARGIN_KM: float = 3.0
"""Margin of the peak-altitude band: the peaks of Fang 2010 and GLOW (:cite:`Fang2010`, :cite:`Solomon1988`)
scatter by about ±3 km across models and solar activity."""


def mono_peak_band_km(energy_kev: float, path: Path = MONO_PEAKS) -> tuple[float, float]:
    """The band for a monoenergetic beam's peak altitude, km: the range of the
    ionization peaks of Fang 2010 and GLOW across solar activity, and of GLOW's own 557.7 nm
    peaks, widened by :data:`PEAK_BAND_MARGIN_KM`."""
    with open(path, newline="", encoding="utf-8") as handle:
        rows = csv.DictReader(line for line in handle if not line.startswith("#"))
        z = [float(r["z_km"]) for r in rows if float(r["energy_kev"]) == energy_kev]
    z += [c.peak_km[1] for c in cases("mono") if c.energy_kev == energy_kev]
    if not z:
        raise ValueError(f"no monoenergetic peak altitude at {energy_kev} keV in {path.name}")
    return min(z) - PEAK_BAND_MARGIN_KM, max(z) + PEAK_BAND_MARGIN_KM


GLOWPYTHON: Path = Path(__file__).resolve().parent / "data" / "glowpython_runs.csv"
"""GLOW runs made here by ``tools/glow_runs.py`` (glowpython 4.0.4): the two activities of tools/data/glow_reference.csv
again, and F10.7 = 200 at Ap = 30 (the inputs of NRLMSIS 2.1 high), which no fit sees."""

AP_FOR_F107: dict[int, int] = {70: 4, 150: 4, 200: 30}
"""The Ap index that goes with each F10.7 in our tables and in the GLOW runs."""


def glowpython_cases(spectrum: str | None = None, f107: int | None = None, path: Path = GLOWPYTHON) -> list[GlowCase]:
    """The glowpython runs as :class:`GlowCase` (no published ratios: NaN), optionally one kind and F10.7."""
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    out = []
    for row in rows:
        case = GlowCase(
            spectrum=row["spectrum"],
            energy_kev=float(row["energy_kev"]),
            f107=int(row["f107"]),
            column_r=tuple(float(row[f"i_{line}"]) for line in ("4278", "5577", "6300")),
            peak_km=tuple(float(row[f"z_{line}"]) for line in ("4278", "5577", "6300")),
            ratios=(math.nan, math.nan),
        )
        if int(row["ap"]) != AP_FOR_F107[case.f107]:
            raise ValueError(f"{path.name}: a run at F10.7 = {case.f107} must use Ap = {AP_FOR_F107[case.f107]}")
        if spectrum in (None, case.spectrum) and f107 in (None, case.f107):
            out.append(case)
    return out
