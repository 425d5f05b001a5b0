//! Punctual lights: points and spots at a position in the scene (glTF's
//! `KHR_lights_punctual` `point` and `spot`, and the scene file's `[[lights]]`
//! `type = "point"` / `"spot"`).
//!
//! Owns: a punctual light's radiant intensity in each direction, its power, the
//! directions its photons leave in, and its digest. Must not touch: the geometry
//! (the shadow ray is [`super::light`]'s).
//!
//! A punctual light is a delta light: no ray ever hits it, so it is reached by
//! light sampling alone (no MIS), and the irradiance cache's gathers never see it
//! directly; its direct light is computed per pixel, like the sun's
//! ([`crate::irradiance`] caches only what a gather can reach, see
//! `docs/lights.md`).
//!
//! Intensity I (W/sr, RGB) toward direction ω from the light, at distance d, gives
//! irradiance E = I · a(ω) · cos θ / d² on a surface (pbrt-v4 §12.1). A point light
//! has a(ω) = 1 and power Φ = 4π I. A spot light pointing along s with inner and
//! outer half-angles θᵢ < θₒ has glTF's falloff (the extension's reference
//! implementation): a = clamp((cos θ − cos θₒ)/(cos θᵢ − cos θₒ), 0, 1)², θ the angle
//! between ω and s; its power is then
//! Φ = 2π I [(1 − cos θᵢ) + (cos θᵢ − cos θₒ)/3], the ramp's square integrating to a
//! third of its band in cos θ.

use crate::sampling::{basis, uniform_cone, uniform_sphere};
use glam::{Vec2, Vec3A};
use std::f32::consts::PI;

/// The smallest band cos θᵢ − cos θₒ of a spot's falloff: glTF's reference code
/// divides by max(0.001, cos θᵢ − cos θₒ), so a spot with θᵢ = θₒ has a sharp edge.
const MIN_BAND: f32 = 1e-3;

/// A spot's cone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    /// Unit direction the spot points along.
    pub axis: Vec3A,
    /// cos θᵢ and cos θₒ (θᵢ ≤ θₒ ≤ π/2).
    pub cos_inner: f32,
    pub cos_outer: f32,
    /// 1 / max(cos θᵢ − cos θₒ, [`MIN_BAND`]).
    inv_band: f32,
    /// A frame about `axis`, for photon directions.
    frame: (Vec3A, Vec3A),
}

/// A point or spot light.
#[derive(Clone, Debug, PartialEq)]
pub struct Punctual {
    /// The light's name (glTF's, or `lights[i]` of a scene file), for messages.
    pub name: String,
    pub position: Vec3A,
    /// Radiant intensity on the axis (W/sr, RGB).
    pub intensity: Vec3A,
    /// The spot's cone; `None` for a point light.
    pub cone: Option<Cone>,
}

impl Punctual {
    /// A point light of intensity `intensity` (W/sr) at `position`.
    pub fn point(name: impl Into<String>, position: Vec3A, intensity: Vec3A) -> Self {
        Self { name: name.into(), position, intensity, cone: None }
    }

    /// A spot light at `position` pointing along `axis` (any length > 0), of
    /// on-axis intensity `intensity` (W/sr), with inner and outer half-angles in
    /// radians, 0 ≤ inner ≤ outer ≤ π/2 (the caller checks them).
    pub fn spot(
        name: impl Into<String>,
        position: Vec3A,
        axis: Vec3A,
        intensity: Vec3A,
        inner_rad: f32,
        outer_rad: f32,
    ) -> Self {
        let axis = axis.normalize();
        let (cos_inner, cos_outer) = (inner_rad.cos(), outer_rad.cos());
        let inv_band = 1.0 / (cos_inner - cos_outer).max(MIN_BAND);
        let cone = Cone { axis, cos_inner, cos_outer, inv_band, frame: basis(axis) };
        Self { name: name.into(), position, intensity, cone: Some(cone) }
    }

    /// The falloff a(ω) toward unit direction `w` from the light (1 for a point).
    #[inline]
    pub fn falloff(&self, w: Vec3A) -> f32 {
        match &self.cone {
            None => 1.0,
            Some(c) => {
                let t = ((w.dot(c.axis) - c.cos_outer) * c.inv_band).clamp(0.0, 1.0);
                t * t
            }
        }
    }

