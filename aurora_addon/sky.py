# SPDX-License-Identifier: GPL-3.0-or-later
"""The star sky: dark-sky world, catalogue stars, optional Moon, on the aurora's photometric scale.

:func:`build_sky` reads ``scene.aurora_sky`` (the one site and UTC time of the scene) and builds

-   a world whose background is the natural night sky (``physics.nightsky``) in cd m⁻², per
    direction in nodes: airglow with its van Rhijn brightening, extinction, moonlit sky;
-   a mesh of star disks: one hexagon per catalogue star at its apparent place
    (``physics.astronomy``), angular radius θ from the camera's pixel, emitting
    L = E T / Ω (E the star's illuminance, T its extinction, Ω the disk's solid angle) so
    its image flux is exactly E T whatever the resolution or lens; camera and glossy rays only;
-   with ``use_moon``: the Moon's disk (a sphere lit in its shader from the Sun's direction,
    calibrated to the Krisciunas & Schaefer illuminance) and a sun lamp of that illuminance.

Everything it makes carries the custom property :data:`SKY_TAG`; a rebuild removes those
datablocks and nothing else. Every value is physical (cd m⁻², lx) times the exposure gain of
``scene.aurora`` (:func:`.scene_build.exposure_gain`), rewritten by
:func:`.scene_build.update_exposure` when the exposure changes.
"""

from __future__ import annotations

import math

import bpy
import numpy as np
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, FloatProperty, StringProperty

from ..physics import astronomy, extinction, nightsky, stars
from . import nodes

SKY_TAG = "aurora_sky"
"""Custom property on every datablock :func:`build_sky` makes (value: what it is)."""

STAR_RADIANCE = "aurora_star_radiance"
"""Face attribute of the star mesh: the disk's mean RGB luminance L = E T / Ω in cd m⁻² (before the gain)."""

STAR_PROFILE = "aurora_star_profile"
"""Point attribute of the star mesh: 1 − ρ, ρ the hexagonal radius over the disk's (1 at the centre)."""

STAR_PROFILE_POWER = 1
"""Radial profile of a star's disk, L(ρ) = L̄ · (n+1)(n+2)/2 · (1 − ρ)^n (mean L̄ over the hexagon,
so the flux is E T for any n). A flat disk (n = 0) has a hard edge that a pixel's samples hit or
miss; a cone (n = 1) falls continuously to zero at the rim, an integrand that a pixel's few
stratified samples estimate far better (at 480×270, stars and sky only, a cone of 1.5 px radius
had about half the error of a flat disk of 0.75 px, which is as wide at half maximum)."""

ILLUMINANCE_KEY = "aurora_sky_illuminance_lx"
"""Custom property on the moonlight lamp: its strength per unit exposure gain (the illuminance in lx
times the max of its colour, which Blender's light colour cannot hold)."""

SKY_DISTANCE_FRACTION = 0.9
"""Stars and Moon sit at this fraction of the camera's far clip (behind every aurora)."""

DEFAULT_SKY_DISTANCE_M = 2.7e6
"""Sky distance without a scene camera (0.9 of the night scene's 3000 km far clip)."""

HEXAGON_AREA = 1.5 * math.sqrt(3.0)
"""Area of a regular hexagon of circumradius 1."""

DEFAULT_TIME_UTC = "2026-12-15T21:00:00Z"


def _on_site_changed(self, context):
    # Auroras whose field comes from IGRF take the site and date from here: re-bake their previews.
    from . import baking, preview

    scene = context.scene if context else None
    if scene is None:
        return
    for obj in baking.aurora_objects(scene):
        if obj.aurora.use_site:
            preview.schedule(obj)


def _on_extinction_changed(self, context):
    if context and context.scene:
        update_extinction(context.scene)


