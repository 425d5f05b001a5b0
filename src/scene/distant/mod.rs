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
pub mod sky;
pub mod spec;
mod sun;

pub use envmap::Environment;
pub use sky::{CieSky, SkyKind};
pub use spec::{LightSpec, read_lights};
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
