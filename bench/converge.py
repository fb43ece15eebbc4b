# SPDX-License-Identifier: GPL-3.0-or-later
"""Convergence at the picture the user renders: beam noise and voxel error against bake time and memory.

For each preset (the default ``folded_curtain``, a rayed form ``rayed_arc``, an overhead form
``corona``) and the ``make render`` camera (the default scene's: at 2 m, 16 mm lens on a 36 mm
sensor, 960×540 px; pitched 24° up, 80° for the overhead form), this measures, without render
noise (``physics.lineofsight.splat_image_rayleigh``, lines combined with the material's RGB):

-   **beam noise**: one beam stream's own noise, ``‖I_A − I_B‖ / (√2 ‖Ī‖)`` over two independent
    streams A and B (other beams and diffusion draws, the same sheets), at the camera voxel
    and 1, 2 beams per start point (``--per-point``; the voxel rows at ``--voxel-per-point``, 1);
-   **voxel error**: the systematic relative L2 difference from a finer reference (voxels of 1/6
    pixel footprint at the nearest emission across the field, 2/3 along it, walking the camera
    default's nodes per step: :func:`camera_nodes`; ``--reference cubic``: cubic ones at the
    lateral rule's nodes, the record before 2026-12-24), the beams' noise removed with the two streams
    (``bias² = ‖(Δ_A + Δ_B)/2‖² − ‖Δ_A − Δ_B‖²/4``, as ``bench/voxel_error.py``), for cubic voxels
    (the preset's, and 4/3, 2/3, 1/3 footprint) and field-aligned ones (``--aligned``: cross-field
    edge in footprints × ``grid.along_field``; the first is the camera default,
    ``physics.camera.DEFAULT_PIXELS_PER_VOXEL`` × ``physics.camera.along_field_for_voxel``);
-   **bake seconds and peak memory** of the full frame: ``physics.bake.bake`` (with the .vdb
    write) in a fresh process per setting, peak RSS of the bake process plus its largest worker;
    "refused" where the grids pass the memory guard (the bake's 2 GB, or ``--frame-memory-mb``).

A full 960×540 frame at the camera voxel (and finer) does not fit in memory, so the images are
taken on a **tile**: ``--tile`` pixels of the 960-px frame around the preset's brightest
direction, imaged by a camera of the same pixel angle pointed there; its bakes deposit only the
light inside the tile's view (``physics.camera.View``, 30 km margin for the diffusing red). All
images share one splat lattice (one footprint at the nearest emission) and blur (0.6 of it).

Writes ``bench/results/converge.json``, the section between the ``converge`` markers of
``docs/performance.md`` and ``docs/converge.png`` (matplotlib, dev-only).

``--camera fisheye`` sees the presets through the Scene panel's all-sky camera instead (equisolid
180° looking up, render.py's default for overhead forms such as the corona): the footprint from its
pixel (:func:`physics.camera.fisheye_pixel_angle_rad`), the tile ``--tile`` pixels of the whole
960×540 equisolid frame around its brightest pixel, imaged through that projection and cropped.

``--width`` takes another frame width than the ``make render`` frame's 960 px (height 9/16 of it; the
tile keeps its pixels, so it covers more of the sky at a narrower frame): the footprint, the camera
default and the tile follow; such entries are recorded beside the 960 px ones (one entry per preset,
camera and width).

Usage: ``python bench/converge.py [--presets folded_curtain,rayed_arc,corona] [--tile 64x36]
[--aligned 0.667xc,0.333x8] [--camera perspective|fisheye] [--reference aligned|cubic] [--width 960]
[--write]``
(``make bench-converge``; tens of minutes on two cores).
With ``--write`` and a subset of the presets, the other presets' entries of the previous results
are kept (each entry records its own date and load).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import functools  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from voxel_error import beam_noise, rgb_weights, voxel_error, with_stream  # noqa: E402

from physics import bake as physics_bake  # noqa: E402
from physics import beams as physics_beams  # noqa: E402
from physics.camera import (  # noqa: E402
    DEFAULT_PIXELS_PER_VOXEL,
    VOXEL_BOUNDS_M,
    View,
    along_field_for_voxel,
    fisheye_pixel_angle_rad,
    nearest_emission_distance_m,
    pixel_angle_rad,
    voxel_size_for_camera,
)
from physics.forward import LayerCamera, render_rayleigh  # noqa: E402
from physics.lineofsight import camera_basis, splat_image_rayleigh  # noqa: E402
from physics.params import load_preset, with_overrides  # noqa: E402
from physics.voxels import DEFAULT_MEMORY_LIMIT_MB, GridMemoryError  # noqa: E402

_CAMERA_VOXEL = voxel_size_for_camera  # study() lowers its floor with --finest-voxel-m

CAMERA_M = (0.0, 0.0, 2.0)
LENS_MM, SENSOR_MM = 16.0, 36.0
WIDTH, HEIGHT = 960, 540
WIDTH_DEFAULT = WIDTH  # the make render frame's (bench/noise_sources.py --width changes WIDTH)
PITCH_DEG = {"corona": 80.0}
"""Camera pitch per preset (default 24°, the default scene's)."""
FISHEYE_LENS_MM = 10.125 / (2.0 * math.sin(math.pi / 4.0))
"""The Scene panel's all-sky camera (``aurora_addon.landscape``, render.py's default for overhead
forms): equisolid, 180°, on the 36 mm sensor, looking straight up with north at the image's top."""
CAMERAS = ("perspective", "fisheye")
MARGIN_M = 30e3
MARK_BEGIN, MARK_END = "<!-- converge:begin -->", "<!-- converge:end -->"
RESULTS = REPO / "bench" / "results" / "converge.json"


def _normal(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def brightest_direction(params, pitch: float) -> np.ndarray:
    """Unit direction of the brightest pixel of a coarse 240×135 image of the whole frame."""
    coarse = with_overrides(params, {"grid.voxel_size_m": 2000.0})
    grids, _ = physics_bake.bake_grids(coarse, workers=1)
    forward, up = camera_basis(pitch)
    img = splat_image_rayleigh(grids, CAMERA_M, 240, 135, LENS_MM, SENSOR_MM, forward, up) @ rgb_weights()
    lum = img.sum(axis=2)
    # Smooth over the tile's size so one hot pixel does not pick it.
    row, col = np.unravel_index(int(np.argmax(lum)), lum.shape)
    f = _normal(forward)
    u = _normal(np.asarray(up) - (np.asarray(up) @ f) * f)
    r = np.cross(f, u)
    pitch_mm = SENSOR_MM / 240
    x = (col + 0.5 - 120) * pitch_mm
    y = (67.5 - row - 0.5) * pitch_mm
    return _normal(LENS_MM * f + x * r + y * u)


class TileCamera:
    """A tile of the frame: the :class:`~physics.camera.View` its bakes deposit light in, and its
    noise-free image (``image(grids, lattice_m)``: per line, rayleighs, the tile's pixels)."""

    def __init__(self, view: View, image) -> None:
        self.view, self.image = view, image


def tile_camera(direction: np.ndarray, tile: tuple[int, int]) -> TileCamera:
    """A perspective camera of the frame's pixel angle pointed at ``direction``, ``tile`` pixels."""
    world_up = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.95 else np.array([0.0, 1.0, 0.0])
    up = _normal(world_up - (world_up @ direction) * direction)
    sensor = SENSOR_MM * tile[0] / WIDTH
    view = View.of_camera(CAMERA_M, direction, up, LENS_MM, sensor, tile[0], tile[1], MARGIN_M)

    def image(grids, lattice_m: float) -> np.ndarray:
        return splat_image_rayleigh(
            grids,
            CAMERA_M,
            tile[0],
            tile[1],
            LENS_MM,
            sensor,
            direction,
            up,
            lattice_m=lattice_m,
            blur_m=0.6 * lattice_m,
        )

    return TileCamera(view, image)


def fisheye_frame(width: int, height: int) -> LayerCamera:
    """The all-sky camera (:data:`FISHEYE_LENS_MM`) at ``width`` × ``height`` px, at the tripod."""
    return LayerCamera(
        width,
        height,
        CAMERA_M,
        (0.0, 0.0, 1.0),
        (0.0, 1.0, 0.0),
        "FISHEYE_EQUISOLID",
        sensor_width_mm=SENSOR_MM,
        fisheye_lens_mm=FISHEYE_LENS_MM,
        fisheye_fov_rad=math.pi,
    )


def fisheye_directions(cam: LayerCamera, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """World unit directions (n, 3) imaged at pixel coordinates (px, py) of an equisolid ``cam``
    (the inverse of :meth:`~physics.forward.LayerCamera.project`: r = 2 f sin(θ/2))."""
    dx = (np.asarray(px, dtype=np.float64) - 0.5 * cam.width) * cam.pitch_mm
    dy = (0.5 * cam.height - np.asarray(py, dtype=np.float64)) * cam.pitch_mm
    theta = 2.0 * np.arcsin(np.clip(np.hypot(dx, dy) / (2.0 * cam.focal_mm), 0.0, 1.0))
    phi = np.arctan2(dy, dx)
    local = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1)
    return local @ cam._basis  # rows of the basis: right, up, forward


def fisheye_image(grids, cam: LayerCamera, lattice_m: float) -> np.ndarray:
    """Noise-free image of the grids through ``cam`` (per line, rayleighs), as the perspective
    tiles' (:func:`physics.lineofsight.splat_image_rayleigh`: that lattice, blur 0.6 of it)."""
    return render_rayleigh(grids, cam, lattice_m=lattice_m, subdivision=1, blur_m=0.6 * lattice_m)


def fisheye_brightest_pixel(params) -> tuple[float, float]:
    """(x, y) of the brightest pixel of a coarse 240×135 all-sky image, in pixels of the frame."""
    coarse = with_overrides(params, {"grid.voxel_size_m": 2000.0})
    grids, _ = physics_bake.bake_grids(coarse, workers=1)
    lum = (fisheye_image(grids, fisheye_frame(240, 135), 2000.0) @ rgb_weights()).sum(axis=2)
    row, col = np.unravel_index(int(np.argmax(lum)), lum.shape)
    return (col + 0.5) * WIDTH / 240, (row + 0.5) * HEIGHT / 135


def fisheye_tile_camera(centre_px: tuple[float, float], tile: tuple[int, int]) -> TileCamera:
    """``tile`` pixels of the all-sky frame (``WIDTH`` × ``HEIGHT``) around ``centre_px``: imaged
    through the whole frame's equisolid projection and cropped (each pixel's own anisotropy off the
    axis), its bakes' View the cone around the tile's centre ray holding every ray of its border."""
    frame = fisheye_frame(WIDTH, HEIGHT)
    x0 = int(min(max(round(centre_px[0] - 0.5 * tile[0]), 0), WIDTH - tile[0]))
    y0 = int(min(max(round(centre_px[1] - 0.5 * tile[1]), 0), HEIGHT - tile[1]))
    centre = fisheye_directions(frame, np.array([x0 + 0.5 * tile[0]]), np.array([y0 + 0.5 * tile[1]]))[0]
    edge_x, edge_y = np.linspace(x0, x0 + tile[0], 65), np.linspace(y0, y0 + tile[1], 65)
    px = np.concatenate([edge_x, edge_x, np.full(65, x0), np.full(65, x0 + tile[0])])
    py = np.concatenate([np.full(65, y0), np.full(65, y0 + tile[1]), edge_y, edge_y])
    border = fisheye_directions(frame, px, py)
    axes = View(CAMERA_M, centre, frame._basis[1], 0.0, 0.0, 0.0)
    depth = border @ axes.forward
    half_x = float(np.max(np.abs(border @ axes.right) / depth))
    half_y = float(np.max(np.abs(border @ axes.up) / depth))
    view = View(CAMERA_M, centre, axes.up, half_x, half_y, MARGIN_M)

    def image(grids, lattice_m: float) -> np.ndarray:
        return fisheye_image(grids, frame, lattice_m)[y0 : y0 + tile[1], x0 : x0 + tile[0]]

    cam = TileCamera(view, image)
    cam.box = (x0, y0)
    return cam


def tile_image(
    params, stream: int, cam: TileCamera, tile, lattice_m: float, memory_limit_mb: float = DEFAULT_MEMORY_LIMIT_MB
) -> np.ndarray:
    # One process: the stream switch patches this process's spawn keys, which workers do not see.
    with with_stream(stream):
        grids, _ = physics_bake.bake_grids(params, view=cam.view, workers=1, memory_limit_mb=memory_limit_mb)
    return cam.image(grids, lattice_m) @ rgb_weights()


_CHILD = """
import json, sys, tempfile, time
try:  # Linux: the peak RSS carried over from the forked bench process is reset, so this is the bake's own
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
except OSError:
    pass
sys.path.insert(0, sys.argv[1])


def _hwm_mb():
    # getrusage keeps the forked parent's peak across exec; VmHWM was reset above.
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1e3
    except OSError:
        return None


from pathlib import Path
from physics import bake
from physics.params import AuroraParams
from physics.voxels import GridMemoryError
params = AuroraParams.from_dict(json.loads(sys.argv[2]))
limit = float(sys.argv[3])
with tempfile.TemporaryDirectory() as folder:
    start, cpu = time.perf_counter(), time.process_time()
    try:
        stats = bake.bake(params, Path(folder) / "a.vdb", memory_limit_mb=limit)
        out = {"seconds": time.perf_counter() - start, "bake_cpu_s": time.process_time() - cpu,
               "worker_cpu_s": stats["seconds"].get("worker_cpu", []), "write_s": stats["seconds"]["write"],
               "peak_rss_mb": (_hwm_mb() or stats["peak_rss_mb"] or 0.0) + stats["workers_peak_rss_mb"],
               "points": stats["points"], "workers": stats["workers"], "grid_mb": stats["grid_capacity_mb"],
               "grid_used_mb": stats["grid_used_mb"]}
    except GridMemoryError as error:
        out = {"refused": str(error), "seconds": time.perf_counter() - start}
out["memory_limit_mb"] = limit
print(json.dumps(out))
"""


FRAMES = REPO / "bench" / "results" / "converge_frames.json"
"""Full-frame bake figures by parameter hash, kept between runs (``--fresh-frames`` re-measures)."""


def full_frame_bake(params, fresh: bool = False) -> dict:
    """``bake`` of the whole frame in a fresh process: seconds, CPU, peak RSS (MB), or refused."""
    cache = json.loads(FRAMES.read_text(encoding="utf-8")) if FRAMES.is_file() else {}
    key = params.parameter_hash()
    if key in cache and not ((fresh or FRESH_FRAMES) and key not in _MEASURED):
        return cache[key]
    result = subprocess.run(
        [sys.executable, "-c", _CHILD, str(REPO), json.dumps(params.to_dict()), repr(FRAME_MEMORY_MB)],
        capture_output=True,
        text=True,
        check=True,
    )
    cache[key] = json.loads(result.stdout.strip().splitlines()[-1])
    _MEASURED.add(key)
    FRAMES.parent.mkdir(exist_ok=True)
    FRAMES.write_text(json.dumps(cache, indent=1, sort_keys=True), encoding="utf-8")
    return cache[key]


def _grid(size: float, along: float) -> dict:
    """The overrides of a voxel row: cubic (along 1) or field-aligned."""
    return {"grid.voxel_size_m": size} | ({"grid.along_field": along} if along > 1.0 else {})


FRAME_MEMORY_MB = DEFAULT_MEMORY_LIMIT_MB
"""Grid memory limit of the full-frame bakes (``--frame-memory-mb``; the bake's default): a lower one
keeps a measurement on a shared machine from holding gigabytes (the process peaked at ~2.3x its grids
until 2026-12-25; with the draining write bench/camera_fit.py measured 2174 MB at 1409 MB of grids)."""

FINEST_VOXEL_M: float | None = None
"""``--finest-voxel-m``: the camera's voxel floor (``physics.camera.VOXEL_BOUNDS_M``'s lower bound,
100 m) lowered for the rows and the reference, to see what a finer camera voxel would give where the
floor holds it (the corona at 1920 px); ``None``: the product's floor. Such entries are recorded apart."""

FRESH_FRAMES = False
"""Re-measure full-frame bakes already in :data:`FRAMES` (``--fresh-frames``), once per run."""
_MEASURED: set[str] = set()


@contextlib.contextmanager
def lateral_rule_nodes():
    """``physics.beams.nodes_per_step`` from the lateral spread alone (1, 2 or 4 nodes; the beams'
    spacing ignored): for the reference bakes. At 1/6 footprint the sparse rule gives rays its 64
    nodes, whose Gaussian tails light the whole lateral cylinder of every beam: the corona's reference
    tile passed the 2 GB grid limit (over a million 400 m blocks). Nodes only sample each beam's
    lateral spread (every count is unbiased), so the reference's image is the same in expectation;
    its beam noise is removed with its two streams."""
    original = physics_beams.nodes_per_step
    physics_beams.nodes_per_step = lambda L, dt, cone, voxel, spacing=None: original(L, dt, cone, voxel)
    try:
        yield
    finally:
        physics_beams.nodes_per_step = original


REFERENCES = ("aligned", "cubic")
"""The reference of the voxel rows (``--reference``): *aligned* (the default since 2026-12-24), voxels
of 1/6 footprint across the field and :data:`REFERENCE_ALONG_FIELD` times that along it, walking the
camera default's nodes per step (:func:`camera_nodes`); *cubic*, cubic voxels of 1/6 footprint
walking the lateral rule's (:func:`lateral_rule_nodes`)."""
REFERENCE_ALONG_FIELD = 4.0
"""Along-field edge of the aligned reference in cross-field edges (``--reference-along-field``): 2/3
footprint, 4x finer along B than the camera default's 2.7 footprints (whose along-field edge measured
no error at 1/3 footprint across, this section's earlier records). The corona at 1920 px takes 16: its
reference of 32 m × 4 passed the 2 GB grid limit on its tile, and its error lies across the field (the
same at 1×, 4× and 8× along B at 100 m)."""

TILE_MEMORY_MB: float = DEFAULT_MEMORY_LIMIT_MB
"""Grid memory limit of the voxel rows' tile bakes (``--tile-memory-mb``; the reference keeps the
bake's default): a row past it is recorded as refused on the tile instead of ending the preset's
study, and a fine cubic row stops before it holds gigabytes on a shared machine."""


@contextlib.contextmanager
def camera_nodes(voxel_m: float):
    """``physics.beams.nodes_per_step`` as at ``voxel_m`` (the camera default's), whatever the bake's
    voxel: for the aligned reference. The walk's points depend on the voxels through the nodes alone
    (the same nodes and stream give the same points, bit for bit), so the reference and the camera
    default's bake of one stream walk the same points and their difference holds the voxels' error
    without the beams' noise, which swamped the corona's earlier estimate (the cubic reference at
    the lateral rule's 4 nodes, 6.8 % beam noise, against the camera default's 38-40 nodes, 1.5 %)."""
    original = physics_beams.nodes_per_step
    physics_beams.nodes_per_step = lambda L, dt, cone, voxel, spacing=None: original(L, dt, cone, voxel_m, spacing)
    try:
        yield
    finally:
        physics_beams.nodes_per_step = original


def study(
    preset: str,
    tile: tuple[int, int],
    per_points: list[int],
    voxel_per_point: int,
    log,
    aligned: list[tuple[float, float]] | None = None,
    camera: str = "perspective",
    reference_kind: str = "aligned",
) -> dict:
    base = load_preset(preset)
    pitch = PITCH_DEG.get(preset, 24.0)
    if FINEST_VOXEL_M is not None:  # the camera's voxel floor lowered: its rows and reference follow
        voxel_size_for_camera = functools.partial(_CAMERA_VOXEL, bounds=(FINEST_VOXEL_M, VOXEL_BOUNDS_M[1]))
    else:
        voxel_size_for_camera = _CAMERA_VOXEL
    if camera == "fisheye":
        angle = fisheye_pixel_angle_rad(FISHEYE_LENS_MM, SENSOR_MM, WIDTH)
    else:
        angle = pixel_angle_rad(LENS_MM, SENSOR_MM, WIDTH)
    footprint = nearest_emission_distance_m(base, CAMERA_M) * angle
    # Cubic rows from the third-of-a-footprint voxel (the earlier camera rule), reference half of it.
    third = voxel_size_for_camera(base, CAMERA_M, angle, pixels_per_voxel=1.0 / 3.0)
    reference = third / 2.0
    aligned = aligned or [(DEFAULT_PIXELS_PER_VOXEL, None)]
    # An along_field of None: the camera's own for that row's voxel (physics.camera.along_field_for_voxel).
    aligned = [
        (k, a if a is not None else along_field_for_voxel(voxel_size_for_camera(base, CAMERA_M, angle, k)))
        for k, a in aligned
    ]
    # The camera default (first aligned row): what make render and voxel_auto bake.
    camera_voxel = voxel_size_for_camera(base, CAMERA_M, angle, pixels_per_voxel=aligned[0][0])
    camera_along = aligned[0][1]
    if camera == "fisheye":
        centre_px = fisheye_brightest_pixel(base)
        cam = fisheye_tile_camera(centre_px, tile)
        direction = cam.view.forward
    else:
        direction = brightest_direction(base, pitch)
        cam = tile_camera(direction, tile)
    lattice = footprint
    rows = [(size, 1.0) for size in sorted({base.grid.voxel_size_m, 4 * third, 2 * third, third}, reverse=True)]
    rows += [(voxel_size_for_camera(base, CAMERA_M, angle, pixels_per_voxel=k), a) for k, a in aligned]
    rows = list(dict.fromkeys(rows))
    out = {
        "preset": preset,
        "camera": camera,
        **({"finest_voxel_m": FINEST_VOXEL_M} if FINEST_VOXEL_M is not None else {}),
        "width": WIDTH,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "pitch_deg": pitch if camera == "perspective" else 90.0,
        "footprint_m": footprint,
        "camera_voxel_m": camera_voxel,
        "camera_along_field": camera_along,
        "reference_m": reference,
        "reference_along_field": REFERENCE_ALONG_FIELD if reference_kind == "aligned" else 1.0,
        "reference_nodes": "camera default" if reference_kind == "aligned" else "lateral spread",
        "tile_px": list(tile),
        "tile_direction": direction.tolist(),
        **({"tile_origin_px": list(cam.box)} if camera == "fisheye" else {}),
        "voxel": [],
        "beams": [],
    }

    def images(size, per_point, along=1.0, memory_limit_mb=DEFAULT_MEMORY_LIMIT_MB):
        p = with_overrides(base, _grid(size, along) | {"beams.per_point": per_point})
        t0 = time.perf_counter()
        pair = [tile_image(p, s, cam, tile, lattice, memory_limit_mb) for s in (0, 1)]
        log(
            f"  {preset}: {size:.0f} m x {along:g} along B, {per_point} beams/point imaged in "
            f"{time.perf_counter() - t0:.0f} s"
        )
        return pair

    if reference_kind == "aligned":
        with camera_nodes(camera_voxel):
            ref = images(reference, voxel_per_point, REFERENCE_ALONG_FIELD)
    else:
        with lateral_rule_nodes():
            ref = images(reference, voxel_per_point)
    camera_pair = None
    for size, along in rows:
        try:
            pair = images(size, voxel_per_point, along, TILE_MEMORY_MB)
        except GridMemoryError as error:  # recorded as refused on the tile; the other rows go on
            log(f"    {size:.0f} m x {along:g} along B refused on the tile: {error}")
            out["voxel"].append(
                {
                    "voxel_m": size,
                    "along_field": along,
                    "edge_per_footprint": size / footprint,
                    "tile_refused": str(error),
                    "tile_memory_mb": TILE_MEMORY_MB,
                    "per_point": voxel_per_point,
                    "frame": {},
                }
            )
            continue
        if (size, along) == (camera_voxel, camera_along):
            camera_pair = pair
        error, se = voxel_error(pair, ref)
        frame = full_frame_bake(with_overrides(base, _grid(size, along)))
        out["voxel"].append(
            {
                "voxel_m": size,
                "along_field": along,
                "edge_per_footprint": size / footprint,
                "voxel_error": error,
                "voxel_error_se": se,
                "beam_noise": beam_noise(pair),
                "per_point": voxel_per_point,
                "frame": frame,
            }
        )
        log(f"    voxel error {error:.2%} ± {se:.2%}, frame bake {frame}")
    for per_point in per_points:
        pair = camera_pair if per_point == voxel_per_point else images(camera_voxel, per_point, camera_along)
        frame = full_frame_bake(
            with_overrides(base, _grid(camera_voxel, camera_along) | {"beams.per_point": per_point})
        )
        out["beams"].append(
            {
                "per_point": per_point,
                "voxel_m": camera_voxel,
                "along_field": camera_along,
                "beam_noise": beam_noise(pair),
                "frame": frame,
            }
        )
        log(f"    {per_point} beams/point: beam noise {beam_noise(pair):.1%}, frame bake {frame}")
    return out


def _refused_text(frame: dict) -> str:
    return f"refused (grids > {frame.get('memory_limit_mb', DEFAULT_MEMORY_LIMIT_MB) / 1024:g} GB)"


def _frame_text(frame: dict) -> tuple[str, str]:
    if "refused" in frame:
        return _refused_text(frame), "—"
    return f"{frame['seconds']:.1f}", f"{frame['peak_rss_mb']:.0f}"


def _goal(goal: dict) -> str:
    """The goal's verdict, criterion by criterion, from the camera default's rows."""
    row = next(
        (
            v
            for v in goal["voxel"]
            if v["voxel_m"] == goal["camera_voxel_m"]
            and v.get("along_field", 1.0) == goal.get("camera_along_field", 1.0)
        ),
        None,
    )
    best = min(goal["beams"], key=lambda b: b["beam_noise"])
    checks = []
    if row is not None:
        frame = row["frame"]
        checks.append((f"voxel error {row['voxel_error']:.2%} ≤ 2 %", row["voxel_error"] <= 0.02))
        if "refused" in frame:
            checks.append((f"full-frame bake {_refused_text(frame)}", False))
        else:
            checks.append((f"bake {frame['seconds']:.1f} s ≤ 10 s", frame["seconds"] <= 10.0))
            checks.append((f"peak {frame['peak_rss_mb']:.0f} MB ≤ 2048 MB", frame["peak_rss_mb"] <= 2048.0))
    checks.append(
        (f"beam noise {best['beam_noise']:.1%} (at {best['per_point']} beams/point) ≤ 2 %", best["beam_noise"] <= 0.02)
    )
    along = goal.get("camera_along_field", 1.0)
    text = "; ".join(f"{what}: {'met' if ok else 'not met'}" for what, ok in checks)
    verdict = "met" if all(ok for _, ok in checks) else "not met"
    return (
        f"Goal (default preset, 960×540): beam noise ≤ 2 % and voxel error ≤ 2 % in ≤ 10 s and ≤ 2 GB.\n"
        f"At the camera default ({goal['camera_voxel_m']:.0f} m voxels, {along:g}× along B): {text}. "
        f"**Goal {verdict}.**" + _moonshot(row)
    )


def _moonshot(row: dict | None) -> str:
    """The issue's moonshot (≤ 3 s) against the camera default's full-frame bake: where it lands, and
    the floor its CPU seconds set on this machine's 2 cores (every core busy the whole bake)."""
    frame = (row or {}).get("frame", {})
    if "seconds" not in frame or "bake_cpu_s" not in frame or "worker_cpu_s" not in frame:
        return ""
    workers = frame["worker_cpu_s"]
    cpu = frame["bake_cpu_s"] + sum(workers)
    return (
        f"\n\nMoonshot (≤ 3 s): {frame['seconds']:.1f} s, **not met**"
        if frame["seconds"] > 3.0
        else f"\n\nMoonshot (≤ 3 s): {frame['seconds']:.1f} s, **met**"
    ) + (
        f". Its CPU: the bake process {frame['bake_cpu_s']:.2f} s (merge, statistics, prune thresholds and the "
        f".vdb write, {frame['write_s']:.2f} s of the wall time) and the workers' walk, light and deposit "
        f"{' + '.join(f'{w:.2f}' for w in workers)} s, {cpu:.1f} s in all: on 2 cores no bake of this work ends "
        f"before {cpu / 2:.1f} s, and OpenVDB's copy and write hold Python's lock (one core) while the workers "
        "are idle."
    )


def markdown(results: list[dict]) -> str:
    parts = [
        f"""{MARK_BEGIN}
## Convergence at the `make render` picture (960×540)

Regenerate with `make bench-converge` (`bench/converge.py`; results in
`bench/results/converge.json`). Each preset seen by the `make render` camera (16 mm on 36 mm,
960×540; pitch 24°, 80° for the overhead corona), imaged without render noise on a tile of the
frame around its brightest direction (the full frame at these voxels does not fit in memory;
the tile's bakes deposit only the light it sees). **Beam noise**: one beam stream's own relative
L2 noise (two independent streams). **Voxel error**: systematic relative L2 difference from a
finer reference, beam noise removed (± jackknife): since 2026-12-24 (`--reference aligned`) voxels
of 1/6 footprint across the field and 2/3 along it, walking the camera default's nodes per step,
so that the reference and the camera default's bake of one stream walk the same points (their
difference then holds the voxels' error alone); entries said "cubic reference" have cubic voxels
of 1/6 footprint walking the lateral spread's nodes (at most 4: the beams' sparse rule would light
> 2 GB of blocks there; or, where said, the bakes' own), whose own beam noise swamped small voxel
errors. Rows with "× B"
are field-aligned grids (`grid.along_field`: voxels that many times longer along the magnetic
field), the first of them the camera default (`physics.camera`, what `make render` and *Voxel
Size from Camera* bake). **Bake s / MB**: the full frame's `physics.bake.bake` with its .vdb
write, in a fresh process (peak RSS of the bake and its largest worker); taken on this 2-core
machine with the load average given per preset (other sessions' work inflates the seconds).
Entries marked *all-sky fisheye* (`--camera fisheye`) see the preset through the Scene panel's
all-sky camera instead (equisolid 180°, looking up; render.py's default for the corona): footprint
and camera default from its pixel (`physics.camera.fisheye_pixel_angle_rad`), the tile cropped
from the whole frame's equisolid image around its brightest pixel, its bakes' view the cone of
the tile's rays.
"""
    ]
    for r in results:
        if "failed" in r:
            parts.append(f"**{r['preset']}**: not measured on a {r.get('tile', 'tile')}: {r['failed']}\n")
            continue
        when = f", {r['date']}, load {r['load_average_1min']}" if "date" in r else ""
        if "reference_nodes" not in r:  # recorded before the reference took the lateral rule's nodes
            when += ", the reference at the bakes' own nodes per step"
        camera = (
            f"camera default {r['camera_voxel_m']:.0f} m × {r['camera_along_field']:g} along B"
            if "camera_along_field" in r
            else f"camera voxel {r['camera_voxel_m']:.0f} m (the earlier cubic 1/3-footprint rule; not re-run)"
        )
        name = r["preset"] + (", all-sky fisheye" if r.get("camera") == "fisheye" else "")
        width = r.get("width", WIDTH_DEFAULT)
        if width != WIDTH_DEFAULT:
            name += f", {width}×{width * 9 // 16} frame"
        if r.get("finest_voxel_m") is not None:
            name += (
                f", the camera's voxel floor lowered to {r['finest_voxel_m']:g} m (`--finest-voxel-m`; "
                f"the product's is {physics_beams.FINEST_CAMERA_VOXEL_M:g} m)"
            )
        if "tile_origin_px" in r:
            name += f" (tile at pixel {r['tile_origin_px'][0]}, {r['tile_origin_px'][1]} of {width}×{width * 9 // 16})"
        parts.append(f"""**{name}** (tile {r["tile_px"][0]}×{r["tile_px"][1]} px, nearest footprint
{r["footprint_m"]:.0f} m, {camera},
reference {_reference_text(r)}{when})

| voxel m | edge / footprint | voxel error | beam noise ({r["voxel"][0]["per_point"]} beams/point) | bake s | write s | peak MB |
|---|---|---|---|---|---|---|""")
        for v in r["voxel"]:
            along = v.get("along_field", 1.0)
            name = f"{v['voxel_m']:.0f} × {along:g} B" if along > 1.0 else f"{v['voxel_m']:.0f}"
            if "tile_refused" in v:
                parts.append(
                    f"| {name} | {v['edge_per_footprint']:.2f} | refused on the tile (grids > "
                    f"{v['tile_memory_mb']:g} MB) | — | — | — | — |"
                )
                continue
            s, mb = _frame_text(v["frame"])
            write = f"{v['frame']['write_s']:.1f}" if "write_s" in v["frame"] else "—"
            parts.append(
                f"| {name} | {v['edge_per_footprint']:.2f} | {v['voxel_error']:.2%} ± "
                f"{v['voxel_error_se']:.2%} | {v['beam_noise']:.1%} | {s} | {write} | {mb} |"
            )
        parts.append("\n| beams / point (camera default) | beam noise | bake s | peak MB |\n|---|---|---|---|")
        for b in r["beams"]:
            s, mb = _frame_text(b["frame"])
            parts.append(f"| {b['per_point']} | {b['beam_noise']:.1%} | {s} | {mb} |")
        parts.append("")
    parts.append(_goal(results[0]) if "failed" not in results[0] else "Goal: the default preset was not measured.")
    parts.append(f"""
![convergence](converge.png)
{MARK_END}""")
    return "\n".join(parts)


def _reference_text(r: dict) -> str:
    if r.get("reference_nodes") == "camera default":
        return f"{r['reference_m']:.0f} m × {r['reference_along_field']:g} along B at the camera default's nodes"
    return f"{r['reference_m']:.0f} m, cubic reference"


def _entry_name(r: dict) -> str:
    width = r.get("width", WIDTH_DEFAULT)
    return (
        r["preset"]
        + (" (fisheye)" if r.get("camera") == "fisheye" else "")
        + (f" ({width} px)" if width != WIDTH_DEFAULT else "")
        + (f" (floor {r['finest_voxel_m']:g} m)" if r.get("finest_voxel_m") is not None else "")
    )


def _entry_key(r: dict) -> tuple[str, str, int, float | None]:
    """An entry's preset, camera, frame width and voxel floor (entries recorded before the fisheye's
    are perspective, before ``--width`` at the ``make render`` frame's 960 px; ``None``: the
    camera's own floor, entries before ``--finest-voxel-m`` included)."""
    return r["preset"], r.get("camera", "perspective"), int(r.get("width", WIDTH_DEFAULT)), r.get("finest_voxel_m")


def _minor_label(value: float, _position: int) -> str:
    """Label the 2 and 5 minor ticks of a decade only: every minor label crowds the axis."""
    mantissa = round(value / 10 ** np.floor(np.log10(value)))
    return f"{value:g}" if mantissa in (2, 5) else ""


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for index, r in enumerate(r for r in results if "failed" not in r):
        colour = f"C{index}"
        for aligned, style, label in ((False, "o-", "cubic"), (True, "s--", "field-aligned")):
            v = [
                x
                for x in r["voxel"]
                if "tile_refused" not in x
                and "refused" not in x["frame"]
                and (x.get("along_field", 1.0) > 1.0) == aligned
            ]
            if v:
                axes[0].loglog(
                    [x["frame"]["seconds"] for x in v],
                    [max(x["voxel_error"], 1e-4) for x in v],
                    style,
                    color=colour,
                    label=f"{_entry_name(r)} ({label})",
                )
        # The camera voxel's full-frame bakes are refused (> 2 GB): beam noise against beams instead.
        axes[1].loglog(
            [x["per_point"] for x in r["beams"]],
            [x["beam_noise"] for x in r["beams"]],
            "o-",
            color=colour,
            label=_entry_name(r),
        )
    for ax, title in zip(axes, ("voxel error (per voxel size)", "beam noise at the camera voxel")):
        ax.axhline(0.02, color="grey", lw=0.8, ls="--")
        ax.set_title(title)
        ax.legend(fontsize=7, framealpha=0.6)  # many entries: small, and the data shows through
    for ax in axes:  # plain numbers on the log axes (the default minor labels overlap: 2×10⁰ 3×10⁰ …)
        ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(_minor_label))
    axes[0].set_xlabel("full-frame bake s (2 cores, under load)")
    axes[1].set_xlabel("beams per start point")
    axes[0].set_ylabel("relative L2")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    global FRESH_FRAMES, FRAME_MEMORY_MB, WIDTH, HEIGHT, FINEST_VOXEL_M, REFERENCE_ALONG_FIELD, TILE_MEMORY_MB
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", default="folded_curtain,rayed_arc,corona")
    parser.add_argument("--tile", default="64x36")
    parser.add_argument("--per-point", default="1,2", help="beams per start point for the beam-noise rows")
    parser.add_argument("--voxel-per-point", type=int, default=1)
    parser.add_argument(
        "--aligned",
        default=f"{DEFAULT_PIXELS_PER_VOXEL!r}xc,{1 / 3!r}x8.0",
        help="field-aligned rows, cross-field edge in footprints x along_field (the first: the camera default; "
        "along_field c: the camera's own, physics.camera.along_field_for_voxel)",
    )
    parser.add_argument(
        "--camera",
        choices=CAMERAS,
        default="perspective",
        help="the make render camera (default), or the all-sky fisheye render.py uses for overhead forms",
    )
    parser.add_argument(
        "--reference",
        choices=REFERENCES,
        default="aligned",
        help="the voxel rows' reference: field-aligned at the camera default's nodes (default), or cubic",
    )
    parser.add_argument(
        "--width", type=int, default=WIDTH_DEFAULT, help="frame width in pixels (height 9/16 of it; default 960)"
    )
    parser.add_argument(
        "--finest-voxel-m",
        type=float,
        default=None,
        help="lower the camera's voxel floor (100 m) for the rows and the reference; recorded as its own entry",
    )
    parser.add_argument(
        "--reference-along-field",
        type=float,
        default=REFERENCE_ALONG_FIELD,
        help=f"along-field edge of the aligned reference in cross-field edges (default {REFERENCE_ALONG_FIELD:g})",
    )
    parser.add_argument(
        "--tile-memory-mb",
        type=float,
        default=DEFAULT_MEMORY_LIMIT_MB,
        help="grid memory limit of the voxel rows' tile bakes: past it a row is recorded as refused on the tile",
    )
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--fresh-frames", action="store_true", help="re-measure cached full-frame bakes")
    parser.add_argument(
        "--frame-memory-mb",
        type=float,
        default=DEFAULT_MEMORY_LIMIT_MB,
        help="grid memory limit of the full-frame bakes (default: the bake's own)",
    )
    parser.add_argument(
        "--doc-only", action="store_true", help="regenerate the docs section and plot from the recorded JSON"
    )
    args = parser.parse_args(argv)
    if args.width < 16:
        parser.error(f"--width = {args.width} is out of range; valid range [16, inf)")
    WIDTH, HEIGHT = args.width, args.width * 9 // 16
    FRESH_FRAMES = args.fresh_frames
    if args.finest_voxel_m is not None and not (0.0 < args.finest_voxel_m <= VOXEL_BOUNDS_M[0]):
        parser.error(
            f"--finest-voxel-m = {args.finest_voxel_m:g} is out of range; valid range (0, {VOXEL_BOUNDS_M[0]:g}]"
        )
    FINEST_VOXEL_M = args.finest_voxel_m
    FRAME_MEMORY_MB = args.frame_memory_mb
    from physics.voxels import MAX_ALONG_FIELD

    if not 1.0 <= args.reference_along_field <= MAX_ALONG_FIELD:
        parser.error(
            f"--reference-along-field = {args.reference_along_field:g} is out of range; valid range [1, {MAX_ALONG_FIELD:g}]"
        )
    if not (math.isfinite(args.tile_memory_mb) and args.tile_memory_mb > 0):
        parser.error(f"--tile-memory-mb = {args.tile_memory_mb:g} is out of range; valid range (0, inf)")
    REFERENCE_ALONG_FIELD, TILE_MEMORY_MB = args.reference_along_field, args.tile_memory_mb
    tile = tuple(int(v) for v in args.tile.lower().split("x"))

    def log(text):
        print(text, flush=True)

    if args.doc_only:
        results = json.loads(RESULTS.read_text(encoding="utf-8"))
        _write_docs(markdown(results), results)
        return 0
    results = []
    for preset in args.presets.split(","):
        try:
            aligned = [
                (float(k), None if a == "c" else float(a))
                for k, a in (item.split("x") for item in args.aligned.split(",") if item)
            ]
            per_points = [int(v) for v in args.per_point.split(",")]
            results.append(
                study(preset, tile, per_points, args.voxel_per_point, log, aligned, args.camera, args.reference)
            )
        except (ValueError, MemoryError) as error:  # the grids' memory guard: report it, keep the others
            log(f"  {preset}: not measured, {error}")
            results.append({"preset": preset, "camera": args.camera, "failed": str(error)})
    text = markdown(results)
    print(text)
    if args.write:
        RESULTS.parent.mkdir(exist_ok=True)
        # Presets not run this time keep their previous entries (each records its date and load).
        previous = json.loads(RESULTS.read_text(encoding="utf-8")) if RESULTS.is_file() else []
        # An entry is a preset seen by one camera at one frame width; the default preset's perspective
        # entry at the make render frame's width stays first (the goal's), the other widths follow, widest first.
        ran = {_entry_key(r) for r in results}
        merged = {_entry_key(r): r for r in previous if _entry_key(r) not in ran} | {_entry_key(r): r for r in results}
        widths = sorted({key[2] for key in merged} | {WIDTH_DEFAULT}, key=lambda w: (w != WIDTH_DEFAULT, -w))
        floors = sorted({key[3] for key in merged}, key=lambda f: (f is not None, f or 0.0))
        order = [
            (p, c, w, f)
            for w in widths
            for f in floors
            for p in ("folded_curtain", "rayed_arc", "corona")
            for c in CAMERAS
        ]
        results = sorted(merged.values(), key=lambda r: order.index(_entry_key(r)) if _entry_key(r) in order else 99)
        text = markdown(results)
        RESULTS.write_text(json.dumps(results, indent=1), encoding="utf-8")
        _write_docs(text, results)
        print(f"wrote {RESULTS}")
    return 0


def _write_docs(text: str, results: list[dict]) -> None:
    """The section between the markers of docs/performance.md, and docs/converge.png."""
    doc = REPO / "docs" / "performance.md"
    body = doc.read_text(encoding="utf-8")
    if MARK_BEGIN in body:
        body = body[: body.index(MARK_BEGIN)] + text + body[body.index(MARK_END) + len(MARK_END) :]
    else:
        body = body.rstrip("\n") + "\n\n" + text + "\n"
    doc.write_text(body, encoding="utf-8")
    plot(results, REPO / "docs" / "converge.png")
    print(f"wrote {doc}, docs/converge.png")


if __name__ == "__main__":
    sys.exit(main())
