# SPDX-License-Identifier: GPL-3.0-or-later
"""Where the beam noise comes from: each random source of the walk varied alone on the converge tile.

``bench/converge.py`` measures one beam stream's noise, ``‖I_A − I_B‖ / (√2 ‖Ī‖)``, from two
independent streams A and B of the same sheets. Here stream B takes each random source from
its own stream or from stream A's, so the noise of one source alone (B varies only that source)
and without it (B varies all the others) are measured on the same tile, camera and lattice:

-   ``zeta``: each beam's path end :math:`t_{max} = 1 - \\zeta\\,\\delta L` (seed §3.2);
-   ``xi``: the step lengths :math:`L\\,dt\\,\\xi` (t's advance, eq. 3);
-   ``azimuth``: the azimuths ψ of the lateral walk (literal), of the lateral offsets (expected);
-   ``lattice``: the expected walk's per-beam shifts of its lateral offsets' lattice;
-   ``diffusion``: the excited atoms' diffusion draws (:func:`physics.spread.deposit_spread`).

Independent sources add in variance, so the squares of the "alone" rows sum to about the square
of the "all" row.

Usage: ``python bench/noise_sources.py [--preset folded_curtain] [--per-point 1] [--tile 64x36]
[--literal] [--nodes N]``; ``--write`` runs the recorded set instead (the literal walk's sources,
the expected walk at 1, 2, 4 nodes per point and 1, 2, 4 beams per point), writes
``bench/results/noise_sources.json`` and the section between the ``noise-sources`` markers of
``docs/performance.md``; ``--doc-only`` rewrites that section from the JSON.

``--write-camera`` measures the levers at each preset's own camera default instead (the voxels
``make render`` and *Voxel Size from Camera* bake: ``physics.camera``, field-aligned, ×4 along B or
as ``physics.camera.along_field_for_voxel`` makes it below 100 m across): for
``folded_curtain``, ``rayed_arc`` and ``corona`` (``--presets``), the beam noise and tile CPU at
the walk's own nodes per step (``physics.beams.nodes_per_step``, from the lateral spread and the
beams' spacing) with 1 and 2 beams per point, at its lateral-spread rule alone (the rule before
2026-12-24) with 1, 2 and 4, and at 1 beam with the nodes forced to 4, 8, 16 and 32 (a diagnostic:
``nodes_per_step`` replaced for the run), with the lateral spread σ (``nodes_per_step``'s estimate)
in voxels and the beams per voxel along the sheet. It writes ``bench/results/noise_camera.json``
and the section between the ``noise-camera`` markers; ``--doc-only`` rewrites both sections.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

import converge  # noqa: E402
from voxel_error import beam_noise  # noqa: E402

from physics import bake as physics_bake  # noqa: E402
from physics import beams as physics_beams  # noqa: E402
from physics.camera import (  # noqa: E402
    DEFAULT_ALONG_FIELD,
    along_field_for_voxel,
    nearest_emission_distance_m,
    pixel_angle_rad,
    voxel_size_for_camera,
)
from physics.params import load_preset, with_overrides  # noqa: E402

SOURCES = ("zeta", "lattice", "xi", "azimuth", "diffusion")
MARK_BEGIN, MARK_END = "<!-- noise-sources:begin -->", "<!-- noise-sources:end -->"
RESULT = REPO / "bench" / "results" / "noise_sources.json"
_XI_MASK = np.uint64(0xFFFFF000FFFFF000)  # bits 12-31 of each 32-bit half: xi (physics.beams.draw)


class _MixedRng:
    """A block's generator whose t_max, step and azimuth draws come from chosen streams."""

    def __init__(self, rngs: dict) -> None:
        self.rngs = rngs
        self.bit_generator = self

    def random(self, shape):
        # The literal walk's t_max draws, or the expected walk's lattice shifts.
        return self.rngs["zeta"].random(shape)

    def random_raw(self, shape):
        xi = self.rngs["xi"].bit_generator.random_raw(shape)
        az = self.rngs["azimuth"].bit_generator.random_raw(shape)
        return (xi & _XI_MASK) | (az & ~_XI_MASK)


