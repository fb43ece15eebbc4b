# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of physics.bake: the params → beams → light → grids → .vdb chain."""

import json
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from physics import bake as bake_mod
from physics import vdb
from physics.bake import BakeCancelled, bake
from physics.constants import GRID_NAMES
from physics.spectra import Monoenergetic

try:
    vdb.find_openvdb()
except ImportError as exc:  # pragma: no cover
    pytest.skip(f"openvdb unavailable: {exc}", allow_module_level=True)


class _FakeParams:
    """Minimal stand-in for AuroraParams (what bake reads)."""

    seed = 11
    beams = SimpleNamespace()  # read only by the (faked) walk
    grid = SimpleNamespace(voxel_size_m=500.0, shutter_s=0.0, time_samples=0, spread=True)
    sheets = (
        SimpleNamespace(bottom_km=90.0, top_km=150.0, spectrum_model=lambda: Monoenergetic(5.0), drift_kms=(0.0, 0.0)),
    )

    def parameter_hash(self):
        return "f" * 64

    def to_dict(self):
        return {"seed": 11, "grid": {"voxel_size_m": 500.0}}


def _fake_beams(n_beams=40, steps=50, seed=0):
    """A tiny synthetic walk: vertical beams 100 W each, 150 → 90 km, and its plan."""
    rng = np.random.default_rng(seed)

    def walk(sheets, descent, beam_params, seed, progress=None, chunk_points=None, reuse=False, blocks=None):
        for b in range(0, n_beams, 10):
            x = rng.uniform(-5e3, 5e3, (10, 1)) + np.zeros((10, steps))
            z = np.linspace(150e3, 90e3, steps)[None, :] + np.zeros((10, 1))
            pos = np.stack([x, np.full_like(x, 2e5), z], axis=-1).reshape(-1, 3)
            n = pos.shape[0]
            yield SimpleNamespace(
                position=pos,
                altitude=pos[:, 2],
                power=np.full(n, 100.0 / steps),
                energy_kev=np.full(n, 5.0, np.float32),
                t=np.zeros(n, np.float32),
                beam_id=np.repeat(np.arange(b, b + 10), steps),
                __len__=None,
            )
            if progress:
                progress(min(1.0, (b + 10) / n_beams))

    def resolve(params, model=None):
        from physics.deposition import DepositionWeights
        from physics.emission import DEFAULT_MODEL, resolve_atmosphere
        from physics.resolve import Plan

        sheet = SimpleNamespace(
            beams=n_beams,
            beam_offset=0,
            energy_kev=5.0,
            geometry=SimpleNamespace(sheet_index=0),
            block_beams=n_beams,
            dt=0.01,
            nodes=1,
        )
        weights = (
            DepositionWeights.for_spectrum(
                Monoenergetic(5.0), 90e3, 150e3, atmosphere=resolve_atmosphere(DEFAULT_MODEL.atmosphere)
            ),
        )
        return Plan(
            params=params,
            inclination_deg=90.0,
            declination_deg=0.0,
            field=np.array([0.0, 0.0, -1.0]),
            descent=np.array([0.0, 0.0, -1.0]),
            energy_flux=(1.0,),
            deposition=weights,
            times=np.zeros(1),
            instants=((sheet,),),
        )

    return SimpleNamespace(walk=walk, resolve=resolve)


class _Chunk(SimpleNamespace):
    def __len__(self):
        return self.altitude.shape[0]


@pytest.fixture
def fake(monkeypatch):
    beams = _fake_beams()
    orig = beams.walk

    def walk(*args, **kw):
        for c in orig(*args, **kw):
            yield _Chunk(**{k: v for k, v in vars(c).items() if k != "__len__"})

    from physics import parallel

    monkeypatch.setattr(parallel, "_beams", SimpleNamespace(walk=walk, block_count=lambda sp: 1))
    monkeypatch.setattr(bake_mod, "resolve", beams.resolve)


