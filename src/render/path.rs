//! The brute-force reference path tracer (`--integrator path`).
//!
//! Unidirectional path tracing with next-event estimation on the area lights and
//! multiple importance sampling (Veach 1997, power heuristic β = 2) between light
//! sampling and cosine-weighted BSDF sampling; ideal mirror and glass; Russian
//! roulette after three bounces. It is the project's own ground truth: everything
//! else is measured against it (or against an external reference it matches).

use super::{Integrator, SampleContext};
use crate::sampling::{cosine_hemisphere, power_heuristic, to_world};
use crate::scene::Scene;
use crate::scene::bsdf::{facing_normals, scatter_specular};
use crate::scene::light::direct_diffuse;
use glam::Vec3A;
use obvhs::ray::Ray;
use std::f32::consts::PI;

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
            let Some(hit) = scene.geometry.intersect(&ray) else {
                // The ray leaves the scene: the distant lights it sees, shared with
                // the last vertex's light sample (MIS) after a diffuse bounce.
                if scene.lights.has_distant() {
                    let d = ray.direction;
                    let le = if specular {
                        scene.lights.distant_le(d)
                    } else {
                        scene.lights.distant_mis(ray.origin, d, pdf_bsdf)
                    };
                    l += beta * le;
                }
                break;
            };
            let d = ray.direction;
            let mat = scene.material(&hit);
            if hit.front && mat.is_emitter() {
                if specular {
                    l += beta * mat.emission(hit.uv);
                } else {
                    // The light-sampling density of this point, in solid angle.
                    let cos_l = -d.dot(hit.ng);
                    let pdf_light = scene.lights.pdf_area(hit.prim) * hit.t * hit.t / cos_l;
                    l += beta * mat.emission(hit.uv) * power_heuristic(pdf_bsdf, pdf_light);
                }
            }
            if let Some((wo, scale)) = scatter_specular(mat.bsdf, &hit, d, &mut ctx.rng) {
                beta *= scale;
                ray = hit.spawn(wo);
                specular = true;
            } else {
                let (n_g, n_s) = facing_normals(&hit, d);
                let albedo = mat.albedo(hit.uv);
                l += beta * direct_diffuse(scene, &hit, n_g, n_s, albedo, ctx, true);
                let wi = to_world(cosine_hemisphere(ctx.sample_2d()), n_s);
                if wi.dot(n_g) <= 0.0 {
                    break;
                }
                // f cos θ / p = (albedo/π) cos θ / (cos θ/π) = albedo.
                beta *= albedo;
                pdf_bsdf = wi.dot(n_s) / PI;
                specular = false;
                ray = hit.spawn(wi);
            }
            if depth + 1 >= self.rr_depth {
                let q = beta.max_element().min(0.95);
                if !(ctx.sample_1d() < q) {
                    break;
                }
                beta /= q;
            }
        }
        l
    }
}