@contextlib.contextmanager
def streams(choice: dict):
    """Each source in SOURCES from stream ``choice[source]`` (0 or 1)."""
    saved = physics_beams._block_rng, physics_bake._SPAWN_SPREAD
    original = saved[0]

    def block_rng(seed, g, block):
        # Each source draws its own generator of its stream (so the streams stay apart).
        rngs = {}
        for j, source in enumerate(("zeta", "xi", "azimuth")):
            stream = max(choice[source], choice["lattice"]) if source == "zeta" else choice[source]
            ss = np.random.SeedSequence(
                int(seed), spawn_key=(physics_beams.SPAWN_BEAMS + 1000 * stream, g.sheet_index, g.member, block, j)
            )
            rngs[source] = np.random.Generator(np.random.SFC64(ss))
        return _MixedRng(rngs)

    physics_beams._block_rng = block_rng
    physics_bake._SPAWN_SPREAD = saved[1] + 1000 * choice["diffusion"]
    try:
        yield
    finally:
        physics_beams._block_rng = original
        physics_bake._SPAWN_SPREAD = saved[1]


def markdown(data: dict) -> str:
    f = data["figures"]
    load = data["machine"].get("load_average_1min")
    lines = [
        MARK_BEGIN,
        "## Where the beam noise comes from (and what the expected walk removes)",
        "",
        f"Regenerate with `python bench/noise_sources.py --write` ({data['date']}, load {load}; results in",
        "`bench/results/noise_sources.json`). The converge bench's measure, one beam stream's own relative L2",
        f"noise, on its tile of the `make render` frame ({f['preset']}, {f['tile'][0]}×{f['tile'][1]} px, "
        f"{f['voxel_m']:.0f} m voxels), stream B",
        "taking one random source at a time from its own stream (the others from stream A's). *Tile CPU s*:",
        "one worker's CPU seconds for the tile's bake (every beam walked, the tile's light deposited).",
        "",
        "| walk | beams / point | nodes / point | stream B varies | beam noise | tile CPU s |",
        "|---|---|---|---|---|---|",
    ]
    for r in f["rows"]:
        lines.append(
            f"| {r['walk']} | {r['per_point']} | {r['nodes']} | {r['varies']} | {r['beam_noise']:.1%} | "
            f"{r['cpu_s']:.1f} |"
        )
    lines += ["", MARK_END]
    return "\n".join(lines)


def write_section(text: str, begin: str, end: str, after: str | None = None) -> None:
    """Put ``text``, a section with its markers, into docs/performance.md in place of its old one,
    or after the ``after`` marker (the end of the file without one) where it has none yet."""
    from report import upsert_section

    if not (text.startswith(begin + "\n") and text.endswith(end)):
        raise ValueError(f"a section must run from {begin} to {end}")
    doc = REPO / "docs" / "performance.md"
    body = upsert_section(doc.read_text(encoding="utf-8"), begin, end, text[len(begin) + 1 : -len(end)], after)
    doc.write_text(body, encoding="utf-8")


def write_doc(data: dict) -> None:
    write_section(markdown(data), MARK_BEGIN, MARK_END)


CAMERA_MARK_BEGIN, CAMERA_MARK_END = "<!-- noise-camera:begin -->", "<!-- noise-camera:end -->"
CAMERA_RESULT = REPO / "bench" / "results" / "noise_camera.json"
CAMERA_WIDTHS = (960, 1920)
"""Frame widths of ``--write-camera`` records: the ``make render`` frame's, and full HD (``--width``)."""


def camera_names(width: int) -> tuple[str, str, str, Path]:
    """The markers, result name and path of the ``--write-camera`` record at frame ``width``."""
    if width == converge.WIDTH_DEFAULT:
        return CAMERA_MARK_BEGIN, CAMERA_MARK_END, "noise_camera", CAMERA_RESULT
    name = f"noise_camera_{width}"
    return (
        f"<!-- noise-camera-{width}:begin -->",
        f"<!-- noise-camera-{width}:end -->",
        name,
        CAMERA_RESULT.with_name(name + ".json"),
    )