class AuroraSkyProperties(bpy.types.PropertyGroup):
    """The scene's one site and UTC time (field, stars, Moon) and the sky's settings."""

    latitude_deg: FloatProperty(
        name="Latitude (°)",
        description="Geodetic latitude of the observer, north positive [deg]",
        default=69.65,
        min=-90.0,
        max=90.0,
        update=_on_site_changed,
    )
    longitude_deg: FloatProperty(
        name="Longitude (°)",
        description="Longitude of the observer, east positive [deg]",
        default=18.96,
        min=-180.0,
        max=360.0,
        update=_on_site_changed,
    )
    time_utc: StringProperty(
        name="Time (UTC)",
        description="Date and time of the scene, ISO-8601 UTC, e.g. 2026-12-15T21:00:00Z",
        default=DEFAULT_TIME_UTC,
        update=_on_site_changed,
    )
    use_stars: BoolProperty(name="Stars", description="Catalogue stars at their apparent places", default=True)
    star_limit_v: FloatProperty(
        name="Faintest Star (V)",
        description="Faintest V magnitude drawn (the shipped catalogue reaches 7.0)",
        default=6.5,
        min=0.0,
        max=7.0,
    )
    star_size_px: FloatProperty(
        name="Star Size (px)",
        description="Angular radius of a star's disk in pixels of the scene camera (its brightness "
        "falls linearly to zero at the rim: the image is about this wide at half maximum); "
        "the star's total flux does not depend on it",
        default=1.5,
        min=0.25,
        max=8.0,
    )
    sky_zenith_luminance: FloatProperty(
        name="Zenith Sky (cd/m²)",
        description="Luminance of the moonless natural sky at the zenith in cd m⁻² "
        "(1.7e-4 at solar minimum to 2.5e-4 at maximum)",
        default=nightsky.DARK_ZENITH_LUMINANCE,
        min=0.0,
        max=1.0,
        precision=6,
    )
    use_moon: BoolProperty(
        name="Moon", description="The Moon for the site and time: disk, moonlight, moonlit sky", default=False
    )
    use_extinction: BoolProperty(
        name="Extinction",
        description="Dim the aurora, stars and Moon by 10^(-0.4 k X) with the airmass X of "
        "their elevation (k per line)",
        default=True,
        update=_on_extinction_changed,
    )
    aerosol_tau_550: FloatProperty(
        name="Aerosol Depth",
        description="Aerosol optical depth at 550 nm (0.05 clean polar air, 0.2-0.3 hazy)",
        default=0.05,
        min=0.0,
        max=3.0,
        update=_on_extinction_changed,
    )


def site(scene) -> tuple[float, float, str]:
    """Latitude, longitude (degrees) and ISO time of the scene (defaults without the property group)."""
    props = getattr(scene, "aurora_sky", None)
    if props is None:
        return 69.65, 18.96, DEFAULT_TIME_UTC
    return props.latitude_deg, props.longitude_deg, props.time_utc


def decimal_year(scene) -> float:
    """The scene's UTC time as a decimal year (for IGRF)."""
    from ..physics import igrf

    return igrf.decimal_year(astronomy.parse_utc(site(scene)[2]))


def line_k_for(scene, use_extinction: bool) -> np.ndarray:
    """Extinction k (mag/airmass) per auroral line for the scene's aerosol; zeros when off."""
    if not use_extinction:
        return np.zeros(3)
    props = getattr(scene, "aurora_sky", None)
    tau = props.aerosol_tau_550 if props is not None else 0.05
    return extinction.line_extinction_coefficients(aerosol_tau_550=tau)


def line_k(scene) -> np.ndarray:
    """:func:`line_k_for` with the scene's own ``use_extinction`` (on without the property group)."""
    props = getattr(scene, "aurora_sky", None)
    return line_k_for(scene, props.use_extinction if props is not None else True)


def v_k(scene) -> float:
    props = getattr(scene, "aurora_sky", None)
    tau = props.aerosol_tau_550 if props is not None else 0.05
    return float(extinction.extinction_coefficient(extinction.V_EFFECTIVE_NM, aerosol_tau_550=tau))