    /// Radiant intensity toward unit direction `w` from the light (W/sr).
    #[inline]
    pub fn intensity_toward(&self, w: Vec3A) -> Vec3A {
        self.intensity * self.falloff(w)
    }

    /// Total emitted power Φ (W, RGB).
    pub fn power(&self) -> Vec3A {
        self.intensity * self.solid_angle_weight()
    }

    /// ∫ a(ω) dω: 4π for a point, 2π[(1 − cos θᵢ) + (cos θᵢ − cos θₒ)/3] for a spot.
    fn solid_angle_weight(&self) -> f32 {
        match &self.cone {
            None => 4.0 * PI,
            Some(c) => {
                let band = c.cos_inner - c.cos_outer;
                2.0 * PI * ((1.0 - c.cos_inner) + band / 3.0)
            }
        }
    }

    /// A photon's direction and its solid-angle density: uniform over the sphere
    /// for a point, uniform over the outer cone for a spot (the falloff is carried
    /// by the photon's power).
    #[inline]
    pub fn sample_emission(&self, u: Vec2) -> (Vec3A, f32) {
        match &self.cone {
            None => (uniform_sphere(u), 1.0 / (4.0 * PI)),
            Some(c) => {
                let (local, pdf) = uniform_cone(u, c.cos_outer);
                let (a, b) = c.frame;
                ((a * local.x + b * local.y + c.axis * local.z).normalize(), pdf)
            }
        }
    }

    /// The numbers that define the light, for the cache file's key.
    pub fn digest_words(&self) -> Vec<f32> {
        let mut w = vec![if self.cone.is_some() { 2.0 } else { 1.0 }];
        w.extend(self.position.to_array());
        w.extend(self.intensity.to_array());
        if let Some(c) = &self.cone {
            w.extend(c.axis.to_array());
            w.extend([c.cos_inner, c.cos_outer]);
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form power against a midpoint sum of the falloff over the sphere
    /// (4096 rings in cos θ: the ramp is smooth, the sum's error is far below 1e-4).
    #[test]
    fn spot_power_matches_its_falloff_integrated() {
        let s = Punctual::spot("s", Vec3A::ZERO, Vec3A::Z, Vec3A::ONE, 0.3, 0.7);
        let n = 4096;
        let mut sum = 0.0f64;
        for i in 0..n {
            let c = -1.0 + (i as f64 + 0.5) * 2.0 / n as f64;
            let w = Vec3A::new((1.0 - c * c).sqrt() as f32, 0.0, c as f32);
            sum += s.falloff(w) as f64 * 2.0 * std::f64::consts::PI * (2.0 / n as f64);
        }
        let p = s.power().x as f64;
        assert!((sum - p).abs() < 1e-4 * p, "{sum} vs {p}");
        assert_eq!(Punctual::point("p", Vec3A::ZERO, Vec3A::ONE).power(), Vec3A::splat(4.0 * PI));
    }

    /// glTF's falloff: 1 inside the inner cone, 0 outside the outer one, the
    /// squared ramp between (a quarter at the band's middle in cos θ).
    #[test]
    fn spot_falloff_is_gltfs() {
        let s = Punctual::spot("s", Vec3A::ZERO, Vec3A::Z, Vec3A::ONE, 0.2, 0.6);
        let dir = |t: f32| Vec3A::new(t.sin(), 0.0, t.cos());
        assert_eq!(s.falloff(dir(0.1)), 1.0);
        assert_eq!(s.falloff(dir(0.61)), 0.0);
        let mid = (0.5 * (0.2f32.cos() + 0.6f32.cos())).acos();
        assert!((s.falloff(dir(mid)) - 0.25).abs() < 1e-4);
    }

    /// Emission directions stay inside the outer cone and their density is
    /// uniform over it.
    #[test]
    fn spot_emission_stays_in_its_cone() {
        let s = Punctual::spot("s", Vec3A::ZERO, Vec3A::new(1.0, 2.0, -0.5), Vec3A::ONE, 0.1, 0.4);
        let c = s.cone.unwrap();
        let expected = 1.0 / (2.0 * PI * (1.0 - c.cos_outer));
        for i in 0..1000 {
            let u = Vec2::new((i as f32 + 0.5) / 1000.0, ((i * 7919) % 1000) as f32 / 1000.0);
            let (w, pdf) = s.sample_emission(u);
            assert!(w.dot(c.axis) >= c.cos_outer - 1e-5);
            assert!((pdf - expected).abs() < 1e-3 * expected);
        }
    }
}
