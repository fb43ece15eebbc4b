# SPDX-License-Identifier: GPL-3.0-or-later
"""The README picture: ``make render``'s own command, timed and recorded.

Runs ``scripts/render.py --output <folder>/aurora.png`` exactly as ``make render`` does (its
defaults: the ``folded_curtain`` preset over the boreal forest, 960×540, at most 128 samples a
pixel with adaptive sampling (``scene_build.RENDER_SAMPLES``, ``ADAPTIVE_THRESHOLD``), the
extension built from this checkout and installed into a temporary user folder), and records
each stage's seconds (render.py prints them), the trees and stars the scene built, the load
average at the start and the end, and the picture's SHA-256 in ``bench/results/make_render.json``.
``--publish`` then copies the picture to ``docs/aurora.png`` (written beside it and moved into
place once its bytes are checked) and regenerates the README's caption from the record
(``bench/report.py``); ``tests/physics/test_figures.py`` checks that docs/aurora.png is the
recorded picture and that the caption is the record's.

Usage: ``python bench/make_render.py [--publish]`` (about 5 minutes on this 2-core machine).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

REPO = Path(__file__).resolve().parents[1]
PICTURE = REPO / "docs" / "aurora.png"
STAGE = re.compile(r"^\[render\.py\] (?P<name>.+): (?P<seconds>[0-9.]+) s$")
TREES = re.compile(r"Built polar night scene: \w+, (?P<trees>[0-9,]+) trees")
STARS = re.compile(r"Star sky: (?P<stars>[0-9]+) stars")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def run_render(folder: Path) -> tuple[dict[str, float], str]:
    """render.py as ``make render`` runs it; its stages (seconds) and its whole output."""
    subprocess.run(
        [sys.executable, str(REPO / "scripts" / "build_extension.py")], cwd=REPO, check=True, capture_output=True
    )
    dist = max((REPO / "dist").glob("aurora_borealis-*.zip"))
    user = tempfile.mkdtemp(prefix="aurora-make-render-user-")
    command = [
        sys.executable,
        str(REPO / "scripts" / "render.py"),
        "--extension",
        str(dist),
        "--output",
        str(folder / "aurora.png"),
    ]
    process = subprocess.Popen(
        command,
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "BLENDER_USER_RESOURCES": user},
    )
    assert process.stdout is not None
    lines, stages = [], {}
    for line in process.stdout:
        lines.append(line)
        match = STAGE.match(line.strip())
        if match:
            print(line.strip(), flush=True)
            stages[match["name"]] = float(match["seconds"])
    if process.wait() != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{''.join(lines[-40:])}")
    return stages, "".join(lines)


def figures_of(stages: dict[str, float], output: str, picture: Path) -> dict:
    trees, stars = TREES.search(output), STARS.search(output)
    if trees is None or stars is None:
        raise RuntimeError("render.py's output does not say how many trees and stars it built")
    bake = next(name for name in stages if name.startswith("bake "))
    render = next(name for name in stages if name.startswith("render frame"))
    return {
        "stages_s": stages,
        "bake_stage": bake,
        "bake_s": stages[bake],
        "render_stage": render,
        "render_s": stages[render],
        "total_s": stages.get("total", sum(stages.values())),
        "trees": int(trees["trees"].replace(",", "")),
        "stars": int(stars["stars"]),
        "picture_sha256": sha256(picture),
    }


def publish(picture: Path, recorded_sha: str) -> None:
    """Copy the recorded picture to docs/aurora.png: written beside it, checked, then moved in."""
    temporary = PICTURE.with_name(f".{PICTURE.name}.{os.getpid()}.tmp")
    shutil.copyfile(picture, temporary)
    if sha256(temporary) != recorded_sha:
        temporary.unlink()
        raise RuntimeError(f"the copy of {picture} is not the recorded picture; {PICTURE} left as it was")
    os.replace(temporary, PICTURE)
    print(f"published {PICTURE.relative_to(REPO)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--publish", action="store_true", help="copy the picture to docs/aurora.png and regenerate the README caption"
    )
    args = parser.parse_args(argv)
    import results

    folder = Path(tempfile.mkdtemp(prefix="aurora-make-render-"))
    context = results.machine()
    stages, output = run_render(folder)
    context["load_average_1min_end"] = round(os.getloadavg()[0], 2)
    figures = figures_of(stages, output, folder / "aurora.png")
    results.record(
        "make_render",
        figures,
        context=context,
        command="python bench/make_render.py" + (" --publish" if args.publish else ""),
    )
    if args.publish:
        publish(folder / "aurora.png", figures["picture_sha256"])
        subprocess.run([sys.executable, str(REPO / "bench" / "report.py")], cwd=REPO, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
