# SPDX-License-Identifier: GPL-3.0-or-later
"""Property groups: ``Object.aurora`` (one per aurora object) and ``Scene.aurora``.

Settings live on each aurora object, so several auroras coexist in one scene. The editable
settings mirror physics parameters; their bounds, units and tooltips come from the one range
table, :data:`physics.params.PARAMETER_RANGES`, never written twice. The preset's full
validated parameters are kept as JSON (``params_json``); :meth:`AuroraObjectProperties.to_params`
applies the edited settings on top of them through :func:`physics.edits.apply_edits` (tested without bpy).
"""

from __future__ import annotations

import json

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty, StringProperty

from ..physics import params as physics_params
from ..physics.quality import PREVIEW_VOXEL_FACTOR

INT32_MAX = 2**31 - 1

VOXEL_PIXELS_RANGE: tuple[float, float] = (0.1, 4.0)
"""Bounds of Voxel Pixels (both exact in float32). A Final bake from the camera falls back to
coarser voxels only as far as the maximum can give them (:meth:`AuroraObjectProperties.fallback_rungs`),
so the settings always give the voxel baked (:func:`.baking.keep_fallback`)."""

SETTINGS: tuple[tuple[str, str, str], ...] = (
    # (property, parameter key, panel)
    ("seed", "seed", "FORM"),
    ("top_km", "sheet.top_km", "FORM"),
    ("bottom_km", "sheet.bottom_km", "FORM"),
    ("thickness_km", "sheet.thickness_km", "FORM"),
    ("wavelength_km", "sheet.wavelength_km", "FORM"),
    ("phase_shift_deg", "sheet.phase_shift_deg", "FORM"),
    ("points_per_wave", "sheet.points_per_wave", "FORM"),
    ("layers", "sheet.layers", "FORM"),
    ("count", "sheet.count", "FORM"),
    ("spacing_km", "sheet.spacing_km", "FORM"),
    ("fold_spacing_points", "sheet.fold_spacing_points", "FOLDS"),
    ("fold_width_km", "sheet.fold_width_km", "FOLDS"),
    ("fold_amplitude_km", "sheet.fold_amplitude_km", "FOLDS"),
    ("fold_stage", "sheet.fold_stage", "FOLDS"),
    ("fold_evolution", "sheet.fold_evolution", "FOLDS"),
    ("fold_evolution_period_s", "sheet.fold_evolution_period_s", "FOLDS"),
    ("energy_kev", "sheet.energy_kev", "ELECTRONS"),
    ("energy_flux", "sheet.energy_flux", "ELECTRONS"),
    ("brightness_variation", "sheet.brightness_variation", "ELECTRONS"),
    ("brightness_scale_km", "sheet.brightness_scale_km", "ELECTRONS"),
    ("inclination_deg", "field.inclination_deg", "FIELD"),
    ("declination_deg", "field.declination_deg", "FIELD"),
    ("latitude_deg", "field.latitude_deg", "SITE"),
    ("longitude_deg", "field.longitude_deg", "SITE"),
    ("year", "field.year", "SITE"),
    ("per_point", "beams.per_point", "QUALITY"),
    ("voxel_size_m", "grid.voxel_size_m", "QUALITY"),
    ("time_samples", "grid.time_samples", "QUALITY"),
    ("curl_speed_kms", "sheet.curl_speed_kms", "MOTION"),
    ("pulse_period_s", "sheet.pulse_period_s", "PULSATION"),
    ("pulse_phase", "sheet.pulse_phase", "PULSATION"),
    ("pulse_duty", "sheet.pulse_duty", "PULSATION"),
    ("flicker_hz", "sheet.flicker_hz", "PULSATION"),
    ("flicker_fraction", "sheet.flicker_fraction", "PULSATION"),
)
"""Editable settings: Blender property name, physics parameter key, panel that shows it."""

