# SPDX-License-Identifier: GPL-3.0-or-later
"""The bundled form presets (presets/*.toml, seed §2.3): they load, validate and simulate
fast; each is the form it claims (geometry checked on start points and emission points,
without voxelizing); corona rays converge on the magnetic zenith by perspective alone; a
malformed preset gives a clear message (that it leaves the others loadable is tested through
the add-on's own listing, tests/blender/test_artist_workflow.py).

Frame: observer at the origin, +x east, +y north, +z up (km on the tangent plane in the
presets, metres in the physics).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from physics.beams import count_beams, plan, simulate
from physics.deposition import deposition_profile
from physics.frame import field_direction
from physics.params import PRESETS_DIR, AuroraParams, available_presets, load_preset
from physics.resolve import field_angles
from physics.sheets import build_sheets

# Form of each bundled preset: what the checks below expect of it.
RAYED = {"rayed_band", "rays", "corona", "drapery"}  # made of rays only
HOMOGENEOUS = {
    "homogeneous_arc",
    "homogeneous_band",
    "arc_system",
    "diffuse_patch",
    "folded_curtain",
    "pulsating_patches",
}
PATCHES = {"pulsating_patches"}  # separate patches (gaps between them), some off at time 0
MIXED = {"rayed_arc", "drifting_arc"}  # a homogeneous base sheet (index 0) and its rays (index 1)
OVERHEAD = {"corona"}
FORMS = RAYED | HOMOGENEOUS | MIXED

MAX_POINTS = 2_000_000  # "keep deflection points under ~2 M": fast bakes at the default quality
MZ_ALTITUDE_KM = 110.0  # peak emission height, where the corona is checked

# Camera of the north-looking checks: at the origin, pitched 24 deg, 16 mm lens on a
# 36 x 24 mm sensor.
PITCH_DEG = 24.0
HALF_FOV_X = math.atan(18.0 / 16.0)
HALF_FOV_Y = math.atan(12.0 / 16.0)


def _collect(params: AuroraParams) -> dict[str, np.ndarray]:
    chunks = list(simulate(params))
    return {f: np.concatenate([getattr(c, f) for c in chunks]) for f in ("position", "altitude", "beam_id", "power")}


@pytest.fixture(scope="module")
def points():
    """Emission points of every bundled preset (simulated once per test module)."""
    cache: dict[str, dict[str, np.ndarray]] = {}

    def get(name: str) -> dict[str, np.ndarray]:
        if name not in cache:
            cache[name] = _collect(load_preset(name))
        return cache[name]

    return get


def _layer_spacing_km(sheet) -> float:
    """Mean distance between consecutive start points of one layer, km (lambda / n)."""
    return sheet.wavelength_km / sheet.points_per_wave


def _mz_hat(params: AuroraParams) -> np.ndarray:
    """Unit vector to the magnetic zenith (the up-field direction -B)."""
    return -field_direction(*field_angles(params.field))


# -- every preset --------------------------------------------------------------------


def test_every_form_of_the_seed_has_a_preset():
    assert FORMS <= set(available_presets())
    assert set(available_presets()) <= FORMS, "classify new presets in FORMS above"


@pytest.mark.parametrize("name", available_presets())
def test_preset_loads_validates_and_documents_itself(name):
    path = PRESETS_DIR / f"{name}.toml"
    p = load_preset(name)
    assert isinstance(p, AuroraParams)
    assert load_preset(path) == p
    assert AuroraParams.from_dict(p.to_dict()) == p  # validates again from plain data
    header = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        header.append(line)
    text = "\n".join(header)
    assert len(header) >= 3 and "Units" in text and "km" in text, f"{name}: comment header (form, units)"
    if name != "folded_curtain":
        assert "§2.3" in text, f"{name}: header names the seed section"


@pytest.mark.parametrize("name", available_presets())
def test_preset_is_physically_plausible(name):
    p = load_preset(name)
    assert p.grid.voxel_size_m == 1000.0
    assert 2.0 <= p.beams.loss_cone_deg <= 3.0 or name in RAYED | MIXED
    for s in p.sheets:
        assert 1.0 <= s.energy_kev <= 20.0
        assert 0.5 <= s.energy_flux <= 100.0
        assert 95.0 <= s.bottom_km <= 115.0 and 170.0 <= s.top_km <= 330.0
        assert s.phase_shift_deg <= 63.0


@pytest.mark.parametrize("name", available_presets())
def test_preset_simulates_fast_and_where_it_should(name, points):
    p = load_preset(name)
    pts = points(name)
    # The expected walk deposits each deflection point as its sheet's nodes (physics.beams.nodes_per_step).
    _, plans = plan(p)
    sheet_of = np.searchsorted([sp.beam_offset for sp in plans], pts["beam_id"], side="right") - 1
    deflections = sum(np.count_nonzero(sheet_of == i) / sp.nodes for i, sp in enumerate(plans))
    assert 10_000 <= deflections <= MAX_POINTS
    assert np.unique(pts["beam_id"]).size == count_beams(p)
    assert np.isfinite(pts["position"]).all()
    h = pts["altitude"] / 1e3
    assert 85.0 <= h.min() and h.max() <= 345.0
    low = pts["position"][(h > 100.0) & (h < 150.0)] / 1e3
    if name in OVERHEAD:
        return
    # Non-overhead forms: 100-300 km north, framed by a camera at the origin looking north.
    assert 100.0 <= low[:, 1].min() and low[:, 1].max() <= 300.0
    # Long sheets run out of the 14 mm frame (ends >= 52 deg off north: issue 12), but no farther
    # than 60-65 deg, where their light would be baked for nothing.
    assert np.abs(low[:, 0]).max() <= 1.05 * low[:, 1].max() * math.tan(math.radians(62.0))
    q = pts["position"]
    pitch = math.radians(PITCH_DEG)
    fwd = np.array([0.0, math.cos(pitch), math.sin(pitch)])
    up = np.array([0.0, -math.sin(pitch), math.cos(pitch)])
    z = q @ fwd
    ax = np.arctan2(q[:, 0], z)
    ay = np.arctan2(q @ up, z)
    inside = (z > 0) & (np.abs(ax) < HALF_FOV_X) & (np.abs(ay) < HALF_FOV_Y)
    assert inside.mean() >= 0.5, f"{name}: {inside.mean():.2f} of the emission in frame"


# -- forms are distinct --------------------------------------------------------------


def test_rays_come_from_sparse_start_points_and_homogeneous_forms_from_dense_ones():
    for name in sorted(FORMS):
        p = load_preset(name)
        voxel_km = p.grid.voxel_size_m / 1e3
        sheets = list(enumerate(p.sheets))
        if name in MIXED:
            base, rays = p.sheets
            assert _layer_spacing_km(base) <= voxel_km, name
            assert _layer_spacing_km(rays) >= 3.0 * voxel_km, name
            continue
        for i, s in sheets:
            if name in RAYED:
                assert _layer_spacing_km(s) >= 3.0 * voxel_km, (name, i)
                assert s.layers == 0, (name, i)  # two boundary layers only: rays stay apart
                assert p.beams.loss_cone_deg <= 2.0, name  # little lateral spread
            else:
                assert _layer_spacing_km(s) <= voxel_km, (name, i)


@pytest.mark.parametrize("name", sorted(FORMS - OVERHEAD - PATCHES))
def test_rays_are_visible_at_the_voxel_scale(name, points):
    """Electron power near the emission peak (110-130 km) in 1 km columns (the voxel size)
    along the east-west extent seen from the observer: rayed forms flicker from column to
    column, homogeneous ones are smooth (coefficient of variation; measured: homogeneous
    0.13-0.33, rayed_arc 0.70, rayed forms >= 1.0)."""
    pts = points(name)
    h = pts["altitude"] / 1e3
    sel = (h > 110.0) & (h < 130.0)
    x = pts["position"][sel, 0] / 1e3
    lo, hi = np.percentile(x, [5, 95])
    col, _ = np.histogram(x, bins=np.arange(math.floor(lo), math.ceil(hi) + 1.0, 1.0), weights=pts["power"][sel])
    cv = col.std() / col.mean()
    if name in RAYED | MIXED:
        assert cv >= 0.5, cv
    else:
        assert cv <= 0.4, cv


def test_rays_are_well_separated_thin_and_tall(points):
    p = load_preset("rays")
    for g in build_sheets(p, field_direction(*field_angles(p.field))):
        # start points of all layers together along the path: >= 3 km apart on average
        layers = p.sheets[g.sheet_index].layers + 2
        assert g.length / (g.count - layers) >= 3000.0
        assert g.length <= 80e3  # short bundles, separated from each other
    pts = points("rays")
    d = -_mz_hat(p)
    q, bid = pts["position"], pts["beam_id"]
    # each beam is a thin ray along B: rms distance from its own axis under 0.5 km
    order = np.argsort(bid, kind="stable")
    q, bid = q[order], bid[order]
    starts = np.flatnonzero(np.r_[True, bid[1:] != bid[:-1]])
    mean = np.add.reduceat(q, starts, axis=0) / np.diff(np.r_[starts, bid.size])[:, None]
    rel = q - np.repeat(mean, np.diff(np.r_[starts, bid.size]), axis=0)
    perp = rel - (rel @ d)[:, None] * d
    assert np.sqrt((perp**2).sum(1).mean()) < 500.0
    h = pts["altitude"] / 1e3
    assert np.percentile(h, 99) - np.percentile(h, 1) >= 100.0  # tall


def test_arcs_are_thin_and_unfolded_bands_are_thick_and_folded():
    for name in ("homogeneous_arc", "rayed_arc", "arc_system"):
        for s in load_preset(name).sheets:
            assert s.thickness_km <= 1.0 and s.fold_spacing_points == 0, name
            assert s.length_km >= 500.0, name
    for name in ("homogeneous_band", "rayed_band", "drapery"):
        for s in load_preset(name).sheets:
            assert s.thickness_km >= 3.0 and s.fold_spacing_points > 0, name
            assert 5.2 <= s.wavelength_km / (2.0 * s.thickness_km) <= 31.4, name  # seed §3.1.1


def test_arc_system_has_three_or_more_arcs_10_to_100_km_apart():
    p = load_preset("arc_system")
    assert sum(s.count for s in p.sheets) >= 3
    geoms = build_sheets(p, field_direction(*field_angles(p.field)))
    assert len(geoms) >= 3
    north = np.sort([g.centre[:, 1].mean() / 1e3 for g in geoms])
    gaps = np.diff(north)
    assert ((gaps >= 10.0) & (gaps <= 100.0)).all(), gaps
    assert 100.0 <= north[0] and north[-1] <= 300.0


def test_diffuse_patch_is_wide_thick_faint_and_unfolded():
    p = load_preset("diffuse_patch")
    (s,) = p.sheets
    assert s.thickness_km >= 20.0 and s.fold_spacing_points == 0
    assert s.length_km * 2.0 * s.thickness_km >= 1000.0  # several hundred km^2 and more
    others = [t.energy_flux for n in FORMS - {"diffuse_patch"} for t in load_preset(n).sheets]
    assert s.energy_flux <= 2.0 and s.energy_flux < min(others)
    assert s.energy_kev <= 3.0  # soft: emission high and spread out
    geom = build_sheets(p, field_direction(*field_angles(p.field)))[0]
    across = (geom.start_points - geom.centre)[:, 1] / 1e3
    # the start points fill the width: every fifth of it holds >= 10 % of them
    hist, _ = np.histogram(across, bins=5, range=(-s.thickness_km, s.thickness_km))
    assert (hist >= 0.1 * across.size).all(), hist


def _median_emission_altitude_km(sheet) -> float:
    z = np.arange(sheet.bottom_km, sheet.top_km, 0.5) * 1e3
    c = np.cumsum(deposition_profile(z, sheet.energy_kev))
    return float(z[np.searchsorted(c, 0.5 * c[-1])] / 1e3)


def test_drapery_has_longer_rays_and_more_folds_than_rayed_band_and_default_curtain(points):
    drapery = load_preset("drapery").sheets[0]
    band = load_preset("rayed_band").sheets[0]
    curtain = load_preset("folded_curtain").sheets[0]
    fold_km = lambda s: s.fold_spacing_points * _layer_spacing_km(s) + s.fold_width_km  # noqa: E731
    assert fold_km(drapery) < 0.5 * fold_km(band)
    assert fold_km(drapery) < fold_km(curtain)
    assert drapery.fold_stage > 4.0 / 7.0  # curls
    # longer rays: softer electrons deposit higher, over a taller range
    assert _median_emission_altitude_km(drapery) >= _median_emission_altitude_km(band) + 20.0
    assert _median_emission_altitude_km(drapery) >= _median_emission_altitude_km(curtain) + 20.0
    span = {n: np.subtract(*np.percentile(points(n)["altitude"], [95, 5])) / 1e3 for n in ("drapery", "rayed_band")}
    assert span["drapery"] >= 1.5 * span["rayed_band"], span
    # rayed (sparse) where the default curtain is dense
    assert _layer_spacing_km(drapery) >= 3.0 * _layer_spacing_km(curtain)


# -- corona: overhead, and converging by perspective ----------------------------------


def _field_line_footprints_km(params: AuroraParams, altitude_km: float) -> np.ndarray:
    """(x, y) in km where each start point's field line crosses ``altitude_km`` (flat Earth:
    the curvature moves it by < 0.3 km within 60 km of the observer)."""
    d, plans = plan(params)
    start = np.concatenate([sp.start for sp in plans]) / 1e3
    s = (start[:, 2] - altitude_km) / -d[2]
    return start[:, :2] + s[:, None] * d[:2]


def test_corona_sheet_passes_over_the_observer_at_the_magnetic_zenith():
    p = load_preset("corona")
    m = _mz_hat(p)
    assert math.degrees(math.acos(m[2])) == pytest.approx(12.0, abs=1e-9)  # 90 - 78
    assert math.degrees(math.atan2(m[0], m[1])) % 360.0 == pytest.approx(190.0, abs=1e-9)  # 180 + D
    mz = m[:2] * (MZ_ALTITUDE_KM / m[2])  # magnetic zenith line at 110 km: (-4.1, -23.0) km
    assert mz == pytest.approx([-4.06, -23.03], abs=0.01)
    foot = _field_line_footprints_km(p, MZ_ALTITUDE_KM)
    dist = np.hypot(*(foot - mz).T)
    assert dist.min() <= 3.0  # a sheet runs through the magnetic zenith
    assert np.hypot(*(foot.mean(0) - mz)) <= 15.0  # centred on it
    assert np.percentile(dist, 50) <= 50.0 and dist.max() <= 80.0  # within ~35 deg of it
    assert np.mean(dist <= 30.0) >= 0.3  # many rays within 30 km of the zenith line


def _pinhole(points_m: np.ndarray, forward: np.ndarray, width_px: int, fov_deg: float):
    """Image coordinates (px, origin at the image centre) of a pinhole camera at the origin."""
    f = forward / np.linalg.norm(forward)
    r = np.cross(f, [0.0, 1.0, 0.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    focal = 0.5 * width_px / math.tan(math.radians(0.5 * fov_deg))
    z = points_m @ f
    return focal * (points_m @ r) / z, focal * (points_m @ u) / z, z


def test_corona_rays_converge_on_the_projected_magnetic_zenith(points):
    """A camera at the origin looking at the magnetic zenith (480 px wide, 90 deg FOV): each
    beam's track, a line fitted in the image plane, passes within a few pixels of the image
    centre, where the magnetic zenith projects. Nothing but perspective makes the crown."""
    p = load_preset("corona")
    pts = points("corona")
    width = 480
    x, y, z = _pinhole(pts["position"], _mz_hat(p), width, 90.0)
    assert (z > 0).all()
    inside = (np.abs(x) < width / 2) & (np.abs(y) < width / 2)
    assert inside.mean() >= 0.9  # the crown fills the view
    bid = pts["beam_id"]
    order = np.argsort(bid, kind="stable")
    x, y, bid = x[order], y[order], bid[order]
    starts = np.flatnonzero(np.r_[True, bid[1:] != bid[:-1]])
    ends = np.r_[starts[1:], bid.size]
    miss, lengths, off = [], [], []
    for a, b in zip(starts, ends):
        xy = np.stack([x[a:b], y[a:b]], axis=1)
        c = xy.mean(0)
        _, sv, vt = np.linalg.svd(xy - c, full_matrices=False)
        length = np.ptp((xy - c) @ vt[0])
        if b - a < 10 or length < 20.0:
            continue  # a track too short to fit (rays seen end-on, at the zenith itself)
        normal = vt[1]
        miss.append(abs(c @ normal))  # distance of the image centre from the fitted line
        lengths.append(length)
        off.append(min(abs((c - q) @ normal) for q in ((30.0, 0.0), (0.0, 30.0), (-30.0, 0.0), (0.0, -30.0))))
    miss = np.asarray(miss)
    assert miss.size >= 0.8 * starts.size
    assert np.median(lengths) >= 40.0  # real streaks, not dots
    # measured: median 0.16 px, 95th percentile 0.38 px, worst 0.58 px
    assert np.median(miss) <= 1.0, np.median(miss)
    assert np.percentile(miss, 95) <= 2.0, np.percentile(miss, 95)
    assert miss.max() <= 5.0, miss.max()
    # control: the tracks do not pass through a point 30 px away from it
    assert np.median(off) >= 10.0, np.median(off)


# -- malformed presets ------------------------------------------------------------------

GOOD_SHEET = "[[sheets]]\npoints_km = [[-50.0, 200.0], [50.0, 200.0]]\n"

MALFORMED = {
    "bad_toml": ("seed = 1\n[[sheets]\n", ["invalid TOML"]),
    "wrong_type": (GOOD_SHEET + 'thickness_km = "thick"\n', ["sheets[0].thickness_km", "not a number"]),
    "wrong_type_int": (GOOD_SHEET + "layers = 2.5\n", ["sheets[0].layers", "not an integer"]),
    "wrong_type_bool": ("[beams]\nper_point = true\n", ["beams.per_point", "not a number"]),
    "out_of_range": (GOOD_SHEET + "thickness_km = 60.0\n", ["sheets[0].thickness_km", "out of range", "50"]),
    "out_of_range_field": ("[field]\ninclination_deg = 95.0\n", ["field.inclination_deg", "out of range"]),
    "unknown_key_sheet": (GOOD_SHEET + "colour = 3\n", ["sheets[0].colour", "unknown key"]),
    "unknown_key_top": ("speed = 3\n", ["unknown key", "speed"]),
    "unknown_section": ("[camera]\niso = 800\n", ["unknown key", "camera"]),
    "bad_path_kind": (GOOD_SHEET + 'path = "spiral"\n', ["path", "spiral"]),
    "sheets_not_array": ("[sheets]\nthickness_km = 1.0\n", ["sheets", "array"]),
    "bottom_above_top": (GOOD_SHEET + "top_km = 150.0\nbottom_km = 200.0\n", ["bottom_km", "top_km"]),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_preset_gives_a_clear_message(tmp_path, case):
    text, fragments = MALFORMED[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as e:
        load_preset(path)
    msg = str(e.value)
    assert f"{case}.toml" in msg  # the file
    for frag in fragments:  # the key and the problem
        assert frag in msg, (frag, msg)


# -- motion (issue 14): what nature gives each preset, and what it costs a still ------------------

# Drift of each preset's sheets, km/s (east, north), as measured: arcs
# and bands drift at 0-150 m/s (here equatorward), patches at 230-287 m/s (Humberset 2018), the
# seed's drifting arc at 2.5 km/s. Presets not named here do not drift.
PRESET_DRIFT_KMS = {
    "homogeneous_arc": (0.0, -0.05),
    "arc_system": (0.0, -0.05),
    "rayed_arc": (0.0, -0.05),
    "homogeneous_band": (0.0, -0.1),
    "rayed_band": (0.0, -0.1),
    "drapery": (0.0, -0.1),
    "diffuse_patch": (0.25, 0.0),
    "pulsating_patches": (0.25, 0.0),
    "drifting_arc": (0.0, -2.5),
}

# Exposure-blur time samples of a still re-bake (the add-on's settings with the camera's default
# 8 s shutter) at Final and Preview quality. Every preset but these bakes one, as it did before its
# drift was set: a drift of 50-100 m/s moves 0.4-0.8 km in 8 s, under one 1 km voxel. The diffuse
# patch's 2 km in 8 s is two voxels (2 samples, the emission points x 2, at Final only).
STILL_REBAKE_SAMPLES = {"drifting_arc": (64, 4), "pulsating_patches": (12, 4), "diffuse_patch": (2, 1)}


@pytest.mark.parametrize("name", available_presets())
def test_preset_motion_animates_and_costs_a_still_what_it_did(name):
    from physics import motion
    from physics.edits import Edits, apply_edits
    from physics.quality import at_quality
    from physics.timeline import TimeModel, frame_params

    p = load_preset(name)
    drift = PRESET_DRIFT_KMS.get(name, (0.0, 0.0))
    assert all(s.drift_kms == drift for s in p.sheets)  # one drift: the N-panel shows and keyframes it
    # Animated (time-lapse, 10 s a frame, moving the sheets as the object's keyframes do): v * 10 s a frame.
    model = TimeModel(mode="time_lapse", interval_s=10.0, exposure_s=8.0)
    one, two = (frame_params(p, f, model, move=True) for f in (1, 2))
    for a, b in zip(one.sheets, two.sheets):
        np.testing.assert_allclose(np.subtract(b.points_km, a.points_km), [[10.0 * v for v in drift]] * 2, atol=1e-9)
    if not motion.is_time_dependent(p):
        # Drift alone: the object's keyframes carry it, every frame is the same bake (no sequence).
        keyed = [frame_params(p, f, model, blur_drift=False).parameter_hash() for f in (1, 2)]
        assert keyed[0] == keyed[1]
    # A still as Add Aurora, render.py and `python -m physics bake` bake it (the preset's shutter, 0):
    # one instant, t = 0, the nominal geometry whatever the motion.
    for quality in ("FINAL", "PREVIEW"):
        still = at_quality(p, quality)
        assert motion.time_samples(still) == 1 and list(motion.sample_times(still)) == [0.0]
        assert motion.at_time(still, 0.0) is still
    # A still re-bake in the add-on (the scene's 8 s shutter blurs a moving aurora).
    rebake = [
        motion.time_samples(apply_edits(p, Edits(drift_kms=drift, shutter_s=8.0), quality=q))
        for q in ("FINAL", "PREVIEW")
    ]
    assert tuple(rebake) == STILL_REBAKE_SAMPLES.get(name, (1, 1))


def test_the_default_preset_stays_still():
    """folded_curtain's still is what other benchmarks measure: no motion keys (its parameter
    hash, and so its cache key and picture, are unchanged); set motion in the N-panel."""
    from physics import motion

    p = load_preset("folded_curtain")
    assert not motion.is_time_dependent(p) and all(s.drift_kms == (0.0, 0.0) for s in p.sheets)
