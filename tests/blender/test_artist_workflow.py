# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on as artists use it: settings with bounds, bakes, cache reuse, cancel, presets, panels."""

from __future__ import annotations

import importlib
import importlib.util
import time
from pathlib import Path

import bpy
import pytest


def module(addon, name):
    return importlib.import_module(f"{addon.__name__}.{name}")


def add(preset="folded_curtain"):
    assert bpy.ops.aurora.add(preset=preset) == {"FINISHED"}
    return bpy.context.active_object


def test_settings_show_the_preset_and_carry_the_range_tables_bounds(addon):
    obj = add()
    settings = obj.aurora
    assert settings.thickness_km == pytest.approx(3.0) and settings.fold_spacing_points == 80
    ranges = module(addon, "physics.params").PARAMETER_RANGES
    for name, key in (
        ("thickness_km", "sheet.thickness_km"),
        ("energy_kev", "sheet.energy_kev"),
        ("layers", "sheet.layers"),
        ("voxel_size_m", "grid.voxel_size_m"),
    ):
        rna = settings.bl_rna.properties[name]
        assert (rna.hard_min, rna.hard_max) == pytest.approx((ranges[key].min, ranges[key].max), rel=1e-6), name
        assert ranges[key].description.split(";")[0][:20] in rna.description
    settings.thickness_km = 1e9  # Blender clamps to the hard range, as for any property
    assert settings.thickness_km == pytest.approx(ranges["sheet.thickness_km"].max)
    settings.layers = -5
    assert settings.layers == 0
    with pytest.raises(TypeError):
        settings.energy_kev = "ten"


def test_edited_settings_reach_the_physics_parameters(addon):
    obj = add()
    obj.aurora.thickness_km = 5.0
    obj.aurora.inclination_deg = -70.0
    obj.aurora.use_site = True
    params = obj.aurora.to_params()
    assert params.sheets[0].thickness_km == 5.0
    # The site and date are the scene's one site and time (scene.aurora_sky).
    bpy.context.scene.aurora_sky.latitude_deg = 64.8
    bpy.context.scene.aurora_sky.time_utc = "2027-07-02T12:00:00Z"
    params = obj.aurora.to_params()
    assert params.field.uses_site and params.field.latitude_deg == pytest.approx(64.8)
    assert params.field.year == pytest.approx(2027.5, abs=0.01)
    obj.aurora.spectrum = "maxwellian"
    obj.aurora.brightness_mode = "IBC"
    obj.aurora.ibc = "III"
    params = obj.aurora.to_params()
    assert params.sheets[0].spectrum == "maxwellian" and params.sheets[0].brightness_kr == 100.0
    obj.aurora.brightness_mode = "FLUX"
    assert obj.aurora.to_params().sheets[0].brightness_kr is None
    preview = obj.aurora.to_params("PREVIEW")
    assert preview.grid.voxel_size_m == 4 * params.grid.voxel_size_m


def small_night_scene(width=240, height=135):
    """The polar night scene (its camera) at a small frame, so camera voxels bake in a second."""
    assert bpy.ops.aurora.build_scene() == {"FINISHED"}
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = width, height, 100
    return scene


def test_voxel_size_from_the_camera_follows_resolution_and_voxel_pixels(addon):
    camera = module(addon, "physics.camera")
    scene = small_night_scene()
    obj = add()
    assert obj.aurora.voxel_auto  # the default
    assert obj.aurora.voxel_pixels == pytest.approx(camera.DEFAULT_PIXELS_PER_VOXEL)
    base = obj.aurora.to_params()
    angle = camera.pixel_angle_rad(scene.camera.data.lens, scene.camera.data.sensor_width, 240)
    where = tuple(scene.camera.matrix_world.translation)
    assert base.grid.voxel_size_m == camera.voxel_size_for_camera(base, where, angle)
    obj.aurora.voxel_pixels = 1.0
    coarse = obj.aurora.to_params().grid.voxel_size_m
    assert coarse == camera.voxel_size_for_camera(base, where, angle, pixels_per_voxel=1.0) > base.grid.voxel_size_m
    scene.render.resolution_percentage = 50  # half the pixels across: twice the footprint
    assert obj.aurora.to_params().grid.voxel_size_m == pytest.approx(2 * coarse, rel=0.2)
    obj.aurora.voxel_auto = False
    assert obj.aurora.to_params().grid.voxel_size_m == obj.aurora.voxel_size_m