def test_the_stats_are_those_of_the_grids_before_the_write_takes_them(tmp_path, monkeypatch):
    # The statistics are read on a side thread beside the prune thresholds, while the write
    # drains the pool after them: read during or after the drain they would miss blocks (a slow
    # column sum, as a large bake's, must still see the whole pool).
    import time

    from physics.params import load_preset, with_overrides
    from physics.voxels import SparseGrids

    params = with_overrides(load_preset("homogeneous_arc"), {"grid.voxel_size_m": 2000.0, "beams.per_point": 1})
    grids, _ = bake_mod.bake_grids(params, workers=1)
    _, columns = grids.vertical_columns_rayleigh()
    column_sums = SparseGrids.vertical_columns_rayleigh

    def slow(self):
        time.sleep(0.5)
        return column_sums(self)

    monkeypatch.setattr(SparseGrids, "vertical_columns_rayleigh", slow)
    stats = bake(params, tmp_path / "a.vdb", workers=1)
    for line, name in enumerate(GRID_NAMES):
        assert stats["active_voxels"][name] == grids.active_voxel_count(line) > 0
        assert stats["photons_per_s"][name] == float(grids.total_photons()[line]) > 0
        assert stats["peak_column_kR"][name] == float(columns[:, line].max() / 1e3) > 0


def test_fake_chain_stats_and_file(tmp_path, fake):
    calls = []
    stats = bake(_FakeParams(), tmp_path / "a.vdb", progress=lambda f, m: calls.append((f, m)))
    assert stats["beams"] == 40 and stats["points"] == 2000
    assert set(stats["active_voxels"]) == set(GRID_NAMES)
    assert all(v > 0 for v in stats["active_voxels"].values())
    fr = [f for f, _ in calls]
    assert fr[0] == 0.0 and fr[-1] == 1.0 and fr == sorted(fr) and len(fr) >= 5
    assert sys.platform == "win32" or stats["peak_rss_mb"] > 0
    r = vdb.read_grids(stats["path"])
    assert list(r) == list(GRID_NAMES)
    m = r["emission_5577"]["metadata"]
    assert m["seed"] == 11 and m["parameter_hash"] == "f" * 64 and m["version"] == bake_mod.GRID_FORMAT_VERSION
    assert json.loads(m["parameters"])["grid"]["voxel_size_m"] == 500.0
    # total light: 40 beams x 100 W -> 4278 photons (prompt, all inside the table): 35 eV per ion
    # pair times the exact 427.8 yield per ion pair (its N2 share depends on altitude), weighted by
    # the plan's deposition weights (the fake plan's: 5 keV on the default atmosphere) of the 50
    # points of each beam. Same weights, same points: what is left is the bake's 100 m yield
    # table against the exact yields, 3e-7 here; 1e-5 would catch a 0.001 % slip.
    from physics.atmosphere import resolve_atmosphere
    from physics.chemistry import DEFAULT_MODEL, line_yields
    from physics.deposition import DepositionWeights

    z = np.linspace(150e3, 90e3, 50)
    weights = DepositionWeights.for_spectrum(
        Monoenergetic(5.0), 90e3, 150e3, atmosphere=resolve_atmosphere(DEFAULT_MODEL.atmosphere)
    )(z)
    expected_4278 = 40 * (100.0 / 50 * weights * line_yields(z)[:, 0]).sum() / (35 * 1.602176634e-19)
    assert stats["photons_per_s"]["emission_4278"] == pytest.approx(expected_4278, rel=1e-5)
    vol = 500.0**3 * 1e6
    # The file keeps all but the pruned faintest voxels: at most 0.1 % of each line's light.
    kept = 1.0 - stats["pruned_light_fraction"]["emission_4278"]
    assert 0.0 <= 1.0 - kept <= bake_mod.PRUNE_LIGHT_FRACTION
    assert r["emission_4278"]["sum"] * vol == pytest.approx(stats["photons_per_s"]["emission_4278"] * kept, rel=1e-5)
    assert stats["peak_column_kR"]["emission_5577"] > stats["peak_column_kR"]["emission_4278"] > 0


def test_cancel_leaves_existing_file(tmp_path, fake):
    path = tmp_path / "keep.vdb"
    path.write_bytes(b"old contents")
    n = {"polls": 0}

    def cancel():
        n["polls"] += 1
        return n["polls"] > 2

    with pytest.raises(BakeCancelled):
        bake(_FakeParams(), path, cancel=cancel)
    assert path.read_bytes() == b"old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.vdb"]


def test_missing_folder(tmp_path, fake):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        bake(_FakeParams(), tmp_path / "nope" / "a.vdb")


def _real_params():
    try:
        from physics import beams  # noqa: F401
        from physics import params as P
    except ImportError as exc:  # pragma: no cover - P1's modules not there yet
        pytest.skip(f"physics.beams/params unavailable: {exc}")
    if "folded_curtain" in P.available_presets():
        return P.load_preset("folded_curtain")
    return P.AuroraParams()


