# SPDX-License-Identifier: GPL-3.0-or-later
"""physics.bake.bake_fitting: camera-derived voxels that pass the grids' memory limit fall back up
the quarter-octave ladder, with a message naming both voxel sizes, and nothing half-written."""

from __future__ import annotations

import math

import pytest

from physics import bake
from physics.camera import coarser_voxel, rungs_between
from physics.params import AuroraParams, GridParams, SheetParams
from physics.voxels import BLOCK_VOXELS, GridMemoryError

BLOCK_MB = 3 * BLOCK_VOXELS * 4 / 1e6  # three float32 lines per block


def curtain(voxel_m: float) -> AuroraParams:
    sheet = SheetParams(
        points_km=((-40.0, 150.0), (40.0, 150.0)), wavelength_km=20.0, points_per_wave=10, layers=0, thickness_km=1.0
    )
    return AuroraParams(seed=2, sheets=(sheet,), grid=GridParams(voxel_size_m=voxel_m))


def blocks(params: AuroraParams) -> int:
    grids, _ = bake.bake_grids(params, spread=False, workers=1, memory_limit_mb=None)
    return grids.n_blocks


def paths(folder):
    return lambda p: folder / f"{p.grid.voxel_size_m:.3f}.vdb"


def test_a_bake_past_the_limit_falls_back_to_the_first_rung_that_fits(tmp_path):
    asked = curtain(coarser_voxel(300.0, 0))
    one, two = (curtain(coarser_voxel(asked.grid.voxel_size_m, k)) for k in (1, 2))
    n0, n1, n2 = blocks(asked), blocks(one), blocks(two)
    assert n0 > n1 > n2  # coarser voxels, fewer blocks
    limit = 0.5 * (n1 + n2) * BLOCK_MB  # rung 1 still too big, rung 2 fits
    baked, stats = bake.bake_fitting(asked, paths(tmp_path), memory_limit_mb=limit, spread=False, workers=1)
    assert baked.grid.voxel_size_m == two.grid.voxel_size_m and baked.parameter_hash() == two.parameter_hash()
    assert stats["blocks"] == n2 and stats["path"] == str(paths(tmp_path)(two))
    fallback = stats["fallback"]
    assert fallback["rungs"] == 2 and fallback["voxel_size_m"] == asked.grid.voxel_size_m
    assert len(fallback["refused"]) == 2 and all("memory limit" in m for m in fallback["refused"])
    assert (
        f"{asked.grid.voxel_size_m:.0f} m" in fallback["message"]
        and f"{two.grid.voxel_size_m:.0f} m" in fallback["message"]
    )
    assert f"{limit:g} MB" in fallback["message"]
    # Only the bake that fitted wrote a file.
    assert sorted(p.name for p in tmp_path.iterdir()) == [paths(tmp_path)(two).name]


def test_a_bake_that_fits_is_the_plain_bake(tmp_path):
    asked = curtain(coarser_voxel(300.0, 0))
    baked, stats = bake.bake_fitting(asked, paths(tmp_path), memory_limit_mb=1e4, spread=False, workers=1)
    assert baked is asked and stats["fallback"] is None
    assert stats["blocks"] == blocks(asked)


def test_when_no_rung_fits_the_error_names_the_voxels_and_the_limit_and_nothing_is_written(tmp_path):
    asked = curtain(coarser_voxel(300.0, 0))
    top = coarser_voxel(asked.grid.voxel_size_m, 1)
    limit = 0.5 * blocks(curtain(top)) * BLOCK_MB
    with pytest.raises(GridMemoryError, match=rf"{asked.grid.voxel_size_m:g} m .*{top:g} m.*{limit:g} MB"):
        bake.bake_fitting(asked, paths(tmp_path), memory_limit_mb=limit, max_rungs=1, spread=False, workers=1)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_max_rungs_must_be_a_whole_number(tmp_path, bad):
    with pytest.raises(ValueError, match="max_rungs"):
        bake.bake_fitting(curtain(400.0), paths(tmp_path), max_rungs=bad)


def test_the_ladder_steps_a_quarter_octave_and_stops_at_the_top():
    assert coarser_voxel(128.0, 4) == pytest.approx(256.0, rel=1e-12)
    assert coarser_voxel(130.0, 0) == pytest.approx(128.0, rel=1e-12)  # taken at its nearest rung
    assert coarser_voxel(3900.0, 3) == 4000.0
    for bad in (0.0, -5.0, math.nan):
        with pytest.raises(ValueError, match="voxel_m"):
            coarser_voxel(bad)
    with pytest.raises(ValueError, match="rungs"):
        coarser_voxel(128.0, -1)


def test_rungs_between_counts_the_ladder_coarser_voxel_climbs():
    for rungs in range(6):
        assert rungs_between(181.0, coarser_voxel(181.0, rungs)) == rungs
    assert rungs_between(256.0, 128.0) == -4  # below: negative
    assert rungs_between(130.0, 128.0) == 0  # each taken at its nearest rung
    assert rungs_between(128.0, 140.0) == 1  # 140 m is nearest the rung above 128 m (152 m)
    for name, args in (("fine_m", (0.0, 128.0)), ("coarse_m", (128.0, math.inf)), ("coarse_m", (128.0, -1.0))):
        with pytest.raises(ValueError, match=name):
            rungs_between(*args)


def test_a_fallback_keeps_the_cameras_along_field_edge_within_its_longest(tmp_path):
    # 362 m x 4 along B (1448 m, the camera's longest) refused: the rung up, 431 m, is 3.36x along B
    # (still 1448 m), as physics.edits gives the settings for that voxel; an along_field of the
    # user's own stays as it is.
    from physics.camera import MAX_ALONG_FIELD_M, along_field_for_voxel
    from physics.params import with_overrides

    voxel = coarser_voxel(362.0, 0)
    for along, expect in ((along_field_for_voxel(voxel), along_field_for_voxel(coarser_voxel(voxel, 1))), (8.0, 8.0)):
        asked = with_overrides(curtain(voxel), {"grid.along_field": along})
        one = with_overrides(asked, {"grid.voxel_size_m": coarser_voxel(voxel, 1), "grid.along_field": expect})
        limit = 0.5 * (blocks(asked) + blocks(one)) * BLOCK_MB  # the asked voxels pass it, rung 1 fits
        baked, stats = bake.bake_fitting(asked, paths(tmp_path), memory_limit_mb=limit, spread=False, workers=1)
        assert stats["fallback"]["rungs"] == 1 and baked.parameter_hash() == one.parameter_hash()
        assert baked.grid.along_field == expect
    camera = along_field_for_voxel(coarser_voxel(voxel, 1))
    assert along_field_for_voxel(voxel) == 4.0 > camera
    assert coarser_voxel(voxel, 1) * camera == pytest.approx(MAX_ALONG_FIELD_M)
