//! The sun: a disc of uniform radiance L seen under the half-angle θₘ, sampled
//! uniformly over its cone.
//!
//! A plane facing it receives E = ∫ L cos α dω = π L sin²θₘ, so the scene file's
//! `irradiance` E gives L = E / (π sin²θₘ). The cone's solid angle is
//! Ω = 2π (1 − cos θₘ), its uniform density 1/Ω. For the sun's 0.265° half-angle,
//! 1 − cos θₘ ≈ 1.1e-5 is below what an f32 cosine near 1 resolves (6e-8, 0.6 %), so
//! the cone is kept as 1 − cos θₘ (from sin²(θₘ/2), in f64) and a direction's
//! membership is tested by its sine, |d × s|² ≤ sin²θₘ, not by its cosine.

use crate::sampling::basis;
use glam::{Vec2, Vec3A};
use std::f32::consts::PI;

/// A sun.
#[derive(Clone, Debug)]
pub struct Sun {
    /// Unit direction from the scene toward the sun.
    dir: Vec3A,
    /// A frame about `dir`.
    frame: (Vec3A, Vec3A),
    /// 1 − cos θₘ.
    one_minus_cos: f32,
    /// sin² θₘ.
    sin2: f32,
    /// Radiance of the disc (RGB).
    radiance: Vec3A,
    /// The scene file's numbers: direction, angular diameter (degrees), irradiance.
    angular_diameter_deg: f32,
    irradiance: Vec3A,
}

impl Sun {
    /// A sun toward `dir` (any length > 0) of angular diameter `diameter_deg`
    /// (0 ≤ it < 180) giving `irradiance` on a plane facing it. A diameter of 0 is a
    /// delta light (a directional light): no ray meets it, and its sample carries
    /// the irradiance itself with density 1 ([`Sun::is_delta`]).
    pub fn new(dir: Vec3A, diameter_deg: f32, irradiance: Vec3A) -> Self {
        let dir = dir.normalize();
        if diameter_deg == 0.0 {
            let (one_minus_cos, sin2, radiance) = (0.0, 0.0, irradiance);
            return Self {
                dir,
                frame: basis(dir),
                one_minus_cos,
                sin2,
                radiance,
                angular_diameter_deg: 0.0,
                irradiance,
            };
        }
        let half = 0.5 * (diameter_deg as f64).to_radians();
        let one_minus_cos = 2.0 * (0.5 * half).sin().powi(2);
        let sin2 = half.sin().powi(2);
        let radiance = irradiance / (std::f64::consts::PI * sin2) as f32;
        Self {
            dir,
            frame: basis(dir),
            one_minus_cos: one_minus_cos as f32,
            sin2: sin2 as f32,
            radiance,
            angular_diameter_deg: diameter_deg,
            irradiance,
        }
    }

    /// The same sun toward `dir`.
    pub fn toward(&self, dir: Vec3A) -> Self {
        Self::new(dir, self.angular_diameter_deg, self.irradiance)
    }

    /// Unit direction toward the sun.
    pub fn direction(&self) -> Vec3A {
        self.dir
    }

    /// Irradiance on a plane facing the sun (RGB).
    pub fn irradiance(&self) -> Vec3A {
        self.irradiance
    }

    /// Whether the sun is a delta light (angular diameter 0).
    #[inline]
    pub fn is_delta(&self) -> bool {
        self.sin2 == 0.0
    }

    #[inline]
    fn inside(&self, d: Vec3A) -> bool {
        !self.is_delta() && d.dot(self.dir) > 0.0 && d.cross(self.dir).length_squared() <= self.sin2
    }

    /// Radiance from direction `d`: L inside the disc, 0 outside.
    #[inline]
    pub fn le(&self, d: Vec3A) -> Vec3A {
        if self.inside(d) { self.radiance } else { Vec3A::ZERO }
    }

    /// The uniform density 1/Ω inside the cone, 0 outside.
    #[inline]
    pub fn pdf(&self, d: Vec3A) -> f32 {
        if self.inside(d) { 1.0 / (2.0 * PI * self.one_minus_cos) } else { 0.0 }
    }

    /// A direction uniform in the cone: 1 − cos θ = u·(1 − cos θₘ), and
    /// sin θ = √(s (2 − s)) with s = 1 − cos θ, which keeps its precision. A delta
    /// sun gives its direction, its irradiance and density 1.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec3A, Vec3A, f32) {
        if self.is_delta() {
            return (self.dir, self.irradiance, 1.0);
        }
        let s = u.x * self.one_minus_cos;
        let sin_t = (s * (2.0 - s)).sqrt();
        let (sp, cp) = (2.0 * PI * u.y).sin_cos();
        let (a, b) = self.frame;
        let d = (a * (sin_t * cp) + b * (sin_t * sp) + self.dir * (1.0 - s)).normalize();
        (d, self.radiance, 1.0 / (2.0 * PI * self.one_minus_cos))
    }

    /// ∫ L dω = L Ω (RGB): the irradiance (exactly so for a delta sun).
    pub fn integral(&self) -> Vec3A {
        if self.is_delta() {
            return self.irradiance;
        }
        self.radiance * (2.0 * PI * self.one_minus_cos)
    }

    /// What defines the sun, for the cache file's key.
    pub fn digest_words(&self) -> Vec<f32> {
        let mut w = vec![-1.0, self.angular_diameter_deg];
        w.extend(self.dir.to_array());
        w.extend(self.irradiance.to_array());
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    #[test]
    fn the_disc_gives_its_irradiance_on_a_facing_plane() {
        // E = ∫ L cos α dω, estimated with the cone's own samples (cos α ≥ 0.99998
        // over the cone, so the estimate is E to 1e-5 whatever the noise), and every
        // sample inside the disc the sun says it has.
        for diameter in [0.53, 5.0, 60.0] {
            let sun = Sun::new(Vec3A::new(0.3, 0.8, -0.2), diameter, Vec3A::new(900.0, 800.0, 700.0));
            let mut rng = Rng::from_seed(1);
            let mut e = Vec3A::ZERO;
            let n = 4096;
            for _ in 0..n {
                let (d, l, p) = sun.sample(rng.uniform2());
                assert_eq!(l, sun.le(d), "a sampled direction is inside the disc");
                assert_eq!(p, sun.pdf(d));
                e += l * d.dot(sun.direction()) / p;
            }
            let e = e / n as f32;
            // Wide discs: cos α varies, its Monte Carlo error at 4096 samples is
            // below 0.3 % (σ of cos α over a 30° cone is ~0.04).
            let rel = ((e - sun.irradiance()) / sun.irradiance()).abs().max_element();
            assert!(rel < 3e-3, "diameter {diameter}: E = {e}");
        }
    }
}
