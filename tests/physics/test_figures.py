# SPDX-License-Identifier: GPL-3.0-or-later
"""Every generated figure in README.md and docs/ is what bench/results/ recorded.

``bench/report.py`` formats the README's performance section, docs/performance.md's tables and
the slab calibration figure of docs/architecture.md from ``bench/results/*.json``; a hand edit,
or a benchmark rerun without regenerating, fails here.
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "bench"))

import report  # noqa: E402
import results  # noqa: E402


@pytest.mark.parametrize("path", sorted(report.generated(), key=str), ids=lambda p: p.relative_to(REPO).as_posix())
def test_file_says_what_the_recorded_results_give(path):
    expected = report.generated()[path]
    assert path.read_text(encoding="utf-8") == expected, (
        f"{path.relative_to(REPO)} differs from bench/results: run `python bench/report.py` (after the benchmark)"
    )


def test_a_changed_result_changes_the_readme(monkeypatch):
    before = report.readme_section()
    recorded = results.load("speed")
    changed = copy.deepcopy(recorded)
    changed["figures"]["points_per_s"] = recorded["figures"]["points_per_s"] * 2 + 1
    real_load = results.load
    monkeypatch.setattr(report, "load", lambda name: changed if name == "speed" else real_load(name))
    after = report.readme_section()
    assert f"{changed['figures']['points_per_s'] / 1e6:.2f} M points/s" in after and after != before


def test_every_result_names_the_command_that_made_it():
    for path in sorted(results.RESULTS.glob("*.json")):
        data = json.loads(path.read_text())
        if "command" in data:  # a record of bench/results.py; test records name their test instead
            script = data["command"].split()[1]
            assert (REPO / script).is_file(), f"{path.name}: {script} does not exist"
        elif "recorded_by" in data:
            assert (REPO / data["recorded_by"].split("::")[0]).is_file(), path.name


def test_a_changed_landscape_result_changes_its_section():
    import landscape

    recorded = json.loads((results.RESULTS / "landscape.json").read_text(encoding="utf-8"))
    changed = copy.deepcopy(recorded)
    # The first render of the first scene and treatment the result holds (a split run may hold only product rows).
    rows = next(s[key] for s in changed["sweeps"].values() for key in ("rows", "product") if s.get(key))
    row = rows[0]
    row[2] = row[2] * 3 + 1.0  # its seconds
    before, after = landscape.section(recorded), landscape.section(changed)
    assert f"| {row[2]:.2f} |" in after and f"| {row[2]:.2f} |" not in before


def test_the_beam_noise_sections_say_what_their_results_give():
    import noise_sources

    body = (REPO / "docs" / "performance.md").read_text(encoding="utf-8")
    for result, markdown in (
        (noise_sources.RESULT, noise_sources.markdown),
        (noise_sources.CAMERA_RESULT, noise_sources.camera_markdown),
    ):
        text = markdown(json.loads(result.read_text(encoding="utf-8")))
        assert text in body, f"{result.name}: run `python bench/noise_sources.py --doc-only`"


def test_the_volume_step_section_says_what_its_result_gives():
    import volume_step

    body = (REPO / "docs" / "performance.md").read_text(encoding="utf-8")
    recorded = results.load("volume_step")
    assert f"{volume_step.BEGIN}\n{volume_step.markdown(recorded)}{volume_step.END}" in body
    changed = copy.deepcopy(recorded)
    changed["figures"]["rows"][0]["seconds"] += 100.0
    assert volume_step.markdown(changed) != volume_step.markdown(recorded)


def test_the_readme_picture_is_the_recorded_make_render_picture():
    # docs/aurora.png is what bench/make_render.py recorded (it copies the picture it hashed), so the
    # caption's seconds, trees and stars are that picture's
    import hashlib

    recorded = results.load("make_render")["figures"]
    assert hashlib.sha256(report.PICTURE.read_bytes()).hexdigest() == recorded["picture_sha256"], (
        "docs/aurora.png is not the picture bench/make_render.py recorded: run `python bench/make_render.py --publish`"
    )


def test_a_changed_make_render_record_changes_the_caption(monkeypatch):
    recorded = results.load("make_render")
    changed = copy.deepcopy(recorded)
    changed["figures"]["render_s"] = recorded["figures"]["render_s"] * 3 + 7
    changed["figures"]["stars"] = recorded["figures"]["stars"] + 11
    before = report.picture_caption()
    real_load = results.load
    monkeypatch.setattr(report, "load", lambda name: changed if name == "make_render" else real_load(name))
    after = report.picture_caption()
    assert (
        f"render {changed['figures']['render_s']:.0f} s" in after
        and f"{changed['figures']['stars']:,} catalogue" in after
    )
    assert after != before


def test_the_readme_convergence_figure_is_the_default_presets_latest_960_px_record(monkeypatch):
    recorded = results.load("converge")
    changed = copy.deepcopy(recorded)
    entry = next(e for e in changed if e["preset"] == "folded_curtain" and e.get("width", 960) == 960)
    row = next(v for v in entry["voxel"] if v["voxel_m"] == entry["camera_voxel_m"])
    row["voxel_error"], row["frame"]["seconds"] = 0.0321, 7.25
    # Other widths and presets do not stand for make render's picture.
    changed.append({**copy.deepcopy(entry), "width": 1920, "voxel": [{**row, "voxel_error": 0.5}]})
    real_load = results.load
    monkeypatch.setattr(report, "load", lambda name: changed if name == "converge" else real_load(name))
    figure = report.convergence_figure()
    assert figure.startswith("3.21 % voxel error") and "baked in 7.2 s" in figure