def test_voxel_size_from_the_all_sky_fisheye_follows_its_equisolid_pixel(addon):
    # The Scene panel's all-sky camera (render.py's default for the corona) is a panoramic
    # equisolid fisheye: Final takes its voxels from that pixel, not the preset's 1 km.
    camera = module(addon, "physics.camera")
    bpy.context.scene.aurora_landscape.camera = "FISHEYE"
    scene = small_night_scene(480, 270)
    data = scene.camera.data
    assert data.type == "PANO" and data.panorama_type == "FISHEYE_EQUISOLID"
    assert bpy.ops.aurora.add(preset="corona", quality="PREVIEW") == {"FINISHED"}
    obj = bpy.context.active_object
    base = obj.aurora.to_params()
    where = tuple(scene.camera.matrix_world.translation)
    angle = camera.fisheye_pixel_angle_rad(data.fisheye_lens, data.sensor_width, 480)
    final = obj.aurora.to_params("FINAL")
    assert obj.aurora.voxels_from_camera("FINAL") and obj.aurora.camera_note("FINAL") is None
    assert final.grid.voxel_size_m == camera.voxel_size_for_camera(base, where, angle) < obj.aurora.voxel_size_m
    # 512 m across at 480 px: their along-field edge stops at 1448 m, under 4 of them
    assert final.grid.along_field == camera.along_field_for_voxel(final.grid.voxel_size_m) < camera.DEFAULT_ALONG_FIELD
    # The fitted side spans the sensor: a portrait frame's height holds the 36 mm (Cycles' AUTO fit).
    scene.render.resolution_x, scene.render.resolution_y = 270, 480
    assert obj.aurora.to_params("FINAL").grid.voxel_size_m == final.grid.voxel_size_m
    # An equirectangular panorama has no fitted pixel here: the preset's voxels, and the note says so.
    data.panorama_type = "EQUIRECTANGULAR"
    assert obj.aurora.to_params("FINAL").grid.voxel_size_m == obj.aurora.voxel_size_m
    assert "no perspective or equisolid fisheye scene camera" in obj.aurora.camera_note("FINAL")


def test_a_camera_final_bake_past_the_memory_limit_falls_back_a_rung_and_its_settings_follow(addon, monkeypatch):
    camera, physics_bake = module(addon, "physics.camera"), module(addon, "physics.bake")
    small_night_scene()
    assert bpy.ops.aurora.add(preset="folded_curtain", quality="PREVIEW") == {"FINISHED"}  # no Final bake yet
    obj = bpy.context.active_object
    obj.aurora.seed += 7  # not a bake an earlier test left in the session's cache
    asked = obj.aurora.to_params("FINAL")
    fallback = camera.coarser_voxel(asked.grid.voxel_size_m, 1)
    # one rung coarser, at the camera's along-field factor for it (2 at 724 m, 1.68 at 861 m: 1448 m along B)
    coarse = module(addon, "physics.params").with_overrides(
        asked, {"grid.voxel_size_m": fallback, "grid.along_field": camera.along_field_for_voxel(fallback)}
    )
    n_asked, n_coarse = (physics_bake.bake_grids(p, workers=1)[0].n_line_blocks for p in (asked, coarse))
    assert n_asked > n_coarse + 2
    block_mb = 512 * 4 / 1e6  # one line's block
    monkeypatch.setattr(physics_bake, "FIT_MEMORY_LIMIT_MB", 0.5 * (n_asked + n_coarse) * block_mb)
    pixels_before = obj.aurora.voxel_pixels
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}  # a warning, not a failure
    # The bake that fitted is loaded, and the settings now give it: Voxel Pixels moved up one rung.
    assert obj.aurora.voxel_pixels > pixels_before
    now = obj.aurora.to_params("FINAL")
    assert (
        now.grid.voxel_size_m == fallback
        and obj.aurora.parameter_hash == now.parameter_hash() == coarse.parameter_hash()
    )
    assert obj.aurora.bake_status.startswith("baked in") and obj.data.grids.load()
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    assert obj.aurora.bake_status == "cached bake reused"
    # Without Voxel Size from Camera the limit is the bake's own: nothing falls back.
    obj.aurora.voxel_auto = False
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    assert obj.aurora.to_params("FINAL").grid.voxel_size_m == obj.aurora.voxel_size_m


