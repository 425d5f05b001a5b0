//! Scattering at the surfaces the scene has: Lambertian, ideal mirror and smooth
//! glass. Owns the normals a hit is shaded with, mirror reflection, glass sampling
//! with exact Fresnel, the specular step every tracer takes, and the walk through
//! mirrors and glass to the first diffuse hit. Used by the path tracer, the photon
//! tracer, the final gather and the cached integrator alike, so each light path is
//! scattered the same way whoever traces it. Must not touch: estimators.

use super::{Bsdf, Hit, Scene};
use crate::sampling::{Rng, SampleContext};
use glam::Vec3A;
use obvhs::ray::Ray;

/// Orients the hit's normals towards the side the ray `d` came from (diffuse
/// surfaces shade on both sides): returns (geometric, shading).
#[inline]
pub fn facing_normals(hit: &Hit, d: Vec3A) -> (Vec3A, Vec3A) {
    if d.dot(hit.ng) < 0.0 { (hit.ng, hit.ns) } else { (-hit.ng, -hit.ns) }
}

/// Direction of perfect mirror reflection of `d` about `n`.
#[inline]
pub fn reflect(d: Vec3A, n: Vec3A) -> Vec3A {
    d - 2.0 * d.dot(n) * n
}

/// Samples the continuation of a ray `d` hitting glass of index `ior` at `hit`:
/// reflection with probability F (exact Fresnel), refraction otherwise (Snell:
/// ω_t = d/η + (cos θ_i/η − cos θ_t) n with η = η_t/η_i). Returns the new direction
/// and the radiance scale 1/η² for refraction (radiance is compressed into the
/// denser medium), 1 for reflection.
#[inline]
pub fn sample_glass(hit: &Hit, d: Vec3A, ior: f32, u: f32) -> (Vec3A, f32) {
    let entering = d.dot(hit.ng) < 0.0;
    let n = if entering { hit.ns } else { -hit.ns };
    let eta = if entering { ior } else { 1.0 / ior };
    let cos_i = (-d.dot(n)).clamp(0.0, 1.0);
    let (f, cos_t) = fresnel_dielectric(cos_i, eta);
    if u < f { (reflect(d, n), 1.0) } else { ((d / eta + (cos_i / eta - cos_t) * n).normalize(), 1.0 / (eta * eta)) }
}

/// Unpolarised Fresnel reflectance of a smooth dielectric (exact, not Schlick):
/// R = ½ (r_s² + r_p²), r_s = (η_i cos θ_i − η_t cos θ_t)/(η_i cos θ_i + η_t cos θ_t),
/// r_p = (η_t cos θ_i − η_i cos θ_t)/(η_t cos θ_i + η_i cos θ_t).
/// `eta` = η_t/η_i; returns (R, cos θ_t), with R = 1 under total internal reflection.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> (f32, f32) {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, 0.0);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    (0.5 * (rs * rs + rp * rp), cos_t)
}

/// The specular step: the continuation of a ray `d` that hits a surface of `bsdf`
/// at `hit`, as (direction, throughput scale), or None at a diffuse surface (the
/// caller's own diffuse event). Mirror: the reflection about the shading normal,
/// scale 1; glass: [`sample_glass`] (one uniform from `rng`).
#[inline]
pub fn scatter_specular(bsdf: Bsdf, hit: &Hit, d: Vec3A, rng: &mut Rng) -> Option<(Vec3A, f32)> {
    match bsdf {
        Bsdf::Diffuse => None,
        Bsdf::Mirror => Some((reflect(d, facing_normals(hit, d).1), 1.0)),
        Bsdf::Glass { ior } => Some(sample_glass(hit, d, ior, rng.uniform())),
    }
}

/// The first diffuse surface along a camera ray, through mirrors and glass.
pub struct DiffuseHit {
    pub hit: Hit,
    /// Geometric normal facing the ray (the cache's key).
    pub n_g: Vec3A,
    /// Shading normal facing the ray.
    pub n_s: Vec3A,
    /// Path length from the eye (for the pixel footprint).
    pub path_length: f32,
    /// Emission picked up on the way (including at the hit), and the distant
    /// lights seen where the chain leaves the scene.
    pub emitted: Vec3A,
    /// Throughput of the specular chain.
    pub beta: Vec3A,
}

/// Follows a camera ray through mirrors and glass to its first diffuse hit.
pub fn first_diffuse(
    scene: &Scene,
    primary: Ray,
    max_specular: u32,
    ctx: &mut SampleContext,
) -> (Option<DiffuseHit>, Vec3A) {
    let mut ray = primary;
    let mut beta = Vec3A::ONE;
    let mut emitted = Vec3A::ZERO;
    let mut length = 0.0;
    for _ in 0..=max_specular {
        ctx.rays += 1;
        let Some(hit) = scene.geometry.intersect(&ray) else {
            emitted += beta * scene.lights.distant_le(ray.direction);
            break;
        };
        length += hit.t;
        let d = ray.direction;
        let mat = scene.material(&hit);
        if hit.front && mat.is_emitter() {
            emitted += beta * mat.emission(hit.uv);
        }
        let Some((wo, scale)) = scatter_specular(mat.bsdf, &hit, d, &mut ctx.rng) else {
            let (n_g, n_s) = facing_normals(&hit, d);
            return (Some(DiffuseHit { hit, n_g, n_s, path_length: length, emitted, beta }), emitted);
        };
        beta *= scale;
        ray = hit.spawn(wo);
    }
    (None, emitted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_known_values() {
        // Normal incidence: ((η−1)/(η+1))² = 0.04 for η = 1.5.
        let (r, ct) = fresnel_dielectric(1.0, 1.5);
        assert!((r - 0.04).abs() < 1e-6 && (ct - 1.0).abs() < 1e-6);
        // Brewster's angle tan θ = η: r_p = 0, so R = r_s²/2.
        let tb = 1.5f32.atan();
        let (r, ct) = fresnel_dielectric(tb.cos(), 1.5);
        let st = tb.sin() / 1.5;
        assert!((ct - (1.0 - st * st).sqrt()).abs() < 1e-6);
        let rs = (tb.cos() - 1.5 * ct) / (tb.cos() + 1.5 * ct);
        assert!((r - 0.5 * rs * rs).abs() < 1e-6);
        // Total internal reflection from inside glass beyond the critical angle.
        assert_eq!(fresnel_dielectric(0.3, 1.0 / 1.5).0, 1.0);
    }
}