def set_width(width: int) -> None:
    """The converge bench's frame (and tile pixels) at ``width`` × 9/16 (its camera voxel follows)."""
    converge.WIDTH, converge.HEIGHT = width, width * 9 // 16


CAMERA_PRESETS = ("folded_curtain", "rayed_arc", "corona")
FORCED_NODES = (4, 8, 16, 32)
WIDE_FORCED_NODES = (64, 128)
"""Nodes forced at frames wider than ``make render``'s (``--width``): the cap of ``nodes_per_step``
before 2026-12-25 (64) and twice it, where the sparse corona needs more than the cap gave."""
CAMERA_PER_POINT = (1, 2, 4)
RULE_PER_POINT = (1, 2)
TARGET = 0.02
"""Issue 13's beam-noise target at the picture the user renders."""


def tile_image(choice: dict, params, cam, tile: tuple[int, int], footprint: float):
    """One beam stream's noise-free image of the converge tile (``choice`` picks each random source's
    stream, :func:`streams`), RGB, and the tile bake's CPU seconds (one worker)."""
    with streams(choice):
        grids, info = physics_bake.bake_grids(params, view=cam.view, workers=1)
    return cam.image(grids, footprint) @ converge.rgb_weights(), info["seconds"]["cpu"]


@contextlib.contextmanager
def forced_nodes(nodes: int | str | None):
    """The expected walk's nodes per step forced to ``nodes`` (None: ``nodes_per_step``'s own;
    ``"sigma"``: its lateral-spread rule alone, without the beams' spacing, the rule before 2026-12-24)."""
    original = physics_beams.nodes_per_step
    if nodes == "sigma":
        physics_beams.nodes_per_step = lambda L, dt, cone, voxel, spacing=None: original(L, dt, cone, voxel)
    elif nodes is not None:
        physics_beams.nodes_per_step = lambda *args, **kwargs: nodes
    try:
        yield
    finally:
        physics_beams.nodes_per_step = original


def lateral_sigma_m(params) -> float:
    """The beams' lateral spread at their end, per axis, as ``nodes_per_step`` estimates it (m)."""
    import math

    _, plans = physics_beams.plan(params)
    plan = plans[0]
    return float(plan.L.max()) * math.sin(math.radians(params.beams.loss_cone_deg)) * math.sqrt(plan.dt / 3.0)