def test_a_camera_bake_falls_back_no_further_than_voxel_pixels_can_give(addon, monkeypatch):
    # Voxel Pixels near its maximum: a fallback of several rungs would need more than it can hold,
    # and the settings would no longer give the bake loaded (nor reuse it next time).
    camera, physics_bake = module(addon, "physics.camera"), module(addon, "physics.bake")
    properties = module(addon, "aurora_addon.properties")
    scene = small_night_scene(480, 270)  # 3 to 4 footprints: 2.3-3.1 km voxels, under the 4 km bound
    assert bpy.ops.aurora.add(preset="folded_curtain", quality="PREVIEW") == {"FINISHED"}
    obj = bpy.context.active_object
    obj.aurora.voxel_pixels = 3.0
    asked = obj.aurora.to_params("FINAL")
    angle = camera.pixel_angle_rad(scene.camera.data.lens, scene.camera.data.sensor_width, 480)
    where = tuple(scene.camera.matrix_world.translation)
    coarsest = camera.voxel_size_for_camera(asked, where, angle, properties.VOXEL_PIXELS_RANGE[1])
    rungs = camera.rungs_between(asked.grid.voxel_size_m, coarsest)
    assert 0 < rungs < physics_bake.FALLBACK_RUNGS
    with_voxel = module(addon, "physics.params").with_overrides
    beyond = with_voxel(asked, {"grid.voxel_size_m": camera.coarser_voxel(coarsest, 1)})
    top = with_voxel(asked, {"grid.voxel_size_m": coarsest})
    n_top, n_beyond = (physics_bake.bake_grids(p, workers=1)[0].n_line_blocks for p in (top, beyond))
    assert n_top > n_beyond + 2
    block_mb = 512 * 4 / 1e6  # one line's block
    monkeypatch.setattr(physics_bake, "FIT_MEMORY_LIMIT_MB", 0.5 * (n_top + n_beyond) * block_mb)  # only beyond fits
    preview_hash = obj.aurora.parameter_hash
    with pytest.raises(RuntimeError, match="Voxel Pixels at its maximum gives no coarser voxels"):
        bpy.ops.aurora.bake(quality="FINAL")
    assert obj.aurora.parameter_hash == preview_hash and obj.aurora.voxel_pixels == pytest.approx(3.0)
    assert obj.aurora.fallback_rungs(asked) == rungs
    # A limit the coarsest voxel Voxel Pixels gives fits: baked there, and the settings give it.
    monkeypatch.setattr(physics_bake, "FIT_MEMORY_LIMIT_MB", (n_top + 1) * block_mb)
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    assert obj.aurora.voxel_pixels <= properties.VOXEL_PIXELS_RANGE[1]
    assert obj.aurora.parameter_hash == obj.aurora.to_params("FINAL").parameter_hash() == top.parameter_hash()


def plain_add_operator(addon, reports, interactive=False, **props):
    """aurora.add's own methods on a plain object (registered operators cannot be instanced), its
    reports recorded and, with ``interactive``, the UI's path (a modal Final bake after a preview)."""
    add_ops = module(addon, "operators.add")
    cls = add_ops.AURORA_OT_add
    methods = {k: v for k, v in vars(cls).items() if not k.startswith("__") and callable(v)}
    plain = type("PlainAdd", (), methods)()
    plain.preset, plain.quality, plain.voxel_from_camera = "folded_curtain", "FINAL", True
    for key, value in props.items():
        setattr(plain, key, value)
    plain.report = lambda kind, message: reports.append((set(kind), message))
    plain.interactive = lambda context: interactive
    return plain