def test_real_chain(tmp_path):
    params = _real_params()
    stats = bake(params, tmp_path / "real.vdb")
    assert stats["points"] > 0 and stats["beams"] > 0
    r = vdb.read_grids(stats["path"], dense=False)
    assert list(r) == list(GRID_NAMES)
    for name in GRID_NAMES:
        assert r[name]["active_voxels"] > 0
        assert np.isfinite(r[name]["sum"]) and r[name]["sum"] > 0
        assert r[name]["metadata"]["parameter_hash"] == params.parameter_hash()
    # green brighter than blue (GLOW: :cite:`Solomon1988`: 5577/4278 = 3.6-7.3 for keV aurora)
    ph = stats["photons_per_s"]
    assert 2.0 < ph["emission_5577"] / ph["emission_4278"] < 8.0
    # deterministic: the same inputs give the same grids
    stats2 = bake(params, tmp_path / "real2.vdb")
    assert stats2["photons_per_s"] == stats["photons_per_s"]
    assert stats2["active_voxels"] == stats["active_voxels"]


def _small(**sheet):
    from physics.params import load_preset, with_overrides

    overrides = {"grid.voxel_size_m": 4000.0, "sheet.points_km": [[-60.0, 200.0], [60.0, 200.0]]}
    overrides.update({f"sheet.{k}": v for k, v in sheet.items()})
    return with_overrides(load_preset("homogeneous_arc"), overrides)


_CUT_SHORT = pytest.mark.xfail(
    strict=True,
    reason=(
        "with the default path variation (dL = 0.1) the sheet deposits up to 2.8 % more than its flux: a beam cut short "
        "by dL spreads its whole power, P_b dt/t_max per step, over the part of the span it covers, while the "
        "deposition weights are normalised over the whole span (physics.deposition.DepositionWeights; its note says "
        "such beams lose the energy below their end)"
    ),
)


@pytest.mark.parametrize("path_variation", [0.0, pytest.param(None, marks=_CUT_SHORT)], ids=["no_dL", "default_dL"])
@pytest.mark.parametrize("spectrum, energy", [("mono", 5.0), ("maxwellian", 2.0)])
def test_bake_light_equals_flux_times_the_spectrums_column(tmp_path, spectrum, energy, path_variation):
    """Σ photons per line = Q A / Δε ion pairs, each giving the spectrum's mean yield over the display.

    The sheet's whole flux Q (over its footprint A) is deposited inside the display range
    (bottom_km..top_km), as ion pairs of 35 eV, in proportion to the spectrum's ionization
    profile there; so the photons of each line are Q A / Δε times ∫ q Y dz / ∫ q dz over the range.
    """
    from physics import beams
    from physics.brightness import line_profiles
    from physics.constants import ENERGY_PER_ION_PAIR, ERG
    from physics.params import with_overrides

    params = _small(spectrum=spectrum, energy_kev=energy, energy_flux=10.0)
    if path_variation is not None:
        params = with_overrides(params, {"beams.path_variation": path_variation})
    stats = bake(params, tmp_path / "a.vdb")
    _, plans = beams.plan(params)
    area_cm2 = sum(plan.geometry.footprint_area for plan in plans) * 1e4
    sheet = params.sheets[0]
    grid = np.arange(1e3 * sheet.bottom_km, 1e3 * sheet.top_km, 250.0)
    profile = line_profiles(grid, sheet.spectrum_model(), 10.0)
    ion_pairs = 10.0 * ERG / ENERGY_PER_ION_PAIR  # cm⁻² s⁻¹: all of Q
    q = profile.ionization
    ion_column = 0.5 * ((q[1:] + q[:-1]) * np.diff(grid * 100.0)).sum()  # trapezoid, as the columns
    per_ion_pair = profile.column_rayleigh * 1e6 / ion_column
    for name, mean_yield in zip(GRID_NAMES, per_ion_pair):
        # 1 %: over four seeds the ratio stays within ±0.8 % (Monte Carlo altitudes of ~40 000-
        # 110 000 points, nearest-node weights on a 100 m grid); a 1 % slip in flux, area, yield or
        # weights fails.
        assert stats["photons_per_s"][name] == pytest.approx(ion_pairs * area_cm2 * mean_yield, rel=0.01), name


