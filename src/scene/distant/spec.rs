//! The scene file's `[[lights]]` tables: parsed with the file (an unknown `type` or
//! field names its line), then checked and built into [`Distant`] and
//! [`Punctual`] lights, each error naming the file and the field
//! (`lights[1].direction`, counted from 0).
//!
//! ```toml
//! [[lights]]
//! type = "envmap"            # file, scale = 1, rotation_deg = 0 (about +Y)
//! file = "sky.exr"
//! [[lights]]
//! type = "sun"               # direction toward the sun, angular_diameter_deg = 0.53,
//! direction = [0.3, 0.8, -0.5]
//! irradiance = [800, 780, 740]   # W/m² on a plane facing the sun; a diameter of 0
//!                                # is a delta light (glTF's `directional`)
//! [[lights]]
//! type = "sky"               # kind = "clear" | "overcast", sun (clear sky),
//! kind = "clear"             # zenith_radiance W/sr/m², ground_reflectance = 0.2,
//! sun = [0.3, 0.8, -0.5]     # color = [1, 1, 1], scale = 1
//! zenith_radiance = 30
//! [[lights]]
//! type = "point"             # position, intensity W/sr
//! position = [0, 1.5, 0]
//! intensity = [20, 20, 20]
//! [[lights]]
//! type = "spot"              # position, direction it points along, intensity W/sr
//! position = [0, 2, 0]       # on its axis, inner_angle_deg = 0, outer_angle_deg = 45
//! direction = [0, -1, 0]     # (half-angles, glTF's falloff between them)
//! intensity = [50, 50, 50]
//! [[portals]]                # where the environments are seen from inside
//! corners = [[2.25, 0.9, 4], [3.75, 0.9, 4], [3.75, 2.1, 4], [2.25, 2.1, 4]]
//! ```

use super::sky::{CieSky, SkyKind};
use super::{Distant, Environment, Sun};
use crate::sampling::luminance;
use crate::scene::{Punctual, SceneError, SceneLights};
use glam::Vec3A;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// One `[[lights]]` table as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum LightSpec {
    Envmap {
        file: PathBuf,
        #[serde(default = "one")]
        scale: f32,
        #[serde(default)]
        rotation_deg: f32,
    },
    Sun {
        direction: [f32; 3],
        #[serde(default = "sun_diameter")]
        angular_diameter_deg: f32,
        irradiance: [f32; 3],
    },
    Sky {
        kind: SkyKindSpec,
        sun: Option<[f32; 3]>,
        zenith_radiance: f32,
        #[serde(default = "ground_reflectance")]
        ground_reflectance: f32,
        #[serde(default = "white")]
        color: [f32; 3],
        #[serde(default = "one")]
        scale: f32,
    },
    Point {
        position: [f32; 3],
        intensity: [f32; 3],
    },
    Spot {
        position: [f32; 3],
        direction: [f32; 3],
        intensity: [f32; 3],
        #[serde(default)]
        inner_angle_deg: f32,
        #[serde(default = "spot_outer")]
        outer_angle_deg: f32,
    },
}

/// glTF's default outer cone half-angle, π/4.
fn spot_outer() -> f32 {
    45.0
}

/// The sky's `kind`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum SkyKindSpec {
    Clear,
    Overcast,
}

fn one() -> f32 {
    1.0
}
/// The sun's mean angular diameter seen from the earth, degrees.
pub const SUN_DIAMETER_DEG: f32 = 0.53;
fn sun_diameter() -> f32 {
    SUN_DIAMETER_DEG
}
/// gensky's default ground reflectance.
fn ground_reflectance() -> f32 {
    0.2
}
fn white() -> [f32; 3] {
    [1.0; 3]
}

/// The widest sun accepted, degrees: beyond, a "sun" is an area of sky.
pub const MAX_SUN_DIAMETER_DEG: f32 = 45.0;

