# SPDX-License-Identifier: GPL-3.0-or-later
"""Command line: ``python -m physics simulate ...`` and ``python -m physics profile ...``.

``simulate PRESET [--set key=value ...] --out DIR`` bakes a preset (a name from
``presets/`` or a path to a ``.toml`` file) to ``DIR/<preset>.vdb`` through
:func:`physics.bake.bake` and writes ``DIR/stats.json`` (beams, points, seconds per
stage, peak memory).

``profile --spectrum maxwellian|mono --energy-kev E (--flux-erg F | --target-kr K | --ibc C)
[--activity low|medium|high] [--atmosphere msis|ussa76] [--csv]`` prints, per altitude, the
ion-pair production q and the three lines' volume emission rates, then each line's column
brightness in R and peak altitude (:func:`physics.brightness.line_profiles`).

``sequence PRESET --frames A-B --out DIR [--real-time --fps F | --interval S] [--exposure S]
[--workers N]`` bakes one file per frame, ``DIR/aurora_<frame>.vdb`` (:mod:`physics.timeline`):
frames already baked with the same parameters are kept, so a bake resumes and separate ranges
(a farm's split) fill one folder with the files one process would write.

Invalid input exits with status 2 and one line naming the parameter, its value and
its valid range; a write that fails (disk full, a file size limit) exits with status 1 and one
line naming the file, and the previous file is kept. A bake whose estimated work is over
:data:`physics.budget.MAX_EMISSION_POINTS`, or whose field is too flat for beams to descend, is
refused before any work (status 2, with the estimate); one estimated over 30 s prints its
progress on stderr every 10 %. Subcommands live in :data:`COMMANDS`, so more can be added.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from .params import PARAMETER_RANGES, PATH_KINDS, available_presets, load_preset, with_overrides

__all__ = ["main", "build_parser", "parameter_help", "COMMANDS"]

EXIT_INVALID: int = 2
"""Exit status for invalid input (as argparse uses for bad arguments)."""

EXIT_FAILED: int = 1
"""Exit status when valid input could not be carried out (a write failed: disk full, a size limit);
the previous output file is kept."""


def parameter_help() -> str:
    """Every parameter key with its range, unit and description (from the range table)."""
    lines = ["parameter keys (--set KEY=VALUE; sheet.* applies to every sheet, sheets.N.* to one):"]
    for key, r in PARAMETER_RANGES.items():
        unit = f" {r.unit}" if r.unit else ""
        lines.append(f"  {key:32s} [{r.min:g}, {r.max:g}]{unit}")
        lines.extend(textwrap.wrap(r.description, 70, initial_indent=" " * 36, subsequent_indent=" " * 36))
    lines.append(f"  {'sheet.path':32s} one of {', '.join(PATH_KINDS)}")
    lines.append("")
    lines.append(f"bundled presets: {', '.join(available_presets())}")
    return "\n".join(lines)


def _parse_sets(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set {item!r}: expected KEY=VALUE, e.g. sheet.thickness_km=2")
        out[key.strip()] = value.strip()
    return out


def _output_folder(text: str) -> Path:
    """``--out``: a folder that is or can be made, and written; else ``ValueError`` saying why."""
    if not text.strip():
        raise ValueError("--out is empty; give an output folder, e.g. --out out/bake")
    out = Path(text).expanduser()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {text}: is a file; give a folder (the bake is written as FOLDER/<preset>.vdb)")
    ancestor = out.absolute()
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"--out {text}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"--out {text}: the folder {ancestor} cannot be written")
    return out


def _simulate(args: argparse.Namespace) -> int:
    out = _output_folder(args.out)
    params = with_overrides(load_preset(args.preset), _parse_sets(args.set or []))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"--out {args.out}: cannot make the folder ({exc.strerror})") from None
    from .bake import bake  # imported only when baking (pulls in the light chain)
    from .budget import check

    work = check(params)  # refuses days of work or beams that cannot descend, before any work
    progress = None
    if not args.quiet and work.seconds > 30.0:  # a long bake says how far it is, every 10 %
        last = [-10]

        def progress(fraction: float, message: str) -> None:
            if int(100 * fraction) - last[0] >= 10:
                last[0] = int(100 * fraction)
                print(f"{last[0]:3d}% {message}", file=sys.stderr, flush=True)

        print(f"~{work.points:.3g} emission points, about {work.seconds / 60:.0f} min", file=sys.stderr, flush=True)
    stem = Path(args.preset).stem
    stats = bake(params, out / f"{stem}.vdb", progress=progress)
    text = json.dumps(stats, indent=2, sort_keys=True, default=str)
    tmp = out / "stats.json.tmp"
    try:
        tmp.write_text(text + "\n")
        tmp.replace(out / "stats.json")
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
    if not args.quiet:
        sec = stats.get("seconds", {})
        print(
            f"{stats['path']}: {stats['beams']} beams, {stats['points']} points, "
            f"{sec.get('total', float('nan')):.2f} s, peak {stats.get('peak_rss_mb')} MB"
        )
    return 0


ACTIVITIES: tuple[str, ...] = ("low", "medium", "high")
"""Solar activity levels of ``profile --activity``: NRLMSIS 2.1 at F10.7 = 70 / 150 / 200, Ap = 4 / 4 / 30."""

ATMOSPHERE_KINDS: tuple[str, ...] = ("msis", "ussa76")
"""``profile --atmosphere`` choices: NRLMSIS 2.1 at ``--activity``, or the U.S. Standard Atmosphere 1976."""


def _profile_table_name(args: argparse.Namespace) -> str:
    kind = str(args.atmosphere).strip().lower()
    if kind not in ATMOSPHERE_KINDS:
        raise ValueError(
            f"--atmosphere {args.atmosphere!r} is invalid; it must be one of {', '.join(ATMOSPHERE_KINDS)}"
        )
    if kind == "ussa76":
        if args.activity is not None:
            raise ValueError("--activity applies to --atmosphere msis only (USSA 1976 has no solar activity)")
        return "USSA 1976"
    activity = "medium" if args.activity is None else str(args.activity).strip().lower()
    if activity not in ACTIVITIES:
        raise ValueError(f"--activity {args.activity!r} is invalid; it must be one of {', '.join(ACTIVITIES)}")
    return f"NRLMSIS 2.1 {activity}"


def _profile(args: argparse.Namespace) -> int:
    import numpy as np

    from .brightness import energy_flux_for_brightness, line_profiles
    from .spectra import spectrum

    def within(option: str, value: float, key: str) -> float:
        # The CLI's physics has the bake's ranges: beyond them the numbers overflow to inf or NaN.
        rng = PARAMETER_RANGES[key]
        if not (np.isfinite(value) and rng.min <= value <= rng.max):
            raise ValueError(f"{option} {value:g} is out of range; valid range [{rng.min:g}, {rng.max:g}] {rng.unit}")
        return float(value)

    within("--energy-kev", args.energy_kev, "sheet.energy_kev")
    spec = spectrum(args.spectrum, args.energy_kev)
    table = _profile_table_name(args)
    bottom, top, step = args.bottom_km, args.top_km, args.step_km
    if not (np.isfinite([bottom, top, step]).all() and 0 <= bottom < top and step > 0):
        raise ValueError(
            f"--bottom-km {bottom:g} / --top-km {top:g} / --step-km {step:g}: need 0 <= bottom < top and step > 0 km"
        )
    n_levels = int(np.floor((top - bottom) / step + 1e-9)) + 1
    if not 2 <= n_levels <= 100_000:
        raise ValueError(f"--step-km {step:g} gives {n_levels} levels; valid range [2, 100000]")
    given = [v is not None for v in (args.flux_erg, args.target_kr, args.ibc)]
    if sum(given) != 1:
        raise ValueError("give exactly one of --flux-erg, --target-kr and --ibc")
    if args.flux_erg is not None:
        flux = within("--flux-erg", args.flux_erg, "sheet.energy_flux")
    else:
        if args.target_kr is not None:
            within("--target-kr", args.target_kr, "sheet.brightness_kr")
        flux = energy_flux_for_brightness(spec, target_kr=args.target_kr, ibc=args.ibc, table=table)
    z = 1e3 * (bottom + step * np.arange(n_levels))
    prof = line_profiles(z, spec, flux, table)
    columns = prof.table()
    names = list(columns)
    rows = np.column_stack([columns[k] for k in names])
    energy = f"E0 = {args.energy_kev:g} keV" if args.spectrum == "maxwellian" else f"E = {args.energy_kev:g} keV"
    head = f"{args.spectrum} {energy}, Q = {flux:.6g} erg cm-2 s-1, {table}"
    # the summary always comes from a grid of at most 250 m, whatever the printed spacing
    fine_step = min(step, 0.25)
    n_fine = int(np.floor((top - bottom) / fine_step + 1e-9)) + 1
    fine = (
        prof if fine_step == step else line_profiles(1e3 * (bottom + fine_step * np.arange(n_fine)), spec, flux, table)
    )
    lines = fine.column_rayleigh
    peaks = fine.peak_altitude_m / 1e3
    if not (np.isfinite(rows).all() and np.isfinite(lines).all() and np.isfinite(peaks).all()):  # never print inf
        raise ValueError(
            f"the profile of {args.spectrum} at {args.energy_kev:g} keV and Q = {flux:.6g} erg cm-2 s-1 "
            "is not finite; valid: --energy-kev [0.1, 1000], --flux-erg [0, 1000]"
        )
    out = sys.stdout
    if args.csv:
        out.write(",".join(names) + "\n")
        for r in rows:
            out.write(",".join(f"{v:.6g}" for v in r) + "\n")
        out.write(f"# {head}\n")
        out.write("# column_R," + ",".join(f"{v:.6g}" for v in lines) + "\n")
        out.write("# peak_altitude_km," + ",".join(f"{v:.6g}" for v in peaks) + "\n")
    else:
        out.write(f"# {head}\n")
        out.write("".join(f"{k:>16s}" for k in names) + "\n")
        for r in rows:
            out.write(f"{r[0]:16.3f}" + "".join(f"{v:16.6g}" for v in r[1:]) + "\n")
        labels = [n.split("_")[1] for n in names[2:]]
        out.write("column brightness (R): " + "  ".join(f"{k} {v:.4g}" for k, v in zip(labels, lines)) + "\n")
        out.write("peak altitude (km):    " + "  ".join(f"{k} {v:.1f}" for k, v in zip(labels, peaks)) + "\n")
    return 0


def _frame_range(text: str) -> tuple[int, int]:
    start, sep, end = str(text).partition("-")
    try:
        first, last = int(start), int(end)
    except ValueError:
        raise ValueError(f"--frames {text!r} is not START-END, e.g. 1-240") from None
    if not sep or not 0 <= first <= last:
        raise ValueError(f"--frames {text!r}: need 0 <= START <= END")
    return first, last


def _sequence(args: argparse.Namespace) -> int:
    from .timeline import TimeModel, bake_sequence, frame_digits, frame_params, plan_sequence

    out = _output_folder(args.out)
    params = with_overrides(load_preset(args.preset), _parse_sets(args.set or []))
    first, last = _frame_range(args.frames)
    model = TimeModel(
        mode="real_time" if args.real_time else "time_lapse",
        fps=args.fps,
        interval_s=args.interval,
        exposure_s=args.exposure,
        frame_start=args.frame_start,
    )
    if args.workers < 1:
        raise ValueError(f"--workers {args.workers} is out of range; valid range [1, 256]")
    out.mkdir(parents=True, exist_ok=True)
    # No object carries the drift outside Blender: the sheets move (world-frame grids per frame).
    jobs = plan_sequence(
        {f: frame_params(params, f, model, move=True) for f in range(first, last + 1)},
        out,
        digits=max(frame_digits(last), args.digits),
    )
    stats = bake_sequence(jobs, workers=args.workers)
    if not args.quiet:
        print(
            f"{out}: frames {first}-{last}: {len(stats['baked'])} baked, {len(stats['reused'])} reused, "
            f"{len(stats['copied'])} copied, {stats['seconds']:.1f} s"
        )
    return 0


def _bake_frames(args: argparse.Namespace) -> int:
    from .timeline import run_plan_file

    return run_plan_file(args.plan)


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "simulate": _simulate,
    "profile": _profile,
    "sequence": _sequence,
    "bake-frames": _bake_frames,
}
"""Subcommand name -> handler; each handler returns the exit status."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m physics``."""
    parser = argparse.ArgumentParser(
        prog="python -m physics",
        description="Physically based volumetric aurora: bake presets to OpenVDB emission grids.",
        epilog=parameter_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.error = _one_line_error  # type: ignore[method-assign]
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sim = sub.add_parser(
        "simulate",
        help="bake a preset to DIR/<preset>.vdb and DIR/stats.json",
        epilog=parameter_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sim.add_argument("preset", metavar="PRESET", help="preset name from presets/ or a path to a .toml file")
    sim.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (repeatable)")
    sim.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    sim.add_argument("--quiet", action="store_true", help="print nothing on success")
    prof = sub.add_parser(
        "profile",
        help="print q(z), the three lines' volume emission rates, column brightness (R) and peak altitudes",
        description="Altitude profile of ionization (Fang 2010 mono / Fang 2008 Maxwellian) and of the "
        "427.8, 557.7, 630.0 nm volume emission rates (photons cm-3 s-1), then each line's vertical "
        "column brightness in rayleighs and its peak altitude.",
    )
    prof.add_argument("--spectrum", required=True, metavar="KIND", help="mono or maxwellian")
    prof.add_argument(
        "--energy-kev",
        required=True,
        type=float,
        metavar="E",
        help="electron energy E (mono) or characteristic energy E0 (maxwellian, mean 2 E0), 0.1-1000 keV",
    )
    prof.add_argument("--flux-erg", type=float, metavar="F", help="energy flux, erg cm-2 s-1 (0-1000)")
    prof.add_argument(
        "--target-kr", type=float, metavar="K", help="or: solve the flux for a 557.7 nm column of K kR (0-10000)"
    )
    prof.add_argument(
        "--ibc", metavar="CLASS", help="or: solve the flux for an IBC class I, II, III, IV (1, 10, 100, 1000 kR)"
    )
    prof.add_argument("--activity", metavar="LEVEL", help="solar activity for msis: low, medium (default), high")
    prof.add_argument("--atmosphere", default="msis", metavar="MODEL", help="msis (NRLMSIS 2.1, default) or ussa76")
    prof.add_argument(
        "--bottom-km", type=float, default=70.0, metavar="KM", help="lowest level, km (default 70, the tables' floor)"
    )
    prof.add_argument("--top-km", type=float, default=500.0, metavar="KM", help="highest level, km (default 500)")
    prof.add_argument(
        "--step-km",
        type=float,
        default=1.0,
        metavar="KM",
        help="spacing of the printed levels, km (default 1); columns and peaks use <= 0.25 km",
    )
    prof.add_argument("--csv", action="store_true", help="comma-separated rows; the summary follows as # lines")
    prof.error = _one_line_error  # type: ignore[method-assign]
    seq = sub.add_parser(
        "sequence",
        help="bake a preset as a VDB sequence DIR/aurora_<frame>.vdb (resumes; frame ranges can be split)",
        description="Bake frames START-END of a preset as DIR/aurora_<frame>.vdb, one file per frame, each "
        "carrying its parameter key: frames already baked are kept, so a cancelled bake resumes and a farm "
        "can bake separate ranges into one folder. The sheets drift to each frame's time (world frame).",
    )
    seq.add_argument("preset", metavar="PRESET", help="preset name from presets/ or a path to a .toml file")
    seq.add_argument("--frames", required=True, metavar="START-END", help="frame range, e.g. 1-240")
    seq.add_argument("--out", required=True, metavar="DIR", help="sequence folder (created if missing)")
    seq.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (repeatable)")
    seq.add_argument("--real-time", action="store_true", help="a frame is 1/fps s (default: time-lapse)")
    seq.add_argument("--fps", type=float, default=24.0, help="frames per second (default 24)")
    seq.add_argument("--interval", type=float, default=10.0, help="time-lapse: aurora s per frame (default 10)")
    seq.add_argument("--exposure", type=float, default=8.0, help="exposure per frame, s (default 8)")
    seq.add_argument("--frame-start", type=int, default=1, help="frame at aurora time 0 (default 1)")
    seq.add_argument("--digits", type=int, default=4, help="zero-padded frame digits (default 4)")
    seq.add_argument("--workers", type=int, default=1, help="processes baking frames at once (default 1)")
    seq.add_argument("--quiet", action="store_true", help="print nothing on success")
    seq.error = _one_line_error  # type: ignore[method-assign]
    frames = sub.add_parser(
        "bake-frames",
        help="bake the frames of a sequence plan (JSON written by physics.timeline); one JSON line per frame",
    )
    frames.add_argument(
        "plan", metavar="PLAN", help="plan file: {'jobs': [FrameJob.to_dict() ...], 'bake_kwargs': {...}}"
    )
    return parser


def _one_line_error(message: str) -> NoReturn:
    """argparse error handler printing one line (no usage) and exiting with :data:`EXIT_INVALID`."""
    print(f"error: {' '.join(str(message).split())}", file=sys.stderr)
    sys.exit(EXIT_INVALID)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_INVALID
    try:
        return COMMANDS[args.command](args)
    except ValueError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return EXIT_INVALID
    except OSError as e:  # the input was fine; the disk or the system failed (full, a size limit)
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