UNIT_SUFFIX = {
    "km": " (km)",
    "deg": " (°)",
    "keV": " (keV)",
    "m": " (m)",
    "yr": "",
    "erg cm^-2 s^-1": " (erg/cm²/s)",
    "km/s": " (km/s)",
    "s": " (s)",
    "Hz": " (Hz)",
}


def _label(name: str, unit: str) -> str:
    base = name
    for suffix in ("_kms", "_km", "_deg", "_kev", "_m", "_s", "_hz"):
        if base.endswith(suffix):
            base = base[: -len(suffix)]
    return base.replace("_", " ").title() + UNIT_SUFFIX.get(unit, "")


def _defaults() -> dict[str, object]:
    """Default of each parameter key, from the physics dataclasses."""
    defaults = physics_params.AuroraParams().to_dict()
    flat: dict[str, object] = {"seed": defaults["seed"]}
    for section in ("field", "beams", "grid"):
        flat.update({f"{section}.{k}": v for k, v in defaults[section].items()})
    flat.update({f"sheet.{k}": v for k, v in defaults["sheets"][0].items()})
    return flat


def camera_pixel(scene) -> tuple[tuple[float, ...], float] | None:
    """The scene camera's position (m) and the angle of one of its pixels (rad), or None without
    a perspective or equisolid fisheye camera (orthographic, other panoramic kinds).

    The sensor fit is Cycles' for both kinds (``blender_camera_sensor_size``): the fitted side's
    sensor size spans the image's width or height. The equisolid fisheye (the Scene panel's
    all-sky camera) is equal-area: one pixel's angle is its pitch over the focal length
    everywhere in the frame (:func:`physics.camera.fisheye_pixel_angle_rad`)."""
    from ..physics import camera as physics_camera

    cam = scene.camera if scene is not None else None
    if cam is None or cam.type != "CAMERA":
        return None
    data = cam.data
    fisheye = data.type == "PANO" and getattr(data, "panorama_type", None) == "FISHEYE_EQUISOLID"
    if data.type != "PERSP" and not fisheye:
        return None
    render = scene.render
    width = max(1, round(render.resolution_x * render.resolution_percentage / 100))
    height = max(1, round(render.resolution_y * render.resolution_percentage / 100))
    fit_width = data.sensor_fit == "HORIZONTAL" or (data.sensor_fit == "AUTO" and width >= height)
    sensor = data.sensor_width if data.sensor_fit != "VERTICAL" else data.sensor_height
    pixels = width if fit_width else height
    position = tuple(float(v) for v in cam.matrix_world.translation)
    if fisheye:
        return position, physics_camera.fisheye_pixel_angle_rad(data.fisheye_lens, sensor, pixels)
    return position, physics_camera.pixel_angle_rad(data.lens, sensor, pixels)


def camera_voxel_size(aurora_params, scene, pixels_per_voxel: float | None = None) -> float | None:
    """Voxel edge from the scene camera's pixel footprint (None without a perspective or equisolid
    fisheye camera)."""
    from ..physics import camera as physics_camera

    pixel = camera_pixel(scene)
    if pixel is None:
        return None
    if pixels_per_voxel is None:
        pixels_per_voxel = physics_camera.DEFAULT_PIXELS_PER_VOXEL
    return physics_camera.voxel_size_for_camera(aurora_params, pixel[0], pixel[1], pixels_per_voxel=pixels_per_voxel)


def _on_setting_changed(self, context):
    from . import preview

    preview.schedule(self.id_data)


def float32_inside(low: float, high: float) -> tuple[float, float]:
    """The float32 bounds nearest ``[low, high]`` from inside: Blender stores float properties as
    float32, and float32(0.01) < 0.01 would make the property's own minimum fail the physics."""
    lo, hi = np.float32(low), np.float32(high)
    if float(lo) < low:
        lo = np.nextafter(lo, np.float32(np.inf))
    if float(hi) > high:
        hi = np.nextafter(hi, np.float32(-np.inf))
    return float(lo), float(hi)