/// Checks the tables of scene file `path` and builds their lights; envmap files are
/// relative to `base`. Returns the lights and their warnings.
pub fn read_lights(path: &Path, base: &Path, specs: &[LightSpec]) -> Result<(SceneLights, Vec<String>), SceneError> {
    // gensky's ground glow counts the sun's light on the ground: the suns' horizontal
    // irradiance, luminance, ahead of the skies that use it.
    let mut sun_horizontal = 0.0f32;
    for (i, s) in specs.iter().enumerate() {
        if let LightSpec::Sun { direction, irradiance, .. } = s {
            let d = direction_of(path, i, "direction", *direction)?;
            sun_horizontal += luminance(Vec3A::from(*irradiance)).max(0.0) * d.y.max(0.0);
        }
    }
    let mut lights = SceneLights::default();
    let mut warnings = Vec::new();
    for (i, s) in specs.iter().enumerate() {
        let field = |f: &str, msg: &str| SceneError::field(path, &format!("lights[{i}].{f}"), msg);
        let light = match s {
            LightSpec::Envmap { file, scale, rotation_deg } => {
                positive(path, i, "scale", *scale)?;
                if !rotation_deg.is_finite() {
                    return Err(field("rotation_deg", "must be a finite number of degrees"));
                }
                let (w, h, texels) = read_envmap(path, i, &base.join(file))?;
                let env = Environment::image(w, h, texels, Vec3A::splat(*scale), *rotation_deg)
                    .ok_or_else(|| field("file", "the map is black everywhere: it gives no light"))?;
                Distant::Environment(env)
            }
            LightSpec::Sun { direction, angular_diameter_deg: dia, irradiance } => {
                let d = direction_of(path, i, "direction", *direction)?;
                if !(*dia >= 0.0 && *dia <= MAX_SUN_DIAMETER_DEG) {
                    let msg = format!("must be from 0 (a delta light) to {MAX_SUN_DIAMETER_DEG} degrees, got {dia}");
                    return Err(field("angular_diameter_deg", &msg));
                }
                let e = colour(path, i, "irradiance", *irradiance)?;
                Distant::Sun(Sun::new(d, *dia, e))
            }
            LightSpec::Sky { kind, sun, zenith_radiance, ground_reflectance, color, scale } => {
                let (kind, sun, warning) = sky_of(path, i, *kind, *sun, *zenith_radiance, *ground_reflectance)?;
                positive(path, i, "scale", *scale)?;
                let tint = colour(path, i, "color", *color)?;
                warnings.extend(warning);
                let sky = CieSky::new(kind, sun, *zenith_radiance, *ground_reflectance, sun_horizontal, tint);
                let env = Environment::sky(sky, Vec3A::splat(*scale));
                Distant::Environment(env.ok_or_else(|| field("zenith_radiance", "the sky gives no light"))?)
            }
            LightSpec::Point { position, intensity } => {
                let p = position_of(path, i, *position)?;
                let name = format!("lights[{i}]");
                lights.punctual.push(Punctual::point(name, p, colour(path, i, "intensity", *intensity)?));
                continue;
            }
            LightSpec::Spot { position, direction, intensity, inner_angle_deg: inner, outer_angle_deg: outer } => {
                let p = position_of(path, i, *position)?;
                let axis = direction_of(path, i, "direction", *direction)?;
                let intensity = colour(path, i, "intensity", *intensity)?;
                if !(*outer > 0.0 && *outer <= 90.0) {
                    return Err(field(
                        "outer_angle_deg",
                        &format!("must be above 0 and at most 90 degrees, got {outer}"),
                    ));
                }
                if !(*inner >= 0.0 && *inner <= *outer) {
                    let msg = format!("must be from 0 to outer_angle_deg ({outer}), got {inner}");
                    return Err(field("inner_angle_deg", &msg));
                }
                let (a, b) = (inner.to_radians(), outer.to_radians());
                lights.punctual.push(Punctual::spot(format!("lights[{i}]"), p, axis, intensity, a, b));
                continue;
            }
        };
        lights.distant.push(light);
    }
    Ok((lights, warnings))
}

/// A sky's kind and sun direction, checked; a warning when gensky's 87° cap lowers
/// the sun.
fn sky_of(
    path: &Path,
    i: usize,
    kind: SkyKindSpec,
    sun: Option<[f32; 3]>,
    zenith: f32,
    ground: f32,
) -> Result<(SkyKind, Vec3A, Option<String>), SceneError> {
    let field = |f: &str, msg: &str| SceneError::field(path, &format!("lights[{i}].{f}"), msg);
    positive(path, i, "zenith_radiance", zenith)?;
    if !(0.0..=1.0).contains(&ground) {
        return Err(field("ground_reflectance", &format!("must be between 0 and 1, got {ground}")));
    }
    let kind = match kind {
        SkyKindSpec::Clear => SkyKind::Clear,
        SkyKindSpec::Overcast => SkyKind::Overcast,
    };
    let Some(sun) = sun else {
        return match kind {
            SkyKind::Clear => Err(field("sun", "a clear sky needs the direction of its sun")),
            SkyKind::Overcast => Ok((kind, Vec3A::Y, None)),
        };
    };
    let d = direction_of(path, i, "sun", sun)?;
    if kind == SkyKind::Clear && d.y <= 0.0 {
        let alt = d.y.asin().to_degrees();
        return Err(field("sun", &format!("a clear sky's sun must be above the horizon (+Y up); it is at {alt:.1}°")));
    }
    let warning = (kind == SkyKind::Clear && d.y.asin().to_degrees() > super::sky::MAX_SUN_ALTITUDE_DEG).then(|| {
        format!(
            "{}: lights[{i}]: the clear sky's sun is above {}°; it is lowered to {0}° as gensky does",
            path.display(),
            super::sky::MAX_SUN_ALTITUDE_DEG
        )
    });
    Ok((kind, d, warning))
}

