# SPDX-License-Identifier: GPL-3.0-or-later
"""Build and validate the extension zip: ``dist/aurora_borealis-<version>.zip``.

Fetches the bundled wheels listed in ``blender_manifest.toml`` (colour-science, pure Python) into
``wheels/`` if they are missing, then runs the ``blender_ext.py build`` and ``validate`` commands
that ship inside the ``bpy`` wheel. Needs no Blender session: plain Python with ``bpy`` installed.

Usage: ``python scripts/build_extension.py [--output-dir dist]``
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
WHEEL_RE = re.compile(r"^(?P<name>[A-Za-z0-9_.]+)-(?P<version>[^-]+)-.*\.whl$")


def manifest() -> dict:
    with open(REPO / "blender_manifest.toml", "rb") as handle:
        return tomllib.load(handle)


def zip_path(output_dir: Path | None = None) -> Path:
    """Path of the zip the build writes for the manifest's id and version."""
    data = manifest()
    return (output_dir or REPO / "dist") / f"{data['id']}-{data['version']}.zip"


def blender_ext_script() -> Path:
    """The extension command-line tool shipped inside the installed ``bpy`` wheel."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("build_extension: the bpy module is not installed in this Python; run 'make extension'.")
    bpy_dir = Path(next(iter(spec.submodule_search_locations)))
    found = sorted(bpy_dir.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise SystemExit(f"build_extension: blender_ext.py not found under {bpy_dir}")
    return found[-1]


def fetch_wheels() -> None:
    """Download each wheel the manifest lists (exact file name) unless it is already there."""
    for entry in manifest().get("wheels", []):
        target = (REPO / entry).resolve()
        if target.exists():
            continue
        match = WHEEL_RE.match(target.name)
        if not match:
            raise SystemExit(f"build_extension: manifest wheel name is not a wheel file name: {entry}")
        requirement = f"{match['name'].replace('_', '-')}=={match['version']}"
        target.parent.mkdir(parents=True, exist_ok=True)
        print(f"fetching {requirement} -> {target.parent.relative_to(REPO)}/", flush=True)
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "--quiet",
                "--no-deps",
                "--only-binary=:all:",
                "--dest",
                str(target.parent),
                requirement,
            ],
            check=True,
        )
        if not target.exists():
            raise SystemExit(f"build_extension: pip did not produce {target.name}")


def build(output_dir: Path | None = None) -> Path:
    """Fetch wheels, build and validate the extension; return the zip path."""
    output_dir = output_dir or REPO / "dist"
    output_dir.mkdir(parents=True, exist_ok=True)
    fetch_wheels()
    tool = blender_ext_script()
    target = zip_path(output_dir)
    subprocess.run(
        [sys.executable, str(tool), "build", "--source-dir", str(REPO), "--output-filepath", str(target)],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    subprocess.run([sys.executable, str(tool), "validate", str(target)], check=True)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=REPO / "dist", help="where the zip goes (default dist/)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    target = build(args.output_dir)
    print(
        f"extension: {target.relative_to(REPO) if target.is_relative_to(REPO) else target} "
        f"({target.stat().st_size / 1e6:.1f} MB, {time.perf_counter() - start:.1f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