def camera_markdown(data: dict) -> str:
    load = data["machine"].get("load_average_1min")
    f = data["figures"]
    width = f.get("width", converge.WIDTH_DEFAULT)
    begin, end, name, _ = camera_names(width)
    if width == converge.WIDTH_DEFAULT:
        title, command, frame = "", "", "the `make render` frame"
    else:
        title, command, frame = (
            f" ({width}×{width * 9 // 16})",
            f" --width {width}",
            f"a {width}×{width * 9 // 16} frame (the `make render` camera's lens)",
        )
    lines = [
        begin,
        f"## Beam noise at each preset's camera default{title}: nodes per step and beams per point",
        "",
        f"Regenerate with `python bench/noise_sources.py --write-camera{command}` ({data['date']}, load {load}; "
        "results in",
        f"`bench/results/{name}.json`). The converge bench's beam noise (one stream's own, all sources",
        f"varied) on each preset's {f['tile'][0]}×{f['tile'][1]} px tile of {frame}, at the camera",
        "default (field-aligned voxels, 4× along B, or as `physics.camera.along_field_for_voxel` makes them",
        "below 100 m across: *voxel m* says so): the walk's own nodes per step (*rule*,",
        "`physics.beams.nodes_per_step`: as many as a voxel's worth of sheet needs for the 2 % target, from the",
        "lateral spread σ and the beams' spacing along the sheet), the lateral-spread rule alone (*σ rule*, the",
        "rule before 2026-12-24: 1, 2 or 4 nodes from σ / voxel) with more beams per point, and one beam with the",
        "nodes forced (a diagnostic). Nodes are per sheet (a preset's sheets differ in spacing). *σ / voxel*: the",
        "beams' lateral spread in voxels; *voxel / spacing*: beams per voxel along the sheet (sheet 0). *Tile",
        "CPU s*: one worker's CPU seconds for the tile's bake; the full frame's bake time scales with the points",
        "walked.",
        "",
        "| preset | voxel m | σ / voxel | voxel / spacing | nodes / step | beams / point | beam noise | tile CPU s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    dated = {(e.get("date"), e.get("load_average_1min")) for e in f["entries"].values()}
    if len(dated) > 1 or None not in next(iter(dated)):
        lines[-2:-2] = [
            "Measured per preset: "
            + "; ".join(
                f"{p} {f['entries'][p]['date']} (load {f['entries'][p]['load_average_1min']})"
                for p in f["presets"]
                if f["entries"][p].get("date")
            )
            + ".",
            "",
        ]
    labels = {True: " (rule)", "rule": " (rule)", "sigma": " (σ rule)", False: ""}
    for preset in f["presets"]:
        entry = f["entries"][preset]
        along = entry.get("along_field", DEFAULT_ALONG_FIELD)
        voxel = f"{entry['voxel_m']:.0f}" + (f" × {along:.3g} B" if along != DEFAULT_ALONG_FIELD else "")
        for r in entry["rows"]:
            nodes = ", ".join(str(n) for n in sorted(set(r.get("sheet_nodes", [r["nodes"]]))))
            spacing = f"{entry['voxel_m'] / entry['spacing_m']:.2f}" if "spacing_m" in entry else "—"
            lines.append(
                f"| {preset} | {voxel} | {entry['sigma_voxels']:.2f} | {spacing} | "
                f"{nodes}{labels[r['rule']]} | {r['per_point']} | {r['beam_noise']:.1%} | {r['cpu_s']:.1f} |"
            )
    lines += [
        "",
        f"Cheapest setting at or under {TARGET:.0%} per preset (tile CPU against the σ rule's one beam, the",
        "earlier default):",
        "",
    ]
    for preset in f["presets"]:
        rows = f["entries"][preset]["rows"]
        base = next(r for r in rows if r["rule"] in (True, "sigma") and r["per_point"] == 1)
        good = [r for r in rows if r["beam_noise"] <= TARGET]
        if good:
            best = min(good, key=lambda r: r["cpu_s"])
            nodes = ", ".join(str(n) for n in sorted(set(best.get("sheet_nodes", [best["nodes"]]))))
            lines.append(
                f"- {preset}: {nodes} nodes{labels[best['rule']]} × {best['per_point']} beams/point, "
                f"{best['beam_noise']:.1%}, {best['cpu_s'] / base['cpu_s']:.1f}× the CPU of the σ rule's "
                f"{base['beam_noise']:.1%}"
            )
        else:
            lowest = min(rows, key=lambda r: r["beam_noise"])
            lines.append(
                f"- {preset}: none measured; lowest {lowest['beam_noise']:.2%} ({lowest['nodes']} nodes × "
                f"{lowest['per_point']} beams/point, {lowest['cpu_s'] / base['cpu_s']:.1f}× the CPU)"
            )
    lines += ["", end]
    return "\n".join(lines)


def write_camera_doc(data: dict) -> None:
    begin, end, _, _ = camera_names(data["figures"].get("width", converge.WIDTH_DEFAULT))
    # a new section goes right after the one before it (the noise sources', or the narrower frame's)
    write_section(camera_markdown(data), begin, end, MARK_END if begin == CAMERA_MARK_BEGIN else CAMERA_MARK_END)


def record_camera(presets: list[str], tile: tuple[int, int], width: int = 960) -> int:
    """The levers at each preset's camera default (``--write-camera``) on a frame ``width`` wide: at
    the ``make render`` width every lever, at others the rules and the forced :data:`WIDE_FORCED_NODES`.
    Presets not run keep their entries of the previous record (each entry has its date and load)."""
    import os

    import results

    set_width(width)
    load = round(os.getloadavg()[0], 2)
    date = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    angle = pixel_angle_rad(converge.LENS_MM, converge.SENSOR_MM, converge.WIDTH)
    entries = {}
    for preset in presets:
        base = load_preset(preset)
        footprint = nearest_emission_distance_m(base, converge.CAMERA_M) * angle
        voxel = voxel_size_for_camera(base, converge.CAMERA_M, angle)
        cam = converge.tile_camera(converge.brightest_direction(base, converge.PITCH_DEG.get(preset, 24.0)), tile)
        along = along_field_for_voxel(voxel)  # the camera's own (4 from 100 m to 362 m across)
        camera_default = with_overrides(base, {"grid.voxel_size_m": voxel, "grid.along_field": along})
        _, plans = physics_beams.plan(camera_default)
        spacing = plans[0].geometry.length / plans[0].beams

        def image(choice, params, cam=cam, footprint=footprint):
            picture, image.cpu = tile_image(choice, params, cam, tile, footprint)
            return picture

        if width == converge.WIDTH_DEFAULT:
            setups = [(None, b) for b in RULE_PER_POINT] + [("sigma", b) for b in CAMERA_PER_POINT]
            setups += [(m, 1) for m in FORCED_NODES]
        else:
            setups = [(None, 1), ("sigma", 1), *[(m, 1) for m in WIDE_FORCED_NODES]]
        rows = []
        for nodes, per_point in setups:
            params = with_overrides(camera_default, {"beams.per_point": per_point})
            with forced_nodes(nodes):
                a = image(dict.fromkeys(SOURCES, 0), params)
                cpu = image.cpu
                b = image({s: int(s not in ("zeta", "azimuth")) for s in SOURCES}, params)
                _, plans = physics_beams.plan(params)
            row = {
                "nodes": plans[0].nodes,
                "sheet_nodes": [sp.nodes for sp in plans],
                "rule": "rule" if nodes is None else ("sigma" if nodes == "sigma" else False),
                "per_point": per_point,
                "beam_noise": beam_noise([a, b]),
                "cpu_s": cpu,
            }
            rows.append(row)
            print(preset, row, flush=True)
        entries[preset] = {
            "voxel_m": voxel,
            "along_field": along,
            "footprint_m": footprint,
            "spacing_m": spacing,
            "sigma_voxels": lateral_sigma_m(camera_default) / voxel,
            "rows": rows,
            "date": date,
            "load_average_1min": load,
        }
    _, _, name, path = camera_names(width)
    if path.exists():  # the presets not run keep their entries (and their own date and load)
        record = json.loads(path.read_text(encoding="utf-8"))
        previous = record["figures"]
        for preset in previous["presets"]:
            if preset not in entries:
                entry = previous["entries"][preset]
                entry.setdefault("date", record["date"])
                entry.setdefault("load_average_1min", record["machine"].get("load_average_1min"))
                entries[preset] = entry
    presets = [p for p in CAMERA_PRESETS if p in entries] + [p for p in entries if p not in CAMERA_PRESETS]
    results.record(name, {"presets": presets, "tile": list(tile), "target": TARGET, "width": width, "entries": entries})
    data = json.loads(path.read_text(encoding="utf-8"))
    write_camera_doc(data)
    print(camera_markdown(data))
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="folded_curtain")
    parser.add_argument("--per-point", type=int, default=1)
    parser.add_argument("--tile", default="64x36")
    parser.add_argument("--voxel-m", type=float, default=None, help="default: the camera voxel")
    parser.add_argument("--nodes", type=int, default=None, help="points per step of the expected walk")
    parser.add_argument("--only", default=None, help="comma-separated rows to measure (e.g. all)")
    parser.add_argument("--literal", action="store_true", help="the seed-literal walk (beams.literal)")
    parser.add_argument("--set", action="append", default=[], help="extra override key=value (float)")
    parser.add_argument("--write", action="store_true", help="run the recorded set, write JSON and docs")
    parser.add_argument("--doc-only", action="store_true", help="rewrite the docs sections from the JSON")
    parser.add_argument(
        "--write-camera", action="store_true", help="the levers at each preset's camera default: JSON and docs"
    )
    parser.add_argument("--presets", default=",".join(CAMERA_PRESETS), help="presets of --write-camera")
    parser.add_argument("--width", type=int, default=converge.WIDTH_DEFAULT, help="frame width of --write-camera")
    args = parser.parse_args(argv)
    if args.doc_only:
        write_doc(json.loads(RESULT.read_text(encoding="utf-8")))
        for width in CAMERA_WIDTHS:
            path = camera_names(width)[3]
            if path.exists():
                write_camera_doc(json.loads(path.read_text(encoding="utf-8")))
        return 0
    tile = tuple(int(v) for v in args.tile.lower().split("x"))
    if args.write_camera:
        return record_camera(args.presets.split(","), tile, args.width)
    if args.nodes:
        forced_nodes(args.nodes).__enter__()  # for the whole run
    base = load_preset(args.preset)
    angle = pixel_angle_rad(converge.LENS_MM, converge.SENSOR_MM, converge.WIDTH)
    footprint = nearest_emission_distance_m(base, converge.CAMERA_M) * angle
    voxel = args.voxel_m or voxel_size_for_camera(base, converge.CAMERA_M, angle)
    pitch = converge.PITCH_DEG.get(args.preset, 24.0)
    cam = converge.tile_camera(converge.brightest_direction(base, pitch), tile)
    overrides = {"grid.voxel_size_m": voxel, "beams.per_point": args.per_point, "beams.literal": args.literal}
    for item in args.set:
        key, value = item.split("=")
        overrides[key] = float(value)
    used = [s for s in SOURCES if s not in (("lattice",) if args.literal else ("zeta", "azimuth"))]
    params = with_overrides(base, overrides)

    def image(choice, params=params):
        picture, image.cpu = tile_image(choice, params, cam, tile, footprint)
        return picture

    if args.write:
        return record(args.preset, base, voxel, image, tile)
    t0 = time.perf_counter()
    a = image(dict.fromkeys(SOURCES, 0))
    print(f"{args.preset}, {voxel:.0f} m voxels, {args.per_point} beams/point, tile {tile[0]}x{tile[1]}, {overrides}")
    print("| stream B varies | beam noise |\n|---|---|")
    rows = (
        [("all", set(used))] + [(f"{s} alone", {s}) for s in used] + [(f"all but {s}", set(used) - {s}) for s in used]
    )
    if args.only:
        rows = [r for r in rows if r[0] in args.only.split(",")]
    for label, varied in rows:
        b = image({s: int(s in varied) for s in SOURCES})
        print(f"| {label} | {beam_noise([a, b]):.1%} |", flush=True)
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


