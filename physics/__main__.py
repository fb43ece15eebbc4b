# SPDX-License-Identifier: GPL-3.0-or-later
"""Command line: ``python -m physics simulate PRESET [--set key=value ...] --out DIR``.

Bakes a preset (a name from ``presets/`` or a path to a ``.toml`` file) to
``DIR/<preset>.vdb`` through :func:`physics.bake.bake` and writes
``DIR/stats.json`` (beams, points, seconds per stage, peak memory). Invalid
input exits with status 2 and one line naming the parameter, its value and
its valid range. Subcommands live in :data:`COMMANDS`, so more can be added.
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from pathlib import Path
from typing import Callable

from .params import PARAMETER_RANGES, PATH_KINDS, available_presets, load_preset, with_overrides

__all__ = ["main", "build_parser", "parameter_help", "COMMANDS"]

EXIT_INVALID: int = 2
"""Exit status for invalid input (as argparse uses for bad arguments)."""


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


def _simulate(args: argparse.Namespace) -> int:
    params = with_overrides(load_preset(args.preset), _parse_sets(args.set or []))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from .bake import bake  # imported only when baking (pulls in the light chain)

    stem = Path(args.preset).stem
    stats = bake(params, out / f"{stem}.vdb")
    text = json.dumps(stats, indent=2, sort_keys=True, default=str)
    tmp = out / "stats.json.tmp"
    tmp.write_text(text + "\n")
    tmp.replace(out / "stats.json")
    if not args.quiet:
        sec = stats.get("seconds", {})
        print(
            f"{stats['path']}: {stats['beams']} beams, {stats['points']} points, "
            f"{sec.get('total', float('nan')):.2f} s, peak {stats.get('peak_rss_mb')} MB"
        )
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {"simulate": _simulate}
"""Subcommand name -> handler; each handler returns the exit status."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m physics``."""
    parser = argparse.ArgumentParser(
        prog="python -m physics",
        description="Physically based volumetric aurora: bake presets to OpenVDB emission grids.",
        epilog=parameter_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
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
    return parser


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


if __name__ == "__main__":
    sys.exit(main())
