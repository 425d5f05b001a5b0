//! The photon-mapping integrator with a fresh final gather at every pixel sample
//! (`--integrator photon`, the cache-off baseline, `--ic off`).
//!
//! Per camera ray (Jensen 2001, ch. 9): emission seen directly or through mirrors and
//! glass; at the first diffuse hit x,
//! L(x) = L_direct (light and cosine sampling, MIS) + L_caustic (caustic map, ρ/π · E_c)
//!        + ρ/π · E_indirect (final gather over the global map).
//! Gather rays exclude emitters and caustic paths are only counted through the
//! caustic map, so every light path is counted exactly once.

use super::path::{direct_diffuse_mis, facing_normals, reflect, sample_glass};
use super::{Integrator, SampleContext};
use crate::photon::PhotonMaps;
use crate::photon::gather::FinalGather;
use crate::scene::{Bsdf, Scene};
use glam::Vec3A;
use obvhs::ray::Ray;
use std::f32::consts::FRAC_1_PI;

/// The photon-mapping integrator.
pub struct PhotonIntegrator<'a> {
    pub maps: &'a PhotonMaps,
    pub gather: FinalGather,
    /// Light samples per diffuse hit for direct illumination.
    pub direct_samples: u32,
    /// Mirror/glass bounces followed from the camera.
    pub max_specular: u32,
}

impl Integrator for PhotonIntegrator<'_> {
    fn radiance(&self, scene: &Scene, primary: Ray, ctx: &mut SampleContext) -> Vec3A {
        let mut ray = primary;
        let mut beta = Vec3A::ONE;
        let mut l = Vec3A::ZERO;
        for _ in 0..=self.max_specular {
            ctx.rays += 1;
            let Some(hit) = scene.geometry.intersect(&ray) else { break };
            let d = ray.direction;
            let mat = scene.material(&hit);
            if hit.front && mat.is_emitter() {
                l += beta * mat.ke;
            }
            match mat.bsdf {
                Bsdf::Diffuse => {
                    let (n_g, n_s) = facing_normals(&hit, d);
                    let albedo = mat.albedo(hit.uv);
                    let mut direct = Vec3A::ZERO;
                    for _ in 0..self.direct_samples {
                        direct += direct_diffuse_mis(scene, &hit, n_g, n_s, albedo, ctx);
                    }
                    l += beta * direct / self.direct_samples.max(1) as f32;
                    l += beta * self.maps.caustic_radiance(hit.p, n_g, albedo);
                    let g = self.gather.gather(scene, self.maps, hit.p, hit.p_err, n_g, &mut ctx.rng);
                    ctx.rays += g.rays;
                    ctx.gather_rays += g.rays;
                    l += beta * albedo * FRAC_1_PI * g.e;
                    break;
                }
                Bsdf::Mirror => {
                    let (_, n_s) = facing_normals(&hit, d);
                    ray = hit.spawn(reflect(d, n_s));
                }
                Bsdf::Glass { ior } => {
                    let (wo, scale) = sample_glass(&hit, d, ior, ctx.rng.uniform());
                    beta *= scale;
                    ray = hit.spawn(wo);
                }
            }
        }
        l
    }
}