def _property_from_range(name: str, key: str, default):
    """A Blender property whose bounds, unit and tooltip come from the range table."""
    valid = physics_params.PARAMETER_RANGES[key]
    description = valid.description + (f" [{valid.unit}]" if valid.unit else "")
    label = _label(name, valid.unit)
    if isinstance(valid.min, int) and isinstance(valid.max, int):
        low, high = max(int(valid.min), -INT32_MAX), min(int(valid.max), INT32_MAX)
        value = int(default) if default is not None else low
        return IntProperty(
            name=label,
            description=description,
            default=min(max(value, low), high),
            min=low,
            max=high,
            update=_on_setting_changed,
        )
    value = float(default) if default is not None else float(valid.min)
    low, high = float32_inside(valid.min, valid.max)
    return FloatProperty(
        name=label,
        description=description,
        default=min(max(value, low), high),
        min=low,
        max=high,
        update=_on_setting_changed,
        precision=3,
    )


def _update_exposure(self, context):
    # Exposure rescales the material's gain node; auroras that move also need their blur re-baked.
    from . import baking, scene_build

    scene = context.scene if context else None
    scene_build.update_exposure(scene)
    if scene is not None:
        for obj in baking.aurora_objects(scene):
            if any(obj.aurora.drift_kms):
                preview.schedule(obj)


def _settings_annotations() -> dict[str, object]:
    defaults = _defaults()
    annotations = {name: _property_from_range(name, key, defaults.get(key)) for name, key, _ in SETTINGS}
    annotations["year"] = _property_from_range("year", "field.year", 2025.0)
    annotations["latitude_deg"] = _property_from_range("latitude_deg", "field.latitude_deg", 69.65)
    annotations["longitude_deg"] = _property_from_range("longitude_deg", "field.longitude_deg", 18.96)
    return annotations