def test_add_at_final_bakes_the_cameras_voxels_and_a_later_bake_reuses_them(addon):
    camera = module(addon, "physics.camera")
    scene = small_night_scene()
    obj = add()
    assert obj.aurora.voxel_auto and obj.aurora.quality == "FINAL"
    final = obj.aurora.to_params("FINAL")
    angle = camera.pixel_angle_rad(scene.camera.data.lens, scene.camera.data.sensor_width, 240)
    where = tuple(scene.camera.matrix_world.translation)
    assert final.grid.voxel_size_m == camera.voxel_size_for_camera(final, where, angle)
    # 724 m across at 240 px: twice as long along B (1448 m, camera.MAX_ALONG_FIELD_M), not 4 times
    assert final.grid.along_field == camera.along_field_for_voxel(final.grid.voxel_size_m) == 2.0
    # What Add baked is what the settings give, so Bake has nothing to do.
    assert obj.aurora.parameter_hash == final.parameter_hash()
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    assert obj.aurora.bake_status == "cached bake reused"
    # The preview keeps the preset's voxels, 4x coarser, whatever the camera (bench/preview.py's bake).
    preview = obj.aurora.to_params("PREVIEW")
    assert preview.grid.voxel_size_m == 4 * obj.aurora.voxel_size_m and not preview.grid.along_field


def test_add_without_a_camera_bakes_the_presets_voxels_and_says_so(addon):
    reports = []
    operator = plain_add_operator(addon, reports)
    assert operator.execute(bpy.context) == {"FINISHED"}
    obj = bpy.context.active_object
    assert obj.aurora.voxel_auto and bpy.context.scene.camera is None
    final = obj.aurora.to_params("FINAL")
    assert final.grid.voxel_size_m == obj.aurora.voxel_size_m and not final.grid.along_field
    assert obj.aurora.parameter_hash == final.parameter_hash()
    warnings = [message for kind, message in reports if kind == {"WARNING"}]
    assert warnings == [f"{obj.name}: {obj.aurora.camera_note('FINAL')}"]
    assert (
        "no perspective or equisolid fisheye scene camera" in warnings[0]
        and f"{obj.aurora.voxel_size_m:g} m" in warnings[0]
    )
    assert reports[-1][0] == {"INFO"}
    # Asked not to, Add bakes the preset's voxels with a camera too, and says nothing.
    small_night_scene()
    reports.clear()
    assert plain_add_operator(addon, reports, voxel_from_camera=False).execute(bpy.context) == {"FINISHED"}
    obj = bpy.context.active_object
    assert not obj.aurora.voxel_auto and obj.aurora.to_params("FINAL").grid.voxel_size_m == obj.aurora.voxel_size_m
    assert [kind for kind, _ in reports] == [{"INFO"}]


def test_add_in_the_ui_shows_a_preview_then_bakes_final_through_the_modal_bake(addon):
    # In the UI a camera bake can take tens of seconds: the aurora appears from a preview bake and
    # the Final bake runs as aurora.bake (modal there; under -b, as here, it runs in place).
    reports = []
    small_night_scene()
    assert plain_add_operator(addon, reports, interactive=True).execute(bpy.context) == {"FINISHED"}
    obj = bpy.context.active_object
    cache = module(addon, "aurora_addon.cache")
    assert cache.cache_file(obj.aurora.to_params("PREVIEW")).exists()
    assert obj.aurora.parameter_hash == obj.aurora.to_params("FINAL").parameter_hash()
    assert obj.aurora.to_params("FINAL").grid.along_field  # the camera's voxels
    assert reports[-1][0] == {"INFO"} and "baking Final" in reports[-1][1]