def update_extinction(scene) -> None:
    """Write the scene's k per line into every aurora material's extinction nodes."""
    from ..physics import constants

    k = line_k(scene)
    for material in bpy.data.materials:
        if material.node_tree is None:
            continue
        for line, value in zip(constants.LINES, k):
            node = material.node_tree.nodes.get(f"{nodes.EXTINCTION_K_PREFIX}{line}")
            if node is not None:
                node.outputs[0].default_value = float(value)


# --------------------------------------------------------------------------------------------
# Building


def _tagged(idblock, kind: str):
    idblock[SKY_TAG] = kind
    return idblock


def remove_sky(scene) -> None:
    """Remove every datablock a previous :func:`build_sky` made (objects, meshes, materials, lights, world)."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.lights):
        for block in [b for b in collection if b.get(SKY_TAG)]:
            collection.remove(block)
    for world in [w for w in bpy.data.worlds if w.get(SKY_TAG)]:
        if scene.world == world:
            scene.world = None
        bpy.data.worlds.remove(world)


def pixel_angle_rad(scene) -> float:
    """Angle of one pixel of the scene camera (largest over the frame), radians; 0.02° without one."""
    cam = scene.camera
    if cam is None or cam.type != "CAMERA":
        return math.radians(0.02)
    data = cam.data
    render = scene.render
    width = max(1, round(render.resolution_x * render.resolution_percentage / 100))
    height = max(1, round(render.resolution_y * render.resolution_percentage / 100))
    if data.type == "PANO":
        fov = getattr(data, "fisheye_fov", None) or getattr(getattr(data, "cycles", None), "fisheye_fov", math.pi)
        return fov / min(width, height)
    if data.type == "ORTHO":
        return math.radians(0.02)
    fit_width = data.sensor_fit == "HORIZONTAL" or (data.sensor_fit == "AUTO" and width >= height)
    sensor = data.sensor_width if data.sensor_fit != "VERTICAL" else data.sensor_height
    pixels = width if fit_width else height
    # Central pixel of a rectilinear lens: the largest angle per pixel.
    return 2.0 * math.atan(sensor / (2.0 * data.lens * pixels))


def sky_distance(scene) -> float:
    cam = scene.camera
    if cam is not None and cam.type == "CAMERA":
        return SKY_DISTANCE_FRACTION * cam.data.clip_end
    return DEFAULT_SKY_DISTANCE_M


def _emission_material(scene, name: str, kind: str):
    """Emission material: colour from a graph the caller fills, strength = exposure gain."""
    from .scene_build import EXPOSURE_NODE, exposure_gain

    material = _tagged(bpy.data.materials.new(name), kind)
    tree = nodes.node_tree(material)
    tree.nodes.clear()
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    output.location = (600, 0)
    emission = tree.nodes.new("ShaderNodeEmission")
    emission.location = (400, 0)
    gain = tree.nodes.new("ShaderNodeValue")
    gain.name = gain.label = EXPOSURE_NODE
    gain.location = (200, -200)
    gain.outputs[0].default_value = exposure_gain(scene)
    tree.links.new(gain.outputs[0], emission.inputs["Strength"])
    tree.links.new(emission.outputs[0], output.inputs["Surface"])
    # Seen by camera rays only: never sampled as lights. Thousands of emissive star triangles in
    # the light tree would send shadow rays through the aurora volume from every snow and tree hit;
    # the starlight on the ground is in the world background, the moonlight in its sun lamp.
    material.cycles.emission_sampling = "NONE"
    return material, tree, emission


def _camera_rays_only(obj, glossy: bool = True) -> None:
    # Seen directly and in mirrors (the lake); they light nothing (the world holds their diffuse light).
    obj.visible_diffuse = False
    obj.visible_shadow = False
    obj.visible_transmission = False
    obj.visible_volume_scatter = False
    obj.visible_glossy = glossy


def _star_mesh(scene, directions: np.ndarray, radiance_rgb: np.ndarray, radius_rad: float, distance: float, hip=None):
    """Hexagon disks facing the observer, one per star: a fan of six triangles around the
    star's centre, with the per-face radiance and ``hip`` attributes and a per-vertex
    :data:`STAR_PROFILE` (1 at the centre, 0 on the rim) for the shader's radial profile."""
    count = directions.shape[0]
    centre = directions * distance
    helper = np.where(np.abs(directions[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    e1 = np.cross(directions, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(directions, e1)
    r = distance * math.tan(radius_rad)
    angles = np.arange(6) * (math.pi / 3.0)
    rim = centre[:, None, :] + r * (
        np.cos(angles)[None, :, None] * e1[:, None, :] + np.sin(angles)[None, :, None] * e2[:, None, :]
    )
    verts = np.concatenate([centre[:, None, :], rim], axis=1)  # vertex 0 of each star: its centre
    k = np.arange(6)
    fan = np.stack([np.zeros(6, dtype=np.int64), 1 + k, 1 + (k + 1) % 6], axis=1)  # (6, 3)
    loops = (np.arange(count)[:, None, None] * 7 + fan[None]).reshape(-1)
    faces = count * 6
    mesh = _tagged(bpy.data.meshes.new("Aurora Stars"), "stars")
    mesh.vertices.add(count * 7)
    mesh.vertices.foreach_set("co", verts.reshape(-1).astype(np.float32))
    mesh.loops.add(faces * 3)
    mesh.loops.foreach_set("vertex_index", loops.astype(np.int32))
    mesh.polygons.add(faces)
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces * 3, 3, dtype=np.int32))
    if _loop_total_writable(mesh):  # 4.5 and 5.x derive it from the next face's loop_start
        mesh.polygons.foreach_set("loop_total", np.full(faces, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    if hip is not None:
        mesh.attributes.new("hip", "INT", "FACE").data.foreach_set(
            "value", np.repeat(np.asarray(hip, dtype=np.int32), 6)
        )
    profile = np.zeros((count, 7), dtype=np.float32)
    profile[:, 0] = 1.0
    mesh.attributes.new(STAR_PROFILE, "FLOAT", "POINT").data.foreach_set("value", profile.reshape(-1))
    attribute = mesh.attributes.new(STAR_RADIANCE, "FLOAT_COLOR", "FACE")
    rgba = np.concatenate([radiance_rgb, np.ones((count, 1))], axis=1).astype(np.float32)
    attribute.data.foreach_set("color", np.repeat(rgba, 6, axis=0).reshape(-1))
    mesh.validate(clean_customdata=False)
    return mesh


def _loop_total_writable(mesh) -> bool:
    try:
        return not mesh.polygons.bl_rna.properties["loop_total"].is_readonly
    except KeyError:
        return False


def star_field(scene, when) -> dict[str, np.ndarray]:
    """Stars above the horizon for the scene: directions (ENU), altitude, V, illuminance E·T (lx), RGB.

    Raises ``ValueError`` for a bad site, time or catalogue.
    """
    from .scene_build import working_space

    props = scene.aurora_sky
    lat, lon = astronomy.validate_site(props.latitude_deg, props.longitude_deg)
    catalogue = stars.load_catalogue()
    catalogue = catalogue.brighter_than(props.star_limit_v)
    altitude, _azimuth, enu = astronomy.star_directions(
        catalogue.ra_rad,
        catalogue.dec_rad,
        catalogue.pm_ra_masyr,
        catalogue.pm_dec_masyr,
        stars.CATALOGUE_EPOCH,
        lat,
        lon,
        when,
    )
    up = altitude > -1.0  # refraction lifts stars 0.6° at the horizon; the terrain hides the rest
    v = catalogue.v_mag[up]
    illuminance = stars.v_to_illuminance(v)
    if props.use_extinction:
        illuminance = illuminance * extinction.transmittance(altitude[up], k_mag=v_k(scene))
    rgb = stars.blackbody_rgb(stars.bv_to_temperature(catalogue.b_v[up]), working_space())
    return {
        "enu": enu[up],
        "altitude_deg": altitude[up],
        "v_mag": v,
        "illuminance_lx": illuminance,
        "rgb": rgb,
        "hip": catalogue.hip[up],
    }


def _add_stars(scene, collection, when) -> bpy.types.Object:
    field = star_field(scene, when)
    theta = max(scene.aurora_sky.star_size_px * pixel_angle_rad(scene), 1e-6)
    distance = sky_distance(scene)
    r = math.tan(theta)  # the hexagon's circumradius over the distance
    solid_angle = HEXAGON_AREA * r**2
    radiance = field["rgb"] * (field["illuminance_lx"] / solid_angle)[:, None]
    mesh = _star_mesh(scene, field["enu"], radiance, theta, distance, field["hip"])
    material, tree, emission = _emission_material(scene, "Aurora Stars", "stars_material")
    # Starlight adds to the sky behind the disk: transparent + emission, so a faint star low in the
    # sky (dimmer per steradian than the airglow) is not drawn as a dark dot.
    output = next(node for node in tree.nodes if node.bl_idname == "ShaderNodeOutputMaterial")
    transparent = tree.nodes.new("ShaderNodeBsdfTransparent")
    transparent.location = (400, 150)
    add = tree.nodes.new("ShaderNodeAddShader")
    add.location = (500, 50)
    tree.links.new(transparent.outputs[0], add.inputs[0])
    tree.links.new(emission.outputs[0], add.inputs[1])
    tree.links.new(add.outputs[0], output.inputs["Surface"])
    attribute = tree.nodes.new("ShaderNodeAttribute")
    attribute.attribute_type = "GEOMETRY"
    attribute.attribute_name = STAR_RADIANCE
    attribute.location = (150, 100)
    colour = attribute.outputs["Color"]
    if STAR_PROFILE_POWER:
        n = STAR_PROFILE_POWER
        expr = nodes.Expr(tree, x=-400, y=300)
        profile = tree.nodes.new("ShaderNodeAttribute")
        profile.attribute_type = "GEOMETRY"
        profile.attribute_name = STAR_PROFILE
        profile.location = (-600, 300)
        weight = expr.mul((n + 1) * (n + 2) / 2.0, expr.pow(profile.outputs["Fac"], float(n)))
        colour = expr.scale(colour, weight)
    tree.links.new(colour, emission.inputs["Color"])
    mesh.materials.append(material)
    obj = _tagged(bpy.data.objects.new("Aurora Stars", mesh), "stars")
    obj["aurora_star_count"] = int(field["enu"].shape[0])
    obj["aurora_star_radius_deg"] = math.degrees(theta)
    obj["aurora_star_pixel_rad"] = pixel_angle_rad(scene)
    _camera_rays_only(obj)
    collection.objects.link(obj)
    return obj


def stars_need_resize(scene) -> str:
    """A warning when the star disks were sized for another resolution or lens (else "").

    The flux stays right whatever the size; disks far under a pixel only need more samples.
    """
    obj = next((o for o in scene.objects if o.get(SKY_TAG) == "stars"), None)
    if obj is None or "aurora_star_pixel_rad" not in obj:
        return ""
    ratio = pixel_angle_rad(scene) / obj["aurora_star_pixel_rad"]
    if 0.8 <= ratio <= 1.25:
        return ""
    return "Stars were sized for another resolution or lens: Add Star Sky again"


def _sun_enu(lat: float, lon: float, when) -> np.ndarray:
    jd = astronomy.julian_date(when)
    lam = math.radians(astronomy.sun_position(jd)[0])
    eps = math.radians(astronomy.mean_obliquity_deg(jd))
    x, y, z = math.cos(lam), math.sin(lam) * math.cos(eps), math.sin(lam) * math.sin(eps)
    alt, az = astronomy.altaz(math.atan2(y, x), math.asin(z), lat, lon, jd)
    return astronomy.enu_from_altaz(alt, az)


def _lambert_disk_integral(view: np.ndarray, sun: np.ndarray, samples: int = 256) -> float:
    """∫ max(0, N·S) over the unit disk seen along ``view`` (from the Moon toward the observer)."""
    w = -view / np.linalg.norm(view)  # from the observer to the Moon; the visible normals face −w
    helper = np.array([0.0, 0.0, 1.0]) if abs(w[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(w, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(w, e1)
    grid = (np.arange(samples) + 0.5) / samples * 2.0 - 1.0
    x, y = np.meshgrid(grid, grid)
    inside = x**2 + y**2 < 1.0
    zc = np.sqrt(np.clip(1.0 - x**2 - y**2, 0.0, 1.0))
    normals = x[..., None] * e1 + y[..., None] * e2 - zc[..., None] * w
    lit = np.clip(normals @ sun, 0.0, None) * inside
    return float(lit.sum() * (2.0 / samples) ** 2)


def _add_moon(scene, collection, when):
    """Moon disk and moonlight; None when the Moon is below the horizon."""
    import mathutils

    from .scene_build import exposure_gain, working_space

    props = scene.aurora_sky
    moon = astronomy.moon_position(props.latitude_deg, props.longitude_deg, when)
    altitude = moon.altitude_deg + float(astronomy.refraction_deg(moon.altitude_deg))
    if altitude <= -moon.angular_radius_deg:
        return None
    direction = astronomy.enu_from_altaz(altitude, moon.azimuth_deg)
    sun = _sun_enu(props.latitude_deg, props.longitude_deg, when)
    illuminance = float(nightsky.moon_illuminance_lx(moon.phase_angle_deg, moon.distance_km))
    if props.use_extinction:
        illuminance *= float(extinction.transmittance(max(altitude, 0.0), k_mag=v_k(scene)))
    moon_rgb = stars.blackbody_rgb(stars.bv_to_temperature(MOON_B_V), working_space())
    distance = sky_distance(scene)
    radius = distance * math.sin(math.radians(moon.angular_radius_deg))
    # Disk luminance C·max(0, N·S): calibrated so that the disk's illuminance is the KS91 value.
    theta = math.radians(moon.angular_radius_deg)
    integral = _lambert_disk_integral(-direction, sun) * theta**2
    scale = illuminance / max(integral, 1e-30)
    mesh = _tagged(bpy.data.meshes.new("Aurora Moon"), "moon")
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=48, v_segments=24, radius=radius)
    bm.to_mesh(mesh)
    bm.free()
    for polygon in mesh.polygons:
        polygon.use_smooth = True
    material, tree, emission = _emission_material(scene, "Aurora Moon", "moon_material")
    expr = nodes.Expr(tree, x=-600, y=300)
    geometry = tree.nodes.new("ShaderNodeNewGeometry")
    geometry.location = (-800, 0)
    lit = expr.math("MAXIMUM", expr.vector("DOT_PRODUCT", geometry.outputs["Normal"], tuple(sun), output=1), 0.0)
    colour = expr.scale(tuple(float(c) * scale for c in moon_rgb), lit)
    tree.links.new(colour, emission.inputs["Color"])
    mesh.materials.append(material)
    obj = _tagged(bpy.data.objects.new("Aurora Moon", mesh), "moon")
    obj.location = tuple(direction * distance)
    _camera_rays_only(obj)
    collection.objects.link(obj)

    light = _tagged(bpy.data.lights.new("Aurora Moonlight", "SUN"), "moonlight")
    # Sun strength is irradiance: a white diffuse surface shows strength/π, as luminance is E/π.
    # Blender's light colour must not exceed 1, so the colour is moon_rgb / max and the strength
    # carries the max back: the lamp's luminous effect is E exactly.
    light.color = tuple(float(c) for c in moon_rgb / moon_rgb.max())
    light[ILLUMINANCE_KEY] = illuminance * float(moon_rgb.max())
    light.energy = light[ILLUMINANCE_KEY] * exposure_gain(scene)
    light.angle = 2.0 * math.radians(moon.angular_radius_deg)
    lamp = _tagged(bpy.data.objects.new("Aurora Moonlight", light), "moonlight")
    lamp.rotation_euler = mathutils.Vector(direction).to_track_quat("Z", "Y").to_euler()
    collection.objects.link(lamp)
    return moon, altitude, direction


MOON_B_V = 0.92
"""B−V of moonlight (Allen's Astrophysical Quantities): a 4,600 K blackbody by Ballesteros."""


def _world(scene, moon_info) -> bpy.types.World:
    from .scene_build import SKY_LUMINANCE_KEY, exposure_gain, working_space

    props = scene.aurora_sky
    world = _tagged(bpy.data.worlds.new("Aurora Night Sky"), "world")
    tree = nodes.node_tree(world)
    tree.nodes.clear()
    output = tree.nodes.new("ShaderNodeOutputWorld")
    output.location = (600, 0)
    background = tree.nodes.new("ShaderNodeBackground")
    background.location = (400, 0)
    coords = tree.nodes.new("ShaderNodeTexCoord")
    coords.location = (-1400, 0)
    expr = nodes.Expr(tree)
    direction = coords.outputs["Generated"]  # the world's ray direction
    sin_h = expr.clamp01(expr.z_of(direction))
    # KS91 sky airmass X = (1 − 0.96 sin² z)^−½ = (0.04 + 0.96 sin² h)^−½ (physics.nightsky.ks_airmass).
    x_sky = expr.pow(expr.add(0.04, expr.mul(0.96, expr.mul(sin_h, sin_h))), -0.5)
    f = nightsky.AIRGLOW_FRACTION
    k = v_k(scene) if props.use_extinction else 0.0
    shape = expr.mul(expr.add(expr.mul(f, x_sky), 1.0 - f), expr.pow(10.0, expr.mul(-0.4 * k, expr.sub(x_sky, 1.0))))
    tint = nightsky.airglow_rgb(working_space())
    colour = expr.scale(tuple(tint), shape)
    zenith = max(props.sky_zenith_luminance, 1e-12)
    if moon_info is not None:
        moon, altitude, moon_dir = moon_info
        # KS91 moonlit sky, relative to the zenith luminance the Background strength carries.
        k_real = v_k(scene)
        x_moon = float(nightsky.ks_airmass(90.0 - max(altitude, 0.0)))
        footcandles = float(nightsky.moon_illuminance_lx(moon.phase_angle_deg, moon.distance_km)) / nightsky.FOOTCANDLE
        a = footcandles * 10.0 ** (-0.4 * k_real * x_moon) * nightsky.NANOLAMBERT / zenith
        cos_rho = expr.vector("DOT_PRODUCT", direction, tuple(float(c) for c in moon_dir), output=1)
        rho_deg = expr.mul(expr.math("ARCCOSINE", cos_rho), 180.0 / math.pi)
        f_rho = expr.add(
            expr.mul(10.0**5.36, expr.add(1.06, expr.mul(cos_rho, cos_rho))),
            expr.pow(10.0, expr.sub(6.15, expr.div(rho_deg, 40.0))),
        )
        scattered = expr.sub(1.0, expr.pow(10.0, expr.mul(-0.4 * k_real, x_sky)))
        moon_sky = expr.mul(expr.mul(a, f_rho), scattered)
        colour = expr.vector("ADD", colour, expr.scale(tuple(nightsky.moonlit_sky_rgb(working_space())), moon_sky))
    tree.links.new(colour, background.inputs["Color"])
    # No importance sampling of the world as a light: the sky varies over tens of degrees, so the
    # snow's and trees' BSDF rays find it with little noise, while light samples toward it send a
    # shadow ray through the aurora volume from every hit. Blender's automatic 1024² map also
    # evaluates this node graph a million times per render: with it the default scene took 3x the
    # time, with a 128² map 1.16x, without 1.02x (bench/sky_cost.py; the moonlight has its own lamp).
    # The aurora's environment image, where it is added (environment.attach), is the world's bright
    # uneven part: importance sampling goes on with it, the aurora volume then hidden from shadow rays.
    world.cycles.sampling_method = "NONE"
    world[SKY_LUMINANCE_KEY] = zenith
    background.inputs["Strength"].default_value = zenith * exposure_gain(scene)
    tree.links.new(background.outputs[0], output.inputs["Surface"])
    return world


def _collection(scene):
    collection = _tagged(bpy.data.collections.new("Aurora Sky"), "collection")
    scene.collection.children.link(collection)
    return collection


def validate_sky(scene):
    """Check the scene's site, time and catalogue without building anything; returns the UTC time.

    Raises ``ValueError`` naming the parameter and its valid range (or the missing file), so a
    scene builder can call it before it writes its first datablock.
    """
    props = getattr(scene, "aurora_sky", None)
    if props is None:
        raise RuntimeError("the Aurora Borealis add-on is not registered (scene.aurora_sky is missing)")
    astronomy.validate_site(props.latitude_deg, props.longitude_deg)
    when = astronomy.parse_utc(props.time_utc)
    if props.use_stars:
        stars.load_catalogue()
    return when


def build_sky(scene) -> bpy.types.World:
    """Build (or rebuild) the night sky for ``scene.aurora_sky``; returns the world, made the scene's.

    Validates the site, time and catalogue before touching anything (:func:`validate_sky`), so
    bad input raises ``ValueError`` and leaves the scene as it was. Replaces only what an earlier
    call made (datablocks tagged :data:`SKY_TAG`).
    """
    when = validate_sky(scene)
    props = scene.aurora_sky
    previous = scene.world
    if previous is not None and not previous.get(SKY_TAG):
        # The artist's own world stays in the file (a world nobody uses is dropped on save).
        previous.use_fake_user = True
    remove_sky(scene)
    for collection in [c for c in bpy.data.collections if c.get(SKY_TAG)]:
        bpy.data.collections.remove(collection)
    collection = _collection(scene)
    if props.use_stars:
        _add_stars(scene, collection, when)
    moon_info = _add_moon(scene, collection, when) if props.use_moon else None
    world = _world(scene, moon_info)
    scene.world = world
    from . import environment

    # The new world holds no environment image yet: the aurora's light on the scene in it.
    environment.refresh_reporting(scene)
    return world


def update_sky_exposure(scene, gain: float) -> None:
    """Rescale the moonlight lamp with the exposure gain (materials share the gain node)."""
    for light in bpy.data.lights:
        if light.get(SKY_TAG) and ILLUMINANCE_KEY in light:
            light.energy = light[ILLUMINANCE_KEY] * gain


@persistent
def migrate_site(*_args) -> None:
    """Files from before the scene site: take it from the first aurora whose field used its own site.

    Older files kept latitude, longitude and year on each aurora object. A scene whose sky
    settings were never set adopts the first such aurora's site (and 21:00 UTC on the date of
    its decimal year), so re-baking that aurora gives the same field as before.
    """
    import datetime as dt

    for scene in bpy.data.scenes:
        props = getattr(scene, "aurora_sky", None)
        if props is None or any(props.get(key) is not None for key in ("latitude_deg", "longitude_deg", "time_utc")):
            continue
        for obj in scene.objects:
            settings = getattr(obj, "aurora", None)
            if settings is None or not settings.params_json or not settings.use_site:
                continue
            if all(settings.get(key) is None for key in ("latitude_deg", "longitude_deg", "year")):
                continue
            props.latitude_deg, props.longitude_deg = settings.latitude_deg, settings.longitude_deg
            year = int(settings.year)
            start = dt.datetime(year, 1, 1, tzinfo=dt.UTC)
            days = (dt.datetime(year + 1, 1, 1, tzinfo=dt.UTC) - start).days
            day = start + dt.timedelta(days=int((settings.year - year) * days))
            props.time_utc = day.replace(hour=21).strftime("%Y-%m-%dT%H:%M:%SZ")
            break


CLASSES = (AuroraSkyProperties,)
