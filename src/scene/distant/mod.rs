//! Distant lights: an environment map, the CIE sky and the sun, lights at infinity
//! that a ray meets where it leaves the scene.
//!
//! Owns: each distant light's radiance by direction L(ω), the sampling of a direction
//! toward it with its solid-angle density, its power through the scene's bounding
//! disc (for the choice among lights and photon emission), and the reading of the
//! scene file's `[[lights]]` tables ([`spec`]). Must not touch: geometry, the
//! choice among lights (that is [`super::light`]'s), integrators.
//!
//! Directions map to an equirectangular image as Mitsuba 3's `envmap` does with its
//! default `to_world`: (u, v) = (atan2(d.x, −d.z)/2π, acos(d.y)/π), +Y up, u from
//! the image's left edge and v from its top row ([`to_uv`], [`from_uv`]).

pub mod bake;
mod envmap;
pub mod portal;
pub mod sky;
pub mod spec;
mod sun;

pub use envmap::Environment;
pub use sky::{CieSky, SkyKind};
pub use spec::{LightSpec, PortalSpec, read_lights, read_portals};
pub use sun::Sun;

use glam::{Vec2, Vec3A};
use std::f32::consts::PI;

/// One light at infinity.
#[derive(Clone, Debug)]
pub enum Distant {
    /// An environment: an image or the tabulated sky, importance sampled.
    Environment(Environment),
    /// A disc of uniform radiance, sampled uniformly over its cone.
    Sun(Sun),
}

impl Distant {
    /// Radiance arriving from direction `d` (unit, pointing away from the scene).
    #[inline]
    pub fn le(&self, d: Vec3A) -> Vec3A {
        match self {
            Distant::Environment(e) => e.le(d),
            Distant::Sun(s) => s.le(d),
        }
    }

    /// The solid-angle density with which [`Distant::sample`] draws `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3A) -> f32 {
        match self {
            Distant::Environment(e) => e.pdf(d),
            Distant::Sun(s) => s.pdf(d),
        }
    }

    /// A direction toward the light, its radiance and its solid-angle density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec3A, Vec3A, f32) {
        match self {
            Distant::Environment(e) => e.sample(u),
            Distant::Sun(s) => s.sample(u),
        }
    }

    /// Whether the light is a delta light (a sun of diameter 0): reached by light
    /// sampling alone, its samples weighted without MIS.
    #[inline]
    pub fn is_delta(&self) -> bool {
        matches!(self, Distant::Sun(s) if s.is_delta())
    }

    /// ∫ L(ω) dω over the sphere (RGB): a disc of area A facing the light receives
    /// the power A · ∫ L dω from it.
    pub fn radiant_intensity(&self) -> Vec3A {
        match self {
            Distant::Environment(e) => e.integral(),
            Distant::Sun(s) => s.integral(),
        }
    }

    /// The numbers that define the light, for the cache file's key of the lights.
    pub fn digest_words(&self) -> Vec<f32> {
        match self {
            Distant::Environment(e) => e.digest_words(),
            Distant::Sun(s) => s.digest_words(),
        }
    }
}

/// A live change of the distant lights, relative to the scene file's: the render
/// settings hold one (`lights.*`), the scene applies it ([`adjust`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightAdjust {
    /// Turns every distant light (suns, the sky's sun, environment maps) about +Y,
    /// degrees: the sun's azimuth.
    pub turn_deg: f32,
    /// Raises the suns and the sky's sun, degrees of altitude (kept within
    /// [`MIN_ALTITUDE_DEG`], 90° − that).
    pub sun_raise_deg: f32,
    /// Multiplies the skies' radiance.
    pub sky_scale: f32,
    /// Multiplies the environment maps' radiance.
    pub envmap_scale: f32,
}

impl Default for LightAdjust {
    fn default() -> Self {
        Self { turn_deg: 0.0, sun_raise_deg: 0.0, sky_scale: 1.0, envmap_scale: 1.0 }
    }
}

/// The lowest altitude a raised or lowered sun keeps (a clear sky needs its sun
/// above the horizon).
pub const MIN_ALTITUDE_DEG: f32 = 0.5;