def test_add_falls_back_past_the_memory_limit_with_a_warning_and_its_settings_follow(addon, monkeypatch):
    physics_bake = module(addon, "physics.bake")
    small_night_scene(160, 90)  # voxels no other test of the session bakes (the cache is shared)
    monkeypatch.setattr(physics_bake, "FIT_MEMORY_LIMIT_MB", 0.01)  # even 4 rungs coarser do not fit
    reports = []
    assert plain_add_operator(addon, reports).execute(bpy.context) == {"CANCELLED"}
    assert reports[-1][0] == {"ERROR"} and "memory limit" in reports[-1][1]
    assert not any(o.type == "VOLUME" for o in bpy.data.objects)  # nothing half-made is left
    assert not any(m.name.startswith("Aurora Emission") for m in bpy.data.materials)
    # A limit that the voxel one rung coarser fits: the warning names both, Voxel Pixels follows.
    camera = module(addon, "physics.camera")
    reports.clear()
    monkeypatch.setattr(physics_bake, "FIT_MEMORY_LIMIT_MB", 1e9)
    assert plain_add_operator(addon, reports, quality="PREVIEW").execute(bpy.context) == {"FINISHED"}
    obj_params = bpy.context.active_object.aurora.to_params("FINAL")
    bpy.data.objects.remove(bpy.context.active_object)
    fallback = camera.coarser_voxel(obj_params.grid.voxel_size_m, 1)
    coarse = module(addon, "physics.params").with_overrides(
        obj_params, {"grid.voxel_size_m": fallback, "grid.along_field": camera.along_field_for_voxel(fallback)}
    )
    n_asked, n_coarse = (physics_bake.bake_grids(p, workers=1)[0].n_line_blocks for p in (obj_params, coarse))
    assert n_asked > n_coarse + 2
    monkeypatch.setattr(physics_bake, "FIT_MEMORY_LIMIT_MB", 0.5 * (n_asked + n_coarse) * 512 * 4 / 1e6)
    reports.clear()
    assert plain_add_operator(addon, reports).execute(bpy.context) == {"FINISHED"}
    obj = bpy.context.active_object
    warnings = [message for kind, message in reports if kind == {"WARNING"}]
    assert len(warnings) == 1 and "Voxel Pixels set to" in warnings[0], reports
    assert obj.aurora.parameter_hash == obj.aurora.to_params("FINAL").parameter_hash() == coarse.parameter_hash()


def test_bake_twice_reuses_the_cache_and_new_settings_bake_anew(addon):
    obj = add()
    first_file = obj.data.filepath
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    assert obj.aurora.bake_status == "cached bake reused" and obj.data.filepath == first_file
    obj.aurora.energy_flux = 20.0
    assert bpy.ops.aurora.bake(quality="FINAL") == {"FINISHED"}
    assert obj.data.filepath != first_file and obj.aurora.bake_status.startswith("baked in")
    assert obj.data.grids.load() and len(obj.data.grids) == 3


def test_cancelled_bake_keeps_the_previous_bake(addon):
    obj = add()
    old_file = Path(bpy.path.abspath(obj.data.filepath))
    old_bytes = old_file.read_bytes()
    obj.aurora.seed = 12345
    baking = module(addon, "aurora_addon.baking")
    path, job = baking.job_for(obj.aurora.to_params())
    assert job is not None
    job.start()
    job.cancel()
    job.join(60)
    assert job.done and job.cancelled and not path.exists()
    assert obj.data.filepath == bpy.path.relpath(str(old_file)) or Path(bpy.path.abspath(obj.data.filepath)) == old_file
    assert old_file.read_bytes() == old_bytes


def test_bake_all_bakes_every_aurora(addon):
    first, second = add(), add("homogeneous_arc")
    for obj in (first, second):
        obj.aurora.seed += 1
    assert bpy.ops.aurora.bake_all(quality="PREVIEW") == {"FINISHED"}
    for obj in (first, second):
        assert obj.aurora.parameter_hash == obj.aurora.to_params("PREVIEW").parameter_hash()


def test_clear_cache_keeps_bakes_in_use(addon):
    obj = add()
    in_use = Path(bpy.path.abspath(obj.data.filepath))
    assert bpy.ops.aurora.clear_cache("EXEC_DEFAULT") == {"FINISHED"}
    assert in_use.exists()  # (what else it removes: tests/blender/test_cache_trust.py)


def test_undo_after_add_removes_the_aurora(addon):
    bpy.ops.ed.undo_push(message="empty file")  # the stack needs a step to return to
    bpy.ops.ed.undo_push(message="before add")
    add()
    assert any(o.type == "VOLUME" for o in bpy.data.objects)
    bpy.ops.ed.undo()
    assert not any(o.type == "VOLUME" for o in bpy.context.scene.objects)