def test_twice_the_flux_gives_twice_the_light(tmp_path):
    single = bake(_small(energy_flux=5.0), tmp_path / "a.vdb")
    double = bake(_small(energy_flux=10.0), tmp_path / "b.vdb")
    for name in GRID_NAMES:  # same seed, same points: exactly linear
        assert double["photons_per_s"][name] == pytest.approx(2.0 * single["photons_per_s"][name], rel=1e-6)
    a, b = vdb.read_grids(tmp_path / "a.vdb"), vdb.read_grids(tmp_path / "b.vdb")
    np.testing.assert_allclose(b["emission_5577"]["array"], 2.0 * a["emission_5577"]["array"], rtol=1e-5, atol=1e-9)
    other_seed = bake(_reseeded(_small(energy_flux=10.0)), tmp_path / "c.vdb")
    for name in GRID_NAMES:  # another seed: equal within Monte Carlo noise (over four seeds the
        # totals of this sheet differ by at most 0.6 %; 1.5 % is 4 sigma of a difference)
        assert other_seed["photons_per_s"][name] == pytest.approx(double["photons_per_s"][name], rel=0.015)


def _reseeded(params):
    from physics.params import with_overrides

    return with_overrides(params, {"seed": params.seed + 99})


def test_target_brightness_sets_the_flux(tmp_path):
    from physics.emission import energy_flux_for_brightness
    from physics.resolve import solved_energy_flux

    by_flux = _small(spectrum="maxwellian", energy_kev=2.0, energy_flux=1.0)
    target = _small(spectrum="maxwellian", energy_kev=2.0, brightness_kr=10.0)
    flux = energy_flux_for_brightness(target.sheets[0].spectrum_model(), ibc="II")
    assert solved_energy_flux(target.sheets[0]) == pytest.approx(flux)
    a, b = bake(by_flux, tmp_path / "a.vdb"), bake(target, tmp_path / "b.vdb")
    for name in GRID_NAMES:  # same points, flux scaled by the solved factor
        assert b["photons_per_s"][name] == pytest.approx(flux * a["photons_per_s"][name], rel=1e-6)


def test_grids_beyond_the_memory_limit_stop_the_bake_with_a_message_and_touch_nothing(tmp_path):
    from physics.voxels import GridMemoryError

    params = _small()
    target = tmp_path / "aurora.vdb"
    target.write_bytes(b"previous bake")
    with pytest.raises(GridMemoryError, match=r"voxel_size_m = 4000 m needs more than .* 0\.1 MB.*larger voxel size"):
        bake(params, target, memory_limit_mb=0.1)  # 0.1 MB: 16 blocks of 3 lines
    assert target.read_bytes() == b"previous bake"
    stats = bake(params, target, memory_limit_mb=None)
    assert 0.1 < stats["grid_used_mb"] <= stats["grid_capacity_mb"]


def test_sparse_grids_memory_limit_caps_the_pool_and_is_validated():
    from physics.voxels import GridMemoryError, SparseGrids

    block_mb = 512 * 4 / 1e6  # one line's block
    g = SparseGrids(100.0, memory_limit_mb=31 * block_mb)  # 10 positions x 3 lines and the zero block
    far = np.column_stack([np.arange(10) * 1000.0, np.zeros(10), np.full(10, 100e3)])  # 10 blocks, 800 m apart
    g.add(far, np.ones((10, 3)), deposit="nearest")
    assert g.n_blocks == 10 and g._data.nbytes <= 31 * block_mb * 1e6  # capacity capped at the limit
    with pytest.raises(GridMemoryError, match="memory limit"):
        g.add(far + [0.0, 5000.0, 0.0], np.ones((10, 3)), deposit="nearest")
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="memory_limit_mb"):
            SparseGrids(100.0, memory_limit_mb=bad)


def test_grid_memory_counts_the_blocks_in_use_apart_from_the_pools_capacity():
    from physics.bake import grid_memory_mb
    from physics.voxels import SparseGrids

    g = SparseGrids(100.0)
    assert grid_memory_mb(g) == {"grid_used_mb": 0.0, "grid_capacity_mb": 0.0}
    far = np.column_stack([np.arange(10) * 1000.0, np.zeros(10), np.full(10, 100e3)])  # 10 blocks, 800 m apart
    g.add(far, np.ones((10, 3)), deposit="nearest")
    # 10 positions x 3 lines and the zero block, 512 float32 voxels each; keys (int64) and slots (10 x 3 int64)
    used = (10 * 3 + 1) * 512 * 4 + 10 * 8 + 10 * 3 * 8
    memory = grid_memory_mb(g)
    assert memory["grid_used_mb"] == pytest.approx(used / 1e6, rel=1e-12)
    assert memory["grid_capacity_mb"] == pytest.approx(g.nbytes / 1e6) and g.nbytes > used  # grown ahead of use
