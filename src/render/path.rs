//! The brute-force reference path tracer (`--integrator path`).
//!
//! Unidirectional path tracing with next-event estimation on the area lights and
//! multiple importance sampling (Veach 1997, power heuristic β = 2) between light
//! sampling and cosine-weighted BSDF sampling; ideal mirror and glass; Russian
//! roulette after three bounces. It is the project's own ground truth: everything
//! else is measured against it (or against an external reference it matches).

use super::{Integrator, SampleContext};
use crate::sampling::{cosine_hemisphere, power_heuristic, to_world};
use crate::scene::material::fresnel_dielectric;
use crate::scene::{Bsdf, Hit, Scene};
use glam::Vec3A;
use obvhs::ray::Ray;
use std::f32::consts::{FRAC_1_PI, PI};

/// The path tracer's parameters.
#[derive(Clone, Copy, Debug)]
pub struct PathTracer {
    /// Hard cap on the number of bounces.
    pub max_depth: u32,
    /// Bounces before Russian roulette starts.
    pub rr_depth: u32,
}

impl Default for PathTracer {
    fn default() -> Self {
        Self { max_depth: 256, rr_depth: 3 }
    }
}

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

/// Light-sampling estimate of direct radiance scattered by a Lambertian surface,
/// MIS-weighted against cosine sampling:
/// L = f Le cos θ_s cos θ_l / (d² p_A) · w_light, with f = albedo/π.
/// `n_g`, `n_s` face the viewer. Counts the shadow ray.
#[inline]
pub fn direct_diffuse(
    scene: &Scene,
    hit: &Hit,
    n_g: Vec3A,
    n_s: Vec3A,
    albedo: Vec3A,
    ctx: &mut SampleContext,
    mis: bool,
) -> Vec3A {
    let ls = scene.lights.sample(&scene.geometry, &scene.materials, ctx.rng.uniform(), ctx.rng.uniform2());
    let to = ls.p - hit.p;
    let dist2 = to.length_squared();
    if !(dist2 > 0.0) {
        return Vec3A::ZERO;
    }
    let dist = dist2.sqrt();
    let wi = to / dist;
    let cos_l = -ls.n.dot(wi);
    let cos_s = n_s.dot(wi);
    if cos_l <= 0.0 || cos_s <= 0.0 || n_g.dot(wi) <= 0.0 {
        return Vec3A::ZERO;
    }
    ctx.rays += 1;
    if scene.geometry.segment_occluded(hit.p, hit.p_err, n_g, ls.p, ls.p_err, ls.n) {
        return Vec3A::ZERO;
    }
    let pdf_light = ls.pdf_area * dist2 / cos_l;
    let w = if mis { power_heuristic(pdf_light, cos_s * FRAC_1_PI) } else { 1.0 };
    albedo * FRAC_1_PI * ls.le * (cos_s * w / pdf_light)
}

/// Direct light at a Lambertian surface by both strategies, combined with the power
/// heuristic (Veach 1997; pbrt's direct-lighting integrator): one light sample (see
/// [`direct_diffuse`]) and one cosine-sampled ray that counts the emitter it hits
/// with weight w_bsdf = p_bsdf²/(p_bsdf² + p_light²) and throughput f cos/p = albedo.
/// Robust where an emitter is large or close (its light-sampling estimate alone has
/// unbounded variance near the emitter's edge). Counts both rays.
pub fn direct_diffuse_mis(
    scene: &Scene,
    hit: &Hit,
    n_g: Vec3A,
    n_s: Vec3A,
    albedo: Vec3A,
    ctx: &mut SampleContext,
) -> Vec3A {
    let mut l = direct_diffuse(scene, hit, n_g, n_s, albedo, ctx, true);
    let wi = to_world(cosine_hemisphere(ctx.rng.uniform2()), n_s);
    if wi.dot(n_g) <= 0.0 {
        return l;
    }
    ctx.rays += 1;
    if let Some(h) = scene.geometry.intersect(&hit.spawn(wi)) {
        let mat = scene.material(&h);
        if h.front && mat.is_emitter() {
            let cos_l = -wi.dot(h.ng);
            let pdf_light = scene.lights.pdf_area(h.prim) * h.t * h.t / cos_l;
            l += albedo * mat.ke * power_heuristic(wi.dot(n_s) * FRAC_1_PI, pdf_light);
        }
    }
    l
}

impl Integrator for PathTracer {
    fn radiance(&self, scene: &Scene, primary: Ray, ctx: &mut SampleContext) -> Vec3A {
        let mut l = Vec3A::ZERO;
        let mut beta = Vec3A::ONE;
        let mut ray = primary;
        // Whether the previous bounce was specular (or the camera): emission found by
        // the next hit then has no light-sampling counterpart and takes full weight.
        let mut specular = true;
        let mut pdf_bsdf = 0.0f32;
        for depth in 0..self.max_depth {
            ctx.rays += 1;
            let Some(hit) = scene.geometry.intersect(&ray) else { break };
            let d = ray.direction;
            let mat = scene.material(&hit);
            if hit.front && mat.is_emitter() {
                if specular {
                    l += beta * mat.ke;
                } else {
                    // The light-sampling density of this point, in solid angle.
                    let cos_l = -d.dot(hit.ng);
                    let pdf_light = scene.lights.pdf_area(hit.prim) * hit.t * hit.t / cos_l;
                    l += beta * mat.ke * power_heuristic(pdf_bsdf, pdf_light);
                }
            }
            match mat.bsdf {
                Bsdf::Diffuse => {
                    let (n_g, n_s) = facing_normals(&hit, d);
                    let albedo = mat.albedo(hit.uv);
                    l += beta * direct_diffuse(scene, &hit, n_g, n_s, albedo, ctx, true);
                    let wi = to_world(cosine_hemisphere(ctx.rng.uniform2()), n_s);
                    if wi.dot(n_g) <= 0.0 {
                        break;
                    }
                    // f cos θ / p = (albedo/π) cos θ / (cos θ/π) = albedo.
                    beta *= albedo;
                    pdf_bsdf = wi.dot(n_s) / PI;
                    specular = false;
                    ray = hit.spawn(wi);
                }
                Bsdf::Mirror => {
                    let (_, n_s) = facing_normals(&hit, d);
                    ray = hit.spawn(reflect(d, n_s));
                    specular = true;
                }
                Bsdf::Glass { ior } => {
                    let (wo, scale) = sample_glass(&hit, d, ior, ctx.rng.uniform());
                    beta *= scale;
                    ray = hit.spawn(wo);
                    specular = true;
                }
            }
            if depth + 1 >= self.rr_depth {
                let q = beta.max_element().min(0.95);
                if !(ctx.rng.uniform() < q) {
                    break;
                }
                beta /= q;
            }
        }
        l
    }
}