def test_user_presets_save_list_load_and_remove(addon):
    presets = module(addon, "aurora_addon.presets")
    obj = add()
    obj.aurora.fold_stage = 0.2
    assert bpy.ops.aurora.save_preset(name="My Curtain") == {"FINISHED"}
    assert "user:My Curtain" in {item[0] for item in presets.items()}
    copy = add("user:My Curtain")
    assert copy.aurora.fold_stage == pytest.approx(0.2)
    assert bpy.ops.aurora.remove_preset("EXEC_DEFAULT", name="My Curtain") == {"FINISHED"}
    assert "user:My Curtain" not in {item[0] for item in presets.items()}
    with pytest.raises(RuntimeError, match="invalid"):
        bpy.ops.aurora.save_preset(name="../escape")


def test_malformed_user_preset_gives_its_message_and_breaks_nothing(addon):
    presets = module(addon, "aurora_addon.presets")
    folder = presets.user_dir(create=True)
    bad = folder / "broken.toml"
    bad.write_text("seed = 1\n[grid]\nvoxel_size_m = 'big'\n", encoding="utf-8")
    try:
        with pytest.raises(RuntimeError, match=r"broken\.toml.*voxel_size_m"):
            bpy.ops.aurora.add(preset="user:broken")
        assert not any(o.type == "VOLUME" for o in bpy.data.objects)
        assert add("homogeneous_arc").type == "VOLUME"  # the others still load
    finally:
        bad.unlink()


def _malformed_cases():
    """The malformed preset texts of tests/physics/test_presets.py (one list for both suites)."""
    spec = importlib.util.spec_from_file_location(
        "physics_test_presets", Path(__file__).resolve().parents[1] / "physics" / "test_presets.py"
    )
    source = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(source)
    return source.MALFORMED


def test_malformed_user_presets_break_nothing_else_in_the_listing(addon):
    # a user folder holding a good preset and every malformed case, read through the add-on's
    # own listing (presets.items(), what the Add menu shows) and loader (presets.load)
    presets = module(addon, "aurora_addon.presets")
    params = module(addon, "physics.params")
    folder = presets.user_dir(create=True)
    written = [folder / "good.toml"]
    written[0].write_text((Path(params.PRESETS_DIR) / "rays.toml").read_text(encoding="utf-8"), encoding="utf-8")
    for case, (text, _) in _malformed_cases().items():
        written.append(folder / f"zz_{case}.toml")
        written[-1].write_text(text, encoding="utf-8")
    try:
        listed = [identifier for identifier, _, _ in presets.items()]
        assert listed[: len(params.available_presets())] == params.available_presets()  # bundled first
        assert set(listed) == set(params.available_presets()) | {f"user:{p.stem}" for p in written}
        loaded, failed = {}, {}
        for identifier in listed:
            try:
                loaded[identifier] = presets.load(identifier)
            except ValueError as error:
                failed[identifier] = str(error)
        assert set(failed) == {f"user:{p.stem}" for p in written[1:]}
        for identifier, message in failed.items():
            assert f"{identifier[len('user:') :]}.toml" in message  # each names its own file
        assert loaded["user:good"] == params.load_preset("rays")
        for name in params.available_presets():
            assert loaded[name] == params.load_preset(name)
    finally:
        for path in written:
            path.unlink()


def test_preview_job_swaps_in_coarse_grids_after_a_change(addon):
    preview = module(addon, "aurora_addon.preview")
    obj = add()
    obj.aurora.fold_amplitude_km = 8.0
    preview._pending[obj.name] = 0.0  # what the debounced timer does once changes settle
    for _tick in range(2000):  # the timer's own polling; a bound instead of a clock
        if preview._tick(obj.name) is None:
            break
        time.sleep(preview.POLL_S)
    else:
        pytest.fail("the preview job never finished")
    assert obj.aurora.parameter_hash == obj.aurora.to_params("PREVIEW").parameter_hash()
    assert obj.aurora.bake_status.startswith("preview in")