def record(preset: str, base, voxel: float, image, tile) -> int:
    """The recorded set: the literal walk's sources alone, the expected walk's nodes and beams."""
    import results

    rows = []
    setups = [("literal", 1, None, "all"), *[("literal", 1, None, s) for s in ("zeta", "xi", "azimuth", "diffusion")]]
    setups += [("expected", 1, m, "all") for m in (1, 2, 4)] + [("expected", b, 4, "all") for b in (2, 4)]
    for walk, per_point, nodes, varies in setups:
        p = with_overrides(
            base, {"grid.voxel_size_m": voxel, "beams.per_point": per_point, "beams.literal": walk == "literal"}
        )
        used = [s for s in SOURCES if s not in (("lattice",) if walk == "literal" else ("zeta", "azimuth"))]
        varied = set(used) if varies == "all" else {varies}
        with forced_nodes(nodes or 4):
            a = image(dict.fromkeys(SOURCES, 0), p)
            cpu = image.cpu
            b = image({s: int(s in varied) for s in SOURCES}, p)
            _, plans = physics_beams.plan(p)
        row = {
            "walk": walk,
            "per_point": per_point,
            "nodes": plans[0].nodes,
            "varies": varies if varies == "all" else f"{varies} alone",
            "beam_noise": beam_noise([a, b]),
            "cpu_s": cpu,
        }
        rows.append(row)
        print(row, flush=True)
    figures = {"preset": preset, "tile": list(tile), "voxel_m": voxel}
    figures["rows"] = rows
    results.record("noise_sources", figures)
    write_doc(json.loads(RESULT.read_text(encoding="utf-8")))
    print(markdown(json.loads(RESULT.read_text(encoding="utf-8"))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