class AuroraObjectProperties(bpy.types.PropertyGroup):
    """Per-object aurora settings and bake record."""

    __annotations__ = {
        **_settings_annotations(),
        "use_site": BoolProperty(
            name="Field from Site",
            description="Take the field direction from IGRF-14 at a site and date instead of inclination/declination",
            default=False,
            update=_on_setting_changed,
        ),
        "drift_kms": FloatVectorProperty(
            name="Drift (km/s)",
            description="Drift velocity east, north of every sheet in km/s: moves the aurora across "
            "the exposure (exposure blur; the seed's arcs drift at e.g. 2.5 km/s)",
            size=2,
            default=(0.0, 0.0),
            min=physics_params.PARAMETER_RANGES["sheet.drift_kms"].min,
            max=physics_params.PARAMETER_RANGES["sheet.drift_kms"].max,
            update=_on_setting_changed,
        ),
        "spectrum": EnumProperty(
            name="Spectrum",
            description="Energy spectrum of the precipitating electrons",
            items=(
                ("mono", "Monoenergetic", "All electrons at the given energy (Fang et al. 2010)"),
                ("maxwellian", "Maxwellian", "Maxwellian of characteristic energy E0, mean 2 E0 (Fang et al. 2008)"),
            ),
            default="mono",
            update=_on_setting_changed,
        ),
        "brightness_mode": EnumProperty(
            name="Brightness",
            description="Set the aurora's brightness as an energy flux or as a 557.7 nm column brightness",
            items=(
                ("FLUX", "Energy Flux", "Precipitating energy flux in erg cm⁻² s⁻¹"),
                ("KR", "Kilorayleigh", "557.7 nm vertical column brightness in kR; the flux is solved for it"),
                ("IBC", "IBC Class", "International Brightness Coefficient I-IV (1, 10, 100, 1000 kR of 557.7 nm)"),
            ),
            default="FLUX",
            update=_on_setting_changed,
        ),
        "brightness_kr": _property_from_range("brightness_kr", "sheet.brightness_kr", 10.0),
        "ibc": EnumProperty(
            name="IBC Class",
            description="International Brightness Coefficient of the 557.7 nm line",
            items=tuple(
                (key, key, f"IBC {key} ({label} of 557.7 nm)")
                for key, label in (("I", "1 kR"), ("II", "10 kR"), ("III", "100 kR"), ("IV", "1000 kR"))
            ),
            default="II",
            update=_on_setting_changed,
        ),
        "voxel_auto": BoolProperty(
            name="Voxel Size from Camera",
            description="Final bakes take the voxel edge from the scene camera's pixel footprint at the nearest "
            "emission (Voxel Pixels footprints, snapped to quarter octaves, 64 m - 4 km), in field-aligned grids "
            "whose voxels are 4 times longer along the magnetic field (at most 1.45 km; below 100 m across, as much "
            "longer as keeps a 100 m voxel's volume): converged at the render's resolution "
            "(docs/performance.md). Finer frames bake longer; a bake whose grids would pass the camera bakes' "
            "memory limit bakes up to four quarter octaves coarser and raises Voxel Pixels to match. Without a "
            "perspective or equisolid fisheye scene camera, and for previews, the Voxel Size is used",
            default=True,
            update=_on_setting_changed,
        ),
        "voxel_pixels": FloatProperty(
            name="Voxel Pixels",
            description="Voxel edge across the field in pixel footprints when the size comes from the camera: "
            "two thirds keep the default preset's voxel error near 1 % at 960x540 (docs/performance.md); "
            "light sharper than a third of a pixel (rays seen by a wide or small frame) takes 3/4 of that; "
            "larger bakes faster and softer",
            default=2.0 / 3.0,
            min=VOXEL_PIXELS_RANGE[0],
            max=VOXEL_PIXELS_RANGE[1],
            update=_on_setting_changed,
        ),
        "quality": EnumProperty(
            name="Quality",
            description="Preview bakes coarse voxels for quick feedback; Final bakes converged voxels "
            "(from the camera by default)",
            items=(
                ("PREVIEW", "Preview", f"Voxels {PREVIEW_VOXEL_FACTOR:g}× the final size"),
                ("FINAL", "Final", "Voxels from the camera (Voxel Size from Camera) or the Voxel Size, and the beams"),
            ),
            default="FINAL",
            update=_on_setting_changed,
        ),
        "preset": StringProperty(name="Preset", description="Form preset this aurora was created from"),
        "params_json": StringProperty(
            name="Base Parameters",
            description="Validated parameters (JSON) of the preset, placed for the camera; settings apply on top",
            options={"HIDDEN"},
        ),
        "parameter_hash": StringProperty(
            name="Parameter Hash", description="SHA-256 of the parameters of the loaded bake"
        ),
        "cache_file": StringProperty(
            name="Cache File",
            description="Baked OpenVDB file (three emission grids in photons cm⁻³ s⁻¹)",
            subtype="FILE_PATH",
            options={"PATH_SUPPORTS_BLEND_RELATIVE"},  # the cache sits at //aurora_cache
        ),
        "bake_seconds": FloatProperty(
            name="Last Bake Time", description="Wall-clock time of the last bake in seconds", min=0.0
        ),
        "emission_points": IntProperty(
            name="Emission Points", description="Electron deflection (emission) points in the last bake", min=0
        ),
        "bake_status": StringProperty(name="Status", description="Outcome of the last bake"),
        "drift_keyframed": BoolProperty(
            name="Drift Keyframed",
            description="The drift is carried by keyframes on the object's location (Cycles motion blur blurs it); "
            "the bakes keep the sheets in their own frame",
            default=False,
            update=_on_setting_changed,
        ),
        "sequence_folder": StringProperty(
            name="Sequence Folder",
            description="Folder of the baked VDB sequence (aurora_0001.vdb, …)",
            subtype="DIR_PATH",
            options={"PATH_SUPPORTS_BLEND_RELATIVE"},
        ),
        "sequence_status": StringProperty(name="Animation", description="Outcome of the last animation bake"),
    }

    def base_params(self):
        """The preset's parameters this aurora started from (validated)."""
        if not self.params_json:
            raise ValueError(f"aurora '{self.id_data.name}' has no base parameters; add it again from a preset")
        return physics_params.AuroraParams.from_dict(json.loads(self.params_json))

    def load_settings(self, aurora_params) -> None:
        """Show ``aurora_params`` in the settings (first sheet for sheet keys), without re-baking."""
        data = aurora_params.to_dict()
        with preview.suspended():
            for name, key, _ in SETTINGS:
                section, _, field = key.partition(".")
                if key == "seed":
                    value = data["seed"]
                elif section == "sheet":
                    value = data["sheets"][0].get(field)
                else:
                    value = data[section].get(field)
                if value is not None:
                    # An integer beyond Blender's 32-bit properties (a seed up to 2^63 - 1) shows
                    # clamped; physics.edits keeps the preset's own value until the user edits it.
                    setattr(self, name, min(value, INT32_MAX) if isinstance(value, int) else value)
            self.use_site = aurora_params.field.uses_site
            first = aurora_params.sheets[0]
            self.drift_kms = first.drift_kms
            self.spectrum = first.spectrum
            if first.brightness_kr is None:
                self.brightness_mode = "FLUX"
            else:
                self.brightness_mode = "KR"
                self.brightness_kr = first.brightness_kr

    @staticmethod
    def _scene_site(scene) -> tuple[float, float, float]:
        """(latitude, longitude, decimal year) of the scene's one site and time."""
        from . import sky

        latitude, longitude, _time = sky.site(scene)
        return latitude, longitude, sky.decimal_year(scene)

    def voxels_from_camera(self, quality: str | None = None) -> bool:
        """True when a bake at ``quality`` (default: this aurora's) takes its voxels from the scene
        camera: *Voxel Size from Camera* on, a Final bake, and a perspective or equisolid fisheye
        scene camera (:func:`camera_pixel`)."""
        return self.voxel_auto and (quality or self.quality) == "FINAL" and camera_pixel(bpy.context.scene) is not None

    def fallback_rungs(self, aurora_params) -> int:
        """Most quarter-octave rungs a Final bake of ``aurora_params`` from the camera may fall back
        past the memory limit: :data:`physics.bake.FALLBACK_RUNGS`, fewer where the voxel would be
        coarser than Voxel Pixels' maximum gives (the settings could not give that bake again)."""
        from ..physics import bake
        from ..physics import camera as physics_camera

        coarsest = camera_voxel_size(aurora_params, bpy.context.scene, VOXEL_PIXELS_RANGE[1])
        if coarsest is None:
            return 0
        rungs = physics_camera.rungs_between(aurora_params.grid.voxel_size_m, coarsest)
        return max(0, min(bake.FALLBACK_RUNGS, rungs))

    def camera_note(self, quality: str | None = None) -> str | None:
        """The sentence to tell the user when *Voxel Size from Camera* cannot apply to a Final bake
        (no perspective or equisolid fisheye scene camera), else None."""
        if not self.voxel_auto or (quality or self.quality) != "FINAL" or self.voxels_from_camera(quality):
            return None
        return (
            f"no perspective or equisolid fisheye scene camera: Voxel Size from Camera baked the Voxel Size, "
            f"{self.voxel_size_m:g} m, instead"
        )

    def to_params(self, quality: str | None = None):
        """Validated parameters: the base preset with every edited setting applied
        (:func:`physics.edits.apply_edits` holds the merge rules).

        Raises ``ValueError`` naming the parameter, value and valid range.
        """
        from ..physics.brightness import IBC_CLASSES
        from ..physics.edits import SITE_KEYS, Edits, apply_edits

        scene = bpy.context.scene
        edits = Edits(
            values={key: getattr(self, name) for name, key, _ in SETTINGS if key not in SITE_KEYS},
            drift_kms=tuple(float(v) for v in self.drift_kms),
            spectrum=self.spectrum,
            brightness_kr={"FLUX": None, "KR": self.brightness_kr, "IBC": IBC_CLASSES[self.ibc] / 1e3}[
                self.brightness_mode
            ],
            # One site and time per scene (scene.aurora_sky) feed the field, the stars and the Moon;
            # the per-object latitude/longitude/year are kept only to migrate older files (sky.migrate_site).
            site=self._scene_site(scene) if self.use_site else None,
            shutter_s=float(scene.aurora.shutter_s) if scene is not None else None,
            drift_keyframed=self.drift_keyframed,
        )
        voxel_for = None
        if self.voxel_auto:

            def voxel_for(aurora_params):
                return camera_voxel_size(aurora_params, bpy.context.scene, self.voxel_pixels)

        return apply_edits(self.base_params(), edits, quality=quality or self.quality, voxel_for=voxel_for)