class RecordingLayout:
    """A stand-in for UILayout under ``blender -b`` (which has no regions to draw into).

    Every ``prop`` must name a real RNA property of real data and every operator a registered
    one, so the panels' draw code is checked against Blender's own definitions.
    """

    def __init__(self, calls):
        self.calls = calls
        self.use_property_split = self.use_property_decorate = self.enabled = False

    def _child(self, *args, **kwargs):
        return RecordingLayout(self.calls)

    row = column = box = split = _child

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, f"{data} has no property {name!r}"
        self.calls.append(name)

    def operator(self, idname, **kwargs):
        category, _, name = idname.partition(".")
        assert hasattr(getattr(bpy.ops, category), name), idname
        self.calls.append(idname)
        return type("Props", (), {})()

    def operator_menu_enum(self, idname, prop, **kwargs):
        self.operator(idname)

    def label(self, **kwargs):
        self.calls.append(kwargs.get("text", ""))


from bpy_helpers import REPO  # noqa: E402


@pytest.mark.parametrize("preset", sorted(p.stem for p in (REPO / "presets").glob("*.toml")))
def test_every_panel_draws_for_the_aurora(addon, preset):
    assert bpy.ops.aurora.add(preset=preset, quality="PREVIEW") == {"FINISHED"}
    panels = module(addon, "aurora_addon.panels")
    settings = bpy.context.active_object.aurora
    for mode, use_site in (("FLUX", False), ("KR", True), ("IBC", False)):  # every branch of the draw code
        settings.brightness_mode, settings.use_site = mode, use_site
        for panel in panels.CLASSES:
            if hasattr(panel, "poll") and not panel.poll(bpy.context):
                continue
            calls = []
            # The panel's own methods on a plain object (registered Panel classes cannot be instanced).
            mixins = tuple(b for b in panel.__mro__[1:] if b.__module__ == panel.__module__)
            plain = type("Plain", mixins, {k: v for k, v in vars(panel).items() if not k.startswith("__")})()
            plain.layout = RecordingLayout(calls)
            panel.draw(plain, bpy.context)
            assert calls, panel.__name__


def drive_modal_bake(addon, obj, events):
    """Run aurora.bake's modal code path (no event loop under -b): execute, then feed events."""
    bake_ops = module(addon, "operators.bake")
    reports = []
    queue = type(
        "Queue",
        (bake_ops._BakeQueue,),
        {
            "interactive": staticmethod(lambda context: True),
            "listen": lambda self, context: None,  # the test feeds the events itself
            "targets": lambda self, context: [obj],
            "report": lambda self, kind, message: reports.append((kind, message)),
        },
    )()
    queue.quality = "FINAL"
    state = queue.execute(bpy.context)
    assert state == {"RUNNING_MODAL"}
    for event in events(queue):
        state = queue.modal(bpy.context, type("Event", (), {"type": event})())
        if state in ({"FINISHED"}, {"CANCELLED"}):
            break
    return state, reports


def test_modal_bake_polls_the_worker_and_applies_the_result(addon):
    obj = add()
    obj.aurora.seed += 3

    def timer_until_done(queue):
        for _ in range(2000):
            yield "MOUSEMOVE" if _ % 2 else "TIMER"
            if queue._job is not None and not queue._job.done:
                time.sleep(0.02)

    state, reports = drive_modal_bake(addon, obj, timer_until_done)
    assert state == {"FINISHED"} and reports[-1][0] == {"INFO"}
    assert obj.aurora.parameter_hash == obj.aurora.to_params().parameter_hash()


def test_escape_cancels_the_modal_bake_and_keeps_the_previous_one(addon):
    obj = add()
    old_file = obj.data.filepath
    obj.aurora.seed += 5
    new_path = module(addon, "aurora_addon.cache").cache_file(obj.aurora.to_params())
    state, reports = drive_modal_bake(addon, obj, lambda queue: ["ESC"])
    assert state == {"CANCELLED"} and reports[-1][0] == {"WARNING"}
    assert obj.data.filepath == old_file and obj.aurora.bake_status == "cancelled: previous bake kept"
    assert not new_path.exists()