/// A direction: finite and of non-zero length, normalised.
fn direction_of(path: &Path, i: usize, f: &str, v: [f32; 3]) -> Result<Vec3A, SceneError> {
    let v = Vec3A::from(v);
    let len = v.length();
    if !v.is_finite() || !(len > 0.0) || !len.is_finite() {
        let msg = format!("must be a direction of finite, non-zero length, got {:?}", v.to_array());
        return Err(SceneError::field(path, &format!("lights[{i}].{f}"), &msg));
    }
    Ok(v / len)
}

/// A position: three finite numbers.
fn position_of(path: &Path, i: usize, v: [f32; 3]) -> Result<Vec3A, SceneError> {
    let p = Vec3A::from(v);
    if !p.is_finite() {
        let msg = format!("must be three finite numbers, got {v:?}");
        return Err(SceneError::field(path, &format!("lights[{i}].position"), &msg));
    }
    Ok(p)
}

/// An RGB value: finite, non-negative, not all zero.
fn colour(path: &Path, i: usize, f: &str, v: [f32; 3]) -> Result<Vec3A, SceneError> {
    let c = Vec3A::from(v);
    if !c.is_finite() || c.min_element() < 0.0 || c.max_element() <= 0.0 {
        let msg = format!("must be three finite values ≥ 0, not all 0, got {v:?}");
        return Err(SceneError::field(path, &format!("lights[{i}].{f}"), &msg));
    }
    Ok(c)
}

fn positive(path: &Path, i: usize, f: &str, x: f32) -> Result<(), SceneError> {
    if !(x > 0.0 && x.is_finite()) {
        return Err(SceneError::field(
            path,
            &format!("lights[{i}].{f}"),
            &format!("must be a finite number above 0, got {x}"),
        ));
    }
    Ok(())
}

/// Reads an equirectangular map (`.exr` or `.hdr`, linear RGB): its size and texels,
/// row 0 at the top. Errors name the scene file's field and the map.
fn read_envmap(path: &Path, i: usize, file: &Path) -> Result<(usize, usize, Vec<Vec3A>), SceneError> {
    let at =
        |msg: String| SceneError::field(path, &format!("lights[{i}].file"), &format!("'{}': {msg}", file.display()));
    let ext = file.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("exr" | "hdr")) {
        return Err(at("an environment map is an .exr or .hdr file (linear RGB)".into()));
    }
    if !file.is_file() {
        return Err(at("not found".into()));
    }
    let img = image::ImageReader::open(file)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| at(format!("cannot read: {e}")))?
        .decode()
        .map_err(|e| at(format!("not an image that can be decoded ({e})")))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w < 1 || h < 2 {
        return Err(at(format!("the map is {w} × {h}: it needs at least 1 × 2 texels")));
    }
    let texels: Vec<Vec3A> = img.to_rgb32f().pixels().map(|p| Vec3A::from(p.0)).collect();
    if let Some(k) = texels.iter().position(|t| !t.is_finite()) {
        return Err(at(format!("texel ({}, {}) is not a finite number", k % w, k / w)));
    }
    if let Some(k) = texels.iter().position(|t| t.min_element() < 0.0) {
        return Err(at(format!("texel ({}, {}) is negative: radiance is ≥ 0", k % w, k / w)));
    }
    Ok((w, h, texels))
}

/// One `[[portals]]` table: a parallelogram by its four corners in order.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortalSpec {
    pub corners: [[f32; 3]; 4],
}

/// Checks the portals of scene file `path`; each must be a parallelogram with area.
pub fn read_portals(path: &Path, specs: &[PortalSpec]) -> Result<super::portal::Portals, SceneError> {
    let mut portals = Vec::with_capacity(specs.len());
    for (i, s) in specs.iter().enumerate() {
        let c = s.corners.map(Vec3A::from);
        let p = super::portal::Portal::new(c).ok_or_else(|| {
            let msg = "must be four finite corners of a parallelogram with area, in order (c₂ = c₁ + c₃ − c₀)";
            SceneError::field(path, &format!("portals[{i}].corners"), msg)
        })?;
        portals.push(p);
    }
    Ok(super::portal::Portals::new(portals))
}