def _update_aurora_layer(self, context):
    """Turning the layer off gives the aurora back to Cycles (camera rays, film, compositor nodes)."""
    if not self.use_aurora_layer and context is not None and context.scene is not None:
        from . import layer

        layer.restore_cycles(context.scene)


class AuroraSceneProperties(bpy.types.PropertyGroup):
    """Photographic exposure of the scene's camera, applied to every aurora material; preview."""

    iso: FloatProperty(
        name="ISO",
        description="Sensor sensitivity (ISO arithmetic speed)",
        default=3200.0,
        min=25.0,
        max=409600.0,
        soft_max=25600.0,
        update=_update_exposure,
    )
    f_number: FloatProperty(
        name="f-number",
        description="Aperture f-number N",
        default=2.8,
        min=0.7,
        max=64.0,
        soft_max=22.0,
        update=_update_exposure,
    )
    shutter_s: FloatProperty(
        name="Shutter (s)",
        description="Exposure time in seconds",
        default=8.0,
        min=1.0e-4,
        max=3600.0,
        soft_max=60.0,
        update=_update_exposure,
    )
    time_mode: EnumProperty(
        name="Time",
        description="How much aurora time one frame stands for",
        items=(
            (
                "TIME_LAPSE",
                "Time-Lapse",
                "One frame is Interval seconds of aurora time, exposed for the Shutter "
                "(photographers shoot every 2-20 s)",
            ),
            (
                "REAL_TIME",
                "Real Time",
                "One frame is 1/fps s of aurora time (the seed's animations run at 60 fps); "
                "the Shutter must fit in a frame",
            ),
        ),
        default="TIME_LAPSE",
    )
    interval_s: FloatProperty(
        name="Interval (s)",
        description="Time-lapse: aurora seconds between frames (at least the Shutter)",
        default=10.0,
        min=0.01,
        max=3600.0,
        soft_max=60.0,
    )
    live_preview: BoolProperty(
        name="Live Preview",
        description="Re-bake the active aurora at preview quality shortly after each change",
        default=True,
    )
    use_aurora_layer: BoolProperty(
        name="Aurora Layer",
        description="Render the aurora as a noise-free forward-mapped layer composited behind the Cycles "
        "foreground (Render Aurora Layer computes it); off: Cycles renders the aurora volume",
        default=False,
        update=_update_aurora_layer,
    )
    layer_workers: IntProperty(
        name="Layer Workers",
        description="Worker processes for the aurora layer (0: every core but one, every core in a background render)",
        default=0,
        min=0,
        max=64,
    )
    layer_quality: EnumProperty(
        name="Layer Quality",
        description="How exactly the aurora layer images each voxel",
        items=(
            (
                "FINAL",
                "Final",
                "Where a cubic voxel images a pixel or more, splat its trilinear field on a lattice 3 points "
                "per voxel edge: the footprint Cycles draws (slower); field-aligned voxels as in Draft",
            ),
            (
                "DRAFT",
                "Draft",
                "Each voxel a Gaussian at its centre: several times faster where voxels image a pixel or more, "
                "less exact in shape (the same light)",
            ),
        ),
        default="FINAL",
    )


from . import preview  # noqa: E402  (preview imports this module's names lazily)

CLASSES = (AuroraObjectProperties, AuroraSceneProperties)