/// Direction `d` turned by `turn_deg` about +Y, then raised by `raise_deg` of
/// altitude (the raise clamped to keep the altitude within
/// [[`MIN_ALTITUDE_DEG`], 90° − it]; a direction at or below the horizon keeps its
/// altitude). R_y(a) as Mitsuba's `rotate([0, 1, 0], a)`.
pub fn turned(d: Vec3A, turn_deg: f32, raise_deg: f32) -> Vec3A {
    let (s, c) = turn_deg.to_radians().sin_cos();
    let d = Vec3A::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z);
    if raise_deg == 0.0 || d.y <= 0.0 {
        return d;
    }
    let alt = d.y.clamp(-1.0, 1.0).asin().to_degrees();
    let new = (alt + raise_deg).clamp(MIN_ALTITUDE_DEG, 90.0 - MIN_ALTITUDE_DEG).to_radians();
    let h = Vec3A::new(d.x, 0.0, d.z).normalize_or(Vec3A::X);
    h * new.cos() + Vec3A::Y * new.sin()
}

/// The lights `base` (as the scene file gave them) under `adj`: suns and the sky's
/// sun turned and raised alike, the ground glow following the suns, environment
/// maps turned, skies and maps scaled. A light that would give nothing is left out.
pub fn adjust(base: &[Distant], adj: &LightAdjust) -> Vec<Distant> {
    if *adj == LightAdjust::default() {
        return base.to_vec();
    }
    let mut out = Vec::with_capacity(base.len());
    let mut sun_horizontal = 0.0;
    for l in base {
        if let Distant::Sun(s) = l {
            let moved = s.toward(turned(s.direction(), adj.turn_deg, adj.sun_raise_deg));
            sun_horizontal += crate::sampling::luminance(moved.irradiance()) * moved.direction().y.max(0.0);
            out.push(Distant::Sun(moved));
        }
    }
    for l in base {
        let Distant::Environment(e) = l else { continue };
        let (scale, sun) = match e.sky_sun() {
            Some(sun) => (adj.sky_scale, turned(sun, adj.turn_deg, adj.sun_raise_deg)),
            None => (adj.envmap_scale, Vec3A::Y),
        };
        out.extend(e.adjusted(adj.turn_deg, scale, sun, sun_horizontal).map(Distant::Environment));
    }
    out
}

/// The (u, v) of direction `d` in an equirectangular map, each in [0, 1).
#[inline]
pub fn to_uv(d: Vec3A) -> Vec2 {
    let mut u = d.x.atan2(-d.z) * (0.5 / PI);
    if u < 0.0 {
        u += 1.0;
    }
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    Vec2::new(u.min(ONE_BELOW), v.min(ONE_BELOW))
}

/// The direction of (u, v), and sin θ (θ from +Y): the inverse of [`to_uv`].
#[inline]
pub fn from_uv(uv: Vec2) -> (Vec3A, f32) {
    let (phi, theta) = (2.0 * PI * uv.x, PI * uv.y);
    let (sp, cp) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    (Vec3A::new(st * sp, ct, -st * cp), st)
}

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uv_mapping_round_trips_and_follows_mitsuba() {
        // Mitsuba 3's envmap: the image centre (u = ½, v = ½) is the +Z direction
        // (atan2(0, −1) = π), its left edge −Z, and u = ¼ is +X.
        let close = |a: Vec3A, b: Vec3A| (a - b).length() < 1e-5;
        assert!(close(from_uv(Vec2::new(0.5, 0.5)).0, Vec3A::Z));
        assert!(close(from_uv(Vec2::new(0.0, 0.5)).0, -Vec3A::Z));
        assert!(close(from_uv(Vec2::new(0.25, 0.5)).0, Vec3A::X));
        assert!(close(from_uv(Vec2::new(0.3, 0.0)).0, Vec3A::Y));
        for i in 0..50 {
            let uv = Vec2::new((i as f32 * 0.618_034).fract(), 0.01 + 0.98 * (i as f32 * 0.414_213).fract());
            let back = to_uv(from_uv(uv).0);
            assert!((back - uv).abs().max_element() < 1e-4, "{uv} → {back}");
        }
    }
}
